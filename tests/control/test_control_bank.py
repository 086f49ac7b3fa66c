"""``experiment=reflex_control adviser=bank reflex.source=bank`` end to end, in seconds: a bank over six robot
hypotheses (wheel speed gain 1.0 and 1.4 x the experiment's three light-bump gains), each adviser trained briefly in
simulation, weighed online on the
robot's off-policy stream, the reflex firing on the bank's combination.  The combination logged per packet is
recomputed here from the episode's own record -- the members' predictions, the bump onsets, and rho = pi / mu of the
logged actions by hand -- with gvf.mixture.Hedge (itself checked against a plain loop in tests/test_mixture.py)."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from irobot.actions import FORWARD

CONF = Path(__file__).resolve().parents[2] / "conf"


def test_a_reflex_on_a_bank_of_robot_hypotheses_weighs_them_off_policy(tmp_path):
    from hydra import compose, initialize_config_dir

    import transfer.config  # noqa: F401
    from gvf.mixture import Hedge
    from transfer.experiments import run

    over = ["experiment=reflex_control", "adviser=bank", "reflex=bump", "reflex.source=bank", "reflex.threshold=0.3",
            "adviser.bank.scenes={domain.wheels.speed_gain_*: [1.0, 1.4]}", "transfer.sim_duration_s=10",
            "control.duration_s=15", "progress=false", "plot.enabled=false", "seed=3", f"paths.root={tmp_path}",
            f"tracking.uri=sqlite:///{tmp_path}/mlflow.db", "transfer.sweep=bank-test"]
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose(config_name="config", overrides=over)
    metrics = run(cfg, tmp_path / "out")
    assert metrics["control/collisions"] >= 1
    ep = pd.read_parquet(tmp_path / "out" / "episode.parquet")
    N = 6  # the override replaces the speed gains; the light-bump gains stay the experiment's three
    members = ep[[f"pred/adv{i}_bump_fwd_33" for i in range(N)]].to_numpy()
    assert f"pred/adv{N}_bump_fwd_33" not in ep
    assert np.abs(members[:, 0] - members[:, -1]).max() > 1e-3  # different robots, different advisers
    bump = (ep["bump_left"].astype(bool) | ep["bump_right"].astype(bool)).to_numpy()
    onset = (bump & ~np.r_[False, bump[:-1]]).astype(float)  # the cumulant of transition k-1 -> k
    rho = np.where(ep["action"].to_numpy() == FORWARD, 1.0 / ep["mu"].to_numpy(), 0.0)  # row k: action of k-1 -> k
    gamma = 1 - 1 / 33
    hd = Hedge(N, [gamma], eta="adaptive", horizon="timescale", scale=[(1 / (1 - gamma)) ** 2])
    ref = np.array([hd.step(members[k][:, None], [onset[k]] if k else None, [rho[k]] if k else None)[0]
                    for k in range(len(ep))])
    np.testing.assert_allclose(ep["pred/bank_bump_fwd_33"].to_numpy(), ref, rtol=0, atol=1e-9)
    assert hd.n_targets[0] > 0 and np.ptp(hd.weights) > 1e-3  # the robot's stream moved the weights
    fired = ep["fired"].to_numpy(bool)
    np.testing.assert_array_equal(ep["watched"].to_numpy(), ep["pred/bank_bump_fwd_33"].to_numpy())
    assert (ep.loc[fired, "watched"] > 0.3).all()
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["arm"] == "bank" and len(summary["advisers"]) == N
