"""The static mechanism model: bodies, points, joints and their graph.

Built and validated once from the syntax tree (every name resolved, every
coordinate evaluated, every joint checked against its kind and the
geometry), then frozen. A geometry (``planar.py``; a spatial one later)
lowers it to equations. Like Pinocchio's Model, it holds constants only:
the joints of the spanning tree in parent-first order, and the joints that
close loops as their own list.

The spanning tree is a breadth-first search from the ground over the joints
that fix a relative pose (revolute, prismatic; spherical and universal in
space), in source order, so every body's chain to the ground is as short as
the graph allows. A body the search does not reach is *floating*: the first
such body of each remaining component is the root of its own tree, with a
free pose.
"""

from __future__ import annotations

import difflib
import functools
from dataclasses import dataclass
from typing import Callable, Optional

import sympy

from .. import syntax as S
from ..algebra import is_zero_value, real_value
from ..errors import MbslError, Note, Span, warning

#: A spatial body's frame axes u, v, w in world coordinates as quantities: a unit vector
#: each (a 5-DOF arm's tool axis, a point of the sphere S^2 with 2 freedoms); here, not
#: in spatial.py, so that the names are known without importing the spatial lowering
DIRECTIONS = ("x_axis", "y_axis", "z_axis")

GROUND = "ground"

#: Joint kinds and whether they carry a variable: an angle, a distance, or none.
JOINT_VARIABLE = {
    "revolute": "angle", "prismatic": "distance", "leg": "distance",
    "spherical": None, "rod": None, "universal": "angles", "patch": "patch",
}
#: The joints that fix the relative pose of their bodies up to their own
#: variables, so they can be edges of the spanning tree.
TREE_KINDS = ("prismatic", "revolute", "universal", "spherical")
SPATIAL_ONLY = ("spherical", "universal", "patch")
#: The options each joint kind takes.
JOINT_OPTIONS = {
    "revolute": ("axis", "as"), "prismatic": ("along",), "spherical": (),
    "universal": ("axes",), "leg": (), "rod": ("length",), "patch": ("normal", "corners"),
}
REQUIRED_OPTIONS = {"prismatic": "along", "rod": "length", "universal": "axes",
                    "patch": ("normal", "corners")}
#: The names of a patch joint J's own variables: where on the patch its point is.
PATCH_PARAMETERS = ("u", "v")


@dataclass(frozen=True)
class Body:
    name: str
    translating: bool
    span: Optional[Span]  # None for the ground
    index: int  # 0 for the ground, then source order


@dataclass(frozen=True)
class Anchor:
    """A point fixed on a body: the end of a joint, or a named point."""

    body: str
    coords: tuple[sympy.Expr, ...]  # in the body's frame; constants kept as symbols
    span: Span
    point: Optional[str] = None  # the named point it refers to, if any


@dataclass(frozen=True)
class Point:
    name: str
    anchor: Anchor
    span: Span


@dataclass(frozen=True)
class Joint:
    name: str
    kind: str
    first: Anchor
    second: Anchor
    span: Span
    text: str  # the statement as written, for descriptions
    along: tuple[sympy.Expr, ...] = ()  # prismatic: the unit direction, in the first body's frame
    axis: tuple[sympy.Expr, ...] = ()  # spatial revolute
    axes: tuple[tuple[sympy.Expr, ...], ...] = ()  # universal
    length: Optional[sympy.Expr] = None  # rod
    normal: tuple[sympy.Expr, ...] = ()  # patch: the unit normal, in the first body's frame
    corners: tuple[tuple[sympy.Expr, ...], ...] = ()  # patch: c1, c2, c3 in the second
    #   body's frame (c0 is the second end)
    names: Optional[tuple[str, str]] = None  # revolute: 'as (C, S)'
    names_span: Optional[Span] = None

    @property
    def bodies(self) -> tuple[str, str]:
        return (self.first.body, self.second.body)

    @property
    def variable(self) -> Optional[str]:
        return JOINT_VARIABLE[self.kind]

    def where(self) -> str:
        return f"{self.kind} {self.name} (line {self.span.line})"


