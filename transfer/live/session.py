"""One live session: set up the robot and the learners, learn from the stream, stop safely, record and report.

Set-up: the port (pyserial, baud from the robot; opened first, so that a wrong port fails at once), the advisers
(cache, training, or ``adviser.uri``, as offline), the real topology of the experiment (``transfer.sim2real.arm_topology``, as
offline), then Start, Safe and Stream for exactly the packets the experiment's signals come from
(:data:`transfer.logs.schema.FIELDS` gives each signal's packet), plus packets 7 (bumps, wheel drops) and 9-12
(cliffs) when it drives, for the safety stop.

The loop: read what has arrived, append it to the capture, parse it incrementally, learn one step per frame, check
the safety conditions, send the behaviour's next wheel command if it changed, show progress, and every 2 s hand a
batch of metric points to a thread that sends it to MLflow (a batch takes ~0.1 s on sqlite; the port must not wait).

Stops, and what the session reports (the exit code of ``python -m transfer.live`` and the MLflow run's status):

=========================================  ==========  =========  ===========================================
why                                        exit code   MLflow     how it is detected
=========================================  ==========  =========  ===========================================
``duration_s`` reached                     0           FINISHED   the clock
Ctrl-C (SIGINT)                            0           FINISHED   the user's way to end a session
bump, cliff or wheel drop while driving    2           FINISHED   bits of packets 7, 9-12 in a frame
stream silent for ``stream_timeout_s``     1           FAILED     no byte from the port for that long
port disappeared / failed                  1           FAILED     the read or write raises
an error (in learning, ...)                1           FAILED     an exception
SIGTERM                                    143         KILLED     the signal
=========================================  ==========  =========  ===========================================

Whatever the reason, the robot is told to stop first (:meth:`RobotLink.safe_stop`: Drive Direct 0 0, then Stop 173,
or on a Create 1 Pause Stream and Start 128); then the port is read until quiet (``drain_s``) so that every frame the
robot sent is in the capture and learned on; then the capture, the predictions and the metrics are saved.
"""
from __future__ import annotations

import datetime as _dt
import json
import logging
import math
import queue
import signal
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
from omegaconf import OmegaConf

from ..config import adviser_plan, transfer_inputs
from ..sim2real import arm_topology, obtain_advisers, question_table
from ..tracking import tracker_from
from ..logs.oi import STREAM_PERIOD_S
from ..logs.schema import FIELDS
from .capture import CaptureWriter
from .config import BAUD
from .learner import LiveLearner
from .link import LinkError, RobotLink
from .parser import StreamParser

log = logging.getLogger(__name__)

__all__ = ["run_session", "SessionEnd", "stream_packets", "SAFETY_PACKETS", "predictions_path"]

#: Packets streamed in addition when the session drives: 7 bumps and wheel drops, 9-12 cliffs.
SAFETY_PACKETS = (7, 9, 10, 11, 12)
_HAZARDS = ("bump_left", "bump_right", "wheel_drop_left", "wheel_drop_right", "wheel_drop_caster", "cliff_left",
            "cliff_front_left", "cliff_front_right", "cliff_right")
_DRIVABLE = ("spin_constant", "spin_random_speed")  # open-loop behaviours: the command depends on time only


class StreamSilent(LinkError):
    """No byte from the robot for longer than the stream timeout."""


@dataclass
class SessionEnd:
    reason: str
    exit_code: int
    status: str
    summary: dict = field(default_factory=dict)


def predictions_path(capture: str | Path) -> Path:
    capture = Path(capture)
    return capture.with_name(capture.name + ".predictions.parquet")


def stream_packets(cfg, drive: bool) -> list[int]:
    """The packet ids the experiment's signals come from (in id order), plus the safety packets when driving."""
    T = cfg.transfer
    names = [s.name for s in T.features.signals] + [q.target for q in T.questions]
    ids = set()
    for name in names:
        f = FIELDS.get(name)
        if f is None:
            raise ValueError(f"transfer: signal '{name}' is not an Open Interface field of the log schema; live "
                             f"learning streams packets, so it can use only fields with a packet")
        if f.packet is None:
            raise ValueError(f"transfer: signal '{name}' is derived ({f.description}); no Open Interface packet "
                             f"carries it, so a live session cannot stream it")
        ids.add(f.packet)
    if drive:
        ids |= set(SAFETY_PACKETS)
    return sorted(ids)


