r"""Advisers fitted to the true returns of simulated rollouts (``adviser.fit: rollouts``).

An off-policy question ("will a bump begin soon if I drive forward?") learned by TD(lambda) from a wander behaviour
weighs each step by rho = pi / mu: high variance, and every step the behaviour did not drive forward cuts the trace.
A simulator can do what a robot cannot: from a state of the session, drive forward, look, and come back
(:func:`sim.rollout.forward_return`).  That gives the question's return itself at sampled states, with no
importance sampling, and the adviser is the least-squares fit of it on the GVF's own features:

    w = argmin_w  sum_i (w^T phi(s_i) - G_i)^2 + lambda ||w||^2,    (X^T X + lambda I) w = X^T G,

phi the binary tile-coded features of the real GVFs (the adviser layer's), G_i the return of the rollout from the
i-th sampled state -- driving forward to the first bump onset, over H = 4 / (1 - gamma) packets (gamma^H ~ 0.018;
one onset per approach: a bumper held against a wall under forward stays closed).  This is Monte-Carlo regression
(the minimiser of the mean squared value error over the sampled states, Sutton & Barto 2018, Sec. 9.2 and 9.4), not
TD: the same linear GVF, fitted to its targets with the simulator's privilege.  lambda is chosen in simulation only:
on the last ``validate`` fraction of the sampled states (in time order), the grid's value with the least RMSE; then the
fit is made again on all of them.

Sampled every ``every`` packets of the adviser's sessions (the wander behaviour driving the virtual robot packet by
packet, as the control loop drives it); a session with its returns is cached under ``cache_dir/rollouts``.
Supported: one question, an onset question on the bumpers (``bump``) under the target policy ``forward`` (its
command is the behaviour's ``forward`` wheels), at one timescale.
"""
from __future__ import annotations

import logging
import math
from dataclasses import asdict
from pathlib import Path
from typing import Optional

import numpy as np
import pandas as pd
from tqdm.auto import tqdm

from gvf.advisers import Adviser
from gvf.learners import gamma_from_steps
from irobot.actions import FORWARD, STOP
from irobot.provenance import code_version, git_commit
from sim.config import load
from sim.rollout import forward_return
from sim.simulation import Simulation
from transfer.infra.locks import locked
from transfer.infra.tracking import flatten
from transfer.sim2real.adviser_store import log_adviser
from transfer.sim2real.inputs import RolloutPlan
from transfer.sim2real.questions import question_table
from transfer.sim2real.sessions import session_seed, vary_session
from transfer.sim2real.simcache import sim_key
from transfer.sim2real.training import adviser_topology, cached_adviser

log = logging.getLogger(__name__)

__all__ = ["check_forward_onset", "check_rollout_questions", "simulate_rollout_session", "fit_rollout_adviser",
           "ridge_fit"]


def check_forward_onset(q, where: str) -> None:
    """Refuse a question that a forward rollout (:func:`sim.rollout.forward_return`: onsets of either bumper while
    driving forward) does not answer, naming it and ``where`` it is used."""
    if not (q.onset and q.threshold is not None and q.target == "bump" and q.policy == "forward"):
        raise ValueError(f"{where}: question '{q.name}' must be an onset question on the bumpers (target bump) under "
                         f"the target policy forward, what a forward rollout answers (got target {q.target!r}, onset "
                         f"{q.onset}, policy {q.policy!r})")


def check_rollout_questions(questions) -> None:
    """Refuse what the rollouts cannot answer, naming the question."""
    if len(questions) != 1 or len(questions[0].timescales) != 1:
        raise ValueError(f"adviser.fit=rollouts: fits one question at one timescale, got "
                         f"{[(q.name, list(q.timescales)) for q in questions]}")
    check_forward_onset(questions[0], "adviser.fit=rollouts")


def simulate_rollout_session(session: dict, gamma: float, every: int, cache_dir: Path,
                             progress: bool = False) -> tuple[pd.DataFrame, np.ndarray, np.ndarray, str]:
    """One session (a resolved sim config with its ``seed`` and ``duration_s``) of its closed-loop behaviour, packet
    by packet, with the forward rollout's return at every ``every``-th packet: ``(table, k, G, key)``.  Cached by the
    session and the rollout settings."""
    session = dict(session, gui=False)
    horizon = int(math.ceil(4.0 / (1.0 - gamma)))
    key = sim_key({"session": session, "gamma": gamma, "target": "bump", "every": every, "horizon": horizon,
                   "code": code_version()})
    path = Path(cache_dir) / "rollouts" / f"rollouts-{key}"
    with locked(path):
        if (path / "returns.npz").exists():
            z = np.load(path / "returns.npz")
            return pd.read_parquet(path / "table.parquet"), z["k"], z["G"], key
        cfg = load(session)
        rows, ks, gs = [], [], []
        with Simulation(cfg) as sim:
            beh = sim.behaviour
            if not beh.needs_feedback:
                raise ValueError(f"adviser.fit=rollouts: the session's behaviour must be closed loop (wander), got "
                                 f"{cfg.behaviour.name!r}")
            n = int(round(float(session["duration_s"]) / sim.period))
            forward = beh.wheels(FORWARD)
            action, mu, left, right = STOP, 1.0, 0.0, 0.0
            for k in tqdm(range(n), desc="rollouts", unit="pkt", disable=not progress, mininterval=0.5):
                row = sim.step(left, right, action=action, mu=mu)
                rows.append(row)
                if k and k % every == 0:
                    bumped = bool(row["bump_left"] or row["bump_right"])
                    g, _ = forward_return(sim, forward, gamma, horizon, bumped, first_only=True)
                    ks.append(k)
                    gs.append(g)
                action, mu = beh.act(k + 1, row)
                left, right = beh.wheels(action)
        table = pd.DataFrame(rows)
        k_arr, g_arr = np.asarray(ks, dtype=np.int64), np.asarray(gs, dtype=np.float64)
        path.mkdir(parents=True, exist_ok=True)
        table.to_parquet(path / "table.parquet")
        np.savez(path / "returns.npz", k=k_arr, G=g_arr)
        log.info("rollouts: %d packets, %d returns (every %d packets, H %d) -> %s", n, len(ks), every, horizon, path)
        return table, k_arr, g_arr, key


