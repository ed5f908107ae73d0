// The workspace plot's labels kept whole inside the plot (issue 14: "knee straightest" ran
// off the right edge at 1024x768). Called once the plot (main.js drawAll) is drawn:
// - a grid number that would be cut is left out (moving it would put it by the wrong line);
// - the axes caption and the named labels (the arcs, the start corner, the hip) are moved
//   into the part of the SVG the page shows, and an arc's label that would cover a label
//   already placed is moved aside by the least distance that clears it.
// Every box is read first (one layout), then the labels are moved: no layout per label.
"use strict";

const GAP_PX = 3; // room kept between a named label and the plot's edge, and between two labels

// the plot's visible box in the SVG's user units (y down, the labels' own frame)
function visibleBox(svg, gap) {
  const m = svg.getScreenCTM();
  if (!m || !m.a) return null;
  const r = svg.getBoundingClientRect(), cs = getComputedStyle(svg);
  const k = 1 / m.a, inv = m.inverse();
  const at = (x, y) => new DOMPoint(x, y).matrixTransform(inv);
  const a = at(r.left + parseFloat(cs.borderLeftWidth) + gap, r.top + parseFloat(cs.borderTopWidth) + gap);
  const b = at(r.right - parseFloat(cs.borderRightWidth) - gap, r.bottom - parseFloat(cs.borderBottomWidth) - gap);
  return { l: a.x, t: a.y, r: b.x, b: b.y, k };
}

const boxOf = (t) => { const b = t.getBBox(); return { l: b.x, t: b.y, r: b.x + b.width, b: b.y + b.height }; };
const moved = (b, dx, dy) => ({ l: b.l + dx, t: b.t + dy, r: b.r + dx, b: b.b + dy });
const inside = (b, v) => b.l >= v.l - 1e-9 && b.r <= v.r + 1e-9 && b.t >= v.t - 1e-9 && b.b <= v.b + 1e-9;
const hits = (a, b, g) => a.l < b.r + g && b.l < a.r + g && a.t < b.b + g && b.t < a.b + g;

// the least shift that brings b inside v along one axis (0 when it fits or cannot)
function into(lo, hi, vlo, vhi) {
  if (hi - lo > vhi - vlo) return vlo - lo; // wider than the plot: its start at the edge
  return lo < vlo ? vlo - lo : hi > vhi ? vhi - hi : 0;
}

// the shifts that clear `b` of every box in `placed` (each by the least move along x or y),
// nearest first; the first inside the plot wins
function clear(b, placed, v, g) {
  const blocking = placed.filter((p) => hits(b, p, g));
  if (!blocking.length) return [0, 0];
  const tries = [];
  for (const p of blocking) {
    tries.push([0, p.b + g - b.t], [0, p.t - g - b.b], [p.r + g - b.l, 0], [p.l - g - b.r, 0]);
  }
  tries.sort((x, y) => Math.hypot(...x) - Math.hypot(...y));
  for (const [dx, dy] of tries) {
    const c = moved(b, dx, dy);
    if (inside(c, v) && !placed.some((p) => hits(c, p, g))) return [dx, dy];
  }
  return [0, 0]; // nowhere free: stay inside the plot, where it was
}

export function fitLabels(svg) {
  const v = visibleBox(svg, GAP_PX), edge = visibleBox(svg, 0); // (a grid number may touch the edge)
  if (!v) return;
  const grid = [...svg.querySelectorAll("text.grid-label")];
  const numbers = grid.filter((t) => /^-?\d+$/.test(t.textContent));
  const named = [...grid.filter((t) => !numbers.includes(t)), ...svg.querySelectorAll("#ws-labels text")];
  // the arcs' labels last: they give way to the fixed ones (the caption, the corner, the hip)
  named.sort((a, b) => a.hasAttribute("data-arc") - b.hasAttribute("data-arc"));
  const numberBoxes = numbers.map(boxOf), namedBoxes = named.map(boxOf);
  numbers.forEach((t, i) => { if (!inside(numberBoxes[i], edge)) t.remove(); });
  const placed = [], g = GAP_PX * v.k;
  named.forEach((t, i) => {
    let b = namedBoxes[i];
    b = moved(b, into(b.l, b.r, v.l, v.r), into(b.t, b.b, v.t, v.b));
    const [dx, dy] = t.hasAttribute("data-arc") ? clear(b, placed, v, g) : [0, 0];
    b = moved(b, dx, dy);
    placed.push(b);
    const ox = b.l - namedBoxes[i].l, oy = b.t - namedBoxes[i].t;
    if (ox || oy) {
      t.setAttribute("x", parseFloat(t.getAttribute("x")) + ox);
      t.setAttribute("y", parseFloat(t.getAttribute("y")) + oy);
    }
  });
}
