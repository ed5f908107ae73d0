"""The console's page as served: ``static/index.html`` with the numbers its scripts need
before their first request written in from the Python constants, so that the JS re-types
none of them.

The page reads them from ``<script type="application/json" id="console-defaults">``
(``static/js/console/start.js``): a data block, never executed, so the pages' CSP
(``script-src 'self'``, no inline script) is unchanged.  They are the leg the console
opens on (its first workspace is asked for before anything else has loaded), the comfort
headroom the page applies by default, the device a leg without one is planned on, and the
bounds the form checks as typed (the same as the REST schemas', read from them).  The
bounds are also written as text into the page's range notes (``<span class="range"
data-bounds="time_s" data-unit=" s">``: "0.1–3600 s")."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

from pydantic import BaseModel

from robot.bounds import MAX_CYCLES, MAX_TIME_S, MIN_TIME_S
from robot.devices import DEFAULT_DEVICE_ID

from .schemas import FlexionIn, FootAngleIn, LegIn, LimitsIn
from .store_schemas import PatientLimitsIn

__all__ = ["DEMO_LEG", "COMFORT_MARGIN_DEG", "COMFORT_PCT", "console_defaults", "index_html", "MARKER"]

#: The leg the console opens on (seed 001's simulation: thigh 420, calf 330, hip
#: 10..70, knee -110..-10), lying on the LLR-Ro, in REST units.
DEMO_LEG: dict[str, Any] = {
    "device": "llr-ro-2018", "thigh_mm": 420, "shank_mm": 330, "hip_min_deg": 10, "hip_max_deg": 70,
    "knee_min_deg": -110, "knee_max_deg": -10, "ankle_min_deg": -15, "ankle_max_deg": 30,
    "body_mass_kg": 70, "side": "right", "posture": "lying",
}
#: Comfort headroom, a page default (not the REST default): the exercise keeps this far
#: (deg) inside each end of the patient's range of motion ...
COMFORT_MARGIN_DEG = 5
#: ... and uses at most this share (%) of the device's speed, acceleration and torque limits.
COMFORT_PCT = 80

#: where index.html takes the block (before start.js, which reads it as it runs)
MARKER = "<!-- console-defaults -->"


def _bounds(model: type[BaseModel], field: str) -> list[float]:
    """[lowest, highest] a schema field takes (its ge/gt and le/lt)."""
    lo = hi = None
    for m in model.model_fields[field].metadata:
        lo = getattr(m, "ge", getattr(m, "gt", lo))
        hi = getattr(m, "le", getattr(m, "lt", hi))
    if lo is None or hi is None:
        raise ValueError(f"{model.__name__}.{field} has no bounds")
    return [lo, hi]


def console_defaults() -> dict[str, Any]:
    """What index.html's scripts read before their first request (module docstring)."""
    return {
        "demo_leg": dict(DEMO_LEG),
        "comfort_margin_deg": COMFORT_MARGIN_DEG,
        "comfort_pct": COMFORT_PCT,
        "default_device": DEFAULT_DEVICE_ID,
        "bounds": {
            "time_s": [MIN_TIME_S, MAX_TIME_S],
            "cycles": [1, MAX_CYCLES],
            "body_mass_kg": _bounds(LegIn, "body_mass_kg"),
            "margin_deg": _bounds(LimitsIn, "margin_deg"),
            "comfort_pct": _bounds(PatientLimitsIn, "comfort_pct"),
            "foot_deg": _bounds(FootAngleIn, "foot_deg"),
            "amplitude_deg": _bounds(FlexionIn, "amplitude_deg"),
            "center_deg": _bounds(FlexionIn, "center_deg"),
            "ankle_cycles": _bounds(FlexionIn, "cycles"),
        },
    }


RANGE_NOTE = re.compile(r'(<span class="range"[^>]*\bdata-bounds="(\w+)" data-unit="([^"]*)">)(</span>)')


def _number(x: float) -> str:
    """As the page writes a bound: 0.1, 3600, −90 (a minus sign, not a hyphen)."""
    return f"{x:g}".replace("-", "\u2212")


def index_html(static_dir: Path) -> str:
    """index.html with the defaults' block at its marker and the bounds in its range notes."""
    page = (static_dir / "index.html").read_text(encoding="utf-8")
    defaults = console_defaults()
    bounds = defaults["bounds"]

    def note(m: re.Match) -> str:
        lo, hi = bounds[m[2]]
        return f"{m[1]}{_number(lo)}–{_number(hi)}{m[3]}{m[4]}"

    page = RANGE_NOTE.sub(note, page)
    data = json.dumps(defaults, separators=(",", ":")).replace("<", "\\u003c")
    block = f'<script type="application/json" id="console-defaults">{data}</script>'
    if MARKER not in page:
        raise RuntimeError(f"static/index.html has no {MARKER}")
    return page.replace(MARKER, block, 1)
