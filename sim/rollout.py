"""What if the robot drove on from here: the simulator saved, driven, and restored
(:meth:`sim.simulation.Simulation.save_state` / :meth:`~sim.simulation.Simulation.restore_state`), the packets after
it equal to those without the detour.  The true return of an onset question under a fixed command, the ground truth
that an off-policy prediction "if I drove forward" estimates (``transfer.control``: the oracle reflex and the
off-policy error study; ``transfer.sim2real.rollouts``: advisers fitted to it)."""
from __future__ import annotations

__all__ = ["forward_return"]


def forward_return(sim, wheels: tuple[float, float], gamma: float, horizon: int, bumped: bool,
                   first_only: bool = False) -> tuple[float, int]:
    r"""The return of the question "bump onsets, discounted, if I drive forward from here" from the simulator's
    current state, by driving ``wheels`` for ``horizon`` packets and coming back (save, drive, restore):

        G_k = sum_{j=1}^{H} gamma^{j-1} c_{k+j},   c_{k+j} = 1 when a bumper is closed at packet k+j and none was at
                                                  k+j-1 (the onset cumulant of ``transfer.sim2real.QuestionRow``),

    with ``bumped``: whether a bumper is closed at packet k (the state the return starts from).  The tail beyond H is
    at most gamma^H / (1 - gamma) per onset, and one onset at most per approach (a bumper held against a wall stays
    closed).  ``first_only``: stop at the first onset, G = gamma^(d-1) (the return to it; the oracle's, whose decision
    G > tau is the same for tau > gamma^H).  Returns ``(G, packets to the first onset or -1)``."""
    state = sim.save_state()
    g, first, prev, w = 0.0, -1, bool(bumped), 1.0
    try:
        for j in range(1, horizon + 1):
            row = sim.step(*wheels)
            b = bool(row["bump_left"] or row["bump_right"])
            if b and not prev:
                g += w
                if first < 0:
                    first = j
                if first_only:
                    break
            prev = b
            w *= gamma
    finally:
        sim.restore_state(state)
    return g, first
