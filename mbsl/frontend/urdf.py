"""The URDF front end: a robot's .urdf file -> a readable MBSL mechanism text.

The text then takes the ordinary MBSL path (parse, lower, passes), so every
command works on a URDF file unchanged, and ``mbslc import`` writes the text
for the user to keep editing.

Parsing: the standard library's expat, building a small element tree that
records each element's line and column, so every error is located in the
.urdf. No extra dependency; hostile input is under our control: a file over
MAX_BYTES is refused before it is read, a DOCTYPE that declares entities
(billion laughs, external entities) is refused at the declaration, elements
nest at most MAX_DEPTH deep, and malformed XML is a located error at
expat's position.

Semantics (URDF, http://wiki.ros.org/urdf/XML/joint): a joint's ``<origin
xyz rpy>`` is the transform from the parent link's frame to the joint frame,
R_o = Rz(yaw)·Ry(pitch)·Rx(roll); the child link's frame is the joint frame
turned by q about ``<axis xyz>`` (in the joint frame, default (1, 0, 0),
normalized) for revolute and continuous joints, translated by q·axis for
prismatic ones. MBSL wants frames that coincide at J = 0, so an MBSL body's
frame is its URDF link's frame times a constant rotation C_L: C_base = I and
C_child = (R_L·R_o)ᵀ, where R_L is the parent link's frame in its MBSL body's
frame (C_parentᵀ, or a product through fixed joints). The joint's axis in
the parent body's frame is R_L·R_o·axis, its end on the parent body
t_L + R_L·xyz, its end on the child (0, 0, 0). Fixed joints fold the child
link into its parent's body (R and t composed). At zero joint values every
MBSL frame is parallel to the base's.

Numbers are written shortest round-trip (repr), so a number of the file
stays as written where C is the identity; entries of a computed rotation
within 1e-15 of 0 or ±1 are snapped (the rounding noise of cos(π/2)).
"""

from __future__ import annotations

import difflib
import math
import os
import re
from dataclasses import dataclass, field
from typing import Optional
from xml.parsers import expat

from ..errors import Diagnostic, MbslError, Note, Span

#: The largest file read (checked with stat, before reading).
MAX_BYTES = 16 * 1024 * 1024
#: The deepest element nesting accepted (a URDF file nests about 6 deep).
MAX_DEPTH = 100

MOVING = ("revolute", "continuous", "prismatic")
KINDS = MOVING + ("fixed", "floating", "planar")
SNAP = 1e-15


# ------------------------------------------------------------------ XML

@dataclass
class Element:
    tag: str
    attrs: dict
    line: int
    column: int  # 1-based, at the '<'
    children: list = field(default_factory=list)

    def span(self, file: str) -> Span:
        return Span(file, self.line, self.column, self.line, self.column + 1 + len(self.tag))

    def find(self, tag: str) -> Optional["Element"]:
        return next((c for c in self.children if c.tag == tag), None)

    def findall(self, tag: str) -> list:
        return [c for c in self.children if c.tag == tag]


def check_size(path: str) -> None:
    """Refuse a file over MAX_BYTES before reading it."""
    from .mbs import check_file_size
    check_file_size(path, MAX_BYTES, "URDF", " (a robot's kinematics takes a few kB)")


def check_not_xacro(path: str) -> None:
    if path.lower().endswith(".xacro"):
        raise MbslError("this is a xacro file (URDF macros): expand it first, e.g. "
                        "'xacro robot.urdf.xacro > robot.urdf' (ROS's xacro), and give "
                        "mbslc the .urdf", file=path)


def parse_xml(text: str, file: str) -> Element:
    """The element tree of an XML text; every problem a located MbslError."""
    if len(text) > MAX_BYTES:
        raise MbslError(f"the text is {len(text)} characters; URDF files over "
                        f"{MAX_BYTES // 2 ** 20} MiB are refused", file=file)
    data = text.encode("utf-8")
    parser = expat.ParserCreate("utf-8")
    parser.SetParamEntityParsing(expat.XML_PARAM_ENTITY_PARSING_NEVER)
    stack: list[Element] = []
    roots: list[Element] = []

    def here() -> Span:
        return Span.point(file, parser.CurrentLineNumber, parser.CurrentColumnNumber + 1)

    def start(tag, attrs):
        e = Element(tag, dict(attrs), parser.CurrentLineNumber, parser.CurrentColumnNumber + 1)
        if len(stack) >= MAX_DEPTH:
            raise MbslError(f"elements nested more than {MAX_DEPTH} deep: not a URDF file",
                            e.span(file))
        (stack[-1].children if stack else roots).append(e)
        stack.append(e)

    def end(tag):
        stack.pop()

    def entity(*args):
        # at the declaration's '<!ENTITY' (expat's position is somewhere inside it)
        idx = data.rfind(b"<!ENTITY", 0, parser.CurrentByteIndex + 1)
        where = here()
        if idx >= 0:
            line = data.count(b"\n", 0, idx) + 1
            col = idx - (data.rfind(b"\n", 0, idx) + 1) + 1
            where = Span(file, line, col, line, col + len("<!ENTITY"))
        raise MbslError("a DOCTYPE that declares entities is refused (entity expansion is how "
                        "'billion laughs' and external-entity attacks work; URDF needs none): "
                        "remove the declaration", where)

    def external(*args):
        raise MbslError("external entities are not read", here())

    parser.StartElementHandler = start
    parser.EndElementHandler = end
    parser.EntityDeclHandler = entity
    parser.UnparsedEntityDeclHandler = entity
    parser.ExternalEntityRefHandler = external
    try:
        parser.Parse(data, True)
    except expat.ExpatError as exc:
        message = expat.errors.messages.get(exc.code, str(exc))
        raise MbslError(f"malformed XML: {message}",
                        Span.point(file, exc.lineno, exc.offset + 1)) from None
    except RecursionError:  # pragma: no cover - MAX_DEPTH keeps far from it
        raise MbslError("elements nested too deep", file=file) from None
    return roots[0]


