"""BackgroundRunLogWriter: the synchronous writer's bytes, back-pressure, interruption, failure."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
from runlog_fixture import META, URDF, write_run, write_steps

from kinteach import native
from kinteach.record import RunLog, RunLogWriter, open_run_log
from kinteach.record.background import BackgroundRunLogWriter

NAMES = [f"a{i}" for i in range(1, 8)]
WAIT_S = 20.0  # generous bound for a log process to finish on a loaded 2-core machine


def _odd_calls(w: RunLogWriter) -> None:
    """Calls that leave the fast paths or hit their edge cases (non-finite, None, odd types)."""
    nan, inf = math.nan, math.inf
    w.joint_state(0.5, NAMES, [nan] * 7, np.arange(7), [inf] * 7)
    w.frames(
        0.5,
        {
            "ee": ((nan, 0, 0), (1, 0, 0, 0), (0, 0, 0), None),
            "z%": ((0, 0, 0), (1, 0, 0, 0), None, (1, 0, 0, 0)),
        },
    )
    w.transforms_xyzquat(
        0.5, "world", ["l1", "l2"], [[0, 0, 0, 0, 0, 0, 1], [nan, 0, 0, 0, 0, 0, 1]]
    )
    w.wrench(
        0.5,
        applied=[{"frame": "ee", "point": [0, 0, 0], "force": [1, 2, 3], "label": "guide"}],
        tau_ext_est=None,
        f_est=None,
        contact_link=None,
    )
    w.wrench(0.5, applied=[], tau_ext_est=[nan] * 7, f_est=[inf, 0, 0], contact_link="link_7")
    w.interaction(0.5, "ee", np.bool_(True), np.float64(7.5))
    w.ttc(0.5, 3, [0.2, 0.8])  # a definition that is not a string: dumps' path
    w.ttc(0.5, "T2", [nan, 1.0])
    w.tube(0.5, "ee", 0.01, 0.02, None, None)
    w.tube(0.5, "ee", np.float64(0.01), 0.02, 0.3, None)
    w.message("/custom", 0.5, {"x": [1, 2.5, None], "s": "é"})
    w.transforms(0.5, "world", {"b": ((0, 0, 0), (1, 0, 0, 0))})
    # the loop's flat fast paths: a changed layout, NaN, a label, no estimate
    w.frames_flat(0.6, (("ee", 3, 4, 3, -1),), [0.1, 0.2, 0.3, 1, 0, 0, 0, 0.1, 0.2, nan])
    w.frames_flat(0.6, (("a", 3, 4, -1, 4), ("ee", 3, 4, -1, -1)), [0.0] * 18)
    w.wrench_flat(0.6, (("ee", "push", 3, 3),), [1, 2, 3, 0, 0, 0, *[0.5] * 7, 1, 1, 1], 7, 3, "l7")
    w.wrench_flat(0.6, (), [], -1, -1, None)
    w.tubes(0.6, [("ee", 0.01, 0.02, None, None), ("ee", 0.01, 0.02, 0.3, 0.4)])
    R = np.asfortranarray([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    views = ((np.array([0.1, 0.2, 0.3]), R), (np.zeros(3), np.eye(3)))
    lay = (("a", 3, 4, 3, 4), ("b", 3, 4, -1, -1))
    if native.kernels() is not None:  # frames_views packs with the C kernels
        w.frames_views(0.7, lay, views, ([0.1, 0.2, 0.25], None), (np.eye(3), None))
    w.tubes(0.6, [("x", nan, 1.0, None, 0.5), ("ee", np.float64(0.01), 0.02, None, None)])


def _write(path: Path, *, background: bool) -> None:
    with open_run_log(path, metadata=META, urdf_text=URDF, background=background) as w:
        assert isinstance(w, BackgroundRunLogWriter) == background
        write_steps(w, 120)
        _odd_calls(w)
        w.summary({"status": "ok", "x": [1.5, math.nan]})


@pytest.fixture(params=["process", "spawned process", "in-process"])
def where(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> str:
    """Every way a BackgroundRunLogWriter writes: from its log process (started at once; a fork
    of this one, or a new interpreter with KINTEACH_LOG_PROCESS=spawn) and, for a log that
    closes below START_BYTES, by replaying the records in this process."""
    import kinteach.record.producer as bgmod

    if request.param != "in-process":
        monkeypatch.setattr(bgmod, "START_BYTES", 0)
    if request.param == "spawned process":
        monkeypatch.setenv("KINTEACH_LOG_PROCESS", "spawn")
    return request.param


def test_same_bytes_as_the_synchronous_writer(tmp_path: Path, where: str) -> None:
    """Every topic, fast path and fallback, gives the synchronous writer's bytes."""
    a, b = tmp_path / "sync.mcap", tmp_path / "bg.mcap"
    _write(a, background=False)
    _write(b, background=True)
    assert a.read_bytes() == b.read_bytes()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bg.mcap", "sync.mcap"]  # no temp


