"""The robot body in one PyBullet client: load the URDF, set up collisions and friction, drive the wheels.

Collisions.  Every robot link is in its own collision group with an *empty* mask, and the pairs that should touch
are enabled one by one (wheels and caster with the floor, the body with the floor, walls and objects).  An empty mask
also takes the robot out of every ``rayTestBatch``: its sensors' rays start inside its body, and testing them
against the body itself would both be wrong and cost most of the ray time.

Wheels.  Velocity-controlled continuous joints.  The motor controller makes the wheel turn at
``speed_gain * requested``; of that wheel travel only ``1 - slip`` reaches the ground.  The joint is the
ground-rolling wheel, so its target is ``speed_gain * (1 - slip) * v / r``; :mod:`sim.oi` divides the slip back out
for the encoders.  ``velocity_lag_s`` makes the target follow a new command with a first-order lag.
"""
from __future__ import annotations

import math

import numpy as np
import pybullet as p

from sim.arena import ArenaBodies
from sim.config import ASSETS_DIR, ConfigError, DomainConfig, RobotConfig

__all__ = ["Robot", "GROUP_ROBOT"]

GROUP_ROBOT = 1 << 2


class Robot:
    def __init__(self, cfg: RobotConfig, domain: DomainConfig, cid: int, bodies: ArenaBodies, start,
                 period_s: float):
        self.cfg, self.cid = cfg, cid
        x, y, yaw = start
        self.uid = p.loadURDF(str(ASSETS_DIR / cfg.urdf), [x, y, 0.0], p.getQuaternionFromEuler([0, 0, yaw]),
                              flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=cid)
        joints = {p.getJointInfo(self.uid, j, physicsClientId=cid)[1].decode(): j
                  for j in range(p.getNumJoints(self.uid, physicsClientId=cid))}
        links = {p.getJointInfo(self.uid, j, physicsClientId=cid)[12].decode(): j for j in joints.values()}
        try:
            self.wheels = [joints["left_wheel_joint"], joints["right_wheel_joint"]]
            self.caster = links["caster"]
        except KeyError as exc:
            raise ConfigError(f"robot.urdf: {cfg.urdf} has no {exc}; regenerate it with `python -m sim.urdf`") from exc
        self._check_geometry()
        self.com_offset = np.asarray(p.getDynamicsInfo(self.uid, -1, physicsClientId=cid)[3])
        all_links = [-1] + list(joints.values())
        for link in all_links:
            p.setCollisionFilterGroupMask(self.uid, link, GROUP_ROBOT, 0, physicsClientId=cid)
            p.setCollisionFilterPair(self.uid, bodies.floor_uid, link, -1, 1, physicsClientId=cid)
        for ob in bodies.obstacle_uids:
            p.setCollisionFilterPair(self.uid, ob, -1, -1, 1, physicsClientId=cid)
        p.changeDynamics(self.uid, -1, linearDamping=0.0, angularDamping=0.0, lateralFriction=0.3,
                         physicsClientId=cid)
        for j in self.wheels:
            p.changeDynamics(self.uid, j, lateralFriction=domain.wheels.friction, spinningFriction=0.0,
                             rollingFriction=0.0, linearDamping=0.0, angularDamping=0.0, physicsClientId=cid)
        p.changeDynamics(self.uid, self.caster, lateralFriction=0.0, spinningFriction=0.0, rollingFriction=0.0,
                         physicsClientId=cid)
        w = domain.wheels
        r = cfg.wheels.radius
        # rad/s of the ground-rolling joint per mm/s requested
        self.joint_per_mm_s = np.asarray([w.speed_gain_left * (1 - w.slip_left),
                                          w.speed_gain_right * (1 - w.slip_right)]) / (1000.0 * r)
        self.forces = [cfg.wheels.max_torque] * 2
        # share of the remaining gap closed per packet
        self.lag_alpha = 1.0 if w.velocity_lag_s <= 0 else 1.0 - math.exp(-period_s / w.velocity_lag_s)
        self.effective = np.zeros(2)  # mm/s, after the lag
        self.set_wheels_now(0.0, 0.0)

    def _check_geometry(self) -> None:
        """The URDF must be the one the config generates (wheel positions are the cheapest tell)."""
        yl = p.getJointInfo(self.uid, self.wheels[0], physicsClientId=self.cid)[14][1]
        yr = p.getJointInfo(self.uid, self.wheels[1], physicsClientId=self.cid)[14][1]
        sep = yl - yr
        if abs(sep - self.cfg.wheels.separation) > 1e-6:
            raise ConfigError(f"robot.wheels.separation: config says {self.cfg.wheels.separation} m but "
                              f"{self.cfg.urdf} has {sep:.6g} m; regenerate the URDF with `python -m sim.urdf`")

    def set_wheels_now(self, left: float, right: float) -> None:
        """Motor targets for (left, right) mm/s, at once."""
        self.effective = np.asarray([left, right], dtype=np.float64)
        p.setJointMotorControlArray(self.uid, self.wheels, p.VELOCITY_CONTROL,
                                    targetVelocities=(self.effective * self.joint_per_mm_s).tolist(),
                                    forces=self.forces, physicsClientId=self.cid)

    def approach(self, target: np.ndarray) -> bool:
        """One packet of the first-order lag towards ``target`` (mm/s); True while still moving."""
        step = (target - self.effective) * self.lag_alpha
        self.set_wheels_now(*(self.effective + step))
        return bool(np.any(np.abs(target - self.effective) > 0.01))

    def pose(self) -> tuple[np.ndarray, float]:
        """Robot-frame origin (x, y, z) in the world and yaw (rad)."""
        pos, q = p.getBasePositionAndOrientation(self.uid, physicsClientId=self.cid)
        rot = np.asarray(p.getMatrixFromQuaternion(q)).reshape(3, 3)
        return np.asarray(pos) - rot @ self.com_offset, math.atan2(rot[1, 0], rot[0, 0])

    def joint_angles(self) -> np.ndarray:
        js = p.getJointStates(self.uid, self.wheels, physicsClientId=self.cid)
        return np.asarray([js[0][0], js[1][0]])
