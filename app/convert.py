"""The one REST boundary: REST dicts (mm, deg, s) <-> robot's SI values.

``robot`` takes and returns SI values only, and its errors name SI fields.  Here:

- trajectories: :func:`from_request` parses a request's (or a stored plan's)
  ``trajectory`` into an SI value of :mod:`robot.plans.trajectory`, :func:`to_request`
  writes one back, time-scaled ones (:func:`robot.plans.trajectory.time_scaled`) included;
- limits: :func:`limits_from_request` reads a request's ``limits`` (REST names, checked to
  tighten the device's only) into :class:`robot.validation.Limits`, :func:`limits_to_rest`
  writes them back;
- legs: :func:`leg_from_rest` checks a profile in mm and degrees into a
  :class:`robot.leg.Leg`, :func:`leg_to_rest` writes one back (:func:`posture_note`: its hip cap in words);
- devices: :func:`device_to_rest` writes a device preset as ``GET /api/devices`` shows it;
- errors: :func:`rest_error` writes a robot error again in the REST names and units
  (:data:`REST`), so a client reads the field it sent.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from robot._checks import finite, float_array, is_number
from robot.devices import Device, Limit
from robot.errors import InputError, Units
from robot.leg import Leg, make_leg
from robot.plans.trajectory import (
    CircleTrajectory,
    FreeformTrajectory,
    LineTrajectory,
    SampledTrajectory,
    TimeScaled,
    Trajectory,
)
from robot.validation.limits import JOINTS, Limits, device_values, make_limits

__all__ = ["KINDS", "REST", "rest_error", "from_request", "to_request", "LIMIT_FIELDS",
           "limits_from_request", "limits_to_rest", "device_to_rest", "leg_from_rest",
           "leg_to_rest", "end_point_to_rest", "posture_note"]

#: robot's SI field names -> the REST fields they are asked as
REST_NAMES = {
    "center_m": "center_mm", "radius_m": "radius_mm", "start_angle_rad": "start_angle_deg",
    "start_m": "start_mm", "end_m": "end_mm", "waypoints_m": "waypoints_mm",
    "p_m": "points_mm", "min_radius_m": "min_radius_mm", "radius_step_m": "radius_step_mm",
    "angle_min_rad": "angle_min_deg", "angle_max_rad": "angle_max_deg",
    "angle_step_rad": "angle_step_deg", "min_length_m": "min_length_mm",
    # the leg (robot.leg.make_leg)
    "thigh_m": "thigh_mm", "shank_m": "shank_mm", "pedal_offset_m": "pedal_offset_mm",
    **{f"{j}_{e}_rad": f"{j}_{e}_deg" for j in ("hip", "knee", "ankle") for e in ("min", "max")},
    "backrest_rad": "backrest_deg", "safety_angle_rad": "safety_angle_deg",
}
#: the REST names and units (mm, deg) robot's errors are shown in
REST = Units(REST_NAMES, {"m": ("mm", 1e3), "rad": ("deg", 180.0 / math.pi)})


def rest_error(e: InputError) -> InputError:
    """A robot error (SI field names and values) as a REST client reads it: the REST
    field, the value and the allowed range in mm and deg (:data:`REST`)."""
    return e.shown_in(REST)

KINDS = ("circle", "line", "freeform", "samples")

_REQUIRED = {
    "circle": ("center_mm", "radius_mm", "period_s"),
    "line": ("start_mm", "end_mm", "duration_s"),
    "freeform": ("waypoints_mm", "duration_s"),
    "samples": ("t_s", "points_mm"),
}
_OPTIONAL = {
    "circle": ("cycles", "start_angle_deg", "direction", "ramp_s"),
    "line": ("cycles",),
    "freeform": ("closed", "cycles", "ramp_s"),
    "samples": (),
}


def _mm_array(fieldname: str, value: Any) -> np.ndarray:
    """A list of [x, y] in mm -> a new array in metres (shape checked later)."""
    arr = float_array(value)
    if arr is None:
        raise InputError(fieldname, None, "a list of [x, y] number pairs",
                         f"{fieldname} must be a list of [x, y] number pairs")
    return arr * 1e-3


def _mm_pair(fieldname: str, value: Any):
    if isinstance(value, (list, tuple)) and len(value) == 2 and all(_is_num(v) for v in value):
        return (float(value[0]) * 1e-3, float(value[1]) * 1e-3)
    raise InputError(fieldname, value, "[x, y] in mm", f"{fieldname} must be [x, y] in mm")


def _mm(fieldname: str, value: Any):
    return float(value) * 1e-3 if _is_num(value) else value  # the constructor rejects it


def from_request(spec: Mapping[str, Any], *, prefix: str = "trajectory") -> Trajectory:
    """A REST ``trajectory`` dict (mm, deg, s) -> the SI trajectory.

    Keys (beyond the contract's, all optional): circle ``start_angle_deg`` (default 0),
    ``direction`` (``"ccw"`` default, ``"cw"``, or +1/-1), ``ramp_s``; freeform
    ``cycles``, ``ramp_s`` (closed only).  A ``None`` value means "absent".  Unknown keys
    are refused, so a misspelt option is never silently ignored.

    Raises:
        InputError: with the field under ``prefix`` (``"trajectory.radius_mm"``), the
            value and the allowed range.
    """
    if not isinstance(spec, Mapping):
        raise InputError(prefix, None, "an object with a 'kind'",
                         f"{prefix} must be an object")
    kind = spec.get("kind")
    if kind not in KINDS:
        raise InputError(f"{prefix}.kind", kind, "one of " + ", ".join(map(repr, KINDS)),
                         f"unknown trajectory kind {kind!r}")
    known = ("kind",) + _REQUIRED[kind] + _OPTIONAL[kind]
    for key in spec:
        if key not in known:
            raise InputError(f"{prefix}.{key}", spec[key],
                             f"keys of a {kind} trajectory: " + ", ".join(known),
                             f"unknown field {key!r} in a {kind} trajectory")
    given = {k: v for k, v in spec.items() if v is not None}
    for key in _REQUIRED[kind]:
        if key not in given:
            raise InputError(f"{prefix}.{key}", None, "required",
                             f"{prefix}.{key} is required for a {kind} trajectory")
    try:
        return _build(kind, given)
    except InputError as e:
        raise rest_error(e).prefixed(prefix) from None


def _build(kind: str, g: dict[str, Any]) -> Trajectory:
    if kind == "circle":
        direction = g.get("direction", "ccw")
        dirs = {"ccw": 1, "cw": -1, 1: 1, -1: -1}
        if isinstance(direction, bool) or not isinstance(direction, (str, int)) \
                or direction not in dirs:
            raise InputError("direction", direction, "'ccw' or 'cw'",
                             f"unknown direction {direction!r}")
        angle = g.get("start_angle_deg", 0.0)
        if _is_num(angle):
            angle = math.radians(float(angle))
        return CircleTrajectory(
            center_m=_mm_pair("center_mm", g["center_mm"]),
            radius_m=_mm("radius_mm", g["radius_mm"]),
            period_s=g["period_s"],
            cycles=g.get("cycles", 1),
            start_angle_rad=angle,
            direction=dirs[direction],
            ramp_s=g.get("ramp_s"),
        )
    if kind == "line":
        return LineTrajectory(
            start_m=_mm_pair("start_mm", g["start_mm"]),
            end_m=_mm_pair("end_mm", g["end_mm"]),
            duration_s=g["duration_s"],
            cycles=g.get("cycles", 1),
        )
    if kind == "freeform":
        return FreeformTrajectory(
            waypoints_m=_mm_array("waypoints_mm", g["waypoints_mm"]),
            duration_s=g["duration_s"],
            closed=g.get("closed", False),
            cycles=g.get("cycles", 1),
            ramp_s=g.get("ramp_s"),
        )
    return SampledTrajectory(t_s=g["t_s"], p_m=_mm_array("points_mm", g["points_mm"]))


def _is_num(x) -> bool:
    return isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, bool)


# -- SI value -> REST dict -------------------------------------------------------------

#: the REST time fields of each kind, divided by the speed of a time-scaled value
_TIME_FIELDS = {"circle": ("period_s", "ramp_s"), "line": ("duration_s",),
                "freeform": ("duration_s", "ramp_s"), "samples": ()}


def _circle(c: CircleTrajectory) -> dict[str, Any]:
    return {
        "kind": "circle",
        "center_mm": [x * 1e3 for x in c.center_m],
        "radius_mm": c.radius_m * 1e3,
        "period_s": c.period_s,
        "cycles": c.cycles,
        "start_angle_deg": math.degrees(c.start_angle_rad),
        "direction": "ccw" if c.direction > 0 else "cw",
        "ramp_s": c.ramp_s,
    }


def _line(ln: LineTrajectory) -> dict[str, Any]:
    return {
        "kind": "line",
        "start_mm": [x * 1e3 for x in ln.start_m],
        "end_mm": [x * 1e3 for x in ln.end_m],
        "duration_s": ln.duration_s,
        "cycles": ln.cycles,
    }


def _freeform(f: FreeformTrajectory) -> dict[str, Any]:
    out = {
        "kind": "freeform",
        "waypoints_mm": (f.waypoints_m * 1e3).tolist(),
        "duration_s": f.duration_s,
        "closed": f.closed,
        "cycles": f.cycles,
    }
    if f.closed:
        out["ramp_s"] = f.ramp_s
    return out


def _samples(s: SampledTrajectory) -> dict[str, Any]:
    return {"kind": "samples", "t_s": s.t_s.tolist(), "points_mm": (s.p_m * 1e3).tolist()}


_WRITERS = {"circle": _circle, "line": _line, "freeform": _freeform, "samples": _samples}


def to_request(traj) -> dict[str, Any]:
    """An SI trajectory value -> its REST dict (mm, deg, s); a time-scaled value gives
    its base's dict with every time field divided by the speed (samples: the times about
    the start time)."""
    if isinstance(traj, TimeScaled):
        r = to_request(traj.base)
        f = 1.0 / traj.speed
        if r["kind"] == "samples":
            t0 = traj.start_s
            r["t_s"] = [t0 + (t - t0) * f for t in r["t_s"]]
            return r
        for key in _TIME_FIELDS[r["kind"]]:
            if r.get(key) is not None:
                r[key] = r[key] * f
        return r
    return _WRITERS[traj.kind](traj)


# -- limits ---------------------------------------------------------------------------

def _limit_fields() -> dict[str, tuple[float, float, str]]:
    """REST limit fields: name -> (lowest, highest, unit) of what a request may ask."""
    f = {"margin_deg": (0.0, 30.0, "deg"), "singularity_warn_deg": (0.0, 45.0, "deg"),
         "max_step_mm": (0.01, 100.0, "mm")}
    for j in JOINTS:
        f[f"{j}_max_speed_dps"] = (0.0, math.inf, "deg/s")
        f[f"{j}_max_accel_dps2"] = (0.0, math.inf, "deg/s^2")
        f[f"{j}_max_torque_nm"] = (0.0, math.inf, "N m")
    f["screw_max_speed_mm_s"] = (0.0, math.inf, "mm/s")
    return f


#: the REST limit fields a request may give, with (lowest, highest, unit)
LIMIT_FIELDS = _limit_fields()


def _limit_si(key: str) -> tuple[str, Any]:
    """A REST limit field's SI name (:data:`robot.validation.limits.LIMIT_NAMES`) and the
    conversion of its value to SI."""
    if key.endswith("_deg"):
        return key[:-4] + "_rad", math.radians
    if key.endswith("_dps"):
        return key[:-4] + "_rad_s", math.radians
    if key.endswith("_dps2"):
        return key[:-5] + "_rad_s2", math.radians
    if key.endswith("_mm"):
        return key[:-3] + "_m", lambda v: v * 1e-3
    if key.endswith("_mm_s"):
        return key[:-5] + "_m_s", lambda v: v * 1e-3
    return key, lambda v: v


def _device_rest(device: Device) -> tuple[dict[str, float], dict[str, float]]:
    """The device's limits a request may only lower, and the console defaults it may only
    raise (a larger margin narrows the ROM, a larger warning angle warns earlier), by REST
    name and in REST units."""
    si, _ = device_values(device)
    floor = {"margin_deg": math.degrees(si["margin_rad"]),
             "singularity_warn_deg": math.degrees(si["singularity_warn_rad"])}
    value: dict[str, float] = {"max_step_mm": si["max_step_m"] * 1e3}
    for j in JOINTS:
        value[f"{j}_max_speed_dps"] = math.degrees(si[f"{j}_max_speed_rad_s"])
        value[f"{j}_max_accel_dps2"] = math.degrees(si[f"{j}_max_accel_rad_s2"])
        value[f"{j}_max_torque_nm"] = float(si[f"{j}_max_torque_nm"])
    if si["screw_max_speed_m_s"] is not None:
        value["screw_max_speed_mm_s"] = si["screw_max_speed_m_s"] * 1e3
    return value, floor


def _checked_limit(key: str, value: Any, fname: str, device: Device,
                   device_value: Mapping[str, float], floor: Mapping[str, float]) -> float:
    """A request's limit ``key``, refused unless finite, in range, and tightening."""
    lo, hi, unit = LIMIT_FIELDS[key]
    v = finite(fname, value, f"a finite number in {unit}")
    if key in device_value:
        dv = device_value[key]
        if not 0 < v <= dv * (1 + 1e-12):
            raise InputError(fname, v, f"0 < {key} <= {dv:g} {unit} (device {device.id!r})",
                             f"{fname} = {v:g} {unit} would loosen the device's limit of "
                             f"{dv:g} {unit}; a request may only tighten it" if v > dv else
                             f"{fname} must be positive")
    elif key in floor and v < floor[key]:
        fv = floor[key]
        raise InputError(fname, v, f"{fv:g}..{hi:g} {unit} (device {device.id!r}: {fv:g} {unit})",
                         f"{fname} = {v:g} {unit} would loosen the device's {fv:g} {unit}; a "
                         "request may only tighten it")
    elif not lo <= v <= hi:
        raise InputError(fname, v, f"{lo:g}..{hi:g} {unit}")
    return v


