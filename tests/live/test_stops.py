"""How a live session ends when things go wrong at the wrong time (a real ``sim.serve`` on a real pty, real pyserial,
a real MLflow sqlite store): a hazard while the learner is far behind, a signal during the clean-up, a learning error
during the drain, and the capture such a session leaves, read back by ``python -m transfer.logs``.

The learner is slowed (or broken) on purpose by patching :meth:`gvf.topology.OnlineRun.step` in-process: a
busy wait that holds the interpreter, the worst case for a reader thread.  Latencies are measured on both ends: on the
client (the time the hazard frame was read vs the time Drive Direct 0 0 was written, in the summary) and on the
server (the packet index of the bump frame vs that of the stop command, one packet = 15 ms of wall clock).
"""
from __future__ import annotations

import hashlib
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from live_helpers import ROOT, STOP_TAIL, commands_tail, replay, run_status, wait_for
from mlflow.tracking import MlflowClient

from gvf.topology import OnlineRun
from irobot.logs.oi import STREAM_PERIOD_S, scan_frames, sidecar_path
from transfer.live.session import predictions_path, run_session

BUMP_FRAME = 40


def _slow_steps(monkeypatch, step_s: float, fail_after_stop: bool = False) -> dict:
    """Every learning step busy-waits ``step_s`` (holding the interpreter).  ``fail_after_stop``: the second step of
    the first batch (:meth:`LiveLearner.learn` call) begun after the robot was told to stop raises -- so the batch that
    fails has a row learned before the error.  Returns the counts: the steps that returned, ..."""
    from transfer.live import learner as learner_mod
    from transfer.live import link as link_mod

    seen = {"returned": 0, "stopped": False, "in_batch": 0, "armed": False}
    step, learn = OnlineRun.step, learner_mod.LiveLearner.learn
    safe_stop = link_mod.RobotLink.safe_stop

    def slow(self, values=None):
        end = time.perf_counter() + step_s
        while time.perf_counter() < end:
            pass
        if seen["armed"] and seen["in_batch"] == 1:
            seen["armed"] = False
            raise RuntimeError("injected learning failure")
        y = step(self, values)
        seen["returned"] += 1
        seen["in_batch"] += 1
        return y

    def learn_batch(self, frames, *args, **kwargs):
        seen["in_batch"] = 0
        if fail_after_stop and seen["stopped"] and "failed" not in seen and len(frames) >= 2:
            seen["armed"], seen["failed"] = True, len(frames)
        return learn(self, frames, *args, **kwargs)

    def stop_and_note(self):
        seen["stopped"] = True
        return safe_stop(self)

    monkeypatch.setattr(OnlineRun, "step", slow)
    monkeypatch.setattr(learner_mod.LiveLearner, "learn", learn_batch)
    monkeypatch.setattr(link_mod.RobotLink, "safe_stop", stop_and_note)
    return seen


def _received_stop(vc) -> bool:
    try:
        return any(c["name"] == "stop" for c in vc.commands())
    except (OSError, ValueError):  # not written yet, or a line half written
        return False


def test_a_bump_stops_the_robot_within_a_frame_period_however_far_behind_learning_is(virtual_create, live_cfg,
                                                                                  monkeypatch):
    """A learner at 50 ms a step (3.3x slower than the stream) falls ~30 frames behind by the bump frame; the stop
    must still leave within one frame period of the bump frame's arrival.  (The old loop checked the bits after
    learning the whole read: its latency was the backlog's learning time, here > 1 s.)"""
    seen = _slow_steps(monkeypatch, 0.050)
    vc = virtual_create("realtime=true", f"faults.bump_after_frames={BUMP_FRAME}")
    cfg = live_cfg("experiment=lightbump_transfer", "adviser=none", f"port={vc.port}", "duration_s=20",
                   "behaviour=spin_constant", "sim.behaviour.still_s=0.15")  # drives from frame 10 on
    end = run_session(cfg)
    stats = vc.stop()
    s = end.summary
    assert (end.exit_code, end.status, run_status(end)) == (2, "FINISHED", "FINISHED"), end.reason
    assert end.reason == f"safety stop: bump_left while driving (frame {BUMP_FRAME})"
    assert stats["bump_packets"] and stats["frames_dropped_port_full"] == 0
    # server: the stop came in within a few packets of the bump frame (15 ms each; the pty and the scheduler add some)
    stop = next(c for c in vc.commands() if c["name"] == "drive_direct" and c["data"] == [0, 0, 0, 0])
    assert stop["packet"] - stats["bump_packets"][0] <= 3, (stop["packet"], stats["bump_packets"])
    assert commands_tail(vc) == STOP_TAIL
    # client: the stop was written within one frame period of reading the hazard frame
    assert s["hazard_frame"] == BUMP_FRAME
    assert 0 <= s["hazard_to_stop_ms"] <= STREAM_PERIOD_S * 1e3, s["hazard_to_stop_ms"]
    assert s["stop_written_at_s"] - s["hazard_read_at_s"] == pytest.approx(s["hazard_to_stop_ms"] / 1e3)
    assert s["hazard_to_stop_flushed_ms"] >= s["hazard_to_stop_ms"]
    # the learner really was far behind when the bump came, and caught up afterwards: every frame learned
    assert s["max_backlog_frames"] >= 10
    assert s["frames"] == s["steps"] == stats["frames_sent"] == seen["returned"] - 2  # 2: warm-up
    # the predictions, learned in catch-up batches, are the offline replay's: to rounding, since a batch's chunked
    # update sums in another order than the replay's chunks (seen: 1.0e-12 on a value of 0.23 after 38 steps); a
    # frame learned twice or skipped moves them by far more than 1e-9
    live = pd.read_parquet(predictions_path(s["capture"]))
    names, Y = replay(cfg, Path(s["capture"]))
    np.testing.assert_allclose(live[[f"pred/{n}" for n in names]].to_numpy(), Y, rtol=0, atol=1e-9)


