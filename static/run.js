// Rehab Console: the Run view.  A run on the device (the simulated orthosis by default),
// owned by the server: Start posts /api/runs (the validated trajectory of this page, or a
// built-in demonstration); every page follows it over /api/live (its state, its events
// and its planned/measured samples); a reload reads the run's stored trace first.
// Stop is the run bar's (on every page, Esc too) and the one here.
"use strict";
import { api, live, installRunBar } from "./common.js";
import { fmt, has, lang, t } from "/static/i18n.js";

const $ = (id) => document.getElementById(id);
const SVGNS = "http://www.w3.org/2000/svg";
const MAX_POINTS = 30000;
const R = { runId: null, t: [], hipP: [], hipM: [], kneeP: [], kneeM: [], pP: [], pM: [], state: null, queued: false };
window.__run = R;

function reset(runId) {
  Object.assign(R, { runId, t: [], hipP: [], hipM: [], kneeP: [], kneeM: [], pP: [], pM: [] });
}
function push(m) {
  for (let i = 0; i < m.n; i++) {
    R.t.push(m.t_s[i]); R.hipP.push(m.hip_planned_deg[i]); R.hipM.push(m.hip_measured_deg[i]);
    R.kneeP.push(m.knee_planned_deg[i]); R.kneeM.push(m.knee_measured_deg[i]);
    R.pP.push(m.planned_mm[i]); R.pM.push(m.measured_mm[i]);
  }
  if (R.t.length > MAX_POINTS) for (const k of ["t", "hipP", "hipM", "kneeP", "kneeM", "pP", "pM"]) R[k].splice(0, R.t.length - MAX_POINTS);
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
  series.forEach((q, i) => { svg("text", { x: W - 130 + i * 65, y: 11, class: "run-key " + q.cls }, leg).textContent = q.name; });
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
function draw() {
  R.queued = false;
  const sub = (a, b) => a.map((v, i) => v - b[i]);
  const planned = t("run.chart.planned"), measured = t("run.chart.measured");
  chart($("run-hip"), t("run.chart.hip"), [{ y: R.hipP, cls: "planned", name: planned }, { y: R.hipM, cls: "measured", name: measured }], "deg");
  chart($("run-knee"), t("run.chart.knee"), [{ y: R.kneeP, cls: "planned", name: planned }, { y: R.kneeM, cls: "measured", name: measured }], "deg");
  chart($("run-err"), t("run.chart.error"), [{ y: sub(R.hipP, R.hipM), cls: "hip", name: t("joint.hip") }, { y: sub(R.kneeP, R.kneeM), cls: "knee", name: t("joint.knee") }], "deg");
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
  const rows = ["hip", "knee"].map((j) => {
    const e = sm.tracking[j];
    return `<tr><th>${t(`joint.${j}`)}</th><td>${f3(e.max_abs_deg)}</td><td>${f3(e.rms_deg)}</td><td>${f2(e.max_at_s)}</td><td>${f2(e.tolerance_deg)}</td><td>${e.within_tolerance === null || e.within_tolerance === undefined ? "–" : e.within_tolerance ? "✓" : "✗"}</td></tr>`;
  }).join("");
  const ep = sm.endpoint_error_mm;
  box.innerHTML = `<h3>${t("run.summary", { state: WORDS[st.state] || sm.ended })}${sm.repetitions ? t("run.summary.rounds", { done: sm.repetitions_done, n: sm.repetitions }) : ""}</h3>
    <table class="run-table"><thead><tr><th>${t("run.th.joint")}</th><th>${t("run.th.max")}</th><th>${t("run.th.rms")}</th><th>${t("run.th.at")}</th><th>${t("run.th.tol")}</th><th></th></tr></thead><tbody>${rows}</tbody></table>
    <p>${t("run.summary.endpoint", { x: f2(ep.x_max_abs), y: f2(ep.y_max_abs), xr: f2(ep.x_rms), yr: f2(ep.y_rms), n: sm.samples })}${st.session_id ? t("run.summary.session", { id: st.session_id }) + ` (<a href="/api/sessions/${st.session_id}/trace.csv">${t("run.summary.trace")}</a>)` : ""}</p>`;
}

function validNow() {
  const S = window.__rc && window.__rc.state;
  return !!(S && S.validation && S.validation.valid && S.validatedTrajectory && S.device);
}
async function loadLinks() {
  // the links the form's device offers (the simulated orthosis, a ROS 2 robot when its file says so)
  const S = window.__rc && window.__rc.state;
  const dev = (S && S.device && S.device.id) || "orthosis-2014";
  try {
    const r = await api(`/api/devices/${encodeURIComponent(dev)}/links`);
    const keep = $("run-link").value;
    $("run-link").replaceChildren(...r.links.map((l) => Object.assign(document.createElement("option"), { value: l.kind, textContent: linkLabel(l) })));
    if ([...$("run-link").options].some((o) => o.value === keep)) $("run-link").value = keep;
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
  if (!body.link) body.link = { kind: $("run-link").value || "sim" };
  try {
    const st = await api("/api/runs", body);
    reset(st.id); renderState(st); draw();
  } catch (e) { $("run-msg").textContent = "✗ " + e.message; }
}
function startValidated() {
  const S = window.__rc.state;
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
      planned_mm: tr.planned_x_mm.map((x, i) => [x, tr.planned_y_mm[i]]),
      measured_mm: tr.measured_x_mm.map((x, i) => [x, tr.measured_y_mm[i]]) });
    queue();
  } catch { /* no store */ }
}

async function init() {
  installRunBar();
  try {
    const demos = await api("/api/demos");
    $("run-demo").replaceChildren(...demos.map((d) => Object.assign(document.createElement("option"), { value: d.id, textContent: demoTitle(d) })));
  } catch { /* none */ }
  loadLinks();
  $("run-link").addEventListener("focus", loadLinks);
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
  setInterval(() => { if (R.state) $("run-start").disabled = ["ready", "running", "paused", "stopping"].includes(R.state.state) || !validNow(); }, 500);
  draw();
}
init();
