"""The closed loop live against the virtual Create (a real ``sim.serve`` on a real pty): a wandering robot with the
reflex on a (hand-made, frozen) adviser's bump prediction.

* the reflex's commands reach the virtual robot (its back-off is in the server's command log), and the robot does
  not reach the wall it drives at;
* the capture + decisions replay offline (``transfer.control.replay``, the offline OI reader and a fresh loop) to the
  same predictions and the same firing decisions;
* bumps are the behaviour's and the reflex's to handle (``control.live_stop_on``): a bump does not stop the session,
  and the behaviour backs off; a cliff still stops it (exit 2).
"""
from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from live_helpers import ROOT, STOP_TAIL, commands_tail, run_status

from transfer.live.control import decisions_path
from transfer.live.session import predictions_path, run_session


def _replay(cfg, capture: Path):
    from omegaconf import OmegaConf

    from transfer.config import adviser_plan, transfer_inputs
    from transfer.control.arm import control_topology
    from transfer.control.loop import ControlLoop
    from transfer.control.reflex import Reflex
    from transfer.control.replay import replay_capture
    from transfer.experiments.common import tracker_for
    from transfer.sim2real import obtain_advisers

    inputs = transfer_inputs(cfg)
    plan = adviser_plan(cfg)
    advisers, _ = obtain_advisers(inputs, plan, tracker_for(cfg))
    topo, hordes, _ = control_topology(inputs, advisers, plan.bank)
    rdef = OmegaConf.to_object(cfg.reflex)
    loop = ControlLoop(topo, hordes, inputs.questions, inputs.features, None,
                       Reflex(rdef, 0.015, np.random.default_rng(123)), rdef.watched())
    return topo.names, *replay_capture(loop, capture)


@pytest.fixture
def reflex_cfg(live_cfg, tmp_path, handmade_adviser):
    def _cfg(*overrides):
        base = live_cfg("experiment=reflex_control", "adviser=frozen", "reflex=bump", "reflex.source=adviser")
        folder = handmade_adviser(base, tmp_path / "adviser")
        return live_cfg("experiment=reflex_control", "adviser=frozen", f"adviser.uri={folder}", "reflex=bump",
                        "reflex.source=adviser", "behaviour=wander", *overrides)
    return _cfg


@pytest.mark.slow  # 31 s: a realtime session and its replay
def test_live_reflex_reaches_the_robot_and_replays_to_the_same_decisions(virtual_create, reflex_cfg):
    vc = virtual_create("realtime=true", "arena=box_room", "seed=3")
    cfg = reflex_cfg(f"port={vc.port}", "duration_s=9", "sim.behaviour.p_turn=0")  # straight at the wall 1.25 m ahead
    end = run_session(cfg)
    stats = vc.stop()
    s = end.summary
    assert (end.exit_code, end.status, run_status(end)) == (0, "FINISHED", "FINISHED"), end.reason
    assert s["frames"] == stats["frames_sent"] == s["steps"] > 300
    assert s["stop_on"] == list(cfg.control.live_stop_on) and "bump_left" not in s["stop_on"]
    dec = pd.read_csv(decisions_path(s["capture"]))
    assert len(dec) == s["steps"] and s["control"]["firings"] == int(dec["fired"].sum()) >= 1
    first = int(np.flatnonzero(dec["fired"])[0])
    assert dec["by"].iloc[first] == 1 and dec["decided_action"].iloc[first] == 1  # the reflex backs off ...
    assert all(dec[c].dtype.kind in "if" for c in dec.columns)  # numbers only (latency_ms was np.float64(...) text)
    cmds = [(c["name"], c["data"]) for c in vc.commands()]
    back = ("drive_direct", [255, 106, 255, 106])  # right -150, left -150 mm/s: the reflex's back-off
    fwd = ("drive_direct", [0, 200, 0, 200])
    assert fwd in cmds and back in cmds and cmds.index(fwd) < cmds.index(back)  # ... and the robot was told so
    assert commands_tail(vc) == STOP_TAIL
    assert s["control"]["latency_ms_median"] is not None and s["control"]["latency_ms_median"] < 200
    # the offline replay: same predictions, same firing decisions (ControlLoop.replay raises otherwise)
    names, Y, _ = _replay(cfg, Path(s["capture"]))
    live = pd.read_parquet(predictions_path(s["capture"]))[[f"pred/{n}" for n in names]].to_numpy()
    assert live.shape == Y.shape
    np.testing.assert_allclose(Y, live, rtol=0, atol=1e-9)  # to rounding: a batch learned behind sums in another order
    # the robot had not closed a bumper when the reflex first fired, nor for the next second: it kept off the wall
    from irobot.logs import load_log

    log_table, _ = load_log(s["capture"], format="oi")
    bump = (log_table["bump_left"] | log_table["bump_right"]).to_numpy()
    assert not bump[:first + 67].any()


