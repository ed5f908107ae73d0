"""The 3D view: a viser adapter that draws the orthosis of seed 000 Fig. 1 and the leg.

One :class:`OrthosisScene` owns one ``viser.ViserServer`` bound to 127.0.0.1 on a free
port, in its own thread inside the console process (the app proxies its page and
websocket, :mod:`app.viewer.proxy`).  It is started lazily (:meth:`OrthosisScene.start`)
so an app that never shows the viewer never opens a port.

Frames (DESIGN.md, :mod:`robot.model`): metres, x forward, y lateral, z up; the
sagittal plane ``(x, y_up)`` of the 2D workspace is the world ``(x, y_leg, z)`` with
``y_leg = -lateral_m`` for the right leg and ``+lateral_m`` for the left.  The hip is at
the origin.  The default camera looks at the right side from -y (a side view).

What is drawn (simple primitives placed from :meth:`robot.model.LegModel.frame_placements`
and the ESCM points of :mod:`robot.escm`):

* chair: seat, backrest at the posture's backrest angle, pedestal; the base post of the
  orthosis with hip links 1 and 2 (fixed to the base, carrying the hip axis C1 and the
  screw-nut pivot A1);
* hip ESCM (seed 000 Fig. 2b): the crank triangle B1-C1-D1 fixed to thigh link 1, nut 1
  at A1, lead screw 1 between A1 and B1 (gold, length ``d_LS1``: it shortens as the hip
  flexes) and its tail through the nut (grey);
* thigh links 1 and 2 (telescoping, hand wheel 1), crus links 1 and 2 (hand wheel 2);
* knee ESCM (seed 000 Fig. 4b): bracket B2-D2 on thigh link 2, nut 2 at D2, lead screw 2
  between D2 and E2 (gold, ``d_LS2``; it lengthens as the knee extends), the rest of the
  sliding bar E2F2 (grey), the pivot E2 on the crus;
* ankle joint and foot plate; the patient's thigh, shank and foot as translucent
  segments (and a translucent trunk);
* the workspace outline (blue), the trajectory (orange) and a marker at the current
  target (red), all in the leg's sagittal plane.

Devices without ESCM actuators (``llr-ro-2018``: joint motors) get motor housings at the
hip and knee instead of the screws.

Thread safety: every public method takes the scene's lock; pose updates are grouped in
``server.atomic()`` and flushed, so a browser applies one frame at a time.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from collections.abc import Callable, Sequence
from typing import TypeVar

import numpy as np

from robot.devices import Device, get_device
from robot.escm import HipESCM, KneeESCM
from robot.leg import Leg, ankle_height_range_mm, forward_kinematics
from robot.model import build_model
from robot.workspace import Workspace

from ..convert import leg_from_rest
from ..i18n import text
from .base import AXIS_Y, Rig, SceneNode, ViserScene, legend_items, wxyz_from_matrix

T = TypeVar("T")

__all__ = ["OrthosisScene", "LegRig", "SIDE_VIEW", "DEMO_LEG", "sagittal_to_world", "legend_md"]

log = logging.getLogger("rehab_console.scene")

#: The leg shown before any patient is chosen (orthosis-2014, full device ranges).
DEMO_LEG = {"thigh_mm": 350.0, "shank_mm": 380.0, "hip_min_deg": 0.0, "hip_max_deg": 70.0,
            "knee_min_deg": -130.0, "knee_max_deg": -10.0}

#: Side-view camera preset: from the right (-y), looking at the middle of the scene.
SIDE_VIEW = {"position": (0.22, -2.35, 0.02), "look_at": (0.22, 0.0, 0.02),
             "up": (0.0, 0.0, 1.0), "fov_deg": 38.0}
#: What the side view must show across a canvas narrower than the preset frames (x, m):
#: the bench, the stand and the leg's reach, with a tenth to spare (the 2D workspace and
#: the 3D view side by side give the view a tall, narrow canvas)
SIDE_VIEW_SPAN_X = (-1.0, 0.82)
SIDE_VIEW_SPARE = 1.1


def side_view_for(width_px: int, height_px: int) -> tuple[tuple, tuple]:
    """The side view's (position, look_at) for a canvas of that size: the preset where it
    shows :data:`SIDE_VIEW_SPAN_X` across the canvas; else farther back along -y, looking
    at the span's middle, until it does (the vertical field of view is fixed)."""
    d0 = -SIDE_VIEW["position"][1]
    if width_px <= 0 or height_px <= 0:
        return SIDE_VIEW["position"], SIDE_VIEW["look_at"]
    lo, hi = SIDE_VIEW_SPAN_X
    half = (hi - lo) / 2 * SIDE_VIEW_SPARE
    tan_h = width_px / height_px * math.tan(math.radians(SIDE_VIEW["fov_deg"]) / 2)
    x0 = SIDE_VIEW["look_at"][0]
    if max(x0 - lo, hi - x0) * SIDE_VIEW_SPARE <= d0 * tan_h:
        return SIDE_VIEW["position"], SIDE_VIEW["look_at"]
    xm, z = (lo + hi) / 2, SIDE_VIEW["look_at"][2]
    return (xm, -max(d0, half / tan_h), z), (xm, 0.0, z)

