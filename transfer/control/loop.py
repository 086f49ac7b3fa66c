r"""The one closed loop of prediction-driven control, packet by packet: used by the simulated episode
(:mod:`.episode`) and by the live session (``transfer.live``), and replayed offline (:meth:`ControlLoop.replay`).

Per packet k (a mapping column -> value: a simulator row, or a frame decoded from the robot's stream), whose
``action`` and ``mu`` are those of the transition k-1 -> k (the log convention of ``irobot.logs.schema``):

1. the learning row: the feature signals, the questions' cumulants c_k and the importance-sampling ratios
   rho_k = pi(A_{k-1} | S_{k-1}) / mu(A_{k-1} | S_{k-1}) (:class:`transfer.sim2real.QuestionRow`, no pandas);
2. the topology learns on the transition k-1 -> k and predicts y_k (``OnlineRun.step``);
3. the reflex, on the watched prediction v_k = max_i y_k[i]: it fires when idle and v_k > tau, and while it acts it
   chooses the action (its own mu); else the behaviour does, ``(a, mu) = behaviour.act(k + 1, packet)``.

The decision is the action of the transition k -> k+1: the caller sends its wheel command and, in the next packet,
logs it as that packet's ``action`` and ``mu``.  While the reflex acts the behaviour is told so
(``behaviour.interrupt()``), and it starts again from ``forward`` when the reflex ends.

The loop keeps one record per packet in preallocated arrays (:class:`ControlRecord`): the decision (action, mu, who
chose it, fired), the watched prediction and every GVF's prediction.
"""
from __future__ import annotations

import copy
import time
from dataclasses import dataclass, field
from typing import Mapping, Optional, Sequence

import numpy as np

from transfer.control.reflex import Reflex, reflex_values
from transfer.sim2real.questions import QuestionRow, question_column
from transfer.sim2real.rollouts import check_forward_onset

__all__ = ["ControlLoop", "ControlRecord", "Decision", "BY_BEHAVIOUR", "BY_REFLEX", "ReplayMismatch"]

BY_BEHAVIOUR, BY_REFLEX = 0, 1


class ReplayMismatch(AssertionError):
    """An offline replay of a closed-loop log does not reproduce its predictions or firing decisions."""


@dataclass
class Decision:
    action: int  # the action of the transition k -> k+1 (a code of gvf.policies.ACTIONS)
    mu: float  # the probability it was chosen with
    by: int  # BY_BEHAVIOUR | BY_REFLEX
    fired: bool  # the reflex fired at this packet
    value: float  # the watched prediction v_k (nan without a reflex)
    left: float = 0.0  # the wheel command of the action, mm/s
    right: float = 0.0


@dataclass
class ControlRecord:
    """Per packet: the decision made on it and the predictions; arrays grow by doubling."""

    names: list
    n: int = 0
    action: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    mu: np.ndarray = field(default_factory=lambda: np.zeros(0))
    by: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int8))
    fired: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    value: np.ndarray = field(default_factory=lambda: np.zeros(0))
    Y: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))

    def reserve(self, n: int) -> None:
        if n <= len(self.action):
            return
        m = max(n, 2 * len(self.action), 256)
        for key in ("action", "mu", "by", "fired", "value"):
            old = getattr(self, key)
            new = np.zeros(m, dtype=old.dtype)
            new[:self.n] = old[:self.n]
            setattr(self, key, new)
        Y = np.zeros((m, len(self.names)))
        if self.n:
            Y[:self.n] = self.Y[:self.n]
        self.Y = Y

    def add(self, y: np.ndarray, d: Decision) -> None:
        k = self.n
        if k >= len(self.action):
            self.reserve(k + 1)
        self.action[k], self.mu[k], self.by[k], self.fired[k], self.value[k] = d.action, d.mu, d.by, d.fired, d.value
        self.Y[k] = y
        self.n = k + 1

    def arrays(self) -> dict:
        """The record trimmed to its packets: ``action``, ``mu``, ``by``, ``fired``, ``value``, ``Y``."""
        n = self.n
        return {"action": self.action[:n], "mu": self.mu[:n], "by": self.by[:n], "fired": self.fired[:n],
                "value": self.value[:n], "Y": self.Y[:n]}


