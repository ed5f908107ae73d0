// Rehab Console: the therapist page. Plain ES module; the numbers come from the REST API.
"use strict";
import { api, showServerWarnings } from "/static/js/lib/api.js";
import { iconButton, sayCode, withUplot } from "/static/js/lib/dom.js";
import { control, describeRun, installRunBar, isActive, live } from "/static/js/lib/runbar.js";
import { openViewer } from "/static/js/lib/viewer.js";
import { labelOf, noteText, plainError, plainErrors, unitOf, violationText } from "/static/js/lib/messages.js";
import { fmt, has, lang, t } from "/static/js/lib/i18n.js";
import { COMFORT_MARGIN_DEG, COMFORT_PCT, DEMO, earlyAnswer, workspaceRequests } from "/static/js/console/start.js";
import { fitLabels } from "/static/js/console/ws_labels.js";
import { initPatients, showPlans, showSessions } from "/static/js/console/patients.js";
import { S } from "/static/js/console/state.js";
const tr = t; // where `t` names a time or a text element

const $ = (id) => document.getElementById(id);
const SVGNS = "http://www.w3.org/2000/svg";
const LEG_FIELDS = ["thigh_mm", "shank_mm", "hip_min_deg", "hip_max_deg", "knee_min_deg",
  "knee_max_deg", "ankle_min_deg", "ankle_max_deg", "body_mass_kg"];
// the form's fields whose errors show under them (the leg's numbers and the pedal offset)
const FORM_FIELDS = [...LEG_FIELDS, "pedal_offset_mm"];
// the device's ankle height range (ankle axis to pedal, mm), or null: the pedal offset's range
const pedalRange = (dev) => dev && dev.ankle_height_mm ? [dev.ankle_height_mm.min, dev.ankle_height_mm.max] : null;
const pedalDefault = (dev) => { const r = pedalRange(dev); return r ? (r[0] + r[1]) / 2 : 0; };
// limits a therapist may tighten (the validator never lets one loosen past the device's)
const LIMIT_FIELDS = [
  ["margin_deg", t("limit.margin_deg"), "deg", null],
  ["hip_max_speed_dps", t("limit.hip_max_speed_dps"), "deg/s", ["hip", "max_speed_dps"]],
  ["knee_max_speed_dps", t("limit.knee_max_speed_dps"), "deg/s", ["knee", "max_speed_dps"]],
  ["hip_max_accel_dps2", t("limit.hip_max_accel_dps2"), "deg/s²", ["hip", "max_accel_dps2"]],
  ["knee_max_accel_dps2", t("limit.knee_max_accel_dps2"), "deg/s²", ["knee", "max_accel_dps2"]],
  ["hip_max_torque_nm", t("limit.hip_max_torque_nm"), "N·m", ["hip", "max_torque_nm"]],
  ["knee_max_torque_nm", t("limit.knee_max_torque_nm"), "N·m", ["knee", "max_torque_nm"]],
];
// the checks in plain words; the validator's name (and the seed behind it) is the tooltip
const CHECKS = ["workspace", "joint_speed", "joint_acceleration", "actuator_stroke", "actuator_speed", "joint_torque",
  "singularity", "continuity", "ankle_range", "ankle_speed", "ankle_acceleration"];
const CHECK_LABELS = Object.fromEntries(CHECKS.map((c) => [c, t(`check.${c}`)]));
const CHECK_TECH = Object.fromEntries(CHECKS.map((c) => [c, t(`check.${c}.tech`)]));
// the arcs and the corner in a therapist's words (seed 001's names one tooltip away)
const ARCS = ["S1", "S2", "S3", "S4"];
const arcWords = (n) => ARCS.includes(n) ? t(`arc.${n}`) : n;
const arcShort = (n) => ARCS.includes(n) ? t(`arc.${n}.short`) : n;
const joinAnd = (list) => list.length <= 1 ? (list[0] || "") : t("common.and", { a: list.slice(0, -1).join(t("common.comma")), b: list[list.length - 1] });
const DOMAINS = { O12: ["S1", "S2"], O13: ["S1", "S3"], O24: ["S2", "S4"], O34: ["S3", "S4"] };

window.__rc = { redraws: 0, lastRedrawMs: null, state: S };

// ---------------------------------------------------------------- REST
function status(msg, kind) { const el = $("status"); el.textContent = msg || ""; el.className = "status " + (kind || ""); }

// ---------------------------------------------------------------- the form
function deviceRanges(dev) {
  const j = dev.joints;
  return {
    thigh_mm: [dev.thigh_mm.min, dev.thigh_mm.max], shank_mm: [dev.shank_mm.min, dev.shank_mm.max],
    hip_min_deg: [j.hip.min_deg, j.hip.max_deg], hip_max_deg: [j.hip.min_deg, j.hip.max_deg],
    knee_min_deg: [j.knee.min_deg, j.knee.max_deg], knee_max_deg: [j.knee.min_deg, j.knee.max_deg],
    ankle_min_deg: [j.ankle.min_deg, j.ankle.max_deg], ankle_max_deg: [j.ankle.min_deg, j.ankle.max_deg],
    body_mass_kg: [20, 250],
  };
}
// a number as typed, strictly: "3x0", "0x10", "1,5" and "" are not numbers (NaN), never 30
const NUMBER = /^[-+]?(\d+(\.\d*)?|\.\d+)([eE][-+]?\d+)?$/;
function parseNumber(raw) {
  const t = String(raw ?? "").trim();
  return NUMBER.test(t) ? Number(t) : NaN;
}
// the sentence for a value outside lo..hi (the same words as the server's refusals)
function rangeSentence(field, lo, hi, v) {
  const u = unitOf(field);
  return t("msg.between", { label: labelOf(field), lo, hi, unit: u ? " " + u : "", got: t("msg.got_number", { value: v, unit: "" }) });
}

function showDevice() {
  const dev = S.devices[$("device").value];
  S.device = dev;
  const r = deviceRanges(dev);
  const assumed = dev.lengths_assumed ? t("console.range.assumed") : "";
  $("range-thigh_mm").textContent = t("console.range.allowed", { lo: r.thigh_mm[0], hi: r.thigh_mm[1] }) + assumed;
  $("range-shank_mm").textContent = t("console.range.allowed", { lo: r.shank_mm[0], hi: r.shank_mm[1] }) + assumed;
  $("range-hip").textContent = t("console.range.hip", { lo: r.hip_min_deg[0], hi: r.hip_min_deg[1] });
  $("range-knee").textContent = t("console.range.knee", { lo: r.knee_min_deg[0], hi: r.knee_min_deg[1] });
  $("range-ankle").textContent = t("console.range.ankle", { lo: r.ankle_min_deg[0], hi: r.ankle_min_deg[1] });
  for (const f of LEG_FIELDS) { const el = $(f); el.min = r[f][0]; el.max = r[f][1]; }
  const pr = pedalRange(dev);
  $("end_point").querySelector('option[value="pedal"]').disabled = !pr;
  if (!pr && $("end_point").value === "pedal") $("end_point").value = "ankle";
  $("range-pedal_offset_mm").textContent = pr ? t("console.range.pedal", { lo: pr[0], hi: pr[1], mid: fmt(pedalDefault(dev), 0) }) : t("console.range.no_pedal");
  showPedal();
  const drive = dev.actuators && dev.actuators.kind === "escm" ? dev.actuators.hip || {} : null;
  const dv = (x) => (x && typeof x === "object") ? `${x.value}${x.assumed ? t("console.assumed") : ""}` : x;
  $("device-note").textContent = has(`device.${dev.id}`) ? t(`device.${dev.id}`) : dev.name;

  if (drive && drive.lead_mm !== undefined)
    $("device-note").textContent += t("console.drive", { belt: dv(drive.belt_ratio), lead: dv(drive.lead_mm) });
  for (const [f, , unit, src] of LIMIT_FIELDS) {
    const el = $(`lim-${f}`); if (!el) continue;
    const d = src ? dev.joints[src[0]][src[1]] : null;
    el.placeholder = d ? t("console.limit.placeholder", { value: fmt(d.value, 0), assumed: d.assumed ? t("console.assumed") : "" }) : "0";
    el.dataset.max = d ? d.value : 30;
    $(`range-lim-${f}`).textContent = d ? t("console.limit.range", { hi: fmt(d.value, 0), unit }) : `0–30 ${unit}`;
    el.title = d ? t("console.limit.title", { value: d.value, unit, assumed: d.assumed ? t("console.limit.assumed") : "" }) : t("console.limit.margin_title");
  }
}

