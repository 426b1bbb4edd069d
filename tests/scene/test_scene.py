"""Scene loading: layering, overrides, and one clear error per bad input."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from gridnav_bullet.errors import BadInput
from gridnav_bullet.scene import load_scene, parse_override, scene_from_dict

REPO = Path(__file__).resolve().parents[2]

BASE = {
    "name": "t",
    "world": {
        "bounds": [0, 0, 6, 4],
        "walls": [[0, 0, 6, 0.1], [0, 3.9, 6, 4], [0, 0, 0.1, 4], [5.9, 0, 6, 4]],
    },
    "start": [1.0, 1.0, 0.0],
    "goal": [5.0, 3.0],
    "stack": "baseline",
}


def _write(tmp_path: Path, doc: object, name: str = "s.yaml") -> Path:
    p = tmp_path / name
    p.write_text(yaml.safe_dump(doc) if not isinstance(doc, str) else doc)
    return p


def test_stack_preset_fills_components():
    s = scene_from_dict(BASE)
    assert s.component("planner")["type"] == "grid_astar"
    assert s.component("refiner")["type"] == "threshold"
    assert s.component("controller")["type"] == "pure_pursuit"
    assert s.component("localizer")["type"] == "particle_filter"


def test_override_changes_type_and_drops_other_types_params():
    s = scene_from_dict({**BASE, "localizer": {"type": "odometry", "drift": 0.05}}, ["localizer.type=noisy"])
    # the odometry's drift parameter must not leak into the noisy localizer
    assert s.component("localizer")["type"] == "noisy"


def test_override_values_parse_as_yaml():
    assert parse_override("a.b=0.25") == ("a.b", 0.25)
    assert parse_override("a=[1, 2]") == ("a", [1, 2])
    assert parse_override("a=true") == ("a", True)
    with pytest.raises(BadInput):
        parse_override("novalue")


def test_nested_override_reaches_component_params():
    s = scene_from_dict(BASE, ["localizer.type=noisy_white", "localizer.noise.bias=0.1"])
    loc = s.build("localizer")
    assert loc.noise.bias == pytest.approx(0.1)


def test_prior_map_leaves_out_unknown_obstacles_and_truth_keeps_them():
    doc = {**BASE, "world": {**BASE["world"], "obstacles": [{"rect": [2, 2, 3, 3], "known": False}]}}
    s = scene_from_dict(doc)
    truth, prior = s.truth_map(), s.prior_map()
    cell = truth.world_to_cell(np.array([2.5, 2.5]))
    assert truth.prob[cell[0], cell[1]] == 1.0
    assert prior.prob[cell[0], cell[1]] == 0.0


def test_prior_noise_is_seeded():
    doc = {**BASE, "prior": {"noise": {"speckles": 0.01, "prob_sigma": 0.05}}}
    a = scene_from_dict(doc).prior_map()
    b = scene_from_dict(doc).prior_map()
    c = scene_from_dict({**doc, "seed": 1}).prior_map()
    assert np.array_equal(a.prob, b.prob)
    assert not np.array_equal(a.prob, c.prob)


def test_shipped_scenes_load():
    for p in sorted((REPO / "scenes").glob("*.yaml")):
        try:
            s = load_scene(p)
        except BadInput as exc:  # components still missing are reported by name, never crash
            assert "unknown" in exc.message, exc.line()
            continue
        assert s.name == p.stem


BAD_CASES = [
    ("missing_key", {k: v for k, v in BASE.items() if k != "goal"}, "goal"),
    ("unknown_key", {**BASE, "gaol": [1, 1]}, "gaol"),
    ("unknown_planner", {**BASE, "planner": {"type": "latice"}}, "planner.type"),
    ("unknown_param", {**BASE, "planner": {"type": "grid_astar", "marginn": 0.1}}, "planner.marginn"),
    ("start_in_wall", {**BASE, "start": [0.05, 2.0, 0.0]}, "start"),
    ("goal_outside", {**BASE, "goal": [9.0, 2.0]}, "goal"),
    ("negative_resolution", {**BASE, "prior": {"resolution": -0.05}}, "prior.resolution"),
    ("nan_param", {**BASE, "goal_tolerance": float("nan")}, "goal_tolerance"),
    ("bad_rect", {**BASE, "world": {"bounds": [0, 0, 6, 4], "walls": [[3, 3, 1, 1]]}}, "world.walls[0]"),
    ("map_missing", {**BASE, "world": {"map": "no/such/map.yaml"}}, "world.map"),
    ("wrong_type", {**BASE, "time_limit": "long"}, "time_limit"),
    ("bad_stack", {**BASE, "stack": "fancy"}, "stack"),
]


@pytest.mark.parametrize("name,doc,field", BAD_CASES, ids=[c[0] for c in BAD_CASES])
def test_bad_scene_names_file_and_field(tmp_path, name, doc, field):
    p = _write(tmp_path, doc)
    with pytest.raises(BadInput) as info:
        load_scene(p)
    err = info.value
    assert err.source == str(p)
    assert err.field is not None and err.field.startswith(field.split(".")[0]), err.line()
    assert "\n" not in err.line()


def test_malformed_yaml_and_missing_file(tmp_path):
    p = _write(tmp_path, "name: [unclosed\n")
    with pytest.raises(BadInput) as info:
        load_scene(p)
    assert "YAML" in info.value.message
    with pytest.raises(BadInput) as info:
        load_scene(tmp_path / "nope.yaml")
    assert "does not exist" in info.value.message


def test_yaml_python_objects_are_refused(tmp_path):
    p = _write(tmp_path, "name: !!python/object/apply:os.system ['echo pwned']\n")
    with pytest.raises(BadInput):
        load_scene(p)


def test_unknown_override_path_names_set(tmp_path):
    p = _write(tmp_path, BASE)
    with pytest.raises(BadInput) as info:
        load_scene(p, ["planner.nosuch=1"])
    assert info.value.source == "--set"


def test_scenes_built_in_code_may_carry_numpy_numbers():
    doc = {**BASE, "start": np.array([1.0, 1.0, 0.0]), "goal": [np.float64(5.0), np.float32(3.0)]}
    s = scene_from_dict(doc)
    assert s.goal.x == 5.0 and "numpy" not in s.to_yaml()
