"""Canonical tabular files: Parquet (see :mod:`irobot.logs.schema`) and canonical CSV.

A canonical CSV has the schema's column names in a header row, comma-separated, booleans as
0/1, floats written with ``repr`` (so they read back exactly), and an optional first line
``# metadata: {json}`` holding the file metadata.
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import pandas as pd

from irobot.logs.schema import FIELDS, STANDARD_METADATA, LogFormatError, conform

__all__ = ["read_csv", "write_csv", "METADATA_PREFIX"]

METADATA_PREFIX = "# metadata:"


def write_csv(df: pd.DataFrame, path: str | Path, metadata: Mapping[str, Any] | None = None) -> Path:
    """Write a canonical CSV (after :func:`conform`), metadata in the first comment line."""
    path = Path(path)
    meta = {k: None for k in STANDARD_METADATA} | dict(metadata or {})
    table = conform(df, robot=meta.get("robot"), source=str(path))
    for c in table.columns:
        if table[c].dtype == bool:
            table[c] = table[c].astype(np.uint8)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as fh:
        fh.write(f"{METADATA_PREFIX} {json.dumps(meta, sort_keys=True, default=str)}\n")
        table.to_csv(fh, index=False, lineterminator="\n")
    return path


def read_csv(path: str | Path) -> tuple[pd.DataFrame, dict[str, Any], int]:
    """Read a canonical CSV: ``(raw table, metadata, number of lines before the first data row)``.

    The table is not yet validated.  Columns of schema fields are read as numbers; a header
    without ``t`` raises :class:`LogFormatError`.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise LogFormatError(f"{path}: cannot read as text ({exc})") from exc
    meta: dict[str, Any] = {}
    skip = 0
    lines = text.split("\n", 2)
    while skip < len(lines) and lines[skip].startswith("#"):
        if lines[skip].startswith(METADATA_PREFIX):
            try:
                meta = json.loads(lines[skip][len(METADATA_PREFIX):])
                if not isinstance(meta, dict):
                    raise ValueError(f"expected a JSON object, got {type(meta).__name__}")
            except ValueError as exc:
                raise LogFormatError(f"{path}: line {skip + 1}: expected '{METADATA_PREFIX} <json>' ({exc})") from exc
        skip += 1
    try:
        table = pd.read_csv(io.StringIO(text), skiprows=skip)
    except (pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        raise LogFormatError(f"{path}: not a canonical CSV ({exc})") from exc
    header = next(csv.reader([text.split("\n", skip + 1)[skip]]), [])    # pandas renames repeats to 'name.1'
    repeated = sorted({name for name in header if header.count(name) > 1})
    if repeated:
        raise LogFormatError(f"{path}: line {skip + 1}: column name(s) {repeated} appear more than once in the header; "
                             f"expected one column per field")
    if "t" not in table.columns:
        raise LogFormatError(f"{path}: line {skip + 1}: expected a header row with column 't' and schema field "
                             f"names (e.g. {list(FIELDS)[:4]}), got {list(table.columns)[:6]}; for other CSV "
                             f"layouts use a mapping from conf/real (--format NAME)")
    meta = {**meta, "source_format": "csv", "source_file": str(path)}
    return table, meta, skip + 1
