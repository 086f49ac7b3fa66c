"""A virtual Create: the PyBullet simulator behind a pseudo-terminal, speaking the Open Interface.

    python -m sim.serve robot=create2 arena=wall [seed=0] [realtime=true] [duration_s=...]

The first line on stdout is ``port: /dev/pts/N``: open that path as the robot's serial port (pyserial, pycreate2,
``transfer.live``).  A Hydra app on ``conf/serve.yaml``; the simulator groups take the short forms of ``sim.record``.

What it does (facts: shared/reference/create-robot-facts.md, Create 2 OI manual):

* acts on Start (128: OI on, Passive), Safe / Full (131 / 132), Drive (137) and Drive Direct (145) -- driving only
  in Safe or Full mode, as the robot does --, Sensors (142, a packet or a group: 0, 6, 100, 101, 106, 107, ...),
  Query List (149), Stream (148), Pause/Resume Stream (150), Stop (173: OI off, stream off) and Reset (7) on a
  Create 2; in Off mode (before Start, after Stop) only Start is heard; a Create 1 (``robot=create1``) has packets
  7-42 only and no Stop/Reset: those are refused and counted;
* knows the data length of every OI command (:data:`irobot.oi.commands.DATA_BYTES`), so those it does not act on
  (LEDs, songs, digit LEDs, ...) are skipped whole; bytes that are no opcode are ignored and counted;
* steps the simulation one packet (15 ms of simulated time) at a time with the wheel command in force; in Safe mode
  a cliff or wheel drop stops the wheels and drops to Passive (the robot's own protection);
* streams a frame after every packet while a stream is on.  ``realtime=true``: packets are paced to the wall clock.
  ``realtime=false``: while streaming, the next packet is simulated as soon as the last frame has been taken by the
  port (as fast as the reader reads); when not streaming, time runs at wall-clock pace.  A frame the port cannot
  take at once (nobody reading, the pty buffer full) is dropped whole and counted, never sent in part;
* counts frames sent on both ends' terms (whole frames written to the pty), and prints the counts on SIGINT/SIGTERM
  or at the end of ``duration_s``; ``stats=PATH`` also writes them as JSON, ``command_log=PATH`` every command
  received as a JSON line (opcode, name, data, packet index), for tests of a controller.

Deterministic by seed: the same command bytes at the same packet indices give the same frames.  ``faults.*``
make the robot misbehave on purpose (go silent, send garbage and bad checksums, hang up the port, press the bumper) to
test clients.
"""
from __future__ import annotations

import errno
import fcntl
import json
import os
import select
import signal
import struct
import sys
import termios
import time
import tty
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import hydra
import numpy as np
from omegaconf import DictConfig, OmegaConf

from irobot.oi import commands as oc
from irobot.oi import frames
from irobot.paths import conf_dir
from sim.cli import rewrite_argv
from sim.config import SimConfig, load
from sim.simulation import Simulation

__all__ = ["VirtualCreate", "PtyServer", "FaultConfig", "main"]

# Packets the simulator has no model for, with plausible constant readings (Create 2 OI units).
_CONSTANTS = {"oi_voltage": 15800, "oi_current": -250, "oi_temperature": 25, "oi_battery_charge": 2200,
              "oi_battery_capacity": 2696, "oi_charging_state": 0, "oi_charging_sources_available": 0}


@dataclass
class FaultConfig:
    """Misbehaviour on purpose, counted in stream frames sent (null: never)."""

    silent_after_frames: Optional[int] = None  # then send nothing more (stream, answers), as a dead robot
    garbage_after_frames: Optional[int] = None  # then, for `garbage_frames` frames: ...
    garbage_frames: int = 0  # ... every other frame with a broken checksum, the others after random bytes
    garbage_bytes: int = 7  # random bytes before each frame of the garbage spell
    hangup_after_frames: Optional[int] = None  # then close the pty (the port disappears) and exit
    bump_after_frames: Optional[int] = None  # then, for `bump_frames` frames, the left bumper pressed (packet 7 bit 1)
    bump_frames: int = 1


