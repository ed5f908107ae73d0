// Patient records on the therapist page: choose or create a patient, save the current
// plan, see the plans (stale ones marked) and the session history; export and import.
"use strict";
import { api, download } from "/static/js/lib/api.js";
import { ask, iconButton } from "/static/js/lib/dom.js";
import { applyI18n, fmt, fmtDate, fmtDateTime, t } from "/static/js/lib/i18n.js";
import { violationText } from "/static/js/lib/messages.js";
import { applyPatientLimits, LEG_FIELDS, loadLeg, patientLimits } from "/static/js/console/form.js";
import { $, S, status } from "/static/js/console/state.js";
import { loadTrajectory, refresh } from "/static/js/console/workspace.js";

const LAST = "rehab.patient"; // the last patient chosen in this browser (an id, not a name)

// a plan's parameters in words: radius, period or duration, cycles, the time in all
function planParams(tr) {
  const n = tr.cycles || 1, cyc = t(n === 1 ? "records.params.cycle" : "records.params.cycles", { n });
  if (tr.kind === "circle") return t("records.params.circle", { r: fmt(tr.radius_mm, 1), period: fmt(tr.period_s, 1), cycles: cyc, total: fmt(tr.period_s * n, 1) });
  if (tr.kind === "line") {
    const len = Math.hypot(tr.end_mm[0] - tr.start_mm[0], tr.end_mm[1] - tr.start_mm[1]);
    return t("records.params.line", { length: fmt(len, 1), duration: fmt(tr.duration_s, 1), cycles: cyc, total: fmt(tr.duration_s * n, 1) });
  }
  if (tr.kind === "freeform") return t("records.params.freeform", { n: tr.waypoints_mm.length, duration: fmt(tr.duration_s, 1), cycles: cyc, total: fmt(tr.duration_s * n, 1) });
  return t(`kind.${tr.kind}`);
}

function esc(s) { const d = document.createElement("div"); d.textContent = String(s ?? ""); return d.innerHTML; }
const when = (iso) => fmtDateTime(iso);

async function loadPatients(selectId) {
  const list = await api("/api/patients");
  const sel = $("patient-select");
  sel.innerHTML = "";
  sel.add(new Option(t("records.none"), ""));
  for (const p of list) sel.add(new Option(`${p.code} · ${p.device}`, String(p.id)));
  if (selectId) sel.value = String(selectId);
  return list;
}

async function choosePatient(id) {
  S.patientId = id ? Number(id) : null;
  S.planId = null; S.patientCode = null;
  for (const b of ["patient-update", "patient-export", "patient-rename", "patient-delete"]) $(b).disabled = !S.patientId;
  $("save-plan").disabled = !(S.patientId && S.validation);
  if (!S.patientId) {
    localStorage.removeItem(LAST);
    $("plans-list").innerHTML = ""; $("sessions-list").innerHTML = ""; $("patient-notes").value = "";
    applyPatientLimits(null); // the next patient never inherits these limits
    await refresh(); // the plans inside the (default) comfort margin
    return;
  }
  const p = await api(`/api/patients/${S.patientId}`);
  localStorage.setItem(LAST, String(p.id));
  S.patientCode = p.code;
  loadLeg({ ...p.leg, device: p.device });
  applyPatientLimits(p.limits);
  $("patient-notes").value = p.notes || "";
  S.patientVersion = p.version;
  await refresh();
  await showPlans();
  await showSessions();
  status(t("records.loaded", { code: p.code }), "ok");
}

function readForm() {
  const leg = {};
  for (const f of LEG_FIELDS) { const v = $(f).value.trim(); if (v !== "") leg[f] = Number(v); }
  leg.side = $("side").value; leg.posture = $("posture").value;
  if ($("end_point") && $("end_point").value === "pedal") {
    leg.end_point = "pedal";
    const off = $("pedal_offset_mm").value.trim(); if (off !== "") leg.pedal_offset_mm = Number(off);
  }
  return { leg, device: $("device").value };
}

async function createPatient() {
  const code = $("patient-code").value.trim();
  $("patient-msg").textContent = "";
  if (!code) { $("patient-msg").textContent = t("records.code_needed"); return; }
  try {
    const { leg, device } = readForm();
    const p = await api("/api/patients", { code, leg, device, notes: $("patient-notes").value, limits: patientLimits() });
    await loadPatients(p.id);
    await choosePatient(p.id);
    $("patient-code").value = "";
  } catch (e) { $("patient-msg").textContent = "✗ " + e.message; }
}

