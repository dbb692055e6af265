"""``mbslc sweep``: a family of sections, each traced (or solved by CUIK) on a Dask cluster.

A sweep flag is a ``--section`` whose value is a list or a range::

    --section 'platform.z = 0.8:1.6:9'                   start:stop:count, both ends in
    --section 'platform.z = 0.8, 1.2, 1.6'               a list
    --section 'platform.orientation = rot(x, 0:20*deg:3)'   a range inside the right side
    --section 'platform.x = 0'                           one value: a fixed cut

Several flags form the grid (their product, the first flag slowest). Each grid
point is one job: the file compiled with those sections (exactly as ``--section``
would compile it) and traced (or solved), run as a Dask task; the cluster is a
``LocalCluster`` of worker processes, or an existing one (``--scheduler``).

Each job's result is cached on disk under a key of the compiled system (the file
compiled without the sweep's sections, as the json target writes it), the job's
section texts, what is run on it and the version of mbsl: a sweep stopped and
run again computes only the sections it does not have. A section that fails
(its error, located in its own text) is reported with its values; the others go
on. Dask retries the jobs of a worker that dies.

The layers: :func:`parse_axis` (a flag's text -> values, errors located in the
flag), :class:`Job` and :func:`run_job` (what a worker runs; plain data in and
out), :class:`Cache`, :func:`run_jobs` (the cluster), then the CSV and the
picture.
"""

from __future__ import annotations

import functools
import hashlib
import itertools
import json
import os
import tempfile
import uuid
from dataclasses import asdict, dataclass
from typing import Callable, Optional, Sequence

from .errors import MbslError, Span

#: the most sections one sweep runs (a grid is a product: two flags of 1000 values each
#: are a million sections, days of work, refused before anything starts)
MAX_SECTIONS = 100_000


# ------------------------------------------------------------------ axes
@dataclass(frozen=True)
class Axis:
    """One sweep flag: the section text of each of its values, and each value's number."""

    column: str  # the CSV column of its values
    sections: tuple[str, ...]  # the section text for each value
    values: tuple[float, ...]  # each value's number (a constant's, radians for angles)
    labels: tuple[str, ...]  # each value as shown: its section, or the right side for a
    # range inside it (rot(x, 30*deg))


def _scan(text: str):
    """(position, character, depth) of the structural characters of text, outside ( )."""
    depth = 0
    for i, ch in enumerate(text):
        if ch in "([":
            depth += 1
        elif ch in ")]":
            depth -= 1
        if ch in "=,:()[]":
            yield i, ch, depth


def _span(file: str, text: str, start: int, end: int) -> Span:
    """The span of text[start:end] (lines and columns 1-based), at least one column."""
    line = text.count("\n", 0, start) + 1
    col = start - text.rfind("\n", 0, start)
    end_line = text.count("\n", 0, end) + 1
    end_col = end - text.rfind("\n", 0, end)
    if end_line == line:
        end_col = max(end_col, col + 1)
    return Span(file, line, col, end_line, end_col)


def split_axis(text: str, file: str) -> tuple[int, list[tuple[int, int]], str]:
    """Where a flag's values are: (start of the right side, the value pieces as (start,
    end) positions, the kind: 'one', 'list' or 'range'). A range start:stop:count may stand
    anywhere in the right side (rot(x, 0:20*deg:3)); a list is the whole right side."""
    marks = list(_scan(text))
    eqs = [i for i, ch, d in marks if ch == "=" and d == 0]
    if not eqs:
        raise MbslError("'=' is missing: a sweep section is QUANTITY = VALUES, as "
                        "'platform.z = 0.8:1.6:9'", _span(file, text, 0, max(len(text), 1)))
    if len(eqs) > 1:
        raise MbslError("one equation per sweep flag: give each swept quantity its own "
                        "--section", _span(file, text, eqs[1], eqs[1] + 1))
    rhs = eqs[0] + 1
    marks = [m for m in marks if m[0] > rhs]  # the right side's
    colons = [(i, d) for i, ch, d in marks if ch == ":"]
    if colons:
        depth = colons[0][1]
        if len(colons) != 2 or colons[1][1] != depth:
            where = colons[2][0] if len(colons) > 2 else colons[0][0]
            raise MbslError("a range is start:stop:count, one per flag", _span(
                file, text, where, where + 1))
        # the piece of the right side holding the colons: between the separators around it
        first, last = colons[0][0], colons[1][0]
        start = max([i + 1 for i, ch, d in marks if i < first and ch in ",([" and d == depth],
                    default=rhs)
        end = next((i for i, ch, d in marks if i > last and (
            (ch == "," and d == depth) or (ch in ")]" and d == depth - 1))), len(text))
        return rhs, [(start, first), (first + 1, last), (last + 1, end)], "range"
    commas = [i for i, ch, d in marks if ch == "," and d == 0]
    bounds = [rhs] + [c + 1 for c in commas]
    ends = commas + [len(text)]
    return rhs, list(zip(bounds, ends)), "list" if commas else "one"