class VirtualCreate:
    """The robot side of the OI, no I/O: commands in, answer bytes and stream frames out."""

    def __init__(self, sim: Simulation, faults: FaultConfig | None = None, seed: int = 0):
        self.sim = sim
        self.create2 = sim.cfg.robot.name == "create2"
        # a Create 1 has packets 7-42 (groups 0-6) and no Stop / Reset (Create 2 only)
        self.valid_ids = {i for i in (*frames.PACKETS, *frames.GROUPS)
                          if self.create2 or max(frames.expand([i])) <= 42}
        self.faults = faults or FaultConfig()
        self.rng = np.random.default_rng(seed)
        self.parser = oc.CommandParser()
        self.mode = 0  # off until Start
        self.wheels = (0.0, 0.0)  # (left, right) mm/s in force
        self.drive_request: tuple[int, int] | None = None  # (velocity, radius) of the last Drive (137)
        self.stream_ids: list[int] = []
        self.paused = False
        self.packets = 0
        self.row: dict = {}
        self._odo = {"distance": 0, "angle": 0}  # since the last report (packets 19/20)
        self.counts = {"frames_sent": 0, "bytes_sent": 0, "frames_dropped_port_full": 0, "frames_corrupted": 0,
                       "garbage_bytes_sent": 0, "commands": 0, "ignored_bytes": 0, "ignored_in_mode": 0,
                       "refused": 0, "safety_stops": 0, "answers": 0, "bump_frames_sent": 0}
        self.bump_packets: list[int] = []  # the packet index of each frame with the fault's bump
        self.by_name: dict[str, int] = {}
        self.command_log: list[dict] = []
        self._corrupt_next = False
        self.tick()

    # ------------------------------------------------------------------------------------------------ commands
    @property
    def streaming(self) -> bool:
        return bool(self.stream_ids) and not self.paused and self.mode > 0

    @property
    def silent(self) -> bool:
        n = self.faults.silent_after_frames
        return n is not None and self.counts["frames_sent"] >= n

    def receive(self, data: bytes) -> bytes:
        """Bytes from the controller -> the answer bytes to send back (Sensors / Query List)."""
        out = bytearray()
        for cmd in self.parser.feed(data):
            self.counts["commands"] += 1
            self.by_name[cmd.name] = self.by_name.get(cmd.name, 0) + 1
            self.command_log.append({"packet": self.packets, "opcode": cmd.opcode, "name": cmd.name,
                                     "data": list(cmd.data)})
            out += self._act(cmd)
        self.counts["ignored_bytes"] = self.parser.unknown
        return bytes(out)

    def _act(self, cmd: oc.Command) -> bytes:
        op = cmd.opcode
        if self.mode == 0 and op != oc.OP.START:
            self.counts["ignored_in_mode"] += 1
            return b""
        if op == oc.OP.START:  # Passive from any mode: no driving, so the wheels stop
            self.mode = 1
            self._set_wheels(0.0, 0.0)
        elif op in (oc.OP.SAFE, oc.OP.FULL):
            self.mode = 2 if op == oc.OP.SAFE else 3
        elif op in (oc.OP.STOP, oc.OP.RESET) and not self.create2:
            self.counts["refused"] += 1  # Create 2 only
        elif op in (oc.OP.STOP, oc.OP.RESET):
            self.mode = 0
            self.stream_ids, self.paused = [], False
            self._set_wheels(0.0, 0.0)
        elif op in (oc.OP.DRIVE, oc.OP.DRIVE_DIRECT):
            if self.mode < 2:
                self.counts["ignored_in_mode"] += 1  # Passive: no driving
                return b""
            if op == oc.OP.DRIVE_DIRECT:
                right, left = cmd.words()
                self._set_wheels(float(np.clip(left, -500, 500)), float(np.clip(right, -500, 500)))
            else:
                v, r = cmd.words()
                self._set_wheels(*self._drive_wheels(v, r))
                self.drive_request = (int(np.clip(v, -500, 500)), int(r))
        elif op == oc.OP.STREAM:
            ids = list(cmd.data[1:])
            if any(i not in self.valid_ids for i in ids) or frames.data_length(ids) + len(ids) > 255:
                self.counts["refused"] += 1  # packet ids this robot lacks, or more than a frame holds
                return b""
            self.stream_ids, self.paused = ids, False
        elif op == oc.OP.PAUSE_RESUME:
            self.paused = cmd.data[0] == 0
        elif op in (oc.OP.SENSORS, oc.OP.QUERY_LIST):
            ids = list(cmd.data) if op == oc.OP.SENSORS else list(cmd.data[1:])
            if any(i not in self.valid_ids for i in ids):
                self.counts["refused"] += 1
                return b""
            if self.silent:
                return b""
            self.counts["answers"] += 1
            return self._report(ids, frames.response)
        return b""  # known command the simulator does not act on (LEDs, songs, ...): skipped whole

    def _drive_wheels(self, v: int, r: int) -> tuple[float, float]:
        """Drive (137) velocity and radius -> (left, right) wheel speeds (mm/s)."""
        v = float(np.clip(v, -500, 500))
        half = self.sim.cfg.robot.wheels.separation * 1000.0 / 2
        if r in (32767, -32768) or r == 0:
            return v, v
        if r == 1:
            return -v, v  # spin counter-clockwise
        if r == -1:
            return v, -v
        r = float(np.clip(r, -2000, 2000))
        left, right = v * (r - half) / r, v * (r + half) / r
        scale = max(1.0, abs(left) / 500, abs(right) / 500)
        return left / scale, right / scale

    def _set_wheels(self, left: float, right: float) -> None:
        self.wheels = (left, right)
        self.drive_request = None

    # ------------------------------------------------------------------------------------------------- packets
    def tick(self) -> None:
        """Simulate one packet (15 ms) with the wheel command in force."""
        row = self.sim.step(*self.wheels)
        self.packets += 1
        self._odo["distance"] += row["distance"]
        self._odo["angle"] += row["angle"]
        row.update(_CONSTANTS)
        row["oi_mode"] = self.mode
        row["oi_number_of_stream_packets"] = len(self.stream_ids)
        if self.drive_request is not None:
            row["requested_velocity"], row["requested_radius"] = self.drive_request
        self.row = row
        hazard = any(row.get(c) for c in ("cliff_left", "cliff_front_left", "cliff_front_right", "cliff_right",
                                          "wheel_drop_left", "wheel_drop_right"))
        if self.mode == 2 and hazard and self.wheels != (0.0, 0.0):
            self._set_wheels(0.0, 0.0)
            self.mode = 1
            self.counts["safety_stops"] += 1

    def _report(self, ids, encode, **override) -> bytes:
        row = dict(self.row, distance=self._odo["distance"], angle=self._odo["angle"], **override)
        self._odo = {"distance": 0, "angle": 0}
        return encode(ids, row)

    def next_frame(self) -> tuple[str, bytes] | None:
        """The stream frame of the current packet, or None when not streaming: ``("frame", bytes)``, or during a
        garbage spell (faults) ``("corrupt", frame with a broken checksum)`` / ``("garbage", junk + frame)``."""
        if not self.streaming or self.silent:
            return None
        f = self.faults
        n = self.counts["frames_sent"]
        if f.bump_after_frames is not None and f.bump_after_frames <= n < f.bump_after_frames + f.bump_frames:
            data = self._report(self.stream_ids, frames.frame, bump_left=True)
            self.counts["bump_frames_sent"] += 1
            self.bump_packets.append(self.packets)
            return "frame", data
        data = self._report(self.stream_ids, frames.frame)
        sent = self.counts["frames_sent"] + self.counts["frames_corrupted"]
        if f.garbage_after_frames is not None and f.garbage_after_frames <= sent < f.garbage_after_frames + f.garbage_frames:
            self._corrupt_next = not self._corrupt_next
            if self._corrupt_next:
                return "corrupt", data[:-1] + bytes([data[-1] ^ 0x5A])
            return "garbage", self.rng.integers(0, 256, f.garbage_bytes, dtype=np.uint8).tobytes() + data
        return "frame", data

    @property
    def hangup(self) -> bool:
        n = self.faults.hangup_after_frames
        return n is not None and self.counts["frames_sent"] >= n


