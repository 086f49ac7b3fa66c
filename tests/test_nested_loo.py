"""Nested leave-one-out end to end (issue 15, item 3): a sweep whose simulators are calibrated leave-one-log-out, with
the nested selection runs, then the report; no scored log ever reaches its own score.  In a file of its own so that
the test workers (``make test``: pytest-xdist, a file per worker) run it beside the rest of the transfer tests."""
import json
from pathlib import Path

import pytest
from real_data import CLEMSON, needs_real_logs

from transfer.experiments import run



def _small(tmp_path, *extra):
    return ["progress=false", f"paths.root={tmp_path}", *extra]


@pytest.mark.slow  # ~80 s: `make test-slow`; make test keeps the synthetic nested-report and LOO-calibration checks
@needs_real_logs
def test_nested_loo_sweep_never_lets_a_log_into_its_own_score(compose, tmp_path, monkeypatch):
    """transfer.calibration.mode=loo with nested=true, a sweep over three real logs and two step sizes, then the report.
    Every calibration's reads are recorded as they happen (``read_logs``); for every scored log A, every run the report
    used to score A -- its scoring runs and the runs it chose A's step size on -- trained its advisers in a simulator
    whose calibration never read A."""
    from mlflow.tracking import MlflowClient

    import transfer.sim2real.calibration.cache as cal
    from transfer.report import report

    logs = sorted(CLEMSON.glob("LightBump_*.txt"))[:3]
    names = [p.name for p in logs]
    read = []  # every calibration's logs, in call order
    real_read_logs = cal.read_logs
    monkeypatch.setattr(cal, "read_logs", lambda paths, **kw: (read.append(sorted(Path(p).name for p in paths)),
                                                                 real_read_logs(paths, **kw))[1])
    pool = "[" + ",".join(str(p) for p in logs) + "]"
    common = ["experiment=lightbump_transfer", "transfer.calibration.mode=loo", "transfer.calibration.nested=true",
              f"transfer.calibration.logs={pool}", "transfer.calibration.budget=2", "transfer.calibration.max_s=4",
              "transfer.real_max_s=8", "adviser.register=false", "plot.enabled=false",
              *_small(tmp_path, "transfer.sim_duration_s=4", "transfer.sweep=nested")]
    for arm in ("none", "frozen"):
        for log in logs:
            for alpha in (0.1, 1.0):
                run(compose(*common, f"adviser={arm}", f"real.path={log}", f"learner.alpha={alpha}"), tmp_path / "o")
    # the calibrations: each pool once (cached across step sizes), never one holding all three logs
    assert sorted(read) == sorted([sorted(set(names) - {n}) for n in names] + [[n] for n in names])
    c = MlflowClient(f"sqlite:///{tmp_path}/mlflow.db")
    runs = {r.info.run_id: r for r in c.search_runs([e.experiment_id for e in c.search_experiments()],
                                                     "tags.stage = 'real'")}
    assert len(runs) == 3 * 2 * 3 + 3 * 2  # frozen: a scoring run and two selection runs per job; none: one
    key_reads = {}  # calibration key -> what that calibration read (the tag must say the truth)
    for r in runs.values():
        t = r.data.tags
        if t["arm"] == "frozen":
            served = {t["real_log"], t["selection_for"]} - {""}
            assert t["calibration_logs"].split(",") == sorted(set(names) - served)
            key_reads.setdefault(t["calibration_key"], t["calibration_logs"].split(","))
        else:
            assert t["calibration_logs"] == "" and t["selection_for"] == ""
    assert sorted(key_reads.values()) == sorted(read)
    _, _, out = report("nested", f"sqlite:///{tmp_path}/mlflow.db", tmp_path / "reports", log_to_mlflow=False)
    doc = json.loads((out / "report.json").read_text())
    frozen = next(cell for cell in doc["cells"].values() if cell["arm"] == "frozen")
    used = frozen["runs_used"]["loo"]
    assert sorted(used) == names  # every log scored
    for a, ids in used.items():
        assert ids["scored"] and ids["selection"]
        for rid in ids["scored"] + ids["selection"]:
            t = runs[rid].data.tags
            assert a not in key_reads[t["calibration_key"]], (a, t["real_log"], t["selection_for"])
        assert {runs[rid].data.tags["selection_for"] for rid in ids["selection"]} == {a}
    # resume: the same job again makes no new run (its scoring run finished last)
    run(compose(*common, "adviser=frozen", f"real.path={logs[0]}", "learner.alpha=0.1"), tmp_path / "o2")
    assert len(c.search_runs([e.experiment_id for e in c.search_experiments()], "tags.stage = 'real'")) == len(runs)
