"""Soak test (issue 6, "Long runs"): a 2-hour-equivalent robot log through the full transfer topology.

The shipped surrogate log (``real_logs/create1_spin_reality.parquet``, 79,198 packets, 1200 s at the 15 ms Open
Interface period) is tiled six times, ``t`` shifted to stay strictly increasing: 475,188 packets, 7200 s.  It is
written as a Parquet log and read back through ``load_real`` like any real log, and learnt online through the topology
of ``experiment=create_transfer adviser=frozen``: the frozen adviser layer (trained on a short simulated session)
and the real layer, whose features include the adviser's outputs.

Measured along the run through the ``callback`` of ``Topology.run`` (every ``EVERY`` steps): the resident set size
(``/proc/self/statm``), the peak RSS (``getrusage(...).ru_maxrss``), wall and process CPU time.  Asserted:

* memory bounded: the RSS grows from the start (after the first 10 % of steps) to the end by less than
  ``RSS_BOUND_MB`` beyond the pages of the predictions array written in between (it is preallocated with
  ``np.zeros``, whose pages become resident as they are first written).  Reported beside it, at the start and the
  end: the transparent huge pages (numpy asks for them on large arrays, so the predictions array becomes resident in
  2 MB steps, and khugepaged may fill partly used 2 MB ranges later) and glibc's malloc heap (mallinfo2), which
  tell allocator and kernel effects from a leak;
* no slowdown: the throughput of the last 10 % of steps is at least ``MIN_RATIO`` times that of the first 10 %.  The
  figures reported are the plain means over each window (steps / wall s and steps / CPU s); the assertion uses the
  median over the ``EVERY``-step chunks of each window, in steps per second of process CPU time, which other
  engineers' jobs on a shared 2-core machine shift much less (there, window means varied by up to 15 % between runs,
  and 10,000-step chunks from 4,000 to 6,200 steps/CPU-s without a trend); and the same median in wall time whenever
  this process had the CPU (CPU share >= 90 %) in both windows.  A per-step cost that grows with t moves every
  chunk, and the median with them.  Also reported: a linear fit of the per-step CPU cost over all chunks (cost at the
  end / at the start);
* no growth trend: least-squares slopes over the run, per hour of log, of the RSS beyond the prediction rows (below
  ``RSS_SLOPE_BOUND_MB_PER_H``) and of the per-step CPU cost relative to its start (below
  ``COST_GROWTH_BOUND_PER_H``), by ``growth_slopes`` / ``growth_failures``, whose bounds the fast
  ``test_growth_slope_bounds`` checks on synthetic runs (a healthy run, an allocator jump, a leak, a slowdown);
* the predictions stay finite and the real GVFs predict the last tile of the log better than the first.

The figures are printed (``pytest -s``) and written to ``runs/soak.json`` (with the RSS and throughput curve every
10,000 steps).  Run it with ``python -m pytest -m slow tests/test_soak.py -s`` (about two minutes; marked slow, so
``make test`` leaves it out).  Linux only (``/proc``).  The fast test of the hook, ``test_run_callback_every_steps``,
is part of ``make test``, and so is ``test_growth_slope_bounds``.
"""
import ctypes
import gc
import json
import math
import os
import platform
import resource
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import ROOT

SHIPPED = ROOT / "real_logs" / "create1_spin_reality.parquet"
OUT = ROOT / "runs" / "soak.json"
TILES = 6  # 6 x 1200 s = 2 h
EVERY = 1000  # steps between samples
WINDOW = 0.10  # first / last 10 % of the steps
RSS_BOUND_MB = 50.0
MIN_RATIO = 0.8
MB = 2.0 ** 20
#: Bound on the fitted growth of the RSS beyond the prediction rows, per hour of log (about 240,000 steps at 15 ms).
#: A leak of one Python float per step (24 bytes) grows 5.5 MB/h, of one small numpy array per step (>= 100 bytes)
#: 23 MB/h.  The allocator and the kernel move the RSS in steps (2 MB transparent huge pages, arena growth), and a
#: least-squares slope turns one jump of h MB in the middle of the 1.8 h fitted into 1.5 h / 1.8 MB/h: 10 MB/h
#: tolerates a 12 MB jump there and fails any per-step leak of more than ~44 bytes.  (Measured here: -0.02 MB/h.)
RSS_SLOPE_BOUND_MB_PER_H = 10.0
#: Bound on the fitted growth of the per-step CPU cost, relative to its fitted start, per hour of log: the slowdown
#: that MIN_RATIO allows over the whole 2 h (1 / 0.8 = +25 %), spread over its hours.  The fit over all chunks is
#: steadier than either window (chunks scatter +-20 % without a trend; the slope's error is ~2 % over the run).
#: (Measured here: -6.5 %/h, the start of that run being the more contended.)
COST_GROWTH_BOUND_PER_H = (1 / MIN_RATIO - 1) / 2.0


