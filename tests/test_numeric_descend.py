"""project()'s fallback, the bounded Levenberg-Marquardt of numeric.descend, which replaced
scipy's least_squares: from the random starts where Newton fails it reaches the set (the
counts least_squares reached there are the floor, on the examples where the
Levenberg-Marquardt does at least as well), every point it returns is on the set and in
the ranges, and it never leaves the ranges on the way."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import compile_example
from mbsl.numeric import RESIDUAL, NumericSystem, descend, project, project_many


def _newton_failures(num: NumericSystem, count: int = 60) -> list:
    """The first `count` of 200 random starts (trace's stream, seed 0) that Newton alone
    does not bring onto the set."""
    rng = np.random.default_rng(0)
    span = np.where(num.hi > num.lo, num.hi - num.lo, 0.0)
    starts = num.lo + rng.random((200, num.n)) * span
    return [s for s, y in zip(starts, project_many(num, starts)) if y is None][:count]


# least_squares (trust-region reflective, 25 evaluations) reached 56, 28, 49 and 41 of them
@pytest.mark.parametrize("name, floor", [("three_r", 56), ("four_bar", 28),
                                         ("five_bar_joints", 49), ("planar_stewart_legs", 41)])
def test_fallback_reaches_the_set_where_newton_fails(name, floor):
    num = NumericSystem.from_system(compile_example(name))
    failures = _newton_failures(num)
    assert len(failures) >= 40
    reached = [project(num, s, newton=False) for s in failures]
    found = [y for y in reached if y is not None]
    assert len(found) >= floor
    for y in found:
        assert num.residual(y) < RESIDUAL
        assert num.inside(y, 1e-9)


def test_descent_stays_in_the_ranges_and_lowers_the_residual():
    num = NumericSystem.from_system(compile_example("three_rrr"))
    for s in _newton_failures(num, 10):
        with np.errstate(all="ignore"):
            x = descend(num, s)
        assert np.all(x >= num.lo) and np.all(x <= num.hi)
        assert num.residual(x) <= num.residual(np.clip(s, num.lo, num.hi))


def test_a_step_across_xi1_zero_goes_to_minus_xi():
    # the four-bar's ranges hold xi1 >= 0: clipped there, the descent stalled at |F| 0.23
    num = NumericSystem.from_system(compile_example("four_bar"))
    mult = list(num.multipliers)
    assert mult and num.lo[mult[0]] == 0.0
    reached = [project(num, s, newton=False) for s in _newton_failures(num, 20)]
    assert sum(y is not None for y in reached) >= 18
    assert all(y[mult[0]] >= 0 for y in reached if y is not None)
