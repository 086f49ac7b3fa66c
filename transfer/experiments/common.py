"""The pieces every topology experiment combines once it has a signal table: build the topology, learn online,
evaluate against the ideal, write the outputs (predictions, plots, config, ``summary.json``) and log the MLflow run.

:func:`run_topology_experiment` is the plain composition (the pulse and create_multilayer experiments); the transfer
experiment combines the same pieces around its own topology and learners."""
from __future__ import annotations

import functools
import json
import logging
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
import pandas as pd
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import OmegaConf
from omegaconf.errors import OmegaConfBaseException

from gvf.evaluation import ideal_prediction, learning_curve, nrmse, summarize_curve, valid_mask
from gvf.topology import Topology, TopologyResult
from irobot.provenance import git_commit
from transfer.infra import dashboard
from transfer.infra.plots import plot_learning_curves, plot_predictions
from transfer.infra.resume import resume_tags
from transfer.infra.tracking import Tracker, flatten, sweep_tag, tracker_from

log = logging.getLogger(__name__)

__all__ = ["build_topology", "learn", "Learned", "evaluate", "checkpoints_of", "run_tags", "write_outputs",
           "log_results", "log_outcome", "run_topology_experiment", "tracker_for", "stage_tracker", "sweep_name",
           "run_name", "run_params", "summary_means", "gvf_table"]

FILE_ONLY = {"console": False}  # ``extra`` of a log record kept out of the console (transfer.infra.console)


def build_topology(cfg, recorded, signal_ranges) -> Topology:
    topo = OmegaConf.to_object(cfg.topology)
    learner = OmegaConf.to_object(cfg.learner)
    return Topology(topo.layers, recorded=recorded, signal_ranges=signal_ranges, learner=learner,
                    feature_defaults=OmegaConf.to_container(cfg.features))


@dataclass
class Learned:
    result: TopologyResult
    seconds: float

    @property
    def Y(self) -> np.ndarray:
        return self.result.predictions

    def metrics(self) -> dict:
        """Clipped-input shares per layer/signal and the learning speed in steps per second."""
        T = self.Y.shape[0]
        out = {f"clipped/{k}": v / T for k, v in self.result.clipped.items()}
        out["perf/steps_per_s"] = (T - 1) / self.seconds if self.seconds > 0 else float("nan")
        return out


def learn(topology: Topology, table: Mapping[str, np.ndarray], hordes: list | None = None,
          progress: bool = False) -> Learned:
    """Every layer learns online over the table (``Topology.run``); timed."""
    t0 = time.perf_counter()
    result = topology.run(table, progress=progress, hordes=hordes)
    return Learned(result, time.perf_counter() - t0)


