// Rehab Console: the 2R1T ankle trainer (seed 003). The k map over (theta, psi) as a canvas
// picture, the patient's ROM and lift, exercises in (theta, psi) checked sample by sample
// (ROM, inverse kinematics, k >= threshold) by POST /api/ankle/validate, and the platform
// animated in three 2D projections of the joint positions the server computes.
"use strict";
import { api, showServerWarnings } from "/static/js/lib/api.js";
import { iconButton } from "/static/js/lib/dom.js";
import { control, describeRun, installRunBar, isActive, isMoving, live } from "/static/js/lib/runbar.js";
import { openViewer } from "/static/js/lib/viewer.js";
import { fmt as fmtN, lang, t } from "/static/js/lib/i18n.js";
import { plainError, plainErrors } from "/static/js/lib/messages.js";

const tr = t; // t is also the name of a time here and there

const $ = (id) => document.getElementById(id);
const SVGNS = "http://www.w3.org/2000/svg";
const TABLE2 = [0.997, 1.498, 2.941, 5.003, 4.956, 1.582];
const TABLE2_K = 0.7283;
const LAMBDA_BOUNDS = [[0.5, 1.0], [0.5, 1.5], [2.0, 3.0], [5.0, 6.0], [4.0, 5.0], [1.5, 2.0]];
// what each ratio sizes (ankle.lambda.1..6): said beside its field
const lambdaName = (i) => t(`ankle.lambda.${i + 1}`);
const TASK = { theta: [-40, 40], psi: [-20, 20] };
const CHECKS = ["rom", "ik", "k_min", "speed", "acceleration", "lift", "lift_speed", "lift_acceleration"];
// the codes of the validator's violations (robot/ankle/validation.py): ankle.viol.<code>
const VIOL_CODES = [...CHECKS, "ik_none", "uncertified"];
const checkLabel = (name) => (CHECKS.includes(name) ? t(`ankle.check.${name}`) : name);

const S = {
  map: null, mapKey: null, result: null, waypoints: [], frame: 0, playing: false, raf: null,
  plots: [], box: null, validations: 0, maps: 0, mean: null, seq: 0, body: null, run: null, myRun: null,
  locked: false,
};
window.__ankle = { state: S, ready: false };

// ---------------------------------------------------------------- REST
function status(msg, kind) { const el = $("status"); el.textContent = msg || ""; el.className = "status " + (kind || ""); }
const fmt = (x, d = 1) => fmtN(x, d); // for the language (i18n.js), "–" for none
const num = (id) => { const v = $(id).value.trim(); return v === "" ? null : Number(v); };

// ---------------------------------------------------------------- inputs
function buildLambdaFields() {
  const box = $("lambda-fields");
  TABLE2.forEach((v, i) => {
    const [lo, hi] = LAMBDA_BOUNDS[i];
    const div = document.createElement("div"); div.className = "field";
    div.innerHTML = `<label for="lambda-${i}">λ${i + 1}</label>` +
      `<input id="lambda-${i}" type="number" step="0.001" min="${lo}" max="${hi}" value="${v}" aria-describedby="lambda-what-${i}">` +
      `<span class="range" id="lambda-what-${i}">${lambdaName(i)}</span>` +
      `<span class="range">${fmt(lo, 1)}–${fmt(hi, 1)}</span><span class="err" id="err-lambda-${i}" role="alert"></span>`;
    box.appendChild(div);
  });
}
function readLambdas() { return TABLE2.map((_, i) => num(`lambda-${i}`)); }
function readRom() {
  return { theta_min_deg: num("rom-theta_min_deg"), theta_max_deg: num("rom-theta_max_deg"),
           psi_min_deg: num("rom-psi_min_deg"), psi_max_deg: num("rom-psi_max_deg") };
}
function kind() { return document.querySelector('input[name="kind"]:checked').value; }
function liftKind() { return document.querySelector('input[name="lift-kind"]:checked').value; }
// the lift of the request: a sweep as `lift`, a constant one as today's `r` (blank: none)
function readLift() {
  if (liftKind() !== "sweep") return null;
  return { kind: "sweep", r_from: num("lift-from"), r_to: num("lift-to"), back: $("lift-back").checked };
}
function readTrajectory() {
  const k = kind();
  if (k === "ellipse") return { kind: "ellipse", center_deg: [num("el-ct"), num("el-cp")], radii_deg: [num("el-at"), num("el-ap")],
                                period_s: num("el-period"), cycles: num("el-cycles") };
  if (k === "line") return { kind: "line", start_deg: [num("ln-st"), num("ln-sp")], end_deg: [num("ln-et"), num("ln-ep")],
                             duration_s: num("ln-duration"), cycles: num("ln-cycles") };
  return { kind: "freeform", waypoints_deg: S.waypoints.map((p) => [+p[0].toFixed(2), +p[1].toFixed(2)]),
           duration_s: num("ff-duration"), closed: $("ff-closed").checked };
}
function trajectoryExtent(tr) {
  let pts = [];
  if (tr.kind === "ellipse") {
    const [ct, cp] = tr.center_deg, [at, ap] = tr.radii_deg;
    pts = [[ct - at, cp - ap], [ct + at, cp + ap]];
  } else if (tr.kind === "line") pts = [tr.start_deg, tr.end_deg];
  else pts = tr.waypoints_deg;
  pts = pts.filter((p) => p.every((v) => v !== null && isFinite(v)));
  return pts;
}
function clearErrors() {
  document.querySelectorAll(".err").forEach((e) => { e.textContent = ""; });
  document.querySelectorAll("[aria-invalid]").forEach((e) => e.removeAttribute("aria-invalid"));
}
function placeErrors(err) {
  const d = err && err.data && err.data.detail;
  const rest = [];
  if (Array.isArray(d)) for (const x of d) {
    const f = String(x.field || "");
    let m;
    let target = null;
    if ((m = f.match(/^lambdas\[(\d)\]$/))) target = [`err-lambda-${m[1]}`, `lambda-${m[1]}`];
    else if (f === "lambdas") target = ["err-lambdas", null];
    else if ((m = f.match(/^rom\.(\w+)$/)) || (m = f.match(/^(psi|theta)_(min|max)_deg$/))) {
      const key = m[0].replace(/^rom\./, ""); target = [`err-rom-${key}`, `rom-${key}`];
    } else if (f === "r") target = ["err-r", "lift-r"];
    else if (f === "k_min") target = ["err-k_min", "k_min"];
    else if (f === "max_speed_dps" || f === "max_accel_dps2" || f === "a1_mm" || f === "max_lift_speed_mm_s" || f === "max_lift_accel_mm_s2") target = [`err-${f}`, f];
    else if (f === "lift" || f.startsWith("lift.")) target = ["err-lift", f === "lift.r_from" ? "lift-from" : f === "lift.r_to" ? "lift-to" : null];
    else if (f.startsWith("trajectory") || f === "sample_hz") target = ["err-traj", null];
    if (target && $(target[0])) { $(target[0]).textContent = plainError(x); if (target[1]) $(target[1]).setAttribute("aria-invalid", "true"); }
    else rest.push(plainError(x));
  } else rest.push(err && err.data && (err.data.errors || err.data.detail) ? plainErrors(err.data).join("; ") : (err.message || String(err)));
  if (rest.length) $("err-traj").textContent = rest.join("; ");
}

