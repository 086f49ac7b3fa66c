"""The one robot-log table: field definitions, conformance check and Parquet storage.

A robot log is a :class:`pandas.DataFrame` with one row per sensor packet (one Open Interface
stream frame, one ROS message group, one CSV line).  Column ``t`` is time in seconds, strictly
increasing; every other known column is an iRobot Open Interface (OI) sensor field stored under
the name given in :data:`FIELDS`.  Columns not in :data:`FIELDS` are *extra*: they are kept
as they are and reported by :func:`extra_columns`, never dropped.

Facts used here (iRobot Create Open Interface manual; Create 2 / Roomba 600 OI manual):

* packet 7 is one byte, bits 0..4 = bump right, bump left, wheel drop right, wheel drop left,
  caster drop (the caster bit exists on the Create 1 only; a Create 2 reports 0);
* packets 9-12 are one byte each, 0/1: cliff left, front-left, front-right, right;
* packets 19 (distance, mm) and 20 (angle, degrees) are signed 16-bit, "since last request";
* packets 27-31 are unsigned 16-bit signals with range 0-4095 (wall; cliff left, front-left,
  front-right, right -- 28 is left, 29 front-left, whatever the manuals' examples say);
* packets 39-42 are signed 16-bit requested velocity (-500..500 mm/s), radius (mm),
  right velocity and left velocity (-500..500 mm/s);
* Create 2 only: 43/44 left/right encoder counts (16-bit, wrap around; stored here
  *unwrapped* as int64 -- the wrap belongs to the wire formats), 45 light bumper
  (bits 0..5 = left, front-left, center-left, center-right, front-right, right),
  46-51 light-bump signals (0-4095) in the same order.

Two optional columns no packet carries describe what the robot was told to do, for off-policy
learning: ``action`` (a code into :data:`gvf.policies.ACTIONS`) and ``mu``, the probability
with which it was drawn.  A log without them is as valid as before.

Which columns a log must have depends on the robot *and* on what the consumer asks for (a real
Roomba CSV may carry the light bumps but no cliff signals): see :func:`required_columns`.

File metadata (stored as one JSON document under :data:`METADATA_KEY` in the Parquet schema
metadata) always has the keys of :data:`STANDARD_METADATA` -- ``robot``, ``source_format``,
``source_file``, ``recorded_at``, ``notes`` -- and may carry anything else JSON-serialisable
(simulator config, seed, git commit, the validation report, ...).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Mapping

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from irobot.actions import ACTIONS

__all__ = [
    "ROBOTS",
    "Field",
    "FIELDS",
    "METADATA_KEY",
    "STANDARD_METADATA",
    "SCHEMA_VERSION",
    "LogFormatError",
    "fields_for",
    "required_columns",
    "known_columns",
    "extra_columns",
    "conform",
    "write_parquet",
    "read_parquet",
]

ROBOTS: tuple[str, ...] = ("create1", "create2")
SCHEMA_VERSION = 1
METADATA_KEY = b"gvf_transfer.robot_log"
STANDARD_METADATA: tuple[str, ...] = ("robot", "source_format", "source_file", "recorded_at", "notes")

_BOTH = ("create1", "create2")
_C2 = ("create2",)
_INT16 = (-32768, 32767)
_SIGNAL = (0, 4095)
_VEL = (-500, 500)


class LogFormatError(ValueError):
    """A log file (or table) is not what it should be.

    The message always names the file (when there is one), the place (row, column, byte offset,
    topic, line) and what was expected, e.g.
    ``"run.csv: line 12, column 'wall_signal': expected an integer 0..4095, got 5000"``.
    """


@dataclass(frozen=True)
class Field:
    """One column of the robot-log table.

    ``low``/``high`` are the inclusive valid range (``None`` = unbounded).  ``packet`` is the
    Open Interface sensor packet id the value comes from, ``bit`` the bit inside that packet's
    byte for bit fields.  ``derived`` marks optional columns that no packet carries directly
    (actual wheel speeds, computed from encoder counts or written by the simulator; the ``action``
    taken and its probability ``mu``, written by the behaviour that chose it).
    """

    name: str
    dtype: str
    unit: str
    low: float | None
    high: float | None
    packet: int | None
    robots: tuple[str, ...]
    description: str
    bit: int | None = None
    derived: bool = False

    @property
    def is_bool(self) -> bool:
        return self.dtype == "bool"

    @property
    def is_integer(self) -> bool:
        return np.issubdtype(np.dtype(self.dtype), np.integer)

    def range_text(self) -> str:
        if self.is_bool:
            return "a boolean (0/1)"
        kind = "an integer" if self.is_integer else "a finite number"
        if self.low is None and self.high is None:
            return kind
        lo = "-inf" if self.low is None else f"{self.low:g}"
        hi = "inf" if self.high is None else f"{self.high:g}"
        return f"{kind} {lo}..{hi}"


def _f(name, dtype, unit, rng, packet, robots, description, bit=None, derived=False) -> Field:
    low, high = rng if rng is not None else (None, None)
    return Field(name, dtype, unit, low, high, packet, tuple(robots), description, bit, derived)


_FIELD_LIST: list[Field] = [
    _f("t", "float64", "s", None, None, _BOTH,
       "time of the packet in seconds (host receive time or stream time); strictly increasing"),
    # packet 7: bumps and wheel drops
    _f("bump_right", "bool", "", (0, 1), 7, _BOTH, "right bumper pressed (packet 7 bit 0)", bit=0),
    _f("bump_left", "bool", "", (0, 1), 7, _BOTH, "left bumper pressed (packet 7 bit 1)", bit=1),
    _f("wheel_drop_right", "bool", "", (0, 1), 7, _BOTH, "right wheel dropped (packet 7 bit 2)", bit=2),
    _f("wheel_drop_left", "bool", "", (0, 1), 7, _BOTH, "left wheel dropped (packet 7 bit 3)", bit=3),
    _f("wheel_drop_caster", "bool", "", (0, 1), 7, _BOTH,
       "caster dropped (packet 7 bit 4; Create 1 only, a Create 2 always reports 0)", bit=4),
    # packets 9-12: cliff booleans
    _f("cliff_left", "bool", "", (0, 1), 9, _BOTH, "left cliff sensor sees a cliff (packet 9)"),
    _f("cliff_front_left", "bool", "", (0, 1), 10, _BOTH, "front-left cliff sensor sees a cliff (packet 10)"),
    _f("cliff_front_right", "bool", "", (0, 1), 11, _BOTH, "front-right cliff sensor sees a cliff (packet 11)"),
    _f("cliff_right", "bool", "", (0, 1), 12, _BOTH, "right cliff sensor sees a cliff (packet 12)"),
    # odometry since last request
    _f("distance", "int16", "mm", _INT16, 19, _BOTH,
       "distance travelled since the previous packet (packet 19, signed 16-bit)"),
    _f("angle", "int16", "deg", _INT16, 20, _BOTH,
       "angle turned since the previous packet, counter-clockwise positive (packet 20, signed 16-bit)"),
    # analog signals
    _f("wall_signal", "uint16", "", _SIGNAL, 27, _BOTH, "wall sensor strength (packet 27, 0-4095)"),
    _f("cliff_left_signal", "uint16", "", _SIGNAL, 28, _BOTH, "left cliff sensor reflectance (packet 28, 0-4095)"),
    _f("cliff_front_left_signal", "uint16", "", _SIGNAL, 29, _BOTH,
       "front-left cliff sensor reflectance (packet 29, 0-4095)"),
    _f("cliff_front_right_signal", "uint16", "", _SIGNAL, 30, _BOTH,
       "front-right cliff sensor reflectance (packet 30, 0-4095)"),
    _f("cliff_right_signal", "uint16", "", _SIGNAL, 31, _BOTH, "right cliff sensor reflectance (packet 31, 0-4095)"),
    # requested (commanded) drive
    _f("requested_velocity", "int16", "mm/s", _VEL, 39, _BOTH,
       "velocity most recently requested with Drive (packet 39, -500..500)"),
    _f("requested_radius", "int16", "mm", _INT16, 40, _BOTH,
       "radius most recently requested with Drive (packet 40; 32767/-32768 = straight, +-1 = spin)"),
    _f("requested_right_velocity", "int16", "mm/s", _VEL, 41, _BOTH,
       "right wheel velocity most recently requested (packet 41, -500..500)"),
    _f("requested_left_velocity", "int16", "mm/s", _VEL, 42, _BOTH,
       "left wheel velocity most recently requested (packet 42, -500..500)"),
    # Create 2 additions
    _f("left_encoder_counts", "int64", "count", None, 43, _C2,
       "left wheel encoder count, unwrapped (packet 43 is 16-bit and wraps; ~0.4446 mm/count)"),
    _f("right_encoder_counts", "int64", "count", None, 44, _C2,
       "right wheel encoder count, unwrapped (packet 44 is 16-bit and wraps; ~0.4446 mm/count)"),
    _f("light_bumper_left", "bool", "", (0, 1), 45, _C2, "light bumper left detects (packet 45 bit 0)", bit=0),
    _f("light_bumper_front_left", "bool", "", (0, 1), 45, _C2,
       "light bumper front-left detects (packet 45 bit 1)", bit=1),
    _f("light_bumper_center_left", "bool", "", (0, 1), 45, _C2,
       "light bumper center-left detects (packet 45 bit 2)", bit=2),
    _f("light_bumper_center_right", "bool", "", (0, 1), 45, _C2,
       "light bumper center-right detects (packet 45 bit 3)", bit=3),
    _f("light_bumper_front_right", "bool", "", (0, 1), 45, _C2,
       "light bumper front-right detects (packet 45 bit 4)", bit=4),
    _f("light_bumper_right", "bool", "", (0, 1), 45, _C2, "light bumper right detects (packet 45 bit 5)", bit=5),
    _f("light_bump_left_signal", "uint16", "", _SIGNAL, 46, _C2, "light bump left signal (packet 46, 0-4095)"),
    _f("light_bump_front_left_signal", "uint16", "", _SIGNAL, 47, _C2,
       "light bump front-left signal (packet 47, 0-4095)"),
    _f("light_bump_center_left_signal", "uint16", "", _SIGNAL, 48, _C2,
       "light bump center-left signal (packet 48, 0-4095)"),
    _f("light_bump_center_right_signal", "uint16", "", _SIGNAL, 49, _C2,
       "light bump center-right signal (packet 49, 0-4095)"),
    _f("light_bump_front_right_signal", "uint16", "", _SIGNAL, 50, _C2,
       "light bump front-right signal (packet 50, 0-4095)"),
    _f("light_bump_right_signal", "uint16", "", _SIGNAL, 51, _C2, "light bump right signal (packet 51, 0-4095)"),
    # optional derived / simulator columns
    _f("left_wheel_speed", "float64", "mm/s", (-1000.0, 1000.0), None, _BOTH,
       "actual left wheel speed (simulator, or derived from encoder counts); the OI limit is 500 mm/s, "
       "the range allows measurement noise and slip", derived=True),
    _f("right_wheel_speed", "float64", "mm/s", (-1000.0, 1000.0), None, _BOTH,
       "actual right wheel speed (simulator, or derived from encoder counts); the OI limit is 500 mm/s, "
       "the range allows measurement noise and slip", derived=True),
    # optional decision columns: written by a behaviour that acts with discrete actions (sim.behaviour.Wander) or by
    # whoever took over from it (a reflex); what an off-policy learner needs for rho = pi(A_t|S_t) / mu(A_t|S_t)
    _f("action", "uint8", "", (0, len(ACTIONS) - 1), None, _BOTH,
       "discrete action commanded for this packet, chosen from the previous packet's observations: a code into "
       f"gvf.policies.ACTIONS ({', '.join(f'{i} {a}' for i, a in enumerate(ACTIONS))}; the log metadata "
       "'actions' names them)", derived=True),
    _f("mu", "float64", "", (0.0, 1.0), None, _BOTH,
       "probability mu(A_t|S_t) with which the actor (the behaviour, or a reflex that took over) drew this packet's "
       "action; 1 for a forced action", derived=True),
]

#: name -> Field, in canonical column order.
FIELDS: dict[str, Field] = {f.name: f for f in _FIELD_LIST}


def fields_for(robot: str | None) -> dict[str, Field]:
    """The fields a robot can report (all fields when ``robot`` is None)."""
    if robot is None:
        return dict(FIELDS)
    _check_robot(robot)
    return {n: f for n, f in FIELDS.items() if robot in f.robots}


def required_columns(robot: str | None, wanted: Iterable[str] | str | None = None) -> tuple[str, ...]:
    """Columns a log must carry for a given consumer.

    ``wanted`` is what the consumer asks for: ``None`` means just ``t`` (any log of the robot
    will do); ``"all"`` means every non-derived packet field of the robot; an iterable of names
    means ``t`` plus those names, each of which must be a field the robot has.
    """
    if wanted is None:
        return ("t",)
    robot_fields = fields_for(robot)
    if isinstance(wanted, str):
        if wanted != "all":
            raise ValueError(f"wanted must be None, 'all' or a list of column names, got {wanted!r}")
        return tuple(n for n, f in robot_fields.items() if not f.derived)
    names = ["t"] + [w for w in wanted if w != "t"]
    wrong = [n for n in names if n not in robot_fields]
    if wrong:
        raise ValueError(f"robot {robot!r} has no field(s) {wrong}; known: {sorted(robot_fields)}")
    return tuple(dict.fromkeys(names))


def known_columns(df: pd.DataFrame) -> list[str]:
    """Columns of ``df`` that are schema fields, in the frame's order."""
    return [c for c in df.columns if c in FIELDS]


