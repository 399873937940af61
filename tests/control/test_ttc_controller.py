"""Unit tests of kinteach.control.ttc_controller and kinteach.control.grasp (no simulator)."""

from __future__ import annotations

import numpy as np
import pytest

from kinteach.control.grasp import HOLD_S, TouchReference, quintic_blend
from kinteach.control.prioritized import TaskTerm, prioritized_step
from kinteach.control.ttc_controller import (
    DEFINITIONS_TEACH,
    TTCOptions,
    definition_name,
    first_task,
    point_in_frame,
    point_jacobian_rows,
    push_row,
    rotate,
)
from kinteach.errors import InputError

EXACT = 1e-10  # Cholesky vs SVD on a well-conditioned 6x7: rounding only
FD_TOL = 1e-8  # central difference, h = 1e-6 rad: O(h^2) truncation + rounding
DT = 1e-3


def test_fast_first_task_equals_the_svd_path() -> None:
    """first_task gives prioritized_step's qdot and projector when it certifies sigma >= eps."""
    rng = np.random.default_rng(0)
    for _ in range(20):
        J = rng.normal(size=(6, 7))
        xdot = rng.normal(size=6)
        q1, N1 = first_task(TaskTerm(J, xdot), project=True)
        q2, N2 = prioritized_step(TaskTerm(J, xdot), None, None, 7, project=True)
        assert q1 is not None
        np.testing.assert_allclose(q1, q2, atol=EXACT)
        np.testing.assert_allclose(N1, N2, atol=EXACT)


def test_fast_first_task_declines_near_a_singularity() -> None:
    """A Jacobian with a singular value below eps is left to the damped SVD path."""
    rng = np.random.default_rng(1)
    U, _, Vt = np.linalg.svd(rng.normal(size=(6, 7)), full_matrices=False)
    J = U @ np.diag([1.0, 1.0, 1.0, 1.0, 1.0, 0.01]) @ Vt  # sigma_min = 0.01 < eps = 0.028
    assert first_task(TaskTerm(J, np.ones(6)), project=False) == (None, None)


def _lwr_jacobians(q_offset: float = 0.3):
    """LWR at home + offset: EE (6, 7), link_4 (6, 7) and the forearm point r (3,) in world."""
    import pinocchio as pin

    from kinteach.robot import load_robot

    robot = load_robot("lwr4")
    model, data = robot.pinocchio()
    q = np.asarray(robot.home, dtype=float) + q_offset
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    fid = robot.frame_id(model, "elbow")
    J_ee = pin.getFrameJacobian(model, data, robot.frame_id(model, "ee"), lwa)
    J = pin.getFrameJacobian(model, data, fid, lwa)
    r = data.oMf[fid].rotation @ np.array([0.0, 0.0, 0.2])
    return model, data, q, fid, J_ee, J, r


