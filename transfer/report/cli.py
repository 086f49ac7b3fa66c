"""``python -m transfer.report EXPERIMENT_OR_SWEEP``: query, build, render, log the report run, print the table and
the dashboard's links (:func:`report`, :func:`main`)."""
from __future__ import annotations

import argparse
import logging
import os
from pathlib import Path

import numpy as np
import pandas as pd

from transfer.infra import dashboard
from transfer.infra.locks import locked
from transfer.infra.tracking import Tracker, resolve_uri, sweep_tag
from transfer.report import stats
from transfer.report.answer import answer
from transfer.report.build import build_report
from transfer.report.diagnostics import ZERO_SHOT
from transfer.report.query import runs_table
from transfer.report.render import REPORT_JSON_KEYS, write_report
from transfer.sim2real.arms import BASELINE

log = logging.getLogger(__name__)

__all__ = ["report", "main", "answer_lines", "safety_lines"]


def report(target: str, tracking_uri: str = "sqlite:///runs/mlflow.db", out_root: Path = Path("runs/reports"),
           log_to_mlflow: bool = True, smooth_s: float = stats.SMOOTH_S, title: str | None = None, kind: str = "",
           command: str = "") -> tuple[pd.DataFrame, dict, Path]:
    """Report ``target`` (an experiment or a sweep): ``(table, metrics, out_dir)``; with ``log_to_mlflow`` the
    table's ``attrs["dashboard"]`` holds the report run's id and the UI links (``transfer.infra.dashboard.publish``).
    ``title``: report.md's heading (default: the target); ``kind``: what the logs are ("real", "surrogate"), for the
    answer's sentence; ``command``: how the report was made, under its figure.  ``attrs["answer"]``: the answer
    (:mod:`transfer.report.answer`)."""
    from mlflow.tracking import MlflowClient  # heavy (seconds to import): only a report pays it

    uri = resolve_uri(tracking_uri)
    runs = runs_table(uri, target)
    client = MlflowClient(tracking_uri=uri)
    df, metrics, doc = build_report(runs, client, smooth_s)
    out_dir = Path(out_root) / target
    with locked(out_dir):  # one report of a target at a time: its files, its one report run
        files = write_report(df, doc, out_dir, title or target, kind, command, target=target)
        if log_to_mlflow:
            df.attrs["dashboard"] = _log_report(client, uri, runs, df, doc, target, metrics, files)
    df.attrs["answer"] = answer(df, doc, title or target, kind)
    return df, metrics, out_dir


def _run_note(df: pd.DataFrame, target: str, max_rows: int = 30) -> str:
    """The report run's description (Markdown, shown on its page): the headline ratio per cell and the sentences."""
    def num(v, fmt="{:.3f}"):
        return fmt.format(v) if isinstance(v, (float, np.floating)) and np.isfinite(v) else "–"

    rows = [r for _, r in df.iterrows() if not (r.arm == BASELINE and r.learner == "fixed")]
    lines = [f"**{target}**: AUC(arm) / AUC(none) of the NRMSE learning curve per real log, at hyperparameters "
             "chosen leave-one-log-out; mean and 95 % t-interval over logs (< 1: the arm learns faster).", "",
             "| cell | AUC ratio | 95 % CI | logs | robot time saved | zero-shot NRMSE | status |",
             "|---|---|---|---|---|---|---|"]
    for r in rows[:max_rows]:
        ci = f"{num(r.auc_ratio_loo_ci_low)}..{num(r.auc_ratio_loo_ci_high)}" \
            if np.isfinite(r.get("auc_ratio_loo_ci_low", np.nan)) else "–"
        saved = num(r.get("robot_time_saved", np.nan), "{:.0%}")
        zs = num(r.get(ZERO_SHOT, np.nan))
        n_zs, n = r.get(f"n_logs_{ZERO_SHOT}", np.nan), r.n_logs
        if zs != "–" and np.isfinite(n_zs) and n_zs < n:
            zs += f" ({int(n_zs)} of {n} logs)"
        lines.append(f"| {r.key} | {num(r.auc_ratio_loo)} | {ci} | {r.n_logs_loo} | {saved} | {zs} | {r.status} |")
    if len(rows) > max_rows:
        lines.append(f"| ... {len(rows) - max_rows} more in report.md | | | | | | |")
    sentences = [s for s in df.get("sentence", pd.Series(dtype=object)).dropna()]
    if sentences:
        lines += [""] + [f"- {s}." for s in sentences[:max_rows]]
    lines += ["", "Plots and the full tables: *Artifacts* → `report/auc_ratios.png`, `report/learning_curves.png`, "
                  "`report/zero_shot_vs_ratio.png`, `report/report.md`."]
    return "\n".join(lines)[:7900]


