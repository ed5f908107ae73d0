// Rehab Console: the Run view.  A run on the device (the simulated orthosis by default),
// owned by the server: Start posts /api/runs (the validated trajectory of this page, or a
// built-in demonstration); every page follows it over /api/live (its state, its events
// and its planned/measured samples); a reload reads the run's stored trace first.
// Stop is the run bar's (on every page, Esc too) and the one here.
"use strict";
import { api, apiOnce } from "/static/js/lib/api.js";
import { installRunBar, live } from "/static/js/lib/runbar.js";
import { fmt, has, lang, t } from "/static/js/lib/i18n.js";
import { labelOf, plainError } from "/static/js/lib/messages.js";
import { S } from "/static/js/console/state.js";

const $ = (id) => document.getElementById(id);
const SVGNS = "http://www.w3.org/2000/svg";
const MAX_POINTS = 30000;
const R = { runId: null, t: [], hipP: [], hipM: [], kneeP: [], kneeM: [], ankP: [], ankM: [], pP: [], pM: [], state: null, queued: false };
window.__run = R;

function reset(runId) {
  Object.assign(R, { runId, t: [], hipP: [], hipM: [], kneeP: [], kneeM: [], ankP: [], ankM: [], pP: [], pM: [] });
}
function push(m) {
  for (let i = 0; i < m.n; i++) {
    R.t.push(m.t_s[i]); R.hipP.push(m.hip_planned_deg[i]); R.hipM.push(m.hip_measured_deg[i]);
    R.kneeP.push(m.knee_planned_deg[i]); R.kneeM.push(m.knee_measured_deg[i]);
    R.ankP.push(m.ankle_planned_deg ? m.ankle_planned_deg[i] : 0); R.ankM.push(m.ankle_measured_deg ? m.ankle_measured_deg[i] : 0);
    R.pP.push(m.planned_mm[i]); R.pM.push(m.measured_mm[i]);
  }
  if (R.t.length > MAX_POINTS) for (const k of ["t", "hipP", "hipM", "kneeP", "kneeM", "ankP", "ankM", "pP", "pM"]) R[k].splice(0, R.t.length - MAX_POINTS);
}

