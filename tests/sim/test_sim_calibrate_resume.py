"""A calibration checkpoints its search after every CMA-ES generation and, killed, resumes to the same result (issue
25, Deliver 2).

The reference is the uninterrupted search with no checkpoint at all; the resumed one is killed for real (SIGKILL in
the middle of a generation, in a subprocess) or by an exception after a generation (the app), then run again from
its checkpoint in another process.  Results are compared exactly: every candidate's score, the history, the fitted
values, the scenes.  A checkpoint of another calibration, or a damaged one, is refused with the file named.
"""
from __future__ import annotations

import json
import pickle
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from sim.config import compose
from transfer.calibrate import app as calibrate_app
from transfer.sim2real import calibration as cal
from transfer.sim2real.calibration import checkpoint as ck
from transfer.sim2real.calibration import search

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
sys.path.insert(0, str(HERE))
from test_sim_calibrate import FAST, _base_node, _params, _synthetic_log  # noqa: E402  (the calibration tests' inputs)

BUDGET, POP = 7, 3  # the nominal robot, then two generations of 3


def _same(a: cal.CalibrationResult, b: cal.CalibrationResult) -> None:
    """Equal to the last digit: the whole summary (every number as its repr) and the history."""
    assert a.history == b.history
    assert json.dumps(a.summary(), sort_keys=True, default=repr) == json.dumps(b.summary(), sort_keys=True,
                                                                               default=repr)


def _kill_script(inputs: Path, kill_at: int) -> str:
    """A calibration in a subprocess that kills itself (SIGKILL: no clean-up, no exception handler) as it starts
    evaluating candidate ``kill_at`` (n_jobs=1: the candidates are evaluated in that process); its inputs (the sim
    node, the parameters, the log, the checkpoint path) come pickled in the file ``inputs``."""
    return textwrap.dedent(f"""
        import os, pickle, signal
        from transfer.sim2real import calibration as cal
        from transfer.sim2real.calibration import search

        node, params, search_settings, log, ckpt = pickle.loads(open({str(inputs)!r}, "rb").read())
        real, calls = search._evaluate, [0]
        def evaluate(*a):
            if calls[0] == {kill_at}:
                os.kill(os.getpid(), signal.SIGKILL)
            calls[0] += 1
            return real(*a)
        search._evaluate = evaluate
        logs = cal.read_logs([log])
        cal.calibrate(node, logs, params, cal.Objective(), budget={BUDGET}, seed=0, n_jobs=1, popsize={POP},
                      scene_search=search_settings, checkpoint=ckpt)
        print("not killed")
    """)


def test_a_killed_calibration_resumes_from_its_last_generation_to_the_uninterrupted_result(tmp_path, monkeypatch):
    log = _synthetic_log(tmp_path / "real.csv", 4.0)
    logs = cal.read_logs([log])
    kw = dict(budget=BUDGET, seed=0, popsize=POP, scene_search=FAST)
    reference = cal.calibrate(_base_node(), logs, _params(), cal.Objective(), n_jobs=2, **kw)  # no checkpoint
    assert len(reference.history) == BUDGET and reference.generations == 2

    ckpt = tmp_path / "ckpt" / "calib-test.ckpt.pkl"
    inputs = tmp_path / "inputs.pkl"
    inputs.write_bytes(pickle.dumps((_base_node(), _params(), FAST, str(log), str(ckpt))))
    # killed while evaluating the second candidate of generation 2 (candidates 0 | 1 2 3 | 4 5 6)
    r = subprocess.run([sys.executable, "-c", _kill_script(inputs, kill_at=5)], capture_output=True, text=True,
                       cwd=ROOT, timeout=300)
    assert r.returncode == -signal.SIGKILL, (r.returncode, r.stdout, r.stderr[-2000:])
    assert "not killed" not in r.stdout
    with open(ckpt, "rb") as f:
        state = ck._Unpickler(f).load()
    assert state["generations"] == 1 and len(state["evals"]) == 4 and not state["complete"]
    assert state["history"] == reference.history[:4]  # what was done before the kill is the reference's
    assert not list(ckpt.parent.glob(".*.tmp"))  # the atomic write left no temporary file behind

    # resumed in this process: only generation 2 is evaluated again, and the result is the reference's
    calls = []
    real = search._evaluate
    monkeypatch.setattr(search, "_evaluate", lambda *a: (calls.append(1), real(*a))[1])
    resumed = cal.calibrate(_base_node(), logs, _params(), cal.Objective(), n_jobs=1, checkpoint=ckpt, **kw)
    assert len(calls) == BUDGET - 4
    _same(resumed, reference)
    with open(ckpt, "rb") as f:
        assert ck._Unpickler(f).load()["complete"]  # the caller removes it once the result is kept

    # a finished checkpoint is the result: nothing is simulated again
    calls.clear()
    again = cal.calibrate(_base_node(), logs, _params(), cal.Objective(), n_jobs=1, checkpoint=ckpt, **kw)
    assert calls == []
    _same(again, reference)


