"""Locate the grammar and the templates, in a wheel or in a checkout.

In an installed wheel they travel inside the package (``mbsl/grammar``,
``mbsl/templates``, mapped from the top-level folders by pyproject.toml); in a
source checkout they are the top-level ``grammar/`` and ``templates/``.
"""

from __future__ import annotations

import hashlib
import os
import sys
from pathlib import Path
from typing import Optional

_PACKAGE = Path(__file__).resolve().parent


def _find(folder: str) -> Path:
    for candidate in (_PACKAGE / folder, _PACKAGE.parent / folder):
        if candidate.is_dir():
            return candidate
    raise RuntimeError(f"mbsl is installed without its {folder}/ folder")


def grammar_path(name: str = "mbsl.lark") -> Path:
    return _find("grammar") / name


def templates_dir() -> Path:
    return _find("templates")


def cache_dir() -> Optional[Path]:
    """The folder of the parsers' tables, $XDG_CACHE_HOME/mbslc/parsers or
    ~/.cache/mbslc/parsers (beside mbslc sweep's results), made if missing; None where it
    cannot be (no home, a read-only one)."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    folder = Path(base) / "mbslc" / "parsers"
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    return folder if os.access(folder, os.W_OK | os.R_OK | os.X_OK) else None


def lark_parser(name: str = "mbsl.lark", **options):
    """Lark(grammar name, **options), its LALR tables cached (Lark's cache=, a file in
    cache_dir()): building them from the grammar is 70 ms of every mbslc run, loading them
    5. Lark checks the file against a hash of the grammar, the options and its own version,
    and builds the tables anew (rewriting the file) where they differ or the file cannot be
    read; without a cache folder (a read-only home) it builds them every time. The file is
    in the user's folder, not the package's: an installed package may be read-only."""
    from lark import Lark
    text = grammar_path(name).read_text(encoding="utf-8")
    folder = cache_dir()
    cache = False
    if folder is not None:  # one file per grammar and options: parsers do not overwrite
        key = hashlib.sha256(repr(sorted(options.items())).encode("utf-8")).hexdigest()[:12]
        cache = str(folder / f"{Path(name).stem}-{key}-py{sys.version_info[0]}"
                             f"{sys.version_info[1]}.lark")
    return Lark(text, cache=cache, **options)
