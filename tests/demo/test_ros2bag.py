"""ROS 2 bags (MCAP + CDR) as demonstrations: a recorded-style bag of kinteach's own run, in
ROS 2 message types, read by topic and learned end to end.

``demos/ros2/lwr4_pick.mcap`` is the bag this test writes: ``/joint_states``
(``sensor_msgs/msg/JointState``, 100 Hz) of the LWR running ``primitives/pick.json`` under joint
position control. The test rewrites it in a temporary folder and checks the shipped one holds
the same messages.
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

    def joint_state(self, t, names, q, qd, tau) -> None:  # noqa: ANN001
        self.names = tuple(names)
        self.t.append(t)
        self.q.append(np.array(q, dtype=float))
        self.qd.append(np.array(qd, dtype=float))
        self.tau.append(np.array(tau, dtype=float))

    def __getattr__(self, name: str):  # noqa: ANN204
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
def bag(tmp_path_factory) -> tuple[Path, dict]:  # noqa: ANN001
    p = tmp_path_factory.mktemp("bag") / "lwr4_pick.mcap"
    return p, write_example_bag(p)


def test_bag_is_a_ros2_bag_read_by_topic(bag) -> None:  # noqa: ANN001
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


def test_joint_states_become_the_ee_demo_by_fk(bag) -> None:  # noqa: ANN001
    """With --robot lwr4 --frame ee the bag's joint states become the ee positions the run
    itself logged (same model: <= 1e-9 m)."""
    from kinteach.demo.sources import read_sources

    p, taught = bag
    (d,), frame = read_sources([p], topic="/joint_states", robot="lwr4", frame="ee")
    assert frame == "ee" and d.columns == ("x", "y", "z")
    P = np.array(taught["positions"])
    assert np.abs(d.data - P[: len(d.data)]).max() <= FK_TOL_M


def test_learn_from_the_bag_end_to_end(bag, tmp_path: Path) -> None:  # noqa: ANN001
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


def test_shipped_bag_holds_what_the_test_writes(bag) -> None:  # noqa: ANN001
    """demos/ros2/lwr4_pick.mcap decodes to the same joint states as the bag written here."""
    from kinteach.demo.ros2bag import read_ros2_bag

    p, _ = bag
    a, b = read_ros2_bag(SHIPPED, "/joint_states"), read_ros2_bag(p, "/joint_states")
    assert a.columns == b.columns and np.array_equal(a.t, b.t)
    assert np.abs(a.data - b.data).max() <= 1e-12
