"""What the hip and knee ESCM share: the extremes of a quantity over a joint range, the
statics over the lever (torque, transmission ratio, dead points), the device fields.
SI: metres, radians, newtons."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from .._checks import finite, finite_array, number
from ..devices import Device
from ..errors import InputError

_DEAD_LEVER_M = 1e-9       # |lever| below this is a dead point (force -> torque is singular)


def _range(lo: Any, hi: Any, field: str) -> tuple[float, float]:
    lo_v, hi_v = finite(f"{field}_min", lo), finite(f"{field}_max", hi)
    if not lo_v <= hi_v:
        raise InputError(f"{field}_min", lo_v, f"<= {field}_max = {hi_v:g}",
                         f"{field}_min = {lo_v:g} must not exceed {field}_max = {hi_v:g}")
    return lo_v, hi_v


def _actuator(device: Device, joint: str) -> Mapping[str, Any]:
    if device.actuator_kind != "escm" or joint not in device.actuators:
        raise InputError("device", device.id, "a device with ESCM lead-screw actuators",
                         f"device {device.id!r} has no ESCM {joint} mechanism")
    return device.actuators[joint]


def _field(spec: Mapping[str, Any], key: str, device: Device, joint: str) -> float:
    where = f"device {device.id}.actuators.{joint}.{key}"
    raw = spec.get(key)
    if isinstance(raw, Mapping):
        raw = raw.get("value")
    if raw is None:
        raise InputError(where, None, "a number", f"{where} is missing")
    return finite(where, raw)


def _wrap_above(angle: np.ndarray, lo: np.ndarray) -> np.ndarray:
    """``angle`` shifted by a multiple of 2 pi into ``[lo, lo + 2 pi)``."""
    return lo + np.mod(angle - lo, 2.0 * math.pi)


@dataclass(frozen=True)
class Extremes:
    """Minimum and maximum of a quantity over a joint range, with where they occur.

    ``min``/``max`` are in the quantity's unit (m for lengths, m/rad for levers);
    ``argmin_rad``/``argmax_rad`` are joint angles in radians.
    """

    min: float
    argmin_rad: float
    max: float
    argmax_rad: float


def _extremes_from_candidates(f: Callable[[np.ndarray], np.ndarray],
                              candidates: np.ndarray) -> Extremes:
    v = np.asarray(f(candidates), dtype=float)
    i, j = int(np.argmin(v)), int(np.argmax(v))
    return Extremes(float(v[i]), float(candidates[i]), float(v[j]), float(candidates[j]))


def extremes_on_grid(
    f: Callable[[np.ndarray], np.ndarray],
    lo: float,
    hi: float,
    *,
    samples: int = 241,
    refine: str = "golden",
    golden_iterations: int = 48,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Minimum and maximum of a smooth 1-D function over ``[lo, hi]``, batched.

    ``f`` maps angles of shape ``(..., k)`` to values of shape ``(..., k)`` (it may
    broadcast design parameters of shape ``(..., 1)``).  The extremes are bracketed on a
    grid of ``samples`` points (both ends included) and refined inside the bracket by
    golden-section search (``refine="golden"``, to about 1e-9 of the grid step) or by one
    parabola through the three samples around the grid extreme (``refine="parabola"``,
    cheap, error O(step^3)), or not at all (``refine="none"``).  The result is never worse
    than the best grid sample.

    Returns ``(vmin, qmin, vmax, qmax)``, each of the batch shape ``(...)``.
    """
    if samples < 3:
        raise InputError("samples", samples, ">= 3", "at least 3 grid samples are needed")
    t = np.linspace(lo, hi, samples)
    v = np.asarray(f(t), dtype=float)
    h = t[1] - t[0]
    out = []
    for sign in (1.0, -1.0):
        sv = sign * v
        i = np.argmin(sv, axis=-1)
        best = np.take_along_axis(sv, i[..., None], axis=-1)[..., 0]
        q_best = t[i]
        if refine == "golden" and h > 0:
            a = t[np.clip(i - 1, 0, samples - 1)][..., None]
            b = t[np.clip(i + 1, 0, samples - 1)][..., None]
            g = (math.sqrt(5.0) - 1.0) / 2.0
            c, d = b - g * (b - a), a + g * (b - a)
            fc, fd = sign * f(c), sign * f(d)
            for _ in range(golden_iterations):
                left = fc < fd                      # the minimum lies in [a, d]
                a, b = np.where(left, a, c), np.where(left, d, b)
                keep, f_keep = np.where(left, c, d), np.where(left, fc, fd)
                p = np.where(left, b - g * (b - a), a + g * (b - a))
                fp = sign * f(p)
                c, fc = np.where(left, p, keep), np.where(left, fp, f_keep)
                d, fd = np.where(left, keep, p), np.where(left, f_keep, fp)
            q_r = ((a + b) / 2.0)[..., 0]
            v_r = sign * np.asarray(f(q_r[..., None]), dtype=float)[..., 0]
            better = v_r < best
            best, q_best = np.where(better, v_r, best), np.where(better, q_r, q_best)
        elif refine == "parabola" and h > 0:
            im = np.clip(i, 1, samples - 2)
            y0 = np.take_along_axis(sv, (im - 1)[..., None], axis=-1)[..., 0]
            y1 = np.take_along_axis(sv, im[..., None], axis=-1)[..., 0]
            y2 = np.take_along_axis(sv, (im + 1)[..., None], axis=-1)[..., 0]
            den = y0 - 2.0 * y1 + y2
            interior = (i == im) & (den > 0)
            off = np.where(interior, 0.5 * (y0 - y2) / np.where(den > 0, den, 1.0), 0.0)
            v_p = y1 - 0.25 * (y0 - y2) * off
            q_p = t[im] + off * h
            better = interior & (v_p < best)
            best, q_best = np.where(better, v_p, best), np.where(better, q_p, q_best)
        elif refine not in ("golden", "parabola", "none"):
            raise InputError("refine", refine, "one of 'golden', 'parabola', 'none'")
        out.append((sign * best, q_best))
    (vmin, qmin), (vmax, qmax) = out
    return vmin, qmin, vmax, qmax


