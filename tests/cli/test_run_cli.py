"""``kinteach run`` through the CLI: exit codes, JSON summary, log, demo CSV, gates."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from kinteach.cli.main import cli

RUN_S = "0.4"  # s of sim per CLI run: enough for every property below, keeps the suite fast
PUSH = (
    'name = "push"\n[[force]]\nframe = "ee"\nstart = 0.1\ndirection = [0.0, 0.0, -1.0]\n'
    "magnitude = 12.0\n"
)
HUGE = 'name = "huge"\n[[force]]\nframe = "ee"\ndirection = [0.0, 1.0, 0.0]\nmagnitude = 500.0\n'


def invoke(*args: object):
    return CliRunner().invoke(cli, [str(a) for a in args], catch_exceptions=False)


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> dict[str, Path]:
    """A primitive learned by ``kinteach learn`` from 3 min-jerk CSV lines at the LWR's home
    EE position, and two teach scripts."""
    import pinocchio as pin

    from kinteach.robot import load_robot

    d = tmp_path_factory.mktemp("run_cli")
    robot = load_robot("lwr4")
    model, data = robot.pinocchio()
    pin.framesForwardKinematics(model, data, robot.home)
    p0 = data.oMf[robot.frame_id(model, "ee")].translation.copy()
    rng = np.random.default_rng(0)
    demos = []
    for i in range(3):
        t = np.arange(0.0, 1.0 + 1e-9, 0.01)
        h = 10 * t**3 - 15 * t**4 + 6 * t**5
        X = p0 + h[:, None] * np.array([0.05, 0.05, 0.04]) + 2e-4 * rng.standard_normal((t.size, 3))
        p = d / f"demo_{i}.csv"
        np.savetxt(p, np.column_stack([t, X]), delimiter=",", header="t,x,y,z", comments="")
        demos.append(p)
    prim = d / "line.json"
    res = invoke("learn", *demos, "--states", "4", "-o", prim)
    assert res.exit_code == 0, res.output
    (d / "push.toml").write_text(PUSH)
    (d / "huge.toml").write_text(HUGE)
    return {"dir": d, "prim": prim, "push": d / "push.toml", "huge": d / "huge.toml"}


def _base(files, out, *extra):
    return (
        "run",
        "--robot",
        "lwr4",
        "--primitive",
        files["prim"],
        "--controller",
        "impedance",
        "--duration",
        RUN_S,
        "-o",
        out,
        *extra,
    )


def test_json_summary_log_and_demo_csv(files) -> None:
    """--json prints the docs/design.md 3.6 keys; the log opens with status ok; --demo-out is a demo
    whose interaction mask matches the push window (12 N from 0.1 s > f_i = 5 N)."""
    from kinteach.demo.readers import read_demo
    from kinteach.record import RunLog

    out, csv = files["dir"] / "r1.mcap", files["dir"] / "r1.csv"
    res = invoke(*_base(files, out, "--teach-script", files["push"], "--json", "--demo-out", csv))
    assert res.exit_code == 0, res.output
    s = json.loads(res.stdout)
    for key in (
        "status",
        "duration_s",
        "steps",
        "realtime_factor",
        "frames",
        "interaction",
        "obstacles",
    ):
        assert key in s
    assert s["status"] == "ok" and s["steps"] == 400
    assert set(s["frames"]["ee"]) >= {"error_max_m", "error_rms_m", "final"}
    (win,) = s["interaction"]
    assert win["frame"] == "ee" and win["start"] == pytest.approx(0.1)
    log = RunLog.open(out)
    assert log.status == "ok" and log.metadata["frame"] == "ee"
    assert log.summary["steps"] == 400
    demo = read_demo(csv)
    assert demo.columns == ("x", "y", "z")
    assert demo.mask is not None
    np.testing.assert_array_equal(demo.mask, demo.t >= 0.1 - 1e-9)
    t, pos, _ = log.frame_trajectory("ee")
    np.testing.assert_allclose(demo.data, pos, atol=1e-12)


def test_same_inputs_same_bytes_and_json_but_rtf(files) -> None:
    """Two identical runs: byte-identical MCAP, JSON equal apart from realtime_factor."""
    a, b = files["dir"] / "a.mcap", files["dir"] / "b.mcap"
    ra = invoke(*_base(files, a, "--teach-script", files["push"], "--json"))
    rb = invoke(*_base(files, b, "--teach-script", files["push"], "--json"))
    assert a.read_bytes() == b.read_bytes()
    ja, jb = json.loads(ra.stdout), json.loads(rb.stdout)
    ja.pop("realtime_factor"), jb.pop("realtime_factor")
    assert ja == jb


def test_fail_if_gates_exit_4_and_keep_the_log(files) -> None:
    """A gate that holds exits 4 naming it; one that does not passes (exit 0)."""
    out = files["dir"] / "gate.mcap"
    res = invoke(
        *_base(files, out, "--fail-if", "frames.ee.error_max_m > 0", "--fail-if", "steps < 1")
    )
    assert res.exit_code == 4
    assert "frames.ee.error_max_m > 0" in res.stderr and "steps < 1" not in res.stderr
    assert out.exists()
    out.unlink()
    res = invoke(*_base(files, out, "--fail-if", "frames.ee.error_max_m > 1"))
    assert res.exit_code == 0, res.output


def test_divergence_exits_3_with_a_diverged_log(files) -> None:
    """A 500 N shove makes the arm run away: exit 3, one line, log status 'diverged'."""
    from kinteach.record import RunLog

    out = files["dir"] / "div.mcap"
    res = invoke(*_base(files, out, "--teach-script", files["huge"]))
    assert res.exit_code == 3
    assert "diverged" in res.stderr and len(res.stderr.strip().splitlines()) == 1
    assert RunLog.open(out).status == "diverged"


def test_stdout_stream_is_a_readable_log(files) -> None:
    """-o - writes the MCAP to stdout; --json with -o - is refused (exit 2)."""
    from kinteach.record import RunLog

    res = invoke(*_base(files, "-"))
    assert res.exit_code == 0
    p = files["dir"] / "streamed.mcap"
    p.write_bytes(res.stdout_bytes)
    assert RunLog.open(p).status == "ok"
    assert invoke(*_base(files, "-", "--json")).exit_code == 2


@pytest.mark.parametrize(
    "extra",
    [
        ("--teach-script", "missing.toml"),
        ("--frame", "ee=no_such_link"),
        ("--frame", "ee"),
        ("--fail-if", "frames.ee.error_max_m >"),
    ],
)
def test_bad_input_exits_2_without_output(files, extra) -> None:
    """Bad inputs: exit 2, one line on stderr, no log file."""
    out = files["dir"] / "bad.mcap"
    res = invoke(*_base(files, out, *extra))
    assert res.exit_code == 2, res.output
    assert len(res.stderr.strip().splitlines()) == 1
    assert not out.exists()


def test_bad_teach_script_and_missing_primitive_exit_2(files) -> None:
    """A malformed teach script and a missing primitive: exit 2, no file."""
    bad = files["dir"] / "bad.toml"
    bad.write_text('name = "x"\n[[force]]\nframe = "ee"\nmagnitude = -3\n')
    out = files["dir"] / "bad2.mcap"
    assert invoke(*_base(files, out, "--teach-script", bad)).exit_code == 2
    res = invoke(
        "run",
        "--robot",
        "lwr4",
        "--primitive",
        files["dir"] / "nope.json",
        "--controller",
        "position",
        "-o",
        out,
    )
    assert res.exit_code == 2
    assert not out.exists()


def test_ctrl_c_exits_130_with_an_interrupted_log(files, monkeypatch) -> None:
    """KeyboardInterrupt during the loop: exit 130 and a readable log with status interrupted."""
    import kinteach.cli.run as run_cli
    from kinteach.record import RunLog

    def interrupting(simulate, setup, log):
        def progress(t: float, duration: float) -> None:
            if t >= 0.2:
                raise KeyboardInterrupt

        return simulate(setup, log, progress)

    monkeypatch.setattr(run_cli, "_simulate_with_progress", interrupting)
    out = files["dir"] / "int.mcap"
    res = invoke(*_base(files, out))
    assert res.exit_code == 130
    log = RunLog.open(out)
    assert log.status == "interrupted" and log.summary["steps"] == 200


# ---- TTC ---------------------------------------------------------------------------------------
FOREARM_PUSH = (
    'name = "forearm"\n[[force]]\nframe = "link_4"\npoint = [0.0, 0.0, 0.2]\nstart = 0.1\n'
    'direction = [0.0, 1.0, 0.0]\nmagnitude = 10.0\nprofile = "step"\n'
)


@pytest.fixture(scope="module")
def ns_files(files, tmp_path_factory):
    """An elbow primitive (``learn --frame elbow``) holding the elbow's home position."""
    import pinocchio as pin

    from kinteach.robot import load_robot

    d = tmp_path_factory.mktemp("run_ttc")
    robot = load_robot("lwr4")
    model, data = robot.pinocchio()
    pin.framesForwardKinematics(model, data, robot.home)
    pe = data.oMf[robot.frame_id(model, "elbow")].translation.copy()
    rng = np.random.default_rng(1)
    demos = []
    for i in range(3):
        t = np.arange(0.0, 1.0 + 1e-9, 0.01)
        X = pe + 2e-4 * rng.standard_normal((t.size, 3))
        p = d / f"elbow_{i}.csv"
        np.savetxt(p, np.column_stack([t, X]), delimiter=",", header="t,x,y,z", comments="")
        demos.append(p)
    prim = d / "elbow.json"
    res = invoke("learn", *demos, "--states", "3", "--frame", "elbow", "-o", prim)
    assert res.exit_code == 0, res.output
    (d / "forearm.toml").write_text(FOREARM_PUSH)
    return {"dir": d, "elbow": prim, "push": d / "forearm.toml"}