def _robot_name(cfg) -> str:
    name = cfg.robot or OmegaConf.select(cfg, "sim.robot.name") or OmegaConf.select(cfg, "real.robot")
    if name not in BAUD:
        raise ValueError(f"robot: expected one of {sorted(BAUD)} (robot=... or the experiment's sim.robot), got {name!r}")
    return str(name)


def _schedule(cfg):
    """The behaviour's (left, right) wheel command per frame, or None for a robot standing still."""
    if not cfg.behaviour:
        return None
    if cfg.behaviour not in _DRIVABLE:
        raise ValueError(f"behaviour: {cfg.behaviour!r} is not supported live (choose one of {list(_DRIVABLE)}: "
                         f"open-loop behaviours; a closed-loop one like wander would run into the safety stop)")
    from sim.behaviour import make_behaviour
    from sim.config import BEHAVIOUR_CONFIGS, CONF_DIR

    node = cfg.sim.behaviour if cfg.sim is not None and cfg.sim.behaviour.name == cfg.behaviour else \
        OmegaConf.load(Path(CONF_DIR) / "sim" / "behaviour" / f"{cfg.behaviour}.yaml")
    bcfg = OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(BEHAVIOUR_CONFIGS[cfg.behaviour]), node))
    max_speed = float(OmegaConf.select(cfg, "sim.robot.wheels.max_speed", default=500.0))
    beh = make_behaviour(bcfg, np.random.default_rng(int(cfg.seed)), STREAM_PERIOD_S, max_speed)
    n = int(math.ceil((cfg.duration_s or 3600.0) / STREAM_PERIOD_S)) + 1
    return np.rint(beh.schedule(n))


def _learning_setup(cfg, tracker):
    """Advisers and the real topology, built by the transfer pipeline as the offline real stage builds them, from the
    signal names alone (a live session has no log to take ranges from: every target needs a schema range)."""
    inputs = transfer_inputs(cfg)
    plan = adviser_plan(cfg, inputs.arm)
    if plan.calibration.mode == "loo":
        raise ValueError("transfer.calibration.mode=loo leaves the scored log out of the calibration, and a live "
                         "session scores no log: use mode=all (calibrated on every log of transfer.calibration.logs)")
    names = list(dict.fromkeys([s.name for s in inputs.features.signals] + [q.target for q in inputs.questions]))
    for q in inputs.questions:
        f = FIELDS.get(q.target)
        if q.threshold is None and (f is None or f.low is None or f.high is None):
            raise ValueError(f"transfer.questions: '{q.name}' target '{q.target}' has no range in the log schema; "
                             f"offline it is taken from the whole log, which a live session does not have")
    zeros = pd.DataFrame({n: np.zeros(2) for n in names})
    table, ranges = question_table(zeros, inputs.questions, inputs.features, "live set-up")
    tags = {"setting": inputs.setting, "arm": inputs.arm.name, "seed": str(cfg.seed), "sim_domain": plan.sim_domain,
            "experiment": cfg.experiment.name}
    advisers, _ = obtain_advisers(inputs, plan, tracker, tags)
    topo, hordes, real_names = arm_topology(inputs, list(table), ranges, advisers)
    return topo, hordes, real_names, advisers


class _Signals:
    """SIGTERM -> SystemExit(143) and SIGINT -> KeyboardInterrupt, once: a second signal during the clean-up is
    ignored, so the stop command and the saving are not interrupted."""

    def __init__(self):
        self.received: str | None = None
        self._old = {}

    def __enter__(self):
        for s in (signal.SIGINT, signal.SIGTERM):
            self._old[s] = signal.signal(s, self._handle)
        return self

    def _handle(self, signum, frame):
        if self.received is not None:
            return
        self.received = signal.Signals(signum).name
        if signum == signal.SIGINT:
            raise KeyboardInterrupt
        raise SystemExit(128 + signum)

    def __exit__(self, *exc):
        for s, h in self._old.items():
            signal.signal(s, h)


