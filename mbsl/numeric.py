"""The compiled system as numpy functions: residual and Jacobian, built once.

Polynomial equations (all the compiler emits: CUIK solves polynomial systems) become
arrays of monomials and coefficients, evaluated by a few numpy operations
(_Polynomials); anything else is lambdified.

This is the numerical face of the IR after the passes: the same equations the
cuik target emits (before the cuik-only split of single monomials, which does
not change the solution set), with the user constants replaced by their
values. Only ``mbslc trace`` and ``mbslc check`` import it, so the compiler
itself does not pay for numpy and scipy at start-up.

    num = NumericSystem.from_system(system)
    num.F(x)      # residuals of the equations, shape (m,)
    num.J(x)      # dense Jacobian, shape (m, n)
    project(num, x0)   # the point of the solution set reached from x0, or None

The projection (bounded Gauss-Newton, a bounded Levenberg-Marquardt as fallback) lives
here, not in trace, because both trace's seeds and assembled_configurations use it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Optional, Sequence

import numpy as np
import sympy

from .errors import MbslError
from .ir import PHI_KINDS, System

LARGE = 60  # variables: above, trace's walk reuses LU factors across steps (chord steps)
RESIDUAL = 1e-10  # a point is on the solution set when max |F| is below this
INSIDE = 1e-9  # tolerance on the ranges


def _float(expr, what: str) -> float:
    try:
        value = float(sympy.N(expr, 30))
    except (TypeError, ValueError):
        raise MbslError(f"{what} is not a real number: {expr}") from None
    if not np.isfinite(value):
        raise MbslError(f"{what} is not finite: {expr}")
    return value


def _floats(expr: sympy.Expr) -> sympy.Expr:
    """Constant subexpressions other than plain numbers (sqrt(3), cos(2*pi/9)) as 30-digit
    floats: numpy cannot take the square root of an integer beyond 64 bits, such as the
    norm of an axis written with decimals."""
    def constant(e):
        return e.is_number and not e.is_Atom

    def value(e):
        v = sympy.N(e, 30)
        return v if v.is_Float else e

    return expr.replace(constant, value)


class _Polynomials:
    """Polynomial equations as arrays, evaluated by a few numpy operations whatever their
    number (lambdified code runs one Python operation per term: 50 microseconds for the
    185 equations of the 6-UPS, 100 with its Jacobian, against about 15 here).

    Each distinct monomial is a row of variable indices, a power repeated, padded with
    the index n of a constant 1: its value is the product of x extended by 1 over the row.
    Residual i is the sum of its terms coefficient * monomial (np.bincount by equation);
    the Jacobian's non-zero entries likewise from the terms' derivatives, exact (a power
    e of v gives e * v^(e-1))."""

    def __init__(self, n: int, m: int, terms: list):
        # terms: per equation, [(coefficient, exponents {variable index: power})]
        self.n, self.m = n, m
        monomials: dict = {}

        def monomial(powers: dict) -> int:
            key = tuple(sorted(powers.items()))
            return monomials.setdefault(key, len(monomials))

        f_mon, f_coef, f_count = [], [], []
        j_terms: dict = {}
        for r, eq in enumerate(terms):
            f_count.append(len(eq))
            for coef, powers in eq:
                f_mon.append(monomial(powers))
                f_coef.append(coef)
                for v, e in powers.items():
                    lower = dict(powers)
                    if e == 1:
                        del lower[v]
                    else:
                        lower[v] = e - 1
                    j_terms.setdefault((r, v), []).append((coef * e, monomial(lower)))
        self.rows = np.array([r for r, _ in sorted(j_terms)], dtype=int)
        self.cols = np.array([c for _, c in sorted(j_terms)], dtype=int)
        j_mon, j_coef, j_count = [], [], []
        for key in sorted(j_terms):
            j_count.append(len(j_terms[key]))
            for coef, mon in j_terms[key]:
                j_coef.append(coef)
                j_mon.append(mon)
        degree = max((sum(p for _, p in key) for key in monomials), default=0)
        idx = np.full((len(monomials), max(degree, 1)), n, dtype=int)
        for key, k in monomials.items():
            flat = [v for v, p in key for _ in range(p)]
            idx[k, :len(flat)] = flat
        self.idx = idx
        self.f_mon, self.f_coef = np.array(f_mon, dtype=int), np.array(f_coef, dtype=float)
        self.j_mon, self.j_coef = np.array(j_mon, dtype=int), np.array(j_coef, dtype=float)

        # every term, the residuals' then the Jacobian entries', in one gather and one sum
        self.all_mon = np.concatenate([self.f_mon, self.j_mon])
        self.all_coef = np.concatenate([self.f_coef, self.j_coef])
        self.groups = m + len(j_count)
        self.all_group = np.concatenate([np.repeat(np.arange(m), f_count),
                                         m + np.repeat(np.arange(len(j_count)), j_count)])
        self.columns = [idx[:, k].copy() for k in range(idx.shape[1])]
        self._shifted = np.zeros(0, dtype=int)  # values_many's groups of k rows
        self.ext = np.ones(n + 1)

    def values(self, x: np.ndarray, jacobian: bool = True):
        """(F, the non-zero Jacobian entries or None) at x."""
        ext = self.ext
        ext[:self.n] = x
        mons = ext[self.columns[0]]
        for col in self.columns[1:]:
            mons = mons * ext[col]
        if not jacobian:
            return np.bincount(self.all_group[:len(self.f_mon)],
                               mons[self.f_mon] * self.f_coef, minlength=self.m), None
        out = np.bincount(self.all_group, mons[self.all_mon] * self.all_coef,
                          minlength=self.groups)
        return out[:self.m], out[self.m:]

    def values_many(self, X: np.ndarray):
        """(F, the non-zero Jacobian entries) at each row of X, shapes (k, m) and (k, K)."""
        ext = np.concatenate([X, np.ones((len(X), 1))], axis=1)
        mons = ext[:, self.columns[0]]
        for col in self.columns[1:]:
            mons = mons * ext[:, col]
        terms = mons[:, self.all_mon] * self.all_coef
        k = len(X)  # one bincount for all rows: each row's groups shifted by its own offset
        if len(self._shifted) < k * len(self.all_group):  # (made for the most rows yet)
            self._shifted = (self.all_group + self.groups * np.arange(k)[:, None]).ravel()
        groups = self._shifted[:k * len(self.all_group)]
        out = np.bincount(groups, terms.ravel(), minlength=k * self.groups)
        out = out.reshape(k, self.groups)
        return out[:, :self.m], out[:, self.m:]


def _polynomial_terms(exprs: list, syms: list) -> Optional[list]:
    """Each expression as [(coefficient, {variable index: power})], or None where one is not
    a polynomial in syms with numeric coefficients (lambdify evaluates those)."""
    where = {s: k for k, s in enumerate(syms)}
    out = []
    for e in exprs:
        terms: dict = {}
        for attempt in (e, None):
            if attempt is None:
                attempt = sympy.expand(e)
            ok = True
            terms = {}
            for term in sympy.Add.make_args(attempt):
                coef, rest = term.as_coeff_Mul()
                powers: dict = {}
                for factor in sympy.Mul.make_args(rest):
                    base, exp = factor.as_base_exp()
                    if factor.is_number:
                        coef = coef * factor
                        continue
                    if base not in where or not (exp.is_Integer and exp > 0):
                        ok = False
                        break
                    powers[where[base]] = powers.get(where[base], 0) + int(exp)
                if not ok:
                    break
                if not coef.is_number:
                    ok = False
                    break
                key = tuple(sorted(powers.items()))
                terms[key] = terms.get(key, 0) + coef
            if ok:
                break
        if not ok:
            return None
        eq = []
        for key, coef in terms.items():
            try:
                value = float(sympy.N(coef, 30))
            except (TypeError, ValueError):  # not real: lambdify's path says what is wrong
                return None
            if not np.isfinite(value):
                return None
            if value != 0.0:
                eq.append((value, dict(key)))
        out.append(eq)
    return out


@dataclass
class NumericSystem:
    """Residual and Jacobian of a set of equations over a set of variables."""

    names: tuple[str, ...]  # the variables, in system order
    lo: np.ndarray
    hi: np.ndarray
    equations: tuple[int, ...]  # indices of the equations (in System.equations) in F
    _fj: Callable  # the residuals, then the non-zero Jacobian entries: one call, one cse
    inequalities: tuple = ()  # (function, relation) for "<=" / ">=" equations
    multipliers: tuple[int, ...] = ()  # indices (in names) of the multiplier variables
    _rows: np.ndarray = None  # positions of the non-zero Jacobian entries _fj returns
    _cols: np.ndarray = None
    _f: Optional[Callable] = None  # the residuals alone, for a large system (see from_system)
    _poly: Optional[_Polynomials] = None  # polynomial equations: evaluated without _fj
    _csr: Optional[tuple] = None  # J_sparse's order of the entries and CSR structure
    _normal: Optional[tuple] = None  # normal_matrix's pairs of entries
    _flat: Optional[np.ndarray] = None  # FJ's positions of the entries in J's flat array

    @classmethod
    def from_system(cls, system: System, equations: Optional[Sequence[int]] = None,
                    variables: Optional[Sequence[str]] = None,
                    fixed: Optional[dict] = None) -> "NumericSystem":
        """The equations (indices; default all "=" equations) over the variables
        (default all). ``fixed`` gives values for variables left out."""
        values = {s: sympy.Float(_float(v, f"the constant {s}"), 30)
                  for s, v in system.constant_values().items()}
        if fixed:
            values.update({sympy.Symbol(k): sympy.Float(v, 30) for k, v in fixed.items()})
        if variables is None:
            variables = system.variable_names()
        variables = tuple(variables)
        if equations is None:
            equations = [i for i, e in enumerate(system.equations) if e.relation == "="]
        equations = tuple(equations)
        syms = [sympy.Symbol(n) for n in variables]
        exprs = [_floats(system.equations[i].expr.xreplace(values)) for i in equations]
        free = set().union(*(e.free_symbols for e in exprs)) if exprs else set()
        missing = sorted(s.name for s in free - set(syms))
        if missing:
            raise MbslError("cannot evaluate the system numerically: unknown symbols "
                            + ", ".join(missing))
        terms = _polynomial_terms(exprs, syms)
        poly = fj = f = None
        if terms is not None:  # the usual case: the systems CUIK solves are polynomial
            poly = _Polynomials(len(syms), len(exprs), terms)
            rows, cols = poly.rows, poly.cols
        else:
            # the Jacobian is sparse: lambdify its non-zero entries only, scattered into a
            # dense array at evaluation (a nested-list matrix costs more than the math)
            entries = [(r, c, sympy.diff(e, s)) for r, e in enumerate(exprs)
                       for c, s in enumerate(syms) if s in e.free_symbols]
            entries = [(r, c, d) for r, c, d in entries if d != 0]
            # one function for both: the residual and the Jacobian share their
            # subexpressions (Newton needs both at every point); one call costs less
            fj = sympy.lambdify(syms, list(exprs) + [d for _, _, d in entries],
                                modules="numpy", cse=True)
            # a large system's walk evaluates F alone several times per point (chord
            # steps): there, F by itself costs half of F with J
            f = sympy.lambdify(syms, list(exprs), modules="numpy", cse=True) \
                if len(syms) > LARGE else None
            rows = np.array([r for r, _, _ in entries], dtype=int)
            cols = np.array([c for _, c, _ in entries], dtype=int)
        ineq = []
        for e in system.equations:
            if e.relation != "=":
                ineq.append((sympy.lambdify(syms, _floats(e.expr.xreplace(values)),
                                            modules="numpy"),
                             e.relation))
        by_name = {v.name: v for v in system.variables}
        lo = np.array([_float(by_name[n].lo, f"the lower bound of {n}") for n in variables])
        hi = np.array([_float(by_name[n].hi, f"the upper bound of {n}") for n in variables])
        mult = tuple(k for k, n in enumerate(variables) if by_name[n].kind == "multiplier")
        if not mult and system.rank is None:  # it may hold rank conditions of its own
            mult = _normalized_multipliers(exprs, syms)
        return cls(variables, lo, hi, equations, fj, tuple(ineq), mult, rows, cols, f, poly)

    # ------------------------------------------------------------ evaluation
    @property
    def n(self) -> int:
        return len(self.names)

    @property
    def m(self) -> int:
        return len(self.equations)

    def F(self, x: np.ndarray) -> np.ndarray:
        if self._poly is not None:
            return self._poly.values(np.asarray(x, dtype=float), jacobian=False)[0]
        if self._f is not None:
            return np.array(self._f(*x.tolist()), dtype=float).reshape(-1)
        return np.array(self._fj(*x.tolist())[:self.m], dtype=float).reshape(-1)

    def J(self, x: np.ndarray) -> np.ndarray:
        return self.FJ(x)[1]

    def FJ(self, x: np.ndarray, extra: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """F(x) and J(x) from one evaluation; with extra, J has that many more rows, zero,
        for the caller to fill (the corrector's [J; t] without a copy)."""
        if self._flat is None:  # (a flat scatter: half the time of J[rows, cols] =)
            self._flat = self._rows * self.n + self._cols
        out = np.zeros((self.m + extra) * self.n)
        if self._poly is not None:
            f, entries = self._poly.values(np.asarray(x, dtype=float))
            out[self._flat] = entries
            return f, out.reshape(self.m + extra, self.n)
        values = np.array(self._fj(*x.tolist()), dtype=float).reshape(-1)
        if len(self._rows):
            out[self._flat] = values[self.m:]
        return values[:self.m], out.reshape(self.m + extra, self.n)

    def J_sparse(self, x: np.ndarray):
        """J(x) as a scipy.sparse CSR matrix (736 non-zero entries of 185 x 186 on the
        6-UPS)."""
        from scipy.sparse import csr_matrix
        if self._csr is None:
            order = np.lexsort((self._cols, self._rows))
            indptr = np.searchsorted(self._rows[order], np.arange(self.m + 1))
            self._csr = (order, self._cols[order].astype(np.int32), indptr.astype(np.int32))
        order, indices, indptr = self._csr
        if self._poly is not None:
            entries = self._poly.values(np.asarray(x, dtype=float))[1]
        else:
            entries = np.array(self._fj(*x.tolist()), dtype=float).reshape(-1)[self.m:]
        return csr_matrix((entries[order], indices, indptr), shape=(self.m, self.n))

    def J_entries(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """F(x) and the non-zero entries of J(x), at (_rows, _cols), from one evaluation:
        for a large system's Newton steps and products, without a scipy.sparse matrix (its
        construction and products cost more than the arithmetic at 736 entries)."""
        if self._poly is not None:
            return self._poly.values(np.asarray(x, dtype=float))
        values = np.array(self._fj(*x.tolist()), dtype=float).reshape(-1)
        return values[:self.m], values[self.m:]

    def J_times(self, entries: np.ndarray, v: np.ndarray) -> np.ndarray:
        """J v from J's entries (J_entries)."""
        return np.bincount(self._rows, entries * v[self._cols], minlength=self.m)

    def JT_times(self, entries: np.ndarray, w: np.ndarray) -> np.ndarray:
        """Jᵀ w from J's entries."""
        return np.bincount(self._cols, entries * w[self._rows], minlength=self.n)

    def normal_matrix(self, entries: np.ndarray) -> np.ndarray:
        """J Jᵀ, dense, from J's entries: each product of two entries of one column added
        into its place (the pairs found once)."""
        if self._normal is None:
            order = np.argsort(self._cols, kind="stable")
            bounds = np.searchsorted(self._cols[order], np.arange(self.n + 1))
            ps, qs = [], []
            for j in range(self.n):
                g = order[bounds[j]:bounds[j + 1]]
                ps.append(np.repeat(g, len(g)))
                qs.append(np.tile(g, len(g)))
            p = np.concatenate(ps) if ps else np.zeros(0, dtype=int)
            q = np.concatenate(qs) if qs else np.zeros(0, dtype=int)
            self._normal = (p, q, self._rows[p] * self.m + self._rows[q])
        p, q, target = self._normal
        return np.bincount(target, entries[p] * entries[q],
                           minlength=self.m * self.m).reshape(self.m, self.m)

    def FJ_many(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """FJ at each row of X: F (k, m) and J (k, m, n), from one call of the lambdified
        function on the columns (numpy evaluates each expression for all rows at once)."""
        k = len(X)
        if self._poly is not None:
            f, entries = self._poly.values_many(np.asarray(X, dtype=float))
            jac = np.zeros((k, self.m, self.n))
            jac[:, self._rows, self._cols] = entries
            return f, jac
        values = self._fj(*X.T)
        table = np.empty((len(values), k))
        for i, v in enumerate(values):  # constants come back as scalars
            table[i] = v
        jac = np.zeros((k, self.m, self.n))
        if len(self._rows):
            jac[:, self._rows, self._cols] = table[self.m:].T
        return table[:self.m].T, jac

    def F_many(self, X: np.ndarray) -> np.ndarray:
        """F at each row of X, (k, m): FJ_many's residuals, without its dense Jacobians
        where the equations are polynomials (k x 140 x 141 on the Panda)."""
        if self._poly is not None:
            return self._poly.values_many(np.asarray(X, dtype=float))[0]
        return self.FJ_many(X)[0]

    def index(self, name: str) -> int:
        return self.names.index(name)

    def inside(self, x: np.ndarray, tol: float = 1e-9) -> bool:
        """Within every range (with a tolerance) and satisfying every inequality."""
        if (x < self.lo - tol).any() or (x > self.hi + tol).any():
            return False
        for fn, rel in self.inequalities:
            v = float(fn(*x))
            if (rel == "<=" and v > tol) or (rel == ">=" and v < -tol):
                return False
        return True

    def residual(self, x: np.ndarray) -> float:
        return float(np.max(np.abs(self.F(x)))) if self.m else 0.0


def _normalized_multipliers(exprs, syms) -> tuple[int, ...]:
    """The multipliers of rank conditions written in the system itself (a .cuik file that
    holds them, read with --wrt none), as indices of syms; () if there are none.

    They are the variables of a normalization x1^2 + ... + xk^2 = 1 in which every
    other equation is free (Phi) or linear and homogeneous (dPhi_z^T xi = 0), as the
    rank pass writes them. Negating them then maps solutions to solutions: xi ~ -xi.
    A circle c^2 + s^2 = 1 is no such set (x = l*c + 1 is not homogeneous in c, s),
    nor a point on a circle that the other equations constrain evenly (x*y = 0.2):
    (x, y) and (-x, -y) are two configurations, xi and -xi one."""
    one = sympy.Integer(1)
    best: frozenset = frozenset()
    for e in exprs:
        terms = sympy.Add.make_args(e)
        squares = [t.base for t in terms if t.is_Pow and t.base.is_Symbol and t.exp == 2]
        if len(squares) < 2 or len(terms) != len(squares) + 1 or -one not in terms:
            continue
        chosen = frozenset(squares)
        if len(chosen) > len(best) and all(
                {_degree_in(t, chosen) for t in sympy.Add.make_args(other)} in ({0}, {1})
                for other in exprs if other is not e):
            best = chosen
    return tuple(k for k, s in enumerate(syms) if s in best)


def _degree_in(term: sympy.Expr, variables: frozenset) -> int:
    """The total degree of a product term in the variables (-1: not a polynomial in them)."""
    degree = 0
    for base, exp in term.as_powers_dict().items():
        if base in variables:
            if not (exp.is_Integer and exp > 0):
                return -1
            degree += int(exp)
        elif base.free_symbols & variables:
            return -1
    return degree


# ------------------------------------------- projection onto the solution set
_LAPACK = []


def lapack():
    """scipy.linalg.lapack, imported on first use (mbslc check does not need it)."""
    if not _LAPACK:
        from scipy.linalg import lapack as module
        _LAPACK.append(module)
    return _LAPACK[0]


def solve(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """np.linalg.solve for one square system; for one of more than LARGE rows by LAPACK's
    dgesv directly (the same routine, without numpy's gufunc set-up, and single-threaded:
    numpy's threaded solve took up to 3 ms at 114 x 114 on the loaded 2-core machine,
    dgesv 0.07 ms). A smaller system keeps numpy's (9 against 4.5 microseconds at 25 x 25:
    0.05 s on the 3R arm's trace, where importing scipy.linalg would cost 0.15 s).
    LinAlgError where a is exactly singular, as numpy."""
    if len(a) <= LARGE:
        return np.linalg.solve(a, b)
    _, _, x, info = lapack().dgesv(a, b)
    if info != 0:
        raise np.linalg.LinAlgError("singular matrix")
    return x


def solve_sign(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, float]:
    """a⁻¹ b and the sign of det a; LinAlgError where a is exactly singular. One LU
    factorization (LAPACK's getrf, getrs) for more than LARGE rows; below, numpy's solve
    and slogdet, two factorizations of a small matrix (4,400 tangents on the 3R arm:
    0.04 s more) rather than scipy.linalg's import (0.15 s), as solve."""
    if len(a) <= LARGE:
        return np.linalg.solve(a, b), float(np.linalg.slogdet(a)[0])
    lu, piv, info = lapack().dgetrf(a)
    if info != 0:
        raise np.linalg.LinAlgError("singular matrix")
    return lapack().dgetrs(lu, piv, b)[0], lu_sign(lu, piv)


def lstsq_solution(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """np.linalg.lstsq(a, b, rcond=None)[0], the minimum-norm least-squares solution; for
    a matrix of more than LARGE columns by LAPACK's gelsy (a complete orthogonal
    factorization, QR with column pivoting) at numpy's cut-off (rank: the singular
    values above eps max(m, n) of the largest) instead of the SVD's gelsd: 0.63 against
    2.2 ms at the Panda's 140 x 141, 0.18 against 0.63 at its 74 x 77 configuration rows,
    the same solution to 1e-11 at a regular point (a third of its section's trace was
    least squares, at the degenerate points of its seeds' Newton)."""
    if a.shape[1] <= LARGE:
        return np.linalg.lstsq(a, b, rcond=None)[0]
    from scipy.linalg import lstsq
    return lstsq(a, b, cond=np.finfo(float).eps * max(a.shape), lapack_driver="gelsy",
                 check_finite=False)[0]


def solve_normal(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """solve(a, b) for a symmetric positive definite a (the normal equations J Jᵀ); for
    more than LARGE rows by Cholesky (LAPACK's posv: half of getrf's work). LinAlgError
    where a is not numerically positive definite, as where LU meets a zero pivot (the
    caller then takes least squares)."""
    if len(a) <= LARGE:
        return np.linalg.solve(a, b)
    _, x, info = lapack().dposv(a, b)
    if info != 0:
        raise np.linalg.LinAlgError("not positive definite")
    return x


_RANGES: dict = {}


def lu_sign(lu: np.ndarray, piv: np.ndarray) -> float:
    """The sign of the determinant of the matrix LAPACK's getrf factored into lu, piv."""
    n = len(piv)
    if n not in _RANGES:
        _RANGES[n] = np.arange(n)
    odd = np.count_nonzero(np.diagonal(lu) < 0) + np.count_nonzero(piv != _RANGES[n])
    return -1.0 if odd % 2 else 1.0


def square_step(a: np.ndarray, b: np.ndarray, limit: float = np.inf) -> np.ndarray:
    """The solution of a x = b: by LU (solve) where a is square and x comes out finite
    and within limit (max norm), the least-squares one (lstsq, ten times the time at
    25 x 25) where a is not square or is singular, or numerically so (LU's step beyond
    limit: at a degenerate point, where lstsq cuts the tiny singular values). A Newton
    step on as many equations as variables (the corrector's F = 0 and its hyperplane,
    land_on_bound's F = 0 and the bound)."""
    if a.shape[0] == a.shape[1]:
        try:
            x = solve(a, b)
        except np.linalg.LinAlgError:
            x = None
        if x is not None and np.isfinite(x).all() and not np.abs(x).max() > limit:
            return x
    return lstsq_solution(a, b)


def min_norm_step(jac: np.ndarray, f: np.ndarray) -> np.ndarray:
    """The minimum-norm solution of jac·dx = -f: by the normal equations
    dx = -jacᵀ (jac jacᵀ)⁻¹ f (a 109×110 system: 0.26 ms, against 2.0 ms for the SVD of
    lstsq), checked by its residual; where jac is rank-deficient or ill-conditioned (a
    crossing of branches, a point of the boundary) the SVD's least-squares step. jac may be
    a scipy sparse matrix (a large system's: J Jᵀ from it costs less than the dense
    product); the solves are dense."""
    sparse = hasattr(jac, "toarray")
    m, n = jac.shape
    if 0 < m <= n:
        try:
            normal = jac @ jac.T
            dx = -(jac.T @ solve_normal(normal.toarray() if sparse else normal, f))
        except np.linalg.LinAlgError:
            dx = None
        if dx is not None and np.all(np.isfinite(dx)) and \
                np.linalg.norm(jac @ dx + f) <= 1e-6 * (np.linalg.norm(f) + 1e-300):
            return dx
    return lstsq_solution(jac.toarray() if sparse else jac, -f)


def sparse_min_norm_step(num: NumericSystem, entries: np.ndarray, f: np.ndarray) -> np.ndarray:
    """min_norm_step(J, f) from J's non-zero entries (NumericSystem.J_entries): J Jᵀ
    assembled dense from the entries' products, the products with J and Jᵀ by the entries
    (no scipy.sparse matrix: on the 6-UPS its construction and products cost more than
    the solve); the SVD's least-squares step where the normal equations fail."""
    m, n = num.m, num.n
    if 0 < m <= n:
        try:
            dx = -num.JT_times(entries, solve_normal(num.normal_matrix(entries), f))
        except np.linalg.LinAlgError:
            dx = None
        if dx is not None and np.all(np.isfinite(dx)) and \
                np.linalg.norm(num.J_times(entries, dx) + f) <= 1e-6 * (np.linalg.norm(f) + 1e-300):
            return dx
    jac = np.zeros((m, n))
    jac[num._rows, num._cols] = entries
    return lstsq_solution(jac, -f)


def newton_polish(num: NumericSystem, x: np.ndarray, iterations: int = 8,
                  clip: bool = False, sparse: bool = False) -> np.ndarray:
    """Minimum-norm Newton steps (Gauss-Newton on an under-determined system); with clip,
    each iterate is projected on the ranges (a bounded Gauss-Newton). With sparse (a large
    system), the steps from J's non-zero entries (sparse_min_norm_step: on the 6-UPS the
    dense J Jᵀ cost more than the solve)."""
    for _ in range(iterations):
        if sparse:
            f, entries = num.J_entries(x)
            if np.max(np.abs(f), initial=0.0) < 1e-14:
                break
            dx = sparse_min_norm_step(num, entries, f)
        else:
            f, jac = num.FJ(x)
            if np.max(np.abs(f), initial=0.0) < 1e-14:
                break
            dx = min_norm_step(jac, f)
        x = x + dx
        if clip:
            x = np.clip(x, num.lo, num.hi)
        if not np.all(np.isfinite(x)):
            break
        if np.max(np.abs(dx)) < 1e-15:
            break
    return x


def min_norm_steps(jac: np.ndarray, f: np.ndarray) -> np.ndarray:
    """min_norm_step(jac[r], f[r]) for each r, the normal equations of all rows solved at
    once; a row whose step fails min_norm_step's check gets its lstsq step."""
    m, n = jac.shape[1:]
    if not 0 < m <= n:
        return np.array([min_norm_step(j, v) for j, v in zip(jac, f)]).reshape(len(f), n)
    normal = jac @ jac.transpose(0, 2, 1)
    try:
        w = np.linalg.solve(normal, f[:, :, None])[:, :, 0]
    except np.linalg.LinAlgError:  # some J Jᵀ exactly singular (LU's zero pivot, as
        # slogdet's sign 0): the others solved at once, those left to lstsq below
        w = np.full(f.shape, np.nan)
        regular = np.linalg.slogdet(normal)[0] != 0
        try:
            w[regular] = np.linalg.solve(normal[regular], f[regular][:, :, None])[:, :, 0]
        except np.linalg.LinAlgError:
            pass
    dx = -(jac.transpose(0, 2, 1) @ w[:, :, None])[:, :, 0]
    bad = ~(np.all(np.isfinite(dx), axis=1) & (
        np.linalg.norm((jac @ dx[:, :, None])[:, :, 0] + f, axis=1)
        <= 1e-6 * (np.linalg.norm(f, axis=1) + 1e-300)))
    for r in np.flatnonzero(bad):
        dx[r] = lstsq_solution(jac[r], -f[r])
    return dx


def newton_polish_many(num: NumericSystem, X: np.ndarray, iterations: int = 8,
                       clip: bool = False) -> np.ndarray:
    """newton_polish from each row of X, all rows at once (the same steps, rows stopping
    as newton_polish stops them); for a few hundred starts it costs about what a few
    cost one at a time."""
    X = np.array(X, dtype=float)
    if num.n > LARGE and hasattr(num, "J_entries"):
        return np.array([newton_polish(num, x, iterations, clip, sparse=True)
                         for x in X]).reshape(X.shape)
    if len(X) < 2 or not hasattr(num, "FJ_many"):
        return np.array([newton_polish(num, x, iterations, clip) for x in X]).reshape(X.shape)
    active = np.arange(len(X))
    for _ in range(iterations):
        if not len(active):
            break
        f, jac = num.FJ_many(X[active])
        going = np.max(np.abs(f), axis=1, initial=0.0) >= 1e-14
        if not going.all():
            active, f, jac = active[going], f[going], jac[going]
        if not len(active):
            break
        dx = min_norm_steps(jac, f)
        x = X[active] + dx
        if clip:
            x = np.clip(x, num.lo, num.hi)
        X[active] = x
        finite = np.all(np.isfinite(x), axis=1)
        moving = np.max(np.abs(dx), axis=1) >= 1e-15
        active = active[finite & moving]
    return X


def project_many(num: NumericSystem, X0: np.ndarray) -> list:
    """project(num, x0, fallback=False) for each row of X0, the Newton steps of all rows at
    once."""
    with np.errstate(all="ignore"):
        X = newton_polish_many(num, np.clip(X0, num.lo, num.hi), 25, clip=True)
        return accept_many(num, X)


def accept(num: NumericSystem, x: np.ndarray) -> Optional[np.ndarray]:
    """x (clipped to the ranges) where it is finite, on the set and in the ranges; else None."""
    if np.all(np.isfinite(x)) and num.residual(x) < RESIDUAL and num.inside(x, INSIDE):
        return np.clip(x, num.lo, num.hi)
    return None


def accept_many(num: NumericSystem, X: np.ndarray) -> list:
    """accept() of each row of X, the residuals and ranges of all rows measured at once
    (Newton's points from a crossing's 60 starts: a third of the time their checks one
    by one took); the system's inequalities, where it has any, row by row."""
    X = np.asarray(X, dtype=float)
    if not len(X) or not hasattr(num, "F_many"):
        return [accept(num, x) for x in X]
    ok = np.all(np.isfinite(X), axis=1)
    if num.m:
        with np.errstate(all="ignore"):
            f = num.F_many(np.where(ok[:, None], X, 0.0))
        ok &= np.max(np.abs(f), axis=1) < RESIDUAL
    ok &= np.all((X >= num.lo - INSIDE) & (X <= num.hi + INSIDE), axis=1)
    return [np.clip(x, num.lo, num.hi) if good and (not num.inequalities or
                                                     num.inside(x, INSIDE)) else None
            for x, good in zip(X, ok)]


def _across_sign(num: NumericSystem, y: np.ndarray) -> np.ndarray:
    """y, or y with -ξ where its first multiplier is below its bound 0: the ranges fix ξ's
    sign (ξ1 >= 0), and the system is invariant under ξ -> -ξ (|F| is the same there), so
    a step across ξ1 = 0 lands on the same configuration with the other sign. (Clipped at
    ξ1 = 0 instead, a descent stalls there on the four-bar, |F| at 0.23.)"""
    mult = list(num.multipliers)
    if mult and num.lo[mult[0]] == 0.0 and y[mult[0]] < 0.0:
        y = y.copy()
        y[mult] = -y[mult]
    return y


def descend(num: NumericSystem, x0: np.ndarray, evaluations: int = 50) -> np.ndarray:
    """A bounded Levenberg-Marquardt from x0 towards min |F|² over the ranges: the point
    reached after `evaluations` evaluations of F and J (fewer where F vanishes).

    Each step is -D Jₛᵀ(Jₛ Jₛᵀ + μ I)⁻¹ F with Jₛ = J D, D the inverse of J's largest
    column norms so far (as least_squares' x_scale="jac"), clipped to the ranges; a
    variable at a bound whose gradient points out of its range is held there (its column
    left out), so that a clipped step still descends. A step is taken where it lowers
    |F|, and μ falls by 3; else μ doubles, and doubles faster while steps keep failing
    (Nielsen's rule). A step across the bound ξ1 = 0 of the multipliers goes to -ξ
    (_across_sign) instead of stopping there. The m x m form from J's entries
    (normal_matrix) costs about what a Newton step costs, at any size."""
    lo, hi = num.lo, num.hi
    cols = num._cols
    x = np.clip(x0, lo, hi)
    f, entries = num.J_entries(x)
    cost = f @ f
    norms = np.zeros(num.n)  # the largest column norms of J seen
    eye = np.eye(num.m)
    mu, nu = None, 2.0
    for _ in range(evaluations - 1):
        if not np.isfinite(cost) or np.max(np.abs(f), initial=0.0) < 1e-14:
            break
        g = num.JT_times(entries, f)
        held = (hi <= lo) | ((x <= lo) & (g > 0)) | ((x >= hi) & (g < 0))
        norms = np.maximum(norms, np.sqrt(np.bincount(cols, entries * entries,
                                                      minlength=num.n)))
        d = np.where(held | (norms == 0), 0.0, 1.0 / np.where(norms > 0, norms, 1.0))
        scaled = entries * d[cols]
        normal = num.normal_matrix(scaled)
        if mu is None:
            mu = 1e-3 * max(float(np.max(np.diagonal(normal), initial=0.0)), 1e-12)
        try:
            step = -d * num.JT_times(scaled, solve(normal + mu * eye, f))
        except np.linalg.LinAlgError:
            step = None
        if step is None or not np.all(np.isfinite(step)):
            mu *= nu
            nu *= 2
            continue
        y = np.clip(_across_sign(num, x + step), lo, hi)
        fy, ey = num.J_entries(y)
        trial = fy @ fy
        if trial < cost:  # (False for nan)
            x, f, entries, cost = y, fy, ey, trial
            mu, nu = mu / 3, 2.0
        else:
            mu *= nu
            nu *= 2
    return x


def project(num: NumericSystem, x0: np.ndarray, fallback: bool = True,
            newton: bool = True, interior: bool = False) -> Optional[np.ndarray]:
    """The point of the solution set reached from x0, or None.

    First a bounded Gauss-Newton (minimum-norm Newton steps, each iterate projected on
    the ranges: cheap, under a millisecond); if it fails and fallback is set, the bounded
    Levenberg-Marquardt of descend (50 evaluations), polished by Newton where it got
    |F| below 1e-3. It replaces scipy's trust-region least_squares (25 evaluations):
    from the random starts where Newton fails it reaches the set as often or more often
    on 8 of 10 examples (the four-bar 60 of 60 against 28, the 6-UPS 38 against 10; the
    rotary Delta 10 against 14, the 3-RPS 25 against 31), at a twentieth to a fortieth of
    the time, and without SciPy's optimize module (0.06 s of import). Without newton,
    the fallback alone (the caller has tried Newton from x0).

    With interior, the fallback is scipy's least_squares instead (trust-region
    reflective, 25 evaluations), as assembled_configurations needs: descend holds a
    variable at a bound its gradient points across, and so ends at a bound from most
    starts (the Trisector: 194 of 200, none inside), where a configuration of a joint at
    its limit is not generic; least_squares' reflective steps end inside."""
    with np.errstate(all="ignore"):
        if newton:
            x = accept(num, newton_polish(num, np.clip(x0, num.lo, num.hi), 25, clip=True))
            if x is not None or not fallback:
                return x
        x = _least_squares(num, x0) if interior else descend(num, x0)
        if x is None or not np.all(np.isfinite(x)) or num.residual(x) > 1e-3:
            return None
        return accept(num, newton_polish(num, x))


def _least_squares(num: NumericSystem, x0: np.ndarray) -> Optional[np.ndarray]:
    """scipy's bounded least_squares from x0 (25 evaluations), or None where it fails."""
    from scipy.optimize import least_squares
    lo, hi = num.lo, num.hi
    wide = np.where(hi > lo, hi, lo + 1e-12)  # least_squares needs lo < hi
    try:
        return least_squares(num.F, np.clip(x0, lo, wide), jac=num.J, bounds=(lo, wide),
                             method="trf", x_scale="jac", max_nfev=25).x
    except (ValueError, np.linalg.LinAlgError, FloatingPointError):
        return None


def phi_indices(system: System) -> tuple[list[int], list[str]]:
    """The equations of Φ (the "=" ones of PHI_KINDS) and the configuration variables q."""
    phi = [i for i, e in enumerate(system.equations)
           if e.kind in PHI_KINDS and e.relation == "="]
    q = [v.name for v in system.variables if v.kind not in ("multiplier", "aux")]
    return phi, q


def assembled_configurations(system: System, count: int = 5, tries: int = 400,
                             seed: int = 0, circles: bool = False
                             ) -> tuple[Optional[NumericSystem], list]:
    """Up to count assembled configurations (points of Φ = 0 in the ranges, q only) from
    random starts; (Φ as a NumericSystem, the points). Deterministic: a fixed seed.

    The least-squares fallback where Newton fails only for the first 50 starts: a
    mechanism that does not assemble costs little. Configurations strictly inside
    the ranges come first: one with a variable at a bound (a joint at its limit, t = 0) is
    not generic, and dΦ_z loses a rank there legitimately.

    With circles, each start puts every angle's cosine and sine on its circle, and a
    cosine or sine at ±1 does not count as at a bound (the circle bounds it, not a
    limit: a parallelogram's coupler keeps cos = 1 on all of its motion)."""
    phi, q = phi_indices(system)
    if not phi or not q:
        return None, []
    num = NumericSystem.from_system(system, equations=phi, variables=q)
    rng = np.random.default_rng(seed)
    span = num.hi - num.lo
    margin = 1e-6 * np.maximum(span, 1e-300)
    found = []
    boundary = []
    free = span == 0
    pairs = []
    if circles:
        kinds = {v.name: v.kind for v in system.variables}
        free = free | np.array([kinds[n] in ("cos", "sin") for n in num.names])
        pairs = [(num.index(a.cos), num.index(a.sin)) for a in system.angles
                 if a.cos in num.names and a.sin in num.names]
    for k in range(tries):
        x0 = num.lo + rng.random(num.n) * span
        for i, j in pairs:
            t = rng.random() * 2 * np.pi
            x0[i], x0[j] = np.cos(t), np.sin(t)
        x = project(num, x0, fallback=k < 50, interior=True)
        if x is not None:
            inside = bool(np.all((x - num.lo > margin) | free)
                          and np.all((num.hi - x > margin) | free))
            (found if inside else boundary).append(x)
            if len(found) >= count:
                break
    return num, (found or boundary[:count])


def numeric_rank(matrix: np.ndarray, rtol: float = 1e-8) -> int:
    """Numerical rank: singular values above rtol times the largest (absolute 1e-12 floor)."""
    if matrix.size == 0:
        return 0
    sv = np.linalg.svd(matrix, compute_uv=False)
    if sv[0] == 0:
        return 0
    return int(np.sum(sv > max(rtol * sv[0], 1e-12)))