class PtyServer:
    """The pty and the clock around a :class:`VirtualCreate`."""

    def __init__(self, robot: VirtualCreate, realtime: bool = True, command_log: str | None = None):
        self.robot = robot
        self.realtime = realtime
        self.period = robot.sim.period
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave, termios.TCSANOW)  # no echo, no line discipline: bytes pass as they are
        os.set_blocking(self.master, False)
        self.port = os.ttyname(self.slave)
        self._out = bytearray()
        self._pending_frame: str | None = None  # the kind of the frame being written ("frame", "corrupt")
        self._log = open(command_log, "w") if command_log else None
        self._logged = 0
        self.stop_reason = ""
        self.stop_requested: str | None = None  # set by a signal handler; the loop ends at its next turn

    def close(self) -> None:
        for fd in (self.master, self.slave):
            try:
                os.close(fd)
            except OSError:
                pass
        self.master = self.slave = -1
        if self._log:
            self._log.close()
            self._log = None

    def _flush_log(self) -> None:
        if self._log:
            for entry in self.robot.command_log[self._logged:]:
                self._log.write(json.dumps(entry) + "\n")
            self._logged = len(self.robot.command_log)
            self._log.flush()

    def _write(self) -> None:
        if not self._out:
            return
        try:
            n = os.write(self.master, self._out)
        except BlockingIOError:
            return
        del self._out[:n]
        self.robot.counts["bytes_sent"] += n
        if not self._out and self._pending_frame:
            if self._pending_frame == "frame":  # counted when its last byte is in the pty
                self.robot.counts["frames_sent"] += 1
            self._pending_frame = None

    def _queue_frame(self) -> None:
        nxt = self.robot.next_frame()
        if nxt is None:
            return
        kind, data = nxt
        c = self.robot.counts
        if self._out:  # the port has not taken the last frame: a real UART would overrun; drop this one whole
            c["frames_dropped_port_full"] += 1
            return
        if kind == "corrupt":
            c["frames_corrupted"] += 1
        elif kind == "garbage":
            c["garbage_bytes_sent"] += self.robot.faults.garbage_bytes
        self._out += data
        self._pending_frame = "corrupt" if kind == "corrupt" else "frame"
        self._write()

    def serve(self, duration_s: float | None = None, status_every_s: float = 2.0) -> None:
        robot = self.robot
        t0 = time.monotonic()
        next_tick = t0 + self.period
        next_status = t0 + status_every_s
        end = t0 + duration_s if duration_s else None
        while True:
            if self.stop_requested:  # checked between whole steps, so every count stays exact
                self.stop_reason = f"stopped by {self.stop_requested}"
                return
            now = time.monotonic()
            if end is not None and now >= end:
                self.stop_reason = f"duration_s={duration_s} reached"
                return
            fast = not self.realtime and robot.streaming and not robot.silent
            if fast and not self._out:
                timeout = 0.0
            else:
                timeout = max(0.0, next_tick - now)
            wlist = [self.master] if self._out else []
            r, w, _ = select.select([self.master], wlist, [], timeout)
            if r:
                try:
                    data = os.read(self.master, 4096)
                except OSError as e:
                    if e.errno not in (errno.EAGAIN, errno.EIO):
                        raise
                    data = b""
                if data:
                    answer = robot.receive(data)
                    self._flush_log()
                    if answer:
                        self._out_answer(answer)
            if w:
                self._write()
            now = time.monotonic()
            due = not self._out if fast else now >= next_tick  # fast: never outrun the reader
            if due:
                robot.tick()
                self._queue_frame()
                if robot.hangup:
                    self._wait_read(3.0)
                    self.stop_reason = f"hung up the port after {robot.counts['frames_sent']} frames (faults)"
                    return
                next_tick = (now if fast else next_tick) + self.period
                if not fast and now - next_tick > 1.0:  # fell far behind (suspended?): do not burst to catch up
                    next_tick = now + self.period
            if now >= next_status:
                c = robot.counts
                line = (f"sim.serve: {robot.packets} packets, {c['frames_sent']} frames sent, mode "
                        f"{oc.MODES[robot.mode]}, wheels L {robot.wheels[0]:+.0f} R {robot.wheels[1]:+.0f} mm/s")
                tty_ = sys.stderr.isatty()
                print("\r" + line if tty_ else line, end="" if tty_ else "\n", file=sys.stderr, flush=True)
                next_status = now + status_every_s

    def _wait_read(self, timeout_s: float, quiet_s: float = 0.2) -> None:
        """Until the client has read every byte written (or the timeout): closing the pty discards unread bytes,
        so a hang-up right away would lose frames that were counted as sent.

        Bytes written to the master reach the slave's read queue through the kernel's flip buffer, pushed by a
        worker thread: for a moment after the write, FIONREAD on the slave can say 0 with bytes still in flight
        (seen on a loaded 2-core machine: the client got 119 of 120 frames).  So the queue must stay empty for
        ``quiet_s``, not once."""
        t0 = time.monotonic()
        while self._out and time.monotonic() - t0 < timeout_s:
            select.select([], [self.master], [], 0.05)
            self._write()
        empty_since = None
        while time.monotonic() - t0 < timeout_s:
            waiting = struct.unpack("i", fcntl.ioctl(self.slave, termios.FIONREAD, b"\0\0\0\0"))[0]
            now = time.monotonic()
            if waiting:
                empty_since = None
            elif empty_since is None:
                empty_since = now
            elif now - empty_since >= quiet_s:
                return
            time.sleep(0.01)

    def _out_answer(self, answer: bytes) -> None:
        if self._out:  # after the frame in progress; never inside it
            self._out += answer
        else:
            try:
                n = os.write(self.master, answer)
            except BlockingIOError:
                n = 0
            self.robot.counts["bytes_sent"] += n
            self._out += answer[n:]


