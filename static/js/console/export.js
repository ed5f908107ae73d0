// Rehab Console, the console (index.html): the verdict's samples as CSV or JSON, named and
// headed by patient, device and date.
"use strict";
import { $, S } from "/static/js/console/state.js";

// exports are named by the patient's code (or "demo"), the device and the date, and open
// with a header: patient code, device, leg, limits in force and the verdict
function exportName(ext) {
  const d = new Date(), day = `${d.getFullYear()}-${String(d.getMonth() + 1).padStart(2, "0")}-${String(d.getDate()).padStart(2, "0")}`;
  const code = String(S.patientCode || "demo").replace(/[^A-Za-z0-9_.-]/g, "_");
  return `${code}_${S.device.id}_${day}.${ext}`;
}
function exportHeader() {
  const v = S.validation, failed = v.checks.filter((c) => !c.ok && c.severity === "error").map((c) => c.name);
  return { patient_code: S.patientCode || null, device: S.device.id, leg: S.leg,
    limits: v.limits, trajectory: S.validatedTrajectory,
    verdict: v.valid ? "safe" : `unsafe: ${failed.join(", ")}`, exported_at: new Date().toISOString() };
}
function download(name, text, type) {
  const a = document.createElement("a");
  a.href = URL.createObjectURL(new Blob([text], { type })); a.download = name; a.click();
  setTimeout(() => URL.revokeObjectURL(a.href), 1000);
}
// every series of the samples, as the JSON holds them (points as x_mm, y_mm; violating as 0/1)
function exportCsv() {
  const s = S.validation.samples, cols = [];
  for (const [k, col] of Object.entries(s)) {
    if (!Array.isArray(col) || col.length !== s.t_s.length) continue;
    if (k === "points_mm") cols.push(["x_mm", col.map((p) => p[0])], ["y_mm", col.map((p) => p[1])]);
    else if (k === "violating") cols.push([k, col.map((b) => (b ? 1 : 0))]);
    else cols.push([k, col]);
  }
  const h = exportHeader();
  const head = Object.entries(h).map(([k, v]) => `# ${k}: ${typeof v === "string" || v === null ? v ?? "" : JSON.stringify(v)}`);
  const lines = [...head, cols.map((c) => c[0]).join(",")];
  for (let i = 0; i < s.t_s.length; i++) lines.push(cols.map((c) => c[1][i] === null ? "" : +Number(c[1][i]).toPrecision(10)).join(","));
  download(exportName("csv"), lines.join("\n") + "\n", "text/csv");
}
function exportJson() {
  download(exportName("json"), JSON.stringify({ header: exportHeader(), device: S.device.id, leg: S.leg, trajectory: S.validatedTrajectory, validation: S.validation }, null, 1), "application/json");
}
// the export buttons
export function installExport() {
  $("export-csv").addEventListener("click", exportCsv);
  $("export-json").addEventListener("click", exportJson);
}
