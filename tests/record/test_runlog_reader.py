"""RunLog and read_run_demo: every topic round-trips; bad files are InputErrors."""

from __future__ import annotations

import io
import math
from pathlib import Path

import numpy as np
import pytest
from runlog_fixture import DT, META, NAMES, PUSH, STEPS, URDF, write_run, write_steps

from kinteach.errors import InputError
from kinteach.record import RunLog, open_run_log, read_run_demo


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    p = tmp_path_factory.mktemp("run") / "run.mcap"
    write_run(p)
    return p


def expected_q(t: np.ndarray) -> np.ndarray:
    """q of the reference run at times t (bit-exact when t = k * DT as written)."""
    return np.sin(t[:, None] + np.arange(7.0))  # (T, 7)


def test_records_round_trip(run: Path) -> None:
    """Metadata, status, summary, URDF and topic counts read back as written."""
    log = RunLog.open(run)
    assert log.metadata["robot"] == "lwr4" and log.metadata["format"] == "kinteach.runlog"
    assert {k: log.metadata[k] for k in META} == META
    assert log.status == "ok"
    assert log.summary == {"status": "ok", "steps": STEPS, "frames": {"ee": {"error_max_m": 0.01}}}
    assert log.urdf_text == URDF
    assert log.end_time == pytest.approx((STEPS - 1) * DT)
    counts = log.topic_counts()
    for topic in ("/joint_state", "/frames", "/tf", "/wrench", "/ttc", "/tube", "/custom"):
        assert counts[topic] == STEPS
    assert counts["/interaction"] == 2 * STEPS and counts["/robot_description"] == 1


def test_joint_state_series_exact(run: Path) -> None:
    """q, qd, tau come back bit-identical (repr floats) with t = k dt."""
    s = RunLog.open(run).series("/joint_state")
    t = np.arange(STEPS) * DT
    np.testing.assert_allclose(s["t"], t, rtol=0, atol=1e-15)
    q = expected_q(np.array([k * DT for k in range(STEPS)]))
    np.testing.assert_array_equal(s["q"], q)
    np.testing.assert_array_equal(s["qd"], 0.5 * q)
    np.testing.assert_array_equal(s["tau"], -q)
    assert list(s["names"][0]) == NAMES


def test_frames_and_trajectory(run: Path) -> None:
    """frame_trajectory gives pos and ref_pos (NaN where None); error_m = |pos - ref|."""
    log = RunLog.open(run)
    assert log.frame_names() == ["ee", "elbow"]
    t, pos, ref = log.frame_trajectory("ee")
    np.testing.assert_allclose(pos[:, 0], 0.1 * t, atol=1e-15)
    np.testing.assert_allclose(ref - pos, np.tile([0, 0.01, 0], (STEPS, 1)), atol=1e-15)
    _, _, ref_e = log.frame_trajectory("elbow")
    assert np.isnan(ref_e).all()
    s = log.series("/frames")
    np.testing.assert_allclose(s["frames.ee.error_m"], 0.01, atol=1e-15)
    assert np.isnan(s["frames.elbow.error_m"]).all()
    with pytest.raises(InputError, match="no frame 'hand' in /frames; frames: ee, elbow"):
        log.frame_trajectory("hand")


def test_wrench_ttc_tube_interaction_series(run: Path) -> None:
    """Wrench totals and norms, TTC weights, tube rows with nulls, and the interaction mask."""
    log = RunLog.open(run)
    w = log.series("/wrench")
    active = (w["t"] >= PUSH[0] - 1e-12) & (w["t"] < PUSH[1] - 1e-12)
    np.testing.assert_array_equal(w["applied_norm"], np.where(active, 20.0, 0.0))
    np.testing.assert_array_equal(w["applied_total"][:, 1], np.where(active, 20.0, 0.0))
    np.testing.assert_array_equal(w["f_est_norm"], np.where(active, 19.0, 0.0))
    assert w["contact_link"][active][0] == "link4" and w["contact_link"][0] is None
    assert w["tau_ext_est"].shape == (STEPS, 7)
    ttc = log.series("/ttc")
    assert ttc["weights"].shape == (STEPS, 3)
    np.testing.assert_array_equal(ttc["weights"].sum(axis=1), 1.0)
    tube = log.series("/tube", frame="ee")
    assert np.isnan(tube["deviation_r"][1]) and tube["deviation_r"][0] == 0.1
    tm, mask = log.interaction_mask("elbow")
    np.testing.assert_array_equal(mask, active)
    tm_any, mask_any = log.interaction_mask()
    np.testing.assert_array_equal(mask_any, mask)  # ee never active
    assert not log.interaction_mask("ee")[1].any()
    custom = log.series("/custom")
    np.testing.assert_array_equal(custom["k"], np.arange(STEPS))
    assert custom["ok"].dtype == bool


