"""Hostile inputs (issue 6, section 5): one table, one row per input a user could plausibly point the framework at.

Each row names the input, builds it in ``tmp_path``, feeds it to the public entry point a user would call
(``transfer.logs.load_log``, ``transfer.sim2real.adviser_store.load_adviser``, ``Adviser.check_signals``, ``gvf.topology.Topology``,
Hydra's compose of the real config tree, the app's ``transfer.experiments.run``) and states the exact outcome: the
exception type (exactly that type, not a subclass) and a regex of its message -- ``<tmp>`` stands for the test's
``tmp_path``, so a row checks that the message names the file -- plus, where the library wraps an error, the type and
message of its cause.  The few inputs that must be accepted say what the result is instead.
"""
from __future__ import annotations

import io
import json
import pickle
import re
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from conftest import ROOT
from hydra.errors import ConfigCompositionException, MissingConfigException
from logs.logs_tables import random_table
from omegaconf.errors import ConfigAttributeError, ValidationError

from gvf.advisers import Adviser, AdviserError
from gvf.features import FeatureSpec, MissingSignalError, SignalRange
from gvf.learners import Horde, gamma_from_steps
from gvf.topology import FeaturesDef, FeatureSignal, GroupDef, LayerDef, Topology, TopologyError
from irobot.logs import LogFormatError, load_log, save_log
from irobot.logs.derive import wrap_counter
from transfer.config import ConfigError
from transfer.sim2real.adviser_store import load_adviser

SHIPPED = ROOT / "real_logs" / "create1_spin_reality.parquet"
#: the mappings in conf/real and the learner options in conf/learner, as the messages list them
MAPPINGS = sorted(p.stem for p in (ROOT / "conf" / "real").glob("*.yaml"))
LEARNERS = sorted(p.stem for p in (ROOT / "conf" / "learner").glob("*.yaml"))
SHIPPED_COLUMNS = ['t', 'bump_right', 'bump_left', 'wheel_drop_right', 'wheel_drop_left', 'wheel_drop_caster',
                   'cliff_left', 'cliff_front_left', 'cliff_front_right', 'cliff_right', 'distance', 'angle',
                   'wall_signal', 'cliff_left_signal', 'cliff_front_left_signal', 'cliff_front_right_signal',
                   'cliff_right_signal', 'requested_velocity', 'requested_radius', 'requested_right_velocity',
                   'requested_left_velocity', 'left_wheel_speed', 'right_wheel_speed']
LIGHT_BUMPS = ['light_bump_center_left_signal', 'light_bump_center_right_signal', 'light_bump_front_left_signal',
               'light_bump_front_right_signal', 'light_bump_left_signal', 'light_bump_right_signal']


# --------------------------------------------------------------------------------------------- input builders
def _file(path: Path, data: bytes | str) -> Path:
    """Write ``data`` (bytes or text) to ``path``; return the path."""
    path.write_bytes(data) if isinstance(data, bytes) else path.write_text(data)
    return path


def _zip(path: Path, member: str, data: bytes) -> Path:
    """An .npz-like archive holding one member."""
    with zipfile.ZipFile(path, "w") as z:
        z.writestr(member, data)
    return path


def _shipped(n: int | None = None) -> pd.DataFrame:
    table, _ = load_log(SHIPPED)
    return table if n is None else table.iloc[:n].reset_index(drop=True)


def _raw_parquet(df: pd.DataFrame, path: Path) -> Path:
    """A Parquet file as a user's own script would write it: pyarrow, no schema check on the way out."""
    pq.write_table(pa.Table.from_pandas(df, preserve_index=False), path)
    return path


def _csv_lines(tmp: Path, n: int = 50) -> list[str]:
    """A valid canonical CSV of the first ``n`` rows of the shipped log, as lines (1: metadata, 2: header)."""
    return save_log(_shipped(n), tmp / "good.csv", metadata={"robot": "create1"}).read_text().split("\n")


def _csv_with(tmp: Path, name: str, edit: Callable[[list[str], list[str]], list[str]], line: int = 6) -> Path:
    """The canonical CSV with file line ``line`` (1-based) replaced by ``edit(header fields, its fields)``."""
    lines = _csv_lines(tmp)
    header = lines[1].split(",")
    lines[line - 1] = ",".join(edit(header, lines[line - 1].split(",")))
    path = tmp / name
    path.write_text("\n".join(lines))
    return path


def _set(column: str, value: str):
    return lambda header, fields: [value if h == column else f for h, f in zip(header, fields)]


def _clemson_lines(n: int = 200) -> list[str]:
    """Lines of the RoombaCI light-bump logs (conf/real/clemson_lightbump.yaml): t, left/right encoder counts (16-bit,
    wrapping), IMU heading, packet 7 and packet 45 as binary strings, the six light-bump signals; ';' ends a record.
    Values from the shared random Create 2 table; encoders turn at the logs' ~50 mm/s (about 2 counts a packet)."""
    tab = random_table("create2", n=n, seed=3)
    left = wrap_counter(65000 + 2 * np.arange(n), 16)          # crosses the 16-bit wrap
    right = wrap_counter(-3668 - 2 * np.arange(n), 16)
    bumps = ["bump_right", "bump_left", "wheel_drop_right", "wheel_drop_left"]
    lights = [f"light_bumper_{s}" for s in ("left", "front_left", "center_left", "center_right", "front_right", "right")]
    signals = [f"light_bump_{s}_signal" for s in ("left", "front_left", "center_left", "center_right", "front_right",
                                                 "right")]

    def byte(row, names):  # most significant bit first, bit k = names[k]
        return "".join("1" if k < len(names) and row[names[k]] else "0" for k in range(7, -1, -1))

    return [", ".join([f"{row.t:.6f}", str(left[i]), str(right[i]), "75.2087", byte(row, bumps), byte(row, lights),
                       *(str(int(row[s])) for s in signals)]) + ";" for i, row in tab.iterrows()]