def _main_experiment(client, runs: pd.DataFrame) -> str:
    """The experiment of the compared runs (the scoring ones; the nested selection runs are in its stages)."""
    scoring = runs[runs.selection_for == ""] if (runs.selection_for == "").any() else runs
    name = client.get_experiment(scoring.experiment_id.mode().iloc[0]).name
    suffix = f"/{dashboard.STAGES}"
    return name[:-len(suffix)] if name.endswith(suffix) else name


def _log_report(client, uri: str, runs: pd.DataFrame, df: pd.DataFrame, doc: dict, target: str, metrics: dict,
                files: list) -> dict:
    """Make or update the report run of ``target``; publish the sweep's view and the report in the experiment of the
    compared runs.  Returns ``{"run_id", "experiment_id", "links"}``."""
    main = Tracker(uri, _main_experiment(client, runs))
    reports = main.companion(dashboard.REPORTS, dashboard.experiment_tags(dashboard.reports_note(main.experiment)))
    old = [r for r in reports.find_runs("tags.stage = 'report'") if r.data.tags.get("report_for") == target]
    rev = int(old[0].data.tags.get("report_revision", "0")) + 1 if old else 0
    tags = {"stage": "report", "report_for": target, "sweep": target, sweep_tag(target): "1",
            "report_revision": str(rev)}
    with reports.run(f"report·{target}", tags, run_id=old[0].info.run_id if old else None) as run:
        stale = {}
        if old:
            stale = {k: float("nan") for k in old[0].data.metrics if k not in metrics}  # cells no longer reported
            try:
                run.delete_artifacts("report")
            except Exception as e:  # an artifact store that cannot delete: the new files overwrite the old
                log.warning("report run %s: could not remove its old artifacts (%s); overwriting them",
                            run.run_id, e)
        run.log_metrics({**stale, **metrics}, step=rev)
        for f in files:
            run.log_artifact(f, "report")
        run.set_tags({"mlflow.note.content": _run_note(df, target)})
    # with a swept step size the sweep's view shows the runs each arm is scored at (leave-one-log-out), by arm: its
    # averages are the report's AUC per arm; with nothing swept, every real run of the sweep, by arm
    scored = _mark_scored(client, runs, doc, target) if doc.get("swept") else None
    group = [("tag", "arm")]
    if df.learner.nunique() > 1:
        group.append(("param", "learner.step_size"))
    if df.setting.nunique() > 1:
        group.insert(0, ("tag", "setting"))
    links = dashboard.publish(main, reports, target, run.run_id, group, sorted(set(df.arm)),
                              params=list(doc.get("swept", [])), scored_tag=scored)
    return {"run_id": run.run_id, "experiment_id": reports.experiment_id, "links": links}


def _mark_scored(client, runs: pd.DataFrame, doc: dict, target: str) -> str:
    """Tag (:func:`transfer.infra.dashboard.scored_tag`) the runs the report scored each arm with under
    leave-one-log-out, on every log where it was scored; untag those a former report of ``target`` marked and this
    one does not.  Returns the tag."""
    tag = dashboard.scored_tag(target)
    keep = {i for cell in doc["cells"].values() for log, used in cell["runs_used"].get("loo", {}).items()
            if cell["log_status"]["loo"].get(log, {}).get("status") == stats.SCORED for i in used["scored"]}
    experiments = sorted(set(runs.experiment_id.astype(str)))
    had = {r.info.run_id for r in client.search_runs(experiments, f"tags.`{tag}` = '1'", max_results=50000)}
    for run_id in sorted(had - keep):
        client.delete_tag(run_id, tag)
    for run_id in sorted(keep - had):
        client.set_tag(run_id, tag, "1")
    return tag


