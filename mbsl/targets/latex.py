"""The latex target: a report of the system for a person, or a body to ``\\input``.

The printer (a SymPy ``LatexPrinter``) owns the expression syntax:

- **Names** are rendered injectively (``names_for``): a letter or a Greek
  letter name with optional trailing digits becomes a symbol with a subscript
  (``c1`` -> ``c_{1}``, ``xi3`` -> ``\\xi_{3}``, ``Theta`` -> ``\\Theta``); a
  longer word with optional trailing digits is set upright-italic as one
  symbol (``cr1`` -> ``\\mathit{cr}_{1}``); anything else, in particular a
  name holding ``_``, is written literally (``my_var`` ->
  ``\\mathit{my\\_var}``), so ``x_1`` never looks like ``x1``. ``pi`` is not
  turned into ``\\pi`` (that is the number), and Euler's number is written
  upright, ``\\mathrm{e}``, so no name can be confused with a number.
  The whole name set is checked; a collision (impossible by construction)
  would fall back to the literal form.
- **Terms** are ordered deterministically: by the multipliers they hold (so a
  rank condition reads sum_i xi_i dPhi_i/dz), then by degree, then by the
  order the variables are declared in. Factors are separated by a thin
  space, so ``c\\,r_{1}`` (a product) never looks like ``\\mathit{cr}_{1}``.
- **Long equations** are broken into lines of terms whose estimated width
  fits the text; the template puts them in ``align*`` rows, with
  ``\\allowdisplaybreaks`` letting long systems run over pages.

Constants stay symbols (``l_{1}\\,c_{1}``, as the report writes); their
exact values are in the constants table.
"""

from __future__ import annotations

import os
import re
from typing import Iterable, Optional

import sympy
from sympy.printing.latex import LatexPrinter
from sympy.printing.precedence import PRECEDENCE

from .. import __version__
from ..algebra import split_term
from ..ir import VARIABLE_KINDS, System
from ..passes.rank import partial_derivatives
from .base import Target, TargetOptions, decimal, render_template

# ----------------------------------------------------------------- names

GREEK_LOWER = ("alpha beta gamma delta epsilon varepsilon zeta eta theta vartheta iota kappa "
               "lambda mu nu xi rho varrho sigma varsigma tau upsilon phi varphi chi psi "
               "omega").split()  # 'pi' is left out on purpose: \pi is the number
GREEK_UPPER = "Gamma Delta Theta Lambda Xi Pi Sigma Upsilon Phi Psi Omega".split()
GREEK = frozenset(GREEK_LOWER + GREEK_UPPER)

_SIMPLE = re.compile(r"^([A-Za-z]+)([0-9]*)$")
_TEXT_SPECIALS = {
    "\\": r"\textbackslash{}", "{": r"\{", "}": r"\}", "$": r"\$", "&": r"\&", "#": r"\#",
    "%": r"\%", "_": r"\_", "^": r"\textasciicircum{}", "~": r"\textasciitilde{}",
    "<": r"\textless{}", ">": r"\textgreater{}", "|": r"\textbar{}",
}


def tex_text(text: str) -> str:
    """Text with every TeX special character escaped (for text mode)."""
    return "".join(_TEXT_SPECIALS.get(ch, ch) for ch in text)


def source_text(text: str) -> str:
    """Source code as typewriter text that may break after spaces, commas and binary
    operators written without spaces (a long constant in a table column:
    (16.54^2-20.84^2-17.04^2)/(-2*20.84*17.04)); never after a sign ([-pi/3])."""
    text = " ".join(text.split())
    out = []
    for i, ch in enumerate(text):
        out.append(_TEXT_SPECIALS.get(ch, ch))
        binary = ch in "+-*/" and i > 0 and (text[i - 1].isalnum() or text[i - 1] in ")]._") \
            and text[i + 1:i + 2] not in ("", " ")
        if ch == "," or binary:
            out.append(r"\allowbreak{}")
    return r"\texttt{" + "".join(out) + "}"


def literal_name(name: str) -> str:
    """The fallback form: the name as written, in italic, '_' escaped."""
    return r"\mathit{" + name.replace("_", r"\_") + "}"


def render_name(name: str) -> str:
    """The LaTeX of one name (see the module docstring for the rules)."""
    m = _SIMPLE.match(name)
    if not m:
        return literal_name(name)
    word, digits = m.groups()
    if len(word) == 1:
        base = word
    elif word in GREEK:
        base = "\\" + word
    else:
        base = r"\mathit{" + word + "}"
    return base + (f"_{{{digits}}}" if digits else "")