def _value_expr(text: str, start: int, end: int, file: str):
    """The expression text[start:end] parsed alone, its spans where it stands in the flag.

    It is parsed as the section 'v = VALUE' written over the flag's text with everything
    before the value blanked (newlines kept), so that an error in it is located in the
    flag as written."""
    from .frontend.mbs import parse_section
    piece = text[start:end]
    if not piece.strip():
        raise MbslError("a value is missing here", _span(file, text, start, max(end, start + 1)))
    head = "".join(ch if ch == "\n" else " " for ch in text[:start])
    line_start = head.rfind("\n") + 1
    if start - line_start >= 3:
        head = head[:line_start] + "v =" + head[line_start + 3:]
    else:  # no room for 'v =' before the value on its line (columns off by 4)
        head = "v = "
    items = parse_section(head + piece, file)
    return items[0].rhs


def parse_axis(text: str, system, file: str) -> Axis:
    """A sweep flag's values over the compiled system's constants (exact: a range's k-th
    value is start + k (stop - start) / (count - 1)); errors located in the flag's text."""
    import sympy

    from .passes.lower import constant_of_system
    from .targets.mbs import MbsPrinter
    rhs, pieces, kind = split_axis(text, file)
    lhs = " ".join(text[:rhs - 1].split())
    consts = system.constant_values()
    printer = MbsPrinter({})

    def exact(start: int, end: int, what: str):
        return constant_of_system(system, _value_expr(text, start, end, file), what)

    if kind == "range":
        (a0, a1), (b0, b1), (n0, n1) = pieces
        count_text = text[n0:n1].strip()
        if not count_text.isdigit() or int(count_text) < 1:
            raise MbslError(f"the count of a range start:stop:count is a whole number of "
                            f"values, at least 1, not '{count_text}'",
                            _span(file, text, n0, max(n1, n0 + 1)))
        count = int(count_text)
        if count > MAX_SECTIONS:
            raise MbslError(f"{count} values in one range: at most {MAX_SECTIONS}",
                            _span(file, text, n0, n1))
        lo, hi = exact(a0, a1, "the start of a range"), exact(b0, b1, "the end of a range")
        exprs = [lo + (hi - lo) * sympy.Rational(k, count - 1) if count > 1 else lo
                 for k in range(count)]
        degrees = "deg" in text[a0:b1]  # written in degrees: the values too (30*deg)
        texts = [_value_text(e, printer, degrees) for e in exprs]
        before, after = text[:a0].rstrip(" "), text[n1:]
        gap = "" if before.endswith("(") else " "
        sections = tuple(before + gap + t + after for t in texts)
        inner = not (after.strip() == "" and text[rhs:a0].strip() == "")
        column = " ".join((before + gap + "_" + after).split()) if inner else lhs
        labels = tuple(" ".join((text[rhs:a0] + gap + t + after).split()) if inner
                       else f"{lhs} = {t}" for t in texts)
    else:
        exprs = [exact(s, e, "a value of the sweep") for s, e in pieces]
        texts = [" ".join(text[s:e].split()) for s, e in pieces]
        sections = tuple(f"{lhs} = {t}" for t in texts)
        labels = sections
        column = lhs
    values = tuple(float(sympy.N(e.xreplace(consts), 17)) for e in exprs)
    return Axis(column, sections, values, labels)


def _value_text(e, printer, degrees: bool) -> str:
    """A range's value as MBSL text, exact: 0.9, pi/9, h/2; in degrees (30*deg) where the
    range was written in degrees and the value is a rational number of them."""
    import sympy
    if degrees:
        q = sympy.nsimplify(e / (sympy.pi / 180))
        if q.is_Rational:
            return printer.doprint(q) + "*deg" if q != 0 else "0"
    return printer.doprint(e)


