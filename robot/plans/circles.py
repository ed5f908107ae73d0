"""Largest-circle trajectories (seed 001 eq. 5, Figs. 9-10) and the maximum inscribed circle.

Tangency from the geometry.  A circle of radius r inside the workspace that touches an
arc S_i (centre C_i, radius R_i) has ``|c - C_i| = R_i + s_i r``, where ``s_i = -1``
when the workspace lies inside the arc's circle (the circle touches it from inside) and
``+1`` when it lies outside.  S1 bounds the workspace from outside (s = -1) and S2 from
inside (s = +1).  For S3 (hip at its maximum h1) moving into the workspace lowers the hip;
the squared distance from the S3 centre knee(h1) to FK(h1 - e, k) grows at the rate
``-2 l1 l2 sin k > 0`` on the flexed branch, so the workspace is outside the S3 circle
(s = +1); by the same computation it is inside the S4 circle (s = -1).  Seed 001 eq. 5
writes ``(r_ij - r_i)^2`` for i in {1, 4} and ``(r_ij + r_j)^2`` for j in {2, 3}, which
agrees.

Domains O12, O13, O24, O34 are the circles tangent to both of their arcs.  S1 and S2 are
concentric, so only r = (R1 - R2) / 2 touches both; smaller O12 circles here touch S1
(the knee reaches its least-flexed limit) and sit at the polar angle of greatest
clearance; each circle says which arcs it touches.

The maximum inscribed circle of the whole workspace sits where the distance to the
boundary is locally largest: touching three boundary elements (arcs, or corners when it
wedges into one), or two elements at a vertex of their bisector (a thin band between S3
and S4, say), or S1 and S2 along their concentric continuum.
:func:`largest_inscribed_circle` solves each of these exactly and keeps the largest
candidate that lies wholly inside.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..workspace import Workspace

__all__ = [
    "Circle",
    "CirclePlan",
    "TANGENCY_SIGN",
    "DOMAINS",
    "plan_circles",
    "largest_inscribed_circle",
    "circle_inside",
]

#: s_i in |c - C_i| = R_i + s_i r for a circle inside the workspace touching S_i.
TANGENCY_SIGN = {"S1": -1, "S2": +1, "S3": +1, "S4": -1}
DOMAINS = {"O12": ("S1", "S2"), "O13": ("S1", "S3"), "O24": ("S2", "S4"), "O34": ("S3", "S4")}
_INSIDE_TOL_M = 1e-9  # a circle may touch the boundary within this


@dataclass(frozen=True)
class Circle:
    """A circle in the workspace. Metres."""

    center_m: tuple[float, float]
    radius_m: float
    touches: tuple[str, ...]
    domain: str | None = None

    def residuals_m(self, ws: Workspace) -> dict[str, float]:
        """Tangency residual | |c - C_i| - (R_i + s_i r) | for each arc it touches."""
        out = {}
        for name in self.touches:
            if name not in TANGENCY_SIGN:
                continue
            a = ws.arc(name)
            d = math.dist(self.center_m, a.center_m)
            out[name] = abs(d - (a.radius_m + TANGENCY_SIGN[name] * self.radius_m))
        return out


@dataclass(frozen=True)
class CirclePlan:
    domains: dict[str, tuple[Circle, ...]]
    largest: Circle


def circle_inside(ws: Workspace, center_m, radius_m: float, *, tol_m: float = _INSIDE_TOL_M) -> bool:
    """Whether the whole circle lies in the workspace (exact: centre inside and every
    boundary arc at least ``radius`` away)."""
    c = np.asarray(center_m, dtype=float).reshape(1, 2)
    return bool(ws.contains(c)[0] and ws.boundary_distance(c)[0] >= radius_m - tol_m)


def _inside_batch(ws: Workspace, centers_m: np.ndarray, radii_m: np.ndarray,
                  tol_m: float = _INSIDE_TOL_M) -> np.ndarray:
    """:func:`circle_inside` for many circles at once, ``(N,)`` bool."""
    c = np.asarray(centers_m, dtype=float).reshape(-1, 2)
    if c.shape[0] == 0:
        return np.zeros(0, dtype=bool)
    return ws.contains(c) & (ws.boundary_distance(c) >= np.asarray(radii_m) - tol_m)


def _elements(ws: Workspace) -> list[tuple[str, np.ndarray, float, int]]:
    """Boundary elements as (name, centre, radius, sign): the four arcs' circles and the
    four corners as circles of radius 0 (a circle touching a corner: |c - P| = r)."""
    el = [(a.name, np.asarray(a.center_m), a.radius_m, TANGENCY_SIGN[a.name]) for a in ws.arcs]
    for name in ("S2_S3", "S1_S3", "S1_S4", "S2_S4"):
        el.append((name, np.asarray(ws.corners_m[name], dtype=float), 0.0, +1))
    return el


def _apollonius(e1, e2, e3) -> list[tuple[np.ndarray, float]]:
    """Circles (c, r > 0) with |c - C_i| = R_i + s_i r for the three elements.

    Subtracting the first equation (squared) from the others leaves two linear
    equations in (cx, cy, r); their solution line, put into the first, is a quadratic.
    """
    (_, C1, R1, s1), (_, C2, R2, s2), (_, C3, R3, s3) = e1, e2, e3
    rows, rhs = [], []
    for C, R, s in ((C2, R2, s2), (C3, R3, s3)):
        rows.append([2 * (C1[0] - C[0]), 2 * (C1[1] - C[1]), -2 * (R * s - R1 * s1)])
        rhs.append(R * R - R1 * R1 - C @ C + C1 @ C1)
    M, b = np.array(rows), np.array(rhs)
    _, sv, vt = np.linalg.svd(M)
    if sv[-1] <= 1e-12 * max(sv[0], 1.0):
        return []
    n = vt[-1]
    x0 = np.linalg.lstsq(M, b, rcond=None)[0]  # minimum-norm particular solution
    # x = x0 + t n; equation 1: |c - C1|^2 - (R1 + s1 r)^2 = 0
    p0 = x0[:2] - C1
    q0 = R1 + s1 * x0[2]
    a = n[0] ** 2 + n[1] ** 2 - (s1 * n[2]) ** 2
    bq = 2 * (p0 @ n[:2]) - 2 * q0 * s1 * n[2]
    cq = p0 @ p0 - q0 * q0
    if abs(a) < 1e-14:
        ts = [-cq / bq] if abs(bq) > 1e-14 else []
    else:
        disc = bq * bq - 4 * a * cq
        if disc < -1e-15:
            return []
        sq = math.sqrt(max(disc, 0.0))
        ts = [(-bq + sq) / (2 * a), (-bq - sq) / (2 * a)]
    out = []
    for t in ts:
        x = x0 + t * n
        if x[2] > 1e-9:
            out.append((x[:2].copy(), float(x[2])))
    return out


def _pair_vertices(e1, e2) -> list[tuple[np.ndarray, float]]:
    """Local maxima of r along the bisector of two elements.

    The centres touching both lie on a conic with foci C1, C2 (|c - C1| - s1 r = R1 and
    |c - C2| - s2 r = R2 give a sum or difference of focal distances), along which r is
    a monotone function of the distance to a focus between the vertices; so the
    extremes of r sit on the focal axis c = C1 + t u: three linear cases by the sign of
    t and t - D.
    """
    (_, C1, R1, s1), (_, C2, R2, s2) = e1, e2
    v = C2 - C1
    D = math.hypot(*v)
    if D < 1e-12:
        return []
    u = v / D
    out = []
    for a in (-1.0, 1.0):          # |t| = a t
        for b in (-1.0, 1.0):      # |t - D| = b (t - D)
            # a t - s1 r = R1 ; b t - s2 r = R2 + b D
            M = np.array([[a, -s1], [b, -s2]])
            if abs(np.linalg.det(M)) < 1e-14:
                continue
            t, r = np.linalg.solve(M, np.array([R1, R2 + b * D]))
            if r > 1e-9 and a * t >= -1e-12 and b * (t - D) >= -1e-12:
                out.append((C1 + t * u, float(r)))
    return out


def _annulus_best_angle(ws: Workspace, radius_from_hip: float) -> tuple[float, float]:
    """Polar angle on the circle |c| = radius_from_hip with the greatest clearance from
    S3 and S4 (the centre inside); returns (angle, clearance)."""
    s1, s2, s3, s4 = ws.arcs
    lo = min(s1.start_rad, s2.start_rad)
    hi = max(s1.end_rad, s2.end_rad)

    def clearance(phi: np.ndarray) -> np.ndarray:
        c = radius_from_hip * np.column_stack([np.cos(phi), np.sin(phi)])
        d = np.minimum(s3.distance(c), s4.distance(c))
        return np.where(ws.contains(c), d, -1.0)

    # a grid, then four zooms of 33 points around the best: 1e-8 rad
    grid = np.linspace(lo, hi, 181)
    for _ in range(5):
        vals = clearance(grid)
        i = int(np.argmax(vals))
        a, b = grid[max(i - 1, 0)], grid[min(i + 1, len(grid) - 1)]
        best_phi, best_val = float(grid[i]), float(vals[i])
        grid = np.linspace(a, b, 33)
    return best_phi, best_val


def _touching(ws: Workspace, c: np.ndarray, r: float, tol: float = 1e-7) -> tuple[str, ...]:
    names = []
    for a in ws.arcs:
        if abs(a.distance(c.reshape(1, 2))[0] - r) <= tol:
            names.append(a.name)
    return tuple(names)


def _domain_for(touches: tuple[str, ...]) -> str | None:
    for name, pair in DOMAINS.items():
        if set(pair) <= set(touches):
            return name
    return None


def largest_inscribed_circle(ws: Workspace, *, _annulus: tuple[float, float] | None = None
                             ) -> Circle:
    """The maximum inscribed circle of the whole workspace (exact; see module doc)."""
    best_c, best_r = None, -1.0
    els = _elements(ws)
    cands = [cr for trio in itertools.combinations(els, 3) for cr in _apollonius(*trio)]
    cands += [cr for pair in itertools.combinations(els, 2) for cr in _pair_vertices(*pair)]
    if cands:
        cs = np.array([c for c, _ in cands])
        rs = np.array([r for _, r in cands])
        ok = _inside_batch(ws, cs, rs)
        if ok.any():
            i = int(np.argmax(np.where(ok, rs, -1.0)))
            best_c, best_r = cs[i], float(rs[i])
    # the annular continuum: touching S1 and S2 at once
    s1, s2 = ws.arcs[0], ws.arcs[1]
    r12 = 0.5 * (s1.radius_m - s2.radius_m)
    phi, clear = _annulus or _annulus_best_angle(ws, s2.radius_m + r12)
    if clear >= r12 - 1e-12 and r12 > best_r:
        c = (s2.radius_m + r12) * np.array([math.cos(phi), math.sin(phi)])
        if circle_inside(ws, c, r12):
            best_c, best_r = c, r12
    if best_c is None:  # pragma: no cover - every valid leg has an interior
        raise InputError("leg", None, "a leg with a workspace of positive area",
                         "the workspace has no inscribed circle")
    touches = _touching(ws, best_c, best_r)
    return Circle((float(best_c[0]), float(best_c[1])), best_r, touches, _domain_for(touches))


def _two_arc_centres(ws: Workspace, n1: str, n2: str, r: float) -> list[np.ndarray]:
    a1, a2 = ws.arc(n1), ws.arc(n2)
    c1, c2 = np.asarray(a1.center_m), np.asarray(a2.center_m)
    d1 = a1.radius_m + TANGENCY_SIGN[n1] * r
    d2 = a2.radius_m + TANGENCY_SIGN[n2] * r
    if d1 <= 0 or d2 <= 0:
        return []
    v = c2 - c1
    D = math.hypot(*v)
    if D < 1e-12 or D > d1 + d2 or D < abs(d1 - d2):
        return []
    along = (d1 * d1 - d2 * d2 + D * D) / (2 * D)
    h = math.sqrt(max(d1 * d1 - along * along, 0.0))
    u = v / D
    perp = np.array([-u[1], u[0]])
    base = c1 + along * u
    return [base + h * perp, base - h * perp]


def plan_circles(ws: Workspace, *, min_radius_m: float = 0.05, radius_step_m: float = 0.005,
                 max_circles: int = 2000) -> CirclePlan:
    """The circles of each domain from ``min_radius_m`` in ``radius_step_m`` steps, every
    one wholly inside, and the largest inscribed circle.

    Raises:
        InputError: non-positive or non-finite radius or step, or a step so small that a
            domain would hold more than ``max_circles`` circles.
    """
    for field, v in (("min_radius_m", min_radius_m), ("radius_step_m", radius_step_m)):
        if not (math.isfinite(v) and v > 0):
            raise InputError.written(lambda u, field=field, v=v: InputError(
                u.name(field), v * u.factor("m"), f"> 0 {u.unit('m')}",
                f"{u.name(field)} must be a positive number"))
    s1, s2 = ws.arcs[0], ws.arcs[1]
    r_cap = 0.5 * (s1.radius_m - s2.radius_m)  # no inscribed circle is wider than the annulus
    n = int(math.floor((r_cap - min_radius_m) / radius_step_m + 1e-9)) + 1
    if n > max_circles:
        raise InputError.written(lambda u: InputError(
            u.name("radius_step_m"), radius_step_m * u.factor("m"),
            f">= {(r_cap - min_radius_m) / max_circles * u.factor('m'):.3g} {u.unit('m')} "
            "for this leg",
            f"{u.name('radius_step_m')} is so small that a domain would hold {n} circles"))
    radii = [min_radius_m + i * radius_step_m for i in range(max(n, 0))]
    domains: dict[str, list[Circle]] = {k: [] for k in DOMAINS}
    cand: list[tuple[str, float, np.ndarray]] = []
    for r in radii:
        for name, (n1, n2) in DOMAINS.items():
            if name != "O12":
                cand += [(name, r, c) for c in _two_arc_centres(ws, n1, n2, r)]
    # O12: tangent to S1 (both arcs only at r_cap), on the ray of greatest clearance
    phi, clear = _annulus_best_angle(ws, s2.radius_m + r_cap)
    u = np.array([math.cos(phi), math.sin(phi)])
    cand += [("O12", r, (s1.radius_m - r) * u) for r in radii]
    if cand:
        ok = _inside_batch(ws, np.array([c for _, _, c in cand]), np.array([r for _, r, _ in cand]))
        for (name, r, c), good in zip(cand, ok, strict=True):
            if not good:
                continue
            if name == "O12":
                touches = ("S1", "S2") if abs(r - r_cap) < 1e-9 else ("S1",)
            else:
                touches = DOMAINS[name]
            prev = domains[name][-1] if domains[name] else None
            if prev is not None and prev.radius_m == r:
                continue  # both intersections inside: keep the first
            domains[name].append(Circle((float(c[0]), float(c[1])), r, touches, name))
    # the O12 circle touching both arcs, when the step does not land on it
    if clear >= r_cap - 1e-12 and not any(abs(c.radius_m - r_cap) < 1e-9 for c in domains["O12"]):
        c = (s2.radius_m + r_cap) * np.array([math.cos(phi), math.sin(phi)])
        if circle_inside(ws, c, r_cap) and r_cap >= min_radius_m:
            domains["O12"].append(Circle((float(c[0]), float(c[1])), r_cap, ("S1", "S2"), "O12"))
    return CirclePlan({k: tuple(v) for k, v in domains.items()},
                      largest_inscribed_circle(ws, _annulus=(phi, clear)))