def names_for(names: Iterable[str]) -> dict[str, str]:
    """name -> LaTeX for a whole name set, injective (checked)."""
    names = list(dict.fromkeys(names))
    out = {n: render_name(n) for n in names}
    seen: dict[str, list[str]] = {}
    for n, tex in out.items():
        seen.setdefault(tex, []).append(n)
    for tex, group in seen.items():
        if len(group) > 1:  # cannot happen with the rules above; stay safe anyway
            for n in group:
                out[n] = r"\mathtt{" + n.replace("_", r"\_") + "}"
    assert len(set(out.values())) == len(out)
    return out


def system_names(system: System) -> dict[str, str]:
    return names_for([c.name for c in system.constants] + [a.name for a in system.angles]
                     + list(system.variable_names()))


# ----------------------------------------------------------------- widths

_TOKEN = re.compile(r"\\[A-Za-z]+|\\.|[{}^_&]|\s+|.")
_GROUP_COMMANDS = {r"\mathit", r"\mathrm", r"\text", r"\mathtt", r"\operatorname", r"\mathbf"}
_SPACES = {r"\,": 0.3, r"\;": 0.5, r"\:": 0.4, r"\ ": 0.6, r"\quad": 1.8, r"\qquad": 3.6,
           r"\!": -0.3, r"\colon": 0.6, r"\left": 0.0, r"\right": 0.0, r"\allowbreak": 0.0,
           r"\notag": 0.0}
_WORDS = {r"\cos": 2.6, r"\sin": 2.4, r"\tan": 2.6, r"\log": 2.4, r"\exp": 2.6,
          r"\operatorname": 0.0, r"\partial": 1.0, r"\approx": 2.2, r"\in": 2.0, r"\cdot": 1.2}


def width(tex: str) -> float:
    """A rough width of math LaTeX, in units of about one italic letter (5.5pt at 10pt)."""
    tokens = [t for t in _TOKEN.findall(tex) if not t.isspace()]
    pos = 0

    def atom() -> float:
        nonlocal pos
        if pos >= len(tokens):
            return 0.0
        t = tokens[pos]
        pos += 1
        if t == "{":
            return group()
        if t == "}":
            return 0.0
        if t in ("^", "_"):
            return 0.7 * atom()
        if t == r"\frac":
            return max(atom(), atom()) + 0.4
        if t == r"\sqrt":
            return atom() + 1.0
        if t in _GROUP_COMMANDS:
            return atom()
        if t in (r"\left", r"\right"):
            return 0.7 * (atom() > 0 or 1)
        if t in _SPACES:
            return _SPACES[t]
        if t in _WORDS:
            return _WORDS[t]
        if t in "+-=<>":
            return 2.2
        if t in ",;":
            return 0.8
        if t in "()[].|":
            return 0.6
        return 1.0

    def group() -> float:
        nonlocal pos
        total = 0.0
        while pos < len(tokens) and tokens[pos] != "}":
            total += atom()
        pos += 1
        return total

    total = 0.0
    while pos < len(tokens):
        total += atom()
    return total


# ----------------------------------------------------------------- printer