function svg(tag, attrs, parent) {
  const e = document.createElementNS(SVGNS, tag);
  for (const [k, v] of Object.entries(attrs || {})) e.setAttribute(k, v);
  if (parent) parent.appendChild(e);
  return e;
}
function path(xs, ys, sx, sy) {
  const n = xs.length, step = Math.max(1, Math.floor(n / 1500));
  let d = "";
  for (let i = 0; i < n; i += step) d += (d ? "L" : "M") + sx(xs[i]).toFixed(1) + " " + sy(ys[i]).toFixed(1);
  return d;
}
function extent(arrs) {
  let lo = Infinity, hi = -Infinity;
  for (const a of arrs) for (const v of a) { if (v < lo) lo = v; if (v > hi) hi = v; }
  if (!isFinite(lo)) return [0, 1];
  if (hi - lo < 1e-6) { lo -= 0.5; hi += 0.5; }
  const pad = (hi - lo) * 0.08;
  return [lo - pad, hi + pad];
}
function chart(box, title, series, unit) {
  box.replaceChildren();
  const W = 420, H = 150, L = 46, B = 18, T = 16;
  const s = svg("svg", { viewBox: `0 0 ${W} ${H}`, class: "run-chart", role: "img", "aria-label": title }, box);
  svg("text", { x: L, y: 11, class: "run-title" }, s).textContent = title;
  const x = R.t, [x0, x1] = [x.length ? x[0] : 0, x.length ? Math.max(x[x.length - 1], x[0] + 1) : 1];
  const [y0, y1] = extent(series.map((q) => q.y));
  const sx = (v) => L + (v - x0) / (x1 - x0) * (W - L - 6), sy = (v) => H - B - (v - y0) / (y1 - y0) * (H - B - T);
  svg("rect", { x: L, y: T, width: W - L - 6, height: H - B - T, class: "run-frame" }, s);
  for (const v of [y0, (y0 + y1) / 2, y1]) svg("text", { x: L - 4, y: sy(v) + 3, class: "run-tick", "text-anchor": "end" }, s).textContent = v.toFixed(Math.abs(y1 - y0) < 2 ? 2 : 1);
  svg("text", { x: W - 6, y: H - 4, class: "run-tick", "text-anchor": "end" }, s).textContent = `${fmt(x1, 1)} s`;
  svg("text", { x: 2, y: T + 8, class: "run-tick" }, s).textContent = unit;
  for (const q of series) if (x.length > 1) svg("path", { d: path(x, q.y, sx, sy), class: "run-line " + q.cls }, s);
  const leg = svg("g", {}, s);
  series.forEach((q, i) => { svg("text", { x: W - 65 * series.length + i * 65, y: 11, class: "run-key " + q.cls }, leg).textContent = q.name; });
}
function endpointChart(box) {
  box.replaceChildren();
  const W = 300, H = 300;
  const s = svg("svg", { viewBox: `0 0 ${W} ${H}`, class: "run-chart run-xy", role: "img", "aria-label": t("run.chart.xy_aria") }, box);
  svg("text", { x: 6, y: 12, class: "run-title" }, s).textContent = t("run.chart.xy");
  const xs = R.pP.map((p) => p[0]).concat(R.pM.map((p) => p[0])), ys = R.pP.map((p) => p[1]).concat(R.pM.map((p) => p[1]));
  if (xs.length < 2) return;
  const [a0, a1] = extent([xs]), [b0, b1] = extent([ys]);
  const span = Math.max(a1 - a0, b1 - b0), cx = (a0 + a1) / 2, cy = (b0 + b1) / 2, k = (W - 30) / span;
  const sx = (v) => W / 2 + (v - cx) * k, sy = (v) => H / 2 + 8 - (v - cy) * k;
  svg("path", { d: path(R.pP.map((p) => p[0]), R.pP.map((p) => p[1]), sx, sy), class: "run-line planned" }, s);
  svg("path", { d: path(R.pM.map((p) => p[0]), R.pM.map((p) => p[1]), sx, sy), class: "run-line measured" }, s);
  const last = R.pM[R.pM.length - 1];
  svg("circle", { cx: sx(last[0]), cy: sy(last[1]), r: 4, class: "run-dot" }, s);
}
// the run moves the ankle (an ankle profile); held at 0 its chart and row stay hidden
function ankleMoves() {
  const [a0, a1] = R.ankP.reduce(([lo, hi], v) => [Math.min(lo, v), Math.max(hi, v)], [Infinity, -Infinity]);
  return a1 - a0 > 0.05;
}
function draw() {
  R.queued = false;
  const sub = (a, b) => a.map((v, i) => v - b[i]);
  const planned = t("run.chart.planned"), measured = t("run.chart.measured");
  chart($("run-hip"), t("run.chart.hip"), [{ y: R.hipP, cls: "planned", name: planned }, { y: R.hipM, cls: "measured", name: measured }], "deg");
  chart($("run-knee"), t("run.chart.knee"), [{ y: R.kneeP, cls: "planned", name: planned }, { y: R.kneeM, cls: "measured", name: measured }], "deg");
  // the ankle's chart when the run moves it (an ankle profile); held at 0 it stays hidden
  const ankle = ankleMoves();
  $("run-ankle").hidden = !ankle;
  if (ankle) chart($("run-ankle"), t("run.chart.ankle"), [{ y: R.ankP, cls: "planned", name: planned }, { y: R.ankM, cls: "measured", name: measured }], "deg");
  const errs = [{ y: sub(R.hipP, R.hipM), cls: "hip", name: t("joint.hip") }, { y: sub(R.kneeP, R.kneeM), cls: "knee", name: t("joint.knee") }];
  if (ankle) errs.push({ y: sub(R.ankP, R.ankM), cls: "ankle", name: t("joint.ankle") });
  chart($("run-err"), t("run.chart.error"), errs, "deg");
  endpointChart($("run-xy"));
  $("run-plots").dataset.points = String(R.t.length);
}
function queue() { if (!R.queued) { R.queued = true; setTimeout(() => requestAnimationFrame(draw), 100); } }

const WORDS = Object.fromEntries(["idle", "ready", "running", "paused", "stopping", "completed", "stopped", "faulted",
  "interrupted"].map((k) => [k, t(`run.state.${k}`)]));
