// Rehab Console: the server's refusals (422) as sentences a therapist can act on.
// A refusal names its field ("leg.shank_mm", "trajectory.period_s", "limits.knee_max_speed_dps",
// "code") and what is allowed; this turns it into "Shank length must be between 300 and
// 450 mm (you entered 600)".  The raw validator wording ("String should match pattern ...",
// "Input should be ...") is never shown.
"use strict";
import { fmt, has, t } from "/static/js/lib/i18n.js";

// how a value may be written, for fields with a fixed alphabet
const PATTERN_WORDS = { code: "msg.pattern.code", id: "msg.pattern.id" };

const UNIT_OF = [["_mm_s", "mm/s"], ["_dps2", "deg/s²"], ["_dps", "deg/s"], ["_deg", "deg"], ["_mm", "mm"],
  ["_nm", "N·m"], ["_kg", "kg"], ["_hz", "Hz"], ["_s", "s"]];
export function unitOf(field) {
  for (const [suffix, unit] of UNIT_OF) if (field.endsWith(suffix)) return unit;
  return "";
}
// the label of a field the pages send (the last part of its path): the catalogue's
// "field.<name>" (static/i18n/*.json)
const last = (field) => String(field || "").split(".").pop().replace(/\[\d+\]$/, "");
export function labelOf(field) {
  const f = last(field);
  if (f && has(`field.${f}`)) return t(`field.${f}`);
  if (!f) return t("msg.a_value");
  const bare = f.replace(/_(mm|deg|s|dps2?|nm|kg|hz|n)$/, "").replace(/_/g, " ");
  return /^[a-z]\d/.test(bare) ? bare : bare.replace(/^./, (c) => c.toUpperCase()); // a1, beta1 keep their case
}
const num = (x) => String(Number(x));

// one error item ({field, value, allowed, reason, params, msg}) -> one sentence, from the
// catalogue's err.<reason> and the item's params (app/api_errors.py lists the reasons).
// The server's English msg is shown only for a reason this page does not know.
export function plainError(item) {
  if (!item || typeof item !== "object") return String(item || t("common.refused"));
  const field = item.field || "";
  const f = last(field), label = labelOf(field);
  const p = item.params || {};
  const unitText = p.unit !== undefined && p.unit !== "" ? p.unit : unitOf(f);
  const unit = unitText ? " " + unitText : "";
  const got = item.value !== undefined && item.value !== null && typeof item.value !== "object"
    ? (typeof item.value === "number" ? t("msg.got_number", { value: item.value, unit })
      : t("msg.got_text", { value: item.value })) : "";
  const reason = item.reason || "";
  const words = { label, got, unit };
  if (reason === "out_of_range") {
    const lo = p.min, hi = p.max;
    const has = (x) => x !== undefined && x !== null;
    const variant = has(lo) && has(hi) ? (p.min_exclusive ? "gt_le" : "between")
      : has(lo) ? (p.min_exclusive ? "gt" : "ge") : has(hi) ? (p.max_exclusive ? "lt" : "le") : "";
    if (!variant) return t("err.invalid", words);
    return t(variant === "between" ? "err.out_of_range" : `err.out_of_range.${variant}`,
      { ...words, lo: has(lo) ? num(lo) : "", hi: has(hi) ? num(hi) : "" });
  }
  if (reason === "device_limit") return t("err.device_limit", { ...words, hi: num(p.max), device: p.device });
  if (reason === "must_be_below" || reason === "must_be_above")
    return t(`err.${reason}`, { ...words, other: labelOf(p.other), value: num(p.limit) });
  if (reason === "pattern") return t("err.pattern", { ...words, rule: t(PATTERN_WORDS[f] || "msg.pattern.other"),
    length: p.max_length ? t("msg.pattern.length", { n: p.max_length }) : "" });
  if (reason === "not_one_of") return t("err.not_one_of", { ...words, choices: (p.choices || []).join(t("common.comma")) });
  if (reason === "too_long" || reason === "too_short" || reason === "too_many_items" || reason === "too_few_items")
    return t(`err.${reason}`, { ...words, n: p.max_length ?? p.min_length });
  if (reason === "in_use") return t("err.in_use", { ...words, what: has(`err.what.${p.what}`) ? t(`err.what.${p.what}`) : label,
    id: p.id ?? "", patients: p.patients ?? "", codes: (p.codes || []).join(t("common.comma")) });
  if (reason === "not_found") return t("err.not_found", { ...words, what: has(`err.what.${p.what}`) ? t(`err.what.${p.what}`) : label, id: p.id ?? "" });
  // a run that does not start: why, in the page's words
  const word = (prefix, x) => (x && has(`${prefix}.${x}`) ? t(`${prefix}.${x}`) : (x ?? ""));
  if (reason === "away_from_start")
    return t("err.away_from_start", { ...words, at: (p.measured_deg || []).map((x) => fmt(x, 1)).join(t("common.comma")) });
  if (reason === "playback_active")
    return t("err.playback_active", { ...words, playback: word("runbar.source", p.playback), state: word("runbar.state", p.state) });
  if (reason === "device_refused")
    return t(p.joint ? "err.device_refused.joint" : "err.device_refused", { ...words, joint: word("joint", p.joint),
      value: fmt(p.value, 1), limit: fmt(p.limit, 1), unit: p.unit || "" });
  if (reason === "locked") return t("err.locked", { ...words, wait: fmt(p.retry_after_s, 0) });
  if (reason === "too_large") return t("err.too_large", { ...words, n: p.max_bytes });
  if (reason === "failed_checks" || reason === "speed_refused")
    return t(`err.${reason}`, { ...words, speed: num(p.speed), checks: checkList(p.failed) });
  if (reason === "state") return t("err.state", { ...words, state: has(`runbar.state.${p.state}`) ? t(`runbar.state.${p.state}`) : (p.state || "") });
  if (reason && has(`err.${reason}`)) return t(`err.${reason}`, { ...words, ...p });
  return t("msg.server_words", { label, text: String(item.msg || t("common.refused")).replace(/\.$/, "") });
}
// the failed checks' plain names ("Joint speed, Range of motion")
function checkList(names) {
  // the leg's checks, else the ankle trainer's (its lift checks have no leg namesake)
  return (names || []).map((n) => (has(`check.${n}`) ? t(`check.${n}`) : has(`ankle.check.${n}`) ? t(`ankle.check.${n}`) : n))
    .join(t("common.comma"));
}

