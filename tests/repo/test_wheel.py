"""The wheel works on its own: built from this checkout, installed into a fresh virtual environment and run
from another folder, ``gridnav run --no-log`` finds the shipped scene and robot without the repository,
and ``gridnav run house`` the house's map without ../shared.

Fast and offline: the new environment gets no pip of its own (the running pip installs into it with
``--python``) and borrows the running environment's dependencies through a .pth file, so nothing is
downloaded but the build backend when build isolation is needed (the setuptools of the running environment
is used when it is new enough).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
import venv
import zipfile
from importlib.metadata import version
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
#: the build backend the project asks for (pyproject.toml's [build-system])
MIN_SETUPTOOLS = (77,)


def clean_env() -> dict[str, str]:
    """The environment without what would make the checkout importable (PYTHONPATH) or find shared maps."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "GRIDNAV_SHARED")}
    env["MPLBACKEND"] = "Agg"
    return env


def _setuptools_is_new_enough() -> bool:
    try:
        major = int(version("setuptools").split(".")[0])
    except Exception:
        return False
    return (major,) >= MIN_SETUPTOOLS


#: what a build reads from the checkout (copied, so that no build/ folder of an earlier build leaks in)
BUILD_INPUTS = (
    "pyproject.toml",
    "setup.py",
    "MANIFEST.in",
    "README.md",
    "LICENSE",
    "gridnav_bullet",
    "scenes",
    "urdf",
    "sweeps",
    "foxglove",
)


def build_wheel(src: Path, dist: Path) -> Path:
    """The wheel of a clean copy of the checkout's build inputs."""
    src.mkdir()
    for name in BUILD_INPUTS:
        if (REPO / name).is_dir():
            shutil.copytree(REPO / name, src / name, ignore=shutil.ignore_patterns("__pycache__"))
        elif (REPO / name).is_file():
            shutil.copy2(REPO / name, src / name)
    cmd = [sys.executable, "-m", "pip", "wheel", str(src), "--no-deps", "-q", "-w", str(dist)]
    if _setuptools_is_new_enough():
        cmd.append("--no-build-isolation")
    subprocess.run(cmd, check=True, capture_output=True, text=True, timeout=300, env=clean_env())
    (wheel,) = dist.glob("gridnav_bullet-*.whl")
    return wheel


def fresh_env(root: Path, wheel: Path) -> Path:
    """A virtual environment holding only the wheel, with the running one's packages on its path."""
    venv.EnvBuilder(with_pip=False).create(root)
    python = root / "bin" / "python"
    install = [sys.executable, "-m", "pip", "--python", str(python), "install", "--no-deps", "-q", str(wheel)]
    subprocess.run(install, check=True, capture_output=True, text=True, timeout=300, env=clean_env())
    site = subprocess.run(
        [str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        check=True,
        capture_output=True,
        text=True,
        env=clean_env(),
    ).stdout.strip()
    deps = {sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]}
    Path(site, "_gridnav_test_deps.pth").write_text("\n".join(sorted(deps)) + "\n")
    return python


@pytest.mark.wheel
def test_the_wheel_runs_a_shipped_scene_from_another_folder(tmp_path: Path) -> None:
    wheel = build_wheel(tmp_path / "src", tmp_path / "dist")
    python = fresh_env(tmp_path / "env", wheel)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    env = clean_env()
    where = subprocess.run(
        [str(python), "-c", "import gridnav_bullet.paths as p; print(p.__file__); print(p.SCENES_DIR)"],
        cwd=elsewhere,
        env=env,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.split()
    assert all(Path(w).is_relative_to(tmp_path / "env") for w in where), where  # not the checkout
    proc = subprocess.run(
        [str(python.parent / "gridnav"), "run", "--no-log"],
        cwd=elsewhere,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("reached | scene scene1 | stack paper"), proc.stdout
    fault = subprocess.run(
        [str(python.parent / "gridnav"), "run", "kidnap", "--no-log", "--set", "time_limit=0.2"],
        cwd=elsewhere,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert "scene fault_kidnap" in fault.stdout, fault.stderr
    # the real-map scenes carry their maps: no ../shared next to the installed package, none named
    names = set(zipfile.ZipFile(wheel).namelist())
    for m in ("aws_small_house/map.pgm", "aws_small_warehouse/map_rotated.png", "tb4_maze/maze.pgm"):
        assert f"gridnav_bullet/scenes/maps/{m}" in names, m
        assert f"gridnav_bullet/scenes/maps/{m.split('/')[0]}/SOURCE.md" in names
    # and the sweep specs and the Foxglove layout, found from another folder
    assert "gridnav_bullet/foxglove/gridnav_layout.json" in names
    assert "gridnav_bullet/sweeps/headline.yaml" in names
    spec = subprocess.run(
        [
            str(python),
            "-c",
            "from gridnav_bullet.experiments.spec import load_spec; print(load_spec('sweeps/fields.yaml').name)",
        ],
        cwd=elsewhere,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert spec.stdout.strip() == "fields", spec.stderr
    empty = tmp_path / "no-shared"
    empty.mkdir()
    house = subprocess.run(
        [str(python.parent / "gridnav"), "run", "house", "--no-log", "--set", "time_limit=0.5"],
        cwd=elsewhere,
        env={**env, "GRIDNAV_SHARED": str(empty)},
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert house.stdout.startswith("timeout (time limit 0.5 s"), house.stdout + house.stderr
    assert "| scene house | stack paper |" in house.stdout
