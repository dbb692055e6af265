"""The cuik target: a file the CUIK solver reads (spec/cuik-format.md).

The printer writes each equation fully expanded: signed monomials, a
coefficient that is a decimal and/or constant names, variables with integer
powers, no parentheses, no division. A coefficient CUIK cannot carry as
written (``sqrt(2)``, ``1/l1``, ``cos(mu)``) is printed as its value with 17
significant digits. Terms are ordered by degree, then by the order the
variables are declared in, so the output is stable and diffable.

The variables of interest (the ``singular wrt`` set) are declared first, at
the head of the first ``[SYSTEM VARS]`` block, as the report's listings have
them; the others keep the system's order (declared_order). The order changes
what CUIK finds, not the system: on ``three_r_joints`` with the angles first
CUIK's boxes held 95.0 % of the traced singular set (median of 3 runs, SIGMA
0.05), with P first 98.2 % in 26 % less CPU time, as ``three_r`` with x, y
first; where the wrt set is the inputs (the Gough-Stewart section) both orders
hold all of it (benchmarks/README.md).
"""

from __future__ import annotations

import re

from typing import Iterable

import sympy
from sympy.printing.str import StrPrinter

from .. import __version__
from ..algebra import expand, split_term
from ..errors import MbslError
from ..ir import PHI_KINDS, System
from ..passes import monomials
from .base import (Target, TargetOptions, bound_text, decimal, outward, render_template,
                   suffixed_names)

CUIK_KEYWORDS = frozenset(
    "PI INF MIN DEPTH FIRST BREADTH SIN COS TAN COT ASIN ACOS ATAN ATAN2 EXP PWP SQRT ABS DIFF "
    "PARAMETER PRINT TR TX TY TZ TV PA RX RY RZ DRX DRY DRZ DPA_U DPA_V DDRX DDRY DDRZ DDPA_UU "
    "DDPA_UV DDPA_VV ID ZE".split())
MAX_NAME = 100


def safe_names(system: System) -> dict[str, str]:
    """name -> the name written in the file: CUIK keywords (any case) get a '_' suffix."""
    out = suffixed_names(system, lambda n: n.upper() in CUIK_KEYWORDS)
    for n, new in out.items():
        if len(new) > MAX_NAME:
            raise MbslError(f"the name '{n[:20]}...' is longer than the {MAX_NAME} characters "
                            "CUIK accepts", file=system.file)
    return out


