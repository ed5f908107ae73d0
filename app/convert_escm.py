"""The REST boundary of the ESCM mechanisms (seed 000) and their design studies: the
request's mm and deg <-> the SI values of :mod:`robot.escm` and :mod:`robot.design.escm`.

``robot`` takes and returns SI values only; :func:`hip_from_mm_deg` /
:func:`knee_from_mm_deg` build a mechanism from a request's (or a custom device's)
fields, with errors that name those fields; :func:`hip_to_mm_deg` /
:func:`knee_to_mm_deg` write one back, :func:`design_to_dict` writes an optimised
design in the REST shape, and :func:`hip_bounds` / :func:`knee_bounds` turn a design
request's ``bounds`` (mm, deg) into the SI search box of
:func:`robot.design.escm.optimise_hip` / :func:`robot.design.escm.optimise_knee`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from types import MappingProxyType
from typing import Any

import numpy as np

from robot._checks import finite, interval, number
from robot.design.escm import HipDesign, KneeDesign
from robot.errors import InputError
from robot.escm import HipESCM, KneeESCM

__all__ = ["hip_from_mm_deg", "hip_to_mm_deg", "knee_from_mm_deg", "knee_to_mm_deg",
           "design_to_dict", "HIP_BOUNDS_MM_DEG", "KNEE_BOUNDS_MM_DEG", "hip_bounds",
           "knee_bounds"]

#: seed 000 eq. 18
HIP_BOUNDS_MM_DEG: Mapping[str, tuple[float, float]] = MappingProxyType({
    "a1_mm": (150.0, 200.0), "b1_mm": (150.0, 200.0), "r1_mm": (150.0, 200.0),
    "beta1_deg": (110.0, 180.0)})
#: seed 000 eq. 36
KNEE_BOUNDS_MM_DEG: Mapping[str, tuple[float, float]] = MappingProxyType({
    "a2_mm": (80.0, 120.0), "b2_mm": (60.0, 100.0), "beta2_deg": (35.0, 105.0)})


def hip_from_mm_deg(*, a1_mm: float, b1_mm: float, r1_mm: float, beta1_deg: float,
                    bdc_angle_deg: float = 110.0) -> HipESCM:
    """The hip ESCM of the REST fields (mm, deg); errors name those fields.

    Raises:
        InputError: as :class:`robot.escm.HipESCM`, with ``r1_mm``, ``beta1_deg`` ... as
            field.
    """
    a, b = finite("a1_mm", a1_mm), finite("b1_mm", b1_mm)
    r = number("r1_mm", r1_mm, lo=0.0, lo_open=True)
    beta, bdc = finite("beta1_deg", beta1_deg), finite("bdc_angle_deg", bdc_angle_deg)
    if not 0 < bdc < 180:
        raise InputError("bdc_angle_deg", bdc, "0..180 deg (exclusive)",
                         "the angle B1D1-D1C1 must lie strictly between 0 and 180 deg")
    if not bdc <= beta <= 180:
        raise InputError("beta1_deg", beta, f"{bdc:g}..180 deg",
                         f"beta1 = {beta:g} deg leaves no triangle B1D1C1 with the angle "
                         f"B1D1-D1C1 = {bdc:g} deg")
    if a == 0 and b == 0:
        raise InputError("a1_mm", a, "a1, b1 not both zero",
                         "the screw-nut pivot A1 coincides with the hip C1")
    return HipESCM(a * 1e-3, b * 1e-3, r * 1e-3, min(math.radians(beta), math.pi),
                   math.radians(bdc))


def hip_to_mm_deg(h: HipESCM) -> dict[str, float]:
    """``{a1_mm, b1_mm, r1_mm, beta1_deg, bdc_angle_deg}``."""
    return {"a1_mm": h.a1_m * 1e3, "b1_mm": h.b1_m * 1e3, "r1_mm": h.r1_m * 1e3,
            "beta1_deg": math.degrees(h.beta1_rad),
            "bdc_angle_deg": math.degrees(h.bdc_angle_rad)}


def knee_from_mm_deg(*, a2_mm: float, b2_mm: float, beta2_deg: float, c2_mm: float = 100.0,
                     thigh_mm: float = 400.0, screw_length_mm: float = 270.0) -> KneeESCM:
    """The knee ESCM of the REST fields (mm, deg); ``screw_length_mm`` is ``l_LS2``.

    Raises:
        InputError: as :class:`robot.escm.KneeESCM`, with ``a2_mm``, ``thigh_mm`` ... as
            field.
    """
    v = {k: number(k, x, lo=0.0, lo_open=True) for k, x in (
        ("a2_mm", a2_mm), ("b2_mm", b2_mm), ("c2_mm", c2_mm), ("thigh_mm", thigh_mm),
        ("screw_length_mm", screw_length_mm))}
    beta = finite("beta2_deg", beta2_deg)
    if not v["a2_mm"] < v["thigh_mm"]:
        raise InputError("a2_mm", v["a2_mm"], f"0..{v['thigh_mm']:g} mm (the thigh)",
                         "B2 must lie on the thigh: a2 must be shorter than the thigh")
    br = math.radians(beta)
    if math.hypot(v["a2_mm"] + v["b2_mm"] * math.cos(br), v["b2_mm"] * math.sin(br)) == 0:
        raise InputError("b2_mm", v["b2_mm"], "a design with D2 off the knee axis",
                         "the screw-nut pivot D2 coincides with the knee C2")
    return KneeESCM(v["a2_mm"] * 1e-3, v["b2_mm"] * 1e-3, br, v["c2_mm"] * 1e-3,
                    v["thigh_mm"] * 1e-3, v["screw_length_mm"] * 1e-3)


def knee_to_mm_deg(k: KneeESCM) -> dict[str, float]:
    """``{a2_mm, b2_mm, beta2_deg, c2_mm, thigh_mm, screw_length_mm}``."""
    return {"a2_mm": k.a2_m * 1e3, "b2_mm": k.b2_m * 1e3,
            "beta2_deg": math.degrees(k.beta2_rad), "c2_mm": k.c2_m * 1e3,
            "thigh_mm": k.thigh_m * 1e3, "screw_length_mm": k.lead_screw_m * 1e3}


def design_to_dict(d: HipDesign | KneeDesign) -> dict[str, Any]:
    """The REST shape of an optimised design (``DesignOut``), mm and deg."""
    if isinstance(d, HipDesign):
        m, keys = hip_to_mm_deg(d.mechanism), ("a1_mm", "b1_mm", "r1_mm", "beta1_deg")
    else:
        m, keys = knee_to_mm_deg(d.mechanism), ("a2_mm", "b2_mm", "beta2_deg")
    return {
        "design": {k: m[k] for k in keys},
        "objective_mm": d.objective_m * 1e3,
        "feasible": d.feasible,
        "margins": {f"{k}_mm": v * 1e3 for k, v in d.margins_m.items()},
        "metrics": {f"{k}_mm": v * 1e3 for k, v in d.metrics_m.items()},
        "history": [float(v) * 1e3 for v in d.history_m],
        "iterations": d.result.iterations,
        "evaluations": d.result.evaluations,
        "seconds": d.result.seconds,
        "seed": d.seed if isinstance(d.seed, (int, type(None))) else None,
    }


def _to_si(key: str, value: float) -> float:
    return math.radians(value) if key.endswith("_deg") else value * 1e-3


def _bounds(defaults: Mapping[str, tuple[float, float]], given: Mapping[str, Any] | None,
            where: str) -> np.ndarray:
    merged = dict(defaults)
    if given is not None:
        if not isinstance(given, Mapping):
            raise InputError(where, None, "an object of (low, high) pairs",
                             f"{where} must map names to (low, high) pairs")
        for key, pair in given.items():
            if key not in defaults:
                raise InputError(f"{where}.{key}", None, "one of " + ", ".join(defaults),
                                 f"unknown design variable {key!r}")
            try:
                lo, hi = (float(v) for v in pair)
            except (TypeError, ValueError):
                raise InputError(f"{where}.{key}", None, "a (low, high) pair of numbers",
                                 f"{where}.{key} must be a (low, high) pair") from None
            merged[key] = interval(f"{where}.{key}", lo, hi)
    return np.array([[_to_si(k, v[0]), _to_si(k, v[1])] for k, v in merged.items()])


def _positive_lengths(b: np.ndarray, keys: tuple[str, ...]) -> None:
    for i, key in enumerate(keys):
        if b[i, 0] <= 0:
            raise InputError(f"bounds.{key}", b[i, 0] * 1e3, "lengths > 0 mm",
                             f"bounds.{key} must stay positive")


def hip_bounds(bounds_mm_deg: Mapping[str, Any] | None = None, *,
               bdc_angle_rad: float = math.radians(110.0)) -> np.ndarray:
    """Hip search box in SI, shape ``(4, 2)``: rows a1, b1, r1 (m), beta1 (rad).

    ``bounds_mm_deg`` overrides some of :data:`HIP_BOUNDS_MM_DEG` (``{"a1_mm": [lo, hi],
    ...}``).

    Raises:
        InputError: an unknown key, a non-interval, a non-positive length, or beta1
            outside ``[bdc_angle, 180 deg]`` (no triangle B1D1C1).
    """
    b = _bounds(HIP_BOUNDS_MM_DEG, bounds_mm_deg, "bounds")
    _positive_lengths(b, ("a1_mm", "b1_mm", "r1_mm"))
    if b[3, 0] < bdc_angle_rad - 1e-12 or b[3, 1] > math.pi + 1e-12:
        raise InputError("bounds.beta1_deg", [math.degrees(v) for v in b[3]],
                         f"within {math.degrees(bdc_angle_rad):g}..180 deg",
                         "beta1 outside this range leaves no triangle B1D1C1")
    return b


def knee_bounds(bounds_mm_deg: Mapping[str, Any] | None = None, *,
                thigh_m: float = 0.4) -> np.ndarray:
    """Knee search box in SI, shape ``(3, 2)``: rows a2, b2 (m), beta2 (rad).

    Raises:
        InputError: an unknown key, a non-interval, a non-positive length, a2 reaching
            the thigh length, or beta2 outside 0..180 deg.
    """
    b = _bounds(KNEE_BOUNDS_MM_DEG, bounds_mm_deg, "bounds")
    _positive_lengths(b, ("a2_mm", "b2_mm"))
    if b[0, 1] >= thigh_m:
        raise InputError("bounds.a2_mm", b[0, 1] * 1e3, f"below the thigh {thigh_m * 1e3:g} mm",
                         "B2 must lie on the thigh")
    if b[2, 0] <= 0 or b[2, 1] >= math.pi:
        raise InputError("bounds.beta2_deg", [math.degrees(v) for v in b[2]], "within 0..180 deg",
                         "beta2 must lie strictly between 0 and 180 deg")
    return b
