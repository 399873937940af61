"""The controller registry of ``kinteach run --controller`` and the force observer of a run.

``CONTROLLERS`` maps each name to a factory ``(ctx: ControllerContext, refs: RunReferences,
options) -> Controller`` (the contract is ``kinteach.control.interface``). ``ttc`` and ``tube``
are plugins: ``build(ctx, refs, options)`` in ``kinteach.control.ttc_controller`` and
``kinteach.control.tube_controller``, imported when chosen (a clear InputError while a module
does not exist).

A controller that reads the external-force estimate sets the attribute ``needs_contact = True``:
the loop then resolves the contact link and force every step (not only at logged steps), and the
controller reads the last estimate as ``ctx.estimator.last`` (a ``ForceEstimate`` or None; it is
one step old, since the controller runs before the observer in each step).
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
        multiframe: ``kinteach.sim.multiframe.MultiFrameReferences`` (q_d and the frames of a
            multi-frame or joint-space primitive; tube runs), or None.
        orientation: how TTC and impedance hold ``R0`` (``ORIENTATIONS``): ``"lower"`` (the
            primitive gives the frame's position only: position first, ``R0`` a lower-priority
            task in its null space, so a 6-DoF arm reaches every position it can) or
            ``"pose"`` (the primitive carries the frame's orientation: one 6-D task).
    """

    frame: str
    fid: int
    reference: Any
    R0: np.ndarray
    q0: np.ndarray
    nullspace: tuple[str, int, Any] | None = None
    multiframe: Any = None
    orientation: str = "lower"


ORIENTATIONS = ("lower", "pose")
"""``RunReferences.orientation``; the controllers' ``orientation`` option adds ``"auto"`` (the
run's choice, the default)."""


def orientation_priority(main_frame: str, multiframe: Any) -> str:
    """``"pose"`` when the primitive carries ``main_frame``'s orientation (a multi-frame
    primitive with rotations for it), else ``"lower"`` (positions only, joint-space too)."""
    tracks = () if multiframe is None else getattr(multiframe, "tracks", ())
    for tr in tracks:
        if tr.name == main_frame and tr.rotations is not None:
            return "pose"
    return "lower"


Factory = Callable[[Any, RunReferences, Mapping[str, Any]], Any]


def _position(ctx: Any, refs: RunReferences, options: Mapping[str, Any]) -> Any:
    """Stiff joint PD + gravity on q_d(t): differential IK of the reference from q0."""
    from kinteach.control.position import JointPositionController

    return JointPositionController.from_cartesian(
        ctx, refs.frame, refs.fid, refs.reference, refs.q0, **dict(options)
    )


def _impedance(ctx: Any, refs: RunReferences, options: Mapping[str, Any]) -> Any:
    """Cartesian impedance (S = 200 I, d = 0.7), orientation held at R0 (below the position
    for a position-only primitive: ``refs.orientation``), posture at q0."""
    from kinteach.control.impedance import CartesianImpedanceController

    opts = {"R_ref": refs.R0, "q_rest": refs.q0, **dict(options)}
    if opts.get("orientation", "auto") == "auto":
        opts["orientation"] = refs.orientation
    return CartesianImpedanceController(ctx, refs.frame, refs.fid, refs.reference, **opts)


def _plugin(name: str, module: str) -> Factory:
    def factory(ctx: Any, refs: RunReferences, options: Mapping[str, Any]) -> Any:
        import importlib

        try:
            mod = importlib.import_module(module)
        except ModuleNotFoundError as e:
            if e.name != module:
                raise
            raise InputError(
                f"controller {name!r} is not available in this build; available: "
                + ", ".join(n for n in CONTROLLER_NAMES if n not in ("ttc", "tube"))
            ) from None
        return mod.build(ctx, refs, options)

    return factory


CONTROLLERS: dict[str, Factory] = {
    "position": _position,
    "impedance": _impedance,
    "ttc": _plugin("ttc", "kinteach.control.ttc_controller"),
    "tube": _plugin("tube", "kinteach.control.tube_controller"),
}


