// Rehab Console: the console's first picture, asked for at once.
// The console opens on the demonstration leg: its workspace, circles and lines (three
// POSTs).  This module imports nothing, so it runs as soon as it has loaded (index.html
// loads it `async`), while the catalogue, the other scripts and the form are still on their
// way, and sends those three requests then.  main.js's first refresh takes an answer from
// here only when it asks for exactly the same body; otherwise (another leg, another device,
// a changed margin), and whenever an early request failed (e.g. a token is needed), it
// asks as usual.  Each early answer is given out once.
"use strict";

// The numbers the page needs before its first request, as the server wrote them into
// index.html from its Python constants (app/pages.py; never re-typed here): the leg the
// console opens on, the device a leg without one is planned on, the bounds the form checks
// as typed (the REST schemas'), and the comfort headroom (a page default, not the REST
// default): the exercise keeps COMFORT_MARGIN_DEG inside each end of the patient's range
// of motion and uses at most COMFORT_PCT % of the device's speed, acceleration and torque
// limits (see form.js).
const DEFAULTS = JSON.parse(document.getElementById("console-defaults").textContent);
export const DEMO = DEFAULTS.demo_leg;
export const DEFAULT_DEVICE = DEFAULTS.default_device;
export const BOUNDS = DEFAULTS.bounds; // [lowest, highest] of each
export const COMFORT_MARGIN_DEG = DEFAULTS.comfort_margin_deg, COMFORT_PCT = DEFAULTS.comfort_pct;

// The three requests that draw the workspace of `leg` on `device`: the workspace itself,
// and its circles and lines inside the comfort margin `m` (deg) when the range of motion
// is wide enough to keep it (planMargin: the margin they keep, 0 when none).
export function workspaceRequests(leg, device, m) {
  const body = { leg, device };
  const inner = { ...leg, hip_min_deg: leg.hip_min_deg + m, hip_max_deg: leg.hip_max_deg - m,
    knee_min_deg: leg.knee_min_deg + m, knee_max_deg: leg.knee_max_deg - m };
  const roomy = m > 0 && inner.hip_min_deg < inner.hip_max_deg && inner.knee_min_deg < inner.knee_max_deg;
  const planBody = roomy ? { leg: inner, device } : body;
  return { body, planMargin: roomy ? m : 0,
    requests: [["/api/workspace", body], ["/api/plans/circles", planBody], ["/api/plans/lines", planBody]] };
}

// one key for a request, whatever the order its body's fields were written in
function keyOf(path, body) {
  const keys = new Set();
  const walk = (o) => { if (o && typeof o === "object" && !Array.isArray(o)) for (const [k, v] of Object.entries(o)) { keys.add(k); walk(v); } };
  walk(body);
  return path + " " + JSON.stringify(body, [...keys].sort());
}

const early = new Map();
function send(path, body) {
  const answer = fetch(path, { method: "POST", headers: { "content-type": "application/json" },
    body: JSON.stringify(body), credentials: "same-origin" })
    .then((r) => (r.ok ? r.json() : Promise.reject(new Error(`${path}: ${r.status}`))));
  answer.catch(() => { /* asked again through api() */ });
  early.set(keyOf(path, body), answer);
}

// the early answer to (path, body), once, or null
export function earlyAnswer(path, body) {
  const k = keyOf(path, body);
  const a = early.get(k);
  if (!a) return null;
  early.delete(k);
  return a;
}

// the leg as the console's form reads it (every field but the device)
const { device: demoDevice, ...demoLeg } = DEMO;
for (const [path, body] of workspaceRequests(demoLeg, demoDevice, COMFORT_MARGIN_DEG).requests) send(path, body);
