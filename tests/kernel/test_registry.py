"""Third-party components in the registry: their parameters are checked like a built-in's (a declared
dataclass, or none and then no key, or ANY_PARAMS), a built-in's name is not taken by accident (register()
refuses without replace=True; an entry point never replaces one), and a run with a component other than
the stack's says so in its result line, its log's metadata and its file name, while a run with the
stack's own components keeps its label."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from gridnav_bullet import registry
from gridnav_bullet.control.pure_pursuit import make_pure_pursuit
from gridnav_bullet.errors import BadInput
from gridnav_bullet.interfaces import ComponentContext
from gridnav_bullet.params import parse_params, require
from gridnav_bullet.planning.grid_astar import make_grid_astar
from gridnav_bullet.recording import read
from gridnav_bullet.run.episode import stack_label
from gridnav_bullet.run.results import default_log_path, differing_components, scene_stack_label
from gridnav_bullet.run.runner import run
from gridnav_bullet.scene import load_scene


@pytest.fixture(autouse=True)
def clean_registry(monkeypatch: pytest.MonkeyPatch) -> None:
    """Each test registers into empty tables (restored afterwards)."""
    monkeypatch.setattr(registry, "_REGISTERED", {k: {} for k in registry.KINDS})
    monkeypatch.setattr(registry, "_REGISTERED_PARAMS", {k: {} for k in registry.KINDS})


def ctx() -> ComponentContext:
    return ComponentContext(rng=np.random.default_rng(0))


@dataclass(frozen=True)
class GainParams:
    gain: float = 1.0
    label: str = "x"

    def __post_init__(self) -> None:
        require(self.gain > 0.0, "gain", "must be positive")


class Made:
    def __init__(self, params: Mapping[str, Any]) -> None:
        self.params = dict(params)

    def plan(self, grid, start, goal):  # pragma: no cover - never planned with
        raise NotImplementedError


def make_declared(params: Mapping[str, Any], ctx: ComponentContext) -> Made:
    parse_params(GainParams, params)
    return Made(params)


make_declared.params = GainParams  # type: ignore[attr-defined]


def make_plain(params: Mapping[str, Any], ctx: ComponentContext) -> Made:
    return Made(params)


def make_any(params: Mapping[str, Any], ctx: ComponentContext) -> Made:
    return Made(params)


make_any.params = registry.ANY_PARAMS  # type: ignore[attr-defined]


# --- parameters -------------------------------------------------------------------------------------------


def test_a_declared_parameter_class_checks_names_types_and_bounds() -> None:
    registry.register("planner", "mine", make_declared)
    assert registry.create("planner", {"type": "mine", "gain": 3}, ctx()).params == {"gain": 3}
    with pytest.raises(BadInput) as err:
        registry.create("planner", {"type": "mine", "gian": 3}, ctx(), source="s.yaml")
    assert err.value.line() == (
        "s.yaml: planner.gian: unknown parameter (did you mean 'gain'?); known: gain, label"
    )
    with pytest.raises(BadInput, match="planner.gain: expected a number"):
        registry.create("planner", {"type": "mine", "gain": "fast"}, ctx())
    with pytest.raises(BadInput, match="planner.gain: must be positive"):
        registry.create("planner", {"type": "mine", "gain": -1.0}, ctx())


def test_without_a_declaration_any_key_is_an_error() -> None:
    registry.register("planner", "plain", make_plain)
    assert registry.create("planner", {"type": "plain"}, ctx()).params == {}
    with pytest.raises(BadInput) as err:
        registry.create("planner", {"type": "plain", "gain": 3}, ctx())
    assert err.value.field == "planner.gain"
    assert "declares none" in err.value.message and "ANY_PARAMS" in err.value.message


def test_any_params_takes_every_key_as_given() -> None:
    registry.register("planner", "open", make_any)
    made = registry.create("planner", {"type": "open", "gain": 3, "whatever": [1, 2]}, ctx())
    assert made.params == {"gain": 3, "whatever": [1, 2]}


def test_register_can_give_the_parameter_class() -> None:
    registry.register("planner", "plain", make_plain, params=GainParams)
    with pytest.raises(BadInput, match="did you mean 'gain'"):
        registry.create("planner", {"type": "plain", "gian": 3}, ctx())
    with pytest.raises(TypeError, match="a dataclass or ANY_PARAMS"):
        registry.register("planner", "bad", make_plain, params=dict)


def test_a_scene_with_an_unknown_key_of_a_registered_component_is_refused_before_running() -> None:
    registry.register("controller", "mine", lambda params, ctx: make_pure_pursuit(params, ctx))
    with pytest.raises(BadInput) as err:
        load_scene("scene1", ["controller.type=mine", "controller.gain=3"])
    assert (err.value.source, err.value.field) == ("--set", "controller.gain")


def test_the_builtins_still_parse_their_own_parameters() -> None:
    made = registry.create("planner", {"type": "grid_astar", "margin": 0.1}, ctx())
    assert made.params.margin == 0.1
    with pytest.raises(BadInput, match="planner.marginn: unknown parameter"):
        registry.create("planner", {"type": "grid_astar", "marginn": 0.1}, ctx())


# --- names ------------------------------------------------------------------------------------------------


def test_register_refuses_a_builtins_name_unless_asked() -> None:
    with pytest.raises(ValueError, match="'tunnel' is a built-in; pass replace=True"):
        registry.register("controller", "tunnel", make_pure_pursuit)
    assert registry.factory("controller", "tunnel").__name__ == "make_tunnel"
    registry.register("controller", "tunnel", make_pure_pursuit, replace=True)
    assert registry.factory("controller", "tunnel") is make_pure_pursuit
    assert not registry.is_builtin("controller", "tunnel")


def test_an_entry_point_never_replaces_a_builtin(monkeypatch: pytest.MonkeyPatch) -> None:
    class EntryPoint:
        def __init__(self, name: str) -> None:
            self.name = name

        def load(self):
            return make_plain

    monkeypatch.setattr(registry, "_entry_points", lambda kind: {n: EntryPoint(n) for n in ("lattice", "x")})
    assert registry.factory("planner", "lattice").__name__ == "make_lattice"
    assert registry.factory("planner", "x") is make_plain


# --- the label of a run -----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "overrides",
    [
        [],
        ["localizer.type=truth"],
        ["localizer.type=noisy", "localizer.level=0.1"],
        ["localizer.type=ekf"],
        ["stack=baseline"],
        ["stack=robust", "localizer.type=odometry"],
        ["planner.margin=0.2"],  # parameters are not components
    ],
)
def test_the_stacks_own_components_keep_the_stacks_label(overrides: list[str]) -> None:
    scene = load_scene("scene1", overrides)
    assert differing_components(scene) == {}
    assert scene_stack_label(scene) == scene.body.stack
    assert default_log_path(scene, 0).name.startswith(f"seed0-{scene.body.stack}-2")


def test_a_differing_component_is_named_in_the_label() -> None:
    registry.register(
        "localizer", "myloc", lambda params, ctx: registry.create("localizer", {"type": "truth"}, ctx)
    )
    scene = load_scene(
        "scene1", ["planner.type=grid_astar", "controller.type=pure_pursuit", "localizer.type=myloc"]
    )
    assert differing_components(scene) == {
        "localizer": "myloc",
        "planner": "grid_astar",
        "controller": "pure_pursuit",
    }
    label = "paper+localizer=myloc+planner=grid_astar+controller=pure_pursuit"
    assert scene_stack_label(scene) == label
    assert default_log_path(scene, 3).name.startswith(f"seed3-{label}-")
    planner = make_grid_astar({}, scene.context("planner"))
    assert stack_label(scene, {"planner": planner}) == (
        "paper+localizer=myloc+controller=pure_pursuit with own planner"
    )
    assert stack_label(load_scene("scene1"), {"planner": planner}) == "paper with own planner"


def test_a_label_goes_into_a_file_name_safely() -> None:
    registry.register("controller", "my/ctl x", lambda params, ctx: make_pure_pursuit(params, ctx))
    scene = load_scene("scene1", ["controller.type=my/ctl x"])
    assert scene_stack_label(scene) == "paper+controller=my/ctl x"
    assert default_log_path(scene, 0).name.startswith("seed0-paper+controller=my_ctl_x-")


def test_a_run_with_a_registered_controller_names_it_in_the_line_the_metadata_and_the_file(
    tmp_path: Path,
) -> None:
    registry.register("controller", "mine", lambda params, ctx: make_pure_pursuit(params, ctx))
    scene = load_scene("scene1", ["stack=baseline", "controller.type=mine", "time_limit=1.0"])
    result = run(scene, out_dir=tmp_path)
    assert result.stack == "baseline+controller=mine"
    assert "| stack baseline+controller=mine |" in result.line()
    assert result.log_path is not None and result.log_path.parent == tmp_path / "scene1"
    assert result.log_path.name.startswith("seed0-baseline+controller=mine-")
    md = read(result.log_path).metadata
    assert (md["stack"], md["controller"], md["planner"]) == (
        "baseline+controller=mine",
        "mine",
        "grid_astar",
    )


def test_a_run_with_the_stacks_own_components_keeps_its_metadata(tmp_path: Path) -> None:
    scene = load_scene("scene1", ["stack=baseline", "localizer.type=truth", "time_limit=1.0"])
    result = run(scene, out_dir=tmp_path)
    assert result.stack == "baseline"
    assert result.log_path is not None and result.log_path.name.startswith("seed0-baseline-2")
    assert read(result.log_path).metadata["stack"] == "baseline"
