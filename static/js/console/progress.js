// Rehab Console: a patient's assessments and progress over time, in the records of the
// therapist page.  Follows the patient chosen in #patient-select (patients.js).
//  - assessments: add a ROM measurement, a lower-extremity Fugl-Meyer score or a scored
//    test; a ROM one shows the limits it proposes (clipped to the device, saying why) and
//    the workspace before and after; they apply only when "Accept" is pressed with a reason.
//  - progress: SVG plots of GET /api/patients/{id}/progress (axes with units).  Every
//    point carries data-date / data-value, and every plot its axis mapping (data-x0 ...),
//    so what is drawn can be read back and compared with what is stored.
//  - the progress report (PDF) over a date range, and the FHIR R4 export.
import { api, download } from "/static/js/lib/api.js";
import { ask } from "/static/js/lib/dom.js";
import { fmtDateTime, t } from "/static/js/lib/i18n.js";
"use strict";

const $ = (id) => document.getElementById(id);
const SVG = "http://www.w3.org/2000/svg";
const DAY = 86_400_000;
let patientId = null;
let seq = 0; // answers for an earlier patient are dropped

function el(tag, attrs = {}, text) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) if (v !== undefined && v !== null) e.setAttribute(k, v);
  if (text !== undefined) e.textContent = text;
  return e;
}
function sv(tag, attrs = {}, text) {
  const e = document.createElementNS(SVG, tag);
  for (const [k, v] of Object.entries(attrs)) if (v !== undefined && v !== null) e.setAttribute(k, String(v));
  if (text !== undefined) e.textContent = text;
  return e;
}
const fmt = (v, nd = 1) => (v === null || v === undefined ? "–" : Number(v).toFixed(nd));
// the engineers' names of the series stay in data-series (tests and exports read them);
// what the page shows comes from the catalogue (a scored test keeps the name it was given)
const EN_SERIES = new Set(["hip flexion", "hip extension", "knee flexion", "knee extension", "workspace area",
  "circle radius", "line length", "drawn path length", "sessions", "duration", "hip max", "knee max", "hip RMS",
  "knee RMS", "Fugl-Meyer LE"]);
const SERIES = (name) => (EN_SERIES.has(name) ? t(`prog.series.${name.replace(/ /g, "_")}`) : name);
const today = () => new Date().toISOString().slice(0, 10);
const dayMs = (iso) => Date.parse(iso + "T00:00:00Z");

// ---------------------------------------------------------------- plots
function niceTicks(lo, hi, n = 4, integer = false) {
  if (!(hi > lo)) { const d = Math.abs(lo) * 0.1 || 1; lo -= d; hi += d; }
  const raw = (hi - lo) / n, mag = 10 ** Math.floor(Math.log10(raw));
  let step = [1, 2, 2.5, 5, 10].map((m) => m * mag).find((s) => s >= raw);
  if (integer) step = Math.max(1, Math.ceil(step));
  const t0 = Math.floor(lo / step) * step, t1 = Math.ceil(hi / step) * step;
  const ticks = [];
  for (let t = t0; t <= t1 + step / 2; t += step) ticks.push(Number(t.toPrecision(12)));
  return ticks;
}

const COLOURS = ["#1f5fa8", "#c0392b", "#2e7d32", "#8e44ad"];
const SHAPES = ["circle", "square", "diamond", "triangle"];

