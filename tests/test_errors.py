"""Mistakes get one message, naming the key (or the file) and what was expected, before anything runs; no traceback
unless HYDRA_FULL_ERROR=1."""
import os
import subprocess
import sys

import pytest
from conftest import ROOT

from transfer.app import precheck
from transfer.config import ConfigError, check_inputs, check_schema, unknown_key_message

LEARNER_KEYS = "algorithm, alpha, beta, dtype, form, lam, meta_rate, step_size, tau, trace"


def test_an_unknown_key_gets_the_closest_valid_one_and_the_valid_keys():
    msg = precheck(["experiment=create_transfer", "learner.alhpa=0.1"])
    assert msg == ("config: unknown key 'learner.alhpa': did you mean 'learner.alpha'? Valid keys of 'learner': "
                   + LEARNER_KEYS)
    assert "+" not in msg  # never Hydra's "+learner.alhpa" for a key the schema forbids
    # `+` cannot add to the closed schema either: the same message, saying so
    added = precheck(["+learner.alhpa=0.1"])
    assert added.startswith("config: unknown key 'learner.alhpa': did you mean 'learner.alpha'?")
    assert "'+' cannot add keys there" in added
    # the top level, a nested node, a list element's schema
    assert unknown_key_message("sead").startswith("config: unknown key 'sead': did you mean 'seed'? Valid keys of "
                                                  "the top level: adviser, control, ensemble_domain, evaluation")
    assert "did you mean 'adviser.bank.combine.eta'?" in unknown_key_message("adviser.bank.combine.eat")
    assert "did you mean 'topology.layers.0.form'?" in unknown_key_message("topology.layers.0.fomr")
    assert unknown_key_message("nothing_like_it").startswith("config: unknown key 'nothing_like_it'. Valid keys")


def test_keys_in_the_open_nodes_are_judged_on_the_composed_config():
    # sim.* is free-form in the schema: the composed experiment's sim.arena knows its keys
    msg = precheck(["experiment=lightbump_transfer", "sim.arena.wals=1"])
    assert msg.startswith("config: unknown key 'sim.arena.wals': did you mean 'sim.arena.walls'? Valid keys of "
                          "'sim.arena': ")
    # a sweep's first option is enough to know the keys; group choices and valid keys pass
    assert precheck(["-m", "experiment=create_transfer", "adviser=none,frozen", "seed=0,1", "learner.alpha=0.1,0.3",
                     "real.path=a.parquet,b.parquet", "sim.arena.size=[3,3]", "hydra.run.dir=/tmp/x",
                     "transfer.calibration.mode=none", "~plot.gvfs"]) is None
    # a malformed command line or an unknown group option is Hydra's to report (it does so in one message)
    assert precheck(["learner=nope"]) is None and precheck(["seed=[1,"]) is None


def test_check_schema_names_an_added_key_with_the_closest_valid_one(compose):
    cfg = compose("experiment=create_transfer", "+learner.alhpa=0.1")  # Hydra lets `+` add it ...
    with pytest.raises(ConfigError) as e:  # ... the schema does not
        check_schema(cfg)
    assert str(e.value) == ("config: unknown key 'learner.alhpa': did you mean 'learner.alpha'? Valid keys of "
                            "'learner': " + LEARNER_KEYS)


def test_input_paths_are_checked_by_key(compose, tmp_path):
    base = ("experiment=create_transfer", f"paths.root={tmp_path}")
    check_inputs(compose(*base))  # the shipped log (relative to the repository root, where the tests run)
    with pytest.raises(ConfigError, match=r"^real.path: no such file: real_logs/nope.parquet \(relative to the "
                                          r"working directory .*\)$"):
        check_inputs(compose(*base, "real.path=real_logs/nope.parquet"))
    with pytest.raises(ConfigError, match=f"^real.path: a folder, not a log file: {tmp_path}$"):
        check_inputs(compose(*base, f"real.path='real_logs/create1_spin_reality.parquet,{tmp_path}'"))
    missing = tmp_path / "no-adviser"
    with pytest.raises(ConfigError, match=f"^adviser.uri: no adviser folder \\(adviser.json\\) at: {missing}$"):
        check_inputs(compose(*base, "adviser=frozen", f"adviser.uri={missing}"))
    check_inputs(compose(*base, "adviser=none", f"adviser.uri={missing}"))  # the baseline loads no adviser
    check_inputs(compose(*base, "adviser=frozen", "adviser.uri=runs:/0123/adviser"))  # MLflow URIs: resolved later
    with pytest.raises(ConfigError, match=f"^transfer.calibration.logs: no such file: {tmp_path}/A.txt$"):
        check_inputs(compose(*base, "adviser=frozen", "transfer.calibration.mode=all",
                             f"transfer.calibration.logs=[{tmp_path}/A.txt]"))


def _app(*args, env=None, timeout=120):
    return subprocess.run([sys.executable, "-m", "transfer.app", *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=timeout, env={**os.environ, "PYTHONPATH": str(ROOT), **(env or {})})


def test_the_two_mistakes_get_one_line_each_and_nothing_runs(tmp_path):
    """The issue's two mistakes from the command line: one line on stderr, exit 1, no MLflow store made (nothing was
    simulated or tracked); HYDRA_FULL_ERROR=1 still gives the full trace."""
    p = _app("experiment=create_transfer", "learner.alhpa=0.1", f"paths.root={tmp_path}")
    assert p.returncode == 1 and p.stdout == ""
    assert p.stderr.splitlines() == [precheck(["learner.alhpa=0.1"])]
    p = _app("experiment=create_transfer", "real.path=real_logs/nope.parquet", f"paths.root={tmp_path}",
             "progress=false")
    assert p.returncode == 1 and p.stdout == ""
    assert p.stderr.splitlines() == [f"real.path: no such file: real_logs/nope.parquet (relative to the working "
                                     f"directory {ROOT})"]
    assert not (tmp_path / "mlflow.db").exists() and not (tmp_path / "cache").exists()
    full = _app("experiment=create_transfer", "real.path=real_logs/nope.parquet", f"paths.root={tmp_path}",
                env={"HYDRA_FULL_ERROR": "1"})
    assert full.returncode == 1 and "Traceback (most recent call last)" in full.stderr
    assert "transfer.config.schema.ConfigError: real.path: no such file" in full.stderr


def test_in_a_sweep_the_failing_job_is_named_and_the_message_comes_once_at_the_end(tmp_path):
    p = _app("-m", "experiment=pulses_stochastic", "seed=0", "pulses.steps=500", "plot.enabled=false", "progress=false",
             "tracking=none", f"hydra.sweep.dir={tmp_path}/sweep",
             "topology.layers.0.groups.0.timescales=[2,0.5,8,10],[2,4,8,10]")
    assert p.returncode == 1
    err = p.stderr.splitlines()
    assert "Traceback" not in p.stderr
    msg = "layer 'primary_s1' group 'primary_s1': timescale 0.5 steps is < 1 step"
    assert any("job 0 failed: " in line and msg in line for line in p.stdout.splitlines()), p.stdout
    assert any(msg in line for line in err), err
    assert [line for line in err if line.startswith("Error executing job with overrides:")] == [
        "Error executing job with overrides: ['experiment=pulses_stochastic', 'seed=0', 'pulses.steps=500', "
        "'plot.enabled=False', 'progress=False', 'tracking=none', 'topology.layers.0.groups.0.timescales=[2,0.5,8,10]']"]
    assert (tmp_path / "sweep" / "1" / "summary.json").exists()  # the other job ran
