"""The command line: ``python -m transfer.calibrate`` (a Hydra app on ``conf/calibrate.yaml``; ``--help`` lists the
settings).  :func:`run_app` does the work on a composed config: read the logs, calibrate, write the domain file and
the overlay, log the MLflow run, print the report (and the per-log evaluation of ``calibrate.evaluate_on``).

The objective is the config group ``calibrate/objective`` (``conf/calibrate/objective/``); ``objective=prediction``
and ``calibrate.objective.name=prediction`` are read as ``calibrate/objective=prediction`` (:func:`rewrite_list_args`).
The ``prediction`` objective's questions, features and learner are the composed experiment's, typed by the transfer
app's schema (:func:`experiment_inputs`)."""
from __future__ import annotations

import dataclasses
import re
import sys
from pathlib import Path

import hydra
from omegaconf import DictConfig, OmegaConf

from sim.cli import rewrite_argv
from sim.config import CONF_DIR
from transfer.config import Config
from transfer.infra.cli_help import app_help, wants_fast_help
from transfer.infra.locks import locked
from transfer.infra.tracking import Tracker
from transfer.sim2real.calibration import objectives
from transfer.sim2real.calibration.cache import calibration_key, checkpoint_path, read_logs
from transfer.sim2real.calibration.domain_file import write_domain
from transfer.sim2real.calibration.engine import Engine
from transfer.sim2real.calibration.params import parse_params
from transfer.sim2real.calibration.plot import overlay_plot
from transfer.sim2real.calibration.scene import SceneSearch
from transfer.sim2real.calibration.search import CalibrationResult, calibrate, evaluate_on, improvement
from transfer.sim2real.calibration.tracking import log_to_tracker

__all__ = ["run_app", "rewrite_list_args", "experiment_inputs", "objective_of", "main"]


def _real_paths(value) -> list[Path]:
    if value is None or value == "" or value == []:
        raise ValueError("real.path: no real log given (e.g. real.path=A.txt,B.txt)")
    if isinstance(value, (list, tuple)) or (hasattr(value, "__iter__") and not isinstance(value, str)):
        return [Path(str(v)) for v in value]
    return [Path(s.strip()) for s in str(value).split(",") if s.strip()]


def experiment_inputs(cfg) -> dict:
    """What the ``prediction`` objective takes from the composed experiment, as the transfer app sees it (typed and
    defaulted by ``transfer.config.Config``): the questions, the real GVFs' features (also the advisers'), the
    advisers' learner, the feature defaults, the evaluation's ``eps_tail`` and the advisers' session length
    (``transfer.sim_duration_s``)."""

    part = {k: OmegaConf.to_container(cfg[k], resolve=True) for k in ("transfer", "adviser", "features", "evaluation")
            if cfg.get(k) is not None}
    try:
        t = OmegaConf.merge(OmegaConf.structured(Config), part)
    except Exception as exc:  # omegaconf names the key
        raise ValueError(f"calibrate.objective (prediction): the experiment's config does not fit the transfer "
                         f"schema: {str(exc).splitlines()[0]}") from None
    return {"questions": OmegaConf.to_container(t.transfer.questions, resolve=True),
            "features": OmegaConf.to_container(t.transfer.features, resolve=True),
            "learner": OmegaConf.to_container(t.adviser.learner, resolve=True),
            "feature_defaults": OmegaConf.to_container(t.features, resolve=True),
            "eps_tail": float(t.evaluation.eps_tail), "session_s": float(t.transfer.sim_duration_s)}


def objective_of(cfg):
    """The objective of ``calibrate.objective`` (the ``prediction`` objective's unset inputs from the experiment)."""

    node = OmegaConf.to_container(cfg.calibrate.objective, resolve=True) if cfg.calibrate.get("objective") else {}
    if node.get("name", objectives.DEFAULT) == "prediction":
        if not (cfg.get("transfer") and cfg.transfer.get("questions")):
            raise ValueError("calibrate.objective (prediction): no transfer.questions in the composed config (choose "
                             "an experiment with questions, e.g. experiment=lightbump_transfer)")
        for k, v in experiment_inputs(cfg).items():
            if node.get(k) is None:
                node[k] = v
    return objectives.from_node(node)


