"""The tube frames' deviations and wrenches of one step ([Lee2011] eqs. 8-10), in one of two forms.

Per tube frame ``i`` (rows ``6 i .. 6 i + 6`` of the stacked arrays): the world-aligned
Jacobian ``J_i`` (6, nv), the deviation from the desired pose ``p_d,i, R_d,i = FK_i(q_d)``
(distance ``e_t = ||p - p_d||`` and the angle-axis ``theta, a`` of ``E = R R_d^T``), the radii
``delta(t)`` in force and the wrench ``w_i = [f(e_t) / e_t (p - p_d); f(theta) a]`` (eq. 10:
``s = J^T w``; a component the frame lacks keeps ``w = 0``).

Two forms compute the same numbers: :class:`NumpyFrameErrors` (plain float math with
:func:`~kinteach.control.stiffness.tube_force` and
:func:`~kinteach.control.orientation.error_angle_axis`, the test oracle) and
:class:`NativeFrameErrors` (``tube_errors`` of ``kinteach.native``, all frames in one call).
:func:`bind_frame_errors` picks one when a controller is built: the kernel when it is there and
the frames' placements are views of ``data.oMf``, else numpy (``kinteach.native.numpy_only()``
chooses numpy).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple, Protocol

import numpy as np

from kinteach.control.orientation import error_angle_axis
from kinteach.control.stiffness import Gains, rotation_hessian, translation_hessian, tube_force
from kinteach.control.tube_options import TubeFrameSpec


class FrameDeviation(NamedTuple):
    """One tube frame's deviation at a step (the row layout of the kernel's state array).

    Attributes: ``e_t`` [m] and the radius ``d_t`` [m] in force, ``dx, dy, dz = p - p_d`` [m],
    the angle ``theta`` [rad], unit axis ``ax, ay, az`` (world) and radius ``d_r`` [rad]. The
    fields of a component the frame lacks are 0.
    """

    e_t: float
    d_t: float
    dx: float
    dy: float
    dz: float
    theta: float
    ax: float
    ay: float
    az: float
    d_r: float


NO_DEVIATION = FrameDeviation(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True, slots=True)
class TubeFrame:
    """A tube frame on the control grid (tables indexed by the step ``k``, ``K + 1`` rows).

    Attributes:
        name, fid: frame name and Pinocchio frame id.
        row: first row of the frame in the stacked ``J`` (6m, nv) and ``w`` (6m,).
        gains_t, gains_r: ``(k0, kl, Fmax)`` per component (None: no potential there).
        P_d: (K+1, 3) desired positions [m]; R_d: (K+1, 3, 3) desired rotations.
        radius_t, radius_r: (K+1,) radii [m], [rad] (None with the gains).
        t_view, R_view: views of ``data.oMf[fid]``'s translation and rotation (None: bindings
            whose SE3 members are copies; the placement is then read per step).
    """

    name: str
    fid: int
    row: int
    gains_t: Gains | None
    gains_r: Gains | None
    P_d: np.ndarray
    R_d: np.ndarray
    radius_t: np.ndarray | None
    radius_r: np.ndarray | None
    t_view: np.ndarray | None = None
    R_view: np.ndarray | None = None


class ResolvedFrame(NamedTuple):
    """A tube frame as a run resolves it (``tube_controller.build``)."""

    spec: TubeFrameSpec  # name, gains, radius overrides
    fid: int  # Pinocchio frame id
    radius_t: np.ndarray | list[float] | None  # (K+1,) m: override, primitive or eps
    radius_r: np.ndarray | list[float] | None  # (K+1,) rad


def frames_on_grid(
    model: Any,
    data: Any,
    Pq: np.ndarray,
    frames: Sequence[ResolvedFrame],
) -> list[TubeFrame]:
    """The tube frames with their desired poses ``FK(q_d)`` on the grid (``Pq`` (K+1, nv)) and
    views of ``data.oMf`` (the loop's data; they follow its ``updateFramePlacements``, since
    Pinocchio's bindings return views of the SE3's members)."""
    import pinocchio as pin

    fk = model.createData()
    n = Pq.shape[0]
    P = [np.empty((n, 3)) for _ in frames]
    R = [np.empty((n, 3, 3)) for _ in frames]
    for k in range(n):
        pin.framesForwardKinematics(model, fk, Pq[k])
        for i, rf in enumerate(frames):
            P[i][k] = fk.oMf[rf.fid].translation
            R[i][k] = fk.oMf[rf.fid].rotation
    out = []
    oMf = data.oMf
    for i, (spec, fid, rt, rr) in enumerate(frames):
        X = oMf[fid]
        views = np.shares_memory(X.translation, oMf[fid].translation)
        out.append(
            TubeFrame(
                spec.name, fid, 6 * i, spec.translation, spec.rotation, P[i], R[i],
                None if rt is None else np.asarray(rt, float),
                None if rr is None else np.asarray(rr, float),
                X.translation if views else None, X.rotation if views else None,
            )
        )  # fmt: skip
    return out


class FrameErrors(Protocol):
    """One form of the step: ``errors(k)`` writes ``J`` and ``w``; ``deviations()`` gives the
    :class:`FrameDeviation` of every frame at the last ``errors`` call."""

    def errors(self, k: int) -> None: ...

    def deviations(self) -> list[FrameDeviation]: ...


class _Jacobians:
    """Stacks the frames' world-aligned Jacobians into ``J`` (6m, nv) (both forms)."""

    def __init__(self, frames: list[TubeFrame], model: Any, data: Any, J: np.ndarray) -> None:
        import pinocchio as pin

        self.frames, self.model, self.data, self.J = frames, model, data, J
        self._rows = [(fr.row, fr.fid) for fr in frames]
        self._getJ, self._LWA = pin.getFrameJacobian, pin.LOCAL_WORLD_ALIGNED

    def stack(self) -> None:
        model, data, J, getJ, LWA = self.model, self.data, self.J, self._getJ, self._LWA
        for r, fid in self._rows:
            J[r : r + 6] = getJ(model, data, fid, LWA)


