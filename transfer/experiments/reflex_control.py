"""Predictions that act (``experiment=reflex_control``): one closed-loop episode of a virtual robot in a domain that
differs from the advisers', wandering with (``reflex=bump``) or without (``reflex=none``) a reflex on an off-policy
prediction, or with the same response fired at random times (``reflex=random``: the control for firing itself, at
``reflex.rate_per_min`` or, with ``reflex.match_sweep``, at the firing rate of the reference cell's run with the same
seed, read from the tracking store: :func:`resolve_rate`), in one of the arms of ``transfer.sim2real.arms`` (``none``: the GVFs learn from scratch on the robot; ``frozen``,
``prior``, ``warm_start``: with a sim-trained adviser).

Stages, each its own MLflow run (tag ``stage``): ``simulate`` and ``adviser`` (``transfer.sim2real``: wander sessions
in the advisers' domain, cached), then ``control``: the episode (``transfer.control.episode``), its metrics
(``control/*``, ``transfer.control.metrics``), every firing (``firings.csv``), the per-packet record
(``episode.parquet``) and a figure.  The control run's tags say what its reflex was (``reflex``, ``reflex_source``,
``reflex_kind``, ``reflex_threshold``; a random reflex's ``reflex_rate_per_min`` and ``reflex_rate_source`` = given |
matched, with the reference run ``reflex_match_*``).  ``python -m transfer.control.report SWEEP`` compares the arms
over seeds.
"""
from __future__ import annotations

import argparse
import datetime as _dt
import json
import logging
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from gvf.evaluation import mean_ci
from irobot.actions import FORWARD
from irobot.paths import conf_dir
from irobot.provenance import git_commit, machine_kind
from sim.config import load
from sim.simulation import Simulation
from transfer.config import adviser_plan, transfer_inputs
from transfer.control.arm import control_topology
from transfer.control.episode import run_episode
from transfer.control.loop import BY_REFLEX, ControlLoop
from transfer.control.matching import matched_rate
from transfer.control.metrics import collision_causes, episode_metrics, firing_table, onsets, prediction_error
from transfer.control.plots import plot_episode, plot_prediction_error
from transfer.control.reflex import RandomReflex, ReflexDef, make_reflex
from transfer.experiments.common import run_tags, sweep_name, tracker_for
from transfer.infra.tracking import flatten, sweep_tag
from transfer.sim2real import obtain_advisers
from transfer.sim2real.diagnostics import adviser_ids

log = logging.getLogger(__name__)

__all__ = ["run", "robot_config", "EPISODE_SEED_OFFSET", "reflex_def", "resolve_rate", "reflex_tags"]

#: the robot's simulator seed is this plus the job's seed (the advisers' sessions use seed * 1000 + ...)
EPISODE_SEED_OFFSET = 100_000


def reflex_def(cfg) -> ReflexDef:
    return OmegaConf.to_object(cfg.reflex)


def resolve_rate(rdef: ReflexDef, tracker, seed: int) -> tuple[ReflexDef, dict]:
    """A random reflex's firing rate: ``reflex.rate_per_min`` if given, else the reference cell's on the same seed
    (``reflex.match_*``, :func:`transfer.control.matching.matched_rate`).  Returns the reflex with its rate set, and
    the tags saying where it came from (``reflex_rate_per_min``, ``reflex_rate_source`` = given | matched, the
    reference run ...).  A threshold reflex is returned as it is, with no tags."""
    if not (rdef.enabled and rdef.kind == "random"):
        return rdef, {}
    if rdef.rate_per_min is not None:
        tags = {"reflex_rate_source": "given"}
        if rdef.match_sweep:
            log.warning("reflex.rate_per_min=%g is given: reflex.match_sweep=%s is not read", rdef.rate_per_min,
                        rdef.match_sweep)
    else:
        m = matched_rate(tracker, rdef, seed)
        log.info("random reflex: %.3f firings per minute, matched to run %s (%s, seed %d: %g firings in %g s)",
                 m.rate_per_min, m.run_id, m.cell, seed, m.firings, m.duration_s)
        rdef, tags = replace(rdef, rate_per_min=m.rate_per_min), m.tags(rdef.match_sweep)
    return rdef, {"reflex_rate_per_min": repr(float(rdef.rate_per_min)), **tags}


