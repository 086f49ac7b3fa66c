"""The declared grids the report selects from (conf/grid/bank.yaml, safe.yaml): composed with the real config tree,
every value of every swept key gives the arm the plan it names (the number of hypotheses, the rate, the pool, the
prior), and the grid is the product its files declare.  The expectations are read from the YAML files as text, not
from the code under test."""
import itertools
from pathlib import Path

import pytest
import yaml
from hydra import compose, initialize_config_dir
from hydra.core.override_parser.overrides_parser import OverridesParser

import transfer.config  # noqa: F401  (registers the schema)
from transfer.config import adviser_plan

CONF = Path(__file__).resolve().parents[1] / "conf"


def _params(name: str) -> dict:
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose("config", overrides=["experiment=lightbump_transfer", f"grid={name}"], return_hydra_config=True)
    return dict(cfg.hydra.sweeper.params)


def _values(params: dict) -> dict:
    parser = OverridesParser.create()
    out = {}
    for key, text in params.items():
        o = parser.parse_override(f"{key}={text}")
        out[key] = list(o.sweep_string_iterator()) if o.is_sweep_override() else [str(text)]
    return out


def _plan(overrides):
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose("config", overrides=["experiment=lightbump_transfer", *overrides])
    return cfg, adviser_plan(cfg)


@pytest.mark.parametrize("name, arm", [("bank", "bank"), ("safe", "safe")])
def test_each_value_of_a_grid_composes_into_the_plan_it_names(name, arm):
    values = _values(_params(name))
    raw = yaml.safe_load((CONF / "grid" / f"{name}.yaml").read_text())["hydra"]["sweeper"]["params"]
    assert values["adviser"] == [arm] and set(raw) <= set(values)
    if name == "safe":  # the bank's grid, jointly with the prior on scratch
        bank = yaml.safe_load((CONF / "grid" / "bank.yaml").read_text())["hydra"]["sweeper"]["params"]
        assert set(values) == set(bank) | set(raw)
    experiment = yaml.safe_load((CONF / "experiment" / "lightbump_transfer.yaml").read_text())
    also = experiment["adviser"]["bank"]["also"]
    n_default = len(_plan([f"adviser={arm}"])[1].bank.hypotheses)
    for key, vals in values.items():
        if key == "adviser":
            continue
        for v in vals:
            cfg, plan = _plan([f"adviser={arm}", f"{key}={v}"])
            if key == "adviser.bank.combine.eta":
                assert plan.bank.combine.eta == ("adaptive" if v == "adaptive" else float(v))
            elif key == "adviser.bank.combine.pool":
                assert plan.bank.combine.pool == v
            elif key == "adviser.bank.scratch_prior":
                assert plan.bank.scratch_prior == float(v)
            elif key == "adviser.bank.also":  # none, or exactly the experiment's extra hypotheses
                got = [dict(h) for h in cfg.adviser.bank.also]
                assert got in ([], also)
                assert len(plan.bank.hypotheses) == n_default - len(also) + len(got)
            elif key == "learner.alpha":
                assert cfg.learner.alpha == float(v)
            else:
                pytest.fail(f"conf/grid/{name}.yaml sweeps {key}, which this test does not check")
    n_jobs = len(list(itertools.product(*values.values())))
    assert n_jobs == {"bank": 3 * 3 * 2 * 2, "safe": 3 * 3 * 2 * 2 * 3}[name]  # the Makefile's run-grid counts them
