// Rehab Console, the console (index.html): the workspace of the form's leg and the tools to
// choose an exercise in it: the tabs (circle, line, draw), the circle's domain and radius,
// the line's angle; what a plan or a run loads into them.
"use strict";
import { api } from "/static/js/lib/api.js";
import { fmt, t } from "/static/js/lib/i18n.js";
import { noteText } from "/static/js/lib/messages.js";
import { liveCheck, showDrawControls, smoothDrawn } from "/static/js/console/draw.js";
import { currentDomainCircles, invalidate } from "/static/js/console/exercise.js";
import { comfortMargin, readLeg, serverErrors, showErrors } from "/static/js/console/form.js";
import { arcWords, drawAll } from "/static/js/console/plot.js";
import { earlyAnswer, workspaceRequests } from "/static/js/console/start.js";
import { $, S, status } from "/static/js/console/state.js";

const joinAnd = (list) => list.length <= 1 ? (list[0] || "") : t("common.and", { a: list.slice(0, -1).join(t("common.comma")), b: list[list.length - 1] });
const DOMAINS = { O12: ["S1", "S2"], O13: ["S1", "S3"], O24: ["S2", "S4"], O34: ["S3", "S4"] };
export async function refresh() {
  const { leg, errors } = readLeg();
  showErrors(errors);
  if (Object.keys(errors).length) {
    // what is drawn and any verdict belong to the last valid leg, not to this form: grey
    // the drawing, drop the verdict, and let nothing be validated, saved or played
    S.formInvalid = true; S.pendingKey = null;
    invalidate(); $("ws").classList.add("stale");
    status(t("console.status.fix_to_see"), "bad");
    return;
  }
  S.formInvalid = false;
  const m = comfortMargin();
  // the workspace, and the circles and lines inside the margin; the page's first one was
  // asked for as the page started (start.js)
  const { body, planMargin, requests } = workspaceRequests(leg, S.device.id, m);
  const key = JSON.stringify([body, m]);
  S.pendingKey = key;
  const ask = ([path, b]) => { const a = earlyAnswer(path, b); return a ? a.catch(() => api(path, b)) : api(path, b); };
  try {
    const [ws, circles, lines] = await Promise.all(requests.map(ask));
    S.planMargin = planMargin;
    if (S.pendingKey !== key) return; // a newer edit is on its way
    S.leg = leg; S.ws = ws; S.circles = circles; S.lines = lines;
    S.draw.live = null; // the inside test of the drawing belongs to the leg it was made on
    $("ws").classList.remove("stale");
    const pz = ws.posture;
    const notes = ws.note_items ? ws.note_items.map(noteText) : ws.notes;
    $("posture-note").textContent = notes.length ? notes.join(" ") : pz
      ? t("console.posture", { posture: t(`posture.${pz.posture}`), backrest: fmt(pz.backrest_deg), safety: fmt(pz.safety_angle_deg), cap: fmt(pz.hip_cap_deg) }) +
        (pz.assumed ? t("console.posture.assumed") : "") : "";
    $("posture-note").title = pz && pz.assumed ? t("console.posture.tech") : "";
    $("posture-note").className = ws.notes.length ? "note warn" : "note";
    setupPlanTools();
    invalidate();
    drawAll();
    if (S.inputT0 !== null) { window.__rc.lastRedrawMs = performance.now() - S.inputT0; S.inputT0 = null; }
    window.__rc.redraws++;
    status(t("console.status.ws", { area: fmt(ws.area_mm2 / 100, 0), r: fmt(circles.largest.radius_mm, 1), length: fmt(lines.longest ? lines.longest.length_mm : NaN, 1) }) +
      (S.planMargin ? t("console.status.inside", { m: fmt(S.planMargin, 1) }) : m > 0 ? t("console.status.too_narrow") : ""), "ok");
    if (S.draw.points.length >= 2 && S.draw.kind === "free") smoothDrawn(); else liveCheck();
    schedulePreview(body);
  } catch (e) {
    if (S.pendingKey !== key) return;
    showErrors(serverErrors(e));
    status(e.message, "bad");
  }
}
// the longest line's place in the list (the answer holds it twice, as two JSON objects)
function longestLineIndex() {
  const L = S.lines, best = L && L.longest;
  return best ? L.lines.findIndex((l) => l.angle_deg === best.angle_deg) : -1;
}
// the 3D view shows the leg the form holds while nothing plays (not the last exercise)
let previewTimer = null;
function schedulePreview(body) {
  clearTimeout(previewTimer);
  previewTimer = setTimeout(() => { api("/api/viewer/preview", body).catch(() => { /* no 3D view */ }); }, 400);
}
function setupPlanTools() {
  const dsel = $("circle-domain");
  const names = Object.keys(S.circles.domains);
  const prev = S.domain;
  dsel.innerHTML = "";
  // short options (a select cannot wrap): what each circle touches is said below it
  const largestOpt = new Option(t("console.domain.largest"), "largest");
  largestOpt.title = t("console.domain.touches_tech", { arcs: S.circles.largest.touches.join(", ") });
  dsel.add(largestOpt);
  for (const n of names) {
    const c = S.circles.domains[n];
    const edges = DOMAINS[n] ? t(`domain.${n}`) : n;
    const o = new Option(`${edges}: ${c.length ? t("console.domain.sizes", { n: c.length }) : t("console.domain.none")}`, n);
    o.title = t("console.domain.tech", { name: n, arcs: (DOMAINS[n] || []).join(", ") });
    o.disabled = !c.length; dsel.add(o);
  }
  S.domain = (prev && (prev === "largest" || (S.circles.domains[prev] || []).length)) ? prev : "largest";
  dsel.value = S.domain;
  updateRadiusSlider();
  const ls = $("line-angle");
  ls.max = Math.max(0, S.lines.lines.length - 1);
  const li = longestLineIndex();
  S.lineIndex = Math.min(S.lineIndex ?? li, S.lines.lines.length - 1);
  if (S.lineIndex < 0 || !S.lineTouched) S.lineIndex = li;
  ls.value = S.lineIndex;
  updateLineInfo();
}
function updateRadiusSlider() {
  const list = currentDomainCircles();
  const sl = $("circle-radius");
  sl.max = Math.max(0, list.length - 1);
  if (!S.radiusTouched || S.radiusIndex > list.length - 1) S.radiusIndex = list.length - 1;
  sl.value = S.radiusIndex;
  // one size only: no slider (a disabled thumb at its left end would read as the smallest)
  sl.hidden = list.length <= 1; $("circle-radius-one").hidden = list.length > 1;
  const c = list[S.radiusIndex];
  $("circle-radius-out").textContent = c ? `${fmt(c.radius_mm, 1)} mm` : "–";
  sl.setAttribute("aria-valuetext", c ? `${fmt(c.radius_mm, 1)} mm` : t("console.domain.none"));
  $("circle-radius-one").textContent = c ? t("console.circle.one", { r: fmt(c.radius_mm, 1) }) : "–";
  $("circle-radius-out").hidden = list.length <= 1;
  $("circle-info").textContent = c ? t("console.circle.info", { x: fmt(c.center_mm[0]), y: fmt(c.center_mm[1]), edges: joinAnd(c.touches.map(arcWords)) }) : "";
  $("circle-info").title = c ? t("console.circle.info_tech", { arcs: c.touches.join(", ") }) : "";
}
function updateLineInfo() {
  const ln = S.lines.lines[S.lineIndex];
  $("line-angle-out").textContent = ln ? `${fmt(ln.angle_deg)}°` : "–";
  const rej = S.lines.rejected.length ? t("console.line.rejected", { angles: S.lines.rejected.map((r) => fmt(r.angle_deg) + "°").join(t("common.comma")) }) : "";
  $("line-info").textContent = ln ? t("console.line.info", { angle: fmt(ln.angle_deg), length: fmt(ln.length_mm, 1), edge: arcWords(ln.exits_through) }) + rej : t("console.line.none") + rej;
  $("line-info").title = ln ? t("console.line.info_tech", { arc: ln.exits_through }) : "";
}
function setMode(mode) {
  S.mode = mode;
  for (const b of document.querySelectorAll(".modes button")) {
    b.setAttribute("aria-selected", String(b.dataset.mode === mode));
    b.tabIndex = b.dataset.mode === mode ? 0 : -1; // the tabs are one stop; arrows move within
  }
  $("circle-tools").hidden = mode !== "circle"; $("line-tools").hidden = mode !== "line"; $("draw-tools").hidden = mode !== "draw";
  invalidate(); drawAll();
}
export function loadTrajectory(t, limits) {
  setMode("draw");
  if (t.kind === "circle") {
    const extra = Object.fromEntries(["start_angle_deg", "direction", "ramp_s"].filter((k) => t[k] !== undefined && t[k] !== null).map((k) => [k, t[k]]));
    S.draw.kind = "circle"; S.draw.circle = { c: t.center_mm, r: t.radius_mm, done: true, extra }; $("time-value").value = t.period_s;
  }
  else if (t.kind === "line") { S.draw.kind = "line"; S.draw.line = [t.start_mm, t.end_mm]; $("time-value").value = t.duration_s; }
  else if (t.kind === "freeform") { S.draw.kind = "free"; S.draw.points = t.waypoints_mm; S.draw.closed = !!t.closed; S.draw.finished = true; $("time-value").value = t.duration_s; }
  $("draw-closed").checked = S.draw.closed;
  showDrawControls(); S.draw.live = null; S.draw.hint = "";
  const radio = document.querySelector(`input[name="draw-kind"][value="${S.draw.kind}"]`); if (radio) radio.checked = true;
  $("cycles").value = t.cycles || 1;
  document.querySelectorAll("#limit-fields input").forEach((el) => {
    const f = el.id.replace(/^lim-/, "");
    el.value = limits && limits[f] !== undefined && limits[f] !== null ? limits[f] : "";
  });
  if (limits && Object.keys(limits).length) $("limits-box").open = true;
}
// the tabs and the circle and line tools
export function installTools() {
  for (const b of document.querySelectorAll(".modes button")) b.addEventListener("click", () => setMode(b.dataset.mode));
  // the mode buttons are tabs: Left/Right (and Home/End) choose and focus the next one
  document.querySelector(".modes").addEventListener("keydown", (ev) => {
    const tabs = [...document.querySelectorAll(".modes button")];
    const i = tabs.findIndex((b) => b.dataset.mode === S.mode);
    const to = { ArrowRight: i + 1, ArrowDown: i + 1, ArrowLeft: i - 1, ArrowUp: i - 1, Home: 0, End: tabs.length - 1 }[ev.key];
    if (to === undefined || S.locked) return;
    const t = tabs[(to + tabs.length) % tabs.length];
    setMode(t.dataset.mode); t.focus(); ev.preventDefault();
  });
  for (const b of document.querySelectorAll(".modes button")) b.tabIndex = b.dataset.mode === S.mode ? 0 : -1;
  $("circle-domain").addEventListener("change", (e) => { S.domain = e.target.value; S.radiusTouched = false; updateRadiusSlider(); invalidate(); drawAll(); });
  $("circle-radius").addEventListener("input", (e) => { S.radiusIndex = Number(e.target.value); S.radiusTouched = true; updateRadiusSlider(); invalidate(); drawAll(); });
  $("use-largest").addEventListener("click", () => { S.domain = "largest"; $("circle-domain").value = "largest"; S.radiusTouched = false; updateRadiusSlider(); invalidate(); drawAll(); });
  $("line-angle").addEventListener("input", (e) => { S.lineIndex = Number(e.target.value); S.lineTouched = true; updateLineInfo(); invalidate(); drawAll(); });
  $("use-longest").addEventListener("click", () => { S.lineIndex = longestLineIndex(); S.lineTouched = false; $("line-angle").value = S.lineIndex; updateLineInfo(); invalidate(); drawAll(); });
}
