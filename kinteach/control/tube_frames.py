"""The tube controller's frames per robot: [Lee2011] Table II's for justin19, the LWR's end
effector and elbow (read by the controller and by the run's reference preparation)."""

from __future__ import annotations

DEFAULT_FRAMES: dict[str, dict[str, str]] = {
    # [Lee2011] Table II's frames; the head is position-controlled (VI)
    "justin19": {
        "torso": "orientation",
        "r_elbow": "position",
        "r_hand": "pose",
        "l_elbow": "position",
        "l_hand": "pose",
    },
    "lwr4": {"ee": "pose", "elbow": "position"},
}
POSITION_FRAMES: dict[str, tuple[str, ...]] = {"justin19": ("head",)}
