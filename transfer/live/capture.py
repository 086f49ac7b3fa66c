"""The raw capture of a live session: every byte received, as received, and when.

``<out>`` holds the bytes read from the port (frames, and any garbage the line delivered: the offline parser rejects
and counts it as the live one did).  ``<out>.times.csv`` is the sidecar :func:`irobot.logs.oi.read_oi` reads: a
``# metadata: {json}`` line, the header ``byte_offset,t`` and one line per read -- at host time ``t`` (seconds since
the session started, ``repr`` of a float) the bytes from ``byte_offset`` on had arrived.  Both files are flushed
after every read, so whatever ends the session (a crash included) leaves the bytes received so far on disk.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Mapping

from irobot.logs.oi import sidecar_path

__all__ = ["CaptureWriter"]


class CaptureWriter:
    def __init__(self, path: str | Path, metadata: Mapping[str, Any] | None = None):
        self.path = Path(path)
        self.sidecar = sidecar_path(self.path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._data = open(self.path, "wb")
        self._times = open(self.sidecar, "w")
        self._times.write(f"# metadata: {json.dumps(dict(metadata or {}), sort_keys=True, default=str)}\n")
        self._times.write("byte_offset,t\n")
        self._times.flush()
        self.bytes = 0
        self.reads = 0

    def write(self, data: bytes, t: float) -> None:
        if not data:
            return
        self._data.write(data)
        self._data.flush()
        self._times.write(f"{self.bytes},{float(t)!r}\n")
        self._times.flush()
        self.bytes += len(data)
        self.reads += 1

    def close(self) -> None:
        for fh in (self._data, self._times):
            if not fh.closed:
                fh.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
