"""Tests of kinteach.control.stiffness ([Lee2011] eqs. 8-10: force law, potential, s, K)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad

from kinteach.control.orientation import rotation_exp
from kinteach.control.stiffness import (
    FrameError,
    TubeStiffness,
    _frame_wrench,
    logcosh_integral,
    tube_potential,
    tube_stiffness_matrix,
    tube_terms,
    tube_torque,
)
from kinteach.errors import InputError

# Table II of [Lee2011] (hand position, hand orientation), with tube radii of 5 cm / 0.2 rad.
HAND_T = TubeStiffness(k0=1500.0, kl=1500.0, Fmax=30.0, delta=0.05)
HAND_R = TubeStiffness(k0=100.0, kl=100.0, Fmax=3.0, delta=0.2)
TORSO_R = TubeStiffness(k0=800.0, kl=1600.0, Fmax=3.0, delta=0.1)

FD_H = 1e-6  # central-difference step (m, rad): truncation ~h^2 f''' ~ 1e-9 relative
FD_TOL = 1e-6  # relative agreement of analytic and central-difference derivatives
CLOSED = 1e-10  # closed-form potential vs adaptive quadrature (quad's epsabs 1e-13)


def _fd(fun, x: float, h: float = FD_H) -> float:
    return (fun(x + h) - fun(x - h)) / (2.0 * h)


# --- scalar law --------------------------------------------------------------------------------


@pytest.mark.parametrize("chi", [HAND_T, HAND_R, TORSO_R])
def test_force_is_odd_with_slope_k0_at_zero(chi: TubeStiffness) -> None:
    """f(-x) = -f(x), f(0) = 0, f'(0) = k0."""
    x = np.linspace(-3 * chi.delta - 0.5, 3 * chi.delta + 0.5, 401)
    np.testing.assert_allclose(chi.force(-x), -chi.force(x), atol=1e-12)
    assert chi.force_scalar(0.0) == 0.0
    assert chi.stiffness_scalar(0.0) == pytest.approx(chi.k0, rel=1e-15)
    assert _fd(chi.force_scalar, 0.0, 1e-8) == pytest.approx(chi.k0, rel=1e-6)


@pytest.mark.parametrize("chi", [HAND_T, HAND_R, TORSO_R])
def test_force_and_slope_continuous_at_the_tube_border(chi: TubeStiffness) -> None:
    """f and f' have equal limits from inside and outside |x| = delta (f is C^1)."""
    d, h = chi.delta, 1e-10
    for sign in (1.0, -1.0):
        inside, outside = sign * (d - h), sign * (d + h)
        assert chi.force_scalar(outside) - chi.force_scalar(inside) == pytest.approx(0.0, abs=1e-6)
        k_in, k_out = chi.stiffness_scalar(inside), chi.stiffness_scalar(outside)
        assert k_out - k_in == pytest.approx(0.0, abs=1e-6 * chi.k0)


@pytest.mark.parametrize("chi", [HAND_T, HAND_R, TORSO_R])
def test_far_outside_the_stiffness_tends_to_kl(chi: TubeStiffness) -> None:
    """df/dx -> kl far outside the tube (ln cosh u ~ |u| - ln 2): the wall has slope kl."""
    x_far = chi.delta + 20.0 * chi.Fmax / chi.kl
    assert chi.stiffness_scalar(x_far) == pytest.approx(chi.kl, rel=1e-12)
    assert _fd(chi.force_scalar, x_far) == pytest.approx(chi.kl, rel=1e-6)


@pytest.mark.parametrize("chi", [HAND_T, HAND_R, TORSO_R])
def test_stiffness_matches_finite_differences(chi: TubeStiffness) -> None:
    """Analytic df/dx equals the central difference of f away from the border."""
    for x in np.linspace(-4 * chi.delta, 4 * chi.delta, 37):
        if abs(abs(x) - chi.delta) < 10 * FD_H:
            continue
        fd = _fd(chi.force_scalar, float(x))
        assert chi.stiffness_scalar(float(x)) == pytest.approx(fd, rel=FD_TOL, abs=1e-6)


@pytest.mark.parametrize("chi", [HAND_T, HAND_R, TORSO_R])
def test_potential_derivative_is_the_force(chi: TubeStiffness) -> None:
    """dV_s/dx = f (central differences of the closed form)."""
    for x in np.linspace(-4 * chi.delta, 4 * chi.delta, 37):
        fd = _fd(lambda v: float(chi.potential(v)), float(x), 1e-5)
        assert fd == pytest.approx(chi.force_scalar(float(x)), rel=1e-6, abs=1e-6)


