"""The validator against independent checks, pinocchio, and pushed-past-the-limit cases."""

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from robot import InputError, forward_kinematics, make_leg
from robot.devices import get_device, parse_device
from robot.plans.circles import plan_circles
from robot.plans.lines import plan_lines
from robot.plans.trajectory import CircleTrajectory, LineTrajectory, SampledTrajectory
from robot.validation import CHECK_NAMES, make_limits, validate
from robot.workspace import Workspace
from tests.conftest import ORTHOSIS_LEG_SI, SIM_LEG, SIM_LEG_SI
from tests.strategies import legs

SUBJECTS = {  # seed 001 Tables 3-4
    "I": dict(thigh_m=0.44, shank_m=0.345, hip_min_rad=0.0, hip_max_rad=math.radians(80),
              knee_min_rad=math.radians(-120), knee_max_rad=0.0),
    "II": dict(
        thigh_m=0.469, shank_m=0.372, hip_min_rad=math.radians(10), hip_max_rad=math.radians(50),
            knee_min_rad=math.radians(-100), knee_max_rad=math.radians(-45)
    ),
    "III": dict(thigh_m=0.526, shank_m=0.421, hip_min_rad=0.0, hip_max_rad=math.radians(80),
                knee_min_rad=math.radians(-120), knee_max_rad=0.0),
}


def joint_path_samples(leg, hip_rad, knee_rad, duration_s=20.0):
    """A sampled trajectory whose ankle follows the given joint-space path."""
    p = forward_kinematics(leg, hip_rad, knee_rad)
    t = np.linspace(0.0, duration_s, len(hip_rad))
    return SampledTrajectory(t, p).sample()


def slow_circle(c, period_s=40.0):
    return CircleTrajectory(center_m=c.center_m, radius_m=c.radius_m, period_s=period_s)


def test_every_report_has_the_contract_checks_in_order():
    leg = make_leg(**SIM_LEG_SI, device="llr-ro-2018")
    ws = Workspace(leg)
    rep = validate(leg, slow_circle(plan_circles(ws).largest).sample())
    assert [c.name for c in rep.checks] == list(CHECK_NAMES)
    assert rep.valid and rep.check("singularity").severity == "warning"


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(legs())
def test_every_planned_circle_and_line_validates_when_slow(leg):
    ws = Workspace(leg)
    if (ws.arcs[0].radius_m - ws.arcs[1].radius_m) < 0.01:
        return  # a band thinner than 1 cm has no useful circle (sub-mm, at the straight knee)
    plan = plan_circles(ws, min_radius_m=0.03, radius_step_m=0.02)
    circles = [plan.largest] + [c for cs in plan.domains.values() for c in cs[:1] + cs[-1:]]
    for c in circles:
        rep = validate(leg, slow_circle(c, 60.0).sample(50))
        assert rep.valid, (c, rep.failed, [v.message for v in rep.violations[:3]])
    for ln in plan_lines(ws, min_length_m=0.03).lines[::4]:
        traj = LineTrajectory(start_m=ln.start_m, end_m=ln.end_m, duration_s=60.0)
        rep = validate(leg, traj.sample(50))
        assert rep.valid, (ln, rep.failed, [v.message for v in rep.violations[:3]])


@settings(max_examples=40, deadline=None)
@given(legs(), st.integers(0, 2**32 - 1))
def test_a_trajectory_it_accepts_is_reachable_by_an_independent_check(leg, seed):
    """Random smooth paths, some inside and some not: whenever the validator accepts,
    every sample passes the workspace's IK-free membership test."""
    rng = np.random.default_rng(seed)
    ws = Workspace(leg)
    o = ws.outline()
    lo, hi = o.min(axis=0), o.max(axis=0)
    w = rng.uniform(lo, hi, (4, 2))
    t = np.linspace(0, 30.0, 301)
    # a smooth closed path through random points (Fourier blend)
    s = np.linspace(0, 2 * np.pi, 301)
    p = w[0] + np.outer(np.cos(s) - 1, (w[1] - w[0]) / 2) + np.outer(np.sin(s), (w[2] - w[3]) / 4)
    rep = validate(leg, SampledTrajectory(t, p).sample())
    inside = ws.contains(p)
    if rep.check("workspace").ok:
        assert inside.all()
    else:
        assert not inside.all()


