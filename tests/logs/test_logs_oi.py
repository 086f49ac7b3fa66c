"""Open Interface stream captures: parser against hand-made frames, writer, round trips, fuzzing."""

import re
import struct

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from logs_tables import random_table

from irobot.logs.derive import wrap_counter
from irobot.logs.oi import (
    HEADER,
    PACKETS,
    decode_frames,
    encode_frames,
    read_oi,
    scan_frames,
    sidecar_path,
    times_from_period,
    write_oi,
)
from irobot.logs.schema import LogFormatError


def frame(*payload: int) -> bytes:
    """A frame built by hand: [19][n][payload][checksum], all bytes summing to 0 mod 256."""
    body = bytes([19, len(payload), *payload])
    return body + bytes([(-sum(body)) & 0xFF])


def test_manual_example_frame():
    # Create 2 OI manual, Stream example: packets 29 (cliff front left signal) and 13 (virtual wall)
    data = bytes([19, 5, 29, 2, 25, 13, 0, 163])
    scan = scan_frames(data)
    assert scan.n_frames == 1 and scan.bad_checksum == 0
    row = decode_frames(data, scan).iloc[0]
    assert row["cliff_front_left_signal"] == 2 * 256 + 25 and row["oi_virtual_wall"] == 0


def test_packet_sizes_from_spec():
    two_bytes = {19, 20, 22, 23, 25, 26, 27, 28, 29, 30, 31, 33, 39, 40, 41, 42, 43, 44,
                 46, 47, 48, 49, 50, 51, 54, 55, 56, 57}
    assert set(PACKETS) == set(range(7, 59))
    assert {p for p, spec in PACKETS.items() if spec.size == 2} == two_bytes
    assert {p for p, spec in PACKETS.items() if spec.signed} == {19, 20, 23, 24, 39, 40, 41, 42, 43, 44, 54, 55, 56, 57}


def test_signed_big_endian_and_bits_decoded():
    # packet 7 = 0b10110 (bump left, drop right, caster), 19 = -2 mm, 41 = 500, 45 = 0b100001, 43 = -1
    payload = [7, 0b10110, 19, *struct.pack(">h", -2), 41, *struct.pack(">h", 500), 45, 0b100001,
               43, *struct.pack(">h", -1)]
    data = frame(*payload)
    row = decode_frames(data, scan_frames(data)).iloc[0]
    assert (row.bump_right, row.bump_left, row.wheel_drop_right, row.wheel_drop_left,
            row.wheel_drop_caster) == (False, True, True, False, True)
    assert row.distance == -2 and row.requested_right_velocity == 500 and row.left_encoder_counts == -1
    assert row.light_bumper_left and row.light_bumper_right and not row.light_bumper_center_left


def test_group_packet_expanded():
    # group 2 = packets 17, 18, 19, 20 (1 + 1 + 2 + 2 bytes)
    data = frame(2, 0, 0, *struct.pack(">h", 300), *struct.pack(">h", -90))
    row = decode_frames(data, scan_frames(data)).iloc[0]
    assert row.distance == 300 and row.angle == -90


