"""Generation on a 2-state case worked by hand: duration (Step 1), eq. 1-4, both methods."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from kinteach.hmm import HMM, duration, generate, tube_radius
from kinteach.hmm._errors import HMMInputError
from kinteach.hmm.generate import state_sequence, transition_at

EXACT = 1e-12  # closed-form numbers, a few float64 operations
ENUM = 1e-10  # forward-backward vs path enumeration on 7-9 samples

# State 0: tmu 1.0 s, ttS 0.25 s^2, smu 0 m, ssS 0.04 m^2, tsS 0.05 s m
# State 1: tmu 2.5 s, ttS 0.36 s^2, smu 1 m, ssS 0.09 m^2, tsS 0.06 s m
TMU, TTS, SMU, SSS, TSS = (1.0, 2.5), (0.25, 0.36), (0.0, 1.0), (0.04, 0.09), (0.05, 0.06)


def hand_model(dt: float = 0.5, blend: str = "eq1") -> HMM:
    cov = [[[[TTS[i], TSS[i]], [TSS[i], SSS[i]]]] for i in range(2)]
    return HMM(
        initial=[1.0, 0.0],
        transition=[[0.8, 0.2], [0.0, 1.0]],
        weights=[[1.0], [1.0]],
        means=[[[TMU[i], SMU[i]]] for i in range(2)],
        covariances=cov,
        dt=dt,
        blend=blend,
    )


def enumerate_zeta(t: np.ndarray, A: np.ndarray) -> np.ndarray:
    """zeta_i(t) = P(q_t = i | tO) by summing over all 2^T state paths (eq. 1, sum over j)."""
    T = len(t)
    logb = np.array(
        [-0.5 * ((t - TMU[i]) ** 2 / TTS[i] + np.log(2 * np.pi * TTS[i])) for i in range(2)]
    ).T  # (T, 2): N(t | tmu_i, ttS_i)
    with np.errstate(divide="ignore"):
        lA = np.log(A)
    zeta = np.zeros((T, 2))
    total = -np.inf
    for path in itertools.product(range(2), repeat=T):
        if path[0] != 0:  # pi = e_1
            continue
        lp = sum(logb[k, q] for k, q in enumerate(path))
        lp += sum(lA[a, b] for a, b in itertools.pairwise(path))
        if np.isfinite(lp):
            zeta[np.arange(T), list(path)] += np.exp(lp)
            total = np.logaddexp(total, lp)
    return zeta / np.exp(total)


def gmr_by_hand(t: np.ndarray, zeta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """eq. 2 and eq. 3 written out for D = 1."""
    mean = sum(zeta[:, i] * (SMU[i] + TSS[i] / TTS[i] * (t - TMU[i])) for i in range(2))
    var = sum(zeta[:, i] * (SSS[i] - TSS[i] ** 2 / TTS[i]) for i in range(2))
    return mean, var


def test_duration_formula_by_hand():
    """T = tmu_N + (-3 + sqrt(1 + 48 ttS_N)) / 4 in samples: tmu_N = 2.5/0.5 = 5,
    ttS_N = 0.36/0.25 = 1.44, T = 5 + (-3 + sqrt(70.12)) / 4 = 6.34344... samples."""
    T_samples = 5.0 + (-3.0 + np.sqrt(70.12)) / 4.0
    assert duration(hand_model()) == pytest.approx(0.5 * T_samples, abs=EXACT)
    # at dt = 0.25: tmu_N = 10, ttS_N = 5.76 samples^2
    T_q = 10.0 + (-3.0 + np.sqrt(1.0 + 48.0 * 5.76)) / 4.0
    assert duration(hand_model(), dt=0.25) == pytest.approx(0.25 * T_q, abs=EXACT)


def test_continuous_generation_equals_eq_1_to_4_by_hand():
    """Grid 0..round(6.34) samples of 0.5 s; zeta equals path enumeration; mean, var and the
    tube equal eq. 2, 3, 4 written out."""
    traj = generate(hand_model(), epsilon=0.01)
    t = np.arange(7) * 0.5
    np.testing.assert_allclose(traj.t, t, atol=EXACT)
    zeta = enumerate_zeta(t, np.array([[0.8, 0.2], [0.0, 1.0]]))
    np.testing.assert_allclose(traj.responsibilities, zeta, atol=ENUM)
    mean, var = gmr_by_hand(t, zeta)
    np.testing.assert_allclose(traj.mean[:, 0], mean, atol=ENUM)
    np.testing.assert_allclose(traj.var[:, 0], var, atol=ENUM)
    np.testing.assert_allclose(traj.tube[:, 0], 3 * np.sqrt(var) + 0.01, atol=ENUM)
    # one value fully by hand: at t = 0 state 0 is certain (pi = e_1):
    # s = 0 + 0.05/0.25 (0 - 1) = -0.2 m; var = 0.04 - 0.05^2/0.25 = 0.03 m^2
    assert traj.mean[0, 0] == pytest.approx(-0.2, abs=EXACT)
    assert traj.var[0, 0] == pytest.approx(0.03, abs=EXACT)


def phase_by_hand():
    """Q = 0 0 0 0 0 1 1 1 1 and its per-state phase tau = (k + 1/2) / d; the derived phase
    Gaussians of a model without learned ones: tau_mu 1/2, tau_tau S 1/12, tau_s S tsS / L with
    L = sqrt(12 ttS)."""
    Q = np.array([0] * 5 + [1] * 4)
    tau = np.r_[(np.arange(5) + 0.5) / 5, (np.arange(4) + 0.5) / 4]
    L = np.sqrt(12.0 * np.array(TTS))
    slope = np.array(TSS) / L / (1.0 / 12.0)  # tau_s S / tau_tau S, m per unit phase
    return Q, tau, slope


def test_duration_method_as_printed_by_hand():
    """[Saveriano2015] III-A: d_0 = 1/(1 - 0.8) = 5 steps, the absorbing last state
    round(sqrt(1 + 12 * 1.44)) = 4 steps; the output is the regression of state q(t) alone on
    its phase tau; the variance is that state's conditional variance (the same in seconds and
    in phase)."""
    model = hand_model()
    np.testing.assert_array_equal(state_sequence(model, 0.5), [0] * 5 + [1] * 4)
    traj = generate(model, method="duration")
    Q, tau, slope = phase_by_hand()
    np.testing.assert_allclose(traj.t, np.arange(9) * 0.5, atol=EXACT)
    mean = np.array(SMU)[Q] + slope[Q] * (tau - 0.5)
    var = (np.array(SSS) - np.array(TSS) ** 2 / np.array(TTS))[Q]
    np.testing.assert_allclose(traj.mean[:, 0], mean, atol=EXACT)
    np.testing.assert_allclose(traj.var[:, 0], var, atol=EXACT)
    np.testing.assert_allclose(traj.responsibilities.sum(axis=1), 1.0, atol=EXACT)


def smoothstep(u):
    u = np.clip(u, 0.0, 1.0)
    return 6 * u**5 - 15 * u**4 + 10 * u**3


def test_duration_method_smooth_blends_states_on_the_global_phase_by_hand():
    """Smooth: phi = q + tau, state i spanning [i, i + 1); the weight of state 1 rises by the
    quintic smoothstep over [1 - 1/2, 1 + 1/2]; the output sum_i h_i (smu_i + slope_i
    (phi - i - 1/2))."""
    traj = generate(hand_model(blend="smooth"), method="duration")
    Q, tau, slope = phase_by_hand()
    phi = Q + tau
    s1 = smoothstep((phi - 0.5) / 1.0)
    h = np.column_stack([1 - s1, s1])
    lines = np.array(SMU) + slope * (phi[:, None] - np.arange(2) - 0.5)
    np.testing.assert_allclose(traj.responsibilities, h, atol=EXACT)
    np.testing.assert_allclose(traj.mean[:, 0], (h * lines).sum(axis=1), atol=EXACT)


def test_continuous_smooth_blend_by_hand():
    """Smooth: state i spans tmu_i +- sqrt(3 ttS_i): [0.134, 1.866] and [1.461, 3.539] s; they
    meet half-way, at 1.6635 s; the transition's half-width is 1/2 of the shorter length
    (sqrt(3) s); the weights are 1 - s and s with s the quintic smoothstep across it; mean and
    variance by eqs. 2-3 with those weights."""
    traj = generate(hand_model(blend="smooth"))
    t = np.arange(7) * 0.5
    half = np.sqrt(3 * np.array(TTS))
    border = 0.5 * (TMU[0] + half[0] + TMU[1] - half[1])
    r = 0.5 * 2 * half.min()
    s1 = smoothstep((t - (border - r)) / (2 * r))
    h = np.column_stack([1 - s1, s1])
    np.testing.assert_allclose(traj.responsibilities, h, atol=EXACT)
    mean, var = gmr_by_hand(t, h)
    np.testing.assert_allclose(traj.mean[:, 0], mean, atol=EXACT)
    np.testing.assert_allclose(traj.var[:, 0], var, atol=EXACT)


def test_smooth_blend_has_no_steps_where_eq1_steps():
    """Two states whose regression lines disagree by 0.2 m at their border: eq. 1's
    responsibilities switch within a few samples (a step of most of the gap in one 10 ms
    sample), the smooth blend spreads it (the largest sample-to-sample change stays a small
    part of the gap)."""
    cov = [[[0.25, 0.0], [0.0, 0.01]], [[0.25, 0.0], [0.0, 0.01]]]
    kw = dict(
        initial=[1.0, 0.0],
        transition=[[1 - 0.01 / 1.73, 0.01 / 1.73], [0.0, 1.0]],
        weights=[[1.0], [1.0]],
        means=[[[0.87, 0.0]], [[2.6, 0.2]]],
        covariances=[[c] for c in cov],
        dt=0.01,
    )
    step_eq1 = np.abs(np.diff(generate(HMM(**kw, blend="eq1")).mean[:, 0])).max()
    step_smooth = np.abs(np.diff(generate(HMM(**kw, blend="smooth")).mean[:, 0])).max()
    assert step_eq1 > 0.02  # > 10 % of the gap in one sample
    assert step_smooth < 0.006  # the gap spread over more than 30 samples


def test_other_dt_converts_the_transition_per_step():
    """At half the model's dt, a_ii' = a_ii^(1/2) (the same expected stay in seconds)."""
    A = transition_at(hand_model(), 0.25)
    assert A[0, 0] == pytest.approx(np.sqrt(0.8), abs=EXACT)
    assert A[0, 1] == pytest.approx(1 - np.sqrt(0.8), abs=EXACT)
    assert A[1, 1] == 1.0
    traj = generate(hand_model(), dt=0.25)
    assert traj.t[1] == pytest.approx(0.25) and traj.t[-1] == pytest.approx(3.25)


def test_tube_radius_per_dim():
    """delta = 3 sqrt(var) + epsilon with a per-dim epsilon."""
    var = np.array([[0.04, 0.01], [0.0, 0.09]])
    np.testing.assert_allclose(
        tube_radius(var, [0.01, 0.02]), [[0.61, 0.32], [0.01, 0.92]], atol=EXACT
    )
    with pytest.raises(HMMInputError):
        tube_radius(var, -1.0)


def test_bad_method_and_dt_raise():
    """Unknown method or non-positive dt raise HMMInputError (a ValueError)."""
    with pytest.raises(ValueError, match="method"):
        generate(hand_model(), method="spline")
    with pytest.raises(ValueError, match="dt"):
        generate(hand_model(), dt=0.0)


def test_within_state_with_one_gaussian_per_state_is_zeta_as_the_general_form_gives() -> None:
    """M = 1 takes a shortcut (h = zeta): the same numbers as the general form's
    ``zeta c N / b`` on the same inputs, to the last bit."""
    from kinteach.hmm.blend import component_logpdf, within_state

    rng = np.random.default_rng(3)
    T, N = 400, 6
    x = np.linspace(0.0, 5.0, T)
    xmu, xxS = rng.uniform(0.0, 5.0, (N, 1)), rng.uniform(0.01, 1.0, (N, 1))
    zeta = rng.uniform(0.0, 1.0, (T, N))
    logb, logNc = component_logpdf(x, xmu, xxS, np.ones((N, 1)))
    general = zeta[:, :, None] * np.exp(logNc - logb[:, :, None])
    np.testing.assert_array_equal(within_state(zeta, x, xmu, xxS, np.ones((N, 1))), general)