class MbslLatexPrinter(LatexPrinter):
    """LaTeX for the equations of a System: safe names, stable term order, line breaks."""

    printmethod = "_mbsl_latex"

    def __init__(self, names: dict[str, str], variable_order: Iterable[str] = (),
                 multipliers: Iterable[str] = (), settings=None):
        super().__init__(settings)
        self.names = names
        self.var_order = {n: i for i, n in enumerate(variable_order)}
        self.mult_order = {n: i for i, n in enumerate(multipliers)}
        self.var_syms = frozenset(sympy.Symbol(n) for n in self.var_order)

    # ------------------------------------------------------------ atoms
    def _print_Symbol(self, expr, style="plain"):
        tex = self.names.get(expr.name)
        return tex if tex is not None else render_name(expr.name)

    def _print_Exp1(self, expr):
        return r"\mathrm{e}"

    def _print_Pi(self, expr):
        return r"\pi"

    # ------------------------------------------------------------ terms
    def _number(self, number: sympy.Expr) -> tuple[int, str]:
        """(sign, LaTeX of |number|, '' for 1) for the numeric part of a coefficient."""
        if number.is_Add:
            value = sympy.N(number, 30)
            sign = -1 if value.is_real and value < 0 else 1
            return sign, r"\left(" + self._print(sympy.expand(sign * number)) + r"\right)"
        sign = -1 if number.could_extract_minus_sign() else 1
        magnitude = -number if sign < 0 else number
        return sign, "" if magnitude == 1 else self._print(magnitude)

    def _factor(self, sym: sympy.Symbol, power: int) -> str:
        return self._print(sym) + (f"^{{{power}}}" if power != 1 else "")

    def _key(self, monomial: dict, constants: sympy.Expr):
        mults = sorted(self.mult_order[s.name] for s in monomial if s.name in self.mult_order)
        degree = sum(monomial.values())
        vec = [0] * len(self.var_order)
        for s, p in monomial.items():
            vec[self.var_order[s.name]] = p
        return (mults[0] if mults else len(self.mult_order), -degree, [-p for p in vec],
                sympy.default_sort_key(constants))

    def terms(self, expr: sympy.Expr) -> list[tuple[int, str]]:
        """The signed terms of expanded expr as (sign, LaTeX of the magnitude), in stable order.

        Terms with the same variables and the same constant names are merged
        (their numbers summed), so (3/2 - sqrt(2))*s1^2 is one term.
        """
        merged: dict = {}
        for t in sympy.Add.make_args(sympy.expand(expr)):
            if t == 0:
                continue
            coeff, monomial = split_term(t, self.var_syms)
            number = sympy.Mul(*[f for f in sympy.Mul.make_args(coeff) if f.is_number])
            symbolic = sympy.Mul(*[f for f in sympy.Mul.make_args(coeff) if not f.is_number])
            key = (tuple(sorted((s.name, p) for s, p in monomial.items())), symbolic)
            if key in merged:
                merged[key] = (merged[key][0] + number, monomial, symbolic)
            else:
                merged[key] = (number, monomial, symbolic)
        items = []
        for number, monomial, symbolic in merged.values():
            number = sympy.nsimplify(number) if number.has(sympy.Float) else number
            if number == 0:
                continue
            if not monomial and symbolic == 1 and number.is_Add:
                for part in number.args:  # a constant term: its parts are terms of their own
                    items.append((part, monomial, symbolic))
            else:
                items.append((number, monomial, symbolic))
        items.sort(key=lambda it: (self._key(it[1], it[2]), sympy.default_sort_key(it[0])))
        out = []
        for number, monomial, symbolic in items:
            sign, num = self._number(number)
            factors = [num] if num else []
            for f in sorted(sympy.Mul.make_args(symbolic), key=sympy.default_sort_key):
                if f == 1:
                    continue
                base, exp = f.as_base_exp()
                if base.is_Symbol and exp.is_Integer and exp > 0:
                    factors.append(self._factor(base, int(exp)))
                elif isinstance(f, sympy.Function):
                    factors.append(self._print(f))
                else:
                    factors.append(self.parenthesize(f, PRECEDENCE["Mul"]))
            for s in sorted(monomial, key=lambda s: self.var_order[s.name]):
                factors.append(self._factor(s, monomial[s]))
            out.append((sign, r"\," .join(factors) or "1"))
        return out

    def polynomial(self, expr: sympy.Expr) -> str:
        """expr on one line."""
        return " ".join(self.lines(expr, float("inf")))

    def lines(self, expr: sympy.Expr, budget: float, rhs: Optional[str] = None,
              first_budget: Optional[float] = None) -> list[str]:
        """expr (with '= rhs' appended when given) as lines of whole terms of width <= budget.

        The first line starts with its sign as a unary one; the others start
        with '{}+' or '{}-' so the sign keeps its binary spacing.
        """
        terms = self.terms(expr) or [(1, "0")]
        lines: list[list[str]] = [[]]
        used = 0.0
        limit = budget if first_budget is None else first_budget
        for k, (sign, body) in enumerate(terms):
            if k == 0:  # an ordinary minus: no binary spacing after an alignment point
                piece = ("{-}" if sign < 0 else "") + body
            else:
                piece = ("- " if sign < 0 else "+ ") + body
            w = width(piece) + 0.5
            if lines[-1] and used + w > limit:
                lines.append([])
                used = 0.0
                limit = budget
                piece = "{}" + piece
            lines[-1].append(piece)
            used += w
        if rhs is not None:
            tail = "= " + rhs
            if used + width(tail) > limit and lines[-1]:
                # never '= 0' alone on a line: the last term goes with it
                moved = lines[-1].pop() if len(lines[-1]) > 1 else None
                lines.append(["{}" + moved.removeprefix("{}")] if moved else [])
                lines[-1].append(tail if moved else "{}" + tail)
            else:
                lines[-1].append(tail)
        return [" ".join(line) for line in lines]

    def value(self, expr: sympy.Expr) -> str:
        """An exact number (a bound, a constant) in the LaTeX printer's usual form."""
        return self._print(expr)


def latex_names(names: Iterable[str], tex: dict[str, str]) -> str:
    """A text list of names, each in its own math so TeX may break the line after a comma."""
    items = [f"${tex.get(n, render_name(n))}$" for n in names]
    return ", ".join(items) if items else "none"


# ----------------------------------------------------------------- layout choices

LINE = 72.0  # units of width for an equation row beside its tag (full document: 472pt)
FULL = 84.0  # units of width for a display without a tag
FRAGMENT_SCALE = 0.72  # a fragment is laid out for the 345pt text of a plain article
VECTOR_ROWS = 16  # Phi as a column vector up to this many rows
MATRIX_ROWS = 32  # dPhi_z as matrices up to this many rows ...
MATRIX_COLS = 40  # ... and columns (in blocks) ...
MATRIX_CELLS = 400  # ... and entries, else a list of the non-zero entries
BLOCK_COLS = 8  # at most this many columns in one block
MATRIX_ENTRY = 22.0  # an entry wider than this makes the list form


