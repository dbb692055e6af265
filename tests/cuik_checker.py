"""A strict, independent checker of the .cuik format (docs/cuik.md).

Written from the spec alone: it does not import mbsl, so a bug in the
compiler's printer cannot hide in the checker too. It is stricter than the
CUIK reader where the spec leaves room (equations must be plain monomial
sums: no SIN/COS items; every section must be one the spec lists).

    problems = check(text)          # [] when the file conforms
    cuik = parse(text)              # CuikFile: constants, variables, equations

Each problem carries the line it was found on. With ``simulate=True`` (the
default) the checker also imitates the solver's simplifier: it substitutes
the variables an equation ``a*v + c = 0`` or ``a*v + b*u + c = 0`` fixes
(and variables with a zero-width range) and re-checks the single-monomial
rule on what remains, since the solver aborts in that case too.

Run as a script to check files: ``python tests/cuik_checker.py FILE...``.
"""

from __future__ import annotations

import math
import re
import sys
from dataclasses import dataclass, field
from fractions import Fraction

KEYWORDS = frozenset(
    "PI INF MIN DEPTH FIRST BREADTH SIN COS TAN COT ASIN ACOS ATAN ATAN2 EXP PWP SQRT ABS DIFF "
    "PARAMETER PRINT TR TX TY TZ TV PA RX RY RZ DRX DRY DRZ DPA_U DPA_V DDRX DDRY DDRZ DDPA_UU "
    "DDPA_UV DDPA_VV ID ZE".split())
MAX_IDENTIFIER = 100
VAR_SECTIONS = ("SYSTEM VARS", "SECONDARY VARS", "DUMMY VARS", "CARTESIAN VARS")
EQ_SECTIONS = ("SYSTEM EQS", "COORD EQS", "DUMMY EQS")
SECTIONS = ("CONSTANTS",) + VAR_SECTIONS + EQ_SECTIONS + ("SEARCH",)
#: rank of a section in the fixed order; the variable blocks share one rank
ORDER = {"CONSTANTS": 0, **{s: 1 for s in VAR_SECTIONS}, "SYSTEM EQS": 2, "COORD EQS": 3,
         "DUMMY EQS": 4, "SEARCH": 5}


@dataclass(frozen=True)
class Problem:
    line: int
    message: str

    def __str__(self) -> str:
        return f"line {self.line}: {self.message}"


class Refused(Exception):
    def __init__(self, line: int, message: str):
        super().__init__(message)
        self.line = line
        self.message = message


# ------------------------------------------------------------------ tokens
@dataclass(frozen=True)
class Tok:
    kind: str  # "id", "num", "op", "header", "bad"
    text: str
    line: int


_TOKEN = re.compile(r"""
    (?P<ws>[ \t\r\f\v]+)
  | (?P<nl>\n)
  | (?P<lcomment>(?:%|\#|//)[^\n]*)
  | (?P<bcomment>/\*.*?\*/)
  | (?P<unterminated>/\*)
  | (?P<header>\[[A-Za-z_ \t]*\])
  | (?P<num>(?:\d+(?:\.\d+)?|\.\d+)(?:[eE][+-]?\d+)?)
  | (?P<id>[A-Za-z_][A-Za-z0-9_]*)
  | (?P<op>:=|<=|>=|==|!=|[-+*/^(),;:~?<>=\[\]])
  | (?P<other>.)
""", re.VERBOSE | re.DOTALL)


def _header_name(text: str):
    """The canonical section name of a bracketed header, or None if not an allowed one."""
    inner = text[1:-1]
    for name in SECTIONS:
        if inner.upper() == name:
            return name
    return None


