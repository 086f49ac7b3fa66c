"""CSV logs: canonical round trip, config-driven mappings, and the real Clemson Roomba files."""

import numpy as np
import pandas as pd
import pytest
from logs_tables import CLEMSON_FILES, needs_clemson, random_table

from irobot.logs import load_log, save_log
from irobot.logs.derive import MM_PER_COUNT, unwrap_counter, wheel_speed_from_counts, wrap_counter
from irobot.logs.mapping import load_mapping
from irobot.logs.schema import LogFormatError, read_parquet


def reference_unwrap(raw, bits=16):
    out, total = [raw[0]], raw[0]
    for prev, cur in zip(raw[:-1], raw[1:]):
        step = cur - prev
        while step >= 2 ** (bits - 1):
            step -= 2 ** bits
        while step < -(2 ** (bits - 1)):
            step += 2 ** bits
        total += step
        out.append(total)
    return out


def test_unwrap_against_reference():
    rng = np.random.default_rng(3)
    true = np.cumsum(rng.integers(-9000, 9000, 500)) - 40000
    raw = wrap_counter(true)
    assert raw.min() >= -32768 and raw.max() <= 32767
    assert unwrap_counter(raw).tolist() == reference_unwrap(raw.tolist())
    unsigned = wrap_counter(true, signed=False)
    np.testing.assert_array_equal(np.diff(unwrap_counter(unsigned)), np.diff(true))


def test_wheel_speed_from_counts():
    t = np.arange(100) * 0.0156
    counts = np.rint(50.0 * t / MM_PER_COUNT)    # 50 mm/s
    speed = wheel_speed_from_counts(t, counts, half_window=4)
    assert abs(np.median(speed) - 50.0) < 1.0
    assert MM_PER_COUNT == pytest.approx(0.4446, abs=1e-4)


@pytest.mark.parametrize("robot", ["create1", "create2"])
def test_canonical_csv_round_trip_exact(tmp_path, robot):
    df = random_table(robot)
    path = save_log(df, tmp_path / "log.csv", metadata={"robot": robot, "notes": "n"})
    back, report = load_log(path)
    pd.testing.assert_frame_equal(back[df.columns], df)
    assert report.metadata["robot"] == robot and report.metadata["notes"] == "n"


def test_canonical_parquet_via_load_log(tmp_path):
    df = random_table("create2")
    path = save_log(df, tmp_path / "log.parquet", metadata={"robot": "create2"})
    back, report = load_log(path)
    pd.testing.assert_frame_equal(back, df)
    assert read_parquet(path)[1]["robot"] == "create2" and report.issues == []


def test_canonical_csv_without_t_header(tmp_path):
    p = tmp_path / "other.csv"
    p.write_text("time,wall\n0,1\n")
    with pytest.raises(LogFormatError, match=r"other\.csv: line 1: expected a header row with column 't'"):
        load_log(p)


MY_LOG = """# robot log of my own script
time_ms;wall;vel_l;vel_r;bumps;enc_l;battery
0;120;0.1;-0.1;3;65530;15.1
15;121;0.1;-0.1;0;2;15.1
30;;0.25;-0.25;2;14;15.0
"""
MY_MAPPING = {
    "name": "mine", "format": "csv", "robot": "create2",
    "options": {
        "delimiter": ";", "header": True, "comment": "#",
        "columns": {"t": "time_ms", "wall_signal": "wall", "requested_left_velocity": "vel_l",
                    "requested_right_velocity": "vel_r", "bumps": "bumps", "left_encoder_counts": "enc_l",
                    "battery_v": 6},
        "units": {"t": "ms", "requested_left_velocity": "m/s", "requested_right_velocity": "m/s"},
        "bit_fields": {"bumps": {"encoding": "integer", "width": 8, "bits": {0: "bump_right", 1: "bump_left"}}},
        "wrap": {"left_encoder_counts": 16},
    },
    "validation": {"policy": {"nan": "interpolate"}},
}


def test_mapping_with_header_units_bits_wrap(tmp_path):
    p = tmp_path / "mine.txt"
    p.write_text(MY_LOG)
    table, report = load_log(p, mapping=MY_MAPPING)
    assert table["t"].tolist() == [0.0, 0.015, 0.03]
    assert table["requested_left_velocity"].tolist() == [100, 100, 250]
    assert table["requested_right_velocity"].tolist() == [-100, -100, -250]
    assert table["bump_right"].tolist() == [True, False, False]
    assert table["bump_left"].tolist() == [True, False, True]
    assert table["left_encoder_counts"].tolist() == [65530, 65538, 65550]   # 65530 -> 2 is +8 counts
    assert table["wall_signal"].tolist() == [120, 121, 121]                  # line 5 empty -> held/interpolated
    assert table["battery_v"].tolist() == [15.1, 15.1, 15.0]
    issue = report.by_kind("nan")[0]
    assert report.row_word == "line" and issue.rows == [5] and issue.action == "interpolated"
    assert "bumps" not in table and report.extra_columns == ["battery_v", "flag_interpolated"]


