// Rehab Console, the console (index.html): the exercise the form describes: the circle, line
// or drawing chosen, its time, cycles and ankle profile as a REST trajectory; invalidate()
// drops the verdict when it changes.
"use strict";
import { parseNumber } from "/static/js/lib/dom.js";
import { t } from "/static/js/lib/i18n.js";
import { BOUNDS } from "/static/js/console/start.js";
import { $, S } from "/static/js/console/state.js";
const tr = t; // where `t` names a time or a text element

export function timeValue() { return parseNumber($("time-value").value); }
export const [TIME_MIN_S, TIME_MAX_S] = BOUNDS.time_s; // robot.bounds MIN_TIME_S, MAX_TIME_S
// the period / duration as typed: a sentence when it is not one the server takes
export function timeError() {
  const raw = $("time-value").value.trim(), v = parseNumber(raw), label = $("time-label").firstChild.textContent.trim();
  if (!Number.isFinite(v)) return raw === "" ? t("msg.required", { label }) : t("msg.not_number", { label, got: t("msg.got_typed", { value: raw }) });
  if (v < TIME_MIN_S || v > TIME_MAX_S) return t("msg.between", { label, lo: TIME_MIN_S, hi: TIME_MAX_S, unit: " s", got: t("msg.got_number", { value: v, unit: "" }) });
  return "";
}
// the ankle profile of the form ({mode, ...} in REST units), null when the ankle is held at
// 0; {error} when a field is not one the server takes (said next to the field)
const ANKLE_FIELDS = { foot_angle: [["ankle-foot-deg", "foot_deg", ...BOUNDS.foot_deg]],
  flexion: [["ankle-amplitude-deg", "amplitude_deg", ...BOUNDS.amplitude_deg], ["ankle-center-deg", "center_deg", ...BOUNDS.center_deg],
    ["ankle-cycles", "cycles", ...BOUNDS.ankle_cycles]] };