@pytest.mark.parametrize("joint, end", [("hip", "max"), ("hip", "min"), ("knee", "max"), ("knee", "min")])
def test_a_path_pushed_one_degree_past_a_joint_limit_is_rejected_naming_the_joint(joint, end):
    leg = make_leg(**SIM_LEG_SI, device="llr-ro-2018")
    (h0, h1), (k0, k1) = leg.hip_range_rad, leg.knee_range_rad
    hm, km = 0.5 * (h0 + h1), 0.5 * (k0 + k1)
    target = {"hip": {"max": h1, "min": h0}, "knee": {"max": k1, "min": k0}}[joint][end]
    beyond = target + math.radians(1.0) * (1 if end == "max" else -1)
    u = 0.5 - 0.5 * np.cos(np.linspace(0, 2 * np.pi, 401))
    hip = hm + (beyond - hm) * u if joint == "hip" else np.full_like(u, hm)
    knee = km + (beyond - km) * u if joint == "knee" else np.full_like(u, km)
    rep = validate(leg, joint_path_samples(leg, hip, knee))
    ws_check = rep.check("workspace")
    assert not rep.valid and not ws_check.ok
    assert ws_check.worst == pytest.approx(1.0, abs=0.01)
    v = [v for v in rep.violations if v.check == "workspace"][0]
    assert v.message.startswith(f"{joint} reaches {math.degrees(beyond):.1f} deg at t = ")
    assert (
        f"this patient's {'maximum' if end == 'max' else 'minimum'} is "
        f"{math.degrees(target):g} deg" in v.message
    )
    # the same path stopping exactly at the limit passes
    hip2 = hm + (target - hm) * u if joint == "hip" else hip
    knee2 = km + (target - km) * u if joint == "knee" else knee
    assert validate(leg, joint_path_samples(leg, hip2, knee2)).check("workspace").ok


def test_a_margin_tightens_the_joint_limits():
    leg = make_leg(**SIM_LEG_SI, device="llr-ro-2018")
    ws = Workspace(leg)
    traj = slow_circle(plan_circles(ws).largest)
    assert validate(leg, traj.sample()).valid
    rep = validate(leg, traj.sample(), make_limits(leg.device, {"margin_rad": math.radians(2.0)}))
    assert not rep.check("workspace").ok and "2 deg margin" in rep.violations[0].message


#: check -> the limit's SI name and the report's unit (deg/s, deg/s^2, N m) -> SI
LIMITED = [
    ("joint_speed", "max_speed_rad_s", math.radians),
    ("joint_acceleration", "max_accel_rad_s2", math.radians),
    ("joint_torque", "max_torque_nm", float),
]


@pytest.mark.parametrize("check, key, si", LIMITED)
@pytest.mark.parametrize("device, leg_kw", [("orthosis-2014", ORTHOSIS_LEG_SI),
                                                ("llr-ro-2018", SIM_LEG_SI)])
def test_ten_percent_past_a_speed_acceleration_or_torque_limit_is_rejected(check, key, si, device,
                                                                          leg_kw):
    leg = make_leg(**leg_kw, device=device)
    ws = Workspace(leg)
    rep = validate(
        leg,
        CircleTrajectory(
            center_m=plan_circles(ws).largest.center_m,
            radius_m=plan_circles(ws).largest.radius_m * 0.9,
            period_s=8.0,
        ).sample(),
    )
    assert rep.valid
    c = rep.check(check)
    peak = c.worst
    # tighten that joint's limit so the same trajectory is 10 % past it ...
    tight = make_limits(leg.device, {f"{c.joint}_{key}": si(peak / 1.1)})
    bad = validate(leg, rep_samples(rep), tight)
    assert not bad.valid and check in bad.failed
    assert any(v.check == check and v.joint == c.joint for v in bad.violations)
    # ... and a hair above the peak it passes again
    ok = validate(leg, rep_samples(rep), make_limits(leg.device, {f"{c.joint}_{key}": si(peak * 1.001)}))
    assert ok.check(check).ok


