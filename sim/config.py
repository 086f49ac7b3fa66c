"""Typed configuration of the simulator, and its validation.

Hydra composes ``conf/sim/{robot,arena,behaviour,domain,physics}/*.yaml`` into a ``sim`` node; :func:`load` merges
that node into the dataclasses below, so an unknown key or a value of the wrong type fails at start-up with
OmegaConf's message naming the key (e.g. ``Key 'wheel_radius' not in 'WheelsConfig' ... full_key: robot.wheels``).
:func:`validate` then checks what types cannot: names, ranges, geometry (a sensor off the robot, a strip outside the
arena, a physics step that does not divide the stream period), raising :class:`ConfigError` naming the setting.

Units: metres, seconds, degrees in config (``*_deg``), wheel speeds in mm/s (as the Open Interface has them).
"""
from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Optional

from hydra import compose as hydra_compose
from hydra import initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from omegaconf import DictConfig, OmegaConf

from irobot.paths import conf_dir
from sim.cli import expand_group_aliases

__all__ = [
    "ConfigError", "BaseConfig", "WheelsConfig", "CasterConfig", "EncoderConfig", "CliffSensorConfig",
    "IRSensorConfig", "BumperConfig", "RobotConfig", "TilesConfig", "StripConfig", "RandomStripsConfig",
    "WallConfig", "ObjectConfig", "Pose2D", "ArenaConfig", "ResponseConfig", "WheelDomainConfig",
    "StreamDomainConfig", "StripJitterConfig", "SceneFitConfig", "DomainConfig", "PhysicsConfig",
    "SpinRandomSpeedConfig",
    "SpinConstantConfig", "WanderConfig", "BEHAVIOUR_CONFIGS", "SimConfig", "load", "validate", "compose",
    "from_overrides", "apply_scene",
    "CONF_DIR", "ASSETS_DIR",
]

CONF_DIR = conf_dir()
ASSETS_DIR = Path(__file__).resolve().parent / "assets"


class ConfigError(ValueError):
    """A simulator setting is wrong; the message starts with the setting's dotted name."""


# --------------------------------------------------------------------------------------------------------- robot
@dataclass
class BaseConfig:
    radius: float  # m, round base
    height: float  # m, body height (underside to top)
    clearance: float  # m, floor to the underside of the body
    mass: float  # kg
    com: List[float]  # centre of mass (x, y, z) in the robot frame, m
    rgba: List[float] = field(default_factory=lambda: [0.55, 0.55, 0.58, 1.0])


@dataclass
class WheelsConfig:
    radius: float  # m
    width: float  # m
    separation: float  # m, between the wheels' mid-planes
    mass: float  # kg, each
    max_torque: float  # N m, velocity-motor force limit
    max_speed: float  # mm/s, the OI limit


@dataclass
class CasterConfig:
    x: float  # m, forward of the axle
    radius: float  # m
    mass: float  # kg


@dataclass
class EncoderConfig:
    counts_per_rev: float  # encoder counts per wheel revolution
    bits: int  # wire width of the count (it wraps); the log table stores it unwrapped


@dataclass
class CliffSensorConfig:
    name: str  # left | front_left | front_right | right (the OI column cliff_<name>_signal)
    x: float
    y: float
    z: float  # m above the floor


@dataclass
class IRSensorConfig:
    name: str  # "wall", or a light bump: left | front_left | center_left | center_right | front_right | right
    x: float
    y: float
    z: float
    yaw_deg: float  # bearing of the beam axis in the robot frame, CCW from forward


@dataclass
class BumperConfig:
    arc_deg: float  # the bumper covers bearings within +-arc_deg/2 of forward
    both_within_deg: float  # a contact within +-this of forward presses both switches


