from __future__ import annotations

import math

import numpy as np
from fastapi import APIRouter

from robot.workspace import Workspace

from ..convert import posture_note
from ..deps import to_leg
from ..responses import FastJSON
from ..schemas import ContainsOut, ContainsRequest, LegRequest, WorkspaceOut

router = APIRouter(prefix="/api/workspace", tags=["workspace"])


def workspace_payload(ws: Workspace) -> dict:
    leg = ws.leg
    deg = math.degrees
    h0, h1 = ws.hip_range_rad
    k0, k1 = ws.knee_range_rad
    arcs = [
        {
            "name": a.name,
            "center_mm": [a.center_m[0] * 1e3, a.center_m[1] * 1e3],
            "radius_mm": a.radius_m * 1e3,
            "start_deg": deg(a.start_rad),
            "end_deg": deg(a.end_rad),
            "about": a.about,
        }
        for a in ws.arcs
    ]
    note = posture_note(leg)
    return {
        "device": leg.device_id,
        "arcs": arcs,
        "outline_mm": ws.outline() * 1e3,
        "area_mm2": ws.area_m2 * 1e6,
        "corners_mm": {k: v * 1e3 for k, v in ws.corners_m.items()},
        "effective": {
            "hip_min_deg": deg(h0), "hip_max_deg": deg(h1),
            "knee_min_deg": deg(k0), "knee_max_deg": deg(k1),
            "hip_capped_by_posture": leg.hip_capped,
        },
        "notes": [note] if note else [],
        "note_items": note_items(leg, note),
        "posture": posture_payload(leg),
    }


def note_items(leg, note: str | None) -> list[dict]:
    """The workspace's notes as ``{code, params, message}`` (the same order as ``notes``):
    a page says them in its language from ``note.<code>``."""
    if not note:
        return []
    deg = math.degrees
    return [{"code": "posture_cap_assumed" if leg.posture_assumed else "posture_cap",
             "params": {"posture": leg.posture, "backrest_deg": deg(leg.backrest_rad),
                        "safety_angle_deg": deg(leg.safety_angle_rad),
                        "cap_deg": deg(leg.hip_cap_rad), "entered_deg": deg(leg.hip_max_rad),
                        "assumed": leg.posture_assumed},
             "message": note}]


def posture_payload(leg) -> dict:
    """The posture the hip cap comes from, with whether its angles are assumed."""
    deg = math.degrees
    spec = leg.device.postures[leg.posture]
    return {"posture": leg.posture, "backrest_deg": deg(leg.backrest_rad),
            "safety_angle_deg": deg(leg.safety_angle_rad), "hip_cap_deg": deg(leg.hip_cap_rad),
            "capped": leg.hip_capped, "assumed": leg.posture_assumed,
            "basis": "; ".join(dict.fromkeys(
                (spec.backrest_rad.basis, spec.safety_angle_rad.basis))) if leg.posture_assumed else ""}


@router.post("", response_model=WorkspaceOut)
def create_workspace(req: LegRequest):
    """The patient's variable workspace: arcs S1..S4, the closed outline (CCW, first
    point not repeated), the exact area and the corners (K = S2 and S3)."""
    return FastJSON(workspace_payload(Workspace(to_leg(req.leg, req.device))))


@router.post("/contains", response_model=ContainsOut)
def create_contains(req: ContainsRequest):
    """For each point: inside the workspace, and the hip/knee angles (null where the
    point is beyond the leg's reach)."""
    ws = Workspace(to_leg(req.leg, req.device))
    pts = np.asarray(req.points_mm, dtype=float).reshape(-1, 2) * 1e-3
    inside, hip, knee = ws.joint_angles(pts)
    return FastJSON({"inside": inside, "hip_deg": np.degrees(hip), "knee_deg": np.degrees(knee)})