const f2 = (x) => fmt(x, 2);
const f3 = (x) => fmt(x, 3);
// a device link in words (the server names it in English)
function linkName(kind, label) {
  if (kind === "sim") return t("run.link.sim_short");
  if (kind === "ros2") return t("run.link.ros2");
  return label || kind;
}
function linkLabel(l) {
  if (lang === "en") return l.label;
  if (l.kind === "sim") return t("run.link.sim");
  const m = String(l.label || "").match(/\(domain (\d+), ([^)]*)\)/);
  return m ? t("run.link.ros2_detail", { domain: m[1], controller: m[2] }) : linkName(l.kind, l.label);
}
// a demonstration in words (the server titles it in English)
function demoTitle(d) {
  if (lang === "en" || !d.trajectory) return d.title;
  if (!d.subject) return t("run.demo_cycling", { r: fmt(d.trajectory.radius_mm, 0), period: fmt(d.trajectory.period_s, 0), cycles: d.trajectory.cycles });
  return t("run.demo_title", { n: d.subject.number, r: fmt(d.trajectory.radius_mm, 0), period: fmt(d.trajectory.period_s, 0) });
}

function renderState(st) {
  if (!st) return;
  R.state = st;
  const link = st.link ? t("run.status.link", { name: linkName(st.link.kind), state: t(`run.link.state.${st.link.state}`) === `run.link.state.${st.link.state}` ? st.link.state : t(`run.link.state.${st.link.state}`) }) + healthText(st.link)
    : t("run.status.link", { name: t("run.link.sim_short"), state: t("run.link.state.idle") });
  const time = st.duration_s ? ` · ${fmt(st.t_s || 0, 1)} / ${fmt(st.duration_s, 1)} s` : "";
  $("run-status").textContent = (WORDS[st.state] || st.state) + time + link;
  $("run-status").dataset.state = st.state;
  const moving = ["ready", "running", "paused", "stopping"].includes(st.state);
  $("run-stop").disabled = !moving;
  $("run-start").disabled = moving || !validNow();
  $("run-demo-start").disabled = moving;
  $("run-link").disabled = moving;
  $("run-ros2").disabled = moving;
  const f = st.fault;
  $("run-fault").textContent = f && f.check !== "estop" ? t("run.fault", { reason: has(`run.fault.reason.${f.check}`) ? t(`run.fault.reason.${f.check}`) : f.reason }) + (f.joint ? ` (${t(`joint.${f.joint}`)}` : "") +
    (f.value !== null && f.value !== undefined ? t("run.fault.value", { value: f2(f.value), unit: f.unit, limit: f2(f.limit) }) : "") +
    (f.joint ? t("run.fault.at", { t: f2(f.t_s) }) : "") : "";
  renderSummary(st.summary, st);
}
function renderSummary(sm, st) {
  const box = $("run-summary");
  if (!sm) { box.hidden = true; return; }
  box.hidden = false;
  const rows = (ankleMoves() && sm.tracking.ankle ? ["hip", "knee", "ankle"] : ["hip", "knee"]).map((j) => {
    const e = sm.tracking[j];
    return `<tr><th>${t(`joint.${j}`)}</th><td>${f3(e.max_abs_deg)}</td><td>${f3(e.rms_deg)}</td><td>${f2(e.max_at_s)}</td><td>${f2(e.tolerance_deg)}</td><td>${e.within_tolerance === null || e.within_tolerance === undefined ? "–" : e.within_tolerance ? "✓" : "✗"}</td></tr>`;
  }).join("");
  const ep = sm.endpoint_error_mm;
  box.innerHTML = `<h3>${t("run.summary", { state: WORDS[st.state] || sm.ended })}${sm.repetitions ? t("run.summary.rounds", { done: sm.repetitions_done, n: sm.repetitions }) : ""}</h3>
    <table class="run-table"><thead><tr><th>${t("run.th.joint")}</th><th>${t("run.th.max")}</th><th>${t("run.th.rms")}</th><th>${t("run.th.at")}</th><th>${t("run.th.tol")}</th><th></th></tr></thead><tbody>${rows}</tbody></table>
    <p>${t("run.summary.endpoint", { x: f2(ep.x_max_abs), y: f2(ep.y_max_abs), xr: f2(ep.x_rms), yr: f2(ep.y_rms), n: sm.samples })}${st.session_id ? t("run.summary.session", { id: st.session_id }) + ` (<a href="/api/sessions/${st.session_id}/trace.csv">${t("run.summary.trace")}</a>)` : ""}</p>`;
}