// every sentence of an error answer: its `errors` items (the error family), else its
// `detail` (an older server)
export function plainErrors(data) {
  if (data && Array.isArray(data.errors) && data.errors.length) return data.errors.map(plainError);
  const d = data && data.detail;
  if (Array.isArray(d)) return d.map(plainError);
  if (d && typeof d === "object") return [d.message || plainError(d)];
  return [String(d || t("common.refused"))];
}

// a violation ({check, code, params, message, ...}) as one sentence in the page's language,
// from the catalogue's violation.<code>; the English message only for a code not known here
export function violationText(v) {
  if (!v) return "";
  const p = v.params || {};
  const key = `violation.${v.code}`;
  if (!v.code || !has(key)) return v.message || "";
  const joint = p.joint && has(`joint.${p.joint}`) ? t(`joint.${p.joint}`) : (p.joint || "");
  const vals = {};
  for (const [k, x] of Object.entries(p)) vals[k] = typeof x === "number" ? fmt(x, /_s$/.test(k) && !/_mm_s$/.test(k) ? 2 : 1) : x;
  return t(key, { ...vals, joint, check: p.check && has(`check.${p.check}`) ? t(`check.${p.check}`) : (p.check || "") });
}

// a note ({code, params, message}: a workspace's note_items, a saved device's
// warning_items) in the page's language (note.<code>); numbers with no decimals unless
// `digits` says otherwise ({missed_mm: 2})
export function noteText(n, digits = {}) {
  if (!n) return "";
  const key = `note.${n.code}`;
  if (!n.code || !has(key)) return n.message || "";
  const p = n.params || {};
  const vals = {};
  for (const [k, x] of Object.entries(p)) vals[k] = typeof x === "number" ? fmt(x, digits[k] || 0) : x;
  return t(key, { ...vals, posture: has(`posture.${p.posture}`) ? t(`posture.${p.posture}`) : p.posture,
    limit: has(`note.limit.${p.limit}`) ? t(`note.limit.${p.limit}`) : p.limit });
}
