"""Behaviours: what the robot is told to do, as requested wheel velocities (left, right) in mm/s per packet.

* ``spin_random_speed`` -- the paper's protocol (Section IV.A): spin in place counter-clockwise (``direction``),
  a new random wheel speed from ``speed_range`` every ``period_s``, for ``duration_s`` (20 minutes).
* ``spin_constant`` -- the protocol of the real Roomba light-bump logs: stand still ``still_s``, then spin with
  left ``left_mm_s`` and right ``right_mm_s`` (+50 / -50: clockwise).
* ``wander`` -- drive forward, turn by random amounts, back off from a bump (or a cliff bit) and turn away: a
  stochastic policy over the discrete actions of :mod:`gvf.policies` whose probabilities are known, so every
  packet logs the ``action`` taken and ``mu``, the probability it was drawn with (for off-policy learning).

Open-loop behaviours give the whole command schedule up front (:meth:`Behaviour.schedule`), so the stepping loop
only touches the motors when the command changes; they log no action.  Closed-loop ones (``needs_feedback``) are
asked every packet: ``action, mu = behaviour.act(k, obs)``, then ``behaviour.wheels(action)`` is the command.
The same two calls drive the behaviour from outside (a live loop, or :meth:`sim.simulation.Simulation.step`).

Overriding (a reflex): the loop owner composes.  At a packet where the reflex acts, the loop sends the reflex's
action, logs the reflex's mu, and calls ``behaviour.interrupt()`` instead of ``act``; the behaviour then starts
again from ``forward``.
"""
from __future__ import annotations

import math

import numpy as np

from irobot.actions import ACTIONS, BACKWARD, FORWARD, TURN_LEFT, TURN_RIGHT, wheel_commands
from sim.config import BEHAVIOUR_CONFIGS, ConfigError, SpinConstantConfig, SpinRandomSpeedConfig, WanderConfig

__all__ = ["Behaviour", "SpinRandomSpeed", "SpinConstant", "Wander", "make_behaviour", "BEHAVIOURS",
           "action_metadata"]


class Behaviour:
    """Open loop: :meth:`schedule`.  Closed loop (``needs_feedback``): :meth:`act` draws a discrete action
    (:data:`gvf.policies.ACTIONS`) each packet and says with which probability; :meth:`wheels` is its wheel
    command; :meth:`interrupt` tells it that someone else acted."""

    needs_feedback = False
    commands: np.ndarray | None = None  # closed loop: (len(ACTIONS), 2) wheel command of each action, mm/s

    def __init__(self, cfg, rng: np.random.Generator, period_s: float, max_speed: float):
        self.cfg, self.rng, self.period, self.max_speed = cfg, rng, period_s, max_speed

    def schedule(self, n: int) -> np.ndarray:
        """(n, 2) requested (left, right) wheel velocities, mm/s, for packets 0..n-1 (open loop)."""
        raise NotImplementedError

    def act(self, k: int, obs: dict) -> tuple[int, float]:
        """Closed loop: (action code, mu) for packet ``k`` given the last packet's observations (a log row as a
        dict; {} before the first packet).  mu is the probability with which the action was drawn (1: forced)."""
        raise NotImplementedError

    def wheels(self, action: int) -> tuple[float, float]:
        """The (left, right) wheel command of ``action``, mm/s, at this behaviour's speeds."""
        left, right = self.commands[action]
        return float(left), float(right)

    def interrupt(self) -> None:
        """A controller that overrides the behaviour (a reflex) chose this packet's action: the behaviour abandons
        what it was doing.  No-op for open-loop behaviours."""

    def _check_speed(self, v: float, key: str) -> None:
        if abs(v) > self.max_speed:
            raise ConfigError(f"behaviour.{key}: {v} mm/s exceeds the robot's {self.max_speed} mm/s")


