"""The controller registry of ``kinteach run --controller`` and the force observer of a run.

``CONTROLLERS`` maps each name to a factory ``(ctx: ControllerContext, refs: RunReferences,
options) -> Controller`` (the contract is ``kinteach.control.interface``). ``ttc`` and ``tube``
raise a clear InputError until their modules exist.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from kinteach.errors import InputError

CONTROLLER_NAMES = ("ttc", "tube", "impedance", "position")


@dataclass(frozen=True, slots=True)
class RunReferences:
    """What a run's controller is asked to track.

    Attributes:
        frame, fid: the primitive's frame and its Pinocchio frame id.
        reference: its ``CartesianReference`` (positions [m], world frame) on the 1 kHz grid.
        R0: (3, 3) the orientation to hold (the frame's orientation at q0).
        q0: (nq,) the start configuration [rad].
        nullspace: ``(frame, fid, reference)`` of the null-space primitive, or None.
    """

    frame: str
    fid: int
    reference: Any
    R0: np.ndarray
    q0: np.ndarray
    nullspace: tuple[str, int, Any] | None = None


Factory = Callable[[Any, RunReferences, Mapping[str, Any]], Any]


def _position(ctx: Any, refs: RunReferences, options: Mapping[str, Any]) -> Any:
    from kinteach.sim._standin import StandinPositionController

    return StandinPositionController(ctx, refs, **dict(options))


def _impedance(ctx: Any, refs: RunReferences, options: Mapping[str, Any]) -> Any:
    from kinteach.sim._standin import StandinImpedanceController

    return StandinImpedanceController(ctx, refs, **dict(options))


def _not_yet(name: str) -> Factory:
    def factory(ctx: Any, refs: RunReferences, options: Mapping[str, Any]) -> Any:
        raise InputError(
            f"controller {name!r} is not available yet; available: "
            + ", ".join(n for n in CONTROLLER_NAMES if n not in ("ttc", "tube"))
        )

    return factory


CONTROLLERS: dict[str, Factory] = {
    "position": _position,
    "impedance": _impedance,
    "ttc": _not_yet("ttc"),
    "tube": _not_yet("tube"),
}


def build_controller(
    name: str,
    robot: Any,
    model: Any,
    data: Any,
    driven: list,
    q0: np.ndarray,
    dt: float,
    options: Mapping[str, Any],
) -> Any:
    """The controller ``name`` for this run (InputError for an unknown name or bad options)."""
    from kinteach.control.interface import ControllerContext

    if name not in CONTROLLERS:
        raise InputError(
            f"unknown controller {name!r}; choose one of {', '.join(CONTROLLER_NAMES)}"
        )
    main = driven[0]
    ns = None
    if len(driven) > 1:
        ns = (driven[1].name, driven[1].fid, driven[1].reference)
    refs = RunReferences(
        frame=main.name,
        fid=main.fid,
        reference=main.reference,
        R0=data.oMf[main.fid].rotation.copy(),
        q0=np.asarray(q0, dtype=float).copy(),
        nullspace=ns,
    )
    ctx = ControllerContext(model=model, data=data, robot=robot, dt=dt)
    try:
        return CONTROLLERS[name](ctx, refs, options)
    except TypeError as e:  # an unknown option keyword
        raise InputError(f"controller {name!r}: {e}") from None


class RunEstimator:
    """The run's external-force observer: a generalized-momentum observer of tau_ext."""

    def __init__(self, robot: Any, model: Any, dt: float) -> None:
        from kinteach.estimation.observer import MomentumObserver

        damping = np.asarray(getattr(robot, "damping", np.zeros(model.nv)), dtype=float)
        self.observer = MomentumObserver(model, dt, damping=damping if np.any(damping) else None)
        self.tau_ext = self.observer.tau_e

    def step(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray, data: Any) -> np.ndarray:
        """One observer step; returns tau_ext (nv,) [Nm]."""
        self.tau_ext = self.observer.step(q, qd, tau, data)
        return self.tau_ext

    def telemetry(self) -> dict:
        """For /wrench: the estimated external joint torque."""
        return {"tau_ext": np.array(self.tau_ext), "f": None, "contact_link": None}


def build_estimator(robot: Any, model: Any, data: Any, dt: float) -> RunEstimator:
    """The observer of a run."""
    return RunEstimator(robot, model, dt)
