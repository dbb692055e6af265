"""The .cuik front end: a CUIK input file -> :class:`mbsl.ir.System`.

A second front end beside ``frontend/mbs.py``, reading the format of
spec/cuik-format.md (grammar/cuik.lark). It goes to the IR directly:

- ``[CONSTANTS]``: ``name := expr``, evaluated exactly with SymPy (decimal
  literals are exact rationals; CUIK itself uses doubles); the names are
  kept, equations use them as symbols (``l1*c1``) like MBSL constants;
- every variable block (``SYSTEM``, ``SECONDARY``, ``DUMMY``, ``CARTESIAN``
  VARS): ``Variable(name, lo, hi, "var", origin, block)``, blocks kept;
- the equation blocks (``SYSTEM``, ``COORD``, ``DUMMY`` EQS):
  ``Equation(lhs - rhs, "kinematic", origin, relation, block)``, with the
  relation ``=``, ``<=`` or ``>=``. ``SIN``/``COS``/``TAN``/``EXP`` of a
  variable stay SymPy functions of that variable (the passes differentiate
  them; the cuik printer writes them back as items);
- ``[SEARCH] DEPTH FIRST`` / ``BREADTH FIRST`` are dropped with a warning
  (a solver setting, not part of the system).

Everything the IR cannot hold (matrix equations ``TX(...)*RZ(...) = ID``,
``DIFF(...)``, ``[SEARCH] MIN``, velocity and non-dynamic sections, circular
ranges ``~``, ``INF``) is an :class:`MbslError` at the construct, naming it.
So is everything CUIK itself refuses (parentheses, division or signs inside
an equation's monomials, symbolic exponents, ``;`` after a constant, ``{``).

Like frontend/mbs.py, this module is the only one here that imports Lark.
"""

from __future__ import annotations

import difflib
import re
from dataclasses import dataclass
from functools import lru_cache
from typing import Optional, Sequence

import sympy
from lark import Lark, v_args
from lark.visitors import Transformer_NonRecursive
from lark.exceptions import (UnexpectedCharacters, UnexpectedEOF, UnexpectedInput,
                             UnexpectedToken, VisitError)

from ..algebra import MAX_MAGNITUDE, is_zero_value, number_text, power_size, real_value
from ..errors import MbslError, Note, Span, warning
from ..ir import Constant, Equation, Origin, System, Variable, file_stem
from ..resources import lark_parser
from ..syntax import span_text
from .mbs import check_depth, check_number

#: CUIK keywords (spec/cuik-format.md, Tokens), matched case-insensitively.
KEYWORDS = frozenset(
    "PI INF MIN DEPTH FIRST BREADTH SIN COS TAN COT ASIN ACOS ATAN ATAN2 EXP PWP SQRT ABS DIFF "
    "PARAMETER PRINT TR TX TY TZ TV PA RX RY RZ DRX DRY DRZ DPA_U DPA_V DDRX DDRY DDRZ DDPA_UU "
    "DDPA_UV DDPA_VV ID ZE".split())
MATRIX_KEYWORDS = frozenset(
    "TR TX TY TZ TV PA RX RY RZ DRX DRY DRZ DPA_U DPA_V DDRX DDRY DDRZ DDPA_UU DDPA_UV DDPA_VV "
    "ID ZE".split())

#: Functions of constant expressions: name -> (arity, SymPy function).
CONST_FUNCTIONS = {
    "SIN": (1, sympy.sin), "COS": (1, sympy.cos), "TAN": (1, sympy.tan),
    "COT": (1, sympy.cot), "ASIN": (1, sympy.asin), "ACOS": (1, sympy.acos),
    "ATAN": (1, sympy.atan), "ATAN2": (2, sympy.atan2), "EXP": (1, sympy.exp),
    "SQRT": (1, sympy.sqrt), "ABS": (1, sympy.Abs),
}
#: Functions CUIK allows of a variable inside an equation.
VARIABLE_FUNCTIONS = {"SIN": sympy.sin, "COS": sympy.cos, "TAN": sympy.tan, "EXP": sympy.exp}

MAX_NAME = 100
VAR_BLOCKS = ("SYSTEM", "SECONDARY", "DUMMY", "CARTESIAN")
EQ_BLOCKS = ("SYSTEM", "COORD", "DUMMY")
KNOWN_HEADERS = ("[CONSTANTS]", "[SYSTEM VARS]", "[SECONDARY VARS]", "[DUMMY VARS]",
                 "[CARTESIAN VARS]", "[SYSTEM EQS]", "[COORD EQS]", "[DUMMY EQS]", "[SEARCH]")