def evaluate(topology: Topology, table: Mapping[str, np.ndarray], Y: np.ndarray, window: int,
             checkpoints: Mapping[str, int], eps_tail: float, only: Sequence[str] | None = None):
    """Per GVF (or only the named ones): ideal, mask, learning curve, summaries; ``checkpoints`` maps a label to a
    step.  Returns (metrics, per-GVF details)."""
    T = Y.shape[0]
    col = {n: i for i, n in enumerate(topology.names)}
    metrics, details = {}, {}
    for j, g in enumerate(topology.gvfs):
        if only is not None and g.name not in only:
            continue
        c = Y[:, col[g.target]] if g.target in col else np.asarray(table[g.target], dtype=np.float64)
        ideal = ideal_prediction(c, g.gamma, g.form)
        mask = valid_mask(T, g.gamma, eps_tail)
        curve = learning_curve(Y[:, j], ideal, mask, window)
        s = summarize_curve(curve, list(checkpoints.values()))
        metrics[f"nrmse/{g.name}"] = nrmse(Y[:, j], ideal, mask, start=T // 2, scale=curve.scale)
        metrics[f"auc_nrmse/{g.name}"] = s["auc"]
        metrics[f"steps_to_10pct/{g.name}"] = s["steps_to_10pct"]
        for label, step in checkpoints.items():
            if f"at_{int(step)}" in s:
                metrics[f"nrmse_at_{label}/{g.name}"] = s[f"at_{int(step)}"]
        details[g.name] = {"signal": c, "ideal": ideal, "mask": mask, "curve": curve, "target": g.target}
    return metrics, details


def checkpoints_of(cfg) -> dict:
    """The evaluation checkpoints of ``cfg.evaluation.checkpoints`` (steps), labelled by their step."""
    return {str(int(c)): int(c) for c in cfg.evaluation.checkpoints}


def sweep_name(cfg) -> str:
    """The sweep a job belongs to: ``transfer.sweep`` if set, else the Hydra multirun folder's name, else "single"."""
    explicit = OmegaConf.select(cfg, "transfer.sweep")
    if explicit:
        return str(explicit)
    try:
        hc = HydraConfig.get()
        if hc.mode == RunMode.MULTIRUN:
            return Path(hc.sweep.dir).name
    except ValueError:  # no Hydra run (a test calling run(cfg) in-process)
        pass
    return "single"


#: The trackers this process made (:func:`tracker_for`), by store, experiment and settings: the jobs of a sweep that one
#: process runs (the joblib launcher's workers run many) open the store and look the experiment up once.
_trackers: dict = {}


def tracker_for(cfg, name: str | None = None) -> Tracker:
    """The Tracker of ``cfg.tracking`` for this experiment (or ``name``): the experiment of comparable runs, described
    (``transfer.infra.dashboard``) when it is created.  One per process and store (a sqlite store that has gone from
    disk since is opened again)."""
    settings = OmegaConf.to_object(cfg.tracking)
    exp = settings.experiment_name or name or cfg.experiment.name
    note = dashboard.experiment_note(exp, str(cfg.experiment.description), str(cfg.experiment.family))
    key = (str(Path.cwd()), settings.uri, exp, settings.artifact_root, settings.enabled, settings.retries, note)
    tracker = _trackers.get(key)
    if tracker is None or not _store_exists(tracker):
        tracker = _trackers[key] = tracker_from(settings, exp, dashboard.experiment_tags(note))
    return tracker


def _store_exists(tracker: Tracker) -> bool:
    uri = tracker.uri or ""
    return not uri.startswith("sqlite:///") or Path(uri[len("sqlite:///"):]).exists()


def stage_tracker(tracker: Tracker) -> Tracker:
    """Where the runs go that a job's comparable run is made from, or that select for it: ``<experiment>/stages``."""
    return tracker.companion(dashboard.STAGES, dashboard.experiment_tags(dashboard.stages_note(tracker.experiment)))


#: Overrides that never name what a run differs in: where output goes, how it is tracked, the sweep itself, the
#: experiment (it is the MLflow experiment), the seed and the arm (every name has them).
_NAMELESS = ("hydra", "experiment", "seed", "adviser", "adviser.arm", "transfer.sweep", "progress", "resume", "paths",
             "tracking", "plot")
_SYMBOL = {"learner.alpha": "α", "learner.lam": "λ"}


def _job_overrides() -> tuple[list, bool]:
    """This job's overrides (Hydra's parsed ``Override``s) that name a difference, and whether they come from a
    sweep (then only the swept ones, with all their values, from the sweep's ``multirun.yaml``)."""
    try:
        hc = HydraConfig.get()
    except ValueError:  # no Hydra run (a test calling run(cfg) in-process)
        return [], False
    keep = lambda o: not any(o.key_or_group == k or o.key_or_group.startswith(k + ".") or  # noqa: E731
                             o.key_or_group.startswith(k + "/") for k in _NAMELESS)
    if hc.mode == RunMode.MULTIRUN:
        for folder in (Path(hc.runtime.output_dir).parent, Path(hc.sweep.dir)):
            f = folder / "multirun.yaml"
            if f.exists():
                return [o for o in _sweep_overrides(str(f), f.stat().st_mtime_ns) if keep(o)], True
        return [], True
    return [o for o in _parser().parse_overrides(list(hc.overrides.task)) if keep(o)], False


@functools.lru_cache(maxsize=1)
def _parser():
    from hydra.core.override_parser.overrides_parser import OverridesParser  # heavy: only a job that names its run


    return OverridesParser.create()


@functools.lru_cache(maxsize=8)
def _sweep_overrides(path: str, mtime_ns: int) -> tuple:
    """The swept overrides of a sweep's ``multirun.yaml`` (parsed once per process: every job of the sweep reads the
    same file)."""
    task = OmegaConf.load(path).hydra.overrides.task
    return tuple(o for o in _parser().parse_overrides(list(task)) if o.is_sweep_override())


def _stem_prefix(paths) -> str:
    """The common prefix of the file stems, cut at a '_' or '-' (``LightBump_`` of ``LightBump_R3_wall_1`` ...)."""
    stems = [Path(p).stem for p in paths]
    if len(set(stems)) < 2:
        return ""
    pre = stems[0]
    for s in stems[1:]:
        while not s.startswith(pre):
            pre = pre[:-1]
    cut = max(pre.rfind("_"), pre.rfind("-"))
    return pre[:cut + 1] if cut >= 0 else ""


def run_name(cfg, lead: str, selection_for: str = "") -> str:
    """A short run name that shows what differs: ``lead`` (the arm, or the experiment), then what the sweep varies
    (in a single run: what the command line set) but the seed, then the seed -- ``frozen·R3_wall_1·α0.3·s0``.  Real
    logs by their file stem (without the prefix the sweep's logs share), ``learner.alpha``/``lam`` as α/λ, a config
    group by its option, anything else as ``key=value``; ``selection_for``: a nested selection run's held-out log.
    ``tracking.run_name`` replaces it."""
    if cfg.tracking.get("run_name"):
        return str(cfg.tracking.run_name) + (f"·for:{Path(selection_for).stem}" if selection_for else "")
    parts = [lead]
    overrides, _ = _job_overrides()
    for o in overrides:
        key = o.key_or_group
        if key == "real.path":
            values = list(o.sweep_string_iterator()) if o.is_sweep_override() else [o.get_value_element_as_str()]
            pre = _stem_prefix(values)
            parts.append(Path(str(cfg.real.path)).stem[len(pre):] if pre else Path(str(cfg.real.path)).stem)
            continue
        value = OmegaConf.select(cfg, key.replace("/", "."), default=None) if o.is_sweep_override() else             o.get_value_element_as_str()
        if key in _SYMBOL:
            parts.append(f"{_SYMBOL[key]}{OmegaConf.select(cfg, key)}")
        elif "." not in key:  # a config group (learner=autostep, sim/domain=calibrated): its option
            choice = _choice(key)
            parts.append(choice if choice else f"{key}={value}")
        else:
            text = str(value)
            parts.append(f"{key.rsplit('.', 1)[-1]}={Path(text).stem if '/' in text else text}")
    parts.append(f"s{cfg.seed}")
    if selection_for:
        parts.append(f"for:{Path(selection_for).stem}")
    return "·".join(parts)


def _choice(group: str) -> str | None:
    try:
        return str(HydraConfig.get().runtime.choices.get(group))
    except ValueError:  # no Hydra run (a test calling run(cfg) in-process)
        return None


_OUTPUT_ONLY = ("hydra", "paths", "tracking", "progress", "resume", "plot")  # where output goes, not what was run


def _learner_params(node: dict) -> dict:
    """A learner's settings without those of the step-size rule or algorithm it does not use."""
    node = dict(node)
    if node.get("step_size") != "autostep":
        node.pop("meta_rate", None)
        node.pop("tau", None)
    if node.get("algorithm") != "gtd":
        node.pop("beta", None)
    return node


def run_params(cfg, arm=None) -> dict:
    """The params of a job's comparable run: the resolved config (config.yaml keeps all of it) without what does not
    apply to it -- the output and tracking settings, the parts of other experiment families, and for a transfer
    ``arm`` (``transfer.sim2real.arms.Arm``) the simulator, ensemble, bank and calibration settings of arms it is not, the
    advisers' settings where it has none or loads them (``adviser.uri``), a learner's settings of step-size rules and
    algorithms it does not use."""
    c = OmegaConf.to_container(cfg, resolve=True)
    for k in _OUTPUT_ONLY:
        c.pop(k, None)
    c["learner"] = _learner_params(c["learner"])
    if c["experiment"]["family"] != "reflex_control":  # the reflex and the closed loop apply to control episodes only
        c.pop("reflex", None)
        c.pop("control", None)
    if arm is None:  # a topology experiment
        for k in ("transfer", "adviser", "ensemble_domain") + (() if c["experiment"]["family"] == "pulses" else
                                                               ("pulses",)):
            c.pop(k, None)
        for k in ("sim", "real"):
            if c.get(k) is None:
                c.pop(k, None)
        return flatten(c)
    c.pop("topology", None)
    c.pop("pulses", None)
    T, A = c["transfer"], c["adviser"]
    T.pop("arms", None)  # experiment=smoke's list of arms
    loads = bool(A.get("uri"))
    trains = arm.n_advisers != 0 and not loads and c.get("sim") is not None
    if not trains:
        for k in ("sim_duration_s", "sim_sessions", "session_variation", "calibration"):
            T.pop(k, None)
        c.pop("sim", None)
        c.pop("ensemble_domain", None)
    else:
        if arm.sim_domain == "ensemble":
            c["sim"].pop("domain", None)  # the ensemble's members learn in ensemble_domain instead
        else:
            c.pop("ensemble_domain", None)
        if T["calibration"].get("mode", "none") == "none":
            T["calibration"] = {"mode": "none"}
    if arm.n_advisers == 0:
        c["adviser"] = {"arm": A["arm"]}
    elif loads:
        c["adviser"] = {k: A[k] for k in ("arm", "uri", "tiles")}
    else:
        A.pop("uri", None)
        A["learner"] = _learner_params(A["learner"])
        if arm.n_advisers != "ensemble_size":
            A.pop("ensemble_size", None)
        if not arm.bank:
            A.pop("bank", None)
        elif not (A["bank"].get("grow") or {}).get("enabled", False):
            A["bank"]["grow"] = {"enabled": False}  # a bank that does not grow: its growth settings do not apply
    if c.get("real") is None:
        c.pop("real", None)
    return flatten(c)


def summary_means(metrics: Mapping[str, float]) -> dict:
    """``<metric>_mean``: the mean over the evaluated GVFs of ``nrmse/<gvf>``, ``auc_nrmse/<gvf>`` and
    ``jumpstart_nrmse/<gvf>`` (finite values; those with none left out): one number per run to compare runs by."""
    out = {}
    for prefix in ("nrmse", "auc_nrmse", "jumpstart_nrmse"):
        vals = [float(v) for k, v in metrics.items() if k.startswith(prefix + "/") and np.isfinite(v)]
        if vals:
            out[f"{prefix}_mean"] = float(np.mean(vals))
    return out


def run_tags(cfg, extra: Mapping[str, str] | None = None) -> dict:
    """The tags of a job's main run: what it is, which sweep it belongs to, and its resume identity."""
    sweep = sweep_name(cfg)
    return {"experiment": cfg.experiment.name, "family": cfg.experiment.family, "seed": str(cfg.seed),
            "git_commit": git_commit(), "sweep": sweep, sweep_tag(sweep): "1", **resume_tags(OmegaConf.to_container(cfg, resolve=True)), **(extra or {})}


def write_outputs(cfg, out_dir: Path, topology: Topology, table: Mapping[str, np.ndarray], learned: Learned,
                  metrics: Mapping[str, float], details: Mapping, run_id: str | None = None,
                  tracking_uri: str | None = None, extra_summary: Mapping | None = None) -> list:
    """predictions.parquet, the Fig. 5-like plot and the learning curves, config.yaml, topology.json and
    summary.json in ``out_dir``; returns the files."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    name = cfg.experiment.name
    Y, names = learned.Y, learned.result.names
    T = Y.shape[0]
    frame = {"step": np.arange(T)}
    frame.update({n: np.asarray(table[n], dtype=np.float64) for n in table})
    for j, n in enumerate(names):
        frame[f"pred/{n}"] = Y[:, j]
        if n in details:
            frame[f"ideal/{n}"] = details[n]["ideal"]
    files = [out_dir / "predictions.parquet"]
    pd.DataFrame(frame).to_parquet(files[0], index=False)
    if cfg.plot.enabled:
        chosen = [n for n in cfg.plot.gvfs if n in details] or list(details)
        lo = max(0, T - int(cfg.plot.last_steps))
        panels = [{"name": n, "target": details[n]["target"], "signal": details[n]["signal"][lo:],
                   "prediction": Y[lo:, names.index(n)], "ideal": details[n]["ideal"][lo:],
                   "nrmse": metrics[f"nrmse/{n}"]} for n in chosen]
        files.append(out_dir / f"{name}_predictions.png")
        plot_predictions(files[-1], np.arange(lo, T), panels, title=f"{name} (seed {cfg.seed}): last {T - lo} steps")
        files.append(out_dir / f"{name}_learning_curves.png")
        plot_learning_curves(files[-1], {n: (d["curve"].steps, d["curve"].nrmse) for n, d in details.items()},
                             title=f"{name}: NRMSE learning curves", highlight=chosen)
    files.append(out_dir / "config.yaml")
    files[-1].write_text(OmegaConf.to_yaml(cfg, resolve=True))
    files.append(out_dir / "topology.json")
    files[-1].write_text(json.dumps(topology.describe(), indent=1))
    summary = {"experiment": name, "mlflow_run_id": run_id, "tracking_uri": tracking_uri,
               "metrics": {k: (float(v) if np.isfinite(v) else None) for k, v in metrics.items()
                           if k.startswith(("nrmse/", "auc_nrmse/", "adviser/", "bank/", "safe/", "grow/"))}, **(extra_summary or {})}
    files.append(out_dir / "summary.json")
    files[-1].write_text(json.dumps(summary, indent=1))
    return files


def log_results(run, metrics: Mapping[str, float], details: Mapping, files: Sequence[Path]) -> None:
    """Every learning-curve point (``curve/nrmse/<gvf>``), the finite summary metrics with their means over the GVFs
    (:func:`summary_means`) and the output files."""
    run.log_points((f"curve/nrmse/{n}", float(y), int(s)) for n, d in details.items()
                   for s, y in zip(d["curve"].steps, d["curve"].nrmse))
    run.log_metrics({k: v for k, v in {**metrics, **summary_means(metrics)}.items() if np.isfinite(v)})
    for p in files:
        run.log_artifact(p)


#: The GVF names of the table header this process printed last (a sweep's jobs print it once).
_shown_header: list = []


def gvf_table(label: str, metrics: Mapping[str, float], width: int = 118,
              headline: Sequence[str] = ()) -> tuple[str, str]:
    """Every evaluated GVF's NRMSE (second half) as a row of a table, its header the GVF names: ``(header, row)``,
    the row ending with ``label`` (so that the values of a sweep's jobs line up under one header whatever their
    names).  Where the GVFs' names do not fit in ``width`` characters and there is a ``headline``
    (``experiment.headline``): only those GVFs, then the mean over all of them (``mean of N``), so that a job is one
    line.  Where the names do not fit in ``width`` characters the header and the row wrap into
    blocks and each job prints both."""
    names = [k.split("/", 1)[1] for k in metrics if k.startswith("nrmse/")]
    shown = [n for n in headline if n in names]
    if shown and len(shown) < len(names) and sum(max(len(n), 5) + 1 for n in names) > width:
        mean = f"mean of {len(names)}"
        metrics = {**{f"nrmse/{n}": metrics[f"nrmse/{n}"] for n in shown},
                   f"nrmse/{mean}": float(np.nanmean([metrics[f"nrmse/{n}"] for n in names]))}
        names = shown + [mean]
    widths = [max(len(n), 5) + 1 for n in names]
    blocks, cur, used = [], [], 0
    for n, w in zip(names, widths):
        if cur and used + w > width:
            blocks.append(cur)
            cur, used = [], 0
        cur.append((n, w))
        used += w
    blocks.append(cur)
    heads, rows = [], []
    for i, b in enumerate(blocks):
        heads.append("".join(f"{n:<{w}}" for n, w in b))
        rows.append("".join(f"{metrics['nrmse/' + n]:<{w}.3f}" for n, w in b))
    tail = " NRMSE over the second half of each job:"
    if len(blocks) == 1:
        return heads[0] + tail, rows[0] + " " + label
    lines = [x for h, r in zip(heads, rows) for x in (h, r)]
    lines[0] += tail
    lines[1] += " " + label
    return "", "\n".join(lines)


def log_outcome(cfg, run, metrics: Mapping[str, float], out_dir: Path, learned: Learned, name: str = "") -> None:
    """The end of a job: on the console a row of the headline GVFs' errors (``experiment.headline``, and the mean
    over all; without a headline every evaluated GVF's) under their names (:func:`gvf_table`; the names once per
    process), ending with the job's number in a sweep and its run name, and for a single job where
    its outputs are; in the job's log file all of it and the MLflow run."""
    num, multirun = _job_number()
    label = (f"#{num} " if multirun else "") + (name or cfg.experiment.name)
    header, row = gvf_table(label, metrics, headline=list(cfg.experiment.headline or ()))
    if header:
        log.info("%s", header, extra=None if _shown_header != [header] else FILE_ONLY)
        _shown_header[:] = [header]
    log.info("%s", row)
    where = (f"{len(learned.result.names)} GVFs over {learned.Y.shape[0]} steps in {learned.seconds:.1f} s; outputs "
             f"in {out_dir} (summary.json, plots, predictions.parquet)")
    log.info("%s", where, extra=FILE_ONLY if multirun else None)
    if run.enabled:
        log.info("MLflow run %s (%s) in %s; artifacts at %s", run.run_id, name, run.tracker.uri, run.artifact_uri(),
                 extra=FILE_ONLY)