def limits_from_request(device: Device, raw: Mapping[str, Any] | None = None, *,
                        prefix: str = "limits") -> Limits:
    """The device's limits, tightened by a request's ``limits`` (REST names and units).

    Raises:
        InputError: an unknown field, a non-finite or negative value, or a value that
            would loosen a device limit (``allowed`` says the device's value).
    """
    device_value, floor = _device_rest(device)
    si: dict[str, float] = {}
    own: list[str] = []
    for key, value in dict(raw or {}).items():
        fname = f"{prefix}.{key}"
        if key not in LIMIT_FIELDS:
            raise InputError(fname, value, "one of " + ", ".join(sorted(LIMIT_FIELDS)),
                             f"unknown limit {key!r}")
        if value is None:
            continue
        v = _checked_limit(key, value, fname, device, device_value, floor)
        name, to_si = _limit_si(key)
        if key in device_value and key != "max_step_mm" and v < device_value[key]:
            own.append(name)  # the patient's own limit applies, not the device's assumed one
        si[name] = to_si(v)
    return make_limits(device, si, own=own)


def limits_to_rest(lim: Limits) -> dict[str, float | None]:
    """Limits in REST names and units (what a validation answer shows)."""
    d: dict[str, float | None] = {"margin_deg": math.degrees(lim.margin_rad),
                                  "singularity_warn_deg": math.degrees(lim.singularity_warn_rad),
                                  "max_step_mm": lim.max_step_m * 1e3}
    for j in JOINTS:
        d[f"{j}_max_speed_dps"] = math.degrees(lim.max_speed_rad_s[j])
        d[f"{j}_max_accel_dps2"] = math.degrees(lim.max_accel_rad_s2[j])
        d[f"{j}_max_torque_nm"] = lim.max_torque_nm[j]
    d["screw_max_speed_mm_s"] = (None if lim.screw_max_speed_m_s is None
                                 else lim.screw_max_speed_m_s * 1e3)
    return d


