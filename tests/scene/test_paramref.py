"""The parameter reference (docs/parameters.md) is generated from the parameter dataclasses: it is current,
it covers every built-in component type and every field has a doc piece and its bounds."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from gridnav_bullet import registry
from gridnav_bullet.cli import main
from gridnav_bullet.errors import BadInput
from gridnav_bullet.interfaces import ComponentContext
from gridnav_bullet.params import require
from gridnav_bullet.scene import LOCALIZER_PRESETS, STACKS
from gridnav_bullet.scene.paramdoc import field_bounds, parse_doc
from gridnav_bullet.scene.reference import (
    SECTIONS,
    Section,
    flatten,
    missing_docs,
    render,
    stack_counts,
    walk,
)

PAGE = Path(__file__).resolve().parents[2] / "docs" / "parameters.md"


@pytest.fixture(scope="module")
def tables() -> dict[tuple[str, str], dict[str, object]]:
    """{(section key, type name): {dotted name: row}} of the whole page."""
    return {(s.key, t): {p.name: p for p in rows} for s, t, _, rows in walk()}


def test_the_page_is_current():
    assert PAGE.read_text(encoding="utf-8") == render(), "docs/parameters.md is stale: run `gridnav params`"


def test_check_mode_says_stale_in_one_line_and_write_mode_fixes_it(tmp_path, capsys):
    page = tmp_path / "parameters.md"
    page.write_text(
        render().replace("| `safety.margin` | float | `0.05` |", "| `safety.margin` | float | `9` |")
    )
    assert main(["params", "--check", "-o", str(page)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "stale" in err[0] and "gridnav params" in err[0]
    assert main(["params", "-o", str(page)]) == 0
    assert main(["params", "--check", "-o", str(page)]) == 0
    assert main(["params", "--check", "-o", str(tmp_path / "missing.md")]) == 1


def test_every_builtin_component_type_has_a_table(tables):
    for kind in registry.KINDS:
        own = [
            n
            for n in registry.names(kind)
            if registry.factory(kind, n).__module__.startswith("gridnav_bullet.")
        ]
        assert own, kind
        assert sorted(t for (key, t) in tables if key == kind) == sorted(own), kind


@pytest.mark.parametrize("kind", registry.KINDS)
def test_each_table_holds_the_parameters_its_factory_accepts(kind, tables):
    """The walker's class for a type is the one its factory parses: the factory's own "known:" list of
    an unknown key names the table's top-level fields."""
    ctx = ComponentContext(rng=np.random.default_rng(0))
    for name in registry.builtin_names(kind):
        with pytest.raises(BadInput) as info:
            registry.create(kind, {"type": name, "no_such_parameter": 1}, ctx)
        known = info.value.message.split("known: ", 1)[1].split(", ")
        rows = tables[(kind, name)]
        assert sorted(known) == sorted(n.split(".")[1] for n in rows if n.count(".") == 1), name


def test_every_field_has_a_doc_piece():
    assert missing_docs() == [], "add a 'name (unit): text' piece to the class docstring"


def test_bounds_come_from_the_requires(tables):
    safety = tables[("safety", "")]
    assert safety["safety.margin"].bounds == "must be >= 0 (m)"
    # a for loop over names gives each its message; an f-string's ", got ..." is dropped
    drive = tables[("robot.drive", "")]
    assert drive["robot.drive.max_speed"].bounds == "must be positive"
    assert drive["robot.drive.max_alpha"].bounds == "must be positive"
    # a module constant in an f-string is written out
    assert tables[("robot.lidar", "")]["robot.lidar.beams_max"].bounds == "must be within [beams_min, 16383]"
    # a helper that requires on its argument (scene._check_rect), and a require under an if
    world = tables[("world", "")]
    assert "must be finite" in world["world.walls"].bounds
    assert world["world.bounds"].bounds.startswith("give bounds, a map or an sdf world; when bounds is set: ")
    events = tables[("events[]", "")]
    assert events["events[].pose"].bounds.startswith("when type == 'kidnap': ")
    # an inherited __post_init__ (RobustTunnelParams calls TunnelParams')
    robust = tables[("controller", "robust_tunnel")]
    assert robust["controller.reach_fraction"].bounds == "must be in (0, 1)"
    assert robust["controller.lost_drive"].bounds == "must be >= 0 (m)"
    # and a field without a require has none
    assert safety["safety.enabled"].bounds == ""


def test_rows_give_the_dataclass_defaults_and_types(tables):
    pf = tables[("localizer", "particle_filter")]
    assert (pf["localizer.particles"].type, pf["localizer.particles"].default) == ("int", "1000")
    assert pf["localizer.init_std"].type == "[float, float, float]"
    assert pf["localizer.model"].type == "{paper, paper_hits, likelihood_field}"
    # a nested dataclass is flattened; a nested default instance gives its fields' defaults
    assert pf["localizer.motion.alpha1"].default == "0.05"
    assert tables[("localizer", "ekf")]["localizer.match.max_points"].default == "60"
    lattice = tables[("planner", "lattice")]
    assert (lattice["planner.s_max"].type, lattice["planner.s_max"].default) == ("float or null", "null")
    assert tables[("", "")]["name"].default == "required"
    # a field that is a section of its own links there
    assert tables[("", "")]["safety"].link == "safety"
    assert tables[("robot", "")]["robot.drive"].link == "robot.drive"


