// Rehab Console: the mechanism studio. Hip and knee ESCM characteristics (seed 000 Fig. 3,
// 5, 6a) for the current design against the unoptimised one, PSO runs with their
// convergence curves, and saving a design as a custom device profile.
"use strict";
import { api, showServerWarnings } from "/static/js/lib/api.js";
import { ask } from "/static/js/lib/dom.js";
import { installRunBar } from "/static/js/lib/runbar.js";
import { noteText, plainError } from "/static/js/lib/messages.js";
import { fmt as fmtN, has, t as tr } from "/static/js/lib/i18n.js";

const $ = (id) => document.getElementById(id);
const UNOPT = { hip: { a1_mm: 200, b1_mm: 200, r1_mm: 200, beta1_deg: 150 },
                knee: { a2_mm: 80, b2_mm: 60, beta2_deg: 80 } };
const PAPER = { hip: { a1_mm: 150, b1_mm: 158, r1_mm: 200, beta1_deg: 150 },
                knee: { a2_mm: 94, b2_mm: 77, beta2_deg: 66 } };
const BOUNDS = { // seed 000 eq. 18 and eq. 36 (the PSO's search box)
  hip: { a1_mm: [150, 200], b1_mm: [150, 200], r1_mm: [150, 200], beta1_deg: [110, 180] },
  knee: { a2_mm: [80, 120], b2_mm: [60, 100], beta2_deg: [35, 105] },
};
const KEYS = { hip: ["a1_mm", "b1_mm", "r1_mm", "beta1_deg"], knee: ["a2_mm", "b2_mm", "beta2_deg"] };
const PUBLISHED = { hip: 163.55, knee: 53.48 }; // mm, seed 000
const KNEE_EXTRA = ["c2_mm", "thigh_mm", "screw_length_mm"];

const S = {
  devices: {}, device: null, hip: null, knee: null, unopt: { hip: null, knee: null },
  plots: {}, conv: null, rate: { hip: 1.2e-5, knee: 3.2e-5 }, overhead: 0.06,
  abort: null, running: null, lastDesign: null, refreshes: 0,
};
window.__mech = { state: S, ready: false };

// ---------------------------------------------------------------- REST
function status(msg, kind) { const el = $("status"); el.textContent = msg || ""; el.className = "status " + (kind || ""); }
const fmt = (x, d = 1) => fmtN(x, d); // for the language (i18n.js), "–" for none
const jointName = (joint) => tr(`mech.joint.${joint}`);

// ---------------------------------------------------------------- the forms
function readDesign(joint) {
  const out = {}; let ok = true;
  for (const k of KEYS[joint]) {
    const el = $(`${joint}-${k}`), err = $(`err-${joint}-${k}`);
    let v = el.value.trim() === "" ? NaN : Number(el.value);
    // a design set by the page keeps its full precision behind the rounded display
    if (el.dataset.exact !== undefined && el.value === el.dataset.shown) v = Number(el.dataset.exact);
    if (!isFinite(v)) { err.textContent = tr("mech.err.number"); el.setAttribute("aria-invalid", "true"); ok = false; continue; }
    const [lo, hi] = BOUNDS[joint][k];
    // outside the search box: said (the characteristics are still drawn; the PSO never goes there)
    if (v < lo || v > hi) err.textContent = tr("mech.err.outside", { lo: fmt(lo, 0), hi: fmt(hi, 0) });
    out[k] = v;
  }
  return ok ? out : null;
}
function clearErrors(joint) {
  for (const k of KEYS[joint]) { $(`err-${joint}-${k}`).textContent = ""; $(`${joint}-${k}`).removeAttribute("aria-invalid"); }
}
function setDesign(joint, d) {
  for (const k of KEYS[joint]) if (d[k] !== undefined) {
    const el = $(`${joint}-${k}`), shown = String(+Number(d[k]).toFixed(3));
    el.value = shown; el.dataset.shown = shown; el.dataset.exact = String(d[k]);
  }
}
function showRanges() {
  for (const joint of ["hip", "knee"]) for (const k of KEYS[joint]) {
    const [lo, hi] = BOUNDS[joint][k];
    $(`range-${joint}-${k}`).textContent = tr("mech.range", { lo: fmt(lo, 0), hi: fmt(hi, 0), eq: joint === "hip" ? 18 : 36, unopt: fmt(UNOPT[joint][k], 0) });
  }
}
function fieldErrors(joint, err) {
  const d = err && err.data && err.data.detail;
  let placed = false;
  if (Array.isArray(d)) for (const x of d) {
    const f = String(x.field || "").split(".").pop();
    const el = $(`err-${joint}-${f}`);
    if (el) { el.textContent = plainError(x); $(`${joint}-${f}`).setAttribute("aria-invalid", "true"); placed = true; }
  }
  if (!placed) $(`${joint}-summary`).textContent = "✗ " + errText(err);
}

