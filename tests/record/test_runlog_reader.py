"""RunLog and read_run_demo: every topic round-trips; bad files are InputErrors."""

from __future__ import annotations

import io
import math
from pathlib import Path

import numpy as np
import pytest
from runlog_fixture import DT, META, NAMES, PUSH, STEPS, URDF, write_run, write_steps

from kinteach.errors import InputError
from kinteach.record import RunLog, RunLogWriter, read_run_demo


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
    with RunLogWriter(p) as w:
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
        RunLogWriter(p).close()
        RunLog.open(p).series("/ttc")


def test_killed_writer_reads_as_truncated(tmp_path: Path) -> None:
    """A writer that never closed (killed while streaming to a pipe) leaves a file that still
    opens, with status "truncated", its metadata, and the messages of its complete chunks."""
    buf = io.BytesIO()
    w = RunLogWriter(buf, metadata=META)
    write_steps(w, 1500)  # ~2 MB of messages: at least one complete 1 MiB chunk
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(buf.getvalue())
    log = RunLog.open(cut)
    assert log.status == "truncated" and log.metadata["robot"] == "lwr4"
    n = log.topic_counts()["/joint_state"]
    assert 0 < n < 1500
    s = log.series("/joint_state")
    np.testing.assert_array_equal(s["q"], expected_q(np.array([k * DT for k in range(n)])))