async function updatePatient() {
  try {
    const cur = await api(`/api/patients/${S.patientId}`);
    const { leg, device } = readForm();
    await api(`/api/patients/${S.patientId}`, { code: cur.code, leg, device, notes: $("patient-notes").value, limits: patientLimits(), version: cur.version }, "PUT");
    $("patient-msg").textContent = t("records.saved");
    await showPlans();
  } catch (e) { $("patient-msg").textContent = "✗ " + e.message; }
}

// how the form's leg differs from the patient's saved profile (a plan is validated
// against the saved profile, not the form)
function profileDiff(saved) {
  const { leg, device } = readForm(), out = [];
  if ((saved.device || "") !== device) out.push(`${t("field.device")} ${device} ≠ ${saved.device}`);
  for (const [k, v] of Object.entries(leg)) {
    const w = saved.leg[k];
    if (w === undefined || w === null) continue;
    if (typeof v === "number" ? Math.abs(v - Number(w)) > 1e-9 : v !== w) out.push(`${t(`field.${k}`)} ${v} ≠ ${w}`);
  }
  return out;
}

// rename: the code changes, the plans and sessions stay the patient's
async function renamePatient() {
  const cur = await api(`/api/patients/${S.patientId}`);
  const code = await ask({ title: t("records.rename.title", { code: cur.code }), text: t("records.rename.text"),
    label: t("records.rename.label"), value: cur.code, ok: t("records.rename.ok") });
  if (!code || code === cur.code) return;
  try {
    await api(`/api/patients/${S.patientId}`, { code, leg: cur.leg, device: cur.device, notes: cur.notes, version: cur.version }, "PUT");
    await loadPatients(S.patientId);
    S.patientCode = code;
    $("patient-msg").textContent = t("records.renamed", { old: cur.code, code });
  } catch (e) { $("patient-msg").textContent = "✗ " + e.message; }
}
// delete: says first how many plans and sessions go with the patient
async function deletePatient() {
  const [cur, plans, sessions] = await Promise.all([api(`/api/patients/${S.patientId}`),
    api(`/api/patients/${S.patientId}/plans`), api(`/api/sessions?patient=${S.patientId}`)]);
  const yes = await ask({ title: t("records.delete_patient.title", { code: cur.code }),
    text: t("records.delete_patient.text", { code: cur.code, plans: plans.length, sessions: sessions.length }),
    ok: t("records.delete_patient.ok"), danger: true });
  if (!yes) return;
  try {
    await api(`/api/patients/${S.patientId}`, undefined, "DELETE");
    await loadPatients();
    await choosePatient("");
    $("patient-msg").textContent = t("records.deleted", { code: cur.code, plans: plans.length, sessions: sessions.length });
  } catch (e) { $("patient-msg").textContent = "✗ " + e.message; }
}

async function savePlan() {
  if (!S.patientId || !S.validatedTrajectory) return;
  const saved = await api(`/api/patients/${S.patientId}`);
  const diff = profileDiff(saved);
  if (diff.length && !(await ask({ title: t("records.diff_title"), text: t("records.diff_confirm", { code: saved.code, diff: diff.slice(0, 4).join(t("common.comma")) + (diff.length > 4 ? "…" : "") }), ok: t("records.diff_ok") }))) {
    $("patient-msg").textContent = t("records.plan_not_saved");
    return;
  }
  const name = await ask({ title: t("records.plan_title"), text: planParams(S.validatedTrajectory), label: t("records.plan_name"),
    value: `${t(`kind.${S.validatedTrajectory.kind}`)} ${fmtDate()}`, ok: t("records.plan_ok") });
  if (!name) return;
  try {
    const body = { name, trajectory: S.validatedTrajectory };
    if (S.validatedLimits) body.limits = S.validatedLimits;
    const plan = await api(`/api/patients/${S.patientId}/plans`, body);
    S.planId = plan.id;
    status(t(plan.valid ? "records.plan_saved_valid" : "records.plan_saved_invalid", { name: plan.name }), plan.valid ? "ok" : "bad");
    await showPlans();
  } catch (e) { status(e.message, "bad"); }
}