def test_encoder_matches_hand_made_frames():
    df = pd.DataFrame({"t": [0.0, 0.015], "wall_signal": [4095, 7], "distance": [-3, 12],
                       "cliff_left": [True, False]})
    data, starts = encode_frames(df)
    expected = (frame(9, 1, 19, *struct.pack(">h", -3), 27, *struct.pack(">H", 4095))
                + frame(9, 0, 19, *struct.pack(">h", 12), 27, *struct.pack(">H", 7)))
    assert data == expected and starts.tolist() == [0, len(expected) // 2]


@pytest.mark.parametrize("robot", ["create1", "create2"])
def test_round_trip_exact_with_sidecar(tmp_path, robot):
    df = random_table(robot, derived=False)
    path = write_oi(df, tmp_path / "cap.oi", {"robot": robot, "notes": "x"})
    assert sidecar_path(path).exists()
    back, meta, counts = read_oi(path)
    assert counts["frames"] == len(df) and counts["bad_checksum"] == counts["truncated"] == 0
    pd.testing.assert_frame_equal(back[df.columns].astype(df.dtypes.to_dict()), df)
    assert back["left_encoder_counts" if robot == "create2" else "t"].dtype.kind in "if"
    assert meta["robot"] == robot and meta["notes"] == "x"


def test_encoder_counts_cross_the_wrap_and_come_back_unwrapped(tmp_path):
    df = random_table("create2", derived=False)
    assert df["left_encoder_counts"].max() > 32767  # the fixture crosses the 16-bit wrap
    back, _, _ = read_oi(write_oi(df, tmp_path / "c.oi", sidecar=False))
    np.testing.assert_array_equal(back["left_encoder_counts"], df["left_encoder_counts"])


def test_time_from_period_counts_lost_frames(tmp_path):
    df = random_table("create1", n=10, derived=False)
    data, starts = encode_frames(df)
    length = len(data) // 10
    broken = bytearray(data)
    broken[3 * length + 5] ^= 0xFF          # frame 3: bad checksum
    broken = bytes(broken[:7 * length + 10] + broken[7 * length + 14:])   # frame 7 loses 4 bytes: truncated
    path = tmp_path / "b.oi"
    path.write_bytes(b"\x13\x02\xaa" + broken)   # capture starts with a stray partial frame
    table, meta, counts = read_oi(path, sidecar=False)
    assert counts["frames"] == 8 and counts["bad_checksum"] == 1 and counts["truncated"] == 2
    # the garbled frames keep their 15 ms slots: rows 0..9 without 3 and 7
    np.testing.assert_allclose(table["t"], 0.015 * np.array([0, 1, 2, 4, 5, 6, 8, 9]))
    assert meta["oi_time_source"].startswith("stream period")


def test_sidecar_chunks_are_spread_back_at_the_stream_period(tmp_path):
    df = random_table("create1", n=6, derived=False)
    data, starts = encode_frames(df)
    path = tmp_path / "s.oi"
    path.write_bytes(data)
    # host read three frames per chunk: the last of each keeps the read's time, the others 15 ms apart before it
    sidecar_path(path).write_text(f"byte_offset,t\n0,10.0\n{starts[3]},10.05\n")
    table, meta, _ = read_oi(path)
    np.testing.assert_allclose(table["t"], [9.97, 9.985, 10.0, 10.02, 10.035, 10.05], rtol=0, atol=1e-12)
    assert table["t"].iloc[2] == 10.0 and table["t"].iloc[5] == 10.05
    assert "spread back" in meta["oi_frame_times"]


def test_sidecar_chunks_that_would_overlap_the_previous_read_are_spread_evenly(tmp_path):
    df = random_table("create1", n=7, derived=False)
    data, starts = encode_frames(df)
    path = tmp_path / "s.oi"
    path.write_bytes(data)
    # reads: frame 0 at 10.0; frames 1-3 only 20 ms later (45 ms of stream would reach back before 10.0);
    # frames 4-6 with the same receive time in two sidecar lines (one read, for the times)
    sidecar_path(path).write_text(f"byte_offset,t\n0,10.0\n{starts[1]},10.02\n{starts[4]},10.2\n"
                                  f"{starts[5]},10.2\n")
    table, _, _ = read_oi(path)
    d = 0.02 / 3
    np.testing.assert_allclose(table["t"], [10.0, 10.0 + d, 10.0 + 2 * d, 10.02, 10.17, 10.185, 10.2], rtol=0,
                               atol=1e-12)
    assert (np.diff(table["t"]) > 0).all()


def _spread_reference(frame_read_times: list[float], period: float) -> list[float]:
    """The rule of times_from_sidecar, frame by frame: group the frames by receive time, spread each group back."""
    groups: list[list[int]] = []
    for i, t in enumerate(frame_read_times):
        if groups and frame_read_times[groups[-1][0]] == t:
            groups[-1].append(i)
        else:
            groups.append([i])
    out = [0.0] * len(frame_read_times)
    prev = None
    for g in groups:
        T, m = frame_read_times[g[0]], len(g)
        step = period
        if prev is not None and T > prev and T - (m - 1) * period <= prev:
            step = (T - prev) / m
        for k, i in enumerate(g):
            out[i] = T - (m - 1 - k) * step
        prev = T
    return out


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 8), st.sampled_from([0.0, 1e-6, 0.004, 0.015, 0.03, 0.2])),
                min_size=1, max_size=40))
