"""The closed loop's state: what a run fixes (frozen) and what each step hands on (mutable).

``Plant`` (the simulator and the model), ``Reference``/``KernelSums`` (the driven frames'
reference tables) and ``Teaching`` (the teacher's side) are built once per run by
``build_plant`` and ``build_teaching``; ``StepState`` is the one object the phases of
:mod:`kinteach.sim.loop` read and write each step.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from typing import Any, NamedTuple

import numpy as np

from kinteach.sim.forces import ForceApplier
from kinteach.sim.setup import RunSetup
from kinteach.sim.stats import TrackingError


def index_map(idx: np.ndarray) -> slice | np.ndarray:
    """A slice when ``idx`` is contiguous (a view read costs less than fancy indexing)."""
    idx = np.asarray(idx, dtype=int)
    if idx.size and np.array_equal(idx, np.arange(idx[0], idx[0] + idx.size)):
        return slice(int(idx[0]), int(idx[0] + idx.size))
    return idx


@dataclass(frozen=True, slots=True)
class Plant:
    """The simulator and the model of one run: MuJoCo's model and data, Pinocchio's, and the
    index maps between them (fixed for the run; the arrays they hold change every step)."""

    m: Any  # mujoco.MjModel
    d: Any  # mujoco.MjData
    pm: Any  # pinocchio.Model
    pd: Any  # pinocchio.Data (oMf: the frames' placements after sense)
    qpos: np.ndarray  # d.qpos, (nq_mj,)
    qvel: np.ndarray  # d.qvel
    ctrl: np.ndarray  # d.ctrl
    qi: slice | np.ndarray  # MuJoCo qpos indices of Pinocchio's q
    vi: slice | np.ndarray  # MuJoCo dof indices of Pinocchio's qd
    ai: slice | np.ndarray  # MuJoCo actuator indices of Pinocchio's tau
    nv: int  # Pinocchio's velocity dimension
    ctrl_view: np.ndarray | None  # d.ctrl[ai] as a view (ai a slice), for the kernels' clamp
    tau_max: np.ndarray  # (nv,) N m | N
    neg_tau_max: np.ndarray  # -tau_max
    # bound to the run's data once (a 1 kHz loop: no argument lookups per call)
    dynamics: Callable  # (q, qd): pin.computeAllTerms (or a mimic-joint robot's own) on pm, pd
    place_frames: Callable  # (): pin.updateFramePlacements on pm, pd
    frame_velocity: Callable  # pin.getFrameVelocity
    lwa: Any  # pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    mj_step1: Callable  # (): mujoco.mj_step1 on m, d (position and velocity stages)
    mj_step2: Callable  # (): mujoco.mj_step2 on m, d (acceleration and integration)
    bad_qacc: Any  # d.warning[mjWARN_BADQACC] (its .number counts MuJoCo's resets)


class Reference(NamedTuple):
    """A driven frame's per-step reference table, held after its end."""

    name: str
    fid: int  # Pinocchio frame id
    P: list[list[float]]  # (K+1, 3) m, rows as lists
    kend: int  # K, the last row
    add: Callable  # its TrackingError.add


class KernelSums(NamedTuple):
    """The same reference for the kernels' ``track_error``, with the sums it accumulates."""

    name: str
    P: np.ndarray  # (K+1, 3) m, C-contiguous
    p_view: np.ndarray  # the frame's translation in oMf (a view, current after sense)
    acc: np.ndarray  # (6,) n, sum of squares, max square, final position


@dataclass(frozen=True, slots=True)
class Teaching:
    """The teacher's side of the run (``forces`` None: no teacher)."""

    forces: Callable | None  # Teacher.forces(t, points) -> list of forces
    applier: ForceApplier
    force_frames: tuple[str, ...]  # the frames the script acts on
    guides: tuple[tuple[str, int], ...]  # (frame, fid) of the guiding hands' frames
    start_pos: dict[str, np.ndarray]  # frame -> position at t = 0 [m] (filled at reset)
    window_add: Callable  # the run's InteractionWindows.add


