// Rehab Console: the therapist page (index.html), wiring only: each part of the page is a
// module of its own (form.js the leg form, workspace.js the workspace and the exercise
// tools, plot.js the workspace plot, draw.js the drawing tool, exercise.js the exercise as
// a trajectory, checks.js Validate and Fastest safe with verdict.js and charts.js,
// export.js, playback.js, patients.js the records), all sharing state.js's one state
// object; this module starts them in order.  start.js sent the first workspace's requests
// before any of them loaded.
"use strict";
import { showServerWarnings } from "/static/js/lib/api.js";
import { lang, t } from "/static/js/lib/i18n.js";
import { installRunBar, live } from "/static/js/lib/runbar.js";
import { openViewer } from "/static/js/lib/viewer.js";
import { installChecks } from "/static/js/console/checks.js";
import { installDrawing, installDrawTools, showDrawControls } from "/static/js/console/draw.js";
import { installAnkle } from "/static/js/console/exercise.js";
import { installExport } from "/static/js/console/export.js";
import { installLimits, loadDevices, showDevice, showPedal } from "/static/js/console/form.js";
import { initPatients } from "/static/js/console/patients.js";
import { installPlayback, onLive } from "/static/js/console/playback.js";
import { drawAll } from "/static/js/console/plot.js";
import { $, S, status } from "/static/js/console/state.js";
import { installTools, refresh } from "/static/js/console/workspace.js";

async function init() {
  installLimits();
  $("lim-margin_deg").addEventListener("input", () => { S.inputT0 = performance.now(); refresh(); });
  installAnkle();
  await loadDevices();
  const form = $("leg-form");
  form.addEventListener("input", () => { S.inputT0 = performance.now(); refresh(); });
  $("device").addEventListener("change", () => { showDevice(); S.inputT0 = performance.now(); refresh(); });
  for (const id of ["side", "posture"]) $(id).addEventListener("change", () => { S.inputT0 = performance.now(); refresh(); });
  $("end_point").addEventListener("change", showPedal);
  installTools();
  installDrawTools();
  installChecks();
  installExport();
  installPlayback();
  window.addEventListener("resize", () => drawAll());
  installDrawing();
  showDrawControls();
  // the workspace first, then the 3D view: viser's client (a large script and a WebGL
  // context) loading beside the first workspace request held up its paint.  The 3D panel
  // in the page's language: once the view opens, GET /viewer/?lang= asks the scene to
  // rebuild its GUI from the same catalogue (app/i18n.py, keys scene3d.*), as the ankle page
  // does; the frame's own address stays bare (viser's client opens its websocket at the
  // page's address).
  const viewer = () => openViewer($("viewer"), "/viewer/", t("console.viewer.orthosis"))
    .then((open) => open && fetch(`/viewer/?lang=${lang}`)).catch(() => {});
  await refresh().finally(viewer);
  await initPatients();
  live.on(onLive);
}
installRunBar();
init().catch((e) => status(t("console.could_not_start", { why: e.message }), "bad")); showServerWarnings();
