"""The documented spring and damping gains are stable (justin19's default mapping)."""

from __future__ import annotations

import numpy as np

from kinteach.retarget.simulate import MarkerSprings

SPECTRAL_TOL = 1e-6  # the step map's spectral radius may touch 1 only by rounding
FD_STEP = 1e-7  # state perturbation for the linearised step map
ENERGY_RISE_TOL = 1e-3  # relative: explicit spring forces may add a little energy per step
STEP_M = 0.05  # m, marker step change
SETTLED_FRACTION = 1e-3  # kinetic energy left after the settling time, of the initial energy
SETTLE_S = 3.0  # s


def _setup(justin, mapping):
    import mujoco

    from kinteach.retarget.model import build_floating_model

    fm = build_floating_model(
        justin, {s.marker: (s.link, s.offset) for s in mapping.springs}, mapping.joint_damping
    )
    springs = MarkerSprings(fm, mapping, justin.home)
    data = mujoco.MjData(fm.model)
    fm.set_joints(data, justin.home, np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0]))
    m0 = data.site_xpos[springs.sites].copy()  # markers at the home points: an equilibrium
    return fm, springs, data, m0


def test_linearised_step_map_is_stable_at_home(justin, mapping) -> None:
    """The closed loop's one-step map x_{k+1} = f(x_k), x = (qpos tangent, qvel) (50 states),
    linearised by finite differences at the home equilibrium, has spectral radius < 1: every
    mode of the springs + damping decays at the 1 ms step."""
    import mujoco

    fm, springs, data, m0 = _setup(justin, mapping)
    nv = fm.model.nv
    qpos0, zero = data.qpos.copy(), np.zeros_like(m0)

    def step(dx: np.ndarray) -> np.ndarray:
        data.qpos[:] = qpos0
        mujoco.mj_integratePos(fm.model, data.qpos, dx[:nv], 1.0)
        data.qvel[:] = dx[nv:]
        springs.step(data, m0, zero)
        out = np.zeros(2 * nv)
        mujoco.mj_differentiatePos(fm.model, out[:nv], 1.0, qpos0, data.qpos)
        out[nv:] = data.qvel
        return out

    f0 = step(np.zeros(2 * nv))
    A = np.empty((2 * nv, 2 * nv))  # (50, 50)
    for i in range(2 * nv):
        e = np.zeros(2 * nv)
        e[i] = FD_STEP
        A[:, i] = (step(e) - f0) / FD_STEP
    rho = np.abs(np.linalg.eigvals(A)).max()
    assert np.abs(f0).max() < 1e-9  # home is an equilibrium
    assert rho < 1.0 - SPECTRAL_TOL, rho


def test_energy_decays_after_a_step_change_of_the_markers(justin, mapping) -> None:
    """After every marker jumps 5 cm (in different directions), the stored energy
    E = qd^T M qd / 2 + sum K_i |m_i - p_i|^2 / 2 + k_p |q_home - q|^2 / 2 + k_b |log R|^2 / 2
    never grows (beyond the explicit step's rounding) and the robot comes to rest within 3 s
    (the jumped markers are mutually inconsistent, so some spring energy remains); no
    divergence."""
    import mujoco

    fm, springs, data, m0 = _setup(justin, mapping)
    rng = np.random.default_rng(1)
    d = rng.standard_normal(m0.shape)
    m = m0 + STEP_M * d / np.linalg.norm(d, axis=1, keepdims=True)
    zero = np.zeros_like(m)
    M = np.zeros((fm.model.nv, fm.model.nv))
    r = np.zeros(3)

    def energy(kinetic_only: bool = False) -> float:
        mujoco.mj_forward(fm.model, data)
        mujoco.mj_fullM(fm.model, data, M)  # MuJoCo 4: (m, d, dst)
        e = m - data.site_xpos[springs.sites]
        mujoco.mju_quat2Vel(r, data.qpos[3:7], 1.0)
        dq = justin.home - data.qpos[fm.qpos_index]
        if kinetic_only:
            return 0.5 * float(data.qvel @ M @ data.qvel)
        return 0.5 * float(
            data.qvel @ M @ data.qvel
            + np.sum(springs.K * e**2)
            + springs.k_p * dq @ dq
            + springs.k_b * r @ r
        )

    E = [energy()]
    for _ in range(round(SETTLE_S / fm.model.opt.timestep)):
        springs.step(data, m, zero)
        E.append(energy())
    E = np.array(E)
    assert np.all(np.isfinite(E))
    assert np.all(np.diff(E) <= ENERGY_RISE_TOL * E[0])
    assert energy(kinetic_only=True) < SETTLED_FRACTION * E[0]
