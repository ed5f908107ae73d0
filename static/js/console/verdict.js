// Rehab Console, the console's a verdict in words: each check's name, the line a failed
// check says (the same in the banner, the checklist and under the plots), how much of a
// limit a passing one uses.
"use strict";
import { fmt, lang, t } from "/static/js/lib/i18n.js";
import { violationText } from "/static/js/lib/messages.js";
import { ankleRange } from "/static/js/console/exercise.js";
import { S } from "/static/js/console/state.js";
const tr = t; // where `t` names a time or a text element

// the checks in plain words; the validator's name (and the seed behind it) is the tooltip
const CHECKS = ["workspace", "joint_speed", "joint_acceleration", "actuator_stroke", "actuator_speed", "joint_torque",
  "singularity", "continuity", "ankle_range", "ankle_speed", "ankle_acceleration"];
export const CHECK_LABELS = Object.fromEntries(CHECKS.map((c) => [c, t(`check.${c}`)]));
export const CHECK_TECH = Object.fromEntries(CHECKS.map((c) => [c, t(`check.${c}.tech`)]));
// One line per failed check, the same in the banner and in the checklist: the joint, the
// worst value, the limit, when, and by how much.  It is made from the violation at the
// check's worst (the largest share of its limit), not from the first one in time.
export const QUANTITY = Object.fromEntries(["joint_speed", "joint_acceleration", "joint_torque", "actuator_speed"]
  .map((c) => [c, t(`quantity.${c}`)]));
QUANTITY.ankle_speed = QUANTITY.joint_speed; QUANTITY.ankle_acceleration = QUANTITY.joint_acceleration;
const JOINTS = ["hip", "knee", "ankle"];
const jointWord = (j) => JOINTS.includes(j) ? t(`joint.${j}`) : (j || "");
const cap = (x) => x && lang === "en" ? x[0].toUpperCase() + x.slice(1) : x;
export function worstViolation(c, v) {
  const mine = (v.violations || []).filter((x) => x.check === c.name);
  const share = (x) => (x.value === null || !isFinite(x.value)) ? -Infinity : x.limit > 0 ? x.value / x.limit : x.value;
  let best = null;
  for (const x of mine) if (!best || share(x) > share(best)) best = x;
  return best;
}
export function failLine(c, v) {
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
export function headroomUsed(c) {
  const key = DEVICE_KEY[c.name], j = c.joint;
  const d = key && j && S.device && S.device.joints[j] && S.device.joints[j][key];
  if (!d || !(d.value > 0) || c.worst === null || !isFinite(c.worst)) return "";
  return t("console.headroom", { pct: fmt(100 * c.worst / d.value, 0), joint: jointWord(j), quantity: QUANTITY[c.name],
    worst: fmt(c.worst, 1), limit: fmt(d.value, 0), unit: c.unit.replace("^2", "²") });
}
// a passing or failing check in words, from its numbers (for a language the validator does not speak)
export function checkDetail(c) {
  if (!c.applicable) return t("console.check.detail.na");
  if (c.worst === null || c.worst === undefined || !isFinite(c.worst)) return c.ok ? t("console.check.detail.ok") : t("console.check.detail.bad");
  const unit = String(c.unit || "").replace("^2", "²");
  return t("console.check.detail.worst", { joint: jointWord(c.joint), worst: fmt(c.worst, 1), limit: fmt(c.limit, 1), unit });
}
