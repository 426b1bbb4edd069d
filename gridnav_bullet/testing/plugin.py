"""The pytest plugin ``gridnav_bullet``: run the scenario matrix in any package's test suite.

Options (replace the matrix's axes in every block; see :mod:`gridnav_bullet.testing.matrix`):
  --gridnav-full              the full matrix instead of the fast subset
  --gridnav-scenes A,B        scene references (names, files, office:<seed>)
  --gridnav-stack S[,S]       stacks (paper, baseline)
  --gridnav-localizers L[,L]  localizer labels (truth, noisy<level>, pf)
  --gridnav-seeds 0-4         run seeds (a list or ranges)

Fixtures:
  gridnav_case        one Case per test, parametrized with readable ids (scene2-paper-pf-seed3)
  gridnav_components  {} by default; override it in your conftest to inject your own components, by
                      registry name ("my_planner"), scene entry ({"type": "my_planner", ...}) or object
  gridnav_result      the RunResult of running gridnav_case with gridnav_components (log in tmp_path);
                      skips when a user's component is not registered or the shared maps are absent;
                      FAILS when one of the package's own components cannot be imported

A complete matrix test::

    from gridnav_bullet.testing import check_run

    def test_matrix(gridnav_case, gridnav_result):
        check_run(gridnav_result, gridnav_case)
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from ..errors import BadInput
from .matrix import Case, load_case_scene, missing_component, parse_list, parse_seeds, run_case, select_cases


def pytest_addoption(parser: pytest.Parser) -> None:
    group = parser.getgroup("gridnav", "gridnav_bullet scenario matrix")
    group.addoption("--gridnav-full", action="store_true", default=False, help="run the full matrix")
    group.addoption("--gridnav-scenes", default=None, help="comma-separated scene references")
    group.addoption("--gridnav-stack", default=None, help="comma-separated stacks (paper, baseline)")
    group.addoption("--gridnav-localizers", default=None, help="comma-separated localizer labels")
    group.addoption("--gridnav-seeds", default=None, help="run seeds, e.g. 0,1,2 or 0-4")


_CASES = pytest.StashKey[list[Case]]()


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "matrix: scenario matrix cases (gridnav_bullet plugin)")
    config.stash[_CASES] = matrix_cases(config)  # a bad option is a usage error before collection


def matrix_cases(config: pytest.Config) -> list[Case]:
    """The cases the command line selects (defaults when the plugin was loaded after option parsing)."""
    seeds = config.getoption("--gridnav-seeds", default=None)
    try:
        return select_cases(
            full=bool(config.getoption("--gridnav-full", default=False)),
            scenes=parse_list(config.getoption("--gridnav-scenes", default=None)),
            stacks=parse_list(config.getoption("--gridnav-stack", default=None)),
            localizers=parse_list(config.getoption("--gridnav-localizers", default=None)),
            seeds=parse_seeds(seeds) if seeds else None,
        )
    except BadInput as exc:
        raise pytest.UsageError(exc.line()) from None


def pytest_generate_tests(metafunc: pytest.Metafunc) -> None:
    if "gridnav_case" not in metafunc.fixturenames:
        return
    cases = metafunc.config.stash.get(_CASES, None) or matrix_cases(metafunc.config)
    metafunc.parametrize(
        "gridnav_case",
        [pytest.param(c, id=c.id, marks=pytest.mark.matrix) for c in cases],
    )


@pytest.fixture
def gridnav_components() -> dict[str, Any]:
    """Components to use instead of the stack's: {kind: registry name | scene entry | object}."""
    return {}


@pytest.fixture
def gridnav_result(gridnav_case: Case, gridnav_components: dict[str, Any], tmp_path: Path) -> Any:
    """Run the case; skip (with the reason) when it cannot run here yet."""
    skip = skip_reason(gridnav_case, gridnav_components)
    if skip:
        pytest.skip(skip)
    return run_case(gridnav_case, components=gridnav_components, log_dir=tmp_path)


def skip_reason(case: Case, components: dict[str, Any]) -> str | None:
    """Why ``case`` cannot run in this environment (None when it can): a component type that is not
    registered, or a scene that needs the absent shared maps folder. A built-in component (one the package
    itself names) that cannot be imported is a broken install, not a reason to skip: the test fails."""
    from ..paths import shared_dir

    if case.needs_shared() and shared_dir() is None:
        return f"{case.id}: needs the shared maps folder (../shared or $GRIDNAV_SHARED)"
    try:
        load_case_scene(case, components)
    except BadInput as exc:
        if missing_component(exc):
            broken = broken_builtin(exc)
            if broken:
                pytest.fail(f"{case.id}: {broken}", pytrace=False)
            return f"{case.id}: {exc.message} (component not available)"
        raise
    return None


def broken_builtin(error: BadInput) -> str | None:
    """For an "unknown <kind> '<name>'" error about one of the package's built-in components, what is
    broken (its module does not import); None for any other name."""
    import importlib
    import re

    from .. import registry

    m = re.match(r"unknown (\w+) '([^']+)'", error.message)
    spec = registry._BUILTIN.get(m.group(1), {}).get(m.group(2)) if m else None
    if spec is None:
        return None
    module = spec.split(":", 1)[0]
    try:
        importlib.import_module(module)
    except Exception as exc:  # the reason it is not available
        return f"the built-in {m.group(1)} {m.group(2)!r} cannot be imported from {module}: {exc}"
    return f"the built-in {m.group(1)} {m.group(2)!r} is not available (module {module})"
