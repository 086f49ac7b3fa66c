"""ROS 1 and ROS 2 bags of the common iRobot Create drivers, read and written with ``rosbags``.

No ROS installation is needed: ``rosbags`` is pure Python.  The driver message definitions are
kept in this package (``msg/<package>/msg/<Type>.msg``) and registered in a ``rosbags``
typestore at run time (:func:`typestore`); the standard types (``std_msgs``, ``geometry_msgs``,
``nav_msgs``, ``sensor_msgs``) come with ``rosbags``.

Topics, by role (names configurable under ``options.topics`` of a ``conf/real`` mapping; a role
without a configured name is found by its message type when exactly one topic has that type):

* ``sensor_packet`` -- ``irobot_create_2_1/SensorPacket`` (Brown driver, ROS 1): bumps, wheel
  drops, cliffs, wall/cliff signals, and ``distance``/``angle`` as *running totals*, turned back
  into per-packet increments (16-bit wrap respected);
* ``bumper`` -- ``create_msgs/Bumper`` (AutonomyLab ``create_driver``): bumps, light bumper bits
  and light-bump signals; ``cliff`` -- ``create_msgs/Cliff``: the four cliff booleans;
* ``cmd_vel`` -- ``geometry_msgs/Twist``: the commanded ``linear.x`` (m/s) and ``angular.z``
  (rad/s) become ``requested_left_velocity``/``requested_right_velocity`` (mm/s,
  ``v -/+ w * axle/2``), held until the next command (0 before the first, as the OI reports);
* ``odom`` -- ``nav_msgs/Odometry``: its twist becomes ``left_wheel_speed``/``right_wheel_speed``;
* ``joint_states`` -- ``sensor_msgs/JointState``: create_driver publishes wheel angles
  (wheel distance / wheel radius), turned into Create 2 encoder counts with 508.8 counts/rev.

One row per message of the first of ``sensor_packet``, ``bumper``, ``cliff`` present (the row
clock); the other sensor topics are joined to the nearest stamp, commands to the latest one at
or before it.  Time is the header stamp (or the bag time when the stamp is 0), in seconds since
the ``t_origin_ns`` of the writer's metadata topic ``/transfer_log/metadata`` (a JSON
``std_msgs/String``), or since the first row when that topic is absent.
"""

from __future__ import annotations

import json
import struct
from datetime import datetime, timezone
from functools import lru_cache
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import pandas as pd

from irobot.logs.derive import wrap_counter
from irobot.logs.schema import FIELDS, LogFormatError, conform

__all__ = ["MSG_DIR", "ROLES", "METADATA_TOPIC", "typestore", "read_bag", "write_bag", "AXLE_M"]

MSG_DIR = Path(__file__).resolve().parent / "msg"
METADATA_TOPIC = "/transfer_log/metadata"
ROLES: dict[str, str] = {
    "sensor_packet": "irobot_create_2_1/msg/SensorPacket",
    "bumper": "create_msgs/msg/Bumper",
    "cliff": "create_msgs/msg/Cliff",
    "cmd_vel": "geometry_msgs/msg/Twist",
    "odom": "nav_msgs/msg/Odometry",
    "joint_states": "sensor_msgs/msg/JointState",
}
_ROW_CLOCK = ("sensor_packet", "bumper", "cliff")
DEFAULT_TOPICS = {"sensor_packet": "/sensorPacket", "bumper": "/bumper", "cliff": "/cliff",
                  "cmd_vel": "/cmd_vel", "odom": "/odom", "joint_states": "/joint_states"}
#: Wheel separation (m) by robot (create-robot-facts.md); override with options.axle_length_m.
AXLE_M = {"create1": 0.26, "create2": 0.235}
COUNTS_PER_REV = 508.8
_DEFAULT_ORIGIN_NS = 1_600_000_000 * 10**9

