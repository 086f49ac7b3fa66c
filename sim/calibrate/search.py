"""The search: CMA-ES over the fitted parameters in the unit box, one full simulation per candidate.

**The optimiser**: CMA-ES (Hansen & Ostermeier 2001, *Completely derandomized self-adaptation in evolution
strategies*; Hansen 2016, *The CMA Evolution Strategy: A Tutorial*) from the ``cma`` package, in the unit box
``[0, 1]^d`` (each parameter mapped linearly or logarithmically from its range), started at the nominal values
with step size ``calibrate.sigma0``; each generation's candidates are simulated in parallel (joblib/loky,
``n_jobs``).  Evaluation 0 is the nominal simulator; ``budget`` counts every simulation, the last generation is
cut to the budget.  Deterministic by ``seed``: CMA-ES draws from its own seeded state (saved and restored around
each ``ask``), every candidate is simulated with the same simulator seed (common random numbers, so candidates
differ only by their parameters) and results come back in order, so the result does not depend on ``n_jobs``.
Related work fitting simulators to fixed offline real data: SimOpt (Chebotar et al. 2019, *Closing the sim-to-real
loop*), DROPO (Tiboni et al. 2023, *Domain randomization for robust policy optimization*, CMA-ES via nevergrad).

A candidate's score is the objective's (:mod:`sim.calibrate.objectives`): its ``score`` of the one simulated
session against every real log, averaged over the logs.  The worker, :func:`_evaluate`, is a module-level function
of this module, so loky workers import it by its path.
"""
from __future__ import annotations

import copy
import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from .objectives import CalibrationObjective, Target
from .params import Param, apply_params, nominal_value

__all__ = ["simulate", "CalibrationResult", "calibrate", "evaluate_on"]


def simulate(node: dict):
    """One session of the (resolved, plain dict) ``sim`` node: its log table."""
    from ..config import load
    from ..simulation import Simulation

    cfg = load(node)
    with Simulation(cfg) as s:
        return s.run(cfg.duration)


def _evaluate(node: dict, params: list[Param], u: np.ndarray, target: Target,
              obj: CalibrationObjective) -> tuple[float, dict, list[float]]:
    """Worker: simulate the candidate ``u`` (unit box) and score it against every real log: (the mean of the
    per-log totals, the mean of each term over the logs, the per-log totals)."""
    from ..config import ConfigError

    values = [p.from_unit(x) for p, x in zip(params, u)]
    try:
        table = simulate(apply_params(node, params, values))
    except ConfigError as exc:  # a combination the simulator refuses: a bad (finite) score, and say so
        return 100.0, {"total": 100.0, "error": str(exc)}, [100.0] * len(target.per_log)
    terms = obj.score(table, target)
    per_log = [d["total"] for d in terms]
    mean = {k: float(np.mean([d[k] for d in terms])) for k in terms[0]}
    return float(np.mean(per_log)), mean, per_log


@dataclass
class CalibrationResult:
    params: list[Param]
    nominal: dict  # path -> value
    best: dict  # path -> value
    node: dict  # the calibrated sim node
    initial: float  # discrepancy of the nominal simulator
    final: float  # of the best candidate
    per_log_initial: dict  # log name -> discrepancy
    per_log_final: dict
    terms_initial: dict
    terms_final: dict
    history: list  # per evaluation: (index, discrepancy, best so far)
    logs: list  # [(name, sha256)]
    budget: int
    seed: int
    popsize: int
    generations: int
    settings: dict  # objective, sigma0, ranges (for provenance)

    def summary(self) -> dict:
        d = dataclasses.asdict(self)
        d["params"] = [dataclasses.asdict(p) for p in self.params]
        return d


def _unit_nominal(node: dict, params: list[Param]) -> np.ndarray:
    from ..config import load

    full = dataclasses.asdict(load(node))
    x0 = []
    for p in params:
        v = nominal_value(node, p, full)
        if not p.low - 1e-12 <= v <= p.high + 1e-12:
            raise ValueError(f"calibrate.params.{p.path}: the nominal value {v} is outside the range "
                             f"[{p.low}, {p.high}]")
        x0.append(p.to_unit(v))
    return np.asarray(x0)


