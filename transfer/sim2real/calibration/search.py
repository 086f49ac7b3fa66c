"""The search: CMA-ES over the robot's parameters, each log's scene profiled out per candidate.

**What is fitted.**  The robot's parameters (``domain.*``: the light-bump response, per-sensor gains, offsets and
bearing errors, wheel gains, noise) are one simulator for every calibration log; the scene (``arena.*``: the wall's
distance) is not shared -- each real log was recorded with its own wall -- so it is a nuisance parameter of its log.
The robot candidate ``theta`` is scored by ``F(theta) = mean_k min_s D_k(theta, s)``: each log ``k`` at the scene
that suits it best (:mod:`transfer.sim2real.calibration.scene`: a grid, then refinement, the simulations of a scene point shared by
every log).  Profiling the scene out, rather than searching ``[theta, s_1 .. s_n]`` jointly, compares every robot
candidate at its own best scenes, so a wrong scene guess is never charged to the robot (a gain cannot stand in for a
wall distance), and the 1-D per-log minimum is found to ``h / 2^refine`` by a few simulations instead of by CMA-ES
generations.  **Cost of one evaluation** (one robot candidate): ``grid + 2 refine m`` simulations for one scene
parameter (``m``: distinct best points among the logs; 9 when the logs agree, 13 for two groups, with the defaults
5 and 2), each scored against every log.

**The optimiser**: CMA-ES (Hansen & Ostermeier 2001, *Completely derandomized self-adaptation in evolution
strategies*; Hansen 2016, *The CMA Evolution Strategy: A Tutorial*) from the ``cma`` package, in the unit box
``[0, 1]^d`` of the robot parameters (each mapped linearly or logarithmically from its range), started at the
nominal values with step size ``calibrate.sigma0``; each generation's candidates are evaluated in parallel on the
engine (:mod:`transfer.sim2real.calibration.engine`: joblib/loky with ``n_jobs``, or submitit jobs here or on SLURM),
and the search's state is checkpointed after each generation (:mod:`transfer.sim2real.calibration.checkpoint`), so
that a killed search resumes to the same result.  Evaluation 0 is the nominal robot; ``budget`` counts robot
candidates (each costs its profile's simulations), the last generation is cut to the budget.  Deterministic by
``seed``.  **Convergence** (``converge``, :class:`Converge`): with it the search stops, before the budget, after the
first generation g >= ``patience`` at which the best score has improved by at most ``tol`` (relative) over the last
``patience`` generations, ``b_{g-patience} - b_g <= tol |b_{g-patience}|`` (``b_g``: the best score after generation
g, the nominal robot being generation 0); ``budget`` is then the most it may spend, and the result says whether it
converged.  CMA-ES draws from its own seeded state (saved and restored around each ``ask``), every simulation uses the same simulator seed (common
random numbers, so candidates differ only by their parameters), the profile's points depend only on the scores, and
results come back in order, so the result does not depend on ``n_jobs`` or the engine.  Related work fitting
simulators to fixed offline real data: SimOpt (Chebotar et al. 2019, *Closing the sim-to-real loop*), DROPO (Tiboni et al. 2023,
*Domain randomization for robust policy optimization*, CMA-ES via nevergrad).

A simulation's score is the objective's (:mod:`transfer.sim2real.calibration.objectives`): its ``score`` of the simulated session
against every real log.  The worker, :func:`_evaluate`, is a module-level function of this module, so loky workers
import it by its path.
"""
from __future__ import annotations

import copy
import dataclasses
import hashlib
import json
import logging
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from tqdm.auto import tqdm

from irobot.provenance import code_version
from sim.config import load
from sim.simulation import Simulation
from transfer.sim2real.calibration import checkpoint as ck
from transfer.sim2real.calibration.engine import Engine, engine_pool
from transfer.sim2real.calibration.objectives import CalibrationObjective, Target
from transfer.sim2real.calibration.params import Param, apply_params, nominal_value, split_params
from transfer.sim2real.calibration.scene import SceneSearch, profile, scene_of

