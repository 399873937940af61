"""Resolve a ``RunConfig`` into everything the loop needs, before any output file is opened.

``prepare(config)`` loads and checks the robot, the primitives, the teach script and the scene,
generates the references on the 1 kHz grid, finds the start configuration by IK and builds the
controller. Every problem with the inputs is an ``InputError`` raised here (exit 2), so a bad run
never leaves a log behind.

Duration: ``--duration``, else :func:`default_duration` (the primitive + 1 s settling, plus
the waiting time of TTC's ``wait_for_touch``).

Start state: the robot starts at rest at ``q0 = IK(home -> p_0)``: the primitive frame's
reference at t = 0 with the frame's orientation at the robot's home configuration (and, with a
null-space primitive, its frame's start position as a secondary task).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from kinteach.errors import InputError
from kinteach.sim.config import SETTLE_S, RunConfig
from kinteach.sim.driven import DrivenFrame

POSITION_DIMS = ("x", "y", "z")
TOUCH_WAIT_S = 5.0  # s a wait-for-touch run allows for the touch when the script does not end


@dataclass(slots=True)
class RunSetup:
    """A resolved run: loaded inputs and built components (not a value: holds live models)."""

    config: RunConfig
    robot: Any
    pin_model: Any
    pin_data: Any
    mj: Any  # MujocoRobot
    driven: tuple[DrivenFrame, ...]
    teacher: Any | None
    teach_script: Any | None
    scene: Any | None
    controller: Any
    estimator: Any | None
    q0: np.ndarray
    duration: float
    steps: int
    frame_ids: dict[str, int] = field(default_factory=dict)  # every frame the run logs
    metadata: dict[str, str] = field(default_factory=dict)


def _load_primitive(spec: Any, what: str) -> Any:
    from kinteach.primitive import Primitive, load_primitive

    if isinstance(spec, Primitive):
        return spec
    p = Path(os.fspath(spec))
    if not p.exists():
        raise InputError(f"no such {what} file", path=p)
    return load_primitive(p)


def _position_dims(prim: Any, path: Any) -> None:
    dims = tuple(prim.dims)
    ok = dims == POSITION_DIMS or dims == tuple(f"{prim.frame}.{d}" for d in POSITION_DIMS)
    if not ok:
        raise InputError(
            f"primitive dims {list(dims)} are not a position (x, y, z); kinteach run drives "
            "frame positions only",
            path=None if not isinstance(path, str | os.PathLike) else path,
        )


#: Standard deviation [s] of the zero-phase Gaussian smoothing of the generated mean before it
#: becomes a controller's reference. The continuous generation ([Lee2011] eq. 1-2) switches its
#: responsibilities within ~0.1 s, and on raw-time demos of different speeds adjacent states'
#: regression lines disagree by up to ~8 cm there (measured on the shipped pick demos), so the
#: generated mean is only piecewise smooth: up to 2.3 m/s and 83 m/s^2 at 1 kHz, where the demos
#: peak at 0.28 m/s. A controller needs a twice-differentiable reference ([Lee2011] V-A), so the
#: run smooths it: with 0.1 s the peaks drop to 0.45 m/s and 2.3 m/s^2, the start and the goal
#: move by < 0.1 mm, the path by at most the jump. ``kinteach generate`` still writes eq. 2.
#: Primitives with the smooth blend (``kinteach.hmm.blend``, the default since 1.1) are used as
#: generated: their peak speed is 0.85-1.0x the demos' (``benchmarks/reproduction.py``).
REFERENCE_SMOOTHING_S = 0.1


def smooth_reference(
    X: np.ndarray, dt: float, sigma_s: float = REFERENCE_SMOOTHING_S
) -> np.ndarray:
    """(T, D) zero-phase Gaussian smoothing with std ``sigma_s`` [s], ends held (no lag)."""
    from scipy.ndimage import gaussian_filter1d

    if sigma_s <= 0.0 or X.shape[0] < 3:
        return X
    return gaussian_filter1d(X, sigma_s / dt, axis=0, mode="nearest")


#: A generated motion that ends faster than this [m/s] (a demonstration cut mid-motion, like the
#: dance's) is brought to rest before it becomes a reference: the reference's spline is clamped
#: (zero velocity at its ends), so it would otherwise stop within one sample interval, a jolt a
#: controller and the contact observer cannot tell from a push.
STOP_SPEED = 0.1

#: The deceleration [m/s^2] at most of that stop (its velocity falls by the quintic smoothstep,
#: so the acceleration starts and ends at zero); it carries the motion on by v T / 2.
STOP_DECEL = 2.0


def come_to_rest(t: np.ndarray, X: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """``(t, X)`` extended by a smooth stop when the motion ends faster than ``STOP_SPEED``:
    velocity ``v_end (1 - s(u))`` over ``T = 1.875 |v_end| / STOP_DECEL``, ``s`` the quintic
    smoothstep (peak slope 1.875). Motions that end at rest are returned as they are."""
    if len(t) < 3:
        return t, X
    v = (X[-1] - X[-2]) / (t[-1] - t[-2])  # (D,) [units/s]
    speed = float(np.linalg.norm(v))
    if speed <= STOP_SPEED:
        return t, X
    T = 1.875 * speed / STOP_DECEL
    u = np.arange(1, int(np.ceil(T / dt)) + 1) * dt / T  # (K,) in (0, 1]
    u = np.minimum(u, 1.0)
    # position: integral of v (1 - s(u)) over tau = u T; int_0^u s = u^6 - 3u^5 + 2.5u^4
    travelled = T * (u - (u**6 - 3.0 * u**5 + 2.5 * u**4))  # (K,) [s]
    return np.r_[t, t[-1] + u * T], np.vstack([X, X[-1] + travelled[:, None] * v])


def _reference(prim: Any, dt: float, method: str = "continuous") -> tuple[Any, float]:
    """The primitive's generated mean (``method``: continuous or duration, docs/design.md 4.2),
    smoothed (``REFERENCE_SMOOTHING_S``), as a reference on the dt grid."""
    from kinteach.control.reference import CartesianReference
    from kinteach.hmm import generate

    traj = generate(prim.model, dt=dt, method=method)
    t = np.asarray(traj.t, dtype=float)  # (T,)
    X = np.asarray(traj.mean, dtype=float)  # (T, 3)
    if prim.model.blend == "eq1":  # only eq. 1's sharp switches need it (see above)
        X = smooth_reference(X, dt)
    t, X = come_to_rest(t - t[0], X, dt)
    return CartesianReference(t, X, dt=dt), float(t[-1])


def _frame_id(robot: Any, model: Any, name: str, path: Any) -> int:
    try:
        return int(robot.frame_id(model, name))
    except (KeyError, ValueError, InputError) as e:
        avail = ", ".join(sorted(robot.frames))
        raise InputError(
            f"robot {robot.name!r} has no frame {name!r}; its frames: {avail} "
            f"(or any URDF link name; map one with --frame {name}=LINK)",
            path=path,
        ) from e


def _path_or_none(spec: Any) -> str | None:
    return os.fspath(spec) if isinstance(spec, str | os.PathLike) else None


def prepare(config: RunConfig) -> RunSetup:
    """Load, check and build everything for ``config`` (InputError on any bad input)."""
    import pinocchio as pin

    from kinteach.robot import load_robot
    from kinteach.sim.controllers import build_controller, build_estimator

    robot = load_robot(
        os.fspath(config.robot),
        frames=dict(config.frames) or None,
        package_dirs=dict(config.package_dirs) or None,
    )
    model, data = robot.pinocchio()

    prim = _load_primitive(config.primitive, "primitive")
    from kinteach.primitive.frames import is_joint_space, is_multiframe

    multiframe = None  # multi-frame / joint-space primitives and tube runs: kinteach.sim.multiframe
    if (
        config.controller == "tube"  # which needs the whole body's q_d
        or is_joint_space(prim, robot.joint_names)
        or is_multiframe(prim)
    ):
        from kinteach.sim.multiframe import prepare_multiframe  # imported only for these runs

        if config.method != "continuous":
            raise InputError(
                f"--method {config.method} applies to single-frame primitives; multi-frame "
                "primitives and the tube controller generate with the continuous method",
                path=_path_or_none(config.primitive),
            )
        if config.nullspace is not None:
            raise InputError(
                "a null-space primitive is not supported with a multi-frame "
                "primitive or the tube controller",
                path=_path_or_none(config.nullspace),
            )
        multiframe, main_frame = prepare_multiframe(
            robot, model, prim, config.dt, config.controller
        )
    else:
        _position_dims(prim, _path_or_none(config.primitive))
    specs = [(prim, "ee", _path_or_none(config.primitive))]
    if config.nullspace is not None:
        ns = _load_primitive(config.nullspace, "null-space primitive")
        _position_dims(ns, _path_or_none(config.nullspace))
        if ns.frame == prim.frame:
            raise InputError(
                f"the null-space primitive drives frame {ns.frame!r}, the same frame as the "
                "main primitive",
                path=_path_or_none(config.nullspace),
            )
        specs.append((ns, "nullspace", _path_or_none(config.nullspace)))
    driven = []
    for p, role, path in specs:
        if multiframe is not None:
            driven.append(main_frame)
            continue
        fid = _frame_id(robot, model, p.frame, path)
        ref, T = _reference(p, config.dt, config.method)
        driven.append(DrivenFrame(p.frame, fid, p, ref, role, T))

    script = None
    teacher = None
    if config.teach_script is not None:
        from kinteach.teach import Teacher, TeachScript, load_teach_script

        if isinstance(config.teach_script, TeachScript):
            script = config.teach_script
        else:
            names = set(robot.frames) | {model.frames[i].name for i in range(model.nframes)}
            script = load_teach_script(os.fspath(config.teach_script), frames=names)
        teacher = Teacher(script, config.dt)

    scene = None
    if config.scene is not None:
        from kinteach.sim.scene import Scene, load_scene

        scene = (
            config.scene if isinstance(config.scene, Scene) else load_scene(os.fspath(config.scene))
        )
    obstacles = tuple(scene.obstacles) if scene is not None else ()
    mj = robot.mujoco(obstacles=obstacles, timestep=config.dt)

    duration = config.duration
    if duration is None:
        duration = default_duration(config, driven, script)
    if multiframe is not None:
        q0 = multiframe.q0
    else:
        q0 = start_configuration(robot, model, data, driven)
        _check_reach(
            robot, model, driven[0], q0, config.dt, duration, _path_or_none(config.primitive)
        )
    steps = int(math.floor(duration / config.dt + 1e-9))

    frame_ids = {d.name: d.fid for d in driven}
    if script is not None:
        for name in script.frames:
            frame_ids.setdefault(
                name, _frame_id(robot, model, name, _path_or_none(config.teach_script))
            )
    for name in robot.frames:
        frame_ids.setdefault(name, _frame_id(robot, model, name, None))

    # pin.forwardKinematics at q0 so the controller's construction sees the start pose
    robot.dynamics().compute_all_terms(model, data, q0, np.zeros(model.nv))
    pin.updateFramePlacements(model, data)
    estimator = build_estimator(robot, model, data, config.dt)
    controller = build_controller(
        config.controller,
        robot,
        model,
        data,
        driven,
        q0,
        config.dt,
        config.controller_options,
        estimator=estimator,
        multiframe=multiframe,
    )

    setup = RunSetup(
        config=config,
        robot=robot,
        pin_model=model,
        pin_data=data,
        mj=mj,
        driven=tuple(driven),
        teacher=teacher,
        teach_script=script,
        scene=scene,
        controller=controller,
        estimator=estimator,
        q0=q0,
        duration=float(duration),
        steps=steps,
        frame_ids=frame_ids,
    )
    setup.metadata = run_metadata(setup)
    return setup


def default_duration(config: RunConfig, driven: list[DrivenFrame], script: Any) -> float:
    """The primitive's generated duration + ``SETTLE_S``; with TTC's ``wait_for_touch`` the
    waiting time too: for ``start``/``both`` the end of the teach script's last force or
    guide (``TOUCH_WAIT_S`` if it has none or one without a stop) plus the touch hold
    (``kinteach.control.grasp.HOLD_S``) before the primitive; for ``goal`` the primitive or
    the script, whichever ends later, plus the hold."""
    T = max(d.duration_s for d in driven)
    mode = "none"
    if config.controller == "ttc":
        mode = str(config.controller_options.get("wait_for_touch", "none"))
    if mode == "none":
        return T + SETTLE_S
    from kinteach.control.grasp import HOLD_S

    stops = []
    if script is not None:
        stops = [s.stop for s in (*script.forces, *script.guides)]
    end = TOUCH_WAIT_S if not stops or any(s is None for s in stops) else max(stops)
    if mode == "goal":
        return max(T, end) + HOLD_S + SETTLE_S
    return end + HOLD_S + T + SETTLE_S


def start_configuration(robot: Any, model: Any, data: Any, driven: list[DrivenFrame]) -> np.ndarray:
    """``q0``: IK from home to the main primitive's start, the frame's home orientation held;
    where that 6-D pose is out of reach (a 6-DoF arm), the position first and the home
    orientation as a lower-priority task (``solve_ik(R_secondary=...)``).

    (A null-space primitive's start is not imposed: the redundancy stays near home.)
    InputError when the start is out of reach.
    """
    import pinocchio as pin

    from kinteach.control.ik import solve_ik

    home = np.asarray(robot.home, dtype=float)
    pin.framesForwardKinematics(model, data, home)
    main = driven[0]
    R_home = data.oMf[main.fid].rotation.copy()  # (3, 3)
    p_start = np.asarray(main.reference.at(0.0)[0], dtype=float).copy()  # (3,)
    args = (model, main.fid, p_start)

    def ik(R_target: np.ndarray | None, R_secondary: np.ndarray | None = None) -> np.ndarray:
        return solve_ik(*args, R_target, home, robot.q_min, robot.q_max, R_secondary=R_secondary,
                        robot_name=str(robot.name), frame_name=str(main.name))  # fmt: skip

    try:
        q0 = ik(R_home)
    except InputError:  # position first, the home orientation as far as it goes (a 6-DoF arm)
        try:
            q0 = ik(None, R_secondary=R_home)
        except InputError:  # the secondary task kept the position from converging: drop it
            q0 = ik(None)
    return np.asarray(q0, dtype=float)


def _check_reach(
    robot: Any,
    model: Any,
    main: DrivenFrame,
    q0: np.ndarray,
    dt: float,
    duration: float,
    path: Any,
) -> None:
    """Every controller's precondition: the main frame's path is reachable by position
    (``kinteach.control.reach``; InputError naming the first unreachable sample), over the
    part of the path the run's ``duration`` [s] reaches (a shorter run never drives the rest)."""
    from kinteach.control.reach import check_reachable

    P, _V, _A = main.reference.table
    t = main.reference.t_start + dt * np.arange(P.shape[0])  # the control grid
    n = max(1, int(np.searchsorted(t, duration + 1e-9, side="right")))
    P, t = P[:n], t[:n]
    check_reachable(
        model, main.fid, t, P, q0, robot.q_min, robot.q_max,
        robot_name=str(robot.name), frame_name=main.name, path=path,
    )  # fmt: skip


def run_metadata(setup: RunSetup) -> dict[str, str]:
    """The log's metadata: ``robot``, ``frame`` (the primitive's frame), ``primitive_sha256``
    (and ``nullspace_frame``/``nullspace_sha256``), ``controller`` and ``config``: the resolved
    configuration as JSON. No wall-clock or host values (same inputs, same bytes)."""
    c = setup.config
    main = setup.driven[0]
    config = {
        "robot": str(setup.robot.name),
        "controller": c.controller,
        "controller_options": dict(c.controller_options),
        "dt": c.dt,
        "log_rate_hz": c.log_rate,
        "duration_s": setup.duration,
        "steps": setup.steps,
        "seed": c.seed,
        "method": c.method,
        "f_interaction_n": c.f_interaction,
        "frames": dict(setup.robot.frames),
        "joint_names": list(setup.robot.joint_names),
        "q0": [float(v) for v in setup.q0],
        "teach_script": None if setup.teach_script is None else str(setup.teach_script.name),
        "obstacles": [o.name for o in setup.scene.obstacles] if setup.scene else [],
        "primitives": [
            {
                "role": d.role,
                "frame": d.name,
                "name": str(d.primitive.name),
                "revision": int(d.primitive.revision),
                "content_sha256": d.primitive.content_sha256,
                "dims": list(d.primitive.dims),
                "time_axis": d.primitive.time_axis,
                "generated_duration_s": d.duration_s,
            }
            for d in setup.driven
        ],
    }
    meta = {
        "robot": str(setup.robot.name),
        "frame": main.name,
        "primitive_sha256": str(main.primitive.content_sha256 or ""),
        "controller": c.controller,
        "config": _json(config),
    }
    if len(setup.driven) > 1:
        meta["nullspace_frame"] = setup.driven[1].name
        meta["nullspace_sha256"] = str(setup.driven[1].primitive.content_sha256 or "")
    return meta


def _json(obj: Mapping | list) -> str:
    import json

    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False)
