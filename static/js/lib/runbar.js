// Rehab Console: the run bar on every page and what it follows (/api/live): what plays,
// its controls, Esc to stop.
"use strict";
import { plainError } from "/static/js/lib/messages.js";
import { fmt, lang, t } from "/static/js/lib/i18n.js";
import { installAccount } from "/static/js/lib/account.js";
import { api, askToken, auth, grantViewer, readHealth, viewerGranted } from "/static/js/lib/api.js";
import { iconButton, sayCode } from "/static/js/lib/dom.js";

// ---------------------------------------------------------------- what moves: /api/live
// The server owns the state of both players ("leg": the orthosis, "ankle": the ankle
// trainer).  Every page follows it over the websocket /api/live (a state message at most
// 15 times a second while something moves, an event at once for each transition and each
// refused control), whoever started what plays: this page, another tab, a REST client.
// While the websocket is down the page polls GET /api/live and says so.
// "run": a run on the device (POST /api/runs), owned by the server like the players.
const ACTIVE = new Set(["playing", "pausing", "paused", "stopping", "seeking", "ready", "running"]);
const MOVING = new Set(["playing", "pausing", "stopping", "seeking", "running"]);
export const SOURCES = { leg: { name: t("runbar.source.leg"), path: "/api/playback" },
  ankle: { name: t("runbar.source.ankle"), path: "/api/ankle/playback" },
  run: { name: t("runbar.source.run"), path: "/api/runs/current" } };
export const live = {
  state: {}, connected: false, polling: false, listeners: [], socket: null, retry: 500,
  on(fn) { this.listeners.push(fn); if (Object.keys(this.state).length) fn({ type: "state", state: this.state }, this.state); },
  active(source) { const s = this.state[source]; return !!s && ACTIVE.has(s.state); },
  moving(source) { const s = this.state[source]; return !!s && MOVING.has(s.state); },
};
export const isActive = (st) => !!st && ACTIVE.has(st.state);
export const isMoving = (st) => !!st && MOVING.has(st.state);

function deliver(msg) {
  if (msg.type === "state") live.state = { ...live.state, ...msg.state };
  else if (msg.type === "event" && msg.state) live.state = { ...live.state, [msg.source]: msg.state };
  for (const fn of live.listeners) { try { fn(msg, live.state); } catch (e) { console.error(e); } }
}

let pollTimer = null;
async function pollOnce() {
  try { const r = await api("/api/live"); deliver({ type: "state", state: r.state }); } catch { /* the server is away */ }
}
function startPolling() {
  if (pollTimer) return;
  live.polling = true; renderBar();
  pollOnce(); pollTimer = setInterval(pollOnce, 1000);
}
function stopPolling() { clearInterval(pollTimer); pollTimer = null; live.polling = false; }

async function connectLive() {
  const health = await readHealth();
  if (health && health.token_required && !viewerGranted()) await grantViewer();
  const ws = new WebSocket(`${location.protocol === "https:" ? "wss" : "ws"}://${location.host}/api/live`);
  live.socket = ws;
  ws.onopen = () => { live.connected = true; live.retry = 500; stopPolling(); renderBar(); };
  ws.onmessage = (ev) => { try { deliver(JSON.parse(ev.data)); } catch (e) { console.error(e); } };
  ws.onclose = async (ev) => {
    live.connected = false; live.socket = null;
    startPolling();
    if ((ev.code === 4401 || ev.code === 4403) && await askToken(Boolean(auth.token))) await grantViewer();
    setTimeout(connectLive, live.retry);
    live.retry = Math.min(live.retry * 2, 5000);
  };
}

