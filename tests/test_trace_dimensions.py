"""Honest dimensions (issue 16): the dimension trace observes on each component.

The rotary Delta with its arms free (the example before it had arm limits) has a
self-motion: with every arm at cos q = -(R - r)/la = -0.6 the elbows sit above the
platform's attachment points, the three forearms are one vector, and the platform
moves on a sphere with the arms fixed. Cut at P.z = -0.9 that is a circle of platform
positions, and dPhi_z (three equal rows) has rank 1: its left null space, the
multipliers with xi1 + xi2 + xi3 = 0, is a circle. The singular set has a component of
dimension 2 there, beside the curves of the forward singularities.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # small matrices: one thread is fastest

import numpy as np
import pytest

from conftest import EXAMPLES, compile_example
from mbsl.driver import compile_text
from mbsl.numeric import NumericSystem
from mbsl.trace import local_dimension, observed_dimension, trace

FREE_DELTA = """\
mechanism free_delta
spatial
const R = 0.5, r = 0.2, la = 0.5, lb = 1.1
const a1 = pi/2, a2 = 7*pi/6, a3 = 11*pi/6
body arm1, arm2, arm3, platform translating
revolute q1: ground(R*cos(a1), R*sin(a1), 0) -- arm1(0, 0, 0) axis (-sin(a1), cos(a1), 0)
revolute q2: ground(R*cos(a2), R*sin(a2), 0) -- arm2(0, 0, 0) axis (-sin(a2), cos(a2), 0)
revolute q3: ground(R*cos(a3), R*sin(a3), 0) -- arm3(0, 0, 0) axis (-sin(a3), cos(a3), 0)
rod f1: arm1(la*cos(a1), la*sin(a1), 0) -- platform(r*cos(a1), r*sin(a1), 0) length lb
rod f2: arm2(la*cos(a2), la*sin(a2), 0) -- platform(r*cos(a2), r*sin(a2), 0) length lb
rod f3: arm3(la*cos(a3), la*sin(a3), 0) -- platform(r*cos(a3), r*sin(a3), 0) length lb
point P = platform(0, 0, 0)
input q1, q2, q3
output P
singular wrt inputs
section P.z = -0.9
"""

# the self-motion cut at P.z = -0.9: arms at cos q = -0.6, sin q = 0.8 (elbows 0.4 below
# the base plane), the platform 0.5 below the elbows, so |P_xy|^2 = lb^2 - 0.5^2
SELF_RADIUS = np.sqrt(1.1 ** 2 - 0.5 ** 2)


@pytest.fixture(scope="module")
def free_delta():
    num = NumericSystem.from_system(compile_text(FREE_DELTA, "free_delta.mbs"))
    return num, trace(num, n_seeds=200, step=0.05, seed=0)


def self_motion_point(num, theta: float, xi) -> np.ndarray:
    values = {"P_x": SELF_RADIUS * np.cos(theta), "P_y": SELF_RADIUS * np.sin(theta),
              "P_z": -0.9}
    for k in (1, 2, 3):
        values[f"c_q{k}"], values[f"s_q{k}"] = -0.6, 0.8
    xi = np.asarray(xi, dtype=float) / np.linalg.norm(xi)
    values.update({f"xi{k}": xi[k - 1] for k in (1, 2, 3)})
    x = np.zeros(num.n)
    for name, v in values.items():
        x[num.index(name)] = v
    return x


def test_observed_dimension_is_two_on_the_self_motion(free_delta):
    num, _ = free_delta
    for theta, xi in ((0.3, (1, -0.5, -0.5)), (2.0, (0.2, 0.7, -0.9)), (-1.2, (0, 1, -1))):
        x = self_motion_point(num, theta, xi)
        assert num.residual(x) < 1e-12
        assert local_dimension(num, x) == 2
        assert observed_dimension(num, x) == 2
        # dPhi_z has three equal rows there: rank 1, two ranks lost
        dz = num.J(x)[:3][:, [num.index(n) for n in ("P_x", "P_y", "P_z")]]
        assert np.linalg.matrix_rank(dz, tol=1e-10) == 1


def test_observed_dimension_is_one_where_the_rank_drops_along_a_curve():
    # the planar Stewart's legs at two limits at once: corank 2 along curves of the
    # set, which are curves (trace walks them on a face of the ranges)
    num = NumericSystem.from_system(compile_example("planar_stewart"))
    result = trace(num, n_seeds=60, step=0.05, seed=0)
    dropped = [x for p in result.pieces for x in p[::7] if local_dimension(num, x) == 2]
    assert len(dropped) > 10
    assert all(observed_dimension(num, x) == 1 for x in dropped[:12])
    assert set(result.piece_dimensions) == {1}
    assert set(result.component_dimensions().values()) == {1}


def test_trace_reports_the_surface_apart_from_the_curves(free_delta):
    num, result = free_delta
    dims = result.component_dimensions()
    assert sorted(set(dims.values())) == [1, 2]
    assert list(dims.values()).count(2) == 1
    on = {n: num.index(n) for n in ("P_x", "P_y", "P_z", "c_q1", "c_q2", "c_q3")}
    surface = np.vstack([p for k, p in enumerate(result.pieces)
                         if result.piece_dimension(k) == 2])
    assert len(surface) > 500
    # every point of the surface is on the self-motion: arms at cos q = -0.6, the
    # platform on the circle, the multipliers summing to 0
    assert np.all(np.abs(surface[:, [on["c_q1"], on["c_q2"], on["c_q3"]]] + 0.6) < 1e-8)
    assert np.allclose(np.hypot(surface[:, on["P_x"]], surface[:, on["P_y"]]), SELF_RADIUS,
                       atol=1e-8)
    xi = surface[:, list(num.multipliers)]
    assert np.all(np.abs(xi.sum(axis=1)) < 1e-8)
    # it covers the circle of configurations and the half circle of multipliers (xi1 >= 0,
    # at most sqrt(2/3) where xi2 = xi3), its points 2 h = 0.1 apart
    angles = np.arctan2(surface[:, on["P_y"]], surface[:, on["P_x"]])
    assert np.max(np.diff(np.sort(angles))) < 0.2 and np.ptp(angles) > 2 * np.pi - 0.2
    assert xi[:, 0].max() > np.sqrt(2 / 3) - 0.05 and xi[:, 0].min() < 0.05
    # a curve meets it at most at its end points
    for k, p in enumerate(result.pieces):
        if result.piece_dimension(k) == 1:
            on_it = np.all(np.abs(p[:, [on["c_q1"], on["c_q2"], on["c_q3"]]] + 0.6) < 1e-8,
                           axis=1)
            assert not on_it[1:-1].any()


def test_cli_trace_names_each_dimension_and_warns(mbslc, tmp_path):
    path = tmp_path / "free_delta.mbs"
    path.write_text(FREE_DELTA)
    code, out, err = mbslc("trace", str(path), "--csv", str(tmp_path / "t.csv"))
    assert code == 0
    assert "of dimension 1 (curves, " in out
    assert "1 of dimension 2 (a surface, " in out
    assert "curves and 1 surface from" in out
    assert "free_delta.mbs:15:1: warning: the set has a component of dimension 2" in err
    assert "CUIK must cover it with boxes" in err
    _, again, _ = mbslc("trace", str(path), "--csv", str(tmp_path / "u.csv"))
    strip = lambda s: s.split(" seeds, ")[0]
    assert strip(again) == strip(out)
    assert (tmp_path / "t.csv").read_bytes() == (tmp_path / "u.csv").read_bytes()


# ------------------------------------------------------------- the example, fixed
def test_the_example_with_its_arm_limits_has_no_surface(mbslc):
    """examples/rotary_delta.mbs limits its arms to [-pi/3, pi/2]: the self-motion (cos q
    = -0.6, q = +-127 degrees) is outside, and so are the forward singularities at this
    height; the set is the workspace boundary, an arm straight down."""
    system = compile_example("rotary_delta")
    num = NumericSystem.from_system(system)
    result = trace(num, n_seeds=200, step=0.05, seed=0)
    assert result.n_components == 1 and set(result.dimensions) == {1}
    assert set(result.piece_dimensions) == {1}
    points = result.points
    assert len(points) > 500
    # the free arms' self-motion pose is not a solution: its arms are beyond the limits
    cq = points[:, [num.index(f"c_q{k}") for k in (1, 2, 3)]]
    assert np.all(cq > -1e-9)  # every arm within [-60, 90] degrees: cos q >= 0
    # every point has an arm at its upper limit, q = pi/2
    sq = points[:, [num.index(f"s_q{k}") for k in (1, 2, 3)]]
    t = points[:, [num.index(f"t_lim{k}") for k in (1, 2, 3)]]
    at = np.abs(t) < 1e-7
    assert np.all(at.any(axis=1))
    assert np.allclose(sq[at], 1.0, atol=1e-7)
    code, out, err = mbslc("trace", str(EXAMPLES / "rotary_delta.mbs"))
    assert code == 0 and err == ""
    assert ", 1 component, dimension 1 (curves; expected 1; observed at the seeds 1: " in out


def test_components_join_pieces_of_one_dimension_only():
    from mbsl.trace import components
    num = NumericSystem.from_system(compile_example("two_r"))
    curve = np.zeros((5, num.n))
    curve[:, 0] = np.linspace(0, 0.2, 5)
    surface = curve.copy()
    surface[:, 1] = 0.04  # within the radius of the curve
    wide = curve.copy()
    wide[:, 1] = 0.14  # 0.1 from the surface: beyond the radius, within twice it
    assert components(num, [curve, surface], 0.075) == [0, 0]
    assert components(num, [curve, surface], 0.075, [1, 2]) == [0, 1]
    # surfaces' points are 2 h apart: two surface pieces join within twice the radius,
    # two curves do not
    assert components(num, [curve, surface, wide], 0.075, [1, 2, 2]) == [0, 1, 1]
    assert components(num, [surface, wide], 0.075, [1, 1]) == [0, 1]
