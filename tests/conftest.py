from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CONF = ROOT / "conf"


@pytest.fixture
def compose():
    """Compose the real config tree with overrides (as `python -m transfer.app` would)."""
    from hydra import compose as hydra_compose, initialize_config_dir
    import transfer.config  # noqa: F401  (registers the schema)

    def _compose(*overrides, config_name="config"):
        with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
            return hydra_compose(config_name=config_name, overrides=list(overrides))

    return _compose


@pytest.fixture(scope="session")
def mlflow_template(tmp_path_factory):
    """An empty MLflow sqlite store, created and migrated by MLflow once per session (that takes 5-10 s here)."""
    from mlflow.tracking import MlflowClient

    path = tmp_path_factory.mktemp("mlflow-template") / "mlflow.db"
    MlflowClient(f"sqlite:///{path}").search_experiments()
    return path


@pytest.fixture(autouse=True)
def _fresh_stores_from_the_template(request, monkeypatch):
    """A Tracker opening a sqlite store that does not exist yet starts from a copy of the session's empty store instead
    of creating and migrating one (the same file MLflow would make; jobs in subprocesses still make their own).
    ``@pytest.mark.fresh_store`` opts out."""
    if request.node.get_closest_marker("fresh_store"):
        yield
        return
    import shutil

    import transfer.tracking as tracking

    template = request.getfixturevalue("mlflow_template")
    resolve = tracking.resolve_uri

    def resolve_from_template(uri: str, base=None) -> str:
        out = resolve(uri, base)
        if out.startswith("sqlite:///"):
            p = Path(out[len("sqlite:///"):])
            if not p.exists():
                shutil.copy(template, p)
        return out

    monkeypatch.setattr(tracking, "resolve_uri", resolve_from_template)
    yield
