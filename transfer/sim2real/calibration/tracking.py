"""A calibration as an MLflow run (tag ``stage=calibrate``): curves, fitted parameters, metrics, artifacts."""
from __future__ import annotations

import json
from pathlib import Path

from transfer.sim2real.calibration.search import CalibrationResult

__all__ = ["log_to_tracker"]


def log_to_tracker(run, result: CalibrationResult, plot: Path | None = None, out: Path | None = None) -> None:
    """Log one calibration to an MLflow run handle (``with tracker.run(...) as run``): the objective per robot
    candidate as curves (``calibrate/discrepancy``, whichever the objective), the best robot parameters and the per-log
    scenes as params, the summary metrics, the overlay and the domain file."""
    pts = [("calibrate/discrepancy", f, i) for i, f, _ in result.history]
    pts += [("calibrate/best_discrepancy", b, i) for i, _, b in result.history]
    run.log_points(pts)
    params = {f"fit.{p.path}": f"{result.best[p.path]:.6g}" for p in result.robot_params}
    params.update({f"nominal.{p.path}": f"{result.nominal[p.path]:.6g}" for p in result.params})
    for p in result.scene_params:  # per log, and their range
        lo, hi = result.scene_range[p.path]
        params[f"scene_fit.{p.path}.range"] = f"[{lo:.6g}, {hi:.6g}]"
        params.update({f"scene_fit.{p.path}.{Path(n).stem}": f"{s[p.path]:.6g}"
                       for n, s in result.scene_final.items()})
    params.update({"calibrate.budget": result.budget, "calibrate.seed": result.seed,
                   "calibrate.popsize": result.popsize, "calibrate.n_params": len(result.robot_params),
                   "calibrate.n_scene_params": len(result.scene_params),
                   "calibrate.objective": result.settings["objective"]["name"],
                   "calibrate.scene_search": json.dumps(result.settings["scene_search"]),
                   "calibrate.logs": ",".join(n for n, _ in result.logs),
                   "calibrate.logs_sha256": ",".join(h[:16] for _, h in result.logs),
                   "calibrate.ranges": json.dumps({p.path: [p.low, p.high] + (["log"] if p.log else [])
                                                   for p in result.params})})
    run.log_params(params)
    metrics = {"calibrate/initial_discrepancy": result.initial, "calibrate/final_discrepancy": result.final,
               "calibrate/evaluations": float(len(result.history)), "calibrate/simulations": float(result.simulations)}
    metrics.update({f"calibrate/final_{k}": v for k, v in result.terms_final.items() if isinstance(v, float)})
    metrics.update({f"calibrate/initial_{k}": v for k, v in result.terms_initial.items() if isinstance(v, float)})
    for n in result.per_log_final:
        stem = Path(n).stem
        metrics[f"calibrate/initial/{stem}"] = result.per_log_initial[n]
        metrics[f"calibrate/final/{stem}"] = result.per_log_final[n]
    if result.converge is not None:
        metrics["calibrate/converged"] = float(result.converged)
    run.log_metrics(metrics)
    # the convergence curve: the best score after each CMA-ES generation (0: the nominal robot)
    run.log_points(("calibrate/generation_best", float(b), g) for g, b in enumerate(result.generation_best))
    if plot is not None:
        run.log_artifact(plot)
    if out is not None:
        run.log_artifact(out)
