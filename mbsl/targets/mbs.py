"""The mbs target: the system as an MBSL source file, for a person to read and edit.

Meant for migrating a CUIK system (``mbslc robot.cuik --target mbs``):
constants become ``const`` (with their definition as written when MBSL can
say it, else their exact value), variables ``var NAME in [LO, HI]``,
equations ``eq ... = 0`` with exact coefficients. Compiling the result with
``mbslc`` gives back the same system. What MBSL has no words for:

- variable and equation blocks (SECONDARY, DUMMY, CARTESIAN VARS; COORD,
  DUMMY EQS): said in comments; the compiled system has them all in SYSTEM;
- inequalities: an error (dropping one would change the solution set);
- sin/cos/tan/exp of a variable: printed as written, but MBSL accepts
  sin/cos of angles only, so the header says the file needs editing;
- a variable with a point range [a, a] (CUIK accepts it, MBSL asks lo < hi):
  printed as is, with a comment.

Any compiled system can be printed (an .mbs file too): angles, limits and
rank conditions then appear as the plain variables and equations they
became.

A mechanism file (bodies, points, joints) prints as its equation-level
equivalent instead (``render_mechanism``): the Φ the compiler derived as
``eq`` statements, so a user can read and trust the derivation, with the
angles, limits, roles and sections as statements again; compiling it runs the
whole pipeline and gives the same system. (With ``--simplify`` the derived
equations are no longer at hand, and the system prints flat as above.)
"""

from __future__ import annotations

import re

import sympy
from sympy.printing.str import StrPrinter

from .. import __version__
from ..algebra import split_term
from ..errors import MbslError
from ..ir import System
from .base import Target, TargetOptions, render_template, suffixed_names

#: MBSL keywords and built-ins (spec mbsl-language sections 2, 3): not usable as names.
MBSL_RESERVED = frozenset(
    "mechanism const angle var eq limit output input singular wrt in as outputs inputs none "
    "pi deg sqrt sin cos tan asin acos atan atan2 exp log abs".split())

_FUNCTIONS = (sympy.sin, sympy.cos, sympy.tan, sympy.exp)


def safe_names(system: System) -> dict[str, str]:
    """name -> the name written in MBSL: a reserved word gets a '_' suffix."""
    return suffixed_names(system, lambda n: n in MBSL_RESERVED)


class MbsPrinter(StrPrinter):
    """SymPy printer for MBSL expressions: exact numbers, ``^`` for powers."""

    printmethod = "_mbs"

    def __init__(self, names: dict[str, str], variable_order=(), settings=None):
        super().__init__(settings)
        self.names = names
        self.var_order = {n: i for i, n in enumerate(variable_order)}
        self.var_syms = frozenset(sympy.Symbol(n) for n in self.var_order)

    def doprint(self, expr) -> str:
        # MBSL reads both '**' and '^'; '^' is the spelling of the language
        return super().doprint(expr).replace("**", "^")

    def _print_Symbol(self, expr):
        return self.names.get(expr.name, expr.name)

    def _print_Exp1(self, expr):
        return "exp(1)"

    def _print_Abs(self, expr):
        return f"abs({self._print(expr.args[0])})"

    def _print_cot(self, expr):
        return f"1/tan({self._print(expr.args[0])})"

    def _print_Rational(self, expr):
        text = exact_decimal(expr)
        return text if text is not None else super()._print_Rational(expr)

    def _print_Float(self, expr):
        return repr(float(expr))

    # ------------------------------------------------------------- equations
    def _item_key(self, item):
        if item.is_Symbol:
            return (self.var_order.get(item.name, len(self.var_order)), 0)
        return (self.var_order.get(item.args[0].name, len(self.var_order)),
                1 + _FUNCTIONS.index(type(item)))

    def polynomial(self, expr: sympy.Expr) -> str:
        """expr, expanded, as signed terms: by degree, then in variable order."""
        expr = sympy.expand(expr)
        items = set(self.var_syms)
        items |= {f for f in expr.atoms(*_FUNCTIONS)
                  if len(f.args) == 1 and f.args[0] in self.var_syms}
        terms = []
        for t in sympy.Add.make_args(expr):
            if t == 0:
                continue
            coeff, monomial = split_term(t, frozenset(items))
            ordered = sorted(monomial, key=self._item_key)
            key = (-sum(monomial.values()), [(self._item_key(s), -monomial[s]) for s in ordered],
                   sympy.default_sort_key(coeff))
            terms.append((key, coeff, [(s, monomial[s]) for s in ordered]))
        terms.sort(key=lambda t: t[0])
        out = []
        for _, coeff, monomial in terms:
            negative = coeff.could_extract_minus_sign()
            if negative:
                coeff = -coeff
            factors = [self.doprint(s) + (f"^{p}" if p > 1 else "") for s, p in monomial]
            if coeff != 1 or not factors:
                text = self.doprint(coeff)
                if coeff.is_Add:
                    text = f"({text})"
                factors.insert(0, text)
            body = "*".join(factors)
            out.append(("- " if negative else "+ ") + body)
        if not out:
            return "0"
        first = out[0]
        out[0] = first[2:] if first.startswith("+ ") else "-" + first[2:]
        return " ".join(out)


