"""What both geometries share when they lower a :class:`Model` to Φ.

A geometry (``planar.py``, ``spatial.py``) says how a class of bodies is
oriented (its rotation's variables and the equations that tie them) and how
a joint off the spanning tree closes its loop; everything else is here:

- **Orientation classes.** Bodies joined by prismatic joints keep one
  orientation, so they share one rotation (a union of bodies); the ground's
  class, and any class with a translating body, is fixed.
- **Positions** are not variables: a body's origin is its parent's joint
  point plus rotated constant vectors (and ``J·d`` along a prismatic joint)
  down the spanning tree, linear in the rotation's variables (degree 2 with a
  slider). Only a floating root has position variables. A quantity named by
  a role, a ``bound`` or a ``section`` becomes a variable with its defining
  equation.
- **Distance joints**: a leg ``|P − Q|² = J²``, a rod ``|P − Q|² = L²``.
- **Ranges** follow from the tree (a point's reach is the sum of the lengths
  down its chain), from the limits and bounds of the distance joints, and for
  a floating body from the legs and rods of bounded length that hold it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Optional

import sympy

from ..algebra import expand, real_value, reduce_unit_norms
from ..errors import MbslError, Note
from ..ir import Angle, Equation, Origin, Variable
from .model import GROUND, PATCH_PARAMETERS, Joint, Model

ZERO = sympy.Integer(0)
ONE = sympy.Integer(1)
AXES = ("x", "y", "z")


@dataclass
class Interval:
    lo: float
    hi: float

    def __add__(self, other: "Interval") -> "Interval":
        return Interval(self.lo + other.lo, self.hi + other.hi)

    def widen(self, r: float) -> "Interval":
        return Interval(self.lo - r, self.hi + r)

    def meet(self, other: "Interval") -> "Interval":
        return Interval(max(self.lo, other.lo), min(self.hi, other.hi))

    @property
    def magnitude(self) -> float:
        return max(abs(self.lo), abs(self.hi))


@dataclass(frozen=True)
class Quantity:
    """What a name of the mechanism stands for in equations and roles.

    ``make``, instead of ``expr``, computes the value where it is first used: a serial
    chain's coordinates are sums of all the links before them, n^2 / 2 terms for n
    bodies, and most are never named (a 1000-link chain spent 61 of its 68 s there)."""

    kind: str  # "coord", "angle", "distance" or "orientation"
    _expr: Optional[sympy.Expr] = None  # coord/distance: the value; angle: a linear
    #                                     combination of angle symbols
    variables: tuple[str, ...] = ()  # the emitted variables, where it is one (or several)
    make: Optional[Callable[[], sympy.Expr]] = field(default=None, repr=False, compare=False)

    @property
    def expr(self) -> sympy.Expr:
        if self._expr is None and self.make is not None:  # frozen: set once, here
            object.__setattr__(self, "_expr", self.make())
            object.__setattr__(self, "make", None)
        return self._expr


@dataclass
class Position:
    """base + Σ scale · R(class) · vector, with base the floating root's variables or 0.

    A position made by ``plus`` keeps its parent and its own step, and its terms are
    summed where they are first needed: a serial chain's body n has n terms, and keeping
    them all for every body was quadratic in time and memory (a 4000-link chain: 450 MB),
    though only the named points' coordinates are ever summed."""

    base: tuple
    root: Optional[str] = None  # the floating root whose variables the base holds
    _terms: Optional[dict] = None  # (class or None, scale or None) -> [components]
    parent: Optional["Position"] = field(default=None, repr=False, compare=False)
    step: Optional[tuple] = field(default=None, repr=False, compare=False)  # (key, vec, sign)

    def __post_init__(self):
        if self._terms is None and self.parent is None:
            self._terms = {}

    @property
    def terms(self) -> dict:
        if self._terms is None:
            steps, p = [], self
            while p._terms is None:
                steps.append(p.step)
                p = p.parent
            terms = dict(p._terms)  # the lists are replaced, never changed in place
            for key, vec, sign in reversed(steps):
                cur = terms.get(key, [ZERO] * len(vec))
                new = [a + sign * b for a, b in zip(cur, vec)]
                if all(v == 0 for v in new):
                    terms.pop(key, None)  # a joint end at a body's origin: the origin
                else:
                    terms[key] = new
            self._terms = terms
        return self._terms

    def plus(self, cls, vec, scale=None, sign=1) -> "Position":
        return Position(self.base, self.root, None, self, ((cls, scale), tuple(vec), sign))

    def key(self) -> tuple:
        return (tuple(self.base), self.root,
                tuple((k, *v) for k, v in self.terms.items()))


