// Rehab Console: who is signed in, in every page's header, and Sign out.
// GET /api/me: with accounts, "<name> (<role>)" and a Sign out button (POST
// /api/auth/logout, then the sign-in page, coming back here after); in single-user mode a
// short note that nobody signs in; nothing when the page cannot ask (no credential yet).
import { has, t } from "/static/js/lib/i18n.js";

export async function installAccount() {
  const host = document.querySelector("header.top");
  if (!host || document.getElementById("account")) return;
  let who = null;
  try {
    const r = await fetch("/api/me", { credentials: "same-origin" });
    if (r.ok) who = await r.json();
  } catch { /* the server is away: the run bar says so */ }
  if (!who) return;
  const box = document.createElement("div");
  box.id = "account";
  box.className = "account";
  if (who.via === "single-user") {
    box.textContent = t("account.single_user");
    box.title = t("account.single_user.title");
  } else {
    const role = has(`login.role.${who.role}`) ? t(`login.role.${who.role}`) : who.role;
    const name = Object.assign(document.createElement("span"), { id: "account-name",
      textContent: t("account.signed_in", { name: who.username, role }) });
    box.append(name);
    if (who.via === "session") {
      const out = Object.assign(document.createElement("button"), { type: "button", id: "account-logout",
        textContent: t("account.sign_out") });
      out.addEventListener("click", async () => {
        out.disabled = true;
        await fetch("/api/auth/logout", { method: "POST", credentials: "same-origin" }).catch(() => null);
        location.assign("/login?next=" + encodeURIComponent(location.pathname + location.search));
      });
      box.append(" ", out);
    }
  }
  host.append(box);
}
