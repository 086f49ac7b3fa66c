"""Build hook: ship the checkout's ``conf/`` and the shipped surrogate log (``real_logs/*.parquet``) inside the wheel
as package data (``irobot/conf/``, ``irobot/real_logs/``), so that a non-editable install finds them
(:func:`irobot.paths.conf_dir`, :func:`irobot.paths.shipped_log`).  Everything else is in ``pyproject.toml``."""
import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py


class BuildPyWithConf(build_py):
    def run(self):
        super().run()
        if getattr(self, "editable_mode", False):  # an editable install reads the checkout's conf/ itself
            return
        root, pkg = Path(__file__).resolve().parent, Path(self.build_lib) / "irobot"
        shutil.copytree(root / "conf", pkg / "conf", dirs_exist_ok=True, ignore=shutil.ignore_patterns("__pycache__"))
        (pkg / "real_logs").mkdir(parents=True, exist_ok=True)
        for log in (root / "real_logs").glob("*.parquet"):
            shutil.copy2(log, pkg / "real_logs" / log.name)


setup(cmdclass={"build_py": BuildPyWithConf})