// series: [{name, points: [{date, value, id?}]}]
function plot(id, title, unit, series, opts = {}) {
  const W = 360, H = 210, L = 52, R = 14, T = 24, B = 44;
  const all = series.flatMap((s) => s.points);
  const fig = el("figure", { class: "prog-plot", id, "data-points": String(all.length) });
  fig.append(el("figcaption", {}, `${title} (${unit})`));
  if (!all.length) { fig.append(el("p", { class: "note" }, t("prog.nothing"))); return fig; }
  let x0 = Math.min(...all.map((p) => dayMs(p.date))), x1 = Math.max(...all.map((p) => dayMs(p.date)));
  if (x1 - x0 < DAY) { x0 -= DAY; x1 += DAY; }
  const vals = all.map((p) => p.value);
  const yt = niceTicks(Math.min(opts.min ?? Infinity, ...vals), Math.max(opts.max ?? -Infinity, ...vals), 4, opts.integer);
  const y0 = yt[0], y1 = yt[yt.length - 1];
  const px = (t) => L + ((t - x0) / (x1 - x0)) * (W - L - R);
  const py = (v) => H - B - ((v - y0) / (y1 - y0)) * (H - T - B);
  const svg = sv("svg", {
    viewBox: `0 0 ${W} ${H}`, role: "img", "aria-label": t("prog.plot.aria", { title, unit }),
    "data-x0": x0, "data-x1": x1, "data-y0": y0, "data-y1": y1,
    "data-left": L, "data-right": W - R, "data-top": T, "data-bottom": H - B,
  });
  // axes, grid, ticks
  for (const t of yt) {
    const y = py(t).toFixed(2);
    svg.append(sv("line", { x1: L, x2: W - R, y1: y, y2: y, class: "grid" }));
    svg.append(sv("text", { x: L - 4, y: Number(y) + 4, "text-anchor": "end", class: "tick" }, String(t)));
  }
  svg.append(sv("line", { x1: L, x2: L, y1: T, y2: H - B, class: "axis" }));
  svg.append(sv("line", { x1: L, x2: W - R, y1: H - B, y2: H - B, class: "axis" }));
  const dates = [...new Set(all.map((p) => p.date))].sort();
  const shown = dates.length <= 3 ? dates : [dates[0], dates[Math.floor(dates.length / 2)], dates[dates.length - 1]];
  for (const d of shown) {
    const x = px(dayMs(d)), far = x > W - R - 40; // the last label ends at the axis's end
    svg.append(sv("line", { x1: x.toFixed(2), x2: x.toFixed(2), y1: H - B, y2: H - B + 4, class: "axis" }));
    svg.append(sv("text", { x: (far ? W - 2 : x).toFixed(2), y: H - B + 16, "text-anchor": far ? "end" : "middle", class: "tick" }, d));
  }
  svg.append(sv("text", { x: (L + W - R) / 2, y: H - 6, "text-anchor": "middle", class: "label" }, t("prog.axis.date")));
  svg.append(sv("text", { x: 12, y: (T + H - B) / 2, "text-anchor": "middle", class: "label",
    transform: `rotate(-90 12 ${(T + H - B) / 2})` }, unit));
  // series: a line through the points, each point a marker with its numbers
  series.forEach((s, i) => {
    if (!s.points.length) return;
    const colour = COLOURS[i % COLOURS.length];
    const pts = [...s.points].sort((a, b) => dayMs(a.date) - dayMs(b.date));
    if (pts.length > 1) {
      svg.append(sv("polyline", { points: pts.map((p) => `${px(dayMs(p.date)).toFixed(2)},${py(p.value).toFixed(2)}`).join(" "),
        fill: "none", stroke: colour, "stroke-width": 1.5, class: "series-line" }));
    }
    for (const p of pts) {
      const cx = px(dayMs(p.date)), cy = py(p.value);
      const m = marker(SHAPES[i % SHAPES.length], cx, cy, colour);
      m.setAttribute("class", "pt");
      m.setAttribute("data-series", s.name);
      m.setAttribute("data-date", p.date);
      m.setAttribute("data-value", String(p.value));
      m.setAttribute("data-cx", cx.toFixed(3));
      m.setAttribute("data-cy", cy.toFixed(3));
      if (p.id !== undefined) m.setAttribute("data-id", String(p.id));
      m.append(sv("title", {}, `${SERIES(s.name)} ${p.date}: ${Number(p.value).toPrecision(4)} ${unit}`));
      svg.append(m);
    }
  });
  fig.append(svg);
  const legend = el("ul", { class: "prog-legend" });
  series.forEach((s, i) => {
    if (!s.points.length) return;
    const li = el("li");
    const key = sv("svg", { viewBox: "0 0 12 12", width: 12, height: 12, "aria-hidden": "true" });
    key.append(marker(SHAPES[i % SHAPES.length], 6, 6, COLOURS[i % COLOURS.length]));
    li.append(key, document.createTextNode(" " + SERIES(s.name)));
    legend.append(li);
  });
  fig.append(legend);
  return fig;
}

function marker(shape, x, y, colour) {
  const r = 4;
  if (shape === "square") return sv("rect", { x: (x - r).toFixed(2), y: (y - r).toFixed(2), width: 2 * r, height: 2 * r, fill: colour });
  if (shape === "diamond") return sv("polygon", { points: `${x},${y - r - 1} ${x + r + 1},${y} ${x},${y + r + 1} ${x - r - 1},${y}`, fill: colour });
  if (shape === "triangle") return sv("polygon", { points: `${x},${y - r - 1} ${x + r + 1},${y + r} ${x - r - 1},${y + r}`, fill: colour });
  return sv("circle", { cx: x.toFixed(2), cy: y.toFixed(2), r, fill: colour });
}

