"""The robot's serial port: open it, send Open Interface commands, read the stream, stop safely.

Facts (shared/reference/create-robot-facts.md): 128 Start opens the OI in Passive mode; 131 Safe allows driving
with the robot's own cliff / wheel-drop protection; 148 Stream ``[148][N][ids]`` starts a frame every 15 ms;
145 Drive Direct gives the right wheel first.  A safe stop from a controller is Drive Direct 0 0, then Stop (173,
Create 2: closes the OI and ends the stream) or, on a Create 1, Pause Stream (150 0) and Start (128: back to
Passive, no driving).

Every command written is kept in :attr:`RobotLink.sent` (time, bytes), so a session can report -- and a test
check -- what the robot was told last.

Thread-safe writes: one lock is held for each command, and for the whole stop sequence, so no other command can
come between Drive Direct 0 0 and Stop; after :meth:`RobotLink.safe_stop` the link sends no drive command any more.
One thread reads the port (the session's reader); any thread may write.

A write fails when the port takes no byte for :data:`WRITE_TIMEOUT_S` (a port nobody reads).  On POSIX the link
writes itself (select for room, then ``os.write``): pyserial's own ``write`` with a ``write_timeout`` also raises
when the deadline has passed by the time a write that succeeded returns (pyserial issue #281), which a session
whose thread waited for the GIL under load took for a dead port.
"""
from __future__ import annotations

import os
import select
import threading
import time

import serial

from irobot.oi import commands as oc

__all__ = ["RobotLink", "LinkError", "WRITE_TIMEOUT_S"]

WRITE_TIMEOUT_S = 1.0  # a port that takes no byte of a command for this long is gone (or nobody reads it)


class LinkError(RuntimeError):
    """The port could not be opened, or failed while in use (unplugged, closed by the other end)."""