class CuikPrinter(StrPrinter):
    """SymPy printer for CUIK equations (monomial form) and constant values."""

    printmethod = "_cuik"

    def __init__(self, variable_order: Iterable[str], names: dict[str, str], constants: dict,
                 settings=None):
        super().__init__(settings)
        self.values = {sympy.Symbol(n): v for n, v in constants.items()}
        self.var_order = {n: i for i, n in enumerate(variable_order)}
        self.names = names
        self.constants = set(constants)
        self.var_syms = frozenset(sympy.Symbol(n) for n in self.var_order)

    def _print_Symbol(self, expr):
        return self.names.get(expr.name, expr.name)

    def _print_Rational(self, expr):
        return decimal(expr)

    _print_Integer = _print_Rational

    def _print_Float(self, expr):
        return "%.17g" % float(expr)

    # --------------------------------------------------------------- terms
    def _coefficient(self, coeff: sympy.Expr) -> tuple[int, list[str]]:
        """(sign, factors) for a coefficient: a number and constant names, or its value."""
        number, factors = sympy.Integer(1), []
        if self._named(coeff):
            for f in sympy.Mul.make_args(coeff):
                base, exp = f.as_base_exp()
                if f.is_number:
                    number *= f
                else:
                    factors.append((base.name, int(exp)))
        else:
            number = coeff.xreplace(self.values)
        if not number.is_Rational:
            value = float(sympy.N(number, 30))
            sign = -1 if value < 0 else 1
            text = ["%.17g" % abs(value)]
        else:
            sign = -1 if number < 0 else 1
            text = [] if abs(number) == 1 else [decimal(abs(number))]
        for name, p in sorted(factors):
            text.append(self.names.get(name, name) + (f"^{p}" if p > 1 else ""))
        return sign, text

    def _named(self, coeff: sympy.Expr) -> bool:
        """Whether a coefficient prints by name: a number times positive integer powers
        of constants (else _coefficient prints its value)."""
        for f in sympy.Mul.make_args(coeff):
            base, exp = f.as_base_exp()
            if f.is_number:
                continue
            if not (base.is_Symbol and base.name in self.constants and exp.is_Integer
                    and exp > 0):
                return False
        return True

    def _item_index(self, item) -> int:
        """Position of a monomial item: a variable, or sin/cos/tan/exp of one just after it."""
        if item.is_Symbol:
            return self.var_order[item.name] * _SLOTS
        return self.var_order[item.args[0].name] * _SLOTS + 1 + _FUNCTIONS.index(type(item))

    def _term_key(self, monomial: dict):
        """Degree first (highest first), then the powers in declaration order, highest first.

        The same order as comparing -degree and then the dense vectors of
        negated powers (one entry per declared variable), written sparsely:
        (index, -power) pairs by index, closed by a sentinel past the last index.
        """
        degree = sum(monomial.values())
        pairs = sorted((self._item_index(s), -p) for s, p in monomial.items())
        pairs.append((len(self.var_order) * _SLOTS, 0))
        return (-degree, tuple(pairs))

    @staticmethod
    def _is_nonzero(number: sympy.Expr) -> bool:
        """Whether a number prints as non-zero (its 30-digit value is not 0.0)."""
        if number.is_Rational:
            if number.p == 0:
                return False
            if number.p.bit_length() - number.q.bit_length() > -1000:
                return True  # far from the float underflow
        return abs(float(sympy.N(number, 30))) > 0

    def _items(self, expr: sympy.Expr) -> frozenset:
        """The variables, and the sin/cos/tan/exp of a variable in expr (CUIK items)."""
        functions = set()
        for f in expr.atoms(*_FUNCTIONS):
            if not f.free_symbols & self.var_syms:
                continue  # a function of constants: part of the coefficient
            if not (len(f.args) == 1 and f.args[0] in self.var_syms):
                raise MbslError(f"cannot write {sympy.sstr(f)} in a CUIK equation: a function "
                                "there takes a single variable or a constant")
            functions.add(f)
        return self.var_syms | functions if functions else self.var_syms

    def monomials(self, expr: sympy.Expr) -> list[str]:
        """The signed monomials of expr, in stable order: ['x', '- l1*c1', '- 0.5'].

        Terms with the same monomial and the same constant names are merged,
        so (3/2 - sqrt(2))*s1^2 prints as one term with one decimal.
        """
        merged: dict = {}
        items = self._items(expr)
        for t in sympy.Add.make_args(expand(expr)):
            if t == 0:
                continue
            coeff, monomial = split_term(t, items)
            coeff_factors = sympy.Mul.make_args(coeff)
            number = sympy.Mul(*[f for f in coeff_factors if f.is_number])
            symbolic = sympy.Mul(*[f for f in coeff_factors if not f.is_number])
            key = (tuple(sorted((sympy.sstr(s), p) for s, p in monomial.items())), symbolic)
            if key in merged:
                merged[key] = (merged[key][0] + number, monomial)
            else:
                merged[key] = (number, monomial)
        # a coefficient that is not a number times constants' names (cos(tb), sqrt(3)*r
        # where r is written as a value, ...) is printed as its value: such terms of one
        # monomial are one term, their values summed exactly, and a sum that is zero
        # (0.25*c^2 + 0.75*c^2 - c^2, a cos(pi/2)) is no term at all
        valued: dict = {}
        for key, (number, monomial) in list(merged.items()):
            coeff = number * key[1]
            if self._named(coeff):
                continue
            del merged[key]
            mkey = key[0]
            total, parts, _ = valued.get(mkey, (sympy.Integer(0), sympy.Integer(0), monomial))
            value = coeff.xreplace(self.values)
            valued[mkey] = (total + value, parts + abs(value), monomial)
        split = [(self._term_key(monomial), number * key[1], monomial)
                 for key, (number, monomial) in merged.items() if self._is_nonzero(number)]
        for total, parts, monomial in valued.values():
            if self._is_nonzero(total) and not _cancels(total, parts):
                split.append((self._term_key(monomial), total, monomial))
        # by monomial; SymPy's sort key of the coefficient breaks ties (computed for those only)
        ties: dict = {}
        for term_key, _, _ in split:
            ties[term_key] = term_key in ties
        split.sort(key=lambda kcm: (kcm[0], sympy.default_sort_key(kcm[1])) if ties[kcm[0]]
                   else (kcm[0],))
        split = [(c, m) for _, c, m in split]
        out = []
        for coeff, monomial in split:
            sign, factors = self._coefficient(coeff)
            for s in sorted(monomial, key=self._item_index):
                p = monomial[s]
                factors.append(self._print(s) + (f"^{p}" if p > 1 else ""))
            body = "*".join(factors) or "1"
            out.append(("- " if sign < 0 else "+ ") + body)
        if not out:
            return ["0"]
        first = out[0]
        out[0] = first[2:] if first.startswith("+ ") else "-" + first[2:]
        return out

    def equation(self, expr: sympy.Expr, relation: str = "=") -> str:
        return " ".join(self.monomials(expr)) + f" {relation} 0;"


