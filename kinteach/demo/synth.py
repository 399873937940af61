"""Synthetic human point-to-point demonstrations (the shipped ``demos/`` are made here).

A demonstration is what a person guiding a robot's tool from a start to a goal would record:

- **timing**: a total duration drawn from ``duration`` (8-12 s by default), with a short rest
  before and after the movement (0.2-0.6 s, 0.3-0.8 s: recording starts and stops by hand);
- **speed profile**: a minimum-jerk bell ``s = 10 w^3 - 15 w^4 + 6 w^5`` over a warped time
  ``w = tau + c tau (1 - tau)`` (``|c| <= 0.35`` shifts the speed peak early or late, an
  asymmetric bell), and with probability 0.6 a short hesitation: the phase speed dips by
  50-85 % for ~0.1 of the movement somewhere in its middle. The phase is the normalised
  integral of that speed, so speed and acceleration stay continuous and zero at both ends;
- **path**: ``p2p`` follows the phase along the straight line. ``pick`` lifts, moves across and
  lowers: z rises with a minimum-jerk profile to a peak of ``lift`` m near the middle of the
  movement and falls to the goal; the horizontal motion follows the phase over a shorter
  interval (starting 5-12 % of the movement later and ending 5-12 % earlier), so the tool
  leaves and reaches the table vertically. Both bow sideways through a via point (a lateral
  offset of up to ``curvature`` m, perpendicular to the start-goal line in the horizontal
  plane, away from the robot base);
- **tremor**: physiological tremor, per axis a sinusoid of 8-12 Hz (slowly drifting frequency
  and amplitude) of 0.2-0.8 mm peak (``tremor_amplitude`` scales it);
- **sensor noise**: white Gaussian, ``noise_std`` m (0.1 mm by default).

Start and goal spread across demos with ``start_spread`` / ``goal_spread`` (std, m, per axis;
z of the goal spreads a quarter as much: the table is flat). Samples at ``rate`` Hz (100 by
default), t from 0 s. The default ``pick`` task is seed 000 V-A's pick-and-place for a 7-DoF LWR
standing at the origin, tool pointing down: from about ``PICK_START`` to ``PICK_GOAL`` =
p = [-0.6, 0.14, 0.027] m; every sample stays 0.35-0.75 m from the shoulder (A2 at z = 0.3105 m)
and above z = 0.02 m.

Demo ``i`` of a set made with ``seed`` uses the ``i``-th child of
``np.random.default_rng(seed).spawn(...)``, so it does not depend on how many demos were asked.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from kinteach.demo.types import Demo
from kinteach.errors import InputError
from kinteach.fileio import atomic_write, check_output_path
from kinteach.version import __version__

KINDS = ("pick", "p2p")
COLUMNS = ("x", "y", "z")
PICK_START = (-0.25, -0.45, 0.15)  # m, world frame: where the object is picked up
PICK_GOAL = (-0.6, 0.14, 0.027)  # m, seed 000 V-A: p = [-0.6 0.14 0.027]
SHOULDER = (0.0, 0.0, 0.3105)  # m: the LWR's A2 axis above its base
_PHASE_GRID = 4001  # samples of the normalised movement time used to integrate the phase speed


def _triple(name: str, value: Sequence[float]) -> tuple[float, float, float]:
    v = tuple(float(x) for x in value)
    if len(v) != 3 or not all(np.isfinite(v)):
        raise ValueError(f"SynthSpec.{name} must be 3 finite numbers (m), got {value!r}")
    return v  # type: ignore[return-value]


def _interval(name: str, value: Sequence[float], low: float = 0.0) -> tuple[float, float]:
    a, b = (float(x) for x in value)
    if not (np.isfinite(a) and np.isfinite(b) and low <= a <= b):
        raise ValueError(f"SynthSpec.{name} must be an interval {low} <= a <= b, got {value!r}")
    return a, b


@dataclass(frozen=True, slots=True)
class SynthSpec:
    """What to synthesize. Lengths in m, times in s, rates in Hz.

    Attributes:
        kind: "pick" (lift, move across, lower) or "p2p" (straight with a bow).
        start, goal: nominal start and goal points, world frame.
        start_spread, goal_spread: std of the per-demo start/goal offset per axis.
        duration: range of the total duration (rests included).
        lift: range of the peak height z of a "pick" (ignored by "p2p").
        curvature: largest lateral bow through the via point.
        tremor_amplitude: largest peak tremor amplitude per axis (0 turns tremor off).
        noise_std: sensor noise std per axis (0 turns it off).
        rate: sample rate.
    """

    kind: str = "pick"
    start: tuple[float, float, float] = PICK_START
    goal: tuple[float, float, float] = PICK_GOAL
    start_spread: float = 0.003
    goal_spread: float = 0.002
    duration: tuple[float, float] = (8.0, 12.0)
    lift: tuple[float, float] = (0.26, 0.33)
    curvature: float = 0.04
    tremor_amplitude: float = 0.0008
    noise_std: float = 0.0001
    rate: float = 100.0

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"SynthSpec.kind must be one of {', '.join(KINDS)}, got {self.kind!r}")
        object.__setattr__(self, "start", _triple("start", self.start))
        object.__setattr__(self, "goal", _triple("goal", self.goal))
        object.__setattr__(self, "duration", _interval("duration", self.duration, low=1.0))
        object.__setattr__(self, "lift", _interval("lift", self.lift))
        for name in ("start_spread", "goal_spread", "curvature", "tremor_amplitude", "noise_std"):
            v = getattr(self, name)
            if not (np.isfinite(v) and 0.0 <= v <= 0.1):
                raise ValueError(f"SynthSpec.{name} must be in [0, 0.1] m, got {v!r}")
        if not (np.isfinite(self.rate) and 10.0 <= self.rate <= 10000.0):
            raise ValueError(f"SynthSpec.rate must be in [10, 10000] Hz, got {self.rate!r}")
        if self.kind == "pick" and self.lift[0] <= max(self.start[2], self.goal[2]):
            raise ValueError(
                f"SynthSpec.lift {self.lift} must be above the start and goal heights "
                f"({self.start[2]}, {self.goal[2]}) m"
            )


def _min_jerk(w: np.ndarray) -> np.ndarray:
    """Minimum-jerk position 10 w^3 - 15 w^4 + 6 w^5 on [0, 1] (clipped outside)."""
    w = np.clip(w, 0.0, 1.0)
    return w**3 * (10.0 + w * (-15.0 + 6.0 * w))


def _phase(rng: np.random.Generator) -> Callable[[np.ndarray], np.ndarray]:
    """A phase function s(tau): [0, 1] -> [0, 1] over normalised movement time tau.

    Speed ds/dtau = mj'(w(tau)) w'(tau) (1 - h exp(-(tau - tau_h)^2 / (2 sigma_h^2))), integrated
    and normalised; h = 0 without a hesitation.
    """
    c = rng.uniform(-0.35, 0.35)  # bell asymmetry
    hesitate = rng.uniform() < 0.6
    h = rng.uniform(0.5, 0.85) if hesitate else 0.0
    tau_h = rng.uniform(0.35, 0.65)
    sigma_h = rng.uniform(0.03, 0.05)
    g = np.linspace(0.0, 1.0, _PHASE_GRID)  # (G,)
    w = g + c * g * (1.0 - g)
    dw = 1.0 + c * (1.0 - 2.0 * g)
    dip = 1.0 - h * np.exp(-0.5 * ((g - tau_h) / sigma_h) ** 2)  # hesitation (G,)
    speed = 30.0 * w**2 * (1.0 - w) ** 2 * dw * dip
    s = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(g))])
    s = s / s[-1]
    return lambda tau: np.interp(tau, g, s)


def _lateral(p0: np.ndarray, p1: np.ndarray) -> np.ndarray:
    """Unit vector perpendicular to p1 - p0, horizontal, pointing away from the z axis."""
    d = p1[:2] - p0[:2]
    if np.linalg.norm(d) < 1e-9:
        return np.array([1.0, 0.0, 0.0])
    n = np.array([-d[1], d[0], 0.0]) / np.linalg.norm(d)
    mid = 0.5 * (p0[:2] + p1[:2])
    return n if n[:2] @ mid >= 0.0 else -n


def _path(spec: SynthSpec, tau: np.ndarray, p0: np.ndarray, p1: np.ndarray, rng) -> np.ndarray:
    """Positions (T, 3) over the normalised movement time tau (T,) in [0, 1], p0 to p1."""
    phase = _phase(rng)
    bow = rng.uniform(0.25, 1.0) * spec.curvature  # m
    n = _lateral(p0, p1)  # (3,)
    if spec.kind == "p2p":
        s = phase(tau)  # (T,)
        return p0 + np.outer(s, p1 - p0) + np.outer(bow * np.sin(np.pi * s), n)
    b0, b1 = rng.uniform(0.05, 0.12), rng.uniform(0.05, 0.12)  # lift first, lower last
    tau_top = rng.uniform(0.42, 0.58)
    z_top = rng.uniform(*spec.lift)
    sh = phase(np.clip((tau - b0) / (1.0 - b0 - b1), 0.0, 1.0))  # horizontal phase (T,)
    X = np.empty((tau.size, 3))
    X[:, :2] = p0[:2] + np.outer(sh, p1[:2] - p0[:2]) + np.outer(bow * np.sin(np.pi * sh), n[:2])
    X[:, 2] = np.where(
        tau < tau_top,
        p0[2] + (z_top - p0[2]) * _min_jerk(tau / tau_top),
        z_top + (p1[2] - z_top) * _min_jerk((tau - tau_top) / (1.0 - tau_top)),
    )
    return X


def _tremor(spec: SynthSpec, t: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Physiological tremor (T, 3): 8-12 Hz, drifting frequency and amplitude, per axis."""
    T = np.empty((t.size, 3))
    for k in range(3):
        f0 = rng.uniform(8.5, 11.5)  # Hz
        f = f0 + 0.5 * np.sin(2 * np.pi * rng.uniform(0.1, 0.3) * t + rng.uniform(0, 2 * np.pi))
        phi = 2 * np.pi * np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(t))])
        amp = rng.uniform(0.25, 1.0) * spec.tremor_amplitude  # m
        env = 1.0 + 0.3 * np.sin(2 * np.pi * rng.uniform(0.2, 0.5) * t + rng.uniform(0, 2 * np.pi))
        T[:, k] = amp / 1.3 * env * np.sin(phi + rng.uniform(0, 2 * np.pi))
    return T


