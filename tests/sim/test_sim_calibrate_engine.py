"""The calibration's engine (``calibrate.engine``, issue 25 Deliver 2): a generation's candidates through submitit's
real executors give the in-process result; the SLURM settings reach submitit's sbatch parameters; a failed job is an
error naming it; bad settings are named.

The reference is the default engine (joblib, in this process with n_jobs=1); submitit's ``local`` executor runs each
job in a subprocess of its own from pickled calls in its folder, the path a SLURM job array takes.
"""
from __future__ import annotations

import json
import math
import os
import sys
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from sim.config import compose
from transfer.calibrate import app as calibrate_app
from transfer.sim2real import calibration as cal
from transfer.sim2real.calibration.engine import Engine, engine_pool

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from test_sim_calibrate import FAST, _base_node, _params, _synthetic_log  # noqa: E402


@pytest.mark.slow  # 18 s: submitit subprocesses for every generation
def test_submitit_local_executor_gives_the_in_process_result(tmp_path):
    log = _synthetic_log(tmp_path / "real.csv", 4.0)
    logs = cal.read_logs([log])
    kw = dict(budget=4, seed=0, popsize=3, scene_search=FAST)
    reference = cal.calibrate(_base_node(), logs, _params(), cal.Objective(), n_jobs=1, **kw)
    folder = tmp_path / "submitit"
    engine = {"name": "submitit", "cluster": "local", "folder": f"{folder}/%j", "timeout_min": 10, "keep_jobs": True}
    via = cal.calibrate(_base_node(), logs, _params(), cal.Objective(), n_jobs=2, engine=engine, **kw)
    assert via.history == reference.history
    assert json.dumps(via.summary(), sort_keys=True, default=repr) == json.dumps(reference.summary(), sort_keys=True,
                                                                                 default=repr)
    # it ran as submitit jobs: the nominal robot in one, generation 1's three candidates in n_jobs = 2 jobs
    results = sorted(folder.glob("*/*_result.pkl"))
    assert len(results) == 3, sorted(p.name for p in folder.rglob("*"))


def test_a_finished_jobs_files_are_removed_and_a_failed_job_is_an_error_naming_its_own(tmp_path):
    with engine_pool(Engine(name="submitit", cluster="local", folder=str(tmp_path / "%j")), 1) as run:
        assert list(run(math.sqrt, [(4.0,)])) == [2.0]
        assert [p.name for p in tmp_path.iterdir()] == ["%j"]  # (submitit makes the pattern's folder) the job's: gone
        with pytest.raises(RuntimeError, match=r"(?s)calibrate.engine=submitit \(cluster local\): job (\S+) failed "
                                               r"\(its logs: .*resumes from its last finished generation: .*math "
                                               r"domain") as e:
            list(run(math.sqrt, [(-1.0,)]))
    job = str(e.value).split("job ")[1].split(" ")[0]
    assert "math domain error" in (tmp_path / job / f"{job}_0_log.err").read_text()  # kept for the post-mortem


def test_the_engine_is_a_config_choice_and_the_slurm_settings_reach_submitit(tmp_path, monkeypatch):
    """``engine=submitit calibrate.engine.cluster=slurm calibrate.engine.slurm.partition=...`` (the overrides the
    docs give) compose to submitit's SLURM executor, whose sbatch script has those settings; the default is the
    local engine.  There is no SLURM here: an ``srun`` on PATH that is never run lets submitit build its executor
    (it checks for one), and nothing is submitted."""
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    (bin_dir / "srun").write_text("#!/bin/sh\nexit 1\n")
    (bin_dir / "srun").chmod(0o755)
    monkeypatch.setenv("PATH", f"{bin_dir}:{os.environ['PATH']}")
    args = calibrate_app.rewrite_list_args(["engine=submitit", "calibrate.engine.cluster=slurm",
                                            "calibrate.engine.slurm.partition=cpu",
                                            "calibrate.engine.slurm.account=def-mylab",
                                            "calibrate.engine.timeout_min=120",
                                            'calibrate.engine.slurm.setup=["module load python/3.11",'
                                            '"source .venv/bin/activate"]', f"paths.root={tmp_path}"])
    assert args[0] == "calibrate/engine=submitit"
    assert calibrate_app.rewrite_list_args(["calibrate.engine=local", "calibrate.engine.name=submitit"]) == [
        "calibrate/engine=local", "calibrate/engine=submitit"]
    node = OmegaConf.to_container(compose(args, config_name="calibrate").calibrate.engine, resolve=True)
    engine = Engine.from_node(node)
    assert (engine.name, engine.cluster, engine.folder) == ("submitit", "slurm", f"{tmp_path}/calibrate/submitit/%j")
    ex = engine.executor()
    assert ex.cluster == "slurm"
    sbatch = ex._executor._make_submission_file_text("python -m submitit.core._submit", "x")
    for line in ("#SBATCH --partition=cpu", "#SBATCH --account=def-mylab", "#SBATCH --time=120",
                 "#SBATCH --cpus-per-task=1", "#SBATCH --mem=4GB", "#SBATCH --job-name=calibrate",
                 "\nmodule load python/3.11\nsource .venv/bin/activate\n"):
        assert line in sbatch, sbatch
    assert "--qos" not in sbatch  # a null setting is not passed
    assert ex._executor.parameters["array_parallelism"] == 64
    default = OmegaConf.to_container(compose([], config_name="calibrate").calibrate.engine, resolve=True)
    assert Engine.from_node(default) == Engine() and Engine().name == "local"


@pytest.mark.parametrize("node, message", [
    ({"name": "dask"}, r"calibrate.engine.name: 'dask' \(expected one of \['local', 'submitit'\]"),
    ({"name": "submitit", "cluster": "pbs"}, r"calibrate.engine.cluster: 'pbs'"),
    ({"name": "submitit", "workers": 3}, r"calibrate.engine: unknown key\(s\) \['workers'\]"),
    ({"name": "submitit", "slurm": {"partiton": "cpu"}}, r"calibrate.engine.slurm: unknown key\(s\) \['partiton'\]"),
    ({"name": "submitit", "jobs_per_generation": 0}, r"calibrate.engine.jobs_per_generation: must be >= 1"),
    ({"name": "submitit", "timeout_min": 0}, r"calibrate.engine.timeout_min: must be >= 1"),
])
def test_bad_engine_settings_are_named(node, message):
    with pytest.raises(ValueError, match=message):
        Engine.from_node(node)