_LAYERS = {
    **{f"stack {k}": v for k, v in STACKS.items()},
    **{f"preset {k}": v for k, v in LOCALIZER_PRESETS.items()},
}


@pytest.mark.parametrize("layer", list(_LAYERS))
def test_every_value_a_preset_sets_is_a_documented_parameter(layer, tables):
    """The stack and preset tables list only names the reference documents (for that component type)."""
    values = flatten(_LAYERS[layer])
    sections = {n for (key, _), rows in tables.items() if key not in registry.KINDS for n in rows}
    for dotted in values:
        kind = dotted.split(".")[0]
        if kind not in registry.KINDS:
            assert dotted in sections, dotted
        elif dotted != f"{kind}.type":
            type_name = values[f"{kind}.type"]
            assert dotted in tables[(kind, type_name)], (dotted, type_name)


def test_stack_counts_add_the_stacks_component_types():
    from gridnav_bullet.control.robust_tunnel import RobustTunnelParams
    from gridnav_bullet.control.tunnel import TunnelParams

    counts = stack_counts(list(walk()))
    extra = len(dataclasses.fields(RobustTunnelParams)) - len(dataclasses.fields(TunnelParams))
    assert counts["robust"] - counts["paper"] == extra == 8
    assert counts["baseline"] < counts["paper"]


def test_the_page_lists_each_stacks_overrides():
    page = render()
    assert "| `controller.pass_nodes` |  |  | `true` |" in page
    assert '| `planner.type` | `"grid_astar"` | `"lattice"` | `"lattice"` |' in page
    assert "| `robot.drive.slip` | `0.3` |" in page


def test_docstring_pieces():
    doc = """Intro sentence.

    alpha: the first. beta (m), gamma (s): shared text; ``delta``: with backticks.
    eps / zeta (rad): a slash chain. Mentioned mid-sentence as alpha: not a new piece.
    theta has no colon. iota (m) neither.

    kappa: stops at a blank line.

    After the paragraph."""
    docs = parse_doc(doc, ["alpha", "beta", "gamma", "delta", "eps", "zeta", "theta", "iota", "kappa"])
    assert docs["alpha"] == "the first."
    assert docs["beta"] == "(m) shared text"
    assert docs["gamma"] == "(s) shared text"
    assert docs["delta"] == "with backticks."
    assert (
        docs["eps"]
        == "a slash chain. Mentioned mid-sentence as alpha: not a new piece. theta has no colon. iota (m) neither."
    )
    assert docs["zeta"].startswith("(rad) a slash chain.")
    assert docs["kappa"] == "stops at a blank line."
    assert "theta" not in docs and "iota" not in docs


@dataclasses.dataclass(frozen=True)
class _Extra:
    """width (m): how wide. mode: which one."""

    width: float = 0.5
    mode: str = "a"

    def __post_init__(self) -> None:
        require(self.width > 0, "width", "must be positive (m)")


@dataclasses.dataclass(frozen=True)
class _Other:
    """count: how many."""

    count: int = 2


def test_a_new_section_is_one_table_entry():
    """The way a recovery list (or any new section) joins the page: one Section, a dataclass or a
    mapping {type: dataclass}."""
    sections = (
        Section("extra", lambda: _Extra, "One class."),
        Section("recovery[]", lambda: {"first": _Extra, "second": _Other}, "A list of typed entries."),
    )
    rows = {(s.key, t): [(p.name, p.default, p.bounds, p.doc) for p in r] for s, t, _, r in walk(sections)}
    assert rows[("extra", "")] == [
        ("extra.width", "0.5", "must be positive (m)", "(m) how wide."),
        ("extra.mode", '"a"', "", "which one."),
    ]
    assert rows[("recovery[]", "second")] == [("recovery[].count", "2", "", "how many.")]
    page = render(sections)
    assert "### `recovery[]: second`" in page and "| `recovery[].count` | int | `2` |  | how many. |" in page
    assert missing_docs(sections) == []


def test_missing_doc_is_reported_with_its_class():
    @dataclasses.dataclass(frozen=True)
    class Undocumented:
        """speed (m/s): documented."""

        speed: float = 1.0
        turn: float = 0.5

    assert missing_docs((Section("x", lambda: Undocumented),)) == ["x.turn (Undocumented.turn)"]
    assert field_bounds(Undocumented) == {}


def test_no_mapping_is_left_unexpanded():
    """A mapping (a nested dataclass, a dict section like robot.drive, a list of mappings) is either a link
    to its own section or followed by its fields."""
    for section, _, _, rows in walk():
        names = [p.name for p in rows]
        for p in rows:
            if "mapping" in p.type and not p.link:
                assert any(n.startswith((f"{p.name}.", f"{p.name}[].")) for n in names), (section.key, p.name)
            if p.link:
                assert p.link in {s.key for s in SECTIONS}, p.link
