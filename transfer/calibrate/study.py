"""Measurements of the calibration on real logs (what the README reports): does a cheaper objective rank robot
candidates as the full one does, and how well does an adviser trained in the calibrated robot predict a log the
calibration never saw (leave-one-log-out)?

    python -m transfer.calibrate.study proxy --logs A.txt,B.txt,... --candidates 32 --out runs/calibrate/proxy.json
    python -m transfer.calibrate.study loo --logs A.txt,B.txt,... --budget 49 --popsize 8 \\
        --out runs/calibrate/loo-prediction.json objective=prediction
    python -m transfer.calibrate.study calibrations --out runs/calibrate/pipeline.json experiment=lightbump_transfer \\
        transfer.calibration.mode=loo transfer.calibration.nested=true transfer.calibration.logs=[A.txt,...] \\
        transfer.calibration.objective=prediction transfer.calibration.budget=650 engine=submitit
    python -m transfer.calibrate.study ship --out runs/calibrate/pipeline.json --dest conf/calibrations

* ``proxy``: ``--candidates`` random robot candidates, drawn as the search's first generation draws them (the unit
  box's nominal point plus ``sigma0`` times a standard normal, clipped), each scored on every log with its scene
  profiled out (:mod:`transfer.sim2real.calibration.scene`) by the full ``prediction`` objective (the adviser learns
  ``--full-s`` simulated seconds: the experiment's ``transfer.sim_duration_s``), by proxies (``--proxy-s``
  seconds each) and by the ``statistics`` objective; the Spearman rank correlations with the full one.
* ``loo``: for each log ``k``, the robot calibrated (:func:`transfer.sim2real.calibration.calibrated`, cached) on the other logs;
  then on log ``k`` the zero-shot NRMSE of the full objective's adviser (the experiment's) trained in that robot at
  every wall of ``--walls`` (the best of them: what a bank of advisers that finds the scene reaches, its ceiling)
  and at the middle of the range of the walls the calibration fitted to the other logs; the same for the nominal
  robot (its fitted range: the calibration's profile of the nominal robot on the other logs).

* ``calibrations``: every calibration a leave-one-log-out (nested) transfer sweep needs, computed ahead on the
  engine and cached under the keys the pipeline asks for (:func:`pipeline_calibrations`).
* ``ship``: copy the finished calibrations of a ``calibrations`` run (``--out``, its progress file) into ``--dest``
  (``conf/calibrations/``: committed, the pipeline takes them instead of searching while the calibration code is
  the same; :func:`transfer.sim2real.calibration.cache.ship`); ``--code-root``: the checkout the run used, for
  calibrations cached before they recorded their code's fingerprint.

All write their numbers to ``--out`` (JSON, updated as they go: a run that is stopped resumes where it was) and
print a table.  The simulator seed is the calibration's (common random numbers).
"""
from __future__ import annotations

import argparse
import copy
import dataclasses
import json
import os
import time
from pathlib import Path

import numpy as np
from joblib import Parallel, delayed
from omegaconf import OmegaConf

from sim.config import compose, load
from transfer.calibrate.app import experiment_inputs, objective_of, rewrite_list_args
from transfer.config import adviser_plan, objective_node
from transfer.sim2real import calibrate_sim, run_variants
from transfer.sim2real.calibration import objectives
from transfer.sim2real.calibration.cache import calibrated, read_logs, ship
from transfer.sim2real.calibration.engine import Engine
from transfer.sim2real.calibration.params import apply_params, nominal_value, parse_params, split_params
from transfer.sim2real.calibration.scene import SceneSearch
from transfer.sim2real.calibration.search import _evaluate, simulate

__all__ = ["setting", "random_candidates", "zero_shot_grid", "spearman", "proxy_study", "loo_study",
           "pipeline_calibrations", "main"]