SENSOR_PACKET_FIELDS: dict[str, str] = {
    "wheeldropCaster": "wheel_drop_caster", "wheeldropLeft": "wheel_drop_left", "wheeldropRight": "wheel_drop_right",
    "bumpLeft": "bump_left", "bumpRight": "bump_right", "wall": "oi_wall", "cliffLeft": "cliff_left",
    "cliffFronLeft": "cliff_front_left", "cliffFrontRight": "cliff_front_right", "cliffRight": "cliff_right",
    "virtualWall": "oi_virtual_wall", "infraredByte": "oi_infrared_character_omni", "advance": "oi_button_advance",
    "play": "oi_button_play", "distance": "distance", "angle": "angle", "chargingState": "oi_charging_state",
    "voltage": "oi_voltage", "current": "oi_current", "batteryTemperature": "oi_temperature",
    "batteryCharge": "oi_battery_charge", "batteryCapacity": "oi_battery_capacity", "wallSignal": "wall_signal",
    "cliffLeftSignal": "cliff_left_signal", "cliffFrontLeftSignal": "cliff_front_left_signal",
    "cliffFrontRightSignal": "cliff_front_right_signal", "cliffRightSignal": "cliff_right_signal",
    "homeBase": "oi_home_base", "internalCharger": "oi_internal_charger", "songNumber": "oi_song_number",
    "songPlaying": "oi_song_playing",
}
_SIDES = ("left", "front_left", "center_left", "center_right", "front_right", "right")
BUMPER_FIELDS: dict[str, str] = {"is_left_pressed": "bump_left", "is_right_pressed": "bump_right"}
BUMPER_FIELDS.update({f"is_light_{s}": f"light_bumper_{s}" for s in _SIDES})
BUMPER_FIELDS.update({f"light_signal_{s}": f"light_bump_{s}_signal" for s in _SIDES})
CLIFF_FIELDS: dict[str, str] = {f"is_cliff_{s}": f"cliff_{s}" for s in ("left", "front_left", "right", "front_right")}
_TOTALS = ("distance", "angle")


def _bag_error(path: Path, exc: Exception) -> LogFormatError:
    return LogFormatError(f"{path}: not a readable ROS bag ({type(exc).__name__}: {exc})")


@lru_cache(maxsize=2)
def typestore(ros_version: int):
    """A rosbags typestore (ROS 1 Noetic or ROS 2 Humble) with the driver messages registered."""
    # optional format: rosbags loads its message stores on import; only a ROS log pays it
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore  # optional reader: only for ROS bags

    store = get_typestore(Stores.ROS1_NOETIC if ros_version == 1 else Stores.ROS2_HUMBLE)
    types: dict[str, Any] = {}
    for msgfile in sorted(MSG_DIR.glob("*/msg/*.msg")):
        types.update(get_types_from_msg(msgfile.read_text(), f"{msgfile.parent.parent.name}/msg/{msgfile.stem}"))
    store.register(types)
    return store


def _stamp_ns(msg, bag_ns: int) -> int:
    header = getattr(msg, "header", None)
    if header is None:
        return bag_ns
    ns = int(header.stamp.sec) * 10**9 + int(header.stamp.nanosec)
    return ns if ns else bag_ns


def _find_topics(connections, topics: Mapping[str, str | None], where: str) -> dict[str, Any]:
    """role -> connection: the configured name; or, for "auto", the default name (e.g. ``/bumper``)
    when the bag has it with the right type, else the one topic of the role's type."""
    by_topic = {c.topic: c for c in connections}
    found = {}
    for role, msgtype in ROLES.items():
        name = topics.get(role, "auto")
        if name is None:
            continue
        if name == "auto" and DEFAULT_TOPICS[role] in by_topic and by_topic[DEFAULT_TOPICS[role]].msgtype == msgtype:
            name = DEFAULT_TOPICS[role]
        if name != "auto":
            conn = by_topic.get(name) or by_topic.get(name.lstrip("/")) or by_topic.get("/" + name.lstrip("/"))
            if conn is None:
                continue
            if conn.msgtype != msgtype:
                raise LogFormatError(f"{where}: topic {conn.topic!r} has type {conn.msgtype}, expected {msgtype} "
                                     f"for {role}")
            found[role] = conn
            continue
        same = [c for c in connections if c.msgtype == msgtype]
        if len(same) > 1:
            raise LogFormatError(f"{where}: several {msgtype} topics {[c.topic for c in same]}; set "
                                 f"options.topics.{role} in the mapping")
        if same:
            found[role] = same[0]
    return found


