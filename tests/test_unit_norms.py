"""A distance joint's squared length with c² + s² taken as 1 (algebra.reduce_unit_norms).

A leg or rod from a body turned by an angle expands to terms like k·(c² + s²); the
lowering writes them as k, which is exact on the configuration space (the removed part
is a multiple of rows of Φ). Checked here against the same mechanism lowered without the
reduction: equal values wherever the angles are on their circles and the frames are
rotations, different values off them (the reduction happened), fewer terms. A frame's
u·u and u·v are left as they are (the real CUIK was slower on the Gough–Stewart with
them reduced): its legs are the unreduced ones.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy

from conftest import compile_example
import mbsl.algebra as algebra
import mbsl.mechanism.lowering as lowering

# the examples whose legs or rods end on a body turned by an angle (the linear Delta's
# carriages slide, unturned; the Gough–Stewart's platform has a frame of its own)
DISTANCE_EXAMPLES = ["rotary_delta", "planar_stewart_legs"]


def _random_rotation(rng) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def _unit_point(system, rng) -> dict:
    """Random values: every (c, s) pair on its circle, every frame a rotation."""
    names = [v.name for v in system.variables]
    values = {n: rng.uniform(-2, 2) for n in names}
    for n in names:
        if n.startswith("c_") and "s_" + n[2:] in values:
            t = rng.uniform(-np.pi, np.pi)
            values[n], values["s_" + n[2:]] = np.cos(t), np.sin(t)
        if n.endswith("_ux") and n[:-3] + "_wz" in values:
            r = _random_rotation(rng)
            for k, col in enumerate("uvw"):
                for i, axis in enumerate("xyz"):
                    values[f"{n[:-3]}_{col}{axis}"] = r[i, k]
    return values


def _distance_rows(system):
    return [e for e in system.equations if e.kind == "kinematic"
            and e.origin.description.startswith(("leg ", "rod "))]


def _evaluate(expr, values, constants):
    return float(expr.xreplace(constants).xreplace(
        {sympy.Symbol(k): v for k, v in values.items()}))


def _constants(system):
    return {sympy.Symbol(c.name): c.value for c in system.constants}


@pytest.fixture
def unreduced(monkeypatch):
    """compile_example with the reduction switched off."""
    def compile_(name):
        with monkeypatch.context() as m:
            m.setattr(lowering, "reduce_unit_norms", lambda e, *a: e)
            return compile_example(name)
    return compile_


@pytest.mark.parametrize("name", DISTANCE_EXAMPLES)
def test_reduced_lengths_equal_the_full_ones_on_rotations_and_circles(name, unreduced):
    ours, full = compile_example(name), unreduced(name)
    rows, full_rows = _distance_rows(ours), _distance_rows(full)
    assert rows and len(rows) == len(full_rows)
    constants = _constants(ours)
    rng = np.random.default_rng(7)
    fewer = 0
    for row, full_row in zip(rows, full_rows):
        assert row.origin.description == full_row.origin.description
        n, n_full = len(sympy.Add.make_args(row.expr)), len(sympy.Add.make_args(full_row.expr))
        assert n <= n_full
        fewer += n < n_full
        off = 0.0
        for _ in range(20):
            point = _unit_point(ours, rng)
            a, b = _evaluate(row.expr, point, constants), _evaluate(full_row.expr, point,
                                                                    constants)
            assert a == pytest.approx(b, abs=1e-9 * max(1.0, abs(b)))
            # off the circles and rotations (every variable random) they differ
            loose = {k: rng.uniform(-2, 2) for k in point}
            off = max(off, abs(_evaluate(row.expr, loose, constants)
                               - _evaluate(full_row.expr, loose, constants)))
        if n < n_full:
            assert off > 1e-3
    assert fewer == len(rows)  # every leg or rod of these examples is turned at one end


def test_the_other_equations_and_a_frames_legs_are_untouched(unreduced):
    for name in ("gough_stewart", "rotary_delta"):
        ours, full = compile_example(name), unreduced(name)
        keep = [e for e in ours.equations if e.kind != "rank"
                and (name == "gough_stewart" or e not in _distance_rows(ours))]
        full_keep = [e for e in full.equations if e.kind != "rank"
                     and (name == "gough_stewart" or e not in _distance_rows(full))]
        assert [sympy.expand(e.expr) for e in keep] == [sympy.expand(e.expr) for e in full_keep]


def test_rotary_delta_rod_is_linear_in_its_arms_angle():
    for k, row in enumerate(_distance_rows(compile_example("rotary_delta")), 1):
        c, s = sympy.symbols(f"c_q{k} s_q{k}")
        assert sympy.Poly(row.expr, c, s).total_degree() == 1, row.expr


def test_only_whole_groups_with_equal_coefficients_are_replaced():
    c, s, x, k = sympy.symbols("c s x k")
    constants = {k: sympy.Integer(3)}
    reduce = algebra.reduce_unit_norms
    assert reduce(2 * c**2 + 2 * s**2 + x, [(c, s)], {}) == x + 2
    assert reduce(2 * c**2 + 3 * s**2, [(c, s)], {}) == 2 * c**2 + 3 * s**2
    assert reduce(x * c**2 + x * s**2, [(c, s)], {}) == x
    assert reduce(x * c**2 + s**2, [(c, s)], {}) == x * c**2 + s**2
    # equal as numbers, not as written: k*cos(1)^2 + k*sin(1)^2 is k
    e = sympy.expand(k * (sympy.cos(1)**2 + sympy.sin(1)**2) * c**2 + k * s**2)
    out = reduce(e, [(c, s)], constants)
    assert not out.free_symbols & {c, s} and sympy.simplify(out - k) == 0
    # numerically close but not equal: left as written
    near = sympy.expand((k + sympy.Rational(1, 10**9)) * c**2 + k * s**2)
    assert reduce(near, [(c, s)], constants) == near
