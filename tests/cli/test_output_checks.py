"""Outputs into file systems that take no new files (/sys, /proc): one line and exit 2, found by trying to
write before any work, also when the permission bits say yes (as they do to root)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
from helpers.cli import one_line_error
from helpers.recording import write_synthetic_run

from gridnav_bullet.analysis import animate
from gridnav_bullet.cli import main
from gridnav_bullet.errors import BadInput
from gridnav_bullet.run import runner
from gridnav_bullet.scene import load_scene

pytestmark = pytest.mark.skipif(
    sys.platform != "linux" or not Path("/sys/kernel").is_dir() or not Path("/proc/self").is_dir(),
    reason="needs Linux's /sys and /proc",
)


def never(*args: object, **kwargs: object) -> None:
    raise AssertionError("the work started before the output path was checked")


@pytest.fixture(scope="module")
def synthetic_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_synthetic_run(tmp_path_factory.mktemp("synthetic") / "run.mcap").path


@pytest.mark.parametrize("out", ["/sys/gridnav-x.mcap", "/sys", "/proc/gridnav-x.mcap"])
def test_run_refuses_a_log_into_sys_or_proc_before_the_run(
    out: str, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture
) -> None:
    monkeypatch.setattr(runner, "run", never)
    assert main(["run", "scene1", "--set", "time_limit=1.0", "--out", out]) == 2
    one_line_error(
        capsys, f"--out: {out}: cannot write in the folder {Path(out).parent if out != '/sys' else out}"
    )


def test_animate_refuses_a_gif_into_proc_before_rendering(
    synthetic_log: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture
) -> None:
    monkeypatch.setattr(animate, "ReplayScene", never)
    assert main(["animate", str(synthetic_log), "-o", "/proc/gridnav-x.gif"]) == 2
    one_line_error(capsys, "-o: /proc/gridnav-x.gif: cannot write in the folder /proc")


def test_plot_map_and_sweep_refuse_sys_and_proc(
    synthetic_log: Path, tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    assert main(["plot", str(synthetic_log), "-o", "/sys"]) == 2
    one_line_error(capsys, "-o: /sys: cannot write in the folder /sys")
    assert main(["map", "scene1", "-o", "/sys/gridnav-map.png"]) == 2
    one_line_error(capsys, "-o: /sys/gridnav-map.png: cannot write in the folder /sys")
    spec = tmp_path / "spec.yaml"
    spec.write_text("name: t\nscenes: [scene1]\nseeds: [0]\nrecord: false\n")
    assert main(["sweep", str(spec), "-o", str(tmp_path / "out"), "--plot", "/proc/gridnav-p.png"]) == 2
    one_line_error(capsys, "--plot: /proc/gridnav-p.png: cannot write in the folder /proc")
    assert not list(tmp_path.glob("out/runs/*.json"))  # nothing ran


def test_the_python_api_turns_an_unwritable_log_into_bad_input() -> None:
    with pytest.raises(BadInput, match=r"gridnav-x\.mcap: cannot write the log"):
        runner.run(load_scene("scene1", {"time_limit": 0.2}), log_path="/sys/gridnav-x.mcap")


def test_a_writable_folder_keeps_no_trace_of_the_check(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "figs"
    assert main(["map", "scene1", "-o", str(out / "map.png")]) == 0
    assert [p.name for p in out.iterdir()] == ["map.png"]
