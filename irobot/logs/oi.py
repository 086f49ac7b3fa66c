"""Raw iRobot Open Interface (OI) sensor-stream captures: packet table, frame parser, encoder.

A capture is the byte stream read from the robot's serial port after the Stream command
(opcode 148, ``[148][N][id1]...[idN]``).  Every 15 ms the robot sends one frame

    [19][n][id1][data1...][id2][data2...]...[checksum]

where ``n`` counts the bytes between itself and the checksum, two-byte values are big-endian
(high byte first), and the low 8 bits of the sum of *all* bytes of the frame, header 19 through
checksum, are 0 (the rule working drivers use; the Create 1 manual's example leaves the header
out of the sum, the Create 2 manual includes it).

Packet sizes are those of the Create 1 OI (ids 7-42) and the Create 2 OI (ids 43-58), and group
ids (0-6, 100, 101, 106, 107) are expanded into their member packets.

Parsing (:func:`scan_frames`) resynchronises after garbage: a frame is accepted only when its
header, its id list (known ids whose sizes add up to exactly ``n``) and its checksum all fit.
Rejected and counted: frames with a bad checksum (well-formed, or of a neighbouring frame's
length with a damaged id byte) and frames cut short (by the end of the capture or by the next
valid frame); the bytes outside accepted frames are counted too.

Time comes either from a sidecar of host receive times (``<capture>.times.csv``: lines
``byte_offset,t`` -- at host time ``t`` the bytes from ``byte_offset`` on had arrived, one line
per read of the port) or from the 15 ms stream period, counting the bytes between accepted frames
as lost frames of the previous frame's length.  With a sidecar, the last frame of a read gets the
read's receive time and the earlier frames of that read are spread back from it at the stream
period (:func:`times_from_sidecar`), so that a read holding a backlog of frames gives each frame a
time of its own.  Frames the robot never sent cannot be seen without a sidecar.

The sidecar may start with one comment line ``# metadata: {json}``, which the reader returns as
file metadata (a real capture script need not write it).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping

import numpy as np
import pandas as pd

from irobot.logs.derive import unwrap_counter, wrap_counter
from irobot.logs.schema import FIELDS, LogFormatError, conform

__all__ = [
    "HEADER",
    "STREAM_PERIOD_S",
    "MIN_FRAME_SHARE",
    "Packet",
    "PACKETS",
    "GROUPS",
    "Layout",
    "ScanResult",
    "scan_frames",
    "decode_frames",
    "encode_frames",
    "packets_for_table",
    "read_oi",
    "write_oi",
    "sidecar_path",
]

HEADER = 19
STREAM_PERIOD_S = 0.015
#: A capture with less than this share of its bytes inside valid frames is refused (:func:`read_oi`).
MIN_FRAME_SHARE = 0.5


@dataclass(frozen=True)
class Packet:
    """One OI sensor packet: id, data bytes, signedness and the table column(s) it fills.

    ``columns`` has one name for value packets, or one name per bit (bit 0 first) for the bit
    packets 7 and 45 that the schema splits into booleans.
    """

    id: int
    size: int
    signed: bool
    columns: tuple[str, ...]

    @property
    def is_bits(self) -> bool:
        return len(self.columns) > 1


# Sizes and signedness from the OI manuals; names for packets the schema does not define are
# kept as extra columns with an "oi_" prefix.
_RAW: list[tuple[int, int, bool, str]] = [
    (7, 1, False, ""), (8, 1, False, "oi_wall"), (9, 1, False, ""), (10, 1, False, ""),
    (11, 1, False, ""), (12, 1, False, ""), (13, 1, False, "oi_virtual_wall"),
    (14, 1, False, "oi_wheel_overcurrents"), (15, 1, False, "oi_dirt_detect"), (16, 1, False, "oi_unused_16"),
    (17, 1, False, "oi_infrared_character_omni"), (18, 1, False, "oi_buttons"),
    (19, 2, True, ""), (20, 2, True, ""), (21, 1, False, "oi_charging_state"), (22, 2, False, "oi_voltage"),
    (23, 2, True, "oi_current"), (24, 1, True, "oi_temperature"), (25, 2, False, "oi_battery_charge"),
    (26, 2, False, "oi_battery_capacity"), (27, 2, False, ""), (28, 2, False, ""), (29, 2, False, ""),
    (30, 2, False, ""), (31, 2, False, ""), (32, 1, False, "oi_cargo_bay_digital_inputs"),
    (33, 2, False, "oi_cargo_bay_analog_signal"), (34, 1, False, "oi_charging_sources_available"),
    (35, 1, False, "oi_mode"), (36, 1, False, "oi_song_number"), (37, 1, False, "oi_song_playing"),
    (38, 1, False, "oi_number_of_stream_packets"), (39, 2, True, ""), (40, 2, True, ""), (41, 2, True, ""),
    (42, 2, True, ""), (43, 2, True, ""), (44, 2, True, ""), (45, 1, False, ""),
    (46, 2, False, ""), (47, 2, False, ""), (48, 2, False, ""), (49, 2, False, ""), (50, 2, False, ""),
    (51, 2, False, ""), (52, 1, False, "oi_infrared_character_left"), (53, 1, False, "oi_infrared_character_right"),
    (54, 2, True, "oi_left_motor_current"), (55, 2, True, "oi_right_motor_current"),
    (56, 2, True, "oi_main_brush_motor_current"), (57, 2, True, "oi_side_brush_motor_current"),
    (58, 1, False, "oi_stasis"),
]


def _columns_for(pid: int, extra_name: str) -> tuple[str, ...]:
    schema = [f for f in FIELDS.values() if f.packet == pid]
    if not schema:
        return (extra_name,)
    if schema[0].bit is not None:
        return tuple(f.name for f in sorted(schema, key=lambda f: f.bit))
    return (schema[0].name,)


#: id -> Packet for every single sensor packet of the Create 1 and Create 2 OI.
PACKETS: dict[int, Packet] = {pid: Packet(pid, size, signed, _columns_for(pid, name))
                              for pid, size, signed, name in _RAW}

#: group packet id -> member packet ids, in wire order (OI manuals).
GROUPS: dict[int, tuple[int, ...]] = {
    0: tuple(range(7, 27)), 1: tuple(range(7, 17)), 2: tuple(range(17, 21)), 3: tuple(range(21, 27)),
    4: tuple(range(27, 35)), 5: tuple(range(35, 43)), 6: tuple(range(7, 43)), 100: tuple(range(7, 59)),
    101: tuple(range(43, 59)), 106: tuple(range(46, 52)), 107: tuple(range(54, 59)),
}

#: id -> data bytes, group ids included.
_SIZES: dict[int, int] = {pid: p.size for pid, p in PACKETS.items()}
_SIZES.update({gid: sum(PACKETS[m].size for m in members) for gid, members in GROUPS.items()})

_ENCODER_COLUMNS = ("left_encoder_counts", "right_encoder_counts")


@dataclass(frozen=True)
class Layout:
    """The id list of a frame and where each member packet's data sits in the frame."""

    ids: tuple[int, ...]
    length: int                              # whole frame, header to checksum
    id_offsets: tuple[int, ...]              # offset of each id byte in the frame
    leaves: tuple[tuple[int, int], ...]      # (single packet id, data offset) after group expansion

    @classmethod
    def from_ids(cls, ids: Iterable[int]) -> "Layout":
        ids = tuple(ids)
        offset = 2
        id_offsets, leaves = [], []
        for pid in ids:
            id_offsets.append(offset)
            offset += 1
            for member in GROUPS.get(pid, (pid,)):
                leaves.append((member, offset))
                offset += PACKETS[member].size
        return cls(ids, offset + 1, tuple(id_offsets), tuple(leaves))

    def matches(self, data: bytes, start: int) -> bool:
        return all(data[start + o] == pid for o, pid in zip(self.id_offsets, self.ids))


