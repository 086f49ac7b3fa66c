"""The command line: --help, inspect (text and plot), convert between formats, errors."""

import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from logs_tables import CLEMSON_FILES, PROJECT_ROOT, needs_clemson, random_table

from irobot.logs import load_log, save_log
from irobot.logs.schema import conform
from transfer.logs.__main__ import main


def test_help_runs_as_module():
    out = subprocess.run([sys.executable, "-m", "transfer.logs", "--help"], cwd=PROJECT_ROOT, capture_output=True,
                         text=True, check=True).stdout
    assert "inspect" in out and "convert" in out
    out = subprocess.run([sys.executable, "-m", "transfer.logs", "convert", "--help"], cwd=PROJECT_ROOT,
                         capture_output=True, text=True, check=True).stdout
    assert "clemson_lightbump" in out and "--to" in out


def test_inspect_prints_timing_stats_problems_and_plots(tmp_path, capsys):
    df = random_table("create1", n=400)
    df = df.drop(index=range(100, 110)).reset_index(drop=True)      # a 165 ms gap
    path = save_log(df, tmp_path / "log.parquet", metadata={"robot": "create1"})
    png = tmp_path / "plot.png"
    assert main(["inspect", str(path), "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    assert "rows:      390" in out and "rate:      66.67 Hz (median step 15.000 ms)" in out
    assert "duration:  5.985 s" in out and "max 165.000 ms" in out
    assert "wall_signal" in out and "cliff_left" in out
    assert "problems (1):" in out and "gap: column 't': 1 row(s) (row 100)" in out
    assert png.read_bytes()[:4] == b"\x89PNG"


def test_inspect_lists_error_problems_and_exits_1(tmp_path, capsys):
    p = tmp_path / "bad.csv"
    p.write_text("t,wall_signal\n0,1\n0.015,9999\n0.015,3\n0.045,4\n")
    assert main(["inspect", str(p)]) == 1
    out = capsys.readouterr().out
    assert "out_of_range: column 'wall_signal': 1 line(s) (line 3): expected an integer 0..4095" in out
    assert "problems (1):" in out


@pytest.mark.parametrize("ext", [".oi", ".bag", ".csv", ".parquet"])
def test_convert_between_formats(tmp_path, capsys, ext):
    df = random_table("create2", n=120, derived=False)
    df["requested_left_velocity"] = 50
    df["requested_right_velocity"] = -50
    df = conform(df, robot="create2")
    src = save_log(df, tmp_path / "src.parquet", metadata={"robot": "create2"})
    out = tmp_path / f"out{ext}"
    assert main(["convert", str(src), str(out)]) == 0
    assert "120 rows" in capsys.readouterr().out
    back, _ = load_log(out)
    common = [c for c in df.columns if c in back.columns]
    assert len(common) >= 12
    pd.testing.assert_frame_equal(back[common], df[common])


def test_convert_error_names_file(tmp_path, capsys):
    p = tmp_path / "nothing.oi"
    p.write_bytes(b"\x00" * 50)
    assert main(["convert", str(p), str(tmp_path / "o.parquet")]) == 2
    assert "nothing.oi: no valid Open Interface stream frame" in capsys.readouterr().err
    assert main(["inspect", str(tmp_path / "missing.parquet")]) == 2
    assert "missing.parquet: no such file" in capsys.readouterr().err


@needs_clemson
def test_inspect_and_convert_real_roomba_log(tmp_path, capsys):
    path = CLEMSON_FILES[0]
    assert main(["inspect", "--format", "clemson_lightbump", str(path)]) == 0
    out = capsys.readouterr().out
    assert "robot create2" in out and "rows:      2943" in out and "64.0" in out
    assert "light_bump_front_left_signal" in out and "problems: none found" in out
    dest = tmp_path / "roomba.bag"
    assert main(["convert", "--format", "clemson_lightbump", str(path), str(dest)]) == 0
    table, _ = load_log(dest)
    original, _ = load_log(path, format="clemson_lightbump")
    assert (table["light_bump_center_left_signal"].to_numpy() == original["light_bump_center_left_signal"]).all()
    np.testing.assert_allclose(table["t"], original["t"], rtol=0, atol=1e-9)   # ns stamps


MAPPING_FILE = """# my own log layout, kept outside conf/real
name: my_layout
format: csv
path: null          # the experiment app needs the key to accept real.path=...
robot: create2
options:
  delimiter: null
  columns: [wall_signal, light_bump_left_signal]
  sample_period_s: 0.015
"""


def test_format_takes_a_mapping_file_from_anywhere(tmp_path, capsys):
    mapping = tmp_path / "elsewhere" / "my_layout.yaml"
    mapping.parent.mkdir()
    mapping.write_text(MAPPING_FILE)
    log = tmp_path / "run.txt"
    log.write_text("".join(f"{100 + i % 7} {2000 - i}\n" for i in range(200)))
    assert main(["inspect", "--format", str(mapping), str(log)]) == 0
    out = capsys.readouterr().out
    assert "(source_format csv mapping my_layout); robot create2" in out
    assert "rows:      200" in out and "rate:      66.67 Hz (median step 15.000 ms)" in out
    assert "  - time from the stated sample period 15 ms (no time column)" in out
    assert "problems: none found" in out
    dest = tmp_path / "run.parquet"
    assert main(["convert", "--format", str(mapping), str(log), str(dest)]) == 0
    assert "time from the stated sample period 15 ms" in capsys.readouterr().out
    back, report = load_log(dest)
    assert back["light_bump_left_signal"].tolist() == [2000 - i for i in range(200)]
    assert report.metadata["time_source"] == "stated sample period 0.015 s (no time column)"


def test_missing_or_malformed_mapping_file_is_a_clear_error(tmp_path, capsys):
    log = tmp_path / "run.txt"
    log.write_text("1 2\n")
    assert main(["inspect", "--format", str(tmp_path / "missing.yaml"), str(log)]) == 2
    assert f"{tmp_path / 'missing.yaml'}: no such mapping file" in capsys.readouterr().err
    bad = tmp_path / "bad.yaml"
    bad.write_text("format: csv\noptions: {columns: [wall_signal], sample_period_s: 0.015, delimiter: null}\n"
                   "colums: typo\n")
    assert main(["convert", "--format", str(bad), str(log), str(tmp_path / "o.parquet")]) == 2
    assert f"{bad}: unknown key(s) ['colums']" in capsys.readouterr().err


def test_experiment_reads_a_mapping_from_a_hydra_search_path(compose, tmp_path):
    """What the README documents: DIR/real/<name>.yaml, hydra.searchpath=[file://DIR], real=<name>."""
    from transfer.experiments.transfer import load_real

    (tmp_path / "myconf" / "real").mkdir(parents=True)
    (tmp_path / "myconf" / "real" / "my_layout.yaml").write_text(MAPPING_FILE)
    log = tmp_path / "run.txt"
    log.write_text("".join(f"{100 + i % 7} {2000 - i}\n" for i in range(50)))
    cfg = compose("experiment=lightbump_transfer", f"hydra.searchpath=[file://{tmp_path / 'myconf'}]",
                  "real=my_layout", f"real.path={log}")
    assert cfg.real.options.sample_period_s == 0.015
    table, report, path = load_real(cfg)
    assert path == log and len(table) == 50
    assert "time from the stated sample period 15 ms (no time column)" in report.notes