# ------------------------------------------------------------------ numbers

def _matmul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def _apply(a, v):
    return [sum(a[i][k] * v[k] for k in range(3)) for i in range(3)]


def _add(p, q):
    return [x + y for x, y in zip(p, q)]


def _transpose(a):
    return [[a[j][i] for j in range(3)] for i in range(3)]


IDENTITY = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]


def _snap(x: float) -> float:
    for target in (0.0, 1.0, -1.0):
        if abs(x - target) <= SNAP:
            return target
    return x


def rpy_matrix(roll: float, pitch: float, yaw: float):
    """R = Rz(yaw)·Ry(pitch)·Rx(roll), URDF's fixed-axis roll-pitch-yaw."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    rz = [[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]]
    ry = [[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]]
    rx = [[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]]
    return [[_snap(x) for x in row] for row in _matmul(_matmul(rz, ry), rx)]


def _cross(p, q):
    return [p[1] * q[2] - p[2] * q[1], p[2] * q[0] - p[0] * q[2], p[0] * q[1] - p[1] * q[0]]


def _axis_rotation(a, q: float):
    """Rot(a, q) for a unit axis a (Rodrigues)."""
    c, s = math.cos(q), math.sin(q)
    x, y, z = a
    return [[c + x * x * (1 - c), x * y * (1 - c) - z * s, x * z * (1 - c) + y * s],
            [y * x * (1 - c) + z * s, c + y * y * (1 - c), y * z * (1 - c) - x * s],
            [z * x * (1 - c) - y * s, z * y * (1 - c) + x * s, c + z * z * (1 - c)]]


def num(x: float) -> str:
    """Shortest round-trip text of a float, MBSL's syntax (0.089159, 2.08e-12, -1, 0)."""
    if x == 0:
        return "0"
    if x == int(x) and abs(x) < 1e15:
        return str(int(x))
    return repr(x)


def vec(v) -> str:
    return "(" + ", ".join(num(x) for x in v) + ")"


def mat(a) -> str:
    return "[" + ", ".join("[" + ", ".join(num(x) for x in row) + "]" for row in a) + "]"


# ------------------------------------------------------------------ the robot

@dataclass
class Link:
    name: str
    element: Element


@dataclass
class Joint:
    name: str
    kind: str
    parent: str
    child: str
    xyz: list
    rpy: list
    axis: list
    lower: Optional[float]
    upper: Optional[float]
    mimic: Optional[tuple]  # (joint, multiplier, offset, element)
    element: Element
    limit_element: Optional[Element]