# -- legs -----------------------------------------------------------------------------

#: a leg's REST fields in mm and degrees -> (its SI field, the conversion)
_LEG_FIELDS = {
    "thigh_mm": ("thigh_m", 1e-3), "shank_mm": ("shank_m", 1e-3),
    "pedal_offset_mm": ("pedal_offset_m", 1e-3),
    **{f"{j}_{e}_deg": (f"{j}_{e}_rad", None) for j in ("hip", "knee", "ankle")
       for e in ("min", "max")},
    "backrest_deg": ("backrest_rad", None), "safety_angle_deg": ("safety_angle_rad", None),
}


def _leg_si(key: str, value: Any) -> tuple[str, Any]:
    """A REST leg field's SI name and value (a value that is no number goes as it is:
    :func:`robot.leg.make_leg` refuses it)."""
    if key not in _LEG_FIELDS:
        return key, value
    name, k = _LEG_FIELDS[key]
    if value is None or not is_number(value):
        return name, value
    return name, math.radians(float(value)) if k is None else float(value) * k


def leg_from_rest(*, device: str | Device | None = None, **fields: Any) -> Leg:
    """A leg profile in the REST names and units (``thigh_mm``, ``hip_min_deg``, ...,
    :class:`app.schemas.LegIn`) checked against its device into the SI
    :class:`~robot.leg.Leg`.

    Raises:
        InputError: :func:`robot.leg.make_leg`'s, written in the REST field names and
            units, the value as it was given (an unknown field is Python's ``TypeError``).
    """
    try:
        return make_leg(device=device, **dict(_leg_si(k, v) for k, v in fields.items()))
    except InputError as e:
        err = rest_error(e)
        given = fields.get(err.field)
        if err is not e and is_number(given):
            # the number the client sent, not its round trip through SI (beyond 12 digits)
            err = InputError(err.field, float(given) if isinstance(err.value, float) else given,
                             err.allowed, err.reason, code=err.code, params=err.params)
        raise err from None