// What the browser can check before sending (the server's bounds, app/routes/ankle.py), said
// beside the field in the page's language; a blank or non-number is never silently replaced.
function labelText(id) {
  const l = document.querySelector(`label[for="${id}"]`);
  if (!l) return id;
  const words = l.querySelector("[data-i18n]");
  return (words || l).textContent.trim();
}
const TRAJ_FIELDS = {
  ellipse: [["el-ct", -90, 90], ["el-cp", -90, 90], ["el-at", 0, 90], ["el-ap", 0, 90], ["el-period", 0.01, 3600, "s"], ["el-cycles", 1, 1000, "", true]],
  line: [["ln-st", -90, 90], ["ln-sp", -90, 90], ["ln-et", -90, 90], ["ln-ep", -90, 90], ["ln-duration", 0.01, 3600, "s"], ["ln-cycles", 1, 1000, "", true]],
  freeform: [["ff-duration", 0.01, 3600, "s"]],
};
function checkInputs() {
  const bad = []; // [input id, error element id, sentence]
  const one = (id, lo, hi, unit = "deg", whole = false, optional = false, errId = null) => {
    const raw = $(id).value.trim(), v = Number(raw), label = labelText(id);
    const u = unit ? " " + unit : "";
    if (raw === "" || !isFinite(v)) {
      if (!optional || $(id).validity.badInput) bad.push([id, errId, t("ankle.err.required", { label })]);
      return null;
    }
    if (v < lo || v > hi || (whole && !Number.isInteger(v))) {
      bad.push([id, errId, t(whole ? "ankle.err.whole" : "ankle.err.range", { label, lo: fmt(lo, lo % 1 ? 2 : 0), hi: fmt(hi, 0), unit: u, got: raw })]);
      return null;
    }
    return v;
  };
  const rom = {};
  for (const f of ["theta_min_deg", "theta_max_deg", "psi_min_deg", "psi_max_deg"]) rom[f] = one(`rom-${f}`, -90, 90, "deg", false, false, `err-rom-${f}`);
  for (const a of ["theta", "psi"]) {
    const lo = rom[`${a}_min_deg`], hi = rom[`${a}_max_deg`];
    if (lo !== null && hi !== null && lo >= hi)
      bad.push([`rom-${a}_min_deg`, `err-rom-${a}_min_deg`, t("ankle.err.order", { min: labelText(`rom-${a}_min_deg`), max: labelText(`rom-${a}_max_deg`), a: fmt(lo, 0), b: fmt(hi, 0) })]);
  }
  if (liftKind() === "sweep") {
    one("lift-from", 0, 100, "a1", false, false, "err-lift");
    one("lift-to", 0, 100, "a1", false, false, "err-lift");
    one("max_lift_speed_mm_s", 0.01, 100, "mm/s", false, false, "err-max_lift_speed_mm_s");
    one("max_lift_accel_mm_s2", 0.01, 500, "mm/s²", false, false, "err-max_lift_accel_mm_s2");
  } else one("lift-r", 0, 100, "a1", false, true, "err-r");
  one("a1_mm", 20, 300, "mm", false, false, "err-a1_mm");
  one("k_min", 0, 1, "", false, true, "err-k_min");
  one("max_speed_dps", 0.01, 1000, "deg/s", false, true, "err-max_speed_dps");
  one("max_accel_dps2", 0.01, 100000, "deg/s²", false, true, "err-max_accel_dps2");
  for (const [id, lo, hi, unit, whole] of TRAJ_FIELDS[kind()]) one(id, lo, hi, unit ?? "deg", !!whole, false, "err-traj");
  const lines = [];
  for (const [id, errId, msg] of bad) {
    $(id).setAttribute("aria-invalid", "true");
    if (errId === "err-traj" || errId === "err-lift") (errId === "err-traj" ? lines : (S.liftLines = S.liftLines || [])).push(msg);
    else if (!$(errId).textContent) $(errId).textContent = msg;
  }
  if (lines.length) $("err-traj").textContent = lines.join(" ");
  if (S.liftLines && S.liftLines.length) { $("err-lift").textContent = S.liftLines.join(" "); S.liftLines = []; }
  return bad.length === 0;
}

// ---------------------------------------------------------------- the mean index
function rChoice() {
  const v = $("r-reading").value;
  if (v !== "fixed") return v;
  const r = num("lift-r");
  return r === null ? "middle" : r;
}
async function updateMean() {
  const seq = (S.meanSeq = (S.meanSeq || 0) + 1);
  try {
    const m = await api("/api/ankle/mean-index", { lambdas: readLambdas(), r: rChoice() });
    if (seq !== S.meanSeq) return;
    S.mean = m;
    const gap = m.gap_to_table2;
    const where = m.r_reading === "average" ? t("ankle.mean.where.average", { n: m.r_values.length })
      : t(m.r_reading === "fixed" ? "ankle.mean.where.fixed" : "ankle.mean.where.middle", { r: fmt(m.r, 3) });
    const sign = gap >= 0 ? "+" : "";
    // the sentence is the catalogue's; the value in it is bold (id kbar, read by tests)
    const [before, after] = t("ankle.mean.text", { where, table2: fmt(TABLE2_K, 4), gap: sign + fmt(gap, 4),
      pct: fmt(m.gap_to_table2_percent, 2), lo: fmt(m.r_range[0], 3), hi: fmt(m.r_range[1], 3) }).split("{kbar}");
    const b = Object.assign(document.createElement("b"), { id: "kbar", textContent: fmt(m.mean_index, 4) });
    $("mean-index").replaceChildren(before, b, after || "");
    $("range-r").textContent = t("ankle.lift.range", { lo: fmt(m.r_range[0], 3), hi: fmt(m.r_range[1], 3), mid: fmt(m.r, 3) });
    $("lift-r").placeholder = fmt(m.r, 3);
  } catch (e) { S.mean = null; $("mean-index").textContent = ""; placeErrors(e); }
}

// ---------------------------------------------------------------- the k map
function mapBox(rom, tr) {
  let t0 = Math.min(TASK.theta[0], rom.theta_min_deg ?? TASK.theta[0]), t1 = Math.max(TASK.theta[1], rom.theta_max_deg ?? TASK.theta[1]);
  let p0 = Math.min(TASK.psi[0], rom.psi_min_deg ?? TASK.psi[0]), p1 = Math.max(TASK.psi[1], rom.psi_max_deg ?? TASK.psi[1]);
  for (const [t, p] of trajectoryExtent(tr)) { t0 = Math.min(t0, t); t1 = Math.max(t1, t); p0 = Math.min(p0, p); p1 = Math.max(p1, p); }
  const r5 = (v, up) => Math.max(-90, Math.min(90, (up ? Math.ceil : Math.floor)(v / 5) * 5));
  return { theta: [r5(t0, false), r5(t1, true)], psi: [r5(p0, false), r5(p1, true)] };
}
async function updateMap(box) {
  const sweep = liftKind() === "sweep";
  const lambdas = readLambdas(), r = sweep ? null : num("lift-r"); // a moving lift: the map at the middle r
  const key = JSON.stringify([lambdas, r, box, sweep]);
  if (key === S.mapKey && S.map) return;
  const isTask = r === null && box.theta[0] === -40 && box.theta[1] === 40 && box.psi[0] === -20 && box.psi[1] === 20;
  const seq = S.mapSeq = (S.mapSeq || 0) + 1; // an older, slower map must not land on a newer one
  let m;
  if (isTask) {
    m = await api("/api/ankle/map", { lambdas, n_psi: 41, n_theta: 81 });
    m.r = S.mean ? S.mean.r : null;
    m.source = "/api/ankle/map";
  } else {
    const n_theta = Math.min(401, Math.max(2, Math.round(box.theta[1] - box.theta[0]) + 1));
    const n_psi = Math.min(201, Math.max(2, Math.round(box.psi[1] - box.psi[0]) + 1));
    const body = { lambdas, psi_min_deg: box.psi[0], psi_max_deg: box.psi[1], theta_min_deg: box.theta[0],
                   theta_max_deg: box.theta[1], n_psi, n_theta };
    if (r !== null) body.r = r;
    m = await api("/api/ankle/trainer-map", body);
    m.source = "/api/ankle/trainer-map";
  }
  if (seq !== S.mapSeq) return;
  S.map = m; S.mapKey = key; S.box = box; S.maps += 1;
  let lo = Infinity, hi = -Infinity;
  for (const row of m.k) for (const v of row) if (v !== null) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
  m.lo = isFinite(lo) ? Math.floor(lo * 20) / 20 : 0; m.hi = isFinite(hi) ? Math.ceil(hi * 20) / 20 : 1;
  if (m.hi - m.lo < 0.05) m.hi = m.lo + 0.05;
  m.kmin = lo; m.kmax = hi;
  $("map-sub").textContent = t(isTask ? "ankle.map.sub.task" : "ankle.map.sub.wide", { r: fmt(m.r, 3), lo: fmt(lo, 3), hi: fmt(hi, 3) }) +
    (sweep ? t("ankle.map.sub.sweep") : "");
  $("map-sub").dataset.source = m.source; // the REST call that drew it (for engineers and tests)
}

