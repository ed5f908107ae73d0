"""The pages' message catalogues (static/i18n/<lang>.json) read in Python, for text the
server draws itself in the page's language: the 3D views' GUI panels.  The same files
and the same ``{name}`` placeholders as static/js/lib/i18n.js; English when a key or a
language is missing."""

from __future__ import annotations

import functools
import json
import re
from pathlib import Path
from typing import Any

__all__ = ["LANGUAGES", "catalogue", "language", "text"]

LANGUAGES = ("en", "zh")
_DIR = Path(__file__).resolve().parent.parent / "static" / "i18n"
_PLACEHOLDER = re.compile(r"\{(\w+)\}")


@functools.lru_cache(maxsize=len(LANGUAGES))
def catalogue(lang: str) -> dict[str, str]:
    """The catalogue of ``lang`` (one of :data:`LANGUAGES`), read once."""
    if lang not in LANGUAGES:
        raise ValueError(f"lang must be one of {', '.join(LANGUAGES)}, got {lang!r}")
    return json.loads((_DIR / f"{lang}.json").read_text(encoding="utf-8"))


def language(asked: Any) -> str:
    """``asked`` if it names a language, else English (a viewer URL's ?lang=)."""
    return asked if isinstance(asked, str) and asked in LANGUAGES else "en"


def text(lang: str, key: str, **params: Any) -> str:
    """The message ``key`` in ``lang`` with ``{name}`` replaced by ``params[name]`` (as
    t() in static/js/lib/i18n.js); the English one when ``lang`` lacks it; KeyError when
    neither has it."""
    s = catalogue(language(lang)).get(key)
    if s is None:
        s = catalogue("en")[key]
    return _PLACEHOLDER.sub(lambda m: str(params[m.group(1)]) if m.group(1) in params else m.group(0), s)
