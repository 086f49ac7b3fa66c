"""experiment=reflex_control_motion, reflex_control_motion_wheels and reflex_control_wheels (issue 26, item 4): the
drive command in effect (requested wheel velocities) is among the reflex's features, coded as the tile coder's
arithmetic says; each _wheels variant changes the advisers' simulator wheels to the calibration's and nothing else."""
from __future__ import annotations

import numpy as np
import pandas as pd
from omegaconf import OmegaConf

from irobot.logs.schema import fields_for
from irobot.paths import conf_dir
from transfer.config.resolve import adviser_plan, transfer_inputs
from transfer.experiments.reflex_control import compose_config
from transfer.sim2real.questions import question_table
from transfer.sim2real.training import adviser_topology

LIGHT = ["light_bump_left_signal", "light_bump_front_left_signal", "light_bump_center_left_signal",
         "light_bump_center_right_signal", "light_bump_front_right_signal", "light_bump_right_signal"]
DRIVE = ["requested_left_velocity", "requested_right_velocity"]


def _table(n: int, **cols) -> pd.DataFrame:
    base = {"t": np.arange(n) * 0.015, "bump_left": np.zeros(n, bool), "bump_right": np.zeros(n, bool),
            "action": np.zeros(n, np.int64), "mu": np.full(n, 0.95)}
    base.update({c: np.full(n, 300) for c in LIGHT})
    base.update({c: np.full(n, 200) for c in DRIVE})
    base.update(cols)
    return pd.DataFrame(base)


def test_the_drive_command_is_coded_alone_and_with_every_light_bump():
    """Two packets equal but for one wheel's command, 200 against -100 mm/s (more than a tile apart: 8 tiles over the
    schema's [-500, 500] are 125 mm/s wide), differ in exactly that wheel's features: its own tiling and its six
    pairs with the light bumps, one active tile each per tiling (4), so 2 x 4 x 7 indices in the symmetric
    difference; a change of a light bump touches none of the other light bumps' own codes."""
    cfg = compose_config(["experiment=reflex_control_motion", "adviser=warm_start"])
    inputs, plan = transfer_inputs(cfg), adviser_plan(cfg)
    tiles = {s.name: s for s in inputs.features.signals}
    assert set(DRIVE) <= set(tiles) and all(tiles[c].high == 1000 for c in LIGHT)
    assert all([c, w] in inputs.features.pairs for c in LIGHT for w in DRIVE)
    assert int(cfg.transfer.features.tilings) == 4 and int(cfg.transfer.features.tiles) == 8
    left = np.array([200, -100])
    table, ranges = question_table(_table(2, requested_left_velocity=left), inputs.questions, inputs.features,
                                   "test")
    spec = adviser_topology(inputs, plan, [table], ranges).specs[0]
    a = spec.encode_table(table)
    assert len(set(a[0]) ^ set(a[1])) == 2 * 4 * 7
    right = np.array([200, -100])
    table2, _ = question_table(_table(2, requested_right_velocity=right), inputs.questions, inputs.features, "test")
    b = spec.encode_table(table2)
    assert len(set(b[0]) ^ set(b[1])) == 2 * 4 * 7 and (set(a[1]) - set(a[0])).isdisjoint(set(b[1]) - set(b[0]))


def test_the_drive_command_is_in_every_stream():
    """What the YAML says: packets 41 and 42 of the Open Interface, read by the logs' schema."""
    by_name = fields_for("create2")
    assert by_name["requested_right_velocity"].packet == 41 and by_name["requested_left_velocity"].packet == 42


def test_the_wheels_variant_changes_only_the_advisers_wheels():
    motion = compose_config(["experiment=reflex_control_motion", "adviser=warm_start"])
    wheels = compose_config(["experiment=reflex_control_motion_wheels", "adviser=warm_start"])
    calibrated = OmegaConf.load(conf_dir() / "sim" / "domain" / "calibrated.yaml")
    for side in ("left", "right"):
        key = f"speed_gain_{side}"
        assert wheels.sim.domain.wheels[key] == calibrated.wheels[key] != motion.sim.domain.wheels[key]
    a = OmegaConf.to_container(motion, resolve=True)
    b = OmegaConf.to_container(wheels, resolve=True)
    for cfg in (a, b):
        for side in ("left", "right"):
            del cfg["sim"]["domain"]["wheels"][f"speed_gain_{side}"]
        del cfg["sim"]["domain"]["name"]
        cfg["experiment"].pop("description")
    assert a == b
    assert OmegaConf.to_container(wheels.control.domain) == OmegaConf.to_container(motion.control.domain)
    assert adviser_plan(wheels).sim_domain == "nominal_calibrated_wheels"


def test_reflex_control_wheels_is_the_near_control_with_the_calibrated_wheels():
    """The near features exactly as the control's command-line overrides give them, the calibration's wheels."""
    near = [f"transfer.features.signals.{i}.high=1000" for i in range(6)]
    control = compose_config(["experiment=reflex_control", "adviser=warm_start"] + near)
    cell = compose_config(["experiment=reflex_control_wheels", "adviser=warm_start"])
    calibrated = OmegaConf.load(conf_dir() / "sim" / "domain" / "calibrated.yaml")
    assert OmegaConf.to_container(cell.transfer) == OmegaConf.to_container(control.transfer)
    assert all(cell.sim.domain.wheels[k] == calibrated.wheels[k] for k in ("speed_gain_left", "speed_gain_right"))
    a, b = (OmegaConf.to_container(c.sim.domain, resolve=True) for c in (control, cell))
    for d in (a, b):
        d.pop("name"), d["wheels"].pop("speed_gain_left"), d["wheels"].pop("speed_gain_right")
    assert a == b
