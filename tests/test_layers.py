"""The layers contract (pyproject.toml, [tool.importlinter]) holds on the code, and it would catch the simulator
reaching into the pipeline: a copy of the packages with one such import added fails it, naming the import."""
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LINT = Path(sys.executable).with_name("lint-imports")
PACKAGES = ("irobot", "sim", "gvf", "transfer")

pytestmark = pytest.mark.skipif(not LINT.exists(), reason=f"import-linter is not installed ({LINT}): make install")


def _lint(cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([str(LINT), "--no-cache"], cwd=cwd, capture_output=True, text=True, timeout=300,
                          env={"PATH": str(LINT.parent), "PYTHONPATH": str(cwd)})


def _copy(tmp_path: Path) -> Path:
    for p in PACKAGES:
        shutil.copytree(ROOT / p, tmp_path / p, ignore=shutil.ignore_patterns("__pycache__", "conf"))
    shutil.copy(ROOT / "pyproject.toml", tmp_path)
    return tmp_path


def test_the_contract_holds_and_breaks_when_the_simulator_imports_the_pipeline(tmp_path):
    tree = _copy(tmp_path)
    ok = _lint(tree)
    assert ok.returncode == 0, ok.stdout + ok.stderr
    assert "Contracts: 2 kept, 0 broken." in ok.stdout
    record = tree / "sim" / "record.py"
    record.write_text(record.read_text() + "\nfrom transfer.sim2real import arms  # noqa: E402,F401\n")
    bad = _lint(tree)
    assert bad.returncode != 0
    assert "sim is not allowed to import transfer.sim2real" in bad.stdout
    assert "sim.record -> transfer.sim2real" in bad.stdout


def test_a_circle_between_sibling_rooms_breaks_it(tmp_path):
    tree = _copy(tmp_path)
    horde = tree / "gvf" / "learners" / "horde.py"
    horde.write_text(horde.read_text() + "\nimport gvf.learners.gtd  # noqa: E402,F401\n")  # gtd imports checks only;
    checks = tree / "gvf" / "learners" / "checks.py"                                      # checks -> horde closes it
    checks.write_text(checks.read_text() + "\nimport gvf.learners.horde  # noqa: E402,F401\n")
    bad = _lint(tree)
    assert bad.returncode != 0 and "No cycles are allowed in gvf.learners" in bad.stdout, bad.stdout
