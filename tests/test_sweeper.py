"""hydra/sweeper=covering (hydra_plugins/transfer_sweeper/covering.py): every swept value is composed before any job
starts, with a covering set of the batch instead of every job."""
import itertools
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hydra_plugins.transfer_sweeper.covering import covering_jobs

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("sizes", [(4, 3, 5), (1, 7), (2, 2, 2, 2), (6,), (3, 1, 1)])
def test_a_covering_set_has_every_swept_value_and_no_more_jobs_than_the_longest_sweep(sizes):
    batch = [[f"k{d}=v{i}" for d, i in enumerate(job)] for job in itertools.product(*[range(n) for n in sizes])]
    rng = np.random.default_rng(len(batch))
    order = rng.permutation(len(batch))  # the covering must not depend on the order of the product
    batch = [batch[i] for i in order]
    chosen = covering_jobs(batch)
    every = {o for job in batch for o in job}
    assert {o for i in chosen for o in batch[i]} == every
    # a job holds one value of each key, so a covering needs at least max(n) jobs; the greedy one uses exactly that
    assert len(chosen) == max(sizes) and len(set(chosen)) == len(chosen)


def test_a_bad_value_stops_the_sweep_before_any_job_starts(tmp_path):
    done = subprocess.run([sys.executable, "-m", "transfer.app", "-m", "experiment=smoke", "seed=0,1,2",
                           "learner.alpha=0.1,not_a_number", f"paths.root={tmp_path}", "progress=false"],
                          cwd=ROOT, capture_output=True, text=True, timeout=120)
    out = done.stdout + done.stderr
    assert done.returncode != 0 and "not_a_number" in out
    assert "Launching" not in out and not list(tmp_path.rglob("summary.json"))