class SpinRandomSpeed(Behaviour):
    def __init__(self, cfg: SpinRandomSpeedConfig, rng, period_s, max_speed):
        super().__init__(cfg, rng, period_s, max_speed)
        lo, hi = cfg.speed_range
        if not 0 <= lo <= hi:
            raise ConfigError(f"behaviour.speed_range: expected [low, high] with 0 <= low <= high, got {cfg.speed_range}")
        self._check_speed(hi, "speed_range")
        if cfg.direction not in ("ccw", "cw"):
            raise ConfigError(f"behaviour.direction: expected 'ccw' or 'cw', got {cfg.direction!r}")
        if cfg.period_s <= 0:
            raise ConfigError(f"behaviour.period_s: must be > 0, got {cfg.period_s}")

    def schedule(self, n: int) -> np.ndarray:
        per = max(1, int(round(self.cfg.period_s / self.period)))
        segments = -(-n // per)
        speeds = np.rint(self.rng.uniform(*self.cfg.speed_range, size=segments))
        v = np.repeat(speeds, per)[:n]
        sign = 1.0 if self.cfg.direction == "ccw" else -1.0  # ccw: right wheel forward, left backward
        return np.stack([-sign * v, sign * v], axis=1)


class SpinConstant(Behaviour):
    def __init__(self, cfg: SpinConstantConfig, rng, period_s, max_speed):
        super().__init__(cfg, rng, period_s, max_speed)
        self._check_speed(cfg.left_mm_s, "left_mm_s")
        self._check_speed(cfg.right_mm_s, "right_mm_s")

    def schedule(self, n: int) -> np.ndarray:
        out = np.zeros((n, 2))
        k0 = int(round(self.cfg.still_s / self.period))
        out[k0:] = (self.cfg.left_mm_s, self.cfg.right_mm_s)
        return out


class Wander(Behaviour):
    """Drive forward, turn by random amounts, back off from a bump: a Markov policy in (the last packet's bumps and
    cliff bits, an internal mode), with known action probabilities mu.

    Each packet one action is drawn (``rng``: the simulator's behaviour stream) with these probabilities:

    * mode ``forward``: on a hit (a bumper, or a cliff bit with ``react_to_cliff``) start a back-off, else
      forward w.p. 1 - p_turn, turn_left / turn_right w.p. p_turn / 2 each (that starts a turn);
    * mode ``backup``: backward, forced (mu = 1), n_b = round(backup_s / period) packets; then the first packet of
      the turn away from the hit side: forced (mu = 1) after a one-sided hit (left hit: turn_right), left or right
      w.p. 1/2 each after both bumpers;
    * mode ``turn``: the first round(turn_away_s / period) packets of a turn away are forced (mu = 1); after that,
      and in every random turn: keep turning w.p. 1 - p_end_turn, else forward (mode ``forward`` again), so a turn
      lasts a geometric number of packets, mean 1 / p_end_turn.

    Hits are acted on in mode ``forward`` only (a turn in place frees the bumper or ends in forward, which then
    backs off).  mu is the probability of the action drawn given the mode and the observations; forced actions
    have mu = 1.  :meth:`interrupt` is the hook for a controller that takes over (a reflex): it logs its own action
    and mu for the packets it acts, and the behaviour starts again from ``forward`` at its next :meth:`act`.
    """

    needs_feedback = True

    def __init__(self, cfg: WanderConfig, rng, period_s, max_speed):
        super().__init__(cfg, rng, period_s, max_speed)
        for key in ("forward_mm_s", "backup_mm_s", "turn_mm_s"):
            self._check_speed(getattr(cfg, key), key)
        for key, v, ok, want in (("forward_mm_s", cfg.forward_mm_s, cfg.forward_mm_s > 0, "> 0"),
                                 ("backup_mm_s", cfg.backup_mm_s, cfg.backup_mm_s < 0, "< 0 (backward)"),
                                 ("turn_mm_s", cfg.turn_mm_s, cfg.turn_mm_s > 0, "> 0"),
                                 ("backup_s", cfg.backup_s, cfg.backup_s > 0, "> 0"),
                                 ("turn_away_s", cfg.turn_away_s, cfg.turn_away_s >= 0, ">= 0"),
                                 ("p_turn", cfg.p_turn, 0.0 <= cfg.p_turn <= 1.0, "in [0, 1]"),
                                 ("p_end_turn", cfg.p_end_turn, 0.0 < cfg.p_end_turn <= 1.0, "in (0, 1]")):
            if not (ok and math.isfinite(v)):
                raise ConfigError(f"behaviour.{key}: expected {want}, got {v}")
        self.commands = wheel_commands(cfg.forward_mm_s, cfg.backup_mm_s, cfg.turn_mm_s)
        self.backup_packets = max(1, int(round(cfg.backup_s / period_s)))
        self.away_packets = int(round(cfg.turn_away_s / period_s))
        self.interrupt()

    def interrupt(self) -> None:
        """Someone else acts at this packet (a reflex): forget the manoeuvre, start from ``forward`` next time."""
        self._mode = "forward"
        self._forced = 0  # packets of the current back-off / turn away still forced
        self._turn = TURN_LEFT
        self._hit = (False, False)

    def _hits(self, obs: dict) -> tuple[bool, bool]:
        c = self.cfg
        left = bool(obs.get("bump_left", False)) or (c.react_to_cliff and bool(
            obs.get("cliff_left", False) or obs.get("cliff_front_left", False)))
        right = bool(obs.get("bump_right", False)) or (c.react_to_cliff and bool(
            obs.get("cliff_right", False) or obs.get("cliff_front_right", False)))
        return left, right

    def act(self, k: int, obs: dict) -> tuple[int, float]:
        c = self.cfg
        if self._mode == "forward":
            hit = self._hits(obs)
            if hit[0] or hit[1]:
                self._mode, self._forced, self._hit = "backup", self.backup_packets, hit
        if self._mode == "backup":
            if self._forced > 0:
                self._forced -= 1
                return BACKWARD, 1.0
            left, right = self._hit  # the back-off is over: turn away from the side that was hit
            if left != right:
                action, mu = (TURN_RIGHT if left else TURN_LEFT), 1.0
            else:
                action, mu = (TURN_LEFT if self.rng.random() < 0.5 else TURN_RIGHT), 0.5
            self._mode, self._turn, self._forced = "turn", action, max(0, self.away_packets - 1)
            return action, mu
        if self._mode == "turn":
            if self._forced > 0:
                self._forced -= 1
                return self._turn, 1.0
            if self.rng.random() < c.p_end_turn:
                self._mode = "forward"
                return FORWARD, c.p_end_turn
            return self._turn, 1.0 - c.p_end_turn
        u = self.rng.random()  # forward, no hit
        if u < c.p_turn:
            self._mode, self._forced = "turn", 0
            self._turn = TURN_LEFT if u < c.p_turn / 2 else TURN_RIGHT
            return self._turn, c.p_turn / 2
        return FORWARD, 1.0 - c.p_turn


BEHAVIOURS = {"spin_random_speed": SpinRandomSpeed, "spin_constant": SpinConstant, "wander": Wander}
assert set(BEHAVIOURS) == set(BEHAVIOUR_CONFIGS)


def make_behaviour(cfg, rng: np.random.Generator, period_s: float, max_speed: float) -> Behaviour:
    if cfg.name not in BEHAVIOURS:
        raise ConfigError(f"behaviour.name: unknown behaviour {cfg.name!r} (known: {sorted(BEHAVIOURS)})")
    return BEHAVIOURS[cfg.name](cfg, rng, period_s, max_speed)


def action_metadata(cfg) -> dict:
    """Log metadata of a behaviour that logs actions: the action names by code and each action's (left, right)
    wheel command; {} for a behaviour that logs none."""
    cls = BEHAVIOURS.get(cfg.name)
    if cls is None or not cls.needs_feedback:
        return {}
    table = wheel_commands(cfg.forward_mm_s, cfg.backup_mm_s, cfg.turn_mm_s)
    return {"actions": list(ACTIONS), "action_wheels_mm_s": {a: table[i].tolist() for i, a in enumerate(ACTIONS)}}
