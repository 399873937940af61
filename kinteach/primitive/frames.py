"""Multi-frame and joint-space primitives: how dims name frames, and demos made from joint paths.

**Dim names.** A multi-frame primitive (one HMM over several robot frames, [Lee2011] V-A: "a
set of m reference positions p_ref,i and orientations R_ref,i") names its dims
``<frame>.x, <frame>.y, <frame>.z`` (position, m, world frame) and ``<frame>.rx, <frame>.ry,
<frame>.rz`` (orientation, rad). A frame may have a position, an orientation or both (a pose);
each triple is complete or absent. A joint-space primitive names its dims after the robot's
joints (rad). The legacy single-frame ``x, y, z`` dims belong to ``prim.frame``.

**Orientation representation (no wrap-around trouble).** ``phi = vee(log(R_0^T R))`` (3,), the
rotation vector of the frame's orientation ``R`` relative to a per-frame reference orientation
``R_0`` (``R = R_0 exp([phi]_x)``), with two rules that keep it continuous:

- ``R_0`` is the frame's orientation at the robot's home configuration unless given
  (so every demo of one robot shares it without extra files); the primitive records it in
  ``provenance["orientation_reference"] = {frame: 3x3 nested list}`` (:func:`with_orientation_
  reference`); a primitive without that key is read against the robot's home.
- Along a demo the vector is *unwrapped*: ``log`` returns ``|phi| <= pi``; where a motion
  crosses ``|phi| = pi`` the equivalent vector ``phi - 2 pi k phi/|phi|`` (same rotation)
  nearest the previous sample is taken, so a demo turning through +-pi about the reference stays
  smooth (``|phi|`` may exceed pi; ``exp`` maps any vector to a valid rotation).

Regression (HMM/GMR) averages vectors, which is safe for a continuous representation;
``rotations_from_vectors`` turns generated vectors back into proper rotations (orthonormal,
det +1) by Rodrigues' formula: no renormalization is needed.

API: :func:`split_frames`, :func:`is_joint_space`, :func:`frame_dims`,
:func:`frames_demo_from_joints`, :func:`unwrap_rotation_vectors`,
:func:`rotations_from_vectors`, :func:`orientation_reference`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from kinteach.demo.types import Demo
from kinteach.errors import InputError

POS_AXES = ("x", "y", "z")
ROT_AXES = ("rx", "ry", "rz")
KINDS = ("pose", "position", "orientation")
REFERENCE_KEY = "orientation_reference"

FrameIndex = tuple[tuple[int, int, int] | None, tuple[int, int, int] | None]

# [Lee2011] VI: the upper-body components used on Justin (pelvis pose -> torso orientation,
# since justin19's pelvis is fixed; the head is position-controlled but its orientation is still
# a reference for the neck joints).
JUSTIN_FRAMES: dict[str, str] = {
    "r_hand": "pose",
    "r_elbow": "position",
    "l_hand": "pose",
    "l_elbow": "position",
    "torso": "orientation",
    "chest": "pose",
    "head": "orientation",
}


def frame_dims(frames: Mapping[str, str] | Sequence[str]) -> tuple[str, ...]:
    """Dim names of a frame selection ``{frame: "pose" | "position" | "orientation"}``
    (a plain sequence of names means poses), in the given order."""
    spec = _spec(frames)
    dims: list[str] = []
    for frame, kind in spec.items():
        if kind in ("pose", "position"):
            dims += [f"{frame}.{a}" for a in POS_AXES]
        if kind in ("pose", "orientation"):
            dims += [f"{frame}.{a}" for a in ROT_AXES]
    return tuple(dims)


def _spec(frames: Mapping[str, str] | Sequence[str]) -> dict[str, str]:
    spec = dict(frames) if isinstance(frames, Mapping) else {str(f): "pose" for f in frames}
    if not spec:
        raise InputError("no frames selected")
    for frame, kind in spec.items():
        if kind not in KINDS:
            raise InputError(f"frame {frame!r}: kind {kind!r} is not one of {', '.join(KINDS)}")
    return spec


def split_frames(prim_or_dims: Any) -> dict[str, FrameIndex]:
    """``{frame: (pos_idx | None, rot_idx | None)}``: indices of each frame's position and
    orientation triples into the primitive's dims (frames in order of first appearance).

    Accepts a ``Primitive`` (``x, y, z`` dims map to ``prim.frame``) or a sequence of dim names.
    InputError when a triple is incomplete or a dim is neither ``<frame>.<axis>`` nor
    ``x/y/z``; a joint-space primitive (no dotted dims) gives ``{}``.
    """
    dims = tuple(getattr(prim_or_dims, "dims", prim_or_dims))
    frame0 = getattr(prim_or_dims, "frame", "ee")
    found: dict[str, dict[str, int]] = {}
    for i, d in enumerate(dims):
        if d in POS_AXES:
            frame, axis = frame0, d
        elif "." in d:
            frame, axis = d.rsplit(".", 1)
            if axis not in POS_AXES + ROT_AXES:
                raise InputError(
                    f"dim {d!r}: axis {axis!r} is not one of {', '.join(POS_AXES + ROT_AXES)}"
                )
        else:
            continue  # a joint name
        slot = found.setdefault(frame, {})
        if axis in slot:
            raise InputError(f"dim {d!r} appears twice")
        slot[axis] = i
    out: dict[str, FrameIndex] = {}
    for frame, slot in found.items():
        parts: list[tuple[int, int, int] | None] = []
        for axes in (POS_AXES, ROT_AXES):
            have = [a for a in axes if a in slot]
            if have and len(have) != 3:
                missing = [f"{frame}.{a}" for a in axes if a not in slot]
                raise InputError(f"frame {frame!r} has dims {have} but lacks {missing}")
            parts.append(tuple(slot[a] for a in axes) if have else None)  # type: ignore[arg-type]
        out[frame] = (parts[0], parts[1])
    return out


def is_joint_space(prim: Any, joint_names: Sequence[str]) -> bool:
    """True when every dim of ``prim`` is one of ``joint_names`` (a joint-space primitive)."""
    names = set(joint_names)
    return bool(prim.dims) and all(d in names for d in prim.dims)


def is_multiframe(prim: Any) -> bool:
    """True when the dims are ``<frame>.<axis>`` over more than one frame, or carry an
    orientation (anything a plain ``x, y, z`` position primitive cannot express)."""
    try:
        parts = split_frames(prim)
    except InputError:
        return True  # malformed: let the multi-frame path report it
    return len(parts) > 1 or any(rot is not None for _pos, rot in parts.values())


# --- orientation representation --------------------------------------------------------------


def unwrap_rotation_vectors(Phi: np.ndarray) -> np.ndarray:
    """Continuous rotation vectors (T, 3) from principal ones ``|phi| <= pi`` (T, 3), rad.

    At each sample, of the vectors ``phi + 2 pi k phi/|phi|`` (k integer; all the same
    rotation) the one nearest the previous output is kept.
    """
    Phi = np.asarray(Phi, dtype=float)
    out = Phi.copy()
    for k in range(1, Phi.shape[0]):
        phi = Phi[k]
        th = float(np.linalg.norm(phi))
        if th < 1e-9:
            # the zero rotation: equivalents are 2 pi k u for any axis u; take the previous axis
            prev = out[k - 1]
            pn = float(np.linalg.norm(prev))
            if pn > math.pi:
                u = prev / pn
                n = round(pn / (2.0 * math.pi))
                out[k] = 2.0 * math.pi * n * u
            continue
        u = phi / th
        prev = out[k - 1]
        best, best_d = phi, float(np.linalg.norm(phi - prev))
        for n in (-2, -1, 1, 2):
            cand = (th + 2.0 * math.pi * n) * u
            d = float(np.linalg.norm(cand - prev))
            if d < best_d:
                best, best_d = cand, d
        out[k] = best
    return out


def rotations_from_vectors(Phi: np.ndarray, R0: np.ndarray) -> np.ndarray:
    """Rotations ``R_0 exp([phi]_x)`` (T, 3, 3) of rotation vectors ``Phi`` (T, 3) [rad]."""
    from scipy.spatial.transform import Rotation

    Phi = np.asarray(Phi, dtype=float).reshape(-1, 3)
    return np.asarray(R0, dtype=float) @ Rotation.from_rotvec(Phi).as_matrix()


def rotation_vectors(R: np.ndarray, R0: np.ndarray) -> np.ndarray:
    """Unwrapped ``vee(log(R_0^T R))`` (T, 3) [rad] of rotations ``R`` (T, 3, 3)."""
    from scipy.spatial.transform import Rotation

    rel = np.swapaxes(np.asarray(R0, dtype=float), -1, -2) @ np.asarray(R, dtype=float)
    return unwrap_rotation_vectors(Rotation.from_matrix(rel).as_rotvec())


def orientation_reference(prim: Any, frame: str, default: np.ndarray | None = None) -> np.ndarray:
    """``R_0`` (3, 3) of ``frame`` recorded in ``prim.provenance`` (else ``default``)."""
    refs = (getattr(prim, "provenance", None) or {}).get(REFERENCE_KEY) or {}
    if frame in refs:
        R0 = np.asarray(refs[frame], dtype=float)
        if R0.shape != (3, 3) or not np.allclose(R0.T @ R0, np.eye(3), atol=1e-6):
            raise InputError(f"provenance {REFERENCE_KEY}.{frame} is not a 3x3 rotation")
        return R0
    if default is None:
        raise InputError(f"primitive has no {REFERENCE_KEY} for frame {frame!r}")
    return np.asarray(default, dtype=float)


def with_orientation_reference(prim: Any, references: Mapping[str, np.ndarray]) -> Any:
    """A copy of ``prim`` whose provenance records ``references`` ({frame: R_0 (3, 3)})."""
    prov = dict(prim.provenance)
    prov[REFERENCE_KEY] = {
        f: [[float(v) for v in row] for row in np.asarray(R, dtype=float)]
        for f, R in references.items()
    }
    return replace(prim, provenance=prov, content_sha256=None)


def home_orientations(robot: Any, frames: Sequence[str]) -> dict[str, np.ndarray]:
    """Each frame's world orientation (3, 3) at the robot's home configuration."""
    import pinocchio as pin

    model, data = robot.pinocchio()
    pin.framesForwardKinematics(model, data, np.asarray(robot.home, dtype=float))
    return {f: data.oMf[robot.frame_id(model, f)].rotation.copy() for f in frames}


# --- demos from joint paths ------------------------------------------------------------------


def frames_demo_from_joints(
    robot: Any,
    t: np.ndarray,
    Q: np.ndarray,
    frames: Mapping[str, str] | Sequence[str] = JUSTIN_FRAMES,
    *,
    references: Mapping[str, np.ndarray] | None = None,
    source: str = "<joints>",
) -> Demo:
    """A multi-frame demo by forward kinematics of a joint path.

    Args:
        robot: a ``kinteach.robot.Robot``.
        t: (T,) sample times, s.
        Q: (T, nq) joint positions in ``robot.joint_names`` order, rad.
        frames: ``{frame: "pose" | "position" | "orientation"}`` (a sequence means poses);
            default: [Lee2011] VI's selection (:data:`JUSTIN_FRAMES`).
        references: ``R_0`` per frame (default: the frame's orientation at ``robot.home``).
        source: the demo's source name.

    Returns:
        ``Demo`` with columns :func:`frame_dims` (positions in m, world frame; orientations as
        unwrapped rotation vectors relative to ``R_0``, rad).
    """
    import pinocchio as pin

    spec = _spec(frames)
    t = np.asarray(t, dtype=float)
    Q = np.asarray(Q, dtype=float)
    model, data = robot.pinocchio()
    if Q.ndim != 2 or Q.shape != (t.shape[0], model.nq):
        raise InputError(f"joint path must be (T={t.shape[0]}, nq={model.nq}), got {Q.shape}")
    fids = {}
    for f in spec:
        try:
            fids[f] = int(robot.frame_id(model, f))
        except (KeyError, ValueError, InputError) as e:
            raise InputError(
                f"robot {robot.name!r} has no frame {f!r}; its frames: {', '.join(robot.frames)}"
            ) from e
    rot_frames = [f for f, k in spec.items() if k != "position"]
    R0 = dict(home_orientations(robot, rot_frames))
    if references:
        R0.update({f: np.asarray(R, dtype=float) for f, R in references.items()})
    P = {f: np.empty((t.shape[0], 3)) for f in spec}
    R = {f: np.empty((t.shape[0], 3, 3)) for f in rot_frames}
    for k in range(t.shape[0]):
        pin.framesForwardKinematics(model, data, Q[k])
        for f, fid in fids.items():
            P[f][k] = data.oMf[fid].translation
            if f in R:
                R[f][k] = data.oMf[fid].rotation
    cols = []
    for f, kind in spec.items():
        if kind in ("pose", "position"):
            cols.append(P[f])
        if kind in ("pose", "orientation"):
            cols.append(rotation_vectors(R[f], R0[f]))
    return Demo(t, np.concatenate(cols, axis=1), frame_dims(spec), source=source)
