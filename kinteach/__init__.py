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

The library's entry points (``kinteach.api``, the CLI's twin) are importable from here:
``load_primitive``, ``save_primitive``, ``learn``, ``generate``, ``refine``, ``simulate_run``,
``read_run_log``. This module imports nothing heavy (each name is imported on first use), so
``import kinteach`` and ``kinteach --help`` start fast.
"""

from kinteach.lazy import lazy_getattr
from kinteach.version import __version__

TYPE_CHECKING = False  # typing's own constant, without importing typing at start-up

if TYPE_CHECKING:
    from kinteach.api import (
        generate,
        learn,
        load_primitive,
        read_run_log,
        refine,
        save_primitive,
        simulate_run,
    )

__all__ = [
    "__version__",
    "generate",
    "learn",
    "load_primitive",
    "read_run_log",
    "refine",
    "save_primitive",
    "simulate_run",
]


# the API's names, imported from kinteach.api on first use
__getattr__ = lazy_getattr(__name__, {n: "kinteach.api" for n in __all__ if n != "__version__"})
