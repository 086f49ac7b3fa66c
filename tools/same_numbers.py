#!/usr/bin/env python3
"""Same seed, same numbers: a behaviour snapshot of the gvf-transfer code, to compare before and after a refactor.

    python same_numbers.py snapshot --code ROOT --out FILE.json [--work DIR] [--python PY] [--keep]
                                    [--module OLD=NEW ...]
    python same_numbers.py compare A.json B.json

``snapshot`` runs a fixed list of jobs (JOBS below) of the code at ROOT, one after another, through its command line
(``python -m transfer.app ...``) with ``PYTHONPATH=ROOT`` and the working directory set to a fresh, empty scratch
folder (``--work``, default a new folder under /tmp), and PYTHONHASHSEED=0 (_env() says why).  Everything the code writes relative to the working directory
lands there: ``runs/`` (``paths.root`` defaults to the relative ``runs``), the MLflow store
``sqlite:///runs/mlflow.db`` with its artifacts ``runs/mlartifacts`` (and ``mlruns/`` for the reports experiment),
the simulation/adviser cache ``runs/cache/``, Hydra's run folders (fixed here per job with ``hydra.run.dir``) and
the reports ``runs/reports/``.  Nothing is shared between two snapshots.  Then it reads that MLflow store back with
the MLflow Python API (every experiment, every run, the full history of every metric: ``MlflowClient.search_runs``,
``MlflowClient.get_metric_history``) and every JSON file the jobs wrote in their run folders and reports, and writes
one JSON file:

    {"meta": {...not compared...},
     "excluded": {metric name: reason},          # the wall-clock metrics left out (printed by compare)
     "runs": {identity: {"identity": {...}, "params": {...}, "tags": {...}, "metrics": {name: [[step, repr], ...]}}},
     "files": {job/relative/path.json: {leaf path: repr}},
     "registry": {registered model: number of versions}}

A run's identity is made of stable things only: its MLflow experiment's name, its run name and the tags in
IDENTITY_TAGS, with hexadecimal keys (cache keys that hash the code version, run ids, commits) and timestamps
replaced by placeholders (normalise()).  Runs that still tie (e.g. the 21 adviser runs of the bank) are numbered
#0, #1, ... in the order of their parameters, then their start time (jobs run serially, so that order is fixed).

``compare`` prints every difference (runs or metrics missing on one side, params, tags, every (step, value) pair
that differs, to the last digit: values are compared as ``repr(float)``) and exits 1 if there is any, else prints
one line "N runs, M metric values: identical" and exits 0.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

# --------------------------------------------------------------------------------------------------------------------
# What runs.  The same list, with the same overrides, before and after: change it only together with a new BEFORE.

#: the real Roomba log of the lightbump jobs: ../shared beside the checkout, or after `make real-data`
REAL_LOG = next((str(p) for p in (Path(__file__).resolve().parents[2] / "shared" / "real" / "clemson-roomba-lightbump" / "LightBump_R3_wall_1.txt",
                                   Path(__file__).resolve().parents[1] / "runs" / "data" / "clemson-roomba" / "LightBump_R3_wall_1.txt")
                 if p.is_file()), "LightBump_R3_wall_1.txt")
LIGHTBUMP_SWEEP = "same_numbers-lightbump"


def _app(*overrides: str) -> list[str]:
    return ["-m", "transfer.app", *overrides, "progress=false"]


#: (label, python arguments).  Each job also gets hydra.run.dir=runs/hydra/<label> (a stable run folder).
JOBS: list[tuple[str, list[str]]] = [
    # a. the smoke experiment (conf/experiment/smoke.yaml): 2-minute simulation, an adviser, arms none and frozen on
    #    the first 2 minutes of the shipped log (real_logs/..., relative to the working directory: real_logs/ of the
    #    code under test is linked into the scratch folder), and the report.  transfer.sweep is fixed (else it is
    #    named after the clock).
    ("smoke", _app("experiment=smoke", "seed=0", "transfer.sweep=same_numbers-smoke")),
    # b. lightbump_transfer on one real Roomba log, one job per arm, seed 0 (real.path as in the Makefile's
    #    `sensitivity` target).  The bank's 21 advisers are trained by the bank job and reused from the cache by safe.
    *[(f"lightbump-{arm}", _app("experiment=lightbump_transfer", f"adviser={arm}", "seed=0", f"real.path={REAL_LOG}",
                                f"transfer.sweep={LIGHTBUMP_SWEEP}"))
      for arm in ("none", "warm_start", "bank", "safe")],
    # ... and the paired comparison report of those four jobs (its run in lightbump_transfer/reports, report.json).
    ("lightbump-report", ["-m", "transfer.report", LIGHTBUMP_SWEEP]),
    # c. one reflex_control episode (conf/experiment/reflex_control.yaml), shortened: the adviser's simulated session
    #    10 minutes instead of 20, the episode 5 minutes instead of 10 (counterfactuals on, as configured).
    ("reflex-prior-bump", _app("experiment=reflex_control", "adviser=prior", "reflex=bump", "seed=0",
                               "transfer.sim_duration_s=600", "control.duration_s=300",
                               "transfer.sweep=same_numbers-reflex")),
]

# --------------------------------------------------------------------------------------------------------------------
# What is left out of the comparison, and why.  Keep these lists explicit and small.

#: Metrics that measure the machine, not the code's numbers: wall-clock durations and throughputs.  Matched by exact
#: name (an MLflow metric key, or the last key of a JSON leaf).  Anything else with "time", "_s" or "seconds" in its
#: name is simulated or data time (sim/duration_s, transfer/time_to_threshold_s, control/first_prevented_s ...) and
#: IS compared.
EXCLUDED_METRICS: dict[str, str] = {
    "perf/steps_per_s": "learning throughput: (steps - 1) / wall-clock seconds of Topology.run "
                        "(transfer/experiments/common.py, Learned.metrics; time.perf_counter)",
    "perf/wall_s": "wall-clock seconds of the control episode (transfer/control/episode.py, run_episode)",
    "perf/sim_s": "wall-clock seconds spent in the simulator's steps during the episode (same place)",
    "perf/learn_s": "wall-clock seconds spent learning during the episode (transfer/control/loop.py)",
    "perf/decide_s": "wall-clock seconds spent in reflex/behaviour decisions during the episode (same place)",
    "perf/counterfactual_s": "wall-clock seconds of the counterfactual roll-outs during the episode (episode.py)",
    "perf/max_step_ms": "the longest wall-clock step of the control loop, in ms (loop.py, max_step_s)",
    "perf/packets_per_s": "episode throughput: packets / wall-clock seconds (episode.py)",
}

#: Tags that are part of a run's identity (when present).  Not: sweep (fixed by JOBS anyway; compared as a tag value).
IDENTITY_TAGS = ("stage", "setting", "arm", "seed", "real_log", "log_role", "selection_for", "sim_domain",
                 "experiment", "family", "reflex", "reflex_source", "robot_domain", "report_for", "member")

#: Tags never compared: MLflow's bookkeeping, where and when it ran, what code it ran (the commit, the code version
#: and the keys that hash it: the cache keys sim_key/adviser_key change with any edit of transfer/ or sim/ by design,
#: transfer/simcache.py, transfer/sim2real/training.py), run ids and paths.
VOLATILE_TAGS = {"git_commit", "code_version", "resume_key", "sim_key", "adviser_key", "path", "run_uri", "model_uri",
                 "mlflow.runName", "mlflow.user", "mlflow.source.name", "mlflow.source.type", "mlflow.source.git.commit",
                 "mlflow.log-model.history", "mlflow.parentRunId", "mlflow.rootRunId", "mlflow.loggedArtifacts",
                 "mlflow.source.git.repoURL", "mlflow.source.git.branch", "report_revision"}
VOLATILE_TAG_PREFIXES = ("sweep/",)  # the sweep membership tag repeats the sweep's name in its key

#: Tags compared as they are, without normalise(): hashes of the resolved config (without paths, tracking, hydra and
#: the sweep's name) and of the input files' content (transfer/resume.py), which do not depend on the code version.
RAW_TAGS = {"config_hash", "inputs_hash"}

#: Params not compared: paths (of the scratch folder or the code), the tracking store, Hydra's own settings.
DROP_PARAM_PREFIXES = ("paths.", "tracking.", "hydra.")
DROP_PARAMS = {"real.path"}

#: JSON leaves not compared: ids, where it ran, what code it ran (summary.json, report.json).
VOLATILE_JSON_KEYS = {"mlflow_run_id", "tracking_uri", "git_commit", "code_version", "_summary_path"}

# --------------------------------------------------------------------------------------------------------------------

# A hex run of exactly that length, not part of a longer word or of a number's digits ("0.39366568835309146").
_HEX = r"(?<![0-9A-Za-z.]){}(?![0-9A-Za-z])"
_PATTERNS = [
    (re.compile(_HEX.format(r"[0-9a-f]{12}(?:-dirty)?\+[0-9a-f]{12}")), "<code_version>"),
    (re.compile(_HEX.format(r"[0-9a-f]{40}")), "<commit>"),
    (re.compile(_HEX.format(r"[0-9a-f]{32}")), "<run_id>"),
    (re.compile(_HEX.format(r"[0-9a-f]{16,20}")), "<key>"),
    (re.compile(r"\d{4}-\d{2}-\d{2}[T_ ]\d{2}[-:]\d{2}[-:]\d{2}(?:\.\d+)?(?:Z|[+-]\d{2}:?\d{2})?"), "<time>"),
    (re.compile(r"\b\d{8}-\d{6}\b"), "<time>"),
]


def normalise(s: str, roots: dict[str, str]) -> str:
    """``s`` with the scratch folder and the code root replaced by placeholders, then hex ids/keys and timestamps."""
    for path, name in sorted(roots.items(), key=lambda kv: -len(kv[0])):
        if path:
            s = s.replace(path, name)
    for pat, rep in _PATTERNS:
        s = pat.sub(rep, s)
    return s


def num(v) -> str:
    """A number at full precision: ``repr`` of the float (ints and bools as they are)."""
    if isinstance(v, bool) or v is None:
        return repr(v)
    if isinstance(v, int):
        return f"int:{v}"
    if isinstance(v, float):
        return repr(v)
    return repr(v)


# --------------------------------------------------------------------------------------------------------------------
# snapshot

HASH_SEED = "0"


def _pythonpath(code: Path) -> Path:
    """ROOT itself, or ROOT/src for a src layout (transfer/ not at the top)."""
    if not (code / "transfer").is_dir() and (code / "src" / "transfer").is_dir():
        return code / "src"
    return code


def _env(pypath: Path) -> dict:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("MLFLOW_", "HYDRA_"))}
    env["PYTHONPATH"] = str(pypath)
    env["PYTHONUNBUFFERED"] = "1"
    # A fixed string-hash seed.  Without it the reports' numbers differ in the last digit from one process to the
    # next: transfer/report.py (with_scores -> _mean_of) averages a run's per-GVF metrics over the columns of
    # mlflow.search_runs(output_format="pandas"), whose metric columns come out in the iteration order of a Python
    # set of the metric names (mlflow/tracking/fluent.py, "metric_keys = set(metrics.keys())"), i.e. in an order
    # set by PYTHONHASHSEED, and a float sum depends on its order (e.g. the smoke report's
    # transfer/asymptotic/frozen was 0.11627568959359152 in one snapshot and 0.11627568959359141 in the next).
    # Two snapshots with random hash seeds differed in those report numbers only (8 values); everything the jobs
    # compute themselves was identical.  The seed is the same before and after, so it hides nothing a refactor
    # could change: the strings hashed (metric names) are the same.
    env["PYTHONHASHSEED"] = HASH_SEED
    return env


def _check_import(python: str, pypath: Path, work: Path) -> dict:
    """The packages the jobs import come from the code under test, not from an installed copy."""
    probe = ("import importlib.util, json; "
             "print(json.dumps({m: getattr(importlib.util.find_spec(m), 'origin', None) for m in ('transfer', 'sim')}))")
    res = subprocess.run([python, "-c", probe], cwd=work, env=_env(pypath), capture_output=True, text=True)
    if res.returncode != 0:
        sys.exit(f"snapshot: cannot look up the packages with PYTHONPATH={pypath}:\n{res.stderr}")
    files = json.loads(res.stdout.strip().splitlines()[-1])
    if not files.get("transfer"):
        sys.exit(f"snapshot: no package 'transfer' under {pypath}")
    for name, f in files.items():  # sim/ may have moved into another package; what is found must be the code's
        if f and not Path(f).resolve().is_relative_to(pypath.resolve()):
            sys.exit(f"snapshot: {name} is imported from {f}, not from the code under {pypath}")
    return files


def _run_jobs(python: str, code: Path, work: Path, only: set | None = None,
              modules: dict | None = None) -> list[dict]:
    modules = modules or {}
    pypath = _pythonpath(code)
    logs = work / "logs"
    logs.mkdir()
    done = []
    for label, args in JOBS:
        if only and label not in only:
            continue
        args = [modules.get(a, a) if i and args[i - 1] == "-m" else a for i, a in enumerate(args)]
        cmd = [python, *args]
        if "transfer.app" in args:
            cmd.append(f"hydra.run.dir=runs/hydra/{label}")
        t0 = time.time()
        print(f"[{time.strftime('%H:%M:%S')}] {label}: {' '.join(args)}", flush=True)
        with open(logs / f"{label}.log", "w") as fh:
            rc = subprocess.run(cmd, cwd=work, env=_env(pypath), stdout=fh, stderr=subprocess.STDOUT).returncode
        dt = time.time() - t0
        print(f"[{time.strftime('%H:%M:%S')}] {label}: exit {rc} after {dt:.0f} s", flush=True)
        if rc != 0:
            tail = (logs / f"{label}.log").read_text(errors="replace").splitlines()[-40:]
            sys.exit(f"snapshot: job {label} failed (exit {rc}); the end of {logs / (label + '.log')}:\n" + "\n".join(tail))
        done.append({"label": label, "command": cmd[1:], "seconds": round(dt, 1)})
    return done


def _read_mlflow(work: Path, roots: dict) -> tuple[dict, dict, dict, dict]:
    import logging

    logging.getLogger("alembic").setLevel(logging.WARNING)
    logging.getLogger("mlflow").setLevel(logging.WARNING)
    from mlflow import MlflowClient
    from mlflow.entities import ViewType

    client = MlflowClient(tracking_uri=f"sqlite:///{work}/runs/mlflow.db")
    excluded_seen: dict[str, int] = {}
    dropped_params: set[str] = set()
    experiments, token = [], None
    while True:
        page = client.search_experiments(view_type=ViewType.ALL, max_results=1000, page_token=token)
        experiments += list(page)
        token = page.token
        if not token:
            break
    raw = []
    for exp in experiments:
        token = None
        while True:
            page = client.search_runs([exp.experiment_id], run_view_type=ViewType.ALL, max_results=1000,
                                      page_token=token)
            for r in page:
                raw.append((exp.name, r))
            token = page.token
            if not token:
                break
    runs_by_base: dict[str, list] = {}
    for exp_name, r in raw:
        tags = r.data.tags
        ident = {"experiment": exp_name, "run_name": normalise(r.info.run_name or "", roots),
                 **{f"tag.{k}": normalise(tags[k], roots) for k in IDENTITY_TAGS if k in tags}}
        params = {}
        for k, v in sorted(r.data.params.items()):
            if k in DROP_PARAMS or k.startswith(DROP_PARAM_PREFIXES) or any(p and p in v for p in roots):
                dropped_params.add(k)
                continue
            params[k] = v
        other_tags = {k: v if k in RAW_TAGS else normalise(v, roots) for k, v in sorted(tags.items())
                      if k not in IDENTITY_TAGS and k not in VOLATILE_TAGS and not k.startswith(VOLATILE_TAG_PREFIXES)
                      and not (k.startswith("mlflow.") and k != "mlflow.note.content")}
        metrics = {}
        for key in sorted(r.data.metrics):
            if key in EXCLUDED_METRICS:
                excluded_seen[key] = excluded_seen.get(key, 0) + 1
                continue
            hist = client.get_metric_history(r.info.run_id, key)
            # (step, value) pairs, ordered by step then value, identical pairs once: the store's primary key
            # includes the timestamp, so a value logged twice at one step is one row or two depending on whether
            # the two calls fell in the same millisecond.
            pairs = sorted({(m.step, num(m.value)) for m in hist}, key=lambda p: (p[0], p[1]))
            metrics[key] = [list(p) for p in pairs]
        base = " | ".join([ident["experiment"], ident["run_name"]] +
                          [f"{k[4:]}={v}" for k, v in ident.items() if k.startswith("tag.")])
        entry = {"identity": ident, "status": r.info.status, "params": params, "tags": other_tags,
                 "metrics": metrics}
        runs_by_base.setdefault(base, []).append((json.dumps(params, sort_keys=True), r.info.start_time or 0,
                                                  entry))
    runs = {}
    for base, group in sorted(runs_by_base.items()):
        group.sort(key=lambda g: (g[0], g[1]))
        for i, (_, _, entry) in enumerate(group):
            runs[base if len(group) == 1 else f"{base} #{i}"] = entry
    registry = {m.name: len(client.search_model_versions(f"name='{m.name}'"))
                for m in client.search_registered_models(max_results=1000)}
    return runs, registry, excluded_seen, sorted(dropped_params)


def _flatten(obj, path: list, out: dict, roots: dict, excluded_seen: dict) -> None:
    if isinstance(obj, dict):
        for k, v in obj.items():
            ks = str(k)
            if ks in VOLATILE_JSON_KEYS:
                continue
            if ks in EXCLUDED_METRICS:
                excluded_seen[ks] = excluded_seen.get(ks, 0) + 1
                continue
            _flatten(v, path + [normalise(ks, roots)], out, roots, excluded_seen)
    elif isinstance(obj, list):
        if not obj:
            out[" :: ".join(path)] = "[]"
        for i, v in enumerate(obj):
            _flatten(v, path + [str(i)], out, roots, excluded_seen)
    elif isinstance(obj, str):
        out[" :: ".join(path)] = "str:" + normalise(obj, roots)
    else:
        out[" :: ".join(path)] = num(obj)


def _read_json_files(work: Path, roots: dict) -> tuple[dict, dict]:
    """Every JSON file in the jobs' run folders (runs/hydra/<label>/) and the reports (runs/reports/).  Not the copies
    MLflow keeps as artifacts (runs/mlartifacts, mlruns: the same files) nor the adviser model files in runs/cache/
    (their numbers reach the real runs' metrics)."""
    files, excluded_seen = {}, {}
    for top in ("runs/hydra", "runs/reports"):
        for p in sorted((work / top).rglob("*.json")):
            rel = normalise(str(p.relative_to(work / "runs")), roots)
            flat: dict = {}
            _flatten(json.loads(p.read_text()), [], flat, roots, excluded_seen)
            if rel in files:
                sys.exit(f"snapshot: two JSON files normalise to the same name {rel}")
            files[rel] = flat
    return files, excluded_seen


def snapshot(args) -> None:
    code = Path(args.code).resolve()
    if not (code / "conf" / "config.yaml").is_file():
        sys.exit(f"snapshot: {code} is not a gvf-transfer checkout (no conf/config.yaml)")
    python = args.python or sys.executable
    t0 = time.time()
    if args.reread:  # debugging: read the outputs of an earlier snapshot's scratch folder again, run nothing
        work, imported, jobs, modules = Path(args.reread).resolve(), {}, [], {}
    else:
        work = Path(args.work).resolve() if args.work else Path(tempfile.mkdtemp(prefix="same_numbers-"))
        work.mkdir(parents=True, exist_ok=True)
        if any(work.iterdir()):
            sys.exit(f"snapshot: the working folder {work} is not empty")
        # the shipped surrogate log of experiment=smoke is named relative to the working directory
        (work / "real_logs").symlink_to(code / "real_logs", target_is_directory=True)
        print(f"snapshot of {code} in {work} with {python}", flush=True)
        imported = _check_import(python, _pythonpath(code), work)
        print(f"imports: {imported}", flush=True)
        modules = dict(m.split("=", 1) for m in args.module)
        jobs = _run_jobs(python, code, work, set(args.only.split(",")) if args.only else None, modules)
    t_jobs = time.time() - t0
    roots = {str(work): "<scratch>", str(code): "<code>"}
    runs, registry, excl_ml, dropped = _read_mlflow(work, roots)
    files, excl_json = _read_json_files(work, roots)
    commit = subprocess.run(["git", "-C", str(code), "rev-parse", "HEAD"], capture_output=True, text=True).stdout.strip()
    doc = {
        "meta": {"code": str(code), "commit": commit, "work": str(work), "python": python, "imported": imported, "modules": modules, "PYTHONHASHSEED": HASH_SEED,
                 "jobs": jobs, "jobs_seconds": round(t_jobs, 1), "total_seconds": round(time.time() - t0, 1),
                 "dropped_params": dropped, "created": time.strftime("%Y-%m-%d %H:%M:%S")},
        "excluded": {k: {"reason": EXCLUDED_METRICS[k], "mlflow_runs": excl_ml.get(k, 0),
                         "json_leaves": excl_json.get(k, 0)} for k in sorted(set(excl_ml) | set(excl_json))},
        "runs": runs,
        "files": files,
        "registry": registry,
    }
    Path(args.out).write_text(json.dumps(doc, indent=1, sort_keys=False) + "\n")
    n_values = sum(len(p) for r in runs.values() for p in r["metrics"].values())
    print(f"wrote {args.out}: {len(runs)} runs, {n_values} metric values, {len(files)} JSON files "
          f"({sum(len(f) for f in files.values())} leaves); jobs {t_jobs:.0f} s; scratch {work}", flush=True)
    if not args.keep and not args.reread:
        shutil.rmtree(work, ignore_errors=True)


# --------------------------------------------------------------------------------------------------------------------
# compare

def _diff_dict(label: str, a: dict, b: dict, out: list) -> None:
    for k in sorted(set(a) | set(b)):
        if k not in b:
            out.append(f"{label}: {k!r} only in A ({a[k]!r})")
        elif k not in a:
            out.append(f"{label}: {k!r} only in B ({b[k]!r})")
        elif a[k] != b[k]:
            out.append(f"{label}: {k!r}: A {a[k]!r} != B {b[k]!r}")


def _diff_metric(label: str, a: list, b: list, out: list) -> None:
    da, db = {}, {}
    for s, v in a:
        da.setdefault(s, []).append(v)
    for s, v in b:
        db.setdefault(s, []).append(v)
    for s in sorted(set(da) | set(db)):
        va, vb = da.get(s), db.get(s)
        if va != vb:
            out.append(f"{label} step {s}: A {va} != B {vb}" if va and vb else
                       f"{label} step {s}: only in {'A' if va else 'B'} ({va or vb})")


def compare(args) -> int:
    A = json.loads(Path(args.a).read_text())
    B = json.loads(Path(args.b).read_text())
    out: list[str] = []
    print(f"A: {args.a}  ({A['meta'].get('code')} @ {A['meta'].get('commit', '')[:12]}, {A['meta'].get('created')})")
    print(f"B: {args.b}  ({B['meta'].get('code')} @ {B['meta'].get('commit', '')[:12]}, {B['meta'].get('created')})")
    print("left out of the comparison (wall-clock measurements, not the code's numbers):")
    for k in sorted(set(A["excluded"]) | set(B["excluded"])):
        e = A["excluded"].get(k) or B["excluded"].get(k)
        print(f"  {k}: {e['reason']}")
        ca = (A["excluded"].get(k, {}).get("mlflow_runs", 0), A["excluded"].get(k, {}).get("json_leaves", 0))
        cb = (B["excluded"].get(k, {}).get("mlflow_runs", 0), B["excluded"].get(k, {}).get("json_leaves", 0))
        print(f"      seen in A: {ca[0]} runs, {ca[1]} JSON leaves; in B: {cb[0]} runs, {cb[1]} JSON leaves")
        if ca != cb:  # present on one side only: a metric went missing (or appeared), which is a difference
            out.append(f"excluded metric {k}: logged by {ca[0]} runs / {ca[1]} JSON leaves in A, "
                       f"{cb[0]} / {cb[1]} in B")
    ra, rb = A["runs"], B["runs"]
    n_values = 0
    for key in sorted(set(ra) | set(rb)):
        if key not in rb:
            out.append(f"run only in A: {key} ({len(ra[key]['metrics'])} metrics)")
            continue
        if key not in ra:
            out.append(f"run only in B: {key} ({len(rb[key]['metrics'])} metrics)")
            continue
        a, b = ra[key], rb[key]
        if a["status"] != b["status"]:
            out.append(f"[{key}] status: A {a['status']} != B {b['status']}")
        _diff_dict(f"[{key}] param", a["params"], b["params"], out)
        _diff_dict(f"[{key}] tag", a["tags"], b["tags"], out)
        for m in sorted(set(a["metrics"]) | set(b["metrics"])):
            if m not in b["metrics"]:
                out.append(f"[{key}] metric {m} only in A ({len(a['metrics'][m])} values)")
            elif m not in a["metrics"]:
                out.append(f"[{key}] metric {m} only in B ({len(b['metrics'][m])} values)")
            else:
                n_values += len(a["metrics"][m])
                _diff_metric(f"[{key}] metric {m}", a["metrics"][m], b["metrics"][m], out)
    fa, fb = A["files"], B["files"]
    n_leaves = 0
    for f in sorted(set(fa) | set(fb)):
        if f not in fb:
            out.append(f"file only in A: {f}")
        elif f not in fa:
            out.append(f"file only in B: {f}")
        else:
            n_leaves += len(fa[f])
            _diff_dict(f"[file {f}]", fa[f], fb[f], out)
    _diff_dict("registered model versions", A.get("registry", {}), B.get("registry", {}), out)
    for line in out:
        print(line)
    what = (f"{len(set(ra) | set(rb))} runs, {n_values} metric values, "
            f"{len(set(fa) | set(fb))} JSON files ({n_leaves} leaves)")
    if out:
        print(f"{what}: {len(out)} differences")
        return 1
    print(f"{what}: identical")
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    s = sub.add_parser("snapshot", help="run the jobs of the code at --code and write the numbers to --out")
    s.add_argument("--code", required=True, help="the checkout to run (its root: conf/, transfer/, sim/)")
    s.add_argument("--out", required=True, help="the snapshot JSON to write")
    s.add_argument("--work", help="an empty or new scratch folder (default: a new one under /tmp)")
    s.add_argument("--python", help="the interpreter for the jobs (default: this one)")
    s.add_argument("--keep", action="store_true", help="keep the scratch folder (default: removed at the end)")
    s.add_argument("--module", action="append", default=[], metavar="OLD=NEW",
                   help="run `python -m NEW` where JOBS says `python -m OLD` (a command-line module that moved, e.g. "
                        "transfer.report=transfer.reports.report); the overrides stay the same")
    s.add_argument("--reread", help=argparse.SUPPRESS)  # debugging: a kept scratch folder to read again
    s.add_argument("--only", help=argparse.SUPPRESS)  # debugging: some of the JOBS labels, comma-separated
    c = sub.add_parser("compare", help="print every difference between two snapshots; exit 1 if any")
    c.add_argument("a")
    c.add_argument("b")
    args = ap.parse_args(argv)
    if args.cmd == "snapshot":
        snapshot(args)
        return 0
    return compare(args)


if __name__ == "__main__":
    sys.exit(main())
