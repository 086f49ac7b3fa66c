"""Named target policies (conf/policy/) and importance sampling ratios, against hand computations."""
import numpy as np
import pandas as pd
import pytest

from gvf.policies import POLICY_DIR, PolicyError, known_policies, load_policy, policy_from_mapping, rho, rho_of_log
from irobot.actions import ACTIONS, ActionError, action_code, wheel_commands
from irobot.logs.schema import FIELDS


def test_action_set_and_wheel_table():
    assert ACTIONS == ("forward", "backward", "turn_left", "turn_right", "stop")
    assert [action_code(a) for a in ACTIONS] == [0, 1, 2, 3, 4]
    assert FIELDS["action"].low == 0 and FIELDS["action"].high == len(ACTIONS) - 1
    np.testing.assert_array_equal(wheel_commands(200, -100, 150),
                                  [[200, 200], [-100, -100], [-150, 150], [150, -150], [0, 0]])
    with pytest.raises(ValueError, match="^backward_mm_s: expected < 0"):
        wheel_commands(200, 100, 150)
    with pytest.raises(ActionError, match="unknown action 'fly'"):
        action_code("fly")


def test_shipped_policies_load():
    assert {"forward", "behaviour"} <= set(known_policies())
    fwd = load_policy("forward")
    assert fwd.kind == "fixed" and fwd.probs == (1.0, 0.0, 0.0, 0.0, 0.0)
    assert load_policy("behaviour").kind == "behaviour" and load_policy("behaviour").probs is None
    assert load_policy(POLICY_DIR / "stop.yaml").probs == (0.0, 0.0, 0.0, 0.0, 1.0)


def test_rho_against_a_hand_computation():
    #            forward  forward  turn_l  backward forward stop
    action = np.array([0, 0, 2, 1, 0, 4], dtype=np.uint8)
    mu = np.array([0.995, 0.015, 0.0025, 1.0, 0.5, 1.0])
    np.testing.assert_allclose(rho(load_policy("forward"), action, mu), [1 / 0.995, 1 / 0.015, 0, 0, 2, 0])
    np.testing.assert_array_equal(rho(load_policy("behaviour"), action, mu), np.ones(6))
    mixed = policy_from_mapping({"name": "mixed", "kind": "fixed",
                                 "probs": {"forward": 0.5, "turn_left": 0.25, "turn_right": 0.25}})
    np.testing.assert_allclose(rho(mixed, action, mu), [0.5 / 0.995, 0.5 / 0.015, 0.25 / 0.0025, 0, 1.0, 0])
    table = pd.DataFrame({"t": np.arange(6) * 0.015, "action": action, "mu": mu})
    np.testing.assert_allclose(rho_of_log(mixed, table), rho(mixed, action, mu))


def test_rho_refuses_bad_columns():
    fwd = load_policy("forward")
    with pytest.raises(PolicyError, match=r"^mu: row 1: expected the probability of the action taken, in \(0, 1\]"):
        rho(fwd, [0, 0], [0.5, 0.0])
    with pytest.raises(PolicyError, match=r"^mu: row 0: .*nan"):
        rho(fwd, [0], [np.nan])
    with pytest.raises(PolicyError, match=r"^action: row 2: 7 is not an action code \(0\.\.4: forward"):
        rho(fwd, [0, 1, 7], [1.0, 1.0, 1.0])
    with pytest.raises(PolicyError, match=r"^action: row 0: 1\.5 is not an action code"):
        rho(fwd, [1.5], [1.0])
    with pytest.raises(PolicyError, match="one length"):
        rho(fwd, [0, 1], [1.0])
    with pytest.raises(PolicyError, match=r"^run\.parquet: no column\(s\) \['action', 'mu'\]"):
        rho_of_log(fwd, pd.DataFrame({"t": [0.0]}), source="run.parquet")


@pytest.mark.parametrize("text, match", [
    ("name: p\nkind: fixed\nprobs: {forward: 0.5, fly: 0.5}\n", r"probs\.fly: unknown action 'fly'"),
    ("name: p\nkind: fixed\nprobs: {forward: 1.2, stop: -0.2}\n", r"probs\.stop: expected a probability >= 0, got -0\.2"),
    ("name: p\nkind: fixed\nprobs: {forward: 0.5, stop: 0.4}\n", r"probs: the probabilities sum to 0\.9, expected 1"),
    ("name: p\nkind: fixed\nprobs: {forward: yes}\n", r"probs\.forward: expected a probability >= 0, got True"),
    ("name: p\nkind: fixed\nprobs: {forward: '1'}\n", r"probs\.forward: expected a probability >= 0, got '1'"),
    ("name: p\nkind: fixed\n", r"probs: expected a mapping action -> probability"),
    ("name: p\nkind: greedy\nprobs: {forward: 1}\n", r"kind: expected one of \['fixed', 'behaviour'\], got 'greedy'"),
    ("name: p\nkind: behaviour\nprobs: {forward: 1}\n", r"probs: a 'behaviour' policy is the behaviour itself"),
    ("name: p\nkind: fixed\nprob: {forward: 1}\n", r"unknown key\(s\) \['prob'\]"),
    ("kind: fixed\nprobs: {forward: 1}\n", r"name: expected a non-empty string"),
    ("- forward\n", r"expected a mapping with keys"),
    ("name: [p\n", r"not valid YAML"),
])
def test_policy_file_errors_name_the_file_and_key(tmp_path, text, match):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(PolicyError, match=rf"^{path}: .*{match}" if "YAML" not in match else rf"^{path}: {match}"):
        load_policy(path)


def test_unknown_policy_name_lists_the_known_ones():
    with pytest.raises(PolicyError, match=r"^policy: unknown policy 'backwards' \(known: \[.*'forward'"):
        load_policy("backwards")


def test_policy_is_a_hydra_config_group():
    from sim.config import compose

    cfg = compose(["+policy=forward"])  # any primary config can compose it
    assert policy_from_mapping(cfg.policy, "policy") == load_policy("forward")
