"""ROS 2 bags (MCAP + CDR) as demonstrations: a recorded-style bag of kinteach's own run, in
ROS 2 message types, read by topic and learned end to end.

``demos/ros2/lwr4_pick.mcap`` is the bag this test writes: ``/joint_states``
(``sensor_msgs/msg/JointState``, 100 Hz) of the LWR running ``primitives/pick.json`` under joint
position control. The tests write such a bag in a temporary folder and learn from it; ``python
tests/demo/test_ros2bag.py demos/ros2/lwr4_pick.mcap`` rewrites the shipped one.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from kinteach.resources import data_dir

SHIPPED = data_dir("demos") / "ros2" / "lwr4_pick.mcap"
FK_TOL_M = 1e-9  # the bag's FK demo against the run's own logged ee positions (same model)
LEARN_TOL_M = 0.01  # the learned primitive's start and goal within 10 mm of the run's


class _JointStates:
    """A stand-in run log keeping the joint states (and the ee position) of every sample."""

    def __init__(self) -> None:
        self.t, self.q, self.qd, self.tau, self.names = [], [], [], [], ()

    def joint_state(self, t, names, q, qd, tau) -> None:
        self.names = tuple(names)
        self.t.append(t)
        self.q.append(np.array(q, dtype=float))
        self.qd.append(np.array(qd, dtype=float))
        self.tau.append(np.array(tau, dtype=float))

    def __getattr__(self, name: str):
        if name.endswith(("_flat", "_views")):
            raise AttributeError(name)
        return lambda *a, **k: None


def write_example_bag(path: Path) -> dict:
    """Run the LWR on primitives/pick.json (position control) and write its joint states as a
    ROS 2 bag at ``path``; returns the run's taught ee positions."""
    from kinteach.demo.ros2write import write_joint_states_bag
    from kinteach.sim.config import RunConfig
    from kinteach.sim.loop import simulate

    log = _JointStates()
    cfg = RunConfig(
        robot="lwr4", primitive=data_dir("primitives") / "pick.json", controller="position"
    )
    res = simulate(cfg, log)
    write_joint_states_bag(path, np.array(log.t), log.names, np.array(log.q), np.array(log.qd))
    return res.taught


@pytest.fixture(scope="module")
def bag(tmp_path_factory) -> tuple[Path, dict]:
    p = tmp_path_factory.mktemp("bag") / "lwr4_pick.mcap"
    return p, write_example_bag(p)


def test_bag_is_a_ros2_bag_read_by_topic(bag) -> None:
    """The written file is a ROS 2 bag (profile ros2, CDR); its /joint_states topic reads as a
    joint-space demo with the LWR's joints, and an unknown topic names the available ones."""
    from kinteach.demo.ros2bag import is_ros2_bag, read_ros2_bag
    from kinteach.errors import InputError

    p, _ = bag
    assert is_ros2_bag(p)
    d = read_ros2_bag(p, "/joint_states")
    assert d.columns == tuple(f"joint_a{i}" for i in range(1, 8))
    assert d.t[0] == 0.0 and np.allclose(np.diff(d.t), 0.01)
    with pytest.raises(InputError, match=r"no topic '/nope'.*/joint_states \(sensor_msgs"):
        read_ros2_bag(p, "/nope")


def test_joint_states_become_the_ee_demo_by_fk(bag) -> None:
    """With --robot lwr4 --frame ee the bag's joint states become the ee positions the run
    itself logged (same model: <= 1e-9 m)."""
    from kinteach.demo.sources import read_sources

    p, taught = bag
    (d,), frame = read_sources([p], topic="/joint_states", robot="lwr4", frame="ee")
    assert frame == "ee" and d.columns == ("x", "y", "z")
    P = np.array(taught["positions"])
    assert np.abs(d.data - P[: len(d.data)]).max() <= FK_TOL_M


def test_learn_from_the_bag_end_to_end(bag, tmp_path: Path) -> None:
    """``kinteach learn BAG --topic /joint_states --robot lwr4 --frame ee`` writes a Cartesian
    primitive for frame ee whose generated start and goal are within 10 mm of the run's, and
    whose mean stays within 10 mm RMS of the run's path."""
    from click.testing import CliRunner

    from kinteach.cli.main import cli
    from kinteach.hmm import generate
    from kinteach.primitive import load_primitive

    p, taught = bag
    out = tmp_path / "from_bag.json"
    r = CliRunner().invoke(
        cli,
        ["learn", str(p), "--topic", "/joint_states", "--robot", "lwr4", "--frame", "ee",
         "--states", "7", "-o", str(out)],
    )  # fmt: skip
    assert r.exit_code == 0, r.output
    prim = load_primitive(out)
    assert tuple(prim.dims) == ("x", "y", "z") and prim.frame == "ee"
    mean = np.asarray(generate(prim.model, dt=0.01).mean)
    P = np.array(taught["positions"])
    assert np.linalg.norm(mean[0] - P[0]) <= LEARN_TOL_M
    assert np.linalg.norm(mean[-1] - P[-1]) <= LEARN_TOL_M
    k = min(len(mean), len(P))
    assert np.sqrt((np.linalg.norm(mean[:k] - P[:k], axis=1) ** 2).mean()) <= LEARN_TOL_M
    # refine reads the same bag by topic, through the primitive's frame
    out2 = tmp_path / "from_bag.r2.json"
    r = CliRunner().invoke(
        cli,
        ["refine", str(out), str(p), "--topic", "/joint_states", "--robot", "lwr4",
         "--eta", "0.5", "-o", str(out2)],
    )  # fmt: skip
    assert r.exit_code == 0, r.output
    assert load_primitive(out2).revision == 2