def _clemson_with(tmp: Path, name: str, line: int, edit: Callable[[list[str]], list[str]]) -> Path:
    lines = _clemson_lines()
    lines[line - 1] = ", ".join(edit(lines[line - 1].rstrip(";").split(", "))) + ";"
    path = tmp / name
    path.write_text("\n".join(lines) + "\n")
    return path


def _bag(path: Path, topics: list[tuple[str, str]]) -> Path:
    """A ROS 1 bag with five std_msgs/String messages on each (topic, declared type)."""
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC)
    with Writer(path) as w:
        for topic, msgtype in topics:
            conn = w.add_connection(topic, msgtype, typestore=store)
            for k in range(5):
                msg = store.types[msgtype](data=f"hello {k}")
                w.write(conn, (k + 1) * 10**9, store.serialize_ros1(msg, msgtype))
    return path


def _adviser(tmp: Path, signals=("cliff_right_signal", "light_bump_left_signal")) -> Path:
    """A valid adviser folder: 2 GVFs (4 and 30 steps) over tile-coded ``signals`` (2 signals: 71 features)."""
    spec = FeatureSpec([SignalRange(s, 0, 4095, 4) for s in signals], pairs="all", tilings=2)
    h = Horde(spec.n_features, gamma_from_steps([4, 30]), 0.9, 0.1, names=["adv_4", "adv_30"])
    return Adviser.from_horde(h, spec, ["q/cliff_right"] * 2).save(tmp / "adviser")


def _adviser_weights(tmp: Path, write: Callable[[Path], Any]) -> Path:
    """A valid adviser folder whose weights.npz ``write`` then replaces."""
    folder = _adviser(tmp)
    write(folder / "weights.npz")
    return folder


def _adviser_json(tmp: Path, **changes) -> Path:
    """A valid adviser folder with keys of adviser.json changed."""
    folder = _adviser(tmp)
    doc = json.loads((folder / "adviser.json").read_text())
    (folder / "adviser.json").write_text(json.dumps({**doc, **changes}))
    return folder


class Payload:
    """Unpickling this object runs ``open(marker, "w")``: it creates the marker file."""

    def __init__(self, marker: Path):
        self.marker = str(marker)

    def __reduce__(self):
        return open, (self.marker, "w")


def _live_pickle(tmp: Path) -> bytes:
    """The crafted pickle, proven live: unpickled on purpose it does create its marker (then removed)."""
    control = tmp / "control-marker"
    pickle.loads(pickle.dumps(Payload(control))).close()
    assert control.exists()
    control.unlink()
    return pickle.dumps(Payload(tmp / "MARKER"))


def _npy_of_objects(tmp: Path) -> bytes:
    buf = io.BytesIO()
    np.save(buf, np.array([Payload(tmp / "MARKER")], dtype=object), allow_pickle=True)
    return buf.getvalue()


def _no_marker(result, tmp: Path) -> None:
    assert not (tmp / "MARKER").exists(), "the pickle in the adviser artifact was executed"


def _pulses(T: int = 300) -> dict:
    t = np.arange(T)
    return {"s1": (t % 20 < 6).astype(float), "s3": ((t - 6) % 20 < 6).astype(float)}


def _two_layers(first_reads: str | None = None, top_reads: str = "p1_2") -> list:
    first = [FeatureSignal("s1", tiles=1)] + ([FeatureSignal(first_reads)] if first_reads else [])
    return [LayerDef("p1", FeaturesDef(first, tilings=1), [GroupDef("p1", "s1", [2, 4])]),
            LayerDef("top", FeaturesDef([FeatureSignal(top_reads)], tilings=2, tiles=4), [GroupDef("top", "s3", [4])])]


def _topology(layers) -> Topology:
    return Topology(layers, recorded=["s1", "s3"], signal_ranges={"s1": (0, 1), "s3": (0, 1)})


def _small(tmp: Path) -> list[str]:
    """Overrides that keep a composed experiment small and off the shared MLflow store."""
    return ["tracking=none", "progress=false", "plot.enabled=false", f"paths.cache={tmp}/cache"]


def _run_app(compose, tmp: Path, *overrides: str):
    """The app's path: compose the real config tree with the overrides, then run the experiment family."""
    from transfer.experiments import run

    cfg = compose(*overrides)
    return run(cfg, tmp / "out")


def _no_summary(result, tmp: Path) -> None:
    assert not (tmp / "out" / "summary.json").exists(), "the run went on after the error"


