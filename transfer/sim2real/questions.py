"""The questions of a transfer run and the learning table of a log: the feature signals as they are, one cumulant
column per question (``target / scale``, or ``target > threshold`` as 0/1 for a boolean question) and, for questions
about a target policy other than the behaviour (off-policy), one column of importance-sampling ratios per policy:
``rho/<policy>`` = pi(A_t | S_t) / mu(A_t | S_t) over the log's ``action`` and ``mu`` columns (:mod:`gvf.policies`).

A log without ``action`` / ``mu`` (every real log so far, the spin behaviours' simulated logs) serves on-policy
questions only; an off-policy question on it is refused, naming the question, its policy and the log.

Derived signals (:data:`DERIVED`) may be used as question targets and feature signals where the log has their
sources: ``bump`` = 1 when a bumper is closed (``bump_left`` or ``bump_right``), 0 else; and the log rate of any
column, ``<column>_dlog<k>`` (:func:`log_rate`): ln((x_t + c) / (x_{t-k} + c)), how fast a reading grows over the
last k rows, a feature for "how soon" that does not depend on the sensor's gain; and its log, ``<column>_log``:
ln(x + c), which a tile coding resolves finely where the reading is small and coarsely where it is large, in equal
steps of ln(d + d0) for a light bump at distance d (:func:`log_reading`).  A question with
``onset: true`` (and a threshold) asks about an event rather than a state: its cumulant is 1 at the packet where
``target > threshold`` begins (it was not at the packet before; at the first packet, if it holds there) and 0 else --
"a bump begins", not "a bumper is closed".

:class:`QuestionRow` computes one row of the same table from one packet (a mapping column -> value), for a closed
loop that learns packet by packet (``transfer.control``): the same arithmetic as :func:`question_table`, value for
value, without pandas.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
from typing import List, Mapping, Optional, Sequence

import re
from collections import deque

import numpy as np

from gvf.policies import Policy, PolicyError, load_policy
from gvf.policies import rho as policy_rho
from gvf.topology import FeaturesDef, GroupDef
from irobot.logs.schema import FIELDS, LogFormatError

__all__ = ["Question", "question_column", "question_groups", "question_table", "question_policy", "rho_column",
           "QuestionRow", "DERIVED", "signal_sources", "log_rate", "rate_signal", "log_reading", "log_signal",
           "LOG_RATE_FLOOR"]


@dataclass
class Question:
    """One prediction target, asked at several timescales (also the schema of ``transfer.questions`` entries)."""

    name: str = ""
    target: str = ""  # a log column
    timescales: List[float] = field(default_factory=list)  # steps
    scale: float = 1.0  # cumulant = target / scale (e.g. 4095: a 0-4095 signal normalised to [0, 1])
    threshold: Optional[float] = None  # when set: cumulant = 1 if target > threshold else 0 (a boolean question)
    # the target policy the question is about: a conf/policy name ("behaviour": on-policy; "forward": "if I kept
    # driving forward", learned off-policy with rho = pi / mu, which needs a log with `action` and `mu`)
    policy: str = "behaviour"
    onset: bool = False  # with a threshold: the cumulant is 1 where target > threshold begins (an event), else 0


#: signals computed from log columns: name -> (source columns, combination, (low, high), description)
DERIVED = {"bump": (("bump_left", "bump_right"), "any", (0.0, 1.0), "a bumper is closed (bump_left or bump_right)")}


#: c of :func:`log_rate`, in the reading's counts: the real logs' light bumps idle at 0-20 counts, so that noise
#: on an idle sensor moves ln(x + c) little, while a reading of hundreds (an obstacle some cm away) is near ln x
LOG_RATE_FLOOR = 20.0
#: the range tile coded for a log rate unless the feature gives its own: at 200 mm/s an obstacle 2 cm ahead of a
#: light bump (x ~ (d0 / (d + d0))^2.2, d0 = 3.5 cm) grows its reading by about e^0.5 in 5 packets
LOG_RATE_RANGE = (-1.0, 1.0)
_RATE = re.compile(r"^(?P<column>.+)_dlog(?P<k>[1-9][0-9]*)$")
_LOG = re.compile(r"^(?P<column>.+)_log$")


def log_signal(name: str) -> Optional[str]:
    """The column of a log signal ``<column>_log``, or None."""
    m = _LOG.match(name)
    return m["column"] if m else None


def log_reading(x: np.ndarray, floor: float = LOG_RATE_FLOOR) -> np.ndarray:
    r"""ln(x + c), c = :data:`LOG_RATE_FLOOR`.  For a light bump, x ~ g rho (d0 / (d + d0))^p, so
    ln x = ln(g rho) + p ln d0 - p ln(d + d0): tiles of equal width in ln x are equal steps in ln(d + d0) -- fine
    close to an obstacle, coarse far from it -- and a gain g (simulation against robot) or a darker surface moves the
    reading by a constant, the same number of tiles wherever the obstacle is.  :class:`QuestionRow` computes the same
    values row by row."""
    return np.log(np.asarray(x, dtype=np.float64) + floor)


def rate_signal(name: str) -> Optional[tuple[str, int]]:
    """``(column, k)`` of a log-rate signal ``<column>_dlog<k>``, or None."""
    m = _RATE.match(name)
    return (m["column"], int(m["k"])) if m else None


def log_rate(x: np.ndarray, k: int, floor: float = LOG_RATE_FLOOR) -> np.ndarray:
    r"""The log rate of a reading over k rows,

        r_t = ln((x_t + c) / (x_{t-k} + c)),   x_{t-k} = x_0 for t < k (before the stream, no change),

    the relative growth of the reading.  For a light bump x ~ g rho (d0 / (d + d0))^p at distance d, the sensor's
    gain g and the surface's reflectance rho cancel: driving at v, r_t ~ p v k dt / (d + d0), the inverse of the time
    to contact scaled (the optical "tau" of looming, Lee 1976), where x itself confounds distance with g rho.  The
    floor c keeps the idle noise from producing rates.  :class:`QuestionRow` computes the same values row by row."""
    x = np.asarray(x, dtype=np.float64)
    if k < 1:
        raise ValueError(f"log rate: k must be >= 1 rows, got {k}")
    a = x + floor
    if len(a) == 0:
        return a
    lag = np.concatenate([np.full(k, a[0]), a[:-k]]) if len(a) > k else np.full(len(a), a[0])
    return np.log(a / lag)


def signal_sources(name: str) -> tuple[str, ...]:
    """The log columns a learning-table signal comes from: its own, or a derived signal's sources."""
    if name in DERIVED:
        return DERIVED[name][0]
    r = rate_signal(name)
    if r:
        return signal_sources(r[0])
    c = log_signal(name)
    return signal_sources(c) if c else (name,)


