"""The comparison rendered: ``report.md``, ``report.json`` (keys: :data:`REPORT_JSON_KEYS`), the CSV tables and the
figures (:func:`write_report`)."""
from __future__ import annotations

import json
import logging
import textwrap
from pathlib import Path

import numpy as np
import pandas as pd

from transfer.infra.plots import plot_ratios_per_log, plot_zero_shot_vs_ratio, pyplot
from transfer.report import stats
from transfer.report.answer import answer, figure_points, provenance
from transfer.report.build import OUTCOME_TEXT, RULE_TEXT
from transfer.report.diagnostics import ZERO_SHOT
from transfer.report.diagnostics import diagnostic_text as _diagnostic_text
from transfer.report.query import CELL_COLS
from transfer.sim2real.arms import BASELINE

log = logging.getLogger(__name__)

__all__ = ["write_report", "REPORT_JSON_KEYS"]


MD_COLS = ["arm", "sim_domain", "learner", "n_logs", "n_seeds", "selected_loo", "auc_nrmse", "nrmse_final",
           "auc_ratio_loo", "auc_ratio_loo_ci_low", "auc_ratio_loo_ci_high", "auc_ratio_boot_low",
           "auc_ratio_boot_high",
           "n_logs_loo", "auc_ratio_sim", "n_logs_sim", "auc_ratio_oracle", "n_logs_oracle", "jumpstart", "asymptotic",
           "time_to_threshold_s", "robot_time_saved", "saving_bound", "status"]


def _markdown(df: pd.DataFrame, cols=None) -> str:
    cols = [c for c in (cols or MD_COLS) if c in df]
    head = "| " + " | ".join(cols) + " |\n|" + "---|" * len(cols) + "\n"

    def fmt(v):
        if isinstance(v, (bool, np.bool_)):
            return "yes" if v else "no"
        if isinstance(v, (float, np.floating)):
            return f"{v:.3f}" if np.isfinite(v) else "–"
        return str(v)

    return head + "".join("| " + " | ".join(fmt(r[c]) for c in cols) + " |\n" for _, r in df.iterrows())


def _jsonable(x):
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, (np.floating, float)):
        return float(x) if np.isfinite(x) else None
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    return x


