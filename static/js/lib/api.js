// Rehab Console: REST calls, the access token, the viewer cookie, what the server reports
// (GET /api/health) and downloads.
"use strict";
import { noteText, plainErrors } from "/static/js/lib/messages.js";
import { t } from "/static/js/lib/i18n.js";
import { ask } from "/static/js/lib/dom.js";

const TOKEN_KEY = "rehab-token";
export const auth = { token: sessionStorage.getItem(TOKEN_KEY) || null, asking: null };

// In remote mode a change needs `Authorization: Bearer <token>`: the first 401 asks for the
// token (once, however many requests were refused at the same time) and keeps it for the
// tab (sessionStorage).  Then the viewer cookie is fetched, so the 3D views can connect.
export function askToken(wrong) {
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

// a refusal as sentences (messages.js): never the validator's raw wording
export function describeError(data) {
  return plainErrors(data).join(" ");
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

// GET `path` once per page for the modules that all read it (e.g. /api/demos: the run panel
// and the demonstration loader); a failed answer is asked again next time
const gets = new Map();
export function apiOnce(path) {
  if (!gets.has(path)) gets.set(path, api(path).catch((e) => { gets.delete(path); throw e; }));
  return gets.get(path);
}

// The viewer cookie: browsers cannot send a header on a websocket, so the server gives
// this browser an HttpOnly, SameSite=Strict cookie for its viewer websockets.
let granted = false;
export const viewerGranted = () => granted;
// what a page does once the cookie was asked for (viewer.js: reload a view that could not connect)
const viewerListeners = [];
export const onViewerGrant = (fn) => { viewerListeners.push(fn); };
export async function grantViewer() {
  try { const r = await api("/api/viewer-access", {}); granted = r.cookie_set || !r.token_required; } catch { granted = false; }
  for (const fn of viewerListeners) fn();
  return granted;
}

// GET /api/health once per page (the viewers and the warnings banner both read it)
let healthOnce = null;
export function readHealth() {
  if (!healthOnce) healthOnce = fetch("/api/health").then((r) => r.json()).catch(() => null);
  return healthOnce;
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