@lru_cache(maxsize=1)
def _parser() -> Lark:
    return lark_parser("cuik.lark", parser="lalr", propagate_positions=True,
                       maybe_placeholders=True)


def _span(file: str, m) -> Span:
    return Span(file, m.line, m.column, m.end_line, m.end_column)


# ------------------------------------------------------------------ the AST
# The transformer builds these small nodes for expressions; the entries
# (constant, range, equation) lower them with the rules of their context.

@dataclass(frozen=True)
class _N:
    kind: str  # num, name, call, add, sub, mul, div, pow, neg, pos, paren, cond
    span: Span
    text: str = ""  # num: the literal; name/call: the identifier
    args: tuple = ()
    name_span: Optional[Span] = None  # call: the function name


@dataclass(frozen=True)
class _Ident:
    name: str
    span: Span


def _suggest(name: str, candidates) -> str:
    close = difflib.get_close_matches(name, sorted(candidates), n=1)
    return f"; did you mean '{close[0]}'?" if close else ""


def _mul_args(n: _N):
    """The factors of a product node, left to right."""
    if n.kind == "mul":
        return _mul_args(n.args[0]) + [n.args[1]]
    return [n]


class _ToSystem(Transformer_NonRecursive):
    """Parse tree -> IR, checking each entry in file order."""

    def __init__(self, file: str, text: str):
        super().__init__()
        self.file = file
        self.text = text
        self.section: Optional[tuple[str, str, Span]] = None  # (kind, block, header span)
        self.seen_sections: list[tuple[str, str, Span]] = []
        self.decls: dict[str, tuple[str, Span]] = {}  # name -> ("const" | "var", span)
        self.const_values: dict[sympy.Symbol, sympy.Expr] = {}
        self.constants: list[Constant] = []
        self.variables: list[Variable] = []
        self.var_symbols: set[sympy.Symbol] = set()
        self.equations: list[Equation] = []
        self.warnings = []
        self.comments = _comments(text)  # [(first line, last line, text)], own-line ones
        self.next_comment = 0
        self.group_comment = ""  # the comment over the current group of entries
        self.last_line = 0  # the last line of the previous entry or header

    def _s(self, meta) -> Span:
        return _span(self.file, meta)

    def source_of(self, span: Span) -> str:
        return " ".join(span_text(self.text, span).split())

    def _span_at(self, pos: int, length: int = 1) -> Span:
        line = self.text.count("\n", 0, pos) + 1
        col = pos - (self.text.rfind("\n", 0, pos) + 1) + 1
        return Span(self.file, line, col, line, col + max(length, 1))

    # ---------------------------------------------------------------- names
    def ident(self, children):
        tok = children[0]
        return _Ident(str(tok), _span(self.file, tok))

    def _check_new_name(self, ident: _Ident, what: str) -> None:
        name = ident.name
        if name.startswith("_"):
            raise MbslError(f"the name '{name}' starts with '_', which CUIK refuses", ident.span)
        if len(name) > MAX_NAME:
            raise MbslError(f"the name '{name[:20]}...' is longer than the {MAX_NAME} characters "
                            "CUIK accepts", ident.span)
        if name.upper() in KEYWORDS:
            raise MbslError(f"'{name}' is a CUIK keyword and cannot name a {what} (keywords are "
                            "case-insensitive)", ident.span)
        if name in self.decls:
            kind, first = self.decls[name]
            what_first = "constant" if kind == "const" else "variable"
            raise MbslError(f"'{name}' is already declared (as a {what_first})", ident.span,
                            [Note(f"'{name}' was first declared here", first)])

    # -------------------------------------------------------------- sections
    def _enter(self, kind: str, block: str, span: Span, title: str) -> None:
        order = {"CONSTANTS": 0, "VARS": 1, "EQS": 2, "SEARCH": 3}
        if self.seen_sections:
            last_kind, last_block, last_span = self.seen_sections[-1]
            if kind == "CONSTANTS":
                raise MbslError("[CONSTANTS] must come first and at most once", span,
                                [Note("a section is already here", self.seen_sections[0][2])])
            if order[kind] < order[last_kind]:
                last = f"[{last_block} {last_kind}]" if last_block else f"[{last_kind}]"
                raise MbslError(f"{title} cannot come after {last}: CUIK reads [CONSTANTS], "
                                "then the variable blocks, then [SYSTEM EQS], [COORD EQS], "
                                "[DUMMY EQS], [SEARCH]",
                                span, [Note("the earlier section", last_span)])
            if kind == "EQS" and last_kind == "EQS" and \
                    EQ_BLOCKS.index(block) < EQ_BLOCKS.index(last_block):
                raise MbslError(f"{title} cannot come after [{last_block} EQS]: the equation "
                                "blocks are read in the order [SYSTEM EQS], [COORD EQS], "
                                "[DUMMY EQS]", span, [Note("the earlier section", last_span)])
        self.section = (kind, block, span)
        self.seen_sections.append(self.section)
        self.group_comment = ""
        self.last_line = span.end_line

    def constants_header(self, c):
        self._enter("CONSTANTS", "", _span(self.file, c[0]), "[CONSTANTS]")

    def vars_header(self, c):
        tok = c[0]
        block = str(tok)[1:-1].split()[0].upper()
        self._enter("VARS", block, _span(self.file, tok), f"[{block} VARS]")

    def eqs_header(self, c):
        tok = c[0]
        block = str(tok)[1:-1].split()[0].upper()
        self._enter("EQS", block, _span(self.file, tok), f"[{block} EQS]")

    def search_section(self, c):
        tok = c[0]
        head = "[SEARCH]"
        self._enter("SEARCH", "", Span(self.file, tok.line, tok.column, tok.line,
                                        tok.column + len(head)), head)
        body = str(tok)[len(head):]
        base = tok.start_pos + len(head)
        # blank out comments, keeping positions
        blanked = re.sub(r"/\*[\s\S]*?\*/|(%|#|//)[^\n]*", lambda m: " " * len(m.group()), body)
        words = [(m.group(), m.start()) for m in re.finditer(r"\S+", blanked)]
        if not words:
            return
        first, pos = words[0]
        if first.upper() == "MIN":
            raise MbslError("[SEARCH] MIN (a polynomial to minimise) is not supported: mbslc "
                            "reads systems of equations only", self._span_at(base + pos, 3))
        if len(words) == 2 and first.upper() in ("DEPTH", "BREADTH") \
                and words[1][0].upper() == "FIRST":
            self.warnings.append(warning(
                f"[SEARCH] {first.upper()} FIRST is a solver setting, not part of the system: "
                "it is not kept in the output (CUIK then uses its default search)",
                self._span_at(base + pos, len(first))))
            return
        word, wpos = words[2] if len(words) > 2 and first.upper() in ("DEPTH", "BREADTH") \
            else words[0]
        raise MbslError(f"unexpected '{word}' in [SEARCH]: expected DEPTH FIRST, BREADTH FIRST "
                        "or MIN", self._span_at(base + wpos, len(word)))

    def other_section(self, c):
        tok = c[0]
        header = str(tok)[: str(tok).index("]") + 1]
        span = Span(self.file, tok.line, tok.column, tok.line, tok.column + len(header))
        norm = "[" + " ".join(header[1:-1].split()).upper() + "]"
        if norm in KNOWN_HEADERS:
            raise MbslError(f"section header {header}: CUIK matches headers literally, with one "
                            f"space: write {norm}", span)
        if "VELOCITY" in norm or "NON DYNAMIC" in norm:
            raise MbslError(f"the section {header} is not supported: velocity and non-dynamic "
                            "sections have no place in a system of equations", span)
        raise MbslError(f"unknown section {header}; the sections are "
                        + ", ".join(KNOWN_HEADERS), span)

    def _leading_comment(self, span: Span) -> str:
        """The comment over the group this entry belongs to (own-line comments before it)."""
        found = []
        while self.next_comment < len(self.comments) and \
                self.comments[self.next_comment][0] < span.line:
            first, last, text = self.comments[self.next_comment]
            if first > self.last_line and last < span.line:
                found.append(text)
            self.next_comment += 1
        if found:
            self.group_comment = " ".join(found)
        self.last_line = span.end_line
        return self.group_comment

    def _where(self, section: str, span: Span) -> str:
        """An entry's origin: '[SYSTEM EQS], line 12' and ': COMMENT' when under one."""
        comment = self._leading_comment(span)
        return f"{section}, line {span.line}" + (f": {comment}" if comment else "")

    def _require(self, kind: str, what: str, span: Span) -> str:
        if self.section is None:
            raise MbslError(f"{what} before any section header (expected "
                            f"{'[CONSTANTS]' if kind == 'CONSTANTS' else '[SYSTEM ' + kind + ']'})",
                            span)
        skind, block, header = self.section
        if skind != kind:
            where = {"CONSTANTS": "[CONSTANTS]", "VARS": "a [... VARS] section",
                     "EQS": "an [... EQS] section"}[kind]
            raise MbslError(f"{what} in [{block + ' ' if block else ''}{skind}]; it belongs in "
                            f"{where}", span, [Note("the section starts here", header)])
        return block

    # --------------------------------------------------------------- entries
    def start(self, children):
        return None

    @v_args(meta=True)
    def const_def(self, meta, c):
        ident, expr, semi = c
        span = self._s(meta)
        self._require("CONSTANTS", "a constant definition ':='", span)
        self._check_new_name(ident, "constant")
        value = self.constant(expr, f"constant '{ident.name}'")
        if semi is not None:
            raise MbslError("no ';' after a constant definition: CUIK refuses it",
                            _span(self.file, semi))
        self.decls[ident.name] = ("const", ident.span)
        self.constants.append(Constant(ident.name, value,
                                       Origin("import", f"constant {ident.name}", span),
                                       self.source_of(expr.span)))
        self.const_values[sympy.Symbol(ident.name)] = value

    @v_args(meta=True)
    def range(self, meta, c):
        return (c[0], c[1], self._s(meta))

    @v_args(meta=True)
    def range_def(self, meta, c):
        ident, (lo_e, hi_e, rspan) = c
        span = self._s(meta)
        block = self._require("VARS", "a variable range", span)
        self._check_new_name(ident, "variable")
        lo = self.constant(lo_e, f"the lower bound of '{ident.name}'")
        hi = self.constant(hi_e, f"the upper bound of '{ident.name}'")
        width = real_value(hi - lo)
        if width is not None and width < 0 and not is_zero_value(hi - lo):
            raise MbslError(f"the range of '{ident.name}' is reversed: {number_text(lo)} > {number_text(hi)} "
                            "(CUIK needs lo <= hi)", rspan)
        self.decls[ident.name] = ("var", ident.span)
        sym = sympy.Symbol(ident.name)
        self.var_symbols.add(sym)
        self.variables.append(Variable(ident.name, lo, hi, "var",
                                       Origin("import", self._where(f"[{block} VARS]", span),
                                              span),
                                       block))

    @v_args(meta=True)
    def circular_def(self, meta, c):
        ident = c[0]
        raise MbslError(f"circular range '{ident.name} ~ [...]' is not supported: the IR has no "
                        "circular (angle-like) variables; declare it with ':' and a range",
                        self._s(meta))

    def eq(self, c):
        return "="

    def le(self, c):
        return "<="

    def ge(self, c):
        return ">="

    def lt(self, c):
        return "<"

    def gt(self, c):
        return ">"

    def eqeq(self, c):
        return "=="

    @v_args(meta=True)
    def equation(self, meta, c):
        lhs, rel, rhs = c
        span = self._s(meta)
        block = self._require("EQS", "an equation", span)
        if rel in ("<", ">", "=="):
            raise MbslError(f"'{rel}' is refused by CUIK: an equation uses =, <= or >=", span)
        expr = sympy.expand(self.side(lhs) - self.side(rhs))
        where = self._where(f"[{block} EQS]", span)
        if not (expr.free_symbols & self.var_symbols):
            self.warnings.append(warning("this equation has no variables: CUIK drops it, and so "
                                         "does mbslc", span))
            return
        self.equations.append(Equation(expr, "kinematic",
                                       Origin("import", where, span),
                                       rel, block))

    # ----------------------------------------------------------- expressions
    @v_args(meta=True)
    def number(self, meta, c):
        span = _span(self.file, c[0])
        check_number(str(c[0]), span)  # before anything converts it: 1e30853482 is cheap here
        return _N("num", span, str(c[0]))

    def name(self, c):
        ident = c[0]
        return _N("name", ident.span, ident.name)

    @v_args(meta=True)
    def call(self, meta, c):
        ident, *args = c
        return _N("call", self._s(meta), ident.name, tuple(args), ident.span)

    def _node(kind):
        @v_args(meta=True)
        def method(self, meta, c):
            return _N(kind, self._s(meta), args=tuple(c))
        return method

    add = _node("add")
    sub = _node("sub")
    mul = _node("mul")
    div = _node("div")
    pow = _node("pow")
    neg = _node("neg")
    pos = _node("pos")
    paren = _node("paren")
    cond = _node("cond")

    # --------------------------------------------------- constant expressions
    def check_value(self, v: sympy.Expr, span: Span, what: str) -> sympy.Expr:
        if v.is_Number and abs(v) > MAX_MAGNITUDE:  # exact: real_value would say inf
            raise MbslError(f"{what} is too large (beyond 1e300)", span)
        if v.has(sympy.zoo, sympy.nan, sympy.oo, -sympy.oo) or real_value(v) is None:
            raise MbslError(f"{what} has no real finite value ({number_text(v)})", span)
        if abs(real_value(v)) > MAX_MAGNITUDE:
            raise MbslError(f"{what} is too large (beyond 1e300)", span)
        return v

    def constant(self, n: _N, what: str) -> sympy.Expr:
        return self.check_value(self.const(n), n.span, what)

    def const(self, n: _N) -> sympy.Expr:
        """A constant expression -> its exact value."""
        k = n.kind
        if k == "num":
            return sympy.Rational(n.text)
        if k == "name":
            return self._const_name(n)
        if k in ("add", "sub"):
            a, b = self.const(n.args[0]), self.const(n.args[1])
            return a + b if k == "add" else a - b
        if k == "mul":
            a, b = self.const(n.args[0]), self.const(n.args[1])
            return self.check_value(a * b, n.span, "this constant")
        if k == "div":
            a, b = self.const(n.args[0]), self.const(n.args[1])
            if is_zero_value(b):
                raise MbslError("division by zero", n.args[1].span)
            return self.check_value(a / b, n.span, "this constant")
        if k == "pow":
            a, b = self.const(n.args[0]), self.const(n.args[1])
            if is_zero_value(a) and (real_value(b) or 0) < 0:
                raise MbslError("division by zero (zero to a negative power)", n.span)
            size = power_size(a, b)
            if size is not None:
                raise MbslError(f"the value of this power is {size}", n.span)
            return self.check_value(a ** b, n.span, "this power")
        if k == "neg":
            return -self.const(n.args[0])
        if k in ("pos", "paren"):
            return self.const(n.args[0])
        if k == "cond":
            a, rel, b, yes, no = n.args
            left = self.const(a)
            if rel is None:
                test = not is_zero_value(left)
            else:
                right = self.const(b)
                d = real_value(left - right)
                zero = is_zero_value(left - right)
                test = {"=": zero, "==": zero, "<=": zero or d < 0, ">=": zero or d > 0,
                        "<": not zero and d < 0, ">": not zero and d > 0}[rel]
            return self.const(yes if test else no)
        if k == "call":
            return self._const_call(n)
        raise TypeError(k)  # pragma: no cover

    def _const_name(self, n: _N) -> sympy.Expr:
        name = n.text
        upper = name.upper()
        if upper == "PI":
            return sympy.pi
        if upper == "INF":
            raise MbslError("INF is not supported: mbslc needs finite constants and ranges",
                            n.span)
        if upper in KEYWORDS:
            raise MbslError(f"'{name}' is a CUIK keyword, not a constant", n.span)
        d = self.decls.get(name)
        if d is None:
            raise MbslError(f"undeclared identifier '{name}'"
                            + _suggest(name, [x for x, (k, _) in self.decls.items()
                                              if k == "const"]), n.span)
        if d[0] == "var":
            raise MbslError(f"'{name}' is a variable; a constant expression is needed here",
                            n.span, [Note(f"'{name}' is declared here", d[1])])
        return self.const_values[sympy.Symbol(name)]

    def _const_call(self, n: _N) -> sympy.Expr:
        fname = n.text.upper()
        if fname in MATRIX_KEYWORDS or fname in ("DIFF", "PARAMETER", "PRINT", "PWP"):
            raise self._unsupported_call(n)
        if fname not in CONST_FUNCTIONS:
            if n.text in self.decls:
                raise MbslError(f"'{n.text}' is not a function", n.name_span)
            raise MbslError(f"unknown function '{n.text}'; the functions are "
                            + ", ".join(CONST_FUNCTIONS), n.name_span)
        arity, fn = CONST_FUNCTIONS[fname]
        if len(n.args) != arity:
            raise MbslError(f"{fname}() takes {arity} argument{'s' if arity > 1 else ''}, "
                            f"got {len(n.args)}", n.span)
        args = [self.const(a) for a in n.args]
        return self.check_value(fn(*args), n.span, f"{fname}(...)")

    def _unsupported_call(self, n: _N) -> MbslError:
        fname = n.text.upper()
        if fname in MATRIX_KEYWORDS:
            return MbslError(f"matrix equations ({n.text}(...)) are not supported: the IR holds "
                             "scalar polynomial equations; expand the transform into its "
                             "scalar equations", n.name_span)
        if fname == "DIFF":
            return MbslError("DIFF(...) is not supported: mbslc reads systems of equations, "
                             "without derivatives", n.name_span)
        return MbslError(f"{fname}(...) is not supported by mbslc", n.name_span)

    # ------------------------------------------------------------- equations
    def side(self, n: _N) -> sympy.Expr:
        """One side of an equation: a sum of signed monomials."""
        spine = []
        while n.kind in ("add", "sub"):  # the left spine in a loop: a long sum is not deep
            spine.append((n.kind, n.args[1]))
            n = n.args[0]
        terms = [self.monomial(n, first=True)]
        for kind, node in reversed(spine):  # left to right, so the first mistake is reported
            right = self.monomial(node, first=False)
            terms.append(right if kind == "add" else -right)
        return sympy.Add(*terms)

    def monomial(self, n: _N, first: bool) -> sympy.Expr:
        if n.kind in ("neg", "pos"):
            if not first:
                raise MbslError("a sign inside a monomial ('x*-2', 'x - -y') is refused by CUIK: "
                                "fold it into the coefficient", n.span)
            value = self.monomial(n.args[0], first=False)
            return -value if n.kind == "neg" else value
        if n.kind == "mul":
            factors = _mul_args(n)
            out = self.monomial(factors[0], first)
            for f in factors[1:]:
                out = out * self.item(f)
            self._check_coefficient(out, n.span)
            return out
        return self.item(n)

    def _check_coefficient(self, monomial: sympy.Expr, span: Span) -> None:
        """The numbers of a monomial multiplied out (1e200*1e200*x) keep the range rule of
        each number: the cuik printer writes the product as one coefficient."""
        coeff = abs(monomial.as_coeff_Mul()[0])
        if coeff > MAX_MAGNITUDE:
            raise MbslError("the coefficient of this monomial is too large (beyond 1e300)", span)
        if coeff != 0 and coeff < sympy.Integer(10) ** -300:
            raise MbslError("the coefficient of this monomial is too small (below 1e-300)", span)

    def item(self, n: _N) -> sympy.Expr:
        k = n.kind
        if k == "num":
            return sympy.Rational(n.text)
        if k == "name":
            return self._eq_name(n)
        if k == "call":
            return self._eq_call(n)
        if k == "pow":
            base, exp = n.args
            if base.kind not in ("num", "name", "call"):
                self.item(base)  # the specific error of the base
            if exp.kind != "num" or not re.fullmatch(r"\d+", exp.text):
                raise MbslError("the exponent in a CUIK equation must be a non-negative integer "
                                "literal (x^2): equations are expanded polynomials", exp.span)
            value = self.item(base)
            if base.kind == "num":
                size = power_size(value, sympy.Integer(exp.text))
                if size is not None:
                    raise MbslError(f"the value of this power is {size}", n.span)
            return value ** int(exp.text)
        if k in ("paren", "cond"):
            raise MbslError("parentheses are refused in a CUIK equation: write it expanded, "
                            "as a sum of monomials", n.span)
        if k == "div":
            raise MbslError("division is refused in a CUIK equation: write coefficients as "
                            "decimals or constants", n.span)
        if k in ("neg", "pos"):
            raise MbslError("a sign inside a monomial ('x*-2', 'x - -y') is refused by CUIK: "
                            "fold it into the coefficient", n.span)
        if k in ("add", "sub"):  # only reachable inside a power
            raise MbslError("parentheses are refused in a CUIK equation: write it expanded, "
                            "as a sum of monomials", n.span)
        raise TypeError(k)  # pragma: no cover

    def _eq_name(self, n: _N) -> sympy.Expr:
        name = n.text
        upper = name.upper()
        if upper == "PI":
            return sympy.pi
        if upper in MATRIX_KEYWORDS:
            raise MbslError(f"matrix equations ('{name}') are not supported: the IR holds scalar "
                            "polynomial equations; expand the transform into its scalar "
                            "equations", n.span)
        if upper in KEYWORDS:
            return self._const_name(n)  # INF, or a keyword used as a name
        d = self.decls.get(name)
        if d is None:
            raise MbslError(f"undeclared identifier '{name}'"
                            + _suggest(name, self.decls), n.span)
        return sympy.Symbol(name)

    def _eq_call(self, n: _N) -> sympy.Expr:
        fname = n.text.upper()
        if fname in MATRIX_KEYWORDS or fname in ("DIFF", "PARAMETER", "PRINT", "PWP"):
            raise self._unsupported_call(n)
        if fname not in CONST_FUNCTIONS:
            return self._const_call(n)  # the error for an unknown function
        variable = self._first_variable(n)
        if variable is None:
            return self._const_call(n)
        if fname not in VARIABLE_FUNCTIONS:
            raise MbslError(f"{fname}() of a variable is refused in a CUIK equation; only "
                            "SIN, COS, TAN and EXP may take a variable", n.name_span)
        if len(n.args) != 1 or n.args[0].kind != "name":
            raise MbslError(f"the argument of {fname}() in an equation must be a single variable "
                            "or a constant expression", n.args[0].span if n.args else n.span)
        return VARIABLE_FUNCTIONS[fname](sympy.Symbol(n.args[0].text))

    def _first_variable(self, n: _N) -> Optional[_N]:
        if n.kind == "name":
            d = self.decls.get(n.text)
            return n if d is not None and d[0] == "var" else None
        for a in n.args:
            if isinstance(a, _N):
                found = self._first_variable(a)
                if found is not None:
                    return found
        return None


