"""The stepping teacher: scripted forces and guides, checked against hand-worked values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from kinteach.teach import (
    FilterSpec,
    ForceProfile,
    ForceSpec,
    GuideSpec,
    Teacher,
    TeachScript,
    step_response,
)
from kinteach.teach.guide import fade

STEP_TOL_N = 1e-9  # N, exact discretisation (see test_profile)
HAND_TOL = 1e-12  # hand-worked arithmetic, rounding only


def guide(**kw: object) -> GuideSpec:
    base = dict(
        frame="ee",
        start=0.0,
        stop=None,
        target=(0.0, 0.0, 0.0),
        offset=None,
        stiffness=300.0,
        damping=30.0,
        max_force=40.0,
        ramp=0.0,
    )
    base.update(kw)
    return GuideSpec(**base)  # type: ignore[arg-type]


def test_filtered_step_force_vector() -> None:
    """The 55 N filtered step comes out along its direction, equal to the analytic response."""
    dt = 1e-3
    spec = ForceSpec(
        "r_elbow",
        (0.0, 0.0, 0.1),
        (0.0, -1.0, 0.0),
        ForceProfile("step", 55.0, 0.5),
        FilterSpec(2, 1.0),
    )
    teacher = Teacher(TeachScript("s", forces=(spec,)), dt)
    worst = 0.0
    for k in range(3000):
        t = k * dt
        out = teacher.forces(t, {})
        exact = 55.0 * step_response(2, 2 * math.pi, t - 0.5)
        got = out[0].force if out else np.zeros(3)
        worst = max(worst, float(np.max(np.abs(got - np.array([0.0, -exact, 0.0])))))
        if out:
            assert out[0].frame == "r_elbow" and out[0].label == "force[0]"
            np.testing.assert_array_equal(out[0].point_offset, [0.0, 0.0, 0.1])
    assert worst <= STEP_TOL_N


def test_no_force_before_start() -> None:
    """Nothing is reported while a force or guide is inactive."""
    spec = ForceSpec("ee", (0.0,) * 3, (1.0, 0.0, 0.0), ForceProfile("step", 5.0, 1.0))
    teacher = Teacher(TeachScript("s", (spec,), (guide(start=1.0),)), 0.5)
    assert teacher.forces(0.0, {}) == []
    assert teacher.forces(0.5, {}) == []
    assert len(teacher.forces(1.0, {"ee": ((1, 0, 0), (0, 0, 0), None)})) == 2


def test_guide_spring_damper_and_clip() -> None:
    """f = K (x_d - x) - D xdot = 300 * 0.1 - 30 * 0.2 = 24 N along +x; clipped to max_force."""
    pts = {"ee": ((-0.1, 0.0, 0.0), (0.2, 0.0, 0.0), None)}
    (f,) = Teacher(TeachScript("s", guides=(guide(),)), 1e-3).forces(0.0, pts)
    np.testing.assert_allclose(f.force, [24.0, 0.0, 0.0], atol=HAND_TOL)
    (f,) = Teacher(TeachScript("s", guides=(guide(max_force=10.0),)), 1e-3).forces(0.0, pts)
    np.testing.assert_allclose(f.force, [10.0, 0.0, 0.0], atol=HAND_TOL)


def test_guide_offset_follows_reference() -> None:
    """With offset, the target is ref_pos + offset: ref (1,0,0) + (0,0.1,0), x = ref -> 30 N +y."""
    g = guide(target=None, offset=(0.0, 0.1, 0.0), damping=0.0)
    (f,) = Teacher(TeachScript("s", guides=(g,)), 1e-3).forces(
        0.0, {"ee": ((1.0, 0.0, 0.0), (0.0, 0.0, 0.0), (1.0, 0.0, 0.0))}
    )
    np.testing.assert_allclose(f.force, [0.0, 30.0, 0.0], atol=HAND_TOL)


def test_fade_raised_cosine() -> None:
    """Fade: 0 before start, 0.5 at half the ramp, 1 in the middle, 0.5 half a ramp before stop."""
    assert fade(0.99, 1.0, 3.0, 0.4) == 0.0
    assert fade(1.2, 1.0, 3.0, 0.4) == pytest.approx(0.5)
    assert fade(2.0, 1.0, 3.0, 0.4) == 1.0
    assert fade(2.8, 1.0, 3.0, 0.4) == pytest.approx(0.5)
    assert fade(3.0, 1.0, 3.0, 0.4) == 0.0


def test_escalation_stiffens_the_hand() -> None:
    """Error held at 0.1 m (spring 30 N, bound 20 N), escalate 10 N/s: after 1 s E = 10 N,
    s = 1.5, force = min(1.5 * 30, 1.5 * 20) = 30 N; E stops at escalate_max - max_force."""
    dt = 0.01
    g = guide(max_force=20.0, damping=0.0, escalate=10.0, escalate_above=0.05, escalate_max=35.0)
    teacher = Teacher(TeachScript("s", guides=(g,)), dt)
    pts = {"ee": ((-0.1, 0.0, 0.0), (0.0, 0.0, 0.0), None)}
    forces = [teacher.forces(k * dt, pts)[0].force[0] for k in range(301)]
    assert forces[0] == pytest.approx(20.0)
    assert forces[100] == pytest.approx(30.0)
    assert teacher.firmness(0) == pytest.approx(15.0)
    assert forces[300] == pytest.approx(35.0)
    # below escalate_above the firmness holds
    teacher2 = Teacher(TeachScript("s", guides=(g,)), dt)
    for k in range(50):
        teacher2.forces(k * dt, {"ee": ((-0.01, 0.0, 0.0), (0.0, 0.0, 0.0), None)})
    assert teacher2.firmness(0) == 0.0


def test_calls_must_be_dt_apart() -> None:
    """Skipping a step is a ValueError (the filter state would be wrong)."""
    teacher = Teacher(TeachScript("s"), 1e-3)
    teacher.forces(0.0)
    teacher.forces(1e-3)
    with pytest.raises(ValueError, match="dt=0.001"):
        teacher.forces(3e-3)


def test_missing_point_is_an_error() -> None:
    """An active guide whose frame is not in ``points`` names the frame."""
    with pytest.raises(ValueError, match="'ee'"):
        Teacher(TeachScript("s", guides=(guide(),)), 1e-3).forces(0.0, {})


def test_unchanged_force_is_handed_out_again_read_only() -> None:
    """A held step force is the same AppliedForce object every step (read-only arrays, so the
    loop may skip re-reading it); a filtered force is a new object while its magnitude moves."""
    held = ForceSpec("ee", (0.0, 0.0, 0.0), (0.0, 0.0, -1.0), ForceProfile("step", 20.0, 0.0))
    filt = ForceSpec(
        "elbow",
        (0.0, 0.1, 0.0),
        (1.0, 0.0, 0.0),
        ForceProfile("step", 5.0, 0.0),
        FilterSpec(1, 1.0),
    )
    teacher = Teacher(TeachScript("s", forces=(held, filt)), 1e-3)
    teacher.forces(0.0, {})
    a1, b1 = teacher.forces(1e-3, {})
    a2, b2 = teacher.forces(2e-3, {})
    assert a1 is a2 and b1 is not b2
    assert not (a1.force.flags.writeable or a1.point_offset.flags.writeable)
    np.testing.assert_array_equal(a2.force, [0.0, 0.0, -20.0])
    assert b2.force[0] > b1.force[0] > 0.0


def test_an_unchanged_step_hands_out_the_previous_list() -> None:
    """When every force is held (the same objects) the list itself is the previous call's; a
    force that changes, appears or goes makes a new one."""
    push = ForceSpec("ee", (0.0, 0.0, 0.0), (0.0, 0.0, -1.0), ForceProfile("step", 20.0, 0.002))
    teacher = Teacher(TeachScript("s", forces=(push,)), 1e-3)
    before = teacher.forces(0.0, {})
    assert before == [] and teacher.forces(1e-3, {}) is before  # nothing yet
    on = teacher.forces(2e-3, {})  # the step
    assert len(on) == 1 and on is not before
    assert teacher.forces(3e-3, {}) is on and teacher.forces(4e-3, {}) is on  # held
    filt = ForceSpec("ee", (0.0, 0.0, 0.0), (1.0, 0.0, 0.0), ForceProfile("step", 5.0, 0.0),
                     FilterSpec(1, 1.0))  # fmt: skip
    moving = Teacher(TeachScript("s", forces=(filt,)), 1e-3)
    moving.forces(0.0, {})
    lists = [moving.forces(k * 1e-3, {}) for k in range(1, 4)]
    assert lists[0] is not lists[1] and lists[1] is not lists[2]  # the filter's output moves
