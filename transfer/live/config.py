"""The schema of ``python -m transfer.live``: the main config (:class:`transfer.config.Config`) plus the live keys.

Registered as ``live_base_config``; ``conf/live.yaml`` lists it first, so the composed config is typed and closed
like the main app's, and ``experiment=``, ``adviser=``, ``tracking=`` ... compose as they do there.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

from hydra.core.config_store import ConfigStore

from transfer.config import Config

__all__ = ["LiveConfig", "BAUD", "register"]

#: Open Interface baud rate of each robot (shared/reference/create-robot-facts.md): Create 1 57600, Create 2 115200.
BAUD = {"create1": 57600, "create2": 115200}


@dataclass
class LiveConfig(Config):
    port: Optional[str] = None  # the robot's serial port, e.g. /dev/ttyUSB0, or the pty of `python -m sim.serve`
    baud: Optional[int] = None  # default: the robot's (sim.robot.name / real.robot): 57600 Create 1, 115200 Create 2
    robot: Optional[str] = None  # create1 | create2 (default: the experiment's sim.robot.name)
    duration_s: Optional[float] = None  # end the session after this many seconds (default: until Ctrl-C)
    out: str = "runs/live/capture.oi"  # the raw capture; receive times go to <out>.times.csv
    behaviour: Optional[str] = None  # drive the robot: spin_constant | spin_random_speed (conf/sim/behaviour); null: still
    stream_timeout_s: float = 1.0  # no byte from the robot for this long (2 s before the first frame): stop
    drain_s: float = 0.3  # after the stop, keep reading (and learning) until the port is quiet this long
    progress_every_s: float = 1.0  # the progress line
    mlflow_every_s: float = 2.0  # metrics are sent to MLflow in batches, this often


def register() -> None:
    ConfigStore.instance().store(name="live_base_config", node=LiveConfig)


register()
