"""schemathesis against the app's own OpenAPI schema: every operation, >= 100 examples each.

In-process (schemathesis's ASGI transport: no network, no port), one app per test process
with its data in a temporary directory.  Each operation gets schemathesis's phases: the
schema's examples, the coverage phase (boundary values, wrong types, missing fields,
unexpected methods) and ``MAX_EXAMPLES`` fuzzed cases, valid and invalid.  Every answer
is checked:

- ``not_a_server_error``: no 5xx, ever (an exception in the app fails the test too);
- ``status_code_conformance``: the status is one the operation documents;
- ``content_type_conformance``: the Content-Type is the documented one;
- ``response_schema_conformance``: the body matches the documented schema;
- ``response_headers_conformance``: documented headers are present and well-formed;
- ``negative_data_rejection``: input the schema forbids is refused with a 4xx.

Input the schema allows is mostly refused by the device (a random thigh in 0..2000 mm is
rarely inside a device's 305..395 mm), which would leave the computations behind the
422s unexercised; so a hook (:func:`_realistic`) turns part of the *valid* cases into
ones a device accepts (a leg inside its ranges, a trajectory inside the workspace,
lambdas inside seed 003's bounds), and those get as far as the validator, the planners,
the store and the player.  The same hook keeps the fuzzed valid cases' cost affordable
(:func:`_cheaper`: trajectories of at most 30 s x 2 cycles, quarter-size PSOs, ankle
grids of at most 41 x 81); the coverage phase, which it does not touch, still sends every
field's extremes.  Invalid cases are never touched.

``TestPatientWorkflows`` then follows the schema's links through the store (create a
patient, read, update, export, delete it, its sessions and plans), from an empty store
each time.  The last tests keep what schemathesis found as plain regressions.

Nothing is excluded.  The app's 3D viewer is disabled (``_settings``): the player, the
validation before each playback and the session records run as in production; only the
viser scene that mirrors the frames is left out, so a worker does not start a websocket
server nothing connects to (test_viewer and test_browser cover the scene).  The module
stops any playback it left running.

Per-operation counts (examples, seconds in the app, statuses) go to
``artifacts/schemathesis-<worker>.json``.  ``REHAB_SCHEMATHESIS_EXAMPLES`` sets the fuzzed
examples per operation (default 100), ``REHAB_SCHEMATHESIS_SEQUENCES`` the stateful
scenarios (default 30); ``REHAB_SCHEMATHESIS_SLOW=1`` prints every call over 0.5 s.
"""

from __future__ import annotations

import inspect
import json
import math
import os
import tempfile
import threading
import time
from collections import Counter
from pathlib import Path

import pytest
import schemathesis
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, Phase, settings
from hypothesis import strategies as st
from schemathesis.checks import (
    content_type_conformance,
    negative_data_rejection,
    not_a_server_error,
    response_headers_conformance,
    response_schema_conformance,
    status_code_conformance,
)
from schemathesis.config import SchemathesisConfig
from schemathesis.core.marks import METADATA_ATTR
from schemathesis.pytest import _test_builder

from app.convert import device_to_rest
from app.main import create_app
from app.settings import Settings
from robot import list_devices
from robot.ankle import (
    LAMBDA_BOUNDS,
)
from tests.conftest import ARTIFACTS

MAX_EXAMPLES = int(os.environ.get("REHAB_SCHEMATHESIS_EXAMPLES", "100"))
CHECKS = [not_a_server_error, status_code_conformance, content_type_conformance,
          response_schema_conformance, response_headers_conformance, negative_data_rejection]

# Input the schema forbids must get a 4xx; 413 counts (a body over the size limit, e.g.
# an import with more than `maxItems` plans, is refused before it is parsed).
_REFUSALS = [400, 401, 403, 404, 405, 406, 409, 413, 415, 422, 428, 429]
CONFIG = SchemathesisConfig.from_dict({
    "checks": {"negative_data_rejection": {"expected-statuses": _REFUSALS}},
})

_DATA = tempfile.TemporaryDirectory(prefix="rehab-schemathesis-")


def _settings() -> Settings:
    return Settings(data_dir=Path(_DATA.name), enable_viewer=False)


APP = create_app(_settings())


