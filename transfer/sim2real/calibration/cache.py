"""Calibrations without test leakage, cached: a calibration on exactly the logs it is given, keyed by their content.

:func:`calibrated` calibrates on exactly the logs it is given and caches the result under ``cache_dir`` by the
sorted sha256 of those logs, the parameter ranges, budget, seed, objective, scene search and the nominal sim config
(file lock + atomic rename, as :mod:`transfer.sim2real.simcache`); :func:`calibrated_loo` is the leave-one-log-out form: the
domain for scoring log k is calibrated on the other logs, and log k is never opened.  :func:`read_logs` is the one
place the calibration reads real logs.  Nothing here reads ``conf/``: the parameter ranges, the scene search and
the objective's settings come from the caller (``transfer.config.calibration_defaults`` / ``objective_node`` resolve
them from ``conf/calibrate/``).

**Shipped calibrations.**  A calibration that took hours (the converged leave-one-log-out folds) is committed as its
``calib-<key>.json`` in a shipped folder (``conf/calibrations/``, ``transfer.calibration.shipped``).  On a cache miss,
:func:`calibrated` takes the shipped file of the same key -- the same logs' content, ranges, objective and search --
when it was made by the same calibration code (:func:`calibration_code`: the fingerprint of ``sim/``, ``gvf/``,
``irobot/`` and ``transfer/sim2real/`` recorded in the file, :func:`irobot.provenance.source_fingerprint`), copies
it into the cache and searches nothing.  Made by other code, the calibrated robot is scored again on the logs with
this code (one candidate: seconds, against the search's hour); it is taken if every log's score is the one the file
records (to 1e-6, relative: the search is deterministic, so code that changed nothing that matters reproduces it),
and set aside with a warning, the search running again, if not.  :func:`ship` writes one there.
"""
from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import logging
import os
from pathlib import Path
from typing import Sequence

import irobot.logs as tlogs
from irobot.provenance import code_version, source_fingerprint
from irobot.provenance import content_hash as file_sha256  # the sha256 of a file
from transfer.infra.locks import locked
from transfer.sim2real.calibration import objectives
from transfer.sim2real.calibration.domain_file import _plain
from transfer.sim2real.calibration.objectives import CalibrationObjective
from transfer.sim2real.calibration.params import Param, parse_params, split_params
from transfer.sim2real.calibration.plot import overlay_plot
from transfer.sim2real.calibration.scene import SceneSearch
from transfer.sim2real.calibration.search import calibrate, evaluate_on, robot_node
from transfer.sim2real.calibration.tracking import log_to_tracker

log = logging.getLogger(__name__)

__all__ = ["CAL_VERSION", "read_logs", "file_sha256", "calibration_key", "calibrated", "calibrated_loo",
           "checkpoint_path", "calibration_code", "CALIBRATION_CODE", "ship"]

# bump when the objective or the search changes meaning (invalidates cached calibrations).  2: the robot is fitted
# jointly and each log's scene profiled out per candidate; the budget counts robot candidates; the prediction objective
CAL_VERSION = 2

#: the folders whose code makes a calibration's result (the simulator, the learners the prediction objective trains,
#: the robot's models, the search and objectives); irobot/provenance.py only records where results came from
CALIBRATION_CODE = ("sim", "gvf", "irobot", "transfer/sim2real")
_PROVENANCE_ONLY = ("irobot/provenance.py",)


@functools.lru_cache(maxsize=4)
def calibration_code(root: str | None = None) -> str:
    """The fingerprint of the calibration code (:data:`CALIBRATION_CODE`) under ``root`` (default: this checkout)."""
    kw = {} if root is None else {"root": root}
    return source_fingerprint(CALIBRATION_CODE, exclude=_PROVENANCE_ONLY, **kw)


