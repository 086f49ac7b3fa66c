"""Recorded robot logs as inputs of the pipeline: read a log as the experiment's ``real`` mapping describes it (or as
what it is, for self-describing formats), and pick a pool's logs without the scored one -- by content, not by name.

An adviser trained on recorded logs (``adviser.source=logs``) is transfer from last week's robot to today's; trained
on the other real logs of a pool, never the scored one, it is the real-to-real ceiling the simulator's advisers can
be measured against."""
from __future__ import annotations

import logging
from pathlib import Path
from typing import Optional, Sequence

from irobot.logs import load_log
from irobot.logs.loader import EXTENSIONS
from irobot.provenance import content_hash

log = logging.getLogger(__name__)

__all__ = ["read_real_log", "without"]


def read_real_log(path: Path, node: Optional[dict], max_s: Optional[float] = None):
    """``(table, report)`` of the log at ``path``, read through the ``real`` config ``node`` (a CSV mapping with
    ``options``, or ``{"format": ...}``); an OI capture, a bag or a Parquet file is read as what it is whatever CSV
    mapping the node names.  ``max_s``: keep the first seconds only."""

    path = Path(path)
    node = dict(node or {})
    mapping = node if "options" in node else None
    binary = EXTENSIONS.get(path.suffix.lower())
    if mapping is not None and binary not in (None, "csv"):
        log.info("%s is a %s file: read as %s, not with the CSV mapping '%s'", path.name, binary, binary,
                 node.get("name", "?"))
        mapping, node = None, {"format": binary}
    table, report = load_log(path, format=None if mapping else node.get("format"), mapping=mapping)
    if max_s is not None:
        t = table["t"].to_numpy(dtype=float)
        table = table[t - t[0] <= float(max_s)].reset_index(drop=True)
    return table, report


def without(pool: Sequence[Path], exclude: Sequence[Path]) -> list[Path]:
    """The logs of ``pool`` whose content (sha256) is none of ``exclude``'s: a copy of the scored log under another
    name is left out too."""
    gone = {content_hash(p) for p in exclude if Path(p).exists()}
    return [Path(p) for p in pool if content_hash(p) not in gone]
