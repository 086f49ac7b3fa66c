"""A safety setting (the safe arm's prior weight on learning from scratch) is selected by its worst case on validation
scenes the bank does not cover (``transfer.log_role=validation``), not on the scored logs, which the bank covers and
where the least safety wins; validation runs are never scored and never enter a rule's pool.  A real MLflow store;
every expectation is a plain loop over the numbers put in, not the report's own output."""
import itertools
import json

import numpy as np
import pandas as pd
import pytest
from mlflow.entities import Metric, Param

from transfer.experiments import run
from transfer.infra.tracking import Tracker, sweep_tag
from transfer.report import main, report

_clock = itertools.count()
REAL, VALID, SIM = ("R1", "R2", "R3"), ("V1", "V2", "V3"), ("S1", "S2")
ALPHAS, PRIORS = (0.1, 0.3), (0.5, 0.99)
PRIOR = "adviser.bank.scratch_prior"
#: AUC per (prior, alpha) of the safe arm on R1, R2, R3: the prior 0.5 (the least safety) is better on every real log;
#: among the 0.99 configurations leave-one-log-out takes alpha 0.3 for R1 and R2, 0.1 for R3.
SAFE_REAL = {(0.5, 0.1): (0.30, 0.32, 0.31), (0.5, 0.3): (0.28, 0.35, 0.30),
             (0.99, 0.1): (0.45, 0.40, 0.52), (0.99, 0.3): (0.50, 0.42, 0.44)}
NONE_REAL = {0.1: (0.60, 0.62, 0.61), 0.3: (0.55, 0.66, 0.58)}
#: On V1, V2, V3 (scenes the bank does not cover) the prior 0.5 is about twice as bad as scratch on V1; 0.99 is close.
SAFE_VALID = {(0.5, 0.1): (1.20, 0.50, 0.60), (0.5, 0.3): (1.10, 0.55, 0.62),
              (0.99, 0.1): (0.56, 0.58, 0.66), (0.99, 0.3): (0.57, 0.59, 0.62)}
NONE_VALID = {0.1: (0.50, 0.60, 0.70), 0.3: (0.55, 0.58, 0.65)}


def _run(client, exp, arm, log, alpha, auc, role="real", prior=None, seed=0):
    """One FINISHED stage=real run of the sweep ``s`` with AUC ``auc`` (one GVF)."""
    t = {"stage": "real", "setting": "lb", "arm": arm, "seed": str(seed), "real_log": log, "log_role": role,
         "sweep": "s", sweep_tag("s"): "1", "config_hash": f"{arm}-{log}-{role}-{seed}-{alpha}-{prior}"}
    r = client.create_run(exp, start_time=1_700_000_000_000 + 1000 * next(_clock), tags=t)
    ps = [Param("learner.alpha", str(alpha)), Param("learner.lam", "0.9"), Param("learner.step_size", "fixed")]
    if prior is not None:
        ps += [Param(PRIOR, str(prior)), Param("adviser.bank.combine.eta", "10.0")]
    client.log_batch(r.info.run_id, params=ps, metrics=[Metric("auc_nrmse/g1", auc, 0, 0),
                                                        Metric("nrmse/g1", auc / 2, 0, 0)])
    client.set_terminated(r.info.run_id, "FINISHED")


def _sweep(tmp_path, validation: bool):
    """The safe arm (prior x alpha) and the baseline (alpha) on the real logs, and with ``validation`` on V1-V3."""
    uri = f"sqlite:///{tmp_path}/m.db"
    tr = Tracker(uri, "lb", str(tmp_path / "art"))
    sets = [(REAL, "real", SAFE_REAL, NONE_REAL)] + ([(VALID, "validation", SAFE_VALID, NONE_VALID)] if validation
                                                     else [])
    for logs, role, safe, none in sets:
        for i, log in enumerate(logs):
            for a in ALPHAS:
                _run(tr.client, tr.experiment_id, "none", log, a, none[a][i], role)
                for p in PRIORS:
                    _run(tr.client, tr.experiment_id, "safe", log, a, safe[(p, a)][i], role, prior=p)
    return uri


