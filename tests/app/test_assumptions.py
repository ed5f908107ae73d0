"""Assumed values marked (issue 17 item 4): the posture numbers (backrest 110/170 deg,
safety angle 40 deg: seed 001 Fig. 7 gives the idea, not the numbers) and orthosis-2014's
belt ratio 2 and screw lead 5 mm (seed 000's "for example" values) carry ``assumed`` and a
basis in the device data, travel with the leg and the answers, and show in the page."""

from __future__ import annotations

import json
import math

import pytest

from app.convert import device_to_rest, leg_from_rest, posture_note
from app.convert_escm import hip_from_mm_deg
from robot.devices import PRESET_DIR, drive_value, get_device, parse_device

PRESETS = ("orthosis-2014", "llr-ro-2018")


@pytest.fixture()
def page(browser, live_server):
    from tests.browser.test_browser import halt_all

    ctx = browser.new_context(viewport={"width": 1500, "height": 1000})
    pg = ctx.new_page()
    errors: list[str] = []
    pg.on("pageerror", lambda e: errors.append(str(e)))
    pg.goto(live_server + "/")
    pg.wait_for_selector("#arc-S1", timeout=60_000)
    yield pg
    ctx.close()
    halt_all(live_server)
    assert not errors, errors
LLR_LEG = {"thigh_mm": 450, "shank_mm": 380, "hip_min_deg": 0, "hip_max_deg": 80,
           "knee_min_deg": -110, "knee_max_deg": -5}


@pytest.mark.parametrize("dev_id", PRESETS)
def test_every_posture_number_of_a_preset_is_assumed_with_a_basis(dev_id):
    raw = json.loads((PRESET_DIR / f"{dev_id}.json").read_text())
    pz = raw["posture"]
    assert pz["assumed"] is True and "Fig. 7" in pz["basis"]
    expect = {"sitting": (110, 40), "lying": (170, 40)}
    for name, (back, safety) in expect.items():
        for key, value in (("backrest_deg", back), ("safety_angle_deg", safety)):
            v = pz[name][key]
            assert v["value"] == value and v["assumed"] is True and len(v["basis"]) > 10
    dev = get_device(dev_id)
    out = device_to_rest(dev)["posture"]
    assert out["sitting"]["hip_cap_deg"] == 70 and out["lying"]["hip_cap_deg"] == 130
    assert out["sitting"]["assumed"] and out["sitting"]["backrest_deg"]["assumed"]


def test_orthosis_2014s_belt_ratio_and_screw_lead_are_seed_000s_example_values_marked_assumed():
    dev = get_device("orthosis-2014")
    for joint in ("hip", "knee"):
        lead, belt = drive_value(dev, joint, "lead_mm"), drive_value(dev, joint, "belt_ratio")
        assert (lead.value, belt.value) == (5.0, 2.0)
        assert lead.assumed and belt.assumed
        assert "for example" in lead.basis and "seed 000" in belt.basis
    assert drive_value(get_device("llr-ro-2018"), "hip", "lead_mm") is None  # motors


def test_a_leg_on_the_default_posture_says_its_hip_cap_is_assumed_and_the_patients_own_is_not():
    leg = leg_from_rest(**LLR_LEG, device="llr-ro-2018")
    assert leg.posture_assumed and leg.hip_capped
    assert math.degrees(leg.hip_max_effective_rad) == pytest.approx(70)
    assert "assumed" in posture_note(leg)
    own = leg_from_rest(**LLR_LEG, device="llr-ro-2018", backrest_deg=115, safety_angle_deg=40)
    assert not own.posture_assumed and "assumed" not in posture_note(own)
    assert math.degrees(own.hip_max_effective_rad) == pytest.approx(75)
    half = leg_from_rest(**LLR_LEG, device="llr-ro-2018", backrest_deg=115)  # safety still the default
    assert half.posture_assumed