function drawProgress(pr) {
  const box = $("progress-plots");
  box.replaceChildren();
  const rd = (k) => pr.rom.filter((r) => r.readings[k] !== undefined && r.readings[k] !== null)
    .map((r) => ({ date: r.date, value: r.readings[k], id: r.assessment_id }));
  box.append(plot("plot-rom", t("prog.title.rom"), "deg", [
    { name: "hip flexion", points: rd("hip_flexion_deg") },
    { name: "hip extension", points: rd("hip_extension_deg") },
    { name: "knee flexion", points: rd("knee_flexion_deg") },
    { name: "knee extension", points: rd("knee_extension_deg") },
  ]));
  box.append(plot("plot-area", t("prog.title.area"), "cm²", [
    { name: "workspace area", points: pr.rom.filter((r) => r.workspace_area_mm2 !== null)
      .map((r) => ({ date: r.date, value: r.workspace_area_mm2 / 100, id: r.assessment_id })) },
  ], { min: 0 }));
  const ex = (m) => pr.exercises.filter((e) => e.measure === m).map((e) => ({ date: e.date, value: e.size_mm, id: e.session_id }));
  box.append(plot("plot-exercise", t("prog.title.exercise"), "mm", [
    { name: "circle radius", points: ex("radius") }, { name: "line length", points: ex("length") },
    { name: "drawn path length", points: ex("path length") },
  ], { min: 0 }));
  box.append(plot("plot-sessions", t("prog.title.sessions"), t("prog.unit.count"), [
    { name: "sessions", points: pr.sessions.map((s) => ({ date: s.date, value: s.count })) },
  ], { min: 0, integer: true }));
  box.append(plot("plot-duration", t("prog.title.duration"), "min", [
    { name: "duration", points: pr.sessions.map((s) => ({ date: s.date, value: s.duration_s / 60 })) },
  ], { min: 0 }));
  const track = (k) => pr.tracking.filter((t) => t[k] !== undefined && t[k] !== null).map((t) => ({ date: t.date, value: t[k], id: t.session_id }));
  box.append(plot("plot-tracking", t("prog.title.tracking"), "deg", [
    { name: "hip max", points: track("hip_max_abs_deg") }, { name: "knee max", points: track("knee_max_abs_deg") },
    { name: "hip RMS", points: track("hip_rms_deg") }, { name: "knee RMS", points: track("knee_rms_deg") },
  ], { min: 0 }));
  box.append(plot("plot-fm", t("prog.title.fm"), t("prog.unit.of34"), [
    { name: "Fugl-Meyer LE", points: pr.scores.filter((s) => s.kind === "fugl-meyer-le").map((s) => ({ date: s.date, value: s.score, id: s.assessment_id })) },
  ], { min: 0, max: 34 }));
  const tests = pr.scores.filter((s) => s.kind === "scored-test");
  box.append(plot("plot-tests", t("prog.title.tests"), t("prog.unit.pct"),
    [...new Set(tests.map((t) => t.name))].map((name) => ({
      name, points: tests.filter((t) => t.name === name).map((t) => ({ date: t.date, value: 100 * t.score / t.max, id: t.assessment_id })) })),
    { min: 0, max: 100 }));
}

// ---------------------------------------------------------------- assessments
const KIND_NAMES = { rom: t("prog.kind.rom"), "fugl-meyer-le": t("prog.kind.fm"), "scored-test": t("prog.kind.test") };
const ROM_READINGS = [["hip_flexion_deg", t("prog.rom.hip_flexion")], ["hip_extension_deg", t("prog.rom.hip_extension")],
  ["knee_flexion_deg", t("prog.rom.knee_flexion")], ["knee_extension_deg", t("prog.rom.knee_extension")]];

function describeValues(a) {
  const v = a.values;
  if (a.kind === "rom") {
    return ROM_READINGS.filter(([k]) => v[k] !== undefined).map(([k, n]) => `${n} ${fmt(v[k])}°`).join(t("prog.list.sep")) + ` (${t(`prog.source.${v.source}`)})`;
  }
  if (a.kind === "fugl-meyer-le") return t("prog.fm.of34", { score: v.score });
  return t("prog.test.of", { name: v.name, score: fmt(v.score, 1), max: fmt(v.max, 1) });
}

