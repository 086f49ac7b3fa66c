"""The incremental stream parser against the offline parser of the whole capture (the independent reference)."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from irobot.logs.oi import decode_frames, scan_frames
from irobot.oi import frames
from transfer.live.parser import StreamParser


def _capture(seed: int, n: int = 400, ids=(7, 43, 44, 46, 47)) -> bytes:
    """Frames with encoder counts that wrap, and damage: garbage runs, broken checksums, cut frames, stray headers."""
    rng = np.random.default_rng(seed)
    out = bytearray()
    enc = 32000
    for k in range(n):
        enc += int(rng.integers(200, 900))  # wraps 16 bits many times
        row = {"left_encoder_counts": enc, "right_encoder_counts": -enc, "bump_left": bool(k % 7 == 0),
               "light_bump_left_signal": int(rng.integers(0, 4096)), "light_bump_front_left_signal": k % 4096}
        f = bytearray(frames.frame(ids, row))
        r = rng.random()
        if r < 0.05:
            out += rng.integers(0, 256, int(rng.integers(1, 40)), dtype=np.uint8).tobytes()
        elif r < 0.08:
            f[int(rng.integers(2, len(f)))] ^= 0x10  # broken checksum
        elif r < 0.10:
            f = f[: int(rng.integers(1, len(f)))]  # cut short
        elif r < 0.12:
            out += bytes([19, int(rng.integers(0, 256))])  # a stray header declaring some length
        out += f
    return bytes(out)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_incremental_frames_equal_the_offline_parse(seed):
    data = _capture(seed)
    whole = scan_frames(data)
    expected = decode_frames(data, whole)
    rng = np.random.default_rng(100 + seed)
    parser = StreamParser()
    tables, starts = [], []
    i = 0
    while i < len(data):
        n = int(rng.integers(1, 64))  # reads of any size, frames split anywhere
        chunk = parser.feed(data[i:i + n])
        i += n
        if chunk.n_frames:
            tables.append(chunk.table)
            starts.append(chunk.scan.starts + chunk.offset)
    chunk = parser.feed(b"", final=True)
    if chunk.n_frames:
        tables.append(chunk.table)
        starts.append(chunk.scan.starts + chunk.offset)
    got = pd.concat(tables, ignore_index=True)
    assert np.array_equal(np.concatenate(starts), whole.starts)  # the same frames, at the same bytes
    pd.testing.assert_frame_equal(got[expected.columns], expected)  # encoders unwrapped across reads too
    c = parser.counts
    assert c["frames"] == whole.n_frames and c["bytes"] == len(data)
    assert c["bytes_outside_frames"] == whole.outside_bytes
    assert c["bad_checksum"] + c["truncated"] > 0
    assert abs((c["bad_checksum"] + c["truncated"]) - (whole.bad_checksum + whole.truncated)) <= 3


def test_frames_are_released_as_soon_as_they_are_complete():
    f = frames.frame([46, 47], {"light_bump_left_signal": 19, "light_bump_front_left_signal": 19})
    parser = StreamParser()
    assert parser.feed(f[:-1]).n_frames == 0 and parser.pending == len(f) - 1
    chunk = parser.feed(f[-1:])
    assert chunk.n_frames == 1 and parser.pending == 0
    assert int(chunk.table["light_bump_left_signal"].iloc[0]) == 19


_HAZARD_BITS = ("bump_right", "bump_left", "wheel_drop_right", "wheel_drop_left", "wheel_drop_caster")
_CLIFFS = ("cliff_left", "cliff_front_left", "cliff_front_right", "cliff_right")


def _hazard_capture(seed: int, n: int = 300) -> bytes:
    """Frames of three layouts (with and without the bumper packet 7 and the cliff packets 9-12), random hazard bits,
    and the damage of :func:`_capture` between them."""
    rng = np.random.default_rng(seed)
    layouts = [(7, 9, 10, 11, 12, 46), (46, 47), (9, 12, 7)]
    out = bytearray()
    for k in range(n):
        row = {c: bool(rng.random() < 0.2) for c in _HAZARD_BITS + _CLIFFS}
        row.update(light_bump_left_signal=int(rng.integers(0, 4096)), light_bump_front_left_signal=k)
        f = frames.frame(layouts[int(rng.integers(0, 3))], row)
        if rng.random() < 0.05:
            out += rng.integers(0, 256, int(rng.integers(1, 30)), dtype=np.uint8).tobytes()
        out += f
    return bytes(out)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_flags_read_from_the_bytes_equal_the_decoded_bits(seed):
    """StreamParser.flags (the safety check's bits, read from the frames' bytes) against the offline decode of the
    same frames: the bit of packet 7, the value of packets 9-12, False where a frame's layout lacks the packet."""
    data = _hazard_capture(seed)
    rng = np.random.default_rng(200 + seed)
    parser, reference = StreamParser(), StreamParser()
    cols = _HAZARD_BITS + _CLIFFS
    got, want = [], []
    i = 0
    while i <= len(data):
        n = int(rng.integers(1, 80))
        piece = data[i:i + n]
        i += n
        final = i > len(data)
        chunk = parser.feed(piece, final=final, decode=False)
        ref = reference.feed(piece, final=final)  # decoded by the offline decoder
        assert chunk.n_frames == ref.n_frames
        if chunk.n_frames:
            got.append(parser.flags(chunk, cols))
            want.append(np.column_stack([ref.table[c].fillna(False).to_numpy(dtype=bool) if c in ref.table
                                         else np.zeros(ref.n_frames, bool) for c in cols]))
    got, want = np.concatenate(got), np.concatenate(want)
    assert got.shape == (scan_frames(data).n_frames, len(cols))
    assert want.any(axis=0).all() and (~want).any(axis=0).all()  # every bit seen set and clear: the test can fail
    np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize("seed", [0, 1])
def test_decoding_runs_of_scanned_chunks_equals_the_offline_parse(seed):
    """feed(decode=False) read by read, then decode() of runs of consecutive chunks (as the session's learner does,
    catching up): the offline decode of the whole capture, encoder counts unwrapped across runs."""
    data = _capture(seed)
    expected = decode_frames(data, scan_frames(data))
    rng = np.random.default_rng(300 + seed)
    parser = StreamParser()
    chunks, tables = [], []
    i = 0
    while i <= len(data):
        n = int(rng.integers(1, 64))
        c = parser.feed(data[i:i + n], final=i + n > len(data), decode=False)
        i += n
        assert c.table is None
        chunks.append(c)
        if rng.random() < 0.3:  # a run of several reads, some without frames, learned in one go
            tables.append(parser.decode(chunks))
            chunks = []
    tables.append(parser.decode(chunks))
    got = pd.concat([t for t in tables if len(t)], ignore_index=True)
    pd.testing.assert_frame_equal(got[expected.columns], expected)


def test_decoding_refuses_chunks_out_of_order():
    f = frames.frame([46], {"light_bump_left_signal": 7})
    parser = StreamParser()
    a, b = parser.feed(f, decode=False), parser.feed(f, decode=False)
    with pytest.raises(ValueError, match="overlaps"):
        parser.decode([b, a])