# ----------------------------------------------------------------------------------------------- rows that succeed
def _long_log(tmp: Path):
    """The shipped log 10x over (791,980 rows, 3.3 simulated hours), each copy shifted to start one step after the
    previous one ends; written with save_log, read back with load_log."""
    one = _shipped()
    t = one["t"].to_numpy()
    span = t[-1] - t[0] + float(np.median(np.diff(t)))
    expected = pd.concat([one.assign(t=t + k * span) for k in range(10)], ignore_index=True)
    save_log(expected, tmp / "long.parquet", metadata={"robot": "create1"})
    return load_log(tmp / "long.parquet"), expected


def _check_long_log(result, tmp: Path) -> None:
    (table, report), expected = result
    assert len(table) == 10 * len(_shipped()) == 791_980
    t = table["t"].to_numpy()
    assert np.all(np.diff(t) > 0)
    pd.testing.assert_frame_equal(table, expected, check_exact=True)
    assert report.counts["rows_in"] == report.counts["rows_out"] == 791_980 and report.issues == []


def _check_interpolated(result, tmp: Path) -> None:
    table, report = result
    v = table["cliff_right_signal"].to_numpy(dtype=float)
    assert table["flag_interpolated"].to_numpy().nonzero()[0].tolist() == [17]
    assert min(v[16], v[18]) <= v[17] <= max(v[16], v[18]) and v[17] == round(v[17])
    assert [(i.kind, i.column, i.rows, i.action) for i in report.issues] == [
        ("nan", "cliff_right_signal", [17], "interpolated")]


def _nan_at_17(column: str):
    def edit(df):
        df = df.copy()
        df[column] = df[column].astype(float)
        df.loc[17, column] = np.nan
        return df
    return edit


# ------------------------------------------------------------------------------------------------------- the table
@dataclass(frozen=True)
class Row:
    id: str
    feed: Callable[[Path, Any], Any]      # (tmp_path, compose) -> builds the input, calls the entry point
    error: type | None = None            # the exact exception type; None: the row must succeed
    message: str = ""                    # regex searched in str(exception); "<tmp>" = the test's tmp_path
    cause: tuple[type, str] | None = None  # type and regex of exception.__cause__, for wrapped errors
    check: Callable[[Any, Path], None] | None = None  # on success: checks the result; on error: runs after it
    marks: tuple = ()


CYCLE = r"a layer may use only outputs of earlier layers \(no recurrence, no cycles\)$"
NAN_POLICY = r"-> error \(policy nan=error; other policies: \['drop', 'interpolate'\]\)"
RANGE_POLICY = r"-> error \(policy out_of_range=error; other policies: \['drop', 'interpolate', 'clip'\]\)"
ADV_WEIGHTS = (r"^adviser: cannot read weights from <tmp>/adviser/weights\.npz \(a plain float array 'weights' of "
               r"shape \(2, 71\), no pickle\): ")