def grid(axes: Sequence[Axis]) -> list[tuple[int, ...]]:
    """The grid points as indices into each axis's values, the first axis slowest."""
    return list(itertools.product(*(range(len(a.sections)) for a in axes)))


# ------------------------------------------------------------------ jobs
@dataclass(frozen=True)
class Job:
    """What one worker runs: the file's text compiled with the sections, then traced or
    solved. Plain data, so that it travels to any worker (no path on the client's disk is
    read there: the text travels)."""

    text: str
    file: str
    sections: tuple[str, ...]
    frontend: Optional[str] = None
    base: Optional[str] = None
    tip: Optional[str] = None
    wrt: Optional[tuple] = None
    simplify: bool = False
    outputs: tuple = ()
    inputs: tuple = ()
    mode: str = "trace"  # mbslc trace on the section, or "solve": the real CUIK
    points: int = 200
    step: float = 0.05
    seed: int = 0
    sigma: float = 0.05
    cuik: Optional[str] = None  # the solver, a path valid on the workers


def run_job(job: Job) -> dict:
    """Run one section (on a worker). Returns {"names", "pieces" (list of arrays),
    "labels", "dimension", "seeds", "converged", "seconds"} or, for a mistake in the input
    (a section outside a limit, ...), {"error": the diagnostic as mbslc prints it}; with
    "warnings", the compiler's warnings and notes as mbslc prints them."""
    import io

    from .cli import _Reporter, compile_source
    from .passes import Options
    stream = io.StringIO()
    reporter = _Reporter(stream)
    options = Options(wrt=job.wrt, simplify=job.simplify, sections=job.sections,
                      outputs=job.outputs, inputs=job.inputs)
    try:  # as mbslc FILE --section ... compiles it
        system = compile_source(reporter, job.text, job.file, options, job.frontend,
                                job.base, job.tip)
        for w in system.warnings:
            reporter.show(w)
        warnings = stream.getvalue()
        stream.seek(0)
        stream.truncate()
        result = _solve_job(job, system) if job.mode == "solve" else _trace_job(job, system)
        result["warnings"] = warnings
        return result
    except MbslError as err:
        diag = err.diagnostic
        if diag.span is None and diag.file is None:  # as the command line says it
            return {"error": f"mbslc: error: {diag.message}\n"}
        reporter.show(diag)
        return {"error": stream.getvalue()}


def _trace_job(job: Job, system) -> dict:
    from .numeric import NumericSystem
    from .trace import trace
    num = NumericSystem.from_system(system)
    if num.m == 0:
        raise MbslError("the system has no equation to trace")
    result = trace(num, job.points, job.step, job.seed)
    return {"names": list(result.names), "pieces": [p.copy() for p in result.pieces],
            "labels": [int(c) for c in result.labels], "dimension": int(result.dimension),
            "piece_dimensions": [int(result.piece_dimension(k))
                                 for k in range(len(result.pieces))],
            "seeds": int(result.seeds_tried), "converged": int(result.seeds_converged),
            "seconds": float(result.seconds)}


def _solve_job(job: Job, system) -> dict:
    """The real CUIK on the section: its boxes' centres are the points (one piece each)."""
    import shutil

    import numpy as np

    from . import solve
    from .frontend import sol as sol_frontend
    from .targets.cuik import safe_names, solver_inputs
    folder = tempfile.mkdtemp(prefix="mbslc-sweep-")
    try:
        for name, text in solver_inputs(system, "section", job.sigma,
                                        os.path.basename(job.file)).items():
            with open(os.path.join(folder, name), "w", encoding="utf-8") as f:
                f.write(text)
        outcome = solve.run(job.cuik, folder, "section")
        if outcome.returncode != 0 or not os.path.exists(outcome.sol):
            tail = solve.log_tail(outcome.log)
            raise MbslError(f"{job.cuik} exited with status {outcome.returncode} after "
                            f"{outcome.seconds:.1f} s" + (f": {tail}" if tail else ""))
        with open(outcome.sol, "rb") as f:
            sol = sol_frontend.parse(sol_frontend.decode(outcome.sol, f.read()), outcome.sol)
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    back = {v: k for k, v in safe_names(system).items()}
    names = [back.get(n, n) for n in sol.names]
    pieces = [(np.array(box.lo) + np.array(box.hi))[None, :] / 2 for box in sol.boxes]
    return {"names": names, "pieces": pieces, "labels": [0] * len(pieces), "dimension": 0,
            "seeds": 0, "converged": len(pieces), "seconds": float(outcome.seconds)}


