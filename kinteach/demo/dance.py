"""A synthetic dancer: upper-body motion-capture markers of seed 001's dance ([Lee2011] VI).

"The human performed the dance, moving his right hand horizontally in front of his face": the
right hand rises from in front of the belly to the face, sweeps left-right in front of the face
at face height, and comes down again at the end; the left hand circles in front of the belly;
the trunk turns and the pelvis bobs with the rhythm. Markers ``MARKER_SET``
(kinteach.retarget.markers) in metres, z up, the dancer facing +x with the feet at the origin.

The dancer's proportions (``DancerBody``) differ from justin19's on purpose: a long neck
(sternum to head centre 0.62 m against the robot's 0.43 m from its chest point to its head
centre), short arms (0.32 + 0.35 m against 0.40 + 0.51 m) and shoulders narrower (0.38 m
against 0.51 m). The trunk (pelvis to sternum 0.66 m, a tall dancer) is close to the robot's
torso with a slight bend (0.75 m upright pelvis to chest point), so the retargeted torso stays
near upright (torso_joint_2/3 about -10/+12 deg; a 0.45 m trunk bent it to -57/+107 deg).
Marker control absorbs the differences with its springs: the robot's head cannot reach the
dancer's head while its hand reaches the dancer's hand, which is how the retargeted robot's hand
ends up above its head (the seed's failure mode, Fig. 5(a)): 0.09-0.17 m above the robot's head
centre, where the dancer's hand is 0.02 m below its own (demos/dance/README.md).

Motion: the raise and the lowering of the right hand take ``RAISE_S`` s each (minimum jerk,
starting ``LEAD_S`` s after the start and ending as long before the end; shorter for short
dances); the amplitudes of the sweep, the left-hand circle and the trunk turn fade in over the
first ``FADE_S`` s and out over the last (minimum-jerk envelope), so the file starts and ends at
rest; elbows by two-link inverse kinematics with the elbow hanging down and out; a 8-12 Hz hand
tremor under 1 mm and 0.3 mm marker noise from ``rng``. Same seed, same bytes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kinteach.retarget.markers import MARKER_SET, MarkerTrajectory

FADE_S = 1.0  # s
TREMOR_M = 0.0008  # m, hand tremor amplitude
NOISE_M = 0.0003  # m, marker noise (std)
RAISE_S = 1.5  # s, right hand up from the belly to the face (and down again at the end)
LEAD_S = 0.2  # s at rest before the raise (and after the lowering)


@dataclass(frozen=True, slots=True)
class DancerBody:
    """The dancer's proportions, m (see the module docstring)."""

    pelvis_height: float = 1.02
    trunk: float = 0.66  # pelvis -> sternum marker, up
    sternum_depth: float = 0.10  # sternum marker in front of the spine
    shoulder_rise: float = 0.20  # sternum -> shoulder line, up
    shoulder_half_width: float = 0.19
    neck: float = 0.62  # sternum -> head centre, up
    upper_arm: float = 0.32
    forearm: float = 0.35  # elbow -> hand marker

    def __post_init__(self) -> None:
        for name in self.__slots__:  # type: ignore[attr-defined]
            v = getattr(self, name)
            if not 0.0 < v < 2.0:
                raise ValueError(f"DancerBody.{name} = {v} m is outside (0, 2)")


@dataclass(frozen=True, slots=True)
class DanceSpec:
    """Timing of the dance: duration (s), sample rate (Hz), right-hand sweep period (s) and
    half-width (m), trunk turn period (s) and amplitude (rad)."""

    duration: float = 9.0
    rate: float = 100.0
    sweep_period: float = 3.0
    sweep_half_width: float = 0.22
    turn_period: float = 4.5
    turn_amplitude: float = 0.15

    def __post_init__(self) -> None:
        if not 2 * FADE_S < self.duration <= 600.0:
            raise ValueError(f"duration = {self.duration} s must be in ({2 * FADE_S}, 600]")
        if not 10.0 <= self.rate <= 1000.0:
            raise ValueError(f"rate = {self.rate} Hz must be in [10, 1000]")


def _envelope(t: np.ndarray, duration: float) -> np.ndarray:
    """Minimum-jerk fade in over [0, FADE_S] and out over the last FADE_S, (T,)."""

    return _mj(t / FADE_S) * _mj((duration - t) / FADE_S)


def _mj(s: np.ndarray) -> np.ndarray:
    """Minimum-jerk ramp 0 -> 1 on s in [0, 1] (clipped outside)."""
    s = np.clip(s, 0.0, 1.0)
    return s**3 * (10 - 15 * s + 6 * s**2)


def raise_profile(t: np.ndarray, duration: float) -> np.ndarray:
    """How far the right hand is raised, 0 (belly) .. 1 (face), (T,): up over ``RAISE_S`` s
    from ``LEAD_S`` s, down over the same before ``duration - LEAD_S`` (shorter raises for
    dances under ``4 RAISE_S + 2 LEAD_S``)."""
    raise_s = min(RAISE_S, (duration - 2 * LEAD_S) / 4)
    return _mj((t - LEAD_S) / raise_s) * _mj((duration - LEAD_S - t) / raise_s)


