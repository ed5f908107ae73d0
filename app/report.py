"""A session's report for the record: an HTML page with a print stylesheet, rendered to
PDF by WeasyPrint (``GET /api/sessions/{id}/report.pdf``; ``report.html`` is the same page).

It holds the patient's code (never a name), the device, the leg (side, lengths, the
ranges of motion in force: the profile the session ran with), the plan's limits, the
exercise drawn in the patient's workspace, the checklist verdict (the plan's stored
validation; a run was validated again before it started), how the session ended, for a
run the planned-vs-measured hip and knee curves and their errors with the tracking
summary, the patient's notes, and the therapist (the audit record that started it).
The curves are drawn from the stored trace, reduced to at most :data:`CURVE_POINTS`
per series by keeping each bucket's minimum and maximum (so no peak is lost); the
numbers in the tables are the session's own (``GET /api/sessions/{id}``).
"""

from __future__ import annotations

import html
import math
from typing import Any

import numpy as np

__all__ = ["session_report_html", "html_to_pdf", "CURVE_POINTS"]

CURVE_POINTS = 800


def _e(x: Any) -> str:
    return html.escape("" if x is None else str(x))


def _num(x: Any, nd: int = 3) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "–"
    return f"{x:.{nd}f}"


def _short(v: Any) -> Any:
    if isinstance(v, float):
        return round(v, 1)
    if isinstance(v, list | tuple):
        return [_short(x) for x in v]
    return v


def _reduce(t: np.ndarray, y: np.ndarray, n: int = CURVE_POINTS) -> tuple[np.ndarray, np.ndarray]:
    """At most ~n points: each bucket's first minimum and maximum, in time order."""
    if len(t) <= n:
        return t, y
    edges = np.linspace(0, len(t), n // 2 + 1).astype(int)
    idx = []
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        if b <= a:
            continue
        seg = y[a:b]
        i, j = a + int(np.nanargmin(seg)), a + int(np.nanargmax(seg))
        idx.extend(sorted({i, j}))
    idx = np.asarray(idx)
    return t[idx], y[idx]


def _svg_plot(
    series: list[tuple[str, np.ndarray, np.ndarray, str, str]],
    *,
    title: str,
    ylabel: str,
    width: int = 680,
    height: int = 210,
) -> str:
    """A line plot: ``series`` of (name, t, y, colour, dash)."""
    left, right, top, bottom = 66, 12, 22, 30
    pts = [(t, y) for _, t, y, _, _ in series if len(t)]
    if not pts:
        return f"<p>{_e(title)}: no samples</p>"
    t0 = min(float(np.nanmin(t)) for t, _ in pts)
    t1 = max(float(np.nanmax(t)) for t, _ in pts)
    y0 = min(float(np.nanmin(y)) for _, y in pts)
    y1 = max(float(np.nanmax(y)) for _, y in pts)
    if y1 - y0 < 1e-9:
        y0, y1 = y0 - 1, y1 + 1
    pad = 0.05 * (y1 - y0)
    y0, y1 = y0 - pad, y1 + pad
    t1 = t1 if t1 > t0 else t0 + 1
    w, h = width - left - right, height - top - bottom

    def sx(t):
        return left + (t - t0) / (t1 - t0) * w

    def sy(y):
        return top + (y1 - y) / (y1 - y0) * h

    out = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" '
        f'viewBox="0 0 {width} {height}" class="plot">',
        f'<text x="{left}" y="14" font-size="10" font-weight="bold">{_e(title)}</text>',
        f'<rect x="{left}" y="{top}" width="{w}" height="{h}" fill="none" stroke="#999"/>',
    ]
    for k in range(5):
        yv = y0 + (y1 - y0) * k / 4
        out.append(
            f'<line x1="{left}" x2="{left + w}" y1="{sy(yv):.1f}" y2="{sy(yv):.1f}" stroke="#e4e4e4"/>'
        )
        out.append(
            f'<text x="{left - 4}" y="{sy(yv) + 3:.1f}" text-anchor="end" font-size="8" fill="#333">'
            f"{yv:.2f}</text>"
        )
    for k in range(6):
        tv = t0 + (t1 - t0) * k / 5
        out.append(
            f'<text x="{sx(tv):.1f}" y="{top + h + 13}" text-anchor="middle" font-size="8" fill="#333">'
            f"{tv:.1f}</text>"
        )
    out.append(
        f'<text x="{left + w / 2}" y="{height - 2}" text-anchor="middle" font-size="8" '
        'fill="#333">t (s)</text>'
    )
    out.append(
        f'<text x="9" y="{top + h / 2}" transform="rotate(-90 9 {top + h / 2})" '
        f'text-anchor="middle" font-size="8" fill="#333">{_e(ylabel)}</text>'
    )
    for i, (name, t, y, colour, dash) in enumerate(series):
        t, y = _reduce(np.asarray(t, float), np.asarray(y, float))
        d = " ".join(f"{sx(a):.1f},{sy(b):.1f}" for a, b in zip(t, y, strict=True) if math.isfinite(b))
        out.append(
            f'<polyline points="{d}" fill="none" stroke="{colour}" stroke-width="1.2" '
            f'stroke-dasharray="{dash}"/>'
        )
        lx = left + w - 150
        out.append(
            f'<line x1="{lx}" x2="{lx + 18}" y1="{top + 10 + 12 * i}" y2="{top + 10 + 12 * i}" '
            f'stroke="{colour}" stroke-dasharray="{dash}"/>'
        )
        out.append(f'<text x="{lx + 22}" y="{top + 13 + 12 * i}" font-size="8" fill="#333">{_e(name)}</text>')
    out.append("</svg>")
    return "".join(out)