REPORT_JSON_KEYS = """report.json: {"target", "title", "swept": [hyperparameters], "rules": {rule: meaning},
  "outcomes": {outcome: meaning}, "code_versions": {code_version: counted runs}, "warnings": [text],
  "chosen_on": {KEY: {"selected": {hyperparameter: rule}, "fixed": {setting: value},
                      "unselected_varying": {setting: [values]}}},
  "cells": {KEY: {"key", "setting", "arm", "sim_domain", "learner", "n_logs", "n_seeds", "seeds_vary", "runs_finished",
                  "runs_failed", "runs_running", "status", "calibration_mode": [modes], "nested_selection",
                  "per_log": {LOG: [{"learner.alpha", "learner.lam", "auc", "final", "n_seeds", "n_failed",
                                     "n_running", "status" ("ok"|"failed"|"running"), "seeds_vary",
                                     "ratio" (to the baseline at the same values, both complete; else null)}]},
                  ["per_log_selection": {HELD_OUT_LOG: {LOG: [... as per_log]}},]
                  ["safety": {"settings": [safety settings], "chosen": {setting: value}, "worst": {VALUE: ratio},
                              "per_log": {VALUE: {VALIDATION_LOG: ratio}}, "others": {VALUE: {hyperparameter: value}},
                              "baseline": {hyperparameter: value}, "validation_logs": [logs], "status"},]
                  "selected": {"loo"|"sim"|"oracle": {LOG: {hyperparameter: value}}},
                  "log_status": {"loo"|"sim"|"oracle": {LOG: {"status": outcome, "detail"}}},
                  "runs_used": {"loo"|"sim"|"oracle": {LOG: {"scored": [run ids], "selection": [run ids]}}},
                  "n_logs_scored": {"loo"|"sim"|"oracle": n},
                  "ratios": {"loo"|"sim"|"oracle": {"mean", "ci_low", "ci_high", "boot_low", "boot_high", "n",
                                                    "per_log": {LOG: ratio},
                                                    "not_paired": {LOG: {"status", "status_base"}}}},
                  "transfer_metrics": {"jumpstart", "asymptotic", "total", "transfer_ratio", "time_to_threshold_s",
                                       "time_to_threshold_base_s", "robot_time_saved": {"mean", "ci_low", "ci_high",
                                       "boot_low", "boot_high", "n", "censored", "censored_arm", "censored_base",
                                       "censored_both", "bound", "censored_logs": {LOG: "arm"|"baseline"|"both"}}},
                  "sentence",
                  ["zero_shot": {"mean": {DIAG: value}, "n_logs": {DIAG: n}, "of_logs", "metrics": {DIAG: run metric},
                                 "per_log": {LOG: {"status", "learner.alpha", ..., "n_runs", DIAG: value, "missing",
                                                   "auc_ratio_loo"}}},]}},
  "sensitivity": {KEY: [{"learner.alpha", ..., "auc", "ci_low", "ci_high", "n_logs", "n_incomplete",
                         "complete"}]},
  "diagnostics": {DIAG: run metric},
  "answer": {"rows": [{"cell": KEY, "auc_ratio_loo", "ci_low", "ci_high", "n_logs", "selected_loo", "worst_log",
                       "worst_ratio"}] (best first), "baseline": {"auc_nrmse", "selected_loo"}, "n_logs", "kind",
             "sentence"}}
KEY: the arm (<arm>_<learner> for an adaptive step size; <setting>/ before it when several settings; /<sim domain>
after it in a sim-real gap sweep).  outcome (per cell, scored log and rule): scored | failed | running | missing |
not selectable without leakage | rule not applicable; only "scored" logs give numbers, and a ratio is over the logs
where the arm and the baseline were both scored (its "n").  selected: the values the rule chose, also where they were
then not scored (see log_status).  runs_used: "scored", every counted run of the selected configuration on the log;
"selection", every run the rule looked at to choose.  jumpstart / asymptotic: NRMSE(baseline) - NRMSE(arm) over the
first transfer.jumpstart_s / the second half (> 0: the arm is better); total: the arm's AUC; transfer_ratio: AUC
ratio; time_to_threshold_s: seconds of real data until the arm's NRMSE curve, smoothed over --smooth-s seconds, stays
within 10 % of the baseline's final NRMSE (its mean over the last --smooth-s seconds or last 10 % of the windows,
whichever is more); a curve that never gets there is censored and counts as the log's length; robot_time_saved =
1 - t_arm / t_baseline, its mean over the logs where at least one of the two got there (censored_both: the logs
left out), with "bound": exact (nothing censored), upper (only arms censored), lower (only baselines censored) or
undetermined (both kinds).  zero_shot (cells whose arm has advisers): the advisers before any learning, DIAG one of
"zero_shot_nrmse" (run metric adviser/zero_shot_nrmse: the advice's NRMSE on the scored log, mean over the GVFs),
"td_error_5s" (adviser/td_error_5s: its RMS TD error over the first 5 s, normalised; another window, another name)
and, for the bank arms, "bank_settle_s" (bank/settle_s); per log the mean over the runs scored there at the
LOO-selected values (its "n_runs"), null unless every one of them has it ("missing": on how many runs it lacks);
"mean": the plain mean over the logs that have it, "n_logs" of them (of the cell's "of_logs" real logs).  safety
(cells in which a safety setting, adviser.bank.scratch_prior, varies): its choice by the worst case on the validation
scenes (runs with transfer.log_role=validation: scenes the bank does not cover, never scored); VALUE: the value's text
(scratch_prior=0.99); per validation log the ratio AUC(cell at VALUE, "others" chosen there by the best mean AUC over
the validation logs) / AUC(baseline at "baseline"); "worst": its largest; "chosen": the value with the smallest
worst; every rule then selects only among the cell's configurations at it; "status": "chosen" or why not (then the
rules select the setting on the scored logs and "warnings" says so)."""