function proposalBox(a) {
  const p = a.proposal, box = el("div", { class: "proposal", "data-assessment": String(a.id) });
  const lim = (o, j) => `${fmt(o[j + "_min_deg"])} … ${fmt(o[j + "_max_deg"])}°`;
  const tbl = el("table", { class: "proposal-limits" });
  const head = el("thead"), hr = el("tr");
  hr.append(el("th"), el("th", {}, t("prog.now")), el("th", {}, t("prog.proposed")));
  head.append(hr); tbl.append(head);
  const tb = el("tbody");
  for (const j of ["hip", "knee"]) {
    const tr = el("tr");
    tr.append(el("th", {}, t(`joint.${j}`)), el("td", {}, lim(p.before, j)), el("td", { class: "after", "data-joint": j }, lim(p.after, j)));
    tb.append(tr);
  }
  const area = el("tr");
  const a0 = p.workspace_before.area_mm2 / 100, a1 = p.workspace_after ? p.workspace_after.area_mm2 / 100 : null;
  area.append(el("th", {}, t("prog.workspace")), el("td", {}, `${fmt(a0, 0)} cm²`),
    el("td", { class: "after" }, a1 === null ? t("prog.none") : `${fmt(a1, 0)} cm² (${a1 >= a0 ? "+" : ""}${fmt(100 * (a1 - a0) / a0, 0)} %)`));
  tb.append(area);
  tbl.append(tb);
  box.append(tbl);
  for (const c of p.clipped) box.append(el("p", { class: "note warn-text clipped" }, t("prog.clipped.detail", { reading: t(`prog.reading.${c.reading}`), measured: fmt(c.measured_deg), limit: t(`prog.limit.${c.field}`), proposed: fmt(c.proposed_deg), allowed: c.allowed })));
  for (const pr of p.problems) box.append(el("p", { class: "note bad-text" }, "✗ " + pr));
  const shape = el("div", { class: "proposal-shape" });
  box.append(shape);
  if (p.workspace_after) drawOutlines(shape, p).catch(() => shape.replaceChildren());
  if (a.accepted_at) {
    box.append(el("p", { class: "note ok-text" }, t("prog.accepted", { when: fmtDateTime(a.accepted_at), who: a.accepted_by, reason: a.accept_reason || "" })));
  } else if (p.acceptable) {
    const id = `accept-reason-${a.id}`;
    const row = el("div", { class: "accept-row" });
    row.append(el("label", { for: id }, t("prog.reason")), el("input", { id, maxlength: "2000", placeholder: t("prog.reason.placeholder") }));
    const b = el("button", { type: "button", class: "accept", "data-assessment": String(a.id) }, t("prog.accept"));
    b.addEventListener("click", () => accept(a.id, $(id).value));
    row.append(b);
    box.append(row);
  }
  return box;
}

// the workspace before (grey) and with the proposed limits (blue), from POST /api/workspace
async function drawOutlines(box, p) {
  const pat = await api(`/api/patients/${patientId}`);
  const legAfter = { ...pat.leg, ...p.after };
  const [w0, w1] = await Promise.all([api("/api/workspace", { leg: pat.leg, device: pat.device }),
    api("/api/workspace", { leg: legAfter, device: pat.device })]);
  const pts = [...w0.outline_mm, ...w1.outline_mm];
  const xs = pts.map((q) => q[0]), ys = pts.map((q) => q[1]);
  const xmin = Math.min(...xs), xmax = Math.max(...xs), ymin = Math.min(...ys), ymax = Math.max(...ys);
  const W = 220, H = 180, pad = 8, s = Math.min((W - 2 * pad) / (xmax - xmin), (H - 2 * pad) / (ymax - ymin));
  const toPx = (q) => `${(pad + (q[0] - xmin) * s).toFixed(1)},${(H - pad - (q[1] - ymin) * s).toFixed(1)}`;
  const svg = sv("svg", { viewBox: `0 0 ${W} ${H}`, role: "img", "aria-label": t("prog.outlines") });
  svg.append(sv("polygon", { points: w0.outline_mm.map(toPx).join(" "), fill: "#ccc", "fill-opacity": 0.5, stroke: "#777" }));
  svg.append(sv("polygon", { points: w1.outline_mm.map(toPx).join(" "), fill: "#1f5fa8", "fill-opacity": 0.35, stroke: "#1f5fa8", class: "ws-after" }));
  box.replaceChildren(svg, el("p", { class: "note" }, t("prog.outlines")));
}

