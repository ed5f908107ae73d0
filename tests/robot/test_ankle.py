"""The 2R1T ankle mechanism (seed 003): kinematics, Jacobian, transmission indices, Table 2.

The map of k is written as a PNG to ``$REHAB_ARTIFACTS`` (default ``<repo>/artifacts``).
"""

from __future__ import annotations

import math
import os
import struct
import zlib
from pathlib import Path

import numpy as np
import pytest

from robot.ankle import (
    CASE_LIMBS,
    LAMBDA_BOUNDS,
    PSI_RANGE_RAD,
    TABLE2_LAMBDAS,
    TABLE2_MEAN_INDEX,
    THETA_RANGE_RAD,
    AnkleDesign,
    AnkleJoints,
    feasible_r_range,
    forward_kinematics,
    generalized_jacobian,
    index_map,
    inverse_kinematics,
    local_index,
    make_design,
    mean_index,
    mid_r,
    reachable_r,
    rotation_matrix,
)
from robot.design.ankle import (
    optimise_design,
)
from robot.errors import InputError

TABLE2 = make_design(TABLE2_LAMBDAS)


def random_poses(design: AnkleDesign, n: int, seed: int) -> np.ndarray:
    """``(n, 3)`` poses (r, psi, theta) inside the task workspace and the feasible r range."""
    rng = np.random.default_rng(seed)
    lo, hi = feasible_r_range(design)
    pad = 0.02 * (hi - lo)
    return np.column_stack([
        rng.uniform(lo + pad, hi - pad, n),
        rng.uniform(*PSI_RANGE_RAD, n),
        rng.uniform(*THETA_RANGE_RAD, n),
    ])


def platform_pose(design: AnkleDesign, r, psi, theta) -> tuple[np.ndarray, np.ndarray]:
    """O' and R, straight from eq. 1-2 (independent of the module's screws)."""
    o = r * np.array([0.0, -math.sin(psi), math.cos(psi)])
    return o, rotation_matrix(psi, theta)


# --------------------------------------------------------------------------------------
# design variables
# --------------------------------------------------------------------------------------
def test_a_design_needs_exactly_six_lambdas():
    with pytest.raises(InputError) as err:
        make_design([1.0, 1.0, 2.5, 5.5, 4.5])
    assert err.value.field == "lambdas"
    assert err.value.value == 5
    assert "6" in err.value.allowed


@pytest.mark.parametrize("index", range(6))
def test_each_lambda_outside_eq_24_is_refused_with_its_list_index(index):
    lo, hi = LAMBDA_BOUNDS[index]
    for bad in (lo - 1e-3, hi + 1e-3, float("nan")):
        values = list(TABLE2_LAMBDAS)
        values[index] = bad
        with pytest.raises(InputError) as err:
            make_design(values)
        assert err.value.field == f"lambdas[{index}]"
        assert f"{lo:g}..{hi:g}" in err.value.allowed


def test_the_bounds_of_eq_24_themselves_are_accepted():
    assert make_design([b[0] for b in LAMBDA_BOUNDS]).lambda1 == 0.5
    assert make_design([b[1] for b in LAMBDA_BOUNDS]).lambdas[-1] == 2.0


def test_a_design_is_immutable():
    with pytest.raises(AttributeError):
        TABLE2.lambda1 = 0.8  # type: ignore[misc]


# --------------------------------------------------------------------------------------
# inverse and forward kinematics
# --------------------------------------------------------------------------------------
def test_eq_1_is_a_rotation_about_x_then_about_the_moved_y_axis():
    psi, theta = 0.3, -0.7
    cx, sx, cy, sy = math.cos(psi), math.sin(psi), math.cos(theta), math.sin(theta)
    Rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    Ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    np.testing.assert_allclose(rotation_matrix(psi, theta), Rx @ Ry, atol=1e-15)


