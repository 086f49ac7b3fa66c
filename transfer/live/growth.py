r"""A bank that grows while a live session plays (``adviser.bank.grow.enabled=true``; issue 25, Deliver 3): the
offline growth of :mod:`transfer.sim2real.growth`, with the fitting and the training in a process of their own.

The topology is built with ``max_new`` slots asleep (``arm_topology(..., pending=K)``): the members to come, their
real GVFs and their place in the scored combination, all as the offline topology of a bank that grew, asleep until a
member joins.  After every chunk the main thread learns, :meth:`LiveGrowth.after`

1. appends the bank's combined predictions and their cumulants, and computes the trigger's E_t
   (:func:`transfer.sim2real.growth.bank_explained`) for the chunk's steps from the last ``window + h`` steps only
   (the same values as on the whole stream: tested); the first step t* >= ``min_s`` (and after the last join) with
   E_t < ``explained`` is the trigger;
2. once the stream has reached t_fit = max(t*, ``fit_min_s``), sends the stream up to t_fit (the frames' light-bump
   and encoder columns; t = step x stream period) to the worker process, which fits the scene and trains the member
   (:func:`transfer.sim2real.growth.grow_member`): nothing of the learner's or the reader's thread waits for it;
3. when the worker's result is there (seen after a chunk is learned), the member joins at the next step the learner
   learns
   (:meth:`transfer.sim2real.topology.Pending.join`): its weights, its bank member, its real GVFs and their member of
   the scored combination, from that step.  The latency is what it took on this machine, in stream time.

Causal as offline: the trigger reads the stream up to t*, the fit up to t_fit, and the member counts from its join.
The worker is a ``spawn`` process (a fresh interpreter: no fork of the threads of the session), started and warmed
up (its imports) before the robot is driven; it is shut down at the end, a member still in the making is dropped.
"""
from __future__ import annotations

import logging
import multiprocessing as mp
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd

from irobot.logs.schema import FIELDS
from transfer.sim2real.calibration.objectives.statistics import Objective as Statistics
from transfer.sim2real.calibration.plan import calibrate_sim
from transfer.sim2real.growth import Grown, bank_explained, grow_member, scene_key
from transfer.sim2real.questions import signal_sources

log = logging.getLogger("transfer.live.session")

__all__ = ["LiveGrowth", "growth_packets", "grows"]


def grows(inputs, plan) -> bool:
    """Whether the arm is a bank that grows (``adviser.bank.grow.enabled``)."""
    return bool(inputs.arm.bank and plan.bank is not None and plan.bank.grow.enabled)


def fit_columns() -> list[str]:
    """The stream columns the scene fit reads (the ``statistics`` objective's signals and encoders)."""
    obj = Statistics()
    return list(dict.fromkeys(obj.signals + obj.encoders))


def growth_packets() -> set[int]:
    """The Open Interface packets the scene fit needs streamed (light bumps 46-51, encoders 43-44)."""
    return {FIELDS[s].packet for c in fit_columns() for s in signal_sources(c)}


def _warm() -> bool:
    """Run in the worker once: the imports of the fit and the training (seconds), before the robot is driven."""
    import pybullet  # noqa: F401

    import transfer.sim2real.growth  # noqa: F401
    return True


def _make_member(inputs, plan, node, candidates, stream, member) -> dict:
    """In the worker: :func:`grow_member`, no tracking (its MLflow runs would race the session's store)."""
    from transfer.infra.tracking import Tracker

    return grow_member(inputs, plan, node, candidates, stream, member, Tracker("", "grow", enabled=False))


