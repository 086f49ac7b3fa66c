"""What the MLflow UI shows of the runs: where each kind of run goes, the experiments' descriptions, saved views, links.

An experiment's default view holds only runs that compare with each other:

* ``<experiment>`` -- one run per job, the scored ``real`` stage of the transfer family (the main run of the others):
  the comparable runs, with summary metrics (``auc_nrmse_mean``, ``nrmse_mean``, ``jumpstart_nrmse_mean``);
* ``<experiment>/stages`` -- what those runs were made from (``simulate``, ``adviser``, ``calibrate``) and the nested
  leave-one-out ``selection`` runs (``stage=real`` with a ``selection_for`` tag), linked to them by the ``sweep``
  and ``setting`` tags and the real run's ``advisers`` tag (the advisers' keys);
* ``<experiment>/reports`` -- one report run per sweep (``python -m transfer.report``), updated when re-reported.

A saved view is an experiment tag ``mlflow.sharedViewState.<id>`` holding ``{"name", "createdAt", "updatedAt",
"state"}``, ``state`` the JSON of the runs page's search facets and UI state (columns, grouping); MLflow's UI lists it
under *Views* and opens it at ``#/experiments/<id>/runs?viewStateShareKey=<id>``.  The ``workflowType`` URL
parameter makes the UI open in its model-training mode (MLflow 3.18 takes the mode from it or from its GenAI / Model
training switch, not from the experiment's kind tag, which is set too).
"""
from __future__ import annotations

import hashlib
import json
import re
import sys
import time
from pathlib import Path
from typing import Iterable, Mapping, Sequence

__all__ = ["STAGES", "REPORTS", "SUMMARY_METRICS", "experiment_tags", "stages_note", "reports_note", "view_tag",
           "sweep_view", "view_id", "ui_base", "ui_command", "run_link", "view_link", "report_command", "next_steps",
           "experiment_note", "NOTE_SHA_TAG", "publish", "scored_tag", "rel_path"]

STAGES, REPORTS = "stages", "reports"
#: The per-run means over the evaluated GVFs that make runs comparable at a glance (``experiments.common``).
SUMMARY_METRICS = ("auc_nrmse_mean", "nrmse_mean", "jumpstart_nrmse_mean")
VIEW_PREFIX = "mlflow.sharedViewState."
NOTE_SHA_TAG = "transfer.note_sha"  # the hash of the description this framework last wrote (so a user's edit stays)
NOTE_HEAD_TAG = "transfer.note_head"  # the fixed part of it
REPORTS_TAG = "transfer.reports"  # the latest reports: [[sweep, report link, view link]], newest first
ML_MODE = "workflowType=machine_learning"
DEFAULT_PORT = 5000


