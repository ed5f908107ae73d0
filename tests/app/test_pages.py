"""The console's page carries the numbers its scripts need from the Python constants
(app/pages.py): the demonstration leg, the comfort headroom, the default device and the
form's bounds, the same as the REST schemas'; the scripts re-type none of them."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from pydantic import ValidationError

from app import pages
from app.schemas import FlexionIn, FootAngleIn, LegIn, LimitsIn
from app.security import PAGE_CSP
from app.store_schemas import PatientLimitsIn
from robot.bounds import MAX_CYCLES, MAX_TIME_S, MIN_TIME_S
from robot.devices import DEFAULT_DEVICE_ID

STATIC = Path(__file__).resolve().parents[2] / "static"
DEMO = {k: v for k, v in pages.DEMO_LEG.items() if k != "device"}
BLOCK = re.compile(r'<script type="application/json" id="console-defaults">(.*?)</script>', re.S)


def served_defaults(client, path: str) -> dict:
    r = client.get(path)
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/html")
    assert r.headers["content-security-policy"] == PAGE_CSP  # no inline script allowed: a data block only
    [data] = BLOCK.findall(r.text)
    assert pages.MARKER not in r.text
    # before start.js, which reads it as it runs
    assert r.text.index('id="console-defaults"') < r.text.index("/static/js/console/start.js")
    return json.loads(data)


@pytest.mark.parametrize("path", ["/", "/static/index.html"])
def test_the_console_page_carries_the_python_defaults(client, path):
    got = served_defaults(client, path)
    assert got == pages.console_defaults()
    assert got["demo_leg"] == pages.DEMO_LEG
    assert (got["comfort_margin_deg"], got["comfort_pct"]) == (pages.COMFORT_MARGIN_DEG, pages.COMFORT_PCT)
    assert got["default_device"] == DEFAULT_DEVICE_ID
    b = got["bounds"]
    assert b["time_s"] == [MIN_TIME_S, MAX_TIME_S] and b["cycles"] == [1, MAX_CYCLES]


def test_the_demo_leg_is_a_valid_request_inside_the_page_s_bounds():
    LegIn.model_validate(DEMO)
    lo, hi = pages.console_defaults()["bounds"]["margin_deg"]
    assert lo <= pages.COMFORT_MARGIN_DEG <= hi
    lo, hi = pages.console_defaults()["bounds"]["comfort_pct"]
    assert lo <= pages.COMFORT_PCT <= hi


CASES = [  # (bound, model, field, other fields of a valid body, whether the low end is open)
    ("body_mass_kg", LegIn, "body_mass_kg", DEMO, False),
    ("margin_deg", LimitsIn, "margin_deg", {}, False),
    ("comfort_pct", PatientLimitsIn, "comfort_pct", {}, False),
    ("foot_deg", FootAngleIn, "foot_deg", {"mode": "foot_angle"}, False),
    ("amplitude_deg", FlexionIn, "amplitude_deg", {"mode": "flexion"}, True),
    ("center_deg", FlexionIn, "center_deg", {"mode": "flexion", "amplitude_deg": 10.0}, False),
    ("ankle_cycles", FlexionIn, "cycles", {"mode": "flexion", "amplitude_deg": 10.0}, False),
]


@pytest.mark.parametrize("bound, model, field, base, open_low", CASES, ids=[c[0] for c in CASES])
def test_each_bound_the_page_checks_is_the_schema_s(bound, model, field, base, open_low):
    # the schema takes the ends the page allows and refuses just past them
    lo, hi = pages.console_defaults()["bounds"][bound]
    step = 1 if isinstance(hi, int) and model.model_fields[field].annotation is int else 1e-6

    def ok(v) -> bool:
        try:
            model.model_validate({**base, field: v})
        except ValidationError:
            return False
        return True

    cast = int if step == 1 else float
    assert ok(cast(hi)) and not ok(cast(hi + step))
    assert not ok(cast(lo - step))
    assert ok(cast(lo)) is not open_low


def test_the_console_scripts_retype_none_of_the_python_defaults():
    scripts = {p.name: p.read_text(encoding="utf-8") for p in (STATIC / "js" / "console").glob("*.js")}
    assert "start.js" in scripts and "form.js" in scripts
    for name, js in scripts.items():
        assert pages.DEMO_LEG["device"] not in js, name
        assert DEFAULT_DEVICE_ID not in js, name
        assert not re.search(r"thigh_mm:\s*\d", js), name
        assert not re.search(r"\b3600\b|\b250\b", js), name
        assert not re.search(r"COMFORT_\w+\s*=\s*\d", js), name


def test_the_range_notes_say_the_bounds_the_page_checks(client):
    html = client.get("/").text
    notes = dict(re.findall(r'<span class="range"[^>]*\bdata-bounds="(\w+)"[^>]*>([^<]*)</span>', html))
    assert notes == {"body_mass_kg": "20–250 kg", "time_s": "0.1–3600 s", "cycles": "1–1000",
                     "amplitude_deg": "0–90°", "center_deg": "\u221290–90°", "ankle_cycles": "1–1000"}
    raw = (STATIC / "index.html").read_text(encoding="utf-8")
    assert len(re.findall(r'data-bounds="\w+"[^>]*></span>', raw)) == len(notes)  # the file leaves them empty