log = logging.getLogger(__name__)

__all__ = ["simulate", "CalibrationResult", "calibrate", "evaluate_on", "scene_fit", "robot_node",
           "checkpoint_fingerprint", "Converge", "has_converged", "improvement"]


@dataclass(frozen=True)
class Converge:
    """When the search has converged: the best score improved by at most ``tol`` (relative) over the last
    ``patience`` CMA-ES generations (module docstring)."""

    tol: float
    patience: int

    def __post_init__(self):
        if not (isinstance(self.tol, (int, float)) and math.isfinite(self.tol) and self.tol >= 0):
            raise ValueError(f"calibrate.converge.tol: expected a number >= 0 (a relative improvement), got "
                             f"{self.tol!r}")
        if not (isinstance(self.patience, int) and not isinstance(self.patience, bool) and self.patience >= 1):
            raise ValueError(f"calibrate.converge.patience: expected an integer >= 1 (generations), got "
                             f"{self.patience!r}")

    @classmethod
    def from_node(cls, node, where: str = "calibrate.converge") -> "Converge | None":
        """A ``calibrate.converge`` node (``{tol, patience}``) or None (no convergence test: the budget decides);
        ``where`` names the node in errors."""
        if node is None or isinstance(node, cls):
            return node
        if not hasattr(node, "keys"):
            raise ValueError(f"{where}: expected {{tol: T, patience: P}} or null, got {node!r}")
        node = dict(node)
        unknown = sorted(set(node) - {"tol", "patience"})
        if unknown or "tol" not in node:
            raise ValueError(f"{where}: expected {{tol: T, patience: P}} or null, got {node!r}")
        try:
            return cls(tol=float(node["tol"]), patience=node.get("patience", 5))
        except ValueError as e:
            raise ValueError(str(e).replace("calibrate.converge", where, 1)) from None


def improvement(generation_best: list[float], patience: int) -> float:
    """(b_{g-P} - b_g) / |b_{g-P}| for the last generation g: how much the best improved, relative, over the last
    ``patience`` generations (nan before generation P)."""
    if len(generation_best) <= patience or not generation_best[-1 - patience]:
        return float("nan")
    before = generation_best[-1 - patience]
    return (before - generation_best[-1]) / abs(before)


def has_converged(generation_best: list[float], conv: "Converge | None") -> bool:
    """``b_{g-P} - b_g <= tol |b_{g-P}|`` for the last generation g (``generation_best[g]``: the best score after
    generation g, generation 0 the nominal robot), once g >= P."""
    g = len(generation_best) - 1
    if conv is None or g < conv.patience:
        return False
    before, now = generation_best[g - conv.patience], generation_best[g]
    return before - now <= conv.tol * abs(before)


def simulate(node: dict):
    """One session of the (resolved, plain dict) ``sim`` node: its log table."""

    cfg = load(node)
    with Simulation(cfg) as s:
        return s.run(cfg.duration)


def _profiled(node: dict, scene: list[Param], search: SceneSearch, target: Target,
              obj: CalibrationObjective) -> dict:
    """The robot of ``node`` with each log's scene profiled out (:func:`transfer.sim2real.calibration.scene.profile`): the mean of the
    per-log totals ``f``, the mean of each term over the logs, the per-log totals and scenes, the simulations run and
    the whole profile (every simulated scene with its per-log totals)."""

    def sim_score(values):
        return obj.score(simulate(apply_params(node, scene, values)), target)

    prof = profile(scene, sim_score, len(target.per_log), search)
    per = prof.per_log()
    per_log = [float(d["total"]) for d in per]
    keys = [k for k in per[0] if all(isinstance(d.get(k), float) for d in per)]
    totals = prof.totals()
    return {"f": float(np.mean(per_log)), "terms": {k: float(np.mean([d[k] for d in per])) for k in keys},
            "per_log": per_log, "per_log_terms": per, "scenes": [scene_of(scene, prof.points[i]) for i in prof.best],
            "sims": len(prof.points), "errors": prof.errors,
            "profile": {"points": [scene_of(scene, pt) for pt in prof.points], "totals": totals.tolist()}}


