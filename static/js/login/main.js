// The sign-in page of a console with accounts: POST /api/auth/login sets the session
// cookie (HttpOnly: this script never sees it), then the console opens.
import { has, t } from "/static/js/lib/i18n.js";
import { plainErrors } from "/static/js/lib/messages.js";

const $ = (id) => document.getElementById(id);

async function me() {
  const r = await fetch("/api/me", { credentials: "same-origin" });
  return r.ok ? r.json() : null;
}

async function show() {
  const who = await me();
  const signed = who && who.via === "session";
  $("login-form").hidden = !!signed;
  $("signed-in").hidden = !signed;
  if (signed) {
    $("me-name").textContent = who.username;
    $("me-role").textContent = has(`login.role.${who.role}`) ? t(`login.role.${who.role}`) : who.role;
  }
}

$("login-form").addEventListener("submit", async (ev) => {
  ev.preventDefault();
  const err = $("login-error");
  err.hidden = true;
  const r = await fetch("/api/auth/login", {
    method: "POST", credentials: "same-origin", headers: { "Content-Type": "application/json" },
    body: JSON.stringify({ username: $("login-user").value.trim(), password: $("login-pass").value }),
  });
  $("login-pass").value = "";
  if (r.ok) {
    const next = new URLSearchParams(location.search).get("next");
    location.assign(next && next.startsWith("/") && !next.startsWith("//") ? next : "/");
    return;
  }
  // said from the catalogue by the answer's reason (locked, cross_site, ...), never the
  // server's English; a wrong name or password (401) is one sentence whatever the cause
  let msg = t(r.status === 401 ? "login.wrong" : "login.failed", { status: r.status });
  if (r.status !== 401) {
    try { const body = await r.json(); if (body && (body.errors || body.detail)) msg = plainErrors(body).join(" "); } catch { /* keep */ }
  }
  err.textContent = msg;
  err.hidden = false;
});

$("logout").addEventListener("click", async () => {
  await fetch("/api/auth/logout", { method: "POST", credentials: "same-origin" });
  await show();
});

show();
