"""Every module of robot/ and app/ imports on its own, first, in a fresh interpreter: no
import order is needed (``from robot.sim import SimParams`` before ``import
robot.links`` used to be a circular ImportError)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


#: the packages and the modules other code enters by (each import is a fresh interpreter,
#: a few seconds: the whole tree would take minutes)
ENTRY = ["robot.sim", "robot.links", "robot.links.sim", "robot.links.ros2", "robot.runs",
         "robot.played", "app.main"]


@pytest.mark.parametrize("module", ENTRY)
def test_a_module_imports_first_in_a_fresh_interpreter(module):
    assert (ROOT / module.replace(".", "/")).with_suffix(".py").exists() or \
        (ROOT / module.replace(".", "/") / "__init__.py").exists()
    r = subprocess.run([sys.executable, "-c", f"import {module}"], capture_output=True,
                       text=True, cwd=ROOT, timeout=300)
    assert r.returncode == 0, r.stderr


@pytest.mark.parametrize("stmt", ["from robot.sim import SimParams",
                                  "from robot.links import SimLink, RuntimeGuard"])
def test_the_sim_and_the_links_import_in_either_order(stmt):
    r = subprocess.run([sys.executable, "-c", stmt], capture_output=True, text=True, cwd=ROOT,
                       timeout=300)
    assert r.returncode == 0, r.stderr


def _imports_of(path: Path, package: str) -> set[str]:
    """The absolute names of the modules ``path`` (a module of ``package``) imports from,
    relative imports resolved, the lazy ones inside functions included."""
    import ast

    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
                if not node.module:  # ``from . import x``: x may be a module of the package
                    out.update(f"{mod}.{a.name}" for a in node.names)
            else:
                mod = node.module or ""
            out.add(mod)
    return out


def test_no_route_module_imports_another_route_module():
    """app/routes is a layer: each module parses, calls app/services (or app/*), answers."""
    routes = sorted(p for p in (ROOT / "app" / "routes").glob("*.py") if p.name != "__init__.py")
    assert len(routes) > 10
    names = {f"app.routes.{p.stem}" for p in routes}
    found = {p.name: sorted(_imports_of(p, "app.routes") & names) for p in routes}
    assert {k: v for k, v in found.items() if v} == {}


def test_no_service_and_no_app_module_outside_the_routes_imports_a_route_module():
    """The direction is routes -> services -> the rest of app -> robot: a service, the
    viewer proxy or the playback controls never reach back into app/routes (app.main, which
    wires the routers, is the one exception)."""
    app_dir = ROOT / "app"
    mods = [p for p in app_dir.rglob("*.py")
            if "routes" not in p.relative_to(app_dir).parts and p.name not in ("main.py", "__main__.py")]
    assert any(p.parent.name == "services" for p in mods)
    bad = {}
    for p in mods:
        rel = p.relative_to(ROOT).with_suffix("")
        package = ".".join(rel.parts[:-1])  # a module's package; an __init__'s is its own folder
        hits = sorted(m for m in _imports_of(p, package) if m == "app.routes" or m.startswith("app.routes."))
        if hits:
            bad[str(p.relative_to(ROOT))] = hits
    assert bad == {}