function validNow() {
  return !!(S.validation && S.validation.valid && S.validatedTrajectory && S.device);
}
// -- the ROS 2 link's settings: the device file's (GET /api/devices/{id}/links), changed
// here for a run; only what differs is sent (POST /api/runs link overrides), checked first
// as the server does (robot/links/ros2/settings.py), remembered per device (localStorage)
const RL = { dev: null, entry: null };
const TIMES = ["feedback_timeout_s", "watchdog_timeout_s", "command_lead_s", "stream_horizon_s"];
const JOINTS = ["hip", "knee", "ankle"];
const DDS_KEYS = ["peers", "interface", "allow_multicast", "config"];
const RL_KEYS = ["domain_id", "controller", ...JOINTS.map((j) => `joint-${j}`), ...DDS_KEYS, ...TIMES];
const ROS_NAME = /^[A-Za-z][A-Za-z0-9_]*(\/[A-Za-z][A-Za-z0-9_]*)*$/;
const ADDR = /^[A-Za-z0-9_.:\-[\]]{1,255}$/;
const storeKey = (dev) => `rehab-console.run-link.${dev}`;
const rlLabel = (k) => t(`run.link.field.${k.replace("-", "_")}`);
const rlEl = (k) => $(`rl-${k}`);
function rangeOf(allowed) {
  const m = String(allowed || "").match(/(-?[\d.]+)\s*\.\.\s*(-?[\d.]+)/);
  return m ? [Number(m[1]), Number(m[2])] : [NaN, NaN];
}
// the device file's value of a field, as the form shows it
function deviceValue(k) {
  const st = RL.entry.settings, dds = st.dds || {};
  if (k.startsWith("joint-")) return st.joint_names[k.slice(6)];
  if (k === "peers") return (dds.peers || []).join(", ");
  if (k === "interface") return dds.interface || "";
  if (k === "config") return dds.config || "";
  if (k === "allow_multicast") return dds.allow_multicast === undefined ? "" : String(dds.allow_multicast);
  return String(st[k]);
}
// what a time may be: its range, never past the device file's value when tighten-only
// and, checked together (as the server does), a watchdog timeout that the heartbeat and the
// stream fit in, a horizon that covers it and half a second to decelerate
function timeRange(k) {
  let [lo, hi] = rangeOf(RL.entry.allowed && RL.entry.allowed[k]);
  const st = RL.entry.settings, tight = (RL.entry.tighten_only || TIMES).includes(k);
  if (k === "watchdog_timeout_s") lo = Math.max(lo, 3 * st.heartbeat_period_s, 2 * st.stream_period_s);
  if (k === "stream_horizon_s") {
    const w = Number(rlEl("watchdog_timeout_s").value.trim());
    lo = Math.max(lo, st.stream_period_s + (Number.isFinite(w) && w > 0 ? w : st.watchdog_timeout_s) + 0.5);
  }
  return [+lo.toFixed(6), tight ? Math.min(hi, st[k]) : hi];
}
function showRanges() {
  const [dlo, dhi] = rangeOf(RL.entry.allowed && RL.entry.allowed.domain_id);
  $("rl-range-domain_id").textContent = t("run.link.range.between", { lo: dlo, hi: dhi, unit: "" });
  for (const k of ["controller", ...JOINTS.map((j) => `joint-${j}`)]) $(`rl-range-${k}`).textContent = t("run.link.range.name");
  $("rl-range-peers").textContent = t("run.link.range.peers");
  $("rl-range-interface").textContent = t("run.link.range.interface");
  $("rl-range-allow_multicast").textContent = "";
  $("rl-range-config").textContent = t("run.link.range.config");
  for (const k of TIMES) {
    const [lo, hi] = timeRange(k);
    $(`rl-range-${k}`).textContent = t("run.link.range.time", { lo, hi, device: RL.entry.settings[k] });
  }
}
function fillDevice() { for (const k of RL_KEYS) rlEl(k).value = deviceValue(k); }
function rlShow(errors) {
  for (const k of RL_KEYS) {
    const msg = errors[k] || "";
    $(`rl-err-${k}`).textContent = msg;
    rlEl(k).closest(".field").classList.toggle("invalid", !!msg);
    rlEl(k).setAttribute("aria-invalid", msg ? "true" : "false");
  }
}
const typed = (raw) => t("msg.got_typed", { value: raw });
// the form's settings: {spec: the link spec to send, errors: {field: sentence}}
function rlRead() {
  const errors = {}, spec = { kind: "ros2" }, raw = {};
  for (const k of RL_KEYS) raw[k] = rlEl(k).value.trim();
  const changed = (k) => raw[k] !== deviceValue(k);
  // domain id: an integer
  const d = Number(raw.domain_id), [dlo, dhi] = rangeOf(RL.entry.allowed && RL.entry.allowed.domain_id);
  if (!/^\d+$/.test(raw.domain_id) || d < dlo || d > dhi)
    errors.domain_id = t("msg.between", { label: rlLabel("domain_id"), lo: dlo, hi: dhi, unit: "", got: typed(raw.domain_id) });
  else if (d !== Number(deviceValue("domain_id"))) spec.domain_id = d;
  // names
  for (const k of ["controller", ...JOINTS.map((j) => `joint-${j}`)])
    if (!ROS_NAME.test(raw[k]) || raw[k].length > 200) errors[k] = t("run.link.err.name", { label: rlLabel(k), got: typed(raw[k]) });
  if (!errors.controller && changed("controller")) spec.controller = raw.controller;
  const names = JOINTS.map((j) => raw[`joint-${j}`]);
  if (JOINTS.every((j) => !errors[`joint-${j}`])) {
    if (new Set(names).size !== 3) errors["joint-knee"] = t("run.link.err.distinct");
    else if (JOINTS.some((j) => changed(`joint-${j}`))) spec.joint_names = Object.fromEntries(JOINTS.map((j, i) => [j, names[i]]));
  }
  // DDS: a whole configuration, or peers / interface / multicast
  const peers = raw.peers ? raw.peers.split(/[\s,]+/).filter(Boolean) : [];
  const badPeer = peers.find((a) => !ADDR.test(a));
  if (badPeer !== undefined) errors.peers = t("run.link.err.address", { label: rlLabel("peers"), got: typed(badPeer) });
  else if (peers.length > 64) errors.peers = t("msg.at_most", { label: rlLabel("peers"), value: 64, unit: "", got: "" });
  if (raw.interface && !ADDR.test(raw.interface)) errors.interface = t("run.link.err.address", { label: rlLabel("interface"), got: typed(raw.interface) });
  if (raw.config.length > 65536) errors.config = t("run.link.err.config_size");
  else if (raw.config && (peers.length || raw.interface || raw.allow_multicast)) errors.config = t("run.link.err.config_alone");
  if (!DDS_KEYS.some((k) => errors[k]) && DDS_KEYS.some(changed)) {
    const dds = {};
    if (raw.config) dds.config = raw.config;
    else {
      if (raw.allow_multicast) dds.allow_multicast = raw.allow_multicast === "true";
      if (peers.length) dds.peers = peers;
      if (raw.interface) dds.interface = raw.interface;
    }
    spec.dds = dds;
  }
  // timeouts: within their range, never looser than the device file's
  const v = {};
  for (const k of TIMES) {
    const [lo, hi] = timeRange(k), x = Number(raw[k]), label = rlLabel(k);
    if (raw[k] === "" || !Number.isFinite(x)) errors[k] = t("msg.not_number", { label, got: typed(raw[k]) });
    else if (x > hi && hi === RL.entry.settings[k]) errors[k] = t("run.link.err.tighten", { label, hi, got: t("msg.got_number", { value: x, unit: " s" }) });
    else if (x < lo || x > hi) errors[k] = t("msg.between", { label, lo, hi, unit: " s", got: t("msg.got_number", { value: x, unit: " s" }) });
    else { v[k] = x; if (x !== Number(deviceValue(k))) spec[k] = x; }
  }
  // checked together (as the server does): the heartbeat and the stream fit in the watchdog
  // timeout, each message covers it and half a second to decelerate
  const st = RL.entry.settings;
  if (v.watchdog_timeout_s !== undefined) {
    const need = Math.max(3 * st.heartbeat_period_s, 2 * st.stream_period_s);
    if (v.watchdog_timeout_s < need - 1e-12)
      errors.watchdog_timeout_s = t("msg.at_least", { label: rlLabel("watchdog_timeout_s"), value: +need.toFixed(6), unit: " s", got: t("msg.got_number", { value: v.watchdog_timeout_s, unit: " s" }) });
    else if (v.stream_horizon_s !== undefined) {
      const h = +(st.stream_period_s + v.watchdog_timeout_s + 0.5).toFixed(6);
      if (v.stream_horizon_s < h - 1e-12)
        errors.stream_horizon_s = t("msg.at_least", { label: rlLabel("stream_horizon_s"), value: h, unit: " s", got: t("msg.got_number", { value: v.stream_horizon_s, unit: " s" }) });
    }
  }
  return { spec, errors };
}
// the field of the form a refusal names (link.domain_id, link.dds.peers[2], ...)
function rlKeyOf(field) {
  const f = String(field || "");
  if (!f.startsWith("link.")) return null;
  const g = f.slice(5);
  let m;
  if ((m = g.match(/^joint_names(?:\.(hip|knee|ankle))?/))) return `joint-${m[1] || "hip"}`;
  if ((m = g.match(/^dds(?:\.(\w+))?/))) return DDS_KEYS.includes(m[1]) ? m[1] : "peers";
  if (RL_KEYS.includes(g)) return g;
  if (g === "heartbeat_period_s" || g === "stream_period_s") return "watchdog_timeout_s";
  return null;
}
function rlPlace(e) {
  const d = e && e.data && e.data.detail, errors = {};
  if (Array.isArray(d)) for (const x of d) {
    const k = rlKeyOf(x.field);
    if (k && !errors[k]) errors[k] = plainError(x).replace(labelOf(x.field), rlLabel(k));
  }
  if (Object.keys(errors).length) rlShow(errors);
  return Object.keys(errors).length > 0;
}
function rlSave() {
  if (!RL.dev) return;
  const changed = {};
  if (RL.entry) for (const k of RL_KEYS) if (rlEl(k).value.trim() !== deviceValue(k)) changed[k] = rlEl(k).value;
  try { localStorage.setItem(storeKey(RL.dev), JSON.stringify({ kind: $("run-link").value, changed })); } catch { /* private mode */ }
}
function rlSaved(dev) {
  try { return JSON.parse(localStorage.getItem(storeKey(dev)) || "null"); } catch { return null; }
}
function rlVisible() { $("run-ros2").hidden = !(RL.entry && $("run-link").value === "ros2"); }

