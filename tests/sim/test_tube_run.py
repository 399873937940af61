"""Closed-loop runs of the tube controller on justin19 ([Lee2011] V-VI).

A "hold" primitive over [Lee2011] VI's frames (learned from three FK demos of a slow motion
near home, with timing variation) drives the whole body; the 55 N step at the right elbow is
``teach/elbow_55N_step.toml`` (Sec. VI, second experiment).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from kinteach.resources import data_dir

TRACK_TOL_M = 2e-3  # issue 6: tracking of q_d at the hands without force
WALL_OVERSHOOT_M = 0.035  # soft wall: 25 N beyond Fmax = 30 N costs ~29 mm at kl = 1500 N/m
ELBOW_TUBE_M = 0.05  # the elbow tube of the push test (manual radius, as Fig. 7)
TORSO_TUBE_RAD = 0.02
MORE_M = 0.02  # measured 1.4 cm further without the elbow tube (8.5 vs 7.0 cm)


TABLE_II_FRAMES = {"torso": "orientation", "r_elbow": "position", "r_hand": "pose",
                   "l_elbow": "position", "l_hand": "pose"}  # fmt: skip


def motion_primitive(duration: float = 2.0, amplitude: float = 0.3, states: int = 5, frames=None):
    """A multi-frame primitive (``frames``, default JUSTIN_FRAMES) of a min-jerk motion of a
    few joints, learned from three FK demos with timing variation."""
    from kinteach.hmm import learn
    from kinteach.primitive import Primitive
    from kinteach.primitive.frames import frames_demo_from_joints
    from kinteach.robot import load_robot

    robot = load_robot("justin19")
    names = list(robot.joint_names)
    rng = np.random.default_rng(0)
    seqs = []
    for i in range(3):
        t = np.arange(0.0, duration + 1e-9, 0.01)
        s = np.clip(t / (0.9 * duration + 0.05 * duration * i), 0.0, 1.0)
        h = 10 * s**3 - 15 * s**4 + 6 * s**5
        Q = np.tile(robot.home, (t.size, 1))
        Q[:, names.index("r_arm_joint_2")] += amplitude * h
        Q[:, names.index("r_arm_joint_4")] -= amplitude * h
        Q[:, names.index("torso_joint_1")] += amplitude / 3 * h
        Q[:, names.index("head_joint_1")] += amplitude / 2 * h
        d = frames_demo_from_joints(robot, t, Q, **({} if frames is None else {"frames": frames}))
        seqs.append((d.t, d.data + 1e-4 * rng.standard_normal(d.data.shape)))
    model, _ = learn(seqs, states, rng=np.random.default_rng(0))
    return Primitive(model, d.columns, frame="r_hand", name="wave")


@pytest.fixture(scope="module")
def wave():
    return motion_primitive()


@pytest.fixture(scope="module")
def hold():
    return motion_primitive(duration=1.0, amplitude=1e-3, states=2)


def _run(prim, duration, **kw):
    from kinteach.sim.config import RunConfig
    from kinteach.sim.loop import simulate

    return simulate(RunConfig("justin19", prim, controller="tube", duration=duration, **kw))


@pytest.mark.slow
def test_free_motion_tracks_q_d(wave, tmp_path) -> None:
    """Without force the hands stay within 2 mm of FK(q_d) over a 2 s whole-body motion, every
    frame stays inside its tube, and the log carries /tube for every tube frame."""
    from kinteach.record import RunLog, open_run_log

    path = tmp_path / "wave.mcap"
    with open_run_log(path) as log:
        res = _run_logged(wave, 2.0, log)
    tube = res.summary["tube"]
    assert set(tube) >= {"torso", "r_elbow", "r_hand", "l_elbow", "l_hand", "chest"}
    assert "head" not in tube  # the neck is position-controlled
    for hand in ("r_hand", "l_hand"):
        assert tube[hand]["deviation_max_m"] < TRACK_TOL_M
    assert all(v["inside_share"] == 1.0 for v in tube.values())
    log = RunLog.open(path)
    for name, v in tube.items():  # /tube at the log rate (100 Hz), the summary over 1 kHz steps
        s = log.series("/tube", frame=name)
        assert s["t"].size >= 0.9 * 2.0 * 100, name  # the whole 2 s run
        if "deviation_max_m" in v:
            assert np.all(s["deviation_t"] <= s["radius_t"]), name  # inside, sample by sample
            assert s["deviation_t"].max() <= v["deviation_max_m"] + 1e-12, name
            assert s["deviation_t"].max() >= 0.5 * v["deviation_max_m"], name
            assert s["radius_t"].min() >= v["radius_min_m"] - 1e-12, name


def _run_logged(prim, duration, log):
    from kinteach.sim.config import RunConfig
    from kinteach.sim.loop import simulate

    return simulate(RunConfig("justin19", prim, controller="tube", duration=duration), log=log)


@pytest.mark.slow
def test_elbow_push_meets_the_soft_wall() -> None:
    """55 N at the right elbow (tube frames torso, right elbow, right hand as Table II): with a
    5 cm elbow tube the elbow ends past the border by less than the soft wall's ~3 cm (the
    wall, not the tanh's 30 N, stops it); with an unbounded elbow tube it goes further."""
    prim = motion_primitive(duration=1.0, amplitude=1e-3, states=2,
                            frames={"torso": "orientation", "r_elbow": "position",
                                    "r_hand": "pose"})  # fmt: skip
    script = data_dir("teach") / "elbow_55N_step.toml"
    off = {"l_hand": {"kind": "none"}, "l_elbow": {"kind": "none"}}  # left arm under joint PD
    dev = {}
    for delta in (ELBOW_TUBE_M, math.inf):
        tube = f"r_elbow={delta};r_hand=0.1,0.3;torso=,{TORSO_TUBE_RAD}"
        res = _run(prim, 3.0, teach_script=script, controller_options={"tube": tube, "frames": off})
        dev[delta] = res.summary["tube"]["r_elbow"]["deviation_max_m"]
    assert ELBOW_TUBE_M < dev[ELBOW_TUBE_M] < ELBOW_TUBE_M + WALL_OVERSHOOT_M
    assert dev[math.inf] > dev[ELBOW_TUBE_M] + MORE_M / 2


