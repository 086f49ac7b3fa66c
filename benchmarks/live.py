"""Benchmark the live loop: the highest stream rate it sustains, against the robot's ~64 Hz (one frame per 15 ms).

    python benchmarks/live.py [--json PATH] [--arm frozen] [--log LightBump_R3_wall_1.txt] [--repeat 3]

The workload is the ``lightbump_transfer`` real-log topology (the real GVFs of the six light-bump questions at 8 and
32 steps, plus the frozen adviser's layer for ``--arm frozen``), fed the frames of a real Roomba log (Clemson
RoombaCI, packets 46-51 encoded as the robot streams them) as fast as possible through what a live session does per
read: append to the capture (.oi + .times.csv on disk), parse incrementally (:class:`transfer.live.parser.
StreamParser`), build the learning table and step the topology once per frame (:class:`transfer.live.learner.
LiveLearner`).  Two read sizes: one frame per read (a learner keeping up with the robot) and 4 KiB per read (a
learner catching up on a backlog).  The serial port and MLflow are left out (the port is the robot's pace; MLflow
is sent a batch every 2 s).
"""
from __future__ import annotations

import argparse
import copy
import json
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

ROBOT_HZ = 1 / 0.015
LOG_DIR = ROOT.parent / "shared" / "real" / "clemson-roomba-lightbump"


def _setup(arm: str):
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    import transfer.live.config  # noqa: F401
    from transfer.infra.tracking import tracker_from
    from transfer.live.session import learning_setup

    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        cfg = compose("live", ["experiment=lightbump_transfer", f"adviser={arm}", "tracking=none"])
    return cfg, learning_setup(cfg, tracker_from(OmegaConf.to_object(cfg.tracking), cfg.experiment.name))


def _frames(log: Path, repeat: int) -> bytes:
    from irobot.logs import load_log
    from irobot.logs.oi import encode_frames

    table, _ = load_log(log, format="clemson_lightbump")
    data, _ = encode_frames(table, [46, 47, 48, 49, 50, 51])
    return data * repeat


def bench(cfg, setup, data: bytes, read_size: int) -> dict:
    from transfer.live.capture import CaptureWriter
    from transfer.live.learner import LiveLearner
    from transfer.live.parser import StreamParser

    topo, hordes = setup[0], setup[1]
    learner = LiveLearner(topo, copy.deepcopy(hordes), cfg.transfer.questions, cfg.transfer.features, 0.015)
    learner.warm_up()
    parser = StreamParser()
    with tempfile.TemporaryDirectory() as d, CaptureWriter(Path(d) / "bench.oi") as capture:
        w0, c0 = time.perf_counter(), time.process_time()
        for i in range(0, len(data), read_size):
            chunk = data[i:i + read_size]
            capture.write(chunk, time.perf_counter() - w0)
            got = parser.feed(chunk)
            if got.n_frames:
                learner.learn(got.table)
        wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    frames = parser.counts["frames"]
    assert frames == learner.steps
    return {"read_bytes": read_size, "frames": frames, "wall_s": round(wall, 3), "cpu_s": round(cpu, 3),
            "frames_per_s": round(frames / wall, 1), "frames_per_s_cpu": round(frames / cpu, 1),
            "x_robot_rate": round(frames / wall / ROBOT_HZ, 1), "learn_us_per_step": round(learner.learn_s / frames * 1e6, 1),
            "max_step_ms": round(learner.max_step_s * 1e3, 2), "steps_over_15ms": learner.slow_steps}


def gc_pause(repeats: int = 3) -> dict:
    """The longest pause of a full garbage collection in this process (the live set-up imported and built), before
    and after ``gc.freeze()`` (what ``transfer.live.session`` does before the stream): best of ``repeats``, ms."""
    import gc

    def best():
        out = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            gc.collect()
            out.append((time.perf_counter() - t0) * 1e3)
        return round(min(out), 3)

    objects = len(gc.get_objects())
    before = best()
    gc.freeze()
    try:
        after = best()
    finally:
        gc.unfreeze()
    return {"objects": objects, "full_collection_ms": before, "after_freeze_ms": after}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", type=Path, help="write the results here")
    ap.add_argument("--arm", default="frozen", help="adviser arm: none | frozen | ensemble")
    ap.add_argument("--log", default="LightBump_R3_wall_1.txt", help=f"a real log in {LOG_DIR}")
    ap.add_argument("--repeat", type=int, default=3, help="feed the log this many times")
    args = ap.parse_args(argv)
    cfg, setup = _setup(args.arm)
    data = _frames(LOG_DIR / args.log, args.repeat)
    frame_len = 3 + 6 * 3
    results = [bench(cfg, setup, data, frame_len), bench(cfg, setup, data, 4096)]
    topo = setup[0]
    print(f"workload: lightbump_transfer, arm {args.arm}: {len(topo.names)} GVFs in {len(topo.layers)} layers, "
          f"{sum(s.n_features for s in topo.specs)} features; {results[0]['frames']} frames of {args.log}")
    for r in results:
        print(f"  reads of {r['read_bytes']:5d} B: {r['frames_per_s']:8.1f} frames/s ({r['x_robot_rate']:5.1f}x the "
              f"robot's {ROBOT_HZ:.1f} Hz; CPU {r['frames_per_s_cpu']:.1f}/s), learning {r['learn_us_per_step']:.0f} "
              f"us/step, slowest step {r['max_step_ms']:.2f} ms, {r['steps_over_15ms']} over 15 ms")
    g = gc_pause()
    print(f"  a full garbage collection over the set-up's {g['objects']} objects holds every thread (the reader's "
          f"safety stop too) {g['full_collection_ms']:.1f} ms; after gc.freeze() (the session does it before the "
          f"stream) {g['after_freeze_ms']:.3f} ms")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"arm": args.arm, "log": args.log, "robot_hz": ROBOT_HZ, "results": results,
                                         "gc": g}, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