async def _without_lifespan(scope, receive, send):
    """APP, except that its lifespan runs once per module (``_app_lifespan``), not once per
    operation as schemathesis's transport would run it: the app's shutdown closes its
    player for good, and nothing reopens it on the next startup."""
    if scope["type"] == "lifespan":
        while True:
            message = await receive()
            kind = message["type"].rsplit(".", 1)[-1]  # startup | shutdown
            await send({"type": f"lifespan.{kind}.complete"})
            if kind == "shutdown":
                return
    await APP(scope, receive, send)


schema = schemathesis.openapi.from_asgi("/openapi.json", _without_lifespan, config=CONFIG)


# -- each operation's cases are generated when its test runs, not at collection -------------
# schemathesis's pytest plugin builds every operation's hypothesis test while it collects
# ``test_api``, and building one generates its coverage-phase cases (each field's
# boundaries, wrong types, missing fields): ~80 CPU seconds for the 97 operations, paid
# again by every xdist worker, since each collects the whole suite.  Building the same test
# (same function, same arguments) when the item first runs generates the same cases once,
# on the worker that runs the operation, and lets collection take no time.

_build_operation_test = _test_builder.build_operation_test


def _build_when_run(**kwargs):
    """What ``build_operation_test(**kwargs)`` returns, built on the first call."""
    test_func, given = kwargs["test_func"], kwargs["given_kwargs"]
    params = [p for name, p in inspect.signature(test_func).parameters.items()
              if name != "case" and name not in given]
    signature = inspect.Signature(params)
    built: list = []

    def run_operation(*args, **fixtures):
        if not built:
            built.append(_build_operation_test(**kwargs))
            # what the plugin reads from the test after a failure (the operation, ...)
            setattr(run_operation, METADATA_ATTR, getattr(built[0], METADATA_ATTR))
            built_params = list(inspect.signature(built[0]).parameters)
            assert built_params == list(signature.parameters), (built_params, signature)
        return built[0](*args, **fixtures)

    run_operation.__signature__ = signature
    run_operation.__name__ = test_func.__name__
    return run_operation


assert _test_builder.build_operation_test.__name__ == "build_operation_test"  # not patched twice
_test_builder.build_operation_test = _build_when_run


# -- valid cases a device accepts ----------------------------------------------------------

_DEVICES = [device_to_rest(d) for d in list_devices()]


def _span(lo: float, hi: float, min_width: float):
    """A sorted pair inside [lo, hi] at least ``min_width`` apart."""
    return st.tuples(st.floats(lo, hi - min_width), st.floats(0.0, 1.0)).map(
        lambda p: (p[0], p[0] + min_width + p[1] * (hi - p[0] - min_width)))


@st.composite
def _leg_on_device(draw):
    """``(leg, device id or None, centre of the workspace in mm)``."""
    dev = draw(st.sampled_from(_DEVICES))
    hip, knee = dev["joints"]["hip"], dev["joints"]["knee"]
    h0, h1 = draw(_span(hip["min_deg"], hip["max_deg"], 10.0))
    k0, k1 = draw(_span(knee["min_deg"], min(knee["max_deg"], 0.0), 10.0))
    leg = {
        "thigh_mm": draw(st.floats(dev["thigh_mm"]["min"], dev["thigh_mm"]["max"])),
        "shank_mm": draw(st.floats(dev["shank_mm"]["min"], dev["shank_mm"]["max"])),
        "hip_min_deg": h0, "hip_max_deg": h1, "knee_min_deg": k0, "knee_max_deg": k1,
        "posture": "lying",
    }
    if draw(st.booleans()):
        leg["body_mass_kg"] = draw(st.floats(40.0, 110.0))
        leg["side"] = draw(st.sampled_from(["left", "right"]))
    h, k = math.radians((h0 + h1) / 2), math.radians((k0 + k1) / 2)
    centre = [leg["thigh_mm"] * math.cos(h) + leg["shank_mm"] * math.cos(h + k),
              leg["thigh_mm"] * math.sin(h) + leg["shank_mm"] * math.sin(h + k)]
    default = dev["id"] == "orthosis-2014"
    device = draw(st.sampled_from([None, dev["id"]])) if default else dev["id"]
    return leg, device, centre


