"""The CuikSuite front end: a ``.world`` file -> a readable MBSL mechanism text.

As for URDF (frontend/urdf.py), the text takes the ordinary MBSL path, every
statement carries a comment naming its ``.world`` line, and diagnostics of
the text are relocated into the ``.world`` file.

The language is CuikSuite's (src/CuikWorld/readworld.l and readworld.y):
keywords are case-insensitive, comments are ``%``, ``#``, ``//`` to the end
of the line and ``/* ... */``; ``[CONSTANTS]`` are ``NAME := EXPR`` (its
operators, with its precedences: unary minus binds tighter than ``^``, which
is left-associative, and comparisons are 1 or 0); ``[LINKS]`` a list of
links, the first of which is the ground (CuikSuite's link 0); ``[JOINTS]``.

Semantics (src/CuikWorld/joint.c, GenerateJointEquations and
GenerateJointRangeEquations): each link L has a frame, a rotation R_L.

- ``revolute: A p0 p1 B p2 p3``: A's point p0 and B's p2 coincide, and the
  axes n0 = (p1 - p0)/|..| on A and n1 = (p3 - p2)/|..| on B agree,
  R_A·n0 = R_B·n1. ``range [lo, hi] r0 r1`` (``+(v)`` is relative to p0,
  resp. p2; else a point, the vector from p0, resp. p2): θ, the angle from
  R_A·r0 to R_B·r1 about R_A·n0, lies in [lo, hi] (CuikSuite centres the
  range and bounds the cosine of θ - centre: the same set modulo 2π).
- ``prismatic: A p0 p1 B p2 p3 range [lo, hi]``: R_A = R_B and B's p2 is at
  A's p0 + d·n0, d in [lo, hi].
- ``spherical: A p0 B p2``: the points coincide. ``range [α] r0 r1``: the angle
  between R_A·r0 and R_B·r1 is at most α (a cone), written as a variable, the
  cosine of that angle, limited to [cos α, 2] (cone_limit).
- ``universal: A p0 p1 B p2 p3``: the points coincide and R_A·n0 ⟂ R_B·n1.
  ``range [lo1, hi1] r0 [lo2, hi2] r1``: the angle from R_A·r0 to R_B·n1 about
  R_A·n0, and from R_A·n0 to R_B·r1 about R_B·n1, in the two ranges (limits on
  J_1 and J_2: universal_limits).
- A range of one value holds its joint still: a revolute or prismatic joint
  becomes a ``fix`` at that angle or length, a ``sph_prs_sph`` a rod
  (hold_still).
- ``fix: A B T``: R_B = R_A·rot(T), B's origin = A's origin + R_A·trans(T),
  T a product of Tx, Ty, Tz, Txyz, Rx, Ry, Rz, Tr(...) and Id (left to right).
- ``sph_sph NAME: A p0 B p2 length L``: a bar of length L (MBSL ``rod``).
- ``sph_prs_sph NAME: A p0 B p2 range [lo, hi]``: a leg whose length is in
  [lo, hi] (MBSL ``leg`` and ``limit``).
- A link's cylinders, spheres, boxes and lines are drawing only: comments of the
  text, and Imported.shapes, which draw shows (meshes are not read).

MBSL wants bodies whose frames coincide when a revolute or universal joint's
angles are zero, its axis the same vector in both bodies' frames (R₁ᵀR₂ =
Rot(a, J)), and prismatic joints between equally oriented frames. So each
MBSL body's frame is its link's frame times a constant rotation C (C = I
where the file's frames already agree, which is the common case): the
ground's is the identity and, along a spanning tree of the joints from the
ground, each child's is the smallest turn that lines its joint's axis up
with its parent's. Where a joint closing a loop does not hold in those
frames (the file draws its links in a pose that does not close the loop: a
molecule's ring, arms holding one object), the bodies' orientations are
solved for numerically by turning the tree's joints until every loop closes,
and the frames are taken there (assemble); a loop no turn closes is a located
error. A limited revolute joint on a loop is named ``as (c_J, s_J)``, so that
its angle is a variable even where it closes the loop. Links joined by
``fix`` are one body (the child's points mapped through T); every such
link's origin is also a point named after it, so ``--wrt end_effector.x``
works for a link folded into another.

A planar linkage (every joint revolute or prismatic, every body joined to the
ground through them, every revolute axis ±n in its bodies' frames, every
slide across n: its bodies only turn about n, in every configuration) is
written ``planar`` in the plane perpendicular to n (Plane): in space its
parallel axes would make every loop overconstrained. Where a joint's axis is
-n, CuikSuite's angle is minus ours, and its range is turned round.
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass, field
from typing import Optional

from ..errors import Diagnostic, MbslError, Span
from .urdf import (IDENTITY, _apply, _matmul, _note, _transpose, _Names, _axis_rotation,
                   _cross, num, vec)

MAX_BYTES = 16 * 1024 * 1024

SECTIONS = ("CONSTANTS", "LINKS", "JOINTS", "OBSTACLES", "COLLISIONS", "INCLUDE", "EQUATIONS")

KEYWORDS = frozenset("""
PI EXP SIN COS TAN COT ACOS ASIN ATAN ATAN2 SQRT ABS PARAMETER PRINT BODY GRANULARITY HIDDEN
DECORATION FIX ID TX TY TZ TXYZ RX RY RZ TR MASS INERTIAL FRAME INERTIA MATRIX VELOCITY
ACCELERATION TORQUE FORCE EFFORT COST FRICTION DAMPING PRISMATIC REVOLUTE CREVOLUTE SPHERICAL
UNIVERSAL SPH_SPH SPH_PRS_SPH SPRING XYSPRING C_CABLE C_SPRING C_LEG REST STIFFNESS IN_PATCH
LENGTH RADIUS BOX PRISM SPHERE SOLID ELLIPSOID CYLINDER ROD_X ROD_Y ROD_Z CYLINDER_X CYLINDER_Y
CYLINDER_Z LINE SEGMENTS COLOR RED GREEN BLUE WHITE BLACK GREY YELLOW CYAN PURPLE RANGE
REFERENCE CHECK ALL CONNECTED SELFCOLLISIONS AVOID LIMITS EQFILE""".split())
COLORS = frozenset("RED GREEN BLUE WHITE BLACK GREY YELLOW CYAN PURPLE".split())
SHAPES = frozenset("BODY BOX PRISM SPHERE CYLINDER LINE SEGMENTS".split())
JOINTS = frozenset("FIX PRISMATIC REVOLUTE CREVOLUTE SPHERICAL UNIVERSAL SPH_SPH SPH_PRS_SPH "
                   "SPRING XYSPRING IN_PATCH C_CABLE C_SPRING C_LEG".split())
FUNCTIONS = {"SIN": math.sin, "COS": math.cos, "TAN": math.tan,
             "COT": lambda x: 1 / math.tan(x), "ASIN": math.asin, "ACOS": math.acos,
             "ATAN": math.atan, "EXP": math.exp, "SQRT": math.sqrt, "ABS": abs}
TOL = 1e-9  # CuikSuite's ZERO-like tolerance for axes and orthogonality
#: The link shapes the import keeps for drawing (the others, meshes among them, are ignored
#: with a note).
DRAWN = ("cylinder", "sphere", "box", "line")


# ------------------------------------------------------------------ lexer

@dataclass
class Token:
    kind: str   # "num", "id", "str", "kw", "sec", "op", "eof"
    text: str   # the keyword upper-cased, the section's name, the operator, the literal
    line: int
    column: int
    length: int
    value: float = 0.0
    # a token of an [INCLUDE]d file: that file, and the files whose includes led to it (the
    # top file first, this one last); None and () for the top file's own tokens
    file: Optional[str] = None
    chain: tuple = ()
    prefix: str = ""  # the prefix its identifiers took ('' in the top file)

    def span(self, file: str) -> Span:
        return Span(self.file or file, self.line, self.column, self.line,
                    self.column + max(self.length, 1))

    def where(self) -> str:
        """'line N', or 'FILE line N' for a token of an included file (provenance comments)."""
        return (f"{os.path.basename(self.file)} line {self.line}" if self.file
                else f"line {self.line}")


_TOKEN = re.compile(r"""
   (?P<ws>[ \t\r\f\v]+)
 | (?P<nl>\n)
 | (?P<comment>%[^\n]*|\#[^\n]*|//[^\n]*)
 | (?P<block>/\*)
 | (?P<sec>\[[A-Za-z]+\])
 | (?P<num>(?:\d+(?:\.\d+)?|\.\d+)(?:[Ee][+-]?\d+)?)
 | (?P<str>"[^"]+")
 | (?P<donot>(?i:DO[ \t]+NOT)(?![A-Za-z0-9_]))
 | (?P<id>[A-Za-z][A-Za-z0-9_]*(?:::[A-Za-z][A-Za-z0-9_]*)*)
 | (?P<op>:=|==|!=|<=|>=|\^-1|[-+*/^(),:;\[\]?<>=])
""", re.X)


def lex(text: str, file: str) -> list:
    tokens = []
    line, start, i = 1, 0, 0
    while i < len(text):
        m = _TOKEN.match(text, i)
        col = i - start + 1
        if m is None:
            raise MbslError(f"unexpected character {text[i]!r}", Span.point(file, line, col))
        kind = m.lastgroup
        s = m.group()
        if kind == "nl":
            line, start = line + 1, m.end()
        elif kind == "block":
            end = text.find("*/", m.end())
            if end < 0:
                raise MbslError("a comment '/*' that is never closed",
                                Span(file, line, col, line, col + 2))
            body = text[i:end + 2]
            n = body.count("\n")
            if n:
                line += n
                start = i + body.rfind("\n") + 1
            i = end + 2
            continue
        elif kind in ("ws", "comment"):
            pass
        elif kind == "sec":
            name = s[1:-1].upper()
            if name not in SECTIONS:
                raise MbslError(f"unknown section {s}; CuikSuite's sections are "
                                + ", ".join(f"[{x}]" for x in SECTIONS),
                                Span(file, line, col, line, col + len(s)))
            tokens.append(Token("sec", name, line, col, len(s)))
        elif kind == "num":
            tokens.append(Token("num", s, line, col, len(s), float(s)))
        elif kind == "str":
            tokens.append(Token("str", s[1:-1], line, col, len(s)))
        elif kind == "donot":
            tokens.append(Token("kw", "DONOT", line, col, len(s)))
        elif kind == "id":
            if s.upper() in KEYWORDS:
                tokens.append(Token("kw", s.upper(), line, col, len(s)))
            else:
                # readworld.l, EXT_IDENTIFIER: 'robot::base' is 'robot__base' (each ':' a
                # '_'), the name an [INCLUDE] of prefix 'robot' gives its link 'base'
                tokens.append(Token("id", s.replace(":", "_"), line, col, len(s)))
        else:
            tokens.append(Token("op", s, line, col, len(s)))
        i = m.end()
    tokens.append(Token("eof", "end of file", line, i - start + 1, 1))
    return tokens


# ------------------------------------------------------------------ the file

@dataclass
class Link:
    name: str
    token: Token
    shapes: list = field(default_factory=list)  # (kind, token, radius, p, q)
    # CuikSuite's bodies of the link, in order (readworld.y, link_shapes: every shape but a
    # decoration mesh, which its planners skip): (kind, token, defining points or None),
    # for the points a joint gives as 'N' or 'B:N' (GetPolyhedronDefiningPoint)
    bodies: list = field(default_factory=list)


@dataclass
class Joint:
    kind: str                 # lower case, as CuikSuite's keyword
    token: Token              # the keyword
    end: Token                # the last token of the statement
    links: tuple              # (link name, token) x 2
    points: list              # as in CuikSuite: p0, p1 on the first, p2, p3 on the second
    name: Optional[str] = None
    range: Optional[tuple] = None        # (lo, hi) and its tokens
    range_token: Optional[Token] = None
    refs: Optional[list] = None          # reference vectors (relative to p0, p2)
    ranges2: Optional[tuple] = None      # universal: the second range
    transform: Optional[tuple] = None    # fix: (R, t)
    length: Optional[float] = None
    cone: Optional[float] = None         # spherical: the range, the largest angle between refs
    coupled: Optional["Joint"] = None    # a crevolute (kind 'revolute'): the joint it follows
    extra: list = field(default_factory=list)  # (construct, token) we cannot express


@dataclass
class World:
    constants: dict
    links: list
    joints: list
    ignored: list  # (what, token)
    notes: list    # (message, token)
    sources: dict = field(default_factory=dict)  # included file -> its text


class _Parser:
    def __init__(self, text: str, file: str):
        self.file = file
        self.toks = lex(text, file)
        self.i = 0
        self.constants: dict[str, float] = {}
        self.links: list[Link] = []
        self.joints: list[Joint] = []
        self.ignored: list = []
        self.notes: list = []
        self.last: Optional[Token] = None
        self.included: list = []  # the [INCLUDE] items read: (prefix token, file token)
        self.link_of_points: Optional[Link] = None  # the link a joint's points are on
        self.prev_revolute = False  # the last joint was a revolute or crevolute one
        self.sources: dict = {}  # included file -> its text

    # tokens
    @property
    def tok(self) -> Token:
        return self.toks[self.i]

    def peek(self, k: int = 1) -> Token:
        return self.toks[min(self.i + k, len(self.toks) - 1)]

    def next(self) -> Token:
        t = self.toks[self.i]
        self.last = t
        if t.kind != "eof":
            self.i += 1
        return t

    def span(self, t: Token) -> Span:
        return t.span(self.file)

    def error(self, message: str, t: Optional[Token] = None, notes=()) -> MbslError:
        return MbslError(message, self.span(t or self.tok), notes)

    def is_op(self, s: str) -> bool:
        return self.tok.kind == "op" and self.tok.text == s

    def is_kw(self, *names) -> bool:
        return self.tok.kind == "kw" and self.tok.text in names

    def expect_op(self, s: str, what: str = "") -> Token:
        if not self.is_op(s):
            raise self.error(f"expected '{s}'{' ' + what if what else ''}, found "
                             + self.describe(self.tok))
        return self.next()

    def expect_kw(self, name: str, what: str = "") -> Token:
        if not self.is_kw(name):
            raise self.error(f"expected '{name.lower()}'{' ' + what if what else ''}, found "
                             + self.describe(self.tok))
        return self.next()

    @staticmethod
    def describe(t: Token) -> str:
        if t.kind == "eof":
            return "the end of the file"
        if t.kind == "sec":
            return f"section [{t.text}]"
        if t.kind == "kw":
            return f"'{t.text.lower()}'"
        return f"'{t.text}'"

    def ident(self, what: str) -> Token:
        if self.tok.kind != "id":
            extra = " (a keyword of CuikSuite)" if self.tok.kind == "kw" else ""
            raise self.error(f"expected {what}, found {self.describe(self.tok)}{extra}")
        return self.next()

    # expressions (readworld.y: comparisons < + - < * / < ^ < unary)
    def expr(self, level: int = 0) -> float:
        ops = ({"==", "!=", "<=", ">=", "<", ">"}, {"+", "-"}, {"*", "/"}, {"^"})
        if level == 4:
            return self.unary()
        left = self.expr(level + 1)
        while self.tok.kind == "op" and self.tok.text in ops[level]:
            op = self.next()
            right = self.expr(level + 1)
            left = self.apply(op, left, right)
        return left

    def apply(self, op: Token, a: float, b: float) -> float:
        try:
            return {"==": lambda: float(a == b), "!=": lambda: float(a != b),
                    "<=": lambda: float(a <= b), ">=": lambda: float(a >= b),
                    "<": lambda: float(a < b), ">": lambda: float(a > b),
                    "+": lambda: a + b, "-": lambda: a - b, "*": lambda: a * b,
                    "/": lambda: a / b, "^": lambda: float(a ** b)}[op.text]()
        except (ZeroDivisionError, OverflowError, TypeError) as exc:
            raise self.error(f"cannot evaluate '{op.text}' of {num(a)} and {num(b)} "
                             f"({type(exc).__name__})", op) from None

    def unary(self) -> float:
        if self.is_op("+"):
            self.next()
            return self.unary()
        if self.is_op("-"):
            self.next()
            return -self.unary()
        return self.atom()

    def atom(self) -> float:
        t = self.tok
        if t.kind == "num":
            self.next()
            return t.value
        if self.is_op("("):
            self.next()
            v = self.expr()
            if self.is_op("?"):
                self.next()
                a = self.expr()
                self.expect_op(":", "in '(c ? a : b)'")
                b = self.expr()
                v = a if v != 0 else b
            self.expect_op(")")
            return v
        if t.kind == "kw" and t.text == "PI":
            self.next()
            return math.pi
        if t.kind == "kw" and (t.text in FUNCTIONS or t.text == "ATAN2"):
            self.next()
            self.expect_op("(", f"after {t.text.lower()}")
            a = self.expr()
            args = [a]
            if t.text == "ATAN2":
                self.expect_op(",", "between atan2's arguments")
                args.append(self.expr())
            self.expect_op(")")
            try:
                return math.atan2(*args) if t.text == "ATAN2" else float(FUNCTIONS[t.text](a))
            except (ValueError, ZeroDivisionError, OverflowError):
                raise self.error(f"{t.text.lower()}({', '.join(num(x) for x in args)}) is not "
                                 "defined", t) from None
        if t.kind == "kw" and t.text == "PARAMETER":
            raise self.error("parameter(...) reads CuikSuite's .param file, which mbslc does "
                             "not: write its value as a constant", t)
        if t.kind == "id":
            self.next()
            if t.text not in self.constants:
                raise self.error(f"undefined constant '{t.text}'", t)
            return self.constants[t.text]
        raise self.error(f"expected an expression, found {self.describe(t)}")

    # the file
    def parse(self) -> World:
        while self.tok.kind != "eof":
            t = self.tok
            if t.kind != "sec":
                raise self.error(f"expected a section such as [LINKS], found "
                                 f"{self.describe(t)}")
            self.next()
            if t.text == "CONSTANTS":
                self.constant_list()
            elif t.text == "LINKS":
                self.link_list()
            elif t.text == "JOINTS":
                self.joint_list()
            elif t.text in ("OBSTACLES", "COLLISIONS"):
                self.ignored.append((f"[{t.text}]", t))
                while self.tok.kind not in ("sec", "eof"):
                    self.next()
            elif t.text == "INCLUDE":
                self.include_list(t)
            else:
                raise self.error("[EQUATIONS] (extra equations from a .cuik file) has no MBSL "
                                 "counterpart in a mechanism: write them as 'eq' statements "
                                 "in an imported .mbs", t)
        return World(self.constants, self.links, self.joints, self.ignored, self.notes,
                     self.sources)

    def include_list(self, section: Token):
        """[INCLUDE] items, 'PREFIX: "file.world"': each file's tokens take the place of its
        item, followed by an [INCLUDE] of their own that continues this list (CuikSuite's
        lexer switches to the file and back, inside its include_list)."""
        while self.tok.kind == "id":
            item = self.next()
            self.expect_op(":", f"after '{item.text}' in [INCLUDE] (PREFIX: \"file.world\")")
            if self.tok.kind != "str":
                raise self.error("expected a file name in quotes in [INCLUDE] (PREFIX: "
                                 f"\"file.world\"), found {self.describe(self.tok)}")
            string = self.next()
            tokens, path, text = included_tokens(item, string, self.file)
            self.sources[path] = text
            again = Token("sec", "INCLUDE", string.line, string.column, string.length,
                          file=string.file, chain=string.chain)
            self.toks[self.i:self.i] = tokens + [again]
            self.included.append((item, string))
            return
        if self.tok.kind not in ("sec", "eof"):
            raise self.error("expected an [INCLUDE] item, PREFIX: \"file.world\", found "
                             + self.describe(self.tok))

    def constant_list(self):
        while self.tok.kind != "sec" and self.tok.kind != "eof":
            if self.is_kw("PRINT"):
                self.next()
                self.ident("a constant's name after 'print'")
                continue
            name = self.ident("a constant's name (NAME := EXPR)")
            self.expect_op(":=", f"after constant '{name.text}'")
            if name.text in self.constants:
                raise self.error(f"duplicated constant '{name.text}'", name)
            self.constants[name.text] = self.expr()

    def link_list(self):
        names = {l.name for l in self.links}
        while self.tok.kind == "id":
            name = self.next()
            if name.text in self.constants:
                raise self.error(f"link '{name.text}' has the name of a constant", name)
            if name.text in names:
                raise self.error(f"duplicated link '{name.text}'", name)
            names.add(name.text)
            link = Link(name.text, name)
            self.links.append(link)
            if self.is_op(":") or self.is_op("-"):
                self.next()
                self.opt_color()
                if not self.is_kw(*SHAPES):
                    raise self.error(f"expected a shape (body, box, sphere, cylinder, ...) for "
                                     f"link '{name.text}', found {self.describe(self.tok)}")
                while self.is_kw(*SHAPES):
                    self.shape(link)
                self.link_dynamics()
        if self.tok.kind not in ("sec", "eof"):
            raise self.error(f"expected a link's name, found {self.describe(self.tok)}")

    def opt_color(self) -> bool:
        if not (self.is_kw("COLOR", *COLORS) or
                (self.tok.kind == "num" and self.peek().kind == "op"
                 and self.peek().text == "*")):
            return False
        self.color()
        while self.is_op("+"):
            self.next()
            self.color()
        return True

    def color(self):
        if self.is_kw("COLOR"):
            self.next()
            self.point3()
        elif self.is_kw(*COLORS):
            self.next()
        elif self.tok.kind == "num":
            self.next()
            self.expect_op("*")
            self.color()
        else:
            raise self.error(f"expected a colour, found {self.describe(self.tok)}")

    def point3(self) -> list:
        self.expect_op("(", "to open a point (x, y, z)")
        p = [self.expr()]
        self.expect_op(",", "in a point (x, y, z)")
        p.append(self.expr())
        self.expect_op(",", "in a point (x, y, z)")
        p.append(self.expr())
        self.expect_op(")", "to close a point (x, y, z)")
        return p

    def shape_tail(self, granularity=True):
        self.opt_color()
        if granularity and self.is_kw("GRANULARITY"):
            self.next()
            if self.tok.kind != "num":
                raise self.error("expected an integer after 'granularity'")
            self.next()
        if self.is_kw("HIDDEN", "DECORATION"):
            return self.next().text
        return ""

    def shape(self, link: Link):
        t = self.next()
        kind = t.text
        if kind == "BODY":
            if self.tok.kind != "str":
                raise self.error("expected a file name in quotes after 'body'")
            self.next()
            link.shapes.append(("mesh", t, None, None, None))
            if self.shape_tail() != "DECORATION":
                link.bodies.append(("mesh", t, None))
        elif kind == "BOX":
            p = self.point3()
            q = self.pointp(p)
            link.shapes.append(("box", t, None, p, q))
            link.bodies.append(("box", t, None))
            self.shape_tail(granularity=False)
        elif kind == "PRISM":
            self.point3(), self.point3(), self.point3()
            self.expr()
            link.shapes.append(("prism", t, None, None, None))
            link.bodies.append(("prism", t, None))
            self.shape_tail(granularity=False)
        elif kind == "SPHERE":
            r = self.expr()
            p = self.point3()
            link.shapes.append(("sphere", t, r, p, None))
            link.bodies.append(("sphere", t, [p]))
            self.shape_tail()
        elif kind == "CYLINDER":
            r = self.expr()
            p = self.point3()
            q = self.pointp(p)
            link.shapes.append(("cylinder", t, r, p, q))
            link.bodies.append(("cylinder", t, [p, q]))
            self.shape_tail()
        elif kind == "LINE":
            p = self.point3()
            q = self.pointp(p)
            link.shapes.append(("line", t, None, p, q))
            link.bodies.append(("line", t, [p, q]))
            self.shape_tail(granularity=False)
        else:  # SEGMENTS
            self.expect_op("(")
            points = []
            while True:
                x = self.expr()
                self.expect_op(",")
                y = self.expr()
                self.expect_op(",")
                points.append([x, y, self.expr()])
                if not self.is_op(";"):
                    break
                self.next()
            self.expect_op(")")
            link.shapes.append(("segments", t, None, None, None))
            link.bodies.append(("segments", t, points))
            self.opt_color()

    def pointp(self, previous) -> list:
        if self.is_op("+") and self.peek().kind == "op" and self.peek().text == "(":
            self.next()
            d = self.point3()
            return [a + b for a, b in zip(previous, d)]
        return self.point3()

    def link_dynamics(self):
        if self.is_kw("MASS"):
            self.next()
            self.expr()
        if self.is_kw("INERTIA"):
            self.next()
            self.expect_kw("MATRIX")
            if self.is_kw("ROD_X", "ROD_Y", "ROD_Z", "SPHERE"):
                self.next()
                self.expr()
            elif self.is_kw("CYLINDER_X", "CYLINDER_Y", "CYLINDER_Z", "BOX", "ELLIPSOID"):
                box = self.tok.text in ("BOX", "ELLIPSOID")
                self.next()
                self.expr(), self.expect_op(","), self.expr()
                if box or True:
                    self.expect_op(",")
                    self.expr()
            elif self.is_kw("SOLID"):
                self.next()
                if self.is_kw("SPHERE"):
                    self.next()
                    self.expr()
                else:
                    if not self.is_kw("CYLINDER_X", "CYLINDER_Y", "CYLINDER_Z"):
                        raise self.error("expected cylinder_x/y/z or sphere after 'solid'")
                    self.next()
                    self.expr(), self.expect_op(","), self.expr()
            else:
                self.expr()
                for _ in range(5):
                    self.expect_op(",", "in an inertia matrix (six entries)")
                    self.expr()
        if self.is_kw("INERTIAL"):
            self.next()
            self.expect_kw("FRAME")
            self.transforms()

    def transforms(self):
        """A product of transforms, left to right: (R, t) of the 4x4 product."""
        r, t = [row[:] for row in IDENTITY], [0.0, 0.0, 0.0]
        while True:
            tk = self.tok
            if tk.kind != "kw" or tk.text not in ("ID", "TX", "TY", "TZ", "TXYZ", "RX", "RY",
                                                  "RZ", "TR"):
                raise self.error("expected a transform (Id, Tx, Ty, Tz, Txyz, Rx, Ry, Rz, Tr), "
                                 f"found {self.describe(tk)}")
            self.next()
            m, d = [row[:] for row in IDENTITY], [0.0, 0.0, 0.0]
            if tk.text != "ID":
                self.expect_op("(", f"after {tk.text.capitalize()}")
                if tk.text == "TR":
                    rows = []
                    for i in range(3):
                        row = [self.expr()]
                        for _ in range(3):
                            self.expect_op(",")
                            row.append(self.expr())
                        rows.append(row)
                        if i < 2:
                            self.expect_op(";", "between the rows of Tr(...)")
                    m = [row[:3] for row in rows]
                    d = [row[3] for row in rows]
                    self.expect_op(")")
                    if self.is_op("^-1"):
                        self.next()
                        m = _transpose(m)
                        d = [-x for x in _apply(m, d)]
                elif tk.text == "TXYZ":
                    d = [self.expr()]
                    self.expect_op(",")
                    d.append(self.expr())
                    self.expect_op(",")
                    d.append(self.expr())
                    self.expect_op(")")
                else:
                    a = self.expr()
                    self.expect_op(")")
                    if tk.text[0] == "T":
                        d["XYZ".index(tk.text[1])] = a
                    else:
                        axis = [0.0, 0.0, 0.0]
                        axis["XYZ".index(tk.text[1])] = 1.0
                        m = _axis_rotation(axis, a)
            t = [x + y for x, y in zip(t, _apply(r, d))]
            r = _matmul(r, m)
            if not self.is_op("*"):
                return r, t
            self.next()

    # joints
    def joint_list(self):
        while self.is_kw(*JOINTS):
            self.joint()
        if self.tok.kind not in ("sec", "eof"):
            raise self.error("expected a joint (revolute, prismatic, spherical, universal, "
                             f"fix, sph_sph, sph_prs_sph, in_patch, ...), found "
                             f"{self.describe(self.tok)}")

    def link_ref(self, what: str) -> tuple:
        t = self.tok
        if t.kind != "id":
            raise self.error(f"expected a link's name ({what}), found {self.describe(t)}")
        self.next()
        if t.text not in {l.name for l in self.links}:
            import difflib
            close = difflib.get_close_matches(t.text, [l.name for l in self.links], n=1)
            raise self.error(f"unknown link '{t.text}'" + (f"; did you mean '{close[0]}'?"
                                                            if close else ""), t)
        self.link_of_points = next(l for l in self.links if l.name == t.text)
        return (t.text, t)

    def jpoint(self, joint_kw: Token) -> list:
        """A joint's point: (x, y, z), or a defining point of one of the link's bodies, 'N'
        (of its first body) or 'B:N' (readworld.y, point; GetPolyhedronDefiningPoint): a
        cylinder's or line's two points (0, 1), a sphere's centre (0), a segments' points.
        A mesh's, box's or prism's vertex would need the mesh: a located error."""
        if self.tok.kind != "num":
            return self.point3()
        first = self.next()
        numbers = [first]
        if self.is_op(":") and self.peek().kind == "num":
            self.next()
            numbers.append(self.next())
        for t in numbers:
            if not re.fullmatch(r"\d+", t.text):
                raise self.error(f"expected a point (x, y, z) or a body's point number, found "
                                 f"'{t.text}' (CuikSuite's point numbers are integers)", t)
        body, vertex = (0, int(first.text)) if len(numbers) == 1 else \
            (int(first.text), int(numbers[1].text))
        link = self.link_of_points
        where = first.span(self.file).to(numbers[-1].span(self.file))
        if body >= len(link.bodies):
            raise MbslError(f"link '{link.name}' has {len(link.bodies)} bod"
                            f"{'y' if len(link.bodies) == 1 else 'ies'}, no body {body} (its "
                            "shapes from 0, decoration meshes aside, as CuikSuite counts them)",
                            where)
        kind, t, points = link.bodies[body]
        if points is None:
            raise MbslError(f"a point given as a vertex number of the link's mesh: vertex "
                            f"{vertex} of {'the mesh' if kind == 'mesh' else 'a ' + kind} "
                            f"({t.where()}) needs its polyhedron, which is not read; write "
                            "its coordinates (x, y, z)", where)
        if vertex >= len(points):
            raise MbslError(f"a {kind} has {len(points)} defining point"
                            f"{'s' if len(points) != 1 else ''} (from 0), no point {vertex}",
                            where)
        return list(points[vertex])

    def rpointp(self, base) -> list:
        """A reference vector: '+(v)' or a point, relative to base."""
        if self.is_op("+"):
            self.next()
            return self.point3()
        p = self.point3()
        return [a - b for a, b in zip(p, base)]

    def range_(self) -> tuple:
        t = self.expect_op("[", "to open a range [lo, hi]")
        lo = self.expr()
        self.expect_op(",", "in a range [lo, hi]")
        hi = self.expr()
        self.expect_op("]", "to close a range [lo, hi]")
        if lo > hi:
            raise self.error(f"empty range [{num(lo)}, {num(hi)}]", t)
        return (lo, hi), t

    def avoid_limits(self, j: Joint):
        if self.is_kw("AVOID"):
            t = self.next()
            self.expect_kw("LIMITS")
            if not (self.tok.kind in ("kw", "sec", "eof") or self.tok.kind == "id"):
                self.expr()
            self.notes.append(("'avoid limits' (a cost for CuikSuite's planners) is ignored",
                               t))

    def dynamics(self):
        for kws in (("VELOCITY",), ("ACCELERATION",), ("EFFORT", "TORQUE", "FORCE"),
                    ("COST",), ("FRICTION",), ("DAMPING",)):
            if self.is_kw(*kws):
                self.next()
                self.expr()

    def joint(self):
        kw = self.next()
        kind = kw.text.lower()
        if kind in ("spring", "xyspring", "c_cable", "c_spring", "c_leg"):
            raise self.error(f"'{kind}' (a tensegrity element: a force, not a kinematic "
                             "constraint) has no MBSL counterpart", kw)
        coupled = None
        if kind == "crevolute":
            # readworld.y, crevolute_joint: right after a revolute or crevolute joint; coupled
            # with the last joint before it that is not a crevolute, a revolute
            if not self.prev_revolute:
                raise self.error("a crevolute joint needs a revolute joint right before it "
                                 "(CuikSuite's reader refuses it too)", kw)
            coupled = next(j for j in reversed(self.joints) if j.coupled is None)
            if coupled.kind != "revolute":
                raise self.error("a chain of crevolute joints must start at a revolute joint "
                                 "(CuikSuite refuses it too)", kw)
            kind = "revolute"
        self.prev_revolute = kind == "revolute"
        name = None
        if kind in ("sph_sph", "sph_prs_sph"):
            if self.is_op(":"):
                # readworld.y: sph_sph_joint: _SPH_SPH _IDENTIFIER ':' ... (a syntax error)
                raise self.error(f"a {kind} joint needs a name, '{kind} NAME: ...' (CuikSuite's "
                                 "reader refuses it unnamed too: its grammar wants the name)")
            name = self.ident(f"the name of the {kind} joint")
        self.expect_op(":", f"after '{kind}'")
        j = Joint(kind, kw, kw, (), [], name=name.text if name else None, coupled=coupled)
        self.joints.append(j)
        if kind == "fix":
            a = self.link_ref("the first of a fix joint")
            b = self.link_ref("the second of a fix joint")
            j.links = (a, b)
            j.transform = self.transforms()
        elif kind in ("revolute", "prismatic", "universal"):
            a = self.link_ref(f"the first of a {kind} joint")
            p0 = self.jpoint(kw)
            p1 = self.pointp(p0)
            b = self.link_ref(f"the second of a {kind} joint")
            p2 = self.jpoint(kw)
            p3 = self.pointp(p2)
            j.links, j.points = (a, b), [p0, p1, p2, p3]
            if kind == "prismatic":
                self.expect_kw("RANGE", "(a prismatic joint needs its range)")
                j.range, j.range_token = self.range_()
                self.avoid_limits(j)
            elif kind == "revolute":
                if self.is_kw("RANGE"):
                    self.next()
                    j.range, j.range_token = self.range_()
                    if self.is_kw("REFERENCE"):
                        self.next()
                    j.refs = [self.rpointp(p0), self.rpointp(p2)]
                    self.avoid_limits(j)
                elif self.is_kw("REFERENCE"):
                    self.next()
                    j.refs = [self.rpointp(p0), self.rpointp(p2)]
            else:
                if self.is_kw("RANGE"):
                    t = self.next()
                    r1, _ = self.range_()
                    s1 = self.rpointp(p0)
                    r2, _ = self.range_()
                    t2 = self.rpointp(p2)
                    j.range, j.range_token, j.ranges2, j.refs = r1, t, r2, [s1, t2]
                    self.avoid_limits(j)
                elif self.is_kw("REFERENCE"):
                    self.next()
                    j.refs = [self.rpointp(p0), self.rpointp(p2)]
        elif kind == "spherical":
            a = self.link_ref("the first of a spherical joint")
            p0 = self.jpoint(kw)
            b = self.link_ref("the second of a spherical joint")
            p2 = self.jpoint(kw)
            j.links, j.points = (a, b), [p0, None, p2, None]
            if self.is_kw("RANGE"):
                t = self.next()
                self.expect_op("[", "to open a spherical joint's range [angle]")
                j.cone = self.expr()
                self.expect_op("]", "to close a spherical joint's range [angle]")
                j.range_token = t
                j.refs = [self.rpointp(p0), self.rpointp(p2)]
                self.avoid_limits(j)
        elif kind in ("sph_sph", "sph_prs_sph"):
            a = self.link_ref(f"the first of a {kind} joint")
            p0 = self.jpoint(kw)
            b = self.link_ref(f"the second of a {kind} joint")
            p2 = self.jpoint(kw)
            j.links, j.points = (a, b), [p0, None, p2, None]
            if kind == "sph_sph":
                self.expect_kw("LENGTH", f"(the length of {name.text})")
                lt = self.last
                j.length = self.expr()
                if not j.length > 0:
                    raise self.error(f"the length of '{name.text}' must be positive, got "
                                     f"{num(j.length)}", lt)
            else:
                self.expect_kw("RANGE", f"(the range of {name.text}'s length)")
                j.range, j.range_token = self.range_()
            self.expect_kw("RADIUS")
            self.expr()
            self.shape_tail()
            if kind == "sph_sph":
                self.link_dynamics()
        elif kind == "in_patch":
            a = self.link_ref("the first of an in_patch joint")
            p0 = self.jpoint(kw)
            p1 = self.pointp(p0)
            b = self.link_ref("the patch's link")
            pts = [self.jpoint(kw) for _ in range(4)]
            j.links, j.points = (a, b), [p0, p1] + pts
            self.avoid_limits(j)
        self.dynamics()
        j.end = self.last


def parse_world(text: str, file: str) -> World:
    return _Parser(text, file).parse()


#: How deep includes may nest (CuikSuite's lexer has a fixed MAX_INCLUDES and stops with
#: "Includes nested too deeply. A loop of includes?"); a cycle is found before, by name.
#: CuikSuite's prefixes double in length at each level (see included_tokens): 10 levels
#: make names of a few thousand characters at most.
MAX_INCLUDE_DEPTH = 10


def included_tokens(item: Token, string: Token, top: str) -> list:
    """The tokens of the file an [INCLUDE] item names, as CuikSuite reads it (readworld.l,
    Switch2File): the file's path relative to the directory of the top .world file (as
    CuikSuite's GetFilePath(rw_filename), for nested includes too), every identifier of it
    prefixed with 'PREFIX__' (an include inside an include: 'OUTER_PREFIX__'), its tokens
    located in their own file. A file that includes itself, directly or not, is a located
    error (CuikSuite would loop until its include stack overflows)."""
    path = os.path.join(os.path.dirname(top), string.text)
    chain = item.chain or (os.path.realpath(top),)
    real = os.path.realpath(path)
    where = string.span(top)
    if real in chain:
        names = [os.path.basename(f) for f in chain] + [os.path.basename(real)]
        raise MbslError("[INCLUDE] cycle: " + " includes ".join(names), where)
    if len(chain) > MAX_INCLUDE_DEPTH:
        raise MbslError(f"[INCLUDE]s nested more than {MAX_INCLUDE_DEPTH} deep", where)
    if not os.path.isfile(path):
        raise MbslError(f"cannot open the included file '{string.text}' (looked for {path}, "
                        "relative to the top .world file's folder, as CuikSuite does)", where)
    check_size(path)
    with open(path, "rb") as f:
        text = decode(f.read())
    # the prefix: the item's name in the top file; inside an include, CuikSuite's lexer
    # has already prefixed the item's name ('OUTER__NAME') and Switch2File puts the outer
    # prefix and '_' before it: 'OUTER_OUTER__NAME'
    prefix = f"{item.prefix}_{item.text}" if item.prefix else item.text
    out = []
    for t in lex(text, path)[:-1]:
        t.file, t.chain, t.prefix = path, chain + (real,), prefix
        if t.kind == "id":
            t.text = f"{prefix}__{t.text}"
        out.append(t)
    return out, path, text


# ------------------------------------------------------------------ geometry

def _norm(v) -> float:
    return math.sqrt(sum(x * x for x in v))


def _unit(v):
    n = _norm(v)
    return [x / n for x in v]


def _dot(p, q) -> float:
    return sum(a * b for a, b in zip(p, q))


def _clean(v):
    """Round-off noise of a computed unit vector or matrix entry (1e-15) snapped to 0, ±1."""
    out = []
    for x in v:
        for target in (0.0, 1.0, -1.0):
            if abs(x - target) <= 1e-14:
                x = target
        out.append(x + 0.0)
    return out


def _turn(x, y):
    """The smallest rotation S with S·x = y (unit vectors)."""
    c = _dot(x, y)
    if c > 1 - 1e-15:
        return [row[:] for row in IDENTITY]
    if c < -1 + 1e-15:
        # half a turn about any axis perpendicular to x
        k = min(range(3), key=lambda i: abs(x[i]))
        e = [0.0, 0.0, 0.0]
        e[k] = 1.0
        a = _unit(_cross(x, e))
        return _axis_rotation(a, math.pi)
    a = _unit(_cross(x, y))
    return _axis_rotation(a, math.atan2(_norm(_cross(x, y)), c))


def _is_identity(m) -> bool:
    return all(abs(m[i][k] - (1.0 if i == k else 0.0)) <= 1e-15 for i in range(3)
               for k in range(3))


# ------------------------------------------------------------------ the import

@dataclass
class Imported:
    """The MBSL text of a .world file (see urdf.Imported)."""

    text: str
    robot: str
    notes: tuple
    line_spans: dict
    robot_span: Span
    # for tests and draw: link -> (MBSL body, M, t): the link's frame = body frame · M,
    # its origin = body origin + body frame · t
    placement: dict = field(default_factory=dict)
    ground: str = ""
    mbsl_names: dict = field(default_factory=dict)  # link -> MBSL body or point name
    plane: Optional["Plane"] = None  # a planar import: its plane (else spatial)
    # the links' drawn geometry, for Mechanism.shapes: (kind, body, radius, points in the
    # body's frame, label); see _Writer.write_shapes
    shapes: tuple = ()
    # the texts of the [INCLUDE]d files, by path (their diagnostics' excerpts)
    sources: dict = field(default_factory=dict)


_AXES = {(0, 0, 1): "z", (0, 0, -1): "-z", (0, 1, 0): "y", (0, -1, 0): "-y", (1, 0, 0): "x",
         (-1, 0, 0): "-x"}


@dataclass
class Plane:
    """The plane of a planar import, in the world frame: MBSL's planar (x, y) of a point p
    (in any body's frame) are (e1·p, e2·p), its angles turn about normal = e1 × e2, and
    heights[body] is the constant coordinate of the body's origin along the normal (a
    body's frame turns about the normal alone)."""

    e1: list
    e2: list
    normal: list
    heights: dict = field(default_factory=dict)

    @staticmethod
    def about(n) -> "Plane":
        """The plane perpendicular to n: for a world axis, the two others in order (x–y
        about +z, x–z about -y, y–z about +x), so that a file's coordinates read as they are
        in the plane."""
        k = max(range(3), key=lambda i: abs(n[i]))
        e = [[1.0 if i == m else 0.0 for i in range(3)] for m in range(3)]
        if abs(abs(n[k]) - 1) <= TOL:
            a, b = [e[m] for m in range(3) if m != k]
            return Plane(a, b, _cross(a, b))
        normal = _unit(n)
        e1 = _unit(_cross(e[min(range(3), key=lambda i: abs(n[i]))], normal))
        return Plane(e1, _cross(normal, e1), normal)

    def project(self, p) -> list:
        return _clean([_dot(self.e1, p), _dot(self.e2, p)])

    def name(self, v) -> str:
        key = tuple(int(x) if x in (0.0, 1.0, -1.0) else None for x in _clean(v))
        return _AXES.get(key, vec(v))

    def comment(self) -> list:
        x, y = self.name(self.e1), self.name(self.e2)
        n = self.name(self.normal)
        return [f"# Planar: every revolute axis is ±{n.lstrip('-')} and prismatic joints slide "
                "across it, so the",
                f"# linkage moves in a plane: MBSL's (x, y) are world ({x}, {y}), its angles "
                f"turn about {n}",
                "# (where a joint's axis is the opposite, CuikSuite's angle is minus ours)."]


def decode(data: bytes) -> str:
    """The text of a .world file: UTF-8, else Latin-1 (CuikSuite's examples have accented
    names in comments; its reader takes bytes)."""
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return data.decode("latin-1")


def check_size(path: str) -> None:
    """Refuse a file over MAX_BYTES before reading it."""
    from .mbs import check_file_size
    check_file_size(path, MAX_BYTES, ".world")


def import_text(text: str, file: str, roles: Optional[dict] = None,
                wanted: Optional[set] = None) -> Imported:
    """The MBSL mechanism of a .world file. roles: {"output": [...], "input": [...],
    "wrt": [...]} quantities (command line) written into the text. A link folded into
    another body by 'fix' becomes a point (its origin) where the roles or ``wanted`` (the
    names the command line uses) name it: an unused point would be a warning."""
    world = parse_world(text, file)
    names = set(wanted or ())
    for qs in (roles or {}).values():
        names |= {re.split(r"[.,]", q.strip())[0] for q in qs}
    return _Writer(world, file, roles or {}, names).write()


class _Writer:
    def __init__(self, world: World, file: str, roles: dict, wanted: set = frozenset()):
        self.wanted = wanted
        self.w = world
        self.file = file
        self.roles = roles
        self.lines: list[str] = []
        self.spans: dict[int, Span] = {}
        self.notes: list[Diagnostic] = []
        self.centres: dict[str, float] = {}  # joint -> the centre of its angle's limit

    def span(self, t: Token, end: Optional[Token] = None) -> Span:
        s = t.span(self.file)
        if end is not None and end.line == t.line and end.file == t.file:
            s = s.to(end.span(self.file))
        return s

    def error(self, message: str, t: Token, notes=()) -> MbslError:
        return MbslError(message, self.span(t), notes)

    def emit(self, text: str, t: Optional[Token] = None, comment: str = "",
             end: Optional[Token] = None) -> None:
        if t is not None:
            comment = t.where() + (f": {comment}" if comment else "")
            self.spans[len(self.lines) + 1] = self.span(t, end)
        self.lines.append(text + (f"  # {comment}" if comment and text else
                                  f"# {comment}" if comment else ""))

    def write(self) -> Imported:
        w = self.w
        if not w.links:
            raise MbslError("no [LINKS]: a mechanism needs links (the first is the ground)",
                            file=self.file)
        for j in w.joints:
            for what, t in j.extra:
                raise self.error(f"{what} cannot be expressed", t)
            if j.coupled is not None:
                self.check_coupling(j)
            if j.kind == "universal" and j.range is not None and \
                    (_one_value(j.range) or _one_value(j.ranges2)):
                self.universal_held(j)
            if j.kind in ("revolute", "prismatic", "sph_prs_sph") and j.range is not None \
                    and j.range[1] - j.range[0] <= 1e-12 * max(1.0, abs(j.range[0])):
                self.hold_still(j)
        ground = w.links[0].name
        names = _Names()
        # fix joints fold links into bodies: placement[link] = (root link, R, t)
        placement = {l.name: (l.name, [r[:] for r in IDENTITY], [0.0, 0.0, 0.0])
                     for l in w.links}
        parent = {l.name: l.name for l in w.links}

        def root(n):
            while parent[n] != n:
                n = parent[n]
            return n

        fixes = [j for j in w.joints if j.kind == "fix"]
        pending = list(fixes)
        redundant = []
        # breadth first from the ground, so that a link fixed to the ground joins it
        progress = True
        while pending and progress:
            progress = False
            for j in list(pending):
                (a, _), (b, _) = j.links
                ra, rb = root(a), root(b)
                r, t = j.transform
                if ra == rb:
                    # both on one body already: consistent or an error
                    _, ma, ta = placement[a]
                    _, mb, tb = placement[b]
                    want_m = _matmul(ma, r)
                    want_t = [x + y for x, y in zip(ta, _apply(ma, t))]
                    if max(abs(want_m[i][k] - mb[i][k]) for i in range(3) for k in range(3)) \
                            > TOL or max(abs(x - y) for x, y in zip(want_t, tb)) > TOL:
                        raise self.error(f"fix joint between '{a}' and '{b}' contradicts the "
                                         "other fix joints that already hold them together",
                                         j.token)
                    redundant.append(j)
                    pending.remove(j)
                    progress = True
                    continue
                # attach the side that is not the ground's body under the other
                if rb == root(ground) or (ra != root(ground) and False):
                    child_root, child_link, par_link = ra, a, b
                    inv = True
                else:
                    child_root, child_link, par_link = rb, b, a
                    inv = False
                _, mp, tp = placement[par_link]
                if not inv:
                    m_child = _matmul(mp, r)  # child link's frame in the root's
                    t_child = [x + y for x, y in zip(tp, _apply(mp, t))]
                else:
                    rt = _transpose(r)
                    m_child = _matmul(mp, rt)
                    t_child = [x + y for x, y in zip(tp, _apply(m_child, [-v for v in t]))]
                # re-express every link of child_root's group
                _, m_old, t_old = placement[child_link]
                # link frame in new root = m_child; in old root = m_old
                # so old root frame in new root: G = m_child·m_oldᵀ, origin g
                g = _matmul(m_child, _transpose(m_old))
                g_t = [x - y for x, y in zip(t_child, _apply(g, t_old))]
                new_root = root(par_link)
                for n in w.links:
                    if root(n.name) == child_root:
                        _, m, tt = placement[n.name]
                        placement[n.name] = (new_root, _matmul(g, m),
                                             [x + y for x, y in zip(g_t, _apply(g, tt))])
                parent[child_root] = new_root
                pending.remove(j)
                progress = True
        bodies = {}  # root link -> MBSL body name
        gr = root(ground)
        # the MBSL names
        link_names = {}
        for l in w.links:
            if root(l.name) == gr and l.name == ground:
                continue
            if root(l.name) == l.name:
                bodies[l.name] = names.take(l.name, "body", "link")
        for l in w.links:
            if root(l.name) != l.name or l.name == ground:
                link_names[l.name] = names.take(l.name, "point", "link") \
                    if l.name != ground else "ground"
            else:
                link_names[l.name] = bodies[l.name]
        if gr != ground:  # pragma: no cover - the ground's group roots at the ground
            raise AssertionError(gr)
        body_of = {l.name: ("ground" if root(l.name) == gr else bodies[root(l.name)])
                   for l in w.links}
        # frames: C per body (its frame = root link's frame · C); M_link = Cᵀ·R_link
        kin = [j for j in w.joints if j.kind != "fix"]
        joint_names = {}
        k = 0
        for j in kin:
            k += 1
            base = j.name if j.name else f"j{k}"
            joint_names[id(j)] = names.take(base, "joint", "joint")
        c_of = {"ground": [r[:] for r in IDENTITY]}
        order = {"prismatic": 0, "revolute": 1, "universal": 2, "spherical": 3}

        def m_of(link):
            _, r, _ = placement[link]
            return _matmul(_transpose(c_of[body_of[link]]), r)

        def axis_in(link, n):
            return _clean(_apply(m_of(link), n))

        tree = set()
        edges = []  # the tree's joints, (joint, known link, new link), in order
        while True:
            cand = [j for j in kin if j.kind in order
                    and (body_of[j.links[0][0]] in c_of) != (body_of[j.links[1][0]] in c_of)]
            if not cand:
                break
            j = min(cand, key=lambda j: (order[j.kind], kin.index(j)))
            tree.add(id(j))
            (a, _), (b, _) = j.links
            known, new = (a, b) if body_of[a] in c_of else (b, a)
            edges.append((j, known, new))
            first = known == a
            _, r_new, _ = placement[new]
            if j.kind == "spherical":
                c = [r[:] for r in IDENTITY]
            elif j.kind == "prismatic":
                c = _matmul(r_new, _transpose(m_of(known)))
            else:
                n_known = _unit(_vsub(j.points[1], j.points[0]) if first
                                else _vsub(j.points[3], j.points[2]))
                n_new = _unit(_vsub(j.points[3], j.points[2]) if first
                              else _vsub(j.points[1], j.points[0]))
                x = _apply(r_new, n_new)
                y = _apply(m_of(known), n_known)
                if j.kind == "revolute":
                    s = _turn(_unit(x), _unit(y))
                elif abs(_dot(x, y)) <= TOL:
                    s = [r[:] for r in IDENTITY]
                else:
                    # universal: turn the new link's axis onto the reference of zero angle
                    # (perpendicular to the known's), or any perpendicular
                    z = _cross(y, x)
                    target = _unit(_cross(z, y)) if _norm(z) > TOL else \
                        _unit(_cross(y, [1.0, 0.0, 0.0] if abs(y[0]) < 0.9 else
                                     [0.0, 1.0, 0.0]))
                    s = _turn(_unit(x), target)
                c = _transpose(s)
            c_of[body_of[new]] = [[v for v in row] for row in c]
        reached = set(c_of)
        # bodies not reached by a joint of the tree: their own frames (floating)
        for l in w.links:
            c_of.setdefault(body_of[l.name], [r[:] for r in IDENTITY])
        self.body_of, self.m_of, self.placement = body_of, m_of, placement
        self.assembled = self.assemble(kin, tree, edges, c_of)
        self.plane = plane = self.find_plane(kin, set(body_of.values()) - reached)
        # ---- text
        mech = re.sub(r"[^A-Za-z0-9_]", "_", os.path.splitext(os.path.basename(self.file))[0])
        if not mech or not mech[0].isalpha() or mech in names.reserved:
            mech = "world_" + mech
        self.emit(f"# Imported by mbslc from {os.path.basename(self.file)} (CuikSuite): "
                  f"link '{ground}', the first of [LINKS], is the ground.")
        self.emit("# Each body's frame is its link's frame times a constant rotation C (given")
        self.emit("# below where it is not the identity), so that joint axes agree in both")
        self.emit("# bodies' frames; links joined by 'fix' are one body.")
        if self.assembled:
            self.emit("# The file's links are drawn in a pose that does not close the loops of "
                      "its joints")
            lines = [j.token.where().replace("line ", "") for j in self.assembled]
            self.emit(f"# at line{'s' if len(lines) > 1 else ''} " + ", ".join(lines)
                      + ": the frames here are those of an assembled configuration (found")
            self.emit("# numerically), where every joint's axes agree.")
        if plane is not None:
            for line in plane.comment():
                self.emit(line)
        self.emit(f"mechanism {mech}")
        self.emit("planar" if plane is not None else "spatial")
        joined = set()
        for j in w.joints:
            for (n, _) in j.links:
                joined.add(n)
        shapes_skipped = []
        for l in w.links:
            if l.name == ground:
                self.emit("", l.token, f"link '{ground}': the ground")
                continue
            if root(l.name) == l.name:
                c = c_of[body_of[l.name]]
                self.emit(f"body {bodies[l.name]}", l.token,
                          "" if _is_identity(c) else f"C = {_mat(c)}")
            for kind, t, *_ in l.shapes:
                if kind not in DRAWN:
                    shapes_skipped.append((kind, t))
        for l in w.links:
            if root(l.name) != l.name or l.name == ground:
                if l.name == ground or not ({l.name, link_names[l.name]} & self.wanted):
                    continue
                p = self.local(l.name, [0.0, 0.0, 0.0])
                fix = next(j for j in w.joints if j.kind == "fix" and l.name in
                           (j.links[0][0], j.links[1][0]))
                self.emit(f"point {link_names[l.name]} = {body_of[l.name]}{self.vec(p)}", l.token,
                          f"link '{l.name}' fixed to {body_of[l.name]} ({fix.token.where()}):"
                          " its origin")
        shapes = self.write_shapes(body_of)

        def on_loop(j):
            """Whether j's bodies are joined without it (j lies on a loop)."""
            seen, todo = {body_of[j.links[0][0]]}, [body_of[j.links[0][0]]]
            while todo:
                b = todo.pop()
                for k in kin:
                    if k is j:
                        continue
                    ends = {body_of[k.links[0][0]], body_of[k.links[1][0]]}
                    if b in ends:
                        for e in ends - seen:
                            seen.add(e)
                            todo.append(e)
            return body_of[j.links[1][0]] in seen

        limits = []
        snapped = []  # universal joints whose axes were made exactly perpendicular
        for j in kin:
            name = joint_names[id(j)]
            (a, ta), (b, tb) = j.links
            ba, bb = body_of[a], body_of[b]
            if ba == bb:
                raise self.error(f"{j.kind} joint between '{a}' and '{b}', which fix joints "
                                 "already hold together", j.token)
            ea = f"{ba}{self.vec(self.local(a, j.points[0]))}"
            eb = f"{bb}{self.vec(self.local(b, j.points[2]))}"
            desc = f"{j.token.text.lower() if j.coupled else j.kind} {a} -- {b}"
            if j.kind in ("revolute", "universal"):
                n0 = _unit(_vsub(j.points[1], j.points[0]))
                n1 = _unit(_vsub(j.points[3], j.points[2]))
                if min(_norm(_vsub(j.points[1], j.points[0])),
                       _norm(_vsub(j.points[3], j.points[2]))) < TOL:
                    raise self.error(f"{j.kind} joint with a null axis (its two points on a "
                                     "link coincide)", j.token)
                a0, a1 = axis_in(a, n0), axis_in(b, n1)
            if j.kind == "revolute":
                if max(abs(x - y) for x, y in zip(a0, a1)) > TOL:
                    raise self.error(
                        f"revolute joint between '{a}' and '{b}' closes a loop that cannot "
                        f"close: its axis is {vec(a0)} in {ba}'s frame but {vec(a1)} in "
                        f"{bb}'s (the frames the spanning tree gave them), and no turn of the "
                        "loop's joints makes them agree (searched numerically)", j.token)
                sign = 1
                # a limited joint on a loop: its angle a variable (a loop-closing joint has
                # none unless 'as' names it)
                named = f" as (c_{name}, s_{name})" if j.range is not None \
                    and j.range[1] - j.range[0] < 2 * math.pi - 1e-12 and on_loop(j) else ""
                if plane is not None:
                    sign = 1 if _dot(a0, plane.normal) > 0 else -1
                    self.emit(f"revolute {name}: {ea} -- {eb}{named}", j.token, desc + (
                        "" if sign > 0 else f" (axis {plane.name(a0)}: CuikSuite's angle is "
                        "minus ours)"), j.end)
                else:
                    self.emit(f"revolute {name}: {ea} -- {eb} axis {vec(a0)}{named}", j.token,
                              desc, j.end)
                if j.range is not None:
                    limits.append((j, name, self.revolute_limit(j, name, a0, a, b, sign)))
            elif j.kind == "prismatic":
                ma, mb = m_of(a), m_of(b)
                if max(abs(ma[i][k] - mb[i][k]) for i in range(3) for k in range(3)) > TOL:
                    raise self.error(
                        f"prismatic joint between '{a}' and '{b}' closes a loop that cannot "
                        "close: its bodies' frames (as the spanning tree gave them) are not "
                        "parallel, and no turn of the loop's joints makes them so (searched "
                        "numerically)", j.token)
                d = _vsub(j.points[1], j.points[0])
                if _norm(d) < TOL:
                    raise self.error("prismatic joint with a null axis", j.token)
                along = _clean(_apply(ma, _unit(d)))
                self.emit(f"prismatic {name}: {ea} -- {eb} along {self.vec(along)}", j.token,
                          desc, j.end)
                lo, hi = j.range
                limits.append((j, name, f"limit {name} in [{num(lo)}, {num(hi)}]"))
            elif j.kind == "spherical":
                self.emit(f"spherical {name}: {ea} -- {eb}", j.token, desc, j.end)
                if j.cone is not None:
                    limits += self.cone_limit(j, name, names)
            elif j.kind == "universal":
                if abs(_dot(a0, a1)) > TOL and id(j) not in tree:
                    raise self.error(
                        f"universal joint between '{a}' and '{b}' closes a loop that cannot "
                        "close: its axes are not perpendicular in the bodies' frames, and no "
                        "turn of the loop's joints makes them so (searched numerically)",
                        j.token)
                t0, t1, off = self.perpendicular_axes(j, a0, a1)
                if off:
                    snapped.append((name, off, j.token))
                self.emit(f"universal {name}: {ea} -- {eb} axes {t0}, {t1}", j.token,
                          desc, j.end)
                if j.range is not None:
                    limits += self.universal_limits(j, name, a0, a1, a, b)
            elif j.kind == "sph_sph":
                self.emit(f"rod {name}: {ea} -- {eb} length {num(j.length)}", j.token,
                          f"sph_sph {j.name}", j.end)
            elif j.kind == "sph_prs_sph":
                self.emit(f"leg {name}: {ea} -- {eb}", j.token, f"sph_prs_sph {j.name}", j.end)
                lo, hi = j.range
                limits.append((j, name, f"limit {name} in [{num(lo)}, {num(hi)}]"))
            elif j.kind == "in_patch":
                d = _vsub(j.points[1], j.points[0])
                if _norm(d) < TOL:
                    raise self.error("in_patch joint with a null normal (its two points on "
                                     f"'{a}' coincide; CuikSuite refuses it too)", j.token)
                normal = axis_in(a, _unit(d))
                corners = ", ".join(self.vec(self.local(b, c)) for c in j.points[3:6])
                self.emit(f"patch {name}: {ea} -- {eb} normal {self.vec(normal)} corners "
                          f"{corners}", j.token, f"in_patch {a} -- {b}: the patch's "
                          f"coordinates {name}_u, {name}_v", j.end)
        for j, name, text in limits:
            if text:
                self.emit(text, j.range_token, f"the range of {name}")
        for j in kin:
            if j.coupled is not None:
                name, other = joint_names[id(j)], joint_names[id(j.coupled)]
                self.emit(f"eq {_cos_off(name, self.centres[name])} = "
                          f"{_cos_off(other, self.centres[other])}", j.token,
                          f"crevolute {name} coupled with {other} (line {j.coupled.token.line}): "
                          "the cosines of their angles off their ranges' centres agree", j.end)
        for role in ("input", "output"):
            if self.roles.get(role):
                self.emit(f"{role} " + ", ".join(self.roles[role]), None,
                          f"from the command line (--{role})")
        if self.roles.get("wrt"):
            self.emit("singular wrt " + ", ".join(self.roles["wrt"]), None,
                      "from the command line (--wrt)")
        # notes
        span0 = Span.point(self.file, 1, 1)
        for what, t in w.ignored:
            self.notes.append(_note(f"{what} ignored (collision checking is not kinematics)",
                                    self.span(t)))
        for message, t in w.notes:
            self.notes.append(_note(message, self.span(t)))
        if shapes_skipped:
            kinds = sorted({k for k, _ in shapes_skipped})
            self.notes.append(_note("link geometry ignored: " + ", ".join(kinds)
                                    + " (drawing only; meshes are not read)",
                                    self.span(shapes_skipped[0][1])))
        if snapped:
            worst = max(off for _, off, _ in snapped)
            self.notes.append(_note(
                "the axes of universal joint" + ("s " if len(snapped) > 1 else " ")
                + ", ".join(f"'{n}'" for n, _, _ in snapped) + " are perpendicular only up to "
                f"rounding (cosine {worst:.1g}): the second axis written exactly "
                "perpendicular to the first (within its rounding)", self.span(snapped[0][2])))
        for j in redundant:
            self.notes.append(_note("fix joint repeats what other fix joints say: ignored",
                                    self.span(j.token)))
        lonely = [l for l in w.links if l.name not in joined and l.name != ground]
        if lonely:
            self.notes.append(_note("links joined to nothing (free bodies): " + ", ".join(
                f"'{l.name}'" for l in lonely), self.span(lonely[0].token)))
        if names.renames:
            self.notes.append(_note("renamed to valid MBSL names: " + ", ".join(
                f"'{a}' -> '{b}'" for _, a, b in names.renames), span0))
        robot_span = self.span(w.links[0].token)
        return Imported("\n".join(self.lines) + "\n", mech, tuple(self.notes), self.spans,
                        robot_span, {l.name: (body_of[l.name], m_of(l.name),
                                              self.local(l.name, [0.0, 0.0, 0.0]))
                                     for l in w.links},
                        ground, link_names, plane, shapes, dict(w.sources))

    def write_shapes(self, body_of: dict) -> tuple:
        """The links' cylinders, spheres, boxes and lines, as comments of the text (MBSL has
        no shapes) and as the drawing's shapes (Imported.shapes): (kind, body, radius,
        points in the body's frame as the text writes them, label). A cylinder or a line
        is its two points, a sphere its centre, a box its eight corners (the box is along
        its link's axes: turned in the body's frame where C is not the identity)."""
        out = []
        for l in self.w.links:
            for kind, t, radius, p, q in l.shapes:
                if kind not in DRAWN:
                    continue
                if kind == "box":
                    corners = [[(p, q)[(k >> i) & 1][i] for i in range(3)] for k in range(8)]
                else:
                    corners = [p] if q is None else [p, q]
                local = [tuple(self.plane.project(self.local(l.name, c)) if self.plane
                               else self.local(l.name, c)) for c in corners]
                body = body_of[l.name]
                where = (" -- " if kind != "box" else ", ").join(
                    f"{body}{vec(c)}" for c in (local if kind != "box" else
                                                     [local[0], local[7]]))
                if kind == "box":
                    where = f"corners {where}"
                size = f" radius {num(radius)}" if radius is not None else ""
                if not out:
                    self.emit("# The links' geometry, for drawing: MBSL has no shapes, so "
                              "they are comments here;")
                    self.emit(f"# 'mbslc draw {os.path.basename(self.file)}' draws them.")
                self.emit("", t, f"link '{l.name}': {kind}{size} {where}")
                out.append((kind, body, radius, tuple(local),
                            f"{kind} of {l.name} ({t.where()})"))
        return tuple(out)

    def hold_still(self, j: Joint) -> None:
        """A joint whose range is one value is held still (CuikSuite's cosine of the angle
        off the centre in [1, 1], a slide of one length): a revolute or prismatic one
        becomes a 'fix' joint at that angle or length, a sph_prs_sph leg a rod of that
        length, with a note. R_B = R_A·Q and B's origin at A's + R_A·t, where for a
        revolute joint Q takes n1 to n0 and turns r1 to r0 turned by the angle about n0
        (the angle from R_A·r0 to R_B·r1 about the axis is the value), and t = p0 - Q·p2."""
        value = j.range[0]
        p0, p1, p2, p3 = j.points[:4] if j.kind != "sph_prs_sph" else (j.points[0], None,
                                                                        j.points[2], None)
        if j.kind == "sph_prs_sph":
            if not value > 0:
                raise self.error(f"the range of '{j.name}' is one value, {num(value)}: a leg "
                                 "of no length", j.range_token)
            j.kind, j.length, j.range = "sph_sph", value, None
            what = f"a rod of length {num(value)}"
        elif j.kind == "prismatic":
            n0 = _unit(_vsub(p1, p0))
            t = _vsub([a + value * b for a, b in zip(p0, n0)], p2)
            j.kind, j.transform = "fix", ([r[:] for r in IDENTITY], t)
            what = f"a fix joint at {num(value)} along its axis"
        else:
            n0, n1 = _unit(_vsub(p1, p0)), _unit(_vsub(p3, p2))
            r0, r1 = _unit(j.refs[0]), _unit(j.refs[1])
            if abs(_dot(r0, n0)) > 1e-6 or abs(_dot(r1, n1)) > 1e-6:
                raise self.error("a reference vector is not perpendicular to the joint's axis "
                                 "(CuikSuite refuses it too)", j.range_token)
            frame0 = _transpose([n0, r0, _cross(n0, r0)])  # columns
            frame1 = [n1, r1, _cross(n1, r1)]  # rows: its transpose
            q = _matmul(_axis_rotation(n0, value), _matmul(frame0, frame1))
            j.kind, j.transform = "fix", (q, _vsub(p0, _apply(q, p2)))
            what = f"a fix joint at the angle {num(value)}"
        self.w.notes.append((f"a range of one value holds this joint still: imported as {what}",
                             j.range_token))

    def universal_held(self, j: Joint) -> None:
        """A universal joint with a range of one value holds one of its angles still: it is
        a revolute joint about its other axis (joint.c: θ1, the angle from R_A·r0 to R_B·n1
        about R_A·n0, in the first range; θ2, from R_A·n0 to R_B·r1 about R_B·n1, in the
        second). θ1 = a: R_B·n1 = R_A·Rot(n0, a)·r0, a revolute joint whose axis is
        Rot(n0, a)·r0 on A and n1 on B, its angle θ2 (from R_A·n0 to R_B·r1 about it) in the
        second range. θ2 = b: R_A·n0 = R_B·Rot(n1, -b)·r1, a revolute joint about n0 on A
        and Rot(n1, -b)·r1 on B, its angle θ1 (from R_A·r0 to R_B·n1 about it) in the first
        range. A second range of one value then holds the revolute joint still (a fix)."""
        p0, p1, p2, p3 = j.points
        n0, n1 = _unit(_vsub(p1, p0)), _unit(_vsub(p3, p2))
        r0, r1 = _unit(j.refs[0]), _unit(j.refs[1])
        if abs(_dot(r0, n0)) > 1e-6 or abs(_dot(r1, n1)) > 1e-6:
            raise self.error("a reference vector is not perpendicular to its axis of the "
                             "universal joint (CuikSuite refuses it too)", j.range_token)
        if _one_value(j.range):
            value = j.range[0]
            axis = _apply(_axis_rotation(n0, value), r0)
            j.points = [p0, [a + b for a, b in zip(p0, axis)], p2, p3]
            j.range, j.refs = j.ranges2, [n0, r1]
            held = "first"
        else:
            value = j.ranges2[0]
            axis = _apply(_axis_rotation(n1, -value), r1)
            j.points = [p0, p1, p2, [a + b for a, b in zip(p2, axis)]]
            j.refs = [r0, n1]
            held = "second"
        j.kind, j.ranges2 = "revolute", None
        self.w.notes.append((f"a range of one value holds this universal joint's {held} angle "
                             f"still at {num(value)}: imported as a revolute joint about its "
                             "other axis", j.range_token))
        if _one_value(j.range):
            self.hold_still(j)

    def perpendicular_axes(self, j: Joint, a0, a1) -> tuple:
        """A universal joint's axes as the text writes them, exactly perpendicular (MBSL
        wants their dot product 0, exactly, of the numbers written), and the cosine
        between the computed ones where it was not 0 (else 0). The axes in the bodies'
        frames are computed from the file's numbers (its frames turned by C, an assembled
        configuration): perpendicular up to the rounding of that arithmetic, cosines of
        1e-16 or so. Within TOL (what the spanning tree and the assembly guarantee; beyond
        it the joint is not a universal joint: a located error), the second axis is
        written as a0 × w, w = a1 × a0 rounded to doubles: a finite decimal (products of
        decimals), exactly perpendicular to a0 as written, within rounding of a1's
        projection. MBSL normalises it."""
        from fractions import Fraction
        q0 = [Fraction(num(x)) for x in a0]
        q1 = [Fraction(num(x)) for x in a1]
        dot = sum(x * y for x, y in zip(q0, q1))
        if dot == 0:
            return vec(a0), vec(a1), 0.0
        cosine = float(dot) / (_norm(a0) * _norm(a1))
        if abs(cosine) > TOL:
            (a, _), (b, _) = j.links
            raise self.error(
                f"universal joint between '{a}' and '{b}': its axes are not perpendicular in "
                f"the bodies' frames (the cosine between them is {cosine:.3g}), and a "
                "universal joint's are", j.token)
        w = [Fraction(num(x)) for x in _cross(a1, a0)]
        exact = [q0[1] * w[2] - q0[2] * w[1], q0[2] * w[0] - q0[0] * w[2],
                 q0[0] * w[1] - q0[1] * w[0]]
        return vec(a0), "(" + ", ".join(_decimal(x) for x in exact) + ")", abs(cosine)

    def _axes(self, j: Joint) -> tuple:
        """A revolute or universal joint's axes in its two bodies' frames."""
        (a, _), (b, _) = j.links
        return (_apply(self.m_of(a), _unit(_vsub(j.points[1], j.points[0]))),
                _apply(self.m_of(b), _unit(_vsub(j.points[3], j.points[2]))))

    def loop_residual(self, j: Joint, fa, fb) -> list:
        """How far a joint off the tree is from holding, the bodies' frames turned by fa and
        fb (rotations of their frames): axes apart, not perpendicular, frames apart."""
        if j.kind == "revolute":
            x, y = self._axes(j)
            return _vsub(_apply(fa, x), _apply(fb, y))
        if j.kind == "universal":
            x, y = self._axes(j)
            return [_dot(_apply(fa, x), _apply(fb, y))]
        if j.kind == "prismatic":
            (a, _), (b, _) = j.links
            ma, mb = _matmul(fa, self.m_of(a)), _matmul(fb, self.m_of(b))
            return [ma[i][k] - mb[i][k] for i in range(3) for k in range(3)]
        return []

    def assemble(self, kin: list, tree: set, edges: list, c_of: dict) -> list:
        """Where a joint off the spanning tree does not hold in the tree's frames (the
        file's links are drawn in a pose that does not close its loops: a molecule's ring,
        two arms holding one object), find orientations of the bodies that close every loop,
        turning each body's frame by F about its tree joints (the tree's joint angles,
        Gauss-Newton from zero, then from random angles), and take the bodies' frames there:
        C := C·Fᵀ, so every joint's axes agree in its bodies' frames. Positions need no
        assembly (a joint's ends are points of its bodies' frames). The joints whose loops
        were closed, or [] where the tree's frames already close them."""
        closers = [j for j in kin if id(j) not in tree and j.kind in ("revolute", "universal",
                                                                         "prismatic")]
        for j in closers:
            if j.kind in ("revolute", "universal") and min(
                    _norm(_vsub(j.points[1], j.points[0])),
                    _norm(_vsub(j.points[3], j.points[2]))) < TOL:
                return []  # a null axis: an error below
        eye = [r[:] for r in IDENTITY]
        bad = [j for j in closers if max(map(abs, self.loop_residual(j, eye, eye)), default=0)
               > TOL]
        if not bad:
            return []
        import numpy as np
        sizes = {"revolute": 1, "universal": 2, "spherical": 3, "prismatic": 0}
        body_of = self.body_of
        params = []  # per edge: (joint, known body, new body, axes in the known's frame...)
        for j, known, new in edges:
            if j.kind in ("revolute", "universal"):
                x, y = self._axes(j)
                first = known == j.links[0][0]
                params.append((j.kind, body_of[known], body_of[new], x if first else y,
                               y if first else x))
            else:
                params.append((j.kind, body_of[known], body_of[new], None, None))
        n = sum(sizes[k] for k, *_ in params)

        def rot(axis, angle):
            return np.array(_axis_rotation(list(axis), float(angle)))

        def frames(theta):
            f = {"ground": np.eye(3)}
            k = 0
            for kind, known, new, x, y in params:
                base = f.get(known, np.eye(3))
                if kind == "revolute":
                    rel = rot(x, theta[k])
                elif kind == "universal":
                    rel = rot(x, theta[k]) @ rot(y, theta[k + 1])
                elif kind == "spherical":
                    w = theta[k:k + 3]
                    a = float(np.linalg.norm(w))
                    rel = rot(w / a, a) if a > 1e-300 else np.eye(3)
                else:
                    rel = np.eye(3)
                k += sizes[kind]
                f[new] = base @ rel
            return f

        def residual(theta):
            f = frames(theta)
            out = []
            for j in closers:
                fa = f.get(body_of[j.links[0][0]], np.eye(3))
                fb = f.get(body_of[j.links[1][0]], np.eye(3))
                out += self.loop_residual(j, fa.tolist(), fb.tolist())
            return np.array(out)

        from scipy.optimize import least_squares
        rng = np.random.default_rng(15)
        best = None
        for attempt in range(40):
            theta = np.zeros(n) if attempt == 0 else rng.uniform(-np.pi, np.pi, n)
            fit = least_squares(residual, theta, xtol=1e-15, ftol=1e-15, gtol=1e-15,
                                max_nfev=200 * (n + 1))
            worst = float(np.max(np.abs(residual(fit.x))))
            if best is None or worst < best[0]:
                best = (worst, fit.x)
            if worst < 1e-12:
                break
        if best[0] > 1e-12:
            return []  # the located error of the first joint that does not close, below
        f = frames(best[1])
        for body, fb in f.items():
            if body != "ground":
                c_of[body] = _matmul(c_of[body], _transpose(fb.tolist()))
        return bad

    def vec(self, p) -> str:
        """A point or direction of a body's frame as the text writes it: in a planar import,
        its coordinates in the plane."""
        return vec(p if self.plane is None else self.plane.project(p))

    def find_plane(self, kin: list, floating: set) -> Optional["Plane"]:
        """The plane of a planar linkage, or None. Planar: every joint is revolute or
        prismatic, every body is joined to the ground through them, every revolute axis is
        ±n in both its bodies' frames (one vector n for all; with the ground's frame the
        world's, every body's frame then turns about n alone, in every configuration), and
        every prismatic joint slides perpendicular to n between bodies of one orientation.
        Every body then keeps a constant height along n (its joints' ends coincide), found
        here along the joints; a joint whose ends are at different heights cannot close
        (an error)."""
        if floating or not kin or any(j.kind not in ("revolute", "prismatic") for j in kin):
            return None
        revs = [j for j in kin if j.kind == "revolute"]
        if not revs:
            return None

        def axes(j):
            out = []
            for link, (p, q) in ((j.links[0][0], (0, 1)), (j.links[1][0], (2, 3))):
                d = _vsub(j.points[q], j.points[p])
                if _norm(d) < TOL:
                    return None
                out.append(_clean(_apply(self.m_of(link), _unit(d))))
            return out

        first = axes(revs[0])
        if first is None:
            return None
        n = first[0]
        for j in kin:
            (a, _), (b, _) = j.links
            if j.kind == "revolute":
                got = axes(j)
                if got is None or any(min(_norm(_vsub(x, n)), _norm(_vsub(x, [-v for v in n])))
                                      > TOL for x in got):
                    return None
            else:
                ma, mb = self.m_of(a), self.m_of(b)
                d = _vsub(j.points[1], j.points[0])
                if _norm(d) < TOL or max(abs(ma[i][k] - mb[i][k]) for i in range(3)
                                         for k in range(3)) > TOL \
                        or abs(_dot(_apply(ma, _unit(d)), n)) > TOL:
                    return None
        plane = Plane.about(n)
        # heights along the normal: h(b) = h(a) + n·(end on a) - n·(end on b)
        steps = []
        for j in kin:
            (a, _), (b, _) = j.links
            ba, bb = self.body_of[a], self.body_of[b]
            dh = _dot(plane.normal, self.local(a, j.points[0])) - \
                _dot(plane.normal, self.local(b, j.points[2]))
            steps.append((j, ba, bb, dh))
        h = {"ground": 0.0}
        changed = True
        while changed:
            changed = False
            for j, ba, bb, dh in steps:
                if ba in h and bb not in h:
                    h[bb], changed = h[ba] + dh, True
                elif bb in h and ba not in h:
                    h[ba], changed = h[bb] - dh, True
        for j, ba, bb, dh in steps:
            if abs(h[ba] + dh - h[bb]) > 1e-9:
                raise self.error(
                    f"{j.kind} joint between '{j.links[0][0]}' and '{j.links[1][0]}' cannot "
                    f"close: every axis is {plane.name(n)}, and its two ends are "
                    f"{num(abs(h[ba] + dh - h[bb]))} apart along it in every configuration",
                    j.token)
        plane.heights = {b: (0.0 if abs(x) < 1e-15 else x) for b, x in h.items()}
        return plane

    def local(self, link: str, p) -> list:
        """A point of a link, in its MBSL body's frame: Cᵀ·(t + R·p)."""
        _, r, t = self.placement[link]
        c = self._c(link)
        return _clean([x for x in _apply(_transpose(c), [a + b for a, b in
                                                          zip(t, _apply(r, p))])])

    def _c(self, link):
        # C = R_root·M_rootᵀ... the body's C: M_link = Cᵀ R_link  =>  C = R_link·M_linkᵀ
        _, r, _ = self.placement[link]
        return _matmul(r, _transpose(self.m_of(link)))

    def cone_limit(self, j: Joint, name: str, names) -> list:
        """CuikSuite's range of a spherical joint (joint.c: the interval [-α, α], its cosine
        [cos α, 1] bounding the cosine of the angle between the two bodies' reference
        vectors): a cone of half-angle α. MBSL limits no spherical joint, so the cosine is a
        variable defined by the reference vectors' tips (points at unit distance from the
        joint's centre), limited to [cos α, 2]: the upper bound is never reached (a cosine
        is at most 1), so only the cone's boundary limits it and no spurious boundary is
        added where the references align."""
        alpha = j.cone
        if alpha >= math.pi - 1e-12:
            self.notes.append(_note(f"no limit for '{name}': its range {num(alpha)} allows "
                                    "every direction", self.span(j.range_token)))
            return []
        if not alpha > 0:
            raise self.error(f"the range of a spherical joint must be a positive angle, got "
                             f"{num(alpha)}", j.range_token)
        (a, _), (b, _) = j.links
        for r, t in zip(j.refs, (a, b)):
            if _norm(r) < TOL:
                raise self.error(f"a null reference vector on '{t}'", j.range_token)

        def fresh(base, kind):
            got = names.take(base, kind, kind)
            if names.renames and names.renames[-1][1] == base:
                names.renames.pop()
            return got

        centre, tip0, tip1 = (fresh(f"{name}_{k}", "point") for k in ("centre", "ref0", "ref1"))
        cos = fresh(f"cos_{name}", "joint")
        ba, bb = self.body_of[a], self.body_of[b]
        p0, p2 = j.points[0], j.points[2]
        tips = [self.local(a, [x + y for x, y in zip(p0, _unit(j.refs[0]))]),
                self.local(b, [x + y for x, y in zip(p2, _unit(j.refs[1]))])]
        t = j.range_token
        self.emit(f"point {centre} = {ba}{vec(self.local(a, p0))}, {tip0} = {ba}{vec(tips[0])}, "
                  f"{tip1} = {bb}{vec(tips[1])}", t,
                  f"the centre of {name} and its reference vectors' tips (unit)")
        self.emit(f"var {cos} in [-1, 2]", t,
                  f"the cosine of the angle between {name}'s reference vectors")
        dot = " + ".join(f"({tip0}.{c} - {centre}.{c})*({tip1}.{c} - {centre}.{c})"
                         for c in "xyz")
        self.emit(f"eq {cos} = {dot}", t, f"the cosine between {name}'s references")
        return [(j, cos, f"limit {cos} in [{num(math.cos(alpha))}, 2]")]

    def universal_limits(self, j: Joint, name: str, a0, a1, a: str, b: str) -> list:
        """CuikSuite's two ranges of a universal joint as limits on our J_1, J_2 (joint.c:
        NewUniversalJoint centres each range, turning the first reference about the first
        axis by the centre and the second about the second axis by minus it;
        GenerateJointRangeEquations bounds the cosines of the angles between the second
        axis and the first reference, and between the first axis and the second reference).
        So θ1, the angle from R_A·r0 to R_B·n1 about R_A·n0, lies in the first range, and
        θ2, the angle from R_A·n0 to R_B·r1 about R_B·n1, in the second. With our
        R_Aᵀ·R_B = Rot(A1, J_1)·Rot(A2, J_2) (the frames coinciding at zero), θ1 = J_1 + φ1
        with φ1 the angle from r0 to A2 about A1, and θ2 = J_2 + φ2 with φ2 the angle from
        A1 to r1 about A2."""
        r0 = _apply(self.m_of(a), _unit(j.refs[0]))
        r1 = _apply(self.m_of(b), _unit(j.refs[1]))
        for r, axis, t in ((r0, a0, a), (r1, a1, b)):
            if abs(_dot(r, axis)) > 1e-6:
                raise self.error(f"the reference vector on '{t}' is not perpendicular to its "
                                 "axis of the universal joint (CuikSuite refuses it too)",
                                 j.range_token)
        out = []
        for k, (rng, phi) in enumerate(((j.range, _angle(a0, r0, a1)),
                                        (j.ranges2, _angle(a1, a0, r1))), 1):
            text = self.angle_limit(f"{name}_{k}", rng, phi, 1, j.range_token)
            if text:
                out.append((j, f"{name}_{k}", text))
        return out

    def angle_limit(self, name: str, rng, phi: float, sign: int, token: Token) -> str:
        """limit NAME for CuikSuite's angle θ = sign·J + φ in rng (empty: a full turn). The
        limit's centre, where cos(J - centre) = cos(θ - CuikSuite's centre), in
        self.centres[name] (a crevolute's coupling)."""
        lo, hi = rng
        if hi - lo >= 2 * math.pi - 1e-12:
            self.notes.append(_note(f"no limit for '{name}': its range [{num(lo)}, {num(hi)}] "
                                    "spans a full turn", self.span(token)))
            return ""
        lo2, hi2 = lo - phi, hi - phi
        if sign < 0:
            lo2, hi2 = -hi2, -lo2
        centre = (lo2 + hi2) / 2
        shift = 2 * math.pi * round(centre / (2 * math.pi))
        lo2, hi2 = lo2 - shift, hi2 - shift
        self.centres[name] = (lo2 + hi2) / 2
        return f"limit {name} in [{num(lo2)}, {num(hi2)}]"

    def check_coupling(self, j: Joint) -> None:
        """A crevolute joint (joint.c, GenerateJointRangeEquations: the equation cos1 =
        cos2 of the two joints' range variables, the cosines of their angles off their
        ranges' centres): both joints limited (as CuikSuite requires), by a range neither
        of a full turn (no centre: MBSL writes no limit for it) nor of one value (the joint
        held still: the coupling would hold the other at its centre, with a degenerate
        equation)."""
        for k, who in ((j, "the crevolute joint"), (j.coupled, "the joint it is coupled with")):
            if k.range is None:
                raise self.error(f"a crevolute coupling needs both joints limited: {who} "
                                 f"(line {k.token.line}) has no range (CuikSuite refuses it "
                                 "too)", j.token)
            lo, hi = k.range
            if hi - lo >= 2 * math.pi - 1e-12 or hi - lo <= 1e-12 * max(1.0, abs(lo)):
                raise self.error(f"a crevolute coupling with {who} (line {k.token.line}), "
                                 f"whose range [{num(lo)}, {num(hi)}] is "
                                 + ("a full turn" if hi - lo > 1 else "one value")
                                 + ", is not expressed", k.range_token)

    def revolute_limit(self, j: Joint, name: str, axis, a: str, b: str, sign: int = 1) -> str:
        """The limit of CuikSuite's range on our joint angle; sign -1 where our angle turns
        about minus the joint's axis (a planar import)."""
        lo, hi = j.range
        if hi - lo >= 2 * math.pi - 1e-12:
            return self.angle_limit(name, j.range, 0.0, sign, j.range_token)
        r0 = _apply(self.m_of(a), _unit(j.refs[0]))
        r1 = _apply(self.m_of(b), _unit(j.refs[1]))
        for r, t in ((r0, a), (r1, b)):
            if abs(_dot(r, axis)) > 1e-6:
                raise self.error(f"the reference vector on '{t}' is not perpendicular to the "
                                 "joint's axis (CuikSuite refuses it too)", j.range_token)
        # θ (CuikSuite's) = J + φ, φ the angle from r0 to r1 about the axis at J = 0
        return self.angle_limit(name, j.range, _angle(axis, r0, r1), sign, j.range_token)


def _one_value(rng) -> bool:
    """A range [lo, hi] of one value (CuikSuite holds its joint still)."""
    return rng is not None and rng[1] - rng[0] <= 1e-12 * max(1.0, abs(rng[0]))


def _cos_off(name: str, centre: float) -> str:
    """cos(NAME - centre) as MBSL text."""
    if abs(centre) < 1e-15:
        return f"cos({name})"
    return f"cos({name} {'-' if centre > 0 else '+'} {num(abs(centre))})"


def _angle(axis, x, y) -> float:
    """The angle from x to y about axis (both perpendicular to it); round-off 0 is 0."""
    phi = math.atan2(_dot(axis, _cross(x, y)), _dot(x, y))
    return 0.0 if abs(phi) < 1e-15 else phi


def _decimal(x) -> str:
    """The exact text of a Fraction whose denominator divides a power of ten (a product
    of finite decimals)."""
    if x == 0:
        return "0"
    if x.denominator == 1:
        return str(x.numerator)
    k = 0
    d = x.denominator
    while d % 10 == 0 or d % 2 == 0 or d % 5 == 0:
        if d % 10 == 0:
            d //= 10
        elif d % 2 == 0:
            d //= 2
        else:
            d //= 5
        k += 1
    assert d == 1, x  # noqa: S101 - a product of decimals
    n = abs(x.numerator) * 10 ** k // x.denominator
    digits = str(n).rjust(k + 1, "0")
    text = (digits[:-k] + "." + digits[-k:]).rstrip("0").rstrip(".")
    return ("-" if x < 0 else "") + text


def _vsub(p, q):
    return [a - b for a, b in zip(p, q)]


def _mat(a) -> str:
    return "[" + ", ".join("[" + ", ".join(num(x) for x in _clean(row)) + "]" for row in a) + "]"


def relocate(diag: Diagnostic, imported: Imported, mbs_file: str) -> Diagnostic:
    from .urdf import relocate as urdf_relocate
    d = urdf_relocate(diag, imported, mbs_file)
    if d.file == mbs_file:  # a diagnostic about the whole text: about the .world file
        d = Diagnostic(d.severity, d.message, d.span, d.notes, imported.robot_span.file)
    return d
