"""Benchmark what a bank that grows costs the live learner per step: the safe arm's live topology without growth,
with one member to come (asleep: the Hedges take their sleeping-member path), and after that member joined.

    python benchmarks/live_growth.py [--json PATH] [--log LightBump_R3_wall_1.txt] [--repeats 5] [--steps 1500]

The workload is ``lightbump_transfer``'s ``adviser=safe`` bank (its 21 advisers, from the cache or trained once) as a
live session builds it (:func:`transfer.live.session.learning_setup`), stepped one frame at a time by
:class:`transfer.live.learner.LiveLearner` on the light-bump signals of a real Roomba log.  The three variants are
timed interleaved, best of ``--repeats``, each on fresh copies of the learners (these machines drift 2-4x within
minutes: only a side-by-side comparison means anything).  The robot's period is 15 ms a step.
"""
from __future__ import annotations

import argparse
import copy
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

LOG_DIR = ROOT.parent / "shared" / "real" / "clemson-roomba-lightbump"


def _setup(grow: bool):
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    from omegaconf import OmegaConf

    import transfer.live.config  # noqa: F401
    from transfer.infra.tracking import tracker_from
    from transfer.live.session import learning_setup

    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        cfg = compose("live", ["experiment=lightbump_transfer", "adviser=safe", "tracking=none",
                               f"adviser.bank.grow.enabled={str(grow).lower()}"])
    return cfg, learning_setup(cfg, tracker_from(OmegaConf.to_object(cfg.tracking), cfg.experiment.name))


def _time(cfg, topo, hordes, pending, frames, join_member=None) -> dict:
    from transfer.live.learner import LiveLearner

    learner = LiveLearner(topo, copy.deepcopy(hordes), cfg.transfer.questions, cfg.transfer.features, 0.015)
    learner.warm_up()
    if join_member is not None:  # joined before the first step: every member awake
        copy.deepcopy(pending).join(learner.online, join_member, 0)
    learner.learn(frames)
    n = learner.steps
    return {"us_per_step": learner.learn_s / n * 1e6, "max_step_ms": learner.max_step_s * 1e3, "steps": n}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", type=Path, help="write the results here")
    ap.add_argument("--log", default="LightBump_R3_wall_1.txt", help=f"a real log in {LOG_DIR}")
    ap.add_argument("--repeats", type=int, default=5, help="interleaved rounds; the best of each variant is kept")
    ap.add_argument("--steps", type=int, default=1500, help="frames per timing")
    args = ap.parse_args(argv)
    from irobot.logs import load_log

    table, _ = load_log(LOG_DIR / args.log, format="clemson_lightbump")
    frames = table.iloc[:args.steps].reset_index(drop=True)
    cfg0, (topo0, hordes0, _, advisers, _) = _setup(False)
    cfg1, (topo1, hordes1, _, _, grow) = _setup(True)
    pending = grow[2]
    member = advisers[0]  # any adviser of the bank's spec: the cost does not depend on its weights
    variants = {"safe, no growth": lambda: _time(cfg0, topo0, hordes0, None, frames),
                "safe, one member to come (asleep)": lambda: _time(cfg1, topo1, hordes1, pending, frames),
                "safe, the member joined": lambda: _time(cfg1, topo1, hordes1, pending, frames, member)}
    best: dict = {}
    for _ in range(args.repeats):
        for name, fn in variants.items():
            r = fn()
            if name not in best or r["us_per_step"] < best[name]["us_per_step"]:
                best[name] = r
    base = best["safe, no growth"]["us_per_step"]
    print(f"workload: lightbump_transfer adviser=safe, {len(advisers)} advisers; {args.steps} frames of {args.log}; "
          f"best of {args.repeats} interleaved; the robot's period is 15000 us")
    for name, r in best.items():
        print(f"  {name:36s} {r['us_per_step']:8.0f} us/step ({r['us_per_step'] / base:4.2f}x), slowest step "
              f"{r['max_step_ms']:.2f} ms")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"log": args.log, "repeats": args.repeats, "results": best}, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
