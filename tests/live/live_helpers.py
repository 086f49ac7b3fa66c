"""Helpers of the live tests: a real ``python -m sim.serve`` process, polling, the offline replay of a capture."""
from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]


class VirtualCreate:
    """``python -m sim.serve`` in a subprocess; ``stop()`` ends it with SIGINT and returns its final counts."""

    def __init__(self, tmp: Path, *overrides: str, name: str = "serve"):
        self.stats_path = tmp / f"{name}.stats.json"
        self.command_log = tmp / f"{name}.commands.jsonl"
        args = [sys.executable, "-m", "sim.serve", "robot=create2", "arena=wall", f"stats={self.stats_path}",
                f"command_log={self.command_log}", *overrides]
        self.proc = subprocess.Popen(args, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        line = self.proc.stdout.readline()
        if not line.startswith("port: "):
            self.proc.kill()
            raise RuntimeError(f"sim.serve did not print its port first: {line!r} {self.proc.stderr.read()[-2000:]}")
        self.port = line.split(" ", 1)[1].strip()
        self.output = ""

    def stop(self, timeout: float = 10.0, exits_itself: bool = False, sig=signal.SIGINT) -> dict:
        """Send ``sig`` (or, ``exits_itself``, wait for the exit), then the final counts."""
        if exits_itself:
            self.proc.wait(timeout=timeout)
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
        out, err = self.proc.communicate(timeout=timeout)
        self.output = out
        assert self.proc.returncode == 0, f"sim.serve exited {self.proc.returncode}: {err[-3000:]}"
        return json.loads(self.stats_path.read_text())

    def commands(self) -> list[dict]:
        return [json.loads(line) for line in self.command_log.read_text().splitlines() if line.strip()]

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.communicate()


def wait_for(predicate, timeout: float, what: str):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if predicate():
            return
        time.sleep(0.05)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


def run_status(end) -> str:
    from mlflow.tracking import MlflowClient

    return MlflowClient(end.summary["tracking_uri"]).get_run(end.summary["mlflow_run_id"]).info.status


def replay(cfg, capture: Path, grown=(), join_steps=()) -> tuple[list, np.ndarray]:
    """The offline real stage's learning on the capture (what `transfer.app real=oi_stream real.path=...` runs); a
    bank that grew: its ``grown`` members, awake from ``join_steps`` (the offline grown topology)."""
    from omegaconf import OmegaConf

    from irobot.logs import load_log
    from transfer.config import adviser_plan, transfer_inputs
    from transfer.experiments.common import tracker_for
    from transfer.sim2real import arm_topology, obtain_advisers, question_table

    mapping = OmegaConf.to_container(OmegaConf.load(ROOT / "conf" / "real" / "oi_stream.yaml"))
    log_table, _ = load_log(capture, mapping=mapping)
    inputs = transfer_inputs(cfg)
    table, ranges = question_table(log_table, inputs.questions, inputs.features, str(capture))
    plan = adviser_plan(cfg)
    advisers, _ = obtain_advisers(inputs, plan, tracker_for(cfg))
    awake = [0] * len(advisers) + [int(j) for j in join_steps] if grown else None
    topo, hordes, _ = arm_topology(inputs, list(table), ranges, advisers + list(grown), plan.bank, awake)
    return topo.names, topo.run(table, hordes=hordes).predictions


def commands_tail(vc, n=2):
    return [(c["name"], c["data"]) for c in vc.commands()[-n:]]


STOP_TAIL = [("drive_direct", [0, 0, 0, 0]), ("stop", [])]
