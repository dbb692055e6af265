"""The trace's shortcuts give what the long way gives.

- the walk asks "near a traced curve?" only where it may have come that near (the
  distance to the traced points, less the chords walked since): the trace is the same
  byte for byte whatever the distance up to which it measures;
- the corrector's tangent comes from its last Newton step's matrix: the tangent and the
  orientation sign of the point it returns, as computed there anew;
- the two-stage seeds, Newton from a curve's crossings and ends: all rows at once, the
  same points as one at a time.
"""

from __future__ import annotations

import numpy as np
import pytest

from conftest import compile_example
from mbsl import trace as trace_module
from mbsl.numeric import NumericSystem
from mbsl.trace import (_Stages, _tangent_sign, _Traced, correct, csv_text, end_starts,
                        seeds_from, trace, walk)


@pytest.fixture(scope="module")
def three_r():
    num = NumericSystem.from_system(compile_example("three_r"))
    return num, trace(num, n_seeds=60, step=0.05, seed=1)


@pytest.mark.parametrize("clear", [1.0, 16.0])
def test_the_walk_measures_the_traced_distance_less_often_not_differently(
        three_r, clear, monkeypatch):
    num, result = three_r
    monkeypatch.setattr(trace_module, "CLEAR", clear)  # the default is 4
    again = trace(num, n_seeds=60, step=0.05, seed=1)
    assert csv_text(again) == csv_text(result)


@pytest.mark.parametrize("clear", [1.0, 4.0, 16.0])
def test_a_walk_onto_a_traced_curve_stops_where_the_plain_query_stops_it(
        three_r, clear, monkeypatch):
    """The second half of a curve traced, a walk from its first half along it: it runs
    farther than CLEAR h from the traced points (not measured), then onto them, and
    stops at its third point within 0.5 h of them, as traced.near at every step did."""
    num, result = three_r
    monkeypatch.setattr(trace_module, "CLEAR", clear)
    piece = max(result.pieces, key=len)
    assert len(piece) > 80
    traced = _Traced(num.n)
    traced.add(piece[60:])
    x0 = piece[5]
    t0 = piece[6] - piece[4]
    t0, _ = _tangent_sign(num.J(x0), t0 / np.linalg.norm(t0))
    out, why = walk(num, x0, t0, 0.05, traced, [x0], 1000)
    assert why == "joined a traced curve"
    near = [traced.near(y, 0.025) for y in out]
    assert near[-3:] == [True] * 3 and not any(
        near[k] and near[k + 1] and near[k + 2] for k in range(len(out) - 3))
    assert min(traced.distance_bound(y, 1.0) for y in out[:10]) > 4 * 0.05  # not measured


def test_the_corrector_returns_the_tangent_and_sign_at_its_point(three_r):
    num, result = three_r
    checked = 0
    for piece in result.pieces:
        for p in piece[5:-5:15]:
            t, _ = _tangent_sign(num.J(p), None)
            for h in (0.05, 1e-7):  # a step of a walk; one that Newton corrects at once
                out = correct(num, p + h * t, t, tangent=True)
                assert out is not None
                y, J, t_new, sign = out
                assert np.max(np.abs(num.F(y))) < 1e-12
                assert np.allclose(J, num.J(y), rtol=0, atol=0)
                exact, exact_sign = _tangent_sign(J, t)  # at y itself
                assert np.linalg.norm(t_new) == pytest.approx(1.0, abs=1e-12)
                assert t_new @ t > 0
                assert np.max(np.abs(t_new - exact)) < 1e-5, np.max(np.abs(t_new - exact))
                assert sign == exact_sign != 0
                plain = correct(num, p + h * t, t, jacobian=True)
                assert np.allclose(plain[0], y, rtol=0, atol=1e-13)
                checked += 1
    assert checked > 50


class _Bilinear:
    """x (1 + y) = 1: linear in x, so one Newton step along x lands exactly on the
    curve, however long; J = [1 + y, x] changes along it all the same."""
    n, m = 2, 1

    def FJ(self, x, extra=0):
        jac = np.zeros((1 + extra, 2))
        jac[0] = [1 + x[1], x[0]]
        return np.array([x[0] * (1 + x[1]) - 1]), jac


def test_a_long_last_step_takes_the_tangent_at_the_point_reached():
    """From (0.5, 0.25), with the hyperplane y = 0.25, one step of 0.3 reaches (0.8,
    0.25): the tangent is that point's, (-0.8, 1.25) normalized, not the one of the
    step's matrix at the start, (-0.5, 1.25)."""
    y, J, t, sign = correct(_Bilinear(), np.array([0.5, 0.25]), np.array([0.0, 1.0]),
                            tangent=True)
    assert np.allclose(y, [0.8, 0.25], atol=1e-15)
    assert np.allclose(t, np.array([-0.8, 1.25]) / np.hypot(0.8, 1.25), atol=1e-12)
    assert sign == np.sign(np.linalg.det(np.vstack([J, t]))) != 0


@pytest.mark.parametrize("example", ["planar_stewart", "four_bar", "three_rrr",
                                     "five_bar_joints", "three_r"])
def test_two_stage_seeds_at_once_are_those_one_at_a_time(example):
    """Row by row the same points, but for a few: where the rank rows' matrix has two
    nearly equal smallest singular values at the configuration reached (the same to
    1e-13 both ways; 17 of the 3R arm's 100 starts here, 1 of the planar Stewart's), the
    SVD's choice of ξ, hence the point Newton reaches, turns on the last bits; each is a
    point of the set. A batch's rows are its rows alone: the same points in any order
    and in any company."""
    num = NumericSystem.from_system(compile_example(example))
    stages = _Stages(num)
    assert stages.usable
    rng = np.random.default_rng(2)
    starts = num.lo + rng.random((100, num.n)) * (num.hi - num.lo)
    together = stages.seed_many(starts)
    alone = [stages.seed(x) for x in starts]
    found = sum(z is not None for z in together)
    assert found >= 80 and abs(found - sum(z is not None for z in alone)) <= 3
    same = [a is not None and b is not None and np.max(np.abs(a - b)) < 1e-9
            for a, b in zip(together, alone)]
    assert sum(same) >= 75
    first = num.multipliers[0]
    for z in together:
        if z is not None:
            assert np.max(np.abs(num.F(z))) < 1e-10 and z[first] >= 0
            assert np.all((z >= num.lo) & (z <= num.hi))
    order = rng.permutation(100)
    for rows in (order, order[:7], order[50:51]):
        for k, a in zip(rows, stages.seed_many(starts[rows])):
            if same[k]:
                assert np.max(np.abs(a - together[k])) < 1e-9


def test_newton_from_all_crossings_and_ends_at_once_is_each_alone(three_r):
    num, result = three_r
    groups = []
    for piece in result.pieces[:6]:
        for x, t in ((piece[0], piece[1] - piece[0]), (piece[-1], piece[-1] - piece[-2])):
            groups.append(end_starts(num, x, t / np.linalg.norm(t), 0.05))
    groups.append(([], np.zeros((0, num.n))))  # a crossing without a second direction
    together = seeds_from(num, groups)
    assert len(together) == len(groups) and together[-1] == []
    assert sum(len(s) for s in together) > 20
    for group, seeds in zip(groups, together):
        alone = seeds_from(num, [group])[0]
        assert len(alone) == len(seeds)
        for a, b in zip(alone, seeds):
            assert np.max(np.abs(a - b)) < 1e-12
