"""Build hook: the wheel carries the repository's top-level scenes/, urdf/, sweeps/ and foxglove/ as package
data.

They stay at the repository's top level (where the scenes and the robot are documented and edited) and are
copied into the built package as ``gridnav_bullet/scenes``, ``gridnav_bullet/urdf``, ``gridnav_bullet/sweeps``
and ``gridnav_bullet/foxglove``;
``gridnav_bullet.paths`` finds them there when the package is installed from a wheel. Everything else about
the build is in pyproject.toml.
"""

import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

#: top-level folders shipped inside the package
DATA_FOLDERS = ("scenes", "urdf", "sweeps", "foxglove")
ROOT = Path(__file__).resolve().parent


class BuildPyWithData(build_py):
    """build_py, then the data folders copied into the built package (not for editable installs, which
    read them from the checkout)."""

    def run(self) -> None:
        super().run()
        if getattr(self, "editable_mode", False):
            return
        for name in DATA_FOLDERS:
            target = Path(self.build_lib) / "gridnav_bullet" / name
            shutil.rmtree(target, ignore_errors=True)  # no stale files from an earlier build
            shutil.copytree(ROOT / name, target)


setup(cmdclass={"build_py": BuildPyWithData})
