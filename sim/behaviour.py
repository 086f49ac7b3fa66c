"""Behaviours: what the robot is told to do, as requested wheel velocities (left, right) in mm/s per packet.

* ``spin_random_speed`` -- the paper's protocol (Section IV.A): spin in place counter-clockwise (``direction``),
  a new random wheel speed from ``speed_range`` every ``period_s``, for ``duration_s`` (20 minutes).
* ``spin_constant`` -- the protocol of the real Roomba light-bump logs: stand still ``still_s``, then spin with
  left ``left_mm_s`` and right ``right_mm_s`` (+50 / -50: clockwise).
* ``wander`` -- drive forward; on a bump (or a cliff bit) back up, turn away for a random time, go on.

Open-loop behaviours give the whole command schedule up front (:meth:`Behaviour.schedule`), so the stepping loop
only touches the motors when the command changes; closed-loop ones (``needs_feedback``) are asked every packet.
"""
from __future__ import annotations

import numpy as np

from .config import BEHAVIOUR_CONFIGS, ConfigError, SpinConstantConfig, SpinRandomSpeedConfig, WanderConfig

__all__ = ["Behaviour", "SpinRandomSpeed", "SpinConstant", "Wander", "make_behaviour", "BEHAVIOURS"]


class Behaviour:
    needs_feedback = False

    def __init__(self, cfg, rng: np.random.Generator, period_s: float, max_speed: float):
        self.cfg, self.rng, self.period, self.max_speed = cfg, rng, period_s, max_speed

    def schedule(self, n: int) -> np.ndarray:
        """(n, 2) requested (left, right) wheel velocities, mm/s, for packets 0..n-1 (open loop)."""
        raise NotImplementedError

    def command(self, k: int, obs: dict) -> tuple[float, float]:
        """Closed loop: the command for packet ``k`` given the last packet's observations."""
        raise NotImplementedError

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
    needs_feedback = True

    def __init__(self, cfg: WanderConfig, rng, period_s, max_speed):
        super().__init__(cfg, rng, period_s, max_speed)
        for key in ("forward_mm_s", "backup_mm_s", "turn_mm_s"):
            self._check_speed(getattr(cfg, key), key)
        self._mode, self._until, self._turn_sign = "forward", 0, 1.0

    def command(self, k: int, obs: dict) -> tuple[float, float]:
        c = self.cfg
        hit_left = obs.get("bump_left", False) or (c.react_to_cliff and (obs.get("cliff_left", False)
                                                                          or obs.get("cliff_front_left", False)))
        hit_right = obs.get("bump_right", False) or (c.react_to_cliff and (obs.get("cliff_right", False)
                                                                            or obs.get("cliff_front_right", False)))
        if self._mode == "forward" and (hit_left or hit_right):
            self._mode, self._until = "backup", k + int(round(c.backup_s / self.period))
            # turn away from the side that was hit (both: either way)
            self._turn_sign = -1.0 if (hit_left and not hit_right) else 1.0 if hit_right and not hit_left \
                else float(self.rng.choice([-1.0, 1.0]))
        if self._mode == "backup" and k >= self._until:
            self._mode = "turn"
            self._until = k + int(round(self.rng.uniform(*c.turn_s) / self.period))
        if self._mode == "turn" and k >= self._until:
            self._mode = "forward"
        if self._mode == "backup":
            return c.backup_mm_s, c.backup_mm_s
        if self._mode == "turn":  # +1: counter-clockwise (away from an obstacle on the right)
            return -self._turn_sign * c.turn_mm_s, self._turn_sign * c.turn_mm_s
        return c.forward_mm_s, c.forward_mm_s


BEHAVIOURS = {"spin_random_speed": SpinRandomSpeed, "spin_constant": SpinConstant, "wander": Wander}
assert set(BEHAVIOURS) == set(BEHAVIOUR_CONFIGS)


def make_behaviour(cfg, rng: np.random.Generator, period_s: float, max_speed: float) -> Behaviour:
    if cfg.name not in BEHAVIOURS:
        raise ConfigError(f"behaviour.name: unknown behaviour {cfg.name!r} (known: {sorted(BEHAVIOURS)})")
    return BEHAVIOURS[cfg.name](cfg, rng, period_s, max_speed)