class _MetricsSender:
    """Sends batches of metric points to the MLflow run from a thread of its own: a batch of a few hundred points
    takes ~0.1 s on the sqlite store, which would hold up the reading of the port (frames would wait, not be lost).
    :meth:`close` sends what is queued and re-raises the first error the thread met."""

    def __init__(self, run):
        self.run = run
        self.queue: queue.Queue = queue.Queue()
        self.error: BaseException | None = None
        self.thread = threading.Thread(target=self._work, name="live-mlflow", daemon=True)
        self.thread.start()

    def _work(self) -> None:
        while True:
            batch = self.queue.get()
            if batch is None:
                return
            if self.error is None:
                try:
                    self.run.log_points(batch)
                except Exception as e:  # reported at close
                    self.error = e

    def send(self, points: list) -> None:
        if points:
            self.queue.put(points)

    def close(self, timeout_s: float = 60.0) -> None:
        self.queue.put(None)
        self.thread.join(timeout_s)
        if self.error is not None:
            raise self.error


class _Session:
    def __init__(self, cfg, link: RobotLink, learner: LiveLearner, headline, schedule):
        self.cfg, self.link, self.learner = cfg, link, learner
        self.capture: CaptureWriter | None = None
        self.run = None  # the MLflow run (tracker.run(...))
        self.sender: _MetricsSender | None = None
        self.summary: dict = {}
        self.parser = StreamParser()
        self.headline = headline
        self.head_idx = [learner.names.index(n) for n in headline]
        self.schedule = schedule
        self.command = (0.0, 0.0)
        self.frames = 0
        self.safety: str | None = None
        self.learn_error: Exception | None = None
        self.points: list[tuple] = []
        self.t0 = time.monotonic()
        self.t_stream = self.t0
        self._last_progress = self.t0
        self._last_flush = self.t0
        self._warned_slow = False
        self._isatty = sys.stderr.isatty()

    # ------------------------------------------------------------------------------------------ per chunk
    def take(self, data: bytes, learn_only: bool = False, final: bool = False) -> None:
        now = time.monotonic()
        if data:
            self.capture.write(data, now - self.t0)
        chunk = self.parser.feed(data, final=final)
        if chunk.n_frames == 0:
            return
        frames = chunk.table
        self.frames += len(frames)
        if self.learn_error is not None:  # after a learning error: still capture and count what arrives
            return
        first_step = self.learner.steps
        slow_before = self.learner.slow_steps
        try:
            Y = self.learner.learn(frames)
        except Exception as e:
            self.learn_error = e
            raise
        for j, name in zip(self.head_idx, self.headline):
            self.points.extend((f"live/pred/{name}", float(v), first_step + i) for i, v in enumerate(Y[:, j]))
        if self.learner.slow_steps > slow_before and not self._warned_slow:
            self._warned_slow = True
            log.warning("live: a learning step took %.1f ms, longer than the %.0f ms stream period: the learner "
                        "falls behind, frames wait in the port buffer (none is dropped); %d slow step(s) so far",
                        self.learner.max_step_s * 1e3, STREAM_PERIOD_S * 1e3, self.learner.slow_steps)
        if learn_only:
            return
        if self.link.driving:
            hazards = [c for c in _HAZARDS if c in frames]
            bits = frames[hazards].to_numpy(dtype=bool)
            if bits.any():
                row = int(np.flatnonzero(bits.any(axis=1))[0])
                hit = [c for c, b in zip(hazards, bits[row]) if b]
                self.safety = f"safety stop: {', '.join(hit)} while driving (frame {first_step + row})"
                return
        if self.schedule is not None:
            k = min(self.frames, len(self.schedule) - 1)
            cmd = tuple(float(v) for v in self.schedule[k])
            if cmd != self.command:
                self.link.drive_direct(*cmd)
                self.command = cmd

    # ----------------------------------------------------------------------------------------------- loop
    def loop(self) -> str:
        cfg = self.cfg
        timeout = float(cfg.stream_timeout_s)
        last_byte = time.monotonic()
        self.t_stream = last_byte
        while True:
            now = time.monotonic()
            if cfg.duration_s is not None and now - self.t_stream >= float(cfg.duration_s):
                return f"duration_s={cfg.duration_s:g} reached"
            data = self.link.read()
            now = time.monotonic()
            if data:
                last_byte = now
                self.take(data)
                if self.safety:
                    return self.safety
            else:
                limit = timeout if self.frames else max(timeout, 2.0)
                if now - last_byte > limit:
                    raise StreamSilent(f"port {self.link.port}: no data from the robot for {now - last_byte:.1f} s "
                                       f"(stream_timeout_s={timeout:g}{'' if self.frames else ', before the first frame'}"
                                       f"): the robot went silent (off, asleep, cable?)")
            self.tick(now)

    def tick(self, now: float, force: bool = False) -> None:
        if force or now - self._last_progress >= float(self.cfg.progress_every_s):
            self._last_progress = now
            self.progress(now)
        if force or now - self._last_flush >= float(self.cfg.mlflow_every_s):
            self._last_flush = now
            self.flush_metrics(now)

    def stats(self, now: float) -> dict:
        c = self.parser.counts
        el = max(now - self.t_stream, 1e-9)
        return {"live/steps": self.learner.steps, "live/frames": c["frames"], "live/rate_hz": self.learner.steps / el,
                "live/bad_checksum": c["bad_checksum"], "live/truncated": c["truncated"],
                "live/bytes_outside_frames": c["bytes_outside_frames"], "live/bytes": self.capture.bytes,
                "live/slow_steps": self.learner.slow_steps, "live/max_step_ms": self.learner.max_step_s * 1e3,
                "live/backlog_bytes": self.link.waiting() if not self.link.closed else 0}

    def progress(self, now: float) -> None:
        s = self.stats(now)
        y = self.learner.last
        preds = "  ".join(f"{n} {y[j]:.3f}" for j, n in zip(self.head_idx, self.headline)) if y is not None else ""
        line = (f"live: {s['live/steps']} steps {now - self.t_stream:6.1f} s {s['live/rate_hz']:5.1f} Hz | rejected "
                f"{s['live/bad_checksum']} bad checksum, {s['live/truncated']} truncated, "
                f"{s['live/bytes_outside_frames']} bytes | {preds}")
        if self.learner.slow_steps:
            line += f" | {self.learner.slow_steps} steps > {STREAM_PERIOD_S * 1e3:.0f} ms"
        print(("\r" + line) if self._isatty else line, end="" if self._isatty else "\n", file=sys.stderr, flush=True)

    def flush_metrics(self, now: float) -> None:
        step = self.learner.steps
        pts = self.points + [(k, float(v), step) for k, v in self.stats(now).items()]
        self.points = []
        self.sender.send(pts)

    # ----------------------------------------------------------------------------------------------- stop
    def stop_and_drain(self) -> list[str]:
        problems = self.link.safe_stop() if not self.link.closed else []
        quiet = float(self.cfg.drain_s)
        deadline = time.monotonic() + max(2.0, 4 * quiet)
        last = time.monotonic()
        while not problems and time.monotonic() - last < quiet and time.monotonic() < deadline:
            try:
                data = self.link.read()
            except LinkError as e:
                problems.append(str(e))
                break
            if data:
                last = time.monotonic()
                self.take(data, learn_only=True)
        self.take(b"", learn_only=True, final=True)
        return problems