@dataclass(frozen=True)
class TreeEdge:
    joint: str
    parent: str
    child: str


@dataclass(frozen=True)
class Model:
    geometry: str  # "planar" or "spatial"
    span: Span  # the planar/spatial statement
    bodies: tuple[Body, ...]  # the ground first
    points: tuple[Point, ...]
    joints: tuple[Joint, ...]  # source order
    tree: tuple[TreeEdge, ...]  # parent-first order
    roots: tuple[str, ...]  # the ground, then the floating roots
    closures: tuple[str, ...]  # joints that close a loop, source order

    @property
    def dim(self) -> int:
        return 2 if self.geometry == "planar" else 3

    # lookups by name through an index made once (a scan per lookup was quadratic in the
    # size of the mechanism: a 2000-link chain looks up every joint several times)
    @functools.cached_property
    def _index(self) -> dict:
        return {"body": {b.name: b for b in self.bodies},
                "joint": {j.name: j for j in self.joints},
                "point": {p.name: p for p in self.points}}

    def body(self, name: str) -> Body:
        return self._index["body"][name]

    def joint(self, name: str) -> Joint:
        return self._index["joint"][name]

    def point(self, name: str) -> Point:
        return self._index["point"][name]

    def has_body(self, name: str) -> bool:
        return any(b.name == name for b in self.bodies)

    def has_point(self, name: str) -> bool:
        return any(p.name == name for p in self.points)

    def has_joint(self, name: str) -> bool:
        return any(j.name == name for j in self.joints)

    def parent_edge(self, body: str) -> Optional[TreeEdge]:
        return next((e for e in self.tree if e.child == body), None)

    def is_floating(self, body: str) -> bool:
        """A body with a free pose of its own (the root of a tree that is not the ground's)."""
        return body in self.roots and body != GROUND

    def root_of(self, body: str) -> str:
        while True:
            e = self.parent_edge(body)
            if e is None:
                return body
            body = e.parent

    def joints_of(self, body: str) -> list[Joint]:
        return [j for j in self.joints if body in j.bodies]

    def grubler(self) -> tuple[int, str]:
        """The mobility by the Grübler–Kutzbach count, and the count in words.

        Leg variables are coordinates of the mechanism (a leg adds its length
        as a variable and one equation), so a leg removes no freedom.
        """
        if self.geometry == "planar":
            per_body, removed = 3, {"revolute": 2, "prismatic": 2, "rod": 1, "leg": 0}
        else:
            per_body, removed = 6, {"revolute": 5, "prismatic": 5, "spherical": 3,
                                    "universal": 4, "rod": 1, "leg": 0, "patch": 3}
        turning = sum(1 for b in self.bodies[1:] if not b.translating)
        translating = len(self.bodies) - 1 - turning
        free = per_body * turning + self.dim * translating
        counts: dict[str, int] = {}
        for j in self.joints:
            counts[j.kind] = counts.get(j.kind, 0) + 1
        total = free - sum(removed[k] * n for k, n in counts.items())
        bodies = [f"{per_body}×{turning} (bodies)" if turning else "",
                  f"{self.dim}×{translating} (translating)" if translating else ""]
        words = [" + ".join(w for w in bodies if w) or "0 (bodies)"]
        for kind in sorted(counts):
            if removed[kind]:
                words.append(f"{removed[kind]}×{counts[kind]} ({kind})")
        return total, " - ".join(words) + f" = {total}"


def unit_vector(values) -> tuple:
    """values / |values|: exact where the norm is a plain number (sqrt(2)/2), else to 30
    digits. A decimal axis such as (0.5409, -0.3473, 0.7660) is an exact rational whose
    norm is the square root of a 30-digit integer: kept exact, it would sit in every
    coefficient of the joint's equations (and overflow numpy's integers)."""
    norm2 = sum(v ** 2 for v in values)
    if is_zero_value(norm2 - 1):
        return tuple(values)
    norm = sympy.sqrt(norm2)
    if isinstance(norm2, sympy.Rational) and not isinstance(norm, sympy.Rational) \
            and max(abs(norm2.p), norm2.q) > 10 ** 12:
        norm = norm.evalf(30)
        return tuple(sympy.Float((v / norm).evalf(30), 30) for v in values)
    return tuple(sympy.radsimp(v / norm) for v in values)