ROWS = [
    # 1. truncated Parquet
    Row("parquet-cut-in-half",
        lambda tmp, c: load_log(_file(tmp / "half.parquet", SHIPPED.read_bytes()[:SHIPPED.stat().st_size // 2])),
        LogFormatError, r"^<tmp>/half\.parquet: not a readable Parquet file \(ArrowInvalid: Could not open Parquet "
                        r"input source '<tmp>/half\.parquet': Parquet magic bytes not found in footer\. Either the file is "
                        r"corrupted or this is not a parquet file\.\)$"),
    # 2. CSV with a broken row: canonical ...
    Row("csv-row-missing-a-field",
        lambda tmp, c: load_log(_csv_with(tmp, "short_row.csv", lambda h, f: f[:-1])),
        LogFormatError, r"^<tmp>/short_row\.csv: nan: column 'right_wheel_speed': 1 line\(s\) \(line 6\): NaN "
                        r"\(expected a finite number -1000\.\.1000\) " + NAN_POLICY + "$"),
    Row("csv-row-with-a-non-number",
        lambda tmp, c: load_log(_csv_with(tmp, "word.csv", _set("wall_signal", "abc"))),
        LogFormatError, r"^<tmp>/word\.csv: nan: column 'wall_signal': 1 line\(s\) \(line 6\): not a number "
                        r"\(expected an integer 0\.\.4095\) " + NAN_POLICY + "$"),
    Row("csv-row-with-an-extra-field",
        lambda tmp, c: load_log(_csv_with(tmp, "long_row.csv", lambda h, f: f + ["7"])),
        LogFormatError, r"^<tmp>/long_row\.csv: not a canonical CSV \(Error tokenizing data\. C error: Expected 23 "
                        r"fields in line 6, saw 24\n\)$"),
    # ... and through the clemson_lightbump mapping
    Row("clemson-line-missing-a-field",
        lambda tmp, c: load_log(_clemson_with(tmp, "short.txt", 11, lambda f: f[:-1]), mapping="clemson_lightbump"),
        LogFormatError, r"^<tmp>/short\.txt \(mapping 'clemson_lightbump'\): line 11: expected 12 fields, got 11 "
                        + re.escape("('0.153000, -516, -3688, 75.2087, 00000010, 00100000, 2826, 2572, 2432, 264, 2283')") + "$"),
    Row("clemson-line-with-a-non-number",
        lambda tmp, c: load_log(_clemson_with(tmp, "word.txt", 11, lambda f: f[:6] + ["x12"] + f[7:]),
                                mapping="clemson_lightbump"),
        LogFormatError, r"^<tmp>/word\.txt \(mapping 'clemson_lightbump'\): line 11, column 'light_bump_left_signal': "
                        r"expected a number, got 'x12' \(1 such value\(s\)\); does the mapping fit this file\?$"),
    Row("clemson-line-with-an-empty-field",
        lambda tmp, c: load_log(_clemson_with(tmp, "empty_field.txt", 11, lambda f: f[:6] + [""] + f[7:]),
                                mapping="clemson_lightbump"),
        LogFormatError, r"^<tmp>/empty_field\.txt: nan: column 'light_bump_left_signal': 1 line\(s\) \(line 11\): NaN "
                        r"\(expected an integer 0\.\.4095\) " + NAN_POLICY + "$"),
    Row("clemson-line-with-a-bad-bit-string",
        lambda tmp, c: load_log(_clemson_with(tmp, "bits.txt", 11, lambda f: f[:4] + ["0000x000"] + f[5:]),
                                mapping="clemson_lightbump"),
        LogFormatError, r"^<tmp>/bits\.txt \(mapping 'clemson_lightbump'\): line 11, column 'bumper_byte': expected 8 "
                        r"binary digits \(most significant first\), got '0000x000'$"),
    # 3. random bytes as an OI capture
    Row("oi-random-bytes",
        lambda tmp, c: load_log(_file(tmp / "random.oi", np.random.default_rng(0).bytes(20_000))),
        LogFormatError, r"^<tmp>/random\.oi: no valid Open Interface stream frame in 20000 bytes \(expected frames "
                        r"\[19\]\[n\]\[id\]\[data\]\.\.\.\[checksum\] with a zero byte sum; 1 had a bad checksum, "
                        r"0 were truncated\)$"),
    # (these 20,000 random bytes hold one chance frame: it used to load as a 1-row table)
    Row("oi-random-bytes-with-a-chance-frame",
        lambda tmp, c: load_log(_file(tmp / "chance.oi",
                                      np.random.default_rng(105).integers(0, 256, 20_000, dtype=np.uint8).tobytes())),
        LogFormatError, r"^<tmp>/chance\.oi: not an Open Interface stream capture: only 6 of 20000 bytes \(0\.0%\) lie "
                        r"in the 1 valid frame\(s\) found; expected at least 50% of the bytes in frames "
                        r"\[19\]\[n\]\[id\]\[data\]\.\.\.\[checksum\] \(0 had a bad checksum, 0 were truncated\)$"),
    Row("oi-empty-file",
        lambda tmp, c: load_log(_file(tmp / "empty.oi", b"")),
        LogFormatError, r"^<tmp>/empty\.oi: no valid Open Interface stream frame in 0 bytes \(expected frames "
                        r"\[19\]\[n\]\[id\]\[data\]\.\.\.\[checksum\] with a zero byte sum; 0 had a bad checksum, "
                        r"0 were truncated\)$"),
    # 4. a ROS 1 bag without the expected topics
    Row("bag-without-create-topics",
        lambda tmp, c: load_log(_bag(tmp / "chatter.bag", [("/chatter", "std_msgs/msg/String")])),
        LogFormatError, r"^<tmp>/chatter\.bag: no sensor topic; expected one of \[\('sensor_packet', 'auto', "
                        r"'irobot_create_2_1/msg/SensorPacket'\), \('bumper', 'auto', 'create_msgs/msg/Bumper'\), "
                        r"\('cliff', 'auto', 'create_msgs/msg/Cliff'\)\], bag has \['/chatter \(std_msgs/msg/String\)'\]$"),
    Row("bag-sensor-topic-of-the-wrong-type-via-mapping",
        lambda tmp, c: load_log(_bag(tmp / "wrong_type.bag", [("/sensorPacket", "std_msgs/msg/String")]),
                                mapping="irobot_create_2_1"),
        LogFormatError, r"^<tmp>/wrong_type\.bag: topic '/sensorPacket' has type std_msgs/msg/String, expected "
                        r"irobot_create_2_1/msg/SensorPacket for sensor_packet$"),
    # 5. wrong units, default policy
    Row("parquet-wheel-speeds-x1000",
        lambda tmp, c: load_log(_raw_parquet(_shipped(2000).assign(
            left_wheel_speed=lambda d: d.left_wheel_speed * 1000), tmp / "mm_as_um.parquet")),
        LogFormatError, r"^<tmp>/mm_as_um\.parquet: out_of_range: column 'left_wheel_speed': 2000 row\(s\) \(row 0, 1, "
                        r"2, 3, 4, 5, 6, 7, \.\.\.\): expected a finite number -1000\.\.1000 mm/s, got "
                        r"-206806\.\.-15244\.9 " + RANGE_POLICY + "$"),
    Row("csv-requested-velocities-x1000",
        lambda tmp, c: load_log(_csv_with(tmp, "requested.csv", lambda h, f: [
            str(int(v) * 1000) if n.startswith("requested_") and n.endswith("_velocity") else v
            for n, v in zip(h, f)])),
        LogFormatError, r"^<tmp>/requested\.csv: out_of_range: column 'requested_right_velocity': 1 line\(s\) "
                        r"\(line 6\): expected an integer -500\.\.500 mm/s, got 185000\.\.185000 -> error; "
                        r"out_of_range: column 'requested_left_velocity': 1 line\(s\) \(line 6\): expected an integer "
                        r"-500\.\.500 mm/s, got -185000\.\.-185000 " + RANGE_POLICY + "$"),
    Row("parquet-cliff-signal-50000",
        lambda tmp, c: load_log(_raw_parquet(_shipped(2000).astype({"cliff_right_signal": np.int64}).assign(
            cliff_right_signal=lambda d: d.cliff_right_signal.where(d.index != 100, 50000)), tmp / "cliff.parquet")),
        LogFormatError, r"^<tmp>/cliff\.parquet: out_of_range: column 'cliff_right_signal': 1 row\(s\) \(row 100\): "
                        r"expected an integer 0\.\.4095, got 50000\.\.50000 " + RANGE_POLICY + "$"),
    # 6. a log 10x longer than any before: accepted, exact
    Row("parquet-10x-the-shipped-log", lambda tmp, c: _long_log(tmp), check=_check_long_log),
    # 7. adviser weights of the wrong shape
    Row("adviser-weights-of-the-wrong-shape",
        lambda tmp, c: load_adviser(str(_adviser_weights(tmp, lambda p: np.savez(p, weights=np.zeros((2, 7)))))),
        AdviserError, r"^adviser: weights have shape \(2, 7\), but 2 GVFs over the feature spec's 71 features need "
                      r"\(2, 71\) \(<tmp>/adviser/weights\.npz\)$"),
    Row("adviser-weights-transposed",
        lambda tmp, c: load_adviser(str(_adviser_weights(tmp, lambda p: np.savez(p, weights=np.zeros((71, 2)))))),
        AdviserError, r"^adviser: weights have shape \(71, 2\), but 2 GVFs over the feature spec's 71 features need "
                      r"\(2, 71\) \(<tmp>/adviser/weights\.npz\)$"),
    Row("adviser-weights-npz-truncated",
        lambda tmp, c: load_adviser(str(_adviser_weights(tmp, lambda p: p.write_bytes(p.read_bytes()[:300])))),
        AdviserError, ADV_WEIGHTS + r"BadZipFile: File is not a zip file$"),
    Row("adviser-weights-complex",
        lambda tmp, c: load_adviser(str(_adviser_weights(tmp, lambda p: np.savez(p, weights=np.ones((2, 71), complex))))),
        AdviserError, ADV_WEIGHTS + r"dtype complex128$"),
    Row("adviser-json-with-wrong-types",
        lambda tmp, c: load_adviser(str(_adviser_json(tmp, names=5))),
        AdviserError, r"^adviser: <tmp>/adviser/adviser\.json: key 'names' must be a list of GVF names \(strings\), "
                      r"got 5$"),
    # 8. an adviser whose features read a signal the log lacks
    Row("adviser-reads-a-signal-the-log-lacks",
        lambda tmp, c: load_adviser(str(_adviser(tmp))).check_signals(list(_shipped(10).columns), "the real log"),
        AdviserError, r"^adviser \['adv_4', 'adv_30'\]: its features read \['light_bump_left_signal'\], which the real "
                      r"log does not have \(it has \['angle', 'bump_left', .*'wheel_drop_left', 'wheel_drop_right'\]\)$"),
    Row("adviser-reads-a-signal-the-log-lacks-create_transfer-app",
        lambda tmp, c: _run_app(c, tmp, "experiment=create_transfer", "adviser=frozen",
                                f"adviser.uri={_adviser(tmp)}", f"real.path={SHIPPED}", *_small(tmp)),
        AdviserError, r"^adviser \['adv_4', 'adv_30'\]: its features read \['light_bump_left_signal'\], which the real "
                      r"log does not have \(it has \['cliff_front_left_signal', .*'q/cliff_right', .*'wall_signal'\]\)$",
        check=_no_summary),
    Row("lightbump_transfer-real-shipped-on-the-shipped-parquet-app",
        lambda tmp, c: _run_app(c, tmp, "experiment=lightbump_transfer", "real=shipped", "adviser=frozen",
                                f"adviser.uri={_adviser(tmp)}", f"real.path={SHIPPED}", *_small(tmp)),
        LogFormatError, "^" + re.escape(f"{SHIPPED}: lacks the column(s) {LIGHT_BUMPS} that the transfer "
                                        f"questions/features use (has {SHIPPED_COLUMNS})") + "$",
        check=_no_summary),
    # a Parquet log is read as Parquet even when the experiment names a CSV mapping; it then lacks the columns
    Row("lightbump_transfer-on-the-shipped-parquet-via-its-csv-mapping-app",
        lambda tmp, c: _run_app(c, tmp, "experiment=lightbump_transfer", "adviser=frozen",
                                f"adviser.uri={_adviser(tmp)}", f"real.path={SHIPPED}", *_small(tmp)),
        LogFormatError, "^" + re.escape(f"{SHIPPED}: lacks the column(s) {LIGHT_BUMPS} that the transfer "
                                        f"questions/features use (has {SHIPPED_COLUMNS})") + "$",
        check=_no_summary),
    # 9. adviser artifacts that try to unpickle
    Row("adviser-weights-object-array",
        lambda tmp, c: load_adviser(str(_adviser_weights(tmp, lambda p: np.savez(
            p, weights=np.array([{"evil": 1}], dtype=object))))),
        AdviserError, ADV_WEIGHTS + r"dtype object$"),
    Row("adviser-weights-npz-is-a-crafted-pickle",
        lambda tmp, c: load_adviser(str(_adviser_weights(tmp, lambda p: p.write_bytes(_live_pickle(tmp))))),
        AdviserError, ADV_WEIGHTS + r"BadZipFile: File is not a zip file$", check=_no_marker),
    Row("adviser-weights-npy-member-is-a-crafted-pickle",
        lambda tmp, c: load_adviser(str(_adviser_weights(tmp, lambda p: _zip(p, "weights.npy", _live_pickle(tmp))))),
        AdviserError, ADV_WEIGHTS + r"ValueError: the magic string is not correct; expected b'\\x93NUMPY', got "
                                  r"b'\\x80\\x04\\x95[^']*'$",
        check=_no_marker),
    Row("adviser-weights-npy-of-pickled-objects",
        lambda tmp, c: load_adviser(str(_adviser_weights(tmp, lambda p: _zip(p, "weights.npy", _npy_of_objects(tmp))))),
        AdviserError, ADV_WEIGHTS + r"dtype object$", check=_no_marker),
    # 10. cycles in the topology, unknown keys, wrong types
    Row("topology-layer-reads-a-later-layer",
        lambda tmp, c: _topology(_two_layers(first_reads="top_4")),
        TopologyError, r"^topology: layer 'p1' uses 'top_4', an output of layer 'top', which is a later layer: " + CYCLE),
    Row("topology-layer-reads-its-own-output",
        lambda tmp, c: _topology(_two_layers(top_reads="top_4")),
        TopologyError, r"^topology: layer 'top' uses 'top_4', an output of layer 'top', which is this layer: " + CYCLE),
    Row("topology-cycle-later-layer-app",
        lambda tmp, c: _run_app(c, tmp, "topology.layers.0.features.signals=[{name:strong_s3_4}]", "pulses.steps=300",
                                *_small(tmp)),
        TopologyError, r"^topology: layer 'primary_s1' uses 'strong_s3_4', an output of layer 'strong_s3', which is a "
                       r"later layer: " + CYCLE, check=_no_summary),
    Row("topology-cycle-own-output-app",
        lambda tmp, c: _run_app(c, tmp, "topology.layers.3.features.signals=[{name:strong_s3_4}]", "pulses.steps=300",
                                *_small(tmp)),
        TopologyError, r"^topology: layer 'strong_s3' uses 'strong_s3_4', an output of layer 'strong_s3', which is "
                       r"this layer: " + CYCLE, check=_no_summary),
    Row("topology-infinite-timescale-app",
        lambda tmp, c: _run_app(c, tmp, "topology.layers.0.groups.0.timescales=[2,inf]", "pulses.steps=300",
                                *_small(tmp)),
        TopologyError, r"^topology: layer 'primary_s1' group 'primary_s1': timescale inf steps: gamma = 1 - 1/n is not "
                       r"< 1 \(expected a finite timescale >= 1 step\)$", check=_no_summary),
    Row("topology-zero-tiles-app",
        lambda tmp, c: _run_app(c, tmp, "topology.layers.0.features.signals=[{name:s1,tiles:0}]", "pulses.steps=300",
                                *_small(tmp)),
        TopologyError, r"^topology: layer 'primary_s1': feature signal 's1': tiles must be >= 1, got 0$",
        check=_no_summary),
    Row("config-unknown-key",
        lambda tmp, c: c("learner.lamda=0.5"),
        ConfigCompositionException, r"^Could not override 'learner\.lamda'\.\nTo append to your config use "
                                    r"\+learner\.lamda=0\.5$",
        cause=(ConfigAttributeError, r"^Key 'lamda' not in 'LearnerDef'\n    full_key: learner\.lamda\n"
                                     r"    reference_type=LearnerDef\n    object_type=LearnerDef$")),
    Row("config-unknown-key-in-a-topology-layer",
        lambda tmp, c: c("topology.layers.0.features.tilez=3"),
        ConfigCompositionException, r"^Could not override 'topology\.layers\.0\.features\.tilez'\.\nTo append to "
                                    r"your config use \+topology\.layers\.0\.features\.tilez=3$",
        cause=(ConfigAttributeError, r"^Key 'tilez' not in 'FeaturesDef'\n    full_key: topology\.layers\[0\]\.features"
                                     r"\.tilez\n    reference_type=FeaturesDef\n    object_type=FeaturesDef$")),
    Row("config-wrong-type",
        lambda tmp, c: c("pulses.steps=many"),
        ConfigCompositionException, r"^Error merging override pulses\.steps=many$",
        cause=(ValidationError, r"^Value 'many' of type 'str' could not be converted to Integer\n    full_key: "
                                r"pulses\.steps\n    reference_type=PulsesConfig\n    object_type=PulsesConfig$")),
    Row("config-wrong-type-in-a-list",
        lambda tmp, c: c("topology.layers.0.groups.0.timescales=[2,fast]"),
        ConfigCompositionException, r"^Error merging override topology\.layers\.0\.groups\.0\.timescales=\[2,fast\]$",
        cause=(ValidationError, r"^Value 'fast' of type 'str' could not be converted to Float\n    full_key: "
                                r"topology\.layers\[0\]\.groups\[0\]\.timescales\[1\]\n    reference_type=List\[float\]\n"
                                r"    object_type=list$")),
    Row("config-unknown-group-option",
        lambda tmp, c: c("learner=sarsa"),
        MissingConfigException, "^" + re.escape("In 'config': Could not find 'learner/sarsa'\n\nAvailable options in "
                                                "'learner':\n" + "".join(f"\t{n}\n" for n in LEARNERS)
                                                + "Config search path:\n\tprovider=hydra, path=pkg://hydra.conf\n"
                                                f"\tprovider=main, path=file://{ROOT / 'conf'}\n"
                                                "\tprovider=schema, path=structured://") + "$"),
    # Hydra's own hint for an unknown key ("use +learner.lamda=0.5") leads to a run that silently ignores the key.
    Row("config-unknown-key-appended-with-plus",  # Hydra lets '+key' through its closed schema; the run refuses it
        lambda tmp, c: _run_app(c, tmp, "+learner.lamda=0.5", *_small(tmp)),
        ConfigError, r"^config: unknown key 'learner\.lamda': did you mean 'learner\.lam'\? Valid keys of 'learner': "
                    r"algorithm, alpha, beta, dtype, form, lam, meta_rate, step_size, tau, trace$"),
    # 11. more that users hit
    Row("parquet-empty-file",
        lambda tmp, c: load_log(_file(tmp / "empty.parquet", b"")),
        LogFormatError, r"^<tmp>/empty\.parquet: not a readable Parquet file \(ArrowInvalid: .*Parquet file size is "
                        r"0 bytes\)$"),
    Row("csv-empty-file",
        lambda tmp, c: load_log(_file(tmp / "empty.csv", "")),
        LogFormatError, r"^<tmp>/empty\.csv: not a canonical CSV \(No columns to parse from file\)$"),
    Row("csv-header-only",
        lambda tmp, c: load_log(_file(tmp / "header.csv", "t,wall_signal\n")),
        LogFormatError, r"^<tmp>/header\.csv: no data rows \(read as csv\); expected one row per sensor packet$"),
    Row("parquet-zero-rows",
        lambda tmp, c: load_log(save_log(_shipped(0), tmp / "none.parquet", metadata={"robot": "create1"})),
        LogFormatError, r"^<tmp>/none\.parquet: no data rows \(read as parquet\); expected one row per sensor packet$"),
    Row("bag-empty-file",
        lambda tmp, c: load_log(_file(tmp / "empty.bag", b"")),
        LogFormatError, r"^<tmp>/empty\.bag: not a readable ROS bag \(AnyReaderError: File '<tmp>/empty\.bag' seems "
                        r"to be empty\.\)$"),
    Row("clemson-empty-file",
        lambda tmp, c: load_log(_file(tmp / "empty.txt", ""), mapping="clemson_lightbump"),
        LogFormatError, r"^<tmp>/empty\.txt \(mapping 'clemson_lightbump'\): no data records \(delimiter ',', line "
                        r"terminator ';'\)$"),
    Row("a-directory-as-a-log",
        lambda tmp, c: load_log((tmp / "run.parquet").mkdir() or tmp / "run.parquet"),
        LogFormatError, r"^<tmp>/run\.parquet: a directory, but not a ROS 2 bag \(no metadata\.yaml\)$"),
    Row("no-such-file",
        lambda tmp, c: load_log(tmp / "missing.parquet"),
        LogFormatError, r"^<tmp>/missing\.parquet: no such file$"),
    Row("unknown-extension",
        lambda tmp, c: load_log(_file(tmp / "run.txt", "0.1, 2;\n")),
        LogFormatError, r"^<tmp>/run\.txt: cannot guess the format from the extension '\.txt'; pass a format \(parquet, "
                        r"csv, oi, ros1, ros2\) or a mapping from " + re.escape(f"{ROOT / 'conf' / 'real'} "
                                                                         f"({', '.join(MAPPINGS)})") + "$"),
    Row("mapping-that-does-not-exist",
        lambda tmp, c: load_log(_clemson_with(tmp, "ok.txt", 1, lambda f: f), mapping="clemson_lightbumps"),
        LogFormatError, r"^" + re.escape(str(ROOT / "conf" / "real" / "clemson_lightbumps.yaml")) + r": no such mapping; "
                        + re.escape(f"available in {ROOT / 'conf' / 'real'}: {MAPPINGS} (or give the path of a .yaml "
                                    "mapping file)") + "$"),
    Row("validation-policy-that-does-not-exist",
        lambda tmp, c: load_log(SHIPPED, policy={"nan": "ignore"}),
        ValueError, r"^policy 'ignore' is not allowed for 'nan'; allowed: \('error', 'drop', 'interpolate'\)$"),
    Row("csv-time-going-backwards",
        lambda tmp, c: load_log(_csv_with(tmp, "backwards.csv", _set("t", "0.0"), line=20)),
        LogFormatError, r"^<tmp>/backwards\.csv: non_monotonic: column 't': 1 line\(s\) \(line 20\): time goes backwards "
                        r"\(earlier than a previous row\) -> error \(policy non_monotonic=error; other policies: "
                        r"\['drop'\]\)$"),
    Row("parquet-time-going-backwards",
        lambda tmp, c: load_log(_raw_parquet(_shipped(300).assign(t=lambda d: d.t.where(d.index != 100, d.t[50])),
                                             tmp / "backwards.parquet")),
        LogFormatError, r"^<tmp>/backwards\.parquet: non_monotonic: column 't': 1 row\(s\) \(row 100\): time goes "
                        r"backwards \(earlier than a previous row\) -> error \(policy non_monotonic=error; other "
                        r"policies: \['drop'\]\)$"),
    Row("csv-repeated-column-name",
        lambda tmp, c: load_log(_file(tmp / "twice.csv", "t,wall_signal,wall_signal\n0.0,5,6\n0.015,6,7\n")),
        LogFormatError, r"^<tmp>/twice\.csv: line 1: column name\(s\) \['wall_signal'\] appear more than once in the "
                        r"header; expected one column per field$"),
    Row("csv-encoder-count-beyond-int64",
        lambda tmp, c: load_log(_file(tmp / "encoder.csv", "t,left_encoder_counts\n0.0,1e30\n0.015,1\n"),
                                robot="create2"),
        LogFormatError, r"^<tmp>/encoder\.csv: row 0, column 'left_encoder_counts': expected an integer that fits "
                        r"int64, got 1e\+30$"),
    Row("parquet-nan-in-a-target-signal",
        lambda tmp, c: load_log(_raw_parquet(_nan_at_17("cliff_right_signal")(_shipped(300)), tmp / "nan.parquet")),
        LogFormatError, r"^<tmp>/nan\.parquet: nan: column 'cliff_right_signal': 1 row\(s\) \(row 17\): NaN "
                        r"\(expected an integer 0\.\.4095\) " + NAN_POLICY + "$"),
    Row("parquet-nan-in-a-target-signal-repaired-by-policy",
        lambda tmp, c: load_log(_raw_parquet(_nan_at_17("cliff_right_signal")(_shipped(300)), tmp / "nan.parquet"),
                                policy={"nan": "interpolate"}),
        check=_check_interpolated),
    Row("parquet-nan-in-a-target-signal-create_transfer-app",
        lambda tmp, c: _run_app(c, tmp, "experiment=create_transfer", "adviser=none", *_small(tmp), "real.path=" + str(
            _raw_parquet(_nan_at_17("cliff_right_signal")(_shipped(300)), tmp / "nan.parquet"))),
        LogFormatError, r"^<tmp>/nan\.parquet: nan: column 'cliff_right_signal': 1 row\(s\) \(row 17\): NaN "
                        r"\(expected an integer 0\.\.4095\) " + NAN_POLICY + "$",
        check=_no_summary),
    Row("feature-spec-on-a-table-lacking-a-signal",
        lambda tmp, c: FeatureSpec([SignalRange("wall_signal", 0, 4095, 8), SignalRange("cliff_right_signal", 0, 4095, 8)],
                                   pairs="all").encode_table({"wall_signal": np.zeros(3), "t": np.arange(3.0)}),
        MissingSignalError, r"^feature spec: signal\(s\) \['cliff_right_signal'\] not in the signal table \(has "
                            r"\['t', 'wall_signal'\]\)$"),
    Row("nan-in-a-target-signal-topology-run",
        lambda tmp, c: _topology(_two_layers()).run({**_pulses(), "s3": np.where(np.arange(300) == 17, np.nan,
                                                                               _pulses()["s3"])}),
        ValueError, r"^signal 's3' is not finite \(NaN or inf\) at index 17 \(1 steps in all\); clean the log before "
                    r"learning$"),
]


@pytest.mark.parametrize("row", [pytest.param(r, id=r.id, marks=r.marks) for r in ROWS])
def test_hostile_input(row: Row, tmp_path, compose):
    if row.error is None:
        row.check(row.feed(tmp_path, compose), tmp_path)
        return
    with pytest.raises(row.error) as info:
        row.feed(tmp_path, compose)
    err = info.value
    assert type(err) is row.error, f"{type(err).__name__} is a subclass of {row.error.__name__}, not the type itself"
    text = str(err)
    pattern = row.message.replace("<tmp>", re.escape(str(tmp_path)))
    assert re.match(pattern, text), f"\n   message: {text!r}\n  expected: {pattern!r}"
    if row.cause is not None:
        kind, cause_pattern = row.cause
        cause_pattern = cause_pattern.replace("<tmp>", re.escape(str(tmp_path)))
        assert type(err.__cause__) is kind and re.match(cause_pattern, str(err.__cause__)), repr(err.__cause__)
    if row.check is not None:
        row.check(None, tmp_path)


def test_the_table_covers_every_kind_of_input():
    """Each row has its own id, and every row expecting an error says which."""
    ids = [r.id for r in ROWS]
    assert len(ids) == len(set(ids))
    assert all(r.check is not None for r in ROWS if r.error is None)
    assert all(r.message for r in ROWS if r.error is not None)


def test_the_table_is_exact():
    """Every message pattern is anchored at both ends (re.match from the start, ``$`` at the end; the wildcards left
    are named in PARTIAL), and no row lets a bare KeyError reach the user (its str() is a repr: the user sees the
    message in quotes, and a caller cannot tell a missing column from a programming error)."""
    assert [r.id for r in ROWS if r.error is KeyError or (r.cause and r.cause[0] is KeyError)] == []
    for r in ROWS:
        if r.error is None:
            continue
        for pattern in [r.message] + ([r.cause[1]] if r.cause else []):
            assert pattern.startswith("^"), (r.id, pattern)
            assert pattern.endswith("$") or r.id in PARTIAL, (r.id, pattern)
    assert set(PARTIAL) <= {r.id for r in ROWS}


#: rows whose message is anchored at the start only: the rest is a library's text that varies by input
PARTIAL: set[str] = set()