def extra_columns(df: pd.DataFrame) -> list[str]:
    """Columns of ``df`` that are not schema fields (they are kept, and reported)."""
    return [c for c in df.columns if c not in FIELDS]


def _check_robot(robot: str) -> None:
    if robot not in ROBOTS:
        raise ValueError(f"unknown robot {robot!r}; expected one of {ROBOTS}")


def _where(source: str | None) -> str:
    return f"{source}: " if source else ""


def _first_bad(mask: np.ndarray) -> int:
    return int(np.flatnonzero(mask)[0])


def conform(
    df: pd.DataFrame,
    robot: str | None = None,
    required: Iterable[str] | str | None = None,
    source: str | None = None,
) -> pd.DataFrame:
    """Return a copy of ``df`` with every known column cast to its schema dtype.

    Checks, raising :class:`LogFormatError` (a ``ValueError``) naming the column, the first bad
    row (0-based position) and what was expected:

    * the columns in ``required_columns(robot, required)`` are present (``t`` always is);
    * ``t`` is finite and strictly increasing;
    * no known column holds NaN; integer columns hold integral values; every value lies in its
      field's ``[low, high]``; booleans are 0/1 (or True/False);
    * with ``robot`` given, no column belongs only to another robot (e.g. light bumps on a Create 1).

    Known columns are put first in canonical order; extra columns follow unchanged.  The index
    is reset to ``0..n-1``.  ``source`` (a file name) prefixes error messages.
    """
    where = _where(source)
    if robot is not None:
        _check_robot(robot)
    missing = [c for c in required_columns(robot, required) if c not in df.columns]
    if missing:
        raise LogFormatError(f"{where}missing required column(s) {missing} for robot {robot!r}; "
                             f"columns present: {list(df.columns)}")
    if df.columns.duplicated().any():
        dup = list(df.columns[df.columns.duplicated()])
        raise LogFormatError(f"{where}duplicate column name(s) {dup}")
    if robot is not None:
        foreign = [c for c in known_columns(df) if robot not in FIELDS[c].robots]
        if foreign:
            raise LogFormatError(f"{where}column(s) {foreign} do not exist on a {robot}")

    out = {}
    for name in [n for n in FIELDS if n in df.columns]:
        out[name] = _cast_column(df[name], FIELDS[name], where)
    t = out["t"]
    if len(t) > 1:
        step = np.diff(t)
        if not (step > 0).all():
            i = _first_bad(~(step > 0)) + 1
            raise LogFormatError(f"{where}row {i}, column 't': expected strictly increasing time, "
                                 f"got {t[i].item()!r} after {t[i - 1].item()!r}")
    result = pd.DataFrame(out)
    for name in extra_columns(df):
        result[name] = df[name].to_numpy()
    return result