class StepState:
    """The mutable state of the current step, as the phases hand it on."""

    __slots__ = ("k", "t", "logging", "q", "qd", "tau", "ref_now", "norms", "last_forces")

    def __init__(self, nv: int) -> None:
        self.k = 0
        self.t = 0.0  # s
        self.logging = False  # a log-rate step
        self.q = self.qd = self.tau = np.zeros(nv)  # Pinocchio order; tau commanded, clamped
        self.ref_now: dict[str, list[float]] = {}  # frame -> reference position now [m]
        self.norms: dict[str, float] = {}  # frame -> |applied force| [N]
        self.last_forces: list = []  # the teacher's forces behind ``norms``


def build_plant(setup: RunSetup, kernels: Any | None) -> Plant:
    """The run's ``Plant``: a fresh ``MjData`` at rest at ``setup.q0`` (``mj_forward`` done)."""
    import mujoco
    import pinocchio as pin

    robot, mj, m = setup.robot, setup.mj, setup.mj.model
    d = mujoco.MjData(m)
    mj.set_state(d, setup.q0, np.zeros(setup.pin_model.nv))
    mujoco.mj_forward(m, d)
    ai = index_map(mj.actuator_index)
    compute_all_terms = pin.computeAllTerms
    if getattr(robot, "passive_joints", ()):  # mimic joints: Pinocchio's refuses them
        compute_all_terms = robot.dynamics().compute_all_terms
    tau_max = np.asarray(robot.tau_max, dtype=float)
    return Plant(
        m, d, setup.pin_model, setup.pin_data, d.qpos, d.qvel, d.ctrl,
        index_map(mj.qpos_index), index_map(mj.dof_index), ai, setup.pin_model.nv,
        d.ctrl[ai] if kernels is not None and isinstance(ai, slice) else None,
        tau_max, -tau_max, partial(compute_all_terms, setup.pin_model, setup.pin_data),
        partial(pin.updateFramePlacements, setup.pin_model, setup.pin_data),
        pin.getFrameVelocity, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED,
        partial(mujoco.mj_step1, m, d), partial(mujoco.mj_step2, m, d),
        d.warning[mujoco.mjtWarning.mjWARN_BADQACC],
    )  # fmt: skip


def build_references(
    setup: RunSetup, errors: dict[str, TrackingError]
) -> tuple[tuple[Reference, ...], tuple[KernelSums, ...]]:
    """Each driven frame's reference table, for the Python sums (into ``errors``) and for the
    kernels' (``KernelSums``)."""
    oMf = setup.pin_data.oMf
    tables = tuple(dfr.reference.table[0] for dfr in setup.driven)  # (K+1, 3) each
    refs = tuple(
        Reference(dfr.name, dfr.fid, P.tolist(), P.shape[0] - 1, errors[dfr.name].add)
        for dfr, P in zip(setup.driven, tables, strict=True)
    )
    sums = tuple(
        KernelSums(dfr.name, np.ascontiguousarray(P, dtype=float), oMf[dfr.fid].translation,
                   np.zeros(6))
        for dfr, P in zip(setup.driven, tables, strict=True)
    )  # fmt: skip
    return refs, sums


def build_teaching(setup: RunSetup, window_add: Callable) -> Teaching:
    """The run's ``Teaching``: the applier on the script's frames' bodies and sites."""
    script, mj = setup.teach_script, setup.mj
    frames = tuple(script.frames) if script is not None else ()
    link_of = {n: setup.robot.frames.get(n, n) for n in frames}
    guides = dict.fromkeys(g.frame for g in (script.guides if script is not None else ()))
    return Teaching(
        forces=setup.teacher.forces if setup.teacher is not None else None,
        applier=ForceApplier({n: int(mj.link_body[link_of[n]]) for n in frames},
                             {n: int(mj.link_site[link_of[n]]) for n in frames}),
        force_frames=frames,
        guides=tuple((n, setup.frame_ids[n]) for n in guides),
        start_pos={},
        window_add=window_add,
    )  # fmt: skip
