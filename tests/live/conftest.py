"""Fixtures for the live tests: a real ``python -m sim.serve`` process on a real pty, and the live app's config."""
from __future__ import annotations

import os

import pytest
from live_helpers import ROOT, VirtualCreate


@pytest.fixture
def virtual_create(tmp_path):
    started: list[VirtualCreate] = []

    def _start(*overrides: str, name: str = "serve") -> VirtualCreate:
        vc = VirtualCreate(tmp_path, *overrides, name=name)
        started.append(vc)
        return vc

    yield _start
    for vc in started:
        vc.kill()


@pytest.fixture(scope="session")
def live_root(tmp_path_factory):
    """``paths.root`` of the live tests: one MLflow sqlite store and adviser cache for all (creating a store costs
    seconds); each test's capture goes to its own tmp_path."""
    return tmp_path_factory.mktemp("live-root")


@pytest.fixture
def live_cfg(tmp_path, live_root):
    """Compose ``conf/live.yaml`` with overrides; the MLflow store and adviser cache under ``live_root``."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    import transfer.live.config  # noqa: F401  (registers the schema)

    def _compose(*overrides: str):
        base = [f"paths.root={live_root}", "transfer.sim_duration_s=5", "adviser.register=false",
                f"out={tmp_path}/capture.oi", "stream_timeout_s=0.5", "drain_s=0.2"]
        if GlobalHydra.instance().is_initialized():
            GlobalHydra.instance().clear()
        with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
            return compose(config_name="live", overrides=base + list(overrides))

    return _compose


@pytest.fixture
def env():
    return {**os.environ, "PYTHONUNBUFFERED": "1"}
