"""The search's state after each CMA-ES generation, on disk, so that a killed calibration resumes where it stopped.

A checkpoint (``calib-<key>.ckpt.pkl`` beside the calibration cache, ``<key>`` the calibration's cache key,
:func:`transfer.sim2real.calibration.cache.calibration_key`) holds:

* the CMA-ES object, pickled as the ``cma`` package supports (``CMAEvolutionStrategy`` pickles whole: its mean, step
  size, covariance, evolution paths and counters), with one change: its sampler draws with ``np.random.randn``, a
  method of numpy's global random state, which plain pickling would copy into the file and detach; here that
  reference is written as a name and restored to the global state on loading, so the search's own seeded state
  (saved and restored around each ``ask``) drives the resumed search exactly as the uninterrupted one;
* that seeded random state after the last ``ask``;
* every evaluated candidate (its unit-box point and its full result) in order, and the history;
* the fingerprint of everything the search depends on (:func:`fingerprint`), checked on loading.

It is written after every finished generation (the nominal robot is generation 0), to a temporary file that is then
renamed over the last one (``os.replace``, atomic on POSIX), so a kill at any moment leaves the previous generation's
checkpoint or the new one, never a torn file.  A generation cut short by a kill is evaluated again on resume: its
candidates are the same (the random state is the one before its ``ask``), so is its result.
"""
from __future__ import annotations

import hashlib
import io
import json
import os
import pickle
from pathlib import Path

import numpy as np

__all__ = ["FORMAT", "fingerprint", "save", "load"]

FORMAT = 1  # bump when the checkpoint's content changes meaning
_GLOBAL_RNG = "numpy.random.mtrand._rand"


class _Pickler(pickle.Pickler):
    def persistent_id(self, obj):
        return _GLOBAL_RNG if obj is np.random.mtrand._rand else None


class _Unpickler(pickle.Unpickler):
    def persistent_load(self, pid):
        if pid != _GLOBAL_RNG:
            raise pickle.UnpicklingError(f"unknown persistent id {pid!r}")
        return np.random.mtrand._rand


def fingerprint(blob: dict) -> str:
    """sha256 of a JSON view of what the search depends on (plain values; anything else by ``repr``)."""
    return hashlib.sha256(json.dumps(blob, sort_keys=True, default=repr).encode()).hexdigest()


def save(path: Path | str, state: dict) -> None:
    """Write ``state`` (with its ``fingerprint``) to ``path`` atomically: a temporary file beside it, flushed to
    disk, then renamed over it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    buf = io.BytesIO()
    _Pickler(buf, protocol=pickle.HIGHEST_PROTOCOL).dump({"format": FORMAT, **state})
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "wb") as f:
        f.write(buf.getvalue())
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def load(path: Path | str, expected_fingerprint: str) -> dict | None:
    """The state saved at ``path`` (None when there is none).  A checkpoint of another format or another calibration
    (its fingerprint differs) is an error naming the file, never silently resumed or overwritten."""
    path = Path(path)
    if not path.is_file():
        return None
    with open(path, "rb") as f:
        try:
            state = _Unpickler(f).load()
        except Exception as exc:
            raise ValueError(f"calibration checkpoint {path}: cannot be read ({type(exc).__name__}: {exc}); delete "
                             f"it to start this calibration afresh") from None
    if not isinstance(state, dict) or state.get("format") != FORMAT:
        fmt = state.get("format") if isinstance(state, dict) else "?"
        raise ValueError(f"calibration checkpoint {path}: format {fmt}, this code writes {FORMAT}; delete it to start "
                         f"this calibration afresh")
    if state.get("fingerprint") != expected_fingerprint:
        raise ValueError(f"calibration checkpoint {path}: it belongs to another calibration (its inputs differ from "
                         f"this one's: logs, settings, objective or code); delete it, or give this calibration "
                         f"another checkpoint path")
    return state
