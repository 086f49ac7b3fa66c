"""MLflow tracking: one run per experiment stage, params from the resolved config, curves logged in batches.

The embedded default store is a sqlite file (``sqlite:///runs/mlflow.db``) with artifacts under ``runs/``; relative
sqlite paths are resolved against the working directory, so ``mlflow ui --backend-store-uri sqlite:///runs/mlflow.db``
run from the same place shows the runs.  Writes are retried with backoff on sqlite's "database is locked".
"""
from __future__ import annotations

import logging
import os
import random
import re
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Iterable, Mapping

from .locks import locked

log = logging.getLogger(__name__)

__all__ = ["resolve_uri", "Tracker", "Run", "flatten", "sweep_tag", "sweep_filter", "tracker_from"]

MAX_PARAM_LEN = 6000
PARAM_NAME_BAD = re.compile(r"[^\w.\- /:]")
#: Characters MLflow allows in a tag key; a sweep name becomes part of one (its membership tag).
TAG_KEY_CHARS = re.compile(r"^[\w.\- /]+$")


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
    with locked(Path(uri[len("sqlite:///"):])):
        yield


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


def sweep_tag(sweep: str) -> str:
    """The tag that marks a run as a member of ``sweep`` (value "1"): one tag per sweep, found by exact match."""
    if not TAG_KEY_CHARS.match(str(sweep)):
        raise ValueError(f"transfer.sweep: '{sweep}' is not a valid sweep name (letters, digits, '_', '-', '.', ' ', "
                         "'/' only: it becomes an MLflow tag key)")
    return f"sweep/{sweep}"


def sweep_filter(sweep: str) -> str:
    """MLflow search filter for the runs of a sweep."""
    return f"tags.`{sweep_tag(sweep)}` = '1'"


class Run:
    """One MLflow run being logged to (what :meth:`Tracker.run` yields).  With tracking disabled every method does
    nothing and ``run_id`` is None."""

    def __init__(self, tracker: "Tracker", run_id: str | None):
        self.tracker = tracker
        self.run_id = run_id
        self.enabled = tracker.enabled and run_id is not None

    def _call(self, fn):
        return _retry(fn, self.tracker.retries)

    def log_params(self, params: Mapping) -> None:
        if self.enabled:
            from mlflow.entities import Param

            # MLflow allows [\w.\- /:] in a name: others (a glob's '*' in a config path) become '_'
            items = [Param(PARAM_NAME_BAD.sub("_", str(k))[:250], str(v)[:MAX_PARAM_LEN]) for k, v in params.items()]
            self._call(lambda: self.tracker.client.log_batch(self.run_id, params=items))

    def log_metrics(self, metrics: Mapping[str, float], step: int = 0) -> None:
        self.log_points((k, v, step) for k, v in metrics.items())

    def log_points(self, points: Iterable[tuple]) -> None:
        """Log (key, value, step) points in one ``log_batch`` call (MLflow splits it into its own batches)."""
        if self.enabled:
            from mlflow.entities import Metric

            now = int(time.time() * 1000)
            ms = [Metric(k, float(v), now, int(s)) for k, v, s in points]
            if ms:
                self._call(lambda: self.tracker.client.log_batch(self.run_id, metrics=ms))

    def set_tags(self, tags: Mapping[str, str]) -> None:
        if self.enabled and tags:
            from mlflow.entities import RunTag

            items = [RunTag(str(k), str(v)) for k, v in tags.items()]
            self._call(lambda: self.tracker.client.log_batch(self.run_id, tags=items))

    def log_artifact(self, path, artifact_path: str | None = None) -> None:
        if self.enabled:
            self._call(lambda: self.tracker.client.log_artifact(self.run_id, str(path), artifact_path))

    def log_artifacts(self, folder, artifact_path: str | None = None) -> None:
        if self.enabled:
            self._call(lambda: self.tracker.client.log_artifacts(self.run_id, str(folder), artifact_path))

    def artifact_uri(self) -> str | None:
        return self.tracker.client.get_run(self.run_id).info.artifact_uri if self.enabled else None


class Tracker:
    """An MLflow client bound to one store and experiment; :meth:`run` starts runs.  ``Tracker(enabled=False)`` does
    nothing (tracking=none)."""

    def __init__(self, uri: str, experiment: str, artifact_root: str | None = None, enabled: bool = True,
                 retries: int = 5):
        self.enabled = enabled
        self.retries = retries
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
        """A new run, as a :class:`Run` handle: ``with tracker.run(name, tags) as run: run.log_metrics(...)``.  It
        ends FINISHED; FAILED (with ``traceback.txt``) if the block raises; KILLED on SIGTERM / Ctrl-C."""
        if not self.enabled:
            yield Run(self, None)
            return
        r = _retry(lambda: self.client.create_run(self.experiment_id, run_name=run_name, tags=dict(tags or {})),
                   self.retries)
        handle = Run(self, r.info.run_id)
        try:
            yield handle
        except BaseException as e:
            # a crash leaves a FAILED run with its traceback; an interruption (SIGTERM, Ctrl-C) a KILLED one
            status = "KILLED" if isinstance(e, (KeyboardInterrupt, SystemExit)) else "FAILED"
            try:
                import tempfile
                import traceback

                with tempfile.TemporaryDirectory() as d:
                    tb = Path(d) / "traceback.txt"
                    tb.write_text("".join(traceback.format_exception(e)))
                    self.client.log_artifact(handle.run_id, str(tb))
            finally:
                _retry(lambda: self.client.set_terminated(handle.run_id, status), self.retries)
            raise
        _retry(lambda: self.client.set_terminated(handle.run_id, "FINISHED"), self.retries)

    def existing(self, run_id: str) -> Run:
        """A handle to log to a run that exists already (e.g. to add a sweep's membership tag)."""
        return Run(self, run_id)

    def add_to_sweep(self, run_id: str, sweep: str) -> None:
        self.existing(run_id).set_tags({sweep_tag(sweep): "1"})


def tracker_from(settings, experiment: str) -> Tracker:
    """The Tracker of a ``tracking`` settings object (``transfer.config.TrackingConfig``: uri, experiment_name,
    artifact_root, enabled, retries) for ``experiment`` (unless the settings name their own)."""
    return Tracker(settings.uri, settings.experiment_name or experiment, settings.artifact_root,
                   enabled=settings.enabled, retries=settings.retries)
