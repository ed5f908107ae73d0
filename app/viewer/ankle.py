"""The 3D view of the ankle trainer: a viser adapter that draws seed 003's 2R1T mechanism.

One :class:`AnkleScene` owns one ``viser.ViserServer`` (loopback, a free port, its own
thread), started lazily like :class:`app.viewer.leg.OrthosisScene`; a paced player animates it
through :meth:`AnkleScene.show_frame`.  The geometry is :func:`robot.ankle.kinematics.mechanism_points`
(eq. 1-7 of :mod:`robot.ankle`): the same joint centres the ankle page's 2D views
draw (``static/js/ankle/main.js``, ``drawViews``).

Frames and scale: the base frame K of :mod:`robot.ankle` (origin O at the base
centre, x towards B1, z up), world z up.  Seed 003 gives every length in units of a1 (the
platform radius of the RRR limbs) and no absolute size, so the scene multiplies every
length by ``a1_m`` (default 0.07 m: the foot plate, 3.6 a1 long, is then about 0.25 m);
the legend says so.

What is drawn (:class:`AnkleRig`):

* the base: a thin plate under the four base joints B1..B4 (white spheres on pedestals),
  the vertical slider rails of the P-S-S limbs at B2, B4 (``B_k - 0.3 z`` to
  ``B_k + 2.2 z``, stretched to cover the sliders' travel over the task workspace), the
  bearings of the bracket's axle along base x;
* the bracket (dark grey), turning by psi about base x: a beam B3-B1 carrying the RRR
  motors (short cylinders along v at B1, B3) and the sleeve of the passive limb's P joint;
  the passive R-P-R limb: a rod from O to O' along w0 and the R joint (a pin along v) at O';
* limbs 1 and 3 (blue, planar RRR in the bracket plane): link l11 from B_i to P_i, link
  l21 from P_i to A_i; limbs 2 and 4 (purple, P-S-S): the slider (a box on the rail at
  P_i), its stroke from B_i to P_i, the rod l22 from P_i to A_i; a white sphere at every
  P_i and A_i;
* the moving platform (green rhombus through A1..A4) and the foot plate (tan box,
  1.8 a1 each way along u, 0.7 a1 each way along v, lifted 0.12 a1 along w), with small
  u/v/w axes (red/green/blue) and a marker at the toe, ``O' + 1.8 a1 u + 0.12 a1 w``;
  both plates turn red while the requested pose does not assemble (the last good pose
  stays on screen);
* the toe's trace along the exercise (orange line segments, :meth:`AnkleScene.set_path`).

Moving nodes are updated through their handles (``position``/``wxyz``, and ``height``
for the P-S-S strokes), never re-added, so one frame is a handful of small messages.

Thread safety: every public method takes the scene's lock; pose updates are grouped in
``server.atomic()`` and flushed, so a browser applies one frame at a time.
"""

from __future__ import annotations

import contextlib
import logging
import math

import numpy as np

from robot.ankle import (
    PSI_RANGE_RAD,
    TABLE2_LAMBDAS,
    THETA_RANGE_RAD,
    AnkleDesign,
    make_design,
    mid_r,
)
from robot.ankle.kinematics import mechanism_points

from .base import AXIS_Y, Rig, SceneNode, ViserScene, legend_items, wxyz_from_matrix

__all__ = ["AnkleScene", "AnkleRig", "DEFAULT_A1_M", "FOOT_HALF_U", "FOOT_HALF_V", "FOOT_LIFT",
           "TOE_LOCAL", "camera_preset", "segment_pose"]

log = logging.getLogger("rehab_console.ankle_scene")

#: Seed 003 gives no absolute size; 70 mm for a1 puts the foot plate at ~0.25 m.
DEFAULT_A1_M = 0.07

# the foot plate (units of a1, platform frame u, v, w), as static/js/ankle/main.js footCorners
FOOT_HALF_U = 1.8
FOOT_HALF_V = 0.7
FOOT_LIFT = 0.12
FOOT_THICK = 0.08
#: The point whose trace set_path draws: the toe end of the foot plate's centre line.
TOE_LOCAL = (FOOT_HALF_U, 0.0, FOOT_LIFT)
#: At most this many trace points are drawn (a long path is decimated evenly).
MAX_TRACE_POINTS = 4000

