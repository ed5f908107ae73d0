"""Seed 003: the mean index's r choice made explicit (three readings as numbers, against the
published 0.7283) and Fig. 7's sensitivity (where the paper's claims hold, where not)."""

from __future__ import annotations

import numpy as np
import pytest

from robot.ankle import (
    LAMBDA_BOUNDS,
    TABLE2_LAMBDAS,
    TABLE2_MEAN_INDEX,
    feasible_r_range,
    make_design,
    mean_index,
)
from robot.design.ankle import (
    FIG7_LITTLE_EFFECT,
    sensitivity,
)
from robot.errors import InputError

pytestmark = pytest.mark.xdist_group("ankle_seed003")

TABLE2 = make_design(TABLE2_LAMBDAS)
LO, HI = feasible_r_range(TABLE2)


def test_the_three_readings_of_the_mean_index_as_numbers():
    """Middle of eq. 9's r range 0.7295 (+0.16 % over the paper), averaged over the range
    0.7137 (-2.0 %), fixed r from 0.735 at the bottom of the range to 0.57 at its top."""
    mid = mean_index(TABLE2, r="mid")
    avg = mean_index(TABLE2, r="range")
    bottom = mean_index(TABLE2, r=LO + 0.01)
    top = mean_index(TABLE2, r=HI - 0.01)
    print(f"k-bar: middle {mid:.4f}, average {avg:.4f}, r = {LO + 0.01:.3f}: {bottom:.4f}, "
          f"r = {HI - 0.01:.3f}: {top:.4f}; paper {TABLE2_MEAN_INDEX}")
    assert mid == pytest.approx(0.72947, abs=2e-4)
    assert avg == pytest.approx(0.71369, abs=5e-4)
    assert bottom == pytest.approx(0.7351, abs=1e-3)
    assert top == pytest.approx(0.5704, abs=1e-3)
    # only the middle reading reproduces Table 2's 0.7283 (to 0.3 %)
    assert abs(mid - TABLE2_MEAN_INDEX) < 0.003
    assert abs(avg - TABLE2_MEAN_INDEX) > 0.01
    assert abs(top - TABLE2_MEAN_INDEX) > 0.1


def test_the_average_reading_is_the_integral_of_the_fixed_r_readings_over_the_range():
    """Independent of the 'range' code path: Simpson's rule over 9 fixed-r means (the
    k-bar(r) curve is smooth inside eq. 9's range) against the 8-cell midpoint average."""
    r = np.linspace(LO + 1e-6, HI - 1e-6, 9)
    k = np.array([mean_index(TABLE2, r=float(x), n_psi=20, n_theta=40) for x in r])
    h = r[1] - r[0]
    simpson = h / 3 * (k[0] + 4 * k[1:-1:2].sum() + 2 * k[2:-1:2].sum() + k[-1]) / (r[-1] - r[0])
    avg = mean_index(TABLE2, r="range", n_psi=20, n_theta=40, n_r=8)
    assert avg == pytest.approx(simpson, abs=2e-3)
    assert np.all(np.diff(k[2:]) < 0)  # past the bottom of the range, k-bar falls with r


def test_a_fixed_r_outside_eq_9s_range_is_refused_naming_r():
    with pytest.raises(InputError) as err:
        mean_index(TABLE2, r=HI + 0.1)
    assert err.value.field == "r"


# -- Fig. 7 ---------------------------------------------------------------------------------

CURVES = {}


def curve(i):
    if i not in CURVES:
        CURVES[i] = sensitivity(i)
    return CURVES[i]


@pytest.mark.parametrize("i", [1, 3, 4, 5])
def test_fig_7s_monotone_trends_hold_for_lambda_1_3_4_5(i):
    c = curve(i)
    print(f"lambda{i}: {c.trend} (paper: {c.paper_trend}), span {c.span:.4f}")
    assert c.holds, (c.trend, c.mean_index)
    assert c.span > 0.04
    # the curve passes through Table 2's own value: the end nearest Table 2 is within the
    # grid's error of the middle reading
    j = int(np.argmin(np.abs(np.array(c.values) - TABLE2_LAMBDAS[i - 1])))
    if abs(c.values[j] - TABLE2_LAMBDAS[i - 1]) < 0.01:
        assert c.mean_index[j] == pytest.approx(mean_index(TABLE2), abs=3e-3)


