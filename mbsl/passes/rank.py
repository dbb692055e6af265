"""Jacobian rank conditions (spec section 1.3).

With the variables of interest u (the wrt set) and the rest z, appends

    dΦ_zᵀ ξ = 0   (one equation per z variable, in variable order)
    ξᵀ ξ = 1

with one multiplier per row of Φ that has a z entry. A row with no z entry
(an equation in the variables of interest only) gets no multiplier: its unit
vector would solve dΦ_zᵀξ = 0 everywhere (normative). ξ1 has range [0, 1]
since ξ and -ξ solve the same system; the other multipliers [-1, 1].

A variable whose range is a single point (possible in an imported .cuik
file) is a constant, not part of z.

Derivatives are symbolic (SymPy) and sparse: each equation is differentiated
only with respect to the variables it contains.
"""

from __future__ import annotations

import sympy

from ..algebra import diff_term, expand, is_zero_value
from ..errors import MbslError, warning
from ..ir import Equation, Origin, Rank, System, Variable


def _multiplier_prefix(system: System, count: int) -> str:
    taken = set(system.variable_names()) | {c.name for c in system.constants} \
        | {a.name for a in system.angles}
    prefix = "xi"
    while any(f"{prefix}{i}" in taken for i in range(1, count + 1)):
        prefix += "_"
    return prefix


def partial_derivatives(system: System, expr: sympy.Expr, wrt, values=None) -> dict:
    """{symbol: ∂expr/∂symbol} over the symbols of expr that are in wrt, non-zero only.

    Term by term: each term of the sum is differentiated only with respect to
    the wrt symbols it contains, so an equation of m terms in k variables
    costs O(m) derivatives of single terms, not k derivatives of the whole
    sum. SymPy differentiates a sum term by term the same way
    (``Add(*[t.diff(s) for t in terms])``), so the result is the same
    expression as ``expand(diff(expr, s))``. ``values`` is
    ``system.constant_values()``, passed in to build it once per system.
    """
    if values is None:
        values = system.constant_values()
    parts: dict = {}  # symbol -> [derivatives of the terms containing it]
    for term in sympy.Add.make_args(expr):
        for sym in term.free_symbols & wrt:
            parts.setdefault(sym, []).append(diff_term(term, sym))
    out = {}
    for sym in sorted(parts, key=lambda s: s.name):
        d = expand(sympy.Add(*parts[sym]))
        if d != 0 and not (values and all(s in values for s in d.free_symbols)
                           and is_zero_value(d.xreplace(values))):
            out[sym] = d
    return out


def run(system: System) -> System:
    if system.wrt is None:
        return system
    names = system.variable_names()
    for n in system.wrt:
        if n not in names:
            raise MbslError(f"the variable of interest '{n}' is not a variable of the system "
                            "(was it eliminated?)", system.wrt_span, file=system.file)
    wrt = set(system.wrt)
    # a variable with a zero-width range (CUIK's r : [0, 0]) is a constant, not a degree of
    # freedom: it gets no column in dPhi_z, hence no rank condition
    z = [v for v in system.variables if v.name not in wrt and v.lo != v.hi]
    z_syms = {v.symbol for v in z}
    phi = [(i, e) for i, e in enumerate(system.equations) if e.relation == "="]
    rows = []  # (equation index, {z symbol: derivative})
    without = []
    values = system.constant_values()
    for i, e in phi:
        d = partial_derivatives(system, e.expr, z_syms, values)
        if d:
            rows.append((i, d))
        else:
            without.append(i)
    prefix = _multiplier_prefix(system, len(rows))
    xis = [sympy.Symbol(f"{prefix}{k}") for k in range(1, len(rows) + 1)]
    columns: dict = {v.symbol: [] for v in z}
    for xi, (_, d) in zip(xis, rows):
        for sym, value in d.items():
            columns[sym].append(xi * value)
    origin = Origin("rank", "rank conditions: dPhi_z^T xi = 0", system.wrt_span)
    new_eqs = []
    warnings = list(system.warnings)
    for v in z:
        col = columns[v.symbol]
        if not col:
            continue  # v is in no equation: already warned about
        new_eqs.append(Equation(expand(sympy.Add(*col)), "rank", origin, note=f"d/d {v.name}"))
    if xis:
        new_eqs.append(Equation(sympy.Add(*[x**2 for x in xis]) - 1, "norm",
                                Origin("norm", "normalization: xi^T xi = 1", system.wrt_span)))
    one = sympy.Integer(1)
    new_vars = []
    for k, (xi, (row, _)) in enumerate(zip(xis, rows)):
        eq = system.equations[row]
        new_vars.append(Variable(xi.name, sympy.Integer(0) if k == 0 else -one, one, "multiplier",
                                 Origin("rank", f"multiplier of equation {row + 1} "
                                                f"({eq.origin.description})", eq.origin.span)))
    rank = Rank(tuple(system.wrt), tuple(v.name for v in z),
                tuple((x.name, row) for x, (row, _) in zip(xis, rows)), tuple(without), len(phi))
    ne, nq, nu = len(phi), len(system.variables), len(system.wrt)
    dim = rank.expected_dimension
    if dim < 0:
        warnings.append(warning(f"the singularity system is over-determined: expected dimension "
                                f"{dim} (nu + ne' - ne - 1 = {nu} + {len(rows)} - {ne} - 1); "
                                "generically it has no solution", system.wrt_span))
    if nu - len(without) > nq - ne:
        warnings.append(warning(f"{nu} variables of interest, minus {len(without)} rows without "
                                f"z entry, exceed the mobility nq - ne = {nq - ne}: the "
                                "singularity set may be empty or degenerate"
                                + _pose_hint(system, nq - ne), system.wrt_span))
    if not xis:
        warnings.append(warning("no equation involves the non-interest variables: "
                                "no rank condition is generated", system.wrt_span))
    return system.replace(variables=system.variables + tuple(new_vars),
                          equations=system.equations + tuple(new_eqs), rank=rank,
                          warnings=tuple(warnings), passes=system.passes + ("rank",))


def _pose_hint(system: System, mobility: int) -> str:
    """What to ask instead when a spatial body's whole orientation is of interest and the
    mechanism has fewer freedoms than a pose: a 5-DOF arm's task is a point and an axis."""
    mech = system.mechanism
    if mech is None:
        return ""
    wrt = set(system.wrt)
    for key, q in mech.quantities.items():
        if q.kind == "orientation" and q.variables and set(q.variables) <= wrt:
            body = key.split(".")[0]
            if mobility == 5:
                return (f" (the pose of '{body}' has 6 freedoms; for 5 ask for a point "
                        f"and one axis of the body that the joints turn: 'output P, "
                        f"{body}.x_axis', '.y_axis' or '.z_axis')")
            return (f" (the orientation of '{body}' alone has 3 freedoms, its pose 6, "
                    f"against the mechanism's {mobility})")
    return ""