# sizes (units of a1)
PLATE_THICK = 0.12        # the moving platform
BASE_THICK = 0.15
BASE_MARGIN = 0.45        # base plate beyond the outermost base joint
JOINT_R = 0.13            # joint spheres
RRR_PROX_R = 0.1          # link l11
RRR_DIST_R = 0.07         # link l21
PSS_ROD_R = 0.065         # rod l22
PSS_STROKE_R = 0.085      # slider stroke B_k..P_k
RAIL_R = 0.045
SLIDER = (0.34, 0.34, 0.5)
PASSIVE_R = 0.07          # the P joint's rod O-O'
SLEEVE_R = 0.14
AXES_LEN = 1.3            # u/v/w axes, as the page's 2D views
RAIL_DOWN, RAIL_UP = 0.3, 2.2

# colours (RGB), those of the ankle page's 2D views (static/pages.css); colour is never
# the only cue: the GUI panel has a legend in words
RRR = (47, 111, 181)
PSS = (107, 78, 162)
PLATFORM = (15, 107, 74)
FOOT = (214, 160, 92)
BAD = (198, 40, 40)
BASE = (206, 213, 222)
BASE_EDGE = (154, 166, 180)
RAIL = (150, 158, 170)
BRACKET = (96, 102, 114)
JOINT = (246, 246, 246)
TRACE = (235, 120, 20)
TOE = (168, 98, 0)

# the GUI's words: the pages' catalogue (static/i18n/<lang>.json, keys ankle.scene.*), in
# the language of the page that opened the view last (GET /ankle-viewer/?lang=zh)
LEGEND_KEYS = ("blue", "purple", "grey", "green", "axes", "scale")

_SQ = math.sqrt(0.5)
_AXIS_X = (_SQ, 0.0, _SQ, 0.0)   # cylinder z -> world x (rotation about y by +90 deg)


# --------------------------------------------------------------------------------------
# pure geometry
# --------------------------------------------------------------------------------------
def _quat_z_to(d) -> tuple[float, float, float, float]:
    """The shortest rotation (wxyz) taking +z to the unit vector ``d``."""
    dx, dy, dz = (float(c) for c in d)
    if dz < -1.0 + 1e-12:
        return (0.0, 1.0, 0.0, 0.0)   # half a turn about x
    s = math.sqrt(2.0 * (1.0 + dz))
    return (0.5 * s, -dy / s, dx / s, 0.0)


def segment_pose(p, q) -> tuple[tuple[float, float, float], tuple[float, float, float, float], float]:
    """(position, wxyz, height) of a viser cylinder (axis = its z) from ``p`` to ``q`` (3D)."""
    p = np.asarray(p, dtype=float)
    q = np.asarray(q, dtype=float)
    d = q - p
    n = float(np.linalg.norm(d))
    mid = _vec(0.5 * (p + q))
    if n < 1e-12:
        return mid, (1.0, 0.0, 0.0, 0.0), 1e-6
    return mid, _quat_z_to(d / n), n


def _quat_x(a: float) -> tuple[float, float, float, float]:
    """Rotation about +x by ``a`` (rad), wxyz."""
    return (math.cos(0.5 * a), math.sin(0.5 * a), 0.0, 0.0)


def _vec(a) -> tuple[float, float, float]:
    return (float(a[0]), float(a[1]), float(a[2]))


def camera_preset(design: AnkleDesign, r: float, a1_m: float = DEFAULT_A1_M) -> dict:
    """An oblique view from the front-right (+x, -y) and above that frames the whole
    machine over the task workspace (see :meth:`AnkleRig.camera_preset`)."""
    return AnkleRig(design, r, a1_m).camera_preset()