export function ankleSpec() {
  const mode = $("ankle-mode").value;
  for (const list of Object.values(ANKLE_FIELDS)) for (const [id] of list) { $("err-" + id).textContent = ""; $(id).setAttribute("aria-invalid", "false"); }
  if (!ANKLE_FIELDS[mode]) return null;
  const out = { mode };
  let error = "";
  for (const [id, key, lo, hi] of ANKLE_FIELDS[mode]) {
    const raw = $(id).value.trim(), v = parseNumber(raw), label = tr(`field.${key}`);
    let e = "";
    if (!Number.isFinite(v)) e = raw === "" ? tr("msg.required", { label }) : tr("msg.not_number", { label, got: tr("msg.got_typed", { value: raw }) });
    else if (key === "cycles" && !(Number.isInteger(v) && v >= lo && v <= hi)) e = tr("console.ankle.cycles_error", { got: tr("msg.got_typed", { value: raw }) });
    else if (v < lo || v > hi || (key === "amplitude_deg" && v === 0)) e = tr("msg.between", { label, lo, hi, unit: "°", got: tr("msg.got_number", { value: v, unit: "°" }) });
    if (e) { $("err-" + id).textContent = e; $(id).setAttribute("aria-invalid", "true"); error = error || e; }
    out[key] = v;
  }
  return error ? { error } : out;
}
// the patient's ankle range in force (the device's where the form leaves it blank)
export function ankleRange() {
  const j = S.device && S.device.joints.ankle, L = S.leg || {};
  return [L.ankle_min_deg ?? (j && j.min_deg), L.ankle_max_deg ?? (j && j.max_deg)];
}
function showAnkleRows() {
  const mode = $("ankle-mode").value;
  $("ankle-foot-row").hidden = mode !== "foot_angle"; $("ankle-flex-rows").hidden = mode !== "flexion";
}
export function currentDomainCircles() { return S.domain === "largest" ? [S.circles.largest] : (S.circles.domains[S.domain] || []); }
export function currentTrajectory() {
  const tj = legTrajectory();
  const a = tj && ankleSpec();
  if (a && !a.error) tj.ankle = a;
  return tj;
}
function legTrajectory() {
  const T = timeValue(), cycles = readCycles();
  if (S.mode === "circle") {
    const c = currentDomainCircles()[S.radiusIndex];
    return c ? { kind: "circle", center_mm: c.center_mm, radius_mm: c.radius_mm, period_s: T, cycles } : null;
  }
  if (S.mode === "line") {
    const ln = S.lines.lines[S.lineIndex];
    return ln ? { kind: "line", start_mm: ln.start_mm, end_mm: ln.end_mm, duration_s: T, cycles } : null;
  }
  const d = S.draw;
  if (d.kind === "circle" && d.circle && d.circle.r > 0) // a loaded circle keeps its start, direction and ramps
    return { kind: "circle", center_mm: d.circle.c, radius_mm: d.circle.r, period_s: T, cycles, ...(d.circle.extra || {}) };
  if (d.kind === "line" && d.line && d.line.length === 2)
    return { kind: "line", start_mm: d.line[0], end_mm: d.line[1], duration_s: T, cycles };
  if (d.kind === "free" && d.points.length >= 2)
    return { kind: "freeform", waypoints_mm: d.points, duration_s: T, closed: d.closed && d.points.length >= 3, cycles };
  return null;
}
// the drawn path as points (mm): the smoothed free curve, the circle (also while its radius
// is dragged) or the line, fine enough that no outside stretch hides between two samples
export function drawnPath() {
  const d = S.draw;
  if (d.kind === "free") return d.points.length >= 2 ? d.smooth : null;
  if (d.kind === "circle" && d.circle && d.circle.r > 0) {
    const [cx, cy] = d.circle.c, r = d.circle.r, n = Math.max(90, Math.min(720, Math.ceil(2 * Math.PI * r / 2)));
    return Array.from({ length: n + 1 }, (_, i) => [cx + r * Math.cos(2 * Math.PI * i / n), cy + r * Math.sin(2 * Math.PI * i / n)]);
  }
  if (d.kind === "line" && d.line && d.line.length === 2) {
    const [a, b] = d.line, n = Math.max(20, Math.min(1000, Math.ceil(Math.hypot(b[0] - a[0], b[1] - a[1]) / 2)));
    return Array.from({ length: n + 1 }, (_, i) => [a[0] + (b[0] - a[0]) * i / n, a[1] + (b[1] - a[1]) * i / n]);
  }
  return null;
}
export const pathKey = (path) => path ? `${path.length}:${path[0]}:${path[path.length >> 1]}:${path[path.length - 1]}` : "";
// cycles as typed: a whole number in BOUNDS.cycles (1..1000), never rounded or clamped behind the user's back
function readCycles() {
  const raw = $("cycles").value.trim(), n = /^\d+$/.test(raw) ? Number(raw) : NaN;
  return Number.isInteger(n) && n >= BOUNDS.cycles[0] && n <= BOUNDS.cycles[1] ? n : NaN;
}
export function cyclesOk() {
  const ok = Number.isFinite(readCycles());
  const raw = $("cycles").value.trim();
  $("err-cycles").textContent = ok ? "" : t("console.cycles.error", { got: t(/^\d+$/.test(raw) ? "msg.got_text" : "msg.got_typed", { value: raw }) });
  $("cycles").setAttribute("aria-invalid", ok ? "false" : "true");
  return ok;
}
function timeLabel() {
  const t = currentTrajectory();
  const kind = t ? t.kind : (S.mode === "line" ? "line" : "circle");
  const words = document.createElement("span"), unit = Object.assign(document.createElement("span"), { className: "unit", textContent: "s" });
  words.textContent = tr(kind === "circle" ? "field.period_s" : kind === "line" ? "console.time.out_and_back" : "field.duration_s");
  $("time-label").replaceChildren(words, " ", unit);
}
export function invalidate() {
  S.validation = null;
  $("verdict").textContent = ""; $("verdict").className = "verdict";
  $("checklist").innerHTML = "";
  for (const b of ["export-csv", "export-json", "save-plan"]) $(b).disabled = true;
  timeLabel();
}
// the ankle profile's fields
export function installAnkle() {
  $("ankle-mode").addEventListener("change", () => { showAnkleRows(); ankleSpec(); invalidate(); });
  for (const id of ["ankle-foot-deg", "ankle-amplitude-deg", "ankle-center-deg", "ankle-cycles"])
    $(id).addEventListener("input", () => { ankleSpec(); invalidate(); });
}