class Lowering:
    """Lowers a model. ``required`` maps the quantities that must be variables
    (``P.x``, ``B.angle``, ``J``) to the span that asks for it; ``bounds`` maps
    quantities to (lo, hi, span) search ranges; ``limits`` maps distance joints to the
    (lo, hi) of their limit; ``soft`` holds required quantities that may be absent (a
    translating body's angle, asked for as part of its pose); ``roles`` the required
    quantities of interest (the singular wrt set, or --wrt's)."""

    def __init__(self, model: Model, required: dict, bounds: dict, limits: dict,
                 values: dict, file: str, soft: frozenset = frozenset(),
                 roles: frozenset = frozenset(), mentioned: frozenset = frozenset()):
        self.m = model
        self.model = model  # as written; self.m is what the geometry lowers (reduce)
        self.mentioned = mentioned  # the elements an eq or limit statement names
        self.roles = roles
        self.dim = model.dim
        self.axes = AXES[: self.dim]
        self.required = required
        self.soft = soft
        self.bounds = bounds
        self.limits = limits
        self.values = values  # constant symbol -> exact value
        self.file = file
        self.angles: list[Angle] = []
        self.variables: list[Variable] = []
        self.equations: list[Equation] = []
        self.quantities: dict[str, Quantity] = {}
        self.ranges: dict[str, Interval] = {}
        self._partial: dict = {}
        self._num_cache: dict = {}  # constant expression -> its value
        self._term_cache: dict = {}  # ((class, scale), components) -> the term, turned
        self._coords_cache: dict = {}  # Position.key() -> its world coordinates
        # constraints of the joints that the formulation needs no equation for, because
        # the rest of the mechanism implies them identically: (joint, why). (A planar
        # parallelogram's are not of this kind: they are dependent only at the assembled
        # configurations, which `mbslc check` finds numerically.)
        self.implied: list[tuple[str, str]] = []
        # notes for the user on the formulation chosen (severity "note" diagnostics)
        self.notes: list = []

    # ------------------------------------------------------------- helpers
    def num(self, e: sympy.Expr) -> float:
        v = self._num_cache.get(e)
        if v is None:
            v = self._num_cache[e] = float(real_value(sympy.sympify(e).xreplace(self.values)))
        return v

    def joint_origin(self, j: Joint, what: str) -> Origin:
        return Origin("mechanism", f"{what} {j.kind} {j.name}".strip(), j.span)

    def distance_origin(self, j: Joint) -> Origin:
        ends = " - ".join(_end_text(a) for a in (j.first, j.second))
        length = j.name if j.kind == "leg" else sympy.sstr(j.length)
        return Origin("mechanism", f"{j.kind} {j.name}: |{ends}| = {length}", j.span)

    # ------------------------------------------------- orientation classes
    def orientation_classes(self) -> dict:
        """body -> the first body (source order) of its class; fixed classes in self.fixed."""
        m = self.m
        parent = {b.name: b.name for b in m.bodies}

        def find(b):
            while parent[b] != b:
                parent[b] = parent[parent[b]]
                b = parent[b]
            return b

        index = {b.name: b.index for b in m.bodies}
        fixed = {b.name for b in m.bodies if b.name == GROUND or b.translating}
        for j in m.joints:
            if j.kind == "prismatic":
                a, b = find(j.first.body), find(j.second.body)
                if a == b or (a in fixed and b in fixed):
                    # the two bodies keep one orientation already: the orientation the
                    # joint imposes needs no equation (Grübler–Kutzbach counts it)
                    self.implied.append((j.name, "its bodies keep one orientation already, so "
                                                 "the orientation it imposes is implied"))
                if a != b:
                    lo, hi = sorted((a, b), key=index.get)
                    parent[hi] = lo
                    if hi in fixed:
                        fixed.add(lo)
        self.class_of = {b.name: find(b.name) for b in m.bodies}
        self.fixed = {self.class_of[b.name] for b in m.bodies
                      if b.name == GROUND or b.translating}
        return self.class_of

    def rotating(self, body: str) -> Optional[str]:
        """The class whose rotation turns this body's vectors, None for a fixed one."""
        cls = self.class_of[body]
        return None if cls in self.fixed else cls

    # ---------------------------------------------------------- positions
    def positions(self):
        m = self.m
        zero = tuple(ZERO for _ in self.axes)
        self.origin_of: dict[str, Position] = {GROUND: Position(zero)}
        for root in m.roots[1:]:
            base = tuple(sympy.Symbol(n) for n in self.root_names[root])
            self.origin_of[root] = Position(base, root)
        for edge in m.tree:
            j = m.joint(edge.joint)
            parent_end, child_end = ((j.first, j.second) if edge.parent == j.first.body
                                     else (j.second, j.first))
            pos = self.world(parent_end)
            if j.kind == "prismatic":
                sign = 1 if parent_end is j.first else -1
                pos = pos.plus(self.rotating(j.first.body), j.along, sympy.Symbol(j.name), sign)
            pos = pos.plus(self.rotating(edge.child), child_end.coords, None, -1)
            self.origin_of[edge.child] = pos

    def world(self, anchor) -> Position:
        return self.origin_of[anchor.body].plus(self.rotating(anchor.body), anchor.coords)

    def locate(self, body: str, coords) -> tuple:
        """World coordinates of a point given in a body's frame (numbers), for pictures."""
        return self.coords(self.origin_of[body].plus(self.rotating(body),
                                                     exact_coords(coords)))

    def coords(self, pos: Position) -> tuple:
        # Each position's sum is built once from its terms: adding the terms one at a time
        # re-sorts the growing SymPy sum at every step, cubic in the length of a chain
        # (160 links by joints: 39 s). A chain's positions share their leading terms, and
        # a joint's end is often its child's origin: terms and sums are cached.
        key = pos.key()
        known = self._coords_cache.get(key)
        if known is not None:
            return known
        parts = [[b] for b in pos.base]
        for (cls, scale), vec in pos.terms.items():
            tkey = ((cls, scale), tuple(vec))
            term = self._term_cache.get(tkey)
            if term is None:
                k = scale if scale is not None else ONE
                turned = vec if cls is None else self.rotate(cls, vec)
                term = self._term_cache[tkey] = tuple(expand(k * b) for b in turned)
            for part, t in zip(parts, term):
                part.append(t)
        known = self._coords_cache[key] = tuple(expand(sympy.Add(*p)) for p in parts)
        return known

    def rotate(self, cls: str, vec) -> list:
        """R(cls)·vec, in the rotation's variables (the geometry's)."""
        raise NotImplementedError

    def box(self, pos: Position) -> Optional[tuple]:
        """An enclosure of a position, or None if it depends on an unbounded quantity."""
        if pos.root is not None:
            if pos.root not in self.root_box:
                return None
            out = list(self.root_box[pos.root])
        else:
            out = [Interval(0.0, 0.0) for _ in self.axes]
        for (cls, scale), vec in pos.terms.items():
            if scale is not None:
                r = self.ranges.get(str(scale))
                if r is None:
                    return None
                k = Interval(r.lo, r.hi)
            else:
                k = Interval(1.0, 1.0)
            f = [self.num(v) for v in vec]
            if cls is None:
                out = [b + _scale(k, fk) for b, fk in zip(out, f)]
            else:
                radius = math.sqrt(sum(fk * fk for fk in f))
                axis = self.fixed_axis(cls)
                if axis is None:
                    out = [b.widen(radius * k.magnitude) for b in out]
                else:
                    # turning about a fixed axis a: the component along a stays, the rest
                    # (of length r) turns in the plane across a, ±r·sqrt(1 - a_i²) in axis i
                    along = sum(fk * ak for fk, ak in zip(f, axis))
                    r = math.sqrt(max(0.0, radius * radius - along * along))
                    out = [b + _product(k, Interval(along * ak, along * ak).widen(
                               r * math.sqrt(max(0.0, 1 - ak * ak)))) for b, ak in zip(out, axis)]
        return tuple(out)

    # ------------------------------------------------------------- ranges
    def distance_ranges(self):
        """Ranges of the prismatic joints of the tree, from their limits and bounds."""
        for j in self.m.joints:
            if j.kind == "chain":
                self.ranges[j.name] = self.given_range(j.name)
                continue
            if j.kind != "prismatic" or j.name in self.closure_names:
                continue
            r = self.given_range(j.name)
            if r is None:
                raise MbslError(f"the stroke of prismatic joint '{j.name}' has no range: add "
                                f"'limit {j.name} in [LO, HI]' (a joint limit) or 'bound "
                                f"{j.name} in [LO, HI]' (a search range)", j.span)
            self.ranges[j.name] = r

    def given_range(self, name: str) -> Optional[Interval]:
        r = None
        if name in self.limits:
            lo, hi = self.limits[name]
            r = Interval(self.num(lo), self.num(hi))
        if name in self.bounds:
            lo, hi, _ = self.bounds[name]
            b = Interval(self.num(lo), self.num(hi))
            r = b if r is None else r.meet(b)
        return r

    def floating_boxes(self):
        """Boxes of the floating roots' origins: bounds, else the legs and rods holding them."""
        self.root_box = {}
        for root in self.m.roots[1:]:
            given = [self.given_range(f"{root}.{a}") for a in self.axes]
            if all(g is not None for g in given):
                self.root_box[root] = tuple(given)
            elif any(g is not None for g in given):
                self._partial[root] = tuple(given)
        pending = [r for r in self.m.roots[1:] if r not in self.root_box]
        changed = True
        while pending and changed:
            changed = False
            for root in list(pending):
                found = self.held_box(root)
                if found is not None:
                    partial = self._partial.get(root, (None,) * self.dim)
                    self.root_box[root] = tuple(b.meet(p) if p else b
                                                for b, p in zip(found, partial))
                    pending.remove(root)
                    changed = True
        if pending:
            root = pending[0]
            body = self.m.body(root)
            axes = ", ".join(f"{root}.{a} in [LO, HI]" for a in self.axes)
            raise MbslError(f"the position of floating body '{root}' has no derivable range: no "
                            "leg or rod of bounded length holds it to a body of known position; "
                            f"add 'bound {axes}'", body.span)

    def held_box(self, root: str):
        best = None
        for j in self.m.joints:
            if j.kind == "patch":
                held = self.patch_held_box(j, root)
                if held is not None:
                    best = held if best is None else tuple(a.meet(b) for a, b in zip(best, held))
                continue
            if j.kind not in ("leg", "rod", "chain"):
                continue
            for mine, other in ((j.first, j.second), (j.second, j.first)):
                if self.m.root_of(mine.body) != root or self.m.root_of(other.body) == root:
                    continue
                other_box = self.box(self.world(other))
                if other_box is None:
                    continue
                if j.kind == "chain":
                    delta = self.chain_delta(j, mine is j.second)
                    if delta is None:
                        continue
                else:
                    if j.kind == "rod":
                        reach = abs(self.num(j.length))
                    else:
                        r = self.given_range(j.name)
                        if r is None:
                            continue
                        reach = r.magnitude
                    delta = tuple(Interval(-reach, reach) for _ in self.axes)
                offset = self.world(mine)
                zero = tuple(ZERO for _ in self.axes)
                offset_box = self.box(Position(zero, None, offset.terms))
                if offset_box is None:
                    continue
                # mine = other + delta, and mine = root + offset
                held = tuple(Interval(ob.lo + d.lo - o.hi, ob.hi + d.hi - o.lo)
                             for ob, d, o in zip(other_box, delta, offset_box))
                best = held if best is None else tuple(a.meet(b) for a, b in zip(best, held))
        return best

    # -------------------------------------------------------------- patches
    def patch_corners(self, j: Joint) -> list:
        """The patch's corners c0 (the second end), c1, c2, c3, in the second body's frame."""
        return [tuple(j.second.coords)] + [tuple(c) for c in j.corners]

    def patch_held_box(self, j: Joint, root: str):
        """A box of a floating root held by a patch joint: the patch is inside the convex
        hull of its corners (S(u, v) is their combination with weights (1-u)(1-v), (1-u)v,
        u(1-v), uv), and the first end lies on it."""
        zero = tuple(ZERO for _ in self.axes)
        a_root, b_root = self.m.root_of(j.first.body), self.m.root_of(j.second.body)
        if a_root == b_root:
            return None
        b = j.second.body
        corners = [self.origin_of[b].plus(self.rotating(b), c) for c in self.patch_corners(j)]
        if a_root == root:
            boxes = [self.box(c) for c in corners]
            offset = self.world(j.first)
            offsets = [self.box(Position(zero, None, offset.terms))]
            reach = boxes
        elif b_root == root:
            reach = [self.box(self.world(j.first))]
            offsets = [self.box(Position(zero, None, c.terms)) for c in corners]
        else:
            return None
        if any(x is None for x in reach) or any(x is None for x in offsets):
            return None
        hull = [Interval(min(x[k].lo for x in reach), max(x[k].hi for x in reach))
                for k in range(self.dim)]
        off = [Interval(min(x[k].lo for x in offsets), max(x[k].hi for x in offsets))
               for k in range(self.dim)]
        return tuple(Interval(h.lo - o.hi, h.hi - o.lo) for h, o in zip(hull, off))

    def patch_vectors(self, j: Joint):
        """a = c2 - c0 (along u), b = c1 - c0 (along v), d = c0 - c1 - c2 + c3, and the
        normal's terms N(u, v) = n0 + u·n1 + v·n2 (n0 = a × b, n1 = a × d, n2 = d × b):
        CuikSuite's (joint.c, NewInPatchJoint), in the second body's frame."""
        c0, c1, c2, c3 = self.patch_corners(j)
        a = [y - x for x, y in zip(c0, c2)]
        b = [y - x for x, y in zip(c0, c1)]
        d = [w - x - y + z for w, x, y, z in zip(c0, c1, c2, c3)]
        return a, b, d, (cross(a, b), cross(a, d), cross(d, b))

    def patch_needs_w(self, j: Joint) -> bool:
        """w = u·v as a variable of its own: where the second body turns and the patch is
        not a parallelogram, R·d·u·v would be of degree 3."""
        _, _, d, _ = self.patch_vectors(j)
        return self.rotating(j.second.body) is not None and \
            any(abs(self.num(x)) > 1e-15 for x in d)

    def patch_norm_range(self, j: Joint) -> Interval:
        """The range of l = |N(u, v)| as CuikSuite bounds it: the interval of the square,
        n0·n0 + (n1·n1)u² + (n2·n2)v² + 2(n0·n1)u + 2(n0·n2)v + 2(n1·n2)uv with u, v, u², v²,
        uv in [0, 1], then its square root (never below 0)."""
        _, _, _, (n0, n1, n2) = self.patch_vectors(j)
        f = [[self.num(x) for x in n] for n in (n0, n1, n2)]
        lo = hi = dot(f[0], f[0])
        for c in (dot(f[1], f[1]), dot(f[2], f[2]), 2 * dot(f[0], f[1]), 2 * dot(f[0], f[2]),
                  2 * dot(f[1], f[2])):
            lo, hi = lo + min(0.0, c), hi + max(0.0, c)
        return Interval(math.sqrt(max(lo, 0.0)), math.sqrt(max(hi, 0.0)))

    def patch_variables(self, j: Joint) -> None:
        unit = Interval(0.0, 1.0)
        for k in PATCH_PARAMETERS:
            name = f"{j.name}_{k}"
            given = self.given_range(name)  # a limit or bound on it: within the patch
            self.add_var(name, unit if given is None else unit.meet(given), "var",
                         self.joint_origin(j, f"patch coordinate {k} of"))
        if self.patch_needs_w(j):
            self.add_var(f"{j.name}_w", unit, "var", self.joint_origin(j, "the product w = u*v of"))
        self.add_var(f"{j.name}_l", self.patch_norm_range(j), "var",
                     self.joint_origin(j, "the norm of the normal of"))

    def patch_equations(self, j: Joint) -> None:
        """The first end on the patch, S(u, v) = c0 + u·a + v·b + uv·d in the second body's
        frame; the first body's unit normal n, scaled by l >= 0, is the patch's normal there,
        l·R1·n = R2·N(u, v) (so n points to the side a × b points to); with w, w = u·v."""
        u, v = (sympy.Symbol(f"{j.name}_{k}") for k in PATCH_PARAMETERS)
        needs_w = self.patch_needs_w(j)
        w = sympy.Symbol(f"{j.name}_w") if needs_w else u * v
        l = sympy.Symbol(f"{j.name}_l")
        a, b, d, (n0, n1, n2) = self.patch_vectors(j)
        second = self.rotating(j.second.body)
        first = self.rotating(j.first.body)

        def turn(cls, vec):
            return list(vec) if cls is None else self.rotate(cls, vec)
        p = self.coords(self.world(j.first))
        c0 = self.coords(self.world(j.second))
        ta, tb, td = turn(second, a), turn(second, b), turn(second, d)
        origin = self.joint_origin(j, "on the patch of")
        for axis, pk, ck, ak, bk, dk in zip(self.axes, p, c0, ta, tb, td):
            self.eq(pk - (ck + u * ak + v * bk + w * dk), origin, axis)
        t0, t1, t2 = turn(second, n0), turn(second, n1), turn(second, n2)
        n = turn(first, j.normal)
        origin = self.joint_origin(j, "normal of")
        for axis, nk, a0, a1, a2 in zip(self.axes, n, t0, t1, t2):
            self.eq(l * nk - (a0 + u * a1 + v * a2), origin, f"l*n{axis} = N{axis}")
        if needs_w:
            self.eq(w - u * v,
                    self.joint_origin(j, "the product w = u*v of"), f"{j.name}_w = {u}*{v}")

    def leg_range(self, j: Joint) -> Interval:
        r = self.given_range(j.name)
        a, b = self.box(self.world(j.first)), self.box(self.world(j.second))
        if a is not None and b is not None:
            reach = math.sqrt(sum(max(abs(p.hi - q.lo), abs(q.hi - p.lo)) ** 2
                                  for p, q in zip(a, b)))
            g = Interval(0.0 if j.kind == "leg" else -reach, reach)
            r = g if r is None else r.meet(g)
        if r is None:
            what = "length of leg" if j.kind == "leg" else "stroke of prismatic joint"
            raise MbslError(f"the {what} '{j.name}' has no derivable range; add 'limit {j.name} "
                            f"in [LO, HI]' or 'bound {j.name} in [LO, HI]'", j.span)
        if j.kind == "leg":
            r = r.meet(Interval(0.0, r.hi))
        return r

    # ------------------------------------------------------------ lowering
    def run(self):
        self.reduce()
        m = self.m
        self.closure_names = set(m.closures)
        self.orientation_classes()
        self.orientation()
        self.root_names = {root: self.root_variable_names(root) for root in m.roots[1:]}
        self.distance_ranges()
        self.positions()
        self.settle()
        self.floating_boxes()
        for j in m.joints:
            if j.kind == "leg" or (j.kind == "prismatic" and j.name in self.closure_names):
                self.ranges[j.name] = self.leg_range(j)
        self.emit_variables()
        self.emit_equations()
        self.emit_quantities()
        self.finish()
        self.drawing = self.drawing_geometry  # made where a picture needs it
        return self

    def orientation(self):
        """The geometry's rotations of the classes (variables, names)."""
        raise NotImplementedError

    def reduce(self):
        """The geometry's chance to lower a simpler model than the one written (self.m)."""

    def finish(self):
        """The geometry's last pass over the variables and equations made."""

    def settle(self):
        """The geometry's last choices of its rotations' form, once the positions are known."""

    def fixed_axis(self, cls: str):
        """The world axis a class turns about where it is one fixed axis, else None."""
        return None

    def root_variable_names(self, root: str) -> tuple:
        """A floating root's position variables: root_x, ..., or a named point's when the
        point sits at the root's origin and only the point is asked for."""
        names = []
        for axis in self.axes:
            name = f"{root}_{axis}"
            if f"{root}.{axis}" not in self.required:
                for p in self.m.points:
                    if p.anchor.body == root and all(c == 0 for c in p.anchor.coords) \
                            and f"{p.name}.{axis}" in self.required:
                        name = f"{p.name}_{axis}"
                        break
            names.append(name)
        return tuple(names)

    def emit_variables(self):
        for b in self.m.bodies[1:]:
            if b.name in self.root_names:
                box = self.root_box[b.name]
                for name, iv in zip(self.root_names[b.name], box):
                    self.add_var(name, iv, "var", Origin("mechanism", f"position of floating body "
                                                                      f"{b.name}", b.span))
            self.emit_rotation_variables(b)
        for j in self.m.joints:
            if j.kind in ("prismatic", "leg", "chain"):
                kind = "length" if j.kind == "leg" else "stroke"
                self.add_var(j.name, self.ranges[j.name], "var",
                             self.joint_origin(self.written(j), f"{kind} of"))
            if j.kind == "patch":
                self.patch_variables(j)
            self.emit_joint_variables(j)

    def emit_rotation_variables(self, body):
        raise NotImplementedError

    def emit_joint_variables(self, joint: Joint):
        raise NotImplementedError

    def exact_bounds(self, name: str) -> list:
        """The exact values a range of this quantity may end at: its limit's and bound's."""
        out = []
        if name in self.limits:
            out.extend(self.limits[name])
        if name in self.bounds:
            out.extend(self.bounds[name][:2])
        return out

    def check_magnitude(self, name: str, iv: Interval, span) -> None:
        """A derived range beyond MAX_RANGE (or overflowing to inf): the mechanism's
        dimensions are too large to compute with, an error rather than an overflow."""
        mag = max(abs(iv.lo), abs(iv.hi))
        if not (math.isfinite(iv.lo) and math.isfinite(iv.hi)) or mag > MAX_RANGE:
            size = "so large that it overflows" if not math.isfinite(mag) else \
                f"about {mag:.1e} across"
            raise MbslError(f"the range of '{name}' is too large: the mechanism's dimensions "
                            f"make it {size}, and derived ranges must stay within "
                            f"[-{MAX_RANGE:.0e}, {MAX_RANGE:.0e}] (a coordinate or length "
                            "is too large; change the unit)", span)

    def add_var(self, name: str, iv: Interval, kind: str, origin: Origin, key: str = ""):
        self.check_magnitude(name, iv, origin.span)
        if iv.lo > iv.hi + 1e-12:
            raise MbslError(f"the range of '{name}' is empty: its bound does not meet the "
                            f"range [{iv.lo:.6g}, {iv.hi:.6g}] the mechanism allows",
                            origin.span)
        lo, hi = _outward(iv.lo, iv.hi)
        for exact in self.exact_bounds(key or name):
            v = self.num(exact)
            if abs(v - iv.lo) <= 1e-12 * max(1.0, abs(v)):
                lo = exact
            if abs(v - iv.hi) <= 1e-12 * max(1.0, abs(v)):
                hi = exact
        self.variables.append(Variable(name, lo, hi, kind, origin))

    def unit_var(self, name: str, kind: str, origin: Origin):
        self.variables.append(Variable(name, -ONE, ONE, kind, origin))

    def eq(self, expr, origin: Origin, note: str = "", joint: Optional[Joint] = None):
        e = expand(expr)
        if joint is not None and not (e.free_symbols - set(self.values)):
            # a joint's equation in constants only: the rest of the mechanism fixes both ends
            if e == 0 or abs(self.num(e)) <= 1e-12:
                self.implied.append((joint.name, f"its equation ({note}) holds identically"))
                return
            raise MbslError(self.impossible(joint, note, e), joint.span)
        if e != 0:
            self.equations.append(Equation(e, "kinematic", origin, note=note))

    def impossible(self, j: Joint, note: str, e: sympy.Expr) -> str:
        """The message for a joint whose ends the rest of the mechanism holds apart."""
        if j.kind == "rod":
            p, q = self.coords(self.world(j.first)), self.coords(self.world(j.second))
            d = self.num(sympy.sqrt(sum((a - b) ** 2 for a, b in zip(p, q))))
            return (f"rod '{j.name}' can never be assembled: the rest of the mechanism holds its "
                    f"ends at the fixed distance {d:.6g}, not its length "
                    f"{self.num(j.length):.6g}")
        what = "coincide" if j.kind != "prismatic" else "lie on its line"
        return (f"{j.kind} joint '{j.name}' can never be assembled: the rest of the mechanism "
                f"fixes both its ends, and they do not {what} (off by {abs(self.num(e)):.6g} "
                f"in {note})")

    def emit_equations(self):
        self.emit_rotation_equations()
        for j in self.m.joints:
            if j.name in self.closure_names and j.kind in ("revolute", "spherical", "universal"):
                p, q = self.coords(self.world(j.first)), self.coords(self.world(j.second))
                origin = self.joint_origin(j, "closure of")
                for axis, a, b in zip(self.axes, p, q):
                    self.eq(a - b, origin, axis, j)
                self.close_orientation(j, origin)
            elif j.name in self.closure_names and j.kind == "prismatic":
                line = self.world(j.first).plus(self.rotating(j.first.body), j.along,
                                                sympy.Symbol(j.name))
                p, q = self.coords(line), self.coords(self.world(j.second))
                origin = self.joint_origin(j, "closure of")
                for axis, a, b in zip(self.axes, p, q):
                    self.eq(b - a, origin, axis, j)
            elif j.kind in ("leg", "rod"):
                length = sympy.Symbol(j.name) if j.kind == "leg" else j.length
                self.eq(self.distance_square(j) - length ** 2, self.distance_origin(j),
                        "distance", j)
            elif j.kind == "chain":
                self.chain_equations(j)
            elif j.kind == "patch":
                self.patch_equations(j)
            self.joint_equations(j)

    def distance_square(self, j: Joint):
        """|second end - first end|², expanded.

        c² + s² = 1 where an angle's vector is squared whole (the rotary Delta's arm:
        la²·(c² + s²) is la²): lower degree, the same zeros and rank on the configuration
        space. Not a frame's u·u = 1, u·v = 0: the real CUIK took the Gough–Stewart's
        reduced legs 10 % slower (benchmarks/README.md)."""
        p, q = self.coords(self.world(j.first)), self.coords(self.world(j.second))
        return reduce_unit_norms(expand(sum((a - b) ** 2 for a, b in zip(p, q))),
                                 self.unit_circles(), self.values)

    def emit_rotation_equations(self):
        raise NotImplementedError

    def unit_circles(self):
        """The (cos, sin) variable pairs whose c² + s² = 1 the rows of Φ imply (a circle, or
        products defining them from angles that have one)."""
        names = {v.name for v in self.variables}
        return [(sympy.Symbol(a.cos), sympy.Symbol(a.sin)) for a in self.angles
                if a.cos in names and a.sin in names]

    def written(self, j: Joint) -> Joint:
        """The joint as written, for a joint of the lowered model (reduce)."""
        return j

    def chain_delta(self, j: Joint, second: bool):
        """Where a reduced chain's one end lies from the other (an enclosure per axis of
        second end - first end, or its negative where not ``second``), or None."""
        return None

    def chain_equations(self, j: Joint):
        """The equations of a reduced revolute- or universal-prismatic-spherical chain (the
        geometry's)."""
        raise NotImplementedError

    def close_orientation(self, joint: Joint, origin: Origin):
        """The orientation part of a loop-closing joint (the geometry's)."""
        raise NotImplementedError

    def joint_equations(self, joint: Joint):
        """Equations defining a joint's own variables, where the geometry needs them."""

    # ----------------------------------------------------------- quantities
    def emit_quantities(self):
        """Every quantity's value; the required ones become variables with their equations."""
        m = self.m
        for b in m.bodies[1:]:
            self.coordinates(b.name, self.origin_of[b.name],
                             Origin("mechanism", f"position of body {b.name}", b.span))
        for p in m.points:
            self.coordinates(p.name, self.world(p.anchor),
                             Origin("mechanism", f"position of point {p.name}", p.span))
        for j in m.joints:
            if j.kind in ("prismatic", "leg", "chain"):
                self.quantities[j.name] = Quantity("distance", sympy.Symbol(j.name), (j.name,))
            if j.kind == "patch":
                for k in PATCH_PARAMETERS:
                    name = f"{j.name}_{k}"
                    self.quantities[name] = Quantity("distance", sympy.Symbol(name), (name,))
        self.orientation_quantities()

    def orientation_quantities(self):
        raise NotImplementedError

    def coordinates(self, name: str, pos: Position, origin: Origin) -> None:
        """The coordinates of a body or point: computed now where one is required or the
        position hangs from a floating root (its own variable may be one), else when first
        used (Quantity.make)."""
        names = [f"{name}.{axis}" for axis in self.axes]
        if pos.root is None and not any(n in self.required for n in names):
            for k, n in enumerate(names):
                self.quantities[n] = Quantity("coord", make=lambda k=k: self.coords(pos)[k])
            return
        for n, value, iv in zip(names, self.coords(pos), self.box(pos)):
            self.coordinate(n, value, iv, origin)

    def coordinate(self, name: str, value: sympy.Expr, iv: Interval, origin: Origin):
        var = name.replace(".", "_")
        own = {n for names in self.root_names.values() for n in names}
        if value.is_Symbol and value.name in own:
            # a floating root's own variable (perhaps named after a point at its origin);
            # not any coordinate that happens to be one symbol: a constant (a body hung at
            # ground(d, 0)), or a cosine (a point at distance 1 from a ground joint) must
            # still become P_x when asked for
            if name in self.bounds:
                lo, hi, _ = self.bounds[name]
                k = next(i for i, v in enumerate(self.variables) if v.name == value.name)
                v = self.variables[k]
                iv = Interval(max(self.num(v.lo), self.num(lo)), min(self.num(v.hi), self.num(hi)))
                if iv.lo > iv.hi:
                    raise MbslError(f"the bound on '{name}' does not meet the range the "
                                    "mechanism allows", self.bounds[name][2])
                self.check_magnitude(v.name, iv, v.origin.span)
                self.variables[k] = Variable(v.name, *_outward(iv.lo, iv.hi), v.kind, v.origin)
            self.quantities[name] = Quantity("coord", value, (value.name,))
            return
        if name not in self.required:
            self.quantities[name] = Quantity("coord", value)
            return
        if not (value.free_symbols - set(self.values)):
            raise MbslError(f"'{name}' is fixed to the ground: it is a constant, not a variable",
                            self.required[name])
        if name in self.bounds:
            lo, hi, bound_span = self.bounds[name]
            met = iv.meet(Interval(self.num(lo), self.num(hi)))
            if met.lo > met.hi + 1e-12:  # say both ranges, never the reversed meet
                self.check_magnitude(var, iv, origin.span)
                raise MbslError(f"the bound [{self.num(lo):.6g}, {self.num(hi):.6g}] on "
                                f"'{name}' does not meet the range [{iv.lo:.6g}, {iv.hi:.6g}] "
                                "the mechanism allows", bound_span,
                                [Note(f"'{name}' is derived here", origin.span)])
            iv = met
        self.add_var(var, iv, "var", origin, key=name)
        self.eq(sympy.Symbol(var) - value, origin, f"{var} = {name}")
        self.quantities[name] = Quantity("coord", sympy.Symbol(var), (var,))

    # -------------------------------------------------------------- pictures
    def drawing_geometry(self) -> dict:
        """World coordinates (expressions in the system's variables) of what a picture shows:
        each body's anchors (joint ends and named points), each joint's two ends, each
        named point."""
        at = self.draw_at
        bodies: dict[str, list] = {b.name: [] for b in self.model.bodies}
        joints = []
        for j in self.model.joints:
            ends = []
            for a in (j.first, j.second):
                p = at(a)
                ends.append(p)
                if all(p != q for _, q in bodies[a.body]):
                    bodies[a.body].append((a.point or j.name, p))
            joints.append((j.name, j.kind, ends[0], ends[1]))
        points = []
        for pt in self.model.points:
            p = at(pt.anchor)
            points.append((pt.name, pt.anchor.body, p))
            if all(p != q for _, q in bodies[pt.anchor.body]):
                bodies[pt.anchor.body].append((pt.name, p))
        # prismatic joints: the unit direction, turned by the first body's rotation
        directions = {j.name: self.draw_turn(j.first.body, j.along)
                      for j in self.model.joints if j.kind == "prismatic"}
        if self.dim == 3:  # spatial revolute joints: the axis, turned likewise
            for j in self.model.joints:
                if j.kind == "revolute":
                    directions[j.name] = self.draw_turn(j.first.body,
                                                        list(j.axis or (ZERO, ZERO, ONE)))
        return {"bodies": bodies, "joints": joints, "points": points, "directions": directions,
                "dim": self.dim}

    def draw_at(self, anchor) -> tuple:
        """World coordinates of a joint end or point of the model as written, for pictures."""
        return self.coords(self.world(anchor))

    def draw_turn(self, body: str, vec) -> tuple:
        """A vector of a body's frame (of the model as written) in world axes, for pictures."""
        zero = tuple(ZERO for _ in self.axes)
        return self.coords(Position(zero, None, {(self.rotating(body), None): list(vec)}))