def test_every_link_of_the_inverse_kinematics_has_its_design_length():
    d = TABLE2
    for r, psi, theta in random_poses(d, 50, seed=1):
        q = inverse_kinematics(d, r, psi, theta)
        o, R = platform_pose(d, r, psi, theta)
        A = {1: o + R @ [1, 0, 0], 3: o + R @ [-1, 0, 0],
             2: o + R @ [0, d.a2, 0], 4: o + R @ [0, -d.a2, 0]}
        # RRR limbs: B_i, the elbow from alpha_i in the bracket plane, A_i
        v = np.array([0.0, math.cos(psi), math.sin(psi)])
        w0 = np.array([0.0, -math.sin(psi), math.cos(psi)])
        for i, alpha, bx in ((1, q.alpha1_rad, d.b1), (3, q.alpha3_rad, -d.b1)):
            B = np.array([bx, 0.0, 0.0])
            P = B + d.l11 * (math.cos(alpha) * np.array([1.0, 0, 0]) + math.sin(alpha) * w0)
            assert np.linalg.norm(A[i] - P) == pytest.approx(d.l21, abs=1e-12)
            assert abs((A[i] - B) @ v) < 1e-12  # A_i lies in the bracket plane
        # P-S-S limbs: slider at B_i + q z, rod l22, perpendicular to x
        for i, q_i, by in ((2, q.q2, d.b2), (4, q.q4, -d.b2)):
            P = np.array([0.0, by, q_i])
            assert np.linalg.norm(A[i] - P) == pytest.approx(d.l22, abs=1e-12)
            assert A[i][2] > P[2]  # eq. 5's root: the slider is below the S joint


def test_inverse_kinematics_is_vectorised_and_agrees_with_single_poses():
    poses = random_poses(TABLE2, 12, seed=2)
    batch = inverse_kinematics(TABLE2, poses[:, 0], poses[:, 1], poses[:, 2]).as_array()
    single = np.array([inverse_kinematics(TABLE2, *p).as_array() for p in poses])
    np.testing.assert_allclose(batch, single, atol=1e-14)
    assert batch.shape == (12, 4)


def test_forward_kinematics_by_a_numerical_solve_agrees_with_inverse_kinematics():
    worst = 0.0
    for r, psi, theta in random_poses(TABLE2, 25, seed=3):
        pose = forward_kinematics(TABLE2, inverse_kinematics(TABLE2, r, psi, theta))
        worst = max(worst, abs(pose.r - r), abs(pose.psi_rad - psi), abs(pose.theta_rad - theta))
    print(f"FK vs IK, 25 random poses: worst pose error {worst:.2e}")
    assert worst < 1e-9


def test_forward_kinematics_refuses_four_actuators_that_disagree():
    q = inverse_kinematics(TABLE2, 5.0, 0.1, 0.2)
    bad = AnkleJoints(q.alpha1_rad, q.q2 + 0.05, q.alpha3_rad, q.q4)
    with pytest.raises(InputError) as err:
        forward_kinematics(TABLE2, bad)
    assert err.value.field == "joints"


def test_an_unreachable_translation_is_refused_with_the_reachable_interval():
    lo, hi = reachable_r(TABLE2, 0.0, 0.0)
    with pytest.raises(InputError) as err:
        inverse_kinematics(TABLE2, hi + 0.1, 0.0, 0.0)
    assert err.value.field == "r"
    assert f"{hi:.6g}" in err.value.allowed
    # just inside the interval assembles
    inverse_kinematics(TABLE2, hi - 1e-6, 0.0, 0.0)
    inverse_kinematics(TABLE2, lo + 1e-6, 0.0, 0.0)


def test_an_unreachable_orientation_names_the_angle_and_a_batch_names_the_index():
    with pytest.raises(InputError) as err:
        inverse_kinematics(TABLE2, 5.0, math.radians(80.0), 0.0)
    assert err.value.field == "psi_rad"  # SI: the REST boundary names it psi_deg, in degrees
    assert err.value.value == pytest.approx(math.radians(80.0))
    assert err.value.params["limbs"] == [2] and err.value.params["r_lo"] >= err.value.params["r_hi"]
    with pytest.raises(InputError) as err:
        inverse_kinematics(TABLE2, [5.0, 5.0, 9.0], 0.0, 0.0)
    assert err.value.field == "r[2]"
    with pytest.raises(InputError) as err:
        inverse_kinematics(TABLE2, float("nan"), 0.0, 0.0)
    assert err.value.field == "r"


