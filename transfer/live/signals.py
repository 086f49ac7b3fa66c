"""SIGINT and SIGTERM during a live session: raised during the set-up (nothing has been sent to the robot), recorded
from the stream on, so that the stop command and the saving are never interrupted (:class:`SessionSignals`)."""
from __future__ import annotations

import signal

__all__ = ["SessionSignals"]


class SessionSignals:
    """SIGINT / SIGTERM for a session.

    During the set-up (:attr:`raising`; nothing has been sent to the robot) the first one raises --
    ``KeyboardInterrupt`` or ``SystemExit(143)`` -- to abort it (e.g. the training of an adviser); later ones are
    recorded.  From :meth:`stream` on nothing is raised: each signal is recorded with the phase it came in, and the
    session's callback is called (a plain attribute assignment: no I/O, no lock, from the handler).  So the stop
    command and the saving are never interrupted."""

    def __init__(self):
        self.received: list[tuple[str, str]] = []  # (signal name, phase: set-up | stream | clean-up)
        self.raising = True
        self.phase = "set-up"
        self.on_signal = None
        self._old = {}

    def __enter__(self):
        for s in (signal.SIGINT, signal.SIGTERM):
            self._old[s] = signal.signal(s, self._handle)
        return self

    def stream(self, on_signal) -> None:
        """From now on record, never raise; ``on_signal(name)`` returns the phase the signal came in."""
        self.on_signal = on_signal
        self.raising = False
        self.phase = "stream"

    def _handle(self, signum, frame):
        name = signal.Signals(signum).name
        if self.raising:
            self.raising = False
            self.received.append((name, "set-up"))
            if signum == signal.SIGINT:
                raise KeyboardInterrupt
            raise SystemExit(128 + signum)
        phase = self.on_signal(name) if self.on_signal is not None else self.phase
        self.received.append((name, phase))

    @property
    def first(self) -> str | None:
        return self.received[0][0] if self.received else None

    def __exit__(self, *exc):
        for s, h in self._old.items():
            signal.signal(s, h)