async function showPlans() {
  const box = $("plans-list");
  if (!S.patientId) { box.innerHTML = ""; return; }
  const plans = await api(`/api/patients/${S.patientId}/plans`);
  if (!plans.length) { box.replaceChildren(Object.assign(document.createElement("p"), { className: "note", textContent: t("records.no_plans") })); return; }
  box.innerHTML = "";
  const ul = document.createElement("ul"); ul.className = "checklist";
  for (const p of plans) {
    const li = document.createElement("li");
    const state = p.stale ? "warn" : p.valid ? "ok" : "bad";
    li.className = state; li.dataset.plan = p.id;
    const icon = p.stale ? "⚠" : p.valid ? "✓" : "✗";
    const word = t(p.stale ? "records.plan.stale" : p.valid ? "records.plan.valid" : "records.plan.invalid");
    // why a plan is not valid: its failed checks, and the first violation's words
    const v = p.validation || {};
    const failed = (v.checks || []).filter((c) => !c.ok && c.severity !== "warning").map((c) => t(`check.${c.name}`));
    const first = (v.violations || []).find((x) => x.check !== "singularity");
    const why = !p.valid && !p.stale && failed.length
      ? `<br><span class="detail bad-text">${esc(t("records.plan.fails", { checks: failed.join(t("common.comma")) }))}${first ? ": " + esc(violationText(first)) : ""}</span>` : "";
    li.innerHTML = `<span class="icon" aria-hidden="true">${icon}</span><span><b>${esc(p.name)}</b> — ${word}${why}<br>
      <span class="detail plan-params">${esc(planParams(p.trajectory))}</span><br>
      <span class="detail">${esc(t("records.plan.detail", { kind: t(`kind.${p.trajectory.kind}`), when: when(p.created_at) }))}</span><br></span>`;
    const span = li.children[1];
    const mk = (label, fn, disabled) => { const b = document.createElement("button"); b.type = "button"; b.textContent = label; b.disabled = !!disabled; b.onclick = fn; span.append(b, " "); };
    mk(t("records.load"), () => loadPlan(p));
    mk(t("records.revalidate"), async () => { await api(`/api/patients/${S.patientId}/plans/${p.id}/revalidate`, {}); await showPlans(); });
    mk("Play", async () => {
      try { await api(`/api/patients/${S.patientId}/plans/${p.id}/play`, {}); status(t("records.playing", { name: p.name }), "ok"); await showSessions(); }
      catch (e) { status(t("console.play.not_played", { why: e.message }), "bad"); }
    }, p.stale || !p.valid);
    iconButton(span.querySelectorAll("button")[2], "play", t("console.play"));
    mk(t("records.delete"), async () => {
      if (!(await ask({ title: t("records.delete_plan.title", { name: p.name }), text: t("records.delete_confirm", { name: p.name }), ok: t("records.delete"), danger: true }))) return;
      try { await api(`/api/patients/${S.patientId}/plans/${p.id}`, undefined, "DELETE"); await showPlans(); }
      catch (e) { status("✗ " + e.message, "bad"); }
    });
    ul.appendChild(li);
  }
  box.appendChild(ul);
  if (S.locked) { // an exercise runs: the records that would change the form stay locked
    for (const b of box.querySelectorAll("button")) { b.dataset.wasDisabled = b.disabled ? "1" : ""; b.disabled = true; }
  }
}

function loadPlan(p) {
  S.planId = p.id;
  loadTrajectory(p.trajectory, p.limits); // shown as a drawn trajectory of its kind
  refresh();
  status(t("records.plan_loaded", { name: p.name }), "ok");
}

async function showSessions() {
  const box = $("sessions-list");
  if (!S.patientId) { box.innerHTML = ""; return; }
  const sessions = await api(`/api/sessions?patient=${S.patientId}`);
  if (!sessions.length) { box.replaceChildren(Object.assign(document.createElement("p"), { className: "note", textContent: t("records.no_sessions") })); return; }
  const rows = sessions.map((s) => `<tr><td>${when(s.started_at)}</td><td>${esc(s.plan_name)}</td><td>${s.duration_s === null ? t("records.session.running") : fmt(s.duration_s, 1) + " s"}</td><td>${s.cycles_completed}</td><td>${t(s.stopped_early ? "records.session.stopped" : s.ended_at ? "records.session.completed" : "records.session.none")}</td></tr>`).join("");
  box.innerHTML = `<table class="sessions"><thead><tr><th>${t("records.th.started")}</th><th>${t("records.th.plan")}</th><th>${t("records.th.length")}</th><th>${t("records.th.cycles")}</th><th>${t("records.th.end")}</th></tr></thead><tbody>${rows}</tbody></table>
    <a href="/api/sessions.csv?patient=${S.patientId}" download="sessions.csv" id="sessions-csv">${t("records.sessions_csv")}</a>`;
  $("sessions-csv").addEventListener("click", (ev) => {
    ev.preventDefault();
    download(`/api/sessions.csv?patient=${S.patientId}`, "sessions.csv").catch((e) => { $("patient-msg").textContent = "✗ " + e.message; });
  });
}