@dataclass
class RobotConfig:
    name: str  # create1 | create2 (the log's robot)
    urdf: str  # file in sim/assets/
    base: BaseConfig
    wheels: WheelsConfig
    caster: CasterConfig
    bumper: BumperConfig
    cliff_sensors: List[CliffSensorConfig]
    encoder: Optional[EncoderConfig] = None  # Create 2 streams encoder counts
    wall_sensor: Optional[IRSensorConfig] = None
    light_bumps: List[IRSensorConfig] = field(default_factory=list)
    cliff_footprint_rays: int = 5  # rays per cliff sensor: centre + a ring
    cliff_footprint_radius: float = 0.004  # m, radius of the ring
    ir_beam_rays: int = 3  # rays per wall / light-bump sensor, fanned across the beam
    ir_beam_half_angle_deg: float = 10.0


# --------------------------------------------------------------------------------------------------------- arena
@dataclass
class TilesConfig:
    size: float  # m, square tiles
    materials: List[str]  # drawn at random per tile, with weights
    weights: List[float]
    origin: List[float] = field(default_factory=lambda: [0.0, 0.0])  # a tile corner, m


@dataclass
class StripConfig:
    center: List[float]  # m
    length: float
    width: float
    angle_deg: float
    material: str


@dataclass
class RandomStripsConfig:
    count: int = 0
    length: List[float] = field(default_factory=lambda: [0.4, 1.0])
    width: List[float] = field(default_factory=lambda: [0.019, 0.048])
    max_offset: float = 0.12  # m, largest distance of a strip's line from the robot start
    materials: List[str] = field(default_factory=lambda: ["black_tape"])


@dataclass
class WallConfig:
    distance: float  # m, from the robot start to the wall's face, along `bearing_deg`
    bearing_deg: float  # direction of the wall's foot point, CCW from the robot's initial heading
    span: List[float]  # m, extent along the wall (positive = 90 deg CCW of the bearing) from the foot point
    thickness: float
    height: float
    material: str


@dataclass
class ObjectConfig:
    shape: str  # box | cylinder
    center: List[float]  # m (x, y) in the arena frame
    material: str
    size: List[float] = field(default_factory=lambda: [0.1, 0.1, 0.1])  # box extents, m
    radius: float = 0.05  # cylinder
    height: float = 0.1  # cylinder
    yaw_deg: float = 0.0


@dataclass
class Pose2D:
    x: float = 0.0
    y: float = 0.0
    yaw_deg: float = 0.0


@dataclass
class ArenaConfig:
    name: str
    size: List[float]  # m, (x, y) extent, centred on the origin
    floor: str  # material of the floor between tiles (and everywhere when there are no tiles)
    colors: Dict[str, List[float]]  # material -> rgba, for the GUI and the snapshot
    tiles: Optional[TilesConfig] = None
    strips: List[StripConfig] = field(default_factory=list)
    random_strips: RandomStripsConfig = field(default_factory=RandomStripsConfig)
    layout_seed: int = 0  # random tiles and strips
    walls: List[WallConfig] = field(default_factory=list)
    objects: List[ObjectConfig] = field(default_factory=list)
    robot_start: Pose2D = field(default_factory=Pose2D)


# -------------------------------------------------------------------------------------------------------- domain
@dataclass
class ResponseConfig:
    """signal = offset + sensor_offset[name] + gain * sensor_gain[name] * reflectance * curve(d) / curve(ref_distance)
    + noise.

    ``curve(d) = (1 / (1 + (d / d0) ** exponent) - c_R) / (1 - c_R)`` with ``c_R = curve(reach)`` before the
    shift, so it falls smoothly to 0 at ``reach``; beyond ``reach`` a ray hits nothing and contributes 0.
    """

    gain: float
    offset: float
    noise_std: float  # counts, additive Gaussian
    noise_rel: float  # fraction of the signal, multiplicative Gaussian
    d0: float  # m
    exponent: float
    reach: float  # m, the sensor's range; rays are this long
    ref_distance: float  # m, where gain applies
    threshold: float  # cliff: bit when signal < threshold; light bump: bit when signal > threshold
    latency_packets: int = 0
    sensor_gain: Dict[str, float] = field(default_factory=dict)  # per-sensor multipliers (default 1)
    sensor_offset: Dict[str, float] = field(default_factory=dict)  # per-sensor counts added to `offset` (default 0)
    bearing_offset_deg: Dict[str, float] = field(default_factory=dict)  # per-sensor beam yaw error (wall, light
    # bumps; default 0): the real sensor points `robot.*.yaw_deg + bearing_offset_deg[name]`


