"""Safe file output: atomic writes, no overwrite without ``force``, content hashes.

Outputs go to a temporary file in the destination folder, are fsynced and then committed:

- without ``force`` by ``os.link`` (the kernel refuses the link when the name exists, so of
  many concurrent writers exactly one wins and the others get "exists"; never a check followed
  by a rename), falling back to an exclusive create of the name where hard links are not
  supported;
- with ``force`` by ``os.replace``, and only over a regular file (or nothing): a device node,
  FIFO or socket at the target (``/dev/stdout``, ``/dev/null``, a named pipe) is refused before
  anything is written, so ``--force`` never replaces a special file. ``-`` is stdout.

A reader never sees a half-written file and an interrupted command leaves nothing behind
(docs/design.md 3.3). Temporary files are named ``.<name>.kt<pid>-<random>.tmp`` after the process
that made them; one left by a process killed with SIGKILL (which no code of its own can clean)
is removed by the next write to the same target once that process is gone.
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import os
import stat
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO

from kinteach.errors import InputError

TEMP_TAG = ".kt"  # .<name>.kt<pid>-<random>.tmp
TEMP_SUFFIX = ".tmp"
_NO_LINK = {errno.EPERM, errno.ENOTSUP, errno.EOPNOTSUPP, errno.EXDEV, errno.ENOSYS, errno.EMLINK}
_KINDS = (
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISFIFO, "a FIFO (named pipe)"),
    (stat.S_ISSOCK, "a socket"),
)


def special_kind(path: str | os.PathLike[str]) -> str | None:
    """What ``path`` is when it exists (symlinks followed) and is not a regular file or a
    folder ("a character device", "a FIFO (named pipe)", ...), else None."""
    try:
        mode = os.stat(path).st_mode
    except OSError:
        return None
    for test, kind in _KINDS:
        if test(mode):
            return kind
    return None


def check_output_path(path: str | os.PathLike[str], *, force: bool) -> Path:
    """Return ``path`` as a Path after checking it may be written.

    Raises InputError if it is a special file (device, FIFO, socket: refused even with
    ``force``), if it exists and ``force`` is false, if it is a folder, or if its folder does
    not exist or is not writable.
    """
    p = Path(path)
    kind = special_kind(p)
    if kind is not None:
        raise InputError(
            f"is {kind}, not a regular file; kinteach writes outputs only to regular files "
            "(use '-' for stdout where the command allows it)",
            path=p,
        )
    if p.is_dir():
        raise InputError("is a folder; give a file name for the output", path=p)
    if (p.exists() or p.is_symlink()) and not force:
        raise InputError("exists; pass --force to overwrite it", path=p)
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise InputError(f"output folder {parent} does not exist", path=p)
    if not os.access(parent, os.W_OK):
        raise InputError(f"output folder {parent} is not writable", path=p)
    return p


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # EPERM: someone else's live process
        return True
    return True


def clean_stale_temps(path: str | os.PathLike[str]) -> list[str]:
    """Remove the temp files of ``path`` left by processes that no longer run; their names."""
    p = Path(path)
    parent = p.parent if str(p.parent) else Path(".")
    head = f".{p.name}{TEMP_TAG}"
    removed: list[str] = []
    try:
        entries = list(os.scandir(parent))
    except OSError:
        return removed
    for e in entries:
        if not (e.name.startswith(head) and e.name.endswith(TEMP_SUFFIX)):
            continue
        pid_text = e.name[len(head) :].split("-", 1)[0]
        if not pid_text.isdigit() or _alive(int(pid_text)):
            continue
        with contextlib.suppress(OSError):
            os.unlink(e.path)
            removed.append(e.name)
    return removed


def make_temp(path: str | os.PathLike[str]) -> tuple[int, str]:
    """(fd, name) of a new temp file beside ``path``, named after this process (after removing
    stale ones). InputError when the folder cannot take it."""
    p = Path(path)
    clean_stale_temps(p)
    try:
        return tempfile.mkstemp(
            prefix=f".{p.name}{TEMP_TAG}{os.getpid()}-", suffix=TEMP_SUFFIX, dir=p.parent or "."
        )
    except OSError as e:  # a read-only or pseudo file system (/proc), a full disk, ...
        raise InputError(f"cannot write: {e.strerror or e}", path=p) from None


def commit_temp(tmp: str, path: str | os.PathLike[str], *, force: bool) -> None:
    """Move the finished temp file ``tmp`` to ``path`` (module docstring: link without
    ``force``, replace of a regular file with it). On an InputError ``tmp`` is left to the
    caller. Raises InputError "exists" when another writer got there first."""
    p = Path(path)
    os.chmod(tmp, 0o644)
    kind = special_kind(p)
    if kind is not None:  # appeared since the check: never replaced
        raise InputError(f"is {kind}, not a regular file; not replaced", path=p)
    if force:
        os.replace(tmp, p)
        return
    try:
        os.link(tmp, p)
    except FileExistsError:
        raise InputError("exists; pass --force to overwrite it", path=p) from None
    except OSError as e:
        if e.errno not in _NO_LINK:
            raise
        _claim_and_replace(tmp, p)
        return
    os.unlink(tmp)


def _claim_and_replace(tmp: str, p: Path) -> None:
    """No hard links here: claim the name by an exclusive create, then replace the claim."""
    try:
        fd = os.open(p, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
    except FileExistsError:
        raise InputError("exists; pass --force to overwrite it", path=p) from None
    os.close(fd)
    os.replace(tmp, p)


@contextlib.contextmanager
def atomic_output(path: str | os.PathLike[str], *, force: bool, mode: str = "wb") -> Iterator[IO]:
    """Open a temporary file beside ``path``; on success fsync and commit it (``commit_temp``).

    On any exception (including KeyboardInterrupt) the temporary file is removed and nothing
    is left at ``path``. ``path == "-"`` streams to stdout instead.
    """
    if str(path) == "-":
        stream = sys.stdout.buffer if "b" in mode else sys.stdout
        yield stream
        stream.flush()
        return
    p = check_output_path(path, force=force)
    fd, tmp = make_temp(p)
    try:
        with os.fdopen(fd, mode) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        commit_temp(tmp, p, force=force)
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


class CountingWriter:
    """Forwards writes and counts bytes, so ``tell()`` works on pipes (the MCAP writer calls it)."""

    def __init__(self, raw: IO[bytes]) -> None:
        self._raw = raw
        self._n = 0

    def write(self, data: bytes) -> int:
        self._raw.write(data)
        self._n += len(data)
        return len(data)

    def tell(self) -> int:
        return self._n

    def flush(self) -> None:
        self._raw.flush()