class AnkleRig(Rig):
    """One design at one lift r: the geometry (pure) and its viser nodes (when drawn).

    Args:
        design: the six design variables (lengths in units of a1).
        r: the lift along the bracket's P joint (units of a1).
        a1_m: metres per unit of a1 in the scene.
        root: the scene-tree prefix.
    """

    def __init__(self, design: AnkleDesign, r: float, a1_m: float = DEFAULT_A1_M,
                 root: str = "/ankle"):
        self.design = design
        self.r = float(r)
        self.a1_m = float(a1_m)
        self.root = root
        self.nodes: dict[str, SceneNode] = {}
        self.bad = False
        m = mechanism_points(design, self.r, 0.0, 0.0)
        self.B = np.asarray(m["B"], dtype=float)          # (4, 3), units of a1
        self._extents()

    def _extents(self) -> None:
        """Rails and base plate (units of a1) from the middle joints over the task
        workspace: the page's rails (-0.3..2.2 about B_k) stretched to cover the sliders'
        travel; the plate's top below every middle joint (the RRR elbows dip below the
        base line, the sliders below B_k) and its extent beyond the elbows."""
        ps = np.linspace(*PSI_RANGE_RAD, 9)
        th = np.linspace(*THETA_RANGE_RAD, 17)
        pp, tt = np.meshgrid(ps, th)
        m = mechanism_points(self.design, self.r, pp.ravel(), tt.ravel())
        P = m["P"][m["ok"]]
        half = 0.5 * SLIDER[2]
        d = self.design
        lo, hi, low = -RAIL_DOWN, RAIL_UP, -RAIL_DOWN
        reach_x, reach_y = d.b1 + 0.35, d.b2
        if P.size:
            q = P[:, [1, 3], 2]
            lo = min(lo, float(q.min()) - half - 0.1)
            hi = max(hi, float(q.max()) + half + 0.1)
            low = min(low, float(P[:, :, 2].min()) - 0.25)
            reach_x = max(reach_x, float(np.abs(P[:, :, 0]).max()))
            reach_y = max(reach_y, float(np.abs(P[:, :, 1]).max()))
        #: rail ends along z relative to B_k, the plate's top, its half extents (a1)
        self.rail_lo, self.rail_hi = lo, hi
        self.base_top = min(low, lo)
        self.base_half = (reach_x + BASE_MARGIN, reach_y + BASE_MARGIN)
        # everything that moves: the joints, the foot plate's corners, the axes' tips
        pts = [m["A"][m["ok"]].reshape(-1, 3), P.reshape(-1, 3)]
        O, ax = m["O"][m["ok"]], m["axes"][m["ok"]]
        for su in (-1.0, 1.0):
            for sv in (-1.0, 1.0):
                pts.append(O + su * FOOT_HALF_U * ax[:, 0] + sv * FOOT_HALF_V * ax[:, 1]
                           + FOOT_LIFT * ax[:, 2])
        pts.append(O + (FOOT_LIFT + AXES_LEN) * ax[:, 2])
        bx, by = self.base_half
        z0 = self.base_top - BASE_THICK
        pts.append(np.array([[sx * bx, sy * by, z0] for sx in (-1, 1) for sy in (-1, 1)]))
        pts.append(self.B[[1, 3]] + [0.0, 0.0, hi])   # the rails' tops
        allp = np.concatenate(pts, 0)
        #: the bounding box of the machine over the task workspace (a1)
        self.bounds = (allp.min(0), allp.max(0))

    def camera_preset(self, fov_deg: float = 40.0) -> dict:
        """An oblique view from the front-right (+x, -y) and above, at the distance at
        which the bounding sphere of :attr:`bounds` fills the vertical field of view."""
        lo, hi = self.bounds
        centre = 0.5 * (lo + hi)
        radius = 0.5 * float(np.linalg.norm(hi - lo))
        dist = radius / math.sin(math.radians(0.5 * fov_deg))
        direction = np.array([0.95, -1.35, 0.62])
        direction /= np.linalg.norm(direction)
        pos = centre + dist * direction
        s = self.a1_m
        return {"position": _vec(pos * s), "look_at": _vec(centre * s), "up": (0.0, 0.0, 1.0),
                "fov_deg": fov_deg}

    # -- geometry (pure; tested without a browser) --------------------------------------
    def compute_pose(self, psi_rad: float, theta_rad: float) -> dict[str, dict] | None:
        """Transforms of every moving node (metres): ``name -> {position, wxyz[, height]}``,
        or ``None`` where the pose does not assemble.

        ``platform`` is the frame at O' with axes u, v, w (the plates, the A_i spheres, the
        axes and the toe ride on it); ``bracket`` the frame at O turned by psi about x;
        ``passive`` the rod O-O'; ``limb<i>/joint_p`` the sphere at P_i; RRR limbs 1, 3:
        cylinders ``limb<i>/proximal`` (B_i-P_i) and ``limb<i>/distal`` (P_i-A_i); P-S-S
        limbs 2, 4: ``limb<i>/slider`` (box at P_i), cylinders ``limb<i>/stroke`` (B_i-P_i)
        and ``limb<i>/rod`` (P_i-A_i).  Cylinder heights are their lengths.
        """
        m = mechanism_points(self.design, self.r, float(psi_rad), float(theta_rad))
        if not bool(m["ok"][0]):
            return None
        s = self.a1_m
        B = self.B * s
        P = np.asarray(m["P"][0], dtype=float) * s
        A = np.asarray(m["A"][0], dtype=float) * s
        O = np.asarray(m["O"][0], dtype=float) * s
        rot = np.asarray(m["axes"][0], dtype=float).T   # columns u, v, w
        out: dict[str, dict] = {
            "platform": {"position": _vec(O), "wxyz": wxyz_from_matrix(rot)},
            "bracket": {"position": (0.0, 0.0, 0.0), "wxyz": _quat_x(float(psi_rad))},
        }
        pos, q, h = segment_pose((0.0, 0.0, 0.0), O)
        out["passive"] = {"position": pos, "wxyz": q, "height": h}
        for k, i in enumerate((1, 2, 3, 4)):
            out[f"limb{i}/joint_p"] = {"position": _vec(P[k])}
            if i in (1, 3):
                pos, q, h = segment_pose(B[k], P[k])
                out[f"limb{i}/proximal"] = {"position": pos, "wxyz": q, "height": h}
                pos, q, h = segment_pose(P[k], A[k])
                out[f"limb{i}/distal"] = {"position": pos, "wxyz": q, "height": h}
            else:
                out[f"limb{i}/slider"] = {"position": _vec(P[k])}
                pos, q, h = segment_pose(B[k], P[k])
                out[f"limb{i}/stroke"] = {"position": pos, "wxyz": q, "height": h}
                pos, q, h = segment_pose(P[k], A[k])
                out[f"limb{i}/rod"] = {"position": pos, "wxyz": q, "height": h}
        return out

    def trace_segments(self, psi_rad, theta_rad) -> np.ndarray:
        """The toe's trace (metres) as line segments ``(M, 2, 3)`` float32: consecutive
        samples that both assemble (an unreachable stretch leaves a gap)."""
        ps = np.asarray(psi_rad, dtype=float).ravel()
        th = np.asarray(theta_rad, dtype=float).ravel()
        n = min(ps.size, th.size)
        if n < 2:
            return np.zeros((0, 2, 3), dtype=np.float32)
        idx = np.arange(n)
        if n > MAX_TRACE_POINTS:
            idx = np.unique(np.linspace(0, n - 1, MAX_TRACE_POINTS).round().astype(int))
        m = mechanism_points(self.design, self.r, ps[idx], th[idx])
        ax = m["axes"]
        toe = m["O"] + TOE_LOCAL[0] * ax[:, 0] + TOE_LOCAL[2] * ax[:, 2]
        ok = m["ok"]
        keep = ok[:-1] & ok[1:]
        segs = np.stack([toe[:-1], toe[1:]], axis=1)[keep] * self.a1_m
        return segs.astype(np.float32)

    # -- drawing ---------------------------------------------------------------------
    def draw(self, scene) -> None:
        """Add every node of this rig to ``scene`` (a viser SceneApi), moving nodes at rest
        (psi = theta = 0); :meth:`apply_pose` places them."""
        d, s, r = self.design, self.a1_m, self.root
        add = self._add
        add("root", "frame", scene.add_frame(r, show_axes=False))
        B = self.B * s
        top = self.base_top * s

        # base: plate, pedestals and joints, rails, the bracket's axle bearings
        half_x, half_y = (c * s for c in self.base_half)
        add("base/plate", "box", scene.add_box(
            f"{r}/base/plate", color=BASE, dimensions=(2 * half_x, 2 * half_y, BASE_THICK * s),
            position=(0.0, 0.0, top - 0.5 * BASE_THICK * s)))
        add("base/grid", "grid", scene.add_grid(
            f"{r}/base/grid", width=2 * half_x + 0.2, height=2 * half_y + 0.2, plane="xy",
            cell_size=0.05, section_size=0.25, position=(0.0, 0.0, top - BASE_THICK * s - 1e-4),
            cell_color=(225, 228, 235), section_color=(190, 195, 205)))
        ax_end = (d.b1 + 0.35) * s
        for k, sign in ((0, 1.0), (2, -1.0)):   # B1, B3: bearings of the axle along x
            x = sign * ax_end
            add(f"base/bearing{k + 1}", "box", scene.add_box(
                f"{r}/base/bearing{k + 1}", color=BASE_EDGE, dimensions=(0.22 * s, 0.4 * s, -top + 0.2 * s),
                position=(x, 0.0, 0.5 * (top + 0.2 * s))))
        add("base/axle", "cyl", scene.add_cylinder(
            f"{r}/base/axle", radius=0.06 * s, height=2 * ax_end + 0.2 * s, color=BRACKET,
            wxyz=_AXIS_X, position=(0.0, 0.0, 0.0)))
        for k in (1, 3):                         # B2, B4: rails along z, on pedestals
            b = B[k]
            hi = b[2] + self.rail_hi * s
            add(f"base/rail{k + 1}", "cyl", scene.add_cylinder(
                f"{r}/base/rail{k + 1}", radius=RAIL_R * s, height=hi - top, color=RAIL,
                position=(b[0], b[1], 0.5 * (top + hi))))
            add(f"base/rail_cap{k + 1}", "box", scene.add_box(
                f"{r}/base/rail_cap{k + 1}", color=BASE_EDGE, dimensions=(0.3 * s, 0.3 * s, 0.08 * s),
                position=(b[0], b[1], hi)))
            add(f"base/rail_foot{k + 1}", "box", scene.add_box(
                f"{r}/base/rail_foot{k + 1}", color=BASE_EDGE, dimensions=(0.4 * s, 0.4 * s, 0.1 * s),
                position=(b[0], b[1], top + 0.05 * s)))
        for k in range(4):
            add(f"base/joint_b{k + 1}", "sphere", scene.add_icosphere(
                f"{r}/base/joint_b{k + 1}", radius=JOINT_R * s, color=JOINT, position=_vec(B[k])))

        # moving nodes, below one frame (hidden when nothing assembles)
        mv = f"{r}/moving"
        add("moving", "frame", scene.add_frame(mv, show_axes=False))
        br = f"{mv}/bracket"
        add("bracket", "frame", scene.add_frame(br, show_axes=False))
        add("bracket/beam", "box", scene.add_box(
            f"{br}/beam", color=BRACKET, dimensions=(2 * d.b1 * s, 0.16 * s, 0.16 * s),
            position=(0.0, -0.3 * s, 0.0)))
        for k, x in ((1, d.b1), (3, -d.b1)):    # the RRR motors, axes along v
            add(f"bracket/motor{k}", "cyl", scene.add_cylinder(
                f"{br}/motor{k}", radius=0.2 * s, height=0.4 * s, color=BRACKET, wxyz=AXIS_Y,
                position=(x * s, -0.3 * s, 0.0)))
        sleeve = min(2.0, 0.45 * self.r)
        add("bracket/sleeve", "cyl", scene.add_cylinder(
            f"{br}/sleeve", radius=SLEEVE_R * s, height=sleeve * s, color=BRACKET,
            position=(0.0, 0.0, 0.5 * sleeve * s)))
        add("bracket/r_pin", "cyl", scene.add_cylinder(
            f"{br}/r_pin", radius=0.07 * s, height=1.1 * d.a2 * s, color=BRACKET, wxyz=AXIS_Y,
            position=(0.0, 0.0, self.r * s)))
        add("passive", "cyl", scene.add_cylinder(
            f"{mv}/passive", radius=PASSIVE_R * s, height=self.r * s, color=RAIL))

        for i in (1, 2, 3, 4):
            lb = f"{mv}/limb{i}"
            if i in (1, 3):
                add(f"limb{i}/proximal", "cyl", scene.add_cylinder(
                    f"{lb}/proximal", radius=RRR_PROX_R * s, height=d.l11 * s, color=RRR))
                add(f"limb{i}/distal", "cyl", scene.add_cylinder(
                    f"{lb}/distal", radius=RRR_DIST_R * s, height=d.l21 * s, color=RRR))
            else:
                add(f"limb{i}/stroke", "cyl", scene.add_cylinder(
                    f"{lb}/stroke", radius=PSS_STROKE_R * s, height=0.1 * s, color=PSS))
                add(f"limb{i}/slider", "box", scene.add_box(
                    f"{lb}/slider", color=PSS, dimensions=tuple(c * s for c in SLIDER)))
                add(f"limb{i}/rod", "cyl", scene.add_cylinder(
                    f"{lb}/rod", radius=PSS_ROD_R * s, height=d.l22 * s, color=PSS))
            add(f"limb{i}/joint_p", "sphere", scene.add_icosphere(
                f"{lb}/joint_p", radius=JOINT_R * s, color=JOINT))

        # the platform frame at O' (axes u, v, w): plates, A_i joints, axes, toe
        pf = f"{mv}/platform"
        add("platform", "frame", scene.add_frame(pf, show_axes=False))
        # u/v/w axes on the foot plate's top (at O' itself the plate would hide them)
        add("platform/axes", "frame", scene.add_frame(
            f"{pf}/axes", show_axes=True, axes_length=AXES_LEN * s, axes_radius=0.035 * s,
            origin_radius=0.06 * s, position=(0.0, 0.0, (FOOT_LIFT + 0.5 * FOOT_THICK + 0.01) * s)))
        verts, faces = _rhombus_prism(d.a1 * s, d.a2 * s, PLATE_THICK * s)
        add("platform/plate", "mesh", scene.add_mesh_simple(
            f"{pf}/plate", verts, faces, color=PLATFORM, flat_shading=True, side="double"))
        add("platform/foot", "box", scene.add_box(
            f"{pf}/foot", color=FOOT, dimensions=(2 * FOOT_HALF_U * s, 2 * FOOT_HALF_V * s, FOOT_THICK * s),
            position=(0.0, 0.0, FOOT_LIFT * s), opacity=0.9))
        add("platform/toe", "sphere", scene.add_icosphere(
            f"{pf}/toe", radius=0.1 * s, color=TOE, position=tuple(c * s for c in TOE_LOCAL)))
        for i, a in ((1, (d.a1, 0, 0)), (2, (0, d.a2, 0)), (3, (-d.a1, 0, 0)), (4, (0, -d.a2, 0))):
            add(f"platform/joint_a{i}", "sphere", scene.add_icosphere(
                f"{pf}/joint_a{i}", radius=JOINT_R * s, color=JOINT, position=tuple(c * s for c in a)))
        self.bad = False


    def set_bad(self, bad: bool) -> None:
        """Colour the platform and the foot plate red (``bad``) or back."""
        bad = bool(bad)
        if bad == self.bad:
            return
        self.bad = bad
        for key, colour in (("platform/plate", PLATFORM), ("platform/foot", FOOT)):
            node = self.nodes.get(key)
            if node is not None:
                node.handle.color = BAD if bad else colour

    def set_moving_visible(self, visible: bool) -> None:
        node = self.nodes.get("moving")
        if node is not None and bool(node.handle.visible) != bool(visible):
            node.handle.visible = bool(visible)

    def set_trace(self, scene, segments: np.ndarray | None) -> None:
        old = self.nodes.pop("trace", None)
        if old is not None:
            with contextlib.suppress(Exception):
                old.handle.remove()
        if segments is None or len(segments) == 0:
            return
        self._add("trace", "lines", scene.add_line_segments(
            f"{self.root}/trace", segments, colors=TRACE, thickness=3.0, thickness_units="screen"))




