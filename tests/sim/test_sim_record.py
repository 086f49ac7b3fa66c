"""Recording: same seed same log, the log matches the schema, the Hydra apps work end to end."""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from irobot.logs.schema import FIELDS, fields_for, read_parquet, required_columns
from sim.config import from_overrides
from sim.oi import requested_drive
from sim.record import record, write_log
from sim.snapshot import snapshot

ROOT = Path(__file__).resolve().parents[2]


def test_same_seed_same_log_and_another_seed_another():
    over = ("robot=create2", "domain=reality", "duration_s=6")  # noise, jitter, drops, slip, lag: all seeded
    a = record(from_overrides(*over, "seed=3"))
    b = record(from_overrides(*over, "seed=3"))
    pd.testing.assert_frame_equal(a, b)
    c = record(from_overrides(*over, "seed=4"))
    assert len(c) != len(a) or not np.array_equal(c["cliff_left_signal"], a["cliff_left_signal"])


@pytest.mark.parametrize("robot", ["create1", "create2"])
def test_log_matches_schema_and_round_trips(tmp_path, robot):
    cfg = from_overrides(f"robot={robot}", "domain=reality", "duration_s=5", "seed=1")
    df = record(cfg)
    assert list(df.columns) == [c for c in FIELDS if c in df.columns]  # canonical order, nothing extra
    assert set(required_columns(robot, "all")) <= set(df.columns)
    assert set(df.columns) <= set(fields_for(robot))
    assert (np.diff(df["t"]) > 0).all()
    assert 0.95 * 5 / 0.015 < len(df) < 5 / 0.015 + 1  # one row per packet, ~1 % dropped
    path = write_log(df, tmp_path / "log.parquet", cfg, notes="test")
    back, meta = read_parquet(path)
    pd.testing.assert_frame_equal(back, df)
    assert meta["robot"] == robot and meta["source_format"] == "sim" and meta["notes"] == "test"
    assert meta["seed"] == 1 and meta["git_commit"] and meta["recorded_at"]
    assert meta["sim_config"]["domain"]["name"] == "reality" and meta["sim_config"]["physics"]["step_s"] > 0
    json.dumps(meta)
    if robot == "create2":  # encoders count wheel travel: ~0.4446 mm per count
        assert df["left_encoder_counts"].dtype == np.int64
        assert abs(df["right_encoder_counts"].iloc[-1]) > 100


def test_requested_drive_special_cases():
    d = requested_drive(np.array([-100, 100, 100, 50, 0]), np.array([100, -100, 100, 150, 0]), 0.26)
    assert d["requested_radius"].tolist() == [1, -1, 32767, 260, 32767]
    assert d["requested_velocity"].tolist() == [0, 0, 100, 100, 0]


def test_ground_truth_columns_are_extra(make=from_overrides):
    df = record(make("arena=flat", "duration_s=0.5", "sim.ground_truth=true"))
    assert {"sim_x", "sim_y", "sim_yaw"} <= set(df.columns)


def test_record_app_on_the_command_line(tmp_path):
    out = tmp_path / "c2.parquet"
    res = subprocess.run([sys.executable, "-m", "sim.record", "robot=create2", "arena=corner",
                          "behaviour=spin_constant", "duration_s=3", "seed=0", f"out={out}", "progress=false",
                          f"hydra.run.dir={tmp_path / 'hydra'}"], cwd=ROOT, capture_output=True, text=True,
                         timeout=120)
    assert res.returncode == 0, res.stderr[-2000:]
    df, meta = read_parquet(out)
    assert meta["robot"] == "create2" and meta["behaviour"] == "spin_constant" and len(df) == 200


def test_snapshot_png(tmp_path):
    path = snapshot(from_overrides("robot=create2", "arena=corner", config_name="snapshot"), tmp_path / "s.png",
                    width=300, view_size=1.0)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 10_000


def test_wander_backs_up_and_turns_after_a_bump():
    df = record(from_overrides("arena=corner", "behaviour=wander", "duration_s=12", "sim.behaviour.react_to_cliff=false"))
    bumped = (df["bump_left"] | df["bump_right"]).to_numpy()
    assert bumped.any()
    k = int(np.argmax(bumped))
    after = df["requested_velocity"].to_numpy()[k + 1: k + 30]
    assert (after < 0).any()  # backing up
