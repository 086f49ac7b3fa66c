"""The MLflow store of a small transfer sweep, read the way the UI reads it (MlflowClient): which runs each experiment's
default view lists, their names, tags and params, the saved view and the description, one report run however often
the sweep is reported, and what the console says."""
import json
import os
import shutil
import subprocess
import sys

import pytest
import yaml
from conftest import ROOT
from mlflow.tracking import MlflowClient

from transfer.experiments.common import _stem_prefix, run_params
from transfer.infra import dashboard
from transfer.infra.tracking import KIND_TAG, MODEL_TRAINING, NOTE_TAG, Tracker, flatten
from transfer.sim2real.arms import get_arm

SWEEP = "dash"
GVFS = ["cliff_right_signal_4", "cliff_right_signal_30", "cliff_right_4", "cliff_right_30", "wall_signal_4",
        "wall_signal_30"]


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    """``make run`` in small: a sweep over none and frozen (10 s of simulation, 10 s of the shipped log) through the
    command line, then its report twice (the second as a re-report)."""
    from transfer.report import main as report_main

    root = tmp_path_factory.mktemp("dash")
    Tracker(f"sqlite:///{root}/template.db", "warm-up")  # a migrated store, copied: the sweep's jobs skip migrating
    shutil.copy(root / "template.db", root / "mlflow.db")
    cmd = [sys.executable, "-m", "transfer.app", "-m", "experiment=create_transfer", "adviser=none,frozen", "seed=0",
           f"transfer.sweep={SWEEP}", "progress=false", f"paths.root={root}", "transfer.sim_duration_s=10",
           "transfer.real_max_s=10", "adviser.register=false", "plot.enabled=false"]
    p = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=400,
                       env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert p.returncode == 0, p.stderr[-3000:]
    uri = f"sqlite:///{root}/mlflow.db"
    printed = []
    for _ in range(2):
        import contextlib
        import io

        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            assert report_main([SWEEP, "--tracking-uri", uri, "--out", str(root / "reports")]) == 0
        printed.append(out.getvalue())
    c = MlflowClient(uri)
    exps = {e.name: e for e in c.search_experiments()}
    return {"root": root, "uri": uri, "client": c, "exps": exps, "app": p, "printed": printed}


def _runs(sweep, name, flt=""):
    return sweep["client"].search_runs([sweep["exps"][name].experiment_id], flt)


def test_the_default_view_lists_only_the_comparable_runs_with_short_names(sweep):
    assert {"create_transfer", "create_transfer/stages", "create_transfer/reports"} <= set(sweep["exps"])
    main = _runs(sweep, "create_transfer")  # what the runs table of the experiment shows, unfiltered
    assert sorted(r.info.run_name for r in main) == ["frozen·s0", "none·s0"]
    for r in main:
        t = r.data.tags
        assert t["stage"] == "real" and t["selection_for"] == "" and t["sweep"] == SWEEP and t[f"sweep/{SWEEP}"] == "1"
        assert r.info.run_name == f"{t['arm']}·s{t['seed']}" and r.info.status == "FINISHED"
        # one number per run to compare by: the mean over the GVFs, as the report's AUC (written here as a sum)
        auc = [r.data.metrics[f"auc_nrmse/{g}"] for g in GVFS]
        assert r.data.metrics["auc_nrmse_mean"] == pytest.approx(sum(auc) / len(auc), rel=1e-12)
        nrmse = [r.data.metrics[f"nrmse/{g}"] for g in GVFS]
        assert r.data.metrics["nrmse_mean"] == pytest.approx(sum(nrmse) / len(nrmse), rel=1e-12)
    stages = _runs(sweep, "create_transfer/stages")
    assert sorted(r.data.tags["stage"] for r in stages) == ["adviser", "simulate"]  # the frozen job's
    assert all(r.data.tags["arm"] == "frozen" and r.data.tags["sweep"] == SWEEP for r in stages)
    frozen = next(r for r in main if r.data.tags["arm"] == "frozen")
    adviser = next(r for r in stages if r.data.tags["stage"] == "adviser")
    assert frozen.data.tags["advisers"] == adviser.data.tags["adviser_key"]  # the link from a run to its adviser
    for e in ("create_transfer", "create_transfer/stages", "create_transfer/reports"):
        assert sweep["exps"][e].tags[KIND_TAG] == MODEL_TRAINING and sweep["exps"][e].tags[NOTE_TAG]


