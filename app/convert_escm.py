"""The REST boundary of the ESCM mechanisms (seed 000) and their design studies: the
request's mm and deg <-> the SI values of :mod:`robot.escm` and :mod:`robot.design.escm`.

``robot`` takes and returns SI values only; :func:`hip_from_mm_deg` /
:func:`knee_from_mm_deg` build a mechanism from a request's (or a custom device's)
fields, with errors that name those fields; :func:`hip_to_mm_deg` /
:func:`knee_to_mm_deg` write one back, :func:`design_to_dict` writes an optimised
design in the REST shape.
"""

from __future__ import annotations

import math
from typing import Any

from robot._checks import finite, number
from robot.design.escm import HipDesign, KneeDesign
from robot.errors import InputError
from robot.escm import HipESCM, KneeESCM

__all__ = ["hip_from_mm_deg", "hip_to_mm_deg", "knee_from_mm_deg", "knee_to_mm_deg",
           "design_to_dict"]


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
