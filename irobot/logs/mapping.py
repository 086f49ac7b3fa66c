"""Log mappings: the ``conf/real/*.yaml`` files that say how to read one kind of recording.

Every mapping has the same top-level keys, so that the experiment config can select one with
``real=<name>`` and point it at a file with ``real.path=<file>``:

``name``
    the mapping's name (the file stem);
``format``
    the importer: ``csv`` (a CSV/text file described by ``options``), ``parquet``, ``oi``,
    ``ros1``, ``ros2`` or ``ros`` (either bag version);
``path``
    the log to read (usually null in the file, given on the command line);
``robot``
    ``create1`` or ``create2`` (null: infer where the format allows);
``description``
    free text;
``options``
    importer settings (for ``csv``: see :mod:`irobot.logs.mapped_csv` -- including
    ``sample_period_s``, time from a stated sample period when the file has no time column; for
    ROS: topics and robot geometry, see :mod:`irobot.logs.ros`; for ``oi``: period, sidecar);
``validation``
    ``policy`` (kind -> error/drop/interpolate/flag/clip), ``period``, ``gap_periods``,
    ``stuck_s``, ``required`` -- the arguments of :func:`irobot.logs.validate.validate`.

A mapping is selected by its name in ``conf/real`` or by the path of a ``.yaml`` file anywhere
(``python -m transfer.logs inspect --format my/layout.yaml LOG``).  For the experiment app, put the
file at ``DIR/real/<name>.yaml`` (with ``path: null``, so that ``real.path=`` can be set) and add
``DIR`` to Hydra's search path: ``python -m transfer.app experiment=lightbump_transfer
'hydra.searchpath=[file:///abs/DIR]' real=<name> real.path=LOG`` (or ``--config-dir=DIR``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

import yaml
from omegaconf import OmegaConf

from irobot.logs.schema import LogFormatError
from irobot.paths import conf_dir

__all__ = ["CONF_DIR", "TOP_LEVEL_KEYS", "available_mappings", "load_mapping"]

#: ``conf/real`` of the project this package lives in.
CONF_DIR = conf_dir() / "real"
TOP_LEVEL_KEYS = ("name", "format", "path", "robot", "description", "options", "validation")
FORMATS = ("csv", "parquet", "oi", "ros", "ros1", "ros2")


def available_mappings(conf_dir: Path = CONF_DIR) -> list[str]:
    """Names of the mappings in ``conf/real``."""
    return sorted(p.stem for p in conf_dir.glob("*.yaml"))


def load_mapping(mapping: str | Path | Mapping[str, Any], conf_dir: Path = CONF_DIR) -> dict[str, Any]:
    """A mapping as a dict, from its name in ``conf/real``, a YAML path, or a dict / OmegaConf node.

    Absent keys default to null (``options``/``validation`` to empty).  Unknown top-level keys,
    an unknown format or a name that is not in ``conf/real`` raise :class:`LogFormatError`
    naming the file.
    """
    if type(mapping).__name__ == "DictConfig":       # a Hydra/OmegaConf node, e.g. cfg.real

        mapping = OmegaConf.to_container(mapping, resolve=True)
    if isinstance(mapping, Mapping):
        where, data = "<mapping dict>", dict(mapping)
    else:
        path = Path(mapping)
        if path.suffix in (".yaml", ".yml"):
            if not path.is_file():
                raise LogFormatError(f"{path}: no such mapping file (expected a YAML mapping file, or the name of "
                                     f"one in {conf_dir}: {available_mappings(conf_dir)})")
        else:
            path = conf_dir / f"{mapping}.yaml"
            if not path.exists():
                raise LogFormatError(f"{path}: no such mapping; available in {conf_dir}: "
                                     f"{available_mappings(conf_dir)} (or give the path of a .yaml mapping file)")
        where = str(path)
        try:
            data = yaml.safe_load(path.read_text())
        except (OSError, UnicodeDecodeError) as exc:
            raise LogFormatError(f"{path}: cannot read the mapping file ({exc})") from exc
        except yaml.YAMLError as exc:
            raise LogFormatError(f"{path}: not valid YAML ({exc})") from exc
        if data is None:
            raise LogFormatError(f"{path}: the mapping file is empty; expected keys {TOP_LEVEL_KEYS}")
        if isinstance(data, dict):
            data.setdefault("name", path.stem)
    if not isinstance(data, dict):
        raise LogFormatError(f"{where}: expected a mapping of keys {TOP_LEVEL_KEYS}, got a "
                             f"{type(data).__name__}")
    unknown = sorted(set(data) - set(TOP_LEVEL_KEYS))
    if unknown:
        raise LogFormatError(f"{where}: unknown key(s) {unknown}; expected {TOP_LEVEL_KEYS}")
    if data.get("format") not in FORMATS:
        raise LogFormatError(f"{where}: key 'format' must be one of {FORMATS}, got {data.get('format')!r}")
    for key in ("path", "robot", "description"):
        data.setdefault(key, None)
    data.setdefault("options", {})
    data.setdefault("validation", {})
    for key in ("options", "validation"):
        if data[key] is not None and not isinstance(data[key], Mapping):
            raise LogFormatError(f"{where}: key {key!r} must be a mapping of settings, got "
                                 f"{type(data[key]).__name__} {data[key]!r}")
        data[key] = dict(data[key] or {})
    data["_source"] = where
    return data
