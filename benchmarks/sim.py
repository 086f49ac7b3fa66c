"""Benchmark the simulator: simulated seconds per wall second while recording a session with all sensors.

    python benchmarks/sim.py [--json PATH] [--duration 1200] [--robots create1 create2] [--behaviour spin_random_speed]

Default: the 20-minute ``spin_random_speed`` session of the paper on ``tape_floor``, for each robot.  Wall time
covers building the scene, stepping, the sensor models and the log table (not Parquet I/O).  CPU time (this
process only) is reported too: on a shared machine it is the steadier figure.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from sim.config import compose, load  # noqa: E402
from sim.simulation import Simulation  # noqa: E402


def bench(robot: str, behaviour: str, arena: str, duration: float, seed: int = 0) -> dict:
    cfg = load(compose([f"sim/robot={robot}", f"sim/behaviour={behaviour}", f"sim/arena={arena}",
                        f"seed={seed}"]).sim)
    w0, c0 = time.perf_counter(), time.process_time()
    with Simulation(cfg) as sim:
        df = sim.run(duration_s=duration)
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    return {"robot": robot, "behaviour": behaviour, "arena": arena, "sim_s": duration, "wall_s": round(wall, 3),
            "cpu_s": round(cpu, 3), "realtime_factor": round(duration / wall, 1),
            "realtime_factor_cpu": round(duration / cpu, 1), "packets": len(df), "rays_per_packet": sim.rig.n_rays,
            "physics_step_s": cfg.physics.step_s}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", type=Path, help="write the results here")
    ap.add_argument("--duration", type=float, default=1200.0, help="simulated seconds per session")
    ap.add_argument("--robots", nargs="+", default=["create1", "create2"])
    ap.add_argument("--behaviour", default="spin_random_speed")
    ap.add_argument("--arena", default="tape_floor")
    args = ap.parse_args(argv)
    results = [bench(r, args.behaviour, args.arena, args.duration) for r in args.robots]
    for r in results:
        print(f"{r['robot']:8s} {r['behaviour']:18s} {r['sim_s']:7.0f} s simulated in {r['wall_s']:6.2f} s wall "
              f"({r['realtime_factor']:6.1f}x real time; CPU {r['cpu_s']:.2f} s, {r['realtime_factor_cpu']:.1f}x), "
              f"{r['rays_per_packet']} rays/packet, physics step {r['physics_step_s'] * 1000:g} ms")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"results": results}, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