def test_lambda_2_and_6_have_little_effect_but_are_not_monotonic_as_fig_7_says():
    spans = {i: curve(i).span for i in range(1, 7)}
    for i in FIG7_LITTLE_EFFECT:
        assert curve(i).trend == "not monotonic"
        assert not curve(i).holds
        assert spans[i] < 0.1 * min(spans[j] for j in (1, 3, 4, 5))
    # not an artefact of the 20 x 40 grid: at the converged 40 x 80 grid lambda2's curve
    # dips from its lower bound before it rises, and lambda6's falls at its upper bound
    def k(i, v):
        lam = list(TABLE2_LAMBDAS)
        lam[i - 1] = v
        return mean_index(make_design(lam))
    assert k(2, 0.5) > k(2, 0.75) + 5e-5 and k(2, 1.5) > k(2, 0.75)
    assert k(6, 1.75) > k(6, 2.0) + 1e-4


def test_sensitivity_refuses_a_bad_lambda_index_or_point_count():
    for kw, field in (({"index": 7}, "lambda_index"), ({"index": 1, "n": 1}, "n_points")):
        with pytest.raises(InputError) as err:
            sensitivity(**kw)
        assert err.value.field == field


def test_sensitivity_marks_a_design_that_cannot_cover_the_workspace_as_no_value():
    # the test_ankle design that cannot cover the box, with lambda4 = 5 instead of 6: from
    # lambda4 = 5.5 up, eq. 9's lower r end passes its upper end (4.57 > 4.30)
    base = [0.5, 1.5, 3.0, 5.0, 4.0, 1.5]
    c = sensitivity(4, n=3, base=base, n_psi=4, n_theta=8)
    assert c.values == LAMBDA_BOUNDS[3][:1] + (5.5,) + LAMBDA_BOUNDS[3][1:]
    assert np.isfinite(c.mean_index[0]) and np.isnan(c.mean_index[1]) and np.isnan(c.mean_index[2])
    lam = list(base)
    lam[3] = 5.5
    lo, hi = feasible_r_range(make_design(lam))
    assert lo > hi


# -- REST -----------------------------------------------------------------------------------

def test_rest_mean_index_default_is_unchanged_and_each_r_reading_matches(client):
    body = {"lambdas": list(TABLE2_LAMBDAS), "n_psi": 20, "n_theta": 40}
    d = client.post("/api/ankle/mean-index", json=body).json()
    assert d["r_reading"] == "middle"
    assert d["mean_index"] == pytest.approx(mean_index(TABLE2, n_psi=20, n_theta=40), abs=1e-12)
    assert d["r"] == pytest.approx(0.5 * (LO + HI))
    for r, reading, expect in (("average", "average", mean_index(TABLE2, r="range", n_psi=20,
                                                                      n_theta=40)),
                               (4.5, "fixed", mean_index(TABLE2, r=4.5, n_psi=20, n_theta=40))):
        x = client.post("/api/ankle/mean-index", json=body | {"r": r}).json()
        assert x["r_reading"] == reading
        assert x["mean_index"] == pytest.approx(expect, abs=1e-12)
        assert x["gap_to_table2"] == pytest.approx(expect - TABLE2_MEAN_INDEX, abs=1e-12)
    assert len(client.post("/api/ankle/mean-index", json=body | {"r": "average"}).json()["r_values"]) == 8


@pytest.mark.parametrize("extra,field", [({"r": 9.0}, "r"), ({"r": "top"}, "r"),
                                         ({"r": "average", "n_psi": 400, "n_theta": 800}, "n_r")])
def test_rest_mean_index_bad_r_is_a_422_naming_the_field(client, extra, field):
    r = client.post("/api/ankle/mean-index", json={"lambdas": list(TABLE2_LAMBDAS)} | extra)
    assert r.status_code == 422, r.text
    assert any(e["field"].split(".")[0] == field for e in r.json()["detail"]), r.text


def test_rest_sensitivity_gives_the_six_curves_with_their_trends(client):
    r = client.post("/api/ankle/sensitivity", json={"n_points": 5, "n_psi": 8, "n_theta": 16})
    assert r.status_code == 200, r.text
    curves = r.json()["curves"]
    assert [c["lambda_index"] for c in curves] == [1, 2, 3, 4, 5, 6]
    by = {c["lambda_index"]: c for c in curves}
    assert by[4]["trend"] == "decreasing" and by[4]["holds"]
    assert by[1]["holds"] and by[3]["holds"] and by[5]["holds"]
    assert by[2]["little_effect_claimed"] and not by[1]["little_effect_claimed"]
    for c in curves:
        assert len(c["values"]) == len(c["mean_index"]) == 5
        assert all(f is None or f == pytest.approx(1 - k) for f, k in zip(c["f"], c["mean_index"],
                                                                           strict=True))


@pytest.mark.parametrize("extra,field", [({"lambda_index": 7}, "lambda_index"),
                                         ({"n_points": 21, "n_psi": 20, "n_theta": 40}, "n_points")])
def test_rest_sensitivity_bad_input_is_a_422_naming_the_field(client, extra, field):
    r = client.post("/api/ankle/sensitivity", json=extra)
    assert r.status_code == 422, r.text
    assert field in r.text