// a refusal or failure in words (the server's 422 through messages.js)
function errText(e) {
  const d = e && e.data && e.data.detail;
  if (Array.isArray(d) && d.length) return d.map(plainError).join(" ");
  if (d && typeof d === "object") return plainError(d);
  return (e && e.message) || String(e);
}
function escmOf(dev, joint) {
  const a = dev && dev.actuators;
  return a && a.kind === "escm" ? a[joint] : null;
}
function hipRange() { const j = S.device ? S.device.joints.hip : { min_deg: 0, max_deg: 70 }; return [j.min_deg, j.max_deg]; }
function kneeRange() { const j = S.device ? S.device.joints.knee : { min_deg: -130, max_deg: -10 }; return [j.min_deg, j.max_deg]; }
function kneeConsts() {
  const k = escmOf(S.device, "knee") || {};
  const out = {};
  for (const key of KNEE_EXTRA) if (typeof k[key] === "number") out[key] = k[key];
  return out;
}
function kneeLimits() {
  const k = escmOf(S.device, "knee") || {};
  return { d2: [k.d2_min_mm ?? 15, k.d2_max_mm ?? 80], screw: [k.screw_min_mm ?? 60, k.screw_max_mm ?? 230] };
}
// the screw force as typed: a number 1..100000 N, or NaN (never a silent default)
function force() {
  const raw = $("force_n").value.trim(), f = Number(raw);
  return raw !== "" && isFinite(f) && f >= 1 && f <= 100000 ? f : NaN;
}
const PLOTS = { hip: ["plot-hip-torque"], knee: ["plot-knee-torque", "plot-knee-d2", "plot-knee-screw"] };
// what is shown no longer matches the inputs: say so, grey the plots
function markStale(joint, msg) {
  $(`${joint}-summary`).textContent = tr("mech.stale", { why: msg });
  for (const id of PLOTS[joint]) $(id).classList.add("stale");
  S[joint] = null;
}

// ---------------------------------------------------------------- characteristics
async function hipChar(d) {
  const [lo, hi] = hipRange();
  return api("/api/mechanism/hip", { ...d, force_n: force(), hip_min_deg: lo, hip_max_deg: hi });
}
async function kneeChar(d) {
  const [lo, hi] = kneeRange();
  return api("/api/mechanism/knee", { ...d, ...kneeConsts(), force_n: force(), knee_min_deg: lo, knee_max_deg: hi });
}

let refreshTimer = null;
function scheduleRefresh(joint) {
  clearTimeout(refreshTimer);
  refreshTimer = setTimeout(() => refresh(joint), 150);
}
async function refresh(which) {
  const joints = which ? [which] : ["hip", "knee"];
  await Promise.all(joints.map(async (joint) => {
    clearErrors(joint);
    const d = readDesign(joint);
    if (!d) { markStale(joint, tr("mech.stale.design")); return; }
    if (!Number.isFinite(force())) {
      $("err-force_n").textContent = tr("mech.err.force");
      markStale(joint, tr("mech.stale.force")); return;
    }
    $("err-force_n").textContent = "";
    try {
      const f = joint === "hip" ? hipChar : kneeChar;
      const [cur, un] = await Promise.all([f(d), S.unopt[joint] && S.unopt[joint].force === force()
        && S.unopt[joint].dev === (S.device && S.device.id) ? S.unopt[joint].data : f(UNOPT[joint])]);
      S.unopt[joint] = { data: un, force: force(), dev: S.device && S.device.id };
      S[joint] = cur;
      for (const id of PLOTS[joint]) $(id).classList.remove("stale");
      joint === "hip" ? drawHip(cur, un) : drawKnee(cur, un);
    } catch (e) { fieldErrors(joint, e); markStale(joint, errText(e)); }
  }));
  S.refreshes += 1;
  window.__mech.ready = true;
}

