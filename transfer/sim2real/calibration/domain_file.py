"""The calibrated domain as a file: a full robot domain YAML (``sim/domain=<name>``) with its provenance in comments,
and the per-log scenes the calibration found in ``scene_fit:`` (informational: the arena does not apply it)."""
from __future__ import annotations

import copy
import datetime as _dt
import os
from pathlib import Path

import numpy as np
import yaml

from irobot.provenance import git_commit
from transfer.sim2real.calibration.search import CalibrationResult

__all__ = ["write_domain"]


def _plain(x):
    if isinstance(x, dict):
        return {k: _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, np.generic):
        return x.item()
    return x


def write_domain(result: CalibrationResult, out: Path, name: str | None = None, command: str | None = None) -> Path:
    """Write the calibrated robot as a full domain YAML (``conf/sim/domain/<name>.yaml``, usable as
    ``sim/domain=<name>``) with its provenance in comments at the top; the fitted scene settings are not in its
    ``scene:`` (so a session variation of them composes with it) but in ``scene_fit:``, per log with their range;
    atomic."""

    out = Path(out)
    name = name or out.stem
    domain = _plain(copy.deepcopy(result.node["domain"]))
    domain["name"] = name
    robot, scene = result.robot_params, result.scene_params
    now = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
    obj = result.settings["objective"]["name"]
    lines = [f"# Calibrated robot domain `{name}`: written by `python -m transfer.calibrate` (transfer/sim2real/calibration/) at {now}.",
             f"# git commit {git_commit()}"]
    if command:
        lines.append(f"# command: {command}")
    lines.append("# real logs it was fitted to (sha256):")
    lines += [f"#   {n}  {h}" for n, h in result.logs]
    lines.append(f"# objective `{obj}`; budget {result.budget} robot candidates ({result.generations} CMA-ES "
                 f"generations of {result.popsize}), {result.simulations} simulations, seed {result.seed}, simulator "
                 f"seed {result.settings['sim_seed']}; {len(robot)} robot parameters, {len(scene)} scene parameter(s) "
                 f"per log (scene search {result.settings['scene_search']})")
    lines.append(f"# objective, each log at its best scene: initial (nominal) {result.initial:.4f} -> final "
                 f"{result.final:.4f}")
    for n, _ in result.logs:
        sc = "".join(f", {p.path[len('arena.'):]} {result.scene_initial[n][p.path]:.4g} -> "
                     f"{result.scene_final[n][p.path]:.4g}" for p in scene)
        lines.append(f"#   {n}: {result.per_log_initial[n]:.4f} -> {result.per_log_final[n]:.4f}{sc}")
    lines.append("# fitted robot parameters (nominal -> calibrated, [range]):")
    for p in robot:
        lines.append(f"#   {p.path}: {result.nominal[p.path]:.6g} -> {result.best[p.path]:.6g} "
                     f"[{p.low:g}, {p.high:g}{', log' if p.log else ''}]")
    if scene:
        lines.append("# Scene settings (arena.*) were fitted per log: `scene_fit:` below records them and their range "
                     "(informational; not applied).")
        lines.append("# Use them as a session variation or a bank of scene hypotheses, e.g. "
                     + ", ".join(f"{{path: {p.path}, low: {result.scene_range[p.path][0]:.4g}, high: "
                                 f"{result.scene_range[p.path][1]:.4g}}}" for p in scene) + ".")
    text = "\n".join(lines) + "\n" + yaml.safe_dump(domain, sort_keys=False, default_flow_style=None, width=118)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.{os.getpid()}.tmp")
    tmp.write_text(text)
    os.replace(tmp, out)
    return out
