"""Input hardening: broken scene and map files through ``gridnav run FILE --no-log`` give one clear line and
exit 2, never a traceback or a hang; a random mutation may happen to be valid and then runs (exit 0 or 1),
a fixed broken file never does."""

from __future__ import annotations

import copy
import io
import os
import subprocess
import sys
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from PIL import Image

from gridnav_bullet.cli import main

REPO = Path(__file__).resolve().parents[2]
SCENE = yaml.safe_load((REPO / "scenes" / "scene1.yaml").read_text())
SHORT = ["--set", "time_limit=0.2"]  # a mutant that is valid runs for a moment only

NASTY = [
    None,
    "",
    "x",
    -1,
    0,
    10**30,
    -1e308,
    float("nan"),
    float("inf"),
    [],
    {},
    [1, 2],
    [[0, 0, 1]],
    True,
    {"type": "nope"},
    "é\u0000",
]


def cli(argv: list[str]) -> tuple[int, str]:
    err, out = io.StringIO(), io.StringIO()
    with redirect_stderr(err), redirect_stdout(out):
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse
            code = int(exc.code or 0)
    return code, err.getvalue()


def assert_clean(code: int, err: str) -> None:
    """Exit 0/1 (it ran) or 2 with exactly one line 'gridnav: error: ...' and no traceback."""
    assert "Traceback" not in err, err
    assert code in (0, 1, 2), (code, err)
    if code == 2:
        lines = [ln for ln in err.splitlines() if ln.strip()]
        assert len(lines) == 1 and lines[0].startswith("gridnav: error: "), err


def paths_of(doc: Any, prefix: tuple = ()) -> list[tuple]:
    """Every key path (dict keys and list indices) of a nested document."""
    out = [prefix] if prefix else []
    if isinstance(doc, dict):
        for k, v in doc.items():
            out += paths_of(v, (*prefix, k))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            out += paths_of(v, (*prefix, i))
    return out


SCENE_PATHS = paths_of(SCENE)


def mutate(doc: dict, path: tuple, value: Any, delete: bool) -> dict:
    doc = copy.deepcopy(doc)
    node = doc
    for key in path[:-1]:
        node = node[key]
    if delete and isinstance(node, dict):
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return doc


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    edits=st.lists(
        st.tuples(st.sampled_from(SCENE_PATHS), st.sampled_from(NASTY), st.booleans()), min_size=1, max_size=3
    )
)
def test_mutated_scene_files_fail_cleanly(tmp_path: Path, edits: list) -> None:
    doc = SCENE
    for path, value, delete in edits:
        try:
            doc = mutate(doc, path, value, delete)
        except (KeyError, IndexError, TypeError):  # an earlier edit removed or replaced the parent
            continue
    f = tmp_path / "mutant.yaml"
    f.write_text(yaml.dump(doc, allow_unicode=True))  # yaml.dump writes nan/inf as .nan/.inf
    assert_clean(*cli(["run", str(f), "--no-log", *SHORT]))


RAW_SCENES = {
    "python_object": "!!python/object/apply:os.system ['echo pwned']\n",
    "python_name": "name: !!python/name:os.system\nworld: {bounds: [0, 0, 5, 5]}\nstart: [1, 1, 0]\ngoal: [4, 4]\n",
    "not_utf8": b"name: \xff\xfe\x00bad\n",
    "binary": bytes(range(256)) * 4,
    "empty": "",
    "a_list": "- 1\n- 2\n",
    "deep": "a: " + "[" * 5000 + "]" * 5000 + "\n",
    "aliases": "a: &a [1, 1, 1, 1, 1, 1, 1, 1]\n"
    + "".join(
        f"{c}: &{c} [*{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}]\n"
        for p, c in zip("abcdefg", "bcdefgh", strict=True)
    )
    + "name: *h\n",
    "alias_cycle": "a: &a [1, *a]\nname: x\n",
    "tab_indent": "name: x\n\tworld: 1\n",
    "huge_world": "name: big\nworld: {bounds: [0, 0, 1.0e6, 1.0e6]}\nstart: [1, 1, 0]\ngoal: [4, 4]\n",
    "zero_world": "name: z\nworld: {bounds: [0, 0, 0, 0]}\nstart: [0, 0, 0]\ngoal: [0, 0]\n",
    "nan_start": "name: n\nworld: {bounds: [0, 0, 5, 5]}\nstart: [.nan, 1, 0]\ngoal: [4, 4]\n",
    "tiny_resolution": "name: r\nworld: {bounds: [0, 0, 5, 5]}\nstart: [1, 1, 0]\ngoal: [4, 4]\nprior: {resolution: 1.0e-9}\n",
    "events_not_list": "name: e\nworld: {bounds: [0, 0, 5, 5]}\nstart: [1, 1, 0]\ngoal: [4, 4]\nevents: 7\n",
    "event_bad_type": "name: e\nworld: {bounds: [0, 0, 5, 5]}\nstart: [1, 1, 0]\ngoal: [4, 4]\n"
    "events: [{type: meteor, at_time: 1}]\n",
    "safety_bad": "name: s\nworld: {bounds: [0, 0, 5, 5]}\nstart: [1, 1, 0]\ngoal: [4, 4]\nsafety: {margin: -1}\n",
    "safety_not_a_mapping": "name: s\nworld: {bounds: [0, 0, 5, 5]}\nstart: [1, 1, 0]\ngoal: [4, 4]\nsafety: 7\n",
    "safety_unknown_key": "name: s\nworld: {bounds: [0, 0, 5, 5]}\nstart: [1, 1, 0]\ngoal: [4, 4]\n"
    "safety: {marginn: 0.1}\n",
}


