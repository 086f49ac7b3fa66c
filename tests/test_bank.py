"""The bank arms (adviser=bank, adviser=safe): scene hypotheses, one adviser each, combined online; the safe arm
against adversarial advisers on a real Roomba log."""
import copy

import numpy as np
import pytest
from real_data import CLEMSON, needs_real_logs

from transfer.config import adviser_plan, transfer_inputs
from transfer.config.resolve import bank_named_nodes
from transfer.experiments.common import evaluate
from transfer.experiments.transfer import load_real
from transfer.infra.tracking import Tracker
from transfer.sim2real import arm_topology, obtain_advisers, question_table
from transfer.sim2real.bank import apply_hypothesis, hypotheses

OFF = Tracker("sqlite:///unused.db", "t", enabled=False)


def test_hypotheses_are_the_product_and_own_their_settings(compose):
    from omegaconf import OmegaConf

    from sim.arena import layout
    from sim.config import load

    hs = hypotheses({"arena.walls.*.distance": [0.2, 0.3]}, ["wall", "corner"])
    assert hs == [{"arena": a, "arena.walls.*.distance": d} for a in ("wall", "corner") for d in (0.2, 0.3)]
    cfg = compose("experiment=lightbump_transfer", "adviser=bank")
    node = OmegaConf.to_container(cfg.sim, resolve=True)
    var = OmegaConf.to_object(cfg.transfer.session_variation)
    named = bank_named_nodes(hs)
    assert sorted(named) == ["arena/corner", "arena/wall"]
    out, kept = apply_hypothesis(node, hs[3], var, named)  # corner, both walls at 0.3 m
    assert [w["distance"] for w in out["arena"]["walls"]] == [0.3, 0.3] and out["arena"]["name"] == "corner"
    assert [v.path for v in kept] == ["arena.robot_start.yaw_deg"]  # the wall variation is the bank's own now
    assert node["arena"]["name"] == "wall"  # the config itself is left alone
    # the simulator lays the arena out where the hypothesis says (read back from the layout, not the dict)
    import math

    sim = load(dict(out, seed=0, duration_s=1.0, gui=False))
    lay = layout(sim.arena, sim.domain)
    sx, sy, _ = lay.start
    faces = sorted(round((o.center[0] - sx) * math.cos(o.yaw) + (o.center[1] - sy) * math.sin(o.yaw)
                         - o.half_extents[0], 6) for o in lay.obstacles if o.label.startswith("wall"))
    assert faces == [0.3, 0.3]
    with pytest.raises(ValueError, match="'arena.walls.7.distance' is not a setting"):
        apply_hypothesis(node, {"arena.walls.7.distance": 0.2}, var, named)
    scened = copy.deepcopy(node)
    scened["domain"]["scene"] = {"walls.0.distance": 0.21}
    with pytest.raises(ValueError, match="fixes by its scene"):
        apply_hypothesis(scened, hs[0], var, named)


def test_hypotheses_listed_one_by_one_name_a_behaviour_and_an_arena(compose):
    """adviser.bank.also adds hypotheses after the grid; one in another arena owns that arena's walls (the
    experiment's wall variation is dropped from its sessions) and one with a behaviour drives by it."""
    from omegaconf import OmegaConf

    from sim.arena import layout
    from sim.config import load

    cfg = compose("experiment=lightbump_transfer", "adviser=bank",
                  "adviser.bank.also=[{arena: box_room, behaviour: wander}, {behaviour: wander}]")
    plan = adviser_plan(cfg)
    assert len(plan.bank.hypotheses) == 18 + 2 and plan.n == 20
    assert plan.bank.hypotheses[-2:] == [{"arena": "box_room", "behaviour": "wander"}, {"behaviour": "wander"}]
    node = OmegaConf.to_container(cfg.sim, resolve=True)
    var = OmegaConf.to_object(cfg.transfer.session_variation)
    room, kept = apply_hypothesis(node, plan.bank.hypotheses[-2], var, plan.bank.named)
    assert room["behaviour"]["name"] == "wander" and room["arena"]["name"] == "box_room"
    assert [v.path for v in kept] == ["arena.robot_start.yaw_deg"]
    sim = load(dict(room, seed=0, duration_s=1.0, gui=False))
    lay = layout(sim.arena, sim.domain)
    assert sum(o.label.startswith("wall") for o in lay.obstacles) == 4 and len(lay.obstacles) >= 8
    same, kept = apply_hypothesis(node, plan.bank.hypotheses[-1], var, plan.bank.named)  # the experiment's own arena: its variation stays
    assert same["behaviour"]["name"] == "wander" and same["arena"] == node["arena"]
    assert [v.path for v in kept] == ["arena.robot_start.yaw_deg", "arena.walls.0.distance"]
    with pytest.raises(ValueError, match=r"adviser.bank: no behaviour 'moonwalk'"):
        bank_named_nodes([{"behaviour": "moonwalk"}])
    with pytest.raises(ValueError, match=r"adviser.bank: no behaviour 'moonwalk' among the named configs"):
        apply_hypothesis(node, {"behaviour": "moonwalk"}, var, plan.bank.named)
    with pytest.raises(ValueError, match=r"adviser.bank.also.0.arena.walls.0.distance: expected a number"):
        hypotheses({}, [], [{"arena.walls.0.distance": "far"}])
    with pytest.raises(ValueError, match=r"adviser.bank.also.1: an empty hypothesis"):
        hypotheses({}, [], [{"behaviour": "wander"}, {}])


