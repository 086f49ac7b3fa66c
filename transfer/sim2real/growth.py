r"""A bank that grows (issue 25, Deliver 3): when the bank's combined prediction explains too little of the stream,
new hypotheses are made from the stream so far and join the bank while the log plays (the bank's combination takes
members that join late: ``gvf.mixture``, "Members that join late").

This module holds the trigger: how well the bank's online combination is doing, measured causally.  At step t the
targets of steps s <= t - h_j have completed (the combination's own targets, ``gvf.mixture``),

    G_{s,j} = sum_{k=0}^{h_j-1} gamma_j^k b_j c_{s+k+1,j} + gamma_j^{h_j} yhat_{s+h_j,j},

and over the last ``window`` completed targets of each GVF j, S_t = {t - h_j - window + 1, ..., t - h_j},

    E_{t,j} = 1 - sum_{s in S_t} (yhat_{s,j} - G_{s,j})^2 / (sum_{s in S_t} G_{s,j}^2 + window (eps r_j)^2),

the share of the targets' energy the combination explains there, against predicting 0 -- what a GVF learning from
scratch predicts before it has learned anything (its weights start at 0): 1 is exact, about 0 no better than not
knowing, < 0 worse.  ``r_j`` is the width of GVF j's range (the combination's own scale) and ``eps`` (default 1 %)
a floor: errors below eps r_j are no evidence either way, so a window in which nothing is in range (the targets
about 0) is not judged on rounding.  (The fraction of the variance explained, R^2, is not usable here: where the
targets hardly vary over a window -- a far wall, a turn facing away -- any error makes it hugely negative.)
:func:`explained_online` gives E_t, the mean over GVFs, for every step; nothing at t reads a value after t.
:func:`trigger_step` is the first step at which it is below a threshold once a warm-up has passed.

Then (:func:`grow_bank`, offline; the real stage runs it for ``adviser.bank.grow.enabled``), for each new member:

1. the bank as the robot runs it -- the advisers so far, and a slot for each member still to come, asleep -- plays
   the stream; the first step t* >= ``min_s`` (and after the last member joined) where it explains less than
   ``explained`` of its targets' energy over ``window_s`` is the trigger;
2. at t_fit = max(t*, ``fit_min_s``) the scene is fitted to the stream up to t_fit (:func:`fit_scene`: the
   ``statistics`` objective of the calibration, the robot as the bank's advisers have it) among the candidates not
   already in the bank;
3. an adviser is trained in that scene (``session_s`` simulated seconds, in a fresh cache, so that its wall time is
   the real cost: :func:`train_grown`);
4. it joins the bank's combination at the first step at least the fit's and the training's wall time (or
   ``latency_s``) after t_fit: a member that joins late (``gvf.mixture``).  Before that step the bank's output is
   what it was, since the slot was there, asleep, from the start.

Nothing at step t uses data after t: the trigger reads the stream up to t*, the fit up to t_fit, and the new
adviser's predictions and losses count from its joining step on.
"""
from __future__ import annotations

import json
import logging
import tempfile
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import pandas as pd

from transfer.sim2real.bank import apply_hypothesis, hypothesis_label
from transfer.sim2real.calibration.objectives.statistics import Objective as Statistics
from transfer.sim2real.calibration.plan import calibrate_sim
from transfer.sim2real.calibration.search import simulate
from transfer.sim2real.sessions import simulate_sessions
from transfer.sim2real.topology import arm_topology
from transfer.sim2real.training import train_adviser

log = logging.getLogger(__name__)

__all__ = ["completed_targets", "explained_online", "bank_explained", "trigger_step", "fit_scene", "scene_key",
           "train_grown", "grow_member", "Grown", "grow_bank"]


