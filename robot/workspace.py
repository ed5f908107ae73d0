"""The patient's variable workspace: where the ankle centre can go (seed 001, eq. 1-3).

Derivation (the geometry wins over the printed eq. 3).  With ``r(k)`` the hip-ankle
distance and ``delta(k)`` the angle of the ankle seen from the hip relative to the
thigh::

    r(k)^2   = l1^2 + l2^2 + 2 l1 l2 cos k
    delta(k) = atan2(l2 sin k, l1 + l2 cos k)          (< 0 for a flexed knee)

the point FK(h, k) has polar coordinates ``(r(k), h + delta(k))``.  On the flexed
branch (-pi < k <= 0) ``r`` is increasing in ``k``, so the map from the joint rectangle
``[h0, h1] x [k0, k1]`` is one-to-one and the workspace is bounded by four arcs:

* S1 (knee at its maximum k1): centre O, radius r(k1), polar angles h + delta(k1), h in [h0, h1]
* S2 (knee at its minimum k0): centre O, radius r(k0), polar angles h + delta(k0)
* S3 (hip at its maximum h1):  centre knee(h1) = l1 (cos h1, sin h1), radius l2,
  angles h1 + k for k in [k0, k1]
* S4 (hip at its minimum h0):  centre knee(h0), radius l2, angles h0 + k

Seed 001 eq. 3 prints ``r1 = sqrt(l1^2 + l2^2 - 2 l1 l2 cos(180 + theta22))`` (the
same as above since cos(180 + k) = -cos k), but ``alpha3 = theta12 - theta21`` and
``beta3 = theta12 - theta22`` have the wrong sign on the knee angle (the shank's angle is
h + k, not h - k), and ``alpha4`` uses ``r1`` where it means ``r2``.  Here the spans
come from the geometry: S3 runs over ``h1 + [k0, k1]``.

Area: the Jacobian determinant of FK is ``l1 l2 sin k``, so the exact area is
``l1 l2 (h1 - h0) (cos k1 - cos k0)`` (the integral of |sin k| over the rectangle).

All arrays are metres and radians; arcs run counter-clockwise from ``start`` to ``end``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .errors import InputError
from .leg import Leg, forward_kinematics, inverse_kinematics

__all__ = ["Arc", "Workspace", "ARC_NAMES"]

ARC_NAMES = ("S1", "S2", "S3", "S4")
_ANGLE_TOL = 1e-7  # rad (6e-6 deg): round-off margin at a joint limit; sqrt(eps) near full extension
_CHUNK = 1 << 15  # points per chunk in contains()


@dataclass(frozen=True)
class Arc:
    """A circular arc, counter-clockwise from ``start_rad`` to ``end_rad`` about ``center``."""

    name: str
    center_m: tuple[float, float]
    radius_m: float
    start_rad: float
    end_rad: float
    about: str  # "hip" or "knee"

    def points(self, n: int) -> np.ndarray:
        """``n`` points from start to end, shape ``(n, 2)``."""
        a = np.linspace(self.start_rad, self.end_rad, n)
        return np.column_stack([self.center_m[0] + self.radius_m * np.cos(a),
                                self.center_m[1] + self.radius_m * np.sin(a)])

    @cached_property
    def _ends(self) -> np.ndarray:
        return self.points(2)

    def distance(self, points_m: np.ndarray) -> np.ndarray:
        """Unsigned distance from each point ``(N, 2)`` to the arc, shape ``(N,)``."""
        p = np.asarray(points_m, dtype=float)
        dx = p[..., 0] - self.center_m[0]
        dy = p[..., 1] - self.center_m[1]
        rho = np.hypot(dx, dy)
        ang = np.arctan2(dy, dx)
        mid = 0.5 * (self.start_rad + self.end_rad)
        half = 0.5 * (self.end_rad - self.start_rad)
        rel = np.remainder(ang - mid + np.pi, 2 * np.pi) - np.pi
        on_span = np.abs(rel) <= half
        d_circle = np.abs(rho - self.radius_m)
        ends = self._ends
        d_end = np.minimum(np.hypot(p[..., 0] - ends[0, 0], p[..., 1] - ends[0, 1]),
                           np.hypot(p[..., 0] - ends[1, 0], p[..., 1] - ends[1, 1]))
        return np.where(on_span, d_circle, d_end)


@dataclass(frozen=True)
class Workspace:
    """The workspace of one leg (effective hip range: posture applied)."""

    leg: Leg

    # -- limits -----------------------------------------------------------------------
    @property
    def hip_range_rad(self) -> tuple[float, float]:
        return self.leg.hip_range_rad

    @property
    def knee_range_rad(self) -> tuple[float, float]:
        return self.leg.knee_range_rad

    def _r_delta(self, k: float) -> tuple[float, float]:
        l1, l2 = self.leg.thigh_m, self.leg.crus_m
        r = math.sqrt(max(l1 * l1 + l2 * l2 + 2 * l1 * l2 * math.cos(k), 0.0))
        return r, math.atan2(l2 * math.sin(k), l1 + l2 * math.cos(k))

    # -- boundary ---------------------------------------------------------------------
    @cached_property
    def arcs(self) -> tuple[Arc, Arc, Arc, Arc]:
        """S1..S4 in seed 001's order."""
        h0, h1 = self.hip_range_rad
        k0, k1 = self.knee_range_rad
        l1, l2 = self.leg.thigh_m, self.leg.crus_m
        r1, d1 = self._r_delta(k1)
        r2, d2 = self._r_delta(k0)
        c3 = (l1 * math.cos(h1), l1 * math.sin(h1))
        c4 = (l1 * math.cos(h0), l1 * math.sin(h0))
        return (
            Arc("S1", (0.0, 0.0), r1, h0 + d1, h1 + d1, "hip"),
            Arc("S2", (0.0, 0.0), r2, h0 + d2, h1 + d2, "hip"),
            Arc("S3", c3, l2, h1 + k0, h1 + k1, "knee"),
            Arc("S4", c4, l2, h0 + k0, h0 + k1, "knee"),
        )

    def arc(self, name: str) -> Arc:
        try:
            return self.arcs[ARC_NAMES.index(name)]
        except ValueError:
            raise InputError("arc", name, "one of S1, S2, S3, S4") from None

    @cached_property
    def corners_m(self) -> dict[str, np.ndarray]:
        """The four corners. ``K`` = S2 and S3 = FK(hip max, knee min), the start of the
        largest lines (seed 001 eq. 7); the others are named by their two arcs."""
        h0, h1 = self.hip_range_rad
        k0, k1 = self.knee_range_rad
        fk = lambda h, k: forward_kinematics(self.leg, h, k)  # noqa: E731
        K = fk(h1, k0)
        return {"K": K, "S2_S3": K, "S1_S3": fk(h1, k1), "S1_S4": fk(h0, k1), "S2_S4": fk(h0, k0)}

    def outline(self, *, points_per_rad: float = 180.0 / math.pi, min_per_arc: int = 8) -> np.ndarray:
        """The closed boundary, counter-clockwise, first point not repeated, ``(N, 2)``.

        The order is S4 (knee k0 -> k1 at hip h0), S1 (h0 -> h1), S3 reversed (k1 -> k0 at
        h1), S2 reversed (h1 -> h0): the FK Jacobian determinant is negative on the flexed
        branch, so the joint rectangle traversed clockwise maps counter-clockwise.
        Default density: one point per degree of arc angle.
        """
        h0, h1 = self.hip_range_rad
        k0, k1 = self.knee_range_rad

        def n_for(span: float) -> int:
            return max(min_per_arc, int(math.ceil(abs(span) * points_per_rad)) + 1)

        nk, nh = n_for(k1 - k0), n_for(h1 - h0)
        ks, hs = np.linspace(k0, k1, nk), np.linspace(h0, h1, nh)
        fk = lambda h, k: forward_kinematics(self.leg, h, k)  # noqa: E731
        pieces = [
            fk(np.full(nk, h0), ks)[:-1],          # S4
            fk(hs, np.full(nh, k1))[:-1],          # S1
            fk(np.full(nk, h1), ks[::-1])[:-1],    # S3
            fk(hs[::-1], np.full(nh, k0))[:-1],    # S2
        ]
        out = np.concatenate(pieces)
        out.flags.writeable = False
        return out

    @property
    def area_m2(self) -> float:
        """Exact area from the joint-space integral of |det J| = l1 l2 |sin k|."""
        h0, h1 = self.hip_range_rad
        k0, k1 = self.knee_range_rad
        return self.leg.thigh_m * self.leg.crus_m * (h1 - h0) * (math.cos(k1) - math.cos(k0))

    # -- membership -------------------------------------------------------------------
    def contains(self, points_m) -> np.ndarray:
        """Whether each point ``(N, 2)`` is reachable within the joint limits, ``(N,)`` bool.

        No inverse trigonometry and no division: the distance bounds decide the knee.
        The knee direction is the ankle direction ``p`` rotated counter-clockwise by
        ``gamma``, the thigh-ankle angle of the hip-knee-ankle triangle, with
        ``r cos gamma = (r^2 + l1^2 - l2^2) / (2 l1) = A`` and ``r sin gamma =
        sqrt(r^2 - A^2) = B``; so ``r^2 u = (A x - B y, B x + A y)`` and the hip range
        (narrower than a half turn) is two signs of cross products against its end
        vectors.  Worked in cache-sized chunks.
        """
        p = np.asarray(points_m, dtype=float)
        if p.ndim != 2 or p.shape[-1] != 2:
            raise InputError("points", p.shape, "an array of shape (N, 2)")
        out = np.empty(p.shape[0], dtype=bool)
        for i in range(0, p.shape[0], _CHUNK):
            out[i:i + _CHUNK] = self._contains_chunk(p[i:i + _CHUNK, 0], p[i:i + _CHUNK, 1])
        return out

    def _contains_chunk(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        l1, l2 = self.leg.thigh_m, self.leg.crus_m
        h0, h1 = self.hip_range_rad
        k0, k1 = self.knee_range_rad
        rin2 = (l1 * l1 + l2 * l2 + 2 * l1 * l2 * math.cos(k0)) * (1 - 1e-12)
        rout2 = (l1 * l1 + l2 * l2 + 2 * l1 * l2 * math.cos(k1)) * (1 + 1e-12)
        r2 = x * x
        r2 += y * y
        ok = r2 >= rin2
        ok &= r2 <= rout2
        a = r2 + (l1 * l1 - l2 * l2)
        a *= 0.5 / l1
        b = r2 - a * a
        np.maximum(b, 0.0, out=b)
        np.sqrt(b, out=b)
        c0, s0 = math.cos(h0), math.sin(h0)
        c1, s1 = math.cos(h1), math.sin(h1)
        tol = -_ANGLE_TOL * r2
        # cross(e0, r^2 u) = B (c0 x + s0 y) + A (c0 y - s0 x) >= 0
        ok &= b * (c0 * x + s0 * y) + a * (c0 * y - s0 * x) >= tol
        # cross(r^2 u, e1) = A (s1 x - c1 y) - B (c1 x + s1 y) >= 0
        ok &= a * (s1 * x - c1 * y) - b * (c1 * x + s1 * y) >= tol
        return ok

    def joint_angles(self, points_m) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(inside, hip_rad, knee_rad)`` for points ``(N, 2)``; angles NaN where the
        point is beyond the leg's reach (they are given, and ``inside`` is False, where
        the point is reachable but past a joint limit)."""
        hip, knee, reach = inverse_kinematics(self.leg, points_m)
        h0, h1 = self.hip_range_rad
        k0, k1 = self.knee_range_rad
        tol = _ANGLE_TOL
        with np.errstate(invalid="ignore"):
            inside = reach & (hip >= h0 - tol) & (hip <= h1 + tol) & (knee >= k0 - tol) \
                & (knee <= k1 + tol)
        return inside, hip, knee

    def boundary_distance(self, points_m) -> np.ndarray:
        """Unsigned distance from each point ``(N, 2)`` to the boundary, ``(N,)`` metres."""
        p = np.asarray(points_m, dtype=float)
        return np.min(np.stack([a.distance(p) for a in self.arcs]), axis=0)

    def signed_distance(self, points_m) -> np.ndarray:
        """Distance to the boundary, positive inside and negative outside, ``(N,)``."""
        p = np.asarray(points_m, dtype=float)
        d = self.boundary_distance(p)
        return np.where(self.contains(p), d, -d)