def test_the_safe_combination_is_adaptive_and_a_bad_rate_is_named(compose):
    """adviser=safe combines at AdaHedge's adaptive rate by default; a rate that is neither a positive number nor
    'adaptive' is refused with its key."""
    cfg = compose("experiment=lightbump_transfer", "adviser=safe")
    plan = adviser_plan(cfg)
    assert plan.bank.safe.eta == "adaptive" and plan.bank.combine.eta == 10.0
    for bad in ("fast", "-1"):
        cfg = compose("experiment=lightbump_transfer", "adviser=safe", f"adviser.bank.safe.eta={bad}")
        with pytest.raises(ValueError, match=r"adviser\.bank\.safe\.eta: expected a number > 0 or 'adaptive'"):
            adviser_plan(cfg)


def _built(compose, arm, log, *extra):
    cfg = compose("experiment=lightbump_transfer", f"adviser={arm}", f"real.path={log}", "progress=false",
                  "adviser.register=false", "learner.alpha=0.3", *extra)
    inputs = transfer_inputs(cfg)
    plan = adviser_plan(cfg, inputs.arm)
    log_table, _, path = load_real(cfg)
    table, ranges = question_table(log_table, inputs.questions, inputs.features, str(path))
    advisers, _ = obtain_advisers(inputs, plan, OFF)
    return cfg, inputs, plan, table, ranges, advisers


def _auc(cfg, at, table):
    res = at.topology.run(table, hordes=at.hordes)
    metrics, _ = evaluate(at.topology, table, res.predictions, cfg.evaluation.window, {}, cfg.evaluation.eps_tail,
                          only=at.real_names)
    return float(np.mean([metrics[f"auc_nrmse/{n}"] for n in at.real_names])), res


@needs_real_logs
def test_safe_arm_against_adversarial_advisers(compose, tmp_path):
    """On a real log: the safe arm's scratch member is exactly the from-scratch learner; with a sign-flipped bank, or
    a bank trained at a wrong wall distance, the arm stays within 5 % of learning from scratch, while the bank arm
    itself is much worse (so the test can fail); with the honest bank it is better than from scratch."""
    log = CLEMSON / "LightBump_R3_wall_1.txt"
    small = [f"paths.root={tmp_path}", "transfer.sim_duration_s=40", "adviser.bank.arenas=[wall]",
             "adviser.bank.also=[]"]
    near = "adviser.bank.scenes={arena.walls.*.distance: [0.2, 0.22]}"
    cfg, inputs, plan, table, ranges, advisers = _built(compose, "safe", log, *small, near)
    none_cfg, none_in, _, _, _, _ = _built(compose, "none", log, *small)
    none_at = arm_topology(none_in, list(table), ranges, [])
    base, none_res = _auc(none_cfg, none_at, table)

    at = arm_topology(inputs, list(table), ranges, advisers, plan.bank)
    assert [L.name for L in at.topology.layers] == ["advisers", "bank", "withbank", "scratch", "real"]
    honest, res = _auc(cfg, at, table)
    # side by side: the scratch member learns exactly as the from-scratch arm does
    scratch = [res.names.index(f"scratch_{n}") for n in at.real_names]
    np.testing.assert_allclose(res.predictions[:, scratch], none_res.predictions, rtol=0, atol=1e-12)
    assert honest / base < 0.97

    flipped = copy.deepcopy(advisers)
    for a in flipped:
        a.weights = -a.weights
    _assert_safe(cfg, inputs, plan, table, ranges, flipped, base, "sign-flipped")


@needs_real_logs
def test_safe_arm_with_a_bank_of_the_wrong_scene(compose, tmp_path):
    """R6_wall_2's wall is farther than the others'; a bank that only knows near walls misleads an arm that trusts
    it, and the safe arm stays within 5 % of learning from scratch."""
    log = CLEMSON / "LightBump_R6_wall_2.txt"
    small = [f"paths.root={tmp_path}", "transfer.sim_duration_s=40", "adviser.bank.arenas=[wall]",
             "adviser.bank.also=[]"]
    cfg, inputs, plan, table, ranges, advisers = _built(compose, "safe", log, *small,
                                                        "adviser.bank.scenes={arena.walls.*.distance: [0.17, 0.19]}")
    none_cfg, none_in, _, _, _, _ = _built(compose, "none", log, *small)
    base, _ = _auc(none_cfg, arm_topology(none_in, list(table), ranges, []), table)
    _assert_safe(cfg, inputs, plan, table, ranges, advisers, base, "wrong wall")


