"""Hydra entry point: ``python -m transfer.app [experiment=NAME] [key=value ...]`` (``-m`` for sweeps).

Composes ``conf/config.yaml`` (typed by ``transfer.config``), runs the experiment family's ``run(cfg, out_dir)`` and
leaves ``summary.json``, plots and predictions in the Hydra run folder under ``runs/`` (``runs/hydra/...``; a sweep's
jobs in ``runs/multirun/<experiment>/<time>/<job>``).

Mistakes in the command line or the config get one message and no traceback (``HYDRA_FULL_ERROR=1``: the full
trace): an unknown key is answered before Hydra composes anything (:func:`precheck`), with the closest valid key and
the valid keys of its node; a config the schema or its input files refuse (``transfer.config.ConfigError``), a log
that cannot be read or a topology that cannot be built stop the job with their message (in a sweep, the other jobs
go on and Hydra repeats the first such message at the end).
"""
from __future__ import annotations

import os

# MLflow configures its own console handler on import; without it its INFO lines reach the job's log file only
# (transfer.infra.console), its warnings the console too.
os.environ.setdefault("MLFLOW_CONFIGURE_LOGGING", "false")

import argparse  # noqa: E402
import logging  # noqa: E402
import signal  # noqa: E402
import sys  # noqa: E402
from pathlib import Path  # noqa: E402

import hydra  # noqa: E402
from hydra import compose, initialize_config_dir
from hydra.core.hydra_config import HydraConfig  # noqa: E402
from hydra.core.override_parser.overrides_parser import OverridesParser  # noqa: E402
from hydra.errors import CompactHydraException  # noqa: E402
from hydra.types import RunMode  # noqa: E402
from omegaconf import DictConfig  # noqa: E402
from omegaconf import DictConfig as DC
from omegaconf import OmegaConf

from gvf.topology import TopologyError  # noqa: E402
from irobot.logs.schema import LogFormatError  # noqa: E402
from irobot.paths import conf_dir  # noqa: E402
from transfer import config as _config  # noqa: E402  (registers the structured config schema)
from transfer.experiments import run  # noqa: E402
from transfer.infra.cli_help import app_help, wants_fast_help

CONF = conf_dir()
#: Errors that are the user's input, not the code's: reported by their message alone.
USER_ERRORS = (_config.ConfigError, LogFormatError, TopologyError)


class UserError(CompactHydraException):
    """A user error as Hydra prints it: the message, no traceback."""


def _terminate(signum, frame):  # SIGTERM (a scheduler's kill): unwind, so open MLflow runs end KILLED
    raise SystemExit(128 + signum)


@hydra.main(config_path=str(conf_dir()), config_name="config", version_base="1.3")
def main(cfg: DictConfig) -> float | None:
    signal.signal(signal.SIGTERM, _terminate)
    log = logging.getLogger("transfer.app")
    try:
        metrics = run(cfg, Path(HydraConfig.get().runtime.output_dir))
    except USER_ERRORS as e:
        if os.environ.get("HYDRA_FULL_ERROR") == "1":
            raise
        if HydraConfig.get().mode == RunMode.MULTIRUN:  # the sweep goes on; Hydra repeats the message at its end
            log.error("job %s failed: %s", HydraConfig.get().job.num, e)
            raise UserError(str(e)) from e
        log.error("job failed: %s", e, extra={"console": False})  # in the job's log file; on the console, alone:
        sys.stderr.write(f"{e}\n")
        sys.exit(1)
    except Exception as e:  # say what went wrong in the job's own log too (Hydra's trace may be shortened)
        log.error("job failed: %s: %s", type(e).__name__, e)
        raise
    head = [metrics.get(f"nrmse/{n}") for n in cfg.experiment.headline]
    return head[0] if head else None


def _hydra_arguments() -> argparse.ArgumentParser:
    """The part of Hydra's command line that :func:`precheck` reads: the overrides and ``--config-name``.  Hydra's
    public API has no parser of its command line (``hydra._internal.utils.get_args_parser`` is private), so its
    flags that take a value are declared here, so that a value is never read as an override; any other flag is left
    to Hydra (``parse_known_args``)."""
    p = argparse.ArgumentParser(add_help=False)
    p.add_argument("overrides", nargs="*")
    p.add_argument("--config-name", "-cn")
    for flags in (("--config-path", "-cp"), ("--config-dir", "-cd"), ("--cfg", "-c"), ("--package", "-p"),
                  ("--experimental-rerun",)):
        p.add_argument(*flags)
    p.add_argument("--info", "-i", nargs="?", const="all",
                   choices=["all", "config", "defaults", "defaults-tree", "plugins", "searchpath"])
    return p


def precheck(argv: list[str]) -> str | None:
    """The message for the first override of the command line ``argv`` that names an unknown key (``None``: none
    does, or the command line is Hydra's to judge).  Keys of the typed schema are judged by it
    (``transfer.config.unknown_key_message``), also those given with ``+``; keys inside the nodes it leaves open
    (``sim``, ``real`` ...) against the config composed with the command line's config-group choices."""
    try:
        args, _ = _hydra_arguments().parse_known_args(argv)
        overrides = OverridesParser.create().parse_overrides(args.overrides)
    except (Exception, SystemExit):  # Hydra reports a malformed command line itself
        return None
    groups, free = [], []
    for o in overrides:
        key = o.key_or_group
        if o.is_delete() or key.startswith("hydra"):
            continue
        if "/" in key or o.package is not None or ("." not in key and (CONF / key).is_dir()):
            value = next(iter(o.sweep_string_iterator())) if o.is_sweep_override() else o.get_value_element_as_str()
            groups.append(f"{o.get_key_element()}={value}")
            continue
        msg = _config.unknown_key_message(key, added=o.is_add() or o.is_force_add())
        if msg:
            return msg
        if not (o.is_add() or o.is_force_add()):
            free.append(key)
    free = [k for k in free if _config.schema_node(k.split("."))[2]]
    return _composed_check(free, groups, args.config_name or "config") if free else None


def _composed_check(keys: list[str], groups: list[str], config_name: str) -> str | None:
    """:func:`transfer.config.key_message` for the first of ``keys`` missing in the composed config."""

    try:
        with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
            cfg = compose(config_name=config_name, overrides=groups)
    except Exception:  # let Hydra say what is wrong with the composition
        return None
    for key in keys:
        node, parts = cfg, key.split(".")
        for i, part in enumerate(parts):
            if isinstance(node, DC):
                if part not in node:
                    return _config.key_message(key, i, node.keys())
                node = node._get_node(part)
            else:
                break  # a list index or a leaf: Hydra judges it
    return None


def cli(argv: list[str] | None = None) -> None:
    """``python -m transfer.app``: :func:`precheck`, then Hydra (``HYDRA_FULL_ERROR=1``: Hydra's own errors, in
    full)."""
    argv = sys.argv[1:] if argv is None else argv
    if wants_fast_help(argv):  # Hydra's own --help scans the config groups for seconds (transfer.infra.cli_help)
        sys.stdout.write(app_help(CONF, OmegaConf.load(CONF / "hydra" / "help" / "app.yaml")))
        return
    if os.environ.get("HYDRA_FULL_ERROR") != "1":
        msg = precheck(argv)
        if msg:
            sys.stderr.write(msg + "\n")
            sys.exit(1)
    main()


if __name__ == "__main__":
    cli()
