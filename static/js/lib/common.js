// Rehab Console: what every page shares: REST calls, the access token, the 3D viewers.
"use strict";
import { noteText, plainError, plainErrors } from "/static/js/lib/messages.js";
import { fmt, lang, t } from "/static/js/lib/i18n.js";
import { installAccount } from "/static/js/lib/account.js";

const TOKEN_KEY = "rehab-token";
export const auth = { token: sessionStorage.getItem(TOKEN_KEY) || null, asking: null };

// In remote mode a change needs `Authorization: Bearer <token>`: the first 401 asks for the
// token (once, however many requests were refused at the same time) and keeps it for the
// tab (sessionStorage).  Then the viewer cookie is fetched, so the 3D views can connect.
function askToken(wrong) {
  if (!auth.asking) {
    auth.asking = new Promise((resolve) => {
      setTimeout(async () => {
        const typed = await ask({ title: t("common.token.title"), text: t(wrong ? "common.token.wrong" : "common.token.ask"),
          label: t("common.token.label"), secret: true, ok: t("common.dialog.ok") });
        auth.asking = null;
        if (typed && typed.trim()) { auth.token = typed.trim(); sessionStorage.setItem(TOKEN_KEY, auth.token); resolve(true); }
        else resolve(false);
      }, 0);
    });
  }
  return auth.asking;
}

const $ = (id) => document.getElementById(id);
// An in-page dialog (never window.prompt/confirm): a title, what will happen, an optional
// text field; resolves to the text (or true) on OK, null on Cancel or Escape.
export function ask({ title, text, label, value, ok, danger, secret }) {
  let dlg = $("rc-dialog");
  if (!dlg) {
    dlg = document.createElement("dialog"); dlg.id = "rc-dialog"; dlg.className = "rc-dialog";
    dlg.setAttribute("aria-labelledby", "rc-dialog-title"); dlg.setAttribute("aria-describedby", "rc-dialog-text");
    dlg.innerHTML = `<form method="dialog"><h3 id="rc-dialog-title"></h3><p id="rc-dialog-text"></p>
      <div class="field" id="rc-dialog-field"><label for="rc-dialog-input" id="rc-dialog-label"></label><input id="rc-dialog-input" maxlength="200" autocomplete="off">
      <span class="err" id="rc-dialog-err" role="alert"></span></div>
      <div class="btns"><button type="submit" id="rc-dialog-ok" value="ok"></button><button type="button" id="rc-dialog-cancel"></button></div></form>`;
    document.body.appendChild(dlg);
    $("rc-dialog-cancel").addEventListener("click", () => dlg.close("cancel"));
  }
  $("rc-dialog-title").textContent = title; $("rc-dialog-text").textContent = text;
  $("rc-dialog-field").hidden = label === undefined;
  $("rc-dialog-label").textContent = label || ""; $("rc-dialog-input").value = value || ""; $("rc-dialog-input").type = secret ? "password" : "text"; $("rc-dialog-err").textContent = "";
  $("rc-dialog-ok").textContent = ok || t("common.dialog.ok"); $("rc-dialog-ok").className = danger ? "stop" : "primary";
  $("rc-dialog-cancel").textContent = t("common.dialog.cancel");
  dlg.returnValue = "";
  dlg.showModal();
  if (label !== undefined) { $("rc-dialog-input").focus(); $("rc-dialog-input").select(); } else $("rc-dialog-cancel").focus();
  return new Promise((resolve) => {
    dlg.addEventListener("close", () => {
      if (dlg.returnValue !== "ok") return resolve(null);
      resolve(label !== undefined ? $("rc-dialog-input").value.trim() || null : true);
    }, { once: true });
  });
}
// a refusal as sentences (messages.js): never the validator's raw wording
export function describeError(data) {
  return plainErrors(data).join(" ");
}

// uPlot (a classic script, index.html) loads `async` so that no module waits for it; what
// draws a plot waits for this first
export function withUplot() {
  if (typeof uPlot !== "undefined") return Promise.resolve();
  const tag = document.querySelector('script[src$="/uPlot.iife.min.js"]');
  if (!tag) return Promise.reject(new Error("uPlot is not on this page"));
  return new Promise((resolve, reject) => {
    tag.addEventListener("load", resolve, { once: true });
    tag.addEventListener("error", () => reject(new Error("uPlot did not load")), { once: true });
  });
}

export async function api(path, body, method, signal, retried) {
  const opts = { method: method || (body === undefined ? "GET" : "POST"), headers: {}, signal };
  if (body !== undefined) { opts.headers["content-type"] = "application/json"; opts.body = JSON.stringify(body); }
  const sent = auth.token;
  if (sent) opts.headers.authorization = "Bearer " + sent;
  const r = await fetch(path, opts);
  if (r.status === 401 && !retried) {
    // another request may have got the token meanwhile; else ask
    if ((auth.token && auth.token !== sent) || await askToken(Boolean(sent))) {
      if (path !== "/api/viewer-access") await grantViewer();
      return api(path, body, method, signal, true);
    }
  }
  const text = await r.text();
  let data = null;
  try { data = text ? JSON.parse(text) : null; } catch { data = { detail: text }; }
  if (!r.ok) { const e = new Error(describeError(data)); e.status = r.status; e.data = data; throw e; }
  return data;
}

