"""Pictures of a mechanism at one configuration (``mbslc draw``, ``trace --draw``);
planar on 2-D axes, spatial on 3-D axes (:func:`draw_scene3d`).

The geometry comes from ``System.mechanism.drawing``: world coordinates of
every body's anchors (joint ends and named points), of every joint's two ends
and of every named point, as expressions in the system's variables. They are
lambdified once (constants and ``--simplify`` eliminations substituted), so a
:class:`Scene` at a configuration is one function call; prismatic joints add
their direction, the joint's ``along`` vector turned by the first body's angle.

A configuration is either found numerically (:func:`assembled`: random starts
projected onto Φ = 0 by the same bounded Newton ``trace`` uses, a fixed seed,
the first configuration strictly inside the ranges preferred) or read from a
row of the CSV ``trace --csv`` wrote (:func:`read_csv_row`), checked against
Φ with a relative tolerance (:func:`check_configuration`).

Drawing uses matplotlib's object API (no pyplot): bodies are the convex hull
of small discs around their anchors (a bar for two anchors, a rounded polygon
for more; translucent, so a body folded over another one shows), the ground a
hatched symbol at each fixed pivot (below it, above when its links hang
down), revolute joints small circles, prismatic joints a slider box on a
guide with their stroke, legs an actuator (cylinder and piston) labelled with
their length, rods thin bars, named points dots with their names. Shapes a
front end kept (``Mechanism.shapes``: a CuikSuite link's cylinders, spheres,
boxes, lines; the drawing gives them in world coordinates) go under the bodies,
in their body's colour, at their size.
"""

from __future__ import annotations

import csv
import os
from dataclasses import dataclass
from typing import Mapping, Optional

import numpy as np
import sympy

from .errors import MbslError, Note, Span
from .ir import System

#: a configuration satisfies Φ when |Φ_i| <= TOLERANCE * max(1, Σ |terms of Φ_i|)
TOLERANCE = 1e-6

NO_MECHANISM = "draw needs a mechanism: bodies and joints"


# ------------------------------------------------------------- geometry
@dataclass
class JointPic:
    name: str
    kind: str
    a: np.ndarray  # the first end, world coordinates
    b: np.ndarray  # the second end
    direction: Optional[np.ndarray] = None  # prismatic, spatial revolute: unit direction
    first_body: str = ""
    second_body: str = ""


@dataclass
class ShapePic:
    """A shape a front end kept (a CuikSuite link's cylinder, sphere, box or line), in world
    coordinates: a cylinder's or a line's two points, a sphere's centre, a box's eight
    corners (corner k has the k-th bit of its coordinate i set where it is at the second
    corner's coordinate i)."""

    kind: str
    body: str
    radius: Optional[float]
    points: np.ndarray  # (n, dim)
    label: str = ""


@dataclass
class Scene:
    """The drawn geometry at one configuration, in world coordinates."""

    bodies: dict  # body -> list of (label, point)
    joints: list  # JointPic
    points: list  # (name, body, point)
    shapes: list = None  # ShapePic

    def all_points(self) -> np.ndarray:
        pts = [p for anchors in self.bodies.values() for _, p in anchors]
        pts += [j.a for j in self.joints] + [j.b for j in self.joints]
        pts += [p for _, _, p in self.points]
        for s in self.shapes or ():
            r = s.radius or 0.0
            for p in s.points:  # a sphere's or a cylinder's extent, roughly
                pts += [p - r, p + r]
        return np.array(pts, dtype=float).reshape(-1, self.dim)

    @property
    def dim(self) -> int:
        for anchors in self.bodies.values():
            for _, p in anchors:
                return len(p)
        return 2


def _values(system: System) -> dict:
    """The constants as 30-digit floats, to substitute into expressions."""
    from .numeric import _float
    values = {s: sympy.Float(_float(v, f"the constant {s}"), 30)
              for s, v in system.constant_values().items()}
    return values