def ridge_fit(active: np.ndarray, n_features: int, G: np.ndarray, lam: float) -> np.ndarray:
    """w solving (X^T X + lam I) w = X^T G for binary X given by its active indices (rows of ``active``)."""
    from scipy import sparse  # heavy to import (a fraction of a second): only a rollout fit needs it

    n, m = active.shape
    X = sparse.csr_matrix((np.ones(n * m), active.ravel(), np.arange(0, n * m + 1, m)), shape=(n, n_features))
    A = (X.T @ X).toarray() + lam * np.eye(n_features)
    return np.linalg.solve(A, X.T @ G)


def _select(active: np.ndarray, n_features: int, G: np.ndarray, grid, validate: float) -> tuple[float, dict]:
    """The ridge of ``grid`` with the least RMSE on the last ``validate`` fraction (time order); per value its RMSE."""
    cut = int(round(len(G) * (1.0 - validate)))
    if cut < 10 or len(G) - cut < 10:
        raise ValueError(f"adviser.fit=rollouts: {len(G)} sampled states are too few to validate the ridge (lower "
                         f"adviser.rollouts.every or raise transfer.sim_duration_s)")
    scores = {}
    for lam in grid:
        w = ridge_fit(active[:cut], n_features, G[:cut], float(lam))
        scores[float(lam)] = float(np.sqrt(np.mean((w[active[cut:]].sum(axis=1) - G[cut:]) ** 2)))
    best = min(scores, key=lambda x: (scores[x], -x))  # ties: the larger ridge
    return best, scores


def fit_rollout_adviser(inputs, plan, node: Optional[dict], member: int, tracker, run_name: str,
                        tags: Optional[dict] = None) -> Adviser:
    """The adviser of ``member``: ``plan.sessions`` sessions in ``node`` with their rollouts, the ridge fit; frozen,
    saved, logged and registered as :func:`transfer.sim2real.training.train_adviser`'s."""
    check_rollout_questions(inputs.questions)
    rp: RolloutPlan = plan.rollouts
    rp.check()
    q = inputs.questions[0]
    gamma = float(gamma_from_steps(q.timescales[0]))
    tables, ks, gs, keys = [], [], [], []
    for i in range(int(plan.sessions)):
        seed = session_seed(plan.seed, member, i)
        session = vary_session(dict(node, seed=seed, duration_s=float(plan.duration_s), gui=False), plan.variation,
                               seed)
        tab, k, g, key = simulate_rollout_session(session, gamma, rp.every, Path(plan.cache_dir), plan.progress)
        table, ranges = question_table(tab, inputs.questions, inputs.features, f"rollout session {i} ({key})")
        tables.append(table)
        ks.append(k)
        gs.append(g)
        keys.append(key)
    topo = adviser_topology(inputs, plan, tables, ranges)
    return cached_adviser(plan, {"layer": topo.describe(), "fit": "rollouts", "rollouts": asdict(rp), "sims": keys,
                                 "member": member},
                          lambda folder, akey: _fit_and_log(inputs, plan, topo, tables, ks, gs, folder, akey, member,
                                                            tracker, run_name, tags))


def _fit_and_log(inputs, plan, topo, tables, ks, gs, folder, akey, member, tracker, run_name, tags) -> Adviser:
    rp: RolloutPlan = plan.rollouts
    spec = topo.specs[0]
    active = np.concatenate([spec.encode_table(t)[k] for t, k in zip(tables, ks)])
    G = np.concatenate(gs)
    lam, scores = _select(active, spec.n_features, G, rp.ridge, rp.validate)
    w = ridge_fit(active, spec.n_features, G, lam)
    hordes = topo.build_hordes()
    hordes[0].weights = w[None, :]
    fit_rmse = float(np.sqrt(np.mean((w[active].sum(axis=1) - G) ** 2)))
    with tracker.run(f"{run_name}-{akey}", {**(tags or {}), "stage": "adviser", "adviser_key": akey,
                                             "adviser_fit": "rollouts"}, batch=True) as run:
        run.log_params(flatten({"adviser": {"fit": "rollouts", "rollouts": asdict(rp)}}))
        adv = Adviser.from_horde(hordes[0], spec, [g.target for g in topo.gvfs],
                                 meta={"setting": inputs.setting, "member": member, "adviser_key": akey,
                                       "questions": [x.name for x in inputs.questions], "git_commit": git_commit(),
                                       "sim_sessions": len(tables), "fit": "rollouts", "ridge": lam,
                                       "validation_rmse": scores, "rollouts": int(len(G))})
        uris = log_adviser(run, adv, folder, registered_name=plan.register_name)
        run.set_tags(uris)
        run.log_metrics({"adviser/rollouts": float(len(G)), "adviser/ridge": lam,
                         "adviser/fit_nrmse": fit_rmse / float(np.std(G)) if np.std(G) > 0 else float("nan"),
                         **{f"adviser/validation_rmse/ridge_{x:g}": v for x, v in scores.items()}})
    log.info("adviser %s fitted to %d rollout returns (ridge %g of %s; validation RMSE %s)", akey, len(G), lam,
             list(scores), {f"{x:g}": round(v, 4) for x, v in scores.items()})
    return adv