# colours (RGB); colour is never the only cue: the GUI panel has a legend in words
ALU = (168, 174, 184)
ALU_DARK = (120, 126, 138)
SCREW = (222, 170, 40)
SCREW_TAIL = (110, 104, 92)
NUT = (44, 70, 140)
CHAIR = (92, 98, 110)
CUSHION = (70, 120, 140)
SKIN = (236, 188, 150)
WORKSPACE = (30, 100, 220)
TRAJECTORY = (235, 120, 20)
TARGET = (215, 25, 80)
GHOST = (150, 150, 165)  # a run's planned pose beside the measured one

LEG_OPACITY = 0.38
LATERAL_M = 0.10          # hip to the leg's sagittal plane
LINK_OFFSET_M = 0.085     # leg plane -> thigh/crus links (outwards)
MECH_OFFSET_M = 0.11      # leg plane -> ESCMs (outermost, nearest the side camera)
BASE_OFFSET_M = 0.065     # leg plane -> base brackets (hip links 1 and 2)
ANKLE_HEIGHT_M = 0.075    # ankle axis above the sole when the device gives none

# the GUI panel's words: the pages' catalogue (static/i18n/<lang>.json, keys scene3d.*), in
# the language of the page that opened the view last (GET /viewer/?lang=zh), as the ankle's
LEGEND_KEYS = ("screws", "links", "patient", "lines", "ghost")        # an ESCM device
LEGEND_MOTORS_KEYS = ("motors", "patient", "lines", "ghost")          # motors at the joints


def legend_md(device: Device | None, lang: str = "en") -> str:
    """The legend for ``device`` in ``lang``: lead screws only where it has them."""
    keys = LEGEND_KEYS if device is None or device.actuator_kind == "escm" else LEGEND_MOTORS_KEYS
    return legend_items(lang, "scene3d", keys)


def sagittal_to_world(points_m, y_m: float) -> np.ndarray:
    """Sagittal ``(x, y_up)`` points ``(N, 2)`` -> world ``(x, y_m, y_up)`` ``(N, 3)``."""
    p = np.asarray(points_m, dtype=float).reshape(-1, 2)
    return np.column_stack([p[:, 0], np.full(len(p), float(y_m)), p[:, 1]])


def _quat_y(a: float) -> tuple[float, float, float, float]:
    """Rotation about +y by ``a`` (rad), wxyz."""
    return (math.cos(0.5 * a), 0.0, math.sin(0.5 * a), 0.0)


def _segment(p, q) -> tuple[float, float, float, float, float]:
    """Midpoint (x, z), length, and the in-plane direction (dx, dz) of p -> q."""
    px, pz = float(p[0]), float(p[1])
    qx, qz = float(q[0]), float(q[1])
    dx, dz = qx - px, qz - pz
    n = math.hypot(dx, dz)
    if n < 1e-12:
        return 0.5 * (px + qx), 0.5 * (pz + qz), 0.0, 1.0, 0.0
    return 0.5 * (px + qx), 0.5 * (pz + qz), n, dx / n, dz / n


def cylinder_pose(p, q, y: float) -> tuple[tuple[float, float, float], tuple, float]:
    """(position, wxyz, height) of a viser cylinder (axis = its z) from p to q (x, z)."""
    mx, mz, n, ux, uz = _segment(p, q)
    return (mx, y, mz), _quat_y(math.atan2(ux, uz)), max(n, 1e-6)


def box_pose(p, q, y: float) -> tuple[tuple[float, float, float], tuple, float]:
    """(position, wxyz, length) of a box whose x runs from p to q (x, z)."""
    mx, mz, n, ux, uz = _segment(p, q)
    return (mx, y, mz), _quat_y(-math.atan2(uz, ux)), max(n, 1e-6)


def _rot2(angle: float, v) -> tuple[float, float]:
    c, s = math.cos(angle), math.sin(angle)
    return (c * v[0] - s * v[1], s * v[0] + c * v[1])


def _pt(points: dict, key: str) -> tuple[float, float]:
    x, y = points[key]
    return float(np.asarray(x)), float(np.asarray(y))


def _escm(device: Device) -> tuple[HipESCM | None, KneeESCM | None]:
    try:
        return HipESCM.from_device(device), KneeESCM.from_device(device)
    except Exception:  # a motor-driven device (no ESCM): draw motors instead
        return None, None


def _ankle_height(device: Device) -> float:
    rng = ankle_height_range_mm(device)   # (the device's raw is a read-only mapping)
    if rng is not None:
        return 0.5 * (rng[0] + rng[1]) * 1e-3
    return ANKLE_HEIGHT_M


