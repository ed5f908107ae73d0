"""The words of the continuous-time report: each violation's message, code and params
(:func:`_describe`) and each check's summary (:func:`_summarise`)."""

from __future__ import annotations

import math

import numpy as np

from .kernel import _fmt_t
from .report import Check, Violation

_UNITS = {"workspace": ("deg", math.degrees), "joint_speed": ("deg/s", math.degrees),
          "joint_acceleration": ("deg/s^2", math.degrees), "joint_torque": ("N m", float),
          "actuator_stroke": ("mm", lambda x: x * 1e3), "actuator_speed": ("mm/s", lambda x: x * 1e3),
          "singularity": ("deg", math.degrees), "ankle_range": ("deg", math.degrees),
          "ankle_speed": ("deg/s", math.degrees), "ankle_acceleration": ("deg/s^2", math.degrees)}
_VERB = {"joint_speed": "turns at", "joint_acceleration": "accelerates at", "joint_torque": "needs",
         "ankle_speed": "turns at", "ankle_acceleration": "accelerates at"}
_OVER = {"joint_speed": "speed_over", "joint_acceleration": "acceleration_over",
         "joint_torque": "torque_over", "ankle_speed": "speed_over",
         "ankle_acceleration": "acceleration_over"}
#: the SI unit of each over-the-limit check's params (``worst_rad_s``, ``limit_nm``)
_SI_UNIT = {"joint_speed": "rad_s", "joint_acceleration": "rad_s2", "joint_torque": "nm",
            "ankle_speed": "rad_s", "ankle_acceleration": "rad_s2"}
_ASSUMED_KEY = {"joint_speed": "max_speed_rad_s", "joint_acceleration": "max_accel_rad_s2",
                "joint_torque": "max_torque_nm", "ankle_speed": "max_speed_rad_s",
                "ankle_acceleration": "max_accel_rad_s2"}



def _describe_ankle_range(name, itm, s, e, tw, w, unit, conv, lim, leg, src, violation):
    t_txt = _fmt_t(tw)
    m = lim.margin_rad
    above = itm.label == "max"
    edge = leg.ankle_max_rad - m if above else leg.ankle_min_rad + m
    if not math.isfinite(w):
        return violation(name, itm, s, e, tw, None, 0.0, unit,
                         f"the ankle cannot be checked at {t_txt}: the leg cannot reach the "
                         "point there (see the workspace check)", "not_checkable",
                         {"check": name, "joint": "ankle", "t_s": tw})
    q = edge + w if above else edge - w
    extra = f" with a {math.degrees(m):g} deg margin" if m > 0 else ""
    return violation(name, itm, s, e, tw, conv(w), 0.0, unit,
                     f"ankle reaches {math.degrees(q):.1f} deg at {t_txt}; this patient's "
                     f"{'maximum' if above else 'minimum'} is {math.degrees(edge):g} deg{extra}",
                     "above_max" if above else "below_min",
                     {"joint": "ankle", "angle_rad": q, "bound_rad": edge, "by_rad": w,
                      "margin_rad": m, "t_s": tw})


def _describe_workspace(name, itm, s, e, tw, w, unit, conv, lim, leg, src, violation):
    t_txt = _fmt_t(tw)
    if not math.isfinite(w):
        x, y = src.evaluate(np.array([tw]))[0][0] * 1e3
        return violation(name, itm, s, e, tw, math.inf, 0.0, unit,
                         f"the point ({x:.1f}, {y:.1f}) mm at {t_txt} is beyond the leg's reach",
                         "unreachable", {"x_m": x * 1e-3, "y_m": y * 1e-3, "t_s": tw})
    h0, h1 = leg.hip_range_rad
    k0, k1 = leg.knee_range_rad
    m = lim.margin_rad
    above = itm.label == "max"
    edge = {("hip", True): h1 - m, ("hip", False): h0 + m, ("knee", True): k1 - m,
            ("knee", False): k0 + m}[(itm.joint, above)]
    q = edge + w if above else edge - w
    extra = ""
    if itm.joint == "hip" and above and leg.hip_capped and abs(h1 - leg.hip_cap_rad) < 1e-12:
        extra = f" (the {leg.posture} posture's cap)"
    if m > 0:
        extra += f" with a {math.degrees(m):g} deg margin"
    return violation(name, itm, s, e, tw, conv(w), 0.0, unit,
                     f"{itm.joint} reaches {math.degrees(q):.1f} deg at {t_txt}; this patient's "
                     f"{'maximum' if above else 'minimum'} is {math.degrees(edge):g} deg{extra}",
                     "above_max" if above else "below_min",
                     {"joint": itm.joint, "angle_rad": q, "bound_rad": edge, "by_rad": w,
                      "margin_rad": m, "t_s": tw})


