"""A domain's ``scene`` and ``transfer.session_variation`` compose explicitly (issue: the scene silently overrode the
variation, because the arena applies the scene when it is laid out, after the variation was drawn).

Naming one setting in both is an error at start-up (``adviser_plan``) and in ``vary_session``; a variation the scene
does not name is applied: the wall of the laid-out arena (``sim.arena.layout``, the obstacles PyBullet gets) is at the
drawn distance, drawn here by a reference written separately (the documented rule: ``default_rng([seed, 0x5E55])``,
one uniform per variation setting, in order).  ``domain.scene_fit`` (what a calibration found per log) is not applied.
"""
from __future__ import annotations

import copy
import math
from pathlib import Path

import numpy as np
import pytest
from omegaconf import OmegaConf

from sim.arena import layout
from sim.config import ConfigError, load
from transfer.sim2real.sessions import check_variation, vary_session

VAR = [{"path": "arena.robot_start.yaw_deg", "low": 0.0, "high": 360.0},
       {"path": "arena.walls.0.distance", "low": 0.16, "high": 0.24}]


def _node(compose, *over) -> dict:
    cfg = compose("experiment=lightbump_transfer", "adviser=frozen", *over)
    return OmegaConf.to_container(cfg.sim, resolve=True)


def _drawn(seed: int, variation) -> list[float]:
    rng = np.random.default_rng([int(seed), 0x5E55])
    return [float(rng.uniform(v["low"], v["high"])) for v in variation]


def _wall(node: dict):
    """The laid-out wall: its distance from the robot start to its face, and its bearing in the arena frame."""
    cfg = load(node)
    lay = layout(cfg.arena, cfg.domain)
    (wall,) = [o for o in lay.obstacles if o.label == "wall[0]"]
    sx, sy, _ = lay.start
    face = math.hypot(wall.center[0] - sx, wall.center[1] - sy) - wall.half_extents[0]  # span centred on the foot
    return face, math.degrees(math.atan2(wall.center[1] - sy, wall.center[0] - sx)) % 360.0


def test_a_variation_without_a_conflicting_scene_lays_the_wall_out_at_the_drawn_distance(compose):
    node = _node(compose)
    assert not (node["domain"].get("scene") or {})
    for seed in (0, 1, 1000):
        yaw, dist = _drawn(seed, VAR)
        face, bearing = _wall(vary_session(node, VAR, seed))
        assert face == pytest.approx(dist, abs=1e-9)
        assert bearing == pytest.approx(yaw % 360.0, abs=1e-6)  # the wall turns with the start heading (bearing 0)
    assert _wall(node)[0] == pytest.approx(0.19)  # the config itself is left alone


def test_a_scene_on_another_setting_composes_with_the_variation(compose):
    node = _node(compose)
    node["domain"]["scene"] = {"walls.0.bearing_deg": 30.0}
    check_variation(node, VAR)  # different settings: no conflict
    yaw, dist = _drawn(3, VAR)
    face, bearing = _wall(vary_session(node, VAR, 3))
    assert face == pytest.approx(dist, abs=1e-9)  # the variation's distance ...
    assert bearing == pytest.approx((yaw + 30.0) % 360.0, abs=1e-6)  # ... and the scene's bearing, both applied


def test_naming_one_setting_in_the_scene_and_the_variation_is_an_error(compose):
    node = _node(compose)
    node["domain"]["name"] = "calibrated"
    node["domain"]["scene"] = {"walls.0.distance": 0.2067}
    msg = (r"transfer.session_variation varies arena.walls.0.distance, which the domain 'calibrated' fixes by its "
           r"scene \(walls.0.distance = 0.2067\): remove one of them")
    with pytest.raises(ValueError, match=msg):
        check_variation(node, VAR)
    with pytest.raises(ValueError, match=msg):
        vary_session(node, VAR, 0)
    # without the wall in the variation, the scene is applied (the start heading still varies)
    only_yaw = VAR[:1]
    face, _ = _wall(vary_session(node, only_yaw, 0))
    assert face == pytest.approx(0.2067, abs=1e-9)


def test_the_conflict_stops_the_transfer_run_at_start_up(compose, tmp_path):
    from transfer.config import adviser_plan

    over = ["+sim.domain.scene={walls.0.distance: 0.2067}", f"paths.root={tmp_path}"]
    cfg = compose("experiment=lightbump_transfer", "adviser=frozen", *over)
    with pytest.raises(ValueError, match=r"session_variation varies arena.walls.0.distance, which the domain "
                                         r"'nominal' fixes by its scene"):
        adviser_plan(cfg)
    # either one alone is fine
    assert adviser_plan(compose("experiment=lightbump_transfer", "adviser=frozen", f"paths.root={tmp_path}")).sim
    ok = compose("experiment=lightbump_transfer", "adviser=frozen", *over,
                 "transfer.session_variation=[{path: arena.robot_start.yaw_deg, low: 0, high: 360}]")
    assert adviser_plan(ok).sim["domain"]["scene"] == {"walls.0.distance": 0.2067}
    # an arm without a simulator has nothing to check
    assert adviser_plan(compose("experiment=lightbump_transfer", "adviser=none", *over)).sim is None


SHIPPED_CALIBRATED = sorted(p.stem for p in (Path(__file__).resolve().parents[1] / "conf/sim/domain").glob("calibrated*.yaml"))


@pytest.mark.parametrize("domain", SHIPPED_CALIBRATED)
def test_the_shipped_calibrated_domains_compose_with_the_default_variation(compose, tmp_path, domain):
    from transfer.config import adviser_plan

    cfg = compose("experiment=lightbump_transfer", "adviser=frozen", f"sim/domain={domain}", f"paths.root={tmp_path}")
    plan = adviser_plan(cfg)
    assert plan.variation and any(v.path == "arena.walls.0.distance" for v in plan.variation)
    _, dist = _drawn(7, VAR)
    face, _ = _wall(vary_session(plan.sim, VAR, 7))
    assert face == pytest.approx(dist, abs=1e-9)


def test_scene_fit_is_recorded_not_applied_and_is_checked(compose):
    node = _node(compose)
    fit = {"walls.0.distance": {"per_log": {"a.txt": 0.21, "b.txt": 0.27}, "range": [0.21, 0.27]}}
    node["domain"]["scene_fit"] = fit
    cfg = load(node)
    assert cfg.domain.scene_fit["walls.0.distance"].per_log == {"a.txt": 0.21, "b.txt": 0.27}
    assert _wall(node)[0] == pytest.approx(0.19)  # the arena's own wall: scene_fit is informational
    check_variation(node, VAR)  # and it is no conflict
    bad = copy.deepcopy(node)
    bad["domain"]["scene_fit"] = {"walls.3.distance": fit["walls.0.distance"]}
    with pytest.raises(ConfigError, match=r"domain.scene_fit.walls.3.distance: arena 'wall' has no setting"):
        load(bad)
    bad["domain"]["scene_fit"] = {"walls.0.distance": {"per_log": {"a.txt": 0.3}, "range": [0.21, 0.27]}}
    with pytest.raises(ConfigError, match=r"domain.scene_fit.walls.0.distance.per_log: values \{'a.txt': 0.3\} lie "
                                          r"outside the range"):
        load(bad)
    bad["domain"]["scene_fit"] = {"walls.0.distance": {"per_log": {"a.txt": 0.3}, "range": [0.3]}}
    with pytest.raises(ConfigError, match=r"domain.scene_fit.walls.0.distance.range: expected \[low, high\]"):
        load(bad)
