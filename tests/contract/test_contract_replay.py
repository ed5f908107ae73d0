"""The REST contract replayed (issue 12): the answers recorded in tests/contract/golden.json
from the commit before the restructuring, replayed on today's code: same status, the same
fields, the same strings and the same numbers to six significant digits, more than any page
or report prints (the recorded JSON holds every digit; the tolerance absorbs the last-ulp
differences of another BLAS or CPU). Answers found by an optimiser stopping at a tolerance
are compared to that tolerance: the fit's Nelder-Mead stops at 1e-5 m (1e-4 relative here).

A failure names the case and the path of the first difference. Re-record only when a
change of an answer is meant (``python -m tests.contract.record``) and say so in the commit."""

from __future__ import annotations

import json
import math

import pytest

from tests.contract.cases import CASES
from tests.contract.record import GOLDEN

pytestmark = pytest.mark.xdist_group("contract")

#: fields that hold how long something took, not what it answers
VOLATILE = {"seconds"}
#: fields added since the recording (DESIGN.md: "add fields freely; do not rename or remove"):
#: an answer may hold these beside the recorded ones; any other new field is a difference.
#: The error family's ``errors``, ``reason`` and ``params`` (issue 12 item 6), and the
#: ``code`` and ``params`` of violations and ``note_items`` of a workspace (issue 14 item 8).
ADDED = {"errors", "reason", "params", "code", "note_items",
         "allowed", "tighten_only",  # the links answer: what each ROS 2 setting allows (ros2ui)
         # the Fastest reason and what plays, as codes the pages translate (issue 14)
         "reason_code", "reason_params", "description_code", "description_params"}
REL = ABS = 1e-6
#: cases whose numbers come from an iterative optimiser: (relative, absolute) tolerance
OPTIMISED = {"fit": (1e-4, 1e-2)}


@pytest.fixture(scope="module")
def fresh_client(tmp_path_factory):
    """A console of its own (no device another test added, no patient)."""
    from fastapi.testclient import TestClient

    from app.main import create_app
    from app.settings import Settings

    with TestClient(create_app(Settings(data_dir=tmp_path_factory.mktemp("contract")))) as c:
        yield c


@pytest.fixture(scope="module")
def golden() -> dict:
    return json.loads(GOLDEN.read_text())


def first_difference(want, got, path: str = "", rel: float = REL, abs_: float = ABS) -> str | None:
    """The path and values of the first difference between two JSON values, or None."""
    if isinstance(want, bool) or isinstance(got, bool) or want is None or got is None:
        return None if want is got or want == got and type(want) is type(got) else \
            f"{path}: {want!r} != {got!r}"
    if isinstance(want, (int, float)) and isinstance(got, (int, float)):
        if math.isclose(want, got, rel_tol=rel, abs_tol=abs_):
            return None
        return f"{path}: {want!r} != {got!r}"
    if type(want) is not type(got):
        return f"{path}: {type(want).__name__} {want!r:.80} != {type(got).__name__} {got!r:.80}"
    if isinstance(want, dict):
        differ = (set(want) - set(got)) | (set(got) - set(want) - ADDED)
        if differ:
            return f"{path}: fields {sorted(differ)} differ"
        for k in sorted(want):
            if k in VOLATILE:
                continue
            d = first_difference(want[k], got[k], f"{path}.{k}", rel, abs_)
            if d:
                return d
        return None
    if isinstance(want, list):
        if len(want) != len(got):
            return f"{path}: {len(want)} items != {len(got)}"
        for i, (a, b) in enumerate(zip(want, got, strict=True)):
            d = first_difference(a, b, f"{path}[{i}]", rel, abs_)
            if d:
                return d
        return None
    return None if want == got else f"{path}: {want!r} != {got!r}"


def test_the_comparison_finds_a_changed_number_field_and_length():
    a = {"x": [1.0, {"y": "s", "z": 2.0}], "seconds": 1}
    assert first_difference(a, {"x": [1.0, {"y": "s", "z": 2.0}], "seconds": 9}) is None
    assert first_difference(a, {"x": [1.0, {"y": "s", "z": 2.0 + 1e-5}], "seconds": 1}) == \
        ".x[1].z: 2.0 != 2.00001"
    assert "fields" in first_difference(a, {"x": [1.0, {"y": "s"}], "seconds": 1})
    # an added field is allowed only when it is one of ADDED; a removed one never is
    assert first_difference(a, {**a, "errors": []}) is None
    assert first_difference(a, {**a, "surprise": 1}) == ": fields ['surprise'] differ"
    assert first_difference({"m": 1, "reason": "x"}, {"m": 1}) == ": fields ['reason'] differ"
    assert "items" in first_difference(a, {"x": [1.0], "seconds": 1})
    assert first_difference({"v": True}, {"v": 1}) is not None
    assert first_difference({"m": "a"}, {"m": "b"}) == ".m: 'a' != 'b'"


def test_every_case_is_recorded(golden):
    assert sorted(golden) == sorted(name for name, *_ in CASES)


@pytest.mark.parametrize(("name", "method", "path", "body"), CASES, ids=[c[0] for c in CASES])
def test_the_answer_is_the_recorded_one(fresh_client, golden, name, method, path, body):
    want = golden[name]
    r = fresh_client.request(method, path, json=body)
    assert r.status_code == want["status"], r.text[:500]
    d = first_difference(want["body"], r.json(), name, *OPTIMISED.get(name, (REL, ABS)))
    assert d is None, d
