// Rehab Console, the console (index.html): the workspace plot (SVG, true scale, hip at the
// origin): the workspace, its arcs, the plans, the trajectory and what of it fails, the
// drawing's handles, the leg.
"use strict";
import { t } from "/static/js/lib/i18n.js";
import { currentDomainCircles, currentTrajectory, drawnPath, pathKey } from "/static/js/console/exercise.js";
import { pedalDefault } from "/static/js/console/form.js";
import { $, S } from "/static/js/console/state.js";
import { fitLabels } from "/static/js/console/ws_labels.js";
const tr = t; // where `t` names a time or a text element

const SVGNS = "http://www.w3.org/2000/svg";
// the arcs and the corner in a therapist's words (seed 001's names one tooltip away)
const ARCS = ["S1", "S2", "S3", "S4"];
export const arcWords = (n) => ARCS.includes(n) ? t(`arc.${n}`) : n;
const arcShort = (n) => ARCS.includes(n) ? t(`arc.${n}.short`) : n;
export let view = null; // {minx, maxy, w, h, k}
function el(tag, attrs, parent) {
  const e = document.createElementNS(SVGNS, tag);
  for (const [k, v] of Object.entries(attrs || {})) e.setAttribute(k, v);
  if (parent) parent.appendChild(e);
  return e;
}
export function drawAll() {
  const svg = $("ws");
  svg.innerHTML = "";
  if (!S.ws) return;
  const o = S.ws.outline_mm;
  let minx, maxx, miny, maxy;
  if (S.viewFrozen && view && view.leg === S.leg) { // a drag in progress: the picture stays put under the pointer
    ({ minx, maxx, miny, maxy } = view.box);
  } else {
    minx = 0; maxx = 0; miny = 0; maxy = 0;
    for (const [x, y] of [...o, ...viewPoints()]) { minx = Math.min(minx, x); maxx = Math.max(maxx, x); miny = Math.min(miny, y); maxy = Math.max(maxy, y); }
    const pad = 60;
    minx -= pad; maxx += pad; miny -= pad; maxy += pad;
  }
  const box = { minx, maxx, miny, maxy };
  const w = maxx - minx, h = maxy - miny;
  svg.setAttribute("viewBox", `${minx} ${-maxy} ${w} ${h}`);
  svg.setAttribute("preserveAspectRatio", "xMidYMid meet");
  const rect = svg.getBoundingClientRect();
  const k = Math.max(w / Math.max(rect.width, 1), h / Math.max(rect.height, 1)); // mm per px
  view = { minx, maxy, w, h, k, box, leg: S.leg };
  const fs = (px) => px * k;
  // grid: 10 mm minor, 100 mm major, labelled
  const grid = el("g", {}, svg);
  const step = w > 1500 ? 50 : 10;
  for (let x = Math.ceil(minx / step) * step; x <= maxx; x += step)
    el("line", { x1: x, y1: -maxy, x2: x, y2: -miny, class: x % 100 === 0 ? "grid-major" : "grid-minor" }, grid);
  for (let y = Math.ceil(miny / step) * step; y <= maxy; y += step)
    el("line", { x1: minx, y1: -y, x2: maxx, y2: -y, class: y % 100 === 0 ? "grid-major" : "grid-minor" }, grid);
  for (let x = Math.ceil(minx / 100) * 100; x <= maxx; x += 100) {
    const t = el("text", { x: x + fs(2), y: -miny - fs(4), class: "grid-label", "font-size": fs(11) }, grid); t.textContent = `${x}`;
  }
  for (let y = Math.ceil(miny / 100) * 100; y <= maxy; y += 100) {
    const t = el("text", { x: minx + fs(3), y: -y - fs(2), class: "grid-label", "font-size": fs(11) }, grid); t.textContent = `${y}`;
  }
  const t = el("text", { x: maxx - fs(80), y: -maxy + fs(14), class: "grid-label", "font-size": fs(11) }, grid); t.textContent = tr("console.ws.axes");
  el("line", { x1: minx, y1: 0, x2: maxx, y2: 0, class: "axis" }, grid);
  el("line", { x1: 0, y1: -maxy, x2: 0, y2: -miny, class: "axis" }, grid);
  // the data group: y up
  const g = el("g", { transform: "scale(1,-1)", id: "ws-data" }, svg);
  el("polygon", { points: o.map((p) => p.join(",")).join(" "), class: "ws-outline", id: "ws-outline" }, g);
  const labels = el("g", { id: "ws-labels" }, svg);
  for (const a of S.ws.arcs) {
    const pts = [];
    const n = Math.max(8, Math.ceil(Math.abs(a.end_deg - a.start_deg)));
    for (let i = 0; i <= n; i++) {
      const ang = (a.start_deg + (a.end_deg - a.start_deg) * i / n) * Math.PI / 180;
      pts.push([a.center_mm[0] + a.radius_mm * Math.cos(ang), a.center_mm[1] + a.radius_mm * Math.sin(ang)]);
    }
    el("polyline", { points: pts.map((p) => p.join(",")).join(" "), class: "arc", "data-arc": a.name, id: "arc-" + a.name }, g);
    const mid = pts[Math.floor(pts.length / 2)];
    const cx = mid[0] - a.center_mm[0], cy = mid[1] - a.center_mm[1], nrm = Math.hypot(cx, cy) || 1;
    const out = a.name === "S2" || a.name === "S3" ? -1 : 1; // label outside the workspace
    const lx = mid[0] + out * 16 * k * cx / nrm, ly = mid[1] + out * 16 * k * cy / nrm;
    const tl = el("text", { x: lx - fs(8), y: -ly + fs(5), class: "arc-label", "font-size": fs(12), "data-arc": a.name }, labels);
    tl.textContent = arcShort(a.name);
    el("title", {}, tl).textContent = tr("console.arc.tech", { name: a.name, words: arcWords(a.name) });
  }
  const K = S.ws.corners_mm.K;
  el("circle", { cx: K[0], cy: K[1], r: fs(4), class: "corner", id: "corner-K" }, g);
  const tk = el("text", { x: K[0] - fs(18), y: -K[1] + fs(4), class: "corner-label", "font-size": fs(12), "text-anchor": "end" }, labels);
  tk.textContent = tr("corner.K.short");
  el("title", {}, tk).textContent = tr("corner.K.tech");
  el("circle", { cx: 0, cy: 0, r: fs(5), class: "joint" }, g);
  const th = el("text", { x: fs(6), y: fs(16), class: "corner-label", "font-size": fs(12) }, labels); th.textContent = tr("console.ws.hip");
  fitLabels(svg); // every label whole inside the plot (ws_labels.js)
  drawPlans(g);
  drawTrajectory(g);
  drawLeg(g, currentPose());
}
// what the view must hold besides the workspace: the knee wherever the hip may go (so the
// leg never runs off the plot), the drawing, its cursor and the trajectory shown
function viewPoints() {
  const out = [], L = S.leg, r = Math.PI / 180;
  if (L) for (let i = 0; i <= 12; i++) {
    const a = (L.hip_min_deg + (L.hip_max_deg - L.hip_min_deg) * i / 12) * r;
    out.push([L.thigh_mm * Math.cos(a), L.thigh_mm * Math.sin(a)]);
  }
  if (S.mode === "draw") {
    const d = S.draw;
    out.push(...d.points, ...(d.line || []), ...(d.smooth || []), ...(d.fit ? d.fit.preview : []));
    if (d.circle) { const [cx, cy] = d.circle.c, rr = d.circle.r; out.push([cx - rr, cy - rr], [cx + rr, cy + rr]); }
    if (d.cursor) out.push(d.cursor);
  }
  const pts = S.validation && S.validation.samples ? S.validation.samples.points_mm : null;
  if (pts) out.push(...pts);
  return out;
}
function drawPlans(g) {
  const pg = el("g", { id: "plans" }, g);
  if (S.mode === "circle") {
    for (const c of currentDomainCircles())
      el("circle", { cx: c.center_mm[0], cy: c.center_mm[1], r: c.radius_mm, class: "plan" }, pg);
    const L = S.circles.largest;
    el("circle", { cx: L.center_mm[0], cy: L.center_mm[1], r: L.radius_mm, class: "plan best", id: "largest-circle" }, pg);
  } else if (S.mode === "line") {
    for (const ln of S.lines.lines)
      el("line", { x1: ln.start_mm[0], y1: ln.start_mm[1], x2: ln.end_mm[0], y2: ln.end_mm[1], class: "plan" }, pg);
    const L = S.lines.longest;
    if (L) el("line", { x1: L.start_mm[0], y1: L.start_mm[1], x2: L.end_mm[0], y2: L.end_mm[1], class: "plan best", id: "longest-line" }, pg);
  }
}
function trajectoryPolyline() {
  // the path to show: validated samples if any, else the geometric path
  if (S.validation && S.validation.samples) return S.validation.samples.points_mm;
  const t = currentTrajectory();
  if (!t) return null;
  if (t.kind === "circle") {
    const pts = [];
    for (let i = 0; i <= 180; i++) { const a = 2 * Math.PI * i / 180; pts.push([t.center_mm[0] + t.radius_mm * Math.cos(a), t.center_mm[1] + t.radius_mm * Math.sin(a)]); }
    return pts;
  }
  if (t.kind === "line") return [t.start_mm, t.end_mm];
  return S.draw.smooth;
}
function drawTrajectory(g) {
  const tg = el("g", { id: "trajectory" }, g);
  const d = S.draw;
  if (S.mode === "draw") {
    if (d.kind === "free" && d.points.length) {
      el("polyline", { points: d.points.map((p) => p.join(",")).join(" "), class: "raw" }, tg);
    }
    if (d.fit) el("polyline", { points: d.fit.preview.map((p) => p.join(",")).join(" "), class: "plan best", id: "fit-preview" }, tg);
  }
  const pts = trajectoryPolyline();
  if (pts && pts.length) {
    el("polyline", { points: pts.map((p) => p.join(",")).join(" "), class: "traj", id: "traj-path" }, tg);
    const v = S.validation;
    if (v && v.samples && v.samples.violating) {
      const bad = v.samples.violating;
      let run = [];
      const flush = () => { if (run.length > 1) el("polyline", { points: run.map((p) => p.join(",")).join(" "), class: "traj-bad" }, tg); run = []; };
      for (let i = 0; i < pts.length; i++) { if (bad[i]) run.push(pts[i]); else flush(); }
      flush();
    }
  }
  if (!S.validation && S.mode === "draw") drawLiveCheck(tg);
  if (S.mode === "draw") {
    const handles = d.kind === "free" ? d.points : d.kind === "line" ? (d.line || []) : (d.circle ? [d.circle.c] : []);
    handles.forEach((p, i) => el("circle", { cx: p[0], cy: p[1], r: 5 * view.k, class: "waypoint", "data-i": i }, tg));
    if (d.cursor) {
      const c = d.cursor, s = 10 * view.k;
      el("line", { x1: c[0] - s, y1: c[1], x2: c[0] + s, y2: c[1], class: "cursor" }, tg);
      el("line", { x1: c[0], y1: c[1] - s, x2: c[0], y2: c[1] + s, class: "cursor" }, tg);
    }
  }
}
// the drawn path's outside stretches (red, dashed) and where each leaves (a red ring), from
// the server's inside test of the path as drawn now (nothing is drawn for an older path)
function drawLiveCheck(tg) {
  const path = drawnPath(), live = S.draw.live;
  if (!path || !live || live.key !== pathKey(path)) return;
  let run = [], n = 0;
  const flush = () => {
    if (run.length) {
      const seg = run.length > 1 ? run : [run[0], run[0]];
      el("polyline", { points: seg.map((p) => p.join(",")).join(" "), class: "traj-bad live-bad", "data-run": n }, tg);
      el("circle", { cx: run[0][0], cy: run[0][1], r: 6 * view.k, class: "exit-marker", "data-run": n }, tg);
      n++;
    }
    run = [];
  };
  for (let i = 0; i < path.length; i++) {
    if (!live.inside[i]) { if (!run.length && i > 0) run.push(path[i - 1]); run.push(path[i]); } else flush();
  }
  flush();
  $("ws").dataset.outsideRuns = n;
}
export function currentPose() {
  if (S.livePose) return { hip: S.livePose.hip_deg, knee: S.livePose.knee_deg, target: S.livePose.point_mm };
  const v = S.validation;
  if (v && v.samples) {
    const t = S.poseT ?? 0;
    const ts = v.samples.t_s;
    let i = 0;
    while (i < ts.length - 1 && ts[i + 1] <= t) i++;
    return { hip: v.samples.hip_deg[i], knee: v.samples.knee_deg[i], target: v.samples.points_mm[i] };
  }
  const L = S.leg;
  return { hip: (L.hip_min_deg + Math.min(L.hip_max_deg, S.ws.effective.hip_max_deg)) / 2, knee: (L.knee_min_deg + L.knee_max_deg) / 2 };
}
export function drawLeg(g, pose) {
  const old = document.getElementById("leg");
  if (old) old.remove();
  if (!pose || pose.hip === null || pose.knee === null) return;
  const lg = el("g", { id: "leg" }, g);
  const r = Math.PI / 180, L = S.leg;
  const kx = L.thigh_mm * Math.cos(pose.hip * r), ky = L.thigh_mm * Math.sin(pose.hip * r);
  const ax = kx + L.shank_mm * Math.cos((pose.hip + pose.knee) * r), ay = ky + L.shank_mm * Math.sin((pose.hip + pose.knee) * r);
  el("line", { x1: 0, y1: 0, x2: kx, y2: ky, class: "leg-seg" }, lg);
  el("line", { x1: kx, y1: ky, x2: ax, y2: ay, class: "leg-seg" }, lg);
  if (L.end_point === "pedal") { // the ankle-pedal segment, along the crus beyond the ankle
    const off = L.pedal_offset_mm ?? pedalDefault(S.device);
    const px = ax + off * Math.cos((pose.hip + pose.knee) * r), py = ay + off * Math.sin((pose.hip + pose.knee) * r);
    el("line", { x1: ax, y1: ay, x2: px, y2: py, class: "leg-seg pedal-seg" }, lg);
    el("circle", { cx: px, cy: py, r: 4 * view.k, class: "joint pedal" }, lg);
  }
  for (const [x, y] of [[0, 0], [kx, ky], [ax, ay]]) el("circle", { cx: x, cy: y, r: 4 * view.k, class: "joint" }, lg);
  if (pose.target) el("circle", { cx: pose.target[0], cy: pose.target[1], r: 3 * view.k, class: "target" }, lg);
}