_PAGE = os.sysconf("SC_PAGE_SIZE")


def _rss() -> int:
    """Current resident set size in bytes (second field of /proc/self/statm, in pages)."""
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * _PAGE


def _maxrss() -> int:
    """Peak resident set size so far in bytes (ru_maxrss is in KiB on Linux)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


class _MallInfo2(ctypes.Structure):
    _fields_ = [(n, ctypes.c_size_t) for n in ("arena", "ordblks", "smblks", "hblks", "hblkhd", "usmblks", "fsmblks",
                                               "uordblks", "fordblks", "keepcost")]


def _breakdown() -> dict:
    """Where the resident memory is (MB): AnonHugePages (transparent huge pages; numpy asks for them on large arrays,
    the predictions array among them) from /proc/self/smaps_rollup, and glibc's malloc heap (arena, bytes in use)."""
    out = {}
    try:
        with open("/proc/self/smaps_rollup") as f:
            for line in f:
                key, *val = line.split()
                if key in ("Rss:", "AnonHugePages:"):
                    out[key[:-1].lower()] = int(val[0]) / 1024
    except OSError:
        pass
    try:
        libc = ctypes.CDLL("libc.so.6")
        libc.mallinfo2.restype = _MallInfo2
        m = libc.mallinfo2()
        out.update(malloc_heap=m.arena / MB, malloc_in_use=m.uordblks / MB, malloc_mmapped=m.hblkhd / MB)
    except (OSError, AttributeError):
        pass
    return out


def _tiled_log(path: Path) -> tuple[int, float]:
    """Write the shipped log tiled TILES times (t shifted by one log length + one median step); rows, duration."""
    from irobot.logs import load_log, save_log

    base, report = load_log(SHIPPED)
    t = base["t"].to_numpy(dtype=np.float64)
    period = t[-1] - t[0] + float(np.median(np.diff(t)))
    long = pd.concat([base.assign(t=t + k * period) for k in range(TILES)], ignore_index=True)
    assert np.all(np.diff(long["t"].to_numpy()) > 0)
    meta = dict(report.metadata, notes=f"soak test: {SHIPPED.name} tiled {TILES} times, t shifted by {period:.6f} s")
    save_log(long, path, metadata=meta)
    return len(long), float(long["t"].iloc[-1] - long["t"].iloc[0])


def _window(marks, lo: int, hi: int) -> dict:
    """Throughput between the marks lo and hi: the mean over the window and the median over its chunks."""
    a, b = marks[lo], marks[hi]
    steps = b["t"] - a["t"]
    wall, cpu = b["wall"] - a["wall"], b["cpu"] - a["cpu"]
    ch = marks[lo:hi + 1]
    d = np.array([q["t"] - p["t"] for p, q in zip(ch, ch[1:])], dtype=np.float64)
    cw = np.array([q["wall"] - p["wall"] for p, q in zip(ch, ch[1:])])
    cc = np.array([q["cpu"] - p["cpu"] for p, q in zip(ch, ch[1:])])
    return {"from_step": a["t"], "to_step": b["t"], "steps": steps, "wall_s": wall, "cpu_s": cpu,
            "steps_per_s": steps / wall, "steps_per_cpu_s": steps / cpu, "cpu_share": cpu / wall,
            "chunks": len(d), "median_chunk_steps_per_s": float(np.median(d / cw)),
            "median_chunk_steps_per_cpu_s": float(np.median(d / cc)),
            "min_max_chunk_steps_per_cpu_s": [float(np.min(d / cc)), float(np.max(d / cc))]}