def test_read_run_demo_with_mask(run: Path) -> None:
    """read_run_demo gives the primitive frame's x, y, z with the interaction mask."""
    d = read_run_demo(run)
    assert d.columns == ("x", "y", "z") and d.data.shape == (STEPS, 3)
    np.testing.assert_allclose(d.data[:, 0], 0.1 * d.t, atol=1e-15)
    assert d.mask is not None and d.mask.dtype == bool
    np.testing.assert_array_equal(d.mask, (d.t >= PUSH[0] - 1e-12) & (d.t < PUSH[1] - 1e-12))
    assert d.source == str(run)
    q = read_run_demo(run, "elbow", ("qw", "qx", "z"), interaction_frame="ee")
    np.testing.assert_array_equal(q.data[:, :2], np.tile([0.0, 1.0], (STEPS, 1)))
    assert not q.mask.any()
    with pytest.raises(InputError, match="unknown column 'vx'"):
        read_run_demo(run, columns=("vx",))


def test_nan_is_stored_as_null_and_read_as_nan(tmp_path: Path) -> None:
    """A NaN in a message is stored as JSON null and read back as NaN."""
    p = tmp_path / "n.mcap"
    with open_run_log(p) as w:
        w.joint_state(0.0, ["a", "b"], [math.nan, 1.0], [0.0, math.inf], [0.0, 0.0])
    s = RunLog.open(p).series("/joint_state")
    assert np.isnan(s["q"][0, 0]) and s["q"][0, 1] == 1.0 and np.isnan(s["qd"][0, 1])


def test_bad_files_are_input_errors(tmp_path: Path) -> None:
    """Missing, non-MCAP and non-kinteach MCAP files are InputErrors naming the file."""
    from mcap.writer import Writer

    with pytest.raises(InputError, match="nope.mcap: cannot read"):
        RunLog.open(tmp_path / "nope.mcap")
    txt = tmp_path / "x.mcap"
    txt.write_text("hello")
    with pytest.raises(InputError, match=r"x\.mcap: is not an MCAP file"):
        RunLog.open(txt)
    other = tmp_path / "other.mcap"
    with open(other, "wb") as f:
        w = Writer(f)
        w.start()
        w.finish()
    with pytest.raises(InputError, match="not a kinteach run log"):
        RunLog.open(other)
    with pytest.raises(InputError, match="has no topic '/ttc'"):
        p = tmp_path / "empty.mcap"
        open_run_log(p).close()
        RunLog.open(p).series("/ttc")


def test_killed_writer_reads_as_truncated(tmp_path: Path) -> None:
    """A writer that never closed (killed while streaming to a pipe) leaves a file that still
    opens, with status "truncated", its metadata, and the messages of its complete chunks."""
    buf = io.BytesIO()
    w = open_run_log(buf, metadata=META)
    write_steps(w, 1500)  # ~2 MB of messages: at least one complete 1 MiB chunk
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(buf.getvalue())
    log = RunLog.open(cut)
    assert log.status == "truncated" and log.metadata["robot"] == "lwr4"
    n = log.topic_counts()["/joint_state"]
    assert 0 < n < 1500
    s = log.series("/joint_state")
    np.testing.assert_array_equal(s["q"], expected_q(np.array([k * DT for k in range(n)])))


# --- multi-frame primitives: every frame's position and rotation vector ----------------------

ROTVEC_TOL = 1e-12  # rad: quaternion -> matrix -> rotation vector round trip (float rounding)
MF_STEPS = 200


def _rot(axis: np.ndarray, angle: float) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    return Rotation.from_rotvec(np.asarray(axis, dtype=float) * angle).as_matrix()


def _wxyz(R: np.ndarray) -> list[float]:
    from scipy.spatial.transform import Rotation

    x, y, z, w = Rotation.from_matrix(R).as_quat()
    return [w, x, y, z]


def _mf_primitive(references: dict | None) -> object:
    """A 2-state primitive over ee's pose and elbow's position (dims in a shuffled order)."""
    from kinteach.hmm.model import HMM
    from kinteach.primitive import Primitive
    from kinteach.primitive.frames import frame_dims, with_orientation_reference

    dims = ("elbow.x", "elbow.y", "elbow.z", *frame_dims({"ee": "pose"}))
    D = len(dims)
    means = np.zeros((2, 1, 1 + D))
    means[:, 0, 0] = [0.5, 1.5]  # s
    cov = np.tile(np.diag([0.08] + [0.01] * D), (2, 1, 1, 1))  # (2, 1, 1+D, 1+D)
    model = HMM(
        initial=[1.0, 0.0],
        transition=[[0.99, 0.01], [0.0, 1.0]],
        weights=np.ones((2, 1)),
        means=means,
        covariances=cov,
        dt=DT,
    )
    prim = Primitive(
        model=model,
        dims=dims,
        frame="ee",
        units=("m",) * 6 + ("rad",) * 3,
        name="mf",
        provenance={"command": "test"},
    )
    return with_orientation_reference(prim, references) if references else prim


