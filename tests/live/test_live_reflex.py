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
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from live_helpers import STOP_TAIL, commands_tail, run_status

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
    assert dec["by"].iloc[first] == 1 and dec["action"].iloc[first] == 1  # the reflex backs off ...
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
    np.testing.assert_allclose(Y, live, rtol=0, atol=1e-12)
    # the robot had not closed a bumper when the reflex first fired, nor for the next second: it kept off the wall
    from irobot.logs import load_log

    log_table, _ = load_log(s["capture"], format="oi")
    bump = (log_table["bump_left"] | log_table["bump_right"]).to_numpy()
    assert not bump[:first + 67].any()


def test_bumps_do_not_stop_a_closed_loop_session_but_cliffs_do(virtual_create, live_cfg, tmp_path):
    vc = virtual_create("realtime=false", "arena=box_room", "faults.bump_after_frames=150", "faults.bump_frames=3")
    cfg = live_cfg("experiment=reflex_control", "adviser=none", "reflex=none", "behaviour=wander",
                   f"port={vc.port}", "duration_s=4")
    end = run_session(cfg)
    stats = vc.stop()
    assert (end.exit_code, end.status) == (0, "FINISHED"), end.reason  # the bump did not stop it ...
    assert stats["bump_frames_sent"] == 3
    dec = pd.read_csv(decisions_path(end.summary["capture"]))  # ... the behaviour backed off from it
    assert (dec["action"].iloc[150:200] == 1).any() and not (dec["action"].iloc[:150] == 1).any()
    vc2 = virtual_create("realtime=false", "arena=tape_floor", name="tape")
    cfg2 = live_cfg("experiment=reflex_control", "adviser=none", "reflex=none", "behaviour=wander",
                    f"port={vc2.port}", "duration_s=30", f"out={tmp_path}/tape.oi")
    end2 = run_session(cfg2)
    vc2.stop()
    assert end2.exit_code == 2 and "safety stop: cliff" in end2.reason, end2.reason
    assert commands_tail(vc2) == STOP_TAIL
