"""Algebra shared by the passes and the targets (SymPy does the work)."""

from __future__ import annotations

from typing import Iterable, Mapping, Optional, Sequence

import mpmath
import sympy

Pair = tuple[sympy.Expr, sympy.Expr]  # (real part, imaginary part)


def _is_plain_factor(f: sympy.Expr) -> bool:
    """A factor that ``sympy.expand`` leaves as it is: a number, a symbol,
    ``symbol**k`` (k a positive integer), a radical ``m**r`` of a positive
    integer (0 < r < 1), or pi/E."""
    if f.is_Symbol or f.is_Number or f.is_NumberSymbol:
        return True
    if f.is_Pow:
        base, exp = f.args
        if base.is_Symbol:
            return exp.is_Integer and exp.p > 0
        return (base.is_Integer and base.p > 0 and exp.is_Rational and not exp.is_Integer
                and 0 < exp.p < exp.q)
    return False


def is_expanded(expr: sympy.Expr) -> bool:
    """Whether expr is already a sum of products of plain factors, which
    ``sympy.expand`` returns unchanged. Conservative: False means "maybe not"."""
    for term in sympy.Add.make_args(expr):
        if term.is_Mul:
            if not all(_is_plain_factor(f) for f in term.args):
                return False
        elif not _is_plain_factor(term):
            return False
    return True


def expand(expr: sympy.Expr) -> sympy.Expr:
    """``sympy.expand(expr)``, skipping the (costly) call when expr is already expanded.

    The passes hand over expanded equations and the targets expand them again
    to be safe; on a large system those no-op calls were a good part of the
    compile time.
    """
    return expr if is_expanded(expr) else sympy.expand(expr)


def _mul(a: Pair, b: Pair) -> Pair:
    return (expand(a[0] * b[0] - a[1] * b[1]), expand(a[0] * b[1] + a[1] * b[0]))


def unit_power(c: sympy.Expr, s: sympy.Expr, n: int) -> Pair:
    """(cos nθ, sin nθ) as polynomials in c = cos θ, s = sin θ (c² + s² = 1 assumed)."""
    base = (c, s) if n >= 0 else (c, -s)
    result: Pair = (sympy.Integer(1), sympy.Integer(0))
    for _ in range(abs(n)):
        result = _mul(result, base)
    return result


def cos_sin_of_combination(terms: Sequence[tuple[sympy.Expr, sympy.Expr, int]],
                           shift: sympy.Expr) -> Pair:
    """cos and sin of Σ nᵢθᵢ + shift, as polynomials in the cᵢ, sᵢ.

    ``terms`` holds (cᵢ, sᵢ, nᵢ); the sum and multiple-angle identities are
    applied through (c + i s)ⁿ, kept as pairs of real polynomials.
    """
    result: Pair = (sympy.cos(shift), sympy.sin(shift))
    for c, s, n in terms:
        result = _mul(result, unit_power(c, s, n))
    return result


def linear_combination(expr: sympy.Expr, angles: Iterable[sympy.Symbol]):
    """Split Σ nᵢθᵢ + k into ({θᵢ: nᵢ}, k), nᵢ as SymPy expressions.

    The caller has made sure that expr is linear in the angles.
    """
    expr = sympy.expand(expr)
    coeffs = {}
    rest = expr
    for a in angles:
        if expr.has(a):
            n = expr.coeff(a)
            coeffs[a] = n
            rest = rest - n * a
    return coeffs, sympy.expand(rest)


def is_zero_value(value: sympy.Expr) -> bool:
    """Whether an exact constant is zero (numerically, when SymPy cannot decide)."""
    z = value.is_zero
    if z is not None:
        return bool(z)
    v = sympy.N(value, 50)
    return v == 0 or abs(complex(v)) < 1e-40


