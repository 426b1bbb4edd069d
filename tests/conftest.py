"""Shared fixtures. ``shared_dir`` is the project's ../shared folder (maps, schemas); tests that need it
skip with one reason when it is absent, and FAIL when it is absent under CI (the environment variable CI
set): CI must not pass by skipping the real maps. Set GRIDNAV_SHARED to point elsewhere."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def find_shared() -> Path | None:
    env = os.environ.get("GRIDNAV_SHARED")
    candidates = [Path(env)] if env else []
    candidates.append(REPO.parent / "shared")
    for c in candidates:
        if (c / "maps").is_dir():
            return c
    return None


#: the one reason every shared-map test gives when ../shared is absent
SHARED_MISSING = "../shared is absent (set GRIDNAV_SHARED)"
#: the id of the one parameter a shared-map parametrization gets when ../shared is absent
SHARED_MISSING_ID = "no-shared-maps"


def shared_missing() -> None:
    """Skip (one reason) or, under CI, fail: the shared maps folder is absent."""
    if os.environ.get("CI"):
        pytest.fail(f"{SHARED_MISSING}: under CI the shared maps must be present", pytrace=False)
    pytest.skip(SHARED_MISSING)


@pytest.fixture(scope="session")
def shared_dir() -> Path:
    d = find_shared()
    if d is None:
        shared_missing()
    return d


def shared_map_yamls() -> list:
    """The shared ROS maps, for ``parametrize``; without ../shared one parameter that skips (or fails under
    CI) with SHARED_MISSING, instead of pytest's "got empty parameter set"."""
    d = find_shared()
    if d is None:
        return [pytest.param(None, id=SHARED_MISSING_ID, marks=pytest.mark.shared_missing)]
    return sorted(p for p in (d / "maps").glob("*/*.yaml"))


#: the one reason every BARN test gives when the BARN worlds are absent
BARN_MISSING = "the BARN worlds are absent (../shared/barn; set GRIDNAV_BARN or GRIDNAV_SHARED)"


def find_barn() -> Path | None:
    """The BARN folder the barn:<N> scenes read ($GRIDNAV_BARN, else the shared folder's barn/)."""
    env = os.environ.get("GRIDNAV_BARN")
    shared = find_shared()
    folder = Path(env) if env else (shared / "barn" if shared is not None else None)
    return folder if folder is not None and (folder / "worlds").is_dir() else None


@pytest.fixture(scope="session")
def barn_dir() -> Path:
    """The BARN folder; skip (one reason) without it, or FAIL under CI."""
    d = find_barn()
    if d is None:
        if os.environ.get("CI"):
            pytest.fail(f"{BARN_MISSING}: under CI the BARN worlds must be present", pytrace=False)
        pytest.skip(BARN_MISSING)
    return d


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "shared_missing: a shared-map case without ../shared (conftest)")


def pytest_runtest_setup(item: pytest.Item) -> None:
    if item.get_closest_marker("shared_missing") is not None:
        shared_missing()


# Property tests run the same examples on every run (CI must not turn red by chance on a 2-core machine);
# `pytest --hypothesis-profile=explore` draws fresh examples to hunt for new failures.
from hypothesis import settings  # noqa: E402

settings.register_profile("default", derandomize=True, deadline=None, print_blob=True)
settings.register_profile("explore", derandomize=False, deadline=None, max_examples=500)
settings.load_profile("default")