@dataclass
class WheelDomainConfig:
    friction: float  # lateral friction of the tyres
    speed_gain_left: float  # actual / commanded wheel speed (motor controller error)
    speed_gain_right: float
    slip_left: float  # fraction of wheel travel lost at the ground (encoders over-read)
    slip_right: float
    velocity_lag_s: float  # first-order time constant of the wheel speed response (0 = instant)


@dataclass
class StreamDomainConfig:
    jitter_std_s: float  # Gaussian noise on each packet's host timestamp
    drop_prob: float  # probability that a packet is lost


@dataclass
class StripJitterConfig:
    xy_std: float = 0.0  # m, tape laid by hand is not where the plan says
    angle_std_deg: float = 0.0


@dataclass
class SceneFitConfig:
    """What a calibration (``transfer.sim2real.calibration``) found of one scene setting: its value per real log, fitted as a nuisance
    parameter of that log, and the range of those values.  Informational: the arena does not apply it (a scene is
    per log; the robot domain is shared)."""

    per_log: Dict[str, float] = field(default_factory=dict)  # real log name -> fitted value
    range: List[float] = field(default_factory=list)  # [low, high] of the fitted values


@dataclass
class DomainConfig:
    name: str
    reflectance: Dict[str, float]  # IR reflectance 0..1 per material
    cliff: ResponseConfig
    wall: ResponseConfig
    light_bump: ResponseConfig
    wheels: WheelDomainConfig
    stream: StreamDomainConfig
    layout_seed: Optional[int] = None  # overrides arena.layout_seed (the real room is laid differently)
    strip_jitter: StripJitterConfig = field(default_factory=StripJitterConfig)
    randomize: Dict[str, List[float]] = field(default_factory=dict)  # dotted domain field -> [low, high]
    # dotted arena setting -> value: where the real scene differs from the modelled one (e.g. `walls.0.distance`,
    # `walls.1.bearing_deg`), applied by :func:`apply_scene` when the arena is laid out (as `layout_seed` is)
    scene: Dict[str, float] = field(default_factory=dict)
    # dotted arena setting -> its per-log calibrated values and their range (written by transfer.sim2real.calibration beside a robot
    # domain); informational, NOT applied: a session that should use a fitted scene sets it itself
    scene_fit: Dict[str, SceneFitConfig] = field(default_factory=dict)


# ------------------------------------------------------------------------------------------------------- physics
@dataclass
class PhysicsConfig:
    step_s: float  # physics time step; must divide stream_period_s
    stream_period_s: float  # OI sensor stream period (15 ms)
    solver_iterations: int
    gravity: float  # m/s^2
    contact_breaking_threshold: float = 0.02  # m, Bullet's default; how far apart contact points persist
    cone_friction: bool = True  # Bullet's friction cone (True) or a pyramid (False, cheaper)


# ---------------------------------------------------------------------------------------------------- behaviours
@dataclass
class SpinRandomSpeedConfig:
    name: str = "spin_random_speed"
    duration_s: float = 1200.0
    period_s: float = 120.0  # a new random speed every period
    speed_range: List[float] = field(default_factory=lambda: [50.0, 250.0])  # mm/s, wheel speed magnitude
    direction: str = "ccw"  # ccw | cw


@dataclass
class SpinConstantConfig:
    name: str = "spin_constant"
    duration_s: float = 46.0
    still_s: float = 1.0
    left_mm_s: float = 50.0
    right_mm_s: float = -50.0


