"""Suite-wide settings: MuJoCo renders offscreen with EGL when there is no display."""

import os

if not os.environ.get("DISPLAY"):
    os.environ.setdefault("MUJOCO_GL", "egl")
