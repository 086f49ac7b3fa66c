"""What a sweep's console shows: one line per job (the headline GVFs and the mean over all where every GVF does not
fit), the launchers' lines shortened or dropped."""
import logging

import numpy as np
import pytest

from transfer.experiments.common import gvf_table
from transfer.infra.console import SweepConsole


def test_a_job_is_one_line_of_its_headline_and_the_mean_over_every_gvf():
    rng = np.random.default_rng(0)
    names = [f"light_bump_{s}_{k}" for s in ("left", "front_left", "center_left", "right") for k in (8, 32)]
    metrics = {f"nrmse/{n}": float(rng.uniform(0, 1)) for n in names}
    metrics["auc_nrmse/light_bump_left_8"] = 9.0  # not an NRMSE: not shown
    header, row = gvf_table("#3 bank·α0.3·R3_wall_1·s0", metrics, width=80,
                            headline=["light_bump_left_8", "light_bump_center_left_8", "not_a_gvf"])
    cols = header.split(" NRMSE over")[0].split()
    assert cols == ["light_bump_left_8", "light_bump_center_left_8", "mean", "of", "8"]
    values = row.split()
    assert "\n" not in row and values[-2:] == ["#3", "bank·α0.3·R3_wall_1·s0"] and len(values) == 5
    assert float(values[0]) == pytest.approx(metrics["nrmse/light_bump_left_8"], abs=5e-4)
    assert float(values[1]) == pytest.approx(metrics["nrmse/light_bump_center_left_8"], abs=5e-4)
    plain_mean = sum(metrics[f"nrmse/{n}"] for n in names) / len(names)
    assert float(values[2]) == pytest.approx(plain_mean, abs=5e-4)
    # without a headline: every GVF, wrapped into blocks that fit the width
    header, row = gvf_table("#3", metrics, width=80)
    assert header == "" and all(n in row for n in names)
    # where every GVF fits in the width, every GVF, headline or not
    header, row = gvf_table("#3", metrics, width=200, headline=["light_bump_left_8"])
    assert header.split(" NRMSE over")[0].split() == names


def _record(msg, args=None):
    return logging.LogRecord("hydra", logging.INFO, "", 0, msg, args, None)


def test_the_sweep_console_shortens_joblibs_line_and_drops_the_per_job_overrides():
    f = SweepConsole()
    r = _record("Joblib.Parallel(n_jobs=2,backend=loky,prefer=processes,require=None,verbose=0,timeout=None,"
                "pre_dispatch=2*n_jobs,batch_size=auto,temp_folder=None,max_nbytes=None,mmap_mode=r) is launching "
                "%d jobs", (60,))
    assert f.filter(r) and r.getMessage() == "Launching 60 jobs on 2 joblib workers"
    assert not f.filter(_record("\t#3 : adviser=frozen seed=1"))
    kept = _record("Launching jobs, sweep output dir : runs/multirun/x")
    assert f.filter(kept) and kept.getMessage() == "Launching jobs, sweep output dir : runs/multirun/x"
