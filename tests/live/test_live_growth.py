"""A bank that grows in a live session (issue 25, Deliver 3) against the virtual Create: a real ``sim.serve`` process
0.42 m from a wall, a bank that knows only 0.15 m, the scene fitted and the member trained in the growth's worker
process while the stream plays, the member joining the live learners; then the offline replay of the capture with the
saved member joining at the same step gives the live predictions step for step."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from live_helpers import replay, run_status
from mlflow.tracking import MlflowClient

from transfer.live.__main__ import message
from transfer.live.session import predictions_path, run_session

GROW = ["adviser=safe", "adviser.bank.scenes={arena.walls.*.distance:[0.15]}", "adviser.bank.arenas=[wall]",
        "adviser.bank.also=[]", "adviser.bank.grow.enabled=true", "adviser.bank.grow.window_s=2",
        "adviser.bank.grow.min_s=2", "adviser.bank.grow.fit_min_s=4", "adviser.bank.grow.explained=0.5",
        "adviser.bank.grow.scenes={arena.walls.*.distance:[0.15,0.42]}", "adviser.bank.grow.arenas=[wall]",
        "adviser.bank.grow.behaviours=[spin_constant]", "adviser.bank.grow.also=[]",
        "adviser.bank.grow.session_s=8", "sim/domain=nominal"]


def test_a_live_bank_grows_off_the_learners_thread_and_replays_offline_to_the_same_predictions(virtual_create,
                                                                                            live_cfg):
    from gvf.advisers import Adviser

    vc = virtual_create("realtime=true", "sim.arena.walls.0.distance=0.42")
    cfg = live_cfg("experiment=lightbump_transfer", *GROW, f"port={vc.port}", "duration_s=12",
                   "behaviour=spin_constant")
    end = run_session(cfg)
    vc.stop()
    s = end.summary
    assert (end.exit_code, end.status, run_status(end)) == (0, "FINISHED", "FINISHED"), end.reason
    g = s["grow"]
    (m,) = g["members"]
    assert m["hypothesis"].endswith("walls.*.distance=0.42") and m["fit_candidates"] == 1, m
    assert 2.0 <= m["trigger_s"] <= m["fit_at_s"] < m["joined_s"] < 12.0 and m["fit_at_s"] >= 4.0 - 1e-9, m
    assert m["latency_s"] >= m["fit_wall_s"] + m["train_wall_s"] - 0.5  # joined only once it was made
    assert g["worker_warm_s"] > 0 and not g["in_making"]
    assert f"the bank grew 1 member: {m['hypothesis']} joined at {m['joined_s']:.1f} s" in message(end)
    # MLflow: the growth's metrics, the member as an artifact
    client = MlflowClient(s["tracking_uri"])
    run = client.get_run(s["mlflow_run_id"])
    assert run.data.metrics["grow/n_new"] == 1.0 and run.data.metrics["grow/0/joined_s"] == m["joined_s"]
    assert "0.42" in run.data.tags["grown"]
    assert [a.path for a in client.list_artifacts(run.info.run_id, "grown")] == ["grown/member0"]

    # the offline replay: the capture through the oi_stream mapping, the saved member awake from the live join step
    capture = Path(s["capture"])
    member = Adviser.load(capture.with_name(capture.name + ".grown") / "member0")
    names, Y = replay(cfg, capture, [member], [m["join_step"]])
    live = pd.read_parquet(predictions_path(capture))
    L = live[[f"pred/{n}" for n in names]].to_numpy()
    slot = [j for j, n in enumerate(names) if n.startswith("adv1_")]  # 0 live before the join: empty
    rest = [j for j in range(len(names)) if j not in slot]
    assert L.shape == Y.shape == (s["steps"], len(names))
    np.testing.assert_allclose(L[:, rest], Y[:, rest], rtol=0, atol=1e-9)
    np.testing.assert_allclose(L[m["join_step"]:, slot], Y[m["join_step"]:, slot], rtol=0, atol=1e-9)
