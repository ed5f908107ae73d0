"""The foundation endpoints, in-process and over real HTTP, with good and bad input."""

import math

import httpx
import numpy as np
import pytest

from tests.conftest import ORTHOSIS_LEG, SIM_LEG

BAD_LEGS = [
    ("NaN", {"thigh_mm": float("nan")}, "leg.thigh_mm", "finite"),
    ("Infinity", {"shank_mm": float("inf")}, "leg.shank_mm", "finite"),
    ("negative length", {"thigh_mm": -350.0}, "leg.thigh_mm", "> 0"),
    ("zero length", {"shank_mm": 0.0}, "leg.shank_mm", "> 0"),
    ("min above max", {"hip_min_deg": 60.0, "hip_max_deg": 20.0}, "leg.hip_min_deg", "hip_max_deg"),
    ("outside the device", {"thigh_mm": 500.0}, "leg.thigh_mm", "305..395"),
    ("knee outside the device", {"knee_min_deg": -170.0}, "leg.knee_min_deg", "-130..-10"),
    ("wrong type", {"thigh_mm": "350"}, "leg.thigh_mm", "number"),
    ("bool for a number", {"thigh_mm": True}, "leg.thigh_mm", "number"),
    ("unknown posture", {"posture": "standing"}, "leg.posture", "sitting"),
    ("unknown field", {"thigh": 350.0}, "leg.thigh", "only the fields"),
]


def _raw(body) -> bytes:
    import json

    return json.dumps(body, allow_nan=True).encode()


def assert_422_names(resp, field: str, needle: str):
    assert resp.status_code == 422, resp.text
    detail = resp.json()["detail"]
    hit = [d for d in detail if d["field"] == field]
    assert hit, detail
    assert needle in hit[0]["msg"] + str(hit[0]["allowed"]), hit[0]


def test_health_says_ok_with_a_version(client):
    r = client.get("/api/health")
    assert r.status_code == 200 and r.json()["status"] == "ok" and r.json()["version"]
    assert r.json()["token_required"] is False  # loopback, no token
    # without a token there is no cookie to give: the viewer websocket needs none
    v = client.post("/api/viewer-access")
    assert v.status_code == 200 and v.json() == {"token_required": False, "cookie_set": False}
    assert "set-cookie" not in v.headers


def test_devices_list_both_presets_with_their_ranges_and_assumptions(client):
    devs = {d["id"]: d for d in client.get("/api/devices").json()}
    o = devs["orthosis-2014"]
    assert o["thigh_mm"] == {"min": 305.0, "max": 395.0}
    assert o["joints"]["knee"]["min_deg"] == pytest.approx(-130)
    assert o["joints"]["hip"]["max_torque_nm"] == {"value": 150.0, "assumed": False}
    assert o["joints"]["hip"]["max_speed_dps"]["assumed"] is True
    assert devs["llr-ro-2018"]["lengths_assumed"] is True


def test_workspace_answers_arcs_outline_area_and_corners(client):
    r = client.post("/api/workspace", json={"leg": SIM_LEG, "device": "llr-ro-2018"})
    assert r.status_code == 200
    w = r.json()
    assert [a["name"] for a in w["arcs"]] == ["S1", "S2", "S3", "S4"]
    l1, l2 = 420.0, 330.0
    area = l1 * l2 * math.radians(60) * (math.cos(math.radians(-10)) - math.cos(math.radians(-110)))
    assert w["area_mm2"] == pytest.approx(area)
    o = np.array(w["outline_mm"])
    assert o.shape[1] == 2 and not np.allclose(o[0], o[-1])
    x, y = o[:, 0], o[:, 1]
    assert 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) > 0
    h, k = math.radians(70), math.radians(-110)
    K = [l1 * math.cos(h) + l2 * math.cos(h + k), l1 * math.sin(h) + l2 * math.sin(h + k)]
    assert w["corners_mm"]["K"] == pytest.approx(K)


def test_the_posture_changes_the_workspace(client):
    leg = dict(SIM_LEG, hip_min_deg=0.0, hip_max_deg=80.0)
    sit = client.post("/api/workspace", json={"leg": dict(leg, posture="sitting"),
                                               "device": "llr-ro-2018"}).json()
    lie = client.post("/api/workspace", json={"leg": dict(leg, posture="lying"),
                                               "device": "llr-ro-2018"}).json()
    assert sit["area_mm2"] < lie["area_mm2"]
    assert sit["effective"]["hip_max_deg"] == pytest.approx(70) and sit["notes"]
    assert lie["effective"]["hip_max_deg"] == pytest.approx(80) and not lie["notes"]


