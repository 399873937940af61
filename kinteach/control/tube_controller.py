"""The motion refinement tube controller ([Lee2011] V, eqs. 5-10) for ``kinteach run``.

Control law ([Lee2011] eq. 7), with ``e = q - q_d``::

    tau = g(q) + M(q) qdd_d + C(q, qd) qd_d - D(q) (qd - qd_d) - s(q, q_d)

- ``q_d(t)``: the C2 joint reference from the primitive's frames by multi-frame IK
  (:mod:`kinteach.sim.multiframe`), or from a joint-space primitive directly.
- ``M(q) qdd_d + C(q, qd) qd_d`` without the matrices: Pinocchio's Coriolis matrix is the
  Christoffel one (measured: equal to ``Gamma_ijk = (dM_ij/dq_k + dM_ik/dq_j - dM_jk/dq_i) / 2``
  contracted with ``qd`` to finite-difference accuracy), so ``C(q, v) w = Gamma(v, w)`` is a
  *symmetric* bilinear form whose diagonal is ``h(v) = C(q, v) v = nle(q, v) - g(q)``;
  polarization gives, exactly, ``C(q, qd) qd_d = (h(qd + qd_d) - h(qd - qd_d)) / 4``. With
  ``rnea(q, v, a) = M(q) a + h(v) + g(q)`` (armature included) the two evaluations also carry
  the inertial term::

      M qdd_d + C(q, qd) qd_d = (rnea(q, qd + qd_d, 2 qdd_d) - rnea(q, qd - qd_d, -2 qdd_d)) / 4

  (gravity cancels). Two ``pin.rnea`` calls (~2.7 us each on justin19, correct with mimic
  joints) replace ``computeCoriolisMatrix`` (which hangs on Pinocchio 4.1 mimic models) and both
  matrix products; ``tests/control/test_tube_controller.py`` checks it against
  ``Robot.dynamics().coriolis`` and ``mass_matrix``. ``nle`` at ``qd_d`` alone is not the same
  (docs/design.md 4.6).
- ``M``, ``g``: the loop's ``data.M`` and ``data.g`` (``Robot.dynamics().compute_all_terms`` on
  a robot with mimic joints: Pinocchio's ``crba`` is wrong there).
- ``s = d/dq sum_i V_c,i = J^T w`` (eqs. 9-10) with one stacked Jacobian ``J`` (6m, nv) of the
  m tube frames (``pin.getFrameJacobian``, world-aligned ``[v; omega]`` rows) and the stacked
  frame wrenches ``w = [f(e_t) n; f(e_r) a]`` (the law of
  :func:`~kinteach.control.stiffness.tube_torque`, in plain float math), with
  ``V_c,i = V_s(e_t,i) + V_s(e_r,i)`` on the distance and the rotation angle
  between frame ``i`` and its desired pose ``p_d,i, R_d,i = FK_i(q_d)`` ([Lee2011] V-A), each with
  ``chi = (k0, kl, Fmax, delta(t))`` (eq. 8). ``delta(t)``: the primitive's tube (eq. 4, scalar
  per frame as in :mod:`kinteach.sim.multiframe`) for what it describes; ``eps`` (the minimum
  allowance) for tube-frame components it does not describe; or a per-frame override. The
  deviations of a step are computed once and reused by the statistics and the damping.
- ``D``: double diagonalization of ``M`` and ``K = J^T H J`` (Gauss-Newton ``ds/dq``, ``H`` the
  block-diagonal Cartesian Hessian) on the impedance-controlled joints, modal damping ratio
  ``zeta`` (0.7) with the modal-frequency floor ``omega_floor`` (5 rad/s), recomputed every
  ``damping_every`` steps (:data:`DAMPING_EVERY` = 20: 50 Hz; an update costs ~45 us on
  nv = 17, ~30 us of it the eigen-decomposition). ``M(q)`` and ``K`` change over tens of ms
  (the fastest closed-loop mode is ~100 rad/s, hand orientation), and a held ``D`` is still
  symmetric PSD, so the law stays passive between updates.
- Joints that move no tube frame (on justin19: the neck, [Lee2011] VI "a standard position
  controller for the neck") are under joint PD instead of ``-D e_dot - s``:
  ``Kp (q_d - q) + Kd (qd_d - qd)`` with the robot's joint gains (their Jacobian columns are
  zero, so ``s`` and ``K`` vanish there by construction).

Where the reference is at rest (every ``|qd_d|`` below :data:`STILL_QD`, every ``|qdd_d|``
below :data:`STILL_QDD`: holds, a primitive's end) ``C qd_d`` and ``M qdd_d`` are skipped
(they are below 1e-7 Nm there); with ``qd_d`` at rest and ``qdd_d`` not, ``M qdd_d`` is a
matrix product.

The feedback ``s + D (qd - qd_d) + Kp (q - q_d)`` is one product ``B^T x`` with
``B = [J; D_full; diag(Kp)]`` and ``x = [w; qd - qd_d; q - q_d]`` held in preallocated arrays
(the Jacobians are written into ``B``'s top rows); the frames' placements are read through
views of ``data.oMf``.

Cost on justin19 (6 tube frames, isolated, 2-core machine under load ~1): ~30 us per step
with a moving reference (was ~60), of which ~15 us the frame errors and Jacobians (Python
float math per frame), ~6 us ``M qdd_d + C qd_d``, ~2 us the damping amortized; see
``benchmarks/tube_loop.py`` for the whole loop.

Defaults ([Lee2011] Table II): torso orientation k0 = 800, kl = 1600 Nm/rad, Fmax = 3 Nm; elbow
and hand position 1500, 1500 N/m, 30 N; hand orientation 100, 100 Nm/rad, 3 Nm. Frames Table II
does not list (chest, ee, elbow of other robots): positions as the hands, orientations as the
hand's unless the name is ``chest`` (as the torso).

Statistics every :data:`STATS_EVERY` steps (10 ms): per frame the deviation from ``FK(q_d)`` and
the radius; ``summary()["tube"][frame]`` holds ``inside_share`` (share of samples with every
component within its radius), ``deviation_max_m``, ``radius_min_m``, ``deviation_max_rad``,
``radius_min_rad``, ``over_radius_max`` (largest deviation / radius) and per component shares.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from kinteach._toml import tomllib
from kinteach.control.damping import DEFAULT_OMEGA_FLOOR, DEFAULT_ZETA
from kinteach.control.damping import double_diagonalization_damping as _dd
from kinteach.control.interface import ControllerContext, MassMatrixView, default_joint_gains
from kinteach.control.orientation import angle_axis_floats
from kinteach.control.stiffness import (
    FrameError,
    TubeStiffness,
    _half_cot_ratio,
    _logcosh,
    _radial_tangential_flat,
    _sech2,
)
from kinteach.control.tube_frames import DEFAULT_FRAMES, POSITION_FRAMES
from kinteach.errors import InputError

STATS_EVERY = 10  # steps between two tube statistics samples (10 ms at 1 kHz)
DAMPING_EVERY = 20  # steps between two double diagonalizations (50 Hz; module docstring)
STILL_QD = 1e-9  # rad/s: below it on every joint, qd_d counts as 0 (|C qd_d| < 1e-7 Nm)
STILL_QDD = 1e-9  # rad/s^2: below it on every joint, qdd_d counts as 0 (|M qdd_d| < 1e-7 Nm)
NO_WALL_M = 1e6  # logged translation radius of a frame without a wall (delta = inf), m
INSIDE_SLACK = 1e-9  # relative: a deviation equal to the radius counts as inside

POS_GAINS = (1500.0, 1500.0, 30.0)  # Table II elbow/hand position: k0, kl [N/m], Fmax [N]
HAND_ROT_GAINS = (100.0, 100.0, 3.0)  # Table II hand orientation: [Nm/rad], [Nm]
TORSO_ROT_GAINS = (800.0, 1600.0, 3.0)  # Table II torso orientation: [Nm/rad], [Nm]

FRAME_KEYS = ("kind", "k0_t", "kl_t", "Fmax_t", "delta_t", "k0_r", "kl_r", "Fmax_r", "delta_r",
              "k0", "kl", "Fmax")  # fmt: skip
TOP_KEYS = ("frames", "tube", "config", "zeta", "omega_floor", "damping_every", "eps_t", "eps_r",
            "position_frames")  # fmt: skip


def default_gains(frame: str, component: str) -> tuple[float, float, float]:
    """Table II ``(k0, kl, Fmax)`` for a frame's ``"t"`` (translation) or ``"r"`` component."""
    if component == "t":
        return POS_GAINS
    return TORSO_ROT_GAINS if frame in ("torso", "chest") else HAND_ROT_GAINS