def _source_range(name: str):
    if name in DERIVED:
        return DERIVED[name][2]
    f = FIELDS.get(name)
    return (f.low, f.high) if f is not None else (None, None)


def _derived_range(name: str):
    """The default tile-coding range of a derived signal: its own, a log rate's, or the log of its column's range."""
    if name in DERIVED:
        return DERIVED[name][2]
    if rate_signal(name):
        return LOG_RATE_RANGE
    c = log_signal(name)
    if c:
        lo, hi = _source_range(c)
        if lo is not None and hi is not None and lo + LOG_RATE_FLOOR > 0:
            return float(np.log(lo + LOG_RATE_FLOOR)), float(np.log(hi + LOG_RATE_FLOOR))
    return None, None


def _is_derived(name: str) -> bool:
    return name in DERIVED or rate_signal(name) is not None or log_signal(name) is not None


def _with_derived(log_table, names):
    """``log_table`` with the derived signals among ``names`` that it lacks, computed from their sources."""
    todo = [n for n in dict.fromkeys(names) if _is_derived(n) and n not in log_table.columns]
    if not todo:
        return log_table
    out = log_table.copy(deep=False)
    for n in todo:
        missing = [c for c in signal_sources(n) if c not in log_table.columns]
        if missing:
            return log_table  # the missing-column check names what is missing
        r, c = rate_signal(n), log_signal(n)
        if r is not None or c is not None:
            col = r[0] if r is not None else c
            src = _with_derived(log_table, [col])[col] if col not in log_table.columns else log_table[col]
            x = src.to_numpy(dtype=np.float64)
            out[n] = log_rate(x, r[1]) if r is not None else log_reading(x)
        else:
            out[n] = np.max(np.stack([log_table[c].to_numpy(dtype=np.float64) for c in DERIVED[n][0]]), axis=0)
    return out


def _onset(above: np.ndarray) -> np.ndarray:
    """1.0 where ``above`` begins (not above at the previous row; row 0 if above), else 0.0."""
    return (above & ~np.concatenate([[False], above[:-1]])).astype(np.float64)


def question_column(q: Question) -> str:
    """The learning-table column that holds question ``q``'s cumulant."""
    return f"q/{q.name}"


