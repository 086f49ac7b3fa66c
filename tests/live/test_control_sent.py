"""The closed loop live logs the action and mu the robot was SENT for each transition, with a flag where the decision
was not sent (:class:`transfer.live.control.ControlLearner`), checked against a reference written differently: the
robot's side of the port -- the wheel speeds in effect when each frame was read, decoded from the bytes written --
mapped back to actions.

A stub loop decides from a script; a fake link writes at the times of a fake clock, refuses after its safety stop
(whose Drive Direct 0 0 is in its byte log like any other command); frames are "read" at given times: some decisions
come after the next frame was read (the learner lags), some after the stop.
"""
from __future__ import annotations

import struct

import numpy as np
import pandas as pd
import pytest

from irobot.actions import BACKWARD, FORWARD, STOP, TURN_LEFT, TURN_RIGHT
from irobot.oi import commands as oc
from transfer.control.loop import Decision
from transfer.live.control import DECISION_COLUMNS, ControlLearner

WHEELS = {FORWARD: (200.0, 200.0), BACKWARD: (-150.0, -150.0), TURN_LEFT: (-150.0, 150.0),
          TURN_RIGHT: (150.0, -150.0), STOP: (0.0, 0.0)}
ACTION_OF = {w: a for a, w in WHEELS.items()}


class Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


class FakeLink:
    """Writes Drive Direct bytes at the clock's time; after :meth:`safe_stop` (Drive Direct 0 0) refuses."""

    def __init__(self, clock: Clock):
        self.clock, self.sent, self.stopped, self.stop_written_at = clock, [], False, None

    def drive_direct(self, left, right):
        if self.stopped:
            return None
        self.clock.t += 0.0001  # a write takes a little time
        self.sent.append((self.clock.t, oc.drive_direct(right, left)))
        return self.clock.t

    def safe_stop(self, at: float):
        self.stopped, self.stop_written_at = True, at
        self.sent.append((at, oc.drive_direct(0, 0)))


class Record:
    def __init__(self, n_gvf):
        self.Y, self.n = np.zeros((1000, n_gvf)), 0


class StubLoop:
    """Decides ``script[k]`` on frame k (at the clock's time: the frame's read, or the previous step's end, plus the
    step's work) and records the row it was given (what the GVFs learn from) and when it decided."""

    names = ["g"]
    topology = None

    def __init__(self, script, clock, work_s):
        self.script, self.clock, self.work_s = script, clock, work_s
        self.record, self.rows, self.decided_at = Record(1), [], []

    def step(self, row):
        k = len(self.rows)
        self.rows.append(dict(row))
        self.clock.t = max(self.clock.t, row["_read"]) + self.work_s[k]
        self.decided_at.append(self.clock.t)
        self.record.n = k + 1
        a, mu = self.script[k]
        left, right = WHEELS[a]
        return Decision(a, mu, 0, False, 0.0, left, right)

    def warm_up(self):
        pass


def reference(link: FakeLink, script, read_at, decided_at):
    """Per frame k >= 1, the transition k-1 -> k from the robot's side: the wheels in effect at frame k's read are
    those of the last Drive Direct in the port's byte log written before it (none: standing still).  That is decision
    k-1 (with its mu, sent) when the wheels are its own and it was decided before frame k was read and before the
    safety stop; else the action of those wheels, forced (mu 1, not sent)."""
    stop_at = link.stop_written_at if link.stop_written_at is not None else np.inf
    timeline = [(t, struct.unpack(">hh", cmd[1:5])) for t, cmd in link.sent]  # (time, (right, left))
    out = []
    for k in range(1, len(read_at)):
        right, left = 0, 0
        for t, (r, l_) in timeline:
            if t < read_at[k]:
                right, left = r, l_
        wheels = (float(left), float(right))
        a, mu = script[k - 1]
        if wheels == WHEELS[a] and decided_at[k - 1] < min(read_at[k], stop_at):
            out.append((a, mu, 1))
        else:
            out.append((ACTION_OF[wheels], 1.0, 0))
    return out