def test_shipped_bag_is_such_a_recording() -> None:
    """demos/ros2/lwr4_pick.mcap (written by ``python tests/demo/test_ros2bag.py OUT``, this
    module's ``write_example_bag``) is a ROS 2 bag of the LWR's seven joints at 100 Hz whose
    joint positions stay inside the LWR's limits. (The README's example learns from it.)"""
    from kinteach.demo.ros2bag import is_ros2_bag, read_ros2_bag
    from kinteach.robot import load_robot

    lwr = load_robot("lwr4")
    assert is_ros2_bag(SHIPPED)
    d = read_ros2_bag(SHIPPED, "/joint_states")
    assert d.columns == lwr.joint_names and np.allclose(np.diff(d.t), 0.01)
    Q = d.select(lwr.joint_names).data
    assert np.all(lwr.q_min <= Q) and np.all(lwr.q_max >= Q) and np.ptp(Q, axis=0).max() > 0.1


_SEP = "=" * 80
_TIME = "MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec"
_HEADER = "MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id"
_GEOM = (
    "MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n" + _SEP + "\n"
    "MSG: geometry_msgs/Quaternion\nfloat64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n"
    + _SEP
    + "\nMSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z"
)
TF_MSGDEF = "\n".join(
    [
        "geometry_msgs/TransformStamped[] transforms", _SEP,
        "MSG: geometry_msgs/TransformStamped\nstd_msgs/Header header\nstring child_frame_id\n"
        "Transform transform", _SEP,
        "MSG: geometry_msgs/Transform\nVector3 translation\nQuaternion rotation", _SEP,
        _HEADER, _SEP, _TIME, _SEP, _GEOM,
    ]
)  # fmt: skip
POSE_MSGDEF = "\n".join(
    [
        "std_msgs/Header header\nPose pose", _SEP,
        "MSG: geometry_msgs/Pose\nPoint position\nQuaternion orientation", _SEP,
        _HEADER, _SEP, _TIME, _SEP, _GEOM,
    ]
)  # fmt: skip


def _stamp(ns: int) -> dict:
    return {"sec": ns // 10**9, "nanosec": ns % 10**9}


def _tf(parent: str, child: str, ns: int, xyz, quat=(0.0, 0.0, 0.0, 1.0)) -> dict:
    return {
        "header": {"stamp": _stamp(ns), "frame_id": parent},
        "child_frame_id": child,
        "transform": {
            "translation": dict(zip("xyz", map(float, xyz), strict=True)),
            "rotation": dict(zip("xyzw", map(float, quat), strict=True)),
        },
    }


def test_tf_and_pose_topics(tmp_path: Path) -> None:
    """A /tf topic gives the link's position in the tree's root, through a /tf_static transform
    and a rotated parent (--frame ee=tool); a PoseStamped topic gives its positions; a TF topic
    without a link is refused naming --frame."""
    from mcap_ros2.writer import Writer

    from kinteach.demo.ros2bag import read_ros2_bag
    from kinteach.errors import InputError

    p = tmp_path / "tf.mcap"
    t0 = 1_700_000_000_000_000_000
    yaw90 = (0.0, 0.0, np.sin(np.pi / 4), np.cos(np.pi / 4))  # 90 deg about z
    with open(p, "wb") as f:
        w = Writer(f)
        tf_s = w.register_msgdef("tf2_msgs/msg/TFMessage", TF_MSGDEF)
        pose_s = w.register_msgdef("geometry_msgs/msg/PoseStamped", POSE_MSGDEF)
        w.write_message(
            "/tf_static", tf_s, {"transforms": [_tf("world", "base", t0, (1, 0, 0), yaw90)]},
            log_time=t0,
        )  # fmt: skip
        for k in range(20):
            ns = t0 + k * 10_000_000
            s = 0.01 * k
            w.write_message(
                "/tf", tf_s, {"transforms": [_tf("base", "tool", ns, (s, 0, 0.5))]}, log_time=ns
            )
            w.write_message(
                "/pose", pose_s,
                {"header": {"stamp": _stamp(ns), "frame_id": "world"},
                 "pose": {"position": {"x": s, "y": 2 * s, "z": 0.3},
                          "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}},
                log_time=ns,
            )  # fmt: skip
        w.finish()
    d = read_ros2_bag(p, "/tf", "tool")
    s = 0.01 * np.arange(20)
    expect = np.stack([np.ones(20), s, np.full(20, 0.5)], axis=1)  # base turned 90 deg
    assert d.columns == ("x", "y", "z") and np.allclose(d.data, expect, atol=1e-12)
    assert np.allclose(d.t, s)
    pose = read_ros2_bag(p, "/pose")
    assert np.allclose(pose.data[:, 1], 2 * s)
    with pytest.raises(InputError, match="--frame ee=LINK"):
        read_ros2_bag(p, "/tf")


if __name__ == "__main__":
    import sys

    write_example_bag(Path(sys.argv[1]))