def _shipped(shipped_dir: Path | None, key: str, path: Path, reproduce) -> dict | None:
    """The shipped calibration ``key`` copied into the cache at ``path`` (and its document), if one was made by this
    calibration code or ``reproduce(doc)`` (its per-log scores again, with this code) gives what it records; None
    otherwise (none shipped, or it does not reproduce: a warning says so)."""
    if shipped_dir is None:
        return None
    src = Path(shipped_dir) / f"calib-{key}.json"
    if not src.is_file():
        return None
    doc = json.loads(src.read_text())
    made_by, now = (doc.get("code") or {}).get("fingerprint"), calibration_code()
    if made_by != now:
        want = doc["result"]["per_log_final"]
        got = reproduce(doc)
        bad = {n: (want[n], got.get(n)) for n in want
               if got.get(n) is None or not abs(got[n] - want[n]) <= 1e-6 * max(1.0, abs(want[n]))}
        if bad:
            log.warning("shipped calibration %s was made by calibration code %s, this is %s, and does not reproduce "
                        "with it (log: recorded, now: %s): searching again", src, made_by, now, bad)
            return None
        doc.setdefault("code", {})["reproduced_by"] = {"fingerprint": now, "version": code_version()}
        log.info("shipped calibration %s was made by calibration code %s; with this code (%s) it reproduces: taken",
                 src, made_by, now)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(doc, default=str))
    os.replace(tmp, path)
    log.info("calibration %s: the shipped one (%s)", key, src)
    return doc


def ship(cache_dir: Path | str, key: str, shipped_dir: Path | str, code_root: Path | str | None = None) -> Path:
    """Copy the cached calibration ``key`` into ``shipped_dir`` (``conf/calibrations/``) with the fingerprint of the
    code that made it: the one it recorded, or -- for a file cached before fingerprints were recorded -- that of the
    checkout at ``code_root`` (the worktree it ran from), which must then be given.  A recorded fingerprint that
    differs from ``code_root``'s is refused."""
    src = Path(cache_dir) / f"calib-{key}.json"
    if not src.is_file():
        raise FileNotFoundError(f"ship: no cached calibration {src}")
    doc = json.loads(src.read_text())
    code = dict(doc.get("code") or {})
    if code_root is not None:
        fp = calibration_code(str(code_root))
        if code.get("fingerprint") not in (None, fp):
            raise ValueError(f"ship: {src} records calibration code {code['fingerprint']}, {code_root} is {fp}")
        code["fingerprint"] = fp
    if not code.get("fingerprint"):
        raise ValueError(f"ship: {src} records no code fingerprint (cached before they were); give code_root, the "
                         "checkout that made it")
    doc["code"] = code
    out = Path(shipped_dir) / src.name
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(doc, indent=1, sort_keys=True) + "\n")
    return out


def read_logs(paths: Sequence[Path | str], mapping: dict | None = None, fmt: str | None = None,
              max_s: float | None = None) -> list[dict]:
    """Read exactly ``paths`` (``transfer.logs.load_log``, looked up at call time): a list of
    ``{"path", "name", "sha256", "table"}``, sorted by content hash (the calibration does not depend on the order
    the logs are given in).  ``max_s``: keep the first ``max_s`` seconds of each."""

    out = []
    for p in paths:
        p = Path(p)
        if not p.is_file():
            raise FileNotFoundError(f"real.path: no such log {p}")
        table, _report = tlogs.load_log(p, format=None if mapping else fmt, mapping=mapping)
        if max_s is not None:
            t = table["t"].to_numpy(dtype=float)
            table = table[t - t[0] <= float(max_s)].reset_index(drop=True)
        out.append({"path": p, "name": p.name, "sha256": file_sha256(p), "table": table})
    return sorted(out, key=lambda r: r["sha256"])