def end_point_to_rest(leg: Leg) -> dict[str, Any]:
    """``{"end_point": "pedal", "pedal_offset_mm": ...}`` for a pedal end point, ``{}``
    for the ankle (so every answer about an ankle leg stays as it was)."""
    if leg.end_point == "ankle":
        return {}
    return {"end_point": leg.end_point, "pedal_offset_mm": leg.pedal_offset_m * 1e3}


def posture_note(leg: Leg) -> str | None:
    """The workspace's note on a leg whose posture caps its hip flexion (in degrees), or
    ``None`` when the posture caps nothing."""
    if not leg.hip_capped:
        return None
    return (
        f"{leg.posture} posture: backrest {math.degrees(leg.backrest_rad):g} deg minus "
        f"safety angle {math.degrees(leg.safety_angle_rad):g} deg caps hip flexion at "
        f"{math.degrees(leg.hip_cap_rad):g} deg (entered {math.degrees(leg.hip_max_rad):g})"
        + ("; the backrest and safety angles are assumed (seed 001 Fig. 7 gives the idea, "
           "not the numbers): enter the patient's own" if leg.posture_assumed else "")
    )


def leg_to_rest(leg: Leg) -> dict[str, Any]:
    """The profile in the REST names and units (the inverse of :func:`leg_from_rest`)."""
    d = math.degrees
    return {
        "thigh_mm": leg.thigh_m * 1e3,
        "shank_mm": leg.shank_m * 1e3,
        "hip_min_deg": d(leg.hip_min_rad),
        "hip_max_deg": d(leg.hip_max_rad),
        "knee_min_deg": d(leg.knee_min_rad),
        "knee_max_deg": d(leg.knee_max_rad),
        "ankle_min_deg": d(leg.ankle_min_rad),
        "ankle_max_deg": d(leg.ankle_max_rad),
        "body_mass_kg": leg.body_mass_kg,
        "posture": leg.posture,
        "side": leg.side,
        "backrest_deg": d(leg.backrest_rad),
        "safety_angle_deg": d(leg.safety_angle_rad),
        **end_point_to_rest(leg),
    }


