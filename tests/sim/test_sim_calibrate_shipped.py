"""Shipped calibrations (issue 25, Deliver 2): a committed ``calib-<key>.json`` is taken on a cache miss when the
calibration code that made it is this code, or when its robot, scored again with this code, gives the scores it
records; otherwise the search runs again.  The code's fingerprint ignores comments and docstrings and sees any other
change."""
from __future__ import annotations

import json
from pathlib import Path

import pytest
from real_data import CLEMSON, needs_real_logs
from test_sim_calibrate import FAST, TRUTH, _base_node, _params, _synthetic_log

from irobot.provenance import source_fingerprint
from transfer.sim2real import calibration as cal
from transfer.sim2real.calibration import cache


def _tree(root: Path, body: str) -> Path:
    (root / "pkg").mkdir(parents=True, exist_ok=True)
    (root / "pkg" / "m.py").write_text(body)
    return root


def test_the_fingerprint_ignores_comments_and_docstrings_and_sees_code(tmp_path):
    a = source_fingerprint(["pkg"], _tree(tmp_path / "a", 'def f(x):\n    return x + 1\n'))
    b = source_fingerprint(["pkg"], _tree(tmp_path / "b", '"""A module."""\n# a comment\n\ndef f(x):\n'
                                                          '    """Adds one."""\n    return x + 1  # here\n'))
    c = source_fingerprint(["pkg"], _tree(tmp_path / "c", 'def f(x):\n    return x + 2\n'))
    d = source_fingerprint(["pkg"], _tree(tmp_path / "d", 'def f(x):\n    return x + 1\n'), exclude=["pkg/m.py"])
    assert a == b and a != c and a != d
    with pytest.raises(FileNotFoundError, match="no folder"):
        source_fingerprint(["nope"], tmp_path / "a")


def test_a_shipped_calibration_is_taken_when_its_code_is_this_code_and_searched_again_otherwise(tmp_path,
                                                                                               monkeypatch):
    paths = [_synthetic_log(tmp_path / f"log{k}.csv", 6.0, dict(TRUTH, **{"arena.walls.0.distance": d}))
             for k, d in enumerate([0.22, 0.28])]
    kw = dict(mapping=None, budget=3, seed=0, params=_params(["arena.walls.0.distance",
                                                              "domain.wheels.speed_gain_left"]),
              n_jobs=1, popsize=2, scene_search=FAST)
    node, key, cached = cal.calibrated(_base_node(), paths, cache_dir=tmp_path / "made", **kw)
    made = json.loads((tmp_path / "made" / f"calib-{key}.json").read_text())
    assert not cached and made["code"]["fingerprint"] == cache.calibration_code()  # recorded when computed
    shipped = cache.ship(tmp_path / "made", key, tmp_path / "shipped")
    assert shipped == tmp_path / "shipped" / f"calib-{key}.json"

    searches = []
    real_calibrate = cache.calibrate
    monkeypatch.setattr(cache, "calibrate", lambda *a, **k: searches.append(1) or real_calibrate(*a, **k))
    # a fresh cache, the shipped folder: taken as it is, no search, and now cached
    node2, key2, cached2 = cal.calibrated(_base_node(), paths, cache_dir=tmp_path / "fresh",
                                          shipped_dir=tmp_path / "shipped", **kw)
    assert (node2, key2, cached2, searches) == (node, key, True, [])
    assert (tmp_path / "fresh" / f"calib-{key}.json").is_file()
    # made by other calibration code that still gives its scores: scored again (no search), taken, and said so
    doc = json.loads(shipped.read_text())
    doc["code"]["fingerprint"] = "0" * 16
    shipped.write_text(json.dumps(doc))
    node3, _, cached3 = cal.calibrated(_base_node(), paths, cache_dir=tmp_path / "fresh2",
                                       shipped_dir=tmp_path / "shipped", **kw)
    assert (cached3, searches, node3) == (True, [], node)
    taken = json.loads((tmp_path / "fresh2" / f"calib-{key}.json").read_text())
    assert taken["code"]["reproduced_by"]["fingerprint"] == cache.calibration_code()
    # ... and whose scores this code does not give (a log's recorded score off by 1 %): the search runs again, and
    # gives the calibration this code makes (the same seed: the first one)
    doc["result"]["per_log_final"] = {k: v * 1.01 for k, v in doc["result"]["per_log_final"].items()}
    shipped.write_text(json.dumps(doc))
    node5, _, cached5 = cal.calibrated(_base_node(), paths, cache_dir=tmp_path / "fresh4",
                                       shipped_dir=tmp_path / "shipped", **kw)
    assert (cached5, len(searches)) == (False, 1) and node5 == node
    # another search (another seed): another key, the shipped file is not it
    _, key4, cached4 = cal.calibrated(_base_node(), paths, cache_dir=tmp_path / "fresh3",
                                      shipped_dir=tmp_path / "shipped", **{**kw, "seed": 1})
    assert key4 != key and not cached4 and len(searches) == 2


