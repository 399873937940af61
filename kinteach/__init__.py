"""kinteach: teaching robots by touch.

Motion primitives as left-to-right HMMs with temporal-spatial Gaussians ([Lee2011],
[Saveriano2015]), refined one demonstration at a time; Task Transition Control and the motion
refinement tube, run in MuJoCo with Pinocchio.

References
----------
[Saveriano2015] Saveriano, An, Lee: "Incremental Kinesthetic Teaching of End-Effector and
    Null-Space Motion Primitives" (seed 000).
[Lee2011] Lee, Ott: "Incremental kinesthetic teaching of motion primitives using the motion
    refinement tube" (seed 001).

This module imports nothing heavy, so ``kinteach --help`` starts fast.
"""

__version__ = "0.1.0"