def exact_decimal(value: sympy.Rational, max_digits: int = 24):
    """A rational as an exact decimal literal (0.5, -0.05), or None if it does not terminate."""
    p, q = int(value.p), int(value.q)
    twos = fives = 0
    while q % 2 == 0:
        q //= 2
        twos += 1
    while q % 5 == 0:
        q //= 5
        fives += 1
    if q != 1:
        return None
    k = max(twos, fives)
    digits = str(abs(p) * 10**k // int(value.q))
    if len(digits) > max_digits:
        return None
    if k:
        digits = digits.rjust(k + 1, "0")
        digits = digits[:-k] + "." + digits[-k:]
    return ("-" if p < 0 else "") + digits


def _mechanism_name(name: str) -> str:
    n = re.sub(r"[^A-Za-z0-9_]", "_", name)
    if not n or not n[0].isalpha():
        n = "m_" + n
    while n in MBSL_RESERVED:
        n += "_"
    return n


def _comment(text: str) -> str:
    return " ".join(text.split())


def _imported_comment(origin) -> str:
    """': COMMENT' for an entry the .cuik file had under a comment, else ''."""
    if origin.kind != "import":
        return ""
    _, _, comment = origin.description.partition(",")[2].partition(": ")
    return f": {_comment(comment)}" if comment else ""


def _constant_text(c, names: dict, printer: MbsPrinter) -> tuple[str, str]:
    """(definition, comment) of a constant in MBSL."""
    if c.origin.kind == "import" and c.source:
        from ..frontend.cuik import constant_source_to_mbs
        text = constant_source_to_mbs(c.source, names)
        if text is not None:
            return text, ""
        return printer.doprint(c.value), f"in the .cuik file: {_comment(c.source)}"
    if c.origin.kind == "const" and c.source:
        return _comment(c.source), ""
    return printer.doprint(c.value), ""


def _limit_label(lim) -> str:
    """'LABEL: ' when the source gave the limit a label of its own, else ''."""
    m = re.match(r"limit\s+([A-Za-z][A-Za-z0-9_]*)\s*:", lim.origin.description)
    return f"{m.group(1)}: " if m else ""


def _angle_combination(terms, shift, names: dict, printer: MbsPrinter) -> str:
    """An integer combination of angles plus a constant, as written in a limit: b - a + pi/6."""
    out = []
    for a, n in sorted(terms, key=lambda t: int(t[1]) < 0):
        n = int(n)
        body = ("" if abs(n) == 1 else f"{abs(n)}*") + names.get(a, a)
        out.append((("- " if n < 0 else "+ ") if out else ("-" if n < 0 else "")) + body)
    if shift != 0:
        negative = shift.could_extract_minus_sign()
        text = printer.doprint(-shift if negative else shift)
        out.append(("- " if negative else "+ ") + (f"({text})" if " " in text else text))
    return " ".join(out)


def render_mechanism(system: System, options: TargetOptions) -> str:
    """The equation-level equivalent of a mechanism file: the derived Φ as ``eq``
    statements, the angles with a circle as ``angle``, every other variable (a defined
    angle's cosine and sine included: they must get no circle) as ``var``, the limits as
    ``limit`` on the angles and variables, the sections as ``section``, the roles and
    ``singular wrt`` with the emitted names. Compiling it gives the same system."""
    names = safe_names(system)
    printer = MbsPrinter(names, system.variable_names())

    def n(name: str) -> str:
        return names.get(name, name)

    circled = {a.cos: a for a in system.angles if not a.defined}
    circled_sin = {a.sin for a in system.angles if not a.defined}
    defined = {a.name for a in system.angles if a.defined}
    # a limit over an angle without a circle cannot be a 'limit' statement (that angle
    # cannot be declared): it is printed as the equations and variables it became
    literal = [lim for lim in system.limits if lim.kind == "angle"
               and any(a in defined for a, _ in lim.angle_terms)]
    literal_origins = {lim.origin for lim in literal}
    limit_origins = {lim.origin for lim in system.limits}
    # angle sections: 'section A = v' halves the range of A's cosine or sine again
    angle_sections = {}
    for e in system.equations:
        if e.kind != "section" or " = " not in e.note:
            continue
        syms = {s.name for s in e.expr.free_symbols} - {c.name for c in system.constants}
        a = next((a for a in system.angles if not a.defined and syms <= {a.cos, a.sin}), None)
        if a is not None:
            angle_sections[id(e)] = (a, e.note.partition(" = ")[2])
    constants = []
    for c in system.constants:
        text, comment = _constant_text(c, names, printer)
        constants.append((n(c.name), text, comment))
    groups: list[tuple[str, list[str]]] = []
    keys: list[tuple[str, str]] = []

    def add(comment: str, line: str):
        # a new group for a new comment or a new kind of statement (declarations apart
        # from the equations they come with)
        word = line.split()[0]
        key = (comment, word if word in ("var", "angle", "eq") else "")
        if not keys or keys[-1] != key:
            keys.append(key)
            groups.append((comment, []))
        groups[-1][1].append(line)

    for v in system.variables:
        if v.kind == "multiplier" or (v.origin in limit_origins
                                      and v.origin not in literal_origins):
            continue
        if v.name in circled:
            a = circled[v.name]
            default = (a.cos, a.sin) == (f"c_{a.name}", f"s_{a.name}")
            add(_comment(a.origin.where()),
                f"angle {n(a.name)}" + ("" if default else f" as ({n(a.cos)}, {n(a.sin)})"))
        elif v.name in circled_sin:
            continue
        else:
            what = v.origin.where()
            if v.kind in ("cos", "sin") and any(v.name in (a.cos, a.sin) and a.defined
                                                for a in system.angles):
                what += "; no circle: defined by equations below"
            add(_comment(what), f"var {n(v.name)} in [{printer.doprint(v.lo)}, "
                                f"{printer.doprint(v.hi)}]")
    for e in system.equations:
        if e.kind == "kinematic" or (e.origin in literal_origins
                                     and e.kind in ("limit_def", "limit_slack")):
            if e.relation != "=":
                raise MbslError(f"MBSL has no inequalities: this '{e.relation}' constraint "
                                "cannot be translated", e.origin.span, file=system.file)
            comment = e.origin.where()
            if e.origin in literal_origins:
                comment += ", written out: it limits an angle that has no circle"
            add(_comment(comment), f"eq {printer.polynomial(e.expr)} = 0")
    for lim in system.limits:
        if lim.origin in literal_origins:
            continue
        lo, hi = printer.doprint(lim.lo), printer.doprint(lim.hi)
        if lim.kind == "distance":
            what = n(lim.variable)
        else:
            what = _angle_combination(lim.angle_terms, lim.shift, names, printer)
        add(_comment(lim.origin.where()),
            f"limit {_limit_label(lim)}{what} in [{lo}, {hi}] as ({n(lim.cos_name)}, "
            f"{n(lim.sin_name)})")
    roles = []
    if system.outputs:
        roles.append("output " + ", ".join(n(v) for v in system.outputs))
    if system.inputs:
        roles.append("input " + ", ".join(n(v) for v in system.inputs))
    if system.wrt is None:
        roles.append("singular wrt none")
    elif system.wrt:
        roles.append("singular wrt " + ", ".join(n(v) for v in system.wrt))
    for comment_line in roles:
        add("roles and the variables of interest", comment_line)
    for e in system.equations:
        if e.kind != "section":
            continue
        if id(e) in angle_sections:
            a, value = angle_sections[id(e)]
            line = f"section {n(a.name)} = {value}"
        else:
            line = f"section {printer.polynomial(e.expr)} = 0"
        add(_comment(e.origin.where()), line)
    n_phi = system.rank.n_phi if system.rank is not None else sum(
        1 for e in system.equations if e.kind != "section")
    return render_template(
        "mbs_mechanism.mbs.j2",
        version=__version__,
        source=options.source_name or system.file,
        title=_comment(system.name),
        mechanism=_mechanism_name(system.name),
        n_equations=system.n_equations,
        n_variables=system.n_variables,
        n_phi=n_phi,
        n_kinematic=sum(1 for e in system.equations if e.kind == "kinematic"),
        literal=[_comment(lim.origin.description) for lim in literal],
        constants=constants,
        groups=groups,
    )


def render(system: System, options: TargetOptions) -> str:
    if system.mechanism is not None and not system.eliminated:
        return render_mechanism(system, options)
    names = safe_names(system)
    printer = MbsPrinter(names, system.variable_names())
    for e in system.equations:
        if e.relation != "=":
            raise MbslError(f"MBSL has no inequalities: this '{e.relation}' constraint cannot be "
                            "translated (drop it by hand, or keep the system in CUIK form)",
                            e.origin.span, file=system.file)
    constants = []
    for c in system.constants:
        text, comment = _constant_text(c, names, printer)
        constants.append((names[c.name], text, comment))
    variable_groups = []  # [(comment, [(name, lo, hi, comment)])]
    point_ranges = []
    for v in system.variables:
        comment = ""
        if v.lo == v.hi:
            comment = "a point range: CUIK accepts it, MBSL asks lo < hi"
            point_ranges.append(names[v.name])
        if v.kind == "multiplier":
            group = "multipliers xi of the rank conditions"
        elif v.block != "SYSTEM":
            group = (f"[{v.block} VARS] in the CUIK file (MBSL has no variable blocks: these "
                     "compile into [SYSTEM VARS])" + _imported_comment(v.origin))
        elif v.origin.kind == "import":
            group = "[SYSTEM VARS]" + _imported_comment(v.origin)
        else:
            group = _comment(v.origin.description)
        if not variable_groups or variable_groups[-1][0] != group:
            variable_groups.append((group, []))
        variable_groups[-1][1].append((names[v.name], printer.doprint(v.lo),
                                       printer.doprint(v.hi), comment))
    equation_groups = []  # [(comment, [(keyword, text)])]
    functions = []
    for e in system.equations:
        for f in sorted(e.expr.atoms(*_FUNCTIONS), key=sympy.default_sort_key):
            if f.free_symbols & printer.var_syms and printer.doprint(f) not in functions:
                functions.append(printer.doprint(f))
        if e.kind in ("rank", "norm"):
            group = "rank conditions dPhi_z^T xi = 0 and xi^T xi = 1 (from --wrt)"
        elif e.origin.kind == "import":
            group = f"[{e.block} EQS]" + (" in the CUIK file (MBSL has no equation blocks)"
                                          if e.block != "SYSTEM" else "") \
                + _imported_comment(e.origin)
        else:
            group = _comment(e.origin.description)
        if not equation_groups or equation_groups[-1][0] != group:
            equation_groups.append((group, []))
        # a section (--section on a .cuik file) stays one: never differentiated
        keyword = "section" if e.kind == "section" else "eq"
        equation_groups[-1][1].append((keyword, printer.polynomial(e.expr)))
    blocks = sorted({v.block for v in system.variables if v.block != "SYSTEM"}
                    | {e.block for e in system.equations if e.block != "SYSTEM"})
    renamed = [(old, new) for old, new in names.items() if old != new]
    return render_template(
        "mbs.mbs.j2",
        version=__version__,
        source=options.source_name or system.file,
        title=_comment(system.name),
        mechanism=_mechanism_name(system.name),
        n_equations=system.n_equations,
        n_variables=system.n_variables,
        wrt=", ".join(system.wrt) if system.rank is not None else None,
        blocks=blocks,
        renamed=renamed,
        functions=functions,
        point_ranges=point_ranges,
        constants=constants,
        variable_groups=variable_groups,
        equation_groups=equation_groups,
    )


TARGET = Target("mbs", "MBSL source: a .cuik system translated, or a mechanism's derived "
                       "equations", ".mbs", render)