def test_eq_9_range_is_where_every_pose_of_the_task_workspace_assembles():
    lo, hi = feasible_r_range(TABLE2)
    psi = np.radians(np.linspace(-20, 20, 41))
    theta = np.radians(np.linspace(-40, 40, 161))
    P, T = np.meshgrid(psi, theta, indexing="ij")
    eps = 1e-6
    for r in np.linspace(lo + eps, hi - eps, 7):
        inverse_kinematics(TABLE2, r, P, T)  # raises if any pose fails
    # brute force: just outside the range some pose of the box fails
    for r in (lo - 1e-3, hi + 1e-3):
        assert not np.all(np.isfinite(index_map(TABLE2, psi, theta, r=r)))
    print(f"Table 2 design: eq. 9 range of r = ({lo:.4f}, {hi:.4f}) a1, mid {mid_r(TABLE2):.4f}")


# --------------------------------------------------------------------------------------
# generalized Jacobian
# --------------------------------------------------------------------------------------
def test_the_velocity_jacobian_agrees_with_finite_differences_of_the_inverse_kinematics():
    h = 1e-6
    worst = 0.0
    for x in random_poses(TABLE2, 20, seed=4):
        Jv = generalized_jacobian(TABLE2, *x).velocity_jacobian()
        fd = np.empty((4, 3))
        for k in range(3):
            e = np.zeros(3)
            e[k] = h
            qp = inverse_kinematics(TABLE2, *(x + e)).as_array()
            qm = inverse_kinematics(TABLE2, *(x - e)).as_array()
            fd[:, k] = (qp - qm) / (2 * h)
        worst = max(worst, float(np.max(np.abs(Jv - fd))))
    print(f"velocity Jacobian vs central differences: worst entry error {worst:.2e}")
    assert worst < 1e-7


def test_the_generalized_jacobian_maps_the_finite_difference_twist_to_the_joint_rates():
    """J S = A rho (eq. 13-14): S from differences of eq. 1-2, rho = (qdot, 0)."""
    h = 1e-6
    rng = np.random.default_rng(5)
    for x in random_poses(TABLE2, 10, seed=6):
        xdot = rng.normal(size=3)
        o1, R1 = platform_pose(TABLE2, *(x + h * xdot))
        o0, R0 = platform_pose(TABLE2, *(x - h * xdot))
        _, R = platform_pose(TABLE2, *x)
        Om = (R1 - R0) / (2 * h) @ R.T
        S = np.concatenate([(o1 - o0) / (2 * h), [Om[2, 1], Om[0, 2], Om[1, 0]]])
        qdot = (inverse_kinematics(TABLE2, *(x + h * xdot)).as_array()
                - inverse_kinematics(TABLE2, *(x - h * xdot)).as_array()) / (2 * h)
        gj = generalized_jacobian(TABLE2, *x)
        rho = np.concatenate([qdot, np.zeros(3)])
        np.testing.assert_allclose(gj.J @ S, gj.A @ rho, atol=1e-7)
        np.testing.assert_allclose(gj.twist_basis @ xdot, S, atol=1e-7)


def test_the_unit_screws_are_unit_and_table_1_cases_are_full_rank_in_the_task_workspace():
    x = random_poses(TABLE2, 30, seed=7)
    gj = generalized_jacobian(TABLE2, x[:, 0], x[:, 1], x[:, 2])
    forces = np.linalg.norm(gj.W[:, :3, :6], axis=1)  # actuation 1-4, x force, v force
    np.testing.assert_allclose(forces, 1.0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(gj.W[:, 3:, 6], axis=1), 1.0)  # the couple
    assert np.all(np.abs(gj.W[:, :3, 6]) == 0.0)
    for case in (1, 2, 3, 4):
        Wc = gj.case_wrenches(case)
        assert Wc.shape == (30, 6, 6)
        assert np.all(np.linalg.matrix_rank(Wc) == 6)
    with pytest.raises(InputError):
        gj.case_wrenches(5)


