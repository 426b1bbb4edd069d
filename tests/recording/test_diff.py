"""gridnav diff / recording.compare: two logs of the same run compare equal, any changed message is found."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from gridnav_bullet.cli import main
from gridnav_bullet.interfaces import Command, Event
from gridnav_bullet.recording import RunRecorder
from gridnav_bullet.recording.compare import compare_logs, compare_paths


def _log(
    path: Path,
    *,
    started: str = "2000-01-01T00:00:00",
    speed: float = 0.5,
    wall: float = 1.0,
    contacts: int = 0,
    extra_event: bool = False,
) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    rec = RunRecorder(path, metadata={"scene": "x", "started_utc": started}, scene_text="name: x\n")
    for k in range(5):
        rec.cmd_vel(0.05 * k, Command(speed if k == 3 else 0.5, 0.0), True)
        rec.event(Event(0.05 * k, "plan", f"step {k}", "info", {"k": k}))
    if extra_event:
        rec.event(Event(0.3, "replan", "again", "info", {}))
    metrics = {
        "wall_time": wall,
        "real_time_factor": 10.0 / wall,
        "plan_time": wall / 3,
        "contacts": contacts,
    }
    rec.finish({"outcome": "reached", "reason": "", "metrics": metrics})
    return path


def test_logs_of_the_same_run_are_identical_whatever_their_wall_clock(tmp_path: Path) -> None:
    a = _log(tmp_path / "a.mcap")
    b = _log(tmp_path / "b.mcap", started="2030-06-01T12:00:00", wall=7.0)
    result = compare_logs(a, b)
    assert result.identical, result.differences
    assert (result.messages, result.topics) == (15, 3)  # /cmd_vel, /events, /events/data


def test_a_changed_message_is_found_with_its_topic_index_time_and_field(tmp_path: Path) -> None:
    result = compare_logs(_log(tmp_path / "a.mcap"), _log(tmp_path / "b.mcap", speed=0.4))
    assert [(d.topic, d.index, d.log_time) for d in result.differences] == [("/cmd_vel", 3, 150_000_000)]
    assert "linear.x: 0.5 != 0.4" in result.differences[0].what


def test_an_extra_message_and_a_changed_metric_are_differences(tmp_path: Path) -> None:
    result = compare_logs(_log(tmp_path / "a.mcap"), _log(tmp_path / "b.mcap", extra_event=True, contacts=2))
    where = {d.topic: d for d in result.differences}
    assert "metrics.contacts: 0 != 2" in where["metadata:outcome"].what
    assert where["/events"].index == 5 and "5 messages != 6 messages" in where["/events"].what


def test_folders_are_matched_by_file_name(tmp_path: Path) -> None:
    for side in ("before", "after"):
        _log(tmp_path / side / "r1.mcap")
    _log(tmp_path / "before" / "r2.mcap")
    results = compare_paths(tmp_path / "before", tmp_path / "after")
    assert [(r.a.name, r.identical) for r in results] == [("r1.mcap", True), ("r2.mcap", False)]
    assert "r2.mcap is missing" in results[1].differences[0].what


def test_diff_exit_codes(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    a, b = _log(tmp_path / "a.mcap"), _log(tmp_path / "b.mcap")
    c = _log(tmp_path / "c.mcap", speed=0.1)
    assert main(["diff", str(a), str(b)]) == 0
    assert "identical" in capsys.readouterr().out
    assert main(["diff", str(a), str(c)]) == 1
    assert "/cmd_vel #3 at 0.150 s: linear.x" in capsys.readouterr().out
    assert main(["diff", str(a), str(tmp_path / "missing.mcap")]) == 2
    assert "missing.mcap: does not exist" in capsys.readouterr().err
    (tmp_path / "junk.mcap").write_bytes(b"not a log")
    assert main(["diff", str(a), str(tmp_path / "junk.mcap")]) == 2


def test_the_behaviour_reference_covers_the_fast_matrix_and_every_fault_scene(tmp_path: Path) -> None:
    from gridnav_bullet.experiments.spec import expand, load_spec
    from gridnav_bullet.testing.matrix import FAULT_SCENES, select_cases

    spec = load_spec(Path(__file__).resolve().parents[2] / "sweeps" / "behaviour.yaml")
    assert spec.record
    runs = {(t.scene, t.seed, json.dumps(t.overrides, sort_keys=True)) for t in expand(spec, tmp_path)}
    for case in select_cases():
        key = (case.scene, case.seed, json.dumps(case.scene_overrides(), sort_keys=True))
        assert key in runs, case.id
    assert set(FAULT_SCENES) <= {t.scene for t in expand(spec, tmp_path)}
