"""The offline replay of a closed-loop live session: its capture (``.oi`` + ``.oi.times.csv``: the frames, as the
offline OI reader finds them) and its decisions (``.oi.decisions.csv``: per frame the action and mu sent for the
transition it begins, who decided, whether the reflex fired; ``transfer.live.control``) give the closed-loop log --
frame k with the action and mu sent after frame k-1 (frame 0: ``stop``, mu = 1), what the live GVFs learned from --
which :meth:`ControlLoop.replay` relearns packet by packet, checking each firing decision."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from irobot.actions import STOP
from irobot.logs import load_log
from irobot.logs.loader import EXTENSIONS

__all__ = ["closed_loop_log", "replay_capture"]


def _decisions(capture: Path) -> pd.DataFrame:
    path = capture.with_name(capture.name + ".decisions.csv")
    if not path.is_file():
        raise FileNotFoundError(f"{capture}: no decisions file {path.name} beside it: it is not the capture of a "
                                f"closed-loop session (transfer.live with behaviour=wander)")
    dec = pd.read_csv(path)
    if not np.array_equal(dec["frame"].to_numpy(), np.arange(len(dec))):
        raise ValueError(f"{path}: frames are not 0, 1, 2, ... in order")
    return dec


def closed_loop_log(capture: str | Path) -> tuple[list, pd.DataFrame]:
    """``(packets, decisions)``: the capture's frames that were decided on, as rows carrying the logged ``action``
    and ``mu`` of the transition into them, and the decisions table."""

    capture = Path(capture)
    table, _ = load_log(capture, format="oi")
    dec = _decisions(capture)
    if len(dec) > len(table):
        raise ValueError(f"{capture}: {len(dec)} decisions but only {len(table)} frames in the capture")
    table = table.iloc[:len(dec)].reset_index(drop=True)  # frames captured after the last step learned: not decided
    action = np.concatenate([[STOP], dec["action"].to_numpy()[:-1]]).astype(np.int64)
    mu = np.concatenate([[1.0], dec["mu"].to_numpy(dtype=np.float64)[:-1]])
    rows = table.to_dict("records")
    for r, a, m in zip(rows, action, mu):
        r["action"], r["mu"] = int(a), float(m)
    return rows, dec


def replay_capture(loop, capture: str | Path) -> tuple[np.ndarray, pd.DataFrame]:
    """Replay a closed-loop capture through ``loop`` (a fresh :class:`ControlLoop` over the session's topology and
    learners, with its reflex); returns the replayed predictions and the decisions.  Raises
    :class:`transfer.control.ReplayMismatch` if a firing decision differs."""
    rows, dec = closed_loop_log(capture)
    Y = loop.replay(rows, dec["by"].to_numpy(), dec["fired"].to_numpy().astype(bool))
    return Y, dec
