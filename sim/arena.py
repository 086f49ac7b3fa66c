"""Arenas: a floor of tiles with strips of tape, walls and objects, each surface with an IR reflectance.

The floor is one collision plane.  Its *look to the IR sensors* -- which material lies at a point -- is a map
(:class:`FloorLayout`): tiles on a grid, then strips drawn in order on top (rotated rectangles).  Downward rays hit
the plane and the hit point is looked up in the map, vectorised over many packets at once; tape is a tenth of a
millimetre thick and has no physics.  Walls and objects are static boxes and cylinders that the robot bumps into
and the horizontal IR rays hit; each carries one material.

Random tiles and strips come from ``arena.layout_seed`` (``domain.layout_seed`` overrides it: the real room's floor
is laid differently from the model's), so a layout is reproducible by itself, independent of the session seed.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pybullet as p

from sim.config import ArenaConfig, ConfigError, DomainConfig, StripConfig, apply_scene, strip_corners

__all__ = ["Strip", "FloorLayout", "Obstacle", "ArenaLayout", "layout", "ArenaBodies", "spawn",
           "GROUP_WORLD"]

GROUP_WORLD = 1  # collision group of floor, walls and objects


@dataclass(frozen=True)
class Strip:
    center: tuple[float, float]
    length: float
    width: float
    angle: float  # rad
    material: int


@dataclass
class FloorLayout:
    """Which material lies where on the floor."""

    materials: list[str]  # index -> name (all materials of arena and domain)
    floor: int
    half_size: tuple[float, float]
    tile_size: float = 0.0
    tile_origin: tuple[float, float] = (0.0, 0.0)
    tiles: np.ndarray | None = None  # (nx, ny) material index per tile, covering the arena
    strips: list[Strip] = field(default_factory=list)

    def tile_index(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        ox, oy = self._grid_origin()
        nx, ny = self.tiles.shape
        i = np.clip(np.floor((x - ox) / self.tile_size).astype(np.int64), 0, nx - 1)
        j = np.clip(np.floor((y - oy) / self.tile_size).astype(np.int64), 0, ny - 1)
        return i, j

    def _grid_origin(self) -> tuple[float, float]:
        """Lower-left corner of the tile grid: the tile corner `tile_origin` moved down to cover the arena."""
        s = self.tile_size
        ox = self.tile_origin[0] - math.ceil((self.tile_origin[0] + self.half_size[0]) / s) * s
        oy = self.tile_origin[1] - math.ceil((self.tile_origin[1] + self.half_size[1]) / s) * s
        return ox, oy

    def tile_rects(self):
        """(x0, y0, material) of every tile, for drawing."""
        ox, oy = self._grid_origin()
        nx, ny = self.tiles.shape
        for i in range(nx):
            for j in range(ny):
                yield ox + i * self.tile_size, oy + j * self.tile_size, int(self.tiles[i, j])

    def material_at(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Material index at points (any shape); outside the arena: the floor material."""
        x = np.asarray(x, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        if self.tiles is not None:
            i, j = self.tile_index(x, y)
            out = self.tiles[i, j].astype(np.int16)
        else:
            out = np.full(x.shape, self.floor, dtype=np.int16)
        for s in self.strips:
            c, sn = math.cos(s.angle), math.sin(s.angle)
            dx, dy = x - s.center[0], y - s.center[1]
            inside = (np.abs(dx * c + dy * sn) <= s.length / 2) & (np.abs(-dx * sn + dy * c) <= s.width / 2)
            out[inside] = s.material
        return out


@dataclass(frozen=True)
class Obstacle:
    shape: str  # box | cylinder
    center: tuple[float, float, float]
    yaw: float
    half_extents: tuple[float, float, float] = (0.0, 0.0, 0.0)  # box
    radius: float = 0.0  # cylinder
    height: float = 0.0  # cylinder
    material: int = 0
    label: str = ""


@dataclass
class ArenaLayout:
    floor: FloorLayout
    obstacles: list[Obstacle]
    start: tuple[float, float, float]  # x, y, yaw (rad)
    colors: dict[str, list[float]]


def _material_index(arena: ArenaConfig, domain: DomainConfig) -> list[str]:
    names = list(dict.fromkeys(list(domain.reflectance) + list(arena.colors)))
    return names


def _random_strips(arena: ArenaConfig, rng: np.random.Generator, mat: dict[str, int]) -> list[StripConfig]:
    rs = arena.random_strips
    sx, sy = arena.robot_start.x, arena.robot_start.y
    out = []
    for k in range(rs.count):
        for _attempt in range(200):
            length = rng.uniform(*rs.length)
            width = rng.uniform(*rs.width)
            phi = rng.uniform(0.0, math.pi)
            off = rng.uniform(-rs.max_offset, rs.max_offset)
            along = rng.uniform(-0.25, 0.25) * length
            m = rs.materials[int(rng.integers(len(rs.materials)))]
            cx = sx - off * math.sin(phi) + along * math.cos(phi)
            cy = sy + off * math.cos(phi) + along * math.sin(phi)
            s = StripConfig(center=[cx, cy], length=length, width=width, angle_deg=math.degrees(phi), material=m)
            if all(abs(x) <= arena.size[0] / 2 and abs(y) <= arena.size[1] / 2
                   for x, y in strip_corners(s.center, s.length, s.width, s.angle_deg)):
                out.append(s)
                break
        else:
            raise ConfigError(f"arena.random_strips: could not place strip {k} inside the arena "
                              f"({arena.size[0]} x {arena.size[1]} m) with length {rs.length}")
    return out


def layout(arena: ArenaConfig, domain: DomainConfig) -> ArenaLayout:
    """The arena's geometry and materials (no PyBullet): deterministic for the layout seed.  ``domain.scene``
    (where the real scene differs from the model's, e.g. a calibrated wall distance) is applied first."""
    arena = apply_scene(arena, domain)
    names = _material_index(arena, domain)
    mat = {n: i for i, n in enumerate(names)}
    seed = arena.layout_seed if domain.layout_seed is None else domain.layout_seed
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0x7A9E]))
    half = (arena.size[0] / 2, arena.size[1] / 2)
    floor = FloorLayout(materials=names, floor=mat[arena.floor], half_size=half)
    if arena.tiles is not None:
        t = arena.tiles
        floor.tile_size = t.size
        floor.tile_origin = (t.origin[0], t.origin[1])
        ox, oy = floor._grid_origin()
        nx = int(math.ceil((half[0] - ox) / t.size))
        ny = int(math.ceil((half[1] - oy) / t.size))
        w = np.asarray(t.weights, dtype=np.float64)
        idx = rng.choice(len(t.materials), size=(nx, ny), p=w / w.sum())
        floor.tiles = np.asarray([mat[t.materials[i]] for i in idx.ravel()], dtype=np.int16).reshape(nx, ny)
    jitter = domain.strip_jitter
    jrng = np.random.default_rng(np.random.SeedSequence([int(seed), 0x51A1]))
    for s in list(arena.strips) + _random_strips(arena, rng, mat):
        cx, cy = s.center
        ang = s.angle_deg
        if jitter.xy_std > 0 or jitter.angle_std_deg > 0:
            cx += jrng.normal(0.0, jitter.xy_std)
            cy += jrng.normal(0.0, jitter.xy_std)
            ang += jrng.normal(0.0, jitter.angle_std_deg)
        floor.strips.append(Strip((cx, cy), s.length, s.width, math.radians(ang), mat[s.material]))

    sx, sy, syaw = arena.robot_start.x, arena.robot_start.y, math.radians(arena.robot_start.yaw_deg)
    obstacles = []
    for i, w in enumerate(arena.walls):
        b = syaw + math.radians(w.bearing_deg)
        d = (math.cos(b), math.sin(b))
        t = (-d[1], d[0])
        mid = (w.span[0] + w.span[1]) / 2
        cx = sx + (w.distance + w.thickness / 2) * d[0] + mid * t[0]
        cy = sy + (w.distance + w.thickness / 2) * d[1] + mid * t[1]
        obstacles.append(Obstacle("box", (cx, cy, w.height / 2), b,
                                  half_extents=(w.thickness / 2, (w.span[1] - w.span[0]) / 2, w.height / 2),
                                  material=mat[w.material], label=f"wall[{i}]"))
    for i, o in enumerate(arena.objects):
        if o.shape == "box":
            obstacles.append(Obstacle("box", (o.center[0], o.center[1], o.size[2] / 2), math.radians(o.yaw_deg),
                                      half_extents=(o.size[0] / 2, o.size[1] / 2, o.size[2] / 2),
                                      material=mat[o.material], label=f"object[{i}]"))
        else:
            obstacles.append(Obstacle("cylinder", (o.center[0], o.center[1], o.height / 2), 0.0,
                                      radius=o.radius, height=o.height, material=mat[o.material],
                                      label=f"object[{i}]"))
    return ArenaLayout(floor=floor, obstacles=obstacles, start=(sx, sy, syaw), colors=dict(arena.colors))