# ------------------------------------------------------------------ cache
def system_digest(system) -> str:
    """A digest of a compiled system: its json rendering (every equation, variable, range
    and role, in order)."""
    from .targets import TARGETS, TargetOptions, prepare
    target = TARGETS["json"]
    text = target.render(prepare(system, target), TargetOptions(source_name="sweep"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


@functools.lru_cache(maxsize=None)
def code_digest() -> str:
    """A digest of mbsl's own code (every module, the grammar, the templates): a result
    computed by another version of trace is not this one's, whatever the version number
    says (the cache would serve a development checkout stale results)."""
    from pathlib import Path

    from .resources import grammar_path, templates_dir
    package = Path(__file__).resolve().parent
    files = sorted(package.rglob("*.py")) + sorted(grammar_path().parent.glob("*.lark")) \
        + sorted(templates_dir().glob("*.j2"))
    h = hashlib.sha256()
    for path in files:
        h.update(path.name.encode("utf-8"))
        h.update(path.read_bytes())
    return h.hexdigest()


def job_key(digest: str, job: Job) -> str:
    """The cache key of a job: the compiled system, the sections, what runs on them, and
    the code that runs it."""
    from . import __version__
    what = {k: v for k, v in asdict(job).items() if k not in ("text", "file")}
    blob = json.dumps({"mbsl": __version__, "code": code_digest(), "system": digest, **what},
                      sort_keys=True, default=list)
    return hashlib.sha256(blob.encode("utf-8")).hexdigest()


def default_cache() -> str:
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "mbslc", "sweep")


class Cache:
    """Results on disk, one .npz file per key, written whole (temporary file, rename)."""

    def __init__(self, folder: Optional[str]):
        self.folder = folder

    def path(self, key: str) -> str:
        return os.path.join(self.folder, key + ".npz")

    def load(self, key: str) -> Optional[dict]:
        import numpy as np
        if self.folder is None or not os.path.isfile(self.path(key)):
            return None
        try:
            with np.load(self.path(key), allow_pickle=False) as data:
                meta = json.loads(str(data["meta"]))
                points, piece = data["points"], data["piece"]
        except (OSError, ValueError, KeyError):
            return None  # a damaged entry is computed again
        meta["pieces"] = [points[piece == k] for k in range(len(meta["labels"]))]
        return meta

    def store(self, key: str, result: dict) -> None:
        import numpy as np
        if self.folder is None or "error" in result:
            return
        os.makedirs(self.folder, exist_ok=True)
        pieces = result["pieces"]
        n = len(result["names"])
        points = np.vstack(pieces) if pieces else np.zeros((0, n))
        piece = np.concatenate([np.full(len(p), k) for k, p in enumerate(pieces)]) \
            if pieces else np.zeros(0, dtype=int)
        meta = {k: v for k, v in result.items() if k != "pieces"}
        fd, tmp = tempfile.mkstemp(dir=self.folder, suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as f:
                np.savez(f, points=points, piece=piece, meta=np.array(json.dumps(meta)))
            os.replace(tmp, self.path(key))
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise


# ---------------------------------------------------------------- cluster
def _warm() -> None:
    """Import what a job needs, once per worker, before the first job (start-up, not
    sweep time)."""
    from . import driver, numeric, trace  # noqa: F401


def connect(workers: Optional[int], scheduler: Optional[str]):
    """(client, cluster or None, dashboard link or None): a LocalCluster of worker
    processes (one thread each: the jobs are CPU-bound Python), or the scheduler at an
    address."""
    import logging
    import signal
    import threading

    try:
        from distributed import Client, LocalCluster
    except ImportError as exc:
        raise MbslError(f"mbslc sweep runs on Dask ({exc.name} is missing): "
                        "pip install 'mbsl[sweep]'") from None
    if scheduler is not None:
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError) as exc:
            raise MbslError(f"--scheduler {scheduler}: cannot reach the Dask scheduler "
                            f"({exc})") from None
        client.run(_warm)
        return client, None, client.dashboard_link
    n = workers or os.cpu_count() or 1
    # Ctrl-C is the client's to handle: the workers ignore SIGINT, inherited from here as
    # they are spawned (a disposition exec keeps) and set again by the preload at every
    # start (a restart after a crash spawns from a process that takes SIGINT again)
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN) \
        if threading.current_thread() is threading.main_thread() else None
    try:
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               dashboard_address=":0", silence_logs=logging.ERROR,
                               preload=["mbsl.sweep_worker"])
    finally:
        if previous is not None:
            signal.signal(signal.SIGINT, previous)
    client = Client(cluster)
    client.run(_warm)
    try:
        link = cluster.dashboard_link
    except Exception:  # no dashboard (bokeh missing)
        link = None
    return client, cluster, link


