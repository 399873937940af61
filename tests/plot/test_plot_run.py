"""Tests of kinteach.plot.run: pictures of run logs written through RunLogWriter."""

from __future__ import annotations

import struct

import numpy as np
import pytest

from kinteach.errors import InputError
from kinteach.plot import plot_run
from kinteach.plot.figure import STRIP, figure_size_px

RATE_HZ = 100.0  # a short, coarsely sampled log keeps the test fast
DURATION_S = 6.0
CONTACT = (2.0, 4.0)  # s: the teacher pushes the end effector in this interval


def write_log(path, *, full: bool = True) -> None:
    """A synthetic run: ee follows a reference with a lag; a push in CONTACT deflects it; TTC
    moves from T1 to T3 and back; the tube radius shrinks over time."""
    from kinteach.record import open_run_log

    meta = {"robot": "lwr4", "frame": "ee", "controller": "ttc"}
    with open_run_log(str(path), metadata=meta) as w:
        for i in range(int(DURATION_S * RATE_HZ) + 1):
            t = i / RATE_HZ
            ref = np.array([-0.4 - 0.03 * t, 0.1 * np.sin(t), 0.2])
            push = CONTACT[0] <= t < CONTACT[1]
            f = np.array([0.0, 20.0, 0.0]) if push else np.zeros(3)
            pos = ref + (0.02 * f / 20.0) + 0.001 * np.sin(3 * t)
            elbow = np.array([-0.1, 0.0, 0.6 + 0.01 * t])
            w.frames(
                t,
                {
                    "ee": (pos, [1, 0, 0, 0], ref, [1, 0, 0, 0]),
                    "elbow": (elbow, [1, 0, 0, 0], None, None),
                },
            )
            if not full:
                continue
            w.wrench(
                t,
                applied=[{"frame": "ee", "point": [0, 0, 0], "force": f}],
                tau_ext_est=np.zeros(7),
                f_est=0.9 * f + 0.3,
                contact_link="link_7",
            )
            w.interaction(t, "ee", push, float(np.linalg.norm(f)))
            wt = np.array([0.0, 0.0, 1.0]) if push else np.array([1.0, 0.0, 0.0])
            w.ttc(t, "T3" if push else "T1", wt)
            w.tube(t, "ee", float(np.linalg.norm(pos - ref)), 0.03 - 0.003 * t, None, None)


@pytest.fixture(scope="module")
def full_log(tmp_path_factory):
    path = tmp_path_factory.mktemp("run") / "run.mcap"
    write_log(path)
    return path


def test_run_png_size_and_determinism(tmp_path, full_log):
    """A log with all topics gives five stacked strips; drawing it twice gives the same bytes."""
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    plot_run(full_log, a)
    plot_run(full_log, b)
    data = a.read_bytes()
    assert struct.unpack(">II", data[16:24]) == figure_size_px(5, 1, STRIP)
    assert data == b.read_bytes()


def _drawn(monkeypatch, log, out):
    """The figure plot_run saves (captured on its way to the PNG file)."""
    import kinteach.plot.run as plot_module

    figs = []
    save = plot_module.save_png

    def keep(fig, path, *, force):
        figs.append(fig)
        save(fig, path, force=force)

    monkeypatch.setattr(plot_module, "save_png", keep)
    plot_run(log, out)
    (fig,) = figs
    return fig


def _line(ax, label):
    (line,) = [ln for ln in ax.get_lines() if ln.get_label() == label]
    return np.asarray(line.get_xdata(), dtype=float), np.asarray(line.get_ydata(), dtype=float)


def test_each_strip_draws_the_logged_series(tmp_path, full_log, monkeypatch):
    """The strips' lines are the log's numbers: ee positions and references, the error norm
    in mm, the applied force (20 N during the push, 0 outside), TTC's weight of T3 (1 during
    the push) and the tube's deviation and radius in mm; the push is shaded in every strip."""
    from kinteach.record import RunLog

    fig = _drawn(monkeypatch, full_log, tmp_path / "p.png")
    tracking, error, force, ttc, tube = fig.axes[:5]
    t, pos, ref = RunLog.open(full_log).frame_trajectory("ee")
    for k, axis in enumerate("xyz"):
        np.testing.assert_array_equal(_line(tracking, axis)[1], pos[:, k])
        np.testing.assert_array_equal(_line(tracking, f"{axis} ref")[1], ref[:, k])
    np.testing.assert_allclose(
        _line(error, "ee |error|")[1], 1e3 * np.linalg.norm(pos - ref, axis=1), rtol=1e-12
    )
    push = (t >= CONTACT[0]) & (t < CONTACT[1])
    tf, fa = _line(force, "applied (ground truth)")
    np.testing.assert_array_equal(tf, t)
    np.testing.assert_allclose(fa, np.where(push, 20.0, 0.0), atol=1e-12)
    np.testing.assert_array_equal(_line(ttc, "w3 (T3)")[1], push.astype(float))
    np.testing.assert_allclose(_line(tube, "ee radius")[1], 1e3 * (0.03 - 0.003 * t), rtol=1e-9)
    assert all(ax.patches or ax.collections for ax in (tracking, error, force, ttc, tube))


def test_different_runs_give_different_pictures(tmp_path, full_log):
    """The picture depends on the data (a blank or constant figure would not)."""
    other = tmp_path / "o.mcap"
    write_log(other, full=False)
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    plot_run(full_log, a)
    plot_run(other, b)
    assert a.read_bytes() != b.read_bytes()


def test_frames_only_log_has_two_strips(tmp_path):
    """Without /wrench, /ttc and /tube only tracking and error are drawn."""
    log, out = tmp_path / "f.mcap", tmp_path / "f.png"
    write_log(log, full=False)
    plot_run(log, out)
    assert struct.unpack(">II", out.read_bytes()[16:24]) == figure_size_px(2, 1, STRIP)


def test_not_a_run_log(tmp_path):
    """A file that is not an MCAP run log is an InputError and no picture is written."""
    bad, out = tmp_path / "bad.mcap", tmp_path / "x.png"
    bad.write_bytes(b"not mcap")
    with pytest.raises(InputError):
        plot_run(bad, out)
    assert not out.exists()
