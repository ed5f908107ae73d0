"""Seed 000's cycling exercise (section 4.1, eq. 49-50, Figs. 9-12) as a built-in
demonstration (issue 17 item 1): its joint and lead-screw ranges as numbers, every one
within seed 000 Table 2's limits and the knee screw's, checked by an oracle that shares
no code with the project: the knee found as the intersection of two circles (not the law
of cosines), the ESCM pivots placed by hand from the mechanism's dimensions (the hand
geometry is first checked against the published Fig. 5 ranges), and rates by finite
differences in time.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

L1, CRUS = 0.385, 0.455
CENTER = np.array([0.65, 0.06])
OMEGA = 0.5 * math.pi
# orthosis-2014 (DESIGN.md: seed 000's optimised ESCMs), metres and radians
A1, B1, R1, BETA1 = 0.150, 0.158, 0.200, math.radians(150.0)
A2, B2, BETA2, C2, LS2 = 0.094, 0.077, math.radians(66.0), 0.100, 0.270
HIP_LIM, KNEE_LIM = (0.0, 70.0), (-130.0, -10.0)
SCREW2_LIM, D2_LIM = (60.0, 230.0), (15.0, 80.0)   # mm, seed 000's knee optimisation


def oracle_ik(p):
    """Hip and knee (rad) of pedal points ``(N, 2)``: the knee is where the circle of
    radius l1 about the hip meets the circle of radius crus about the pedal; of the two,
    the one with the knee flexed (the pedal clockwise of the thigh: cross < 0)."""
    d = np.linalg.norm(p, axis=-1)
    a = (L1**2 - CRUS**2 + d**2) / (2 * d)            # along hip -> pedal
    h = np.sqrt(np.maximum(L1**2 - a**2, 0.0))
    u = p / d[:, None]
    n = np.stack([-u[:, 1], u[:, 0]], -1)
    out = []
    for sgn in (1.0, -1.0):
        knee = a[:, None] * u + sgn * h[:, None] * n
        shank = p - knee
        cross = knee[:, 0] * shank[:, 1] - knee[:, 1] * shank[:, 0]
        hip = np.arctan2(knee[:, 1], knee[:, 0])
        kn = np.arctan2(cross, np.sum(knee * shank, -1))
        out.append((hip, kn, cross))
    (h1, k1, c1), (h2, k2, _) = out
    flexed = c1 < 0
    return np.where(flexed, h1, h2), np.where(flexed, k1, k2)


def oracle_hip_screw(hip):
    """|A1B1|: A1 at the origin, the hip C1 at (a1, b1), B1 on the crank r1 at beta1 + q."""
    bx = A1 + R1 * np.cos(BETA1 + hip)
    by = B1 + R1 * np.sin(BETA1 + hip)
    return np.hypot(bx, by)


def oracle_knee(knee):
    """(d_LS2, d2), m.  Knee frame: the knee C2 at the origin, the thigh back to the hip
    along -x; B2 on the thigh a2 before the knee; D2 at b2 from B2, beta2 from B2 -> C1,
    below the thigh; E2 on the shank c2 from the knee (the shank at angle q from +x);
    F2 the screw's free end, l_LS2 from E2 through D2; d2 its distance below the thigh."""
    d2x, d2y = -A2 - B2 * math.cos(BETA2), -B2 * math.sin(BETA2)
    ex, ey = C2 * np.cos(knee), C2 * np.sin(knee)
    dx, dy = d2x - ex, d2y - ey
    length = np.hypot(dx, dy)
    fy = ey + LS2 * dy / length
    return length, -fy


def test_the_hand_geometry_of_the_knee_escm_gives_seed_000s_fig_5_ranges():
    q = np.radians(np.arange(-130.0, -10.0 + 1e-9, 1.0))   # the figure's 1 deg sampling
    s, d2 = oracle_knee(q)
    assert s.min() * 1e3 == pytest.approx(61.36, abs=0.01)
    assert s.max() * 1e3 == pytest.approx(229.99, abs=0.01)
    assert d2.min() * 1e3 == pytest.approx(26.08, abs=0.01)
    assert d2.max() * 1e3 == pytest.approx(79.56, abs=0.01)