def test_bumps_do_not_stop_a_closed_loop_session_but_cliffs_do(virtual_create, live_cfg, tmp_path):
    vc = virtual_create("realtime=false", "arena=box_room", "faults.bump_after_frames=150", "faults.bump_frames=3")
    cfg = live_cfg("experiment=reflex_control", "adviser=none", "reflex=none", "behaviour=wander",
                   f"port={vc.port}", "duration_s=4", "max_backlog_s=60")  # realtime=false: frames come fast
    end = run_session(cfg)
    stats = vc.stop()
    assert (end.exit_code, end.status) == (0, "FINISHED"), end.reason  # the bump did not stop it ...
    assert stats["bump_frames_sent"] == 3
    # ... the behaviour backed off from it: it decided to and the command was written.  What the rows carry as sent
    # ("action") depends on timing here: frames come faster than real time, so a late decision's row carries the
    # command already in effect (see transfer.live.control); the decision and its write do not.
    dec = pd.read_csv(decisions_path(end.summary["capture"]))
    back = dec["decided_action"] == 1
    assert (back.iloc[150:200] & (dec["wrote"].iloc[150:200] == 1)).any() and not back.iloc[:150].any()
    vc2 = virtual_create("realtime=false", "arena=tape_floor", name="tape")
    cfg2 = live_cfg("experiment=reflex_control", "adviser=none", "reflex=none", "behaviour=wander",
                    f"port={vc2.port}", "duration_s=30", f"out={tmp_path}/tape.oi", "max_backlog_s=60")
    end2 = run_session(cfg2)
    vc2.stop()
    assert end2.exit_code == 2 and "safety stop: cliff" in end2.reason, end2.reason
    assert commands_tail(vc2) == STOP_TAIL


