"""Open Interface (OI) *commands*: the bytes a controller sends to an iRobot Create / Create 2 / Roomba.

Facts (shared/reference/create-robot-facts.md, Create 2 OI manual): a command is one opcode byte and a fixed number
of data bytes, except Song (140: ``[140][song][n][note dur]*n``, 2 + 2n data bytes), Stream (148: ``[148][N][id]*N``)
and Query List (149: ``[149][N][id]*N``), whose length is in their first data byte(s).  Multi-byte values are 16-bit
two's complement, high byte first.  Drive Direct (145) gives the RIGHT wheel first.

:data:`DATA_BYTES` lists the data length of every opcode of the Create 2 OI, so that a robot (``sim.serve``) can skip
a command it does not act on as a whole instead of reading its data bytes as further opcodes.  :class:`CommandParser`
splits a byte stream into :class:`Command` records incrementally; an unknown opcode byte is skipped and counted (what
a real robot does with one is not documented).

The ``encode_*`` helpers build the commands a controller (``transfer.live``) sends.
"""
from __future__ import annotations

import struct
from dataclasses import dataclass
from typing import Iterable

__all__ = ["OP", "DATA_BYTES", "NAMES", "Command", "CommandParser", "encode", "start", "safe", "full", "stop",
           "drive", "drive_direct", "stream", "pause_stream", "sensors", "query_list", "STRAIGHT", "SPIN_CCW",
           "SPIN_CW", "MODES"]


class OP:
    """Opcodes (Create 2 OI)."""
    RESET, START, BAUD, SAFE, FULL, POWER, SPOT, CLEAN, MAX = 7, 128, 129, 131, 132, 133, 134, 135, 136
    DRIVE, MOTORS, LEDS, SONG, PLAY, SENSORS, SEEK_DOCK, PWM_MOTORS = 137, 138, 139, 140, 141, 142, 143, 144
    DRIVE_DIRECT, DRIVE_PWM, STREAM, QUERY_LIST, PAUSE_RESUME = 145, 146, 148, 149, 150
    SCHEDULING_LEDS, DIGIT_LEDS_RAW, DIGIT_LEDS_ASCII, BUTTONS, SCHEDULE, SET_DAY_TIME, STOP = (
        162, 163, 164, 165, 167, 168, 173)


#: opcode -> data bytes after it; None = variable (Song, Stream, Query List: see :func:`_variable_length`).
DATA_BYTES: dict[int, int | None] = {
    OP.RESET: 0, OP.START: 0, OP.BAUD: 1, OP.SAFE: 0, OP.FULL: 0, OP.POWER: 0, OP.SPOT: 0, OP.CLEAN: 0, OP.MAX: 0,
    OP.DRIVE: 4, OP.MOTORS: 1, OP.LEDS: 3, OP.SONG: None, OP.PLAY: 1, OP.SENSORS: 1, OP.SEEK_DOCK: 0,
    OP.PWM_MOTORS: 3, OP.DRIVE_DIRECT: 4, OP.DRIVE_PWM: 4, OP.STREAM: None, OP.QUERY_LIST: None,
    OP.PAUSE_RESUME: 1, OP.SCHEDULING_LEDS: 2, OP.DIGIT_LEDS_RAW: 4, OP.DIGIT_LEDS_ASCII: 4, OP.BUTTONS: 1,
    OP.SCHEDULE: 15, OP.SET_DAY_TIME: 3, OP.STOP: 0,
}

NAMES: dict[int, str] = {v: k.lower() for k, v in vars(OP).items() if isinstance(v, int)}

#: Drive (137) radius special cases.
STRAIGHT, SPIN_CCW, SPIN_CW = 32767, 1, -1
#: Packet 35, OI mode.
MODES = {0: "off", 1: "passive", 2: "safe", 3: "full"}


