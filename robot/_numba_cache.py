"""Where numba keeps the compiled passes: a folder named after the code they are compiled from.

numba's ``cache=True`` keys a compiled function on the file that defines it: its
modification time and size.  A compiled pass inlines functions of other files (the ESCM
formulas of :mod:`robot.escm.kernels`, the dynamics of :mod:`robot.dynamics`), so after
a change there, or after an upgrade that changes them but not the pass's own file, the
old cached pass would still answer: a validator running formulas that are no longer the
code's.  So the cache folder is named after a digest of every source file of ``robot/``
that mentions numba (the only files a compiled pass can take code from: a compiled
function calls compiled functions only): a change to any of them gives a new folder, and
the passes compile afresh on first use.  In ``robot/__pycache__`` (the default) folders
of other digests are removed; a shared parent (the user's cache folder, a
``NUMBA_CACHE_DIR`` the user set) keeps them, as other installs may be using them.

Set before numba reads its configuration (``robot/__init__`` imports this first); a
``NUMBA_CACHE_DIR`` the user set is kept as the parent folder.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import sys
from pathlib import Path

__all__ = ["ROBOT_DIR", "kernel_sources", "digest", "cache_dir", "use"]

ROBOT_DIR = Path(__file__).resolve().parent
PREFIX = "numba-"


def kernel_sources(root: Path = ROBOT_DIR) -> list[Path]:
    """The source files a compiled pass can take code from: every ``.py`` under ``root``
    that mentions numba, in a fixed order."""
    out = []
    for path in sorted(root.rglob("*.py")):
        if "__pycache__" in path.parts:
            continue
        try:
            if "numba" in path.read_text(encoding="utf-8"):
                out.append(path)
        except OSError:  # pragma: no cover - an unreadable file compiles nothing
            continue
    return out


def digest(paths: list[Path], root: Path = ROBOT_DIR) -> str:
    """16 hex digits of sha256 over the files' names (relative to ``root``) and contents."""
    h = hashlib.sha256()
    for path in paths:
        h.update(path.relative_to(root).as_posix().encode())
        h.update(b"\0")
        h.update(path.read_bytes())
        h.update(b"\0")
    return h.hexdigest()[:16]


def _writable(folder: Path) -> bool:
    try:
        folder.mkdir(parents=True, exist_ok=True)
        probe = folder / f".probe-{os.getpid()}"
        probe.write_bytes(b"")
        probe.unlink()
        return True
    except OSError:
        return False


def cache_dir(root: Path = ROBOT_DIR, parent: Path | None = None) -> Path:
    """The folder for the compiled passes of the code under ``root``: ``parent`` (default
    ``robot/__pycache__``, or the user's cache folder where that is read-only) /
    ``numba-<digest>``."""
    name = PREFIX + digest(kernel_sources(root), root)
    if parent is not None:
        return Path(parent) / name
    here = root / "__pycache__"
    if _writable(here):
        return here / name
    return Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "rehab-console" / name


def _remove_others(folder: Path) -> None:
    for other in folder.parent.glob(PREFIX + "*"):
        if other != folder and other.is_dir():
            shutil.rmtree(other, ignore_errors=True)


def use() -> Path:
    """Point numba's cache at :func:`cache_dir` (once per process, before any pass is
    compiled or loaded) and, in this checkout's ``robot/__pycache__``, remove the folders
    of other digests beside it.

    A ``NUMBA_CACHE_DIR`` the user set is the parent folder (kept for child processes in
    ``REHAB_CONSOLE_NUMBA_PARENT``); one this module set (a ``numba-`` folder inherited
    from a parent process, maybe of another checkout) is not: each process names its own."""
    user = os.environ.get("REHAB_CONSOLE_NUMBA_PARENT")
    given = os.environ.get("NUMBA_CACHE_DIR")
    if not user and given and not Path(given).name.startswith(PREFIX):
        user = given
    folder = cache_dir(parent=Path(user) if user else None)
    if user:
        os.environ["REHAB_CONSOLE_NUMBA_PARENT"] = user
    os.environ["NUMBA_CACHE_DIR"] = str(folder)
    if "numba" in sys.modules:  # numba read its configuration already: read it again
        from numba.core import config

        config.reload_config()
    if folder.parent == ROBOT_DIR / "__pycache__":  # this checkout's own: no one else's
        _remove_others(folder)
    return folder
