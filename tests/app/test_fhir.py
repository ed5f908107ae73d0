"""FHIR export: GET /api/patients/{id}/fhir is a Bundle (collection) that parses back with
fhir.resources' Bundle model, holds one resource per stored row (Patient, Device, a
CarePlan per plan, a Procedure per session, an Observation per assessment) with the
expected codes and values, names the patient by the pseudonymous code only, and every
reference points at an entry of the bundle."""

from __future__ import annotations

from collections import Counter

import pytest
from fastapi.testclient import TestClient

from app.main import create_app
from app.settings import Settings
from tests.records_data import ASSESSMENTS, SESSIONS, seed

pytest.importorskip("fhir.resources")


@pytest.fixture(scope="module")
def rec(tmp_path_factory):
    app = create_app(Settings(data_dir=tmp_path_factory.mktemp("fhir"), enable_viewer=False))
    with TestClient(app, base_url="http://127.0.0.1:8000") as c:
        ids = seed(app.state.store)
        r = c.get(f"/api/patients/{ids['patient']}/fhir")
        assert r.status_code == 200, r.text
        yield c, ids, r
    app.state.store.close()


def _codes(concept):
    return {(c.system, c.code) for c in (concept.coding or [])}


def test_the_bundle_parses_back_and_holds_one_resource_per_stored_row(rec):
    from fhir.resources.R4B.bundle import Bundle

    c, ids, r = rec
    assert r.headers["content-type"].startswith("application/fhir+json")
    b = Bundle.model_validate_json(r.content)
    assert b.type == "collection"
    kinds = Counter(e.resource.get_resource_type() for e in b.entry)
    assert kinds == {"Patient": 1, "Device": 1, "CarePlan": len(ids["plans"]),
                     "Procedure": len(SESSIONS), "Observation": len(ASSESSMENTS)}
    # and the counts are the store's, not the fixture's
    pid = ids["patient"]
    assert kinds["Procedure"] == len(c.get(f"/api/sessions?patient={pid}").json())
    assert kinds["Observation"] == len(c.get(f"/api/patients/{pid}/assessments").json())
    urls = {e.fullUrl for e in b.entry}
    assert len(urls) == len(b.entry)
    refs = []
    for e in b.entry:
        d = e.resource.model_dump(mode="json")
        stack = [d]
        while stack:
            x = stack.pop()
            if isinstance(x, dict):
                if "reference" in x:
                    refs.append(x["reference"])
                stack += list(x.values())
            elif isinstance(x, list):
                stack += x
    assert refs and set(refs) <= urls   # every reference resolves inside the bundle


def test_the_patient_is_only_the_pseudonymous_code(rec):
    from fhir.resources.R4B.bundle import Bundle

    _, _, r = rec
    b = Bundle.model_validate_json(r.content)
    pat = next(e.resource for e in b.entry if e.resource.get_resource_type() == "Patient")
    assert [(i.system, i.value) for i in pat.identifier] == [("urn:rehab-console:patient-code", "PROG-1")]
    assert pat.name is None and pat.birthDate is None and pat.address is None and pat.telecom is None
    assert b"known record" not in r.content   # the free notes stay in the console


def test_observations_carry_the_codes_and_the_stored_values(rec):
    from fhir.resources.R4B.bundle import Bundle

    from app.fhir import LOCAL_SYSTEM, LOINC

    c, ids, r = rec
    b = Bundle.model_validate_json(r.content)
    obs = [e.resource for e in b.entry if e.resource.get_resource_type() == "Observation"]
    stored = c.get(f"/api/patients/{ids['patient']}/assessments").json()
    by_id = {o.identifier[0].value: o for o in obs}
    assert set(by_id) == {str(a["id"]) for a in stored}
    for a in stored:
        o = by_id[str(a["id"])]
        assert o.status == "final" and str(o.effectiveDateTime) == a["date"]
        if a["kind"] == "fugl-meyer-le":
            assert _codes(o.code) == {(LOINC, "89191-1"), (LOCAL_SYSTEM, "fugl-meyer-le-motor")}
            assert o.valueInteger == a["values"]["score"]
            assert [(LOINC, "89190-3")] == [next(iter(_codes(k.code))) for k in o.component]
        elif a["kind"] == "scored-test":
            assert _codes(o.code) == {(LOINC, "89191-1")} and o.code.text == a["values"]["name"]
            assert float(o.valueQuantity.value) == a["values"]["score"]
            comp = {next(iter(_codes(k.code))): k for k in o.component}
            assert comp[(LOINC, "89190-3")].valueString == a["values"]["name"]
            assert float(comp[(LOCAL_SYSTEM, "score-max")].valueQuantity.value) == a["values"]["max"]
        else:
            assert _codes(o.code) == {(LOCAL_SYSTEM, "lower-limb-rom")}
            got = {next(iter(_codes(k.code)))[1]: (float(k.valueQuantity.value), k.valueQuantity.code)
                   for k in o.component}
            want = {k.removesuffix("_deg").replace("_", "-"): (v, "deg") for k, v in a["values"].items()
                    if k != "source"}
            assert got == want and o.method.text == a["values"]["source"]


def test_procedures_are_the_sessions_with_their_periods_and_plans(rec):
    from fhir.resources.R4B.bundle import Bundle

    c, ids, r = rec
    b = Bundle.model_validate_json(r.content)
    urls = {e.fullUrl: e.resource for e in b.entry}
    procs = {e.resource.identifier[0].value: e.resource for e in b.entry
             if e.resource.get_resource_type() == "Procedure"}
    sessions = c.get(f"/api/sessions?patient={ids['patient']}").json()
    assert set(procs) == {str(s["id"]) for s in sessions}
    for s in sessions:
        p = procs[str(s["id"])]
        assert p.status == "completed"
        assert p.performedPeriod.start.isoformat() == s["started_at"]
        assert p.performedPeriod.end.isoformat() == s["ended_at"]
        plan = urls[p.basedOn[0].reference]
        assert plan.get_resource_type() == "CarePlan" and plan.title == s["plan_name"]
        if s["kind"] == "run":
            t = s["tracking"]["tracking"]["knee"]
            notes = " ".join(n.text for n in p.note)
            assert f"knee max {t['max_abs_deg']:.4f} RMS {t['rms_deg']:.4f}" in notes


def test_an_unknown_patient_has_no_bundle(rec):
    c, _, _ = rec
    assert c.get("/api/patients/999999/fhir").status_code == 404