class _HotFrame(NamedTuple):
    """What the numpy form reads per frame and step (lists: fast scalar indexing)."""

    row: int
    fid: int
    t_view: np.ndarray | None
    R_view: np.ndarray | None
    gains_t: Gains | None
    P_d: list[list[float]]
    radius_t: list[float] | None
    gains_r: Gains | None
    R_d9: np.ndarray
    radius_r: list[float] | None


class NumpyFrameErrors(_Jacobians):
    """The step's deviations and wrenches in plain float math (the reference form)."""

    def __init__(
        self, frames: list[TubeFrame], model: Any, data: Any, J: np.ndarray, w: np.ndarray
    ) -> None:
        super().__init__(frames, model, data, J)
        self.w = w
        self._wl = [0.0] * w.size  # stacked wrenches as floats, copied into w per step
        self._hot = [
            _HotFrame(
                fr.row, fr.fid, fr.t_view, fr.R_view, fr.gains_t, fr.P_d.tolist(),
                None if fr.radius_t is None else fr.radius_t.tolist(), fr.gains_r,
                fr.R_d.reshape(fr.R_d.shape[0], 9),
                None if fr.radius_r is None else fr.radius_r.tolist(),
            )
            for fr in frames
        ]  # fmt: skip
        self._dev_rows = [tuple(NO_DEVIATION)] * len(frames)  # FrameDeviation's fields per frame

    def errors(self, k: int) -> None:
        self.stack()
        data, w = self.data, self._wl
        rows = self._dev_rows
        for i, fr in enumerate(self._hot):
            r, tv, Rv = fr.row, fr.t_view, fr.R_view
            if tv is None or Rv is None:  # bindings without member views: read the placement
                X = data.oMf[fr.fid]
                tv, Rv = X.translation, X.rotation
            e = d_t = dx = dy = dz = th = d_r = 0.0
            a = (0.0, 0.0, 0.0)
            if fr.gains_t is not None:
                assert fr.radius_t is not None  # resolved with the gains (build)
                px, py, pz = tv.tolist()
                qx, qy, qz = fr.P_d[k]
                dx, dy, dz = px - qx, py - qy, pz - qz
                e = math.sqrt(dx * dx + dy * dy + dz * dz)
                d_t = fr.radius_t[k]
                _f, g = tube_force(e, *fr.gains_t, d_t)
                w[r], w[r + 1], w[r + 2] = g * dx, g * dy, g * dz
            if fr.gains_r is not None:
                assert fr.radius_r is not None  # resolved with the gains (build)
                th, a = error_angle_axis(Rv, fr.R_d9[k])
                d_r = fr.radius_r[k]
                f, _g = tube_force(th, *fr.gains_r, d_r)
                w[r + 3], w[r + 4], w[r + 5] = f * a[0], f * a[1], f * a[2]
            rows[i] = (e, d_t, dx, dy, dz, th, a[0], a[1], a[2], d_r)  # named when read
        self.w[:] = w

    def deviations(self) -> list[FrameDeviation]:
        return [FrameDeviation(*row) for row in self._dev_rows]