def completed_targets(y: np.ndarray, c: np.ndarray, gamma, b, h) -> np.ndarray:
    """(T, n) G_{s,j}: the h_j-step target of step s bootstrapped on ``y`` (the combination's predictions, (T, n)),
    from the cumulants ``c`` (T, n; row t: the transition t-1 -> t); NaN where it has not completed within the
    stream (s + h_j >= T)."""
    y, c = np.asarray(y, dtype=np.float64), np.asarray(c, dtype=np.float64)
    if y.ndim != 2 or c.shape != y.shape:
        raise ValueError(f"completed_targets: y and c must be (T, n) alike, got {y.shape} and {c.shape}")
    T, n = y.shape
    gamma, b, h = (np.broadcast_to(np.asarray(v, dtype=np.float64), (n,)) for v in (gamma, b, h))
    h = h.astype(np.intp)
    if np.any(h < 1):
        raise ValueError(f"completed_targets: every horizon must be >= 1, got {h}")
    G = np.full((T, n), np.nan)
    for j in range(n):
        hj = int(h[j])
        if T <= hj:
            continue
        S = T - hj  # steps s = 0 .. S-1 complete
        acc = np.zeros(S)
        for k in range(hj):  # sum_k gamma^k b c_{s+k+1}
            acc += gamma[j] ** k * b[j] * c[k + 1:k + 1 + S, j]
        G[:S, j] = acc + gamma[j] ** hj * y[hj:hj + S, j]
    return G


def explained_online(y: np.ndarray, c: np.ndarray, gamma, b, h, window: int, width=1.0,
                     eps: float = 0.01) -> np.ndarray:
    """(T,) E_t (module docstring): the mean over GVFs of the share of the energy of the last ``window`` completed
    targets that the combination ``y`` explains, against predicting 0, with the floor ``eps`` times each GVF's range
    ``width`` (n,); NaN until a GVF has ``window`` completed targets.  Causal: E_t reads y and c up to step t only."""
    if int(window) < 1:
        raise ValueError(f"explained_online: window must be >= 1 target, got {window}")
    if not eps >= 0:
        raise ValueError(f"explained_online: eps must be >= 0, got {eps}")
    w = int(window)
    y = np.asarray(y, dtype=np.float64)
    G = completed_targets(y, c, gamma, b, h)
    T, n = y.shape
    h = np.broadcast_to(np.asarray(h, dtype=np.intp), (n,))
    floor = w * (float(eps) * np.broadcast_to(np.asarray(width, dtype=np.float64), (n,))) ** 2
    out = np.full((T, n), np.nan)
    for j in range(n):
        ok = np.isfinite(G[:, j])
        done = int(ok.sum())  # steps 0 .. done-1 have completed targets
        if done < w:
            continue
        g = np.where(ok, G[:, j], 0.0)
        e = np.where(ok, y[:, j] - G[:, j], 0.0)
        P2, Pe = (np.concatenate([[0.0], np.cumsum(v)]) for v in (g * g, e * e))  # prefix sums over s
        end = np.arange(T) - h[j] + 1  # one past the last target completed at t
        valid = (end - w >= 0) & (end <= done)
        s1 = end[valid]
        s0 = s1 - w
        den = P2[s1] - P2[s0] + floor[j]
        with np.errstate(divide="ignore", invalid="ignore"):
            out[valid, j] = np.where(den > 0, 1.0 - (Pe[s1] - Pe[s0]) / den, np.nan)
    cnt = np.isfinite(out).sum(axis=1)
    tot = np.where(np.isfinite(out), out, 0.0).sum(axis=1)
    return np.where(cnt > 0, tot / np.maximum(cnt, 1), np.nan)


def trigger_step(explained: np.ndarray, min_step: int, threshold: float) -> int | None:
    """The first step t >= ``min_step`` at which ``explained`` (:func:`explained_online`) is below ``threshold``;
    None if there is none."""
    e = np.asarray(explained, dtype=np.float64)
    idx = np.flatnonzero((np.arange(e.size) >= int(min_step)) & np.isfinite(e) & (e < float(threshold)))
    return int(idx[0]) if idx.size else None


def fit_scene(node: dict, candidates: list[dict], named: dict, stream: pd.DataFrame, seed: int = 0,
              objective: Statistics | None = None) -> list[tuple[float, dict]]:
    """Each candidate scene (a hypothesis: :func:`transfer.sim2real.bank.apply_hypothesis` on ``node``, the robot
    fixed) simulated for as long as ``stream`` (the real log so far) and scored against it by the calibration's
    ``statistics`` objective (time-shift invariant: the start pose is unknown); ``[(score, candidate)]``, best first
    (a candidate that cannot be scored: inf)."""
    obj = objective or Statistics()
    t = stream["t"].to_numpy(dtype=float)
    log_ = {"name": "stream", "table": stream.assign(t=t - t[0]).reset_index(drop=True)}
    target = obj.prepare([log_], node)
    out = []
    for cand in candidates:
        mnode, _ = apply_hypothesis(node, cand, [], named)
        mnode.update(seed=int(seed), duration_s=float(target.duration_s), gui=False)
        try:
            score = float(obj.score(simulate(mnode), target)[0]["total"])
        except ValueError as e:  # e.g. too short to score: not a fit
            log.warning("grow: candidate %s not scored (%s)", hypothesis_label(cand), e)
            score = float("inf")
        out.append((score if np.isfinite(score) else float("inf"), cand))
    return sorted(out, key=lambda p: p[0])


