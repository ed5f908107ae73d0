// Rehab Console, the console (index.html): the leg player's panel: Play, Pause, Stop, speed,
// loop, seek, the form locked while an exercise runs, the running pose on the plot.
"use strict";
import { api } from "/static/js/lib/api.js";
import { iconButton } from "/static/js/lib/dom.js";
import { fmt, t } from "/static/js/lib/i18n.js";
import { plainErrors, violationText } from "/static/js/lib/messages.js";
import { control, describeRun, isActive, live } from "/static/js/lib/runbar.js";
import { validateNow } from "/static/js/console/checks.js";
import { currentTrajectory, cyclesOk } from "/static/js/console/exercise.js";
import { limitsOk, loadLeg } from "/static/js/console/form.js";
import { showPlans, showSessions } from "/static/js/console/patients.js";
import { currentPose, drawLeg } from "/static/js/console/plot.js";
import { $, S } from "/static/js/console/state.js";
import { loadTrajectory, refresh } from "/static/js/console/workspace.js";
const tr = t; // where `t` names a time or a text element

// The server owns what plays (the run bar shows it on every page); this panel starts the
// form's trajectory and shows the leg player's true state: the speed and loop in force,
// the time, and why a control was refused, beside it.
async function play() {
  if (isActive(S.run)) { $("play-msg").textContent = "✗ " + tr("console.play.running"); return; }
  if (!cyclesOk()) { $("play-msg").textContent = "✗ " + tr("console.fix_cycles"); return; }
  if (S.formInvalid) { $("play-msg").textContent = "✗ " + tr("console.play.fix_fields"); return; }
  const t = currentTrajectory();
  if (!t) { $("play-msg").textContent = "✗ " + tr("console.choose_first"); return; }
  if (!S.validation && !(await validateNow())) {
    $("play-msg").textContent = tr("console.play.not_played", { why: $("err-time").textContent || $("status").textContent }); return;
  }
  $("play-msg").textContent = "";
  try {
    const lim = limitsOk();
    if (!lim) { $("play-msg").textContent = "✗ " + tr("console.fix_limits"); return; }
    const body = { leg: S.leg, device: S.device.id, trajectory: t, speed: Number($("speed").value), loop: $("loop").checked };
    if (lim.limits) body.limits = lim.limits;
    if (S.patientId) body.patient_id = S.patientId; // a play for a patient is one of their sessions
    await api("/api/playback", body);
    if (S.patientId) showSessions().catch(() => {});
  } catch (e) {
    const d = e.data && e.data.detail;
    const lines = d && d.violations ? d.violations.slice(0, 3).map(violationText).join("; ") : "";
    const why = e.data ? plainErrors(e.data).join(" ") + (lines ? " " : "") : e.message;
    $("play-msg").textContent = tr("console.play.not_played", { why: `${why}${lines}` });
  }
}
function flash(id, text) {
  const el = $(id); el.textContent = text;
  clearTimeout(el._t); el._t = setTimeout(() => { el.textContent = ""; }, 10000);
}
// the speed select shows the speed in force (a refused change goes back to it)
function showSpeed(speed) {
  const sel = $("speed"), v = String(speed);
  if (![...sel.options].some((o) => o.value === v)) sel.add(new Option("×" + v, v));
  sel.value = v;
}
async function changeSpeed() {
  if (!isActive(S.run)) return; // the next Play uses it
  const want = Number($("speed").value);
  try { await control("leg", "speed", { speed: want }); $("speed-msg").textContent = ""; }
  catch (e) { flash("speed-msg", "✗ " + e.message); showSpeed(live.state.leg ? live.state.leg.speed : 1); }
}
async function changeLoop() {
  if (!isActive(S.run)) return;
  const want = $("loop").checked;
  try { await control("leg", "loop", { loop: want }); $("loop-msg").textContent = ""; }
  catch (e) { flash("loop-msg", "✗ " + e.message); $("loop").checked = !!(live.state.leg && live.state.leg.loop); }
}
async function seekTo(t) {
  try { await control("leg", "seek", { t_s: t }); $("seek-msg").textContent = ""; }
  catch (e) { flash("seek-msg", "✗ " + e.message); }
  S.seekDrag = false;
}
async function pauseResume() {
  const st = S.run;
  if (!isActive(st)) return;
  await control("leg", st.state === "paused" || st.state === "pausing" ? "resume" : "pause").catch(() => {});
}
// is what plays the form's leg and trajectory? (then the 2D view draws its pose)
function near(a, b) {
  if (typeof a === "number" && typeof b === "number") return Math.abs(a - b) <= 1e-6 * (1 + Math.abs(a));
  if (Array.isArray(a) && Array.isArray(b)) return a.length === b.length && a.every((x, i) => near(x, b[i]));
  return a === b;
}
function sameRun(w) {
  if (!w || !w.leg || !S.leg || !S.device || w.device !== S.device.id) return false;
  for (const [k, v] of Object.entries(S.leg)) if (w.leg[k] !== undefined && !near(w.leg[k], v)) return false;
  const t = currentTrajectory();
  if (!t || !w.trajectory || w.trajectory.kind !== t.kind) return false;
  for (const [k, v] of Object.entries(t)) {
    if (k === "ankle") continue; // the 2D view draws the leg only
    const got = w.trajectory[k] === undefined && k === "closed" ? false : w.trajectory[k];
    if (!near(got, v)) return false;
  }
  return true;
}
// the form that would change the running exercise is locked while it runs
const LOCKABLE = "#leg-form input, #leg-form select, .modes button, #workspace-panel .tools input, " +
  "#workspace-panel .tools select, #workspace-panel .tools button, #time-value, #cycles, #fastest, #limit-fields input, " +
  "#patient-select, #patient-create, #patient-update, #patient-import, #records-panel #plans-list button, #validate";