@dataclass
class WanderConfig:
    """A stochastic closed-loop behaviour with known action probabilities (see :class:`sim.behaviour.Wander`).
    Probabilities are per packet (``physics.stream_period_s``, 15 ms)."""

    name: str = "wander"
    duration_s: float = 600.0
    forward_mm_s: float = 200.0  # wheel speed of `forward`
    backup_mm_s: float = -100.0  # wheel speed of `backward` (< 0)
    backup_s: float = 0.6  # a bump (or a cliff bit) forces this long a back-off (mu = 1)
    turn_mm_s: float = 150.0  # wheel speed of `turn_left` / `turn_right` (in place)
    p_turn: float = 0.005  # driving forward: start a turn (left or right, p_turn / 2 each); mean run 3 s
    p_end_turn: float = 0.015  # turning: go forward again (geometric turn lengths); mean turn 1 s
    turn_away_s: float = 0.6  # after a back-off: turn away from the hit side at least this long (mu = 1)
    react_to_cliff: bool = True


BEHAVIOUR_CONFIGS = {
    "spin_random_speed": SpinRandomSpeedConfig,
    "spin_constant": SpinConstantConfig,
    "wander": WanderConfig,
}


@dataclass
class SimConfig:
    robot: RobotConfig
    arena: ArenaConfig
    domain: DomainConfig
    physics: PhysicsConfig
    behaviour: Any  # one of BEHAVIOUR_CONFIGS, chosen by its `name`
    seed: int = 0
    duration_s: Optional[float] = None  # default: the behaviour's
    gui: bool = False
    ground_truth: bool = False  # add the robot's true pose (sim_x, sim_y, sim_yaw) as extra log columns

    @property
    def duration(self) -> float:
        return float(self.duration_s if self.duration_s is not None else self.behaviour.duration_s)

    @property
    def substeps(self) -> int:
        return int(round(self.physics.stream_period_s / self.physics.step_s))


# ------------------------------------------------------------------------------------------------------- loading
def _structured(cls, node, key: str):
    base = OmegaConf.structured(cls)
    try:
        merged = OmegaConf.merge(base, node)
    except Exception as exc:  # omegaconf errors name the offending key: put it first
        full_key = getattr(exc, "full_key", None)
        msg = str(exc).splitlines()[0]
        raise ConfigError(f"{full_key or key}: {msg}") from exc
    return OmegaConf.to_object(merged)


def load(node: DictConfig | dict | SimConfig) -> SimConfig:
    """A validated :class:`SimConfig` from a composed ``sim`` node (DictConfig or plain dict)."""
    if isinstance(node, SimConfig):
        validate(node)
        return node
    if not isinstance(node, DictConfig):
        node = OmegaConf.create(node)
    node = OmegaConf.to_container(node, resolve=True)
    behaviour = node.pop("behaviour", None)
    if not isinstance(behaviour, dict) or "name" not in behaviour:
        raise ConfigError("behaviour: missing (choose one of conf/sim/behaviour/*, e.g. behaviour=spin_random_speed)")
    name = behaviour["name"]
    if name not in BEHAVIOUR_CONFIGS:
        raise ConfigError(f"behaviour.name: unknown behaviour {name!r} (known: {sorted(BEHAVIOUR_CONFIGS)})")
    beh = _structured(BEHAVIOUR_CONFIGS[name], behaviour, "behaviour")
    node["behaviour"] = {}
    for key in ("robot", "arena", "domain", "physics"):
        if key not in node:
            raise ConfigError(f"{key}: missing (compose conf/sim/{key}/*)")
    cfg = _structured(SimConfig, node, "sim")
    cfg.behaviour = beh
    validate(cfg)
    return cfg


def from_overrides(*overrides: str, config_name: str = "record") -> SimConfig:
    """A validated :class:`SimConfig` from ``conf/<config_name>.yaml`` and command-line style overrides
    (``"robot=create2"``, ``"sim.domain.cliff.noise_std=5"``, ...)."""

    return load(compose(expand_group_aliases(list(overrides)), config_name=config_name).sim)