def test_ship_needs_the_code_that_made_an_old_calibration(tmp_path):
    (tmp_path / "calib-k.json").write_text(json.dumps({"key": "k", "fitted": {}}))
    with pytest.raises(ValueError, match="records no code fingerprint"):
        cache.ship(tmp_path, "k", tmp_path / "out")
    out = cache.ship(tmp_path, "k", tmp_path / "out", code_root=Path(cache.__file__).resolve().parents[3])
    assert json.loads(out.read_text())["code"]["fingerprint"] == cache.calibration_code()
    with pytest.raises(FileNotFoundError, match="no cached calibration"):
        cache.ship(tmp_path, "missing", tmp_path / "out")


@needs_real_logs
def test_the_shipped_loo_calibrations_are_the_ones_the_documented_pipeline_asks_for(tmp_path, monkeypatch):
    """conf/calibrations/ holds the converged leave-one-log-out calibration of the five real logs
    (benchmarks/results/calibration_loo/run.sh): with its settings, each fold's key is a shipped file, so
    transfer.calibration.mode=loo takes it instead of searching for an hour (the search and the re-scoring are
    replaced by failures / the recorded scores here: this checks the keys, the re-scoring is tested above)."""
    from hydra import compose, initialize_config_dir

    import transfer.config  # noqa: F401  (registers the schema)
    from transfer.config import adviser_plan
    from transfer.sim2real.calibration.plan import calibrate_sim

    def no_search(*a, **k):
        raise AssertionError("searched: the shipped calibration was not found under the pipeline's key")

    monkeypatch.setattr(cache, "calibrate", no_search)
    monkeypatch.setattr(cache, "calibration_code", lambda root=None: "this code")  # not the maker's: re-scored
    monkeypatch.setattr(cache, "evaluate_on", lambda node, logs, obj, **k: _RECORDED["per_log"])
    logs = sorted(CLEMSON.glob("LightBump_*.txt"))
    pool = "[" + ",".join(str(p) for p in logs) + "]"
    conf = Path(cache.__file__).resolve().parents[3] / "conf"
    with initialize_config_dir(config_dir=str(conf), version_base="1.3"):
        cfg = compose(config_name="config", overrides=[
            "experiment=lightbump_transfer", "adviser=bank", "real=clemson_lightbump", f"paths.root={tmp_path}",
            "transfer.calibration.mode=loo", f"transfer.calibration.logs={pool}",
            "transfer.calibration.objective=prediction", "transfer.calibration.session_s=90",
            "transfer.calibration.budget=650", "transfer.calibration.seed=0",
            "transfer.calibration.converge={tol:0.002,patience:5}"])
    plan = adviser_plan(cfg)
    shipped = {p.name for p in (conf / "calibrations").glob("calib-*.json")}
    keys = set()
    for held in logs:
        _RECORDED["per_log"] = None
        key = _fold_key(plan, held, conf / "calibrations")
        _, record = calibrate_sim(plan.sim, plan.calibration, exclude=[held])
        assert record.key == key and f"calib-{key}.json" in shipped, (held.name, key)
        keys.add(key)
    assert len(keys) == 5 and shipped == {f"calib-{k}.json" for k in keys}


_RECORDED = {"per_log": None}


def _fold_key(plan, held: Path, shipped_dir: Path) -> str:
    """The shipped file whose calibration logs are the pool without ``held`` (by name), and its recorded scores
    for the re-scoring stand-in."""
    for f in shipped_dir.glob("calib-*.json"):
        doc = json.loads(f.read_text())
        if held.name not in doc["result"]["per_log_final"]:
            _RECORDED["per_log"] = {n: {"total": v} for n, v in doc["result"]["per_log_final"].items()}
            return doc["key"]
    raise AssertionError(f"no shipped calibration leaves out {held.name}")
