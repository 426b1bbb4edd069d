"""Without ../shared, every shared-map test skips with one reason; under CI (CI set) each fails (an
error in set-up) instead."""

from __future__ import annotations

from pathlib import Path

import pytest

pytest_plugins = ["pytester"]

TESTS = Path(__file__).resolve().parents[1]
CONFTEST = TESTS / "conftest.py"

USES_SHARED = """
import pytest
from helpers.shared import shared_map_yamls


@pytest.mark.parametrize("path", shared_map_yamls(), ids=lambda p: p.parent.name)
def test_each_map(path):
    assert path.exists()


def test_the_folder(shared_dir):
    assert shared_dir.is_dir()
"""


@pytest.fixture
def project(pytester: pytest.Pytester, monkeypatch: pytest.MonkeyPatch) -> pytest.Pytester:
    """A project with this conftest, the helpers it imports, and no shared folder next to it."""
    pytester.makeconftest(CONFTEST.read_text(encoding="utf-8"))
    (pytester.path / "helpers").mkdir()
    for name in ("__init__.py", "shared.py"):
        (pytester.path / "helpers" / name).write_text((TESTS / "helpers" / name).read_text(encoding="utf-8"))
    pytester.makepyfile(test_uses_shared=USES_SHARED)
    monkeypatch.delenv("GRIDNAV_SHARED", raising=False)
    assert not (pytester.path.parent / "shared").exists()
    return pytester


def test_without_shared_each_test_skips_with_one_reason(project: pytest.Pytester, monkeypatch) -> None:
    monkeypatch.delenv("CI", raising=False)
    result = project.runpytest_subprocess("-rs", "-p", "no:cacheprovider")
    result.assert_outcomes(skipped=2)
    assert "empty parameter set" not in result.stdout.str()
    result.stdout.fnmatch_lines(["*SKIPPED*../shared is absent (set GRIDNAV_SHARED)*"])


def test_under_ci_a_missing_shared_folder_fails(project: pytest.Pytester, monkeypatch) -> None:
    monkeypatch.setenv("CI", "true")
    result = project.runpytest_subprocess("-p", "no:cacheprovider")
    result.assert_outcomes(errors=2)  # failed in set-up: the run is red
    assert result.ret == pytest.ExitCode.TESTS_FAILED
    result.stdout.fnmatch_lines(["*under CI the shared maps must be present*"])