def rep_samples(rep):
    from robot.plans.trajectory import Samples

    # rebuild the samples from the report's ankle positions (same times)
    traj = SampledTrajectory(rep.t_s, rep.p_m)
    s = traj.sample()
    return Samples(s.t_s, s.p_m, s.v_m_s, s.a_m_s2)


@pytest.mark.parametrize(
    "which", ["d2_max_mm", "screw_max_mm", "screw_min_mm", "d2_min_mm", "max_screw_speed"]
)
def test_ten_percent_past_an_actuator_stroke_or_speed_limit_is_rejected(which):
    leg = make_leg(**ORTHOSIS_LEG_SI)
    ws = Workspace(leg)
    big = plan_circles(ws).largest
    samples = CircleTrajectory(center_m=big.center_m, radius_m=big.radius_m, period_s=6.0).sample()
    rep = validate(leg, samples)
    assert rep.valid
    a = rep.actuators
    raw = _device_dict(get_device("orthosis-2014"))
    knee = raw["actuators"]["knee"]
    if which == "max_screw_speed":
        peak = max(np.abs(a["hip_screw_m_s"]).max(), np.abs(a["knee_screw_m_s"]).max()) * 1e3
        for j in ("hip", "knee"):
            raw["actuators"][j]["max_screw_speed_mm_s"] = {"value": peak / 1.1, "assumed": True}
        check = "actuator_speed"
    else:
        x = a["knee_d2_m"] if which.startswith("d2") else a["knee_screw_m"]
        if which.endswith("max_mm"):
            knee[which] = x.max() * 1e3 / 1.1
        else:
            knee[which] = x.min() * 1e3 * 1.1
        check = "actuator_stroke"
    dev = parse_device(raw)
    bad = validate(replace(leg, device=dev), samples, make_limits(dev), device=dev)
    assert not bad.valid and check in bad.failed
    assert any(v.check == check for v in bad.violations)


def _device_dict(dev):
    import json

    def plain(o):
        if hasattr(o, "items"):
            return {k: plain(v) for k, v in o.items()}
        if isinstance(o, (list, tuple)):
            return [plain(v) for v in o]
        return o

    return json.loads(json.dumps(plain(dev.raw)))


def test_joint_rates_and_accelerations_agree_with_finite_differences_of_ik():
    leg = make_leg(**SIM_LEG_SI, device="llr-ro-2018")
    ws = Workspace(leg)
    c = plan_circles(ws).largest
    traj = CircleTrajectory(center_m=c.center_m, radius_m=c.radius_m * 0.8, period_s=10.0)
    rep = validate(leg, traj.sample(1000))
    dt = rep.t_s[1] - rep.t_s[0]
    for q, qd, qdd in ((rep.hip_rad, rep.hip_rate, rep.hip_acc), (rep.knee_rad, rep.knee_rate, rep.knee_acc)):
        fd = np.gradient(q, dt)
        fdd = np.gradient(fd, dt)
        np.testing.assert_allclose(qd[5:-5], fd[5:-5], atol=1e-4)
        np.testing.assert_allclose(qdd[10:-10], fdd[10:-10], atol=5e-3)


def test_validator_torques_equal_a_per_sample_pinocchio_loop():
    import pinocchio as pin

    from robot.model import build_model

    leg = make_leg(**ORTHOSIS_LEG_SI)
    ws = Workspace(leg)
    c = plan_circles(ws).largest
    rep = validate(leg, CircleTrajectory(center_m=c.center_m, radius_m=c.radius_m, period_s=5.0).sample(20))
    model = build_model(leg)
    for i in range(0, len(rep.t_s), 7):
        q = np.array([rep.hip_rad[i], rep.knee_rad[i], 0.0])
        qd = np.array([rep.hip_rate[i], rep.knee_rate[i], 0.0])
        qdd = np.array([rep.hip_acc[i], rep.knee_acc[i], 0.0])
        tau = model.rnea(q, qd, qdd)
        np.testing.assert_allclose(rep.torque_nm[i], tau, atol=1e-8)
    assert pin.__version__