@pytest.mark.parametrize("chi", [HAND_T, TORSO_R])
def test_potential_closed_form_equals_quadrature(chi: TubeStiffness) -> None:
    """V_s(x) = int_0^x f by adaptive quadrature (split at the border), even in x."""
    for x in (0.3 * chi.delta, chi.delta, 1.7 * chi.delta, 6.0 * chi.delta):
        ref = quad(chi.force_scalar, 0.0, min(x, chi.delta), epsabs=1e-13, epsrel=1e-13)[0]
        if x > chi.delta:
            ref += quad(chi.force_scalar, chi.delta, x, epsabs=1e-13, epsrel=1e-13)[0]
        assert float(chi.potential(x)) == pytest.approx(ref, rel=CLOSED, abs=1e-12)
        assert float(chi.potential(-x)) == pytest.approx(ref, rel=CLOSED, abs=1e-12)


def test_logcosh_integral_series_and_closed_form_agree() -> None:
    """L(u) = int_0^u ln cosh: continuous across the series/closed-form switch, L(0) = 0."""
    assert float(logcosh_integral(0.0)) == 0.0
    u = np.array([1e-3 * (1 - 1e-9), 1e-3, 0.5, 3.0, 40.0])
    ref = [quad(lambda v: np.log(np.cosh(v)), 0, b, epsabs=1e-15, epsrel=1e-13)[0] for b in u]
    np.testing.assert_allclose(logcosh_integral(u), ref, rtol=1e-9, atol=1e-15)