@pytest.fixture(scope="module")
def mf_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """ee turns about a tilted axis from 0 to 4 rad (through pi: the vector must unwrap),
    elbow moves on a line; the teacher touches ee in [0.5, 0.8) s and elbow in [1.2, 1.5) s."""
    p = tmp_path_factory.mktemp("mf") / "mf.mcap"
    axis = np.array([1.0, 2.0, 2.0]) / 3.0
    with open_run_log(p, metadata=META, urdf_text=URDF) as w:
        for k in range(MF_STEPS):
            t = k * DT
            R = _rot(axis, 4.0 * k / (MF_STEPS - 1))
            w.frames(
                t,
                {
                    "ee": ([0.1 * t, 0.2, 0.3], _wxyz(R), None, None),
                    "elbow": ([0.0, t, 0.5], [1.0, 0.0, 0.0, 0.0], None, None),
                },
            )
            w.interaction(t, "ee", 0.5 <= t < 0.8, 10.0)
            w.interaction(t, "elbow", 1.2 <= t < 1.5, 10.0)
    return p


def test_frames_demo_holds_the_primitive_dims_with_its_references(mf_run: Path) -> None:
    """With a multi-frame primitive, read_run_demo returns exactly its dims in its order:
    positions as logged, orientations as unwrapped rotation vectors relative to the recorded
    R_0 (here R_0 = Rz(0.3): phi = vee(log(R_0^T R)), checked against scipy on each sample)."""
    from scipy.spatial.transform import Rotation

    from kinteach.primitive.frames import unwrap_rotation_vectors

    R0 = _rot([0.0, 0.0, 1.0], 0.3)
    prim = _mf_primitive({"ee": R0})
    d = read_run_demo(mf_run, primitive=prim)
    assert d.columns == prim.dims and d.data.shape == (MF_STEPS, 9)
    t = np.arange(MF_STEPS) * DT
    np.testing.assert_allclose(d.data[:, :3], np.column_stack([0 * t, t, 0 * t + 0.5]), atol=1e-15)
    np.testing.assert_allclose(d.data[:, 3], 0.1 * t, atol=1e-15)
    axis = np.array([1.0, 2.0, 2.0]) / 3.0
    R = np.stack([_rot(axis, 4.0 * k / (MF_STEPS - 1)) for k in range(MF_STEPS)])
    want = unwrap_rotation_vectors(Rotation.from_matrix(R0.T @ R).as_rotvec())
    np.testing.assert_allclose(d.data[:, 6:9], want, atol=ROTVEC_TOL)
    assert np.abs(np.diff(d.data[:, 6:9], axis=0)).max() < 0.1  # continuous through pi


def test_frames_demo_default_reference_is_the_robot_home(mf_run: Path) -> None:
    """A primitive without orientation_reference is read against the orientation of the frame
    at the home of the log's robot (lwr4): phi(0) = vee(log(R_home^T I))."""
    from kinteach.primitive.frames import home_orientations
    from kinteach.robot import load_robot

    R_home = home_orientations(load_robot("lwr4"), ["ee"])["ee"]
    d = read_run_demo(mf_run, primitive=_mf_primitive(None))
    from scipy.spatial.transform import Rotation

    np.testing.assert_allclose(
        d.data[0, 6:9], Rotation.from_matrix(R_home.T).as_rotvec(), atol=ROTVEC_TOL
    )


def test_frames_demo_mask_is_the_union_of_the_frames_interactions(mf_run: Path) -> None:
    """The default mask is True where any frame was touched (ee's and elbow's windows);
    interaction_frame picks one frame's window."""
    prim = _mf_primitive(None)
    t = np.arange(MF_STEPS) * DT + 1e-9
    d = read_run_demo(mf_run, primitive=prim)
    want = ((t >= 0.5) & (t < 0.8)) | ((t >= 1.2) & (t < 1.5))
    np.testing.assert_array_equal(d.mask, want)
    e = read_run_demo(mf_run, primitive=prim, interaction_frame="elbow")
    np.testing.assert_array_equal(e.mask, (t >= 1.2) & (t < 1.5))


def test_frames_demo_refuses_a_frame_the_log_lacks(mf_run: Path) -> None:
    """A primitive frame absent from /frames is an InputError naming the frame and the file."""
    from dataclasses import replace

    prim = _mf_primitive(None)
    bad = replace(prim, dims=tuple(d.replace("elbow", "wrist") for d in prim.dims))
    with pytest.raises(InputError, match=r"mf\.mcap.*no frame 'wrist'"):
        read_run_demo(mf_run, primitive=bad)


def test_read_demo_and_refine_pass_the_primitive_through(mf_run: Path) -> None:
    """read_demo(path, primitive=P) gives the frames demo, and refine_primitive on a run log
    read without the primitive re-reads it for the primitive's dims (kinteach refine P RUN)."""
    from kinteach.demo.readers import read_demo
    from kinteach.primitive.ops import refine_primitive

    prim = _mf_primitive(None)
    d = read_demo(mf_run, primitive=prim)
    assert d.columns == prim.dims
    plain = read_demo(mf_run)
    assert plain.columns == ("x", "y", "z")
    new, rep = refine_primitive(prim, plain, eta=0.5, window="all")
    assert new.dims == prim.dims and new.revision == prim.revision + 1