class Geometry:
    """The mechanism's drawing as numpy functions of the configuration variables."""

    def __init__(self, system: System):
        mech = system.mechanism
        if mech is None or not getattr(mech, "drawing", None):
            raise MbslError(NO_MECHANISM + f" ('{os.path.basename(system.file)}' describes "
                            "equations only)", file=system.file)
        self.system = system
        model = mech.model
        drawing = mech.drawing
        values = _values(system)
        eliminated = {sympy.Symbol(n): e for n, e in system.eliminated}
        from .numeric import phi_indices
        _, q = phi_indices(system)
        exprs: list = []

        def slot(e) -> int:
            e = sympy.sympify(e)
            for _ in range(len(eliminated) + 1):  # eliminations may refer to each other
                if not (e.free_symbols & set(eliminated)):
                    break
                e = e.xreplace(eliminated)
            exprs.append(e.xreplace(values))
            return len(exprs) - 1

        def pair(p):
            return tuple(slot(c) for c in p)

        self._bodies = {b: [(label, pair(p)) for label, p in anchors]
                        for b, anchors in drawing["bodies"].items()}
        self._joints = []
        for name, kind, a, b in drawing["joints"]:
            j = model.joint(name)
            direction = None
            if name in drawing["directions"]:  # prismatic, and spatial revolute, joints
                direction = pair(drawing["directions"][name])
            self._joints.append((name, kind, pair(a), pair(b), direction,
                                 j.first.body, j.second.body))
        self._points = [(name, body, pair(p)) for name, body, p in drawing["points"]]
        self._shapes = [(kind, body, radius, [pair(p) for p in pts], label)
                        for kind, body, radius, pts, label in drawing.get("shapes", ())]
        free = set().union(*(e.free_symbols for e in exprs)) if exprs else set()
        # the configuration variables the picture depends on, in the system's order
        self.names = tuple(n for n in q if sympy.Symbol(n) in free)
        syms = [sympy.Symbol(n) for n in self.names]
        missing = sorted(s.name for s in free - set(syms))
        if missing:  # pragma: no cover - the lowerer draws with the system's variables
            raise MbslError("cannot draw the mechanism: its drawing uses unknown symbols "
                            + ", ".join(missing))
        self._f = sympy.lambdify(syms, exprs, modules="numpy", cse=True)

    def scene(self, config: Mapping[str, float]) -> Scene:
        """The geometry at a configuration (values of self.names, more are ignored)."""
        x = [float(config[n]) for n in self.names]
        v = np.asarray(self._f(*x), dtype=float).reshape(-1)

        def pt(p):
            return np.array([v[k] for k in p])

        bodies = {b: [(label, pt(p)) for label, p in anchors]
                  for b, anchors in self._bodies.items()}
        joints = []
        for name, kind, a, b, d, fb, sb in self._joints:
            direction = None
            if d is not None:
                direction = pt(d)
                direction = direction / np.linalg.norm(direction)
            joints.append(JointPic(name, kind, pt(a), pt(b), direction, fb, sb))
        points = [(name, body, pt(p)) for name, body, p in self._points]
        shapes = [ShapePic(kind, body, radius, np.array([pt(p) for p in pts], dtype=float),
                           label) for kind, body, radius, pts, label in self._shapes]
        return Scene(bodies, joints, points, shapes)


# ------------------------------------------------------ configurations
class PhiCheck:
    """Φ at a configuration, with the size of each equation's terms for a relative test."""

    def __init__(self, system: System):
        from .numeric import NumericSystem, phi_indices
        self.system = system
        self.phi, self.q = phi_indices(system)
        self.num = NumericSystem.from_system(system, equations=self.phi, variables=self.q)
        values = _values(system)
        syms = [sympy.Symbol(n) for n in self.q]
        sizes = [sum((sympy.Abs(t) for t in sympy.Add.make_args(
            sympy.expand(system.equations[i].expr.xreplace(values)))), sympy.Integer(0))
            for i in self.phi]
        self._sizes = sympy.lambdify(syms, sizes, modules="numpy")

    def relative(self, x: np.ndarray) -> np.ndarray:
        """|Φ_i(x)| / max(1, Σ |terms of Φ_i at x|), per equation."""
        if not self.phi:
            return np.zeros(0)
        f = np.abs(self.num.F(x))
        size = np.asarray(self._sizes(*x), dtype=float).reshape(-1)
        return f / np.maximum(1.0, size)


def assembled(system: System, tries: int = 400, seed: int = 0) -> Optional[dict]:
    """A configuration of Φ = 0 in the ranges, found numerically, or None.

    Random starts in the ranges (fixed seed) projected by trace's bounded Newton; the
    first configuration strictly inside the ranges (no joint at its limit) is taken, else
    the first one found on a bound."""
    from .numeric import project
    check = PhiCheck(system)
    num = check.num
    if num.n == 0:
        return {}
    rng = np.random.default_rng(seed)
    span = num.hi - num.lo
    margin = 1e-6 * np.maximum(span, 1e-300)
    boundary = None
    for k in range(tries):
        x = project(num, num.lo + rng.random(num.n) * span, fallback=k < 50)
        if x is None:
            continue
        inside = bool(np.all((x - num.lo > margin) | (span == 0))
                      and np.all((num.hi - x > margin) | (span == 0)))
        if inside:
            return dict(zip(num.names, map(float, x)))
        if boundary is None:
            boundary = x
    return None if boundary is None else dict(zip(num.names, map(float, boundary)))


