"""Numerical tracing of the solution set of a compiled system.

Pure functions over a :class:`~mbsl.numeric.NumericSystem`:

1. **seeds**: random points of the ranges, projected onto the solution set by
   a bounded Gauss-Newton (minimum-norm Newton steps, each iterate clipped to
   the ranges; about 2 ms), and, while fewer than 10 seeds have converged,
   by a bounded Levenberg-Marquardt (numeric.descend, a few ms, more robust)
   where that fails; a seed is kept when its residual is
   below ``RESIDUAL`` (1e-10) and it lies in every range;
2. **dimension**: the observed dimension at a seed is n - rank J (numerical
   rank) where that is 0 or 1; where it is larger it only bounds the dimension
   (a crossing, a curve along which two equations become dependent), and the
   set itself is looked at: a smooth patch of that dimension through the seed
   (observed_dimension). The dimension of the set is the most frequent one;
3. **continuation** (dimension 1): from each seed not already on a traced
   curve, a predictor-corrector walk in both directions: the tangent spans
   the null space of J (oriented along the previous one, which carries the
   walk straight through crossings), the corrector is Newton on the system
   augmented by the hyperplane orthogonal to the tangent, from a second-order
   prediction (the tangent's change over the last step as the curvature: most
   steps then converge in one Newton step fewer). The step ``h`` is
   arc length in the space of all variables, so consecutive points are at
   most ``h`` apart in every projection. A walk stops when it leaves the
   ranges (after halving its last step down to h/64 towards the boundary),
   closes on itself, or runs along a curve already traced (three
   consecutive points within h/2 of it); where it leaves, its last point is
   put exactly on the bound it crossed (Newton with that variable fixed). On a
   system of more than numeric.LARGE (60) variables the corrector takes chord
   steps with LU factors of [J; t] kept from a recent point, and the tangent is
   refined from them (_Frozen): new factors only where either converges slowly;
4. **branches**: where det [J; t] changes sign along a walk, it crossed another
   branch: Newton from points 3h away in the plane of t and the second null
   direction of J gives seeds on it. Where a walk leaves the ranges, the same
   from its end point, plus the end point with -ξ if a multiplier is at a
   bound (ξ1 = 0: the system is invariant under ξ -> -ξ, and the curve of
   configurations goes on there). This is what finds curves that lie on a
   face of the ranges (the 3R arm stretched: t2, t3 at their upper bound),
   which random seeds almost never reach;
5. **faces** (dimension 1, a seed of local dimension 2): where two joint
   limits are reached at once (the planar platform with two legs at their
   limits), the Jacobian drops rank all along a curve of configurations: a
   limit's cosine c sits at its bound 0 and its rank row reads c·ξ = 0, so
   c itself is a null direction. Such a curve lies on a face of the ranges;
   it is walked on that face (the variable at its bound, with the largest
   share of the null space, held fixed), and restarted from an end where the
   walk stalls (a walk that moves only the multipliers, at a configuration
   with three limits reached, is not kept). Random seeds do reach these
   curves; without this they were missing from the picture, though CUIK's
   boxes cover them;
6. **surfaces** (dimension 1, a seed of observed dimension 2): a piece of the
   set of higher dimension than its curves (the rotary Delta's self-motion
   when its arms are free) is covered by points 2 h apart (cover_surface),
   not walked; each walked piece gets the dimension observed along it;
7. **components**: pieces of one dimension joined by consecutive steps, or
   closer than 1.5 h in the configuration variables (3 h for surfaces; the
   multipliers left out: ξ and -ξ, or two multipliers at a crossing, are one
   configuration), are in one component: a curve that meets a surface is a
   component of its own, and each component has one dimension. For dimension
   0 the components are the distinct points.

The multipliers are those of the rank pass; for an imported system that holds
its own rank conditions (a .cuik file read with --wrt none), the variables of
its normalization ξᵀξ = 1 when the system is even or odd in them
(numeric.NumericSystem). No converged seed at all is an empty result.
"""

from __future__ import annotations

import math
import time
from collections import Counter
from dataclasses import dataclass, field
from typing import Callable, Optional

import numpy as np

from .nearby import SortedPoints, connected, pairs_within
from .numeric import (INSIDE, LARGE, RESIDUAL, NumericSystem, accept, accept_many, lapack,
                      lu_sign, min_norm_step, min_norm_steps, newton_polish, newton_polish_many,
                      numeric_rank, project, project_many, solve_sign, square_step)

DUPLICATE = 1e-6  # distinct isolated points are farther apart than this


@dataclass
class TraceResult:
    names: tuple[str, ...]
    pieces: list[np.ndarray]  # each (k, n): a traced curve (or one isolated point per row)
    labels: list[int]  # component of each piece
    dimension: int
    seeds_tried: int
    seeds_converged: int
    seconds: float = 0.0
    stops: Counter = field(default_factory=Counter)
    dimensions: Counter = field(default_factory=Counter)
    piece_dimensions: list[int] = field(default_factory=list)  # observed on each piece

    @property
    def n_components(self) -> int:
        return len(set(self.labels))

    def component_dimensions(self) -> dict[int, int]:
        """The dimension observed on each component (label -> dimension); every piece of a
        component has it (components join pieces of one dimension only)."""
        dims = self.piece_dimensions or [self.dimension] * len(self.pieces)
        return {label: d for label, d in zip(self.labels, dims)}

    def piece_dimension(self, k: int) -> int:
        return self.piece_dimensions[k] if self.piece_dimensions else self.dimension

    @property
    def points(self) -> np.ndarray:
        if not self.pieces:
            return np.zeros((0, len(self.names)))
        return np.vstack(self.pieces)

    @property
    def point_labels(self) -> np.ndarray:
        return np.concatenate([np.full(len(p), c, dtype=int)
                               for p, c in zip(self.pieces, self.labels)]) \
            if self.pieces else np.zeros(0, dtype=int)


