"""The closed loop live: frames -> :class:`transfer.control.ControlLoop` (learning, the reflex, the behaviour) ->
the wheel command, sent from the learner's thread.  The same interface as :class:`.learner.LiveLearner`, so the
session learns with either.

Per frame k (a row decoded from the stream) the packet the loop sees carries the ``action`` and ``mu`` of the
decision made on frame k-1 (frame 0: ``stop``, mu = 1: the robot is told nothing before the first frame); the loop
learns on the transition k-1 -> k and decides the action of k -> k+1, whose wheel command is sent at once (Drive
Direct, only when it changes; nothing once the safety stop has been sent).  So the action logged for a transition is
the command decided on the frame that began it; the robot applies it when it arrives (``latency_ms``: from the read
that brought frame k to the command written, the work of one learning step and decision).

Every decision is written to ``<capture>.decisions.csv`` (flushed per batch): the frame, the action and mu, who decided
(0 behaviour, 1 reflex), whether the reflex fired, the watched prediction, the latency and whether it was sent.  With
the capture it is the closed-loop log: :func:`transfer.control.replay.replay_capture` replays it offline to the same
predictions and firing decisions.
"""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pandas as pd

from irobot.actions import STOP
from transfer.control.loop import ControlLoop

__all__ = ["ControlLearner", "decisions_path", "DECISION_COLUMNS"]

DECISION_COLUMNS = ("frame", "action", "mu", "by", "fired", "value", "latency_ms", "sent")


def decisions_path(capture: str | Path) -> Path:
    capture = Path(capture)
    return capture.with_name(capture.name + ".decisions.csv")


class ControlLearner:
    """A :class:`ControlLoop` fed frame by frame, sending each decision's wheel command with ``send(left, right)``
    (returns whether it was written)."""

    def __init__(self, loop: ControlLoop, send, period_s: float, decisions: Path | None = None):
        self.loop, self.send, self.period = loop, send, period_s
        self.topology = loop.topology
        self.names = list(loop.names)
        self.predictions: list[np.ndarray] = []
        self.steps = 0
        self.learn_s = 0.0
        self.max_step_s = 0.0
        self.slow_steps = 0
        self.latencies_ms: list[float] = []
        self.firings = 0
        self._next = (STOP, 1.0)  # the action and mu logged in the next frame
        self._command = None
        self._file = None
        if decisions is not None:
            self._file = open(decisions, "w")
            self._file.write(",".join(DECISION_COLUMNS) + "\n")
            self._file.flush()

    def warm_up(self) -> None:
        self.loop.warm_up()

    @property
    def last(self) -> np.ndarray | None:
        return self.predictions[-1] if self.predictions else None

    def learn(self, frames: pd.DataFrame, source: str = "live stream", read_at=None) -> np.ndarray:
        """One closed-loop step per row of ``frames``; ``read_at``: per frame, when the read that brought it returned
        (``time.monotonic()``), for the latency."""
        if len(frames) == 0:
            return np.zeros((0, len(self.names)))
        out = np.empty((len(frames), len(self.names)))
        lines = []
        done = 0
        try:
            for i, row in enumerate(frames.to_dict("records")):
                t0 = time.perf_counter()
                row["action"], row["mu"] = self._next
                d = self.loop.step(row)
                sent = False
                if (d.left, d.right) != self._command:
                    sent = bool(self.send(d.left, d.right))
                    if sent:
                        self._command = (d.left, d.right)
                now = time.monotonic()
                dt = time.perf_counter() - t0
                self.learn_s += dt
                self.max_step_s = max(self.max_step_s, dt)
                if dt > self.period:
                    self.slow_steps += 1
                latency = (now - read_at[i]) * 1e3 if read_at is not None else float("nan")
                if np.isfinite(latency):
                    self.latencies_ms.append(latency)
                self.firings += int(d.fired)
                self._next = (d.action, d.mu)
                out[i] = self.loop.record.Y[self.loop.record.n - 1]
                lines.append(f"{self.steps},{d.action},{d.mu!r},{d.by},{int(d.fired)},{d.value!r},{latency!r},"
                             f"{int(sent)}\n")
                self.steps += 1
                done = i + 1
        finally:
            self.predictions.extend(out[:done])
            if self._file is not None and lines:
                self._file.writelines(lines)
                self._file.flush()
        return out[:done]

    def frame(self) -> pd.DataFrame:
        Y = np.asarray(self.predictions).reshape(-1, len(self.names))
        data = {"step": np.arange(len(Y))}
        data.update({f"pred/{n}": Y[:, j] for j, n in enumerate(self.names)})
        return pd.DataFrame(data)

    def stats(self) -> dict:
        lat = np.asarray(self.latencies_ms)
        return {"firings": self.firings,
                "latency_ms_median": float(np.median(lat)) if lat.size else None,
                "latency_ms_p95": float(np.quantile(lat, 0.95)) if lat.size else None,
                "latency_ms_max": float(lat.max()) if lat.size else None}

    def close(self) -> None:
        if self._file is not None and not self._file.closed:
            self._file.close()