def compose(overrides: list[str] | tuple[str, ...] = (), config_name: str = "record") -> DictConfig:
    """Compose a primary config of ``conf/`` in-process (tests, benchmarks, experiments)."""

    if GlobalHydra.instance().is_initialized():
        GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return hydra_compose(config_name=config_name, overrides=list(overrides))


# ---------------------------------------------------------------------------------------------------- validation
CLIFF_NAMES = ("left", "front_left", "front_right", "right")
LIGHT_BUMP_NAMES = ("left", "front_left", "center_left", "center_right", "front_right", "right")
KNOWN_ROBOTS = ("create1", "create2")


def _err(key: str, msg: str) -> ConfigError:
    return ConfigError(f"{key}: {msg}")


def _positive(value: float, key: str) -> None:
    if not (value > 0 and math.isfinite(value)):
        raise _err(key, f"must be > 0, got {value!r}")


def _in_unit(value: float, key: str, upper_open: bool = False) -> None:
    if not (0.0 <= value <= 1.0) or (upper_open and value >= 1.0):
        raise _err(key, f"must be in [0, 1{')' if upper_open else ']'}, got {value!r}")


def validate(cfg: SimConfig) -> None:
    """Check what types cannot; raise :class:`ConfigError` naming the setting."""
    _validate_physics(cfg.physics)
    _validate_robot(cfg.robot)
    _validate_domain(cfg.domain, cfg.robot)
    _validate_arena(cfg.arena, cfg.domain)
    if cfg.duration_s is not None:
        _positive(cfg.duration_s, "duration_s")
    _positive(cfg.behaviour.duration_s, "behaviour.duration_s")


def _validate_physics(ph: PhysicsConfig) -> None:
    _positive(ph.step_s, "physics.step_s")
    _positive(ph.stream_period_s, "physics.stream_period_s")
    ratio = ph.stream_period_s / ph.step_s
    if ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-6:
        raise _err("physics.step_s", f"{ph.step_s} s does not divide the sensor stream period "
                                     f"physics.stream_period_s={ph.stream_period_s} s (ratio {ratio:.6g}); "
                                     f"use e.g. {ph.stream_period_s}, {ph.stream_period_s / 2:g} or "
                                     f"{ph.stream_period_s / 3:g}")
    if ph.solver_iterations < 1:
        raise _err("physics.solver_iterations", f"must be >= 1, got {ph.solver_iterations}")