# ----------------------------------------------------------------- seeds
class _Stages:
    """A seed in two stages, for a system with rank conditions: the configuration first,
    then the multipliers. Random multipliers are far from any solution, and Newton from a
    random point of the whole box rarely reaches the set (on the Panda's section 1 seed
    in 60, at 0.2 s each through least_squares). Instead: Newton on the equations
    without multipliers (Φ, its limits, the sections) over the configuration variables;
    there the rank rows are linear in ξ, A(q)·ξ, and the unit ξ that best solves them is
    the right singular vector of A's smallest singular value; Newton on the whole
    system from that point then only has to move q onto the singular set (6 seeds in 60
    on the Panda, 17 on the UR5's section, at a few ms each)."""

    def __init__(self, num: NumericSystem):
        self.num = num
        mult = np.array(num.multipliers, dtype=int)
        self.mult = mult
        self.q = np.array([k for k in range(num.n) if k not in set(mult.tolist())], dtype=int)
        touched = np.zeros(num.m, dtype=bool)
        if len(mult) and num._rows is not None:
            touched[np.unique(num._rows[np.isin(num._cols, mult)])] = True
        self.phi = np.flatnonzero(~touched)
        self.rank_rows = np.flatnonzero(touched)
        self.usable = len(mult) > 0 and len(self.rank_rows) > 0 and len(self.q) > 0

    def seed(self, x0: np.ndarray) -> Optional[np.ndarray]:
        return self._seed_one(x0) if self.usable else None

    def seed_many(self, X0: np.ndarray) -> list:
        """The seed from each row of X0 (or None), the Newton steps of all rows at once as
        project_many's (one at a time: 0.5 ms a seed on the 3R arm, 105 of them); rows one
        by one for a system of more than LARGE variables (newton_polish_many's sparse
        steps)."""
        X0 = np.asarray(X0, dtype=float)
        if not self.usable:
            return [None] * len(X0)
        num = self.num
        if num.n > LARGE or not hasattr(num, "FJ_many"):
            return [self._seed_one(x0) for x0 in X0]
        q, mult, phi = self.q, self.mult, self.phi
        X = np.clip(X0, num.lo, num.hi)
        alive = np.ones(len(X), dtype=bool)
        active = np.arange(len(X))
        with np.errstate(all="ignore"):
            for _ in range(25):  # the configuration: Φ, limits, sections over q
                if not len(active):
                    break
                f, jac = num.FJ_many(X[active])
                f = f[:, phi]
                going = np.max(np.abs(f), axis=1, initial=0.0) >= 1e-12
                active, f, jac = active[going], f[going], jac[going]
                if not len(active):
                    break
                dx = min_norm_steps(jac[:, phi][:, :, q], f)
                X[np.ix_(active, q)] = np.clip(X[np.ix_(active, q)] + dx, num.lo[q], num.hi[q])
                finite = np.all(np.isfinite(X[active]), axis=1)
                alive[active[~finite]] = False
                active = active[finite]
            rows = np.flatnonzero(alive)
            out: list = [None] * len(X)
            if not len(rows):
                return out
            f, jac = num.FJ_many(X[rows])
            kept = []
            for r, fr, jr in zip(rows, f, jac):
                xi = self._multipliers(X[r], fr, jr)
                if xi is not None:
                    X[r, mult] = xi
                    kept.append(r)
            if kept:
                polished = newton_polish_many(num, X[kept], 25, clip=True)
                for r, z in zip(kept, accept_many(num, polished)):
                    out[r] = z
        return out

    def _multipliers(self, x: np.ndarray, f: np.ndarray, jac: np.ndarray) -> Optional[np.ndarray]:
        """At a configuration x (F(x) = f, J(x) = jac), the unit ξ that best solves the
        rank rows, ξ1 >= 0; None where x is not on Φ or no rank row is linear in ξ."""
        if np.max(np.abs(f[self.phi]), initial=0.0) > 1e-9:
            return None
        # the rows linear in ξ (the rank conditions; not the normalization): F = A ξ
        a = jac[np.ix_(self.rank_rows, self.mult)]
        fr = f[self.rank_rows]
        linear = np.abs(fr - a @ x[self.mult]) <= 1e-9 * (1 + np.abs(fr))
        if not linear.any():
            return None
        xi = np.linalg.svd(a[linear])[2][-1]
        return -xi if xi[0] < 0 else xi  # ξ and -ξ solve the same system: ξ1 >= 0

    def _seed_one(self, x0: np.ndarray) -> Optional[np.ndarray]:
        num, q = self.num, self.q
        x = np.clip(x0, num.lo, num.hi)
        for _ in range(25):
            f = num.F(x)[self.phi]
            if np.max(np.abs(f), initial=0.0) < 1e-12:
                break
            dx = min_norm_step(num.J(x)[np.ix_(self.phi, q)], f)
            x[q] = np.clip(x[q] + dx, num.lo[q], num.hi[q])
            if not np.all(np.isfinite(x)):
                return None
        f, jac = num.FJ(x)
        xi = self._multipliers(x, f, jac)
        if xi is None:
            return None
        x[self.mult] = xi
        return accept(num, newton_polish(num, x, 25, clip=True))


def local_dimension(num: NumericSystem, x: np.ndarray) -> int:
    """The corank of J at x: the dimension of the set at x where x is a regular point; an
    upper bound of it elsewhere (see observed_dimension)."""
    return num.n - numeric_rank(num.J(x))


PATCH = 1e-2  # the radius of the patch observed_dimension looks for


def _patch_point(num: NumericSystem, x: np.ndarray, null: np.ndarray,
                 v: np.ndarray, h: float) -> Optional[np.ndarray]:
    """The point y of the set with nullᵀ(y - x) = h·nullᵀv, by Gauss-Newton from x + h v,
    or None: the point of a k-dimensional patch of the set tangent to the null space of
    J(x) above x + h v. It exists where the set is a smooth k-dimensional manifold near x
    (there the null coordinates parametrize it); off a k-dimensional piece (a crossing
    of curves, a curve along which the rank drops) the target is off the set."""
    target = null.T @ (x + h * v)
    y = x + h * v
    for _ in range(12):
        g = np.append(num.F(y), null.T @ y - target)
        if np.max(np.abs(g)) < 1e-13:
            break
        A = np.vstack([num.J(y), null.T])
        try:  # the normal equations (a fifth of lstsq's time), lstsq where they fail
            dy = np.linalg.solve(A.T @ A, -A.T @ g)
        except np.linalg.LinAlgError:
            dy = np.linalg.lstsq(A, -g, rcond=None)[0]
        y = y + dy
        if not np.all(np.isfinite(y)):
            return None
    g = np.append(num.F(y), null.T @ y - target)
    if np.max(np.abs(g)) > RESIDUAL or np.linalg.norm(y - x) > 3 * h:
        return None
    return y


def observed_dimension(num: NumericSystem, x: np.ndarray, tries: int = 4) -> int:
    """The local dimension of the solution set at the point x, observed.

    The corank k of J(x) (singular values below 1e-8 of the largest) where it is 0 or 1.
    Where it is 2 or more, k only bounds the dimension from above (a crossing of two
    curves has corank 2, and so has every point of a curve along which two equations
    become dependent, as where two joint limits are reached at once); so the set is
    looked at. k is the dimension where, for `tries` random directions v of the null
    space, the set has a point above x + PATCH·v in the null coordinates (_patch_point)
    with the corank still k there: a smooth k-dimensional patch. Where k >= 3 and that
    fails (a curve meets a surface at x, or two surfaces meet), the points of the set
    nearest to x + PATCH·v with a corank from 2 to k - 1 are looked at the same way,
    and the largest dimension found there is x's (x is in the closure of that piece).
    Failing all, 1: x is on a curve, or a singular point of one. The ranges are not
    applied (the variety's dimension at x; x is in the ranges). Deterministic: a fixed
    random stream."""
    J = num.J(x)
    _, s, vt = np.linalg.svd(J, full_matrices=True)
    sv = np.zeros(num.n)
    sv[:len(s)] = s
    tol = max(1e-8 * (s[0] if len(s) else 1.0), 1e-12)
    k = int(np.sum(sv <= tol))
    if k <= 1:
        return k
    h = PATCH * max(1.0, float(np.max(np.abs(x))))
    rng = np.random.default_rng(7)
    null = vt[num.n - k:].T
    with np.errstate(all="ignore"):
        for _ in range(tries):
            v = null @ rng.standard_normal(k)
            v /= np.linalg.norm(v)
            y = _patch_point(num, x, null, v, h)
            if y is None or local_dimension(num, y) < k:
                break
        else:
            return k
        best = 1
        if k >= 3:
            for _ in range(2 * tries):
                v = null @ rng.standard_normal(k)
                y = newton_polish(num, x + h * v / np.linalg.norm(v), 10)
                if not (np.all(np.isfinite(y)) and num.residual(y) < RESIDUAL
                        and np.linalg.norm(y - x) < 3 * h):
                    continue
                if 2 <= local_dimension(num, y) < k:
                    best = max(best, observed_dimension(num, y, tries))
    return best


def canonical(num: NumericSystem, x: np.ndarray) -> np.ndarray:
    """x with the multipliers' sign fixed (first non-zero multiplier positive): ξ ~ -ξ."""
    if not num.multipliers:
        return x
    xi = x[list(num.multipliers)]
    nz = np.flatnonzero(np.abs(xi) > 1e-7)
    if nz.size and xi[nz[0]] < 0:
        x = x.copy()
        x[list(num.multipliers)] = -xi
    return x


def distinct(num: NumericSystem, points: list, tol: float = DUPLICATE) -> list:
    """Points farther than tol from each other (max norm), up to the sign of ξ; first kept."""
    kept: list = []
    for p in points:
        c = canonical(num, p)
        if all(np.max(np.abs(c - canonical(num, k))) > tol for k in kept):
            kept.append(p)
    return kept


# ---------------------------------------------------------- continuation
def tangent(J: np.ndarray, previous: Optional[np.ndarray]) -> np.ndarray:
    """A unit vector of the null space of J, the one closest to previous if given.

    Fast path (J has n - 1 rows and a previous tangent): solve [J; previous] v = e_n.
    Otherwise, or if that system is ill-conditioned, from the SVD: previous projected on
    the numerical null space (which carries the walk straight through a crossing)."""
    return _tangent_sign(J, previous)[0]


_UNITS: dict = {}


def _unit(n: int) -> np.ndarray:
    """e_n (read only), made once per size."""
    if n not in _UNITS:
        e = np.zeros(n)
        e[-1] = 1.0
        e.setflags(write=False)
        _UNITS[n] = e
    return _UNITS[n]


