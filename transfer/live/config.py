"""The schema of ``python -m transfer.live`` (the main config, :class:`transfer.config.Config`, plus the live keys),
and its resolution into the session's typed settings (:func:`live_settings`: below it nothing reads those keys).

Registered as ``live_base_config``; ``conf/live.yaml`` lists it first, so the composed config is typed and closed
like the main app's, and ``experiment=``, ``adviser=``, ``tracking=`` ... compose as they do there.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

from hydra.core.config_store import ConfigStore
from omegaconf import OmegaConf

from irobot.logs.oi import STREAM_PERIOD_S
from irobot.paths import conf_dir
from sim.config import BEHAVIOUR_CONFIGS
from transfer.config import Config
from transfer.live.reader import HAZARDS
from transfer.sim2real.questions import rho_column

__all__ = ["LiveConfig", "LiveSettings", "BAUD", "DRIVABLE", "CLOSED_LOOP", "live_settings", "register"]

#: Open Interface baud rate of each robot (shared/reference/create-robot-facts.md): Create 1 57600, Create 2 115200.
BAUD = {"create1": 57600, "create2": 115200}
DRIVABLE = ("spin_constant", "spin_random_speed")  # open-loop behaviours: the command depends on time only
CLOSED_LOOP = ("wander",)  # closed-loop behaviours: the command depends on the frames (transfer.live.control)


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
    # when it drives, the learner may fall behind the stream by at most this much (frames read, not yet learned, x
    # 15 ms): beyond it the robot is stopped and the session ends (exit 2), since its predictions -- and a closed
    # loop's commands -- are that late.  A robot standing still is not stopped for it (learning catches up)
    max_backlog_s: float = 2.0


@dataclass(frozen=True)
class LiveSettings:
    """A live session's settings, resolved and checked once from the composed config (:func:`live_settings`)."""

    port: str
    robot: str  # create1 | create2
    baud: int
    duration_s: Optional[float]  # None: until Ctrl-C
    out: Path  # the capture
    behaviour: Optional[str]  # None: the robot stands still
    behaviour_config: object  # the behaviour's typed config (sim.config), None when standing still
    max_speed: float  # the robot's wheel speed limit, mm/s
    reflex: str  # the reflex's name (none: no reflex)
    stop_on: tuple  # the hazards that stop the driving robot
    seed: int
    experiment: str
    setting: str
    arm: str
    headline: tuple  # GVFs whose predictions the progress line shows (when the topology has them)
    stream_timeout_s: float
    drain_s: float
    progress_every_s: float
    mlflow_every_s: float
    max_backlog_s: float  # the learner's largest lag behind the stream, in seconds of stream

    @property
    def max_backlog_frames(self) -> int:
        """:attr:`max_backlog_s` in frames of the 15 ms stream (at least 1)."""
        return max(1, int(math.ceil(self.max_backlog_s / STREAM_PERIOD_S - 1e-9)))

    @property
    def drives(self) -> bool:
        return self.behaviour is not None

    @property
    def closed_loop(self) -> bool:
        return self.behaviour in CLOSED_LOOP


def _robot_name(cfg) -> str:
    name = cfg.robot or OmegaConf.select(cfg, "sim.robot.name") or OmegaConf.select(cfg, "real.robot")
    if name not in BAUD:
        raise ValueError(f"robot: expected one of {sorted(BAUD)} (robot=... or the experiment's sim.robot), got {name!r}")
    return str(name)


