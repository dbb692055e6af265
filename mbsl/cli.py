"""The ``mbslc`` command line.

    mbslc FILE [--target T] [-o OUT] [--wrt a,b] [--simplify] [--section 'EXPR = EXPR'] ...
    mbslc check FILE [--wrt a,b] [--simplify] [--section 'EXPR = EXPR']
    mbslc trace FILE [--wrt a,b] [--plot X,Y] [-o picture.png] [--csv points.csv] ...
    mbslc trace FILE --compare FILE.sol [-o overlay.png]
    mbslc draw FILE [-o picture.png] [--at points.csv [--row K]]
    mbslc sol FILE.sol [--plot X,Y] [-o boxes.png] [--csv boxes.csv] [--partial]
    mbslc solve FILE [--sigma S] [--cuik PATH] [--keep DIR] [-o boxes.png] [--csv boxes.csv]
    mbslc sweep FILE --section 'P.z = 0.8:1.6:9' [--section ...] [--workers N] [--solve] ...

Exit status: 0 on success, 1 for an error in the input (drawn with its
location), 2 for a usage error. The CLI catches :class:`MbslError` only.
"""

from __future__ import annotations

import argparse
import math
import os
import re
import shutil
import sys
import tempfile
from collections import Counter
from typing import Optional, Sequence

from . import __version__
from .errors import Diagnostic, MbslError, render, warning

# SymPy, Lark and Jinja2 are imported where they are needed (the compiler,
# the target registry), not here: `mbslc --version` starts without them.

SUBCOMMANDS = ("check", "trace", "sol", "solve", "draw", "import", "sweep")

DESCRIPTION = """\
Compile a mechanism description (.mbs) into the equations of its
singularities: the kinematic constraints Phi(q) = 0, joint limits as
equations with slack variables, and the Jacobian rank conditions
dPhi_z^T xi = 0, xi^T xi = 1 with respect to the variables of interest.
"""

EPILOG = """\
examples:
  mbslc examples/three_r.mbs                       CUIK input on stdout
  mbslc check robot.urdf --tip tool0               a robot's singularities from its URDF
  mbslc examples/three_r.mbs -o three_r.cuik --param   .cuik and .param for CUIK
  mbslc examples/three_r.mbs --target latex -o three_r.tex
  mbslc examples/planar_stewart.mbs --simplify --target python -o stewart.py
  mbslc check examples/three_r.mbs                 counts, partition, warnings
  mbslc check examples/three_r_joints.mbs --section 'P.x = 3'   as if the file ended in
                                                   'section P.x = 3' (every command)
  mbslc robot.cuik --wrt x,y -o robot_sing.cuik    add rank conditions to a CUIK system
  mbslc robot.cuik --target mbs -o robot.mbs       translate a CUIK system into MBSL

targets:
{targets}
"""


def _targets_help() -> str:
    from .targets import TARGETS
    return "\n".join(f"  {t.name:<8} {t.help}" for t in TARGETS.values())


def _wrt_list(text: str) -> tuple[str, ...]:
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    if not names:
        raise argparse.ArgumentTypeError("expected a comma-separated list of names, e.g. x,y")
    return names