def write_report(df, doc, out_dir: Path, title: str, kind: str = "", command: str = "",
                 target: str | None = None) -> list:
    """Write the report's files to ``out_dir`` (``title``: its heading; ``kind``: what the logs are, "real" or
    "surrogate", for the answer's sentence; ``command``: how it was made, printed under ``ratios_per_log.png``);
    returns them.  ``doc["answer"]`` gets the answer (:mod:`transfer.report.answer`)."""

    plt = pyplot()

    out_dir.mkdir(parents=True, exist_ok=True)
    files = [out_dir / "report.csv", out_dir / "report.md", out_dir / "report.json"]
    df.to_csv(files[0], index=False)
    swept = doc.get("swept", [])
    the = answer(df, doc, title, kind)
    doc["answer"] = {"rows": [{"cell": r.key, "auc_ratio_loo": r.ratio, "ci_low": r.ci_low, "ci_high": r.ci_high,
                               "n_logs": r.n, "selected_loo": r.selected, "worst_log": (r.worst or (None, None))[0],
                               "worst_ratio": (r.worst or (None, None))[1]} for r in the.rows],
                     "baseline": {"auc_nrmse": the.baseline_auc, "selected_loo": the.baseline_selected},
                     "n_logs": the.n_logs, "kind": kind, "sentence": the.sentence}
    lines = [f"# {title}\n"]
    lines += [f"**Warning: {w}.**\n" for w in doc.get("warnings", [])]
    lines += ["## The answer\n", "AUC ratio: the area under the NRMSE learning curve of each arm over that of learning "
              "from scratch, per log at each arm's own step size chosen on the other logs (leave one log out), then "
              "the mean over logs with a 95 % t-interval; the worst log is the one with the largest ratio. Per arm "
              "and log: [ratios_per_log.png](ratios_per_log.png).\n", the.markdown(), "## The comparison\n"]
    lines += ["AUC ratio = AUC(arm) / AUC(none) of the NRMSE learning curve per real log (seeds averaged within a "
              "log), then the mean and 95 % intervals over logs (t; bootstrap), over the logs where both the arm and the "
              "baseline were scored (`n_logs_<rule>`; `n_logs`: the real logs the cell was run on). Each arm is scored "
              f"at hyperparameters chosen without looking at the scored log (swept: {', '.join(swept) or 'none'}): "
              + "; ".join(f"**{k}**: {v}" for k, v in RULE_TEXT.items()) + ". Each config counts once, by its latest "
              "run; a configuration is complete on a log when all its seeds there FINISHED, and only complete ones "
              "are chosen or scored.\n"]
    shown, diag_cols = _diagnostic_text(df, doc)
    if diag_cols:
        lines.append("The advisers before any learning, from the runs scored at the LOO-selected values (mean over "
                     "logs; `(k of n logs)` where it is missing on some of the cell's real logs; `missing`: on none): "
                     "**zero-shot**: the advice's NRMSE on the scored log (`adviser/zero_shot_nrmse`, mean over the "
                     "GVFs); " + "; ".join(f"**{c}**: the advice's RMS TD error over the first {c.split()[2]} s, "
                                           f"normalised (`adviser/td_error_{c.split()[2]}s`)"
                                           for c in diag_cols if c.startswith("TD err")) +
                     "; **settle s**: when the bank's member on top stopped changing (`bank/settle_s`). Per log: "
                     "`zero_shot.csv`, against the AUC ratio: [zero_shot_vs_ratio.png](zero_shot_vs_ratio.png).\n")
    cols = [c for c in MD_COLS if c != "status"] + diag_cols + ["status"]
    lines.append(_markdown(shown, cols))
    lines += _chosen_on_lines(doc)
    lines += _safety_lines(doc)
    sentences = [c["sentence"] for c in doc["cells"].values() if c.get("sentence")]
    if sentences:
        lines.append("\n" + "\n".join(f"- {s}." for s in sentences) + "\n")
    quiet = [c["key"] for c in doc["cells"].values() if c["n_seeds"] > 1 and not c["seeds_vary"]]
    if quiet:
        lines.append(f"\nSeeds vary nothing here: {', '.join(quiet)} (identical results across seeds: one unit per "
                     "log, not replicates).\n")
    not_scored = df.attrs.get("not_scored")
    if not_scored is not None and len(not_scored):
        legend = "; ".join(f"**{k}**: {v}" for k, v in OUTCOME_TEXT.items()
                           if k in set(not_scored.status))
        lines.append("\nNot scored (each such log is left out of that arm's ratios; " + legend + "):\n\n"
                     + _markdown(not_scored, list(not_scored.columns)))
    incomplete = df.attrs.get("incomplete")
    if incomplete is not None and len(incomplete):
        lines.append("\nIncomplete configurations (a seed FAILED or is RUNNING: the configuration is not chosen by a "
                     "rule that needs it there, and a log where it is the selected one is not scored):\n\n"
                     + _markdown(incomplete, list(incomplete.columns)))
    best = _best_table(doc, swept)
    if best is not None:
        lines.append("\nAt each arm's best value (the lowest mean AUC over the real logs, among the values complete on "
                     "every real log the cell was run on; chosen on the scored logs, so optimistic):\n\n"
                     + _markdown(best, list(best.columns)))
    per_log = df.attrs.get("per_log")
    if per_log is not None and len(per_log):
        files.append(out_dir / "per_log.csv")
        per_log.to_csv(files[-1], index=False)
        lines.append("\nPer real log, at the LOO-selected values (seeds averaged; `status` / `status_base`: the arm's "
                     "and the baseline's outcome there):\n\n" + _markdown(per_log, list(per_log.columns)))
    zs = df.attrs.get("zero_shot")
    if zs is not None and len(zs):
        files.append(out_dir / "zero_shot.csv")
        zs.to_csv(files[-1], index=False)
        lines.append("\nThe advisers' diagnostics per real log, at the LOO-selected values (seeds averaged; missing "
                     "unless every scored run there has it; `status`: the arm's LOO outcome there):\n\n"
                     + _markdown(zs.drop(columns=CELL_COLS), [c for c in zs.columns if c not in CELL_COLS]))
        points = {}
        for key, g in zs.groupby("key", sort=True):
            points[key] = (g[ZERO_SHOT].to_numpy(dtype=float), g.auc_ratio_loo.to_numpy(dtype=float))
        if any((np.isfinite(x) & np.isfinite(y)).any() for x, y in points.values()):

            files.append(plot_zero_shot_vs_ratio(
                out_dir / "zero_shot_vs_ratio.png", points,
                f"{title}: zero-shot error against the transfer ratio, one point per (cell, real log)"))
    files[1].write_text("\n".join(lines))
    files[2].write_text(json.dumps(_jsonable({"target": target or title, "title": title,
                                              **{k: v for k, v in doc.items() if k != "curves"}}),
                                   indent=1))
    curves = doc.get("curves", {})
    if curves:
        from scipy import stats as st  # heavy: only where the statistic is computed

        fig, ax = plt.subplots(figsize=(9, 4.5))
        for key, (steps, Y) in sorted(curves.items()):
            m = Y.mean(0)
            ax.plot(steps, m, lw=2, label=f"{key} (n={len(Y)} logs)")
            if len(Y) > 1:
                half = st.t.ppf(0.975, len(Y) - 1) * Y.std(0, ddof=1) / np.sqrt(len(Y))
                ax.fill_between(steps, m - half, m + half, alpha=0.2)
        ax.set_yscale("log")
        ax.set_xscale("log")  # learning speed lives in the first minutes
        ax.set_xlabel("step of the real log")
        ax.set_ylabel("NRMSE (mean over GVFs)")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
        ax.set_title(_wrap(f"{title}: learning curves at the LOO-selected values, mean and 95 % band over logs"),
                     fontsize=10)
        fig.tight_layout()
        files.append(out_dir / "learning_curves.png")
        fig.savefig(files[-1], dpi=110)
        plt.close(fig)
    sens = {k: v for k, v in doc.get("sensitivity", {}).items() if v}
    if sens:
        fig, ax = plt.subplots(figsize=(10, 4.8))
        for key, pts in sorted(sens.items()):
            pts, over = _profile(pts)
            key = f"{key} (best over {', '.join(over)})" if over else key
            a = np.array([p["learner.alpha"] for p in pts])
            m = np.array([p["auc"] for p in pts])
            lo = np.array([p["ci_low"] for p in pts], dtype=float)
            hi = np.array([p["ci_high"] for p in pts], dtype=float)
            line, = ax.plot(a, m, "o-", lw=2, label=key)
            if np.isfinite(lo).any() and len(a) > 1:
                ax.fill_between(a, lo, hi, alpha=0.08, color=line.get_color())
        ax.set_xscale("log")
        ax.set_xlabel("step size alpha (real GVFs)")
        ax.set_ylabel("AUC of NRMSE, mean over real logs")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8, loc="center left", bbox_to_anchor=(1.01, 0.5))
        ax.set_title(_wrap(f"{title}: parameter sensitivity, 95 % t-band over logs"), fontsize=10)
        fig.tight_layout()
        files.append(out_dir / "sensitivity.png")
        fig.savefig(files[-1], dpi=110)
        plt.close(fig)
    points = figure_points(the)
    if points:
        files.append(plot_ratios_per_log(out_dir / "ratios_per_log.png", points,
                                         f"{title}: AUC ratio per log at the LOO-selected settings",
                                         provenance(command or f"python -m transfer.report {title}",
                                                    doc.get("code_versions", {}))))
    sub = df[(df.arm != BASELINE) | (df.learner != "fixed")]
    sub = sub[sub.auc_ratio_loo.notna()] if "auc_ratio_loo" in sub else sub.iloc[:0]
    if len(sub):
        fig, ax = plt.subplots(figsize=(7, 0.6 * len(sub) + 1.5))
        y = np.arange(len(sub))
        lo = (sub.auc_ratio_loo - sub.auc_ratio_loo_ci_low).fillna(0).to_numpy()
        hi = (sub.auc_ratio_loo_ci_high - sub.auc_ratio_loo).fillna(0).to_numpy()
        ax.errorbar(sub.auc_ratio_loo, y, xerr=[lo, hi], fmt="o", capsize=4, label="LOO-selected (t, over logs)")
        if "auc_ratio_oracle" in sub:
            ax.plot(sub.auc_ratio_oracle, y, "x", color="grey", label="oracle (optimistic)")
        ax.axvline(1.0, color="k", ls="--", lw=1)
        ax.set_yticks(y, list(sub.key))
        ax.set_xlabel("AUC(arm) / AUC(none) per real log, mean and 95 % CI over logs")
        ax.legend(fontsize=8)
        ax.set_title(title, fontsize=10)
        fig.tight_layout()
        files.append(out_dir / "auc_ratios.png")
        fig.savefig(files[-1], dpi=110)
        plt.close(fig)
    return files


