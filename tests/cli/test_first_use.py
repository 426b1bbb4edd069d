"""What a new user meets: output paths, the README's example, the stack named everywhere, one JSON record
for run and play, logs under the current folder, ROS map export, scene names, error wording, animate and
plot behaviour, SIGTERM. Most checks call ``cli.main`` in-process; one real process per kind of failure
proves exit 2 with one line and no traceback."""

from __future__ import annotations

import json
import re
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from helpers.child_run import assert_aborted, read_until, start_child
from helpers.cli import one_line_error
from helpers.recording import write_synthetic_run

from gridnav_bullet import paths
from gridnav_bullet.analysis import animate
from gridnav_bullet.analysis.report import report_dict, report_from_log
from gridnav_bullet.cli import main
from gridnav_bullet.errors import BadInput
from gridnav_bullet.grid import load_ros_map
from gridnav_bullet.recording import read
from gridnav_bullet.run.runner import RunMetrics, RunResult, run
from gridnav_bullet.scene import load_scene, scene_from_dict
from gridnav_bullet.scene.refs import load_scene_ref

REPO = Path(__file__).resolve().parents[2]
SHORT = ["--set", "time_limit=1.0"]


def gridnav_process(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "gridnav_bullet", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=120,
        env={"PYTHONPATH": str(REPO), "MPLBACKEND": "Agg", "PATH": "/usr/bin:/bin"},
    )


