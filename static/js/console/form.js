// Rehab Console, the console (index.html): the leg form: the device, the leg's lengths and
// ranges, the patient's limits and the comfort headroom, read and checked as typed (the
// errors at their fields).
"use strict";
import { api } from "/static/js/lib/api.js";
import { parseNumber } from "/static/js/lib/dom.js";
import { fmt, has, t } from "/static/js/lib/i18n.js";
import { labelOf, plainError, unitOf } from "/static/js/lib/messages.js";
import { invalidate } from "/static/js/console/exercise.js";
import { BOUNDS, COMFORT_MARGIN_DEG, COMFORT_PCT, DEFAULT_DEVICE, DEMO } from "/static/js/console/start.js";
import { $, S } from "/static/js/console/state.js";

export const LEG_FIELDS = ["thigh_mm", "shank_mm", "hip_min_deg", "hip_max_deg", "knee_min_deg",
  "knee_max_deg", "ankle_min_deg", "ankle_max_deg", "body_mass_kg"];
// the form's fields whose errors show under them (the leg's numbers and the pedal offset)
const FORM_FIELDS = [...LEG_FIELDS, "pedal_offset_mm"];
// the device's ankle height range (ankle axis to pedal, mm), or null: the pedal offset's range
const pedalRange = (dev) => dev && dev.ankle_height_mm ? [dev.ankle_height_mm.min, dev.ankle_height_mm.max] : null;
export const pedalDefault = (dev) => { const r = pedalRange(dev); return r ? (r[0] + r[1]) / 2 : 0; };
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
function deviceRanges(dev) {
  const j = dev.joints;
  return {
    thigh_mm: [dev.thigh_mm.min, dev.thigh_mm.max], shank_mm: [dev.shank_mm.min, dev.shank_mm.max],
    hip_min_deg: [j.hip.min_deg, j.hip.max_deg], hip_max_deg: [j.hip.min_deg, j.hip.max_deg],
    knee_min_deg: [j.knee.min_deg, j.knee.max_deg], knee_max_deg: [j.knee.min_deg, j.knee.max_deg],
    ankle_min_deg: [j.ankle.min_deg, j.ankle.max_deg], ankle_max_deg: [j.ankle.min_deg, j.ankle.max_deg],
    body_mass_kg: BOUNDS.body_mass_kg,
  };
}
// the sentence for a value outside lo..hi (the same words as the server's refusals)
function rangeSentence(field, lo, hi, v) {
  const u = unitOf(field);
  return t("msg.between", { label: labelOf(field), lo, hi, unit: u ? " " + u : "", got: t("msg.got_number", { value: v, unit: "" }) });
}
export function showDevice() {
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
    el.dataset.max = d ? d.value : BOUNDS.margin_deg[1];
    $(`range-lim-${f}`).textContent = d ? t("console.limit.range", { hi: fmt(d.value, 0), unit }) : `${BOUNDS.margin_deg[0]}–${BOUNDS.margin_deg[1]} ${unit}`;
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
  const label = t("console.comfort.label"), [lo, hi] = BOUNDS.comfort_pct;
  const err = !Number.isFinite(v) ? t("msg.not_number", { label, got: t("msg.got_typed", { value: raw }) })
    : v < lo || v > hi ? t("msg.between", { label, lo, hi, unit: " %", got: t("msg.got_number", { value: v, unit: "" }) }) : "";
  $("err-comfort-pct").textContent = err;
  $("comfort-pct").setAttribute("aria-invalid", err ? "true" : "false");
  return err ? NaN : v;
}
// the margin inside the ROM the plans and the checks keep (deg; 0 when blank or invalid)
export function comfortMargin() {
  const v = parseNumber($("lim-margin_deg").value);
  return Number.isFinite(v) && v >= BOUNDS.margin_deg[0] && v <= BOUNDS.margin_deg[1] ? v : 0;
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
export function limitsOk() {
  const r = readLimits();
  return Object.keys(r.errors).length ? null : r;
}
// a refusal naming limits.<field>: show it at the field
export function placeLimitErrors(e) {
  const d = e && e.data && e.data.detail;
  let placed = false;
  if (Array.isArray(d)) for (const x of d) {
    const m = String(x.field || "").match(/^limits\.(\w+)$/);
    if (m && $(`err-lim-${m[1]}`)) { $(`err-lim-${m[1]}`).textContent = plainError(x); $("limits-box").open = true; placed = true; }
  }
  return placed;
}
export function readLeg() {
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
export function showPedal() { $("pedal-field").hidden = $("end_point").value !== "pedal"; }
export function showErrors(errors) {
  for (const f of FORM_FIELDS) {
    const msg = errors[f] || "";
    $("err-" + f).textContent = msg;
    $(f).closest(".field").classList.toggle("invalid", !!msg);
    $(f).setAttribute("aria-invalid", msg ? "true" : "false");
  }
}
export function serverErrors(e) {
  const errs = {};
  const d = e.data && e.data.detail;
  if (Array.isArray(d)) for (const x of d) {
    const f = (x.field || "").replace(/^leg\./, "");
    if (FORM_FIELDS.includes(f)) errs[f] = plainError(x);
  }
  return errs;
}
// the patient's own limits as typed (what their profile keeps), and back into the form
// (none stored: the page's comfort defaults, never the previous patient's)
export function patientLimits() {
  const out = {};
  for (const [f] of LIMIT_FIELDS) { const v = parseNumber($(`lim-${f}`).value); if (Number.isFinite(v)) out[f] = v; }
  const pct = parseNumber($("comfort-pct").value);
  if (Number.isFinite(pct)) out.comfort_pct = pct;
  return out;
}
export function applyPatientLimits(limits) {
  const L = limits || { margin_deg: COMFORT_MARGIN_DEG, comfort_pct: COMFORT_PCT };
  for (const [f] of LIMIT_FIELDS) $(`lim-${f}`).value = L[f] ?? (f === "margin_deg" ? 0 : "");
  $("comfort-pct").value = L.comfort_pct ?? 100;
  invalidate(); readLimits();
}
export function loadLeg(leg) {
  $("device").value = leg.device || DEFAULT_DEVICE;
  showDevice();
  for (const f of LEG_FIELDS) $(f).value = leg[f] ?? "";
  $("side").value = leg.side || "right"; $("posture").value = leg.posture || "sitting";
  $("end_point").value = leg.end_point === "pedal" && pedalRange(S.device) ? "pedal" : "ankle";
  $("pedal_offset_mm").value = leg.pedal_offset_mm ?? "";
  showPedal();
}
// the limit fields and the comfort headroom, with the page's defaults
export function installLimits() {
  buildLimitFields();
  for (const [f] of LIMIT_FIELDS) $(`lim-${f}`).addEventListener("input", () => { invalidate(); readLimits(); });
  $("lim-margin_deg").value = COMFORT_MARGIN_DEG; $("comfort-pct").value = COMFORT_PCT;
  $("comfort-pct").addEventListener("input", () => { invalidate(); readLimits(); });
}
// the devices (GET /api/devices) into the form's list, the demonstration leg into the form
export async function loadDevices() {
  const devs = await api("/api/devices");
  // the option says the id (short enough to show whole); the full name is the note below
  for (const d of devs) { S.devices[d.id] = d; const o = new Option(d.id, d.id); o.title = d.name; $("device").add(o); }
  loadLeg(DEMO);
  readLimits(); // the comfort note
}
