"""One entry point to read any supported log (:func:`load_log`) and one to write (:func:`save_log`).

Reading = decode (format-specific) -> :func:`~irobot.logs.validate.validate` (policy from the
mapping, overridable) -> derived columns -> :func:`~irobot.logs.schema.conform`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping

import numpy as np
import pandas as pd

from irobot.logs import mapped_csv, oi, ros, tabular
from irobot.logs.mapping import CONF_DIR, available_mappings, load_mapping
from irobot.logs.schema import ROBOTS, LogFormatError, conform, read_parquet, write_parquet
from irobot.logs.validate import ValidationReport, validate

__all__ = ["BUILTIN_FORMATS", "EXTENSIONS", "guess_format", "load_log", "save_log"]

BUILTIN_FORMATS = ("parquet", "csv", "oi", "ros1", "ros2")
EXTENSIONS = {".parquet": "parquet", ".pq": "parquet", ".csv": "csv", ".oi": "oi", ".bin": "oi",
              ".bag": "ros1", ".db3": "ros2", ".mcap": "ros2"}


def guess_format(path: str | Path) -> str:
    """Built-in format from the file extension (a directory with ``metadata.yaml`` is a ROS 2 bag)."""
    path = Path(path)
    if path.is_dir():
        if (path / "metadata.yaml").exists():
            return "ros2"
        raise LogFormatError(f"{path}: a directory, but not a ROS 2 bag (no metadata.yaml)")
    fmt = EXTENSIONS.get(path.suffix.lower())
    if fmt is None:
        raise LogFormatError(f"{path}: cannot guess the format from the extension {path.suffix!r}; pass a format "
                             f"({', '.join(BUILTIN_FORMATS)}) or a mapping from {CONF_DIR} "
                             f"({', '.join(available_mappings()) or 'none'})")
    return fmt


@dataclass
class _Decoded:
    table: pd.DataFrame
    metadata: dict[str, Any]
    notes: list[str] = field(default_factory=list)
    counts: dict[str, Any] = field(default_factory=dict)
    row_labels: np.ndarray | None = None
    row_word: str = "row"
    period: float | None = None
    derive: Any = None


def _decode(path: Path, fmt: str, mapping: Mapping[str, Any] | None, robot: str | None) -> _Decoded:
    opts = dict((mapping or {}).get("options") or {})
    if fmt == "parquet":
        table, meta = read_parquet(path, conform_table=False)    # validated by policy below, like any format
        return _Decoded(table, meta)
    if fmt == "csv" and mapping is not None and opts:
        table, meta, lines, notes = mapped_csv.read_mapped_csv(path, mapping)
        notes_out = list(notes)
        return _Decoded(table, meta, notes_out, row_labels=lines, row_word="line",
                        period=meta.get("sample_period_s"),      # options.sample_period_s (no time column)
                        derive=lambda t: mapped_csv.derive_columns(t, opts, notes_out))
    if fmt == "csv":
        table, meta, first_line = tabular.read_csv(path)
        return _Decoded(table, meta, row_labels=np.arange(len(table)) + first_line + 1, row_word="line")
    if fmt == "oi":
        table, meta, counts = oi.read_oi(path, robot=robot, period=float(opts.get("period", oi.STREAM_PERIOD_S)),
                                         sidecar=opts.get("sidecar"))
        notes = [f"Open Interface frames: {counts['frames']} accepted, {counts['bad_checksum']} rejected (bad "
                 f"checksum), {counts['truncated']} truncated, {counts['bytes_outside_frames']} of "
                 f"{counts['bytes']} bytes outside valid frames; time from {meta['oi_time_source']}"]
        return _Decoded(table, meta, notes, counts=counts, period=float(opts.get("period", oi.STREAM_PERIOD_S)))
    if fmt in ("ros", "ros1", "ros2"):
        table, meta, notes = ros.read_bag(path, opts, robot=robot)
        return _Decoded(table, meta, notes)
    raise LogFormatError(f"{path}: unknown format {fmt!r}; expected one of {BUILTIN_FORMATS} or a mapping "
                         f"({', '.join(available_mappings())})")


def load_log(
    path: str | Path,
    format: str | None = None,
    mapping: str | Path | Mapping[str, Any] | None = None,
    *,
    robot: str | None = None,
    required: Iterable[str] | str | None = None,
    policy: Mapping[str, str] | None = None,
    raise_errors: bool = True,
) -> tuple[pd.DataFrame, ValidationReport]:
    """Read a robot log into the schema table; returns ``(table, report)``.

    ``format`` is a built-in format (``parquet``, ``csv``, ``oi``, ``ros1``, ``ros2``), the
    name of a mapping in ``conf/real`` or the path of a mapping ``.yaml`` file anywhere; None
    guesses it from the extension.  ``mapping`` (name, YAML path or dict) supplies importer
    options and validation settings; ``robot``, ``required`` and ``policy`` override the
    mapping's.  ``report.metadata`` (also ``table.attrs["metadata"]``) holds the file metadata.
    Any problem raises :class:`~irobot.logs.schema.LogFormatError` naming the file, the place
    and what was expected -- unless a policy repairs it, in which case the report says what
    changed.
    """
    path = Path(path)
    if format is not None and format not in BUILTIN_FORMATS and format != "ros":
        if mapping is not None:
            raise ValueError(f"give either a mapping name as format ({format!r}) or mapping=, not both")
        mapping = format
        format = None
    spec = load_mapping(mapping) if mapping is not None else None
    fmt = format or (spec["format"] if spec else guess_format(path))
    if fmt == "ros" and not format:
        fmt = "ros1" if path.suffix == ".bag" else "ros2"
    if not path.exists():
        raise LogFormatError(f"{path}: no such file")
    robot = robot or (spec or {}).get("robot")
    checks = dict((spec or {}).get("validation") or {})
    decoded = _decode(path, fmt, spec, robot)
    if len(decoded.table) == 0:
        raise LogFormatError(f"{path}: no data rows (read as {fmt}); expected one row per sensor packet")
    meta = dict(decoded.metadata)
    robot = robot or meta.get("robot")
    if robot not in (None, *ROBOTS):
        raise LogFormatError(f"{path}: robot must be one of {ROBOTS}, got {robot!r}")
    meta["robot"] = robot
    report = ValidationReport(source=str(path), notes=list(decoded.notes), counts=dict(decoded.counts))
    pol = {**(checks.get("policy") or {}), **(policy or {})}
    table, report = validate(
        decoded.table, robot=robot, required=required if required is not None else checks.get("required"),
        policy=pol, period=checks.get("period", decoded.period), gap_periods=checks.get("gap_periods", 4.0),
        stuck_s=checks.get("stuck_s", 5.0), source=str(path), raise_errors=raise_errors,
        row_labels=decoded.row_labels, row_word=decoded.row_word, report=report)
    if len(table) == 0 and raise_errors:
        raise LogFormatError(f"{path}: no rows left after validation ({'; '.join(report.lines())})")
    if decoded.derive is not None:
        table = decoded.derive(table)
        report.notes = list(decoded.notes)
    hint = f" (check the units/scale of mapping {spec['name']!r})" if spec and spec.get("format") == "csv" else ""
    try:
        table = conform(table, robot=robot, source=str(path))
    except LogFormatError as exc:
        raise LogFormatError(f"{exc}{hint}") from None
    report.metadata = meta
    table.attrs["metadata"] = meta
    return table, report


def save_log(table: pd.DataFrame, path: str | Path, format: str | None = None,
             metadata: Mapping[str, Any] | None = None, **options: Any) -> Path:
    """Write a table as ``format`` (guessed from the extension): parquet, csv, oi, ros1 or ros2.

    ``options`` go to the writer (e.g. ``packets=`` for ``oi``, ``driver=`` for bags).
    """
    path = Path(path)
    meta = dict(metadata if metadata is not None else table.attrs.get("metadata", {}))
    fmt = format or (EXTENSIONS.get(path.suffix.lower()) if path.suffix else "ros2")
    if fmt == "parquet":
        return write_parquet(table, path, meta)
    if fmt == "csv":
        return tabular.write_csv(table, path, meta)
    if fmt == "oi":
        return oi.write_oi(table, path, meta, **options)
    if fmt in ("ros1", "ros2"):
        return ros.write_bag(table, path, meta, version=1 if fmt == "ros1" else 2, **options)
    raise LogFormatError(f"{path}: cannot write format {fmt!r}; writable formats: {BUILTIN_FORMATS}")
