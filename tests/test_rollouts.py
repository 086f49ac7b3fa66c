"""Advisers fitted to the true returns of forward rollouts (transfer.sim2real.rollouts), against references written
differently: the ridge solution against numpy's dense least squares on the stacked system; each return against a
plain save / drive / restore loop of the test's own on a replay of the same session; the session with rollouts equal
to the session without them (the restore is exact); the config refusing what the rollouts cannot answer."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from irobot.actions import FORWARD, STOP
from sim.config import load
from sim.simulation import Simulation
from transfer.sim2real.questions import Question
from transfer.sim2real.rollouts import check_rollout_questions, ridge_fit, simulate_rollout_session

CONF = Path(__file__).resolve().parents[1] / "conf"


def test_ridge_fit_equals_dense_least_squares_on_the_stacked_system():
    rng = np.random.default_rng(0)
    n, m, nf = 300, 5, 40
    active = np.stack([rng.choice(nf, m, replace=False) for _ in range(n)])
    G = rng.random(n)
    X = np.zeros((n, nf))
    for i, row in enumerate(active):
        X[i, row] = 1.0
    for lam in (0.1, 10.0):
        # min ||X w - G||^2 + lam ||w||^2  ==  min || [X; sqrt(lam) I] w - [G; 0] ||^2
        A = np.vstack([X, math.sqrt(lam) * np.eye(nf)])
        want = np.linalg.lstsq(A, np.concatenate([G, np.zeros(nf)]), rcond=None)[0]
        np.testing.assert_allclose(ridge_fit(active, nf, G, lam), want, rtol=1e-8, atol=1e-10)


def _node(seconds=12):
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose(config_name="record", overrides=[
            "sim/robot=create2", "sim/arena=box_room", "sim/behaviour=wander", "sim/domain=nominal",
            f"duration_s={seconds}", "seed=3", "sim.behaviour.p_end_turn=0.05"])
    return OmegaConf.to_container(cfg.sim, resolve=True)


def test_each_return_equals_a_plain_rollout_and_the_session_is_the_one_without_rollouts(tmp_path):
    node, gamma, every = _node(), 1.0 - 1.0 / 33, 25
    table, k, G, _ = simulate_rollout_session(dict(node, seed=3, duration_s=12.0), gamma, every, tmp_path)
    H = math.ceil(4.0 / (1.0 - gamma))
    assert len(k) == (len(table) - 1) // every and np.all(k % every == 0)
    # the same session again without rollouts, by a plain loop; at each sampled packet, the test's own rollout
    want, rows = {}, []
    cfg = load(dict(node, seed=3, duration_s=12.0, gui=False))
    with Simulation(cfg) as sim:
        beh = sim.behaviour
        action, mu, left, right = STOP, 1.0, 0.0, 0.0
        for j in range(len(table)):
            row = sim.step(left, right, action=action, mu=mu)
            rows.append(row)
            if j in set(k.tolist()):
                state = sim.save_state()
                prev, d = bool(row["bump_left"] or row["bump_right"]), None
                for step in range(1, H + 1):
                    r = sim.step(*beh.wheels(FORWARD))
                    b = bool(r["bump_left"] or r["bump_right"])
                    if b and not prev:
                        d = step
                        break
                    prev = b
                sim.restore_state(state)
                want[j] = 0.0 if d is None else gamma ** (d - 1)
            action, mu = beh.act(j + 1, row)
            left, right = beh.wheels(action)
    for c in ("t", "bump_left", "light_bump_center_left_signal", "action", "mu"):
        np.testing.assert_array_equal(table[c].to_numpy(), np.array([r[c] for r in rows]), err_msg=c)
    np.testing.assert_allclose(G, [want[j] for j in k.tolist()], rtol=1e-12, atol=0)
    assert (G > 0).any(), "12 s in the box room must bring an approach"
    # cached: the second call reads the same
    t2, k2, G2, _ = simulate_rollout_session(dict(node, seed=3, duration_s=12.0), gamma, every, tmp_path)
    np.testing.assert_array_equal(G2, G)
    np.testing.assert_array_equal(k2, k)


@pytest.mark.parametrize("q,match", [
    (Question("b", "bump", [33], threshold=0.5, onset=False, policy="forward"), "onset"),
    (Question("b", "bump", [33], threshold=0.5, onset=True, policy="behaviour"), "policy forward"),
    (Question("b", "bump_left", [33], threshold=0.5, onset=True, policy="forward"), "target bump"),
    (Question("b", "light_bump_center_left_signal", [33], threshold=100, onset=True, policy="forward"), "bumper"),
    (Question("b", "bump", [10, 33], threshold=0.5, onset=True, policy="forward"), "one timescale"),
])
def test_questions_the_rollouts_cannot_answer_are_refused_by_name(q, match):
    with pytest.raises(ValueError, match=match):
        check_rollout_questions([q])


def test_the_config_refuses_rollouts_from_logs():
    from transfer.config.resolve import adviser_plan
    from transfer.experiments.reflex_control import compose_config

    cfg = compose_config(["experiment=reflex_control", "adviser=warm_start", "adviser.fit=rollouts",
                          "adviser.source=logs", "adviser.logs=[a.txt]"])
    with pytest.raises(ValueError, match="adviser.fit=rollouts.*source=sim"):
        adviser_plan(cfg)
    cfg = compose_config(["experiment=reflex_control", "adviser=warm_start", "adviser.fit=mc"])
    with pytest.raises(ValueError, match="adviser.fit: 'mc'"):
        adviser_plan(cfg)
    plan = adviser_plan(compose_config(["experiment=reflex_control", "adviser=warm_start", "adviser.fit=rollouts"]))
    assert plan.fit == "rollouts" and plan.rollouts.every == 32 and plan.sim_domain.endswith("-rollouts")


def test_the_fitted_adviser_is_the_ridge_fit_with_the_validated_ridge(tmp_path):
    """End to end through the config: the adviser's predictions at the sampled states are the ridge solution with
    the grid's value of least validation RMSE, both recomputed here from the cached returns with numpy."""
    from transfer.config.resolve import adviser_plan, transfer_inputs
    from transfer.experiments.reflex_control import compose_config, tracker_for
    from transfer.sim2real.rollouts import fit_rollout_adviser

    cfg = compose_config(["experiment=reflex_control", "adviser=warm_start", "adviser.fit=rollouts",
                          "adviser.rollouts.every=8", "transfer.sim_duration_s=16", f"paths.root={tmp_path}",
                          "seed=2", "adviser.register=false"])
    inputs, plan = transfer_inputs(cfg), adviser_plan(cfg)
    adv = fit_rollout_adviser(inputs, plan, plan.sim, 0, tracker_for(cfg), "test")
    assert adv.meta["fit"] == "rollouts"
    (folder,) = (tmp_path / "cache" / "rollouts").glob("rollouts-*/")
    import pandas as pd

    from transfer.sim2real.questions import question_table
    table, _ = question_table(pd.read_parquet(folder / "table.parquet"), inputs.questions, inputs.features, "t")
    z = np.load(folder / "returns.npz")
    active = adv.feature_spec().encode_table(table)[z["k"]]
    n, nf = len(z["G"]), adv.weights.shape[1]
    X = np.zeros((n, nf))
    np.put_along_axis(X, active, 1.0, axis=1)
    cut = int(round(n * 0.8))

    def solve(X, G, lam):
        return np.linalg.solve(X.T @ X + lam * np.eye(nf), X.T @ G)

    rmse = {lam: np.sqrt(np.mean((X[cut:] @ solve(X[:cut], z["G"][:cut], lam) - z["G"][cut:]) ** 2))
            for lam in (1.0, 10.0, 100.0, 1000.0)}
    best = min(rmse, key=lambda x: (rmse[x], -x))
    assert adv.meta["ridge"] == best
    np.testing.assert_allclose(adv.predict_table(table)[z["k"], 0], X @ solve(X, z["G"], best), rtol=1e-7, atol=1e-9)