def _collect(reader, conn, fields: Mapping[str, str] | None, extract=None) -> pd.DataFrame:
    stamps, rows = [], []
    for _, bag_ns, raw in reader.messages(connections=[conn]):
        msg = reader.deserialize(raw, conn.msgtype)
        stamps.append(_stamp_ns(msg, bag_ns))
        rows.append(extract(msg) if extract else [getattr(msg, f) for f in fields])
    columns = list(fields.values()) if fields else None
    table = pd.DataFrame(rows, columns=columns) if rows else pd.DataFrame(columns=columns)
    table.insert(0, "ns", np.asarray(stamps, dtype=np.int64))
    return table


def _increments_from_totals(totals: np.ndarray) -> np.ndarray:
    """Per-packet values from 16-bit running totals; the first packet's increment is its total."""
    totals = np.asarray(totals, dtype=np.int64)
    inc = np.empty_like(totals)
    if len(totals):
        inc[0] = totals[0]
        inc[1:] = wrap_counter(np.diff(totals), 16, signed=True)
    return inc


def _read_messages(path: Path, opts: Mapping[str, Any]) -> tuple[dict, dict, str, dict[str, pd.DataFrame]]:
    """Open the bag: ``(stored metadata, role -> topic, row-clock role, role -> raw message table)``."""
    from rosbags.highlevel import AnyReader, AnyReaderError  # optional format (see typestore)
    from rosbags.rosbag1 import ReaderError as Reader1Error
    from rosbags.rosbag2 import ReaderError as Reader2Error
    from rosbags.serde import SerdeError  # optional reader: only for ROS bags
    from rosbags.typesys import TypesysError  # optional reader: only for ROS bags

    # rosbags checks some invariants of the file's records with `assert`; a corrupt bag can trip them.
    bag_errors = (AnyReaderError, Reader1Error, Reader2Error, SerdeError, TypesysError, OSError, KeyError,
                  ValueError, IndexError, AssertionError, struct.error)
    extractors = {
        "sensor_packet": (SENSOR_PACKET_FIELDS, None),
        "bumper": (BUMPER_FIELDS, None),
        "cliff": (CLIFF_FIELDS, None),
        "cmd_vel": (None, lambda m: {"v": m.linear.x, "w": m.angular.z}),
        "odom": (None, lambda m: {"v": m.twist.twist.linear.x, "w": m.twist.twist.angular.z}),
        "joint_states": (None, lambda m: _joint_positions(
            m, tuple(opts.get("joint_names", ("left_wheel_joint", "right_wheel_joint"))))),
    }
    try:
        with AnyReader([path], default_typestore=typestore(1 if path.suffix == ".bag" else 2)) as reader:
            stored: dict[str, Any] = {}
            for conn in [c for c in reader.connections if c.topic == METADATA_TOPIC][:1]:
                for _, _, raw in reader.messages(connections=[conn]):
                    stored = json.loads(reader.deserialize(raw, conn.msgtype).data)
                    break
            topics = {**{role: "auto" for role in ROLES}, **(opts.get("topics") or {})}
            conns = _find_topics(reader.connections, topics, str(path))
            clock = next((r for r in _ROW_CLOCK if r in conns), None)
            if clock is None:
                present = sorted(f"{c.topic} ({c.msgtype})" for c in reader.connections)
                raise LogFormatError(f"{path}: no sensor topic; expected one of "
                                     f"{[(r, topics.get(r), ROLES[r]) for r in _ROW_CLOCK]}, bag has {present}")
            parts = {role: _collect(reader, conn, *extractors[role]) for role, conn in conns.items()}
    except LogFormatError as exc:
        raise exc if str(exc).startswith(str(path)) else LogFormatError(f"{path}: {exc}") from None
    except bag_errors as exc:
        raise _bag_error(path, exc) from exc
    if not isinstance(stored, dict):
        raise LogFormatError(f"{path}: topic {METADATA_TOPIC} does not hold a JSON object")
    return stored, {r: c.topic for r, c in conns.items()}, clock, parts