def calibration_key(log_hashes: Sequence[str], params: Sequence[Param], budget: int, seed: int, sim_node: dict,
                    objective: CalibrationObjective, extra: dict | None = None) -> str:
    """Hash of everything a calibration depends on: the sorted sha256 of the logs used, the ranges, budget, seed,
    objective (its name and settings) and the nominal sim config (without ``gui``, ``seed`` and ``duration_s``, which
    the calibration sets itself: the calibration seed and the logs' duration); ``extra``: the search's settings."""
    node = {k: v for k, v in sim_node.items() if k not in ("gui", "seed", "duration_s")}
    blob = {"version": CAL_VERSION, "logs": sorted(log_hashes), "params": [dataclasses.asdict(p) for p in params],
            "budget": int(budget), "seed": int(seed), "sim": node, "objective": dataclasses.asdict(objective),
            "objective_name": objective.name, "extra": extra or {}}
    return hashlib.sha256(json.dumps(blob, sort_keys=True, default=str).encode()).hexdigest()[:16]


def calibrated(sim_node: dict, real_paths: Sequence[Path | str], mapping: dict | None, budget: int, seed: int,
               cache_dir: Path | str, params: dict | Sequence[Param] | None = None,
               objective: CalibrationObjective | dict | None = None, n_jobs: int = -1, max_s: float | None = None,
               popsize: int | None = None, sigma0: float = 0.25, progress: bool = False, tracker=None,
               run_name: str | None = None, tags: dict | None = None,
               scene_search: SceneSearch | dict | None = None, engine=None,
               converge: dict | None = None, shipped_dir: Path | str | None = None) -> tuple[dict, str, bool]:
    """The ``sim`` node with the robot calibrated on exactly ``real_paths`` (nothing else is read):
    ``(node, key, cached)``.

    ``node`` is ``sim_node`` with the fitted robot values set (its seed, duration and everything not fitted
    unchanged); the per-log scenes are recorded in ``domain.scene_fit``, not applied (the fitted settings are not in
    ``domain.scene``), so the session variation composes with it.  The calibration is cached as
    ``<cache_dir>/calib-<key>.json`` (fitted values, the calibrated node, the result summary) under a file lock, so
    parallel jobs asking for the same calibration compute it once (:func:`calibration_key`: the logs' sorted sha256,
    ranges, budget, seed, objective, scene search, nominal sim config).  ``params`` (a ``calibrate.params`` node or
    parsed :class:`Param` s) and ``scene_search`` are required: ``transfer.config.calibration_defaults()`` gives
    ``conf/calibrate/lightbump.yaml``'s; ``objective``: an objective, or a complete ``calibrate.objective`` node
    (``name`` picks it, the rest are its settings: ``transfer.config.objective_node`` resolves one from
    ``conf/calibrate/objective/<name>.yaml``); None is ``statistics`` with its defaults; ``mapping``: the real logs' layout (a
    ``conf/real/*`` mapping dict, or None for built-in formats); ``tracker`` (a :class:`transfer.infra.tracking.Tracker`):
    when the calibration is computed, log it as a ``stage=calibrate`` run with the curve, the fitted parameters and
    the overlay figure.  ``engine`` (a ``calibrate.engine`` node or an
    :class:`transfer.sim2real.calibration.engine.Engine`; default local, ``n_jobs`` workers): where the candidates
    are evaluated; it does not change the result, so it is not in the key.  While it runs, the search checkpoints
    each generation to ``<cache_dir>/calib-<key>.ckpt.pkl`` (:func:`checkpoint_path`); a calibration killed before
    it finished resumes from there when asked for again, and the checkpoint is removed once the result is cached.
    ``shipped_dir``: where committed calibrations are looked up on a cache miss (module docstring)."""

    if params is None or scene_search is None:
        raise ValueError("calibrated: give the parameter ranges (params) and the scene search (scene_search): "
                         "transfer.config.calibration_defaults() has conf/calibrate/lightbump.yaml's")
    prm = parse_params(params) if isinstance(params, dict) else list(params)
    obj = objective if isinstance(objective, tuple(objectives.OBJECTIVES.values())) else objectives.from_node(
        dict(objective or {"name": objectives.DEFAULT}))
    search = scene_search if isinstance(scene_search, SceneSearch) else SceneSearch.from_node(scene_search)
    paths = [Path(p) for p in real_paths]
    hashes = [file_sha256(p) for p in paths]
    extra = {"max_s": max_s, "popsize": popsize, "sigma0": sigma0, "scene_search": dataclasses.asdict(search)}
    if converge is not None:  # only then: the keys of calibrations without a convergence test stay as they were
        extra["converge"] = dict(converge)
    key = calibration_key(hashes, prm, budget, seed, sim_node, obj, extra)
    path = Path(cache_dir) / f"calib-{key}.json"
    robot, scene = split_params(prm)
    def node_of(doc: dict) -> dict:  # sim_node with a cached calibration's robot
        return robot_node(sim_node, robot, [doc["fitted"][p.path] for p in robot], scene, doc["scene_fit"])

    def reproduce(doc: dict) -> dict:  # a shipped calibration's score on each log, with this code
        st = doc["result"]["settings"]
        res = evaluate_on(node_of(doc), read_logs(paths, mapping=mapping, max_s=max_s), obj, sim_seed=st["sim_seed"],
                          max_lag=st.get("max_lag_steps"), scene_params=scene, scene_search=search)
        return {n: float(r["total"]) for n, r in res.items()}

    with locked(path):
        if path.exists() or _shipped(shipped_dir, key, path, reproduce) is not None:
            return node_of(json.loads(path.read_text())), key, True
        logs = read_logs(paths, mapping=mapping, max_s=max_s)
        ckpt = checkpoint_path(cache_dir, key)
        result = calibrate(sim_node, logs, prm, obj, budget, seed, n_jobs=n_jobs, popsize=popsize, sigma0=sigma0,
                           progress=progress, scene_search=search, engine=engine, checkpoint=ckpt,
                           converge=converge)
        if tracker is not None:
            t = {"stage": "calibrate", "calibration_key": key, "real_log": ",".join(n for n, _ in result.logs),
                 "objective": obj.name}
            t.update(tags or {})
            plot = overlay_plot(result, logs, sim_node, obj, Path(cache_dir) / f"calib-{key}-overlay.png")
            with tracker.run(run_name or f"calibrate-{key}", t) as run:
                log_to_tracker(run, result, plot=plot)
        tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
        tmp.write_text(json.dumps(_plain({"key": key, "fitted": result.best,
                                          "scene_fit": result.node["domain"].get("scene_fit", {}) if scene else {},
                                          "node": result.node, "result": result.summary(),
                                          "code": {"version": code_version(), "fingerprint": calibration_code()}}),
                                   default=str))
        os.replace(tmp, path)
        ckpt.unlink(missing_ok=True)  # the cached result supersedes it
        log.info("calibrated on %s (%s): %.4f -> %.4f in %d simulations -> %s", [n for n, _ in result.logs], obj.name,
                 result.initial, result.final, result.simulations, path)
        return result.node, key, False


def checkpoint_path(cache_dir: Path | str, key: str) -> Path:
    """Where the search of the calibration ``key`` checkpoints each generation (:mod:`.checkpoint`):
    ``<cache_dir>/calib-<key>.ckpt.pkl``, beside its cached result ``calib-<key>.json``."""
    return Path(cache_dir) / f"calib-{key}.ckpt.pkl"


def calibrated_loo(sim_node: dict, real_paths: Sequence[Path | str], held_out: Path | str, **kwargs):
    """Leave-one-log-out: :func:`calibrated` on every path of ``real_paths`` except ``held_out`` (compared as
    resolved paths); the held-out log is never opened.  Returns ``(node, key, cached)``."""
    ho = Path(held_out).resolve()
    rest = [Path(p) for p in real_paths if Path(p).resolve() != ho]
    if len(rest) == len(list(real_paths)):
        raise ValueError(f"calibrated_loo: the held-out log {held_out} is not among real_paths")
    if not rest:
        raise ValueError("calibrated_loo: no logs left to calibrate on")
    return calibrated(sim_node, rest, **kwargs)
