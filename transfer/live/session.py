"""One live session: set up the robot and the learners, learn from the stream, stop safely, record and report.

The rooms of :mod:`transfer.live`: the settings (:func:`transfer.live.config.live_settings`, typed, checked once),
the link to the robot (:mod:`.link`), the reader thread with the safety stop (:mod:`.reader`), the learners
(:mod:`.learner`, :mod:`.control`), a bank that grows (:mod:`.growth`), signals (:mod:`.signals`), metrics to MLflow
(:mod:`.telemetry`), and the ending and the saving (:mod:`.ending`); this module runs them (:func:`run_session`).

Set-up: the port (pyserial, baud from the robot; opened first, so that a wrong port fails at once), the advisers
(cache, training, or ``adviser.uri``, as offline), the real topology of the experiment (``transfer.sim2real.arm_topology``, as
offline), then Start, Safe and Stream for exactly the packets the experiment's signals come from
(:data:`irobot.logs.schema.FIELDS` gives each signal's packet), plus packets 7 (bumps, wheel drops) and 9-12
(cliffs) when it drives, for the safety stop.

The loop runs in two threads.  The reader (:class:`.reader.StreamReader`) reads what has arrived, appends it to the
capture, parses it incrementally, checks the hazard bits of every frame -- and sends the stop itself, within one read
of the hazard frame, whatever the learner's backlog --, hands the frames to the learner through a queue and sends the
behaviour's next wheel command if it changed.  The main thread learns one step per frame, in order, as fast as it
can (it may lag; no frame is dropped and it catches up), shows progress, and every 2 s hands a batch of metric points
to a thread that sends it to MLflow (a batch takes ~0.1 s on sqlite).

Stops, and what the session reports (the exit code of ``python -m transfer.live`` and the MLflow run's status):

=========================================  ==========  =========  ===========================================
why                                        exit code   MLflow     how it is detected
=========================================  ==========  =========  ===========================================
``duration_s`` reached                     0           FINISHED   the clock
Ctrl-C (SIGINT)                            0           FINISHED   the user's way to end a session
bump, cliff or wheel drop                  2           FINISHED   bits of packets 7, 9-12 in any frame
learner behind by more than max_backlog_s  2           FINISHED   frames read - frames learned, per read
frames without the stop conditions' pkts   1           FAILED     the layout of any frame
stream silent for ``stream_timeout_s``     1           FAILED     no byte from the port for that long
port disappeared / failed                  1           FAILED     the read or write raises
an error (in learning, ...)                1           FAILED     an exception
SIGTERM                                    143         KILLED     the signal
=========================================  ==========  =========  ===========================================

Whatever the reason, the robot is told to stop first (:meth:`RobotLink.safe_stop`: Drive Direct 0 0, then Stop 173,
or on a Create 1 Pause Stream and Start 128); then the port is read until quiet (``drain_s``) so that every frame the
robot sent is in the capture and learned on; then the capture, the predictions (every step learned, up to a learning
error if there was one), the config, the summary and the metrics are saved.  Signals: during the set-up (nothing sent
to the robot yet) SIGINT / SIGTERM abort it; from the stream on they are recorded, never raised -- the first ends the
stream as the table says, later ones (the clean-up has begun) are deferred until the motors are stopped and everything
is saved; a deferred SIGTERM still ends the session 143 / KILLED.
"""
from __future__ import annotations

import datetime as _dt
import gc
import json
import logging
import math
import queue
import sys
import time
from pathlib import Path

import numpy as np
from omegaconf import OmegaConf