def _parse_ids(data: bytes, start: int, n: int) -> tuple[int, ...] | None:
    """The id list of a candidate frame at ``start`` declaring ``n`` bytes, or None if ill-formed."""
    ids = []
    j, end = start + 2, start + 2 + n
    while j < end:
        size = _SIZES.get(data[j])
        if size is None:
            return None
        ids.append(data[j])
        j += 1 + size
    return tuple(ids) if j == end and ids else None


@dataclass
class ScanResult:
    """Accepted frames of a capture and what was rejected."""

    n_bytes: int
    starts: np.ndarray                        # byte offset of each accepted frame
    layout_index: np.ndarray                  # index into ``layouts`` per accepted frame
    layouts: list[Layout] = field(default_factory=list)
    bad_checksum: int = 0                     # well-formed frames whose checksum failed
    truncated: int = 0                        # frames cut short by the next frame or the end
    outside_bytes: int = 0                    # bytes not inside any accepted frame

    @property
    def lengths(self) -> np.ndarray:
        sizes = np.array([lay.length for lay in self.layouts], dtype=np.int64)
        return sizes[self.layout_index] if len(self.starts) else np.zeros(0, dtype=np.int64)

    @property
    def n_frames(self) -> int:
        return len(self.starts)

    def counts(self) -> dict[str, int]:
        return {"frames": self.n_frames, "bad_checksum": self.bad_checksum, "truncated": self.truncated,
                "bytes_outside_frames": self.outside_bytes, "bytes": self.n_bytes}


