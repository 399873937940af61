"""``CoupledDynamics.compute_all_terms``'s fast path on justin19 (mimic torso joint) against the
straightforward formula: ``forwardKinematics`` + ``computeJointJacobians`` on the robot's
model, ``computeAllTerms`` on the expanded model, reduced by G (``G^T M_full G``, ``G^T nle``,
``G^T g``)."""

from __future__ import annotations

import numpy as np
import pytest

from kinteach.robot import load_robot

N_STATES = 8
REL_TOL = 1e-12  # relative: the same recursions, other call order / product grouping (~1e-15)
SEED = 17


@pytest.fixture(scope="module")
def justin():
    return load_robot("justin19")


def _reference(justin, dyn, q: np.ndarray, qd: np.ndarray):
    """The straightforward computation, on fresh data."""
    import pinocchio as pin

    model, _ = justin.pinocchio()
    data = model.createData()
    pin.forwardKinematics(model, data, q, qd)
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    fdata = dyn.model.createData()
    qf, vf = dyn.full(q, qd)
    pin.computeAllTerms(dyn.model, fdata, qf, vf)
    Mf = np.triu(fdata.M) + np.triu(fdata.M, 1).T  # (nv_full, nv_full), upper triangle valid
    G = dyn.G
    return data, G.T @ Mf @ G, G.T @ fdata.nle, G.T @ fdata.g


def test_fast_all_terms_equal_the_reduced_expanded_model(justin) -> None:
    """On random states (including qd = 0 and repeated calls on the same data, so nothing
    stale survives) data.M (both triangles, symmetric to rounding), nle and g equal the
    reduced expanded model to 1e-12 relative, and the joint placements, velocities, joint
    Jacobians and frame placements equal forwardKinematics + computeJointJacobians exactly."""
    import pinocchio as pin

    model, data = justin.pinocchio()
    dyn = justin.dynamics()
    rng = np.random.default_rng(SEED)
    for i in range(N_STATES):
        q = rng.uniform(justin.q_min, justin.q_max)
        qd = np.zeros(model.nv) if i == 0 else rng.normal(size=model.nv)
        dyn.compute_all_terms(model, data, q, qd)
        pin.updateFramePlacements(model, data)
        ref, M, nle, g = _reference(justin, dyn, q, qd)
        assert np.abs(data.M - M).max() <= REL_TOL * np.abs(M).max()
        assert np.abs(data.M - data.M.T).max() <= REL_TOL * np.abs(M).max()  # BLAS rounding
        assert np.abs(data.nle - nle).max() <= REL_TOL * np.abs(nle).max()
        assert np.abs(data.g - g).max() <= REL_TOL * np.abs(g).max()
        assert np.array_equal(data.J, ref.J)
        for j in range(model.njoints):
            assert np.array_equal(data.oMi[j].homogeneous, ref.oMi[j].homogeneous)
            assert np.array_equal(data.v[j].vector, ref.v[j].vector)
        for f in range(model.nframes):
            assert np.array_equal(data.oMf[f].homogeneous, ref.oMf[f].homogeneous)


def test_fast_all_terms_on_a_robot_without_mimic_is_pinocchio() -> None:
    """Without mimic joints compute_all_terms is pin.computeAllTerms itself (G = I)."""
    import pinocchio as pin

    lwr = load_robot("lwr4")
    model, data = lwr.pinocchio()
    ref = model.createData()
    dyn = lwr.dynamics()
    assert not dyn.coupled
    rng = np.random.default_rng(SEED)
    q, qd = rng.uniform(lwr.q_min, lwr.q_max), rng.normal(size=model.nv)
    dyn.compute_all_terms(model, data, q, qd)
    pin.computeAllTerms(model, ref, q, qd)
    for name in ("M", "nle", "g", "J"):
        assert np.array_equal(getattr(data, name), getattr(ref, name)), name
