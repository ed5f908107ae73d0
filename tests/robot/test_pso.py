"""The vectorised PSO (seed 000 eq. 12-18) and the hip and knee ESCM design problems."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robot.design.escm import (
    HIP_BOUNDS,
    KNEE_BOUNDS,
    HipProblem,
    KneeProblem,
    evaluate_hip,
    evaluate_knee,
    optimise_hip,
    optimise_knee,
)
from robot.design.pso import inertia_weights, pso
from robot.errors import InputError
from robot.escm import HipESCM, KneeESCM

SEEDS = range(10)
rad = math.radians


@pytest.fixture(scope="module")
def hip_runs():
    """The paper's settings: 20 particles, 1000 iterations, bounds eq. 18."""
    return [optimise_hip(seed=s) for s in SEEDS]


@pytest.fixture(scope="module")
def knee_runs():
    """The paper's settings: 20 particles, 1000 iterations, bounds eq. 36."""
    return [optimise_knee(seed=s) for s in SEEDS]


# -- the general optimiser ----------------------------------------------------------------

def sphere(X):
    return np.sum((X - 0.3) ** 2, axis=1)


def rosenbrock(X):
    return (1 - X[:, 0]) ** 2 + 100 * (X[:, 1] - X[:, 0] ** 2) ** 2


def test_pso_finds_the_minimum_of_a_shifted_sphere_in_four_dimensions():
    r = pso(sphere, [(-5, 5)] * 4, iterations=300, seed=1)
    np.testing.assert_allclose(r.x, 0.3, atol=1e-4)
    assert r.objective < 1e-8 and r.feasible and r.margins == {}


def test_pso_finds_the_rosenbrock_valley_minimum():
    r = pso(rosenbrock, [(-2, 2), (-1, 3)], iterations=1000, seed=3)
    np.testing.assert_allclose(r.x, [1.0, 1.0], atol=2e-2)
    assert r.objective < 1e-3


def test_pso_meets_a_constraint_by_feasibility_rules():
    # minimise x^2 + y^2 subject to x + y >= 1: the optimum is (0.5, 0.5), value 0.5
    r = pso(lambda X: np.sum(X**2, axis=1), [(-2, 2), (-2, 2)],
            constraints=lambda X: X[:, 0] + X[:, 1] - 1.0, constraint_names=["sum"],
            iterations=500, seed=0)
    assert r.feasible and r.violation == 0
    assert r.objective == pytest.approx(0.5, abs=1e-5)
    assert 0 <= r.margins["sum"] < 1e-5


def test_pso_reports_an_unsatisfiable_constraint_as_infeasible():
    r = pso(sphere, [(0, 1), (0, 1)], constraints=lambda X: np.sum(X, axis=1) - 5.0,
            iterations=50, seed=0)
    assert not r.feasible
    assert r.violation == pytest.approx(3.0, abs=1e-6)     # best: x = (1, 1)
    assert r.margins["g0"] == pytest.approx(-3.0, abs=1e-6)


def test_pso_is_reproducible_for_a_seed_and_varies_between_seeds():
    a = pso(rosenbrock, [(-2, 2), (-1, 3)], iterations=50, seed=7)
    b = pso(rosenbrock, [(-2, 2), (-1, 3)], iterations=50, seed=7)
    c = pso(rosenbrock, [(-2, 2), (-1, 3)], iterations=50, seed=8)
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.history, b.history)
    assert not np.array_equal(a.history, c.history)
    g1 = pso(rosenbrock, [(-2, 2), (-1, 3)], iterations=50, seed=np.random.default_rng(7))
    np.testing.assert_array_equal(g1.x, a.x)


def test_positions_never_leave_the_bounds():
    bounds = np.array([(0.15, 0.2), (-3.0, -1.0), (10.0, 11.0)])
    seen = []

    def f(X):
        seen.append(X.copy())
        return np.sum((X - [0.0, 5.0, 20.0]) ** 2, axis=1)   # optimum outside the box

    r = pso(f, bounds, iterations=200, seed=2)
    allx = np.concatenate(seen)
    assert np.all(allx >= bounds[:, 0]) and np.all(allx <= bounds[:, 1])
    np.testing.assert_allclose(r.x, [0.15, -1.0, 11.0])