# --------------------------------------------------------------------------------------
# transmission indices
# --------------------------------------------------------------------------------------
def test_each_output_twist_is_the_platform_motion_with_the_other_two_actuators_locked():
    """Columns 1-3 of W_chi^-T (eq. 16) against the velocity Jacobian's own inverse."""
    for x in random_poses(TABLE2, 5, seed=8):
        gj = generalized_jacobian(TABLE2, *x)
        Jv = gj.velocity_jacobian()
        for case, limbs in enumerate(CASE_LIMBS, start=1):
            T = np.linalg.inv(gj.case_wrenches(case)).T
            rows = [i - 1 for i in limbs]
            for j in range(3):
                e = np.zeros(3)
                e[j] = 1.0
                S = gj.twist_basis @ np.linalg.solve(Jv[rows], e)
                t = T[:, j]
                # parallel (same screw): S = c t
                c = (S @ t) / (t @ t)
                np.testing.assert_allclose(S, c * t, atol=1e-9 * max(1.0, abs(c)))


def test_the_input_index_of_an_rrr_limb_is_the_sine_of_its_transmission_angle():
    r, psi, theta = 4.6, 0.2, -0.5
    li = local_index(TABLE2, r, psi, theta)
    q = inverse_kinematics(TABLE2, r, psi, theta)
    o, R = platform_pose(TABLE2, r, psi, theta)
    w0 = np.array([0.0, -math.sin(psi), math.cos(psi)])
    sines = []
    for alpha, bx, A in ((q.alpha1_rad, TABLE2.b1, o + R @ [1, 0, 0]),
                         (q.alpha3_rad, -TABLE2.b1, o + R @ [-1, 0, 0])):
        w1 = math.cos(alpha) * np.array([1.0, 0, 0]) + math.sin(alpha) * w0
        w2 = (A - (np.array([bx, 0, 0]) + TABLE2.l11 * w1)) / TABLE2.l21
        sines.append(np.linalg.norm(np.cross(w1, w2)))
    cosines = []
    for by, A in ((TABLE2.b2, o + R @ [0, TABLE2.a2, 0]), (-TABLE2.b2, o + R @ [0, -TABLE2.a2, 0])):
        cy = A[1] - by
        cosines.append(math.sqrt(TABLE2.l22**2 - cy**2) / TABLE2.l22)
    iti_limb = {1: sines[0], 3: sines[1], 2: cosines[0], 4: cosines[1]}
    for case, limbs in enumerate(CASE_LIMBS):
        assert li.iti[case] == pytest.approx(min(iti_limb[i] for i in limbs), abs=1e-12)


def test_a_rod_at_its_reach_kills_its_cases_but_the_redundant_actuator_keeps_k_positive():
    # limb 2 (P-S-S) reaches its singularity (rod perpendicular to its slider) at the upper
    # end of reachable_r for psi > 0: |c_y,2| -> l22
    psi, theta = math.radians(40.0), 0.0
    lo, hi = reachable_r(TABLE2, psi, theta)
    li = local_index(TABLE2, hi - 1e-9, psi, theta)
    with_limb2 = [c for c, limbs in enumerate(CASE_LIMBS) if 2 in limbs]
    without = [c for c, limbs in enumerate(CASE_LIMBS) if 2 not in limbs]
    assert max(li.k_cases[c] for c in with_limb2) < 1e-3
    assert li.k > 0.3 and li.case - 1 in without


def test_all_indices_lie_in_zero_one_and_k_is_the_best_case():
    x = random_poses(TABLE2, 200, seed=9)
    li = local_index(TABLE2, x[:, 0], x[:, 1], x[:, 2])
    for part in (li.iti, li.oti, li.cti, li.k_cases):
        assert np.all((part >= 0) & (part <= 1 + 1e-12))
    np.testing.assert_allclose(li.k_cases, li.iti * li.oti * li.cti)
    np.testing.assert_allclose(li.k, li.k_cases.max(-1))
    assert np.all(li.k_cases[np.arange(200), li.case - 1] == li.k)


def test_the_index_map_is_symmetric_in_psi_and_theta_as_fig_6b_says():
    psi = np.radians(np.linspace(-20, 20, 21))
    theta = np.radians(np.linspace(-40, 40, 41))
    k = index_map(TABLE2, psi, theta)
    np.testing.assert_allclose(k, k[::-1, :], atol=1e-12)
    np.testing.assert_allclose(k, k[:, ::-1], atol=1e-12)