@st.composite
def _trajectory_near(draw, centre):
    """A small, slow trajectory about ``centre`` (mm): most of them pass every check."""
    cx, cy = centre
    r = draw(st.floats(2.0, 25.0))
    kind = draw(st.sampled_from(["circle", "line", "freeform", "samples"]))
    period = draw(st.floats(4.0, 20.0))
    if kind == "circle":
        return {"kind": "circle", "center_mm": [cx, cy], "radius_mm": r, "period_s": period,
                "cycles": draw(st.integers(1, 2))}
    if kind == "line":
        return {"kind": "line", "start_mm": [cx - r, cy], "end_mm": [cx + r, cy + r / 2],
                "duration_s": period}
    pts = [[cx + r * math.cos(a), cy + r * math.sin(a)] for a in (0.0, 2.0, 4.0)]
    if kind == "freeform":
        return {"kind": "freeform", "waypoints_mm": pts, "duration_s": period,
                "closed": draw(st.booleans())}
    n = draw(st.integers(2, 400))
    ts = [period * i / (n - 1) for i in range(n)]
    return {"kind": "samples", "t_s": ts,
            "points_mm": [[cx + r * math.cos(2 * math.pi * t / period),
                           cy + r * math.sin(2 * math.pi * t / period)] for t in ts]}


_LAMBDAS = st.tuples(*[st.floats(lo, hi) for lo, hi in LAMBDA_BOUNDS]).map(list)


@st.composite
def _device_parts(draw) -> dict:
    """Everything a body may need to be accepted, drawn in the same way whatever the body
    holds: what is drawn must not depend on the case (in the stateful run a case depends
    on the store's state, and hypothesis wants the same choices to draw the same things)."""
    leg, device, centre = draw(_leg_on_device())
    trajectory = draw(_trajectory_near(centre))
    r = draw(st.floats(2.0, 25.0))
    waypoints = [[centre[0] + r * math.cos(a), centre[1] + r * math.sin(a)] for a in (0.0, 2.0, 4.0)]
    return {"use": draw(st.booleans()), "leg": leg, "device": device, "trajectory": trajectory,
            "waypoints_mm": waypoints, "lambdas": draw(_LAMBDAS)}


def _accepted(body: dict, parts: dict) -> dict:
    """``body`` with the parts a device refuses replaced by parts it accepts."""
    body = dict(body)
    if isinstance(body.get("leg"), dict):
        body["leg"] = parts["leg"]
        if parts["device"] is None:
            body.pop("device", None)
        else:
            body["device"] = parts["device"]
    if isinstance(body.get("trajectory"), dict):
        body["trajectory"] = parts["trajectory"]
        body.pop("limits", None)  # a fuzzed limit is as likely to fail as the leg was
    if isinstance(body.get("waypoints_mm"), list):
        body["waypoints_mm"] = parts["waypoints_mm"]
    if isinstance(body.get("lambdas"), list):
        body["lambdas"] = parts["lambdas"]
    return body


_KEYS = ("leg", "trajectory", "waypoints_mm", "lambdas")
_MAX_S = 30.0             # a fuzzed trajectory's duration or period, s
_MAX_CYCLES = 2
_MAX_PSO = 20 * 250       # particles x iterations (a quarter of the default PSO)
_GRID_MAX = {"n_psi": 41, "n_theta": 81}


