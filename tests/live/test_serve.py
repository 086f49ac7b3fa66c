"""The virtual Create: OI command lengths, packet bytes, and ``python -m sim.serve`` on a real pty, driven by
pyserial and by a third-party Create 2 library (pycreate2)."""
from __future__ import annotations

import gc
import struct
import time

import numpy as np
import pandas as pd
import pytest
import serial

from irobot.logs.oi import GROUPS, PACKETS, decode_frames, encode_frames, scan_frames
from irobot.oi import commands as oc
from irobot.oi import frames


# ------------------------------------------------------------------------------------------------ commands
def test_every_command_is_skipped_whole_by_its_length():
    """Each OI command of the facts' table, followed by Start: the parser must see exactly these commands."""
    facts = {7: 0, 128: 0, 129: 1, 131: 0, 132: 0, 133: 0, 134: 0, 135: 0, 136: 0, 137: 4, 138: 1, 139: 3, 141: 1,
             142: 1, 143: 0, 144: 3, 145: 4, 146: 4, 150: 1, 162: 2, 163: 4, 164: 4, 165: 1, 167: 15, 168: 3, 173: 0}
    stream = bytearray()
    expected = []
    for op, n in facts.items():
        data = bytes([128] * n)  # data bytes that look like opcodes: misread lengths would show
        stream += bytes([op]) + data
        expected.append((op, data))
    song = bytes([140, 0, 3, 60, 16, 62, 16, 64, 16])  # song 0, three notes: 2 + 2*3 data bytes
    stream += song
    expected.append((140, song[1:]))
    stream += bytes([148, 3, 7, 46, 47]) + bytes([149, 2, 100, 106])
    expected += [(148, bytes([3, 7, 46, 47])), (149, bytes([2, 100, 106]))]
    parser = oc.CommandParser()
    got = []
    for b in stream:  # one byte at a time: lengths must carry across reads
        got += [(c.opcode, c.data) for c in parser.feed(bytes([b]))]
    assert got == expected
    assert parser.unknown == 0 and parser.pending == 0


def test_unknown_bytes_are_ignored_and_counted():
    parser = oc.CommandParser()
    cmds = parser.feed(bytes([0, 1, 255, 128, 200, 145, 0, 100, 255, 156]))
    assert [(c.name, c.words()) for c in cmds] == [("start", ()), ("drive_direct", (100, -100))]
    assert parser.unknown == 4


def test_encoders_refuse_out_of_range():
    assert oc.drive_direct(right=-50, left=50) == bytes([145]) + struct.pack(">hh", -50, 50)
    with pytest.raises(ValueError, match="right wheel: 501"):
        oc.drive_direct(501, 0)
    with pytest.raises(ValueError, match="radius"):
        oc.drive(100, 5000)


# ------------------------------------------------------------------------------------------------- packets
def _row(rng) -> dict:
    """A random row of every single packet's columns, within each packet's range."""
    row = {}
    for pid, p in PACKETS.items():
        if p.is_bits:
            row.update({c: bool(rng.integers(0, 2)) for c in p.columns})
        else:
            bits = 8 * p.size
            lo, hi = (-(1 << (bits - 1)), (1 << (bits - 1)) - 1) if p.signed else (0, (1 << bits) - 1)
            if p.columns[0] in ("wall_signal",) or p.columns[0].endswith("_signal"):
                lo, hi = 0, 4095
            if p.columns[0].startswith("requested_") and "radius" not in p.columns[0]:
                lo, hi = -500, 500
            row[p.columns[0]] = int(rng.integers(lo, hi + 1))
    row["wheel_drop_caster"] = False
    return row


def test_frames_match_the_capture_encoder_and_decode_back():
    """Stream frames of single packets equal irobot.logs.oi.encode_frames' bytes (an independent encoder)."""
    rng = np.random.default_rng(0)
    ids = [7, 19, 20, 27, 28, 41, 42, 43, 44, 45, 46, 51]
    rows = [_row(rng) for _ in range(20)]
    mine = b"".join(frames.frame(ids, r) for r in rows)
    cols = sorted({c for pid in ids for c in PACKETS[pid].columns})
    df = pd.DataFrame([{c: r[c] for c in cols} for r in rows])
    df.insert(0, "t", np.arange(len(df)) * 0.015)
    theirs, _ = encode_frames(df, ids)
    assert mine == theirs


def test_groups_have_their_lengths_and_decode_like_their_members():
    rng = np.random.default_rng(1)
    row = _row(rng)
    assert {g: len(frames.packet_data(g, row)) for g in (0, 6, 100, 101, 106, 107)} == \
        {0: 26, 6: 52, 100: 80, 101: 28, 106: 12, 107: 9}
    data = frames.frame([100], row)
    scan = scan_frames(data)
    assert scan.n_frames == 1
    back = decode_frames(data, scan).iloc[0]
    for pid in GROUPS[100]:
        for c in PACKETS[pid].columns:
            assert int(back[c]) == int(row[c]), (pid, c)


