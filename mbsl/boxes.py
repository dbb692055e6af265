"""CUIK's solution boxes: pictures, CSV, and the comparison with a trace.

Pure functions over a :class:`~mbsl.frontend.sol.SolutionFile` (and, for the
comparison, a :class:`~mbsl.trace.TraceResult`):

- ``box_columns``: the interval of each box in a variable, or in an angle
  (radians) from the intervals of its cosine and sine;
- ``draw_boxes``: the boxes as rectangles in two variables, optionally with
  traced curves over them (``trace --compare``);
- ``csv_text``: every box, its CUIK number, error and time, and for every
  variable the interval and its centre;
- ``compare``: the agreement of the two methods, both ways, in the
  configuration variables both systems have (the multipliers left out: ξ is
  defined up to its sign, and where two rows of dΦ_z vanish together CUIK
  covers a whole arc of ξ for one configuration). A traced point is on the
  boxes when its max-norm distance to the nearest box is at most the box
  size (SIGMA); a box is on a traced curve when a segment between
  consecutive traced points crosses it (enlarged by the run's EPSILON, the
  numerical tolerance CUIK's boxes carry).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

from .errors import MbslError
from .frontend.sol import SolutionFile


# ------------------------------------------------------------------ columns
def _angle_interval(c_lo, c_hi, s_lo, s_hi) -> tuple[np.ndarray, np.ndarray]:
    """The range of atan2(s, c) over each rectangle [c_lo, c_hi] x [s_lo, s_hi].

    A rectangle that does not contain the origin spans less than pi: its angles lie
    between those of two corners. Unwrapped around the first corner, centred in
    (-pi, pi]; a rectangle around the origin gives [-pi, pi]."""
    corners = np.stack([np.arctan2(s, c) for c, s in ((c_lo, s_lo), (c_hi, s_lo),
                                                       (c_hi, s_hi), (c_lo, s_hi))])
    ref = corners[0]
    unwrapped = ref + (corners - ref + np.pi) % (2 * np.pi) - np.pi
    lo, hi = unwrapped.min(axis=0), unwrapped.max(axis=0)
    mid = (lo + hi) / 2
    shift = 2 * np.pi * np.round(mid / (2 * np.pi))
    lo, hi = lo - shift, hi - shift
    around = (c_lo <= 0) & (c_hi >= 0) & (s_lo <= 0) & (s_hi >= 0)
    return np.where(around, -np.pi, lo), np.where(around, np.pi, hi)


def box_columns(sol: SolutionFile, name: str, angles: Optional[dict] = None):
    """(lo, hi) of every box in a variable, or in an angle given as name -> (cos, sin)."""
    lo, hi = sol.arrays()
    if name in sol.names:
        k = sol.names.index(name)
        return lo[:, k], hi[:, k]
    c, s = (angles or {})[name]
    ic, is_ = sol.names.index(c), sol.names.index(s)
    return _angle_interval(lo[:, ic], hi[:, ic], lo[:, is_], hi[:, is_])


def plot_variables(sol: SolutionFile, plot: Optional[Sequence[str]],
                   preferred: Sequence[str] = (), angles: Optional[dict] = None
                   ) -> tuple[str, str]:
    """The two axes of a picture of the boxes: --plot, else the first two preferred names
    the boxes have (the outputs), else the first two variables of the boxes."""
    angles = {a: cs for a, cs in (angles or {}).items()
              if cs[0] in sol.names and cs[1] in sol.names}
    if plot is not None:
        xy = tuple(plot)
        if len(xy) != 2:
            raise MbslError(f"--plot takes two names, X,Y; got {len(xy)}")
        for n in xy:
            if n not in sol.names and n not in angles:
                raise MbslError(f"--plot: '{n}' is not a variable of the boxes; their "
                                "variables are " + ", ".join(sol.names), file=sol.file)
        return xy
    usable = [n for n in preferred if n in sol.names or n in angles]
    if len(usable) >= 2:
        return usable[0], usable[1]
    if len(sol.names) < 2:
        raise MbslError("the boxes have fewer than two variables to draw", file=sol.file)
    return sol.names[0], sol.names[1]


# ------------------------------------------------------------------ output
def csv_text(sol: SolutionFile) -> str:
    """One row per box: its number, error and time, then lo, hi, centre of every variable."""
    head = ["box", "err", "time"]
    for n in sol.names:
        head += [f"{n}.lo", f"{n}.hi", f"{n}.mid"]
    lines = [",".join(head)]
    for b in sol.boxes:
        row = [str(b.number), "" if b.err is None else repr(b.err),
               "" if b.time is None else repr(b.time)]
        for lo, hi in zip(b.lo, b.hi):
            row += [repr(lo), repr(hi), repr((lo + hi) / 2)]
        lines.append(",".join(row))
    return "\n".join(lines) + "\n"


def _rectangles(u_lo, u_hi, v_lo, v_hi) -> np.ndarray:
    return np.stack([np.stack([u_lo, v_lo], 1), np.stack([u_hi, v_lo], 1),
                     np.stack([u_hi, v_hi], 1), np.stack([u_lo, v_hi], 1)], 1)


def draw_boxes(sol: SolutionFile, xy: tuple[str, str], title: str, fmt: str,
               angles: Optional[dict] = None, trace=None, num=None,
               agreement: Optional["Agreement"] = None, rename: Optional[dict] = None) -> bytes:
    """The boxes as rectangles in xy (equal aspect); with a trace, its curves over them,
    and, with an agreement, the traced points off the boxes and the boxes off the curves
    marked in red. rename maps the names of xy and angles (the trace's) to the boxes'."""
    import matplotlib
    from matplotlib.collections import PolyCollection
    from matplotlib.figure import Figure

    matplotlib.rcParams["svg.hashsalt"] = "mbsl"  # reproducible SVG ids
    fig = Figure(figsize=(6.4, 6.4), dpi=100)
    ax = fig.subplots()
    rename = rename or {}
    box_angles = {a: (rename.get(c, c), rename.get(s, s)) for a, (c, s) in (angles or {}).items()}
    box_xy = [n if n in box_angles else rename.get(n, n) for n in xy]
    u_lo, u_hi = box_columns(sol, box_xy[0], box_angles)
    v_lo, v_hi = box_columns(sol, box_xy[1], box_angles)
    rects = _rectangles(u_lo, u_hi, v_lo, v_hi)
    off = np.zeros(len(rects), dtype=bool) if agreement is None else ~agreement.box_on
    ax.add_collection(PolyCollection(rects[~off], facecolors="#9ecae1", edgecolors="#2171b5",
                                     linewidths=0.6, label="CUIK boxes"))
    if off.any():
        ax.add_collection(PolyCollection(rects[off], facecolors="none", edgecolors="#d62728",
                                         linewidths=1.0, label="boxes no curve crosses"))
    if len(rects):
        ax.update_datalim(rects.reshape(-1, 2))
    if trace is not None:
        from .trace import column
        for k, piece in enumerate(trace.pieces):
            u = column(num, piece, xy[0], angles or {})
            v = column(num, piece, xy[1], angles or {})
            for name, w in ((xy[0], u), (xy[1], v)):
                if name in (angles or {}) and len(w) > 1:
                    jumps = np.flatnonzero(np.abs(np.diff(w)) > np.pi) + 1
                    u, v = np.insert(u, jumps, np.nan), np.insert(v, jumps, np.nan)
            # a curve that moves only in other variables projects onto a point: mark it
            extent = max(np.nanmax(u) - np.nanmin(u), np.nanmax(v) - np.nanmin(v))
            line = len(piece) > 1 and extent > 1e-9 and trace.piece_dimension(k) == 1
            style = "-" if line else "o"  # a surface's points are a cover, not a path
            ax.plot(u, v, style, color="#e6550d", linewidth=0.8, markersize=3,
                    label="traced" if k == 0 else None)
        if agreement is not None and (~agreement.point_on).any():
            pts = trace.points[~agreement.point_on]
            ax.plot(column(num, pts, xy[0], angles or {}), column(num, pts, xy[1], angles or {}),
                    "x", color="#d62728", markersize=4, label="traced points off the boxes")
        ax.legend(loc="best", fontsize="small")
    ax.autoscale_view()
    ax.set_xlabel(xy[0] + (" (rad)" if xy[0] in (angles or {}) else ""))
    ax.set_ylabel(xy[1] + (" (rad)" if xy[1] in (angles or {}) else ""))
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, linewidth=0.3, alpha=0.5)
    ax.set_title(title)
    fig.tight_layout()
    from .trace import figure_bytes
    return figure_bytes(fig, fmt)


def summary(sol: SolutionFile, named: bool = True) -> str:
    """One line: the boxes, SIGMA, the statistics (named: after the system's name)."""
    n = len(sol.boxes)
    if sol.inconsistent:
        return ((f"{sol.name}: " if named else "") + "no solution: CUIK found the system "
                "inconsistent before any box (INCONSISTENT INPUT CUIK SYSTEM)")
    text = ((f"{sol.name}: " if named else "")
            + f"{n} solution box{'es' if n != 1 else ''} in {len(sol.names)} variables")
    if sol.sigma is not None:
        text += f" (SIGMA {sol.sigma:g})"
    st = sol.statistics
    if st is None:
        return text + "; partial: the file ends early (an interrupted run), no statistics"
    parts = [f"{getattr(st, key)} {label}" for key, label in
             (("processed_boxes", "processed"), ("empty_boxes", "empty"),
              ("bisected_boxes", "bisected"), ("errors", "errors"))
             if getattr(st, key) is not None]
    if st.user_time is not None:
        parts.append(f"{st.user_time:g} s CUIK user time")
    return text + ("; " + ", ".join(parts) if parts else "")


# --------------------------------------------------------------- agreement
@dataclass
class Agreement:
    variables: tuple[str, ...]  # the compared variables (names in the .sol)
    sigma: float  # the box size
    tol: float  # a curve crosses a box enlarged by this
    point_distance: np.ndarray  # per traced point: max-norm distance to the nearest box
    point_curve: np.ndarray  # per traced point: its curve (piece), 0-based
    box_distance: np.ndarray  # per box: max-norm distance to the nearest traced segment
    box_curve: np.ndarray  # per box: the nearest curve, 0-based (-1: no trace)
    far: float  # distances beyond this are not computed exactly (reported as > far)

    @property
    def point_on(self) -> np.ndarray:
        return self.point_distance <= self.sigma

    @property
    def box_on(self) -> np.ndarray:
        return self.box_distance <= self.tol

    @property
    def points_share(self) -> float:
        return float(np.mean(self.point_on)) if len(self.point_on) else 1.0

    @property
    def points_inside_share(self) -> float:
        return float(np.mean(self.point_distance <= self.tol)) if len(self.point_on) else 1.0

    @property
    def boxes_share(self) -> float:
        return float(np.mean(self.box_on)) if len(self.box_on) else 1.0


def _box_distance(p: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Max-norm distance of points p to boxes [lo, hi], row by row."""
    return np.maximum(np.maximum(lo - p, p - hi), 0.0).max(axis=-1)


def _segment_crosses(a, b, lo, hi) -> np.ndarray:
    """Whether the segments a-b meet the boxes [lo, hi], row by row (slabs)."""
    d = b - a
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        t1 = (lo - a) / d
        t2 = (hi - a) / d
    flat = np.abs(d) < 1e-300
    inside_flat = (a >= lo) & (a <= hi)
    t_in = np.where(flat, np.where(inside_flat, -np.inf, np.inf), np.minimum(t1, t2))
    t_out = np.where(flat, np.where(inside_flat, np.inf, -np.inf), np.maximum(t1, t2))
    start = np.maximum(t_in.max(axis=1), 0.0)
    stop = np.minimum(t_out.min(axis=1), 1.0)
    return start <= stop


def _segment_distance(a, b, lo, hi, iterations: int = 50) -> np.ndarray:
    """Max-norm distance from the segments a-b to the boxes, row by row: the distance
    along the segment is convex in its parameter, so a ternary search finds the least."""
    def f(t):
        return _box_distance(a + t[:, None] * (b - a), lo, hi)
    left, right = np.zeros(len(a)), np.ones(len(a))
    for _ in range(iterations):
        m1, m2 = left + (right - left) / 3, right - (right - left) / 3
        smaller = f(m1) < f(m2)
        right = np.where(smaller, m2, right)
        left = np.where(smaller, left, m1)
    return np.minimum(np.minimum(f(np.zeros(len(a))), f(np.ones(len(a)))), f((left + right) / 2))


def _pairs(neighbours, index: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """query_ball_point's lists -> (index of the query, index of the neighbour) arrays."""
    rows = np.repeat(index, [len(c) for c in neighbours])
    cols = np.fromiter((j for c in neighbours for j in c), dtype=int, count=len(rows))
    return rows, cols


def compared_variables(sol: SolutionFile, num, names: dict) -> list[tuple[int, int]]:
    """(index in the trace, index in the boxes) of the configuration variables both have;
    names maps the system's names to the names the cuik target writes."""
    mult = set(num.multipliers)
    pairs = [(i, sol.names.index(names.get(n, n))) for i, n in enumerate(num.names)
             if i not in mult and names.get(n, n) in sol.names]
    if not pairs:
        raise MbslError("the boxes and the traced system share no configuration variable: was "
                        "the .sol file made from this system? (its variables: "
                        + ", ".join(sol.names) + ")", file=sol.file)
    return pairs


def compare(sol: SolutionFile, trace, num, names: dict, sigma: Optional[float] = None,
            tol: Optional[float] = None) -> Agreement:
    """The agreement of the boxes and the traced curves (see the module docstring)."""
    from scipy.spatial import cKDTree

    pairs = compared_variables(sol, num, names)
    ti = [i for i, _ in pairs]
    bi = [j for _, j in pairs]
    lo, hi = sol.arrays()
    lo, hi = lo[:, bi], hi[:, bi]
    if sigma is None:
        sigma = sol.sigma if sol.sigma is not None else float(np.max(hi - lo, initial=0.0))
    if tol is None:
        eps = sol.parameters.get("EPSILON")
        tol = float(eps) if eps is not None else 1e-6
    far = 4 * sigma
    pieces = [p[:, ti] for p in trace.pieces]
    points = np.vstack(pieces) if pieces else np.zeros((0, len(ti)))
    point_curve = np.concatenate([np.full(len(p), k) for k, p in enumerate(pieces)]) \
        if pieces else np.zeros(0, dtype=int)

    # traced points -> boxes: candidates by the box centres, then exact distances; first
    # within one box size, then, for the points off the boxes, farther
    point_distance = np.full(len(points), np.inf)
    if len(lo) and len(points):
        centre, half = (lo + hi) / 2, (hi - lo) / 2
        tree = cKDTree(centre)
        todo = np.arange(len(points))
        for extra in (sigma, far):
            rows, cols = _pairs(tree.query_ball_point(points[todo], float(half.max()) + extra,
                                                      p=np.inf), todo)
            if len(rows):
                np.minimum.at(point_distance, rows, _box_distance(points[rows], lo[cols],
                                                                   hi[cols]))
            todo = todo[point_distance[todo] > sigma]
            if not len(todo):
                break

    # boxes -> traced segments (an isolated point is a segment of length 0): first the
    # boxes a segment crosses, then the distances of the others
    box_distance = np.full(len(lo), np.inf)
    box_curve = np.full(len(lo), -1)
    if len(lo) and pieces:
        # a surface's points are a cover, not a path: each is a segment of length 0
        line = [len(p) > 1 and trace.piece_dimension(k) == 1 for k, p in enumerate(pieces)]
        a = np.vstack([p[:-1] if line[k] else p for k, p in enumerate(pieces)])
        b = np.vstack([p[1:] if line[k] else p for k, p in enumerate(pieces)])
        owner = np.concatenate([np.full(len(p) - 1 if line[k] else len(p), k)
                                for k, p in enumerate(pieces)])
        tree = cKDTree((a + b) / 2)
        centre, half = (lo + hi) / 2, (hi - lo) / 2
        reach = float(half.max()) + float(np.abs(b - a).max(initial=0.0)) / 2
        rows, cols = _pairs(tree.query_ball_point(centre, reach + tol, p=np.inf),
                            np.arange(len(lo)))
        crosses = _segment_crosses(a[cols], b[cols], lo[rows] - tol, hi[rows] + tol)
        box_distance[rows[crosses]] = 0.0
        box_curve[rows[crosses]] = owner[cols[crosses]]
        todo = np.flatnonzero(box_curve < 0)
        if len(todo):
            rows, cols = _pairs(tree.query_ball_point(centre[todo], reach + far, p=np.inf), todo)
            if len(rows):
                d = _segment_distance(a[cols], b[cols], lo[rows], hi[rows])
                order = np.lexsort((d, rows))  # per box, the nearest segment first
                rows, cols, d = rows[order], cols[order], d[order]
                first = np.r_[True, rows[1:] != rows[:-1]]
                box_distance[rows[first]] = d[first]
                box_curve[rows[first]] = owner[cols[first]]
        lonely = box_curve < 0  # nothing within reach: name the nearest curve anyway
        if lonely.any():
            _, k = cKDTree(points).query(centre[lonely], p=np.inf)
            box_curve[lonely] = point_curve[k]
    names_cmp = tuple(sol.names[j] for j in bi)
    return Agreement(names_cmp, float(sigma), float(tol), point_distance, point_curve,
                     box_distance, box_curve, far)


#: at most this many of the boxes off the traced curves get a Newton run (the farthest)
SOLVE_LIMIT = 400


def solutions_in_boxes(sol: SolutionFile, num, names: dict, rows: np.ndarray,
                       sigma: float) -> Optional[list]:
    """For each of the boxes ``rows``, a solution of the system within ``sigma`` of it
    (max-norm), or None: Newton (numeric.project_many) from the box's centre in all of the
    system's variables, landing on the system and in its ranges. Where the trace and the
    boxes disagree this says which side has the solution. None for all where the boxes do
    not give every variable of the system (another system's boxes)."""
    from .numeric import project_many
    try:
        cols = [sol.names.index(names.get(n, n)) for n in num.names]
    except ValueError:
        return None
    lo, hi = sol.arrays()
    lo, hi = lo[rows][:, cols], hi[rows][:, cols]
    landed = project_many(num, (lo + hi) / 2) if len(rows) else []
    return [y if y is not None and _box_distance(y, lo[k], hi[k]) <= sigma else None
            for k, y in enumerate(landed)]


def _fmt_distance(d: float, far: float) -> str:
    return f"more than {far:.3g}" if not np.isfinite(d) or d > far else f"{d:.3g}"


def _where(sol: SolutionFile, k: int, xy: Sequence[str], box_angles: dict) -> str:
    """The box's intervals in the picture's axes (angles in radians)."""
    parts = []
    for n in xy:
        if n in sol.names or (n in box_angles and set(box_angles[n]) <= set(sol.names)):
            lo, hi = box_columns(sol, n, box_angles)
            parts.append(f"{n} [{lo[k]:.4g}, {hi[k]:.4g}]")
    return ", ".join(parts) or "(the picture's variables are not in the boxes)"


def report(agreement: Agreement, sol: SolutionFile, trace, num, xy: Sequence[str],
           angles: Optional[dict] = None, rename: Optional[dict] = None, limit: int = 8) -> str:
    """The agreement as text: the two shares, then where they disagree (xy, angles: the
    trace's names; rename: to the boxes' names)."""
    from .trace import column
    ag = agreement
    rename = rename or {}
    box_angles = {a: (rename.get(c, c), rename.get(s, s)) for a, (c, s) in (angles or {}).items()}
    box_xy = [n if n in box_angles else rename.get(n, n) for n in xy]
    n_pts, n_box = len(ag.point_distance), len(ag.box_distance)
    on_pts, on_box = int(ag.point_on.sum()), int(ag.box_on.sum())
    lines = [
        f"compared with {sol.file} ({n_box} boxes) in {len(ag.variables)} configuration "
        "variables "
        f"({', '.join(ag.variables)}); box size {ag.sigma:g} (SIGMA), tolerance {ag.tol:g}",
        f"traced points on the CUIK boxes: {100 * ag.points_share:.2f} % ({on_pts} of {n_pts} "
        f"within {ag.sigma:g} of a box; {100 * ag.points_inside_share:.2f} % inside one)",
        f"CUIK boxes on the traced curves: {100 * ag.boxes_share:.2f} % ({on_box} of {n_box} "
        "crossed by a traced curve)",
    ]
    labels = trace.labels
    off = ~ag.point_on
    if off.any():
        lines.append("traced points off the boxes:")
        curves = np.unique(ag.point_curve[off])
        worst = sorted(curves, key=lambda c: -np.max(ag.point_distance[off &
                                                                       (ag.point_curve == c)]))
        for c in worst[:limit]:
            sel = np.flatnonzero(off & (ag.point_curve == c))
            k = sel[np.argmax(ag.point_distance[sel])]
            p = trace.points[k:k + 1]
            at = ", ".join(f"{n} = {column(num, p, n, angles or {})[0]:.4g}" for n in xy)
            lines.append(f"  curve {c + 1} (component {labels[c] + 1}): {len(sel)} point"
                         f"{'s' if len(sel) != 1 else ''}, the farthest "
                         f"{_fmt_distance(ag.point_distance[k], ag.far)} from a box, at {at}")
        if len(worst) > limit:
            lines.append(f"  ... and {len(worst) - limit} more curves")
    bad = np.flatnonzero(~ag.box_on)
    if len(bad):
        bad = bad[np.argsort(-np.nan_to_num(ag.box_distance[bad], posinf=1e300),
                             kind="stable")]
        tried = bad[:SOLVE_LIMIT]
        held = solutions_in_boxes(sol, num, rename, tried, ag.sigma)
        new = None
        if held is not None:  # a solution farther than SIGMA from every traced point
            cmp = [i for i, _ in compared_variables(sol, num, rename)]
            points = trace.points[:, cmp]
            new = [y is not None and (not len(points) or float(np.min(np.max(
                np.abs(points - y[cmp]), axis=1))) > ag.sigma) for y in held]
        lines.append("CUIK boxes no traced curve crosses:" if held is None else
                     f"CUIK boxes no traced curve crosses: {len(bad)}; Newton from the "
                     f"centre of {'each' if len(tried) == len(bad) else f'the {len(tried)} farthest'}"
                     f" finds a solution of the system within {ag.sigma:g} of "
                     f"{sum(y is not None for y in held)}, {sum(new)} of them more than "
                     f"{ag.sigma:g} from every traced point"
                     + (" (parts of the set the trace did not reach: more --points, or "
                        "a smaller --step, may find them)" if any(new) else ""))
        for i, k in enumerate(bad[:limit]):
            box = sol.boxes[k]
            c = ag.box_curve[k]
            near = f", nearest curve {c + 1} (component {labels[c] + 1})" if c >= 0 else ""
            mark = "" if held is None else (
                "; no solution found near it" if held[i] is None else
                "; a solution in reach, not traced" if new[i] else "; a solution in reach")
            lines.append(f"  box {box.number} (line {box.line}) at "
                         f"{_where(sol, k, box_xy, box_angles)}: "
                         f"{_fmt_distance(ag.box_distance[k], ag.far)} from the traced curves"
                         + near + mark)
        if len(bad) > limit:
            lines.append(f"  ... and {len(bad) - limit} more boxes")
    return "\n".join(lines) + "\n"