def tokenize(text: str, problems: list[Problem]) -> list[Tok]:
    for i, line in enumerate(text.split("\n"), 1):
        for ch in "{}|":
            if ch in line:
                problems.append(Problem(i, f"the character '{ch}' is refused anywhere "
                                           "(comments too)"))
    out: list[Tok] = []
    line = 1
    pos = 0
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        kind = m.lastgroup
        value = m.group()
        start_line = line
        line += value.count("\n")
        pos = m.end()
        if kind in ("ws", "nl", "lcomment", "bcomment"):
            continue
        if kind == "unterminated":
            problems.append(Problem(start_line, "unterminated '/*' comment"))
            break
        if kind == "num":
            nxt = text[pos:pos + 1]
            if nxt == "." or nxt.isalpha() or nxt == "_":
                problems.append(Problem(start_line, f"malformed number '{value}{nxt}' "
                                                    "(no trailing dot, no letter after a number)"))
                out.append(Tok("bad", value, start_line))
                continue
        if kind == "id":
            if value.startswith("_"):
                problems.append(Problem(start_line, f"identifier '{value}' starts with '_'"))
            elif len(value) > MAX_IDENTIFIER:
                problems.append(Problem(start_line, f"identifier '{value[:20]}...' is longer than "
                                                    f"{MAX_IDENTIFIER} characters"))
        if kind == "other":
            problems.append(Problem(start_line, f"unexpected character {value!r}"))
            out.append(Tok("bad", value, start_line))
            continue
        out.append(Tok(kind, value, start_line))
    return out


# ------------------------------------------------------------ polynomials
# A polynomial is {monomial: coefficient}; a monomial a sorted tuple of (variable, power).

def _mono_mul(a: tuple, b: tuple) -> tuple:
    d = dict(a)
    for v, p in b:
        d[v] = d.get(v, 0) + p
    return tuple(sorted((v, p) for v, p in d.items() if p))


def poly_add(a: dict, b: dict, scale=1) -> dict:
    out = dict(a)
    for m, c in b.items():
        out[m] = out.get(m, 0) + scale * c
    return out


def poly_mul(a: dict, b: dict) -> dict:
    out: dict = {}
    for ma, ca in a.items():
        for mb, cb in b.items():
            m = _mono_mul(ma, mb)
            out[m] = out.get(m, 0) + ca * cb
    return out


def poly_clean(a: dict) -> dict:
    """Without the monomials whose coefficients cancel (exactly: coefficients are Fractions)."""
    return {m: c for m, c in a.items() if c != 0}


def substitute(poly: dict, var: str, value: dict) -> dict:
    """poly with var replaced by the polynomial value."""
    out: dict = {}
    powers = {0: {(): Fraction(1)}}
    for m, c in poly.items():
        p = dict(m).get(var, 0)
        rest = tuple((v, q) for v, q in m if v != var)
        if p not in powers:
            k = max(powers)
            while k < p:
                powers[k + 1] = poly_mul(powers[k], value)
                k += 1
        out = poly_add(out, poly_mul({rest: c}, powers[p]))
    return poly_clean(out)


def is_single_bad_monomial(poly: dict) -> bool:
    """The solver's abort case: one monomial with variables, 2+ distinct ones, degree >= 3."""
    var_monos = [m for m in poly_clean(poly) if m]
    if len(var_monos) != 1:
        return False
    (m,) = var_monos
    plain = [p for v, p in m if "(" not in v]  # SIN(ts) is an item, not a variable
    return len(plain) >= 2 and sum(plain) >= 3


def poly_text(poly: dict) -> str:
    parts = []
    for m, c in sorted(poly.items()):
        body = "*".join(v + (f"^{p}" if p > 1 else "") for v, p in m)
        parts.append(f"{float(c):+.6g}" + ("*" + body if body else ""))
    return " ".join(parts) or "0"


# ------------------------------------------------------------- the model
@dataclass
class Variable:
    name: str
    lo: float
    hi: float
    section: str
    line: int


@dataclass
class Equation:
    poly: dict  # lhs - rhs, constants substituted; exact Fraction coefficients
    relation: str  # "=", "<=", ">="
    section: str
    line: int
    text: str = ""


@dataclass
class CuikFile:
    constants: dict = field(default_factory=dict)  # name -> float, in order
    variables: list = field(default_factory=list)  # [Variable]
    equations: list = field(default_factory=list)  # [Equation]
    sections: list = field(default_factory=list)  # [(name, line)]

    def variable(self, name: str) -> Variable:
        return next(v for v in self.variables if v.name == name)