def _point_velocity_fd(model, fid: int, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """Central-difference velocity (3,) of the point 0.2 m along z of frame ``fid`` (the
    ``local`` point of ``_lwr_jacobians``' r)."""
    import pinocchio as pin

    local = np.array([0.0, 0.0, 0.2])

    def point(qq: np.ndarray) -> np.ndarray:
        d = model.createData()
        pin.framesForwardKinematics(model, d, qq)
        return d.oMf[fid].act(local)

    h = 1e-6
    return (point(q + h * qd) - point(q - h * qd)) / (2 * h)


def test_push_row_is_the_contact_points_speed_along_n() -> None:
    """push_row(J, r, n) qdot equals n . d/dt(contact point), by a central difference of the
    point's position along a random joint velocity."""

    model, data, q, fid, _, J, r = _lwr_jacobians()
    n = np.array([0.3, -0.8, 0.52])
    n /= np.linalg.norm(n)
    qd = np.random.default_rng(3).normal(size=7)
    fd = n @ _point_velocity_fd(model, fid, q, qd)
    assert push_row(J, r.tolist(), n.tolist()) @ qd == pytest.approx([fd], abs=FD_TOL)


def test_point_jacobian_rows_equal_the_skew_formula_and_finite_differences() -> None:
    """point_jacobian_rows(J, r) = Jv - [r]_x Jw (numpy skew product) on random inputs, and on
    the LWR it gives the contact point's velocity (central difference)."""

    rng = np.random.default_rng(4)
    for _ in range(100):
        J = rng.normal(size=(6, 7))
        r = rng.normal(size=3)
        rx, ry, rz = r
        skew = np.array([[0.0, -rz, ry], [rz, 0.0, -rx], [-ry, rx, 0.0]])
        np.testing.assert_allclose(point_jacobian_rows(J, r.tolist()), J[:3] - skew @ J[3:],
                                   rtol=0, atol=EXACT)  # fmt: skip
    model, data, q, fid, _, J, r = _lwr_jacobians()
    qd = rng.normal(size=7)
    fd = _point_velocity_fd(model, fid, q, qd)
    np.testing.assert_allclose(point_jacobian_rows(J, r.tolist()) @ qd, fd, atol=FD_TOL)


def test_point_in_frame_and_rotate_equal_pinocchio() -> None:
    """point_in_frame(R, o, p) = (SE3(R, o).actInv(p), p - o) and rotate(R, x) = R @ x, so
    rotate(R, local) gives p - o back, for random poses."""
    import pinocchio as pin

    rng = np.random.default_rng(5)
    for _ in range(100):
        M = pin.SE3.Random()
        p = rng.normal(size=3)
        local, d = point_in_frame(M.rotation.tolist(), M.translation.tolist(), p.tolist())
        np.testing.assert_allclose(local, M.actInv(p), rtol=0, atol=EXACT)
        np.testing.assert_allclose(d, p - M.translation, rtol=0, atol=EXACT)
        np.testing.assert_allclose(rotate(M.rotation.tolist(), local), d, rtol=0, atol=EXACT)


def test_one_d_interaction_first_keeps_the_ee_task_full_reading_breaks_it() -> None:
    """[T_ic, T_ee] on the 7-DoF LWR: a 1-D T_ic (along_force) + 6-D T_ee = 7 rows, so both
    are met exactly; the 3-D T_ic (full: zero speed across the push) + T_ee = 9 rows, and the
    EE task is left with a residual. The push direction has a component along the self-motion."""
    from kinteach.control.prioritized import prioritized_velocity

    _, _, _, _, J_ee, J, r = _lwr_jacobians()
    J_c = J[:3] - np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]]) @ J[3:]
    n = np.array([0.0, 1.0, 0.0])
    c_f = 0.005 * 20.0  # c ||f_e||, m/s
    xdot_ee = np.zeros(6)  # hold the EE
    row = push_row(J, r.tolist(), n.tolist())
    qd1 = prioritized_velocity([TaskTerm(row, np.array([c_f])), TaskTerm(J_ee, xdot_ee)], 7)
    qd3 = prioritized_velocity([TaskTerm(J_c, c_f * n), TaskTerm(J_ee, xdot_ee)], 7)
    assert row @ qd1 == pytest.approx([c_f], abs=EXACT)
    assert np.linalg.norm(J_ee @ qd1) < EXACT
    assert J_c @ qd3 == pytest.approx(c_f * n, abs=EXACT)
    assert np.linalg.norm(J_ee @ qd3) > 0.1 * c_f


def test_teach_definitions_put_t_ic_above_the_nullspace_task() -> None:
    """Weak push: [T_ee, T_ic, T_ns] (the push drives the self-motion); strong: T_ic first."""
    assert [definition_name(d) for d in DEFINITIONS_TEACH] == [
        "[T_ee, T_ns]",
        "[T_ee, T_ic, T_ns]",
        "[T_ic, T_ee, T_ns]",
    ]


def test_t_ic_below_t_ns_would_get_nothing_on_7_dof() -> None:
    """Why: below a 6-D T_ee and a 3-D T_ns a 7-DoF arm has no direction left for T_ic,
    while between them it keeps the 1-D self-motion."""
    rng = np.random.default_rng(2)
    J_ee, J_ns, J_ic = rng.normal(size=(6, 7)), rng.normal(size=(3, 7)), rng.normal(size=(3, 7))
    zero6, zero3 = np.zeros(6), np.zeros(3)
    push = np.array([0.0, 0.05, 0.0])
    _, N = prioritized_step(TaskTerm(J_ee, zero6), None, None, 7)
    _, N_ns = prioritized_step(TaskTerm(J_ns, zero3), np.zeros(7), N, 7)
    below, _ = prioritized_step(TaskTerm(J_ic, push), np.zeros(7), N_ns, 7)
    between, _ = prioritized_step(TaskTerm(J_ic, push), np.zeros(7), N, 7)
    assert np.linalg.norm(below) < 1e-9
    assert np.linalg.norm(between) > 1e-3


