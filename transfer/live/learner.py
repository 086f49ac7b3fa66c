"""Frames -> predictions: the experiment's learning table, one topology step per frame.

The frames of a chunk (log-table rows decoded by the parser) go through the same ``question_table`` as an offline
run (feature signals as they are, question cumulants ``target / scale`` or thresholded), then through
:meth:`gvf.topology.Topology.online`, one step per frame in arrival order.  Every step is timed: a step slower
than the stream period is counted (and reported by the session); nothing is skipped to catch up -- frames wait in the
session's queue (the safety checks do not wait for learning: :mod:`.reader`).  If a step fails, the predictions of
the steps before it are kept, so :attr:`LiveLearner.predictions` always holds one row per step counted.
"""
from __future__ import annotations

import copy
import time

import numpy as np
import pandas as pd
from omegaconf import OmegaConf

from transfer.sim2real import question_table

__all__ = ["LiveLearner"]


class LiveLearner:
    def __init__(self, topology, hordes, questions, features, period_s: float):
        self.topology = topology
        self.online = topology.online(hordes)
        self.names = list(topology.names)
        self.signals = topology.used_signals()
        # plain dataclasses, not OmegaConf nodes: question_table reads them for every chunk (~20x faster)
        self.questions = OmegaConf.to_object(questions) if OmegaConf.is_config(questions) else questions
        self.features = OmegaConf.to_object(features) if OmegaConf.is_config(features) else features
        self.period = period_s
        self.predictions: list[np.ndarray] = []
        self.steps = 0
        self.learn_s = 0.0
        self.max_step_s = 0.0
        self.slow_steps = 0  # steps longer than the stream period
        self.last_table: dict = {}

    def warm_up(self) -> None:
        """Run two steps on a copy of the learners, so that the first frames do not wait for the kernels' compilation
        (numba compiles on first use; that took ~0.5 s here)."""
        online = self.topology.online(copy.deepcopy(self.online.hordes))
        zeros = {n: 0.0 for n in self.signals}
        online.step(zeros)
        online.step(zeros)

    @property
    def last(self) -> np.ndarray | None:
        return self.predictions[-1] if self.predictions else None

    def learn(self, frames: pd.DataFrame, source: str = "live stream") -> np.ndarray:
        """One step per row of ``frames``; returns the predictions (rows x GVFs)."""
        if len(frames) == 0:
            return np.zeros((0, len(self.names)))
        table, _ = question_table(frames, self.questions, self.features, source)
        self.last_table = table  # the chunk's learning table (a bank that grows reads its cumulants)
        cols = [np.asarray(table[n], dtype=np.float64).tolist() for n in self.signals]
        out = np.empty((len(frames), len(self.names)))
        done = 0
        try:
            for i, row in enumerate(zip(*cols)):
                t0 = time.perf_counter()
                y = self.online.step(dict(zip(self.signals, row)))
                dt = time.perf_counter() - t0
                if not np.isfinite(y).all():
                    j = int(np.flatnonzero(~np.isfinite(y))[0])
                    raise FloatingPointError(f"live step {self.steps}: GVF '{self.names[j]}' predicts {y[j]} "
                                             f"(non-finite); lower learner.alpha")
                self.learn_s += dt
                self.max_step_s = max(self.max_step_s, dt)
                if dt > self.period:
                    self.slow_steps += 1
                out[i] = y
                self.steps += 1
                done = i + 1
        finally:  # also when a step raised: the rows learned before it are kept (steps counts them)
            self.predictions.extend(out[:done])
        return out

    def frame(self) -> pd.DataFrame:
        """Every step's predictions, ``pred/<gvf>`` columns (as ``predictions.parquet`` of an offline run)."""
        Y = np.asarray(self.predictions).reshape(-1, len(self.names))
        data = {"step": np.arange(len(Y))}
        data.update({f"pred/{n}": Y[:, j] for j, n in enumerate(self.names)})
        return pd.DataFrame(data)
