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

- a distance limit at a bound is ``l = a`` in one system and ``l = b`` in
  another (CUIK substitutes the value; the product ``(l - a)(l - b) = 0``,
  expanded, it called inconsistent on the slider-crank); an angle limit's
  ``cos(θ - μ) = cos α`` holds at θ = μ ± α, the two ends, as the slack
  form's t = 0 does, and is one system;
- a limit not at a bound keeps its range: a distance variable its range
  [a, b]; an angle its two equations cr = cos(θ - μ), cr = t² + cos α,
  appended like a section (not differentiated, no multiplier), since a
  range of the angle's cosine and sine cannot say it;
- where a limit of A has no z entry (its variable is of interest), its row
  of [dΦ_z; dg_A,z] is zero, every point of the face is singular, and the
  face system is Φ = 0, g_A = 0 with no rank conditions; the faces that
  contain it (A and more limits) are then inside its set and are left out.

Each system is named after its face: ``NAME_interior`` (no limit at a
bound), ``NAME_at_p1_hi_L2`` (distance limit p1 at its upper bound, angle
limit L2 at either of its bounds).
"""

from __future__ import annotations

import dataclasses
import itertools
from dataclasses import dataclass

import sympy

from ..algebra import expand
from ..errors import MbslError
from ..ir import Equation, System, Variable
from .limits import expand_limit, limited_cosine

#: Limits beyond which the faces (up to 3^k of them) are too many to write.
MAX_LIMITS = 10


@dataclass(frozen=True)
class Face:
    """One set of limits at a bound and the system whose solutions lie on it."""

    tags: tuple[str, ...]  # the limits at a bound: LABEL_lo, LABEL_hi (distance), LABEL (angle)
    system: System  # before the rank conditions (the rest of the pipeline makes them)
    rank_conditions: bool  # False: every configuration of the face is singular


def _distance_face(lim, side: str) -> Equation:
    l = sympy.Symbol(lim.variable)
    bound = lim.lo if side == "lo" else lim.hi
    return Equation(l - bound, "limit_face", lim.origin,
                    note=f"{lim.variable} at its {'lower' if side == 'lo' else 'upper'} bound")


def _angle_face(system: System, lim) -> Equation:
    alpha = (lim.hi - lim.lo) / 2
    return Equation(expand(limited_cosine(system, lim) - sympy.cos(alpha)), "limit_face",
                    lim.origin, note="cos of the limited angle = cos(alpha): at a bound")


def _angle_range(system: System, lim) -> tuple[list[Variable], list[Equation]]:
    """An angle limit not at a bound: its cosine and slack and their two equations (as
    the limits pass writes them), as constraints only."""
    variables, equations = expand_limit(system, lim)
    return variables, [dataclasses.replace(e, kind="limit_range") for e in equations]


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


def _choices(system: System, lim):
    """A limit's ways of being at a bound: (tag, description, face equation)."""
    if lim.kind == "distance":
        return [(f"{lim.label}_{side}", f"{lim.subject} = {_text(bound)}",
                 _distance_face(lim, side)) for side, bound in (("lo", lim.lo), ("hi", lim.hi))]
    return [(lim.label, f"{lim.subject} = {_text(lim.lo)} or {_text(lim.hi)}",
             _angle_face(system, lim))]


def _text(value: sympy.Expr) -> str:
    """A bound as the cuik target prints numbers (0.5, not 1/2); pi/3 as pi/3."""
    from ..targets.base import decimal
    return decimal(value) if value.is_Rational else sympy.sstr(value)


def split(system: System) -> tuple[Face, ...]:
    """The face systems of a system whose limits are not yet equations (after ``angles``)."""
    limits = system.limits
    if not limits:
        raise MbslError("--faces splits the system by its joint limits, and it has none",
                        file=system.file)
    if len(limits) > MAX_LIMITS:
        raise MbslError(f"--faces: {len(limits)} joint limits make up to 3^{len(limits)} "
                        f"faces; at most {MAX_LIMITS} limits are split", file=system.file)
    choices = {lim.label: _choices(system, lim) for lim in limits}
    # a limit whose face row has no z entry makes its whole face singular
    whole = {lim.label for lim in limits
             if system.wrt is not None and not _in_z(system, choices[lim.label][0][2].expr)}
    out = []
    for size in range(len(limits) + 1):
        for chosen in itertools.combinations(limits, size):
            for picks in itertools.product(*(choices[lim.label] for lim in chosen)):
                tags = tuple(tag for tag, _, _ in picks)
                # inside the set of a smaller face whose every configuration is singular
                if any(not f.rank_conditions and set(f.tags) < set(tags) for f in out):
                    continue
                out.append(_face(system, chosen, picks, whole))
    return tuple(out)


def _face(system: System, chosen, picks, whole) -> Face:
    variables = list(system.variables)
    equations = list(system.equations)
    after = []  # range constraints of the limits not at a bound, like sections
    for lim in system.limits:
        if lim in chosen:
            equations.append(picks[chosen.index(lim)][2])
        elif lim.kind == "distance":
            variables = _narrowed(variables, lim)
        else:
            vs, es = _angle_range(system, lim)
            variables.extend(vs)
            after.extend(es)
    tags = tuple(tag for tag, _, _ in picks)
    rank_conditions = system.wrt is not None and not (whole & {lim.label for lim in chosen})
    name = f"{system.name}_at_{'_'.join(tags)}" if tags else f"{system.name}_interior"
    face = system.replace(
        name=name, variables=tuple(variables), equations=tuple(equations), limits=(),
        wrt=system.wrt if rank_conditions else None,
        sections=tuple(after) + system.sections, face=tuple((t, d) for t, d, _ in picks),
        passes=system.passes + ("faces",))
    return Face(tags, face, rank_conditions)