def test_a_real_run_gives_the_same_bytes(tmp_path: Path, where: str) -> None:
    """A closed-loop LWR run (impedance, 20 N push, 0.6 s) logs the same bytes both ways."""
    from kinteach.hmm import learn
    from kinteach.primitive import Primitive
    from kinteach.sim.config import RunConfig
    from kinteach.sim.loop import simulate
    from kinteach.sim.setup import prepare

    t = np.arange(0.0, 0.5 + 1e-9, 0.01)
    h = 10 * (t / 0.5) ** 3 - 15 * (t / 0.5) ** 4 + 6 * (t / 0.5) ** 5
    import pinocchio as pin

    from kinteach.robot import load_robot

    robot = load_robot("lwr4")
    pm, pd = robot.pinocchio()
    pin.framesForwardKinematics(pm, pd, robot.home)
    p0 = pd.oMf[robot.frame_id(pm, "ee")].translation.copy()  # (3,) home position [m]
    rng = np.random.default_rng(0)
    seqs = [
        (t, p0 + h[:, None] * [0.03, 0.0, -0.02] + 1e-4 * rng.standard_normal((t.size, 3)))
        for _ in range(3)
    ]
    model, _ = learn(seqs, 3, rng=np.random.default_rng(0))
    prim = Primitive(model, ("x", "y", "z"), frame="ee", name="line")
    script = tmp_path / "push.toml"
    script.write_text(
        'name = "push"\n[[force]]\nframe = "ee"\nstart = 0.2\n'
        "direction = [0.0, 0.0, -1.0]\nmagnitude = 20.0\n"
    )
    files = {}
    for bg in (False, True):
        setup = prepare(
            RunConfig("lwr4", prim, controller="impedance", teach_script=script, duration=0.6)
        )
        files[bg] = tmp_path / f"run_{bg}.mcap"
        with open_run_log(
            files[bg], metadata=setup.metadata, urdf_text=setup.robot.urdf_text, background=bg
        ) as log:
            simulate(setup, log)
    assert files[False].read_bytes() == files[True].read_bytes()
    assert RunLog.open(files[True]).status == "ok"