def reflex_tags(rdef: ReflexDef) -> dict:
    """What a control run says of its reflex: ``reflex``, ``reflex_source``, ``reflex_kind`` and, for the threshold
    rule, ``reflex_threshold`` (the tags a random reflex's matching reads: :mod:`transfer.control.matching`)."""
    tags = {"reflex": rdef.name, "reflex_source": rdef.source}
    if rdef.enabled:
        tags["reflex_kind"] = rdef.kind
        if rdef.kind == "threshold":
            tags["reflex_threshold"] = f"{float(rdef.threshold):g}"
    return tags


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
    rdef, rate_tags = resolve_rate(rdef, tracker, int(cfg.seed))  # before the advisers: a missing reference fails fast
    base = {"setting": inputs.setting, "arm": inputs.arm.name, **reflex_tags(rdef), "seed": str(cfg.seed),
            "sweep": sweep, sweep_tag(sweep): "1", "git_commit": git_commit(), "sim_domain": plan.sim_domain,
            "robot_domain": robot.domain.name}
    advisers, _ = obtain_advisers(inputs, plan, tracker, {**base, "stage": "adviser"})
    topo, hordes, real_names = control_topology(inputs, advisers, plan.bank)
    n = int(round(float(cfg.control.duration_s) / period))
    name = f"{inputs.setting}-{inputs.arm.name}-reflex_{rdef.name}-seed{cfg.seed}"
    with tracker.run(name, run_tags(cfg, {**base, **rate_tags, "stage": "control"})) as run:
        run.log_params(flatten(OmegaConf.to_container(cfg, resolve=True)))
        with Simulation(robot) as sim:
            reflex = make_reflex(rdef, period, np.random.default_rng([int(cfg.seed), 0x7EF1E7]),
                                 forward_mm_s=sim.behaviour.wheels(0)[0])
            loop = ControlLoop(topo, hordes, inputs.questions, inputs.features, sim.behaviour, reflex,
                               rdef.watched() if rdef.enabled else ())
            loop.warm_up()
            episode = run_episode(sim, loop, n, counterfactual=bool(cfg.control.counterfactual),
                                  progress=bool(cfg.progress))
        rec, bump = episode.record, episode.bump
        fired = firing_table(episode.firings, bump, rec["value"], _threshold(rdef), episode.horizon, period)
        causes = (collision_causes(bump, rec["by"], rec["action"], rec["value"], _threshold(rdef), episode.horizon,
                                   period, reflex=BY_REFLEX, forward=FORWARD)
                  if np.isfinite(_threshold(rdef)) else None)  # "missed" needs a threshold
        metrics = episode_metrics(bump, period, fired, causes)
        metrics.update({f"perf/{k}": float(v) for k, v in episode.timing.items()})
        metrics["control/reflex_share"] = float(np.mean(rec["by"] == BY_REFLEX))
        if isinstance(reflex, RandomReflex):  # the rate it was set to, and its coin's probability per idle packet
            metrics["control/reflex_rate_per_min_target"] = float(rdef.rate_per_min)
            metrics["control/reflex_q"] = reflex.q
        files = _write(cfg, out_dir, topo, episode, fired, metrics, rdef, run.run_id, tracker.uri,
                       adviser_ids(advisers, plan.uris), rate_tags)
        if causes is not None:  # where each collision began
            files.append(out_dir / "collisions.csv")
            causes.to_csv(files[-1], index=False)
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


def _threshold(rdef: ReflexDef) -> float:
    """The threshold a firing is logged with: nan for a random reflex (its coin does not read one) or none."""
    return float(rdef.threshold) if rdef.enabled and rdef.kind == "threshold" else float("nan")


def _write(cfg, out_dir: Path, topo, episode, fired: pd.DataFrame, metrics: dict, rdef: ReflexDef, run_id, uri,
           advisers: list, rate_tags: dict | None = None) -> list:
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
                                  _threshold(rdef) if np.isfinite(_threshold(rdef)) else None, rec["fired"], fa,
                                  f"{cfg.experiment.name}: adviser={cfg.adviser.arm} reflex={rdef.name} seed={cfg.seed}"))
    files.append(out_dir / "config.yaml")
    files[-1].write_text(OmegaConf.to_yaml(cfg, resolve=True))
    files.append(out_dir / "topology.json")
    files[-1].write_text(json.dumps(topo.describe(), indent=1))
    summary = {"experiment": cfg.experiment.name, "mlflow_run_id": run_id, "tracking_uri": uri,
               "arm": cfg.adviser.arm, "reflex": rdef.name, "reflex_kind": rdef.kind if rdef.enabled else None,
               "reflex_rate": dict(rate_tags or {}), "seed": int(cfg.seed), "advisers": advisers,
               "metrics": {k: (float(v) if np.isfinite(v) else None) for k, v in metrics.items()
                           if k.startswith(("control/", "perf/"))}}
    files.append(out_dir / "summary.json")
    files[-1].write_text(json.dumps(summary, indent=1))
    return files


