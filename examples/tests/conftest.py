"""The scenario matrix (gridnav_bullet's pytest plugin) with each example in the stack's place, one at a
time: every matrix case runs three times, its ids starting with the example's name.

    pip install -e examples/
    python -m pytest examples/tests --gridnav-scenes=scene1,scene3 --gridnav-localizers=truth

The localizer example is given as a whole scene entry, so it replaces the case's localizer with its
parameters (a ``noisy0.1`` case's level is not handed to it).
"""

from __future__ import annotations

import pytest
from gridnav_examples import COMPONENTS


@pytest.fixture(params=sorted(COMPONENTS), ids=lambda kind: COMPONENTS[kind])
def gridnav_components(request: pytest.FixtureRequest) -> dict:
    kind = request.param
    return {kind: {"type": COMPONENTS[kind]}}