// viridis, 9 stops
const VIRIDIS = [[68, 1, 84], [71, 44, 122], [59, 81, 139], [44, 113, 142], [33, 144, 141], [39, 173, 129], [92, 200, 99], [170, 220, 50], [253, 231, 37]];
function colour(u) {
  u = Math.max(0, Math.min(1, u)) * (VIRIDIS.length - 1);
  const i = Math.min(VIRIDIS.length - 2, Math.floor(u)), f = u - i, a = VIRIDIS[i], b = VIRIDIS[i + 1];
  return [0, 1, 2].map((c) => Math.round(a[c] + f * (b[c] - a[c])));
}

const M = { left: 56, right: 92, top: 14, bottom: 46 };
function mapGeom(cv) {
  const W = cv.width, H = cv.height, b = S.box;
  const pw = W - M.left - M.right, ph = H - M.top - M.bottom;
  const x = (t) => M.left + (t - b.theta[0]) / (b.theta[1] - b.theta[0]) * pw;
  const y = (p) => M.top + (1 - (p - b.psi[0]) / (b.psi[1] - b.psi[0])) * ph;
  const inv = (px, py) => [b.theta[0] + (px - M.left) / pw * (b.theta[1] - b.theta[0]),
                           b.psi[0] + (1 - (py - M.top) / ph) * (b.psi[1] - b.psi[0])];
  return { W, H, pw, ph, x, y, inv };
}
function sizeCanvas() {
  const cv = $("kmap"), w = Math.max(420, Math.round(cv.parentElement.clientWidth));
  const ratio = window.devicePixelRatio || 1;
  const h = Math.round(w * 0.62);
  if (cv.width !== Math.round(w * ratio)) {
    cv.width = Math.round(w * ratio); cv.height = Math.round(h * ratio);
    cv.style.height = h + "px";
  }
}
function drawMap() {
  const cv = $("kmap"), m = S.map; if (!m || !S.box) return;
  sizeCanvas();
  const ratio = window.devicePixelRatio || 1;
  const ctx = cv.getContext("2d");
  ctx.setTransform(1, 0, 0, 1, 0, 0);
  ctx.clearRect(0, 0, cv.width, cv.height);
  ctx.scale(ratio, ratio);
  const W = cv.width / ratio, H = cv.height / ratio;
  const fake = { width: W, height: H };
  const g = mapGeom(fake);
  const nt = m.theta_deg.length, np = m.psi_deg.length;
  // the picture: one pixel per grid node, scaled up with smoothing
  const img = document.createElement("canvas"); img.width = nt; img.height = np;
  const ic = img.getContext("2d"), data = ic.createImageData(nt, np);
  const kmin = num("k_min");
  for (let i = 0; i < np; i++) for (let j = 0; j < nt; j++) {
    const v = m.k[i][j], o = ((np - 1 - i) * nt + j) * 4;
    if (v === null) { data.data.set([206, 211, 218, 255], o); continue; }
    const c = colour((v - m.lo) / (m.hi - m.lo));
    data.data.set([c[0], c[1], c[2], 255], o);
  }
  ic.putImageData(data, 0, 0);
  const dt = (m.theta_deg[nt - 1] - m.theta_deg[0]) / (nt - 1), dp = (m.psi_deg[np - 1] - m.psi_deg[0]) / (np - 1);
  ctx.save();
  ctx.beginPath(); ctx.rect(M.left, M.top, g.pw, g.ph); ctx.clip();
  ctx.imageSmoothingEnabled = true;
  const x0 = g.x(m.theta_deg[0] - dt / 2), x1 = g.x(m.theta_deg[nt - 1] + dt / 2);
  const y0 = g.y(m.psi_deg[np - 1] + dp / 2), y1 = g.y(m.psi_deg[0] - dp / 2);
  ctx.drawImage(img, x0, y0, x1 - x0, y1 - y0);
  // hatching where k < threshold
  if (kmin !== null && isFinite(kmin)) {
    ctx.strokeStyle = "rgba(215,25,25,.95)"; ctx.lineWidth = 1.4;
    for (let i = 0; i < np; i++) for (let j = 0; j < nt; j++) {
      const v = m.k[i][j]; if (v === null || v >= kmin) continue;
      const cx = g.x(m.theta_deg[j]), cy = g.y(m.psi_deg[i]);
      const hw = Math.abs(g.x(dt) - g.x(0)) / 2, hh = Math.abs(g.y(0) - g.y(dp)) / 2;
      ctx.beginPath(); ctx.moveTo(cx - hw, cy + hh); ctx.lineTo(cx + hw, cy - hh); ctx.stroke();
    }
  }
  // task workspace and ROM
  const rom = readRom();
  ctx.strokeStyle = "rgba(255,255,255,.9)"; ctx.lineWidth = 1; ctx.setLineDash([]);
  ctx.strokeRect(g.x(-40), g.y(20), g.x(40) - g.x(-40), g.y(-20) - g.y(20));
  if ([rom.theta_min_deg, rom.theta_max_deg, rom.psi_min_deg, rom.psi_max_deg].every((v) => v !== null && isFinite(v))) {
    ctx.strokeStyle = "#17324d"; ctx.lineWidth = 2; ctx.setLineDash([7, 4]);
    ctx.strokeRect(g.x(rom.theta_min_deg), g.y(rom.psi_max_deg), g.x(rom.theta_max_deg) - g.x(rom.theta_min_deg),
                   g.y(rom.psi_min_deg) - g.y(rom.psi_max_deg));
    ctx.setLineDash([]);
  }
  drawPath(ctx, g);
  ctx.restore();
  drawAxes(ctx, g, W, H);
  drawColourBar(ctx, g, W, H, m, kmin);
}
function drawPath(ctx, g) {
  const res = S.result;
  if (res) {
    const s = res.samples, n = s.t_s.length;
    ctx.lineWidth = 3; ctx.strokeStyle = "#ffffff";
    ctx.beginPath();
    for (let i = 0; i < n; i++) { const px = g.x(s.theta_deg[i]), py = g.y(s.psi_deg[i]); i ? ctx.lineTo(px, py) : ctx.moveTo(px, py); }
    ctx.stroke();
    ctx.lineWidth = 1.5; ctx.strokeStyle = "#0b3b2a"; ctx.stroke();
    for (let i = 0; i < n; i++) {
      if (s.ok[i]) continue;
      ctx.fillStyle = !s.rom_ok[i] ? "#c62828" : !s.reachable[i] ? "#5a0000" : !s.k_ok[i] ? "#ff8f00" : "#6a1b9a";
      ctx.beginPath(); ctx.arc(g.x(s.theta_deg[i]), g.y(s.psi_deg[i]), 3, 0, 2 * Math.PI); ctx.fill();
    }
    const f = Math.min(S.frame, n - 1);
    ctx.fillStyle = s.ok[f] ? "#ffffff" : "#c62828"; ctx.strokeStyle = "#17324d"; ctx.lineWidth = 2;
    ctx.beginPath(); ctx.arc(g.x(s.theta_deg[f]), g.y(s.psi_deg[f]), 6, 0, 2 * Math.PI); ctx.fill(); ctx.stroke();
  }
  if (kind() === "freeform") {
    ctx.fillStyle = "#fff"; ctx.strokeStyle = "#0f6b4a"; ctx.lineWidth = 2;
    S.waypoints.forEach(([t, p], i) => {
      ctx.beginPath(); ctx.arc(g.x(t), g.y(p), 5, 0, 2 * Math.PI); ctx.fill(); ctx.stroke();
      ctx.fillStyle = "#0f6b4a"; ctx.font = "11px system-ui"; ctx.fillText(String(i + 1), g.x(t) + 7, g.y(p) - 6); ctx.fillStyle = "#fff";
    });
  }
}
function ticks(lo, hi, target) {
  const span = hi - lo, raw = span / target, mag = 10 ** Math.floor(Math.log10(raw));
  const step = [1, 2, 5, 10].map((f) => f * mag).find((s) => s >= raw) || raw;
  const out = []; for (let v = Math.ceil(lo / step) * step; v <= hi + 1e-9; v += step) out.push(+v.toFixed(6));
  return out;
}
function drawAxes(ctx, g, W, H) {
  const b = S.box;
  ctx.strokeStyle = "#9aa6b4"; ctx.lineWidth = 1; ctx.fillStyle = "#1d232b"; ctx.font = "12px system-ui";
  ctx.strokeRect(M.left, M.top, g.pw, g.ph);
  ctx.textAlign = "center"; ctx.textBaseline = "top";
  for (const t of ticks(b.theta[0], b.theta[1], 8)) {
    const x = g.x(t); ctx.beginPath(); ctx.moveTo(x, M.top + g.ph); ctx.lineTo(x, M.top + g.ph + 5); ctx.stroke();
    ctx.fillText(fmt(t, 0), x, M.top + g.ph + 7);
  }
  ctx.fillText(tr("ankle.axis.theta"), M.left + g.pw / 2, H - 16);
  ctx.textAlign = "right"; ctx.textBaseline = "middle";
  for (const p of ticks(b.psi[0], b.psi[1], 6)) {
    const y = g.y(p); ctx.beginPath(); ctx.moveTo(M.left - 5, y); ctx.lineTo(M.left, y); ctx.stroke();
    ctx.fillText(fmt(p, 0), M.left - 7, y);
  }
  ctx.save(); ctx.translate(14, M.top + g.ph / 2); ctx.rotate(-Math.PI / 2); ctx.textAlign = "center";
  ctx.fillText(tr("ankle.axis.psi"), 0, 0); ctx.restore();
}
function drawColourBar(ctx, g, W, H, m, kmin) {
  const x = W - M.right + 22, w = 16, top = M.top, h = g.ph;
  const grad = ctx.createLinearGradient(0, top + h, 0, top);
  for (let i = 0; i <= 16; i++) { const c = colour(i / 16); grad.addColorStop(i / 16, `rgb(${c[0]},${c[1]},${c[2]})`); }
  ctx.fillStyle = grad; ctx.fillRect(x, top, w, h);
  ctx.strokeStyle = "#9aa6b4"; ctx.strokeRect(x, top, w, h);
  ctx.fillStyle = "#1d232b"; ctx.textAlign = "left"; ctx.textBaseline = "middle"; ctx.font = "11px system-ui";
  const yOf = (v) => top + (1 - (v - m.lo) / (m.hi - m.lo)) * h;
  for (const v of ticks(m.lo, m.hi, 5)) { const y = yOf(v); ctx.beginPath(); ctx.moveTo(x + w, y); ctx.lineTo(x + w + 4, y); ctx.stroke(); ctx.fillText(fmt(v, 2), x + w + 6, y); }
  if (kmin !== null && kmin >= m.lo && kmin <= m.hi) {
    const y = yOf(kmin); ctx.strokeStyle = "#c62828"; ctx.lineWidth = 2;
    ctx.beginPath(); ctx.moveTo(x - 4, y); ctx.lineTo(x + w + 4, y); ctx.stroke(); ctx.lineWidth = 1;
    ctx.fillStyle = "#c62828"; ctx.textAlign = "right"; ctx.fillText(tr("ankle.bar.min"), x - 5, y);
  }
  ctx.save(); ctx.translate(x + w / 2, top - 2); ctx.fillStyle = "#1d232b"; ctx.textAlign = "center"; ctx.textBaseline = "bottom";
  ctx.fillText("k", 0, 12 - 12); ctx.restore();
  // grey = unreachable legend
  ctx.fillStyle = "rgb(206,211,218)"; ctx.fillRect(x, top + h + 8, w, 10); ctx.strokeRect(x, top + h + 8, w, 10);
  ctx.fillStyle = "#1d232b"; ctx.textAlign = "left"; ctx.fillText(tr("ankle.bar.nopose"), x + w + 4, top + h + 13);
}