class _Reader:
    def __init__(self, file: str):
        self.file = file
        self.notes: list[Diagnostic] = []

    def span(self, e: Element) -> Span:
        return e.span(self.file)

    def error(self, message: str, e: Element, notes=()):
        return MbslError(message, self.span(e), notes)

    def attr(self, e: Element, name: str, what: str) -> str:
        value = e.attrs.get(name)
        if value is None or not value.strip():
            raise self.error(f"{what} needs a '{name}' attribute", e)
        return value.strip()

    def floats(self, e: Element, name: str, n: int, default):
        text = e.attrs.get(name)
        if text is None:
            return list(default)
        parts = text.split()
        try:
            values = [float(p) for p in parts]
        except ValueError:
            raise self.error(f"<{e.tag} {name}=\"{text}\">: expected {n} numbers separated by "
                             "spaces", e) from None
        if len(values) != n:
            raise self.error(f"<{e.tag} {name}=\"{text}\">: expected {n} numbers, got "
                             f"{len(values)}", e)
        if not all(math.isfinite(v) for v in values):
            raise self.error(f"<{e.tag} {name}=\"{text}\">: numbers must be finite", e)
        return values

    def number(self, e: Element, name: str) -> Optional[float]:
        text = e.attrs.get(name)
        if text is None:
            return None
        try:
            value = float(text)
        except ValueError:
            raise self.error(f"<{e.tag} {name}=\"{text}\">: not a number", e) from None
        if not math.isfinite(value):
            raise self.error(f"<{e.tag} {name}=\"{text}\">: must be finite", e)
        return value

    def read(self, root: Element):
        if root.tag != "robot":
            if root.tag.startswith("xacro:"):
                raise self.error("xacro macros: expand the file with xacro first", root)
            raise self.error(f"the root element is <{root.tag}>; a URDF file's is <robot>", root)
        self.check_xacro(root)
        links: dict[str, Link] = {}
        joints: dict[str, Joint] = {}
        for e in root.children:
            if e.tag == "link":
                name = self.attr(e, "name", "<link>")
                if name in links:
                    raise self.error(f"link '{name}' is defined twice", e,
                                     [Note("first here", self.span(links[name].element))])
                links[name] = Link(name, e)
        for e in root.children:
            if e.tag == "joint":
                j = self.joint(e, links)
                if j.name in joints:
                    raise self.error(f"joint '{j.name}' is defined twice", e,
                                     [Note("first here", self.span(joints[j.name].element))])
                joints[j.name] = j
        for j in joints.values():
            if j.mimic is not None and j.mimic[0] not in joints:
                raise self.error(f"joint '{j.name}' mimics '{j.mimic[0]}', which is not a joint "
                                 "of the file" + _did_you_mean(j.mimic[0], joints), j.mimic[3])
        if not links:
            raise self.error("the robot has no <link>", root)
        return links, joints

    def check_xacro(self, e: Element):
        for c in e.children:
            if c.tag.startswith("xacro:"):
                raise self.error(f"<{c.tag}> is a xacro macro: expand the file with xacro "
                                 "first ('xacro robot.urdf.xacro > robot.urdf')", c)
            self.check_xacro(c)

    def joint(self, e: Element, links) -> Joint:
        name = self.attr(e, "name", "<joint>")
        kind = self.attr(e, "type", f"joint '{name}'")
        if kind not in KINDS:
            raise self.error(f"joint '{name}' has type '{kind}'; URDF's joint types are "
                             + ", ".join(KINDS), e)
        ends = []
        for tag in ("parent", "child"):
            sub = e.find(tag)
            if sub is None:
                raise self.error(f"joint '{name}' has no <{tag} link=\"...\"/>", e)
            link = self.attr(sub, "link", f"<{tag}> of joint '{name}'")
            if link not in links:
                raise self.error(f"joint '{name}': its {tag} link '{link}' is not a link of the "
                                 "file" + _did_you_mean(link, links), sub)
            ends.append(link)
        if ends[0] == ends[1]:
            raise self.error(f"joint '{name}' joins link '{ends[0]}' to itself", e)
        origin = e.find("origin")
        xyz = [0.0] * 3 if origin is None else self.floats(origin, "xyz", 3, [0.0] * 3)
        rpy = [0.0] * 3 if origin is None else self.floats(origin, "rpy", 3, [0.0] * 3)
        axis_e = e.find("axis")
        axis = [1.0, 0.0, 0.0] if axis_e is None else self.floats(axis_e, "xyz", 3,
                                                                   [1.0, 0.0, 0.0])
        if kind in MOVING:
            norm = math.sqrt(sum(a * a for a in axis))
            if norm < 1e-12:
                raise self.error(f"joint '{name}': its axis is zero", axis_e or e)
            axis = [a / norm for a in axis]
        limit = e.find("limit")
        lower = upper = None
        if limit is not None:
            lower, upper = self.number(limit, "lower"), self.number(limit, "upper")
        mimic = None
        m = e.find("mimic")
        if m is not None:
            ref = self.attr(m, "joint", f"<mimic> of joint '{name}'")
            mult = self.number(m, "multiplier")
            off = self.number(m, "offset")
            mimic = (ref, 1.0 if mult is None else mult, 0.0 if off is None else off, m)
        return Joint(name, kind, ends[0], ends[1], xyz, rpy, axis, lower, upper, mimic, e, limit)


def _did_you_mean(name: str, candidates) -> str:
    close = difflib.get_close_matches(name, sorted(candidates), n=1)
    return f"; did you mean '{close[0]}'?" if close else ""


# ------------------------------------------------------------------ names

#: Names MBSL reserves: keywords (frontend/mbs.py), the ground, constants and functions.
def _reserved() -> frozenset:
    from .mbs import KEYWORDS
    return KEYWORDS | frozenset(
        "ground pi deg sqrt sin cos tan asin acos atan atan2 exp log abs".split())