def summary(robot: VirtualCreate, reason: str, seconds: float) -> dict:
    return {"reason": reason, "seconds": round(seconds, 3), "packets": robot.packets, **robot.counts,
            "bump_packets": robot.bump_packets,
            "commands_by_name": dict(sorted(robot.by_name.items())), "mode": oc.MODES[robot.mode]}


def serve(sim_cfg: SimConfig, realtime: bool = True, duration_s: float | None = None, faults: FaultConfig | None = None,
          stats: str | None = None, command_log: str | None = None) -> dict:
    """Run a virtual Create until SIGINT/SIGTERM (or ``duration_s``); print the port first and the counts last."""
    t0 = time.monotonic()
    with Simulation(sim_cfg) as sim:
        robot = VirtualCreate(sim, faults, seed=sim_cfg.seed)
        server = PtyServer(robot, realtime=realtime, command_log=command_log)

        def _signal(signum, frame):
            server.stop_requested = server.stop_requested or signal.Signals(signum).name

        old = {s: signal.signal(s, _signal) for s in (signal.SIGINT, signal.SIGTERM)}
        print(f"port: {server.port}", flush=True)
        try:
            server.serve(duration_s)
        finally:
            server._flush_log()
            server.close()
    reason = server.stop_reason
    out = summary(robot, reason, time.monotonic() - t0)
    c = robot.counts
    print(f"\nsim.serve: {reason}: sent {c['frames_sent']} frames ({c['bytes_sent']} bytes) in "
          f"{out['seconds']:.1f} s, {robot.packets} packets simulated; {c['frames_dropped_port_full']} frames dropped "
          f"(port not read), {c['frames_corrupted']} corrupted and {c['garbage_bytes_sent']} garbage bytes (faults); "
          f"{c['commands']} commands ({', '.join(f'{k} {v}' for k, v in out['commands_by_name'].items()) or 'none'}), "
          f"{c['ignored_bytes']} unknown bytes ignored, {c['ignored_in_mode']} commands ignored in their mode, "
          f"{c['refused']} refused (packets or commands this robot lacks)",
          flush=True)
    if stats:
        Path(stats).parent.mkdir(parents=True, exist_ok=True)
        Path(stats).write_text(json.dumps(out, indent=1))
    for s, h in old.items():
        signal.signal(s, h)
    return out


@hydra.main(config_path=str(conf_dir()), config_name="serve", version_base="1.3")
def _hydra_main(cfg: DictConfig) -> None:
    faults = OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(FaultConfig), cfg.faults))
    serve(load(cfg.sim), realtime=bool(cfg.realtime), duration_s=cfg.duration_s, faults=faults, stats=cfg.stats,
          command_log=cfg.command_log)


def main() -> None:
    rewrite_argv()
    _hydra_main()


if __name__ == "__main__":
    main()
