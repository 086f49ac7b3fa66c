"""Spinning in place on a flat floor (no slip): omega = (v_r - v_l) / b within 5 %, and the odometry agrees."""
import numpy as np
import pytest

from sim.config import from_overrides as sim_config
from sim.simulation import Simulation


@pytest.mark.parametrize("robot", ["create1", "create2"])
@pytest.mark.parametrize("v", [50.0, 150.0, 400.0])
def test_spin_rate_matches_differential_drive(robot, v):
    cfg = sim_config(f"robot={robot}", "arena=flat", "behaviour=spin_constant", "sim.behaviour.still_s=0",
                     f"sim.behaviour.left_mm_s={-v}", f"sim.behaviour.right_mm_s={v}", "sim.ground_truth=true",
                     "duration_s=8")
    with Simulation(cfg) as sim:
        df = sim.run()
    t = df["t"].to_numpy()
    yaw = np.unwrap(df["sim_yaw"].to_numpy())
    late = t > 1.0  # after the wheels have spun up
    omega = np.polyfit(t[late], yaw[late], 1)[0]
    expected = (v - (-v)) / 1000.0 / cfg.robot.wheels.separation
    assert omega == pytest.approx(expected, rel=0.05)
    # the robot's own odometry (packet 20, integer degrees with the remainder kept) sees the same turn
    assert df["angle"].sum() == pytest.approx(np.degrees(yaw[-1] - yaw[0]), rel=0.02, abs=2)
    # and it turns in place
    assert np.hypot(np.ptp(df["sim_x"]), np.ptp(df["sim_y"])) < 0.03


def test_ccw_is_positive_angle_and_drive_packets():
    cfg = sim_config("arena=flat", "behaviour=spin_random_speed", "duration_s=3")
    with Simulation(cfg) as sim:
        df = sim.run()
    assert (df["requested_radius"] == 1).all()  # the Drive command's "spin counter-clockwise"
    assert (df["requested_right_velocity"] > 0).all() and (df["requested_left_velocity"] < 0).all()
    assert df["angle"].sum() > 0  # OI angle: counter-clockwise positive
    assert (df["requested_velocity"] == 0).all()
