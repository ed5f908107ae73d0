"""The compiled passes' cache is named after the code they are compiled from
(robot/_numba_cache.py): a change to a file a pass inlines from gives fresh passes, never
the old compiled code."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

from robot import _fast, _numba_cache

ROBOT = Path(_numba_cache.__file__).resolve().parent


def test_the_cache_of_this_process_is_the_folder_named_after_the_kernel_sources():
    folder = Path(os.environ["NUMBA_CACHE_DIR"])
    assert folder.name == _numba_cache.PREFIX + _numba_cache.digest(_numba_cache.kernel_sources())
    assert Path(_fast.joint_pass._cache._cache_path).is_relative_to(folder)


def _copy_robot(tmp_path: Path) -> Path:
    dst = tmp_path / "robot"
    shutil.copytree(ROBOT, dst, ignore=shutil.ignore_patterns("__pycache__"))
    return dst


def test_the_digest_follows_every_file_that_mentions_numba_and_no_other(tmp_path):
    root = _copy_robot(tmp_path)
    sources = {p.relative_to(root).as_posix() for p in _numba_cache.kernel_sources(root)}
    assert {"_fast.py", "dynamics.py", "escm/kernels.py", "sim/_physics.py"} <= sources
    before = _numba_cache.cache_dir(root, parent=tmp_path)
    kernels = root / "escm" / "kernels.py"
    kernels.write_text(kernels.read_text() + "\n# a changed formula\n")
    after = _numba_cache.cache_dir(root, parent=tmp_path)
    assert after != before
    plans = root / "plans" / "circles.py"  # compiled code never comes from here
    plans.write_text(plans.read_text() + "\n# a comment\n")
    assert _numba_cache.cache_dir(root, parent=tmp_path) == after


def test_the_folders_of_other_digests_are_removed_and_this_one_kept(tmp_path):
    keep = tmp_path / "numba-aaaa"
    old = tmp_path / "numba-bbbb"
    other = tmp_path / "mine"
    for d in (keep, old, other):
        d.mkdir()
    _numba_cache._remove_others(keep)
    assert keep.is_dir() and other.is_dir() and not old.exists()


PASS = '''
from numba import njit
from robot._probe_inlined import value

@njit(cache=True)
def compiled():
    return value()
'''
INLINED = '''
from numba import njit

@njit(inline="always")
def value():
    return {n}
'''
RUN = "from robot._probe_pass import compiled; print(compiled())"


def test_a_changed_inlined_function_is_compiled_afresh_not_read_from_the_old_cache(tmp_path):
    """The bug this guards against: numba's own cache key is the defining file only, so
    with the pass's file unchanged the old compiled code (value 1) would answer again."""
    root = _copy_robot(tmp_path)
    (root / "_probe_pass.py").write_text(textwrap.dedent(PASS))
    env = {k: v for k, v in os.environ.items()
           if k not in ("NUMBA_CACHE_DIR", "REHAB_CONSOLE_NUMBA_PARENT")}
    env["PYTHONPATH"] = str(tmp_path)

    def run(n: int) -> str:
        (root / "_probe_inlined.py").write_text(textwrap.dedent(INLINED.format(n=n)))
        p = subprocess.run([sys.executable, "-c", RUN], cwd=tmp_path, env=env,
                           capture_output=True, text=True, timeout=300)
        assert p.returncode == 0, p.stderr[-3000:]
        return p.stdout.strip()

    assert run(1) == "1"
    cached = list(root.rglob("*.nbi"))
    assert cached, "the first run left no cache: the test would prove nothing"
    assert run(2) == "2"
    assert len(list((root / "__pycache__").glob("numba-*"))) == 1  # the old folder is gone


def test_a_shared_cache_folder_keeps_the_other_installs_folders(tmp_path):
    """A NUMBA_CACHE_DIR the user set may serve several installs: each keeps its folder."""
    other = tmp_path / "numba-0123456789abcdef"
    other.mkdir()
    env = {k: v for k, v in os.environ.items() if k != "REHAB_CONSOLE_NUMBA_PARENT"}
    env["NUMBA_CACHE_DIR"] = str(tmp_path)
    p = subprocess.run([sys.executable, "-c", "import os, robot; print(os.environ['NUMBA_CACHE_DIR'])"],
                       env=env, capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr[-2000:]
    mine = Path(p.stdout.strip())
    assert mine.parent == tmp_path and mine.name.startswith(_numba_cache.PREFIX) and mine != other
    assert other.is_dir()