from irobot.logs.oi import STREAM_PERIOD_S
from irobot.logs.schema import FIELDS
from sim.behaviour import make_behaviour
from transfer.config import adviser_plan, transfer_inputs
from transfer.control.arm import learning_columns
from transfer.control.loop import ControlLoop
from transfer.control.matching import matched_rate
from transfer.control.reflex import make_reflex
from transfer.infra.tracking import tracker_from
from transfer.live.capture import CaptureWriter
from transfer.live.config import LiveSettings, live_settings
from transfer.live.control import ControlLearner, decisions_path
from transfer.live.ending import SessionEnd, ending, finish, join_reader, predictions_path
from transfer.live.growth import LiveGrowth, growth_packets, grows
from transfer.live.learner import LiveLearner
from transfer.live.link import LinkError, RobotLink
from transfer.live.parser import StreamParser
from transfer.live.reader import StreamReader, hazard_packets
from transfer.live.signals import SessionSignals
from transfer.live.telemetry import MetricsSender
from transfer.sim2real import arm_topology, obtain_advisers
from transfer.sim2real.arms import get_arm
from transfer.sim2real.questions import signal_sources

log = logging.getLogger(__name__)

__all__ = ["run_session", "SessionEnd", "stream_packets", "SAFETY_PACKETS", "predictions_path"]

#: Packets streamed in addition when the session drives: 7 bumps and wheel drops, 9-12 cliffs.
SAFETY_PACKETS = (7, 9, 10, 11, 12)
_DRIVABLE = ("spin_constant", "spin_random_speed")  # open-loop behaviours: the command depends on time only
_CLOSED_LOOP = ("wander",)  # closed-loop behaviours: the command depends on the frames (transfer.live.control)


def stream_packets(cfg, drive: bool) -> list[int]:
    """The packet ids the experiment's signals come from (in id order), plus the safety packets when driving."""

    T = cfg.transfer
    names = [c for n in [s.name for s in T.features.signals] + [q.target for q in T.questions]
             for c in signal_sources(n)]  # a derived signal (bump) streams its sources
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
    if get_arm(cfg.adviser.arm).bank and OmegaConf.select(cfg, "adviser.bank.grow.enabled", default=False):
        ids |= growth_packets()  # the scene fit of a bank that grows reads the light bumps and the encoders
    return sorted(ids)


def _behaviour(s: LiveSettings):
    """The behaviour that drives the robot (None: it stands still), seeded by the session's seed."""
    if s.behaviour_config is None:
        return None
    return make_behaviour(s.behaviour_config, np.random.default_rng(s.seed), STREAM_PERIOD_S, s.max_speed)


def _schedule(s: LiveSettings, beh):
    """An open-loop behaviour's (left, right) wheel command per frame (None: closed loop or standing still)."""
    if beh is None or beh.needs_feedback:
        return None
    n = int(math.ceil((s.duration_s or 3600.0) / STREAM_PERIOD_S)) + 1
    return np.rint(beh.schedule(n))


def _closed_loop(cfg, topo, hordes, beh, link, out: Path, tracker):
    """The learner of a closed-loop session: the control loop (the reflex of ``reflex=``), sending from this thread.
    A random reflex (``reflex=random``) fires at ``reflex.rate_per_min``, or, with ``reflex.match_sweep``, at the
    reference cell's rate on this seed read from the tracking store (:func:`transfer.control.matching.matched_rate`),
    before anything is sent to the robot."""
    rdef = OmegaConf.to_object(cfg.reflex)
    if rdef.enabled and rdef.source == "oracle":
        raise ValueError("reflex.source=oracle: the true return needs a simulator that can drive forward and come back "
                         "(experiment=reflex_control); a live robot has none: choose reflex.source=real, adviser or bank")
    rate = None
    if rdef.enabled and rdef.kind == "random" and rdef.rate_per_min is None:
        m = matched_rate(tracker, rdef, int(cfg.seed))
        rate = m.rate_per_min
        log.info("live: random reflex at %.3f firings per minute, matched to run %s (%s, seed %s)", rate, m.run_id,
                 m.cell, cfg.seed)
    reflex = make_reflex(rdef, STREAM_PERIOD_S, np.random.default_rng([int(cfg.seed), 0x7EF1E7]),
                         forward_mm_s=beh.wheels(0)[0], rate_per_min=rate)
    loop = ControlLoop(topo, hordes, cfg.transfer.questions if not OmegaConf.is_config(cfg.transfer.questions) else
                       OmegaConf.to_object(cfg.transfer.questions), OmegaConf.to_object(cfg.transfer.features), beh,
                       reflex, rdef.watched() if rdef.enabled else ())
    return ControlLearner(loop, link, STREAM_PERIOD_S, decisions_path(out))


