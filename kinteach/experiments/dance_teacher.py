"""b-dance's teacher and its target: the frames, the intended height ``z*``, the teach scripts
and the ``--dims`` of each refinement (``kinteach.experiments.b_dance`` tells the story).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

ROBOT = "justin19"
HAND = "r_hand"
TEACH_START_S = 2.0  # s, the teacher takes the hand (the dancer's hand is up from 1.63 s)
TEACH_STOP_S = 7.0  # s, and lets go (the dancer lowers it from 7.37 s)
EVAL_SPAN_S = (2.5, 6.5)  # s: where the hand height is judged (inside the teacher's span)
GUIDE_STIFFNESS = 3000.0  # N/m, a firm human hand (docs/design.md 3.4: 1000-3000 N/m)
GUIDE_DAMPING = 100.0  # N s/m
GUIDE_MAX_N = 60.0  # N: a hand that moves the robot's hand inside its tube (coaching area)
HARD_MAX_N = 250.0  # N: the control teacher, who pulls ~0.1 m past the tube wall
GUIDE_RAMP_S = 0.3  # s
REFINED = (HAND,)  # refine --dims in every step: the right hand, corrected in every run
TORSO_STEP, LEFT_STEP = 2, 3  # the taught runs in which the teacher also turns the torso / ...
# ... positions the left hand ([Lee2011] VI: "pulling the right hand down, rotating the torso,
# and positioning the left hand away from its mobile base")
TORSO_POINT = (0.0, 0.3, 0.0)  # m in torso_link_3 (its y is world y): the left shoulder's side
TORSO_PUSH = (-1.0, 0.0, 0.0)  # world: push the left side back -> the torso turns about +z
TORSO_STOP_S = 6.5  # s: the push's 2 Hz filtered step falls below f_i before TEACH_STOP_S
TORSO_PUSH_N = 25.0  # N: 7.5 N m about the yaw axis, above the torso's Fmax = 3 N m (Table II)
LEFT_OFFSET = (0.0, 0.08, 0.08)  # m: the left hand out and up, away from the base
HEAD_POINT = (0.02, 0.0, 0.1)  # m, the head marker's robot point (retarget mapping, head_link_2)


def dance_frames() -> dict[str, str]:
    """[Lee2011] VI's frame selection (``frames.JUSTIN_FRAMES``)."""
    from kinteach.primitive.frames import JUSTIN_FRAMES

    return dict(JUSTIN_FRAMES)


def intended_height(obs_path: Path, markers_path: Path, duration: float) -> float:
    """``z*`` of the module docstring [m]."""
    import pinocchio as pin

    from kinteach.demo.dance import raise_profile
    from kinteach.demo.readers import read_demo
    from kinteach.retarget.markers import read_markers
    from kinteach.robot import load_robot

    robot = load_robot(ROBOT)
    demo = read_demo(obs_path, columns=robot.joint_names)
    mk = read_markers(markers_path)
    up = raise_profile(demo.t - demo.t[0], duration) > 0.999  # (T,)
    model, data = robot.pinocchio()
    fid = robot.frame_id(model, "head")
    z = []
    for q in demo.data[up]:
        pin.framesForwardKinematics(model, data, q)
        z.append(float(data.oMf[fid].act(np.asarray(HEAD_POINT))[2]))
    dancer = mk.marker("r_hand")[:, 2] - mk.marker("head")[:, 2]  # (T,)
    return float(np.mean(z) + np.mean(dancer[up]))


def refined_dims(i: int) -> tuple[str, ...]:
    """``refine --dims`` of step i: the frames the teacher corrected in taught run i."""
    return (
        REFINED + (("torso",) if i == TORSO_STEP else ()) + (("l_hand",) if i == LEFT_STEP else ())
    )


def guide_script(dz: float, i: int, max_force: float = GUIDE_MAX_N) -> str:
    """The i-th teacher: a guide on the right hand toward its reference shifted down by dz; in
    run :data:`TORSO_STEP` a push that turns the torso, in run :data:`LEFT_STEP` a guide that
    moves the left hand by :data:`LEFT_OFFSET`."""
    fmt = ", ".join
    text = (
        f'name = "b-dance teacher {i}: pull the right hand down by {dz * 100:.1f} cm"\n\n'
        "[[guide]]\n"
        f'frame = "{HAND}"\n'
        f"start = {TEACH_START_S}             # s\n"
        f"stop = {TEACH_STOP_S}              # s\n"
        f"offset = [0.0, 0.0, {-dz!r}]   # m: down by what is still missing\n"
        f"stiffness = {GUIDE_STIFFNESS}        # N/m\n"
        f"damping = {GUIDE_DAMPING}            # N s/m\n"
        f"max_force = {max_force}          # N\n"
        f"ramp = {GUIDE_RAMP_S}                # s\n"
    )
    if i == TORSO_STEP:
        text += (
            "\n# the other hand turns the torso: the left side pushed back\n"
            "[[force]]\n"
            'frame = "torso"\n'
            f"point = [{fmt(repr(v) for v in TORSO_POINT)}]   # m, in the frame\n"
            f"start = {TEACH_START_S}\n"
            f"stop = {TORSO_STOP_S}   # s: the filtered push has faded by the hand's stop\n"
            f"direction = [{fmt(repr(v) for v in TORSO_PUSH)}]   # world\n"
            f"magnitude = {TORSO_PUSH_N}   # N\n"
            'profile = "step"\n'
            "filter = { order = 2, cutoff_hz = 2.0 }\n"
        )
    if i == LEFT_STEP:
        text += (
            "\n# the other hand moves the left hand away from the mobile base\n"
            "[[guide]]\n"
            'frame = "l_hand"\n'
            f"start = {TEACH_START_S}\n"
            f"stop = {TEACH_STOP_S}\n"
            f"offset = [{fmt(repr(v) for v in LEFT_OFFSET)}]   # m\n"
            f"stiffness = {GUIDE_STIFFNESS}\n"
            f"damping = {GUIDE_DAMPING}\n"
            f"max_force = {max_force}\n"
            f"ramp = {GUIDE_RAMP_S}\n"
        )
    return text