def read_csv_row(path: str, row: int, names, sources: Optional[dict] = None) -> dict:
    """Row `row` (0-based, after the header) of a CSV with a header of variable names:
    {"values": {name: value} for every column, "span": the row's line}. Errors are
    located in the CSV (line 1 for the header); `sources` receives the CSV text, for the
    excerpt."""
    try:
        with open(path, newline="", encoding="utf-8") as f:
            text = f.read()
    except (OSError, UnicodeDecodeError) as exc:
        why = exc.strerror if isinstance(exc, OSError) else "not UTF-8 text"
        raise MbslError(f"cannot read '{path}': {why}") from None
    if sources is not None:
        sources[path] = text
    lines = list(csv.reader(text.splitlines()))
    if not lines or not any(c.strip() for c in lines[0]):
        raise MbslError(f"'{path}' is empty: expected a header of variable names (the CSV "
                        "'mbslc trace --csv' writes)", file=path)
    header = [c.strip() for c in lines[0]]
    head_span = Span(path, 1, 1, 1, max(len(text.splitlines()[0]), 1) + 1)
    missing = [n for n in names if n not in header]
    if missing:
        raise MbslError(
            f"the CSV has no column for {', '.join(missing)}: draw needs every variable of the "
            "configuration (the CSV 'mbslc trace --csv' writes, with the same --wrt, "
            "--simplify and --section)", head_span)
    # a blank line is no row; a row of empty fields is one (an error when drawn), so that
    # --row K names the K-th row the file has
    data = [(k + 2, r) for k, r in enumerate(lines[1:]) if r and (len(r) > 1 or r[0].strip())]
    if not data:
        raise MbslError(f"'{path}' has a header but no rows", head_span)
    if not 0 <= row < len(data):
        raise MbslError(f"--row {row}: '{path}' has {len(data)} row"
                        f"{'s' if len(data) != 1 else ''} (0 to {len(data) - 1})", head_span)
    line, cells = data[row]
    src = text.splitlines()[line - 1]
    span = Span(path, line, 1, line, max(len(src), 1) + 1)
    if len(cells) != len(header):
        raise MbslError(f"row {row} has {len(cells)} values for {len(header)} columns", span)
    out = {}
    for name, cell in zip(header, cells):
        try:
            out[name] = float(cell)
        except ValueError:
            col = src.find(cell) + 1 if cell else 1
            raise MbslError(f"row {row}: '{cell.strip()}' (column {name}) is not a number",
                            Span(path, line, col, line, col + max(len(cell), 1))) from None
    return {"values": out, "span": span}


def check_configuration(system: System, config: Mapping[str, float],
                        span: Optional[Span] = None, what: str = "the configuration",
                        check: Optional[PhiCheck] = None) -> float:
    """The largest relative residual of Φ at config; an error (located at span, with a
    note at the worst equation) above TOLERANCE."""
    check = check or PhiCheck(system)
    x = np.array([float(config[n]) for n in check.q])
    if not np.all(np.isfinite(x)):
        raise MbslError(f"{what} has a value that is not finite", span)
    try:
        with np.errstate(over="raise", invalid="raise"):
            rel = check.relative(x)
    except (OverflowError, FloatingPointError):
        rel = np.array([np.inf])
    if not np.all(np.isfinite(rel)):
        raise MbslError(f"{what} has a value too large to evaluate Phi at (largest "
                        f"{np.max(np.abs(x)):.3g}); nothing drawn", span)
    if rel.size == 0:
        return 0.0
    worst = int(np.argmax(rel))
    r = float(rel[worst])
    if not r <= TOLERANCE:
        eq = system.equations[check.phi[worst]]
        absolute = float(abs(check.num.F(x)[worst]))
        raise MbslError(
            f"{what} does not satisfy Phi: residual {absolute:.3g} (relative {r:.3g} > "
            f"{TOLERANCE:g}) at equation {check.phi[worst] + 1}; nothing drawn", span,
            [Note(f"equation {check.phi[worst] + 1}: {eq.origin.where()}", eq.origin.span)])
    return r


def configuration(system: System, at: Optional[str] = None, row: int = 0,
                  sources: Optional[dict] = None) -> tuple[dict, str, float]:
    """The configuration to draw: row `row` of the CSV `at`, checked against Φ, or one
    found numerically. Returns (values by variable name, what it is, relative residual)."""
    check = PhiCheck(system)
    if at is not None:
        read = read_csv_row(at, row, check.q, sources)
        config = read["values"]
        residual = check_configuration(system, config, read["span"],
                                       f"row {row} of '{at}'", check)
        return config, f"row {row} of {os.path.basename(at)}", residual
    config = assembled(system)
    if config is None:
        raise MbslError("no assembled configuration found in the ranges: the mechanism may not "
                        "assemble (check the ranges and the constants), or draw one with "
                        "--at CSV", file=system.file)
    residual = check_configuration(system, config, None, "the configuration found", check)
    return config, "assembled configuration", residual


# --------------------------------------------------------------- drawing
def _hull(points: np.ndarray) -> np.ndarray:
    """Convex hull (monotone chain), counter-clockwise, no repeated vertex."""
    pts = np.unique(np.round(points, 12), axis=0)
    if len(pts) <= 2:
        return pts
    pts = pts[np.lexsort((pts[:, 1], pts[:, 0]))]

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    upper: list = []
    for p in pts[::-1]:
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def _rounded(points: np.ndarray, r: float, k: int = 32) -> np.ndarray:
    """The convex hull of discs of radius r around the points: a bar, a rounded polygon."""
    t = np.linspace(0, 2 * np.pi, k, endpoint=False)
    disc = r * np.column_stack([np.cos(t), np.sin(t)])
    return _hull((points[:, None, :] + disc[None, :, :]).reshape(-1, 2))


def _mix(colour, white: float):
    import matplotlib.colors as mc
    c = np.array(mc.to_rgb(colour))
    return tuple(c + (1 - c) * white)


def _dark(colour, k: float = 0.55):
    import matplotlib.colors as mc
    return tuple(np.array(mc.to_rgb(colour)) * k)