class RobotLink:
    def __init__(self, port: str, baud: int, robot: str = "create2", read_timeout_s: float = 0.05):
        self.port, self.baud, self.robot = port, int(baud), robot
        try:
            self.serial = serial.Serial(port, self.baud, timeout=read_timeout_s, write_timeout=WRITE_TIMEOUT_S)
        except (serial.SerialException, OSError, ValueError) as e:
            hint = ""
            if "Permission denied" in str(e):
                hint = " (add yourself to the port's group, e.g. `sudo usermod -aG dialout $USER`, and log in again)"
            raise LinkError(f"port {port}: cannot open it at {self.baud} baud: {e}{hint}") from None
        self.sent: list[tuple[float, bytes]] = []  # (time.monotonic() when written to the port, command)
        self.driving = False
        self.stopped = False  # a safe stop was made (or tried): no drive command is sent any more
        self.stop_written_at: float | None = None  # when the safe stop's Drive Direct 0 0 was written to the port
        self.stop_flushed_at: float | None = None  # ... and when the port had sent it (tcdrain; a pty: read by the peer)
        self.closed = False
        self._lock = threading.RLock()

    # ---------------------------------------------------------------------------------------------- commands
    def send(self, command: bytes) -> float:
        """Write a command and wait until the port has sent it; returns when it was written (``time.monotonic()``)."""
        with self._lock:
            try:
                self._write(bytes(command))
                written = time.monotonic()
                self.sent.append((written, bytes(command)))
                self.serial.flush()
            except (serial.SerialException, OSError) as e:
                raise LinkError(f"port {self.port}: write failed ({e}); is the robot still connected?") from None
            return written

    def _write(self, data: bytes) -> None:
        """All of ``data`` to the port; :class:`LinkError` if the port takes no byte for :data:`WRITE_TIMEOUT_S`
        (the time is counted while waiting for room only, never after a write that succeeded)."""
        fd = getattr(self.serial, "fd", None)
        if os.name != "posix" or not isinstance(fd, int):  # another platform or port type: pyserial's own write
            self.serial.write(data)
            return
        view = memoryview(data)
        while view:
            _, ready, _ = select.select([], [fd], [], WRITE_TIMEOUT_S)
            if not ready:
                raise LinkError(f"port {self.port}: write timed out: the port took no byte of a "
                                f"{len(data)}-byte command for {WRITE_TIMEOUT_S:g} s (is the robot reading?)")
            try:
                n = os.write(fd, view)
            except BlockingIOError:  # room went before the write: wait again
                continue
            view = view[n:]

    def start_stream(self, packet_ids: list[int], settle_s: float = 0.1) -> None:
        """Start (Passive), Safe (driving allowed, the robot's own protection on), then Stream the packets.

        Stale bytes waiting in the port (a stream left running by an earlier session) are discarded first."""
        self.serial.reset_input_buffer()
        self.send(oc.start())
        time.sleep(settle_s)
        self.send(oc.safe())
        time.sleep(settle_s)
        self.send(oc.stream(packet_ids))

    def drive_direct(self, left: float, right: float) -> float | None:
        """Send Drive Direct (right wheel first on the wire); returns when it was written (``time.monotonic()``), or
        None (nothing sent) once the link has stopped."""
        with self._lock:
            if self.stopped:
                return None
            written = self.send(oc.drive_direct(right, left))
            self.driving = (left, right) != (0, 0)
            return written

    def safe_stop(self) -> list[str]:
        """Wheels to 0, then close the OI (Create 2: Stop 173) or back to Passive (Create 1: Pause Stream, Start).

        Under the link's lock, so nothing comes between; :attr:`stop_written_at` is when Drive Direct 0 0 was written
        (None if it could not be).  After it, :meth:`drive_direct` sends nothing.
        Never raises: returns what failed (a gone port cannot be told anything)."""
        problems = []
        seq = [oc.drive_direct(0, 0)]
        seq += [oc.stop()] if self.robot == "create2" else [oc.pause_stream(), oc.start()]
        with self._lock:
            self.stopped = True
            for k, cmd in enumerate(seq):
                n = len(self.sent)
                try:
                    self.send(cmd)
                except LinkError as e:
                    problems.append(str(e))
                    break
                finally:
                    if k == 0 and len(self.sent) > n:  # written (even if its flush failed)
                        self.stop_written_at = self.sent[n][0]
                if k == 0:
                    self.stop_flushed_at = time.monotonic()
            self.driving = False
        return problems

    # -------------------------------------------------------------------------------------------------- read
    def read(self) -> bytes:
        """What has arrived: waits up to the read timeout for the first byte."""
        try:
            data = self.serial.read(max(1, self.serial.in_waiting))
        except (serial.SerialException, OSError, TypeError) as e:
            # pyserial raises TypeError inside in_waiting when the fd vanished under it
            raise LinkError(f"port {self.port}: read failed ({e}); the port disappeared (unplugged, robot off, "
                            f"or the virtual robot exited)") from None
        try:
            if data and self.serial.in_waiting:
                data += self.serial.read(self.serial.in_waiting)
        except (serial.SerialException, OSError, TypeError):
            pass  # keep what arrived (pyserial drops a partial read on error); the next read raises
        return data

    def waiting(self) -> int:
        try:
            return int(self.serial.in_waiting)
        except (serial.SerialException, OSError, TypeError):
            return 0

    def close(self) -> None:
        if not self.closed:
            try:
                self.serial.close()
            except (serial.SerialException, OSError):
                pass
            self.closed = True

    @property
    def last_commands(self) -> list[str]:
        """The last three commands sent, readable (``drive_direct right 0 left 0``, ``stop``)."""
        out = []
        for _, c in list(self.sent)[-3:]:
            cmd = oc.Command(c[0], c[1:])
            if c[0] == oc.OP.DRIVE_DIRECT:
                out.append("drive_direct right {} left {}".format(*cmd.words()))
            elif c[0] == oc.OP.STREAM:
                out.append(f"stream {list(c[2:])}")
            else:
                out.append(" ".join([cmd.name, *map(str, c[1:])]))
        return out