def _best(table: dict, configs, logs, all_logs) -> tuple:
    """The configuration with the lowest mean AUC over ``logs`` (ties: the first of ``configs``)."""
    best, best_mean = None, np.inf
    for c in configs:
        m = np.mean([table[c][all_logs.index(x)] for x in logs])
        if m < best_mean:
            best, best_mean = c, m
    return best


def test_the_prior_is_chosen_by_its_worst_case_on_the_validation_scenes(tmp_path, capsys):
    uri = _sweep(tmp_path, validation=True)
    assert main(["s", "--tracking-uri", uri, "--out", str(tmp_path / "out"), "--no-log"]) == 0
    console = capsys.readouterr().out
    doc = json.loads((tmp_path / "out" / "s" / "report.json").read_text())
    # the worst-case table, by hand: the baseline at its best mean over V1-V3, each prior at its best alpha there
    base_a = _best(NONE_VALID, ALPHAS, VALID, VALID)
    worst, per_log = {}, {}
    for p in PRIORS:
        a = _best({x: SAFE_VALID[(p, x)] for x in ALPHAS}, ALPHAS, VALID, VALID)
        per_log[p] = {v: SAFE_VALID[(p, a)][i] / NONE_VALID[base_a][i] for i, v in enumerate(VALID)}
        worst[p] = max(per_log[p].values())
    assert min(worst, key=worst.get) == 0.99 and worst[0.5] > 1.5  # what the numbers were made to say
    s = doc["cells"]["safe"]["safety"]
    assert s["status"] == "chosen" and s["chosen"] == {PRIOR: 0.99} and s["validation_logs"] == list(VALID)
    assert s["worst"] == pytest.approx({f"scratch_prior={p:g}": w for p, w in worst.items()})
    for p in PRIORS:
        assert s["per_log"][f"scratch_prior={p:g}"] == pytest.approx(per_log[p])
    # every rule, on every scored log, selects 0.99; loo's alpha is chosen among the 0.99 configurations only
    cell = doc["cells"]["safe"]
    for rule in ("loo", "oracle"):
        assert set(cell["selected"][rule]) == set(REAL)
        assert all(v[PRIOR] == 0.99 for v in cell["selected"][rule].values())
    at_099 = {a: SAFE_REAL[(0.99, a)] for a in ALPHAS}
    for i, log in enumerate(REAL):
        others = [x for x in REAL if x != log]
        a = _best(at_099, ALPHAS, others, REAL)
        a_none = _best(NONE_REAL, ALPHAS, others, REAL)
        assert cell["selected"]["loo"][log] == {"learner.alpha": a, PRIOR: 0.99}
        assert cell["ratios"]["loo"]["per_log"][log] == pytest.approx(SAFE_REAL[(0.99, a)][i] / NONE_REAL[a_none][i])
        assert cell["log_status"]["loo"][log]["status"] == "scored"
        assert "scratch_prior=0.99 chosen by the worst case on the validation scenes V1, V2, V3" in \
            cell["log_status"]["loo"][log]["detail"]
    loo_auc = np.mean([SAFE_REAL[(0.99, _best(at_099, ALPHAS, [x for x in REAL if x != log], REAL))][i]
                       for i, log in enumerate(REAL)])
    row = pd.read_csv(tmp_path / "out" / "s" / "report.csv").set_index("arm").loc["safe"]
    assert row.auc_nrmse == pytest.approx(loo_auc) and row.n_logs == 3
    # how it was chosen, said in the protocol table, report.md and on the console; no warning about it
    sel = doc["chosen_on"]["safe"]["selected"]
    assert sel[PRIOR] == "worst case on the validation scenes (V1, V2, V3)"
    assert sel["learner.alpha"].startswith("leave one log out")
    assert not [w for w in doc["warnings"] if "safety setting" in w]
    md = (tmp_path / "out" / "s" / "report.md").read_text()
    assert "Safety settings: the worst AUC ratio on the validation scenes per value" in md
    line = next(x for x in md.splitlines() if x.startswith("| safe | **scratch_prior=0.99**"))
    assert f"**{worst[0.99]:.3f}**" in line and line.rstrip().endswith("| yes |")
    assert "safe: scratch_prior=0.99 chosen by the worst case on the validation scenes V1, V2, V3" in console
    assert "safety" not in doc["cells"]["none"]  # the baseline has no safety setting