def read_bag(path: str | Path, options: Mapping[str, Any] | None = None,
             robot: str | None = None) -> tuple[pd.DataFrame, dict[str, Any], list[str]]:
    """Read a ROS 1 (``.bag``) or ROS 2 (directory or ``.db3``/``.mcap``) bag: ``(raw table, metadata, notes)``.

    ``options``: ``topics`` (role -> name, null to ignore a role), ``axle_length_m``,
    ``distance_angle`` (``totals``, the Brown driver's running totals, or ``increments``),
    ``joint_names`` (left, right).  The table is not yet validated.
    """
    path = Path(path)
    opts = dict(options or {})
    if path.is_file() and path.suffix in (".db3", ".mcap"):
        path = path.parent
    notes: list[str] = []
    stored, topic_list, clock, parts = _read_messages(path, opts)
    robot = robot or opts.get("robot") or stored.get("robot")
    if robot is None:
        robot = "create1" if clock == "sensor_packet" else "create2"
        notes.append(f"robot not given; assumed {robot} from the {clock} topic")
    axle = float(opts.get("axle_length_m", AXLE_M[robot]))
    base = parts.pop(clock)
    for role in [r for r, part in parts.items() if len(part) == 0]:
        del parts[role]
        notes.append(f"topic {topic_list[role]!r} ({role}) has no messages; ignored")
    if len(base) == 0:
        raise LogFormatError(f"{path}: topic {topic_list[clock]!r} has no messages")
    base = base.sort_values("ns", kind="stable").reset_index(drop=True)
    if clock == "sensor_packet" and opts.get("distance_angle", "totals") == "totals":
        for c in _TOTALS:
            base[c] = _increments_from_totals(base[c].to_numpy())
        notes.append("distance/angle: running totals of the SensorPacket turned into per-packet increments")
    for role in ("bumper", "cliff"):
        if role in parts:
            other = parts.pop(role).sort_values("ns", kind="stable")
            base = pd.merge_asof(base, other[["ns"] + [c for c in other.columns if c not in base.columns]],
                                 on="ns", direction="nearest")
            notes.append(f"{role} joined to the nearest {clock} stamp")
    if "odom" in parts:
        od = parts.pop("odom").sort_values("ns", kind="stable")
        od["left_wheel_speed"] = (od["v"] - od["w"] * axle / 2) * 1000.0
        od["right_wheel_speed"] = (od["v"] + od["w"] * axle / 2) * 1000.0
        base = pd.merge_asof(base, od[["ns", "left_wheel_speed", "right_wheel_speed"]], on="ns", direction="nearest")
        notes.append(f"left/right_wheel_speed from odom twist (axle {axle} m)")
    if "cmd_vel" in parts:
        base = _join_commands(base, parts.pop("cmd_vel"), axle, notes)
    if "joint_states" in parts:
        js = parts.pop("joint_states").sort_values("ns", kind="stable")
        for side in ("left", "right"):
            js[f"{side}_encoder_counts"] = np.rint(js[side] * COUNTS_PER_REV / (2 * np.pi))
        base = pd.merge_asof(base, js[["ns", "left_encoder_counts", "right_encoder_counts"]], on="ns",
                             direction="nearest")
        notes.append(f"encoder counts from joint_states wheel angles ({COUNTS_PER_REV} counts/rev)")
    placeholders = [c for c in stored.get("ros_placeholder_columns", []) if c in base.columns]
    if placeholders:
        base = base.drop(columns=placeholders)
        notes.append(f"{len(placeholders)} message field(s) the writer filled with 0 (no data) dropped: {placeholders}")
    if robot == "create1":
        dropped = [c for c in base.columns if c in FIELDS and "create1" not in FIELDS[c].robots]
        if dropped:
            base = base.drop(columns=dropped)
            notes.append(f"robot create1: Create 2 fields {dropped} of the messages dropped")
    origin = int(stored.get("t_origin_ns", base["ns"].iloc[0]))
    base.insert(0, "t", (base.pop("ns").to_numpy() - origin) / 1e9)
    recorded = datetime.fromtimestamp(origin / 1e9, tz=timezone.utc).isoformat()
    meta = {k: v for k, v in stored.items() if k not in ("t_origin_ns", "ros_placeholder_columns")}
    meta.update({"robot": robot, "source_format": "ros1" if path.suffix == ".bag" else "ros2",
                 "source_file": str(path), "ros_topics": topic_list,
                 # a bag of ours keeps the original recorded_at (maybe None); a real bag: its first stamp
                 "recorded_at": stored.get("recorded_at") if stored else recorded})
    return base, meta, notes


