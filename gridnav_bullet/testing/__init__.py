"""Testing helpers for gridnav_bullet and for packages that bring their own components: the scenario matrix
(:mod:`.matrix`) and its pytest plugin (:mod:`.plugin`, entry point ``gridnav_bullet``)."""

from .matrix import (
    FAST,
    FULL,
    MIN_CLEARANCE,
    Case,
    Matrix,
    MatrixFailure,
    check_run,
    localizer_overrides,
    run_case,
    run_problems,
    select_cases,
)

__all__ = [
    "FAST",
    "FULL",
    "MIN_CLEARANCE",
    "Case",
    "Matrix",
    "MatrixFailure",
    "check_run",
    "localizer_overrides",
    "run_case",
    "run_problems",
    "select_cases",
]
