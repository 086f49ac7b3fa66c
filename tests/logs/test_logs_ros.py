"""ROS bags: exact round trips through both drivers' messages, hand-written bags, bad bags."""

import numpy as np
import pandas as pd
import pytest
from logs_tables import random_table

from irobot.logs import load_log, save_log
from irobot.logs.ros import MSG_DIR, typestore
from irobot.logs.schema import LogFormatError

SENSOR_PACKET_FIELDS_FROM_FACTS = (
    "wheeldropCaster wheeldropLeft wheeldropRight bumpLeft bumpRight wall cliffLeft cliffFronLeft cliffFrontRight "
    "cliffRight virtualWall infraredByte advance play distance angle chargingState voltage current "
    "batteryTemperature batteryCharge batteryCapacity wallSignal cliffLeftSignal cliffFrontLeftSignal "
    "cliffFrontRightSignal cliffRightSignal homeBase internalCharger songNumber songPlaying").split()

SENSOR_PACKET_COLUMNS = ["bump_right", "bump_left", "wheel_drop_right", "wheel_drop_left", "wheel_drop_caster",
                         "cliff_left", "cliff_front_left", "cliff_front_right", "cliff_right", "distance", "angle",
                         "wall_signal", "cliff_left_signal", "cliff_front_left_signal", "cliff_front_right_signal",
                         "cliff_right_signal", "requested_right_velocity", "requested_left_velocity"]
CREATE_DRIVER_COLUMNS = ["bump_right", "bump_left", "cliff_left", "cliff_front_left", "cliff_front_right",
                         "cliff_right", "requested_right_velocity", "requested_left_velocity",
                         "left_encoder_counts", "right_encoder_counts"] + [
    f"light_bumper_{s}" for s in ("left", "front_left", "center_left", "center_right", "front_right", "right")] + [
    f"light_bump_{s}_signal" for s in ("left", "front_left", "center_left", "center_right", "front_right", "right")]


def test_message_definitions_kept_in_repo():
    assert sorted(p.relative_to(MSG_DIR).as_posix() for p in MSG_DIR.glob("*/msg/*.msg")) == [
        "create_msgs/msg/Bumper.msg", "create_msgs/msg/Cliff.msg", "irobot_create_2_1/msg/SensorPacket.msg"]
    fields = [name for name, _ in typestore(1).fielddefs["irobot_create_2_1/msg/SensorPacket"][1]]
    assert fields == ["header"] + SENSOR_PACKET_FIELDS_FROM_FACTS
    assert "create_msgs/msg/Cliff" in typestore(2).fielddefs


