"""MLflow tracking: one run per experiment stage, params from the resolved config, curves logged in batches.

The embedded default store is a sqlite file (``sqlite:///runs/mlflow.db``) with artifacts under ``runs/``; relative
sqlite paths are resolved against the working directory, so ``mlflow ui --backend-store-uri sqlite:///runs/mlflow.db``
run from the same place shows the runs.  Writes are retried with backoff on sqlite's "database is locked".

A :class:`Tracker` is bound to one MLflow experiment; :meth:`Tracker.companion` gives the tracker of a related
experiment (``<experiment>/<suffix>``, created on first use), so that an experiment's default view holds only runs
that compare with each other.  New experiments are marked as model-training experiments (:data:`KIND_TAG`) and get
a description (:data:`NOTE_TAG`) when one is given; neither is overwritten once set.

``tracker.run(name, tags, batch=True)`` keeps what the block logs (params, metrics, tags) and sends it in one
``log_batch`` when the run ends (also when it fails), instead of one store transaction per call: a job's run costs
its creation, one batch (MLflow splits it into its own chunks), its artifacts and its end.
"""
from __future__ import annotations

import logging
import os
import random
import re
import tempfile
import time
import traceback
from contextlib import contextmanager
from pathlib import Path
from typing import Iterable, Mapping

from transfer.infra.locks import locked

log = logging.getLogger(__name__)

__all__ = ["resolve_uri", "Tracker", "Run", "flatten", "sweep_tag", "search_all", "sweep_filter", "tracker_from",
           "KIND_TAG", "MODEL_TRAINING", "NOTE_TAG"]

#: The experiment tag MLflow's UI reads for an experiment's kind, and its value for model training (MLflow >= 3.0;
#: the 3.18 UI takes the kind from its GenAI / Model training switch or a ``workflowType`` URL parameter instead).
KIND_TAG, MODEL_TRAINING = "mlflow.experimentKind", "custom_model_development"
#: The tag holding an experiment's (or a run's) description, Markdown, shown above the runs table.
NOTE_TAG = "mlflow.note.content"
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


def _set_experiment_tag(client, experiment_id: str, key: str, value: str, retries: int) -> None:
    """``client.set_experiment_tag`` safe against a concurrent setter: MLflow's SQL store merges the tag (select, then
    insert when absent), so two jobs setting a new tag at once can fail with a UNIQUE-constraint error; the tag then
    exists and setting it again updates it."""
    for attempt in range(3):
        try:
            return _retry(lambda: client.set_experiment_tag(experiment_id, key, value), retries)
        except Exception as e:
            if "UNIQUE constraint" not in str(e) or attempt == 2:
                raise
            time.sleep(0.05 * (1 + random.random()))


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
    nothing and ``run_id`` is None.  ``batch``: params, metrics and tags are kept until :meth:`flush` (which
    :meth:`Tracker.run` calls when the run ends) and sent in one ``log_batch``; artifacts are logged at once."""

    def __init__(self, tracker: "Tracker", run_id: str | None, batch: bool = False):
        self.tracker = tracker
        self.run_id = run_id
        self.enabled = tracker.enabled and run_id is not None
        self.batch = batch
        self._params: dict = {}
        self._metrics: list = []
        self._tags: dict = {}

    def _call(self, fn):
        return _retry(fn, self.tracker.retries)

    def log_params(self, params: Mapping) -> None:
        if self.enabled:
            from mlflow.entities import Param  # heavy (seconds to import): only where MLflow is used

            # MLflow allows [\w.\- /:] in a name: others (a glob's '*' in a config path) become '_'
            items = [Param(PARAM_NAME_BAD.sub("_", str(k))[:250], str(v)[:MAX_PARAM_LEN]) for k, v in params.items()]
            if not self.batch:
                self._call(lambda: self.tracker.client.log_batch(self.run_id, params=items))
                return
            for p in items:
                if self._params.get(p.key, p).value != p.value:  # as MLflow refuses a param changed on a run
                    raise ValueError(f"MLflow run {self.run_id}: param '{p.key}' logged twice with different values "
                                     f"('{self._params[p.key].value}', then '{p.value}')")
                self._params[p.key] = p

    def log_metrics(self, metrics: Mapping[str, float], step: int = 0) -> None:
        self.log_points((k, v, step) for k, v in metrics.items())

    def log_points(self, points: Iterable[tuple]) -> None:
        """Log (key, value, step) points in one ``log_batch`` call (MLflow splits it into its own batches)."""
        if self.enabled:
            from mlflow.entities import Metric  # heavy (seconds to import): only where MLflow is used

            now = int(time.time() * 1000)
            ms = [Metric(k, float(v), now, int(s)) for k, v, s in points]
            if self.batch:
                self._metrics += ms
            elif ms:
                self._call(lambda: self.tracker.client.log_batch(self.run_id, metrics=ms))

    def set_tags(self, tags: Mapping[str, str]) -> None:
        if self.enabled and tags:
            from mlflow.entities import RunTag  # heavy (seconds to import): only where MLflow is used

            items = [RunTag(str(k), str(v)) for k, v in tags.items()]
            if self.batch:
                self._tags.update((t.key, t) for t in items)
                return
            self._call(lambda: self.tracker.client.log_batch(self.run_id, tags=items))

    def flush(self) -> None:
        """Send what a batched run kept (one ``log_batch``; MLflow splits it into chunks of its size limits)."""
        if not (self.enabled and (self._params or self._metrics or self._tags)):
            return
        params, metrics, tags = list(self._params.values()), self._metrics, list(self._tags.values())
        self._params, self._metrics, self._tags = {}, [], {}
        self._call(lambda: self.tracker.client.log_batch(self.run_id, metrics=metrics, params=params, tags=tags))

    def log_artifact(self, path, artifact_path: str | None = None) -> None:
        if self.enabled:
            self._call(lambda: self.tracker.client.log_artifact(self.run_id, str(path), artifact_path))

    def log_artifacts(self, folder, artifact_path: str | None = None) -> None:
        if self.enabled:
            self._call(lambda: self.tracker.client.log_artifacts(self.run_id, str(folder), artifact_path))

    def delete_artifacts(self, artifact_path: str) -> None:
        """Remove the run's artifacts under ``artifact_path`` (to replace them), where the artifact store can."""
        if self.enabled:
            from mlflow.store.artifact.artifact_repository_registry import get_artifact_repository

            repo = get_artifact_repository(self.artifact_uri(), tracking_uri=self.tracker.uri)
            self._call(lambda: repo.delete_artifacts(artifact_path))

    def artifact_uri(self) -> str | None:
        return self.tracker.client.get_run(self.run_id).info.artifact_uri if self.enabled else None