def run_app(cfg, command: str | None = None) -> CalibrationResult:
    """The work of ``python -m transfer.calibrate`` on a composed config (tests call it in-process); ``command`` is
    recorded in the output's provenance."""

    sim_node = OmegaConf.to_container(cfg.sim, resolve=True)
    real = OmegaConf.to_container(cfg.real, resolve=True) if cfg.get("real") is not None else {}
    paths = _real_paths(real.get("path"))
    mapping = {k: v for k, v in real.items() if k != "path"} if "options" in real else None
    c = OmegaConf.to_container(cfg.calibrate, resolve=True)
    params = parse_params(c["params"])
    obj = objective_of(cfg)
    search = SceneSearch.from_node(c.get("scene_search"))
    engine = Engine.from_node(c.get("engine"))
    logs = read_logs(paths, mapping=mapping, fmt=real.get("format"), max_s=c.get("max_s"))
    ckpt = _checkpoint(cfg, c, logs, params, obj, search, sim_node, mapping, real.get("format"))
    out = Path(cfg.out)
    name = out.stem
    tracking = cfg.get("tracking")
    tracker = None
    if tracking is not None and tracking.get("enabled", False):

        exp = tracking.get("experiment_name") or (cfg.experiment.name if cfg.get("experiment") else "calibrate")
        tracker = Tracker(tracking.uri, exp, tracking.get("artifact_root"), retries=tracking.get("retries", 5))
    tags = {"stage": "calibrate", "setting": str(cfg.experiment.name) if cfg.get("experiment") else "",
            "real_log": ",".join(r["name"] for r in logs), "sim_domain": name, "seed": str(cfg.seed),
            "objective": obj.name}
    run_name = f"calibrate-{name}-seed{cfg.seed}"

    def work(run):
        res = _search(cfg, c, sim_node, logs, params, obj, search, engine, ckpt)
        write_domain(res, out, name=name, command=command)
        plot = Path(cfg.plot) if cfg.get("plot") else None
        if plot is not None:
            overlay_plot(res, logs, sim_node, obj, plot)
        if run is not None:
            log_to_tracker(run, res, plot=plot, out=out)
        _print_report(res, out, plot)
        extra = c.get("evaluate_on") or []
        if extra:
            _print_evaluation(sim_node, res, extra, mapping, real.get("format"), obj, c.get("max_s"), search)
        if ckpt is not None:
            ckpt.unlink(missing_ok=True)  # the domain file (and the MLflow run) keep the result
        return res

    if tracker is None:
        return work(None)
    with tracker.run(run_name, tags) as run:
        return work(run)


def _search(cfg, c: dict, sim_node: dict, logs: list[dict], params, obj, search: SceneSearch, engine: Engine,
            ckpt: Path | None) -> CalibrationResult:
    """The search, checkpointed to ``ckpt`` under its lock (two runs of one calibration do not write one file)."""
    kw = dict(n_jobs=int(cfg.n_jobs), popsize=c.get("popsize"), sigma0=float(c.get("sigma0", 0.25)),
              sim_seed=c.get("sim_seed"), progress=bool(cfg.progress), scene_search=search, engine=engine,
              converge=c.get("converge"))
    if ckpt is None:
        return calibrate(sim_node, logs, params, obj, int(cfg.budget), int(cfg.seed), **kw)
    with locked(ckpt):
        print(f"checkpoint {ckpt}: " + ("found, resuming from its last generation" if ckpt.is_file() else
                                          "written after each generation (the same command resumes from it)"))
        return calibrate(sim_node, logs, params, obj, int(cfg.budget), int(cfg.seed), checkpoint=ckpt, **kw)


def _checkpoint(cfg, c: dict, logs: list[dict], params, obj, search: SceneSearch, sim_node: dict, mapping,
                fmt) -> Path | None:
    """The search's checkpoint file (``checkpoint_dir``/calib-<key>.ckpt.pkl), keyed as the calibration cache keys
    a calibration (:func:`transfer.sim2real.calibration.cache.calibration_key`) with the app's own settings (the
    simulator seed, the logs' layout) added; None when ``checkpoint_dir=null``."""
    folder = cfg.get("checkpoint_dir")
    if folder in (None, "", "null"):
        return None
    extra = {"max_s": c.get("max_s"), "popsize": c.get("popsize"), "sigma0": float(c.get("sigma0", 0.25)),
             "scene_search": dataclasses.asdict(search), "sim_seed": c.get("sim_seed"),
             "real": {"mapping": mapping, "format": fmt}}
    if c.get("converge") is not None:  # only then: the keys of calibrations without it stay as they were
        extra["converge"] = dict(c["converge"])
    key = calibration_key([r["sha256"] for r in logs], params, int(cfg.budget), int(cfg.seed), sim_node, obj, extra)
    return checkpoint_path(folder, key)


def _terms(terms: dict) -> list[str]:
    return [k for k in terms if k not in ("total", "error") and isinstance(terms[k], float)]


def _scene_str(scene: dict) -> str:
    return ", ".join(f"{p[len('arena.'):]} {v:.4g}" for p, v in scene.items())


