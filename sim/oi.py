"""Odometry and drive packets as the robot's firmware reports them.

* Encoder counts (Create 2, packets 43/44) count *wheel* rotation; with slip the wheel turns more than the ground
  moves, so the counts over-read the travel.  The log table stores them unwrapped (int64).
* Distance and angle (packets 19/20) are "since the previous packet", integer mm and degrees, computed by the robot
  from its wheel travel with its *nominal* wheel separation.  The firmware keeps the fractional remainder, so the
  packets sum to the rounded total (a 15 ms packet of a slow spin is mostly 0 with an occasional 1 degree).
* Requested velocity / radius (packets 39/40) follow from the requested wheel velocities (41/42) as the Drive
  command's special cases define them: straight = 32767, spin counter-clockwise = 1, clockwise = -1.
"""
from __future__ import annotations

import math

import numpy as np

from sim.config import DomainConfig, RobotConfig

__all__ = ["Odometry", "requested_drive", "STRAIGHT", "SPIN_CCW", "SPIN_CW"]

STRAIGHT, SPIN_CCW, SPIN_CW = 32767, 1, -1
_MAX_RADIUS = 2000  # mm, the Drive command's range


class Odometry:
    """Wheel joint angles -> encoder counts, distance/angle packets and wheel speeds, block by block."""

    def __init__(self, robot: RobotConfig, domain: DomainConfig, q0):
        self.r_mm = robot.wheels.radius * 1000.0
        self.b_mm = robot.wheels.separation * 1000.0
        self.slip = np.asarray([domain.wheels.slip_left, domain.wheels.slip_right])
        self.encoder = robot.encoder
        self.mm_per_count = (2 * math.pi * self.r_mm / robot.encoder.counts_per_rev) if robot.encoder else None
        self.q0 = np.asarray(q0, dtype=np.float64)
        self._dist = 0.0
        self._angle = 0.0

    def process(self, q: np.ndarray, qd: np.ndarray) -> dict:
        """``q``, ``qd``: (T, 2) joint angle (rad) and rate (rad/s) of the (left, right) wheel."""
        travel = (q - self.q0) * self.r_mm / (1.0 - self.slip)  # mm, as the encoders see it
        out = {"wheel_speed": qd * self.r_mm / (1.0 - self.slip)}
        if self.encoder is not None:
            counts = np.rint(travel / self.mm_per_count).astype(np.int64)
            out["encoder_counts"] = counts
            travel = counts * self.mm_per_count
        cum_d = np.rint(travel.mean(axis=1))
        cum_a = np.rint(np.degrees((travel[:, 1] - travel[:, 0]) / self.b_mm))
        # np.diff of [last, cum...], written out: the same subtractions, without its overhead on one-packet blocks
        out["distance"] = (cum_d - np.concatenate([[self._dist], cum_d[:-1]])).astype(np.int64)
        out["angle"] = (cum_a - np.concatenate([[self._angle], cum_a[:-1]])).astype(np.int64)
        if len(q):
            self._dist, self._angle = cum_d[-1], cum_a[-1]
        return out


def requested_drive(left: np.ndarray, right: np.ndarray, separation_m: float) -> dict:
    """Packets 39-42 from requested wheel velocities (mm/s)."""
    left = np.rint(np.asarray(left, dtype=np.float64))
    right = np.rint(np.asarray(right, dtype=np.float64))
    vel = np.rint((left + right) / 2)
    diff = right - left
    with np.errstate(divide="ignore", invalid="ignore"):
        radius = np.rint(separation_m * 1000.0 / 2 * (left + right) / diff)
    radius = np.where(np.isfinite(radius), radius, STRAIGHT)  # NaN and +-inf (no turn): straight
    radius = np.minimum(np.maximum(radius, -_MAX_RADIUS), _MAX_RADIUS)
    radius = np.where(diff == 0, STRAIGHT, radius)
    radius = np.where((left == -right) & (diff > 0), SPIN_CCW, radius)
    radius = np.where((left == -right) & (diff < 0), SPIN_CW, radius)
    return {"requested_velocity": vel.astype(np.int64), "requested_radius": radius.astype(np.int64),
            "requested_right_velocity": right.astype(np.int64), "requested_left_velocity": left.astype(np.int64)}