INK = "#222222"


def _hatch(ax, p0, p1, normal, size, z):
    """A ground line from p0 to p1 with short strokes on the side of normal."""
    from matplotlib.collections import LineCollection
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    length = np.linalg.norm(p1 - p0)
    along = (p1 - p0) / length
    n = max(int(round(length / (0.45 * size))), 2)
    starts = [p0 + (k + 0.5) / n * (p1 - p0) for k in range(n)]
    strokes = [(s, s + 0.55 * size * normal - 0.4 * size * along) for s in starts]
    ax.add_collection(LineCollection(strokes, colors=INK, linewidths=0.7, zorder=z))
    ax.plot([p0[0], p1[0]], [p0[1], p1[1]], "-", color=INK, linewidth=1.2, zorder=z,
            solid_capstyle="butt")


def _ground_symbol(ax, p, u, down=(0.0, -1.0), z=0.9):
    """A fixed pivot: a triangle from p towards `down` on a hatched base."""
    from matplotlib.patches import Polygon
    down = np.asarray(down, float)
    side = np.array([-down[1], down[0]])
    h, w = 1.5 * u, 1.0 * u
    base = p + h * down
    tri = np.array([p, base - w * side, base + w * side])
    ax.add_patch(Polygon(tri, closed=True, facecolor="#dddddd", edgecolor=INK,
                         linewidth=1.0, zorder=z, joinstyle="round"))
    _hatch(ax, base - 1.6 * w * side, base + 1.6 * w * side, down, u, z)


def _away(p, others) -> np.ndarray:
    """Down, or up when the elements attached at p go mostly down: the side of a fixed
    pivot its symbol goes to."""
    pull = np.zeros(2)
    for q in others:
        d = np.asarray(q, float) - p
        if np.linalg.norm(d) > 1e-12:
            pull += d / np.linalg.norm(d)
    n = np.linalg.norm(pull)
    return np.array([0.0, 1.0]) if n > 1e-12 and pull[1] / n < -0.5 else np.array([0.0, -1.0])


def scene_extent(scenes) -> tuple[np.ndarray, np.ndarray, float]:
    """Lower-left, upper-right corners over scenes, and the symbol unit u."""
    pts = np.vstack([s.all_points() for s in scenes])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    size = float(np.max(hi - lo))
    if not size > 0:
        size = 1.0
    return lo, hi, 0.035 * size