def _cast_column(col: pd.Series, field: Field, where: str) -> np.ndarray:
    name = field.name
    values = col.to_numpy()
    if values.dtype == object or pd.api.types.is_extension_array_dtype(col.dtype):
        try:
            values = pd.to_numeric(col, errors="raise").to_numpy(dtype=float, na_value=np.nan)
        except (ValueError, TypeError) as exc:
            bad = pd.to_numeric(col, errors="coerce").isna() & col.notna()
            i = _first_bad(bad.to_numpy()) if bad.any() else 0
            raise LogFormatError(f"{where}row {i}, column {name!r}: expected {field.range_text()}, "
                                 f"got {col.iloc[i]!r}") from exc
    if values.dtype == bool:
        numeric = values.astype(np.int64)
    elif np.issubdtype(values.dtype, np.number):
        numeric = values
    else:
        raise LogFormatError(f"{where}column {name!r}: expected {field.range_text()}, got dtype {values.dtype}")
    if np.issubdtype(numeric.dtype, np.floating):
        nan = ~np.isfinite(numeric)
        if nan.any():
            i = _first_bad(nan)
            raise LogFormatError(f"{where}row {i}, column {name!r}: expected {field.range_text()}, "
                                 f"got {numeric[i].item()!r} ({int(nan.sum())} non-finite value(s))")
        if field.is_integer or field.is_bool:
            frac = numeric != np.round(numeric)
            if frac.any():
                i = _first_bad(frac)
                raise LogFormatError(f"{where}row {i}, column {name!r}: expected {field.range_text()}, "
                                     f"got non-integral {numeric[i].item()!r}")
    bad = np.zeros(len(numeric), dtype=bool)
    if field.low is not None:
        bad |= numeric < field.low
    if field.high is not None:
        bad |= numeric > field.high
    if bad.any():
        i = _first_bad(bad)
        unit = f" {field.unit}" if field.unit else ""
        raise LogFormatError(f"{where}row {i}, column {name!r}: expected {field.range_text()}{unit}, "
                             f"got {numeric[i].item()!r} ({int(bad.sum())} value(s) out of range)")
    if field.is_integer and numeric.dtype != np.dtype(field.dtype):
        info = np.iinfo(field.dtype)       # unbounded integer fields (encoder counts) still have their dtype's
        over = (numeric < info.min) | (numeric > info.max)
        if over.any():
            i = _first_bad(over)
            raise LogFormatError(f"{where}row {i}, column {name!r}: expected {field.range_text()} that fits "
                                 f"{field.dtype}, got {numeric[i].item()!r}")
    if field.is_bool:
        return numeric.astype(bool)
    return numeric.astype(field.dtype)


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    if isinstance(obj, (pd.Timestamp,)):
        return obj.isoformat()
    raise TypeError(f"metadata value of type {type(obj).__name__} is not JSON-serialisable")


