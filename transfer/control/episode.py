r"""A simulated closed-loop episode: a virtual robot (``sim.simulation.Simulation``, one packet per
:meth:`~sim.simulation.Simulation.step`) driven by :class:`.loop.ControlLoop`, and the counterfactual at every firing.

Packet 0 is stepped with the robot told to stand still (``stop``, mu = 1), as a live robot streams its first frame
before any command; from then on the decision made on packet k is the command of packet k+1, logged in its row.

The counterfactual (``counterfactual=True``): at a firing at packet k, the simulation is saved
(:meth:`~sim.simulation.Simulation.save_state`: PyBullet's ``saveState`` in this client, and the simulator's own
state), driven forward (the behaviour's ``forward`` command) for the reflex's horizon, and restored; whether a bumper
closed in those packets is what "if I had kept driving forward" would have given.  The restore is exact: the packets
after it equal those of a run without the detour (``tests/control``).  The learner and the behaviour are not
involved.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from tqdm.auto import tqdm

from irobot.actions import FORWARD, STOP
from sim.rollout import forward_return
from transfer.control.loop import ControlLoop

__all__ = ["Episode", "run_episode", "forward_counterfactual", "LOG_COLUMNS", "READING_COLUMNS"]

#: the simulator columns an episode keeps per packet (besides the loop's record)
LOG_COLUMNS = ("t", "bump_left", "bump_right", "cliff_left", "cliff_front_left", "cliff_front_right", "cliff_right")
#: what the robot read and was told, kept per packet where its rows have them (integers, as the Open Interface gives
#: them): the drive command in effect (packets 42, 41) and the light bumps (46-51), the sources of the reflex's
#: features, so that a firing can be read back ("why did it fire here?") from the episode's record
READING_COLUMNS = ("requested_left_velocity", "requested_right_velocity", "light_bump_left_signal",
                   "light_bump_front_left_signal", "light_bump_center_left_signal", "light_bump_center_right_signal",
                   "light_bump_front_right_signal", "light_bump_right_signal")


@dataclass
class Episode:
    """What happened: per packet the simulator's columns of :data:`LOG_COLUMNS` and :data:`READING_COLUMNS`, the
    action and mu logged in the row (of the transition into it), and the loop's record (the decision made on it, the
    predictions); per firing the counterfactual."""

    columns: dict  # name -> (n,) array: LOG_COLUMNS, those of READING_COLUMNS the rows have, "action", "mu"
    record: dict  # ControlRecord.arrays(): the decision made on each packet, the predictions Y
    names: list  # the GVFs of Y
    period_s: float
    horizon: int  # packets
    firings: list = field(default_factory=list)  # per firing: {"k", "cf_bump", "cf_first" (packets after k or -1)}
    timing: dict = field(default_factory=dict)
    rows: list | None = None  # every packet's full row (keep_rows=True)
    truth: list = field(default_factory=list)  # sampled packets' true forward returns: {"k", "G", "first"}

    @property
    def n(self) -> int:
        return len(self.columns["t"])

    @property
    def bump(self) -> np.ndarray:
        return np.asarray(self.columns["bump_left"], dtype=bool) | np.asarray(self.columns["bump_right"], dtype=bool)


def forward_counterfactual(sim, wheels: tuple[float, float], horizon: int) -> int:
    """Save, drive ``wheels`` for ``horizon`` packets, restore: the first packet (1..horizon) with a bumper closed,
    or -1.  A bumper already closed stays closed under forward (pushing on), so it counts from packet 1."""
    state = sim.save_state()
    first = -1
    try:
        for j in range(1, horizon + 1):
            row = sim.step(*wheels)
            if row["bump_left"] or row["bump_right"]:
                first = j
                break
    finally:
        sim.restore_state(state)
    return first


def run_episode(sim, loop: ControlLoop, n_packets: int, counterfactual: bool = True, horizon: int | None = None,
                progress: bool = False, keep_rows: bool = False, truth_every: int = 0, truth_gamma: float = 0.0,
                truth_horizon: int = 0) -> Episode:
    """``n_packets`` packets of the closed loop in ``sim``; the counterfactual at each firing (if ``counterfactual``
    and the loop has a reflex).  ``horizon``: packets of the counterfactual (default: the reflex's).

    ``truth_every`` > 0: every that many packets (from packet ``truth_every`` on), the true return of "drive forward
    from here" (:func:`forward_return`, discount ``truth_gamma``, ``truth_horizon`` packets) into
    :attr:`Episode.truth` -- what the off-policy prediction of that packet estimates.

    A reflex reading the oracle (``reflex.source=oracle``, ``loop.oracle``) gets at every packet on which it is idle
    the true return of its GVF's question from there (:func:`forward_return` to the first onset, over
    H = 2 / (1 - gamma) packets: the firing decision G > tau is exact for tau > gamma^H ~ 0.13, with one onset per
    approach), and nan while it responds.  Its decisions are a function of the simulator's state, not of the
    observable history, so the mu it logs (1 for a firing) is not that history's probability: the oracle bounds the
    control, it is not an arm whose GVFs' off-policy learning is meant to be right."""
    if loop.behaviour is None:
        raise ValueError("run_episode: the loop has no behaviour to drive the robot")
    horizon = int(horizon or (loop.reflex.horizon if loop.reflex is not None else 1))
    loop.record.reserve(n_packets)
    cols = {c: np.zeros(n_packets, dtype=np.float64 if c == "t" else bool) for c in LOG_COLUMNS}
    cols["action"] = np.zeros(n_packets, dtype=np.int64)
    cols["mu"] = np.zeros(n_packets)
    forward = loop.behaviour.wheels(FORWARD)
    oracle_h = int(np.ceil(2.0 / (1.0 - loop.oracle_gamma))) if loop.oracle else 0
    firings, rows, truth = [], [] if keep_rows else None, []
    bar = None
    if progress:
        bar = tqdm(total=n_packets, unit="pkt", desc="episode", mininterval=0.5, leave=False)
    action, mu, left, right = STOP, 1.0, 0.0, 0.0
    sim_s = cf_s = 0.0
    t_start = time.perf_counter()
    for k in range(n_packets):
        t0 = time.perf_counter()
        row = sim.step(left, right, action=action, mu=mu)
        sim_s += time.perf_counter() - t0
        if k == 0:
            readings = [c for c in READING_COLUMNS if c in row]
            cols.update({c: np.zeros(n_packets, dtype=np.int64) for c in readings})
        for c in LOG_COLUMNS:
            cols[c][k] = row[c]
        for c in readings:
            cols[c][k] = row[c]
        cols["action"][k], cols["mu"][k] = action, mu
        if keep_rows:
            rows.append(row)
        value = None
        if loop.oracle:
            t1 = time.perf_counter()
            bumped = bool(row["bump_left"] or row["bump_right"])
            value = (forward_return(sim, forward, loop.oracle_gamma, oracle_h, bumped, first_only=True)[0]
                     if loop.reflex.idle else float("nan"))
            cf_s += time.perf_counter() - t1
        d = loop.step(row, value)
        if truth_every and k and k % truth_every == 0:
            t1 = time.perf_counter()
            g, first = forward_return(sim, forward, truth_gamma, truth_horizon,
                                      bool(row["bump_left"] or row["bump_right"]))
            truth.append({"k": k, "G": g, "first": first})
            cf_s += time.perf_counter() - t1
        if d.fired and counterfactual:
            t1 = time.perf_counter()
            firings.append({"k": k, "cf_first": forward_counterfactual(sim, forward, horizon)})
            cf_s += time.perf_counter() - t1
        elif d.fired:
            firings.append({"k": k, "cf_first": None})
        action, mu, left, right = d.action, d.mu, d.left, d.right
        if bar is not None and k % 500 == 0:
            bar.update(min(500, n_packets - bar.n))
    if bar is not None:
        bar.close()
    wall = time.perf_counter() - t_start
    timing = {"wall_s": wall, "sim_s": sim_s, "learn_s": loop.learn_s, "decide_s": loop.decide_s,
              "counterfactual_s": cf_s, "max_step_ms": loop.max_step_s * 1e3,
              "packets_per_s": n_packets / wall if wall > 0 else float("nan")}
    return Episode(cols, loop.record.arrays(), list(loop.names), sim.period, horizon, firings, timing, rows, truth)
