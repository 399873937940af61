"""Runs on named robots of example-robot-data: every controller tracks a reachable primitive,
a 10 N push is estimated, an unreachable primitive is refused before the run.

The primitive is learned from four synthetic demonstrations starting at the robot's home ee
position: a 4.3 cm move over 3 s (a gentle hand-guided motion). Skipped without example-robot-data.
"""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest

from kinteach.robot.catalog import package_root

NAMED = ("panda", "ur5", "talos_left_arm", "tiago")
TRACK_TOL_M = 3e-3  # the bound for a reachable primitive, every controller
PUSH_N = 10.0
PUSH_REL_TOL = 0.10  # estimated push within 10 % of the applied 10 N
DURATION_S = 3.5  # the 3 s primitive and 0.5 s of settling

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(package_root() is None, reason="example-robot-data is not installed"),
]


@cache
def _primitive(
    name: str,
    move: tuple[float, float, float] = (0.025, 0.025, -0.025),
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0),
):
    import pinocchio as pin

    from kinteach.demo.types import Demo
    from kinteach.primitive.ops import learn_primitive
    from kinteach.robot import load_robot

    robot = load_robot(name)
    model, data = robot.pinocchio()
    pin.framesForwardKinematics(model, data, robot.home)
    p0 = data.oMf[robot.frame_id(model, "ee")].translation + np.array(offset)
    t = np.arange(0.0, 3.0, 0.01)
    s = 0.5 - 0.5 * np.cos(np.pi * t / 3.0)  # (T,) rest to rest
    demos = [
        Demo(t, p0 + s[:, None] * np.array(move) * (1 + 0.03 * k), ("x", "y", "z"), f"d{k}")
        for k in range(4)
    ]
    return learn_primitive(demos, n_states=4, name=f"{name}_move")[0]


class _Wrenches:
    """A stand-in run log that keeps the estimated force of every logged sample."""

    def __init__(self) -> None:
        self.t: list[float] = []
        self.f: list[np.ndarray] = []

    def wrench(self, t, applied, tau_ext_est, f_est, contact_link) -> None:
        self.t.append(t)
        self.f.append(np.asarray(f_est, dtype=float))

    def __getattr__(self, name: str):
        if name.endswith(("_flat", "_views")):
            raise AttributeError(name)  # the loop's generic (dict) logging path
        return lambda *a, **k: None


def _run(name: str, controller: str, teach=None, primitive=None, log=None):
    from kinteach.sim.config import RunConfig
    from kinteach.sim.loop import simulate

    cfg = RunConfig(
        robot=name,
        primitive=primitive or _primitive(name),
        controller=controller,
        teach_script=teach,
        duration=DURATION_S,
    )
    return simulate(cfg, log)


@pytest.mark.parametrize("controller", ["position", "impedance", "ttc"])
@pytest.mark.parametrize("name", NAMED)
def test_controller_tracks_a_reachable_primitive(name: str, controller: str) -> None:
    """position, impedance and TTC keep the ee within 3 mm of a reachable primitive, with no
    warning (no tracking beyond bound, no phantom contact) and no TTC transition."""
    s = _run(name, controller).summary
    assert s["status"] == "ok"
    assert s["frames"]["ee"]["error_max_m"] <= TRACK_TOL_M, s["frames"]
    assert "warnings" not in s, s.get("warnings")
    if controller == "ttc":
        assert s["ttc"]["transitions"] == [], s["ttc"]["transitions"]


@pytest.mark.parametrize("name", NAMED)
def test_a_10N_push_is_estimated(name: str, tmp_path) -> None:
    """A 10 N step at the ee (0.5-2.5 s) under joint position control is estimated within 10 %
    (mean estimated force norm over 1.0-2.4 s, after the observer settles)."""
    script = tmp_path / "push.toml"
    script.write_text(
        'name = "10 N push"\n[[force]]\nframe = "ee"\nstart = 0.5\nstop = 2.5\n'
        f'direction = [0.0, 0.0, -1.0]\nmagnitude = {PUSH_N}\nprofile = "step"\n'
    )
    log = _Wrenches()
    _run(name, "position", teach=str(script), log=log)
    t, F = np.asarray(log.t), np.asarray(log.f)
    f = np.linalg.norm(F[(t > 1.0) & (t < 2.4)], axis=1).mean()
    assert abs(f - PUSH_N) <= PUSH_REL_TOL * PUSH_N, f


