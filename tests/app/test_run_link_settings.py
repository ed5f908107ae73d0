"""What the links endpoint tells a page about the ROS 2 settings (``allowed``,
``tighten_only``) is what the server then accepts: the bounds the Run view shows pass,
a step past them is a 422 naming ``link.<field>``."""

from __future__ import annotations

import re

import pytest

from robot.devices import get_device
from robot.errors import InputError
from robot.links.ros2.settings import device_ros2_settings


def ros2_entry(client, device="llr-ro-2018"):
    r = client.get(f"/api/devices/{device}/links")
    assert r.status_code == 200
    return next(x for x in r.json()["links"] if x["kind"] == "ros2")


def bounds(allowed: str) -> tuple[float, float]:
    m = re.search(r"(-?[\d.]+)\s*\.\.\s*(-?[\d.]+)", allowed)
    assert m, allowed
    return float(m[1]), float(m[2])


def test_the_links_endpoint_says_which_timeouts_only_tighten_and_what_each_setting_allows(client):
    e = ros2_entry(client)
    assert set(e["tighten_only"]) == {"feedback_timeout_s", "watchdog_timeout_s", "command_lead_s",
                                      "stream_horizon_s"}
    assert bounds(e["allowed"]["domain_id"]) == (0, 232)
    for k in e["tighten_only"]:
        lo, hi = bounds(e["allowed"][k])
        assert lo < e["settings"][k] <= hi


@pytest.mark.parametrize("value, ok", [(0, True), (232, True), (233, False), (-1, False)])
def test_the_domain_ids_the_page_allows_are_the_ones_the_server_takes(client, value, ok):
    dev = get_device("llr-ro-2018")
    if ok:
        assert device_ros2_settings(dev, {"domain_id": value}).domain_id == value
    else:
        with pytest.raises(InputError) as err:
            device_ros2_settings(dev, {"domain_id": value})
        assert err.value.field == "link.domain_id"


def test_a_timeout_one_step_looser_than_the_devices_is_refused_naming_its_field(client):
    e = ros2_entry(client)
    for k in e["tighten_only"]:
        have = e["settings"][k]
        r = client.post("/api/runs", json={"demo": "seed001-subject-1",
                                           "link": {"kind": "ros2", k: round(have * 1.01, 6)}})
        assert r.status_code == 422, (k, r.text)
        d = r.json()["detail"]
        d = d[0] if isinstance(d, list) else d
        assert d["field"] == f"link.{k}", d
        # and the device's own value passes the range check
        assert getattr(device_ros2_settings(get_device("llr-ro-2018"), {k: have}), k) == have