def run_session(cfg) -> SessionEnd:
    """Run a live session from a composed ``conf/live.yaml`` config; never leaves the motors running."""
    if not cfg.port:
        raise ValueError("port: no serial port given (e.g. port=/dev/ttyUSB0, or the `port:` line of "
                         "`python -m sim.serve`)")
    robot = _robot_name(cfg)
    baud = int(cfg.baud or BAUD[robot])
    schedule = _schedule(cfg)
    ids = stream_packets(cfg, drive=schedule is not None)
    end = SessionEnd("", 1, "FAILED")
    link = session = tracker = None
    with _Signals() as sig:
        try:
            link = RobotLink(str(cfg.port), baud, robot=robot)  # first: a wrong port fails before any training
            tracker = tracker_from(OmegaConf.to_object(cfg.tracking), cfg.experiment.name)
            topo, hordes, real_names, advisers = _learning_setup(cfg, tracker)
            headline = [n for n in cfg.experiment.headline if n in topo.names] or real_names[:3]
            learner = LiveLearner(topo, hordes, cfg.transfer.questions, cfg.transfer.features, STREAM_PERIOD_S)
            learner.warm_up()
            session = _Session(cfg, link, learner, headline, schedule)
            out = Path(cfg.out)
            arm = cfg.adviser.arm
            tags = {"stage": "live", "arm": arm, "setting": cfg.transfer.setting, "seed": str(cfg.seed),
                    "experiment": cfg.experiment.name, "port": str(cfg.port), "robot": robot, "capture": str(out),
                    "behaviour": str(cfg.behaviour or "none"), "packets": ",".join(map(str, ids))}
            meta = {"robot": robot, "source_format": "oi", "source_file": str(out), "notes": "transfer.live session",
                    "recorded_at": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
                    "port": str(cfg.port), "baud": baud, "packets": ids, "experiment": cfg.experiment.name,
                    "arm": arm, "behaviour": cfg.behaviour}
            run_name = f"{cfg.transfer.setting}-live-{arm}-{_dt.datetime.now():%Y%m%d-%H%M%S}"
            with tracker.run(run_name, tags) as run, CaptureWriter(out, meta) as capture:
                session.run, session.capture, session.sender = run, capture, _MetricsSender(run)
                end = _run(cfg, session, link, ids, sig, out)
        except LinkError as e:
            end.reason, end.exit_code, end.status = str(e), 1, "FAILED"
        except KeyboardInterrupt:  # Ctrl-C during the set-up; in the loop it is a normal end
            end.reason, end.exit_code, end.status = "stopped by Ctrl-C (SIGINT) during set-up", 130, "KILLED"
        except SystemExit:
            end.reason = f"stopped by {sig.received or 'SystemExit'}"
            end.exit_code, end.status = 143 if sig.received == "SIGTERM" else 1, "KILLED"
        except Exception as e:
            end.reason, end.exit_code, end.status = f"error: {type(e).__name__}: {e}", 1, "FAILED"
            log.exception("live: session failed")
        finally:
            if link is not None:
                link.close()
    summary = session.summary if session is not None else {}
    end.summary = {**summary, "reason": end.reason, "status": end.status, "exit_code": end.exit_code,
                   "mlflow_run_id": session.run.run_id if session is not None and session.run is not None else None,
                   "tracking_uri": tracker.uri if tracker is not None else None}
    if summary:
        Path(summary["capture"] + ".summary.json").write_text(json.dumps(end.summary, indent=1, default=str))
    return end


