"""Every benchmark figure of two checkouts, measured side by side in one run.

``python -m bench.side_by_side --old DIR [--new DIR] [--rounds N] [module ...]`` runs
``python -m bench <module>`` in the old and the new checkout in turns (old, new, new, old,
old, new, ...: each checkout as often first as second), each with its own code and this
virtual environment, and pairs the figures they print:

* a figure is a number on a printed line (not a URL's: a server's port is no figure); its
  name is the module, the table title above
  it and the line with every number replaced by ``#`` (so "circle  12.3 ms  0.8" and
  "circle  11.9 ms  0.7" are the same line), and its place on that line;
* each checkout's value is the median over its rounds; the ratio is new / old;
* ``noise`` is the spread of the old checkout's own rounds (largest / smallest - 1), the
  change one would see between two runs of the same code on this machine;
* a line printed by one checkout only (a benchmark added, renamed or re-worded) is
  listed apart, never paired by guess.

Figures, not assertions: the table says which figures moved by more than ``--tolerance``
(10 % by default) and by how much.  Numbers that are not timings (counts, published
values) come out with ratio 1 when nothing changed, so a moved one is worth a look too.
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import time
from collections import defaultdict
from pathlib import Path

from . import MODULES
from ._util import ROOT, table

NUMBER = re.compile(r"(?<![\w.])[-+]?(?:\d+(?:[.,]\d+)*(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?(?![\w])")


def figures(module: str, text: str, lines: dict | None = None
            ) -> dict[tuple[str, str, str, int, int], float]:
    """The figures of one module's output: {(module, title, line shape, nth such line,
    place on the line): value}; ``lines`` (if given) gets each (module, title, shape, nth)'s
    line as printed."""
    out: dict[tuple[str, str, str, int, int], float] = {}
    title = ""
    seen: dict[tuple[str, str], int] = defaultdict(int)
    for raw in text.splitlines():
        line = raw.rstrip()
        if not line.strip() or set(line.strip()) <= {"-", " ", "="} or "://" in line:
            continue  # blank, a rule, or a server's banner (its port is no figure)
        values = []
        for m in NUMBER.finditer(line):
            try:
                values.append(float(m.group().replace(",", "")))
            except ValueError:
                values.append(None)
        shape = re.sub(r"\s+", " ", NUMBER.sub("#", line)).strip()
        if not values:
            title = shape           # a title or a header: the name of what follows
            continue
        n = seen[(title, shape)]
        seen[(title, shape)] += 1
        if lines is not None:
            lines.setdefault((module, title, shape, n), re.sub(r"\s+", " ", line).strip())
        for place, v in enumerate(values):
            if v is not None:
                out[(module, title, shape, n, place)] = v
    return out


def run(checkout: Path, module: str, timeout_s: float) -> tuple[str, float]:
    env = {**os.environ, "PYTHONPATH": str(checkout)}
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-m", "bench", module], cwd=checkout, env=env,
                       capture_output=True, text=True, timeout=timeout_s)
    if p.returncode != 0:
        raise BenchFailed(f"{checkout}: python -m bench {module} failed ({p.returncode}): "
                          + (p.stderr.strip().splitlines() or ["no message"])[-1][:300])
    return p.stdout, time.perf_counter() - t0


class BenchFailed(RuntimeError):
    """A benchmark module that did not run to its end in one of the checkouts."""


def _ratio(a: float, b: float) -> float | None:
    if a == b:
        return 1.0
    if a == 0 or (a < 0) != (b < 0):
        return None
    return b / a


def compare(old: Path, new: Path, modules: list[str], rounds: int, tolerance: float,
            timeout_s: float) -> int:
    moved, paired, only, failed = [], 0, [], []
    printed: dict[tuple[str, str, str, int], str] = {}
    for module in modules:
        runs: dict[str, list[dict]] = {"old": [], "new": []}
        try:
            for r in range(rounds):
                order = [("old", old), ("new", new)] if r % 2 == 0 else [("new", new), ("old", old)]
                for which, where in order:
                    text, secs = run(where, module, timeout_s)
                    runs[which].append(figures(module, text, printed))
                    print(f"  {module}: {which} round {r + 1} in {secs:.0f} s", flush=True)
        except (BenchFailed, subprocess.TimeoutExpired) as e:
            print(f"  {module}: not compared: {e}", flush=True)
            failed.append((module, str(e)))
            continue
        keys_old = set.intersection(*(set(f) for f in runs["old"]))
        keys_new = set.intersection(*(set(f) for f in runs["new"]))
        shapes_old = {k[:4] for k in keys_old}
        shapes_new = {k[:4] for k in keys_new}
        only += [("old only", k) for k in sorted(shapes_old - shapes_new)]
        only += [("new only", k) for k in sorted(shapes_new - shapes_old)]
        for k in sorted(keys_old & keys_new):
            a = statistics.median(f[k] for f in runs["old"])
            b = statistics.median(f[k] for f in runs["new"])
            olds = [f[k] for f in runs["old"]]
            lo, hi = min(olds), max(olds)
            noise = (hi / lo - 1.0) if lo > 0 and hi > 0 else (0.0 if lo == hi else None)
            ratio = _ratio(a, b)
            paired += 1
            if ratio is None or abs(ratio - 1.0) > tolerance:
                moved.append((k, a, b, ratio, noise))
    print(f"\n{paired} figures paired over {len(modules) - len(failed)} module(s), {rounds} round(s) each; "
          f"{len(moved)} moved by more than {tolerance:.0%} (new / old)")
    if moved:
        table("Figures that moved (old and new: medians of their rounds)",
              ["module", "table", "line (as first printed)", "#", "old", "new", "new/old",
               "noise (old/old)"],
              [[m.removeprefix("bench."), t[:36], printed[(m, t, s, n)][:56], str(p + 1),
                f"{a:.4g}", f"{b:.4g}", "-" if r is None else f"{r:.3f}",
                "-" if z is None else f"{z:.1%}"]
               for (m, t, s, n, p), a, b, r, z in moved])
    if only:
        table("Lines printed by one checkout only (not paired)", ["which", "module", "table", "line"],
              [[w, m.removeprefix("bench."), t[:36], printed[(m, t, s, n)][:70]]
               for w, (m, t, s, n) in only])
    if failed:
        table("Modules not compared (they failed in a checkout)", ["module", "why"],
              [[m.removeprefix("bench."), why[:150]] for m, why in failed])
    return 1 if failed else 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench.side_by_side", description=__doc__.split("\n")[0])
    ap.add_argument("--old", type=Path, required=True, help="the checkout measured as before")
    ap.add_argument("--new", type=Path, default=ROOT, help="the checkout measured as after (this one)")
    ap.add_argument("--rounds", type=int, default=2, help="runs of each module per checkout (>= 1)")
    ap.add_argument("--tolerance", type=float, default=0.10, help="a figure moved past this share")
    ap.add_argument("--timeout", type=float, default=1800.0, help="seconds one module may take")
    ap.add_argument("modules", nargs="*", help="parts of module names (default: every module)")
    a = ap.parse_args(argv)
    if a.rounds < 1:
        ap.error("--rounds must be at least 1")
    for d in (a.old, a.new):
        if not (d / "bench" / "__main__.py").is_file():
            ap.error(f"{d} is not a checkout of this project (no bench/__main__.py)")
    mods = [m for m in MODULES if not a.modules or any(o in m for o in a.modules)]
    if not mods:
        ap.error(f"no benchmark module matches {a.modules}; modules: {', '.join(MODULES)}")
    return compare(a.old.resolve(), a.new.resolve(), [m.removeprefix("bench.") for m in mods],
                   a.rounds, a.tolerance, a.timeout)


if __name__ == "__main__":
    raise SystemExit(main())