class LegRig(Rig):
    """One leg with its orthosis: geometry (pure) and the viser nodes (when drawn).

    Args:
        leg: the patient's leg; its ``side`` chooses the plane (right: -y, left: +y).
        device: the device (ESCM constants; ankle height).
        root: the scene-tree prefix (``/right``, ``/left``).
    """

    def __init__(self, leg: Leg, device: Device, root: str, *, lateral_m: float = LATERAL_M):
        self.leg = leg
        self.device = device
        self.root = root
        self.model = build_model(leg, lateral_m=lateral_m)
        self.y_leg = self.model.hip_y_m
        self.out = -1.0 if leg.side == "right" else 1.0   # outwards, away from the body
        self.hip_escm, self.knee_escm = _escm(device)
        # the foot plate is the pedal: with the pedal as the end point it sits at the
        # leg's pedal offset, so the target (forward kinematics of the crus) is on it
        self.ankle_height_m = (leg.pedal_offset_m if leg.end_point == "pedal"
                               else _ankle_height(device))
        self.nodes: dict[str, SceneNode] = {}
        if self.hip_escm is not None:
            h0, h1 = leg.hip_range_rad
            hs = np.linspace(min(h0, 0.0), max(h1, math.radians(130.0)), 261)
            self.screw1_total_m = float(np.max(self.hip_escm.screw_length_m(hs))) + 0.04
        else:
            self.screw1_total_m = 0.0

    # -- lateral planes (local y of the link frames, which keep the world's y) ------
    def dy(self, offset_m: float) -> float:
        return self.out * offset_m

    # -- geometry in the sagittal plane (pure; tested without a browser) -----------------
    def hip_points(self, hip: float) -> dict[str, tuple[float, float]]:
        """A1, B1, C1, D1 of the hip ESCM, sagittal, hip joint at the origin (m)."""
        if self.hip_escm is None:
            return {}
        pts = self.hip_escm.points_m(hip)
        cx, cy = _pt(pts, "C1")
        return {k: (_pt(pts, k)[0] - cx, _pt(pts, k)[1] - cy) for k in pts}

    def knee_points_thigh(self, knee: float) -> dict[str, tuple[float, float]]:
        """B2, C2, D2, E2, F2 of the knee ESCM in the thigh frame (along, normal), m.

        seed 000 Fig. 4b has the thigh at 45 deg and the knee C2 at ``l_thigh``
        (400 mm) from the hip; the mechanism is rigid with the knee, so each point is
        turned by -45 deg about C2 and put at this patient's knee ``(l1, 0)``.
        """
        if self.knee_escm is None:
            return {}
        pts = self.knee_escm.points_m(knee)
        cx, cy = _pt(pts, "C2")
        l1 = self.leg.thigh_m
        out = {}
        for k in ("B2", "C2", "D2", "E2", "F2"):
            x, y = _pt(pts, k)
            a, n = _rot2(-math.pi / 4.0, (x - cx, y - cy))
            out[k] = (l1 + a, n)
        return out

    def compute_pose(self, hip: float, knee: float, ankle: float = 0.0,
                     target_m: Sequence[float] | None = None) -> dict[str, dict]:
        """Transforms of every moving node at a pose: ``name -> {position, wxyz[, height]}``.

        World nodes: ``thigh``, ``shank``, ``foot`` (frames, from pinocchio),
        ``target``, ``screw1``, ``screw1_tail``, ``nut1``; thigh-frame nodes:
        ``screw2``, ``screw2_tail``, ``nut2``.  Heights are the screw lengths (m).
        """
        fp = self.model.frame_placements([hip, knee, ankle])
        out: dict[str, dict] = {}
        for name in ("thigh", "shank", "foot"):
            m = fp[name]
            out[name] = {"position": tuple(float(v) for v in m[:3, 3]),
                         "wxyz": wxyz_from_matrix(m[:3, :3])}
        if target_m is None:
            target_m = forward_kinematics(self.leg, hip, knee)
        out["target"] = {"position": (float(target_m[0]), self.y_leg, float(target_m[1]))}
        y_mech = self.y_leg + self.dy(MECH_OFFSET_M)
        if self.hip_escm is not None:
            hp = self.hip_points(hip)
            a1, b1 = hp["A1"], hp["B1"]
            pos, q, length = cylinder_pose(a1, b1, y_mech)
            out["screw1"] = {"position": pos, "wxyz": q, "height": length}
            _, _, _, ux, uz = _segment(b1, a1)
            tail = max(self.screw1_total_m - length, 1e-4)
            end = (a1[0] + ux * tail, a1[1] + uz * tail)
            pos, q, h = cylinder_pose(a1, end, y_mech)
            out["screw1_tail"] = {"position": pos, "wxyz": q, "height": h}
            pos, q, _ = box_pose(a1, b1, y_mech)
            out["nut1"] = {"position": (a1[0], y_mech, a1[1]), "wxyz": q}
        if self.knee_escm is not None:
            kp = self.knee_points_thigh(knee)
            d2, e2, f2 = kp["D2"], kp["E2"], kp["F2"]
            y_loc = self.dy(MECH_OFFSET_M)
            pos, q, length = cylinder_pose(e2, d2, y_loc)
            out["screw2"] = {"position": pos, "wxyz": q, "height": length}
            pos, q, h = cylinder_pose(d2, f2, y_loc)
            out["screw2_tail"] = {"position": pos, "wxyz": q, "height": h}
            _, q, _ = box_pose(e2, d2, y_loc)
            out["nut2"] = {"position": (d2[0], y_loc, d2[1]), "wxyz": q}
        return out

    # -- drawing ---------------------------------------------------------------------
    def draw(self, scene, *, workspace: bool = True) -> None:
        """Add every node of this rig to ``scene`` (a viser SceneApi); ``workspace``
        false leaves the outline out (the mirrored leg's would duplicate it)."""
        r = self.root
        leg, c = self.leg, self.model.chain
        l1, l2 = leg.thigh_m, leg.shank_m
        y0 = self.y_leg
        add = self._add
        add("root", "frame", scene.add_frame(r, show_axes=False))

        # hip links 1 and 2 on the base post (fixed), hip axis
        y_base = y0 + self.dy(BASE_OFFSET_M)
        y_mech = y0 + self.dy(MECH_OFFSET_M)
        hp = self.hip_points(0.0)
        a1 = hp.get("A1", (-0.15, -0.158))
        post_x = min(a1[0], 0.0) - 0.07
        floor_z = self.floor_z()
        self._box(scene, "base_post", (post_x, floor_z), (post_x, 0.03), y_base, 0.03, 0.05, CHAIR)
        self._box(scene, "base_foot", (post_x - 0.12, floor_z + 0.01), (post_x + 0.12, floor_z + 0.01),
                  y_base, 0.12, 0.02, CHAIR)
        self._box(scene, "hip_link1", (post_x, 0.0), (0.0, 0.0), y_base, 0.012, 0.035, ALU_DARK)
        self._axis(scene, "hip_axis", (0.0, 0.0), y0, y_mech, 0.018, ALU_DARK)
        if self.hip_escm is not None:
            self._box(scene, "hip_link2", (post_x, a1[1]), a1, y_base, 0.012, 0.035, ALU_DARK)
            self._axis(scene, "a1_pin", a1, y_base, y_mech, 0.01, ALU_DARK)
        else:
            self._motor(scene, "hip_motor", (0.0, 0.0), y_mech)

        # thigh (a frame placed from pinocchio each tick) and what rides on it
        th = self._segment(scene, "thigh", l1, 0.058, (0.032, 0.026), "hand_wheel1", 0.022)
        self._axis(scene, "thigh/knee_axis", (l1, 0.0), 0.0, self.dy(MECH_OFFSET_M), 0.016, ALU_DARK)
        if self.hip_escm is not None:
            # crank triangle B1-C1-D1 (rigid with thigh link 1): constant in the thigh frame
            b1, d1 = hp["B1"], hp["D1"]
            ym = self.dy(MECH_OFFSET_M)
            self._box(scene, "thigh/crank_cb", (0.0, 0.0), b1, ym, 0.012, 0.022, ALU_DARK)
            self._box(scene, "thigh/crank_bd", b1, d1, ym, 0.012, 0.022, ALU_DARK)
            self._box(scene, "thigh/crank_dc", d1, (0.0, 0.0), ym, 0.012, 0.022, ALU_DARK)
            self._axis(scene, "thigh/b1_pin", b1, self.dy(MECH_OFFSET_M - 0.012),
                       self.dy(MECH_OFFSET_M + 0.012), 0.009, ALU_DARK)
        if self.knee_escm is not None:
            kp = self.knee_points_thigh(-math.pi / 2.0)
            ym = self.dy(MECH_OFFSET_M)
            self._box(scene, "thigh/knee_bracket", kp["B2"], kp["D2"], ym, 0.012, 0.022, ALU_DARK)
            self._box(scene, "thigh/bracket_foot", kp["B2"], (kp["B2"][0], 0.0),
                      self.dy(LINK_OFFSET_M + 0.012), 0.012, 0.02, ALU_DARK)
            self._screw(scene, th, 2, (0.05, 0.026, 0.03), 0.0075, 0.005)
        else:
            self._motor(scene, "thigh/knee_motor", (l1, 0.0), self.dy(MECH_OFFSET_M))

        # shank (crus) frame
        self._segment(scene, "shank", l2, 0.043, (0.03, 0.024), "hand_wheel2", 0.02)
        self._axis(scene, "shank/ankle_axis", (l2, 0.0), self.dy(0.03), self.dy(LINK_OFFSET_M + 0.012),
                   0.012, ALU_DARK)
        if self.knee_escm is not None:
            c2 = self.knee_escm.c2_m
            self._box(scene, "shank/e2_arm", (0.0, 0.0), (c2, 0.0), self.dy(MECH_OFFSET_M),
                      0.012, 0.02, ALU_DARK)
            self._axis(scene, "shank/e2_pin", (c2, 0.0), self.dy(LINK_OFFSET_M),
                       self.dy(MECH_OFFSET_M + 0.012), 0.008, ALU_DARK)

        # foot frame: x towards the toes, z up from the sole
        ft = f"{r}/foot"
        add("foot", "frame", scene.add_frame(ft, show_axes=False))
        ha = self.ankle_height_m
        heel, toe = c.heel_m, c.toe_m
        add("foot_leg", "box", scene.add_box(
            f"{ft}/leg", color=SKIN, opacity=LEG_OPACITY, dimensions=(toe - heel, 0.085, 0.7 * ha),
            position=(0.5 * (heel + toe), 0.0, -0.6 * ha), cast_shadow=False))
        add("foot_plate", "box", scene.add_box(
            f"{ft}/plate", color=ALU, dimensions=(toe - heel + 0.03, 0.13, 0.012),
            position=(0.5 * (heel + toe), self.dy(0.01), -ha - 0.006)))
        self._box(scene, "foot/strut", (0.0, 0.0), (0.0, -ha), self.dy(LINK_OFFSET_M + 0.012),
                  0.012, 0.02, ALU)
        self._box(scene, "foot/plate_arm", (heel, -ha), (0.0, -ha), self.dy(LINK_OFFSET_M + 0.012),
                  0.012, 0.016, ALU)

        # hip ESCM moving parts (world)
        if self.hip_escm is not None:
            self._screw(scene, r, 1, (0.06, 0.03, 0.034), 0.008, 0.0055)

        # workspace outline, trajectory, target (the leg's sagittal plane)
        try:
            outline = Workspace(leg).outline() if workspace else None
            if outline is not None:
                add("workspace", "lines", scene.add_line_segments(
                    f"{r}/workspace", _closed_segments(outline, y0), colors=WORKSPACE,
                    thickness=2.5, thickness_units="screen"))
        except Exception:  # never let a drawing problem break the viewer
            log.exception("workspace outline not drawn")
        add("target", "sphere", scene.add_icosphere(f"{r}/target", radius=0.022, color=TARGET))

    def floor_z(self) -> float:
        """The floor: below the lowest reachable ankle by the ankle height and a margin."""
        return -(self.leg.shank_m + self.ankle_height_m + 0.06)


    def set_trajectory(self, scene, points_m: np.ndarray | None) -> None:
        old = self.nodes.pop("trajectory", None)
        if old is not None:
            old.handle.remove()
        if points_m is None or len(points_m) < 2:
            return
        segs = _open_segments(points_m, self.y_leg)
        self._add("trajectory", "lines", scene.add_line_segments(
            f"{self.root}/trajectory", segs, colors=TRAJECTORY, thickness=4.0,
            thickness_units="screen"))


    def set_ghost(self, scene, hip: float | None, knee: float = 0.0) -> None:
        """The planned pose of a run as a grey stick leg (hip, knee, ankle) beside the
        measured one; ``hip=None`` removes it."""
        old = self.nodes.pop("ghost", None)
        if old is not None:
            old.handle.remove()
        if hip is None:
            return
        l1, l2 = self.leg.thigh_m, self.leg.crus_m   # to the end point (ankle or pedal)
        pts = np.array([[0.0, 0.0], [l1 * math.cos(hip), l1 * math.sin(hip)],
                        [l1 * math.cos(hip) + l2 * math.cos(hip + knee),
                         l1 * math.sin(hip) + l2 * math.sin(hip + knee)]])
        self._add("ghost", "lines", scene.add_line_segments(
            f"{self.root}/ghost", _open_segments(pts, self.y_leg), colors=GHOST, thickness=7.0,
            thickness_units="screen"))

    # -- primitives ------------------------------------------------------------------

    def _name(self, key: str) -> str:
        return f"{self.root}/{key}"

    def _segment(self, scene, name, length, leg_radius, link_thick, wheel, wheel_radius) -> str:
        """A leg segment's frame ``{root}/{name}`` (placed from pinocchio each tick) with the
        patient's segment (translucent) and telescoping links 1 and 2 (thicknesses
        ``link_thick``) joined by the hand wheel ``wheel``; returns the frame's path."""
        frame = self._name(name)
        self._add(name, "frame", scene.add_frame(frame, show_axes=False))
        self._add(f"{name}_leg", "cyl", scene.add_cylinder(
            f"{frame}/leg", radius=leg_radius, height=length, color=SKIN, opacity=LEG_OPACITY,
            wxyz=_quat_y(math.pi / 2.0), position=(0.5 * length, 0.0, 0.0), cast_shadow=False))
        self._box(scene, f"{name}/link1", (0.0, 0.0), (0.6 * length, 0.0), self.dy(LINK_OFFSET_M),
                  0.012, link_thick[0], ALU)
        self._box(scene, f"{name}/link2", (0.4 * length, 0.0), (length, 0.0),
                  self.dy(LINK_OFFSET_M + 0.012), 0.012, link_thick[1], ALU)
        self._axis(scene, f"{name}/{wheel}", (0.5 * length, 0.0), self.dy(LINK_OFFSET_M + 0.018),
                   self.dy(LINK_OFFSET_M + 0.034), wheel_radius, NUT)
        return frame

    def _screw(self, scene, parent: str, n: int, nut_dims, radius: float, tail_radius: float) -> None:
        """ESCM ``n``'s moving parts under ``parent``: ``nut{n}``, the lead screw ``screw{n}``
        and its tail ``screw{n}_tail`` (placed, and the screws' lengths set, by
        :meth:`compute_pose`)."""
        self._add(f"nut{n}", "box", scene.add_box(f"{parent}/nut{n}", color=NUT, dimensions=nut_dims))
        self._add(f"screw{n}", "cyl", scene.add_cylinder(f"{parent}/screw{n}", radius=radius, height=0.1,
                                                         color=SCREW))
        self._add(f"screw{n}_tail", "cyl", scene.add_cylinder(f"{parent}/screw{n}_tail", radius=tail_radius,
                                                              height=0.1, color=SCREW_TAIL))

    def _box(self, scene, key, p, q, y, width_y, thick, color, opacity=None):
        pos, wxyz, length = box_pose(p, q, y)
        self._add(key, "box", scene.add_box(self._name(key), color=color,
                                            dimensions=(length, width_y, thick), wxyz=wxyz,
                                            position=pos, opacity=opacity))

    def _axis(self, scene, key, p, y_from, y_to, radius, color):
        """A pin/axle along y at sagittal point p, from y_from to y_to."""
        self._add(key, "cyl", scene.add_cylinder(
            self._name(key), radius=radius, height=max(abs(y_to - y_from), 1e-3), color=color,
            wxyz=AXIS_Y, position=(float(p[0]), 0.5 * (y_from + y_to), float(p[1]))))

    def _motor(self, scene, key, p, y):
        self._add(key, "cyl", scene.add_cylinder(
            self._name(key), radius=0.045, height=0.06, color=NUT, wxyz=AXIS_Y,
            position=(float(p[0]), y, float(p[1]))))


