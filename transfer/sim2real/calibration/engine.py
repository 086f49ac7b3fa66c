"""Where a CMA-ES generation's robot candidates are evaluated: ``calibrate.engine`` (``conf/calibrate/engine/``).

* ``local`` (the default): this machine's cores, joblib's loky workers (``n_jobs``), as before.
* ``submitit``: each generation's candidates are jobs of a `submitit <https://github.com/facebookincubator/submitit>`_
  executor (``submitit.AutoExecutor(folder, cluster=...)``), one ``executor.map_array`` per generation.
  ``cluster=local`` runs the jobs as subprocesses of this machine (the path a SLURM job takes: pickled function and
  arguments in ``folder``, the result read back from it), ``cluster=slurm`` submits them as one SLURM job array per
  generation, ``cluster=debug`` runs them in this process (no parallelism; for a debugger).  The same executor the
  project's Hydra launchers use (``hydra/launcher=submitit_local|submitit_slurm``), with the same settings
  (``timeout_min``, ``cpus_per_task``, ``mem_gb``, the ``slurm_*`` parameters).

Why submitit and not joblib's Dask or Ray backend: it is already installed (hydra-submitit-launcher depends on it)
and is the project's way to the cluster, so SLURM settings are written once; a SLURM job array needs no scheduler or
worker processes running beside the calibration (Dask and Ray need a cluster of their own started first, on SLURM
through dask-jobqueue or a Ray head node, and neither is a dependency); and the search is a loop of synchronous
generations of a dozen candidates that each take seconds to minutes, which a job array per generation fits: nothing
is gained from a task scheduler's fine-grained, dynamic work.

Either engine returns the results in the candidates' order and evaluates each candidate by the same function with
the same arguments, so the result of a seed does not depend on the engine (``tests/sim/test_sim_calibrate_engine.py``).
``jobs_per_generation`` splits a generation's candidates into that many contiguous chunks, one job each (null: one
job per candidate on SLURM; on ``cluster=local`` and ``debug``, ``n_jobs`` jobs, so the machine is not oversubscribed).
A finished job's files are removed once its result is read (``keep_jobs=true`` keeps them); a failed job's stay, and
its error names them.
"""
from __future__ import annotations

import contextlib
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterator, Sequence

from joblib import Parallel, delayed

__all__ = ["Engine", "ENGINES", "CLUSTERS", "engine_pool"]

ENGINES = ("local", "submitit")
CLUSTERS = ("local", "slurm", "debug")
_SLURM_KEYS = ("partition", "account", "qos", "constraint", "exclude", "gres", "comment", "array_parallelism",
               "setup", "additional_parameters", "signal_delay_s", "max_num_timeout", "mem_per_cpu")


@dataclass(frozen=True)
class Engine:
    """``calibrate.engine``: ``name`` local|submitit; the submitit executor's settings (ignored by ``local``)."""

    name: str = "local"
    cluster: str = "local"  # submitit: local | slurm | debug
    folder: str = "runs/calibrate/submitit/%j"  # submitit's job folder (%j: the job id); on SLURM a shared file system
    jobs_per_generation: int | None = None  # candidates of a generation split into this many jobs (see module doc)
    timeout_min: int = 60  # per job
    cpus_per_task: int = 1  # a candidate is single-threaded (one PyBullet client)
    mem_gb: float = 4.0
    slurm: dict = field(default_factory=dict)  # slurm_<key> parameters of submitit, without the prefix
    keep_jobs: bool = False  # keep a finished job's files (pickled call and result, logs); a failed job keeps them

    @classmethod
    def from_node(cls, node: dict | None, where: str = "calibrate.engine") -> "Engine":
        """The engine of a ``calibrate.engine`` node (``None``: local); a bad key or value is named (``where``: the
        node's key)."""
        node = dict(node or {})
        known = {"name", "cluster", "folder", "jobs_per_generation", "timeout_min", "cpus_per_task", "mem_gb", "slurm",
                 "keep_jobs"}
        unknown = sorted(set(node) - known)
        if unknown:
            raise ValueError(f"{where}: unknown key(s) {unknown} (known: {sorted(known)})")
        name = str(node.get("name", "local"))
        if name not in ENGINES:
            raise ValueError(f"{where}.name: {name!r} (expected one of {list(ENGINES)}; choose with "
                             f"calibrate/engine=local|submitit)")
        cluster = str(node.get("cluster", "local"))
        if cluster not in CLUSTERS:
            raise ValueError(f"{where}.cluster: {cluster!r} (expected one of {list(CLUSTERS)})")
        slurm = dict(node.get("slurm") or {})
        bad = sorted(set(slurm) - set(_SLURM_KEYS))
        if bad:
            raise ValueError(f"{where}.slurm: unknown key(s) {bad} (known: {sorted(_SLURM_KEYS)}; other "
                             f"sbatch options go in calibrate.engine.slurm.additional_parameters)")
        jobs = node.get("jobs_per_generation")
        if jobs is not None and int(jobs) < 1:
            raise ValueError(f"{where}.jobs_per_generation: must be >= 1 or null, got {jobs}")
        for k in ("timeout_min", "cpus_per_task"):
            if k in node and int(node[k]) < 1:
                raise ValueError(f"{where}.{k}: must be >= 1, got {node[k]}")
        if "mem_gb" in node and float(node["mem_gb"]) <= 0:
            raise ValueError(f"{where}.mem_gb: must be > 0, got {node['mem_gb']}")
        return cls(name=name, cluster=cluster, folder=str(node.get("folder", cls.folder)),
                   jobs_per_generation=None if jobs is None else int(jobs),
                   timeout_min=int(node.get("timeout_min", cls.timeout_min)),
                   cpus_per_task=int(node.get("cpus_per_task", cls.cpus_per_task)),
                   mem_gb=float(node.get("mem_gb", cls.mem_gb)), slurm={k: slurm[k] for k in sorted(slurm)},
                   keep_jobs=bool(node.get("keep_jobs", False)))

    def executor(self):
        """The submitit executor of these settings (``submitit.AutoExecutor``)."""
        import submitit  # heavy third-party import, only for this engine

        ex = submitit.AutoExecutor(folder=self.folder, cluster=self.cluster)
        params = {"timeout_min": self.timeout_min, "cpus_per_task": self.cpus_per_task, "mem_gb": self.mem_gb,
                  "name": "calibrate"}
        params.update({f"slurm_{k}": v for k, v in self.slurm.items() if v is not None})
        ex.update_parameters(**params)
        return ex