// a catalogue sentence with bold values: {name} placeholders in `bold` become <b id=...>
function sentence(el, key, params, bold) {
  const parts = tr(key, params).split(/(\{\w+\})/);
  el.replaceChildren(...parts.map((p) => {
    const m = p.match(/^\{(\w+)\}$/);
    if (m && bold[m[1]]) return Object.assign(document.createElement("b"), bold[m[1]]);
    if (m && m[1] === "ok" || m && m[1] === "bad") return Object.assign(document.createElement("span"), { className: m[1] === "ok" ? "ok-mark" : "bad-mark", textContent: m[1] === "ok" ? "✓" : "✗" });
    return p;
  }));
}
function summaryHip(cur, un) {
  const e = cur.exact || {};
  sentence($("hip-summary"), "mech.summary.hip", {
    at: fmt(e.torque_min_at_deg, 1), un: fmt(un.exact ? un.exact.torque_min_nm : un.torque_min_nm, 2),
    max: fmt(cur.torque_max_nm, 1), smin: fmt(cur.screw_min_mm), smax: fmt(cur.screw_max_mm),
    stroke: fmt(cur.screw_max_mm - cur.screw_min_mm) }, {
    torque: { id: "hip-torque-min", textContent: `${fmt(e.torque_min_nm ?? cur.torque_min_nm, 2)} N·m` } });
}
function summaryKnee(cur, un) {
  const e = cur.exact || {}, L = kneeLimits();
  const tol = 1e-6; // mm, the validator's 1 nm
  const okD2 = e.d2_min_mm >= L.d2[0] - tol && e.d2_max_mm <= L.d2[1] + tol;
  const okS = e.screw_min_mm >= L.screw[0] - tol && e.screw_max_mm <= L.screw[1] + tol;
  sentence($("knee-summary"), "mech.summary.knee", {
    m1: okD2 ? "{ok}" : "{bad}", m2: okS ? "{ok}" : "{bad}",
    span: fmt(e.d2_max_mm - e.d2_min_mm, 2), l0: fmt(L.d2[0], 0), l1: fmt(L.d2[1], 0),
    s0: fmt(e.screw_min_mm, 2), s1: fmt(e.screw_max_mm, 2), ls0: fmt(L.screw[0], 0), ls1: fmt(L.screw[1], 0),
    t0: fmt(cur.torque_min_nm, 2), t1: fmt(cur.torque_max_nm, 2),
    ud0: fmt(un.d2_min_mm, 2), ud1: fmt(un.d2_max_mm, 2), us0: fmt(un.screw_min_mm, 2), us1: fmt(un.screw_max_mm, 2) }, {
    d2: { id: "knee-d2-range", textContent: `${fmt(e.d2_min_mm, 2)}…${fmt(e.d2_max_mm, 2)} mm` } });
}

function plotIn(id, title, xLabel, yLabel, x, series, data, bands) {
  const box = $(id);
  if (S.plots[id]) { S.plots[id].destroy(); delete S.plots[id]; }
  box.querySelectorAll(".uplot").forEach((n) => n.remove());
  const width = Math.max(320, box.clientWidth - 8);
  const u = new uPlot({
    width, height: 240, series: [{ label: xLabel }, ...series], bands,
    axes: [{ label: xLabel, values: ticksFor }, { label: yLabel, values: ticksFor }], scales: { x: { time: false } },
    legend: { live: true }, cursor: { drag: { x: true, y: false } },
  }, [x, ...data], box);
  S.plots[id] = u;
  return u;
}
// axis numbers for the language, with the decimals uPlot's tick spacing needs
function ticksFor(u, vals) {
  // the fewest decimals that write every tick exactly (a step of 0.25 needs two)
  const exact = (k) => vals.every((v) => v === null || Math.abs(Math.round(v * 10 ** k) - v * 10 ** k) < 1e-6 * (1 + Math.abs(v * 10 ** k)));
  let d = 0; while (d < 6 && !exact(d)) d++;
  return vals.map((v) => fmt(v, d));
}
const CUR = { stroke: "#2f6fb5", width: 2.5 };
const UN = { stroke: "#8a94a3", width: 1.8, dash: [6, 4] };

