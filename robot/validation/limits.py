"""The limits a trajectory is validated against: the device's maxima, tightened by a request.

:func:`make_limits` reads the request's ``limits`` (REST names and units, :data:`LIMIT_FIELDS`)
and gives :class:`Limits` in SI; a request may tighten any limit and never loosen one past
the device's (or past the console's default for the margin, the singularity warning and the
step).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from .._checks import finite
from ..devices import Device
from ..errors import InputError

__all__ = ["JOINTS", "LIMIT_FIELDS", "Limits", "make_limits"]

JOINTS = ("hip", "knee", "ankle")
#: console defaults a request may only tighten
_DEFAULT_MARGIN_RAD, _DEFAULT_WARN_RAD, _DEFAULT_STEP_M = 0.0, math.radians(5.0), 0.010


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


LIMIT_FIELDS = _limit_fields()


@dataclass(frozen=True)
class Limits:
    """Limits in SI.  ``assumed`` marks the values that came from an assumed device figure."""

    margin_rad: float
    max_speed_rad_s: Mapping[str, float]
    max_accel_rad_s2: Mapping[str, float]
    max_torque_nm: Mapping[str, float]
    screw_max_speed_m_s: float | None
    singularity_warn_rad: float
    max_step_m: float
    assumed: Mapping[str, bool] = field(default_factory=dict)

    def to_rest(self) -> dict[str, float | None]:
        d: dict[str, float | None] = {"margin_deg": math.degrees(self.margin_rad),
                                      "singularity_warn_deg": math.degrees(self.singularity_warn_rad),
                                      "max_step_mm": self.max_step_m * 1e3}
        for j in JOINTS:
            d[f"{j}_max_speed_dps"] = math.degrees(self.max_speed_rad_s[j])
            d[f"{j}_max_accel_dps2"] = math.degrees(self.max_accel_rad_s2[j])
            d[f"{j}_max_torque_nm"] = self.max_torque_nm[j]
        d["screw_max_speed_mm_s"] = (None if self.screw_max_speed_m_s is None
                                     else self.screw_max_speed_m_s * 1e3)
        return d


def _screw_speed_limit(device: Device) -> tuple[float | None, bool]:
    if device.actuator_kind != "escm":
        return None, False
    vals = []
    assumed = False
    for j in ("hip", "knee"):
        spec = device.actuators.get(j, {})
        raw = spec.get("max_screw_speed_mm_s")
        if raw is None:
            continue
        if isinstance(raw, Mapping):
            vals.append(float(raw["value"]) * 1e-3)
            assumed |= bool(raw.get("assumed", False))
        else:
            vals.append(float(raw) * 1e-3)
    return (min(vals), assumed) if vals else (None, False)


def _device_values(device: Device) -> tuple[dict[str, float], dict[str, float], dict[str, bool]]:
    """The device's limits by REST name: in the REST units (what a request may only
    lower), in SI (the default), and which of them are assumed figures."""
    value: dict[str, float] = {"max_step_mm": _DEFAULT_STEP_M * 1e3}
    si: dict[str, float | None] = {"max_step_mm": _DEFAULT_STEP_M, "margin_deg": _DEFAULT_MARGIN_RAD,
                                   "singularity_warn_deg": _DEFAULT_WARN_RAD}
    assumed: dict[str, bool] = {}
    for j in JOINTS:
        js = device.joint(j)
        for key, lim, conv in ((f"{j}_max_speed_dps", js.max_speed_rad_s, math.degrees),
                               (f"{j}_max_accel_dps2", js.max_accel_rad_s2, math.degrees),
                               (f"{j}_max_torque_nm", js.max_torque_nm, float)):
            value[key], si[key] = conv(lim.value), lim.value
            assumed[key] = lim.assumed
    screw, assumed["screw_max_speed_mm_s"] = _screw_speed_limit(device)
    si["screw_max_speed_mm_s"] = screw
    if screw is not None:
        value["screw_max_speed_mm_s"] = screw * 1e3
    return value, si, assumed


#: the console defaults a request may only raise (a larger margin narrows the ROM, a larger
#: warning angle warns earlier)
_FLOOR = {"margin_deg": math.degrees(_DEFAULT_MARGIN_RAD),
          "singularity_warn_deg": math.degrees(_DEFAULT_WARN_RAD)}


def _checked_value(key: str, value: Any, fname: str, device: Device,
                   device_value: Mapping[str, float]) -> float:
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
    elif key in _FLOOR and v < _FLOOR[key]:
        fv = _FLOOR[key]
        raise InputError(fname, v, f"{fv:g}..{hi:g} {unit} (device {device.id!r}: {fv:g} {unit})",
                         f"{fname} = {v:g} {unit} would loosen the device's {fv:g} {unit}; a "
                         "request may only tighten it")
    elif not lo <= v <= hi:
        raise InputError(fname, v, f"{lo:g}..{hi:g} {unit}")
    return v


def _si(key: str, v: float) -> float:
    """A REST limit value in SI."""
    if key.endswith(("_deg", "_dps", "_dps2")):
        return math.radians(v)
    if key.endswith(("_mm", "_mm_s")):
        return v * 1e-3
    return v


def make_limits(device: Device, raw: Mapping[str, Any] | None = None, *, prefix: str = "limits"
                ) -> Limits:
    """The device's limits, tightened by a request's ``limits`` (REST names and units).

    Raises:
        InputError: an unknown field, a non-finite or negative value, or a value that
            would loosen a device limit (``allowed`` says the device's value).
    """
    device_value, si, assumed = _device_values(device)
    for key, value in dict(raw or {}).items():
        fname = f"{prefix}.{key}"
        if key not in LIMIT_FIELDS:
            raise InputError(fname, value, "one of " + ", ".join(sorted(LIMIT_FIELDS)),
                             f"unknown limit {key!r}")
        if value is None:
            continue
        v = _checked_value(key, value, fname, device, device_value)
        if key in assumed and key in device_value and v < device_value[key]:
            assumed[key] = False  # the patient's own limit applies, not the device's assumed one
        si[key] = _si(key, v)
    return Limits(si["margin_deg"],
                  {j: si[f"{j}_max_speed_dps"] for j in JOINTS},
                  {j: si[f"{j}_max_accel_dps2"] for j in JOINTS},
                  {j: si[f"{j}_max_torque_nm"] for j in JOINTS},
                  si["screw_max_speed_mm_s"], si["singularity_warn_deg"], si["max_step_mm"],
                  assumed)