def _assert_safe(cfg, inputs, plan, table, ranges, advisers, base, name):
    from transfer.sim2real.arms import get_arm

    safe, _ = _auc(cfg, arm_topology(inputs, list(table), ranges, advisers, plan.bank), table)
    bank_in = copy.copy(inputs)
    bank_in.arm = get_arm("bank")
    alone, _ = _auc(cfg, arm_topology(bank_in, list(table), ranges, advisers, plan.bank), table)
    assert alone / base > 1.1, (name, alone / base)  # the adversary does hurt an arm that trusts it ...
    assert safe / base <= 1.05, (name, safe / base, alone / base)  # ... and not the safe arm


@needs_real_logs
def test_a_safe_job_logs_the_advice_and_the_weights(compose, tmp_path):
    """The job's MLflow run: the zero-shot metrics, the advisers' ids (also in summary.json), the bank's and the safe
    combination's weights per step, the settle time, the top hypothesis, the weight figures."""
    import json

    from mlflow.tracking import MlflowClient

    from transfer.experiments import run

    log = CLEMSON / "LightBump_R3_wall_1.txt"
    cfg = compose("experiment=lightbump_transfer", "adviser=safe", f"real.path={log}", "progress=false",
                  f"paths.root={tmp_path}", "transfer.sim_duration_s=10", "transfer.real_max_s=20",
                  "adviser.register=false", "plot.enabled=false", "adviser.bank.arenas=[wall]",
                  "adviser.bank.scenes={arena.walls.*.distance: [0.19, 0.25]}", "adviser.bank.also=[]")
    metrics = run(cfg, tmp_path / "out")
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert len(summary["advisers"]) == 2 and all(len(k) == 16 for k in summary["advisers"])
    assert 0 <= metrics["adviser/zero_shot_nrmse"] < 10 and np.isfinite(metrics["adviser/td_error_5s"])
    assert len([k for k in metrics if k.startswith("adviser/zero_shot_nrmse/")]) == 12
    c = MlflowClient(f"sqlite:///{tmp_path}/mlflow.db")
    r = c.get_run(summary["mlflow_run_id"])
    assert r.data.tags["advisers"] == ",".join(summary["advisers"])
    assert r.data.tags["bank_top"] in ("wall walls.*.distance=0.19", "wall walls.*.distance=0.25")
    w0, w1 = (c.get_metric_history(r.info.run_id, f"bank/weight/{i}") for i in (0, 1))
    assert len(w0) == len(w1) > 100  # every 10 steps of the 20-s log
    np.testing.assert_allclose([a.value + b.value for a, b in zip(sorted(w0, key=lambda m: m.step),
                                                                   sorted(w1, key=lambda m: m.step))], 1.0, atol=1e-9)
    assert len(c.get_metric_history(r.info.run_id, "safe/weight/0")) == len(w0)
    assert 0 <= r.data.metrics["bank/settle_s"] <= 20
    arts = {a.path for a in c.list_artifacts(r.info.run_id)}
    assert not {"bank_weights.png", "safe_weights.png"} & arts  # plot.enabled=false: the curves, no figures


def test_robot_hypotheses_name_both_wheels_by_a_key_pattern(compose):
    """experiment=reflex_control's bank is over robot settings: ``domain.wheels.speed_gain_*`` sets both wheels
    (read back from the loaded simulator config), the other wheel settings stay; a pattern naming nothing is an
    error, as a typo is."""
    from omegaconf import OmegaConf

    from sim.config import load

    cfg = compose("experiment=reflex_control", "adviser=bank")
    plan = adviser_plan(cfg, transfer_inputs(cfg).arm)
    assert len(plan.bank.hypotheses) == 9 and plan.bank.combine.eta == "adaptive"
    node = OmegaConf.to_container(cfg.sim, resolve=True)
    var = OmegaConf.to_object(cfg.transfer.session_variation)
    out, kept = apply_hypothesis(node, {"domain.wheels.speed_gain_*": 1.4, "domain.light_bump.gain": 3010.0}, var, {})
    sim = load(dict(out, seed=0, duration_s=1.0, gui=False))
    w = sim.domain.wheels
    assert (w.speed_gain_left, w.speed_gain_right, sim.domain.light_bump.gain) == (1.4, 1.4, 3010.0)
    assert (w.slip_left, w.friction) == (node["domain"]["wheels"]["slip_left"], node["domain"]["wheels"]["friction"])
    assert [v.path for v in kept] == [v.path for v in var]  # a robot setting owns no scene variation
    with pytest.raises(ValueError, match="'domain.wheels.nothing_\\*' is not a setting"):
        apply_hypothesis(node, {"domain.wheels.nothing_*": 1.0}, var, {})
