// Rehab Console: the console's one shared state object, the status line and the test hook.  Each part has one module that
// writes it (named below); the others only read it.  Fields marked "(set later)" are
// absent until their owner first sets them.  Tests read it as window.__rc.state.
"use strict";

export const S = {
  // the leg form: the devices by id, the device chosen; (set later) formInvalid: the form
  // holds an error (nothing is validated, saved or played), inputT0: when an edit was typed
  devices: {}, device: null,
  // the workspace of the last valid leg and its plans: the leg they belong to and the
  // answers; (set later) planMargin: the margin they keep, pendingKey: the request on its
  // way.  The tool chosen and the circle and line chosen in it; (set later) radiusTouched,
  // lineTouched: chosen by hand, kept across a new leg
  leg: null, ws: null, circles: null, lines: null,
  mode: "circle", domain: null, radiusIndex: 0, lineIndex: 0,
  // the drawing tool; (set later) viewFrozen: a drag holds the plot's scale
  draw: { kind: "free", points: [], closed: false, finished: false, smooth: null, leaves: null,
          circle: null, line: null, fit: null, drag: -1, cursor: null, live: null, hint: "" },
  // the last verdict and its uPlot plots; (set later) validatedTrajectory, validatedLimits:
  // what it was asked for, poseT: the time the 2D leg is drawn at
  validation: null, validatedKey: null, plots: [],
  // what the leg player plays, the pose to draw when it is the form's, the form locked
  // meanwhile; (set later) seekDrag: the time slider held, legFrame: the leg's next frame
  run: null, livePose: null, locked: false,
  inputT0: null,
  // the patient chosen (patients.js); (set later) patientCode, patientVersion, planId
  patientId: null,
};

// the test hook: tests read the state, and how many redraws the workspace had and how long
// the last one took from an edit (workspace.js), how often the form was locked (playback.js)
window.__rc = { redraws: 0, lastRedrawMs: null, state: S };

export const $ = (id) => document.getElementById(id);
// the status line under the header: what the page did last, ok or bad
export function status(msg, kind) { const el = $("status"); el.textContent = msg || ""; el.className = "status " + (kind || ""); }