// ---------------------------------------------------------------- validation
async function validate() {
  const seq = ++S.seq;
  clearErrors();
  const tr = readTrajectory();
  const rom = readRom(), r = num("lift-r"), kmin = num("k_min");
  if (!checkInputs()) { // nothing is validated until the inputs are fixed: no verdict of older ones
    if (seq !== S.seq) return;
    S.result = null; S.body = null; renderResult(); drawMap(); stopMine();
    status(t("ankle.status.inputs"), "bad"); window.__ankle.ready = true; return;
  }
  const need = tr.kind === "freeform" && tr.closed ? 3 : 2;
  if (tr.kind === "freeform" && tr.waypoints_deg.length < need) {
    $("err-traj").textContent = t(need === 3 ? "ankle.ff.need3" : "ankle.ff.need2");
    S.result = null; renderResult();
    try { await updateMap(mapBox(rom, tr)); } catch (e) { placeErrors(e); }
    drawMap(); window.__ankle.ready = true; return;
  }
  const body = { lambdas: readLambdas(), trajectory: tr, rom, k_min: kmin === null ? 0.5 : kmin, include_geometry: true,
                 a1_mm: num("a1_mm") };
  const lift = readLift();
  if (lift) {
    body.lift = lift;
    for (const f of ["max_lift_speed_mm_s", "max_lift_accel_mm_s2"]) body[f] = num(f);
  } else if (r !== null) body.r = r;
  for (const f of ["max_speed_dps", "max_accel_dps2"]) { const v = num(f); if (v !== null) body[f] = v; }
  try {
    const box = mapBox(rom, tr);
    const [res] = await Promise.all([api("/api/ankle/validate", body), updateMap(box)]);
    if (seq !== S.seq) return;
    S.result = res; S.body = body; S.validations += 1;
    stopMine(); // a new exercise: the one this page played stops (it is at rest unless moving)
    S.frame = Math.min(S.frame, res.samples.t_s.length - 1);
    $("seek").max = res.samples.t_s.length - 1;
    renderResult(); drawMap(); renderPlots(); drawViews(true);
    status(res.valid ? t("ankle.status.valid") : t("ankle.status.fail", { n: res.failing.length, total: res.samples.t_s.length }), res.valid ? "ok" : "bad");
  } catch (e) {
    if (seq !== S.seq) return;
    // the verdict and the drawing were of the last valid inputs, not of these
    S.result = null; S.body = null; renderResult(); drawMap();
    stopMine();
    placeErrors(e); status(t("ankle.status.inputs"), "bad");
  } finally { window.__ankle.ready = true; }
}
let vTimer = null;
function scheduleValidate() { clearTimeout(vTimer); vTimer = setTimeout(validate, 200); }