def _generated(name: str, kind: str) -> set:
    """The variable names MBSL derives from a body's, joint's or point's name."""
    if kind == "body":
        return {f"{name}_{x}" for x in "xyz"} | {f"{name}_{a}{x}" for a in "uvw" for x in "xyz"}
    if kind == "joint":
        return {f"c_{name}", f"s_{name}", f"d_{name}", f"{name}_1", f"{name}_2"}
    return {f"{name}_{x}" for x in "xyz"}


class _Names:
    def __init__(self):
        self.reserved = _reserved()
        self.used: set = set()
        self.renames: list[tuple[str, str, str]] = []  # (kind, urdf name, MBSL name)

    def take(self, original: str, kind: str, what: str) -> str:
        base = re.sub(r"[^A-Za-z0-9_]", "_", original)
        if not base or not base[0].isalpha():
            base = f"{what}_{base}" if base else what
        if base in self.reserved:
            base += "_"
        candidates = [base, f"{base}_{what}"] + [f"{base}_{k}" for k in range(2, 1000)]
        for name in candidates:
            taken = {name} | _generated(name, kind)
            if not taken & self.used and name not in self.reserved:
                self.used |= taken
                if name != original:
                    self.renames.append((what, original, name))
                return name
        raise AssertionError(original)  # pragma: no cover


# ------------------------------------------------------------------ the import

@dataclass
class Imported:
    """The MBSL text of a URDF file, with what the import has to say and the URDF element
    behind each line of the text (for located diagnostics)."""

    text: str
    robot: str
    notes: tuple[Diagnostic, ...]
    line_spans: dict  # line of the text (1-based) -> Span in the URDF file
    robot_span: Span


def _note(message: str, span: Optional[Span]) -> Diagnostic:
    return Diagnostic("note", message, span)


def import_text(text: str, file: str, base: Optional[str] = None,
                tip: Optional[str] = None) -> Imported:
    """The MBSL mechanism of the chain from base (default: the root link) to tip (default:
    the last moving link of the longest chain)."""
    root = parse_xml(text, file)
    r = _Reader(file)
    links, joints = r.read(root)
    parent_of: dict[str, Joint] = {}
    for j in joints.values():
        if j.child in parent_of:
            other = parent_of[j.child]
            raise r.error(f"link '{j.child}' has two parents: '{other.parent}' (joint "
                          f"'{other.name}') and '{j.parent}' (joint '{j.name}'); URDF "
                          "describes a tree (a closed loop is not URDF)", j.element,
                          [Note(f"joint '{other.name}' is here", r.span(other.element))])
        parent_of[j.child] = j
    roots = [n for n in links if n not in parent_of]
    children: dict[str, list] = {n: [] for n in links}
    for j in joints.values():
        children[j.parent].append(j)
    reached = set()
    stack = list(roots)
    while stack:
        n = stack.pop()
        reached.add(n)
        stack.extend(j.child for j in children[n])
    if len(reached) < len(links):
        # the links not reached from a root are on a cycle or hang from one
        start = next(n for n in links if n not in reached)
        seen = []
        n = start
        while n not in seen:
            seen.append(n)
            n = parent_of[n].parent
        cycle = seen[seen.index(n):]
        raise r.error("the joints form a cycle through links " + ", ".join(
            f"'{c}'" for c in cycle) + ": URDF describes a tree", parent_of[cycle[0]].element,
            [Note(f"joint '{parent_of[c].name}'", r.span(parent_of[c].element))
             for c in cycle[1:]])
    if not roots:  # pragma: no cover - a cycle is found above
        raise r.error("no root link: every link has a parent", root)
    if len(roots) > 1:
        raise r.error("the robot has " + str(len(roots)) + " root links (links without a "
                      "parent joint): " + ", ".join(f"'{n}'" for n in roots)
                      + "; a URDF robot is one tree: join them with a joint",
                      links[roots[1]].element,
                      [Note(f"root link '{n}'", r.span(links[n].element)) for n in roots])

    def chain_to(link: str, top: str) -> Optional[list]:
        """The joints from top down to link, or None if top is not above link."""
        out = []
        while link != top:
            j = parent_of.get(link)
            if j is None:
                return None
            out.append(j)
            link = j.parent
        return out[::-1]

    def link_arg(name: str, option: str) -> str:
        if name not in links:
            raise MbslError(f"{option} {name}: the file has no link '{name}'"
                            + _did_you_mean(name, links), r.span(root))
        return name

    base_link = roots[0] if base is None else link_arg(base, "--base")
    if tip is None:
        depth = {}
        stack = [(base_link, 0)]
        while stack:
            n, d = stack.pop()
            for j in children[n]:
                moving = j.kind != "fixed"
                if moving:
                    depth[j.child] = d + 1
                stack.append((j.child, d + moving))
        if not depth:
            raise r.error(f"no moving joint below link '{base_link}': nothing to study",
                          links[base_link].element)
        most = max(depth.values())
        tips = sorted(n for n, d in depth.items() if d == most)
        if len(tips) > 1:
            raise MbslError(
                f"{len(tips)} chains from '{base_link}' tie for the longest ({most} moving "
                "joints), ending at " + ", ".join(f"'{t}'" for t in tips)
                + ": choose one with --tip LINK (a fixed frame such as a tool flange is "
                "allowed)", r.span(root),
                [Note(f"candidate tip '{t}'", r.span(links[t].element)) for t in tips])
        tip_link = tips[0]
    else:
        tip_link = link_arg(tip, "--tip")
    if tip_link == base_link:
        raise r.error(f"--tip and the base are the same link '{tip_link}': nothing moves",
                      links[tip_link].element)
    chain = chain_to(tip_link, base_link)
    if chain is None:
        above = chain_to(base_link, tip_link) is not None
        raise r.error(f"the base '{base_link}' is not an ancestor of the tip '{tip_link}'"
                      + (" (it is below it: swap --base and --tip)" if above else
                         " (they are on different branches)")
                      + "; the base must be on the chain from the root to the tip",
                      links[tip_link].element,
                      [Note(f"the base '{base_link}' is here", r.span(links[base_link].element))])
    if not any(j.kind != "fixed" for j in chain):
        raise r.error(f"no moving joint between '{base_link}' and '{tip_link}': nothing moves",
                      links[tip_link].element)
    for j in chain:
        if j.kind == "floating":
            raise r.error(f"joint '{j.name}' is floating (6 free coordinates): MBSL has no "
                          "floating joint yet; to study the chain below it, give --base "
                          f"{j.child}", j.element)
        if j.kind == "planar":
            raise r.error(f"joint '{j.name}' is planar (motion in a plane, 3 freedoms): MBSL "
                          "has no such joint yet; to study the chain below it, give --base "
                          f"{j.child}", j.element)
    return _Writer(file, r, root, links, joints, chain, base_link, tip_link, parent_of).write()


