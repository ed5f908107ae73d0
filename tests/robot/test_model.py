"""The pinocchio leg model and the closed-form inverse dynamics (robot.model)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pinocchio as pin
import pytest

from robot.anthropometry import DE_LEVA_1996, segment_inertials
from robot.devices import get_device
from robot.errors import InputError
from robot.leg import forward_kinematics, knee_position, make_leg
from robot.model import (
    FRAME_NAMES,
    GRAVITY_M_S2,
    LinkInertial,
    PlanarChain,
    ankle_jacobian,
    build_model,
    inverse_dynamics,
    inverse_dynamics_hip_knee,
    planar_chain,
    singularity_margin,
)


def random_leg(rng: np.random.Generator, device: str = "orthosis-2014"):
    dev = get_device(device)
    return make_leg(
        thigh_m=float(rng.uniform(*dev.thigh_range_m)),
        shank_m=float(rng.uniform(*dev.shank_range_m)),
        hip_min_rad=0.0, hip_max_rad=math.radians(60.0),
        knee_min_rad=math.radians(-110.0), knee_max_rad=math.radians(-10.0),
        body_mass_kg=float(rng.uniform(40.0, 120.0)),
        side=str(rng.choice(["left", "right"])),
        device=device,
    )


def random_states(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    q = rng.uniform(-math.pi, math.pi, (n, 3))
    qd = rng.normal(0.0, 2.0, (n, 3))
    qdd = rng.normal(0.0, 10.0, (n, 3))
    return q, qd, qdd


@pytest.fixture(params=["orthosis-2014", "llr-ro-2018"])
def legs(request):
    rng = np.random.default_rng({"orthosis-2014": 101, "llr-ro-2018": 202}[request.param])
    return [random_leg(rng, request.param) for _ in range(4)]


# -- kinematics ------------------------------------------------------------------------

def test_frame_placements_put_hip_knee_and_ankle_where_forward_kinematics_does(legs):
    rng = np.random.default_rng(1)
    for leg in legs:
        model = build_model(leg, lateral_m=0.12)
        y0 = 0.12 if leg.side == "left" else -0.12
        for q in rng.uniform(-math.pi, math.pi, (20, 3)):
            frames = model.frame_placements(q)
            ankle = forward_kinematics(leg, q[0], q[1])
            knee = knee_position(leg, q[0])
            np.testing.assert_allclose(frames["hip"][:3, 3], [0.0, y0, 0.0], atol=1e-14)
            np.testing.assert_allclose(frames["knee"][:3, 3], [knee[0], y0, knee[1]], atol=1e-13)
            np.testing.assert_allclose(frames["ankle"][:3, 3], [ankle[0], y0, ankle[1]],
                                       atol=1e-13)
            np.testing.assert_allclose(model.ankle_position(q), frames["ankle"][:3, 3], atol=1e-15)
            assert set(frames) == set(FRAME_NAMES)
            for h in frames.values():
                r = h[:3, :3]
                np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-13)
                np.testing.assert_allclose(h[3], [0, 0, 0, 1])


def test_the_toe_lies_along_the_shank_turned_by_ninety_degrees_plus_the_ankle_angle():
    leg = random_leg(np.random.default_rng(2))
    model = build_model(leg)
    chain = model.chain
    for q in np.random.default_rng(3).uniform(-2.0, 2.0, (10, 3)):
        frames = model.frame_placements(q)
        foot_dir = q[0] + q[1] + math.pi / 2 + q[2]
        ankle = forward_kinematics(leg, q[0], q[1])
        toe = ankle + chain.toe_m * np.array([math.cos(foot_dir), math.sin(foot_dir)])
        np.testing.assert_allclose(frames["toe"][[0, 2], 3], toe, atol=1e-13)
        np.testing.assert_allclose(frames["foot"][[0, 2], 0],
                                   [math.cos(foot_dir), math.sin(foot_dir)], atol=1e-13)


def test_raising_the_thigh_moves_the_knee_up_and_dorsiflexion_lifts_the_toes():
    model = build_model(random_leg(np.random.default_rng(4)))
    up = model.frame_placements([0.3, 0.0, 0.0])
    assert up["knee"][2, 3] > 0.0
    hanging = model.frame_placements([0.0, -math.pi / 2, 0.0])
    assert hanging["toe"][0, 3] > hanging["ankle"][0, 3]  # toes forward at ankle 0
    assert hanging["toe"][2, 3] == pytest.approx(hanging["ankle"][2, 3], abs=1e-12)
    flexed = model.frame_placements([0.0, -math.pi / 2, 0.3])
    assert flexed["toe"][2, 3] > hanging["toe"][2, 3]


def test_the_jacobian_matches_finite_differences_of_forward_kinematics(legs):
    rng = np.random.default_rng(5)
    h = 1e-6
    for leg in legs:
        model = build_model(leg)
        for q in rng.uniform(-math.pi, math.pi, (10, 3)):
            jac = model.jacobian(q)
            fd = np.empty((2, 2))
            for j in range(2):
                dq = np.zeros(2)
                dq[j] = h
                fd[:, j] = (forward_kinematics(leg, *(q[:2] + dq))
                            - forward_kinematics(leg, *(q[:2] - dq))) / (2 * h)
            np.testing.assert_allclose(jac.matrix, fd, atol=1e-8)
            np.testing.assert_allclose(ankle_jacobian(leg, q[0], q[1]), jac.matrix, atol=1e-14)
            assert jac.det_m2 == pytest.approx(leg.thigh_m * leg.shank_m * math.sin(q[1]),
                                               abs=1e-14)
            assert jac.margin == pytest.approx(abs(math.sin(q[1])), abs=1e-13)
            assert singularity_margin(q[1]) == pytest.approx(jac.margin, abs=1e-13)


def test_the_singularity_margin_is_zero_with_the_knee_straight_and_one_at_ninety_degrees():
    model = build_model(random_leg(np.random.default_rng(6)))
    assert model.jacobian([0.4, 0.0, 0.0]).margin == pytest.approx(0.0, abs=1e-15)
    assert model.jacobian([0.4, -math.pi / 2, 0.0]).margin == pytest.approx(1.0, abs=1e-15)


# -- dynamics: closed form vs pinocchio -------------------------------------------------

def test_closed_form_inverse_dynamics_equals_pinocchio_rnea(legs):
    rng = np.random.default_rng(7)
    for leg in legs:
        q, qd, qdd = random_states(rng, 200)
        tau = inverse_dynamics(leg, q, qd, qdd)
        ref = build_model(leg).rnea(q, qd, qdd)
        np.testing.assert_allclose(tau, ref, rtol=0, atol=1e-9)


def test_closed_form_equals_rnea_for_every_de_leva_column():
    leg = random_leg(np.random.default_rng(8))
    q, qd, qdd = random_states(np.random.default_rng(9), 50)
    for sex in ("male", "female", "mean"):
        tau = inverse_dynamics(leg, q, qd, qdd, sex=sex)
        np.testing.assert_allclose(tau, build_model(leg, sex=sex).rnea(q, qd, qdd), atol=1e-9)


def test_the_hip_knee_convenience_equals_the_full_model_with_the_ankle_held_at_zero():
    leg = random_leg(np.random.default_rng(10))
    q, qd, qdd = random_states(np.random.default_rng(11), 100)
    for a in (q, qd, qdd):
        a[:, 2] = 0.0
    tau = inverse_dynamics_hip_knee(leg, q[:, :2], qd[:, :2], qdd[:, :2])
    assert tau.shape == (100, 3)
    np.testing.assert_allclose(tau, inverse_dynamics(leg, q, qd, qdd), atol=1e-12)
    np.testing.assert_allclose(tau, build_model(leg).rnea(q, qd, qdd), atol=1e-9)


def test_inverse_dynamics_takes_one_sample_and_writes_into_out():
    leg = random_leg(np.random.default_rng(12))
    q, qd, qdd = random_states(np.random.default_rng(13), 3)
    one = inverse_dynamics(leg, q[1], qd[1], qdd[1])
    assert one.shape == (3,)
    out = np.zeros((3, 3))
    res = inverse_dynamics(leg, q, qd, qdd, out=out)
    assert res is out
    np.testing.assert_allclose(out[1], one, atol=1e-15)
    np.testing.assert_allclose(build_model(leg).rnea(q[1], qd[1], qdd[1]), one, atol=1e-9)


def test_inverse_dynamics_spans_many_chunks_without_seams():
    leg = random_leg(np.random.default_rng(14))
    q, qd, qdd = random_states(np.random.default_rng(15), 20_001)
    tau = inverse_dynamics(leg, q, qd, qdd)
    idx = np.r_[0, 8191, 8192, 8193, 16384, 20_000]
    np.testing.assert_allclose(tau[idx], build_model(leg).rnea(q[idx], qd[idx], qdd[idx]),
                               atol=1e-9)


def test_wrong_shapes_are_refused_with_an_input_error():
    leg = random_leg(np.random.default_rng(16))
    with pytest.raises(InputError) as e:
        inverse_dynamics(leg, np.zeros((4, 2)), np.zeros((4, 2)), np.zeros((4, 2)))
    assert e.value.field == "q"
    with pytest.raises(InputError):
        inverse_dynamics(leg, np.zeros((4, 3)), np.zeros((5, 3)), np.zeros((4, 3)))
    with pytest.raises(InputError):
        build_model(leg).frame_placements([0.1, 0.2, 0.3, 0.4])


# -- dynamics: an independent Lagrangian --------------------------------------------------

def _perp(v: np.ndarray) -> np.ndarray:
    return np.array([-v[1], v[0]])


def _rot(a: float, v) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])


def lagrangian(chain: PlanarChain, q, qd) -> float:
    """T - V of the planar chain, from the geometry alone (no closed-form constants)."""
    angles = [q[0], q[0] + q[1], q[0] + q[1] + q[2] + math.pi / 2]  # foot: +90 deg
    rates = [qd[0], qd[0] + qd[1], qd[0] + qd[1] + qd[2]]
    bones = [chain.thigh_m, chain.shank_m]
    t = v = 0.0
    origin = np.zeros(2)
    origin_vel = np.zeros(2)
    for k, link in enumerate(chain.links):
        r = _rot(angles[k], link.com_m)
        com = origin + r
        vel = origin_vel + rates[k] * _perp(r)
        t += 0.5 * link.mass_kg * vel @ vel + 0.5 * link.sagittal_inertia_kg_m2 * rates[k] ** 2
        v += link.mass_kg * chain.gravity_m_s2 * com[1]
        if k < 2:
            bone = bones[k] * np.array([math.cos(angles[k]), math.sin(angles[k])])
            origin = origin + bone
            origin_vel = origin_vel + rates[k] * _perp(bone)
    return t - v


def lagrange_torques(chain: PlanarChain, q, qd, qdd) -> np.ndarray:
    """d/dt dL/dqd - dL/dq by finite differences of :func:`lagrangian`."""
    q, qd, qdd = (np.asarray(x, dtype=float) for x in (q, qd, qdd))

    def momentum(qq, vv):  # L is quadratic in qd: a unit central difference is exact
        return np.array([(lagrangian(chain, qq, vv + e) - lagrangian(chain, qq, vv - e)) / 2.0
                         for e in np.eye(3)])

    def along(t):  # the motion through (q, qd, qdd) at time t
        return momentum(q + qd * t + 0.5 * qdd * t * t, qd + qdd * t)

    h = 3e-4
    dpdt = (-along(2 * h) + 8 * along(h) - 8 * along(-h) + along(-2 * h)) / (12 * h)
    dldq = np.empty(3)
    for i, e in enumerate(np.eye(3) * h):
        dldq[i] = (-lagrangian(chain, q + 2 * e, qd) + 8 * lagrangian(chain, q + e, qd)
                   - 8 * lagrangian(chain, q - e, qd) + lagrangian(chain, q - 2 * e, qd)) / (12 * h)
    return dpdt - dldq


def random_chain(rng: np.random.Generator) -> PlanarChain:
    """A chain with centres of mass off the link axes, to exercise every term."""
    links = []
    for name in ("thigh", "shank", "foot"):
        i = rng.uniform(0.01, 0.2)
        links.append(LinkInertial(
            name=name, mass_kg=float(rng.uniform(1.0, 12.0)),
            com_m=(float(rng.uniform(-0.05, 0.3)), float(rng.uniform(-0.05, 0.05))),
            inertia_kg_m2=((i / 5, 0.0, 0.0), (0.0, i, 0.0), (0.0, 0.0, i)),
        ))
    return PlanarChain(thigh_m=float(rng.uniform(0.3, 0.55)), shank_m=float(rng.uniform(0.3, 0.45)),
                       links=tuple(links), heel_m=-0.05, toe_m=0.2)


def test_closed_form_equals_the_lagrangian_of_the_leg_energy(legs):
    rng = np.random.default_rng(17)
    for leg in legs:
        chain = planar_chain(leg)
        q, qd, qdd = random_states(rng, 5)
        tau = inverse_dynamics(leg, q, qd, qdd)
        for i in range(5):
            np.testing.assert_allclose(tau[i], lagrange_torques(chain, q[i], qd[i], qdd[i]),
                                       atol=1e-8)


def test_closed_form_equals_the_lagrangian_with_centres_of_mass_off_the_link_axes():
    rng = np.random.default_rng(18)
    for _ in range(5):
        chain = random_chain(rng)
        q, qd, qdd = random_states(rng, 4)
        tau = inverse_dynamics(chain, q, qd, qdd)
        for i in range(4):
            np.testing.assert_allclose(tau[i], lagrange_torques(chain, q[i], qd[i], qdd[i]),
                                       atol=1e-8)


def test_holding_the_leg_still_needs_the_sum_of_m_g_x_com():
    """Hip 0 (thigh forward), knee -90 (shank down), ankle 0 (foot forward), at rest."""
    leg = make_leg(thigh_m=0.35, shank_m=0.4, hip_min_rad=0.0, hip_max_rad=math.radians(70),
                   knee_min_rad=math.radians(-130), knee_max_rad=math.radians(-10), body_mass_kg=80)
    segs = segment_inertials(leg)
    links = get_device(leg.device_id).links
    m_th, m_sh, m_ft = (links[f"{s}_mass_kg"].value for s in ("thigh", "shank", "foot"))
    l1 = leg.thigh_m
    plate = 0.5 * (segs.foot.start_m + segs.foot.end_m)
    # x of every mass: thigh along +x, shank straight down from the knee, foot forward
    x_thigh = [(segs.thigh.mass_kg, segs.thigh.com_m), (m_th, l1 / 2)]
    x_shank = [(segs.shank.mass_kg, l1), (m_sh, l1)]
    x_foot = [(segs.foot.mass_kg, l1 + segs.foot.com_m), (m_ft, l1 + plate)]
    g = GRAVITY_M_S2
    hip = g * sum(m * x for m, x in x_thigh + x_shank + x_foot)
    knee = g * sum(m * (x - l1) for m, x in x_shank + x_foot)
    ankle = g * sum(m * (x - l1) for m, x in x_foot)
    q = np.array([0.0, -math.pi / 2, 0.0])
    tau = inverse_dynamics(leg, q, np.zeros(3), np.zeros(3))
    np.testing.assert_allclose(tau, [hip, knee, ankle], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(build_model(leg).rnea(q, np.zeros(3), np.zeros(3)), tau, atol=1e-9)
    assert hip > 0 and knee > 0  # lifting against gravity is counter-clockwise


# -- URDF ------------------------------------------------------------------------------

def test_the_urdf_parses_back_into_the_same_model(legs):
    rng = np.random.default_rng(19)
    for leg in legs:
        ours = build_model(leg, lateral_m=0.1)
        parsed = pin.buildModelFromXML(ours.to_urdf())
        m = ours.model
        assert parsed.nq == m.nq == 3
        assert list(parsed.names) == list(m.names) == ["universe", "hip", "knee", "ankle"]
        for j in range(1, 4):
            assert parsed.jointPlacements[j].isApprox(m.jointPlacements[j], 1e-14)
            np.testing.assert_allclose(parsed.inertias[j].toDynamicParameters(),
                                       m.inertias[j].toDynamicParameters(), atol=1e-14)
        for attr in ("lowerPositionLimit", "upperPositionLimit", "velocityLimit"):
            np.testing.assert_allclose(getattr(parsed, attr), getattr(m, attr), atol=1e-14)
        np.testing.assert_allclose(parsed.effortLimit, m.effortLimit)
        data = parsed.createData()
        q, qd, qdd = random_states(rng, 10)
        for i in range(10):
            np.testing.assert_allclose(pin.rnea(parsed, data, q[i], qd[i], qdd[i]),
                                       ours.rnea(q[i], qd[i], qdd[i]), atol=1e-10)
            pin.framesForwardKinematics(parsed, data, q[i])
            frames = ours.frame_placements(q[i])
            for name in FRAME_NAMES:
                np.testing.assert_allclose(data.oMf[parsed.getFrameId(name)].homogeneous,
                                           frames[name], atol=1e-13)


def test_the_urdf_without_visuals_has_no_geometry():
    urdf = build_model(random_leg(np.random.default_rng(20))).to_urdf(visuals=False)
    assert "<visual>" not in urdf and "<inertial>" in urdf
    pin.buildModelFromXML(urdf)


# -- anthropometry and model wiring ------------------------------------------------------

def test_segments_follow_de_leva_table_4_for_a_75_kg_man():
    leg = make_leg(thigh_m=0.38, shank_m=0.4, hip_min_rad=0.0, hip_max_rad=math.radians(70),
                   knee_min_rad=math.radians(-130), knee_max_rad=math.radians(-10), body_mass_kg=75)
    s = segment_inertials(leg)
    assert s.thigh.mass_kg == pytest.approx(0.1416 * 75)
    assert s.shank.mass_kg == pytest.approx(0.0433 * 75)
    assert s.foot.mass_kg == pytest.approx(0.0137 * 75)
    assert s.thigh.com_m == pytest.approx(0.4095 * 0.38)
    assert s.shank.com_m == pytest.approx(0.4459 * 0.4)
    assert s.thigh.inertia_kg_m2 == pytest.approx(0.1416 * 75 * (0.329 * 0.38) ** 2)
    foot = 0.4 * 258.1 / 434.0
    assert s.foot.length_m == pytest.approx(foot)
    assert s.foot.end_m - s.foot.start_m == pytest.approx(foot)
    assert s.foot.com_m == pytest.approx(s.foot.start_m + 0.4415 * foot)
    assert s.foot.start_m < 0.0 < s.foot.com_m < s.foot.end_m
    mean = DE_LEVA_1996["mean"]["thigh"]
    assert mean.mass == pytest.approx((0.1416 + 0.1478) / 2)


def test_an_unknown_sex_is_refused_with_an_input_error():
    leg = random_leg(np.random.default_rng(21))
    with pytest.raises(InputError) as e:
        segment_inertials(leg, sex="other")
    assert e.value.field == "sex"


def test_each_link_carries_the_patient_segment_plus_the_orthosis_link():
    leg = random_leg(np.random.default_rng(22))
    segs = segment_inertials(leg)
    links = get_device(leg.device_id).links
    chain = planar_chain(leg)
    for seg, link in zip(segs, chain.links, strict=True):
        m_o = links[f"{seg.name}_mass_kg"].value
        assert link.mass_kg == pytest.approx(seg.mass_kg + m_o)
        mid = 0.5 * (seg.start_m + seg.end_m)
        assert link.com_m[0] == pytest.approx((seg.mass_kg * seg.com_m + m_o * mid) / link.mass_kg)
        assert link.com_m[1] == 0.0
    assert sum(i.mass for i in build_model(leg).model.inertias) == pytest.approx(chain.total_mass_kg)


def test_build_model_is_cached_per_leg_and_the_left_leg_sits_at_positive_y():
    rng = np.random.default_rng(23)
    leg = random_leg(rng)
    assert build_model(leg) is build_model(leg)
    left, right = dataclasses.replace(leg, side="left"), dataclasses.replace(leg, side="right")
    q = [0.2, -0.5, 0.1]
    assert build_model(left, lateral_m=0.15).frame_placements(q)["toe"][1, 3] == pytest.approx(0.15)
    assert build_model(right, lateral_m=0.15).frame_placements(q)["toe"][1, 3] == pytest.approx(-0.15)
