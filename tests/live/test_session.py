"""Live sessions against the virtual Create (a real ``sim.serve`` process on a real pty, real pyserial, a real MLflow
sqlite store): counts on both ends, replay of the capture, and the faults (silence, garbage, the port gone, SIGTERM).

The server counts the frames it wrote whole to the pty; the live side counts the frames its parser accepted -- two
independent counts that must agree.  The replay is the offline path (``load_log`` of the capture through the
``oi_stream`` mapping, ``question_table``, ``arm_topology``, ``Topology.run``), not the live code.
"""
from __future__ import annotations

import json
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from live_helpers import ROOT, STOP_TAIL, commands_tail, replay, run_status, wait_for
from mlflow.tracking import MlflowClient

from irobot.logs.oi import scan_frames
from transfer.live.session import predictions_path, run_session

LIGHT_BUMPS = [46, 47, 48, 49, 50, 51]


def test_live_session_counts_match_and_the_capture_replays_to_the_same_predictions(virtual_create, live_cfg, tmp_path):
    vc = virtual_create("realtime=true")
    cfg = live_cfg("experiment=lightbump_transfer", "adviser=frozen", f"port={vc.port}", "duration_s=2",
                   "behaviour=spin_constant")
    end = run_session(cfg)
    stats = vc.stop()
    s = end.summary
    assert (end.exit_code, end.status, run_status(end)) == (0, "FINISHED", "FINISHED"), end.reason
    # frames: the server's count of frames written whole == the live parser's count == rows learned
    assert s["frames"] == stats["frames_sent"] == s["steps"] > 100
    assert s["bad_checksum"] == s["truncated"] == s["bytes_outside_frames"] == 0
    assert s["bytes"] == stats["bytes_sent"]  # every byte sent was received and saved
    # what the robot was told: set-up, the stream of exactly the signals' packets (+ safety packets), drive, stop
    cmds = vc.commands()
    assert [c["name"] for c in cmds[:3]] == ["start", "safe", "stream"]
    assert cmds[2]["data"] == [11, 7, 9, 10, 11, 12, *LIGHT_BUMPS]
    assert ("drive_direct", [255, 206, 0, 50]) in [(c["name"], c["data"]) for c in cmds]  # right -50, left +50
    assert commands_tail(vc) == STOP_TAIL
    # predictions: finite, and the offline replay of the capture gives the same, step for step
    live = pd.read_parquet(predictions_path(s["capture"]))
    names, Y = replay(cfg, Path(s["capture"]))
    L = live[[f"pred/{n}" for n in names]].to_numpy()
    assert np.isfinite(L).all() and L.shape == Y.shape == (s["steps"], 24)
    # to rounding: a learner that fell behind learns a batch in one chunked update, summed in another order
    np.testing.assert_allclose(L, Y, rtol=0, atol=1e-9)
    assert np.abs(L[-1]).max() > 0.01  # it learned something
    # MLflow: tags, batched per-step points of the headline GVFs, the capture as artifact
    client = MlflowClient(s["tracking_uri"])
    run = client.get_run(s["mlflow_run_id"])
    assert run.data.tags["stage"] == "live" and run.data.tags["arm"] == "frozen"
    hist = client.get_metric_history(run.info.run_id, "live/pred/light_bump_left_8")
    assert len(hist) == s["steps"]
    assert run.data.metrics["live/final_frames"] == s["frames"]
    assert {"capture.oi", "capture.oi.times.csv"} <= {a.path for a in client.list_artifacts(run.info.run_id)}


def test_create1_session_stops_with_pause_and_start(virtual_create, live_cfg):
    """A Create 1 (create_transfer: cliff and wall signals) has no Stop: Drive Direct 0 0, Pause Stream, Start."""
    vc = virtual_create("realtime=false", "robot=create1", "arena=tape_floor")
    cfg = live_cfg("experiment=create_transfer", "adviser=none", f"port={vc.port}", "duration_s=1")
    end = run_session(cfg)
    stats = vc.stop()
    assert (end.exit_code, end.status) == (0, "FINISHED"), end.reason
    assert end.summary["frames"] == stats["frames_sent"] > 50  # realtime=false: the rate is the machine's
    cmds = vc.commands()
    assert cmds[2]["name"] == "stream" and max(cmds[2]["data"][1:]) <= 42  # Create 1 packets only
    assert commands_tail(vc, 3) == [("drive_direct", [0, 0, 0, 0]), ("pause_resume", [0]), ("start", [])]
    assert stats["refused"] == 0