def pedal(t, r):
    th = math.pi - OMEGA * np.asarray(t, dtype=float)       # eq. 49
    return CENTER + r * np.stack([np.cos(th), np.sin(th)], -1)


def oracle_ranges(r, n=20_000):
    a = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    p = CENTER + r * np.stack([np.cos(a), np.sin(a)], -1)
    h, k = oracle_ik(p)
    s2, d2 = oracle_knee(k)
    return {"hip_deg": np.degrees(h), "knee_deg": np.degrees(k),
            "hip_screw_mm": oracle_hip_screw(h) * 1e3, "knee_screw_mm": s2 * 1e3,
            "knee_d2_mm": d2 * 1e3}


def within_limits(rg) -> bool:
    return bool(rg["hip_deg"].min() >= HIP_LIM[0] and rg["hip_deg"].max() <= HIP_LIM[1]
                and rg["knee_deg"].min() >= KNEE_LIM[0] and rg["knee_deg"].max() <= KNEE_LIM[1]
                and rg["knee_screw_mm"].min() >= SCREW2_LIM[0] and rg["knee_screw_mm"].max() <= SCREW2_LIM[1]
                and rg["knee_d2_mm"].min() >= D2_LIM[0] and rg["knee_d2_mm"].max() <= D2_LIM[1])


@pytest.fixture(scope="module")
def demo(client):
    return next(d for d in client.get("/api/demos").json() if d["id"] == "seed000-cycling")


@pytest.fixture(scope="module")
def figs(client):
    r = client.get("/api/demos/seed000-cycling/figures")
    assert r.status_code == 200, r.text
    return r.json()


def test_the_cycling_demo_is_seed_000s_leg_device_and_circle_with_the_radius_marked_assumed(demo):
    assert demo["device"] == "orthosis-2014"
    leg = demo["leg"]
    assert leg["thigh_mm"] == 385.0 and leg["end_point"] == "pedal"
    assert leg["shank_mm"] + leg["pedal_offset_mm"] == pytest.approx(455.0)
    assert 60.0 <= leg["pedal_offset_mm"] <= 90.0
    t = demo["trajectory"]
    assert t["kind"] == "circle" and t["center_mm"] == [650.0, 60.0]
    assert t["period_s"] == pytest.approx(2 * math.pi / OMEGA) and t["cycles"] == 2   # 8 s
    assert t["start_angle_deg"] == 180.0 and t["direction"] == "cw"                  # eq. 49
    assert demo["circle"]["radius_assumed"] is True and "radius" in demo["assumed"]
    assert t["radius_mm"] <= demo["circle"]["max_radius_mm"]


def test_the_largest_radius_keeping_every_limit_is_144_8_mm_and_the_demo_uses_140(demo):
    lo, hi = 0.05, 0.30     # the oracle's own bisection
    while hi - lo > 1e-6:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if within_limits(oracle_ranges(mid)) else (lo, mid)
    assert lo * 1e3 == pytest.approx(144.77, abs=0.02)
    assert demo["circle"]["max_radius_mm"] == pytest.approx(lo * 1e3, abs=0.01)
    assert demo["trajectory"]["radius_mm"] == 140.0
    # the hip is the binding limit: 1 mm more and the hip passes 70 deg
    assert oracle_ranges(lo + 0.001)["hip_deg"].max() > 70.0


