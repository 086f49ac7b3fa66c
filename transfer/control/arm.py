"""The arm's topology for a closed loop, from the signal names alone: a loop that learns packet by packet has no log
to take ranges from, so every feature signal needs a range (given, from the log schema, or a derived signal's), and
the learning table's columns are those ``question_table`` makes of a packet: the feature signals, the cumulants and,
for off-policy questions, ``rho/<policy>`` (the packets carry ``action`` and ``mu``)."""
from __future__ import annotations

import numpy as np
import pandas as pd

from irobot.logs.schema import FIELDS
from transfer.sim2real import arm_topology, question_table
from transfer.sim2real.questions import signal_sources

__all__ = ["learning_columns", "packet_columns", "control_topology"]


def packet_columns(questions, features) -> list[str]:
    """The packet columns the learning row reads (derived signals by their sources), plus ``action`` and ``mu``."""
    names = [s.name for s in features.signals] + [q.target for q in questions]
    cols = [c for n in names for c in signal_sources(n)]
    return list(dict.fromkeys(cols + ["action", "mu"]))


def learning_columns(questions, features, source: str = "closed-loop set-up") -> tuple[list, dict]:
    """(learning-table columns, ranges) of packets carrying the questions' and features' signals."""

    for q in questions:
        f = FIELDS.get(q.target)
        if q.threshold is None and (f is None or f.low is None or f.high is None):
            raise ValueError(f"transfer.questions: '{q.name}' target '{q.target}' has no range in the log schema and "
                             f"no threshold; a closed loop learns packet by packet and has no log to take it from")
    zeros = pd.DataFrame({c: np.zeros(2) for c in packet_columns(questions, features)})
    zeros["mu"] = 1.0
    table, ranges = question_table(zeros, questions, features, source)
    return list(table), ranges


def control_topology(inputs, advisers: list, bank=None):
    """:func:`transfer.sim2real.arm_topology` over :func:`learning_columns` (an ``ArmTopology``)."""
    columns, ranges = learning_columns(inputs.questions, inputs.features)
    return arm_topology(inputs, columns, ranges, advisers, bank)