def _full_metadata(metadata: Mapping[str, Any] | None) -> dict[str, Any]:
    meta = {k: None for k in STANDARD_METADATA}
    meta.update(dict(metadata or {}))
    meta.setdefault("schema_version", SCHEMA_VERSION)
    return meta


def write_parquet(df: pd.DataFrame, path: str | Path, metadata: Mapping[str, Any] | None = None) -> Path:
    """Write a robot log to Parquet (pyarrow), after :func:`conform`.

    ``metadata`` (JSON-serialisable) is stored as one JSON document under :data:`METADATA_KEY`
    in the file's schema metadata; missing standard keys are written as null.  The ``robot``
    entry, when set, is used for the conformance check.  Returns the path written.
    """
    path = Path(path)
    meta = _full_metadata(metadata)
    table_df = conform(df, robot=meta.get("robot"), source=str(path))
    table = pa.Table.from_pandas(table_df, preserve_index=False)
    schema_meta = dict(table.schema.metadata or {})
    schema_meta[METADATA_KEY] = json.dumps(meta, default=_json_default, sort_keys=True).encode()
    table = table.replace_schema_metadata(schema_meta)
    path.parent.mkdir(parents=True, exist_ok=True)
    pq.write_table(table, path)
    return path


def read_parquet(path: str | Path, conform_table: bool = True) -> tuple[pd.DataFrame, dict[str, Any]]:
    """Read a robot log written by :func:`write_parquet` (or any Parquet file with a ``t`` column).

    Returns ``(table, metadata)``; the table is passed through :func:`conform` with the file's
    robot, so dtypes are the schema's -- unless ``conform_table`` is False: then it is returned
    as stored, for :func:`transfer.logs.load_log`, which validates it by policy before it
    conforms it.  A file without our metadata key yields the standard keys set to None.  Errors
    name the file.
    """
    path = Path(path)
    try:
        table = pq.read_table(path)
        df = table.to_pandas()
    except (OSError, pa.ArrowException, ValueError, KeyError, TypeError) as exc:
        raise LogFormatError(f"{path}: not a readable Parquet file ({type(exc).__name__}: {exc})") from exc
    raw = (table.schema.metadata or {}).get(METADATA_KEY)
    if raw is None:
        meta = _full_metadata({"source_format": "parquet", "source_file": str(path)})
    else:
        try:
            stored = json.loads(raw)
            if not isinstance(stored, dict):
                raise ValueError(f"expected a JSON object, got {type(stored).__name__}")
            meta = _full_metadata(stored)
        except ValueError as exc:
            raise LogFormatError(f"{path}: metadata key {METADATA_KEY.decode()!r} is not valid JSON ({exc})") from exc
        if not isinstance(meta.get("robot"), (str, type(None))) or meta.get("robot") not in (None, *ROBOTS):
            raise LogFormatError(f"{path}: metadata 'robot' must be one of {ROBOTS} or null, got {meta.get('robot')!r}")
    return (conform(df, robot=meta.get("robot"), source=str(path)) if conform_table else df), meta