@pytest.fixture(scope="module")
def short_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A real 1 s run of scene1 with its log (start and goal in the metadata)."""
    path = tmp_path_factory.mktemp("short") / "scene1.mcap"
    run(load_scene("scene1", {"time_limit": 1.0}), log_path=path)
    return path


@pytest.fixture(scope="module")
def synthetic_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_synthetic_run(tmp_path_factory.mktemp("synthetic") / "run.mcap").path


# ----------------------------------------------------------------------------------------------------------
# 1. output paths
# ----------------------------------------------------------------------------------------------------------


def test_a_file_where_the_log_folder_should_be_is_exit_2_in_one_line(tmp_path: Path) -> None:
    (tmp_path / "f").touch()
    r = gridnav_process("run", "scene1", "--out", "f/x.mcap", cwd=tmp_path)
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert r.stderr.strip() == "gridnav: error: --out: f/x.mcap: f is a file, not a folder"


def test_map_creates_missing_folders_and_refuses_uncreatable_ones(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture
) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["map", "scene1", "-o", "newdir/deeper/map.png"]) == 0
    assert (tmp_path / "newdir/deeper/map.png").stat().st_size > 0
    capsys.readouterr()
    assert main(["map", "scene1", "-o", "/proc/gridnav-nowhere/map.png"]) == 2
    one_line_error(capsys, "-o", "cannot create the folder")


def test_animate_checks_its_output_before_rendering(
    synthetic_log: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture
) -> None:
    (tmp_path / "f").touch()

    def no_rendering(*args: object, **kwargs: object) -> None:
        raise AssertionError("rendered before the output path was checked")

    with monkeypatch.context() as m:
        m.setattr(animate, "ReplayScene", no_rendering)
        assert main(["animate", str(synthetic_log), "-o", str(tmp_path / "f" / "x.gif")]) == 2
    one_line_error(capsys, "-o", "is a file, not a folder")
    out = tmp_path / "newdir" / "x.gif"
    assert main(["animate", str(synthetic_log), "-o", str(out), "--fps", "1", "--speed", "6"]) == 0
    assert out.stat().st_size > 0


def test_plot_refuses_to_overwrite_unless_told(
    synthetic_log: Path, tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    out = tmp_path / "figs"
    assert main(["plot", str(synthetic_log), "-o", str(out)]) == 0
    written = sorted(out.iterdir())
    assert len(written) == 2
    before = [p.stat().st_mtime_ns for p in written]
    capsys.readouterr()
    assert main(["plot", str(synthetic_log), "-o", str(out)]) == 2
    one_line_error(capsys, "exists (use --overwrite)")
    assert [p.stat().st_mtime_ns for p in written] == before
    assert main(["plot", str(synthetic_log), "-o", str(out), "--overwrite"]) == 0


# ----------------------------------------------------------------------------------------------------------
# 3. the README's Python example, verbatim
# ----------------------------------------------------------------------------------------------------------


def readme_python_snippet() -> str:
    text = (REPO / "README.md").read_text(encoding="utf-8")
    match = re.search(r"## From Python\n\n```python\n(.*?)```", text, re.S)
    assert match, "README.md has no Python example under 'From Python'"
    return match.group(1)


def test_the_readme_example_works_as_printed(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture
) -> None:
    monkeypatch.chdir(tmp_path)
    exec(compile(readme_python_snippet(), "README.md", "exec"), {"__name__": "readme"})
    first, second = capsys.readouterr().out.strip().splitlines()
    assert first.startswith("reached ") and str(tmp_path / "logs" / "scene2") in first
    assert second.startswith("reached | scene scene2 | stack paper with own planner | seed 3"), second


def test_the_log_names_the_components_the_caller_passed(tmp_path: Path) -> None:
    from gridnav_bullet.planning.grid_astar import make_grid_astar

    scene = load_scene("scene1", {"time_limit": 0.5})
    mine = make_grid_astar({"margin": 0.15}, scene.context("planner"))
    result = run(scene, components={"planner": mine}, log_path=tmp_path / "own.mcap")
    md = read(result.log_path).metadata
    assert result.stack == md["stack"] == "paper with own planner"
    assert md["planner"] == f"{type(mine).__module__}.{type(mine).__qualname__}"
    assert md["controller"] == "tunnel"


# ----------------------------------------------------------------------------------------------------------
# 4. the stack named, one JSON record, logs under the current folder
# ----------------------------------------------------------------------------------------------------------


def test_a_generated_office_runs_the_paper_stack_and_the_line_names_it() -> None:
    scene = load_scene_ref("office:7")
    assert scene.body.stack == "paper" and scene.component("planner")["type"] == "lattice"
    assert load_scene_ref("office:7", ["stack=baseline"]).body.stack == "baseline"
    assert load_scene_ref("field:7").body.stack == "paper"  # a generated field too
    assert load_scene_ref("field:7", ["stack=baseline"]).body.stack == "baseline"
    result = RunResult("office7", 0, scene.body.stack, "reached", "", RunMetrics(sim_time=1.0), None)
    assert result.line().startswith("reached | scene office7 | stack paper | seed 0 | time 1.0 s")


def test_run_json_and_play_json_are_the_same_record(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture
) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["run", "scene1", *SHORT, "--seed", "2", "--json"]) in (0, 1)
    ran = json.loads(capsys.readouterr().out)
    (log,) = (tmp_path / "logs" / "scene1").glob("*.mcap")  # the current folder's logs/
    assert ran["log"] == str(log.resolve()) or Path(ran["log"]).resolve() == log.resolve()
    assert main(["play", str(ran["log"]), "--json"]) == 0
    played = json.loads(capsys.readouterr().out)  # one log: its record, not a list
    runs = played.pop("recoveries")  # play also counts the runs of the stack's recoveries
    assert played == ran and list(runs) == ["wait_for_start", "replan", "safety_replan", "backup"]
    assert ran["seed"] == 2 and ran["stack"] == "paper" and isinstance(ran["sim_time"], float)
    assert ran["sim_time"] == 1.0 and ran["components"]["planner"] == "lattice"


def test_play_json_of_an_unfinished_log_keeps_the_keys_and_types(synthetic_log: Path, tmp_path: Path) -> None:
    unfinished = write_synthetic_run(tmp_path / "cut.mcap", seed=9, finish=False).path
    done, cut = (
        report_dict(report_from_log(read(synthetic_log))),
        report_dict(report_from_log(read(unfinished))),
    )
    assert list(done) == list(cut)
    assert cut["outcome"] == "unfinished" and cut["seed"] == 9 and isinstance(cut["sim_time"], float)


# ----------------------------------------------------------------------------------------------------------
# 5. the refined map as a ROS map_server pair
# ----------------------------------------------------------------------------------------------------------


def test_save_ros_round_trips_through_a_scene_world_map(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    out = tmp_path / "maps" / "scene1-refined.yaml"
    assert main(["map", "scene1", "--save-ros", str(out)]) == 0
    scene = load_scene("scene1")
    refined = scene.build("refiner").refine(scene.prior_map())
    back = load_ros_map(out)
    assert back.resolution == refined.resolution and np.allclose(back.origin, refined.origin)
    np.testing.assert_array_equal(back.prob > 0.5, refined.prob > 0.5)
    assert (refined.prob > 0.5).sum() > (scene.prior_map().prob >= 0.5).sum()  # refinement added cells
    loaded = scene_from_dict(
        {
            "name": "from-saved-map",
            "world": {"map": str(out)},
            "start": [1.0, 1.0, 0.0],
            "goal": [2.0, 1.0],
        }
    )
    np.testing.assert_array_equal(loaded.truth_source_grid().prob > 0.5, refined.prob > 0.5)
    capsys.readouterr()
    assert main(["map", "scene1", "--save-ros", str(out)]) == 2  # refuses to overwrite
    one_line_error(capsys, "--save-ros", "exists")


# ----------------------------------------------------------------------------------------------------------
# 6. scene names and error wording
# ----------------------------------------------------------------------------------------------------------


def test_a_misspelt_scene_name_gets_a_suggestion_and_the_list() -> None:
    with pytest.raises(BadInput) as exc:
        load_scene("scen2")
    msg = exc.value.line()
    assert "did you mean 'scene2'?" in msg and "faults/kidnap" in msg and "office:<seed>" in msg
    with pytest.raises(BadInput, match="did you mean 'faults/kidnap'"):
        load_scene("kidnp")


def test_fault_scenes_by_name() -> None:
    expected = paths.SCENES_DIR / "faults" / "kidnap.yaml"
    assert paths.resolve_scene_name("kidnap") == expected == paths.resolve_scene_name("faults/kidnap")
    assert load_scene("faults/kidnap").name == load_scene("kidnap").name == "fault_kidnap"


@pytest.mark.parametrize(
    ("override", "words"),
    [
        ("goal=[1]", "expected a list of 2 values or a list of 3 values, got [1]"),
        ("world.bounds=[a]", "expected a list of 4 values or null"),
        ("goal.x=1", "holds the value"),
    ],
)
def test_type_errors_speak_the_users_words(override: str, words: str) -> None:
    with pytest.raises(BadInput) as exc:
        load_scene("scene1", [override])
    msg = exc.value.line()
    assert words in msg
    assert not re.search(r"\b(tuple|NoneType|float|int|list|dict)\b \|", msg) and "NoneType" not in msg


def test_relocalize_blames_the_localizer_option(short_log: Path, capsys: pytest.CaptureFixture) -> None:
    assert main(["relocalize", str(short_log), "--localizer", "nope"]) == 2
    err = one_line_error(capsys, "unknown localizer 'nope'")
    assert err.startswith("gridnav: error: --localizer") and "--set" not in err


# ----------------------------------------------------------------------------------------------------------
# 7. animate, SIGTERM
# ----------------------------------------------------------------------------------------------------------


def test_the_blitted_frame_equals_a_full_redraw(short_log: Path) -> None:
    log = read(short_log)
    fast, full = animate.ReplayScene(log, blit=True), animate.ReplayScene(log, blit=False)
    for t in (0.0, 0.5, float(log.pose_true.t[-1])):
        fast.show(t)
        full.show(t)
        a, b = fast.rgb().astype(int), full.rgb().astype(int)
        assert np.mean(np.abs(a - b) > 40) < 0.001, t


def test_the_replay_marks_start_and_goal(short_log: Path) -> None:
    scene = animate.ReplayScene(read(short_log))
    labels = [t.get_text() for t in scene.ax.get_legend().get_texts()]
    assert "start" in labels and "goal" in labels
    marks = {
        line.get_label(): line.get_xydata()[0].tolist()
        for line in scene.ax.get_lines()
        if line.get_label() in ("start", "goal")
    }
    start, goal = load_scene("scene1").body.start, load_scene("scene1").body.goal
    assert marks["start"] == pytest.approx(list(start[:2])) and marks["goal"] == pytest.approx(list(goal[:2]))


def test_long_runs_skip_frames() -> None:
    times = animate.frame_times(0.0, 1000.0, 10.0, 1.0, max_frames=600)
    assert len(times) <= 600 and times[0] == 0.0 and times[-1] == 1000.0
    assert len(animate.frame_times(0.0, 10.0, 10.0, 1.0, max_frames=600)) == 101  # short runs untouched


def test_the_progress_bar_only_on_a_terminal(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(sys.stderr, "isatty", lambda: False, raising=False)
    assert animate.default_progress() is None
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True, raising=False)
    assert animate.default_progress() is not None


def test_sigterm_finishes_the_log_with_outcome_aborted(tmp_path: Path) -> None:
    proc, log_path = start_child(tmp_path, pause_at=2.0)
    try:
        read_until(proc, 2.0)
        proc.send_signal(signal.SIGTERM)
        proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode != 0
    assert_aborted(log_path, "terminated (SIGTERM)", "Terminated")


def test_sweep_checks_its_folder_and_plot_before_any_run(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    spec = tmp_path / "spec.yaml"
    spec.write_text("name: t\nscenes: [scene1]\nseeds: [0]\nrecord: false\n")
    (tmp_path / "f").touch()
    assert main(["sweep", str(spec), "-o", str(tmp_path / "f" / "out")]) == 2
    one_line_error(capsys, "-o", "is a file, not a folder")
    assert (
        main(["sweep", str(spec), "-o", str(tmp_path / "out"), "--plot", str(tmp_path / "f" / "p.png")]) == 2
    )
    one_line_error(capsys, "--plot", "is a file, not a folder")
    assert not list((tmp_path / "out").glob("runs/*.json"))  # nothing ran