@pytest.mark.parametrize("name", ["I", "II", "III"])
@pytest.mark.parametrize("posture", ["sitting", "lying"])
def test_the_seed_001_subjects_validate_with_r12_110_mm_and_20_s_per_round(name, posture):
    leg = make_leg(**SUBJECTS[name], device="llr-ro-2018", posture=posture)
    ws = Workspace(leg)
    circles = plan_circles(ws, min_radius_m=0.110, radius_step_m=0.005).domains["O12"]
    c = next(c for c in circles if abs(c.radius_m - 0.110) < 1e-9)
    assert "S1" in c.touches
    rep = validate(leg, CircleTrajectory(center_m=c.center_m, radius_m=0.110, period_s=20.0).sample())
    assert rep.valid, [v.message for v in rep.violations]


def test_limits_are_the_devices_with_the_si_values_a_caller_gives():
    dev = get_device("orthosis-2014")
    lim = make_limits(dev, {"hip_max_speed_rad_s": math.radians(30)})
    assert lim.max_speed_rad_s["hip"] == math.radians(30)
    assert lim.max_speed_rad_s["knee"] == dev.joint("knee").max_speed_rad_s.value
    with pytest.raises(InputError) as e:
        make_limits(dev, {"hip_max_speed_dps": 10})
    assert e.value.field == "hip_max_speed_dps"


def test_an_unreachable_sample_is_named_with_its_position():
    leg = make_leg(**SIM_LEG_SI, device="llr-ro-2018")
    p = np.array([[0.5, 0.1], [2.0, 0.0], [0.5, 0.1]])
    rep = validate(leg, SampledTrajectory(np.array([0.0, 1.0, 2.0]), p).sample())
    assert not rep.check("workspace").ok
    assert any("beyond the leg's reach" in v.message for v in rep.violations)


def test_a_jump_between_samples_fails_continuity():
    leg = make_leg(**SIM_LEG_SI, device="llr-ro-2018")
    h, k = np.radians([40.0, 40.0, 41.5]), np.radians([-60.0, -60.0, -60.0])
    p = forward_kinematics(leg, h, k)
    rep = validate(leg, SampledTrajectory(np.array([0.0, 10.0, 10.01]), p).sample())
    assert not rep.check("continuity").ok


def test_the_api_validates_over_http(live_server):
    """(Timeouts of 120 s: not a latency test; a server whose compiled passes are not in
    numba's cache yet compiles them in its first validation, over 10 s on a loaded machine.)"""
    import httpx

    c = httpx.post(
        live_server + "/api/plans/circles", json={"leg": SIM_LEG, "device": "llr-ro-2018"}, timeout=120
    ).json()["largest"]
    body = {
        "leg": SIM_LEG,
        "device": "llr-ro-2018",
        "trajectory": {
            "kind": "circle",
            "center_mm": c["center_mm"],
            "radius_mm": c["radius_mm"],
            "period_s": 20,
        },
    }
    r = httpx.post(live_server + "/api/validate", json=body, timeout=120)
    assert r.status_code == 200 and r.json()["valid"]
    names = {ch["name"] for ch in r.json()["checks"]}
    assert {"workspace", "joint_speed", "joint_acceleration", "actuator_stroke", "joint_torque"} <= names
    fast = dict(body, trajectory=dict(body["trajectory"], period_s=1.0))
    r = httpx.post(live_server + "/api/validate", json=fast, timeout=120)
    assert r.status_code == 200 and not r.json()["valid"]
    assert r.json()["violations"][0]["message"]


