"""What the language server knows about one MBSL text: diagnostics, names, outline.

Plain data, built on the compiler's front end and passes (no pygls here, so the benchmark
and the tests can use it directly). :func:`analyze` is the fast part, run on every change:
it parses and runs the passes up to the rank pass (``lower`` and then :data:`PIPELINE` until
``rank``: every name, expression, mechanism and limit check, and the unused-variable
warnings), which is where all but the rank pass's own warnings come from. :func:`finish`
runs the rest (``rank``, ``sections``) for the warnings only they give (an over-determined
singularity system, no rank condition); the server runs it after the typing pauses.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, is_dataclass
from typing import Optional

from .. import syntax as S
from ..errors import Diagnostic, MbslError, Span
from ..frontend.mbs import parse
from ..passes import PIPELINE, Options, lower
from . import vocabulary as V

#: the passes of the fast compile: everything before the rank pass
FAST_PASSES = tuple(name for name, _, _ in PIPELINE[: [n for n, _, _ in PIPELINE].index("rank")])


@dataclass
class Symbol:
    name: str
    kind: str  # constant, angle, variable, body, point, joint, limit, generated
    span: Optional[Span]  # the name where it is defined (the target of go to definition)
    item_span: Optional[Span]  # the whole declaration
    detail: str  # one line
    doc: object = ""  # markdown for hover, below the detail: a string, or a function making
    # it (printing a mechanism's expressions takes time: done on hover, not on every change)
    outline: bool = True  # listed in the document's symbols


@dataclass
class Analysis:
    text: str
    file: str
    program: Optional[S.Program] = None
    system: Optional[object] = None  # the System after the fast passes
    diagnostics: list[Diagnostic] = field(default_factory=list)
    symbols: dict[str, Symbol] = field(default_factory=dict)
    outline: list[Symbol] = field(default_factory=list)
    refs: list[tuple[Span, str]] = field(default_factory=list)  # every name in the source

    # -- queries ---------------------------------------------------------------
    def name_at(self, line: int, column: int) -> Optional[tuple[Span, str]]:
        """The name under a position (1-based line and column, in characters)."""
        for span, name in self.refs:
            if span.line == line == span.end_line and span.column <= column <= span.end_column:
                return span, name
        return None

    def lookup(self, name: str) -> Optional[Symbol]:
        if name in self.symbols:
            return self.symbols[name]
        if "." in name:
            return self._quantity(name)
        if name in V.FUNCTIONS:
            return Symbol(name, "builtin", None, None, f"built-in function {name}()",
                          outline=False)
        if name in V.CONSTANTS:
            value = {"pi": "π = 3.14159…", "deg": "π/180 = 0.0174533… (one degree in radians)"}
            return Symbol(name, "builtin", None, None,
                          f"built-in constant {name}: {value.get(name, '')}", outline=False)
        if name == V.GROUND:
            return Symbol(name, "body", None, None,
                          "body ground: the fixed body; its frame is the world frame",
                          outline=False)
        return None

    def hover(self, name: str) -> Optional[str]:
        sym = self.lookup(name)
        if sym is None:
            return None
        text = f"```mbsl\n{sym.detail}\n```"
        doc = sym.doc() if callable(sym.doc) else sym.doc
        return text + ("\n\n" + doc if doc else "")

    def _quantity(self, name: str) -> Optional[Symbol]:
        base = self.symbols.get(name.split(".")[0])
        mech = getattr(self.system, "mechanism", None) if self.system is not None else None
        q = mech.quantities.get(name) if mech is not None else None
        if base is None and q is None:
            return None
        detail = f"{name}: quantity of {base.kind} {base.name}" if base else name
        doc = ""
        if q is not None:
            doc = f"{q.kind}: `{_expr(q.expr)}`"
            if q.variables:
                doc += "; the variable" + ("s " if len(q.variables) > 1 else " ") + ", ".join(
                    f"`{v}`" for v in q.variables) + " of the system"
        return Symbol(name, "quantity", base.span if base else None,
                      base.item_span if base else None, detail, doc, outline=False)


def _expr(e) -> str:
    return str(e).replace("**", "^")


def _walk(node):
    """Every dataclass node below node, iteratively (sums are deep)."""
    stack = [node]
    while stack:
        n = stack.pop()
        if isinstance(n, (tuple, list)):
            stack.extend(reversed(n))
        elif is_dataclass(n):
            yield n
            stack.extend(reversed([getattr(n, f.name) for f in fields(n) if f.name != "span"]))


def _error(err: MbslError) -> Diagnostic:
    return err.diagnostic


def analyze(text: str, file: str = "<input>") -> Analysis:
    """Parse and compile up to the rank pass; never raises MbslError."""
    a = Analysis(text, file)
    try:
        a.program = parse(text, file)
    except MbslError as err:
        a.diagnostics.append(_error(err))
        return a
    try:
        options = Options()
        system = lower.run(a.program, options)
        for name, fn, enabled in PIPELINE:
            if name not in FAST_PASSES:
                break
            if enabled(options):
                system = fn(system)
        a.system = system
        a.diagnostics.extend(system.warnings)
    except MbslError as err:
        a.diagnostics.append(_error(err))
    except RecursionError:  # pragma: no cover - the front end limits the depth
        pass
    _index(a)
    return a


def finish(a: Analysis) -> list[Diagnostic]:
    """The diagnostics of the whole pipeline: the fast ones, then the rank pass's."""
    if a.system is None:
        return list(a.diagnostics)
    system = a.system
    try:
        for name, fn, enabled in PIPELINE:
            if name in FAST_PASSES or not enabled(Options()):
                continue
            system = fn(system)
    except MbslError as err:
        return list(a.diagnostics) + [_error(err)]
    seen = {id(w) for w in a.system.warnings}
    return list(a.diagnostics) + [w for w in system.warnings if id(w) not in seen]