def _evaluate(node: dict, robot: list[Param], u: np.ndarray, scene: list[Param], search: SceneSearch,
              target: Target, obj: CalibrationObjective) -> dict:
    """Worker: the robot candidate ``u`` (unit box of the robot parameters), each log's scene profiled out."""
    return _profiled(apply_params(node, robot, [p.from_unit(x) for p, x in zip(robot, u)]), scene, search, target,
                     obj)


@dataclass
class CalibrationResult:
    params: list[Param]  # every fitted parameter: the robot's (shared) and the scene's (per log)
    nominal: dict  # path -> value (scene paths: the nominal node's scene)
    best: dict  # robot path -> calibrated value
    node: dict  # the calibrated sim node: the robot, without the fitted scene (domain.scene_fit records it)
    initial: float  # objective of the nominal robot (each log at its best scene)
    final: float  # of the best robot candidate
    per_log_initial: dict  # log name -> objective
    per_log_final: dict
    terms_initial: dict
    terms_final: dict
    history: list  # per robot candidate: (index, objective, best so far)
    logs: list  # [(name, sha256)]
    budget: int
    seed: int
    popsize: int
    generations: int
    settings: dict  # objective, sigma0, ranges, scene search (for provenance)
    scene_initial: dict = dataclasses.field(default_factory=dict)  # log name -> {scene path: value}, nominal robot
    scene_final: dict = dataclasses.field(default_factory=dict)  # log name -> {scene path: value}, calibrated robot
    scene_range: dict = dataclasses.field(default_factory=dict)  # scene path -> [low, high] of scene_final
    simulations: int = 0  # every simulation the search ran
    profile_final: dict = dataclasses.field(default_factory=dict)  # the best candidate's scene profile
    generation_best: list = dataclasses.field(default_factory=list)  # best score after each generation (0: nominal)
    converge: dict | None = None  # the convergence test ({tol, patience}; None: the budget alone)
    converged: bool = False  # it stopped because the test held (before the budget)

    @property
    def robot_params(self) -> list[Param]:
        return split_params(self.params)[0]

    @property
    def scene_params(self) -> list[Param]:
        return split_params(self.params)[1]

    def summary(self) -> dict:
        d = dataclasses.asdict(self)
        d["params"] = [dataclasses.asdict(p) for p in self.params]
        return d


def scene_fit(logs: list[str], scenes: list[dict]) -> dict:
    """``domain.scene_fit`` of per-log scenes: ``{setting: {"per_log": {log: value}, "range": [low, high]}}``
    (``setting`` without the ``arena.`` prefix, as ``domain.scene`` names it)."""
    out = {}
    for path in (scenes[0] if scenes else {}):
        vals = {n: float(s[path]) for n, s in zip(logs, scenes)}
        out[path[len("arena."):]] = {"per_log": vals, "range": [min(vals.values()), max(vals.values())]}
    return out


def robot_node(sim_node: dict, robot: list[Param], values: list[float], scene: list[Param], fit: dict) -> dict:
    """``sim_node`` with the robot ``values`` set and the fitted scene recorded, not applied: the fitted settings are
    removed from ``domain.scene`` and written to ``domain.scene_fit``."""
    out = apply_params(sim_node, robot, values)
    keys = {p.path[len("arena."):] for p in scene}
    sc = {k: v for k, v in (out["domain"].get("scene") or {}).items() if k not in keys}
    out["domain"]["scene"] = sc
    if fit:
        out["domain"]["scene_fit"] = {**(out["domain"].get("scene_fit") or {}), **fit}
    return out