class ControlLoop:
    """Learning, the reflex and the behaviour, one :meth:`step` per packet (see the module docstring).

    Args:
      topology, hordes: the arm's topology and its learners (weights set: frozen advisers, warm start).
      questions, features: what the learning row holds (``transfer.questions``, ``transfer.features``).
      behaviour: a closed-loop behaviour (``act``, ``wheels``, ``interrupt``; ``sim.behaviour.Wander``), or None
        for :meth:`replay` only.
      reflex: a :class:`Reflex`, or None (no reflex).
      watched: the topology GVF names the reflex reads (``ReflexDef.watched()``).
    """

    def __init__(self, topology, hordes, questions, features, behaviour=None, reflex: Optional[Reflex] = None,
                 watched: Sequence[str] = ()):
        self.topology = topology
        self.online = topology.online(hordes)
        self.row = QuestionRow(questions, features)
        self.names = list(topology.names)
        self.behaviour, self.reflex = behaviour, reflex
        missing = [w for w in watched if w not in self.names]
        if reflex is not None and (missing or not watched):
            raise ValueError(f"reflex: watches {list(watched)}, but the topology's GVFs are {self.names} "
                             f"(missing {missing}): the reflex's predictions must name GVFs of the arm "
                             f"(<question>_<steps>; source=adviser reads the frozen adviser's adv0_<...>)")
        self.watched = list(watched)
        self.idx = [self.names.index(w) for w in watched]
        # reflex.source=oracle: the value it reads is given to step() (the true return of the watched GVF's question,
        # by the simulator: transfer.control.episode); its discount is the watched GVF's
        self.oracle = reflex is not None and reflex.rdef.source == "oracle"
        self.oracle_gamma = None
        if self.oracle:
            gvf = self.topology.gvfs[self.idx[0]]
            for q in questions:  # the true return is a forward rollout's: the watched question must be one it answers
                if question_column(q) == gvf.target:
                    check_forward_onset(q, "reflex.source=oracle")
            self.oracle_gamma = gvf.gamma
        self.record = ControlRecord(self.names)
        self.k = -1
        self.learn_s = 0.0  # time in steps 1-2 (learning row, topology), and in step 3 (decision)
        self.decide_s = 0.0
        self.max_step_s = 0.0

    def warm_up(self) -> None:
        """Two steps of a copy of the learners, so that the first packets do not wait for numba's compilation."""

        online = self.topology.online(copy.deepcopy(self.online.hordes))
        zeros = {n: 0.0 for n in self.topology.used_signals()}
        zeros.update({n: 1.0 for n in zeros if n.startswith("rho/")})
        online.step(zeros)
        online.step(zeros)

    def learn(self, packet: Mapping[str, float]) -> np.ndarray:
        """Steps 1-2: the learning row of packet k and the topology's step; y_k."""
        y = self.online.step(self.row(packet))
        if not np.isfinite(y).all():
            j = int(np.flatnonzero(~np.isfinite(y))[0])
            raise FloatingPointError(f"control step {self.k + 1}: GVF '{self.names[j]}' predicts {y[j]} "
                                     f"(non-finite); lower learner.alpha")
        return y

    def decide(self, packet: Mapping[str, float], y: np.ndarray, value: Optional[float] = None) -> Decision:
        r"""Step 3: the action of the transition k -> k+1, and its probability given the history.

        At an idle packet the reflex fires w.p. q (its :meth:`~Reflex.fire_probability`: 1 or 0 for the threshold
        rule, a constant for the random reflex), so the action's probability is the mixture
        mu(a) = q [a = a_r] + (1 - q) mu_b(a), a_r the response's first action (forced: a stop or a back-off).
        For the threshold rule it is the reflex's mu when it fires, the behaviour's when not; for the random reflex,
        mu_b(a_r) when it fires is read from a copy of the behaviour (its draw does not touch the real one's stream).
        ``value``: the watched value from outside the topology (``reflex.source=oracle``), instead of max_i y_k[i]."""
        if value is None:
            value = reflex_values(y, self.idx) if self.reflex is not None else float("nan")
        q = 0.0
        if self.reflex is not None:
            q = self.reflex.fire_probability(value) if self.reflex.idle else 0.0
            r = self.reflex.step(value)
            if r is not None:
                action, mu, fired = r
                if fired and 0.0 < q < 1.0:  # a coin fired it: the behaviour might have taken a_r too
                    mu = q * mu + (1.0 - q) * self._behaviour_prob(packet, action)
                self.behaviour.interrupt()
                left, right = self.reflex.wheels(action)
                return Decision(action, mu, BY_REFLEX, fired, value, left, right)
        action, mu = self.behaviour.act(self.k + 1, packet)
        if 0.0 < q < 1.0:  # the coin did not fire: the behaviour's action, unless it is a_r (then either)
            mu = (1.0 - q) * mu + (q if action == self.reflex.first_action else 0.0)
        left, right = self.behaviour.wheels(action)
        return Decision(int(action), float(mu), BY_BEHAVIOUR, False, value, left, right)

    def _behaviour_prob(self, packet: Mapping[str, float], action: int) -> float:
        """mu_b(action | history) for the reflex's forced first action (a stop or a back-off), from a copy of the
        behaviour: the probability of what it draws when it draws ``action``, else 0 -- exact for a behaviour whose
        stop and back-off are forced or never drawn (``sim.behaviour.Wander``), checked."""
        a, mu = copy.deepcopy(self.behaviour).act(self.k + 1, packet)
        if a == action and mu != 1.0:
            raise NotImplementedError(f"random reflex: the behaviour draws its first action ({action}) at random "
                                      f"(mu {mu}): the mixture's mu needs the behaviour's whole distribution")
        return float(mu) if a == action else 0.0

    def step(self, packet: Mapping[str, float], value: Optional[float] = None) -> Decision:
        """One packet: learn, predict, decide (recorded); returns the decision for the next transition.  ``value``:
        the oracle's true return at this packet (``reflex.source=oracle``; nan while the reflex responds)."""
        if self.oracle and value is None:
            raise ValueError("reflex.source=oracle: the reflex reads the true return, which only a simulator can give "
                             "(transfer.control.episode.run_episode); a live robot or a replay has none")
        self.k += 1
        t0 = time.perf_counter()
        y = self.learn(packet)
        t1 = time.perf_counter()
        d = self.decide(packet, y, value)
        t2 = time.perf_counter()
        self.learn_s += t1 - t0
        self.decide_s += t2 - t1
        self.max_step_s = max(self.max_step_s, t2 - t0)
        self.record.add(y, d)
        return d

    # ------------------------------------------------------------------------------------------------- replay
    def replay(self, packets: Sequence[Mapping[str, float]], by: np.ndarray, fired: np.ndarray) -> np.ndarray:
        """Relearn a closed-loop log offline and check its decisions.

        ``packets``: the log's rows, with the ``action`` and ``mu`` that were logged (packet k's are those of the
        decision made on packet k-1); ``by`` and ``fired``: who decided at each packet and whether the reflex fired.
        The replay runs the reflex's firing rule on the replayed predictions: idle, it fires when the watched
        prediction exceeds the threshold, and a response lasts ``reflex.length`` packets (its length is fixed), during
        which it cannot fire and must be the one deciding.  Every packet's firing decision, and who decided during a
        response, must agree with the log.  Returns the replayed predictions (packets x GVFs); raises
        :class:`ReplayMismatch` at the first packet that differs."""
        n = len(packets)
        Y = np.zeros((n, len(self.names)))
        remaining = 0  # packets of the current response still to come
        for k, packet in enumerate(packets):
            self.k = k
            Y[k] = self.learn(packet)
            if self.reflex is None:
                continue
            value = reflex_values(Y[k], self.idx)
            if remaining > 0:
                got, remaining = False, remaining - 1
                if by[k] != BY_REFLEX:
                    raise ReplayMismatch(f"replay: packet {k}: the reflex's response (fired {self.reflex.length - 1 - remaining} "
                                         f"packets earlier) lasts {self.reflex.length} packets, but the log says the "
                                         f"behaviour decided here")
            else:  # a random reflex's coin cannot be thrown again: its firings are taken from the log
                got = self.reflex.fires(value) if self.reflex.replayable else bool(fired[k])
                if got:
                    remaining = self.reflex.length - 1
            if got != bool(fired[k]) or (got and by[k] != BY_REFLEX):
                raise ReplayMismatch(f"replay: packet {k}: the log says the reflex {'fired' if fired[k] else 'did not fire'}"
                                     f", the replay's prediction {value!r} (threshold {self.reflex.threshold}) says it "
                                     f"{'fires' if got else 'does not'}" + (" (it was responding)" if remaining and not got else ""))
        return Y