# -- devices --------------------------------------------------------------------------

def device_to_rest(device: Device) -> dict[str, Any]:
    """The device as the REST API shows it (mm, deg); ``ankle_height_mm`` (the
    ankle-pedal range, seed 000 Table 1) only for a device whose file gives it."""
    joints = {}
    for name, j in device.joints.items():
        joints[name] = {
            "min_deg": j.min_deg,
            "max_deg": j.max_deg,
            "max_torque_nm": j.max_torque_nm.to_dict(),
            "max_speed_dps": _deg_limit(j.max_speed_rad_s),
            "max_accel_dps2": _deg_limit(j.max_accel_rad_s2),
        }
    return {
        "id": device.id,
        "name": device.name,
        "source": device.source,
        "thigh_mm": {"min": device.thigh_range_m[0] * 1e3, "max": device.thigh_range_m[1] * 1e3},
        "shank_mm": {"min": device.shank_range_m[0] * 1e3, "max": device.shank_range_m[1] * 1e3},
        "lengths_assumed": device.lengths_assumed,
        "joints": joints,
        "actuators": _plain(device.actuators),
        "links": {k: v.to_dict() for k, v in device.links.items()},
        "posture": {name: {"backrest_deg": _deg_limit(ps.backrest_rad),
                           "safety_angle_deg": _deg_limit(ps.safety_angle_rad),
                           "hip_cap_deg": _deg(ps.backrest_rad.value - ps.safety_angle_rad.value),
                           "assumed": ps.assumed}
                    for name, ps in device.postures.items()},
        **({"ankle_height_mm": {"min": float(ah["min"]), "max": float(ah["max"])}}
           if isinstance(ah := device.raw.get("ankle_height_mm"), Mapping) else {}),
    }


def _deg(rad: float) -> float:
    return float(f"{math.degrees(rad):.12g}")


def _deg_limit(limit: Limit) -> dict[str, Any]:
    """In degrees as the file gives it: 12 significant digits drop the round trip's
    noise (60 deg/s, not 59.99999999999999)."""
    return Limit(float(f"{math.degrees(limit.value):.12g}"), limit.assumed, limit.basis).to_dict()


def _plain(obj: Any) -> Any:
    if isinstance(obj, Mapping):
        return {k: _plain(v) for k, v in obj.items()}
    return obj
