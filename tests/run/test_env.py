"""The gymnasium environment ``gridnav_bullet/Navigate-v0``: passes gymnasium's checker, is deterministic
from ``reset(seed=...)``, runs the same step for step as ``gridnav run`` when the navigator drives (its log
equals the run's message for message), and lets an agent drive with the scene's localizer running."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

from gymnasium.utils.env_checker import check_env  # noqa: E402

from gridnav_bullet.errors import BadInput  # noqa: E402
from gridnav_bullet.geometry import Pose2  # noqa: E402
from gridnav_bullet.interfaces import Scan  # noqa: E402
from gridnav_bullet.recording.compare import compare_logs  # noqa: E402
from gridnav_bullet.run.env import ENV_ID, NavigateEnv, bin_scan  # noqa: E402
from gridnav_bullet.run.runner import run  # noqa: E402
from gridnav_bullet.scene import load_scene  # noqa: E402


def test_gymnasiums_checker_passes() -> None:
    env = gym.make(ENV_ID, scene="scene1", live="127.0.0.1:0")  # the foxglove render mode on a free port
    check_env(env.unwrapped)
    env.close()


def test_reset_with_a_seed_gives_the_same_episode() -> None:
    env = gym.make(ENV_ID, scene="scene2", overrides=["localizer.type=noisy", "localizer.level=0.2"])
    tracks = []
    for _ in range(2):
        obs, _ = env.reset(seed=7)
        track = [obs["estimate"].copy()]
        for _ in range(30):
            obs, *_ = env.step(np.array([0.3, 0.2], dtype=np.float32))
            track.append(obs["estimate"].copy())
        tracks.append(np.array(track))
    other, _ = env.reset(seed=8)
    env.close()
    assert np.array_equal(tracks[0], tracks[1])
    assert not np.array_equal(other["estimate"], tracks[0][0])  # another seed: another noise draw


def test_the_navigator_driving_is_the_run_step_for_step(tmp_path: Path) -> None:
    scene = load_scene("scene2", ["time_limit=25"])
    result = run(scene, seed=3, log_path=tmp_path / "run.mcap")
    env = gym.make(
        ENV_ID, scene="scene2", overrides=["time_limit=25"], driver="navigator", log_dir=tmp_path / "env"
    )
    env.reset(seed=3)
    steps, done, info = 0, False, {}
    while not done:
        _, _, terminated, truncated, info = env.step(env.action_space.sample())  # ignored
        steps += 1
        done = terminated or truncated
    env.close()
    assert info["outcome"] == result.outcome
    assert steps == round(result.metrics.sim_time * scene.body.rates.control) + 1  # control steps 0..k
    assert result.metrics.replans >= 1  # the run includes a stop and a replan
    (log,) = (tmp_path / "env").rglob("*.mcap")
    comparison = compare_logs(tmp_path / "run.mcap", log)
    assert comparison.identical, [d.line() for d in comparison.differences]
    assert comparison.messages > 1000


def test_an_agent_drives_and_the_localizer_runs(tmp_path: Path) -> None:
    env = NavigateEnv("scene1", log_dir=tmp_path)
    obs, info = env.reset(seed=0)
    assert obs["scan"].shape == (180,) and obs["scan"].min() < 8.0  # walls within range
    start = np.array(info["truth"])
    for _ in range(40):  # 2 s straight ahead at 0.4 m/s
        obs, reward, terminated, truncated, info = env.step([0.4, 0.0])
    moved = np.hypot(*(np.array(info["truth"][:2]) - start[:2]))
    assert 0.5 < moved < 0.85
    assert abs(obs["estimate"][0] - info["truth"][0]) < 0.1  # the particle filter tracks the drive
    assert obs["odometry"][3] == pytest.approx(0.4, abs=0.05)
    assert info["state"] == "planning" and not terminated and not truncated
    env.close()  # mid-episode: the log ends as aborted, readable
    from gridnav_bullet.recording import read

    (path,) = tmp_path.rglob("*.mcap")
    log = read(path)
    assert log.outcome is not None and log.outcome["outcome"] == "aborted"
    assert len(log.cmd) == 40 and np.allclose(log.cmd.v, 0.4)


def test_a_collision_terminates_with_a_penalty() -> None:
    env = NavigateEnv("scene1", overrides=["start=[1.2, 1.2, 3.14159]"])  # facing the wall behind the start
    env.reset(seed=0)
    terminated, info, reward, n = False, {}, 0.0, 0
    while not terminated and n < 200:
        _, reward, terminated, truncated, info = env.step([0.5, 0.0])
        n += 1
    env.close()
    assert info.get("outcome") == "collision" and terminated
    assert reward < -5.0


def test_bin_scan_takes_the_nearest_return_per_sector() -> None:
    angles = np.array([-3.0, -1.0, -0.9, 0.0, 1.0, 3.1])
    ranges = np.array([2.0, 5.0, 4.0, np.inf, np.nan, 1.0])
    scan = Scan(0.0, angles, ranges, 0.05, 8.0, Pose2(0.0, 0.0, 0.0))
    out = bin_scan(scan, 4)  # sectors [-pi, -pi/2), [-pi/2, 0), [0, pi/2), [pi/2, pi)
    assert out.tolist() == [2.0, 4.0, 8.0, 1.0]


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"driver": "robot"}, "driver"),
        ({"scan_bins": 0}, "scan_bins"),
        ({"render_mode": "human"}, "render_mode"),
    ],
)
def test_bad_arguments_name_the_field(kwargs: dict, field: str) -> None:
    with pytest.raises(BadInput, match=field):
        NavigateEnv("scene1", **kwargs)


def readme_env_snippet() -> str:
    import re

    text = (Path(__file__).resolve().parents[2] / "README.md").read_text(encoding="utf-8")
    match = re.search(r"## Your own controller, through gymnasium\n.*?```python\n(.*?)```", text, re.S)
    assert match, "README.md has no gymnasium example"
    return match.group(1)


def test_the_readme_controller_reaches_the_goal_as_printed(capsys: pytest.CaptureFixture) -> None:
    code = readme_env_snippet()
    assert len(code.strip().splitlines()) <= 20
    exec(compile(code, "README.md", "exec"), {"__name__": "readme"})
    assert capsys.readouterr().out.strip() == "reached t = 27.2 s true clearance 1.05 m"