function showAssessments(list) {
  const box = $("assessments-list");
  box.replaceChildren();
  if (!list.length) { box.append(el("p", { class: "note" }, t("prog.no_assessments"))); return; }
  const ul = el("ul", { class: "assessments" });
  for (const a of [...list].reverse()) {
    const li = el("li", { "data-assessment": String(a.id), "data-kind": a.kind });
    const head = el("p");
    head.append(el("b", {}, `${a.date} · ${KIND_NAMES[a.kind] || a.kind}`), document.createTextNode(" — " + describeValues(a)));
    const del = el("button", { type: "button", class: "delete" }, t("prog.delete"));
    del.addEventListener("click", () => removeAssessment(a));
    head.append(" ", del);
    li.append(head);
    if (a.notes) li.append(el("p", { class: "note" }, a.notes));
    if (a.proposal) li.append(proposalBox(a));
    ul.append(li);
  }
  box.append(ul);
}

function formValues(kind) {
  const num = (id) => { const t = $(id).value.trim(); return t === "" ? undefined : Number(t); };
  if (kind === "rom") {
    const v = { source: $("as-source").value };
    for (const [k] of ROM_READINGS) { const x = num("as-" + k); if (x !== undefined) v[k] = x; }
    return v;
  }
  if (kind === "fugl-meyer-le") return { score: num("as-fm") };
  return { name: $("as-test-name").value.trim(), score: num("as-test-score"), max: num("as-test-max") };
}

async function addAssessment() {
  const kind = $("as-kind").value, msg = $("assess-msg");
  msg.textContent = "";
  try {
    const body = { date: $("as-date").value, kind, values: formValues(kind) };
    const notes = $("as-notes").value.trim();
    if (notes) body.notes = notes;
    const a = await api(`/api/patients/${patientId}/assessments`, body);
    msg.textContent = a.proposal ? t("prog.saved.proposal") : t("prog.saved");
    await refresh();
  } catch (e) { msg.textContent = "✗ " + e.message; }
}

async function accept(id, reason) {
  const msg = $("assess-msg");
  if (!reason.trim()) { msg.textContent = t("prog.reason.needed"); return; }
  try {
    await api(`/api/patients/${patientId}/assessments/${id}/accept`, { reason });
    msg.textContent = t("prog.applied");
    const sel = $("patient-select"); // the form and plans reload with the new limits
    if (sel) sel.dispatchEvent(new Event("change"));
    await refresh();
  } catch (e) { msg.textContent = "✗ " + e.message; }
}

async function removeAssessment(a) {
  const sure = await ask({ title: t("prog.delete.title"), text: t("prog.delete.confirm", { kind: KIND_NAMES[a.kind] || a.kind, date: a.date }),
    ok: t("prog.delete"), danger: true });
  if (!sure) return;
  try { await api(`/api/patients/${patientId}/assessments/${a.id}`, undefined, "DELETE"); await refresh(); }
  catch (e) { $("assess-msg").textContent = "✗ " + e.message; }
}

function kindFields() {
  const kind = $("as-kind").value;
  for (const k of ["rom", "fugl-meyer-le", "scored-test"]) $(`as-fields-${k}`).hidden = k !== kind;
}