def _sha(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def experiment_note(name: str, description: str, family: str) -> str:
    """The description of an experiment of comparable runs (Markdown); :func:`publish` puts the latest reports above."""
    what = f"**{name}**" + (f": {description}" if description else "")
    if family in ("transfer", "smoke"):
        body = [
            what + ". **Compare the arms:** *Views* ▾ → a sweep (its runs grouped by arm, averaged over seeds), or "
            "*Group by* ▾ → `arm` with the *Columns* `auc_nrmse_mean` (the area under the NRMSE learning curve, "
            "mean over the GVFs: lower learns faster), `nrmse_mean` (the final error), `jumpstart_nrmse_mean` (the "
            "error over the first seconds).",
            "One run per job: an arm (how the real GVFs use the simulator's advisers) learning on one real log at one "
            "step size and seed (tags `arm`, `real_log`, `seed`, `sweep`; params `learner.*`). The paired comparison, "
            "with intervals over logs, is a sweep's report (`python -m transfer.report SWEEP`), its run in the "
            f"experiment `{name}/{REPORTS}` (`auc_ratios.png`, `learning_curves.png`, `report.md`). What these runs "
            f"were made from (simulated sessions, advisers, nested selection runs) is in `{name}/{STAGES}`, tagged "
            "with the same `sweep`.",
        ]
    else:
        body = [what + ". One run per job; `auc_nrmse_mean` (the area under the NRMSE learning curve, mean over the "
                "GVFs) and `nrmse_mean` (the final error) compare them; per GVF: `nrmse/<gvf>`, `auc_nrmse/<gvf>`."]
    return "\n\n".join(body)


def _with_reports(head: str, reports: Sequence[Sequence[str]]) -> str:
    """The latest reports (``[sweep, report link, view link]``, newest first), then ``head``."""
    if not reports:
        return head
    return ("**Reports** (the answer; newest first): " +
            "; ".join(f"[{s}]({r}) ([its runs by arm]({v}))" for s, r, v in reports) + "\n\n" + head)


def stages_note(main: str) -> str:
    return (f"The stages behind the runs of `{main}`, not comparable with each other (filter by `tags.stage`): "
            "`simulate` (the simulated sessions, cached: tag `cached`), `adviser` (the advisers trained on them, "
            "registered as models), `calibrate`, and the nested leave-one-out selection runs (`stage=real` with "
            "`selection_for`, which the report reads). They carry the `sweep`, `arm`, `seed` and `setting` tags of "
            "the job that made them; a real run's `advisers` tag holds its advisers' keys (`adviser_key`).")


def reports_note(main: str) -> str:
    return (f"One run per report of a sweep of `{main}` (`python -m transfer.report SWEEP`; running it again updates "
            "the sweep's run): `transfer/auc_ratio/<arm>` (the headline: AUC(arm) / AUC(none), leave-one-log-out), "
            "the other rules and transfer metrics, and the artifacts `report/auc_ratios.png`, "
            "`report/learning_curves.png`, `report/report.md`.")


def experiment_tags(note: str) -> dict:
    """The tags a new experiment gets: its description, and the hash that marks it as written here (with the
    description's fixed part, to which :func:`publish` appends the latest reports)."""
    return {"mlflow.note.content": note, NOTE_SHA_TAG: _sha(note), NOTE_HEAD_TAG: note}


def view_id(sweep: str) -> str:
    """The saved view of a sweep's runs: ``sweep-<name>`` (characters outside ``[A-Za-z0-9_-]`` replaced, with a hash
    of the name then)."""
    slug = re.sub(r"[^A-Za-z0-9_\-]", "_", sweep)[:80]
    return f"sweep-{slug}" + ("" if slug == sweep else f"-{_sha(sweep)[:6]}")


def scored_tag(sweep: str) -> str:
    """The run tag (value "1") by which a sweep's report marks the runs it scored each arm with under
    leave-one-log-out (the sweep's view shows those when a step size is swept)."""
    return f"loo/{sweep}"


def sweep_view(sweep: str, group_by: Sequence[tuple[str, str]], arms: Iterable[str] = (),
               params: Sequence[str] = (), scored: str | None = None) -> dict:
    """The runs page state of a sweep: its runs on real logs (``scored``: only those with that tag, see
    :func:`scored_tag`), grouped by ``group_by`` (``(mode, key)``: ``("tag", "arm")``, ``("param", "learner.alpha")``;
    averaged), the groups of ``arms`` collapsed (one row per group), the summary metrics, ``real_log``, ``seed`` and
    ``params`` as columns."""
    cols = [f"metrics.`{m}`" for m in SUMMARY_METRICS] + [f"params.`{p}`" for p in params] + \
        ["tags.`real_log`", "tags.`seed`"]
    widths = {"attributes.`Run Name`": 240, **{f"metrics.`{m}`": 170 for m in SUMMARY_METRICS}}
    keys = [{"mode": mode, "groupByData": key} for mode, key in group_by]
    flt = f"tags.`sweep/{sweep}` = '1' and tags.log_role = 'real'" + (f" and tags.`{scored}` = '1'" if scored else "")
    return {"searchFilter": flt, "orderByKey": "attributes.start_time", "orderByAsc": False,
            "startTime": "ALL", "lifecycleFilter": "Active", "modelVersionFilter": "All Runs", "datasetsFilter": [],
            "selectedColumns": cols, "columnOrder": ["attributes.`Run Name`", *cols], "columnWidths": widths,
            "groupBy": {"aggregateFunction": "average", "groupByKeys": keys} if keys else None,
            "groupsExpanded": {f"tag.arm.{a}": False for a in arms} if len(keys) == 1 else {}}


def view_tag(vid: str, name: str, state: Mapping, created_ms: int | None = None) -> tuple[str, str]:
    """The experiment tag (key, value) of a saved view."""
    now = int(time.time() * 1000)
    return VIEW_PREFIX + vid, json.dumps({"name": name, "createdAt": created_ms or now, "updatedAt": now,
                                          "state": json.dumps(state)})


# ------------------------------------------------------------------------------------------ links and commands
def _rel(p: Path) -> str:
    try:
        return str(p.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(p)


def rel_path(p) -> str:
    """A path as the console shows it: relative to the working directory when it lies below it."""
    return _rel(Path(p))


def ui_base(tracking_uri: str, port: int = DEFAULT_PORT) -> str:
    """The UI's address: the tracking server itself, or ``mlflow ui``'s default on this machine."""
    return tracking_uri.rstrip("/") if tracking_uri.startswith(("http://", "https://")) else \
        f"http://127.0.0.1:{port}"


def ui_command(tracking_uri: str, port: int = DEFAULT_PORT) -> str | None:
    """The command that serves the UI of a local store (None for a tracking server: it is its own UI)."""
    if tracking_uri.startswith(("http://", "https://")):
        return None
    store = tracking_uri
    if tracking_uri.startswith("sqlite:///"):
        store = "sqlite:///" + _rel(Path(tracking_uri[len("sqlite:///"):]))
    exe = Path(sys.executable).with_name("mlflow")
    cmd = _rel(exe) if exe.exists() else f"{_rel(Path(sys.executable))} -m mlflow"
    # one worker: a personal dashboard needs no more, and it starts where uvicorn's supervisor would give up on
    # slow-starting workers (a loaded 2-core machine)
    return f"{cmd} ui --backend-store-uri {store} --workers 1" + (f" --port {port}" if port != DEFAULT_PORT else "")


def run_link(experiment_id: str, run_id: str) -> str:
    return f"#/experiments/{experiment_id}/runs/{run_id}?{ML_MODE}"


def view_link(experiment_id: str, vid: str) -> str:
    return f"#/experiments/{experiment_id}/runs?{ML_MODE}&viewStateShareKey={vid}"


def report_command(target: str, tracking_uri: str | None = None, out: Path | None = None,
                   extra: Sequence[str] = ()) -> str:
    """The command that makes (or updates) the report of ``target`` again, from this working directory (``extra``:
    more arguments, as they are)."""
    parts = [_rel(Path(sys.executable)), "-m", "transfer.report", _shell(target)]
    if tracking_uri:
        parts += ["--tracking-uri", _shell(tracking_uri)]
    if out:
        parts += ["--out", _shell(_rel(Path(out)))]
    return " ".join(parts + [_shell(str(x)) for x in extra])


def _shell(s: str) -> str:
    return s if re.fullmatch(r"[\w.\-/:=+,@%]+", s) else "'" + s.replace("'", "'\\''") + "'"


def next_steps(tracking_uri: str, report_md: Path, again: str, links: Mapping[str, str] = (),
               port: int = DEFAULT_PORT) -> list[str]:
    """The lines that end a report on the console: where the report is, how to open the dashboard and what to open in
    it (``links``: label -> ``#/...`` link), how to make the report again."""
    base = ui_base(tracking_uri, port)
    cmd = ui_command(tracking_uri, port)
    out = [f"report: {_rel(Path(report_md))}  (report.json, csv, plots beside it)",
           f"dashboard: {cmd}   then open {base}" if cmd else f"dashboard: the tracking server, {base}"]
    width = max((len(k) for k in links), default=0)
    out += [f"  {label + ':':<{width + 1}} {base}/{link}" for label, link in dict(links).items()]
    out.append(f"report again: {again}")
    return out


# ------------------------------------------------------------------------------------------ after a report
def publish(main, reports, sweep: str, report_run_id: str, group_by: Sequence[tuple[str, str]], arms: Iterable[str],
            params: Sequence[str] = (), keep: int = 5, scored_tag: str | None = None) -> dict:
    """After a report: the sweep's saved view in the experiment of comparable runs (``main``, a Tracker) and the
    report among the latest ones in its description -- unless someone edited the description (its hash differs
    from the one written here last), which is then left as it is.  ``scored_tag``: the view shows only the runs with
    that tag (those the report scored each arm with, :func:`scored_tag`).  Returns the links (label -> ``#/...``)."""
    vid = view_id(sweep)
    tags = main.experiment_tags()
    old = tags.get(VIEW_PREFIX + vid)
    created = json.loads(old).get("createdAt") if old else None
    name = f"{sweep}: by " + " × ".join(k for _, k in group_by) + (
        ", at the step sizes chosen leave-one-log-out" if scored_tag else "")
    key, value = view_tag(vid, name, sweep_view(sweep, group_by, arms, params, scored_tag), created)
    new = {key: value}
    links = {"the runs of this sweep, by arm": view_link(main.experiment_id, vid),
             "its report run": run_link(reports.experiment_id, report_run_id)}
    listed = json.loads(tags.get(REPORTS_TAG, "[]"))
    listed = ([[sweep, links["its report run"], links["the runs of this sweep, by arm"]]] +
              [r for r in listed if r[0] != sweep])[:keep]
    new[REPORTS_TAG] = json.dumps(listed)
    note = tags.get("mlflow.note.content")
    if note is None or _sha(note) == tags.get(NOTE_SHA_TAG):  # absent, or as written here: rewrite
        head = tags.get(NOTE_HEAD_TAG) or experiment_note(main.experiment, "", "transfer")
        note = _with_reports(head, listed)
        new.update({"mlflow.note.content": note, NOTE_SHA_TAG: _sha(note), NOTE_HEAD_TAG: head})
    main.set_experiment_tags(new)
    return links