@pytest.mark.slow  # 14 s: a realtime session killed twice
def test_sigterm_during_the_clean_up_is_deferred_until_everything_is_saved(virtual_create, tmp_path, live_root, env):
    """SIGTERM while the session drains the port after ``duration_s``: the stop, the drain, the saving all happen;
    then it ends 143 / KILLED, saying what happened."""
    vc = virtual_create("realtime=true")
    capture = tmp_path / "term.oi"
    out_log, err_log = tmp_path / "live.out", tmp_path / "live.err"
    with open(out_log, "w") as out, open(err_log, "w") as err:
        proc = subprocess.Popen(
            [sys.executable, "-m", "transfer.live", "experiment=lightbump_transfer", "adviser=none",
             f"port={vc.port}", f"out={capture}", f"paths.root={live_root}", "behaviour=spin_constant",
             "duration_s=1", "drain_s=1.5"], cwd=ROOT, stdout=out, stderr=err, text=True, env=env)
    try:
        # the server has received the Stop: the session is draining the port (for drain_s = 1.5 s)
        wait_for(lambda: _received_stop(vc) or proc.poll() is not None, 60, "the live session to stop the robot")
        assert proc.poll() is None, err_log.read_text()[-3000:]
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    stats = vc.stop()
    out = out_log.read_text()
    assert proc.returncode == 143, err_log.read_text()[-3000:]
    assert "live: duration_s=1 reached; then SIGTERM during the clean-up, deferred until the motors were stopped " \
           "and everything was saved." in out, out[-2000:]
    assert "during set-up" not in out and "robot stopped; draining the port" in out
    summary = json.loads(Path(str(capture) + ".summary.json").read_text())
    assert (summary["status"], summary["exit_code"]) == ("KILLED", 143)
    assert summary["signals"] == [["SIGTERM", "clean-up"]]
    assert commands_tail(vc) == STOP_TAIL
    # everything saved, nothing lost: the drain ran to its end, every frame is in the capture and learned
    assert summary["frames"] == summary["steps"] == stats["frames_sent"] == scan_frames(capture.read_bytes()).n_frames
    assert len(pd.read_parquet(predictions_path(capture))) == summary["steps"]
    assert Path(str(capture) + ".config.yaml").exists() and sidecar_path(capture).exists()
    assert MlflowClient(summary["tracking_uri"]).get_run(summary["mlflow_run_id"]).info.status == "KILLED"


def test_a_learning_error_during_the_drain_saves_everything_and_fails_the_run(virtual_create, live_cfg,
                                                                            monkeypatch):
    """The learner lags (50 ms steps: a third of the stream's rate, so frames queue up even when a loaded machine
    slows the reader too); the second step of a batch learned after the stop raises: the capture, the predictions up
    to that step (the failing batch's first row included), the config and the summary are saved, MLflow says
    FAILED."""
    seen = _slow_steps(monkeypatch, 0.05, fail_after_stop=True)
    vc = virtual_create("realtime=true")
    cfg = live_cfg("experiment=lightbump_transfer", "adviser=none", f"port={vc.port}", "duration_s=0.6",
                   "behaviour=spin_constant")
    end = run_session(cfg)
    stats = vc.stop()
    s = end.summary
    assert (end.exit_code, end.status, run_status(end)) == (1, "FAILED", "FAILED"), end.reason
    assert end.reason.startswith("error: RuntimeError: injected learning failure"), end.reason
    assert seen["failed"] >= 2 and not seen["armed"]  # it failed in a batch of >= 2 frames, at its second step
    assert commands_tail(vc) == STOP_TAIL  # the robot was stopped first (the error came after the stop)
    capture = Path(s["capture"])
    assert s["frames"] == stats["frames_sent"] == scan_frames(capture.read_bytes()).n_frames
    # the steps that returned before the error, every one saved: the failing batch's first rows included
    learned = seen["returned"] - 2  # 2: warm-up
    assert s["steps"] == learned < s["frames"]
    live = pd.read_parquet(predictions_path(capture))
    assert len(live) == learned
    names, Y = replay(cfg, capture)
    # to rounding, as in the test above
    np.testing.assert_allclose(live[[f"pred/{n}" for n in names]].to_numpy(), Y[:learned], rtol=0, atol=1e-9)
    assert Path(str(capture) + ".config.yaml").exists()
    saved = json.loads(Path(str(capture) + ".summary.json").read_text())
    assert saved["status"] == "FAILED" and "injected learning failure" in saved["reason"]
    client = MlflowClient(s["tracking_uri"])
    run = client.get_run(s["mlflow_run_id"])
    assert "injected learning failure" in run.data.tags["stop_reason"]
    arts = {a.path for a in client.list_artifacts(run.info.run_id)}
    assert {"capture.oi", "capture.oi.times.csv", "capture.oi.predictions.parquet", "traceback.txt"} <= arts


