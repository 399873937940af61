"""External torque and force estimation ([Saveriano2015] IV-B, [DeLuca2006]).

Notation:

======== =============================================================== =========
symbol   meaning                                                         shape
======== =============================================================== =========
p        generalized momentum ``M(q) qd``                                (nv,)
r        observer residual = estimate of ``tau_e``                       (nv,)
K_O      observer gain (bandwidth) [1/s]; ``K_O dt < 1`` (no overshoot)  scalar
tau_e    external joint torque [Nm]                                      (nv,)
J_C      Jacobian of the contact point C (world, LOCAL_WORLD_ALIGNED)    (3, nv)
f_e      external force at C [N], ``tau_e = J_C^T f_e``                  (3,)
======== =============================================================== =========

References: [DeLuca2006] A. De Luca, A. Albu-Schaeffer, S. Haddadin, G. Hirzinger, "Collision
detection and safe reaction with the DLR-III lightweight manipulator arm", IROS 2006.
[Saveriano2015] seed 000 (Task Transition Control), Sec. IV-B.

Modules: ``observer`` (MomentumObserver), ``contact`` (chains, contact link, contact force),
``estimator`` (ForceEstimator: the three together, for the loop). Pinocchio is imported inside
functions only.
"""

from kinteach.estimation.contact import (
    DEFAULT_THRESHOLD,
    ContactChain,
    build_chain,
    contact_link,
    external_force,
    noise_thresholds,
)
from kinteach.estimation.estimator import ForceEstimate, ForceEstimator
from kinteach.estimation.observer import DEFAULT_GAIN, MomentumObserver

__all__ = [
    "DEFAULT_GAIN",
    "DEFAULT_THRESHOLD",
    "ContactChain",
    "ForceEstimate",
    "ForceEstimator",
    "MomentumObserver",
    "build_chain",
    "contact_link",
    "external_force",
    "noise_thresholds",
]
