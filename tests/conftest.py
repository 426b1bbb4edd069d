"""Shared fixtures. ``shared_dir`` is the project's ../shared folder (maps, schemas); tests that need it
skip cleanly when it is absent. Set GRIDNAV_SHARED to point elsewhere."""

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


@pytest.fixture(scope="session")
def shared_dir() -> Path:
    d = find_shared()
    if d is None:
        pytest.skip("../shared is absent (set GRIDNAV_SHARED)")
    return d


def shared_map_yamls() -> list[Path]:
    d = find_shared()
    if d is None:
        return []
    return sorted(p for p in (d / "maps").glob("*/*.yaml"))


# Property tests run the same examples on every run (CI must not turn red by chance on a 2-core machine);
# `pytest --hypothesis-profile=explore` draws fresh examples to hunt for new failures.
from hypothesis import settings  # noqa: E402

settings.register_profile("default", derandomize=True, deadline=None, print_blob=True)
settings.register_profile("explore", derandomize=False, deadline=None, max_examples=500)
settings.load_profile("default")
