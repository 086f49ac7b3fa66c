"""MLflow tracking: one run per experiment stage, params from the resolved config, curves logged in batches.

The embedded default store is a sqlite file (``sqlite:///runs/mlflow.db``) with artifacts under ``runs/``; relative
sqlite paths are resolved against the working directory, so ``mlflow ui --backend-store-uri sqlite:///runs/mlflow.db``
run from the same place shows the runs.  Writes are retried with backoff on sqlite's "database is locked".
"""
from __future__ import annotations

import fcntl
import logging
import os
import random
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Iterable, Mapping

log = logging.getLogger(__name__)

__all__ = ["resolve_uri", "Tracker", "flatten"]

MAX_METRICS_PER_BATCH = 1000  # MLflow's log_batch limits
MAX_PARAMS_PER_BATCH = 100
MAX_PARAM_LEN = 6000


def resolve_uri(uri: str, base: Path | None = None) -> str:
    """Make a relative ``sqlite:///path`` absolute (against ``base`` or the working directory); create its folder."""
    if uri.startswith("sqlite:///") and not uri.startswith("sqlite:////"):
        p = (base or Path.cwd()) / uri[len("sqlite:///"):]
        p.parent.mkdir(parents=True, exist_ok=True)
        return "sqlite:///" + str(p.resolve())
    if uri.startswith("sqlite:////"):
        Path(uri[len("sqlite:///"):]).parent.mkdir(parents=True, exist_ok=True)
    return uri


@contextmanager
def _store_lock(uri: str):
    """Serialise first access to a sqlite store across processes: MLflow creates and migrates a new database on first
    use, and two jobs of a parallel sweep doing that at once corrupt the migration."""
    if not uri.startswith("sqlite:///"):
        yield
        return
    lock_path = Path(uri[len("sqlite:///"):] + ".lock")
    with open(lock_path, "w") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def flatten(d, prefix: str = "") -> dict:
    """Nested dicts/lists -> {"a.b.c": value}; lists of scalars become one string value."""
    out = {}
    if isinstance(d, Mapping):
        for k, v in d.items():
            out.update(flatten(v, f"{prefix}{k}."))
    elif isinstance(d, (list, tuple)) and any(isinstance(x, (Mapping, list, tuple)) for x in d):
        for i, v in enumerate(d):
            out.update(flatten(v, f"{prefix}{i}."))
    else:
        out[prefix[:-1]] = d
    return out


def _retry(fn, retries: int):
    for attempt in range(retries + 1):
        try:
            return fn()
        except Exception as e:  # MLflow wraps sqlite errors in MlflowException / OperationalError
            if "database is locked" not in str(e) or attempt == retries:
                raise
            delay = min(5.0, 0.1 * 2 ** attempt) * (0.5 + random.random())
            log.warning("MLflow store busy (database is locked); retry %d/%d in %.2fs", attempt + 1, retries, delay)
            time.sleep(delay)


class Tracker:
    """A thin MLflow client wrapper for one run.  ``Tracker(enabled=False)`` does nothing (tracking=none)."""

    def __init__(self, uri: str, experiment: str, artifact_root: str | None = None, enabled: bool = True,
                 retries: int = 5):
        self.enabled = enabled
        self.retries = retries
        self.run_id = None
        self.uri = resolve_uri(uri) if enabled else None
        if not enabled:
            return
        os.environ.setdefault("MLFLOW_ENABLE_ARTIFACTS_PROGRESS_BAR", "false")
        from mlflow.tracking import MlflowClient

        with _store_lock(self.uri):
            self.client = MlflowClient(tracking_uri=self.uri)
            self.client.search_experiments(max_results=1)  # creates / migrates the store, under the lock
            self._init_experiment(experiment, artifact_root)

    def _init_experiment(self, experiment: str, artifact_root: str | None) -> None:
        retries = self.retries
        exp = _retry(lambda: self.client.get_experiment_by_name(experiment), retries)
        if exp is None:
            loc = None
            if artifact_root and "://" not in artifact_root:
                loc = Path(artifact_root).resolve().as_uri()
                Path(artifact_root).mkdir(parents=True, exist_ok=True)
            elif artifact_root:
                loc = artifact_root
            try:
                self.experiment_id = _retry(lambda: self.client.create_experiment(experiment, artifact_location=loc), retries)
            except Exception:  # created concurrently by another job
                self.experiment_id = self.client.get_experiment_by_name(experiment).experiment_id
        else:
            self.experiment_id = exp.experiment_id

    @contextmanager
    def run(self, run_name: str, tags: Mapping[str, str] | None = None):
        if not self.enabled:
            yield self
            return
        r = _retry(lambda: self.client.create_run(self.experiment_id, run_name=run_name, tags=dict(tags or {})),
                   self.retries)
        self.run_id = r.info.run_id
        try:
            yield self
        except BaseException as e:
            # a crash leaves a FAILED run with its traceback; an interruption (SIGTERM, Ctrl-C) a KILLED one
            status = "KILLED" if isinstance(e, (KeyboardInterrupt, SystemExit)) else "FAILED"
            try:
                import tempfile
                import traceback

                with tempfile.TemporaryDirectory() as d:
                    tb = Path(d) / "traceback.txt"
                    tb.write_text("".join(traceback.format_exception(e)))
                    self.client.log_artifact(self.run_id, str(tb))
            finally:
                _retry(lambda: self.client.set_terminated(self.run_id, status), self.retries)
            raise
        _retry(lambda: self.client.set_terminated(self.run_id, "FINISHED"), self.retries)

    def log_params(self, params: Mapping) -> None:
        if not self.enabled:
            return
        from mlflow.entities import Param

        items = [Param(str(k)[:250], str(v)[:MAX_PARAM_LEN]) for k, v in params.items()]
        for i in range(0, len(items), MAX_PARAMS_PER_BATCH):
            chunk = items[i:i + MAX_PARAMS_PER_BATCH]
            _retry(lambda: self.client.log_batch(self.run_id, params=chunk), self.retries)

    def log_metrics(self, metrics: Mapping[str, float], step: int = 0) -> None:
        self.log_points(((k, v, step) for k, v in metrics.items()))

    def log_points(self, points: Iterable[tuple]) -> None:
        """Log (key, value, step) points in batches of up to 1000 (one MLflow call per batch)."""
        if not self.enabled:
            return
        from mlflow.entities import Metric

        now = int(time.time() * 1000)
        ms = [Metric(k, float(v), now, int(s)) for k, v, s in points]
        for i in range(0, len(ms), MAX_METRICS_PER_BATCH):
            chunk = ms[i:i + MAX_METRICS_PER_BATCH]
            _retry(lambda: self.client.log_batch(self.run_id, metrics=chunk), self.retries)

    def log_artifact(self, path, artifact_path: str | None = None) -> None:
        if self.enabled:
            _retry(lambda: self.client.log_artifact(self.run_id, str(path), artifact_path), self.retries)

    def log_artifacts(self, folder, artifact_path: str | None = None) -> None:
        if self.enabled:
            _retry(lambda: self.client.log_artifacts(self.run_id, str(folder), artifact_path), self.retries)

    def set_tags(self, tags: Mapping[str, str]) -> None:
        if self.enabled:
            for k, v in tags.items():
                _retry(lambda: self.client.set_tag(self.run_id, k, str(v)), self.retries)

    def artifact_uri(self) -> str | None:
        return self.client.get_run(self.run_id).info.artifact_uri if self.enabled else None