def setting(overrides: list[str] = ()) -> dict:
    """The composed ``python -m transfer.calibrate`` config (``overrides`` as on its command line) as plain values: the sim
    node, the real logs' mapping, the parameters, the scene search, the objective, the prediction objective's inputs
    (from the experiment), the experiment's adviser session length and the engine (``engine=submitit ...``)."""

    cfg = compose(rewrite_list_args(list(overrides)), config_name="calibrate")
    real = OmegaConf.to_container(cfg.real, resolve=True)
    c = OmegaConf.to_container(cfg.calibrate, resolve=True)
    return {"sim": OmegaConf.to_container(cfg.sim, resolve=True),
            "mapping": {k: v for k, v in real.items() if k != "path"} if "options" in real else None,
            "params": parse_params(c["params"]), "search": SceneSearch.from_node(c.get("scene_search")),
            "sigma0": float(c.get("sigma0", 0.25)), "inputs": experiment_inputs(cfg), "objective": objective_of(cfg),
            "full_s": float(cfg.transfer.sim_duration_s), "engine": Engine.from_node(c.get("engine"))}


def random_candidates(sim_node: dict, robot, n: int, seed: int, sigma: float) -> list[np.ndarray]:
    """``n`` points of the robot parameters' unit box around the nominal one: ``clip(x0 + sigma N(0, I), 0, 1)``."""

    full = dataclasses.asdict(load(sim_node))
    x0 = np.asarray([p.to_unit(nominal_value(sim_node, p, full)) for p in robot])
    rng = np.random.default_rng([int(seed), 0xCA2])
    return [np.clip(x0 + sigma * rng.standard_normal(len(x0)), 0.0, 1.0) for _ in range(int(n))]


def spearman(a, b) -> float:
    """Spearman's rank correlation of two score lists."""
    from scipy.stats import spearmanr  # heavy: only where the statistic is computed

    return float(spearmanr(np.asarray(a, float), np.asarray(b, float)).statistic)


def _base(sim_node: dict, duration_s: float, sim_seed: int) -> dict:
    base = copy.deepcopy(sim_node)
    base["gui"], base["seed"], base["duration_s"] = False, int(sim_seed), float(duration_s)
    return base


def _score_at(node: dict, scene, values, target, obj) -> list[float]:

    return [d["total"] for d in obj.score(simulate(apply_params(node, scene, values)), target)]


def zero_shot_grid(node: dict, logs: list[dict], scene, walls: list[float], obj, sim_seed: int = 0,
                   n_jobs: int = 2) -> np.ndarray:
    """(len(walls), len(logs)) zero-shot NRMSE of ``obj`` (a :class:`Prediction`) of the robot ``node`` at each wall
    (the one scene parameter ``scene[0]``) on each log: one simulation and one adviser per wall, scored on every log."""

    base = _base(node, obj.session_s, sim_seed)
    target = obj.prepare(logs, base)
    rows = Parallel(n_jobs=n_jobs, backend="loky")(delayed(_score_at)(base, scene, [w], target, obj) for w in walls)
    return np.asarray(rows, dtype=np.float64)


class _Store:
    """A JSON file of results, rewritten atomically after every entry (a stopped study resumes)."""

    def __init__(self, path: Path):
        self.path = Path(path)
        self.data = json.loads(self.path.read_text()) if self.path.exists() else {}

    def save(self) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        tmp = self.path.with_name(f".{self.path.name}.{os.getpid()}.tmp")
        tmp.write_text(json.dumps(self.data, indent=1, default=float))
        os.replace(tmp, self.path)