def test_switches(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Paths go to a log process; KINTEACH_LOG_WRITER=sync, background=False and streams
    ('-' and binary streams) stay synchronous."""
    import io

    with open_run_log(tmp_path / "a.mcap") as w:
        assert type(w) is BackgroundRunLogWriter
    with open_run_log(io.BytesIO()) as w:
        assert type(w) is RunLogWriter
    with open_run_log(tmp_path / "b.mcap", background=False) as w:
        assert type(w) is RunLogWriter
    monkeypatch.setenv("KINTEACH_LOG_WRITER", "sync")
    with open_run_log(tmp_path / "c.mcap") as w:
        assert type(w) is RunLogWriter
    assert all(RunLog.open(tmp_path / n).status == "ok" for n in ("a.mcap", "b.mcap", "c.mcap"))


def test_back_pressure_and_ctrl_c_while_waiting(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """With a small ring and the log process stopped, the writer waits for space; a Ctrl-C
    while it waits loses nothing: after SIGCONT the log holds every message, in order."""
    import kinteach.record.producer as bgmod
    import kinteach.record.ring as ringmod

    monkeypatch.setattr(ringmod, "CAPACITY", 64 << 10)
    monkeypatch.setattr(bgmod, "create_backing", lambda: ringmod.create_backing(64 << 10))
    monkeypatch.setattr(bgmod, "FLUSH_BYTES", 4096)
    path = tmp_path / "bp.mcap"
    w = open_run_log(path, metadata=META)
    w._start_process()
    os.kill(w._proc.pid, signal.SIGSTOP)
    calls = {"n": 0}

    def alive() -> None:  # the 3rd wait for space is "interrupted by the user"
        calls["n"] += 1
        if calls["n"] == 3:
            raise KeyboardInterrupt

    monkeypatch.setattr(w, "_alive", alive)
    written = 0
    with pytest.raises(KeyboardInterrupt):
        for k in range(100_000):
            w.joint_state(k * 1e-3, NAMES, np.full(7, k * 1.0), np.zeros(7), np.zeros(7))
            written += 1
    assert calls["n"] == 3 and written < 100_000  # it waited: memory stayed bounded
    os.kill(w._proc.pid, signal.SIGCONT)
    w.close("interrupted")
    log = RunLog.open(path)
    assert log.status == "interrupted"
    q0 = log.series("/joint_state")["q"][:, 0]
    assert q0.tolist() == [float(k) for k in range(written + 1)][: len(q0)]
    assert len(q0) in (written, written + 1)  # the interrupted call may or may not have landed


def test_parent_killed_log_process_writes_nothing(tmp_path: Path) -> None:
    """A producer killed by SIGKILL: the log process deletes the temp file and exits without
    writing the log (nothing appears after its parent is gone, so a clean-up that follows the
    kill never races a late file), and it does not outlive the producer."""
    path = tmp_path / "killed.mcap"
    code = textwrap.dedent(f"""
        import os, signal, numpy as np
        from kinteach.record import open_run_log
        w = open_run_log({str(path)!r}, metadata={{"robot": "x"}})
        for k in range(2000):
            w.joint_state(k * 1e-2, ["a"], [1.0], [0.0], [0.0])
        w._start_process()
        w._flush()
        print(w._proc.pid, flush=True)
        os.kill(os.getpid(), signal.SIGKILL)
    """)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == -signal.SIGKILL, r.stderr
    child = int(r.stdout.split()[0])
    deadline = time.monotonic() + WAIT_S
    while time.monotonic() < deadline:
        try:
            os.kill(child, 0)
        except ProcessLookupError:
            break
        time.sleep(0.05)
    else:
        pytest.fail("the log process outlived its producer")
    time.sleep(0.2)  # a late writer would show up here
    assert list(tmp_path.iterdir()) == []


def test_a_dead_log_process_is_an_error_and_leaves_nothing(tmp_path: Path) -> None:
    """The log process killed mid-run: close raises and neither the file nor a temp remains."""
    path = tmp_path / "dead.mcap"
    w = open_run_log(path, metadata=META)
    w.joint_state(0.0, NAMES, np.zeros(7), np.zeros(7), np.zeros(7))
    w._start_process()
    w._flush()
    os.kill(w._proc.pid, signal.SIGKILL)
    w._proc.wait()
    with pytest.raises(RuntimeError, match="log process"):
        w.close()
    assert list(tmp_path.iterdir()) == []


def test_short_logs_need_no_process(tmp_path: Path) -> None:
    """A log closed below START_BYTES never starts a log process; an abort leaves nothing."""
    with open_run_log(tmp_path / "s.mcap", metadata=META) as w:
        write_steps(w, 5)
        assert w._proc is None
    assert RunLog.open(tmp_path / "s.mcap").status == "ok"
    w = open_run_log(tmp_path / "gone.mcap", metadata=META)
    w.abort()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.mcap"]


def test_reproducible_across_runs(tmp_path: Path) -> None:
    """Two background writes of the reference run are byte-identical."""
    a, b = tmp_path / "a.mcap", tmp_path / "b.mcap"
    write_run(a)
    write_run(b)
    assert a.read_bytes() == b.read_bytes()


def test_names_changed_in_place_are_seen(tmp_path: Path, where: str) -> None:
    """A names list (joints, /tf links) changed between calls is written as it is then, as the
    synchronous writer writes it (the fast paths do not trust a list's identity)."""

    def calls(w: RunLogWriter) -> None:
        names, links = ["a", "b"], ["l1"]
        for k in range(3):
            w.joint_state(k * 0.1, names, [1.0, 2.0], [0.0, 0.0], [0.0, 0.0])
            w.transforms_xyzquat(k * 0.1, "world", links, [[0, 0, 0, 0, 0, 0, 1]])
            names[0] = f"a{k}"
            links[0] = f"l{k}"

    for bg in (False, True):
        with open_run_log(tmp_path / f"{bg}.mcap", background=bg) as w:
            calls(w)
    assert (tmp_path / "False.mcap").read_bytes() == (tmp_path / "True.mcap").read_bytes()


def test_flat_fast_paths_equal_the_dict_calls(tmp_path: Path) -> None:
    """frames_flat / wrench_flat write exactly what frames / wrench write for the same values,
    and refuse a layout that does not match the values' count."""
    a, b = tmp_path / "dict.mcap", tmp_path / "flat.mcap"
    pos, quat, ref, rq = [0.1, 0.2, 0.3], [1.0, 0.0, 0.0, 0.0], [0.1, 0.2, 0.25], (0.0, 1.0, 0, 0)
    tau, f = [0.5] * 7, [1.0, -2.0, 3.0]
    with open_run_log(a, metadata=META, urdf_text=URDF, background=False) as w:
        for k in range(3):
            w.frames(k * 0.01, {"ee": (pos, quat, ref, rq), "base": (pos, quat, None, None)})
            w.wrench(k * 0.01, applied=[{"frame": "ee", "point": pos, "force": f}],
                     tau_ext_est=tau, f_est=f, contact_link="link_7")  # fmt: skip
    with open_run_log(b, metadata=META, urdf_text=URDF, background=True) as w:
        layout = (("base", 3, 4, -1, -1), ("ee", 3, 4, 3, 4))
        for k in range(3):
            w.frames_flat(k * 0.01, layout, [*pos, *quat, *pos, *quat, *ref, *rq])
            w.wrench_flat(k * 0.01, (("ee", None, 3, 3),), [*f, *pos, *tau, *f], 7, 3, "link_7")
        with pytest.raises(ValueError, match="layout holds"):
            w.frames_flat(0.1, layout, [0.0] * 5)
    assert a.read_bytes() == b.read_bytes()


def test_a_signal_while_the_log_process_starts_still_leaves_a_readable_log(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """An interrupt that lands inside the log process's start (after the temp file was handed
    over, before the process exists; seen as 'ValueError: negative file descriptor' from the
    close of an experiment run under SIGTERM) leaves the writer able to finish here: the log
    is written with status interrupted, no temp file stays."""
    import kinteach.record.producer as bgmod

    monkeypatch.setattr(bgmod, "START_BYTES", 0)

    def cut(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(bgmod, "start_log_process", cut)
    path = tmp_path / "r.mcap"
    w = open_run_log(path, metadata=META, urdf_text=URDF, background=True)
    with pytest.raises(KeyboardInterrupt):
        write_steps(w, 50)
    w.close("interrupted")
    assert RunLog.open(path).status == "interrupted"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.mcap"]
