"""The answer of a report, short: one row per arm -- its AUC ratio against learning from scratch at the step size chosen
leave-one-log-out, the 95 % interval over logs, the worst log -- and one sentence on what it means
(:func:`answer`); ``python -m transfer.report SWEEP --answer`` ends on it (``make run`` does), report.md opens with it
and ``ratios_per_log.png`` draws it (:func:`figure_points`).

Every number comes from the report's own table and document (``build.build_report``): nothing here is computed anew
but the worst log, the largest of the per-log ratios the interval is over."""
from __future__ import annotations

import datetime as _dt
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from irobot.provenance import git_commit, machine_kind
from transfer.sim2real.arms import BASELINE

__all__ = ["Answer", "AnswerRow", "answer", "figure_points", "short_log_names", "provenance"]


@dataclass
class AnswerRow:
    key: str                       # the cell (its arm, or arm_learner / setting/arm ...)
    ratio: float                   # mean over logs of AUC(arm) / AUC(none), LOO-selected
    ci_low: float
    ci_high: float
    n: int                         # logs the ratio is over
    n_logs: int                    # real logs the cell was run on
    selected: str                  # the LOO-selected values ("alpha=0.3", "alpha=0.1..0.3")
    per_log: dict = field(default_factory=dict)  # log -> ratio

    @property
    def worst(self) -> tuple[str, float] | None:
        if not self.per_log:
            return None
        log = max(self.per_log, key=lambda k: self.per_log[k])
        return log, float(self.per_log[log])


@dataclass
class Answer:
    title: str
    rows: list                     # AnswerRow, best first
    baseline_auc: float            # from scratch's AUC at its own LOO-selected values
    baseline_selected: str
    n_logs: int                    # real logs of the baseline
    kind: str                      # "real", "surrogate", "" (what the logs are, for the sentence)
    sentence: str
    names: dict                    # log file -> short name

    def table(self) -> list[str]:
        """The rows as aligned text: arm, AUC ratio (LOO-selected settings), 95 % t-interval over logs, worst log."""
        head = ["arm", "AUC ratio", "LOO-selected", f"95 % t-interval over {self.n_logs} logs", "worst log"]
        body = [["none (from scratch)", f"1 (AUC {_num(self.baseline_auc)})", _hp(self.baseline_selected), "–", "–"]]
        for r in self.rows:
            ci = f"[{_num(r.ci_low)}, {_num(r.ci_high)}]" if np.isfinite(r.ci_low) else "–"
            if r.n < self.n_logs:
                ci += f" ({r.n} of {self.n_logs} logs)"
            worst = r.worst
            body.append([r.key, _num(r.ratio), _hp(r.selected), ci,
                         f"{_num(worst[1])} {self.names.get(worst[0], worst[0])}" if worst else "–"])
        widths = [max(len(row[i]) for row in [head] + body) for i in range(len(head))]
        return ["  ".join(c.ljust(w) for c, w in zip(row, widths)).rstrip() for row in [head] + body]

    def markdown(self) -> str:
        lines = [f"| arm vs from scratch | AUC ratio | LOO-selected | 95 % t-interval over {self.n_logs} logs | "
                 "worst log |",
                 "|---|---|---|---|---|",
                 f"| none (from scratch) | 1 (AUC {_num(self.baseline_auc)}) | {_hp(self.baseline_selected)} | – | – |"]
        for r in self.rows:
            ci = f"[{_num(r.ci_low)}, {_num(r.ci_high)}]" if np.isfinite(r.ci_low) else "–"
            if r.n < self.n_logs:
                ci += f" ({r.n} of {self.n_logs} logs)"
            worst = r.worst
            w = f"{_num(worst[1])} ({self.names.get(worst[0], worst[0])})" if worst else "–"
            lines.append(f"| {r.key} | {_num(r.ratio)} | {_hp(r.selected)} | {ci} | {w} |")
        return "\n".join(lines) + "\n\n" + self.sentence + "\n"


def _num(v) -> str:
    return f"{v:.3f}" if isinstance(v, (float, np.floating, int)) and np.isfinite(v) else "–"


def _hp(text: str) -> str:
    """``alpha=0.1..0.3`` -> ``α 0.1–0.3`` (what the report's selected_loo column says, shorter)."""
    return str(text).replace("alpha=", "α ").replace("lam=", "λ ").replace("..", "–")


def short_log_names(logs) -> dict:
    """Log file -> its stem without the prefix every log shares (``LightBump_R3_wall_1.txt`` -> ``R3_wall_1``)."""
    stems = {str(log): Path(str(log)).stem for log in logs}
    if len(set(stems.values())) < 2:
        return stems
    pre = min(stems.values())
    for s in stems.values():
        while not s.startswith(pre):
            pre = pre[:-1]
    cut = max(pre.rfind("_"), pre.rfind("-"))
    return {k: (s[cut + 1:] if cut >= 0 else s) for k, s in stems.items()}