def test_a_checkpoint_of_another_calibration_or_a_damaged_one_is_refused(tmp_path):
    log = _synthetic_log(tmp_path / "real.csv", 4.0)
    logs = cal.read_logs([log])
    ckpt = tmp_path / "calib-x.ckpt.pkl"
    kw = dict(budget=2, popsize=2, scene_search=cal.SceneSearch(grid=2, refine=0), n_jobs=1, checkpoint=ckpt)
    cal.calibrate(_base_node(), logs, _params(), cal.Objective(), seed=0, **kw)
    before = ckpt.read_bytes()
    for change in (dict(seed=1), dict(seed=0, sigma0=0.2)):
        with pytest.raises(ValueError, match=f"calibration checkpoint {ckpt}: it belongs to another calibration"):
            cal.calibrate(_base_node(), logs, _params(), cal.Objective(), **{**kw, **change})
    with pytest.raises(ValueError, match="belongs to another calibration"):  # the logs read differ (max_s)
        cal.calibrate(_base_node(), cal.read_logs([log], max_s=3.0), _params(), cal.Objective(), seed=0, **kw)
    assert ckpt.read_bytes() == before  # refused, not overwritten
    ckpt.write_bytes(before[: len(before) // 2])
    with pytest.raises(ValueError, match=f"calibration checkpoint {ckpt}: cannot be read"):
        cal.calibrate(_base_node(), logs, _params(), cal.Objective(), seed=0, **kw)
    ckpt.write_bytes(pickle.dumps({"format": 0}))
    with pytest.raises(ValueError, match="format 0, this code writes 1"):
        cal.calibrate(_base_node(), logs, _params(), cal.Objective(), seed=0, **kw)


@pytest.mark.slow  # 31 s: the app end to end; the resume itself is tested in-process above
def test_the_app_checkpoints_by_the_calibration_key_resumes_and_removes_it_when_done(tmp_path, monkeypatch, capsys):
    """``python -m transfer.calibrate`` stopped by an error after generation 1 leaves its checkpoint under
    ``checkpoint_dir``, keyed by the calibration; the same command resumes from it, gives the uninterrupted run's
    result and domain file, and removes it."""
    log = _synthetic_log(tmp_path / "real.csv", 4.0)

    def cfg(name, ckpt_dir):
        return compose(calibrate_app.rewrite_list_args([
            "real=shipped", "real.format=csv", f"real.path={log}", f"budget={BUDGET}", "seed=0", "n_jobs=1",
            "progress=false", "tracking=none", "plot=null", f"out={tmp_path}/{name}.yaml", f"calibrate.popsize={POP}",
            "calibrate.scene_search.grid=3", "calibrate.scene_search.refine=0", f"checkpoint_dir={ckpt_dir}"]),
            config_name="calibrate")

    reference = calibrate_app.run_app(cfg("ref", "null"))
    assert not (tmp_path / "ckpt").exists()

    real, calls = search._evaluate, [0]

    def failing(*a):
        if calls[0] == 4:  # the first candidate of generation 2: generation 1 is checkpointed
            raise RuntimeError("injected")
        calls[0] += 1
        return real(*a)

    monkeypatch.setattr(search, "_evaluate", failing)
    with pytest.raises(RuntimeError, match="injected"):
        calibrate_app.run_app(cfg("cal", tmp_path / "ckpt"))
    (ckpt,) = (tmp_path / "ckpt").glob("calib-*.ckpt.pkl")
    monkeypatch.setattr(search, "_evaluate", real)
    capsys.readouterr()
    resumed = calibrate_app.run_app(cfg("cal", tmp_path / "ckpt"))
    assert f"checkpoint {ckpt}: found, resuming from its last generation" in capsys.readouterr().out
    _same(resumed, reference)
    assert not ckpt.exists()  # the domain file keeps the result
    strip = lambda p: [ln for ln in p.read_text().splitlines() if not ln.startswith("#")]  # noqa: E731
    assert strip(tmp_path / "cal.yaml") == [ln.replace("name: ref", "name: cal") for ln in strip(tmp_path / "ref.yaml")]


def test_a_calibration_stops_once_converged_by_the_stated_rule(tmp_path):
    """calibrate.converge: the search stops after the first generation g >= P whose best score improved by at most
    tol (relative) over the last P generations, well before the budget.  The per-generation best is rebuilt here from
    the candidates' history (generation 0: the nominal robot; generation g: candidates (g-1) pop + 1 .. g pop), the
    rule applied by a plain loop, and the uninterrupted run equals a killed-and-resumed one."""
    log = _synthetic_log(tmp_path / "real.csv", 4.0)
    logs = cal.read_logs([log])
    conv = {"tol": 0.05, "patience": 1}
    kw = dict(budget=60, seed=0, popsize=POP, scene_search=FAST, converge=conv)
    res = cal.calibrate(_base_node(), logs, _params(), cal.Objective(), n_jobs=2, **kw)
    n = len(res.history)
    assert res.converged and n < 60, (n, res.generation_best)
    best = [res.history[0][2]] + [min(f for _, f, _ in res.history[: 1 + g * POP]) for g in range(1, res.generations + 1)]
    assert best == res.generation_best and n == 1 + res.generations * POP
    first = None
    for g in range(conv["patience"], len(best)):
        if best[g - conv["patience"]] - best[g] <= conv["tol"] * abs(best[g - conv["patience"]]):
            first = g
            break
    assert first == res.generations  # it stopped at the first generation the rule held, not later, not before
    without = cal.calibrate(_base_node(), logs, _params(), cal.Objective(), n_jobs=2,
                            **dict(kw, converge=None, budget=n + POP))
    assert not without.converged and len(without.history) == n + POP  # no rule: the budget decides
    assert without.history[:n] == res.history  # the same search up to there
    with pytest.raises(ValueError, match="calibrate.converge.patience: expected an integer >= 1"):
        cal.calibrate(_base_node(), logs, _params(), cal.Objective(), **dict(kw, converge={"tol": 0.1, "patience": 0}))
    # killed after a generation (an exception from the evaluation of candidate 5), then resumed: the same result
    ckpt = tmp_path / "calib-conv.ckpt.pkl"
    real, calls = search._evaluate, [0]

    def evaluate(*a):
        if calls[0] == 5:
            raise KeyboardInterrupt
        calls[0] += 1
        return real(*a)

    search._evaluate = evaluate
    try:
        with pytest.raises(KeyboardInterrupt):
            cal.calibrate(_base_node(), logs, _params(), cal.Objective(), n_jobs=1, checkpoint=ckpt, **kw)
    finally:
        search._evaluate = real
    assert ckpt.is_file()
    resumed = cal.calibrate(_base_node(), logs, _params(), cal.Objective(), n_jobs=1, checkpoint=ckpt, **kw)
    _same(res, resumed)
