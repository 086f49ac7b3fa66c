"""The calibrated domain as a file: a full domain YAML (``sim/domain=<name>``) with its provenance in comments."""
from __future__ import annotations

import copy
import datetime as _dt
import os
from pathlib import Path

import numpy as np

from transfer.provenance import git_commit

from .search import CalibrationResult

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
    """Write the calibrated domain as a full domain YAML (``conf/sim/domain/<name>.yaml``, usable as
    ``sim/domain=<name>``) with its provenance in comments at the top; atomic."""
    import yaml

    out = Path(out)
    name = name or out.stem
    domain = _plain(copy.deepcopy(result.node["domain"]))
    domain["name"] = name
    now = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
    lines = [f"# Calibrated simulator domain `{name}`: written by `python -m sim.calibrate` (sim/calibrate/) "
             f"at {now}.",
             f"# git commit {git_commit()}"]
    if command:
        lines.append(f"# command: {command}")
    lines.append("# real logs it was fitted to (sha256):")
    lines += [f"#   {n}  {h}" for n, h in result.logs]
    lines.append(f"# budget {result.budget} simulations ({result.generations} CMA-ES generations of "
                 f"{result.popsize}), seed {result.seed}, simulator seed {result.settings['sim_seed']}, "
                 f"{len(result.params)} parameters")
    lines.append(f"# discrepancy: initial (nominal) {result.initial:.4f} -> final {result.final:.4f}")
    for n, _ in result.logs:
        lines.append(f"#   {n}: {result.per_log_initial[n]:.4f} -> {result.per_log_final[n]:.4f}")
    lines.append("# fitted (nominal -> calibrated, [range]):")
    for p in result.params:
        lines.append(f"#   {p.path}: {result.nominal[p.path]:.6g} -> {result.best[p.path]:.6g} "
                     f"[{p.low:g}, {p.high:g}{', log' if p.log else ''}]")
    lines.append("# Scene settings (arena.*) are in `scene:` below: sim.arena.layout applies them to the arena the "
                 "domain is used with.")
    text = "\n".join(lines) + "\n" + yaml.safe_dump(domain, sort_keys=False, default_flow_style=None, width=118)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.{os.getpid()}.tmp")
    tmp.write_text(text)
    os.replace(tmp, out)
    return out