function renderResult() {
  const res = S.result, v = $("verdict"), ul = $("checks"), vl = $("violations");
  ul.innerHTML = ""; vl.innerHTML = "";
  if (!res) { v.textContent = ""; v.className = "verdict"; return; }
  const n = res.samples.t_s.length;
  v.className = "verdict " + (res.valid ? "ok" : "bad");
  v.id = "verdict";
  v.textContent = res.valid ? (res.lift && res.lift.kind === "sweep"
    ? t("ankle.verdict.ok_sweep", { n, r0: fmt(res.lift.r_from, 2), r1: fmt(res.lift.r_to, 2), kmin: fmt(res.k_min, 2) })
    : t("ankle.verdict.ok", { n, r: fmt(res.r, 3), kmin: fmt(res.k_min, 2) }))
    : t("ankle.verdict.bad", { n: res.failing.length, total: n });
  for (const c of res.checks) {
    const li = document.createElement("li"); li.className = c.ok ? "ok" : "bad"; li.id = `check-${c.name}`;
    const rr = res.r_range || [null, null];
    let detail = CHECKS.includes(c.name) ? t(`ankle.check.${c.name}.desc`, { limit: fmt(c.limit, c.name === "k_min" ? 2 : 0),
      lo: fmt(rr[0], 3), hi: fmt(rr[1], 3), lo_mm: fmt(rr[0] * res.a1_mm, 0), hi_mm: fmt(rr[1] * res.a1_mm, 0) }) : c.name;
    if (c.name === "k_min" && c.worst !== null) detail += t("ankle.check.lowest_k", { k: fmt(c.worst, 3) });
    if (!c.ok) detail += t("ankle.check.failed", { n: c.count, t: fmt(c.first_violation_s, 2) });
    const icon = Object.assign(document.createElement("span"), { className: "icon", textContent: c.ok ? "✓" : "✗" });
    const name = Object.assign(document.createElement("span"), { className: "name", textContent: checkLabel(c.name) });
    const det = Object.assign(document.createElement("span"), { className: "detail", textContent: detail });
    const body = document.createElement("span"); body.append(name, document.createElement("br"), det);
    li.append(icon, body);
    ul.appendChild(li);
  }
  for (const x of res.violations.slice(0, 50)) {
    const li = document.createElement("li"); li.className = x.check; li.dataset.index = x.index;
    li.textContent = violationText(x, res) + " ";
    const b = document.createElement("button"); b.type = "button"; b.textContent = t("ankle.show"); b.className = "small";
    b.title = t("ankle.show.title");
    b.onclick = () => { stop(); setFrame(x.worst_index); };
    li.appendChild(b); vl.appendChild(li);
  }
  if (res.violations.length > 50) { const li = document.createElement("li"); li.textContent = t("ankle.more", { n: res.violations.length - 50 }); vl.appendChild(li); }
}
// one failing stretch in words, from the validator's code and params (the server's English
// sentence is shown only for a code this page does not know)
function violationText(x, res) {
  const p = x.params || {};
  if (!x.code || !VIOL_CODES.includes(x.code)) return x.message || x.check;
  const when = Math.abs(p.t1 - p.t0) < 5e-3 ? t("ankle.when.at", { t: fmt(p.t0, 2) })
    : t("ankle.when.span", { t0: fmt(p.t0, 2), t1: fmt(p.t1, 2) });
  const at = p.theta_deg === undefined ? "" : t("ankle.when.worst", { t: fmt(p.t, 2), theta: fmt(p.theta_deg, 1), psi: fmt(p.psi_deg, 1) });
  const a1 = res.a1_mm || 70;
  const dec = x.code === "k_min" ? 3 : x.code === "rom" ? 2 : x.code === "lift" ? 3 : 1;
  return t(`ankle.viol.${x.code}`, { when, at, value: fmt(p.value, dec),
    limit: fmt(p.limit, x.code === "k_min" ? 2 : 0), r: fmt(p.r, 3), r_mm: fmt(p.r * a1, 0),
    lo: fmt(p.lo, 3), hi: fmt(p.hi, 3), lo_mm: fmt(p.lo * a1, 0), hi_mm: fmt(p.hi * a1, 0),
    tmin: fmt(p.theta_min_deg, 0), tmax: fmt(p.theta_max_deg, 0), pmin: fmt(p.psi_min_deg, 0), pmax: fmt(p.psi_max_deg, 0),
    check: checkLabel(p.check), unit: p.unit || "" });
}
// why one sample fails, in words: its own flags and the stretches that hold it
function reasonAt(i) {
  const res = S.result, s = res.samples, out = [], seen = new Set();
  const say = (c, params) => { if (!seen.has(c)) { seen.add(c); out.push(t(`ankle.reason.${c}`, params)); } };
  if (!s.rom_ok[i]) say("rom");
  if (!s.reachable[i]) say("ik");
  else if (!s.k_ok[i]) say("k_min", { k: fmt(s.k[i], 3), kmin: fmt(res.k_min, 2) });
  for (const v of res.violations) {
    if (v.index <= i && i <= v.end_index && CHECKS.includes(v.check)) say(v.check, { k: fmt(s.k[i], 3), kmin: fmt(res.k_min, 2) });
  }
  if (!out.length) out.push(t("ankle.reason.between"));
  return out.join(t("ankle.reason.sep"));
}

