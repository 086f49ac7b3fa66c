"""The port side of a live session, in a thread of its own: read, capture, parse, keep the robot safe, drive.

:class:`StreamReader` never waits for learning.  Per read of the port it

1. appends the bytes to the capture (``.oi`` + ``.times.csv``, flushed: a crash keeps them),
2. parses them (:meth:`.parser.StreamParser.feed`, scan only: exactly the frames the offline reader finds),
3. checks every frame just parsed, from the first one and whatever was last commanded (before the first drive
   command, after a Drive Direct 0 0 as while driving): that its layout carries the packets of the stop conditions
   (else :class:`StreamRefused`: a frame without them could not be checked), and its hazard bits
   (:meth:`.parser.StreamParser.flags`, from the frames' bytes) -- bumps, wheel drops, cliffs (``stop_on``: which of
   them; default all, and a closed loop whose behaviour and reflex handle bumps leaves them out) -- and on the first
   hazard sends the safe stop itself (:meth:`.link.RobotLink.safe_stop`: Drive Direct 0 0, then Stop),
4. hands the frames to the learner through a queue (the parser's chunks, decoded to table rows by the learner's
   thread; never dropped), then checks the learner's backlog (frames read but not yet learned, ``learned()``):
   beyond ``max_backlog_frames`` it stops the robot (the learner's predictions, and a closed loop's commands, are
   that far behind the robot), and
5. sends the behaviour's wheel command for the frame count, if it changed (an open-loop schedule; a closed loop's
   commands depend on the learner's predictions and are sent from the learner's thread, ``transfer.live.control``).

So the time from a hazard frame's arrival to the stop is one read's work (capture, scan, check: well under a
millisecond of interpreter time), whatever the learner's backlog.  It ends the stream itself when ``duration_s`` is
reached, at a hazard, at a backlog beyond the bound, when the robot goes silent (:class:`StreamSilent`), sends frames
without the stop conditions' packets (:class:`StreamRefused`) or the port fails (:class:`.link.LinkError`), or when
:attr:`StreamReader.stop_request` is set (a signal, a learning error).  Whatever ends it, it stops the robot first,
then reads the port until it is quiet (``drain_s``: the frames already on their way go to the capture and the
learner), then puts ``None`` on the queue.
"""
from __future__ import annotations

import logging
import queue
import threading
import time

import numpy as np

from irobot.oi import commands as oc
from transfer.live.capture import CaptureWriter
from transfer.live.link import LinkError, RobotLink
from transfer.live.parser import Chunk, StreamParser, packet_of

__all__ = ["StreamReader", "StreamSilent", "StreamRefused", "HAZARDS", "hazard_packets"]

log = logging.getLogger(__name__)

#: Bits of packets 7 (bumps, wheel drops) and 9-12 (cliffs) that stop a driving robot.
HAZARDS = ("bump_left", "bump_right", "wheel_drop_left", "wheel_drop_right", "wheel_drop_caster", "cliff_left",
           "cliff_front_left", "cliff_front_right", "cliff_right")


class StreamSilent(LinkError):
    """No byte from the robot for longer than the stream timeout."""


class StreamRefused(LinkError):
    """The robot sends frames whose layout lacks a packet that carries a stop condition: they cannot be checked."""


def hazard_packets(stop_on) -> list[int]:
    """The packets that carry the hazards of ``stop_on`` (7: bumps, wheel drops; 9-12: cliffs), in id order."""
    return sorted({packet_of(h) for h in stop_on})