def test_history_has_one_entry_per_iteration_and_never_rises_once_feasible():
    r = pso(rosenbrock, [(-2, 2), (-1, 3)], particles=20, iterations=120, seed=0)
    assert r.history.shape == (120,) and r.iterations == 120
    assert r.evaluations == 20 * 121
    assert np.all(np.diff(r.history) <= 0)
    assert r.history[-1] == r.objective
    with pytest.raises(ValueError):
        r.history[0] = 0.0            # read-only


def test_inertia_weight_falls_linearly_from_0_95_to_0_4():
    w = inertia_weights(1000)
    assert w[0] == 0.95 and w[-1] == pytest.approx(0.4)
    assert np.allclose(np.diff(w), -(0.95 - 0.4) / 999)


def test_a_row_wise_objective_gives_the_same_result_as_a_vectorised_one():
    a = pso(sphere, [(-1, 1)] * 3, iterations=40, seed=5)
    b = pso(lambda x: float(np.sum((x - 0.3) ** 2)), [(-1, 1)] * 3, iterations=40, seed=5,
            vectorised=False)
    np.testing.assert_allclose(a.x, b.x)


def test_the_literal_eq_12_with_one_random_number_per_particle_also_runs():
    r = pso(sphere, [(-1, 1)] * 2, iterations=300, seed=0, scalar_random=True)
    assert r.objective < 1e-6


def test_stall_iterations_stop_a_converged_swarm_early():
    r = pso(sphere, [(-1, 1)] * 2, iterations=1000, seed=0, stall_iterations=30,
            tolerance=1e-12)
    assert r.iterations < 1000 and r.history.shape == (r.iterations,)


@pytest.mark.parametrize("kwargs, field", [
    ({"bounds": [(1, 0)]}, "bounds[0]"),
    ({"bounds": [(0, float("inf"))]}, "bounds[0]"),
    ({"bounds": [1, 2, 3]}, "bounds"),
    ({"bounds": [(0, 1)], "particles": 0}, "particles"),
    ({"bounds": [(0, 1)], "iterations": 2.5}, "iterations"),
    ({"bounds": [(0, 1)], "c1": float("nan")}, "c1"),
])
def test_bad_optimiser_options_are_refused_by_field(kwargs, field):
    with pytest.raises(InputError) as e:
        pso(sphere, **kwargs)
    assert e.value.field == field


def test_an_objective_of_the_wrong_shape_is_refused():
    with pytest.raises(InputError) as e:
        pso(lambda X: np.zeros(3), [(0, 1)], iterations=2)
    assert e.value.field == "objective"


# -- the seed 000 problems ----------------------------------------------------------------

def test_the_published_designs_score_163_55_mm_and_53_48_mm_and_meet_every_constraint():
    d_min, margins, _ = evaluate_hip(HipESCM(0.150, 0.158, 0.200, rad(150)))
    assert round(d_min * 1e3, 2) == 163.55 and margins["d1_min"] > 0
    rng, margins, _ = evaluate_knee(KneeESCM(0.094, 0.077, rad(66)))
    assert round(rng * 1e3, 2) == 53.48
    assert all(v >= 0 for v in margins.values()), margins


def test_pso_hip_minimum_lever_is_at_least_163_55_mm_for_10_seeds(hip_runs):
    for run in hip_runs:
        assert run.feasible, run.seed
        assert run.objective_m * 1e3 >= 163.55, (run.seed, run.objective_m)
        assert run.margins_m["d1_min"] > 0
        b = HIP_BOUNDS
        assert np.all(run.result.x >= b[:, 0]) and np.all(run.result.x <= b[:, 1])


def test_pso_knee_d2_range_is_at_most_53_48_mm_with_every_constraint_met_for_10_seeds(knee_runs):
    for run in knee_runs:
        assert run.feasible, (run.seed, dict(run.margins_m))
        assert run.objective_m * 1e3 <= 53.48, (run.seed, run.objective_m)
        assert all(v >= 0 for v in run.margins_m.values())
        m = run.metrics_m
        assert 0.015 <= m["d2_min"] and m["d2_max"] <= 0.080
        assert 0.060 <= m["screw_min"] and m["screw_max"] <= 0.230