def test_a_live_capture_converts_with_the_default_policy(virtual_create, live_cfg, tmp_path, env):
    """`python -m transfer.logs convert/inspect` on a capture of transfer.live: every frame a time of its own,
    strictly increasing; the last frame of each read at the read's receive time; the sidecar as written."""
    vc = virtual_create("realtime=false")  # as fast as the reader reads: reads of several frames
    cfg = live_cfg("experiment=lightbump_transfer", "adviser=none", f"port={vc.port}", "duration_s=1")
    end = run_session(cfg)
    vc.stop()
    capture = Path(end.summary["capture"])
    side = sidecar_path(capture)
    before = hashlib.sha256(side.read_bytes()).hexdigest()
    lines = side.read_text().splitlines()
    assert lines[1] == "byte_offset,t"
    offsets = np.array([int(x.split(",")[0]) for x in lines[2:]])
    received = np.array([float(x.split(",")[1]) for x in lines[2:]])
    data = capture.read_bytes()
    scan = scan_frames(data)
    read_of = np.searchsorted(offsets, scan.starts + scan.lengths - 1, side="right") - 1
    per_read = np.bincount(read_of)
    assert per_read.max() >= 2, "no read held two frames: this capture cannot test the spreading"
    out = tmp_path / "capture.parquet"
    for args in (["convert", "--format", "oi", str(capture), str(out)], ["inspect", "--format", "oi", str(capture)]):
        r = subprocess.run([sys.executable, "-m", "transfer.logs", *args], cwd=ROOT, env=env, capture_output=True,
                           text=True)
        assert r.returncode == 0, (args[0], r.stdout[-2000:], r.stderr[-2000:])
        assert "duplicate_timestamp" not in r.stdout + r.stderr
    table = pd.read_parquet(out)
    t = table["t"].to_numpy()
    assert len(t) == scan.n_frames == end.summary["frames"]
    assert (np.diff(t) > 0).all()
    last_of_read = np.r_[read_of[1:] != read_of[:-1], True]
    np.testing.assert_array_equal(t[last_of_read], received[read_of[last_of_read]])
    assert (t <= received[read_of]).all()
    assert hashlib.sha256(side.read_bytes()).hexdigest() == before  # the sidecar is read, never rewritten


def test_ctrl_c_ends_the_stream_and_a_second_one_during_the_clean_up_is_deferred(virtual_create, live_cfg):
    """In-process (the handlers are the session's): a SIGINT during the stream stops it (0, FINISHED); a second one,
    sent once the robot is stopped and the port drains, changes nothing but the message."""
    import os
    import threading

    vc = virtual_create("realtime=true")
    cfg = live_cfg("experiment=lightbump_transfer", "adviser=none", f"port={vc.port}", "duration_s=30",
                   "drain_s=1.0")

    def interrupt():
        wait_for(lambda: Path(cfg.out).exists() and Path(cfg.out).stat().st_size > 21 * 30, 180, "frames")
        os.kill(os.getpid(), signal.SIGINT)
        wait_for(lambda: _received_stop(vc), 10, "the stop")
        os.kill(os.getpid(), signal.SIGINT)

    t = threading.Thread(target=interrupt, daemon=True)
    t.start()
    end = run_session(cfg)
    t.join(10)
    stats = vc.stop()
    s = end.summary
    assert (end.exit_code, end.status, run_status(end)) == (0, "FINISHED", "FINISHED"), end.reason
    assert end.reason == ("stopped by Ctrl-C (SIGINT); then SIGINT during the clean-up, deferred until the motors "
                          "were stopped and everything was saved")
    assert s["signals"] == [["SIGINT", "stream"], ["SIGINT", "clean-up"]]
    assert commands_tail(vc) == STOP_TAIL
    assert s["frames"] == s["steps"] == stats["frames_sent"] == len(pd.read_parquet(predictions_path(s["capture"])))