def _ttc(files, out, *extra):
    args = list(_base(files, out, *extra))
    args[args.index("impedance")] = "ttc"
    return args


def test_ttc_flags_reach_the_controller_and_the_summary(files, ns_files) -> None:
    """--f-i/--f-s/--admittance/--ttc-order/--ttc-settling override the config file's keys;
    the summary's ttc block reports them and the definitions."""
    cfg = ns_files["dir"] / "ttc.toml"
    cfg.write_text("f_i = 4.0\nf_s = 30.0\nadmittance = 0.004\nttc_order = 2\n")
    out = ns_files["dir"] / "flags.mcap"
    res = invoke(*_ttc(files, out, "--controller-config", cfg, "--f-s", "20", "--json"))
    assert res.exit_code == 0, res.output
    ttc = json.loads(res.stdout)["ttc"]
    assert (ttc["f_i"], ttc["f_s"], ttc["c"], ttc["order_s"]) == (4.0, 20.0, 0.004, 2)
    assert ttc["definitions"] == ["[T_ee]", "[T_ee, T_ic]", "[T_ic, T_ee]"]


@pytest.mark.parametrize(
    ("text", "flag", "needle"),
    [
        ("f_x = 1.0\n", (), "f_x"),
        ("f_i = 20.0\n", (), "f_s"),
        ('wait_for_touch = "later"\n', (), "wait_for_touch"),
        ("", ("--ttc-order", "9"), "ttc_order"),
    ],
)
def test_bad_ttc_options_exit_2_naming_the_key(files, ns_files, text, flag, needle) -> None:
    """An unknown key or an out-of-range value is exit 2 with a message naming it; no log."""
    cfg = ns_files["dir"] / "bad.toml"
    cfg.write_text(text)
    out = ns_files["dir"] / "bad.mcap"
    res = CliRunner().invoke(
        cli, [str(a) for a in _ttc(files, out, "--controller-config", cfg, *flag)]
    )
    assert res.exit_code == 2, res.output
    assert needle in res.output
    assert not out.exists()


