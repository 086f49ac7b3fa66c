"""Sensor data as a robot sends it: the bytes of OI sensor packets, stream frames and Sensors/Query List answers.

The packet table (ids, sizes, signedness, columns, groups) is :data:`irobot.logs.oi.PACKETS` / ``GROUPS``, the one
the capture parser reads with; this module only writes.  Facts (shared/reference/create-robot-facts.md):

* a stream frame is ``[19][n][id1][data1...][id2][data2...]...[checksum]``, ``n`` = bytes between itself and the
  checksum, and the low byte of the sum of all frame bytes, header through checksum, is 0;
* a group id (0, 6, 100, 101, 106, 107, ...) stands for its member packets' data in id order (100: packets 7-58,
  80 bytes);
* Sensors (142) and Query List (149) answers are the packets' data only: no header, no id bytes, no checksum;
* two-byte values are high byte first; bit packets 7 and 45 pack the schema's booleans (bit 0 first); encoder
  counts (43/44) are 16-bit and wrap.

A row is a mapping of log column -> value (``irobot.logs.schema`` names, plus the ``oi_*`` names of the packets the
schema does not define); a missing column is sent as 0, a value outside the packet's range is clamped.
"""
from __future__ import annotations

import struct
from typing import Callable, Iterable, Mapping

from irobot.logs.oi import GROUPS, HEADER, PACKETS

__all__ = ["packet_data", "frame", "response", "expand", "data_length"]

_ENCODER_COLUMNS = ("left_encoder_counts", "right_encoder_counts")


def _make_encoder(pid: int) -> Callable[[Mapping], bytes]:
    p = PACKETS[pid]
    fmt = struct.Struct(">" + {(1, False): "B", (1, True): "b", (2, False): "H", (2, True): "h"}[(p.size, p.signed)])
    bits = 8 * p.size
    lo, hi = (-(1 << (bits - 1)), (1 << (bits - 1)) - 1) if p.signed else (0, (1 << bits) - 1)
    if p.is_bits:
        cols = p.columns

        def enc(row: Mapping) -> bytes:
            v = 0
            for bit, name in enumerate(cols):
                if row.get(name, 0):
                    v |= 1 << bit
            return fmt.pack(v)
        return enc
    name = p.columns[0]
    wraps = name in _ENCODER_COLUMNS

    def enc(row: Mapping) -> bytes:
        v = int(round(float(row.get(name, 0))))
        if wraps:
            v = (v + (1 << 15)) % (1 << 16) - (1 << 15)
        return fmt.pack(min(hi, max(lo, v)))
    return enc


_ENCODERS: dict[int, Callable[[Mapping], bytes]] = {pid: _make_encoder(pid) for pid in PACKETS}


def expand(ids: Iterable[int]) -> list[int]:
    """Group ids replaced by their member packets (in wire order)."""
    out: list[int] = []
    for pid in ids:
        out.extend(GROUPS.get(pid, (pid,)))
    return out


def data_length(ids: Iterable[int]) -> int:
    return sum(PACKETS[m].size for m in expand(ids))


def packet_data(pid: int, row: Mapping) -> bytes:
    """The data bytes of one packet or group id."""
    if pid in GROUPS:
        return b"".join(_ENCODERS[m](row) for m in GROUPS[pid])
    try:
        return _ENCODERS[pid](row)
    except KeyError:
        raise ValueError(f"packet id {pid} is not an Open Interface sensor packet or group") from None


def frame(ids: Iterable[int], row: Mapping) -> bytes:
    """One stream frame ``[19][n][id][data]...[checksum]`` for the (packet or group) ids."""
    body = b"".join(bytes([pid]) + packet_data(pid, row) for pid in ids)
    if len(body) > 255:
        raise ValueError(f"stream frame of packets {list(ids)} holds {len(body)} bytes; a frame holds at most 255")
    head = bytes([HEADER, len(body)]) + body
    return head + bytes([(-sum(head)) & 0xFF])


def response(ids: Iterable[int], row: Mapping) -> bytes:
    """The answer to Sensors (one id) or Query List (several): the data of each packet, in order."""
    return b"".join(packet_data(pid, row) for pid in ids)
