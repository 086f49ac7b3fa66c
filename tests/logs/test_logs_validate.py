"""Validation: each kind of problem, each policy, the message naming column and rows, the report."""

import numpy as np
import pandas as pd
import pytest

from irobot.logs.schema import LogFormatError, conform
from irobot.logs.validate import ALLOWED, DEFAULT_POLICY, resolve_policy, validate


def table(n=20, period=0.015):
    rng = np.random.default_rng(1)
    return pd.DataFrame({
        "t": np.arange(n) * period,
        "wall_signal": rng.integers(100, 200, n).astype(float),
        "cliff_left": rng.random(n) < 0.5,
        "distance": rng.integers(-5, 5, n),
    })


def test_clean_table_has_no_issue():
    out, report = validate(table(), robot="create1")
    assert report.issues == [] and not report.changed
    pd.testing.assert_frame_equal(conform(out), conform(table()))
    assert report.counts["rows_in"] == report.counts["rows_out"] == 20


def test_policy_table_and_defaults():
    assert DEFAULT_POLICY == {"missing_column": "error", "nan": "error", "out_of_range": "error",
                              "non_monotonic": "error", "duplicate_timestamp": "error", "gap": "flag",
                              "stuck": "flag"}
    with pytest.raises(ValueError, match="not allowed for 'non_monotonic'"):
        resolve_policy({"non_monotonic": "interpolate"})
    with pytest.raises(ValueError, match="unknown validation kind 'typo'"):
        resolve_policy({"typo": "drop"})
    assert all(p in ("error", "drop", "interpolate", "flag", "clip") for ps in ALLOWED.values() for p in ps)


def test_missing_column_error_and_flag():
    with pytest.raises(LogFormatError, match=r"f\.csv: missing_column: required column\(s\) \['cliff_right_signal'\] "
                                             r"absent for robot 'create1' -> error"):
        validate(table(), robot="create1", required=["cliff_right_signal"], source="f.csv")
    _, report = validate(table(), robot="create1", required=["cliff_right_signal"], policy={"missing_column": "flag"})
    assert report.by_kind("missing_column")[0].action == "flagged"


def _with(df, column, rows, value):
    df = df.copy()
    df[column] = df[column].astype(float if not isinstance(value, str) else object)
    df.loc[rows, column] = value
    return df


def test_nan_error_names_column_and_rows():
    df = _with(table(), "wall_signal", [3, 11], np.nan)
    with pytest.raises(LogFormatError, match=r"nan: column 'wall_signal': 2 row\(s\) \(row 3, 11\): NaN"):
        validate(df)


def test_nan_drop_reports_rows():
    df = _with(table(), "wall_signal", [3, 11], np.nan)
    out, report = validate(df, policy={"nan": "drop"})
    assert len(out) == 18 and report.counts["rows_out"] == 18
    issue = report.by_kind("nan")[0]
    assert (issue.column, issue.count, issue.rows, issue.action) == ("wall_signal", 2, [3, 11], "dropped")
    assert 3 * 0.015 not in out["t"].tolist()


def test_nan_interpolate_linear_in_time_and_marks_rows():
    df = table()
    truth = df["wall_signal"].to_numpy().copy()
    df = _with(df, "wall_signal", [5], np.nan)
    df.loc[5, "t"] = df.loc[4, "t"] + 0.25 * (df.loc[6, "t"] - df.loc[4, "t"])   # off-centre time
    out, report = validate(df, policy={"nan": "interpolate"}, gap_periods=None)
    expected = np.rint(truth[4] + 0.25 * (truth[6] - truth[4]))
    assert out.loc[5, "wall_signal"] == expected
    assert out["flag_interpolated"].tolist() == [i == 5 for i in range(20)]
    assert report.by_kind("nan")[0].action == "interpolated" and report.changed


def test_unparseable_text_is_reported_as_nan_kind():
    df = _with(table(), "wall_signal", [2], "n/a")
    with pytest.raises(LogFormatError, match=r"column 'wall_signal': 1 row\(s\) \(row 2\): not a number"):
        validate(df)


@pytest.mark.parametrize("policy, expect_rows, expect_value", [("drop", 19, None), ("clip", 20, 4095),
                                                                ("interpolate", 20, "neighbours")])
def test_out_of_range_policies(policy, expect_rows, expect_value):
    df = _with(table(), "wall_signal", [7], 5000)
    with pytest.raises(LogFormatError, match=r"out_of_range: column 'wall_signal': 1 row\(s\) \(row 7\): expected "
                                             r"an integer 0\.\.4095, got 5000\.\.5000 -> error"):
        validate(df)
    out, report = validate(df, policy={"out_of_range": policy})
    assert len(out) == expect_rows and report.by_kind("out_of_range")[0].rows == [7]
    if expect_value == 4095:
        assert out.loc[7, "wall_signal"] == 4095
    elif expect_value == "neighbours":
        assert out.loc[7, "wall_signal"] == np.rint((df.loc[6, "wall_signal"] + df.loc[8, "wall_signal"]) / 2)