def test_cliff_while_driving_stops_the_robot(virtual_create, live_cfg):
    """On the taped floor the cliff sensors see black tape and tiles: from this start (no cliff under the robot) the
    spin reaches one 11 packets after it begins, and the session stops the robot itself."""
    vc = virtual_create("realtime=false", "arena=tape_floor", "sim.arena.robot_start.x=-0.6",
                        "sim.arena.robot_start.y=-0.6")
    cfg = live_cfg("experiment=lightbump_transfer", "adviser=none", f"port={vc.port}", "duration_s=20",
                   "behaviour=spin_constant")
    end = run_session(cfg)
    stats = vc.stop()
    assert (end.exit_code, end.status, run_status(end)) == (2, "FINISHED", "FINISHED"), end.reason
    assert end.reason.startswith("safety stop: cliff_") and "while driving" in end.reason
    names = [c["name"] for c in vc.commands()]
    assert names.count("drive_direct") == 2  # the spin, then the stop
    assert commands_tail(vc) == STOP_TAIL
    assert end.summary["frames"] == stats["frames_sent"]


def test_an_error_in_learning_stops_the_robot_and_saves_the_data(virtual_create, live_cfg):
    """A step size that makes the GVFs diverge: the session fails, but the stop is sent and the bytes are kept."""
    vc = virtual_create("realtime=false")
    cfg = live_cfg("experiment=lightbump_transfer", "adviser=none", f"port={vc.port}", "duration_s=20",
                   "behaviour=spin_constant", "learner.alpha=1e300")
    end = run_session(cfg)
    stats = vc.stop()
    assert (end.exit_code, end.status, run_status(end)) == (1, "FAILED", "FAILED")
    assert "diverged" in end.reason, end.reason
    assert commands_tail(vc) == STOP_TAIL
    assert scan_frames(Path(end.summary["capture"]).read_bytes()).n_frames == end.summary["frames"] == \
        stats["frames_sent"]


def test_robot_goes_silent_stop_sent_data_saved(virtual_create, live_cfg):
    vc = virtual_create("realtime=false", "faults.silent_after_frames=150")
    cfg = live_cfg("experiment=lightbump_transfer", "adviser=none", f"port={vc.port}", "duration_s=20",
                   "stream_timeout_s=0.4")
    end = run_session(cfg)
    stats = vc.stop()
    assert (end.exit_code, end.status, run_status(end)) == (1, "FAILED", "FAILED")
    assert "no data from the robot for" in end.reason and cfg.port in end.reason
    assert end.summary["duration_s"] < 3  # detected after the timeout, not at duration_s=20
    assert end.summary["frames"] == stats["frames_sent"] == 150 == end.summary["steps"]
    assert scan_frames(Path(end.summary["capture"]).read_bytes()).n_frames == 150  # saved
    assert commands_tail(vc) == STOP_TAIL


def test_garbage_and_bad_checksums_are_rejected_counted_and_learning_goes_on(virtual_create, live_cfg):
    vc = virtual_create("realtime=false", "faults.garbage_after_frames=100", "faults.garbage_frames=60",
                        "faults.garbage_bytes=9")
    cfg = live_cfg("experiment=lightbump_transfer", "adviser=none", f"port={vc.port}", "duration_s=3")
    end = run_session(cfg)
    stats = vc.stop(sig=signal.SIGTERM)
    assert stats["reason"] == "stopped by SIGTERM"
    s = end.summary
    assert (end.exit_code, end.status) == (0, "FINISHED"), end.reason
    assert stats["frames_corrupted"] == 30 and stats["garbage_bytes_sent"] == 30 * 9
    assert s["frames"] == stats["frames_sent"] == s["steps"] > 200  # learning went on past the bad spell (160)
    assert s["bad_checksum"] + s["truncated"] >= 30
    frame_len = 3 + len(LIGHT_BUMPS) * 3
    assert s["bytes_outside_frames"] == stats["garbage_bytes_sent"] + stats["frames_corrupted"] * frame_len