def test_a_reflex_session_ends_saying_what_the_reflex_did_and_mlflow_stays_off_the_console(virtual_create, tmp_path,
                                                                                            env):
    """As a new user runs it (the issue's command, shortened): ``python -m transfer.live`` against sim.serve, a fresh
    MLflow store, an adviser trained first.  The last line, summary.json and the MLflow run give the reflex's
    firings, the bumps and bumps per minute -- counted again here from the capture with a plain loop --; the decisions
    sidecar holds numbers; MLflow's INFO lines (the store's creation, the model's signature) are not on the console."""
    from mlflow.tracking import MlflowClient

    from irobot.logs import load_log

    vc = virtual_create("realtime=true", "arena=box_room", "faults.bump_after_frames=150", "faults.bump_frames=4")
    capture = tmp_path / "reflex.oi"
    r = subprocess.run(
        [sys.executable, "-m", "transfer.live", "experiment=reflex_control", "adviser=frozen", "reflex=bump",
         "reflex.source=adviser", "behaviour=wander", "duration_s=6", f"port={vc.port}", f"out={capture}",
         f"paths.root={tmp_path / 'root'}", "transfer.sim_duration_s=5"],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    vc.stop()
    assert r.returncode == 0, r.stderr[-3000:]
    console = r.stdout + r.stderr
    for noise in ("INFO mlflow", "Creating initial MLflow database tables", "Inferring model signature"):
        assert noise not in console, (noise, console[-3000:])
    last = r.stdout.strip().splitlines()[-1]
    m = re.search(r"reflex bump: (\d+) firings? \((\d+) with a bumper closed\), (\d+) bumps? \(([\d.]+) per "
                  r"minute\)", last)
    assert m, last
    firings, in_contact, bumps, rate = int(m[1]), int(m[2]), int(m[3]), float(m[4])
    summary = json.loads(Path(str(capture) + ".summary.json").read_text())
    c = summary["control"]
    dec = pd.read_csv(decisions_path(capture))
    assert all(dec[col].dtype.kind in "if" for col in dec.columns), dec.dtypes
    # the reference: bump onsets of the frames learned, by a plain loop over the capture's bits
    table, _ = load_log(capture, format="oi")
    closed = (table["bump_left"].astype(bool) | table["bump_right"].astype(bool)).to_numpy()[:summary["steps"]]
    onsets, before = 0, False
    for b in closed:
        onsets += int(b and not before)
        before = b
    assert onsets >= 1  # the bumper fault at frame 150, at least
    assert (c["bumps"], c["firings"], c["firings_in_contact"]) == (bumps, firings, in_contact) == \
        (onsets, int(dec["fired"].sum()), int(((dec["fired"] == 1) & closed[:len(dec)]).sum()))
    assert c["bumps_per_min"] == pytest.approx(onsets / (summary["steps"] * 0.015 / 60.0))
    assert rate == pytest.approx(c["bumps_per_min"], abs=0.05)
    run = MlflowClient(summary["tracking_uri"]).get_run(summary["mlflow_run_id"])
    assert run.data.metrics["control/bumps"] == onsets and run.data.metrics["control/firings"] == firings
    assert run.data.metrics["control/bumps_per_min"] == pytest.approx(c["bumps_per_min"])


def test_a_random_reflex_fires_live_at_its_rate_whatever_the_prediction(virtual_create, live_cfg):
    """``reflex=random`` live is the random reflex (it was built as the threshold rule before): with the robot's own
    GVF learning from scratch (its prediction starts at 0, far below any threshold) it still fires, at
    ``reflex.rate_per_min``; every firing is the reflex's back-off (by = 1, action backward)."""
    vc = virtual_create("realtime=false", "arena=box_room")
    cfg = live_cfg("experiment=reflex_control", "adviser=none", "reflex=random", "reflex.rate_per_min=40",
                   "behaviour=wander", f"port={vc.port}", "duration_s=8", "max_backlog_s=60")
    end = run_session(cfg)
    vc.stop()
    assert (end.exit_code, end.status) == (0, "FINISHED"), end.reason
    dec = pd.read_csv(decisions_path(end.summary["capture"]))
    fired = np.flatnonzero(dec["fired"].to_numpy())
    # q = r / (N - r (L - 1)) per idle packet: N = 4000 packets a minute, L = 50 a response (conf/reflex/random.yaml)
    q = 40.0 / (4000.0 - 40.0 * 49)
    idle = len(dec) - 50 * len(fired)
    assert len(fired) >= 1 and abs(len(fired) - q * idle) <= 4 * np.sqrt(q * idle) + 1, (len(fired), q * idle)
    assert (dec["by"].iloc[fired] == 1).all() and (dec["decided_action"].iloc[fired] == 1).all()


def test_a_random_reflex_with_no_rate_and_no_sweep_is_refused_before_the_robot_moves(virtual_create, live_cfg):
    vc = virtual_create("realtime=false", "arena=box_room")
    cfg = live_cfg("experiment=reflex_control", "adviser=none", "reflex=random", "behaviour=wander",
                   f"port={vc.port}", "duration_s=4")
    end = run_session(cfg)
    vc.stop()
    assert end.status == "FAILED" and "match_sweep" in end.reason, end.reason
    assert not [c for c in vc.commands() if c["name"].startswith("drive")]


def test_a_reflex_on_the_oracle_is_refused_before_the_robot_moves(virtual_create, live_cfg):
    """The oracle's true return needs a simulator that drives forward and comes back: a live robot has none."""
    vc = virtual_create("realtime=false", "arena=box_room")
    cfg = live_cfg("experiment=reflex_control", "adviser=none", "reflex=bump", "reflex.source=oracle",
                   "behaviour=wander", f"port={vc.port}", "duration_s=4")
    end = run_session(cfg)
    vc.stop()
    assert end.status == "FAILED" and "oracle" in end.reason and "simulator" in end.reason, end.reason
    assert not [c for c in vc.commands() if c["name"].startswith("drive")]
