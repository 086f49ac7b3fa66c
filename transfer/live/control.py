"""The closed loop live: frames -> :class:`transfer.control.ControlLoop` (learning, the reflex, the behaviour) ->
the wheel command, sent from the learner's thread.  The same interface as :class:`.learner.LiveLearner`, so the
session learns with either.

Per frame k (a row decoded from the stream) the loop learns on the transition k-1 -> k and decides the action of
k -> k+1, whose wheel command is written at once (Drive Direct, only when it changes; nothing once the safety stop
has been sent).  The action and mu that frame k's row carries -- what the GVFs learn from, and what the capture's
decisions log -- are those of the command **the robot was sent** for the transition k-1 -> k, not those decided:

* the decision on frame k-1 is *in time* when its command reached the port before frame k was read (written then,
  or already the command in effect when it was decided): then the row carries the decided action and its mu;
* it is *late* when frame k had already been read by then (the learner lags): the robot spent the transition on the
  command in effect at frame k's read, the last one written before it, so the row carries that action with mu = 1
  (it was fixed by the history before the decision was made: the decision could not change it);
* once the safety stop was written (before frame k's read) the robot was told Drive Direct 0 0: the row carries
  ``stop`` with mu = 1 (a decision made after the stop could not change it), unless the decision was a ``stop``
  that reached the port before the safety stop did.

Frame 0 carries ``stop``, mu = 1: the robot is told nothing before the first frame.  ``latency_ms`` is the time from
the read that brought frame k to the decision's command written (the work of one learning step and decision).

Every decision is written to ``<capture>.decisions.csv`` (flushed per batch), one line per frame k, with numbers
only: the frame; ``action`` and ``mu`` of the transition k -> k+1 as sent (above); ``sent`` (1: that is the
decision; 0: it was not sent, late or after the stop -- the flag); ``late``; the decision (``decided_action``,
``decided_mu``, who decided: ``by`` 0 behaviour, 1 reflex, whether the reflex ``fired``, the watched prediction
``value``); ``latency_ms``; ``wrote`` (a Drive Direct was written for it).  With the capture it is the closed-loop
log: :func:`transfer.control.replay.replay_capture` replays it offline to the same predictions and firing decisions.
"""
from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pandas as pd

from irobot.actions import STOP
from transfer.control.loop import ControlLoop

__all__ = ["ControlLearner", "decisions_path", "DECISION_COLUMNS", "taken_action"]

DECISION_COLUMNS = ("frame", "action", "mu", "sent", "late", "decided_action", "decided_mu", "by", "fired", "value",
                    "latency_ms", "wrote")


def decisions_path(capture: str | Path) -> Path:
    capture = Path(capture)
    return capture.with_name(capture.name + ".decisions.csv")


def taken_action(decided: int, mu: float, reached_at: float, next_read_at: float, writes: list,
                 stop_written_at: float | None) -> tuple[int, float, bool, bool]:
    """The action and mu the robot was sent for a transition, given the decision made for it (see the module
    docstring): ``(action, mu, sent, late)``.

    ``reached_at``: when the decision's command reached the port (written, or found already in effect);
    ``next_read_at``: when the frame that ends the transition was read; ``writes``: ``[(written at, action)]`` of
    every Drive Direct written so far, in order; ``stop_written_at``: when the safety stop's Drive Direct 0 0 was
    written (None: not yet)."""
    late = not reached_at < next_read_at
    if stop_written_at is not None and stop_written_at < next_read_at:  # the robot was told Drive Direct 0 0
        if decided == STOP and reached_at < stop_written_at:  # ... by this decision first
            return STOP, mu, True, False
        return STOP, 1.0, False, late  # a decision after the stop changes nothing: forced
    if not late:
        return decided, mu, True, False
    before = [a for t, a in writes if t < next_read_at]
    return (before[-1] if before else STOP), 1.0, False, True


