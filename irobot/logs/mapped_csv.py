"""CSV / text logs read through a column mapping (``format: csv`` in ``conf/real/*.yaml``).

The mapping's ``options`` say how the file is laid out and how its columns become schema fields:

``delimiter`` (default ``","``; null = any run of whitespace), ``skip_initial_space`` (default
true), ``line_terminator`` (default ``"\\n"``; whitespace around each record is stripped, so
``";"`` reads lines ending ``;\\n`` or ``;\\r\\n``), ``comment`` (records starting with it are
skipped), ``header`` (first record names the columns), ``skip_rows``;

``columns``: a list naming the fields by position (null skips a position), or a dict
``target: position`` / ``target: header name``.  Targets that are schema fields become those
fields; other targets are kept as extra columns;

``sample_period_s``: for a file with no time column -- ``t`` is then ``row index x period``
(``sample_period_s: 0.015`` gives t = 0, 0.015, 0.030, ... s), the validation period defaults to
it, and the load report says "time from the stated sample period 15 ms (no time column)".  Give
either a ``t`` column or ``sample_period_s``, not both;

``units`` (``column: unit`` of the source, converted to the field's unit, e.g. ``m/s`` ->
``mm/s``, ``ms`` -> ``s``, ``rad`` -> ``deg``), ``scale`` (``column: factor``, applied after
units), ``time_origin`` (``first``: subtract the first time);

``bit_fields``: ``source column: {encoding: binary|integer, width: 8, bits: {bit: field}}`` -- a
byte written as binary digits, most significant first (``00000101`` = bits 0 and 2), or as an
integer, split into boolean fields; the source column is consumed;

``wrap``: ``column: bits`` -- a wrapping counter (16-bit encoder counts) unwrapped to int64;

``wheel_speeds_from_encoders``: ``{mm_per_count: 0.4446, half_window: 1}`` -- derives
``left_wheel_speed``/``right_wheel_speed`` (mm/s) from the unwrapped encoder counts.

Text that does not fit the mapping (wrong field count, a non-number, a bad binary string) raises
:class:`LogFormatError` naming the file, the line and the column; empty fields become NaN and are
left to the validation policy.
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import pandas as pd

from irobot.logs.derive import MM_PER_COUNT, unwrap_counter, wheel_speed_from_counts
from irobot.logs.schema import FIELDS, LogFormatError

__all__ = ["UNIT_FACTORS", "read_mapped_csv", "derive_columns"]

#: (source unit, schema unit) -> factor.
UNIT_FACTORS: dict[tuple[str, str], float] = {
    ("s", "s"): 1.0, ("ms", "s"): 1e-3, ("us", "s"): 1e-6, ("ns", "s"): 1e-9,
    ("mm/s", "mm/s"): 1.0, ("cm/s", "mm/s"): 10.0, ("m/s", "mm/s"): 1000.0,
    ("mm", "mm"): 1.0, ("cm", "mm"): 10.0, ("m", "mm"): 1000.0,
    ("deg", "deg"): 1.0, ("rad", "deg"): float(180.0 / np.pi),
    ("count", "count"): 1.0,
}
_OPTION_KEYS = {"delimiter", "skip_initial_space", "line_terminator", "comment", "header", "skip_rows", "columns",
                "units", "scale", "time_origin", "bit_fields", "wrap", "wheel_speeds_from_encoders",
                "sample_period_s"}


def _sample_period(opts: Mapping[str, Any], source: str) -> float | None:
    """``options.sample_period_s`` as a positive float in seconds (None when absent)."""
    value = opts.get("sample_period_s")
    if value is None:
        return None
    try:
        period = float(value)
    except (TypeError, ValueError):
        period = float("nan")
    if isinstance(value, bool) or not np.isfinite(period) or period <= 0:
        raise LogFormatError(f"{source}: options.sample_period_s: expected a positive number of seconds "
                             f"(e.g. 0.015), got {value!r}")
    return period


def _records(text: str, terminator: str, comment: str | None, skip_rows: int,
             where: str) -> tuple[list[str], list[int]]:
    """Split text into stripped records and the 1-based line number each starts on."""
    records, lines = [], []
    line = 1
    newlines_in_terminator = terminator.count("\n")
    for piece in text.split(terminator):
        stripped = piece.strip()
        lead = len(piece) - len(piece.lstrip())
        if stripped and not (comment and stripped.startswith(comment)):
            first = line + piece.count("\n", 0, lead)
            if "\n" in stripped or "\r" in stripped:
                raise LogFormatError(f"{where}: line {first}: expected each record to end with {terminator!r} "
                                     f"before the line break")
            records.append(stripped)
            lines.append(first)
        line += piece.count("\n") + newlines_in_terminator
    return records[skip_rows:], lines[skip_rows:]


def _split(records: list[str], delimiter: str | None, skip_space: bool) -> list[list[str]]:
    if delimiter is None:
        return [r.split() for r in records]
    if len(delimiter) == 1:
        return list(csv.reader(records, delimiter=delimiter, skipinitialspace=skip_space))
    return [[f.strip() if skip_space else f for f in r.split(delimiter)] for r in records]


def _select_columns(spec, header: list[str] | None, width: int, where: str) -> dict[str, int]:
    """target name -> position in the record."""
    if isinstance(spec, (list, tuple)):
        if len(spec) != width:
            raise LogFormatError(f"{where}: the mapping names {len(spec)} columns, the records have {width} fields")
        return {name: i for i, name in enumerate(spec) if name is not None}
    if isinstance(spec, Mapping):
        out = {}
        for target, source in spec.items():
            if isinstance(source, int):
                if not 0 <= source < width:
                    raise LogFormatError(f"{where}: column {target!r} at position {source}, records have {width} fields")
                out[target] = source
            else:
                if header is None or source not in header:
                    raise LogFormatError(f"{where}: column {target!r} maps to header name {source!r}, which the "
                                         f"header {header} does not have")
                out[target] = header.index(source)
        return out
    if spec is None and header is not None:
        return {name: i for i, name in enumerate(header)}
    raise LogFormatError(f"{where}: options.columns must be a list or a dict (or header: true)")


def _numbers(values: pd.Series, name: str, lines: np.ndarray, where: str) -> np.ndarray:
    empty = values.str.len() == 0
    num = pd.to_numeric(values.where(~empty), errors="coerce")
    bad = num.isna() & ~empty
    if bad.any():
        i = int(np.flatnonzero(bad.to_numpy())[0])
        raise LogFormatError(f"{where}: line {lines[i]}, column {name!r}: expected a number, got {values.iloc[i]!r} "
                             f"({int(bad.sum())} such value(s)); does the mapping fit this file?")
    return num.to_numpy(dtype=float)


def _bits(values: pd.Series, source: str, spec: Mapping[str, Any], lines: np.ndarray, where: str) -> dict[str, np.ndarray]:
    encoding = spec.get("encoding", "binary")
    width = int(spec.get("width", 8))
    bits = {int(b): name for b, name in (spec.get("bits") or {}).items()}
    if not bits or max(bits) >= width:
        raise LogFormatError(f"{where}: bit_fields.{source}: expected bits 0..{width - 1} mapped to field names")
    if encoding == "binary":
        ok = values.str.fullmatch(f"[01]{{{width}}}").fillna(False).to_numpy()
        if not ok.all():
            i = int(np.flatnonzero(~ok)[0])
            raise LogFormatError(f"{where}: line {lines[i]}, column {source!r}: expected {width} binary digits "
                                 f"(most significant first), got {values.iloc[i]!r}")
        digits = np.frombuffer("".join(values).encode("ascii"), dtype=np.uint8).reshape(-1, width) - ord("0")
        return {name: digits[:, width - 1 - b].astype(bool) for b, name in bits.items()}
    if encoding == "integer":
        num = _numbers(values, source, lines, where)
        bad = ~np.isfinite(num) | (num < 0) | (num >= 2 ** width) | (num != np.round(num))
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise LogFormatError(f"{where}: line {lines[i]}, column {source!r}: expected an integer 0..{2 ** width - 1}, "
                                 f"got {values.iloc[i]!r}")
        ints = num.astype(np.int64)
        return {name: ((ints >> b) & 1).astype(bool) for b, name in bits.items()}
    raise LogFormatError(f"{where}: bit_fields.{source}.encoding must be 'binary' or 'integer', got {encoding!r}")


def read_mapped_csv(path: str | Path, mapping: Mapping[str, Any]) -> tuple[pd.DataFrame, dict[str, Any], np.ndarray, list[str]]:
    """Read a text log through ``mapping``: ``(raw table, metadata, line number per row, notes)``.

    The table is not yet validated; ``notes`` say what the mapping did (unwrapped counters,
    consumed bit-field columns, unit conversions).
    """
    path = Path(path)
    opts = dict(mapping.get("options") or {})
    name = mapping.get("name", "<mapping>")
    where = f"{path} (mapping {name!r})"
    unknown = sorted(set(opts) - _OPTION_KEYS)
    if unknown:
        raise LogFormatError(f"{mapping.get('_source', name)}: unknown csv option(s) {unknown}; expected {sorted(_OPTION_KEYS)}")
    period = _sample_period(opts, str(mapping.get("_source", name)))
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise LogFormatError(f"{path}: cannot read as text ({exc})") from exc
    records, lines = _records(text, opts.get("line_terminator", "\n"), opts.get("comment", "#"),
                              int(opts.get("skip_rows", 0)), where)
    rows = _split(records, opts.get("delimiter", ","), bool(opts.get("skip_initial_space", True)))
    header = None
    if opts.get("header", False):
        if not rows:
            raise LogFormatError(f"{where}: expected a header row, the file is empty")
        header, rows, lines = rows[0], rows[1:], lines[1:]
    if not rows:
        raise LogFormatError(f"{where}: no data records (delimiter {opts.get('delimiter', ',')!r}, "
                             f"line terminator {opts.get('line_terminator', chr(10))!r})")
    lines_arr = np.asarray(lines)
    widths = np.fromiter((len(r) for r in rows), dtype=np.int64, count=len(rows))
    width = len(header) if header is not None else int(widths[0])
    if (widths != width).any():
        i = int(np.flatnonzero(widths != width)[0])
        raise LogFormatError(f"{where}: line {lines_arr[i]}: expected {width} fields, got {widths[i]} "
                             f"({records[i + (1 if header is not None else 0)][:80]!r})")
    positions = _select_columns(opts.get("columns"), header, width, where)
    if period is not None and "t" in positions:
        raise LogFormatError(f"{where}: the mapping maps a 't' column and also states options.sample_period_s; "
                             f"give one of them (sample_period_s is for files with no time column)")
    if period is None and "t" not in positions:
        raise LogFormatError(f"{where}: the mapping has no 't' column; columns: {list(positions)} (map the time "
                             f"column to 't', or state options.sample_period_s if the file has none)")
    raw = pd.DataFrame(rows, dtype="string").fillna("")
    notes: list[str] = []
    table: dict[str, np.ndarray] = {}
    if period is not None:
        table["t"] = np.arange(len(rows)) * period
        notes.append(f"time from the stated sample period {period * 1000:g} ms (no time column)")
    bit_specs = opts.get("bit_fields") or {}
    for target, pos in positions.items():
        values = raw[pos]
        if target in bit_specs:
            table.update(_bits(values, target, bit_specs[target], lines_arr, where))
            notes.append(f"bit field {target!r} split into {list((bit_specs[target].get('bits') or {}).values())}")
        elif target in FIELDS:
            table[target] = _numbers(values, target, lines_arr, where)
        else:
            num = pd.to_numeric(values, errors="coerce")
            table[target] = num.to_numpy(dtype=float) if num.notna().all() else values.to_numpy(dtype=object)
            notes.append(f"extra column {target!r} kept")
    missing_bits = sorted(set(bit_specs) - set(positions))
    if missing_bits:
        raise LogFormatError(f"{where}: bit_fields {missing_bits} are not among the mapped columns {list(positions)}")
    _apply_units(table, opts, where, notes)
    for column, bits in (opts.get("wrap") or {}).items():
        if column not in table:
            raise LogFormatError(f"{where}: wrap: column {column!r} is not mapped")
        v = table[column]
        ok = np.isfinite(v)
        out = np.full(len(v), np.nan)
        out[ok] = unwrap_counter(np.rint(v[ok]).astype(np.int64), int(bits))
        table[column] = out
        notes.append(f"{column!r}: {bits}-bit counter unwrapped ({int((np.abs(np.diff(v[ok])) >= 2 ** (int(bits) - 1)).sum())} wrap(s))")
    if opts.get("time_origin") == "first":
        table["t"] = table["t"] - table["t"][np.isfinite(table["t"])][0]
        notes.append("time shifted to start at 0")
    meta = {"robot": mapping.get("robot"), "source_format": f"csv mapping {name}", "source_file": str(path),
            "mapping": name, "notes": mapping.get("description")}
    if period is not None:
        meta["time_source"] = f"stated sample period {period:g} s (no time column)"
        meta["sample_period_s"] = period
    return pd.DataFrame(table), meta, lines_arr, notes


def _apply_units(table: dict[str, np.ndarray], opts: Mapping[str, Any], where: str, notes: list[str]) -> None:
    for column, unit in (opts.get("units") or {}).items():
        if column not in table:
            raise LogFormatError(f"{where}: units: column {column!r} is not mapped")
        target = FIELDS[column].unit if column in FIELDS else unit
        factor = UNIT_FACTORS.get((unit, target))
        if factor is None:
            raise LogFormatError(f"{where}: units: cannot convert column {column!r} from {unit!r} to the schema's "
                                 f"{target!r}; known conversions: {sorted(UNIT_FACTORS)}")
        if factor != 1.0:
            table[column] = table[column] * factor
            notes.append(f"{column!r}: {unit} -> {target} (x{factor:g})")
    for column, factor in (opts.get("scale") or {}).items():
        if column not in table:
            raise LogFormatError(f"{where}: scale: column {column!r} is not mapped")
        table[column] = table[column] * float(factor)
        notes.append(f"{column!r}: scaled by {factor:g}")
    for column, v in table.items():
        f = FIELDS.get(column)
        if f is not None and (f.is_integer or f.is_bool) and v.dtype.kind == "f":
            near = np.isclose(v, np.rint(v), rtol=0, atol=1e-6)
            table[column] = np.where(near, np.rint(v), v)


def derive_columns(table: pd.DataFrame, opts: Mapping[str, Any], notes: list[str]) -> pd.DataFrame:
    """Columns computed after validation (they need clean, increasing time)."""
    spec = opts.get("wheel_speeds_from_encoders")
    if spec is None:
        return table
    spec = dict(spec or {})
    for side in ("left", "right"):
        counts = f"{side}_encoder_counts"
        if counts not in table:
            raise LogFormatError(f"wheel_speeds_from_encoders needs column {counts!r}")
        table[f"{side}_wheel_speed"] = wheel_speed_from_counts(
            table["t"].to_numpy(float), table[counts].to_numpy(float),
            float(spec.get("mm_per_count", MM_PER_COUNT)), int(spec.get("half_window", 1)))
    notes.append(f"left/right_wheel_speed derived from encoder counts ({spec.get('mm_per_count', MM_PER_COUNT):g} "
                 f"mm/count, half window {spec.get('half_window', 1)} samples)")
    return table
