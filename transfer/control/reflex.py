r"""A reflex (Pavlovian control, Modayil & Sutton 2014): a prediction, a threshold and a fixed response.

When the reflex is idle and the prediction it watches crosses the threshold,

    fire at packet k  iff  idle_k  and  max_i y_k[i] > tau,

it takes over from the behaviour for a fixed response over the discrete actions of :mod:`gvf.policies`:

1. ``stop``     round(stop_s / period) packets                     (forced: mu = 1)
2. ``backward`` round(backup_s / period) packets                   (forced: mu = 1)
3. a turn in place, left or right with probability 1/2 each         (the first turn packet: mu = 1/2)
   held for round(turn_s / period) packets in all                   (the rest forced: mu = 1)

and then gives control back (the behaviour starts again from its ``forward`` mode; ``Behaviour.interrupt``).

mu is the probability of the action given the observable history (which includes the learner's predictions, a
deterministic function of it): the firing, the stop, the back-off and the turn's length are functions of the history
(mu = 1), the direction is one fair coin (mu = 1/2).  A length drawn up front and then played out would not be: the
probability of "keep turning" at a packet would depend on the hidden draw.  The turn's length is fixed rather than
geometric on purpose: the last packet of a geometric turn ends it w.p. p (mu = p), and an off-policy question about
``forward`` weighs that step by rho = 1/p (67 at the wander's p = 0.015), the largest ratio in the data; a fixed
length hands back to the behaviour, whose next ``forward`` has mu ~ 1.

``ReflexDef`` is plain data (also the schema of ``conf/reflex/*.yaml``); :class:`Reflex` is its state machine, one
call per packet.

**The random reflex** (``kind: random``, ``conf/reflex/random.yaml``, :class:`RandomReflex`): the control for
firing itself.  The same response, fired at random times: when idle, at every packet, with probability q
independently of everything (its own coin; the prediction is not read), so that it fires ``rate_per_min`` times a
minute on average.  The coin is thrown at every packet on which the reflex is idle, the firing packet included
(the response's first action is decided on it, and its L - 1 other packets follow), so at r firings a minute it is
thrown on N - r (L - 1) of a minute's N = 60 / period packets, and q (N - r (L - 1)) = r:
q = r / (N - r (L - 1)) (:func:`fire_probability`; one firing per N / r packets on average, a renewal cycle of
(1 - q) / q idle packets and L response packets).  The rate is that of a named reference cell on the same
seed (``transfer.experiments.reflex_control`` reads it from the reference cell's run: ``match_*``), or given.

mu with a random firing.  At an idle packet the action is the reflex's first one w.p. q, else the behaviour's, so
mu(a) = q [a = a_r] + (1 - q) mu_b(a): the loop logs it (:meth:`Reflex.fire_probability`, 1 or 0 for the threshold
reflex, for which mu stays the reflex's or the behaviour's).  The coin, once thrown, is part of the history (logged as
``fired``): the response's later packets keep their mu.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import List, Optional, Sequence

import numpy as np

from irobot.actions import BACKWARD, STOP, TURN_LEFT, TURN_RIGHT, wheel_commands

__all__ = ["ReflexDef", "Reflex", "RandomReflex", "ReflexError", "SOURCES", "KINDS", "make_reflex",
           "fire_probability"]

#: where the watched predictions come from: the arm's real GVFs (``real``), its first frozen adviser (``adviser``),
#: the bank's combination (``bank``), or -- in simulation only, the control that bounds every arm from above -- the
#: true return of the watched question, computed by the simulator (``oracle``: :mod:`transfer.control.episode`)
SOURCES = ("real", "adviser", "bank", "oracle")
#: what makes it fire: the watched prediction above the threshold, or a coin (the control for firing itself)
KINDS = ("threshold", "random")


class ReflexError(ValueError):
    """A reflex setting is wrong; the message names the key."""


@dataclass
class ReflexDef:
    """A reflex: which predictions it watches, its threshold, its fixed response (``name: none``: no reflex)."""

    name: str = "none"
    # GVFs watched, by their question's name and timescale (``<question>_<steps>``, e.g. bump_left_fwd_33); the
    # reflex fires on the largest of them
    predictions: List[str] = field(default_factory=list)
    threshold: float = 0.5
    # real: the arm's real GVFs (the ones learning on this robot); adviser: adv0_<gvf>; bank: bank_<gvf>, the bank
    # arms' online combination of their frozen advisers (adviser=bank | safe); oracle: the true return of the real
    # GVF's question from this state, by the simulator driving forward and coming back (simulation only)
    source: str = "real"
    stop_s: float = 0.0
    backup_s: float = 0.3
    backup_mm_s: float = -150.0
    turn_s: float = 0.45
    turn_mm_s: float = 150.0
    horizon_s: float = 0.5  # "what followed": a bump within this long after a firing (factual and counterfactual)
    kind: str = "threshold"  # threshold: fires when the watched prediction > threshold; random: a coin when idle
    # kind random: firings per minute; null: the rate of the reference cell on the same seed (match_*)
    rate_per_min: Optional[float] = None
    match_sweep: Optional[str] = None  # kind random: the sweep holding the reference cell's runs
    match_arm: str = "frozen"  # ... the reference cell: its arm (tag arm),
    match_source: str = "adviser"  # ... what its reflex read (tag reflex_source),
    match_threshold: Optional[float] = None  # ... its threshold (tag reflex_threshold; null: its only one)

    @property
    def enabled(self) -> bool:
        return self.name != "none"

    def check(self, period_s: float, max_speed: float = 500.0) -> None:
        where = f"reflex ({self.name})"
        if not self.enabled:
            return
        if not self.predictions or not all(isinstance(p, str) and p for p in self.predictions):
            raise ReflexError(f"{where}: predictions: expected the names of the GVFs it watches "
                              f"(<question>_<steps>), got {self.predictions!r}")
        if self.source not in SOURCES:
            raise ReflexError(f"{where}: source: expected one of {list(SOURCES)}, got {self.source!r}")
        if self.kind not in KINDS:
            raise ReflexError(f"{where}: kind: expected one of {list(KINDS)}, got {self.kind!r}")
        if self.kind == "random":
            if self.rate_per_min is None and not self.match_sweep:
                raise ReflexError(f"{where}: rate_per_min: a random reflex needs its firing rate (firings per "
                                  f"minute), or match_sweep: the sweep of the reference cell whose rate it matches")
            if self.rate_per_min is not None and not (math.isfinite(self.rate_per_min) and self.rate_per_min >= 0):
                raise ReflexError(f"{where}: rate_per_min: expected a number >= 0, got {self.rate_per_min!r}")
            if self.stop_s <= 0 and self.backup_s <= 0:
                raise ReflexError(f"{where}: backup_s: a random reflex's response must begin with a stop or a "
                                  f"back-off (whose probability under the behaviour is 0 or 1: mu stays exact)")
        for key, ok, want in (("threshold", np.isfinite(self.threshold), "a finite number"),
                              ("stop_s", self.stop_s >= 0, ">= 0"), ("backup_s", self.backup_s >= 0, ">= 0"),
                              ("turn_s", self.turn_s >= period_s, f">= one packet ({period_s} s)"),
                              ("backup_mm_s", -max_speed <= self.backup_mm_s < 0, f"in [-{max_speed}, 0)"),
                              ("turn_mm_s", 0 < self.turn_mm_s <= max_speed, f"in (0, {max_speed}]"),
                              ("horizon_s", self.horizon_s >= period_s, f">= one packet ({period_s} s)")):
            if not ok:
                raise ReflexError(f"{where}: {key}: expected {want}, got {getattr(self, key)!r}")

    def watched(self) -> list[str]:
        """The topology GVF names it reads (``adv0_`` prefixed for ``source: adviser``, ``bank_`` for ``bank``)."""
        prefix = {"adviser": "adv0_", "bank": "bank_"}.get(self.source, "")
        return [f"{prefix}{p}" for p in self.predictions]


class Reflex:
    """The state machine of a :class:`ReflexDef`, one :meth:`step` per packet.

    ``rng`` draws the turn direction (its own stream: the behaviour's is untouched by a firing)."""

    def __init__(self, rdef: ReflexDef, period_s: float, rng: np.random.Generator, forward_mm_s: float = 200.0):
        rdef.check(period_s)
        if rdef.kind != "threshold" and type(self) is Reflex:
            raise ReflexError(f"reflex ({rdef.name}): kind: {rdef.kind!r} is not the threshold rule of Reflex; make "
                              f"the reflex with transfer.control.reflex.make_reflex (kind random: RandomReflex)")
        self.rdef, self.rng = rdef, rng
        self.threshold = float(rdef.threshold)
        self.commands = wheel_commands(forward_mm_s, rdef.backup_mm_s, rdef.turn_mm_s)
        n_stop = int(round(rdef.stop_s / period_s))
        n_back = int(round(rdef.backup_s / period_s))
        self.n_turn = max(1, int(round(rdef.turn_s / period_s)))
        self._plan = [STOP] * n_stop + [BACKWARD] * n_back  # the forced part before the turn
        self.horizon = max(1, int(round(rdef.horizon_s / period_s)))
        self._k = -1  # packets into the response (-1: idle)
        self._turn = TURN_LEFT
        if rdef.source == "oracle":  # the true return is no function of the logged packets: firings come from the log
            self.replayable = False

    @property
    def idle(self) -> bool:
        return self._k < 0

    @property
    def length(self) -> int:
        """Packets of one response."""
        return len(self._plan) + self.n_turn

    #: whether an offline replay can re-derive each firing from the predictions (a random reflex's coin it cannot)
    replayable = True

    def fires(self, value: float) -> bool:
        """The firing rule on the watched prediction (the largest of them): value > threshold."""
        return bool(value > self.threshold)

    def fire_probability(self, value: float) -> float:
        """The probability that it fires at an idle packet, given the history: 1 or 0 (the threshold rule)."""
        return 1.0 if self.fires(value) else 0.0

    @property
    def first_action(self) -> Optional[int]:
        """The response's first action when it is forced (a stop or a back-off); None when it is the turn's coin."""
        return self._plan[0] if self._plan else None

    def step(self, value: float) -> Optional[tuple[int, float, bool]]:
        """The reflex's ``(action, mu, fired)`` for the next transition, given the watched prediction ``value`` at
        this packet; None when it is idle and does not fire (the behaviour acts)."""
        fired = False
        if self._k < 0:
            if not self.fires(value):
                return None
            self._k, fired = 0, True
        k = self._k
        if k < len(self._plan):
            action, mu = self._plan[k], 1.0
        elif k == len(self._plan):
            self._turn = TURN_LEFT if self.rng.random() < 0.5 else TURN_RIGHT
            action, mu = self._turn, 0.5
        else:
            action, mu = self._turn, 1.0
        self._k = k + 1 if k + 1 < self.length else -1
        return action, mu, fired

    def wheels(self, action: int) -> tuple[float, float]:
        left, right = self.commands[action]
        return float(left), float(right)

    def reset(self) -> None:
        self._k = -1


class RandomReflex(Reflex):
    """The random reflex: when idle it fires w.p. ``q`` at every packet (its own coin, drawn from ``rng``), whatever
    the prediction; then the same response as :class:`Reflex`."""

    replayable = False

    def __init__(self, rdef: ReflexDef, period_s: float, rng: np.random.Generator, forward_mm_s: float = 200.0,
                 q: float | None = None):
        super().__init__(rdef, period_s, rng, forward_mm_s)
        if q is None:
            if rdef.rate_per_min is None:
                raise ReflexError(f"reflex ({rdef.name}): rate_per_min: not resolved (match_sweep "
                                  f"{rdef.match_sweep!r} is read by the experiment, before the reflex is made)")
            q = fire_probability(rdef.rate_per_min, period_s, self.length)
        if not 0.0 <= q <= 1.0:
            raise ReflexError(f"reflex ({rdef.name}): the firing probability per idle packet must be in [0, 1], got {q}")
        self.q = float(q)

    def fires(self, value: float) -> bool:
        return bool(self.rng.random() < self.q)

    def fire_probability(self, value: float) -> float:
        return self.q


def fire_probability(rate_per_min: float, period_s: float, length: int) -> float:
    r"""The per-idle-packet firing probability q of a random reflex that fires ``rate_per_min`` times a minute on
    average.  A minute holds N = 60 / period packets; the coin is thrown at every idle packet, the firing one
    included (it is the response's first packet), so r responses of L packets leave N - r (L - 1) packets with a
    throw, and

        q (N - r (L - 1)) = r,   q = r / (N - r (L - 1)).

    Equivalently, a cycle is (1 - q) / q idle packets without a firing, then the L packets of the response: its mean
    1 / q - 1 + L = N / r packets.  A rate needing q > 1 (r L > N: the responses alone fill the minute) is refused."""
    n = 60.0 / period_s
    if not (math.isfinite(rate_per_min) and rate_per_min >= 0):
        raise ReflexError(f"reflex: rate_per_min: expected a number >= 0 (firings per minute), got {rate_per_min!r}")
    if rate_per_min == 0:
        return 0.0
    throws = n - rate_per_min * (length - 1)
    if throws < rate_per_min:
        raise ReflexError(f"reflex: rate_per_min={rate_per_min:g}: at {length} packets a response, a minute "
                          f"({n:.0f} packets) holds at most {n / length:.1f} firings")
    return float(rate_per_min / throws)


def make_reflex(rdef: ReflexDef, period_s: float, rng: np.random.Generator, forward_mm_s: float = 200.0,
                rate_per_min: float | None = None) -> Reflex | None:
    """The reflex of ``rdef`` (None for ``name: none``); a random one at ``rate_per_min`` (default: its own)."""
    if not rdef.enabled:
        return None
    if rdef.kind == "random":
        if rate_per_min is not None:
            rdef = replace(rdef, rate_per_min=float(rate_per_min))
        return RandomReflex(rdef, period_s, rng, forward_mm_s)
    return Reflex(rdef, period_s, rng, forward_mm_s)


def reflex_values(y: np.ndarray, idx: Sequence[int]) -> float:
    """The watched prediction: the largest of the watched GVFs' predictions at this packet."""
    return float(max(y[i] for i in idx)) if len(idx) else float("nan")
