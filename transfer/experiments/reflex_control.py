"""Predictions that act (``experiment=reflex_control``): one closed-loop episode of a virtual robot in a domain that
differs from the advisers', wandering with (``reflex=bump``) or without (``reflex=none``) a reflex on an off-policy
prediction, in one of the arms of ``transfer.sim2real.arms`` (``none``: the GVFs learn from scratch on the robot; ``frozen``,
``prior``, ``warm_start``: with a sim-trained adviser).

Stages, each its own MLflow run (tag ``stage``): ``simulate`` and ``adviser`` (``transfer.sim2real``: wander sessions
in the advisers' domain, cached), then ``control``: the episode (``transfer.control.episode``), its metrics
(``control/*``, ``transfer.control.metrics``), every firing (``firings.csv``), the per-packet record
(``episode.parquet``) and a figure.  ``python -m transfer.control.report SWEEP`` compares the arms over seeds.
"""
from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np
import pandas as pd
from omegaconf import OmegaConf

from irobot.provenance import git_commit
from sim.config import load
from sim.simulation import Simulation
from transfer.config import adviser_plan, transfer_inputs
from transfer.control.arm import control_topology
from transfer.control.episode import run_episode
from transfer.control.loop import BY_REFLEX, ControlLoop
from transfer.control.metrics import episode_metrics, firing_table, onsets
from transfer.control.plots import plot_episode
from transfer.control.reflex import Reflex, ReflexDef
from transfer.experiments.common import run_tags, sweep_name, tracker_for
from transfer.infra.tracking import flatten, sweep_tag
from transfer.sim2real import obtain_advisers
from transfer.sim2real.diagnostics import adviser_ids

log = logging.getLogger(__name__)

__all__ = ["run", "robot_config", "EPISODE_SEED_OFFSET", "reflex_def"]

#: the robot's simulator seed is this plus the job's seed (the advisers' sessions use seed * 1000 + ...)
EPISODE_SEED_OFFSET = 100_000


def reflex_def(cfg) -> ReflexDef:
    return OmegaConf.to_object(cfg.reflex)


def robot_config(cfg) -> dict:
    """The virtual robot of the episode: the experiment's simulator (robot, arena, behaviour, physics) in the domain
    ``control.domain`` (default: ``sim.domain``), seed ``EPISODE_SEED_OFFSET + seed``, ``control.duration_s``."""
    if cfg.sim is None:
        raise ValueError("experiment=reflex_control needs a simulator config (`sim`): the virtual robot")
    node = OmegaConf.to_container(cfg.sim, resolve=True)
    if cfg.control.domain is not None:
        if not OmegaConf.is_config(cfg.control.domain):
            raise ValueError(f"control.domain: expected a domain profile (a conf/sim/domain mapping), got "
                             f"{cfg.control.domain!r}; choose one with sim/domain@control.domain=NAME")
        node["domain"] = OmegaConf.to_container(cfg.control.domain, resolve=True)
    node.update(seed=EPISODE_SEED_OFFSET + int(cfg.seed), duration_s=float(cfg.control.duration_s), gui=False)
    return node