def tube_references(ctx: Any, refs: RunReferences, options: Mapping[str, Any]) -> RunReferences:
    """``refs`` with the tube controller's q_d for a single-frame primitive: the frame's path by
    multi-frame IK, the robot's other tube frames held (``single_frame_references``)."""
    from dataclasses import replace

    from kinteach.control.tube_controller import tube_epsilons
    from kinteach.sim.multiframe import single_frame_references

    eps_t, eps_r = tube_epsilons(options)
    return replace(refs, multiframe=single_frame_references(ctx, refs, eps_t, eps_r))


def build_controller(
    name: str,
    robot: Any,
    model: Any,
    data: Any,
    driven: list,
    q0: np.ndarray,
    dt: float,
    options: Mapping[str, Any],
    *,
    estimator: Any = None,
    multiframe: Any = None,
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
        multiframe=multiframe,
        orientation=orientation_priority(main.name, multiframe),
    )
    ctx = ControllerContext(model=model, data=data, robot=robot, dt=dt, estimator=estimator)
    try:
        if name == "tube" and multiframe is None:  # q_d by IK of the single frame's path
            refs = tube_references(ctx, refs, options)
        return CONTROLLERS[name](ctx, refs, options)
    except (TypeError, ValueError) as e:  # an unknown option keyword or a bad value
        raise InputError(f"controller {name!r}: {e}") from None


def chain_tips(robot: Any, model: Any) -> list[int]:
    """Frame ids of the robot's named frames that end a chain (no other named frame beyond)."""
    by_joint: dict[int, int] = {}
    for name in robot.frames:
        fid = int(robot.frame_id(model, name))
        j = int(model.frames[fid].parentJoint)
        if j > 0:
            # the most distal frame on a joint wins: keep the one named ``ee``-like first seen
            by_joint.setdefault(j, fid)
    joints = set(by_joint)
    tips = []
    for j, fid in sorted(by_joint.items()):
        beyond = any(j != k and j in model.supports[k].tolist() for k in joints)
        if not beyond:
            tips.append(fid)
    return tips


class RunEstimator:
    """The run's external-force estimate: momentum observer, contact link, contact force.

    Wraps ``kinteach.estimation.ForceEstimator`` on the chains toward the robot's named tip
    frames (``ee`` on the LWR; both hands and the head on Justin). The observer integrates every
    step (``step``); the contact link and force are resolved only on the steps that need them
    (``step(..., resolve=True)``: the logged ones, or every step for a controller that reads
    them). On the LWR a resolving step (observer included) costs 2.3-2.8 us with the C kernels
    (``ContactResolver``) and 7.7-23 us with the Python laws, which justin19 always runs (its
    Data's Jacobians are mimic-extended).
    """

    def __init__(self, robot: Any, model: Any, dt: float) -> None:
        from kinteach.estimation import ForceEstimator

        damping = np.asarray(getattr(robot, "damping", np.zeros(model.nv)), dtype=float)
        self.estimator = ForceEstimator(
            model,
            dt,
            chain_tips(robot, model),
            damping=damping if np.any(damping) else None,
        )
        self.last = None  # the last resolved ForceEstimate
        self.tau_e = np.zeros(model.nv)

    def step(
        self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray, data: Any, resolve: bool = False
    ) -> Any:
        """One observer step with the applied torque; with ``resolve`` also the contact link and
        force (a ``ForceEstimate``, else None)."""
        if resolve:
            self.last = self.estimator.step(q, qd, tau, data)
            self.tau_e = self.last.tau_e
            return self.last
        self.tau_e = self.estimator.observer.step(q, qd, tau, data)
        return None

    def telemetry(self) -> dict:
        """For /wrench: tau_ext (nv,) [Nm], f (3,) [N], contact_link (of the last resolve)."""
        e = self.last
        f = np.zeros(3) if e is None else e.f_e
        return {"tau_ext": self.tau_e, "f": f, "contact_link": None if e is None else e.link}


def build_estimator(robot: Any, model: Any, data: Any, dt: float) -> RunEstimator:
    """The force estimator of a run."""
    return RunEstimator(robot, model, dt)
