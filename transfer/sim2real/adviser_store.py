"""An adviser in MLflow (Sherstan & Pilarski, Fig. 6: the frozen GVFs carried from simulation to the robot).

:func:`log_adviser` logs an adviser (:class:`gvf.advisers.Adviser`, plain files) twice: the folder as the run
artifact ``adviser`` and, for the model registry, an MLflow pyfunc model (defined from code,
``transfer/sim2real/adviser_model.py``, so nothing is pickled) whose ``predict`` takes a table of signals and returns
the adviser's predictions.  :func:`load_adviser` accepts a local path, ``runs:/RUN_ID/adviser`` or
``models:/NAME/VERSION`` and always reads the plain files.
"""
from __future__ import annotations

import functools
import tempfile
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import pandas as pd

from gvf.advisers import Adviser, AdviserError, find_adviser_folder

__all__ = ["load_adviser", "log_adviser"]


def load_adviser(uri: str, tracking_uri: str | None = None) -> Adviser:
    """Load an adviser from a local folder, ``runs:/RUN_ID/adviser`` or ``models:/NAME/VERSION`` (from the store at
    ``tracking_uri``, which is also the registry; no process-wide MLflow setting is changed)."""
    uri = str(uri)
    if uri.startswith(("runs:/", "models:/", "mlflow-artifacts:/", "file:")):
        import mlflow  # heavy (seconds to import): only a run that logs or fetches an adviser pays it
        from mlflow.exceptions import MlflowException  # heavy (seconds to import): only where MLflow is used

        try:
            if uri.startswith("models:/"):  # resolved with our own client: MLflow's models:/ repository reads the
                uri = _model_source(uri, tracking_uri)  # process-wide registry URI, whatever is passed
            local = Path(mlflow.artifacts.download_artifacts(artifact_uri=uri, tracking_uri=tracking_uri,
                                                             registry_uri=tracking_uri))
        except (MlflowException, OSError) as e:
            raise AdviserError(f"adviser: cannot fetch '{uri}' from {tracking_uri or 'the default store'}: {e}") from None
        return Adviser.load(find_adviser_folder(local))
    p = Path(uri)
    if not p.exists():
        raise AdviserError(f"adviser: '{uri}' is neither a folder nor an MLflow URI (runs:/..., models:/...)")
    return Adviser.load(find_adviser_folder(p))


def _model_source(uri: str, registry_uri: str | None) -> str:
    """``models:/NAME/VERSION`` or ``models:/NAME@ALIAS`` -> the artifact URI of that model version."""
    from mlflow.tracking import (
        MlflowClient,  # heavy (seconds to import): only a run that logs or fetches an adviser pays it
    )

    client = MlflowClient(tracking_uri=registry_uri, registry_uri=registry_uri)
    ref = uri[len("models:/"):]
    if "@" in ref:
        name, alias = ref.split("@", 1)
        version = client.get_model_version_by_alias(name, alias).version
    else:
        name, _, version = ref.partition("/")
        if not version.isdigit():
            raise AdviserError(f"adviser: '{uri}': expected models:/NAME/VERSION (a number) or models:/NAME@ALIAS")
    return client.get_model_version_download_uri(name, version)


def log_adviser(run, adviser: Adviser, folder: Path, registered_name: str | None = None) -> dict:
    """Save the adviser to ``folder``; log it to ``run`` (a :class:`transfer.infra.tracking.Run`) as the artifact
    ``adviser`` and as an MLflow pyfunc model (artifact ``adviser_model``), registered under ``registered_name`` when
    given.  Uses the run's own client: no fluent run, no process-wide URI.  Returns the URIs."""

    adviser.save(folder)
    if not run.enabled:
        return {"path": str(folder)}
    run.log_artifacts(folder, "adviser")
    out = {"path": str(folder), "run_uri": f"runs:/{run.run_id}/adviser",
           "model_uri": f"runs:/{run.run_id}/adviser_model"}
    import mlflow.pyfunc  # heavy (seconds to import): only a run that logs or fetches an adviser pays it

    code = Path(__file__).with_name("adviser_model.py")
    example = pd.DataFrame({s: [float(x["low"])] for s, x in zip(adviser.signals, adviser.spec["signals"])})
    with tempfile.TemporaryDirectory() as d:
        model_dir = Path(d) / "adviser_model"
        mlflow.pyfunc.save_model(str(model_dir), python_model=str(code), artifacts={"adviser": str(folder)},
                                 input_example=example, pip_requirements=model_requirements())
        run.log_artifacts(model_dir, "adviser_model")
    if registered_name:
        out["registered"] = _register(run, registered_name)
    return out


#: What the adviser model's ``predict`` needs (``adviser_model.py``: MLflow, pandas, and ``gvf.advisers`` with numpy and
#: scipy), pinned by :func:`model_requirements`; MLflow adds itself.
MODEL_PACKAGES = ("gvf-transfer", "numpy", "pandas", "scipy", "cloudpickle")


@functools.lru_cache(maxsize=1)
def model_requirements() -> list[str]:
    """The adviser model's pip requirements, :data:`MODEL_PACKAGES` pinned to the installed versions.  Given, they
    spare MLflow inferring them, which loads the model in a subprocess (seconds per adviser)."""
    out = []
    for name in MODEL_PACKAGES:
        try:
            out.append(f"{name}=={version(name)}")
        except PackageNotFoundError:  # run from a checkout without installing it: unpinned
            out.append(name)
    return out


def _register(run, name: str) -> str:
    """A new version of the registered model ``name`` from the run's ``adviser_model`` artifact."""
    from mlflow.exceptions import (
        MlflowException,  # heavy (seconds to import): only a run that logs or fetches an adviser pays it
    )
    from mlflow.tracking import MlflowClient  # heavy (seconds to import): only where MLflow is used

    client = MlflowClient(tracking_uri=run.tracker.uri, registry_uri=run.tracker.uri)
    try:
        client.create_registered_model(name)
    except MlflowException as e:  # it exists (maybe created a moment ago by a parallel job)
        if "already exists" not in str(e).lower() and "RESOURCE_ALREADY_EXISTS" not in str(e):
            raise
    mv = client.create_model_version(name, source=f"{run.artifact_uri()}/adviser_model", run_id=run.run_id)
    return f"models:/{name}/{mv.version}"
