"""The trace value, its compact encoding, and the tracking summary."""

from __future__ import annotations

import numpy as np
import pytest

from robot.demos import seed001_demo
from robot.leg import forward_kinematics
from robot.runs import prepare, simulate
from robot.tracking import RESOLUTION, Trace, summarize


@pytest.fixture(scope="module")
def run():
    d = seed001_demo(3)
    return d, simulate(d.leg, prepare(d.leg, d.trajectory))


def test_a_simulated_trace_encodes_and_decodes_bit_for_bit(run):
    _, res = run
    data = res.trace.encode()
    back = Trace.decode(data)
    assert back.equals(res.trace) and back == res.trace
    assert len(data) < 0.15 * len(res.trace) * 21 * 8  # far below raw float64


def test_values_are_held_on_the_stated_resolution_grid(run):
    _, res = run
    for name, res_ in RESOLUTION.items():
        a = getattr(res.trace, name) / res_
        assert np.all(np.abs(a - np.round(a)) < 1e-6)


def test_end_points_are_the_forward_kinematics_of_the_angles(run):
    d, res = run
    tr = res.trace
    p = forward_kinematics(d.leg, tr.measured_q_rad[:, 0], tr.measured_q_rad[:, 1])
    # angles and points each on their grid: the points within a grid step and the
    # angle grid's lever (0.5e-5 rad x (l1 + l2) x 2 joints)
    tol = RESOLUTION["measured_p_m"] + 2 * 0.5 * RESOLUTION["measured_q_rad"] * (
        d.leg.thigh_m + d.leg.shank_m)
    np.testing.assert_allclose(tr.measured_p_m, p, atol=tol, rtol=0)


@pytest.mark.parametrize("n", [0, 1, 2, 3])
def test_short_traces_round_trip(n):
    rng = np.random.default_rng(n)
    cols = dict(t_s=np.arange(n) * 0.01, planned_q_rad=rng.normal(size=(n, 3)),
                measured_q_rad=rng.normal(size=(n, 3)), planned_qd_rad_s=rng.normal(size=(n, 3)),
                measured_qd_rad_s=rng.normal(size=(n, 3)), effort_nm=rng.normal(size=(n, 3)) * 50,
                planned_p_m=rng.normal(size=(n, 2)), measured_p_m=rng.normal(size=(n, 2)))
    tr = Trace(**cols)
    assert Trace.decode(tr.encode()) == tr


def test_wide_jumps_use_wider_integers_and_still_round_trip():
    n = 50
    t = np.arange(n) * 0.01
    q = np.zeros((n, 3))
    q[::7, 0] = 1e4  # second differences of 2e9 units: past int32
    tr = Trace(t, q, q, q, q, q, q[:, :2], q[:, :2])
    assert Trace.decode(tr.encode()) == tr


def test_decode_refuses_what_is_not_a_trace(run):
    _, res = run
    data = res.trace.encode()
    for bad in (b"", b"XXXX" + data[4:], data[:-10], data[:16] + b"garbage"):
        with pytest.raises(ValueError):
            Trace.decode(bad)


def test_an_hour_at_100_hz_encodes_to_a_few_mb():
    # an hour of smooth planned motion, measured with a tracking error, encoder
    # quantisation and velocity and effort noise (noisier than the simulator's)
    rng = np.random.default_rng(0)
    n = 360_000
    t = np.arange(n) * 0.01

    def smooth(k):
        f = rng.uniform(0.02, 0.3, (k, 3))
        ph = rng.uniform(0, 6, (k, 3))
        a = rng.uniform(0.1, 0.6, (k, 3))
        return sum(a[i] * np.sin(2 * np.pi * f[i] * t[:, None] + ph[i]) for i in range(k))

    pq = smooth(3)
    res = 2 * np.pi / 2**17
    mq = np.round((pq + 0.002 * smooth(2) + rng.normal(0, 3e-5, (n, 3))) / res) * res
    pv = np.gradient(pq, 0.01, axis=0)
    tr = Trace(t, pq, mq, pv, pv + rng.normal(0, 0.01, (n, 3)),
               30 * smooth(2) + rng.normal(0, 0.3, (n, 3)), pq[:, :2] * 0.5, mq[:, :2] * 0.5)
    data = tr.encode()
    assert len(data) < 8e6  # raw float64 would be 58 MB
    assert Trace.decode(data) == tr


def test_the_summary_reports_max_and_rms_errors_and_end_point_errors(run):
    _, res = run
    tr = res.trace
    s = summarize(tr, res.outcome)
    e = tr.planned_q_rad[:, 1] - tr.measured_q_rad[:, 1]
    assert s.joints["knee"].max_abs_rad == pytest.approx(np.abs(e).max())
    assert s.joints["knee"].rms_rad == pytest.approx(np.sqrt(np.mean(e**2)))
    dx = np.abs(tr.measured_p_m[:, 0] - tr.planned_p_m[:, 0]).max()
    assert s.endpoint_x_max_abs_m == pytest.approx(dx)
    assert s.ended == "completed" and s.repetitions_done == 1
    assert s.to_dict()["joints"]["hip"]["max_abs_rad"] == s.joints["hip"].max_abs_rad


def test_flushed_pieces_concatenate_to_the_whole_trace():
    from robot.links import RuntimeGuard, SimLink
    from robot.tracking import TraceRecorder

    d = seed001_demo(2)
    jt = prepare(d.leg, d.trajectory)
    link = SimLink(d.leg, pacing="manual", initial_q=jt.start_rad)
    link.connect()
    link.attach_guard(RuntimeGuard(link.limits))
    rec = TraceRecorder(d.leg)
    link.add_sink(rec)
    rid = link.execute(jt)
    pieces = []
    for _ in range(5):
        link.advance(3.0)
        pieces.append(Trace.decode(rec.flush().encode()))
    link.run_until_ended(rid)
    pieces.append(rec.flush())
    whole = rec.trace()
    assert Trace.concat(pieces) == whole
    assert whole.t_s[0] == 0.0 and len(whole) == 2201