def test_the_demos_joint_and_screw_ranges_are_these_numbers_and_within_table_2(demo):
    rg = oracle_ranges(demo["trajectory"]["radius_mm"] * 1e-3)
    want = {"hip_deg": (24.32, 69.28), "knee_deg": (-105.28, -38.75),
            "hip_screw_mm": (31.75, 184.41), "knee_screw_mm": (102.36, 203.45),
            "knee_d2_mm": (27.56, 72.88)}
    for name, (lo, hi) in want.items():
        assert rg[name].min() == pytest.approx(lo, abs=0.01), name
        assert rg[name].max() == pytest.approx(hi, abs=0.01), name
    assert within_limits(rg)


def test_the_figures_samples_equal_the_oracle_at_every_instant(figs):
    t = np.asarray(figs["t_s"])
    assert t[0] == 0.0 and t[-1] == pytest.approx(8.0) and len(t) == 801
    r = figs["radius_mm"] * 1e-3
    p = pedal(t, r)
    np.testing.assert_allclose(np.asarray(figs["pedal_mm"]), p * 1e3, atol=1e-9)
    h, k = oracle_ik(p)
    np.testing.assert_allclose(figs["hip_deg"], np.degrees(h), atol=1e-7)
    np.testing.assert_allclose(figs["knee_deg"], np.degrees(k), atol=1e-7)
    s2, d2 = oracle_knee(k)
    np.testing.assert_allclose(figs["hip_screw_mm"], oracle_hip_screw(h) * 1e3, atol=1e-7)
    np.testing.assert_allclose(figs["knee_screw_mm"], s2 * 1e3, atol=1e-7)
    np.testing.assert_allclose(figs["knee_d2_mm"], d2 * 1e3, atol=1e-7)


def test_the_figures_rates_are_the_time_derivatives_of_the_oracles_angles_and_screws(figs):
    t = np.asarray(figs["t_s"])
    r = figs["radius_mm"] * 1e-3
    dt = 1e-5

    def at(tt):
        h, k = oracle_ik(pedal(tt, r))
        return (np.degrees(h), np.degrees(k), oracle_hip_screw(h) * 1e3, oracle_knee(k)[0] * 1e3)

    plus, minus = at(t + dt), at(t - dt)
    fd = [(a - b) / (2 * dt) for a, b in zip(plus, minus, strict=True)]
    # central differences: error ~ dt^2 f''' / 6 (< 1e-6 here) plus rounding ~ 1e-13 / dt
    for name, want in zip(("hip_dps", "knee_dps", "hip_screw_mm_s", "knee_screw_mm_s"), fd,
                          strict=True):
        np.testing.assert_allclose(figs[name], want, atol=1e-4, err_msg=name)
    rg = figs["ranges"]
    assert rg["hip_dps"] == pytest.approx([-37.42, 33.18], abs=0.01)
    assert rg["knee_dps"] == pytest.approx([-49.36, 49.36], abs=0.01)
    assert rg["hip_screw_mm_s"] == pytest.approx([-115.82, 129.74], abs=0.01)
    assert rg["knee_screw_mm_s"] == pytest.approx([-77.05, 77.05], abs=0.01)


def test_the_figures_ranges_match_the_dense_oracle_to_their_sampling(figs):
    """100 samples a second put a sample every 0.9 deg of the circle; near an extreme a
    smooth signal is off its peak by at most |f''| (dtheta/2)^2 / 2: bounded here by the
    dense oracle's own second difference."""
    rg = oracle_ranges(figs["radius_mm"] * 1e-3, n=40_000)
    step = OMEGA / 100.0
    for name in ("hip_deg", "knee_deg", "hip_screw_mm", "knee_screw_mm", "knee_d2_mm"):
        f = rg[name]
        curv = np.max(np.abs(np.roll(f, -1) - 2 * f + np.roll(f, 1))) / (2 * math.pi / f.size) ** 2
        tol = curv * (step / 2) ** 2 / 2 + 1e-9
        lo, hi = figs["ranges"][name]
        assert lo == pytest.approx(f.min(), abs=tol) and hi == pytest.approx(f.max(), abs=tol), name
        assert lo >= f.min() - 1e-9 and hi <= f.max() + 1e-9, name


