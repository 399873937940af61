"""Mesh files of a URDF read into vertex and face arrays: STL (ASCII or binary), OBJ, DAE.

trimesh reads them (pycollada for COLLADA ``.dae``), whatever the suffix's case; a file with
several parts (a DAE scene, an OBJ with groups) becomes one mesh with each part placed by its
scene transform. The URDF's ``scale`` multiplies the vertices. MuJoCo receives the arrays (it
reads neither DAE nor ASCII STL itself), as

- a visual: the whole mesh (logs and rendering);
- a collision: its convex hull (what MuJoCo collides anyway), with at most
  ``MAX_HULL_VERTICES`` vertices: a larger hull is simplified by keeping the vertices farthest
  along a fixed set of directions, so a scanned 100k-face link costs a small hull.

Errors name the URDF, the mesh file and what trimesh said.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import cast

import numpy as np

from kinteach.errors import InputError

MESH_SUFFIXES = (".stl", ".obj", ".dae")
MAX_HULL_VERTICES = 64
"""Vertices of a collision hull at most: MuJoCo's convex collision costs grow with them, and a
64-vertex hull of a link differs from the full hull by well under a millimetre for
arm-sized links."""


@dataclass(frozen=True, slots=True)
class MeshData:
    """Vertices (n, 3) in m (scaled, in the mesh file's frame) and triangles (m, 3) int."""

    vertices: np.ndarray
    faces: np.ndarray


def check_suffix(path: Path, filename: str, urdf: Path) -> None:
    if path.suffix.lower() not in MESH_SUFFIXES:
        raise InputError(
            f"mesh {filename!r}: {path.suffix or 'no suffix'} is not read "
            f"(allowed: {', '.join(MESH_SUFFIXES)}, any case)",
            path=urdf,
        )


@lru_cache(maxsize=512)
def _load(path: str, mtime_ns: int) -> MeshData:
    import trimesh

    suffix = Path(path).suffix.lower().lstrip(".")
    with open(path, "rb") as f:
        # force="mesh" returns a Trimesh (load_scene(...).to_mesh()); load() is typed Geometry
        loaded = cast(
            "trimesh.Trimesh", trimesh.load(f, file_type=suffix, force="mesh", process=False)
        )
    V = np.asarray(loaded.vertices, dtype=float)  # (n, 3)
    F = np.asarray(loaded.faces, dtype=np.int32)  # (m, 3)
    V.setflags(write=False)
    F.setflags(write=False)
    return MeshData(V, F)


def load_mesh(
    path: Path, scale: tuple[float, ...] = (1.0, 1.0, 1.0), urdf: Path | None = None
) -> MeshData:
    """The mesh at ``path`` with ``scale`` (3,) applied. InputError naming it when unreadable
    or empty (no triangles)."""
    from kinteach.limits import MAX_MESH_BYTES, check_size

    check_size(path, MAX_MESH_BYTES, "mesh")
    try:
        raw = _load(str(path), path.stat().st_mtime_ns)
    except InputError:
        raise
    except Exception as e:
        raise InputError(
            f"mesh {path}: cannot be read ({type(e).__name__}: {e})", path=urdf or path
        ) from None
    if raw.faces.shape[0] == 0 or raw.vertices.shape[0] < 4:
        raise InputError(f"mesh {path}: has no triangles", path=urdf or path)
    s = np.asarray(scale, dtype=float).reshape(3)
    V = raw.vertices * s  # (n, 3)
    F = raw.faces
    if np.prod(np.sign(s)) < 0:  # a mirroring scale flips the triangles' orientation
        F = F[:, ::-1]
    if not np.all(np.isfinite(V)):
        raise InputError(f"mesh {path}: non-finite vertices", path=urdf or path)
    return MeshData(V, np.ascontiguousarray(F))


def collision_hull(mesh: MeshData, max_vertices: int = MAX_HULL_VERTICES) -> MeshData:
    """The convex hull of ``mesh`` with at most ``max_vertices`` vertices (see the module)."""
    from scipy.spatial import ConvexHull, QhullError

    V = mesh.vertices
    try:
        hull = ConvexHull(V)
    except (QhullError, ValueError):  # flat or degenerate: keep it, MuJoCo handles it
        return mesh
    P = V[hull.vertices]  # (h, 3)
    if P.shape[0] > max_vertices:
        D = _directions(max_vertices)  # (k, 3)
        P = P[np.unique(np.argmax(P @ D.T, axis=0))]  # the extreme vertex along each direction
        hull = ConvexHull(P)
    return MeshData(
        np.ascontiguousarray(hull.points), np.ascontiguousarray(hull.simplices, dtype=np.int32)
    )


def _directions(n: int) -> np.ndarray:
    """(n, 3) unit vectors spread on the sphere (Fibonacci lattice)."""
    i = np.arange(n) + 0.5
    z = 1.0 - 2.0 * i / n
    r = np.sqrt(1.0 - z * z)
    phi = np.pi * (1.0 + 5**0.5) * i
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)