def run(cfg, out_dir: Path) -> dict:

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    inputs = transfer_inputs(cfg)
    plan = adviser_plan(cfg, inputs.arm)
    rdef = reflex_def(cfg)
    robot = load(robot_config(cfg))
    if not getattr(robot.behaviour, "name", "") == "wander":
        raise ValueError(f"experiment=reflex_control: sim.behaviour must be a closed-loop behaviour (wander), got "
                         f"{robot.behaviour.name!r}")
    period = robot.physics.stream_period_s
    rdef.check(period, robot.robot.wheels.max_speed)
    tracker = tracker_for(cfg)
    sweep = sweep_name(cfg)
    base = {"setting": inputs.setting, "arm": inputs.arm.name, "reflex": rdef.name, "reflex_source": rdef.source,
            "seed": str(cfg.seed),
            "sweep": sweep, sweep_tag(sweep): "1", "git_commit": git_commit(), "sim_domain": plan.sim_domain,
            "robot_domain": robot.domain.name}
    advisers, _ = obtain_advisers(inputs, plan, tracker, {**base, "stage": "adviser"})
    topo, hordes, real_names = control_topology(inputs, advisers, plan.bank)
    n = int(round(float(cfg.control.duration_s) / period))
    name = f"{inputs.setting}-{inputs.arm.name}-reflex_{rdef.name}-seed{cfg.seed}"
    with tracker.run(name, run_tags(cfg, {**base, "stage": "control"})) as run:
        run.log_params(flatten(OmegaConf.to_container(cfg, resolve=True)))
        with Simulation(robot) as sim:
            reflex = Reflex(rdef, period, np.random.default_rng([int(cfg.seed), 0x7EF1E7]),
                            forward_mm_s=sim.behaviour.wheels(0)[0]) if rdef.enabled else None
            loop = ControlLoop(topo, hordes, inputs.questions, inputs.features, sim.behaviour, reflex,
                               rdef.watched() if rdef.enabled else ())
            loop.warm_up()
            episode = run_episode(sim, loop, n, counterfactual=bool(cfg.control.counterfactual),
                                  progress=bool(cfg.progress))
        rec, bump = episode.record, episode.bump
        fired = firing_table(episode.firings, bump, rec["value"], rdef.threshold, episode.horizon, period)
        metrics = episode_metrics(bump, period, fired)
        metrics.update({f"perf/{k}": float(v) for k, v in episode.timing.items()})
        metrics["control/reflex_share"] = float(np.mean(rec["by"] == BY_REFLEX))
        files = _write(cfg, out_dir, topo, episode, fired, metrics, rdef, run.run_id, tracker.uri,
                       adviser_ids(advisers, plan.uris))
        run.log_metrics({k: v for k, v in metrics.items() if np.isfinite(v)})
        minutes = sorted(int(k.rsplit("/", 1)[1]) for k in metrics if k.startswith("control/collisions_per_min/"))
        run.log_points((f"curve/{what}", metrics[f"control/{what}/{m}"], m) for m in minutes
                       for what in ("collisions_per_min", "firings_per_min"))
        for p in files:
            run.log_artifact(p)
    t = episode.timing
    log.info("%s: %d packets (%.0f s simulated) in %.1f s wall (sim %.1f s, learning %.1f s, decisions %.2f s, "
             "counterfactuals %.1f s): %d collisions (%d in the first minute), %d firings, %s false alarms",
             name, episode.n, episode.n * period, t["wall_s"], t["sim_s"], t["learn_s"], t["decide_s"],
             t["counterfactual_s"], metrics["control/collisions"], metrics["control/collisions_first_min"],
             metrics["control/firings"], metrics.get("control/false_alarms"))
    log.info("summary: %s", out_dir / "summary.json")
    metrics["_summary_path"] = str(out_dir / "summary.json")
    return metrics


def _write(cfg, out_dir: Path, topo, episode, fired: pd.DataFrame, metrics: dict, rdef: ReflexDef, run_id, uri,
           advisers: list) -> list:
    rec = episode.record
    frame = {**{k: np.asarray(v) for k, v in episode.columns.items()},
             "decided_action": rec["action"], "decided_mu": rec["mu"], "decided_by": rec["by"], "fired": rec["fired"],
             "watched": rec["value"]}
    for j, nm in enumerate(episode.names):
        frame[f"pred/{nm}"] = rec["Y"][:, j]
    files = [out_dir / "episode.parquet", out_dir / "firings.csv"]
    pd.DataFrame(frame).to_parquet(files[0], index=False)
    fired.to_csv(files[1], index=False)
    t = np.asarray(episode.columns["t"])
    fa = fired["false_alarm"].to_numpy() if len(fired) and fired["false_alarm"].notna().all() else None
    if cfg.plot.enabled:
        files.append(plot_episode(out_dir / "episode.png", t, onsets(episode.bump), rec["value"],
                                  rdef.threshold if rdef.enabled else None, rec["fired"], fa,
                                  f"{cfg.experiment.name}: adviser={cfg.adviser.arm} reflex={rdef.name} seed={cfg.seed}"))
    files.append(out_dir / "config.yaml")
    files[-1].write_text(OmegaConf.to_yaml(cfg, resolve=True))
    files.append(out_dir / "topology.json")
    files[-1].write_text(json.dumps(topo.describe(), indent=1))
    summary = {"experiment": cfg.experiment.name, "mlflow_run_id": run_id, "tracking_uri": uri,
               "arm": cfg.adviser.arm, "reflex": rdef.name, "seed": int(cfg.seed), "advisers": advisers,
               "metrics": {k: (float(v) if np.isfinite(v) else None) for k, v in metrics.items()
                           if k.startswith(("control/", "perf/"))}}
    files.append(out_dir / "summary.json")
    files[-1].write_text(json.dumps(summary, indent=1))
    return files
