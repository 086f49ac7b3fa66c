"""Feature vectors as the paper builds them (Sherstan & Pilarski, Sec. IV): ``[1 | signal transform | history]``.

* bias: one feature that is always on (index 0);
* signal transform: each listed signal tile coded on its own, and chosen pairs of signals tile coded jointly
  (a 2-D tile coder per pair);
* history (optional): the signal transform of the previous ``history`` steps, each in a block of its own.
  Before the first step of a stream there is no past: the missing history is padded with the first step's transform.

The vector is binary and every step has the same number of active features,
``n_active = 1 + (n_singles + n_pairs) * tilings * (1 + history)``, so ``max(1, ||phi||_0)`` is constant.
All indices are absolute in ``[0, n_features)``.
"""
from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations
from typing import Mapping, Sequence

import numpy as np

from gvf.features.tiles import asymmetric_offsets, tile_indices

__all__ = ["SignalRange", "FeatureSpec", "FeatureStepper", "MissingSignalError"]


class MissingSignalError(ValueError, KeyError):
    """A signal table lacks signals a feature spec reads.  A ValueError (a bad input) that is also a KeyError, for
    callers that catch a missing key; its str() is the message itself, not the repr a bare KeyError shows."""

    def __init__(self, message: str, missing: Sequence[str] = ()):
        super().__init__(message)
        self.missing = list(missing)

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


@dataclass(frozen=True)
class SignalRange:
    """How one signal is tile coded: bounds and tiles per dimension; ``single`` = also coded on its own."""

    name: str
    low: float
    high: float
    tiles: int
    single: bool = True

    def __post_init__(self):
        if not self.high > self.low:
            raise ValueError(f"feature signal '{self.name}': need high > low, got low={self.low}, high={self.high}")
        if self.tiles < 1:
            raise ValueError(f"feature signal '{self.name}': tiles must be >= 1, got {self.tiles}")