def test_force_and_slope_equal_eq8_written_out() -> None:
    """``force`` / ``stiffness`` (elementwise, the one scalar law per element) equal eq. 8 and
    its derivative written out here in numpy, inside and outside the tube, for both signs."""
    x = np.linspace(-0.4, 0.4, 81)
    k0, kl, F, delta = HAND_T.k0, HAND_T.kl, HAND_T.Fmax, HAND_T.delta
    out = np.maximum(np.abs(x) - delta, 0.0)
    f = F * np.tanh(k0 * x / F) + np.sign(x) * F * np.log(np.cosh(kl * out / F))
    df = k0 / np.cosh(k0 * x / F) ** 2 + kl * np.tanh(kl * out / F)
    np.testing.assert_allclose(HAND_T.force(x), f, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(HAND_T.stiffness(x), df, rtol=1e-12, atol=1e-12)
    assert HAND_T.force(x.reshape(9, 9)).shape == (9, 9)


def test_no_wall_with_infinite_delta_and_no_overflow() -> None:
    """delta = inf: f saturates at Fmax; huge errors give finite values (no cosh overflow)."""
    chi = TubeStiffness(1500.0, 1500.0, 30.0, float("inf"))
    assert chi.force_scalar(10.0) == pytest.approx(30.0)
    assert np.isfinite(HAND_T.force_scalar(1e4)) and np.isfinite(float(HAND_T.potential(1e4)))


@pytest.mark.parametrize(
    "kwargs", [{"k0": 0.0}, {"kl": -1.0}, {"Fmax": float("nan")}, {"delta": -0.1}]
)
def test_bad_parameters_are_input_errors(kwargs: dict) -> None:
    """Non-positive k0, kl, Fmax or negative delta raise InputError naming the field."""
    args = {"k0": 1.0, "kl": 1.0, "Fmax": 1.0, "delta": 0.1} | kwargs
    with pytest.raises(InputError, match=next(iter(kwargs))):
        TubeStiffness(**args)


# --- Cartesian potentials on a small analytic arm ------------------------------------------------

# A 3-joint spatial arm (axes z, y, x in the local frames) and the planar 3-link arm (all z).
SPATIAL = (((0, 0, 1), (0.0, 0.0, 0.3)), ((0, 1, 0), (0.4, 0.0, 0.0)), ((1, 0, 0), (0.35, 0.1, 0)))
PLANAR = (((0, 0, 1), (0.5, 0.0, 0.0)), ((0, 0, 1), (0.4, 0.0, 0.0)), ((0, 0, 1), (0.3, 0, 0)))


def _fk(chain, q: np.ndarray) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Every link frame after joint i: (p, R, J (6, nv) world-aligned at that frame's origin)."""
    R, p = np.eye(3), np.zeros(3)
    axes, origins, out = [], [], []
    for (axis, offset), qi in zip(chain, q, strict=True):
        z = R @ np.asarray(axis, float)  # world joint axis
        axes.append(z)
        origins.append(p.copy())
        R = R @ rotation_exp(np.asarray(axis, float) * qi)
        p = p + R @ np.asarray(offset, float)
        J = np.zeros((6, len(q)))
        for i, (zi, oi) in enumerate(zip(axes, origins, strict=True)):
            J[:3, i] = np.cross(zi, p - oi)
            J[3:, i] = zi
        out.append((p.copy(), R.copy(), J))
    return out


def _frames(chain, q: np.ndarray, q_d: np.ndarray) -> list[FrameError]:
    """Elbow (frame 2, position only), hand (frame 3, pose) and link 1 (orientation only)."""
    cur, des = _fk(chain, q), _fk(chain, q_d)
    (p1, R1, J1), (p2, _, J2), (p3, R3, J3) = cur
    (pd1, Rd1, _), (pd2, _, _), (pd3, Rd3, _) = des
    return [
        FrameError(J1, None, None, R1, Rd1, None, TORSO_R),
        FrameError(J2, p2, pd2, None, None, HAND_T, None),
        FrameError(J3, p3, pd3, R3, Rd3, HAND_T, HAND_R),
    ]


def _grad_fd(fun, q: np.ndarray, h: float = FD_H) -> np.ndarray:
    g = np.zeros((np.size(fun(q)), q.size))
    for i in range(q.size):
        e = np.zeros(q.size)
        e[i] = h
        g[:, i] = (np.atleast_1d(fun(q + e)) - np.atleast_1d(fun(q - e))) / (2 * h)
    return g


ARMS = [("planar", PLANAR), ("spatial", SPATIAL)]
OFFSETS = [0.01, 0.15, 0.6]  # joint offsets: inside the tubes, around the borders, far outside


@pytest.mark.parametrize(("name", "chain"), ARMS)
@pytest.mark.parametrize("offset", OFFSETS)
def test_tube_torque_is_the_gradient_of_the_potential(name: str, chain, offset: float) -> None:
    """s(q, q_d) = d/dq sum_i V_c,i (eq. 10), against central differences of tube_potential."""
    rng = np.random.default_rng(int(offset * 100))
    q_d = rng.uniform(-1.0, 1.0, 3)
    q = q_d + offset * rng.choice([-1.0, 1.0], 3) * rng.uniform(0.5, 1.0, 3)
    s = tube_torque(_frames(chain, q, q_d))
    fd = _grad_fd(lambda v: tube_potential(_frames(chain, v, q_d)), q)[0]
    np.testing.assert_allclose(s, fd, rtol=FD_TOL, atol=1e-6)


@pytest.mark.parametrize(("name", "chain"), ARMS)
@pytest.mark.parametrize("offset", OFFSETS)
def test_stiffness_matrix_is_gauss_newton_part_of_ds_dq(name: str, chain, offset: float) -> None:
    """K = sym(ds/dq - d/dq(J(q)^T w)|w fixed): the exact Hessian minus the dJ term."""
    rng = np.random.default_rng(7 + int(offset * 100))
    q_d = rng.uniform(-1.0, 1.0, 3)
    q = q_d + offset * rng.choice([-1.0, 1.0], 3) * rng.uniform(0.5, 1.0, 3)
    frames = _frames(chain, q, q_d)
    K = tube_stiffness_matrix(frames)
    ds = _grad_fd(lambda v: tube_torque(_frames(chain, v, q_d)), q)  # (nv, nv)
    # The dJ term: the same wrenches w_i, frozen, with the Jacobians moving.
    ws = [_frame_wrench(fe)[0] for fe in frames]

    def jt_w(v: np.ndarray) -> np.ndarray:
        return sum(fe.J.T @ w for fe, w in zip(_frames(chain, v, q_d), ws, strict=True))

    dJ = _grad_fd(jt_w, q)
    exact = ds - dJ
    np.testing.assert_allclose(K, 0.5 * (exact + exact.T), rtol=1e-5, atol=1e-4)
    np.testing.assert_allclose(K, K.T, atol=1e-12)
    assert np.linalg.eigvalsh(K).min() >= -1e-9  # PSD


@pytest.mark.parametrize(("name", "chain"), ARMS)
def test_at_the_reference_torque_is_zero_and_K_is_exact(name: str, chain) -> None:
    """q = q_d: zero errors give s = 0 without NaN and K = ds/dq exactly (no dJ term)."""
    q_d = np.array([0.3, -0.4, 0.8])
    frames = _frames(chain, q_d, q_d)
    s, K = tube_terms(frames)
    assert np.all(np.isfinite(s)) and np.all(np.isfinite(K))
    np.testing.assert_allclose(s, 0.0, atol=1e-12)
    ds = _grad_fd(lambda v: tube_torque(_frames(chain, v, q_d)), q_d)
    np.testing.assert_allclose(K, ds, rtol=1e-6, atol=1e-5)


def test_radial_tangential_flat_is_the_matrix_row_by_row() -> None:
    """``_radial_tangential_flat`` lists ``k_r a a^T + k_t (I - a a^T)`` row by row (the
    matrix formula) for random unit axes."""
    from kinteach.control.stiffness import _radial_tangential_flat

    rng = np.random.default_rng(4)
    for _ in range(10):
        a = rng.normal(size=3)
        a /= np.linalg.norm(a)
        k_r, k_t = rng.uniform(0.0, 2000.0, size=2)
        ax = tuple(float(v) for v in a)
        flat = _radial_tangential_flat(float(k_r), float(k_t), ax)
        ref = k_r * np.outer(a, a) + k_t * (np.eye(3) - np.outer(a, a))
        assert np.allclose(np.reshape(flat, (3, 3)), ref, rtol=0, atol=1e-12 * 2000.0)