function setLocked(on) {
  if (S.locked === on) { if (on) lockRecords(); return; }
  S.locked = on;
  if (on) window.__rc.locks = (window.__rc.locks || 0) + 1;
  for (const el of document.querySelectorAll(LOCKABLE)) {
    if (on) { el.dataset.wasDisabled = el.disabled ? "1" : ""; el.disabled = true; }
    else if (el.dataset.wasDisabled !== undefined) { el.disabled = el.dataset.wasDisabled === "1"; delete el.dataset.wasDisabled; }
  }
  $("ws").classList.toggle("locked", on);
}
function lockRecords() { // plans are listed again after a change: keep their buttons locked
  for (const el of document.querySelectorAll("#records-panel #plans-list button")) {
    if (el.dataset.wasDisabled === undefined) { el.dataset.wasDisabled = el.disabled ? "1" : ""; el.disabled = true; }
  }
}
export function onLive(msg, state) {
  const st = state.leg;
  if (!st) return;
  const was = S.run;
  S.run = st;
  const active = isActive(st);
  const mine = active && sameRun(st.what);
  setLocked(active);
  $("play").disabled = active;
  const resume = st.state === "paused" || st.state === "pausing";
  iconButton($("pause"), resume ? "play" : "pause", t(resume ? "runbar.resume" : "runbar.pause"));
  $("pause").disabled = !active || st.state === "stopping" || st.state === "seeking";
  $("stop").disabled = !active || st.state === "stopping";
  if (st.state !== "idle") { showSpeed(st.speed); $("loop").checked = st.loop; }
  $("loop").disabled = active && !st.loopable;
  $("loop").title = st.loop_refused ? t("console.loop_refused", { why: st.loop_refused }) : "";
  const sk = $("seek");
  sk.max = st.duration_s || 1;
  if (!S.seekDrag) { sk.value = st.t_s; $("seek-out").textContent = `${fmt(st.t_s, 1)} s`; }
  sk.disabled = !(st.state === "paused" || st.state === "finished");
  const note = $("lock-note");
  note.hidden = !active;
  if (active) {
    $("lock-text").textContent = mine
      ? t("console.lock.mine", { state: t(`runbar.state.${st.state}`) })
      : t("console.lock.other", { what: describeRun(st), from: t(st.what && st.what.started_from === "page" ? "console.lock.from_page" : "console.lock.from_api") });
    $("show-run").hidden = mine || !(st.what && st.what.leg && st.what.trajectory && st.what.trajectory.kind !== "samples");
  }
  // the leg on the 2D view: the running exercise's pose, only when it is this form's
  const pose = mine && st.pose && st.pose.hip_deg !== null ? st.pose : null;
  if (pose || S.livePose) {
    S.livePose = pose;
    if (!S.legFrame) S.legFrame = requestAnimationFrame(() => { // at most once per frame
      S.legFrame = null;
      const g = S.ws && document.getElementById("ws-data");
      if (g) drawLeg(g, currentPose());
    });
  }
  const ended = msg.type === "event" && (msg.event === "stopped" || msg.event === "finished");
  if (ended && S.patientId) showSessions().catch(() => {});
  if (was && isActive(was) && !active && S.patientId) showPlans().catch(() => {});
}
// load what runs into the form (its leg, device, trajectory and limits), as a plan loads
async function showRun() {
  const w = S.run && S.run.what;
  if (!w) return;
  loadLeg({ ...w.leg, device: w.device });
  loadTrajectory(w.trajectory, w.limits);
  await refresh();
  await validateNow();
  onLive({ type: "state" }, live.state);
}
// the player's controls
export function installPlayback() {
  iconButton($("play"), "play", t("console.play")); iconButton($("pause"), "pause", t("runbar.pause")); iconButton($("stop"), "stop", t("runbar.stop"));
  $("play").addEventListener("click", play);
  $("pause").addEventListener("click", pauseResume);
  $("stop").addEventListener("click", () => control("leg", "stop").catch(() => {}));
  $("seek").addEventListener("input", (e) => { S.seekDrag = true; $("seek-out").textContent = `${fmt(Number(e.target.value), 1)} s`; });
  $("seek").addEventListener("change", (e) => seekTo(Number(e.target.value)));
  $("speed").addEventListener("change", changeSpeed);
  $("loop").addEventListener("change", changeLoop);
  $("show-run").addEventListener("click", showRun);
}