// ---------------------------------------------------------------- the run bar
// On every page, first in the page and sticky: what plays, for whom, time / duration, the
// speed in force, Pause/Resume and a large Stop, for each player that has something; a
// compact "Nothing playing" otherwise.  Esc stops everything from anywhere on the page
// (the 3D views' frames included).
const fmtS = (x) => fmt(x, 1);
const STATE_WORDS = Object.fromEntries(["playing", "pausing", "paused", "stopping", "seeking", "finished", "idle",
  "ready", "running"].map((k) => [k, t(`runbar.state.${k}`)]));
// what plays in words when the server gives no code: its description in English, else made
// here from the trajectory
function describeKind(w) {
  const tr = w.trajectory || {}, kind = tr.kind || w.kind;
  if (w.demo) return `${t("runbar.demo")} ${w.demo}`;
  if (kind === "circle" && tr.radius_mm !== undefined) return t("runbar.kind.circle", { r: fmt(tr.radius_mm, 1) });
  if (kind === "line" && tr.start_mm && tr.end_mm)
    return t("runbar.kind.line", { length: fmt(Math.hypot(tr.end_mm[0] - tr.start_mm[0], tr.end_mm[1] - tr.start_mm[1]), 1) });
  if (["freeform", "samples", "ellipse"].includes(kind)) return t(`runbar.kind.${kind}`);
  return t("runbar.kind.other");
}

// what plays in words, from its code (the server's English description is for programs)
function describeWhat(w) {
  const p = w.description_params || {};
  return sayCode("what", w.description_code, p) + (p.cycles > 1 ? t("what.cycles", { n: p.cycles }) : "");
}

export function describeRun(st) {
  const w = st.what || {};
  const bits = [w.description_code ? describeWhat(w)
    : lang === "en" ? w.description || w.demo || (w.trajectory && w.trajectory.kind) || w.kind || t("runbar.an_exercise")
    : describeKind(w)];
  if (w.patient) bits.push(t("runbar.for_patient", { code: w.patient.code }));
  if (w.plan) bits.push(t("runbar.plan", { name: w.plan.name }));
  return bits.join(" · ");
}

let bar = null;
const rowMsg = {};
function renderBar() {
  if (!bar) return;
  const rows = bar.querySelector(".rb-rows");
  const act = Object.keys(SOURCES).filter((k) => live.active(k));
  bar.classList.toggle("idle", act.length === 0);
  for (const k of Object.keys(SOURCES)) {
    const row = bar.querySelector(`#rb-${k}`), st = live.state[k];
    row.hidden = !live.active(k);
    if (row.hidden || !st) continue;
    row.dataset.state = st.state;
    row.querySelector(".rb-state").textContent = `${SOURCES[k].name}: ${STATE_WORDS[st.state] || st.state}`;
    row.querySelector(".rb-what").textContent = describeRun(st);
    row.querySelector(".rb-time").textContent = `${fmtS(st.t_s)} / ${fmtS(st.duration_s)} s` +
      (st.loop ? t("runbar.loop", { n: st.cycles_completed + 1 }) : "");
    row.querySelector(".rb-speed").textContent = t("runbar.speed", { speed: st.speed ?? (st.what && st.what.speed) ?? 1 });
    const pb = row.querySelector(".rb-pause");
    const resume = st.state === "paused" || st.state === "pausing";
    iconButton(pb, resume ? "play" : "pause", t(resume ? "runbar.resume" : "runbar.pause"));
    pb.disabled = st.state === "stopping" || st.state === "seeking";
    row.querySelector(".rb-stop").disabled = st.state === "stopping";
  }
  bar.querySelector(".rb-none").hidden = act.length > 0;
  const conn = bar.querySelector(".rb-conn");
  conn.textContent = live.connected ? "" : t(live.polling ? "runbar.polling" : "runbar.connecting");
  rows.setAttribute("aria-busy", live.connected ? "false" : "true");
}