def proxy_study(paths: list[Path], n: int, out: Path, proxy_s: list[float], full_s: float | None = None, seed: int = 0,
                n_jobs: int = 2, overrides: list[str] = ()) -> dict:
    """The ``proxy`` measurement (module docstring)."""

    st = setting(overrides)
    full_s = float(full_s or st["full_s"])
    logs = read_logs(paths, mapping=st["mapping"])
    robot, scene = split_params(st["params"])
    base = _base(st["sim"], st["full_s"], seed)  # (each objective sets its own duration)
    cands = random_candidates(base, robot, n, seed, st["sigma0"])
    store = _Store(out)
    store.data.setdefault("settings", {"logs": [r["name"] for r in logs], "n": n, "seed": seed,
                                       "full_s": full_s, "sigma0": st["sigma0"],
                                       "scene_search": dataclasses.asdict(st["search"])})
    objs = {"full": objectives.from_node(objective_node("prediction", **{**st["inputs"], "session_s": full_s}))}
    objs.update({f"proxy_{s:g}": objectives.from_node(objective_node("prediction", **{**st["inputs"], "session_s": s}))
                 for s in proxy_s})
    objs["statistics"] = objectives.from_node(objective_node("statistics"))
    with Parallel(n_jobs=n_jobs, backend="loky") as par:
        for name, obj in objs.items():
            if len(store.data.get(name, {}).get("f", [])) == n:
                continue
            b = dict(base)
            target = obj.prepare(logs, b)
            b["duration_s"] = target.duration_s
            t0 = time.perf_counter()
            res = par(delayed(_evaluate)(b, robot, u, scene, st["search"], target, obj) for u in cands)
            store.data[name] = {"f": [r["f"] for r in res], "per_log": [r["per_log"] for r in res],
                                "scenes": [r["scenes"] for r in res], "sims": int(sum(r["sims"] for r in res)),
                                "seconds": time.perf_counter() - t0}
            store.save()
    d = store.data
    d["spearman"] = {f"{k}_vs_full": spearman(d[k]["f"], d["full"]["f"]) for k in objs if k != "full"}
    d["spearman_per_log"] = {f"{k}_vs_full": [spearman(a, b) for a, b in zip(np.asarray(d[k]["per_log"]).T,
                                                                           np.asarray(d["full"]["per_log"]).T)]
                             for k in objs if k != "full"}
    store.save()
    return d


def loo_study(paths: list[Path], budget: int, out: Path, popsize: int | None = None, seed: int = 0,
              n_jobs: int = 2, walls: list[float] | None = None, cache_dir: Path = Path("runs/cache/calibrations"),
              full_s: float | None = None, overrides: list[str] = ()) -> dict:
    """The ``loo`` measurement (module docstring)."""

    st = setting(overrides)
    robot, scene = split_params(st["params"])
    if len(scene) != 1:
        raise ValueError(f"transfer.calibrate.study loo: needs exactly one scene parameter (the wall), got "
                         f"{[p.path for p in scene]}")
    key = scene[0].path[len("arena."):]
    walls = [round(float(w), 4) for w in (walls if walls is not None else np.arange(0.18, 0.3601, 0.01))]
    full_s = float(full_s or st["full_s"])
    full = objectives.from_node(objective_node("prediction", **{**st["inputs"], "session_s": full_s}))
    obj = st["objective"]  # the calibration's (objective=prediction in the overrides for that one)
    objective = obj.name
    logs = read_logs(paths, mapping=st["mapping"])
    by_name = {r["name"]: r for r in logs}
    store = _Store(out)
    store.data.setdefault("settings", {"objective": objective, "objective_settings": dataclasses.asdict(obj),
                                       "budget": budget, "popsize": popsize, "seed": seed,
                                       "walls": walls, "full_s": full_s})
    nominal = store.data.setdefault("nominal", {})
    if "grid" not in nominal:
        t0 = time.perf_counter()
        g = zero_shot_grid(st["sim"], logs, scene, walls, full, seed, n_jobs)
        nominal.update({"grid": {r["name"]: g[:, k].tolist() for k, r in enumerate(logs)},
                        "seconds": time.perf_counter() - t0})
        store.save()
    folds = store.data.setdefault("folds", {})
    for held in sorted(by_name):
        if held in folds and "at_mid" in folds[held]:
            continue
        rest = [r["path"] for r in logs if r["name"] != held]
        t0 = time.perf_counter()
        node, ckey, cached = calibrated(st["sim"], rest, st["mapping"], budget, seed, cache_dir, params=st["params"],
                                        objective=obj, n_jobs=n_jobs, popsize=popsize, sigma0=st["sigma0"],
                                        scene_search=st["search"], engine=st["engine"])
        t_cal = time.perf_counter() - t0
        doc = json.loads((Path(cache_dir) / f"calib-{ckey}.json").read_text())
        fit = node["domain"]["scene_fit"][key]
        lo, hi = fit["range"]
        nom_fit = {n: s[scene[0].path] for n, s in doc["result"]["scene_initial"].items()}
        nlo, nhi = min(nom_fit.values()), max(nom_fit.values())
        t0 = time.perf_counter()
        cal_grid = zero_shot_grid(node, [by_name[held]], scene, walls + [(lo + hi) / 2], full, seed, n_jobs)[:, 0]
        nom_mid = zero_shot_grid(st["sim"], [by_name[held]], scene, [(nlo + nhi) / 2], full, seed, n_jobs)[0, 0]
        ng = np.asarray(nominal["grid"][held])
        folds[held] = {
            "calibration_key": ckey, "cached": cached, "calibration_seconds": t_cal,
            "calibration": {"initial": doc["result"]["initial"], "final": doc["result"]["final"],
                            "simulations": doc["result"]["simulations"]},
            "fitted": fit["per_log"], "range": [lo, hi], "nominal_fitted": nom_fit, "nominal_range": [nlo, nhi],
            "grid": cal_grid[:-1].tolist(), "ceiling": float(cal_grid[:-1].min()),
            "best_wall": walls[int(np.argmin(cal_grid[:-1]))], "at_mid": float(cal_grid[-1]),
            "nominal_ceiling": float(ng.min()), "nominal_best_wall": walls[int(np.argmin(ng))],
            "nominal_at_mid": float(nom_mid), "eval_seconds": time.perf_counter() - t0}
        store.save()
    return store.data


