"""The pipeline's rules about a composed config that its schema cannot state: the input files a job names
exist before anything is simulated or learned (:func:`check_inputs`)."""
from __future__ import annotations

from pathlib import Path

from transfer.config.schema import ConfigError
from transfer.sim2real.arms import get_arm

__all__ = ["check_inputs"]


def check_inputs(cfg) -> None:
    """The input files a job names exist, before anything is simulated or learned: ``real.path`` (each of a comma
    list), ``adviser.uri`` folders (for an arm with advisers), ``transfer.calibration.logs`` (when calibrating);
    else a :class:`ConfigError` naming the key and the path."""

    def missing(key: str, path: str, what: str = "no such file") -> None:
        p = Path(path)
        where = "" if p.is_absolute() else f" (relative to the working directory {Path.cwd()})"
        raise ConfigError(f"{key}: {what}: {path}{where}")

    real = cfg.get("real")
    if real is not None and real.get("path"):
        for part in str(real.path).split(","):
            if part.strip() and not Path(part.strip()).is_file():
                missing("real.path", part.strip(), "no such file" if not Path(part.strip()).is_dir() else
                        "a folder, not a log file")
    if cfg.get("adviser") is None or cfg.experiment.family not in ("transfer", "smoke"):
        return
    arms = [cfg.adviser.arm] if cfg.experiment.family == "transfer" else list(cfg.transfer.arms)
    uses = [get_arm(a) for a in arms]
    if cfg.adviser.uri and any(a.n_advisers != 0 for a in uses):
        for u in str(cfg.adviser.uri).split(","):
            u = u.strip()
            if u and "://" not in u and not u.startswith(("runs:/", "models:/")) and \
                    not (Path(u) / "adviser.json").is_file():
                missing("adviser.uri", u, "no adviser folder (adviser.json) at" if not Path(u).is_dir() else
                        "no adviser.json in the folder")
    C = cfg.transfer.calibration
    if str(C.mode) != "none" and not cfg.adviser.uri and any(a.n_advisers != 0 for a in uses):
        for p in C.logs:
            if not Path(str(p)).is_file():
                missing("transfer.calibration.logs", str(p))