def test_the_cycling_demo_passes_the_validator_over_rest(client, demo):
    r = client.post("/api/validate", json={"leg": demo["leg"], "device": demo["device"],
                                           "trajectory": demo["trajectory"], "sample_hz": 50})
    assert r.status_code == 200, r.text
    v = r.json()
    assert v["valid"] is True, [c for c in v["checks"] if not c["ok"]]
    # the validated samples are the oracle's angles of the same pedal points
    s = v["samples"]
    h, k = oracle_ik(np.asarray(s["points_mm"]) * 1e-3)
    np.testing.assert_allclose(s["hip_deg"], np.degrees(h), atol=1e-6)
    np.testing.assert_allclose(s["knee_deg"], np.degrees(k), atol=1e-6)


def test_the_paper_start_at_full_speed_would_not_validate_which_is_why_the_demo_ramps(client, demo):
    traj = {**demo["trajectory"], "ramp_s": 0.0}
    r = client.post("/api/validate", json={"leg": demo["leg"], "device": demo["device"],
                                           "trajectory": traj, "sample_hz": 10})
    assert r.status_code == 200 and r.json()["valid"] is False
    failed = {c["name"] for c in r.json()["checks"] if not c["ok"]}
    assert failed == {"joint_acceleration"}


def test_the_cycling_demo_runs_on_the_simulated_orthosis(client, demo):
    r = client.post("/api/simulate", json={"leg": demo["leg"], "device": demo["device"],
                                           "trajectory": demo["trajectory"]})
    assert r.status_code == 200, r.text
    assert r.json()["completed"] is True and r.json()["fault"] is None


def test_figures_exist_only_for_the_cycling_demo(client):
    assert client.get("/api/demos/seed001-subject-1/figures").status_code == 404
    assert client.get("/api/demos/nope/figures").status_code == 404


def test_the_figures_limits_are_seed_000_table_2_as_the_device_data_holds_them(figs):
    # the published values (Table 2 and the knee optimisation's bounds), typed here
    assert figs["limits"] == {"hip_deg": list(HIP_LIM), "knee_deg": list(KNEE_LIM),
                              "knee_screw_mm": list(SCREW2_LIM), "knee_d2_mm": list(D2_LIM)}
    assert figs["limits_device"] == "orthosis-2014"


def test_the_figures_limits_follow_the_device_file_when_it_changes(tmp_path):
    """A user file replacing orthosis-2014 with wider joint ranges (the demo's leg keeps
    Table 2's, inside them) and another knee screw stroke and d2 bound: the figures say
    those limits (read from the device, not typed in)."""
    import json

    from fastapi.testclient import TestClient

    from app.main import create_app
    from app.settings import Settings
    from robot.devices import PRESET_DIR, reload_devices

    raw = json.loads((PRESET_DIR / "orthosis-2014.json").read_text(encoding="utf-8"))
    raw["joints"]["hip"]["max_deg"] = 75
    raw["joints"]["knee"]["min_deg"] = -135
    raw["actuators"]["knee"]["screw_max_mm"] = 220
    raw["actuators"]["knee"]["d2_min_mm"] = 20
    folder = tmp_path / "devices"
    folder.mkdir()
    (folder / "orthosis-2014.json").write_text(json.dumps(raw), encoding="utf-8")
    app = create_app(Settings(data_dir=tmp_path / "data", devices_dir=folder, enable_viewer=False))
    try:
        with TestClient(app) as c:
            assert c.get("/api/health").json()["warnings"] == []
            r = c.get("/api/demos/seed000-cycling/figures")
            assert r.status_code == 200, r.text
            lim = r.json()["limits"]
    finally:
        reload_devices()
    assert lim == {"hip_deg": [0.0, 75.0], "knee_deg": [-135.0, -10.0],
                   "knee_screw_mm": [60.0, 220.0], "knee_d2_mm": [20.0, 80.0]}