def _critical_in(lo: float, hi: float, offsets: list[float]) -> np.ndarray:
    """The ends of ``[lo, hi]`` plus every ``offset + 2 pi k`` inside it."""
    pts = [lo, hi]
    two_pi = 2.0 * math.pi
    for off in offsets:
        c = float(_wrap_above(np.asarray(off), np.asarray(lo)))
        while c <= hi:
            pts.append(c)
            c += two_pi
    return np.asarray(pts)



class _ESCM:
    """The statics, dead points and ranges the hip and knee ESCM share, over the
    subclass's :meth:`lever_m` and :meth:`lever_range_m`; the messages name its joint."""

    _joint: ClassVar[str]           # "hip" / "knee": the joint in fields and messages
    _lever_name: ClassVar[str]      # the lever in messages
    _lever_symbol: ClassVar[str]    # its symbol in messages
    _drivable_rule: ClassVar[str]   # what require_drivable allows

    def transmission_ratio(self, q_rad: Any, belt_ratio: float, lead_m: float) -> np.ndarray:
        """Joint torque over motor torque, ``2 pi r_belt lever / e`` (seed 000 eq. 2);
        shape of ``q_rad``.  ``belt_ratio`` = ``r_belt`` (nut wheel over motor wheel),
        ``lead_m`` = the screw lead ``e`` in metres."""
        br = number("belt_ratio", belt_ratio, lo=0.0, lo_open=True)
        e = number("lead_m", lead_m, lo=0.0, lo_open=True)
        return 2.0 * math.pi * br * self.lever_m(q_rad) / e

    def torque_nm(self, q_rad: Any, force_n: Any) -> np.ndarray:
        """Joint torque of an axial screw force, ``tau = F * lever``, N m; broadcast of the
        inputs.  A positive force drives the joint towards larger angles: a pull at the
        hip, a push at the knee (:attr:`screw_sign`)."""
        return finite_array("force_n", force_n) * self.lever_m(q_rad)

    def _drivable_lever(self, q_rad: Any) -> np.ndarray:
        lever = self.lever_m(q_rad)
        dead = np.abs(lever) < _DEAD_LEVER_M
        if np.any(dead):
            j = self._joint
            q = np.broadcast_to(finite_array(f"{j}_rad", q_rad), lever.shape)[dead].ravel()[0]
            raise InputError(f"{j}_rad", float(q), f"angles where {self._lever_name} is not zero",
                             f"{j} {math.degrees(q):g} deg is a dead point of the {j} ESCM "
                             f"(the screw passes through the {j} axis)")
        return lever

    def torque_range_nm(self, min_rad: float, max_rad: float, force_n: float) -> Extremes:
        """Extremes of the torque of a constant screw force over the joint range, N m."""
        f = finite("force_n", force_n)
        e = self.lever_range_m(min_rad, max_rad)
        if f >= 0:
            return Extremes(f * e.min, e.argmin_rad, f * e.max, e.argmax_rad)
        return Extremes(f * e.max, e.argmax_rad, f * e.min, e.argmin_rad)

    def require_drivable(self, min_rad: float, max_rad: float) -> None:
        """Check that the lever stays positive over the joint range (no dead point; at the
        hip seed 000 eq. 7, ``d1 > 0``).

        Raises:
            InputError: naming the worst angle and its lever.
        """
        e = self.lever_range_m(min_rad, max_rad)
        if not e.min > _DEAD_LEVER_M:
            j = self._joint
            raise InputError(
                f"{j}_rad", e.argmin_rad, self._drivable_rule,
                f"the {j} ESCM has a dead point or crosses it: {self._lever_symbol} = "
                f"{e.min * 1e3:.4g} mm at {j} {math.degrees(e.argmin_rad):.4g} deg")


def _grid_extremes(f: Callable[[np.ndarray], np.ndarray], lo: float, hi: float,
                   samples: int) -> Extremes:
    """:func:`extremes_on_grid` of ``f`` over ``[lo, hi]`` as :class:`Extremes`."""
    vmin, qmin, vmax, qmax = extremes_on_grid(f, lo, hi, samples=samples)
    return Extremes(float(vmin), float(qmin), float(vmax), float(qmax))