// ---------------------------------------------------------------- plots
function renderPlots() {
  for (const p of S.plots) p.destroy();
  S.plots = [];
  const box = $("ankle-plots"); box.innerHTML = "";
  const s = S.result.samples, t = s.t_s, kmin = S.result.k_min;
  const mk = (title, opts, data) => {
    const div = document.createElement("div"); div.className = "plot";
    const h = document.createElement("h3"); h.textContent = title; div.appendChild(h); box.appendChild(div);
    const u = new uPlot({ width: Math.max(320, div.clientWidth - 4), height: 220, scales: { x: { time: false }, ...(opts.scales || {}) },
      series: [{ label: tr("plot.t") }, ...opts.series], axes: opts.axes, cursor: { drag: { x: true, y: false } } }, [t, ...data], div);
    S.plots.push(u);
  };
  const ax = (label, o) => ({ label, values: (u, vals) => vals.map((v) => fmt(v, decimals(vals))), ...o });
  const tAxis = ax(tr("plot.t"));
  mk(tr("ankle.plot.k"), {
    series: [{ label: "k", stroke: "#2f6fb5", width: 2 }, { label: tr("ankle.plot.threshold"), stroke: "#c62828", dash: [5, 4] }],
    axes: [tAxis, ax("k")],
  }, [s.k, t.map(() => kmin)]);
  mk(tr("ankle.plot.angles"), {
    series: [{ label: "θ (deg)", stroke: "#0f6b4a", width: 2 }, { label: "ψ (deg)", stroke: "#a86200", width: 2 }],
    axes: [tAxis, ax("deg")],
  }, [s.theta_deg, s.psi_deg]);
  mk(tr("ankle.plot.joints"), {
    scales: { deg: {}, a1: {} },
    series: [{ label: "α1 (deg)", stroke: "#2f6fb5", width: 2, scale: "deg" }, { label: "α3 (deg)", stroke: "#6b9bd8", width: 2, scale: "deg" },
             { label: "q2 (a1)", stroke: "#6b4ea2", width: 2, scale: "a1" }, { label: "q4 (a1)", stroke: "#b39ddb", width: 2, scale: "a1" }],
    axes: [tAxis, ax("deg", { scale: "deg" }), ax("a1", { scale: "a1", side: 1, grid: { show: false } })],
  }, [s.alpha1_deg, s.alpha3_deg, s.q2, s.q4]);
  if (s.r_mm) { // the lift r(t) in mm between eq. 9's limits
    const res = S.result, [lo, hi] = res.r_range_mm;
    mk(tr("ankle.plot.lift", { a1: fmt(res.a1_mm, 0) }), {
      series: [{ label: tr("ankle.plot.lift.r"), stroke: "#0f6b4a", width: 2 },
               { label: tr("ankle.plot.lift.lo"), stroke: "#c62828", dash: [5, 4] },
               { label: tr("ankle.plot.lift.hi"), stroke: "#c62828", dash: [2, 3] }],
      axes: [tAxis, ax("mm")],
    }, [s.r_mm, t.map(() => lo), t.map(() => hi)]);
  }
}

// the decimals a row of axis ticks needs (uPlot's own tick spacing, formatted for the language)
function decimals(vals) {
  // the fewest decimals that write every tick exactly (a step of 0.25 needs two)
  const exact = (d) => vals.every((v) => v === null || Math.abs(Math.round(v * 10 ** d) - v * 10 ** d) < 1e-6 * (1 + Math.abs(v * 10 ** d)));
  for (let d = 0; d < 6; d++) if (exact(d)) return d;
  return 6;
}

// ---------------------------------------------------------------- Fig. 7
const TREND = { increasing: "rises", decreasing: "falls", "not monotonic": "not_monotonic" };
const trendWord = (trend) => t(`ankle.trend.${TREND[trend] || "not_monotonic"}`);
async function updateFig7() {
  const btn = $("fig7-run"), fine = $("fig7-fine").checked;
  btn.disabled = true; $("fig7-note").textContent = t("ankle.fig7.computing");
  const seq = (S.fig7Seq = (S.fig7Seq || 0) + 1);
  try {
    const grid = fine ? { n_psi: 20, n_theta: 40 } : { n_psi: 10, n_theta: 20 };
    const res = await api("/api/ankle/sensitivity", { lambdas: readLambdas(), r: rChoice(), n_points: 9, ...grid });
    if (seq !== S.fig7Seq) return;
    S.fig7Result = res; S.fig7Grid = grid; S.fig7Lambdas = readLambdas();
    renderFig7();
  } catch (e) { if (seq === S.fig7Seq) { $("fig7-note").textContent = "✗ " + (e.data && e.data.detail ? plainError(Array.isArray(e.data.detail) ? e.data.detail[0] : e.data.detail) : e.message || String(e)); } }
  finally { if (seq === S.fig7Seq) btn.disabled = false; }
}
function renderFig7() {
  const res = S.fig7Result, grid = S.fig7Grid, lam = S.fig7Lambdas, box = $("fig7-plots");
  if (!res) return;
  for (const p of S.fig7 || []) p.destroy();
  S.fig7 = []; box.innerHTML = "";
  for (const c of res.curves) {
    const i = c.lambda_index;
    const div = document.createElement("div"); div.className = "plot"; div.id = `fig7-${i}`;
    const h = document.createElement("h3");
    h.textContent = t(c.holds ? "ankle.fig7.curve.holds" : "ankle.fig7.curve.not", {
      i, what: lambdaName(i - 1), trend: trendWord(c.trend), paper: trendWord(c.paper_trend),
      little: c.little_effect_claimed ? t("ankle.fig7.little") : "",
      span: c.span !== null ? t("ankle.fig7.span", { span: fmt(c.span, 4) }) : "" });
    h.className = c.holds ? "ok" : "warn";
    div.appendChild(h); box.appendChild(div);
    const cur = c.values.map((v, j) => (j === c.values.reduce((b, w, k) => Math.abs(w - lam[i - 1]) < Math.abs(c.values[b] - lam[i - 1]) ? k : b, 0) ? c.mean_index[j] : null));
    const u = new uPlot({ width: Math.max(240, div.clientWidth - 4), height: 180, scales: { x: { time: false } },
      series: [{ label: `λ${i}` }, { label: "k̄", stroke: "#2f6fb5", width: 2, points: { show: true } },
               { label: t("ankle.fig7.nearest"), stroke: "#c62828", width: 0, points: { show: true, size: 9, fill: "#c62828" } }],
      axes: [{ label: `λ${i}`, values: (u, vals) => vals.map((v) => fmt(v, decimals(vals))) },
             { label: "k̄", size: 60, values: (u, vals) => vals.map((v) => fmt(v, c.span !== null && c.span < 0.01 ? 4 : 3)) }] },
    [c.values, c.mean_index, cur], div);
    S.fig7.push(u);
  }
  const held = res.curves.filter((c) => c.holds).map((c) => `λ${c.lambda_index}`);
  const not = res.curves.filter((c) => !c.holds).map((c) => `λ${c.lambda_index}`);
  const list = (xs) => xs.join(t("common.comma").trim() === "," ? ", " : t("common.comma"));
  $("fig7-note").textContent = t("ankle.fig7.result", { psi: grid.n_psi, theta: grid.n_theta,
    held: held.length ? list(held) : t("ankle.fig7.none") }) +
    (not.length ? t("ankle.fig7.notfor", { not: list(not) }) : "") + " " + t("ankle.fig7.paper");
}

