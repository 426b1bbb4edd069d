"""Each example runs the matrix's cases and is held to its rules (outcome, no contact, clearance, log)."""

from __future__ import annotations

from gridnav_bullet.testing import check_run


def test_matrix(gridnav_case, gridnav_result, gridnav_components) -> None:
    check_run(gridnav_result, gridnav_case)
    for kind, entry in gridnav_components.items():
        assert gridnav_result.components[kind] == entry["type"]
        assert f"+{kind}={entry['type']}" in gridnav_result.stack