def cached_results(keys: Sequence[str], cache: Cache) -> dict:
    """The results the cache has, by key (each key once)."""
    found = {key: cache.load(key) for key in dict.fromkeys(keys)}
    return {key: r for key, r in found.items() if r is not None}


def run_jobs(client, jobs: Sequence[Job], keys: Sequence[str], cache: Cache,
             done: Callable[[int, dict, bool], None], known: Optional[dict] = None) -> None:
    """Every job's result, from the cache (known: cached_results, if read already) or the
    cluster: done(index, result, cached) as each arrives (a computed result is cached
    first). A job whose task fails on the cluster (not a mistake in the input: those are
    results) gives {"error": ...}."""
    from distributed import as_completed
    if known is None:
        known = cached_results(keys, cache)
    same: dict[str, list[int]] = {}  # the same job twice in the grid is computed once
    for i, key in enumerate(keys):
        same.setdefault(key, []).append(i)
    futures = {}
    for key, where in same.items():
        result = known.get(key)
        if result is not None:
            for i in where:
                done(i, result, True)
            continue
        # a key of its own per submission: a key shared with an earlier sweep's task
        # (released or cancelled a moment ago) would be cancelled with it
        future = client.submit(run_job, jobs[where[0]], retries=2, pure=False,
                               key=f"mbslc-section-{key[:16]}-{uuid.uuid4().hex[:12]}")
        futures[future] = key
    if not futures:
        return
    try:
        for future in as_completed(list(futures)):
            key = futures[future]
            try:
                result = future.result()
            except Exception as exc:  # the task itself failed (after Dask's retries)
                result = {"error": f"mbslc: error: the job failed on the cluster: "
                                   f"{type(exc).__name__}: {exc}\n"}
            cache.store(key, result)
            for i in same[key]:
                done(i, result, False)
    finally:  # an interrupted sweep: what has not run yet is not run
        pending = [f for f in futures if not f.done()]
        if pending:
            client.cancel(pending)


# ----------------------------------------------------------------- output
def csv_text(axes: Sequence[Axis], points: Sequence[tuple], results: Sequence[Optional[dict]],
             names: Sequence[str]) -> str:
    """Every point of every section: the section's number (1-based, grid order) and its
    values, then component and curve (as mbslc trace --csv), then the variables."""
    import csv
    import io
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow(["section"] + [a.column for a in axes] + ["component", "curve"] + list(names))
    for s, (where, result) in enumerate(zip(points, results), start=1):
        if result is None or "error" in result:
            continue
        order = [result["names"].index(n) for n in names]
        values = [repr(a.values[k]) for a, k in zip(axes, where)]
        for c, (piece, label) in enumerate(zip(result["pieces"], result["labels"]), start=1):
            for p in piece:
                w.writerow([s] + values + [label + 1, c] + [repr(float(p[j])) for j in order])
    return out.getvalue()