_COMMENT = re.compile(r"/\*[\s\S]*?\*/|(%|#|//)[^\n]*")


def _comments(text: str) -> list[tuple[int, int, str]]:
    """The comments that stand on their own lines: (first line, last line, text).

    CUIK has no strings, so a comment marker always starts a comment; a scan
    left to right finds them exactly as the lexer does.
    """
    out = []
    for m in _COMMENT.finditer(text):
        start = m.start()
        line_start = text.rfind("\n", 0, start) + 1
        if text[line_start:start].strip():
            continue  # after an entry on the same line
        body = m.group()
        if body.startswith("/*"):  # drop the '*' that decorate the lines of a block
            body = " ".join(line.strip().lstrip("*") for line in body[2:-2].splitlines())
        else:
            body = body.lstrip("%#/")
        body = " ".join(body.split())
        if not body:
            continue
        first = text.count("\n", 0, start) + 1
        out.append((first, first + m.group().count("\n"), body))
    return out


# ------------------------------------------------------------ syntax errors

_WORDS = {"NAME": "a name", "NUMBER": "a number", "$END": "end of file", "SEMI": "';'"}


def _expected_in_words(expected) -> str:
    words = set()
    for t in expected:
        if t in _WORDS:
            words.add(_WORDS[t])
        elif t.endswith("_H"):
            words.add("a section header")
        else:
            try:
                pattern = _parser().get_terminal(t).pattern
                words.add(f"'{pattern.value}'" if pattern.type == "str" else t.lower())
            except KeyError:
                words.add(t.lower())
    ops = {"'+'", "'-'", "'*'", "'/'", "'^'"}
    parts = []
    if len(ops & words) >= 3:
        parts.append("an operator")
        words -= ops
    rels = {"'='", "'<='", "'>='", "'<'", "'>'", "'=='"}
    if rels <= words:
        parts.append("'=', '<=' or '>='")
        words -= rels
    order = {"a name": 0, "a number": 1}
    parts.extend(sorted(words, key=lambda w: (order.get(w, 2), w)))
    if len(parts) == 1:
        return parts[0]
    return ", ".join(parts[:-1]) + " or " + parts[-1]


