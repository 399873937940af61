"""Atomic output: all or nothing, no overwrite without force."""

from __future__ import annotations

import pytest

from kinteach.errors import InputError
from kinteach.fileio import atomic_output, atomic_write


def test_atomic_write_refuses_overwrite(tmp_path):
    """An existing file is kept unless force is given."""
    p = tmp_path / "out.txt"
    atomic_write(p, "one", force=False)
    with pytest.raises(InputError, match="exists; pass --force"):
        atomic_write(p, "two", force=False)
    assert p.read_text() == "one"
    atomic_write(p, "two", force=True)
    assert p.read_text() == "two"


def test_interrupted_write_leaves_nothing(tmp_path):
    """An exception (or Ctrl-C) inside the block leaves neither the output nor a temp file."""
    p = tmp_path / "out.bin"
    with pytest.raises(KeyboardInterrupt), atomic_output(p, force=False) as f:
        f.write(b"half")
        raise KeyboardInterrupt
    assert list(tmp_path.iterdir()) == []


def test_missing_folder(tmp_path):
    """Writing into a folder that does not exist is a clear InputError."""
    with pytest.raises(InputError, match="does not exist"):
        atomic_write(tmp_path / "nope" / "out.txt", "x", force=False)