// the console form's device; null until the console has loaded it (guessing one here would
// show that device's links first and then flip the choice when the real one arrives)
const formDevice = () => (S.device && S.device.id) || null;
async function loadLinks() {
  // the links the form's device offers (the simulated orthosis, a ROS 2 robot when its file says so)
  const dev = formDevice();
  if (dev === null) return;
  try {
    const r = await api(`/api/devices/${encodeURIComponent(dev)}/links`);
    const fresh = dev !== RL.dev, keep = $("run-link").value;
    $("run-link").replaceChildren(...r.links.map((l) => Object.assign(document.createElement("option"), { value: l.kind, textContent: linkLabel(l) })));
    const had = RL.dev;
    RL.dev = dev; RL.entry = r.links.find((l) => l.kind === "ros2") || null;
    if (RL.entry && fresh) fillDevice();
    const saved = fresh ? rlSaved(dev) : null;
    // the same device (a refresh on focus, which may answer after the user chose): keep
    // the choice; another device: its remembered choice, else the simulated orthosis
    const want = saved ? saved.kind : (fresh && had !== null ? "sim" : keep);
    if ([...$("run-link").options].some((o) => o.value === want)) $("run-link").value = want;
    else if ([...$("run-link").options].some((o) => o.value === keep)) $("run-link").value = keep;
    if (saved && RL.entry) for (const [k, v] of Object.entries(saved.changed || {})) if (rlEl(k)) rlEl(k).value = v;
    if (RL.entry) showRanges();
    if (fresh && RL.entry) rlShow({});
    rlVisible();
    $("run-link").dataset.ready = dev;
  } catch { /* keep what is shown */ }
}

