"""Where the project's configuration lives: :func:`conf_dir`, the one function that finds ``conf/``.

``conf/`` holds the Hydra config tree (experiments, arms, simulator robots and arenas, real-log mappings, data set
manifests, target policies).  It ships as package data: a wheel installs it as ``irobot/conf/`` (``setup.py`` copies
it there at build time), while a checkout, or an editable install of one, reads the checkout's ``conf/`` directly, so
an edit there takes effect at once.  The surrogate robot log the shipped experiments read (``real_logs/*.parquet``)
ships the same way (:func:`shipped_log`).
"""
from __future__ import annotations

from pathlib import Path

__all__ = ["conf_dir", "shipped_log", "ConfDirError"]

_HERE = Path(__file__).resolve().parent


class ConfDirError(FileNotFoundError):
    """Neither the installed ``conf/`` nor a checkout's was found."""


def conf_dir() -> Path:
    """The config directory: the copy installed with the package (``irobot/conf``), else the checkout's ``conf/``
    beside the package.  Each must hold ``config.yaml``, the root config."""
    candidates = (_HERE / "conf", _HERE.parent / "conf")
    for c in candidates:
        if (c / "config.yaml").is_file():
            return c
    raise ConfDirError(f"no config directory: looked for config.yaml in {', '.join(str(c) for c in candidates)} "
                       f"(reinstall the package: pip install gvf-transfer, or run from a checkout)")


def shipped_log(name: str) -> Path:
    """A robot log shipped with the project (``real_logs/<name>``): the copy installed with the package
    (``irobot/real_logs``), else the checkout's.  ``conf/real/shipped.yaml`` names it as ``${shipped_log:NAME}``."""
    candidates = (_HERE / "real_logs" / name, _HERE.parent / "real_logs" / name)
    for c in candidates:
        if c.is_file():
            return c
    raise FileNotFoundError(f"no shipped log {name!r}: looked in {', '.join(str(c.parent) for c in candidates)}")
