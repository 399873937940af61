"""Rotation errors for the control tasks: the SO(3) log map written out by hand.

The error between a frame's rotation ``R`` and its reference ``R_d`` is taken in the world frame,
``E = R R_d^T = exp(theta [a]_x)`` (rotation angle ``theta`` in [0, pi], unit axis ``a`` in world
coordinates). With world-aligned Jacobians (angular velocity ``omega`` in world coordinates,
``Rdot = [omega]_x R``), a left perturbation ``E -> exp([omega dt]_x) E`` changes the angle by
``dtheta = a . omega dt``: this is what makes ``a`` the gradient direction of a potential on
``theta`` (used by :mod:`kinteach.control.stiffness`) and ``theta a`` the feedback direction of
the end-effector task (:mod:`kinteach.control.tasks`).

These are plain-Python formulas on 3x3 arrays: on such tiny arrays a numpy call costs ~1 us,
so the hand-written version (about 2 us) is several times faster than ``scipy`` rotations.
"""

from __future__ import annotations

import math

import numpy as np

# Below this sin(theta) the axis is read from the symmetric part of E instead of its skew part
# (near theta = pi the skew part vanishes and loses the axis: at sin(theta) = 1e-6 the skew
# axis is off by 2e-10 rad, from the symmetric part by 1e-16).
_SIN_SMALL = 1e-3


def angle_axis_floats(E: np.ndarray) -> tuple[float, tuple[float, float, float]]:
    """:func:`rotation_angle_axis` with the axis as a tuple of floats (for scalar loops)."""
    (e00, e01, e02), (e10, e11, e12), (e20, e21, e22) = E.tolist()
    vx, vy, vz = e21 - e12, e02 - e20, e10 - e01  # 2 sin(theta) a
    c = 0.5 * (e00 + e11 + e22 - 1.0)  # cos(theta)
    c = 1.0 if c > 1.0 else (-1.0 if c < -1.0 else c)
    s2 = math.sqrt(vx * vx + vy * vy + vz * vz)  # 2 sin(theta)
    theta = math.atan2(0.5 * s2, c)
    if c > 0.0 or 0.5 * s2 > _SIN_SMALL:
        if s2 == 0.0:  # theta = 0: the axis is undefined, theta * a = 0
            return theta, (0.0, 0.0, 0.0)
        return theta, (vx / s2, vy / s2, vz / s2)
    # theta ~ pi: (E + E^T) / 2 - c I = (1 - c) a a^T; take the largest diagonal's column.
    d = (e00 - c, e11 - c, e22 - c)
    i = max(range(3), key=d.__getitem__)
    B = ((e00 - c, 0.5 * (e01 + e10), 0.5 * (e02 + e20)),
         (0.5 * (e01 + e10), e11 - c, 0.5 * (e12 + e21)),
         (0.5 * (e02 + e20), 0.5 * (e12 + e21), e22 - c))  # fmt: skip
    ax, ay, az = B[i]
    if ax * vx + ay * vy + az * vz < 0.0:  # keep the sign the skew part still carries
        ax, ay, az = -ax, -ay, -az
    n = math.sqrt(ax * ax + ay * ay + az * az)
    return theta, (ax / n, ay / n, az / n)


def error_angle_axis(R: np.ndarray, R_d9: np.ndarray) -> tuple[float, tuple[float, float, float]]:
    """:func:`angle_axis_floats` of the error ``E = R R_d^T`` from ``R`` (3, 3) and ``R_d``'s
    9 entries in row order (9,), without forming ``E`` when ``theta < pi / 2``.

    There the trace and the skew part of ``E`` (``E_ij = R_i . Rd_j``, rows) carry the angle
    and the axis well; for larger angles (rare) ``E`` is formed and the general formula runs.
    The compiled form is the rotation part of ``tube_errors`` in ``kinteach/native/_kernels.c``.
    """
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R.tolist()
    a00, a01, a02, a10, a11, a12, a20, a21, a22 = R_d9.tolist()
    tr = (r00 * a00 + r01 * a01 + r02 * a02 + r10 * a10 + r11 * a11 + r12 * a12
          + r20 * a20 + r21 * a21 + r22 * a22)  # fmt: skip
    vx = r20 * a10 + r21 * a11 + r22 * a12 - r10 * a20 - r11 * a21 - r12 * a22
    vy = r00 * a20 + r01 * a21 + r02 * a22 - r20 * a00 - r21 * a01 - r22 * a02
    vz = r10 * a00 + r11 * a01 + r12 * a02 - r00 * a10 - r01 * a11 - r02 * a12
    c = 0.5 * (tr - 1.0)  # cos(theta)
    if c > 0.0:
        s2 = math.sqrt(vx * vx + vy * vy + vz * vz)  # 2 sin(theta)
        theta = math.atan2(0.5 * s2, c if c < 1.0 else 1.0)
        return theta, ((vx / s2, vy / s2, vz / s2) if s2 > 0.0 else (0.0, 0.0, 0.0))
    return angle_axis_floats(R @ R_d9.reshape(3, 3).T)


