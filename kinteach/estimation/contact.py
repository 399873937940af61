"""Contact link and Cartesian contact force from the external joint torque ([Saveriano2015] IV-B).

A force on the link moved by joint ``j`` produces torque on ``j`` and the joints before it, none
on the joints after it, so the contact link is the one after the *last* joint (walking a chain
from the root toward a frame) whose ``|tau_e|`` exceeds its threshold. The paper assumes the
contact "always occurs at the end of the contact link": here the next joint's origin, or the
chain's tip frame (``ee``) for the last link. The force ``f_e`` (3,) solves
``tau_e = J_C^T f_e`` by damped least squares (``J_C`` the (3, nv) Jacobian of that point).

Geometry can hide a contact from the threshold rule: on the LWR the flange lies on the A7 axis,
so a push on the flange gives ``tau_7 = 0`` and the rule says "link 6". ``ForceEstimator``
therefore also tries the more distal links of the chain when the chosen one explains
``tau_e`` poorly, and takes one that explains it (residual below ``RESIDUAL_REL`` of
``|tau_e|``) provided its end lies on the axes of all joints in between (so those joints
could not have seen it) -- see ``resolve_contact``. When both explain ``tau_e`` the proximal
link (the paper's rule) wins: torques alone cannot tell them apart.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from kinteach import native

_I3 = np.eye(3)
DEFAULT_THRESHOLD = 0.1  # per-joint |tau_e| threshold [Nm]; see ForceEstimator
FORCE_DAMPING = 5e-3  # DLS damping lambda [m] of tau_e = J_C^T f_e (bias < 0.25 % if sigma > 0.1 m)
AXIS_TOL_M = 1e-3  # a point closer than 1 mm to a joint axis gives that joint ~no torque
RESIDUAL_REL = 0.05  # a contact point "explains" tau_e when |tau_e - J_C^T f_e| < 5 % |tau_e|
TIE_REL = 1e-6  # a distal candidate must beat the best residual by this share of the tolerance


@dataclass(frozen=True, slots=True)
class ContactChain:
    """Joints from the root to a tip frame, with the link after each and its contact point.

    ``joints`` Pinocchio joint ids, ``dofs`` their velocity indices, ``links`` the link (body
    frame) each joint moves, ``offsets`` (n, 3) [m] the contact point of each link in its joint's
    frame (the next joint's origin; the tip frame's origin for the last one), ``tip`` the frame.
    """

    tip: str
    joints: tuple[int, ...]
    dofs: tuple[int, ...]
    links: tuple[str, ...]
    offsets: np.ndarray


def build_chain(model, tip_frame_id: int) -> ContactChain:
    """The 1-DoF joints from the root to frame ``tip_frame_id`` (0-DoF and multi-DoF skipped)."""
    import pinocchio as pin

    path = []
    j = model.frames[tip_frame_id].parentJoint
    while j > 0:
        if model.nvs[j] == 1:
            path.append(j)
        j = model.parents[j]
    path.reverse()
    if not path:
        raise ValueError(f"frame {model.frames[tip_frame_id].name} is not moved by any joint")
    links = []
    for j in path:
        body = [
            f.name
            for f in model.frames
            if f.type == pin.FrameType.BODY
            and f.parentJoint == j
            and model.frames[f.parentFrame].type == pin.FrameType.JOINT
        ]
        links.append(body[0] if body else model.names[j])
    offsets = np.zeros((len(path), 3))
    for i, j in enumerate(path):
        if i + 1 < len(path):  # next joint origin, expressed in joint j's frame
            placement = pin.SE3.Identity()
            k = path[i + 1]
            while k != j:
                placement = model.jointPlacements[k] * placement
                k = model.parents[k]
            offsets[i] = placement.translation
        else:
            offsets[i] = model.frames[tip_frame_id].placement.translation
    offsets.flags.writeable = False
    return ContactChain(
        tip=model.frames[tip_frame_id].name,
        joints=tuple(path),
        dofs=tuple(int(model.idx_vs[j]) for j in path),
        links=tuple(links),
        offsets=offsets,
    )


def contact_index(tau_e: np.ndarray, thresholds: np.ndarray, chain: ContactChain) -> int | None:
    """Position in ``chain`` of the last joint with ``|tau_e| > thresholds`` (nv,), else None."""
    over = (np.abs(tau_e) > thresholds).tolist()  # (nv,) Python bools: cheap to index
    dofs = chain.dofs
    for i in range(len(dofs) - 1, -1, -1):
        if over[dofs[i]]:
            return i
    return None


def contact_link(tau_e: np.ndarray, thresholds: np.ndarray, chain: ContactChain) -> str | None:
    """The link after the last joint of ``chain`` whose ``|tau_e|`` (nv,) [Nm] exceeds its
    threshold (nv,) [Nm] ([Saveriano2015] IV-B thresholding), or ``None`` (no contact)."""
    i = contact_index(tau_e, thresholds, chain)
    return None if i is None else chain.links[i]


def contact_point(data, chain: ContactChain, i: int) -> np.ndarray:
    """World position (3,) [m] of the end of link ``i`` of ``chain`` (``data.oMi`` fresh)."""
    return data.oMi[chain.joints[i]].act(chain.offsets[i])


def point_jacobian(model, data, joint: int, point: np.ndarray) -> np.ndarray:
    """(3, nv) Jacobian of the world point ``point`` (3,) [m] fixed to joint ``joint``'s body.

    ``v_p = v_o + w x (p - o) = (Jv - [p - o]_x Jw) qd`` with ``[Jv; Jw]`` the joint's
    LOCAL_WORLD_ALIGNED Jacobian (needs ``data.J`` fresh, e.g. after ``computeAllTerms``).
    (``[I, -[r]_x] @ J`` would save one numpy call but rounds differently, and the contact
    link choice between links whose ends coincide is a tie that rounding decides: see
    ``resolve_contact``.)
    """
    pin = _pin()
    J = pin.getJointJacobian(model, data, joint, pin.LOCAL_WORLD_ALIGNED)  # (6, nv)
    rx, ry, rz = (point - data.oMi[joint].translation).tolist()  # r = p - o
    rx_ = np.array(((0.0, -rz, ry), (rz, 0.0, -rx), (-ry, rx, 0.0)))  # [r]_x (np.cross: ~24 us)
    return J[:3] - rx_ @ J[3:]


_PIN = []


def _pin():
    """pinocchio, imported on first use (kept out of this module's import)."""
    if not _PIN:
        import pinocchio

        _PIN.append(pinocchio)
    return _PIN[0]


def force_from_torque(
    J_C: np.ndarray, tau_e: np.ndarray, damping: float = FORCE_DAMPING
) -> tuple[np.ndarray, float]:
    """``f_e = (J_C J_C^T + lambda^2 I)^-1 J_C tau_e`` (3,) [N] and the residual norm
    ``|tau_e - J_C^T f_e|`` [Nm] (the part of ``tau_e`` a force at that point cannot explain)."""
    (a, b, c), (_, e, f), (_, _, i) = (J_C @ J_C.T).tolist()  # (3, 3) symmetric
    l2 = damping * damping
    x, y, z = (J_C @ tau_e).tolist()  # (3,)
    fe = np.array(_solve3_sym(a + l2, b, c, e + l2, f, i + l2, x, y, z))  # (3,) SPD solve
    res = tau_e - J_C.T @ fe  # (nv,)
    return fe, math.sqrt(res @ res)


def _solve3_sym(
    a: float, b: float, c: float, e: float, f: float, i: float, x: float, y: float, z: float
) -> tuple[float, float, float]:
    """``A^-1 [x, y, z]`` for the symmetric ``A = [[a, b, c], [b, e, f], [c, f, i]]`` by
    cofactors, in Python floats (``np.linalg.solve`` costs 4-5 us)."""
    c00, c01, c02 = e * i - f * f, f * c - b * i, b * f - e * c
    c11, c12 = a * i - c * c, b * c - a * f
    c22 = a * e - b * b
    det = a * c00 + b * c01 + c * c02
    return (
        (c00 * x + c01 * y + c02 * z) / det,
        (c01 * x + c11 * y + c12 * z) / det,
        (c02 * x + c12 * y + c22 * z) / det,
    )


def _solve3(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``A^-1 b`` for a 3x3 ``A`` by cofactors (2 us; ``np.linalg.solve`` costs 4-5 us)."""
    (a, b_, c), (d, e, f), (g, h, i) = A.tolist()
    x, y, z = b.tolist()
    c00, c01, c02 = e * i - f * h, f * g - d * i, d * h - e * g
    c10, c11, c12 = c * h - b_ * i, a * i - c * g, b_ * g - a * h
    c20, c21, c22 = b_ * f - c * e, c * d - a * f, a * e - b_ * d
    det = a * c00 + b_ * c01 + c * c02
    return (
        np.array(
            [c00 * x + c10 * y + c20 * z, c01 * x + c11 * y + c21 * z, c02 * x + c12 * y + c22 * z]
        )
        / det
    )


def external_force(
    model,
    data,
    joint: int | str,
    point: np.ndarray,
    tau_e: np.ndarray,
    damping: float = FORCE_DAMPING,
) -> np.ndarray:
    """Force ``f_e`` (3,) [N, world] at ``point`` (3,) [m] on the body of ``joint`` (a joint id,
    or a link/frame name whose parent joint is used) from ``tau_e = J_C^T f_e``, damped LS."""
    if isinstance(joint, str):
        joint = model.frames[model.getFrameId(joint)].parentJoint
    J_C = point_jacobian(model, data, int(joint), np.asarray(point, dtype=float))
    return force_from_torque(J_C, tau_e, damping)[0]


def resolve_contact(
    model,
    data,
    chain: ContactChain,
    i: int,
    tau_e: np.ndarray,
    damping: float = FORCE_DAMPING,
    hint: int | None = None,
) -> tuple[int, np.ndarray, np.ndarray]:
    """Contact ``(index in chain, point (3,) [m], f_e (3,) [N])`` starting from the threshold
    rule's index ``i``: keep ``i`` when a force at its end explains ``tau_e`` (residual below
    ``RESIDUAL_REL |tau_e|``); otherwise take the distal link whose end explains it best, if one
    does and its end lies on the axes of the joints in between (they saw no torque because of
    the geometry, not because the contact is before them). A distal link must explain it
    better by ``TIE_REL`` of the tolerance: links whose ends coincide (the LWR's link_5 and
    link_6) explain it equally, and the proximal one is kept whatever the last bit says.
    ``hint``: the index chosen at the previous step; tried first (one solve per step while a
    contact persists)."""
    tol = RESIDUAL_REL * math.sqrt(tau_e @ tau_e)
    if hint is not None and hint > i and hint < len(chain.joints):
        p, f, res, _ = _candidate(model, data, chain, hint, tau_e, damping, False)
        if res <= tol:
            return hint, p, f
    p, f, res, _ = _candidate(model, data, chain, i, tau_e, damping, False)
    if res <= tol:
        return i, p, f
    best = (res, i, p, f)
    margin = TIE_REL * tol
    for c in range(i + 1, len(chain.joints)):
        pc, fc, rc, J_c = _candidate(model, data, chain, c, tau_e, damping, True)
        if J_c is None or not _on_axes(J_c, chain, range(i + 1, c + 1)):
            continue  # a force at pc would load the joints between: not a hidden contact
        if rc < best[0] - margin:  # ties (coinciding link ends) keep the proximal link
            best = (rc, c, pc, fc)
    if best[1] != i and best[0] <= tol:
        return best[1], best[2], best[3]
    return i, p, f


def _candidate(
    model, data, chain: ContactChain, c: int, tau_e: np.ndarray, damping: float, want_jc: bool
) -> tuple[np.ndarray, np.ndarray, float, np.ndarray | None]:
    """``(point (3,), f_e (3,), residual, J_C (3, nv) or None)`` of a contact at the end of
    link ``c``: ``contact_point``, ``point_jacobian`` and ``force_from_torque`` (or the same in
    one call of ``kinteach.native.contact_force``; ``J_C`` only if ``want_jc`` there)."""
    kern = native.kernels()
    if kern is None:
        p = contact_point(data, chain, c)
        J_C = point_jacobian(model, data, chain.joints[c], p)
        f, res = force_from_torque(J_C, tau_e, damping)
        return p, f, res, J_C
    pin = _pin()
    j = chain.joints[c]
    M = data.oMi[j]
    J = pin.getJointJacobian(model, data, j, pin.LOCAL_WORLD_ALIGNED)  # (6, nv)
    p, f = np.empty(3), np.empty(3)
    J_C = np.empty((3, J.shape[1])) if want_jc else None
    res = kern.contact_force(J, M.translation, M.rotation, chain.offsets[c], tau_e, damping,
                             p, f, J_C)  # fmt: skip
    return p, f, res, J_C


def _on_axes(J_C: np.ndarray, chain: ContactChain, positions: range) -> bool:
    """Whether the contact point whose Jacobian is ``J_C`` (3, nv) lies within ``AXIS_TOL_M``
    of the axes of the chain's joints at ``positions`` (then a force there gives those joints
    no torque, whatever its direction).

    For a revolute joint of unit axis ``a`` through ``o``, the point's velocity per unit joint
    rate is ``a x (p - o)``, whose norm is the point's distance to the axis: so the test reads
    the Jacobian's columns. On a model with coupled (mimic) joints a column is the motion of
    the actuated coordinate with everything it drives, which is what loads that coordinate.
    """
    tol2 = AXIS_TOL_M * AXIS_TOL_M
    for k in positions:
        cx, cy, cz = J_C[:, chain.dofs[k]].tolist()  # (3,) m per rad
        if cx * cx + cy * cy + cz * cz > tol2:
            return False
    return True


def contact_resolver(
    model,
    data,
    chains: Sequence[ContactChain],
    thresholds: np.ndarray,
    damping: float = FORCE_DAMPING,
):
    """``kinteach.native``'s ``ContactResolver`` for ``chains`` on ``data``, or None.

    The resolver does in one C call what ``ForceEstimator.step`` does after the observer (every
    chain's ``contact_index``, the hint, ``resolve_contact`` with ``_candidate`` and
    ``_on_axes``), reading zero-copy views of ``data.J`` (the world-frame joint Jacobian columns
    [v at the world origin; w], (6, nv)) and of each chain joint's ``data.oMi[j]`` translation
    and rotation, which Pinocchio updates in place; so it is valid for this ``data`` only (it
    keeps ``data`` referenced). The point Jacobian of a link end P on joint j's body is formed
    as ``getJointJacobian(LOCAL_WORLD_ALIGNED)`` and ``point_jacobian`` form it, operation for
    operation (so ties round alike): column k = ``(v_k - o x w_k) - [P - o]_x w_k`` (which is
    ``v_k + w_k x P``) for the dofs k that move j (``model.supports[j]``), 0 elsewhere, with o
    joint j's origin. The constants ``RESIDUAL_REL``, ``AXIS_TOL_M`` and ``TIE_REL`` are passed
    from here (one source of truth).

    None when the kernels are missing or off, when ``data.J`` is not (6, nv) (justin19's Data
    has extra columns for its mimic joints) or when a chain joint is not 1-DoF: the Python path
    (``contact_index`` + ``resolve_contact``) runs then, and stays the reference.
    """
    kern = native.kernels()
    cls = getattr(kern, "ContactResolver", None) if kern is not None else None
    if cls is None:
        return None
    J = data.J
    if J.shape != (6, model.nv) or any(model.nvs[j] != 1 for c in chains for j in c.joints):
        return None
    specs = []
    for chain in chains:
        supports = []
        for j in chain.joints:
            dofs: list[int] = []
            for s in model.supports[j].tolist()[1:]:  # joint ids root..j, without the universe
                dofs.extend(range(int(model.idx_vs[s]), int(model.idx_vs[s] + model.nvs[s])))
            supports.append(tuple(dofs))
        origins = tuple(data.oMi[j].translation for j in chain.joints)  # (3,) views
        rotations = tuple(data.oMi[j].rotation for j in chain.joints)  # (3, 3) views
        specs.append((chain.dofs, chain.offsets, origins, rotations, tuple(supports)))
    return cls(J, tuple(specs), np.ascontiguousarray(thresholds, dtype=float), float(damping),
               RESIDUAL_REL, AXIS_TOL_M, TIE_REL, data)  # fmt: skip


def as_thresholds(thresholds: float | Sequence[float] | np.ndarray, nv: int) -> np.ndarray:
    """Per-joint thresholds (nv,) [Nm] from a scalar or a sequence; positive, finite."""
    thr = np.broadcast_to(np.asarray(thresholds, dtype=float), (nv,)).copy()
    if not np.all(np.isfinite(thr) & (thr > 0.0)):
        raise ValueError(f"contact thresholds must be positive and finite, got {thr.tolist()}")
    return thr


def noise_thresholds(tau_e_samples: np.ndarray, k: float = 6.0, floor: float = 0.02) -> np.ndarray:
    """Per-joint thresholds (nv,) [Nm] from observer output without contact (T, nv):
    ``max(floor, |mean| + k std)`` -- k = 6 makes a false detection rare for Gaussian noise."""
    X = np.asarray(tau_e_samples, dtype=float)
    return np.maximum(floor, np.abs(X.mean(axis=0)) + k * X.std(axis=0))
