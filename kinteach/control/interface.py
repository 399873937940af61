"""The controller contract between the closed loop (``kinteach.sim.loop``) and the controllers.

Contract, per control step at sim time ``t`` (seconds from the run's start):

1. Before calling any controller or observer, the loop has called
   ``pin.computeAllTerms(model, data, q, qd)`` and ``pin.updateFramePlacements(model, data)``
   with the current state, so ``data.M`` (only the upper triangle is guaranteed: symmetrize with
   :func:`full_mass_matrix`), ``data.nle`` (``C(q, qd) qd + g(q)``), ``data.g``, ``data.J``
   (joint Jacobians) and ``data.oMf`` (frame placements) are fresh. Components may call
   ``pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)`` and
   ``pin.getJointJacobian`` (cheap reads of ``data.J``) but must not change ``data``'s state.
2. ``tau = controller.step(t, q, qd)`` returns the commanded joint torque (nv,) in Nm (Pinocchio
   joint order). The loop clamps it to ``robot.tau_max`` and hands the *applied* (clamped) torque
   to the force observer (``ForceEstimator.step(q, qd, tau_applied, data)``), then steps MuJoCo
   with it.
3. ``controller.telemetry()`` (called after ``step``) returns the reference poses, errors and any
   other values the run log wants for this step. It must not recompute anything expensive.
4. ``controller.reset(t0, q0, qd0)`` is called once before the first step (and again to restart).

Cost budget: the 1 kHz loop must run >= 20x real time for 7 DoF (50 us a step in all; the bare
MuJoCo + Pinocchio step takes ~10 us, see ``benchmarks/sim_loop.py``), so a controller's
``step`` should take well under 20 us. In Python each small numpy call costs 0.5-1.5 us and a
Pinocchio read 0.3-3 us, so the laws run as C kernels where they were built
(``kinteach.native``; the numpy forms stay as fallback and reference). Measured with them:
impedance ~3 us, the tube controller on justin19 ~20-30 us, TTC 4-8 us under a push (its
tasks, stacks, blend and servo in one call: ``TTCCore``) and ~10 us while the weights move
between definitions (two or three stacks solved).
Controllers precompute their references on the loop's time grid at construction or reset.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, NamedTuple, Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class Controller(Protocol):
    """A joint-torque controller driven by the closed loop (see the module docstring)."""

    name: str

    def reset(self, t0: float, q0: np.ndarray, qd0: np.ndarray) -> None:
        """Start (or restart) at sim time ``t0`` [s] in state ``q0`` [rad], ``qd0`` [rad/s]."""
        ...

    def step(self, t: float, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Commanded joint torque (nv,) [Nm] at sim time ``t`` [s] in state ``q``, ``qd``."""
        ...

    def telemetry(self) -> Mapping[str, Any]:
        """Values of the last step for the log (reference poses, errors, ...)."""
        ...


@dataclass(frozen=True, slots=True)
class ControllerContext:
    """What a controller gets at construction.

    ``model``/``data``: the Pinocchio model and the data the loop keeps fresh (see the module
    docstring); ``robot``: the ``kinteach.robot.Robot`` (limits, gains, frames; may be ``None``
    in unit tests, then controllers use their documented defaults); ``dt``: the control period [s];
    ``estimator``: the run's force estimator (``kinteach.sim.controllers.RunEstimator``; its
    ``last`` is the latest ``ForceEstimate``), or None outside a run.
    """

    model: Any
    data: Any
    robot: Any
    dt: float
    estimator: Any = None

    def __post_init__(self) -> None:
        if not (np.isfinite(self.dt) and self.dt > 0.0):
            raise ValueError(f"ControllerContext.dt must be a positive period, got {self.dt}")


class DataViews(NamedTuple):
    """numpy views of a Pinocchio Data's dynamics terms: ``M`` (nv, nv) (upper triangle valid),
    ``nle`` (nv,) and ``g`` (nv,).

    Each read of ``data.M`` (or ``nle``, ``g``) through the bindings builds a new numpy array
    around the Data's memory. That memory is sized once, when the Data is made, and Pinocchio's
    algorithms fill it in place, so views taken once hold every step's fresh values: a per-step
    law reads them instead (``data_views``)."""

    data: Any  # the pinocchio.Data they view
    M: np.ndarray
    nle: np.ndarray
    g: np.ndarray