@lru_cache(maxsize=64)
def _policy(name: str) -> Policy:
    return load_policy(name)


def question_policy(q: Question) -> Policy:
    """The target policy of question ``q`` (``conf/policy/<q.policy>.yaml``); an error names the question."""
    try:
        return _policy(str(q.policy))
    except PolicyError as e:
        raise PolicyError(f"transfer.questions: '{q.name}': {e}") from None


def rho_column(q: Question) -> Optional[str]:
    """The learning-table column of question ``q``'s importance-sampling ratios, ``rho/<policy>`` (None: on-policy)."""
    pol = question_policy(q)
    return None if pol.kind == "behaviour" else f"rho/{pol.name}"


def question_groups(questions: Sequence[Question], prefix: str = "") -> list[GroupDef]:
    """One GVF group per question (its cumulant column, its timescales, its rho column if off-policy); group names
    ``<prefix><question>``."""
    return [GroupDef(f"{prefix}{q.name}", question_column(q), list(q.timescales), rho=rho_column(q)) for q in questions]


def _check_off_policy(log_table, questions: Sequence[Question], source: str) -> None:
    off = [q for q in questions if rho_column(q) is not None]
    if not off:
        return
    missing = [c for c in ("action", "mu") if c not in log_table.columns]
    if missing:

        q = off[0]
        raise LogFormatError(
            f"{source}: question '{q.name}' is about the target policy '{q.policy}' (off-policy: it weighs each step "
            f"by rho = pi(action) / mu(action)), but the log has no column(s) {missing}: it was not recorded by a "
            f"behaviour that logs its actions and their probabilities (e.g. behaviour=wander, or a transfer.live "
            f"session with a closed-loop behaviour). A log without mu can be used only on-policy: ask "
            f"policy: behaviour" + (f" (off-policy questions here: {[x.name for x in off]})" if len(off) > 1 else ""))


def question_table(log_table, questions: Sequence[Question], features: FeaturesDef, source: str) -> tuple[dict, dict]:
    """The learning table (feature signals + one cumulant column per question + one ``rho/<policy>`` column per
    target policy of an off-policy question) and the ranges of its feature and cumulant columns."""

    need = [s.name for s in features.signals] + [q.target for q in questions]
    log_table = _with_derived(log_table, need)
    cols = list(log_table.columns)
    missing = sorted({n if not _is_derived(n) else f"{n} (derived from {' and '.join(signal_sources(n))})"
                      for n in need if n not in cols})
    if missing:
        raise LogFormatError(f"{source}: lacks the column(s) {missing} that the transfer questions/features use "
                             f"(has {cols})")
    _check_off_policy(log_table, questions, source)
    table, ranges = {}, {}
    for s in features.signals:
        table[s.name] = log_table[s.name].to_numpy(dtype=np.float64)
        f = FIELDS.get(s.name)
        d_lo, d_hi = _derived_range(s.name)
        lo = s.low if s.low is not None else (f.low if f is not None and f.low is not None else d_lo)
        hi = s.high if s.high is not None else (f.high if f is not None and f.high is not None else d_hi)
        if lo is None or hi is None:
            raise ValueError(f"transfer.features: signal '{s.name}' has no range in the log schema; give low and high")
        ranges[s.name] = (float(lo), float(hi))
    for q in questions:
        x = log_table[q.target].to_numpy(dtype=np.float64)
        name = question_column(q)
        if q.onset and q.threshold is None:
            raise ValueError(f"transfer.questions: '{q.name}': onset=true needs a threshold (the event is target > "
                             f"threshold beginning)")
        if q.threshold is not None:
            table[name] = _onset(x > q.threshold) if q.onset else (x > q.threshold).astype(np.float64)
            ranges[name] = (0.0, 1.0)
        else:
            table[name] = x / q.scale
            f = FIELDS.get(q.target)
            lo = f.low / q.scale if f is not None and f.low is not None else float(np.min(table[name]))
            hi = f.high / q.scale if f is not None and f.high is not None else float(np.max(table[name]))
            ranges[name] = (float(lo), float(hi))
    for q in questions:
        rc = rho_column(q)
        if rc is not None and rc not in table:
            try:
                table[rc] = policy_rho(question_policy(q), log_table["action"].to_numpy(),
                                       log_table["mu"].to_numpy(), obs=log_table)
            except PolicyError as e:
                raise PolicyError(f"{source}: question '{q.name}' (policy '{q.policy}'): {e}") from None
    return table, ranges


