"""IR sensors in Open Interface units: ray geometry (:class:`SensorRig`) and the signal models (:class:`SensorModel`).

Every sensor is a handful of rays cast with one ``rayTestBatch`` per packet:

* a cliff sensor: ``robot.cliff_footprint_rays`` rays straight down from the sensor (its centre and a ring of radius
  ``robot.cliff_footprint_radius``), ``domain.cliff.reach`` long: the mean reflectance under a small footprint;
* the wall sensor and each light bump: ``robot.ir_beam_rays`` horizontal rays fanned over
  +-``robot.ir_beam_half_angle_deg`` about the beam axis, ``domain.<kind>.reach`` long.

During the run only the rays' hit fractions and hit bodies are kept (with the robot's pose); :class:`SensorModel`
turns a block of packets into signals afterwards, vectorised: the material under each hit (the floor map for the
floor, the body's material otherwise), its reflectance, the range curve, per-sensor gain and offset, noise,
quantisation to 0..4095, thresholds, latency.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sim.arena import ArenaBodies, ArenaLayout
from sim.config import DomainConfig, ResponseConfig, RobotConfig

__all__ = ["RangeCurve", "SensorRig", "SensorModel", "quat_to_matrix", "OI_MAX"]

OI_MAX = 4095


class RangeCurve:
    """``curve(d)`` of :class:`sim.config.ResponseConfig`: 1 at d=0, smooth, 0 at and beyond ``reach``."""

    def __init__(self, resp: ResponseConfig):
        self.d0, self.exp, self.reach = resp.d0, resp.exponent, resp.reach
        self._c_r = 1.0 / (1.0 + (self.reach / self.d0) ** self.exp)
        self.ref = float(self(np.asarray([resp.ref_distance]))[0])

    def __call__(self, d: np.ndarray) -> np.ndarray:
        raw = 1.0 / (1.0 + (np.maximum(d, 0.0) / self.d0) ** self.exp)
        return np.where(d < self.reach, (raw - self._c_r) / (1.0 - self._c_r), 0.0)


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """(..., 4) quaternions (x, y, z, w) -> (..., 3, 3) rotation matrices."""
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    m = np.empty(q.shape[:-1] + (3, 3))
    m[..., 0, 0] = 1 - 2 * (y * y + z * z)
    m[..., 0, 1] = 2 * (x * y - z * w)
    m[..., 0, 2] = 2 * (x * z + y * w)
    m[..., 1, 0] = 2 * (x * y + z * w)
    m[..., 1, 1] = 1 - 2 * (x * x + z * z)
    m[..., 1, 2] = 2 * (y * z - x * w)
    m[..., 2, 0] = 2 * (x * z - y * w)
    m[..., 2, 1] = 2 * (y * z + x * w)
    m[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return m


@dataclass
class _Group:
    kind: str  # cliff | wall | light_bump
    names: list[str]
    rays: slice  # into the rig's ray arrays
    sensor_of_ray: np.ndarray  # (n_rays,) index into names
    reach: float


class SensorRig:
    """All rays of all sensors, in the robot's centre-of-mass frame (the frame PyBullet reports the base pose in).

    ``local`` is a (2R, 3) array: R ray starts, then R ray ends; ``world(pos, rot)`` maps it for one packet.
    """

    def __init__(self, robot: RobotConfig, domain: DomainConfig, com_offset):
        starts, ends, groups = [], [], []

        def add(kind, names, rays_per_sensor, make, reach):
            first = len(starts)
            owner = []
            for i, s in enumerate(rays_per_sensor):
                for a, b in make(s):
                    starts.append(a)
                    ends.append(b)
                    owner.append(i)
            groups.append(_Group(kind, names, slice(first, len(starts)), np.asarray(owner, dtype=np.int64), reach))

        n_fp, rho = robot.cliff_footprint_rays, robot.cliff_footprint_radius
        reach_c = domain.cliff.reach

        def cliff_rays(s):
            pts = [(s.x, s.y)] + [(s.x + rho * math.cos(2 * math.pi * k / (n_fp - 1)),
                                   s.y + rho * math.sin(2 * math.pi * k / (n_fp - 1))) for k in range(n_fp - 1)]
            return [((x, y, s.z), (x, y, s.z - reach_c)) for x, y in pts]

        add("cliff", [s.name for s in robot.cliff_sensors], robot.cliff_sensors, cliff_rays, reach_c)

        n_b, half = robot.ir_beam_rays, math.radians(robot.ir_beam_half_angle_deg)
        offsets = [0.0] if n_b == 1 else list(np.linspace(-half, half, n_b))

        def beam(reach, bearing_offset):
            def rays(s):
                yaw = math.radians(s.yaw_deg + bearing_offset.get(s.name, 0.0))
                return [((s.x, s.y, s.z), (s.x + reach * math.cos(yaw + o), s.y + reach * math.sin(yaw + o), s.z))
                        for o in offsets]
            return rays

        if robot.wall_sensor is not None:
            add("wall", ["wall"], [robot.wall_sensor], beam(domain.wall.reach, domain.wall.bearing_offset_deg), domain.wall.reach)
        if robot.light_bumps:
            add("light_bump", [s.name for s in robot.light_bumps], robot.light_bumps,
                beam(domain.light_bump.reach, domain.light_bump.bearing_offset_deg), domain.light_bump.reach)

        com = np.asarray(com_offset, dtype=np.float64)
        self.starts = np.asarray(starts, dtype=np.float64)  # robot frame
        self.ends = np.asarray(ends, dtype=np.float64)
        self.local = np.vstack([self.starts, self.ends]) - com  # COM frame
        self.n_rays = len(starts)
        self.groups = {g.kind: g for g in groups}
        self.lengths = np.linalg.norm(self.ends - self.starts, axis=1)

    def world(self, pos, rot: np.ndarray) -> list:
        """Ray starts and ends in the world for a COM pose; a list of 2R [x, y, z] (what rayTestBatch takes)."""
        return (self.local @ rot.T + pos).tolist()

    def world_block(self, pos: np.ndarray, quat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(T, R, 3) world starts and ends for T COM poses."""
        rot = quat_to_matrix(quat)  # (T, 3, 3)
        w = np.einsum("tij,rj->tri", rot, self.local) + pos[:, None, :]
        return w[:, : self.n_rays], w[:, self.n_rays:]

    def floor_hits_xy(self, pos: np.ndarray, quat: np.ndarray, frac: np.ndarray,
                      mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World x and y of ``start + frac * (end - start)`` for the rays picked by the (T, R) bool ``mask``, in
        ``mask``'s row-major order (that of ``array[mask]``).

        The same numbers, bit for bit, as taking the points from :meth:`world_block`, but computed for two
        coordinates and only for the rays that ``mask`` picks in some packet (the cliff rays, which hit the floor,
        are half of a Create 2's rays; the einsum over all rays was the sensor model's largest cost).  Each
        rotated coordinate is summed the way ``np.einsum`` sums it (see :meth:`_dot3`), then offset by ``pos``."""
        cols = np.flatnonzero(mask.any(axis=0))
        n = len(cols)
        rows = quat_to_matrix(quat)[:, :2, :, None]  # (T, 2, 3, 1): the matrix rows giving world x and y
        local = self.local[np.concatenate([cols, self.n_rays + cols])].T  # (3, 2n): starts, then ends
        w = self._dot3(rows, local) + pos[:, :2, None]  # (T, 2, 2n)
        start, end = w[:, :, :n], w[:, :, n:]
        hit = start + frac[:, None, cols] * (end - start)  # (T, 2, n)
        picked = mask[:, cols]
        return hit[:, 0][picked], hit[:, 1][picked]

    @staticmethod
    def _dot3(rows: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Dot products of rotation-matrix rows (..., 3, 1) with vectors (3, C) -> (..., C), rounded as
        ``np.einsum`` in :meth:`world_block` rounds them: ``((m0 v0 + m2 v2) + m1 v1) + 0.0``.  (Its kernel sums
        the three products in two SIMD lanes, without fused multiply-adds, into a zero-filled output; the
        ``+ 0.0`` turns -0.0 into 0.0 as that does.  Checked bit for bit against ``world_block`` with numpy 2.4 on
        x86-64.)"""
        m0, m1, m2 = rows[..., 0, :], rows[..., 1, :], rows[..., 2, :]
        return ((m0 * v[0] + m2 * v[2]) + m1 * v[1]) + 0.0


class _Delay:
    """Delays a stream of rows by ``k`` packets across blocks (the first value repeats at the start)."""

    def __init__(self, k: int):
        self.k = k
        self.hist = None

    def __call__(self, x: np.ndarray) -> np.ndarray:
        if self.k == 0 or len(x) == 0:
            return x
        if self.hist is None:
            self.hist = np.repeat(x[:1], self.k, axis=0)
        cat = np.concatenate([self.hist, x], axis=0)
        self.hist = cat[-self.k:]
        return cat[: len(x)]


class SensorModel:
    """Raw ray hits of a block of packets -> OI signals and bits.  Stateful (noise stream, latency buffers)."""

    def __init__(self, robot: RobotConfig, domain: DomainConfig, lay: ArenaLayout, bodies: ArenaBodies,
                 rig: SensorRig, rng: np.random.Generator):
        self.rig, self.lay, self.bodies, self.rng = rig, lay, bodies, rng
        refl = np.zeros(len(lay.floor.materials) + 1)  # last entry: nothing hit
        for i, name in enumerate(lay.floor.materials):
            refl[i] = domain.reflectance.get(name, 0.0)
        self.reflectance = refl
        self.responses = {"cliff": domain.cliff, "wall": domain.wall, "light_bump": domain.light_bump}
        self.curves = {k: RangeCurve(v) for k, v in self.responses.items()}
        self.delays = {k: _Delay(v.latency_packets) for k, v in self.responses.items() if k in rig.groups}
        # per group, what does not change between packets: how its rays average into sensors (a reshape when each
        # sensor's rays are contiguous and equally many, as the rig lays them out), the gains and offsets
        self._plan = {}
        for kind, g in rig.groups.items():
            resp, n = self.responses[kind], len(g.names)
            counts = np.bincount(g.sensor_of_ray, minlength=n)
            k = int(counts[0]) if n else 0
            blocks = n > 0 and bool(np.all(counts == k)) and np.array_equal(g.sensor_of_ray, np.repeat(np.arange(n), k))
            self._plan[kind] = (counts, k if blocks else None,
                                [g.sensor_of_ray == i for i in range(n)],
                                np.asarray([resp.sensor_gain.get(name, 1.0) for name in g.names]),
                                np.asarray([resp.sensor_offset.get(name, 0.0) for name in g.names]))
        # a floor of one material (no tiles, no strips): every floor hit reads it, no hit point is needed
        fl = lay.floor
        self._uniform_floor = fl.tiles is None and not fl.strips

    def surface_reflectance(self, frac: np.ndarray, uid: np.ndarray, starts: np.ndarray, ends: np.ndarray):
        """Reflectance of what each ray hit (0 for nothing); arrays (T, R), the rays' world ``starts`` and ``ends``
        (T, R, 3)."""
        def floor_xy(on_floor):
            hit = starts[on_floor] + frac[on_floor][:, None] * (ends[on_floor] - starts[on_floor])
            return hit[:, 0], hit[:, 1]
        return self._reflectance(uid, floor_xy)

    def _reflectance(self, uid: np.ndarray, floor_xy) -> np.ndarray:
        """Reflectance (T, R) of what each ray hit; ``floor_xy(on_floor)`` gives the x, y of the floor hits."""
        table = self.bodies.material_of_uid
        mat = table[np.clip(uid + 1, 0, len(table) - 1)].astype(np.int64)
        on_floor = mat == ArenaBodies.FLOOR
        if on_floor.any():
            mat[on_floor] = self.lay.floor.floor if self._uniform_floor else self.lay.floor.material_at(*floor_xy(on_floor))
        mat[mat == ArenaBodies.NOTHING] = len(self.reflectance) - 1
        return self.reflectance[mat]

    def process(self, pos: np.ndarray, quat: np.ndarray, frac: np.ndarray, uid: np.ndarray) -> dict:
        """Signals for T packets: {'cliff': (T, 4) ints, 'cliff_bits': bools, 'wall': (T, 1), 'light_bump': (T, 6),
        'light_bump_bits'}, sensors in the order of the robot config."""
        refl = self._reflectance(uid, lambda on_floor: self.rig.floor_hits_xy(pos, quat, frac, on_floor))
        dist = frac * self.rig.lengths[None, :]
        out = {}
        for kind, g in self.rig.groups.items():
            resp, curve = self.responses[kind], self.curves[kind]
            per_ray = refl[:, g.rays] * curve(dist[:, g.rays])
            n = len(g.names)
            counts, k, masks, gains, offsets = self._plan[kind]
            if k is not None:  # the same sums as below (each sensor's rays summed in order), in one call
                mean = per_ray.reshape(len(per_ray), n, k).sum(axis=2) / counts
            else:
                mean = np.stack([per_ray[:, masks[i]].sum(axis=1) / counts[i] for i in range(n)], axis=1)
            sig = (resp.offset + offsets[None, :]) + resp.gain * gains[None, :] * mean / curve.ref
            if resp.noise_rel > 0:
                sig = sig * (1.0 + resp.noise_rel * self.rng.standard_normal(sig.shape))
            if resp.noise_std > 0:
                sig = sig + resp.noise_std * self.rng.standard_normal(sig.shape)
            sig = np.minimum(np.maximum(np.rint(sig), 0), OI_MAX).astype(np.int64)  # np.clip, without its overhead
            sig = self.delays[kind](sig)
            out[kind] = sig
            if kind == "cliff":
                out["cliff_bits"] = sig < resp.threshold
            elif kind == "light_bump":
                out["light_bump_bits"] = sig > resp.threshold
        return out
