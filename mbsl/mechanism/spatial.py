"""The spatial geometry: rotations as orthonormal frames, joints without redundant rows.

A class of bodies (those joined by prismatic joints share one orientation)
has a rotation R = [u v w], its frame's axes in world coordinates, nine
variables ``B_ux … B_wz`` named after the class's first body B:

- **free** (a floating body, or a body hung from its parent by a spherical
  joint): u·u = 1, v·v = 1, u·v = 0 and w = u × v. Six equations for nine
  variables: exactly SO(3) (w = u × v makes det R = +1; never RᵀR = I with
  det R = 1, never nine equations for three freedoms);
- **through a revolute joint** J with axis a (in the first body's frame):
  R₂ = R₁·Rot(a, J), written out as expressions (a *layer* frame: no variables,
  no equations, J's circle). Where the parent itself turns about a parallel
  axis, the child joins its layer: R₂ = R(anchor)·Rot(a, φ₂) with φ₂ the
  child's own angle about the common axis (its circle), J = φ₂ − φ₁ a
  difference; or, where J must be a variable, φ₂ defined from φ₁ and J by two
  product equations. A layer frame of degree 2 is written as nine variables
  with nine defining equations of degree 2 where a product would multiply it
  again (``need_low``), except for a new layer turned from it where its
  entries are single products (the PUMA's forearm): that layer takes the
  variables, defined by equations of degree 3;
- **through a universal joint** J with axes A1 (first body) and A2 (second):
  R₂ = R₁·Rot(A1, J_1)·Rot(A2, J_2), through the joint's cross frame M =
  R₁·Rot(A1, J_1) (nine more variables, ``J_ux … J_wz``) so no equation has a
  degree above 2;
- **fixed** for the ground and translating bodies: the identity.

A joint that closes a loop adds exactly the constraints it imposes: the
positions of its ends (3), and for a universal joint (R₁A1)·(R₂A2) = 0 (4 in
all); for a revolute joint (R₁b)·(R₂a) = 0 and (R₁c)·(R₂a) = 0 with b, c ⟂ a
(5), which leave R₂a = ±R₁a, and a variable d = (R₁a)·(R₂a) with range
[0, 2] that excludes the flipped axis. The spanning tree takes prismatic,
revolute and universal joints before spherical ones, so loops close at
spherical joints where they can.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional

import sympy

from ..algebra import expand
from ..errors import Diagnostic, MbslError, Note
from ..ir import Angle, Origin, Variable
from .lowering import ONE, ZERO, Interval, Lowering, Quantity, cross, dot, exact_coords
from .model import DIRECTIONS, Joint, Model, spanning_tree, unit_vector

FRAME = ("u", "v", "w")
# DIRECTIONS (model.py): the frame axes u, v, w as quantities


def rotation(axis, c, s):
    """Rot(axis, θ) as a SymPy matrix in c = cos θ, s = sin θ (axis a unit vector)."""
    a = sympy.Matrix(axis)
    cross = sympy.Matrix([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return c * sympy.eye(3) + s * cross + (1 - c) * (a * a.T)


@dataclass
class Frame:
    """The rotation of a class: its axes' variable names, or None where they are expressions.

    A ``layer`` frame is R = R(anchor)·Rot(axis, φ): the class turns through revolute
    joints with parallel axes (one, or a chain of them) from its anchor, a class whose
    rotation has degree at most 1 (fixed, or variables, or turned from a fixed one). φ is
    one angle: the joint's own when one joint turns the class from the anchor; the class's
    absolute angle about the axis when it follows a chain of parallel axes (as the planar
    lowering writes a planar chain)."""

    kind: str  # "fixed", "free", "attached", "layer" or "universal"
    names: Optional[tuple[tuple[str, str, str], ...]] = None  # (u, v, w), each (x, y, z)
    joint: Optional[str] = None
    parent: Optional[str] = None  # the class it turns from
    sign: int = 1  # +1: the class is the joint's second body
    origin: Optional[Origin] = None

    exprs: Optional[list] = None  # the axes as expressions (a layer frame's value)
    anchor: Optional[str] = None  # layer: the class it turns from, about one axis
    axis: Optional[tuple] = None  # layer: the axis, in the anchor's frame
    phi: Optional[sympy.Expr] = None  # layer: φ as a combination of IR angle symbols
    cs: Optional[tuple] = None  # layer: (cos φ, sin φ) in the system's variables
    degree: int = 1  # the degree of its axes' entries in the system's variables
    implicit: Optional[int] = None  # free: the third axis, dropped (finish), as p x q
    # a defined frame's axes that no other equation uses, dropped (finish): axis -> its
    # value, the right-hand sides of the equations that defined its variables
    dropped: dict = field(default_factory=dict)
    # a free frame's third-axis entries that nothing uses, dropped alone (finish) where
    # another entry of the axis is used: (axis, entry) -> its value, from p x q
    entries: dict = field(default_factory=dict)

    def kept(self, k: int) -> bool:
        """Whether axis k is variables of the system (not dropped by finish)."""
        return k != self.implicit and k not in self.dropped

    def columns(self):
        if self.names is not None:
            cols = [[sympy.Symbol(n) for n in axis] for axis in self.names]
            if self.implicit is not None:
                r = self.implicit
                cols[r] = [expand(e) for e in cross(cols[(r + 1) % 3], cols[(r + 2) % 3])]
            for k, value in self.dropped.items():
                cols[k] = list(value)
            for (k, i), value in self.entries.items():
                cols[k][i] = value
            return cols
        if self.exprs is not None:
            return self.exprs
        return [[ONE if i == k else ZERO for i in range(3)] for k in range(3)]


@dataclass(frozen=True)
class Chain:
    """A revolute- or universal-prismatic-spherical chain lowered without its two middle
    bodies.

    The revolute joint ``r`` turns body ``leg`` about ``axis`` (the same vector in the base
    body's frame and the leg's) through the base's end A; the prismatic joint ``p`` slides
    ``rod`` along the leg (rod and leg share a frame R); the spherical joint ``b`` joins the
    rod to the platform's end B. Then B - A = R (k + p d) with k and d constant vectors of
    the leg's frame, R = R(base) Rot(axis, θ) for some θ: the component along the axis and
    the length are those of m = k + p d, and nothing else constrains B (two equations, no
    angle). θ is determined where m has a part across the axis, which ``reduce`` checks
    over the stroke's whole range.

    Where ``r`` is a universal joint, R = R(base) Rot(axis, a) Rot(inner, b) with ``axis``
    its axis on the base's side and ``inner`` the one on the leg's (perpendicular at a = b
    = 0). With m ⟂ inner for every stroke, Rot(inner, b) m sweeps the great circle of
    radius |m| through the axis, and turning that about the axis the whole sphere: the
    length of m is all that constrains B (one equation). Each B - A is reached by two
    pairs (a, b) and (a + π, π - b), the leg turned half a turn about itself, with the
    same rank conditions (the map from the angles to the direction is a local
    diffeomorphism there); not where B - A is along R(base)·axis, the joint's lock, where
    a is free and the leg can spin about itself: ``reduce`` lowers the chain only where
    the bounds keep B - A off that line and m(p) off 0."""

    joint: Joint  # the joint of the lowered model: kind "chain", base end -- platform end
    r: Joint
    p: Joint
    b: Joint
    leg: str
    rod: str
    axis: tuple  # in the base's (and the leg's) frame
    k: tuple  # in the leg's frame
    d: tuple  # the unit slide of the rod's end along the leg, in the leg's frame
    leg_end: tuple  # the revolute's end on the leg, leg frame
    rod_end: tuple  # the spherical's end on the rod, rod frame
    inner: tuple = ()  # a universal r: its axis on the leg's side, in the leg's frame


def _frame_names(prefix: str):
    return tuple(tuple(f"{prefix}_{a}{x}" for x in "xyz") for a in FRAME)


class SpatialLowering(Lowering):
    """The spatial geometry: one frame per orientation class."""

    # --------------------------------------------------- reduced chains
    def reduce(self):
        """Lower a revolute-prismatic-spherical leg (ground or any body, revolute, a leg
        body, prismatic, a rod body, spherical, the platform) without its middle bodies,
        where nothing else needs them: the leg and the rod carry no other joint and no
        named point, and no role, bound, section, eq or limit names them, the revolute
        joint or the spherical one (the prismatic stroke stays a variable). Its two
        equations (Chain) replace the leg's frame, the revolute's angle and its circle and
        the spherical joint's three closure equations: the same configurations, projected
        (θ is a function of the others), with the same rank conditions w.r.t. the rest.
        Likewise a universal-prismatic-spherical leg from the ground (the 6-UPS's), its one
        equation |B - A| = |m| where m stays across the universal's leg-side axis and the
        bounds keep the joint from its lock (Chain)."""
        self.chains: dict[str, Chain] = {}
        self.removed: dict[str, Chain] = {}  # leg and rod bodies -> their chain
        # universal-prismatic-spherical legs kept whole only for their joint's lock:
        # (the leg's joints, the universal, the platform's body, {axis: the platform's
        # bound that would keep the lock out of reach})
        self.locked: list[tuple] = []
        m = self.m
        named = set(self.mentioned) | {k.split(".")[0] for k in self.required}
        pointed = {p.anchor.body for p in m.points}
        at: dict[str, list] = {}
        for j in m.joints:
            for b in j.bodies:
                at.setdefault(b, []).append(j)
        for p in m.joints:
            if p.kind != "prismatic":
                continue
            for leg, rod in ((p.first.body, p.second.body), (p.second.body, p.first.body)):
                chain = self._chain(p, leg, rod, at, named, pointed)
                if chain is not None:
                    self.chains[p.name] = chain
                    self.removed[leg] = self.removed[rod] = chain
                    break
        self._note_locked_legs()
        if not self.chains:
            return
        gone = {n for c in self.chains.values() for n in (c.r.name, c.b.name)}
        joints = [self.chains[j.name].joint if j.name in self.chains else j
                  for j in m.joints if j.name not in gone]
        bodies = tuple(b for b in m.bodies if b.name not in self.removed)
        tree, roots, closures = spanning_tree(m.geometry, {b.name: b for b in bodies},
                                              {j.name: j for j in joints})
        self.m = Model(m.geometry, m.span, bodies, m.points, tuple(joints), tuple(tree),
                       tuple(roots), tuple(closures))

    def _chain(self, p: Joint, leg: str, rod: str, at: dict, named: set, pointed: set):
        m = self.m
        if leg == "ground" or rod == "ground" or {leg, rod} & (named | pointed):
            return None
        if m.body(leg).translating or m.body(rod).translating:
            return None
        others = [j for j in at[leg] if j is not p], [j for j in at[rod] if j is not p]
        if len(others[0]) != 1 or len(others[1]) != 1:
            return None
        r, b = others[0][0], others[1][0]
        if r.kind not in ("revolute", "universal") or b.kind != "spherical" \
                or r.names is not None \
                or {r.name, f"{r.name}_1", f"{r.name}_2", b.name} & named:
            return None
        base, leg_end = (r.first, r.second.coords) if r.second.body == leg else \
            (r.second, r.first.coords)
        plat, rod_end = (b.second, b.first.coords) if b.first.body == rod else \
            (b.first, b.second.coords)
        if base.body in (leg, rod) or plat.body in (leg, rod) or base.body == plat.body:
            return None
        stroke = self.given_range(p.name)
        if stroke is None:
            return None
        if p.first.body == leg:
            slide_from, slide_to, d = p.first.coords, p.second.coords, tuple(p.along)
        else:  # the leg's end is at the rod's plus p·d: the rod's is at the leg's minus it
            slide_from, slide_to, d = p.second.coords, p.first.coords, \
                tuple(-c for c in p.along)
        k = tuple(expand(a - b + c - e) for a, b, c, e in zip(slide_from, leg_end, rod_end,
                                                            slide_to))
        if r.kind == "universal":
            return self._universal_chain(p, r, b, leg, rod, base, plat, k, d, stroke,
                                         leg_end, rod_end)
        axis = tuple(r.axis or (ZERO, ZERO, ONE))
        # m(p) = k + p d must have a part across the axis for every stroke in the range
        an, kn, dn = ([self.num(x) for x in v] for v in (axis, k, d))
        kp = [x - sum(u * w for u, w in zip(kn, an)) * a for x, a in zip(kn, an)]
        dp = [x - sum(u * w for u, w in zip(dn, an)) * a for x, a in zip(dn, an)]
        if _least_square(kp, dp, stroke) < 1e-12:
            return None
        origin_joint = Joint(p.name, "chain", base, plat, p.span, p.text, along=d, axis=axis)
        return Chain(origin_joint, r, p, b, leg, rod, axis, k, d, leg_end, rod_end)

    def _universal_chain(self, p, r, b, leg, rod, base, plat, k, d, stroke, leg_end,
                         rod_end):
        """A universal-prismatic-spherical chain (Chain), or None where its one equation
        would not be exactly the leg: the base is not the ground, m(p) = k + p d has a part
        along the universal's leg-side axis or vanishes in the stroke's range, or the
        platform's bounds let B - A reach the line of the base-side axis (the lock)."""
        if base.body != "ground":
            return None
        a1, a2 = (tuple(a) for a in r.axes)
        # R(leg) = Rot(A1, J1)·Rot(A2, J2) from the ground where the ground is r's first
        # body, else Rot(A2, -J2)·Rot(A1, -J1): the base-side axis first
        outer, inner = (a1, a2) if r.first.body == base.body else (a2, a1)
        on, inn, kn, dn = ([self.num(x) for x in v] for v in (outer, inner, k, d))
        if abs(dot(kn, inn)) > 1e-12 or abs(dot(dn, inn)) > 1e-12:
            return None
        if _least_square(kn, dn, stroke) < 1e-12:
            return None
        # the lock: B - A = λ·axis. Where the axis has no part along a world axis and the
        # platform's bounds keep B's coordinate on it away from A's, B - A is off the line
        box = [self.given_range(f"{plat.body}.{x}") for x in self.axes]
        reach = math.sqrt(sum(self.num(c) ** 2 for c in plat.coords))
        at = [self.num(c) for c in base.coords]
        if not any(abs(on[i]) < 1e-12 and box[i] is not None
                   and (box[i].lo - reach - at[i] > 1e-9 or box[i].hi + reach - at[i] < -1e-9)
                   for i in range(3)):
            self.locked.append((f"{r.name}-{p.name}-{b.name}", r, plat.body, {
                self.axes[i]: (at[i] + reach, at[i] - reach) for i in range(3)
                if abs(on[i]) < 1e-12}))
            return None
        origin_joint = Joint(p.name, "chain", base, plat, p.span, p.text, along=d,
                             axis=outer)
        return Chain(origin_joint, r, p, b, leg, rod, outer, k, d, leg_end, rod_end,
                     inner=inner)

    def _note_locked_legs(self):
        """One note for the universal-prismatic-spherical legs that keep their joints'
        angles only because the bounds let a leg reach its universal's lock: which, and a
        bound within the present ones that would lower them as their lengths."""
        if not self.locked:
            return
        names = [n for n, *_ in self.locked]
        hints = []
        for body in sorted({body for _, _, body, _ in self.locked}):
            wanted: dict = {}
            for _, _, b, need in self.locked:
                if b == body:
                    for axis, (above, below) in need.items():
                        lo, hi = wanted.get(axis, (-math.inf, math.inf))
                        wanted[axis] = (max(lo, above), min(hi, below))
            for axis, (above, below) in sorted(wanted.items()):
                now = self.given_range(f"{body}.{axis}")
                if now is None:
                    continue
                if now.hi > above:  # room above: z >= 0.7 for the 6-UPS
                    hints.append(f"'{body}.{axis}' above {above:.6g}")
                if now.lo < below:
                    hints.append(f"'{body}.{axis}' below {below:.6g}")
        many = len(names) > 1
        self.notes.append(Diagnostic(
            "note", f"the leg{'s' if many else ''} {', '.join(names)} (universal, prismatic, "
            f"spherical) keep{'' if many else 's'} {'their' if many else 'its'} universal "
            f"joint{'s' if many else ''}' angles and frame{'s' if many else ''}: the bounds let "
            "a leg lie along its joint's axis on the ground's side, where the joint locks and the leg can "
            "spin about itself. "
            + (f"A bound that keeps the leg{'s' if many else ''} off that line ("
               + " or ".join(hints) + f") lowers {'each' if many else 'it'} as its length "
               "alone, with far fewer variables (docs/mechanisms.md)" if hints else
               "A bound on the platform's position that keeps every leg off that line "
               "lowers each as its length alone (docs/mechanisms.md)"),
            self.locked[0][1].span))

    def finish(self):
        """A free frame's third axis (w = u x v) that no other equation uses, and no role,
        eq or section can: its three variables and three equations go, and the axis is
        u x v wherever a value needs it (a picture). The other equations are in u and v
        alone, so the configurations are the same, projected, with the same rank
        conditions (w's rows had multipliers that had to vanish)."""
        posed = self.posed_classes()
        turned = {self.class_of.get(k.split(".")[0]) for k in self.required
                  if k.partition(".")[2] in ("orientation",) + DIRECTIONS}
        for rep, f in self.frames.items():
            if f.kind != "free" or f.names is None or rep in posed or rep in turned:
                continue
            p, q = self.free_pair(rep)
            r = 3 - p - q
            third = {sympy.Symbol(n) for n in f.names[r]}
            own = [k for k, e in enumerate(self.equations)
                   if e.origin is f.origin and e.expr.free_symbols & third]
            if len(own) != 3 or any(len(self.equations[k].expr.free_symbols & third) != 1
                                    for k in own):
                continue
            # the entries of the axis that no other equation, and no eq or limit, uses
            # (a point on the platform's normal uses only w's z: the 3-RPS's tilt bound)
            used = {s for k, e in enumerate(self.equations) if k not in own
                    for s in e.expr.free_symbols & third}
            free = {s for s in third - used if not self._mentioned_use({s})}
            if not free:
                continue
            cross_r = cross(*(f.columns()[(r + k) % 3] for k in (1, 2)))
            if free == third:
                f.implicit = r
            else:
                for i, n in enumerate(f.names[r]):
                    if sympy.Symbol(n) in free:
                        f.entries[(r, i)] = expand(cross_r[i])
            value = {sympy.Symbol(n): expand(e) for n, e in zip(f.names[r], cross_r)
                     if sympy.Symbol(n) in free}
            self._drop_axis([k for k in own if self.equations[k].expr.free_symbols & free],
                            value)
        # a defined frame's axis (a universal's or a layer's frame: each entry its own
        # equation, v = value) that no other equation uses: its three variables and
        # equations go, and the axis is its value wherever one needs it (a picture, a
        # position). Each dropped variable is a function of the others, used nowhere
        # else: the configurations are the same, projected, and the rank conditions too
        # (its row's multiplier had to vanish). The 6-UPS's legs use only their w axis.
        for rep, f in self.frames.items():
            if f.kind == "free" or f.names is None or rep in posed or rep in turned:
                continue
            for k, axis in enumerate(f.names):
                syms = [sympy.Symbol(n) for n in axis]
                column = set(syms)
                if self._mentioned_use(column):
                    continue
                own: dict = {}
                for i, e in enumerate(self.equations):
                    hit = e.expr.free_symbols & column
                    if not hit:
                        continue
                    sym = next(iter(hit))
                    rest = e.expr - sym
                    if len(hit) != 1 or e.origin is not f.origin or sym in own \
                            or sym in rest.free_symbols:
                        own = {}
                        break
                    own[sym] = (i, -rest)
                if len(own) != 3:
                    continue
                f.dropped[k] = [expand(own[sym][1]) for sym in syms]
                self._drop_axis([i for i, _ in own.values()],
                                {sym: value for sym, (_, value) in own.items()})

    def _mentioned_use(self, symbols: set) -> bool:
        """Whether an eq or limit statement's coordinates (of a point or body it names,
        lowered after the mechanism, from the quantities) need one of ``symbols``."""
        return any(self.quantities[f"{n}.{x}"].expr.free_symbols & symbols
                   for n in self.mentioned for x in self.axes
                   if f"{n}.{x}" in self.quantities)

    def _drop_axis(self, rows, value: dict):
        """Remove the equations ``rows`` and the variables ``value`` maps to their values,
        which then stand in every quantity for them."""
        dropped = set(value)
        names = {s.name for s in dropped}
        rows = set(rows)
        self.equations = [e for k, e in enumerate(self.equations) if k not in rows]
        self.variables = [v for v in self.variables if v.name not in names]
        for key, qty in list(self.quantities.items()):
            e = qty._expr
            if e is not None and getattr(e, "free_symbols", set()) & dropped:
                self.quantities[key] = Quantity(qty.kind, e.xreplace(value), tuple(
                    n for n in qty.variables if n not in names))
            elif qty.variables and set(qty.variables) & names:
                self.quantities[key] = Quantity(qty.kind, qty._expr, tuple(
                    n for n in qty.variables if n not in names), qty.make)
        self._term_cache.clear()
        self._coords_cache.clear()

    def written(self, j: Joint) -> Joint:
        chain = getattr(self, "chains", {}).get(j.name)
        return j if chain is None or j.kind != "chain" else chain.p

    def _slide(self, chain: Chain):
        p = sympy.Symbol(chain.p.name)
        return [kx + p * dx for kx, dx in zip(chain.k, chain.d)]

    def chain_equations(self, j: Joint):
        chain = self.chains[j.name]
        a = self.coords(self.world(j.first))
        b = self.coords(self.world(j.second))
        diff = [q - p for p, q in zip(a, b)]
        m = self._slide(chain)
        legs = f"leg {chain.r.name}-{chain.p.name}-{chain.b.name}"
        if chain.inner:
            origin = Origin("mechanism", f"{legs} (universal, prismatic, spherical): its "
                                         "length", chain.p.span)
            # as a leg joint's distance (distance_square): what CUIK was measured fastest on
            self.eq(self.distance_square(j) - expand(dot(m, m)), origin, "length")
            return
        origin = Origin("mechanism", f"{legs} (revolute, prismatic, spherical): its end's "
                                     "height along the revolute axis and its length",
                        chain.p.span)
        axis = self.turn(j.first.body, list(chain.axis))
        self.eq(dot(diff, axis) - dot(m, chain.axis), origin, "along the axis")
        self.eq(self.squared_norm(j.second, j.first) - dot(m, m), origin, "length")

    def squared_norm(self, end, start):
        """|world(end) - world(start)|², with |R v|² = |v|² for each frame term of the
        difference (a rotation keeps lengths): no squares of a frame's axes where the
        difference has one rotated vector, as a platform point's offset from its centre."""
        pe, ps = self.world(end), self.world(start)
        terms: dict = {}
        for pos, sign in ((pe, 1), (ps, -1)):
            for key, vec in pos.terms.items():
                cur = terms.get(key, [ZERO] * 3)
                terms[key] = [c + sign * v for c, v in zip(cur, vec)]
        base = [b - a for a, b in zip(ps.base, pe.base)]
        fixed = [ZERO] * 3
        turned = []
        for (cls, scale), vec in terms.items():
            if all(v == 0 for v in vec):
                continue
            k = scale if scale is not None else ONE
            if cls is None:
                fixed = [f + k * v for f, v in zip(fixed, vec)]
            else:
                turned.append((k, cls, vec))
        c = [b + f for b, f in zip(base, fixed)]
        out = dot(c, c)
        rotated = [[k * x for x in self.rotate(cls, vec)] for k, cls, vec in turned]
        for i, (k, cls, vec) in enumerate(turned):
            out += k ** 2 * dot(vec, vec) + 2 * dot(c, rotated[i])
            for other in rotated[i + 1:]:
                out += 2 * dot(rotated[i], other)
        return out

    def chain_delta(self, j: Joint, second: bool):
        """B - A = R(base) Rot(axis, θ) m(p): where the base keeps a fixed orientation, its
        part along the axis is m·axis and the rest a vector across it of length |m⊥| at most
        (an enclosure per axis); else (a turning base, or a universal's leg) a ball of
        radius |m|."""
        chain = self.chains[j.name]
        stroke = self.ranges.get(j.name) or self.given_range(j.name)
        an = [self.num(x) for x in chain.axis]
        ends = []
        for t in (stroke.lo, stroke.hi):
            mv = [self.num(kx) + t * self.num(dx) for kx, dx in zip(chain.k, chain.d)]
            along = sum(x * y for x, y in zip(mv, an))
            ends.append((along, math.sqrt(sum(x * x for x in mv)),
                         math.sqrt(max(0.0, sum(x * x for x in mv) - along * along))))
        if self.class_of[j.first.body] in self.fixed and not chain.inner:
            lo, hi = min(e[0] for e in ends), max(e[0] for e in ends)
            across = max(e[2] for e in ends)
            out = []
            for ai in an:
                part = Interval(min(lo * ai, hi * ai), max(lo * ai, hi * ai))
                out.append(part.widen(across * math.sqrt(max(0.0, 1 - ai * ai))))
        else:
            reach = max(e[1] for e in ends)
            out = [Interval(-reach, reach) for _ in range(3)]
        if not second:
            out = [Interval(-i.hi, -i.lo) for i in out]
        return tuple(out)

    def leg_columns(self, chain: Chain):
        """The leg's (and the rod's) frame as expressions in the system's variables, for
        pictures: R(base)·Rot(axis, θ) with θ's cosine and sine from B - A (rational in the
        stroke: over |m⊥|², which reduce checked is never 0)."""
        j = chain.joint
        a = self.coords(self.world(j.first))
        b = self.coords(self.world(j.second))
        cols = self.columns(j.first.body)
        w = [dot(col, [q - p for p, q in zip(a, b)]) for col in cols]  # R(base)ᵀ (B - A)
        axis = list(chain.axis)
        m = self._slide(chain)
        if chain.inner:
            return self._universal_columns(chain, cols, w, m)
        m_across = [x - dot(m, axis) * ax for x, ax in zip(m, axis)]
        w_across = [x - dot(w, axis) * ax for x, ax in zip(w, axis)]
        n2 = dot(m_across, m_across)
        c = dot(w_across, m_across) / n2
        s = dot(axis, cross(m_across, w_across)) / n2
        return turned_columns(cols, rotation(axis, c, s))

    def _universal_columns(self, chain: Chain, cols, w, m):
        """R(base)·Rot(o, a)·Rot(n, b) turning m onto w = R(base)ᵀ(B - A), o the base-side
        axis and n the leg-side one: of the two pairs (a, b), the one with σ > 0 below.
        With m̂ = m/|m| ⟂ n, Rot(n, b) m̂ = cos b m̂ + sin b n × m̂, whose part along
        o must be ŵ's, γ = o·ŵ: with α = o·m̂, β = o·(n × m̂) (α² + β² = 1), cos b = αγ - βσ
        and sin b = βγ + ασ for σ = √(1 - γ²), nonzero off the lock (reduce). Then a turns
        the parts across o, both of length σ, onto each other."""
        o, n = list(chain.axis), list(chain.inner)
        size = sympy.sqrt(dot(m, m))
        mh = [x / size for x in m]
        wh = [x / sympy.sqrt(dot(w, w)) for x in w]
        nm = cross(n, mh)
        alpha, beta, gamma = dot(o, mh), dot(o, nm), dot(o, wh)
        sigma = sympy.sqrt(1 - gamma ** 2)
        cb, sb = alpha * gamma - beta * sigma, beta * gamma + alpha * sigma
        v = [cb * x + sb * y for x, y in zip(mh, nm)]
        v_across = [x - gamma * ax for x, ax in zip(v, o)]
        w_across = [x - gamma * ax for x, ax in zip(wh, o)]
        ca = dot(v_across, w_across) / sigma ** 2
        sa = dot(o, cross(v_across, w_across)) / sigma ** 2
        return turned_columns(cols, rotation(o, ca, sa) * rotation(n, cb, sb))

    def _removed_point(self, body: str, coords) -> tuple:
        chain = self.removed[body]
        j = chain.joint
        cols = self.leg_columns(chain)
        turn = lambda v: [sum(v[k] * cols[k][i] for k in range(3)) for i in range(3)]  # noqa: E731
        if body == chain.leg:
            at, ref = self.coords(self.world(j.first)), chain.leg_end
        else:
            at, ref = self.coords(self.world(j.second)), chain.rod_end
        return tuple(x + t for x, t in zip(at, turn([c - r for c, r in zip(coords, ref)])))

    def draw_at(self, anchor) -> tuple:
        if anchor.body in getattr(self, "removed", {}):
            return self._removed_point(anchor.body, anchor.coords)
        return super().draw_at(anchor)

    def draw_turn(self, body: str, vec) -> tuple:
        if body in getattr(self, "removed", {}):
            cols = self.leg_columns(self.removed[body])
            return tuple(sum(vec[k] * cols[k][i] for k in range(3)) for i in range(3))
        return super().draw_turn(body, vec)

    def locate(self, body: str, coords) -> tuple:
        if body in getattr(self, "removed", {}):
            return self._removed_point(body, exact_coords(coords))
        return super().locate(body, coords)

    def orientation(self):
        m = self.m
        self.frames: dict[str, Frame] = {}
        self.joint_angles: dict[str, tuple[str, ...]] = {}  # joint -> its IR angles' names
        self.cross_frames: dict[str, tuple] = {}  # universal joint -> M's names
        self.defined_angles: list[Joint] = []  # closure revolute joints with variables
        self.layer_joint: dict[str, sympy.Expr] = {}  # a joint between two bodies of one
        #   layer, its angle no variable: the difference of their angles
        self.layer_defined: dict[str, tuple] = {}  # class -> (joint, parent, σ): its angle
        #   defined from the joint's, φ = φ(parent) + σ·J
        self.layer_angle: dict[str, Angle] = {}  # class -> its own angle in a layer
        self.layers: list[str] = []  # the layer classes, parent first
        self.layer_of_joint: dict[str, str] = {}  # joint -> the class whose layer angle it
        #   turns
        for b in m.bodies:
            rep = self.class_of[b.name]
            if rep in self.frames:
                continue
            if rep in self.fixed:
                self.frames[rep] = Frame("fixed", degree=0)
            else:
                self.frames[rep] = Frame("free", _frame_names(rep), origin=Origin(
                    "mechanism", f"rotation of body {rep}", m.body(rep).span))
        posed = self.posed_classes()
        self.attached: set[str] = set()  # tree joints written as closures (see attach)
        for edge in m.tree:
            j = m.joint(edge.joint)
            child, parent = self.class_of[edge.child], self.class_of[edge.parent]
            if j.kind not in ("revolute", "universal") or child == parent:
                continue
            if child in self.fixed:
                raise MbslError(f"{j.kind} joint '{j.name}' turns body '{edge.child}', which "
                                "keeps the world's orientation (a translating body or one "
                                "joined to the ground by prismatic joints): a spatial "
                                f"{j.kind} joint needs a body free to turn", j.span)
            sign = 1 if edge.child == j.second.body else -1
            origin = Origin("mechanism", f"rotation of body {child} through {j.kind} {j.name}",
                            j.span)
            if child in posed:
                self.attach(j, child, parent, sign)
                continue
            if j.kind == "revolute":
                self.turn_revolute(j, child, parent, sign, origin)
            else:
                self.frames[child] = Frame(j.kind, _frame_names(child), j.name, parent, sign,
                                           origin)
                self.add_angle(j, f"{j.name}_1", None)
                self.add_angle(j, f"{j.name}_2", None)
                self.joint_angles[j.name] = (f"{j.name}_1", f"{j.name}_2")
                # the cross frame M = R1·Rot(A1, J_1): variables, unless R1 is fixed (then
                # M is linear in J_1's cosine and sine)
                self.cross_frames[j.name] = None if parent in self.fixed else \
                    _frame_names(j.name)
                self.need_low(parent)
        for j in m.joints:
            if j.name in self.joint_angles or j.name in self.layer_joint \
                    or j.kind not in ("revolute", "universal"):
                continue
            a, b = self.class_of[j.first.body], self.class_of[j.second.body]
            wanted = [n for n in (j.name, f"{j.name}_1", f"{j.name}_2") if n in self.required]
            if a == b:
                raise MbslError(f"{j.kind} joint '{j.name}' joins two bodies that keep one "
                                "orientation (through prismatic joints): it cannot turn", j.span)
            if j.kind == "universal" and wanted:
                raise MbslError(f"the angles of universal joint '{j.name}' are not variables: "
                                "it closes a loop; name the angles of a joint of the tree "
                                "instead", self.required[wanted[0]],
                                [Note("the joint is declared here", j.span)])
            if j.kind == "revolute" and (wanted or j.names is not None):
                cos, sin = j.names or (f"c_{j.name}", f"s_{j.name}")
                self.angles.append(Angle(j.name, cos, sin, self.joint_origin(j, "angle of"),
                                         defined=True))
                self.joint_angles[j.name] = (j.name,)
                self.defined_angles.append(j)

    def turn_revolute(self, j: Joint, child: str, parent: str, sign: int, origin: Origin):
        """The frame of a class turned by a revolute tree joint: R(parent)·Rot(a, ±J).

        If the parent turns about an axis parallel to J's (a chain of parallel axes, as an
        arm's shoulder and elbow), the child joins the parent's layer: R(anchor)·Rot(a, φ)
        with φ its own angle about that axis (one variable pair and its circle), or, where
        J's angle must be a variable, φ = φ(parent) ± J defined from it (two equations, no
        circle). Else the child starts a layer of its own from the parent, whose rotation
        then must have degree 1 (a frame of variables, or one turned from a fixed frame)."""
        axis = tuple(j.axis or (ZERO, ZERO, ONE))
        pf = self.frames[parent]
        eps = _parallel(axis, pf.axis) if pf.kind == "layer" else 0
        if eps:
            sigma = eps * sign
            anchor, layer_axis = pf.anchor, pf.axis
            cos, sin = f"c_{child}", f"s_{child}"
            if j.name in self.required or j.names is not None:
                self.add_angle(j, j.name, j.names)
                self.joint_angles[j.name] = (j.name,)
                turn = f"+ {j.name}" if sigma > 0 else f"- {j.name}"
                angle = Angle(child, cos, sin, Origin(
                    "mechanism", f"angle of body {child} through revolute {j.name}: "
                                 f"angle({child}) = angle({parent}) {turn}", j.span),
                    defined=True)
                phi = pf.phi + sigma * sympy.Symbol(j.name)
                self.layer_defined[child] = (j.name, parent, sigma)
            else:
                angle = Angle(child, cos, sin, Origin(
                    "mechanism", f"angle of body {child} about the axis of revolute {j.name}, "
                                 f"parallel to revolute {pf.joint}'s: angle({child}) = "
                                 f"angle({parent}) {'+' if sigma > 0 else '-'} {j.name}",
                    j.span))
                phi = sympy.Symbol(child)
                self.layer_joint[j.name] = sigma * (phi - pf.phi)
            self.angles.append(angle)
            self.layer_angle[child] = angle
            self.layer_of_joint[j.name] = child
            cs = (sympy.Symbol(cos), sympy.Symbol(sin))
        else:
            # a new layer on a parent of degree 2 whose axes' entries are single products
            # (the PUMA's forearm, Rz(j1)·Ry(fore)) keeps the parent's expressions: the
            # child's entries have degree 3, a few terms each, and become its nine variables
            # where something multiplies them again. The real CUIK took the PUMA with the
            # parent's nine variables over 1.7 times as long (benchmarks/README.md). A
            # parent with sums in its entries (a URDF robot's joints turned by an rpy)
            # takes its variables: the child's products would be dense (a Kinova's 5,000
            # characters an equation, twice the compile time)
            self.need_low(parent, most=3 if self._single_terms(parent) else 2)
            anchor, layer_axis = parent, axis
            self.add_angle(j, j.name, j.names)
            self.joint_angles[j.name] = (j.name,)
            c, s = self.angle_symbols(j.name)
            cs = (c, sign * s)
            phi = sign * sympy.Symbol(j.name)
        self.frames[child] = Frame("layer", None, j.name, parent, sign, origin, None, anchor,
                                   layer_axis, phi, cs, self.frames[anchor].degree + 1)
        self.layers.append(child)  # its expressions: settle, once the anchors are final

    def _single_terms(self, cls: str) -> bool:
        """Whether each entry of the class's axes, as they stand now, is one product or 0:
        the fixed identity turned by at most two coordinate rotations (the PUMA's forearm
        Rz(j1)·Ry(fore)). Only a choice of formulation hangs on it: a frame that settle
        later makes variables changes the terms, not the equations' zeros."""
        cols = self._columns_now(cls)
        return cols is not None and all(len(sympy.Add.make_args(e)) <= 1
                                        for axis in cols for e in axis)

    def _columns_now(self, cls: str):
        f = self.frames[cls]
        if f.names is not None:
            return [[sympy.Symbol(n) for n in axis] for axis in f.names]
        if f.kind == "fixed" and f.exprs is None:
            return f.columns()
        if f.kind != "layer":
            return None
        anchor = self._columns_now(f.anchor)
        return None if anchor is None else _layer_columns(f, anchor)

    def layer_exprs(self, cls: str):
        f = self.frames[cls]
        anchor = self.frames[f.anchor]
        f.exprs = _layer_columns(f, anchor.columns())
        f.degree = 1 if f.names is not None else anchor.degree + 1

    def need_low(self, cls: str, names: bool = False, most: int = 2):
        """A class whose rotation enters a product (a dot product of axes, a slider's
        stroke times its direction, a leg's squared length): a layer frame of degree
        ``most`` or more is written as nine variables defined by nine equations of its
        degree, so no product raises a degree above ``most`` (or with ``names``, any
        layer frame: its orientation is named)."""
        f = self.frames[cls]
        if f.kind == "layer" and f.names is None and (f.degree >= most or names):
            f.names = _frame_names(cls)
            f.degree = 1

    def settle(self):
        """After the positions: which layer frames must be variables (need_low's uses), and
        the layer frames' expressions in their anchors' final axes."""
        m = self.m
        for j in m.joints:
            bodies = ()
            if j.name in self.closure_names and j.kind in ("revolute", "universal"):
                bodies = (j.first.body, j.second.body)
            elif j in self.defined_angles:
                bodies = (j.first.body, j.second.body)
            elif j.kind == "prismatic":
                bodies = (j.first.body,)
            for b in bodies:
                self.need_low(self.class_of[b])
            if j.kind == "chain":
                self.need_low(self.class_of[j.first.body])
            if j.kind == "patch":  # R·a·u, R·n·l
                for b in (j.first.body, j.second.body):
                    if self.rotating(b) is not None:
                        self.need_low(self.class_of[b])
            if j.kind in ("leg", "rod", "chain"):
                for end in (j.first, j.second):
                    for cls, _ in self.world(end).terms:
                        if cls is not None:
                            self.need_low(cls)
        for name in self.required:
            base, _, attr = name.partition(".")
            if (attr == "orientation" or attr in DIRECTIONS) and base in self.class_of:
                self.need_low(self.class_of[base], names=True)
        for cls in self.layers:
            self.layer_exprs(cls)

    def fixed_axis(self, cls: str):
        """The world axis a class turns about, where it is one fixed axis (a layer turned
        from a fixed frame), as floats; else None."""
        f = self.frames.get(cls)
        if f is None or f.kind != "layer" or self.frames[f.anchor].kind != "fixed":
            return None
        return tuple(self.num(a) for a in f.axis)

    def posed_classes(self) -> set:
        """The classes whose orientation (or a frame axis) a role names: the map of interest
        goes to SO(3) (or S^2), so their frames are written as a free rotation, whose six
        equations are in the frame's own variables and get no multiplier (the zero-row rule,
        as for an angle's circle), tied to the parent by the joint's own constraints."""
        out = set()
        for key in self.roles:
            base, _, attr = key.partition(".")
            if attr == "orientation" or attr in DIRECTIONS:
                out.add(self.class_of[base])
        return out - self.fixed

    def free_pair(self, cls: str) -> tuple[int, int]:
        """The two axes of a free frame written as unit and orthogonal (the third their
        cross product), in cyclic order (0, 1), (1, 2) or (2, 0): those of interest."""
        wanted = set()
        for key in self.roles:
            base, _, attr = key.partition(".")
            if attr in DIRECTIONS and self.class_of.get(base) == cls:
                wanted.add(DIRECTIONS.index(attr))
        if wanted == {1, 2}:
            return 1, 2
        if wanted == {0, 2}:
            return 2, 0
        if len(wanted) == 1:
            k = wanted.pop()
            return k, (k + 1) % 3
        return 0, 1

    def attach(self, j: Joint, child: str, parent: str, sign: int):
        """A tree joint whose child's orientation is of interest: the child's frame is free
        (u.u = 1, v.v = 1, u.v = 0, w = u x v: exactly SO(3)) and the joint adds exactly the
        constraints it imposes, as a joint closing a loop does: for a revolute joint the two
        axis equations and the axis agreement d = 1 (2 constraints), and its angle's cosine
        and sine defined from the two frames (their circle is implied: no equation for it);
        for a universal joint the perpendicular axes (1 constraint)."""
        origin = Origin("mechanism", f"rotation of body {child} (free, held by {j.kind} "
                                     f"{j.name})", j.span)
        self.need_low(parent)
        self.frames[child] = Frame("attached", _frame_names(child), j.name, parent, sign,
                                   origin)
        self.attached.add(j.name)
        if j.kind == "revolute":
            cos, sin = j.names or (f"c_{j.name}", f"s_{j.name}")
            self.angles.append(Angle(j.name, cos, sin, self.joint_origin(j, "angle of"),
                                     defined=True))
            self.joint_angles[j.name] = (j.name,)
            self.defined_angles.append(j)
            return
        wanted = [n for n in (f"{j.name}_1", f"{j.name}_2") if n in self.required]
        if wanted:
            raise MbslError(f"the angles of universal joint '{j.name}' are not variables when "
                            f"the orientation of body '{child}' is of interest: its frame is "
                            "then a free rotation held by the joint's one constraint; limit or "
                            "name the angles of a revolute joint instead",
                            self.required[wanted[0]], [Note("the joint is declared here", j.span)])

    def add_angle(self, j: Joint, name: str, names):
        cos, sin = names or (f"c_{name}", f"s_{name}")
        self.angles.append(Angle(name, cos, sin, self.joint_origin(j, "angle of")))

    def angle_symbols(self, name: str):
        a = next(a for a in self.angles if a.name == name)
        return sympy.Symbol(a.cos), sympy.Symbol(a.sin)

    def class_angle_names(self) -> dict:
        """body -> the names of its frame's variables (nine, or six where the third axis is
        left out: finish), or None for a fixed one."""
        out = {}
        for b in self.model.bodies:
            if b.name in getattr(self, "removed", {}):
                out[b.name] = None  # a chain's middle body: no frame of its own (reduce)
                continue
            f = self.frames[self.class_of[b.name]]
            out[b.name] = None if f.names is None else tuple(
                n for k, axis in enumerate(f.names) if f.kept(k)
                for i, n in enumerate(axis) if (k, i) not in f.entries)
        return out

    def columns(self, body_or_class: str):
        cls = self.class_of.get(body_or_class, body_or_class)
        return self.frames[cls].columns()

    def rotate(self, cls: str, vec) -> list:
        cols = self.frames[cls].columns()
        return [sum(vec[k] * cols[k][i] for k in range(3)) for i in range(3)]

    def turn(self, body: str, vec) -> list:
        """R(body)·vec for a body of any class (fixed ones included)."""
        cols = self.columns(body)
        return [sum(vec[k] * cols[k][i] for k in range(3)) for i in range(3)]

    # ------------------------------------------------------------ variables
    def emit_rotation_variables(self, body):
        rep = self.class_of[body.name]
        if rep != body.name:
            return
        f = self.frames[rep]
        if f.names is None:
            return
        for axis in f.names:
            for n in axis:
                self.unit_var(n, "var", f.origin)

    def emit_joint_variables(self, j: Joint):
        for name in self.joint_angles.get(j.name, ()):
            a = next(a for a in self.angles if a.name == name)
            self.unit_var(a.cos, "cos", a.origin)
            self.unit_var(a.sin, "sin", a.origin)
        turned = self.layer_of_joint.get(j.name)
        if turned is not None:  # the angle of the body the joint turns, in its layer
            angle = self.layer_angle[turned]
            self.unit_var(angle.cos, "cos", angle.origin)
            self.unit_var(angle.sin, "sin", angle.origin)
        if self.cross_frames.get(j.name) is not None:
            cross_origin = Origin("mechanism", f"cross frame of universal {j.name}", j.span)
            for axis in self.cross_frames[j.name]:
                for n in axis:
                    self.unit_var(n, "var", cross_origin)
        if j.kind == "revolute" and (j.name in self.closure_names or j.name in self.attached):
            self.variables.append(Variable(f"d_{j.name}", ZERO, sympy.Integer(2), "var",
                                           self.joint_origin(j, "axis agreement of")))

    # ------------------------------------------------------------ equations
    def emit_rotation_equations(self):
        for rep, f in self.frames.items():
            if f.kind in ("free", "attached"):
                cols = f.columns()
                origin = f.origin
                # two axes free, unit and orthogonal, the third their cross product (in
                # cyclic order: w = u x v, u = v x w, v = w x u, all det R = +1); the free
                # pair holds the axes of interest, whose unit rows are then in their own
                # variables (a direction's S^2 counted once, by the zero-row rule)
                p, q = self.free_pair(rep)
                r = 3 - p - q
                a, b, c = FRAME[p], FRAME[q], FRAME[r]
                self.eq(dot(cols[p], cols[p]) - 1, origin, f"{a}.{a} = 1")
                self.eq(dot(cols[q], cols[q]) - 1, origin, f"{b}.{b} = 1")
                self.eq(dot(cols[p], cols[q]), origin, f"{a}.{b} = 0")
                for ci, ei, axis in zip(cols[r], cross(cols[p], cols[q]), "xyz"):
                    self.eq(ci - ei, origin, f"{c}{axis} = ({a} x {b}){axis}")
                if f.kind == "attached":
                    j = self.m.joint(f.joint)
                    self.close_orientation(j, self.joint_origin(j, "orientation of"))
            elif f.kind == "layer":
                if rep in self.layer_defined:
                    jname, parent, sigma = self.layer_defined[rep]
                    pc, ps = self.frames[parent].cs
                    c, s = self.angle_symbols(jname)
                    a = self.layer_angle[rep]
                    # φ = φ(parent) + σ·J
                    self.eq(sympy.Symbol(a.cos) - (pc * c - sigma * ps * s), a.origin,
                            f"{a.cos} = cos of {rep}'s angle")
                    self.eq(sympy.Symbol(a.sin) - (ps * c + sigma * pc * s), a.origin,
                            f"{a.sin} = sin of {rep}'s angle")
                if f.names is not None:
                    self.define_frame(f.names, self.frames[f.anchor].columns(),
                                      rotation(f.axis, *f.cs), f.origin)
            elif f.kind == "universal":
                j = self.m.joint(f.joint)
                (c1, s1), (c2, s2) = (self.angle_symbols(f"{j.name}_1"),
                                      self.angle_symbols(f"{j.name}_2"))
                a1, a2 = j.axes
                m_names = self.cross_frames[j.name]
                parent = self.frames[f.parent].columns()
                cross_origin = Origin("mechanism", f"cross frame of universal {j.name}", j.span)
                # R2 = R1 Rot(A1, J1) Rot(A2, J2), or R1 = R2 Rot(A2, -J2) Rot(A1, -J1)
                first, second = ((rotation(a1, c1, s1), rotation(a2, c2, s2)) if f.sign == 1
                                 else (rotation(a2, c2, -s2), rotation(a1, c1, -s1)))
                if m_names is None:
                    m_cols = turned_columns(parent, first)
                else:
                    self.define_frame(m_names, parent, first, cross_origin)
                    m_cols = [[sympy.Symbol(n) for n in axis] for axis in m_names]
                self.define_frame(f.names, m_cols, second, f.origin)

    def define_frame(self, names, parent_cols, rot, origin: Origin):
        """child axis k = R_parent · rot e_k: nine equations of degree 2."""
        for axis, value in zip(names, turned_columns(parent_cols, rot)):
            for n, e, x in zip(axis, value, "xyz"):
                self.eq(sympy.Symbol(n) - e, origin, f"{n}")

    def close_orientation(self, j: Joint, origin: Origin):
        if j.kind == "universal":
            a1, a2 = j.axes
            self.eq(dot(self.turn(j.first.body, a1), self.turn(j.second.body, a2)), origin,
                    "the axes stay perpendicular")
        elif j.kind == "revolute":
            a = list(j.axis or (ZERO, ZERO, ONE))
            b = _perpendicular(a)
            c = cross(a, b)
            axis2 = self.turn(j.second.body, a)
            self.eq(dot(self.turn(j.first.body, b), axis2), origin, "axis b")
            self.eq(dot(self.turn(j.first.body, c), axis2), origin, "axis c")
            self.eq(sympy.Symbol(f"d_{j.name}") - dot(self.turn(j.first.body, a), axis2),
                    origin, "the axes agree (d = 1), not opposed (d = -1)")

    def joint_equations(self, j: Joint):
        if j not in self.defined_angles:
            return
        a = list(j.axis or (ZERO, ZERO, ONE))
        b = _perpendicular(a)
        c = cross(a, b)
        cos, sin = self.angle_symbols(j.name)
        second_b = self.turn(j.second.body, b)
        origin = self.joint_origin(j, "angle of")
        # R1ᵀR2 = Rot(a, J): R2 b = R1 (cos J b + sin J (a × b))
        self.eq(cos - dot(self.turn(j.first.body, b), second_b), origin, f"{cos} = cos({j.name})")
        self.eq(sin - dot(self.turn(j.first.body, c), second_b), origin, f"{sin} = sin({j.name})")

    # ----------------------------------------------------------- quantities
    def orientation_quantities(self):
        for b in self.m.bodies[1:]:
            f = self.frames[self.class_of[b.name]]
            names = () if f.names is None else tuple(n for axis in f.names for n in axis)
            # the value: R = [u v w] in the system's variables (its own, or the expressions
            # of a frame turned from another)
            self.quantities[f"{b.name}.orientation"] = Quantity(
                "orientation", None, names,
                make=lambda f=f: sympy.ImmutableMatrix(f.columns()).T)
            for k, axis in enumerate("xyz"):
                self.quantities[f"{b.name}.{axis}_axis"] = Quantity(
                    "direction", None, names[3 * k: 3 * k + 3],
                    make=lambda f=f, k=k: sympy.ImmutableMatrix(f.columns()[k]))
        for j in self.m.joints:
            for name in self.joint_angles.get(j.name, ()):
                a = next(a for a in self.angles if a.name == name)
                self.quantities[name] = Quantity("angle", sympy.Symbol(name), (a.cos, a.sin))
            if j.name in self.layer_joint:
                self.quantities[j.name] = Quantity("angle", self.layer_joint[j.name])
        for name, span in self.required.items():
            q = self.quantities.get(name)
            if q is not None and q.kind in ("orientation", "direction") and not q.variables \
                    and name not in self.soft:
                raise MbslError(f"body '{name.split('.')[0]}' keeps the world's orientation "
                                f"({self.why_fixed(name.split('.')[0])}): it is not a variable",
                                span)
            if q is None and name in {j.name for j in self.m.joints if j.kind == "revolute"}:
                raise MbslError(f"the angle of revolute joint '{name}' is not a variable here",
                                span)

    def why_fixed(self, body: str) -> str:
        """Why a body of a fixed class keeps the world's orientation, in words."""
        if self.m.body(body).translating:
            return "it is translating"
        cls = self.class_of[body]
        mates = [b.name for b in self.m.bodies if self.class_of[b.name] == cls]
        if "ground" in mates:
            return "prismatic joints join it to the ground"
        other = next(b for b in mates if self.m.body(b).translating)
        return f"prismatic joints join it to translating body '{other}'"

    def orientation_section(self, body: str, r0, origin: Origin, span):
        """``section B.orientation = R0``: three linear equations and two halved ranges that
        admit R0 alone. u ⟂ v0 and u ⟂ n (n = u0 × v0) leave u = ±u0; v ⟂ n then leaves
        v = ±v0 (v ⟂ u); the sign of u's and v's largest component picks +."""
        f = self.frames[self.class_of[body]]
        if f.names is None:
            what = "translating" if self.m.body(body).translating else "fixed"
            raise MbslError(f"body '{body}' is {what}: its orientation is the world's, always; "
                            "an orientation section cannot hold it", span)
        u, v, _ = f.columns()
        u0 = [r0[i, 0] for i in range(3)]
        v0 = [r0[i, 1] for i in range(3)]
        n = [r0[i, 2] for i in range(3)]
        equations = [dot(u, v0), dot(u, n), dot(v, n)]
        halves = []
        for axis, ref in ((f.names[0], u0), (f.names[1], v0)):
            values = [float(x.xreplace(self.values)) for x in ref]
            k = max(range(3), key=lambda i: abs(values[i]))
            halves.append((axis[k], values[k] > 0))
        return equations, halves


def _perpendicular(a):
    """A unit vector perpendicular to the unit vector a, exact."""
    e = [ONE, ZERO, ZERO] if abs(float(a[0])) < 0.9 else [ZERO, ONE, ZERO]
    return list(unit_vector(cross(a, e)))


def _parallel(a, b) -> int:
    """+1 or -1 where the unit vectors a and b are equal or opposite (exactly), else 0."""
    if b is None:
        return 0
    c = cross(a, b)
    if any(abs(float(x)) > 1e-12 for x in c) or any(sympy.simplify(x) != 0 for x in c):
        return 0
    return 1 if float(dot(a, b)) > 0 else -1


def _least_square(k, d, stroke: Interval) -> float:
    """The least |k + p d|² over the strokes p of the range (numbers: k, d vectors)."""
    dd = dot(d, d)
    t = 0.0 if dd < 1e-12 else -dot(k, d) / dd
    t = min(max(t, stroke.lo), stroke.hi)
    return sum((x + t * y) ** 2 for x, y in zip(k, d))


def _layer_columns(f: Frame, anchor_cols) -> list:
    """A layer frame's axes, expanded: its anchor's axes turned by Rot(axis, φ)."""
    return [[expand(e) for e in axis]
            for axis in turned_columns(anchor_cols, rotation(f.axis, *f.cs))]


def turned_columns(cols, rot) -> list:
    """The axes of R·rot for R given by its axes (columns): axis k is Σ_i rot[i, k]·axis i."""
    return [[sum(rot[i, k] * cols[i][x] for i in range(3)) for x in range(3)]
            for k in range(3)]


def rotation_of(factors) -> sympy.Matrix:
    """The product Rot(A1, a1)·Rot(A2, a2)···, factors as (unit axis, angle value)."""
    r = sympy.eye(3)
    for axis, angle in factors:
        r = r * rotation(axis, sympy.cos(angle), sympy.sin(angle))
    return r
