"""Sensible defaults for a robot without robot.toml: ``ee`` and ``elbow`` frames, a home pose.

- ``ee``: the tool or flange link. The main chain is the longest path of actuated joints from
  the root, without the gripper joints at its end (``GRIPPER_WORDS`` in their names: a
  Panda's finger, TIAGo's hand); below its last actuated joint, the first fixed-joint
  descendant whose name says tool (``TOOL_WORDS``, in that preference: ``tcp`` before ``tool``
  before ``flange`` ...), else that joint's child link.
- ``elbow``: the child link of the chain's middle actuated joint (index (n - 1) // 2: the
  UR's elbow_joint, the Panda's joint4).
- home: the configuration, within the limits' central part, where the ee's 6-D Jacobian (its
  rotation rows scaled by the chain's reach, so both halves weigh alike) and its position rows
  are best conditioned,
  among ``HOME_SAMPLES`` seeded samples around the limits' middle. The all-zeros pose of many
  URDFs is a stretched, singular arm; this one is bent, with room to move every way.

``--frame`` and a robot.toml override all of them.
"""

from __future__ import annotations

import re
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from kinteach.robot.urdf import Urdf

GRIPPER_WORDS = ("finger", "gripper", "jaw", "claw", "thumb", "knuckle", "hand_")
TOOL_WORDS = ("tcp", "tool", "flange", "end_effector", "ee", "hand", "gripper", "wrist")
HOME_SAMPLES = 256  # candidate poses scored (about 10 ms of Jacobians for a 7-DoF arm)
HOME_SPREAD = 0.6  # samples span this fraction of each limit range around its middle
UNLIMITED_SPAN_RAD = np.pi  # the range assumed for a continuous joint, rad (+-pi/2 sampled)


def main_chain(urdf: Urdf, actuated: tuple[str, ...]) -> list[str]:
    """Actuated joint names along the longest actuated path from the root, root first."""
    act = set(actuated)
    best: list[str] = []

    def walk(link: str, path: list[str]) -> None:
        nonlocal best
        kids = urdf.child_joints(link)
        if len(path) > len(best):
            best = list(path)
        for j in kids:
            walk(j.child, path + [j.name] if j.name in act else path)

    walk(urdf.root, [])
    return best


def _fixed_descendants(urdf: Urdf, link: str) -> list[str]:
    out, stack = [], [link]
    while stack:
        lk = stack.pop(0)
        out.append(lk)
        stack.extend(j.child for j in urdf.child_joints(lk) if j.type == "fixed")
    return out


def arm_chain(urdf: Urdf, actuated: tuple[str, ...]) -> list[str]:
    """``main_chain`` without the gripper joints at its end (names with ``GRIPPER_WORDS``)."""
    chain = main_chain(urdf, actuated)
    while len(chain) > 1 and any(w in chain[-1].lower() for w in GRIPPER_WORDS):
        chain.pop()
    return chain


def default_frames(urdf: Urdf, actuated: tuple[str, ...]) -> dict[str, str]:
    """``{"ee": link, "elbow": link}`` by the rules of the module docstring ({} without joints)."""
    chain = arm_chain(urdf, actuated)
    if not chain:
        return {}
    last = urdf.joints[chain[-1]].child
    ee = last
    candidates = _fixed_descendants(urdf, last)
    for word in TOOL_WORDS:
        hits = [c for c in candidates if re.search(rf"(^|_){word}(\d*|_|$)", c.lower())]
        if hits:
            ee = hits[0]
            break
    frames = {"ee": ee}
    if len(chain) >= 3:
        frames["elbow"] = urdf.joints[chain[(len(chain) - 1) // 2]].child
    return frames


def _cond(A: np.ndarray, rank: int) -> float:
    s = np.linalg.svd(A, compute_uv=False)
    return float(s[0] / max(s[min(rank, len(s)) - 1], 1e-12))


def conditioning(J: np.ndarray, reach: float) -> float:
    """The worse of two condition numbers: of ``J`` (6, n) with its rotation rows scaled by
    ``reach`` [m], and of its position rows alone (a position-only primitive needs those)."""
    J = np.asarray(J).reshape(6, -1)  # (6, n) (a one-joint model's Jacobian comes as (6,))
    Js = np.vstack([J[:3], reach * J[3:]])  # (6, n)
    return max(_cond(Js, 6), _cond(J[:3], 3))


def _reach(model, data, frame_id: int, q: np.ndarray) -> float:
    import pinocchio as pin

    pin.framesForwardKinematics(model, data, q)
    return max(float(np.linalg.norm(data.oMf[frame_id].translation)), 0.1)


def home_condition(model, frame_id: int, q: np.ndarray) -> float:
    """``conditioning`` of the frame's Jacobian at q (nq,)."""
    import pinocchio as pin

    data = model.createData()
    reach = _reach(model, data, frame_id, q)
    J = pin.computeFrameJacobian(model, data, q, frame_id, pin.LOCAL_WORLD_ALIGNED)
    return conditioning(J, reach)


def well_conditioned_home(
    model, frame_id: int, q_min: np.ndarray, q_max: np.ndarray, seed: int = 0
) -> np.ndarray:
    """The home pose of the module docstring, (nq,) rad; deterministic for a seed."""
    import pinocchio as pin

    lo = np.where(np.isfinite(q_min), q_min, -UNLIMITED_SPAN_RAD)
    hi = np.where(np.isfinite(q_max), q_max, UNLIMITED_SPAN_RAD)
    mid, half = (lo + hi) / 2, HOME_SPREAD * (hi - lo) / 2
    data = model.createData()
    reach = _reach(model, data, frame_id, mid)
    rng = np.random.default_rng(seed)
    Q = mid + half * rng.uniform(-1.0, 1.0, size=(HOME_SAMPLES, model.nq))
    Q[0] = mid
    best, best_c = mid, np.inf
    for q in Q:
        J = pin.computeFrameJacobian(model, data, q, frame_id, pin.LOCAL_WORLD_ALIGNED)
        c = conditioning(J, reach)
        if c < best_c:
            best, best_c = q, c
    return np.asarray(best, dtype=float)