function buildLimitFields() {
  const box = $("limit-fields");
  for (const [f, label, unit] of LIMIT_FIELDS) {
    const div = document.createElement("div"); div.className = "field";
    div.innerHTML = `<label for="lim-${f}">${label} <span class="unit">${unit}</span></label>
      <input id="lim-${f}" type="text" inputmode="decimal" spellcheck="false" aria-describedby="range-lim-${f}">
      <span class="range" id="range-lim-${f}"></span><span class="err" id="err-lim-${f}" role="alert"></span>`;
    box.appendChild(div);
  }
}
// Comfort headroom (a page default, not the REST default; start.js holds the
// numbers): the exercise keeps COMFORT_MARGIN_DEG inside each end of the patient's range
// of motion and uses at most COMFORT_PCT % of the device's speed, acceleration and torque
// limits, so that the largest circle and line no longer touch the range of motion and
// "Fastest safe" leaves room.  Both are fields of the page (0 deg and 100 % turn it off);
// a limit typed for the patient is used as typed.
function comfortPct() {
  const raw = $("comfort-pct").value.trim(), v = parseNumber(raw);
  const label = t("console.comfort.label");
  const err = !Number.isFinite(v) ? t("msg.not_number", { label, got: t("msg.got_typed", { value: raw }) })
    : v < 1 || v > 100 ? t("msg.between", { label, lo: 1, hi: 100, unit: " %", got: t("msg.got_number", { value: v, unit: "" }) }) : "";
  $("err-comfort-pct").textContent = err;
  $("comfort-pct").setAttribute("aria-invalid", err ? "true" : "false");
  return err ? NaN : v;
}
// the margin inside the ROM the plans and the checks keep (deg; 0 when blank or invalid)
function comfortMargin() {
  const v = parseNumber($("lim-margin_deg").value);
  return Number.isFinite(v) && v >= 0 && v <= 30 ? v : 0;
}
function showComfort() {
  const m = comfortMargin(), pct = comfortPct();
  $("comfort-note").textContent = (m > 0 || pct < 100)
    ? t("console.comfort.note", { margin: fmt(m, 1), pct: fmt(pct, 0) })
    : t("console.comfort.none");
}
// the limits as typed, with the comfort share applied to those left blank: {limits, errors}
function readLimits() {
  const limits = {}, errors = {};
  for (const [f] of LIMIT_FIELDS) {
    const raw = $(`lim-${f}`).value.trim();
    if (raw === "") continue;
    const v = parseNumber(raw), hi = Number($(`lim-${f}`).dataset.max);
    const label = labelOf(f), unit = unitOf(f);
    if (!Number.isFinite(v)) errors[f] = t("msg.not_number", { label, got: t("msg.got_typed", { value: raw }) });
    else if (f === "margin_deg" ? v < 0 || v > hi : !(v > 0) || v > hi)
      errors[f] = f === "margin_deg" ? rangeSentence(f, 0, hi, v)
        : !(v > 0) ? t("console.limit.positive", { label, hi, unit, value: v })
          : t("console.limit.tighter", { label, hi, unit, value: v });
    else limits[f] = v;
  }
  for (const [f] of LIMIT_FIELDS) {
    $(`err-lim-${f}`).textContent = errors[f] || "";
    $(`lim-${f}`).setAttribute("aria-invalid", errors[f] ? "true" : "false");
  }
  const n = Object.keys(limits).filter((f) => f !== "margin_deg" || limits[f] > 0).length;
  $("limits-note").textContent = n ? t("console.limits.tightened", { n }) : "";
  const pct = comfortPct();
  if (!Number.isFinite(pct)) errors.comfort_pct = $("err-comfort-pct").textContent;
  else if (pct < 100 && S.device) for (const [f, , , src] of LIMIT_FIELDS) {
    const d = src && S.device.joints[src[0]] && S.device.joints[src[0]][src[1]];
    if (d && limits[f] === undefined) limits[f] = +(d.value * pct / 100).toPrecision(6);
  }
  showComfort();
  return { limits: Object.keys(limits).length ? limits : null, errors };
}
function limitsOk() {
  const r = readLimits();
  return Object.keys(r.errors).length ? null : r;
}
// a refusal naming limits.<field>: show it at the field
function placeLimitErrors(e) {
  const d = e && e.data && e.data.detail;
  let placed = false;
  if (Array.isArray(d)) for (const x of d) {
    const m = String(x.field || "").match(/^limits\.(\w+)$/);
    if (m && $(`err-lim-${m[1]}`)) { $(`err-lim-${m[1]}`).textContent = plainError(x); $("limits-box").open = true; placed = true; }
  }
  return placed;
}

function readLeg() {
  const leg = {}; const errors = {};
  const r = deviceRanges(S.device);
  for (const f of LEG_FIELDS) {
    const raw = $(f).value.trim();
    if (raw === "") { if (!f.startsWith("ankle") && f !== "body_mass_kg") errors[f] = t("msg.required", { label: labelOf(f) }); continue; }
    const v = parseNumber(raw);
    if (!Number.isFinite(v)) { errors[f] = t("msg.not_number", { label: labelOf(f), got: t("msg.got_typed", { value: raw }) }); continue; }
    const [lo, hi] = r[f];
    if (v < lo || v > hi) { errors[f] = rangeSentence(f, lo, hi, v); }
    leg[f] = v;
  }
  for (const j of ["hip", "knee", "ankle"]) {
    const a = leg[`${j}_min_deg`], b = leg[`${j}_max_deg`];
    if (a !== undefined && b !== undefined && !(a < b) && !errors[`${j}_min_deg`])
      errors[`${j}_min_deg`] = t("msg.below", { label: labelOf(j + "_min_deg"), other: labelOf(j + "_max_deg"), value: b, unit: " deg", got: "" });
  }
  leg.side = $("side").value; leg.posture = $("posture").value;
  if ($("end_point").value === "pedal") {
    leg.end_point = "pedal";
    const raw = $("pedal_offset_mm").value.trim(), pr = pedalRange(S.device);
    if (raw !== "") {   // blank: the device's default (the middle of its ankle height range)
      const v = parseNumber(raw);
      if (!Number.isFinite(v)) errors.pedal_offset_mm = t("msg.not_number", { label: labelOf("pedal_offset_mm"), got: t("msg.got_typed", { value: raw }) });
      else if (pr && (v < pr[0] || v > pr[1])) errors.pedal_offset_mm = rangeSentence("pedal_offset_mm", pr[0], pr[1], v);
      leg.pedal_offset_mm = v;
    }
  }
  return { leg, errors };
}
// the pedal offset's field shows only with the pedal as the tracked point
function showPedal() { $("pedal-field").hidden = $("end_point").value !== "pedal"; }