def synthesize_demo(spec: SynthSpec, rng: np.random.Generator, *, source: str = "<synth>") -> Demo:
    """One demonstration (columns x, y, z in m, t in s from 0) drawn with ``rng``."""
    dt = 1.0 / spec.rate
    duration = rng.uniform(*spec.duration)
    n = int(round(duration * spec.rate)) + 1
    t = np.arange(n) * dt  # (T,)
    rest0, rest1 = rng.uniform(0.2, 0.6), rng.uniform(0.3, 0.8)  # s
    tau = (t - rest0) / (t[-1] - rest0 - rest1)  # (T,) normalised movement time
    p0 = np.asarray(spec.start) + rng.normal(0.0, spec.start_spread, 3)
    p1 = np.asarray(spec.goal) + rng.normal(0.0, spec.goal_spread, 3) * np.array([1, 1, 0.25])
    X = _path(spec, np.clip(tau, 0.0, 1.0), p0, p1, rng)  # (T, 3)
    X = X + _tremor(spec, t, rng) + rng.normal(0.0, spec.noise_std, X.shape)
    return Demo(t, X, COLUMNS, source=source)


def synthesize_demos(spec: SynthSpec, count: int, rng: np.random.Generator) -> list[Demo]:
    """``count`` demos; demo i uses ``rng.spawn(count)[i]`` (independent of ``count``)."""
    if count < 1:
        raise ValueError(f"count must be >= 1, got {count}")
    return [synthesize_demo(spec, r, source=f"<synth {i}>") for i, r in enumerate(rng.spawn(count))]