// ---------------------------------------------------------------- the platform views
const VIEWS = {
  "view-side": (p) => [p[0], p[2]],
  "view-front": (p) => [p[1], p[2]],
  "view-iso": (p) => {
    const az = 0.62, el = 0.38;
    return [-p[0] * Math.sin(az) + p[1] * Math.cos(az), p[2] * Math.cos(el) + (p[0] * Math.cos(az) + p[1] * Math.sin(az)) * Math.sin(el) * 0.5];
  },
};
function add(v, w, s = 1) { return [v[0] + s * w[0], v[1] + s * w[1], v[2] + s * w[2]]; }
function finite3(p) { return p && p.every((v) => v !== null && isFinite(v)); }
function footCorners(O, ax) { // the foot plate: 1.8 a1 each way along u, 0.7 a1 each way along v
  // (symmetric: seed 003 does not say which way along u the toes point)
  const u = ax[0], v = ax[1], w = ax[2], lift = add(O, w, 0.12);
  return [add(add(lift, u, 1.8), v, 0.7), add(add(lift, u, 1.8), v, -0.7), add(add(lift, u, -1.8), v, -0.7), add(add(lift, u, -1.8), v, 0.7)];
}
function viewBounds(project, geo) {
  let x0 = Infinity, x1 = -Infinity, y0 = Infinity, y1 = -Infinity;
  const take = (p) => { if (!finite3(p)) return; const [x, y] = project(p); x0 = Math.min(x0, x); x1 = Math.max(x1, x); y0 = Math.min(y0, y); y1 = Math.max(y1, y); };
  geo.B.forEach(take);
  const step = Math.max(1, Math.floor(geo.A.length / 60));
  for (let i = 0; i < geo.A.length; i += step) { geo.A[i].forEach(take); geo.P[i].forEach(take); if (finite3(geo.O[i])) footCorners(geo.O[i], geo.axes[i]).forEach(take); }
  take([0, 0, -0.6]);
  const pad = 0.6;
  return { x0: x0 - pad, x1: x1 + pad, y0: y0 - pad, y1: y1 + pad };
}
function el(tag, attrs, parent) {
  const e = document.createElementNS(SVGNS, tag);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  if (parent) parent.appendChild(e);
  return e;
}
let lastGood = 0;
function drawViews(rebound) {
  const res = S.result; if (!res || !res.geometry) return;
  const geo = res.geometry, i = Math.min(S.frame, geo.A.length - 1);
  let f = i;
  if (!finite3(geo.O[i])) f = lastGood < geo.A.length && finite3(geo.O[lastGood]) ? lastGood : geo.O.findIndex(finite3);
  else lastGood = i;
  for (const [id, project] of Object.entries(VIEWS)) {
    const svg = $(id);
    if (rebound || !svg.__b) svg.__b = viewBounds(project, geo);
    const b = svg.__b;
    svg.setAttribute("viewBox", `${b.x0} ${-b.y1} ${b.x1 - b.x0} ${b.y1 - b.y0}`);
    svg.setAttribute("preserveAspectRatio", "xMidYMid meet");
    svg.innerHTML = "";
    const g = el("g", { transform: "scale(1,-1)", "stroke-linejoin": "round" }, svg);
    const P = (p) => project(p);
    const line = (a, c, cls, w) => { const [x1, y1] = P(a), [x2, y2] = P(c); el("line", { x1, y1, x2, y2, class: cls, "stroke-width": w }, g); };
    const poly = (pts, cls) => el("polygon", { points: pts.map((p) => P(p).join(",")).join(" "), class: cls, "vector-effect": "non-scaling-stroke" }, g);
    const dot = (p, r) => { const [cx, cy] = P(p); el("circle", { cx, cy, r, class: "jnt", "stroke-width": 0.03 }, g); };
    // base plate and the sliders' rails
    poly(geo.B.map((p) => add(p, [0, 0, -0.05])), "base");
    for (const k of [1, 3]) line(add(geo.B[k], [0, 0, -0.3]), add(geo.B[k], [0, 0, 2.2]), "rail", 0.04);
    if (f < 0) continue;
    const A = geo.A[f], Pm = geo.P[f], O = geo.O[f], ax = geo.axes[f];
    line([0, 0, 0], O, "rail", 0.05); // the passive R-P-R limb (O to O')
    for (const k of [0, 1, 2, 3]) {
      const cls = k % 2 === 0 ? "limb rrr" : "limb pss";
      line(geo.B[k], Pm[k], cls, 0.16);
      line(Pm[k], A[k], cls + " dist", 0.09);
    }
    const bad = !res.samples.ok[i];
    poly([A[0], A[1], A[2], A[3]], "plate" + (bad ? " bad" : ""));
    poly(footCorners(O, ax), "foot");
    for (const k of [0, 1, 2, 3]) { dot(geo.B[k], 0.09); dot(Pm[k], 0.08); dot(A[k], 0.08); }
    line(O, add(O, ax[0], 1.3), "axis-u", 0.05); line(O, add(O, ax[1], 1.3), "axis-v", 0.05); line(O, add(O, ax[2], 1.3), "axis-w", 0.05);
    if (f !== i) {
      const [tx, ty] = P(add(O, [0, 0, 1.8]));
      const t = el("text", { x: tx, y: -ty, "font-size": 0.45, fill: "#c62828", "text-anchor": "middle", transform: "scale(1,-1)" }, g);
      t.textContent = tr("ankle.view.unreachable");
    }
  }
  const s = res.samples;
  const rNow = s.r ? ` · r ${fmt(s.r[i], 3)} a1 = ${fmt(s.r_mm[i], 0)} mm` : "";
  $("pose").textContent = `t ${fmt(s.t_s[i], 2)} s · θ ${fmt(s.theta_deg[i])}° · ψ ${fmt(s.psi_deg[i])}°${rNow} · k ${fmt(s.k[i], 3)}` +
    ` · α1 ${fmt(s.alpha1_deg[i])}° q2 ${fmt(s.q2[i], 3)} α3 ${fmt(s.alpha3_deg[i])}° q4 ${fmt(s.q4[i], 3)}` + (s.ok[i] ? "" : " · ");
  if (!s.ok[i]) $("pose").appendChild(Object.assign(document.createElement("span"), { className: "bad-mark", textContent: reasonAt(i) }));
}
function setFrame(i) {
  const res = S.result; if (!res) return;
  S.frame = Math.max(0, Math.min(res.samples.t_s.length - 1, i));
  $("seek").value = S.frame;
  drawViews(false); drawMap();
}
// The 3D view plays on the server's ankle player (POST /api/ankle/playback validates and
// streams the platform to /ankle-viewer/); the run bar shows it on every page, and the
// projections here follow its time while it plays this page's exercise.  An invalid
// exercise is not played in 3D: it is stepped through here, where it fails.
function near(a, b) {
  if (typeof a === "number" && typeof b === "number") return Math.abs(a - b) <= 1e-9 * (1 + Math.abs(a));
  if (Array.isArray(a) && Array.isArray(b)) return a.length === b.length && a.every((x, i) => near(x, b[i]));
  if (a && b && typeof a === "object" && typeof b === "object")
    return Object.keys(a).length === Object.keys(b).length && Object.keys(a).every((k) => near(a[k], b[k]));
  return a === b;
}
function runIsThis(st) {
  return isActive(st) && !!S.result && !!st.what && near(st.what.trajectory, S.result.trajectory);
}
function stopMine() {
  const st = S.run;
  if (S.myRun !== null && isActive(st) && st.run_id === S.myRun) control("ankle", "stop").catch(() => {});
}
function frameAt(t) {
  const ts = S.result.samples.t_s, t0 = ts[0];
  let lo = 0, hi = ts.length - 1;
  while (lo < hi) { const mid = (lo + hi + 1) >> 1; if (ts[mid] - t0 <= t + 1e-9) lo = mid; else hi = mid - 1; }
  return lo;
}
// draw the server's frame at most once per animation frame, and only when it changed (the
// live channel may bring states faster than this page draws on a slow machine)
let pendingFrame = null;
function follow(i) {
  if (i === S.frame && pendingFrame === null) return;
  const first = pendingFrame === null;
  pendingFrame = i;
  if (first) requestAnimationFrame(() => { const k = pendingFrame; pendingFrame = null; if (k !== S.frame) setFrame(k); });
}
function showPlayButton() {
  const st = S.run, mine = runIsThis(st);
  const resume = mine && (st.state === "paused" || st.state === "pausing");
  const pause = (mine && (st.state === "playing" || st.state === "seeking")) || S.playing;
  iconButton($("play"), pause ? "pause" : "play", t(pause ? "ankle.pause" : resume ? "ankle.resume" : "ankle.play"));
  $("play").disabled = mine && st.state === "stopping";
}
function setLocked(on) { // the exercise a moving platform plays is not edited under it
  if (S.locked === on) return;
  S.locked = on;
  for (const e of document.querySelectorAll("#design-form input, #design-form button, #exercise-form input, #exercise-form button"))
    e.disabled = on;
  $("lock-note").hidden = !on;
}
function onLive(msg, state) {
  const st = state.ankle;
  if (!st) return;
  S.run = st;
  if (S.myRun !== null && (!isActive(st) || st.run_id !== S.myRun)) S.myRun = null;
  const mine = runIsThis(st);
  setLocked(isMoving(st) && mine);
  if (mine && !S.playing && !S.seekDrag) follow(frameAt(st.t_s));
  const other = isActive(st) && !mine;
  $("run-note").hidden = !other;
  if (other) $("run-note").textContent = t("ankle.run.other", { what: describeRun(st) });
  $("seek").disabled = mine && isMoving(st);
  showPlayButton();
}
async function play() {
  const res = S.result; if (!res) return;
  const st = S.run;
  if (runIsThis(st)) {
    await control("ankle", st.state === "paused" || st.state === "pausing" ? "resume" : "pause").catch(() => {});
    return;
  }
  if (S.playing) { stop(); return; }
  const moving = !!(S.body && S.body.lift);
  $("play-note").textContent = tr(moving ? "ankle.play.note.lift" : "ankle.play.note");
  if (res.valid && S.body && !moving) {
    $("play-note").classList.remove("warn");
    if (isActive(st)) { status(tr("ankle.status.busy"), "bad"); return; }
    try {
      const r = await api("/api/ankle/playback", { ...S.body, include_geometry: false, speed: 1, loop: false });
      S.myRun = r.run_id; S.frame = 0;
      status(tr("ankle.status.playing"), "ok");
    } catch (e) { status(tr("ankle.status.play_failed", { why: e.message }), "bad"); } // e.message: the refusal's items from the catalogue
    return;
  }
  $("play-note").classList.add("warn"); // not valid: stepped through here only
  S.playing = true; showPlayButton();
  const t = res.samples.t_s, n = t.length;
  if (S.frame >= n - 1) S.frame = 0;
  const t0 = performance.now() / 1000 - (t[S.frame] - t[0]);
  const stepFn = () => {
    if (!S.playing) return;
    const now = performance.now() / 1000 - t0 + t[0];
    let i = S.frame; while (i < n - 1 && t[i + 1] <= now) i++;
    setFrame(i);
    if (i >= n - 1) { stop(); return; }
    S.raf = requestAnimationFrame(stepFn);
  };
  S.raf = requestAnimationFrame(stepFn);
}
function stop() { S.playing = false; if (S.raf) cancelAnimationFrame(S.raf); S.raf = null; showPlayButton(); }