def _syntax_error(file: str, text: str, err: UnexpectedInput) -> MbslError:
    if isinstance(err, UnexpectedCharacters):
        pos = err.pos_in_stream
        ch = text[pos] if pos < len(text) else "?"
        span = Span.point(file, err.line, err.column)
        if text.startswith("/*", pos):
            return MbslError("unterminated comment: '/*' without '*/'", Span(file, err.line,
                             err.column, err.line, err.column + 2))
        if ch == "[":
            return MbslError("unexpected '['; a section header is [NAME] on its own, e.g. "
                             "[SYSTEM VARS]", span)
        if ch == "." and pos > 0 and text[pos - 1].isdigit():
            return MbslError("unexpected '.': CUIK numbers have no trailing dot (write 1 or 1.0)",
                             span)
        return MbslError(f"unexpected character '{ch}'", span)
    if isinstance(err, UnexpectedEOF) or (isinstance(err, UnexpectedToken)
                                          and err.token.type == "$END"):
        lines = text.splitlines() or [""]
        span = Span.point(file, len(lines), len(lines[-1]) + 1)
        hint = " (an equation ends with ';')" if "SEMI" in err.expected else ""
        return MbslError(f"unexpected end of file; expected {_expected_in_words(err.expected)}"
                         f"{hint}", span)
    assert isinstance(err, UnexpectedToken)
    tok = err.token
    span = _span(file, tok)
    if tok.type != "$END" and text.startswith("/*", tok.start_pos):
        return MbslError("unterminated comment: '/*' without '*/'",
                         Span(file, tok.line, tok.column, tok.line, tok.column + 2))
    what = "end of file" if tok.type == "$END" else f"'{tok}'"
    if tok.type.endswith("_H"):  # [SEARCH] and unknown headers swallow the rest of the file
        header = str(tok)[: str(tok).index("]") + 1]
        span = Span(file, tok.line, tok.column, tok.line, tok.column + len(header))
        what = f"'{header}'"
    if tok.type == "NAME" and "SEMI" in err.expected:
        return MbslError(f"unexpected {what}; the equation before it needs a ';'", span)
    return MbslError(f"unexpected {what}; expected {_expected_in_words(err.expected)}", span)


