"""Tests of kinteach.demo.synth: synthetic human demonstrations."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from kinteach.demo.readers import read_demo
from kinteach.demo.synth import (
    PICK_GOAL,
    PICK_START,
    SHOULDER,
    SynthSpec,
    format_demo_csv,
    synthesize_demo,
    synthesize_demos,
    write_demo_set,
)
from kinteach.errors import InputError

NEW_GOAL = (-0.5, 0.006, 0.027)  # m, seed 000 V-A: p_bar
#: CSV stores 6 decimals, so a value read back is within half a unit of the last digit.
CSV_ROUND_OFF = 5.1e-7
#: The LWR's reach from the shoulder that the demos must respect (m), and the table clearance.
REACH_MIN, REACH_MAX, Z_MIN = 0.35, 0.75, 0.02
#: "A few mm": the goal of every demo lies this close to the nominal goal (m).
GOAL_SPREAD_MAX = 0.008
#: Largest acceleration of the noise-free movement (m/s^2): a calm human arm, no jumps.
CLEAN_ACCEL_MAX = 1.0
N_SEEDS = 20


def _clean(spec: SynthSpec) -> SynthSpec:
    return dataclasses.replace(spec, tremor_amplitude=0.0, noise_std=0.0)


def test_same_seed_same_bytes(tmp_path):
    """The same spec, count and seed write byte-identical files; another seed differs."""
    spec = SynthSpec()
    a = write_demo_set(spec, tmp_path / "a", count=3, seed=7)
    b = write_demo_set(spec, tmp_path / "b", count=3, seed=7)
    c = write_demo_set(spec, tmp_path / "c", count=3, seed=8)
    for pa, pb, pc in zip(a, b, c, strict=True):
        assert pa.read_bytes() == pb.read_bytes()
        assert pa.read_bytes() != pc.read_bytes()
    assert [p.name for p in a] == ["demo_00.csv", "demo_01.csv", "demo_02.csv"]


def test_demo_i_does_not_depend_on_count():
    """Demo i of a set is the same whether 2 or 5 demos were asked for."""
    spec = SynthSpec()
    two = synthesize_demos(spec, 2, np.random.default_rng(3))
    five = synthesize_demos(spec, 5, np.random.default_rng(3))
    for d2, d5 in zip(two, five[:2], strict=True):
        np.testing.assert_array_equal(d2.data, d5.data)


def test_csv_reads_back(tmp_path):
    """The CSV text has comment lines (kind, seed, index, version), the header t,x,y,z, and
    reads back through read_demo to the synthesized values within the printed precision."""
    spec = SynthSpec()
    demo = synthesize_demos(spec, 1, np.random.default_rng(0))[0]
    (path,) = write_demo_set(spec, tmp_path, count=1, seed=0)
    text = path.read_text()
    header = [ln for ln in text.splitlines() if ln.startswith("#")]
    assert any("kind: pick" in ln for ln in header)
    assert any("seed: 0" in ln for ln in header)
    assert any("index: 0" in ln for ln in header)
    assert any("kinteach: " in ln for ln in header)
    assert text.splitlines()[len(header)] == "t,x,y,z"
    back = read_demo(path)
    assert back.columns == ("x", "y", "z")
    np.testing.assert_allclose(back.t, demo.t, atol=CSV_ROUND_OFF, rtol=0)
    np.testing.assert_allclose(back.data, demo.data, atol=CSV_ROUND_OFF, rtol=0)
    assert format_demo_csv(demo).startswith("t,x,y,z\n0.000000,")


def test_refuses_overwrite_and_writes_nothing(tmp_path):
    """With one target present and no force, the set is refused before any file is written."""
    (tmp_path / "demo_01.csv").write_text("keep\n")
    with pytest.raises(InputError, match="exists"):
        write_demo_set(SynthSpec(), tmp_path, count=3, seed=0)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["demo_01.csv"]
    assert (tmp_path / "demo_01.csv").read_text() == "keep\n"
    write_demo_set(SynthSpec(), tmp_path, count=3, seed=0, force=True)
    assert (tmp_path / "demo_01.csv").read_text().startswith("#")


def test_durations_and_sampling():
    """Durations lie in 8-12 s, t starts at 0 and is sampled exactly at --rate."""
    for rate in (100.0, 50.0):
        spec = SynthSpec(rate=rate)
        demos = synthesize_demos(spec, N_SEEDS, np.random.default_rng(1))
        durations = np.array([d.duration for d in demos])
        assert np.all((durations >= 8.0 - 1 / rate) & (durations <= 12.0 + 1 / rate))
        assert durations.std() > 0.5  # they do vary
        for d in demos:
            assert d.t[0] == 0.0
            np.testing.assert_allclose(np.diff(d.t), 1.0 / rate, rtol=1e-12)


@pytest.mark.parametrize("goal", [PICK_GOAL, NEW_GOAL])
def test_goal_and_start_spread(goal):
    """Each demo ends within a few mm of the nominal goal and starts near the nominal start,
    and the ends do spread (they are not all the same point)."""
    demos = synthesize_demos(SynthSpec(goal=goal), N_SEEDS, np.random.default_rng(2))
    ends = np.array([d.data[-1] for d in demos])  # (n, 3)
    starts = np.array([d.data[0] for d in demos])
    assert np.linalg.norm(ends - goal, axis=1).max() < GOAL_SPREAD_MAX
    assert np.linalg.norm(starts - PICK_START, axis=1).max() < 2 * GOAL_SPREAD_MAX
    assert ends[:, :2].std(axis=0).min() > 0.0005


@pytest.mark.parametrize("goal", [PICK_GOAL, NEW_GOAL])
def test_reachable_by_the_lwr(goal):
    """Every sample of every pick demo is 0.35-0.75 m from the LWR shoulder and above z = 0.02 m,
    and the middle lifts to 0.25-0.35 m."""
    demos = synthesize_demos(SynthSpec(goal=goal), N_SEEDS, np.random.default_rng(4))
    for d in demos:
        r = np.linalg.norm(d.data - np.asarray(SHOULDER), axis=1)
        assert r.min() >= REACH_MIN and r.max() <= REACH_MAX
        assert d.data[:, 2].min() >= Z_MIN
        assert 0.25 <= d.data[:, 2].max() <= 0.35


def test_clean_motion_is_smooth_and_rests_at_the_ends():
    """Without tremor and noise the velocity is continuous (acceleration bounded by a calm
    human's), zero at both ends, and the speed has one main bell (peak well inside)."""
    spec = _clean(SynthSpec())
    for d in synthesize_demos(spec, N_SEEDS, np.random.default_rng(5)):
        dt = d.t[1] - d.t[0]
        v = np.diff(d.data, axis=0) / dt  # (T-1, 3)
        a = np.diff(v, axis=0) / dt
        assert np.abs(a).max() < CLEAN_ACCEL_MAX
        speed = np.linalg.norm(v, axis=1)
        assert speed[0] < 1e-9 and speed[-1] < 1e-9
        peak = int(np.argmax(speed))
        assert 0.15 * speed.size < peak < 0.85 * speed.size


def test_tremor_and_noise_are_small_and_in_the_tremor_band():
    """The difference to the same demo without tremor and noise stays under 1 mm plus 5 sigma
    of sensor noise, and the tremor alone has its spectral peak at 8-12 Hz."""
    spec = SynthSpec()
    for seed in range(5):
        full = synthesize_demo(spec, np.random.default_rng(seed))
        clean = synthesize_demo(_clean(spec), np.random.default_rng(seed))
        tremor_only = synthesize_demo(
            dataclasses.replace(spec, noise_std=0.0), np.random.default_rng(seed)
        )
        dev = full.data - clean.data
        assert np.abs(dev).max() <= spec.tremor_amplitude + 5 * spec.noise_std
        tremor = tremor_only.data - clean.data  # (T, 3)
        freqs = np.fft.rfftfreq(tremor.shape[0], d=1.0 / spec.rate)
        for k in range(3):
            power = np.abs(np.fft.rfft(tremor[:, k])) ** 2
            assert 8.0 <= freqs[int(np.argmax(power))] <= 12.0


def test_p2p_follows_the_line_with_a_bounded_bow():
    """A p2p demo goes from start to goal and stays within the bow (plus tremor) of the line."""
    start, goal = np.array([0.4, 0.0, 0.4]), np.array([0.4, 0.3, 0.2])
    spec = SynthSpec(kind="p2p", start=start, goal=goal)
    for d in synthesize_demos(spec, 5, np.random.default_rng(6)):
        u = (goal - start) / np.linalg.norm(goal - start)
        rel = d.data - start
        off = rel - np.outer(rel @ u, u)  # (T, 3) distance from the line
        assert np.linalg.norm(off, axis=1).max() < spec.curvature + 0.005
        assert np.linalg.norm(d.data[-1] - goal) < GOAL_SPREAD_MAX


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"kind": "circle"}, "kind"),
        ({"start": (0.0, 1.0)}, "start"),
        ({"duration": (12.0, 8.0)}, "duration"),
        ({"noise_std": -1.0}, "noise_std"),
        ({"rate": 0.0}, "rate"),
        ({"lift": (0.1, 0.2)}, "lift"),
    ],
)
def test_spec_rejects_bad_values(kwargs, match):
    """Invalid spec fields raise ValueError naming the field."""
    with pytest.raises(ValueError, match=match):
        SynthSpec(**kwargs)
