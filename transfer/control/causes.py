"""Where the collisions of a recorded control sweep began, from each episode's record:
``python -m transfer.control.causes SWEEP_OR_EXPERIMENT [--tracking-uri URI] [--out DIR]``.

Episodes recorded since ``transfer.control.metrics.collision_causes`` existed carry ``control/collisions_<cause>``
and the control report shows them; this reads the per-packet record (the ``episode.parquet`` artifact of each
``stage=control`` run with a threshold reflex) of any sweep, older ones too, and classifies every collision the same
way: ``in_response`` (the reflex decided a packet of the horizon before the onset), ``missed`` (the behaviour drove
forward into it with the watched prediction below τ throughout), ``other``.  The horizon is the reflex's
(``reflex.horizon_s`` over the record's packet period).  Prints, per cell, the mean per seed of each cause in the
first minute and over the episode with 95 % t-intervals over seeds; ``--out`` also writes ``causes.csv`` (one row per
collision) and ``causes_per_episode.csv``.
"""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from gvf.evaluation import mean_ci
from irobot.actions import FORWARD
from transfer.control.loop import BY_REFLEX
from transfer.control.metrics import CAUSES, collision_causes
from transfer.control.report import control_runs, episodes_table

__all__ = ["episode_causes", "sweep_causes", "main"]


def episode_causes(ep: pd.DataFrame, threshold: float, horizon_s: float) -> pd.DataFrame:
    """The collisions of one episode's record (``episode.parquet``: ``t``, the bumpers, ``decided_by``,
    ``decided_action``, ``watched``) with their cause (:func:`transfer.control.metrics.collision_causes`)."""
    t = ep["t"].to_numpy(float)
    period = float(np.median(np.diff(t))) if len(t) > 1 else float("nan")
    if not period > 0:
        raise ValueError(f"episode record: cannot tell the packet period from column 't' ({len(t)} packets)")
    bump = (ep["bump_left"].to_numpy(bool) | ep["bump_right"].to_numpy(bool))
    return collision_causes(bump, ep["decided_by"].to_numpy(), ep["decided_action"].to_numpy(),
                            ep["watched"].to_numpy(float), threshold, max(1, int(round(horizon_s / period))), period,
                            reflex=BY_REFLEX, forward=FORWARD)


def sweep_causes(target: str, tracking_uri: str) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(one row per collision, one row per episode with its counts per cause) over the finished threshold-reflex
    episodes of ``target``, each (cell, seed) once (its latest run, as the control report counts them)."""
    from mlflow.artifacts import download_artifacts  # heavy (seconds to import): only where MLflow is used

    runs = {r.info.run_id: r for r in control_runs(tracking_uri, target)}
    eps = episodes_table(list(runs.values()))
    eps = eps[(eps["status"] == "FINISHED") & np.isfinite(eps["threshold"].to_numpy(float))]
    rows, per_episode = [], []
    for e in eps.itertuples():
        params = runs[e.run_id].data.params
        horizon_s = float(params.get("reflex.horizon_s", 0.5))
        path = download_artifacts(run_id=e.run_id, artifact_path="episode.parquet", tracking_uri=tracking_uri)
        c = episode_causes(pd.read_parquet(path), float(e.threshold), horizon_s)
        c.insert(0, "seed", e.seed)
        c.insert(0, "cell", e.cell)
        rows.append(c)
        per_episode.append({"cell": e.cell, "seed": e.seed, "run_id": e.run_id, "collisions": len(c),
                            **{f"{k}_first_min": int(((c.cause == k) & (c.minute == 1)).sum()) for k in CAUSES},
                            **{k: int((c.cause == k).sum()) for k in CAUSES}})
    return (pd.concat(rows, ignore_index=True) if rows else pd.DataFrame()), pd.DataFrame(per_episode)


def _table(per_episode: pd.DataFrame) -> str:
    lines = ["| cell | seeds | " + " | ".join(f"{k}, 1st min" for k in CAUSES) + " | "
             + " | ".join(f"{k}, all" for k in CAUSES) + " |", "|---|---|" + "---|" * (2 * len(CAUSES))]
    for cell, g in per_episode.groupby("cell"):
        cells = []
        for col in [f"{k}_first_min" for k in CAUSES] + list(CAUSES):
            m, lo, hi = mean_ci(g[col].to_numpy(float)) if len(g) > 1 else (float(g[col].mean()), np.nan, np.nan)
            cells.append(f"{m:.2f} [{lo:.2f}, {hi:.2f}]")
        lines.append(f"| {cell} | {len(g)} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m transfer.control.causes", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("target", help="an MLflow experiment name (reflex_control) or a sweep id (transfer.sweep)")
    p.add_argument("--tracking-uri", default="sqlite:///runs/mlflow.db")
    p.add_argument("--out", type=Path, default=None, help="write causes.csv and causes_per_episode.csv to OUT/TARGET/")
    a = p.parse_args(argv)
    os.environ.setdefault("MLFLOW_ENABLE_ARTIFACTS_PROGRESS_BAR", "false")  # one bar per episode says nothing
    try:
        rows, per_episode = sweep_causes(a.target, a.tracking_uri)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if per_episode.empty:
        print(f"no finished threshold-reflex episodes in {a.target}", file=sys.stderr)
        return 1
    print(f"Where the collisions of {a.target} began (mean per seed [95 % t-interval]): in_response = the reflex's "
          f"response under way in the horizon before the onset; missed = driving forward with the watched prediction "
          f"below tau throughout; other = the rest.\n")
    print(_table(per_episode))
    if a.out is not None:
        d = Path(a.out) / a.target
        d.mkdir(parents=True, exist_ok=True)
        rows.to_csv(d / "causes.csv", index=False)
        per_episode.to_csv(d / "causes_per_episode.csv", index=False)
        print(f"\n{d / 'causes.csv'}, {d / 'causes_per_episode.csv'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