PRINT_COLS = ["arm", "sim_domain", "learner", "n_logs", "n_seeds", "selected_loo", "auc_nrmse", "auc_ratio_loo",
              "auc_ratio_loo_ci_low", "auc_ratio_loo_ci_high", "n_logs_loo", "auc_ratio_sim", "n_logs_sim",
              "auc_ratio_oracle", "n_logs_oracle", "robot_time_saved", "saving_bound", ZERO_SHOT,
              f"n_logs_{ZERO_SHOT}", "status"]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m transfer.report", description=__doc__,
                                epilog=REPORT_JSON_KEYS, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("target", help="an MLflow experiment name (e.g. create_transfer) or a sweep id (transfer.sweep)")
    p.add_argument("--tracking-uri", default="sqlite:///runs/mlflow.db")
    p.add_argument("--out", type=Path, default=Path("runs/reports"), help="reports go to OUT/TARGET/")
    p.add_argument("--no-log", action="store_true", help="do not log a summary run to MLflow")
    p.add_argument("--smooth-s", type=float, default=stats.SMOOTH_S,
                   help="seconds over which learning curves are smoothed for the time to threshold (default: "
                        "%(default)s, about one turn of the spinning robots)")
    p.add_argument("--title", help="report.md's heading and the figures' titles (default: the target)")
    p.add_argument("--kind", default="", choices=["", "real", "surrogate"],
                   help="what the logs are, said in the answer's sentence (make run: real or surrogate)")
    p.add_argument("--answer", action="store_true",
                   help="end on the answer instead of the full table: one row per arm (AUC ratio at the LOO step "
                        "size, its 95 %% interval over logs, the worst log), one sentence, the figure and the report")
    a = p.parse_args(argv)
    os.environ.setdefault("MLFLOW_CONFIGURE_LOGGING", "false")  # MLflow's INFO lines are not this command's output
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    default_uri, default_out = p.get_default("tracking_uri"), p.get_default("out")
    extra = [x for flag, value in (("--title", a.title), ("--kind", a.kind)) if value for x in (flag, value)]
    again = dashboard.report_command(a.target, a.tracking_uri if a.tracking_uri != default_uri else None,
                                     a.out if a.out != default_out else None, extra + (["--answer"] if a.answer else
                                                                                       [])) + \
        (" --no-log" if a.no_log else "")
    df, metrics, out_dir = report(a.target, a.tracking_uri, a.out, not a.no_log, a.smooth_s, a.title, a.kind, again)
    links = df.attrs.get("dashboard", {}).get("links", {})
    steps = dashboard.next_steps(resolve_uri(a.tracking_uri), out_dir / "report.md", again, links)
    if a.answer:
        print("\n".join(steps[1:] + [""] + answer_lines(df.attrs["answer"], out_dir, df.attrs.get("doc"))))
        return 0
    pd.set_option("display.width", 200)
    for setting, g in df.groupby("setting"):
        print(f"{setting}:")
        print(g[[c for c in PRINT_COLS if c in g]].to_string(index=False, float_format="%.3f"))
        for s in g.get("sentence", pd.Series(dtype=object)).dropna():
            print(f"  {s}")
        for line in safety_lines(df.attrs.get("doc"), list(g.key)):
            print(f"  {line}")
    print("\n".join(steps))
    return 0


def safety_lines(doc: dict | None, keys=None) -> list[str]:
    """One line per cell (of ``keys``, default all) whose safety setting was chosen by its worst case on the
    validation scenes: ``safe: scratch_prior=0.99 chosen by the worst case on the validation scenes A, B``."""
    cells = (doc or {}).get("cells", {})
    out = []
    for key in cells if keys is None else keys:
        said = stats.safety_text(cells.get(key, {}).get("safety") or {})
        if said:
            out.append(f"{key}: {said}")
    return out


def answer_lines(the, out_dir: Path, doc: dict | None = None) -> list[str]:
    """The end of ``--answer``: what the table is, the table, the sentence, the safety settings chosen on validation
    scenes (``doc``: the report document), the figure's and the report's paths."""
    lines = [f"{the.title}: AUC ratio = area under the NRMSE learning curve, arm / from scratch (below 1: learns "
             "faster), each arm at its settings selected leave-one-log-out (the rest fixed by the config: report.md, "
             "\"How each arm's settings were chosen\")", *the.table(), the.sentence, *safety_lines(doc)]
    fig = out_dir / "ratios_per_log.png"
    if fig.exists():
        lines.append(f"figure: {dashboard.rel_path(fig)}  (the ratio per arm and log)")
    lines.append(f"report: {dashboard.rel_path(out_dir / 'report.md')}")
    return lines