def _column_blocks(widths: list[float], budget: float, most: int) -> list[list[int]]:
    """Consecutive columns in the fewest blocks of equal count that fit the width."""
    n = len(widths)
    for k in range(1, n + 1):
        size = -(-n // k)
        blocks = [list(range(i, min(i + size, n))) for i in range(0, n, size)]
        if all(len(b) <= most and sum(widths[j] for j in b) <= budget for b in blocks):
            return blocks
    return [[j] for j in range(n)]


def _name_column(names: list[str]) -> str:
    """The width of the table column of names: the widest name, at least 34pt."""
    return "%dpt" % max(34, round(max((width(n) for n in names), default=0) * 5.5 + 4))


def _sig(value: sympy.Expr) -> str:
    return "%.6g" % float(sympy.N(value, 30))


def _lines_text(lines: list[int]) -> str:
    lines = sorted(set(lines))
    if not lines:
        return ""
    if len(lines) == 1:
        return f"line {lines[0]}"
    if lines == list(range(lines[0], lines[-1] + 1)):
        return f"lines {lines[0]}--{lines[-1]}"
    return "lines " + ", ".join(str(n) for n in lines)


def _line_of(origin) -> list[int]:
    """The file's line an origin names; none for a command-line flag's text (--section)."""
    if origin.span is None or origin.span.on_command_line:
        return []
    return [origin.span.line]


class _Report:
    """Everything the template shows, prepared from a System."""

    def __init__(self, system: System, options: TargetOptions):
        scale = FRAGMENT_SCALE if options.fragment else 1.0
        self.line, self.full = LINE * scale, FULL * scale
        self.system = system
        self.tex = system_names(system)
        rank = system.rank
        mults = [n for n, _ in rank.multipliers] if rank else []
        self.p = MbslLatexPrinter(self.tex, system.variable_names(), mults)
        self.n_phi = rank.n_phi if rank else sum(1 for e in system.equations
                                                  if e.kind != "section")
        self.phi = list(system.equations[:self.n_phi])
        self.sections = [(i + 1, e) for i, e in enumerate(system.equations)
                         if e.kind == "section"]

    def name(self, n: str) -> str:
        return self.tex.get(n, render_name(n))

    def angle_sum(self, terms, shift) -> str:
        """An integer combination of angles in the order it was written: g_{2} - g_{1}."""
        out = []
        for a, n in sorted(terms, key=lambda t: int(t[1]) < 0):  # g2 - g1, not -g1 + g2
            n = int(n)
            mag = ("" if abs(n) == 1 else f"{abs(n)}\\,") + self.name(a)
            out.append(("-" if n < 0 else "+") + " " + mag if out else ("-" if n < 0 else "") + mag)
        if shift != 0:
            sign, body = (-1, self.p.value(-shift)) if shift.could_extract_minus_sign() \
                else (1, self.p.value(shift))
            out.append(("- " if sign < 0 else "+ ") + body)
        return " ".join(out)

    # ------------------------------------------------------------ equations
    def equation(self, number: int, expr, label: str = "", label_width: float = 0.0) -> dict:
        """A numbered equation for an align* block whose widest label is label_width wide:
        every line of every equation there starts after that label column."""
        budget = self.line - (label_width + 1 if label_width else 0)
        return {"number": number, "label": label,
                "lines": self.p.lines(expr, budget, "0")}

    def phi_groups(self) -> list[dict]:
        """Phi as groups of numbered equations, one group per source block."""
        groups: list[dict] = []
        for i, e in enumerate(self.phi):
            if e.kind == "kinematic" and e.origin.kind == "mechanism":
                key = ("mechanism", e.origin)
                heading = (f"{_capitalized(tex_text(e.origin.description))}, "
                           f"{_lines_text(_line_of(e.origin))}:")
            elif e.kind == "kinematic":
                key = ("eq", i)
                heading = (f"Kinematic equation {source_text(e.origin.description)}, "
                           f"{_lines_text(_line_of(e.origin))}:")
            elif e.kind == "circle":
                key = ("circle",)
                heading = None
            else:
                key = ("limit", e.origin.description, _line_of(e.origin) and e.origin.span.line)
                heading = (f"Joint limit {source_text(e.origin.description)}, "
                           f"{_lines_text(_line_of(e.origin))}:")
            if not groups or groups[-1]["key"] != key:
                groups.append({"key": key, "heading": heading, "equations": [], "lines": [],
                               "limit": key[0] == "limit"})
            groups[-1]["equations"].append(self.equation(i + 1, e.expr))
            groups[-1]["lines"] += _line_of(e.origin)
        for g in groups:
            if g["key"] == ("circle",):
                angles = ", ".join(f"${self.name(a.name)}$" for a in self.system.angles
                                   if any(e.kind == "circle" and sympy.Symbol(a.cos)
                                          in e.expr.free_symbols for e in self.phi))
                plural = "s" if "," in angles else ""
                g["heading"] = (f"Circles $c^2 + s^2 = 1$ of the angle{plural} {angles} "
                                f"({self.angle_sources()}, {_lines_text(g['lines'])}):")
            del g["key"], g["lines"]
        return groups

    def angle_sources(self) -> str:
        """Where the angles with a circle come from: angle statements, the mechanism."""
        kinds = {a.origin.kind for a in self.system.angles if not a.defined}
        words = []
        if kinds - {"mechanism"}:
            words.append(r"\texttt{angle} statements")
        if "mechanism" in kinds:
            words.append("the bodies and joints")
        return " and ".join(words)

    def phi_vector(self) -> Optional[list[str]]:
        """The rows of Phi for a column vector, or None when Phi is too big for one."""
        if not self.phi or len(self.phi) > VECTOR_ROWS:
            return None
        rows = [self.p.polynomial(e.expr) for e in self.phi]
        if max(width(r) for r in rows) > self.full - 16:
            return None
        return rows

    def phi_sources(self) -> list[str]:
        """Where the rows of the column vector come from, as text."""
        out = []
        runs: list[tuple[str, list[int], list[int]]] = []
        for i, e in enumerate(self.phi):
            what = {"kinematic": "kinematic", "circle": "circle"}.get(e.kind, "limit")
            if what == "kinematic" and e.origin.kind == "mechanism":
                what = tex_text(e.origin.description)
            if runs and runs[-1][0] == what:
                runs[-1][1].append(i + 1)
                runs[-1][2].extend(_line_of(e.origin))
            else:
                runs.append((what, [i + 1], _line_of(e.origin)))
        text = {"kinematic": r"the \texttt{eq} statements",
                "circle": r"the circles $c^2 + s^2 = 1$ of the "
                + ("angles of " if "bodies" in self.angle_sources() else "")
                + self.angle_sources(),
                "limit": r"the joint limits (below)"}
        for what, rows, lines in runs:
            r = f"row {rows[0]}" if len(rows) == 1 else f"rows {rows[0]}--{rows[-1]}"
            out.append(f"{r}: {text.get(what, what)}"
                       + (f", {_lines_text(lines)}" if lines else ""))
        return out

    # ------------------------------------------------------------ variables
    def variables(self) -> list[dict]:
        rank = self.system.rank
        wrt = set(rank.wrt) if rank else set()
        row_of = {n: r for n, r in rank.multipliers} if rank else {}
        out = []
        for v in self.system.variables:
            roles = []
            if v.name in self.system.outputs:
                roles.append("output")
            if v.name in self.system.inputs:
                roles.append("input")
            if v.kind == "multiplier":
                roles.append(f"for $\\Phi_{{{row_of[v.name] + 1}}}$" if v.name in row_of else "")
            elif rank is not None:
                roles.insert(0, "$u$" if v.name in wrt else "$z$")
            lo, hi = self.p.value(v.lo), self.p.value(v.hi)
            rng = f"$[{lo}, {hi}]$"
            if not (v.lo.is_Rational and v.hi.is_Rational):
                rng += f" $\\approx [{_sig(v.lo)}, {_sig(v.hi)}]$"
            if v.kind == "multiplier":
                source = ""
            else:
                source = _lines_text(_line_of(v.origin))
            out.append({"name": f"${self.name(v.name)}$",
                        "kind": tex_text(VARIABLE_KINDS.get(v.kind, v.kind)),
                        "role": ", ".join(r for r in roles if r) or "--",
                        "range": rng, "source": source.replace("line ", "")})
        return out

    def constants(self) -> list[dict]:
        out = []
        for c in self.system.constants:
            out.append({"name": f"${self.name(c.name)}$",
                        "source": source_text(c.source) if c.source else "",
                        "value": f"${self.p.value(c.value)}$",
                        "decimal": decimal(c.value) if c.value.is_Rational else _sig(c.value),
                        "line": _line_of(c.origin)[0] if _line_of(c.origin) else ""})
        return out

    # ------------------------------------------------------------ limits
    def limits(self) -> list[dict]:
        out = []
        for lim in self.system.limits:
            rows = [i for i, e in enumerate(self.phi) if e.origin == lim.origin
                    and e.kind in ("limit_def", "limit_slack")]
            lo, hi = self.p.value(lim.lo), self.p.value(lim.hi)
            if lim.kind == "distance":
                m, h = (lim.lo + lim.hi) / 2, (lim.hi - lim.lo) / 2
                quantity = self.name(lim.variable)
                method = (f"distance limit ${quantity} \\in [{lo}, {hi}]$: "
                          f"${quantity} = m + h\\,{self.name(lim.sin_name)}$, "
                          f"${self.name(lim.cos_name)}^2 + {self.name(lim.sin_name)}^2 = 1$ "
                          f"with $m = {self.p.value(sympy.nsimplify(m))}$, "
                          f"$h = {self.p.value(sympy.nsimplify(h))}$")
            else:
                quantity = self.angle_sum(lim.angle_terms, lim.shift)
                mu, alpha = (lim.lo + lim.hi) / 2, (lim.hi - lim.lo) / 2
                A, B = self.name(lim.cos_name), self.name(lim.sin_name)
                shifted = f"{quantity} - \\mu" if mu != 0 else quantity
                method = (f"angle limit $\\theta = {quantity} \\in [{lo}, {hi}]$: "
                          f"${A} = \\cos({shifted})$, ${A} = {B}^2 + \\cos\\alpha$ with "
                          + (f"$\\mu = {self.p.value(mu)}$, " if mu != 0 else "")
                          + f"$\\alpha = {self.p.value(alpha)}$")
            slack = [v for v in self.system.variables if v.origin == lim.origin]
            ranges = ", ".join(f"${self.name(v.name)} \\in [{self.p.value(v.lo)}, "
                               f"{self.p.value(v.hi)}]$" for v in slack)
            eliminated = [v for v, _ in self.system.eliminated
                          if v in (lim.variable, lim.cos_name)]
            out.append({"source": source_text(lim.origin.description),
                        "line": _lines_text(_line_of(lim.origin)),
                        "method": method,
                        "equations": [self.equation(i + 1, self.phi[i].expr) for i in rows],
                        "ranges": ranges,
                        "eliminated": latex_names(eliminated, self.tex) if eliminated else ""})
        return out

    def eliminated(self) -> list[dict]:
        out = []
        for name, value in self.system.eliminated:
            lim = next((l for l in self.system.limits if name in (l.variable, l.cos_name)), None)
            where = ""
            if lim is not None:
                where = source_text(lim.origin.description)
                out_line = _lines_text(_line_of(lim.origin))
            else:
                out_line = ""
            label = self.name(name)
            out.append({"where": where, "line": out_line,
                        "lines": self.p.lines(value, self.full - 10,
                                              first_budget=self.full - 12 - width(label)),
                        "label": label})
        return out

    # ------------------------------------------------------------ Jacobian
    def jacobian(self) -> Optional[dict]:
        rank = self.system.rank
        if rank is None:
            return None
        z = list(rank.z)
        z_syms = {sympy.Symbol(n) for n in z}
        entries = []  # per row: {name: derivative}
        for e in self.phi:
            d = partial_derivatives(self.system, e.expr, z_syms)
            entries.append({s.name: v for s, v in d.items()})
        nonzero = sum(len(r) for r in entries)
        texts = [{n: self.p.polynomial(v) for n, v in r.items()} for r in entries]
        widest = max((width(t) for r in texts for t in r.values()), default=0.0)
        info = {"rows": len(self.phi), "cols": len(z), "nonzero": nonzero,
                "blocks": None, "list": None}
        if len(self.phi) <= MATRIX_ROWS and len(z) <= MATRIX_COLS and widest <= MATRIX_ENTRY \
                and len(self.phi) * len(z) <= MATRIX_CELLS:
            heads = [self.name(n) for n in z]
            col_w = [max([width(heads[j])] + [width(texts[i].get(n, "0"))
                                                for i in range(len(self.phi))]) + 2.0
                     for j, n in enumerate(z)]
            blocks = _column_blocks(col_w, self.full - 6, BLOCK_COLS)
            info["blocks"] = [{"heads": [heads[j] for j in b],
                               "first": z[b[0]], "last": z[b[-1]],
                               "first_tex": heads[b[0]], "last_tex": heads[b[-1]],
                               "rows": [{"label": f"\\Phi_{{{i + 1}}}",
                                         "cells": [texts[i].get(z[j], "0") for j in b]}
                                        for i in range(len(self.phi))]} for b in blocks]
        else:
            rows = []
            for i, r in enumerate(texts):
                cells = [f"$\\partial_{{{self.name(n)}}} = {r[n]}$"
                         for n in z if n in r]
                rows.append({"number": i + 1, "cells": cells})
            info["list"] = rows
        return info

    def rank_equations(self) -> list[dict]:
        labels = []
        rows = []
        for k, e in enumerate(self.system.equations[self.n_phi:]):
            if e.kind == "section":
                continue  # listed on their own
            var = e.note[4:] if e.note.startswith("d/d ") else e.note
            labels.append(f"\\partial/\\partial {self.name(var)}\\colon\\quad"
                          if e.kind == "rank" else "")
            rows.append((self.n_phi + k + 1, e))
        widest = max((width(label) for label in labels), default=0.0)
        return [self.equation(number, e.expr, label, widest)
                for (number, e), label in zip(rows, labels)]


    def section_equations(self) -> list[dict]:
        """The sections, numbered as in the system, each with its statement and line."""
        out = []
        for number, e in self.sections:
            eq = self.equation(number, e.expr)
            eq["source"] = source_text(e.origin.description)
            eq["line"] = _lines_text(_line_of(e.origin))
            if e.origin.span is not None and e.origin.span.on_command_line:
                eq["line"] = r"given as \texttt{" + tex_text(e.origin.span.file) + "}"
            out.append(eq)
        return out

    # ------------------------------------------------------------ mechanism
    def end(self, a) -> str:
        """A joint's end: a named point, or body(x, y) in the body's frame."""
        if a.point:
            return r"\texttt{" + tex_text(a.point) + "}"
        return r"\texttt{" + tex_text(a.body) + "} " + self.coords(a.coords)

    def coords(self, coords) -> str:
        # each coordinate in its own math, so a narrow column may break after a comma
        return "(" + ", ".join(f"${self.p.polynomial(c)}$" for c in coords) + ")"

    def variable_list(self, names) -> str:
        return ", ".join(f"${self.name(n)}$" for n in names)

    def orientation(self, body: str) -> str:
        """A body's orientation: its variables, or how it follows from its parent's (a
        frame that turns from a fixed one has no variables of its own in space)."""
        mech = self.system.mechanism
        m = mech.model
        rot = mech.class_angles.get(body)
        if rot:
            angle = next((a for a in self.system.angles if a.cos == rot[0]), None)
            return self.variable_list(rot) + (
                f" (angle ${self.name(angle.name)}$)" if angle is not None else "")
        if m.body(body).translating:
            return "the ground's (translating)"
        edge = m.parent_edge(body)
        if edge is None:
            return "the ground's (fixed)"
        j = m.joint(edge.joint)
        if j.kind == "prismatic":
            parent = self.orientation(edge.parent) if edge.parent != "ground" \
                else "the ground's (fixed)"
            return parent if parent.startswith("the ground's") else \
                r"that of \texttt{" + tex_text(edge.parent) + "}"
        angles = mech.variables_of(j.name)
        return (r"turns through \texttt{" + tex_text(j.name) + r"} from \texttt{"
                + tex_text(edge.parent) + "}" + (f" (${self.name(angles[0])}$, "
                                                 f"${self.name(angles[1])}$)" if angles else ""))

    def mechanism(self) -> Optional[dict]:
        mech = self.system.mechanism
        if mech is None:
            return None
        m = mech.model
        tree = {e.joint: e for e in m.tree}
        bodies = []
        for b in m.bodies[1:]:
            orientation = self.orientation(b.name)
            edge = m.parent_edge(b.name)
            if edge is not None:
                origin = (r"through \texttt{" + tex_text(edge.joint) + r"} from \texttt{"
                          + tex_text(edge.parent) + "}")
            else:
                free = [v for axis in "xyz"[: m.dim]
                        for v in mech.variables_of(f"{b.name}.{axis}")]
                origin = "free: " + self.variable_list(free)
            kind = ", ".join(w for w, on in (("floating", m.is_floating(b.name)),
                                             ("translating", b.translating)) if on) or "moving"
            bodies.append({"name": r"\texttt{" + tex_text(b.name) + "}", "kind": kind,
                           "orientation": orientation, "origin": origin,
                           "line": str(b.span.line) if b.span else ""})
        points = []
        for p in m.points:
            names = [v for axis in "xyz"[: m.dim] for v in mech.variables_of(f"{p.name}.{axis}")]
            points.append({"name": r"\texttt{" + tex_text(p.name) + "}",
                           "body": r"\texttt{" + tex_text(p.anchor.body) + "}",
                           "coords": self.coords(p.anchor.coords),
                           "variables": self.variable_list(names) if names else "--",
                           "line": str(p.span.line)})
        joints = []
        for j in m.joints:
            options = []
            if j.along:
                options.append("along " + self.coords(j.along))
            if j.axis:
                options.append("axis " + self.coords(j.axis))
            if j.length is not None:
                options.append(f"length ${self.p.value(j.length)}$")
            if j.names is not None:
                options.append("as (" + self.variable_list(j.names) + ")")
            if j.normal:
                options.append("normal " + self.coords(j.normal))
            if j.corners:
                options.append("corners " + ", ".join(self.coords(c) for c in j.corners))
            q = mech.quantities.get(j.name)
            if j.kind == "patch":
                variables = self.variable_list(
                    [v.name for v in self.system.variables
                     if v.name in {f"{j.name}_{k}" for k in "uvwl"}])
            elif q is None:
                variables = "--"
            elif q.variables:
                variables = self.variable_list(q.variables)
            else:
                terms = [(str(a), int(q.expr.coeff(a))) for a in
                         sorted(q.expr.free_symbols, key=sympy.default_sort_key)]
                variables = f"none; angle ${self.angle_sum(terms, sympy.Integer(0))}$"
            edge = tree.get(j.name)
            graph = (r"tree: \texttt{" + tex_text(edge.parent) + r"} $\to$ \texttt{"
                     + tex_text(edge.child) + "}") if edge else "closes a loop"
            joints.append({"name": r"\texttt{" + tex_text(j.name) + "}, " + j.kind
                           + "".join(", " + o for o in options),
                           "ends": self.end(j.first) + " -- " + self.end(j.second),
                           "variables": variables, "graph": graph, "line": str(j.span.line)})
        angles = []
        for a in self.system.angles:
            what = tex_text(a.origin.description)
            angles.append(f"${self.name(a.name)}$: {what}"
                          + ("" if not a.defined else " (no circle: defined by equations)"))
        mobility, count = m.grubler()
        tree_text = ", ".join(r"\texttt{" + tex_text(e.joint) + "}" for e in m.tree) or "none"
        closures = ", ".join(r"\texttt{" + tex_text(c) + "}" for c in m.closures) or "none"
        return {"geometry": m.geometry, "bodies": bodies, "points": points, "joints": joints,
                "angles": angles, "tree": tree_text, "closures": closures,
                "n_closures": len(m.closures),
                "grubler": tex_text(count).replace("×", r"$\times$"), "mobility": mobility}


def _capitalized(text: str) -> str:
    return text[:1].upper() + text[1:]


_KIND_PLURALS = {
    "kinematic": ("kinematic equation", "kinematic equations"),
    "circle": ("angle circle", "angle circles"),
    "limit_def": ("definition of a limited quantity", "definitions of limited quantities"),
    "limit_slack": ("slack equation of a limit", "slack equations of limits"),
    "rank": ("rank condition", "rank conditions"),
    "norm": ("normalization", "normalizations"),
    "aux": ("auxiliary product", "auxiliary products"),
    "section": ("section", "sections"),
}


def render(system: System, options: TargetOptions) -> str:
    r = _Report(system, options)
    rank = system.rank
    vector = r.phi_vector()
    source = options.source_name or os.path.basename(system.file or "")
    kinds: dict[str, int] = {}
    for e in system.equations:
        label = _KIND_PLURALS.get(e.kind, (e.kind, e.kind))
        kinds[label] = kinds.get(label, 0) + 1
    counts = {
        "equations": system.n_equations,
        "variables": system.n_variables,
        "dimension": system.expected_dimension,
        "n_phi": r.n_phi,
        "kinds": ", ".join(f"{n} {tex_text(k[0] if n == 1 else k[1])}" for k, n in kinds.items()),
        "q": latex_names([v.name for v in system.variables if v.kind != "multiplier"], r.tex),
        "nq": sum(1 for v in system.variables if v.kind != "multiplier"),
        "n_sections": len(r.sections),
    }
    if rank is not None:
        counts.update({
            "wrt": latex_names(rank.wrt, r.tex), "nu": len(rank.wrt),
            "z": latex_names(rank.z, r.tex), "nz": len(rank.z),
            "n_mult": len(rank.multipliers),
            "without": ", ".join(str(i + 1) for i in rank.rows_without_multiplier),
            "n_rank": sum(1 for e in system.equations if e.kind == "rank"),
            "dimension_before": rank.expected_dimension,
            "n_norm": sum(1 for e in system.equations if e.kind == "norm"),
            "first_mult": r.name(rank.multipliers[0][0]) if rank.multipliers else "",
        })
    return render_template(
        "latex.tex.j2",
        version=__version__,
        fragment=options.fragment,
        title=tex_text(system.name),
        source=tex_text(source),
        wrt_line=f"line {system.wrt_span.line}" if system.wrt_span is not None else "",
        outputs=latex_names(system.outputs, r.tex) if system.outputs else "",
        inputs=latex_names(system.inputs, r.tex) if system.inputs else "",
        counts=counts,
        rank=rank,
        variables=r.variables(),
        name_width=_name_column([system_names(system)[v.name] for v in system.variables]),
        constants=r.constants(),
        phi_vector=vector,
        phi_sources=r.phi_sources() if vector is not None else [],
        phi_groups=r.phi_groups(),
        limits=r.limits(),
        eliminated=r.eliminated(),
        jacobian=r.jacobian(),
        rank_equations=r.rank_equations(),
        section_equations=r.section_equations(),
        mechanism=r.mechanism(),
        section="subsection" if options.fragment else "section",
    )


TARGET = Target("latex", "a LaTeX report of the system (--fragment: a body to \\input)", ".tex",
                render)