def decode(file: str, data: bytes) -> str:
    """Bytes -> text: UTF-8, else Latin-1 (old .cuik files have Latin-1 comments)."""
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return data.decode("latin-1")


# --------------------------------------------------------------- the reader

def load(text: str, file: str = "<input>", wrt: Optional[Sequence[str]] = None) -> System:
    """Read a .cuik file into an IR System (before the passes); MbslError on bad input."""
    if text.startswith("\ufeff"):
        text = text[1:]
    brace = text.find("{")
    if brace >= 0:
        line = text.count("\n", 0, brace) + 1
        col = brace - (text.rfind("\n", 0, brace) + 1) + 1
        raise MbslError("the character '{' is refused by CUIK anywhere in the file, comments "
                        "included", Span.point(file, line, col))
    try:
        tree = _parser().parse(text)
    except UnexpectedInput as err:
        raise _syntax_error(file, text, err) from None
    check_depth(file, tree)
    builder = _ToSystem(file, text)
    try:
        builder.transform(tree)
    except VisitError as err:
        if isinstance(err.orig_exc, MbslError):
            raise err.orig_exc from None
        raise
    if not builder.equations:
        raise MbslError("the file has no equations: there is no system to import",
                        Span.point(file, 1, 1))
    names = {v.name for v in builder.variables}
    # the role words of --wrt, unless the file has a variable of that name: none is the
    # file as it is (no rank conditions added); a .cuik file has no outputs or inputs
    role = wrt[0] if wrt is not None and len(wrt) == 1 and wrt[0] not in names else None
    if role in ("outputs", "inputs"):
        raise MbslError(f"--wrt {role}: a .cuik file declares no {role} (CUIK has no roles); "
                        "name the variables of interest, --wrt x,y", file=file)
    resolved = None
    if wrt is not None and role != "none":
        resolved = []
        for n in wrt:
            if n not in names:
                if any(c.name == n for c in builder.constants):
                    raise MbslError(f"--wrt names '{n}', which is a constant of the file; "
                                    "--wrt takes variables", file=file)
                raise MbslError(f"--wrt names '{n}', which is not a variable of the file"
                                + _suggest(n, names), file=file)
            if n not in resolved:
                resolved.append(n)
        resolved = tuple(resolved)
    return System(
        name=file_stem(file, "system"),
        file=file,
        constants=tuple(builder.constants),
        variables=tuple(builder.variables),
        equations=tuple(builder.equations),
        wrt=resolved,
        warnings=tuple(builder.warnings),
        passes=("import",),
    )


