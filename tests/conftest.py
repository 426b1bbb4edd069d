"""Shared fixtures and hooks. ``shared_dir`` is the project's ../shared folder (maps, schemas); tests that
need it skip with one reason when it is absent, and FAIL when it is absent under CI (the environment
variable CI set): CI must not pass by skipping the real maps (helpers/shared.py). Set GRIDNAV_SHARED to
point elsewhere. Drivers, scenes and builders that several test modules share are in tests/helpers/."""

from __future__ import annotations

from pathlib import Path

import pytest
from helpers.shared import barn_missing, find_barn, find_shared, shared_missing


@pytest.fixture(scope="session")
def shared_dir() -> Path:
    d = find_shared()
    if d is None:
        shared_missing()
    return d


@pytest.fixture(scope="session")
def barn_dir() -> Path:
    """The BARN folder; skip (one reason) without it, or FAIL under CI."""
    d = find_barn()
    if d is None:
        barn_missing()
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