def train_grown(inputs, plan, node: dict, hyp: dict, member: int, tracker, tags: dict | None = None):
    """An adviser trained in ``node`` with the scene ``hyp`` on one session of ``plan.bank.grow.session_s`` seconds
    (the bank's advisers' learner and session variation, less what ``hyp`` owns), in a fresh cache folder so that the
    time it takes is what it costs (nothing is found cached), not registered; ``(adviser, seconds)``."""
    mnode, variation = apply_hypothesis(node, hyp, plan.variation, plan.bank.named)
    with tempfile.TemporaryDirectory(prefix="grow-") as tmp:
        mplan = replace(plan, n=1, sessions=1, duration_s=float(plan.bank.grow.session_s), variation=variation,
                        cache_dir=Path(tmp), register_name=None, progress=False)
        t0 = time.perf_counter()
        tables = simulate_sessions(mnode, mplan, member, tracker, f"{inputs.setting}-grow-simulate", tags)
        adviser = train_adviser(inputs, mplan, tables, member, tracker, f"{inputs.setting}-grow-adviser", tags)
        seconds = time.perf_counter() - t0
    adviser.meta["hypothesis"] = f"grown: {hypothesis_label(hyp)}"
    return adviser, seconds


def bank_explained(y: np.ndarray, c: np.ndarray, hedge, window: int) -> np.ndarray:
    """:func:`explained_online` of the bank's combination ``y`` (T, n) on its cumulants ``c`` (T, n), with the
    combining ``hedge``'s own discounts, horizons and ranges (``gvf.mixture.Hedge``)."""
    return explained_online(y, c, hedge.gamma, hedge.b, hedge.h, window, width=np.sqrt(hedge.scale))


def scene_key(node: dict, hyp: dict, named: dict) -> str:
    """What a hypothesis makes of the simulator ``node``, as text: two hypotheses that make the same scene are one."""
    return json.dumps(apply_hypothesis(node, hyp, [], named)[0], sort_keys=True, default=str)


def grow_member(inputs, plan, node: dict, candidates: list[dict], stream: pd.DataFrame, member: int, tracker,
                tags: dict | None = None) -> dict:
    """One new member: the scene fitted to ``stream`` among ``candidates`` (:func:`fit_scene`), then an adviser
    trained in it (:func:`train_grown`); ``{"hypothesis", "fit_score", "fit_candidates", "fit_wall_s",
    "train_wall_s", "adviser"}`` (the wall times measured here).  The offline growth and the live one
    (``transfer.live.growth``, in a process of its own) both make a member with this."""
    t0 = time.perf_counter()
    ranked = fit_scene(node, candidates, plan.bank.named, stream, seed=plan.seed)
    fit_wall = time.perf_counter() - t0
    score, best = ranked[0]
    adviser, train_wall = train_grown(inputs, plan, node, best, member, tracker, tags)
    return {"hypothesis": hypothesis_label(best), "scene": best, "fit_score": score,
            "fit_candidates": len(candidates), "fit_wall_s": fit_wall, "train_wall_s": train_wall, "adviser": adviser}