# ------------------------------------------------- constant expressions, again

_TOKEN = re.compile(r"(\d+(\.\d+)?|\.\d+)([eE][+-]?\d+)?|[A-Za-z_][A-Za-z0-9_]*|\s+|.")
_MBS_FUNCTIONS = {"SIN": "sin", "COS": "cos", "TAN": "tan", "ASIN": "asin", "ACOS": "acos",
                  "ATAN": "atan", "ATAN2": "atan2", "EXP": "exp", "SQRT": "sqrt", "ABS": "abs",
                  "PI": "pi"}


def constant_source_to_mbs(source: str, names: dict) -> Optional[str]:
    """A CUIK constant expression as written -> the same expression in MBSL, or None.

    Token by token: numbers and operators are the same in both languages;
    function names and PI become MBSL's lower-case built-ins; user names are
    renamed by ``names``. None when the expression uses what MBSL lacks
    (COT, comparisons, ``?:``, comments), so that the caller prints the value.
    """
    out = []
    for m in _TOKEN.finditer(source):
        tok = m.group()
        if tok[0].isalpha() or tok[0] == "_":
            upper = tok.upper()
            if upper in _MBS_FUNCTIONS:
                out.append(_MBS_FUNCTIONS[upper])
            elif upper in KEYWORDS:
                return None
            else:
                out.append(names.get(tok, tok))
        elif tok[0].isdigit() or tok[0] == "." and len(tok) > 1:
            out.append(tok)
        elif tok.isspace():
            out.append(" ")
        elif tok in "+-*/^(),":
            out.append(tok)
        else:
            return None
    return "".join(out).strip()
