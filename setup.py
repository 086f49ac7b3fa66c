"""Build hook: ship the checkout's ``conf/`` inside the wheel as package data (``irobot/conf/``), so that a
non-editable install finds it (:func:`irobot.paths.conf_dir`).  Everything else is in ``pyproject.toml``."""
import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py


class BuildPyWithConf(build_py):
    def run(self):
        super().run()
        if getattr(self, "editable_mode", False):  # an editable install reads the checkout's conf/ itself
            return
        src = Path(__file__).resolve().parent / "conf"
        dst = Path(self.build_lib) / "irobot" / "conf"
        shutil.copytree(src, dst, dirs_exist_ok=True, ignore=shutil.ignore_patterns("__pycache__"))


setup(cmdclass={"build_py": BuildPyWithConf})
