"""One simulation (one PyBullet client): build the scene, step it, and turn what was sampled into a robot log.

The hot loop does per packet: maybe a motor command (only when the command changes, or while a velocity lag
settles), one ``stepSimulation`` (which runs ``stream_period_s / step_s`` physics sub-steps inside PyBullet), the
base pose, one ``rayTestBatch`` with every ray of every sensor, the wheel joint states and the body's contacts.
Nothing else: the sensor models, odometry and the table are computed afterwards, block by block, with numpy.
A closed-loop behaviour (``wander``) needs the sensors at once, so it runs in blocks of one packet (slower); it
draws a discrete action per packet, logged with its probability (columns ``action``, ``mu``).

Randomness: one :class:`numpy.random.SeedSequence` from ``seed`` is split into independent streams for domain
randomisation, the behaviour, sensor noise and the stream (jitter, drops); the arena layout has its own seed.
"""
from __future__ import annotations

import copy
import math
import time
from operator import itemgetter

import numpy as np
import pandas as pd
import pybullet as p
from tqdm.auto import tqdm

from irobot.actions import check_actions, check_mu
from sim import arena as arena_mod
from sim.behaviour import make_behaviour
from sim.config import ConfigError, DomainConfig, SimConfig, load
from sim.oi import Odometry, requested_drive
from sim.robot import Robot
from sim.sensors import SensorModel, SensorRig, quat_to_matrix

__all__ = ["Simulation", "randomize_domain", "CLIFF_COLUMNS", "LIGHT_BUMP_COLUMNS"]

CLIFF_COLUMNS = {"left": "cliff_left", "front_left": "cliff_front_left", "front_right": "cliff_front_right",
                 "right": "cliff_right"}
LIGHT_BUMP_COLUMNS = {n: n for n in ("left", "front_left", "center_left", "center_right", "front_right", "right")}


def randomize_domain(domain: DomainConfig, rng: np.random.Generator) -> DomainConfig:
    """A copy of ``domain`` with every ``domain.randomize`` setting drawn uniformly from its [low, high]."""
    if not domain.randomize:
        return domain
    out = copy.deepcopy(domain)
    for path in sorted(out.randomize):
        lo, hi = out.randomize[path]
        obj = out
        parts = path.split(".")
        for part in parts[:-1]:
            obj = obj[part] if isinstance(obj, dict) else getattr(obj, part)
        value = float(rng.uniform(lo, hi))
        leaf = parts[-1]
        if isinstance(obj, dict):
            obj[leaf] = value
        else:
            old = getattr(obj, leaf)
            setattr(obj, leaf, int(round(value)) if isinstance(old, int) else value)
    return out


