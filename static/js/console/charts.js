// Rehab Console, the console (index.html): the verdict's plots (uPlot): angles, speeds,
// accelerations, torques, the ankle and the screws against their limits, each failed check
// banded where it fails.
"use strict";
import { has, t } from "/static/js/lib/i18n.js";
import { ankleRange } from "/static/js/console/exercise.js";
import { $, S } from "/static/js/console/state.js";
import { CHECK_LABELS, failLine, QUANTITY, worstViolation } from "/static/js/console/verdict.js";
const tr = t; // where `t` names a time or a text element

export function renderPlots(v) {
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