class Tracker:
    """An MLflow client bound to one store and experiment; :meth:`run` starts runs.  ``Tracker(enabled=False)`` does
    nothing (tracking=none).  ``experiment_tags``: set on the experiment where it has none of that name yet (its
    description, saved views ...; the kind :data:`KIND_TAG` always); ``lazy``: create the experiment on first use."""

    def __init__(self, uri: str, experiment: str, artifact_root: str | None = None, enabled: bool = True,
                 retries: int = 5, experiment_tags: Mapping[str, str] | None = None, lazy: bool = False,
                 _client=None):
        self.enabled = enabled
        self.retries = retries
        self.experiment = experiment
        self.artifact_root = artifact_root
        self.initial_tags = {KIND_TAG: MODEL_TRAINING, **dict(experiment_tags or {})}
        self._experiment_id = None
        self._companions: dict = {}
        self.uri = (uri if _client is not None else resolve_uri(uri)) if enabled else None
        if not enabled:
            return
        os.environ.setdefault("MLFLOW_ENABLE_ARTIFACTS_PROGRESS_BAR", "false")
        if _client is not None:
            self.client = _client
            if not lazy:
                self._init_experiment()
            return
        from mlflow.tracking import MlflowClient  # heavy (seconds to import): only where MLflow is used

        with _store_lock(self.uri):
            self.client = MlflowClient(tracking_uri=self.uri)
            self.client.search_experiments(max_results=1)  # creates / migrates the store, under the lock
            if not lazy:
                self._init_experiment()

    @property
    def experiment_id(self) -> str:
        if self._experiment_id is None:
            self._init_experiment()
        return self._experiment_id

    def _init_experiment(self) -> None:
        if self._experiment_id is not None:
            return
        retries, name = self.retries, self.experiment
        exp = _retry(lambda: self.client.get_experiment_by_name(name), retries)
        if exp is None:
            loc, root = None, self.artifact_root
            if root and "://" not in root:
                loc = Path(root).resolve().as_uri()
                Path(root).mkdir(parents=True, exist_ok=True)
            elif root:
                loc = root
            try:
                self._experiment_id = _retry(lambda: self.client.create_experiment(name, artifact_location=loc),
                                             retries)
            except Exception:  # created concurrently by another job
                self._experiment_id = self.client.get_experiment_by_name(name).experiment_id
            have = {}
        else:
            self._experiment_id = exp.experiment_id
            have = exp.tags
        for k, v in self.initial_tags.items():
            if k not in have:
                _set_experiment_tag(self.client, self._experiment_id, k, str(v), retries)

    def companion(self, suffix: str, experiment_tags: Mapping[str, str] | None = None) -> "Tracker":
        """The tracker of the experiment ``<this experiment>/<suffix>`` in the same store (same client), created on its
        first run: where the runs go that do not compare with this experiment's (stages, reports)."""
        if not self.enabled:
            return Tracker("", f"{self.experiment}/{suffix}", enabled=False)
        key = (suffix, tuple(sorted((experiment_tags or {}).items())))
        if key not in self._companions:  # one per process and suffix: its experiment is looked up once
            self._companions[key] = Tracker(self.uri, f"{self.experiment}/{suffix}", self.artifact_root,
                                            retries=self.retries, experiment_tags=experiment_tags, lazy=True,
                                            _client=self.client)
        return self._companions[key]

    def experiment_tags(self) -> dict:
        return dict(_retry(lambda: self.client.get_experiment(self.experiment_id).tags, self.retries))

    def set_experiment_tags(self, tags: Mapping[str, str]) -> None:
        for k, v in tags.items():
            _set_experiment_tag(self.client, self.experiment_id, str(k), str(v), self.retries)

    def find_runs(self, filter_string: str, max_results: int = 100) -> list:
        """This experiment's runs matching ``filter_string``, the newest first."""
        return _retry(lambda: self.client.search_runs([self.experiment_id], filter_string, max_results=max_results,
                                                      order_by=["attributes.start_time DESC"]), self.retries)

    @contextmanager
    def run(self, run_name: str, tags: Mapping[str, str] | None = None, run_id: str | None = None,
            batch: bool = False):
        """A new run, as a :class:`Run` handle: ``with tracker.run(name, tags) as run: run.log_metrics(...)``.  It
        ends FINISHED; FAILED (with ``traceback.txt``) if the block raises; KILLED on SIGTERM / Ctrl-C.  ``run_id``:
        reopen that run instead (RUNNING again, renamed, tags added) to update it.  ``batch``: what the block logs
        is sent in one ``log_batch`` as the run ends (:class:`Run`), also when it fails."""
        if not self.enabled:
            yield Run(self, None)
            return
        if run_id is None:
            r = _retry(lambda: self.client.create_run(self.experiment_id, run_name=run_name, tags=dict(tags or {})),
                       self.retries)
            handle = Run(self, r.info.run_id, batch=batch)
        else:
            handle = Run(self, run_id, batch=batch)
            _retry(lambda: self.client.update_run(run_id, status="RUNNING", name=run_name), self.retries)
            handle.set_tags(dict(tags or {}))
        try:
            yield handle
            handle.flush()
        except BaseException as e:
            # a crash leaves a FAILED run with its traceback; an interruption (SIGTERM, Ctrl-C) a KILLED one
            status = "KILLED" if isinstance(e, (KeyboardInterrupt, SystemExit)) else "FAILED"
            try:
                try:
                    handle.flush()  # what was logged before the failure, as an unbatched run would have it
                except Exception as flush_error:  # (or the flush itself failed: what it kept is gone)
                    log.warning("MLflow run %s: could not log what it kept (%s)", handle.run_id, flush_error)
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


def tracker_from(settings, experiment: str, experiment_tags: Mapping[str, str] | None = None) -> Tracker:
    """The Tracker of a ``tracking`` settings object (``transfer.config.TrackingConfig``: uri, experiment_name,
    artifact_root, enabled, retries) for ``experiment`` (unless the settings name their own); ``experiment_tags``:
    set where the experiment has none of that name yet."""
    return Tracker(settings.uri, settings.experiment_name or experiment, settings.artifact_root,
                   enabled=settings.enabled, retries=settings.retries, experiment_tags=experiment_tags)


def search_all(client, experiment_ids, filter_string: str) -> list:
    """Every run of ``experiment_ids`` that ``filter_string`` matches, page after page (MLflow returns at most
    ``max_results`` runs a call)."""
    runs, token = [], None
    while True:
        page = client.search_runs(list(experiment_ids), filter_string, max_results=1000, page_token=token)
        runs += list(page)
        token = page.token
        if not token:
            return runs