class Simulation:
    """A robot in an arena in its own PyBullet client (``cfg.gui``: a window, else DIRECT).  Use as a context
    manager, or call :meth:`close`."""

    def __init__(self, cfg, render: bool = False):
        self.cfg: SimConfig = load(cfg)
        cfg = self.cfg
        self.period = cfg.physics.stream_period_s
        ss = np.random.SeedSequence(int(cfg.seed))
        s_domain, s_beh, s_noise, s_stream = ss.spawn(4)
        self.domain = randomize_domain(cfg.domain, np.random.default_rng(s_domain))
        self.rng_stream = np.random.default_rng(s_stream)
        self.cid = p.connect(p.GUI if cfg.gui else p.DIRECT)
        if self.cid < 0:
            raise RuntimeError("gui: could not open a PyBullet GUI window (no display?); use gui=false")
        cid = self.cid
        p.resetSimulation(physicsClientId=cid)
        p.setGravity(0, 0, -cfg.physics.gravity, physicsClientId=cid)
        p.setPhysicsEngineParameter(fixedTimeStep=self.period, numSubSteps=cfg.substeps,
                                    numSolverIterations=cfg.physics.solver_iterations,
                                    deterministicOverlappingPairs=1,
                                    contactBreakingThreshold=cfg.physics.contact_breaking_threshold,
                                    enableConeFriction=int(cfg.physics.cone_friction),
                                    physicsClientId=cid)
        self.layout = arena_mod.layout(cfg.arena, self.domain)
        self.bodies = arena_mod.spawn(self.layout, cid, render=render or cfg.gui)
        self.robot = Robot(cfg.robot, self.domain, cid, self.bodies, self.layout.start, self.period)
        self.rig = SensorRig(cfg.robot, self.domain, self.robot.com_offset)
        self.model = SensorModel(cfg.robot, self.domain, self.layout, self.bodies, self.rig,
                                 np.random.default_rng(s_noise))
        self.behaviour = make_behaviour(cfg.behaviour, np.random.default_rng(s_beh), self.period,
                                        cfg.robot.wheels.max_speed)
        # let the robot settle on its wheels before the first packet
        p.stepSimulation(physicsClientId=cid)
        self.odometry = Odometry(cfg.robot, self.domain, self.robot.joint_angles())
        self._packets = 0
        self._target = np.full(2, np.nan)  # the motor command in force (run() and step() keep it)
        self._settling = False

    # ------------------------------------------------------------------------------------------------ lifecycle
    def close(self) -> None:
        if self.cid is not None and self.cid >= 0:
            p.disconnect(physicsClientId=self.cid)
            self.cid = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # ------------------------------------------------------------------------------------------------- stepping
    def _bumps(self, contacts, pos, quat) -> tuple[bool, bool]:
        """Bumper switches from the body's contacts with walls and objects."""
        floor = self.bodies.floor_uid
        rot = np.asarray(p.getMatrixFromQuaternion(quat)).reshape(3, 3)
        origin = np.asarray(pos) - rot @ self.robot.com_offset
        b = self.cfg.robot.bumper
        left = right = False
        for c in contacts:
            if c[2] == floor:
                continue
            v = rot.T @ (np.asarray(c[5]) - origin)
            bearing = math.degrees(math.atan2(v[1], v[0]))
            if abs(bearing) > b.arc_deg / 2:
                continue
            if abs(bearing) <= b.both_within_deg:
                left = right = True
            elif bearing > 0:
                left = True
            else:
                right = True
        return left, right

    def _commands(self, k0: int, k1: int, cmds: np.ndarray | None, obs: dict | None) -> tuple[np.ndarray, dict, dict]:
        """Requested wheel velocities of packets k0..k1-1, the packets where the motor target changes and, closed
        loop, the actions drawn and their probabilities (``{"action": ..., "mu": ...}``; {} open loop)."""
        if cmds is not None:  # open loop: the motors change only where the schedule does
            requested = cmds[k0:k1]
            changes = {k: cmds[k] for k in self._changes[(self._changes >= k0) & (self._changes < k1)]}
            return requested, changes, {}
        drawn = [self.behaviour.act(k, obs) for k in range(k0, k1)]
        action = np.fromiter((a for a, _ in drawn), dtype=np.int64, count=len(drawn))
        mu = np.fromiter((m for _, m in drawn), dtype=np.float64, count=len(drawn))
        requested = self.behaviour.commands[action]
        changes = {k: requested[k - k0] for k in range(k0, k1) if (requested[k - k0] != self._target).any()}
        return requested, changes, {"action": action, "mu": mu}

    def _run_block(self, k0: int, k1: int, cmds: np.ndarray | None, obs: dict | None):
        """Step packets k0..k1-1; return the raw samples as arrays.

        The rays are given in the base's (centre-of-mass) frame with ``parentObjectUniqueId``: PyBullet moves them
        with the robot, which is cheaper than transforming them in Python every packet.  They are passed as
        float64 arrays, which PyBullet copies in one go (a list of lists it parses ray by ray).  The samples go
        into flat lists of numbers: no tuple of a packet outlives it, so the garbage collector stays idle, and
        each list becomes an array in one ``np.fromiter`` pass (no nested-sequence discovery)."""
        cid, uid, robot = self.cid, self.robot.uid, self.robot
        wheels = robot.wheels
        n_rays = self.rig.n_rays
        starts = np.ascontiguousarray(self.rig.local[:n_rays])
        ends = np.ascontiguousarray(self.rig.local[n_rays:])
        step, get_pose = p.stepSimulation, p.getBasePositionAndOrientation
        ray_batch, get_joints, get_contacts = p.rayTestBatch, p.getJointStates, p.getContactPoints
        uid_of, frac_of = itemgetter(0), itemgetter(2)  # of a ray's result (uid, link, fraction, point, normal)
        n = k1 - k0
        poses, uids, fracs, joints = [], [], [], []  # per packet: 3 + 4, n_rays, n_rays and 4 numbers
        bumps = np.zeros((n, 2), dtype=bool)
        requested, changes, decisions = self._commands(k0, k1, cmds, obs)
        gui = self.cfg.gui
        for i, k in enumerate(range(k0, k1)):
            if k in changes:
                self._target = changes[k]
                self._settling = True
            if self._settling:
                self._settling = robot.approach(self._target)
            step(physicsClientId=cid)
            pos, quat = get_pose(uid, physicsClientId=cid)
            hits = ray_batch(starts, ends, numThreads=1, parentObjectUniqueId=uid, parentLinkIndex=-1,
                             physicsClientId=cid)
            left, right = get_joints(uid, wheels, physicsClientId=cid)
            contacts = get_contacts(bodyA=uid, linkIndexA=-1, physicsClientId=cid)
            if contacts:
                bumps[i] = self._bumps(contacts, pos, quat)
            poses += pos
            poses += quat
            uids += map(uid_of, hits)
            fracs += map(frac_of, hits)
            joints += (left[0], right[0], left[1], right[1])
            if gui:
                time.sleep(self.period)
        pose = self._array(poses, np.float64, (n, 7))
        j = self._array(joints, np.float64, (n, 4))
        return {"pos": pose[:, :3].copy(), "quat": pose[:, 3:].copy(),
                "uid": self._array(uids, np.int64, (n, n_rays)), "frac": self._array(fracs, np.float64, (n, n_rays)),
                "q": j[:, :2], "qd": j[:, 2:], "bumps": bumps, "requested": requested, **decisions}

    @staticmethod
    def _array(flat: list, dtype, shape: tuple[int, int]) -> np.ndarray:
        """A flat list of numbers as an array of ``shape`` (``np.fromiter``: one pass, no type discovery)."""
        return np.fromiter(flat, dtype=dtype, count=shape[0] * shape[1]).reshape(shape)

    def _table_block(self, raw: dict, k0: int) -> dict:
        """Raw samples of one block -> columns of the log (before stream jitter and drops)."""
        robot = self.cfg.robot
        n = len(raw["pos"])
        sig = self.model.process(raw["pos"], raw["quat"], raw["frac"], raw["uid"])
        odo = self.odometry.process(raw["q"], raw["qd"])
        cols: dict[str, np.ndarray] = {"t": (np.arange(k0, k0 + n) + 1) * self.period,
                                       "bump_right": raw["bumps"][:, 1], "bump_left": raw["bumps"][:, 0]}
        for name in ("wheel_drop_right", "wheel_drop_left", "wheel_drop_caster"):
            cols[name] = np.zeros(n, dtype=bool)  # no suspension is modelled: the wheels never drop
        names = [s.name for s in robot.cliff_sensors]
        for i, name in enumerate(names):
            cols[CLIFF_COLUMNS[name]] = sig["cliff_bits"][:, i]
        cols["distance"] = odo["distance"]
        cols["angle"] = odo["angle"]
        cols["wall_signal"] = sig["wall"][:, 0] if "wall" in sig else np.zeros(n, dtype=np.int64)
        for i, name in enumerate(names):
            cols[f"{CLIFF_COLUMNS[name]}_signal"] = sig["cliff"][:, i]
        cols.update(requested_drive(raw["requested"][:, 0], raw["requested"][:, 1], robot.wheels.separation))
        if robot.encoder is not None:
            cols["left_encoder_counts"] = odo["encoder_counts"][:, 0]
            cols["right_encoder_counts"] = odo["encoder_counts"][:, 1]
        if robot.light_bumps:
            lb = [s.name for s in robot.light_bumps]
            for i, name in enumerate(lb):
                cols[f"light_bumper_{name}"] = sig["light_bump_bits"][:, i]
            for i, name in enumerate(lb):
                cols[f"light_bump_{name}_signal"] = sig["light_bump"][:, i]
        cols["left_wheel_speed"] = odo["wheel_speed"][:, 0]
        cols["right_wheel_speed"] = odo["wheel_speed"][:, 1]
        if "action" in raw:  # what the actor chose for each packet, and the probability it drew it with
            cols["action"] = raw["action"]
            cols["mu"] = raw["mu"]
        if self.cfg.ground_truth:  # extra columns: the true pose of the robot frame
            m = quat_to_matrix(raw["quat"])
            origin = raw["pos"] - m @ self.robot.com_offset
            cols["sim_x"] = origin[:, 0]
            cols["sim_y"] = origin[:, 1]
            cols["sim_yaw"] = np.arctan2(m[:, 1, 0], m[:, 0, 0])
        return cols

    def run(self, duration_s: float | None = None, progress: bool = False, block: int = 4000) -> pd.DataFrame:
        """Simulate ``duration_s`` (default: the config's) and return the robot log (schema columns, in order)."""
        duration = self.cfg.duration if duration_s is None else float(duration_s)
        n = int(round(duration / self.period))
        if n < 1:
            raise ConfigError(f"duration_s: {duration} s is shorter than one packet ({self.period} s)")
        closed = self.behaviour.needs_feedback
        cmds = None if closed else self.behaviour.schedule(n)
        if cmds is not None:
            self._changes = np.flatnonzero(np.r_[True, (np.diff(cmds, axis=0) != 0).any(axis=1)])
        self._target = np.full(2, np.nan)
        self._settling = False
        pieces = []
        obs: dict = {}
        size = 1 if closed else block
        bar = tqdm(total=n, unit="pkt", desc=f"sim {self.cfg.robot.name}/{self.cfg.behaviour.name}",
                   disable=not progress, mininterval=0.5)
        k = 0
        while k < n:
            k1 = min(n, k + size)
            raw = self._run_block(k, k1, cmds, obs)
            cols = self._table_block(raw, k)
            pieces.append(cols)
            if closed:
                obs = {key: bool(v[-1]) for key, v in cols.items() if v.dtype == bool}
            bar.update(k1 - k)
            k = k1
        bar.close()
        table = {key: np.concatenate([pc[key] for pc in pieces]) for key in pieces[0]}
        self._packets += n
        return self._stream(pd.DataFrame(table))

    def step(self, left_mm_s: float, right_mm_s: float, action: int | None = None, mu: float | None = None) -> dict:
        """Advance one stream period with the requested wheel velocities (left, right; mm/s) and return that packet's
        log row (column -> scalar, OI units), for a robot driven command by command (``sim.serve``, a live loop).

        ``action`` and ``mu`` (both or neither): the discrete action the command stands for and the probability
        it was drawn with, logged in the row (a loop driving a closed-loop behaviour from outside:
        ``a, mu = sim.behaviour.act(k, row); row = sim.step(*sim.behaviour.wheels(a), action=a, mu=mu)``).

        The same hot loop and sensor models as :meth:`run`, one packet per block; the host-side stream effects of
        ``domain.stream`` (jitter, drops) are not applied: they belong to the serial link, not the robot."""
        if (action is None) != (mu is None):
            raise ValueError(f"step: give both action and mu, or neither (got action={action!r}, mu={mu!r})")
        k = self._packets
        cmd = np.asarray([left_mm_s, right_mm_s], dtype=np.float64)
        self._changes = np.asarray([k] if (cmd != self._target).any() else [], dtype=np.int64)
        raw = self._run_block(k, k + 1, np.broadcast_to(cmd, (k + 1, 2)), None)
        if action is not None:
            raw["action"] = check_actions([action], "step: action")
            raw["mu"] = check_mu([mu], "step: mu") if not (isinstance(mu, float) and 0.0 < mu <= 1.0) else \
                np.array([mu])
        cols = self._table_block(raw, k)
        self._packets += 1
        return {key: v[0].item() for key, v in cols.items()}

    def save_state(self) -> dict:
        """Everything the next packets of :meth:`step` depend on, to go back to with :meth:`restore_state` (a
        "what if" replay: drive on, look, come back).  PyBullet's state (``saveState``, in memory, this client) and
        the Python side: the motor command in force and its lag, the odometry's remainders, the sensor noise stream
        and latency buffers, the packet count.  The behaviour is not part of it (the caller drives it)."""
        return {"bullet": p.saveState(physicsClientId=self.cid), "target": self._target.copy(),
                "settling": self._settling, "packets": self._packets, "effective": self.robot.effective.copy(),
                "odometry": (self.odometry._dist, self.odometry._angle),
                "noise": copy.deepcopy(self.model.rng.bit_generator.state),
                "delays": {k: None if d.hist is None else d.hist.copy() for k, d in self.model.delays.items()}}

    def restore_state(self, state: dict) -> None:
        """Back to a :meth:`save_state` (which is then freed): the next packets equal those without the detour."""
        p.restoreState(stateId=state["bullet"], physicsClientId=self.cid)
        p.removeState(state["bullet"], physicsClientId=self.cid)
        self._target, self._settling, self._packets = state["target"], state["settling"], state["packets"]
        self.robot.set_wheels_now(*state["effective"])  # the motor targets are not part of PyBullet's saved state
        self.odometry._dist, self.odometry._angle = state["odometry"]
        self.model.rng.bit_generator.state = state["noise"]
        for k, d in self.model.delays.items():
            d.hist = state["delays"][k]

    def _stream(self, df: pd.DataFrame) -> pd.DataFrame:
        """Host-side effects of the serial stream: timestamp jitter and dropped packets."""
        st = self.domain.stream
        if st.jitter_std_s > 0:
            jit = np.clip(self.rng_stream.normal(0.0, st.jitter_std_s, len(df)), -0.4 * self.period,
                          0.4 * self.period)
            df["t"] = df["t"].to_numpy() + jit
        if st.drop_prob > 0:
            keep = self.rng_stream.random(len(df)) >= st.drop_prob
            df = df.loc[keep].reset_index(drop=True)
        return df
