"""The limits a trajectory is validated against: the device's maxima, tightened by a caller.

:func:`make_limits` gives :class:`Limits` in SI: the device's, with the values a caller
tightens them to (SI names, :data:`LIMIT_NAMES`).  A request's ``limits`` (REST names and
units) are read, and checked never to loosen a device limit, at the web boundary
(:func:`app.convert.limits_from_request`).
"""

from __future__ import annotations

import math
from collections.abc import Collection, Mapping
from dataclasses import dataclass, field

from ..devices import Device
from ..errors import InputError

__all__ = ["JOINTS", "LIMIT_NAMES", "Limits", "make_limits", "device_values"]

JOINTS = ("hip", "knee", "ankle")
#: console defaults a caller may only tighten
_DEFAULT_MARGIN_RAD, _DEFAULT_WARN_RAD, _DEFAULT_STEP_M = 0.0, math.radians(5.0), 0.010


def _limit_names() -> tuple[str, ...]:
    names = ["margin_rad", "singularity_warn_rad", "max_step_m"]
    for j in JOINTS:
        names += [f"{j}_max_speed_rad_s", f"{j}_max_accel_rad_s2", f"{j}_max_torque_nm"]
    return (*names, "screw_max_speed_m_s")


#: the limits a caller may tighten, by SI name
LIMIT_NAMES = _limit_names()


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


def device_values(device: Device) -> tuple[dict[str, float | None], dict[str, bool]]:
    """The device's limits by SI name (:data:`LIMIT_NAMES`; the console defaults for the
    margin, the singularity warning and the step), and which of them are assumed figures
    (``screw_max_speed_m_s`` is None for a device without lead screws)."""
    si: dict[str, float | None] = {"max_step_m": _DEFAULT_STEP_M, "margin_rad": _DEFAULT_MARGIN_RAD,
                                   "singularity_warn_rad": _DEFAULT_WARN_RAD}
    assumed: dict[str, bool] = {}
    for j in JOINTS:
        js = device.joint(j)
        for key, lim in ((f"{j}_max_speed_rad_s", js.max_speed_rad_s),
                         (f"{j}_max_accel_rad_s2", js.max_accel_rad_s2),
                         (f"{j}_max_torque_nm", js.max_torque_nm)):
            si[key] = lim.value
            assumed[key] = lim.assumed
    si["screw_max_speed_m_s"], assumed["screw_max_speed_m_s"] = _screw_speed_limit(device)
    return si, assumed


def make_limits(device: Device, tightened: Mapping[str, float] | None = None, *,
                own: Collection[str] | None = None) -> Limits:
    """The device's limits (SI), with the values of ``tightened`` (SI names,
    :data:`LIMIT_NAMES`) in place of the device's.

    The caller gives values that tighten the device's (a request's are checked at the web
    boundary, :func:`app.convert.limits_from_request`).  ``own``: the names whose value is
    the patient's own, no longer the device's assumed figure (default: those given below
    the device's value).

    Raises:
        InputError: a name that is not a limit's.
    """
    si, assumed = device_values(device)
    given = dict(tightened or {})
    for key in given:
        if key not in LIMIT_NAMES:
            raise InputError(key, given[key], "one of " + ", ".join(sorted(LIMIT_NAMES)),
                             f"unknown limit {key!r}")
    if own is None:
        own = [k for k, v in given.items() if si[k] is not None and v < si[k]]
    for key in own:
        if key in assumed:
            assumed[key] = False  # the patient's own limit applies, not the device's assumed one
    si.update(given)
    return Limits(si["margin_rad"],
                  {j: si[f"{j}_max_speed_rad_s"] for j in JOINTS},
                  {j: si[f"{j}_max_accel_rad_s2"] for j in JOINTS},
                  {j: si[f"{j}_max_torque_nm"] for j in JOINTS},
                  si["screw_max_speed_m_s"], si["singularity_warn_rad"], si["max_step_m"],
                  assumed)
