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
