"""``--help`` of the Hydra apps, as Hydra writes it, without Hydra's scan of the config groups.

Hydra's ``--help`` fills ``$APP_CONFIG_GROUPS`` (and ``$HYDRA_CONFIG_GROUPS``, whether the template uses it or not)
by asking its config loader for every group's options, and each question deep-copies the whole config repository
(``hydra/_internal/hydra.py``, ``format_config_groups``): about 150 questions, 3 of the 5 seconds that
``python -m transfer.app --help`` took on a 2-core machine.  The groups are the folders of ``conf/``, so
:func:`config_groups` lists them from the file system in Hydra's format (``group: option, option``, sorted, the
``hydra/`` groups left out), and :func:`app_help` fills the app's own template (``hydra.help`` of its primary config)
with it.  ``tests/test_cli_help.py`` compares both with Hydra's own output.
"""
from __future__ import annotations

import string
from pathlib import Path
from typing import Sequence

from omegaconf import OmegaConf

__all__ = ["config_groups", "app_help", "wants_fast_help"]


def config_groups(conf: Path) -> str:
    """Hydra's ``$APP_CONFIG_GROUPS`` for the config folder ``conf``: one line ``group: a, b, ...`` per folder below
    it that holds ``.yaml`` files (its options, sorted), groups sorted by name, ``hydra`` and ``hydra/...`` left out
    (they are Hydra's, which ``--hydra-help`` lists)."""
    conf = Path(conf)
    groups: dict[str, list[str]] = {}
    for f in conf.rglob("*.yaml"):
        group = f.parent.relative_to(conf).as_posix()
        if group == "." or group == "hydra" or group.startswith("hydra/"):
            continue  # the primary configs are no group's options
        groups.setdefault(group, []).append(f.stem)
    return "".join(f"{g}: {', '.join(sorted(groups[g]))}\n" for g in sorted(groups))


def app_help(conf: Path, help_node) -> str:
    """The text Hydra's ``--help`` prints for an app whose ``hydra.help`` node is ``help_node`` (a mapping with
    ``template``, and the ``header``/``footer`` it interpolates) and whose configs are under ``conf``.  The template
    may use ``$APP_CONFIG_GROUPS`` only: ``$FLAGS_HELP``, ``$HYDRA_CONFIG_GROUPS`` and ``$CONFIG`` need Hydra
    (:func:`wants_fast_help` says when to let it answer)."""
    cfg = OmegaConf.create({"hydra": {"help": OmegaConf.to_container(OmegaConf.create(help_node))}})
    template = cfg.hydra.help.template
    for name in ("FLAGS_HELP", "HYDRA_CONFIG_GROUPS", "CONFIG"):
        if f"${name}" in template or f"${{{name}}}" in template:
            raise ValueError(f"hydra.help.template: ${name} needs Hydra's own --help")
    return string.Template(template).substitute(APP_CONFIG_GROUPS=config_groups(conf)) + "\n"


def wants_fast_help(argv: Sequence[str]) -> bool:
    """Whether ``argv`` asks for the app's ``--help`` (``--help``/``-h``) and nothing that changes it: no override of
    ``hydra/help`` or ``hydra.help``, no ``--config-dir``/``--config-path``/``--config-name`` (another config), no
    ``--hydra-help``."""
    if not any(a in ("--help", "-h") for a in argv):
        return False
    changes = ("hydra/help", "hydra.help", "+hydra.help", "--config-dir", "-cd", "--config-path", "-cp",
               "--config-name", "-cn", "--hydra-help")
    return not any(a.startswith(changes) for a in argv)