def test_contains_gives_inside_and_angles_with_null_where_unreachable(client):
    h, k = math.radians(40), math.radians(-60)
    inside = [420 * math.cos(h) + 330 * math.cos(h + k), 420 * math.sin(h) + 330 * math.sin(h + k)]
    r = client.post("/api/workspace/contains", json={
        "leg": SIM_LEG, "device": "llr-ro-2018", "points_mm": [inside, [0, 0], [2000, 0]]})
    assert r.status_code == 200, r.text
    a = r.json()
    assert a["inside"] == [True, False, False]
    assert a["hip_deg"][0] == pytest.approx(40) and a["knee_deg"][0] == pytest.approx(-60)
    assert a["hip_deg"][1:] == [None, None] and a["knee_deg"][1:] == [None, None]


@pytest.mark.parametrize("case, change, field, needle", BAD_LEGS, ids=[b[0] for b in BAD_LEGS])
@pytest.mark.parametrize("path", ["/api/workspace", "/api/workspace/contains"])
def test_bad_legs_get_422_naming_the_field_and_range(client, path, case, change, field, needle):
    body = {"leg": dict(ORTHOSIS_LEG, **change)}
    if path.endswith("contains"):
        body["points_mm"] = [[500.0, 100.0]]
    r = client.post(path, content=_raw(body), headers={"content-type": "application/json"})
    assert_422_names(r, field, needle)


@pytest.mark.parametrize("missing", ["thigh_mm", "knee_max_deg"])
def test_a_missing_field_is_named(client, missing):
    leg = dict(ORTHOSIS_LEG)
    del leg[missing]
    assert_422_names(client.post("/api/workspace", json={"leg": leg}), f"leg.{missing}", "required")


@pytest.mark.parametrize("body", [b"", b"{", b"[1, 2]", b"null", b'{"leg": 5}', b"\xff\xfe"])
def test_empty_or_malformed_bodies_get_422(client, body):
    r = client.post("/api/workspace", content=body, headers={"content-type": "application/json"})
    assert r.status_code == 422, r.text
    assert r.json()["detail"][0]["field"].startswith(("body", "leg"))


@pytest.mark.parametrize("points, field", [
    ([[1.0, float("nan")]], "points_mm[0][1]"),
    ([[1.0]], "points_mm[0]"),
    ([[1.0, 2.0, 3.0]], "points_mm[0]"),
    ("abc", "points_mm"),
])
def test_bad_points_get_422(client, points, field):
    r = client.post("/api/workspace/contains", content=_raw(
        {"leg": ORTHOSIS_LEG, "points_mm": points}), headers={"content-type": "application/json"})
    assert r.status_code == 422, r.text
    assert any(d["field"] == field for d in r.json()["detail"]), r.json()


def test_unknown_device_gets_422_listing_the_devices(client):
    assert_422_names(client.post("/api/workspace", json={"leg": ORTHOSIS_LEG, "device": "x"}),
                     "device", "orthosis-2014")


def test_openapi_docs_are_served(client):
    assert client.get("/docs").status_code == 200
    spec = client.get("/openapi.json").json()
    for path in ("/api/health", "/api/devices", "/api/workspace", "/api/workspace/contains",
                 "/api/mechanism/hip", "/api/mechanism/knee"):
        assert path in spec["paths"], path


# -- over real HTTP --------------------------------------------------------------------

def test_over_http_the_workspace_matches_the_in_process_answer(live_server, client):
    body = {"leg": SIM_LEG, "device": "llr-ro-2018"}
    a = httpx.post(live_server + "/api/workspace", json=body, timeout=10).json()
    b = client.post("/api/workspace", json=body).json()
    assert a == b


@pytest.mark.parametrize("case, change, field, needle", BAD_LEGS[:6], ids=[b[0] for b in BAD_LEGS[:6]])
def test_over_http_bad_legs_get_422(live_server, case, change, field, needle):
    r = httpx.post(live_server + "/api/workspace", content=_raw({"leg": dict(ORTHOSIS_LEG, **change)}),
                   headers={"content-type": "application/json"}, timeout=10)
    assert_422_names(r, field, needle)