def format_demo_csv(demo: Demo, comments: Sequence[str] = ()) -> str:
    """The CSV text of ``demo`` (docs/design.md 3.2): ``# comment`` lines, a header, fixed floats.

    t is written with ``%.6f`` (s), every other column with ``%.6f`` (1 um for metres), so
    the same demo always gives the same bytes.
    """
    lines = [f"# {c}".rstrip() for c in comments]
    lines.append(",".join(("t", *demo.columns)))
    rows = np.column_stack([demo.t, demo.data])  # (T, 1+D)
    lines.extend(",".join(f"{v:.6f}" for v in row) for row in rows)
    return "\n".join(lines) + "\n"


def _spec_comments(spec: SynthSpec, seed: int, index: int) -> list[str]:
    fmt = ",".join
    return [
        "kinteach synthetic demonstration (kinteach.demo.synth)",
        f"kinteach: {__version__}",
        f"kind: {spec.kind}",
        f"seed: {seed}",
        f"index: {index}",
        f"start: {fmt(f'{v:g}' for v in spec.start)} m (nominal)",
        f"goal: {fmt(f'{v:g}' for v in spec.goal)} m (nominal)",
        f"rate: {spec.rate:g} Hz",
        "columns: t [s]; x, y, z [m] in the world frame",
    ]


def write_demo_set(
    spec: SynthSpec,
    out_dir: str | os.PathLike[str],
    *,
    count: int,
    seed: int,
    force: bool = False,
) -> list[Path]:
    """Write ``count`` demos to ``out_dir/demo_00.csv ...``; return their paths.

    The folder is created if needed. Nothing is written when any target exists and ``force``
    is false (InputError naming it).
    """
    from kinteach.limits import MAX_SYNTH_DEMOS

    if not 1 <= count <= MAX_SYNTH_DEMOS:
        raise InputError(f"--count must be in [1, {MAX_SYNTH_DEMOS}], got {count}")
    if seed < 0:
        raise InputError(f"--seed must be >= 0, got {seed}")
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise InputError("is not a folder", path=out)
    out.mkdir(parents=True, exist_ok=True)
    width = max(2, len(str(count - 1)))
    paths = [out / f"demo_{i:0{width}d}.csv" for i in range(count)]
    for p in paths:
        check_output_path(p, force=force)
    demos = synthesize_demos(spec, count, np.random.default_rng(seed))
    for i, (p, demo) in enumerate(zip(paths, demos, strict=True)):
        atomic_write(p, format_demo_csv(demo, _spec_comments(spec, seed, i)), force=force)
    return paths
