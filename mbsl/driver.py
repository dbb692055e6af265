"""From a file on disk to a compiled System: the one entry point for the CLI and tests."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

from .errors import MbslError
from .frontend.mbs import append_sections, decode, parse, parse_sections
from .ir import System
from .passes import PIPELINE, Options, run_pipeline

#: The input formats: ``--from`` names, and the file extensions that choose them.
FRONTENDS = ("mbs", "cuik")


def frontend_for(path: str, frontend: Optional[str] = None) -> str:
    """The input format: the one asked for, else by extension (.cuik), else MBSL."""
    if frontend is not None:
        if frontend not in FRONTENDS:
            raise MbslError(f"unknown input format '{frontend}'; the formats are "
                            + ", ".join(FRONTENDS))
        return frontend
    return "cuik" if path.lower().endswith(".cuik") else "mbs"


def read_bytes(path: str) -> bytes:
    """A file's bytes; a missing or unreadable file is an error naming it."""
    try:
        return Path(path).read_bytes()
    except FileNotFoundError:
        raise MbslError("no such file", file=path) from None
    except IsADirectoryError:
        raise MbslError("is a directory, not a file", file=path) from None
    except OSError as exc:
        raise MbslError(f"cannot read the file: {exc.strerror}", file=path) from None


def read_source(path: str, frontend: Optional[str] = None) -> str:
    data = read_bytes(path)
    if frontend_for(path, frontend) == "cuik":
        from .frontend import cuik
        return cuik.decode(path, data)
    return decode(path, data)


def compile_text(text: str, file: str = "<input>", options: Options = Options(),
                 frontend: Optional[str] = None) -> System:
    """Compile source text; the format is ``frontend`` or chosen by the file's extension.
    options.sections (--section) are appended to the file's statements: a front end that
    writes MBSL text and compiles it here gets them the same way."""
    if frontend_for(file, frontend) == "cuik":
        from .frontend import cuik
        system = cuik.load(text, file, options.wrt)
        if options.sections:
            system = _cuik_sections(system, options.sections)
        for _name, fn, enabled in PIPELINE:
            if enabled(options):
                system = fn(system)
        return system
    return run_pipeline(append_sections(parse(text, file), options.sections), options)


def _cuik_sections(system: System, texts) -> System:
    """--section on an imported .cuik system: the texts in MBSL's syntax, over the file's
    variables and constants."""
    from .passes.lower import sections_of_system
    items, sources = parse_sections(texts)
    return sections_of_system(system, items, sources)


def compile_file(path: str, options: Options = Options(), text: Optional[str] = None,
                 frontend: Optional[str] = None) -> System:
    if text is None:
        text = read_source(path, frontend)
    return compile_text(text, path, options, frontend)