class ControlLearner:
    """A :class:`ControlLoop` fed frame by frame, sending each decision's wheel command over ``link`` (a
    :class:`transfer.live.link.RobotLink`: ``drive_direct(left, right)`` returns when it was written or None,
    ``stop_written_at``)."""

    def __init__(self, loop: ControlLoop, link, period_s: float, decisions: Path | None = None,
                 clock=time.monotonic):
        self.loop, self.link, self.period, self.clock = loop, link, period_s, clock
        self.topology = loop.topology
        self.names = list(loop.names)
        self.predictions: list[np.ndarray] = []
        self.steps = 0
        self.learn_s = 0.0
        self.max_step_s = 0.0
        self.slow_steps = 0
        self.latencies_ms: list[float] = []
        self.firings = 0
        self.firings_in_contact = 0  # firings made with a bumper already closed
        self.bumps = 0  # bump onsets (a bumper closes after a frame with none; frame 0 if closed)
        self.not_sent = 0  # decisions whose command was not what the robot did (late, or after the stop)
        self.late = 0
        self._bumped = False
        self._pending = None  # the last decision, until the next frame's read time says what was sent for it
        self._writes: list[tuple[float, int]] = []  # (written at, action) of every Drive Direct written
        self._command = None  # the last wheel command written
        self._file = None
        self._lines: list[str] = []
        if decisions is not None:
            self._file = open(decisions, "w")
            self._file.write(",".join(DECISION_COLUMNS) + "\n")
            self._file.flush()

    def warm_up(self) -> None:
        self.loop.warm_up()

    @property
    def last(self) -> np.ndarray | None:
        return self.predictions[-1] if self.predictions else None

    def _resolve(self, next_read_at: float) -> tuple[int, float]:
        """What was sent for the pending decision's transition (ended by a frame read at ``next_read_at``); its
        decisions line."""
        p = self._pending
        self._pending = None
        d = p["decision"]
        action, mu, sent, late = taken_action(d.action, d.mu, p["reached_at"], next_read_at, self._writes,
                                              self.link.stop_written_at)
        self.not_sent += int(not sent)
        self.late += int(late)
        self._lines.append(f"{p['frame']},{int(action)},{float(mu)!r},{int(sent)},{int(late)},{int(d.action)},"
                           f"{float(d.mu)!r},{int(d.by)},{int(d.fired)},{float(d.value)!r},"
                           f"{float(p['latency_ms'])!r},{int(p['wrote'])}\n")
        return action, mu

    def learn(self, frames: pd.DataFrame, source: str = "live stream", read_at=None) -> np.ndarray:
        """One closed-loop step per row of ``frames``; ``read_at``: per frame, when the read that brought it returned
        (``time.monotonic()``; None: every decision counts as in time)."""
        if len(frames) == 0:
            return np.zeros((0, len(self.names)))
        out = np.empty((len(frames), len(self.names)))
        done = 0
        try:
            for i, row in enumerate(frames.to_dict("records")):
                t0 = time.perf_counter()
                read = float(read_at[i]) if read_at is not None else math.inf
                row["action"], row["mu"] = self._resolve(read) if self._pending is not None else (STOP, 1.0)
                d = self.loop.step(row)
                wrote = False
                if (d.left, d.right) != self._command:
                    written = self.link.drive_direct(d.left, d.right)
                    if written is not None:
                        wrote, self._command = True, (d.left, d.right)
                        self._writes.append((float(written), int(d.action)))
                now = self.clock()
                if wrote:
                    reached = self._writes[-1][0]
                elif (d.left, d.right) == self._command:
                    reached = now  # already the command in effect: known to be so from now on
                else:
                    reached = math.inf  # refused (the link has stopped): it never reaches the robot
                dt = time.perf_counter() - t0
                self.learn_s += dt
                self.max_step_s = max(self.max_step_s, dt)
                if dt > self.period:
                    self.slow_steps += 1
                latency = (now - read) * 1e3 if read_at is not None else float("nan")
                if math.isfinite(latency):
                    self.latencies_ms.append(latency)
                bump = bool(row.get("bump_left", 0)) or bool(row.get("bump_right", 0))
                self.bumps += int(bump and not self._bumped)
                self._bumped = bump
                self.firings += int(d.fired)
                self.firings_in_contact += int(d.fired and bump)
                self._pending = {"frame": self.steps, "decision": d, "reached_at": reached,
                                 "latency_ms": latency, "wrote": wrote}
                out[i] = self.loop.record.Y[self.loop.record.n - 1]
                self.steps += 1
                done = i + 1
        finally:
            self.predictions.extend(out[:done])
            self._flush()
        return out[:done]

    def _flush(self) -> None:
        if self._file is not None and self._lines:
            self._file.writelines(self._lines)
            self._file.flush()
        self._lines = []

    def frame(self) -> pd.DataFrame:
        Y = np.asarray(self.predictions).reshape(-1, len(self.names))
        data = {"step": np.arange(len(Y))}
        data.update({f"pred/{n}": Y[:, j] for j, n in enumerate(self.names)})
        return pd.DataFrame(data)

    def stats(self) -> dict:
        """What the closed loop did: the reflex's firings (in contact apart), the bumps (onsets) and their rate over
        the frames learned, the decisions not sent, and the frame-to-command latency."""
        lat = np.asarray(self.latencies_ms)
        minutes = self.steps * self.period / 60.0
        return {"firings": self.firings, "firings_in_contact": self.firings_in_contact, "bumps": self.bumps,
                "bumps_per_min": self.bumps / minutes if minutes > 0 else None,
                "firings_per_min": self.firings / minutes if minutes > 0 else None,
                "decisions_not_sent": self.not_sent, "decisions_late": self.late,
                "latency_ms_median": float(np.median(lat)) if lat.size else None,
                "latency_ms_p95": float(np.quantile(lat, 0.95)) if lat.size else None,
                "latency_ms_max": float(lat.max()) if lat.size else None}

    def close(self) -> None:
        """The last decision's line (no frame followed it: after the session's stop, its command was not sent
        unless the stop had not been written), then close the file."""
        if self._pending is not None:
            self._resolve(math.inf)
        self._flush()
        if self._file is not None and not self._file.closed:
            self._file.close()