def _joint_positions(msg, names: tuple[str, str]) -> dict[str, float]:
    names_in = list(msg.name)
    try:
        return {side: float(msg.position[names_in.index(n)]) for side, n in zip(("left", "right"), names)}
    except (ValueError, IndexError):
        raise LogFormatError(f"joint_states message without joints {names} (has {names_in}); set "
                             f"options.joint_names") from None


def _join_commands(base: pd.DataFrame, cmd: pd.DataFrame, axle: float, notes: list[str]) -> pd.DataFrame:
    cmd = cmd.sort_values("ns", kind="stable")
    left = np.rint((cmd["v"].to_numpy() - cmd["w"].to_numpy() * axle / 2) * 1000.0)
    right = np.rint((cmd["v"].to_numpy() + cmd["w"].to_numpy() * axle / 2) * 1000.0)
    clipped = int(((np.abs(left) > 500) | (np.abs(right) > 500)).sum())
    cmd = pd.DataFrame({"ns": cmd["ns"].to_numpy(), "requested_left_velocity": np.clip(left, -500, 500),
                        "requested_right_velocity": np.clip(right, -500, 500)})
    out = pd.merge_asof(base, cmd, on="ns", direction="backward")
    before = out["requested_left_velocity"].isna()
    out[["requested_left_velocity", "requested_right_velocity"]] = out[
        ["requested_left_velocity", "requested_right_velocity"]].fillna(0.0)
    notes.append(f"requested_left/right_velocity from cmd_vel (axle {axle} m), held until the next command"
                 + (f"; {int(before.sum())} row(s) before the first command set to 0" if before.any() else "")
                 + (f"; {clipped} command(s) beyond the OI's +-500 mm/s clipped" if clipped else ""))
    return out


# -- writer --------------------------------------------------------------------------------------

