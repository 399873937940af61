"""The closed loop: MuJoCo physics, Pinocchio dynamics, a controller, a scripted teacher.

``simulate(RunConfig(...), log)`` runs a primitive on a simulated robot at 1 kHz and returns a
``RunResult`` (status, summary); ``prepare(config)`` resolves and checks the inputs first (so bad
input fails before any output file exists). Scenes (obstacles) are read by ``kinteach.sim.scene``.
Heavy imports (mujoco, pinocchio) happen when the loop modules are used, not on import of this
package.

Notation
--------
======== ================================================================== ==========
symbol   meaning                                                            unit
======== ================================================================== ==========
q, qd    joint positions and velocities (Pinocchio order)                   rad, rad/s
tau      commanded joint torque (clamped to tau_max)                        N m
dt       control and physics period (1 ms)                                  s
x, x_d   frame position and its primitive's reference                       m
F        teacher force at a point p of a body, world frame                  N
r        offset of p from the body's centre of mass, r = p - xipos          m
m        moment of the offset, m = r x F (MuJoCo applies xfrc at the CoM)   N m
tau_e    estimated external joint torque (momentum observer)                N m
f_i      interaction threshold on the applied force norm (5 N)              N
======== ================================================================== ==========
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from kinteach.lazy import lazy_getattr

if TYPE_CHECKING:
    from kinteach.sim.config import RunConfig, RunResult
    from kinteach.sim.loop import simulate
    from kinteach.sim.setup import prepare

__all__ = ["RunConfig", "RunResult", "prepare", "simulate"]

__getattr__ = lazy_getattr(
    __name__,
    {
        "RunConfig": "kinteach.sim.config",
        "RunResult": "kinteach.sim.config",
        "prepare": "kinteach.sim.setup",
        "simulate": "kinteach.sim.loop",
    },
)
