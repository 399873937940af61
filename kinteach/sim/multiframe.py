"""References of a run from a multi-frame, joint-space or single-frame primitive.

A primitive over several frames ([Lee2011] V-A: reference positions ``p_ref,i`` and
orientations ``R_ref,i``) becomes the twice-differentiable joint reference ``q_d(t)`` the tube
controller needs ([Lee2011] V-A: "the desired trajectory ... is given by a twice differentiable
desired joint angle trajectory q_d(t)"), by weighted differential IK over all reference frames at
once (:func:`track_frames`) on the primitive's own time grid, then a C2 cubic spline
(``JointReference``) on the 1 kHz control grid. A joint-space primitive gives ``q_d`` directly.

Per frame it also carries the primitive's reference (for the log) and the tube radii over time,
[Lee2011] eq. 4 made scalar per frame::

    delta_t(t) = 3 sqrt(var_x + var_y + var_z) + eps_t      (m)
    delta_r(t) = 3 sqrt(var_rx + var_ry + var_rz) + eps_r   (rad)

i.e. three times the RMS norm of the frame's 3-D deviation (``E||e||^2 = trace Sigma``); for a
joint-space primitive the joint variances are carried to each frame by its Jacobian at ``q_d``
(``trace(J diag(var_q) J^T)``, linearized).

Smoothing: the generated mean of an HMM switches between its states' regression lines within a
few tens of ms when the demos' timing agrees (sharp temporal Gaussians), which is continuous but
would give ``qdd_d`` of 100 rad/s^2 and more; the joint path is low-passed by a zero-phase
Gaussian of std :data:`SMOOTH_S` (edges held) before the C2 spline. The tube deviations are
measured from ``FK(q_d)`` of this smoothed path.

IK weights: 1 per m of position error, :data:`ROT_WEIGHT` m per rad of orientation error;
frames the primitive does not describe but the robot should keep (``hold``) enter with
:data:`HOLD_WEIGHT` at their pose at the start configuration.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from kinteach.errors import InputError
from kinteach.primitive.frames import (
    home_orientations,
    is_joint_space,
    orientation_reference,
    rotations_from_vectors,
    split_frames,
)

ROT_WEIGHT = 0.3  # m/rad: 1 rad of orientation error weighs like 0.3 m of position error
HOLD_WEIGHT = 0.1  # relative weight of frames held at their start pose
IK_LAMBDA = 1e-3  # damping of the stacked least squares (m)
IK_POSTURE = 1e-4  # weight of the pull toward the rest posture (per rad^2)
IK_POSTURE_RATE = 0.5  # 1/s: how fast the redundancy relaxes toward the rest posture
START_ITERATIONS = 300  # Newton iterations for the start configuration
TRACK_ITERATIONS = 3  # Newton iterations per primitive sample
DEFAULT_EPS_T = 0.01  # eps of eq. 4 for positions, m (minimum allowance)
DEFAULT_EPS_R = 0.05  # eps of eq. 4 for orientations, rad
SMOOTH_S = 0.03  # s: std of the zero-phase Gaussian smoothing of the IK joint path (see below)


@dataclass(frozen=True, slots=True)
class Task:
    """One IK target: frame ``fid``; positions (T, 3) [m] and/or rotations (T, 3, 3)."""

    name: str
    fid: int
    positions: np.ndarray | None
    rotations: np.ndarray | None
    weight: float = 1.0


@dataclass(frozen=True, slots=True)
class FrameTrack:
    """A reference frame of the primitive on the 1 kHz grid.

    Attributes:
        name, fid: semantic frame name and Pinocchio frame id.
        positions: (K+1, 3) the primitive's reference position [m], or None.
        rotations: (K+1, 3, 3) the primitive's reference orientation, or None.
        radius_t: (K+1,) translation tube radius [m] (eq. 4, see the module docstring), or None.
        radius_r: (K+1,) rotation tube radius [rad], or None.
    """

    name: str
    fid: int
    positions: np.ndarray | None
    rotations: np.ndarray | None
    radius_t: np.ndarray | None
    radius_r: np.ndarray | None


@dataclass(frozen=True, slots=True)
class MultiFrameReferences:
    """What a run takes from the primitive: ``joint`` (``JointReference``, q_d on the 1 kHz
    grid), the primitive's frames ``tracks``, the start configuration ``q0`` (nq,) [rad], the
    generated duration [s] and ``kind`` (``frames``, ``joints`` or ``single``)."""

    joint: Any
    tracks: tuple[FrameTrack, ...]
    q0: np.ndarray
    duration_s: float
    kind: str

    def track(self, name: str) -> FrameTrack | None:
        for tr in self.tracks:
            if tr.name == name:
                return tr
        return None


def _task_rows(data: Any, model: Any, task: Task, k: int, pin: Any) -> tuple[list, list]:
    Js, es = [], []
    J = pin.getFrameJacobian(model, data, task.fid, pin.LOCAL_WORLD_ALIGNED)  # (6, nv)
    oMf = data.oMf[task.fid]
    w = task.weight
    if task.positions is not None:
        Js.append(w * J[:3])
        es.append(w * (task.positions[k] - oMf.translation))
    if task.rotations is not None:
        wr = w * ROT_WEIGHT
        Js.append(wr * J[3:])
        es.append(wr * pin.log3(task.rotations[k] @ oMf.rotation.T))
    return Js, es


def _samples(task: Task) -> int:
    """K+1, the number of samples of a task (its positions', else its rotations')."""
    a = task.positions if task.positions is not None else task.rotations
    if a is None:
        raise ValueError(f"task {task!r} has neither positions nor rotations")
    return len(a)


def track_frames(
    model: Any,
    tasks: Sequence[Task],
    q_init: np.ndarray,
    *,
    q_min: np.ndarray | None = None,
    q_max: np.ndarray | None = None,
    q_rest: np.ndarray | None = None,
    dt: float = 0.01,
    start_iterations: int = START_ITERATIONS,
    iterations: int = TRACK_ITERATIONS,
) -> tuple[np.ndarray, np.ndarray]:
    """Joint path (T, nq) [rad] and per-sample residual (T,) [m] following all ``tasks`` at once.

    Weighted least squares over the stacked tasks (``W`` the weights, world-frame errors ``e``
    as in :mod:`kinteach.control.ik`), each Newton step::

        (J^T W^2 J + (lambda^2 + mu) I) dq = J^T W^2 e + mu k dt (q_rest - q)

    ``mu`` = :data:`IK_POSTURE`, ``k`` = :data:`IK_POSTURE_RATE`. Sample 0 is solved from
    ``q_init`` with ``start_iterations`` steps, later samples from the previous one with
    ``iterations``; joints clamped to the limits. The residual is the weighted error norm
    before the last step (an upper bound), in m (orientations weighted by ``ROT_WEIGHT``).
    """
    import pinocchio as pin

    data = model.createData()
    q_min = model.lowerPositionLimit if q_min is None else np.asarray(q_min, dtype=float)
    q_max = model.upperPositionLimit if q_max is None else np.asarray(q_max, dtype=float)
    q = np.clip(np.asarray(q_init, dtype=float).copy(), q_min, q_max)
    q_rest = q.copy() if q_rest is None else np.asarray(q_rest, dtype=float)
    T = next(_samples(t) for t in tasks)
    reg = (IK_LAMBDA**2 + IK_POSTURE) * np.eye(model.nv)
    Q = np.empty((T, model.nq))
    res = np.empty(T)
    for k in range(T):
        n_it = start_iterations if k == 0 else iterations
        for it in range(n_it):
            pin.computeJointJacobians(model, data, q)
            pin.updateFramePlacements(model, data)
            Js, es = [], []
            for task in tasks:
                a, b = _task_rows(data, model, task, k, pin)
                Js += a
                es += b
            J = np.concatenate(Js)  # (m, nv)
            e = np.concatenate(es)  # (m,)
            res[k] = float(np.linalg.norm(e))
            if k == 0 and res[k] < 1e-9:
                break
            post = IK_POSTURE * (q_rest - q) * (IK_POSTURE_RATE * dt if it == 0 and k else 0.0)
            dq = np.linalg.solve(J.T @ J + reg, J.T @ e + post)
            q = np.clip(q + dq, q_min, q_max)
        Q[k] = q
    return Q, res


def smooth_path(Q: np.ndarray, dt: float, sigma_s: float = SMOOTH_S) -> np.ndarray:
    """Zero-phase Gaussian low-pass (std ``sigma_s`` [s]) of a path (T, n) sampled every ``dt``."""
    from scipy.ndimage import gaussian_filter1d

    if sigma_s <= 0.0 or Q.shape[0] < 3:
        return Q
    return gaussian_filter1d(Q, sigma_s / dt, axis=0, mode="nearest")


def _radius(var: np.ndarray, eps: float) -> np.ndarray:
    return 3.0 * np.sqrt(np.maximum(var.sum(axis=1), 0.0)) + eps


def _on_grid(t_src: np.ndarray, values: np.ndarray | None, grid: np.ndarray) -> np.ndarray | None:
    if values is None:
        return None
    if values.ndim == 1:
        return np.interp(grid, t_src, values)
    flat = values.reshape(values.shape[0], -1)
    out = np.column_stack([np.interp(grid, t_src, flat[:, j]) for j in range(flat.shape[1])])
    return out.reshape((grid.shape[0],) + values.shape[1:])


def _rotations_on_grid(t_src: np.ndarray, Rs: np.ndarray, grid: np.ndarray) -> np.ndarray:
    from scipy.spatial.transform import Rotation, Slerp

    return Slerp(t_src, Rotation.from_matrix(Rs))(np.clip(grid, t_src[0], t_src[-1])).as_matrix()


def multiframe_references(
    robot: Any,
    model: Any,
    prim: Any,
    dt: float,
    *,
    hold: Mapping[str, str] | None = None,
    eps_t: float = DEFAULT_EPS_T,
    eps_r: float = DEFAULT_EPS_R,
) -> MultiFrameReferences:
    """References of a multi-frame, joint-space or single-frame position primitive.

    Args:
        robot, model: the ``Robot`` and its Pinocchio model.
        prim: the ``Primitive``.
        dt: control period [s] of the tables.
        hold: frames the primitive does not describe that the IK keeps at their start pose
            ``{frame: "pose" | "position" | "orientation"}`` (ignored for joint-space primitives).
        eps_t, eps_r: eq. 4's minimum allowance for translation [m] and rotation [rad].

    The start configuration: IK of the primitive's first sample from ``robot.home``.
    InputError for frames the robot lacks or a start/path the IK cannot reach.
    """
    import pinocchio as pin

    from kinteach.control.reference import JointReference
    from kinteach.hmm import generate

    traj = generate(prim.model)  # on the primitive's own grid (model dt)
    t_src = np.asarray(traj.t, dtype=float) - float(traj.t[0])  # (T,)
    mean = np.asarray(traj.mean, dtype=float)  # (T, D)
    var = np.asarray(traj.var, dtype=float)  # (T, D)
    duration = float(t_src[-1])
    home = np.asarray(robot.home, dtype=float)
    joint_names = list(robot.joint_names)
    data = model.createData()

    if is_joint_space(prim, joint_names):
        idx = [joint_names.index(d) for d in prim.dims]
        Qs = np.tile(home, (t_src.shape[0], 1))  # (T, nq): joints not in the primitive at home
        Qs[:, idx] = mean
        q_var = np.zeros_like(Qs)
        q_var[:, idx] = var
        joint = JointReference(t_src, smooth_path(Qs, prim.model.dt), dt=dt)
        grid = joint.grid()
        tracks = []
        for name, kind in (hold or {}).items():
            fid = int(robot.frame_id(model, name))
            rt, rr = np.empty(t_src.shape[0]), np.empty(t_src.shape[0])
            for k in range(t_src.shape[0]):
                J = pin.computeFrameJacobian(model, data, Qs[k], fid, pin.LOCAL_WORLD_ALIGNED)
                rt[k] = float(np.sum(J[:3] ** 2 * q_var[k]))  # trace(J diag(var) J^T)
                rr[k] = float(np.sum(J[3:] ** 2 * q_var[k]))
            tracks.append(
                FrameTrack(
                    name,
                    fid,
                    None,
                    None,
                    _on_grid(t_src, 3.0 * np.sqrt(rt) + eps_t, grid)
                    if kind != "orientation"
                    else None,
                    _on_grid(t_src, 3.0 * np.sqrt(rr) + eps_r, grid)
                    if kind != "position"
                    else None,
                )
            )
        return MultiFrameReferences(joint, tuple(tracks), Qs[0].copy(), duration, "joints")

    parts = split_frames(prim)
    if not parts:
        raise InputError(
            f"primitive dims {list(prim.dims)[:6]} name neither robot frames (<frame>.x, "
            f"<frame>.rx ...) nor joints of {robot.name} ({', '.join(joint_names[:3])}, ...)"
        )
    fids = {}
    for name in list(parts) + [f for f in (hold or {}) if f not in parts]:
        try:
            fids[name] = int(robot.frame_id(model, name))
        except (KeyError, ValueError, InputError) as e:
            raise InputError(
                f"robot {robot.name!r} has no frame {name!r}; its frames: "
                f"{', '.join(sorted(robot.frames))}"
            ) from e
    R_home = home_orientations(robot, list(fids))
    tasks, src = [], {}
    for name, (pi, ri) in parts.items():
        P = mean[:, list(pi)] if pi is not None else None
        R = None
        if ri is not None:
            R0 = orientation_reference(prim, name, R_home[name])
            R = rotations_from_vectors(mean[:, list(ri)], R0)  # (T, 3, 3)
        tasks.append(Task(name, fids[name], P, R))
        src[name] = (
            P,
            R,
            _radius(var[:, list(pi)], eps_t) if pi is not None else None,
            _radius(var[:, list(ri)], eps_r) if ri is not None else None,
        )
    # held frames: their pose at the start configuration of the described frames
    q_start, _ = track_frames(
        model,
        tasks,
        home,
        q_min=robot.q_min,
        q_max=robot.q_max,
        dt=prim.model.dt,
        start_iterations=START_ITERATIONS,
    )
    q_start = q_start[0]
    pin.framesForwardKinematics(model, data, q_start)
    T = t_src.shape[0]
    for name, kind in (hold or {}).items():
        pi, ri = parts.get(name, (None, None))  # hold only what the primitive leaves free
        M = data.oMf[fids[name]]
        P = np.tile(M.translation, (T, 1)) if kind != "orientation" and pi is None else None
        R = np.tile(M.rotation, (T, 1, 1)) if kind != "position" and ri is None else None
        if P is not None or R is not None:
            tasks.append(Task(name, fids[name], P, R, HOLD_WEIGHT))
    Q, res = track_frames(
        model,
        tasks,
        q_start,
        q_min=robot.q_min,
        q_max=robot.q_max,
        q_rest=q_start,
        dt=prim.model.dt,
    )
    worst = int(np.argmax(res))
    described = sum(
        (3 if p is not None else 0) + (3 if r is not None else 0) for p, r in parts.values()
    )
    if described <= 6 and res[worst] > 0.01:  # a reachable single pose must be met
        raise InputError(
            f"the primitive's reference is not reachable by {robot.name} at t = "
            f"{t_src[worst]:.2f} s (IK residual {1e3 * res[worst]:.1f} mm)"
        )
    Q = smooth_path(Q, prim.model.dt)
    joint = JointReference(t_src, Q, dt=dt)
    grid = joint.grid()
    tracks = []
    for name, (P, R, rt, rr) in src.items():
        tracks.append(
            FrameTrack(
                name,
                fids[name],
                _on_grid(t_src, P, grid),
                None if R is None else _rotations_on_grid(t_src, R, grid),
                _on_grid(t_src, rt, grid),
                _on_grid(t_src, rr, grid),
            )
        )
    kind = "single" if len(parts) == 1 and all(r is None for _p, r in parts.values()) else "frames"
    return MultiFrameReferences(joint, tuple(tracks), Q[0].copy(), duration, kind)


def ik_residual_summary(refs: MultiFrameReferences, model: Any) -> dict[str, float]:
    """Largest distance [m] / angle [rad] between FK(q_d) and each track's reference."""
    import pinocchio as pin

    data = model.createData()
    Qt = refs.joint.table[0]
    out: dict[str, float] = {}
    step = max(1, Qt.shape[0] // 200)
    for k in range(0, Qt.shape[0], step):
        pin.framesForwardKinematics(model, data, Qt[k])
        for tr in refs.tracks:
            M = data.oMf[tr.fid]
            if tr.positions is not None:
                e = float(np.linalg.norm(M.translation - tr.positions[k]))
                out[f"{tr.name}.position_m"] = max(out.get(f"{tr.name}.position_m", 0.0), e)
            if tr.rotations is not None:
                c = 0.5 * (float(np.trace(M.rotation @ tr.rotations[k].T)) - 1.0)
                e = math.acos(max(-1.0, min(1.0, c)))
                out[f"{tr.name}.rotation_rad"] = max(out.get(f"{tr.name}.rotation_rad", 0.0), e)
    return out


@dataclass(frozen=True, slots=True)
class FrameView:
    """The primitive as seen by the loop for its primary frame (dims ``<frame>.x/y/z``), with
    the lineage fields the run's metadata records."""

    dims: tuple[str, ...]
    name: str
    revision: int
    content_sha256: str | None
    time_axis: str = "raw"  # the primitive's (``Primitive.time_axis``)


def prepare_multiframe(
    robot: Any, model: Any, prim: Any, dt: float, controller: str
) -> tuple[MultiFrameReferences, Any]:
    """``(references, DrivenFrame of the primary frame)`` for ``kinteach.sim.setup.prepare``.

    The primary frame is ``prim.frame`` when the primitive gives its position, else the first
    frame with a position; a joint-space primitive's is the robot's ``ee`` frame (reference:
    FK of q_d). Held frames (IK only): the tube controller's defaults for the robot.
    """
    import pinocchio as pin

    from kinteach.control.reference import CartesianReference
    from kinteach.sim.driven import DrivenFrame

    hold = dict(robot.tube.frames) if controller == "tube" else {}  # robot.toml [tube]
    refs = multiframe_references(robot, model, prim, dt, hold=hold)
    with_pos = [tr for tr in refs.tracks if tr.positions is not None]
    grid = refs.joint.grid()
    if with_pos:
        main = next((tr for tr in with_pos if tr.name == prim.frame), with_pos[0])
        name, fid, P = main.name, main.fid, main.positions
        assert P is not None  # main is one of with_pos
    else:
        name = "ee" if "ee" in robot.frames else next(iter(robot.frames))
        fid = int(robot.frame_id(model, name))
        data = model.createData()
        P = np.empty((grid.size, 3))
        for k, q in enumerate(refs.joint.table[0]):
            pin.framesForwardKinematics(model, data, q)
            P[k] = data.oMf[fid].translation
    step = max(1, int(round(0.01 / dt)))  # the spline through 100 Hz knots of the 1 kHz table
    idx = np.unique(np.r_[np.arange(0, grid.size, step), grid.size - 1])
    reference = CartesianReference(grid[idx], P[idx], dt=dt)
    view = FrameView(tuple(f"{name}.{a}" for a in ("x", "y", "z")), str(prim.name),
                     int(prim.revision), prim.content_sha256, prim.time_axis)  # fmt: skip
    driven = DrivenFrame(name, fid, view, reference, "ee", refs.duration_s)
    return refs, driven


def single_frame_references(
    ctx: Any, refs: Any, eps_t: float, eps_r: float
) -> MultiFrameReferences:
    """MultiFrameReferences for a plain ``x, y, z`` run: the frame's reference positions, the
    robot's tube frames (robot.toml ``[tube]``) held at their pose at ``q0``."""
    import pinocchio as pin

    from kinteach.control.reference import JointReference

    model, robot = ctx.model, ctx.robot
    q0 = np.asarray(refs.q0, dtype=float)
    grid = refs.reference.grid()
    step = max(1, int(round(0.01 / ctx.dt)))  # IK at 100 Hz, then the C2 spline
    idx = np.unique(np.r_[np.arange(0, grid.size, step), grid.size - 1])
    P = refs.reference.table[0][idx]  # (T, 3)
    data = model.createData()
    pin.framesForwardKinematics(model, data, q0)
    tasks = [Task(refs.frame, refs.fid, P, np.tile(refs.R0, (idx.size, 1, 1)))]
    for f, kind in ({} if robot is None else robot.tube.frames).items():  # robot.toml [tube]
        if f == refs.frame or robot is None:
            continue
        fid = int(robot.frame_id(model, f))
        M = data.oMf[fid]
        tasks.append(Task(f, fid, np.tile(M.translation, (idx.size, 1)) if kind != "orientation"
                          else None, np.tile(M.rotation, (idx.size, 1, 1)) if kind != "position"
                          else None, HOLD_WEIGHT))  # fmt: skip
    q_min = None if robot is None else robot.q_min
    q_max = None if robot is None else robot.q_max
    Q, _res = track_frames(
        model, tasks, q0, q_min=q_min, q_max=q_max, q_rest=q0, dt=ctx.dt * step, start_iterations=50
    )
    joint = JointReference(grid[idx], Q, dt=ctx.dt)
    tr = FrameTrack(
        refs.frame, refs.fid, refs.reference.table[0], None, np.full(grid.size, eps_t), None
    )
    return MultiFrameReferences(joint, (tr,), Q[0].copy(), float(grid[-1]), "single")
