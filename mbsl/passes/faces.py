"""Joint limits split into faces (``--faces``): one system per set of limits at a bound.

The singularity system of spec section 1 holds every joint limit as equations
with slack variables, so one system carries the singularities with no limit
reached and those on every face of the limits' box together. Its solver then
covers both at once, and on a face where a limited variable is of interest
(a stroke of a parallel robot singular w.r.t. its inputs) the multiplier of
the limit's two rows has no part in Φ's rows, so ξ and -ξ are both solutions
(ξ1 = 0 there) and the face is covered twice.

Take the multipliers of a limit's two rows, η for its circle (c² + s² = 1 or
cr = t² + cos α) and ζ for its definition (l = m + h·s or cr = cos(θ - μ)).
The slack's column of dΦ_zᵀξ = 0 reads 2·c·η = 0 (or -2·t·η = 0), and the
other slack column ties ζ to η: -h·ζ + 2·s·η = 0 (or ζ = η). So where a
limit is not at a bound (c, t ≠ 0) both vanish, and the limit's rows drop out;
where it is (c, t = 0), ζ is free and the limit acts as one more row of Φ,
g = l - bound (or cos(θ - μ) - cos α), its column entries those of the
limited variable. Hence, for each set A of limits, the singular points at
which exactly the limits of A are at a bound are those of

    Φ = 0, g_A = 0, [dΦ_z; dg_A,z]ᵀ ξ = 0, ξᵀξ = 1, the other limits' ranges,

and the singularity set is the union of these systems' sets over all A (a
point of one with more limits at a bound is still singular: more rows keep
a dependence). Each face system is smaller than the whole, and has no
slack variables on its own face:

- a distance limit at a bound is ``(l - a)(l - b) = 0``, regular at both
  (its derivative is ±(b - a)); an angle limit's ``cos(θ - μ) = cos α``
  holds at θ = μ ± α, the two ends, as the slack form's t = 0 does;
- a limit not at a bound keeps its range: a distance variable its range
  [a, b]; an angle its two equations cr = cos(θ - μ), cr = t² + cos α,
  appended like a section (not differentiated, no multiplier), since a
  range of the angle's cosine and sine cannot say it;
- where a limit of A has no z entry (its variable is of interest), its row
  of [dΦ_z; dg_A,z] is zero, every point of the face is singular, and the
  face system is Φ = 0, g_A = 0 with no rank conditions; the faces that
  contain it (A and more limits) are then inside its set and are left out.

Each system is named after its face: ``NAME_interior`` (no limit at a
bound), ``NAME_at_L1_L2`` (the limits labelled L1 and L2 at a bound).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import sympy

from ..algebra import expand
from ..errors import MbslError
from ..ir import Equation, Origin, System, Variable
from .angles import angle_polynomials

#: Limits beyond which the faces (2^k of them) are too many to write.
MAX_LIMITS = 10


@dataclass(frozen=True)
class Face:
    """One set of limits at a bound and the system whose solutions lie on it."""

    at: tuple[str, ...]  # labels of the limits at a bound, in source order
    system: System  # before the rank conditions (the rest of the pipeline makes them)
    rank_conditions: bool  # False: every configuration of the face is singular


def _distance_face(lim) -> Equation:
    l = sympy.Symbol(lim.variable)
    return Equation(expand((l - lim.lo) * (l - lim.hi)), "limit_face", lim.origin,
                    note=f"{lim.variable} at a bound: ({lim.variable} - a)*({lim.variable} - b)"
                         " = 0")


def _limited_cosine(system: System, lim) -> sympy.Expr:
    mu = (lim.lo + lim.hi) / 2
    arg = sum((n * sympy.Symbol(a) for a, n in lim.angle_terms), lim.shift - mu)
    return angle_polynomials(system, arg)[0]


def _angle_face(system: System, lim) -> Equation:
    alpha = (lim.hi - lim.lo) / 2
    return Equation(expand(_limited_cosine(system, lim) - sympy.cos(alpha)), "limit_face",
                    lim.origin, note="cos of the limited angle = cos(alpha): at a bound")


def _angle_range(system: System, lim) -> tuple[list[Variable], list[Equation]]:
    """An angle limit not at a bound: its cosine and slack, as constraints only."""
    alpha = (lim.hi - lim.lo) / 2
    cos_alpha = sympy.cos(alpha)
    one = sympy.Integer(1)
    A, B = sympy.Symbol(lim.cos_name), sympy.Symbol(lim.sin_name)
    variables = [Variable(lim.cos_name, cos_alpha, one, "limit_cos", lim.origin),
                 Variable(lim.sin_name, sympy.Integer(0), sympy.sqrt(1 - cos_alpha),
                          "limit_slack", lim.origin)]
    equations = [Equation(expand(A - _limited_cosine(system, lim)), "limit_range", lim.origin,
                          note=f"{lim.cos_name} = cos of the limited angle"),
                 Equation(A - B**2 - cos_alpha, "limit_range", lim.origin,
                          note=f"{lim.cos_name} = {lim.sin_name}^2 + cos(alpha): the range")]
    return variables, equations


def _in_z(system: System, expr: sympy.Expr) -> bool:
    """Whether expr has a z entry: a variable not of interest whose range is not a point."""
    wrt = set(system.wrt or ())
    names = {v.name: v for v in system.variables}
    for s in expr.free_symbols:
        v = names.get(s.name)
        if v is not None and s.name not in wrt and v.lo != v.hi:
            return True
    return False


def _narrowed(variables, lim) -> list[Variable]:
    """The distance variable's range within its limit's."""
    out = []
    for v in variables:
        if v.name == lim.variable:
            v = Variable(v.name, sympy.Max(v.lo, lim.lo), sympy.Min(v.hi, lim.hi), v.kind,
                         v.origin, v.block)
        out.append(v)
    return out


def split(system: System) -> tuple[Face, ...]:
    """The face systems of a system whose limits are not yet equations (after ``angles``)."""
    limits = system.limits
    if not limits:
        raise MbslError("--faces splits the system by its joint limits, and it has none",
                        file=system.file)
    if len(limits) > MAX_LIMITS:
        raise MbslError(f"--faces: {len(limits)} joint limits make 2^{len(limits)} faces; "
                        f"at most {MAX_LIMITS} limits are split", file=system.file)
    faces_eq = {lim.label: (_distance_face(lim) if lim.kind == "distance"
                            else _angle_face(system, lim)) for lim in limits}
    # a limit whose face row has no z entry makes its whole face singular
    whole = {lab for lab, e in faces_eq.items()
             if system.wrt is not None and not _in_z(system, e.expr)}
    out = []
    for size in range(len(limits) + 1):
        for chosen in itertools.combinations(limits, size):
            at = tuple(lim.label for lim in chosen)
            # a face with two whole-face limits, or one and more, lies in a smaller face's set
            if len(whole & set(at)) and any(set(f.at) < set(at) and not f.rank_conditions
                                            for f in out):
                continue
            variables = list(system.variables)
            equations = list(system.equations)
            after = []  # range constraints of the limits not at a bound, like sections
            for lim in limits:
                if lim in chosen:
                    equations.append(faces_eq[lim.label])
                elif lim.kind == "distance":
                    variables = _narrowed(variables, lim)
                else:
                    vs, es = _angle_range(system, lim)
                    variables.extend(vs)
                    after.extend(es)
            rank_conditions = system.wrt is not None and not (whole & set(at))
            name = f"{system.name}_at_{'_'.join(at)}" if at else f"{system.name}_interior"
            face = system.replace(
                name=name, variables=tuple(variables), equations=tuple(equations), limits=(),
                wrt=system.wrt if rank_conditions else None,
                sections=tuple(after) + system.sections,
                passes=system.passes + ("faces",))
            out.append(Face(at, face, rank_conditions))
    return tuple(out)