def _svg_workspace(outline_mm: np.ndarray, paths: list[tuple[str, np.ndarray, str]], size: int = 330) -> str:
    """The workspace outline with the exercise's path(s), equal scales (mm)."""
    allp = np.vstack([outline_mm] + [p for _, p, _ in paths if len(p)])
    x0, y0 = allp.min(axis=0)
    x1, y1 = allp.max(axis=0)
    span = max(x1 - x0, y1 - y0) * 1.08
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    m = 10

    def tr(p):
        return (
            (p[:, 0] - cx) / span * (size - 2 * m) + size / 2,
            size / 2 - (p[:, 1] - cy) / span * (size - 2 * m),
        )

    def poly(p, colour, closed=False, dash=""):
        x, y = tr(p)
        d = " ".join(f"{a:.1f},{b:.1f}" for a, b in zip(x, y, strict=True))
        tag = "polygon" if closed else "polyline"
        fill = "#eef4fb" if closed else "none"
        return (
            f'<{tag} points="{d}" fill="{fill}" stroke="{colour}" stroke-width="1.3" '
            f'stroke-dasharray="{dash}"/>'
        )

    out = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{size}" height="{size}" '
        f'viewBox="0 0 {size} {size}" class="plot">',
        poly(outline_mm, "#5577aa", closed=True),
    ]
    for i, (name, p, colour) in enumerate(paths):
        if len(p) > 1:
            out.append(poly(p, colour, dash="4 2" if i else ""))
        out.append(f'<text x="8" y="{size - 10 - 12 * i}" font-size="8" fill="{colour}">{_e(name)}</text>')
    out.append(
        f'<text x="8" y="14" font-size="8" fill="#333">workspace (mm, hip at the origin; '
        f"{x1 - x0:.0f} x {y1 - y0:.0f} mm)</text>"
    )
    out.append("</svg>")
    return "".join(out)


_CSS = """
@page { size: A4; margin: 14mm 12mm;
  @bottom-right { content: "page " counter(page) " of " counter(pages); font-size: 8pt; } }
body { font-family: "DejaVu Sans", sans-serif; font-size: 9.5pt; color: #111; }
h1 { font-size: 15pt; margin: 0 0 4px; }
h2 { font-size: 11pt; margin: 12px 0 4px; border-bottom: 1px solid #bbb; }
table { border-collapse: collapse; width: 100%; }
td, th { border: 1px solid #ccc; padding: 2px 5px; text-align: left; }
th { background: #f1f1f1; }
.ok { color: #0a6b2b; font-weight: bold; }
.bad { color: #a00; font-weight: bold; }
.grid { display: flex; gap: 10px; align-items: flex-start; }
.plot { display: block; margin: 4px 0; }
.muted { color: #555; }
.notes { white-space: pre-wrap; border: 1px solid #ccc; padding: 4px; min-height: 2em; }
@media screen { body { max-width: 760px; margin: 16px auto; } }
"""