def _point(marks, i: int, row_bytes: int) -> dict:
    """One point of the curve in soak.json: RSS (MB), RSS beyond the prediction rows written, wall and CPU
    throughput over the 10 samples before it."""
    m, p = marks[i], marks[max(i - 10, 0)]
    d = m["t"] - p["t"]
    return {"step": m["t"], "rss_mb": m["rss"] / MB, "rss_beyond_predictions_mb": (m["rss"] - m["t"] * row_bytes) / MB,
            "steps_per_s": d / (m["wall"] - p["wall"]) if d else None,
            "steps_per_cpu_s": d / (m["cpu"] - p["cpu"]) if d else None}


def growth_slopes(steps, excess_bytes, chunk_mid, chunk_cost, dt_s: float) -> dict:
    """The growth the soak asserts, per hour of log (``dt_s`` seconds of log per step): the least-squares slope of the
    RSS beyond the prediction rows (``excess_bytes`` at the sample ``steps``) in MB per hour, and that of the CPU cost
    per step (``chunk_cost`` CPU s per step of the chunk centred at ``chunk_mid``) relative to its fitted value at
    step 0, per hour."""
    steps_per_hour = 3600.0 / dt_s
    mem = np.polyfit(np.asarray(steps, dtype=np.float64), np.asarray(excess_bytes, dtype=np.float64), 1)[0]
    b1, b0 = np.polyfit(np.asarray(chunk_mid, dtype=np.float64), np.asarray(chunk_cost, dtype=np.float64), 1)
    return {"rss_mb_per_hour": float(mem * steps_per_hour / MB),
            "cpu_cost_growth_per_hour": float(b1 * steps_per_hour / b0)}


def growth_failures(slopes: dict) -> list[str]:
    """What is wrong with the growth slopes (empty: within the bounds)."""
    out = []
    if not slopes["rss_mb_per_hour"] < RSS_SLOPE_BOUND_MB_PER_H:
        out.append(f"memory grows {slopes['rss_mb_per_hour']:.1f} MB per hour of log beyond the predictions "
                   f"(bound {RSS_SLOPE_BOUND_MB_PER_H:g})")
    if not slopes["cpu_cost_growth_per_hour"] < COST_GROWTH_BOUND_PER_H:
        out.append(f"the CPU cost per step grows {slopes['cpu_cost_growth_per_hour']:.1%} per hour of log "
                   f"(bound {COST_GROWTH_BOUND_PER_H:.1%})")
    return out


def _synthetic(leak_bytes_per_step=0.0, jumps=(), cost_growth=0.0, n=475_000, seed=0):
    """Samples of a 2 h soak like the real one: the RSS beyond the predictions with allocator noise (0.5 MB), 2 MB
    huge pages filled and split, ``jumps`` (step, MB) and a per-step leak; chunk CPU costs scattered +-20 % around a
    cost that grows by ``cost_growth`` over the run."""
    rng = np.random.default_rng(seed)
    steps = np.arange(0, n, EVERY)
    excess = 300 * MB + rng.normal(0, 0.5 * MB, steps.size) + leak_bytes_per_step * steps
    excess += 2 * MB * ((rng.random(steps.size) < 0.01).cumsum() % 2)
    for at, mb in jumps:
        excess += (steps >= at) * mb * MB
    mid = steps[:-1] + EVERY / 2
    cost = 2e-4 * (1 + cost_growth * mid / n) * rng.uniform(0.8, 1.2, mid.size)
    return growth_slopes(steps, excess, mid, cost, 0.015)


def test_growth_slope_bounds():
    """The soak's slope assertion (fast; part of ``make test``): a healthy run passes, a leak or a slowdown fails."""
    healthy = _synthetic()
    assert growth_failures(healthy) == []
    assert abs(healthy["rss_mb_per_hour"]) < 1.0 and abs(healthy["cpu_cost_growth_per_hour"]) < 0.03
    assert growth_failures(_synthetic(jumps=[(237_000, 10.0)])) == []  # one allocator jump mid-run
    assert growth_failures(_synthetic(cost_growth=0.10)) == []  # +10 % over the 2 h: within MIN_RATIO
    assert growth_failures(_synthetic(leak_bytes_per_step=24)) == []  # one float per step, 5.5 MB/h: below the bound
    leak = growth_failures(_synthetic(leak_bytes_per_step=48))  # two floats per step: 11 MB/h
    assert len(leak) == 1 and leak[0].startswith("memory grows 11.")
    slow = _synthetic(cost_growth=0.35)  # the end at 1 / 1.35 = 0.74 x the throughput of the start
    assert slow["cpu_cost_growth_per_hour"] == pytest.approx(0.35 * 240_000 / 475_000, abs=0.03)  # 17.7 %/h
    assert [f.split(" grows")[0] for f in growth_failures(slow)] == ["the CPU cost per step"]
    assert _synthetic(leak_bytes_per_step=100)["rss_mb_per_hour"] == pytest.approx(100 * 240_000 / MB, abs=1.5)  # 22.9