class StreamReader(threading.Thread):
    """Reads the port from Start to the end of the drain; see the module docstring.

    After it has finished (``join``): :attr:`cause` is why the stream ended (``duration``, ``safety``, ``backlog``,
    ``request``, ``error``), :attr:`reason` says it in words, :attr:`error` is the exception that ended it (the port, silence, a
    bug) or None, :attr:`problems` what failed while stopping, :attr:`hazard` the safety stop's frame, bits and the
    time its read returned.  All times are ``time.monotonic()`` values."""

    def __init__(self, link: RobotLink, capture: CaptureWriter, parser: StreamParser, frames: queue.Queue,
                 packet_ids: list[int], t0: float, schedule: np.ndarray | None = None,
                 duration_s: float | None = None, stream_timeout_s: float = 1.0, drain_s: float = 0.3,
                 stop_on: tuple[str, ...] = HAZARDS, learned=None, max_backlog_frames: int | None = None):
        super().__init__(name="live-reader", daemon=True)
        self.link, self.capture, self.parser, self.frames_out = link, capture, parser, frames
        self.packet_ids = list(packet_ids)
        self.t0 = t0  # the session's clock origin: the sidecar's times are seconds since t0
        self.schedule = schedule
        unknown = [h for h in stop_on if h not in HAZARDS]
        if unknown:
            raise ValueError(f"control.live_stop_on: unknown hazard(s) {unknown} (known: {list(HAZARDS)})")
        self.stop_on = tuple(stop_on)  # the hazards that stop the robot (default: all of HAZARDS)
        lacking = [p for p in hazard_packets(self.stop_on) if p not in self.packet_ids]
        if lacking:  # before anything is sent: the stream asked for could not be checked
            raise ValueError(f"control.live_stop_on: the stop conditions {list(self.stop_on)} are carried by packets "
                             f"{lacking}, which the stream {self.packet_ids} does not include")
        if max_backlog_frames is not None and (learned is None or int(max_backlog_frames) < 1):
            raise ValueError(f"max_backlog_s: a bound of {max_backlog_frames!r} frames needs a learner to count "
                             f"(learned) and at least one frame")
        self.learned = learned  # () -> frames learned so far (the learner's steps; read from this thread)
        self.max_backlog_frames = None if max_backlog_frames is None else int(max_backlog_frames)
        self.max_backlog_seen = 0  # the largest backlog this thread saw (frames read, not yet learned)
        self.duration_s = duration_s
        self.stream_timeout_s = float(stream_timeout_s)
        self.drain_s = float(drain_s)
        self.stop_request: str | None = None  # set by another thread (a plain attribute: safe from a signal handler)
        self.frames = 0  # frames parsed (and queued)
        self.command = (0.0, 0.0)
        self.t_stream = t0  # when the stream was started (duration_s counts from here)
        self.cause: str | None = None
        self.reason = ""
        self.error: BaseException | None = None
        self.problems: list[str] = []
        self.hazard: dict | None = None
        self.stop_decided_at: float | None = None  # when the reason to stop arose
        self.ended_at: float | None = None  # when the drain ended (the last byte was read)
        self.draining = threading.Event()  # set once the stop has been sent and the drain begins

    # -------------------------------------------------------------------------------------------------- thread
    def run(self) -> None:
        try:
            self.link.start_stream(self.packet_ids)
            self.t_stream = time.monotonic()
            self._stream()
        except BaseException as e:  # the port, silence, or a bug: the robot is stopped all the same
            self._decide("error", str(e) if isinstance(e, LinkError) else f"error: {type(e).__name__}: {e}")
            self.error = e
            if not isinstance(e, LinkError):
                log.error("live: the reader failed; stopping the robot", exc_info=e)
        finally:
            try:
                self._stop_robot()
                if not self.problems:
                    self.draining.set()
                    self._drain()
                self._take(b"", time.monotonic(), final=True)
            except BaseException as e:  # never leave the learner waiting
                self.problems.append(f"after the stop: {type(e).__name__}: {e}")
                if self.error is None:
                    self.error = e
            finally:
                self.ended_at = time.monotonic()
                self.draining.set()
                self.frames_out.put(None)

    def _decide(self, cause: str, reason: str) -> None:
        if self.cause is None:
            self.cause, self.reason, self.stop_decided_at = cause, reason, time.monotonic()

    def _stream(self) -> None:
        last_byte = time.monotonic()
        while True:
            if self.stop_request is not None:
                return self._decide("request", self.stop_request)
            now = time.monotonic()
            if self.duration_s is not None and now - self.t_stream >= float(self.duration_s):
                return self._decide("duration", f"duration_s={self.duration_s:g} reached")
            data = self.link.read()
            now = time.monotonic()
            if data:
                last_byte = now
                if self._take(data, now, live=True):
                    return
            else:
                limit = self.stream_timeout_s if self.frames else max(self.stream_timeout_s, 2.0)
                if now - last_byte > limit:
                    raise StreamSilent(f"port {self.link.port}: no data from the robot for {now - last_byte:.1f} s "
                                       f"(stream_timeout_s={self.stream_timeout_s:g}"
                                       f"{'' if self.frames else ', before the first frame'}): the robot went silent "
                                       f"(off, asleep, cable?)")

    def _take(self, data: bytes, now: float, live: bool = False, final: bool = False) -> bool:
        """One read: capture, parse, check, queue, drive.  True when a hazard stopped the robot."""
        if data:
            self.capture.write(data, now - self.t0)
        chunk = self.parser.feed(data, final=final, decode=False)
        if chunk.n_frames == 0:
            return False
        first = self.frames
        self.frames += chunk.n_frames
        chunk.read_at = now  # when the read holding these frames returned (a closed loop's latency starts here)
        try:  # every frame, whatever was last commanded, before the learner (a closed loop's commands) sees it
            stopped = live and self._check(chunk, first, now)
        finally:  # a refused frame too: every frame counted is queued (the learner decodes consecutive chunks)
            self.frames_out.put(chunk)
        if live and not stopped:
            stopped = self._check_backlog(first + chunk.n_frames)
        if live and not stopped and self.schedule is not None:
            k = min(self.frames, len(self.schedule) - 1)
            cmd = tuple(float(v) for v in self.schedule[k])
            if cmd != self.command and self.link.drive_direct(*cmd) is not None:
                self.command = cmd
        return stopped

    def _check(self, chunk: Chunk, first: int, read_at: float) -> bool:
        """Every frame of the read: its layout carries the stop conditions' packets (else :class:`StreamRefused`),
        and its hazard bits; at the first hazard, the safe stop, sent from here."""
        if not self.stop_on:
            return False
        lacking = self.parser.missing(chunk, self.stop_on)
        if lacking:
            row, ids, cols = lacking[0]
            self.hazard = {"frame": first + row, "bits": [], "read_at": read_at}
            raise StreamRefused(f"port {self.link.port}: frame {first + row} carries packets {ids}, without "
                                f"{hazard_packets(cols)} for the stop conditions {cols} (control.live_stop_on): its "
                                f"hazards cannot be checked, so the robot is not driven (asked for the stream "
                                f"{self.packet_ids}; another client or a firmware that lacks them?)")
        bits = self.parser.flags(chunk, self.stop_on)
        if not bits.any():
            return False
        row = int(np.flatnonzero(bits.any(axis=1))[0])
        hit = [c for c, b in zip(self.stop_on, bits[row]) if b]
        self._decide("safety", f"safety stop: {', '.join(hit)} {self._motion()} (frame {first + row})")
        self._stop_robot()
        self.hazard = {"frame": first + row, "bits": hit, "read_at": read_at}
        return True

    def _motion(self) -> str:
        if self.link.driving:
            return "while driving"
        drives = [c for _, c in list(self.link.sent) if c and c[0] == oc.OP.DRIVE_DIRECT]
        return "while standing still (after Drive Direct 0 0)" if drives else "before any drive command"

    def _check_backlog(self, read: int) -> bool:
        """Frames read but not yet learned; beyond the bound, the safe stop (the learner is that far behind)."""
        if self.max_backlog_frames is None:
            return False
        backlog = read - int(self.learned())
        self.max_backlog_seen = max(self.max_backlog_seen, backlog)
        if backlog <= self.max_backlog_frames:
            return False
        self._decide("backlog", f"safety stop: the learner fell {backlog} frames behind the stream (more than "
                                f"max_backlog_s: {self.max_backlog_frames} frames), so its predictions and commands "
                                f"were that late")
        self._stop_robot()
        return True

    def _stop_robot(self) -> None:
        if not self.link.stopped and not self.link.closed:
            self.problems += self.link.safe_stop()

    def _drain(self) -> None:
        """Read until the port has been quiet for ``drain_s`` (at most ``max(2 s, 4 drain_s)``)."""
        deadline = time.monotonic() + max(2.0, 4 * self.drain_s)
        last = time.monotonic()
        while time.monotonic() - last < self.drain_s and time.monotonic() < deadline:
            try:
                data = self.link.read()
            except LinkError as e:
                self.problems.append(str(e))
                return
            if data:
                last = time.monotonic()
                self._take(data, last)