class KernelFrame(NamedTuple):
    """One frame as ``kinteach.native.tube_errors`` reads it (a tuple to the C code)."""

    p: np.ndarray  # (3,) view of data.oMf[fid].translation
    R: np.ndarray  # (3, 3) view of data.oMf[fid].rotation
    P_d: np.ndarray  # (K+1, 3)
    R_d9: np.ndarray  # (K+1, 9)
    radius_t: np.ndarray | None  # (K+1,)
    gains_t: Gains | None
    radius_r: np.ndarray | None
    gains_r: Gains | None


class NativeFrameErrors(_Jacobians):
    """The step's deviations and wrenches by the compiled ``tube_errors`` (the same formulas)."""

    def __init__(
        self,
        frames: list[TubeFrame],
        model: Any,
        data: Any,
        J: np.ndarray,
        w: np.ndarray,
        kernel: Any,
    ) -> None:
        super().__init__(frames, model, data, J)
        if not all(fr.t_view is not None and fr.R_view is not None for fr in frames):
            raise ValueError("the tube_errors kernel reads the placements through views")
        self.w, self._kernel = w, kernel
        self._state = np.zeros((len(frames), len(FrameDeviation._fields)))  # (m, 10)
        self._kframes = tuple(
            KernelFrame(
                fr.t_view, fr.R_view, np.ascontiguousarray(fr.P_d),  # type: ignore[arg-type]
                np.ascontiguousarray(fr.R_d.reshape(fr.R_d.shape[0], 9)),
                None if fr.radius_t is None else np.ascontiguousarray(fr.radius_t, float),
                _floats(fr.gains_t),
                None if fr.radius_r is None else np.ascontiguousarray(fr.radius_r, float),
                _floats(fr.gains_r),
            )
            for fr in frames
        )  # fmt: skip

    def errors(self, k: int) -> None:
        self.stack()
        self._kernel(self._kframes, k, self.w, self._state)

    def deviations(self) -> list[FrameDeviation]:
        return [FrameDeviation(*row) for row in self._state.tolist()]


def _floats(g: Gains | None) -> Gains | None:
    """``(k0, kl, Fmax)`` as Python floats (the kernel reads them as such), or None."""
    return None if g is None else (float(g[0]), float(g[1]), float(g[2]))


def bind_frame_errors(
    frames: list[TubeFrame], model: Any, data: Any, J: np.ndarray, w: np.ndarray
) -> FrameErrors:
    """The form a controller uses for its run: the compiled kernel when ``kinteach.native``
    has it (not inside ``numpy_only()``) and every frame has placement views, else numpy."""
    from kinteach import native

    kern = native.kernels()
    if kern is not None and all(fr.t_view is not None for fr in frames):
        return NativeFrameErrors(frames, model, data, J, w, kern.tube_errors)
    return NumpyFrameErrors(frames, model, data, J, w)


def hessian_entries(frames: list[TubeFrame], devs: list[FrameDeviation]) -> list[float]:
    """The entries of the block-diagonal Cartesian Hessian (6m, 6m) of the summed potentials at
    the deviations ``devs``, the 3x3 blocks the frames have in frame order, each row by row
    (radial ``f'``, tangential ``f/e``; ``stiffness.translation_hessian`` and
    ``rotation_hessian``), N/m and Nm/rad."""
    vals: list[float] = []
    for fr, dv in zip(frames, devs, strict=True):
        if fr.gains_t is not None:
            vals += translation_hessian(dv.e_t, (dv.dx, dv.dy, dv.dz), fr.gains_t, dv.d_t)
        if fr.gains_r is not None:
            vals += rotation_hessian(dv.theta, (dv.ax, dv.ay, dv.az), fr.gains_r, dv.d_r)
    return vals


def hessian_index(frames: list[TubeFrame]) -> np.ndarray:
    """Flat indices into the (6m, 6m) Hessian of :func:`hessian_entries`' values."""
    m6 = 6 * len(frames)
    blocks = [
        fr.row + o
        for fr in frames
        for o, has in ((0, fr.gains_t is not None), (3, fr.gains_r is not None))
        if has
    ]
    return np.array([(b + i) * m6 + b + j for b in blocks
                     for i in range(3) for j in range(3)], dtype=np.intp)  # fmt: skip