@dataclass
class Grown:
    """What a growing bank did on one log: per new member, when it was triggered, fitted and joined."""

    members: list = field(default_factory=list)  # one dict per new member (trigger_s, fit_s, ... hypothesis)
    awake_from: list = field(default_factory=list)  # per member of the bank (advisers, then slots): its first step
    slots: int = 0  # slots left empty (no trigger, or a member that would be ready after the log)

    def tag(self) -> str:
        """What grew, as text: ``wall walls.*.distance=0.43 (joined 19.6 s)``, ``; ``-separated, or ``none``."""
        return "; ".join(f"{m['hypothesis']} (joined "
                         f"{'never' if m['joined_s'] is None else format(m['joined_s'], '.1f') + ' s'})"
                         for m in self.members) or "none"

    def metrics(self) -> dict:
        out = {"grow/n_new": float(len([m for m in self.members if m.get("joined_s") is not None]))}
        for k, m in enumerate(self.members):
            for key in ("trigger_s", "fit_at_s", "fit_wall_s", "train_wall_s", "latency_s", "joined_s",
                        "explained_at_trigger", "fit_score", "wall_s"):  # wall_s: live, submitted -> joined
                if m.get(key) is not None:
                    out[f"grow/{k}/{key}"] = float(m[key])
        return out


def grow_bank(inputs, plan, advisers: list, table: dict, log_table: pd.DataFrame, ranges: dict, tracker,
              tags: dict | None = None, exclude=()) -> tuple[list, Grown]:
    """The bank of ``advisers`` grown on the real stream (``table``: its learning table; ``log_table``: the log as
    read, for the scene fit) as ``plan.bank.grow`` says (module docstring): ``(advisers + the new ones, Grown)``; pass
    ``Grown.awake_from`` and ``Grown.slots`` to :func:`transfer.sim2real.topology.arm_topology`."""
    G = plan.bank.grow
    columns = list(table)
    T = len(table[columns[0]])
    t = log_table["t"].to_numpy(dtype=float)
    if len(t) != T:
        raise ValueError(f"grow: the log has {len(t)} rows and its learning table {T}")
    dt = float(np.median(np.diff(t)))
    never = T + 1
    N0, K = len(advisers), int(G.max_new)
    awake = [0] * N0 + [never] * K
    node, _ = calibrate_sim(plan.sim, plan.calibration, exclude)  # the robot the bank's advisers were trained in

    have = {scene_key(node, h, plan.bank.named) for h in plan.bank.hypotheses}
    new, members = [], []
    start = 0
    for k in range(K):
        topo, hordes, names = arm_topology(inputs, columns, ranges, advisers + new, plan.bank, awake,
                                           slots=K - len(new), bank_only=True)
        res = topo.run(table, hordes=hordes)
        col = {n: i for i, n in enumerate(topo.names)}
        y = res.predictions[:, [col[n] for n in names]]
        gv = {g.name: g for g in topo.gvfs}
        c = np.stack([np.asarray(table[gv[n].target], dtype=float) for n in names], axis=1)
        E = bank_explained(y, c, hordes[1], max(1, int(round(G.window_s / dt))))
        t_star = trigger_step(E, max(int(round(G.min_s / dt)), start), G.explained)
        if t_star is None:
            break
        fit_at = min(T - 1, max(t_star, int(round(G.fit_min_s / dt))))
        cands = [h for h in G.candidates if scene_key(node, h, plan.bank.named) not in have]
        made = grow_member(inputs, plan, node, cands, log_table.iloc[:fit_at + 1], N0 + k, tracker, tags)
        adviser = made.pop("adviser")
        best = made.pop("scene")
        latency = made["fit_wall_s"] + made["train_wall_s"] if G.latency_s is None else float(G.latency_s)
        ready = int(np.searchsorted(t, t[fit_at] + latency))
        m = {**made, "trigger_s": float(t[t_star] - t[0]), "explained_at_trigger": float(E[t_star]),
             "fit_at_s": float(t[fit_at] - t[0]), "latency_s": latency,
             "joined_s": float(t[ready] - t[0]) if ready < T else None}
        members.append(m)
        log.info("grow: member %d (%s) triggered at %.1f s (explained %.2f), fitted on %.1f s of the stream in "
                 "%.1f s, trained in %.1f s: %s", k, m["hypothesis"], m["trigger_s"], m["explained_at_trigger"],
                 m["fit_at_s"], m["fit_wall_s"], m["train_wall_s"],
                 f"joins at {m['joined_s']:.1f} s" if ready < T else "ready after the log ends")
        if ready >= T:
            break
        awake[N0 + k] = ready
        new.append(adviser)
        have.add(scene_key(node, best, plan.bank.named))
        start = ready
    slots = K - len(new)
    return advisers + new, Grown(members=members, awake_from=awake[:N0 + len(new)] + [never] * slots, slots=slots)
