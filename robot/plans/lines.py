"""Largest-line trajectories (seed 001 eq. 6-7, Figs. 11-12).

Lines start at the corner K = S2 and S3 = FK(hip max, knee min) (eq. 7; the printed
``theta_K = theta12 - arccos(...)`` is the polar angle of K, which equals
``h1 + delta(k0)`` from the geometry) and run at the absolute angle ``theta_KM`` from +x
(eq. 6: ``y_M = tan(theta_KM) (x_M - x_K) + y_K``) to the first point M where they meet
the boundary.  M is the exact intersection of the ray with the arcs' circles, taken only
where it falls on an arc's span; a ray that leaves K outward (the corner points away
from it) has no line.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError, Units
from ..workspace import Workspace
from .circles import TANGENCY_SIGN

__all__ = ["Line", "RejectedAngle", "LinePlan", "plan_lines", "ray_exit_m"]

_SPAN_TOL = 1e-9  # rad


def _shown(u: Units, rad: float) -> float:
    """An angle for a message in ``u``'s units (as the user typed it: 12 significant
    digits when it is scaled, no round-trip noise)."""
    return u.shown(float(rad), "rad")


@dataclass(frozen=True)
class Line:
    angle_rad: float
    start_m: tuple[float, float]
    end_m: tuple[float, float]
    length_m: float
    exits_through: str


@dataclass(frozen=True)
class RejectedAngle:
    """An angle with no line: ``code`` ``"leaves_at_k"`` (the ray points across S2 or S3
    and leaves the workspace at K; ``length_m`` 0) or ``"too_short"`` (shorter than the
    minimum, ``length_m`` long)."""

    angle_rad: float
    length_m: float
    code: str


@dataclass(frozen=True)
class LinePlan:
    start_m: tuple[float, float]
    lines: tuple[Line, ...]
    longest: Line | None
    rejected: tuple[RejectedAngle, ...] = ()


def ray_exit_m(ws: Workspace, start_m, angles_rad) -> tuple[np.ndarray, np.ndarray]:
    """Distance along each ray from ``start_m`` (on or inside the boundary) to where it
    leaves the workspace, and the index of the arc it leaves through.

    Args:
        start_m: shape ``(2,)``.
        angles_rad: shape ``(M,)``, absolute directions from +x.

    Returns:
        ``(t_m (M,), arc_index (M,))``; ``t = 0`` and index ``-1`` where the ray does not
        enter the workspace at all.

    A start on an arc's circle (the corner K lies on S2 and S3) meets that circle at
    ``t = 0`` and ``t = -2 b`` (``b = d . (P - C)``): the root at the start is never an
    exit, and the far root is one only when the workspace lies inside the circle (S1, S4;
    where it lies outside, S2 and S3, the ray comes back to the workspace there).  A ray
    that leaves K across such an arc by less than :meth:`Workspace.contains`'s round-off
    margin (a direction a hair past the tangent: its deepest point is still "inside")
    counts as entering, so the planner and the validator agree on every line.
    """
    P = np.asarray(start_m, dtype=float)
    th = np.asarray(angles_rad, dtype=float)
    d = np.column_stack([np.cos(th), np.sin(th)])
    best = np.full(th.shape, np.inf)
    which = np.full(th.shape, -1)
    enters = np.full(th.shape, bool(ws.contains(P.reshape(1, 2))[0]))
    for idx, arc in enumerate(ws.arcs):
        C = np.asarray(arc.center_m)
        w = P - C
        b = d @ w
        c = w @ w - arc.radius_m**2
        mid = 0.5 * (arc.start_rad + arc.end_rad)
        half = 0.5 * (arc.end_rad - arc.start_rad)

        def on_span(q: np.ndarray, mid=mid, half=half) -> np.ndarray:
            ang = np.arctan2(q[..., 1], q[..., 0])
            return np.abs(np.remainder(ang - mid + np.pi, 2 * np.pi) - np.pi) <= half + _SPAN_TOL

        sign = TANGENCY_SIGN[arc.name]
        on_circle = abs(math.hypot(*w) - arc.radius_m) <= 1e-10 * max(arc.radius_m, 1.0)
        if on_circle:
            roots = [-2.0 * b] if sign < 0 else []
            if on_span(w):
                # the start is on this arc: the ray must head to the workspace's side
                heads_in = sign * b >= -1e-12
                if sign > 0:  # a hair past the tangent: inside within contains()'s margin?
                    dip = P + np.maximum(-b, 0.0)[:, None] * d
                    heads_in |= (b < 0) & ws.contains(dip)
                enters &= heads_in
        else:
            disc = b * b - c
            ok = disc >= 0
            sq = np.sqrt(np.where(ok, disc, 0.0))
            roots = [np.where(ok, -b - sq, -1.0), np.where(ok, -b + sq, -1.0)]
        for t in roots:
            q = w + t[:, None] * d
            hit = on_span(q) & (t > 1e-9) & (t < best)
            best = np.where(hit, t, best)
            which = np.where(hit, idx, which)
    best = np.where(enters & np.isfinite(best), best, 0.0)
    which = np.where(enters, which, -1)
    return best, which


def plan_lines(ws: Workspace, *, angle_min_rad: float = math.radians(-60),
               angle_max_rad: float = math.radians(60), angle_step_rad: float = math.radians(5),
               min_length_m: float = 0.05, max_lines: int = 10_000) -> LinePlan:
    """Lines from K at angles ``angle_min..angle_max`` in ``angle_step`` steps, each kept
    when at least ``min_length_m`` long, and the longest of them.

    Raises:
        InputError: min above max, a non-positive step, or more than ``max_lines`` angles.
    """
    if not angle_min_rad <= angle_max_rad:
        raise InputError.written(lambda u: InputError(
            u.name("angle_min_rad"), _shown(u, angle_min_rad),
            f"<= {u.name('angle_max_rad')} = {angle_max_rad * u.factor('rad'):g}",
            f"{u.name('angle_min_rad')} must not exceed {u.name('angle_max_rad')}"))
    if not angle_step_rad > 0:
        raise InputError.written(lambda u: InputError(
            u.name("angle_step_rad"), _shown(u, angle_step_rad), f"> 0 {u.unit('rad')}"))
    if min_length_m < 0:
        raise InputError.written(lambda u: InputError(
            u.name("min_length_m"), min_length_m * u.factor("m"), f">= 0 {u.unit('m')}"))
    n = int(math.floor((angle_max_rad - angle_min_rad) / angle_step_rad + 1e-9)) + 1
    if n > max_lines:
        raise InputError.written(lambda u: InputError(
            u.name("angle_step_rad"), _shown(u, angle_step_rad),
            f">= {(angle_max_rad - angle_min_rad) * u.factor('rad') / max_lines:.3g} "
            f"{u.unit('rad')}", f"the angles would make {n} lines (at most {max_lines})"))
    angles = angle_min_rad + angle_step_rad * np.arange(n)
    K = np.asarray(ws.corners_m["K"], dtype=float)
    t, which = ray_exit_m(ws, K, angles)
    lines, rejected = [], []
    for a, ti, wi in zip(angles, t, which, strict=True):
        if wi < 0 or ti <= 0:
            rejected.append(RejectedAngle(float(a), 0.0, "leaves_at_k"))
        elif ti < min_length_m:
            rejected.append(RejectedAngle(float(a), float(ti), "too_short"))
        else:
            end = K + ti * np.array([math.cos(a), math.sin(a)])
            lines.append(Line(float(a), (float(K[0]), float(K[1])), (float(end[0]), float(end[1])),
                              float(ti), ws.arcs[int(wi)].name))
    longest = max(lines, key=lambda ln: ln.length_m) if lines else None
    return LinePlan((float(K[0]), float(K[1])), tuple(lines), longest, tuple(rejected))


def _segment_inside(ws: Workspace, a: np.ndarray, b: np.ndarray, n: int = 64) -> np.ndarray:
    """For segments ``a[i] -> b[i]`` (``(M, 2)``), whether ``n`` evenly spaced points of
    each (ends excluded by a hair) are inside, ``(M,)``."""
    s = np.linspace(1e-6, 1 - 1e-6, n)
    pts = a[:, None, :] + s[None, :, None] * (b - a)[:, None, :]
    return ws.contains(pts.reshape(-1, 2)).reshape(len(a), n).all(axis=1)


def _start_pairs(ws: Workspace, o: np.ndarray, candidates: int) -> list[tuple[int, int]]:
    """Up to ``candidates`` pairs of outline indices ``(i, j)``, longest first, whose
    segments stay inside, each more than 6 points (summed over both ends) from those
    already kept."""
    n = len(o)
    i, j = np.triu_indices(n, k=2)
    length = np.hypot(*(o[j] - o[i]).T)
    order = np.argsort(-length)
    starts: list[tuple[int, int]] = []
    for first in range(0, len(order), 8192):
        idx = order[first:first + 8192]
        ok = _segment_inside(ws, o[i[idx]], o[j[idx]])
        for k in idx[ok]:
            pair = (int(i[k]), int(j[k]))
            if all(abs(pair[0] - a) + abs(pair[1] - b) > 6 for a, b in starts):
                starts.append(pair)
            if len(starts) >= candidates:
                break
        if len(starts) >= candidates:
            break
    return starts


def longest_segment(ws: Workspace, *, candidates: int = 8) -> Line:
    """The longest straight segment that fits anywhere in the workspace.

    Its ends lie on the boundary.  A search over pairs of boundary points (every 1 deg
    of arc) keeps the ``candidates`` longest pairs whose segments stay inside; from each,
    both ends slide along the boundary (pattern search on their outline parameters, the
    outline at 0.1 deg) while the segment stays inside, and the longest result wins.
    Each accepted segment is checked at 512 points; the ends are then pulled 1 um
    inward so the segment lies strictly inside.  The answer is within the outline's
    resolution of the true longest segment.
    """
    o = ws.outline(points_per_rad=180.0 / math.pi)
    starts = _start_pairs(ws, o, candidates)
    if not starts:  # pragma: no cover - a workspace always holds a chord
        raise InputError("leg", None, "a workspace of positive area", "no segment fits")
    fine = ws.outline(points_per_rad=1800.0 / math.pi)
    m = len(fine)

    def at(u: float) -> np.ndarray:
        u = u % m
        k = int(u)
        f = u - k
        return fine[k] * (1 - f) + fine[(k + 1) % m] * f

    def ok_len(pa: np.ndarray, pb: np.ndarray) -> float:
        d = pb - pa
        L = float(np.hypot(*d))
        if L <= 0:
            return -1.0
        e = d / L * 1e-6
        inside = _segment_inside(ws, (pa + e)[None], (pb - e)[None], 512)[0]
        return L if inside else -1.0

    best = (-1.0, None, None)
    for sa, sb in starts:
        ua = float(np.argmin(np.hypot(*(fine - o[sa]).T)))
        ub = float(np.argmin(np.hypot(*(fine - o[sb]).T)))
        cur = ok_len(at(ua), at(ub))
        for step in (40.0, 10.0, 2.0, 0.5, 0.1):
            improved = True
            while improved:
                improved = False
                for da, db in ((step, 0), (-step, 0), (0, step), (0, -step), (step, step),
                               (-step, -step), (step, -step), (-step, step)):
                    val = ok_len(at(ua + da), at(ub + db))
                    if val > cur + 1e-12:
                        ua, ub, cur, improved = ua + da, ub + db, val, True
        if cur > best[0]:
            best = (cur, at(ua), at(ub))
    _, pa, pb = best
    d = pb - pa
    e = d / np.hypot(*d) * 1e-6
    pa, pb = pa + e, pb - e
    d = pb - pa
    return Line(float(math.atan2(d[1], d[0])), (float(pa[0]), float(pa[1])),
                (float(pb[0]), float(pb[1])), float(np.hypot(*d)), "boundary")