def _tangent_sign(J: np.ndarray, previous: Optional[np.ndarray]) -> tuple[np.ndarray, float]:
    """tangent(J, previous) and the sign of det [J; tangent] (_orientation), the sign from
    the fast path's LU factors where it is taken: det [J; t] has the sign of
    det [J; previous] there (v = [J; previous]⁻¹ e_n is the cofactor vector c of the last
    row times 1 / (previous · c), and det [J; w] = w · c)."""
    n = J.shape[1]
    if previous is not None and J.shape[0] == n - 1:
        try:
            v, sign = solve_sign(np.vstack([J, previous]), _unit(n))
        except np.linalg.LinAlgError:
            v = None
        if v is not None:
            size = math.sqrt(v @ v)
            if size < 1e6:  # (False for nan)
                return v / size, sign
    _, s, vt = np.linalg.svd(J, full_matrices=True)
    sv = np.zeros(n)
    sv[:len(s)] = s
    tol = max(1e-8 * (s[0] if len(s) else 1.0), 1e-12)
    null = vt[sv <= tol]
    if len(null) == 0:
        null = vt[-1:]
    if previous is None:
        t = null[-1]
    else:
        t = null.T @ (null @ previous)
        if np.linalg.norm(t) < 1e-3:
            t = null[-1]
    t = t / np.linalg.norm(t)
    if previous is not None and t @ previous < 0:
        t = -t
    return t, _orientation(J, t)


#: correct(tangent=True) takes the tangent from its last Newton step's matrix where that
#: step moved the point less than this (max norm): the tangent is then off by about J's
#: change over it (3e-6 at most on the 3R arm). A step that lands on the set is short
#: where F curves along it, but not where F is linear along it and J is not (x (1 + y)
#: along x; the rank rows along ξ): there the tangent is made at the point reached
TANGENT_STEP = 1e-6


def correct(num: NumericSystem, y: np.ndarray, t: np.ndarray, iterations: int = 10,
            jacobian: bool = False, tangent: bool = False):
    """Newton on F = 0, t.(y - y0) = 0 from the predicted point y0; None if it diverges.
    With jacobian, (y, J(y)), J evaluated with F at the last iterate (the walk's tangent
    needs it), or None. With tangent, (y, J(y), t', sign): t' and sign are
    _tangent_sign(J, t), the tangent oriented along t and the sign of det [J; t'], from
    the last Newton step's matrix [J(y_k); t] where the step from y_k was below
    TANGENT_STEP (each step solves for e_n too, one factorization for both: the walk's
    tangent was a third of its solves), else from J(y)."""
    y0 = y.copy()
    m = num.m
    both = tangent and m + 1 == num.n  # [J; t] is square: one solve for the step and e_n
    rhs = np.zeros((m + 1, 2)) if both else np.empty(m + 1)
    step_rhs = rhs[:, 0] if both else rhs
    if both:
        rhs[m, 1] = 1.0
    last = None  # (matrix, its solution for e_n, the step) of the last Newton step
    for _ in range(iterations):
        f, A = num.FJ(y, extra=1)  # A = [J(y); t]
        g = float(t @ (y - y0))
        if (not m or np.abs(f).max() < 1e-12) and abs(g) < 1e-12:
            if not tangent:
                return (y, A[:m]) if jacobian else y
            if last is not None and np.abs(last[2]).max() < TANGENT_STEP:
                v = last[1]
                size = math.sqrt(v @ v)
                if size < 1e6:  # (False for nan), as _tangent_sign's fast path
                    return y, A[:m], v / size, float(np.linalg.slogdet(last[0])[0])
            return (y, A[:m]) + _tangent_sign(A[:m], t)
        A[m] = t
        np.negative(f, out=step_rhs[:m])
        step_rhs[m] = -g
        last = None
        if both:
            try:
                solved = np.linalg.solve(A, rhs)
            except np.linalg.LinAlgError:
                solved = None
            if solved is not None and np.isfinite(solved).all():
                last = (A, solved[:, 1], solved[:, 0])
        y = y + (last[2] if last is not None else square_step(A, step_rhs))
        if not math.isfinite(y @ y):  # (an iterate beyond 1e154: diverged as well)
            return None
    f, J = num.FJ(y)
    if m and not abs(f).max() < RESIDUAL:
        return None
    if tangent:
        return (y, J) + _tangent_sign(J, t)
    return (y, J) if jacobian else y


class _Frozen:
    """LU factors of [J; t] at a recent point of a walk, reused by the next steps (for a
    system of more than numeric.LARGE variables, where a factorization costs more than
    tens of evaluations of F): the corrector takes chord steps with them, F alone per
    iteration, and the tangent [J(y); t]⁻¹ e_n is refined from them. Where either
    converges slowly the factors are made anew at the current point; where the chord
    steps fail the walk takes the Newton corrector. det [J(y); t] has the sign of the
    factored matrix's M where the refinement converges (the eigenvalues of M⁻¹[J(y); t]
    are then within 1 of 1)."""

    def __init__(self):
        self.lu = None
        self.sign = 0.0

    def factor(self, A: np.ndarray) -> bool:
        lu, piv, info = lapack().dgetrf(A)
        if info != 0 or not np.all(np.isfinite(np.diagonal(lu))):
            self.lu = None
            return False
        self.lu = (lu, piv)
        self.sign = lu_sign(lu, piv)
        return True

    def solve(self, b: np.ndarray) -> np.ndarray:
        return lapack().dgetrs(self.lu[0], self.lu[1], b)[0]


def _chord(num: NumericSystem, y0: np.ndarray, t: np.ndarray, frozen: _Frozen,
           iterations: int = 12) -> Optional[np.ndarray]:
    """correct() by chord steps with the frozen factors (made at y0 if there are none,
    and anew once where the residual falls by less than a factor 4 in a step); the same
    stopping test as correct(). None where it does not converge."""
    m = num.m
    if frozen.lu is None:
        _, A = num.FJ(y0, extra=1)
        A[m] = t
        if not frozen.factor(A):
            return None
    y = y0.copy()
    previous = np.inf
    refreshed = False
    for _ in range(iterations):
        f = num.F(y)
        g = t @ (y - y0)
        r = max(np.max(np.abs(f), initial=0.0), abs(g))
        if not np.isfinite(r):
            return None
        if r < 1e-12:
            return y
        if r > 0.25 * previous:
            if refreshed:
                return None
            _, A = num.FJ(y, extra=1)
            A[m] = t
            if not frozen.factor(A):
                return None
            refreshed = True
        y = y - frozen.solve(np.append(f, g))
        previous = r
    return None


def _frozen_tangent(num: NumericSystem, y: np.ndarray, J: Optional[np.ndarray], t: np.ndarray,
                    frozen: _Frozen) -> tuple[np.ndarray, float]:
    """_tangent_sign(J(y), t) from the frozen factors M: [J; t] v = e_n by three steps of
    iterative refinement, kept where the residuals fall by a factor 10 a step (M⁻¹[J; t]
    near the identity: det [J; t] has M's sign) to 1e-6 of v (the tangent good to about
    1e-6 times the condition number, enough to predict and to orient); else the factors
    are made anew from [J; t] and the tangent is exact. J is J(y) where the caller has it
    (the Newton corrector's), else None: the refinement's products then take J's non-zero
    entries (736 of 185 x 186 on the 6-UPS), and the dense [J; t] is made only to factor.
    (A fourth and fifth step instead of new factors: 3,405 factorizations instead of 6,830
    on the 6-UPS, but the chord steps after them, with older factors, took 15 % more
    solves; no faster.)"""
    n = num.n
    e = np.zeros(n)
    e[-1] = 1.0
    if J is None and not hasattr(num, "J_entries"):  # (a _Section)
        J = num.J(y)
    if frozen.lu is not None:
        if J is None:
            entries = num.J_entries(y)[1]

            def residual(v):
                r = -np.append(num.J_times(entries, v), t @ v)
                r[-1] += 1.0
                return r
        else:
            A = np.vstack([J, t])

            def residual(v):
                return e - A @ v
        v = frozen.solve(e)
        r = residual(v)
        first = np.linalg.norm(r)
        for k in range(3):
            if k:
                r = residual(v)
            last = np.linalg.norm(r)
            v = v + frozen.solve(r)
        r = np.linalg.norm(residual(v))
        size = np.linalg.norm(v)
        if np.isfinite(r) and r <= 0.1 * last and last <= 0.1 * first and \
                r <= 1e-6 * size and size < 1e6:
            return v / size, frozen.sign
    if J is None:
        _, A = num.FJ(y, extra=1)
        J = A[:num.m]
    else:
        A = np.vstack([J, t])
    A[num.m] = t
    if frozen.factor(A):
        v = frozen.solve(e)
        if np.all(np.isfinite(v)) and np.linalg.norm(v) < 1e6:
            return v / np.linalg.norm(v), frozen.sign
    frozen.lu = None
    return _tangent_sign(J, t)