def _validate_robot(r: RobotConfig) -> None:
    if r.name not in KNOWN_ROBOTS:
        raise _err("robot.name", f"unknown robot {r.name!r} (known: {list(KNOWN_ROBOTS)})")
    if not (ASSETS_DIR / r.urdf).is_file():
        raise _err("robot.urdf", f"no such asset {r.urdf!r} in {ASSETS_DIR} "
                                 f"(known: {sorted(p.name for p in ASSETS_DIR.glob('*.urdf'))})")
    for key in ("radius", "height", "clearance", "mass"):
        _positive(getattr(r.base, key), f"robot.base.{key}")
    for key in ("radius", "width", "separation", "mass", "max_torque", "max_speed"):
        _positive(getattr(r.wheels, key), f"robot.wheels.{key}")
    if len(r.base.com) != 3:
        raise _err("robot.base.com", f"expected (x, y, z), got {r.base.com}")
    if r.wheels.separation / 2 + r.wheels.width / 2 > r.base.radius + 1e-9:
        raise _err("robot.wheels.separation", "wheels stick out of the base")
    if r.wheels.radius <= r.base.clearance:
        raise _err("robot.wheels.radius", f"{r.wheels.radius} m must exceed robot.base.clearance "
                                          f"{r.base.clearance} m, or the body rests on the floor")
    top = r.base.clearance + r.base.height
    names = [s.name for s in r.cliff_sensors]
    if sorted(names) != sorted(CLIFF_NAMES):
        raise _err("robot.cliff_sensors", f"expected the four cliff sensors {list(CLIFF_NAMES)}, got {names}")
    for i, s in enumerate(r.cliff_sensors):
        key = f"robot.cliff_sensors[{i}] ({s.name})"
        if math.hypot(s.x, s.y) + r.cliff_footprint_radius > r.base.radius:
            raise _err(key, f"pose ({s.x}, {s.y}) is off the robot (base radius {r.base.radius} m)")
        if not (0.0 < s.z <= top):
            raise _err(key, f"height z={s.z} m is outside the body (0, {top}]")
    irs = ([("robot.wall_sensor", r.wall_sensor)] if r.wall_sensor is not None else []) + \
          [(f"robot.light_bumps[{i}] ({s.name})", s) for i, s in enumerate(r.light_bumps)]
    for key, s in irs:
        if math.hypot(s.x, s.y) > r.base.radius + 1e-9:
            raise _err(key, f"pose ({s.x}, {s.y}) is off the robot (base radius {r.base.radius} m)")
        if not (r.base.clearance <= s.z <= top):
            raise _err(key, f"height z={s.z} m is outside the body [{r.base.clearance}, {top}]")
    lb = [s.name for s in r.light_bumps]
    if lb and sorted(lb) != sorted(LIGHT_BUMP_NAMES):
        raise _err("robot.light_bumps", f"expected the six light bumps {list(LIGHT_BUMP_NAMES)}, got {lb}")
    if r.wall_sensor is not None and r.wall_sensor.name != "wall":
        raise _err("robot.wall_sensor.name", f"must be 'wall', got {r.wall_sensor.name!r}")
    if r.name == "create2" and (r.encoder is None or len(r.light_bumps) != 6):
        raise _err("robot", "a create2 needs `encoder` and the six `light_bumps`")
    if r.name == "create1" and (r.encoder is not None or r.light_bumps):
        raise _err("robot", "a create1 streams neither encoder counts nor light bumps")
    if r.encoder is not None:
        _positive(r.encoder.counts_per_rev, "robot.encoder.counts_per_rev")
    if r.cliff_footprint_rays < 1 or r.ir_beam_rays < 1:
        raise _err("robot.cliff_footprint_rays", "need at least one ray per sensor")


def _validate_response(resp: ResponseConfig, key: str, names) -> None:
    for k in ("d0", "reach", "exponent"):
        _positive(getattr(resp, k), f"{key}.{k}")
    if resp.ref_distance < 0 or resp.ref_distance >= resp.reach:
        raise _err(f"{key}.ref_distance", f"must be in [0, reach={resp.reach}), got {resp.ref_distance}")
    if resp.noise_std < 0 or resp.noise_rel < 0:
        raise _err(f"{key}.noise_std", "noise must be >= 0")
    if resp.latency_packets < 0:
        raise _err(f"{key}.latency_packets", f"must be >= 0, got {resp.latency_packets}")
    for field_name in ("sensor_gain", "sensor_offset", "bearing_offset_deg"):
        unknown = sorted(set(getattr(resp, field_name)) - set(names))
        if unknown:
            raise _err(f"{key}.{field_name}", f"unknown sensor(s) {unknown} (known: {list(names)})")


