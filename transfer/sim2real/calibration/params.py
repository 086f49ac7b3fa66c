"""The fitted parameters: dotted paths into the ``sim`` node, their ranges, and the unit box CMA-ES searches.

``calibrate.params`` maps each path to ``[low, high]`` or ``[low, high, log]`` (searched on a log scale).
``domain.*`` (and ``behaviour.*``, ``physics.*``) paths are *robot* settings, one value for all the calibration logs;
``arena.*`` paths are *scene* settings, fitted per log (:mod:`transfer.sim2real.calibration.scene`; :func:`split_params`).  When a
candidate is simulated, a scene value goes to the domain's ``scene:`` mapping (:attr:`sim.config.DomainConfig.scene`),
which the arena applies.  A parameter's value ``v`` in ``[low, high]`` is the point
``u = (v - low) / (high - low)`` of the unit interval (``u = (ln v - ln low) / (ln high - ln low)`` on a log scale;
values outside the range are clamped to it).
"""
from __future__ import annotations

import copy
import dataclasses
import math
from dataclasses import dataclass
from typing import Sequence

from sim.config import load

__all__ = ["Param", "parse_params", "split_params", "nominal_value", "apply_params"]


@dataclass(frozen=True)
class Param:
    """One fitted setting: a dotted path into the ``sim`` node, its range, and its scale in the search box."""

    path: str
    low: float
    high: float
    log: bool = False

    def to_unit(self, v: float) -> float:
        v = min(max(float(v), self.low), self.high)
        if self.log:
            return (math.log(v) - math.log(self.low)) / (math.log(self.high) - math.log(self.low))
        return (v - self.low) / (self.high - self.low)

    def from_unit(self, u: float) -> float:
        u = min(max(float(u), 0.0), 1.0)
        if self.log:
            return float(math.exp(math.log(self.low) + u * (math.log(self.high) - math.log(self.low))))
        return float(self.low + u * (self.high - self.low))


def _flat_ranges(spec: dict, prefix: str = "") -> dict:
    """``{"a.b": [..], "a": {"c": [..]}}`` -> ``{"a.b": [..], "a.c": [..]}``; a nested entry (what a command-line
    override ``+calibrate.params.domain.light_bump.d0=[0.02,0.1]`` makes) replaces a flat one of the same path."""
    flat, nested = {}, {}
    for k, v in dict(spec).items():
        if isinstance(v, dict):
            nested.update(_flat_ranges(v, f"{prefix}{k}."))
        else:
            flat[f"{prefix}{k}"] = v
    flat.update(nested)
    return flat


def parse_params(spec: dict) -> list[Param]:
    """``{path: [low, high]}`` or ``{path: [low, high, "log"]}`` -> params, in the mapping's order."""
    out = []
    for path, rng in _flat_ranges(spec).items():
        rng = list(rng)
        if len(rng) not in (2, 3) or not float(rng[0]) < float(rng[1]):
            raise ValueError(f"calibrate.params.{path}: expected [low, high] or [low, high, log] with low < high, "
                             f"got {rng}")
        is_log = len(rng) == 3 and str(rng[2]).lower() in ("log", "true")
        if len(rng) == 3 and not is_log and str(rng[2]).lower() not in ("lin", "linear", "false"):
            raise ValueError(f"calibrate.params.{path}: the third entry is the scale, 'log' or 'lin', got {rng[2]!r}")
        if is_log and float(rng[0]) <= 0:
            raise ValueError(f"calibrate.params.{path}: a log-scale range needs low > 0, got {rng}")
        if not path.split(".")[0] in ("domain", "arena", "behaviour", "physics"):
            raise ValueError(f"calibrate.params.{path}: paths start with domain., arena., behaviour. or physics. "
                             f"(bearings: domain.light_bump.bearing_offset_deg.<sensor>)")
        out.append(Param(str(path), float(rng[0]), float(rng[1]), is_log))
    if not out:
        raise ValueError("calibrate.params: no parameters to fit")
    return out


def split_params(params: Sequence[Param]) -> tuple[list[Param], list[Param]]:
    """``(robot, scene)``: the parameters shared by every log, and the ``arena.*`` ones fitted per log."""
    return ([p for p in params if not p.path.startswith("arena.")], [p for p in params if p.path.startswith("arena.")])


_DICT_DEFAULTS = {"sensor_gain": 1.0}  # a missing per-sensor entry means this (others: 0)


def _walk_get(obj, parts: list[str], full: str):
    for i, part in enumerate(parts):
        if isinstance(obj, list):
            obj = obj[int(part)]
        elif isinstance(obj, dict):
            if part not in obj:
                if i == len(parts) - 1 and i > 0 and isinstance(obj, dict):
                    return _DICT_DEFAULTS.get(parts[i - 1], 0.0)
                raise KeyError(f"calibrate.params.{full}: no setting {part!r} in the sim config")
            obj = obj[part]
        else:
            raise KeyError(f"calibrate.params.{full}: no setting {part!r} in the sim config")
    if isinstance(obj, bool) or not isinstance(obj, (int, float)):
        raise KeyError(f"calibrate.params.{full}: not a numeric setting ({obj!r})")
    return float(obj)


def nominal_value(node: dict, param: Param, full: dict | None = None) -> float:
    """The value the un-calibrated ``sim`` node has for ``param`` (a scene override first, for ``arena.*``; the
    config's defaults for settings the node leaves out).  ``full``: ``dataclasses.asdict(sim.config.load(node))``."""
    parts = param.path.split(".")
    if parts[0] == "arena":
        rest = ".".join(parts[1:])
        scene = (node.get("domain") or {}).get("scene") or {}
        if rest in scene:
            return float(scene[rest])
    if full is None:

        full = dataclasses.asdict(load(node))
    return _walk_get(full, parts, param.path)


def apply_params(node: dict, params: Sequence[Param], values: Sequence[float]) -> dict:
    """A deep copy of the ``sim`` node with ``values`` set: ``arena.X`` goes to ``domain.scene['X']``."""
    out = copy.deepcopy(node)
    for prm, v in zip(params, values):
        parts = prm.path.split(".")
        if parts[0] == "arena":
            scene = dict(out["domain"].get("scene") or {})
            scene[".".join(parts[1:])] = float(v)
            out["domain"]["scene"] = scene
            continue
        obj = out
        for part in parts[:-1]:
            if isinstance(obj, list):
                obj = obj[int(part)]
            else:
                if obj.get(part) is None:
                    obj[part] = {}
                obj = obj[part]
        leaf = parts[-1]
        old = obj[int(leaf)] if isinstance(obj, list) else obj.get(leaf)
        value = int(round(v)) if isinstance(old, int) and not isinstance(old, bool) else float(v)
        if isinstance(obj, list):
            obj[int(leaf)] = value
        else:
            obj[leaf] = value
    return out