class _Traced:
    """The points of the finished walks, for 'already traced' queries."""

    def __init__(self, n: int):
        self.chunks: list[np.ndarray] = []
        self.tree = None  # the k-d tree of the first chunks
        self.in_tree = 0  # how many chunks it holds
        self.recent = None  # the k-d tree of the others, where there are
        self.size = 0  # points in self.tree

    def add(self, points: np.ndarray) -> None:
        """The recent chunks have a tree of their own, merged into the first one once they
        hold a quarter as many points: each curve added rebuilt the tree of all the points
        (82 trees of up to 19,000 points on the 6-UPS, 5 % of its trace). The trees are
        nearby.SortedPoints (no scipy.spatial to import)."""
        self.chunks.append(points)
        recent = self.chunks[self.in_tree:]
        if 4 * sum(len(c) for c in recent) >= self.size:
            self.tree = SortedPoints(np.vstack(self.chunks))
            self.in_tree = len(self.chunks)
            self.size = len(self.tree)
            self.recent = None
        else:
            self.recent = SortedPoints(np.vstack(recent))

    def near(self, x: np.ndarray, r: float) -> bool:
        return (self.tree is not None and self.tree.any_within(x, r)) or \
            (self.recent is not None and self.recent.any_within(x, r))

    def distance_bound(self, x: np.ndarray, r: float) -> float:
        """min(distance from x to the nearest traced point, r)."""
        for points in (self.tree, self.recent):
            if points is not None:  # (the second asked within the first's answer)
                r = points.distance_bound(x, r)
        return r


def _orientation(J: np.ndarray, t: np.ndarray) -> float:
    """Sign of det [J; t]: it changes where the walk crosses another branch."""
    if J.shape[0] != J.shape[1] - 1:
        return 0.0
    return float(np.sign(np.linalg.det(np.vstack([J, t]))))


#: walk() asks how far the traced points are up to this many steps h (more than 0.5: it
#: looks for those within 0.5 h): farther ones are not measured, and the walk measures
#: again once it has come that far
CLEAR = 4.0


def walk(num: NumericSystem, x0: np.ndarray, t0: np.ndarray, h: float, traced: _Traced,
         own: list, max_steps: int, crossings: Optional[list] = None,
         ends: Optional[list] = None) -> tuple[list, str]:
    """Points from x0 (excluded) along t0 until a stop; the reason of the stop.

    Where det [J; t] changes sign between two points (a crossing with another branch),
    the (point, tangent) before it is appended to crossings; where the walk leaves the
    ranges, its last (point, tangent) to ends."""
    out: list = []
    x, t = x0, t0
    top = 0.98 * h  # the chord is a little longer than the predictor step
    step = top
    closing = (0.75 * h) ** 2  # back within 0.75 h of the start: closed
    hits = 0
    clear = 0.0  # how much farther the walk stays off the traced points (below)
    sign = _orientation(num.J(x0), t0)
    # LU factors need the square [J; t]: with dependent equations (two section equations
    # that cut one freedom, say) J has n rows, not n - 1, and correct() takes its steps
    frozen = _Frozen() if num.n > LARGE and num.m == num.n - 1 else None
    bend = np.zeros(num.n)  # dt/ds from the last step: the predictor's second-order term
    for _ in range(max_steps):
        y = Jy = None
        predicted = x + step * t + (0.5 * step * step) * bend
        if frozen is not None:
            y = _chord(num, predicted, t, frozen)
        if y is None and frozen is not None:
            corrected = correct(num, predicted, t, jacobian=True)
            y, Jy = corrected if corrected is not None else (None, None)
            frozen.lu = None
        elif y is None:  # the tangent with the point (correct's last matrix)
            corrected = correct(num, predicted, t, tangent=True)
            y, _, t_new, new_sign = corrected if corrected is not None else (None,) * 4
        if y is not None:
            d = y - x
            chord = math.sqrt(d @ d)
            if chord > h:  # strongly curved: shorter step
                step *= 0.9 * h / chord
                continue
        ok = y is not None
        if ok:
            if frozen is not None:
                t_new, new_sign = _frozen_tangent(num, y, Jy, t, frozen)
            ok = t_new @ t > 0.5  # no jump to another branch
        if not ok:
            step /= 2
            if step < h / 64:
                return out, "stalled"
            continue
        if not num.inside(y, INSIDE):
            # halve towards the boundary: keep the farthest point still inside
            s = step
            last = None
            while s > h / 64:
                s /= 2
                z = correct(num, x + s * t, t)
                if z is not None and num.inside(z, INSIDE):
                    last, x = z, z
            if last is not None:
                out.append(np.clip(last, num.lo, num.hi))
            edge = land_on_bound(num, x, t, h)
            if edge is not None:
                out.append(edge)
                x = edge
            if ends is not None:
                ends.append((x, t))
            return out, "left the ranges"
        out.append(y)
        back = y - own[0]
        if len(own) + len(out) > 3 and back @ back < closing:
            out.append(own[0].copy())
            return out, "closed"
        # traced.near(y, 0.5 h), asked only where the walk may have come that near: a point
        # at distance d from every traced point keeps the walk farther than 0.5 h from them
        # for the next d - 0.5 h of its chords (traced does not change during a walk)
        clear -= chord
        if clear <= 0.0:
            clear = traced.distance_bound(y, CLEAR * h) - 0.5 * h
        if clear <= 0.0:
            hits += 1
            if hits >= 3:
                return out, "joined a traced curve"
        else:
            hits = 0
        if crossings is not None:
            if new_sign * sign < 0:
                crossings.append((x, t))
            sign = new_sign or sign
        bend = (t_new - t) / chord
        x, t = y, t_new
        step = min(top, 2 * step)
    return out, "step limit"


def land_on_bound(num: NumericSystem, x: np.ndarray, t: np.ndarray,
                  h: float) -> Optional[np.ndarray]:
    """The point where the curve through x (tangent t) reaches the bound of a range that
    it crosses first going along t, within h/16 of x; None if there is none.

    Newton on F = 0 with that variable fixed at its bound: the walk then ends exactly on
    the face, with no gap, and where the bound is a multiplier's 0 (xi1 = 0) the point
    with -xi is in the ranges too, so the curve goes on from there."""
    with np.errstate(all="ignore"):  # (a variable on its bound, as ux = 1 along a
        # curve, is not what the walk crossed)
        to_lo = np.where((t < 0) & (x - num.lo > INSIDE), (num.lo - x) / t, np.inf)
        to_hi = np.where((t > 0) & (num.hi - x > INSIDE), (num.hi - x) / t, np.inf)
    reach = np.minimum(to_lo, to_hi)
    k = int(np.argmin(reach))
    if not reach[k] < h / 16:
        return None
    bound = num.lo[k] if to_lo[k] <= to_hi[k] else num.hi[k]
    y = x + reach[k] * t
    for _ in range(10):
        f, A = num.FJ(y, extra=1)  # A = [J(y); e_k], F and J from one evaluation
        g = np.append(f, y[k] - bound)
        if np.max(np.abs(g)) < 1e-13:
            break
        A[num.m, k] = 1.0
        # (a step longer than h is no step to a point within h/16: A is singular there, a
        # degenerate crossing of the bound, and least squares takes the step)
        y = y + square_step(A, -g, limit=h)
        if not np.all(np.isfinite(y)):
            return None
    y[k] = bound
    if num.residual(y) > RESIDUAL or not num.inside(y, INSIDE) \
            or np.linalg.norm(y - x) > h / 16 or np.linalg.norm(y - x) < 1e-12:
        return None
    return np.clip(y, num.lo, num.hi)


