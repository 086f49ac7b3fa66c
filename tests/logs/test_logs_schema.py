"""The robot-log schema: field table against the OI spec, conform() checks, Parquet round trip."""

import json

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

from irobot.logs.schema import (
    FIELDS,
    METADATA_KEY,
    Field,
    LogFormatError,
    conform,
    extra_columns,
    fields_for,
    read_parquet,
    required_columns,
    write_parquet,
)

# Packet ids written out by hand from the Create / Create 2 OI manuals (not read from the code).
SPEC_PACKETS = {
    "bump_right": 7, "bump_left": 7, "wheel_drop_right": 7, "wheel_drop_left": 7, "wheel_drop_caster": 7,
    "cliff_left": 9, "cliff_front_left": 10, "cliff_front_right": 11, "cliff_right": 12,
    "distance": 19, "angle": 20, "wall_signal": 27,
    "cliff_left_signal": 28, "cliff_front_left_signal": 29, "cliff_front_right_signal": 30,
    "cliff_right_signal": 31, "requested_velocity": 39, "requested_radius": 40,
    "requested_right_velocity": 41, "requested_left_velocity": 42,
    "left_encoder_counts": 43, "right_encoder_counts": 44,
    "light_bumper_left": 45, "light_bumper_front_left": 45, "light_bumper_center_left": 45,
    "light_bumper_center_right": 45, "light_bumper_front_right": 45, "light_bumper_right": 45,
    "light_bump_left_signal": 46, "light_bump_front_left_signal": 47, "light_bump_center_left_signal": 48,
    "light_bump_center_right_signal": 49, "light_bump_front_right_signal": 50, "light_bump_right_signal": 51,
}
CREATE2_ONLY = {n for n, p in SPEC_PACKETS.items() if p >= 43}


def test_field_table_matches_spec():
    assert {n for n, f in FIELDS.items() if f.packet is not None} == set(SPEC_PACKETS)
    for name, packet in SPEC_PACKETS.items():
        f = FIELDS[name]
        assert isinstance(f, Field) and f.packet == packet, name
        assert ("create1" in f.robots) == (name not in CREATE2_ONLY), name
        assert "create2" in f.robots
    assert FIELDS["t"].dtype == "float64"
    assert FIELDS["left_wheel_speed"].derived and FIELDS["right_wheel_speed"].unit == "mm/s"
    for n in ("wall_signal", "cliff_left_signal", "light_bump_right_signal"):
        assert (FIELDS[n].low, FIELDS[n].high) == (0, 4095)
    for n in ("requested_velocity", "requested_left_velocity", "requested_right_velocity"):
        assert (FIELDS[n].low, FIELDS[n].high) == (-500, 500)
    assert [FIELDS[n].bit for n in ("bump_right", "bump_left", "wheel_drop_right",
                                    "wheel_drop_left", "wheel_drop_caster")] == [0, 1, 2, 3, 4]
    assert [FIELDS[f"light_bumper_{s}"].bit for s in
            ("left", "front_left", "center_left", "center_right", "front_right", "right")] == list(range(6))


def test_required_columns_depend_on_robot_and_consumer():
    assert required_columns("create2") == ("t",)
    assert required_columns("create2", ["light_bump_left_signal"]) == ("t", "light_bump_left_signal")
    all_c1 = required_columns("create1", "all")
    assert "cliff_left_signal" in all_c1 and "left_encoder_counts" not in all_c1
    assert "left_wheel_speed" not in all_c1
    with pytest.raises(ValueError, match="create1"):
        required_columns("create1", ["light_bump_left_signal"])
    assert set(fields_for("create1")) < set(fields_for("create2"))


def _table(n=5):
    return pd.DataFrame({
        "t": np.arange(n) * 0.015,
        "bump_left": [0, 1, 0, 0, 1][:n],
        "wall_signal": [0, 10, 4095, 3, 7][:n],
        "requested_velocity": [-500.0, 0.0, 100.0, 500.0, 1.0][:n],
        "my_extra": ["a", "b", "c", "d", "e"][:n],
    })


def test_conform_casts_and_keeps_extras():
    out = conform(_table(), robot="create1")
    assert out["bump_left"].dtype == bool and out["wall_signal"].dtype == np.uint16
    assert out["requested_velocity"].dtype == np.int16
    assert out["requested_velocity"].tolist() == [-500, 0, 100, 500, 1]
    assert list(out.columns) == ["t", "bump_left", "wall_signal", "requested_velocity", "my_extra"]
    assert extra_columns(out) == ["my_extra"]


@pytest.mark.parametrize("column, value, row, expect", [
    ("wall_signal", 5000, 2, r"row 2, column 'wall_signal': expected an integer 0\.\.4095"),
    ("requested_velocity", 501, 3, r"row 3, column 'requested_velocity'.*-500\.\.500 mm/s"),
    ("bump_left", 2, 1, r"row 1, column 'bump_left': expected a boolean"),
    ("wall_signal", np.nan, 4, r"row 4, column 'wall_signal'.*nan"),
    ("requested_velocity", 1.5, 0, r"row 0, column 'requested_velocity'.*non-integral"),
    ("t", 0.0, 3, r"row 3, column 't': expected strictly increasing"),
])
def test_conform_names_column_and_row(column, value, row, expect):
    df = _table()
    df[column] = df[column].astype(float)
    df.loc[row, column] = value
    with pytest.raises(LogFormatError, match=expect):
        conform(df, source="x.csv")
    with pytest.raises(ValueError, match="^x.csv: "):
        conform(df, source="x.csv")


def test_conform_required_and_foreign_columns():
    with pytest.raises(LogFormatError, match="missing required column.*cliff_left_signal"):
        conform(_table(), robot="create1", required=["cliff_left_signal"])
    df = _table().assign(light_bump_left_signal=1)
    with pytest.raises(LogFormatError, match="light_bump_left_signal.*create1"):
        conform(df, robot="create1")
    conform(df, robot="create2")
    with pytest.raises(LogFormatError, match="missing required column.*'t'"):
        conform(_table().drop(columns="t"))
    with pytest.raises(LogFormatError, match="row 1, column 'wall_signal'.*'x'"):
        conform(_table().assign(wall_signal=["1", "x", "2", "3", "4"]))


def test_parquet_round_trip_is_exact(tmp_path):
    df = conform(_table(), robot="create1")
    meta = {"robot": "create1", "source_format": "sim", "seed": 3, "sim": {"arena": "tape_floor"}}
    path = write_parquet(df, tmp_path / "a" / "log.parquet", meta)
    back, meta_back = read_parquet(path)
    pd.testing.assert_frame_equal(back, df)
    assert meta_back["seed"] == 3 and meta_back["sim"] == {"arena": "tape_floor"}
    assert meta_back["notes"] is None and "recorded_at" in meta_back
    # the metadata is one JSON document under one key of the Parquet schema metadata
    raw = pq.read_schema(path).metadata[METADATA_KEY]
    assert json.loads(raw)["robot"] == "create1"


def test_write_parquet_refuses_bad_table(tmp_path):
    df = _table()
    df.loc[1, "wall_signal"] = 9999
    with pytest.raises(LogFormatError, match=r"bad\.parquet: row 1, column 'wall_signal'"):
        write_parquet(df, tmp_path / "bad.parquet", {"robot": "create1"})


def test_read_parquet_rejects_garbage(tmp_path):
    p = tmp_path / "junk.parquet"
    p.write_bytes(b"not parquet at all")
    with pytest.raises(LogFormatError, match="junk.parquet: not a readable Parquet"):
        read_parquet(p)
