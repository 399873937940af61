"""HMM motion primitives: learn, generate, refine ([Lee2011] IV, [Saveriano2015] III).

Pure numpy/scipy; imports nothing of the simulator.

Notation (time is in seconds in the whole API; [Lee2011] counts samples, converted with dt):

=========  ==================================================================================
symbol     meaning
=========  ==================================================================================
N, M, D    states, Gaussians per state, spatial dims
pi         (N,) initial state probabilities ``pi_i = P(q_1 = i)``; left-to-right: ``e_1``
A          (N, N) transitions ``a_ij = P(q_{t+1} = j | q_t = i)``, nonzero only for j in {i, i+1}
c          (N, M) mixture weights of the Gaussians of each state
mu         (N, M, 1+D) means ``[tmu; smu]``: time first [s], then the dims' units
Sigma      (N, M, 1+D, 1+D) covariances ``[[ttS, tsS], [stS, ssS]]``
tmu        temporal mean of a state [s]
ttS        temporal variance [s^2]
tsS, stS   time-space covariance [s x unit] (a row / column vector)
ssS        spatial covariance [unit^2]; with smu the only part EM sees
alpha      forward variable ``alpha_i(t) = P(o_1..o_t, q_t = i)`` (scaled)
beta       backward variable ``beta_i(t) = P(o_{t+1}..o_T | q_t = i)`` (scaled)
gamma      ``gamma_i(t) = P(q_t = i | O)``, state posterior on spatial data
xi         ``xi_ij(t) = P(q_t = i, q_{t+1} = j | O)``
zeta       ``zeta_i(t)``, state responsibility on the temporal sequence ([Lee2011] eq. 1)
w^e        weight of sequence e in weighted Baum-Welch
eta        forgetting factor: weight of the new demo in a refinement, ``1 - eta`` the old model
delta      tube radius ``3 sqrt(s|tS) + epsilon`` ([Lee2011] eq. 4)
u          the common time axis demos are aligned onto [s] (``align``), ``u = w_e(t)``
tau        per-state phase in [0, 1] ([Saveriano2015] III-A, ``phase``)
=========  ==================================================================================

Public API:

- ``HMM`` (model), ``learn(sequences, n_states, ...) -> (HMM, FitReport)``
- ``generate(model, method=..., dt=..., epsilon=...) -> Trajectory``, ``duration``,
  ``tube_radius``
- ``refine(model, t, X, eta=..., window=...) -> (HMM, RefineReport)`` (on the primitive's
  clock: ``segments``)
- ``align.align_demos(sequences, mode)`` / ``align.align_to(reference, dt, t, X)``: demos on one
  time axis; ``blend``: how generation weighs the states (smooth, or eq. 1 as printed)
- ``loglikelihood(model, X)``, ``viterbi(model, X)``, ``posterior(model, X)`` and the
  concatenated-sequence ``forward_backward(logB, lengths, pi, A) -> Posterior``

References: [Lee2011] (seed 001), [Saveriano2015] (seed 000), see ``kinteach``;
[Rabiner1989] L. R. Rabiner, "A tutorial on hidden Markov models and selected applications
in speech recognition", Proc. IEEE 77(2), 1989 (scaling, multiple observation sequences).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from kinteach.hmm.generate import Trajectory, duration, generate, tube_radius
from kinteach.hmm.inference import Posterior, forward_backward, loglikelihood, posterior, viterbi
from kinteach.hmm.model import HMM
from kinteach.lazy import lazy_getattr

if TYPE_CHECKING:
    from kinteach.hmm.batch import FitReport, learn
    from kinteach.hmm.incremental import RefineReport, refine

__all__ = [
    "HMM",
    "FitReport",
    "Posterior",
    "RefineReport",
    "Trajectory",
    "duration",
    "forward_backward",
    "generate",
    "learn",
    "loglikelihood",
    "posterior",
    "refine",
    "tube_radius",
    "viterbi",
]

# ``learn`` and ``refine`` are imported on first use (a run generates only: ``kinteach run``
# starts faster). ``learn``'s module is ``batch``: a module named ``learn`` would be bound here in
# the function's place by the import system.
__getattr__ = lazy_getattr(
    __name__,
    {
        "FitReport": "kinteach.hmm.batch",
        "learn": "kinteach.hmm.batch",
        "RefineReport": "kinteach.hmm.incremental",
        "refine": "kinteach.hmm.incremental",
    },
)