// The viewer cookie: browsers cannot send a header on a websocket, so the server gives
// this browser an HttpOnly, SameSite=Strict cookie for its viewer websockets.
let granted = false;
// GET `path` once per page for the modules that all read it (e.g. /api/demos: the run panel
// and the demonstration loader); a failed answer is asked again next time
const gets = new Map();
export function apiOnce(path) {
  if (!gets.has(path)) gets.set(path, api(path).catch((e) => { gets.delete(path); throw e; }));
  return gets.get(path);
}

export async function grantViewer() {
  try { const r = await api("/api/viewer-access", {}); granted = r.cookie_set || !r.token_required; } catch { granted = false; }
  for (const fn of viewerListeners) fn();
  return granted;
}
const viewerListeners = [];

// Show viser's page at `src` (e.g. "/viewer/") in `iframe`, or say why not.  In remote mode
// the token is asked for first (the websocket would be refused without the cookie).
// GET /api/health once per page (the viewers and the warnings banner both read it)
let healthOnce = null;
function readHealth() {
  if (!healthOnce) healthOnce = fetch("/api/health").then((r) => r.json()).catch(() => null);
  return healthOnce;
}

export async function openViewer(iframe, src, what) {
  const health = await readHealth();
  if (health && health.token_required && !granted) await grantViewer();
  let ok = false;
  try { ok = (await fetch(src, { method: "GET" })).ok; } catch { ok = false; }
  if (!ok) {
    iframe.replaceWith(Object.assign(document.createElement("p"), { className: "note", textContent: what ? t("common.viewer.off_of", { what }) : t("common.viewer.off") }));
    return false;
  }
  if (health && health.token_required && !granted) {
    const p = Object.assign(document.createElement("p"), { className: "note", textContent: t("common.viewer.token") });
    const b = Object.assign(document.createElement("button"), { type: "button", textContent: t("common.viewer.enter_token") });
    b.onclick = async () => { if (await askToken(false) && await grantViewer()) { p.replaceWith(iframe); iframe.src = src; } };
    p.appendChild(b);
    iframe.replaceWith(p);
    return false;
  }
  iframe.src = src;
  escapeStopsIn(iframe);
  // a token entered later (a 401 elsewhere on the page) reloads a view that could not connect
  viewerListeners.push(() => { if (granted && iframe.isConnected) iframe.src = src; });
  return true;
}

// What the server works around (a user device file it skipped, ...): a banner above the page.
export async function showServerWarnings() {
  const h = await readHealth();
  if (!h || !h.warnings || !h.warnings.length) return;
  const div = Object.assign(document.createElement("div"), { id: "server-warnings", className: "banner warn", role: "alert" });
  const words = h.warning_items && h.warning_items.length ? h.warning_items.map((n) => noteText(n)) : h.warnings;
  div.textContent = t("common.server_reports", { warnings: words.join(" · ") });
  document.querySelector("main").before(div);
}

// Save what `path` answers as a file (with the token: patient data needs it in remote mode).
export async function download(path, filename) {
  const headers = auth.token ? { authorization: "Bearer " + auth.token } : {};
  let r = await fetch(path, { headers });
  if (r.status === 401 && await askToken(Boolean(auth.token))) r = await fetch(path, { headers: { authorization: "Bearer " + auth.token } });
  if (!r.ok) throw new Error(t("common.download_failed", { status: r.status }));
  const a = document.createElement("a");
  a.href = URL.createObjectURL(await r.blob());
  a.download = filename; a.click();
  setTimeout(() => URL.revokeObjectURL(a.href), 10_000);
}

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
  if (health && health.token_required && !granted) await grantViewer();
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
const SVGNS_ = "http://www.w3.org/2000/svg";
const ICONS = { play: "M6 4l14 8-14 8z", pause: "M6 4h4v16H6zM14 4h4v16h-4z", stop: "M5 5h14v14H5z" };
export function icon(name, cls) {
  const s = document.createElementNS(SVGNS_, "svg");
  s.setAttribute("viewBox", "0 0 24 24"); s.setAttribute("aria-hidden", "true"); s.setAttribute("focusable", "false");
  s.setAttribute("class", "icon " + (cls || ""));
  const p = document.createElementNS(SVGNS_, "path"); p.setAttribute("d", ICONS[name]); p.setAttribute("fill", "currentColor");
  s.appendChild(p);
  return s;
}
export function iconButton(btn, name, label) {
  btn.replaceChildren(icon(name), document.createTextNode(" " + label));
}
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

// a number as short as it is exact (to 0.01), for the language: 20, 8.5, 1.25
export function fmtShort(x) {
  if (typeof x !== "number" || !isFinite(x)) return String(x);
  for (const d of [0, 1]) if (Math.abs(x * 10 ** d - Math.round(x * 10 ** d)) < 1e-9) return fmt(x, d);
  return fmt(x, 2);
}
// a server's code and parameters (what.<code>, fastest.<code>) in this page's language
export function sayCode(prefix, code, params) {
  const p = {};
  for (const [k, v] of Object.entries(params || {})) p[k] = typeof v === "number" ? fmtShort(v) : v;
  return t(`${prefix}.${code}`, p);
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
