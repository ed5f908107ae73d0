"""The mechanism endpoints reproduce seed 000's published figures and refuse bad designs."""

import httpx
import pytest


def test_hip_torque_minima_of_fig_3_over_the_api(client):
    unopt = client.post("/api/mechanism/hip", json={"a1_mm": 200, "b1_mm": 200, "r1_mm": 200,
                                                    "beta1_deg": 150}).json()
    opt = client.post("/api/mechanism/hip", json={"a1_mm": 150, "b1_mm": 158, "r1_mm": 200,
                                                  "beta1_deg": 150}).json()
    assert f"{unopt['torque_min_nm']:.1f}" == "57.7"
    assert f"{opt['torque_min_nm']:.2f}" == "163.55"
    assert len(opt["hip_deg"]) == 71 and opt["hip_deg"][0] == 0 and opt["hip_deg"][-1] == 70
    assert min(opt["lever_mm"]) == pytest.approx(163.55, abs=0.005)


def test_knee_d2_and_screw_ranges_of_fig_5_over_the_api(client):
    un = client.post("/api/mechanism/knee", json={"a2_mm": 80, "b2_mm": 60, "beta2_deg": 80}).json()
    # seed 000 prints -73.74: the 1-deg sample is -73.748 (the paper truncates); exact -73.765
    assert int(un["d2_min_mm"] * 100) / 100 == -73.74
    assert f"{un['exact']['d2_min_mm']:.3f}" == "-73.765"
    assert un["exact"]["d2_min_at_deg"] == pytest.approx(-129.3, abs=0.05)
    assert f"{un['d2_max_mm']:.2f}" == "75.60"
    assert f"{un['screw_min_mm']:.2f}" == "31.47" and f"{un['screw_max_mm']:.2f}" == "193.45"
    opt = client.post("/api/mechanism/knee", json={}).json()  # defaults: 94, 77, 66 deg
    assert f"{opt['d2_min_mm']:.2f}" == "26.08" and f"{opt['d2_max_mm']:.2f}" == "79.56"
    assert f"{opt['screw_min_mm']:.2f}" == "61.36"
    # the paper prints 229.99; the rounded design (94, 77, 66) gives 229.98 (see test_mechanism)
    assert f"{opt['screw_max_mm']:.2f}" == "229.98"


def test_knee_torque_of_fig_6_over_the_api(client):
    r = client.post("/api/mechanism/knee", json={"force_n": 1000}).json()
    by_angle = dict(zip(r["knee_deg"], r["torque_nm"], strict=True))
    assert f"{by_angle[-100.0]:.2f}" == "99.68" and f"{by_angle[-20.0]:.2f}" == "49.03"


@pytest.mark.parametrize("path, body, field", [
    ("/api/mechanism/hip", {"a1_mm": -1}, "a1_mm"),
    ("/api/mechanism/hip", {"beta1_deg": 90}, "beta1_deg"),
    ("/api/mechanism/hip", {"hip_min_deg": 60, "hip_max_deg": 10}, "hip_min_deg"),
    ("/api/mechanism/hip", {"force_n": 0}, "force_n"),
    ("/api/mechanism/hip", {"step_deg": 0}, "step_deg"),
    ("/api/mechanism/knee", {"a2_mm": 450}, "a2_mm"),
    ("/api/mechanism/knee", {"knee_min_deg": -10, "knee_max_deg": -130}, "knee_min_deg"),
    ("/api/mechanism/knee", {"b2_mm": "77"}, "b2_mm"),
    ("/api/mechanism/knee", {"c2": 100}, "c2"),
])
def test_bad_mechanism_input_gets_422_naming_the_field(client, path, body, field):
    r = client.post(path, json=body)
    assert r.status_code == 422, r.text
    assert r.json()["detail"][0]["field"] == field


def test_a_dead_point_design_is_refused_with_the_reason(client):
    r = client.post("/api/mechanism/hip", json={"a1_mm": 10, "b1_mm": 300, "r1_mm": 20,
                                                "beta1_deg": 179, "hip_min_deg": -90,
                                                "hip_max_deg": 180})
    assert r.status_code == 422 and "dead point" in r.json()["detail"][0]["msg"]


def test_the_mechanism_endpoints_answer_over_http(live_server):
    r = httpx.post(live_server + "/api/mechanism/hip", json={}, timeout=10)
    assert r.status_code == 200 and f"{r.json()['torque_min_nm']:.2f}" == "163.55"
    r = httpx.post(live_server + "/api/mechanism/knee", content=b'{"a2_mm": NaN}', timeout=10,
                   headers={"content-type": "application/json"})
    assert r.status_code == 422 and r.json()["detail"][0]["field"] == "a2_mm"