@dataclass(frozen=True)
class Command:
    """One command as received: opcode and its data bytes."""

    opcode: int
    data: bytes = b""

    @property
    def name(self) -> str:
        return NAMES.get(self.opcode, f"opcode_{self.opcode}")

    def words(self) -> tuple[int, ...]:
        """The data as signed 16-bit big-endian values (Drive, Drive Direct)."""
        return struct.unpack(f">{len(self.data) // 2}h", self.data[: len(self.data) // 2 * 2])

    def __bytes__(self) -> bytes:
        return bytes([self.opcode]) + self.data


def _variable_length(opcode: int, head: bytes) -> int | None:
    """Data length of a variable-length command from its first data bytes, or None when more are needed."""
    if opcode in (OP.STREAM, OP.QUERY_LIST):
        return 1 + head[0] if head else None
    if opcode == OP.SONG:  # [song][n][note dur]*n
        return 2 + 2 * head[1] if len(head) >= 2 else None
    raise KeyError(opcode)


class CommandParser:
    """Split a byte stream into commands, across reads.  ``unknown`` counts opcode bytes not in the OI."""

    def __init__(self):
        self._buf = bytearray()
        self.unknown = 0
        self.commands = 0

    @property
    def pending(self) -> int:
        """Bytes of an incomplete command waiting for more data."""
        return len(self._buf)

    def feed(self, data: bytes) -> list[Command]:
        self._buf += data
        out: list[Command] = []
        buf = self._buf
        i = 0
        while i < len(buf):
            op = buf[i]
            if op not in DATA_BYTES:
                self.unknown += 1
                i += 1
                continue
            n = DATA_BYTES[op]
            if n is None:
                n = _variable_length(op, bytes(buf[i + 1:i + 3]))
                if n is None:
                    break
            if i + 1 + n > len(buf):
                break
            out.append(Command(op, bytes(buf[i + 1:i + 1 + n])))
            i += 1 + n
        del buf[:i]
        self.commands += len(out)
        return out


# ------------------------------------------------------------------------------------------------- encoders
def encode(opcode: int, data: Iterable[int] = ()) -> bytes:
    data = bytes(data)
    n = DATA_BYTES.get(opcode, -1)
    if n == -1:
        raise ValueError(f"opcode {opcode} is not an Open Interface command")
    if n is not None and len(data) != n:
        raise ValueError(f"{NAMES[opcode]} ({opcode}) takes {n} data bytes, got {len(data)}")
    return bytes([opcode]) + data


def _words(*values: int) -> bytes:
    return struct.pack(f">{len(values)}h", *values)


def start() -> bytes:
    """128 Start: opens the OI in Passive mode (sensors, no driving)."""
    return encode(OP.START)


def safe() -> bytes:
    """131 Safe: driving allowed; the robot stops itself on a cliff, a wheel drop or the charger."""
    return encode(OP.SAFE)


def full() -> bytes:
    """132 Full: driving allowed, no protection."""
    return encode(OP.FULL)


def stop() -> bytes:
    """173 Stop (Create 2): closes the OI; the robot stops streaming and answering until Start."""
    return encode(OP.STOP)


def _speed(v: float, what: str) -> int:
    v = int(round(v))
    if not -500 <= v <= 500:
        raise ValueError(f"{what}: {v} mm/s is outside the OI range -500..500 mm/s")
    return v


def drive(velocity: float, radius: int) -> bytes:
    """137 Drive: velocity -500..500 mm/s, radius -2000..2000 mm (32767/32768 straight, 1 / -1 spin ccw / cw)."""
    r = int(radius)
    if r == 32768:
        r = -32768
    if not (-2000 <= r <= 2000 or r in (32767, -32768)):
        raise ValueError(f"drive radius: {radius} mm is outside -2000..2000 (or 32767/32768 for straight)")
    return encode(OP.DRIVE, _words(_speed(velocity, "drive velocity"), r))


def drive_direct(right: float, left: float) -> bytes:
    """145 Drive Direct: RIGHT wheel first, each -500..500 mm/s."""
    return encode(OP.DRIVE_DIRECT, _words(_speed(right, "right wheel"), _speed(left, "left wheel")))


def stream(ids: Iterable[int]) -> bytes:
    """148 Stream ``[148][N][id]*N``: a frame of these packets every 15 ms."""
    ids = list(ids)
    if not ids or len(ids) > 255:
        raise ValueError(f"stream: 1..255 packet ids, got {len(ids)}")
    return bytes([OP.STREAM, len(ids), *ids])


def pause_stream(resume: bool = False) -> bytes:
    """150 Pause/Resume Stream: 0 pauses, 1 resumes."""
    return encode(OP.PAUSE_RESUME, [1 if resume else 0])


def sensors(packet_id: int) -> bytes:
    """142 Sensors: one packet (or group) once."""
    return encode(OP.SENSORS, [packet_id])


def query_list(ids: Iterable[int]) -> bytes:
    """149 Query List ``[149][N][id]*N``: the packets once, data only, in order."""
    ids = list(ids)
    return bytes([OP.QUERY_LIST, len(ids), *ids])