def _chosen_on_lines(doc: dict) -> list[str]:
    """The "chosen on" table (``transfer.report.protocol``): per arm, the settings the rule selected and on what,
    those the config fixed, and those its runs differ in that no rule selected (flagged)."""
    chosen = doc.get("chosen_on") or {}
    if not chosen:
        return []
    out = ["\nHow each arm's settings were chosen (`transfer.report.protocol`): **selected** by the rule without the "
           "scored log, over the sweep's grid; **fixed** in the config, one value in every counted run (not selected by "
           "the protocol: held out only if the config fixed it before any scored log was read); **not selected, "
           "varying**: the runs differ in it and no rule chose between them (flagged above).\n",
           "| arm | selected (chosen on) | fixed in the config | not selected, varying |", "|---|---|---|---|"]

    def short(fixed: dict) -> str:
        keep = {k: v for k, v in fixed.items() if not k.startswith(("learner.dtype", "adviser.learner.dtype"))}
        return ", ".join(f"`{k}`={v}" for k, v in sorted(keep.items())) or "–"

    for key, c in chosen.items():
        sel = "; ".join(f"`{h}`: {rule}" for h, rule in c["selected"].items()) or "–"
        var = "; ".join(f"**`{k}`** ∈ {{{', '.join(v)}}}" for k, v in c["unselected_varying"].items()) or "–"
        out.append(f"| {key} | {sel} | {short(c['fixed'])} | {var} |")
    return out + [""]