def test_fuzz_sidecar_times_are_unique_and_increasing(reads):
    """Random reads (0-8 frames each, receive times 0 to 200 ms apart, equal ones too): every frame gets a time of
    its own, strictly increasing, the last of each read its receive time; equal to a frame-by-frame reference."""
    from irobot.logs.oi import times_from_sidecar

    table = random_table("create1", n=max(1, sum(n for n, _ in reads)), derived=False)
    data, starts = encode_frames(table)
    length = len(data) // len(table)
    offsets, times, frame_times, t, k = [], [], [], 5.0, 0
    for n, gap in reads:
        t += gap
        offsets.append(k * length)
        times.append(t)
        frame_times += [t] * n
        k += n
    n_frames = len(frame_times)
    if n_frames == 0:
        return
    scan = scan_frames(data[:n_frames * length])
    got = times_from_sidecar(scan, np.array(offsets), np.array(times), period=0.015)
    np.testing.assert_allclose(got, _spread_reference(frame_times, 0.015), rtol=0, atol=1e-12)
    assert (np.diff(got) > 0).all()
    last = np.r_[np.diff(frame_times) != 0, True]
    np.testing.assert_array_equal(got[last], np.array(frame_times)[last])


def test_a_chunked_capture_loads_with_the_default_policy(tmp_path):
    """The capture of a host that read a backlog now and then loads without a policy: no repeated time."""
    from irobot.logs import load_log

    df = random_table("create2", n=60, derived=False)
    data, starts = encode_frames(df)
    path = tmp_path / "c.oi"
    path.write_bytes(data)
    rng = np.random.default_rng(3)
    cuts = np.unique(np.r_[0, rng.choice(np.arange(1, 60), 20, replace=False)])
    last = np.r_[cuts[1:], 60] - 1  # each read's last frame: it arrived a little after the robot sent it
    lines = [f"{starts[c]},{float(0.015 * e + rng.uniform(0.001, 0.004))!r}" for c, e in zip(cuts, last)]
    sidecar_path(path).write_text("byte_offset,t\n" + "\n".join(lines) + "\n")
    table, report = load_log(path)
    assert len(table) == 60 and (np.diff(table["t"]) > 0).all()
    assert not [i for i in report.issues if i.kind == "duplicate_timestamp"]


def test_no_frames_is_a_clear_error(tmp_path):
    path = tmp_path / "junk.oi"
    path.write_bytes(bytes(range(200)))
    with pytest.raises(LogFormatError, match=r"junk\.oi: no valid Open Interface stream frame in 200 bytes"):
        read_oi(path)


def test_bad_sidecar_names_line(tmp_path):
    path = write_oi(random_table("create1", n=3, derived=False), tmp_path / "x.oi")
    sidecar_path(path).write_text("byte_offset,t\n0,0.0\nzero,0.1\n")
    with pytest.raises(LogFormatError, match=r"x\.oi\.times\.csv: line 3: expected '<integer byte offset>"):
        read_oi(path)


def test_encoder_refuses_unrepresentable_values():
    df = pd.DataFrame({"t": [0.0], "oi_voltage": [70000]})
    with pytest.raises(LogFormatError, match=r"row 0, column 'oi_voltage': packet 22 carries 0\.\.65535"):
        encode_frames(df)


# -- fuzzing ---------------------------------------------------------------------------------

def _assert_frames_sound(data: bytes, scan):
    for start, length in zip(scan.starts.tolist(), scan.lengths.tolist()):
        chunk = data[start:start + length]
        assert len(chunk) == length and chunk[0] == 19 and chunk[1] == length - 3
        assert sum(chunk) % 256 == 0
    ends = scan.starts + scan.lengths
    assert (scan.starts[1:] >= ends[:-1]).all()


