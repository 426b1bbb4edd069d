"""Command-line checks several test modules share: the one-line error a bad input must give."""

from __future__ import annotations

import pytest


def one_line_error(capsys: pytest.CaptureFixture, *needles: str) -> str:
    """The captured stderr is exactly one ``gridnav: error: ...`` line holding every needle; returns it."""
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("gridnav: error: "), err
    for needle in needles:
        assert needle in err[0], err[0]
    return err[0]