class LiveGrowth:
    """The growth of one live session's bank (module docstring): ``after`` each learned chunk, ``close`` at the end."""

    def __init__(self, inputs, plan, topology, online, pending, period_s: float):
        G = plan.bank.grow
        self.inputs, self.plan, self.G, self.pending, self.period = inputs, plan, G, pending, float(period_s)
        names = list(topology.names)
        self.bank = [j for j, n in enumerate(names) if n.startswith("bank_")]
        gv = {g.name: g for g in topology.gvfs}
        self.targets = [gv[names[j]].target for j in self.bank]
        li = [L.name for L in topology.layers].index("bank")
        self.hedge = online.hordes[li]
        self.h_max = int(np.max(self.hedge.h))
        self.window = max(1, int(round(G.window_s / self.period)))
        self.min_step = int(round(G.min_s / self.period))
        self.fit_min_step = int(round(G.fit_min_s / self.period))
        self.columns = fit_columns()
        self.node, _ = calibrate_sim(plan.sim, plan.calibration, ())  # the robot the advisers were trained in
        self.have = {scene_key(self.node, h, plan.bank.named) for h in plan.bank.hypotheses}
        self.y: list[np.ndarray] = []  # the bank's combination, per chunk (rows, n)
        self.c: list[np.ndarray] = []  # its cumulants
        self.frames: list[pd.DataFrame] = []  # the fit's columns of the stream
        self.E: list[np.ndarray] = []  # the trigger's E_t, per chunk
        self.steps = 0
        self.start = 0  # no trigger before this step (the last join)
        self.wanted: dict | None = None  # triggered, waiting for the stream to reach the fit's end
        self.job: tuple | None = None  # (the worker's AsyncResult, what it was asked)
        self.members: list[dict] = []
        self.advisers: list = []
        self.pool = mp.get_context("spawn").Pool(processes=1)  # multiprocessing.pool: terminate() ends a fit
        self.warm_s: float | None = None

    # --------------------------------------------------------------------------------------------- set-up
    def warm_up(self, timeout: float = 120.0) -> float:
        """Start the worker and its imports; seconds (before the robot is driven)."""
        t0 = time.perf_counter()
        self.pool.apply_async(_warm).get(timeout=timeout)
        self.warm_s = time.perf_counter() - t0
        log.info("live: the growth's worker process is ready (%.1f s)", self.warm_s)
        return self.warm_s

    # ----------------------------------------------------------------------------------------- each chunk
    def after(self, frames: pd.DataFrame, table: dict, Y: np.ndarray, online) -> None:
        """The chunk just learned: ``frames`` (as decoded), its learning ``table``, its predictions ``Y`` (rows x
        all GVFs); ``online`` the learner's run (``online.t``: the last step learned)."""
        n = len(Y)
        if n == 0 or len(self.members) >= self.pending.slots:  # every slot joined: nothing more to watch or keep
            return
        first = self.steps
        self.y.append(np.asarray(Y, dtype=np.float64)[:, self.bank])
        self.c.append(np.stack([np.asarray(table[t], dtype=np.float64) for t in self.targets], axis=1))
        missing = [c for c in self.columns if c not in frames]
        if missing:
            raise ValueError(f"grow: the stream lacks {missing}, which the scene fit reads (stream their packets: "
                             f"{sorted(growth_packets())})")
        self.frames.append(frames[self.columns].reset_index(drop=True))
        self.steps += n
        self.E.append(self._explained(first))
        self._collect(online)
        if self.job is None and self.wanted is None and len(self.members) < self.pending.slots:
            self._trigger(first)
        if self.wanted is not None and self.steps > self.wanted["fit_at"]:
            self._submit()

    def _explained(self, first: int) -> np.ndarray:
        """E_t for the chunk's steps first .. steps-1, from the tail of the stream they need."""
        lo = max(0, first - self.window - self.h_max - 1)
        y, c = self._tail(self.y, lo), self._tail(self.c, lo)
        return bank_explained(y, c, self.hedge, self.window)[first - lo:]

    def _tail(self, parts: list, lo: int) -> np.ndarray:
        out, end = [], self.steps
        for p in reversed(parts):
            out.append(p)
            end -= len(p)
            if end <= lo:
                break
        a = np.concatenate(out[::-1], axis=0)
        return a[lo - end:]

    def _trigger(self, first: int) -> None:
        E = self.E[-1]
        steps = np.arange(first, self.steps)
        hit = np.flatnonzero((steps >= max(self.min_step, self.start)) & np.isfinite(E) & (E < self.G.explained))
        if hit.size:
            t_star = int(steps[hit[0]])
            self.wanted = {"trigger": t_star, "explained": float(E[hit[0]]),
                           "fit_at": max(t_star, self.fit_min_step)}
            log.info("live: grow: the bank explains %.2f of its targets at %.1f s (< %g): fitting a scene on the "
                     "stream up to %.1f s", self.wanted["explained"], t_star * self.period, self.G.explained,
                     self.wanted["fit_at"] * self.period)

    def _submit(self) -> None:
        w, self.wanted = self.wanted, None
        fit_at = w["fit_at"]
        stream = pd.concat(self.frames, ignore_index=True).iloc[:fit_at + 1]
        stream.insert(0, "t", np.arange(len(stream)) * self.period)
        cands = [h for h in self.G.candidates if scene_key(self.node, h, self.plan.bank.named) not in self.have]
        k = len(self.members)
        plan = replace(self.plan, progress=False)
        fut = self.pool.apply_async(_make_member, (self.inputs, plan, self.node, cands, stream, self.pending.n0 + k))
        self.job = (fut, {**w, "submitted_at": time.perf_counter(), "fit_candidates": len(cands)})

    def _collect(self, online) -> None:
        if self.job is None or not self.job[0].ready():
            return
        fut, w = self.job
        self.job = None
        made = fut.get()  # a failure in the worker is the session's error: the robot is stopped, data saved
        adviser, scene = made.pop("adviser"), made.pop("scene")
        join = online.t + 1  # the next step learned
        self.pending.join(online, adviser, join)
        self.have.add(scene_key(self.node, scene, self.plan.bank.named))
        self.start = join
        self.advisers.append(adviser)
        p = self.period
        m = {**made, "trigger_s": w["trigger"] * p, "explained_at_trigger": w["explained"],
             "fit_at_s": w["fit_at"] * p, "joined_s": join * p, "latency_s": (join - w["fit_at"]) * p,
             "wall_s": time.perf_counter() - w["submitted_at"], "join_step": join}
        self.members.append(m)
        log.info("live: grow: member %d (%s) joins the bank at %.1f s (fitted on %.1f s of the stream in %.1f s, "
                 "trained in %.1f s; %.1f s after the fit's end)", len(self.members) - 1, m["hypothesis"],
                 m["joined_s"], m["fit_at_s"], m["fit_wall_s"], m["train_wall_s"], m["latency_s"])

    # --------------------------------------------------------------------------------------------- the end
    def close(self) -> None:
        """Shut the worker down; a member still in the making is dropped (said in the summary)."""
        self.pool.terminate()  # a fit under way is not waited for
        self.pool.join()

    def explained(self) -> np.ndarray:
        """E_t of every step learned until the last slot joined."""
        return np.concatenate(self.E) if self.E else np.zeros(0)

    def grown(self) -> Grown:
        """What grew, as the offline growth reports it (its ``tag`` and ``metrics``)."""
        return Grown(members=self.members)

    def summary(self) -> dict:
        return {"members": [dict(m) for m in self.members], "slots": self.pending.slots,
                "in_making": self.job is not None or self.wanted is not None, "worker_warm_s": self.warm_s,
                "join_steps": [m["join_step"] for m in self.members]}

    def metrics(self) -> dict:
        return self.grown().metrics()

    def save(self, out: Path) -> list[Path]:
        """Each grown adviser in ``<capture>.grown/member<k>/`` (:meth:`gvf.advisers.Adviser.save`)."""
        saved = []
        for k, a in enumerate(self.advisers):
            saved.append(a.save(out.with_name(out.name + ".grown") / f"member{k}"))
        return saved