function drawHip(cur, un) {
  summaryHip(cur, un);
  plotIn("plot-hip-torque", "hip torque", tr("plot.hip", { unit: "deg" }), "N·m", cur.hip_deg, [
    { label: tr("mech.series.current", { unit: "N·m" }), ...CUR }, { label: tr("mech.series.unopt", { unit: "N·m" }), ...UN },
  ], [cur.torque_nm, un.torque_nm]);
}
function drawKnee(cur, un) {
  summaryKnee(cur, un);
  const x = cur.knee_deg, L = kneeLimits();
  const flat = (v) => x.map(() => v);
  const kneeDeg = tr("plot.knee", { unit: "deg" });
  plotIn("plot-knee-torque", "knee torque", kneeDeg, "N·m", x, [
    { label: tr("mech.series.current", { unit: "N·m" }), ...CUR }, { label: tr("mech.series.unopt", { unit: "N·m" }), ...UN },
  ], [cur.torque_nm, un.torque_nm]);
  const lim = { stroke: "rgba(15,138,95,.7)", width: 1, dash: [2, 3] };
  const hiLo = [{ label: tr("mech.series.max"), ...lim }, { label: tr("mech.series.min"), ...lim }];
  plotIn("plot-knee-d2", "d2", kneeDeg, "mm", x, [
    { label: tr("mech.series.current", { unit: "d2, mm" }), ...CUR }, { label: tr("mech.series.unopt", { unit: "d2, mm" }), ...UN },
    ...hiLo,
  ], [cur.d2_mm, un.d2_mm, flat(L.d2[1]), flat(L.d2[0])], [{ series: [3, 4], fill: "rgba(15,138,95,.08)" }]);
  plotIn("plot-knee-screw", "screw", kneeDeg, "mm", x, [
    { label: tr("mech.series.current", { unit: "d_LS2, mm" }), ...CUR }, { label: tr("mech.series.unopt", { unit: "d_LS2, mm" }), ...UN },
    ...hiLo,
  ], [cur.screw_mm, un.screw_mm, flat(L.screw[1]), flat(L.screw[0])], [{ series: [3, 4], fill: "rgba(15,138,95,.08)" }]);
}

