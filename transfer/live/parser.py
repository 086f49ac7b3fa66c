"""Incremental parsing of the Open Interface stream: :func:`irobot.logs.oi.scan_frames` on what has arrived.

The offline parser scans a whole capture left to right; its decision at a header byte (accept the frame, or move on
one byte) depends only on the bytes of that candidate frame ``[19][n] ... [checksum]``, i.e. on ``n + 3`` bytes.
So a scan of the bytes received so far makes the offline decisions exactly up to the first candidate header
whose frame is not complete yet (its ``n`` byte, or its last byte, has not arrived); :class:`StreamParser` commits
the frames before that point, keeps the rest for the next read, and the frames a live session learns on are exactly
the frames :func:`irobot.logs.oi.read_oi` finds in its capture.  (A header at most ``3 + 255`` bytes before the
end of the data holds frames back until its candidate is complete: at worst a few frames of latency, never a frame
lost or invented.)

Rejections are counted as the offline parser counts them (bad checksum, truncated, bytes outside frames), chunk by
chunk; frames and bytes outside frames add up exactly to the offline counts, the split of rejected candidates into
"bad checksum" and "truncated" may differ at a chunk boundary.

Encoder counts (packets 43/44, 16-bit, wrapping) are unwrapped across chunks as the offline reader unwraps them over
the whole capture.

Two costs, two uses: :meth:`StreamParser.feed` with ``decode=False`` only scans (~0.2 ms a read), and
:meth:`StreamParser.flags` reads bits (bumps, cliffs) straight from the accepted frames' bytes -- what a session's
reader thread needs at once, for the safety stop; :meth:`StreamParser.decode` turns a run of consecutive chunks into
table rows in one go (~2 ms a call, mostly pandas) -- what the learner needs, when it gets to them.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from irobot.logs.derive import unwrap_counter, wrap_counter
from irobot.logs.oi import HEADER, PACKETS, ScanResult, decode_frames, scan_frames

__all__ = ["StreamParser", "Chunk", "packet_of"]

_ENCODERS = ("left_encoder_counts", "right_encoder_counts")
#: column -> (packet id, bit): the bit of a bit packet (7, 45), or None for a packet of its own (e.g. cliffs 9-12)
_COLUMN_PACKET = {c: (pid, bit if p.is_bits else None) for pid, p in PACKETS.items() for bit, c in enumerate(p.columns)}


def packet_of(column: str) -> int:
    """The Open Interface packet that carries a column of the log schema (``bump_left``: 7, ``cliff_left``: 9)."""
    try:
        return _COLUMN_PACKET[column][0]
    except KeyError:
        raise KeyError(f"{column!r} is not a column of an Open Interface packet") from None


@dataclass
class Chunk:
    """What one :meth:`StreamParser.feed` committed: the bytes, their stream offset, the frames as table rows."""

    offset: int
    data: bytes
    scan: ScanResult
    table: pd.DataFrame | None = None  # None: not decoded (no frames, or ``feed(decode=False)``)

    @property
    def n_frames(self) -> int:
        return self.scan.n_frames


class StreamParser:
    def __init__(self):
        self._buf = bytearray()
        self.offset = 0  # stream offset of the first byte not yet committed
        self.counts = {"frames": 0, "bad_checksum": 0, "truncated": 0, "bytes_outside_frames": 0, "bytes": 0}
        self._encoder_last: dict[str, tuple[int, int]] = {}  # column -> (last wrapped reading, last unwrapped)
        self._plans: dict = {}  # (layout, columns) -> what flags() reads

    @property
    def pending(self) -> int:
        """Bytes received but not committed yet (an incomplete frame at the end)."""
        return len(self._buf)

    def feed(self, data: bytes, final: bool = False, decode: bool = True) -> Chunk:
        """Add received bytes; return the frames now certain.  ``final``: the stream has ended, commit everything.
        ``decode=False``: leave ``chunk.table`` empty (:meth:`decode` the chunks later, in order)."""
        self._buf += data
        buf = bytes(self._buf)
        scan = scan_frames(buf)
        cut = len(buf) if final else self._cut(buf, scan)
        if cut != len(buf):
            buf = buf[:cut]
            scan = scan_frames(buf)
        del self._buf[:cut]
        chunk = Chunk(self.offset, buf, scan)
        self.offset += cut
        for k, v in scan.counts().items():
            self.counts[k] += v
        if scan.n_frames and decode:
            chunk.table = self._unwrap(decode_frames(buf, scan))
        return chunk

    def decode(self, chunks: list[Chunk]) -> pd.DataFrame:
        """The frames of consecutive chunks of :meth:`feed` (``decode=False``), in order, as table rows.

        The chunks' bytes are one piece of the stream, cut where no frame was pending, so their scan holds exactly
        the chunks' frames (checked).  Call it for every chunk with frames, in order: the encoder counts are unwrapped
        across calls."""
        chunks = [c for c in chunks if c.n_frames]
        if not chunks:
            return pd.DataFrame()
        for a, b in zip(chunks, chunks[1:]):
            if b.offset < a.offset + len(a.data):
                raise ValueError(f"StreamParser.decode: chunk at byte {b.offset} overlaps the one at {a.offset}")
        if len(chunks) == 1:
            data, scan = chunks[0].data, chunks[0].scan
        else:
            start = chunks[0].offset
            data = bytearray()
            for c in chunks:  # a gap (chunks without frames left out) holds no frame: filled, not scanned as one
                data += bytes(c.offset - start - len(data)) + c.data
            data = bytes(data)
            scan = scan_frames(data)
            want = np.concatenate([c.scan.starts + (c.offset - start) for c in chunks])
            if not np.array_equal(scan.starts, want):
                raise RuntimeError(f"StreamParser.decode: the scan of bytes {start}..{start + len(data)} found "
                                   f"{scan.n_frames} frames where the chunks hold {len(want)}")
        return self._unwrap(decode_frames(data, scan))

    def flags(self, chunk: Chunk, columns: tuple[str, ...]) -> np.ndarray:
        """``(frames, columns)`` booleans read from the frames' bytes: a bit of a bit packet (``bump_left``: packet
        7 bit 1), or a packet's value != 0 (``cliff_left``: packet 9); False where a frame's layout lacks the packet.
        The same bits :func:`irobot.logs.oi.decode_frames` gives, without building a table."""
        scan = chunk.scan
        out = np.zeros((scan.n_frames, len(columns)), dtype=bool)
        if not scan.n_frames:
            return out
        buf = np.frombuffer(chunk.data, dtype=np.uint8)
        for k, layout in enumerate(scan.layouts):
            rows = np.flatnonzero(scan.layout_index == k)
            if rows.size == 0:
                continue
            j, offsets, bits, wide = self._flag_plan(layout, tuple(columns))
            if not j.size:
                continue
            at = scan.starts[rows][:, None] + offsets[None, :]
            value = buf[at].astype(np.int64)
            if wide.any():  # two-byte packets: big-endian
                value[:, wide] = (value[:, wide] << 8) | buf[at[:, wide] + 1]
            out[rows[:, None], j[None, :]] = np.where(bits >= 0, (value >> np.maximum(bits, 0)) & 1, value != 0)
        return out

    def missing(self, chunk: Chunk, columns: tuple[str, ...]) -> list[tuple[int, list[int], list[str]]]:
        """The layouts of the chunk's frames that lack a packet carrying one of ``columns``: ``(first frame of the
        chunk with that layout, the layout's packet ids, the columns it cannot give)``; empty when every frame carries
        them all (what :meth:`flags` needs to read every one of them: it reads False where a packet is absent)."""
        scan = chunk.scan
        out = []
        for k, layout in enumerate(scan.layouts):
            rows = np.flatnonzero(scan.layout_index == k)
            if rows.size == 0:
                continue
            j = self._flag_plan(layout, tuple(columns))[0]
            if j.size < len(columns):
                lacking = [c for i, c in enumerate(columns) if i not in set(j.tolist())]
                out.append((int(rows[0]), [pid for pid, _ in layout.leaves], lacking))
        return out

    def _flag_plan(self, layout, columns: tuple[str, ...]):
        """For :meth:`flags`: the columns a layout carries, their data offsets in the frame, bits (-1: a value)."""
        key = (layout, columns)
        plan = self._plans.get(key)
        if plan is None:
            offsets = dict(layout.leaves)
            found = [(j, pid, bit) for j, (pid, bit) in enumerate(_COLUMN_PACKET[c] for c in columns)
                     if pid in offsets]
            plan = self._plans[key] = (np.array([j for j, _, _ in found], dtype=np.int64),
                                       np.array([offsets[pid] for _, pid, _ in found], dtype=np.int64),
                                       np.array([-1 if bit is None else bit for _, _, bit in found], dtype=np.int64),
                                       np.array([PACKETS[pid].size == 2 for _, pid, _ in found], dtype=bool))
        return plan

    @staticmethod
    def _cut(buf: bytes, scan: ScanResult) -> int:
        """The first candidate header (not inside an accepted frame) whose frame is incomplete, else len(buf)."""
        size = len(buf)
        arr = np.frombuffer(buf, dtype=np.uint8)
        heads = np.flatnonzero(arr == HEADER)
        if heads.size == 0:
            return size
        n = np.where(heads + 1 < size, arr[np.minimum(heads + 1, size - 1)].astype(np.int64), 0)
        incomplete = (heads + 1 >= size) | (heads + 3 + n > size)
        if scan.n_frames:
            starts, ends = scan.starts, scan.starts + scan.lengths
            k = np.searchsorted(starts, heads, side="right") - 1
            inside = (k >= 0) & (heads > starts[np.maximum(k, 0)]) & (heads < ends[np.maximum(k, 0)])
            incomplete &= ~inside
        first = np.flatnonzero(incomplete)
        return int(heads[first[0]]) if first.size else size

    def _unwrap(self, table: pd.DataFrame) -> pd.DataFrame:
        for name in _ENCODERS:
            if name not in table or table[name].isna().any():
                continue
            wrapped = wrap_counter(table[name].to_numpy(dtype=np.int64), 16, signed=True)
            if name in self._encoder_last:
                last_wrapped, last = self._encoder_last[name]
                u = unwrap_counter(np.concatenate([[last_wrapped], wrapped]))
                values = u[1:] - u[0] + last
            else:
                values = unwrap_counter(wrapped)
            table[name] = values
            self._encoder_last[name] = (int(wrapped[-1]), int(values[-1]))
        return table