def test_run_callback_every_steps():
    """The measuring hook of ``Topology.run`` (fast; part of ``make test``): called at t = 0, every, 2 every, ... < T - 1,
    before the step's update, and the learning is the same with or without it."""
    from gvf.topology import FeaturesDef, FeatureSignal, GroupDef, LayerDef, Topology

    t = np.arange(250)
    table = {"s1": (t % 20 < 6).astype(float), "s2": ((t - 3) % 20 < 6).astype(float)}
    ranges = {"s1": (0, 1), "s2": (0, 1)}
    layers = [LayerDef("p", FeaturesDef([FeatureSignal("s1", tiles=1)], tilings=1), [GroupDef("p", "s1", [2, 4])]),
              LayerDef("top", FeaturesDef([FeatureSignal("p_2"), FeatureSignal("p_4")], all_pairs=True, tilings=2,
                                          tiles=4, history=2), [GroupDef("top", "s2", [4])])]
    seen, horde_t = [], []
    topo = Topology(layers, recorded=list(table), signal_ranges=ranges)
    hordes = topo.build_hordes()
    res = topo.run(table, hordes=hordes, callback=lambda k: (seen.append(k), horde_t.append(hordes[0].t)), every=50)
    assert seen == [0, 50, 100, 150, 200] and horde_t == seen  # before step k's update: k updates done
    ref = Topology(layers, recorded=list(table), signal_ranges=ranges).run(table)
    np.testing.assert_array_equal(res.predictions, ref.predictions)
    every1 = []
    Topology(layers, recorded=list(table), signal_ranges=ranges).run(table, callback=every1.append, every=1)
    assert every1 == list(range(249))
    with pytest.raises(ValueError, match="every must be >= 1"):
        topo.run(table, callback=print, every=0)


