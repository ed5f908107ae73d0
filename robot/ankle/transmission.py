"""Transmission indices of the 2R1T ankle (seed 003, eq. 15-22) and the mean index over
the task workspace (eq. 25).

Transmission indices (eq. 15-22): our reading
---------------------------------------------
For case chi, ``T = W_chi^{-T}`` (eq. 16-17): its column j is reciprocal to every wrench of
W_chi but the j-th, so columns 1-3 are the output twist screws (OTS: the platform twist
when only that actuator moves) and columns 4-6 the restricted twists of the constraints.
Unit normalisation of the columns (eq. 17) is irrelevant below, because every index is a
ratio that is invariant to the twist's amplitude.

The local maximum of a virtual coefficient (eq. 18-20, "computed utilizing the method
proposed in [23]", Liu, Huang, Kecskemethy & Chetwynd 2014) is read as follows.  [23]
lets the axis orientations of both the transmission wrench and the twist vary.  For a unit
force whose line passes through its application point P, letting its orientation vary about
P bounds the virtual coefficient by the speed of P under the unit twist,
``sqrt(h^2 + rho^2)`` (h the twist's pitch, rho the distance from P to the twist axis).
Letting the twist's orientation vary about the foot of the common perpendicular instead
gives ``sqrt(h^2 + d^2)`` with d <= rho, so the larger of the two, the one we use, is
the first.  Each index is therefore ``|f . v_P| / |v_P|``: the cosine of the pressure
angle at the application point, 1 for ideal transmission and 0 at a singularity.  (The
d-reading alone would make the ITI of limbs 1 and 3 identically 1: their force lines and
input axes are perpendicular, so it cannot be what [23] means.)  The points are:

* ITI (eq. 18), actuation wrench against the input twist, at the joint where the force
  enters the actuated link: P_i.  Limbs 1, 3: ``|sin(angle(w_1,i, w_2,i))|`` (the RRR
  transmission angle); limbs 2, 4: ``|w_2,i . z|`` (slider pressure angle).  Eq. 18 prints
  the starred (output) twist; the input twist of eq. 13 is meant.
* OTI (eq. 19), actuation wrench against its OTS, at the S/R joint centre A_i.
* CTI (eq. 20), constraint wrench against its restricted twist: the x force at O', the
  v force at O (its point nearest O'), and for the couple ``|c . omega| / |omega|``.

``k_chi = ITI_chi * OTI_chi * CTI_chi`` (eq. 21), each the minimum over its three screws,
and ``k = max_chi k_chi`` (eq. 22); ``k_chi = 0`` where W_chi is singular.

Task workspace and mean index (eq. 25)
--------------------------------------
psi in [-20, 20] deg, theta in [-40, 40] deg.  Section 6 says "due to Eq. (9), the value of
r can be determined by a given set of design variables" and Fig. 6(b) maps k over
(theta, psi) only, so by default the mean is taken over that box at the middle of the
feasible r range (``r="mid"``); ``r="range"`` also averages over the feasible r range (the
literal "volume" reading) and a float fixes r.  The integral is evaluated by the midpoint
rule on an ``n_psi x n_theta`` grid of cells (40 x 80 is within 2e-5 of the limit).

Results (``bench/bench_ankle.py``): at Table 2's design eq. 9 gives 3.9846 < r < 5.9014
(a1 units), and the mean is 0.72946 at the middle r against the paper's 0.7283 (+0.0012,
+0.16 %); k spans 0.607..0.818 (Fig. 6(b): 0.6..0.85).  The gap is within what the paper
leaves open: a plain average over a 1-degree grid of nodes gives 0.7265, a shift of r by
0.025 a1 closes it (d k-bar/dr = -0.046), Table 2's rounding moves it < 1e-4.  The
r-averaged reading gives 0.7134.  k is capped by the rods of limbs 2 and 4 (both kept by
cases 2 and 4, which win everywhere), so it depends on psi and hardly on theta, and
lambda2, lambda6 barely matter, as Fig. 7 says; the signs of Fig. 7's other trends are
reproduced.  Differential evolution (seeds 0 and 1) finds (1.0, 1.5, 2.983, 5.0, 5.0,
1.714) with k-bar = 0.73123, +0.0018 above Table 2's design in this reading.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..errors import InputError
from .design import (
    CASE_LIMBS,
    PSI_RANGE_RAD,
    THETA_RANGE_RAD,
    AnkleDesign,
)
from .kinematics import (
    _SINGULAR_DET,
    _check_pose,
    _cross,
    _dot,
    _raise_unreachable,
    _screws,
    feasible_r_range,
    mechanism_geometry,
    mid_r,
)

__all__ = [
    "LocalIndex",
    "index_arrays",
    "index_map",
    "local_index",
    "mean_index",
]

# --------------------------------------------------------------------------------------
# Transmission indices (eq. 15-22)
# --------------------------------------------------------------------------------------
def _force_ratio(w: np.ndarray, t: np.ndarray, p: np.ndarray) -> np.ndarray:
    """``|w o t| / |w o t|_max`` for a unit force ``w`` through p (relative to O').

    The maximum lets the force's orientation vary about p: the speed of p under t.
    """
    vp = t[..., :3] + _cross(t[..., 3:], p)
    speed = np.linalg.norm(vp, axis=-1)
    xi = np.abs(_dot(w[..., :3], vp))
    return np.divide(xi, speed, out=np.zeros_like(xi), where=speed > 0)


def _couple_ratio(c: np.ndarray, t: np.ndarray) -> np.ndarray:
    """``|c . omega| / |omega|`` for a unit couple c and twist t."""
    om = t[..., 3:]
    n = np.linalg.norm(om, axis=-1)
    xi = np.abs(_dot(c, om))
    return np.divide(xi, n, out=np.zeros_like(xi), where=n > 0)


def index_arrays(g: dict) -> dict[str, np.ndarray]:
    """ITI, OTI, CTI and k of the four cases, shape ``(..., 4)``; k and the best case."""
    wa, ta, wc, p_in = _screws(g)
    rv = g["rv"]
    origin = -rv  # O relative to O'
    iti_limb = {i: _force_ratio(wa[i], ta[i], p_in[i]) for i in (1, 2, 3, 4)}
    iti_c, oti_c, cti_c, k_c = [], [], [], []
    W_all = np.stack([np.stack([wa[i] for i in limbs] + wc, -1) for limbs in CASE_LIMBS], 0)
    scale = np.prod(np.linalg.norm(W_all, axis=-2), axis=-1)
    singular_all = ~(np.abs(np.linalg.det(W_all)) > _SINGULAR_DET * scale)
    W_all = np.where(singular_all[..., None, None], np.eye(6), W_all)
    T_all = np.swapaxes(np.linalg.inv(W_all), -1, -2)  # eq. 16-17: W^-T, columns = twists
    for c, limbs in enumerate(CASE_LIMBS):
        T, singular = T_all[c], singular_all[c]
        oti = np.min(np.stack([
            _force_ratio(wa[i], T[..., :, j], g["limbs"][i]["A"] - rv)
            for j, i in enumerate(limbs)], -1), -1)
        cti = np.minimum(np.minimum(
            _force_ratio(wc[0], T[..., :, 3], np.zeros_like(rv)),  # x force through O'
            _force_ratio(wc[1], T[..., :, 4], origin)),            # v force through O
            _couple_ratio(wc[2][..., 3:], T[..., :, 5]))           # couple along x cross v
        iti = np.min(np.stack([iti_limb[i] for i in limbs], -1), -1)
        k = np.where(singular, 0.0, iti * oti * cti)  # eq. 21
        iti_c.append(iti)
        oti_c.append(np.where(singular, 0.0, oti))
        cti_c.append(np.where(singular, 0.0, cti))
        k_c.append(k)
    k_cases = np.stack(k_c, -1)
    return {"iti": np.stack(iti_c, -1), "oti": np.stack(oti_c, -1),
            "cti": np.stack(cti_c, -1), "k_cases": k_cases,
            "k": k_cases.max(-1), "case": k_cases.argmax(-1) + 1}  # eq. 22


@dataclass(frozen=True)
class LocalIndex:
    """Eq. 18-22 at a pose (scalars and ``(4,)`` arrays) or a batch (``...`` leading).

    Attributes:
        k: the local index, eq. 22 (max over the cases).
        case: the case (1..4, Table 1) that attains k.
        k_cases: ``(..., 4)`` k_chi = ITI * OTI * CTI (eq. 21).
        iti, oti, cti: ``(..., 4)`` per case: the minimum over its three screws.
    """

    k: float | np.ndarray
    case: int | np.ndarray
    k_cases: np.ndarray
    iti: np.ndarray
    oti: np.ndarray
    cti: np.ndarray


def local_index(design: AnkleDesign, r, psi_rad, theta_rad) -> LocalIndex:
    """The transmission indices and k at a pose or a batch of poses (broadcast).

    Raises:
        InputError: a non-finite input or an unreachable pose, as :func:`inverse_kinematics`.
    """
    r, psi, theta = _check_pose(r, psi_rad, theta_rad)
    g = mechanism_geometry(design, r, psi, theta)
    scalar = g["r"].ndim == 0
    if not np.all(g["ok"]):
        _raise_unreachable(design, g, scalar)
    parts = index_arrays(g)
    frozen = {}
    for key, value in parts.items():
        a = np.array(value)
        a.setflags(write=False)
        frozen[key] = a
    if scalar:
        return LocalIndex(k=float(parts["k"]), case=int(parts["case"]), k_cases=frozen["k_cases"],
                          iti=frozen["iti"], oti=frozen["oti"], cti=frozen["cti"])
    return LocalIndex(**frozen)


def _resolve_r(design: AnkleDesign, r) -> float:
    if isinstance(r, str):
        if r != "mid":
            raise InputError("r", r, "'mid', 'range' or a number (units of a1)",
                             f"unknown choice r = {r!r}")
        return mid_r(design)
    try:
        value = float(r)
    except (TypeError, ValueError):
        raise InputError("r", r, "'mid', 'range' or a number (units of a1)",
                         "r must be a number or 'mid'") from None
    if not math.isfinite(value):
        raise InputError("r", value, "a finite number", "r must be finite")
    return value


def index_map(
    design: AnkleDesign,
    psi_rad: Sequence[float] | np.ndarray,
    theta_rad: Sequence[float] | np.ndarray,
    *,
    r: float | Literal["mid"] = "mid",
) -> np.ndarray:
    """k (eq. 22) on the grid ``psi_rad x theta_rad`` at translation r.

    Returns:
        ``(len(psi_rad), len(theta_rad))`` array, rows psi, columns theta; NaN where the
        pose does not assemble (only possible for an r outside :func:`feasible_r_range` or
        a grid outside the task workspace).
    """
    rr = _resolve_r(design, r)
    psi = np.asarray(psi_rad, dtype=float).ravel()
    theta = np.asarray(theta_rad, dtype=float).ravel()
    for name, a in (("psi_rad", psi), ("theta_rad", theta)):
        if a.size == 0 or not np.all(np.isfinite(a)):
            raise InputError(name, None, "a non-empty grid of finite angles",
                             f"the {name} grid must be non-empty and finite")
    P, T = np.meshgrid(psi, theta, indexing="ij")
    g = mechanism_geometry(design, rr, P, T)
    k = index_arrays(g)["k"]
    return np.where(g["ok"], k, np.nan)


def _midpoints(lo: float, hi: float, n: int) -> np.ndarray:
    return lo + (hi - lo) * (np.arange(n) + 0.5) / n


def _mean_index_unchecked(design: AnkleDesign, r_values: np.ndarray, n_psi: int,
                          n_theta: int) -> float:
    psi = _midpoints(*PSI_RANGE_RAD, n_psi)
    theta = _midpoints(*THETA_RANGE_RAD, n_theta)
    R_, P_, T_ = np.meshgrid(r_values, psi, theta, indexing="ij")
    g = mechanism_geometry(design, R_, P_, T_)
    k = index_arrays(g)["k"]
    if not np.all(g["ok"]):
        return float("nan")
    return float(k.mean())


def mean_index(
    design: AnkleDesign,
    *,
    r: float | Literal["mid", "range"] = "mid",
    n_psi: int = 40,
    n_theta: int = 80,
    n_r: int = 8,
) -> float:
    """Eq. 25: the mean of k over the task workspace (midpoint rule).

    Args:
        r: ``"mid"`` (default) evaluates the (psi, theta) box at the middle of eq. 9's
            range of r; ``"range"`` also averages over that range (``n_r`` cells); a
            number fixes r (units of a1).
        n_psi, n_theta: cells over psi in [-20, 20] deg and theta in [-40, 40] deg.

    Raises:
        InputError: a design with an empty eq. 9 range, an r at which some pose of the box
            does not assemble, or grid sizes below 1.
    """
    for name, n in (("n_psi", n_psi), ("n_theta", n_theta), ("n_r", n_r)):
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 1 <= n <= 2000:
            raise InputError(name, n, "an integer 1..2000", f"{name} must be an integer 1..2000")
    if isinstance(r, str) and r == "range":
        mid_r(design)  # raises for an empty range
        lo, hi = feasible_r_range(design)
        r_values = _midpoints(lo, hi, n_r)
    else:
        rr = _resolve_r(design, r)
        r_values = np.array([rr])
    value = _mean_index_unchecked(design, r_values, n_psi, n_theta)
    if math.isnan(value):
        lo, hi = feasible_r_range(design)
        raise InputError("r", float(r_values[0]), f"{lo:.6g} < r < {hi:.6g} (units of a1, eq. 9)",
                         f"at r = {float(r_values[0]):g} some pose of the task workspace does "
                         "not assemble")
    return value


