"""The one error family (issue 12 item 6): every refusal is an ApiError rendered by one
handler; every answer keeps its ``detail`` and adds ``errors``, items with a machine
``reason`` and its ``params``; no route builds an error answer by hand."""

from __future__ import annotations

import ast
import json
import re
from pathlib import Path

import pytest
from fastapi import FastAPI
from fastapi.testclient import TestClient

from app.api_errors import (
    REASONS,
    ApiError,
    BadGateway,
    Conflict,
    Forbidden,
    InvalidInput,
    NotFound,
    Refused,
    Unauthorized,
    Unavailable,
    install_api_error_handler,
    reason_of_allowed,
)

ROOT = Path(__file__).resolve().parents[2]
ITEM = {"field", "value", "allowed", "reason", "params", "msg"}


@pytest.fixture(scope="module")
def tiny():
    app = FastAPI()
    install_api_error_handler(app)
    errors = {
        "input": InvalidInput("leg.thigh_mm = 5 mm is too short", field="leg.thigh_mm", value=5,
                              allowed="305..395 mm", reason="out_of_range",
                              params={"min": 305, "max": 395, "unit": "mm"}),
        "missing": NotFound("patient not found", field="patient", value=7,
                            params={"what": "patient", "id": 7}),
        "conflict": Conflict("version = 1 is not current", field="version", value=1,
                             reason="stale", params={"current": 2}),
        "refused": Refused("not played: the trajectory fails joint_speed", field="trajectory",
                           params={"failed": ["joint_speed"]},
                           refusal={"message": "not played: the trajectory fails joint_speed",
                                    "failed": ["joint_speed"]}),
        "unavailable": Unavailable("the database is unavailable", field="database",
                                   headers={"Retry-After": "1"}),
        "unauthorized": Unauthorized("not signed in", field="user"),
        "forbidden": Forbidden("not allowed", field="user"),
        "gateway": BadGateway("the 3D viewer did not answer", field="viewer"),
    }

    @app.get("/{kind}")
    def boom(kind: str):
        raise errors[kind]

    with TestClient(app) as c:
        yield c


@pytest.mark.parametrize(("kind", "status", "detail_type", "reason"), [
    ("input", 422, list, "out_of_range"), ("missing", 404, str, "not_found"),
    ("conflict", 409, list, "stale"), ("refused", 409, dict, "failed_checks"),
    ("unavailable", 503, str, "unavailable"), ("unauthorized", 401, str, "unauthorized"),
    ("forbidden", 403, str, "forbidden"), ("gateway", 502, str, "bad_gateway")])
def test_each_kind_of_error_has_its_status_its_old_detail_and_one_item_shape(
        tiny, kind, status, detail_type, reason):
    r = tiny.get(f"/{kind}")
    assert r.status_code == status
    body = r.json()
    assert set(body) == {"detail", "errors"}
    assert isinstance(body["detail"], detail_type)
    [item] = body["errors"]
    assert set(item) == ITEM and item["reason"] == reason
    if detail_type is str:  # the sentence it always was
        assert body["detail"] == item["msg"]
    if detail_type is list:
        assert body["detail"] == body["errors"]
    if kind == "refused":
        assert body["detail"]["failed"] == ["joint_speed"] == item["params"]["failed"]
    if kind == "unavailable":
        assert r.headers["retry-after"] == "1"


def test_an_error_item_refuses_a_reason_that_is_not_in_the_list():
    with pytest.raises(ValueError, match="unknown error reason"):
        ApiError("x", reason="because")


@pytest.mark.parametrize(("allowed", "reason", "params"), [
    ("305..395 mm", "out_of_range", {"min": 305, "max": 395, "unit": "mm"}),
    ("-0.5..2.5e3 deg (device 'x' range)", "out_of_range", {"min": -0.5, "max": 2500, "unit": "deg"}),
    ("0 < hip_max_speed_dps <= 60 deg/s (device 'llr-ro-2018')", "device_limit",
     {"max": 60, "unit": "deg/s", "device": "llr-ro-2018"}),
    ("below hip_max_deg = 70 deg", "must_be_below", {"other": "hip_max_deg", "limit": 70, "unit": "deg"}),
    ("one of 'sitting', 'lying'", "not_one_of", {"choices": ["sitting", "lying"]}),
    ("a JSON object", "invalid", {}),
])
def test_a_reason_and_its_numbers_are_read_from_what_robot_says_is_allowed(allowed, reason, params):
    assert reason_of_allowed(allowed) == (reason, params)


def test_a_radius_out_of_range_says_out_of_range_with_its_bounds(client):
    r = client.post("/api/validate", json={
        "leg": {"thigh_mm": 350, "shank_mm": 370, "hip_min_deg": 0, "hip_max_deg": 70,
                "knee_min_deg": -130, "knee_max_deg": -10},
        "trajectory": {"kind": "circle", "center_mm": [300, -400], "radius_mm": 5000, "period_s": 5}})
    assert r.status_code == 422
    [item] = r.json()["errors"]
    assert r.json()["detail"] == [item]
    assert item["field"] == "trajectory.radius_mm" and item["value"] == 5000
    assert item["reason"] == "out_of_range"
    assert item["params"] == {"min": 0, "min_exclusive": True, "max": 2000, "max_exclusive": False}


