// Rehab Console: the two languages.  One message catalogue per language
// (static/i18n/en.json, static/i18n/zh.json, flat {key: text}); `t(key, params)` is the one
// way a page gets a visible string; HTML text comes from data-i18n attributes filled here
// at load (data-i18n: the text; data-i18n-title, -placeholder, -aria-label: attributes).
// The language: ?lang=en|zh in the address (remembered), else the remembered choice
// (localStorage), else English.  The switch in each page's header remembers the choice
// and reloads the page in the other language.  Numbers and dates are formatted with Intl
// for the language; units (mm, deg, s) are never translated.
"use strict";

export const LANGUAGES = { en: "English", zh: "中文" };
const LOCALES = { en: "en-GB", zh: "zh-CN" };
const KEY = "rehab-lang";

function chooseLanguage() {
  let asked = null;
  try { asked = new URLSearchParams(location.search).get("lang"); } catch { /* no location */ }
  if (asked && LANGUAGES[asked]) {
    try { localStorage.setItem(KEY, asked); } catch { /* private mode */ }
    return asked;
  }
  let kept = null;
  try { kept = localStorage.getItem(KEY); } catch { /* private mode */ }
  return kept && LANGUAGES[kept] ? kept : "en";
}

export const lang = chooseLanguage();
export const locale = LOCALES[lang];

async function load(code) {
  const r = await fetch(`/static/i18n/${code}.json`);
  if (!r.ok) throw new Error(`the ${code} message catalogue did not load (${r.status})`);
  return r.json();
}
const [EN, CATALOGUE] = await Promise.all([load("en"), lang === "en" ? null : load(lang)]);
const MESSAGES = CATALOGUE || EN;
export const missing = new Set(); // keys asked for that no catalogue holds (tests read it)

// the text of `key` in the page's language, with {name} replaced by params.name
export function t(key, params) {
  let s = MESSAGES[key];
  if (s === undefined) s = EN[key];
  if (s === undefined) { missing.add(key); console.warn("i18n: no message", key); return key; }
  if (params) s = s.replace(/\{(\w+)\}/g, (m, k) => (params[k] === undefined || params[k] === null ? m : String(params[k])));
  return s;
}
export const has = (key) => MESSAGES[key] !== undefined || EN[key] !== undefined;

// a number with exactly `digits` decimals, for the language ("–" for none); no grouping, so
// that a value reads the same in a field, a message and an export
const numberFormats = {};
export function fmt(x, digits = 0) {
  if (x === null || x === undefined || x === "" || !isFinite(x)) return "–";
  const nf = numberFormats[digits] || (numberFormats[digits] = new Intl.NumberFormat(locale,
    { minimumFractionDigits: digits, maximumFractionDigits: digits, useGrouping: false }));
  return nf.format(Number(x));
}
// a date and time (an ISO string or a Date) for the language
const dateTime = new Intl.DateTimeFormat(locale, { dateStyle: "medium", timeStyle: "short" });
const dateOnly = new Intl.DateTimeFormat(locale, { dateStyle: "medium" });
export function fmtDateTime(when) { return when ? dateTime.format(new Date(when)) : "–"; }
export function fmtDate(when) { return dateOnly.format(when ? new Date(when) : new Date()); }

// fill every data-i18n* of `root`
const ATTRS = ["title", "placeholder", "aria-label"];
export function applyI18n(root = document) {
  for (const el of root.querySelectorAll("[data-i18n]")) el.textContent = t(el.dataset.i18n);
  for (const a of ATTRS) {
    for (const el of root.querySelectorAll(`[data-i18n-${a}]`)) el.setAttribute(a, t(el.getAttribute(`data-i18n-${a}`)));
  }
}

// the language switch, in the page's header (or the sign-in box)
export function installLanguageSwitch() {
  if (document.getElementById("lang-select")) return;
  const host = document.querySelector("header.top, .login-box");
  if (!host) return;
  const label = document.createElement("label");
  label.className = "lang-switch";
  const words = Object.assign(document.createElement("span"), { textContent: t("common.language") });
  const sel = document.createElement("select");
  sel.id = "lang-select";
  for (const [code, name] of Object.entries(LANGUAGES)) {
    const o = new Option(name, code); o.lang = code; sel.add(o);
  }
  sel.value = lang;
  sel.addEventListener("change", () => {
    try { localStorage.setItem(KEY, sel.value); } catch { /* private mode: the address keeps it */ }
    const u = new URL(location.href);
    u.searchParams.set("lang", sel.value);
    location.replace(u.toString());
  });
  label.append(words, " ", sel);
  host.appendChild(label);
}

document.documentElement.lang = lang === "zh" ? "zh-CN" : "en";
applyI18n(document);
installLanguageSwitch();
window.__i18n = { lang, t, missing };