def picture(axes: Sequence[Axis], points, results, xy, angles: dict, title: str, fmt: str,
            layout: str = "auto") -> tuple[bytes, str]:
    """Small multiples of the sections (two swept quantities: rows the first, columns the
    second; otherwise one panel per section, in rows of up to 4), the same limits in each;
    or, where one quantity is swept and it is a coordinate, the sections overlaid in 3-D
    at their values. Returns the picture and the layout used."""
    import matplotlib
    import numpy as np
    from matplotlib.figure import Figure

    from .trace import figure_bytes, named_column
    matplotlib.rcParams["svg.hashsalt"] = "mbsl"
    swept = [k for k, a in enumerate(axes) if len(a.sections) > 1]

    def pieces(result):
        """(u, v, component, drawn as a line?) of each piece: curves as lines; points,
        surfaces' samples and a curve seen end-on as dots."""
        dims = result.get("piece_dimensions") or [result["dimension"]] * len(result["pieces"])
        for piece, label, d in zip(result["pieces"], result["labels"], dims):
            u, v = (named_column(result["names"], piece, n, angles) for n in xy)
            yield u, v, label, d == 1 and len(u) > 1

    ok = [(w, r) for w, r in zip(points, results) if r is not None and "error" not in r]
    colours = matplotlib.colormaps["tab10"].colors
    if layout == "auto":
        layout = "grid"
        if len(swept) == 1:
            k = swept[0]
            coord = _coordinate(axes[k], k, ok)
            if coord is not None and coord not in xy and not any(
                    coord in angles.get(n, ()) for n in xy):
                layout = "3d"
    label = lambda n: n + (" (rad)" if n in angles else "")  # noqa: E731
    if layout == "3d":
        k = swept[0] if swept else 0
        fig = Figure(figsize=(7.2, 6.4), dpi=100)
        ax = fig.add_subplot(projection="3d")
        cmap = matplotlib.colormaps["viridis"]
        n = max(len(axes[k].values) - 1, 1)
        for where, result in ok:
            z = axes[k].values[where[k]]
            colour = cmap(where[k] / n)
            for u, v, _, line in pieces(result):
                ax.plot(u, v, np.full(len(u), z), "-" if line else "o", color=colour,
                        linewidth=1.0, markersize=2)
        ax.set_xlabel(label(xy[0]))
        ax.set_ylabel(label(xy[1]))
        ax.set_zlabel(axes[k].column)
        ax.set_title(f"{title}: {len(ok)} of {len(points)} sections")
        return figure_bytes(fig, fmt), layout
    two = len(swept) == 2
    if two:
        rows_axis, cols_axis = swept
        nrows, ncols = len(axes[rows_axis].values), len(axes[cols_axis].values)
    else:
        ncols = min(4, len(points))
        nrows = -(-len(points) // ncols)
    size = 2.6
    fig = Figure(figsize=(size * ncols + 0.6, size * nrows + 0.8), dpi=100)
    grid_axes = fig.subplots(nrows, ncols, squeeze=False, sharex=True, sharey=True)
    for s, (where, result) in enumerate(zip(points, results)):
        row, col = (where[rows_axis], where[cols_axis]) if two else divmod(s, ncols)
        ax = grid_axes[row][col]
        if two:  # the values on the margins: columns above, rows left
            name = axes[cols_axis].labels[col] if row == 0 else ""
            if col == 0:
                ax.annotate(axes[rows_axis].labels[row], (-0.32, 0.5),
                            xycoords="axes fraction", rotation=90, ha="center",
                            va="center", fontsize=8)
        else:
            name = "\n".join(a.labels[k] for a, k in zip(axes, where)
                             if len(a.sections) > 1) or "the section"
        if result is None or "error" in result:
            ax.text(0.5, 0.5, "failed" if result is not None else "not computed",
                    transform=ax.transAxes, ha="center", va="center", color="firebrick")
        elif not result["pieces"]:
            ax.text(0.5, 0.5, "no singular\nconfiguration found", transform=ax.transAxes,
                    ha="center", va="center", fontsize=8)
        else:
            for u, v, c, line in pieces(result):
                ax.plot(u, v, "-" if line else "o", color=colours[c % len(colours)],
                        linewidth=1.0, markersize=2)
        ax.set_title(name, fontsize=8)
        ax.grid(True, linewidth=0.3, alpha=0.5)
        ax.tick_params(labelsize=7)
    for s in range(len(points), nrows * ncols):  # the last row's unused panels
        grid_axes[s // ncols][s % ncols].set_visible(False)
    for ax in grid_axes[-1]:
        ax.set_xlabel(label(xy[0]), fontsize=8)
    for row in grid_axes:
        row[0].set_ylabel(label(xy[1]), fontsize=8)
    fig.suptitle(f"{title}: {len(ok)} of {len(points)} sections")
    fig.tight_layout()
    return figure_bytes(fig, fmt), layout


def _coordinate(axis: Axis, k: int, ok) -> Optional[str]:
    """The variable the swept quantity of axis k is, if it is one: equal to the section's
    value at every point of every section (platform.z is the variable platform_z)."""
    import numpy as np
    found = None
    for where, result in ok:
        if not result["pieces"]:
            continue
        pts = np.vstack(result["pieces"])
        value = axis.values[where[k]]
        same = {n for j, n in enumerate(result["names"])
                if np.allclose(pts[:, j], value, atol=1e-9, rtol=0)}
        found = same if found is None else found & same
        if not found:
            return None
    return min(found) if found else None