def pipeline_calibrations(overrides: list[str], n_jobs: int = 2, out: Path | None = None) -> dict:
    """Every calibration the transfer pipeline (``python -m transfer.app`` with ``overrides``, e.g.
    ``experiment=lightbump_transfer transfer.calibration.mode=loo transfer.calibration.nested=true
    transfer.calibration.logs=[...]``) needs for its scored logs (``transfer.calibration.logs``), computed ahead on
    the engine: the scoring calibration of each log (the pool without it), then, nested, the selection calibrations
    (the pool without it and one other log; a pair is one calibration), in that order.  Each is
    :func:`transfer.sim2real.calibration.calibrated` with the arguments the pipeline's
    :func:`transfer.sim2real.calibrate_sim` gives it, so it is cached under the key the pipeline asks for (checked:
    the pipeline's own call then finds it cached), and checkpointed each generation, so the same command resumes a
    stopped one.  Engine overrides (``engine=submitit``, ``calibrate.engine.*``, or the pipeline's own
    ``calibrate/engine@transfer.calibration.engine=...``) choose the engine; ``transfer.calibration.{popsize, sigma0,
    converge}`` the search.  Progress goes to
    ``out`` (JSON)."""
    args = rewrite_list_args(list(overrides))
    eng_args = [a for a in args if a.startswith(("calibrate/engine=", "calibrate.engine."))]
    rest = [a for a in args if a not in eng_args]
    engine = Engine.from_node(OmegaConf.to_container(compose(eng_args, config_name="calibrate").calibrate.engine,
                                                     resolve=True))
    cfg = compose(rest, config_name="config")
    plan = adviser_plan(cfg)
    cp = plan.calibration
    if cp.engine is not None:  # calibrate/engine@transfer.calibration.engine=...: the pipeline's own engine
        if eng_args:
            raise ValueError(f"transfer.calibrate.study calibrations: give the engine once, either "
                             f"transfer.calibration.engine or calibrate.engine (got both: {eng_args})")
        engine = Engine.from_node(cp.engine, "transfer.calibration.engine")
    if plan.sim is None:
        raise ValueError(f"transfer.calibrate.study calibrations: adviser={cfg.adviser.arm} trains no adviser in "
                         "simulation, so it needs no calibration; give the arm whose advisers the calibrated robot "
                         "trains (adviser=bank, adviser=frozen, ...)")
    if cp.mode != "loo":
        raise ValueError(f"transfer.calibrate.study calibrations: needs transfer.calibration.mode=loo (got "
                         f"{cp.mode!r})")
    store = _Store(out) if out is not None else None
    done: dict = {}
    order = []
    for scored in cp.logs:
        for sel, excl in run_variants(plan, Path(scored)):
            key = tuple(sorted(Path(x).name for x in excl))
            if key not in {k for k, _ in order}:
                order.append((key, (sel, excl)))
    order.sort(key=lambda t: len(t[0]))  # the scoring calibrations (one log left out) first
    for names, (_, excl) in order:
        pool = [Path(p) for p in cp.logs if Path(p).name not in names]
        t0 = time.perf_counter()
        node, key, cached = calibrated(plan.sim, pool, mapping=cp.mapping, budget=int(cp.budget), seed=int(cp.seed),
                                       cache_dir=Path(cp.cache_dir), n_jobs=n_jobs, max_s=cp.max_s,
                                       objective=cp.objective_node, params=cp.params, scene_search=cp.scene_search,
                                       popsize=cp.popsize, sigma0=float(cp.sigma0), converge=cp.converge,
                                       engine=engine, progress=True, shipped_dir=cp.shipped_dir)
        _, record = calibrate_sim(plan.sim, cp, excl)  # what the pipeline asks for: the same key, found cached
        if record.key != key:
            raise RuntimeError(f"transfer.calibrate.study calibrations: the pipeline's key {record.key} differs from "
                               f"{key} (calibrate_sim and this study call calibrated differently)")
        doc = json.loads((Path(cp.cache_dir) / f"calib-{key}.json").read_text())["result"]
        done["-".join(names)] = {"left_out": list(names), "logs": [p.name for p in pool], "key": key,
                                 "cached": cached, "seconds": time.perf_counter() - t0, "initial": doc["initial"],
                                 "final": doc["final"], "candidates": len(doc["history"]),
                                 "generations": doc["generations"], "simulations": doc["simulations"]}
        print(f"left out {', '.join(names):58s} key {key}  {doc['initial']:.4f} -> {doc['final']:.4f}  "
              f"({len(doc['history'])} candidates, {'cached' if cached else f'{time.perf_counter() - t0:.0f} s'})",
              flush=True)
        if store is not None:
            store.data = {"settings": {"overrides": list(overrides), "engine": dataclasses.asdict(engine),
                                       "cache_dir": str(cp.cache_dir)}, "calibrations": done}
            store.save()
    return done