# --------------------------------------------------------------------------------------
# Table 2, Fig. 6(b), Fig. 7
# --------------------------------------------------------------------------------------
def test_the_mean_index_at_table_2s_design_is_close_to_the_published_0_7283():
    """Eq. 25 at r = the middle of eq. 9's range.

    Tolerance 0.003: the paper does not say how it integrated.  For this design the plain
    average of k on a 1-degree grid of nodes is 0.7265 and the converged integral 0.7295, a
    spread of 0.003; the three printed decimals of Table 2's lambdas move k-bar by < 1e-4.
    """
    k_bar = mean_index(TABLE2)
    fine = mean_index(TABLE2, n_psi=80, n_theta=160)
    gap = k_bar - TABLE2_MEAN_INDEX
    print(f"mean index at Table 2's design: {k_bar:.5f} (80x160 grid: {fine:.5f}); "
          f"paper {TABLE2_MEAN_INDEX}; gap {gap:+.5f} ({100 * gap / TABLE2_MEAN_INDEX:+.2f} %)")
    assert abs(fine - k_bar) < 1e-4  # the default grid has converged
    assert abs(gap) < 3e-3


def test_k_at_table_2s_design_varies_within_fig_6bs_range_and_peaks_in_the_centre():
    psi = np.radians(np.linspace(-20, 20, 41))
    theta = np.radians(np.linspace(-40, 40, 81))
    k = index_map(TABLE2, psi, theta)
    print(f"k over the task workspace: {k.min():.3f}..{k.max():.3f} (Fig. 6(b): 0.6..0.85)")
    assert 0.6 <= k.min() and k.max() <= 0.85
    centre = k[15:26, 30:51].mean()
    assert centre > k.mean()


def test_the_mean_index_falls_and_rises_with_the_lambdas_as_fig_7_says():
    """Fig. 7: f = 1 - k-bar decreases with lambda1, lambda3, lambda5 and increases with
    lambda4, the others at Table 2's values (a coarse grid suffices for the signs)."""
    slopes = {}
    for i in (0, 2, 3, 4):
        lo, hi = LAMBDA_BOUNDS[i]
        f = []
        for value in np.linspace(lo, hi, 5):
            lambdas = list(TABLE2_LAMBDAS)
            lambdas[i] = value
            f.append(1 - mean_index(make_design(lambdas), n_psi=10, n_theta=20))
        slopes[i + 1] = np.sign(np.diff(f))
    assert np.all(slopes[1] < 0) and np.all(slopes[3] < 0) and np.all(slopes[5] < 0)
    assert np.all(slopes[4] > 0)


def test_the_volume_reading_of_eq_25_also_averages_over_r_and_is_lower():
    k_mid = mean_index(TABLE2)
    k_vol = mean_index(TABLE2, r="range", n_psi=20, n_theta=40, n_r=6)
    print(f"k-bar over (r, psi, theta): {k_vol:.4f} vs {k_mid:.4f} at the middle r")
    assert k_vol < k_mid


def test_mean_index_refuses_a_translation_where_the_box_does_not_assemble():
    lo, hi = feasible_r_range(TABLE2)
    with pytest.raises(InputError) as err:
        mean_index(TABLE2, r=hi + 0.2)
    assert err.value.field == "r"
    with pytest.raises(InputError):
        mean_index(TABLE2, r="middle")  # type: ignore[arg-type]


def test_a_design_that_cannot_cover_the_task_workspace_is_refused():
    # long RRR links push r up, short P-S-S rods and wide bases cap it
    d = make_design([0.5, 1.5, 3.0, 6.0, 4.0, 1.5])
    lo, hi = feasible_r_range(d)
    assert lo >= hi
    with pytest.raises(InputError) as err:
        mean_index(d)
    assert err.value.field == "lambdas"