@pytest.mark.parametrize(
    ("options", "key"),
    [
        ({"f_i": -1.0}, "f_i"),
        ({"f_i": 10.0, "f_s": 5.0}, "f_s"),
        ({"admittance": 0.0}, "admittance"),
        ({"ttc_order": 1.5}, "ttc_order"),
        ({"ttc_settling": float("nan")}, "ttc_settling"),
        ({"wait_for_touch": "never"}, "wait_for_touch"),
        ({"interaction": "normal"}, "interaction"),
        ({"goal_position": [1.0, 2.0]}, "goal_position"),
        ({"c": 0.005}, "'c'"),
    ],
)
def test_options_are_validated_naming_the_key(options, key) -> None:
    """Bad values and unknown keys are InputErrors whose message names the key."""
    with pytest.raises(InputError, match=key):
        TTCOptions.from_mapping(options, path="cfg.toml")


def test_options_defaults_are_the_papers() -> None:
    """f_i = 5 N, f_s = 15 N, c = 0.005 m/(N s) ([Saveriano2015] IV-B, V-A)."""
    o = TTCOptions.from_mapping({})
    assert (o.f_i, o.f_s, o.admittance) == (5.0, 15.0, 0.005)


def test_quintic_blend_matches_its_derivative() -> None:
    """b(0) = 0, b(1) = 1 and db/du agrees with a central difference."""
    assert quintic_blend(0.0) == (0.0, 0.0) and quintic_blend(1.0) == (1.0, 0.0)
    for u in (0.1, 0.37, 0.5, 0.9):
        h = 1e-6
        fd = (quintic_blend(u + h)[0] - quintic_blend(u - h)[0]) / (2 * h)
        assert quintic_blend(u)[1] == pytest.approx(fd, rel=1e-6)


