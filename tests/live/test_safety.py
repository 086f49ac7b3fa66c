"""The live safety gaps of issue 26, each against the virtual Create (a real ``sim.serve`` on a real pty, real
pyserial, a real MLflow sqlite store), each failing on the code before it:

* hazards are checked on every frame from the first one, whatever was last commanded (before the first drive
  command, after a Drive Direct 0 0);
* a stream whose frames lack the packets of the stop conditions is refused before the robot is driven, and a stream
  asked for without them is refused before anything is sent;
* a learner that falls behind the stream by more than ``max_backlog_s`` stops the robot; the session ends safely,
  every frame learned, and the decisions made late are logged as not sent (mu 1, the command in effect);
* the decisions made after a safety stop are logged as not sent (the command in effect, mu 1);
* an off-policy question without a closed-loop behaviour is refused before the robot is told anything.
"""
from __future__ import annotations

import re
import time

import numpy as np
import pandas as pd
import pytest
from live_helpers import STOP_TAIL, commands_tail, run_status

from gvf.topology import OnlineRun
from irobot.actions import STOP
from irobot.logs.oi import STREAM_PERIOD_S, scan_frames, sidecar_path
from transfer.live import link as link_mod
from transfer.live import session as session_mod
from transfer.live.control import decisions_path
from transfer.live.session import run_session


def _drives(vc) -> list:
    """The Drive Direct commands the virtual robot received that move a wheel."""
    return [c for c in vc.commands() if c["name"] == "drive_direct" and any(c["data"])]


def _frame_read_times(capture) -> np.ndarray:
    """Each frame's read time (seconds since the session's t0): the time of the read holding its last byte."""
    side = sidecar_path(capture).read_text().splitlines()[2:]
    offsets = np.array([int(x.split(",")[0]) for x in side])
    times = np.array([float(x.split(",")[1]) for x in side])
    scan = scan_frames(open(capture, "rb").read())
    return times[np.searchsorted(offsets, scan.starts + scan.lengths - 1, side="right") - 1]


def test_a_hazard_before_the_first_drive_command_stops_the_session(virtual_create, live_cfg):
    """The left bumper pressed in frames 5-7, while spin_constant stands still (its first second): the old reader
    checked hazards only while driving, so the robot then spun up with the bumper's frames unchecked."""
    vc = virtual_create("realtime=true", "faults.bump_after_frames=5", "faults.bump_frames=3")
    cfg = live_cfg("experiment=lightbump_transfer", "adviser=none", f"port={vc.port}", "duration_s=3",
                   "behaviour=spin_constant")
    end = run_session(cfg)
    vc.stop()
    assert (end.exit_code, end.status, run_status(end)) == (2, "FINISHED", "FINISHED"), end.reason
    assert end.reason == "safety stop: bump_left before any drive command (frame 5)"
    assert _drives(vc) == [] and commands_tail(vc) == STOP_TAIL  # never driven; stopped all the same
    assert end.summary["hazard_frame"] == 5


def test_a_hazard_after_drive_direct_0_0_stops_the_session(virtual_create, live_cfg, monkeypatch):
    """A schedule that spins for frames 0-19 and then sends Drive Direct 0 0; the bumper closes at frame 60 (the old
    reader had ``link.driving`` False after the 0 0 command and let it pass)."""
    def schedule(s, beh):
        n = int(np.ceil(s.duration_s / STREAM_PERIOD_S)) + 1
        out = np.zeros((n, 2))
        out[:20] = (50.0, -50.0)
        return out

    monkeypatch.setattr(session_mod, "_schedule", schedule)
    vc = virtual_create("realtime=true", "faults.bump_after_frames=60", "faults.bump_frames=3")
    cfg = live_cfg("experiment=lightbump_transfer", "adviser=none", f"port={vc.port}", "duration_s=3",
                   "behaviour=spin_constant")
    end = run_session(cfg)
    vc.stop()
    assert (end.exit_code, end.status) == (2, "FINISHED"), end.reason
    assert end.reason == "safety stop: bump_left while standing still (after Drive Direct 0 0) (frame 60)"
    drives = [c["data"] for c in vc.commands() if c["name"] == "drive_direct"]
    assert drives[0] != [0, 0, 0, 0] and drives[1:] == [[0, 0, 0, 0], [0, 0, 0, 0]]  # spin, 0 0, the stop's 0 0
    assert commands_tail(vc) == STOP_TAIL