// ---------------------------------------------------------------- PSO
const MAX_EVALUATIONS = 250000; // the server's bound on particles x iterations (about 3 s)
// the PSO settings as typed, or null with the reason shown (never clamped behind the user's back)
function psoBody() {
  const bad = [];
  const n = (id, lo, hi, what) => {
    const raw = $(id).value.trim(), v = Number(raw);
    if (raw === "" || !Number.isInteger(v) || v < lo || v > hi) { bad.push(tr("mech.pso.whole", { what: tr(`mech.pso.${what}`), lo, hi })); return null; }
    return v;
  };
  const body = { seed: n("pso-seed", 0, 2 ** 32 - 1, "seed"), particles: n("pso-particles", 2, 200, "particles"),
                 iterations: n("pso-iterations", 1, 5000, "iterations") };
  $("err-opt").textContent = "";
  if (!bad.length && body.particles * body.iterations > MAX_EVALUATIONS)
    bad.push(tr("mech.pso.budget", { n: Math.floor(MAX_EVALUATIONS / body.particles), p: body.particles, max: MAX_EVALUATIONS }));
  $("err-opt").textContent = bad.join(tr("mech.sep"));
  return bad.length ? null : body;
}
async function optimise(joint) {
  if (S.running) return;
  const body = psoBody();
  if (!body) return;
  const evals = body.particles * (body.iterations + 1);
  const estimate = S.overhead + evals * S.rate[joint];
  const ctl = new AbortController();
  S.abort = ctl; S.running = joint;
  for (const b of ["opt-hip", "opt-knee"]) $(b).disabled = true;
  $("opt-cancel").hidden = false;
  const box = $("opt-progress"); box.hidden = false; box.setAttribute("aria-busy", "true");
  const bar = $("opt-bar"), text = $("opt-progress-text");
  const t0 = performance.now();
  const tick = () => {
    const el = (performance.now() - t0) / 1000;
    bar.value = Math.min(0.97, el / estimate);
    text.textContent = tr(el <= estimate ? "mech.opt.tick" : "mech.opt.tick_long", { joint: jointName(joint),
      p: body.particles, n: body.iterations, el: fmt(el, 1), est: fmt(estimate, 1) });
  };
  $("opt-result").classList.add("stale");
  tick();
  const timer = setInterval(tick, 100);
  status(tr("mech.opt.running", { joint: jointName(joint) }));
  const before = readDesign(joint); // what Undo puts back
  try {
    const res = await api(`/api/design/${joint}`, body, "POST", ctl.signal);
    clearInterval(timer);
    if (res.evaluations > 0 && res.seconds > 0) S.rate[joint] = res.seconds / res.evaluations;
    bar.value = 1;
    text.textContent = tr("mech.opt.done", { joint: jointName(joint), s: fmt(res.seconds, 2), n: res.evaluations });
    S.lastDesign = { joint, res };
    S.undo = before ? { joint, design: before } : null;
    $("opt-undo").hidden = !S.undo;
    setDesign(joint, res.design);
    showResult(joint, res);
    await refresh(joint);
    status(tr("mech.opt.applied", { joint: jointName(joint), mm: fmt(res.objective_mm, 2) }), "ok");
  } catch (e) {
    if (e.name === "AbortError") { text.textContent = tr("mech.opt.stopped"); status(""); }
    else { $("err-opt").textContent = errText(e); status(tr("mech.opt.failed"), "bad"); }
  } finally {
    clearInterval(timer);
    $("opt-result").classList.remove("stale");
    box.removeAttribute("aria-busy");
    for (const b of ["opt-hip", "opt-knee"]) $(b).disabled = false;
    $("opt-cancel").hidden = true;
    S.running = null; S.abort = null;
  }
}

const PARAM = { a1: "a1", b1: "b1", r1: "r1", beta1: "β1", a2: "a2", b2: "b2", beta2: "β2" };
function showResult(joint, res) {
  const div = $("opt-result");
  div.replaceChildren();
  const design = Object.entries(res.design).map(([k, v]) => { const b = k.replace(/_(mm|deg)$/, "");
    return `${PARAM[b] || b} = ${fmt(v, 2)} ${k.endsWith("deg") ? "°" : "mm"}`; }).join(tr("mech.list_sep"));
  const v = Object.assign(document.createElement("p"), { id: "opt-verdict", className: `verdict ${res.feasible ? "ok" : "bad"}`,
    textContent: tr(res.feasible ? "mech.opt.feasible" : "mech.opt.infeasible", { joint: jointName(joint), design }) });
  v.dataset.joint = joint;
  const note = document.createElement("p"); note.className = "note";
  sentence(note, "mech.opt.objective", { what: tr(`mech.objective.${joint}`), published: fmt(PUBLISHED[joint], 2),
    it: res.iterations, ev: res.evaluations, s: fmt(res.seconds, 2), seed: res.seed },
  { value: { id: "opt-objective", textContent: `${fmt(res.objective_mm, 3)} mm` } });
  const table = document.createElement("table"); table.className = "margins"; table.id = "opt-margins";
  table.createCaption().textContent = tr("mech.margins.caption");
  for (const [k, m] of Object.entries(res.margins)) {
    const row = table.insertRow(); row.className = m >= 0 ? "ok" : "bad";
    const name = k.replace(/_mm$/, "");
    row.insertCell().textContent = m >= 0 ? "✓" : "✗";
    row.insertCell().textContent = has(`mech.margin.${name}`) ? tr(`mech.margin.${name}`) : name.replace(/_/g, " ");
    row.insertCell().textContent = `${fmt(m, 4)} mm`;
    row.cells[1].title = name;
  }
  div.append(v, note, table);
  drawConvergence(joint, res);
}
function drawConvergence(joint, res) {
  const box = $("conv-plot");
  if (S.conv) { S.conv.destroy(); S.conv = null; }
  box.replaceChildren(Object.assign(document.createElement("h3"), { textContent: tr(`mech.conv.${joint}`) }),
    Object.assign(document.createElement("p"), { className: "note", textContent: tr("mech.conv.note") }));
  const h = res.history, x = h.map((_, i) => i + 1);
  S.conv = new uPlot({
    width: Math.max(320, box.clientWidth - 8), height: 220,
    series: [{ label: tr("mech.conv.iteration") }, { label: tr("mech.conv.series", { joint: jointName(joint) }), stroke: "#0f6b4a", width: 2 }],
    axes: [{ label: tr("mech.conv.iteration"), values: ticksFor }, { label: "mm", values: ticksFor }], scales: { x: { time: false } },
  }, [x, h], box);
}
function undoDesign() {
  const u = S.undo; if (!u) return;
  setDesign(u.joint, u.design); S.undo = null; $("opt-undo").hidden = true;
  refresh(u.joint);
  status(tr("mech.opt.undone", { joint: jointName(u.joint) }), "ok");
}