def _job_number() -> tuple[int, bool]:
    try:
        hc = HydraConfig.get()
        if hc.mode != RunMode.MULTIRUN:  # a single run has no job number (hydra.job.num is '???' there)
            return 0, False
        return int(hc.job.num), True
    except (ValueError, TypeError, OmegaConfBaseException):
        return 0, False


def run_topology_experiment(cfg, table: Mapping[str, np.ndarray], signal_ranges, out_dir: Path,
                            extra_tags: Mapping[str, str] | None = None) -> dict:
    """Learn ``cfg.topology`` online on ``table``; evaluate, write the outputs, track; return the metrics (also in
    summary.json)."""
    topology = build_topology(cfg, recorded=list(table), signal_ranges=signal_ranges)
    topology.check_table(table)  # NaN / missing signals stop here, before any learning
    tracker = tracker_for(cfg)
    ev = cfg.evaluation
    name = run_name(cfg, cfg.experiment.name)
    with tracker.run(name, run_tags(cfg, extra_tags), batch=True) as run:
        run.log_params(run_params(cfg))
        learned = learn(topology, table, progress=cfg.progress)
        metrics, details = evaluate(topology, table, learned.Y, ev.window, checkpoints_of(cfg), ev.eps_tail)
        metrics.update(learned.metrics())
        files = write_outputs(cfg, out_dir, topology, table, learned, metrics, details, run.run_id, tracker.uri)
        log_results(run, metrics, details, files)
    log_outcome(cfg, run, metrics, out_dir, learned, name)
    metrics["_summary_path"] = str(Path(out_dir) / "summary.json")
    return metrics