@pytest.mark.parametrize("text, expect", [
    ("time_ms;wall;vel_l;vel_r;bumps;enc_l;battery\n0;120;0.1;-0.1;3;1;1\n15;121;0.1;3;1\n",
     r"mine\.txt \(mapping 'mine'\): line 3: expected 7 fields, got 5"),
    ("time_ms;wall;vel_l;vel_r;bumps;enc_l;battery\n0;1x0;0.1;-0.1;3;1;1\n",
     r"line 2, column 'wall_signal': expected a number, got '1x0'"),
    ("time_ms;wall;vel_l;vel_r;bumps;enc_l;battery\n0;120;0.1;-0.1;300;1;1\n",
     r"line 2, column 'bumps': expected an integer 0\.\.255, got '300'"),
    ("time_ms;wall;vel_l;vel_r;bumps;enc_l;battery\n0;120;2.0;-0.1;3;1;1\n",
     r"line 2\): expected an integer -500\.\.500 mm/s, got 2000"),
    ("t;wall\n0;1\n", r"column 't' maps to header name 'time_ms'"),
])
def test_mapping_that_does_not_fit(tmp_path, text, expect):
    p = tmp_path / "mine.txt"
    p.write_text(text)
    with pytest.raises(LogFormatError, match=expect):
        load_log(p, mapping=MY_MAPPING)


def test_mapping_errors_name_the_file(tmp_path):
    with pytest.raises(LogFormatError, match="no such mapping"):
        load_mapping("no_such_mapping")
    bad = tmp_path / "bad.yaml"
    bad.write_text("format: csv\nunknown_key: 1\n")
    with pytest.raises(LogFormatError, match=r"bad\.yaml: unknown key\(s\) \['unknown_key'\]"):
        load_mapping(bad)
    p = tmp_path / "x.txt"
    p.write_text("1, 2\n")
    with pytest.raises(LogFormatError, match=r"x\.txt: cannot guess the format from the extension '\.txt'.*"
                                             r"clemson_lightbump"):
        load_log(p)


def test_impossible_units_are_a_clear_error(tmp_path):
    p = tmp_path / "speeds.csv"
    p.write_text("t,left_wheel_speed,right_wheel_speed\n0,0.1,0.1\n0.015,100000,0.2\n")
    mapping = {"name": "speeds", "format": "csv", "options": {"header": True, "columns": None}}
    with pytest.raises(LogFormatError, match=r"speeds\.csv: out_of_range: column 'left_wheel_speed': 1 line\(s\) "
                                             r"\(line 3\): expected a finite number -1000\.\.1000 mm/s"):
        load_log(p, mapping=mapping)


# -- the real Roomba logs ----------------------------------------------------------------------

def _raw_lines(path):
    rows = [line.strip().rstrip(";").split(", ") for line in path.read_text().splitlines() if line.strip()]
    return rows


README_ROWS = {"LightBump_R3_wall_1.txt": 2943, "LightBump_R3_corner_1.txt": 2943, "LightBump_R6_wall_1.txt": 2945,
               "LightBump_R6_wall_2.txt": 2946, "LightBump_R6_corner_1.txt": 2945}


@needs_clemson
@pytest.mark.parametrize("path", CLEMSON_FILES, ids=lambda p: p.stem)
def test_clemson_mapping_on_real_file(path):
    table, report = load_log(path, format="clemson_lightbump")
    raw = _raw_lines(path)
    assert len(table) == len(raw) == README_ROWS[path.name]
    dt = np.diff(table["t"].to_numpy())
    assert 62.0 < 1.0 / np.median(dt) < 66.0                          # ~64 Hz (median step 15.6 ms)
    signals = table[[c for c in table.columns if c.startswith("light_bump_") and c.endswith("_signal")]]
    assert signals.shape[1] == 6 and signals.to_numpy().min() >= 0 and signals.to_numpy().max() <= 4095
    assert (signals.to_numpy() == np.array([[int(v) for v in r[6:12]] for r in raw])).all()
    # independent check: wrap-corrected displacement over the spin (t in 2..45 s) from the raw text
    t = np.array([float(r[0]) for r in raw])
    spin = (t > 2.0) & (t < 45.0)
    first, last = np.flatnonzero(spin)[[0, -1]]
    speeds = {}
    for col, side in ((1, "left"), (2, "right")):
        unwrapped = reference_unwrap([int(r[col]) for r in raw])
        speeds[side] = (unwrapped[last] - unwrapped[first]) * 0.4446 / (t[last] - t[first])
        assert table[f"{side}_encoder_counts"].tolist() == unwrapped
        measured = np.median(table.loc[spin, f"{side}_wheel_speed"])
        assert measured == pytest.approx(speeds[side], rel=0.05)
    # commanded +-50 mm/s; these robots really turn 20-40 % faster (the IMU agrees, below)
    assert 40.0 < speeds["left"] < 75.0 and -75.0 < speeds["right"] < -40.0
    # the Pi's separate IMU: heading rate (deg, clockwise) vs (v_left - v_right) / 235 mm wheel base
    heading = np.unwrap(np.deg2rad([float(r[3]) for r in raw]))
    imu_rate = np.polyfit(t[spin], heading[spin], 1)[0]
    assert (speeds["left"] - speeds["right"]) / 235.0 == pytest.approx(imu_rate, rel=0.03)
    assert np.abs(table.loc[table["t"] < 0.9, ["left_wheel_speed", "right_wheel_speed"]].to_numpy()).max() < 1.0
    # bit fields: binary strings, most significant digit first
    lb = np.array([int(r[5], 2) for r in raw])
    for bit, name in enumerate(["left", "front_left", "center_left", "center_right", "front_right", "right"]):
        assert (table[f"light_bumper_{name}"].to_numpy() == ((lb >> bit) & 1).astype(bool)).all()
    assert report.extra_columns == ["imu_heading_deg"] and not report.changed


