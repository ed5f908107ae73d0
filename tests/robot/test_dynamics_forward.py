"""Forward dynamics (robot.dynamics) against pinocchio and the inverse dynamics."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from robot.dynamics import (
    bias_forces,
    dynamics_constants,
    forward_dynamics,
    kinetic_energy,
    mass_matrix,
    potential_energy,
    rk4_step,
)
from robot.leg import make_leg
from robot.model import build_model, inverse_dynamics

LEGS = [
    dict(thigh_m=0.44, shank_m=0.345, hip_min_rad=0.0, hip_max_rad=math.radians(80),
         knee_min_rad=math.radians(-120),
         knee_max_rad=0.0, device="llr-ro-2018", posture="lying", body_mass_kg=55),
    dict(thigh_m=0.35, shank_m=0.38, hip_min_rad=0.0, hip_max_rad=math.radians(70),
         knee_min_rad=math.radians(-130),
         knee_max_rad=math.radians(-10), device="orthosis-2014", body_mass_kg=95, side="right"),
]


@pytest.fixture(params=range(len(LEGS)), ids=["llr-ro-2018", "orthosis-2014"])
def leg(request):
    return make_leg(**LEGS[request.param])


def _states(n, seed):
    rng = np.random.default_rng(seed)
    return (rng.uniform(-np.pi, np.pi, (n, 3)), rng.uniform(-4, 4, (n, 3)),
            rng.uniform(-80, 80, (n, 3)))


def test_forward_dynamics_equals_pinocchio_aba_on_random_states(leg):
    m = build_model(leg)
    data = m.model.createData()
    q, qd, tau = _states(200, 1)
    qdd = forward_dynamics(leg, q, qd, tau)
    for i in range(len(q)):
        ref = pin.aba(m.model, data, q[i], qd[i], tau[i])
        np.testing.assert_allclose(qdd[i], ref, rtol=1e-10, atol=1e-9)


def test_mass_matrix_equals_pinocchio_crba_and_is_symmetric_positive(leg):
    m = build_model(leg)
    data = m.model.createData()
    q, _, _ = _states(100, 2)
    M = mass_matrix(leg, q)
    for i in range(len(q)):
        ref = pin.crba(m.model, data, q[i])
        ref = np.triu(ref) + np.triu(ref, 1).T
        np.testing.assert_allclose(M[i], ref, rtol=1e-12, atol=1e-12)
        assert np.allclose(M[i], M[i].T)
        assert np.all(np.linalg.eigvalsh(M[i]) > 0)


def test_mass_times_acceleration_plus_bias_is_the_closed_form_inverse_dynamics_and_rnea(leg):
    m = build_model(leg)
    q, qd, qdd = _states(100, 3)
    tau = np.einsum("nij,nj->ni", mass_matrix(leg, q), qdd) + bias_forces(leg, q, qd)
    np.testing.assert_allclose(tau, inverse_dynamics(leg, q, qd, qdd), rtol=1e-10, atol=1e-9)
    np.testing.assert_allclose(tau, m.rnea(q, qd, qdd), rtol=1e-10, atol=1e-9)


def test_potential_energy_equals_pinocchio_and_its_minimum_is_minus_the_gravity_moments(leg):
    m = build_model(leg)
    data = m.model.createData()
    q, _, _ = _states(50, 4)
    for qi in q:
        assert potential_energy(leg, qi) == pytest.approx(
            pin.computePotentialEnergy(m.model, data, qi), abs=1e-10)
    K = dynamics_constants(leg)
    v_min = -sum(abs(complex(K[9 + 2 * i], K[10 + 2 * i])) for i in range(3))
    assert min(potential_energy(leg, qi) for qi in q) >= v_min


def _drift(leg, h, n, seed):
    K = dynamics_constants(leg)
    v_rest = -sum(abs(complex(K[9 + 2 * i], K[10 + 2 * i])) for i in range(3))
    rng = np.random.default_rng(seed)
    worst = 0.0
    for _ in range(6):
        q0 = rng.uniform([0.0, -2.0, -0.3], [1.4, 0.0, 0.5])
        v0 = rng.uniform(-1.0, 1.0, 3)
        e0 = kinetic_energy(leg, q0, v0) + potential_energy(leg, q0)
        q1, v1 = rk4_step(leg, q0, v0, np.zeros(3), h, n)
        e1 = kinetic_energy(leg, q1, v1) + potential_energy(leg, q1)
        worst = max(worst, abs(e1 - e0) / (e0 - v_rest))
    return worst


def test_energy_drift_over_10_s_at_1_khz_is_below_1e_6_with_two_rk4_substeps(leg):
    # free swing (no control, no friction) of hip, knee and a light foot: chaotic, the
    # hardest case; drift relative to the energy above the hanging rest
    two_substeps = _drift(leg, 0.5e-3, 20000, 5)
    one_step = _drift(leg, 1e-3, 10000, 5)
    assert two_substeps < 1e-6  # the simulator's default: two RK4 substeps per 1 ms tick
    assert one_step > 4 * two_substeps  # fourth order: halving h shrinks the drift