def _unit_nominal(node: dict, params: list[Param]) -> np.ndarray:

    full = dataclasses.asdict(load(node))
    x0 = []
    for p in params:
        v = nominal_value(node, p, full)
        if not p.low - 1e-12 <= v <= p.high + 1e-12:
            raise ValueError(f"calibrate.params.{p.path}: the nominal value {v} is outside the range "
                             f"[{p.low}, {p.high}]")
        x0.append(p.to_unit(v))
    return np.asarray(x0)


def checkpoint_fingerprint(base: dict, params: list[Param], x0: np.ndarray, objective: CalibrationObjective,
                           search: SceneSearch, budget: int, seed: int, popsize: int, sigma0: float, target: Target,
                           logs: list[dict], cma_version: str, converge: "Converge | None" = None) -> str:
    """What a checkpoint of :func:`calibrate` must match to be resumed: the simulated node (its seed and duration
    set), the parameters and the start point, the objective and its settings, the scene search, the budget, seed,
    population and step size, the logs (name, sha256, the table read) and the ``cma`` version.  Not the engine nor
    ``n_jobs``, which do not change the result."""
    return ck.fingerprint({"format": ck.FORMAT, "node": base, "params": [dataclasses.asdict(p) for p in params],
                           "x0": [float(v) for v in x0], "objective": [objective.name, dataclasses.asdict(objective)],
                           "search": dataclasses.asdict(search), "budget": int(budget), "seed": int(seed),
                           "popsize": int(popsize), "sigma0": float(sigma0), "duration_s": target.duration_s,
                           "settings": target.settings,
                           "logs": [(r["name"], r["sha256"], _table_hash(r["table"])) for r in logs],
                           "cma": cma_version,
                           **({"converge": dataclasses.asdict(converge)} if converge is not None else {})})


def _table_hash(table: pd.DataFrame) -> str:
    """sha256 of a log table as read (its columns, rows and values: the layout and ``max_s`` applied)."""
    h = hashlib.sha256(json.dumps([str(c) for c in table.columns]).encode())
    h.update(pd.util.hash_pandas_object(table, index=True).to_numpy().tobytes())
    return h.hexdigest()