_VALID = encode_frames(random_table("create2", n=30, derived=False))[0]


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.binary(max_size=600))
def test_fuzz_random_bytes(tmp_path_factory, data):
    scan = scan_frames(data)
    _assert_frames_sound(data, scan)
    path = tmp_path_factory.mktemp("fz") / "f.oi"
    path.write_bytes(data)
    try:
        read_oi(path, sidecar=False)
    except LogFormatError:
        pass


@settings(max_examples=150, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(["flip", "delete", "insert"]), st.integers(0, len(_VALID) - 1),
                          st.binary(min_size=1, max_size=12)), min_size=1, max_size=6))
def test_fuzz_corrupted_valid_stream(edits):
    data = bytearray(_VALID)
    for op, pos, blob in edits:
        pos = min(pos, len(data) - 1) if data else 0
        if op == "flip" and data:
            data[pos] ^= blob[0] or 1
        elif op == "delete":
            del data[pos:pos + len(blob)]
        else:
            data[pos:pos] = blob
    data = bytes(data)
    scan = scan_frames(data)
    _assert_frames_sound(data, scan)
    table = decode_frames(data, scan)
    assert len(table) == scan.n_frames
    if scan.n_frames:
        times_from_period(scan)


def test_single_flip_loses_only_its_frame():
    length = len(_VALID) // 30
    for k, offset in ((0, 4), (7, 3), (12, length - 1), (29, 4)):   # id byte, data byte, checksum
        data = bytearray(_VALID)
        data[k * length + offset] ^= 0x5A
        scan = scan_frames(bytes(data))
        assert scan.n_frames == 29 and scan.bad_checksum == 1
        assert k * length not in scan.starts.tolist()


# -- recall: every intact frame is found, with its values ------------------------------------------------------------

_TABLE = random_table("create2", n=30, derived=False)   # the rows of _VALID
_FRAME = len(_VALID) // 30


def _expected_row(table: pd.DataFrame, r: int) -> dict:
    """The values frame r of ``encode_frames(table)`` carries, from the table (encoder counts as they are: the
    parser unwraps them)."""
    return {c: table[c].iloc[r] for c in table.columns if c != "t"}


def _assert_row(decoded: pd.Series, expected: dict, absent=()):
    for col, value in expected.items():
        got = decoded[col]
        assert not pd.isna(got) and got == value, (col, got, value)
    for col in absent:
        assert col not in decoded.index or pd.isna(decoded[col]), (col, decoded[col])


@settings(max_examples=150, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(["flip", "delete", "insert"]), st.integers(0, len(_VALID) - 1),
                          st.binary(min_size=1, max_size=12)), min_size=1, max_size=6))