# ------------------------------------------------------------------------------------------------------------------
# How close is the learned off-policy prediction to its true value?  (python -m transfer.experiments.reflex_control
# offpolicy-error ...)
# ------------------------------------------------------------------------------------------------------------------
def compose_config(overrides) -> "DictConfig":
    """The main app's config (``conf/config.yaml``) with ``overrides``, composed outside a Hydra app."""
    with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
        return compose(config_name="config", overrides=list(overrides))


def _setting_label(beta: float, lam: float) -> str:
    return f"beta={beta:g} lambda={lam:g}" + (" (off-policy TD(lambda), IS)" if beta == 0 else " (GTD(lambda))")


def offpolicy_error_seed(seed: int, settings: list[tuple[float, float]], root: str, every_s: float, horizon: int,
                         overrides=()) -> dict:
    r"""One seed of the off-policy error study: one wander episode of the virtual robot (``control.domain``, the
    ``reality`` domain, no reflex: the same data for every learner setting), the true return of "drive forward from
    here" at every ``every_s`` seconds (:func:`transfer.control.episode.forward_return`), and the prediction of the
    question's GVF at those packets

    * for each learner setting (beta, lambda) of ``settings``: the from-scratch real GVF (``adviser=none``) learning
      on the episode's packets (replayed: :meth:`ControlLoop.replay`, the rows as the loop saw them, rho = pi / mu
      of the logged actions), GTD(lambda) of ``gvf/learners/gtd.py`` Eqs. (1)-(4) at that beta (beta = 0: w stays 0,
      so (3) is theta += alpha delta e with the importance-sampled trace (2): off-policy TD(lambda));
    * the frozen sim-trained adviser (learned in ``sim.domain``, ``nominal``) and the ``frozen`` arm's real GVF (the
      adviser's prediction as a feature), both as configured, learning in the loop.
    """
    cfg = compose_config(["experiment=reflex_control", "adviser=frozen", "reflex=none", f"seed={seed}",
                          f"paths.root={root}", "progress=false", *overrides])
    inputs = transfer_inputs(cfg)
    plan = adviser_plan(cfg, inputs.arm)
    tracker = tracker_for(cfg)
    advisers, _ = obtain_advisers(inputs, plan, tracker, {"setting": inputs.setting, "arm": inputs.arm.name,
                                                         "seed": str(seed), "stage": "adviser",
                                                         "sim_domain": plan.sim_domain})
    topo, hordes, _ = control_topology(inputs, advisers, plan.bank)
    robot = load(robot_config(cfg))
    period = robot.physics.stream_period_s
    n = int(round(float(cfg.control.duration_s) / period))
    q = inputs.questions[0]
    steps = float(q.timescales[0])
    gamma = 1.0 - 1.0 / steps
    name = f"{q.name}_{int(steps)}"
    every = int(round(every_s / period))
    t0 = time.perf_counter()
    with Simulation(robot) as sim:
        loop = ControlLoop(topo, hordes, inputs.questions, inputs.features, sim.behaviour, None, ())
        loop.warm_up()
        ep = run_episode(sim, loop, n, counterfactual=False, keep_rows=True, truth_every=every, truth_gamma=gamma,
                         truth_horizon=horizon)
    wall = time.perf_counter() - t0
    k = np.array([t["k"] for t in ep.truth], dtype=np.int64)
    G = np.array([t["G"] for t in ep.truth])
    scale = float(np.std(G))
    out = {"seed": seed, "packets": n, "period_s": period, "gamma": gamma, "horizon": horizon, "every": every,
           "samples": int(k.size), "scale": scale, "mean_return": float(G.mean()), "episode_wall_s": wall,
           "collisions": int(len(onsets(ep.bump))), "settings": {}}
    Yloop = ep.record["Y"]
    for label, gvf in (("frozen adviser (nominal, as configured)", f"adv0_{name}"),
                       ("frozen arm's real GVF (as configured)", name)):
        out["settings"][label] = prediction_error(k, Yloop[k, ep.names.index(gvf)], G, period, scale)
    zeros = np.zeros(n, dtype=np.int8)
    for beta, lam in settings:
        c2 = compose_config(["experiment=reflex_control", "adviser=none", "reflex=none", f"seed={seed}",
                             f"paths.root={root}", f"learner.beta={beta}", f"learner.lam={lam}", *overrides])
        in2 = transfer_inputs(c2)
        topo2, hordes2, _ = control_topology(in2, [])
        replay = ControlLoop(topo2, hordes2, in2.questions, in2.features)
        t1 = time.perf_counter()
        try:
            Y = replay.replay(ep.rows, zeros, zeros.astype(bool))
            err = prediction_error(k, Y[k, topo2.names.index(name)], G, period, scale)
        except FloatingPointError as e:  # diverged: reported as such, never dropped
            err = {"nrmse": float("inf"), "bias": float("nan"), "n": int(k.size), "diverged": str(e), "minutes": {}}
        err["learn_wall_s"] = time.perf_counter() - t1
        out["settings"][_setting_label(beta, lam)] = err
    return out