def _validate_domain(d: DomainConfig, robot: RobotConfig) -> None:
    for m, v in d.reflectance.items():
        _in_unit(v, f"domain.reflectance.{m}")
    _validate_response(d.cliff, "domain.cliff", CLIFF_NAMES)
    if d.cliff.bearing_offset_deg:
        raise _err("domain.cliff.bearing_offset_deg", "cliff sensors look straight down: no bearing to offset")
    _validate_response(d.wall, "domain.wall", ("wall",))
    _validate_response(d.light_bump, "domain.light_bump", LIGHT_BUMP_NAMES)
    if d.cliff.reach < max(s.z for s in robot.cliff_sensors):
        raise _err("domain.cliff.reach", f"{d.cliff.reach} m is shorter than the cliff sensors' height: "
                                         f"the floor would be out of range")
    w = d.wheels
    _positive(w.friction, "domain.wheels.friction")
    _positive(w.speed_gain_left, "domain.wheels.speed_gain_left")
    _positive(w.speed_gain_right, "domain.wheels.speed_gain_right")
    _in_unit(w.slip_left, "domain.wheels.slip_left", upper_open=True)
    _in_unit(w.slip_right, "domain.wheels.slip_right", upper_open=True)
    if w.velocity_lag_s < 0:
        raise _err("domain.wheels.velocity_lag_s", f"must be >= 0, got {w.velocity_lag_s}")
    if d.stream.jitter_std_s < 0:
        raise _err("domain.stream.jitter_std_s", f"must be >= 0, got {d.stream.jitter_std_s}")
    _in_unit(d.stream.drop_prob, "domain.stream.drop_prob", upper_open=True)
    for path, rng in d.randomize.items():
        if len(rng) != 2 or not rng[0] <= rng[1]:
            raise _err(f"domain.randomize.{path}", f"expected [low, high], got {rng}")
        obj = d
        parts = path.split(".")
        for p in parts[:-1]:
            obj = getattr(obj, p, None) if not isinstance(obj, dict) else obj.get(p)
        leaf = parts[-1]
        ok = (isinstance(obj, dict) and leaf in obj) or (obj is not None and not isinstance(obj, dict)
                                                         and isinstance(getattr(obj, leaf, None), (int, float)))
        if not ok:
            raise _err(f"domain.randomize.{path}", "not a numeric domain setting")


def _arena_setting(arena: ArenaConfig, path: str, key: str):
    """``(container, leaf, old value)`` of the dotted numeric arena setting ``path`` (``walls.0.distance``); raises
    :class:`ConfigError` naming ``key`` for an unknown or non-numeric setting."""
    obj = arena
    parts = path.split(".")
    try:
        for part in parts[:-1]:
            obj = obj[int(part)] if isinstance(obj, list) else (obj[part] if isinstance(obj, dict)
                                                                  else getattr(obj, part))
        leaf = parts[-1]
        if isinstance(obj, list):
            leaf = int(leaf)
            old = obj[leaf]
        elif isinstance(obj, dict):
            old = obj[leaf]
        else:
            old = getattr(obj, leaf)
    except (AttributeError, KeyError, IndexError, ValueError, TypeError):
        raise _err(key, f"arena {arena.name!r} has no setting {path!r}") from None
    if isinstance(old, bool) or not isinstance(old, (int, float)):
        raise _err(key, f"not a numeric arena setting (arena {arena.name!r})")
    return obj, leaf, old


def apply_scene(arena: ArenaConfig, domain: DomainConfig) -> ArenaConfig:
    """``arena`` with ``domain.scene`` applied: a copy where each dotted setting (``walls.0.distance``) has the given
    value; ``arena`` itself when the scene is empty.  Raises :class:`ConfigError` naming an unknown setting.
    (``domain.scene_fit`` is not applied: it only records what a calibration found per log.)"""
    if not domain.scene:
        return arena

    out = copy.deepcopy(arena)
    for path in sorted(domain.scene):
        obj, leaf, old = _arena_setting(out, path, f"domain.scene.{path}")
        value = float(domain.scene[path])
        value = int(round(value)) if isinstance(old, int) else value
        if isinstance(obj, (list, dict)):
            obj[leaf] = value
        else:
            setattr(obj, leaf, value)
    return out


def _validate_scene_fit(a: ArenaConfig, d: DomainConfig) -> None:
    for path, fit in d.scene_fit.items():
        key = f"domain.scene_fit.{path}"
        _arena_setting(a, path, key)
        if len(fit.range) != 2 or not fit.range[0] <= fit.range[1]:
            raise _err(f"{key}.range", f"expected [low, high] with low <= high, got {fit.range}")
        if not fit.per_log:
            raise _err(f"{key}.per_log", "no fitted value (expected {real log name: value})")
        lo, hi = fit.range
        tol = 1e-9 * max(1.0, abs(lo), abs(hi))
        outside = {n: v for n, v in fit.per_log.items() if not lo - tol <= v <= hi + tol}
        if outside:
            raise _err(f"{key}.per_log", f"values {outside} lie outside the range {fit.range}")