def _expected_params(config: dict, arm: str) -> set:
    """The params a run should carry, from its resolved config.yaml, by hand: the sections that describe what was
    run, for the baseline without anything about advisers or the simulator."""
    sections = ["experiment", "learner", "features", "evaluation", "real", "seed", "transfer", "adviser"]
    if arm != "none":
        sections += ["sim"]
    keep = {}
    for s in sections:
        keep[s] = config[s]
    keep["learner"] = {k: v for k, v in config["learner"].items() if k not in ("meta_rate", "tau", "beta")}
    keep["transfer"] = {k: v for k, v in config["transfer"].items() if k != "arms"}
    if arm == "none":
        keep["adviser"] = {"arm": "none"}
        for k in ("sim_duration_s", "sim_sessions", "session_variation", "calibration"):
            del keep["transfer"][k]
    else:
        keep["transfer"]["calibration"] = {"mode": "none"}
        keep["adviser"] = {k: v for k, v in config["adviser"].items() if k not in ("bank", "ensemble_size", "uri")}
        keep["adviser"]["learner"] = {k: v for k, v in config["adviser"]["learner"].items()
                                      if k not in ("meta_rate", "tau", "beta")}
    return set(flatten(keep))


def test_a_run_logs_only_the_params_that_apply_to_it(sweep):
    c = sweep["client"]
    counts = {}
    for r in _runs(sweep, "create_transfer"):
        arm = r.data.tags["arm"]
        config = yaml.safe_load(open(c.download_artifacts(r.info.run_id, "config.yaml", str(sweep["root"]))))
        params = set(r.data.params)
        assert params == _expected_params(config, arm), arm
        assert not any(k.startswith(("ensemble_domain.", "adviser.bank.", "topology.", "pulses.", "tracking.",
                                     "paths.", "hydra.")) for k in params)
        assert len(params) < len(flatten(config))  # the whole resolved config stays the artifact config.yaml
        counts[arm] = len(params)
    assert counts["none"] < 100 < counts["frozen"] < 300, counts  # was 495 each


def test_ensemble_bank_and_loaded_advisers_get_their_own_params(compose):
    ens = run_params(compose("experiment=create_transfer", "adviser=ensemble"), get_arm("ensemble"))
    assert any(k.startswith("ensemble_domain.") for k in ens) and "adviser.ensemble_size" in ens
    assert not any(k.startswith("sim.domain.") for k in ens)  # the members learn in ensemble_domain instead
    bank = run_params(compose("experiment=lightbump_transfer", "adviser=bank"), get_arm("bank"))
    assert any(k.startswith("adviser.bank.") for k in bank) and not any(k.startswith("ensemble_domain.") for k in bank)
    loaded = run_params(compose("experiment=create_transfer", "adviser=frozen", "adviser.uri=runs:/x/adviser"),
                        get_arm("frozen"))
    assert {k for k in loaded if k.startswith("adviser.")} == {"adviser.arm", "adviser.uri", "adviser.tiles"}
    assert not any(k.startswith(("sim.", "transfer.calibration")) for k in loaded)
    cal = run_params(compose("experiment=create_transfer", "adviser=frozen", "transfer.calibration.mode=all",
                             "transfer.calibration.logs=[a.txt]"), get_arm("frozen"))
    assert cal["transfer.calibration.logs"] == ["a.txt"] and "transfer.calibration.budget" in cal
    auto = run_params(compose("experiment=create_transfer", "learner=autostep"), get_arm("none"))
    assert "learner.meta_rate" in auto and "learner.beta" not in auto


def test_one_report_run_per_sweep_updated_by_a_re_report(sweep):
    c, root = sweep["client"], sweep["root"]
    (rep,) = _runs(sweep, "create_transfer/reports")
    assert rep.info.run_name == f"report·{SWEEP}" and rep.data.tags["report_for"] == SWEEP
    assert rep.data.tags["report_revision"] == "1" and rep.info.status == "FINISHED"
    doc = json.loads((root / "reports" / SWEEP / "report.json").read_text())
    ratio = doc["cells"]["frozen"]["ratios"]["loo"]["mean"]
    assert rep.data.metrics["transfer/auc_ratio/frozen"] == pytest.approx(ratio)
    assert [m.step for m in c.get_metric_history(rep.info.run_id, "transfer/auc_ratio/frozen")] == [0, 1]
    files = sorted(a.path for a in c.list_artifacts(rep.info.run_id, "report"))
    assert files == sorted(f"report/{f.name}" for f in (root / "reports" / SWEEP).iterdir() if f.is_file())
    assert "| frozen |" in rep.data.tags[NOTE_TAG]  # its page opens on the comparison