// ---------------------------------------------------------------- the panel
function render(panel) {
  panel.replaceChildren();
  panel.append(el("h2", { id: "h-progress" }, t("prog.heading")));
  const form = el("div", { class: "assess-form", id: "assess-form" });
  form.innerHTML = `
    <div class="field"><label for="as-date">${t("prog.form.date")}</label><input id="as-date" type="date"></div>
    <div class="field"><label for="as-kind">${t("prog.form.kind")}</label><select id="as-kind">
      <option value="rom">${t("prog.kind.rom")}</option><option value="fugl-meyer-le">${t("prog.form.fm_option")}</option>
      <option value="scored-test">${t("prog.kind.test")}</option></select></div>
    <fieldset id="as-fields-rom"><legend>${t("prog.kind.rom")} <span class="unit">${t("prog.form.neutral_zero")}</span></legend>
      <div class="field"><label for="as-source">${t("prog.form.source")}</label><select id="as-source">
        <option value="goniometer">${t("prog.source.goniometer")}</option><option value="device">${t("prog.source.device")}</option></select></div>
      ${ROM_READINGS.map(([k, n]) => `<div class="field"><label for="as-${k}">${n} <span class="unit">deg</span></label>
        <input id="as-${k}" type="text" inputmode="decimal" spellcheck="false"></div>`).join("")}
      <p class="note">${t("prog.form.sign_note")}</p>
    </fieldset>
    <fieldset id="as-fields-fugl-meyer-le" hidden><legend>${t("prog.form.fm_legend")}</legend>
      <div class="field"><label for="as-fm">${t("prog.form.score")} <span class="unit">0–34</span></label><input id="as-fm" type="text" inputmode="numeric"></div>
    </fieldset>
    <fieldset id="as-fields-scored-test" hidden><legend>${t("prog.kind.test")}</legend>
      <div class="field"><label for="as-test-name">${t("prog.form.test")}</label><input id="as-test-name" maxlength="100" placeholder="${t("prog.form.test_placeholder")}"></div>
      <div class="field"><label for="as-test-score">${t("prog.form.score")}</label><input id="as-test-score" type="text" inputmode="decimal"></div>
      <div class="field"><label for="as-test-max">${t("prog.form.max")}</label><input id="as-test-max" type="text" inputmode="decimal"></div>
    </fieldset>
    <div class="field"><label for="as-notes">${t("prog.form.notes")}</label><input id="as-notes" maxlength="2000"></div>
    <div class="btns"><button type="button" id="as-add">${t("prog.form.add")}</button></div>
    <p id="assess-msg" class="note" role="status"></p>`;
  panel.append(form, el("h3", {}, t("prog.assessments")), el("div", { id: "assessments-list" }));
  const rep = el("div", { class: "progress-range" });
  rep.innerHTML = `<h3>${t("prog.progress")}</h3>
    <div class="btns"><label>${t("prog.from")} <input id="prog-from" type="date"></label><label>${t("prog.to")} <input id="prog-to" type="date"></label>
    <button type="button" id="prog-show">${t("prog.show")}</button>
    <button type="button" id="prog-report">${t("prog.report")}</button>
    <button type="button" id="prog-fhir">${t("prog.fhir")}</button></div>
    <p id="prog-msg" class="note" role="status"></p>`;
  panel.append(rep, el("div", { id: "progress-plots", class: "progress-plots" }));
  $("as-date").value = today();
  $("as-kind").addEventListener("change", kindFields);
  $("as-add").addEventListener("click", addAssessment);
  $("prog-show").addEventListener("click", () => refresh());
  $("prog-report").addEventListener("click", () => download(`/api/patients/${patientId}/report.pdf${rangeQuery()}`, `progress-${patientId}.pdf`)
    .catch((e) => { $("prog-msg").textContent = "✗ " + e.message; }));
  $("prog-fhir").addEventListener("click", () => download(`/api/patients/${patientId}/fhir`, `patient-${patientId}-fhir.json`)
    .catch((e) => { $("prog-msg").textContent = "✗ " + e.message; }));
}

function rangeQuery() {
  const q = new URLSearchParams();
  if ($("prog-from").value) q.set("from", $("prog-from").value);
  if ($("prog-to").value) q.set("to", $("prog-to").value);
  const s = q.toString();
  return s ? "?" + s : "";
}

async function refresh() {
  const panel = $("progress-panel");
  if (!patientId) { panel.hidden = true; return; }
  const mine = ++seq;
  try {
    const [list, pr] = await Promise.all([api(`/api/patients/${patientId}/assessments`),
      api(`/api/patients/${patientId}/progress${rangeQuery()}`)]);
    if (mine !== seq) return;
    panel.hidden = false;
    $("prog-msg").textContent = "";
    showAssessments(list);
    drawProgress(pr);
    panel.dataset.patient = String(patientId);
    panel.dataset.ready = String(mine);
  } catch (e) { if (mine === seq) $("prog-msg").textContent = "✗ " + e.message; }
}

function init() {
  const panel = $("progress-panel");
  if (!panel) return;
  render(panel);
  document.addEventListener("change", (ev) => {
    if (ev.target && ev.target.id === "patient-select") {
      patientId = ev.target.value ? Number(ev.target.value) : null;
      refresh();
    }
  });
}

init();