def test_a_device_file_gives_its_own_posture_or_gets_the_assumed_defaults():
    raw = json.loads((PRESET_DIR / "llr-ro-2018.json").read_text())
    raw["id"] = "measured-chair"
    raw["posture"] = {"sitting": {"backrest_deg": 105, "safety_angle_deg": 30}}  # published
    dev = parse_device(raw)
    assert not dev.postures["sitting"].assumed
    assert math.degrees(dev.postures["sitting"].backrest_rad.value) == pytest.approx(105)
    assert dev.postures["lying"].assumed  # not given: the console default, assumed
    del raw["posture"]
    bare = parse_device(raw)
    assert bare.postures["sitting"].assumed and "not published" in bare.postures["sitting"].backrest_rad.basis
    raw["posture"] = {"sitting": {"backrest_deg": 200}}
    with pytest.raises(Exception) as err:
        parse_device(raw)
    assert "posture.sitting" in str(err.value)


def test_rest_workspace_and_devices_carry_the_posture_assumption(client):
    ws = client.post("/api/workspace", json={"leg": LLR_LEG, "device": "llr-ro-2018"}).json()
    pz = ws["posture"]
    assert pz["assumed"] is True and pz["capped"] is True and pz["hip_cap_deg"] == pytest.approx(70)
    assert "not published" in pz["basis"]
    assert any("assumed" in n for n in ws["notes"])
    own = client.post("/api/workspace", json={"leg": LLR_LEG | {"backrest_deg": 125, "safety_angle_deg": 40},
                                              "device": "llr-ro-2018"}).json()
    assert own["posture"]["assumed"] is False and own["posture"]["capped"] is False
    devs = {d["id"]: d for d in client.get("/api/devices").json()}
    assert devs["orthosis-2014"]["posture"]["sitting"]["safety_angle_deg"]["assumed"] is True
    hip = devs["orthosis-2014"]["actuators"]["hip"]
    assert hip["lead_mm"]["assumed"] is True and hip["belt_ratio"]["value"] == 2


def test_rest_hip_transmission_ratio_uses_the_assumed_drive_and_says_so(client):
    body = {"a1_mm": 150, "b1_mm": 158, "r1_mm": 200, "beta1_deg": 150}
    r = client.post("/api/mechanism/hip", json=body).json()
    assert r["drive"]["lead_mm"] == {"value": 5.0, "assumed": True,
                                     "basis": r["drive"]["lead_mm"]["basis"]}
    assert r["drive"]["belt_ratio"]["assumed"] is True
    # eq. 2 by hand: r_hip = 2 pi r_belt d1 / e from the lever the same answer gives
    for lever, ratio in zip(r["lever_mm"], r["transmission_ratio"], strict=True):
        assert ratio == pytest.approx(2 * math.pi * 2 * lever / 5, rel=1e-9)
    assert min(r["transmission_ratio"]) > 377  # seed 000: "greater than 377" at d1 >= 150 mm
    assert hip_from_mm_deg(**body).lever_m(0.0) > 0


@pytest.mark.browser
@pytest.mark.xdist_group("browser")
def test_the_console_page_shows_the_posture_and_drive_assumptions(page, artifacts):
    page.wait_for_function("document.getElementById('posture-note').textContent.includes('backrest')")
    note = page.inner_text("#posture-note")
    assert "assumed" in note and "lying: backrest 170°" in note  # the page's default posture
    page.select_option("#posture", "sitting")
    page.wait_for_function("document.getElementById('posture-note').textContent.includes('sitting')")
    assert "assumed" in page.inner_text("#posture-note") and "110" in page.inner_text("#posture-note")
    assert "drive" not in page.inner_text("#device-note")  # the page's default: joint motors
    for w, h in ((1440, 900), (1024, 768), (390, 844)):
        page.set_viewport_size({"width": w, "height": h})
        page.wait_for_timeout(300)
        page.screenshot(path=str(artifacts / f"console-assumed-{w}.png"))
    page.select_option("#device", "orthosis-2014")
    page.wait_for_function("document.getElementById('device-note').textContent.includes('lead')")
    dev = page.inner_text("#device-note")
    assert "belt ratio 2 (assumed)" in dev and "screw lead 5 (assumed) mm" in dev
    page.screenshot(path=str(artifacts / "console-assumed-drive.png"))
