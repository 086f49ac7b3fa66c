"""The surrogate logs shipped in real_logs/: each readable, <= 5 MB, 20 minutes, and the three agree."""

import numpy as np
import pytest
from logs_tables import PROJECT_ROOT

from irobot.logs import load_log

SHIPPED = PROJECT_ROOT / "real_logs"
STEM = "create1_spin_reality"
needs_shipped = pytest.mark.skipif(not (SHIPPED / f"{STEM}.parquet").exists(),
                                   reason=f"shipped logs not made yet (see {SHIPPED / 'README.md'})")


@needs_shipped
def test_shipped_logs_agree():
    files = {ext: SHIPPED / f"{STEM}.{ext}" for ext in ("parquet", "oi", "bag")}
    for path in list(files.values()) + [SHIPPED / f"{STEM}.oi.times.csv"]:
        assert path.stat().st_size <= 5 * 2**20, path
    ref, report = load_log(files["parquet"])
    assert report.metadata["source_format"] == "sim" and "SURROGATE" in report.metadata["notes"]
    assert report.metadata["domain"] == "reality" and report.issues == []
    assert ref["t"].iloc[-1] - ref["t"].iloc[0] == pytest.approx(1200.0, abs=0.1)
    for ext in ("oi", "bag"):
        table, rep = load_log(files[ext])
        assert len(table) == len(ref) and rep.issues == [] and rep.extra_columns == []
        for c in table.columns:
            if c == "t":
                np.testing.assert_allclose(table[c], ref[c], rtol=0, atol=1e-9 if ext == "bag" else 0)
            else:
                assert (table[c].to_numpy() == ref[c].to_numpy()).all(), (ext, c)