def _cancels(total: sympy.Expr, parts: sympy.Expr) -> bool:
    """A sum of values that is zero up to the 30-digit evaluation of its parts (terms that
    cancel exactly, as sin(pi/3)^2 + cos(pi/3)^2 - 1)."""
    if total.is_Rational:
        return total == 0
    t = abs(float(sympy.N(total, 30)))
    p = float(sympy.N(parts, 30))
    return t <= 1e-25 * max(p, 1e-300)


#: Functions of a variable a CUIK equation may hold as items (spec cuik-format, Equations).
_FUNCTIONS = (sympy.sin, sympy.cos, sympy.tan, sympy.exp)
_SLOTS = 1 + len(_FUNCTIONS)

#: The order CUIK reads the equation blocks in (spec cuik-format, Layout).
EQUATION_BLOCKS = ("SYSTEM", "COORD", "DUMMY")


def _comment(text: str) -> str:
    """Text safe inside a CUIK comment: one line, no '{', '}' or '|' (the real CUIK 3
    binary refuses them anywhere, comments included: a leg's '|A1 - B1| = l1' was a
    syntax error). A distance |P - Q| is written norm(P - Q)."""
    text = re.sub(r"\|([^|]*)\|", r"norm(\1)", text).replace("|", "/")
    return " ".join(text.replace("{", "(").replace("}", ")").split())


_BLOCK_TITLES = {
    "kinematic": "kinematic equations Phi(q) = 0",
    "circle": "angle circles c^2 + s^2 = 1",
    "limit_def": "joint limits as equations",
    "limit_slack": "joint limits as equations",
    "limit_face": "joint limits at a bound (this face of the limits)",
    "rank": "rank conditions dPhi_z^T xi = 0, one per z variable",
    "norm": "normalization xi^T xi = 1",
    "aux": "auxiliary products (CUIK refuses one monomial of degree >= 3 in 2+ variables)",
    "section": "sections: cut the singularity set (not part of Phi, no multiplier)",
    "limit_range": "ranges of the limits not at a bound (not part of Phi, no multiplier)",
}


def _block_rank(block: str) -> int:
    return EQUATION_BLOCKS.index(block) if block in EQUATION_BLOCKS else len(EQUATION_BLOCKS)


def _imported(origin) -> str:
    """The group comment of an imported entry: its section and the file's comment over it."""
    section, _, rest = origin.description.partition(",")
    _, _, comment = rest.partition(": ")
    return _comment(f"from {section}" + (f": {comment}" if comment else ""))


def declared_order(system: System) -> tuple:
    """The variables in the order the file declares them: the variables of interest
    (system.wrt, in its order) that are in the SYSTEM block first, at the head of the
    first SYSTEM block; every other variable where the system has it. The blocks, and
    the order within each, stay as they are, so an imported file keeps its layout."""
    if not system.wrt:
        return system.variables
    interest = [v for n in system.wrt for v in system.variables
                if v.name == n and v.block == "SYSTEM"]
    if not interest:
        return system.variables
    moved = {v.name for v in interest}
    # the variables before the first SYSTEM one are in other blocks: none of them moves
    first = next(i for i, v in enumerate(system.variables) if v.block == "SYSTEM")
    rest = [v for v in system.variables if v.name not in moved]
    return tuple(rest[:first] + interest + rest[first:])


