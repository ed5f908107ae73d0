"""Patient-centred records (issue 14 item 7) in a real browser: the patient's limits,
comfort share and notes kept in their profile and restored after a reload (never carried
to another patient); the last patient remembered; a console play for a patient is one of
their sessions; plan rows with their parameters; rename and delete in in-page dialogs that
say first what happens to the plans and sessions; exports named by patient code and date,
with a header and every sample series."""

from __future__ import annotations

import csv
import io
import re
from datetime import date
from pathlib import Path

import pytest

from tests.browser import test_browser_clinic as clinic

T = clinic.T
open_page = clinic.open_page  # the fixture: a page loaded, its 3D views off
pytestmark = [pytest.mark.browser, pytest.mark.xdist_group("browser")]
STATIC = Path(__file__).resolve().parents[2] / "static"


def test_no_page_uses_the_browsers_prompt_confirm_or_alert():
    calls = re.compile(r"(?<![\w.])(?:window\.)?(prompt|confirm|alert)\s*\(")
    scripts = sorted((STATIC / "js").rglob("*.js"))
    assert scripts
    found = [(str(js.relative_to(STATIC)), m.group(0))
             for js in scripts for m in calls.finditer(js.read_text())]
    assert found == []


def patient_id(pg) -> str:
    pg.wait_for_function("document.getElementById('patient-select').value !== ''", timeout=T)
    return pg.input_value("#patient-select")


def limits_shown(pg) -> tuple[str, str, str]:
    return (pg.input_value("#lim-knee_max_speed_dps"), pg.input_value("#lim-margin_deg"),
            pg.input_value("#comfort-pct"))