def _open_segments(points_m, y: float) -> np.ndarray:
    p = sagittal_to_world(points_m, y)
    return np.stack([p[:-1], p[1:]], axis=1).astype(np.float32)


def _closed_segments(points_m, y: float) -> np.ndarray:
    p = sagittal_to_world(points_m, y)
    return np.stack([p, np.roll(p, -1, axis=0)], axis=1).astype(np.float32)


def _as_device(device: Device | str | None, leg: Leg) -> Device:
    if isinstance(device, Device):
        return device
    return leg.device if device is None else get_device(device)


class OrthosisScene(ViserScene):
    """The viser server and everything drawn in it (see the module docstring).

    Args:
        host: bind address of viser's own server (keep loopback: the app proxies it).
        port: 0 picks a free port.
        lateral_m: hip to each leg's sagittal plane (the right leg at -y).
    """

    prefix = "scene3d"    # the panel's words: scene3d.* of the pages' catalogue
    camera_key = "side"

    def __init__(self, *, host: str = "127.0.0.1", port: int = 0, lateral_m: float = LATERAL_M):
        super().__init__(host=host, port=port)
        self.lateral_m = float(lateral_m)
        self._leg: Leg | None = None
        self._device: Device | None = None
        self._trajectory: np.ndarray | None = None
        self._pose: tuple[float, float, float] | None = None
        self._pose_left: tuple[float, float, float] | None = None
        self._ghost: tuple[float, float] | None = None
        self._target: tuple[float, float] | None = None
        self._bilateral = False
        self._phase = 0.5
        self._rigs: dict[str, LegRig] = {}
        self._static: list = []
        self._gui_both = None

    # -- lifecycle (ViserScene) ------------------------------------------------------------
    def _on_start(self) -> None:
        self._apply_camera_preset()
        self._build_gui()
        if self._leg is None:
            self._leg = leg_from_rest(**DEMO_LEG)
        self._rebuild()

    def _on_stop(self) -> None:
        self._rigs.clear()
        self._static.clear()
        self._gui_both = None

    @property
    def legend_md(self) -> str:
        """The GUI legend of the shown device, in the panel's language."""
        leg = self._leg
        return legend_md(self._device or (None if leg is None else _as_device(None, leg)), self.lang)

    # -- public drawing API --------------------------------------------------------------
    def set_leg(self, leg: Leg, device: Device | str | None = None) -> None:
        """Show ``leg`` on ``device`` (default: the leg's device); redraws everything."""
        with self._lock:
            self._leg = leg
            self._device = _as_device(device, leg)
            if self._server is not None:
                self._rebuild()

    def preview(self, leg: Leg, device: Device | str | None = None) -> bool:
        """Show ``leg`` on ``device`` at rest with no trajectory (what the console's form
        holds while nothing plays); False if that is what is shown already."""
        with self._lock:
            dev = _as_device(device, leg)
            if (self._leg == leg and self._device == dev and self._trajectory is None
                    and self._pose is None):
                return False
            self._leg, self._device = leg, dev
            self._trajectory = None
            self._pose = self._pose_left = None
            self._target = None
            if self._server is not None:
                self._rebuild()
            return True

    def set_trajectory(self, points_m) -> None:
        """Draw the trajectory ``(N, 2)`` sagittal metres (``None`` clears it)."""
        with self._lock:
            self._trajectory = None if points_m is None else \
                np.array(points_m, dtype=float).reshape(-1, 2)
            if self._server is not None:
                with self._server.atomic():
                    for rig in self._rigs.values():
                        rig.set_trajectory(self._server.scene, self._trajectory)

    def set_bilateral(self, enabled: bool, phase: float = 0.5) -> None:
        """Show both legs (mirrored); the left one plays ``phase`` of a period later."""
        with self._lock:
            enabled, phase = bool(enabled), float(phase) % 1.0
            if enabled == self._bilateral and phase == self._phase:
                return
            self._bilateral, self._phase = enabled, phase
            box = self._gui_both
            if box is not None and bool(box.value) != enabled:
                box.value = enabled
            if self._server is not None:
                self._rebuild()

    @property
    def bilateral(self) -> bool:
        return self._bilateral

    @property
    def phase(self) -> float:
        return self._phase

    def set_pose(self, hip: float, knee: float, ankle: float = 0.0, *,
                 target_m: Sequence[float] | None = None,
                 left: Sequence[float] | None = None,
                 left_target_m: Sequence[float] | None = None) -> None:
        """Move the leg (rad); ``target_m`` the marker (default: FK of hip and knee);
        ``left`` = (hip, knee[, ankle]) of the mirrored leg when bilateral (default: the
        same pose).  One atomic, flushed update."""
        with self._lock:
            self._pose = (float(hip), float(knee), float(ankle))
            self._target = None if target_m is None else (float(target_m[0]), float(target_m[1]))
            if left is not None:
                lp = tuple(float(v) for v in left)
                self._pose_left = (lp[0], lp[1], lp[2] if len(lp) > 2 else 0.0)
            else:
                self._pose_left = None
            if self._server is None:
                return
            right = self._rigs.get("right")
            poses = []
            if right is not None:
                poses.append((right, right.compute_pose(*self._pose, target_m=self._target)))
            lrig = self._rigs.get("left")
            if lrig is not None:
                lp = self._pose_left or self._pose
                lt = left_target_m if left is not None else self._target
                poses.append((lrig, lrig.compute_pose(*lp, target_m=lt)))
            with self._server.atomic():
                for rig, pose in poses:
                    rig.apply_pose(pose)
            self._server.flush()
            self.poses_sent += 1

    def show_frame(self, frame) -> None:
        """A :class:`app.viewer.player.Frame` -> :meth:`set_pose` (the player's callback)."""
        left = left_target = None
        if self._bilateral and frame.periodic:
            # the mirrored leg half a period later: only for a motion that loops (its
            # passes join at rest); otherwise it mirrors the same pose (never a jump)
            d = frame.duration_s
            t = math.fmod(frame.t_s + self._phase * d, d) if d > 0 else frame.t_s
            left = frame.pose_at(t)
        self.set_pose(frame.hip_rad, frame.knee_rad, frame.ankle_rad, target_m=frame.point_m,
                      left=left, left_target_m=left_target)

    def show_run(self, measured_q, planned_q) -> None:
        """A run's sample: the leg at the measured pose (rad: hip, knee[, ankle]), the
        planned pose as a grey ghost (``planned_q=None`` removes the ghost)."""
        self.set_pose(*[float(v) for v in measured_q][:3])
        with self._lock:
            self._ghost = None if planned_q is None else (float(planned_q[0]), float(planned_q[1]))
            if self._server is None:
                return
            right = self._rigs.get("right")
            if right is not None:
                with self._server.atomic():
                    right.set_ghost(self._server.scene, *(self._ghost or (None,)))
                self._server.flush()

    def ghost_pose(self) -> tuple[float, float] | None:
        """The planned pose shown as the ghost of a run (None: no ghost)."""
        return self._ghost

    def current_pose(self) -> tuple[float, float, float] | None:
        return self._pose

    def read_shown(self, read: Callable[[OrthosisScene], T]) -> T:
        """``read(self)`` while no pose update is half applied: the pose and the rigs'
        handles it reads belong to the same update (a frame may be arriving)."""
        with self._lock:
            return read(self)

    def rig(self, side: str = "right") -> LegRig | None:
        return self._rigs.get(side)

    # -- internals -------------------------------------------------------------------
    def _fit_camera_to(self, client) -> None:
        position, _ = side_view_for(int(client.camera.image_width), int(client.camera.image_height))
        if position != SIDE_VIEW["position"]:
            self._apply_camera_preset(client)

    def _camera_preset(self, client=None) -> dict:
        """The side view: the preset, or for a viewer the one that frames its canvas."""
        if client is None:
            return SIDE_VIEW
        position, look_at = side_view_for(int(client.camera.image_width), int(client.camera.image_height))
        return {**SIDE_VIEW, "position": position, "look_at": look_at}

    def _build_view_controls(self, gui) -> None:
        """After the side-view button: the "both legs" checkbox."""
        lang = self.lang
        both = gui.add_checkbox(text(lang, "scene3d.both"), initial_value=self._bilateral,
                                hint=text(lang, "scene3d.both.hint"))
        self._gui_both = both

        @both.on_update
        def _(event) -> None:
            if bool(both.value) != self._bilateral:
                self.run_in_context(self.set_bilateral, bool(both.value), self._phase)

    def _rebuild(self) -> None:
        """Redraw everything from the stored state (lock held, server running)."""
        server = self._server
        leg = self._leg or leg_from_rest(**DEMO_LEG)
        device = self._device or _as_device(None, leg)
        scene = server.scene
        self._update_legends()
        with server.atomic():
            for rig in self._rigs.values():
                rig.remove()
            self._rigs.clear()
            for h in self._static:
                try:
                    h.remove()
                except Exception:
                    pass
            self._static.clear()
            right = LegRig(dataclasses.replace(leg, side="right"), device, "/right",
                           lateral_m=self.lateral_m)
            right.draw(scene)
            self._rigs["right"] = right
            if self._bilateral:
                left = LegRig(dataclasses.replace(leg, side="left"), device, "/left",
                              lateral_m=self.lateral_m)
                left.draw(scene, workspace=False)
                self._rigs["left"] = left
            self._draw_static(scene, leg, right)
            for rig in self._rigs.values():
                rig.set_trajectory(scene, self._trajectory)
            pose = self._pose or _rest_pose(leg)
            right.apply_pose(right.compute_pose(*pose, target_m=self._target))
            if "left" in self._rigs:
                lp = self._pose_left or pose
                self._rigs["left"].apply_pose(self._rigs["left"].compute_pose(*lp))
        server.flush()

    def _draw_static(self, scene, leg: Leg, rig: LegRig) -> None:
        """Chair (seat, backrest, pedestal), floor grid, the patient's trunk."""
        add = self._static.append
        floor = rig.floor_z()
        half_w = self.lateral_m + 0.04
        seat_z = -0.1
        add(scene.add_box("/chair/seat", color=CUSHION, dimensions=(0.42, 2 * half_w, 0.05),
                          position=(-0.19, 0.0, seat_z - 0.025)))
        add(scene.add_box("/chair/pedestal", color=CHAIR, dimensions=(0.08, 0.12, seat_z - 0.05 - floor),
                          position=(-0.22, 0.0, 0.5 * (seat_z - 0.05 + floor))))
        add(scene.add_box("/chair/foot", color=CHAIR, dimensions=(0.5, 0.4, 0.02),
                          position=(-0.22, 0.0, floor + 0.01)))
        b = leg.backrest_rad
        u = (math.cos(b), math.sin(b))
        behind = _rot2(math.pi / 2.0, u)           # from the trunk towards the backrest
        start = (0.13 * behind[0] + 0.05 * u[0], 0.13 * behind[1] + 0.05 * u[1])
        end = (start[0] + 0.62 * u[0], start[1] + 0.62 * u[1])
        pos, wxyz, length = box_pose(start, end, 0.0)
        add(scene.add_box("/chair/backrest", color=CUSHION, dimensions=(length, 2 * half_w, 0.05),
                          position=pos, wxyz=wxyz))
        pos, wxyz, h = cylinder_pose((0.02 * u[0], 0.02 * u[1]), (0.5 * u[0], 0.5 * u[1]), 0.0)
        add(scene.add_cylinder("/patient/trunk", radius=0.12, height=h, color=SKIN,
                               opacity=0.22, position=pos, wxyz=wxyz, cast_shadow=False))
        add(scene.add_grid("/floor", width=2.4, height=1.6, plane="xy", cell_size=0.1,
                           section_size=0.5, position=(0.2, 0.0, floor)))
        # a millimetre-free scale for the sagittal plane: 10 cm cells behind the leg
        add(scene.add_grid("/sagittal_grid", width=1.6, height=1.2, plane="xz", cell_size=0.1,
                           section_size=0.5, cell_color=(225, 228, 235), section_color=(190, 195, 205),
                           position=(0.3, abs(rig.y_leg) + 0.25, 0.0)))


def _rest_pose(leg: Leg) -> tuple[float, float, float]:
    """A comfortable pose inside the ranges: hip mid-range, knee -90 deg (clamped)."""
    h0, h1 = leg.hip_range_rad
    k0, k1 = leg.knee_range_rad
    hip = 0.5 * (h0 + h1)
    knee = min(max(-math.pi / 2.0, k0), k1)
    return hip, knee, 0.0