def test_fuzz_corrupted_valid_stream_keeps_every_intact_frame(edits):
    """Recall: after random damage, every frame of the valid stream whose bytes survived untouched and contiguous is
    accepted at its new offset with its own values -- unless a chance frame (accepted, not one of the originals)
    overlaps it.  A parser that rejects everything fails here."""
    data = [(b, i) for i, b in enumerate(_VALID)]   # (byte, its offset in _VALID; None once touched)
    for op, pos, blob in edits:
        pos = min(pos, len(data) - 1) if data else 0
        if op == "flip" and data:
            data[pos] = (data[pos][0] ^ (blob[0] or 1), None)
        elif op == "delete":
            del data[pos:pos + len(blob)]
        else:
            data[pos:pos] = [(b, None) for b in blob]
    raw = bytes(b for b, _ in data)
    origin = [o for _, o in data]
    intact = {}   # original frame k -> its offset in the damaged stream
    for j, o in enumerate(origin):
        if o is not None and o % _FRAME == 0 and origin[j:j + _FRAME] == list(range(o, o + _FRAME)):
            intact[o // _FRAME] = j
    scan = scan_frames(raw)
    _assert_frames_sound(raw, scan)
    starts = scan.starts.tolist()
    ends = (scan.starts + scan.lengths).tolist()
    chance = [(s, e) for s, e in zip(starts, ends) if s not in intact.values()]
    found = {k: j for k, j in intact.items() if j in starts}
    for k, j in intact.items():
        if k not in found:
            assert any(s < j + _FRAME and j < e for s, e in chance), f"intact frame {k} at byte {j} was not accepted"
    longest = 3 + 255   # a frame holds at most 255 bytes between its count and its checksum
    assert len(found) >= len(intact) - (-(-longest // _FRAME) + 1) * len(chance)
    table = decode_frames(raw, scan)
    assert len(table) == scan.n_frames
    for k, j in found.items():
        row = table.iloc[starts.index(j)]
        expected = _expected_row(_TABLE, k)
        if len(found) < 30 or chance:
            # lost frames: the unwrapped encoder counts may start on the other side of the 16-bit wrap
            for c in ("left_encoder_counts", "right_encoder_counts"):
                got, want = wrap_counter(np.array([row[c], expected.pop(c)]), 16, signed=True)
                assert got == want, (k, c)
        _assert_row(row, expected)


def _file(path, data: bytes):
    path.write_bytes(data)
    return path


def test_intact_stream_is_read_whole(tmp_path):
    scan = scan_frames(_VALID)
    assert scan.n_frames == 30 and scan.starts.tolist() == [k * _FRAME for k in range(30)]
    assert scan.bad_checksum == scan.truncated == scan.outside_bytes == 0
    table, meta, counts = read_oi(_file(tmp_path / "v.oi", _VALID), sidecar=False)
    assert len(table) == 30 and counts == {"frames": 30, "bad_checksum": 0, "truncated": 0,
                                            "bytes_outside_frames": 0, "bytes": len(_VALID)}
    for k in range(30):
        _assert_row(table.iloc[k], _expected_row(_TABLE, k))
    assert table["t"].tolist() == [0.015 * k for k in range(30)]


# Streams that mix frame layouts: the robot's stream changes when the host sends a new Stream command, and a
# capture can hold streams of several configurations.  Layouts of equal length with the ids in another order test
# that a frame is not read with the previous frame's layout.
_LAYOUTS = [
    [7, 19, 27],                 # bits, distance, wall signal: 11 bytes
    [27, 7, 19],                 # the same packets in another order: the same length, other id offsets
    [45, 46, 47, 29],            # light bumper bits, two light-bump signals, a cliff signal: 15 bytes
    [9, 10, 11, 12, 28, 31],     # the cliff bits and two cliff signals
    [43, 44, 41],                # encoder counts (signed 16-bit on the wire) and a requested velocity
    "group2",                    # group packet 2 = 17, 18, 19, 20, hand-made (the encoder writes single packets)
]
_MIXED = random_table("create2", n=40, seed=5, derived=False)
_GROUP_EXTRA = np.random.default_rng(5).integers(0, 256, (40, 2))   # packets 17 (IR character) and 18 (buttons)


def _mixed_frame(layout, r: int) -> tuple[bytes, dict]:
    """Frame of row r in a layout, and the values it carries (encoder counts wrapped, as a frame holds them)."""
    if layout == "group2":
        ir, buttons = (int(v) for v in _GROUP_EXTRA[r])
        d, a = int(_MIXED["distance"].iloc[r]), int(_MIXED["angle"].iloc[r])
        return (frame(2, ir, buttons, *struct.pack(">h", d), *struct.pack(">h", a)),
                {"oi_infrared_character_omni": ir, "oi_buttons": buttons, "distance": d, "angle": a})
    data, _ = encode_frames(_MIXED.iloc[[r]], packets=layout)
    values = {}
    for pid in layout:
        for c in PACKETS[pid].columns:
            v = _MIXED[c].iloc[r]
            values[c] = int(wrap_counter(np.array([v]), 16, signed=True)[0]) if c.endswith("encoder_counts") else v
    return data, values


def _unwrapped_if_everywhere(values: list[dict]) -> list[dict]:
    """The parser unwraps the encoder counts when every frame carries them: each count moves from the previous by
    the shortest way round the 16-bit circle (-32768..32767), starting from the first frame's value."""
    out = [dict(v) for v in values]
    for c in ("left_encoder_counts", "right_encoder_counts"):
        if all(c in v for v in out):
            for k in range(1, len(out)):
                out[k][c] = out[k - 1][c] + (out[k][c] - values[k - 1][c] + 32768) % 65536 - 32768
    return out


_ALL_COLUMNS = sorted({c for lay in _LAYOUTS for c in _mixed_frame(lay, 0)[1]})


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.tuples(st.integers(0, len(_LAYOUTS) - 1), st.integers(0, 39),
                          st.binary(max_size=6).map(lambda b: b.replace(bytes([HEADER]), b""))),
                min_size=1, max_size=25))
def test_fuzz_mixed_layouts_with_junk_between_frames(tmp_path, segments):
    """Frames of several layouts interleaved, with junk bytes (no header byte 19) between them: every frame is found
    at its offset with its values, NaN for the packets its layout lacks; read_oi returns one row per frame, the times
    of the stream period (junk counted as lost frames of the previous frame's length) or of the sidecar."""
    data, offsets, values, lengths, gaps = b"", [], [], [], []
    for lay, r, junk in segments:
        f, v = _mixed_frame(_LAYOUTS[lay], r)
        data += junk
        gaps.append(len(junk))
        offsets.append(len(data))
        data += f
        values.append(v)
        lengths.append(len(f))
    scan = scan_frames(data)
    assert scan.starts.tolist() == offsets
    assert scan.lengths.tolist() == lengths
    assert (scan.bad_checksum, scan.truncated, scan.outside_bytes) == (0, 0, sum(gaps))
    table = decode_frames(data, scan)
    assert len(table) == len(segments)
    values = _unwrapped_if_everywhere(values)
    for k, v in enumerate(values):
        _assert_row(table.iloc[k], v, absent=[c for c in _ALL_COLUMNS if c not in v])

    path = tmp_path / "mixed.oi"
    path.write_bytes(data)
    sidecar_path(path).unlink(missing_ok=True)
    if sum(lengths) < 0.5 * len(data):
        with pytest.raises(LogFormatError, match=r"^" + re.escape(str(path)) + r": not an Open Interface stream"):
            read_oi(path)
        return
    got, meta, counts = read_oi(path)
    assert len(got) == len(segments) and counts["frames"] == len(segments)
    assert counts["bytes_outside_frames"] == sum(gaps) and counts["bytes"] == len(data)
    for k, v in enumerate(values):
        _assert_row(got.iloc[k], v, absent=[c for c in _ALL_COLUMNS if c not in v])
    slot, expected_t = 0, [0.0]
    for k in range(1, len(segments)):
        slot += 1 + round(gaps[k] / lengths[k - 1])
        expected_t.append(0.015 * slot)
    np.testing.assert_allclose(got["t"].to_numpy(), expected_t, rtol=0, atol=1e-12)
    ids = {pid for lay in _LAYOUTS for pid in ([2] if lay == "group2" else lay)}
    used = sorted({pid for lay, _, _ in segments for pid in ([2] if _LAYOUTS[lay] == "group2" else _LAYOUTS[lay])})
    assert meta["oi_packets"] == used and set(used) <= ids
    assert meta["robot"] == ("create2" if any(p >= 43 for p in used) else "create1")
    # host receive times: one chunk per frame, starting at the frame (junk before a frame ends the previous chunk)
    times = [100.0 + 0.01 * k for k in range(len(segments))]
    sidecar_path(path).write_text("byte_offset,t\n" + "".join(f"{o},{t!r}\n" for o, t in zip(offsets, times)))
    got, meta, _ = read_oi(path)
    assert got["t"].tolist() == times and meta["oi_time_source"] == "sidecar mixed.oi.times.csv"