def _time(store, ns: int):
    return store.types["builtin_interfaces/msg/Time"](sec=int(ns // 10**9), nanosec=int(ns % 10**9))


def _header(store, version: int, ns: int, seq: int, frame: str = "base_footprint"):
    Header = store.types["std_msgs/msg/Header"]
    if version == 1:
        return Header(seq=seq, stamp=_time(store, ns), frame_id=frame)
    return Header(stamp=_time(store, ns), frame_id=frame)


def _origin_ns(metadata: Mapping[str, Any]) -> int:
    recorded = metadata.get("recorded_at")
    if recorded:
        try:
            stamp = datetime.fromisoformat(str(recorded))
            if stamp.tzinfo is None:
                stamp = stamp.replace(tzinfo=timezone.utc)
            return int(round(stamp.timestamp())) * 10**9
        except ValueError:
            pass
    return _DEFAULT_ORIGIN_NS


def write_bag(df: pd.DataFrame, path: str | Path, metadata: Mapping[str, Any] | None = None, version: int = 1,
              driver: str | None = None, compression: str | None = "bz2", axle_length_m: float | None = None) -> Path:
    """Write a table as a ROS bag of the driver's message types, one sensor message per row.

    ``driver``: ``irobot_create_2_1`` (``/sensorPacket``; the default for a Create 1) or
    ``create_driver`` (``/bumper`` and ``/cliff``; the default for a Create 2).  Also written when
    the table has the columns: ``/cmd_vel`` at every change of the requested wheel velocities,
    ``/odom`` with the actual wheel speeds, ``/joint_states`` with the encoder counts as wheel
    angles (create_driver), and ``/transfer_log/metadata`` with the metadata and the time origin.
    Stamps are ``origin + round(t * 1e9)`` ns.  ``version`` 1 writes a ``.bag`` file, 2 a rosbag2
    directory (sqlite3); ``compression`` (``bz2``, ``lz4`` or None) applies to ROS 1 chunks.
    """
    from rosbags.rosbag1 import Writer as Writer1  # optional format (see typestore)
    from rosbags.rosbag2 import Writer as Writer2

    path = Path(path)
    meta = dict(metadata or {})
    robot = meta.get("robot") or ("create2" if "light_bump_left_signal" in df.columns else "create1")
    table = conform(df, robot=robot, source=str(path))
    driver = driver or ("irobot_create_2_1" if robot == "create1" else "create_driver")
    if driver not in ("irobot_create_2_1", "create_driver"):
        raise ValueError(f"driver must be 'irobot_create_2_1' or 'create_driver', got {driver!r}")
    axle = float(axle_length_m if axle_length_m is not None else AXLE_M[robot])
    store = typestore(version)
    origin = _origin_ns(meta)
    ns = origin + np.rint(table["t"].to_numpy() * 1e9).astype(np.int64)
    if (ns <= origin - 1).any():
        raise LogFormatError(f"{path}: times before the origin {origin} ns cannot be stamped")
    path.parent.mkdir(parents=True, exist_ok=True)
    if version == 1:
        if path.is_file():
            path.unlink()          # like the other writers: a .bag file is replaced
        writer = Writer1(path)
        if compression:
            writer.set_compression(getattr(Writer1.CompressionFormat, compression.upper()))
    else:
        if path.exists():
            raise LogFormatError(f"{path}: exists; a ROS 2 bag is a directory, remove it first")
        writer = Writer2(path, version=8)
    serialize = store.serialize_ros1 if version == 1 else store.serialize_cdr

    def connection(topic: str, msgtype: str):
        return writer.add_connection(topic, msgtype, typestore=store)

    with writer:
        meta_conn = connection(METADATA_TOPIC, "std_msgs/msg/String")
        filled = _placeholder_columns(table, driver)
        doc = json.dumps({**meta, "robot": robot, "t_origin_ns": origin, "driver": driver,
                          "ros_placeholder_columns": filled}, default=str, sort_keys=True)
        writer.write(meta_conn, int(ns[0]) if len(ns) else origin,
                     serialize(store.types["std_msgs/msg/String"](data=doc), "std_msgs/msg/String"))
        streams = _sensor_streams(table, driver, store, version)
        if {"requested_left_velocity", "requested_right_velocity"} <= set(table.columns):
            streams.append(_cmd_vel_stream(table, store, axle))
        if {"left_wheel_speed", "right_wheel_speed"} <= set(table.columns):
            streams.append(_odom_stream(table, store, version, axle))
        if driver == "create_driver" and {"left_encoder_counts", "right_encoder_counts"} <= set(table.columns):
            streams.append(_joint_stream(table, store, version))
        conns = [(connection(topic, msgtype), msgtype, rows, build) for topic, msgtype, rows, build in streams]
        events = sorted((int(ns[i]), k, i) for k, (_, _, rows, _) in enumerate(conns) for i in rows)
        for stamp, k, i in events:
            conn, msgtype, _, build = conns[k]
            writer.write(conn, stamp, serialize(build(i, stamp), msgtype))
    return path


def _placeholder_columns(table: pd.DataFrame, driver: str) -> list[str]:
    """Message fields the table has no column for: written as 0, dropped again by :func:`read_bag`."""
    if driver == "irobot_create_2_1":
        fields = SENSOR_PACKET_FIELDS.values()
    else:
        fields = list(BUMPER_FIELDS.values())
        if any(c in table.columns for c in CLIFF_FIELDS.values()):
            fields += list(CLIFF_FIELDS.values())
    return sorted(c for c in fields if c not in table.columns)


def _column(table: pd.DataFrame, name: str, dtype=int) -> list:
    return table[name].astype(dtype).tolist() if name in table.columns else [dtype(0)] * len(table)


def _sensor_streams(table: pd.DataFrame, driver: str, store, version: int) -> list:
    rows = range(len(table))
    if driver == "irobot_create_2_1":
        Msg = store.types[ROLES["sensor_packet"]]
        cols = {}
        for field, column in SENSOR_PACKET_FIELDS.items():
            kind = bool if (column in FIELDS and FIELDS[column].is_bool) or field in (
                "wall", "virtualWall", "advance", "play", "homeBase", "internalCharger") else int
            cols[field] = _column(table, column, kind)
        for c in _TOTALS:
            if c in table.columns:
                cols[c] = wrap_counter(np.cumsum(table[c].to_numpy(np.int64)), 16, signed=True).tolist()

        def sensor_packet(i, stamp):
            return Msg(header=_header(store, version, stamp, i), **{f: cols[f][i] for f in cols})
        return [("/sensorPacket", ROLES["sensor_packet"], rows, sensor_packet)]

    streams = []
    for role, fields in (("bumper", BUMPER_FIELDS), ("cliff", CLIFF_FIELDS)):
        if role == "cliff" and not any(c in table.columns for c in fields.values()):
            continue
        Msg = store.types[ROLES[role]]
        cols = {f: _column(table, c, bool if FIELDS[c].is_bool else int) for f, c in fields.items()}

        def build(i, stamp, Msg=Msg, cols=cols):
            return Msg(header=_header(store, version, stamp, i), **{f: cols[f][i] for f in cols})
        streams.append((DEFAULT_TOPICS[role], ROLES[role], rows, build))
    return streams


def _cmd_vel_stream(table: pd.DataFrame, store, axle: float):
    left = table["requested_left_velocity"].to_numpy(np.int64)
    right = table["requested_right_velocity"].to_numpy(np.int64)
    changed = np.ones(len(table), bool)
    changed[1:] = (left[1:] != left[:-1]) | (right[1:] != right[:-1])
    Twist, Vector3 = store.types["geometry_msgs/msg/Twist"], store.types["geometry_msgs/msg/Vector3"]

    def build(i, stamp):
        v = (left[i] + right[i]) / 2000.0
        w = (right[i] - left[i]) / 1000.0 / axle
        return Twist(linear=Vector3(x=v, y=0.0, z=0.0), angular=Vector3(x=0.0, y=0.0, z=w))
    return ("/cmd_vel", ROLES["cmd_vel"], np.flatnonzero(changed).tolist(), build)


def _odom_stream(table: pd.DataFrame, store, version: int, axle: float):
    left = table["left_wheel_speed"].to_numpy(float)
    right = table["right_wheel_speed"].to_numpy(float)
    T = store.types
    cov = np.zeros(36)

    def build(i, stamp):
        v, w = (left[i] + right[i]) / 2000.0, (right[i] - left[i]) / 1000.0 / axle
        pose = T["geometry_msgs/msg/PoseWithCovariance"](
            pose=T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](x=0.0, y=0.0, z=0.0),
                                             orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)),
            covariance=cov)
        twist = T["geometry_msgs/msg/TwistWithCovariance"](
            twist=T["geometry_msgs/msg/Twist"](linear=T["geometry_msgs/msg/Vector3"](x=v, y=0.0, z=0.0),
                                               angular=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=w)),
            covariance=cov)
        return T["nav_msgs/msg/Odometry"](header=_header(store, version, stamp, i, "odom"),
                                          child_frame_id="base_footprint", pose=pose, twist=twist)
    return ("/odom", ROLES["odom"], range(len(table)), build)


def _joint_stream(table: pd.DataFrame, store, version: int):
    scale = 2 * np.pi / COUNTS_PER_REV
    left = table["left_encoder_counts"].to_numpy(np.int64) * scale
    right = table["right_encoder_counts"].to_numpy(np.int64) * scale
    JointState = store.types["sensor_msgs/msg/JointState"]

    def build(i, stamp):
        return JointState(header=_header(store, version, stamp, i), name=["left_wheel_joint", "right_wheel_joint"],
                          position=np.array([left[i], right[i]]), velocity=np.zeros(2), effort=np.zeros(0))
    return ("/joint_states", ROLES["joint_states"], range(len(table)), build)