function healthText(link) {
  const h = link && link.health;
  if (!h) return "";
  const bits = [];
  if (h.feedback_hz !== undefined) bits.push(t("run.health.feedback", { hz: fmt(h.feedback_hz, 0) }));
  if (h.feedback_age_s !== null && h.feedback_age_s !== undefined) bits.push(t("run.health.age", { ms: fmt(h.feedback_age_s * 1e3, 0) }));
  if (h.latency_p99_s !== null && h.latency_p99_s !== undefined) bits.push(`p99 ${fmt(h.latency_p99_s * 1e3, 0)} ms`);
  if (h.domain_id !== undefined) bits.push(t("run.health.domain", { id: h.domain_id }));
  return bits.length ? ` · ${bits.join(t("common.comma"))}` : "";
}

async function start(body) {
  $("run-msg").textContent = "";
  const kind = $("run-link").value || "sim";
  if (kind === "ros2" && RL.entry) {
    const r = rlRead();
    rlShow(r.errors);
    if (Object.keys(r.errors).length) { $("run-msg").textContent = "✗ " + t("run.link.err.fix"); return; }
    body.link = r.spec;
  } else body.link = { kind };
  try {
    const st = await api("/api/runs", body);
    reset(st.id); renderState(st); draw();
  } catch (e) {
    const placed = kind === "ros2" && rlPlace(e);
    // no robot answered: say so plainly, with where the console looked (by the refusal's
    // reason, not its words)
    const items = (e.data && e.data.errors) || [];
    const notReady = e.status === 409 && items.some((it) => it.reason === "device_not_ready");
    const msg = kind === "ros2" && notReady && RL.entry
      ? t("run.link.not_ready", { domain: body.link.domain_id ?? RL.entry.settings.domain_id,
        controller: body.link.controller || RL.entry.settings.controller })
      : e.message;
    $("run-msg").textContent = "✗ " + (placed ? t("run.link.err.fix") + " " : "") + msg;
  }
}
function startValidated() {
  const body = { leg: S.leg, device: S.device.id, trajectory: S.validatedTrajectory };
  if (S.validatedLimits) body.limits = S.validatedLimits;
  if (S.patientId) body.patient_id = S.patientId;
  start(body);
}

