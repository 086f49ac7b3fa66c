"""``python -m transfer.live experiment=lightbump_transfer adviser=frozen port=/dev/ttyUSB0 [duration_s=60]
[behaviour=spin_constant] [out=runs/live/session.oi]``: GVFs learning live from a Create's serial port.

A Hydra app on ``conf/live.yaml``; the work is done by :func:`transfer.live.session.run_session`.  It ends with one
line saying why it stopped, what was received and saved, and the MLflow run; the exit code says how it ended
(0 duration reached or Ctrl-C, 2 safety stop, 1 failure, 143 SIGTERM).
"""
from __future__ import annotations

import logging
import sys

import hydra
import mlflow  # noqa: F401  (MLflow sets up its loggers when imported: quieted in main)
from omegaconf import DictConfig, OmegaConf

from irobot.paths import conf_dir
from transfer.infra.cli_help import app_help, wants_fast_help
from transfer.live import config as _config  # noqa: F401  (registers the schema)
from transfer.live.link import LinkError
from transfer.live.session import run_session

log = logging.getLogger("transfer.live")


def message(end) -> str:
    s = end.summary
    if "frames" not in s:
        return f"live: {end.reason}; nothing received, nothing saved"
    rejected = f"{s['bad_checksum']} bad checksum, {s['truncated']} truncated, {s['bytes_outside_frames']} bytes"
    return (f"live: {end.reason}. Received {s['frames']} frames ({s['bytes']} bytes; rejected {rejected}) in "
            f"{s['duration_s']:.1f} s, learned {s['steps']} steps (slowest {s['max_step_ms']:.2f} ms, "
            f"{s['slow_steps']} over the stream period)"
            + (f"; the stop was written {s['hazard_to_stop_ms']:.1f} ms after the hazard frame was read"
               if s.get("hazard_to_stop_ms") is not None else "")
            + _closed_loop(s.get("control")) + _grown(s.get("grow"))
            + f"; last commands sent: {', '.join(s['last_commands'])}"
            + (f" (problems: {'; '.join(s['problems'])})" if s["problems"] else "")
            + f". Capture {s['capture']} (+ .times.csv), predictions {s['predictions']}; MLflow run "
            f"{s.get('mlflow_run_id')} {end.status}.")


def _closed_loop(c) -> str:
    """What a closed loop did: the reflex's firings, the bumps and their rate, decisions not sent."""
    if not c:
        return ""
    rate = f"{c['bumps_per_min']:.1f}" if c.get("bumps_per_min") is not None else "–"
    reflex = (f"reflex {c['reflex']}: {c['firings']} firing{'s' * (c['firings'] != 1)} "
              f"({c['firings_in_contact']} with a bumper closed)" if c.get("reflex", "none") != "none" else "no reflex")
    return (f"; {reflex}, {c['bumps']} bump{'s' * (c['bumps'] != 1)} ({rate} per minute)"
            + (f", {c['decisions_late']} decision(s) sent after the next frame (logged as not sent)"
               if c.get("decisions_late") else ""))


def _grown(g) -> str:
    """What a bank that grows did: each member, when it joined and what it cost; or that none was needed."""
    if g is None:
        return ""
    ms = g.get("members") or []
    what = "; ".join(f"{m['hypothesis']} joined at {m['joined_s']:.1f} s (triggered at {m['trigger_s']:.1f} s, fitted "
                     f"in {m['fit_wall_s']:.1f} s, trained in {m['train_wall_s']:.1f} s)" for m in ms)
    return (f"; the bank grew {len(ms)} member{'s' * (len(ms) != 1)}: {what}" if ms else "; the bank did not grow") \
        + (" (a member still in the making was dropped)" if g.get("in_making") else "")


@hydra.main(config_path=str(conf_dir()), config_name="live", version_base="1.3")
def main(cfg: DictConfig) -> None:
    # MLflow's INFO lines ("Creating initial MLflow database tables", "Inferring model signature") are not the live
    # console's: its logger has a stream handler of its own (set at import, not propagated); warnings still show
    logging.getLogger("mlflow").setLevel(logging.WARNING)

    try:
        end = run_session(cfg)
    except (ValueError, KeyError, LinkError) as e:  # the config or the port, before anything was sent to the robot
        print(f"live: {e}", file=sys.stderr)
        sys.exit(1)
    print(message(end), flush=True)
    sys.exit(end.exit_code)


def cli() -> None:
    """``python -m transfer.live``: a plain ``--help`` without Hydra's scan of the config groups
    (:mod:`transfer.infra.cli_help`), anything else by Hydra."""
    if wants_fast_help(sys.argv[1:]):
        sys.stdout.write(app_help(conf_dir(), OmegaConf.load(conf_dir() / "hydra" / "help" / "live.yaml")))
        return
    main()


if __name__ == "__main__":
    cli()