def real_value(value: sympy.Expr):
    """The value as a Python float when it is real and finite, else None."""
    try:
        v = complex(sympy.N(value, 30))
    except (TypeError, ValueError):
        return None
    if v != v or abs(v) == float("inf") or abs(v.imag) > 1e-12 * max(1.0, abs(v.real)):
        return None
    return v.real


MAX_MAGNITUDE = 1e300  # constants beyond this, or non-zero below its inverse, are an error
MAX_EXACT_DIGITS = 1000  # the digits of an exact power's numerator or denominator


def _mp(value: sympy.Expr):
    """The value as an mpmath real (exponent unbounded: no overflow), or None."""
    try:
        v = sympy.N(value, 30)
    except (TypeError, ValueError):
        return None
    return mpmath.mpf(v) if v.is_Float else None


def power_size(base: sympy.Expr, exponent: sympy.Expr) -> Optional[str]:
    """Why the constant base**exponent must not be computed, or None.

    "too large (beyond 1e300)" or "too small (below 1e-300)" when its magnitude leaves
    the range; "too long to compute exactly (...)" when the base is a fraction and the
    exact power would have more than MAX_EXACT_DIGITS digits. Decided from logarithms,
    before SymPy computes anything: it would work 10^(10^300) out digit by digit.
    None also when the sizes cannot be told (a complex value: checked afterwards)."""
    b, e = _mp(base), _mp(exponent)
    if b is None or e is None or b == 0:
        return None
    size = e * mpmath.log10(abs(b))
    if size > mpmath.log10(MAX_MAGNITUDE):
        return "too large (beyond 1e300)"
    if size < -mpmath.log10(MAX_MAGNITUDE):
        return "too small (below 1e-300)"
    if base.is_Rational and not base.is_Integer:
        digits = abs(e) * mpmath.log10(max(abs(base.p), base.q))
        if digits > MAX_EXACT_DIGITS:
            return (f"too long to compute exactly (about {int(digits) + 1} digits; at most "
                    f"{MAX_EXACT_DIGITS})")
    return None


def is_integer_value(value: sympy.Expr):
    """The integer a constant equals, or None."""
    if value.is_Integer:
        return int(value)
    f = real_value(value)
    if f is None or abs(f - round(f)) > 1e-12:
        return None
    if is_zero_value(value - round(f)):
        return int(round(f))
    return None


def split_term(term: sympy.Expr, variables: frozenset) -> tuple[sympy.Expr, dict]:
    """A product term -> (coefficient, {variable: power}).

    The coefficient holds numbers and constant symbols; the monomial the
    variables (SymPy symbols in ``variables``) with positive integer powers.
    """
    coeff_factors = []
    monomial: dict = {}
    for factor in sympy.Mul.make_args(term):
        base, exp = factor.as_base_exp()
        if base in variables:
            monomial[base] = monomial.get(base, 0) + int(exp)
        else:
            coeff_factors.append(factor)
    return sympy.Mul(*coeff_factors), monomial


def terms(expr: sympy.Expr, variables: frozenset) -> list[tuple[sympy.Expr, dict]]:
    """The expanded expression as a list of (coefficient, monomial) terms."""
    return [split_term(t, variables) for t in sympy.Add.make_args(expand(expr))
            if t != 0]


def diff_term(term: sympy.Expr, sym: sympy.Symbol) -> sympy.Expr:
    """∂term/∂sym for one term of a sum (a product of factors).

    When sym occurs in exactly one factor, as ``sym**p`` with a positive
    integer p (the case of every polynomial term), the derivative is written
    down directly, ``p * sym**(p-1) * (the other factors)``, which is the
    expression ``term.diff(sym)`` builds, without SymPy's general derivative
    machinery; any other term goes to ``term.diff(sym)``.
    """
    factors = sympy.Mul.make_args(term)
    others = []
    power = None
    for f in factors:
        if f is sym or f == sym:
            if power is not None:
                return term.diff(sym)
            power = 1
        elif f.is_Pow and f.base == sym and f.exp.is_Integer and f.exp > 0:
            if power is not None:
                return term.diff(sym)
            power = int(f.exp)
        elif f.is_Number or not f.has(sym):
            others.append(f)
        else:
            return term.diff(sym)
    if power is None:
        return sympy.Integer(0)
    if power == 1:
        return sympy.Mul(*others)
    return sympy.Mul(sympy.Integer(power), sympy.Pow(sym, power - 1), *others)


