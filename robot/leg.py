"""The patient's leg profile and the planar kinematics of thigh and shank.

Frame (DESIGN.md): sagittal plane, hip joint at the origin, x forward along the thigh at
hip 0, y up.  Hip angle counter-clockwise from +x; knee angle of the shank relative to
the thigh, flexion negative; the end point is the ankle joint centre::

    p = l1 (cos h, sin h) + l2 (cos(h + k), sin(h + k))        (seed 001, eq. 1)

or, with ``end_point="pedal"``, the pedal: seed 000 section 4.1 treats the crus and the
segment between the ankle and the pedal as one link, so ``l2`` is the crus
``shank + pedal_offset`` (:attr:`Leg.crus_m`; the offset is the device's ankle height,
seed 000 Table 1: 60-90 mm).  The dynamics keep the anatomical segments.

Everything here is SI: metres and radians.  :func:`make_leg` checks a profile once; its
errors name the SI fields, and the REST boundary (:func:`app.convert.leg_from_rest`, which
takes the profile in mm and degrees) writes them in the REST names and units.

Posture (seed 001, Fig. 7).  The trunk lies on a backrest at ``backrest_rad`` measured
like the hip angle (counter-clockwise from +x), and the thigh must keep at least
``safety_angle_rad`` from the trunk, so hip flexion is capped at
``backrest_rad - safety_angle_rad``.  Seed 001 Fig. 7 gives the idea, not the numbers:
the defaults come from the device file's ``posture`` block, marked ``assumed`` with their
basis (the presets, documented in the README), and a leg that uses them says so
(``Leg.posture_assumed``).  In degrees, as the device files give them:

=========  ============  ================  ===============
posture    backrest      safety angle      hip cap
=========  ============  ================  ===============
sitting    110           40                70
lying      170           40                130
=========  ============  ================  ===============

The cap is not a silent clamp: the profile keeps the hip range as entered, reports
``hip_max_effective_rad`` (the app says why: :func:`app.convert.posture_note`), and the
workspace and validator use the effective range.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ._checks import in_span
from .devices import DEFAULT_POSTURES_DEG, Device, get_device
from .errors import InputError, Units

__all__ = [
    "Leg",
    "make_leg",
    "POSTURES",
    "forward_kinematics",
    "inverse_kinematics",
    "knee_position",
    "BODY_MASS_RANGE_KG",
    "DEFAULT_BODY_MASS_KG",
    "ankle_height_range_mm",
]

Posture = Literal["sitting", "lying"]
Side = Literal["left", "right"]
EndPoint = Literal["ankle", "pedal"]

#: Posture defaults of a device file without its own: (backrest, safety angle), degrees.
POSTURES: dict[str, tuple[float, float]] = DEFAULT_POSTURES_DEG
BODY_MASS_RANGE_KG = (20.0, 250.0)
DEFAULT_BODY_MASS_KG = 75.0
#: backrest angles, upright to flat, and thigh-trunk safety angles a leg may have, rad
BACKREST_RANGE_RAD = (math.radians(90.0), math.radians(180.0))
SAFETY_ANGLE_RANGE_RAD = (0.0, math.radians(90.0))
_CAP_TOL_RAD = 1e-9  # far below any angle a leg is entered with (0.1 deg = 1.7e-3 rad)


@dataclass(frozen=True)
class Leg:
    """A checked patient leg profile on one device. SI units; immutable.

    Build it with :func:`make_leg`, which checks every field once (SI); code that receives
    a ``Leg`` trusts it.
    """

    thigh_m: float
    shank_m: float
    hip_min_rad: float
    hip_max_rad: float
    knee_min_rad: float
    knee_max_rad: float
    ankle_min_rad: float
    ankle_max_rad: float
    body_mass_kg: float
    posture: Posture
    side: Side
    backrest_rad: float
    safety_angle_rad: float
    #: the device's value (compared and hashed by id and content), not a name to look up:
    #: caches keyed on a leg see a device file's new values after it is overwritten
    device: Device
    posture_assumed: bool = False  # the backrest or safety angle is the device's assumed default
    #: the tracked end point: the ankle joint centre (default) or the pedal, which lies
    #: ``pedal_offset_m`` beyond the ankle along the crus (seed 000 section 4.1 treats
    #: the crus and the ankle-pedal segment as one link: crus = shank + offset)
    end_point: EndPoint = "ankle"
    pedal_offset_m: float = 0.0

    @property
    def crus_m(self) -> float:
        """Knee axis to the tracked end point, m: the shank, plus the pedal offset when
        the end point is the pedal.  The planar kinematics (workspace, IK, plans,
        validator, 3D target) use this; the dynamics keep the anatomical segments."""
        return self.shank_m + self.pedal_offset_m

    # -- derived limits ---------------------------------------------------------------
    @property
    def hip_cap_rad(self) -> float:
        """The posture's cap on hip flexion: backrest minus safety angle."""
        return self.backrest_rad - self.safety_angle_rad

    @property
    def hip_max_effective_rad(self) -> float:
        """Hip maximum after the posture cap."""
        return self.hip_cap_rad if self.hip_capped else self.hip_max_rad

    @property
    def hip_capped(self) -> bool:
        """The posture cap is below the entered maximum (by more than rounding: degrees
        entered as 120 - 40 and 80 differ by 1e-14 rad once converted)."""
        return self.hip_cap_rad < self.hip_max_rad - _CAP_TOL_RAD

    @property
    def hip_range_rad(self) -> tuple[float, float]:
        """Effective hip range (posture applied)."""
        return self.hip_min_rad, self.hip_max_effective_rad

    @property
    def knee_range_rad(self) -> tuple[float, float]:
        return self.knee_min_rad, self.knee_max_rad

    @property
    def device_id(self) -> str:
        return self.device.id


