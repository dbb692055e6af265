"""Semantic checks and lowering: syntax tree -> :class:`mbsl.ir.System`.

Resolves every name, evaluates constants exactly, checks that equations are
polynomial (after the angle rewrite that the next pass performs), classifies
limits and resolves the roles and the ``singular wrt`` set. Every mistake is
an :class:`MbslError` at the span of its culprit.

Equations come out as ``lhs - rhs`` with ``sin``/``cos`` of angle
combinations still in them; ``passes/angles.py`` rewrites those.
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass
from typing import Optional

import sympy

from .. import syntax as S
from ..algebra import (MAX_MAGNITUDE, is_integer_value, is_zero_value, number_text, power_size,
                       real_value)
from ..errors import Diagnostic, MbslError, Note, Span, warning
from ..ir import Angle, Constant, Equation, Limit, Origin, System, Variable, file_stem
from ..mechanism import DIRECTIONS, GROUND, Mechanism, ModelBuilder, Names, geometry_lowering
from ..mechanism.model import unit_vector

BUILTIN_CONSTANTS = {"pi": sympy.pi, "deg": sympy.pi / 180}
BUILTIN_FUNCTIONS = {
    "sqrt": (1, sympy.sqrt), "sin": (1, sympy.sin), "cos": (1, sympy.cos),
    "tan": (1, sympy.tan), "asin": (1, sympy.asin), "acos": (1, sympy.acos),
    "atan": (1, sympy.atan), "atan2": (2, sympy.atan2), "exp": (1, sympy.exp),
    "log": (1, sympy.log), "abs": (1, sympy.Abs),
}
RESERVED = set(BUILTIN_CONSTANTS) | set(BUILTIN_FUNCTIONS)
MAX_POWER = 32  # the largest power of a variable expression, and angle multiple
MAX_DEGREE = 64  # the largest total degree of an equation (after the angle rewrite)


@dataclass(frozen=True)
class Options:
    wrt: Optional[tuple[str, ...]] = None  # --wrt on the command line, overriding the file
    simplify: bool = False
    # --section texts on the command line: each the text of a section statement after its
    # keyword, appended to the file's statements (driver.compile_text, for every front end)
    sections: tuple[str, ...] = ()
    # --output / --input on the command line: quantities added to the file's roles, as
    # 'output A, B' / 'input A, B' statements at its end would be
    outputs: tuple[str, ...] = ()
    inputs: tuple[str, ...] = ()
    # --faces: also build one system per set of limits at a bound (passes/faces.py)
    faces: bool = False


@dataclass
class _Decl:
    kind: str  # "const", "var", "angle", "anglevar", "limitvar", "label"
    span: Span
    detail: str = ""
    index: int = 0  # statement index (constants: for use-before-definition)


def _suggest(name: str, candidates) -> str:
    close = difflib.get_close_matches(name, sorted(candidates), n=1)
    return f"; did you mean '{close[0]}'?" if close else ""


class _Lowerer:
    def __init__(self, program: S.Program, options: Options):
        self.program = program
        self.options = options
        self.file = program.file
        self.decls: dict[str, _Decl] = {}
        self.const_values: dict[sympy.Symbol, sympy.Expr] = {}
        self.constants: list[Constant] = []
        self.defined_consts: set[str] = set()
        self.angles: dict[str, Angle] = {}
        self.angle_symbols: dict[sympy.Symbol, Angle] = {}
        self.variables: list[Variable] = []
        self.var_names: set[str] = set()
        self.warnings = []
        self.mnames = Names((), None)  # the mechanism's element names (none in a file of equations)
        self.mechanism: Optional[Mechanism] = None
        self.mech_equations: list[Equation] = []
        self.sections: list[Equation] = []
        self.as_names: set[str] = set()
        self.section_halves: list = []  # (variable, positive half?, span): angle sections
        self.held_orientations: dict = {}  # orientation class -> (body, span) of its section
        self.section_subjects: dict = {}  # what a section holds (see _section_subject) -> span

    # ----------------------------------------------------------------- names
    def declare(self, ident: S.Ident, kind: str, detail: str = "", index: int = 0):
        name = ident.name
        if name in RESERVED:
            what = "constant" if name in BUILTIN_CONSTANTS else "function"
            raise MbslError(f"'{name}' is a built-in {what} and cannot be redefined", ident.span)
        if name in self.decls:
            first = self.decls[name]
            if detail:
                names = "(C, S)" if "angle" in detail else "(A, B)"
                raise MbslError(f"'{name}'{detail} clashes with a name already declared; choose "
                                f"other names with 'as {names}'", ident.span,
                                [Note(f"'{name}' was first declared here{first.detail}",
                                      first.span)])
            raise MbslError(f"'{name}' is already declared", ident.span,
                            [Note(f"'{name}' was first declared here{first.detail}", first.span)])
        self.decls[name] = _Decl(kind, ident.span, detail, index)

    def generated(self, name: str, span: Span, detail: str):
        """Declare a name the compiler generates (default angle or limit names)."""
        self.declare(S.Ident(name, span), "anglevar" if "angle" in detail else "limitvar", detail)

    # ------------------------------------------------------------- pre-pass
    def collect_mechanism(self):
        """The mechanism's element names: the ground, bodies, points, joints."""
        builder = ModelBuilder(self.program.statements, self.file, self.program.source_of,
                               None, None)
        geo = builder.geometry()
        if geo is None:
            return
        self.mnames = Names(self.program.statements, geo.kind)
        self.decls[GROUND] = _Decl("body", geo.span, " (the predefined fixed body of a "
                                                     f"{geo.kind} mechanism)")
        for st in self.program.statements:
            if isinstance(st, S.BodyDecl):
                if st.name.name == GROUND:
                    raise MbslError("'ground' is the predefined fixed body (the world frame); "
                                    "it is not declared", st.name.span)
                self.declare(st.name, "body")
            elif isinstance(st, S.PointDef):
                self.declare(st.name, "point")
            elif isinstance(st, S.JointStmt):
                self.declare(st.name, "joint")
                opt = st.option("as")
                if opt is not None:
                    if st.kind != "revolute":
                        continue  # the model says so, with the joint's options
                    for ident in opt.values:
                        self.declare(ident, "anglevar")
                        self.as_names.add(ident.name)

    def collect(self):
        """Declare every name first, so that equations may use any of them."""
        unlabeled = 0
        labels: dict[str, Span] = {}
        self.collect_mechanism()
        for index, st in enumerate(self.program.statements):
            if isinstance(st, S.ConstDef):
                self.declare(st.name, "const", index=index)
            elif isinstance(st, S.VarDecl):
                self.declare(st.name, "var")
            elif isinstance(st, S.AngleDecl):
                self.declare(st.name, "angle")
                c = st.cos.name if st.cos else f"c_{st.name.name}"
                s = st.sin.name if st.sin else f"s_{st.name.name}"
                for ident, default in ((st.cos, c), (st.sin, s)):
                    if ident is not None:
                        self.declare(ident, "anglevar")
                    else:
                        self.generated(default, st.name.span,
                                       f" (the default name of a variable of angle "
                                       f"'{st.name.name}')")
                self.angles[st.name.name] = Angle(st.name.name, c, s,
                                                  Origin("angle", f"angle {st.name.name}", st.span))
        # limits need the declared variables to know their kind
        for st in self.program.statements:
            if not isinstance(st, S.LimitStmt):
                continue
            distance = isinstance(st.target, S.Name) and (
                self._is_variable(st.target.name) or self._is_distance_quantity(st.target))
            if st.label is not None:
                label = st.label.name
                if label in labels:
                    raise MbslError(f"limit label '{label}' is used twice", st.label.span,
                                    [Note("first used here", labels[label])])
                labels[label] = st.label.span
            elif distance:
                label = st.target.name.replace(".", "_")
            else:
                unlabeled += 1
                label = f"lim{unlabeled}"
            defaults = (f"c_{label}", f"s_{label}") if distance else (f"cr_{label}", f"t_{label}")
            if st.names is not None:
                for ident in st.names:
                    self.declare(ident, "limitvar")
                names = (st.names[0].name, st.names[1].name)
            else:
                for n in defaults:
                    self.generated(n, (st.label or st.target).span,
                                   " (a default name generated by this limit)")
                names = defaults
            self.limit_names[id(st)] = (label, names, distance)

    def _is_variable(self, name: str) -> bool:
        d = self.decls.get(name)
        return d is not None and d.kind in ("var", "anglevar")

    def _is_distance_quantity(self, target: S.Name) -> bool:
        """A limit target that is a distance joint or a coordinate (P.x): a distance limit."""
        name = target.name
        if self.mnames.patch_parameter(name):
            return True
        if name in self.mnames.joints:
            kind = self.mnames.joints[name][0]
            if kind in ("rod", "spherical"):
                raise MbslError(f"joint '{name}' is a {kind}: it has no variable to limit"
                                + _why_no_variable(kind), target.span)
            if kind == "universal":
                raise MbslError(f"universal joint '{name}' has two angles: limit {name}_1 or "
                                f"{name}_2", target.span)
            return self.mnames.is_distance_joint(name)
        if "." in name:
            key = self.mnames.key(name, target.span, self.file)
            return key is not None and not key.endswith(".angle")
        return False

    # ----------------------------------------------------------- mechanism
    def required_quantities(self) -> tuple[dict, set, set]:
        """The quantities that must be variables: those a role, singular wrt, --wrt, a
        bound, a section or a distance limit names (spec: mechanisms, quantities); and,
        of those, the variables of interest (singular wrt, or --wrt)."""
        required: dict[str, Optional[Span]] = {}
        soft: set[str] = set()  # a body's angle, asked for as part of its pose
        # the keys each role names ("output", "input", "names": singular wrt's list,
        # "wrt": --wrt's), and which of them the variables of interest come from
        named: dict[str, set] = {"output": set(), "input": set(), "names": set(), "wrt": set()}
        interest = "none"

        def add(name: str, span: Optional[Span], role: Optional[str] = None):
            key = self.mnames.key(name, span, self.file)
            if key is None:
                return
            parts = self.mnames.expand(key)
            for k in parts:
                required.setdefault(k, span)
                if role is not None:
                    named[role].add(k)
                if len(parts) > 1 and k.endswith((".angle", ".orientation")):
                    soft.add(k)

        for st in self.program.statements:
            if isinstance(st, S.RoleStmt):
                for ident in st.names:
                    add(ident.name, ident.span, st.role)
            elif isinstance(st, S.SingularStmt):
                interest = {"outputs": "output", "inputs": "input"}.get(st.role, st.role)
                for ident in st.names:
                    add(ident.name, ident.span, "names")
            elif isinstance(st, S.BoundItem):
                add(st.quantity.name, st.quantity.span)
            elif isinstance(st, S.SectionItem):
                exprs = [st.lhs] + ([st.rhs] if not isinstance(st.rhs, S.Rotation) else [])
                for e in exprs:
                    for n in _names(e):
                        if "." in n.name or self.mnames.is_element(n.name):
                            add(n.name, n.span)
            elif isinstance(st, S.LimitStmt) and isinstance(st.target, S.Name) \
                    and "." in st.target.name and self._is_distance_quantity(st.target):
                add(st.target.name, st.target.span)
        for role, given in (("output", self.options.outputs), ("input", self.options.inputs)):
            for n in given:
                try:
                    add(n, None, role)
                except MbslError as err:
                    raise MbslError(f"--{role}: {err.message}", file=self.file) from None
        if self.options.wrt is not None and self.options.wrt not in \
                (("none",), ("outputs",), ("inputs",)):
            for n in self.options.wrt:
                try:
                    add(n, None, "wrt")
                except MbslError as err:  # no span to show: say where the name came from
                    raise MbslError(f"--wrt: {err.message}", file=self.file) from None
        if self.options.wrt is not None:
            interest = {("none",): "none", ("outputs",): "output",
                        ("inputs",): "input"}.get(tuple(self.options.wrt), "wrt")
        # the quantities of interest: a spatial body's orientation there is a point of
        # SO(3), and the geometry writes its frame so that the rows saying "this is a
        # rotation" are in its own variables only
        roles = named.get(interest, set())
        return required, soft, roles

    def bound_ranges(self) -> dict:
        bounds: dict[str, tuple] = {}
        for st in self.program.statements:
            if not isinstance(st, S.BoundItem):
                continue
            q = st.quantity
            key = self.mnames.key(q.name, q.span, self.file)
            if key is None:
                d = self.decls.get(q.name)
                if d is not None and d.kind == "var":
                    raise MbslError(f"'{q.name}' is a variable with its own range: change the "
                                    "range in its 'var' statement", q.span,
                                    [Note("declared here", d.span)])
                raise MbslError(f"'bound' applies to a quantity of the mechanism (a point's or "
                                f"body's coordinate, a prismatic joint or a leg); '{q.name}' "
                                "is not one" + _suggest(q.name, list(self.mnames.points)
                                                        + list(self.mnames.bodies)
                                                        + list(self.mnames.joints)), q.span)
            if key.endswith(".orientation"):
                raise MbslError(f"'{q.name}' is an orientation: hold it with 'section "
                                f"{q.name} = rot(AXIS, ANGLE)'; its axes' components already "
                                "range over [-1, 1]", q.span)
            if key.partition(".")[2] in DIRECTIONS:
                raise MbslError(f"'{q.name}' is a direction (a unit vector): its components "
                                "already range over [-1, 1]", q.span)
            if key.endswith(".angle") or self.mnames.is_angle_joint(key):
                raise MbslError(f"'{q.name}' is an angle: restrict it with 'limit {q.name} in "
                                "[LO, HI]'; its cosine and sine already range over [-1, 1]",
                                q.span)
            if key in self.mnames.joints and not self.mnames.is_distance_joint(key):
                kind = self.mnames.joints[key][0]
                raise MbslError(f"joint '{key}' is a {kind}: it has no variable to bound"
                                + _why_no_variable(kind), q.span)
            lo, hi = self.range(st.range, f"the bound on '{q.name}'", allow_point=False)
            for k in self.mnames.expand(key):
                if k.endswith((".angle", ".orientation")):
                    continue
                if k in bounds:
                    raise MbslError(f"'{k}' is bounded twice", st.span,
                                    [Note("first bounded here", bounds[k][2])])
                bounds[k] = (lo, hi, st.span)
        return bounds

    def joint_limits(self) -> dict:
        """The ranges of the limits on distance joints (a leg's or slider's reach)."""
        out = {}
        for st in self.program.statements:
            if isinstance(st, S.LimitStmt) and isinstance(st.target, S.Name) \
                    and (self.mnames.is_distance_joint(st.target.name)
                         or self.mnames.patch_parameter(st.target.name)):
                out[st.target.name] = self.range(st.range, f"the limit on '{st.target.name}'",
                                                 allow_point=False)
        return out

    def constant_expr(self, e: S.Expr, what: str) -> sympy.Expr:
        """A constant expression, constants kept as symbols, its value checked."""
        v = self.lower(e, "const")
        self.check_value(v, e.span, what)
        return v

    def build_mechanism(self):
        if self.mnames.geometry is None:
            return
        builder = ModelBuilder(self.program.statements, self.file, self.program.source_of,
                               self.constant_expr, lambda v: v.xreplace(self.const_values))
        model = builder.build()
        required, soft, roles = self.required_quantities()
        bounds = self.bound_ranges()
        limits = self.joint_limits()
        # the elements an eq or limit statement names: they must stay in the lowered model
        mentioned = set()
        for st in self.program.statements:
            if isinstance(st, (S.EqStmt, S.LimitStmt)):
                for side in (getattr(st, "lhs", None), getattr(st, "rhs", None),
                             getattr(st, "target", None)):
                    if side is not None and not isinstance(side, S.Rotation):
                        mentioned |= {n.name.split(".")[0] for n in _names(side)}
        lowering_class = geometry_lowering(model.geometry)
        low = lowering_class(model, required, bounds, limits, self.const_values, self.file,
                             soft, frozenset(roles), frozenset(mentioned)).run()
        self.lowering = low
        # the angles in the order of their variables, so the circles follow the variables
        # (as in a file of equations, where both follow the declarations)
        order = {v.name: k for k, v in enumerate(low.variables)}
        for a in sorted(low.angles, key=lambda a: order.get(a.cos, len(order))):
            self.angles[a.name] = a
            self.angle_symbols[sympy.Symbol(a.name)] = a
        for v in low.variables:
            self._declare_generated(v)
            self.add_variable(v)
        self.mech_equations = list(low.equations)
        self.mechanism = Mechanism(model, dict(low.quantities), low.class_angle_names(),
                                   low.drawing, tuple(low.implied), low.locate)
        self.warnings.extend(low.notes)
        used = set()
        for st in self.program.statements:
            if isinstance(st, (S.EqStmt, S.LimitStmt, S.SectionItem)):
                for side in (getattr(st, "lhs", None), getattr(st, "rhs", None),
                             getattr(st, "target", None)):
                    if side is not None and not isinstance(side, S.Rotation):
                        used |= {n.name.split(".")[0] for n in _names(side)}
            elif isinstance(st, (S.RoleStmt, S.SingularStmt)):
                used |= {i.name.split(".")[0] for i in st.names}
            elif isinstance(st, S.BoundItem):
                used.add(st.quantity.name.split(".")[0])
        if self.options.wrt:
            used |= {n.split(".")[0] for n in self.options.wrt}
        self.warnings.extend(builder.unused_point_warnings(model, used))

    def _declare_generated(self, v: Variable):
        """A variable the mechanism generates: its name must be free."""
        name = v.name
        if name in self.as_names or name in self.mnames.joints:
            return  # named by the user ('as (C, S)'), or a joint's own distance
        d = self.decls.get(name)
        if d is not None:
            raise MbslError(f"'{name}' is a name the compiler generates ({v.origin.description}); "
                            "it clashes with a name declared here: rename one of them",
                            d.span, [Note("the generated name comes from here", v.origin.span)])
        self.decls[name] = _Decl("mechvar", v.origin.span)

    def _quantity(self, e: S.Name, mode: str) -> sympy.Expr:
        name = e.name
        key = self.mnames.key(name, e.span, self.file)
        if mode == "const":
            raise MbslError(f"'{name}' is a quantity of the mechanism; a constant expression is "
                            "needed here", e.span)
        if key in self.mnames.points:
            coords = ", ".join(f"{name}.{c}" for c in "xyz"[: self.mnames.dim])
            raise MbslError(f"point '{name}' is a position, not a number: use {coords}", e.span)
        if key in self.mnames.bodies or key == GROUND:
            attrs = "xyz"[: self.mnames.dim]
            coords = ", ".join(f"{name}.{c}" for c in attrs)
            angle = f" or {name}.angle" if self.mnames.geometry == "planar" else \
                f"; {name}.orientation in a section"
            raise MbslError(f"body '{name}' is a pose, not a number: use {coords}{angle}", e.span)
        q = self.mechanism.quantities.get(key)
        if q is None:
            kind = self.mnames.joints[key][0]
            raise MbslError(f"joint '{key}' is a {kind}: it has no variable"
                            + _why_no_variable(kind), e.span)
        if q.kind == "orientation":
            raise MbslError(f"'{name}' is an orientation, not a number: it can only be held by "
                            f"'section {name} = rot(AXIS, ANGLE)'", e.span)
        if q.kind == "direction":
            raise MbslError(f"'{name}' is a direction (a unit vector), not a number: name it in "
                            "a role (output, input, singular wrt)", e.span)
        if q.kind == "angle":
            if mode != "angle":
                via = (f" or its variables {q.variables[0]}, {q.variables[1]}"
                       if q.variables else "")
                raise MbslError(f"'{name}' is an angle: it can only appear inside sin() or cos(); "
                                f"use cos({name}), sin({name}){via}", e.span)
            return q.expr
        if mode == "angle":
            what = "a distance" if q.kind == "distance" else "a coordinate"
            raise MbslError(f"'{name}' is {what}, not an angle: sin() and cos() take angles",
                            e.span)
        return q.expr

    def mechanism_variables(self, name: str, span: Optional[Span], what: str):
        """The variables a mechanism name in a role or wrt list stands for; None if it is
        not the mechanism's."""
        key = self.mnames.key(name, span, self.file)
        if key is None:
            return None
        if key == GROUND:
            raise MbslError(f"'{what}' names the ground, whose pose is fixed", span,
                            file=self.file)
        out = []
        parts = self.mnames.expand(key)
        for k in parts:
            q = self.mechanism.quantities.get(k)
            if q is None:
                kind = self.mnames.joints[k][0]
                raise MbslError(f"joint '{k}' is a {kind}: it has no variable for '{what}'"
                                + _why_no_variable(kind),
                                span, file=self.file)
            out.extend(q.variables)
        return out

    def add_section(self, st: S.SectionItem) -> None:
        """Lower a section and keep its equations. A --section on a quantity a section of the
        file already holds replaces the file's (a note says so): that is what a user who cuts
        elsewhere means, and what a sweep of sections needs. Two sections of one origin on
        the same quantity are refused: the same cut twice cuts once, but counted twice it
        would lower the expected dimension below the set's; at two values nothing is left."""
        subject = self._section_subject(st)
        earlier = self.section_subjects.get(subject) if subject is not None else None
        if earlier is not None and st.span.on_command_line and not earlier.on_command_line:
            what = self.program.source_of(st.lhs.span)
            self._replace_section(earlier, st, f"section on '{what}'")
            earlier = None
        equations = self.section(st)
        for e in equations:
            for prior in self.sections:
                if _same_cut(e.expr, prior.expr, self.const_values):
                    raise MbslError("this section repeats an earlier one (the same equation up "
                                    "to a factor): the same cut twice would lower the "
                                    "expected dimension once too often; give it once",
                                    st.span, [Note("the earlier section is here",
                                                   prior.origin.span)])
        if earlier is not None:
            raise MbslError(f"this section holds '{self.program.source_of(st.lhs.span)}' a "
                            "second time, at another value: no configuration is on both "
                            "cuts; give one", st.span,
                            [Note("the earlier section is here", earlier)])
        if subject is not None:
            self.section_subjects[subject] = st.span
        self.sections.extend(equations)

    def _section_angle(self, st: S.SectionItem) -> Optional[tuple[str, str]]:
        """The cosine and sine variables of the angle a section's left side names (a body's
        angle, a revolute joint, a declared angle), or None for any other left side."""
        if not isinstance(st.lhs, S.Name):
            return None
        name = st.lhs.name
        if self.mechanism is not None and ("." in name or self.mnames.is_element(name)):
            q = self.mechanism.quantities.get(self.mnames.key(name, st.lhs.span, self.file))
            return tuple(q.variables) if q is not None and q.kind == "angle" else None
        if name in self.angles and self.decls.get(name, _Decl("", st.span)).kind == "angle":
            return self.angles[name].cos, self.angles[name].sin
        return None

    def _section_subject(self, st: S.SectionItem):
        """What a section holds, comparable between sections: a body's orientation (its
        class), an angle (its cosine and sine), else the left side as an expression."""
        if isinstance(st.rhs, S.Rotation):
            return None  # held_orientations compares orientations (_orientation_section)
        pair = self._section_angle(st)
        if pair is not None:
            return ("angle",) + pair
        lhs = sympy.expand(self.lower(st.lhs, "eq").xreplace(self.const_values))
        _, monic = sympy.factor_terms(lhs).as_coeff_Mul()  # 2*P.z holds what P.z holds
        return ("expr", sympy.srepr(monic))

    def _replace_section(self, span: Span, st: S.SectionItem, what: str) -> None:
        """The file's section at span gives way to the --section st, with a note naming
        both."""
        self._drop_section(span)
        self.warnings.append(Diagnostic(
            "note", f"this replaces the file's {what} "
            f"('section {self.program.source_of(span)}')", st.span,
            (Note("the file's section is here", span),)))

    def _drop_section(self, span: Span) -> None:
        """Forget the section statement at span: its equations, halved ranges and held
        orientation."""
        self.sections = [e for e in self.sections if e.origin.span != span]
        self.section_halves = [h for h in self.section_halves if h[2] != span]
        self.held_orientations = {c: held for c, held in self.held_orientations.items()
                                  if held[1] != span}
        self.section_subjects = {k: s for k, s in self.section_subjects.items() if s != span}

    def section(self, st: S.SectionItem) -> list[Equation]:
        origin = Origin("section", "section " + self.program.source_of(st.span), st.span)
        if isinstance(st.rhs, S.Rotation):
            return self._orientation_section(st, origin)
        angle = self._angle_section(st, origin)
        if angle is not None:
            return [angle]
        lhs = self.lower(st.lhs, "eq")
        rhs = self.lower(st.rhs, "eq")
        expr = lhs - rhs
        if not self._has_unknowns(expr):
            raise MbslError("this section has no variables: both sides are constant", st.span)
        return [Equation(expr, "section", origin)]

    def _orientation_section(self, st: S.SectionItem, origin: Origin) -> list[Equation]:
        """``section B.orientation = ROT`` (spatial): equations that admit that rotation only."""
        from ..mechanism.spatial import rotation_of
        if self.mnames.geometry is None:
            raise MbslError("an orientation section holds a body of a spatial mechanism; "
                            "there are no bodies here", st.rhs.span)
        if self.mnames.geometry != "spatial":
            raise MbslError("an orientation section needs a spatial mechanism; in a planar "
                            "one a body's orientation is its angle: 'section B.angle = ...'",
                            st.rhs.span)
        lhs = st.lhs
        name = lhs.name if isinstance(lhs, S.Name) else ""
        base, _, attr = name.partition(".")
        if attr != "orientation" or base not in self.mnames.bodies:
            if base == GROUND and attr == "orientation":
                raise MbslError("the ground's orientation is the world frame: it cannot be cut",
                                lhs.span)
            raise MbslError("a rotation can only be equated to a body's orientation: write "
                            "'section BODY.orientation = rot(AXIS, ANGLE)'", lhs.span)
        factors = []
        for f in st.rhs.factors:
            if isinstance(f.axis, S.Ident):
                if f.axis.name not in ("x", "y", "z"):
                    raise MbslError(f"unknown axis '{f.axis.name}': an axis is x, y, z or a "
                                    "vector (AX, AY, AZ)", f.axis.span)
                axis = [sympy.Integer(int(f.axis.name == a)) for a in "xyz"]
            else:
                comps = f.axis.components
                if len(comps) != 3:
                    raise MbslError(f"a rotation axis has 3 components, not {len(comps)}",
                                    f.axis.span)
                values = [self.constant(c, "a component of a rotation axis") for c in comps]
                norm2 = sum(v ** 2 for v in values)
                if is_zero_value(norm2):
                    raise MbslError("the rotation axis is the zero vector: it gives no direction",
                                    f.axis.span)
                axis = list(unit_vector(values))
            factors.append((axis, self.constant(f.angle, "the angle of a rotation")))
        r0 = rotation_of(factors)
        equations, halves = self.lowering.orientation_section(base, r0, origin, lhs.span)
        cls = self.lowering.class_of[base]
        held = self.held_orientations.get(cls)
        if held is not None and st.span.on_command_line and not held[1].on_command_line:
            # a --section replaces the file's, as in add_section
            self._replace_section(held[1], st, f"orientation section on '{held[0]}'")
        if cls in self.held_orientations:
            # a second hold is 3 more equations on 3 freedoms already used: a contradiction
            # or a dependent cut, and the expected dimension 3 too low either way
            other, span = self.held_orientations[cls]
            same = "" if other == base else (f" (bodies '{other}' and '{base}' keep one "
                                             "orientation: they are joined by prismatic joints)")
            raise MbslError(f"the orientation of body '{base}' is held a second time{same}: "
                            "one orientation section per body", st.span,
                            [Note("it is held here", span)])
        self.held_orientations[cls] = (base, st.span)
        for var_name, positive in halves:
            self.section_halves.append((var_name, positive, st.span))
        notes = ("u.v0 = 0", "u.n0 = 0", "v.n0 = 0")
        return [Equation(sympy.expand(e), "section", origin, note=n)
                for e, n in zip(equations, notes)]

    def _angle_section(self, st: S.SectionItem, origin: Origin) -> Optional[Equation]:
        """``section A = v`` for an angle A (a body's angle, a revolute joint, a declared
        angle): one equation, sin(A - v) = 0, and the range of the cosine or the sine
        halved so that the opposite angle v + pi, its other root, is excluded."""
        pair = self._section_angle(st)
        if pair is None:
            return None
        name = st.lhs.name
        cos, sin = pair
        value = self.constant(st.rhs, "the angle of a section")
        v = float(value)
        self._section_within_limit(name, v, st)
        c, s_ = sympy.Symbol(cos), sympy.Symbol(sin)
        # sin(A - v) = sin(A) cos(v) - cos(A) sin(v)
        expr = s_ * sympy.cos(value) - c * sympy.sin(value)
        if abs(math.cos(v)) >= abs(math.sin(v)):
            half = (cos, math.cos(v) > 0)
        else:
            half = (sin, math.sin(v) > 0)
        self.section_halves.append((half[0], half[1], st.span))
        return Equation(expr, "section", origin,
                        note=f"{name} = {self.program.source_of(st.rhs.span)}")

    def _section_within_limit(self, name: str, v: float, st: S.SectionItem) -> None:
        """A section that holds an angle outside its own limit cuts nothing: the section
        is empty, and trace would find no point without saying why (a slip of sign, or
        degrees for radians). Angles compare modulo 2 pi."""
        for lim in self.program.statements:
            if not (isinstance(lim, S.LimitStmt) and isinstance(lim.target, S.Name)
                    and lim.target.name == name):
                continue
            lo = float(self.constant(lim.range.lo, "the lower bound of a limit"))
            hi = float(self.constant(lim.range.hi, "the upper bound of a limit"))
            k = math.ceil((lo - v) / (2 * math.pi) - 1e-12)
            if v + 2 * math.pi * k > hi + 1e-12:
                raise MbslError(f"this section holds '{name}' at {v:.6g}, outside its limit "
                                f"[{lo:.6g}, {hi:.6g}]: the section of the singular set is "
                                "empty", st.span, [Note("the limit is here", lim.span)])

    # ------------------------------------------------------------ expressions
    def lower(self, e: S.Expr, mode: str) -> sympy.Expr:
        """Lower an expression; mode is "const" (constants only), "eq" or "angle".

        In "angle" mode angle names are allowed bare (the argument of sin/cos
        or the target of a limit).
        """
        if isinstance(e, S.Num):
            return sympy.Rational(e.text)
        if isinstance(e, S.Name):
            return self._name(e, mode)
        if isinstance(e, S.Unary):
            v = self.lower(e.operand, mode)
            return -v if e.op == "-" else v
        if isinstance(e, S.Binary) and e.op in "+-":
            return self._sum(e, mode)
        if isinstance(e, S.Binary):
            result = self._binary(e, mode)
            if e.op in "*/" and not self._has_unknowns(result):
                value = real_value(result.xreplace(self.const_values))
                if value is not None and abs(value) > MAX_MAGNITUDE:
                    raise MbslError("this constant is too large (beyond 1e300)", e.span)
            return result
        if isinstance(e, S.Call):
            return self._call(e, mode)
        raise TypeError(e)  # pragma: no cover

    def _name(self, e: S.Name, mode: str) -> sympy.Expr:
        name = e.name
        if name in BUILTIN_CONSTANTS:
            return BUILTIN_CONSTANTS[name]
        if name in BUILTIN_FUNCTIONS:
            raise MbslError(f"'{name}' is a function; call it as {name}(...)", e.span)
        if self.mnames.geometry is not None and ("." in name or self.mnames.is_element(name)):
            return self._quantity(e, mode)
        d = self.decls.get(name)
        if d is None:
            raise MbslError(f"undeclared name '{name}'" + _suggest(name, self.decls), e.span)
        if d.kind == "const":
            if name not in self.defined_consts:
                raise MbslError(f"constant '{name}' is used before its definition", e.span,
                                [Note(f"'{name}' is defined here", d.span)])
            return sympy.Symbol(name)
        if mode == "const":
            what = {"angle": "an angle", "label": "a limit label"}.get(d.kind, "a variable")
            raise MbslError(f"'{name}' is {what}; a constant expression is needed here", e.span)
        if d.kind == "angle":
            if mode != "angle":
                a = self.angles[name]
                raise MbslError(f"angle '{name}' can only appear inside sin() or cos(); "
                                f"use cos({name}), sin({name}) or its variables {a.cos}, {a.sin}",
                                e.span)
            return sympy.Symbol(name)
        if name not in self.var_names:
            raise MbslError(f"'{name}' is generated by a limit and cannot be used in an equation",
                            e.span, [Note("it is generated here", d.span)])
        return sympy.Symbol(name)

    def _has_unknowns(self, v: sympy.Expr) -> bool:
        return any(s not in self.const_values for s in v.free_symbols)

    def _first_unknown_name(self, e: S.Expr) -> Optional[S.Name]:
        """The first name in e that is a variable or an angle (for error spans)."""
        for n in _names(e):
            d = self.decls.get(n.name)
            if d is not None and d.kind != "const":
                return n
        return None

    def check_value(self, v: sympy.Expr, span: Span, what: str = "this constant expression"):
        value = v.xreplace(self.const_values)
        if value.has(sympy.zoo, sympy.nan, sympy.oo, -sympy.oo) or real_value(value) is None:
            shown = _short(value)
            if not shown.startswith("it is"):
                shown = "it is " + shown
            raise MbslError(f"{what} has no real finite value ({shown})", span)
        if abs(real_value(value)) > MAX_MAGNITUDE:
            raise MbslError(f"{what} is too large (beyond 1e300)", span)
        return value

    def _sum(self, e: S.Binary, mode: str) -> sympy.Expr:
        """a + b - c + ...: the terms of the left spine in a loop (a long sum is not deep)."""
        terms = []
        while isinstance(e, S.Binary) and e.op in "+-":
            terms.append((e.op, e.right))
            e = e.left
        out = [self.lower(e, mode)]
        for op, term in reversed(terms):
            v = self.lower(term, mode)
            out.append(v if op == "+" else -v)
        return sympy.Add(*out)

    def _binary(self, e: S.Binary, mode: str) -> sympy.Expr:
        if e.op in ("+", "-"):
            return self._sum(e, mode)
        left = self.lower(e.left, mode)
        right = self.lower(e.right, mode)
        if e.op == "*":
            return left * right
        if e.op == "/":
            if self._has_unknowns(right):
                culprit = self._first_unknown_name(e.right) or e.right
                raise MbslError("division by an expression in the variables: equations must be "
                                "polynomial (multiply both sides instead)", culprit.span)
            value = right.xreplace(self.const_values)
            if is_zero_value(value):
                raise MbslError("division by zero", e.right.span)
            if real_value(value) is None:
                self.check_value(right, e.right.span)
            return left / right
        # power
        if self._has_unknowns(right):
            culprit = self._first_unknown_name(e.right) or e.right
            raise MbslError("the exponent must be a constant: a symbolic power is not polynomial",
                            culprit.span)
        if self._has_unknowns(left):
            n = is_integer_value(right.xreplace(self.const_values))
            if n is None:
                raise MbslError("the power of a variable expression must be a non-negative "
                                f"integer, not {_short(right.xreplace(self.const_values))}",
                                e.right.span)
            if n < 0:
                raise MbslError(f"negative power ({n}) of a variable expression: equations must "
                                "be polynomial", e.right.span)
            if n > MAX_POWER:
                raise MbslError(f"the power {_short(sympy.Integer(n))} of a variable expression is too large (at most "
                                f"{MAX_POWER})", e.right.span)
            return left ** n
        base = left.xreplace(self.const_values)
        exponent = real_value(right.xreplace(self.const_values))
        if is_zero_value(base) and (exponent or 0) < 0:
            raise MbslError("division by zero (zero to a negative power)", e.span)
        size = power_size(base, right.xreplace(self.const_values))
        if size is not None:
            raise MbslError(f"the value of this power is {size}", e.span)
        result = left ** right
        self.check_value(result, e.span)
        return result

    def _call(self, e: S.Call, mode: str) -> sympy.Expr:
        fname = e.func.name
        if fname not in BUILTIN_FUNCTIONS:
            if fname in self.decls:
                raise MbslError(f"'{fname}' is not a function", e.func.span)
            hint = _suggest(fname, BUILTIN_FUNCTIONS)
            raise MbslError(f"unknown function '{fname}'"
                            + (hint or "; the functions are " + ", ".join(BUILTIN_FUNCTIONS)),
                            e.func.span)
        arity, fn = BUILTIN_FUNCTIONS[fname]
        if len(e.args) != arity:
            raise MbslError(f"{fname}() takes {arity} argument{'s' if arity > 1 else ''}, "
                            f"got {len(e.args)}", e.span)
        if fname in ("sin", "cos") and mode != "const":
            arg = self.angle_argument(e.args[0], f"{fname}()")
            return fn(arg)
        args = [self.lower(a, mode) for a in e.args]
        for a, node in zip(args, e.args):
            if self._has_unknowns(a):
                culprit = self._first_unknown_name(node) or node
                raise MbslError(f"{fname}() of a variable is not polynomial; only sin() and cos() "
                                "of angles may appear in equations", culprit.span)
        result = fn(*args)
        self.check_value(result, e.span, self.program.source_of(e.span) or f"{fname}(...)")
        return result

    def angle_argument(self, e: S.Expr, where: str) -> sympy.Expr:
        """An integer combination of angles plus a constant, checked."""
        what = f"the argument of {where}" if where.endswith("()") else "the limited expression"
        culprit = self._first_variable(e)
        if culprit is not None:
            raise MbslError(f"{where} of a non-angle: '{culprit.name}' is a variable, not an "
                            "angle (declare it with 'angle', or use an angle's cosine and sine "
                            "variables directly)", culprit.span)
        v = self.lower(e, "angle")
        angles = [s for s in v.free_symbols if s in self.angle_symbols]
        try:
            poly = sympy.Poly(v, *angles) if angles else None
        except sympy.PolynomialError:
            poly = None
            raise MbslError(f"{what} must be an integer combination of angles plus a constant",
                            e.span) from None
        if poly is not None:
            if poly.total_degree() > 1:
                raise MbslError(f"{what} must be linear in the angles (an integer combination "
                                "such as 2*g1 - g2)", e.span)
            for a in angles:
                coeff = sympy.expand(v).coeff(a)
                n = is_integer_value(coeff.xreplace(self.const_values))
                if n is None:
                    raise MbslError(f"the coefficient of angle '{a}' in {where} must be an "
                                    f"integer, not {_short(coeff)}", e.span)
                if abs(n) > MAX_POWER:
                    raise MbslError(f"the coefficient of angle '{a}' in {where} is too large "
                                    f"({_short(sympy.Integer(n))}; at most {MAX_POWER})", e.span)
                if coeff.free_symbols:
                    v = sympy.expand(v).subs(a, 0) + n * a
        return v

    def _first_variable(self, e: S.Expr) -> Optional[S.Name]:
        found = self._first_unknown_name(e)
        if found is None:
            return None
        d = self.decls[found.name]
        if d.kind == "angle" or self.mnames.is_angle_joint(found.name):
            # an angle is fine here; look for a variable elsewhere
            return self._first_plain_variable(e)
        return found

    def _first_plain_variable(self, e: S.Expr) -> Optional[S.Name]:
        for n in _names(e):
            d = self.decls.get(n.name)
            if d is not None and d.kind in ("var", "anglevar", "limitvar"):
                return n
        return None

    def constant(self, e: S.Expr, what: str) -> sympy.Expr:
        v = self.lower(e, "const")
        return self.check_value(v, e.span, what)

    # ------------------------------------------------------------- statements
    def run(self) -> System:
        self.limit_names = {}
        self.collect()
        program = self.program
        name = None
        mech_span = None
        singular: Optional[S.SingularStmt] = None
        roles = {"output": [], "input": []}
        for st in program.statements:
            if isinstance(st, S.MechanismStmt):
                if mech_span is not None:
                    raise MbslError("a file describes one mechanism: 'mechanism' appears twice",
                                    st.span, [Note("first named here", mech_span)])
                name, mech_span = st.name.name, st.span
            elif isinstance(st, S.ConstDef):
                value = self.constant(st.expr, f"constant '{st.name.name}'")
                self.constants.append(Constant(st.name.name, value,
                                               Origin("const", f"const {st.name.name}", st.span),
                                               program.source_of(st.expr.span)))
                self.const_values[sympy.Symbol(st.name.name)] = value
                self.defined_consts.add(st.name.name)
            elif isinstance(st, S.VarDecl):
                lo, hi = self.range(st.range, f"variable '{st.name.name}'", allow_point=False)
                self.add_variable(Variable(st.name.name, lo, hi, "var",
                                           Origin("var", f"var {st.name.name}", st.span)))
            elif isinstance(st, S.AngleDecl):
                a = self.angles[st.name.name]
                self.angle_symbols[sympy.Symbol(a.name)] = a
                one = sympy.Integer(1)
                self.add_variable(Variable(a.cos, -one, one, "cos", a.origin))
                self.add_variable(Variable(a.sin, -one, one, "sin", a.origin))
        # the mechanism, once every constant has its value; its variables may be named by
        # the roles below
        self.build_mechanism()
        for st in program.statements:
            if isinstance(st, S.RoleStmt):
                for ident in st.names:
                    for v in self.resolve_variable(ident.name, ident.span, f"{st.role}"):
                        if v in roles[st.role]:
                            raise MbslError(f"'{ident.name}' is already an {st.role}", ident.span)
                        roles[st.role].append(v)
            elif isinstance(st, S.SingularStmt):
                if singular is not None:
                    raise MbslError("'singular wrt' appears twice", st.span,
                                    [Note("first given here", singular.span)])
                singular = st
        for role, given in (("output", self.options.outputs), ("input", self.options.inputs)):
            for n in given:
                for v in self.resolve_variable(n, None, f"--{role}"):
                    if v in roles[role]:
                        raise MbslError(f"--{role} {n}: '{n}' is already an {role}",
                                        file=self.file)
                    roles[role].append(v)
        # the names generated by limits are variables from here on (wrt may name them)
        equations = list(self.mech_equations)
        limits = []
        for st in program.statements:
            if isinstance(st, S.EqStmt):
                equations.append(self.equation(st))
            elif isinstance(st, S.LimitStmt):
                limit = self.limit(st)
                _refuse_second_limit(limit, limits, self.program.source_of(st.target.span))
                limits.append(limit)
            elif isinstance(st, S.SectionItem):
                self.add_section(st)
        if not equations and self.mechanism is None:
            raise MbslError("the file has no 'eq' statement: there is no system to compile",
                            Span.point(self.file, 1, 1))
        wrt, wrt_span = self.resolve_wrt(singular, roles)
        for var_name, positive, span in self.section_halves:
            k = next(i for i, v in enumerate(self.variables) if v.name == var_name)
            v = self.variables[k]
            lo, hi = (sympy.Integer(0), v.hi) if positive else (v.lo, sympy.Integer(0))
            if real_value(hi - lo) <= 0:
                raise MbslError(f"this section leaves '{var_name}' no range", span)
            self.variables[k] = Variable(v.name, lo, hi, v.kind, v.origin, v.block)
        return System(
            name=name or file_stem(self.file, "mechanism"),
            file=self.file,
            constants=tuple(self.constants),
            angles=tuple(self.angles[a.name] for a in self.angle_symbols.values()),
            variables=tuple(self.variables),
            equations=tuple(equations),
            limits=tuple(limits),
            outputs=tuple(roles["output"]),
            inputs=tuple(roles["input"]),
            wrt=wrt,
            wrt_span=wrt_span,
            warnings=tuple(self.warnings),
            passes=("lower",),
            sections=tuple(self.sections),
            mechanism=self.mechanism,
        )

    def add_variable(self, v: Variable):
        self.variables.append(v)
        self.var_names.add(v.name)

    def range(self, r: S.Range, what: str, allow_point: bool):
        lo = self.constant(r.lo, f"the lower bound of {what}")
        hi = self.constant(r.hi, f"the upper bound of {what}")
        width = real_value(hi - lo)
        if width is not None and width < 0 and not is_zero_value(hi - lo):
            raise MbslError(f"the range of {what} is reversed: {number_text(lo)} > {number_text(hi)} "
                            "(write [lo, hi] with lo < hi)", r.span)
        if is_zero_value(hi - lo) and not allow_point:
            raise MbslError(f"the range of {what} is empty: both bounds are {number_text(lo)} "
                            "(use 'const' for a fixed value)", r.span)
        return lo, hi

    def resolve_variable(self, name: str, span: Optional[Span], what: str) -> list[str]:
        """A name in a role or wrt list -> the variable names it stands for."""
        if self.mnames.geometry is not None:
            found = self.mechanism_variables(name, span, what)
            if found is not None:
                return found
        if name in self.angles:
            a = self.angles[name]
            return [a.cos, a.sin]
        d = self.decls.get(name)
        if d is None:
            raise MbslError(f"'{what}' names '{name}', which is not declared"
                            + _suggest(name, [n for n, x in self.decls.items()
                                              if x.kind not in ("const",)]),
                            span, file=self.file)
        if d.kind == "const":
            raise MbslError(f"'{name}' is a constant; '{what}' takes variables or angles",
                            span, file=self.file)
        return [name]

    def equation(self, st: S.EqStmt) -> Equation:
        lhs = self.lower(st.lhs, "eq")
        rhs = self.lower(st.rhs, "eq")
        expr = lhs - rhs
        degree = _degree(expr, self.var_names)
        if degree > MAX_DEGREE:
            raise MbslError(f"this equation has degree {_short(sympy.Integer(degree))}, too large "
                            f"(at most {MAX_DEGREE})", st.span)
        if not self._has_unknowns(expr):
            if self._has_unknowns(lhs) or self._has_unknowns(rhs):
                raise MbslError("the two sides of this equation are identical: it says nothing "
                                "(its variables cancel out)", st.span)
            raise MbslError("this equation has no variables: both sides are constant", st.span)
        return Equation(expr, "kinematic", Origin("eq", self.program.source_of(st.span), st.span))

    def limited_variable(self, target: S.Name) -> str:
        """The variable a distance limit applies to: a quantity (P.x) is its emitted variable
        (P_x), not the name as written."""
        name = target.name
        if self.mechanism is not None and ("." in name or self.mnames.is_element(name)):
            key = self.mnames.key(name, target.span, self.file)
            q = self.mechanism.quantities.get(key)
            if q is not None and len(q.variables) == 1:
                return q.variables[0]
        return name

    def _limit_within_range(self, name: str, st: S.LimitStmt, lo, hi) -> None:
        var = next((v for v in self.variables if v.name == name), None)
        if var is None:
            return
        below = real_value(lo - var.lo) < 0 and not is_zero_value(lo - var.lo)
        above = real_value(hi - var.hi) > 0 and not is_zero_value(hi - var.hi)
        if below or above:
            self.warnings.append(warning(
                f"the limit [{number_text(lo)}, {number_text(hi)}] on '{var.name}' reaches beyond its range "
                f"[{number_text(var.lo)}, {number_text(var.hi)}]: only their intersection is searched",
                st.range.span, [Note(f"the range of '{var.name}' is given here", var.origin.span)]))

    def limit(self, st: S.LimitStmt) -> Limit:
        label, (a_name, b_name), distance = self.limit_names[id(st)]
        text = self.program.source_of(st.span)
        origin = Origin("limit", text, st.span)
        if distance:
            lo, hi = self.range(st.range, f"the limit on '{st.target.name}'", allow_point=False)
            variable = self.limited_variable(st.target)
            self._limit_within_range(variable, st, lo, hi)
            return Limit(label, "distance", lo, hi, origin, a_name, b_name, variable=variable,
                         subject=self.program.source_of(st.target.span))
        target = st.target
        kind = self.decls.get(target.name, _Decl("", target.span)).kind \
            if isinstance(target, S.Name) else ""
        if kind == "const":
            raise MbslError(f"'{target.name}' is a constant; a limit applies to a variable or to "
                            "an angle combination such as g2 - g1", target.span)
        if kind == "limitvar":
            raise MbslError(f"'{target.name}' is generated by a limit and cannot be limited "
                            "itself; a limit applies to a declared variable or angle",
                            target.span, [Note("it is generated here",
                                               self.decls[target.name].span)])
        plain = self._first_plain_variable(target)
        if plain is not None:
            raise MbslError("a limit applies to a single variable or to an integer combination "
                            f"of angles such as g2 - g1; here '{plain.name}' is a variable inside "
                            "an expression", plain.span)
        v = self.angle_argument(target, "a limit")
        coeffs, shift = _split_angles(v, self.angle_symbols)
        if not coeffs:
            raise MbslError("a limit applies to a variable or to an angle combination; this "
                            "expression is constant", target.span)
        lo, hi = self.range(st.range, "the angle limit", allow_point=False)
        width = real_value(hi - lo)
        if width is not None and width >= 2 * 3.141592653589793 - 1e-15:
            if (hi - lo - 2 * sympy.pi).is_nonnegative is not False:
                raise MbslError(f"the angle limit spans {number_text(hi - lo)} rad, 2π or more: it does "
                                "not restrict the angle (bounds are in radians; use 60*deg for "
                                "degrees)", st.range.span)
        terms = tuple((str(a), n) for a, n in coeffs)
        return Limit(label, "angle", lo, hi, origin, a_name, b_name, angle_terms=terms,
                     shift=shift, subject=self.program.source_of(target.span))

    def resolve_wrt(self, singular, roles):
        if self.options.wrt in (("none",), ("outputs",), ("inputs",)):
            # keywords, so never a user's name: --wrt none|outputs|inputs as in the file
            role = self.options.wrt[0]
            if role == "none":
                return None, None
            if not roles[role[:-1]]:
                raise MbslError(f"--wrt {role}, but no '{role[:-1]}' statement declares any "
                                f"{role}", file=self.file)
            return tuple(roles[role[:-1]]), (singular.span if singular else None)
        if self.options.wrt is not None:
            names: list[str] = []
            for n in self.options.wrt:
                for v in self.resolve_variable(n, None, "--wrt"):
                    if v not in names:
                        names.append(v)
            return tuple(names), (singular.span if singular else None)
        if singular is None or singular.role == "none":
            return None, (singular.span if singular else None)
        if singular.role in ("outputs", "inputs"):
            role = singular.role[:-1]
            if not roles[role]:
                raise MbslError(f"'singular wrt {singular.role}' but no '{role}' statement "
                                f"declares any {singular.role}", singular.span)
            return tuple(roles[role]), singular.span
        names = []
        given_by: dict[str, str] = {}
        for ident in singular.names:
            for v in self.resolve_variable(ident.name, ident.span, "singular wrt"):
                if v in names:
                    by = given_by[v]
                    if by != ident.name and by in self.angles:
                        a = self.angles[by]
                        raise MbslError(f"'{ident.name}' is listed twice: angle '{by}' already "
                                        f"stands for {a.cos} and {a.sin}", ident.span)
                    raise MbslError(f"'{ident.name}' is listed twice", ident.span)
                names.append(v)
                given_by[v] = ident.name
        return tuple(names), singular.span