def cross(p, q) -> list:
    return [p[1] * q[2] - p[2] * q[1], p[2] * q[0] - p[0] * q[2], p[0] * q[1] - p[1] * q[0]]


def dot(p, q):
    return sum(a * b for a, b in zip(p, q))


def exact_coords(coords) -> tuple:
    """Coordinates given as numbers (a shape's points) as SymPy floats, exact ones kept."""
    return tuple(sympy.Float(c, 17) if not isinstance(c, sympy.Basic) else c for c in coords)


def _end_text(a) -> str:
    if a.point:
        return a.point
    return f"{a.body}({', '.join(sympy.sstr(c) for c in a.coords)})"


def _product(p: Interval, q: Interval) -> Interval:
    ends = [p.lo * q.lo, p.lo * q.hi, p.hi * q.lo, p.hi * q.hi]
    return Interval(min(ends), max(ends))


def _scale(k: Interval, f: float) -> Interval:
    a, b = k.lo * f, k.hi * f
    return Interval(min(a, b), max(a, b))


#: The largest magnitude a derived range may reach: the bounds are squared and summed in
#: the equations' numeric checks, which overflow a float near 1e154.
MAX_RANGE = 1e100


def _outward(lo: float, hi: float) -> tuple[sympy.Expr, sympy.Expr]:
    """Exact bounds for a derived range: integers stay integers, others rounded outward to
    12 significant digits (the range encloses the set; CUIK reads decimals)."""
    def clean(v: float, up: bool) -> sympy.Expr:
        r = round(v)
        if abs(v - r) < 1e-12:
            return sympy.Integer(r)
        digits = 12 - int(math.floor(math.log10(abs(v)))) - 1
        scale = 10 ** digits
        near = round(v * scale)
        if abs(v * scale - near) < 1e-3:
            # a 12-digit decimal up to rounding noise (4.8999999999999995 is 4.9): itself
            return sympy.Rational(near, scale)
        q = math.ceil(v * scale) if up else math.floor(v * scale)
        return sympy.Rational(q, scale)
    return clean(lo, False), clean(hi, True)