def test_unreachable_primitive_is_refused_before_the_run() -> None:
    """A primitive that leaves the workspace (a 3 m move) is refused by every controller with
    an InputError naming the first unreachable sample and its residual, before any step."""
    from kinteach.errors import InputError

    prim = _primitive("ur5", move=(3.0, 0.0, 0.0))
    for controller in ("position", "impedance", "ttc"):
        with pytest.raises(InputError, match=r"t = \d+\.\d+ s .* not reachable .*residual"):
            _run("ur5", controller, primitive=prim)


def test_reach_is_checked_over_the_part_of_the_path_a_run_drives() -> None:
    """The 3 m move leaves ur5's workspace late in its 3 s (the cosine ramp is slow at first):
    an impedance run of 0.05 s, which never drives that part, is prepared; a run of the whole
    path is refused (the check reads the path up to the run's duration; the position
    controller's joint reference covers the whole path and checks it all)."""
    from kinteach.errors import InputError
    from kinteach.sim.config import RunConfig
    from kinteach.sim.setup import prepare

    prim = _primitive("ur5", move=(3.0, 0.0, 0.0))
    prepare(RunConfig(robot="ur5", primitive=prim, controller="impedance", duration=0.05))
    with pytest.raises(InputError, match=r"t = \d+\.\d+ s .* not reachable"):
        prepare(RunConfig(robot="ur5", primitive=prim, controller="impedance", duration=3.0))


def test_position_first_on_a_five_dof_arm(tmp_path) -> None:
    """A UR5 with wrist_2 locked (5 DoF) cannot reach a start 5 cm from home's ee with home's
    orientation: the start IK falls back to position first (orientation below it), and
    position, impedance and TTC then track the move within 3 mm. The URDF lives outside
    example-robot-data, so its meshes resolve through package_dirs."""
    import pinocchio as pin

    from kinteach.control.ik import solve_ik
    from kinteach.errors import InputError
    from kinteach.robot import load_robot
    from kinteach.robot.lock import lock_joints
    from kinteach.sim.config import RunConfig
    from kinteach.sim.loop import simulate

    ur5 = load_robot("ur5")
    k = ur5.joint_names.index("wrist_2_joint")
    text = lock_joints(ur5.urdf_text, {"wrist_2_joint": float(ur5.home[k])}, ur5.urdf_path)
    urdf = tmp_path / "ur5_5dof.urdf"
    urdf.write_text(text)
    dirs = {"example-robot-data": str(package_root())}
    home = dict(zip(ur5.joint_names, ur5.home.tolist(), strict=True))
    del home["wrist_2_joint"]
    (tmp_path / "robot.toml").write_text(
        '[frames]\nee = "tool0"\n[home]\n' + "".join(f"{n} = {v!r}\n" for n, v in home.items())
    )
    five = load_robot(str(urdf), package_dirs=dirs)
    assert five.nq == 5
    prim = _primitive("ur5", offset=(0.05, 0.0, 0.0))
    model, data = five.pinocchio()
    fid = five.frame_id(model, "ee")
    pin.framesForwardKinematics(model, data, five.home)
    with pytest.raises(InputError, match="not reachable"):  # the 6-D start: out of reach
        solve_ik(model, fid, _start(prim), data.oMf[fid].rotation.copy(), five.home,
                 five.q_min, five.q_max)  # fmt: skip
    for controller in ("position", "impedance", "ttc"):
        cfg = RunConfig(robot=str(urdf), primitive=prim, controller=controller,
                        duration=DURATION_S, package_dirs=dirs)  # fmt: skip
        s = simulate(cfg).summary
        assert s["status"] == "ok", controller
        assert s["frames"]["ee"]["error_max_m"] <= TRACK_TOL_M, (controller, s["frames"])


def _start(prim) -> np.ndarray:
    from kinteach.hmm import generate

    return np.asarray(generate(prim.model, dt=0.01).mean[0], dtype=float)