def test_a_short_seeded_optimisation_stays_within_eq_24_and_improves():
    res = optimise_design(seed=3, popsize=4, maxiter=6, n_psi=6, n_theta=12, polish=False)
    again = optimise_design(seed=3, popsize=4, maxiter=6, n_psi=6, n_theta=12, polish=False)
    assert res.design == again.design  # seeded
    for v, (lo, hi) in zip(res.design.lambdas, LAMBDA_BOUNDS, strict=True):
        assert lo <= v <= hi
    assert list(res.history) == sorted(res.history, reverse=True)
    assert res.history[-1] <= res.history[0]
    print(f"short DE run: lambdas {np.round(res.design.lambdas, 3)}, k-bar {res.mean_index:.4f}")
    assert res.mean_index > 0.6


# --------------------------------------------------------------------------------------
# the map of k as a PNG
# --------------------------------------------------------------------------------------
_VIRIDIS = np.array([
    (68, 1, 84), (71, 44, 122), (59, 81, 139), (44, 113, 142), (33, 144, 141),
    (39, 173, 129), (92, 200, 99), (170, 220, 50), (253, 231, 37)], dtype=float)

_GLYPHS = {
    "0": "###|#.#|#.#|#.#|###", "1": ".#.|##.|.#.|.#.|###", "2": "###|..#|###|#..|###",
    "3": "###|..#|###|..#|###", "4": "#.#|#.#|###|..#|..#", "5": "###|#..|###|..#|###",
    "6": "###|#..|###|#.#|###", "7": "###|..#|..#|..#|..#", "8": "###|#.#|###|#.#|###",
    "9": "###|#.#|###|..#|###", "-": "...|...|###|...|...", ".": "...|...|...|...|.#.",
    "=": "...|###|...|###|...", " ": "...|...|...|...|...", "k": "#..|#.#|##.|#.#|#.#",
    "p": "##.|#.#|##.|#..|#..", "s": ".##|#..|.#.|..#|##.", "i": ".#.|...|.#.|.#.|.#.",
    "t": ".#.|###|.#.|.#.|.#.", "h": "#..|#..|###|#.#|#.#", "e": "###|#..|###|#..|###",
    "a": ".#.|#.#|###|#.#|#.#", "d": "..#|..#|###|#.#|###", "g": "###|#..|#.#|#.#|###",
    "r": "##.|#.#|##.|#.#|#.#", "b": "#..|#..|###|#.#|###", "l": "##.|.#.|.#.|.#.|###",
}


def colormap(values: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """Viridis-like RGB (uint8) of values scaled to [lo, hi]."""
    s = np.clip((np.asarray(values) - lo) / (hi - lo), 0.0, 1.0) * (len(_VIRIDIS) - 1)
    j = np.minimum(np.floor(s).astype(int), len(_VIRIDIS) - 2)
    f = (s - j)[..., None]
    return np.rint(_VIRIDIS[j] * (1 - f) + _VIRIDIS[j + 1] * f).astype(np.uint8)


def draw_text(img: np.ndarray, text: str, x: int, y: int, scale: int = 2) -> None:
    for n, ch in enumerate(text):
        for row, bits in enumerate(_GLYPHS[ch].split("|")):
            for col, bit in enumerate(bits):
                if bit == "#":
                    x0, y0 = x + (4 * n + col) * scale, y + row * scale
                    img[y0:y0 + scale, x0:x0 + scale] = 0


def png_bytes(rgb: np.ndarray) -> bytes:
    """A minimal PNG (8-bit RGB, no interlace, filter 0 on every row)."""
    h, w, _ = rgb.shape
    raw = b"".join(b"\x00" + rgb[y].tobytes() for y in range(h))

    def chunk(tag: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + tag + data + struct.pack(
            ">I", zlib.crc32(tag + data) & 0xFFFFFFFF)

    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b""))


def read_png(data: bytes) -> np.ndarray:
    """Decode what :func:`png_bytes` writes (checks signature, CRCs and filters)."""
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, idat, size = 8, b"", None
    while pos < len(data):
        (n,) = struct.unpack(">I", data[pos:pos + 4])
        tag, body = data[pos + 4:pos + 8], data[pos + 8:pos + 8 + n]
        (crc,) = struct.unpack(">I", data[pos + 8 + n:pos + 12 + n])
        assert crc == zlib.crc32(tag + body) & 0xFFFFFFFF
        if tag == b"IHDR":
            size = struct.unpack(">II", body[:8])
        elif tag == b"IDAT":
            idat += body
        pos += 12 + n
    w, h = size
    rows = np.frombuffer(zlib.decompress(idat), np.uint8).reshape(h, 1 + 3 * w)
    assert np.all(rows[:, 0] == 0)
    return rows[:, 1:].reshape(h, w, 3)