def _is_int(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _cheaper(body: dict, *, pso: bool = False) -> dict:
    """A valid body with its cost knobs kept to what a CI run can afford: a trajectory of
    at most 30 s x 2 cycles, a PSO (``pso``) of at most 20 x 250 particle steps, ankle
    grids at most 41 x 81.
    Without it a few fuzzed cases take most of the run (a 200 x 5000 PSO takes ~13 s;
    an hour-long ankle trajectory answers 50 MB of samples).  The long and big cases
    are not lost: the coverage phase (which this hook does not touch) still sends each
    field's extremes, and the unit tests run the long trajectories and the paper's PSO."""
    body = dict(body)
    for key in ("duration_s", "period_s", "max_duration_s"):
        if isinstance(body.get(key), float | int) and not isinstance(body[key], bool):
            body[key] = min(body[key], _MAX_S)
    if isinstance(body.get("cycles"), int) and not isinstance(body["cycles"], bool):
        body["cycles"] = min(body["cycles"], _MAX_CYCLES)
    if isinstance(body.get("trajectory"), dict):
        body["trajectory"] = _cheaper(body["trajectory"])
    if pso:
        p, n = body.get("particles", 20), body.get("iterations", 1000)
        if _is_int(p) and _is_int(n) and p > 0:
            body["iterations"] = max(1, min(n, _MAX_PSO // p))
    for grid, most in _GRID_MAX.items():
        if isinstance(body.get(grid), int) and not isinstance(body[grid], bool):
            body[grid] = min(body[grid], most)
    return body


def _realistic(context, case):
    """Leave invalid cases alone.  Keep a valid case's cost affordable (:func:`_cheaper`)
    and give one with a leg, trajectory, waypoints or lambdas a 50 % chance of becoming
    one the device accepts (:func:`_accepted`)."""

    def apply(parts):
        meta = case.meta
        body = case.body
        if meta is None or meta.generation.mode.is_negative or not isinstance(body, dict):
            return case
        new = _cheaper(body, pso=case.operation.path.startswith("/api/design/"))
        if parts["use"] and any(k in new for k in _KEYS):
            new = _accepted(new, parts)
        if new != body:
            case.body = new
        return case

    return _device_parts().map(apply)


schema.hook("flatmap_case")(_realistic)


# -- the run -------------------------------------------------------------------------------

_COUNTS: Counter[str] = Counter()           # examples per operation
_SECONDS: Counter[str] = Counter()          # time in the app per operation
_SPAN: dict[str, list[float]] = {}          # first and last call per operation
_STATUSES: dict[str, Counter[int]] = {}     # answers per operation and status
_LOCK = threading.Lock()


@pytest.fixture(scope="module", autouse=True)
def _app_lifespan():
    try:
        with TestClient(APP) as c:  # startup now, shutdown (player, store) at the end
            yield
            # whatever the fuzzer left playing (POST /api/playback, .../play, loop=true)
            for path in ("/api/playback", "/api/ankle/playback"):
                assert c.post(path + "/stop").status_code == 200
                assert c.get(path).json()["state"] in ("idle", "finished", "stopping")
            assert APP.state.player.wait_for_state("idle", 30.0)
    finally:
        _report()


def _report() -> None:
    worker = os.environ.get("PYTEST_XDIST_WORKER", "main")
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    report = {op: {"examples": n, "seconds": round(_SECONDS[op], 2),
                   "wall_seconds": round(_SPAN[op][1] - _SPAN[op][0], 2),
                   "statuses": dict(sorted(_STATUSES.get(op, {}).items()))}
              for op, n in sorted(_COUNTS.items())}
    report["stateful"] = {op: {"calls": n, "statuses": dict(sorted(_STATEFUL_STATUSES[op].items()))}
                          for op, n in sorted(_STATEFUL.items())}
    (ARTIFACTS / f"schemathesis-{worker}.json").write_text(json.dumps(report, indent=1))


@schema.parametrize()
@settings(max_examples=MAX_EXAMPLES, deadline=None, derandomize=True, database=None,
          suppress_health_check=list(HealthCheck))
def test_api(case):
    op = case.operation.label
    t0 = time.perf_counter()
    response = case.call()
    with _LOCK:
        _COUNTS[op] += 1
        _SECONDS[op] += time.perf_counter() - t0
        _SPAN.setdefault(op, [t0, t0])[1] = time.perf_counter()
        if os.environ.get("REHAB_SCHEMATHESIS_SLOW") and time.perf_counter() - t0 > 0.5:
            print(f"SLOW {time.perf_counter() - t0:.2f}s {op} {response.status_code} "
                  f"{len(response.content)}B {json.dumps(case.body, default=str)[:400]}", flush=True)
        _STATUSES.setdefault(op, Counter())[response.status_code] += 1
    case.validate_response(response, checks=CHECKS)


# -- the patients' workflows, following the schema's links ---------------------------------
# POST /api/patients and /import link to the patient's read, update, delete, export and
# sessions: the state machine creates patients (the hook gives it legs a device accepts)
# and then works on the records it made.

_STORE_OPS = schema.include(path_regex=r"^/api/(patients|sessions)")


class _PatientWorkflows(_STORE_OPS.as_state_machine()):
    def setup(self):
        # every scenario starts from an empty store: what the machine may do next depends
        # on what the store holds, and hypothesis wants each run of the same choices to
        # meet the same state
        APP.state.player.stop()
        store = APP.state.store
        for p in store.list_patients():
            store.delete_patient(p.id)

    def validate_response(self, response, case, additional_checks=None, **kwargs):
        op = case.operation.label
        with _LOCK:
            _STATEFUL[op] += 1
            _STATEFUL_STATUSES.setdefault(op, Counter())[response.status_code] += 1
        case.validate_response(response, checks=CHECKS)


_STATEFUL: Counter[str] = Counter()
_STATEFUL_STATUSES: dict[str, Counter[int]] = {}

TestPatientWorkflows = _PatientWorkflows.TestCase
TestPatientWorkflows.settings = settings(
    max_examples=int(os.environ.get("REHAB_SCHEMATHESIS_SEQUENCES", "30")), stateful_step_count=8,
    deadline=None, database=None, suppress_health_check=list(HealthCheck),
    phases=[Phase.generate])  # no shrinking: a shrunk replay meets another store state


# -- what schemathesis found, kept as plain regressions ----------------------------------

LEG = {"thigh_mm": 350.0, "shank_mm": 380.0, "hip_min_deg": 0.0, "hip_max_deg": 70.0,
       "knee_min_deg": -130.0, "knee_max_deg": -10.0}


@pytest.fixture(scope="module")
def client():
    # no `with`: the app's lifespan is _app_lifespan's
    return TestClient(APP, raise_server_exceptions=False)


@pytest.mark.parametrize("body", [
    b'{"a1_mm": "\xff"}',                          # invalid UTF-8 inside a string
    b"\xff",                                       # not UTF-8 at all
    b'{"a1_mm": ' + b"1" * 5000 + b"}",            # more digits than Python parses
    b"[" * 100_000 + b"]" * 100_000,               # deeper than the parser recurses
], ids=["utf8-in-string", "utf8", "digits", "nesting"])
@pytest.mark.parametrize("content_type", ["application/json", "application/json; charset=utf-8",
                                          "application/vnd.rehab+json"])
def test_unreadable_json_is_a_422_naming_body(client, body, content_type):
    r = client.post("/api/mechanism/hip", content=body, headers={"content-type": content_type})
    assert r.status_code == 422, r.text
    [item] = r.json()["detail"]
    assert item["field"] == "body" and item["loc"] == ["body"]
    assert item["msg"].startswith("body: malformed JSON")
    assert client.get("/api/health").status_code == 200


def test_hip_mechanism_with_a_vanishing_crank_is_not_a_500(client):
    """schemathesis: r1_mm = 3.8e-269 (allowed: > 0) overflowed k = (r1^2 + rho^2) /
    (2 r1 rho) and math.acos raised (robot/escm/hip.py lever_range_m)."""
    r = client.post("/api/mechanism/hip", json={
        "a1_mm": 1.0, "b1_mm": 20.0, "beta1_deg": 120, "force_n": 1.0, "hip_max_deg": 0.0,
        "hip_min_deg": -40.0, "r1_mm": 3.755192130073148e-269, "step_deg": 20.0})
    assert r.status_code in (200, 422), r.text


def test_every_operation_with_a_body_documents_413_and_422():
    spec = APP.openapi()
    ops = [(m, p, op) for p, item in spec["paths"].items() for m, op in item.items()]
    assert len(ops) >= 38
    for method, path, op in ops:
        codes = set(op["responses"])
        if "requestBody" in op:
            assert {"413", "422"} <= codes, (method, path, codes)
        if "requestBody" in op or op.get("parameters"):
            ref = op["responses"]["422"]["content"]["application/json"]["schema"]["$ref"]
            assert ref.endswith("/ValidationErrorOut"), (method, path)
    item = spec["components"]["schemas"]["ValidationErrorItemOut"]
    assert {"loc", "msg", "type", "field"} <= set(item["required"])
    assert {"value", "allowed"} <= set(item["properties"])


def test_freeform_with_a_vanishing_duration_answers_numbers(client):
    """schemathesis: duration_s = 1.5e-148 (allowed: > 0) gave 200 with null points and
    velocities (the spline's coefficients overflow); the schema promises numbers."""
    r = client.post("/api/plans/freeform", json={
        "duration_s": 1.474140586884845e-148, "closed": True,
        "waypoints_mm": [[429.2, -420.0], [416.2, -411.6], [414.0, -427.0]]})
    assert r.status_code in (200, 422), r.text
    if r.status_code == 200:
        body = r.json()
        assert all(v is not None for p in body["points_mm"] + body["velocity_mm_s"] for v in p)


@pytest.mark.parametrize("path, body", [("/api/playback/speed", {"speed": True}),
                                        ("/api/playback/seek", {"t_s": False})])
def test_playback_controls_refuse_booleans_for_numbers(client, path, body):
    """schemathesis: {"speed": true} was taken as speed 1.0 (SpeedIn and SeekIn are not
    strict, unlike every other input schema)."""
    r = client.post(path, json=body)
    assert r.status_code == 422, r.text
    assert r.json()["detail"][0]["field"] == next(iter(body))
