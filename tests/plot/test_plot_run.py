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