@dataclass
class ArenaBodies:
    """The arena as spawned in one PyBullet client."""

    floor_uid: int
    obstacle_uids: list[int]
    material_of_uid: np.ndarray  # uid + 1 -> material index; -1: the floor (look it up), -2: nothing
    FLOOR: int = -1
    NOTHING: int = -2


def _box_mesh(half) -> tuple[list, list]:
    hx, hy, hz = half
    verts = [[sx * hx, sy * hy, sz * hz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]
    faces = [(0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5), (0, 4, 5), (0, 5, 1), (2, 3, 7), (2, 7, 6), (0, 2, 6),
             (0, 6, 4), (1, 5, 7), (1, 7, 3)]
    return verts, [i for f in faces for i in f]


def _prism_mesh(r: float, hz: float, n: int) -> tuple[list, list]:
    """An n-sided prism circumscribing a cylinder of radius r (its faces touch the cylinder)."""
    rc = r / math.cos(math.pi / n)
    ring = [(rc * math.cos(2 * math.pi * (k + 0.5) / n), rc * math.sin(2 * math.pi * (k + 0.5) / n)) for k in range(n)]
    verts = [[x, y, -hz] for x, y in ring] + [[x, y, hz] for x, y in ring] + [[0, 0, -hz], [0, 0, hz]]
    idx = []
    for k in range(n):
        a, b = k, (k + 1) % n
        idx += [a, b, n + b, a, n + b, n + a, 2 * n, b, a, 2 * n + 1, n + a, n + b]
    return verts, idx


def spawn(lay: ArenaLayout, cid: int, render: bool = False, facets: int = 32) -> ArenaBodies:
    """Create floor and obstacles in client ``cid``; with ``render``, also the visual-only tiles and strips.

    Walls and objects collide (with the robot, with rays) as static triangle meshes; a cylinder as a
    ``facets``-sided prism."""
    plane = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=cid)
    floor_uid = p.createMultiBody(0, plane, -1, [0, 0, 0], physicsClientId=cid)
    p.setCollisionFilterGroupMask(floor_uid, -1, GROUP_WORLD, GROUP_WORLD, physicsClientId=cid)
    uids = []
    for ob in lay.obstacles:
        rgba = lay.colors[lay.floor.materials[ob.material]]
        q = p.getQuaternionFromEuler([0, 0, ob.yaw])
        # static triangle meshes: a ray against a mesh costs half what it costs against a convex primitive
        if ob.shape == "box":
            verts, idx = _box_mesh(ob.half_extents)
            vs = p.createVisualShape(p.GEOM_BOX, halfExtents=ob.half_extents, rgbaColor=rgba, physicsClientId=cid)
        else:
            verts, idx = _prism_mesh(ob.radius, ob.height / 2, facets)
            vs = p.createVisualShape(p.GEOM_CYLINDER, radius=ob.radius, length=ob.height, rgbaColor=rgba,
                                     physicsClientId=cid)
        cs = p.createCollisionShape(p.GEOM_MESH, vertices=verts, indices=idx, physicsClientId=cid)
        uid = p.createMultiBody(0, cs, vs, ob.center, q, physicsClientId=cid)
        p.setCollisionFilterGroupMask(uid, -1, GROUP_WORLD, GROUP_WORLD, physicsClientId=cid)
        uids.append(uid)
    table = np.full(max([floor_uid] + uids) + 2, ArenaBodies.NOTHING, dtype=np.int16)
    table[floor_uid + 1] = ArenaBodies.FLOOR
    for uid, ob in zip(uids, lay.obstacles):
        table[uid + 1] = ob.material
    if render:
        _spawn_visual_floor(lay, cid)
    return ArenaBodies(floor_uid, uids, table)