def draw_scene(ax, scene: Scene, u: float, labels: bool = True, joint_labels: bool = True,
               font: float = 9.0) -> None:
    """Draw a scene on matplotlib axes; u is the symbol size (data units). labels: the
    named points, legs, rods and prismatic strokes; joint_labels: the revolute joints."""
    import matplotlib
    import matplotlib.patheffects as pe
    from matplotlib.patches import Circle, Polygon

    halo = [pe.withStroke(linewidth=2.5, foreground="white")]
    palette = matplotlib.colormaps["tab10"].colors
    moving = [b for b in scene.bodies if b != "ground"]
    colour = {b: palette[k % len(palette)] for k, b in enumerate(moving)}
    _draw_shapes(ax, scene, colour)
    # bodies: the hull of discs around the anchors
    for k, b in enumerate(moving):
        anchors = np.array([p for _, p in scene.bodies[b]], dtype=float).reshape(-1, 2)
        if len(anchors) == 0:
            continue
        if any(j.kind == "prismatic" and j.second_body == b for j in scene.joints) \
                and len(_hull(anchors)) <= 1:
            continue  # a slider at one point: the slider box is the body
        shape = _rounded(anchors, 0.55 * u)
        # fills below every outline: a body folded over another one still shows
        ax.add_patch(Polygon(shape, closed=True, facecolor=colour[b], alpha=0.45,
                             edgecolor="none", zorder=1 + 0.01 * k))
        ax.add_patch(Polygon(shape, closed=True, facecolor="none", edgecolor=_dark(colour[b]),
                             linewidth=1.2, zorder=1.3 + 0.01 * k, joinstyle="round"))
    # the ground: a symbol at each fixed pivot, on the side its links leave free (a
    # prismatic guide is hatched instead)
    ground_pts: list = []  # (point, where the attached elements go)
    for j in scene.joints:
        if j.kind == "prismatic":
            continue
        for body, p, other_body, other in ((j.first_body, j.a, j.second_body, j.b),
                                           (j.second_body, j.b, j.first_body, j.a)):
            if body != "ground":
                continue
            if j.kind == "revolute":
                reach = [q for _, q in scene.bodies.get(other_body, [])]
            else:
                reach = [other]
            for g in ground_pts:
                if np.linalg.norm(p - g[0]) <= 1e-9:
                    g[1].extend(reach)
                    break
            else:
                ground_pts.append((p, list(reach)))
    ground_side = []
    for p, reach in ground_pts:
        ground_side.append((p, _away(p, reach)))
        _ground_symbol(ax, p, u, ground_side[-1][1])
    # joints
    centre = scene.all_points().mean(axis=0)
    for j in scene.joints:
        if j.kind == "prismatic":
            # the joint's axis through its first end, a guide under the slider (hatched
            # when it is the ground's), the slider box at the second end
            d = j.direction
            nrm = np.array([-d[1], d[0]])
            s = float((j.b - j.a) @ d)
            lo, hi = min(0.0, s) - 1.0 * u, max(0.0, s) + 1.0 * u
            r0, r1 = j.a + lo * d, j.a + hi * d
            ax.plot([r0[0], r1[0]], [r0[1], r1[1]], linestyle=(0, (6, 2, 1, 2)),
                    color="#888888", linewidth=0.8, zorder=0.8)
            g0, g1 = j.b - 3.2 * u * d - 0.7 * u * nrm, j.b + 3.2 * u * d - 0.7 * u * nrm
            if j.first_body == "ground":
                _hatch(ax, g0, g1, -nrm, u, 0.85)
            else:
                ax.plot([g0[0], g1[0]], [g0[1], g1[1]], "-", color=INK, linewidth=1.2,
                        zorder=0.85)
            box = np.array([j.b + sx * 1.6 * u * d + sy * 0.7 * u * nrm
                            for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))])
            fill = _mix(colour[j.second_body], 0.55) if j.second_body in colour else "#eeeeee"
            edge = _dark(colour[j.second_body]) if j.second_body in colour else INK
            ax.add_patch(Polygon(box, closed=True, facecolor=fill, edgecolor=edge,
                                 linewidth=1.2, zorder=2.5))
            if labels:
                up = nrm if nrm[1] > 0 or (nrm[1] == 0 and nrm[0] > 0) else -nrm
                ax.annotate(f"{j.name} = {s:.3g}", j.b + 0.7 * u * up, xytext=tuple(4 * up),
                            textcoords="offset points", ha="center",
                            va="bottom" if up[1] > 0.3 else "center", fontsize=font * 0.9,
                            color="#444444", zorder=6, path_effects=halo)
        elif j.kind == "leg":
            mid = 0.5 * (j.a + j.b)
            ax.plot([j.a[0], mid[0]], [j.a[1], mid[1]], "-", color="#777777", linewidth=5.5,
                    solid_capstyle="butt", zorder=2.2)
            ax.plot([j.a[0], j.b[0]], [j.a[1], j.b[1]], "-", color=INK, linewidth=1.6,
                    zorder=2.3)
            if labels:
                length = float(np.linalg.norm(j.b - j.a))
                _label_segment(ax, j.a, j.b, f"{j.name} = {length:.3g}", font, halo, "#444444",
                               centre)
        elif j.kind == "rod":
            ax.plot([j.a[0], j.b[0]], [j.a[1], j.b[1]], "-", color=INK, linewidth=2.0,
                    solid_capstyle="round", zorder=2.2)
            if labels:
                _label_segment(ax, j.a, j.b, j.name, font, halo, "#444444", centre)
    for j in scene.joints:
        if j.kind in ("leg", "rod"):  # pivots at both ends
            for p in (j.a, j.b):
                ax.add_patch(Circle(p, 0.3 * u, facecolor="white", edgecolor=INK,
                                    linewidth=1.0, zorder=3))
        elif j.kind == "revolute":
            for p in ([j.a] if np.allclose(j.a, j.b, atol=1e-9) else [j.a, j.b]):
                ax.add_patch(Circle(p, 0.38 * u, facecolor="white", edgecolor=INK,
                                    linewidth=1.2, zorder=4))
    # named points (coincident ones share a label)
    groups: list = []
    for name, body, p in scene.points:
        for g in groups:
            if np.linalg.norm(g[2] - p) <= 1e-9 * max(1.0, np.linalg.norm(p)):
                g[0].append(name)
                break
        else:
            groups.append(([name], body, p))
    for names, body, p in groups:
        ax.add_patch(Circle(p, 0.2 * u, facecolor=INK, edgecolor=INK, zorder=5))
        if not labels:
            continue
        anchors = np.array([q for _, q in scene.bodies.get(body, [])]).reshape(-1, 2)
        away = p - anchors.mean(axis=0) if len(anchors) else np.zeros(2)
        if np.linalg.norm(away) < 1e-9 * max(1.0, np.linalg.norm(p)):
            away = np.array([1.0, 1.0])
        away = away / np.linalg.norm(away)
        ax.annotate(", ".join(names), p, xytext=tuple(10 * away), textcoords="offset points",
                    ha="left" if away[0] > 0.3 else "right" if away[0] < -0.3 else "center",
                    va="bottom" if away[1] > 0.3 else "top" if away[1] < -0.3 else "center",
                    fontsize=font, fontweight="bold", color=INK, zorder=6, path_effects=halo)
    # revolute joint names, small, where no named point is: away from the middle of the
    # picture, opposite a fixed pivot's symbol
    if labels and joint_labels:
        for j in scene.joints:
            if j.kind != "revolute":
                continue
            p = j.a
            if any(np.linalg.norm(p - g[2]) < 1e-9 * max(1.0, np.linalg.norm(p))
                   for g in groups):
                continue
            away = p - centre
            away = away / np.linalg.norm(away) if np.linalg.norm(away) > 1e-12 else \
                np.array([1.0, 1.0]) / np.sqrt(2)
            side = next((d for q, d in ground_side if np.linalg.norm(q - p) <= 1e-9), None)
            if side is not None:  # a fixed pivot: the label opposite its symbol
                away = np.array([np.sign(away[0]) or 1.0, -side[1]]) / np.sqrt(2)
            slider = next((k for k in scene.joints if k.kind == "prismatic"
                           and np.linalg.norm(k.b - p) < 1e-9 * max(1.0, np.linalg.norm(p))),
                          None)
            if slider is not None:  # in a slider box: below it (its stroke is above)
                nrm = np.array([-slider.direction[1], slider.direction[0]])
                away = -nrm if nrm[1] > 0 or (nrm[1] == 0 and nrm[0] > 0) else nrm
                p = p + 0.7 * u * away
            ax.annotate(j.name, p, xytext=tuple(9 * away), textcoords="offset points",
                        ha="left" if away[0] > 0.3 else "right" if away[0] < -0.3 else "center",
                        va="bottom" if away[1] > 0.3 else "top" if away[1] < -0.3 else "center",
                        fontsize=font * 0.85, fontstyle="italic", color="#555555",
                        zorder=6, path_effects=halo)