export async function control(source, action, body) {
  try { return await api(`${SOURCES[source].path}/${action}`, body || {}); }
  catch (e) { say(source, "✗ " + e.message); throw e; }
}
function say(source, text) {
  if (!bar) return;
  const row = bar.querySelector(`#rb-${source}`);
  const el = row && !row.hidden ? row.querySelector(".rb-msg") : bar.querySelector(".rb-msg-all");
  el.textContent = text;
  clearTimeout(rowMsg[source]);
  rowMsg[source] = setTimeout(() => { el.textContent = ""; }, 8000);
}
export function stopAll() {
  const act = Object.keys(SOURCES).filter((k) => live.active(k));
  for (const k of act) control(k, "stop").catch(() => {});
  return act.length > 0;
}
function onEscape(ev) {
  if (ev.key !== "Escape") return;
  if (stopAll()) { ev.preventDefault(); ev.stopPropagation(); }
}
// Esc inside a 3D view (a same-origin frame) stops too
export function escapeStopsIn(frame) {
  const hook = () => { try { frame.contentWindow.addEventListener("keydown", onEscape, true); } catch { /* another origin */ } };
  frame.addEventListener("load", hook);
  hook();
}

export function installRunBar() {
  if (bar) return bar;
  installAccount(); // who is signed in, and Sign out, in the header
  bar = document.createElement("div");
  bar.id = "run-bar"; bar.className = "run-bar idle";
  bar.setAttribute("role", "region"); bar.setAttribute("aria-label", t("runbar.region"));
  const rows = document.createElement("div"); rows.className = "rb-rows";
  const none = Object.assign(document.createElement("span"), { className: "rb-none", textContent: t("runbar.none") });
  rows.appendChild(none);
  for (const k of Object.keys(SOURCES)) {
    const row = document.createElement("div");
    row.id = `rb-${k}`; row.className = "rb-row"; row.hidden = true;
    const mk = (tag, cls, text) => Object.assign(document.createElement(tag), { className: cls, textContent: text || "" });
    const pause = mk("button", "rb-pause"); pause.type = "button"; pause.id = `rb-pause-${k}`;
    const stop = mk("button", "rb-stop"); stop.type = "button"; stop.id = `rb-stop-${k}`;
    iconButton(pause, "pause", t("runbar.pause")); iconButton(stop, "stop", t("runbar.stop"));
    stop.title = t("runbar.stop_title");
    pause.addEventListener("click", () => {
      const st = live.state[k];
      control(k, st && (st.state === "paused" || st.state === "pausing") ? "resume" : "pause").catch(() => {});
    });
    stop.addEventListener("click", () => control(k, "stop").catch(() => {}));
    const msg = mk("span", "rb-msg"); msg.setAttribute("role", "alert");
    row.append(mk("span", "rb-state"), mk("span", "rb-what"), mk("span", "rb-time"), mk("span", "rb-speed"),
      pause, stop, msg);
    rows.appendChild(row);
  }
  const conn = Object.assign(document.createElement("span"), { className: "rb-conn" });
  conn.setAttribute("role", "status");
  const hint = Object.assign(document.createElement("span"), { className: "rb-hint", textContent: t("runbar.hint") });
  const all = Object.assign(document.createElement("span"), { className: "rb-msg rb-msg-all" });
  all.setAttribute("role", "alert");
  bar.append(rows, all, conn, hint);
  document.body.prepend(bar);
  document.addEventListener("keydown", onEscape, true);
  let queued = false;
  live.on((msg) => {
    if (msg.type === "event" && msg.event === "refused") { renderBar(); say(msg.source, t("runbar.refused", { message: msg.error ? plainError(msg.error) : msg.message })); return; }
    if (msg.type === "event") { renderBar(); return; } // transitions at once
    // at most once per frame; a background tab runs no frames (and a headless one may not
    // run them even when brought to the front), so a timer draws it there
    if (!queued) {
      queued = true;
      const go = () => { if (queued) { queued = false; renderBar(); } };
      requestAnimationFrame(go); setTimeout(go, 250);
    }
  });
  renderBar();
  connectLive();
  return bar;
}
