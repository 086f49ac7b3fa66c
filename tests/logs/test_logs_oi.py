"""Open Interface stream captures: parser against hand-made frames, writer, round trips, fuzzing."""

import struct

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from logs_tables import random_table

from transfer.logs.oi import (
    PACKETS,
    encode_frames,
    read_oi,
    scan_frames,
    decode_frames,
    sidecar_path,
    times_from_period,
    write_oi,
)
from transfer.logs.schema import LogFormatError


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


def test_sidecar_chunks_give_repeated_times(tmp_path):
    df = random_table("create1", n=6, derived=False)
    data, starts = encode_frames(df)
    path = tmp_path / "s.oi"
    path.write_bytes(data)
    # host read three frames per chunk
    sidecar_path(path).write_text(f"byte_offset,t\n0,10.0\n{starts[3]},10.05\n")
    table, _, _ = read_oi(path)
    assert table["t"].tolist() == [10.0, 10.0, 10.0, 10.05, 10.05, 10.05]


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