@pytest.mark.parametrize("name", sorted(RAW_SCENES))
def test_raw_scene_files_fail_cleanly(tmp_path: Path, name: str) -> None:
    text = RAW_SCENES[name]
    f = tmp_path / f"{name}.yaml"
    f.write_bytes(text if isinstance(text, bytes) else text.encode("utf-8"))
    code, err = cli(["run", str(f), "--no-log", *SHORT])
    assert code == 2, (code, err)  # every one of them is refused at load, none runs
    assert_clean(code, err)
    if name.startswith("safety"):
        assert ": safety" in err, err  # the line names the section


# --- map files ------------------------------------------------------------------------------------------

MAP_DOC = {
    "image": "map.pgm",
    "resolution": 0.05,
    "origin": [0.0, 0.0, 0.0],
    "negate": 0,
    "occupied_thresh": 0.65,
    "free_thresh": 0.196,
}


def write_map(d: Path, doc: Any, image: bytes | None) -> Path:
    if image is not None:
        (d / "map.pgm").write_bytes(image)
    y = d / "map.yaml"
    y.write_bytes(doc if isinstance(doc, bytes) else yaml.dump(doc).encode())
    return y


def good_image(w: int = 100, h: int = 80) -> bytes:
    img = np.full((h, w), 254, dtype=np.uint8)
    img[:2, :] = img[-2:, :] = img[:, :2] = img[:, -2:] = 0
    buf = io.BytesIO()
    Image.fromarray(img).save(buf, format="PPM")
    return buf.getvalue()


def map_scene(d: Path, map_yaml: Path) -> Path:
    f = d / "scene.yaml"
    f.write_text(
        yaml.dump(
            {"name": "m", "world": {"map": str(map_yaml)}, "start": [1.0, 1.0, 0.0], "goal": [4.0, 3.0]}
        )
    )
    return f


MAP_VALUES = st.sampled_from(NASTY + ["map.pgm", "missing.pgm", 0.05, [0, 0], [0, 0, 1.0], 2, 0.5])


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    key=st.sampled_from([*MAP_DOC, "mode"]),
    value=MAP_VALUES,
    image=st.sampled_from(["good", "garbage", "empty", "none", "header_only", "bomb"]),
)
def test_broken_map_files_fail_cleanly(tmp_path: Path, key: str, value: Any, image: str) -> None:
    images = {
        "good": good_image(),
        "garbage": bytes(np.random.default_rng(0).integers(0, 256, 3000, dtype=np.uint8)),
        "empty": b"",
        "none": None,
        "header_only": b"P5\n100 80\n255\n",
        "bomb": b"P5\n100000 100000\n255\n" + b"\x00" * 1000,
    }
    d = tmp_path / f"{key}-{image}"
    d.mkdir(exist_ok=True)
    doc = {**MAP_DOC, key: value}
    scene = map_scene(d, write_map(d, doc, images[image]))
    assert_clean(*cli(["run", str(scene), "--no-log", *SHORT]))


@pytest.mark.parametrize(
    "doc",
    [b"image: map.pgm\nresolution: \xff\n", b"!!python/object/apply:os.system ['echo pwned']\n", b"[1, 2]\n"],
)
def test_raw_map_files_fail_cleanly(tmp_path: Path, doc: bytes) -> None:
    scene = map_scene(tmp_path, write_map(tmp_path, doc, good_image()))
    code, err = cli(["run", str(scene), "--no-log", *SHORT])
    assert_clean(code, err)
    assert code == 2


# --- real processes ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["python_object", "not_utf8", "deep", "nan_start", "aliases", "safety_bad"])
def test_real_process_prints_one_line_and_exits_2(tmp_path: Path, name: str) -> None:
    text = RAW_SCENES[name]
    f = tmp_path / f"{name}.yaml"
    f.write_bytes(text if isinstance(text, bytes) else text.encode("utf-8"))
    proc = subprocess.run(
        [sys.executable, "-m", "gridnav_bullet", "run", str(f), "--no-log"],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=REPO,
        env={**os.environ, "PYTHONPATH": str(REPO)},
    )
    assert proc.returncode == 2
    assert_clean(proc.returncode, proc.stderr)
    assert not (tmp_path / "pwned").exists()