def _tracking_parts(s: dict, trace_cols: dict[str, np.ndarray] | None) -> list[str]:
    """A run's tracking section: the error table, the end point error, the fault, the curves."""
    parts: list[str] = []
    summary = s.get("summary") or {}
    tracking = s.get("tracking") or {}
    parts.append("<h2>Tracking (measured − planned)</h2>")
    if tracking:
        parts.append(
            "<table><tr><th>joint</th><th>max |error| (deg)</th><th>RMS (deg)</th><th>at t (s)</th></tr>"
        )
        for j in ("hip", "knee", "ankle"):
            r = tracking.get(j) or {}
            parts.append(
                f"<tr><td>{j}</td><td class='num' data-k='{j}-max'>{_num(r.get('max_abs_deg'), 4)}</td>"
                f"<td>{_num(r.get('rms_deg'), 4)}</td><td>{_num(r.get('max_at_s'), 2)}</td></tr>"
            )
        parts.append("</table>")
    ep = s.get("endpoint_error_mm") or summary.get("endpoint_error_mm") or {}
    if ep:
        parts.append(
            f"<p>End point error: x max {_num(ep.get('x_max_abs'), 3)} mm, "
            f"y max {_num(ep.get('y_max_abs'), 3)} mm</p>"
        )
    if s.get("fault"):
        f = s["fault"]
        parts.append(
            f"<p class='bad'>Fault: {_e(f.get('reason'))} ({_e(f.get('joint'))} "
            f"{_num(f.get('value'))} {_e(f.get('unit'))}, limit {_num(f.get('limit'))}, "
            f"t = {_num(f.get('t_s'), 2)} s)</p>"
        )
    if trace_cols is not None and len(trace_cols["t_s"]):
        parts += _trace_plots(trace_cols)
    else:
        parts.append("<p>No trace was stored.</p>")
    return parts


def _trace_plots(trace_cols: dict[str, np.ndarray]) -> list[str]:
    """The stored trace's sample count, planned and measured curves and tracking errors."""
    parts: list[str] = []
    t = trace_cols["t_s"]
    parts.append(f"<p class='muted'>{len(t)} samples stored.</p>")
    ank = np.asarray(trace_cols.get("ankle_planned_deg", ()), dtype=float)
    moves = ank.size > 0 and float(np.nanmax(ank) - np.nanmin(ank)) > 0.05  # a profile
    for j in ("hip", "knee", "ankle") if moves else ("hip", "knee"):
        parts.append(
            _svg_plot(
                [
                    ("planned", t, trace_cols[f"{j}_planned_deg"], "#1f5fbf", ""),
                    ("measured", t, trace_cols[f"{j}_measured_deg"], "#d0451b", "3 2"),
                ],
                title=f"{j}: planned and measured",
                ylabel="deg",
            )
        )
    parts.append(
        _svg_plot(
            [
                (
                    "hip error",
                    t,
                    trace_cols["hip_measured_deg"] - trace_cols["hip_planned_deg"],
                    "#1f5fbf",
                    "",
                ),
                (
                    "knee error",
                    t,
                    trace_cols["knee_measured_deg"] - trace_cols["knee_planned_deg"],
                    "#d0451b",
                    "3 2",
                ),
            ],
            title="tracking error (measured − planned)",
            ylabel="deg",
        )
    )
    return parts