def calibrate(sim_node: dict, logs: list[dict], params: list[Param], objective: CalibrationObjective,
              budget: int, seed: int, n_jobs: int = -1, popsize: int | None = None, sigma0: float = 0.25,
              sim_seed: int | None = None, progress: bool = False,
              scene_search: SceneSearch | None = None, engine: Engine | dict | None = None,
              checkpoint: Path | str | None = None, converge: Converge | dict | None = None) -> CalibrationResult:
    """Fit the robot parameters of ``params`` (a resolved ``sim`` dict's ``domain.*`` ...) to the real ``logs`` (from
    :func:`transfer.sim2real.calibration.cache.read_logs`) with CMA-ES in ``budget`` robot candidates (the nominal one included),
    each log's scene (the ``arena.*`` parameters) profiled out per candidate by ``scene_search``; scored by
    ``objective`` (:mod:`transfer.sim2real.calibration.objectives`); deterministic by ``seed``.

    ``engine`` (:class:`transfer.sim2real.calibration.engine.Engine` or a ``calibrate.engine`` node; default local):
    where each generation's candidates are evaluated (``n_jobs``: the local engine's workers).  ``checkpoint``: a
    file the search's state is written to after every generation (:mod:`.checkpoint`); when it exists, the search
    resumes from it and gives the result the uninterrupted search gives.  The caller removes it once the result is
    kept (:func:`transfer.sim2real.calibration.cache.calibrated` and the app do).  ``converge``
    (:class:`Converge` or a ``calibrate.converge`` node): stop once converged, ``budget`` the most it may spend."""
    import cma  # heavy third-party import, only for a search

    if budget < 2:
        raise ValueError(f"budget: need at least 2 evaluations (the nominal one and a candidate), got {budget}")
    if not logs:
        raise ValueError("real.path: no real logs to calibrate on")
    eng = engine if isinstance(engine, Engine) else Engine.from_node(engine)
    conv = Converge.from_node(converge)
    search = scene_search or SceneSearch()
    robot, scene = split_params(params)
    base = copy.deepcopy(sim_node)
    base["gui"] = False
    base["seed"] = int(seed if sim_seed is None else sim_seed)
    # what the objective needs of the real logs (the parent reads the logs; workers only get these numbers)
    target = objective.prepare(logs, base)
    base["duration_s"] = target.duration_s
    x0 = _unit_nominal(base, robot)
    d = len(robot)
    cma_seed = int(np.random.SeedSequence([int(seed), 0xCA1]).generate_state(1)[0] % (2 ** 31 - 2)) + 1
    es, pop, cma_state = None, 1, None
    if d:
        opts = {"bounds": [[0.0] * d, [1.0] * d], "seed": cma_seed, "verbose": -9, "maxfevals": 10 ** 9,
                "tolfun": 0.0, "tolx": 0.0, "tolfunhist": 0.0, "tolstagnation": 10 ** 9}
        if popsize:
            opts["popsize"] = int(popsize)
        rng_state_saved = np.random.get_state()
        es = cma.CMAEvolutionStrategy(list(x0), sigma0, opts)
        cma_state = np.random.get_state()
        np.random.set_state(rng_state_saved)
        pop = es.popsize
    total = budget if d else 1

    history, evals = [], []
    best = (math.inf, None, None)

    def record(u, res):
        nonlocal best
        evals.append((u, res))
        if res["f"] < best[0]:
            best = (res["f"], np.asarray(u), res)
        history.append((len(evals) - 1, res["f"], best[0]))

    generations = 0
    ckpt = Path(checkpoint) if checkpoint is not None else None
    fp = checkpoint_fingerprint(base, params, x0, objective, search, budget, seed, pop, sigma0, target, logs,
                                cma.__version__, conv) if ckpt is not None else ""

    gen_best: list[float] = []  # the best score after each generation (0: the nominal robot)

    def done() -> bool:
        return len(evals) >= total or has_converged(gen_best, conv)

    def save_checkpoint():
        if ckpt is not None:
            ck.save(ckpt, {"fingerprint": fp, "code": code_version(), "es": es, "cma_state": cma_state,
                           "evals": evals, "history": history, "generations": generations,
                           "complete": done()})

    state = ck.load(ckpt, fp) if ckpt is not None else None
    if state is not None:
        es, cma_state, generations = state["es"], state["cma_state"], int(state["generations"])
        for u, res in state["evals"]:
            record(u, res)
        # generation g's last candidate is g * pop (0: the nominal robot; the last generation may be cut short)
        gen_best[:] = [history[min(g * pop, len(history) - 1)][2] for g in range(generations + 1)]
        if history != state["history"]:
            raise ValueError(f"calibration checkpoint {ckpt}: its history does not follow from its candidates "
                             f"(a damaged file); delete it to start this calibration afresh")
        if state.get("code") != code_version():
            log.warning("calibration checkpoint %s was written by code %s, this is %s: resuming (the fingerprint of "
                        "the inputs matches), but a change in the simulator or the objective would mix two codes in "
                        "one search", ckpt, state.get("code"), code_version())
        log.info("resuming the calibration from %s: %d of %d candidates, %d CMA-ES generation(s) done", ckpt,
                 len(evals), total, generations)

    bar = tqdm(total=total, initial=len(evals), unit="candidate", desc=f"calibrate {d} robot + {len(scene)} scene "
               f"params on {len(logs)} log(s)", disable=not progress, mininterval=0.5)

    def tick():
        bar.update(1)
        bar.set_postfix(best=f"{best[0]:.4f}", sims=sum(r["sims"] for _, r in evals), refresh=False)

    with engine_pool(eng, n_jobs) as pool:
        def run(batch):
            return pool(_evaluate, [(base, robot, np.asarray(u), scene, search, target, objective) for u in batch])

        if not evals:
            for u, res in zip([x0], run([x0])):
                record(u, res)
                tick()
            gen_best.append(best[0])
            save_checkpoint()
        while not done():
            saved = np.random.get_state()
            np.random.set_state(cma_state)
            X = es.ask()
            cma_state = np.random.get_state()
            np.random.set_state(saved)
            remaining = total - len(evals)
            batch = [np.clip(np.asarray(x, dtype=np.float64), 0.0, 1.0) for x in X[:remaining]]
            results = []
            for u, res in zip(batch, run(batch)):
                record(u, res)
                tick()
                results.append(res["f"])
            generations += 1
            gen_best.append(best[0])
            if len(batch) == len(X):
                es.tell(X, results)
            save_checkpoint()
    bar.close()
    converged = has_converged(gen_best, conv)
    if conv is not None:
        log.info("calibration %s after %d generations (%d candidates): best %.5g, %.3g %% better than %d "
                 "generation(s) before (tol %.3g %%)", "converged" if converged else "stopped at the budget",
                 generations, len(evals), best[0], 100 * improvement(gen_best, conv.patience), conv.patience,
                 100 * conv.tol)
    f_best, u_best, res_best = best

    full = dataclasses.asdict(load(base))
    nominal_vals = {p.path: nominal_value(base, p, full) for p in params}
    best_vals = {p.path: p.from_unit(x) for p, x in zip(robot, u_best)}
    names = [r["name"] for r in logs]
    fit = scene_fit(names, res_best["scenes"]) if scene else {}
    node_out = robot_node(sim_node, robot, [best_vals[p.path] for p in robot], scene, fit)
    res0 = evals[0][1]
    return CalibrationResult(
        params=list(params), nominal=nominal_vals, best=best_vals, node=node_out, initial=res0["f"], final=f_best,
        per_log_initial=dict(zip(names, res0["per_log"])), per_log_final=dict(zip(names, res_best["per_log"])),
        terms_initial=res0["terms"], terms_final=res_best["terms"], history=history,
        logs=[(r["name"], r["sha256"]) for r in logs], budget=int(budget), seed=int(seed), popsize=int(pop),
        generations=generations,
        settings={"objective": {"name": objective.name, **dataclasses.asdict(objective)}, "sigma0": sigma0,
                  "sim_seed": base["seed"], "duration_s": base["duration_s"], **target.settings, "n_params": d,
                  "n_scene_params": len(scene), "scene_search": dataclasses.asdict(search)},
        scene_initial=dict(zip(names, res0["scenes"])), scene_final=dict(zip(names, res_best["scenes"])),
        scene_range={p.path: fit[p.path[len("arena."):]]["range"] for p in scene},
        simulations=int(sum(r["sims"] for _, r in evals)), profile_final=res_best["profile"],
        generation_best=list(gen_best), converge=dataclasses.asdict(conv) if conv is not None else None,
        converged=converged)


def evaluate_on(sim_node: dict, logs: list[dict], objective: CalibrationObjective, sim_seed: int = 0,
                max_lag: int | None = None, scene_params: list[Param] | None = None,
                scene_search: SceneSearch | None = None) -> dict:
    """The objective of one robot (``sim_node``) on each of ``logs``, each log at its best scene over
    ``scene_params`` (none: the node's own scene): ``{name: terms + {"scene": {path: value}}}``.  ``max_lag``: the
    correlation length of a calibration (its ``settings["max_lag_steps"]``), to score on its terms."""
    base = copy.deepcopy(sim_node)
    base["gui"], base["seed"] = False, int(sim_seed)
    target = objective.prepare(logs, base, None if max_lag is None else {"max_lag_steps": max_lag})
    base["duration_s"] = target.duration_s
    res = _profiled(base, list(scene_params or []), scene_search or SceneSearch(), target, objective)
    return {r["name"]: {**res["per_log_terms"][k], "scene": res["scenes"][k]} for k, r in enumerate(logs)}
