"""The binding of ``kinteach.native``'s ``TTCCore``: TTC's steps 3-5 in one C call.

``TTCCore`` computes the tasks, the stacks, the blend, the speed limit, the brake and the joint
servo of ``kinteach.control.ttc_controller``'s docstring, reading the Jacobian and the poses
from views into the loop's Pinocchio Data. :func:`make_core` builds it for one controller, or
returns None where it does not apply; then the controller's Python step runs (the reference,
``tests/native/test_ttc_core.py``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from types import ModuleType
from typing import TYPE_CHECKING, Any

import numpy as np

from kinteach.control.prioritized import DEFAULT_DAMPING, DEFAULT_RANK_TOL
from kinteach.control.tasks import T_EE, T_IC
from kinteach.control.ttc_law import DIRECTION_MIN_N, LIMIT_BRAKE_S, NullspaceTask
from kinteach.control.ttc_options import T_EE_P, T_EE_R, T_NS, TTCOptions

if TYPE_CHECKING:  # position imports the references' interpolation: only for the annotations
    from kinteach.control.position import JointVelocityServo

TASK_CODES = {T_EE: 0, T_IC: 1, T_NS: 2, T_EE_P: 3, T_EE_R: 4}
"""The core's number for each task name (``_ttc_core.c``)."""


@dataclass(frozen=True, slots=True)
class CoreTask:
    """What ``TTCCore`` is built for: one controller's frames, stacks and gains.

    Attributes:
        fid: the EE frame's Pinocchio id.
        R0: (3, 3) the orientation ``T_ee`` holds.
        ns: the null-space task, or None.
        stacks: the definitions' task names as solved (``T_ee`` split where it leads).
        along: ``interaction == "along_force"`` (1-D ``T_ic``).
        e_max2: m^2, the squared clip of the position error (``MAX_TASK_SPEED / K_p``)^2.
        v_max: (nv,) rad/s joint speed limits, or None.
    """

    fid: int
    R0: np.ndarray
    ns: NullspaceTask | None
    stacks: tuple[tuple[str, ...], ...]
    along: bool
    e_max2: float
    v_max: np.ndarray | None


def core_applies(kernels: ModuleType | None, ctx: Any, servo: JointVelocityServo,
                 opts: TTCOptions) -> bool:  # fmt: skip
    """Whether ``TTCCore`` can run this controller: the kernels built, the measured-state
    feedback (the default), a Data whose Jacobian has one column per joint velocity (not
    justin19's mimic-extended one) and the servo's own C form."""
    if kernels is None or not hasattr(kernels, "TTCCore") or opts.feedback == "commanded":
        return False
    model, data, nv = ctx.model, ctx.data, int(ctx.model.nv)
    if tuple(data.J.shape) != (6, nv) or model.nq != nv:  # (q and qdot sized alike)
        return False
    return servo.uses_kernel and tuple(data.M.shape) == (nv, nv)


def _dof_mask(model: Any, joint: int) -> np.ndarray:
    """(nv,) 1 for the dofs that move ``joint``, 0 elsewhere."""
    m = np.zeros(model.nv)
    for s in model.supports[joint]:
        if s > 0:
            m[model.idx_vs[s] : model.idx_vs[s] + model.nvs[s]] = 1.0
    return m


def make_core(
    kernels: ModuleType | None,
    ctx: Any,
    servo: JointVelocityServo,
    opts: TTCOptions,
    task: CoreTask,
) -> Any:
    """A ``TTCCore`` on ``ctx.data`` with the servo's gains set, or None where it does not
    apply (:func:`core_applies`)."""
    if not core_applies(kernels, ctx, servo, opts):
        return None
    assert kernels is not None  # core_applies checked it
    model, data = ctx.model, ctx.data
    oMf, oMi = data.oMf, data.oMi
    ns = task.ns
    ns_views = None
    if ns is not None:
        ns_views = (oMf[ns.fid].translation, _dof_mask(model, model.frames[ns.fid].parentJoint),
                    ns.P_table, ns.V_table)  # fmt: skip
    joints: Sequence[Any] = (None,) + tuple(
        (oMi[j].translation, oMi[j].rotation, _dof_mask(model, j)) for j in range(1, model.njoints)
    )
    gains = (opts.position_gain, opts.orientation_gain, task.e_max2, opts.admittance,
             DEFAULT_DAMPING, DEFAULT_RANK_TOL, DIRECTION_MIN_N)  # fmt: skip
    core = kernels.TTCCore(
        data.J,
        (oMf[task.fid].translation, oMf[task.fid].rotation),
        task.R0,
        _dof_mask(model, model.frames[task.fid].parentJoint),
        ns_views,
        joints,
        tuple(tuple(TASK_CODES[n] for n in d) for d in task.stacks),
        task.along,
        gains,
        task.v_max,
    )
    core.servo(data.g, data.M, servo.Kp, servo.Kd, servo.q_min, servo.q_max, ctx.dt,
               opts.acceleration_feedforward, LIMIT_BRAKE_S)  # fmt: skip
    return core