def _line(T: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(0.0, T + 1e-9, DT)
    P = np.column_stack([t, 0 * t, 0 * t])  # 1 m/s along x
    V = np.column_stack([np.ones_like(t), 0 * t, 0 * t])
    return P, V


def test_touch_reference_waits_stores_and_blends_the_start_out() -> None:
    """wait_for_touch=start: the hold follows the touched frame, the touch ends HOLD_S after the
    last touched step, the start is stored, and the reference starts there and ends at p(T)."""
    P, V = _line()
    ref = TouchReference(P, V, DT, "start")
    p_touch = [0.0, 0.3, 0.0]
    k = 0
    for k in range(200):  # touched for 0.2 s, moved to p_touch
        p_ref, _ = ref.step(k * DT, p_touch, True)
        assert p_ref == p_touch
    t_last = k * DT
    k += 1
    while ref.phase == "wait_start":
        ref.step(k * DT, p_touch, False)
        k += 1
    assert ref.start == p_touch
    assert ref.t_start == pytest.approx(t_last + DT, abs=1.5 * DT)
    assert ref.t0 - ref.t_start == pytest.approx(HOLD_S)
    p0, _ = ref.step(ref.t0, p_touch, False)
    np.testing.assert_allclose(p0, p_touch, atol=1e-12)
    pT, vT = ref.step(ref.t0 + 1.0, p_touch, False)
    np.testing.assert_allclose(pT, P[-1], atol=1e-12)
    assert vT == (0.0, 0.0, 0.0)
    # the velocity is the derivative of the adapted position
    tm = ref.t0 + 0.4
    pa, va = ref.step(tm, p_touch, False)
    pb, _ = ref.step(tm + DT, p_touch, False)
    np.testing.assert_allclose((np.array(pb) - pa) / DT, va, atol=2e-3)


def test_touch_reference_goal_is_stored_after_the_primitive() -> None:
    """wait_for_touch=goal: runs the primitive, then waits; the touch's end sets the goal."""
    P, V = _line()
    ref = TouchReference(P, V, DT, "goal")
    assert ref.phase == "run"
    ref.step(1.0 + DT, [1.0, 0.0, 0.0], False)
    assert ref.phase == "wait_goal"
    g = [1.0, 0.2, 0.0]
    for k in range(100):
        ref.step(1.1 + k * DT, g, True)
    k = 0
    while ref.phase != "done":
        ref.step(1.3 + k * DT, g, False)
        k += 1
    assert ref.goal == g
    assert ref.step(5.0, [0, 0, 0], False)[0] == g


def test_touch_reference_ignores_blips() -> None:
    """A touch shorter than MIN_TOUCH_S does not set a position."""
    P, V = _line()
    ref = TouchReference(P, V, DT, "start")
    for k in range(10):
        ref.step(k * DT, [0.0, 1.0, 0.0], True)
    for k in range(10, 1000):
        ref.step(k * DT, [0.0, 1.0, 0.0], False)
    assert ref.phase == "wait_start" and ref.start is None


def test_touch_reference_without_touch_is_the_primitives_table() -> None:
    """wait_for_touch=none and no stored goal: the reference is the table row at the nearest
    grid time (position and velocity), and at rest after the end."""
    P, V = _line()
    ref = TouchReference(P, V, DT, "none")
    assert not ref.adapted
    for t in (0.0, 0.2004, 0.5, 0.9984):
        k = int(t / DT + 0.5)
        p, v = ref.step(t, [9.0, 9.0, 9.0], True)  # touches change nothing without a mode
        assert list(p) == P[k].tolist() and list(v) == V[k].tolist()
    p, v = ref.step(1.5, [0.0, 0.0, 0.0], False)
    assert list(p) == P[-1].tolist() and tuple(v) == (0.0, 0.0, 0.0)


def _five_dof_lwr(tmp_path):
    """The LWR with A3 and A7 locked at home: a 5-DoF arm, where holding the flange's
    orientation while its position moves is not possible (3 + 3 task rows on 5 joints)."""
    from pathlib import Path

    from kinteach.robot import load_robot
    from kinteach.robot.lock import lock_joints

    lwr = load_robot("lwr4")
    text = lock_joints(lwr.urdf_text, {"joint_a3": 0.0, "joint_a7": 0.0}, Path(lwr.urdf_path))
    (tmp_path / "robot.urdf").write_text(text)
    home = dict(zip(lwr.joint_names, np.degrees(lwr.home).tolist(), strict=True))
    del home["joint_a3"], home["joint_a7"]
    (tmp_path / "robot.toml").write_text(
        '[frames]\nee = "flange"\n[home_deg]\n' + "".join(f"{n} = {v!r}\n" for n, v in home.items())
    )
    return load_robot(str(tmp_path / "robot.urdf"))


@pytest.mark.parametrize("orientation", ["lower", "pose"])
def test_position_first_meets_the_position_task_where_the_pose_is_infeasible(
    tmp_path,
    orientation: str,
) -> None:
    """On a 5-DoF arm at its reference position with the orientation to hold 0.05 rad away,
    TTC's ``[T_ee]`` with the orientation below the position (``lower``) commands exactly the
    position task's velocity (``J_p qdot = v_ref``, here 0: the EE stays put while it turns
    as far as it can); as one 6-D task (``pose``) it trades position for orientation (the
    damped least-squares compromise) and moves the EE at over 0.1 m/s."""
    import pinocchio as pin

    from kinteach.control.interface import ControllerContext
    from kinteach.control.reference import CartesianReference
    from kinteach.control.ttc_controller import TTCController
    from kinteach.sim.controllers import RunReferences

    robot = _five_dof_lwr(tmp_path)
    model, data = robot.pinocchio()
    assert model.nv == 5
    fid = robot.frame_id(model, "ee")
    q = np.asarray(robot.home, dtype=float)
    pin.computeAllTerms(model, data, q, np.zeros(5))
    pin.updateFramePlacements(model, data)
    p0, R = data.oMf[fid].translation.copy(), data.oMf[fid].rotation.copy()
    ref = CartesianReference(np.array([0.0, 1.0]), np.stack([p0, p0 + [0.05, 0.0, 0.0]]))
    R0 = pin.exp3(np.array([0.05, 0.0, 0.0])) @ R  # out of reach of the wrist's 5 joints
    refs = RunReferences("ee", fid, ref, R0, q, orientation=orientation)
    ctrl = TTCController(ControllerContext(model, data, robot, DT), refs, TTCOptions())
    assert ctrl.stacks[0] == (("T_ee.p", "T_ee.R") if orientation == "lower" else ("T_ee",))
    ctrl.step(0.0, q, np.zeros(5))  # at p_ref: T_ee.p's velocity is v_ref, the table's first
    qdot = ctrl.telemetry()["qdot_cmd"]
    J = pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
    assert np.all(np.abs(qdot) < robot.v_max)  # within the joint speed limits (not scaled)
    miss = float(np.linalg.norm(J[:3] @ qdot - ref.table[1][0]))  # m/s
    if orientation == "lower":
        assert miss < 1e-9, miss
    else:
        assert miss > 0.1, miss
    w = J[3:] @ qdot  # the orientation turns toward R0 either way
    assert float(w @ pin.log3(R0 @ R.T)) > 0.0


def test_orientation_option_is_validated() -> None:
    """``orientation`` takes auto, lower or pose."""
    with pytest.raises(InputError, match="orientation"):
        TTCOptions.from_mapping({"orientation": "first"})
    assert TTCOptions.from_mapping({"orientation": "pose"}).orientation == "pose"


@pytest.mark.parametrize("orientation", ["lower", "pose"])
def test_the_orientation_yields_first_to_the_joint_speed_limits(orientation: str) -> None:
    """The LWR on a 5 cm/s reference with the orientation to hold 1 rad away (K_o e = 20 rad/s,
    beyond every wrist joint's limit): with the orientation below the position the speed-limited
    ``qdot`` still meets the position task exactly (the orientation's part is scaled, ``lower``);
    as one 6-D task the whole ``qdot`` is scaled down uniformly and the position task is missed
    (``pose``). Both stay within the joint speed limits."""
    import pinocchio as pin

    from kinteach.control.interface import ControllerContext
    from kinteach.control.reference import CartesianReference
    from kinteach.control.tasks import POSITION_GAIN
    from kinteach.control.ttc_controller import MAX_TASK_SPEED, TTCController
    from kinteach.robot import load_robot
    from kinteach.sim.controllers import RunReferences

    robot = load_robot("lwr4")
    model, data = robot.pinocchio()
    fid = robot.frame_id(model, "ee")
    q = np.asarray(robot.home, dtype=float)
    pin.computeAllTerms(model, data, q, np.zeros(7))
    pin.updateFramePlacements(model, data)
    p0, R = data.oMf[fid].translation.copy(), data.oMf[fid].rotation.copy()
    ref = CartesianReference(np.array([0.0, 1.0]), np.stack([p0, p0 + [0.05, 0.0, 0.0]]))
    R0 = pin.exp3(np.array([0.0, 1.0, 0.0])) @ R
    refs = RunReferences("ee", fid, ref, R0, q, orientation=orientation)
    ctrl = TTCController(ControllerContext(model, data, robot, DT), refs, TTCOptions())
    k = 200  # t = 0.2 s: the reference moves and leads the frame
    ctrl.step(k * DT, q, np.zeros(7))
    qdot = ctrl.telemetry()["qdot_cmd"]
    assert np.all(np.abs(qdot) <= robot.v_max * (1 + 1e-12))
    assert np.abs(qdot / robot.v_max).max() > 0.999  # the limit is reached
    J = pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
    P, V, _ = ref.table
    e = P[k] - p0
    e *= min(1.0, MAX_TASK_SPEED / POSITION_GAIN / float(np.linalg.norm(e)))  # the clip
    xdot_p = V[k] + POSITION_GAIN * e  # T_ee.p's velocity, m/s
    assert float(np.linalg.norm(xdot_p)) > 0.05
    miss = float(np.linalg.norm(J[:3] @ qdot - xdot_p))  # m/s
    if orientation == "lower":
        assert miss < 1e-9, miss
    else:
        assert miss > 1e-3, miss


def test_the_split_modules_keep_every_old_name_importable() -> None:
    """``ttc_controller`` re-exports the names it defined before it was split (callers such as
    ``kinteach.sim.config`` and the tests import them from there), and they are the parts'
    own objects, not copies."""
    from kinteach.control import ttc_controller, ttc_law, ttc_options

    for name in ttc_controller.__all__:
        assert hasattr(ttc_controller, name), name
    assert ttc_controller.TTCOptions is ttc_options.TTCOptions
    assert ttc_controller.LIMIT_BRAKE_S is ttc_law.LIMIT_BRAKE_S
    assert ttc_controller.push_row is ttc_law.push_row