def _run(cfg, session: _Session, link: RobotLink, ids, sig: _Signals, out: Path) -> SessionEnd:
    reason, code = "", 0
    try:
        link.start_stream(ids)
        try:
            reason = session.loop()
            code = 2 if session.safety else 0
        except KeyboardInterrupt:
            reason, code = "stopped by Ctrl-C (SIGINT)", 0
    except BaseException as e:
        reason = f"stopped by {sig.received}" if sig.received else f"{type(e).__name__}: {e}"
        raise
    finally:
        _finish(cfg, session, link, out, reason)
    return SessionEnd(reason, code, "FINISHED", dict(session.summary))


def _finish(cfg, session: _Session, link: RobotLink, out: Path, reason: str) -> None:
    """The robot first: stop the motors, then collect what is still on its way; then save; then tell MLflow."""
    problems = session.stop_and_drain()
    now = time.monotonic()
    session.tick(now, force=True)
    if session._isatty:
        print(file=sys.stderr)
    preds = predictions_path(out)
    session.learner.frame().to_parquet(preds, index=False)
    cfg_path = out.with_name(out.name + ".config.yaml")
    cfg_path.write_text(OmegaConf.to_yaml(cfg, resolve=True))
    session.capture.close()
    stats = session.stats(now)
    session.summary = {"reason": reason, "frames": session.parser.counts["frames"], "steps": session.learner.steps,
                       "bytes": session.capture.bytes, **session.parser.counts,
                       "slow_steps": session.learner.slow_steps, "max_step_ms": session.learner.max_step_s * 1e3,
                       "capture": str(out), "sidecar": str(session.capture.sidecar), "predictions": str(preds),
                       "problems": problems, "last_commands": link.last_commands,
                       "duration_s": now - session.t_stream}
    run = session.run
    try:
        session.sender.close()
        final = {k.replace("live/", "live/final_"): v for k, v in stats.items() if k != "live/backlog_bytes"}
        final["live/duration_s"] = now - session.t_stream
        run.log_metrics(final)
        for p in (out, session.capture.sidecar, preds, cfg_path):
            run.log_artifact(p)
        run.set_tags({"stop_reason": reason[:500], "last_commands": "; ".join(link.last_commands)})
    except Exception as e:  # tracking trouble must not cost the capture: it is saved; say so
        problems.append(f"MLflow: could not log the live session ({type(e).__name__}: {e})")
        log.warning("live: %s", problems[-1])
