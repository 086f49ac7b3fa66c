"""Validation of an imported robot log, with a repair policy per kind of problem.

Every importer runs :func:`validate` on the table it decoded, before the strict
:func:`irobot.logs.schema.conform`.  The kinds of problem and the policies each allows:

==================== ============================================ =====================================
kind                 found when                                   policies (default first)
==================== ============================================ =====================================
missing_column       a column the consumer requires is absent     error, flag
nan                  a known column holds NaN or unparseable text error, drop, interpolate
out_of_range         a value is outside its field's range, or a   error, drop, interpolate, clip
                     non-integer in an integer field
non_monotonic        ``t`` goes backwards                         error, drop
duplicate_timestamp  ``t`` repeats the previous row's time        error, drop, interpolate
gap                  a time step longer than ``gap_periods``      flag, error, interpolate
                     stream periods
stuck                an analog signal holds one value (not 0, not flag, error
                     its maximum) for ``stuck_s`` seconds or more
==================== ============================================ =====================================

``drop`` removes the affected rows; ``interpolate`` replaces bad values (linear in time for
numbers, the previous valid value for booleans), re-spaces repeated timestamps between the
previous time and the repeated one, or inserts rows at the stream period inside gaps; ``clip``
clamps to the field's range; ``flag`` keeps the data and marks the rows in a boolean column
``flag_<kind>``.  Interpolated or inserted rows are marked in ``flag_interpolated``.  Nothing is
changed without an :class:`Issue` in the returned :class:`ValidationReport` saying which column,
which rows (first few, as positions in the imported table or source line numbers) and how many.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any, Iterable, Mapping

import numpy as np
import pandas as pd

from irobot.logs.schema import FIELDS, LogFormatError, extra_columns, required_columns

__all__ = ["KINDS", "ALLOWED", "DEFAULT_POLICY", "Issue", "ValidationReport", "validate", "resolve_policy"]

KINDS = ("missing_column", "nan", "out_of_range", "non_monotonic", "duplicate_timestamp", "gap", "stuck")
ALLOWED: dict[str, tuple[str, ...]] = {
    "missing_column": ("error", "flag"),
    "nan": ("error", "drop", "interpolate"),
    "out_of_range": ("error", "drop", "interpolate", "clip"),
    "non_monotonic": ("error", "drop"),
    "duplicate_timestamp": ("error", "drop", "interpolate"),
    "gap": ("flag", "error", "interpolate"),
    "stuck": ("flag", "error"),
}
DEFAULT_POLICY: dict[str, str] = {kind: allowed[0] for kind, allowed in ALLOWED.items()}
_SHOW_ROWS = 8


@dataclass
class Issue:
    """One problem found: its kind, column, how many rows, the first rows, and what was done."""

    kind: str
    column: str | None
    count: int
    rows: list[int]
    action: str
    detail: str

    def message(self, row_word: str = "row") -> str:
        where = f"column {self.column!r}: " if self.column else ""
        shown = ", ".join(str(r) for r in self.rows)
        more = ", ..." if self.count > len(self.rows) else ""
        rows = f"{self.count} {row_word}(s) ({row_word} {shown}{more}): " if self.rows else ""
        return f"{self.kind}: {where}{rows}{self.detail} -> {self.action}"


@dataclass
class ValidationReport:
    """What validation found and changed, plus importer notes and counts."""

    source: str | None = None
    row_word: str = "row"
    policy: dict[str, str] = field(default_factory=lambda: dict(DEFAULT_POLICY))
    issues: list[Issue] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    counts: dict[str, Any] = field(default_factory=dict)
    extra_columns: list[str] = field(default_factory=list)
    metadata: dict[str, Any] = field(default_factory=dict)

    @property
    def changed(self) -> bool:
        return any(i.action not in ("flagged", "none") for i in self.issues)

    def by_kind(self, kind: str) -> list[Issue]:
        return [i for i in self.issues if i.kind == kind]

    def lines(self) -> list[str]:
        return [i.message(self.row_word) for i in self.issues]

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["issues"] = [asdict(i) | {"message": i.message(self.row_word)} for i in self.issues]
        return d

    def __str__(self) -> str:
        head = f"{self.source}: " if self.source else ""
        body = self.lines() or ["no problems found"]
        return "\n".join([f"{head}validation ({len(self.issues)} issue(s))"] + ["  " + b for b in body])


def resolve_policy(policy: Mapping[str, str] | None) -> dict[str, str]:
    """Defaults overlaid with ``policy``; unknown kinds or disallowed policies raise ValueError."""
    out = dict(DEFAULT_POLICY)
    for kind, value in (policy or {}).items():
        if kind not in ALLOWED:
            raise ValueError(f"unknown validation kind {kind!r}; expected one of {KINDS}")
        if value not in ALLOWED[kind]:
            raise ValueError(f"policy {value!r} is not allowed for {kind!r}; allowed: {ALLOWED[kind]}")
        out[kind] = value
    return out


def _signal_columns(names: Iterable[str]) -> list[str]:
    """The 0-4095 analog sensor signals among ``names`` (wall, cliff and light-bump signals)."""
    return [c for c in names if c in FIELDS and FIELDS[c].dtype == "uint16" and FIELDS[c].high == 4095]


def _to_numeric(col: pd.Series, is_bool: bool) -> tuple[np.ndarray, np.ndarray]:
    """Column as a numpy array (ints stay ints) and a mask of text that did not parse."""
    if col.dtype == object or isinstance(col.dtype, pd.StringDtype):
        s = col.astype("string").str.strip()
        if is_bool:
            s = s.str.lower().replace({"true": "1", "false": "0"})
        num = pd.to_numeric(s, errors="coerce").astype(float)
        unparsed = (num.isna() & s.notna() & (s != "")).to_numpy()
        return num.to_numpy(dtype=float, na_value=np.nan), unparsed
    if pd.api.types.is_extension_array_dtype(col.dtype):
        return col.astype(float).to_numpy(dtype=float, na_value=np.nan), np.zeros(len(col), bool)
    values = col.to_numpy()
    if values.dtype == bool:
        values = values.astype(np.int64)
    return values, np.zeros(len(col), bool)


class _Validator:
    def __init__(self, df, robot, required, policy, period, gap_periods, stuck_s, raise_errors,
                 report: ValidationReport, row_labels):
        self.report = report
        self.policy = report.policy = resolve_policy(policy)
        self.robot, self.required = robot, required
        self.period, self.gap_periods, self.stuck_s = period, gap_periods, stuck_s
        self.raise_errors = raise_errors
        self.known = sorted((c for c in df.columns if c in FIELDS), key=lambda c: c != "t")
        self.extras = {c: df[c].to_numpy() for c in extra_columns(df)}
        self.labels = np.asarray(row_labels) if row_labels is not None else np.arange(len(df))
        self.cols: dict[str, np.ndarray] = {}
        self.unparsed: dict[str, np.ndarray] = {}
        for c in self.known:
            self.cols[c], self.unparsed[c] = _to_numeric(df[c], FIELDS[c].is_bool)
        self.interpolated = np.zeros(len(df), dtype=bool)
        self.flags: dict[str, np.ndarray] = {}

    # -- bookkeeping -------------------------------------------------------------------------
    @property
    def n(self) -> int:
        return len(self.labels)

    def issue(self, kind: str, column: str | None, mask_or_rows, action: str, detail: str) -> Issue:
        rows = np.flatnonzero(mask_or_rows) if np.asarray(mask_or_rows).dtype == bool else np.asarray(mask_or_rows)
        item = Issue(kind, column, int(len(rows)), [int(r) for r in self.labels[rows[:_SHOW_ROWS]]], action, detail)
        self.report.issues.append(item)
        return item

    def fail_if_error(self, kind: str, issues: list[Issue]) -> None:
        if issues and self.policy[kind] == "error" and self.raise_errors:
            where = f"{self.report.source}: " if self.report.source else ""
            text = "; ".join(i.message(self.report.row_word) for i in issues)
            raise LogFormatError(f"{where}{text} (policy {kind}=error; other policies: "
                                 f"{[p for p in ALLOWED[kind] if p != 'error']})")

    def keep(self, mask: np.ndarray) -> None:
        for store in (self.cols, self.unparsed, self.extras, self.flags):
            for c in store:
                store[c] = store[c][mask]
        self.labels = self.labels[mask]
        self.interpolated = self.interpolated[mask]

    def flag(self, kind: str, mask: np.ndarray) -> None:
        name = f"flag_{kind}"
        self.flags[name] = self.flags.get(name, np.zeros(self.n, bool)) | mask

    def action_word(self, kind: str) -> str:
        return {"error": "error", "drop": "dropped", "interpolate": "interpolated",
                "clip": "clipped", "flag": "flagged"}[self.policy[kind]]

    # -- repairs -----------------------------------------------------------------------------
    def fill(self, column: str, bad: np.ndarray) -> None:
        """Replace bad values: linear in time (rounded for integers), previous value for booleans."""
        values = self.cols[column].astype(float)
        good = ~bad & np.isfinite(values)
        if not good.any():
            raise LogFormatError(f"{self.report.source or 'table'}: column {column!r}: no valid value to "
                                 f"interpolate from")
        f = FIELDS[column]
        if f.is_bool:
            idx = np.where(good, np.arange(self.n), -1)
            idx = np.maximum.accumulate(idx)
            idx[idx < 0] = np.flatnonzero(good)[0]
            filled = values[idx]
        else:
            x = self.cols["t"].astype(float) if column != "t" and "t" in self.cols else np.arange(self.n, dtype=float)
            ok = good & np.isfinite(x)
            filled = values.copy()
            filled[bad] = np.interp(x[bad], x[ok], values[ok])
            if f.is_integer:
                filled = np.rint(filled)
        self.cols[column] = filled
        self.interpolated |= bad

    # -- checks ------------------------------------------------------------------------------
    def check_missing(self) -> None:
        need = required_columns(self.robot, self.required)
        missing = [c for c in need if c not in self.cols]
        if "t" in missing:
            raise LogFormatError(f"{self.report.source or 'table'}: no time column 't' (columns: {self.known + list(self.extras)})")
        if missing:
            item = self.issue("missing_column", None, np.zeros(0, int), self.action_word("missing_column"),
                              f"required column(s) {missing} absent for robot {self.robot!r}")
            item.count = len(missing)
            self.fail_if_error("missing_column", [item])

    def check_nan(self) -> None:
        kind, found, bad_rows = "nan", [], np.zeros(self.n, bool)
        for c in self.known:
            v = self.cols[c]
            bad = self.unparsed[c] | (np.isnan(v) if v.dtype.kind == "f" else np.zeros(self.n, bool))
            if bad.any():
                text = "not a number" if self.unparsed[c].any() else "NaN"
                found.append(self.issue(kind, c, bad, self.action_word(kind), f"{text} (expected "
                                        f"{FIELDS[c].range_text()})"))
                bad_rows |= bad
                if self.policy[kind] == "interpolate":
                    self.fill(c, bad)
        self.fail_if_error(kind, found)
        if self.policy[kind] in ("drop", "error") and bad_rows.any():
            self.keep(~bad_rows)

    def check_range(self) -> None:
        kind, found, bad_rows = "out_of_range", [], np.zeros(self.n, bool)
        for c in self.known:
            f, v = FIELDS[c], self.cols[c]
            bad = np.zeros(self.n, bool)
            if f.low is not None:
                bad |= v < f.low
            if f.high is not None:
                bad |= v > f.high
            frac = (v != np.round(v)) if (f.is_integer or f.is_bool) and v.dtype.kind == "f" else np.zeros(self.n, bool)
            if not (bad | frac).any():
                continue
            unit = f" {f.unit}" if f.unit else ""
            worst = v[bad | frac]
            detail = (f"expected {f.range_text()}{unit}, got {worst.min():g}..{worst.max():g}"
                      + (f" ({int(frac.sum())} non-integral)" if frac.any() else ""))
            found.append(self.issue(kind, c, bad | frac, self.action_word(kind), detail))
            bad_rows |= bad | frac
            if self.policy[kind] == "interpolate":
                self.fill(c, bad | frac)
            elif self.policy[kind] == "clip":
                lo = -np.inf if f.low is None else f.low
                hi = np.inf if f.high is None else f.high
                self.cols[c] = np.clip(np.round(v) if (f.is_integer or f.is_bool) else v, lo, hi)
        self.fail_if_error(kind, found)
        if self.policy[kind] in ("drop", "error") and bad_rows.any():
            self.keep(~bad_rows)

    def check_order(self) -> None:
        t = self.cols["t"].astype(float)
        running = np.maximum.accumulate(t)
        back = np.zeros(self.n, bool)
        back[1:] = t[1:] < running[:-1]
        if back.any():
            item = self.issue("non_monotonic", "t", back, self.action_word("non_monotonic"),
                              "time goes backwards (earlier than a previous row)")
            self.fail_if_error("non_monotonic", [item])
            self.keep(~back)
        t = self.cols["t"].astype(float)
        dup = np.zeros(self.n, bool)
        dup[1:] = t[1:] == t[:-1]
        if not dup.any():
            return
        kind = "duplicate_timestamp"
        item = self.issue(kind, "t", dup, self.action_word(kind), "same time as the previous row")
        self.fail_if_error(kind, [item])
        if self.policy[kind] == "interpolate":
            self.cols["t"] = _respace_repeats(t)
            self.interpolated |= dup
        else:
            self.keep(~dup)

    def nominal_period(self) -> float:
        if self.period:
            return float(self.period)
        dt = np.diff(self.cols["t"].astype(float))
        return float(np.median(dt)) if len(dt) else 0.0

    def check_gaps(self) -> None:
        if self.n < 2 or self.gap_periods is None:
            return
        kind, period = "gap", self.nominal_period()
        t = self.cols["t"].astype(float)
        dt = np.diff(t)
        after = np.zeros(self.n, bool)
        after[1:] = dt > self.gap_periods * period
        if not after.any():
            return
        longest = dt.max()
        item = self.issue(kind, "t", after, self.action_word(kind),
                          f"time step longer than {self.gap_periods:g} x {period * 1000:.4g} ms "
                          f"(longest {longest * 1000:.4g} ms); row given is the one after the gap")
        self.fail_if_error(kind, [item])
        if self.policy[kind] == "flag":
            self.flag(kind, after)
        elif self.policy[kind] == "interpolate":
            inserted = self.insert_rows(after, period)
            item.detail += f"; {inserted} row(s) inserted at the stream period"

    def insert_rows(self, after: np.ndarray, period: float) -> int:
        t = self.cols["t"].astype(float)
        new_t = [t]
        for k in np.flatnonzero(after):
            steps = int(np.floor((t[k] - t[k - 1]) / period - 1e-9))
            new_t.append(t[k - 1] + period * np.arange(1, steps + 1))
        t_all = np.concatenate(new_t)
        order = np.argsort(t_all, kind="stable")
        t_all = t_all[order]
        is_new = np.concatenate([np.zeros(self.n, bool), np.ones(len(t_all) - self.n, bool)])[order]
        src_prev = np.searchsorted(t, t_all, side="right") - 1
        for c, v in self.cols.items():
            if c == "t":
                continue
            f = FIELDS[c]
            if f.is_bool:
                out = v[src_prev]
            else:
                out = np.interp(t_all, t, v.astype(float))
                if f.is_integer:
                    out = np.rint(out)
            self.cols[c] = out
        self.cols["t"] = t_all
        for store in (self.unparsed, self.extras, self.flags):
            for c in store:
                store[c] = store[c][src_prev]
        self.labels = self.labels[src_prev]
        self.interpolated = self.interpolated[src_prev] | is_new
        return int(is_new.sum())

    def check_stuck(self) -> None:
        if self.stuck_s is None or self.n < 2:
            return
        kind, found, rows = "stuck", [], np.zeros(self.n, bool)
        t = self.cols["t"].astype(float)
        for c in _signal_columns(self.cols):
            v = self.cols[c]
            f = FIELDS[c]
            change = np.flatnonzero(v[1:] != v[:-1]) + 1
            run_start = np.concatenate(([0], change))
            run_end = np.concatenate((change, [self.n])) - 1
            long_run = (t[run_end] - t[run_start] >= self.stuck_s) & (v[run_start] > f.low) & (v[run_start] < f.high)
            if not long_run.any():
                continue
            mask = np.zeros(self.n, bool)
            for s, e in zip(run_start[long_run], run_end[long_run]):
                mask[s:e + 1] = True
            longest = float((t[run_end] - t[run_start])[long_run].max())
            found.append(self.issue(kind, c, mask, self.action_word(kind),
                                    f"{int(long_run.sum())} run(s) of one value held >= {self.stuck_s:g} s "
                                    f"(longest {longest:.3g} s, value {v[run_start[long_run][0]]:g})"))
            rows |= mask
        self.fail_if_error(kind, found)
        if found and self.policy[kind] == "flag":
            self.flag(kind, rows)

    def table(self) -> pd.DataFrame:
        out = pd.DataFrame({c: self.cols[c] for c in self.known})
        for c, v in self.extras.items():
            out[c] = v
        for c, v in self.flags.items():
            out[c] = v
        if self.interpolated.any():
            out["flag_interpolated"] = self.interpolated
        return out


def _respace_repeats(t: np.ndarray) -> np.ndarray:
    """Spread each run of equal times evenly between the previous distinct time and the repeated one."""
    t = t.copy()
    n = len(t)
    start = np.flatnonzero(np.concatenate(([True], t[1:] != t[:-1])))
    length = np.diff(np.concatenate((start, [n])))
    dt = np.diff(t[start])
    typical = float(np.median(dt)) if len(dt) else 1e-3
    for s, r in zip(start[length > 1], length[length > 1]):
        prev = t[s - 1] if s > 0 else t[s] - r * typical
        t[s:s + r] = prev + (t[s] - prev) * np.arange(1, r + 1) / r
    return t


def validate(
    df: pd.DataFrame,
    robot: str | None = None,
    required: Iterable[str] | str | None = None,
    policy: Mapping[str, str] | None = None,
    period: float | None = None,
    gap_periods: float | None = 4.0,
    stuck_s: float | None = 10.0,
    source: str | None = None,
    raise_errors: bool = True,
    row_labels: Iterable[int] | None = None,
    row_word: str = "row",
    report: ValidationReport | None = None,
) -> tuple[pd.DataFrame, ValidationReport]:
    """Check an imported table and repair it by ``policy``; returns ``(table, report)``.

    ``required`` is what the consumer asks for (see :func:`irobot.logs.schema.required_columns`).
    ``period`` is the nominal sample period (None: the median time step).  With
    ``raise_errors=False`` problems whose policy is ``error`` are reported (action ``error``)
    and their rows dropped so the rest can still be checked -- what ``inspect`` uses.
    Otherwise the first kind with an error policy raises :class:`LogFormatError` listing every
    problem of that kind.  The returned table still needs :func:`~irobot.logs.schema.conform`
    to get schema dtypes.
    """
    report = report or ValidationReport(source=source, row_word=row_word)
    report.source = report.source or source
    report.row_word = row_word
    v = _Validator(df, robot, required, policy, period, gap_periods, stuck_s, raise_errors, report, row_labels)
    report.counts.setdefault("rows_in", len(df))
    v.check_missing()
    v.check_nan()
    v.check_range()
    v.check_order()
    v.check_gaps()
    v.check_stuck()
    out = v.table()
    report.counts["rows_out"] = len(out)
    report.counts["values_interpolated"] = int(v.interpolated.sum())
    report.extra_columns = extra_columns(out)
    return out, report