def trace_curve(num: NumericSystem, x0: np.ndarray, h: float, traced: _Traced,
                max_steps: int = 200000, crossings: Optional[list] = None,
                ends: Optional[list] = None) -> tuple[np.ndarray, list[str]]:
    """The curve through x0, both directions, as one array of points in order."""
    t0 = tangent(num.J(x0), None)
    own = [x0]
    forward, why_f = walk(num, x0, t0, h, traced, own, max_steps, crossings, ends)
    if why_f == "closed":
        return np.array([x0] + forward), [why_f]
    backward, why_b = walk(num, x0, -t0, h, traced, [x0], max_steps, crossings, ends)
    points = backward[::-1] + [x0] + forward
    return np.array(points), [why_f, why_b]


#: a third singular value of J below this share of the largest at a crossing: a second
#: crossing within a step (branch_starts)
THIRD = 1e-2


def seeds_from(num: NumericSystem, groups: list) -> list:
    """For each group (points, starts): its points, then the points on the set that
    Newton reaches from its starts (within 10 steps, in the ranges). The starts of all
    groups in one newton_polish_many (each iteration's cost is mostly fixed: a curve's
    crossings and ends one call each took a fifth of the 3R arm's trace)."""
    sizes = [len(starts) for _, starts in groups]
    reached: list = []
    if sum(sizes):
        with np.errstate(all="ignore"):
            polished = newton_polish_many(
                num, np.vstack([starts for _, starts in groups if len(starts)]), 10)
        reached = accept_many(num, polished)
    out, at = [], 0
    for (points, _), size in zip(groups, sizes):
        out.append(list(points) + [z for z in reached[at:at + size] if z is not None])
        at += size
    return out


def branch_starts(num: NumericSystem, x: np.ndarray, t: np.ndarray, h: float) -> np.ndarray:
    """Starts for Newton towards the other branches through a crossing just after x
    (walking along t), as an array of rows (none where the crossing has no second
    direction).

    Near a simple crossing the Jacobian has a second small singular value; its right
    singular vector v, with t, spans the tangents of both branches. Predict at distances
    3h, 6h and 12h from the crossing in directions of that plane, and project by Newton.
    Where a third singular value is small too (below THIRD of the largest: two crossings
    closer than a step, which the sign of det [J; t] does not see apart), its vector
    spans a third branch's tangent with t, and those directions are tried as well: on the
    3-RPS a circle of multipliers crosses a joint-limit curve 0.008 from where an arc of
    interior singularities leaves it."""
    y = correct(num, x + 0.5 * h * t, t)
    centre = y if y is not None else x
    _, s, vt = np.linalg.svd(num.J(centre), full_matrices=True)
    basis = vt[-2:]
    v = basis.T @ (basis @ t)
    v = basis[0] - (basis[0] @ t) * t if np.linalg.norm(v) < 1e-12 else \
        (lambda w: w - (w @ t) * t)(basis[0] if abs(basis[0] @ t) < abs(basis[1] @ t)
                                    else basis[1])
    if np.linalg.norm(v) < 1e-9:
        return np.zeros((0, num.n))
    v = v / np.linalg.norm(v)
    across = [v]
    # s[k] belongs to vt[k]: with one null direction (J of n - 1 rows), vt[-3] is the
    # third smallest singular value's, s[-2]
    if len(s) == num.n - 1 >= 2 and s[-2] < THIRD * s[0]:
        w = vt[-3] - (vt[-3] @ t) * t - (vt[-3] @ v) * v
        if np.linalg.norm(w) > 1e-9:
            across.append(w / np.linalg.norm(w))
    # at 3h, and at 6h and 12h too: where the branches meet at a small angle, the points
    # 3h out on the other one are within h of the curve walked, and the caller drops them
    # (the 3-RPS lost two short curves so, which a chance seed had found)
    angles = np.linspace(0, np.pi, 7)[1:-1]
    ring = np.array([np.cos(angle) * t + np.sin(angle) * u for u in across for angle in angles])
    # by u, then r, then the angle, then the sign
    rows, scale = zip(*[(i * len(angles) + a, sgn * r * h) for i in range(len(across))
                        for r in (3, 6, 12) for a in range(len(angles)) for sgn in (1.0, -1.0)])
    return centre + np.array(scale)[:, None] * ring[list(rows)]


def end_starts(num: NumericSystem, x: np.ndarray, t: np.ndarray,
               h: float) -> tuple[list, np.ndarray]:
    """Points on the curves that start where a walk left the ranges at x (along t), and
    starts for Newton towards the others:

    - the same configuration with -ξ when a multiplier sits at a bound (ξ1 = 0): the
      system is invariant under ξ -> -ξ, so the curve goes on, in the ranges, there;
    - the other branches through x (a curve leaving through a joint limit meets the
      arc where the joint stays at the limit there): Newton from x + 3h d for
      directions d in the plane of t and the second null direction of J."""
    out = []
    mult = list(num.multipliers)
    if mult and np.any((np.abs(x[mult] - num.lo[mult]) < 1e-6)
                       | (np.abs(x[mult] - num.hi[mult]) < 1e-6)):
        y = x.copy()
        y[mult] = -y[mult]
        z = accept(num, y)
        if z is not None:
            out.append(z)
    _, _, vt = np.linalg.svd(num.J(x), full_matrices=True)
    w = vt[-2] if abs(vt[-2] @ t) < abs(vt[-1] @ t) else vt[-1]
    v = w - (w @ t) * t
    if np.linalg.norm(v) < 1e-9:
        return out, np.zeros((0, num.n))
    v = v / np.linalg.norm(v)
    return out, np.array([x + 3 * h * (np.cos(angle) * t + np.sin(angle) * v)  # not +-t
                          for angle in np.pi / 4 * np.array([1, 2, 3, 5, 6, 7])])


# ----------------------------------------------------------------- faces
class _Section:
    """A system with one more equation, a.(x - x0) = 0 (the interface walk() uses)."""

    def __init__(self, num: NumericSystem, a: np.ndarray, x0: np.ndarray):
        self.num, self.a, self.b = num, a, float(a @ x0)
        self.names, self.lo, self.hi = num.names, num.lo, num.hi
        self.multipliers = num.multipliers

    @property
    def n(self) -> int:
        return self.num.n

    @property
    def m(self) -> int:
        return self.num.m + 1

    def F(self, x: np.ndarray) -> np.ndarray:
        return np.append(self.num.F(x), self.a @ x - self.b)

    def J(self, x: np.ndarray) -> np.ndarray:
        return np.vstack([self.num.J(x), self.a])

    def FJ(self, x: np.ndarray, extra: int = 0) -> tuple[np.ndarray, np.ndarray]:
        f, jac = self.num.FJ(x, extra + 1)
        jac[self.num.m] = self.a
        return np.append(f, self.a @ x - self.b), jac

    def inside(self, x: np.ndarray, tol: float = 1e-9) -> bool:
        return self.num.inside(x, tol)

    def residual(self, x: np.ndarray) -> float:
        return float(np.max(np.abs(self.F(x))))


def face_variable(num: NumericSystem, x: np.ndarray) -> Optional[int]:
    """At a point of local dimension 2: the variable at a bound of its range that has the
    largest share (at least half) of the null space of J, or None."""
    at_bound = np.flatnonzero((np.abs(x - num.lo) < 1e-9) | (np.abs(x - num.hi) < 1e-9))
    if not at_bound.size:
        return None
    null = np.linalg.svd(num.J(x), full_matrices=True)[2][-2:]
    share = np.linalg.norm(null[:, at_bound], axis=0)
    k = int(np.argmax(share))
    return int(at_bound[k]) if share[k] > 0.5 else None


def trace_faces(num: NumericSystem, seeds: list, h: float, traced: _Traced,
                max_restarts: int = 20) -> tuple[list, list]:
    """The curves of rank drop on a face of the ranges (see the module docstring), from
    the seeds of local dimension 2 not on a traced curve yet. (pieces, stop reasons)."""
    q = [k for k in range(num.n) if k not in set(num.multipliers)] or list(range(num.n))
    pieces: list = []
    stops: list = []
    for seed in seeds:
        queue = [(seed, 0)]
        while queue:
            x, restarts = queue.pop()
            if (restarts == 0 and traced.near(x, h)) or local_dimension(num, x) != 2:
                continue
            k = face_variable(num, x)
            if k is None:
                continue
            fixed = np.zeros(num.n)
            fixed[k] = 1.0
            curve, why = trace_curve(_Section(num, fixed, x), x, h, traced)
            stops.extend(why)
            if len(curve) < 2:
                continue
            traced.add(curve)
            if np.ptp(curve[:, q], axis=0).max(initial=0.0) > 1e-6:
                pieces.append(curve)  # not one that moves only the multipliers
            if restarts < max_restarts:  # a stalled end: perhaps another face goes on
                ends = [curve[-1]] if why[0] == "stalled" else []
                if len(why) > 1 and why[1] == "stalled":
                    ends.append(curve[0])
                queue.extend((e, restarts + 1) for e in ends)
    return pieces, stops