#: the edges of a box, as pairs of its corners (numbered as ShapePic says)
BOX_EDGES = [(a, a | 1 << i) for a in range(8) for i in range(3) if not a >> i & 1]


def _draw_shapes(ax, scene: Scene, colour: dict) -> None:
    """A front end's shapes on 2-D axes, under the bodies: a cylinder a bar of its radius
    between its two points (a rounded one: the hull of its end discs), a sphere a disc,
    a box the outline of its projection, a line a thin line; in its body's colour (the
    ground's grey)."""
    from matplotlib.patches import Circle, Polygon
    for s in scene.shapes or ():
        c = colour.get(s.body, "#999999")
        fill, edge = _mix(c, 0.35), _dark(c)
        pts = s.points[:, :2]
        if s.kind == "cylinder":
            ax.add_patch(Polygon(_rounded(pts, s.radius), closed=True, facecolor=fill,
                                 alpha=0.5, edgecolor=edge, linewidth=0.8, zorder=0.7))
        elif s.kind == "sphere":
            ax.add_patch(Circle(pts[0], s.radius, facecolor=fill, alpha=0.5, edgecolor=edge,
                                linewidth=0.8, zorder=0.7))
        elif s.kind == "box":
            hull = _hull(pts)
            if len(hull) >= 3:
                ax.add_patch(Polygon(hull, closed=True, facecolor=fill, alpha=0.35,
                                     edgecolor=edge, linewidth=0.8, zorder=0.6))
            else:
                ax.plot(*hull.T, "-", color=edge, linewidth=0.8, zorder=0.6)
        else:
            ax.plot(*pts.T, "-", color=edge, linewidth=0.8, zorder=0.7)


def _draw_shapes3d(ax, scene: Scene, colour: dict) -> None:
    """A front end's shapes on 3-D axes: cylinders and spheres as surfaces of their radius,
    boxes by their twelve edges, lines as lines."""
    for s in scene.shapes or ():
        c = colour.get(s.body, "#999999")
        if s.kind == "cylinder":
            a, b = s.points
            d = b - a
            if not np.linalg.norm(d) > 0:
                continue
            d = d / np.linalg.norm(d)
            e1 = np.cross(d, [1.0, 0.0, 0.0] if abs(d[0]) < 0.9 else [0.0, 1.0, 0.0])
            e1 /= np.linalg.norm(e1)
            e2 = np.cross(d, e1)
            t = np.linspace(0, 2 * np.pi, 17)
            ring = s.radius * (np.outer(np.cos(t), e1) + np.outer(np.sin(t), e2))
            surf = np.stack([a + ring, b + ring])  # (2, 17, 3)
            ax.plot_surface(*np.moveaxis(surf, 2, 0), color=_mix(c, 0.3), alpha=0.45,
                            linewidth=0, shade=True)
        elif s.kind == "sphere":
            u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 17), np.linspace(0, np.pi, 9))
            x = s.points[0][:, None, None] + s.radius * np.array(
                [np.cos(u) * np.sin(v), np.sin(u) * np.sin(v), np.cos(v)])
            ax.plot_surface(*x, color=_mix(c, 0.3), alpha=0.45, linewidth=0, shade=True)
        elif s.kind == "box":
            for i, k in BOX_EDGES:
                ax.plot(*s.points[[i, k]].T, color=_dark(c), linewidth=0.8)
        else:
            ax.plot(*s.points.T, color=_dark(c), linewidth=0.8)


def _label_segment(ax, a, b, text, font, halo, colour, centre):
    """A label beside the middle of the segment a-b, on the side of centre (inside the
    picture, where there is room)."""
    mid = 0.5 * (a + b)
    d = b - a
    n = np.array([-d[1], d[0]])
    n = n / np.linalg.norm(n) if np.linalg.norm(n) > 0 else np.array([0.0, 1.0])
    side = (centre - mid) @ n
    if side < 0 or (abs(side) < 1e-12 and n[1] < 0):
        n = -n
    ax.annotate(text, mid, xytext=tuple(9 * n), textcoords="offset points",
                ha="left" if n[0] > 0.3 else "right" if n[0] < -0.3 else "center",
                va="bottom" if n[1] > 0.3 else "center", fontsize=font * 0.9,
                color=colour, zorder=6, path_effects=halo)