# ---------------------------------------------------------------- parser
#: Functions that may stand as an item of a monomial (cuik-format, Equations).
ITEM_FUNCTIONS = ("SIN", "COS", "TAN", "EXP")
_FUNCS = {"SIN": math.sin, "COS": math.cos, "TAN": math.tan, "COT": lambda x: 1 / math.tan(x),
          "ASIN": math.asin, "ACOS": math.acos, "ATAN": math.atan, "EXP": math.exp,
          "SQRT": math.sqrt, "ABS": abs}


class _Parser:
    def __init__(self, toks: list[Tok], problems: list[Problem], simulate: bool):
        self.toks = toks
        self.i = 0
        self.problems = problems
        self.simulate = simulate
        self.file = CuikFile()

    # ------------------------------------------------------------ helpers
    def peek(self, k: int = 0):
        j = self.i + k
        return self.toks[j] if j < len(self.toks) else None

    def line(self) -> int:
        t = self.peek()
        if t is not None:
            return t.line
        return self.toks[-1].line if self.toks else 1

    def take(self) -> Tok:
        t = self.peek()
        if t is None:
            raise Refused(self.line(), "unexpected end of file")
        self.i += 1
        return t

    def expect(self, text: str, what: str = "") -> Tok:
        t = self.peek()
        if t is None or t.kind != "op" or t.text != text:
            got = "end of file" if t is None else f"'{t.text}'"
            raise Refused(self.line(), f"expected '{text}'{what}, got {got}")
        return self.take()

    def at_op(self, *texts) -> bool:
        t = self.peek()
        return t is not None and t.kind == "op" and t.text in texts

    def skip_to(self, stop: tuple) -> None:
        """Error recovery: skip past the next token in stop (or to the next header)."""
        while self.peek() is not None and self.peek().kind != "header":
            t = self.take()
            if t.kind == "op" and t.text in stop:
                return

    def declared(self, name: str) -> bool:
        return name in self.file.constants or any(v.name == name for v in self.file.variables)

    def check_new_name(self, tok: Tok) -> None:
        if tok.kind != "id":
            raise Refused(tok.line, f"expected a name, got '{tok.text}'")
        if tok.text.upper() in KEYWORDS:
            raise Refused(tok.line, f"'{tok.text}' is a CUIK keyword (keywords are "
                                    "case-insensitive) and cannot be a name")
        if self.declared(tok.text):
            raise Refused(tok.line, f"'{tok.text}' is declared twice")

    # -------------------------------------------------------- the file
    def run(self) -> CuikFile:
        section = None
        last_rank = -1
        seen: set = set()
        while self.peek() is not None:
            t = self.peek()
            if t.kind == "header":
                self.take()
                name = _header_name(t.text)
                if name is None:
                    self.problems.append(Problem(t.line, f"unknown or malformed section header "
                                                         f"{t.text} (literal, one space)"))
                    section = "?"
                    continue
                rank = ORDER[name]
                if rank < last_rank or (rank == last_rank and name in seen and rank != 1):
                    self.problems.append(Problem(t.line, f"section [{name}] out of order (order: "
                                                         "CONSTANTS, variable blocks, SYSTEM EQS, "
                                                         "COORD EQS, DUMMY EQS, SEARCH)"))
                if name == "CONSTANTS" and "CONSTANTS" in seen:
                    self.problems.append(Problem(t.line, "[CONSTANTS] appears twice"))
                seen.add(name)
                last_rank = max(last_rank, rank)
                section = name
                self.file.sections.append((name, t.line))
                continue
            try:
                if section is None:
                    raise Refused(t.line, f"'{t.text}' before the first section header")
                if section == "?":
                    self.take()
                elif section == "CONSTANTS":
                    self.constant()
                elif section in VAR_SECTIONS:
                    self.range_line(section)
                elif section in EQ_SECTIONS:
                    self.equation(section)
                else:
                    self.search()
            except Refused as exc:
                self.problems.append(Problem(exc.line, exc.message))
                self.skip_to((";",) if section in EQ_SECTIONS else ("]",)
                             if section in VAR_SECTIONS else ())
                if section == "CONSTANTS":
                    # resynchronise on the next 'name :='
                    while self.peek() is not None and self.peek().kind != "header" and not (
                            self.peek().kind == "id" and self.peek(1) is not None
                            and self.peek(1).text == ":="):
                        self.take()
        names = [s for s, _ in self.file.sections]
        if "SYSTEM VARS" not in names:
            self.problems.append(Problem(1, "no [SYSTEM VARS] section"))
        if "SYSTEM EQS" not in names:
            self.problems.append(Problem(1, "no [SYSTEM EQS] section"))
        return self.file

    # ------------------------------------------------------ constants
    def constant(self) -> None:
        name = self.take()
        self.check_new_name(name)
        self.expect(":=", f" after the constant '{name.text}'")
        value = self.cexpr()
        if self.at_op(";"):
            raise Refused(self.line(), "a ';' after a constant definition is a syntax error")
        self.file.constants[name.text] = value

    # ---------------------------------------------------------- ranges
    def range_line(self, section: str) -> None:
        name = self.take()
        self.check_new_name(name)
        if not self.at_op(":", "~"):
            raise Refused(self.line(), f"expected ':' and a range after the variable '{name.text}'")
        self.take()
        self.expect("[")
        lo = self.cexpr()
        self.expect(",", " between the bounds")
        hi = self.cexpr()
        self.expect("]")
        if not lo <= hi:
            raise Refused(name.line, f"empty range for '{name.text}': {lo!r} > {hi!r}")
        self.file.variables.append(Variable(name.text, lo, hi, section, name.line))

    # ------------------------------------------- constant expressions
    def cexpr(self) -> float:
        try:
            return self._ternary()
        except (ValueError, ZeroDivisionError, OverflowError) as exc:
            raise Refused(self.line(), f"constant expression cannot be evaluated: {exc}")

    def _ternary(self) -> float:
        c = self._comparison()
        if self.at_op("?"):
            self.take()
            a = self._ternary()
            self.expect(":", " in '(c ? a : b)'")
            b = self._ternary()
            return a if c else b
        return c

    def _comparison(self) -> float:
        a = self._sum()
        while self.at_op("<", ">", "<=", ">=", "=="):
            op = self.take().text
            b = self._sum()
            a = float({"<": a < b, ">": a > b, "<=": a <= b, ">=": a >= b, "==": a == b}[op])
        return a

    def _sum(self) -> float:
        a = self._product()
        while self.at_op("+", "-"):
            op = self.take().text
            b = self._product()
            a = a + b if op == "+" else a - b
        return a

    def _product(self) -> float:
        a = self._unary()
        while self.at_op("*", "/"):
            op = self.take().text
            b = self._unary()
            a = a * b if op == "*" else a / b
        return a

    def _unary(self) -> float:
        if self.at_op("+", "-"):
            op = self.take().text
            v = self._unary()
            return -v if op == "-" else v
        return self._power()

    def _power(self) -> float:
        base = self._atom()
        if self.at_op("^"):
            self.take()
            return base ** self._unary()
        return base

    def _atom(self) -> float:
        t = self.take()
        if t.kind == "num":
            return float(t.text)
        if t.kind == "op" and t.text == "(":
            v = self._ternary()
            self.expect(")")
            return v
        if t.kind == "id":
            up = t.text.upper()
            if up == "PI":
                return math.pi
            if up == "INF":
                return math.inf
            if up == "ATAN2":
                self.expect("(")
                a = self._ternary()
                self.expect(",")
                b = self._ternary()
                self.expect(")")
                return math.atan2(a, b)
            if up in _FUNCS:
                self.expect("(", f" after {t.text}")
                a = self._ternary()
                self.expect(")")
                return float(_FUNCS[up](a))
            if t.text in self.file.constants:
                return self.file.constants[t.text]
            if any(v.name == t.text for v in self.file.variables):
                raise Refused(t.line, f"a constant expression refers to the variable '{t.text}'")
            raise Refused(t.line, f"undeclared name '{t.text}' in a constant expression")
        raise Refused(t.line, f"unexpected '{t.text}' in a constant expression")

    # ------------------------------------------------------- equations
    def equation(self, section: str) -> None:
        start = self.line()
        first = self.i
        lhs = self.monomials()
        t = self.peek()
        if t is None or t.kind != "op" or t.text not in ("=", "<=", ">="):
            got = "end of file" if t is None else f"'{t.text}'"
            raise Refused(self.line(), f"expected '=', '<=' or '>=' after the monomials, got {got}")
        rel = self.take().text
        rhs = self.monomials()
        if not self.at_op(";"):
            t = self.peek()
            got = "end of file" if t is None else f"'{t.text}'"
            raise Refused(start, f"expected ';' at the end of the equation, got {got}")
        self.take()
        text = " ".join(tok.text for tok in self.toks[first:self.i])
        poly = poly_clean(poly_add(lhs, rhs, -1))
        eq = Equation(poly, rel, section, start, text)
        if not any(m for m in poly):
            self.problems.append(Problem(start, "an equation with only constants (the reader "
                                                "drops it silently)"))
            return
        if is_single_bad_monomial(poly):
            self.problems.append(Problem(start, "a single monomial with two or more variables and "
                                                "degree >= 3 (the solver aborts: 'Three variables "
                                                "in a single monomial?')"))
        self.file.equations.append(eq)

    def monomials(self) -> dict:
        poly: dict = {}
        sign = 1
        if self.at_op("+", "-"):
            sign = -1 if self.take().text == "-" else 1
        while True:
            coeff, mono = self.monomial()
            poly = poly_add(poly, {mono: sign * coeff})
            if not self.at_op("+", "-"):
                return poly
            sign = -1 if self.take().text == "-" else 1
            if self.at_op("+", "-"):
                raise Refused(self.line(), "two signs in a row ('- -'): fold signs into the "
                                           "coefficient")

    def monomial(self) -> tuple[Fraction, tuple]:
        coeff = Fraction(1)
        mono: tuple = ()
        while True:
            c, m = self.item()
            coeff *= c
            mono = _mono_mul(mono, m)
            if not self.at_op("*"):
                break
            self.take()
            if self.at_op("+", "-"):
                raise Refused(self.line(), "a sign after '*' ('x*-2'): fold signs into the "
                                           "coefficient")
        if self.at_op("/"):
            raise Refused(self.line(), "division inside an equation")
        if self.at_op("("):
            raise Refused(self.line(), "parentheses inside an equation")
        return coeff, mono

    def item(self) -> tuple[Fraction, tuple]:
        t = self.take()
        if t.kind == "num":
            value, mono = Fraction(t.text), ()
        elif t.kind == "id":
            up = t.text.upper()
            if up == "PI":
                value, mono = Fraction(math.pi), ()
            elif up in ITEM_FUNCTIONS:
                # SIN/COS/TAN/EXP of a variable is an item; of a constant expression, a number
                self.expect("(", f" after {t.text}")
                a, b = self.peek(), self.peek(1)
                if a is not None and a.kind == "id" and b is not None and b.text == ")" and \
                        any(v.name == a.text for v in self.file.variables):
                    self.take()
                    value, mono = Fraction(1), ((f"{up}({a.text})", 1),)
                else:
                    value, mono = Fraction(_FUNCS[up](self._ternary())), ()
                self.expect(")")
            elif up in KEYWORDS:
                raise Refused(t.line, f"'{t.text}' is not allowed in an equation here (only "
                                      "numbers, constants, variables and PI)")
            elif t.text in self.file.constants:
                c = self.file.constants[t.text]
                if not math.isfinite(c):
                    raise Refused(t.line, f"the constant '{t.text}' is {c} in an equation")
                value, mono = Fraction(c), ()
            elif any(v.name == t.text for v in self.file.variables):
                value, mono = Fraction(1), ((t.text, 1),)
            else:
                raise Refused(t.line, f"undeclared name '{t.text}' in an equation")
        elif t.kind == "op" and t.text == "(":
            raise Refused(t.line, "parentheses inside an equation")
        else:
            raise Refused(t.line, f"expected a number or a name, got '{t.text}'")
        if self.at_op("^"):
            self.take()
            e = self.peek()
            if e is None or e.kind != "num" or not e.text.isdigit():
                got = "end of file" if e is None else f"'{e.text}'"
                raise Refused(self.line(), f"an exponent must be a non-negative integer literal, "
                                           f"got {got}")
            self.take()
            n = int(e.text)
            value = value ** n
            mono = tuple((v, p * n) for v, p in mono if p * n)
            if self.at_op("^"):
                raise Refused(self.line(), "a power of a power ('x^2^3')")
        return value, mono

    def search(self) -> None:
        t = self.take()
        up = t.text.upper() if t.kind == "id" else ""
        if up in ("DEPTH", "BREADTH"):
            n = self.take()
            if n.kind != "id" or n.text.upper() != "FIRST":
                raise Refused(n.line, f"expected FIRST after {t.text}")
        elif up == "MIN":
            self.monomials()
            if self.at_op(";"):
                self.take()
        else:
            raise Refused(t.line, "[SEARCH] holds DEPTH FIRST, BREADTH FIRST or MIN polynomial")