def test_pso_knee_design_holds_its_limits_on_a_dense_sample(knee_runs):
    q = np.radians(np.linspace(-130, -10, 24001))
    for run in knee_runs[:3]:
        k = run.mechanism
        d2, ls = k.d2_m(q), k.screw_length_m(q)
        assert d2.min() >= 0.015 and d2.max() <= 0.080
        assert ls.min() >= 0.060 and ls.max() <= 0.230
        assert np.all(k.lever_m(q) > 0)
        assert d2.max() - d2.min() == pytest.approx(run.objective_m, abs=1e-9)


def test_no_random_hip_design_beats_the_swarm(hip_runs):
    rng = np.random.default_rng(123)
    b = HIP_BOUNDS
    X = b[:, 0] + rng.random((200_000, 4)) * (b[:, 1] - b[:, 0])
    best = HipProblem(b).d1_min_m(X).max()
    assert best <= min(r.objective_m for r in hip_runs) + 1e-12


def test_no_random_feasible_knee_design_beats_the_swarm(knee_runs):
    rng = np.random.default_rng(321)
    b = KNEE_BOUNDS
    X = b[:, 0] + rng.random((20_000, 3)) * (b[:, 1] - b[:, 0])
    prob = KneeProblem(b)
    ok = np.all(prob.constraints(X) >= 0, axis=1)
    assert ok.sum() > 0
    assert prob.objective(X)[ok].min() >= min(r.objective_m for r in knee_runs) - 1e-9


def test_knee_designs_with_the_same_nut_pivot_are_equivalent():
    # d2 and d_LS2 depend on (a2, b2, beta2) only through D2 = C2 - (a2 + b2 cos beta2,
    # b2 sin beta2): the knee problem has a curve of equal optima ("many solutions").
    a, b, beta = 0.094, 0.077, rad(66)
    dx, dy = a + b * math.cos(beta), b * math.sin(beta)
    beta2 = rad(75)
    b2 = dy / math.sin(beta2)
    a2 = dx - b2 * math.cos(beta2)
    q = np.radians(np.linspace(-130, -10, 50))
    k1, k2 = KneeESCM(a, b, beta), KneeESCM(a2, b2, beta2)
    np.testing.assert_allclose(k1.d2_m(q), k2.d2_m(q), atol=1e-14)
    np.testing.assert_allclose(k1.screw_length_m(q), k2.screw_length_m(q), atol=1e-14)


def test_design_runs_are_reproducible_per_seed():
    a = optimise_knee(seed=4, iterations=60)
    b = optimise_knee(seed=4, iterations=60)
    assert a.mechanism == b.mechanism
    np.testing.assert_array_equal(a.history_m, b.history_m)


def test_bounds_can_be_narrowed():
    b = np.array(HIP_BOUNDS)
    b[3] = rad(140), rad(145)
    r = optimise_hip(seed=0, iterations=100, bounds=b)
    assert rad(140) - 1e-12 <= r.mechanism.beta1_rad <= rad(145) + 1e-12
    b = np.array(KNEE_BOUNDS)
    b[0] = 0.090, 0.095
    k = optimise_knee(seed=0, iterations=60, bounds=b)
    assert 0.090 - 1e-12 <= k.mechanism.a2_m <= 0.095 + 1e-12


@pytest.mark.parametrize("bounds", [
    {"a1_mm": [150, 200]},                       # a mapping: the REST's, app.convert_escm's
    np.zeros((3, 2)),                            # the knee's shape
    [[0.2, 0.15], [0.15, 0.2], [0.15, 0.2], [2.0, 3.0]],   # low above high
    [[0.15, 0.2], [0.15, 0.2], [0.15, 0.2], [rad(100), 3.0]],  # beta1 below B1D1-D1C1
])
def test_bad_hip_search_boxes_are_refused(bounds):
    with pytest.raises(InputError) as e:
        optimise_hip(bounds=bounds, iterations=2)
    assert e.value.field == "bounds"


def test_bad_knee_search_boxes_and_ranges_are_refused():
    with pytest.raises(InputError) as e:
        optimise_knee(bounds=[[0.08, 0.5], [0.06, 0.1], [0.6, 1.8]], iterations=2)
    assert e.value.field == "bounds"
    with pytest.raises(InputError):
        optimise_knee(knee_min_rad=rad(-10), knee_max_rad=rad(-130), iterations=2)