# -------------------------------------------------------------- surfaces
SURFACE_POINTS = 3000  # at most this many points cover the surfaces of one trace


def cover_surface(num: NumericSystem, x0: np.ndarray, h: float, covered: _Traced,
                  limit: int = SURFACE_POINTS) -> tuple[np.ndarray, bool]:
    """Points covering the 2-dimensional piece of the set through x0 (observed_dimension
    2), about h apart, in the ranges: from each point, six predictions at distance h in
    its tangent plane (the null space of J); each not within h/2 of a point kept is
    corrected in the tangent coordinates (_patch_point), and kept where it is in the
    ranges, of corank 2 or more (still on the surface), and farther than 0.7 h from
    every point kept (and from those of covered: the surfaces already covered).
    Breadth first, deterministic. (points, complete): complete is False where the limit
    stopped it."""
    kept = np.zeros((max(limit, 1), num.n))
    kept[0] = x0
    count = 1
    frontier = [x0]
    head = 0
    angles = np.linspace(0.0, 2 * np.pi, 7)[:-1]
    tree, in_tree = None, 0  # the points kept, but for the last few, sorted (SortedPoints)

    def crowded(y, r) -> bool:
        nonlocal tree, in_tree
        if count - in_tree > 64:
            tree, in_tree = SortedPoints(kept[:count]), count
        recent = kept[in_tree:count] - y
        return bool(len(recent) and np.min(np.einsum("ij,ij->i", recent, recent)) < r * r) \
            or (tree is not None and tree.any_within(y, r)) or covered.near(y, r)

    with np.errstate(all="ignore"):
        while head < len(frontier) and count < limit:
            x = frontier[head]
            head += 1
            null = np.linalg.svd(num.J(x), full_matrices=True)[2][-2:].T
            for a in angles:
                v = null @ np.array([np.cos(a), np.sin(a)])
                if crowded(x + h * v, 0.5 * h):
                    continue
                y = _patch_point(num, x, null, v, h)
                if y is None or not num.inside(y, INSIDE) or local_dimension(num, y) < 2:
                    continue
                y = np.clip(y, num.lo, num.hi)
                if crowded(y, 0.7 * h):
                    continue
                kept[count] = y
                count += 1
                frontier.append(y)
                if count >= limit:
                    break
    return kept[:count].copy(), head >= len(frontier)


