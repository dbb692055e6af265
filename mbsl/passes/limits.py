"""Joint limits -> equations with slack variables (spec section 1.2).

- distance ``l in [a, b]``: ``l - m - h*s = 0`` and ``c^2 + s^2 - 1 = 0``
  with m = (a+b)/2, h = (b-a)/2, s in [-1, 1], c in [0, 1];
- angle ``θ in [lo, hi]``: with μ = (lo+hi)/2 and α = (hi-lo)/2,
  ``cr - cos(θ - μ) = 0`` (a polynomial) and ``cr - t^2 - cos α = 0``,
  cr in [cos α, 1], t in [0, sqrt(1 - cos α)].

Equations are appended in source order of the limits, each limit's
definition first. Also warns about variables that appear in no equation,
now that every equation of Φ exists.
"""

from __future__ import annotations

import sympy

from ..algebra import expand
from ..errors import warning
from ..ir import Equation, System, Variable
from .angles import angle_polynomials


def expand_limit(system: System, lim):
    """A limit's slack variables and its two equations (definition, then slack)."""
    A, B = sympy.Symbol(lim.cos_name), sympy.Symbol(lim.sin_name)
    one = sympy.Integer(1)
    if lim.kind == "distance":
        m = (lim.lo + lim.hi) / 2
        h = (lim.hi - lim.lo) / 2
        l = sympy.Symbol(lim.variable)
        variables = [Variable(lim.cos_name, sympy.Integer(0), one, "slack_cos", lim.origin),
                     Variable(lim.sin_name, -one, one, "slack_sin", lim.origin)]
        equations = [Equation(expand(l - m - h * B), "limit_def", lim.origin,
                              note=f"{lim.variable} = m + h*{lim.sin_name}"),
                     Equation(A**2 + B**2 - 1, "limit_slack", lim.origin,
                              note=f"{lim.cos_name}^2 + {lim.sin_name}^2 = 1")]
        return variables, equations
    alpha = (lim.hi - lim.lo) / 2
    cr_poly = limited_cosine(system, lim)
    cos_alpha = sympy.cos(alpha)
    variables = [Variable(lim.cos_name, cos_alpha, one, "limit_cos", lim.origin),
                 Variable(lim.sin_name, sympy.Integer(0), sympy.sqrt(1 - cos_alpha),
                          "limit_slack", lim.origin)]
    equations = [Equation(expand(A - cr_poly), "limit_def", lim.origin,
                          note=f"{lim.cos_name} = cos of the limited angle"),
                 Equation(A - B**2 - cos_alpha, "limit_slack", lim.origin,
                          note=f"{lim.cos_name} = {lim.sin_name}^2 + cos(alpha)")]
    return variables, equations


def limited_cosine(system: System, lim) -> sympy.Expr:
    """An angle limit's cos(θ - μ), μ the middle of its range, as a polynomial in the
    angles' cosines and sines."""
    mu = (lim.lo + lim.hi) / 2
    arg = sum((n * sympy.Symbol(a) for a, n in lim.angle_terms), lim.shift - mu)
    return angle_polynomials(system, arg)[0]


def unused_variable_warnings(system: System):
    used = set()
    for eq in system.equations:
        used |= eq.expr.free_symbols
    circles = {}
    for eq in system.equations:
        if eq.kind == "circle":
            for s in eq.expr.free_symbols:
                circles[s] = circles.get(s, 0) + 1
    other_uses = set()
    for eq in system.equations:
        if eq.kind != "circle":
            other_uses |= eq.expr.free_symbols
    out = []
    for a in system.angles:
        if sympy.Symbol(a.cos) not in other_uses and sympy.Symbol(a.sin) not in other_uses:
            out.append(warning(f"angle '{a.name}' appears in no equation but its own circle",
                               a.origin.span))
    for v in system.variables:
        if v.symbol not in used:
            out.append(warning(f"variable '{v.name}' appears in no equation", v.origin.span))
    return out


def run(system: System) -> System:
    variables = list(system.variables)
    equations = list(system.equations)
    for lim in system.limits:
        vs, es = expand_limit(system, lim)
        variables.extend(vs)
        equations.extend(es)
    out = system.replace(variables=tuple(variables), equations=tuple(equations),
                         passes=system.passes + ("limits",))
    return out.replace(warnings=out.warnings + tuple(unused_variable_warnings(out)))
