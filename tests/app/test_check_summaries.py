"""A failed check's summary names its worst (the joint, value and limit of `worst`,
`joint` and `limit`), not whichever violation came first in time (issue 14, item 4)."""

from __future__ import annotations

import pytest

from tests.conftest import SIM_LEG


@pytest.mark.parametrize("period_s", [0.8, 1.0, 1.5])
def test_a_failed_checks_summary_names_the_same_joint_value_and_limit_as_its_worst(client, period_s):
    c = client.post("/api/plans/circles", json={"leg": SIM_LEG, "device": "llr-ro-2018"}).json()["largest"]
    circle = {"kind": "circle", "center_mm": c["center_mm"], "radius_mm": c["radius_mm"],
              "period_s": period_s}
    body = {"leg": SIM_LEG, "device": "llr-ro-2018", "trajectory": circle}
    v = client.post("/api/validate", json=body).json()
    failed = [ch for ch in v["checks"] if not ch["ok"] and ch["name"].startswith("joint_")]
    assert failed
    for ch in failed:
        mine = [x for x in v["violations"] if x["check"] == ch["name"]]
        w = max(mine, key=lambda x: x["value"] / x["limit"])  # the largest share of its limit
        assert (ch["joint"], ch["limit"]) == (w["joint"], w["limit"])
        assert ch["worst"] == pytest.approx(w["value"], rel=1e-9)
        assert ch["summary"].startswith(w["message"])
        assert ch["first_violation_s"] == min(x["start_s"] for x in mine)