# ------------------------------------------------------------------ the index

def _range_text(r, values) -> str:
    if r is None:
        return ""
    return f"[{_num(r[0])}, {_num(r[1])}]"


def _num(v) -> str:
    try:
        f = float(v)
    except (TypeError, ValueError):
        return _expr(v)
    text = _expr(v)
    short = f"{f:.6g}"
    return text if text == short or text.lstrip("-").isdigit() else f"{text} = {short}"


def _index(a: Analysis) -> None:
    program, system = a.program, a.system
    src = program.source_of
    variables = {v.name: v for v in system.variables} if system is not None else {}
    constants = {c.name: c for c in system.constants} if system is not None else {}
    angles = {an.name: an for an in system.angles} if system is not None else {}
    mech = getattr(system, "mechanism", None) if system is not None else None
    points = {}
    for st in program.statements:
        if isinstance(st, S.PointDef):
            points[st.name.name] = st

    def add(sym: Symbol):
        a.symbols.setdefault(sym.name, sym)
        if sym.outline:
            a.outline.append(sym)

    def var_doc(name: str) -> str:
        v = variables.get(name)
        if v is None:
            return ""
        return f"variable `{name}` in {_range_text((v.lo, v.hi), None)} ({v.kind})"

    def body_of(end: S.End) -> str:
        if end.coords is not None:
            return end.body.name
        p = points.get(end.body.name)
        return p.end.body.name if p is not None and p.end.coords is not None else end.body.name

    for st in program.statements:
        if isinstance(st, S.ConstDef):
            c = constants.get(st.name.name)
            doc = f"value: `{_num(c.value)}`" if c is not None else ""
            add(Symbol(st.name.name, "constant", st.name.span, st.span,
                       f"const {st.name.name} = {src(st.expr.span)}", doc))
        elif isinstance(st, S.AngleDecl):
            an = angles.get(st.name.name)
            cos, sin = (an.cos, an.sin) if an else (
                st.cos.name if st.cos else f"c_{st.name.name}",
                st.sin.name if st.sin else f"s_{st.name.name}")
            add(Symbol(st.name.name, "angle", st.name.span, st.span,
                       f"angle {st.name.name} as ({cos}, {sin})",
                       f"present through its cosine `{cos}` and sine `{sin}` "
                       f"(`{cos}^2 + {sin}^2 = 1`)"))
            for ident, what in ((st.cos, "cosine"), (st.sin, "sine")):
                if ident is not None:
                    add(Symbol(ident.name, "generated", ident.span, st.span,
                               f"{ident.name}: the {what} of angle {st.name.name}",
                               var_doc(ident.name), outline=False))
        elif isinstance(st, S.VarDecl):
            v = variables.get(st.name.name)
            rng = _range_text((v.lo, v.hi), None) if v is not None else src(st.range.span)
            add(Symbol(st.name.name, "variable", st.name.span, st.span,
                       f"var {st.name.name} in {src(st.range.span)}",
                       f"range {rng}" if v is not None else ""))
        elif isinstance(st, S.BodyDecl):
            name = st.name.name
            joints = [j for j in program.statements if isinstance(j, S.JointStmt)
                      and name in (body_of(j.first), body_of(j.second))]
            doc = []
            if joints:
                doc.append("joints: " + ", ".join(f"{j.kind} `{j.name.name}`" for j in joints))
            if mech is not None and name in mech.class_angles:
                ca = mech.class_angles[name]
                rotation = mech.quantities.get(f"{name}.orientation")
                if ca:
                    doc.append("orientation: " + ", ".join(f"`{n}`" for n in ca[:3])
                               + (", ..." if len(ca) > 3 else ""))
                elif rotation is not None and rotation.expr.free_symbols:
                    doc.append("orientation: its parent's turned by its joint (expressions in "
                               "the joint angles, no variables of its own)")
                else:
                    doc.append("orientation: fixed (translates only, or moves with the "
                               "ground's)")
            add(Symbol(name, "body", st.name.span, st.span,
                       f"body {name}" + (" translating" if st.translating else ""),
                       "; ".join(doc)))
        elif isinstance(st, S.PointDef):
            name = st.name.name
            body = body_of(st.end)
            coords = src(st.end.coords.span) if st.end.coords is not None else st.end.body.name
            where = f"on body `{body}` at ({coords}) in its frame" if st.end.coords else (
                f"the point `{coords}`")

            def point_doc(name=name, where=where):
                world = [mech.quantities.get(f"{name}.{c}") for c in "xyz"] if mech else []
                world = [_expr(q.expr) for q in world if q is not None]
                return where + ("; world position (" + ", ".join(world) + ")" if world else "")
            add(Symbol(name, "point", st.name.span, st.span, f"point {name} = {src(st.end.span)}",
                       point_doc))
        elif isinstance(st, S.JointStmt):
            name = st.name.name
            b1, b2 = body_of(st.first), body_of(st.second)

            def joint_doc(name=name, kind=st.kind, b1=b1, b2=b2):
                doc = [f"{kind} joint between `{b1}` and `{b2}`"]
                q = mech.quantities.get(name) if mech is not None else None
                if q is not None:
                    what = "angle" if q.kind == "angle" else "distance"
                    doc.append(f"joint {what}: `{_expr(q.expr)}`"
                               + (" (variables " + ", ".join(f"`{v}`" for v in q.variables)
                                  + ")" if q.variables else ""))
                return "; ".join(doc)
            add(Symbol(name, "joint", st.name.span, st.span, src(st.span), joint_doc))
            as_opt = st.option("as")
            if as_opt is not None:
                for ident, what in zip(as_opt.values, ("cosine", "sine")):
                    add(Symbol(ident.name, "generated", ident.span, st.span,
                               f"{ident.name}: the {what} of joint {name}",
                               var_doc(ident.name), outline=False))
        elif isinstance(st, S.LimitStmt):
            lim = None
            if system is not None:
                lim = next((l for l in system.limits if l.origin.span == st.span), None)
            label = st.label.name if st.label else src(st.target.span)
            doc = ""
            if lim is not None:
                doc = (f"{lim.kind} limit in {_range_text((lim.lo, lim.hi), None)}; "
                       f"generated variables `{lim.cos_name}`, `{lim.sin_name}`")
            sym = Symbol(label, "limit", (st.label or st.target).span, st.span, src(st.span), doc)
            if st.label:
                add(sym)
            else:
                a.outline.append(sym)
            if st.names:
                for ident in st.names:
                    add(Symbol(ident.name, "generated", ident.span, st.span,
                               f"{ident.name}: generated by {src(st.span)}",
                               var_doc(ident.name), outline=False))
    # the variables the passes made (joint angles, quantities, slacks, limits by default
    # names): each with the statement it comes from
    for v in (system.variables if system is not None else ()):
        if v.name not in a.symbols:
            origin = v.origin
            where = f" (line {origin.span.line})" if origin.span else ""
            a.symbols[v.name] = Symbol(
                v.name, "generated", origin.span, origin.span,
                f"{v.name}: generated variable, {v.kind}",
                f"from {origin.description}{where}; range "
                f"{_range_text((v.lo, v.hi), None)}", outline=False)
    # every name in the source, for hover and go to definition
    refs = []
    for node in _walk(program.statements):
        if isinstance(node, (S.Ident, S.Name)):
            refs.append((node.span, node.name))
    a.refs = sorted(refs, key=lambda r: (r[0].line, r[0].column))


def completions(a: Optional[Analysis]) -> list[tuple[str, str, str]]:
    """(label, kind, detail): the keywords, the built-ins and the names declared."""
    out = [(k, "keyword", "statement") for k in V.STATEMENT_KEYWORDS]
    out += [(k, "keyword", "keyword") for k in V.OTHER_KEYWORDS]
    out += [(f, "function", "built-in function") for f in V.FUNCTIONS]
    out += [(c, "constant", "built-in constant") for c in V.CONSTANTS]
    out.append((V.GROUND, "body", "the fixed body"))
    if a is not None:
        for sym in a.symbols.values():
            out.append((sym.name, sym.kind, sym.detail))
    seen, unique = set(), []
    for item in out:
        if item[0] not in seen:
            seen.add(item[0])
            unique.append(item)
    return unique
