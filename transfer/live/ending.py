"""How a live session ends: why, with which exit code and MLflow status (:func:`ending`), and what it saves once the
robot is stopped and the port drained -- the capture, the predictions, the config, the decisions of a closed loop,
the summary and the final metrics, each tried on its own (:func:`finish`)."""
from __future__ import annotations

import logging
import queue
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from omegaconf import OmegaConf

from transfer.live.control import decisions_path
from transfer.live.link import RobotLink
from transfer.live.signals import SessionSignals

log = logging.getLogger("transfer.live.session")

__all__ = ["SessionEnd", "predictions_path", "join_reader", "ending", "finish"]


@dataclass
class SessionEnd:
    reason: str
    exit_code: int
    status: str
    summary: dict = field(default_factory=dict)


def predictions_path(capture: str | Path) -> Path:
    capture = Path(capture)
    return capture.with_name(capture.name + ".predictions.parquet")


def join_reader(session) -> None:
    """Take what the reader still queues (not learned) until it has drained and ended."""
    while True:
        try:
            if session.queue.get(timeout=0.1) is None:
                return
        except queue.Empty:
            if not session.reader.is_alive():
                return


def ending(session, sig: SessionSignals) -> tuple[SessionEnd, BaseException | None]:
    """Why the session ended, its exit code and MLflow status, and the exception that sets that status."""
    r = session.reader
    if session.error is not None:
        e = session.error
        end, error = SessionEnd(f"error: {type(e).__name__}: {e}", 1, "FAILED"), e
    elif r.error is not None:
        end, error = SessionEnd(r.reason, 1, "FAILED"), r.error
    elif r.cause in ("safety", "backlog"):  # the session stopped the robot to keep it safe
        end, error = SessionEnd(r.reason, 2, "FINISHED"), None
    elif session.stop_signal == "SIGTERM":
        end, error = SessionEnd(r.reason, 143, "KILLED"), SystemExit(143)
    else:  # duration_s, Ctrl-C
        end, error = SessionEnd(r.reason, 0, "FINISHED"), None
    late = [name for name, phase in sig.received if phase == "clean-up"]
    if late:
        what = " and ".join(dict.fromkeys(late))
        end.reason += (f"; then {what} during the clean-up, deferred until the motors were stopped and everything "
                       f"was saved")
        if "SIGTERM" in late and end.exit_code != 143:
            end.exit_code, end.status, error = 143, "KILLED", SystemExit(143)
    return end, error


def finish(cfg, session, link: RobotLink, out: Path) -> None:
    """After the reader stopped the robot and drained the port, and every frame queued was learned: save; then
    tell MLflow.  Each step is tried on its own: a failure is reported, it does not cost the others."""
    r = session.reader
    problems = list(r.problems)
    if not link.stopped and not link.closed:  # the reader always stops the robot; this is the last resort
        problems += link.safe_stop()
    now = time.monotonic()

    def attempt(what: str, fn) -> bool:
        try:
            fn()
            return True
        except Exception as e:
            problems.append(f"{what}: {type(e).__name__}: {e}")
            log.error("live: could not %s (%s: %s)", what, type(e).__name__, e)
            return False

    attempt("show progress and queue the metrics", lambda: session.tick(now, force=True))
    if session.isatty:
        print(file=sys.stderr)
    preds = predictions_path(out)
    cfg_path = out.with_name(out.name + ".config.yaml")
    saved = []
    if attempt("save the predictions", lambda: session.learner.frame().to_parquet(preds, index=False)):
        saved.append(preds)
    if attempt("save the config", lambda: cfg_path.write_text(OmegaConf.to_yaml(cfg, resolve=True))):
        saved.append(cfg_path)
    growth = getattr(session, "growth", None)
    if growth is not None and growth.advisers:
        grown = []
        if attempt("save the grown members", lambda: grown.extend(growth.save(out))):
            saved.extend(grown)
    closed = hasattr(session.learner, "loop")
    if closed:

        if attempt("close the decisions", session.learner.close):
            saved.append(decisions_path(out))
    session.capture.close()
    stats = session.stats(now)
    hazard = r.hazard or {}
    ended = r.ended_at or now

    def since_t0(t):
        return None if t is None else t - session.t0

    def ms_after_hazard(t):
        return None if t is None or not hazard else (t - hazard["read_at"]) * 1e3

    session.summary = {"reason": r.reason, "frames": session.parser.counts["frames"], "steps": session.learner.steps,
                       "bytes": session.capture.bytes, **session.parser.counts,
                       "slow_steps": session.learner.slow_steps, "max_step_ms": session.learner.max_step_s * 1e3,
                       "max_backlog_frames": max(session.max_backlog, r.max_backlog_seen),
                       "max_backlog_bound_frames": r.max_backlog_frames,
                       "capture": str(out), "sidecar": str(session.capture.sidecar), "predictions": str(preds),
                       "problems": problems, "last_commands": link.last_commands,
                       "duration_s": ended - session.t_stream,  # the stream: from Stream to the end of the drain
                       "learning_done_s": now - ended,  # then, the learning still to do
                       # the stop: why (when the reason arose), Drive Direct 0 0 written to the port, and sent by it
                       "stop_decided_at_s": since_t0(r.stop_decided_at),
                       "stop_written_at_s": since_t0(link.stop_written_at),
                       "stop_flushed_at_s": since_t0(link.stop_flushed_at),
                       # a safety stop: the hazard frame, when the read holding it returned, and how long until the
                       # stop was written (flushed: on a pty, until the virtual robot read it)
                       "hazard_frame": hazard.get("frame"), "hazard_read_at_s": since_t0(hazard.get("read_at")),
                       "hazard_to_stop_ms": ms_after_hazard(link.stop_written_at),
                       "hazard_to_stop_flushed_ms": ms_after_hazard(link.stop_flushed_at),
                       "stop_on": list(r.stop_on)}
    if closed:  # the closed loop: the decisions, the reflex's firings, frame-to-command latency
        session.summary["control"] = {"reflex": str(OmegaConf.select(cfg, "reflex.name", default="none")),
                                      "decisions": str(saved[-1]) if saved and saved[-1].name.endswith(
                                          ".decisions.csv") else None, **session.learner.stats()}
    if growth is not None:  # a bank that grows: what grew, when, and what it cost
        session.summary["grow"] = growth.summary()
    run = session.run
    try:
        session.sender.close()
        final = {k.replace("live/", "live/final_"): v for k, v in stats.items()
                 if k not in ("live/backlog_bytes", "live/backlog_frames")}
        final["live/duration_s"] = session.summary["duration_s"]
        if session.summary["hazard_to_stop_ms"] is not None:
            final["live/hazard_to_stop_ms"] = session.summary["hazard_to_stop_ms"]
        for k, v in session.summary.get("control", {}).items():
            if isinstance(v, (int, float)) and not isinstance(v, bool):
                final[f"control/{k}"] = float(v)
        if growth is not None:
            final.update(growth.metrics())
            run.set_tags({"grown": growth.grown().tag()})
        run.log_metrics(final)
        for p in (out, session.capture.sidecar, *saved):
            if Path(p).is_dir():  # a grown member's adviser folder
                run.log_artifacts(p, f"grown/{Path(p).name}")
            else:
                run.log_artifact(p)
        run.set_tags({"last_commands": "; ".join(link.last_commands)})  # stop_reason: by _run, once it is final
    except Exception as e:  # tracking trouble must not cost the capture: it is saved; say so
        problems.append(f"MLflow: could not log the live session ({type(e).__name__}: {e})")
        log.warning("live: %s", problems[-1])