def _behaviour_config(cfg):
    """The typed config of ``behaviour=`` (from the experiment's ``sim.behaviour`` when it names the same one, else
    the group ``conf/sim/behaviour/``), or None for a robot standing still; a reflex needs a closed-loop one."""
    if not cfg.behaviour:
        if cfg.reflex.name != "none":
            raise ValueError(f"reflex={cfg.reflex.name}: a reflex takes over from a driving robot's behaviour; give a "
                             f"closed-loop one (behaviour=wander), or reflex=none")
        return None
    if cfg.behaviour not in DRIVABLE + CLOSED_LOOP:
        raise ValueError(f"behaviour: {cfg.behaviour!r} is not supported live (choose one of "
                         f"{list(DRIVABLE + CLOSED_LOOP)})")
    if cfg.reflex.name != "none" and cfg.behaviour not in CLOSED_LOOP:
        raise ValueError(f"reflex={cfg.reflex.name}: a reflex takes over from a closed-loop behaviour "
                         f"({list(CLOSED_LOOP)}), not from behaviour={cfg.behaviour} (a fixed schedule)")
    node = cfg.sim.behaviour if cfg.sim is not None and cfg.sim.behaviour.name == cfg.behaviour else \
        OmegaConf.load(conf_dir() / "sim" / "behaviour" / f"{cfg.behaviour}.yaml")
    return OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(BEHAVIOUR_CONFIGS[cfg.behaviour]), node))


def _check_off_policy(cfg) -> None:
    """An off-policy question learns from the ``action`` and ``mu`` of each transition, which only a closed-loop
    behaviour logs (it decides them from the frames): refused otherwise, before anything is sent to the robot."""
    if cfg.behaviour in CLOSED_LOOP:
        return
    questions = OmegaConf.to_object(cfg.transfer.questions) if OmegaConf.is_config(cfg.transfer.questions) else \
        cfg.transfer.questions
    for i, q in enumerate(questions):
        if rho_column(q) is not None:
            how = f"behaviour={cfg.behaviour} (a fixed schedule)" if cfg.behaviour else "no behaviour (standing still)"
            raise ValueError(f"transfer.questions[{i}].policy: question '{q.name}' is about the target policy "
                             f"'{q.policy}' (off-policy): it learns from the action and mu of every transition, "
                             f"which only a closed-loop behaviour logs; {how} logs none (use behaviour="
                             f"{CLOSED_LOOP[0]}, or an on-policy question: policy=behaviour)")


def live_settings(cfg) -> LiveSettings:
    """The settings of a composed ``conf/live.yaml`` config; a ``ValueError`` names the key that is wrong."""
    if not cfg.port:
        raise ValueError("port: no serial port given (e.g. port=/dev/ttyUSB0, or the `port:` line of "
                         "`python -m sim.serve`)")
    robot = _robot_name(cfg)
    chosen = OmegaConf.select(cfg, "control.live_stop_on")
    backlog = cfg.max_backlog_s
    if isinstance(backlog, bool) or not isinstance(backlog, (int, float)) or not math.isfinite(backlog) \
            or backlog <= 0:
        raise ValueError(f"max_backlog_s: expected a positive number of seconds (the learner's largest lag behind "
                         f"the stream before the robot is stopped), got {backlog!r}")
    behaviour_config = _behaviour_config(cfg)
    _check_off_policy(cfg)
    return LiveSettings(
        port=str(cfg.port), robot=robot, baud=int(cfg.baud or BAUD[robot]),
        duration_s=None if cfg.duration_s is None else float(cfg.duration_s), out=Path(cfg.out),
        behaviour=str(cfg.behaviour) if cfg.behaviour else None, behaviour_config=behaviour_config,
        max_speed=float(OmegaConf.select(cfg, "sim.robot.wheels.max_speed", default=500.0)),
        reflex=str(cfg.reflex.name),
        # a robot that is never driven has nothing to stop (and streams no safety packets)
        stop_on=(HAZARDS if chosen is None else tuple(chosen)) if cfg.behaviour else (), seed=int(cfg.seed),
        experiment=str(cfg.experiment.name), setting=str(cfg.transfer.setting), arm=str(cfg.adviser.arm),
        headline=tuple(cfg.experiment.headline), stream_timeout_s=float(cfg.stream_timeout_s),
        drain_s=float(cfg.drain_s), progress_every_s=float(cfg.progress_every_s),
        mlflow_every_s=float(cfg.mlflow_every_s), max_backlog_s=float(backlog))


def register() -> None:
    ConfigStore.instance().store(name="live_base_config", node=LiveConfig)


register()