def substitute_constants(expr: sympy.Expr, values: Mapping) -> sympy.Expr:
    return expr.xreplace(dict(values)) if values else expr


def number_text(v: sympy.Expr) -> str:
    """A constant for a message: as written by SymPy, with its decimal value when that helps."""
    f = real_value(v)
    s = sympy.sstr(v)
    if f is None or s == repr(f) or len(s) < 8 and v.is_Rational:
        return s
    return f"{s} = {f:.6g}"


def reduce_unit_norms(expr: sympy.Expr, pairs: Sequence[tuple[sympy.Symbol, sympy.Symbol]],
                      constants: Mapping) -> sympy.Expr:
    """``expr`` with c² + s² taken as 1 where it appears whole.

    ``pairs`` are (cos, sin) variables with c² + s² = 1 in the ideal of Φ. A term
    k·m·c² with its partner k·m·s² (the same k and m) becomes k·m. What is removed is a
    polynomial multiple of rows of Φ, so the result has the same zeros on the
    configuration space and, there, the same Jacobian up to adding multiples of those
    rows: the same rank everywhere on it. A term without its partner is left as it is,
    so the result is exact, never an approximation.

    Coefficients are what is left of a term without the variables (every symbol not in
    ``constants``, the constants' exact values); k of a term and of its partner must be
    equal as numbers (la²·cos²(a) + la²·sin²(a) is la²), which is proved symbolically
    after a numeric test."""
    present = expr.free_symbols
    pairs = [(c, s) for c, s in pairs if c in present and s in present]
    if not pairs:
        return expr
    gens = sorted(present - set(constants), key=lambda g: g.name)
    where = {g: i for i, g in enumerate(gens)}
    terms_: dict = {}  # the exponents of gens -> the coefficient, free of gens
    for term in sympy.Add.make_args(expr):
        monom = [0] * len(gens)
        rest = []
        for factor in sympy.Mul.make_args(term):
            base, e = factor.as_base_exp()
            if base in where and e.is_Integer and e > 0:
                monom[where[base]] += int(e)
            else:
                rest.append(factor)
        key = tuple(monom)
        terms_[key] = terms_.get(key, 0) + sympy.Mul(*rest)
    terms_ = {m: k for m, k in terms_.items() if k != 0}

    def same(k1, k2) -> bool:
        if k1 == k2:
            return True
        d = (k1 - k2).xreplace(constants)
        v1 = complex(sympy.N(k1.xreplace(constants)))
        if abs(complex(sympy.N(d))) > 1e-12 * max(1.0, abs(v1)):
            return False
        return bool(sympy.simplify(d) == 0)

    changed = True
    while changed:
        changed = False
        for c, s in pairs:
            ci, si = where[c], where[s]
            for monom in sorted(terms_, reverse=True):
                if monom not in terms_ or monom[ci] < 2:
                    continue
                base = list(monom)
                base[ci] -= 2
                partner = list(base)
                partner[si] += 2
                base, partner = tuple(base), tuple(partner)
                k = terms_[monom]
                if partner not in terms_ or not same(terms_[partner], k):
                    continue
                del terms_[monom], terms_[partner]
                terms_[base] = terms_.get(base, 0) + k
                if terms_[base] == 0:
                    del terms_[base]
                changed = True
    return expand(sympy.Add(*(k * sympy.Mul(*(g ** e for g, e in zip(gens, m)))
                              for m, k in terms_.items())))
