"""The command-line apps start without the heavy libraries they need only for some of their work: matplotlib (about
a second) with the first figure, MLflow (seconds) where a run is tracked.  Every ``python -m transfer.app``, every
job of a sweep and every test's subprocess pays what the import of its module costs."""
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("matplotlib", "mlflow")


APPS = ("transfer.app", "transfer.report", "transfer.control.report")


def test_importing_the_apps_loads_neither_matplotlib_nor_mlflow():
    code = f"import sys, {', '.join(APPS)}; print(' '.join(m for m in {HEAVY!r} if m in sys.modules))"
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.split() == [], f"importing {', '.join(APPS)} loads {r.stdout.split()}"


def test_the_first_figure_loads_matplotlib_on_the_file_backend(tmp_path):
    code = ("import sys; from transfer.infra import plots; assert 'matplotlib' not in sys.modules; "
            f"plots.plot_learning_curves({str(tmp_path / 'c.png')!r}, {{'g': ([0, 1, 2], [1.0, 0.5, 0.2])}}); "
            "import matplotlib; print(matplotlib.get_backend())")
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.strip().lower() == "agg"
    assert (tmp_path / "c.png").stat().st_size > 0
