"""The questions of a transfer run and the learning table of a log: the feature signals as they are, and one cumulant
column per question (``target / scale``, or ``target > threshold`` as 0/1 for a boolean question)."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import List, Optional, Sequence

import numpy as np

from ..topology import FeaturesDef, GroupDef

__all__ = ["Question", "question_column", "question_groups", "question_table"]


@dataclass
class Question:
    """One prediction target, asked at several timescales (also the schema of ``transfer.questions`` entries)."""

    name: str = ""
    target: str = ""  # a log column
    timescales: List[float] = field(default_factory=list)  # steps
    scale: float = 1.0  # cumulant = target / scale (e.g. 4095: a 0-4095 signal normalised to [0, 1])
    threshold: Optional[float] = None  # when set: cumulant = 1 if target > threshold else 0 (a boolean question)


def question_column(q: Question) -> str:
    """The learning-table column that holds question ``q``'s cumulant."""
    return f"q/{q.name}"


def question_groups(questions: Sequence[Question], prefix: str = "") -> list[GroupDef]:
    """One GVF group per question (its cumulant column, its timescales); group names ``<prefix><question>``."""
    return [GroupDef(f"{prefix}{q.name}", question_column(q), list(q.timescales)) for q in questions]


def question_table(log_table, questions: Sequence[Question], features: FeaturesDef, source: str) -> tuple[dict, dict]:
    """The learning table (feature signals + one cumulant column per question) and the ranges of its columns."""
    from transfer.logs.schema import FIELDS, LogFormatError

    cols = list(log_table.columns)
    need = [s.name for s in features.signals] + [q.target for q in questions]
    missing = sorted({n for n in need if n not in cols})
    if missing:
        raise LogFormatError(f"{source}: lacks the column(s) {missing} that the transfer questions/features use "
                             f"(has {cols})")
    table, ranges = {}, {}
    for s in features.signals:
        table[s.name] = log_table[s.name].to_numpy(dtype=np.float64)
        f = FIELDS.get(s.name)
        lo = s.low if s.low is not None else (f.low if f is not None and f.low is not None else None)
        hi = s.high if s.high is not None else (f.high if f is not None and f.high is not None else None)
        if lo is None or hi is None:
            raise ValueError(f"transfer.features: signal '{s.name}' has no range in the log schema; give low and high")
        ranges[s.name] = (float(lo), float(hi))
    for q in questions:
        x = log_table[q.target].to_numpy(dtype=np.float64)
        name = question_column(q)
        if q.threshold is not None:
            table[name] = (x > q.threshold).astype(np.float64)
            ranges[name] = (0.0, 1.0)
        else:
            table[name] = x / q.scale
            f = FIELDS.get(q.target)
            lo = f.low / q.scale if f is not None and f.low is not None else float(np.min(table[name]))
            hi = f.high / q.scale if f is not None and f.high is not None else float(np.max(table[name]))
            ranges[name] = (float(lo), float(hi))
    return table, ranges
