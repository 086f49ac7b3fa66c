"""What a job's console shows of its log; the job's log file (Hydra's ``<job>.log``) keeps every record.

``conf/config.yaml`` puts :class:`JobConsole` on the console handler of Hydra's job logging and :class:`SweepConsole`
on that of Hydra's own logging.
"""
from __future__ import annotations

import logging
import re

__all__ = ["JobConsole", "SweepConsole", "CONSOLE_LOGGERS"]

#: Loggers whose INFO records are the job's console output (the experiment's results, resume decisions); other
#: INFO records (MLflow's, the simulator's, the caches') go to the log file only.
CONSOLE_LOGGERS = ("transfer.experiments", "transfer.app", "__main__")


class JobConsole(logging.Filter):
    """Passes warnings and errors, INFO records of :data:`CONSOLE_LOGGERS`; a record's ``console`` attribute
    (``extra={"console": False}``) decides for it."""

    def filter(self, record: logging.LogRecord) -> bool:
        decided = getattr(record, "console", None)
        if decided is not None:
            return bool(decided)
        if record.levelno >= logging.WARNING:
            return True
        return any(record.name == n or record.name.startswith(n + ".") for n in CONSOLE_LOGGERS)


_JOBLIB = re.compile(r"Joblib\.Parallel\(n_jobs=(?P<workers>[^,]+),.*\) is launching (?P<jobs>\d+) jobs")


class SweepConsole(logging.Filter):
    """Drops the launchers' line per job (``#3 : adviser=frozen seed=1 ...``): each job's own lines name it (its
    overrides are in its folder, ``.hydra/overrides.yaml``); and shortens the joblib launcher's dump of its
    ``Parallel`` arguments to how many jobs it launches on how many workers."""

    def filter(self, record: logging.LogRecord) -> bool:
        msg = record.getMessage() if isinstance(record.msg, str) else ""
        joblib = _JOBLIB.match(msg)
        if joblib:
            record.msg, record.args = f"Launching {joblib['jobs']} jobs on {joblib['workers']} joblib workers", None
            return True
        return not msg.lstrip("\t ").startswith("#") or " : " not in msg
