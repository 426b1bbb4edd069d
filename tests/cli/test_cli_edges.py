"""The command line's small edges: plot's output folder, play --json's shape, the help's log names, an
interrupted run naming its log, the exit codes documented, diff on two ``run --out`` folders, a bad sweep
spec leaving no folder, and the README's commands writing only into ignored folders."""

from __future__ import annotations

import fnmatch
import json
import shlex
from pathlib import Path

import pytest
from helpers.cli import one_line_error
from helpers.recording import write_synthetic_run

from gridnav_bullet.cli import build_parser, main
from gridnav_bullet.recording import read
from gridnav_bullet.run import episode
from gridnav_bullet.run.results import default_log_path
from gridnav_bullet.scene import load_scene
from gridnav_bullet.scene.presets import STACKS

REPO = Path(__file__).resolve().parents[2]
SHORT = ["--set", "time_limit=0.5"]


@pytest.fixture(scope="module")
def synthetic_logs(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    folder = tmp_path_factory.mktemp("synthetic")
    return [write_synthetic_run(folder / f"run{seed}.mcap", seed=seed).path for seed in (3, 4)]


def subcommand_parsers() -> dict[str, object]:
    parser = build_parser()
    (sub,) = [a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction"]
    return dict(sub.choices)


# --- plot -o ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["x.png", "fig.PDF"])
def test_plot_refuses_an_image_name_for_its_output_folder(
    synthetic_logs: list[Path], tmp_path: Path, capsys: pytest.CaptureFixture, name: str
) -> None:
    assert main(["plot", str(synthetic_logs[0]), "-o", str(tmp_path / name)]) == 2
    one_line_error(capsys, f"-o: {tmp_path / name}: give a folder, not an image file", "-o figures/")
    assert not (tmp_path / name).exists()


# --- play --json ------------------------------------------------------------------------------------------


def test_play_json_is_an_object_for_one_log_and_a_list_for_several(
    synthetic_logs: list[Path], capsys: pytest.CaptureFixture
) -> None:
    assert main(["play", str(synthetic_logs[0]), "--json"]) == 0
    one = json.loads(capsys.readouterr().out)
    assert isinstance(one, dict) and one["seed"] == 3
    assert main(["play", *map(str, synthetic_logs), "--json"]) == 0
    several = json.loads(capsys.readouterr().out)
    assert isinstance(several, list) and [r["seed"] for r in several] == [3, 4] and several[0] == one
    help_text = subcommand_parsers()["play"].format_help()
    assert "for one log its record (an object" in " ".join(help_text.split())


# --- the help's log names ---------------------------------------------------------------------------------


def test_the_help_examples_name_logs_as_run_writes_them(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Every .mcap an example reads is either written by an earlier example (--out FILE.mcap) or a pattern
    that matches the name gridnav run gives a log by default."""
    monkeypatch.chdir(tmp_path)
    names = [
        default_log_path(load_scene(scene, [f"stack={stack}"]), seed).relative_to(tmp_path).as_posix()
        for scene in ("scene1", "scene2")
        for stack in STACKS
        for seed in (0, 3)
    ]
    checked = 0
    for name, sub in subcommand_parsers().items():
        written: set[str] = set()
        for line in (sub.epilog or "").splitlines():
            words = shlex.split(line.split("#")[0]) if line.strip().startswith("gridnav") else []
            for i, word in enumerate(words):
                if not word.endswith(".mcap"):
                    continue
                if i > 0 and words[i - 1] == "--out":
                    written.add(word)
                    continue
                checked += 1
                if word in written:
                    continue
                assert any(fnmatch.fnmatch(made, word) for made in names), (
                    f"gridnav {name} --help: {word} is neither written by an example nor matches a log name "
                    f"gridnav run writes, such as {names[0]}"
                )
    assert checked >= 5


# --- an interrupted run -----------------------------------------------------------------------------------


def test_an_interrupted_run_prints_where_its_log_went(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture
) -> None:
    monkeypatch.chdir(tmp_path)
    advance, steps = episode.Episode.advance, []

    def ctrl_c_after_20_steps(self: episode.Episode, *args: object, **kwargs: object) -> object:
        steps.append(1)
        if len(steps) > 20:
            raise KeyboardInterrupt
        return advance(self, *args, **kwargs)

    monkeypatch.setattr(episode.Episode, "advance", ctrl_c_after_20_steps)
    assert main(["run", "scene1"]) == 130
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1] == "gridnav: interrupted"
    (log,) = (tmp_path / "logs" / "scene1").glob("*.mcap")
    assert err[-2] == f"gridnav: the log of the interrupted run: {log}"
    assert read(log).outcome["outcome"] == "aborted"


# --- exit codes -------------------------------------------------------------------------------------------


def test_the_exit_codes_of_interrupts_are_documented(capsys: pytest.CaptureFixture) -> None:
    top = " ".join(build_parser().format_help().split())
    assert "130 interrupted (Ctrl-C), 143 terminated (SIGTERM)" in top
    readme = " ".join((REPO / "README.md").read_text(encoding="utf-8").split())
    codes = readme[readme.index("Exit codes: 0") :].split(".")[0]
    assert "130 interrupted by Ctrl-C" in codes and "143 terminated by SIGTERM" in codes


# --- diff on run --out folders ----------------------------------------------------------------------------


def test_diff_matches_the_logs_of_two_run_out_folders(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture
) -> None:
    monkeypatch.chdir(tmp_path)
    for folder, seed in (("a", "0"), ("b", "0"), ("c", "1")):
        assert main(["run", "scene1", *SHORT, "--seed", seed, "--out", folder]) in (0, 1)
    capsys.readouterr()
    assert main(["diff", "a", "b"]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    assert out[-1].startswith("1 log(s), ") and out[-1].endswith(": identical"), out
    assert main(["diff", "a", "c"]) == 1  # another seed: another file name, both sides missing one
    assert "scene1/seed0-paper.mcap is missing in c" in capsys.readouterr().out
    (tmp_path / "empty1").mkdir()
    (tmp_path / "empty2").mkdir()
    assert main(["diff", "empty1", "empty2"]) == 2
    one_line_error(capsys, "no .mcap files in empty1 or empty2, nor in their subfolders")


# --- a bad sweep spec -------------------------------------------------------------------------------------


def test_a_bad_sweep_spec_leaves_no_output_folder(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    spec = tmp_path / "bad.yaml"
    spec.write_text("name: t\nscenes: [scene1]\nset: {planner.typo: 3}\n")
    assert main(["sweep", str(spec), "-o", str(tmp_path / "out" / "deeper")]) == 2
    one_line_error(capsys, "set.planner.typo")
    assert not (tmp_path / "out").exists()


# --- the README's commands --------------------------------------------------------------------------------

#: options of the gridnav commands that name what they write
OUTPUT_OPTIONS = ("-o", "--out", "--save-ros", "--plot")
#: where the README's commands may write: folders git ignores, and the figure the README shows (the
#: headline sweep's command redraws it in place)
IGNORED = ("logs/", "out/", "dist/")
REDRAWN = ("docs/img/headline.png",)


def test_the_readme_commands_write_only_into_ignored_folders() -> None:
    gitignore = (REPO / ".gitignore").read_text(encoding="utf-8").split()
    assert {"logs/*", "/out/", "dist/"} <= set(gitignore)
    commands, fence = [], None  # the lines of the README's shell blocks (a fence without a language)
    for line in (REPO / "README.md").read_text(encoding="utf-8").splitlines():
        if line.startswith("```"):
            fence = line if fence is None else None
        elif fence == "```":
            commands.append(line.split("#")[0])
    outputs = []
    for command in commands:
        for part in command.split("&&"):
            words = shlex.split(part)
            if words[:1] == ["gridnav"]:
                outputs += [words[i + 1] for i, w in enumerate(words[:-1]) if w in OUTPUT_OPTIONS]
            if words[:2] == ["pip", "wheel"]:
                assert "-w" in words, f"{part.strip()}: the wheel lands in the repository's folder"
                outputs.append(words[words.index("-w") + 1])
    assert len(outputs) >= 8
    stray = [o for o in outputs if not o.startswith(IGNORED) and o not in REDRAWN]
    assert not stray, f"README commands write outside the ignored folders: {stray}"