def offpolicy_error_report(results: list[dict], command: str, out: Path) -> Path:
    """The study's results file (``out``.md, .json, .csv and the figure ``out``_nrmse_per_minute.png): per learner
    setting the NRMSE against the true return over the episode, from minute 2 on, per minute, and the bias, mean over
    seeds with 95 % t-intervals."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    labels = list(dict.fromkeys(lab for r in results for lab in r["settings"]))
    minutes = sorted({int(m) for r in results for s in r["settings"].values() for m in s.get("minutes", {})})
    rows, curves = [], {}
    for lab in labels:
        per = [r["settings"][lab] for r in results if lab in r["settings"]]
        row = {"setting": lab, "seeds": len(per), "diverged": sum("diverged" in p for p in per)}
        for key in ("nrmse", "nrmse_from_minute_2", "bias"):
            m, lo, hi = mean_ci([p.get(key, np.nan) for p in per])
            row.update({key: m, f"{key}_low": lo, f"{key}_high": hi})
        cur = {"minute": minutes, "n": len(per), "mean": [], "low": [], "high": []}
        for mi in minutes:
            m, lo, hi = mean_ci([p["minutes"].get(mi, p["minutes"].get(str(mi), {})).get("nrmse", np.nan)
                                 for p in per])
            cur["mean"].append(m), cur["low"].append(lo), cur["high"].append(hi)
            row[f"nrmse_min_{mi}"] = m
        curves[lab] = cur
        rows.append(row)
    table = pd.DataFrame(rows)
    table.to_csv(out.with_suffix(".csv"), index=False)
    out.with_suffix(".json").write_text(json.dumps({"command": command, "results": results}, indent=1,
                                                   default=lambda x: None))
    fig = plot_prediction_error(out.with_name(out.name + "_nrmse_per_minute.png"), curves,
                                "bump_fwd_33 against its true return (drive forward from here)")

    def f(v, d=3):
        return "–" if v is None or not np.isfinite(v) else f"{v:.{d}f}"

    r0 = results[0]
    lines = [f"# The off-policy prediction against its true value", "",
             f"*{_dt.date.today():%Y-%m-%d}, commit `{git_commit()[:7]}`; {machine_kind()}.*", "", "```bash",
             command, "```", "",
             f"Seeds {', '.join(str(r['seed']) for r in results)}: one {r0['packets'] * r0['period_s'] / 60:.0f}-minute "
             f"wander episode each of the virtual Create 2 in the `reality` domain (`box_room`, no reflex: the same "
             f"data for every setting). Every {r0['every'] * r0['period_s']:g} s ({r0['samples']} states per episode) "
             f"the simulator is saved, driven forward for {r0['horizon']} packets (gamma^H = "
             f"{r0['gamma'] ** r0['horizon']:.1e}) and restored: the return G of bump onsets discounted by gamma = "
             f"{r0['gamma']:.4f} is the true value of `bump_fwd_33` at that state. NRMSE = RMSE(prediction - G) / "
             f"std(G) (std over the episode's sampled states, one scale per seed); bias = mean(prediction - G). "
             f"Mean over seeds, 95 % t-interval. The learners learn from scratch (`adviser=none`, alpha = 0.1, "
             f"tile-coded features of `conf/experiment/reflex_control.yaml`) on the episode's packets with rho = pi/mu "
             f"of the logged actions; beta = 0 is off-policy TD(lambda) with importance sampling (GTD(lambda)'s w "
             f"stays 0).", "",
             "| setting | seeds | NRMSE, episode | NRMSE, minutes 2-10 | bias | " +
             " | ".join(f"min {m}" for m in minutes) + " |",
             "|---|---|---|---|---|" + "---|" * len(minutes)]
    for r in rows:
        lines.append(f"| {r['setting']} | {r['seeds']}{' (' + str(r['diverged']) + ' diverged)' if r['diverged'] else ''}"
                     f" | {f(r['nrmse'])} [{f(r['nrmse_low'])}, {f(r['nrmse_high'])}] "
                     f"| {f(r['nrmse_from_minute_2'])} [{f(r['nrmse_from_minute_2_low'])}, "
                     f"{f(r['nrmse_from_minute_2_high'])}] | {f(r['bias'])} [{f(r['bias_low'])}, {f(r['bias_high'])}] | "
                     + " | ".join(f(r.get(f"nrmse_min_{m}"), 2) for m in minutes) + " |")
    lines += ["", f"Per seed: std(G) {', '.join(f(r['scale']) for r in results)}; mean G "
                  f"{', '.join(f(r['mean_return']) for r in results)}; collisions "
                  f"{', '.join(str(r['collisions']) for r in results)}.", "",
              f"![NRMSE per minute]({fig.name})", ""]
    md = out.with_suffix(".md")
    md.write_text("\n".join(lines))
    return md


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m transfer.experiments.reflex_control",
                                 description="Studies of experiment=reflex_control")
    sub = ap.add_subparsers(dest="study", required=True)
    s = sub.add_parser("offpolicy-error", help="the off-policy prediction's NRMSE against its true return")
    s.add_argument("--seeds", type=int, nargs="+", required=True)
    s.add_argument("--beta", type=float, nargs="+", default=[0.0, 0.001, 0.01, 0.05])
    s.add_argument("--lam", type=float, nargs="+", default=[0.0, 0.5, 0.9])
    s.add_argument("--every-s", type=float, default=3.0)
    s.add_argument("--horizon", type=int, default=200, help="packets of each forward rollout")
    s.add_argument("--root", default="runs/h26", help="paths.root: MLflow store and adviser cache")
    s.add_argument("--work", type=Path, default=Path("runs/h26-offpolicy"), help="per-seed results (resumable)")
    s.add_argument("--out", type=Path, default=None, help="the results file (without suffix); default: WORK/report")
    s.add_argument("--aggregate-only", action="store_true", help="only write the report from WORK's seeds")
    s.add_argument("overrides", nargs="*", help="config overrides (key=value) for every episode")
    a = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="[%(asctime)s] %(message)s", datefmt="%H:%M:%S")
    logging.getLogger("mlflow").setLevel(logging.WARNING)
    a.work.mkdir(parents=True, exist_ok=True)
    settings = [(b, lam) for lam in a.lam for b in a.beta]
    if not a.aggregate_only:
        for seed in a.seeds:
            path = a.work / f"seed_{seed}.json"
            if path.exists():
                log.info("offpolicy-error: seed %d done before (%s)", seed, path)
                continue
            res = offpolicy_error_seed(seed, settings, a.root, a.every_s, a.horizon, a.overrides)
            path.write_text(json.dumps(res, indent=1, default=lambda x: None))
            log.info("offpolicy-error: seed %d: %s", seed, ", ".join(
                f"{k}: {v['nrmse']:.3f}" for k, v in res["settings"].items()))
    results = [json.loads((a.work / f"seed_{s}.json").read_text()) for s in a.seeds
               if (a.work / f"seed_{s}.json").exists()]
    command = "python -m transfer.experiments.reflex_control " + " ".join(sys.argv[1:] if argv is None else argv)
    md = offpolicy_error_report(results, command, a.out or a.work / "report")
    print(md.read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
