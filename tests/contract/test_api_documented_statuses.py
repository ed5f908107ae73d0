"""The 404s and 409s the device-links and account routes give are in their OpenAPI
responses, with bodies of the documented shape (schemathesis found them undocumented)."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient

from app.main import create_app
from app.settings import Settings
from app.store_schemas import ConflictOut, NotFoundOut

MODELS = {"ConflictOut": ConflictOut, "NotFoundOut": NotFoundOut}


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    app = create_app(Settings(data_dir=tmp_path_factory.mktemp("documented"), enable_viewer=False))
    with TestClient(app) as c:
        yield c


def _check(client, method: str, path: str, template: str, status: int, json=None):
    r = client.request(method, path, json=json)
    assert r.status_code == status, (path, r.status_code, r.text)
    doc = client.get("/openapi.json").json()["paths"][template][method.lower()]["responses"]
    assert str(status) in doc, (template, sorted(doc))
    ref = doc[str(status)]["content"]["application/json"]["schema"]["$ref"]
    MODELS[ref.rsplit("/", 1)[-1]].model_validate(r.json())
    return r.json()


def test_an_unknown_devices_links_are_a_documented_404_naming_the_field_and_the_devices(client):
    body = _check(client, "GET", "/api/devices/no-such-device/links", "/api/devices/{device_id}/links",
                  404)
    item = body["detail"][0]
    assert item["field"] == "device_id" and item["value"] == "no-such-device"
    assert "llr-ro-2018" in item["allowed"] and "no-such-device" in item["msg"]


def test_the_account_routes_document_their_404s_and_409s(client):
    # single-user mode: the user is not an account, so an API token is a 409
    _check(client, "POST", "/api/me/tokens", "/api/me/tokens", 409, json={"name": "x"})
    _check(client, "DELETE", "/api/me/tokens/7", "/api/me/tokens/{token_id}", 404)
    new = {"username": "docs-user", "password": "a-long-password-1", "role": "therapist"}
    assert client.post("/api/users", json=new).status_code == 201
    _check(client, "POST", "/api/users", "/api/users", 409, json=new)
    _check(client, "PATCH", "/api/users/999", "/api/users/{user_id}", 404, json={"role": "therapist"})
    _check(client, "GET", "/api/users/999/tokens", "/api/users/{user_id}/tokens", 404)
    _check(client, "DELETE", "/api/users/1/tokens/999", "/api/users/{user_id}/tokens/{token_id}", 404)