def test_port_disappears_clean_exit_data_saved(virtual_create, live_cfg):
    vc = virtual_create("realtime=false", "faults.hangup_after_frames=120")
    cfg = live_cfg("experiment=lightbump_transfer", "adviser=none", f"port={vc.port}", "duration_s=20")
    end = run_session(cfg)
    stats = vc.stop(exits_itself=True)
    assert "hung up the port" in stats["reason"]
    assert (end.exit_code, end.status, run_status(end)) == (1, "FAILED", "FAILED")
    assert "disappeared" in end.reason and cfg.port in end.reason
    assert end.summary["frames"] == stats["frames_sent"] == 120
    assert scan_frames(Path(end.summary["capture"]).read_bytes()).n_frames == 120
    assert any("write failed" in p for p in end.summary["problems"])  # the stop could not be sent: said so


def test_sigterm_sends_the_stop_last_and_the_run_ends_killed(virtual_create, tmp_path, live_root, env):
    vc = virtual_create("realtime=true")
    capture = tmp_path / "term.oi"
    db = live_root / "mlflow.db"
    proc = subprocess.Popen(
        [sys.executable, "-m", "transfer.live", "experiment=lightbump_transfer", "adviser=none", f"port={vc.port}",
         f"out={capture}", f"paths.root={live_root}", "behaviour=spin_constant"],
        cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        wait_for(lambda: capture.exists() and capture.stat().st_size > 21 * 100 or proc.poll() is not None, 60,
                 "the live session to receive frames")
        assert proc.poll() is None, proc.communicate()[1][-3000:]
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    stats = vc.stop()
    assert proc.returncode == 143, err[-3000:]
    assert "stopped by SIGTERM" in out
    assert commands_tail(vc) == STOP_TAIL  # the last commands the robot got: wheels 0, then Stop
    summary = json.loads(Path(str(capture) + ".summary.json").read_text())
    assert summary["status"] == "KILLED"
    assert summary["frames"] == stats["frames_sent"]
    assert MlflowClient(f"sqlite:///{db}").get_run(summary["mlflow_run_id"]).info.status == "KILLED"


@pytest.mark.slow
def test_transfer_app_replays_a_live_capture(virtual_create, live_cfg, tmp_path, env):
    """End to end: the offline app on the capture (real=oi_stream) writes the live session's predictions."""
    vc = virtual_create("realtime=false")
    cfg = live_cfg("experiment=lightbump_transfer", "adviser=none", f"port={vc.port}", "duration_s=1")
    end = run_session(cfg)
    vc.stop()
    out = tmp_path / "replay"
    subprocess.run([sys.executable, "-m", "transfer.app", "experiment=lightbump_transfer", "adviser=none",
                    "real=oi_stream", f"real.path={end.summary['capture']}", "tracking=none", "progress=false",
                    "plot.enabled=false", f"hydra.run.dir={out}", f"paths.root={tmp_path}"], cwd=ROOT, check=True, env=env,
                   capture_output=True)
    offline = pd.read_parquet(out / "predictions.parquet")
    live = pd.read_parquet(predictions_path(end.summary["capture"]))
    cols = [c for c in live.columns if c.startswith("pred/")]
    # the live loop learns step by step; the offline app learns this layer (recorded signals, on-policy, no prior) in
    # chunks (Horde.learn_stream, one numba kernel per trace group), whose sums run in another order: equal to
    # rounding (3.8e-12 measured here; 1.8e-12 over 12,000 steps in benchmarks/adviser.py)
    np.testing.assert_allclose(live[cols].to_numpy(), offline[cols].to_numpy(), rtol=0, atol=1e-9)
