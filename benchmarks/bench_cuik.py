"""Benchmark: the real CUIK solver on mbslc's systems and on hand-written twins.

    python benchmarks/bench_cuik.py [--cuik PATH] [--repeat N] [--only NAME,...]
                                    [--sigma S] [--limit SECONDS] [--keep DIR]
    python benchmarks/bench_cuik.py --file LABEL=SYSTEM.cuik:TRACED.mbs [--sigma S] ...

For each case, the system mbslc derives from a mechanism (or from equations)
and a twin written by hand for the same singular set are compiled by the
checkout's mbslc to NAME.cuik and NAME.param (SIGMA as given), and the real
``cuik NAME`` runs on each, one at a time, --repeat times. A row gives the
CPU seconds CUIK reports ("User time in process"), the solution boxes and
the completeness: the share of the points ``mbslc trace`` finds on the set
(its defaults: 200 seeds, step 0.05, seed 0) that lie within one box size
(SIGMA, max-norm, in the configuration variables) of a solution box, as
``mbslc trace --compare`` counts it, and the share of the boxes a traced
curve crosses. Each system is compared with its own trace. Medians of the
repeats, and the ratio of mbslc's median CPU time to its twin's. A run that
takes longer than its case's limit (or --limit) in wall seconds is stopped
and its row says so, with the boxes it had written.

``--file LABEL=SYSTEM.cuik:TRACED.mbs`` runs a given .cuik file as it is (a
.param with --sigma is written beside it) and compares its boxes with the
trace of TRACED.mbs, whose variables it must share by name: for measuring an
edited file (another variable order, say) against the same trace.
``--file LABEL=SYSTEM.mbs`` compiles SYSTEM.mbs with the checkout's mbslc and
compares with its own trace (another formulation of a case, say).

The binary is --cuik PATH, else $MBSL_CUIK, else ``cuik`` on PATH; without
one the benchmark says so and exits 0 without running anything (it needs
CuikSuite: README, 'Getting CUIK'). CUIK seeds itself from the clock, so
boxes and times vary from run to run: look at the medians.
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))  # mbsl from the checkout this script lives in

BENCH = ROOT / "benchmarks"
EXAMPLES = ROOT / "examples"
TWINS = ROOT / "tests" / "twins"  # the hand-written twins the mechanism tests also check


@dataclass(frozen=True)
class Case:
    name: str
    derived: Path  # mbslc's system: a mechanism, or equations where the twin is the report's
    twin: Path  # the same singular set written by hand
    sigma: float  # short enough for a benchmark (seconds to a minute per run)
    limit: Optional[float] = None  # wall seconds a run may take before it is stopped


CASES = (
    # the report's 3R arm by its joints, against the report's own equations (three_r.mbs)
    Case("three_r_joints", EXAMPLES / "three_r_joints.mbs", EXAMPLES / "three_r.mbs", 0.05),
    # the spatial elbow arm on its section P.z = 0.5, against issue 16's 15 variables
    Case("elbow_arm", EXAMPLES / "elbow_arm.mbs", BENCH / "twins" / "elbow_arm_eq.mbs", 0.1),
    # the rotary Delta with its arm limits, singular w.r.t. the arms, against its rods'
    # equations by hand
    Case("rotary_delta", EXAMPLES / "rotary_delta.mbs", BENCH / "twins" / "rotary_delta_eq.mbs",
         0.05),
    # the linear Delta, singular w.r.t. the sliders, against its rods' equations by hand
    Case("linear_delta", EXAMPLES / "linear_delta.mbs", BENCH / "twins" / "linear_delta_eq.mbs",
         0.05),
    # the 3-RPS, singular w.r.t. the strokes on the section P.z = 1, against its platform
    # pose and its legs' planes and lengths by hand (the slow one: about 5 CPU minutes a
    # run, by hand too)
    Case("three_rps", EXAMPLES / "three_rps.mbs", BENCH / "twins" / "three_rps_eq.mbs", 0.05),
    # the five-bar by its joints, singular w.r.t. the inputs, against five_bar.mbs
    Case("five_bar_joints", EXAMPLES / "five_bar_joints.mbs", EXAMPLES / "five_bar.mbs", 0.1),
    # the four-bar's output singularities (points), against its loop closure typed by hand
    Case("four_bar", EXAMPLES / "four_bar.mbs", TWINS / "four_bar_eq.mbs", 0.05),
    # the slider-crank by its joints, with the stroke limit, against its loop by hand
    Case("slider_crank_joints", EXAMPLES / "slider_crank_joints.mbs",
         TWINS / "slider_crank_eq.mbs", 0.05),
    # the 3-RRR at platform angle 0, against its three loops by hand
    Case("three_rrr", EXAMPLES / "three_rrr.mbs", TWINS / "three_rrr_eq.mbs", 0.05),
    # the report's planar Stewart built from legs, against the report's own equations
    Case("planar_stewart_legs", EXAMPLES / "planar_stewart_legs.mbs",
         EXAMPLES / "planar_stewart.mbs", 0.1),
    # the spec's Gough-Stewart section, against each leg's |P + R b - A|^2 typed out
    Case("gough_stewart", EXAMPLES / "gough_stewart.mbs", BENCH / "twins" / "gough_stewart_eq.mbs",
         0.05),
    # the spec's Gough-Stewart section from leg bodies (6-UPS: each leg lowered as its
    # length), against gough_stewart's twin: the same platform section (stopped after 10
    # minutes, as the 114 variables of the legs' joints kept were)
    Case("gough_stewart_ups", EXAMPLES / "gough_stewart_ups.mbs",
         BENCH / "twins" / "gough_stewart_eq.mbs", 0.05, limit=600.0),
    # the PUMA-like arm's section in (j3, j5), singular w.r.t. the hand's pose, against its
    # forearm's absolute angle and its wrist's frames by hand (about 6 CPU minutes each;
    # stopped after 15)
    Case("puma_arm", EXAMPLES / "puma_arm.mbs", BENCH / "twins" / "puma_arm_eq.mbs", 0.1,
         limit=900.0),
)


class TimeUp(Exception):
    """A run took longer than its limit (raised from solve.run's progress callback, which
    stops the solver on the way out)."""


@dataclass
class Outcome:
    cpu: Optional[float]  # CUIK's user time; None: stopped at the limit, unfinished
    boxes: int
    points_share: float  # traced points within SIGMA of a box
    boxes_share: float  # boxes crossed by a traced curve
    n_points: int
    n_variables: int


class Traces:
    """One trace per source file, computed when first needed."""

    def __init__(self):
        self.cache: dict = {}

    def get(self, path: Path):
        if path not in self.cache:
            from mbsl.driver import compile_file
            from mbsl.numeric import NumericSystem
            from mbsl.trace import trace
            system = compile_file(str(path))
            num = NumericSystem.from_system(system)
            self.cache[path] = (system, num, trace(num, 200, 0.05, 0))
        return self.cache[path]


def compile_cuik(path: Path, sigma: float) -> tuple[str, str, int]:
    """(.cuik text, .param text, number of variables) of a source file."""
    from mbsl.driver import compile_file
    from mbsl.targets import TARGETS, TargetOptions, prepare
    from mbsl.targets.cuik import render_param
    system = compile_file(str(path))
    target = TARGETS["cuik"]
    opts = TargetOptions(sigma=sigma, source_name=path.name)
    return (target.render(prepare(system, target), opts), render_param(system, opts),
            system.n_variables)


def _stopper(limit: Optional[float]):
    """A progress callback for solve.run that stops the run after ``limit`` wall seconds."""
    def progress(elapsed: float, boxes: int) -> None:
        if limit is not None and elapsed > limit:
            raise TimeUp(boxes)
    return progress


def solve_once(binary: str, folder: Path, name: str, cuik: str, param: str,
               keep: Optional[Path], limit: Optional[float] = None):
    """Run cuik on the texts in a fresh folder: (the .sol read back, None), or (None, the
    boxes written so far) where the run was stopped at its limit."""
    from mbsl.frontend.sol import read_file
    from mbsl.solve import run
    work = Path(tempfile.mkdtemp(prefix=f"{name}-", dir=folder))
    (work / f"{name}.cuik").write_text(cuik, encoding="utf-8")
    (work / f"{name}.param").write_text(param, encoding="utf-8")
    try:
        outcome = run(binary, str(work), name, progress=_stopper(limit), interval=1.0)
    except TimeUp as up:
        shutil.rmtree(work)
        return None, up.args[0]
    if outcome.returncode != 0:
        from mbsl.solve import log_tail
        sys.exit(f"{binary} {name} exited with status {outcome.returncode}:\n"
                 + log_tail(outcome.log, 20))
    if keep is not None:
        keep.mkdir(parents=True, exist_ok=True)
        for f in work.iterdir():
            shutil.copy(f, keep / f"{work.name}{f.suffix}")
    from mbsl.errors import MbslError
    try:
        sol, _ = read_file(outcome.sol)
    except MbslError as e:  # a solution file our reader refuses: keep it, say where
        saved = Path(tempfile.mkdtemp(prefix=f"bench_cuik-{name}-"))
        for f in work.iterdir():
            shutil.copy(f, saved / f.name)
        where = f" at line {e.span.line}" if e.span is not None else ""
        sys.exit(f"{name}: mbslc cannot read CUIK's solution file{where} ({e.message}); the "
                 f"run's files are kept in {saved}")
    shutil.rmtree(work)
    return sol, None


def measure(sol, traced) -> tuple[float, float, int]:
    system, num, result = traced
    if not sol.boxes:  # CUIK found no solution (its file then names no variable)
        return (0.0 if len(result.points) else 1.0), 1.0, len(result.points)
    from mbsl.boxes import compare
    from mbsl.targets.cuik import safe_names
    agreement = compare(sol, result, num, safe_names(system))
    return agreement.points_share, agreement.boxes_share, len(result.points)


def face_systems(path: Path, sigma: float) -> list[tuple[str, str, str, int]]:
    """(name, .cuik text, .param text, variables) of each face system of --faces."""
    from mbsl.driver import compile_file
    from mbsl.passes import Options
    from mbsl.targets import TARGETS, TargetOptions, prepare
    from mbsl.targets.cuik import render_param
    whole = compile_file(str(path), Options(faces=True))
    target = TARGETS["cuik"]
    opts = TargetOptions(sigma=sigma, source_name=path.name)
    return [(f.name, target.render(prepare(f, target), opts), render_param(f, opts),
             f.n_variables) for f in whole.faces]


def run_faces(label: str, binary: str, folder: Path, faces, traced, repeat: int,
              keep: Optional[Path], limit: Optional[float] = None) -> list[Outcome]:
    """Each run solves every face system in turn; its CPU time and boxes are the sums, and
    its completeness that of all the faces' boxes against the whole system's trace (a
    traced point is on the boxes if it is within SIGMA of a box of any face, compared in
    the configuration variables that face shares with the whole system)."""
    from mbsl.boxes import compare
    from mbsl.targets.cuik import safe_names
    system, num, result = traced
    names = safe_names(system)
    n_var = max(n for *_, n in faces)
    out = []
    for k in range(repeat):
        cpu, boxes, on_curve = 0.0, 0, []
        nearest = np.full(len(result.points), np.inf)
        sigma = None
        for name, cuik, param, _ in faces:
            sol, written = solve_once(binary, folder, name, cuik, param, keep, limit)
            if sol is None:
                print(f"  {label} run {k + 1}: {name} unfinished, stopped after {limit:g} s "
                      f"with {written} boxes", file=sys.stderr, flush=True)
                out.append(Outcome(None, boxes + written, float("nan"), float("nan"), 0,
                                   n_var))
                return out
            if sol.inconsistent:  # CUIK's simplification found no solution: no time taken
                print(f"    {name}: no solution (CUIK: inconsistent system)", file=sys.stderr,
                      flush=True)
                continue
            if not sol.complete or sol.statistics is None or sol.statistics.user_time is None:
                sys.exit(f"{name}: CUIK's solution file has no statistics (interrupted?)")
            cpu += sol.statistics.user_time
            boxes += len(sol.boxes)
            print(f"    {name}: {sol.statistics.user_time:.1f} s CPU, {len(sol.boxes)} boxes",
                  file=sys.stderr, flush=True)
            if sol.boxes:
                agreement = compare(sol, result, num, names)
                sigma = agreement.sigma
                nearest = np.minimum(nearest, agreement.point_distance)
                on_curve.extend(agreement.box_on)
        share = float(np.mean(nearest <= sigma)) if sigma is not None and len(nearest) \
            else float(not len(nearest))
        boxes_share = float(np.mean(on_curve)) if on_curve else 1.0
        out.append(Outcome(cpu, boxes, share, boxes_share, len(result.points), n_var))
        print(f"  {label} run {k + 1}: {cpu:.1f} s CPU in {len(faces)} systems, {boxes} "
              f"boxes, {100 * share:.2f} % of {len(result.points)} traced points on the "
              f"boxes, {100 * boxes_share:.2f} % of the boxes on the curves", file=sys.stderr,
              flush=True)
    return out


def run_system(label: str, binary: str, folder: Path, cuik: str, param: str, n_var: int,
               traced, repeat: int, keep: Optional[Path],
               limit: Optional[float] = None) -> list[Outcome]:
    out = []
    for k in range(repeat):
        sol, boxes = solve_once(binary, folder, label, cuik, param, keep, limit)
        if sol is None:  # stopped at the limit: the next runs would be too
            print(f"  {label} run {k + 1}: unfinished, stopped after {limit:g} s with {boxes} "
                  "boxes", file=sys.stderr, flush=True)
            out.append(Outcome(None, boxes, float("nan"), float("nan"), 0, n_var))
            break
        if not sol.complete or sol.statistics is None or sol.statistics.user_time is None:
            sys.exit(f"{label}: CUIK's solution file has no statistics (interrupted?)")
        share, boxes_share, n_points = measure(sol, traced)
        out.append(Outcome(sol.statistics.user_time, len(sol.boxes), share, boxes_share,
                           n_points, n_var))
        print(f"  {label} run {k + 1}: {sol.statistics.user_time:.1f} s CPU, {len(sol.boxes)} "
              f"boxes, {100 * share:.2f} % of {n_points} traced points on the boxes, "
              f"{100 * boxes_share:.2f} % of the boxes on the curves", file=sys.stderr,
              flush=True)
    return out


def median_row(label: str, runs: list[Outcome], limit: Optional[float] = None) -> dict:
    if runs[-1].cpu is None:
        return {"label": label, "n": runs[0].n_variables, "cpu": None, "limit": limit,
                "boxes": runs[-1].boxes}
    return {"label": label, "n": runs[0].n_variables,
            "cpu": statistics.median(r.cpu for r in runs),
            "cpus": [r.cpu for r in runs],
            "boxes": statistics.median(r.boxes for r in runs),
            "points": statistics.median(r.points_share for r in runs),
            "curves": statistics.median(r.boxes_share for r in runs)}


def fmt(row: dict) -> str:
    if row["cpu"] is None:
        return (f"{row['n']} | unfinished: stopped after {row['limit']:g} s wall | "
                f"{row['boxes']:,} so far | | ")
    times = " / ".join(f"{c:.1f}" for c in row["cpus"])
    return (f"{row['n']} | {row['cpu']:.1f} ({times}) | {row['boxes']:,.0f} | "
            f"{100 * row['points']:.2f} % | {100 * row['curves']:.2f} %")


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--cuik", default=None, metavar="PATH",
                   help="the cuik binary (default: $MBSL_CUIK, else cuik on PATH)")
    p.add_argument("--repeat", type=int, default=3, help="runs of each system (default 3)")
    p.add_argument("--only", default="", help="comma-separated case names: "
                   + ", ".join(c.name for c in CASES))
    p.add_argument("--sigma", type=float, default=None,
                   help="SIGMA for every case (default: each case's own)")
    p.add_argument("--file", action="append", default=[],
                   metavar="LABEL=SYSTEM.cuik:TRACED.mbs or LABEL=SYSTEM.mbs",
                   help="also run this .cuik file as it is, against the trace of TRACED.mbs "
                   "(or this .mbs file, compiled, against its own trace); repeatable")
    p.add_argument("--limit", type=float, default=None, metavar="SECONDS",
                   help="stop a run after this many wall seconds and report it unfinished "
                   "(default: each case's own, most have none)")
    p.add_argument("--faces", action="store_true",
                   help="also solve each case's mechanism system split by its joint limits "
                   "(mbslc --faces: one system per set of limits at a bound) and give the "
                   "sums over its systems, against the whole system's trace")
    p.add_argument("--keep", type=Path, default=None, metavar="DIR",
                   help="copy every run's .cuik, .param, .sol and .log into DIR")
    args = p.parse_args()
    if args.repeat < 1:
        p.error("--repeat must be at least 1")
    if args.limit is not None and not args.limit > 0:
        p.error("--limit must be a positive number of seconds")
    from mbsl.solve import CuikNotFound, find_cuik
    try:
        binary = find_cuik(args.cuik)
    except CuikNotFound as exc:
        print(f"bench_cuik: skipped, no CUIK solver: {exc}", file=sys.stderr)
        return 0
    known = {c.name: c for c in CASES}
    only = [n for n in args.only.split(",") if n]
    for n in only:
        if n not in known:
            p.error(f"--only: no case '{n}'; the cases are " + ", ".join(known))
    cases = [known[n] for n in only] if only else ([] if args.file else list(CASES))
    files = []
    for spec in args.file:
        label, _, rest = spec.partition("=")
        system, _, traced = rest.partition(":")
        if not traced and system.endswith(".mbs"):
            traced = system
        if not (label.isidentifier() and system and traced):
            p.error(f"--file {spec}: expected LABEL=SYSTEM.cuik:TRACED.mbs or LABEL=SYSTEM.mbs "
                    "(LABEL a name: it names the solver's files)")
        files.append((label, Path(system), Path(traced)))
    traces = Traces()
    print(f"CUIK: {binary}; {args.repeat} run(s) of each system, one at a time", file=sys.stderr)
    lines = ["| case | system | SIGMA | variables | CUIK CPU s, median (runs) | boxes | "
             "traced points on boxes | boxes on curves | CPU ratio to twin |",
             "|---|---|---|---|---|---|---|---|---|"]
    with tempfile.TemporaryDirectory(prefix="bench_cuik-") as tmp:
        folder = Path(tmp)
        for case in cases:
            sigma = args.sigma if args.sigma is not None else case.sigma
            rows = []
            for label, path in (("mbslc", case.derived), ("twin", case.twin)):
                cuik, param, n_var = compile_cuik(path, sigma)
                stem = f"{case.name}_{label}"
                limit = args.limit if args.limit is not None else case.limit
                rows.append(median_row(label, run_system(
                    stem, binary, folder, cuik, param, n_var, traces.get(path), args.repeat,
                    args.keep, limit), limit))
            if rows[0]["cpu"] is None or rows[1]["cpu"] is None:
                ratio = "—"
            elif rows[1]["cpu"] > 0:
                ratio = f"x{rows[0]['cpu'] / rows[1]['cpu']:.2f}"
            else:  # CUIK timed both at 0 s (a few boxes): no ratio
                ratio = "both 0 s" if rows[0]["cpu"] == 0 else "inf"
            lines.append(f"| {case.name} | mbslc `{case.derived.relative_to(ROOT)}` | {sigma:g} | "
                         f"{fmt(rows[0])} | {ratio} |")
            lines.append(f"| | twin `{case.twin.relative_to(ROOT)}` | {sigma:g} | {fmt(rows[1])} "
                         "| |")
            from mbsl.driver import compile_file
            if args.faces and compile_file(str(case.derived)).limits:
                faces = face_systems(case.derived, sigma)
                limit = args.limit if args.limit is not None else case.limit
                row = median_row("faces", run_faces(
                    f"{case.name}_faces", binary, folder, faces, traces.get(case.derived),
                    args.repeat, args.keep, limit), limit)
                ratio = (f"x{row['cpu'] / rows[1]['cpu']:.2f}" if row["cpu"] is not None
                         and rows[1]["cpu"] else "—")
                lines.append(f"| | mbslc --faces ({len(faces)} systems; variables: the "
                             f"largest) | {sigma:g} | {fmt(row)} | {ratio} |")
        for label, system, traced in files:
            sigma = args.sigma if args.sigma is not None else 0.05
            if system.suffix == ".mbs":
                cuik, param, n_var = compile_cuik(system, sigma)
            else:
                from mbsl.driver import compile_file
                from mbsl.targets.cuik import render_param
                cuik = system.read_text(encoding="utf-8")
                param = render_param(compile_file(str(traced)), _options(sigma, system.name))
                n_var = sum(1 for _ in _variables(cuik))
            row = median_row(label, run_system(label, binary, folder, cuik, param, n_var,
                                               traces.get(traced), args.repeat, args.keep,
                                               args.limit), args.limit)
            lines.append(f"| {label} | `{system}` (traced: `{traced}`) | {sigma:g} | {fmt(row)} "
                         "| |")
    print("\n".join(lines))
    return 0


def _options(sigma: float, name: str):
    from mbsl.targets import TargetOptions
    return TargetOptions(sigma=sigma, source_name=name)


def _variables(cuik: str):
    """The declared variable names of a .cuik text (lines 'name : [lo, hi]')."""
    import re
    for line in cuik.splitlines():
        m = re.match(r"\s*([A-Za-z]\w*)\s*:\s*\[", line)
        if m:
            yield m.group(1)


if __name__ == "__main__":
    sys.exit(main())