def _safety_lines(doc: dict) -> list[str]:
    """The table "Safety settings" (``stats.safety_choice``): per cell and value of its safety settings, the worst AUC
    ratio to from scratch over the validation scenes, the ratio on each, the other settings chosen at it, the chosen
    value marked; a line per cell where none was chosen, with why."""
    cells = {k: c["safety"] for k, c in doc.get("cells", {}).items() if c.get("safety")}
    logs = sorted({lg for s in cells.values() for lg in s["validation_logs"]})
    rows, skipped = [], []
    for key, s in cells.items():
        chosen = stats.hp_text(tuple(s["chosen"].values()), list(s["chosen"])) if s["chosen"] else None
        for value, worst in s["worst"].items():
            mark = (lambda x: f"**{x}**") if value == chosen else (lambda x: x)
            per = [f"{s['per_log'][value][lg]:.3f}" if lg in s["per_log"][value] else "–" for lg in logs]
            others = stats.hp_text(tuple(s["others"][value].values()), list(s["others"][value]))
            rows.append(f"| {key} | {mark(value)} | {mark(f'{worst:.3f}')} | {' | '.join(per)} | {others} | "
                        f"{'yes' if value == chosen else ''} |")
        if s["status"] != stats.CHOSEN:
            skipped.append(f"- {key}: {', '.join(s['settings'])} not chosen on validation scenes ({s['status']}): "
                           "selected by the rules on the scored logs, which the bank covers.")
    if not rows and not skipped:
        return []
    out = ["\nSafety settings: the worst AUC ratio on the validation scenes per value (AUC(arm) / AUC(none) on each "
           "validation log, a scene the bank does not cover: `transfer.log_role=validation`, never scored; the other "
           "settings at each value chosen by the best mean AUC over the validation logs; the chosen value, in bold, "
           "has the smallest worst ratio, and every rule selects only among the arm's configurations at it).\n"]
    if rows:
        out += ["| arm | value | worst ratio | " + " | ".join(logs) + " | other settings at it | chosen |",
                "|---|---|---|" + "---|" * len(logs) + "---|---|", *rows, ""]
    return out + skipped + ([""] if skipped else [])