def scan_frames(data: bytes) -> ScanResult:
    """Find the valid frames in a raw capture (see the module docstring for the rules).

    Never raises on any input; an input without a single valid frame gives an empty result.
    """
    data = bytes(data)
    size = len(data)
    csum = np.concatenate(([0], np.cumsum(np.frombuffer(data, dtype=np.uint8), dtype=np.int64))).tolist()
    header = bytes([HEADER])
    layouts: list[Layout] = []
    index_of: dict[tuple[int, ...], int] = {}
    starts: list[int] = []
    which: list[int] = []
    bad_spans: list[tuple[int, int]] = []
    bad_until = -1
    last: int | None = None
    i = data.find(header)
    while i != -1 and i + 1 < size:
        n = data[i + 1]
        end = i + 3 + n
        if end > size:
            i = data.find(header, i + 1)
            continue
        if last is not None and layouts[last].length == n + 3 and layouts[last].matches(data, i):
            k = last
        else:
            ids = _parse_ids(data, i, n)
            if ids is None:
                i = data.find(header, i + 1)
                continue
            k = index_of.get(ids)
            if k is None:
                k = index_of[ids] = len(layouts)
                layouts.append(Layout.from_ids(ids))
        if (csum[end] - csum[i]) & 0xFF:
            if i >= bad_until:
                bad_spans.append((i, end))
                bad_until = end
            i = data.find(header, i + 1)
            continue
        starts.append(i)
        which.append(k)
        last = k
        i = data.find(header, end)
    result = ScanResult(size, np.array(starts, dtype=np.int64), np.array(which, dtype=np.int64), layouts)
    ends = result.starts + result.lengths
    result.outside_bytes = int(size - (ends - result.starts).sum())
    # A rejected frame that the next accepted frame starts inside was cut short, not corrupted.
    for s, e in bad_spans:
        k = int(np.searchsorted(result.starts, s, side="right"))
        if k < result.n_frames and result.starts[k] < e:
            result.truncated += 1
        else:
            result.bad_checksum += 1
    # A header at the start of a gap: a frame running past the gap was cut short; one of the
    # length of a neighbouring frame, with a damaged id byte, is a corrupted frame.
    rejected = {s for s, _ in bad_spans}
    lengths = result.lengths.tolist()
    gap_starts = [0] + ends.tolist()
    gap_ends = result.starts.tolist() + [size]
    for k, (g0, g1) in enumerate(zip(gap_starts, gap_ends)):
        if g1 <= g0 or g0 in rejected or data[g0] != HEADER:
            continue
        if g0 + 1 >= size or g0 + 3 + data[g0 + 1] > g1:
            result.truncated += 1
        elif data[g0 + 1] + 3 in lengths[max(k - 1, 0):k + 1]:
            result.bad_checksum += 1
    return result


def decode_frames(data: bytes, scan: ScanResult) -> pd.DataFrame:
    """Decode the accepted frames into one row each, columns named by :data:`PACKETS`.

    Bit packets 7 and 45 become booleans; encoder counts (43/44) are returned unwrapped.  Frames
    of different layouts give NaN where a packet is absent.
    """
    buf = np.frombuffer(bytes(data), dtype=np.uint8)
    parts = []
    for k, layout in enumerate(scan.layouts):
        rows = np.flatnonzero(scan.layout_index == k)
        if rows.size == 0:
            continue
        block = buf[scan.starts[rows][:, None] + np.arange(layout.length)]
        cols: dict[str, np.ndarray] = {}
        for pid, off in layout.leaves:
            packet = PACKETS[pid]
            if packet.size == 1:
                value = block[:, off].astype(np.int8 if packet.signed else np.uint8)
            else:
                value = (block[:, off].astype(np.uint16) << 8) | block[:, off + 1]
                if packet.signed:
                    value = value.view(np.int16)
            if packet.is_bits:
                for bit, name in enumerate(packet.columns):
                    cols[name] = ((value >> bit) & 1).astype(bool)
            else:
                cols[packet.columns[0]] = value
        parts.append(pd.DataFrame(cols, index=rows))
    if not parts:
        return pd.DataFrame()
    table = parts[0] if len(parts) == 1 else pd.concat(parts).sort_index()
    for name in _ENCODER_COLUMNS:
        if name in table and table[name].notna().all():
            table[name] = unwrap_counter(table[name].to_numpy())
    return table.reset_index(drop=True)