def learning_setup(cfg, tracker):
    """Advisers and the real topology, built by the transfer pipeline as the offline real stage builds them, from the
    signal names alone (a live session has no log to take ranges from: every target needs a schema range)."""
    inputs = transfer_inputs(cfg)
    plan = adviser_plan(cfg, inputs.arm)
    if plan.calibration.mode == "loo":
        raise ValueError("transfer.calibration.mode=loo leaves the scored log out of the calibration, and a live "
                         "session scores no log: use mode=all (calibrated on every log of transfer.calibration.logs)")

    # the learning table's columns from the signal names alone (feature signals, cumulants, rho of off-policy
    # questions): every target needs a schema range or a threshold (offline the range comes from the whole log)
    columns, ranges = learning_columns(inputs.questions, inputs.features, "live set-up")
    tags = {"setting": inputs.setting, "arm": inputs.arm.name, "seed": str(cfg.seed), "sim_domain": plan.sim_domain,
            "experiment": cfg.experiment.name}
    advisers, _ = obtain_advisers(inputs, plan, tracker, tags)
    if grows(inputs, plan):  # a bank that grows: its members to come asleep, joined by transfer.live.growth
        arm = arm_topology(inputs, columns, ranges, advisers, plan.bank, pending=plan.bank.grow.max_new)
        return arm.topology, arm.hordes, arm.real_names, advisers, (inputs, plan, arm.pending)
    topo, hordes, real_names = arm_topology(inputs, columns, ranges, advisers, plan.bank)
    return topo, hordes, real_names, advisers, None


