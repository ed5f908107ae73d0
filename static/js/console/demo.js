// Rehab Console: the built-in demonstrations in the console.  "Load into the console" puts
// the chosen demonstration's leg, device and trajectory in the form and validates it (the
// plots "Over time" then show it, from the validator); seed 000's cycling exercise also
// shows its Figs. 11-12 as published (GET /api/demos/{id}/figures: the joint angles and
// rates and the lead-screw displacements and velocities, computed by robot/escm/).
"use strict";
import { api, apiOnce } from "/static/js/lib/api.js";
import { withUplot } from "/static/js/lib/dom.js";
import { fmt, lang, t } from "/static/js/lib/i18n.js";
import { validateNow } from "/static/js/console/checks.js";
import { loadLeg } from "/static/js/console/form.js";
import { loadTrajectory, refresh } from "/static/js/console/workspace.js";
import { S } from "/static/js/console/state.js";

const $ = (id) => document.getElementById(id);
const D = { demos: [], plots: [], figures: null };
window.__demo = D;

function title(d) {
  if (lang === "en" || !d.trajectory) return d.title;
  if (!d.subject) return t("run.demo_cycling", { r: fmt(d.trajectory.radius_mm, 0), period: fmt(d.trajectory.period_s, 0), cycles: d.trajectory.cycles });
  return t("run.demo_title", { n: d.subject.number, r: fmt(d.trajectory.radius_mm, 0), period: fmt(d.trajectory.period_s, 0) });
}

async function loadDemo() {
  const d = D.demos.find((x) => x.id === $("run-demo").value);
  if (!d || S.locked) return; // nothing is loaded over what moves
  $("run-msg").textContent = "";
  loadLeg({ ...d.leg, device: d.device });
  loadTrajectory(d.trajectory, { margin_deg: 0 }); // as published: no margin inside the ROM
  await refresh();
  await validateNow();
  $("run-msg").textContent = t("run.demo_loaded", { title: title(d) });
  if (d.figures) await showFigures(d); else hideFigures();
}

function hideFigures() {
  for (const p of D.plots) p.destroy();
  D.plots = []; D.figures = null;
  $("figs").replaceChildren(); $("figs-panel").hidden = true;
}

async function showFigures(d) {
  const f = await api(d.figures);
  await withUplot();
  hideFigures();
  D.figures = f;
  $("figs-panel").hidden = false;
  const c = d.circle || {};
  $("figs-note").textContent = t("figs.note", { r: fmt(f.radius_mm, 0), x: fmt(f.center_mm[0], 0), y: fmt(f.center_mm[1], 0),
    max: fmt(c.max_radius_mm, 1), ramp: fmt(d.trajectory.ramp_s, 0) });
  const g = f.ranges, amax = (r) => fmt(Math.max(Math.abs(r[0]), Math.abs(r[1])), 1);
  $("figs-ranges").textContent = t("figs.ranges", { h0: fmt(g.hip_deg[0], 1), h1: fmt(g.hip_deg[1], 1), k0: fmt(g.knee_deg[0], 1), k1: fmt(g.knee_deg[1], 1),
    s0: fmt(g.hip_screw_mm[0], 1), s1: fmt(g.hip_screw_mm[1], 1), q0: fmt(g.knee_screw_mm[0], 1), q1: fmt(g.knee_screw_mm[1], 1),
    hd: amax(g.hip_dps), kd: amax(g.knee_dps), sv: amax(g.hip_screw_mm_s), qv: amax(g.knee_screw_mm_s),
    ql0: fmt(f.limits.knee_screw_mm[0], 0), ql1: fmt(f.limits.knee_screw_mm[1], 0) });
  const box = $("figs"), ts = f.t_s, flat = (x) => ts.map(() => x), L = f.limits;
  const HIP = "#2f6fb5", KNEE = "#6b4ea2", S1 = "#0f8a5f", S2 = "#a86200";
  const dash = (label, stroke) => ({ label, stroke, dash: [4, 4] });
  const mk = (key, series, data, unit) => {
    const div = document.createElement("div"); div.className = "plot"; div.dataset.plot = key;
    const h = document.createElement("h3"); h.textContent = t(key); div.appendChild(h); box.appendChild(div);
    const width = Math.max(280, div.clientWidth - 4);
    D.plots.push(new uPlot({ width, height: 220, series: [{ label: t("plot.t") }, ...series],
      axes: [{ label: t("plot.t") }, { label: unit }], scales: { x: { time: false } } }, [ts, ...data], div));
  };
  mk("figs.angles", [{ label: t("plot.hip", { unit: "deg" }), stroke: HIP, width: 2 }, { label: t("plot.knee", { unit: "deg" }), stroke: KNEE, width: 2 },
    dash(t("plot.hip_max"), "rgba(47,111,181,.6)"), dash(t("plot.hip_min"), "rgba(47,111,181,.6)"),
    dash(t("plot.knee_max"), "rgba(107,78,162,.6)"), dash(t("plot.knee_min"), "rgba(107,78,162,.6)")],
  [f.hip_deg, f.knee_deg, flat(L.hip_deg[1]), flat(L.hip_deg[0]), flat(L.knee_deg[1]), flat(L.knee_deg[0])], "deg");
  mk("figs.screws", [{ label: t("plot.hip_screw", { unit: "mm" }), stroke: S1, width: 2 }, { label: t("plot.knee_screw_len"), stroke: S2, width: 2 },
    dash(t("figs.limit"), "rgba(168,98,0,.6)"), dash(t("figs.limit"), "rgba(168,98,0,.6)")],
  [f.hip_screw_mm, f.knee_screw_mm, flat(L.knee_screw_mm[1]), flat(L.knee_screw_mm[0])], "mm");
  mk("figs.rates", [{ label: t("plot.hip", { unit: "deg/s" }), stroke: HIP, width: 2 }, { label: t("plot.knee", { unit: "deg/s" }), stroke: KNEE, width: 2 }],
    [f.hip_dps, f.knee_dps], "deg/s");
  mk("figs.screw_speeds", [{ label: t("plot.hip_screw", { unit: "mm/s" }), stroke: S1, width: 2 }, { label: t("plot.knee_screw", { unit: "mm/s" }), stroke: S2, width: 2 }],
    [f.hip_screw_mm_s, f.knee_screw_mm_s], "mm/s");
}

// the figures follow the page's width (a phone turned, a window resized)
function resize() {
  for (const u of D.plots) { const div = u.root.parentElement; u.setSize({ width: Math.max(280, div.clientWidth - 4), height: 220 }); }
}

async function init() {
  try { D.demos = await apiOnce("/api/demos"); } catch { D.demos = []; }
  window.addEventListener("resize", resize);
  $("run-demo-load").addEventListener("click", () => loadDemo().catch((e) => { $("run-msg").textContent = "✗ " + e.message; }));
}
init();