def _wrap(title: str) -> str:
    """A figure title on lines of at most 90 characters (a long sweep title ran off the figure), words kept whole."""
    return textwrap.fill(title, 90, break_on_hyphens=False)


def _profile(pts: list) -> tuple[list, list]:
    """Sensitivity points along alpha: where other settings were swept too (the bank's grid), the best point per alpha
    (the lowest mean AUC among those with one), and the short names of the settings it is the best over."""
    over = sorted({stats.hp_name(h) for p in pts for h in p
                   if h.startswith(("learner.", "adviser.")) and h != "learner.alpha"
                   and len({stats.hp_value(q.get(h)) for q in pts}) > 1})
    best = {}
    for p in pts:
        a, auc = p["learner.alpha"], p["auc"]
        score = auc if auc is not None and np.isfinite(auc) else np.inf
        if a not in best or score < best[a][0]:
            best[a] = (score, p)
    return [best[a][1] for a in sorted(best)], over


def _best_table(doc: dict, swept) -> pd.DataFrame | None:
    """Per cell the value with the lowest mean AUC over the real logs, among the values complete on every one of the
    cell's real logs (a value that failed on one log is not a candidate)."""
    if not swept:
        return None
    rows = []
    for key, pts in doc.get("sensitivity", {}).items():
        if not pts:
            continue
        full = [p for p in pts if p.get("complete", True) and p["auc"] is not None and np.isfinite(p["auc"])]
        n_out = len(pts) - len(full)
        if full:
            b = min(full, key=lambda p: p["auc"])
            rows.append({"cell": key, **{stats.hp_name(h): b.get(h) for h in swept}, "auc_nrmse": b["auc"],
                         "ci_low": b["ci_low"], "ci_high": b["ci_high"], "n_logs": b["n_logs"],
                         "values_left_out": n_out})
        else:
            rows.append({"cell": key, **{stats.hp_name(h): np.nan for h in swept}, "auc_nrmse": np.nan,
                         "ci_low": np.nan, "ci_high": np.nan, "n_logs": 0, "values_left_out": n_out})
    return pd.DataFrame(rows) if rows else None