def times_from_period(scan: ScanResult, period: float = STREAM_PERIOD_S, t0: float = 0.0) -> np.ndarray:
    """Frame times from the stream period: bytes between frames count as lost frames."""
    if scan.n_frames == 0:
        return np.zeros(0)
    lengths = scan.lengths
    gaps = scan.starts[1:] - (scan.starts[:-1] + lengths[:-1])
    slots = np.concatenate(([0], np.cumsum(1 + np.rint(gaps / lengths[:-1]).astype(np.int64))))
    return t0 + period * slots


def sidecar_path(path: str | Path) -> Path:
    """Where the host receive times of a capture live: ``<capture>.times.csv``."""
    path = Path(path)
    return path.with_name(path.name + ".times.csv")


def _read_sidecar(path: Path) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    meta: dict[str, Any] = {}
    text = path.read_text()
    lines = text.splitlines()
    body_start = 0
    for body_start, line in enumerate(lines):
        if not line.startswith("#"):
            break
        if line.startswith("# metadata:"):
            try:
                meta = json.loads(line.split(":", 1)[1])
                if not isinstance(meta, dict):
                    raise ValueError(f"expected a JSON object, got {type(meta).__name__}")
            except ValueError as exc:
                raise LogFormatError(f"{path}: line {body_start + 1}: expected '# metadata: <json>' ({exc})") from exc
    else:
        body_start = len(lines)
    body = lines[body_start:]
    if not body or [c.strip() for c in body[0].split(",")] != ["byte_offset", "t"]:
        raise LogFormatError(f"{path}: line {body_start + 1}: expected the header 'byte_offset,t'")
    offsets, times = [], []
    for lineno, line in enumerate(body[1:], start=body_start + 2):
        if not line.strip():
            continue
        parts = line.split(",")
        try:
            if len(parts) != 2:
                raise ValueError
            offsets.append(int(parts[0]))
            times.append(float(parts[1]))
        except ValueError:
            raise LogFormatError(f"{path}: line {lineno}: expected '<integer byte offset>,<time in s>', "
                                 f"got {line!r}") from None
    off = np.array(offsets, dtype=np.int64)
    if len(off) and (np.diff(off) < 0).any():
        i = int(np.flatnonzero(np.diff(off) < 0)[0]) + 1
        raise LogFormatError(f"{path}: row {i}: byte offsets must not decrease ({off[i - 1]} then {off[i]})")
    return off, np.array(times, dtype=float), meta


