"""Bad input fails at start-up with a message naming the setting."""
import pytest
from hydra.errors import HydraException

from sim.cli import expand_group_aliases
from sim.config import ConfigError, StripConfig, from_overrides, load
from sim.simulation import Simulation


def test_unknown_robot_arena_behaviour_group_names_the_group():
    for group, bad in (("robot", "create3"), ("arena", "moon"), ("behaviour", "dance"), ("domain", "mars")):
        with pytest.raises(HydraException, match=f"sim/{group}"):
            from_overrides(f"{group}={bad}")


def test_unknown_names_inside_configs():
    cfg = from_overrides()
    cfg.robot.name = "create3"
    with pytest.raises(ConfigError, match=r"^robot\.name: unknown robot 'create3'"):
        load(cfg)
    cfg = from_overrides()
    cfg.robot.urdf = "create3.urdf"
    with pytest.raises(ConfigError, match=r"^robot\.urdf: no such asset"):
        load(cfg)
    with pytest.raises(ConfigError, match=r"^behaviour\.name: unknown behaviour 'dance'"):
        from_overrides("sim.behaviour.name=dance")


def test_unknown_key_and_wrong_type_name_the_key():
    with pytest.raises(ConfigError, match=r"^robot\.wheels\.wheel_radius: Key 'wheel_radius' not in 'WheelsConfig'"):
        from_overrides("+sim.robot.wheels.wheel_radius=0.03")
    with pytest.raises(ConfigError, match=r"^domain\.cliff\.gain: "):
        from_overrides("sim.domain.cliff.gain=strong")


def test_sensor_pose_off_the_robot():
    with pytest.raises(ConfigError, match=r"^robot\.cliff_sensors\[0\] \(left\): pose \(0\.3, 0\.14\) is off the robot"):
        from_overrides("sim.robot.cliff_sensors.0.x=0.3")
    with pytest.raises(ConfigError, match=r"^robot\.light_bumps\[2\] \(center_left\): pose .* off the robot"):
        from_overrides("robot=create2", "sim.robot.light_bumps.2.x=0.25")
    with pytest.raises(ConfigError, match=r"^robot\.wall_sensor: height"):
        from_overrides("sim.robot.wall_sensor.z=0.5")


def test_strip_outside_the_arena():
    cfg = from_overrides()
    cfg.arena.strips.append(StripConfig(center=[1.4, 0.0], length=0.5, width=0.05, angle_deg=0.0,
                                        material="black_tape"))
    with pytest.raises(ConfigError, match=r"^arena\.strips\[2\]: strip at \[1\.4, 0\.0\] .* outside the arena"):
        load(cfg)


def test_material_without_reflectance():
    cfg = from_overrides()
    cfg.arena.objects[0].material = "chrome"
    with pytest.raises(ConfigError, match=r"^arena\.objects\[0\]\.material: material 'chrome' has no IR reflectance"):
        load(cfg)


def test_physics_step_must_divide_the_stream_period():
    with pytest.raises(ConfigError, match=r"^physics\.step_s: 0\.004 s does not divide .*stream_period_s=0\.015"):
        from_overrides("sim.physics.step_s=0.004")
    assert from_overrides("sim.physics.step_s=0.005").substeps == 3


def test_behaviour_speed_beyond_the_robot():
    cfg = from_overrides("behaviour=spin_constant", "sim.behaviour.left_mm_s=800")
    with pytest.raises(ConfigError, match=r"^behaviour\.left_mm_s: 800\.0 mm/s exceeds"):
        Simulation(cfg)


def test_group_aliases_on_the_command_line():
    assert expand_group_aliases(["robot=create2", "+domain=reality", "arena=wall,corner", "seed=3",
                                 "sim.robot.name=x", "robots=1"]) == \
        ["sim/robot=create2", "+sim/domain=reality", "sim/arena=wall,corner", "seed=3", "sim.robot.name=x",
         "robots=1"]