#: What users of other tools call the fixed body.
GROUND_ALIASES = ("world", "base", "base_link", "fixed", "frame", "earth", "Ground", "GROUND")


def _suggest(name: str, candidates) -> str:
    if name in GROUND_ALIASES:
        return "; the fixed body is 'ground' (predefined, not declared)"
    close = difflib.get_close_matches(name, sorted(candidates), n=1)
    return f"; did you mean '{close[0]}'?" if close else ""


class ModelBuilder:
    """Syntax statements -> a validated :class:`Model`.

    ``evaluate(expr, what)`` turns a constant expression into SymPy (constant
    names kept as symbols) and checks it has a finite real value; ``value``
    substitutes the constants' exact values.
    """

    def __init__(self, statements, file: str, text_of: Callable[[Span], str],
                 evaluate: Callable[[S.Expr, str], sympy.Expr],
                 value: Callable[[sympy.Expr], sympy.Expr]):
        self.statements = statements
        self.file = file
        self.text_of = text_of
        self.evaluate = evaluate
        self.value = value
        self.warnings = []

    # ------------------------------------------------------------ geometry
    def geometry(self) -> Optional[S.GeometryStmt]:
        """The planar/spatial statement; None in a file of equations only."""
        found = None
        for st in self.statements:
            if isinstance(st, S.GeometryStmt):
                if found is not None:
                    what = ("appears a second time" if st.kind == found.kind
                            else f"after '{found.kind}'")
                    raise MbslError(f"'{st.kind}' {what}: a file describes one mechanism, "
                                    f"either planar or spatial", st.span,
                                    [Note(f"'{found.kind}' is given here", found.span)])
                found = st
            elif isinstance(st, (S.BodyDecl, S.PointDef, S.JointStmt)) and found is None:
                if isinstance(st, S.JointStmt):
                    what = f"{st.kind} joint '{st.name.name}'"
                else:
                    what = f"{'body' if isinstance(st, S.BodyDecl) else 'point'} '{st.name.name}'"
                raise MbslError(f"{what} comes before 'planar' or 'spatial': say first which "
                                "kind of mechanism this is, with a line 'planar' (or 'spatial') "
                                "before its bodies, points and joints", st.span)
        return found

    # ------------------------------------------------------------- anchors
    def anchor(self, end: S.End, bodies: dict, points: dict, what: str) -> Anchor:
        name = end.body.name
        if end.coords is None:
            if name in points:
                p = points[name]
                return Anchor(p.anchor.body, p.anchor.coords, end.span, point=name)
            if name in bodies:
                coords = ", ".join("x y z".split()[: self.dim])
                raise MbslError(f"'{name}' is a body; {what} needs a point: a named point or "
                                f"{name}({coords}) in the body's frame", end.span)
            raise MbslError(f"undeclared point '{name}'"
                            + _suggest(name, list(points) + list(bodies)), end.span)
        if name not in bodies:
            if name in points:
                coords = ", ".join("xyz"[: self.dim])
                raise MbslError(f"'{name}' is a point, not a body: write '{name}' alone for the "
                                f"point itself, or BODY({coords}) for a point given in a body's "
                                f"frame", end.body.span)
            raise MbslError(f"undeclared body '{name}'" + _suggest(name, bodies), end.body.span)
        comps = end.coords.components
        if len(comps) != self.dim:
            raise MbslError(f"{len(comps)} coordinate{'s' if len(comps) != 1 else ''} in a "
                            f"{self.kind} mechanism: a point on a body has {self.dim} "
                            f"({', '.join('xyz'[: self.dim])})", end.coords.span)
        coords = tuple(self.evaluate(c, f"a coordinate of a point on '{name}'") for c in comps)
        return Anchor(name, coords, end.span)

    def coordinates(self, v: S.Vector, what: str) -> tuple[sympy.Expr, ...]:
        """A point's coordinates written as a vector (a patch's corners)."""
        comps = v.components
        if len(comps) != self.dim:
            raise MbslError(f"{what} has {len(comps)} coordinate{'s' if len(comps) != 1 else ''}"
                            f"; in a {self.kind} mechanism it has {self.dim}", v.span)
        return tuple(self.evaluate(c, f"a coordinate of {what}") for c in comps)

    def vector(self, v: S.Vector, what: str, unit: bool) -> tuple[sympy.Expr, ...]:
        comps = v.components
        if len(comps) != self.dim:
            raise MbslError(f"{what} has {len(comps)} component{'s' if len(comps) != 1 else ''}; "
                            f"in a {self.kind} mechanism it has {self.dim}", v.span)
        exprs = tuple(self.evaluate(c, f"a component of {what}") for c in comps)
        norm2 = sum(self.value(e) ** 2 for e in exprs)
        if is_zero_value(norm2):
            raise MbslError(f"{what} is the zero vector: it gives no direction", v.span)
        if not unit:
            return exprs
        if is_zero_value(norm2 - 1):
            return exprs
        # the unit vector, constants substituted (a square root of a symbolic sum would not
        # print as a coefficient)
        return unit_vector([self.value(e) for e in exprs])

    # --------------------------------------------------------------- build
    def build(self) -> Optional[Model]:
        geo = self.geometry()
        if geo is None:
            return None
        self.kind = geo.kind
        self.dim = 2 if geo.kind == "planar" else 3
        bodies: dict[str, Body] = {GROUND: Body(GROUND, False, None, 0)}
        points: dict[str, Point] = {}
        joints: dict[str, Joint] = {}
        for st in self.statements:
            if isinstance(st, S.BodyDecl):
                # 'ground' declared as a body is refused by the lowerer, with every name
                bodies[st.name.name] = Body(st.name.name, st.translating, st.span, len(bodies))
        for st in self.statements:
            if isinstance(st, S.PointDef):
                if st.end.coords is None:
                    other = st.end.body.name
                    if other in points or other not in bodies:
                        raise MbslError(f"point '{st.name.name}' is defined on "
                                        f"{'point' if other in points else 'an undeclared name'} "
                                        f"'{other}'; a point is defined on a body, as "
                                        f"{st.name.name} = BODY({', '.join('xyz'[: self.dim])})",
                                        st.end.span)
                if st.end.body.name in points:
                    raise MbslError(f"'{st.end.body.name}' is a point, not a body: point "
                                    f"'{st.name.name}' is given in a body's frame, as "
                                    f"{st.name.name} = BODY({', '.join('xyz'[: self.dim])})",
                                    st.end.body.span)
                points[st.name.name] = Point(st.name.name,
                                             self.anchor(st.end, bodies, points, "a point"),
                                             st.span)
        for st in self.statements:
            if isinstance(st, S.JointStmt):
                joints[st.name.name] = self.joint(st, bodies, points)
        used = set()
        for j in joints.values():
            for a in (j.first, j.second):
                if a.point:
                    used.add(a.point)
        self._used_points = used
        tree, roots, closures = self.spanning_tree(bodies, joints)
        return Model(geo.kind, geo.span, tuple(bodies.values()), tuple(points.values()),
                     tuple(joints.values()), tuple(tree), tuple(roots), tuple(closures))

    def joint(self, st: S.JointStmt, bodies, points) -> Joint:
        kind = st.kind
        name = st.name.name
        if kind in SPATIAL_ONLY and self.kind == "planar":
            raise MbslError(f"a {kind} joint needs a spatial mechanism; a planar joint is "
                            "revolute or prismatic (or a leg or a rod)", st.span)
        seen: dict[str, S.JointOption] = {}
        for opt in st.options:
            if opt.kind in seen:
                raise MbslError(f"'{opt.kind}' is given twice", opt.span,
                                [Note("first given here", seen[opt.kind].span)])
            seen[opt.kind] = opt
            if opt.kind == "axis" and kind == "revolute" and self.kind == "planar":
                raise MbslError("'axis' in a planar mechanism: every planar revolute joint "
                                "turns about the z axis", opt.span)
            if opt.kind not in JOINT_OPTIONS[kind]:
                takes = JOINT_OPTIONS[kind]
                raise MbslError(f"a {kind} joint takes no '{opt.kind}'"
                                + (f" (it takes {', '.join(repr(t) for t in takes)})"
                                   if takes else ""), opt.span)
        needed = REQUIRED_OPTIONS.get(kind)
        for needed in (needed,) if isinstance(needed, str) else needed or ():
            if needed in seen:
                continue
            example = {"along": "along (1, 0)" if self.dim == 2 else "along (0, 0, 1)",
                       "length": "length 2", "axes": "axes (1, 0, 0), (0, 1, 0)",
                       "normal": "normal (0, 0, 1)",
                       "corners": "corners (1, 0, 0), (0, 1, 0), (1, 1, 0)"}[needed]
            raise MbslError(f"a {kind} joint needs '{needed}': write it after the ends, as "
                            f"'{example}'", st.span)
        first = self.anchor(st.first, bodies, points, "a joint")
        second = self.anchor(st.second, bodies, points, "a joint")
        if first.body == second.body:
            raise MbslError(f"joint '{name}' joins body '{first.body}' to itself; a joint "
                            "joins two different bodies", st.first.span.to(st.second.span))
        extra = {}
        if "along" in seen:
            extra["along"] = self.vector(seen["along"].values[0], "the 'along' direction",
                                         unit=True)
        if "axis" in seen:
            extra["axis"] = self.vector(seen["axis"].values[0], "the axis", unit=True)
        if "axes" in seen:
            extra["axes"] = tuple(self.vector(v, "a universal joint's axis", unit=True)
                                  for v in seen["axes"].values)
            # perpendicular as written: a decimal axis is normalised to 30 digits
            # (unit_vector), and the normalised ones' dot product is that rounding
            raw = [self.vector(v, "a universal joint's axis", unit=False)
                   for v in seen["axes"].values]
            if not is_zero_value(sum(self.value(x) * self.value(y) for x, y in zip(*raw))):
                d = sum(self.value(x) * self.value(y) for x, y in zip(*extra["axes"]))
                raise MbslError("the two axes of a universal joint must be perpendicular: "
                                f"their dot product is {float(d):.6g}, not 0 (A1 is in the "
                                "first body's frame, A2 in the second's, and the frames "
                                "coincide at J_1 = J_2 = 0)", seen["axes"].span)
        if "length" in seen:
            expr = seen["length"].values[0]
            length = self.evaluate(expr, f"the length of rod '{name}'")
            v = real_value(self.value(length))
            if v is None or v <= 0 or is_zero_value(self.value(length)):
                raise MbslError(f"the length of rod '{name}' must be positive, not "
                                f"{sympy.sstr(self.value(length))}", expr.span)
            extra["length"] = length
        if "normal" in seen:
            extra["normal"] = self.vector(seen["normal"].values[0], "a patch joint's normal",
                                          unit=True)
        if "corners" in seen:
            extra["corners"] = tuple(self.coordinates(v, "a corner of a patch")
                                     for v in seen["corners"].values)
            self.check_patch(second, extra["corners"], seen["corners"].span)
        if "as" in seen:
            c, s = seen["as"].values
            extra["names"] = (c.name, s.name)
            extra["names_span"] = seen["as"].span
        return Joint(name, kind, first, second, st.span, self.text_of(st.span), **extra)

    def check_patch(self, c0: Anchor, corners, span: Span) -> None:
        """CuikSuite's checks of a patch (joint.c, NewInPatchJoint): sides c0->c1 and c0->c2
        of nonzero length, and c0->c3 between them (the corners in the order c0, c1 along
        one side, c2, c3 along the opposite one, not crossed)."""
        p = [[float(self.value(x)) for x in c] for c in (c0.coords, *corners)]
        a = [x - y for x, y in zip(p[2], p[0])]  # c0 -> c2 (u)
        b = [x - y for x, y in zip(p[1], p[0])]  # c0 -> c1 (v)
        e = [x - y for x, y in zip(p[3], p[0])]  # c0 -> c3

        def dot(x, y):
            return sum(i * k for i, k in zip(x, y))

        def cross(x, y):
            return [x[1] * y[2] - x[2] * y[1], x[2] * y[0] - x[0] * y[2],
                    x[0] * y[1] - x[1] * y[0]]
        tiny = 1e-11 * max(1.0, max(abs(x) for c in p for x in c)) ** 2  # CuikSuite's ZERO
        if dot(a, a) < tiny or dot(b, b) < tiny:
            raise MbslError("a patch needs sides of nonzero length: its corners c0, c1 and "
                            "c0, c2 coincide", span)
        if dot(e, a) < tiny or dot(e, b) < tiny or dot(cross(a, e), cross(e, b)) < tiny ** 2:
            raise MbslError("the patch's corners are out of order: give c1 next to c0 on one "
                            "side, c2 next to c0 on the other and c3 opposite c0 (c0, c1 along "
                            "one side, c2, c3 along the opposite one)", span)

    def spanning_tree(self, bodies, joints):
        return spanning_tree(self.kind, bodies, joints)

    def unused_point_warnings(self, model: Model, used_elsewhere: set) -> list:
        out = []
        for p in model.points:
            if p.name not in self._used_points and p.name not in used_elsewhere:
                out.append(warning(f"point '{p.name}' is never used: no joint, equation, role, "
                                   "bound or section names it", p.span))
        return out