def _chunk(fn: Callable, args: Sequence[tuple]) -> list:
    """A submitit job: ``fn(*a)`` for each argument tuple of its chunk, in order."""
    return [fn(*a) for a in args]


def _split(items: list, k: int) -> list[list]:
    """``items`` in ``k`` contiguous chunks, as equal as can be, none empty."""
    k = max(1, min(k, len(items)))
    q, r = divmod(len(items), k)
    out, i = [], 0
    for j in range(k):
        n = q + (1 if j < r else 0)
        out.append(items[i:i + n])
        i += n
    return out


def _remove_job_files(job) -> None:
    """A finished job's files (its pickled call, which holds the objective's real-log data, its result and logs), and
    its folder once empty: a converged search runs thousands of jobs."""
    p = job.paths
    for f in (p.submitted_pickle, p.result_pickle, p.stdout, p.stderr, p.submission_file):
        with contextlib.suppress(OSError):
            Path(f).unlink(missing_ok=True)
    with contextlib.suppress(OSError):
        Path(p.folder).rmdir()  # only when empty (a folder shared by other jobs stays)


@contextlib.contextmanager
def engine_pool(engine: Engine | None, n_jobs: int) -> Iterator[Callable[[Callable, list], Iterator]]:
    """``with engine_pool(engine, n_jobs) as run: for res in run(fn, [args, ...]): ...``: ``fn(*args)`` for every
    argument tuple, on the engine, the results yielded in the calls' order as they come.  ``fn`` must be a module-level
    function (workers import it by its path)."""
    engine = engine or Engine()
    if engine.name == "local":
        with Parallel(n_jobs=n_jobs, backend="loky", return_as="generator") as par:
            yield lambda fn, calls: par(delayed(fn)(*a) for a in calls)
        return
    ex = engine.executor()
    local_jobs = n_jobs if n_jobs > 0 else max(1, (os.cpu_count() or 1) + 1 + n_jobs)

    def run(fn, calls):
        calls = list(calls)
        if not calls:
            return
        k = engine.jobs_per_generation or (local_jobs if engine.cluster in ("local", "debug") else len(calls))
        chunks = _split(calls, k)
        jobs = ex.map_array(_chunk, [fn] * len(chunks), chunks)
        for job in jobs:
            try:
                results = job.result()
            except Exception as exc:  # submitit's FailedJobError / UncompletedJobError carry the job's log
                for other in jobs:
                    with contextlib.suppress(Exception):
                        other.cancel(check=False)
                raise RuntimeError(f"calibrate.engine=submitit (cluster {engine.cluster}): job {job.job_id} failed "
                                   f"(its logs: {job.paths.stdout}, {job.paths.stderr}); running the calibration "
                                   f"again resumes from its last finished generation: {exc}") from exc
            if not engine.keep_jobs:
                _remove_job_files(job)
            yield from results

    yield run