function showErrors(errors) {
  for (const f of FORM_FIELDS) {
    const msg = errors[f] || "";
    $("err-" + f).textContent = msg;
    $(f).closest(".field").classList.toggle("invalid", !!msg);
    $(f).setAttribute("aria-invalid", msg ? "true" : "false");
  }
}
function serverErrors(e) {
  const errs = {};
  const d = e.data && e.data.detail;
  if (Array.isArray(d)) for (const x of d) {
    const f = (x.field || "").replace(/^leg\./, "");
    if (FORM_FIELDS.includes(f)) errs[f] = plainError(x);
  }
  return errs;
}

// ---------------------------------------------------------------- workspace + plans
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
function currentDomainCircles() { return S.domain === "largest" ? [S.circles.largest] : (S.circles.domains[S.domain] || []); }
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

// ---------------------------------------------------------------- the trajectory
function timeValue() { return parseNumber($("time-value").value); }
const TIME_MIN_S = 0.1, TIME_MAX_S = 3600; // robot.bounds MIN_TIME_S, MAX_TIME_S
// the period / duration as typed: a sentence when it is not one the server takes
function timeError() {
  const raw = $("time-value").value.trim(), v = parseNumber(raw), label = $("time-label").firstChild.textContent.trim();
  if (!Number.isFinite(v)) return raw === "" ? t("msg.required", { label }) : t("msg.not_number", { label, got: t("msg.got_typed", { value: raw }) });
  if (v < TIME_MIN_S || v > TIME_MAX_S) return t("msg.between", { label, lo: TIME_MIN_S, hi: TIME_MAX_S, unit: " s", got: t("msg.got_number", { value: v, unit: "" }) });
  return "";
}
// the ankle profile of the form ({mode, ...} in REST units), null when the ankle is held at
// 0; {error} when a field is not one the server takes (said next to the field)
const ANKLE_FIELDS = { foot_angle: [["ankle-foot-deg", "foot_deg", -90, 90]],
  flexion: [["ankle-amplitude-deg", "amplitude_deg", 0, 90], ["ankle-center-deg", "center_deg", -90, 90],
    ["ankle-cycles", "cycles", 1, 1000]] };