def rotation_angle_axis(E: np.ndarray) -> tuple[float, np.ndarray]:
    """Angle and axis of a rotation matrix: ``E = exp(theta [a]_x)``.

    Args:
        E: (3, 3) rotation matrix.

    Returns:
        ``(theta, a)``: angle in rad in [0, pi] and (3,) unit axis. For ``theta = 0`` the axis is
        undefined and returned as ``[0, 0, 0]`` (so ``theta * a`` is the correct zero rotation
        vector); near ``theta = pi`` it is recovered from the symmetric part of ``E`` (its
        sign is then arbitrary, as it must be: both signs give the same rotation).
    """
    theta, a = angle_axis_floats(E)
    return theta, np.array(a)


def rotation_log(E: np.ndarray) -> np.ndarray:
    """Rotation vector ``theta a = vee(log(E))`` of a (3, 3) rotation matrix, in rad, (3,)."""
    theta, a = rotation_angle_axis(E)
    return theta * a


def orientation_error(R: np.ndarray, R_d: np.ndarray) -> np.ndarray:
    """World-frame rotation vector that takes ``R`` to ``R_d``: ``vee(log(R_d R^T))``, rad (3,).

    This is the feedback direction of an orientation task: ``omega = K_o * orientation_error``
    turns ``R`` towards ``R_d`` (``R_d R^T`` is the inverse of the error ``E = R R_d^T``).
    """
    return rotation_log(R_d @ R.T)


def skew(v: np.ndarray) -> np.ndarray:
    """(3, 3) cross-product matrix ``[v]_x`` of a (3,) vector."""
    x, y, z = v.tolist()
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def rotation_exp(phi: np.ndarray) -> np.ndarray:
    """Rodrigues' formula: (3, 3) rotation ``exp([phi]_x)`` of a (3,) rotation vector in rad."""
    theta = math.sqrt(float(phi @ phi))
    P = skew(phi)
    if theta < 1e-8:
        return np.eye(3) + P + 0.5 * (P @ P)
    return (
        np.eye(3)
        + (math.sin(theta) / theta) * P
        + ((1.0 - math.cos(theta)) / (theta * theta)) * (P @ P)
    )


def quat_wxyz(R: np.ndarray) -> tuple[float, float, float, float]:
    """Unit quaternion (w, x, y, z) of a (3, 3) rotation matrix (Shepperd's method, scalar math;
    ``quat_of`` in ``kinteach/native/_kernels.c`` is its compiled twin)."""
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R.tolist()
    tr = r00 + r11 + r22
    if tr > 0.0:
        s = 2.0 * math.sqrt(1.0 + tr)
        return (0.25 * s, (r21 - r12) / s, (r02 - r20) / s, (r10 - r01) / s)
    if r00 > r11 and r00 > r22:
        s = 2.0 * math.sqrt(1.0 + r00 - r11 - r22)
        return ((r21 - r12) / s, 0.25 * s, (r01 + r10) / s, (r02 + r20) / s)
    if r11 > r22:
        s = 2.0 * math.sqrt(1.0 + r11 - r00 - r22)
        return ((r02 - r20) / s, (r01 + r10) / s, 0.25 * s, (r12 + r21) / s)
    s = 2.0 * math.sqrt(1.0 + r22 - r00 - r11)
    return ((r10 - r01) / s, (r02 + r20) / s, (r12 + r21) / s, 0.25 * s)