BAD_TRAJ = [
    (
        {"kind": "circle", "center_mm": [500, 100], "radius_mm": -5, "period_s": 10},
        "trajectory.radius_mm",
    ),
    (
        {"kind": "circle", "center_mm": [500, 100], "radius_mm": 50, "period_s": 0},
        "trajectory.period_s",
    ),
    (
        {"kind": "line", "start_mm": [500, 100], "end_mm": [550, 100], "duration_s": -1},
        "trajectory.duration_s",
    ),
    (
        {"kind": "samples", "t_s": [0, 1, 1], "points_mm": [[500, 100], [501, 100], [502, 100]]},
        "trajectory.t_s[2]",
    ),
    (
        {"kind": "samples", "t_s": [0, 1], "points_mm": [[500, 100], [501, 100], [502, 100]]},
        "trajectory.points_mm",
    ),
    ({"kind": "freeform", "waypoints_mm": [[500, 100]], "duration_s": 5}, "trajectory.waypoints_mm"),
    ({"kind": "spiral", "duration_s": 5}, "trajectory"),
    (
        {"kind": "circle", "center_mm": [500, float("nan")], "radius_mm": 50, "period_s": 10},
        "trajectory.center_mm[1]",
    ),
]


@pytest.mark.parametrize("traj, field", BAD_TRAJ, ids=[b[1] + str(i) for i, b in enumerate(BAD_TRAJ)])
def test_bad_trajectories_get_422_naming_the_field(client, traj, field):
    import json

    body = json.dumps({"leg": SIM_LEG, "device": "llr-ro-2018", "trajectory": traj}, allow_nan=True)
    r = client.post("/api/validate", content=body, headers={"content-type": "application/json"})
    assert r.status_code == 422, r.text
    fields = [d["field"] for d in r.json()["detail"]]
    assert any(f.startswith(field) for f in fields), fields


def test_where_the_leg_cannot_reach_speeds_and_torques_fail_as_unchecked_not_as_numbers():
    """A circle partly out of reach: speed, acceleration and torque cannot be computed
    there.  They fail (nothing unverified passes), and they say why, with no number."""
    leg = make_leg(**SIM_LEG_SI, device="llr-ro-2018")
    big = plan_circles(Workspace(leg)).largest
    rep = validate(leg, CircleTrajectory(big.center_m, big.radius_m + 0.03, 20.0).sample())
    assert not rep.check("workspace").ok
    unreachable = ~np.isfinite(rep.hip_rad)
    assert unreachable.any() and not unreachable.all()
    for name in ("joint_speed", "joint_acceleration", "joint_torque"):
        c = rep.check(name)
        assert not c.ok and "cannot be checked" in c.summary, (name, c.summary)
        vs = [v for v in rep.violations if v.check == name]
        assert vs and all("inf" not in v.message for v in vs)
        unchecked = [v for v in vs if v.value is None]
        assert unchecked and all("cannot be checked" in v.message for v in unchecked)
        assert all(unreachable[v.index] for v in unchecked)
    # the peak is that of the reachable samples: a number, not infinity
    sp = rep.check("joint_speed")
    assert sp.worst is not None and math.isfinite(sp.worst)


def test_a_tightened_limit_is_the_patients_not_an_assumed_device_value():
    leg = make_leg(**SIM_LEG_SI, device="llr-ro-2018")
    traj = slow_circle(plan_circles(Workspace(leg)).largest, 8.0)
    dev = validate(leg, traj.sample())
    assert dev.check("joint_speed").assumed  # llr-ro-2018's speeds are not published
    mine = validate(leg, traj.sample(), make_limits(leg.device, {
        "hip_max_speed_rad_s": math.radians(10.0), "knee_max_speed_rad_s": math.radians(10.0)}))
    c = mine.check("joint_speed")
    assert not c.ok and not c.assumed and "assumed" not in c.summary
    assert c.limit == pytest.approx(10.0)
    same = validate(leg, traj.sample(),
                    make_limits(leg.device, {"hip_max_speed_rad_s": math.radians(60.0)}))
    assert same.check("joint_speed").assumed  # equal to the device's: still its assumed value
