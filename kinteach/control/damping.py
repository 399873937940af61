"""Damping by double diagonalization ([Lee2011] V-B, [AlbuSchaeffer2003]).

Given the inertia ``M`` (SPD) and the stiffness ``K = ds/dq`` (symmetric PSD), the generalized
eigenproblem ``K Q = M Q Lambda`` (``scipy.linalg.eigh(K, M)``) gives ``Q`` with
``Q^T M Q = I`` and ``Q^T K Q = Lambda = diag(omega_i^2)``. Then::

    D = Q^-T diag(2 zeta omega_i) Q^-1 = (M Q) diag(2 zeta omega_i) (M Q)^T

(``Q^-1 = Q^T M``, no inverse computed). In modal coordinates ``x = Q z`` the linearized
closed loop ``M xdd + D xd + K x = 0`` decouples into ``z_i'' + 2 zeta omega_i z_i' +
omega_i^2 z_i = 0``: every mode has damping ratio ``zeta``.

**Stiffness floor.** Inside the refinement tube the tanh is saturated and ``K`` is nearly 0,
which would give ``D ~ 0``: a teacher's push would meet no damping at all. The modal frequency
used for the damping is floored, ``omega_i -> max(omega_i, omega_floor)`` (an *eigenvalue*
floor on ``Lambda``, applied to D only, not to the stiffness the robot feels). A mode below the
floor then has damping ``2 zeta omega_floor`` in its modal coordinates: more than critical
for the actual (softer) stiffness, i.e. it creeps rather than oscillates. Negative eigenvalues
from rounding are treated as 0.

Cost (nv = 17, the 2-core dev machine, one BLAS thread): about 30 us per call (LAPACK ``dsygvd``
called directly, ~23 us of it the eigen-solver itself; ``scipy.linalg.eigh`` adds ~12 us of
checks and workspace queries), more under load from other processes (OpenBLAS threading on tiny
matrices suffers most; ``OPENBLAS_NUM_THREADS=1`` helps there). :class:`CachedDamping`
recomputes it every N steps.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import eigh, get_lapack_funcs

from kinteach.errors import InputError

(_dsygvd,) = get_lapack_funcs(("sygvd",), dtype=np.float64)  # scipy.linalg.lapack.dsygvd

DEFAULT_ZETA = 0.7
"""Modal damping ratio (as seed 000's Cartesian impedance, ``d = 0.7``)."""

DEFAULT_OMEGA_FLOOR = 5.0
"""Floor on the modal frequency used for damping, rad/s: with joint inertias of 0.1-2 kg m^2
this gives 0.7-14 Nm s/rad in the coaching area, enough to calm a released arm in ~0.3 s."""


def double_diagonalization_damping(
    M: np.ndarray,
    K: np.ndarray,
    *,
    zeta: float = DEFAULT_ZETA,
    omega_floor: float = DEFAULT_OMEGA_FLOOR,
) -> np.ndarray:
    """Damping matrix ``D`` giving modal damping ratio ``zeta`` for ``M`` and ``K``.

    Args:
        M: (nv, nv) inertia matrix, symmetric positive definite, kg m^2.
        K: (nv, nv) stiffness, symmetric positive semi-definite, Nm/rad.
        zeta: modal damping ratio (> 0; 1 = critical).
        omega_floor: floor on the modal frequency, rad/s (0: none).

    Returns:
        (nv, nv) symmetric PSD damping matrix, Nm s/rad.
    """
    # LAPACK dsygvd directly (what eigh(K, M) calls: its checks and lwork query cost ~12 us on
    # nv = 17); eigh itself on failure, for its error message (M not positive definite, ...).
    lam, Q, info = _dsygvd(K, M, itype=1, jobz="V", uplo="L")  # lower triangles, as eigh
    if info != 0:  # (nv,), (nv, nv): Q^T M Q = I, Q^T K Q = diag(lam)
        lam, Q = eigh(K, M, check_finite=False)
    omega = np.sqrt(np.maximum(lam, 0.0))  # (nv,) modal frequencies, rad/s
    if omega_floor > 0.0:
        omega = np.maximum(omega, omega_floor)
    MQ = M @ Q  # (nv, nv) = Q^-T
    D = (MQ * (2.0 * zeta * omega)) @ MQ.T  # (nv, nv)
    return 0.5 * (D + D.T)


class CachedDamping:
    """:func:`double_diagonalization_damping` recomputed every ``update_every`` calls.

    ``M(q)`` and ``K(q)`` change slowly against a 1 kHz loop; holding ``D`` for N steps keeps
    it symmetric PSD (every value it returns is a valid damping matrix) and costs one
    decomposition per N steps.

    Args:
        update_every: recompute period in calls (1: every call).
        zeta, omega_floor: as :func:`double_diagonalization_damping`.
    """

    def __init__(
        self,
        update_every: int = 10,
        *,
        zeta: float = DEFAULT_ZETA,
        omega_floor: float = DEFAULT_OMEGA_FLOOR,
    ) -> None:
        if not (isinstance(update_every, int) and update_every >= 1):
            raise InputError(f"update_every must be an integer >= 1, got {update_every!r}")
        if not (math.isfinite(zeta) and zeta > 0.0):
            raise InputError(f"zeta must be > 0, got {zeta!r}")
        if not (math.isfinite(omega_floor) and omega_floor >= 0.0):
            raise InputError(f"omega_floor must be >= 0 rad/s, got {omega_floor!r}")
        self.update_every = update_every
        self.zeta = zeta
        self.omega_floor = omega_floor
        self._count = 0
        self._D: np.ndarray | None = None

    def __call__(self, M: np.ndarray, K: np.ndarray) -> np.ndarray:
        """The damping matrix for this step, (nv, nv)."""
        if self._D is None or self._count % self.update_every == 0 or self._D.shape != M.shape:
            self._D = double_diagonalization_damping(
                M, K, zeta=self.zeta, omega_floor=self.omega_floor
            )
        self._count += 1
        return self._D
