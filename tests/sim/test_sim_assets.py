"""The robot models: the URDFs load in PyBullet and are exactly what the robot configs generate."""
import pybullet as p
import pytest

from sim.config import ASSETS_DIR
from sim.urdf import LINKS, load_robot_config, robot_urdf


@pytest.mark.parametrize("name", ["create1", "create2"])
def test_urdf_is_generated_from_config(name):
    robot = load_robot_config(name)
    assert (ASSETS_DIR / robot.urdf).read_text() == robot_urdf(robot), \
        f"sim/assets/{robot.urdf} is stale: run `python -m sim.urdf`"


@pytest.mark.parametrize("name", ["create1", "create2"])
def test_urdf_loads_with_links_and_geometry(name):
    robot = load_robot_config(name)
    cid = p.connect(p.DIRECT)
    try:
        uid = p.loadURDF(str(ASSETS_DIR / robot.urdf), flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=cid)
        info = [p.getJointInfo(uid, j, physicsClientId=cid) for j in range(p.getNumJoints(uid, physicsClientId=cid))]
        links = {"base_link"} | {i[12].decode() for i in info}
        assert links == set(LINKS)
        joints = {i[1].decode(): i for i in info}
        yl = joints["left_wheel_joint"][14][1]
        yr = joints["right_wheel_joint"][14][1]
        assert yl - yr == pytest.approx(robot.wheels.separation)
        assert joints["left_wheel_joint"][2] == p.JOINT_REVOLUTE
        mass = sum(p.getDynamicsInfo(uid, link, physicsClientId=cid)[0] for link in range(-1, len(info)))
        assert mass == pytest.approx(robot.base.mass + 2 * robot.wheels.mass + robot.caster.mass)
    finally:
        p.disconnect(physicsClientId=cid)


def test_create2_is_the_roomba_geometry():
    r = load_robot_config("create2")
    assert r.wheels.separation == 0.235
    assert r.encoder.counts_per_rev == 508.8 and r.encoder.bits == 16
    assert [s.name for s in r.light_bumps] == ["left", "front_left", "center_left", "center_right", "front_right",
                                              "right"]
