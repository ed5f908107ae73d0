// Rehab Console, the console (index.html): Validate and Fastest safe: the request, the
// verdict banner and the checklist.
"use strict";
import { api } from "/static/js/lib/api.js";
import { sayCode, withUplot } from "/static/js/lib/dom.js";
import { fmt, lang, t } from "/static/js/lib/i18n.js";
import { plainError } from "/static/js/lib/messages.js";
import { renderPlots } from "/static/js/console/charts.js";
import { ankleSpec, currentTrajectory, cyclesOk, invalidate, timeError } from "/static/js/console/exercise.js";
import { limitsOk, placeLimitErrors } from "/static/js/console/form.js";
import { drawAll } from "/static/js/console/plot.js";
import { $, S, status } from "/static/js/console/state.js";
import { CHECK_LABELS, CHECK_TECH, checkDetail, failLine, headroomUsed } from "/static/js/console/verdict.js";
const tr = t; // where `t` names a time or a text element

function renderChecklist(v) {
  const ul = $("checklist"); ul.innerHTML = "";
  for (const c of v.checks) {
    const li = document.createElement("li");
    const cls = !c.applicable ? "na" : c.ok ? "ok" : c.severity === "warning" ? "warn" : "bad";
    li.className = cls; li.dataset.check = c.name;
    const icon = { ok: "✓", bad: "✗", warn: "⚠", na: "–" }[cls];
    const word = t(`console.check.${cls}`);
    let worst = (c.worst !== null && c.limit !== null) ? t("console.check.worst", { worst: fmt(c.worst, 1), limit: fmt(c.limit, 1), unit: c.unit }) : "";
    const used = headroomUsed(c);
    if (c.ok && used) worst = ` · ${used}`;

    if ((c.name === "workspace" || c.name === "ankle_range") && c.worst !== null) worst = c.ok ? "" : t("console.check.past_limit", { v: fmt(c.worst, 2) });
    if (c.name === "actuator_stroke" && c.worst !== null) worst = c.ok ? t("console.check.spare", { v: fmt(-c.worst, 1) }) : t("console.check.out_of_range", { v: fmt(c.worst, 1) });
    if (c.name === "singularity" && c.worst !== null) worst = t("console.check.singularity", { v: fmt(c.worst, 1), limit: fmt(c.limit, 0) });
    // the validator's summary is English: another language says the same from the numbers
    let detail = lang === "en" ? c.summary : checkDetail(c);
    if (c.name === "workspace" && c.ok && v.limits && v.limits.margin_deg > 0 && isFinite(c.worst))
      detail = t("console.check.margin_kept", { kept: fmt(v.limits.margin_deg - c.worst, 1), margin: fmt(v.limits.margin_deg, 1) });
    const failed = cls === "bad" || cls === "warn";
    if (failed) { worst = ""; li.dataset.line = failLine(c, v); }
    li.innerHTML = `<span class="icon" aria-hidden="true">${icon}</span><span><span class="name"></span> — <b>${word}</b>${worst}${c.assumed ? t("console.check.assumed") : ""}<br><span class="detail"></span></span>`;
    const nm = li.querySelector(".name");
    nm.textContent = CHECK_LABELS[c.name] || c.name;
    nm.title = CHECK_TECH[c.name] || c.name;
    li.querySelector(".detail").textContent = failed ? li.dataset.line : detail;
    li.setAttribute("aria-label", `${CHECK_LABELS[c.name] || c.name}: ${word}. ${li.querySelector(".detail").textContent}`);
    ul.appendChild(li);
  }
  const vd = $("verdict");
  const failed = v.checks.filter((c) => !c.ok && c.severity === "error");
  vd.className = "verdict " + (v.valid ? "ok" : "bad");
  vd.textContent = v.valid ? t("console.verdict.safe", { s: fmt(v.duration_s, 1), n: v.n_samples })
    : t("console.verdict.unsafe", { lines: failed.map((c) => t("console.verdict.line", { check: CHECK_LABELS[c.name] || c.name, line: failLine(c, v) })).join(" ") });
}
export async function validateNow() {
  if (!cyclesOk()) { status(tr("console.fix_cycles"), "bad"); return null; }
  if (S.formInvalid) { status(tr("console.fix_fields_validate"), "bad"); return null; }
  const t = currentTrajectory();
  if (!t) { status(tr("console.choose_first"), "bad"); return null; }
  const terr = timeError();
  $("err-time").textContent = terr;
  $("time-value").setAttribute("aria-invalid", terr ? "true" : "false");
  if (terr) { status(terr, "bad"); return null; }
  const lim = limitsOk();
  if (!lim) { $("limits-box").open = true; status(tr("console.fix_limits"), "bad"); return null; }
  const ank = ankleSpec();
  if (ank && ank.error) { status(ank.error, "bad"); return null; }
  status(tr("console.validating"));
  try {
    const body = { leg: S.leg, device: S.device.id, trajectory: t, sample_hz: 100 };
    if (lim.limits) body.limits = lim.limits;
    const v = await api("/api/validate", body);
    await withUplot();
    S.validation = v; S.validatedTrajectory = t; S.validatedLimits = lim.limits; S.poseT = 0;
    renderChecklist(v);
    drawAll();
    renderPlots(v);
    for (const b of ["export-csv", "export-json"]) $(b).disabled = false;
    $("save-plan").disabled = !S.patientId;
    status(tr(v.valid ? "console.validated.safe" : "console.validated.unsafe"), v.valid ? "ok" : "bad");
    return v;
  } catch (e) {
    status(e.message, "bad");
    if (!placeLimitErrors(e)) {
      const d = e.data && e.data.detail;
      const t = Array.isArray(d) && d.find((x) => /^trajectory\.(period_s|duration_s)$/.test(x.field || ""));
      $("err-time").textContent = t ? plainError(t) : "";
    }
    return null;
  }
}
// the answer's reason in this page's language, from its code (r.reason is the English of it)
function fastestReason(r) {
  const p = { ...(r.reason_params || {}) };
  if (p.field) p.field = tr(`fastest.field.${p.field}`);
  for (const k of ["failed", "optimal_failed"]) {
    if (Array.isArray(p[k])) p[k] = p[k].map((c) => tr(`check.${c}`)).join(lang === "zh" ? "、" : ", ");
  }
  for (const k of ["value_s", "duration_s", "optimal_s"]) if (typeof p[k] === "number") p[k] = fmt(p[k], 2);
  return sayCode("fastest", r.reason_code, p);
}
async function fastestSafe() {
  if (!cyclesOk()) { status(tr("console.fix_cycles"), "bad"); return; }
  if (S.formInvalid) { status(tr("console.fix_fields"), "bad"); return; }
  const t = currentTrajectory();
  if (!t) { status(tr("console.choose_first"), "bad"); return; }
  status(tr("console.fastest.searching"));
  $("fastest").disabled = true;
  try {
    const lim = limitsOk();
    if (!lim) { $("limits-box").open = true; status(tr("console.fix_limits"), "bad"); return; }
    const body = { leg: S.leg, device: S.device.id, trajectory: t, sample_hz: 100, include_samples: false };
    if (lim.limits) body.limits = lim.limits;
    const r = await api("/api/plans/fastest", body);
    const why = r.reason_code ? fastestReason(r)
      : tr(r.feasible ? "console.fastest.found" : "console.fastest.none", { s: fmt(r.value_s, 2) });
    if (r.feasible) {
      $("time-value").value = r.value_s.toFixed(2); status(why, "ok"); await validateNow();
      // the verdict of the answer replaces the status line: keep the reason before it
      const el = $("status");
      if (!el.classList.contains("bad")) el.textContent = `${why}${lang === "zh" ? "" : " "}${el.textContent}`;
    }
    else status(why, "bad");
  } catch (e) { status(e.message, "bad"); } finally { $("fastest").disabled = false; }
}
// the time and cycles fields, Validate and Fastest safe
export function installChecks() {
  $("time-value").addEventListener("input", () => { invalidate(); drawAll(); });
  $("cycles").addEventListener("input", () => { invalidate(); cyclesOk(); });
  $("validate").addEventListener("click", validateNow);
  $("fastest").addEventListener("click", fastestSafe);
}
