"""Is the compiled C extension the build of the C sources beside it? (docs/DEVELOPING.md)

The build (``hatch_build.py``) links a string ``KINTEACH_SOURCES_SHA256=<hex>`` into
``kinteach/native/_kernels*.so``: the SHA-256 of the C sources it compiled (``sources_sha256``).
At import, ``kinteach.native`` reads it back from the file (``embedded_sha256``) and compares
it with the sources present; an extension built from other sources (a checkout whose C files
changed after the last build) is stale: it is not loaded, a warning says how to rebuild, and
the numpy laws run.

Standard library only: ``hatch_build.py`` loads this file by path, outside the package.
"""

from __future__ import annotations

import hashlib
import mmap
import re
from pathlib import Path

MARKER = b"KINTEACH_SOURCES_SHA256="
SOURCE_GLOBS = ("*.c", "*.h")
_LIBRARY_SUFFIXES = (".so", ".pyd", ".dylib")
_HEX = re.compile(rb"KINTEACH_SOURCES_SHA256=([0-9a-f]{64})")


def sources_sha256(folder: Path) -> str | None:
    """SHA-256 over the C sources in ``folder`` (names and contents, sorted), None if none."""
    files = sorted({p for g in SOURCE_GLOBS for p in Path(folder).glob(g)}, key=lambda p: p.name)
    if not files:
        return None
    h = hashlib.sha256()
    for p in files:
        data = p.read_bytes()
        h.update(p.name.encode() + b"\0" + str(len(data)).encode() + b"\0" + data)
    return h.hexdigest()


def embedded_sha256(library: Path) -> str | None:
    """The sources' SHA-256 linked into a built extension, None if it carries none."""
    with open(library, "rb") as f, mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as mm:
        at = mm.find(MARKER)
        found = b"" if at < 0 else mm[at : at + len(MARKER) + 64]
    m = _HEX.fullmatch(found)
    return None if m is None else m.group(1).decode()


def staleness(library: Path) -> str | None:
    """Why the extension at ``library`` does not match the sources beside it, or None when it
    does (or when no sources ship beside it: nothing to compare with)."""
    want = sources_sha256(Path(library).parent)
    if want is None:
        return None
    have = embedded_sha256(library)
    if have is None:
        return "it carries no sources hash (built by an older kinteach)"
    if have != want:
        return "the C sources changed after it was built"
    return None


def refuse_stale(module: str) -> bool:
    """True (after a warning) when the extension ``module`` exists but is stale."""
    import warnings
    from importlib.util import find_spec

    try:
        spec = find_spec(module)
    except (ImportError, ValueError):
        return False
    if spec is None or not spec.origin or not spec.origin.endswith(_LIBRARY_SUFFIXES):
        return False
    why = staleness(Path(spec.origin))
    if why is None:
        return False
    warnings.warn(
        f"kinteach: not using the C kernels {spec.origin}: {why}; the numpy laws run. "
        "Rebuild with `python hatch_build.py` (or reinstall kinteach).",
        StaleExtensionWarning,
        stacklevel=3,
    )
    return True


class StaleExtensionWarning(RuntimeWarning):
    """The compiled C kernels do not match the C sources beside them (not used)."""