@pytest.mark.parametrize(("body", "field", "reason"), [
    ({"leg": {"thigh_mm": "abc"}}, "leg.thigh_mm", "not_a_number"),
    ({"leg": {"thigh_mm": 350, "shank_mm": 370, "hip_min_deg": 0, "hip_max_deg": 70,
              "knee_min_deg": -130, "knee_max_deg": -10}, "device": "nope"}, "device", "not_one_of"),
    ({}, "leg", "required"),
])
def test_a_bad_workspace_request_names_the_reason(client, body, field, reason):
    r = client.post("/api/workspace", json=body)
    assert r.status_code == 422
    items = {e["field"]: e for e in r.json()["errors"]}
    assert items[field]["reason"] == reason, items


def test_a_name_too_long_says_too_long_with_its_length(client):
    r = client.post("/api/patients", json={"code": "x" * 500, "leg": {
        "thigh_mm": 350, "shank_mm": 370, "hip_min_deg": 0, "hip_max_deg": 70,
        "knee_min_deg": -130, "knee_max_deg": -10}})
    assert r.status_code == 422
    [item] = [e for e in r.json()["errors"] if e["field"] == "code"]
    assert item["reason"] == "too_long" and item["params"]["max_length"] == 64


def test_an_unknown_route_is_a_404_in_the_family(client):
    r = client.get("/api/no-such-thing")
    assert r.status_code == 404 and r.json()["detail"] == "Not Found"
    assert r.json()["errors"][0]["reason"] == "not_found"


# -- no error answer built by hand ------------------------------------------------------

#: the places that may build an error answer themselves, and why
JUSTIFIED = {
    "app/api_errors.py": "the one renderer of the family",
    "app/errors.py": "the handlers of FastAPI's own errors (RequestValidationError, "
                     "HTTPException, the 500 net): they render the same items",
}


def _hand_built(path: Path) -> list[str]:
    """``FastJSON``/``JSONResponse`` calls with a ``detail`` key or a 4xx/5xx status, and
    any ``HTTPException``, in one module."""
    tree = ast.parse(path.read_text())
    out = []
    for node in ast.walk(tree):
        if not isinstance(node, ast.Call):
            continue
        name = getattr(node.func, "id", None) or getattr(node.func, "attr", None)
        if name == "HTTPException":
            out.append(f"{path.name}:{node.lineno} HTTPException")
        if name not in ("FastJSON", "JSONResponse", "ORJSONResponse"):
            continue
        status = next((k.value for k in node.keywords if k.arg == "status_code"), None)
        err_status = isinstance(status, ast.Constant) and isinstance(status.value, int) \
            and status.value >= 400
        has_detail = bool(node.args) and isinstance(node.args[0], ast.Dict) and any(
            isinstance(k, ast.Constant) and k.value == "detail" for k in node.args[0].keys)
        variable_status = status is not None and not isinstance(status, ast.Constant) and not (
            isinstance(status, ast.IfExp) and all(
                isinstance(b, ast.Constant) and isinstance(b.value, int) and b.value < 400
                for b in (status.body, status.orelse)))
        if err_status or has_detail or variable_status:
            out.append(f"{path.name}:{node.lineno} {name}")
    return out


def test_no_route_or_middleware_builds_an_error_answer_by_hand():
    found = []
    for path in sorted((ROOT / "app").rglob("*.py")):
        rel = path.relative_to(ROOT).as_posix()
        if rel in JUSTIFIED or "migrations" in rel:
            continue
        found += _hand_built(path)
    assert found == []


def test_the_hand_built_error_finder_finds_one():
    probe = ROOT / "artifacts" / "probe_hand_built.py"
    probe.parent.mkdir(exist_ok=True)
    probe.write_text('def f():\n    return FastJSON({"detail": "x"}, status_code=404)\n'
                     'def g(s):\n    return FastJSON({"a": 1}, status_code=s)\n'
                     'def h():\n    raise HTTPException(400)\n'
                     'def ok():\n    return FastJSON({"a": 1}, status_code=201)\n')
    try:
        assert [f.split(" ")[0].split(":")[1] for f in _hand_built(probe)] == ["2", "4", "6"]
    finally:
        probe.unlink()


def test_every_reason_has_a_sentence_in_both_languages():
    for lang in ("en", "zh"):
        cat = json.loads((ROOT / "static" / "i18n" / f"{lang}.json").read_text())
        missing = [r for r in REASONS if f"err.{r}" not in cat]
        assert missing == [], (lang, missing)


def test_the_pages_strip_no_field_names_with_regexes():
    # the sentences come from the catalogue by reason; no page parses an allowed text or
    # rewrites a server sentence (the English msg is shown whole, for an unknown reason only)
    for path in sorted((ROOT / "static" / "js").rglob("*.js")):
        js = path.read_text()
        for pattern in (r"allowed\.match\(", r"allowed\)\.match\(", r"\.(msg|message)\.replace\(",
                        r"replace\(/\^\[\\w", r"replace\(/\^not played"):
            assert not re.search(pattern, js), (path.name, pattern)


def test_a_refused_control_tells_the_live_channel_its_error_item(client):
    # a page in another language says the refusal from the item, not from the English message
    import json as _json

    with client.websocket_connect("/api/live") as ws:
        assert _json.loads(ws.receive_text())["type"] == "hello"
        r = client.post("/api/playback/pause")
        assert r.status_code == 409
        [item] = r.json()["errors"]
        assert item["reason"] == "state" and item["params"] == {"state": "idle"}
        for _ in range(20):
            msg = _json.loads(ws.receive_text())
            if msg.get("event") == "refused":
                break
        assert msg["event"] == "refused" and msg["control"] == "pause"
        assert msg["error"] == item and msg["message"] == item["msg"]