def _print_report(res: CalibrationResult, out: Path, plot: Path | None) -> None:
    robot, scene = res.robot_params, res.scene_params
    print(f"calibrated {len(robot)} robot parameters on {len(res.logs)} log(s), each log's scene ({len(scene)} "
          f"parameter(s)) profiled out: {len(res.history)} candidates ({res.generations} CMA-ES generations of "
          f"{res.popsize}, seed {res.seed}), {res.simulations} simulations")
    if res.converge is not None:
        P = res.converge["patience"]
        print(("converged" if res.converged else "NOT converged: stopped at the budget") +
              f": the best improved by {improvement(res.generation_best, P):.2%} over the last {P} generations "
              f"(tol {res.converge['tol']:.2%})")
    print(f"objective ({res.settings['objective']['name']}): nominal {res.initial:.4f} -> calibrated {res.final:.4f}")
    print("  terms (nominal -> calibrated): " + ", ".join(
        f"{k} {res.terms_initial[k]:.3f} -> {res.terms_final[k]:.3f}" for k in _terms(res.terms_final)
        if k in res.terms_initial))
    for n, _ in res.logs:
        sc = f"   scene {_scene_str(res.scene_initial[n])} -> {_scene_str(res.scene_final[n])}" if scene else ""
        print(f"  {n}: {res.per_log_initial[n]:.4f} -> {res.per_log_final[n]:.4f}{sc}")
    for p in scene:
        lo, hi = res.scene_range[p.path]
        print(f"fitted scene range {p.path}: [{lo:.4g}, {hi:.4g}] (middle {(lo + hi) / 2:.4g}; searched "
              f"[{p.low:g}, {p.high:g}])")
    print("robot parameters (nominal -> calibrated [range]):")
    for p in robot:
        print(f"  {p.path:45s} {res.nominal[p.path]:10.5g} -> {res.best[p.path]:10.5g}   [{p.low:g}, {p.high:g}"
              f"{', log' if p.log else ''}]")
    print(f"wrote {out}" + (f" and {plot}" if plot else ""))


def _print_evaluation(sim_node, res, paths, mapping, fmt, obj, max_s, search) -> None:
    logs = read_logs([Path(p) for p in paths], mapping=mapping, fmt=fmt, max_s=max_s)
    seed = res.settings["sim_seed"]
    lag = res.settings.get("max_lag_steps")
    scene = res.scene_params
    nom = evaluate_on(sim_node, logs, obj, seed, lag, scene, search)
    cal = evaluate_on(res.node, logs, obj, seed, lag, scene, search)
    fitted = {n for n, _ in res.logs}
    print("objective per log, each at its best scene (nominal -> calibrated; * = a log the calibration was fitted to):")
    for r in sorted(logs, key=lambda r: r["name"]):
        n = r["name"]
        sc = f"   scene {_scene_str(nom[n]['scene'])} -> {_scene_str(cal[n]['scene'])}" if scene else ""
        print(f"  {'*' if n in fitted else ' '} {n:28s} {nom[n]['total']:8.4f} -> {cal[n]['total']:8.4f}   "
              + "  ".join(f"{k} {nom[n][k]:.3f}->{cal[n][k]:.3f}" for k in _terms(cal[n]) if k in nom[n]) + sc)


_LIST_ARG = re.compile(r"^(\+{0,2})(real\.path|calibrate\.evaluate_on)=([^\[\]'\"]*,[^\[\]'\"]*)$")
_OBJECTIVE_ARG = re.compile(r"^(?:objective|calibrate\.objective\.name)=([A-Za-z_]\w*)$")
_ENGINE_ARG = re.compile(r"^(?:engine|calibrate\.engine|calibrate\.engine\.name)=([A-Za-z_]\w*)$")


def rewrite_list_args(args: list[str]) -> list[str]:
    """``real.path=A.txt,B.txt`` -> ``real.path=[A.txt,B.txt]`` (Hydra would read a bare comma as a sweep);
    ``objective=NAME`` and ``calibrate.objective.name=NAME`` -> ``calibrate/objective=NAME`` (the config group,
    so that the objective's own settings come with it); likewise ``engine=NAME``, ``calibrate.engine=NAME`` and
    ``calibrate.engine.name=NAME`` -> ``calibrate/engine=NAME``."""
    out = []
    for a in args:
        m, o, e = _LIST_ARG.match(a), _OBJECTIVE_ARG.match(a), _ENGINE_ARG.match(a)
        out.append(f"{m.group(1)}{m.group(2)}=[{m.group(3)}]" if m else f"calibrate/objective={o.group(1)}" if o
                   else f"calibrate/engine={e.group(1)}" if e else a)
    return out


def main() -> None:

    argv = list(sys.argv[1:])
    if wants_fast_help(argv):  # Hydra's own --help scans the config groups for seconds (transfer.infra.cli_help)
        sys.stdout.write(app_help(CONF_DIR, OmegaConf.load(CONF_DIR / "calibrate.yaml").hydra.help))
        return
    rewrite_argv()
    sys.argv[1:] = rewrite_list_args(sys.argv[1:])

    def _hydra_main(cfg: DictConfig) -> None:
        run_app(cfg, command="python -m transfer.calibrate " + " ".join(argv))

    # Hydra names the job after the task function's module (its last part): `calibrate`, as when this was the
    # module transfer/sim2real/calibration.py (hydra.job.name, the run directory's calibrate.log); the config directory is given
    # as the absolute path that "../conf" beside transfer/sim2real/calibration.py was.
    _hydra_main.__module__ = "transfer.calibrate"
    hydra.main(config_path=str(CONF_DIR), config_name="calibrate", version_base="1.3")(_hydra_main)()