# ----------------------------------------------------- the simplifier
def simulate_simplifier(cuik: CuikFile, problems: list[Problem] | None = None) -> list[Problem]:
    """Imitate the solver's substitutions and re-check the single-monomial rule.

    Variables fixed by a zero-width range, or by an equation ``a*v + c = 0``
    or ``a*v + b*u + c = 0``, are replaced by their value everywhere (a
    non-SYSTEM variable is eliminated first, as the solver prefers); an
    equation that becomes a bad single monomial is a problem, located at its
    line, with the substitutions that led to it.
    """
    problems = [] if problems is None else problems
    kind = {v.name: v.section for v in cuik.variables}
    eqs = [[e.poly, e.relation, e.line] for e in cuik.equations]
    done: list[str] = []
    for v in cuik.variables:
        if v.lo == v.hi:
            for e in eqs:
                e[0] = substitute(e[0], v.name, {(): Fraction(v.lo)})
            done.append(f"{v.name} = {v.lo:g} (range)")
    reported = set()

    def recheck():
        for e in eqs:
            if is_single_bad_monomial(e[0]) and e[2] not in reported:
                reported.add(e[2])
                problems.append(Problem(e[2], "after the solver's substitutions ("
                                        + "; ".join(done) + ") the equation becomes the single "
                                        f"monomial {poly_text(e[0])} (the solver aborts)"))

    already = [e.line for e in cuik.equations if is_single_bad_monomial(e.poly)]
    reported.update(already)
    recheck()
    while True:
        pick = None
        for k, (poly, rel, line) in enumerate(eqs):
            if rel != "=" or any(sum(p for _, p in m) > 1 for m in poly):
                continue
            vs = [m[0][0] for m in poly if m]
            if len(vs) not in (1, 2) or any("(" in n for n in vs):
                continue
            order = sorted(vs, key=lambda n: (kind[n] == "SYSTEM VARS", vs.index(n)))
            v = order[0]
            a = poly[((v, 1),)]
            value = {m: -c / a for m, c in poly.items() if m != ((v, 1),)} or {(): Fraction(0)}
            pick = (k, v, value)
            break
        if pick is None:
            break
        k, v, value = pick
        del eqs[k]
        done.append(f"{v} = {poly_text(value)}")
        for e in eqs:
            e[0] = substitute(e[0], v, value)
        recheck()
    return problems


# ------------------------------------------------------------- the API
def parse(text: str, simulate: bool = False) -> tuple[CuikFile, list[Problem]]:
    problems: list[Problem] = []
    toks = tokenize(text, problems)
    cuik = _Parser(toks, problems, simulate).run()
    if simulate:
        simulate_simplifier(cuik, problems)
    problems.sort(key=lambda p: p.line)
    return cuik, problems


def check(text: str, simulate: bool = True) -> list[Problem]:
    """The located problems of a .cuik text; [] when it conforms."""
    return parse(text, simulate)[1]


def main(argv: list[str]) -> int:
    bad = 0
    for path in argv:
        with open(path, encoding="utf-8") as f:
            for p in check(f.read()):
                print(f"{path}:{p}")
                bad += 1
    return 1 if bad else 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main(sys.argv[1:]))