def test_frames_without_the_stop_conditions_packets_are_refused_before_the_robot_is_driven(virtual_create, live_cfg,
                                                                                           monkeypatch):
    """The robot streams frames without packet 7 (bumps, wheel drops): as if it ignored that id.  The old reader read
    the absent bits as False and drove; now the first frame is refused, the robot never moves."""
    start_stream = link_mod.RobotLink.start_stream

    def without_7(self, ids, settle_s=0.1):
        return start_stream(self, [i for i in ids if i != 7], settle_s)

    monkeypatch.setattr(link_mod.RobotLink, "start_stream", without_7)
    vc = virtual_create("realtime=true")
    cfg = live_cfg("experiment=lightbump_transfer", "adviser=none", f"port={vc.port}", "duration_s=2",
                   "behaviour=spin_constant", "sim.behaviour.still_s=0")  # it would spin from the first frame
    end = run_session(cfg)
    vc.stop()
    assert (end.exit_code, end.status, run_status(end)) == (1, "FAILED", "FAILED"), end.reason
    assert "frame 0 carries packets [9, 10, 11, 12, 46, 47, 48, 49, 50, 51], without [7]" in end.reason, end.reason
    assert "bump_left" in end.reason and "control.live_stop_on" in end.reason
    assert _drives(vc) == [] and commands_tail(vc) == STOP_TAIL
    assert end.summary["frames"] == end.summary["steps"] > 0  # saved and learned all the same


def test_a_stream_asked_for_without_the_stop_conditions_packets_is_refused_before_anything_is_sent(virtual_create,
                                                                                                   live_cfg,
                                                                                                   monkeypatch):
    ids = session_mod.stream_packets
    monkeypatch.setattr(session_mod, "stream_packets", lambda cfg, drive: [i for i in ids(cfg, drive) if i < 9])
    vc = virtual_create("realtime=true")
    cfg = live_cfg("experiment=lightbump_transfer", "adviser=none", f"port={vc.port}", "duration_s=1",
                   "behaviour=spin_constant")
    with pytest.raises(ValueError, match=r"control.live_stop_on: .*cliff_left.* packets \[9, 10, 11, 12\]"):
        run_session(cfg)
    time.sleep(0.3)
    vc.stop()
    assert vc.commands() == []


def _slow_steps(monkeypatch, step_s: float) -> None:
    step = OnlineRun.step

    def slow(self, values=None):
        end = time.perf_counter() + step_s
        while time.perf_counter() < end:
            pass
        return step(self, values)

    monkeypatch.setattr(OnlineRun, "step", slow)


def test_a_learner_backlog_beyond_the_bound_stops_the_robot_and_flags_late_decisions(virtual_create, live_cfg,
                                                                                     monkeypatch):
    """The closed loop (wander) with its learner at 40 ms a step (the stream brings a frame every 15 ms): with
    max_backlog_s=0.5 (34 frames) it falls that far behind within about a second; the robot is stopped, the frames
    drained and every one learned; decisions made after the next frame had arrived are logged as not sent."""
    _slow_steps(monkeypatch, 0.040)
    vc = virtual_create("realtime=true", "arena=box_room")
    cfg = live_cfg("experiment=reflex_control", "adviser=none", "reflex=none", "behaviour=wander",
                   f"port={vc.port}", "duration_s=20", "max_backlog_s=0.5")
    end = run_session(cfg)
    stats = vc.stop()
    s = end.summary
    assert (end.exit_code, end.status, run_status(end)) == (2, "FINISHED", "FINISHED"), end.reason
    m = re.match(r"safety stop: the learner fell (\d+) frames behind the stream \(more than max_backlog_s: 34 "
                 r"frames\)", end.reason)
    assert m and 35 <= int(m.group(1)) <= 40, end.reason
    assert s["max_backlog_bound_frames"] == 34 and s["max_backlog_frames"] >= 35
    assert s["duration_s"] < 5  # stopped long before duration_s=20
    assert commands_tail(vc) == STOP_TAIL
    assert s["frames"] == s["steps"] == stats["frames_sent"]  # every frame learned after the stop
    dec = pd.read_csv(decisions_path(s["capture"]))
    assert len(dec) == s["steps"]
    late = dec["late"] == 1
    assert late.sum() >= 20, int(late.sum())  # the learner lagged: most decisions came after the next frame
    assert (dec.loc[late, "sent"] == 0).all() and (dec.loc[late, "mu"] == 1.0).all()
    assert s["control"]["decisions_late"] == int(late.sum())