def _frame(ax, lo, hi, u):
    pad = 4.0 * u
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal", adjustable="box")
    ax.grid(True, linewidth=0.3, alpha=0.4)
    ax.set_axisbelow(True)
    ax.tick_params(labelsize=8)


def _new_figure(**kw):
    import matplotlib
    from matplotlib.figure import Figure  # no pyplot: no GUI backend, faster import
    matplotlib.rcParams["svg.hashsalt"] = "mbsl"  # reproducible SVG ids
    return Figure(dpi=100, layout="constrained", **kw)


def draw_scene3d(ax, scene: Scene, labels: bool = True, font: float = 8.0):
    """A spatial mechanism on 3-D axes: each body a bar through its anchors (a translucent
    polygon with three or more), the ground's anchors dark squares, joints by kind
    (revolute and spherical circles, universal squares, prismatic a guide along its
    direction, legs dashed actuators, rods thin bars), named points labelled."""
    import matplotlib
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection
    palette = matplotlib.colormaps["tab10"].colors
    _draw_shapes3d(ax, scene, {b: palette[k % len(palette)]
                               for k, b in enumerate(scene.bodies) if b != "ground"})
    for k, (body, anchors) in enumerate(scene.bodies.items()):
        pts = np.array([p for _, p in anchors], dtype=float).reshape(-1, 3)
        if body == "ground":
            if len(pts):
                ax.scatter(*pts.T, marker="s", s=28, color=INK, depthshade=False)
            continue
        colour = palette[k % len(palette)]
        if len(pts) >= 3:
            centre = pts.mean(axis=0)
            _, _, vt = np.linalg.svd(pts - centre)
            e1, e2 = vt[0], vt[1]
            order = np.argsort(np.arctan2((pts - centre) @ e2, (pts - centre) @ e1))
            poly = pts[order]
            ax.add_collection3d(Poly3DCollection([poly], facecolor=_mix(colour, 0.55),
                                                 edgecolor=colour, linewidth=1.2, alpha=0.6))
        elif len(pts) == 2:
            ax.plot(*pts.T, color=colour, linewidth=4, solid_capstyle="round")
    pts = scene.all_points()
    size = float(np.max(pts.max(axis=0) - pts.min(axis=0))) if len(pts) else 1.0
    for j in scene.joints:
        seg = np.array([j.a, j.b], dtype=float)
        if j.kind == "revolute" and j.direction is not None:
            # the joint's axis, a short dash-dotted line through the joint
            half = 0.07 * (size or 1.0)
            axis = np.array([j.b - half * j.direction, j.b + half * j.direction])
            ax.plot(*axis.T, color="0.3", linewidth=1.0, linestyle="-.")
        if j.kind == "leg":
            ax.plot(*seg.T, color=INK, linewidth=2.2, linestyle=(0, (4, 2)))
        elif j.kind == "rod":
            ax.plot(*seg.T, color="0.35", linewidth=1.4)
        elif j.kind == "prismatic" and j.direction is not None:
            guide = np.array([j.a - 0.15 * j.direction, j.b + 0.15 * j.direction])
            ax.plot(*guide.T, color="0.45", linewidth=1.0)
            ax.scatter(*j.b, marker="s", s=40, facecolor="white", edgecolor=INK,
                       depthshade=False)
        if j.kind in ("revolute", "spherical", "universal"):
            marker = "s" if j.kind == "universal" else "o"
            ax.scatter(*j.b, marker=marker, s=30, facecolor="white" if j.kind == "revolute"
                       else INK, edgecolor=INK, depthshade=False, zorder=5)
    for name, _, p in scene.points:
        ax.scatter(*p, marker="o", s=14, color=INK, depthshade=False)
        if labels:
            ax.text(*p, f" {name}", fontsize=font, color=INK)
    pts = scene.all_points()
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    centre, half = 0.5 * (lo + hi), 0.5 * float(np.max(hi - lo)) * 1.1 or 1.0
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("x", fontsize=8)
    ax.set_ylabel("y", fontsize=8)
    ax.set_zlabel("z", fontsize=8)
    ax.tick_params(labelsize=7)


def figure(scene: Scene, title: str):
    """The picture of one configuration: a matplotlib Figure (no pyplot)."""
    if scene.dim == 3:
        fig = _new_figure(figsize=(6.4, 6.4))
        ax = fig.add_subplot(projection="3d")
        draw_scene3d(ax, scene)
        ax.set_title(title, fontsize=11)
        return fig
    lo, hi, u = scene_extent([scene])
    w, h = (hi - lo) + 6 * u
    height = float(np.clip(6.4 * h / w + 0.6, 3.2, 8.0))
    fig = _new_figure(figsize=(6.4, height))
    ax = fig.subplots()
    draw_scene(ax, scene, u)
    _frame(ax, lo, hi, u)
    ax.set_title(title, fontsize=11)
    return fig