async function loadTrace(st) {
  // a reload, or a page opened during a run: the stored trace first, then the live samples
  if (!st || !st.session_id) return;
  try {
    const tr = await api(`/api/sessions/${st.session_id}/trace`);
    if (R.runId !== st.id || R.t.length) return;
    push({ n: tr.samples, t_s: tr.t_s, hip_planned_deg: tr.hip_planned_deg, hip_measured_deg: tr.hip_measured_deg,
      knee_planned_deg: tr.knee_planned_deg, knee_measured_deg: tr.knee_measured_deg,
      ankle_planned_deg: tr.ankle_planned_deg, ankle_measured_deg: tr.ankle_measured_deg,
      planned_mm: tr.planned_x_mm.map((x, i) => [x, tr.planned_y_mm[i]]),
      measured_mm: tr.measured_x_mm.map((x, i) => [x, tr.measured_y_mm[i]]) });
    queue();
  } catch { /* no store */ }
}

async function init() {
  installRunBar();
  try {
    const demos = await apiOnce("/api/demos");
    $("run-demo").replaceChildren(...demos.map((d) => Object.assign(document.createElement("option"), { value: d.id, textContent: demoTitle(d) })));
  } catch { /* none */ }
  loadLinks();
  $("run-link").addEventListener("focus", loadLinks);
  $("run-link").addEventListener("change", () => { rlVisible(); rlSave(); });
  $("run-ros2").addEventListener("input", rlSave);
  $("run-ros2").addEventListener("change", () => { rlSave(); if (RL.entry) { showRanges(); rlShow(rlRead().errors); } });
  $("rl-reset").addEventListener("click", () => { if (RL.entry) { fillDevice(); showRanges(); rlShow({}); rlSave(); } });
  $("run-start").addEventListener("click", startValidated);
  $("run-demo-start").addEventListener("click", () => start({ demo: $("run-demo").value }));
  $("run-stop").addEventListener("click", () => api("/api/runs/current/stop", {}).then(renderState).catch((e) => { $("run-msg").textContent = "✗ " + e.message; }));
  let lastSeen = null;
  live.on((msg, state) => {
    const st = state.run;
    if (msg.type === "samples" && msg.source === "run") {
      if (msg.run_id !== R.runId) reset(msg.run_id);
      push(msg); queue(); return;
    }
    if (!st) return;
    if (st.id !== null && st.id !== R.runId) { reset(st.id); loadTrace(st); }
    else if (st.id !== null && lastSeen === null && !R.t.length) loadTrace(st);
    lastSeen = st.id;
    renderState(st);
  });
  setInterval(() => { if (formDevice() !== null && formDevice() !== RL.dev) loadLinks(); }, 1000);
  setInterval(() => { if (R.state) $("run-start").disabled = ["ready", "running", "paused", "stopping"].includes(R.state.state) || !validNow(); }, 500);
  draw();
}
init();