class QuestionRow:
    """One row of :func:`question_table` from one packet: ``row(packet) -> {column: value}`` over the columns
    ``columns`` (feature signals, cumulants, rho), for a loop that learns packet by packet.

    The values are those of :func:`question_table` on a table of such packets, bit for bit (the same float64
    operations: ``x / scale``, ``float(x > threshold)``, ``pi[a] / mu``); ``tests/control`` checks it."""

    def __init__(self, questions: Sequence[Question], features: FeaturesDef, columns: Sequence[str] | None = None):
        self.features = [s.name for s in features.signals]
        for q in questions:
            if q.onset and q.threshold is None:
                raise ValueError(f"transfer.questions: '{q.name}': onset=true needs a threshold")
        self.cumulants = [(question_column(q), q.target, q.threshold, float(q.scale)) for q in questions]
        self.onsets = {question_column(q): False for q in questions if q.onset}  # was target above at the last packet
        names = list(dict.fromkeys(self.features + [q.target for q in questions]))
        # a log rate's or a log's column may be derived itself (bump_dlog1, x_log_dlog5): computed first
        inner = [rate_signal(n)[0] for n in names if rate_signal(n)] + [log_signal(n) for n in names if log_signal(n)]
        every = list(dict.fromkeys(names + inner))
        self.derived = [(n, DERIVED[n][0]) for n in every if n in DERIVED]
        self.logs = [(n, log_signal(n)) for n in every if log_signal(n) is not None]
        # log rates (log_rate): per signal its column and k; the last k values of x + c (empty until the first row)
        self.rates = [(n, *rate_signal(n)) for n in names if rate_signal(n) is not None]
        self._past = {n: deque(maxlen=k) for n, _, k in self.rates}
        self.rhos = {}
        for q in questions:
            rc = rho_column(q)
            if rc is not None:
                self.rhos[rc] = (q, np.asarray(question_policy(q).probs, dtype=np.float64))
        self.columns = list(columns) if columns is not None else None

    def __call__(self, packet: Mapping[str, float]) -> dict:
        out = {}
        try:
            if self.derived or self.logs or self.rates:
                packet = dict(packet)
            for n, srcs in self.derived:
                if n not in packet:
                    packet[n] = max(float(packet[c]) for c in srcs)
            for n, col in self.logs:
                if n not in packet:
                    packet[n] = float(np.log(np.float64(packet[col]) + LOG_RATE_FLOOR))  # log_reading's arithmetic
            for n, col, k in self.rates:
                a = np.float64(packet[col]) + LOG_RATE_FLOOR  # the arithmetic of log_rate, value for value
                past = self._past[n]
                if not past:  # before the stream, no change: x_{t-k} = x_0
                    past.extend([a] * k)
                value = float(np.log(a / past[0]))
                past.append(a)
                if n not in packet:
                    packet[n] = value
            for n in self.features:
                out[n] = float(packet[n])
            for name, target, thr, scale in self.cumulants:
                x = float(packet[target])
                if name in self.onsets:
                    above = x > thr
                    out[name] = float(above and not self.onsets[name])
                    self.onsets[name] = above
                else:
                    out[name] = float(x > thr) if thr is not None else x / scale
        except KeyError as e:
            raise KeyError(f"question row: the packet lacks the column {e} that the questions/features use "
                           f"(has {sorted(packet)})") from None
        if self.rhos:
            if "action" not in packet or "mu" not in packet:
                q = next(iter(self.rhos.values()))[0]
                raise PolicyError(f"question row: question '{q.name}' is about the target policy '{q.policy}' "
                                  f"(off-policy) but the packet has no action / mu (has {sorted(packet)})")
            raw, mu = packet["action"], float(packet["mu"])
            # an action code as the offline check (irobot.actions.check_actions) takes it: an integer, or a float
            # with an integer value; 0.7 is refused, not truncated to 0
            try:
                a = int(raw)
            except (TypeError, ValueError, OverflowError):
                a = None
            if a is None or isinstance(raw, (bool, np.bool_)) or a != raw:
                raise PolicyError(f"question row: action {raw!r} is not an action code (an integer "
                                  f"0..{len(next(iter(self.rhos.values()))[1]) - 1})")
            if not 0.0 < mu <= 1.0:
                raise PolicyError(f"question row: mu must be the probability of the action taken, in (0, 1], got "
                                  f"{mu!r}")
            for rc, (_, probs) in self.rhos.items():
                if not 0 <= a < len(probs):
                    raise PolicyError(f"question row: action {a} is not an action code (0..{len(probs) - 1})")
                out[rc] = float(probs[a]) / mu
        return out