def _describe_stroke(name, itm, s, e, tw, w, unit, conv, lim, leg, src, violation):
    label, lo, hi = itm.label.split("|")
    lo, hi = float(lo), float(hi)
    return violation(name, itm, s, e, tw, conv(w), 0.0, unit,
                     f"{label} leaves its range by {w * 1e3:.1f} mm at {_fmt_t(tw)}; allowed "
                     f"{lo * 1e3:.1f}..{hi * 1e3:.1f} mm", "stroke_outside",
                     {"joint": itm.joint, "by_m": w, "min_m": lo, "max_m": hi, "t_s": tw})


def _describe_singularity(name, itm, s, e, tw, w, unit, conv, lim, leg, src, violation):
    return violation(name, itm, s, e, tw, conv(-w), conv(-itm.limit), unit,
                     f"the knee comes within {conv(-w):.1f} deg of full extension at {_fmt_t(tw)} "
                     "(near-singular: speeds there need care)", "near_straight",
                     {"joint": "knee", "within_rad": -w, "warn_rad": -itm.limit, "t_s": tw})


def _describe_over(name, itm, s, e, tw, w, unit, conv, lim, leg, src, violation):
    """A rate, an acceleration, a torque or a screw speed over its limit."""
    t_txt = _fmt_t(tw)
    L = conv(itm.limit)
    if not math.isfinite(w):
        what = name.removeprefix("joint_").removeprefix("actuator_").removeprefix("ankle_")
        return violation(name, itm, s, e, tw, None, L, unit,
                         f"{itm.joint} {what} cannot be checked at {t_txt}: the leg cannot reach "
                         "the point there (see the workspace check)", "not_checkable",
                         {"check": name, "joint": itm.joint, "t_s": tw})
    if name == "actuator_speed":
        return violation(name, itm, s, e, tw, conv(w), L, unit,
                         f"{itm.joint} screw runs at {conv(w):.1f} mm/s at {t_txt}; the limit is "
                         f"{L:g} mm/s", "screw_speed_over",
                         {"joint": itm.joint, "worst_m_s": w, "limit_m_s": itm.limit, "t_s": tw})
    si = _SI_UNIT[name]
    return violation(name, itm, s, e, tw, conv(w), L, unit,
                     f"{itm.joint} {_VERB[name]} {conv(w):.1f} {unit} at {t_txt}; the limit is "
                     f"{L:g} {unit}", _OVER[name],
                     {"joint": itm.joint, f"worst_{si}": w, f"limit_{si}": itm.limit, "t_s": tw})


_DESCRIBE = {"ankle_range": _describe_ankle_range, "workspace": _describe_workspace,
             "actuator_stroke": _describe_stroke, "singularity": _describe_singularity}


def _describe(name, itm, s, e, tw, w, unit, conv, lim, leg, src, violation) -> Violation:
    """The violation of check ``name`` over ``s..e``, worst ``w`` (SI) at ``tw``."""
    return _DESCRIBE.get(name, _describe_over)(name, itm, s, e, tw, w, unit, conv, lim, leg, src,
                                               violation)


def _summarise_ankle_range(name, entries, vs, unit, conv, lim, segs, first, known, msg) -> Check:
    peak = max(tr.peak for _, tr, _ in entries)
    ok_peak = math.isfinite(peak)
    summary = msg or (f"the ankle stays inside its range (worst {max(-conv(peak), 0.0):.2f} deg "
                      "inside)" if ok_peak else "no reachable instant to check")
    return Check(name, not vs, "error", conv(peak) if ok_peak else None, 0.0, unit, first,
                 "ankle", summary)


def _summarise_workspace(name, entries, vs, unit, conv, lim, segs, first, known, msg) -> Check:
    unknown = any(tr.unknown for _, tr, _ in entries)
    peak = max(tr.peak for _, tr, _ in entries)
    worst = math.inf if unknown else conv(peak)
    summary = msg or ("every instant is reachable within the patient's joint limits (worst "
                      f"{max(-conv(peak), 0.0):.2f} deg inside)")
    return Check(name, not vs, "error", worst, 0.0, unit, first, None, summary)