def _names(e: S.Expr):
    """The names in e, left to right, without recursion (sums may be long)."""
    stack = [e]
    while stack:
        node = stack.pop()
        if isinstance(node, S.Name):
            yield node
        elif isinstance(node, S.Unary):
            stack.append(node.operand)
        elif isinstance(node, S.Binary):
            stack.extend((node.right, node.left))
        elif isinstance(node, S.Call):
            stack.extend(reversed(node.args))


def _split_angles(v: sympy.Expr, angle_symbols):
    v = sympy.expand(v)
    coeffs = []
    rest = v
    present = v.free_symbols
    for a in angle_symbols:  # declaration order (a dict keeps it)
        if a in present:
            n = int(v.coeff(a))
            if n != 0:
                coeffs.append((a, n))
            rest = rest - v.coeff(a) * a
    return coeffs, sympy.expand(rest)


def _degree(e: sympy.Expr, variables) -> int:
    """An upper bound of the total degree of e once expanded and rewritten, without
    expanding it (sin/cos of n1*g1 + n2*g2 count |n1| + |n2|)."""
    if e.is_Symbol:
        return 1 if e.name in variables else 0
    if e.is_Number or not e.args:
        return 0
    if e.is_Add:
        return max(_degree(a, variables) for a in e.args)
    if e.is_Mul:
        return sum(_degree(a, variables) for a in e.args)
    if e.is_Pow:
        n = e.exp
        base = _degree(e.base, variables)
        return base * int(n) if n.is_Integer and n > 0 and base else 0
    if isinstance(e, (sympy.sin, sympy.cos)):
        arg = sympy.expand(e.args[0])
        return sum(abs(int(c)) for s, c in arg.as_coefficients_dict().items()
                   if s.is_Symbol and c.is_Integer)
    return 0