// ---------------------------------------------------------------- devices
async function loadDevices(selectId) {
  const list = await api("/api/devices");
  S.devices = Object.fromEntries(list.map((d) => [d.id, d]));
  const escm = list.filter((d) => d.actuators && d.actuators.kind === "escm");
  for (const id of ["mech-device", "save-base"]) {
    const sel = $(id), keep = sel.value;
    sel.innerHTML = "";
    for (const d of escm) { const o = document.createElement("option"); o.value = d.id; o.textContent = d.id; o.title = deviceName(d); sel.appendChild(o); }
    if (keep && S.devices[keep]) sel.value = keep;
  }
  if (selectId && S.devices[selectId]) $("mech-device").value = selectId;
  showDeviceName();
  return list;
}
// the select shows ids (whole, on a phone too); the device's full name is said below it
function showDeviceName() {
  const d = S.devices[$("mech-device").value];
  $("mech-device-name").textContent = d ? deviceName(d) : "";
}
// a preset's name from the catalogue (device.<id>, as the console says it); a custom one's as saved
function deviceName(d) { return has(`device.${d.id}`) ? tr(`device.${d.id}`) : d.name; }
function useDevice(id) {
  const dev = S.devices[id]; if (!dev) return;
  S.device = dev;
  const hip = escmOf(dev, "hip"), knee = escmOf(dev, "knee");
  if (hip) setDesign("hip", hip);
  if (knee) setDesign("knee", knee);
  S.unopt = { hip: null, knee: null };
}
async function loadCustom() {
  const ul = $("custom-list");
  let list = [];
  try { list = await api("/api/devices/custom"); } catch (e) {
    ul.replaceChildren(Object.assign(document.createElement("li"), { className: "err", textContent: errText(e) })); return;
  }
  ul.innerHTML = "";
  if (!list.length) { ul.replaceChildren(Object.assign(document.createElement("li"), { className: "note", textContent: tr("mech.custom.none") })); return; }
  for (const d of list) {
    const li = document.createElement("li"); li.dataset.id = d.id;
    const h = d.hip_escm || {}, k = d.knee_escm || {};
    li.innerHTML = `<span><b>${escapeHtml(d.id)}</b> — ${escapeHtml(d.name)}<br><span class="note">${escapeHtml(tr("mech.custom.line", {
      a1: fmt(h.a1_mm), b1: fmt(h.b1_mm), r1: fmt(h.r1_mm), beta1: fmt(h.beta1_deg),
      a2: fmt(k.a2_mm), b2: fmt(k.b2_mm), beta2: fmt(k.beta2_deg), base: d.base || "?" }))}</span></span>`;
    const load = document.createElement("button"); load.type = "button"; load.textContent = tr("mech.custom.load"); load.className = "small";
    load.title = tr("mech.custom.load.title", { id: d.id });
    load.onclick = () => { $("mech-device").value = d.id; useDevice(d.id); refresh(); status(tr("mech.status.loaded", { id: d.id })); };
    const del = document.createElement("button"); del.type = "button"; del.textContent = tr("mech.custom.delete"); del.className = "small danger";
    del.title = tr("mech.custom.delete.title", { id: d.id });
    del.onclick = () => deleteDevice(d.id);
    li.append(load, del); ul.appendChild(li);
  }
}
function escapeHtml(s) { return String(s).replace(/[&<>"]/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;" }[c])); }