# ------------------------------------------------------------------------------------------------ the server
def test_serve_prints_its_port_and_streams_on_request(virtual_create):
    vc = virtual_create("realtime=false")
    assert vc.port.startswith("/dev/pts/")
    with serial.Serial(vc.port, 115200, timeout=0.5) as ser:
        ser.write(oc.sensors(106))  # OI off: a Create ignores all but Start
        assert ser.read(12) == b""
        ser.write(oc.start() + bytes([139, 0, 0, 0]) + oc.stream([46, 47, 48, 49, 50, 51]))  # LEDs: skipped whole
        got = bytearray()
        t0 = time.monotonic()
        while len(got) < 21 * 200 and time.monotonic() - t0 < 5:
            got += ser.read(4096)
        ser.write(oc.stop())
        time.sleep(0.2)
        got += ser.read(ser.in_waiting)
    stats = vc.stop()
    scan = scan_frames(bytes(got))
    assert scan.n_frames == stats["frames_sent"] >= 200  # every frame sent arrived, and nothing else
    assert scan.bad_checksum == scan.truncated == scan.outside_bytes == 0
    assert stats["commands_by_name"] == {"leds": 1, "sensors": 1, "start": 1, "stop": 1, "stream": 1}
    assert stats["ignored_in_mode"] == 1 and stats["ignored_bytes"] == 0
    assert "sent" in vc.output and f"{stats['frames_sent']} frames" in vc.output


def test_the_virtual_robot_is_deterministic_by_seed():
    """The same commands at the same packets give the same frames; another seed (randomised domain) others."""
    from sim.config import from_overrides
    from sim.serve import VirtualCreate
    from sim.simulation import Simulation

    def frames(seed):
        cfg = from_overrides("robot=create2", "arena=wall", "domain=randomized", f"seed={seed}")
        with Simulation(cfg) as sim:
            robot = VirtualCreate(sim, seed=seed)
            robot.receive(oc.start() + oc.safe() + oc.stream([7, 43, 44, 46, 47, 48]))
            out = []
            for k in range(120):
                if k == 20:
                    robot.receive(oc.drive_direct(right=-80, left=80))
                robot.tick()
                out.append(robot.next_frame())
        return out

    a, b, c = frames(3), frames(3), frames(4)
    assert a == b
    assert a != c
    assert len({f for f in a}) > 50  # the robot spins: the frames change


def test_pycreate2_opens_starts_drives_and_reads_sensors(virtual_create, capsys):
    pycreate2 = pytest.importorskip("pycreate2")
    vc = virtual_create()
    bot = pycreate2.Create2(vc.port)
    bot.sleep_timer = 0.05  # its default 0.5 s waits after every mode command; the virtual robot needs none
    bot.start()
    bot.safe()  # also plays songs (Song 140, Play 141): commands the robot must skip whole
    s0 = bot.get_sensors()
    assert s0.open_interface_mode == 2  # Safe
    assert s0.light_bumper_center_left > 1000  # the wall 0.19 m ahead
    bot.drive_direct(-100, 100)  # right -100, left +100 mm/s: spin clockwise
    time.sleep(1.0)
    s1 = bot.get_sensors()
    bot.drive_stop()
    del bot  # its destructor stops the motors, turns the LEDs off, sends Stop and closes the port
    gc.collect()
    stats = vc.stop()
    assert (s1.velocity_right, s1.velocity_left) == (-100, 100)
    left = (s1.encoder_counts_left - s0.encoder_counts_left) % 65536
    right = (s0.encoder_counts_right - s1.encoder_counts_right) % 65536
    assert 100 < left < 400 and 100 < right < 400  # ~1 s at 100 mm/s = ~225 counts of 0.4446 mm
    assert -70 < s1.angle < -30  # degrees since the last request, clockwise: 200 / 235 rad/s for ~1 s
    assert stats["commands_by_name"]["song"] >= 4 and stats["ignored_bytes"] == 0
    assert stats["answers"] == 2
    assert stats["mode"] == "off" and stats["commands_by_name"]["stop"] == 1


def test_stepping_packet_by_packet_equals_the_block_run():
    """Simulation.step (the virtual robot's clock) against Simulation.run on the same commands (nominal domain: no
    noise, so the two paths must agree to the bit)."""
    from sim.config import from_overrides
    from sim.simulation import Simulation

    cfg = from_overrides("robot=create2", "arena=wall", "behaviour=spin_constant", "sim.behaviour.still_s=0.3",
                         "duration_s=1.5")
    with Simulation(cfg) as sim:
        block = sim.run()
    with Simulation(cfg) as sim:
        cmds = sim.behaviour.schedule(len(block))
        rows = pd.DataFrame([sim.step(*c) for c in cmds])
    assert len(rows) == len(block) == 100
    assert (block["light_bump_left_signal"].nunique() > 5) and (block["left_encoder_counts"].iloc[-1] > 100)
    pd.testing.assert_frame_equal(rows[block.columns], block, check_dtype=False)
