"""Output paths of the commands, checked before any work is done.

Every command that writes a file or a folder asks here first: missing folders are created, and a path that
cannot be written (a file where a folder should be, a folder where the file should be, no permission, an
existing file without ``--overwrite``) is a :class:`~gridnav_bullet.errors.BadInput` naming the path.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from ..errors import BadInput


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
    if not os.access(folder, os.W_OK | os.X_OK):
        raise BadInput(option, None, f"{shown}: the folder {folder} is not writable")
    return folder


def prepare_file(path: Path, option: str, *, overwrite: bool) -> Path:
    """``path`` ready to be written: its folder exists and is writable, and it is not an existing file
    unless ``overwrite``."""
    if path.is_dir():
        raise BadInput(option, None, f"{path} is a folder, not a file")
    if path.exists() and not overwrite:
        raise BadInput(option, None, f"{path} exists (use --overwrite)")
    make_folder(path.parent, option, target=path)
    if path.exists() and not os.access(path, os.W_OK):
        raise BadInput(option, None, f"{path} is not writable")
    return path


def add_overrides(parser: argparse.ArgumentParser, help: str) -> None:
    """The repeatable ``--set KEY=VALUE`` option, collected in ``args.overrides``."""
    parser.add_argument(
        "--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE", help=help
    )
