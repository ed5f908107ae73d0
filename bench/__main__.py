"""``python -m bench``: run every benchmark and print its tables."""

from __future__ import annotations

import importlib
import sys
import time

from . import MODULES


def main() -> int:
    only = sys.argv[1:]
    for name in MODULES:
        if only and not any(o in name for o in only):
            continue
        try:
            mod = importlib.import_module(name)
        except ModuleNotFoundError as e:
            if e.name == name:
                continue
            raise
        print(f"\n===== {name} =====", flush=True)
        t0 = time.perf_counter()
        fn = mod.main
        fn([]) if fn.__code__.co_argcount else fn()
        print(f"({time.perf_counter() - t0:.1f} s)", flush=True)
    return 0


raise SystemExit(main())