@needs_clemson
def test_clemson_wrap_is_unwrapped():
    path = next(p for p in CLEMSON_FILES if p.name == "LightBump_R6_corner_1.txt")
    raw = np.array([int(r[2]) for r in _raw_lines(path)])
    assert np.abs(np.diff(raw)).max() > 60000                              # the file wraps
    table, report = load_log(path, format="clemson_lightbump")
    assert np.abs(np.diff(table["right_encoder_counts"])).max() < 50
    assert any("1 wrap(s)" in n for n in report.notes)


def test_every_mapping_in_conf_real_loads():
    from irobot.logs.mapping import TOP_LEVEL_KEYS, available_mappings

    names = available_mappings()
    assert {"clemson_lightbump", "create_driver", "irobot_create_2_1", "oi_stream"} <= set(names)
    for name in names:
        spec = load_mapping(name)
        assert set(spec) - {"_source"} == set(TOP_LEVEL_KEYS), name
        assert spec["path"] is None or isinstance(spec["path"], str)


NO_TIME_LOG = "120 3\n121 0\n125 2\n130 0\n"
PERIOD_MAPPING = {"name": "periodic", "format": "csv", "robot": "create2",
                  "options": {"delimiter": None, "columns": ["wall_signal", "bumps"], "sample_period_s": 0.015,
                              "bit_fields": {"bumps": {"encoding": "integer", "bits": {0: "bump_right",
                                                                                       1: "bump_left"}}}}}


def test_time_from_a_stated_sample_period(tmp_path):
    p = tmp_path / "no_time.txt"
    p.write_text(NO_TIME_LOG)
    table, report = load_log(p, mapping=PERIOD_MAPPING)
    np.testing.assert_allclose(table["t"], [0.0, 0.015, 0.030, 0.045], rtol=0, atol=1e-12)
    assert table["wall_signal"].tolist() == [120, 121, 125, 130]
    assert table["bump_left"].tolist() == [True, False, True, False]
    assert "time from the stated sample period 15 ms (no time column)" in report.notes
    assert report.metadata["time_source"] == "stated sample period 0.015 s (no time column)"
    assert report.issues == []


@pytest.mark.parametrize("change, expect", [
    ({"sample_period_s": -0.015}, r"options\.sample_period_s: expected a positive number of seconds \(e\.g\. "
                                  r"0\.015\), got -0\.015"),
    ({"sample_period_s": "fast"}, r"options\.sample_period_s: expected a positive number .* got 'fast'"),
    ({"sample_period_s": None}, r"no_time\.txt \(mapping 'periodic'\): the mapping has no 't' column; .*"
                                r"state options\.sample_period_s"),
    ({"columns": ["t", "bumps"]}, r"maps a 't' column and also states options\.sample_period_s"),
])
def test_sample_period_errors(tmp_path, change, expect):
    p = tmp_path / "no_time.txt"
    p.write_text(NO_TIME_LOG)
    mapping = {**PERIOD_MAPPING, "options": {**PERIOD_MAPPING["options"], **change}}
    with pytest.raises(LogFormatError, match=expect):
        load_log(p, mapping=mapping)


@pytest.mark.parametrize("text, expect", [
    ("- a\n- list\n", r"bad\.yaml: expected a mapping of keys .*, got a list"),
    ("format: [csv\n", r"bad\.yaml: not valid YAML"),
    ("", r"bad\.yaml: the mapping file is empty"),
    ("format: csv\noptions: [1, 2]\n", r"bad\.yaml: key 'options' must be a mapping of settings, got list"),
    ("format: csv\nvalidation: strict\n", r"bad\.yaml: key 'validation' must be a mapping of settings, got str"),
])
def test_malformed_mapping_file_names_it(tmp_path, text, expect):
    bad = tmp_path / "bad.yaml"
    bad.write_text(text)
    with pytest.raises(LogFormatError, match=expect):
        load_mapping(bad)
    with pytest.raises(LogFormatError, match=r"nope\.yml: no such mapping file"):
        load_mapping(tmp_path / "nope.yml")