def _limited(limit: Limit):
    """What a limit restricts: a variable, or an angle combination up to its sign (g2 - g1
    and g1 - g2 are one restriction)."""
    if limit.kind == "distance":
        return ("distance", limit.variable)
    terms = tuple(sorted(limit.angle_terms))
    negated = tuple(sorted((a, -n) for a, n in limit.angle_terms))
    return ("angle", min(terms, negated))


def _refuse_second_limit(limit: Limit, earlier, what: str) -> None:
    """Two limits on one thing: their slack equations make the system degenerate (4
    equations where 2 restrict the variable) and the counts wrong: refused, with a note at
    the first; the intersection of the ranges is written as one limit."""
    key = _limited(limit)
    for e in earlier:
        if _limited(e) == key:
            raise MbslError(f"'{what}' is limited twice: give one limit (the intersection of "
                            "the ranges)", limit.origin.span,
                            [Note(f"the first limit on '{what}' is here", e.origin.span)])


def _short(v: sympy.Expr) -> str:
    """A value for a message: its SymPy text, or a float when the text is long."""
    if v.has(sympy.zoo) or v.has(sympy.oo) or v.has(-sympy.oo):
        return "it is infinite"
    if v.has(sympy.nan):
        return "it is undefined"
    try:
        s = sympy.sstr(v)
    except ValueError:  # an integer too long to print
        s = ""
    if s and len(s) <= 40:
        return s
    try:
        z = complex(sympy.N(v))
    except (TypeError, ValueError, OverflowError):
        return "a value too long to show"
    if not (math.isfinite(z.real) and math.isfinite(z.imag)):
        return "a value too large to show"
    return f"about {z.real:.6g}" if z.imag == 0 else f"about {z:.6g}"