def times_from_sidecar(scan: ScanResult, offsets: np.ndarray, times: np.ndarray, source: str = "",
                       period: float = STREAM_PERIOD_S) -> np.ndarray:
    """Frame times from the host receive times of the reads: unique and increasing where the reads' times are.

    A frame is complete when the read holding its last byte has arrived, at that read's receive time ``T`` (the
    sidecar line with the largest byte offset <= the frame's last byte).  The ``m`` frames completed by one read
    (``k = 0 .. m-1``) left the robot one stream period ``P`` apart, the last one just before ``T``, so

        t_k = T - (m - 1 - k) P.

    Where that reaches back to or before the time ``T'`` of the previous read that completed frames (a read that
    waited long, or a period longer than the robot's), the frames are spread evenly between the two reads instead:

        t_k = T - (m - 1 - k) (T - T') / m,

    so ``T' < t_0 < ... < t_{m-1} = T``.  The last frame of every read keeps the read's receive time; consecutive
    reads with the same receive time count as one read.  (Where the receive times go backwards -- no capture
    writer does that -- the frames of each read are spread back at ``P`` and the validator reports the step back.)
    """
    last_byte = scan.starts + scan.lengths - 1
    chunk = np.searchsorted(offsets, last_byte, side="right") - 1
    if len(chunk) and chunk.min() < 0:
        raise LogFormatError(f"{source}: frame at byte {int(scan.starts[chunk < 0][0])} lies before the first "
                             f"sidecar byte offset {int(offsets[0]) if len(offsets) else 'none'}")
    T = np.asarray(times, dtype=float)[chunk]
    n = len(T)
    if n == 0:
        return T
    first = np.flatnonzero(np.concatenate(([True], T[1:] != T[:-1])))  # the first frame of each read
    m = np.diff(np.append(first, n))                                    # frames per read
    read = np.repeat(np.arange(len(first)), m)                         # the read of each frame
    before_last = (first + m - 1)[read] - np.arange(n)                 # m - 1 - k
    Tr = T[first]
    prev = np.concatenate(([-np.inf], Tr[:-1]))
    even = (Tr - (m - 1) * period <= prev) & (Tr > prev)
    step = np.where(even, (Tr - np.where(even, prev, 0.0)) / m, float(period))
    return T - before_last * step[read]


def read_oi(path: str | Path, robot: str | None = None, period: float = STREAM_PERIOD_S,
            sidecar: str | Path | None | bool = None) -> tuple[pd.DataFrame, dict[str, Any], dict[str, int]]:
    """Read a raw OI stream capture.

    Returns ``(table, metadata, counts)`` where counts are the parser's frame/rejection counts.
    The table is *not yet validated* (:mod:`irobot.logs.validate` does that, by policy).  Times
    from a sidecar are unique and increasing where the receive times are: the frames of one read are
    spread back from its receive time at ``period`` (:func:`times_from_sidecar`).  ``sidecar``: None
    = use ``<capture>.times.csv`` when it exists, False = ignore it, or a path.
    Raises :class:`LogFormatError` when no valid frame is found, or when less than
    :data:`MIN_FRAME_SHARE` of the bytes lie in valid frames (random bytes hold a chance frame now and then).
    """
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise LogFormatError(f"{path}: cannot read the capture ({exc})") from exc
    scan = scan_frames(data)
    if scan.n_frames == 0:
        raise LogFormatError(f"{path}: no valid Open Interface stream frame in {len(data)} bytes (expected frames "
                             f"[19][n][id][data]...[checksum] with a zero byte sum; {scan.bad_checksum} had a bad "
                             f"checksum, {scan.truncated} were truncated)")
    inside = len(data) - scan.outside_bytes
    if inside < MIN_FRAME_SHARE * len(data):
        # Any byte string holds a chance "frame" now and then (in random bytes roughly one per few MB); a capture
        # of the robot's stream is made of frames, with a little garbage where the serial line dropped bytes.
        raise LogFormatError(f"{path}: not an Open Interface stream capture: only {inside} of {len(data)} bytes "
                             f"({inside / len(data):.1%}) lie in the {scan.n_frames} valid frame(s) found; expected "
                             f"at least {MIN_FRAME_SHARE:.0%} of the bytes in frames [19][n][id][data]...[checksum] "
                             f"({scan.bad_checksum} had a bad checksum, {scan.truncated} were truncated)")
    table = decode_frames(data, scan)
    meta: dict[str, Any] = {}
    side = sidecar_path(path) if sidecar in (None, True) else (Path(sidecar) if sidecar else None)
    if side is not None and side.exists():
        offsets, times, meta = _read_sidecar(side)
        t = times_from_sidecar(scan, offsets, times, source=str(side), period=period)
        time_source = f"sidecar {side.name}"
        meta = {**meta, "oi_frame_times": f"receive time of the read holding the frame's last byte; the earlier "
                                          f"frames of a read spread back from it at {period * 1000:g} ms (evenly "
                                          f"down to the previous read where they would reach it)"}
    else:
        if sidecar not in (None, False):
            raise LogFormatError(f"{side}: sidecar of receive times not found")
        t = times_from_period(scan, period)
        time_source = f"stream period {period * 1000:g} ms"
    table.insert(0, "t", t)
    leaf_ids = {pid for lay in scan.layouts for pid, _ in lay.leaves}
    inferred = "create2" if any(pid >= 43 for pid in leaf_ids) else "create1"
    meta = {**meta, "robot": robot or meta.get("robot") or inferred, "source_format": "oi",
            "source_file": str(path), "oi_time_source": time_source,
            "oi_packets": sorted({pid for lay in scan.layouts for pid in lay.ids})}
    return table, meta, scan.counts()


