"""The recorded REST contract (issue 12): a fixed set of requests to the stateless
(computing) routes, including refused ones, whose answers are kept in ``golden.json`` and
replayed by ``tests/contract/test_contract_replay.py`` after any restructuring: same status, same
fields, same numbers.

Re-record only when a change of an answer is intended, and say so in the commit:
``python -m tests.contract.record``.
"""

from __future__ import annotations

LEG = {"thigh_mm": 420.0, "shank_mm": 330.0, "hip_min_deg": 10.0, "hip_max_deg": 70.0,
       "knee_min_deg": -110.0, "knee_max_deg": -10.0}
LEG2 = {"thigh_mm": 350.0, "shank_mm": 380.0, "hip_min_deg": 0.0, "hip_max_deg": 70.0,
        "knee_min_deg": -130.0, "knee_max_deg": -10.0}
#: inside LEG's workspace (its largest circle is 155 mm about (569, 162) mm), and outside
CIRCLE = {"kind": "circle", "center_mm": [569.0, 161.0], "radius_mm": 120.0, "period_s": 20.0}
CIRCLE_OUT = {"kind": "circle", "center_mm": [450.0, -250.0], "radius_mm": 60.0, "period_s": 10.0}
LINE = {"kind": "line", "start_mm": [400.0, -300.0], "end_mm": [480.0, -260.0], "duration_s": 4.0}
FREE = {"kind": "freeform", "waypoints_mm": [[400.0, -300.0], [450.0, -300.0], [470.0, -250.0],
                                             [420.0, -230.0]], "duration_s": 6.0}
D1 = {"leg": LEG, "device": "llr-ro-2018"}
TABLE2 = [1.0, 1.0, 2.5, 5.0, 4.0, 1.5]

#: (name, method, path, json body or None)
CASES: list[tuple[str, str, str, dict | None]] = [
    ("devices", "GET", "/api/devices", None),
    ("demos", "GET", "/api/demos", None),
    ("links", "GET", "/api/devices/llr-ro-2018/links", None),
    ("workspace", "POST", "/api/workspace", D1),
    ("workspace-orthosis", "POST", "/api/workspace", {"leg": LEG2, "device": "orthosis-2014"}),
    ("contains", "POST", "/api/workspace/contains",
     {**D1, "points_mm": [[450, -250], [100, 100], [500, -100]]}),
    ("circles", "POST", "/api/plans/circles", D1),
    ("lines", "POST", "/api/plans/lines", {"leg": LEG2}),
    ("freeform", "POST", "/api/plans/freeform",
     {"waypoints_mm": FREE["waypoints_mm"], "duration_s": 6.0, "sample_hz": 5, **D1}),
    ("fit", "POST", "/api/plans/fit",
     {**D1, "waypoints_mm": [[300, -300], [350, -300], [320, -250]], "margin_mm": 5}),
    ("fastest-circle", "POST", "/api/plans/fastest", {**D1, "trajectory": CIRCLE}),
    ("fastest-line-timeopt", "POST", "/api/plans/fastest",
     {**D1, "trajectory": LINE, "timing": "time-optimal"}),
    ("validate-circle", "POST", "/api/validate", {**D1, "trajectory": CIRCLE, "sample_hz": 2}),
    ("validate-circle-outside", "POST", "/api/validate",
     {**D1, "trajectory": CIRCLE_OUT, "sample_hz": 2}),
    ("validate-line-fast", "POST", "/api/validate",
     {**D1, "trajectory": {**LINE, "duration_s": 0.3}, "sample_hz": 10}),
    ("validate-free", "POST", "/api/validate", {"leg": LEG2, "trajectory": FREE, "sample_hz": 2}),
    ("validate-device-limits", "POST", "/api/validate",
     {**D1, "trajectory": CIRCLE, "sample_hz": 1,
      "limits": {"knee_max_speed_dps": 20}}),
    ("mechanism-hip", "POST", "/api/mechanism/hip", {}),
    ("mechanism-knee", "POST", "/api/mechanism/knee", {}),
    ("design-knee", "POST", "/api/design/knee", {"seed": 2, "particles": 10, "iterations": 10}),
    ("ankle-mean-index", "POST", "/api/ankle/mean-index", {"lambdas": TABLE2}),
    ("ankle-ik", "POST", "/api/ankle/ik", {"lambdas": TABLE2, "psi_deg": 10, "theta_deg": -20}),
    ("ankle-index", "POST", "/api/ankle/index", {"lambdas": TABLE2, "psi_deg": 10, "theta_deg": -20}),
    ("ankle-sensitivity", "POST", "/api/ankle/sensitivity", {"n_points": 3, "n_psi": 6, "n_theta": 8}),
    ("ankle-validate", "POST", "/api/ankle/validate",
     {"trajectory": {"kind": "ellipse", "center_deg": [0, 0], "radii_deg": [30, 12], "period_s": 4}}),
    ("ankle-validate-rom", "POST", "/api/ankle/validate",
     {"trajectory": {"kind": "line", "start_deg": [0, 0], "end_deg": [75, 30], "duration_s": 4}}),
    ("ankle-trainer-map", "POST", "/api/ankle/trainer-map",
     {"r": 4.5, "psi_min_deg": -40, "psi_max_deg": 40, "n_psi": 9, "n_theta": 5}),
    ("simulate-demo", "POST", "/api/simulate", {"demo": "seed001-subject-2"}),
    # refused: the field and the allowed range
    ("bad-radius", "POST", "/api/validate",
     {**D1, "trajectory": {**CIRCLE, "radius_mm": 5000}, "sample_hz": 2}),
    ("bad-thigh", "POST", "/api/workspace", {**D1, "leg": {**LEG, "thigh_mm": -1}}),
    ("bad-hz", "POST", "/api/validate", {**D1, "trajectory": CIRCLE, "sample_hz": 0}),
    ("bad-loosen", "POST", "/api/validate",
     {**D1, "trajectory": CIRCLE, "sample_hz": 2, "limits": {"max_step_mm": 100}}),
    ("bad-lambdas", "POST", "/api/ankle/mean-index", {"lambdas": [1, 1, -2.5, 5, 4, 1.5]}),
    ("unknown-device", "POST", "/api/workspace", {**D1, "device": "nope"}),
]