def test_the_sweep_view_and_the_description_lead_to_the_comparison(sweep):
    c = sweep["client"]
    main = c.get_experiment_by_name("create_transfer")
    vid = dashboard.view_id(SWEEP)
    envelope = json.loads(main.tags[f"mlflow.sharedViewState.{vid}"])
    assert envelope["name"] == f"{SWEEP}: by arm" and isinstance(envelope["createdAt"], int)
    state = json.loads(envelope["state"])
    assert state["groupBy"] == {"aggregateFunction": "average", "groupByKeys": [{"mode": "tag", "groupByData": "arm"}]}
    # the view's filter is valid search syntax and selects the sweep's runs; its columns are metrics they have
    shown = c.search_runs([main.experiment_id], state["searchFilter"])
    assert sorted(r.info.run_name for r in shown) == ["frozen·s0", "none·s0"]
    metric_cols = [col[len("metrics.`"):-1] for col in state["selectedColumns"] if col.startswith("metrics.")]
    assert metric_cols == list(dashboard.SUMMARY_METRICS)
    assert all(set(metric_cols) <= set(r.data.metrics) for r in shown)
    (rep,) = _runs(sweep, "create_transfer/reports")
    reports_id = sweep["exps"]["create_transfer/reports"].experiment_id
    note = main.tags[NOTE_TAG]
    assert note.startswith(f"**Reports** (the answer; newest first): [{SWEEP}](#/experiments/{reports_id}/runs/"
                           f"{rep.info.run_id}?workflowType=machine_learning)")
    assert f"viewStateShareKey={vid}" in note and "**Compare the arms:**" in note


def test_the_console_says_little_during_the_sweep_and_what_to_do_next_at_the_end(sweep):
    out = sweep["app"].stdout.splitlines()
    assert not any(s in line for line in out for s in ("INFO", "mlflow", "resume:", "\t#"))
    assert len(out) <= 5, out  # "Launching 2 jobs", the GVF names, a row per job (+ pybullet's build line)
    header = next(line for line in out if "cliff_right_signal_4" in line)
    assert all(g in header.split() for g in GVFS)  # every GVF, not 4 of 6
    rows = [line for line in out if line.endswith(("#0 none·s0", "#1 frozen·s0"))]
    assert len(rows) == 2
    for row in rows:
        values = row.split("] ", 1)[1].split()[:len(GVFS)]
        assert all(0 < float(v) < 5 for v in values)
    (rep,) = _runs(sweep, "create_transfer/reports")
    main_id = sweep["exps"]["create_transfer"].experiment_id
    reports_id = sweep["exps"]["create_transfer/reports"].experiment_id
    for printed in sweep["printed"]:  # the same links after the re-report: the same run
        tail = printed.splitlines()[-5:]
        assert tail[0] == f"report: {sweep['root']}/reports/{SWEEP}/report.md  (report.json, csv, plots beside it)"
        assert tail[1].startswith("dashboard: ") and tail[1].endswith(
            f" ui --backend-store-uri {sweep['uri']} --workers 1   then open http://127.0.0.1:5000")
        assert tail[2].endswith(f"http://127.0.0.1:5000/#/experiments/{main_id}/runs?workflowType=machine_learning"
                                f"&viewStateShareKey={dashboard.view_id(SWEEP)}")
        assert tail[3].endswith(f"http://127.0.0.1:5000/#/experiments/{reports_id}/runs/{rep.info.run_id}"
                                "?workflowType=machine_learning")
        assert tail[4].startswith("report again: ") and tail[4].endswith(
            f"-m transfer.report {SWEEP} --tracking-uri {sweep['uri']} --out {sweep['root']}/reports")


def test_the_shared_prefix_of_the_swept_logs_is_left_out_of_the_names():
    assert _stem_prefix(["d/LightBump_R3_wall_1.txt", "d/LightBump_R6_corner_1.txt"]) == "LightBump_"
    assert _stem_prefix(["a/x.txt"]) == "" and _stem_prefix(["a/wall.txt", "b/corner.txt"]) == ""
    assert _stem_prefix(["a/run_1.parquet", "a/run_1.bag"]) == ""  # the same stem: kept whole


def test_a_concurrent_experiment_tag_insert_is_retried_as_an_update():
    """Four jobs starting at once against one store each set the new experiment's tags; MLflow's SQL store merges a tag
    (select, then insert), so the slower job's insert fails on the UNIQUE constraint (seen against a tracking server).
    The tag exists by then, and setting it again updates it: the job goes on."""
    from mlflow.exceptions import RestException

    from transfer.infra.tracking import _set_experiment_tag

    calls = []

    class Client:
        def set_experiment_tag(self, eid, key, value):
            calls.append((eid, key, value))
            if len(calls) == 1:
                raise RestException({"error_code": "BAD_REQUEST", "message": "(sqlite3.IntegrityError) UNIQUE constraint "
                                     "failed: experiment_tags.key, experiment_tags.experiment_id"})

    _set_experiment_tag(Client(), "1", "mlflow.experimentKind", "custom_model_development", retries=2)
    assert calls == [("1", "mlflow.experimentKind", "custom_model_development")] * 2

    class Broken:
        def set_experiment_tag(self, eid, key, value):
            raise RestException({"error_code": "BAD_REQUEST", "message": "no such experiment"})

    with pytest.raises(RestException, match="no such experiment"):
        _set_experiment_tag(Broken(), "1", "k", "v", retries=2)