def test_impossible_wheel_speed_is_an_error():
    df = table().assign(left_wheel_speed=1e5)
    with pytest.raises(LogFormatError, match=r"column 'left_wheel_speed': 20 row\(s\).*-1000\.\.1000 mm/s, got 100000"):
        validate(df)


def test_non_monotonic_time():
    df = table()
    df.loc[9, "t"] = 0.05
    with pytest.raises(LogFormatError, match=r"non_monotonic: column 't': 1 row\(s\) \(row 9\): time goes backwards"):
        validate(df)
    out, report = validate(df, policy={"non_monotonic": "drop"})
    assert len(out) == 19 and report.by_kind("non_monotonic")[0].action == "dropped"


def test_duplicate_timestamps_drop_and_interpolate():
    df = table()
    df.loc[[5, 6], "t"] = df.loc[4, "t"] + 0.015   # rows 4..6 read in one host chunk: 5 and 6 share a time
    df.loc[6, "t"] = df.loc[5, "t"]
    with pytest.raises(LogFormatError, match=r"duplicate_timestamp: column 't': 1 row\(s\) \(row 6\)"):
        validate(df)
    out, _ = validate(df, policy={"duplicate_timestamp": "drop"})
    assert len(out) == 19
    out, report = validate(df, policy={"duplicate_timestamp": "interpolate"})
    # the run {5, 6} at time T is spread evenly between the previous time (row 4) and T
    t4, T = df.loc[4, "t"], df.loc[5, "t"]
    np.testing.assert_allclose(out.loc[5:6, "t"], [t4 + (T - t4) / 2, T])
    assert np.all(np.diff(out["t"]) > 0) and out["flag_interpolated"].sum() == 1


def test_gap_flag_error_interpolate():
    df = table().drop(index=range(8, 14)).reset_index(drop=True)   # 7 periods missing after row 7
    out, report = validate(df, period=0.015)
    issue = report.by_kind("gap")[0]
    assert issue.rows == [8] and "longest 105 ms" in issue.detail and issue.action == "flagged"
    assert out["flag_gap"].tolist() == [i == 8 for i in range(len(df))]
    with pytest.raises(LogFormatError, match=r"gap: column 't': 1 row\(s\) \(row 8\): time step longer than 4 x 15 ms"):
        validate(df, period=0.015, policy={"gap": "error"})
    out, report = validate(df, period=0.015, policy={"gap": "interpolate"})
    assert len(out) == 20 and out["flag_interpolated"].sum() == 6
    np.testing.assert_allclose(np.diff(out["t"]), 0.015)
    assert "6 row(s) inserted" in report.by_kind("gap")[0].detail


def test_stuck_signal():
    df = table(n=200)
    df.loc[50:150, "wall_signal"] = 123.0      # 100 steps of 15 ms = 1.5 s at one value
    out, report = validate(df, stuck_s=1.0)
    issue = report.by_kind("stuck")[0]
    assert issue.column == "wall_signal" and issue.count == 101 and issue.rows[0] == 50
    assert out["flag_stuck"].sum() == 101
    with pytest.raises(LogFormatError, match=r"stuck: column 'wall_signal': 101 row\(s\).*value 123"):
        validate(df, stuck_s=1.0, policy={"stuck": "error"})
    zeros = df.assign(wall_signal=0.0)          # 0 = nothing seen, not a stuck sensor
    assert validate(zeros, stuck_s=1.0)[1].by_kind("stuck") == []


def test_inspect_mode_collects_every_kind_without_raising():
    df = _with(table(40), "wall_signal", [3], np.nan)
    df.loc[10, "distance"] = 40000
    df.loc[20, "t"] = df.loc[19, "t"]
    df = df.drop(index=range(30, 36)).reset_index(drop=True)
    out, report = validate(df, raise_errors=False, period=0.015)
    kinds = [i.kind for i in report.issues]
    assert kinds == ["nan", "out_of_range", "duplicate_timestamp", "gap"]
    assert [i.action for i in report.issues] == ["error", "error", "error", "flagged"]
    assert len(out) == len(df) - 3 and conform(out) is not None


def test_row_labels_are_source_lines():
    df = _with(table(), "wall_signal", [4], np.nan)
    with pytest.raises(LogFormatError, match=r"1 line\(s\) \(line 7\)"):
        validate(df, row_labels=np.arange(20) + 3, row_word="line")
