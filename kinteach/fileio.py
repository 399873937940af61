"""Safe file output: atomic writes, no overwrite without ``force``, content hashes.

Outputs go to a temporary file in the destination folder, are fsynced and then moved into place
with ``os.replace``, so a reader never sees a half-written file and an interrupted command leaves
nothing behind (DESIGN.md 3.3).
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO

from kinteach.errors import InputError


def check_output_path(path: str | os.PathLike[str], *, force: bool) -> Path:
    """Return ``path`` as a Path after checking it may be written.

    Raises InputError if it exists and ``force`` is false, if it is a folder, or if its folder
    does not exist or is not writable.
    """
    p = Path(path)
    if p.is_dir():
        raise InputError("is a folder; give a file name for the output", path=p)
    if p.exists() and not force:
        raise InputError("exists; pass --force to overwrite it", path=p)
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise InputError(f"output folder {parent} does not exist", path=p)
    if not os.access(parent, os.W_OK):
        raise InputError(f"output folder {parent} is not writable", path=p)
    return p


@contextlib.contextmanager
def atomic_output(path: str | os.PathLike[str], *, force: bool, mode: str = "wb") -> Iterator[IO]:
    """Open a temporary file beside ``path``; on success fsync and move it into place.

    On any exception (including KeyboardInterrupt) the temporary file is removed and nothing
    is left at ``path``. ``path == "-"`` streams to stdout instead.
    """
    if str(path) == "-":
        stream = sys.stdout.buffer if "b" in mode else sys.stdout
        yield stream
        stream.flush()
        return
    p = check_output_path(path, force=force)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent or ".")
    except OSError as e:  # a read-only or pseudo file system (/proc), a full disk, ...
        raise InputError(f"cannot write: {e.strerror or e}", path=p) from None
    try:
        with os.fdopen(fd, mode) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        if p.exists() and not force:  # another writer got there first
            raise InputError("exists; pass --force to overwrite it", path=p)
        os.chmod(tmp, 0o644)
        os.replace(tmp, p)
    except OSError as e:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise InputError(f"cannot write: {e.strerror or e}", path=p) from e
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def atomic_write(path: str | os.PathLike[str], data: bytes | str, *, force: bool) -> None:
    """Write ``data`` to ``path`` atomically (see ``atomic_output``)."""
    raw = data.encode("utf-8") if isinstance(data, str) else data
    with atomic_output(path, force=force, mode="wb") as f:
        f.write(raw)


def sha256_file(path: str | os.PathLike[str]) -> str:
    """SHA-256 hex digest of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()
