"""The loop's logged sample: quaternions of rotations, and the writer paths' agreement."""

from __future__ import annotations

import io

import numpy as np
import pytest

from kinteach.control.orientation import quat_wxyz
from kinteach.sim.config import RunConfig

QUAT_TOL = 1e-12  # Shepperd's method in double precision against Eigen's


@pytest.mark.parametrize(
    ("axis", "angle"),
    [((0.3, -0.5, 0.8), 0.7), ((1, 0, 0), 3.0), ((0, 1, 0), 3.0), ((0, 0, 1), 3.0)],
    ids=["trace>0", "x-pivot", "y-pivot", "z-pivot"],
)
def test_quat_wxyz_is_pinocchios_quaternion(axis, angle) -> None:
    """Each of Shepperd's four branches gives Pinocchio's (Eigen's) unit quaternion, w x y z,
    up to the sign every quaternion shares with its negative."""
    import pinocchio as pin

    u = np.asarray(axis, float) / np.linalg.norm(axis)
    R = pin.exp3(angle * u)
    x, y, z, w = pin.Quaternion(R).coeffs()
    want = np.array([w, x, y, z])
    got = np.array(quat_wxyz(R))
    assert np.linalg.norm(got) == pytest.approx(1.0, abs=QUAT_TOL)
    assert min(np.abs(got - want).max(), np.abs(got + want).max()) < QUAT_TOL


class _DictsOnly:
    """A writer without the flat entry points: the loop takes its ``dicts`` path."""

    def __init__(self, writer) -> None:
        self.writer = writer

    def __getattr__(self, name: str):
        if name in ("frames_flat", "frames_views", "wrench_flat"):
            raise AttributeError(name)
        return getattr(self.writer, name)


def test_flat_and_dict_writers_log_the_same_bytes(moving_primitive, tmp_path) -> None:
    """The same run logged through ``frames_flat``/``wrench_flat`` and through ``frames``/
    ``wrench`` dicts (the numpy forms: both read the poses in Python) gives the same bytes."""
    from kinteach import native
    from kinteach.record.writer import RunLogWriter
    from kinteach.sim.loop import simulate
    from kinteach.sim.setup import prepare

    script = tmp_path / "push.toml"
    script.write_text(
        'name = "push"\n[[force]]\nframe = "ee"\nstart = 0.1\n'
        'direction = [0.0, 0.0, -1.0]\nmagnitude = 10.0\nprofile = "step"\n'
    )
    cfg = RunConfig("lwr4", moving_primitive, controller="impedance", teach_script=script,
                    duration=0.3)  # fmt: skip
    logs = []
    for wrap in (lambda w: w, _DictsOnly):
        buf = io.BytesIO()
        with native.numpy_only():
            setup = prepare(cfg)
            simulate(setup, wrap(RunLogWriter(buf, metadata=setup.metadata)))
        logs.append(buf.getvalue())
    assert len(logs[0]) > 10_000
    assert logs[0] == logs[1]