class SessionLoop:
    """The main thread's side of the loop: learn the frames the reader queues, progress, metrics; the end."""

    #: at most this many queued frames are learned in one call (one learning table: ~5x faster than frame by frame),
    #: and no more than about BATCH_S seconds of learning (at the mean step time), so progress and metrics keep coming
    BATCH, BATCH_S = 256, 0.5

    def __init__(self, settings: LiveSettings, link: RobotLink, learner: LiveLearner, headline, schedule):
        self.settings, self.link, self.learner = settings, link, learner
        self.capture: CaptureWriter | None = None
        self.run = None  # the MLflow run (tracker.run(...))
        self.sender: MetricsSender | None = None
        self.reader: StreamReader | None = None
        self.summary: dict = {}
        self.end: SessionEnd | None = None  # set once the session has ended and saved (then re-raised errors carry it)
        self.parser = StreamParser()
        self.headline = headline
        self.head_idx = [learner.names.index(n) for n in headline]
        self.schedule = schedule
        self.queue: queue.Queue = queue.Queue()
        self.error: BaseException | None = None  # a learning (or main-thread) error: the stream is stopped
        self.stop_signal: str | None = None  # the signal that ended the stream
        self.points: list[tuple] = []
        self.max_backlog = 0
        self.t0 = time.monotonic()
        self._last_progress = self.t0
        self._last_flush = self.t0
        self._warned_slow = False
        self._told_draining = False
        self.isatty = sys.stderr.isatty()
        self.growth: LiveGrowth | None = None  # a bank that grows (adviser.bank.grow.enabled)

    @property
    def t_stream(self) -> float:
        return self.reader.t_stream if self.reader is not None else self.t0

    @property
    def frames(self) -> int:
        return self.reader.frames if self.reader is not None else 0

    # ------------------------------------------------------------------------------------------------- signals
    def on_signal(self, name: str) -> str:
        """Called from the signal handler (main thread, between two bytecodes): no I/O, attribute assignments only."""
        r = self.reader
        if self.stop_signal is None and r.cause is None and r.stop_request is None and self.error is None:
            self.stop_signal = name
            r.stop_request = "stopped by Ctrl-C (SIGINT)" if name == "SIGINT" else f"stopped by {name}"
            return "stream"
        return "clean-up"

    # ---------------------------------------------------------------------------------------------- the loop
    def consume(self) -> None:
        """Learn every frame the reader queues, in order, until it puts None (after its drain)."""
        done = False
        while not done:
            batch, n = [], 0
            mean_step = self.learner.learn_s / self.learner.steps if self.learner.steps else 0.0
            most = int(min(self.BATCH, max(1.0, self.BATCH_S / mean_step))) if mean_step > 0 else self.BATCH
            try:
                item = self.queue.get(timeout=0.05)
                while item is not None:
                    batch.append(item)
                    n += item.n_frames
                    if n >= most:
                        break
                    item = self.queue.get_nowait()
            except queue.Empty:
                pass
            else:
                done = item is None
            try:
                if batch:
                    self.learn(batch)
                if self.reader.draining.is_set() and not self._told_draining:
                    self._told_draining = True
                    self.tell_stopping()
                self.tick(time.monotonic())
            except Exception as e:  # progress, metrics: stop the robot, save what there is
                self.fail(e)

    def fail(self, e: BaseException) -> None:
        if self.error is None:
            self.error = e
            log.error("live: %s: %s; stopping the robot, saving what was received and learned", type(e).__name__, e,
                      exc_info=e)
        if self.reader.stop_request is None:
            self.reader.stop_request = f"stopped by an error ({type(e).__name__})"

    def learn(self, chunks: list) -> None:
        """Decode the chunks (the parser's, in order) and learn one step per frame."""
        self.max_backlog = max(self.max_backlog, self.frames - self.learner.steps)
        if self.error is not None:  # after an error: the frames are captured and counted (reader), not learned
            return
        first_step = self.learner.steps
        slow_before = self.learner.slow_steps
        try:
            frames = self.parser.decode(chunks)
            if hasattr(self.learner, "loop"):  # the closed loop: each frame's read time, for the command's latency
                read_at = np.concatenate([np.full(c.n_frames, getattr(c, "read_at", np.nan)) for c in chunks])
                self.learner.learn(frames, read_at=read_at)
            else:
                Y = self.learner.learn(frames)
                if self.growth is not None:  # the trigger, the worker's result, a member's join (between chunks)
                    self.growth.after(frames, self.learner.last_table, Y, self.learner.online)
        except Exception as e:
            self.fail(e)
        finally:  # the points of every step learned, those of a chunk cut short by an error included
            Y = np.asarray(self.learner.predictions[first_step:]).reshape(-1, len(self.learner.names))
            for j, name in zip(self.head_idx, self.headline):
                self.points.extend((f"live/pred/{name}", float(v), first_step + i) for i, v in enumerate(Y[:, j]))
        if self.learner.slow_steps > slow_before and not self._warned_slow:
            self._warned_slow = True
            log.warning("live: a learning step took %.1f ms, longer than the %.0f ms stream period: the learner "
                        "falls behind, frames wait in its queue (none is dropped; the safety checks do not wait); "
                        "%d slow step(s) so far", self.learner.max_step_s * 1e3, STREAM_PERIOD_S * 1e3,
                        self.learner.slow_steps)

    def tell_stopping(self) -> None:
        r = self.reader
        waiting = self.frames - self.learner.steps
        log.info("live: %s: robot stopped; draining the port (until quiet for %g s)%s", r.reason, r.drain_s,
                 f", then learning the {waiting} frame{'s' * (waiting != 1)} still queued" if waiting > 0 and self.error is None else "")

    def tick(self, now: float, force: bool = False) -> None:
        if force or now - self._last_progress >= self.settings.progress_every_s:
            self._last_progress = now
            self.progress(now)
        if force or now - self._last_flush >= self.settings.mlflow_every_s:
            self._last_flush = now
            self.flush_metrics(now)

    def stats(self, now: float) -> dict:
        c = self.parser.counts
        el = max(now - self.t_stream, 1e-9)
        return {"live/steps": self.learner.steps, "live/frames": c["frames"], "live/rate_hz": self.learner.steps / el,
                "live/bad_checksum": c["bad_checksum"], "live/truncated": c["truncated"],
                "live/bytes_outside_frames": c["bytes_outside_frames"], "live/bytes": self.capture.bytes,
                "live/slow_steps": self.learner.slow_steps, "live/max_step_ms": self.learner.max_step_s * 1e3,
                "live/backlog_frames": max(self.frames - self.learner.steps, 0) if self.error is None else 0,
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
        if s["live/backlog_frames"]:
            line += f" | {s['live/backlog_frames']} frames to learn"
        print(("\r" + line) if self.isatty else line, end="" if self.isatty else "\n", file=sys.stderr, flush=True)

    def flush_metrics(self, now: float) -> None:
        step = self.learner.steps
        pts = self.points + [(k, float(v), step) for k, v in self.stats(now).items()]
        self.points = []
        self.sender.send(pts)


def run_session(cfg) -> SessionEnd:
    """Run a live session from a composed ``conf/live.yaml`` config; never leaves the motors running."""
    s = live_settings(cfg)
    robot, baud = s.robot, s.baud
    beh = _behaviour(s)
    schedule = _schedule(s, beh)
    closed = beh is not None and beh.needs_feedback
    ids = stream_packets(cfg, drive=beh is not None)
    lacking = [p for p in hazard_packets(s.stop_on) if p not in ids]
    if lacking:  # before anything is sent to the robot
        raise ValueError(f"control.live_stop_on: the stop conditions {list(s.stop_on)} are carried by packets "
                         f"{lacking}, which the stream {ids} does not include")
    end = SessionEnd("", 1, "FAILED")
    link = session = tracker = None
    with SessionSignals() as sig:
        try:
            link = RobotLink(s.port, baud, robot=robot)  # first: a wrong port fails before any training
            tracker = tracker_from(OmegaConf.to_object(cfg.tracking), s.experiment)
            topo, hordes, real_names, advisers, grow = learning_setup(cfg, tracker)
            headline = [n for n in s.headline if n in topo.names] or real_names[:3]
            out = s.out
            out.parent.mkdir(parents=True, exist_ok=True)
            learner = _closed_loop(cfg, topo, hordes, beh, link, out, tracker) if closed else \
                LiveLearner(topo, hordes, cfg.transfer.questions, cfg.transfer.features, STREAM_PERIOD_S)
            learner.warm_up()
            session = SessionLoop(s, link, learner, headline, schedule)
            if grow is not None:
                if closed:
                    raise ValueError("adviser.bank.grow: a bank that grows is for the prediction experiments; the "
                                     "closed loop (behaviour=wander) does not grow its bank")
                session.growth = LiveGrowth(grow[0], grow[1], topo, learner.online, grow[2], STREAM_PERIOD_S)
                session.growth.warm_up()  # the worker process and its imports, before the robot is driven
            arm = s.arm
            tags = {"stage": "live", "arm": arm, "setting": s.setting, "seed": str(s.seed),
                    "experiment": s.experiment, "port": s.port, "robot": robot, "capture": str(out),
                    "behaviour": s.behaviour or "none", "packets": ",".join(map(str, ids)),
                    "reflex": s.reflex, "stop_on": ",".join(s.stop_on)}
            meta = {"robot": robot, "source_format": "oi", "source_file": str(out), "notes": "transfer.live session",
                    "recorded_at": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
                    "port": s.port, "baud": baud, "packets": ids, "experiment": s.experiment,
                    "arm": arm, "behaviour": s.behaviour, "reflex": s.reflex}
            run_name = f"{s.setting}-live-{arm}-{_dt.datetime.now():%Y%m%d-%H%M%S}"
            with tracker.run(run_name, tags) as run, CaptureWriter(out, meta) as capture:
                session.run, session.capture, session.sender = run, capture, MetricsSender(run)
                end = _run(cfg, s, session, link, ids, sig, out)
        except BaseException as e:
            if session is not None and session.end is not None:
                end = session.end  # the session ended, stopped the robot and saved; MLflow has its status
            elif isinstance(e, LinkError):
                end.reason, end.exit_code, end.status = str(e), 1, "FAILED"
            elif isinstance(e, KeyboardInterrupt):  # only the set-up raises it: nothing was sent to the robot
                end.reason, end.exit_code, end.status = "stopped by Ctrl-C (SIGINT) during set-up", 130, "KILLED"
            elif isinstance(e, SystemExit):
                end.reason = f"stopped by {sig.first or 'SystemExit'} during set-up"
                end.exit_code, end.status = 143 if sig.first == "SIGTERM" else 1, "KILLED"
            elif isinstance(e, Exception):
                end.reason, end.exit_code, end.status = f"error: {type(e).__name__}: {e}", 1, "FAILED"
                log.exception("live: session failed")
            else:
                raise
        finally:
            if link is not None:
                if not link.stopped and link.sent:  # only if the reader could not (it always tries)
                    link.safe_stop()
                link.close()
            if session is not None and session.growth is not None:
                session.growth.close()  # its worker process; a member still in the making is dropped
    summary = session.summary if session is not None else {}
    end.summary = {**summary, "reason": end.reason, "status": end.status, "exit_code": end.exit_code,
                   "signals": [list(x) for x in sig.received],
                   "mlflow_run_id": session.run.run_id if session is not None and session.run is not None else None,
                   "tracking_uri": tracker.uri if tracker is not None else None}
    if summary:
        Path(summary["capture"] + ".summary.json").write_text(json.dumps(end.summary, indent=1, default=str))
    return end


def _run(cfg, s: LiveSettings, session: SessionLoop, link: RobotLink, ids, sig: SessionSignals, out: Path) -> SessionEnd:
    """The stream, the stop, the drain, the catch-up, the saving; then the end (raised again for MLflow's status)."""
    reader = session.reader = StreamReader(
        link, session.capture, session.parser, session.queue, ids, session.t0, session.schedule,
        s.duration_s, s.stream_timeout_s, s.drain_s, s.stop_on, learned=lambda: session.learner.steps,
        max_backlog_frames=s.max_backlog_frames if s.drives else None)  # a robot standing still may wait
    sig.stream(session.on_signal)  # from here on a signal is recorded and handled, never raised
    switch = sys.getswitchinterval()
    sys.setswitchinterval(min(switch, _SWITCH_S))  # the reader gets the interpreter within ~1 ms of its data
    # the set-up's objects (MLflow, Hydra, pandas, the advisers: ~0.5 M) out of the garbage collector's reach: a full
    # collection over them holds every thread, the reader's safety stop too, for ~0.3 s (measured); after the freeze
    # a collection sees only what the stream allocates
    gc.collect()
    gc.freeze()
    try:
        reader.start()
        try:
            session.consume()
        except BaseException as e:  # a bug of the main thread: the reader still stops and drains
            session.fail(e)
            join_reader(session)
        reader.join()
    finally:
        sys.setswitchinterval(switch)
        gc.unfreeze()
    finish(cfg, session, link, out)
    end, error = ending(session, sig)
    session.end = end
    session.summary.update(reason=end.reason, exit_code=end.exit_code, status=end.status)
    try:
        session.run.set_tags({"stop_reason": end.reason[:500]})
    except Exception as e:
        log.warning("live: MLflow: could not tag the run's stop reason (%s: %s)", type(e).__name__, e)
    if error is not None:
        raise error  # the run ends FAILED (KILLED for SIGTERM) with it; run_session returns ``session.end``
    return end


#: the interpreter's switch interval during the stream (default 5 ms): a learning step holding the interpreter
#: would otherwise hold the reader for up to 5 ms at each of its system calls
_SWITCH_S = 0.0005