def run(program: S.Program, options: Options = Options()) -> System:
    return _Lowerer(program, options).run()


def _same_cut(a: sympy.Expr, b: sympy.Expr, const_values) -> bool:
    """Whether two section equations a = 0, b = 0 are one equation (a = k b, k a non-zero
    number): P.z = 0.5 and 2*P.z = 1 are the same cut."""
    a, b = (sympy.expand(e.xreplace(const_values)) for e in (a, b))
    if a == b or a == -b:
        return True
    ratio = sympy.cancel(a / b)
    return ratio.is_number and not is_zero_value(ratio)


def _lowerer_over(system: System, items=(), sources=()) -> "_Lowerer":
    """A lowerer of statements over a compiled system's constants (names kept)."""
    low = _Lowerer(S.Program(system.file, tuple(items), "", tuple(sources)), Options())
    somewhere = Span.point(system.file, 1, 1)
    for c in system.constants:
        low.decls[c.name] = _Decl("const", c.origin.span or somewhere)
        low.defined_consts.add(c.name)
        low.const_values[c.symbol] = c.value
    return low


def constant_of_system(system: System, e: S.Expr, what: str, sources=()) -> sympy.Expr:
    """A constant expression over a compiled system's constants, which stay symbols (the
    values of a sweep of sections, mbslc sweep): errors located in e's text."""
    return _lowerer_over(system, (), sources).constant_expr(e, what)


def sections_of_system(system: System, items, sources=()) -> System:
    """Sections of a system no MBSL file describes (a .cuik file's): both sides are
    expressions over its variables and constants, checked and lowered as the sections of
    a file of equations; they wait in ``system.sections`` for the sections pass to append
    them after the rank conditions. sources: (pseudo-file, text) of the items' spans."""
    low = _lowerer_over(system, items, sources)
    somewhere = Span.point(system.file, 1, 1)
    for v in system.variables:
        low.decls[v.name] = _Decl("var", v.origin.span or somewhere)
        low.add_variable(v)
    low.sections = list(system.sections)
    for st in items:
        low.add_section(st)
    return system.replace(sections=tuple(low.sections))


def _why_no_variable(kind: str) -> str:
    """Why a joint kind has no variable, for the errors that name one."""
    return {"rod": " (its length is a constant; a 'leg' is a distance that varies)",
            "spherical": " (it holds its two ends together and turns freely)",
            "patch": " (its coordinates on the patch are the variables J_u and J_v, "
                     "J its name)"}.get(kind, "")