def make_leg(
    *,
    thigh_m: float,
    shank_m: float,
    hip_min_rad: float,
    hip_max_rad: float,
    knee_min_rad: float,
    knee_max_rad: float,
    ankle_min_rad: float | None = None,
    ankle_max_rad: float | None = None,
    body_mass_kg: float | None = None,
    posture: str | None = None,
    side: str | None = None,
    backrest_rad: float | None = None,
    safety_angle_rad: float | None = None,
    end_point: str | None = None,
    pedal_offset_m: float | None = None,
    device: str | Device | None = None,
) -> Leg:
    """Check a profile (SI: metres, radians, kg) against its device and return the
    :class:`Leg`.  A field left ``None`` takes the device's value (the ankle range, the
    posture's backrest and safety angle, the middle of the ankle height range for the
    pedal offset) or the default (75 kg, sitting, right, the ankle end point).

    Raises:
        InputError: naming the (SI) field, the value and the allowed range, for a
            missing, non-finite or out-of-range value, a min not below its max, an unknown
            device, posture or side, or a posture that leaves no hip range; for the end
            point: an unknown one, a pedal offset with the ankle end point, a pedal on a
            device without an ankle height range, or an offset outside that range.  A
            caller with names and units of its own writes it in them with
            :meth:`~robot.errors.InputError.shown_in` (:func:`app.convert.leg_from_rest`).
    """
    dev = device if isinstance(device, Device) else get_device(device)
    dname = f"device {dev.id!r}"
    thigh = in_span("thigh_m", thigh_m, *dev.thigh_range_m, "m", f"{dname} thigh range")
    shank = in_span("shank_m", shank_m, *dev.shank_range_m, "m", f"{dname} shank range")
    hip_lo, hip_hi = _joint_range(dev, "hip", hip_min_rad, hip_max_rad)
    knee_lo, knee_hi = _joint_range(dev, "knee", knee_min_rad, knee_max_rad)
    if knee_hi > 0.0:
        raise InputError.written(lambda u: InputError(
            u.name("knee_max_rad"), u.shown(knee_hi, "rad"),
            f"<= 0 {u.unit('rad')} (flexion is negative)",
            f"the knee cannot hyperextend: {u.name('knee_max_rad')} must be <= 0"))
    ankle_spec = dev.joint("ankle")
    ankle_lo, ankle_hi = _joint_range(
        dev, "ankle",
        ankle_spec.min_rad if ankle_min_rad is None else ankle_min_rad,
        ankle_spec.max_rad if ankle_max_rad is None else ankle_max_rad,
    )
    mass = in_span("body_mass_kg", DEFAULT_BODY_MASS_KG if body_mass_kg is None else body_mass_kg,
                     *BODY_MASS_RANGE_KG, "kg", "adult and child body masses")

    posture = "sitting" if posture is None else posture
    if posture not in POSTURES:
        raise InputError("posture", posture, "one of 'sitting', 'lying'", f"unknown posture {posture!r}")
    side = "right" if side is None else side
    if side not in ("left", "right"):
        raise InputError("side", side, "one of 'left', 'right'", f"unknown side {side!r}")
    spec = dev.postures[posture]
    assumed = ((backrest_rad is None and spec.backrest_rad.assumed)
               or (safety_angle_rad is None and spec.safety_angle_rad.assumed))
    backrest = in_span("backrest_rad",
                       spec.backrest_rad.value if backrest_rad is None else backrest_rad,
                       *BACKREST_RANGE_RAD, "rad", "upright to flat")
    safety = in_span("safety_angle_rad",
                     spec.safety_angle_rad.value if safety_angle_rad is None else safety_angle_rad,
                     *SAFETY_ANGLE_RANGE_RAD, "rad", "thigh-trunk safety angles")
    _check_cap(posture, backrest, safety, hip_lo)
    end, offset = _end_point(dev, end_point, pedal_offset_m)
    return Leg(
        thigh_m=thigh, shank_m=shank,
        hip_min_rad=hip_lo, hip_max_rad=hip_hi,
        knee_min_rad=knee_lo, knee_max_rad=knee_hi,
        ankle_min_rad=ankle_lo, ankle_max_rad=ankle_hi,
        body_mass_kg=mass, posture=posture, side=side,  # type: ignore[arg-type]
        backrest_rad=backrest, safety_angle_rad=safety, device=dev,
        posture_assumed=bool(assumed), end_point=end, pedal_offset_m=offset,
    )


