"""Sweep throughput of the headline (``make run``): jobs per minute of the lightbump_transfer sweep -- the arms x step
sizes x the real Roomba logs, the joblib launcher on both cores -- with a warm cache (the simulated sessions and the
trained advisers made once, before any timed sweep), this checkout against an earlier commit of the code, in the same
run: each version in its own ``paths.root`` (cache and store), the earlier one from a ``git worktree`` at ``--before``
run by this checkout's interpreter, the versions interleaved, the best of ``--repeats`` sweeps each (these machines
drift 2-4x within minutes).  Every timed sweep writes a fresh MLflow store, so that no job is skipped (the
resume check runs, as in ``make run``, and finds nothing) and the stores do not grow from one repeat to the next.

    python benchmarks/sweep.py [--before REF] [--logs N] [--arms A,B] [--alphas X,Y] [--repeats R] [--json PATH]

The real logs: ``../shared/real/clemson-roomba-lightbump`` or ``runs/data/clemson-roomba`` (``make real-data``).
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
#: the code before issue 24's cuts (tracking per batch, advisers shared per process, no plots per job, ...)
BEFORE = "eb788dc"
PLACES = (ROOT.parent / "shared" / "real" / "clemson-roomba-lightbump", ROOT / "runs" / "data" / "clemson-roomba")


def real_logs(n: int) -> list[Path]:
    for place in PLACES:
        logs = sorted(place.glob("LightBump_*.txt"))
        if len(logs) >= 5:
            return logs[:n]
    raise SystemExit(f"benchmarks/sweep.py: the real Roomba logs are in neither {PLACES[0]} nor {PLACES[1]}: "
                     "`make real-data` fetches them")


def worktree(ref: str, where: Path) -> Path:
    """A detached worktree of ``ref`` at ``where`` (made once; reused while it is at that commit)."""
    want = subprocess.run(["git", "-C", str(ROOT), "rev-parse", ref], check=True, capture_output=True,
                          text=True).stdout.strip()
    if where.exists():
        have = subprocess.run(["git", "-C", str(where), "rev-parse", "HEAD"], capture_output=True, text=True)
        if have.returncode == 0 and have.stdout.strip() == want:
            return where
        subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(where)], check=False)
    where.parent.mkdir(parents=True, exist_ok=True)
    subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(where), want], check=True,
                   capture_output=True)
    return where


def sweep(code: Path, root: Path, logs, arms: str, alphas: str, name: str, jobs: int, store: str) -> float:
    """Seconds of wall time of one sweep of the code at ``code`` (run from there, so its own conf/ and packages), as
    ``make run`` runs it (no figures per job: the report draws them)."""
    cmd = [sys.executable, "-m", "transfer.app", "-m", "experiment=lightbump_transfer", f"adviser={arms}",
           f"learner.alpha={alphas}", f"real.path={','.join(str(p) for p in logs)}", f"transfer.sweep={name}",
           "progress=false", "plot.enabled=false", f"paths.root={root}", f"tracking.uri=sqlite:///{root}/{store}.db",
           "hydra/launcher=joblib", f"hydra.launcher.n_jobs={jobs}"]
    env = {**os.environ, "PYTHONPATH": str(code)}
    t0 = time.perf_counter()
    done = subprocess.run(cmd, cwd=code, env=env, capture_output=True, text=True)
    dt = time.perf_counter() - t0
    if done.returncode != 0:
        raise SystemExit(f"benchmarks/sweep.py: the sweep of {code} failed:\n{done.stdout[-3000:]}\n"
                         f"{done.stderr[-3000:]}")
    return dt


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--before", default=BEFORE, help="the commit to compare against (default: %(default)s)")
    ap.add_argument("--logs", type=int, default=5, help="how many of the five real logs (default: %(default)s)")
    ap.add_argument("--arms", default="none,warm_start,bank,safe")
    ap.add_argument("--alphas", default="0.1,0.3,1.0")
    ap.add_argument("--jobs", type=int, default=2, help="joblib launcher's n_jobs (default: %(default)s)")
    ap.add_argument("--repeats", type=int, default=2, help="timed sweeps per version (default: %(default)s)")
    ap.add_argument("--bench-root", type=Path, default=ROOT / "runs" / "bench" / "sweep")
    ap.add_argument("--json", type=Path, default=None, help="write the results here")
    a = ap.parse_args(argv)
    logs = real_logs(a.logs)
    n_jobs = len(a.arms.split(",")) * len(a.alphas.split(",")) * len(logs)
    versions = {"before": worktree(a.before, a.bench_root / "code-before"), "after": ROOT}
    roots = {v: a.bench_root / v for v in versions}
    warm = {}
    for v, code in versions.items():  # the warm-up: makes the cache (and is the cold figure, for the record)
        warm[v] = sweep(code, roots[v], logs, a.arms, a.alphas, f"bench-{v}-warmup", a.jobs, f"warmup-{time.time_ns()}")
        print(f"{v:6s} warm-up (cold cache): {warm[v]:6.1f} s for {n_jobs} jobs", flush=True)
    best = {v: float("inf") for v in versions}
    for i in range(a.repeats):  # interleaved
        for v, code in versions.items():
            dt = sweep(code, roots[v], logs, a.arms, a.alphas, f"bench-{v}-{i}", a.jobs, f"timed-{time.time_ns()}")
            best[v] = min(best[v], dt)
            print(f"{v:6s} repeat {i}: {dt:6.1f} s, {60 * n_jobs / dt:5.1f} jobs/min", flush=True)
    rate = {v: 60 * n_jobs / best[v] for v in versions}
    print(f"headline sweep, {n_jobs} jobs ({a.arms} x alpha {a.alphas} x {len(logs)} real logs), warm cache, "
          f"n_jobs={a.jobs}, best of {a.repeats}: {a.before} {rate['before']:.1f} jobs/min ({best['before']:.0f} s), "
          f"this checkout {rate['after']:.1f} jobs/min ({best['after']:.0f} s): {rate['after'] / rate['before']:.2f}x")
    if a.json:
        a.json.parent.mkdir(parents=True, exist_ok=True)
        a.json.write_text(json.dumps({"n_jobs": n_jobs, "before": a.before, "jobs_per_min": rate, "best_s": best,
                                      "cold_s": warm, "repeats": a.repeats}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
