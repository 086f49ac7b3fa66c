from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CONF = ROOT / "conf"


@pytest.fixture
def compose():
    """Compose the real config tree with overrides (as `python -m transfer.app` would)."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir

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

    import transfer.infra.tracking as tracking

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


@pytest.fixture(scope="session")
def handmade_adviser():
    """``make(cfg, folder, level=1200)``: an adviser for experiment=reflex_control's question over its features,
    least-squares fitted to "a centre light bump reads above ``level`` and no bumper is closed" (the reflex then fires
    on approach, whatever was learned), saved to ``folder`` for ``adviser.uri=folder``."""
    import numpy as np

    def make(cfg, folder, level: float = 1200.0):
        from omegaconf import OmegaConf

        from gvf.advisers import Adviser
        from transfer.config import transfer_inputs
        from transfer.control.arm import control_topology

        inputs = transfer_inputs(cfg)
        topo, _, _ = control_topology(inputs, [])
        spec = topo.specs[0]
        grid = np.linspace(0, 3000, 41)
        cl, cr = (g.ravel() for g in np.meshgrid(grid, grid))
        rows = {s.name: np.zeros(2 * cl.size) for s in inputs.features.signals}
        rows["light_bump_center_left_signal"] = np.tile(cl, 2)
        rows["light_bump_center_right_signal"] = np.tile(cr, 2)
        rows["bump"] = np.repeat([0.0, 1.0], cl.size)
        y = ((np.maximum(rows["light_bump_center_left_signal"], rows["light_bump_center_right_signal"]) > level)
             & (rows["bump"] == 0)).astype(float)
        active = spec.encode_table(rows)
        X = np.zeros((len(y), spec.n_features))
        np.put_along_axis(X, active, 1.0, axis=1)
        w, *_ = np.linalg.lstsq(X, y, rcond=None)
        q = OmegaConf.to_object(cfg.transfer.questions)[0]
        steps = int(q.timescales[0])
        adv = Adviser(names=[f"adv_{q.name}_{steps}"], targets=[f"q/{q.name}"], gammas=[1 - 1 / steps],
                      form="cumulative", spec=spec.describe(), weights=w[None, :], meta={"handmade": True})
        adv.save(folder)
        return folder

    return make


# pytest-xdist's --dist loadfile (make test) hands out whole files in collection order: the files that take half a
# minute or more go first, so the two workers finish together instead of one running a long file alone at the end.
LONG_FILES = ("test_scaleout.py", "test_reliability.py", "test_live_reflex.py", "test_app.py", "test_dashboard.py",
              "test_control_app.py")


def pytest_collection_modifyitems(session, config, items):
    items.sort(key=lambda item: 0 if item.path.name in LONG_FILES else 1)  # stable: each file keeps its order