def packets_for_table(df: pd.DataFrame) -> list[int]:
    """The packet ids a table can fill completely, in id order (bit packets need every bit column)."""
    return [pid for pid, p in PACKETS.items() if all(c in df.columns for c in p.columns)]


def encode_frames(df: pd.DataFrame, packets: Iterable[int] | None = None) -> tuple[bytes, np.ndarray]:
    """Encode a table as a stream of frames, one per row; returns ``(bytes, frame start offsets)``.

    ``packets`` defaults to :func:`packets_for_table`.  Encoder counts are wrapped to signed
    16 bits.  Values must fit their packet (the table is conformed first for schema columns);
    a missing column or an unrepresentable value raises :class:`LogFormatError`.
    """
    df = conform(df)
    ids = list(packets) if packets is not None else packets_for_table(df)
    unknown = [pid for pid in ids if pid not in PACKETS]
    if unknown:
        raise LogFormatError(f"cannot encode packet id(s) {unknown}: only single packets {sorted(PACKETS)} "
                             f"(not groups) can be encoded")
    if not ids:
        raise LogFormatError("table has no column that an Open Interface packet carries")
    layout = Layout.from_ids(ids)
    if layout.length - 3 > 255:
        raise LogFormatError(f"packets {ids} need {layout.length - 3} bytes per frame; a frame holds at most 255")
    m = len(df)
    block = np.zeros((m, layout.length), dtype=np.uint8)
    block[:, 0] = HEADER
    block[:, 1] = layout.length - 3
    for pid, off in layout.leaves:
        packet = PACKETS[pid]
        block[:, off - 1] = pid
        missing = [c for c in packet.columns if c not in df.columns]
        if missing:
            raise LogFormatError(f"packet {pid} needs column(s) {missing}")
        if packet.is_bits:
            value = np.zeros(m, dtype=np.int64)
            for bit, name in enumerate(packet.columns):
                value |= df[name].to_numpy().astype(np.int64) << bit
        else:
            name = packet.columns[0]
            value = df[name].to_numpy()
            if name in _ENCODER_COLUMNS:
                value = wrap_counter(value, 16, signed=True)
            value = np.asarray(value)
            if value.dtype == bool:
                value = value.astype(np.int64)
            if not np.issubdtype(value.dtype, np.integer):
                raise LogFormatError(f"column {name!r} (packet {pid}) must hold integers, got dtype {value.dtype}")
        bits = 8 * packet.size
        lo, hi = (-(1 << (bits - 1)), (1 << (bits - 1)) - 1) if packet.signed else (0, (1 << bits) - 1)
        bad = (value < lo) | (value > hi)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise LogFormatError(f"row {i}, column {packet.columns[0]!r}: packet {pid} carries {lo}..{hi}, "
                                 f"got {value[i]}")
        raw = value.astype(np.int64) & ((1 << bits) - 1)
        if packet.size == 1:
            block[:, off] = raw
        else:
            block[:, off] = raw >> 8
            block[:, off + 1] = raw & 0xFF
    block[:, -1] = (-block[:, :-1].sum(axis=1, dtype=np.int64)) & 0xFF
    return block.tobytes(), np.arange(m, dtype=np.int64) * layout.length


def write_oi(df: pd.DataFrame, path: str | Path, metadata: Mapping[str, Any] | None = None,
             packets: Iterable[int] | None = None, sidecar: bool = True) -> Path:
    """Write a table as a raw OI stream capture, plus (by default) the sidecar of receive times.

    The sidecar holds one ``byte_offset,t`` line per frame (``t`` written with ``repr``, so the
    times read back exactly) and a ``# metadata: {json}`` first line.
    """
    path = Path(path)
    data, starts = encode_frames(df, packets)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(data)
    if sidecar:
        meta = dict(metadata or {})
        t = df["t"].to_numpy(dtype=float)
        lines = [f"# metadata: {json.dumps(meta, sort_keys=True, default=str)}", "byte_offset,t"]
        lines += [f"{o},{v!r}" for o, v in zip(starts.tolist(), t.tolist())]
        sidecar_path(path).write_text("\n".join(lines) + "\n")
    return path