def test_ttc_flag_with_another_controller_is_exit_2(files) -> None:
    """--f-s means nothing to the impedance controller: exit 2 naming the flag."""
    res = CliRunner().invoke(
        cli, [str(a) for a in _base(files, files["dir"] / "x.mcap", "--f-s", "9")]
    )
    assert res.exit_code == 2 and "--f-s" in res.output


def test_nullspace_run_writes_both_demos_with_their_masks(files, ns_files) -> None:
    """With --nullspace the summary has errors for ee and elbow; --demo-out and
    --nullspace-demo-out are demos (read_demo) of each frame, each with the mask of the touch
    on that frame: the forearm push (on link_4) marks neither ee nor elbow, a --frame-demo-out
    of link_4 is marked from 0.1 s on; read_run_demo gives the elbow too."""
    from kinteach.demo.readers import read_demo
    from kinteach.record import read_run_demo

    d = ns_files["dir"]
    out, ee, el, l4 = d / "ns.mcap", d / "ee.csv", d / "elbow.csv", d / "link4.csv"
    res = invoke(*_ttc(files, out, "--nullspace", ns_files["elbow"], "--teach-script",
                       ns_files["push"], "--demo-out", ee, "--nullspace-demo-out", el,
                       "--frame-demo-out", f"link_4={l4}", "--json"))  # fmt: skip
    assert res.exit_code == 0, res.output
    s = json.loads(res.stdout)
    assert set(s["frames"]) == {"ee", "elbow"}
    assert s["frames"]["ee"]["error_max_m"] < 3e-3  # moving line, push below f_s
    assert s["ttc"]["definitions"][1] == "[T_ee, T_ic, T_ns]"
    de, dl, d4 = read_demo(ee), read_demo(el), read_demo(l4)
    assert de.columns == ("x", "y", "z") and dl.columns == ("x", "y", "z")
    assert len(de.t) == len(dl.t) == len(d4.t)
    assert not de.mask.any() and not dl.mask.any()
    assert d4.mask[de.t > 0.11].all() and not d4.mask[de.t < 0.09].any()
    run_el = read_run_demo(out, frame="elbow", interaction_frame="elbow")
    np.testing.assert_allclose(run_el.data, dl.data, atol=1e-12)


def test_frame_demo_needs_a_log_file(files, ns_files) -> None:
    """A frame's demo is read back from the log: with -o - it is exit 2."""
    res = CliRunner().invoke(
        cli,
        [
            str(a)
            for a in _ttc(files, "-", "--frame-demo-out", f"elbow={ns_files['dir'] / 'e.csv'}")
        ],
    )
    assert res.exit_code == 2, res.output
