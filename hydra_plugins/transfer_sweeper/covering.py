"""``hydra/sweeper=covering`` (conf/config.yaml's default): Hydra's basic sweeper -- the same cartesian product of
the swept values, the same batches, the same launcher -- except that before launching a batch it composes a
*covering set* of its jobs instead of every one.

Why: the basic sweeper composes the config of every job of a batch in the launching process, to catch a composition
error before any job starts (``Sweeper.validate_batch_is_legal``); the launcher's workers then compose each job again.
Here one composition takes about 1 s (75 config files), so a 60-job sweep waited about a minute before its first
job.  A covering set still composes every swept value: the jobs are chosen greedily until each ``key=value`` of the
batch's overrides is in at least one of them (for a product of sweeps of n_1, ..., n_k values that is max(n_i)
jobs, not their product).  An error that only a *combination* of values makes is then found by the job that has it,
when it starts; its message is the same.

Hydra's public API has no basic-sweeper class to extend (it lives in ``hydra._internal.core_plugins``, the class
``hydra/sweeper=basic`` names), so this subclasses it there; only :meth:`validate_batch_is_legal` differs.
"""
from __future__ import annotations

from typing import List, Sequence

from hydra._internal.core_plugins.basic_sweeper import BasicSweeper

__all__ = ["CoveringSweeper", "covering_jobs"]
# Its config is conf/hydra/sweeper/covering.yaml (no dataclass here: Hydra's plugin scanner runs this module before
# it is in sys.modules, where a module-level dataclass cannot be made).


def covering_jobs(batch: Sequence[Sequence[str]]) -> List[int]:
    """Indices of jobs of ``batch`` (each a list of ``key=value`` overrides) such that every override of the batch is
    in at least one of them: greedily, the job that adds the most overrides not yet covered (the first such job on a
    tie), until none is left."""
    uncovered = {o for job in batch for o in job}
    chosen: List[int] = []
    while uncovered:
        best = max(range(len(batch)), key=lambda i: (len(uncovered.intersection(batch[i])), -i))
        chosen.append(best)
        uncovered.difference_update(batch[best])
    return sorted(chosen)


class CoveringSweeper(BasicSweeper):
    """:class:`BasicSweeper` that composes a covering set of each batch (:func:`covering_jobs`) before launching it."""

    def validate_batch_is_legal(self, batch: Sequence[Sequence[str]]) -> None:
        super().validate_batch_is_legal([batch[i] for i in covering_jobs(batch)] if batch else batch)