def test_decisions_made_after_a_safety_stop_are_logged_as_not_sent(virtual_create, live_cfg, monkeypatch):
    """A closed loop whose learner lags (40 ms a step) when the bumper closes (frame 40, a stop condition here): the
    reader stops the robot at once, and the loop then decides on the ~25 frames still queued.  None of those decisions
    reached the robot: their rows carry the command in effect when the next frame was read, with mu 1, not sent (the
    old log said what the behaviour decided, with its mu)."""
    _slow_steps(monkeypatch, 0.040)
    vc = virtual_create("realtime=true", "arena=box_room", "faults.bump_after_frames=40", "faults.bump_frames=3")
    cfg = live_cfg("experiment=reflex_control", "adviser=none", "reflex=none", "behaviour=wander",
                   f"port={vc.port}", "duration_s=10", "max_backlog_s=5",
                   "control.live_stop_on=[bump_left,bump_right,cliff_left,cliff_right]")
    end = run_session(cfg)
    vc.stop()
    s = end.summary
    assert end.exit_code == 2 and end.reason == "safety stop: bump_left while driving (frame 40)", end.reason
    dec = pd.read_csv(decisions_path(s["capture"]))
    assert len(dec) == s["steps"] == s["frames"]
    read = _frame_read_times(s["capture"])[:len(dec)]
    decided = read + dec["latency_ms"].to_numpy() / 1e3  # when each decision was made (seconds since t0)
    after = dec[decided > s["stop_written_at_s"] + 0.002]
    assert len(after) >= 10, len(after)
    assert (after["sent"] == 0).all() and (after["mu"] == 1.0).all() and (after["wrote"] == 0).all()
    assert (after["decided_mu"] < 1.0).any()  # the loop went on deciding, with its own probabilities
    assert after["action"].iloc[-1] == STOP  # the last one: no frame followed it, the robot was stopped
    not_sent = dec["sent"] == 0
    assert (dec.loc[not_sent, "mu"] == 1.0).all()
    assert (dec.loc[~not_sent, ["action", "mu"]].to_numpy() == dec.loc[~not_sent, ["decided_action",
                                                                                    "decided_mu"]].to_numpy()).all()


@pytest.mark.parametrize("behaviour", ["spin_constant", None])
def test_an_off_policy_question_without_a_closed_loop_is_refused_before_the_robot_starts(virtual_create, live_cfg,
                                                                                         behaviour):
    """reflex_control's question is about the target policy ``forward``: it needs the action and mu of every
    transition, which only a closed-loop behaviour logs (the old session started the robot and failed at the first
    batch of frames)."""
    vc = virtual_create("realtime=true")
    cfg = live_cfg("experiment=reflex_control", "adviser=none", "reflex=none", f"port={vc.port}", "duration_s=2",
                   *([f"behaviour={behaviour}"] if behaviour else []))
    with pytest.raises(ValueError, match=r"transfer.questions\[0\].policy: question 'bump_fwd' is about the target "
                                         r"policy 'forward' \(off-policy\)"):
        run_session(cfg)
    time.sleep(0.3)
    vc.stop()
    assert vc.commands() == []


def test_the_set_up_is_out_of_the_garbage_collectors_reach_while_the_stream_plays(virtual_create, live_cfg,
                                                                               monkeypatch):
    """A full collection over a live process's set-up (MLflow, Hydra, pandas, the advisers: ~0.5 M objects) holds
    every thread for ~0.3 s -- the reader's safety stop too (seen as 0.29-0.37 s learning steps in live sessions).
    The session freezes them (gc.freeze) before the reader starts, and unfreezes at the end."""
    import gc

    from transfer.live.reader import StreamReader

    seen = {}
    start = StreamReader.start

    def spy(self):
        seen["frozen"] = gc.get_freeze_count()
        return start(self)

    monkeypatch.setattr(StreamReader, "start", spy)
    vc = virtual_create("realtime=false")
    cfg = live_cfg("experiment=lightbump_transfer", "adviser=none", f"port={vc.port}", "duration_s=0.5")
    end = run_session(cfg)
    vc.stop()
    assert end.exit_code == 0, end.reason
    assert seen["frozen"] > 100_000  # the set-up's objects, not traversed by the collections during the stream
    assert gc.get_freeze_count() == 0  # unfrozen once the session ended