def _summarise_stroke(name, entries, vs, unit, conv, lim, segs, first, known, msg) -> Check:
    best = max(entries, key=lambda e: e[1].peak)
    peak = best[1].peak
    label = best[0].label.split("|")[0]
    worst = conv(peak) if math.isfinite(peak) else None
    summary = msg or (f"every stroke stays inside its range (closest: {label}, "
                      f"{-peak * 1e3:.1f} mm to spare)" if math.isfinite(peak)
                      else "no reachable instant to check")
    return Check(name, not vs, "error", worst, 0.0, unit, first, None, summary)


def _summarise_singularity(name, entries, vs, unit, conv, lim, segs, first, known, msg) -> Check:
    _, tr, _ = entries[0]
    worst = conv(-tr.peak) if math.isfinite(tr.peak) else None
    summary = msg or (f"the knee stays {worst:.1f} deg or more from full extension"
                      if worst is not None else "no reachable instant to check")
    return Check(name, not vs, "warning", worst, conv(-entries[0][0].limit), unit, first, "knee",
                 summary)


def _worst_message(known, first) -> str:
    """The message of the violation at the check's worst (one joint, one value, one limit):
    the first violation in time may be another joint, a smaller excess; one story per check."""
    worst_v = None
    for v in known:
        if worst_v is None or (v.value / v.limit if v.limit else v.value) > (
                worst_v.value / worst_v.limit if worst_v.limit else worst_v.value):
            worst_v = v
    if worst_v is None:
        return ""
    return worst_v.message + (f" (first over a limit at t = {first:.2f} s)"
                              if first is not None and first < worst_v.start_s else "")


def _summarise_over(name, entries, vs, unit, conv, lim, segs, first, known, msg) -> Check:
    """A rate, an acceleration, a torque or a screw speed: the joint nearest its limit."""
    msg = _worst_message(known, first) or msg
    best = None
    unknown = 0
    for itm, tr, _ in entries:
        unknown = max(unknown, tr.unknown)
        ratio = tr.peak / itm.limit if itm.limit > 0 and math.isfinite(tr.peak) else -1.0
        if best is None or ratio > best[0]:
            best = (ratio, itm, tr)
    _, itm, tr = best
    peak = tr.peak
    L = conv(itm.limit)
    if name == "actuator_speed":
        is_assumed = lim.assumed.get("screw_max_speed_m_s", False)
        summary = msg or f"{itm.joint} screw peaks at {conv(peak):.1f} mm/s of {L:g} mm/s"
    else:
        is_assumed = any(lim.assumed.get(f"{i.joint}_{_ASSUMED_KEY[name]}", False)
                         for i, _, _ in entries)
        if vs and not known:
            summary = (f"cannot be checked at {unknown} point(s) the leg cannot reach (see the "
                       "workspace check)" + (f"; elsewhere {itm.joint} peaks at {conv(peak):.1f} "
                                             f"{unit} of {L:g} {unit}" if math.isfinite(peak) else ""))
        else:
            summary = msg or f"{itm.joint} peaks at {conv(peak):.1f} {unit} of {L:g} {unit}"
    if is_assumed:
        summary += " (device limit assumed, not published)"
    worst = conv(peak) if math.isfinite(peak) else None
    if name == "joint_acceleration" and segs.steps:
        worst = math.inf
    return Check(name, not vs, "error", worst, L, unit, first, itm.joint, summary, is_assumed)


_SUMMARISE = {"ankle_range": _summarise_ankle_range, "workspace": _summarise_workspace,
              "actuator_stroke": _summarise_stroke, "singularity": _summarise_singularity}


def _summarise(name, entries, vs, unit, conv, lim, segs) -> Check:
    """The verdict of check ``name`` from its tracks (``entries``) and its violations."""
    first = vs[0].start_s if vs else None
    known = [v for v in vs if v.value is not None and math.isfinite(v.value)]
    msg = (known or vs)[0].message if vs else ""
    return _SUMMARISE.get(name, _summarise_over)(name, entries, vs, unit, conv, lim, segs, first,
                                                 known, msg)