class FeatureSpec:
    """Bias, tile-coded signals and pairs, optional history.

    Args:
      signals: the signals to code (their ranges); pairs may only name these.
      pairs: pairs of signal names coded jointly, or ``"all"`` for every pair of ``signals``.
      tilings: tilings of every tile coder.
      history: number of past steps of the transform appended (0 = none).
      pair_tiles: tiles per dimension of the pair coders (default: each signal's own ``tiles``).
    """

    def __init__(self, signals: Sequence[SignalRange], pairs: Sequence[Sequence[str]] | str = (), tilings: int = 1,
                 history: int = 0, pair_tiles: int | None = None):
        self.signals = list(signals)
        names = [s.name for s in self.signals]
        if len(set(names)) != len(names):
            dup = sorted({n for n in names if names.count(n) > 1})
            raise ValueError(f"feature spec: signal listed twice: {dup}")
        if tilings < 1:
            raise ValueError(f"feature spec: tilings must be >= 1, got {tilings}")
        if history < 0:
            raise ValueError(f"feature spec: history must be >= 0, got {history}")
        if isinstance(pairs, str):
            if pairs != "all":
                raise ValueError(f"feature spec: pairs must be a list of [a, b] or 'all', got '{pairs}'")
            pairs = list(combinations(names, 2))
        self.pairs = [tuple(p) for p in pairs]
        for p in self.pairs:
            if len(p) != 2 or p[0] == p[1]:
                raise ValueError(f"feature spec: a pair needs two different signals, got {list(p)}")
            for n in p:
                if n not in names:
                    raise ValueError(f"feature spec: pair {list(p)} names '{n}', which is not among the signals {names}")
        self.tilings = int(tilings)
        self.history = int(history)
        self.pair_tiles = pair_tiles
        self.inputs = names
        col = {n: i for i, n in enumerate(names)}
        self._low = np.array([s.low for s in self.signals], dtype=np.float64)
        self._high = np.array([s.high for s in self.signals], dtype=np.float64)
        tiles = np.array([s.tiles for s in self.signals], dtype=np.int64)

        self._single_cols = np.array([col[s.name] for s in self.signals if s.single], dtype=np.int64)
        self._single_tiles = tiles[self._single_cols][:, None]  # (n_s, 1)
        self._pair_cols = np.array([[col[a], col[b]] for a, b in self.pairs], dtype=np.int64).reshape(-1, 2)
        self._pair_tiles = (np.full_like(self._pair_cols, pair_tiles) if pair_tiles else tiles[self._pair_cols])
        self._off1 = asymmetric_offsets(self.tilings, 1)
        self._off2 = asymmetric_offsets(self.tilings, 2)

        # Block sizes and base offsets inside the transform (which starts after the bias unit).
        sizes_s = self.tilings * (self._single_tiles[:, 0] + 1)
        sizes_p = self.tilings * np.prod(self._pair_tiles + 1, axis=1)
        sizes = np.concatenate([sizes_s, sizes_p]).astype(np.int64)
        base = 1 + np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
        self._base_s = base[: len(sizes_s), None]
        self._base_p = base[len(sizes_s):, None]
        self.n_transform = int(sizes.sum())
        self.n_blocks = len(sizes)
        self.n_transform_active = self.n_blocks * self.tilings
        self.n_features = 1 + self.n_transform * (1 + self.history)
        self.n_active = 1 + self.n_transform_active * (1 + self.history)
        self.clip_counts = {n: 0 for n in names}
        if self.n_blocks == 0:
            raise ValueError("feature spec: no signals to code (need at least one single signal or pair)")

    # -- coding ---------------------------------------------------------------------------------------------------
    def transform(self, values: np.ndarray) -> np.ndarray:
        """Signal transform: (T, n_inputs) values, columns in ``self.inputs`` order -> (T, n_transform_active)."""
        values = np.asarray(values, dtype=np.float64)
        if values.ndim != 2 or values.shape[1] != len(self.inputs):
            raise ValueError(f"feature spec: expected values of shape (T, {len(self.inputs)}), got {values.shape}")
        outside = (values < self._low) | (values > self._high)
        if outside.any():
            for j in np.flatnonzero(outside.any(axis=0)):
                self.clip_counts[self.inputs[j]] += int(np.count_nonzero(outside[:, j]))
        z = (np.clip(values, self._low, self._high) - self._low) / (self._high - self._low)  # in [0, 1]
        parts = []
        if len(self._single_cols):
            u = z[:, self._single_cols, None] * self._single_tiles  # (T, n_s, 1)
            parts.append((tile_indices(u, self._single_tiles, self._off1) + self._base_s).reshape(len(z), -1))
        if len(self._pair_cols):
            u = z[:, self._pair_cols] * self._pair_tiles  # (T, n_p, 2)
            parts.append((tile_indices(u, self._pair_tiles, self._off2) + self._base_p).reshape(len(z), -1))
        return np.concatenate(parts, axis=1)

    def assemble(self, transform: np.ndarray) -> np.ndarray:
        """Full active rows ``[bias | transform_t | transform_{t-1} | ...]`` from a (T, n_transform_active) stream."""
        T = transform.shape[0]
        rows = [np.zeros((T, 1), dtype=np.int64), transform]
        for h in range(1, self.history + 1):
            past = np.concatenate([np.repeat(transform[:1], min(h, T), axis=0), transform[: max(T - h, 0)]], axis=0)
            rows.append(past + h * self.n_transform)
        return np.concatenate(rows, axis=1)

    def encode_table(self, table: Mapping[str, np.ndarray]) -> np.ndarray:
        """Active features of every step of a signal table (column arrays): (T, n_active) int64."""
        return self.assemble(self.transform(self.columns(table)))

    def columns(self, table: Mapping[str, np.ndarray]) -> np.ndarray:
        """Stack this spec's input columns from ``table`` as (T, n_inputs), checking names and NaN."""
        missing = [n for n in self.inputs if n not in table]
        if missing:
            raise MissingSignalError(f"feature spec: signal(s) {missing} not in the signal table (has {sorted(table)})",
                                     missing)
        cols = []
        for n in self.inputs:
            c = np.asarray(table[n], dtype=np.float64)
            bad = np.flatnonzero(~np.isfinite(c))
            if bad.size:
                raise ValueError(f"feature spec: signal '{n}' is not finite at index {int(bad[0])} ({bad.size} such steps)")
            cols.append(c)
        return np.stack(cols, axis=1)

    @classmethod
    def from_description(cls, d: dict) -> "FeatureSpec":
        """Inverse of ``describe()``; checks that the stored sizes match the rebuilt spec."""
        try:
            spec = cls([SignalRange(s["name"], float(s["low"]), float(s["high"]), int(s["tiles"]), bool(s.get("single", True)))
                        for s in d["signals"]], [list(p) for p in d.get("pairs", [])], int(d["tilings"]),
                       int(d.get("history", 0)), d.get("pair_tiles"))
        except (KeyError, TypeError) as e:
            raise ValueError(f"feature spec description: missing or malformed field {e}") from None
        for k in ("n_features", "n_active"):
            if k in d and int(d[k]) != getattr(spec, k):
                raise ValueError(f"feature spec description: {k} = {d[k]} but the spec it describes has {getattr(spec, k)}")
        return spec

    def stepper(self) -> "FeatureStepper":
        """An online encoder that keeps this spec's history buffer."""
        return FeatureStepper(self)

    def describe(self) -> dict:
        """A plain-data description (for configs, artifacts and spec checks)."""
        return {
            "signals": [dict(name=s.name, low=s.low, high=s.high, tiles=s.tiles, single=s.single) for s in self.signals],
            "pairs": [list(p) for p in self.pairs], "tilings": self.tilings, "history": self.history,
            "pair_tiles": self.pair_tiles, "n_features": self.n_features, "n_active": self.n_active,
        }


class FeatureStepper:
    """Online feature rows: ``step(values)`` with (n_inputs,) values -> (n_active,) active indices."""

    def __init__(self, spec: FeatureSpec):
        self.spec = spec
        self._past: list[np.ndarray] = []  # most recent first

    def step(self, values: np.ndarray) -> np.ndarray:
        spec = self.spec
        v = np.asarray(values, dtype=np.float64)[None, :]
        if not np.isfinite(v).all():
            j = int(np.flatnonzero(~np.isfinite(v[0]))[0])
            raise ValueError(f"feature spec: input '{spec.inputs[j]}' is not finite")
        cur = spec.transform(v)[0]
        if not self._past:
            self._past = [cur] * spec.history
        rows = [np.zeros(1, dtype=np.int64), cur]
        rows += [p + (h + 1) * spec.n_transform for h, p in enumerate(self._past)]
        if spec.history:
            self._past = [cur] + self._past[:-1]
        return np.concatenate(rows)