def spanning_tree(kind: str, bodies: dict, joints: dict):
    """Breadth-first from the ground over the tree-capable joints, in source order.

    In space the search takes a spherical joint only when no other joint
    reaches a new body (a priority per kind), so that loops close at
    spherical joints, which add exactly their 3 position equations.
    """
    tree_joints = [j for j in joints.values() if j.kind in TREE_KINDS]
    at_body: dict[str, list[int]] = {}  # body -> its tree joints, by index, in order
    for k, j in enumerate(tree_joints):
        for b in dict.fromkeys(j.bodies):
            at_body.setdefault(b, []).append(k)
    weight = (lambda j: 1 if j.kind == "spherical" else 0) if kind == "spatial" \
        else (lambda j: 0)
    placed = {GROUND}
    tree: list[TreeEdge] = []
    roots = [GROUND]
    in_tree = set()

    def grow(root):
        import heapq
        order = {root: 0}
        heap = []  # (weight, discovery order of the placed end, joint index, body)

        def offer(b):
            for k in at_body.get(b, ()):
                j = tree_joints[k]
                if j.name not in in_tree:
                    heapq.heappush(heap, (weight(j), order[b], k, b))

        offer(root)
        while heap:
            _, _, k, b = heapq.heappop(heap)
            j = tree_joints[k]
            other = j.second.body if j.first.body == b else j.first.body
            if j.name in in_tree or other in placed:
                continue
            placed.add(other)
            in_tree.add(j.name)
            tree.append(TreeEdge(j.name, b, other))
            order[other] = len(order)
            offer(other)

    grow(GROUND)
    for b in bodies.values():
        if b.name in placed:
            continue
        if not any(b.name in j.bodies for j in joints.values()):
            raise MbslError(f"body '{b.name}' is connected to nothing: no joint, leg or rod "
                            "has an end on it", b.span)
        placed.add(b.name)
        roots.append(b.name)
        grow(b.name)
    closures = [j.name for j in joints.values() if j.name not in in_tree]
    return tree, roots, closures