def elbow_position(S: np.ndarray, H: np.ndarray, a: float, b: float, n: np.ndarray) -> np.ndarray:
    """Elbow (T, 3) of a two-link arm, shoulder S and hand H (T, 3), links a and b (m), the
    elbow on the side of the preferred direction n (3,); an out-of-reach hand is taken as
    reached with the arm 98 % straight along S -> H."""
    d_vec = H - S  # (T, 3)
    d = np.linalg.norm(d_vec, axis=1, keepdims=True)  # (T, 1)
    u = d_vec / d
    d = np.minimum(d, 0.98 * (a + b))
    x = (a**2 - b**2 + d**2) / (2 * d)  # (T, 1) along u
    r = np.sqrt(np.maximum(a**2 - x**2, 0.0))  # (T, 1)
    w = n - (u @ n)[:, None] * u  # (T, 3) n perpendicular to u
    w /= np.linalg.norm(w, axis=1, keepdims=True)
    return S + x * u + r * w


def dance_markers(body: DancerBody, spec: DanceSpec, rng: np.random.Generator) -> MarkerTrajectory:
    """The dancer's markers over ``spec.duration`` s (module docstring)."""
    t = np.arange(round(spec.duration * spec.rate) + 1) / spec.rate  # (T,)
    env = _envelope(t, spec.duration)  # (T,)
    T = t.size
    psi = spec.turn_amplitude * env * np.sin(2 * np.pi * t / spec.turn_period)  # (T,) trunk yaw
    c, s = np.cos(psi), np.sin(psi)

    def turn(v: np.ndarray) -> np.ndarray:
        """Rotate body-frame offsets (T, 3) by the trunk yaw about z."""
        return np.stack([c * v[:, 0] - s * v[:, 1], s * v[:, 0] + c * v[:, 1], v[:, 2]], axis=1)

    def const(x: float, y: float, z: float) -> np.ndarray:
        return np.tile([x, y, z], (T, 1)).astype(float)

    pelvis = const(0.0, 0.0, body.pelvis_height)
    pelvis[:, 1] += 0.02 * env * np.sin(2 * np.pi * t / spec.turn_period)
    pelvis[:, 2] += 0.015 * env * np.sin(2 * np.pi * t / 1.5)
    spine_top = pelvis + turn(const(0.0, 0.0, body.trunk))
    chest = spine_top + turn(const(body.sternum_depth, 0.0, 0.0))
    nod = 0.02 * env * np.sin(2 * np.pi * t / 1.5)
    head = spine_top + turn(const(0.0, 0.0, body.neck)) + nod[:, None] * np.array([1.0, 0.0, 0.0])
    r_sh = spine_top + turn(const(0.0, -body.shoulder_half_width, body.shoulder_rise))
    l_sh = spine_top + turn(const(0.0, body.shoulder_half_width, body.shoulder_rise))
    # right hand: up to the face, a horizontal sweep in front of it at face height, down again
    up = raise_profile(t, spec.duration)[:, None]  # (T, 1)
    sweep = spec.sweep_half_width * env * up[:, 0] * np.sin(2 * np.pi * t / spec.sweep_period)
    face = head + np.stack([np.full(T, 0.30), -0.10 + sweep, np.full(T, -0.02)], axis=1)
    belly = spine_top + turn(const(0.28, -0.22, -0.35))
    r_hand = (1.0 - up) * belly + up * face
    # left hand: a circle in front of the belly, turning with the trunk
    ph = 2 * np.pi * t / (spec.sweep_period * 0.75)
    circle = np.stack(
        [0.28 + 0.06 * env * np.cos(ph), 0.22 + 0.0 * ph, -0.12 + 0.06 * env * np.sin(ph)], axis=1
    )
    l_hand = spine_top + turn(circle)
    for hand in (r_hand, l_hand):  # tremor, 8-12 Hz
        f = rng.uniform(8.0, 12.0, 3)
        phase = rng.uniform(0.0, 2 * np.pi, 3)
        hand += TREMOR_M * np.sin(2 * np.pi * f * t[:, None] + phase)
    r_elbow = elbow_position(
        r_sh, r_hand, body.upper_arm, body.forearm, np.array([0.0, -0.6, -1.0])
    )
    l_elbow = elbow_position(l_sh, l_hand, body.upper_arm, body.forearm, np.array([0.0, 0.6, -1.0]))
    pos = {
        "pelvis": pelvis,
        "chest": chest,
        "head": head,
        "r_elbow": r_elbow,
        "r_hand": r_hand,
        "l_elbow": l_elbow,
        "l_hand": l_hand,
    }
    P = np.stack([pos[n] for n in MARKER_SET], axis=1)  # (T, M, 3)
    P = P + NOISE_M * rng.standard_normal(P.shape)
    return MarkerTrajectory(t, MARKER_SET, np.round(P, 5), source="kinteach dancer")