def _joint_range(dev: Device, name: str, lo_v, hi_v) -> tuple[float, float]:
    """A joint's (min, max), rad, each inside the device's range and min below max."""
    spec = dev.joint(name)
    what = f"device {dev.id!r} {name} range"
    lo_f, hi_f = f"{name}_min_rad", f"{name}_max_rad"
    lo = in_span(lo_f, lo_v, spec.min_rad, spec.max_rad, "rad", what)
    hi = in_span(hi_f, hi_v, spec.min_rad, spec.max_rad, "rad", what)
    if not lo < hi:
        def write(u: Units) -> InputError:
            lo_s, hi_s, unit = u.shown(lo, "rad"), u.shown(hi, "rad"), u.unit("rad")
            return InputError(u.name(lo_f), lo_s, f"below {u.name(hi_f)} = {hi_s:g} {unit}",
                              f"{u.name(lo_f)} = {lo_s:g} {unit} must be below "
                              f"{u.name(hi_f)} = {hi_s:g} {unit}")
        raise InputError.written(write)
    return lo, hi


def _check_cap(posture: str, backrest: float, safety: float, hip_lo: float) -> None:
    """Refuse a posture whose hip cap (backrest - safety) is at or below the hip minimum
    (within :data:`_CAP_TOL_RAD`: degrees entered as 110 - 40 and 70 differ by an ulp
    once converted)."""
    cap = backrest - safety
    if cap > hip_lo + _CAP_TOL_RAD:
        return

    def write(u: Units) -> InputError:
        unit, lo_s = u.unit("rad"), u.shown(hip_lo, "rad")
        return InputError(
            u.name("hip_min_rad"), lo_s, f"below the {posture} hip cap {u.shown(cap, 'rad'):g} {unit}",
            f"the {posture} posture caps hip flexion at {u.shown(cap, 'rad'):g} {unit} "
            f"(backrest {u.shown(backrest, 'rad'):g} - safety {u.shown(safety, 'rad'):g}), "
            f"at or below {u.name('hip_min_rad')} = {lo_s:g}")
    raise InputError.written(write)


