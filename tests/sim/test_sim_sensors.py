"""Sensors in OI units: cliff over tape vs tile, the order in which a CCW spin carries the sensors over a strip,
light bumps against a wall at 5 cm, 20 cm and out of reach."""
import math

import numpy as np
import pytest

from sim.config import StripConfig, from_overrides, load
from sim.simulation import Simulation


def _with_strip(cfg, center, length, width, angle_deg, material="black_tape"):
    cfg.arena.colors.setdefault(material, [0.02, 0.02, 0.02, 1.0])
    cfg.arena.strips.append(StripConfig(center=list(center), length=length, width=width, angle_deg=angle_deg,
                                        material=material))
    return load(cfg)


def _standing(*overrides, duration_s=0.3):
    return from_overrides("behaviour=spin_constant", "sim.behaviour.left_mm_s=0", "sim.behaviour.right_mm_s=0",
                          f"duration_s={duration_s}", *overrides)


def test_cliff_over_black_tape_reads_low_and_over_beige_high():
    cfg = _standing("arena=flat")
    fl = next(s for s in cfg.robot.cliff_sensors if s.name == "front_left")
    cfg = _with_strip(cfg, (fl.x, fl.y), 0.3, 0.048, 0.0)  # a strip under the front-left sensor only
    with Simulation(cfg) as sim:
        df = sim.run()
    thr = cfg.domain.cliff.threshold
    assert (df["cliff_front_left_signal"] < thr).all() and df["cliff_front_left"].all()
    for name in ("cliff_left", "cliff_front_right", "cliff_right"):
        assert (df[f"{name}_signal"] > 1000).all() and not df[name].any()
    # the level follows the reflectances (domain.reflectance): tape ~ offset + gain * 0.05, beige ~ gain * 0.8
    tape, beige = df["cliff_front_left_signal"].median(), df["cliff_left_signal"].median()
    assert tape / beige == pytest.approx((20 + 1450 * 0.05) / (20 + 1450 * 0.80), rel=0.05)


def test_ccw_spin_carries_sensors_over_a_strip_in_geometric_order():
    # a radial strip behind the robot (bearing 180 deg); spinning CCW from heading 0, sensor i reaches it when
    # yaw = 180 deg - bearing_i, so the order is left, front-left, front-right, right -- the paper's "Right last"
    cfg = from_overrides("arena=flat", "behaviour=spin_constant", "sim.behaviour.still_s=0",
                         "sim.behaviour.left_mm_s=-100", "sim.behaviour.right_mm_s=100", "duration_s=6",
                         "sim.ground_truth=true")
    cfg = _with_strip(cfg, (-0.35, 0.0), 0.5, 0.03, 0.0)
    with Simulation(cfg) as sim:
        df = sim.run()
    first = {}
    for s in cfg.robot.cliff_sensors:
        on = df[f"cliff_{s.name}"].to_numpy()
        assert on.any(), s.name
        first[s.name] = df["t"].to_numpy()[np.argmax(on)]
    assert first["left"] < first["front_left"] < first["front_right"] < first["right"]
    # and the yaw at each first crossing is where the geometry puts it (within the strip's half-width)
    yaw = np.unwrap(df["sim_yaw"].to_numpy())
    for s in cfg.robot.cliff_sensors:
        k = np.searchsorted(df["t"].to_numpy(), first[s.name])
        r = math.hypot(s.x, s.y)
        expected = math.pi - math.atan2(s.y, s.x) - math.asin(0.015 / r)  # leading edge of the strip
        assert yaw[k] == pytest.approx(expected, abs=0.06), s.name


@pytest.mark.parametrize("robot", ["create1", "create2"])
def test_spinning_over_the_tape_floor_gives_transitions_on_every_cliff_sensor(robot):
    cfg = from_overrides(f"robot={robot}", "arena=tape_floor", "behaviour=spin_random_speed", "duration_s=20")
    with Simulation(cfg) as sim:
        df = sim.run()
    for s in cfg.robot.cliff_sensors:
        bits = df[f"cliff_{s.name}"].to_numpy()
        assert 0.05 < bits.mean() < 0.95, s.name
        assert np.count_nonzero(np.diff(bits.astype(int))) >= 6, s.name


def _center_light_bump(wall_face_from_centre: float) -> float:
    cfg = _standing("robot=create2", "arena=wall", f"sim.arena.walls.0.distance={wall_face_from_centre}")
    with Simulation(cfg) as sim:
        df = sim.run()
    return float(df["light_bump_center_left_signal"].mean())


def test_light_bump_facing_a_wall_closer_reads_higher_and_zero_beyond_reach():
    cfg = _standing("robot=create2")
    x = next(s for s in cfg.robot.light_bumps if s.name == "center_left").x
    at5, at20 = _center_light_bump(x + 0.05), _center_light_bump(x + 0.20)
    beyond = _center_light_bump(x + cfg.domain.light_bump.reach + 0.1)
    assert at5 > at20 > cfg.domain.light_bump.offset
    assert beyond == pytest.approx(cfg.domain.light_bump.offset)  # nothing in reach: the sensor's dark level
    # magnitudes like the real Roomba logs near a wall (peaks of ~2800-3700 counts, idle at a few counts)
    assert 1000 < at5 < 4095 and at20 < 1000


def test_light_bumper_bits_and_wall_signal_in_the_corner():
    cfg = from_overrides("robot=create2", "arena=corner", "behaviour=spin_constant", "duration_s=20")
    with Simulation(cfg) as sim:
        df = sim.run()
    thr = cfg.domain.light_bump.threshold
    for name in ("left", "front_left", "center_left", "center_right", "front_right", "right"):
        sig = df[f"light_bump_{name}_signal"].to_numpy()
        assert sig.max() > 1000, name
        np.testing.assert_array_equal(df[f"light_bumper_{name}"].to_numpy(), sig > thr)
    assert df["wall_signal"].max() > 0


def test_floor_hits_xy_equals_the_full_ray_transform_bit_for_bit():
    """The fast path of the sensor model (two coordinates, only the picked rays) against world_block (einsum over
    every ray): the simulator's logs rely on the two agreeing exactly."""
    import numpy as np

    from sim.config import compose, load
    from sim.sensors import SensorRig

    cfg = load(compose(["sim/robot=create2"]).sim)
    rig = SensorRig(cfg.robot, cfg.domain, np.zeros(3))
    rng = np.random.default_rng(0)
    T = 500
    pos = rng.normal(size=(T, 3))
    q = rng.normal(size=(T, 4))
    quat = q / np.linalg.norm(q, axis=1, keepdims=True)
    frac = rng.uniform(0, 1, size=(T, rig.n_rays))
    mask = rng.uniform(size=(T, rig.n_rays)) < 0.4
    starts, ends = rig.world_block(pos, quat)
    pts = starts + frac[..., None] * (ends - starts)
    x, y = rig.floor_hits_xy(pos, quat, frac, mask)
    assert np.array_equal(x, pts[..., 0][mask]) and np.array_equal(y, pts[..., 1][mask])
