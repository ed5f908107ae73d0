// Rehab Console: what every page shares: REST calls, the access token, the 3D viewers.
"use strict";

const TOKEN_KEY = "rehab-token";
export const auth = { token: sessionStorage.getItem(TOKEN_KEY) || null, asking: null };

// In remote mode a change needs `Authorization: Bearer <token>`: the first 401 asks for the
// token (once, however many requests were refused at the same time) and keeps it for the
// tab (sessionStorage).  Then the viewer cookie is fetched, so the 3D views can connect.
function askToken(wrong) {
  if (!auth.asking) {
    auth.asking = new Promise((resolve) => {
      setTimeout(() => {
        const t = prompt(wrong ? "That access token was refused; this console's access token:"
          : "This console needs its access token:");
        auth.asking = null;
        if (t && t.trim()) { auth.token = t.trim(); sessionStorage.setItem(TOKEN_KEY, auth.token); resolve(true); }
        else resolve(false);
      }, 0);
    });
  }
  return auth.asking;
}

export function describeError(data) {
  const d = data && data.detail;
  if (Array.isArray(d)) return d.map((x) => x.msg || JSON.stringify(x)).join("; ");
  if (d && typeof d === "object") return d.message || JSON.stringify(d);
  return String(d || "request failed");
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
    iframe.replaceWith(Object.assign(document.createElement("p"), { className: "note", textContent: `The 3D view${what ? " of the " + what : ""} is not running on this server.` }));
    return false;
  }
  if (health && health.token_required && !granted) {
    const p = Object.assign(document.createElement("p"), { className: "note", textContent: "The 3D view needs this console's access token. " });
    const b = Object.assign(document.createElement("button"), { type: "button", textContent: "Enter the token" });
    b.onclick = async () => { if (await askToken(false) && await grantViewer()) { p.replaceWith(iframe); iframe.src = src; } };
    p.appendChild(b);
    iframe.replaceWith(p);
    return false;
  }
  iframe.src = src;
  // a token entered later (a 401 elsewhere on the page) reloads a view that could not connect
  viewerListeners.push(() => { if (granted && iframe.isConnected) iframe.src = src; });
  return true;
}

// What the server works around (a user device file it skipped, ...): a banner above the page.
export async function showServerWarnings() {
  const h = await readHealth();
  if (!h || !h.warnings || !h.warnings.length) return;
  const div = Object.assign(document.createElement("div"), { id: "server-warnings", className: "banner warn", role: "alert" });
  div.textContent = "The server reports: " + h.warnings.join(" · ");
  document.querySelector("main").before(div);
}

// Save what `path` answers as a file (with the token: patient data needs it in remote mode).
export async function download(path, filename) {
  const headers = auth.token ? { authorization: "Bearer " + auth.token } : {};
  let r = await fetch(path, { headers });
  if (r.status === 401 && await askToken(Boolean(auth.token))) r = await fetch(path, { headers: { authorization: "Bearer " + auth.token } });
  if (!r.ok) throw new Error(`download failed (${r.status})`);
  const a = document.createElement("a");
  a.href = URL.createObjectURL(await r.blob());
  a.download = filename; a.click();
  setTimeout(() => URL.revokeObjectURL(a.href), 10_000);
}