def _script(rng, n):
    actions = [FORWARD, BACKWARD, TURN_LEFT, TURN_RIGHT, STOP]
    script, a = [], FORWARD
    for _ in range(n):
        if rng.random() < 0.2:
            a = actions[rng.integers(len(actions))]
        script.append((a, float(rng.choice([1.0, 0.5, 0.95, 0.05]))))
    return script


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_logged_action_and_mu_are_what_was_sent(tmp_path, seed):
    rng = np.random.default_rng(seed)
    n, stop_frame = 400, 300
    script = _script(rng, n)
    # frames every 15 ms, in reads of 1-3 frames (a read's frames share its time)
    read_at, t = [], 0.0
    while len(read_at) < n:
        m = int(rng.integers(1, 4))
        t += 0.015 * m
        read_at += [t] * m
    read_at = np.array(read_at[:n])
    work = np.where(rng.random(n) < 0.1, 0.04, 0.002)  # a step of 40 ms now and then: the learner lags
    clock = Clock()
    link = FakeLink(clock)
    loop = StubLoop(script, clock, work)
    path = tmp_path / "d.csv"
    learner = ControlLearner(loop, link, 0.015, path, clock=clock)
    frames = pd.DataFrame({"_read": read_at, "bump_left": 0, "bump_right": 0})
    for lo in range(0, n, 25):  # batches, as the session hands them over
        if lo == stop_frame:  # the reader's safety stop, after frame 300 was read (and after every write so far)
            link.safe_stop(max(clock.t, read_at[stop_frame]) + 0.001)
        learner.learn(frames.iloc[lo:lo + 25], read_at=read_at[lo:lo + 25])
    learner.close()
    dec = pd.read_csv(path)
    assert tuple(dec.columns) == DECISION_COLUMNS and len(dec) == n
    assert all(dec[c].dtype.kind in "if" for c in dec.columns)  # numbers only
    ref = reference(link, script, read_at, loop.decided_at)
    got = [(int(a), float(m), int(s)) for a, m, s in zip(dec["action"], dec["mu"], dec["sent"])]
    assert got[:-1] == ref
    # the rows the GVFs learned from carry the same; frame 0: the robot was told nothing yet
    assert (loop.rows[0]["action"], loop.rows[0]["mu"]) == (STOP, 1.0)
    assert [(r["action"], r["mu"]) for r in loop.rows[1:]] == [(a, m) for a, m, _ in ref]
    # the decisions as decided are kept beside them
    assert [(int(a), float(m)) for a, m in zip(dec["decided_action"], dec["decided_mu"])] == script
    # there were late decisions and decisions after the stop, flagged not sent
    after = np.flatnonzero(read_at[1:] > link.stop_written_at)
    assert len(after) > 50 and all(got[k] == (STOP, 1.0, 0) for k in after)
    assert dec["late"].sum() > 5 and (dec.loc[dec["late"] == 1, "sent"] == 0).all()
    sent = dec["sent"] == 1
    assert (dec.loc[sent, "action"] == dec.loc[sent, "decided_action"]).all()
    assert learner.stats()["decisions_not_sent"] == int((~sent).sum())
    assert learner.stats()["decisions_late"] == int(dec["late"].sum())
    # the last decision: no frame followed it, and the robot had been stopped
    assert got[-1] == (STOP, 1.0, 0)


def test_without_read_times_every_decision_counts_as_in_time(tmp_path):
    clock = Clock()
    link = FakeLink(clock)
    script = [(FORWARD, 0.9), (TURN_LEFT, 0.5), (TURN_LEFT, 1.0), (FORWARD, 1.0)]
    loop = StubLoop(script, clock, [0.001] * 4)
    learner = ControlLearner(loop, link, 0.015, tmp_path / "d.csv", clock=clock)
    learner.learn(pd.DataFrame({"_read": [0.0] * 4}))
    learner.close()
    assert [(r["action"], r["mu"]) for r in loop.rows] == [(STOP, 1.0), (FORWARD, 0.9), (TURN_LEFT, 0.5),
                                                           (TURN_LEFT, 1.0)]
    dec = pd.read_csv(tmp_path / "d.csv")
    assert dec["sent"].tolist() == [1, 1, 1, 1] and dec["latency_ms"].isna().all()
