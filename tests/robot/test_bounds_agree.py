"""Input bounds agree between the web schema and the numerics: one source
(:mod:`robot.bounds`), so a value the schema accepts the robot accepts, and a value over
the bound is refused by both, naming the same field (issue 12: radius <= 2000 mm in the
schema against 10 m in the robot; periods the schema refused under 0.1 s, the robot took)."""

from __future__ import annotations

import math

import pytest
from pydantic import TypeAdapter, ValidationError

from app.convert import from_request
from app.schemas import TrajectoryIn
from robot import bounds
from robot.errors import InputError

ADAPTER = TypeAdapter(TrajectoryIn)


def _circle(**kw):
    return {"kind": "circle", "center_mm": [400.0, -300.0], "radius_mm": 50.0, "period_s": 10.0,
            **kw}


def _line(**kw):
    return {"kind": "line", "start_mm": [400.0, -300.0], "end_mm": [450.0, -300.0],
            "duration_s": 4.0, **kw}


def _free(**kw):
    return {"kind": "freeform", "waypoints_mm": [[400.0, -300.0], [450.0, -300.0], [450.0, -250.0]],
            "duration_s": 4.0, **kw}


EPS = 1e-9
CASES = [
    ("radius_mm", _circle, bounds.MAX_RADIUS_M * 1e3, +1),
    ("period_s", _circle, bounds.MIN_TIME_S, -1),
    ("period_s", _circle, bounds.MAX_TIME_S, +1),
    ("duration_s", _line, bounds.MIN_TIME_S, -1),
    ("duration_s", _line, bounds.MAX_TIME_S, +1),
    ("duration_s", _free, bounds.MIN_TIME_S, -1),
    ("duration_s", _free, bounds.MAX_TIME_S, +1),
    ("cycles", _circle, bounds.MAX_CYCLES, +1),
]


def _schema_ok(body) -> bool:
    try:
        ADAPTER.validate_python(body)
        return True
    except ValidationError:
        return False


def _robot_ok(body, field) -> bool:
    try:
        from_request(body)
        return True
    except InputError as e:
        assert field in e.field, (field, e.field)
        return False


@pytest.mark.parametrize(("field", "make", "bound", "side"), CASES,
                         ids=[f"{c[0]}-{c[1].__name__[1:]}-{'max' if c[3] > 0 else 'min'}" for c in CASES])
def test_the_schema_and_the_robot_accept_the_bound_and_refuse_past_it(field, make, bound, side):
    at = make(**{field: bound})
    past_value = bound + 1 if field == "cycles" else bound * (1 + side * 1e-6) + side * EPS
    past = make(**{field: past_value})
    assert _schema_ok(at) and _robot_ok(at, field)
    assert not _schema_ok(past) and not _robot_ok(past, field)


def test_a_point_past_the_coordinate_bound_is_refused_by_both():
    lim = bounds.MAX_COORD_M * 1e3
    at = _free(waypoints_mm=[[lim, 0.0], [lim - 50.0, 0.0], [lim - 50.0, 50.0]])
    past = _free(waypoints_mm=[[lim * (1 + 1e-6), 0.0], [lim - 50.0, 0.0], [lim - 50.0, 50.0]])
    assert _schema_ok(at) and _robot_ok(at, "waypoints_mm")
    assert not _schema_ok(past) and not _robot_ok(past, "waypoints_mm")
    assert math.isfinite(lim)
