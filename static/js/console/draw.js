// Rehab Console, the console (index.html): the drawing tool: a free curve, a line or a
// circle drawn on the plot, smoothed and checked against the workspace as it is drawn; Fit
// into workspace.
"use strict";
import { api } from "/static/js/lib/api.js";
import { fmt, t } from "/static/js/lib/i18n.js";
import { drawnPath, invalidate, pathKey, TIME_MIN_S, timeValue } from "/static/js/console/exercise.js";
import { drawAll, view } from "/static/js/console/plot.js";
import { $, S, status } from "/static/js/console/state.js";
const tr = t; // where `t` names a time or a text element

let liveBusy = false, livePending = false;
export async function liveCheck() {
  if (liveBusy) { livePending = true; return; }
  const path = drawnPath();
  if (!path || !S.leg) { S.draw.live = null; return; }
  liveBusy = true;
  try {
    const r = await api("/api/workspace/contains", { leg: S.leg, device: S.device.id, points_mm: path });
    S.draw.live = { key: pathKey(path), inside: r.inside, outside: r.inside.filter((x) => !x).length };
    if (!S.validation) { drawAll(); updateDrawInfo(); }
  } catch (e) { $("draw-info").textContent = "✗ " + e.message; }
  finally {
    liveBusy = false;
    if (livePending) { livePending = false; liveCheck(); }
  }
}
// the controls that apply to the chosen tool only
export function showDrawControls() {
  const free = S.draw.kind === "free";
  $("draw-finish").hidden = !free; $("draw-fit").hidden = !free; $("draw-closed-row").hidden = !free;
  $("draw-help").textContent = tr(`console.draw.help.${S.draw.kind}`);
}
function drawHint(key) { S.draw.hint = key ? tr(key) : ""; updateDrawInfo(); }
function svgPoint(ev) {
  const svg = $("ws");
  const pt = svg.createSVGPoint(); pt.x = ev.clientX; pt.y = ev.clientY;
  const p = pt.matrixTransform(svg.getScreenCTM().inverse());
  return [Math.round(p.x * 10) / 10, Math.round(-p.y * 10) / 10];
}
function hitWaypoint(p) {
  const d = S.draw, tol = 8 * view.k;
  const list = d.kind === "free" ? d.points : d.kind === "line" ? (d.line || []) : (d.circle ? [d.circle.c] : []);
  for (let i = list.length - 1; i >= 0; i--) if (Math.hypot(list[i][0] - p[0], list[i][1] - p[1]) < tol) return i;
  return -1;
}
// a click adds to the drawing; on a finished one it changes nothing and says what to do
// (a finished curve, a line with both ends or a drawn circle never restarts silently)
function addPoint(p) {
  const d = S.draw;
  if (d.kind === "free" && d.finished) return drawHint("console.draw.free_done");
  if (d.kind === "line" && d.line && d.line.length === 2) return drawHint("console.draw.line_done");
  if (d.kind === "circle" && d.circle && d.circle.done) return drawHint("console.draw.circle_done");
  d.fit = null; d.hint = "";
  if (d.kind === "free") { d.points.push(p); d.lastAddMs = performance.now(); }
  else if (d.kind === "line") { if (!d.line) d.line = [p]; else d.line.push(p); }
  else if (d.kind === "circle") {
    if (!d.circle) d.circle = { c: p, r: 0, done: false };
    else { d.circle.r = Math.hypot(p[0] - d.circle.c[0], p[1] - d.circle.c[1]); d.circle.done = true; }
  }
  afterDrawEdit();
}
function afterDrawEdit() {
  invalidate();
  if (S.draw.kind === "free" && S.draw.points.length >= 2) smoothDrawn();
  else { S.draw.smooth = null; S.draw.leaves = null; drawAll(); liveCheck(); }
  updateDrawInfo();
}
let smoothSeq = 0;
export async function smoothDrawn() {
  const d = S.draw, seq = ++smoothSeq;
  const closed = d.closed && d.points.length >= 3;
  try {
    const r = await api("/api/plans/freeform", { waypoints_mm: d.points, duration_s: Math.max(TIME_MIN_S, timeValue() || 10), closed, sample_hz: 50, leg: S.leg, device: S.device.id });
    if (seq !== smoothSeq) return;
    d.smooth = r.points_mm; d.leaves = r.inside ? null : r.leaves; d.smoothFor = d.points.length;
    drawAll(); updateDrawInfo(); liveCheck();
  } catch (e) { if (seq === smoothSeq) { $("draw-info").textContent = "✗ " + e.message; } }
}
function updateDrawInfo() {
  const d = S.draw;
  let msg = "";
  if (d.kind === "free") {
    msg = tr(d.points.length === 1 ? "console.draw.waypoint" : "console.draw.waypoints", { n: d.points.length }) + (d.finished ? tr("console.draw.finished") : "");
    if (d.leaves && d.leaves.length) msg += tr("console.draw.leaves", { t: fmt(d.leaves[0].t_s, 2), x: fmt(d.leaves[0].point_mm[0]), y: fmt(d.leaves[0].point_mm[1]) });
    else if (d.points.length >= 2) msg += tr("console.draw.inside");
  } else if (d.kind === "circle" && d.circle) msg = d.circle.r > 0 ? tr("console.draw.circle_info", { x: fmt(d.circle.c[0]), y: fmt(d.circle.c[1]), r: fmt(d.circle.r, 1) }) : tr("console.draw.circle_radius");
  else if (d.kind === "line" && d.line) msg = d.line.length === 2 ? tr("console.draw.line_info", { length: fmt(Math.hypot(d.line[1][0] - d.line[0][0], d.line[1][1] - d.line[0][1]), 1) }) : tr("console.draw.line_end");
  const path = drawnPath();
  if (d.kind !== "free" && path && d.live && d.live.key === pathKey(path))
    msg += d.live.outside ? tr("console.draw.outside", { pct: fmt(100 * d.live.outside / path.length, 0) }) : tr("console.draw.inside");
  if (d.hint) msg += (msg ? " · " : "") + d.hint;
  if (d.fit) msg += tr("console.draw.fit_info", { scale: fmt(d.fit.scale, 3), x: fmt(d.fit.shift_mm[0]), y: fmt(d.fit.shift_mm[1]) });
  $("draw-info").innerHTML = "";
  $("draw-info").append(msg);
  if (d.fit) {
    const acc = document.createElement("button"); acc.type = "button"; acc.textContent = tr("console.draw.accept_fit"); acc.id = "fit-accept";
    acc.onclick = () => { d.points = d.fit.waypoints_mm.map((p) => [Math.round(p[0] * 10) / 10, Math.round(p[1] * 10) / 10]); d.fit = null; afterDrawEdit(); };
    const rej = document.createElement("button"); rej.type = "button"; rej.textContent = tr("console.draw.keep_mine");
    rej.onclick = () => { d.fit = null; drawAll(); updateDrawInfo(); };
    $("draw-info").append(" ", acc, " ", rej);
  }
}
export function installDrawing() {
  const svg = $("ws");
  let down = null, lastClick = 0, lastClickAdded = false; // did the last click add a waypoint?
  svg.addEventListener("pointerdown", (ev) => {
    if (S.mode !== "draw" || !view || S.locked) return;
    const p = svgPoint(ev);
    const i = hitWaypoint(p);
    if (i >= 0) { S.draw.drag = i; S.viewFrozen = true; svg.setPointerCapture(ev.pointerId); ev.preventDefault(); return; }
    if (S.draw.kind === "circle" && !S.draw.circle) { down = p; S.viewFrozen = true; S.draw.circle = { c: p, r: 0, done: false }; svg.setPointerCapture(ev.pointerId); }
  });
  svg.addEventListener("pointermove", (ev) => {
    if (S.mode !== "draw" || !view || S.locked) return;
    const p = svgPoint(ev);
    const d = S.draw;
    if (d.drag >= 0) {
      if (d.kind === "free") d.points[d.drag] = p;
      else if (d.kind === "line") d.line[d.drag] = p;
      else if (d.kind === "circle") d.circle.c = p;
      S.draw.moved = true; drawAll();
    } else if (down && d.kind === "circle" && d.circle && !d.circle.done) {
      d.circle.r = Math.hypot(p[0] - d.circle.c[0], p[1] - d.circle.c[1]); drawAll(); updateDrawInfo(); liveCheck();
    }
  });
  svg.addEventListener("pointerup", (ev) => {
    if (S.mode !== "draw" || !view || S.locked) return;
    const d = S.draw, p = svgPoint(ev);
    S.viewFrozen = false;
    if (d.drag >= 0) { // a drag of a waypoint, or a click on one (the second click of a double-click lands on the point the first added)
      d.drag = -1;
      if (d.moved) { d.moved = false; afterDrawEdit(); return; }
      const now = performance.now(), dbl = d.kind === "free" && now - lastClick < 350;
      lastClick = dbl ? 0 : now; // a click on a waypoint may be the first of a double-click
      if (dbl) finishByDoubleClick(lastClickAdded); else drawAll();
      lastClickAdded = false;
      return;
    }
    if (down && d.kind === "circle") {
      const r = Math.hypot(p[0] - d.circle.c[0], p[1] - d.circle.c[1]);
      down = null;
      if (r > 2) { d.circle.r = r; d.circle.done = true; afterDrawEdit(); }
      else { d.circle.r = 0; drawAll(); updateDrawInfo(); }
      return; // a click without a drag leaves the centre; the next click sets the radius
    }
    const now = performance.now();
    if (now - lastClick < 350 && d.kind === "free") { lastClick = 0; finishByDoubleClick(lastClickAdded); lastClickAdded = false; return; } // the second click of a double-click
    lastClick = now;
    lastClickAdded = d.kind === "free";
    addPoint(p);
  });
  // (the SVG is redrawn between the two clicks, so the browser's own dblclick may not come:
  // the second click within 350 ms is the double-click; a dblclick event only repeats it)
  svg.addEventListener("dblclick", (ev) => {
    if (S.mode !== "draw" || S.locked || S.draw.kind !== "free") return;
    ev.preventDefault();
    if (!S.draw.finished) finishByDoubleClick();
  });
  svg.addEventListener("keydown", (ev) => {
    if (S.mode !== "draw" || !view || S.locked) return;
    const d = S.draw;
    if (!d.cursor) d.cursor = S.ws.corners_mm.K.slice();
    const step = ev.shiftKey ? 25 : 5;
    const moves = { ArrowLeft: [-step, 0], ArrowRight: [step, 0], ArrowUp: [0, step], ArrowDown: [0, -step] };
    if (moves[ev.key]) { d.cursor = [d.cursor[0] + moves[ev.key][0], d.cursor[1] + moves[ev.key][1]]; drawAll(); ev.preventDefault(); }
    else if (ev.key === " ") { addPoint(d.cursor.slice()); ev.preventDefault(); }
    else if (ev.key === "Enter") { finishDrawing(); ev.preventDefault(); }
    else if (ev.key === "Backspace") { undoDraw(); ev.preventDefault(); }
    else if (ev.key === "Escape") { clearDraw(); ev.preventDefault(); }
  });
}
// a double-click finishes the free curve without a waypoint where it was made: when the
// first of its two clicks added one (not when it landed on a waypoint already there), that
// one goes again.  firstAdded undefined (the browser's own dblclick): judged by how recent
// the last waypoint is.
function finishByDoubleClick(firstAdded) {
  const d = S.draw;
  if (d.finished) return;
  const pop = firstAdded === undefined ? d.lastAddMs && performance.now() - d.lastAddMs < 600 : firstAdded;
  if (pop && d.points.length) { d.points.pop(); d.lastAddMs = 0; afterDrawEdit(); }
  finishDrawing();
}
function finishDrawing() {
  if (S.draw.kind !== "free") return;
  if (S.draw.points.length < 2) { drawHint("console.draw.finish_first"); return; }
  S.draw.finished = true; S.draw.hint = ""; updateDrawInfo(); status(tr("console.draw.finished_status"), "ok");
}
function undoDraw() {
  const d = S.draw;
  if (d.kind === "free") d.points.pop(); else if (d.kind === "line") d.line = d.line && d.line.length ? d.line.slice(0, -1) : null; else d.circle = null;
  d.finished = false; d.fit = null; d.hint = ""; afterDrawEdit();
}
function clearDraw() { Object.assign(S.draw, { points: [], line: null, circle: null, smooth: null, leaves: null, finished: false, fit: null, live: null, hint: "" }); afterDrawEdit(); }
// the drawing tool's controls (the canvas itself: installDrawing)
export function installDrawTools() {
  for (const r of document.querySelectorAll('input[name="draw-kind"]')) r.addEventListener("change", (e) => { S.draw.kind = e.target.value; showDrawControls(); clearDraw(); });
  $("draw-closed").addEventListener("change", (e) => { S.draw.closed = e.target.checked; afterDrawEdit(); });
  $("draw-undo").addEventListener("click", undoDraw);
  $("draw-clear").addEventListener("click", clearDraw);
  $("draw-finish").addEventListener("click", finishDrawing);
  $("draw-fit").addEventListener("click", async () => {
    const d = S.draw;
    if (d.kind !== "free" || d.points.length < 2) { $("draw-info").textContent = t("console.draw.fit_first"); return; }
    const btn = $("draw-fit"), label = btn.textContent;
    btn.disabled = true; btn.setAttribute("aria-busy", "true"); btn.textContent = t("console.draw.fitting");
    $("draw-info").textContent = t("console.draw.fitting_note");
    try {
      const r = await api("/api/plans/fit", { leg: S.leg, device: S.device.id, waypoints_mm: d.points, closed: d.closed && d.points.length >= 3, margin_mm: 10 });
      if (!r.changed) { $("draw-info").textContent = t("console.draw.fit_already"); return; }
      const sm = await api("/api/plans/freeform", { waypoints_mm: r.waypoints_mm, duration_s: 10, closed: d.closed && d.points.length >= 3, sample_hz: 50 });
      d.fit = { ...r, preview: sm.points_mm }; drawAll(); updateDrawInfo();
    } catch (e) { $("draw-info").textContent = "✗ " + e.message; }
    finally { btn.disabled = S.locked; btn.removeAttribute("aria-busy"); btn.textContent = label; }
  });
  document.addEventListener("keydown", (e) => { if ((e.ctrlKey || e.metaKey) && e.key === "z" && S.mode === "draw" && !S.locked) { undoDraw(); e.preventDefault(); } });
}