def test_over_http_malformed_json_gets_422_and_the_server_stays_up(live_server):
    r = httpx.post(live_server + "/api/workspace", content=b'{"leg": {', timeout=10,
                   headers={"content-type": "application/json"})
    assert r.status_code == 422
    assert httpx.get(live_server + "/api/health", timeout=10).status_code == 200


def test_over_http_an_oversize_body_gets_413_and_the_next_request_is_answered(live_server):
    big = b'{"leg": {}, "points_mm": [' + b"[1.0, 2.0]," * 300_000 + b"[1, 2]]}"
    r = httpx.post(live_server + "/api/workspace/contains", content=big, timeout=30,
                   headers={"content-type": "application/json"})
    assert r.status_code == 413
    assert httpx.get(live_server + "/api/health", timeout=10).status_code == 200


def test_over_http_a_chunked_oversize_body_gets_413(live_server):
    def chunks():
        for _ in range(400):
            yield b"[1.0, 2.0]," * 1000

    r = httpx.post(live_server + "/api/workspace/contains", content=chunks(), timeout=30,
                   headers={"content-type": "application/json"})
    assert r.status_code == 413
    assert httpx.get(live_server + "/api/health", timeout=10).status_code == 200


def test_a_malformed_user_device_file_is_skipped_and_reported(tmp_path):
    """One bad file in the user's device folder must not take every device down: it is
    skipped, the others load, and /api/health says which file and why."""
    import json as _json

    from fastapi.testclient import TestClient

    from app.main import create_app
    from app.settings import Settings
    from robot.devices import PRESET_DIR, load_devices, reload_devices

    folder = tmp_path / "devices"
    folder.mkdir()
    good = _json.loads((PRESET_DIR / "orthosis-2014.json").read_text(encoding="utf-8"))
    good["id"] = "clinic-copy"
    (folder / "clinic-copy.json").write_text(_json.dumps(good), encoding="utf-8")
    (folder / "broken.json").write_text('{"id": "broken", "joints": ', encoding="utf-8")
    no_joints = {k: v for k, v in good.items() if k != "joints"} | {"id": "no-joints"}
    (folder / "no-joints.json").write_text(_json.dumps(no_joints), encoding="utf-8")
    (folder / "latin1.json").write_bytes(b'{"id": "caf\xe9"}')

    problems: list[str] = []
    devs = load_devices(folder, problems)
    assert {"orthosis-2014", "llr-ro-2018", "clinic-copy"} <= set(devs)
    assert not {"broken", "no-joints"} & set(devs)
    assert len(problems) == 3 and all("skipped" in p for p in problems)
    assert any("broken.json" in p for p in problems) and any("latin1.json" in p for p in problems)
    assert any("no-joints.json" in p and "joints" in p for p in problems)

    app = create_app(Settings(data_dir=tmp_path / "data", devices_dir=folder, enable_viewer=False))
    try:
        with TestClient(app) as c:
            ids = {d["id"] for d in c.get("/api/devices").json()}
            assert {"orthosis-2014", "clinic-copy"} <= ids and "broken" not in ids
            warnings = c.get("/api/health").json()["warnings"]
            assert len(warnings) == 3 and any("broken.json" in w for w in warnings)
            # the same three as codes a page says in its language: the two files that are
            # not JSON (cut short, not UTF-8) and the one without joints, naming the field
            items = c.get("/api/health").json()["warning_items"]
            assert [i["message"] for i in items] == warnings
            by_file = {i["params"]["file"]: i for i in items}
            assert {f: by_file[f]["code"] for f in by_file} == {
                "broken.json": "device_file_unreadable", "latin1.json": "device_file_unreadable",
                "no-joints.json": "device_file_invalid"}
            assert by_file["no-joints.json"]["params"]["field"].startswith("joints")
            r = c.post("/api/workspace", json={"leg": ORTHOSIS_LEG, "device": "clinic-copy"})
            assert r.status_code == 200, r.text
    finally:
        reload_devices()


def test_device_limits_come_back_as_the_files_give_them(client):
    """Degrees survive the trip through radians: 60 deg/s, not 59.99999999999999."""
    import json as _json

    from robot.devices import PRESET_DIR

    for dev in client.get("/api/devices").json():
        raw = _json.loads((PRESET_DIR / f"{dev['id']}.json").read_text(encoding="utf-8"))
        for joint, spec in raw["joints"].items():
            for key in ("max_speed_dps", "max_accel_dps2"):
                want = spec[key]["value"] if isinstance(spec[key], dict) else spec[key]
                assert dev["joints"][joint][key]["value"] == want, (dev["id"], joint, key)
