"""The command line: ``python -m sim.calibrate`` (a Hydra app on ``conf/calibrate.yaml``; ``--help`` lists the
settings).  :func:`run_app` does the work on a composed config: read the logs, calibrate, write the domain file and
the overlay, log the MLflow run, print the report (and the per-log evaluation of ``calibrate.evaluate_on``)."""
from __future__ import annotations

import re
import sys
from pathlib import Path

from . import objectives
from .cache import read_logs
from .domain_file import write_domain
from .params import parse_params
from .plot import overlay_plot
from .search import CalibrationResult, calibrate, evaluate_on
from .tracking import log_to_tracker

__all__ = ["run_app", "rewrite_list_args", "main"]


def _real_paths(value) -> list[Path]:
    if value is None or value == "" or value == []:
        raise ValueError("real.path: no real log given (e.g. real.path=A.txt,B.txt)")
    if isinstance(value, (list, tuple)) or (hasattr(value, "__iter__") and not isinstance(value, str)):
        return [Path(str(v)) for v in value]
    return [Path(s.strip()) for s in str(value).split(",") if s.strip()]


def run_app(cfg, command: str | None = None) -> CalibrationResult:
    """The work of ``python -m sim.calibrate`` on a composed config (tests call it in-process); ``command`` is
    recorded in the output's provenance."""
    from omegaconf import OmegaConf

    sim_node = OmegaConf.to_container(cfg.sim, resolve=True)
    real = OmegaConf.to_container(cfg.real, resolve=True) if cfg.get("real") is not None else {}
    paths = _real_paths(real.get("path"))
    mapping = {k: v for k, v in real.items() if k != "path"} if "options" in real else None
    c = OmegaConf.to_container(cfg.calibrate, resolve=True)
    params = parse_params(c["params"])
    obj = objectives.from_node(c.get("objective"))
    logs = read_logs(paths, mapping=mapping, fmt=real.get("format"), max_s=c.get("max_s"))
    out = Path(cfg.out)
    name = out.stem
    tracking = cfg.get("tracking")
    tracker = None
    if tracking is not None and tracking.get("enabled", False):
        from transfer.tracking import Tracker

        exp = tracking.get("experiment_name") or (cfg.experiment.name if cfg.get("experiment") else "calibrate")
        tracker = Tracker(tracking.uri, exp, tracking.get("artifact_root"), retries=tracking.get("retries", 5))
    tags = {"stage": "calibrate", "setting": str(cfg.experiment.name) if cfg.get("experiment") else "",
            "real_log": ",".join(r["name"] for r in logs), "sim_domain": name, "seed": str(cfg.seed)}
    run_name = f"calibrate-{name}-seed{cfg.seed}"

    def work(run):
        res = calibrate(sim_node, logs, params, obj, int(cfg.budget), int(cfg.seed), n_jobs=int(cfg.n_jobs),
                        popsize=c.get("popsize"), sigma0=float(c.get("sigma0", 0.25)), sim_seed=c.get("sim_seed"),
                        progress=bool(cfg.progress))
        write_domain(res, out, name=name, command=command)
        plot = Path(cfg.plot) if cfg.get("plot") else None
        if plot is not None:
            overlay_plot(res, logs, sim_node, obj, plot)
        if run is not None:
            log_to_tracker(run, res, plot=plot, out=out)
        _print_report(res, out, plot)
        extra = c.get("evaluate_on") or []
        if extra:
            _print_evaluation(sim_node, res, extra, mapping, real.get("format"), obj, c.get("max_s"))
        return res

    if tracker is None:
        return work(None)
    with tracker.run(run_name, tags) as run:
        return work(run)


def _print_report(res: CalibrationResult, out: Path, plot: Path | None) -> None:
    print(f"calibrated {len(res.params)} parameters on {len(res.logs)} log(s) in {len(res.history)} simulations "
          f"({res.generations} CMA-ES generations of {res.popsize}, seed {res.seed})")
    print(f"discrepancy: nominal {res.initial:.4f} -> calibrated {res.final:.4f}")
    terms = [k for k in ("quantile", "acf", "xcorr", "wheels") if k in res.terms_final]
    print("  terms (nominal -> calibrated): " + ", ".join(
        f"{k} {res.terms_initial[k]:.3f} -> {res.terms_final[k]:.3f}" for k in terms))
    for n, _ in res.logs:
        print(f"  {n}: {res.per_log_initial[n]:.4f} -> {res.per_log_final[n]:.4f}")
    print("parameters (nominal -> calibrated [range]):")
    for p in res.params:
        print(f"  {p.path:45s} {res.nominal[p.path]:10.5g} -> {res.best[p.path]:10.5g}   [{p.low:g}, {p.high:g}"
              f"{', log' if p.log else ''}]")
    print(f"wrote {out}" + (f" and {plot}" if plot else ""))


def _print_evaluation(sim_node, res, paths, mapping, fmt, obj, max_s) -> None:
    logs = read_logs([Path(p) for p in paths], mapping=mapping, fmt=fmt, max_s=max_s)
    seed = res.settings["sim_seed"]
    nom = evaluate_on(sim_node, logs, obj, seed, res.settings["max_lag_steps"])
    cal = evaluate_on(res.node, logs, obj, seed, res.settings["max_lag_steps"])
    fitted = {n for n, _ in res.logs}
    print("discrepancy per log (nominal -> calibrated; * = a log the calibration was fitted to):")
    for r in sorted(logs, key=lambda r: r["name"]):
        n = r["name"]
        print(f"  {'*' if n in fitted else ' '} {n:28s} {nom[n]['total']:8.4f} -> {cal[n]['total']:8.4f}   "
              + "  ".join(f"{k} {nom[n][k]:.3f}->{cal[n][k]:.3f}" for k in ("quantile", "acf", "xcorr", "wheels")))


_LIST_ARG = re.compile(r"^(\+{0,2})(real\.path|calibrate\.evaluate_on)=([^\[\]'\"]*,[^\[\]'\"]*)$")


def rewrite_list_args(args: list[str]) -> list[str]:
    """``real.path=A.txt,B.txt`` -> ``real.path=[A.txt,B.txt]`` (Hydra would read a bare comma as a sweep)."""
    out = []
    for a in args:
        m = _LIST_ARG.match(a)
        out.append(f"{m.group(1)}{m.group(2)}=[{m.group(3)}]" if m else a)
    return out


def main() -> None:
    import hydra
    from omegaconf import DictConfig

    from ..cli import rewrite_argv
    from ..config import CONF_DIR

    argv = list(sys.argv[1:])
    rewrite_argv()
    sys.argv[1:] = rewrite_list_args(sys.argv[1:])

    def _hydra_main(cfg: DictConfig) -> None:
        run_app(cfg, command="python -m sim.calibrate " + " ".join(argv))

    # Hydra names the job after the task function's module (its last part): `calibrate`, as when this was the
    # module sim/calibrate.py (hydra.job.name, the run directory's calibrate.log); the config directory is given
    # as the absolute path that "../conf" beside sim/calibrate.py was.
    _hydra_main.__module__ = "sim.calibrate"
    hydra.main(config_path=str(CONF_DIR), config_name="calibrate", version_base="1.3")(_hydra_main)()