def session_report_html(
    *,
    session: dict,
    patient: dict | None,
    plan: dict | None,
    trace_cols: dict[str, np.ndarray] | None,
    outline_mm: np.ndarray | None,
    planned_path_mm: np.ndarray | None,
    therapist: str | None,
    started_by: dict | None,
    generated_at: str,
    version: str,
) -> str:
    """The report's HTML (self-contained: inline SVG and CSS, no script)."""
    s = session
    leg = s.get("leg") or ((plan or {}).get("profile") or {}).get("leg") or (patient or {}).get("leg") or {}
    device = (
        s.get("device") or ((plan or {}).get("profile") or {}).get("device") or (patient or {}).get("device")
    )
    rows = []

    def row(k, v):
        rows.append(f"<tr><th>{_e(k)}</th><td>{v}</td></tr>")

    row("Patient code", _e(patient["code"]) if patient else "– (no patient)")
    row("Session", f"#{s['id']} ({_e(s.get('kind'))}), {_e(s.get('plan_name'))}")
    row("Started / ended (UTC)", f"{_e(s.get('started_at'))} / {_e(s.get('ended_at') or '–')}")
    row("Duration", f"{_num(s.get('duration_s'), 1)} s; cycles completed {s.get('cycles_completed')}")
    row("How it ended", _e(s.get("ended") or "–"))
    row("Device", _e(device))
    row(
        "Leg",
        f"{_e(leg.get('side', 'side not given'))}, {_e(leg.get('posture', 'posture not given'))}; thigh "
        f"{_num(leg.get('thigh_mm'), 1)} mm, shank {_num(leg.get('shank_mm'), 1)} mm",
    )
    row(
        "Therapist",
        _e(therapist or "– (not recorded)")
        + (
            f' <span class="muted">({_e(started_by["action"])} at {_e(started_by["at"])})</span>'
            if started_by
            else ""
        ),
    )
    parts = [
        f"<h1>Session report</h1><p class='muted'>Rehab Console {_e(version)}, generated "
        f"{_e(generated_at)} UTC</p>",
        "<table>",
        *rows,
        "</table>",
    ]

    # limits in force
    lim = [
        f"<tr><td>{j}</td><td>{_num(leg.get(f'{j}_min_deg'), 1)}</td>"
        f"<td>{_num(leg.get(f'{j}_max_deg'), 1)}</td></tr>"
        for j in ("hip", "knee")
    ]
    if leg.get("ankle_min_deg") is not None:
        lim.append(
            f"<tr><td>ankle</td><td>{_num(leg.get('ankle_min_deg'), 1)}</td>"
            f"<td>{_num(leg.get('ankle_max_deg'), 1)}</td></tr>"
        )
    parts += [
        "<h2>Limits in force</h2><table><tr><th>joint</th><th>min (deg)</th><th>max (deg)</th></tr>",
        *lim,
        "</table>",
    ]
    plan_limits = (plan or {}).get("limits")
    if plan_limits:
        parts.append(
            "<p>Plan limits: " + ", ".join(f"{_e(k)} = {_e(v)}" for k, v in plan_limits.items()) + "</p>"
        )

    # the exercise
    traj = s.get("trajectory") or (plan or {}).get("trajectory") or {}
    desc = ", ".join(
        f"{_e(k)} = {_e(_short(v))}" for k, v in traj.items() if k not in ("waypoints_mm", "points_mm", "t_s")
    )
    parts.append(f"<h2>Exercise</h2><p>{desc or '–'}</p>")
    if s.get("speed") is not None:
        parts.append(f"<p>Speed factor {_num(s['speed'], 2)}</p>")
    paths = []
    if planned_path_mm is not None and len(planned_path_mm):
        paths.append(("planned path", planned_path_mm, "#1f5fbf"))
    if trace_cols is not None and len(trace_cols["t_s"]):
        paths.append(
            (
                "measured path",
                np.column_stack([trace_cols["measured_x_mm"], trace_cols["measured_y_mm"]]),
                "#d0451b",
            )
        )
    if outline_mm is not None:
        parts.append(_svg_workspace(outline_mm, paths))

    # verdict
    val = (plan or {}).get("validation") or {}
    parts.append("<h2>Checklist verdict</h2>")
    if plan is not None:
        ok = bool(plan.get("valid"))
        parts.append(
            f"<p>Plan “{_e(plan.get('name'))}”: <span class='{'ok' if ok else 'bad'}'>"
            f"{'PASSED' if ok else 'FAILED'}</span>"
            f"{' (stale: the profile changed since)' if plan.get('stale') else ''}</p>"
        )
        checks = val.get("checks") or []
        if checks:
            parts.append("<table><tr><th>check</th><th>ok</th><th>worst</th><th>limit</th><th>unit</th></tr>")
            for c in checks:
                parts.append(
                    f"<tr><td>{_e(c.get('name'))}</td><td>{'yes' if c.get('ok') else 'NO'}</td>"
                    f"<td>{_num(c.get('worst'))}</td><td>{_num(c.get('limit'))}</td>"
                    f"<td>{_e(c.get('unit'))}</td></tr>"
                )
            parts.append("</table>")
    elif s.get("kind") == "run":
        parts.append(
            "<p>Validated over the whole motion at its speed before the run started "
            "(a run that fails its checks is refused and never moves).</p>"
        )
    else:
        parts.append("<p>–</p>")

    # tracking
    if s.get("kind") == "run":
        parts += _tracking_parts(s, trace_cols)

    parts.append(f"<h2>Notes</h2><div class='notes'>{_e((patient or {}).get('notes') or '')}</div>")
    parts.append("<p class='muted'>Signature: ____________________________ Date: ______________</p>")
    title = f"Session {s['id']}" + (f" – {patient['code']}" if patient else "")
    return (
        f"<!doctype html><html lang='en'><head><meta charset='utf-8'><title>{_e(title)}</title>"
        f"<style>{_CSS}</style></head><body>{''.join(parts)}</body></html>"
    )


def html_to_pdf(doc: str) -> bytes:
    """The PDF of a report (WeasyPrint; no URL is fetched: everything is inline)."""
    from weasyprint import HTML

    def no_fetch(url, *a, **kw):
        raise ValueError(f"the report fetches nothing ({url})")

    return HTML(string=doc, url_fetcher=no_fetch).write_pdf()