def calibrate(sim_node: dict, logs: list[dict], params: list[Param], objective: CalibrationObjective,
              budget: int, seed: int, n_jobs: int = -1, popsize: int | None = None, sigma0: float = 0.25,
              sim_seed: int | None = None, progress: bool = False) -> CalibrationResult:
    """Fit ``params`` of ``sim_node`` (a resolved ``sim`` dict) to the real ``logs`` (from
    :func:`sim.calibrate.cache.read_logs`) with CMA-ES in ``budget`` simulations (the nominal one included),
    scored by ``objective`` (:mod:`sim.calibrate.objectives`); deterministic by ``seed``."""
    import cma
    from joblib import Parallel, delayed
    from tqdm.auto import tqdm

    if budget < 2:
        raise ValueError(f"budget: need at least 2 evaluations (the nominal one and a candidate), got {budget}")
    if not logs:
        raise ValueError("real.path: no real logs to calibrate on")
    base = copy.deepcopy(sim_node)
    base["gui"] = False
    base["seed"] = int(seed if sim_seed is None else sim_seed)
    # what the objective needs of the real logs (the parent reads the logs; workers only get these numbers)
    target = objective.prepare(logs, base)
    base["duration_s"] = target.duration_s
    x0 = _unit_nominal(base, params)
    d = len(params)
    cma_seed = int(np.random.SeedSequence([int(seed), 0xCA1]).generate_state(1)[0] % (2 ** 31 - 2)) + 1
    opts = {"bounds": [[0.0] * d, [1.0] * d], "seed": cma_seed, "verbose": -9, "maxfevals": 10 ** 9,
            "tolfun": 0.0, "tolx": 0.0, "tolfunhist": 0.0, "tolstagnation": 10 ** 9}
    if popsize:
        opts["popsize"] = int(popsize)
    rng_state_saved = np.random.get_state()
    es = cma.CMAEvolutionStrategy(list(x0), sigma0, opts)
    cma_state = np.random.get_state()
    np.random.set_state(rng_state_saved)
    pop = es.popsize

    history, evals = [], []
    bar = tqdm(total=budget, unit="sim", desc=f"calibrate {d} params on {len(logs)} log(s)", disable=not progress,
               mininterval=0.5)
    best = (math.inf, None, None, None)

    def record(u, res):
        nonlocal best
        f, terms, per_log = res
        evals.append((u, f, terms, per_log))
        if f < best[0]:
            best = (f, np.asarray(u), terms, per_log)
        history.append((len(evals) - 1, f, best[0]))
        bar.update(1)
        bar.set_postfix(best=f"{best[0]:.4f}", refresh=False)

    generations = 0
    with Parallel(n_jobs=n_jobs, backend="loky", return_as="generator") as par:
        def run(batch):
            return par(delayed(_evaluate)(base, params, np.asarray(u), target, objective) for u in batch)

        for u, res in zip([x0], run([x0])):
            record(u, res)
        while len(evals) < budget:
            saved = np.random.get_state()
            np.random.set_state(cma_state)
            X = es.ask()
            cma_state = np.random.get_state()
            np.random.set_state(saved)
            remaining = budget - len(evals)
            batch = [np.clip(np.asarray(x, dtype=np.float64), 0.0, 1.0) for x in X[:remaining]]
            results = []
            for u, res in zip(batch, run(batch)):
                record(u, res)
                results.append(res[0])
            generations += 1
            if len(batch) == len(X):
                es.tell(X, results)
    bar.close()
    f_best, u_best, terms_best, per_log_best = best
    from ..config import load

    full = dataclasses.asdict(load(base))
    nominal_vals = {p.path: nominal_value(base, p, full) for p in params}
    best_vals = {p.path: p.from_unit(x) for p, x in zip(params, u_best)}
    node_out = apply_params(sim_node, params, [best_vals[p.path] for p in params])
    names = [r["name"] for r in logs]
    _, f0, terms0, per0 = evals[0]
    return CalibrationResult(
        params=list(params), nominal=nominal_vals, best=best_vals, node=node_out, initial=f0, final=f_best,
        per_log_initial=dict(zip(names, per0)), per_log_final=dict(zip(names, per_log_best)),
        terms_initial=terms0, terms_final=terms_best, history=history,
        logs=[(r["name"], r["sha256"]) for r in logs], budget=int(budget), seed=int(seed), popsize=int(pop),
        generations=generations,
        settings={"objective": dataclasses.asdict(objective), "sigma0": sigma0, "sim_seed": base["seed"],
                  "duration_s": base["duration_s"], **target.settings, "n_params": d})


def evaluate_on(sim_node: dict, logs: list[dict], objective: CalibrationObjective, sim_seed: int = 0,
                max_lag: int | None = None) -> dict:
    """Discrepancy of one simulator (``sim_node``) with each of ``logs``: {name: terms}.  ``max_lag``: the
    correlation length of a calibration (its ``settings["max_lag_steps"]``), to score on its terms."""
    base = copy.deepcopy(sim_node)
    base["gui"], base["seed"] = False, int(sim_seed)
    target = objective.prepare(logs, base, None if max_lag is None else {"max_lag_steps": max_lag})
    base["duration_s"] = target.duration_s
    table = simulate(base)
    return {r["name"]: d for r, d in zip(logs, objective.score(table, target))}
