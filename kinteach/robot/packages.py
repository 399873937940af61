"""Mesh file names of a URDF resolved the way ROS resolves them.

A URDF names its meshes as

- ``package://NAME/REST``: REST inside the ROS package NAME. The package folder is looked for,
  in this order, in the ``--package-dir NAME=DIR`` map; among the URDF's ancestor folders (a
  folder called NAME, one whose ``package.xml`` declares ``<name>NAME</name>``, or a folder NAME
  beside an ancestor, as in a workspace's ``src/``); in ``ROS_PACKAGE_PATH`` (ROS 1: each entry
  is a package or holds packages, a few levels deep); in ``AMENT_PREFIX_PATH`` (ROS 2:
  ``PREFIX/share/NAME``). REST may not leave the package folder (``..`` past its top).
- ``file:///abs/path`` or an absolute path: that file.
- a relative path: relative to the URDF's folder (``../meshes/a.stl`` is common and allowed).

Every failure is an ``InputError`` naming the URDF, the mesh and where it looked.
"""

from __future__ import annotations

import os
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from urllib.parse import unquote

from kinteach.errors import InputError

SEARCH_DEPTH = 3
"""Folder levels below a ROS_PACKAGE_PATH entry searched for a package.xml (ROS 1's rospack
crawls the whole tree; three levels cover ``ws/src/pkg`` and ``repo/group/pkg``)."""
_NAME_RE = re.compile(r"<name>\s*([^<\s]+)\s*</name>")


@dataclass(frozen=True, slots=True)
class PackageResolver:
    """Where ``package://`` names point. ``package_dirs``: NAME -> folder (``--package-dir``),
    searched first; ``environ``: the environment read for ROS_PACKAGE_PATH and
    AMENT_PREFIX_PATH (default: ``os.environ`` at the time of the call)."""

    package_dirs: Mapping[str, str] = field(default_factory=dict)
    environ: Mapping[str, str] | None = None

    def package_folder(self, name: str, urdf_path: Path) -> Path | None:
        """The folder of package ``name`` for the URDF at ``urdf_path``, or None."""
        if name in self.package_dirs:
            p = Path(self.package_dirs[name]).expanduser()
            return p.resolve() if p.is_dir() else None
        for anc in Path(urdf_path).resolve().parents:
            if anc.name == name or _declared_name(anc) == name:
                return anc
            if (anc / name).is_dir():
                return anc / name
        env = os.environ if self.environ is None else self.environ
        for entry in _entries(env.get("ROS_PACKAGE_PATH", "")):
            found = _search(entry, name, SEARCH_DEPTH)
            if found is not None:
                return found
        for prefix in _entries(env.get("AMENT_PREFIX_PATH", "")):
            if (prefix / "share" / name).is_dir():
                return (prefix / "share" / name).resolve()
        return None

    def resolve(self, filename: str, urdf_path: Path) -> Path:
        """The file a URDF ``<mesh filename=...>`` names (it must exist)."""
        urdf_path = Path(urdf_path)
        if filename.startswith("package://"):
            name, _, rest = filename[len("package://") :].partition("/")
            pkg = self.package_folder(name, urdf_path)
            if pkg is None:
                raise InputError(
                    f"mesh {filename!r}: package {name!r} not found (looked in --package-dir, "
                    "the URDF's ancestor folders, ROS_PACKAGE_PATH and AMENT_PREFIX_PATH; "
                    f"give --package-dir {name}=DIR)",
                    path=urdf_path,
                )
            p = (pkg / unquote(rest)).resolve()
            if not p.is_relative_to(pkg.resolve()):
                raise InputError(
                    f"mesh {filename!r} escapes its package folder {pkg}", path=urdf_path
                )
        elif filename.startswith("file://"):
            p = Path(unquote(filename[len("file://") :]))
            if not p.is_absolute():
                p = urdf_path.parent / p
        elif "://" in filename:
            raise InputError(
                f"mesh {filename!r}: only package://, file:// and plain paths are read",
                path=urdf_path,
            )
        else:
            p = Path(filename)
            if not p.is_absolute():
                p = urdf_path.parent / p
        if not p.is_file():
            raise InputError(f"mesh {filename!r} not found (looked for {p})", path=urdf_path)
        return p.resolve()


def _entries(value: str) -> list[Path]:
    return [Path(v) for v in value.split(os.pathsep) if v.strip()]


@lru_cache(maxsize=256)
def _declared_name(folder: Path) -> str | None:
    """The ``<name>`` a folder's package.xml declares, or None."""
    xml = folder / "package.xml"
    try:
        m = _NAME_RE.search(xml.read_text(encoding="utf-8", errors="replace")[:20000])
    except OSError:
        return None
    return m.group(1) if m else None


def _search(root: Path, name: str, depth: int) -> Path | None:
    """A package called ``name`` at or below ``root`` (``depth`` levels), breadth first."""
    level = [root]
    for _ in range(depth + 1):
        nxt: list[Path] = []
        for d in level:
            if not d.is_dir():
                continue
            if _declared_name(d) == name or (d.name == name and (d / "package.xml").is_file()):
                return d.resolve()
            if (d / "package.xml").is_file():  # a package holds no packages
                continue
            try:
                nxt.extend(sorted(c for c in d.iterdir() if c.is_dir()))
            except OSError:
                continue
        level = nxt
    return None
