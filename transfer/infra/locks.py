"""Inter-process file locks: the simulation and adviser caches and the first access to a sqlite MLflow store are
shared by the parallel jobs of a sweep."""
from __future__ import annotations

import fcntl
from contextlib import contextmanager
from pathlib import Path

__all__ = ["locked", "try_locked"]


@contextmanager
def locked(path):
    """An exclusive lock on ``<path>.lock`` (created beside ``path``), held for the ``with`` block."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path.with_name(path.name + ".lock"), "w") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


@contextmanager
def try_locked(path):
    """The lock of :func:`locked` if no other process holds it: yields True (held for the ``with`` block), else False
    at once (nothing held), so that a job can do other work first instead of waiting."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path.with_name(path.name + ".lock"), "w") as fh:
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            yield False
            return
        try:
            yield True
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)
