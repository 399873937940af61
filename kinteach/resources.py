"""Where the shipped data lives: robots/, demos/, primitives/, teach/.

In an installed wheel they sit inside the package as ``kinteach/data/<folder>``; in a checkout
(or an editable install) they are the top-level folders of the repository.
"""

from __future__ import annotations

from pathlib import Path

FOLDERS = ("robots", "demos", "primitives", "teach")


def data_dir(folder: str) -> Path:
    """The shipped folder ``folder`` (one of FOLDERS)."""
    if folder not in FOLDERS:
        raise ValueError(f"unknown data folder {folder!r}; allowed: {', '.join(FOLDERS)}")
    pkg = Path(__file__).resolve().parent
    installed = pkg / "data" / folder
    if installed.is_dir():
        return installed
    return pkg.parent / folder
