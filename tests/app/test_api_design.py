"""The design studio and ankle endpoints: published results and bad input."""

import httpx
import pytest

TABLE2 = [0.997, 1.498, 2.941, 5.003, 4.956, 1.582]


def test_hip_design_by_pso_meets_the_papers_lever(client):
    r = client.post("/api/design/hip", json={"seed": 1})
    assert r.status_code == 200
    a = r.json()
    assert a["feasible"] and a["objective_mm"] >= 163.55
    assert set(a["design"]) == {"a1_mm", "b1_mm", "r1_mm", "beta1_deg"}
    assert len(a["history"]) == a["iterations"] and a["history"][-1] == pytest.approx(a["objective_mm"])
    assert all(b >= a0 - 1e-9 for a0, b in zip(a["history"], a["history"][1:], strict=False))


def test_knee_design_by_pso_meets_the_papers_d2_range(client):
    a = client.post("/api/design/knee", json={"seed": 2}).json()
    assert a["feasible"] and a["objective_mm"] <= 53.48
    assert all(v >= 0 for v in a["margins"].values())


@pytest.mark.parametrize("path, body, field", [
    ("/api/design/hip", {"bounds": {"a1_mm": [200, 100]}}, "bounds.a1_mm"),
    ("/api/design/hip", {"bounds": {"beta1_deg": [90, 150]}}, "bounds.beta1_deg"),
    ("/api/design/hip", {"bounds": {"zeta": [1, 2]}}, "bounds.zeta"),
    ("/api/design/hip", {"particles": 0}, "particles"),
    ("/api/design/knee", {"iterations": 100000}, "iterations"),
    ("/api/design/knee", {"particles": 200, "iterations": 5000}, "iterations"),  # 1e6: over 250 000
    ("/api/design/hip", {"particles": 51, "iterations": 5000}, "iterations"),
    ("/api/design/knee", {"bounds": {"a2_mm": [80, 500]}}, "bounds.a2_mm"),
])
def test_bad_design_requests_get_422(client, path, body, field):
    r = client.post(path, json=body)
    assert r.status_code == 422, r.text
    assert r.json()["detail"][0]["field"] == field


def test_the_largest_allowed_design_run_is_answered(client):
    r = client.post("/api/design/hip", json={"particles": 50, "iterations": 5000})  # 250 000
    assert r.status_code == 200 and r.json()["feasible"]
    r = client.post("/api/design/hip", json={"particles": 200, "iterations": 1250})
    assert r.status_code == 200
    d = client.post("/api/design/hip", json={"particles": 200, "iterations": 1251}).json()["detail"][0]
    assert d["field"] == "iterations" and "<= 1250 with 200 particles" in d["allowed"]


def test_ankle_mean_index_at_table_2_is_within_the_stated_gap_of_0_7283(client):
    a = client.post("/api/ankle/mean-index", json={"lambdas": TABLE2}).json()
    print(f"\nmean index at Table 2's design: {a['mean_index']:.5f} (paper 0.7283, "
          f"gap {a['mean_index'] - 0.7283:+.5f})")
    assert abs(a["mean_index"] - 0.7283) < 0.003
    lo, hi = a["r_range"]
    assert lo < a["r"] < hi


def test_ankle_ik_and_index_answer_at_a_pose(client):
    ik = client.post("/api/ankle/ik", json={"lambdas": TABLE2, "psi_deg": 10, "theta_deg": -20}).json()
    assert {"alpha1_deg", "q2", "alpha3_deg", "q4"} <= set(ik)
    ix = client.post("/api/ankle/index", json={"lambdas": TABLE2, "psi_deg": 10, "theta_deg": -20}).json()
    assert 0 < ix["k"] <= 1 and ix["k"] == pytest.approx(max(ix["k_cases"]))


@pytest.mark.parametrize("body, field", [
    ({"lambdas": TABLE2[:5]}, "lambdas"),
    ({"lambdas": [9.0] + TABLE2[1:]}, "lambdas[0]"),
    ({"lambdas": TABLE2[:5] + [float("nan")]}, "lambdas[5]"),
])
def test_ankle_bad_lambdas_get_422(client, body, field):
    import json

    r = client.post("/api/ankle/mean-index", content=json.dumps(body, allow_nan=True),
                    headers={"content-type": "application/json"})
    assert r.status_code == 422, r.text
    assert r.json()["detail"][0]["field"] == field


def test_an_unreachable_ankle_pose_gets_422(client):
    r = client.post("/api/ankle/ik", json={"lambdas": TABLE2, "psi_deg": 80, "theta_deg": -80})
    assert r.status_code == 422 and "reach" in r.json()["detail"][0]["msg"]


def test_an_unreachable_ankle_pose_names_the_request_fields_in_degrees(client):
    """The kinematics refuse in radians (psi_rad, theta_rad); the answer speaks the
    request's names and degrees (app.services.ankle.at_pose)."""
    d = client.post("/api/ankle/ik", json={"lambdas": TABLE2, "psi_deg": 80, "theta_deg": 0}).json()
    e = d["detail"][0]
    assert (e["field"], e["value"], e["loc"]) == ("psi_deg", 80.0, ["body", "psi_deg"])
    assert e["msg"] == ("no translation reaches psi_deg = 80, theta_deg = 0: limb 2 (P-S-S) cannot "
                        "assemble (eq. 8, eq. 5); allowed: an orientation some translation r can reach")
    d = client.post("/api/ankle/index", json={"lambdas": TABLE2, "psi_deg": 0, "theta_deg": 0, "r": 9}).json()
    e = d["detail"][0]
    assert (e["field"], e["value"]) == ("r", 9.0)
    assert e["allowed"].endswith("(units of a1) at psi_deg = 0, theta_deg = 0")
    assert e["msg"].startswith("the pose r = 9, psi_deg = 0, theta_deg = 0 is unreachable: limb 1 "
                               "(RRR), limb 3 (RRR) cannot assemble")


def test_design_over_http(live_server):
    r = httpx.post(live_server + "/api/design/hip", json={"iterations": 200}, timeout=30)
    assert r.status_code == 200 and r.json()["feasible"]