def ankle_height_range_mm(dev: Device) -> tuple[float, float] | None:
    """The device's ankle height range (ankle axis to pedal, mm as its file gives it;
    seed 000 Table 1), or ``None`` when its file gives none."""
    spec = (getattr(dev, "raw", None) or {}).get("ankle_height_mm")
    if isinstance(spec, Mapping) and "min" in spec and "max" in spec:
        return float(spec["min"]), float(spec["max"])
    return None


def _end_point(dev: Device, end_point, pedal_offset_m) -> tuple[str, float]:
    """(end point, pedal offset m), checked against the device's ankle height range.
    The default offset is the middle of that range (the 3D view's default foot)."""
    end = "ankle" if end_point is None else end_point
    if end not in ("ankle", "pedal"):
        raise InputError("end_point", end, "one of 'ankle', 'pedal'", f"unknown end point {end!r}")
    if end == "ankle":
        if pedal_offset_m is not None:
            raise InputError.written(lambda u: InputError(
                u.name("pedal_offset_m"), u.shown(pedal_offset_m, "m"), "only with end_point 'pedal'",
                f"{u.name('pedal_offset_m')} goes with end_point 'pedal' (the end point is the ankle)"))
        return end, 0.0
    rng = ankle_height_range_mm(dev)
    if rng is None:
        raise InputError("end_point", end, f"'ankle' (device {dev.id!r} gives no ankle height range)",
                         f"device {dev.id!r} has no ankle height range: the pedal cannot be the end point")
    lo, hi = rng
    if pedal_offset_m is None:
        return end, 0.5 * (lo + hi) * 1e-3
    return end, in_span("pedal_offset_m", pedal_offset_m, lo * 1e-3, hi * 1e-3, "m",
                        f"device {dev.id!r} ankle height range")


# -- kinematics ----------------------------------------------------------------------

def forward_kinematics(leg: Leg, hip_rad, knee_rad) -> np.ndarray:
    """End point (the ankle centre, or the pedal: :attr:`Leg.crus_m`) for joint angles.
    ``hip_rad``, ``knee_rad``: broadcastable arrays; returns shape ``broadcast + (2,)``
    in metres."""
    h = np.asarray(hip_rad, dtype=float)
    hk = h + np.asarray(knee_rad, dtype=float)
    l1, l2 = leg.thigh_m, leg.crus_m
    return np.stack([l1 * np.cos(h) + l2 * np.cos(hk), l1 * np.sin(h) + l2 * np.sin(hk)], axis=-1)


def knee_position(leg: Leg, hip_rad) -> np.ndarray:
    """Knee joint centre, shape ``hip.shape + (2,)``, metres."""
    h = np.asarray(hip_rad, dtype=float)
    return leg.thigh_m * np.stack([np.cos(h), np.sin(h)], axis=-1)


def inverse_kinematics(leg: Leg, points_m) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Joint angles of the knee-flexed branch (knee <= 0) for end points (the ankle, or
    the pedal: :attr:`Leg.crus_m`).

    Args:
        points_m: shape ``(N, 2)`` (or ``(2,)``), metres.

    Returns:
        ``(hip_rad, knee_rad, reachable)``, each shape ``(N,)``.  Where the point is out
        of the leg's reach (farther than l1 + l2 or nearer than |l1 - l2|) the angles are
        NaN and ``reachable`` is False.  The hip angle is wrapped to the turn centred on
        the middle of the hip range, so it compares directly with the limits.
    """
    p = np.asarray(points_m, dtype=float)
    x, y = p[..., 0], p[..., 1]
    l1, l2 = leg.thigh_m, leg.crus_m
    r2 = x * x + y * y
    c = (r2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    # a hair of tolerance so points on the fully extended/flexed circle count
    reachable = (c <= 1.0 + 1e-12) & (c >= -1.0 - 1e-12)
    c = np.clip(c, -1.0, 1.0)
    knee = -np.arccos(c)
    phi = np.arctan2(y, x)
    hip = phi - np.arctan2(l2 * np.sin(knee), l1 + l2 * np.cos(knee))
    mid = 0.5 * (leg.hip_min_rad + leg.hip_max_rad)
    hip = mid + np.remainder(hip - mid + np.pi, 2.0 * np.pi) - np.pi
    hip = np.where(reachable, hip, np.nan)
    knee = np.where(reachable, knee, np.nan)
    return hip, knee, reachable