def test_without_validation_runs_the_prior_is_selected_on_the_covered_logs_with_a_warning(tmp_path):
    uri = _sweep(tmp_path, validation=False)
    _, _, out = report("s", uri, tmp_path / "out", log_to_mlflow=False)
    doc = json.loads((out / "report.json").read_text())
    cell = doc["cells"]["safe"]
    for i, log in enumerate(REAL):  # today's rule: the best mean over the other real logs, prior and alpha jointly
        others = [x for x in REAL if x != log]
        p, a = _best(SAFE_REAL, list(itertools.product(PRIORS, ALPHAS)), others, REAL)
        assert p == 0.5 and cell["selected"]["loo"][log] == {"learner.alpha": a, PRIOR: 0.5}
    assert cell["safety"]["status"] == "no validation runs: transfer.log_role=validation"
    (w,) = [w for w in doc["warnings"] if "safety setting" in w]
    assert ("adviser.bank.scratch_prior is a safety setting, selected here on logs the bank covers (no validation "
            "runs: transfer.log_role=validation)") in w and w.endswith("safe")
    assert doc["chosen_on"]["safe"]["selected"][PRIOR].startswith("leave one log out")
    assert "adviser.bank.scratch_prior is a safety setting" in (out / "report.md").read_text()


def test_validation_runs_are_never_scored_and_never_in_a_rules_pool(tmp_path):
    """Validation runs with a tiny AUC at alpha 0.1 (the alpha worse on the real and the simulated logs): loo and sim
    still choose as the real and simulated logs alone say, and no validation log gets an outcome."""
    uri = f"sqlite:///{tmp_path}/m.db"
    tr = Tracker(uri, "lb", str(tmp_path / "art"))
    real = {("none", 0.1): (0.60, 0.62, 0.61), ("none", 0.3): (0.55, 0.58, 0.66),
            ("frozen", 0.1): (0.50, 0.52, 0.40), ("frozen", 0.3): (0.45, 0.47, 0.49)}
    for (arm, a), aucs in real.items():
        for log, v in zip(REAL, aucs):
            _run(tr.client, tr.experiment_id, arm, log, a, v)
        for log in SIM:
            _run(tr.client, tr.experiment_id, arm, log, a, 0.5 if a == 0.3 else 0.7, role="sim")
        for log in VALID:
            _run(tr.client, tr.experiment_id, arm, log, a, 0.001 if a == 0.1 else 0.9, role="validation")
    _, _, out = report("s", uri, tmp_path / "out", log_to_mlflow=False)
    doc = json.loads((out / "report.json").read_text())
    for arm in ("none", "frozen"):
        cell = doc["cells"][arm]
        assert cell["n_logs"] == 3 and set(cell["per_log"]) == set(REAL) and "safety" not in cell
        for rule in ("loo", "sim", "oracle"):
            assert set(cell["log_status"][rule]) == set(REAL)  # no outcome for a validation (or simulated) log
        for i, log in enumerate(REAL):
            others = [x for x in REAL if x != log]
            a = _best({x: real[(arm, x)] for x in ALPHAS}, ALPHAS, others, REAL)
            assert cell["selected"]["loo"][log] == {"learner.alpha": a}
            assert cell["selected"]["sim"][log] == {"learner.alpha": 0.3}
            used = cell["runs_used"]["loo"][log]["selection"] + cell["runs_used"]["sim"][log]["selection"]
            assert len(used) == 2 * 2 + 2 * 2  # loo: 2 alphas x the 2 other real logs; sim: 2 alphas x 2 sim logs
    assert set(doc["cells"]["frozen"]["ratios"]["loo"]["per_log"]) == set(REAL)


def test_a_log_role_other_than_the_three_is_refused(compose, tmp_path):
    cfg = compose("experiment=smoke", "progress=false", f"paths.root={tmp_path}", "transfer.log_role=bogus")
    with pytest.raises(ValueError, match=r"transfer\.log_role: 'bogus' \(expected one of 'real', 'sim', "
                                         r"'validation'"):
        run(cfg, tmp_path / "out")