def _no_transparent_huge_pages() -> None:
    """PR_SET_THP_DISABLE for this process: with transparent huge pages, khugepaged collapses the partly written
    predictions array into 2 MB pages ahead of the writes (RSS grew ~20 MB more than the rows written on a quiet
    machine, with malloc's bytes in use unchanged), which the RSS slope would read as a leak.  With 4 KB pages the
    RSS follows what is touched."""
    import ctypes

    try:
        ctypes.CDLL(None, use_errno=True).prctl(41, 1, 0, 0, 0)  # PR_SET_THP_DISABLE = 41 (Linux >= 3.15)
    except (OSError, AttributeError):
        pass


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/statm").exists(), reason="needs /proc/self/statm (Linux)")
def test_soak_two_hours_through_the_frozen_transfer_topology(compose, tmp_path):
    from gvf.evaluation import ideal_prediction, valid_mask
    from transfer.config import adviser_plan, transfer_inputs
    from transfer.experiments.common import tracker_for
    from transfer.experiments.transfer import load_real
    from transfer.sim2real import arm_topology, obtain_advisers, question_table

    _no_transparent_huge_pages()
    wall0 = time.perf_counter()
    rows, duration = _tiled_log(tmp_path / "soak.parquet")
    cfg = compose("experiment=create_transfer", "adviser=frozen", "tracking=none", "progress=false", "seed=0",
                  f"real.path={tmp_path / 'soak.parquet'}", "real.format=parquet", f"paths.cache={tmp_path}/cache",
                  "transfer.sim_duration_s=120", "adviser.register=false")
    log_table, report, path = load_real(cfg)
    assert len(log_table) == rows and not report.issues, str(report)  # the tiled log is a clean log
    inputs = transfer_inputs(cfg)
    table, ranges = question_table(log_table, inputs.questions, inputs.features, str(path))
    advisers, _ = obtain_advisers(inputs, adviser_plan(cfg), tracker_for(cfg))  # simulate 120 s, train, freeze (tmp cache)
    topo, hordes, real_names = arm_topology(inputs, list(table), ranges, advisers)
    assert [L.name for L in topo.layers] == ["adviser0", "real"]
    setup_s = time.perf_counter() - wall0
    T = len(table[next(iter(table))])
    N = T - 1  # transitions: the loop's steps t = 0 .. T - 2
    n_gvf = len(topo.names)
    offline = [li for li, s in enumerate(topo.specs) if not any(nm in topo.names for nm in s.inputs)]
    offline_bytes = sum(T * topo.specs[li].n_active * 8 for li in offline)  # int64 active indices, whole log

    # Samples go into a preallocated array: the measuring keeps no Python object alive along the run.
    buf = np.zeros((-(-N // EVERY), 5))
    k = [0]
    t_start = math.ceil(WINDOW * N / EVERY) * EVERY  # the sample that ends the first 10 % (i_start below)
    detail = {}

    def sample(t):
        buf[k[0]] = (t, time.perf_counter(), time.process_time(), _rss(), _maxrss())
        k[0] += 1
        if t == t_start or t + EVERY >= N:
            detail["start" if t == t_start else "end"] = _breakdown()

    gc.collect()
    rss_before, maxrss_before = _rss(), _maxrss()
    t_run = time.perf_counter()
    res = topo.run(table, hordes=hordes, callback=sample, every=EVERY)
    run_s = time.perf_counter() - t_run
    rss_after = _rss()  # run's locals are freed by now: not comparable, reported only
    marks = [{"t": int(r[0]), "wall": r[1], "cpu": r[2], "rss": int(r[3]), "maxrss": int(r[4])} for r in buf[:k[0]]]
    Y = res.predictions
    assert Y.shape == (T, n_gvf)
    assert [m["t"] for m in marks] == list(range(0, N, EVERY))  # the end is the last sample inside the loop

    # -- windows: first and last 10 % of the steps ------------------------------------------------------------------
    steps = np.array([m["t"] for m in marks])
    i_start = int(np.searchsorted(steps, WINDOW * N))  # first mark at or after 10 % of the steps
    i_last = int(np.searchsorted(steps, (1 - WINDOW) * N, side="right")) - 1  # last mark at or before 90 %
    first, last = _window(marks, 0, i_start), _window(marks, i_last, len(marks) - 1)
    ratio_wall = last["steps_per_s"] / first["steps_per_s"]  # the window means: reported
    ratio_cpu = last["steps_per_cpu_s"] / first["steps_per_cpu_s"]
    med_wall = last["median_chunk_steps_per_s"] / first["median_chunk_steps_per_s"]  # the chunk medians: asserted
    med_cpu = last["median_chunk_steps_per_cpu_s"] / first["median_chunk_steps_per_cpu_s"]
    contended = min(first["cpu_share"], last["cpu_share"]) < 0.9
    mid = np.array([(p["t"] + q["t"]) / 2 for p, q in zip(marks, marks[1:])])
    cost = np.array([(q["cpu"] - p["cpu"]) / (q["t"] - p["t"]) for p, q in zip(marks, marks[1:])])  # CPU s per step
    b1, b0 = np.polyfit(mid, cost, 1)
    cost_fit_ratio = float((b0 + b1 * marks[-1]["t"]) / b0)  # fitted per-step cost at the end / at the start

    # -- memory: growth from the start (10 %) to the end, beyond the prediction rows written in between ---------------
    ms, me = marks[i_start], marks[-1]  # the start (10 %) and the end (the last sample inside the loop)
    assert ms["t"] == t_start and set(detail) == {"start", "end"}
    row_bytes = n_gvf * Y.itemsize
    pred_written = (me["t"] - ms["t"]) * row_bytes  # rows Y[1 .. t] are written by step t
    growth = me["rss"] - ms["rss"]
    excess = growth - pred_written
    excess_curve = np.array([m["rss"] - m["t"] * row_bytes for m in marks[i_start:]], dtype=np.float64)
    slope = np.polyfit(steps[i_start:].astype(float), excess_curve, 1)[0]  # bytes per step beyond the predictions
    i_half = int(np.searchsorted(steps, N / 2))
    excess_second_half = excess_curve[-1] - excess_curve[i_half - i_start]  # from the mark at 50 % to the end
    slopes = growth_slopes(steps[i_start:], excess_curve, mid, cost, duration / (T - 1))  # asserted below

    # -- sanity: finite, and the real GVFs learn (the last tile is the first one seen again) -------------------------
    assert np.all(np.isfinite(Y))
    L = T // TILES
    tiles = {}
    for name in real_names:
        j = topo.names.index(name)
        g = topo.gvfs[j]
        ideal = ideal_prediction(table[g.target], g.gamma, g.form)
        mask = valid_mask(T, g.gamma)
        scale = float(np.std(ideal[mask]))
        tiles[name] = [float(np.sqrt(np.mean((Y[a:a + L, j][mask[a:a + L]] - ideal[a:a + L][mask[a:a + L]]) ** 2)) / scale)
                       for a in (0, (TILES - 1) * L)]

    figures = {
        "test": "tests/test_soak.py::test_soak_two_hours_through_the_frozen_transfer_topology",
        "topology": "experiment=create_transfer adviser=frozen (layers adviser0 + real)",
        "log": {"source": str(SHIPPED.relative_to(ROOT)), "tiles": TILES, "steps": T, "duration_s": duration,
                "dt_s": duration / (T - 1)},
        "layers": [{"name": topo.layers[li].name, "n_features": s.n_features, "n_active": s.n_active,
                    "gvfs": len(topo.layer_gvfs[li]), "features": "offline (whole log)" if li in offline else "online"}
                   for li, s in enumerate(topo.specs)],
        "adviser": {"sim_duration_s": float(cfg.transfer.sim_duration_s)},
        "wall_s": {"setup": setup_s, "run": run_s, "total": time.perf_counter() - wall0},
        "memory_mb": {
            "rss_before_run": rss_before / MB, "rss_at_step_0": marks[0]["rss"] / MB,
            "rss_start": ms["rss"] / MB, "rss_end": me["rss"] / MB, "rss_after_run_returned": rss_after / MB,
            "peak_rss_before_run": maxrss_before / MB, "peak_rss_start": ms["maxrss"] / MB,
            "peak_rss_end": me["maxrss"] / MB,
            "rss_growth_start_to_end": growth / MB, "predictions_written_start_to_end": pred_written / MB,
            "rss_growth_beyond_predictions": excess / MB, "bound": RSS_BOUND_MB,
            "growth_beyond_predictions_per_100k_steps": slope * 1e5 / MB,
            "growth_beyond_predictions_per_hour_of_log": slopes["rss_mb_per_hour"],
            "slope_bound_per_hour": RSS_SLOPE_BOUND_MB_PER_H,
            "rss_growth_beyond_predictions_second_half": excess_second_half / MB,
            "predictions_array": Y.nbytes / MB, "offline_features_whole_log": offline_bytes / MB,
            "start_step": ms["t"], "end_step": me["t"],
            "breakdown_start": detail.get("start"), "breakdown_end": detail.get("end"),
        },
        "throughput": {"first_10pct": first, "last_10pct": last, "ratio_wall": ratio_wall, "ratio_cpu": ratio_cpu,
                       "ratio_median_chunk_wall": med_wall, "ratio_median_chunk_cpu": med_cpu,
                       "min_ratio": MIN_RATIO, "wall_ratio_asserted": not contended,
                       "fitted_cpu_cost_per_step_end_over_start": cost_fit_ratio,
                       "fitted_cpu_cost_growth_per_hour_of_log": slopes["cpu_cost_growth_per_hour"],
                       "cost_growth_bound_per_hour": COST_GROWTH_BOUND_PER_H,
                       "overall_steps_per_s": marks[-1]["t"] / (marks[-1]["wall"] - marks[0]["wall"])},
        "nrmse_real_gvfs_first_tile_vs_last_tile": tiles,
        "samples": {"every": EVERY, "n": len(marks)},
        "curve": [_point(marks, i, row_bytes) for i in sorted(set(range(0, len(marks), 10)) | {len(marks) - 1})],
        "platform": {"python": platform.python_version(), "machine": platform.machine(), "cpus": os.cpu_count(),
                     "loadavg_1min_at_end": os.getloadavg()[0]},
    }
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(figures, indent=1))

    mem = figures["memory_mb"]
    print(f"\nsoak: {T} steps ({duration:.0f} s of log, {TILES} x {SHIPPED.name}) through "
          f"{' + '.join(d['name'] + ' (' + str(d['n_features']) + ' features, ' + d['features'] + ')' for d in figures['layers'])}")
    print(f"  wall time: setup {setup_s:.1f} s (tile + load the log, simulate {cfg.transfer.sim_duration_s:g} s, "
          f"train the adviser), learning {run_s:.1f} s, total {figures['wall_s']['total']:.1f} s")
    print(f"  RSS:  before the run {mem['rss_before_run']:.1f} MB, at step 0 {mem['rss_at_step_0']:.1f} MB, "
          f"start (step {ms['t']}) {mem['rss_start']:.1f} MB, end (step {me['t']}) {mem['rss_end']:.1f} MB")
    print(f"  peak RSS (ru_maxrss): before the run {mem['peak_rss_before_run']:.1f} MB, start {mem['peak_rss_start']:.1f} MB, "
          f"end {mem['peak_rss_end']:.1f} MB")
    print(f"  RSS growth start -> end {mem['rss_growth_start_to_end']:+.1f} MB, of which prediction rows written "
          f"{mem['predictions_written_start_to_end']:.1f} MB: beyond them {mem['rss_growth_beyond_predictions']:+.1f} MB "
          f"(bound {RSS_BOUND_MB:g}); over the second half {mem['rss_growth_beyond_predictions_second_half']:+.1f} MB")
    bs, be = detail.get("start") or {}, detail.get("end") or {}
    if "anonhugepages" in bs and "malloc_in_use" in bs:
        print(f"  of the RSS growth: transparent huge pages {be['anonhugepages'] - bs['anonhugepages']:+.1f} MB "
              f"(the predictions array's among them), malloc heap {be['malloc_heap'] - bs['malloc_heap']:+.1f} MB, "
              f"malloc bytes in use {be['malloc_in_use'] - bs['malloc_in_use']:+.2f} MB")
    print(f"  preallocated for the whole log: predictions {mem['predictions_array']:.1f} MB (the recorded-signal layers' "
          f"features are encoded in chunks; whole, they would take {mem['offline_features_whole_log']:.1f} MB); RSS after "
          f"run() returned: {mem['rss_after_run_returned']:.1f} MB")
    for label, w in (("first 10 %", first), ("last 10 %", last)):
        print(f"  throughput {label:>10} (steps {w['from_step']}..{w['to_step']}): {w['steps_per_s']:.0f} steps/s wall, "
              f"{w['steps_per_cpu_s']:.0f} steps/CPU-s (CPU share {w['cpu_share']:.0%}); median of {w['chunks']} chunks "
              f"{w['median_chunk_steps_per_s']:.0f} steps/s wall, {w['median_chunk_steps_per_cpu_s']:.0f} steps/CPU-s")
    print(f"  last / first: means {ratio_wall:.3f} wall, {ratio_cpu:.3f} CPU; chunk medians {med_wall:.3f} wall, "
          f"{med_cpu:.3f} CPU (asserted >= {MIN_RATIO}: CPU; wall "
          f"{'too' if not contended else 'not: other processes took the CPU'}); fitted per-step CPU cost end / start "
          f"{cost_fit_ratio:.3f}")
    print(f"  growth per hour of log (fitted): RSS beyond the predictions {slopes['rss_mb_per_hour']:+.2f} MB "
          f"(bound {RSS_SLOPE_BOUND_MB_PER_H:g}), CPU cost per step {slopes['cpu_cost_growth_per_hour']:+.1%} "
          f"(bound {COST_GROWTH_BOUND_PER_H:.1%})")
    for name, (a, b) in tiles.items():
        print(f"  NRMSE {name}: first tile {a:.3f}, last tile {b:.3f}")
    print(f"  figures written to {OUT}")

    assert excess < RSS_BOUND_MB * MB, f"RSS grew by {excess / MB:.1f} MB beyond the predictions from start to end"
    assert me["maxrss"] - ms["maxrss"] < RSS_BOUND_MB * MB + pred_written, "peak RSS grew during the run"
    assert growth_failures(slopes) == [], growth_failures(slopes)
    assert med_cpu >= MIN_RATIO, f"slowdown: last 10 % ran at {med_cpu:.2f} x the CPU throughput of the first 10 %"
    if not contended:
        assert med_wall >= MIN_RATIO, f"slowdown: last 10 % ran at {med_wall:.2f} x the wall throughput of the first"
    for name, (a, b) in tiles.items():
        assert b < a, f"{name}: NRMSE on the last tile {b:.3f} is not below the first tile's {a:.3f}"