def _variable_groups(system: System, printer: CuikPrinter, variables):
    blocks = []  # [(block, [(comment, [lines])])]
    for v in variables:
        lo, hi = outward(v.lo, v.hi)
        line = f"{printer.names[v.name]} : [{bound_text(v.lo, lo)}, {bound_text(v.hi, hi)}]"
        comment = _comment(v.origin.where())
        if v.origin.kind == "import":
            comment = _imported(v.origin)
        if v.kind == "multiplier":
            comment = "multipliers xi, one per row of Phi with a z entry (xi1 >= 0)"
            line += "  % " + _comment(v.origin.description)
        if not blocks or blocks[-1][0] != v.block:
            blocks.append((v.block, []))
        groups = blocks[-1][1]
        if not groups or groups[-1][0] != comment:
            groups.append((comment, []))
        groups[-1][1].append(line)
    return blocks


def _equation_groups(system: System, printer: CuikPrinter):
    blocks = []  # [(block, [(title, [(comment, [lines])])])]
    phi_index = {}
    k = 0
    for i, e in enumerate(system.equations):
        if e.kind in PHI_KINDS:
            k += 1
            phi_index[i] = k
    # CUIK reads [SYSTEM EQS], [COORD EQS], [DUMMY EQS] in this order, each once:
    # equations are grouped by block (stably), keeping their numbers
    order = sorted(range(len(system.equations)),
                   key=lambda i: _block_rank(system.equations[i].block))
    for i in order:
        e = system.equations[i]
        line = printer.equation(e.expr, e.relation)
        if e.kind == "rank":
            line += f"  % {_comment(e.note)}"
        elif e.relation != "=":
            line += "  % inequality: a constraint, not part of Phi" if system.rank is not None \
                else ""
        elif i in phi_index and system.rank is not None:
            line += f"  % ({phi_index[i]})"
        title = _BLOCK_TITLES[e.kind]
        comment = _comment(e.origin.where())
        if e.origin.kind == "import":
            comment = _imported(e.origin)
        if e.kind in ("rank", "norm", "aux"):
            comment = ""
        if not blocks or blocks[-1][0] != e.block:
            blocks.append((e.block, []))
        sections = blocks[-1][1]
        if not sections or sections[-1][0] != title:
            sections.append((title, []))
        groups = sections[-1][1]
        if not groups or groups[-1][0] != comment:
            groups.append((comment, []))
        groups[-1][1].append(line)
    return blocks


def render(system: System, options: TargetOptions) -> str:
    names = safe_names(system)
    variables = declared_order(system)
    printer = CuikPrinter([v.name for v in variables], names,
                          {c.name: c.value for c in system.constants})
    constants = [(names[c.name], decimal(c.value) if c.value.is_Rational else
                  "%.17g" % float(sympy.N(c.value, 30)),
                  _comment(f"{c.source} (line {c.origin.span.line})" if c.origin.span
                           and c.source and c.source != decimal(c.value) else ""))
                 for c in system.constants]
    renamed = [(old, new) for old, new in names.items() if old != new]
    n_eq = system.n_equations
    inequalities = sum(1 for e in system.equations if e.relation != "=")
    return render_template(
        "cuik.cuik.j2",
        version=__version__,
        source=_comment(options.source_name or system.file),
        system=system,
        title=_comment(system.name),
        n_equations=n_eq,
        n_variables=system.n_variables,
        dimension=system.expected_dimension,
        wrt=", ".join(system.wrt) if system.wrt is not None else None,
        face=None if system.face is None else (
            "limits at a bound: " + system.face_text if system.face
            else "no limit at a bound (the interior)"),
        inequalities=inequalities,
        renamed=renamed,
        eliminated=[(v, sympy.sstr(e)) for v, e in system.eliminated],
        constants=constants,
        variable_blocks=_variable_groups(system, printer, variables),
        equation_blocks=_equation_groups(system, printer),
    )


def render_param(system: System, options: TargetOptions) -> str:
    return render_template("cuik.param.j2", version=__version__,
                           source=_comment(options.source_name or system.file),
                           sigma=options.sigma)


def solver_inputs(system: System, name: str, sigma: float, source_name: str) -> dict:
    """The two files the cuik binary reads for ``cuik NAME``: {NAME.cuik: the system,
    NAME.param: SIGMA} (mbslc solve, and each section of mbslc sweep --solve)."""
    from . import prepare
    opts = TargetOptions(sigma=sigma, source_name=source_name)
    return {name + ".cuik": TARGET.render(prepare(system, TARGET), opts),
            name + ".param": render_param(system, opts)}


TARGET = Target("cuik", "input for the CUIK branch-and-prune solver", ".cuik", render,
                passes=(monomials.run,))