# --- options: --controller-config TOML and --tube ---------------------------------------------

BAD_CONFIGS = [
    ("zeta = 0\n", "zeta"),
    ("omega_floor = -1.0\n", "omega_floor"),
    ("damping_every = 0\n", "damping_every"),
    ("eps_t = nan\n", "eps_t"),
    ("speed = 3\n", "speed"),
    ('tube = "r_hand=abc"\n', "tube"),
    ("[frames.r_hand]\nk0_t = -5.0\n", "frames.r_hand.k0_t"),
    ("[frames.r_hand]\nkl_r = inf\n", "frames.r_hand.kl_r"),
    ("[frames.r_hand]\ndelta_t = -0.1\n", "frames.r_hand.delta_t"),
    ('[frames.r_hand]\nkind = "twist"\n', "frames.r_hand.kind"),
    ("[frames.r_hand]\nstiffness = 3\n", "frames.r_hand.stiffness"),
    ("[frames.r_hand]\nFmax_t = true\n", "frames.r_hand.Fmax_t"),
    ("[tube.r_hand]\ndelta_q = 0.1\n", "tube.r_hand.delta_q"),
]


@pytest.mark.parametrize(("text", "key"), BAD_CONFIGS)
def test_bad_tube_config_names_the_key(tmp_path, text: str, key: str) -> None:
    """A --controller-config TOML with a bad tube option is an InputError naming the key and
    the file."""
    from kinteach.errors import InputError
    from kinteach.sim.config import load_controller_config

    p = tmp_path / "tube.toml"
    p.write_text(text)
    with pytest.raises(InputError) as e:
        load_controller_config(p, "tube")
    assert key in str(e.value) and "tube.toml" in str(e.value)


def test_good_tube_config_and_flag_merge(tmp_path) -> None:
    """A full tube config loads as given; the --tube flag value replaces the file's ``tube``."""
    from kinteach.sim.config import load_controller_config

    p = tmp_path / "tube.toml"
    p.write_text('zeta = 0.8\nomega_floor = 4.0\ndamping_every = 10\ntube = "r_hand=0.1"\n'
                 "[frames.torso]\nk0 = 700.0\ndelta_r = inf\n"
                 '[frames.l_hand]\nkind = "none"\n')  # fmt: skip
    opts = load_controller_config(p, "tube", {"tube": "torso=,0.005"})
    assert opts["zeta"] == 0.8 and opts["damping_every"] == 10
    assert opts["tube"] == "torso=,0.005"
    assert opts["frames"]["torso"]["delta_r"] == math.inf


@pytest.mark.slow
def test_cli_tube_flags_reach_the_controller(tmp_path) -> None:
    """``kinteach run --controller tube --controller-config F --tube ...`` runs justin19 and
    the summary reports the overridden radii and the config's per-frame kinds; ``--tube`` with
    another controller is a usage error (exit 2)."""
    import json

    from click.testing import CliRunner

    from kinteach.cli.main import cli
    from kinteach.primitive import save_primitive

    prim = tmp_path / "hold.json"
    save_primitive(
        motion_primitive(
            duration=0.5,
            amplitude=1e-3,
            states=2,
            frames={"torso": "orientation", "r_hand": "pose"},
        ),
        prim,
    )
    cfg = tmp_path / "tube.toml"
    cfg.write_text('[frames.l_hand]\nkind = "none"\n[frames.l_elbow]\nkind = "none"\n')
    args = [
        "run",
        "--robot",
        "justin19",
        "--primitive",
        str(prim),
        "--controller",
        "tube",
        "--controller-config",
        str(cfg),
        "--tube",
        "r_hand=0.04,0.2",
        "--tube",
        "torso=,0.006",
        "--duration",
        "0.3",
        "-o",
        str(tmp_path / "r.mcap"),
        "--json",
    ]
    res = CliRunner().invoke(cli, args)
    assert res.exit_code == 0, res.output
    tube = json.loads(res.stdout)["tube"]
    assert tube["r_hand"]["radius_min_m"] == pytest.approx(0.04)
    assert tube["r_hand"]["radius_min_rad"] == pytest.approx(0.2)
    assert tube["torso"]["radius_min_rad"] == pytest.approx(0.006)
    assert "l_hand" not in tube and "l_elbow" not in tube
    bad = CliRunner().invoke(cli, ["run", "--robot", "lwr4", "--primitive", str(prim),
                                   "--controller", "impedance", "--tube", "ee=0.1", "-o",
                                   str(tmp_path / "x.mcap")])  # fmt: skip
    assert bad.exit_code == 2 and "--tube" in bad.output