# ----------------------------------------------------- trace --draw panels
def pick_configurations(result, num, q: list, n: int, plane=None) -> list[np.ndarray]:
    """Up to n distinct configurations among the traced points, spread out: farthest-point
    sampling, starting from the first traced point, in the picture's plane when given
    (the (k, 2) plotted coordinates of the traced points: what the reader sees numbered,
    so every curve of the picture gets its turn), with the configuration variables
    (scaled by their ranges) as a small tie-breaker between points drawn at one place.
    Deterministic."""
    qi = [num.index(name) for name in q]
    pts = result.points[:, qi] if len(result.points) else np.zeros((0, len(qi)))
    if len(pts) == 0 or n < 1:
        return []
    span = (num.hi - num.lo)[qi]
    scale = np.where(span > 0, span, 1.0)
    z = pts / scale
    if plane is not None:
        uv = np.asarray(plane, dtype=float)
        extent = np.ptp(uv, axis=0)
        uv = uv / np.where(extent > 0, extent, 1.0)

    def distance(k):
        d = np.max(np.abs(z - z[k]), axis=1)
        if plane is not None:
            d = np.max(np.abs(uv - uv[k]), axis=1) + 1e-3 * d
        return d

    chosen = [0]
    dist = distance(0)
    while len(chosen) < n:
        k = int(np.argmax(dist))
        if dist[k] <= 1e-9:  # no other distinct configuration
            break
        chosen.append(k)
        dist = np.minimum(dist, distance(k))
    return [result.points[k] for k in chosen]


def _number(v: float) -> str:
    return "0" if abs(v) < 1e-12 else f"{v:.3g}"


def trace_figure(result, num, xy, angles: dict, title: str, system: System, n: int):
    """The trace picture on the left, the mechanism at up to n singular configurations
    (numbered on the trace picture) in panels on the right. Returns the figure and the
    scenes drawn, in their numbering order."""
    from .trace import column, plot_projection
    geometry = Geometry(system)
    plane = np.column_stack([column(num, result.points, xy[0], angles),
                             column(num, result.points, xy[1], angles)]) \
        if len(result.points) else None
    picks = pick_configurations(result, num, list(geometry.names), n, plane)
    # number them in reading order of the trace picture: left to right, then top down
    uv = [(float(column(num, p[None, :], xy[0], angles)[0]),
           float(column(num, p[None, :], xy[1], angles)[0])) for p in picks]
    order = sorted(range(len(picks)), key=lambda k: (round(uv[k][0], 9), -uv[k][1]))
    picks, uv = [picks[k] for k in order], [uv[k] for k in order]
    scenes = [geometry.scene(dict(zip(num.names, p))) for p in picks]
    count = len(scenes)
    if count == 0:
        raise MbslError("--draw: no traced point to draw the mechanism at")
    rows = 1 if count == 1 else 2 if count <= 6 else 3
    cols = -(-count // rows)
    panel = 6.4 / rows
    fig = _new_figure(figsize=(6.4 + cols * panel, 6.6))
    left, right = fig.subfigures(1, 2, width_ratios=[6.4, cols * panel], wspace=0.02)
    ax = left.subplots()
    plot_projection(ax, result, num, xy, angles, title)
    spots: list = []  # configurations with one projection share a label ("2, 3")
    extent = np.ptp(np.array(uv), axis=0).max() if uv else 0.0
    for k, (u_, v_) in enumerate(uv, start=1):
        for spot in spots:
            if max(abs(spot[0] - u_), abs(spot[1] - v_)) <= 1e-6 * max(extent, 1.0):
                spot[2].append(str(k))
                break
        else:
            spots.append((u_, v_, [str(k)]))
    for u_, v_, numbers in spots:
        ax.plot([u_], [v_], "o", markersize=7, markerfacecolor="none",
                markeredgecolor=INK, markeredgewidth=1.0, zorder=10)
        ax.annotate(", ".join(numbers), (u_, v_), xytext=(6, 6), textcoords="offset points",
                    ha="left",
                    va="bottom", fontsize=8, fontweight="bold", color=INK, zorder=11,
                    bbox=dict(boxstyle="circle,pad=0.2" if len(numbers) == 1 else
                              "round,pad=0.25", facecolor="white", edgecolor=INK,
                              linewidth=0.8))
    grid = right.add_gridspec(rows, cols)
    lo, hi, unit = scene_extent(scenes)
    for k in range(count):
        if scenes[k].dim == 3:
            a = right.add_subplot(grid[k // cols, k % cols], projection="3d")
            draw_scene3d(a, scenes[k], labels=count <= 6, font=7.0)
        else:
            a = right.add_subplot(grid[k // cols, k % cols])
            draw_scene(a, scenes[k], unit, labels=count <= 6, joint_labels=False, font=7.5)
            _frame(a, lo, hi, unit)
        a.set_title(f"{k + 1}: {xy[0]} = {_number(uv[k][0])}, {xy[1]} = {_number(uv[k][1])}",
                    fontsize=8.5)
    right.suptitle(f"the mechanism at {count} singular configuration"
                   f"{'s' if count != 1 else ''}", fontsize=10)
    return fig, scenes