@dataclass(frozen=True, slots=True)
class TubeFrameSpec:
    """One tube frame's parameters: ``(k0, kl, Fmax)`` per component (None: no potential) and
    optional constant radii overriding the primitive's (``inf``: no wall, i.e. no tube)."""

    name: str
    translation: tuple[float, float, float] | None
    rotation: tuple[float, float, float] | None
    delta_t: float | None = None
    delta_r: float | None = None


def _kind_parts(kind: str) -> tuple[bool, bool]:
    if kind not in ("pose", "position", "orientation", "none"):
        raise InputError(f"tube frame kind {kind!r}: use pose, position, orientation or none")
    return kind in ("pose", "position"), kind in ("pose", "orientation")


def _float(value: Any, what: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{what} = {value!r} is not a number") from None
    if math.isnan(v) or v < 0.0:
        raise InputError(f"{what} = {value!r} must be >= 0")
    return v


def _number(v: Any) -> float | None:
    """``v`` as a float if it is an int or float (not a bool) that fits a float, else None."""
    if isinstance(v, bool) or not isinstance(v, int | float):
        return None
    try:
        return float(v)
    except OverflowError:  # an int beyond the float range
        return None


def _check(key: str, v: Any, *, positive: bool, allow_inf: bool, path: Any) -> None:
    x = _number(v)
    ok = x is not None and not math.isnan(x) and (x > 0.0 if positive else x >= 0.0)
    ok = ok and (allow_inf or math.isfinite(x))  # type: ignore[arg-type]
    if not ok:
        need = "a number > 0" if positive else "a number >= 0"
        raise InputError(
            f"tube option {key} = {v!r}: must be {need}"
            + (" (inf: no tube wall)" if allow_inf else ", finite"),
            path=path,
        )


def validate_options(options: Mapping[str, Any], path: Any = None) -> None:
    """Check tube-controller options (``--controller-config`` TOML and flags) before a run.

    Top level: ``zeta`` (> 0), ``omega_floor`` (>= 0, rad/s), ``damping_every`` (integer
    >= 1, steps), ``eps_t`` (>= 0, m), ``eps_r`` (>= 0, rad), ``position_frames`` (list of
    frame names), ``tube`` (``"FRAME=DELTA_T[,DELTA_R];..."`` or a table ``{FRAME = {delta_t,
    delta_r}}``), ``[frames.NAME]`` tables with the keys of :data:`FRAME_KEYS` (``kind``:
    pose | position | orientation | none; ``k0*, kl*, Fmax*`` > 0; ``delta_*`` >= 0 m or rad,
    ``inf`` = no wall). InputError naming the key (``frames.r_hand.k0_t``) and ``path``.
    Frame names are checked against the robot when the run is prepared.
    """
    for key, v in options.items():
        if key not in TOP_KEYS or key == "config":
            allowed = ", ".join(k for k in TOP_KEYS if k != "config")
            raise InputError(f"unknown tube option {key!r}; allowed: {allowed}", path=path)
        if key == "zeta":
            _check(key, v, positive=True, allow_inf=False, path=path)
        elif key in ("omega_floor", "eps_t", "eps_r"):
            _check(key, v, positive=False, allow_inf=False, path=path)
        elif key == "damping_every":
            if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= 10**6:
                raise InputError(f"tube option damping_every = {v!r}: must be an integer "
                                 "from 1 to 1000000 (steps)", path=path)  # fmt: skip
        elif key == "position_frames":
            if not isinstance(v, list | tuple) or not all(isinstance(f, str) for f in v):
                raise InputError(f"tube option position_frames = {v!r}: must be a list of "
                                 "frame names", path=path)  # fmt: skip
        elif key == "tube":
            if isinstance(v, str):
                try:
                    parse_radius_overrides(v)
                except InputError as e:
                    raise InputError(f"tube option tube: {e.args[0]}", path=path) from None
            elif isinstance(v, Mapping):
                for f, d in v.items():
                    if not isinstance(d, Mapping):
                        raise InputError(f"tube option tube.{f} must be a table {{delta_t, "
                                         "delta_r}}", path=path)  # fmt: skip
                    for k2, x in d.items():
                        if k2 not in ("delta_t", "delta_r"):
                            raise InputError(f"unknown tube option tube.{f}.{k2}; allowed: "
                                             "delta_t, delta_r", path=path)  # fmt: skip
                        _check(f"tube.{f}.{k2}", x, positive=False, allow_inf=True, path=path)
            else:
                raise InputError("tube option tube must be 'FRAME=DELTA_T[,DELTA_R];...' or a "
                                 "table", path=path)  # fmt: skip
        elif key == "frames":
            if not isinstance(v, Mapping):
                raise InputError("tube option frames must be a table of [frames.NAME] tables",
                                 path=path)  # fmt: skip
            for f, d in v.items():
                if not isinstance(d, Mapping):
                    raise InputError(f"tube option frames.{f} must be a table", path=path)
                for k2, x in d.items():
                    name = f"frames.{f}.{k2}"
                    if k2 not in FRAME_KEYS:
                        raise InputError(f"unknown tube option {name}; allowed: "
                                         + ", ".join(FRAME_KEYS), path=path)  # fmt: skip
                    if k2 == "kind":
                        if x not in ("pose", "position", "orientation", "none"):
                            msg = f"tube option {name} = {x!r}: use pose, position, orientation"
                            raise InputError(msg + " or none", path=path)
                    elif k2.startswith("delta"):
                        _check(name, x, positive=False, allow_inf=True, path=path)
                    else:
                        _check(name, x, positive=True, allow_inf=False, path=path)


def parse_radius_overrides(text: str) -> dict[str, dict[str, float]]:
    """``"r_hand=0.05,0.3;torso=,0.05;r_elbow=inf"`` -> {frame: {delta_t, delta_r}} (m, rad)."""
    out: dict[str, dict[str, float]] = {}
    for item in filter(None, (s.strip() for s in str(text).replace(" ", "").split(";"))):
        if "=" not in item:
            raise InputError(f"--tube entry {item!r}: expected FRAME=DELTA_T[,DELTA_R]")
        frame, vals = item.split("=", 1)
        parts = vals.split(",")
        if len(parts) > 2:
            raise InputError(f"--tube entry {item!r}: at most two radii (translation, rotation)")
        d: dict[str, float] = {}
        for key, v in zip(("delta_t", "delta_r"), parts, strict=False):
            if v != "":
                d[key] = _float(v, f"--tube {frame} {key}")
        out[frame] = d
    return out


def resolve_frames(
    robot_name: str, prim_frames: Mapping[str, tuple[bool, bool]], options: Mapping[str, Any]
) -> tuple[list[TubeFrameSpec], tuple[str, ...]]:
    """The tube frames and the position-controlled frames of a run.

    Tube frames: the robot's defaults (:data:`DEFAULT_FRAMES`; else the primitive's frames) plus
    the primitive's frames, minus the position-controlled ones (:data:`POSITION_FRAMES`, option
    ``position_frames``), then the per-frame options (``frames``/``config`` TOML ``[frames.X]``:
    ``kind``, ``k0_t, kl_t, Fmax_t, delta_t, k0_r, kl_r, Fmax_r, delta_r``, or ``k0, kl, Fmax``
    for a frame with one component; ``tube``: radius overrides, :func:`parse_radius_overrides`).
    """
    per_frame: dict[str, dict[str, Any]] = {}
    for f, d in dict(options.get("frames") or {}).items():
        per_frame.setdefault(f, {}).update(dict(d))
    tube = options.get("tube")
    if tube:
        for f, d in (parse_radius_overrides(tube) if isinstance(tube, str) else tube).items():
            per_frame.setdefault(f, {}).update(dict(d))
    pos_frames = tuple(options.get("position_frames", POSITION_FRAMES.get(robot_name, ())))
    kinds: dict[str, list[bool]] = {}
    for f, kind in DEFAULT_FRAMES.get(robot_name, {}).items():
        kinds[f] = list(_kind_parts(kind))
    for f, (has_t, has_r) in prim_frames.items():
        k = kinds.setdefault(f, [False, False])
        k[0] |= has_t
        k[1] |= has_r
    for f, d in per_frame.items():
        if "kind" in d:
            kinds[f] = list(_kind_parts(str(d["kind"])))
        elif f not in kinds:
            raise InputError(f"tube frame {f!r} is not a tube frame; give it a kind")
    specs = []
    for f, (has_t, has_r) in kinds.items():
        if f in pos_frames or not (has_t or has_r):
            continue
        d = per_frame.get(f, {})
        bad = [k for k in d if k not in FRAME_KEYS]
        if bad:
            raise InputError(
                f"tube frame {f!r}: unknown key {bad[0]!r}; allowed: " + ", ".join(FRAME_KEYS)
            )
        single = "t" if has_t and not has_r else ("r" if has_r and not has_t else None)
        comps = {}
        for c, has in (("t", has_t), ("r", has_r)):
            if not has:
                comps[c] = None
                continue
            vals = list(default_gains(f, c))
            for j, key in enumerate(("k0", "kl", "Fmax")):
                if f"{key}_{c}" in d:
                    vals[j] = _float(d[f"{key}_{c}"], f"tube frame {f} {key}_{c}")
                elif key in d and single == c:
                    vals[j] = _float(d[key], f"tube frame {f} {key}")
            comps[c] = tuple(vals)
        dt_ = d.get("delta_t")
        dr_ = d.get("delta_r")
        specs.append(
            TubeFrameSpec(
                f,
                comps["t"],  # type: ignore[arg-type]
                comps["r"],  # type: ignore[arg-type]
                None if dt_ is None else _float(dt_, f"tube frame {f} delta_t"),
                None if dr_ is None else _float(dr_, f"tube frame {f} delta_r"),
            )
        )
    return specs, pos_frames


def load_tube_config(path: str | Path) -> dict[str, Any]:
    """A tube-controller TOML: top-level ``zeta``, ``omega_floor``, ``damping_every``, ``eps_t``,
    ``eps_r``, ``position_frames`` and ``[frames.<name>]`` tables (see :func:`resolve_frames`)."""
    p = Path(path)
    from kinteach.limits import MAX_TOML_BYTES, check_size

    check_size(p, MAX_TOML_BYTES, "tube config")
    try:
        doc = tomllib.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError("no such tube config file", path=p) from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise InputError(f"not a valid TOML file: {e}", path=p) from None
    bad = [k for k in doc if k not in TOP_KEYS or k in ("config", "tube")]
    if bad:
        raise InputError(
            f"unknown key {bad[0]!r}; allowed: zeta, omega_floor, damping_every, "
            "eps_t, eps_r, position_frames, [frames.NAME]",
            path=p,
        )
    return doc


def _tube_force(x: float, k0: float, kl: float, F: float, delta: float) -> tuple[float, float]:
    """``(f(x), f(x) / x)`` of [Lee2011] eq. 8 for a norm ``x >= 0`` (plain float math, the
    same law as :meth:`TubeStiffness.force_scalar` / ``force_over_x_scalar``)."""
    u = k0 * x / F
    f = F * math.tanh(u)
    g = k0 * (1.0 - u * u / 3.0) if u < 1e-6 else f / x  # f / x -> k0 at 0
    if x >= delta and x > 0.0:
        wall = F * _logcosh(kl * (x - delta) / F)  # soft wall f_l
        f += wall
        g += wall / x
    return f, g


def _tube_slope(x: float, k0: float, kl: float, F: float, delta: float) -> float:
    """``f'(x)`` for ``x >= 0`` (radial stiffness, N/m or Nm/rad)."""
    k = k0 * _sech2(k0 * x / F)
    if x >= delta:
        k += kl * math.tanh(kl * (x - delta) / F)
    return k


class _Frame:
    """Per-frame state of the running controller (tables on the 1 kHz grid)."""

    __slots__ = ("a", "d_r", "d_t", "e_t", "fid", "gains_r", "gains_t", "max_r", "max_t",
                 "min_rad_r", "min_rad_t", "n", "n_in", "n_in_r", "n_in_t", "name", "dvec",
                 "over", "p_d", "R_d", "R_d9", "R_view", "radius_r", "radius_t", "row", "t_view",
                 "theta")  # fmt: skip

    def __init__(
        self,
        name: str,
        fid: int,
        row: int,
        gains_t: tuple[float, float, float] | None,
        gains_r: tuple[float, float, float] | None,
        p_d: list[list[float]],
        R_d: np.ndarray,
        radius_t: list[float] | None,
        radius_r: list[float] | None,
    ) -> None:
        self.name, self.fid, self.row = name, fid, row
        self.gains_t, self.gains_r = gains_t, gains_r  # (k0, kl, Fmax) or None
        self.p_d, self.R_d = p_d, R_d  # (K+1, 3) lists, (K+1, 3, 3) array
        self.R_d9 = R_d.reshape(R_d.shape[0], 9)  # (K+1, 9) view: one row's tolist() per step
        # views of data.oMf[fid] (TubeController.__init__), both or neither
        self.t_view: np.ndarray | None = None
        self.R_view: np.ndarray | None = None
        self.radius_t, self.radius_r = radius_t, radius_r  # (K+1,) lists or None
        self.d_t = self.d_r = 0.0  # radii in force at this step
        self.e_t = self.theta = 0.0  # deviations of this step: m, rad
        self.dvec = self.a = (0.0, 0.0, 0.0)  # p - p_d (m) and the rotation axis
        self.reset_stats()

    def reset_stats(self) -> None:
        self.n = self.n_in = self.n_in_t = self.n_in_r = 0
        self.max_t = self.max_r = self.over = 0.0
        self.min_rad_t = self.min_rad_r = math.inf


class TubeController:
    """[Lee2011] eq. 7 on justin19 (or any robot); see the module docstring.

    Args:
        ctx: the controller context (model, fresh data, robot, dt).
        joint_ref: ``JointReference`` q_d on the control grid.
        frames: ``(spec, fid, radius_t (K+1,) | None, radius_r (K+1,) | None)`` per tube frame;
            the radii already resolved (primitive, eps or override) in m / rad.
        position_joints: indices of the joints under joint PD (the neck); they must move no
            tube frame (their Jacobian columns are then zero, so ``s`` and ``K`` vanish there).
        zeta, omega_floor: damping ratio and modal-frequency floor [rad/s] of the damping.
        damping_every: steps between two recomputations of D.
        references: ``{frame: (p_ref (K+1, 3) | None, R_ref (K+1, 3, 3) | None)}`` for the log.
    """

    name = "tube"
    needs_contact = False

    def __init__(
        self,
        ctx: ControllerContext,
        joint_ref: Any,
        frames: list[tuple[TubeFrameSpec, int, np.ndarray | None, np.ndarray | None]],
        *,
        position_joints: tuple[int, ...] = (),
        zeta: float = DEFAULT_ZETA,
        omega_floor: float = DEFAULT_OMEGA_FLOOR,
        damping_every: int = DAMPING_EVERY,
        references: Mapping[str, tuple[Any, Any]] | None = None,
    ) -> None:
        import pinocchio as pin

        if not frames:
            raise InputError("the tube controller needs at least one tube frame")
        if not (isinstance(damping_every, int) and damping_every >= 1):
            raise InputError(f"damping_every must be an integer >= 1, got {damping_every!r}")
        for what, v in (("zeta", zeta), ("omega_floor", omega_floor)):
            if not (math.isfinite(v) and v >= 0.0) or (what == "zeta" and v == 0.0):
                raise InputError(f"tube controller {what} = {v!r} out of range")
        for spec, *_ in frames:  # k0, kl, Fmax > 0 (InputError naming the field)
            for gains in (spec.translation, spec.rotation):
                if gains is not None:
                    TubeStiffness(*gains, 0.0)
        model = ctx.model
        self.ctx = ctx
        self.ref = joint_ref
        self.Pq, self.Vq, self.Aq = joint_ref.table  # (K+1, nv) each
        self.K_end = self.Pq.shape[0] - 1
        self.zeta, self.omega_floor, self.damping_every = zeta, omega_floor, damping_every
        # reference samples at rest: M qdd_d and C qd_d are skipped there (module docstring)
        self._moving_v = (np.abs(self.Vq).max(axis=1) > STILL_QD).tolist()
        self._moving_a = (np.abs(self.Aq).max(axis=1) > STILL_QDD).tolist()
        nv = model.nv
        self.nv = nv
        self.pos_idx = np.array(sorted(position_joints), dtype=int)
        self.imp_idx = np.array([j for j in range(nv) if j not in set(position_joints)], dtype=int)
        self._sym = MassMatrixView(nv)
        self._cdata = model.createData()  # nle calls for C qd_d (not the loop's data)
        self._nle = pin.nonLinearEffects
        self._getJ = pin.getFrameJacobian
        self._LWA = pin.LOCAL_WORLD_ALIGNED
        Kp, Kd = (
            default_joint_gains(ctx.robot, np.eye(nv) * 0.5)
            if ctx.robot is not None
            else (np.full(nv, 100.0), np.full(nv, 5.0))
        )
        self.Kp, self.Kd = Kp[self.pos_idx], Kd[self.pos_idx]
        self._Kp_full = np.zeros(nv)  # joint PD stiffness on the position joints only
        self._Kp_full[self.pos_idx] = self.Kp
        # desired poses FK(q_d) of every tube frame on the grid
        data = model.createData()
        n = self.K_end + 1
        P = {spec.name: np.empty((n, 3)) for spec, *_ in frames}
        R = {spec.name: np.empty((n, 3, 3)) for spec, *_ in frames}
        for k in range(n):
            pin.framesForwardKinematics(model, data, self.Pq[k])
            for spec, fid, *_ in frames:
                P[spec.name][k] = data.oMf[fid].translation
                R[spec.name][k] = data.oMf[fid].rotation
        self.frames = [
            _Frame(spec.name, fid, 6 * i, spec.translation, spec.rotation,
                   P[spec.name].tolist(), R[spec.name],
                   None if rt is None else np.asarray(rt, float).tolist(),
                   None if rr is None else np.asarray(rr, float).tolist())
            for i, (spec, fid, rt, rr) in enumerate(frames)
        ]  # fmt: skip
        self.references = dict(references or {})
        # Frame placements read through views of data.oMf (they follow the loop's
        # updateFramePlacements; Pinocchio's bindings return views of the SE3's members).
        oMf = ctx.data.oMf
        for fr in self.frames:
            X = oMf[fr.fid]
            if np.shares_memory(X.translation, oMf[fr.fid].translation):
                fr.t_view, fr.R_view = X.translation, X.rotation
        self._hot = [(fr.row, fr.fid, fr.t_view, fr.R_view, fr.gains_t, fr.p_d, fr.radius_t,
                      fr.gains_r, fr.R_d9, fr.radius_r, fr) for fr in self.frames]  # fmt: skip
        # kinteach.native.tube_errors: the frames' wrenches in one call (needs the views);
        # state rows [e_t, d_t, dx, dy, dz, theta, ax, ay, az, d_r] go into the frames lazily
        from kinteach import native

        kern = native.kernels()
        self._tube_errors = None
        self._state = np.zeros((len(self.frames), 10))
        self._state_fresh = True  # the frames' attributes hold the last step's values
        if kern is not None and all(fr.t_view is not None for fr in self.frames):
            self._tube_errors = kern.tube_errors
            self._kframes = tuple(
                (fr.t_view, fr.R_view, np.ascontiguousarray(P[fr.name]),
                 np.ascontiguousarray(fr.R_d9),
                 None if fr.radius_t is None else np.asarray(fr.radius_t, float),
                 None if fr.gains_t is None else tuple(float(x) for x in fr.gains_t),
                 None if fr.radius_r is None else np.asarray(fr.radius_r, float),
                 None if fr.gains_r is None else tuple(float(x) for x in fr.gains_r))
                for fr in self.frames
            )  # fmt: skip
        # The feedback torque J^T w + D e_dot + Kp e in one product B^T x (step):
        # B = [J (6m, nv); D_full (nv, nv); diag(Kp_full)], x = [w; qd - qd_d; q - q_d].
        m6 = 6 * len(self.frames)
        self._B = np.zeros((m6 + 2 * nv, nv))
        self._J = self._B[:m6]  # stacked frame Jacobians [v; omega] (a view)
        self._D_full = self._B[m6 : m6 + nv]  # D on the impedance joints, Kd on the position ones
        self._D_full[self.pos_idx, self.pos_idx] = self.Kd
        self._B[m6 + nv :] = np.diag(self._Kp_full)  # joint PD stiffness, position joints only
        self._x = np.zeros(m6 + 2 * nv)
        self._xw, self._xe, self._xq = self._x[:m6], self._x[m6 : m6 + nv], self._x[m6 + nv :]
        self._w = [0.0] * m6  # stacked frame wrenches w_i (floats; copied into x each step)
        self._D = np.zeros((self.imp_idx.size, self.imp_idx.size))
        self._imp_grid = np.ix_(self.imp_idx, self.imp_idx)
        # Cartesian Hessian (6m, 6m): flat indices of the 3x3 blocks the frames have
        self._H = np.zeros((m6, m6))
        blocks = [
            fr.row + o
            for fr in self.frames
            for o, has in ((0, fr.gains_t is not None), (3, fr.gains_r is not None))
            if has
        ]
        self._H_idx = np.array([(b + i) * m6 + b + j for b in blocks
                                for i in range(3) for j in range(3)], dtype=np.intp)  # fmt: skip
        self._rnea = pin.rnea
        self._v1, self._v2 = np.empty(nv), np.empty(nv)  # qd +- qd_d
        self._a1, self._a2 = np.empty(nv), np.empty(nv)  # +-2 qdd_d
        self._dt = ctx.dt
        self._k = 0
        self._q_d = self.Pq[0]
        self._last_K: np.ndarray | None = None
        self.reset(0.0, self.Pq[0], np.zeros(nv))

    # -- contract -------------------------------------------------------------------------------
    def reset(self, t0: float, q0: np.ndarray, qd0: np.ndarray) -> None:
        self._count = 0
        for fr in self.frames:
            fr.reset_stats()

    def _index(self, t: float) -> int:
        k = int(t / self.ctx.dt + 0.5)
        return k if k < self.K_end else self.K_end

    def frame_errors(self, k: int) -> list[FrameError]:
        """The :class:`FrameError` of every tube frame at grid index ``k`` (data must be fresh;
        for checks against :func:`~kinteach.control.stiffness.tube_torque`, not the hot path)."""
        model, data = self.ctx.model, self.ctx.data
        out = []
        for fr in self.frames:
            M = data.oMf[fr.fid]
            chi_t = chi_r = None
            if fr.gains_t is not None:
                assert fr.radius_t is not None  # resolved with the gains (build)
                chi_t = TubeStiffness(*fr.gains_t, fr.radius_t[k])
            if fr.gains_r is not None:
                assert fr.radius_r is not None  # resolved with the gains (build)
                chi_r = TubeStiffness(*fr.gains_r, fr.radius_r[k])
            out.append(
                FrameError(
                    self._getJ(model, data, fr.fid, self._LWA),
                    M.translation,
                    np.array(fr.p_d[k]),
                    M.rotation,
                    fr.R_d[k],
                    chi_t,
                    chi_r,
                )
            )
        return out

    def _errors(self, k: int) -> None:
        """Stack the frames' Jacobians into ``self._J`` (6m, nv), set every frame's deviation
        and radius of this step, and write the stacked wrench ``w`` (6m,) into ``self._xw``
        ([Lee2011] eq. 10: ``s = J^T w``). Components a frame lacks keep ``w = 0``."""
        model, data = self.ctx.model, self.ctx.data
        getJ, LWA = self._getJ, self._LWA
        Jb, w = self._J, self._w
        if self._tube_errors is not None:  # the same formulas in C, all frames at once
            for r, fid, *_ in self._hot:
                Jb[r : r + 6] = getJ(model, data, fid, LWA)
            self._tube_errors(self._kframes, k, self._xw, self._state)
            self._state_fresh = False
            return
        self._state_fresh = True  # the loop below writes the frames' attributes itself
        for r, fid, tv, Rv, gt, p_d, rad_t, gr, R_d9, rad_r, fr in self._hot:
            Jb[r : r + 6] = getJ(model, data, fid, LWA)
            if tv is None or Rv is None:  # bindings without member views: read the placement
                X = data.oMf[fid]
                tv, Rv = X.translation, X.rotation
            if gt is not None:
                assert rad_t is not None  # resolved with the gains (build)
                px, py, pz = tv.tolist()
                qx, qy, qz = p_d[k]
                dx, dy, dz = px - qx, py - qy, pz - qz
                e = math.sqrt(dx * dx + dy * dy + dz * dz)
                d = rad_t[k]
                _f, g = _tube_force(e, gt[0], gt[1], gt[2], d)
                w[r], w[r + 1], w[r + 2] = g * dx, g * dy, g * dz
                fr.e_t, fr.d_t, fr.dvec = e, d, (dx, dy, dz)
            if gr is not None:
                assert rad_r is not None  # resolved with the gains (build)
                # E = R R_d^T (world): trace and skew part from the rows, E_ij = R_i . Rd_j
                (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = Rv.tolist()
                a00, a01, a02, a10, a11, a12, a20, a21, a22 = R_d9[k].tolist()
                tr = (r00 * a00 + r01 * a01 + r02 * a02 + r10 * a10 + r11 * a11 + r12 * a12
                      + r20 * a20 + r21 * a21 + r22 * a22)  # fmt: skip
                vx = r20 * a10 + r21 * a11 + r22 * a12 - r10 * a20 - r11 * a21 - r12 * a22
                vy = r00 * a20 + r01 * a21 + r02 * a22 - r20 * a00 - r21 * a01 - r22 * a02
                vz = r10 * a00 + r11 * a01 + r12 * a02 - r00 * a10 - r01 * a11 - r02 * a12
                c = 0.5 * (tr - 1.0)  # cos(theta)
                s2 = math.sqrt(vx * vx + vy * vy + vz * vz)  # 2 sin(theta)
                if c > 0.0:  # theta < pi / 2: the skew part carries the axis well
                    th = math.atan2(0.5 * s2, c if c < 1.0 else 1.0)
                    a = (vx / s2, vy / s2, vz / s2) if s2 > 0.0 else (0.0, 0.0, 0.0)
                else:  # large deviations (rare): the robust general formula
                    th, a = angle_axis_floats(Rv @ fr.R_d[k].T)
                d = rad_r[k]
                f, _g = _tube_force(th, gr[0], gr[1], gr[2], d)
                w[r + 3], w[r + 4], w[r + 5] = f * a[0], f * a[1], f * a[2]
                fr.theta, fr.a, fr.d_r = th, a, d
        self._xw[:] = w

    def _sync_state(self) -> None:
        """Copy the kernel's state rows into the frames' attributes (when they are stale)."""
        if self._state_fresh:
            return
        self._state_fresh = True
        for fr, (e, d_t, dx, dy, dz, th, ax, ay, az, d_r) in zip(
            self.frames, self._state.tolist(), strict=True
        ):
            if fr.gains_t is not None:
                fr.e_t, fr.d_t, fr.dvec = e, d_t, (dx, dy, dz)
            if fr.gains_r is not None:
                fr.theta, fr.a, fr.d_r = th, (ax, ay, az), d_r

    def _hessian(self) -> np.ndarray:
        """Block-diagonal Cartesian Hessian (6m, 6m) of the summed potentials at this step's
        deviations (radial ``f'``, tangential ``f/e``; see ``stiffness._frame_wrench``).
        Written into ``self._H`` (its zero blocks stay zero) with one indexed assignment."""
        self._sync_state()
        vals: list[float] = []
        for fr in self.frames:
            if fr.gains_t is not None:
                e, gt = fr.e_t, fr.gains_t
                _f, g = _tube_force(e, *gt, fr.d_t)
                kr = _tube_slope(e, *gt, fr.d_t) if e > 0.0 else g
                dx, dy, dz = fr.dvec
                n = (dx / e, dy / e, dz / e) if e > 0.0 else (0.0, 0.0, 0.0)  # (p - p_d) / e
                vals += _radial_tangential_flat(kr, g, n)
            if fr.gains_r is not None:
                th, gr = fr.theta, fr.gains_r
                _f, g = _tube_force(th, *gr, fr.d_r)
                kt = g * _half_cot_ratio(th)
                kr = _tube_slope(th, *gr, fr.d_r) if th > 0.0 else kt
                vals += _radial_tangential_flat(kr, kt, fr.a)
        H = self._H
        H.ravel()[self._H_idx] = vals
        return H

    def _update_damping(self) -> None:
        """``K`` (Gauss-Newton ds/dq) and ``D`` (double diagonalization) on the impedance
        joints at this step's Jacobians and deviations."""
        imp = self.imp_idx
        Ji = self._J[:, imp]  # (6m, n_imp)
        K = Ji.T @ (self._hessian() @ Ji)  # Gauss-Newton ds/dq on the impedance joints
        K = 0.5 * (K + K.T)
        self._last_K = K
        M = self._sym(self.ctx.data.M)[self._imp_grid]  # (n_imp, n_imp)
        self._D = _dd(M, K, zeta=self.zeta, omega_floor=self.omega_floor)
        self._D_full[self._imp_grid] = self._D

    def step(self, t: float, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """[Lee2011] eq. 7 torque (nv,) [Nm] at sim time ``t`` [s]."""
        k = int(t / self._dt + 0.5)
        if k > self.K_end:
            k = self.K_end
        self._k = k
        n = self._count
        self._count = n + 1
        q_d, qd_d, qdd_d = self.Pq[k], self.Vq[k], self.Aq[k]  # (nv,) each
        self._q_d = q_d
        self._errors(k)  # J (6m, nv) into B, w (6m,) into x
        np.subtract(qd, qd_d, out=self._xe)
        np.subtract(q, q_d, out=self._xq)
        if n % self.damping_every == 0:
            self._update_damping()
        if n % STATS_EVERY == 0:
            self._stats()
        fb = self._x @ self._B  # (nv,) = J^T w + D (qd - qd_d) + Kp (q - q_d); s = J^T w (eq. 10)
        data = self.ctx.data
        if self._moving_v[k]:
            # g + M qdd_d + C(q, qd) qd_d by polarization of rnea (module docstring)
            v1, v2, a1, a2 = self._v1, self._v2, self._a1, self._a2
            np.add(qd, qd_d, out=v1)
            np.subtract(qd, qd_d, out=v2)
            if self._moving_a[k]:
                np.multiply(qdd_d, 2.0, out=a1)
                np.negative(a1, out=a2)
            else:
                a1.fill(0.0)
                a2.fill(0.0)
            model, cd, rnea = self.ctx.model, self._cdata, self._rnea
            tau = rnea(model, cd, q, v1, a1)
            tau -= rnea(model, cd, q, v2, a2)
            tau *= 0.25
            tau += data.g
        elif self._moving_a[k]:
            tau = self._sym(data.M) @ qdd_d
            tau += data.g
        else:
            tau = data.g.copy()  # (nv,)
        tau -= fb
        return tau

    def _stats(self) -> None:
        self._sync_state()
        for fr in self.frames:
            inside = True
            fr.n += 1
            if fr.gains_t is not None:
                e, r = fr.e_t, fr.d_t
                ok = e <= r * (1.0 + INSIDE_SLACK)
                fr.n_in_t += ok
                inside &= ok
                fr.max_t = max(fr.max_t, e)
                fr.min_rad_t = min(fr.min_rad_t, r)
                if r > 0.0:
                    fr.over = max(fr.over, e / r)
            if fr.gains_r is not None:
                th, r = fr.theta, fr.d_r
                ok = th <= r * (1.0 + INSIDE_SLACK)
                fr.n_in_r += ok
                inside &= ok
                fr.max_r = max(fr.max_r, th)
                fr.min_rad_r = min(fr.min_rad_r, r)
                if r > 0.0:
                    fr.over = max(fr.over, th / r)
            fr.n_in += inside

    def telemetry(self) -> Mapping[str, Any]:
        """``q_ref``, ``ref`` {frame: (p_d, R_d)} and ``tube`` {frame: (dev_t, radius_t, dev_r,
        radius_r)} of the last step, m and rad. An orientation-only frame has dev_t = radius_t
        = 0 (``/tube`` needs a translation pair), a position-only frame dev_r = radius_r =
        None. An infinite radius (no tube wall) is logged as None for rotations and as
        :data:`NO_WALL_M` for translations (the log's JSON has no inf, and its translation
        radius must be a number)."""
        k = self._k
        self._sync_state()
        ref = {fr.name: (fr.p_d[k], fr.R_d[k]) for fr in self.frames}  # p_d: a list of 3
        tube = {}
        for fr in self.frames:
            has_t, has_r = fr.gains_t is not None, fr.gains_r is not None
            rt = (fr.d_t if math.isfinite(fr.d_t) else NO_WALL_M) if has_t else 0.0
            rr = (fr.d_r if math.isfinite(fr.d_r) else None) if has_r else None
            tube[fr.name] = (fr.e_t if has_t else 0.0, rt, fr.theta if has_r else None, rr)
        return {"q_ref": self._q_d, "ref": ref, "tube": tube}

    def summary(self) -> dict[str, Any]:
        """``{"tube": {frame: {...}}}`` (see the module docstring)."""
        out = {}
        for fr in self.frames:
            n = max(fr.n, 1)
            d: dict[str, Any] = {
                "inside_share": round(fr.n_in / n, 6),
                "samples": fr.n,
                "over_radius_max": _num(fr.over),
            }
            if fr.gains_t is not None:
                d.update(
                    inside_share_t=round(fr.n_in_t / n, 6),
                    deviation_max_m=_num(fr.max_t),
                    radius_min_m=_num(fr.min_rad_t),
                )
            if fr.gains_r is not None:
                d.update(
                    inside_share_r=round(fr.n_in_r / n, 6),
                    deviation_max_rad=_num(fr.max_r),
                    radius_min_rad=_num(fr.min_rad_r),
                )
            out[fr.name] = d
        return {"tube": out}

    @property
    def stiffness_matrix(self) -> np.ndarray | None:
        """``K`` (n_imp, n_imp) on the impedance joints, of the last damping update."""
        return self._last_K

    @property
    def damping_matrix(self) -> np.ndarray:
        """``D`` on the impedance-controlled joints (the last one computed)."""
        return self._D


def _num(v: float) -> float | None:
    """A JSON-safe float (None for inf, the radius of a frame without a tube wall)."""
    return float(v) if math.isfinite(v) else None


def _radius_table(
    given: float | None, prim: np.ndarray | None, eps: float, n: int
) -> list[float] | np.ndarray:
    if given is not None:
        return np.full(n, given)
    if prim is not None:
        return prim
    return np.full(n, eps)


def with_config(options: Mapping[str, Any]) -> dict[str, Any]:
    """``options`` with a ``config`` TOML file's entries merged in (the options win)."""
    options = dict(options)
    if options.get("config"):
        doc = load_tube_config(options.pop("config"))
        frames_opt = {**doc.pop("frames", {}), **dict(options.get("frames") or {})}
        options = {**doc, **options, "frames": frames_opt}
    return options


def tube_epsilons(options: Mapping[str, Any]) -> tuple[float, float]:
    """``(eps_t [m], eps_r [rad])``, eq. 4's radius floors, from the options (and config)."""
    options = with_config(options)
    return _float(options.get("eps_t", 0.01), "eps_t"), _float(options.get("eps_r", 0.05), "eps_r")


def build(ctx: ControllerContext, refs: Any, options: Mapping[str, Any]) -> TubeController:
    """The ``tube`` plugin of ``kinteach.sim.controllers``: a :class:`TubeController` for a run.

    ``refs.multiframe`` (a ``MultiFrameReferences``) gives q_d: the run resolves it, for a
    multi-frame or joint-space primitive from its frames, for a single frame's position
    reference by the same multi-frame IK with the robot's other tube frames held at their start
    pose (``kinteach.sim.multiframe.single_frame_references``). Options: see
    :func:`resolve_frames` and :func:`load_tube_config`.
    """
    from kinteach.primitive import Primitive  # noqa: F401  (type only)

    options = dict(options)
    unknown = [k for k in options if k not in TOP_KEYS]
    if unknown:
        raise InputError(
            f"tube controller: unknown option {unknown[0]!r}; allowed: " + ", ".join(TOP_KEYS)
        )
    options = with_config(options)
    robot = ctx.robot
    robot_name = str(getattr(robot, "name", ""))
    eps_t, eps_r = tube_epsilons(options)
    mf = getattr(refs, "multiframe", None)
    if mf is None:
        raise ValueError(
            "the tube controller needs the run's frame references (refs.multiframe, "
            "kinteach.sim.multiframe.single_frame_references for a single-frame primitive)"
        )
    prim_frames = {tr.name: (tr.radius_t is not None, tr.radius_r is not None)
                   for tr in mf.tracks}  # fmt: skip
    if mf.kind == "joints":
        prim_frames = {}
    specs, _pos_frames = resolve_frames(robot_name, prim_frames, options)
    model = ctx.model
    n = mf.joint.table[0].shape[0]
    frames = []
    for spec in specs:
        fid = (
            int(robot.frame_id(model, spec.name))
            if robot is not None
            else int(model.getFrameId(spec.name))
        )
        tr = mf.track(spec.name)
        rt = (
            None
            if spec.translation is None
            else _radius_table(spec.delta_t, None if tr is None else tr.radius_t, eps_t, n)
        )
        rr = (
            None
            if spec.rotation is None
            else _radius_table(spec.delta_r, None if tr is None else tr.radius_r, eps_r, n)
        )
        frames.append((spec, fid, rt, rr))
    # joints that move no tube frame -> joint PD (the neck)
    moved = np.zeros(model.nv, dtype=bool)
    for _spec, fid, *_ in frames:
        j = int(model.frames[fid].parentJoint)
        for jj in model.supports[j].tolist():
            if jj > 0:
                moved[model.joints[jj].idx_v] = True
    position_joints = tuple(int(i) for i in np.flatnonzero(~moved))
    references = {tr.name: (tr.positions, tr.rotations) for tr in mf.tracks}
    return TubeController(
        ctx,
        mf.joint,
        frames,
        position_joints=position_joints,
        zeta=_float(options.get("zeta", DEFAULT_ZETA), "zeta"),
        omega_floor=_float(options.get("omega_floor", DEFAULT_OMEGA_FLOOR), "omega_floor"),
        damping_every=int(options.get("damping_every", DAMPING_EVERY)),
        references=references,
    )