def _seed(text: str) -> int:
    """--seed: an integer from 0 to 2**32 - 1 (numpy's random generators take no other)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got '{text}'") from None
    if not 0 <= value < 2 ** 32:
        raise argparse.ArgumentTypeError(f"the seed must be from 0 to {2 ** 32 - 1}, got {value}")
    return value


#: The options that name a file mbslc writes (-o, --csv) and the flag each is given as.
_OUTPUT_OPTIONS = (("output", "-o"), ("csv", "--csv"))


def _check_output_names(args, parser: argparse.ArgumentParser) -> None:
    """An empty output name is a usage error (it named a temporary file in the message);
    an output that is the input file is refused before anything is written."""
    for attr, flag in _OUTPUT_OPTIONS:
        value = getattr(args, attr, None)
        if value is None:
            continue
        if value == "":
            parser.error(f"{flag} needs a file name, got an empty one")
        if value != "-" and os.path.exists(value) and os.path.exists(args.file) \
                and os.path.samefile(value, args.file):
            raise MbslError(f"{flag} {value} is the input file: choose another name",
                            file=args.file)


SECTION_HELP = ("cut the singularity set as 'section EXPR = EXPR' at the end of the "
                "file would (after the rank conditions, never differentiated; it replaces a "
                "section of the file on the same quantity); repeatable, several "
                "comma-separated equations allowed, as --section 'P.z = 0.5' or --section "
                "'B.orientation = rot(x, 40*deg)'; for a .cuik file, over its variables and "
                "constants")


def _common(p: argparse.ArgumentParser, section_help: str = SECTION_HELP) -> None:
    p.add_argument("file", metavar="FILE",
                   help="the mechanism description (.mbs), a CUIK system (.cuik) to add "
                        "singularity conditions to, a robot's URDF file (.urdf) or a CuikSuite "
                        "mechanism (.world)")
    p.add_argument("--from", dest="frontend", choices=("mbs", "cuik", "urdf", "world"),
                   default=None,
                   help="input format (default: by extension, .cuik is cuik, .urdf urdf, "
                        ".world world, anything else mbs)")
    _chain_options(p)
    p.add_argument("--wrt", type=_wrt_list, metavar="NAMES",
                   help="variables of interest, comma-separated (angles stand for their cosine "
                        "and sine), or outputs, inputs, none; overrides the file's "
                        "'singular wrt'")
    _role_options(p)
    p.add_argument("--simplify", action="store_true",
                   help="eliminate the variables a limit defines explicitly (l = m + h*s, and "
                        "the cosine of a limited angle); never a variable of interest")
    p.add_argument("--section", action="append", default=[], metavar="'EXPR = EXPR'",
                   help=section_help)


def _role_options(p: argparse.ArgumentParser) -> None:
    # plural: -o/--output already names the output file
    p.add_argument("--outputs", dest="outputs", type=_wrt_list, metavar="QUANTITIES",
                   default=(),
                   help="outputs, comma-separated quantities (end_effector.x,end_effector.y), "
                        "added to the file's as 'output ...' at its end would be")
    p.add_argument("--inputs", dest="inputs", type=_wrt_list, metavar="QUANTITIES", default=(),
                   help="inputs (actuated joints), comma-separated, added to the file's")


def _chain_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--base", metavar="LINK",
                   help="URDF input: the link that becomes the ground (default: the root link)")
    p.add_argument("--tip", metavar="LINK",
                   help="URDF input: the end of the chain (default: the last moving link of "
                        "the longest chain; a fixed frame such as tool0 is allowed)")


def _check_chain_options(args, parser: argparse.ArgumentParser) -> None:
    """--base and --tip only for URDF input: else a usage error."""
    if getattr(args, "base", None) is None and getattr(args, "tip", None) is None:
        return
    from .driver import frontend_for
    try:
        kind = frontend_for(args.file, getattr(args, "frontend", None))
    except MbslError:
        return
    if kind != "urdf":
        given = "--base" if args.base is not None else "--tip"
        parser.error(f"{given} chooses the chain of a URDF robot (.urdf, or --from urdf); "
                     f"'{args.file}' is {'a CUIK system' if kind == 'cuik' else 'an MBSL file'}")


def import_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="mbslc import",
        description="Translate a robot's URDF file (the chain from --base to --tip) or a "
                    "CuikSuite .world file into an MBSL mechanism, one statement per line, "
                    "each with a comment naming its URDF element or .world line; the text "
                    "compiles to the same system as the file itself.")
    p.add_argument("file", metavar="FILE", help="the robot's URDF file, or a .world file")
    p.add_argument("--from", dest="frontend", choices=("urdf", "world"), default=None,
                   help="input format (default: by extension)")
    p.add_argument("--wrt", type=_wrt_list, metavar="QUANTITIES",
                   help="written as 'singular wrt ...' (.world files)")
    p.add_argument("--outputs", dest="outputs", type=_wrt_list, default=(),
                   metavar="QUANTITIES", help="written as 'output ...' (.world files)")
    p.add_argument("--inputs", dest="inputs", type=_wrt_list, default=(),
                   metavar="QUANTITIES", help="written as 'input ...' (.world files)")
    p.add_argument("-o", "--output", metavar="FILE.mbs", default="-",
                   help="output file; '-' or absent: standard output. Written only when the "
                        "import succeeds")
    _chain_options(p)
    return p


def _run_import(args, reporter: "_Reporter") -> int:
    from .driver import frontend_for, read_source
    from .frontend import urdf
    kind = args.frontend or frontend_for(args.file)
    if kind == "world":
        return _run_import_world(args, reporter)
    if args.wrt or args.outputs or args.inputs:
        raise MbslError("--wrt, --outputs and --input are written into the import of a .world "
                        "file; a URDF import chooses its roles (give --wrt when compiling)",
                        file=args.file)
    if kind in ("mbs", "cuik") and not args.file.lower().endswith(".xml"):
        raise MbslError("mbslc import reads a robot's URDF file (.urdf) or a CuikSuite .world file"
                        + ("; a CUIK system translates with --target mbs"
                           if frontend_for(args.file) == "cuik" else ""), file=args.file)
    if args.output != "-":
        if os.path.exists(args.output) and os.path.samefile(args.output, args.file):
            raise MbslError(f"-o {args.output} is the input file: choose another name",
                            file=args.file)
        _check_writable(args.output)
    text = read_source(args.file, "urdf")
    reporter.sources[args.file] = text
    imported = urdf.import_text(text, args.file, args.base, args.tip)
    return _write_imported(args, reporter, imported)


def _write_imported(args, reporter: "_Reporter", imported) -> int:
    """An importer's MBSL text: checked to parse, its notes shown, written to -o (atomic)
    or standard output."""
    from .frontend.mbs import parse
    parse(imported.text, args.output if args.output != "-" else "<imported>")  # must parse
    for n in imported.notes:
        reporter.show(n)
    if args.output == "-":
        sys.stdout.write(imported.text)
        sys.stdout.flush()
        return 0
    if not args.output.endswith(".mbs"):
        reporter.show(warning(f"mbslc import writes MBSL text, but the output is named "
                              f"'{args.output}'"))
    try:
        write_atomic(args.output, imported.text)
    except OSError as exc:
        raise MbslError(f"cannot write the output: {exc.strerror} ({exc.filename or ''})") from None
    return 0


def _run_import_world(args, reporter: "_Reporter") -> int:
    from .driver import read_source
    from .frontend import world
    if args.base is not None or args.tip is not None:
        raise MbslError("--base and --tip choose the chain of a URDF robot; this is a CuikSuite "
                        ".world file", file=args.file)
    if args.output != "-":
        if os.path.exists(args.output) and os.path.samefile(args.output, args.file):
            raise MbslError(f"-o {args.output} is the input file: choose another name",
                            file=args.file)
        _check_writable(args.output)
    text = read_source(args.file, "world")
    reporter.sources[args.file] = text
    roles = {"wrt": list(args.wrt or ()), "output": list(args.outputs),
             "input": list(args.inputs)}
    imported = world.import_text(text, args.file, roles)
    return _write_imported(args, reporter, imported)


def compile_parser() -> argparse.ArgumentParser:
    from .targets import TARGETS
    p = argparse.ArgumentParser(
        prog="mbslc", description=DESCRIPTION,
        epilog=EPILOG.format(targets=_targets_help()),
        formatter_class=argparse.RawDescriptionHelpFormatter)
    _common(p)
    p.add_argument("--target", "-t", choices=sorted(TARGETS), default="cuik",
                   help="output format (default: cuik)")
    p.add_argument("-o", "--output", metavar="OUT", default="-",
                   help="output file; '-' or absent: standard output. Written only when the "
                        "compilation succeeds")
    p.add_argument("--param", action="store_true",
                   help="cuik target: also write OUT.param beside OUT.cuik (needs -o FILE)")
    p.add_argument("--sigma", type=float, default=0.05, metavar="S",
                   help="cuik target: SIGMA for the .param file (default 0.05, the size of "
                        "the boxes CUIK returns)")
    p.add_argument("--fragment", action="store_true",
                   help="latex target: only the body, to \\input into a paper")
    p.add_argument("--faces", action="store_true",
                   help="cuik target: write one system per set of joint limits at a bound "
                        "into the folder -o DIR (NAME_interior.cuik, NAME_at_L.cuik, ...); "
                        "their solution sets together are the singularity set, and CUIK "
                        "finishes them sooner than the whole system (docs/cli.md)")
    p.add_argument("--version", action="version", version=f"mbslc {__version__}")
    p.epilog += ("\nother commands:\n  mbslc check FILE      report counts and warnings, write nothing\n"
                 "  mbslc trace FILE -o F.png   trace the solution set numerically and draw it\n"
                 "  mbslc draw FILE -o F.png    draw the mechanism at a configuration\n"
                 "  mbslc solve FILE -o F.png   run the CUIK solver on FILE and draw its boxes\n"
                 "  mbslc import F.urdf -o F.mbs   translate a robot's URDF file into MBSL\n"
                 "  mbslc sol F.sol -o F.png    read CUIK's solution file and draw its boxes\n"
                 "  mbslc sweep FILE --section 'P.z = 0.8:1.6:9'   a family of sections on "
                 "Dask (mbsl[sweep])\n"
                 "  mbslc fmt FILE... [--check | -i]   write MBSL files in the canonical layout\n"
                 "  mbslc lsp             the language server, for editors (mbsl[editor])\n")
    return p


def check_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="mbslc check",
        description="Compile FILE and report the counts, the partition of the variables, the "
                    "expected dimension of the singularity set and the warnings; write nothing.")
    _common(p)
    return p


PICTURE_FORMATS = ("png", "svg", "pdf")


def _plot_name(system, name: str, angles: dict) -> str:
    """A name for --plot: a variable, an angle, or a quantity of the mechanism (P.x, P_x,
    B.angle, a joint) that is one."""
    mech = system.mechanism
    if mech is None or name in angles or name in system.variable_names():
        return name
    key = name if name in mech.quantities else name.replace("_", ".", 1)
    q = mech.quantities.get(key) or mech.quantities.get(name.replace(".", "_"))
    if q is None:
        return name
    if len(q.variables) == 1:
        return q.variables[0]
    for a, pair in angles.items():
        if tuple(pair) == tuple(q.variables):
            return a
    return name


def _plot_pair(system, plot) -> tuple[tuple[str, str], dict]:
    """The two variables (or angles) of a trace picture, --plot's or by default the first
    two variables of interest, then the others; and the angles {name: (cos, sin)}."""
    from .trace import system_angles
    names = system.variable_names()
    angles = system_angles(system)
    if plot is not None:
        xy = tuple(plot)
        if len(xy) != 2:
            raise MbslError(f"--plot takes two names, X,Y; got {len(xy)}")
        xy = tuple(_plot_name(system, n, angles) for n in xy)
        for n in xy:
            if n not in names and n not in angles:
                raise MbslError(f"--plot: '{n}' is not a variable of the system; its variables "
                                "are " + ", ".join(names))
        return xy, angles
    # an angle whose cosine and sine are both listed counts once, drawn in radians
    kinds = {v.name: v.kind for v in system.variables}
    order = _angle_items(angles, list(system.wrt or ())) + _angle_items(
        angles, [n for n in names if kinds[n] not in ("multiplier", "aux")])
    xy = tuple(dict.fromkeys(order))[:2]
    if len(xy) < 2:
        raise MbslError("the system has fewer than two variables to draw; name them with "
                        "--plot X,Y")
    return xy, angles


def _trace_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--points", type=int, default=200, metavar="N",
                   help="number of random seeds (default 200)")
    p.add_argument("--step", type=float, default=0.05, metavar="H",
                   help="continuation step, arc length in the space of all variables, hence at "
                        "most H in any projection (default 0.05, CUIK's default SIGMA)")
    p.add_argument("--seed", type=_seed, default=0, help="random seed (default 0): runs with "
                   "the same seed give the same points")


def trace_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="mbslc trace",
        description="Compute points of the solution set of the generated system numerically "
                    "(random seeds projected by Newton, curves continued by a "
                    "predictor-corrector) and draw their projection on two variables.")
    _common(p)
    p.add_argument("--plot", type=_wrt_list, metavar="X,Y",
                   help="the two variables (or angles, in radians) of the picture; default: "
                        "the first two variables of interest (an angle whose cosine and sine "
                        "are both of interest counts as one), then the other variables")
    p.add_argument("-o", "--output", metavar="PICTURE",
                   help="write the picture (.png, .svg or .pdf, by extension)")
    p.add_argument("--csv", metavar="FILE", help="write every point, with all variables")
    _trace_options(p)
    p.add_argument("--quiet", "-q", action="store_true",
                   help="no progress bar (the summary line is still printed)")
    p.add_argument("--compare", metavar="FILE.sol",
                   help="a CUIK solution file of the same system: draw its boxes under the "
                        "traced curves and print the agreement both ways (traced points on the "
                        "boxes, boxes on the traced curves) and where they disagree")
    p.add_argument("--draw", type=int, default=0, metavar="N", dest="draw_n",
                   help="a mechanism: beside the picture, draw the mechanism at N singular "
                        "configurations spread along the traced set, numbered on the picture "
                        "(needs -o; at most 12)")
    return p


def draw_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="mbslc draw",
        description="Draw the mechanism of FILE (bodies, joints, named points) at an "
                    "assembled configuration found numerically, or at a row of the CSV "
                    "'mbslc trace --csv' wrote.")
    _common(p)
    p.add_argument("-o", "--output", metavar="PICTURE",
                   help="the picture (.png, .svg or .pdf, by extension); default: "
                        "NAME_draw.png in the current folder, NAME the file's name")
    p.add_argument("--at", metavar="CSV",
                   help="draw the configuration of a row of this CSV (the columns of "
                        "'mbslc trace --csv': every variable by name; give draw the same "
                        "--wrt, --simplify and --section as trace)")
    p.add_argument("--row", type=int, default=None, metavar="K",
                   help="the row of --at to draw, 0 for the first after the header (default 0)")
    return p


def _picture_options(p: argparse.ArgumentParser, what: str) -> None:
    p.add_argument("--plot", type=_wrt_list, metavar="X,Y",
                   help="the two variables of the picture; default: " + what)
    p.add_argument("-o", "--output", metavar="PICTURE",
                   help="write the picture of the boxes (.png, .svg or .pdf, by extension)")
    p.add_argument("--csv", metavar="FILE",
                   help="write every box: its number, error and time, and for every variable "
                        "the interval and its centre (NAME.lo, NAME.hi, NAME.mid)")


def sol_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="mbslc sol",
        description="Read a solution file of the CUIK solver (.sol): its parameters, its boxes "
                    "and its statistics; draw the boxes as rectangles in two variables and "
                    "print a one-line summary.")
    p.add_argument("file", metavar="FILE.sol", help="the solution file cuik wrote")
    _picture_options(p, "the first two variables of the boxes")
    p.add_argument("--partial", action="store_true",
                   help="accept a file that ends early (an interrupted run): its complete "
                        "boxes, no statistics")
    return p


def solve_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="mbslc solve",
        description="Compile FILE, write the .cuik and .param files CUIK reads, run the cuik "
                    "binary on them (showing the elapsed time and the boxes found so far), "
                    "then read its .sol file and draw the boxes as 'mbslc sol' does. Ctrl-C "
                    "stops the solver and keeps the boxes it found.")
    _common(p)
    p.add_argument("--sigma", type=float, default=0.05, metavar="S",
                   help="SIGMA, the size of the boxes CUIK returns (default 0.05); smaller is "
                        "finer and slower")
    p.add_argument("--cuik", metavar="PATH",
                   help=f"the cuik binary (default: ${_solve().ENV_VAR}, else 'cuik' on PATH)")
    p.add_argument("--faces", action="store_true",
                   help="solve one system per set of joint limits at a bound (as mbslc "
                        "--faces writes them), in turn, and draw all their boxes: the same "
                        "set, often much sooner (docs/cli.md)")
    p.add_argument("--keep", metavar="DIR",
                   help="keep NAME.cuik, NAME.param, NAME.sol and NAME.log (the solver's "
                        "output) in DIR (created if missing); by default they live in a "
                        "temporary folder, removed at the end")
    _picture_options(p, "the system's outputs, else its first two variables")
    p.add_argument("--quiet", "-q", action="store_true",
                   help="no progress while the solver runs (the summary line is still printed)")
    return p


def sweep_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="mbslc sweep",
        description="Trace (or solve with CUIK) a family of sections of FILE's singularity "
                    "set on a Dask cluster, then write one CSV of every point with the "
                    "sections' values as columns, and one picture of the sections (small "
                    "multiples, or overlaid in 3-D where the swept quantity is a "
                    "coordinate). Each section's result is cached: a sweep stopped (Ctrl-C) "
                    "and run again computes only the sections it lacks.")
    _common(p, section_help="a swept section, QUANTITY = VALUES: one value, a list 'a, b, c' "
                            "or a range 'start:stop:count' (both ends included), as "
                            "'platform.z = 0.8:1.6:9'; a range may stand inside the right side, "
                            "as 'platform.orientation = rot(x, 0:20*deg:3)'. Several flags "
                            "form the grid, the first slowest; each section replaces the "
                            "file's own on the same quantity (as --section does)")
    p.add_argument("--solve", action="store_true",
                   help="run the CUIK solver on each section instead of trace (its boxes' "
                        "centres are the points)")
    p.add_argument("--sigma", type=float, default=0.05, metavar="S",
                   help="--solve: SIGMA, the size of CUIK's boxes (default 0.05)")
    p.add_argument("--cuik", metavar="PATH",
                   help=f"--solve: the cuik binary, a path the workers can run (default: "
                        f"${_solve().ENV_VAR}, else 'cuik' on PATH)")
    _trace_options(p)
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="worker processes of the local Dask cluster (default: one per core)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run on an existing Dask cluster, its scheduler at ADDRESS "
                        "(tcp://host:8786); its workers need mbsl installed")
    p.add_argument("--plot", type=_wrt_list, metavar="X,Y",
                   help="the two variables of the pictures (default as mbslc trace)")
    p.add_argument("-o", "--output", metavar="PICTURE",
                   help="the picture (.png, .svg or .pdf); default NAME_sweep.png in the "
                        "current folder")
    p.add_argument("--csv", metavar="FILE",
                   help="every point: section, the swept values, component, curve, then "
                        "every variable; default NAME_sweep.csv in the current folder")
    p.add_argument("--layout", choices=("auto", "grid", "3d"), default="auto",
                   help="the picture: small multiples (grid), the sections overlaid in 3-D "
                        "at their values (3d: one swept quantity), or 3d where the swept "
                        "quantity is a coordinate of the points (auto, the default)")
    p.add_argument("--cache", metavar="DIR",
                   help="the folder of cached section results (default "
                        "$XDG_CACHE_HOME/mbslc/sweep, else ~/.cache/mbslc/sweep)")
    p.add_argument("--no-cache", dest="no_cache", action="store_true",
                   help="compute every section; read and write no cache")
    p.add_argument("--quiet", "-q", action="store_true",
                   help="no progress bar (the summary and failures are still printed)")
    return p


def _run_sweep(args, reporter: "_Reporter", parser: argparse.ArgumentParser) -> int:
    import copy
    import time
    from . import sweep
    if not args.section:
        parser.error("give at least one --section 'QUANTITY = VALUES' to sweep, as "
                     "--section 'platform.z = 0.8:1.6:9'")
    _check_trace_options(args)
    _check_sigma(args.sigma)
    if args.workers is not None and args.workers < 1:
        raise MbslError(f"--workers must be at least 1, got {args.workers}")
    if args.workers is not None and args.scheduler is not None:
        parser.error("--workers sizes the local cluster; --scheduler names an existing one: "
                     "choose one")
    cuik = None
    if args.solve:
        try:
            cuik = os.path.abspath(_solve().find_cuik(args.cuik))
        except _solve().CuikNotFound as exc:
            parser.error(str(exc))
    stem = _safe_stem(args.file)
    if args.output is None:
        args.output = f"{stem}_sweep.png"
    if args.csv is None:
        args.csv = f"{stem}_sweep.csv"
    fmt = _check_outputs(args)
    start = time.monotonic()
    plain = copy.copy(args)
    plain.section = []
    base = _compile(plain, reporter)  # the file itself: its errors first, located
    for w in base.warnings:
        reporter.show(w)
    from .frontend.mbs import section_file
    axes = []
    for index, text in enumerate(args.section, 1):
        reporter.sources[section_file(index)] = text
        axes.append(sweep.parse_axis(text, base, section_file(index)))
    xy, angles = _plot_pair(base, args.plot)
    text = reporter.sources[args.file]  # the file as the compile read it
    cells = sweep.grid(axes)
    if len(cells) > sweep.MAX_SECTIONS:
        raise MbslError(f"the grid has {len(cells)} sections: at most {sweep.MAX_SECTIONS} in "
                        "one sweep (split it into several)")
    jobs = [sweep.Job(text, args.file, tuple(a.sections[k] for a, k in zip(axes, cell)),
                      args.frontend, args.base, args.tip, args.wrt, args.simplify,
                      tuple(args.outputs), tuple(args.inputs),
                      "solve" if args.solve else "trace", args.points, args.step, args.seed,
                      args.sigma, cuik) for cell in cells]
    digest = sweep.system_digest(base)
    keys = [sweep.job_key(digest, job) for job in jobs]
    folder = None if args.no_cache else (args.cache or sweep.default_cache())
    cache = sweep.Cache(folder)
    results: list = [None] * len(jobs)
    cached = [False] * len(jobs)
    shape = " x ".join(str(len(a.sections)) for a in axes if len(a.sections) > 1) or "1"
    known = sweep.cached_results(keys, cache)
    todo = len(set(keys) - set(known))
    client = cluster = None
    bar = None
    try:
        if todo:
            client, cluster, link = sweep.connect(args.workers, args.scheduler)
            workers = len(client.scheduler_info().get("workers", {}))
            where = (f"the local Dask cluster ({workers} worker process"
                     f"{'es' if workers != 1 else ''})" if cluster is not None
                     else f"the Dask cluster at {args.scheduler} ({workers} workers)")
            sys.stderr.write(f"mbslc sweep: {len(jobs)} sections ({shape}), {todo} to "
                             f"compute on {where}" + (f"; dashboard: {link}" if link else "")
                             + "\n")
        if not args.quiet and sys.stderr.isatty():
            from tqdm import tqdm
            bar = tqdm(total=len(jobs), desc="sections", unit="section", leave=False,
                       file=sys.stderr, dynamic_ncols=True)

        def done(i: int, result: dict, from_cache: bool) -> None:
            results[i] = result
            cached[i] = from_cache
            if bar is not None:
                bar.update(1)

        sweep.run_jobs(client, jobs, keys, cache, done, known)
    except KeyboardInterrupt:
        if bar is not None:
            bar.close()
            bar = None
        have = sum(r is not None and "error" not in r for r in results)
        sys.stderr.write(f"mbslc sweep: interrupted: {have} of {len(jobs)} sections done"
                         + (f" (kept in the cache {folder}); run the same command again to "
                            f"compute the other {len(jobs) - have}" if folder else "")
                         + "; nothing written\n")
        return 130
    finally:
        if bar is not None:
            bar.close()
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    failed = [i for i, r in enumerate(results) if r is None or "error" in r]
    good = [r for i, r in enumerate(results) if i not in failed]
    shown = good[0].get("warnings", "") if good else ""
    if shown:  # the first section's (the others' say the same of their own values)
        sys.stderr.write(shown)
    for i in failed:
        values = ", ".join(jobs[i].sections)
        sys.stderr.write(f"mbslc sweep: section {i + 1} ({values}) failed:\n"
                         + (results[i] or {}).get("error", "no result\n"))
    names = good[0]["names"] if good else base.variable_names()
    title = base.name + (" (CUIK)" if args.solve else "")
    data, layout = sweep.picture(axes, cells, results, xy, angles, title, fmt, args.layout)
    csv = sweep.csv_text(axes, cells, results, names)
    _write_outputs([(args.csv, csv.encode("utf-8")), (args.output, data)])
    n_points = sum(len(p) for r in good for p in r["pieces"])
    from_cache = sum(cached)
    sys.stdout.write(
        f"{base.name}: {len(jobs)} sections ({shape}), {n_points} points; "
        f"{len(jobs) - from_cache - len(failed)} computed, {from_cache} from the cache"
        + (f", {len(failed)} failed" if failed else "")
        + f"; {time.monotonic() - start:.1f} s; wrote {args.csv}, {args.output}"
        + (" (3-D)" if layout == "3d" else "") + "\n")
    return 1 if failed else 0


def _solve():
    from . import solve
    return solve


def _check_sigma(sigma: float) -> None:
    if not (sigma > 0 and math.isfinite(sigma)):
        raise MbslError(f"--sigma must be a positive finite number, got {sigma}")


def _check_trace_options(args) -> None:
    """--points and --step of trace and sweep."""
    if args.points < 1:
        raise MbslError(f"--points must be at least 1, got {args.points}")
    if not args.step > 0:
        raise MbslError(f"--step must be positive, got {args.step}")


def _new_file_mode(path: str) -> int:
    """The permissions a plain open(path, "w") would leave: an existing file's own, else
    0666 less the umask (mkstemp makes 0600: a colleague could not read the output)."""
    try:
        return os.stat(path).st_mode & 0o7777
    except OSError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


def _write_bytes_atomic(path: str, data: bytes) -> None:
    """Write data to path through a temporary file in its folder and a rename; a path that
    exists and is not a regular file (a FIFO, a device, /dev/stdout) is written in place:
    renaming over it would replace it with a regular file."""
    if os.path.exists(path) and not os.path.isfile(path) and not os.path.isdir(path):
        with open(path, "wb") as f:
            f.write(data)
        return
    directory = os.path.dirname(os.path.abspath(path))
    mode = _new_file_mode(path)
    fd, tmp = tempfile.mkstemp(prefix=".mbslc-", dir=directory)
    try:
        os.fchmod(fd, mode)
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _check_writable(path: str) -> None:
    if os.path.isdir(path):
        raise MbslError(f"cannot write '{path}': it is a directory")
    parent = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(parent):
        raise MbslError(f"cannot write '{path}': the folder {parent} does not exist")


def _check_outputs(args) -> Optional[str]:
    """Check -o PICTURE and --csv before any work; the picture format, or None."""
    fmt = None
    if args.output is not None:
        fmt = os.path.splitext(args.output)[1].lower().lstrip(".")
        if fmt not in PICTURE_FORMATS:
            raise MbslError(f"cannot tell the picture format of '{args.output}': use a name "
                            "ending in " + ", ".join("." + f for f in PICTURE_FORMATS))
        _check_writable(args.output)
    if args.csv is not None:
        _check_writable(args.csv)
    return fmt


def _write_outputs(outputs) -> None:
    """Write every (path, bytes) through a temporary file and a rename."""
    try:
        for path, data in outputs:
            _write_bytes_atomic(path, data)
    except OSError as exc:
        raise MbslError(f"cannot write the output: {exc.strerror} ({exc.filename or ''})") from None


def _read_sol(path: str, reporter: "_Reporter", partial: bool = False):
    """Read a .sol file; its text goes to the reporter, for located errors."""
    from .frontend import sol as sol_frontend
    try:
        with open(path, "rb") as f:
            data = f.read()
    except OSError as exc:
        raise MbslError(f"cannot read the file: {exc.strerror}", file=path) from None
    text = sol_frontend.decode(path, data)
    reporter.sources[path] = text
    return sol_frontend.parse(text, path, partial)


def _angle_items(angles: dict, seq) -> list:
    """seq with an angle in place of its cosine and sine when both are listed."""
    of_pair = {n: a for a, pair in angles.items() if isinstance(pair, tuple) for n in pair}
    listed = set(seq)
    return list(dict.fromkeys(of_pair[n] if n in of_pair and set(angles[of_pair[n]]) <= listed
                              else n for n in seq))


def _run_draw(args, reporter: "_Reporter") -> int:
    if args.row is not None and args.at is None:
        raise MbslError("--row needs --at CSV: the row of which CSV?")
    row = 0 if args.row is None else args.row
    if row < 0:
        raise MbslError(f"--row must be at least 0, got {row}")
    output = args.output
    if output is None:
        output = os.path.splitext(os.path.basename(args.file))[0] + "_draw.png"
    fmt = _check_outputs(argparse.Namespace(output=output, csv=None))
    system = _compile(args, reporter)
    for w in system.warnings:
        reporter.show(w)
    from .draw import Geometry, configuration, figure
    from .trace import figure_bytes
    geometry = Geometry(system)
    config, which, residual = configuration(system, args.at, row, reporter.sources)
    scene = geometry.scene(config)
    _write_outputs([(output, figure_bytes(figure(scene, f"{system.name}: {which}"), fmt))])
    n_b = sum(1 for b in scene.bodies if b != "ground")
    sys.stdout.write(f"{system.name}: drew {n_b} bod{'ies' if n_b != 1 else 'y'}, "
                     f"{len(scene.joints)} joint{'s' if len(scene.joints) != 1 else ''}, "
                     f"{len(scene.points)} point{'s' if len(scene.points) != 1 else ''}"
                     + (f", {len(scene.shapes)} shape{'s' if len(scene.shapes) != 1 else ''}"
                        if scene.shapes else "") + " at "
                     f"{'the ' if args.at is None else ''}{which} (relative residual of Phi "
                     f"{residual:.1e}); wrote {output}\n")
    return 0


def _run_trace(args, reporter: "_Reporter") -> int:
    fmt = _check_outputs(args)
    if args.draw_n:
        if args.output is None:
            raise MbslError("--draw needs -o PICTURE: the mechanism is drawn beside the picture")
        if args.compare is not None:
            raise MbslError("--draw and --compare make different pictures: choose one")
        if not 1 <= args.draw_n <= 12:
            raise MbslError(f"--draw takes 1 to 12 configurations, got {args.draw_n}")
    if args.compare is not None and not os.path.isfile(args.compare):
        raise MbslError("no such file" if not os.path.exists(args.compare) else "not a file",
                        file=args.compare)
    _check_trace_options(args)
    system = _compile(args, reporter)
    for w in system.warnings:
        reporter.show(w)
    if args.draw_n:  # before tracing: a file that cannot be drawn fails at once
        from .draw import Geometry
        Geometry(system)
    xy, angles = _plot_pair(system, args.plot)
    from .numeric import NumericSystem
    from .trace import components_sentence, csv_text, draw, empty_sentence, progress_bar, trace
    num = NumericSystem.from_system(system)
    if num.m == 0:
        raise MbslError("the system has no equation to trace")
    result = trace(num, args.points, args.step, args.seed,
                   progress_bar(not args.quiet and sys.stderr.isatty()))
    empty = not result.pieces
    if empty:
        _check_assembles(system, args.points)
    agreement = sol = None
    if args.compare is not None and not empty:
        sol, agreement, rename = _compare(args.compare, system, num, result, xy, angles,
                                          reporter)
    outputs = []
    drawn = ""
    if args.output is not None:
        if args.draw_n and not empty:  # nothing singular to draw: the plain picture
            from .draw import trace_figure
            from .trace import figure_bytes
            fig, scenes = trace_figure(result, num, xy, angles, system.name, system,
                                       args.draw_n)
            picture = figure_bytes(fig, fmt)
            drawn = f"; the mechanism at {len(scenes)} configuration" \
                    f"{'s' if len(scenes) != 1 else ''}"
        elif agreement is not None:
            from .boxes import draw_boxes
            title = (f"{system.name}: traced curves over CUIK's boxes: "
                     f"{100 * agreement.points_share:.1f} % / {100 * agreement.boxes_share:.1f} %")
            picture = draw_boxes(sol, xy, title, fmt, angles, trace=result, num=num,
                                 agreement=agreement, rename=rename)
        else:
            picture = draw(result, num, xy, angles, system.name, fmt)
        outputs.append((args.output, picture))
    if args.csv is not None:
        outputs.append((args.csv, csv_text(result).encode("utf-8")))
    _write_outputs(outputs)
    if empty:
        sys.stdout.write(f"{system.name}: {empty_sentence(result.seeds_tried)}, "
                         f"{result.seconds:.1f} s"
                         + "".join(f"; wrote {p}" for p, _ in outputs) + "\n")
        return 0
    n_c = result.n_components
    expected, counted = system.expected_dimension, ""
    if result.dimension != expected:  # dependent section equations? (check's count)
        from .report import corrected_dimension
        expected = corrected_dimension(system)
        if expected != system.expected_dimension:
            counted = ", the dependent section equations counted once"
    what = {0: "isolated points", 1: "curves"}.get(result.dimension, "sampled points only")
    d_seen = ", ".join(f"{d}: {k}" for d, k in sorted(result.dimensions.items()))
    mixed = components_sentence(result)  # components of another dimension than the set's
    pieces = f"{len(result.pieces)} {'curves' if result.dimension == 1 else 'points'}"
    if mixed is None:
        head = (f"{n_c} component{'s' if n_c != 1 else ''}, dimension {result.dimension} "
                f"({what}; ")
    else:
        head = f"{mixed} ("
        if result.dimension == 1:
            kinds = Counter(result.piece_dimension(k) for k in range(len(result.pieces)))
            pieces = " and ".join(
                f"{n} {({1: 'curve', 2: 'surface'}.get(d, f'piece of dimension {d}'))}"
                f"{'s' if n != 1 else ''}" for d, n in sorted(kinds.items()))
    sys.stdout.write(
        f"{system.name}: {len(result.points)} points, {head}"
        f"expected {expected}{counted}; observed at the seeds {d_seen}), {pieces} "
        f"from {result.seeds_converged} of {result.seeds_tried} seeds, "
        f"{result.seconds:.1f} s" + drawn + "".join(f"; wrote {p}" for p, _ in outputs) + "\n")
    if system.limits and result.dimension == 1:
        # the report's method: the set is the singularities and the joints at their limits
        from .trace import causes_sentence, limit_causes
        sys.stdout.write("  " + causes_sentence(limit_causes(system, num, result), "curves")
                         + "\n")
    if agreement is not None:
        from .boxes import report
        sys.stdout.write(report(agreement, sol, result, num, xy, angles, rename))
    if result.dimension != expected and result.dimension in (0, 1):
        reporter.show(warning(f"the observed dimension {result.dimension} differs from the "
                              f"expected {expected}{counted}: the system may be "
                              "degenerate (see mbslc check)", system.wrt_span))
    if result.dimension not in (0, 1):
        reporter.show(warning(f"the solution set has dimension {result.dimension}: only the "
                              "sampled points are shown (continuation follows curves only)"))
    higher = max((d for d in result.component_dimensions().values()
                  if d > max(result.dimension, system.expected_dimension)), default=None)
    if higher is not None:
        on = sum(len(p) for k, p in enumerate(result.pieces)
                 if result.piece_dimension(k) == higher)
        reporter.show(warning(
            f"the set has a component of dimension {higher} ("
            + ("a surface, " if higher == 2 else "")
            + f"{on} of the {len(result.points)} points traced), above the expected "
            f"{system.expected_dimension}: the system is degenerate there (dPhi_z loses two "
            "or more ranks, or the equations of Phi are dependent: see mbslc check), and "
            "CUIK must cover it with boxes", system.wrt_span))
    return 0


def _compare(path: str, system, num, result, xy, angles, reporter):
    """Read the .sol and compare it with the trace: (solutions, agreement, name map)."""
    from .boxes import compare
    from .targets.cuik import safe_names
    sol = _read_sol(path, reporter)
    rename = safe_names(system)  # the names the cuik target writes, as in the boxes
    for n in xy:
        if isinstance(angles.get(n), dict):  # a joint angle that is a difference
            raise MbslError(f"--compare: '{n}' is a combination of angles ("
                            + ", ".join(angles[n]) + "); CUIK's boxes are drawn in "
                            "variables or angles of the system: choose them with --plot")
        needed = angles[n] if n in angles else (n,)
        missing = [rename.get(m, m) for m in needed if rename.get(m, m) not in sol.names]
        if missing:
            raise MbslError(f"--compare: the boxes have no variable {', '.join(missing)} to "
                            f"draw '{n}'; their variables are " + ", ".join(sol.names),
                            file=path)
    return sol, compare(sol, result, num, rename), rename


def _run_sol(args, reporter: "_Reporter") -> int:
    fmt = _check_outputs(args)
    sol = _read_sol(args.file, reporter, args.partial)
    return _finish_sol(args, sol, fmt, (), {}, {}, "")


def _finish_sol(args, sol, fmt, preferred, angles, rename, prefix: str) -> int:
    """Draw the boxes, write the CSV, print the summary (sol and solve)."""
    from .boxes import csv_text as boxes_csv, draw_boxes, plot_variables, summary
    outputs = []
    if sol.boxes and (args.output is not None or args.plot is not None):
        box_angles = {a: (rename.get(pair[0], pair[0]), rename.get(pair[1], pair[1]))
                      for a, pair in angles.items() if isinstance(pair, tuple)}
        plot = None if args.plot is None else [rename.get(n, n) for n in args.plot]
        xy = plot_variables(sol, plot, [rename.get(n, n) for n in preferred], box_angles)
        if args.output is not None:
            sigma = f", SIGMA {sol.sigma:g}" if sol.sigma is not None else ""
            title = f"{sol.name}: {len(sol.boxes)} CUIK boxes{sigma}" + \
                ("" if sol.complete else " (partial)")
            outputs.append((args.output, draw_boxes(sol, xy, title, fmt, box_angles)))
    if args.csv is not None:
        outputs.append((args.csv, boxes_csv(sol).encode("utf-8")))
    _write_outputs(outputs)
    skipped = "; no boxes, nothing drawn" if not sol.boxes and args.output is not None else ""
    sys.stdout.write(prefix + summary(sol, named=not prefix) + skipped
                     + "".join(f"; wrote {p}" for p, _ in outputs) + "\n")
    return 0


def _safe_stem(path: str) -> str:
    from .ir import file_stem
    return re.sub(r"[^A-Za-z0-9_]", "_", file_stem(path, "system")) or "system"


class _Progress:
    """The solver's progress on stderr: one line rewritten on a terminal, else a line every
    ten seconds."""

    def __init__(self, enabled: bool, stream=None, label: str = ""):
        self.stream = stream or sys.stderr
        self.label = label  # mbslc solve --faces: the face system's name
        self.enabled = enabled
        self.tty = self.stream.isatty()
        self.last = -1e9
        self.shown = False

    def __call__(self, seconds: float, boxes: int) -> None:
        if not self.enabled:
            return
        text = (f"cuik{' ' + self.label if self.label else ''}: {seconds:.1f} s, {boxes} solution "
                f"box{'es' if boxes != 1 else ''} so far")
        if self.tty:
            self.stream.write("\r\033[K" + text)
            self.shown = True
        elif seconds - self.last >= 10:
            self.stream.write(text + "\n")
            self.last = seconds
        self.stream.flush()

    def close(self) -> None:
        if self.shown:
            self.stream.write("\r\033[K")
            self.stream.flush()


def _run_solve(args, reporter: "_Reporter", parser: argparse.ArgumentParser) -> int:
    solve = _solve()
    try:
        binary = solve.find_cuik(args.cuik)
    except solve.CuikNotFound as exc:
        parser.error(str(exc))
    fmt = _check_outputs(args)
    _check_sigma(args.sigma)
    if args.keep is not None:
        if os.path.exists(args.keep) and not os.path.isdir(args.keep):
            raise MbslError(f"--keep {args.keep}: not a folder")
        parent = os.path.dirname(os.path.abspath(args.keep))
        if not os.path.isdir(parent):
            raise MbslError(f"--keep {args.keep}: the folder {parent} does not exist")
    system = _compile(args, reporter)
    for w in system.warnings:
        reporter.show(w)
    from .targets.cuik import safe_names, solver_inputs
    stem = _safe_stem(args.file)
    # with --faces, one system per face of the limits, solved in turn
    runs = [(f, f.name) for f in system.faces] if args.faces else [(system, stem)]
    folder = tempfile.mkdtemp(prefix="mbslc-solve-")
    keep_folder = False
    try:
        done = []  # (system, name, outcome, sol path)
        for part, name in runs:
            for file, text in solver_inputs(part, name, args.sigma,
                                            os.path.basename(args.file)).items():
                write_atomic(os.path.join(folder, file), text)
            progress = _Progress(not args.quiet, label=name if args.faces else "")
            try:
                outcome = solve.run(binary, folder, name, progress)
            finally:
                progress.close()
            if not outcome.interrupted and outcome.returncode != 0:
                keep_folder = True
                tail = solve.log_tail(outcome.log)
                raise MbslError(f"{binary} exited with status {outcome.returncode} after "
                                f"{outcome.seconds:.1f} s; the files are kept in {folder}"
                                + (f"; the end of its output:\n{tail}" if tail else ""))
            if not os.path.exists(outcome.sol):
                if not outcome.interrupted:
                    keep_folder = True
                    raise MbslError(f"{binary} wrote no {name}.sol; the files are kept in "
                                    f"{folder}")
                if not done:
                    sys.stdout.write(f"{system.name}: interrupted after {outcome.seconds:.1f} "
                                     "s, before the solver wrote its solution file: nothing "
                                     "to keep\n")
                    return 130
                break
            done.append((part, name, outcome, outcome.sol))
            if outcome.interrupted:  # Ctrl-C: the next faces are not started
                break
        interrupted = any(o.interrupted for _, _, o, _ in done) or len(done) < len(runs)
        seconds = sum(o.seconds for _, _, o, _ in done)
        kept = []
        if args.keep is not None:
            os.makedirs(args.keep, exist_ok=True)
            for k, (part, name, outcome, _) in enumerate(done):
                for file in (name + ".cuik", name + ".param", name + ".sol", name + ".log"):
                    with open(os.path.join(folder, file), "rb") as f:
                        _write_bytes_atomic(os.path.join(args.keep, file), f.read())
                done[k] = (part, name, outcome, os.path.join(args.keep, name + ".sol"))
            kept.append(args.keep)
        elif interrupted:  # keep what the solver found
            keep_folder = True
            kept.append(folder)
        try:
            sols = [_read_sol(path, reporter, partial=outcome.interrupted)
                    for _, _, outcome, path in done]
        except MbslError:
            if args.keep is None:
                keep_folder = True
            raise
        if args.faces:
            from .frontend.sol import merged
            sol = merged(sols, system.name)
        else:
            (sol,) = sols
        angles = {a.name: (a.cos, a.sin) for a in system.angles}
        preferred = _angle_items(angles, list(system.outputs))
        rename = safe_names(system)
        where = (f"{done[0][3]}" if not args.faces else
                 f"{os.path.dirname(done[0][3])} (one .sol per face)")
        if interrupted:
            prefix = (f"{system.name}: cuik interrupted after {seconds:.1f} s, the boxes so "
                      f"far kept in {where} (read it with mbslc sol --partial): ")
        else:
            prefix = f"{system.name}: cuik finished in {seconds:.1f} s"
            if kept:
                files = "the faces' " if args.faces else f"{stem}."
                prefix += f" (kept {files}cuik, .param, .sol, .log in {kept[0]})"
            prefix += ": "
        if args.faces:
            prefix += f"{len(done)} of {len(runs)} face systems (" + "; ".join(
                f"{part.face_text or 'interior'}: " + ("inconsistent" if s.inconsistent else
                                           f"{len(s.boxes)} box{'es' if len(s.boxes) != 1 else ''}")
                for (part, *_), s in zip(done, sols)) + "); "
        _finish_sol(args, sol, fmt, preferred, angles, rename, prefix)
        return 130 if interrupted else 0
    finally:
        if not keep_folder:
            shutil.rmtree(folder, ignore_errors=True)


def _check_assembles(system, seeds: int) -> None:
    """No seed reached the traced system: an empty singular set is a result, but a
    mechanism that has no assembled configuration at all (Φ = 0 has no point in the
    ranges) is an error in the input. Tell them apart as mbslc check does."""
    from .numeric import assembled_configurations
    tries = 400
    num, found = assembled_configurations(system, count=1, tries=tries)
    if num is not None and not found:
        raise MbslError(f"the mechanism cannot be assembled in its ranges: no point of Phi = 0 "
                        f"found from {tries} random starts (and none of the {seeds} seeds of "
                        "the trace reached the system); check the ranges and the constants")
    if system.rank is None and found:  # the traced system is Phi: the seeds missed it
        raise MbslError(f"none of the {seeds} seeds reached the system, but it has points in "
                        "the ranges: try more --points")


class _Reporter:
    def __init__(self, stream=None):
        self.stream = stream or sys.stderr
        self.sources: dict[str, str] = {}
        self.relocate = None  # a URDF input: diagnostics of its MBSL text -> the URDF file

    def show(self, diag: Diagnostic) -> None:
        if self.relocate is not None:
            diag = self.relocate(diag)
        self.stream.write(render(diag, self.sources))

    def imported(self, imported, name: str) -> None:
        from .frontend.urdf import relocate  # the .world front end relocates the same way
        self.sources[name] = imported.text
        self.sources.update(getattr(imported, "sources", None) or {})  # [INCLUDE]d files
        self.relocate = lambda d: relocate(d, imported, name)


def _compile(args, reporter: _Reporter):
    from .driver import read_source
    from .passes import Options
    try:
        text = read_source(args.file, args.frontend)
    except MbslError:
        # a file that is not UTF-8: show its line with the bad bytes replaced
        try:
            with open(args.file, "rb") as f:
                reporter.sources[args.file] = f.read().decode("utf-8", errors="replace")
        except OSError:
            pass
        raise
    options = Options(wrt=args.wrt, simplify=args.simplify, sections=tuple(args.section),
                      outputs=tuple(getattr(args, "outputs", ())),
                      inputs=tuple(getattr(args, "inputs", ())),
                      faces=getattr(args, "faces", False))
    return compile_source(reporter, text, args.file, options, args.frontend, args.base,
                          args.tip)


def compile_source(reporter: _Reporter, text: str, file: str, options, frontend=None,
                   base=None, tip=None):
    """Compile a file's text, its sources known to the reporter first (the file, and each
    --section flag's text, where its errors point); a worker of mbslc sweep compiles its
    section here too."""
    from .driver import compile_text
    from .frontend.mbs import section_file
    reporter.sources[file] = text
    for index, section in enumerate(options.sections, 1):
        reporter.sources[section_file(index)] = section
    return compile_text(text, file, options, frontend, base, tip, on_import=reporter.imported)


def write_atomic(path: str, text: str) -> None:
    """Write text to path through a temporary file and a rename: never half a file."""
    _write_bytes_atomic(path, text.encode("utf-8"))


def _run_compile(args, reporter: _Reporter) -> int:
    from .targets import TARGETS, TargetOptions, prepare
    if args.faces:
        return _run_compile_faces(args, reporter)
    if args.param and (args.target != "cuik" or not args.output.endswith(".cuik")):
        raise MbslError("--param needs --target cuik and -o NAME.cuik: CUIK reads NAME.param "
                        "beside NAME.cuik")
    _check_sigma(args.sigma)
    system = _compile(args, reporter)
    for w in system.warnings:
        reporter.show(w)
    target = TARGETS[args.target]
    if args.output != "-" and not args.output.endswith(target.extension):
        reporter.show(warning(f"the {target.name} target writes {target.extension} text, but "
                              f"the output is named '{args.output}'"))
    opts = TargetOptions(fragment=args.fragment, sigma=args.sigma,
                         source_name=os.path.basename(args.file))
    text = target.render(prepare(system, target), opts)
    outputs = [(args.output, text)]
    if args.param:
        from .targets.cuik import render_param
        outputs.append((args.output[:-5] + ".param", render_param(system, opts)))
    if args.output == "-":
        sys.stdout.write(text)
        sys.stdout.flush()
        return 0
    for path, _ in outputs:
        if os.path.isdir(path):
            raise MbslError(f"cannot write '{path}': it is a directory")
        parent = os.path.dirname(os.path.abspath(path))
        if not os.path.isdir(parent):
            raise MbslError(f"cannot write '{path}': the folder {parent} does not exist")
    try:
        for path, content in outputs:
            write_atomic(path, content)
    except OSError as exc:
        raise MbslError(f"cannot write the output: {exc.strerror} ({exc.filename or ''})") from None
    return 0


def _run_compile_faces(args, reporter: _Reporter) -> int:
    """--faces: each face system of the limits as NAME.cuik (and NAME.param) in a folder."""
    from .targets import TARGETS, TargetOptions, prepare
    from .targets.cuik import render_param
    if args.target != "cuik":
        raise MbslError(f"--faces writes CUIK systems; it needs --target cuik, not "
                        f"--target {args.target}")
    folder = args.output
    if folder == "-" or (os.path.exists(folder) and not os.path.isdir(folder)):
        raise MbslError("--faces writes one file per face: -o names the folder for them"
                        + (f" ('{folder}' is a file)" if folder != "-" else ""))
    parent = os.path.dirname(os.path.abspath(folder))
    if not os.path.isdir(parent):
        raise MbslError(f"cannot write into '{folder}': the folder {parent} does not exist")
    _check_sigma(args.sigma)
    system = _compile(args, reporter)
    for w in system.warnings:
        reporter.show(w)
    target = TARGETS["cuik"]
    opts = TargetOptions(sigma=args.sigma, source_name=os.path.basename(args.file))
    outputs = []
    for face in system.faces:
        stem = os.path.join(folder, face.name)
        outputs.append((stem + ".cuik", target.render(prepare(face, target), opts), face))
        if args.param:
            outputs.append((stem + ".param", render_param(face, opts), None))
    try:
        os.makedirs(folder, exist_ok=True)
    except OSError as exc:
        raise MbslError(f"cannot write the output: {exc.strerror} ({exc.filename or ''})") from None
    _write_outputs([(path, content.encode("utf-8")) for path, content, _ in outputs])
    for path, _, face in outputs:
        if face is not None:
            at = face.face_text or "none"
            how = "every configuration singular" if face.rank is None and system.rank \
                else f"expected dimension {face.expected_dimension}"
            sys.stdout.write(f"{path}: limits at a bound: {at}; {face.n_equations} equations "
                             f"in {face.n_variables} variables; {how}\n")
    return 0


def _run_check(args, reporter: _Reporter) -> int:
    from .report import check_report, degeneracy_report
    system = _compile(args, reporter)
    result = degeneracy_report(system)
    numeric, numeric_warnings = result
    sys.stdout.write(check_report(system, numeric, len(numeric_warnings), result.sections))
    sys.stdout.flush()  # the report before the warnings on a terminal
    for w in tuple(system.warnings) + tuple(numeric_warnings):
        reporter.show(w)
    return 0


# ------------------------------------------------------------- editor support

def fmt_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="mbslc fmt",
        description="Write MBSL files in the canonical layout: one statement per line, one "
                    "space around '=', '+', '-' and '--', none around '*', '/', '^', "
                    "ranges as [lo, hi], blank-line groups and comments kept. The formatted "
                    "file compiles to the same system.")
    p.add_argument("files", nargs="+", metavar="FILE", help="MBSL files ('-': standard input)")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--check", action="store_true",
                      help="write nothing; list the files that are not formatted and exit 1 "
                           "if there are any")
    mode.add_argument("-i", "--in-place", dest="in_place", action="store_true",
                      help="rewrite the files in place (only those that change)")
    return p


def _run_fmt(argv: Sequence[str], reporter: _Reporter) -> int:
    from .editor.fmt import format_text
    parser = fmt_parser()
    args = parser.parse_args(argv)
    for path in args.files:  # as every other command: a missing file is a usage error
        if path != "-" and not os.path.isfile(path):
            why = "no such file" if not os.path.exists(path) else "not a file"
            parser.error(f"cannot read '{path}': {why}")
    status = 0
    for path in args.files:
        try:
            if path == "-":
                if args.in_place:
                    raise MbslError("-i cannot rewrite standard input", file="-")
                from .frontend.mbs import decode
                text = decode("<stdin>", sys.stdin.buffer.read())
                path = "<stdin>"
            else:
                if path.lower().endswith(".cuik"):
                    raise MbslError("mbslc fmt formats MBSL files; this is a CUIK system",
                                    file=path)
                from .driver import read_source
                text = read_source(path, "mbs")
            reporter.sources[path] = text
            formatted = format_text(text, path)
        except MbslError as err:
            reporter.show(err.diagnostic)
            status = 1
            continue
        if args.check:
            if formatted != text:
                sys.stdout.write(f"{path}\n")
                status = 1
        elif args.in_place and path != "<stdin>":
            if formatted != text:
                try:
                    write_atomic(path, formatted)
                except OSError as exc:
                    reporter.show(MbslError(f"cannot write the file: {exc.strerror}",
                                            file=path).diagnostic)
                    status = 1
        else:
            sys.stdout.write(formatted)
    sys.stdout.flush()
    return status


def _run_lsp(argv: Sequence[str]) -> int:
    p = argparse.ArgumentParser(
        prog="mbslc lsp",
        description="Run the MBSL language server on standard input and output (for an "
                    "editor: diagnostics, hover, definitions, outline, formatting, completion).")
    p.parse_args(argv)
    try:
        from .editor.lsp import serve
    except ImportError as exc:
        sys.stderr.write(f"mbslc: error: the language server needs pygls ({exc.name} is "
                         "missing): pip install 'mbsl[editor]'\n")
        return 1
    serve()
    return 0


def main(argv: Optional[Sequence[str]] = None) -> int:
    # small dense matrices: one BLAS thread is fastest, and it must be said before numpy
    # loads (an input's front end may load it: the URDF importer ranks Jacobians; a UR5
    # section took 20 s of CPU in 11.7 s of wall time with the threads)
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")
    try:
        return _main(argv)
    except BrokenPipeError:
        # the reader went away (mbslc ... | head): stop quietly, as cat does
        try:
            sys.stdout = open(os.devnull, "w")
        except OSError:
            pass
        return 141


def _main(argv: Optional[Sequence[str]] = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    reporter = _Reporter()
    if argv and argv[0] == "fmt":
        return _run_fmt(argv[1:], reporter)
    if argv and argv[0] == "lsp":
        return _run_lsp(argv[1:])
    if argv and argv[0] in SUBCOMMANDS:
        command = argv[0]
        parser = {"check": check_parser, "trace": trace_parser, "sol": sol_parser,
                  "solve": solve_parser, "draw": draw_parser, "import": import_parser,
                  "sweep": sweep_parser}[command]()
        args = parser.parse_args(argv[1:])
    else:
        options = argv[:argv.index("--")] if "--" in argv else argv
        if "--version" in options:  # what argparse would print, without building the parser
            sys.stdout.write(f"mbslc {__version__}\n")
            return 0
        command, parser = "compile", compile_parser()
        args = parser.parse_args(argv)
    if not os.path.isfile(args.file):
        why = "no such file" if not os.path.exists(args.file) else "not a file"
        parser.error(f"cannot read '{args.file}': {why}")
    _check_chain_options(args, parser)
    try:
        _check_output_names(args, parser)
        if command == "import":
            return _run_import(args, reporter)
        if command == "check":
            return _run_check(args, reporter)
        if command == "trace":
            return _run_trace(args, reporter)
        if command == "sol":
            return _run_sol(args, reporter)
        if command == "solve":
            return _run_solve(args, reporter, parser)
        if command == "draw":
            return _run_draw(args, reporter)
        if command == "sweep":
            return _run_sweep(args, reporter, parser)
        return _run_compile(args, reporter)
    except MbslError as err:
        diag = err.diagnostic
        if diag.span is None and diag.file is None:
            sys.stderr.write(f"mbslc: error: {diag.message}\n")
        else:
            reporter.show(diag)
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