class _Writer:
    def __init__(self, file, reader, root, links, joints, chain, base, tip, parent_of):
        self.file = file
        self.r = reader
        self.root = root
        self.links = links
        self.joints = joints
        self.chain = chain
        self.base = base
        self.tip = tip
        self.parent_of = parent_of
        self.lines: list[str] = []
        self.spans: dict[int, Span] = {}
        self.notes: list[Diagnostic] = []

    def emit(self, text: str, element: Optional[Element] = None, comment: str = "") -> None:
        if element is not None:
            tag = element.tag if "name" not in element.attrs else \
                f'{element.tag} name="{element.attrs["name"]}"'
            comment = f"<{tag}> line {element.line}" + (f"; {comment}" if comment else "")
            self.spans[len(self.lines) + 1] = self.r.span(element)
        self.lines.append(text + (f"  # {comment}" if comment and text else
                                  f"# {comment}" if comment else ""))

    def write(self) -> Imported:
        names = _Names()
        robot = self.root.attrs.get("name", "").strip() or "robot"
        mech = re.sub(r"[^A-Za-z0-9_]", "_", robot)
        if not mech[0].isalpha() or mech in names.reserved:
            mech = "robot_" + mech
        on_chain = {j.name for j in self.chain}
        chain_links = [self.base] + [j.child for j in self.chain]
        moving_children = [j.child for j in self.chain if j.kind in MOVING]
        body_of_link = {}
        for link in moving_children:
            body_of_link[link] = names.take(link, "body", "link")
        joint_name = {j.name: names.take(j.name, "joint", "joint")
                      for j in self.chain if j.kind in MOVING}
        tip_is_frame = self.tip not in body_of_link
        tip_point = names.take(self.tip, "point", "frame") if tip_is_frame else None
        self.emit(f"# Imported by mbslc from {os.path.basename(self.file)} (robot '{robot}'): "
                  f"the chain from '{self.base}' to '{self.tip}'.")
        self.emit("# Each body's frame is its URDF link's frame times a constant rotation C")
        self.emit("# (given below where it is not the identity): the frames coincide at zero")
        self.emit("# joint values. Lengths in metres, angles in radians.")
        self.emit(f"mechanism {mech}", self.root)
        self.emit("spatial")
        # where each link of the chain sits: (its MBSL body, R, t) with the link's URDF frame
        # = body frame · R, origin = body origin + body frame · t
        body, rot, pos = "ground", IDENTITY, [0.0, 0.0, 0.0]
        base_el = self.links[self.base].element
        self.emit("", base_el, "the base: its frame is ground's")
        mimics = []
        c_tip = None  # C of the tip's body
        unlimited = []
        degenerate = []
        for j in self.chain:
            r_o = rpy_matrix(*j.rpy)
            end = _add(pos, _apply(rot, j.xyz))
            turned = _matmul(rot, r_o)
            child_el = self.links[j.child].element
            if j.kind == "fixed":
                body, rot, pos = body, turned, end
                what = "ground" if body == "ground" else f"body {body}"
                self.emit("", j.element, f"fixed: link '{j.child}' folded into {what}")
                continue
            axis = [_snap(x) for x in _apply(turned, j.axis)]
            child = body_of_link[j.child]
            c = _transpose(turned)
            identity = all(c[i][k] == (1.0 if i == k else 0.0) for i in range(3)
                           for k in range(3))
            self.emit(f"body {child}", child_el,
                      "" if identity else f"C = {mat(c)}")
            name = joint_name[j.name]
            if j.kind == "prismatic":
                self.emit(f"prismatic {name}: {body}{vec(end)} -- {child}(0, 0, 0) "
                          f"along {vec(axis)}", j.element)
            else:
                self.emit(f"revolute {name}: {body}{vec(end)} -- {child}(0, 0, 0) "
                          f"axis {vec(axis)}", j.element)
            mimic = j.mimic if j.mimic is not None else None
            if mimic is not None and mimic[0] in on_chain:
                ref = self.joints[mimic[0]]
                if j.kind != "prismatic" or ref.kind != "prismatic":
                    raise self.r.error(
                        f"joint '{j.name}' mimics joint '{ref.name}' on the same chain: for "
                        "revolute joints the relation of two angles would need both a cos and "
                        "a sin equation next to both joints' circles (dependent rows, which "
                        "make every configuration singular); not supported yet. Choose a tip "
                        "that leaves one of them out, or remove the <mimic>", mimic[3],
                        [Note(f"joint '{ref.name}'", self.r.span(ref.element))])
                mimics.append((j, ref))
            elif mimic is not None:
                self.notes.append(_note(
                    f"joint '{j.name}' mimics '{mimic[0]}', which is not on the chain: "
                    f"'{j.name}' is treated as an independent joint", self.r.span(mimic[3])))
            self.limit(j, name, unlimited, degenerate)
            c_tip = c
            body, rot, pos = child, IDENTITY, [0.0, 0.0, 0.0]
            rot = _transpose(c)  # the link's frame in its body's: Cᵀ
        for j, ref in mimics:
            m, off = j.mimic[1], j.mimic[2]
            rhs = joint_name[ref.name] if m == 1 else f"{num(m)}*{joint_name[ref.name]}"
            if off:
                rhs += f" + {num(off)}" if off > 0 else f" - {num(-off)}"
            self.emit(f"eq {joint_name[j.name]} = {rhs}", j.mimic[3],
                      f"joint '{j.name}' mimics '{ref.name}'")
        tip_el = self.links[self.tip].element
        if tip_is_frame:
            r_t = rot
            identity = all(r_t[i][k] == (1.0 if i == k else 0.0) for i in range(3)
                           for k in range(3))
            self.emit(f"point {tip_point} = {body}{vec(pos)}", tip_el,
                      "the tip, a fixed frame of body " + body
                      + ("" if identity else f"; its frame = body frame * {mat(r_t)}"))
        if self.roles(body, tip_point, tip_el, c_tip, rot, pos, names):
            self.emit("singular wrt outputs")
        self.finish_notes(names, on_chain, chain_links, unlimited, degenerate)
        return Imported("\n".join(self.lines) + "\n", robot, tuple(self.notes), self.spans,
                        self.r.span(self.root))

    def roles(self, body: str, tip_point: Optional[str], tip_el: Element, c_tip,
              rot, pos, names: "_Names") -> bool:
        """The outputs, singular with respect to them: the tip's pose where the chain can
        move it in all 6 freedoms; else quantities of as many freedoms as the chain has
        (the rank r of its geometric Jacobian at generic configurations), so that the map
        from C to them is generically onto and its singular set a proper subset of C: a
        5-DOF arm's tip position and a frame axis that the chain turns; with fewer, the
        tip's world coordinates that the chain moves (a planar arm's, in its plane). The
        tip's position is the tip frame's (a point) where the tip is a fixed frame, else
        the tip body's origin, or its centre of mass where the origin moves less (the
        last link's origin sits on its joint; URDF gives no end point)."""
        import numpy as np
        samples = self.jacobians(c_tip)
        if not samples:
            return False
        n = len(samples[0][0][0]) if samples else 0

        def rank(rows, which=None) -> int:
            out = 0
            for jac_p, jac_axes, jac_w in which or samples:
                m = np.array([row(jac_p, jac_axes, jac_w) for row in rows])
                if m.size == 0:
                    continue
                sv = np.linalg.svd(m, compute_uv=False)
                out = max(out, int(np.sum(sv > 1e-9 * max(1.0, sv[0]))))
            return out

        pos_rows = [lambda p, a, w, k=k: p[k] for k in range(3)]
        rot_rows = [lambda p, a, w, k=k: w[k] for k in range(3)]
        where = tip_point or f"{body}.x, {body}.y, {body}.z"
        r = rank(pos_rows + rot_rows)
        if r == 6:
            if tip_point is None:
                self.emit(f"output {body}", tip_el, "the tip's body: its pose")
            else:
                self.emit(f"output {tip_point}, {body}.orientation", tip_el,
                          "the tip's pose: its position and its body's orientation")
            if n > 6:
                self.notes.append(_note(
                    f"{n} moving joints for the tip's 6 freedoms: a redundant arm, singular "
                    f"where its 6x{n} geometric Jacobian loses rank (a set of dimension 5)",
                    self.r.span(tip_el)))
            return True
        if r == 5 and rank(pos_rows) == 3:
            for k, axis in enumerate("xyz"):
                axis_rows = [lambda p, a, w, k=k, i=i: a[k][i] for i in range(3)]
                if rank(pos_rows + axis_rows) == 5:
                    self.emit(f"output {where}, {body}.{axis}_axis", tip_el,
                              f"5 freedoms: the tip's position and its body's {axis} axis")
                    self.notes.append(_note(
                        "the chain moves its tip in 5 freedoms, not the 6 of a pose: the "
                        f"outputs are the tip's position and the direction of {body}'s "
                        f"{axis} axis; choose others with --wrt", self.r.span(tip_el)))
                    return True
        # fewer freedoms: as many of a tip point's world coordinates as the chain moves
        point, which = tip_point or body, samples
        inertial = self.links[self.tip].element.find("inertial")
        origin = inertial.find("origin") if inertial is not None else None
        if tip_point is None and rank(pos_rows) < min(r, 3) and origin is not None:
            com = self.r.floats(origin, "xyz", 3, [0.0, 0.0, 0.0])
            com_samples = self.jacobians(c_tip, com)
            if rank(pos_rows, com_samples) > rank(pos_rows):
                point = next(c for c in [f"{body}_com"] + [f"{body}_com_{k}" for k in
                                                           range(2, 1000)]
                             if not ({c} | _generated(c, "point")) & names.used)
                names.used |= {point} | _generated(point, "point")
                which = com_samples
                self.emit(f"point {point} = {body}{vec(_add(pos, _apply(rot, com)))}",
                          origin, "the tip link's centre of mass: the chain moves it more "
                                  "than the link's origin")
        chosen = []
        for k in range(3):
            if rank([pos_rows[i] for i in chosen + [k]], which) == len(chosen) + 1:
                chosen.append(k)
        if not chosen:  # the chain only turns its tip about an axis through it
            self.notes.append(_note(
                "the chain moves no coordinate of its tip (it only turns it about an axis "
                "through it): no outputs; name the quantities of interest with --wrt",
                self.r.span(tip_el)))
            return False
        names = [f"{point}.{'xyz'[k]}" for k in chosen]
        self.emit("output " + ", ".join(names), tip_el,
                  f"{len(chosen)} coordinate{'s' if len(chosen) != 1 else ''} that the chain "
                  "moves")
        self.notes.append(_note(
            f"the chain moves its tip in {r} freedom{'s' if r != 1 else ''}, not the 6 of a "
            f"pose: the outputs are {', '.join(names)}; choose others with --wrt",
            self.r.span(tip_el)))
        return True

    def jacobians(self, c_tip, offset=None, count: int = 5):
        """At pseudo-random joint values (a fixed seed): the derivatives of the tip's
        position, of its body's three MBSL frame axes and its angular velocity (one column
        per moving joint), from the URDF's own kinematics."""
        import random
        rng = random.Random(0)
        if not any(j.kind in MOVING for j in self.chain):
            return []
        c = c_tip if c_tip is not None else IDENTITY
        out = []
        for _ in range(count):
            rot, pos = IDENTITY, [0.0, 0.0, 0.0]
            columns = []  # (kind, world axis, world origin) of each moving joint
            body_rot = IDENTITY
            for j in self.chain:  # fixed joints after the last moving one lead to the tip
                pos = _add(pos, _apply(rot, j.xyz))
                rot = _matmul(rot, rpy_matrix(*j.rpy))
                if j.kind not in MOVING:
                    continue
                axis = _apply(rot, j.axis)
                columns.append((j.kind, axis, list(pos)))
                if j.kind == "prismatic":
                    q = rng.uniform(j.lower if j.lower is not None else -1.0,
                                    j.upper if j.upper is not None else 1.0)
                    pos = _add(pos, [q * x for x in axis])
                else:
                    rot = _matmul(rot, _axis_rotation(j.axis, rng.uniform(-math.pi, math.pi)))
                body_rot = _matmul(rot, c)  # the MBSL frame of the link just moved
            if offset is not None:  # a point of the tip link, in its URDF frame
                pos = _add(pos, _apply(rot, offset))
            jac_p = [[], [], []]
            jac_axes = [[[], [], []] for _ in range(3)]
            jac_w = [[], [], []]
            for kind, axis, origin in columns:
                if kind == "prismatic":
                    v, w = axis, [0.0, 0.0, 0.0]
                else:
                    v, w = _cross(axis, [a - b for a, b in zip(pos, origin)]), axis
                for i in range(3):
                    jac_p[i].append(v[i])
                    jac_w[i].append(w[i])
                for k in range(3):
                    d = _cross(w, [body_rot[i][k] for i in range(3)])
                    for i in range(3):
                        jac_axes[k][i].append(d[i])
            out.append((jac_p, jac_axes, jac_w))
        return out

    def limit(self, j: Joint, name: str, unlimited: list, degenerate: list) -> None:
        el = j.limit_element
        lower, upper = j.lower, j.upper
        if j.kind == "continuous":
            return
        if j.kind == "prismatic":
            if el is None or lower is None or upper is None or not lower < upper:
                got = "no <limit>" if el is None else \
                    f"lower {num(lower or 0.0)} and upper {num(upper or 0.0)}"
                raise self.r.error(
                    f"prismatic joint '{j.name}' needs finite limits for the ranges of its "
                    f"distance and of the positions it moves ({got}): write "
                    "<limit lower=\"...\" upper=\"...\"/> with lower < upper",
                    el or j.element)
            self.emit(f"limit {name} in [{num(lower)}, {num(upper)}]", el)
            return
        lo, hi = (lower or 0.0), (upper or 0.0)
        if el is None or lo == hi:
            degenerate.append((j, el))
            return
        if lo > hi:
            raise self.r.error(f"joint '{j.name}': its limit's lower {num(lo)} is above its "
                               f"upper {num(hi)}", el)
        if hi - lo >= 2 * math.pi:
            unlimited.append((j, el))
            return
        self.emit(f"limit {name} in [{num(lo)}, {num(hi)}]", el)

    def finish_notes(self, names, on_chain, chain_links, unlimited, degenerate) -> None:
        r = self.r
        span = r.span(self.root)
        if unlimited:
            self.notes.append(_note(
                "no limit for " + ", ".join(f"'{j.name}'" for j, _ in unlimited)
                + ": a range of 2π or more, the joint turns all the way round",
                r.span(unlimited[0][1])))
        for j, el in degenerate:
            self.notes.append(Diagnostic(
                "warning", f"revolute joint '{j.name}' has "
                + ("no <limit>" if el is None else "lower = upper (URDF's default 0 when "
                   "unset)") + ": taken as unlimited (a zero range would lock it)",
                r.span(el or j.element)))
        above = []
        n = self.base
        while n in self.parent_of:
            n = self.parent_of[n].parent
            above.append(n)
        if above:
            self.notes.append(_note(
                f"the base '{self.base}' becomes the ground; left out above it: links "
                + ", ".join(f"'{a}'" for a in above), r.span(self.links[self.base].element)))
        below_base = set()
        stack = [self.base]
        while stack:
            n = stack.pop()
            below_base.add(n)
            stack.extend(j.child for j in self.joints.values() if j.parent == n)
        off = [j for j in self.joints.values()
               if j.name not in on_chain and j.parent in below_base]
        if off:
            self.notes.append(_note(
                f"left out, not on the chain from '{self.base}' to '{self.tip}': joints "
                + ", ".join(f"'{j.name}' ({j.kind})" for j in off), span))
        if names.renames:
            self.notes.append(_note(
                "renamed to valid MBSL names: " + ", ".join(
                    f"'{a}' -> '{b}'" for _, a, b in names.renames), span))


