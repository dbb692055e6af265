"""The 6-UPS Gough-Stewart section, its legs' joints kept (the example with the platform
allowed down to z = 0.2, where a leg can reach its universal's lock: conftest's
UPS_LOCK_REACHABLE), traced as before its speed-up: every curve the trace
found then (tests/traces/gough_stewart_ups.csv: up to 8 points spread along each of its
39 components, in the platform position and the universal joints' angles) is found now,
as a curve of the same dimension, and every point found now is on the set.

Each configuration of the platform has 64 of the 6-UPS's: each universal joint reaches a
leg direction with two pairs of angles, (a, b) and (a + pi, pi - b); the components are
those copies of the section's curve, as far as the seeds reach them. Which copies the
seeds reach depends on the formulation (since the legs' unused frame axes are left out,
114 variables instead of 186, they reach others), so the curves are compared where the
copies agree: the platform's position and each leg's direction w = (sin b, -sin a cos b,
cos a cos b), the same for both pairs of angles."""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from pathlib import Path

import numpy as np
import sympy
import pytest

from conftest import UPS_LOCK_REACHABLE, compile_variant
from mbsl.numeric import RESIDUAL, NumericSystem
from mbsl.trace import trace

REFERENCE = Path(__file__).parent / "traces" / "gough_stewart_ups.csv"


@pytest.fixture(scope="module")
def ups():
    num = NumericSystem.from_system(compile_variant("gough_stewart_ups", *UPS_LOCK_REACHABLE))
    return num, trace(num)


def _reference():
    lines = [l for l in REFERENCE.read_text().splitlines() if not l.startswith("#")]
    names = lines[0].split(",")
    return names, np.array([[float(v) for v in l.split(",")] for l in lines[1:]])


def _pose_and_legs(get) -> np.ndarray:
    """The platform's (x, y) and the six legs' directions, from a column getter."""
    cols = [get("platform_x"), get("platform_y")]
    for i in range(1, 7):
        c1, s1, c2, s2 = (get(f"{k}_u{i}_{j}") for k, j in (("c", 1), ("s", 1), ("c", 2),
                                                            ("s", 2)))
        cols += [s2, -s1 * c2, c1 * c2]
    return np.column_stack(cols)


def test_leg_direction_is_the_same_for_both_pairs_of_angles():
    a, b = 0.4, -0.7
    one = _pose_and_legs(lambda n: np.array([{"c": np.cos, "s": np.sin}[n[0]](
        a if n.endswith("_1") else b)]) if n[0] in "cs" else np.array([0.0]))
    other = _pose_and_legs(lambda n: np.array([{"c": np.cos, "s": np.sin}[n[0]](
        a + np.pi if n.endswith("_1") else np.pi - b)]) if n[0] in "cs" else np.array([0.0]))
    assert np.allclose(one, other)
    assert not np.allclose(one, _pose_and_legs(lambda n: np.array([{"c": np.cos, "s": np.sin}[
        n[0]](a + np.pi if n.endswith("_1") else b)]) if n[0] in "cs" else np.array([0.0])))


def test_every_curve_found_before_is_found(ups):
    num, result = ups
    names, old = _reference()
    new = _pose_and_legs(lambda n: result.points[:, num.index(n)])
    old = _pose_and_legs(lambda n: old[:, names.index(n)])
    # within one step (0.05, the step of both traces) in the max norm over these columns
    far = [k for k, p in enumerate(old) if np.min(np.max(np.abs(new - p), axis=1)) > 0.05]
    assert not far, f"{len(far)} of {len(old)} reference points not near the trace"
    assert result.dimension == 1
    assert set(result.component_dimensions().values()) == {1}
    assert result.n_components >= 39


def test_every_traced_point_is_on_the_set(ups):
    num, result = ups
    assert max(num.residual(x) for x in result.points) < RESIDUAL
    assert all(num.inside(x) for x in result.points)


def test_legs_keep_only_the_axis_their_equations_use(ups):
    """The legs' frames (each through a universal joint) keep their w axis, which the
    strokes multiply, as variables; u and v, which no other equation uses, are left out
    with their definitions, and stand in the legs' orientations as their values: at
    every traced configuration each leg's frame is a rotation whose w points from its
    base joint to the platform's, |B - A| = l."""
    num, result = ups
    system = compile_variant("gough_stewart_ups", *UPS_LOCK_REACHABLE)
    names = set(system.variable_names())
    for i in range(1, 7):
        assert {f"lower{i}_w{a}" for a in "xyz"} <= names
        assert not {f"lower{i}_{c}{a}" for c in "uv" for a in "xyz"} & names
    mech = system.mechanism
    rng = np.random.default_rng(0)
    for x in result.points[rng.choice(len(result.points), 20, replace=False)]:
        values = {sympy.Symbol(n): v for n, v in zip(num.names, x)}
        values.update({sympy.Symbol(c.name): c.value for c in system.constants})
        for i in range(1, 7):
            r = np.array(mech.quantities[f"lower{i}.orientation"].expr.xreplace(values)
                         .evalf(), dtype=float)
            assert np.allclose(r.T @ r, np.eye(3), atol=1e-8) and np.isclose(np.linalg.det(r), 1)
            a = np.array([float(mech.quantities[f"A{i}.{k}"].expr.xreplace(values).evalf())
                          for k in "xyz"])
            b = np.array([float(mech.quantities[f"B{i}.{k}"].expr.xreplace(values).evalf())
                          for k in "xyz"])
            length = x[num.index(f"l{i}")]
            assert np.allclose(a + length * r[:, 2], b, atol=1e-8)
            # and it is the universal joint's Rot(x, J1)·Rot(y, J2), u and v too
            c1, s1, c2, s2 = (x[num.index(f"{k}_u{i}_{j}")] for k, j in
                              (("c", 1), ("s", 1), ("c", 2), ("s", 2)))
            rx = np.array([[1, 0, 0], [0, c1, -s1], [0, s1, c1]])
            ry = np.array([[c2, 0, s2], [0, 1, 0], [-s2, 0, c2]])
            assert np.allclose(r, rx @ ry, atol=1e-8)