// ---------------------------------------------------------------- wiring
function showKindTools() {
  for (const k of ["ellipse", "line", "freeform"]) $(`tools-${k}`).hidden = k !== kind();
  const sweep = liftKind() === "sweep";
  $("lift-constant").hidden = sweep; $("lift-sweep").hidden = !sweep;
  showLiftMm();
}
// the sweep's ends in mm at the page's a1, beside them
function showLiftMm() {
  const a1 = num("a1_mm");
  for (const id of ["lift-from", "lift-to"]) {
    const v = num(id);
    $(`${id}-mm`).textContent = v !== null && a1 !== null && isFinite(v * a1) ? t("ankle.lift.mm", { mm: fmt(v * a1, 0) }) : "";
  }
}
function start() {
  buildLambdaFields();
  $("table2").onclick = () => { TABLE2.forEach((v, i) => { $(`lambda-${i}`).value = v; }); onDesign(); };
  const onDesign = () => {
    updateMean(); S.mapKey = null; scheduleValidate();
    document.querySelectorAll("#fig7-plots .plot").forEach((d) => d.classList.add("stale"));
  };
  for (let i = 0; i < 6; i++) $(`lambda-${i}`).addEventListener("input", () => { clearTimeout(S.dTimer); S.dTimer = setTimeout(onDesign, 250); });
  document.querySelectorAll("#exercise-form input").forEach((e) => e.addEventListener("input", scheduleValidate));
  document.querySelectorAll('input[name="kind"]').forEach((e) => e.addEventListener("change", () => { showKindTools(); scheduleValidate(); }));
  document.querySelectorAll('input[name="lift-kind"]').forEach((e) => e.addEventListener("change", () => { showKindTools(); scheduleValidate(); }));
  for (const id of ["lift-from", "lift-to", "a1_mm"]) $(id).addEventListener("input", showLiftMm);
  const count = () => { $("ff-count").textContent = t("ankle.ff.count", { n: S.waypoints.length }); };
  count();
  $("ff-undo").onclick = () => { S.waypoints.pop(); count(); scheduleValidate(); drawMap(); };
  $("ff-clear").onclick = () => { S.waypoints = []; count(); S.result = null; renderResult(); drawMap(); };
  $("kmap").addEventListener("click", (ev) => {
    if (kind() !== "freeform" || !S.box || S.locked) return;
    const cv = $("kmap"), rect = cv.getBoundingClientRect();
    const g = mapGeom({ width: rect.width, height: rect.height });
    const [th, p] = g.inv(ev.clientX - rect.left, ev.clientY - rect.top);
    if (th < S.box.theta[0] || th > S.box.theta[1] || p < S.box.psi[0] || p > S.box.psi[1]) return;
    S.waypoints.push([th, p]);
    count();
    drawMap(); scheduleValidate();
  });
  $("r-reading").addEventListener("change", updateMean);
  $("lift-r").addEventListener("input", () => { if ($("r-reading").value === "fixed") { clearTimeout(S.rTimer); S.rTimer = setTimeout(updateMean, 250); } });
  $("fig7-run").onclick = updateFig7;
  $("play").onclick = play;
  iconButton($("play"), "play", t("ankle.play"));
  // the slider steps through the samples here; while the 3D view is paused on this
  // exercise, letting go moves the platform there along the path (a seek)
  $("seek").addEventListener("input", () => { stop(); S.seekDrag = runIsThis(S.run); setFrame(Number($("seek").value)); });
  $("seek").addEventListener("change", async () => {
    const was = S.seekDrag; S.seekDrag = false;
    if (!was || !S.result) return;
    const ts = S.result.samples.t_s[S.frame] - S.result.samples.t_s[0];
    try { await control("ankle", "seek", { t_s: ts }); $("seek-msg").textContent = ""; }
    catch (e) { $("seek-msg").textContent = "✗ " + e.message; }
  });
  live.on(onLive);
  let rt = null;
  window.addEventListener("resize", () => { clearTimeout(rt); rt = setTimeout(() => { drawMap(); if (S.result) renderPlots(); renderFig7(); }, 150); });
  showKindTools();
  // the 3D panel in the page's language: once the view opens, GET /ankle-viewer/?lang= asks the
  // scene to rebuild its GUI from the same catalogue (app/i18n.py); viser sends the change to
  // the frame.  (The frame's own address stays bare: viser's client opens its websocket at
  // the page's address, and a query there breaks it.)
  openViewer($("ankle-viewer"), "/ankle-viewer/", t("ankle.viewer.what"))
    .then((open) => open && fetch(`/ankle-viewer/?lang=${lang}`)).catch(() => {});
  updateMean().then(validate).then(() => updateFig7());
}
installRunBar(); start(); showServerWarnings();