def _validate_arena(a: ArenaConfig, d: DomainConfig) -> None:
    _validate_scene_fit(a, d)
    a = apply_scene(a, d)
    if len(a.size) != 2 or min(a.size) <= 0:
        raise _err("arena.size", f"expected (x, y) > 0, got {a.size}")
    hx, hy = a.size[0] / 2, a.size[1] / 2

    def material(m: str, key: str) -> None:
        if m not in d.reflectance:
            raise _err(key, f"material {m!r} has no IR reflectance in domain.reflectance "
                            f"(known: {sorted(d.reflectance)})")
        if m not in a.colors:
            raise _err(key, f"material {m!r} has no colour in arena.colors")

    material(a.floor, "arena.floor")
    if a.tiles is not None:
        _positive(a.tiles.size, "arena.tiles.size")
        if len(a.tiles.materials) != len(a.tiles.weights) or not a.tiles.materials or min(a.tiles.weights) < 0:
            raise _err("arena.tiles.weights", "one non-negative weight per material")
        for i, m in enumerate(a.tiles.materials):
            material(m, f"arena.tiles.materials[{i}]")
    for i, s in enumerate(a.strips):
        key = f"arena.strips[{i}]"
        material(s.material, f"{key}.material")
        _positive(s.length, f"{key}.length")
        _positive(s.width, f"{key}.width")
        for cx, cy in strip_corners(s.center, s.length, s.width, s.angle_deg):
            if abs(cx) > hx + 1e-9 or abs(cy) > hy + 1e-9:
                raise _err(key, f"strip at {s.center} (length {s.length} m, angle {s.angle_deg} deg) lies outside "
                                f"the arena ({a.size[0]} x {a.size[1]} m, centred on the origin)")
    rs = a.random_strips
    if rs.count < 0:
        raise _err("arena.random_strips.count", f"must be >= 0, got {rs.count}")
    for i, m in enumerate(rs.materials if rs.count else []):
        material(m, f"arena.random_strips.materials[{i}]")
    if rs.count and not rs.materials:
        raise _err("arena.random_strips.materials", "need at least one material")
    for i, w in enumerate(a.walls):
        material(w.material, f"arena.walls[{i}].material")
        _positive(w.distance, f"arena.walls[{i}].distance")
        if len(w.span) != 2 or w.span[0] >= w.span[1]:
            raise _err(f"arena.walls[{i}].span", f"expected [low, high] with low < high, got {w.span}")
    for i, o in enumerate(a.objects):
        material(o.material, f"arena.objects[{i}].material")
        if o.shape not in ("box", "cylinder"):
            raise _err(f"arena.objects[{i}].shape", f"unknown shape {o.shape!r} (known: box, cylinder)")
        if abs(o.center[0]) > hx or abs(o.center[1]) > hy:
            raise _err(f"arena.objects[{i}].center", f"{o.center} is outside the arena")
    if abs(a.robot_start.x) > hx or abs(a.robot_start.y) > hy:
        raise _err("arena.robot_start", "outside the arena")


def strip_corners(center, length: float, width: float, angle_deg: float) -> list[tuple[float, float]]:
    """The four corners of a strip (a rotated rectangle)."""
    a = math.radians(angle_deg)
    ux, uy = math.cos(a) * length / 2, math.sin(a) * length / 2
    vx, vy = -math.sin(a) * width / 2, math.cos(a) * width / 2
    cx, cy = center
    return [(cx + sx * ux + sy * vx, cy + sx * uy + sy * vy) for sx in (-1, 1) for sy in (-1, 1)]