def _held_commands(df):
    """Commands change rarely in a real log; make them piecewise constant."""
    df = df.copy()
    for c in ("requested_left_velocity", "requested_right_velocity"):
        df[c] = df[c].to_numpy()[(np.arange(len(df)) // 37) * 37]
    return df


@pytest.mark.parametrize("version", [1, 2])
@pytest.mark.parametrize("robot, columns", [("create1", SENSOR_PACKET_COLUMNS), ("create2", CREATE_DRIVER_COLUMNS)])
def test_round_trip_exact(tmp_path, version, robot, columns):
    df = _held_commands(random_table(robot, n=300))
    path = tmp_path / ("log.bag" if version == 1 else "log_ros2")
    save_log(df, path, format=f"ros{version}", metadata={"robot": robot, "notes": "rt"})
    back, report = load_log(path)
    pd.testing.assert_frame_equal(back[["t"] + columns], df[["t"] + columns])
    np.testing.assert_allclose(back["left_wheel_speed"], df["left_wheel_speed"], rtol=0, atol=1e-9)
    assert report.metadata["robot"] == robot and report.metadata["notes"] == "rt"
    assert report.issues == []


def _hand_written_bag(path, totals, commands, topics=("/robot/sensorPacket", "/robot/cmd")):
    """A bag written directly with rosbags, the way the Brown driver would publish."""
    from rosbags.rosbag1 import Writer

    store = typestore(1)
    T = store.types
    t0 = 1_700_000_000 * 10**9
    with Writer(path) as writer:
        sp = writer.add_connection(topics[0], "irobot_create_2_1/msg/SensorPacket", typestore=store)
        cmd = writer.add_connection(topics[1], "geometry_msgs/msg/Twist", typestore=store)
        msgs = []
        for k, (d, a) in enumerate(totals):
            ns = t0 + k * 70_000_000
            header = T["std_msgs/msg/Header"](seq=k, stamp=T["builtin_interfaces/msg/Time"](sec=ns // 10**9,
                                              nanosec=ns % 10**9), frame_id="")
            fields = {f: (0 if f not in ("wall", "bumpLeft") else False) for f in SENSOR_PACKET_FIELDS_FROM_FACTS}
            fields.update(distance=d, angle=a, wallSignal=100 + k, bumpLeft=k == 2, wall=False, cliffLeft=False,
                          wheeldropCaster=False, wheeldropLeft=False, wheeldropRight=False, bumpRight=False,
                          cliffFronLeft=False, cliffFrontRight=False, cliffRight=False, virtualWall=False,
                          advance=False, play=False, homeBase=False, internalCharger=False)
            msg = T["irobot_create_2_1/msg/SensorPacket"](header=header, **fields)
            msgs.append((ns, sp, store.serialize_ros1(msg, "irobot_create_2_1/msg/SensorPacket")))
        for k, (v, w) in commands:
            twist = T["geometry_msgs/msg/Twist"](linear=T["geometry_msgs/msg/Vector3"](x=v, y=0.0, z=0.0),
                                                angular=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=w))
            msgs.append((t0 + k * 70_000_000 - 1_000_000, cmd, store.serialize_ros1(twist, "geometry_msgs/msg/Twist")))
        for ns, conn, raw in sorted(msgs, key=lambda m: m[0]):
            writer.write(conn, ns, raw)


def test_hand_written_brown_driver_bag_with_configured_topics(tmp_path):
    totals = [(5, 1), (15, 3), (32760, 10), (-32766, 12), (-32760, 11)]   # distance total wraps at int16
    commands = [(2, (0.1, 0.0)), (4, (0.0, 1.0))]                        # 100 mm/s straight, then spin 1 rad/s
    path = tmp_path / "brown.bag"
    _hand_written_bag(path, totals, commands)
    mapping = {"name": "brown", "format": "ros1", "robot": "create1",
               "options": {"topics": {"sensor_packet": "/robot/sensorPacket", "cmd_vel": "/robot/cmd"},
                           "axle_length_m": 0.26}}
    table, report = load_log(path, mapping=mapping)
    assert table["distance"].tolist() == [5, 10, 32745, 10, 6]       # increments of the wrapped totals
    assert table["angle"].tolist() == [1, 2, 7, 2, -1]
    assert table["wall_signal"].tolist() == [100, 101, 102, 103, 104]
    assert table["bump_left"].tolist() == [False, False, True, False, False]
    np.testing.assert_allclose(table["t"], np.arange(5) * 0.07)
    assert table["requested_left_velocity"].tolist() == [0, 0, 100, 100, -130]
    assert table["requested_right_velocity"].tolist() == [0, 0, 100, 100, 130]
    assert any("2 row(s) before the first command set to 0" in n for n in report.notes)
    assert report.metadata["ros_topics"]["sensor_packet"] == "/robot/sensorPacket"


def test_bag_without_expected_topics(tmp_path):
    path = tmp_path / "cmd_only.bag"
    _hand_written_bag(path, [], [(0, (0.1, 0.0))], topics=("/unused_sp", "/cmd_vel"))
    with pytest.raises(LogFormatError, match=r"cmd_only\.bag: topic '/unused_sp' has no messages"):
        load_log(path)
    mapping = {"name": "m", "format": "ros1", "options": {"topics": {"sensor_packet": None}}}
    with pytest.raises(LogFormatError, match=r"cmd_only\.bag: no sensor topic; expected one of.*'/cmd_vel "
                                             r"\(geometry_msgs/msg/Twist\)'"):
        load_log(path, mapping=mapping)


def test_ambiguous_topics_need_config(tmp_path):
    from rosbags.rosbag1 import Writer

    path2 = tmp_path / "two_sp.bag"
    store = typestore(1)
    with Writer(path2) as w:
        for topic in ("/a/sensorPacket", "/b/sensorPacket"):
            w.add_connection(topic, "irobot_create_2_1/msg/SensorPacket", typestore=store)
    with pytest.raises(LogFormatError, match=r"several irobot_create_2_1/msg/SensorPacket topics.*options\.topics"
                                             r"\.sensor_packet"):
        load_log(path2)


def test_corrupt_bag_is_a_clear_error(tmp_path):
    good = tmp_path / "good.bag"
    save_log(random_table("create1", n=20), good, metadata={"robot": "create1"})
    bad = tmp_path / "bad.bag"
    bad.write_bytes(good.read_bytes()[:300])
    with pytest.raises(LogFormatError, match=r"bad\.bag: not a readable ROS bag"):
        load_log(bad)
    junk = tmp_path / "junk.bag"
    junk.write_bytes(b"#ROSBAG V2.0\n" + bytes(100))
    with pytest.raises(LogFormatError, match=r"junk\.bag: not a readable ROS bag"):
        load_log(junk)


def test_shipped_driver_mappings_read_writer_bags(tmp_path):
    df = _held_commands(random_table("create1", n=50))
    path = save_log(df, tmp_path / "brown.bag", metadata={"robot": "create1"})
    table, report = load_log(path, format="irobot_create_2_1")
    pd.testing.assert_frame_equal(table[["t"] + SENSOR_PACKET_COLUMNS], df[["t"] + SENSOR_PACKET_COLUMNS])
    df2 = _held_commands(random_table("create2", n=50))
    path2 = save_log(df2, tmp_path / "autonomylab", format="ros2", metadata={"robot": "create2"})
    table2, _ = load_log(path2, format="create_driver")
    pd.testing.assert_frame_equal(table2[["t"] + CREATE_DRIVER_COLUMNS], df2[["t"] + CREATE_DRIVER_COLUMNS])