def _rhombus_prism(half_u: float, half_v: float, thick: float) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and faces of a flat prism on the rhombus (+-half_u, 0), (0, +-half_v)."""
    ring = [(half_u, 0.0), (0.0, half_v), (-half_u, 0.0), (0.0, -half_v)]
    z = 0.5 * thick
    verts = np.array([(x, y, z) for x, y in ring] + [(x, y, -z) for x, y in ring], dtype=np.float32)
    faces = [(0, 1, 2), (0, 2, 3), (4, 6, 5), (4, 7, 6)]
    for k in range(4):
        j = (k + 1) % 4
        faces += [(k, k + 4, j + 4), (k, j + 4, j)]
    return verts, np.array(faces, dtype=np.uint32)


# --------------------------------------------------------------------------------------
# the scene
# --------------------------------------------------------------------------------------
class AnkleScene(ViserScene):
    """The viser server and the ankle trainer drawn in it (see the module docstring).

    Every method works before :meth:`start` and after :meth:`stop`: the state is kept and
    drawn when the server (re)starts.

    Args:
        host: bind address of viser's own server (keep loopback: the app proxies it).
        port: 0 picks a free port.
        a1_m: metres per unit of a1 (seed 003 gives none; 0.07 m by default).
    """

    prefix = "ankle.scene"    # the panel's words: ankle.scene.* of the pages' catalogue
    camera_key = "reset"

    def __init__(self, *, host: str = "127.0.0.1", port: int = 0, a1_m: float = DEFAULT_A1_M):
        a1_m = float(a1_m)
        if not math.isfinite(a1_m) or a1_m <= 0:
            raise ValueError(f"a1_m must be a positive length in metres, got {a1_m!r}")
        super().__init__(host=host, port=port)
        self.a1_m = a1_m
        design = make_design(TABLE2_LAMBDAS)
        self._rig = AnkleRig(design, mid_r(design), a1_m)
        self._pose: tuple[float, float] | None = None     # the last requested pose
        self._good: tuple[float, float] | None = None     # the pose on screen (assembles)
        self._ok = True                                   # the requested pose assembles
        self._path: tuple[np.ndarray, np.ndarray] | None = None
        self._gui_status = None
        self._drawn = False
        self._settle()

    # -- lifecycle (ViserScene) ------------------------------------------------------------
    def _on_start(self) -> None:
        self._apply_camera_preset()
        self._build_gui()
        self._rebuild()

    def _on_stop(self) -> None:
        self._rig.nodes.clear()
        self._rig.bad = False
        self._gui_status = None
        self._drawn = False


    # -- public drawing API --------------------------------------------------------------
    @property
    def design(self) -> AnkleDesign:
        return self._rig.design

    @property
    def r(self) -> float:
        return self._rig.r

    @property
    def rig(self) -> AnkleRig:
        return self._rig

    def set_design(self, design: AnkleDesign, r: float) -> None:
        """Show ``design`` at lift ``r`` (units of a1); redraws everything.

        The pose on screen becomes the requested one if it assembles on this design, else
        the neutral pose (psi = theta = 0) if that does, else the moving parts are hidden.
        """
        if not isinstance(design, AnkleDesign):
            raise TypeError("design must be a robot.ankle.AnkleDesign")
        r = float(r)
        if not math.isfinite(r) or r <= 0:
            raise ValueError(f"r must be a positive lift in units of a1, got {r!r}")
        with self._lock:
            old = self._rig
            if old.design.lambdas == design.lambdas and old.r == r:
                return  # the same machine: nothing to redraw (every playback calls this)
            self._rig = AnkleRig(design, r, self.a1_m, old.root)
            self._good = None
            self._settle()
            if self._server is not None:
                old.remove()
                self._rebuild()

    def set_path(self, psi_rad, theta_rad) -> None:
        """Draw the toe's trace along the exercise (``(N,)`` radians each); ``None`` or an
        empty path clears it."""
        with self._lock:
            if psi_rad is None or theta_rad is None:
                self._path = None
            else:
                ps = np.array(psi_rad, dtype=float).ravel()
                th = np.array(theta_rad, dtype=float).ravel()
                if ps.shape != th.shape:
                    raise ValueError(f"psi_rad has {ps.size} samples and theta_rad {th.size}")
                self._path = None if ps.size == 0 else (ps, th)
            if self._server is not None and self._drawn:
                with self._server.atomic():
                    self._rig.set_trace(self._server.scene, self._trace())
                self._server.flush()

    def set_pose(self, psi_rad: float, theta_rad: float) -> None:
        """Move the machine to (psi, theta) radians at the design's lift: one atomic, flushed
        update.  A pose that does not assemble keeps the last good one on screen and turns
        the platform and the foot plate red; the next pose that assembles clears it."""
        with self._lock:
            psi, theta = float(psi_rad), float(theta_rad)
            self._pose = (psi, theta)
            pose = self._rig.compute_pose(psi, theta) if math.isfinite(psi + theta) else None
            was_ok = self._ok
            self._ok = pose is not None
            if pose is not None:
                self._good = (psi, theta)
            if self._server is None or not self._drawn:
                return
            with self._server.atomic():
                if pose is not None:
                    self._rig.apply_pose(pose)
                    self._rig.set_moving_visible(True)
                self._rig.set_bad(not self._ok)
                if was_ok != self._ok:
                    self._update_status()
            self._server.flush()
            self.poses_sent += 1

    def show_frame(self, frame) -> None:
        """The player's callback: the frame's ``q = (theta, psi, 0)`` -> :meth:`set_pose`."""
        theta, psi = frame.q[0], frame.q[1]
        self.set_pose(psi, theta)

    def current_pose(self) -> tuple[float, float] | None:
        """The last requested (psi, theta) in radians, ``None`` before any."""
        return self._pose

    @property
    def shown_pose(self) -> tuple[float, float] | None:
        """The (psi, theta) on screen: the last pose that assembled on this design."""
        return self._good

    @property
    def pose_ok(self) -> bool:
        """Whether the last requested pose assembles (the plates are red when not)."""
        return self._ok

    def camera(self) -> dict:
        """The camera preset for the current design (metres)."""
        return self._rig.camera_preset()

    # -- internals -------------------------------------------------------------------
    def _settle(self) -> None:
        """After a design change: the requested pose if it assembles, else a fallback."""
        rig = self._rig
        if self._pose is not None and rig.compute_pose(*self._pose) is not None:
            self._good, self._ok = self._pose, True
            return
        self._ok = self._pose is None
        if self._good is None and rig.compute_pose(0.0, 0.0) is not None:
            self._good = (0.0, 0.0)

    def _trace(self) -> np.ndarray | None:
        if self._path is None:
            return None
        return self._rig.trace_segments(*self._path)

    def _camera_preset(self, client=None) -> dict:
        """The oblique view of the current design, the same for every canvas."""
        return self.camera()

    @property
    def legend_md(self) -> str:
        """The GUI legend (colours, limbs, and the a1 scale note)."""
        return legend_items(self.lang, self.prefix, LEGEND_KEYS, a1_mm=f"{round(self.a1_m * 1000.0, 3):g}",
                            foot_m=f"{2 * FOOT_HALF_U * self.a1_m:.2f}")

    def _status_text(self) -> str:
        from ..i18n import text

        d, r = self._rig.design, self._rig.r
        head = text(self.lang, "ankle.scene.status", lambdas=", ".join(f"{v:g}" for v in d.lambdas),
                    r=f"{r:.4g}", r_m=f"{r * self.a1_m:.3f}")
        if self._good is None:
            return head + " " + text(self.lang, "ankle.scene.status.none")
        if not self._ok:
            return head + " " + text(self.lang, "ankle.scene.status.bad")
        return head

    def _update_status(self) -> None:
        if self._gui_status is not None:
            self._gui_status.content = self._status_text()

    def _build_view_controls(self, gui) -> None:
        """After the camera reset: what is shown (design, lift, whether the pose assembles)."""
        self._gui_status = gui.add_markdown(self._status_text())

    def _rebuild(self) -> None:
        """Redraw everything from the stored state (lock held, server running)."""
        server = self._server
        rig = self._rig
        with server.atomic():
            rig.remove()
            rig.draw(server.scene)
            self._drawn = True
            rig.set_trace(server.scene, self._trace())
            shown = self._good
            if shown is not None:
                pose = rig.compute_pose(*shown)
                if pose is not None:
                    rig.apply_pose(pose)
            rig.set_moving_visible(shown is not None)
            rig.set_bad(not self._ok)
            self._apply_camera_preset()
            self._update_status()
        server.flush()