def artifacts_dir() -> Path:
    path = Path(os.environ.get("REHAB_ARTIFACTS") or Path(__file__).resolve().parents[2] / "artifacts")
    path.mkdir(parents=True, exist_ok=True)
    return path


def render_index_map(k: np.ndarray, lo: float, hi: float, r: float, cell: int = 3):
    """RGB image: theta across (-40 left), psi up (-20 bottom), colour bar on the right.

    Returns (image, (x0, y0) of the map's top-left pixel).
    """
    n_psi, n_theta = k.shape
    left, top, bottom, bar_gap, bar_w, right = 52, 30, 44, 16, 18, 56
    mw, mh = n_theta * cell, n_psi * cell
    W, H = left + mw + bar_gap + bar_w + right, top + mh + bottom
    img = np.full((H, W, 3), 255, np.uint8)
    rgb = colormap(k[::-1, :], lo, hi)  # row 0 of the image is psi = +20
    img[top:top + mh, left:left + mw] = np.repeat(np.repeat(rgb, cell, 0), cell, 1)
    img[top - 1, left - 1:left + mw + 1] = img[top + mh, left - 1:left + mw + 1] = 0
    img[top - 1:top + mh + 1, left - 1] = img[top - 1:top + mh + 1, left + mw] = 0
    bx = left + mw + bar_gap
    ramp = np.linspace(hi, lo, mh)
    img[top:top + mh, bx:bx + bar_w] = colormap(ramp, lo, hi)[:, None, :]
    draw_text(img, f"{hi:.2f}", bx + bar_w + 4, top)
    draw_text(img, f"{lo:.2f}", bx + bar_w + 4, top + mh - 10)
    draw_text(img, "k", bx + 4, top - 14)
    for label, fx in (("-40", 0.0), ("0", 0.5), ("40", 1.0)):
        x = left + int(fx * (mw - 1))
        img[top + mh:top + mh + 5, x] = 0
        draw_text(img, label, x - 4 * len(label), top + mh + 8)
    draw_text(img, "theta deg", left + mw // 2 - 34, top + mh + 26)
    for label, fy in (("20", 0.0), ("0", 0.5), ("-20", 1.0)):
        y = top + int(fy * (mh - 1))
        img[y, left - 5:left] = 0
        draw_text(img, label, left - 8 - 8 * len(label), y - 5)
    draw_text(img, "psi", 4, top + mh // 2 - 22)
    draw_text(img, f"k table 2 r={r:.3f}", left, 8)
    return img, (left, top)


def test_the_map_of_k_at_table_2s_design_is_rendered_to_a_png():
    psi_deg = np.linspace(-20, 20, 81)
    theta_deg = np.linspace(-40, 40, 161)
    k = index_map(TABLE2, np.radians(psi_deg), np.radians(theta_deg))
    assert k.shape == (81, 161) and np.all(np.isfinite(k))
    lo, hi = math.floor(k.min() * 20) / 20, math.ceil(k.max() * 20) / 20
    cell = 3
    img, (x0, y0) = render_index_map(k, lo, hi, mid_r(TABLE2), cell=cell)
    path = artifacts_dir() / "ankle_k_map.png"
    path.write_bytes(png_bytes(img))
    print(f"wrote {path} ({img.shape[1]}x{img.shape[0]}), k in {k.min():.3f}..{k.max():.3f}")

    back = read_png(path.read_bytes())
    assert back.shape == img.shape
    # each map cell of the file carries the colour of its k (psi up, theta across)
    for i, j in ((0, 0), (40, 80), (80, 160), (10, 130), (70, 25)):
        px = back[y0 + (80 - i) * cell + 1, x0 + j * cell + 1]
        np.testing.assert_array_equal(px, colormap(k[i, j], lo, hi))
    assert len(np.unique(back.reshape(-1, 3), axis=0)) > 50  # a real, varied image