def _print_loo(d: dict) -> None:
    s = d["settings"]
    print(f"leave-one-log-out, objective {s['objective']}, budget {s['budget']} (popsize {s['popsize']}); zero-shot "
          f"NRMSE on the held-out log of the experiment's adviser ({s['full_s']:g} s session)")
    print("held-out log                 | calibrated robot: fitted range   ceiling (wall)  at mid | nominal robot: "
          "fitted range   ceiling (wall)  at mid")
    rows = []
    for held, f in sorted(d["folds"].items()):
        rows.append((f["ceiling"], f["at_mid"], f["nominal_ceiling"], f["nominal_at_mid"]))
        cal = "[%.3f, %.3f]  %6.3f (%.2f)  %6.3f" % (*f["range"], f["ceiling"], f["best_wall"], f["at_mid"])
        nom = "[%.3f, %.3f]  %6.3f (%.2f)  %6.3f" % (*f["nominal_range"], f["nominal_ceiling"],
                                                    f["nominal_best_wall"], f["nominal_at_mid"])
        print(f"{held:28s} |                  {cal} |              {nom}")
    if rows:
        m = np.mean(rows, axis=0)
        print(f"{'mean':28s} |                  {'':14s}  {m[0]:6.3f}         {m[1]:6.3f} |              "
              f"{'':14s}  {m[2]:6.3f}         {m[3]:6.3f}")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog="python -m transfer.calibrate.study", description=__doc__.split("\n\n")[0])
    ap.add_argument("what", choices=["proxy", "loo", "calibrations", "ship"])
    ap.add_argument("--logs", default=None, help="comma-separated real logs (proxy, loo; calibrations: "
                    "transfer.calibration.logs=[...] among the overrides)")
    ap.add_argument("--out", required=True, type=Path)
    ap.add_argument("--budget", type=int, default=49, help="loo: robot candidates per calibration")
    ap.add_argument("--popsize", type=int, default=None)
    ap.add_argument("--candidates", type=int, default=32, help="proxy: random robot candidates")
    ap.add_argument("--proxy-s", default="45", help="proxy: the proxies' simulated seconds (comma-separated)")
    ap.add_argument("--full-s", type=float, default=None, help="the full objective's simulated seconds (default: "
                    "the experiment's transfer.sim_duration_s)")
    ap.add_argument("--walls", default=None, help="loo: comma-separated walls of the zero-shot grid (default "
                    "0.18, 0.19, ..., 0.36: from just outside the robot's 0.174 m radius)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--n-jobs", type=int, default=2)
    ap.add_argument("--cache-dir", type=Path, default=Path("runs/cache/calibrations"))
    ap.add_argument("--dest", type=Path, default=Path("conf/calibrations"), help="ship: the shipped calibrations' "
                    "folder")
    ap.add_argument("--code-root", type=Path, default=None, help="ship: the checkout that ran the calibrations "
                    "(for ones cached before they recorded their code's fingerprint)")
    ap.add_argument("overrides", nargs="*", help="python -m transfer.calibrate overrides (objective=prediction, "
                    "calibrate.scene_search.grid=3, engine=submitit, ...); calibrations: python -m transfer.app "
                    "overrides (transfer.calibration.*) and the engine's")
    a = ap.parse_intermixed_args(argv)
    t0 = time.perf_counter()
    if a.what == "ship":
        done = json.loads(a.out.read_text()) if a.out.is_file() else None
        if not done or not done.get("calibrations"):
            ap.error(f"ship: {a.out} lists no finished calibration (the --out of a `calibrations` run)")
        cache_dir = Path(done["settings"]["cache_dir"])
        for name, c in done["calibrations"].items():
            out = ship(cache_dir, c["key"], a.dest, a.code_root)
            print(f"left out {name:58s} key {c['key']}  {c['initial']:.4f} -> {c['final']:.4f}  -> {out}")
        return
    if a.what == "calibrations":
        pipeline_calibrations(a.overrides, a.n_jobs, a.out)
        print(f"({time.perf_counter() - t0:.0f} s)")
        return
    if not a.logs:
        ap.error(f"{a.what}: --logs is required")
    paths = [Path(p) for p in a.logs.split(",") if p]
    if a.what == "proxy":
        d = proxy_study(paths, a.candidates, a.out, [float(x) for x in a.proxy_s.split(",")], a.full_s, a.seed,
                        a.n_jobs, a.overrides)
        print(f"{a.candidates} random robot candidates on {len(paths)} logs, each log's scene profiled out; "
              f"Spearman rank correlation with the full objective ({d['settings']['full_s']:g} s sessions) of the "
              f"candidates' mean over the logs [per log]:")
        for k, v in d["spearman"].items():
            per = ", ".join(f"{x:+.2f}" for x in d["spearman_per_log"][k])
            print(f"  {k:24s} {v:+.3f}   [{per}]")
        for k in d:
            if isinstance(d[k], dict) and "sims" in d[k]:
                print(f"  {k:12s}: {d[k]['sims']} simulations in {d[k]['seconds']:.0f} s")
    else:
        walls = [float(w) for w in a.walls.split(",")] if a.walls else None
        d = loo_study(paths, a.budget, a.out, a.popsize, a.seed, a.n_jobs, walls=walls,
                      cache_dir=a.cache_dir, full_s=a.full_s, overrides=a.overrides)
        _print_loo(d)
    print(f"({time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
