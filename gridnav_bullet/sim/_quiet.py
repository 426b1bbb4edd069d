"""Keeps pybullet's own prints off the terminal: its import and its connections run with fds 1 and 2 muted.

pybullet prints a build-time banner on import and "argv[0]=" when a client connects, from C, straight to
the process's file descriptors. A command line that promises one error line (and scripts that parse our
stdout) cannot have that, so both happen with fds 1 and 2 pointed at /dev/null."""

from __future__ import annotations

import os
import sys
from collections.abc import Iterator
from contextlib import contextmanager


@contextmanager
def silenced_fds() -> Iterator[None]:
    """Point fds 1 and 2 at /dev/null for the duration (Python's own streams are flushed first)."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (AttributeError, ValueError):
            pass
    try:
        saved = [os.dup(1), os.dup(2)]
    except OSError:  # no real file descriptors (an embedded interpreter): nothing to silence
        yield
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        os.dup2(devnull, 2)
        yield
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (*saved, devnull):
            os.close(fd)


with silenced_fds():
    import pybullet  # noqa: F401  (imported here once, quietly; later imports are free)
