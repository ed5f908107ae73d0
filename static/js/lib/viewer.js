// Rehab Console: the 3D views (viser's page in an iframe).
"use strict";
import { askToken, grantViewer, onViewerGrant, readHealth, viewerGranted } from "/static/js/lib/api.js";
import { t } from "/static/js/lib/i18n.js";
import { escapeStopsIn } from "/static/js/lib/runbar.js";

// Show viser's page at `src` (e.g. "/viewer/") in `iframe`, or say why not.  In remote mode
// the token is asked for first (the websocket would be refused without the cookie).
export async function openViewer(iframe, src, what) {
  const health = await readHealth();
  if (health && health.token_required && !viewerGranted()) await grantViewer();
  let ok = false;
  try { ok = (await fetch(src, { method: "GET" })).ok; } catch { ok = false; }
  if (!ok) {
    iframe.replaceWith(Object.assign(document.createElement("p"), { className: "note", textContent: what ? t("common.viewer.off_of", { what }) : t("common.viewer.off") }));
    return false;
  }
  if (health && health.token_required && !viewerGranted()) {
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
  onViewerGrant(() => { if (viewerGranted() && iframe.isConnected) iframe.src = src; });
  return true;
}