def _spawn_visual_floor(lay: ArenaLayout, cid: int) -> None:
    """Visual-only boxes for the floor, the tiles and the strips (the sensors use the map, not these)."""
    fl = lay.floor
    hx, hy = fl.half_size
    names = fl.materials

    def box(half, pos, yaw, rgba):
        vs = p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=rgba, physicsClientId=cid)
        p.createMultiBody(0, -1, vs, pos, p.getQuaternionFromEuler([0, 0, yaw]), physicsClientId=cid)

    box([hx, hy, 0.0005], [0, 0, 0.0005], 0.0, lay.colors[names[fl.floor]])  # above the (checkered) plane
    if fl.tiles is not None:
        s = fl.tile_size
        by_material: dict[int, list] = {}
        for x0, y0, m in fl.tile_rects():
            x1, y1 = min(x0 + s, hx), min(y0 + s, hy)
            x0, y0 = max(x0, -hx), max(y0, -hy)
            if x1 > x0 and y1 > y0 and m != fl.floor:
                by_material.setdefault(m, []).append(((x1 - x0) / 2, (y1 - y0) / 2, (x0 + x1) / 2, (y0 + y1) / 2))
        for m, rects in by_material.items():
            for hwx, hwy, cx, cy in rects:
                box([hwx, hwy, 0.0005], [cx, cy, 0.0015], 0.0, lay.colors[names[m]])
    for k, st in enumerate(fl.strips):
        box([st.length / 2, st.width / 2, 0.0005], [st.center[0], st.center[1], 0.0025 + 0.0002 * k], st.angle,
            lay.colors[names[st.material]])