# ------------------------------------------------------------------ diagnostics

def relocate(diag: Diagnostic, imported: Imported, mbs_file: str) -> Diagnostic:
    """A diagnostic of the generated MBSL text, located at the URDF element behind the line
    (the generated statement quoted in a note)."""
    def moved(n: Note) -> Note:
        if n.span is None or n.span.file != mbs_file:
            return n
        return Note(n.message, imported.line_spans.get(n.span.line, imported.robot_span))

    if diag.span is None or diag.span.file != mbs_file:  # its notes may still point there
        # a diagnostic of the whole generated text names the robot's file
        file = imported.robot_span.file if diag.span is None and diag.file == mbs_file \
            and imported.robot_span is not None else diag.file
        return Diagnostic(diag.severity, diag.message, diag.span,
                          tuple(moved(n) for n in diag.notes), file)
    lines = imported.text.splitlines()
    line = diag.span.line
    span = imported.line_spans.get(line, imported.robot_span)
    statement = lines[line - 1] if 1 <= line <= len(lines) else ""
    statement = statement.split("  #")[0].strip()
    notes = (Note(f"in the imported MBSL statement '{statement}' (mbslc import shows the "
                  "whole text)"),) + tuple(moved(n) for n in diag.notes)
    return Diagnostic(diag.severity, diag.message, span, notes, diag.file)
