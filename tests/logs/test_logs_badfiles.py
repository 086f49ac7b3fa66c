"""Whatever the bytes, load_log either returns a valid table or raises LogFormatError."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from logs_tables import random_table

from irobot.logs import load_log, save_log
from irobot.logs.schema import LogFormatError, conform


def _load_or_format_error(path, **kw):
    try:
        table, _ = load_log(path, **kw)
    except LogFormatError as exc:
        assert str(path.name) in str(exc)
        return None
    conform(table)
    return table


@settings(max_examples=60, deadline=None)
@given(data=st.binary(max_size=400), ext=st.sampled_from([".csv", ".parquet", ".oi", ".bag"]))
def test_random_bytes_any_format(tmp_path_factory, data, ext):
    path = tmp_path_factory.mktemp("bad") / f"f{ext}"
    path.write_bytes(data)
    _load_or_format_error(path)


@settings(max_examples=60, deadline=None)
@given(text=st.text(alphabet="0123456789,;.-e \n\tabTt", max_size=300))
def test_random_text_canonical_and_mapped_csv(tmp_path_factory, text):
    folder = tmp_path_factory.mktemp("txt")
    csv = folder / "f.csv"
    csv.write_text("t,wall_signal,bump_left\n" + text)
    _load_or_format_error(csv)
    txt = folder / "g.txt"
    txt.write_text(text)
    _load_or_format_error(txt, format="clemson_lightbump")


@pytest.mark.parametrize("ext", [".bag", ".parquet", ".csv"])
def test_corrupted_valid_files(tmp_path, ext):
    good = save_log(random_table("create1", n=60), tmp_path / f"good{ext}", metadata={"robot": "create1"})
    data = good.read_bytes()
    rng = np.random.default_rng(5)
    for k in range(25):
        damaged = bytearray(data[: rng.integers(1, len(data))] if k % 2 else data)
        for _ in range(0 if k % 2 else 3):
            damaged[rng.integers(0, len(damaged))] = rng.integers(0, 256)
        path = tmp_path / f"bad{k}{ext}"
        path.write_bytes(bytes(damaged))
        _load_or_format_error(path)
