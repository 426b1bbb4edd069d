"""Output paths of the commands, checked before any work is done.

Every command that writes a file or a folder asks here first: missing folders are created, and a path that
cannot be written (a file where a folder should be, a folder where the file should be, no permission, a
file system that takes no new files such as /proc or /sys, an existing file without ``--overwrite``) is a
:class:`~gridnav_bullet.errors.BadInput` naming the path. Writability is tried, not inferred from the
permission bits (which say yes to root everywhere): a folder by creating and removing an empty file in it,
an existing file by opening it for appending.
"""

from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path

from ..errors import BadInput


def _write_probe(folder: Path) -> str | None:
    """None when a new file can be created in ``folder`` (an empty one is created and removed), else why."""
    try:
        fd, name = tempfile.mkstemp(prefix=".gridnav-write-check-", dir=folder)
    except OSError as exc:
        return exc.strerror or type(exc).__name__
    os.close(fd)
    os.unlink(name)
    return None


def make_folder(folder: Path, option: str, *, target: Path | None = None) -> Path:
    """``folder`` and its missing parents, created; BadInput when a file is in the way or it is unwritable.
    ``target``: the path the user gave (named in the message), default ``folder``."""
    shown = target if target is not None else folder
    for parent in [folder, *folder.parents]:
        if parent.exists() and not parent.is_dir():
            raise BadInput(option, None, f"{shown}: {parent} is a file, not a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise BadInput(option, None, f"{shown}: cannot create the folder {folder} ({exc.strerror})") from None
    why = _write_probe(folder)
    if why is not None:
        raise BadInput(option, None, f"{shown}: cannot write in the folder {folder} ({why})")
    return folder


def check_folder(folder: Path, option: str) -> Path:
    """``folder`` checked as :func:`make_folder` does, without creating it: no file in the way, and the
    folder, or its nearest existing parent, takes new files (for a caller that creates it once its other
    input is valid)."""
    for parent in [folder, *folder.parents]:
        if not parent.exists():
            continue
        if not parent.is_dir():
            raise BadInput(option, None, f"{folder}: {parent} is a file, not a folder")
        why = _write_probe(parent)
        if why is not None:
            what = "write in" if parent == folder else "create a folder in"
            raise BadInput(option, None, f"{folder}: cannot {what} the folder {parent} ({why})")
        break
    return folder


def prepare_file(path: Path, option: str, *, overwrite: bool) -> Path:
    """``path`` ready to be written: its folder exists and is writable, and it is not an existing file
    unless ``overwrite``."""
    if path.is_dir():
        raise BadInput(option, None, f"{path} is a folder, not a file")
    if path.exists() and not overwrite:
        raise BadInput(option, None, f"{path} exists (use --overwrite)")
    make_folder(path.parent, option, target=path)
    if path.exists():
        try:
            with open(path, "ab"):
                pass
        except OSError as exc:
            raise BadInput(option, None, f"{path} is not writable ({exc.strerror})") from None
    return path


def add_overrides(parser: argparse.ArgumentParser, help: str) -> None:
    """The repeatable ``--set KEY=VALUE`` option, collected in ``args.overrides``."""
    parser.add_argument(
        "--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE", help=help
    )
