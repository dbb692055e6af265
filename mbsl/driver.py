"""From a file on disk to a compiled System: the one entry point for the CLI and tests."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Optional

from .errors import MbslError, Note
from .frontend.mbs import append_sections, check_file_size, decode, parse, parse_sections
from .ir import System
from .passes import Options, apply_pipeline, run_pipeline

#: The input formats: ``--from`` names, and the file extensions that choose them.
FRONTENDS = ("mbs", "cuik", "urdf", "world")


def frontend_for(path: str, frontend: Optional[str] = None) -> str:
    """The input format: the one asked for, else by extension (.cuik; .urdf, and .xacro to
    say it needs expanding), else MBSL."""
    if frontend is not None:
        if frontend not in FRONTENDS:
            raise MbslError(f"unknown input format '{frontend}'; the formats are "
                            + ", ".join(FRONTENDS))
        return frontend
    lower = path.lower()
    if lower.endswith(".cuik"):
        return "cuik"
    if lower.endswith((".urdf", ".xacro")):
        return "urdf"
    if lower.endswith(".world"):
        return "world"
    return "mbs"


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
    """A file's text, its size checked before it is read (a huge file is refused in
    bounded time), decoded as its format does."""
    kind = frontend_for(path, frontend)
    if kind == "urdf":
        from .frontend import urdf
        urdf.check_not_xacro(path)
        urdf.check_size(path)
    elif kind == "world":
        from .frontend import world
        world.check_size(path)
    elif kind == "cuik":
        # a generated system can be large: a 1,000-link chain's is about 1 MB
        check_file_size(path, 16 * 2 ** 20, "CUIK")
    else:
        check_file_size(path)
    data = read_bytes(path)
    if kind == "cuik":
        from .frontend import cuik
        return cuik.decode(path, data)
    if kind == "world":
        from .frontend import world
        return world.decode(data)
    return decode(path, data)


def compile_text(text: str, file: str = "<input>", options: Options = Options(),
                 frontend: Optional[str] = None, base: Optional[str] = None,
                 tip: Optional[str] = None, on_import=None) -> System:
    """Compile source text; the format is ``frontend`` or chosen by the file's extension.
    options.sections (--section) are appended to the file's statements: a front end that
    writes MBSL text and compiles it here gets them the same way. ``base`` and ``tip``
    choose the chain of a URDF robot (links; default the root and the end of the longest
    chain)."""
    kind = frontend_for(file, frontend)
    if (base is not None or tip is not None) and kind != "urdf":
        raise MbslError("--base and --tip choose the chain of a URDF robot; this is "
                        + {"cuik": "a CUIK system", "world": "a CuikSuite .world file"}.get(
                            kind, "an MBSL file"), file=file)
    if kind == "urdf":
        return compile_urdf(text, file, options, base, tip, on_import)
    if kind == "world":
        return compile_world(text, file, options, on_import)
    if kind == "cuik":
        if options.faces:
            raise MbslError("--faces splits a system by its limit statements; a CUIK system "
                            "holds its limits as equations already (give the .mbs, .urdf "
                            "or .world file it came from)", file=file)
        from .frontend import cuik
        system = cuik.load(text, file, options.wrt)
        system = _cuik_roles(system, options, file)
        if options.sections:
            system = _cuik_sections(system, options.sections)
        return apply_pipeline(system, options)
    return run_pipeline(append_sections(parse(text, file), options.sections), options)


def _cuik_roles(system: System, options: Options, file: str) -> System:
    """--output/--input on a .cuik system: its variables, by name (CUIK has no roles)."""
    if not options.outputs and not options.inputs:
        return system
    names = {v.name for v in system.variables}
    found = {}
    for role, given in (("output", options.outputs), ("input", options.inputs)):
        for n in given:
            if n not in names:
                import difflib
                close = difflib.get_close_matches(n, sorted(names), n=1)
                raise MbslError(f"--{role} names '{n}', which is not a variable of the CUIK "
                                "system" + (f"; did you mean '{close[0]}'?" if close else ""),
                                file=file)
        found[role] = tuple(dict.fromkeys(given))
    return system.replace(outputs=system.outputs + found.get("output", ()),
                          inputs=system.inputs + found.get("input", ()))


def _cuik_sections(system: System, texts) -> System:
    """--section on an imported .cuik system: the texts in MBSL's syntax, over the file's
    variables and constants."""
    from .passes.lower import sections_of_system
    items, sources = parse_sections(texts)
    return sections_of_system(system, items, sources)


def imported_name(file: str) -> str:
    """The name the MBSL text of a URDF file goes by in spans (never shown: relocate)."""
    return f"<{file} as MBSL>"


def compile_urdf(text: str, file: str, options: Options = Options(),
                 base: Optional[str] = None, tip: Optional[str] = None,
                 on_import=None) -> System:
    """A URDF robot through its MBSL text: every diagnostic located in the URDF file, the
    import's notes first. on_import(imported, name) is called with the MBSL text (the CLI
    relocates later diagnostics with it)."""
    from .frontend import urdf
    imported = urdf.import_text(text, file, base, tip)
    return _compile_imported(imported, urdf.relocate, file, options, on_import)


def compile_world(text: str, file: str, options: Options = Options(),
                  on_import=None) -> System:
    """A CuikSuite .world file through its MBSL text (as compile_urdf)."""
    import re
    from .frontend import world
    wanted = {re.split(r"[.]", q.strip())[0] for q in
              tuple(options.wrt or ()) + tuple(options.outputs) + tuple(options.inputs)}
    for section in options.sections:
        wanted |= set(re.findall(r"[A-Za-z_][A-Za-z0-9_]*", section))
    imported = world.import_text(text, file, wanted=wanted)
    try:
        system = _compile_imported(imported, world.relocate, file, options, on_import)
        if imported.shapes and system.mechanism is not None:
            # the links' cylinders, spheres, boxes: for draw (the text has them as comments)
            import dataclasses
            system = system.replace(mechanism=dataclasses.replace(
                system.mechanism, shapes=imported.shapes))
        return system
    except MbslError as err:
        d = err.diagnostic
        if imported.plane is None or "in a planar mechanism" not in d.message:
            raise
        # CuikSuite names world coordinates: say which the plane's x and y are
        note = Note(f"{os.path.basename(file)} is imported as a planar linkage: its x and y "
                    f"are world {imported.plane.name(imported.plane.e1)} and "
                    f"{imported.plane.name(imported.plane.e2)}", imported.robot_span)
        raise MbslError(d.message, d.span, d.notes + (note,), d.file) from None


def _compile_imported(imported, relocate, file: str, options: Options, on_import) -> System:
    """The MBSL text a front end wrote, through the ordinary path: every diagnostic
    relocated into the source file, the import's notes first. on_import(imported, name)
    is called with the text (the CLI relocates later diagnostics with it)."""
    mbs_file = imported_name(file)
    if on_import is not None:
        on_import(imported, mbs_file)
    try:
        system = run_pipeline(append_sections(parse(imported.text, mbs_file),
                                              options.sections), options)
    except MbslError as err:
        d = relocate(err.diagnostic, imported, mbs_file)
        raise MbslError(d.message, d.span, d.notes, d.file) from None
    warnings = tuple(relocate(w, imported, mbs_file) for w in system.warnings)
    return system.replace(warnings=imported.notes + warnings, file=file)


def compile_file(path: str, options: Options = Options(), text: Optional[str] = None,
                 frontend: Optional[str] = None, base: Optional[str] = None,
                 tip: Optional[str] = None) -> System:
    if text is None:
        text = read_source(path, frontend)
    return compile_text(text, path, options, frontend, base, tip)