async function saveDevice(ev) {
  ev.preventDefault();
  for (const id of ["err-save-id", "err-save-name", "err-save"]) $(id).textContent = "";
  $("save-result").textContent = "";
  const hip = readDesign("hip"), knee = readDesign("knee");
  if (!hip || !knee) { $("err-save").textContent = tr("mech.save.fix"); return; }
  const body = { id: $("save-id").value.trim(), base: $("save-base").value, hip_escm: hip, knee_escm: knee,
                 overwrite: $("save-overwrite").checked };
  const name = $("save-name").value.trim(); if (name) body.name = name;
  try {
    const res = await api("/api/devices", body);
    const box = $("save-result");
    sentence(box, "mech.save.done", { mark: "{ok}", file: res.file }, { id: { id: "saved-id", textContent: res.device.id } });
    // the server's warnings, from the catalogue by their codes (note.<code>)
    for (const w of res.warning_items || []) box.append(document.createElement("br"), `⚠ ${noteText(w, { missed_mm: 2 })}`);
    await loadDevices(res.device.id);
    S.device = S.devices[res.device.id];
    await loadCustom();
    status(tr("mech.status.saved", { id: res.device.id }), "ok");
  } catch (e) {
    const d = e.data && e.data.detail;
    let placed = false;
    if (Array.isArray(d) && e.status !== 409) for (const x of d) {
      const f = String(x.field || "");
      if (f === "id" || f === "name") { $(`err-save-${f}`).textContent = plainError(x); placed = true; }
    }
    if (e.status === 409) $("err-save").textContent = tr("mech.save.exists", { id: body.id });
    else if (!placed) $("err-save").textContent = errText(e);
  }
}
async function deleteDevice(id) {
  try {
    await api(`/api/devices/${encodeURIComponent(id)}`, undefined, "DELETE");
  } catch (e) {
    if (e.status === 409 && await ask({ title: tr("mech.delete.title", { id }), text: `${errText(e)} ${tr("mech.delete.consequence")}`, ok: tr("mech.delete.anyway"), danger: true })) {
      await api(`/api/devices/${encodeURIComponent(id)}?force=true`, undefined, "DELETE");
    } else { status(errText(e), "bad"); return; }
  }
  await loadDevices();
  if (S.device && S.device.id === id) { $("mech-device").value = "orthosis-2014"; S.device = S.devices["orthosis-2014"]; }
  await loadCustom();
  status(tr("mech.status.deleted", { id }), "ok");
}

// ---------------------------------------------------------------- start
async function start() {
  showRanges();
  try {
    await loadDevices("orthosis-2014");
  } catch (e) { status(tr("mech.status.unreachable", { why: errText(e) }), "bad"); }
  S.device = S.devices["orthosis-2014"] || null;
  if (S.device) useDevice(S.device.id); else { setDesign("hip", PAPER.hip); setDesign("knee", PAPER.knee); }
  $("mech-device").addEventListener("change", showDeviceName);
  $("load-device").onclick = () => { useDevice($("mech-device").value); refresh(); };
  for (const joint of ["hip", "knee"]) for (const k of KEYS[joint]) $(`${joint}-${k}`).addEventListener("input", () => scheduleRefresh(joint));
  $("force_n").addEventListener("input", () => { S.unopt = { hip: null, knee: null }; scheduleRefresh(); });
  $("opt-hip").onclick = () => optimise("hip");
  $("opt-knee").onclick = () => optimise("knee");
  $("opt-cancel").onclick = () => S.abort && S.abort.abort();
  $("opt-undo").onclick = undoDesign;
  $("save-form").addEventListener("submit", saveDevice);
  await Promise.all([refresh(), loadCustom()]);
  status(tr("mech.status.ready"));
}
let resizeTimer = null;
window.addEventListener("resize", () => { clearTimeout(resizeTimer); resizeTimer = setTimeout(() => {
  for (const [id, u] of Object.entries(S.plots)) u.setSize({ width: Math.max(320, $(id).clientWidth - 8), height: 240 });
  if (S.conv) S.conv.setSize({ width: Math.max(320, $("conv-plot").clientWidth - 8), height: 220 });
}, 150); });
installRunBar(); start(); showServerWarnings();