def test_a_patient_keeps_their_limits_across_a_reload_plays_as_a_session_and_is_renamed_and_deleted(
        open_page, artifacts, live_server):
    pg = open_page("console", 1440, 900)
    pg.wait_for_selector("#patient-code", timeout=T)
    pg.click("#limits-box summary")
    pg.fill("#lim-knee_max_speed_dps", "40")
    pg.fill("#lim-margin_deg", "7")
    pg.fill("#comfort-pct", "70")
    pg.fill("#patient-notes", "left knee sore after 20 min")
    pg.fill("#patient-code", "CL2-1")
    pg.click("#patient-create")
    pid = patient_id(pg)
    stored = pg.evaluate(f"fetch('/api/patients/{pid}').then(r => r.json())")
    assert stored["limits"] == {"knee_max_speed_dps": 40, "margin_deg": 7, "comfort_pct": 70}
    # reload: the same patient, their limits, comfort and notes
    pg.reload()
    pg.wait_for_selector("#arc-S1", timeout=T)
    assert patient_id(pg) == pid
    pg.wait_for_function("document.getElementById('lim-knee_max_speed_dps').value === '40'", timeout=T)
    assert limits_shown(pg) == ("40", "7", "70")
    assert pg.input_value("#patient-notes") == "left knee sore after 20 min"
    # no patient: the page's defaults, not CL2-1's limits
    pg.select_option("#patient-select", "")
    pg.wait_for_function("document.getElementById('lim-margin_deg').value === '5'", timeout=T)
    assert limits_shown(pg) == ("", "5", "80")
    pg.select_option("#patient-select", pid)
    pg.wait_for_function("document.getElementById('lim-margin_deg').value === '7'", timeout=T)
    # a console play with the patient selected is one of their sessions
    pg.fill("#time-value", "20")
    pg.click("#play")
    pg.wait_for_selector("#sessions-list table tbody tr", timeout=T)
    pg.click("#stop")
    pg.wait_for_function("""(async () => { const l = await (await fetch('/api/sessions?patient=%s')).json();
        return l.length === 1 && l[0].ended_at !== null; })()""" % pid, timeout=T)
    (session,) = pg.evaluate(f"fetch('/api/sessions?patient={pid}').then(r => r.json())")
    assert session["plan_id"] is None and session["plan_name"].startswith("circle r ")
    # save the validated plan (an in-page dialog that shows its parameters); its row shows them
    pg.click("#validate")
    pg.wait_for_function("!document.getElementById('save-plan').disabled", timeout=T)
    traj = pg.evaluate("window.__rc.state.validatedTrajectory")
    pg.click("#save-plan")
    pg.wait_for_selector("#rc-dialog[open]", timeout=T)
    params = f"radius {traj['radius_mm']:.1f} mm · period 20.0 s · 1 cycle · 20.0 s in all"
    assert params in pg.inner_text("#rc-dialog-text")
    pg.fill("#rc-dialog-input", "big circle")
    pg.click("#rc-dialog-ok")
    pg.wait_for_selector("#plans-list li .plan-params", timeout=T)
    assert params in pg.inner_text("#plans-list li .plan-params")
    # export: named by the patient code and the date, with the header and every series
    v = pg.evaluate("window.__rc.state.validation")
    with pg.expect_download() as dl:
        pg.click("#export-csv")
    d = dl.value
    assert d.suggested_filename == f"CL2-1_llr-ro-2018_{date.today().isoformat()}.csv"
    text = Path(d.path()).read_text()
    head = [ln for ln in text.splitlines() if ln.startswith("# ")]
    fields = dict(ln[2:].split(": ", 1) for ln in head)
    assert fields["patient_code"] == "CL2-1" and fields["device"] == "llr-ro-2018"
    assert '"thigh_mm":420' in fields["leg"] and '"knee_max_speed_dps":40' in fields["limits"]
    assert v["valid"] and fields["verdict"] == "safe"
    body = "\n".join(ln for ln in text.splitlines() if not ln.startswith("# "))
    rows = list(csv.DictReader(io.StringIO(body)))
    assert len(rows) == v["n_samples"]
    series = {k for k, x in v["samples"].items() if isinstance(x, list)} - {"points_mm"}
    assert series | {"x_mm", "y_mm"} == set(rows[0]) and "ankle_torque_nm" in rows[0]
    k = len(rows) // 2
    want = v["samples"]["ankle_torque_nm"][k]
    assert float(rows[k]["ankle_torque_nm"]) == pytest.approx(want, rel=1e-9, abs=1e-9)
    # rename: the dialog says the plans and sessions stay
    pg.click("#patient-rename")
    pg.wait_for_selector("#rc-dialog[open]", timeout=T)
    assert "plans and sessions stay this patient's" in pg.inner_text("#rc-dialog-text")
    pg.screenshot(path=str(artifacts / "records-rename-dialog.png"))
    pg.fill("#rc-dialog-input", "CL2-1B")
    pg.click("#rc-dialog-ok")
    pg.wait_for_function("document.getElementById('patient-msg').textContent.includes('CL2-1B')", timeout=T)
    p = pg.evaluate(f"fetch('/api/patients/{pid}').then(r => r.json())")
    assert p["code"] == "CL2-1B" and p["limits"]["knee_max_speed_dps"] == 40
    assert len(pg.evaluate(f"fetch('/api/patients/{pid}/plans').then(r => r.json())")) == 1
    # delete: the dialog says what goes with the patient, first; Cancel keeps everything
    pg.click("#patient-delete")
    pg.wait_for_selector("#rc-dialog[open]", timeout=T)
    said = pg.inner_text("#rc-dialog-text")
    assert "CL2-1B with their 1 saved plan(s) and 1 session(s)" in said and "cannot be undone" in said
    pg.click("#rc-dialog-cancel")
    assert pg.evaluate(f"fetch('/api/patients/{pid}').then(r => r.status)") == 200
    pg.click("#patient-delete")
    pg.wait_for_selector("#rc-dialog[open]", timeout=T)
    pg.click("#rc-dialog-ok")
    pg.wait_for_function("document.getElementById('patient-msg').textContent.includes('deleted')", timeout=T)
    assert pg.evaluate(f"fetch('/api/patients/{pid}').then(r => r.status)") == 404
    assert pg.evaluate(f"fetch('/api/sessions?patient={pid}').then(r => r.status)") in (200, 404)
    assert pg.input_value("#patient-select") == ""
    assert pg.evaluate("localStorage.getItem('rehab.patient')") is None
