"""The project's ../shared folder (maps, schemas): where it is, and the one way a test without it skips
(or, under CI, fails). tests/conftest.py builds the ``shared_dir`` fixture and the skip hook on these;
parametrizations over the shared maps use :func:`shared_map_yamls`. Set GRIDNAV_SHARED to point elsewhere."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from . import REPO

#: the one reason every shared-map test gives when ../shared is absent
SHARED_MISSING = "../shared is absent (set GRIDNAV_SHARED)"
#: the id of the one parameter a shared-map parametrization gets when ../shared is absent
SHARED_MISSING_ID = "no-shared-maps"


def find_shared() -> Path | None:
    """The shared folder ($GRIDNAV_SHARED, else ../shared next to the repository), or None."""
    env = os.environ.get("GRIDNAV_SHARED")
    candidates = [Path(env)] if env else []
    candidates.append(REPO.parent / "shared")
    for c in candidates:
        if (c / "maps").is_dir():
            return c
    return None


def shared_missing() -> None:
    """Skip (one reason) or, under CI, fail: the shared maps folder is absent."""
    if os.environ.get("CI"):
        pytest.fail(f"{SHARED_MISSING}: under CI the shared maps must be present", pytrace=False)
    pytest.skip(SHARED_MISSING)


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


def barn_missing() -> None:
    """Skip (one reason) or, under CI, fail: the BARN worlds are absent."""
    if os.environ.get("CI"):
        pytest.fail(f"{BARN_MISSING}: under CI the BARN worlds must be present", pytrace=False)
    pytest.skip(BARN_MISSING)