async function exportPatient() {
  const doc = await api(`/api/patients/${S.patientId}/export`);
  const a = document.createElement("a");
  a.href = URL.createObjectURL(new Blob([JSON.stringify(doc, null, 1)], { type: "application/json" }));
  a.download = `patient-${doc.patient ? doc.patient.code : S.patientId}.json`; a.click();
}
async function importPatient(file) {
  try {
    const doc = JSON.parse(await file.text());
    const r = await api("/api/patients/import?on_conflict=suffix", doc);
    await loadPatients(r.id);
    await choosePatient(r.id);
    $("patient-msg").textContent = t("records.imported", { code: r.code || t("records.patient_n", { id: r.id }) });
  } catch (e) { $("patient-msg").textContent = "✗ " + e.message; }
}

function render() {
  const bar = $("patient-bar");
  bar.innerHTML = `<label>${t("console.patient.heading")} <select id="patient-select" aria-label="${t("records.choose")}"></select></label>`;
  const panel = document.createElement("div");
  panel.id = "records-panel"; panel.setAttribute("aria-labelledby", "h-records");
  panel.innerHTML = `<h2 id="h-records" data-i18n="records.heading"></h2>
    <div class="field"><label for="patient-code"><span data-i18n="records.new_code"></span> <span class="unit" data-i18n="records.pseudonymous"></span></label>
      <input id="patient-code" maxlength="64" data-i18n-placeholder="records.code_placeholder"></div>
    <div class="field"><label for="patient-notes" data-i18n="field.notes"></label><input id="patient-notes" maxlength="2000"></div>
    <div class="btns">
      <button type="button" id="patient-create" data-i18n="records.create"></button>
      <button type="button" id="patient-update" disabled data-i18n="records.update"></button>
      <button type="button" id="patient-export" disabled data-i18n="records.export"></button>
      <button type="button" id="patient-rename" disabled data-i18n="records.rename"></button>
      <button type="button" id="patient-delete" class="stop" disabled data-i18n="records.delete_patient"></button>
      <label class="filebtn"><span data-i18n="records.import"></span> <input type="file" id="patient-import" accept="application/json" hidden></label>
    </div>
    <p id="patient-msg" class="note" role="status"></p>
    <h3 data-i18n="records.plans"></h3><div id="plans-list"></div>
    <h3 data-i18n="records.sessions"></h3><div id="sessions-list"></div>`;
  applyI18n(panel);
  $("leg-form").after(panel);
}

// the records panel: drawn under the leg form, then the patient chosen last in this browser
export async function initPatients() {
  render();
  $("patient-select").addEventListener("change", (e) => choosePatient(e.target.value).catch((err) => status(err.message, "bad")));
  $("patient-create").addEventListener("click", createPatient);
  $("patient-update").addEventListener("click", updatePatient);
  $("patient-export").addEventListener("click", exportPatient);
  $("patient-rename").addEventListener("click", () => renamePatient().catch((e) => { $("patient-msg").textContent = "✗ " + e.message; }));
  $("patient-delete").addEventListener("click", () => deletePatient().catch((e) => { $("patient-msg").textContent = "✗ " + e.message; }));
  $("patient-import").addEventListener("change", (e) => e.target.files[0] && importPatient(e.target.files[0]));
  $("save-plan").addEventListener("click", savePlan);
  try {
    const list = await loadPatients();
    const last = Number(localStorage.getItem(LAST));
    if (last && list.some((p) => p.id === last)) { $("patient-select").value = String(last); await choosePatient(last); }
  } catch (e) { status(t("records.unavailable", { why: e.message }), "bad"); }
}
export { showPlans, showSessions };
