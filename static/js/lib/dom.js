// Rehab Console: what every page draws with: the in-page dialog, the icons, short numbers
// and a server's codes in words, and the wait for uPlot.
"use strict";
import { fmt, t } from "/static/js/lib/i18n.js";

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

// the play, pause and stop icons (inline SVG)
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

// a number as typed, strictly: "3x0", "0x10", "1,5" and "" are not numbers (NaN), never 30
const NUMBER = /^[-+]?(\d+(\.\d*)?|\.\d+)([eE][-+]?\d+)?$/;
export function parseNumber(raw) {
  const t = String(raw ?? "").trim();
  return NUMBER.test(t) ? Number(t) : NaN;
}