def data_views(data: Any, last: DataViews | None = None) -> DataViews:
    """``last`` if it views ``data``, else new ``DataViews`` of ``data``."""
    if last is not None and last.data is data:
        return last
    return DataViews(data, data.M, data.nle, data.g)


class MassMatrixView:
    """Full symmetric mass matrix from ``data.M`` whose upper triangle is valid (~0.6 us).

    ``pin.crba`` fills only the upper triangle on some Pinocchio versions; this copies the upper
    triangle onto the lower one with precomputed flat indices (``np.triu`` costs ~12 us).
    """

    __slots__ = ("_lower", "_upper")

    def __init__(self, nv: int) -> None:
        il = np.tril_indices(nv, -1)
        self._lower = np.ravel_multi_index(il, (nv, nv))  # flat indices below the diagonal
        self._upper = np.ravel_multi_index((il[1], il[0]), (nv, nv))  # their mirror images

    def __call__(self, M_upper: np.ndarray) -> np.ndarray:
        M = M_upper.copy()  # (nv, nv)
        flat = M.ravel()  # a view of the contiguous copy
        flat[self._lower] = flat[self._upper]
        return M


def full_mass_matrix(M_upper: np.ndarray) -> np.ndarray:
    """Symmetric mass matrix from one whose upper triangle is valid (convenience, not per-step)."""
    return MassMatrixView(M_upper.shape[0])(M_upper)


SERVO_OMEGA_DT = 0.3
"""Largest ``omega_n dt`` of a default joint servo (omega_n = sqrt(Kp / M_ii)): an explicit 1 kHz
PD loop goes unstable near omega_n dt = 2 (less with damping); a light wrist of a real URDF
(0.2 g m^2 on a UR3's last joint) would need it capped, at 0.3 it keeps a factor 6."""


def default_joint_gains(
    robot: Any, M: np.ndarray | None = None, dt: float = 1e-3
) -> tuple[np.ndarray, np.ndarray]:
    """Stiff joint PD gains ``(Kp [Nm/rad], Kd [Nm s/rad])``, each (nv,).

    From the robot's ``gains["joint_kp"]``/``["joint_kd"]`` (robot.toml ``[gains]``; ``"kp"``/
    ``"kd"`` are accepted too) when it has them. Otherwise ``Kp = 2500 * tau_max / max(tau_max)``
    (2500 where a joint's effort limit is unknown)
    (2500 Nm/rad on the big joints, ~540 Nm/rad on a 38 Nm wrist joint; 2500 for all joints
    without a robot) and ``Kd = 2 * 0.7 * sqrt(Kp * M_ii)`` (damping ratio 0.7 on each joint's
    own inertia ``M_ii`` [kg m^2] at the configuration given; 0.5 kg m^2 without ``M``), with
    Kp capped at ``(SERVO_OMEGA_DT / dt)^2 M_ii`` so the loop at period ``dt`` [s] stays stable.
    """
    gains = getattr(robot, "gains", None) or {}
    for kp_key, kd_key in (("joint_kp", "joint_kd"), ("kp", "kd")):
        if kp_key in gains and kd_key in gains:
            Kp = np.asarray(gains[kp_key], dtype=float).reshape(-1).copy()  # (nv,)
            Kd = np.asarray(gains[kd_key], dtype=float).reshape(-1).copy()  # (nv,)
            return Kp, Kd
    tau_max = getattr(robot, "tau_max", None)
    if tau_max is not None:
        tau_max = np.asarray(tau_max, dtype=float)
        known = np.isfinite(tau_max) & (tau_max > 0)  # a URDF may leave efforts out (inf)
        ref = float(np.max(tau_max[known])) if known.any() else 1.0
        Kp = 2500.0 * np.where(known, tau_max / ref, 1.0)  # (nv,)
    elif M is not None:
        Kp = np.full(M.shape[0], 2500.0)
    else:
        raise ValueError("default_joint_gains needs a robot with gains or tau_max, or M")
    M_ii = np.full(Kp.shape, 0.5) if M is None else np.diag(M).astype(float)  # (nv,)
    Kp = np.minimum(Kp, (SERVO_OMEGA_DT / dt) ** 2 * M_ii)
    Kd = 2.0 * 0.7 * np.sqrt(Kp * M_ii)
    return Kp, Kd