def answer(df: pd.DataFrame, doc: dict, title: str, kind: str = "") -> Answer:
    """The answer of a report (``df``, ``doc``: :func:`transfer.report.build.build_report`): the cells with a LOO
    ratio and those without, best first; ``kind``: what the logs are ("real", "surrogate"), for the sentence."""
    base = df[(df.arm == BASELINE) & (df.learner == "fixed")]
    b = base.iloc[0] if len(base) else None
    rows, missing = [], []
    for _, r in df.iterrows():
        if r.arm == BASELINE and r.learner == "fixed":
            continue
        ratios = doc["cells"].get(r.key, {}).get("ratios", {}).get("loo", {})
        if not np.isfinite(r.get("auc_ratio_loo", np.nan)):
            missing.append(r.key)
            continue
        rows.append(AnswerRow(r.key, float(r.auc_ratio_loo), float(r.auc_ratio_loo_ci_low),
                              float(r.auc_ratio_loo_ci_high), int(r.n_logs_loo), int(r.n_logs), str(r.selected_loo),
                              dict(ratios.get("per_log", {}))))
    rows.sort(key=lambda x: x.ratio)
    logs = sorted({log for r in rows for log in r.per_log} | set(
        (doc["cells"].get(b.key, {}).get("per_log", {}) if b is not None else {})))
    n_logs = int(b.n_logs) if b is not None else max((r.n_logs for r in rows), default=0)
    out = Answer(title, rows, float(b.auc_nrmse) if b is not None else float("nan"),
                 str(b.selected_loo) if b is not None else "–", n_logs, kind, "", short_log_names(logs))
    out.sentence = _sentence(out, missing)
    return out


def _join(names) -> str:
    names = list(names)
    return names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]


def _sentence(a: Answer, missing) -> str:
    """One sentence: which arms learn faster than from scratch over these logs, with 95 % confidence, which cannot be
    told from it, which learn slower."""
    logs = f"{a.n_logs} {a.kind + ' ' if a.kind else ''}log{'s' if a.n_logs != 1 else ''}"
    if not a.rows:
        if a.n_logs < 2:
            return (f"Nothing to compare on {logs}: leave-one-log-out chooses each arm's step size on the other logs, "
                    "so it needs at least two (or sweep a single step size)" +
                    (f"; not scored: {_join(missing)}." if missing else "."))
        return f"No arm was scored against learning from scratch on {logs}" + (
            f" ({_join(missing)}: see the status column of report.md)." if missing else ".")
    best = a.rows[0]
    faster = [r.key for r in a.rows if np.isfinite(r.ci_high) and r.ci_high < 1]
    slower = [r.key for r in a.rows if np.isfinite(r.ci_low) and r.ci_low > 1]
    unsure = [r.key for r in a.rows if r.key not in faster and r.key not in slower]
    worst = best.worst
    parts = [f"on these {logs} {best.key} learns {'fastest' if best.ratio < 1 else 'least slowly'}, with "
             f"{best.ratio:.3f} of the from-scratch error area"
             + (f" ({worst[1]:.3f} on its worst log)" if worst and best.n > 1 else "")]
    if faster:
        parts.append(f"{_join(faster)} {'is' if len(faster) == 1 else 'are'} below 1 with 95 % confidence over the "
                     "logs")
    if unsure:
        one = len(unsure) == 1
        parts.append(f"{_join(unsure)} cannot be told from learning from scratch ({'its' if one else 'their'} "
                     f"interval{'' if one else 's'} reach{'es' if one else ''} 1"
                     + (" or there are too few logs for one" if any(not np.isfinite(r.ci_high) for r in a.rows
                                                                  if r.key in unsure) else "") + ")")
    if slower:
        parts.append(f"{_join(slower)} learn{'s' if len(slower) == 1 else ''} slower (above 1 with 95 % confidence)")
    if missing:
        parts.append(f"{_join(missing)} could not be scored (report.md says why)")
    return "Below 1 an arm learns faster than from scratch: " + "; ".join(parts) + "."


def figure_points(a: Answer) -> dict:
    """The data of ``ratios_per_log.png``: arm -> (short log names, their ratios, mean, ci_low, ci_high)."""
    out = {}
    for r in a.rows:
        logs = sorted(r.per_log)
        out[r.key] = ([a.names.get(g, g) for g in logs], np.array([r.per_log[g] for g in logs], dtype=float),
                      r.ratio, r.ci_low, r.ci_high)
    return out


def provenance(command: str, code_versions) -> str:
    """Where a figure comes from, in one line: the command, the date, the commit of the report and the code versions
    of the runs, the machine kind."""
    codes = ", ".join(sorted(str(c)[:12] for c in code_versions)) or "unknown"
    command = re.sub(r"^\S*python3?(?=\s)", "python", command)  # the interpreter's path says nothing here
    return (f"{command} · {_dt.date.today().isoformat()} · commit {git_commit()[:7]} (runs: code {codes}) · "
            f"{machine_kind()}")