function ankleSpec() {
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
function ankleRange() {
  const j = S.device && S.device.joints.ankle, L = S.leg || {};
  return [L.ankle_min_deg ?? (j && j.min_deg), L.ankle_max_deg ?? (j && j.max_deg)];
}
function showAnkleRows() {
  const mode = $("ankle-mode").value;
  $("ankle-foot-row").hidden = mode !== "foot_angle"; $("ankle-flex-rows").hidden = mode !== "flexion";
}
function currentTrajectory() {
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
function timeLabel() {
  const t = currentTrajectory();
  const kind = t ? t.kind : (S.mode === "line" ? "line" : "circle");
  const words = document.createElement("span"), unit = Object.assign(document.createElement("span"), { className: "unit", textContent: "s" });
  words.textContent = tr(kind === "circle" ? "field.period_s" : kind === "line" ? "console.time.out_and_back" : "field.duration_s");
  $("time-label").replaceChildren(words, " ", unit);
}
function invalidate() {
  S.validation = null;
  $("verdict").textContent = ""; $("verdict").className = "verdict";
  $("checklist").innerHTML = "";
  for (const b of ["export-csv", "export-json", "save-plan"]) $(b).disabled = true;
  timeLabel();
}

// ---------------------------------------------------------------- SVG
let view = null; // {minx, maxy, w, h, k}
function el(tag, attrs, parent) {
  const e = document.createElementNS(SVGNS, tag);
  for (const [k, v] of Object.entries(attrs || {})) e.setAttribute(k, v);
  if (parent) parent.appendChild(e);
  return e;
}
function drawAll() {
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

function currentPose() {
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
function drawLeg(g, pose) {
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

// ---------------------------------------------------------------- drawing
// the drawn path as points (mm): the smoothed free curve, the circle (also while its radius
// is dragged) or the line, fine enough that no outside stretch hides between two samples
function drawnPath() {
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
const pathKey = (path) => path ? `${path.length}:${path[0]}:${path[path.length >> 1]}:${path[path.length - 1]}` : "";
let liveBusy = false, livePending = false;
async function liveCheck() {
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
function showDrawControls() {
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
async function smoothDrawn() {
  const d = S.draw, seq = ++smoothSeq;
  const closed = d.closed && d.points.length >= 3;
  try {
    const r = await api("/api/plans/freeform", { waypoints_mm: d.points, duration_s: Math.max(0.1, timeValue() || 10), closed, sample_hz: 50, leg: S.leg, device: S.device.id });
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
function installDrawing() {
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

// ---------------------------------------------------------------- validation
// One line per failed check, the same in the banner and in the checklist: the joint, the
// worst value, the limit, when, and by how much.  It is made from the violation at the
// check's worst (the largest share of its limit), not from the first one in time.
const QUANTITY = Object.fromEntries(["joint_speed", "joint_acceleration", "joint_torque", "actuator_speed"]
  .map((c) => [c, t(`quantity.${c}`)]));
QUANTITY.ankle_speed = QUANTITY.joint_speed; QUANTITY.ankle_acceleration = QUANTITY.joint_acceleration;
const JOINTS = ["hip", "knee", "ankle"];
const jointWord = (j) => JOINTS.includes(j) ? t(`joint.${j}`) : (j || "");
const cap = (x) => x && lang === "en" ? x[0].toUpperCase() + x.slice(1) : x;
function worstViolation(c, v) {
  const mine = (v.violations || []).filter((x) => x.check === c.name);
  const share = (x) => (x.value === null || !isFinite(x.value)) ? -Infinity : x.limit > 0 ? x.value / x.limit : x.value;
  let best = null;
  for (const x of mine) if (!best || share(x) > share(best)) best = x;
  return best;
}
function failLine(c, v) {
  const w = worstViolation(c, v);
  if (!w) return c.summary;
  if (c.name === "ankle_range" && w.value !== null && isFinite(w.value))
    { // the range in force: the patient's, narrowed by the margin (the comfort margin by default)
      const m = (v.limits && v.limits.margin_deg) || 0, [lo, hi] = ankleRange();
      return tr("console.ankle.fail_range", { past: fmt(w.value, 2), t: fmt(w.t_s, 2), lo: fmt(lo + m, 1), hi: fmt(hi - m, 1) });
    }
  if (w.value === null || !isFinite(w.value) || !(w.limit > 0) || !QUANTITY[c.name]) return cap(violationText(w));
  const d = c.unit === "deg/s^2" ? 0 : 1, unit = c.unit.replace("^2", "²");
  const over = w.value - w.limit;
  return t("console.fail_line", { joint: cap(jointWord(w.joint)), quantity: QUANTITY[c.name], value: fmt(w.value, d), unit,
    t: fmt(w.t_s, 2), limit: fmt(w.limit, 0), over: fmt(over, d), pct: fmt(100 * w.value / w.limit, 0) }).trim();
}
// how much of the device's own limit a passing check uses: "uses 72 % of the knee speed limit"
const DEVICE_KEY = { joint_speed: "max_speed_dps", joint_acceleration: "max_accel_dps2", joint_torque: "max_torque_nm",
  ankle_speed: "max_speed_dps", ankle_acceleration: "max_accel_dps2" };
function headroomUsed(c) {
  const key = DEVICE_KEY[c.name], j = c.joint;
  const d = key && j && S.device && S.device.joints[j] && S.device.joints[j][key];
  if (!d || !(d.value > 0) || c.worst === null || !isFinite(c.worst)) return "";
  return t("console.headroom", { pct: fmt(100 * c.worst / d.value, 0), joint: jointWord(j), quantity: QUANTITY[c.name],
    worst: fmt(c.worst, 1), limit: fmt(d.value, 0), unit: c.unit.replace("^2", "²") });
}
function renderChecklist(v) {
  const ul = $("checklist"); ul.innerHTML = "";
  for (const c of v.checks) {
    const li = document.createElement("li");
    const cls = !c.applicable ? "na" : c.ok ? "ok" : c.severity === "warning" ? "warn" : "bad";
    li.className = cls; li.dataset.check = c.name;
    const icon = { ok: "✓", bad: "✗", warn: "⚠", na: "–" }[cls];
    const word = t(`console.check.${cls}`);
    let worst = (c.worst !== null && c.limit !== null) ? t("console.check.worst", { worst: fmt(c.worst, 1), limit: fmt(c.limit, 1), unit: c.unit }) : "";
    const used = headroomUsed(c);
    if (c.ok && used) worst = ` · ${used}`;

    if ((c.name === "workspace" || c.name === "ankle_range") && c.worst !== null) worst = c.ok ? "" : t("console.check.past_limit", { v: fmt(c.worst, 2) });
    if (c.name === "actuator_stroke" && c.worst !== null) worst = c.ok ? t("console.check.spare", { v: fmt(-c.worst, 1) }) : t("console.check.out_of_range", { v: fmt(c.worst, 1) });
    if (c.name === "singularity" && c.worst !== null) worst = t("console.check.singularity", { v: fmt(c.worst, 1), limit: fmt(c.limit, 0) });
    // the validator's summary is English: another language says the same from the numbers
    let detail = lang === "en" ? c.summary : checkDetail(c);
    if (c.name === "workspace" && c.ok && v.limits && v.limits.margin_deg > 0 && isFinite(c.worst))
      detail = t("console.check.margin_kept", { kept: fmt(v.limits.margin_deg - c.worst, 1), margin: fmt(v.limits.margin_deg, 1) });
    const failed = cls === "bad" || cls === "warn";
    if (failed) { worst = ""; li.dataset.line = failLine(c, v); }
    li.innerHTML = `<span class="icon" aria-hidden="true">${icon}</span><span><span class="name"></span> — <b>${word}</b>${worst}${c.assumed ? t("console.check.assumed") : ""}<br><span class="detail"></span></span>`;
    const nm = li.querySelector(".name");
    nm.textContent = CHECK_LABELS[c.name] || c.name;
    nm.title = CHECK_TECH[c.name] || c.name;
    li.querySelector(".detail").textContent = failed ? li.dataset.line : detail;
    li.setAttribute("aria-label", `${CHECK_LABELS[c.name] || c.name}: ${word}. ${li.querySelector(".detail").textContent}`);
    ul.appendChild(li);
  }
  const vd = $("verdict");
  const failed = v.checks.filter((c) => !c.ok && c.severity === "error");
  vd.className = "verdict " + (v.valid ? "ok" : "bad");
  vd.textContent = v.valid ? t("console.verdict.safe", { s: fmt(v.duration_s, 1), n: v.n_samples })
    : t("console.verdict.unsafe", { lines: failed.map((c) => t("console.verdict.line", { check: CHECK_LABELS[c.name] || c.name, line: failLine(c, v) })).join(" ") });
}
// a passing or failing check in words, from its numbers (for a language the validator does not speak)
function checkDetail(c) {
  if (!c.applicable) return t("console.check.detail.na");
  if (c.worst === null || c.worst === undefined || !isFinite(c.worst)) return c.ok ? t("console.check.detail.ok") : t("console.check.detail.bad");
  const unit = String(c.unit || "").replace("^2", "²");
  return t("console.check.detail.worst", { joint: jointWord(c.joint), worst: fmt(c.worst, 1), limit: fmt(c.limit, 1), unit });
}

// cycles as typed: a whole number 1..1000, never rounded or clamped behind the user's back
function readCycles() {
  const raw = $("cycles").value.trim(), n = /^\d+$/.test(raw) ? Number(raw) : NaN;
  return Number.isInteger(n) && n >= 1 && n <= 1000 ? n : NaN;
}
function cyclesOk() {
  const ok = Number.isFinite(readCycles());
  const raw = $("cycles").value.trim();
  $("err-cycles").textContent = ok ? "" : t("console.cycles.error", { got: t(/^\d+$/.test(raw) ? "msg.got_text" : "msg.got_typed", { value: raw }) });
  $("cycles").setAttribute("aria-invalid", ok ? "false" : "true");
  return ok;
}

export async function validateNow() {
  if (!cyclesOk()) { status(tr("console.fix_cycles"), "bad"); return null; }
  if (S.formInvalid) { status(tr("console.fix_fields_validate"), "bad"); return null; }
  const t = currentTrajectory();
  if (!t) { status(tr("console.choose_first"), "bad"); return null; }
  const terr = timeError();
  $("err-time").textContent = terr;
  $("time-value").setAttribute("aria-invalid", terr ? "true" : "false");
  if (terr) { status(terr, "bad"); return null; }
  const lim = limitsOk();
  if (!lim) { $("limits-box").open = true; status(tr("console.fix_limits"), "bad"); return null; }
  const ank = ankleSpec();
  if (ank && ank.error) { status(ank.error, "bad"); return null; }
  status(tr("console.validating"));
  try {
    const body = { leg: S.leg, device: S.device.id, trajectory: t, sample_hz: 100 };
    if (lim.limits) body.limits = lim.limits;
    const v = await api("/api/validate", body);
    await withUplot();
    S.validation = v; S.validatedTrajectory = t; S.validatedLimits = lim.limits; S.poseT = 0;
    renderChecklist(v);
    drawAll();
    renderPlots(v);
    for (const b of ["export-csv", "export-json"]) $(b).disabled = false;
    $("save-plan").disabled = !S.patientId;
    status(tr(v.valid ? "console.validated.safe" : "console.validated.unsafe"), v.valid ? "ok" : "bad");
    return v;
  } catch (e) {
    status(e.message, "bad");
    if (!placeLimitErrors(e)) {
      const d = e.data && e.data.detail;
      const t = Array.isArray(d) && d.find((x) => /^trajectory\.(period_s|duration_s)$/.test(x.field || ""));
      $("err-time").textContent = t ? plainError(t) : "";
    }
    return null;
  }
}

// the answer's reason in this page's language, from its code (r.reason is the English of it)
function fastestReason(r) {
  const p = { ...(r.reason_params || {}) };
  if (p.field) p.field = tr(`fastest.field.${p.field}`);
  for (const k of ["failed", "optimal_failed"]) {
    if (Array.isArray(p[k])) p[k] = p[k].map((c) => tr(`check.${c}`)).join(lang === "zh" ? "、" : ", ");
  }
  for (const k of ["value_s", "duration_s", "optimal_s"]) if (typeof p[k] === "number") p[k] = fmt(p[k], 2);
  return sayCode("fastest", r.reason_code, p);
}

async function fastestSafe() {
  if (!cyclesOk()) { status(tr("console.fix_cycles"), "bad"); return; }
  if (S.formInvalid) { status(tr("console.fix_fields"), "bad"); return; }
  const t = currentTrajectory();
  if (!t) { status(tr("console.choose_first"), "bad"); return; }
  status(tr("console.fastest.searching"));
  $("fastest").disabled = true;
  try {
    const lim = limitsOk();
    if (!lim) { $("limits-box").open = true; status(tr("console.fix_limits"), "bad"); return; }
    const body = { leg: S.leg, device: S.device.id, trajectory: t, sample_hz: 100, include_samples: false };
    if (lim.limits) body.limits = lim.limits;
    const r = await api("/api/plans/fastest", body);
    const why = r.reason_code ? fastestReason(r)
      : tr(r.feasible ? "console.fastest.found" : "console.fastest.none", { s: fmt(r.value_s, 2) });
    if (r.feasible) {
      $("time-value").value = r.value_s.toFixed(2); status(why, "ok"); await validateNow();
      // the verdict of the answer replaces the status line: keep the reason before it
      const el = $("status");
      if (!el.classList.contains("bad")) el.textContent = `${why}${lang === "zh" ? "" : " "}${el.textContent}`;
    }
    else status(why, "bad");
  } catch (e) { status(e.message, "bad"); } finally { $("fastest").disabled = false; }
}

// ---------------------------------------------------------------- plots (uPlot)
function renderPlots(v) {
  for (const p of S.plots) p.destroy();
  S.plots = [];
  const box = $("plots"); box.innerHTML = "";
  const s = v.samples, t = s.t_s, L = S.leg;
  const flat = (x) => t.map(() => x);
  const lim = v.limits;
  const fails = plotFailures(v);
  const mk = (title, series, data, bands, yLabel) => {
    const div = document.createElement("div"); div.className = "plot"; div.dataset.plot = title;
    const h = document.createElement("h3"); h.textContent = tr(title); div.appendChild(h); box.appendChild(div);
    if (has(title + ".tech")) h.title = tr(title + ".tech");
    const width = Math.max(300, div.clientWidth - 4);
    const mine = fails.filter((f) => f.plot === title);
    const u = new uPlot({ width, height: 220, series: [{ label: tr("plot.t") }, ...series], bands,
      axes: [{ label: tr("plot.t") }, { label: yLabel }], scales: { x: { time: false } },
      cursor: { drag: { x: true, y: false } }, hooks: { draw: [(u) => placeFailures(u, mine)] } }, [t, ...data], div);
    S.plots.push(u);
    addFailures(u, div, mine, data);
    placeFailures(u, mine);
  };
  const hmax = S.ws.effective.hip_max_deg;
  mk("plot.angles", [
    { label: tr("plot.hip", { unit: "deg" }), stroke: "#2f6fb5", width: 2 }, { label: tr("plot.knee", { unit: "deg" }), stroke: "#6b4ea2", width: 2 },
    { label: tr("plot.hip_max"), stroke: "rgba(47,111,181,.5)", dash: [4, 4] }, { label: tr("plot.hip_min"), stroke: "rgba(47,111,181,.5)", dash: [4, 4] },
    { label: tr("plot.knee_max"), stroke: "rgba(107,78,162,.5)", dash: [4, 4] }, { label: tr("plot.knee_min"), stroke: "rgba(107,78,162,.5)", dash: [4, 4] }],
  [s.hip_deg, s.knee_deg, flat(hmax), flat(L.hip_min_deg), flat(L.knee_max_deg), flat(L.knee_min_deg)],
  [{ series: [3, 4], fill: "rgba(47,111,181,.08)" }, { series: [5, 6], fill: "rgba(107,78,162,.08)" }], "deg");
  mk("plot.speeds", [
    { label: tr("plot.hip", { unit: "deg/s" }), stroke: "#2f6fb5", width: 2 }, { label: tr("plot.knee", { unit: "deg/s" }), stroke: "#6b4ea2", width: 2 },
    { label: tr("plot.hip_limit"), stroke: "rgba(47,111,181,.6)", dash: [4, 4] }, { label: tr("plot.knee_limit"), stroke: "rgba(107,78,162,.6)", dash: [4, 4] },
    { label: "-" + tr("plot.hip_limit"), stroke: "rgba(47,111,181,.6)", dash: [4, 4] }, { label: "-" + tr("plot.knee_limit"), stroke: "rgba(107,78,162,.6)", dash: [4, 4] }],
  [s.hip_dps, s.knee_dps, flat(lim.hip_max_speed_dps), flat(lim.knee_max_speed_dps), flat(-lim.hip_max_speed_dps), flat(-lim.knee_max_speed_dps)], [], "deg/s");
  mk("plot.accels", [
    { label: tr("plot.hip", { unit: "deg/s²" }), stroke: "#2f6fb5", width: 2 }, { label: tr("plot.knee", { unit: "deg/s²" }), stroke: "#6b4ea2", width: 2 },
    { label: tr("plot.hip_limit"), stroke: "rgba(47,111,181,.6)", dash: [4, 4] }, { label: tr("plot.knee_limit"), stroke: "rgba(107,78,162,.6)", dash: [4, 4] },
    { label: "-" + tr("plot.hip_limit"), stroke: "rgba(47,111,181,.6)", dash: [4, 4] }, { label: "-" + tr("plot.knee_limit"), stroke: "rgba(107,78,162,.6)", dash: [4, 4] }],
  [s.hip_dps2, s.knee_dps2, flat(lim.hip_max_accel_dps2), flat(lim.knee_max_accel_dps2), flat(-lim.hip_max_accel_dps2), flat(-lim.knee_max_accel_dps2)], [], "deg/s²");
  mk("plot.torques", [
    { label: tr("plot.hip", { unit: "N m" }), stroke: "#2f6fb5", width: 2 }, { label: tr("plot.knee", { unit: "N m" }), stroke: "#6b4ea2", width: 2 },
    { label: tr("plot.hip_max"), stroke: "rgba(47,111,181,.6)", dash: [4, 4] }, { label: tr("plot.knee_max"), stroke: "rgba(107,78,162,.6)", dash: [4, 4] }],
  [s.hip_torque_nm, s.knee_torque_nm, flat(lim.hip_max_torque_nm), flat(lim.knee_max_torque_nm)], [], "N m");
  if (s.ankle_deg) { // the ankle profile: its angle against the patient's range, its speed against the limit
    mk("plot.ankle", [
      { label: tr("plot.ankle_angle"), stroke: "#0f8a5f", width: 2 }, { label: tr("plot.ankle_speed"), stroke: "#a86200", width: 1.5 },
      { label: tr("plot.ankle_max"), stroke: "rgba(15,138,95,.5)", dash: [4, 4] }, { label: tr("plot.ankle_min"), stroke: "rgba(15,138,95,.5)", dash: [4, 4] }],
    [s.ankle_deg, s.ankle_dps, flat(ankleRange()[1]), flat(ankleRange()[0])],
    [{ series: [3, 4], fill: "rgba(15,138,95,.08)" }], tr("plot.ankle_units"));
  }
  if (s.hip_screw_mm) {
    mk("plot.screws", [
      { label: tr("plot.hip_screw", { unit: "mm" }), stroke: "#0f8a5f", width: 2 }, { label: tr("plot.knee_screw_len"), stroke: "#a86200", width: 2 },
      { label: tr("plot.knee_d2"), stroke: "#c62828", width: 1.5 }],
    [s.hip_screw_mm, s.knee_screw_mm, s.knee_d2_mm], [], "mm");
    mk("plot.screw_speeds", [
      { label: tr("plot.hip_screw", { unit: "mm/s" }), stroke: "#0f8a5f", width: 2 }, { label: tr("plot.knee_screw", { unit: "mm/s" }), stroke: "#a86200", width: 2 }],
    [s.hip_screw_mm_s, s.knee_screw_mm_s], [], "mm/s");
  } else {
    const p = document.createElement("p"); p.className = "note"; p.textContent = tr("plot.motors", { device: S.device.id }); box.appendChild(p);
  }
}

// A failed check in the plot of its quantity: a red band over each stretch where its joint
// is past the limit, a ring at the worst point, and under the plot the very line the banner
// and the checklist say (failLine).  Checks with no plot of their own band the angle plot.
const FAIL_PLOT = { joint_speed: "plot.speeds", joint_acceleration: "plot.accels", joint_torque: "plot.torques",
  workspace: "plot.angles", actuator_speed: "plot.screw_speeds", actuator_stroke: "plot.screws",
  ankle_range: "plot.ankle", ankle_speed: "plot.ankle", ankle_acceleration: "plot.ankle" };
function plotFailures(v) {
  const out = [];
  for (const c of v.checks) {
    if (c.ok || !c.applicable) continue;
    const w = worstViolation(c, v);
    if (!w) continue;
    let plot = FAIL_PLOT[c.name] || "plot.angles";
    if ((plot === "plot.screws" || plot === "plot.screw_speeds") && !v.samples.hip_screw_mm) plot = "plot.angles";
    const stretches = (v.violations || []).filter((x) => x.check === c.name && x.joint === w.joint);
    const series = FAIL_PLOT[c.name] && plot === FAIL_PLOT[c.name] ? (plot === "plot.ankle"
      ? { ankle_range: 0, ankle_speed: 1 }[c.name] : { hip: 0, knee: 1 }[w.joint]) : undefined;
    out.push({ check: c.name, plot, worst: w, stretches, series, severity: c.severity,
      line: failLine(c, v), label: CHECK_LABELS[c.name] || c.name });
  }
  return out;
}
function addFailures(u, div, fails, data) {
  for (const f of fails) {
    f.bands = f.stretches.map((x) => {
      const b = document.createElement("div"); b.className = `fail-band ${f.severity}`;
      Object.assign(b.dataset, { check: f.check, joint: f.worst.joint || "", start: x.start_s, end: x.end_s });
      b.title = tr("plot.fail_caption", { check: f.label, line: f.line }); u.over.appendChild(b); return [b, x];
    });
    if (f.series !== undefined) {
      const m = document.createElement("div"); m.className = "fail-mark";
      // the worst value (the validator's, which may lie between two samples) on the side of its sample
      const near = data[f.series][f.worst.index];
      const y = QUANTITY[f.check] && isFinite(f.worst.value) ? (near < 0 ? -1 : 1) * f.worst.value : near;
      Object.assign(m.dataset, { check: f.check, joint: f.worst.joint, t: f.worst.t_s, y, value: f.worst.value, limit: f.worst.limit });
      m.title = tr("plot.fail_caption", { check: f.label, line: f.line }); u.over.appendChild(m); f.mark = [m, f.worst.t_s, y];
    }
    const p = document.createElement("p"); p.className = `fail-caption ${f.severity === "warning" ? "warn-text" : "bad-text"}`;
    Object.assign(p.dataset, { check: f.check, joint: f.worst.joint || "", value: f.worst.value, limit: f.worst.limit });
    p.textContent = tr("plot.fail_caption", { check: f.label, line: f.line });
    div.appendChild(p);
  }
}
function placeFailures(u, fails) {
  for (const f of fails) {
    for (const [b, x] of f.bands || []) {
      const l = u.valToPos(x.start_s, "x"), r = u.valToPos(x.end_s, "x");
      b.style.left = `${Math.min(l, r - 3)}px`; b.style.width = `${Math.max(3, r - l)}px`;
    }
    if (f.mark) {
      const [m, tt, y] = f.mark;
      m.style.left = `${u.valToPos(tt, "x")}px`; m.style.top = `${u.valToPos(y, "y")}px`;
    }
  }
}

// ---------------------------------------------------------------- export
// exports are named by the patient's code (or "demo"), the device and the date, and open
// with a header: patient code, device, leg, limits in force and the verdict
function exportName(ext) {
  const d = new Date(), day = `${d.getFullYear()}-${String(d.getMonth() + 1).padStart(2, "0")}-${String(d.getDate()).padStart(2, "0")}`;
  const code = String(S.patientCode || "demo").replace(/[^A-Za-z0-9_.-]/g, "_");
  return `${code}_${S.device.id}_${day}.${ext}`;
}
function exportHeader() {
  const v = S.validation, failed = v.checks.filter((c) => !c.ok && c.severity === "error").map((c) => c.name);
  return { patient_code: S.patientCode || null, device: S.device.id, leg: S.leg,
    limits: v.limits, trajectory: S.validatedTrajectory,
    verdict: v.valid ? "safe" : `unsafe: ${failed.join(", ")}`, exported_at: new Date().toISOString() };
}
function download(name, text, type) {
  const a = document.createElement("a");
  a.href = URL.createObjectURL(new Blob([text], { type })); a.download = name; a.click();
  setTimeout(() => URL.revokeObjectURL(a.href), 1000);
}
// every series of the samples, as the JSON holds them (points as x_mm, y_mm; violating as 0/1)
function exportCsv() {
  const s = S.validation.samples, cols = [];
  for (const [k, col] of Object.entries(s)) {
    if (!Array.isArray(col) || col.length !== s.t_s.length) continue;
    if (k === "points_mm") cols.push(["x_mm", col.map((p) => p[0])], ["y_mm", col.map((p) => p[1])]);
    else if (k === "violating") cols.push([k, col.map((b) => (b ? 1 : 0))]);
    else cols.push([k, col]);
  }
  const h = exportHeader();
  const head = Object.entries(h).map(([k, v]) => `# ${k}: ${typeof v === "string" || v === null ? v ?? "" : JSON.stringify(v)}`);
  const lines = [...head, cols.map((c) => c[0]).join(",")];
  for (let i = 0; i < s.t_s.length; i++) lines.push(cols.map((c) => c[1][i] === null ? "" : +Number(c[1][i]).toPrecision(10)).join(","));
  download(exportName("csv"), lines.join("\n") + "\n", "text/csv");
}
function exportJson() {
  download(exportName("json"), JSON.stringify({ header: exportHeader(), device: S.device.id, leg: S.leg, trajectory: S.validatedTrajectory, validation: S.validation }, null, 1), "application/json");
}

// ---------------------------------------------------------------- playback
// The server owns what plays (the run bar shows it on every page); this panel starts the
// form's trajectory and shows the leg player's true state: the speed and loop in force,
// the time, and why a control was refused, beside it.
async function play() {
  if (isActive(S.run)) { $("play-msg").textContent = "✗ " + tr("console.play.running"); return; }
  if (!cyclesOk()) { $("play-msg").textContent = "✗ " + tr("console.fix_cycles"); return; }
  if (S.formInvalid) { $("play-msg").textContent = "✗ " + tr("console.play.fix_fields"); return; }
  const t = currentTrajectory();
  if (!t) { $("play-msg").textContent = "✗ " + tr("console.choose_first"); return; }
  if (!S.validation && !(await validateNow())) {
    $("play-msg").textContent = tr("console.play.not_played", { why: $("err-time").textContent || $("status").textContent }); return;
  }
  $("play-msg").textContent = "";
  try {
    const lim = limitsOk();
    if (!lim) { $("play-msg").textContent = "✗ " + tr("console.fix_limits"); return; }
    const body = { leg: S.leg, device: S.device.id, trajectory: t, speed: Number($("speed").value), loop: $("loop").checked };
    if (lim.limits) body.limits = lim.limits;
    if (S.patientId) body.patient_id = S.patientId; // a play for a patient is one of their sessions
    await api("/api/playback", body);
    if (S.patientId) showSessions().catch(() => {});
  } catch (e) {
    const d = e.data && e.data.detail;
    const lines = d && d.violations ? d.violations.slice(0, 3).map(violationText).join("; ") : "";
    const why = e.data ? plainErrors(e.data).join(" ") + (lines ? " " : "") : e.message;
    $("play-msg").textContent = tr("console.play.not_played", { why: `${why}${lines}` });
  }
}
function flash(id, text) {
  const el = $(id); el.textContent = text;
  clearTimeout(el._t); el._t = setTimeout(() => { el.textContent = ""; }, 10000);
}
// the speed select shows the speed in force (a refused change goes back to it)
function showSpeed(speed) {
  const sel = $("speed"), v = String(speed);
  if (![...sel.options].some((o) => o.value === v)) sel.add(new Option("×" + v, v));
  sel.value = v;
}
async function changeSpeed() {
  if (!isActive(S.run)) return; // the next Play uses it
  const want = Number($("speed").value);
  try { await control("leg", "speed", { speed: want }); $("speed-msg").textContent = ""; }
  catch (e) { flash("speed-msg", "✗ " + e.message); showSpeed(live.state.leg ? live.state.leg.speed : 1); }
}
async function changeLoop() {
  if (!isActive(S.run)) return;
  const want = $("loop").checked;
  try { await control("leg", "loop", { loop: want }); $("loop-msg").textContent = ""; }
  catch (e) { flash("loop-msg", "✗ " + e.message); $("loop").checked = !!(live.state.leg && live.state.leg.loop); }
}
async function seekTo(t) {
  try { await control("leg", "seek", { t_s: t }); $("seek-msg").textContent = ""; }
  catch (e) { flash("seek-msg", "✗ " + e.message); }
  S.seekDrag = false;
}
async function pauseResume() {
  const st = S.run;
  if (!isActive(st)) return;
  await control("leg", st.state === "paused" || st.state === "pausing" ? "resume" : "pause").catch(() => {});
}

// is what plays the form's leg and trajectory? (then the 2D view draws its pose)
function near(a, b) {
  if (typeof a === "number" && typeof b === "number") return Math.abs(a - b) <= 1e-6 * (1 + Math.abs(a));
  if (Array.isArray(a) && Array.isArray(b)) return a.length === b.length && a.every((x, i) => near(x, b[i]));
  return a === b;
}
function sameRun(w) {
  if (!w || !w.leg || !S.leg || !S.device || w.device !== S.device.id) return false;
  for (const [k, v] of Object.entries(S.leg)) if (w.leg[k] !== undefined && !near(w.leg[k], v)) return false;
  const t = currentTrajectory();
  if (!t || !w.trajectory || w.trajectory.kind !== t.kind) return false;
  for (const [k, v] of Object.entries(t)) {
    if (k === "ankle") continue; // the 2D view draws the leg only
    const got = w.trajectory[k] === undefined && k === "closed" ? false : w.trajectory[k];
    if (!near(got, v)) return false;
  }
  return true;
}
// the form that would change the running exercise is locked while it runs
const LOCKABLE = "#leg-form input, #leg-form select, .modes button, #workspace-panel .tools input, " +
  "#workspace-panel .tools select, #workspace-panel .tools button, #time-value, #cycles, #fastest, #limit-fields input, " +
  "#patient-select, #patient-create, #patient-update, #patient-import, #records-panel #plans-list button, #validate";
function setLocked(on) {
  if (S.locked === on) { if (on) lockRecords(); return; }
  S.locked = on;
  if (on) window.__rc.locks = (window.__rc.locks || 0) + 1;
  for (const el of document.querySelectorAll(LOCKABLE)) {
    if (on) { el.dataset.wasDisabled = el.disabled ? "1" : ""; el.disabled = true; }
    else if (el.dataset.wasDisabled !== undefined) { el.disabled = el.dataset.wasDisabled === "1"; delete el.dataset.wasDisabled; }
  }
  $("ws").classList.toggle("locked", on);
}
function lockRecords() { // plans are listed again after a change: keep their buttons locked
  for (const el of document.querySelectorAll("#records-panel #plans-list button")) {
    if (el.dataset.wasDisabled === undefined) { el.dataset.wasDisabled = el.disabled ? "1" : ""; el.disabled = true; }
  }
}
function onLive(msg, state) {
  const st = state.leg;
  if (!st) return;
  const was = S.run;
  S.run = st;
  const active = isActive(st);
  const mine = active && sameRun(st.what);
  setLocked(active);
  $("play").disabled = active;
  const resume = st.state === "paused" || st.state === "pausing";
  iconButton($("pause"), resume ? "play" : "pause", t(resume ? "runbar.resume" : "runbar.pause"));
  $("pause").disabled = !active || st.state === "stopping" || st.state === "seeking";
  $("stop").disabled = !active || st.state === "stopping";
  if (st.state !== "idle") { showSpeed(st.speed); $("loop").checked = st.loop; }
  $("loop").disabled = active && !st.loopable;
  $("loop").title = st.loop_refused ? t("console.loop_refused", { why: st.loop_refused }) : "";
  const sk = $("seek");
  sk.max = st.duration_s || 1;
  if (!S.seekDrag) { sk.value = st.t_s; $("seek-out").textContent = `${fmt(st.t_s, 1)} s`; }
  sk.disabled = !(st.state === "paused" || st.state === "finished");
  const note = $("lock-note");
  note.hidden = !active;
  if (active) {
    $("lock-text").textContent = mine
      ? t("console.lock.mine", { state: t(`runbar.state.${st.state}`) })
      : t("console.lock.other", { what: describeRun(st), from: t(st.what && st.what.started_from === "page" ? "console.lock.from_page" : "console.lock.from_api") });
    $("show-run").hidden = mine || !(st.what && st.what.leg && st.what.trajectory && st.what.trajectory.kind !== "samples");
  }
  // the leg on the 2D view: the running exercise's pose, only when it is this form's
  const pose = mine && st.pose && st.pose.hip_deg !== null ? st.pose : null;
  if (pose || S.livePose) {
    S.livePose = pose;
    if (!S.legFrame) S.legFrame = requestAnimationFrame(() => { // at most once per frame
      S.legFrame = null;
      const g = S.ws && document.getElementById("ws-data");
      if (g) drawLeg(g, currentPose());
    });
  }
  const ended = msg.type === "event" && (msg.event === "stopped" || msg.event === "finished");
  if (ended && S.patientId) showSessions().catch(() => {});
  if (was && isActive(was) && !active && S.patientId) showPlans().catch(() => {});
}
// load what runs into the form (its leg, device, trajectory and limits), as a plan loads
async function showRun() {
  const w = S.run && S.run.what;
  if (!w) return;
  loadLeg({ ...w.leg, device: w.device });
  loadTrajectory(w.trajectory, w.limits);
  await refresh();
  await validateNow();
  onLive({ type: "state" }, live.state);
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

// ---------------------------------------------------------------- wiring
function setMode(mode) {
  S.mode = mode;
  for (const b of document.querySelectorAll(".modes button")) {
    b.setAttribute("aria-selected", String(b.dataset.mode === mode));
    b.tabIndex = b.dataset.mode === mode ? 0 : -1; // the tabs are one stop; arrows move within
  }
  $("circle-tools").hidden = mode !== "circle"; $("line-tools").hidden = mode !== "line"; $("draw-tools").hidden = mode !== "draw";
  invalidate(); drawAll();
}
async function init() {
  buildLimitFields();
  for (const [f] of LIMIT_FIELDS) $(`lim-${f}`).addEventListener("input", () => { invalidate(); readLimits(); });
  $("lim-margin_deg").value = COMFORT_MARGIN_DEG; $("comfort-pct").value = COMFORT_PCT;
  $("lim-margin_deg").addEventListener("input", () => { S.inputT0 = performance.now(); refresh(); });
  $("comfort-pct").addEventListener("input", () => { invalidate(); readLimits(); });
  $("ankle-mode").addEventListener("change", () => { showAnkleRows(); ankleSpec(); invalidate(); });
  for (const id of ["ankle-foot-deg", "ankle-amplitude-deg", "ankle-center-deg", "ankle-cycles"])
    $(id).addEventListener("input", () => { ankleSpec(); invalidate(); });
  const devs = await api("/api/devices");
  // the option says the id (short enough to show whole); the full name is the note below
  for (const d of devs) { S.devices[d.id] = d; const o = new Option(d.id, d.id); o.title = d.name; $("device").add(o); }
  loadLeg(DEMO);
  readLimits(); // the comfort note
  const form = $("leg-form");
  form.addEventListener("input", () => { S.inputT0 = performance.now(); refresh(); });
  $("device").addEventListener("change", () => { showDevice(); S.inputT0 = performance.now(); refresh(); });
  for (const id of ["side", "posture"]) $(id).addEventListener("change", () => { S.inputT0 = performance.now(); refresh(); });
  $("end_point").addEventListener("change", showPedal);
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
  $("time-value").addEventListener("input", () => { invalidate(); drawAll(); });
  $("cycles").addEventListener("input", () => { invalidate(); cyclesOk(); });
  $("validate").addEventListener("click", validateNow);
  $("fastest").addEventListener("click", fastestSafe);
  $("export-csv").addEventListener("click", exportCsv);
  $("export-json").addEventListener("click", exportJson);
  iconButton($("play"), "play", t("console.play")); iconButton($("pause"), "pause", t("runbar.pause")); iconButton($("stop"), "stop", t("runbar.stop"));
  $("play").addEventListener("click", play);
  $("pause").addEventListener("click", pauseResume);
  $("stop").addEventListener("click", () => control("leg", "stop").catch(() => {}));
  $("seek").addEventListener("input", (e) => { S.seekDrag = true; $("seek-out").textContent = `${fmt(Number(e.target.value), 1)} s`; });
  $("seek").addEventListener("change", (e) => seekTo(Number(e.target.value)));
  $("speed").addEventListener("change", changeSpeed);
  $("loop").addEventListener("change", changeLoop);
  $("show-run").addEventListener("click", showRun);
  window.addEventListener("resize", () => drawAll());
  installDrawing();
  showDrawControls();
  // the workspace first, then the 3D view: viser's client (a large script and a WebGL
  // context) loading beside the first workspace request held up its paint.  The 3D panel
  // in the page's language: once the view opens, GET /viewer/?lang= asks the scene to
  // rebuild its GUI from the same catalogue (app/i18n.py, keys scene3d.*), as the ankle page
  // does; the frame's own address stays bare (viser's client opens its websocket at the
  // page's address).
  const viewer = () => openViewer($("viewer"), "/viewer/", t("console.viewer.orthosis"))
    .then((open) => open && fetch(`/viewer/?lang=${lang}`)).catch(() => {});
  await refresh().finally(viewer);
  await initPatients({ S, api, loadLeg, refresh, status, loadTrajectory, setMode, patientLimits, applyPatientLimits });
  live.on(onLive);
}
// the patient's own limits as typed (what their profile keeps), and back into the form
// (none stored: the page's comfort defaults, never the previous patient's)
function patientLimits() {
  const out = {};
  for (const [f] of LIMIT_FIELDS) { const v = parseNumber($(`lim-${f}`).value); if (Number.isFinite(v)) out[f] = v; }
  const pct = parseNumber($("comfort-pct").value);
  if (Number.isFinite(pct)) out.comfort_pct = pct;
  return out;
}
function applyPatientLimits(limits) {
  const L = limits || { margin_deg: COMFORT_MARGIN_DEG, comfort_pct: COMFORT_PCT };
  for (const [f] of LIMIT_FIELDS) $(`lim-${f}`).value = L[f] ?? (f === "margin_deg" ? 0 : "");
  $("comfort-pct").value = L.comfort_pct ?? 100;
  invalidate(); readLimits();
}
export function loadLeg(leg) {
  $("device").value = leg.device || "orthosis-2014";
  showDevice();
  for (const f of LEG_FIELDS) $(f).value = leg[f] ?? "";
  $("side").value = leg.side || "right"; $("posture").value = leg.posture || "sitting";
  $("end_point").value = leg.end_point === "pedal" && pedalRange(S.device) ? "pedal" : "ankle";
  $("pedal_offset_mm").value = leg.pedal_offset_mm ?? "";
  showPedal();
}
installRunBar();
init().catch((e) => status(t("console.could_not_start", { why: e.message }), "bad")); showServerWarnings();