def walked_dimension(num: NumericSystem, piece: np.ndarray, samples: int = 9) -> int:
    """The dimension observed on a walked piece: 1, or the dimension observed (at up to
    three of them) where most of `samples` points spread along it have corank 2 or more
    (a walk on a surface: trace_faces' walks with a variable at its bound may run on
    one)."""
    idx = np.unique(np.linspace(0, len(piece) - 1, min(len(piece), samples)).round().astype(int))
    high, low = [], 0
    for k in idx:  # (each a rank: an SVD, 2 ms at 186 variables) until the answer is 1
        if local_dimension(num, piece[k]) >= 2:
            high.append(k)
        else:
            low += 1
            if 2 * low >= len(idx):  # at most half of them high
                return 1
    if not high:  # (no point sampled)
        return 1
    seen = Counter(observed_dimension(num, piece[k]) for k in high[len(high) // 2:][:3])
    return max(seen.most_common(), key=lambda item: (item[1], item[0]))[0]


def point_dimension(num: NumericSystem, x: np.ndarray) -> int:
    """The corank of J at x where it is 0 or 1, observed_dimension where it is larger."""
    k = local_dimension(num, x)
    return k if k <= 1 else observed_dimension(num, x)


# ------------------------------------------------------------ components
def components(num: NumericSystem, pieces: list, radius: float,
               dims: Optional[list] = None) -> list[int]:
    """Component label of each piece: pieces closer than radius in the configuration
    variables (multipliers left out) are connected; if dims (the dimension observed on
    each piece) is given, only pieces of one dimension (a curve that meets a surface is a
    component of its own: its points are not the surface's), and surfaces closer than
    2 radius (their points are 2 h apart, see cover_surface); labels in order of first
    appearance."""
    if not pieces:
        return []
    q = [k for k in range(num.n) if k not in set(num.multipliers)] or list(range(num.n))
    points = np.vstack([p[:, q] for p in pieces])
    owner = np.concatenate([np.full(len(p), i) for i, p in enumerate(pieces)])
    dims = None if dims is None else np.asarray(dims, dtype=int)
    wide = dims is not None and bool(np.any(dims == 2))
    pairs = _pairs_within(points, owner, 2 * radius if wide else radius)
    a, b = owner[pairs[:, 0]], owner[pairs[:, 1]]
    if dims is not None:
        keep = dims[a] == dims[b]
        if wide:
            near = np.linalg.norm(points[pairs[:, 0]] - points[pairs[:, 1]], axis=1) <= radius
            keep &= near | (dims[a] == 2)
        a, b = a[keep], b[keep]
    return connected(len(pieces), a, b)


def _pairs_within(points: np.ndarray, owner: np.ndarray, radius: float) -> np.ndarray:
    """The pairs (i, j) of points of different owners at distance at most radius, as an
    array of shape (k, 2) (nearby.pairs_within)."""
    pairs = pairs_within(points, radius)
    return pairs[owner[pairs[:, 0]] != owner[pairs[:, 1]]]


def follow(num: NumericSystem, x: np.ndarray, step: float, traced: _Traced,
           stops: Optional[Counter] = None) -> list[np.ndarray]:
    """The curve through x (a point of local dimension 1 not on a traced curve), then the
    curves that meet it: the branches through its crossings (branch_starts) and through
    the points where it leaves the ranges (end_starts), and theirs in turn. Each curve is
    added to traced; the curves in the order they were walked."""
    out: list = []
    queue = [x]
    while queue:  # the seed's curve, then the branches crossing it
        x = queue.pop()
        if traced.near(x, step) or local_dimension(num, x) != 1:
            continue
        crossings: list = []
        ends: list = []
        curve, why = trace_curve(num, x, step, traced, crossings=crossings, ends=ends)
        if stops is not None:
            stops.update(why)
        out.append(curve)
        traced.add(curve)
        groups = [([], branch_starts(num, xc, tc, step)) for xc, tc in crossings] + \
            [end_starts(num, xe, te, step) for xe, te in ends]
        for seeds in seeds_from(num, groups):
            queue.extend(z for z in seeds if not traced.near(z, step))
    return out


# ------------------------------------------------------------------ main
def trace(num: NumericSystem, n_seeds: int = 200, step: float = 0.05, seed: int = 0,
          progress: Optional[Callable] = None) -> TraceResult:
    """Sample, project, measure the dimension, continue curves, find components.

    progress(total) returns an object with update(k) and close(), or None."""
    start = time.perf_counter()
    rng = np.random.default_rng(seed)
    bar = progress(n_seeds) if progress else None
    traced = _Traced(num.n)
    pieces: list[np.ndarray] = []
    stops: Counter = Counter()
    dims: Counter = Counter()
    converged: list[np.ndarray] = []
    face_seeds: list[np.ndarray] = []
    surface_seeds: list[np.ndarray] = []  # seeds on a piece of observed dimension 2
    dimension: Optional[int] = None
    span = np.where(num.hi > num.lo, num.hi - num.lo, 0.0)
    stages = _Stages(num)
    failed: list[int] = []  # the random points whose projection failed
    later: list[np.ndarray] = []  # their two-stage seeds
    reached = 0  # random points from which some way reached the set
    plain = [0, 0]  # projections of the random point itself: tries, successes
    squares = [0, 0]  # of which by Levenberg-Marquardt (numeric.project's fallback)

    def pays(record) -> bool:
        return record[0] < 40 or record[1] * 20 >= record[0]

    def consider(x: np.ndarray) -> None:
        nonlocal dimension
        converged.append(x)
        d = local_dimension(num, x)  # the corank; the dimension observed is counted
        seen = d if d <= 1 else observed_dimension(num, x)
        dims[seen] += 1
        if dimension is None and len(converged) >= 5:
            dimension = dims.most_common(1)[0][0]
        if d == 2 and seen == 1:  # a curve along which the rank drops (see trace_faces)
            face_seeds.append(x)
        elif seen == 2:
            surface_seeds.append(x)
        if dimension != 1 or d != 1 or traced.near(x, step):
            return
        pieces.extend(follow(num, x, step, traced, stops))

    starts = num.lo + rng.random((n_seeds, num.n)) * span  # the stream of one at a time
    projected: dict[int, Optional[np.ndarray]] = {}  # Newton from the start, 20 at once

    def newton_from(i: int) -> Optional[np.ndarray]:
        if i not in projected:
            chunk = range(i, min(i + 20, n_seeds))
            projected.update(zip(chunk, project_many(num, starts[chunk.start:chunk.stop])))
        return projected.pop(i)

    for i in range(n_seeds):
        x0 = starts[i].copy()
        # Two ways from each random point. The projection of the point itself, as before
        # the two-stage seed (Newton, and Levenberg-Marquardt while fewer than 10 of its
        # seeds have converged), its curves traced at once; where it fails, the two-stage seed
        # (on the examples and robots it reaches the set 1.1 to 12 times as often, for
        # less time), kept for after the last random point, so that the
        # curves traced are at least those the first way finds (tracing is order-
        # dependent: on the planar Stewart the seeds taken in one stream missed a
        # curve). Each way while it pays: after 40 tries, at least 1 in 20 reaching the
        # set (on the Panda's section Newton from the point never does, at 56 ms a try,
        # and scipy's least_squares, which the Levenberg-Marquardt replaced, once in 60,
        # at 0.4 s).
        before = len(converged)
        if pays(plain):
            lsq = plain[1] + squares[1] < 10 and pays(squares)
            y = newton_from(i)
            plain[0] += 1
            if y is None and lsq:
                y = project(num, x0, fallback=True, newton=False)
                squares[0] += 1
                squares[1] += y is not None
            elif y is not None:
                plain[1] += 1
            if y is not None:
                consider(y)
        if len(converged) == before:  # the point's own projection found nothing
            failed.append(i)
        else:
            reached += 1
        if bar:
            bar.update(1)
    if failed:  # their two-stage seeds, all at once
        later = [x for x in stages.seed_many(starts[failed]) if x is not None]
        reached += len(later)
    for x in later:
        consider(x)
    if bar:
        bar.close()
    if dims:
        dimension = dims.most_common(1)[0][0]
    else:
        dimension = -1
    if dimension == 1 and not pieces:  # fewer than five seeds converged
        for x in converged:
            if local_dimension(num, x) == 1 and not traced.near(x, step):
                curve, why = trace_curve(num, x, step, traced)
                stops.update(why)
                pieces.append(curve)
                traced.add(curve)
    if dimension == 1 and face_seeds:
        more, why = trace_faces(num, face_seeds, step, traced)
        pieces.extend(more)
        stops.update(why)
    if dimension != 1:
        pts = distinct(num, converged)
        pieces = [p[None, :] for p in pts]
        piece_dims = [point_dimension(num, p) for p in pts]
        if dimension == 0:
            labels = components(num, pieces, DUPLICATE, piece_dims)
            labels = list(range(len(pieces))) if len(set(labels)) == len(pieces) else labels
        else:  # sampled points only: one component per dimension seen
            order: dict[int, int] = {}
            labels = [order.setdefault(d, len(order)) for d in piece_dims]
    else:
        piece_dims = [walked_dimension(num, p) for p in pieces]
        surfaces = _Traced(num.n)  # the surfaces' points: a seed on one is not a new one
        for p, d in zip(pieces, piece_dims):
            if d == 2:
                surfaces.add(p)
        # cover each 2-dimensional piece the seeds reached, its points 2 h apart (a
        # surface has many more points than a curve), SURFACE_POINTS in all; past that
        # limit a seed on a surface not covered yet is a point of it
        budget = SURFACE_POINTS
        for x in surface_seeds:
            if surfaces.near(x, 4 * step):
                continue
            if budget > 0:
                patch, complete = cover_surface(num, x, 2 * step, surfaces, budget)
                budget -= len(patch)
            else:
                patch, complete = x[None, :], False
            stops["covered a surface" if complete else "surface point limit"] += 1
            pieces.append(patch)
            piece_dims.append(2)
            surfaces.add(patch)
        labels = components(num, pieces, 1.5 * step, piece_dims)
    return TraceResult(num.names, pieces, labels, dimension, n_seeds, reached,
                       time.perf_counter() - start, stops, dims, piece_dims)


# ------------------------------------------------------------ output
def progress_bar(enabled: bool):
    """A factory progress(total) for trace(): tqdm on stderr, shown only for runs longer
    than a second, and only when enabled (a terminal, no --quiet)."""
    if not enabled:
        return None

    def make(total: int):
        from tqdm import tqdm
        return tqdm(total=total, desc="seeds", unit="seed", delay=1.0, leave=False,
                    file=__import__("sys").stderr, dynamic_ncols=True)

    return make


_KINDS = {0: ("an isolated point", "isolated points"), 1: ("a curve", "curves"),
          2: ("a surface", "surfaces")}


def components_sentence(result: TraceResult) -> Optional[str]:
    """'4 components: 3 of dimension 1 (curves, 1234 points), 1 of dimension 2 (a
    surface, 2125 points)' where the components do not all have the dimension of the
    set (the most frequent at the seeds); None where they do."""
    dims = result.component_dimensions()
    if set(dims.values()) <= {result.dimension}:
        return None
    points: Counter = Counter()
    for k, (piece, label) in enumerate(zip(result.pieces, result.labels)):
        points[result.piece_dimension(k)] += len(piece)
    count = Counter(dims.values())
    parts = []
    for d in sorted(count):
        one, many = _KINDS.get(d, ("sampled points only", "sampled points only"))
        kind = one if count[d] == 1 else many
        if d == 0:
            parts.append(f"{count[d]} of dimension 0 ({kind})")
        else:
            parts.append(f"{count[d]} of dimension {d} ({kind}, {points[d]} point"
                         f"{'s' if points[d] != 1 else ''})")
    n = result.n_components
    return f"{n} component{'s' if n != 1 else ''}: " + ", ".join(parts)


def column(num: NumericSystem, points: np.ndarray, name: str, angles: dict) -> np.ndarray:
    """The values of a variable, or of an angle (radians, from its cosine and sine)."""
    return named_column(num.names, points, name, angles)


class AngleSum(dict):
    """An angle that is a combination of the system's angles, {angle: coefficient}: a
    mechanism's joint between two bodies whose angles are the variables (a chain of
    parallel axes, a planar loop), j3 = angle(fore) - angle(upper)."""


def system_angles(system) -> dict:
    """The angles a picture or a column may name: each angle of the system whose cosine and
    sine are variables, {name: (cos, sin)}, and each joint angle of a mechanism that is a
    combination of those, {name: AngleSum}."""
    names = set(system.variable_names())
    angles = {a.name: (a.cos, a.sin) for a in system.angles
              if a.cos in names and a.sin in names}
    mech = system.mechanism
    for name, q in (mech.quantities.items() if mech is not None else ()):
        if q.kind != "angle" or q.variables or name in angles or "." in name:
            continue
        terms = q.expr.as_coefficients_dict()  # a linear combination: {symbol: number}
        if terms and all(getattr(t, "name", None) in angles for t in terms):
            angles[name] = AngleSum(sorted((t.name, float(k)) for t, k in terms.items()))
    return angles


def named_column(names, points: np.ndarray, name: str, angles: dict) -> np.ndarray:
    """column() for points whose variables are names, in order (a sweep's results)."""
    names = list(names)
    if name in names:
        return points[:, names.index(name)]
    pair = angles[name]
    if isinstance(pair, AngleSum):  # in (-pi, pi], as atan2's
        total = sum(k * named_column(names, points, a, angles) for a, k in pair.items())
        return np.pi - np.mod(np.pi - total, 2 * np.pi)
    c, s = pair
    return np.arctan2(points[:, names.index(s)], points[:, names.index(c)])


def empty_sentence(seeds: int) -> str:
    """What trace found when no seed reached the solution set (and Φ itself assembles)."""
    return f"no singular configuration found from {seeds} seeds; the set may be empty"


def plot_projection(ax, result: TraceResult, num: NumericSystem, xy: tuple[str, str],
                    angles: dict, title: str) -> None:
    """The projection on xy on matplotlib axes: equal aspect, one colour per component; for
    an empty result, the ranges of xy with the sentence that says so."""
    import matplotlib

    colours = matplotlib.colormaps["tab10"].colors
    for k, (piece, label) in enumerate(zip(result.pieces, result.labels)):
        d = result.piece_dimension(k)
        u = column(num, piece, xy[0], angles)
        v = column(num, piece, xy[1], angles)
        wraps = np.zeros(max(len(u) - 1, 0), dtype=bool)  # where an angle wraps at pi
        for name, w in ((xy[0], u), (xy[1], v)):
            if name in angles:
                wraps |= np.abs(np.diff(w)) > np.pi
        if wraps.any():  # break the line there
            jumps = np.flatnonzero(wraps) + 1
            u, v = np.insert(u, jumps, np.nan), np.insert(v, jumps, np.nan)
        colour = colours[label % len(colours)]
        # a curve that moves only in the other variables projects onto a point: mark it
        extent = max(np.nanmax(u) - np.nanmin(u), np.nanmax(v) - np.nanmin(v)) if len(u) else 0.0
        if d == 1 and result.dimension == 1 and len(piece) > 1 and extent > 1e-9:
            ax.plot(u, v, "-", color=colour, linewidth=1.2)
        else:  # points; a surface's are a cover, not a path
            point = d == 0 or extent <= 1e-9
            ax.plot(u, v, "o", color=colour, markersize=5 if point else 2)
    ax.set_xlabel(xy[0] + (" (rad)" if xy[0] in angles else ""))
    ax.set_ylabel(xy[1] + (" (rad)" if xy[1] in angles else ""))
    ax.grid(True, linewidth=0.3, alpha=0.5)
    if not result.pieces:
        for name, limits in ((xy[0], ax.set_xlim), (xy[1], ax.set_ylim)):
            k = num.index(name) if name in num.names else None
            limits((num.lo[k], num.hi[k]) if k is not None else (-np.pi, np.pi))
        ax.text(0.5, 0.5, empty_sentence(result.seeds_tried).replace("; ", ";\n"),
                transform=ax.transAxes, ha="center", va="center", fontsize=12)
        ax.set_title(f"{title}: no singular configuration found")
    else:
        ax.set_aspect("equal", adjustable="datalim")
        n = result.n_components
        seen = sorted(set(result.component_dimensions().values()))
        dims = (f"dimension {result.dimension}" if seen == [result.dimension] else
                "dimensions " + " and ".join(str(d) for d in seen) if len(seen) > 1 else
                f"dimension {seen[0]}")
        ax.set_title(f"{title}: {n} component{'s' if n != 1 else ''}, {dims}")


def draw(result: TraceResult, num: NumericSystem, xy: tuple[str, str], angles: dict,
         title: str, fmt: str) -> bytes:
    """The picture: the projection on xy, equal aspect, one colour per component; for an
    empty result, the ranges of xy with the sentence that says so."""
    import matplotlib
    from matplotlib.figure import Figure  # no pyplot: no GUI backend, faster import

    matplotlib.rcParams["svg.hashsalt"] = "mbsl"  # reproducible SVG ids
    fig = Figure(figsize=(6.4, 6.4), dpi=100)
    ax = fig.subplots()
    plot_projection(ax, result, num, xy, angles, title)
    fig.tight_layout()
    return figure_bytes(fig, fmt)


def figure_bytes(fig, fmt: str) -> bytes:
    """A figure as PNG, SVG or PDF bytes, with no date or version in it (byte-identical
    across runs)."""
    import io

    buf = io.BytesIO()
    metadata = {"png": {"Software": None}, "svg": {"Date": None, "Creator": None},
                "pdf": {"CreationDate": None, "ModDate": None, "Producer": None,
                        "Creator": None}}.get(fmt)
    fig.savefig(buf, format=fmt, metadata=metadata)
    return buf.getvalue()


def csv_text(result: TraceResult) -> str:
    """Every point with all variables, and its component and curve (1-based)."""
    lines = [",".join(("component", "curve") + result.names)]
    for k, (piece, label) in enumerate(zip(result.pieces, result.labels), start=1):
        for p in piece:
            lines.append(",".join([str(label + 1), str(k)] + [repr(float(v)) for v in p]))
    return "\n".join(lines) + "\n"


# ------------------------------------------------------- which singularity
def limit_causes(system, num: NumericSystem, result: TraceResult, tol: float = 1e-6) -> list:
    """For each traced piece, the joint limits it lies on: [(joint or label, "lower"|"upper"),
    ...], None for a piece of one point (an empty list: an interior singularity, dPhi_z singular with every joint inside its
    limits). The report's method turns a limit into a slack variable whose circle meets
    the singularity set where the joint reaches the limit: a distance limit's slack cosine
    is 0 there (its sine -1 at the lower end, +1 at the upper), an angle limit's slack t
    is 0 (the shifted angle at -alpha or +alpha). A piece is on a limit where most of its
    points are (a curve may cross from one cause to another only at its end points)."""
    names = set(num.names)

    def label(lim) -> str:
        """What the limit is on, as written ('limit j2 in [...]': j2), else its label."""
        return lim.subject or lim.variable or lim.label
    angle_vars = {a.name: (a.cos, a.sin) for a in system.angles}
    values = system.constant_values()
    out = []
    for k, piece in enumerate(result.pieces):
        if len(piece) < 2 or result.piece_dimension(k) != 1:
            # an isolated point (where two limits meet), or a surface: no curve to classify
            out.append(None)
            continue
        causes = []
        for lim in system.limits:
            if lim.kind == "distance":
                if lim.cos_name not in names or lim.sin_name not in names:
                    continue
                c = piece[:, num.index(lim.cos_name)]
                s = piece[:, num.index(lim.sin_name)]
                at = np.abs(c) < tol
                if at.mean() > 0.5:
                    causes.append((label(lim), "upper" if np.median(s[at]) > 0 else "lower"))
                continue
            if lim.sin_name not in names:
                continue
            at = np.abs(piece[:, num.index(lim.sin_name)]) < tol
            if at.mean() <= 0.5:
                continue
            # which end: the sign of the shifted angle theta - mu, theta the limited
            # expression (its angles' combination plus its constant), mu the limit's centre
            mu = _value((lim.lo + lim.hi) / 2, values)
            theta = np.full(int(at.sum()), _value(lim.shift, values))
            known = True
            for angle, k in lim.angle_terms:
                cs = angle_vars.get(angle)
                if cs is None or cs[0] not in names or cs[1] not in names:
                    known = False
                    break
                rows = piece[at]
                theta = theta + k * np.arctan2(rows[:, num.index(cs[1])],
                                               rows[:, num.index(cs[0])])
            if not known:
                causes.append((label(lim), "a"))
                continue
            shifted = np.angle(np.exp(1j * (theta - mu)))
            causes.append((label(lim), "upper" if np.median(shifted) > 0 else "lower"))
        out.append(causes)
    return out


def _value(e, values) -> float:
    import sympy
    return float(sympy.N(sympy.sympify(e).xreplace(values)))


def causes_sentence(causes: list, unit: str) -> str:
    """'35 curves by cause: 1 interior singularity (no joint at a limit), 34 at a joint
    limit (j1: 22, j2: 16, j3: 16; 26 of them at two or more limits)' from limit_causes."""
    from collections import Counter
    curves = [c for c in causes if c is not None]
    interior = sum(1 for c in curves if not c)
    limited = [c for c in curves if c]
    per_joint = Counter(label for c in limited for label in {label for label, _ in c})
    text = (f"{len(curves)} {unit} by cause: {interior} interior singularit"
            f"{'y' if interior == 1 else 'ies'} (no joint at a limit), {len(limited)} at a "
            "joint limit")
    if limited:
        several = sum(1 for c in limited if len(c) > 1)
        text += " (" + ", ".join(f"{k}: {n}" for k, n in sorted(per_joint.items()))
        text += f"; {several} of them at two or more limits)" if several else ")"
    return text
