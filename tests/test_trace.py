"""mbslc trace and the numerical degeneracy test of mbslc check.

The 3R arm is checked against an independent computation of its singular set
from the forward kinematics alone (no IR, no multipliers); the slider-crank
against its isolated points worked out by hand.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # small matrices: one thread is fastest

import subprocess
import sys
import textwrap

import numpy as np
import pytest
from scipy.spatial import cKDTree

from conftest import EXAMPLES, GOLDEN, ROOT, SOLUTIONS, compile_example
from mbsl.driver import compile_text
from mbsl.passes import Options
from mbsl.targets import render
from mbsl.numeric import NumericSystem, numeric_rank
from mbsl.trace import (RESIDUAL, canonical, components, distinct, tangent, trace)


@pytest.fixture(scope="module")
def three_r():
    num = NumericSystem.from_system(compile_example("three_r"))
    return num, trace(num, n_seeds=200, step=0.05, seed=0)


@pytest.fixture(scope="module")
def stewart():
    num = NumericSystem.from_system(compile_example("planar_stewart"))
    return num, trace(num, n_seeds=200, step=0.05, seed=0)


def _on_solution_set(num, result, tol):
    pts = result.points
    assert len(pts) > 0
    assert max(np.max(np.abs(num.F(p))) for p in pts) < tol
    assert np.all(pts >= num.lo - 1e-9) and np.all(pts <= num.hi + 1e-9)


# --------------------------------------------------------------- numeric
def test_jacobian_matches_finite_differences():
    num = NumericSystem.from_system(compile_example("three_r"))
    rng = np.random.default_rng(1)
    x = num.lo + rng.random(num.n) * (num.hi - num.lo)
    h = 1e-6
    fd = np.column_stack([(num.F(x + h * e) - num.F(x - h * e)) / (2 * h)
                          for e in np.eye(num.n)])
    assert num.J(x).shape == (24, 25)
    assert np.max(np.abs(fd - num.J(x))) < 1e-6


def test_residual_zero_at_a_known_singular_configuration():
    # the 3R arm stretched at g1 = g2 = g3 = 0.3: on the outer boundary (radius 7)
    num = NumericSystem.from_system(compile_example("three_r"))
    c, s = np.cos(0.3), np.sin(0.3)
    q = dict(x=7 * c, y=7 * s, c1=c, s1=s, c2=c, s2=s, c3=c, s3=s, cr1=c,
             t1=np.sqrt(c - 0.5), cr2=1, t2=np.sqrt(0.5), cr3=1, t3=np.sqrt(0.5))
    x = np.zeros(num.n)
    for k, v in q.items():
        x[num.index(k)] = v
    # the multipliers: the null vector of the rank conditions, linear in xi
    xi = list(num.multipliers)
    block = num.J(x)[11:23][:, xi]
    v = np.linalg.svd(block)[2][-1]
    x[xi] = v * np.sign(v[0])
    assert num.residual(x) < 1e-14
    assert numeric_rank(num.J(x)) == 24  # a regular point of a curve


# --------------------------------------------------------- pure functions
def test_tangent_of_a_circle():
    J = np.array([[2 * 0.6, 2 * 0.8]])  # x^2 + y^2 = 1 at (0.6, 0.8)
    t = tangent(J, None)
    assert abs(t @ np.array([0.6, 0.8])) < 1e-12 and abs(np.linalg.norm(t) - 1) < 1e-12
    assert tangent(J, np.array([-0.8, 0.6])) @ np.array([-0.8, 0.6]) > 0.99
    assert tangent(J, np.array([0.8, -0.6])) @ np.array([0.8, -0.6]) > 0.99


def test_distinct_identifies_opposite_multipliers():
    num = NumericSystem.from_system(compile_example("slider_crank"))
    x = np.zeros(num.n)
    x[list(num.multipliers)] = [0, 0, -2 / np.sqrt(5), 1 / np.sqrt(5)]
    y = x.copy()
    y[list(num.multipliers)] *= -1
    assert np.allclose(canonical(num, x), canonical(num, y))
    assert len(distinct(num, [x, y, x + 1e-3])) == 2


def test_components_join_close_pieces_only():
    num = NumericSystem.from_system(compile_example("two_r"))
    base = np.zeros((5, num.n))
    base[:, 0] = np.linspace(0, 0.2, 5)
    far = base.copy()
    far[:, 1] = 1.0
    near = base.copy()
    near[:, 0] += 0.25  # starts 0.05 after the end of base
    assert components(num, [base, far, near], 0.075) == [0, 1, 0]


# ---------------------------------------------------------------- three_r
L3R = (4.0, 2.0, 1.0)
A3R = np.pi / 3


def _tip(g1, a2, a3):
    g2 = g1 + a2
    g3 = g2 + a3
    return np.stack([L3R[0] * np.cos(g1) + L3R[1] * np.cos(g2) + L3R[2] * np.cos(g3),
                     L3R[0] * np.sin(g1) + L3R[1] * np.sin(g2) + L3R[2] * np.sin(g3)], -1)


def independent_singular_set(n: int = 300, m: int = 2000) -> np.ndarray:
    """(x, y) samples of the critical set of the tip map on the box of joint angles
    g1, a2 = g2 - g1, a3 = g3 - g2 in [-60, 60] degrees, from forward kinematics only:
    the interior critical curve (links aligned: a2 = a3 = 0), on each face (one joint
    at a limit) the zeros of the 2x2 Jacobian determinant of the other two joints
    (sign changes on an n x n grid, linear interpolation), and the 12 edges (two
    joints at limits: a 1-parameter map is always critical)."""
    out = []
    s = np.linspace(-A3R, A3R, m)
    out.append(_tip(s, 0 * s, 0 * s))
    for i in range(3):
        others = [k for k in range(3) if k != i]
        for b1 in (-A3R, A3R):
            for b2 in (-A3R, A3R):
                q = [None] * 3
                q[i], q[others[0]], q[others[1]] = s, np.full(m, b1), np.full(m, b2)
                out.append(_tip(*q))
    g = np.linspace(-A3R, A3R, n)  # n even: 0 is not a grid value
    h = g[1] - g[0]
    U, V = np.meshgrid(g, g, indexing="ij")
    eps = 1e-7
    for i in range(3):
        others = [k for k in range(3) if k != i]
        for b in (-A3R, A3R):
            def f(u, v):
                q = [None] * 3
                q[i], q[others[0]], q[others[1]] = np.full_like(u, b), u, v
                return _tip(*q)
            du = (f(U + eps, V) - f(U - eps, V)) / (2 * eps)
            dv = (f(U, V + eps) - f(U, V - eps)) / (2 * eps)
            det = du[..., 0] * dv[..., 1] - du[..., 1] * dv[..., 0]
            for axis in (0, 1):
                d0 = det[:-1, :] if axis == 0 else det[:, :-1]
                d1 = det[1:, :] if axis == 0 else det[:, 1:]
                k = np.nonzero(np.sign(d0) != np.sign(d1))
                w = d0[k] / (d0[k] - d1[k])
                u0 = (U[:-1, :] if axis == 0 else U[:, :-1])[k]
                v0 = (V[:-1, :] if axis == 0 else V[:, :-1])[k]
                out.append(f(u0 + (w * h if axis == 0 else 0), v0 + (0 if axis == 0 else w * h)))
    return np.vstack(out)


def test_three_r_traced_curves_are_the_independent_singular_set(three_r):
    num, result = three_r
    assert result.dimension == 1 and result.n_components == 1
    _on_solution_set(num, result, RESIDUAL)
    traced = result.points[:, [num.index("x"), num.index("y")]]
    expected = independent_singular_set()
    # every traced point lies on the singular set (the samples of which are 0.016
    # apart at most along the curves): within 0.03 in (x, y)
    d_traced = cKDTree(expected).query(traced)[0]
    assert d_traced.max() < 0.03, d_traced.max()
    # every sample of the singular set (workspace boundary, limit arcs, interior
    # curves) has a traced point within 0.05, the step: nothing is missing
    d_expected = cKDTree(traced).query(expected)[0]
    assert d_expected.max() < 0.05, expected[np.argmax(d_expected)]
    # the outer boundary, radius 7, is there over the whole range of g1
    r = np.hypot(traced[:, 0], traced[:, 1])
    outer = np.arctan2(traced[r > 7 - 1e-9, 1], traced[r > 7 - 1e-9, 0])
    assert outer.min() < -A3R + 0.01 and outer.max() > A3R - 0.01


def test_three_r_steps_are_at_most_h(three_r):
    _, result = three_r
    for piece in result.pieces:
        assert np.max(np.linalg.norm(np.diff(piece, axis=0), axis=1)) <= 0.05 + 1e-9


# --------------------------------------------------------- planar_stewart
def test_planar_stewart_several_components(stewart):
    num, result = stewart
    assert result.dimension == 1
    _on_solution_set(num, result, 1e-9)
    assert result.n_components == 4  # the report's figure: four separate closed curves
    # separate in the configuration space (x, y, cos phi, sin phi): more than 0.1 apart
    # (in the (x, y) picture two of them touch at the origin, with different phi)
    cols = [num.index(n) for n in ("x", "y", "c", "s")]
    labels = result.point_labels
    q = result.points[:, cols]
    parts = [q[labels == c] for c in range(result.n_components)]
    for a in range(len(parts)):
        for b in range(a + 1, len(parts)):
            assert cKDTree(parts[a]).query(parts[b])[0].min() > 0.1


def test_planar_stewart_curves_close(stewart):
    # each component is a closed curve in (x, y): no traced curve ends loose in the
    # picture. Inside a piece every point has its two neighbours along it; so each end
    # of a piece must be within 2h of another piece (the walk that goes on from there:
    # from -xi, or a crossing branch) or of the piece's own other end (it closed).
    num, result = stewart
    cols = [num.index("x"), num.index("y")]
    for k, piece in enumerate(result.pieces):
        others = [p[:, cols] for j, p in enumerate(result.pieces) if j != k]
        elsewhere = cKDTree(np.vstack(others + [piece[[0, -1]][:, cols]]))
        for end, other_end in ((0, -1), (-1, 0)):
            point = piece[end, cols]
            near = elsewhere.query_ball_point(point, 0.1)
            own = len(elsewhere.data) - (2 if end == 0 else 1)  # this end itself
            assert [i for i in near if i != own], (k, point)


def test_planar_stewart_picture_is_symmetric(stewart):
    # the mechanism is symmetric under (y, phi) -> (-y, -phi): so is its singular set.
    # Nothing in the tracing knows it; a missed curve would break the symmetry.
    num, result = stewart
    xy = result.points[:, [num.index("x"), num.index("y")]]
    mirror = xy * np.array([1.0, -1.0])
    assert cKDTree(xy).query(mirror)[0].max() < 0.05


#: a circle written twice: x^2 + y^2 = 1 follows from the other two equations
REDUNDANT = textwrap.dedent("""\
    var x in [-2, 2], y in [-2, 2]
    angle a as (c, s)
    eq x = cos(a)
    eq y = sin(a)
    eq x^2 + y^2 = 1
    output x, y
    singular wrt outputs
    """)


def test_trace_warns_when_the_dimension_is_not_the_expected_one(mbslc, tmp_path):
    f = tmp_path / "red.mbs"
    f.write_text(REDUNDANT)
    code, out, err = mbslc("trace", str(f), "--points", "40")
    assert code == 0
    assert "dimension 1" in out
    assert "observed dimension 1 differs from the expected 0" in err


# ----------------------------------------------------------- slider-crank
def test_slider_crank_isolated_points():
    """x = L + r = 4 at th = 0 (dead centre); x = 2.5 (stroke limit) at the two crank
    angles with (2.5 - cos th)^2 + sin^2 th = 9, i.e. cos th = -0.35."""
    num = NumericSystem.from_system(compile_example("slider_crank"))
    result = trace(num, n_seeds=200, seed=0)
    assert result.dimension == 0
    assert result.n_components == 3
    pts = result.points
    got = sorted((round(p[num.index("x")], 9), round(p[num.index("c")], 9),
                  round(p[num.index("s")], 9)) for p in pts)
    sq = round(float(np.sqrt(1 - 0.35**2)), 9)
    assert got == [(2.5, -0.35, -sq), (2.5, -0.35, sq), (4.0, 1.0, 0.0)]
    _on_solution_set(num, result, RESIDUAL)


# --------------------------------------------------------------- five-bar
def test_five_bar_forward_singularities():
    """Singular wrt the inputs (t1, t2): the distal links are aligned. With B1 = a(c1, s1)
    and B2 = (d + a c2, a s2), either |B1 - B2| = 2b (stretched: one curve in (t1, t2)), or
    B1 = B2 (folded: the two crossings of the circles of radius a about (0, 0) and (d, 0),
    where the tip can turn about B1: curves that project onto two points of (t1, t2))."""
    d, a, b = 2.0, 1.5, 2.0
    num = NumericSystem.from_system(compile_example("five_bar"))
    result = trace(num, n_seeds=200, seed=0)
    assert result.dimension == 1
    assert result.n_components == 3
    c1, s1, c2, s2 = (num.index(n) for n in ("c1", "s1", "c2", "s2"))
    folded = {(round(float(np.arctan2(p[s1], p[c1])), 6), round(float(np.arctan2(p[s2], p[c2])), 6))
              for piece in result.pieces for p in piece
              if np.hypot(a * p[c1] - d - a * p[c2], a * p[s1] - a * p[s2]) < 1e-6}
    crossing = (float(np.arctan2(np.sqrt(a**2 - 1), 1)), float(np.arctan2(np.sqrt(a**2 - 1), -1)))
    assert folded == {(round(crossing[0], 6), round(crossing[1], 6)),
                      (round(-crossing[0], 6), round(-crossing[1], 6))}
    for piece in result.pieces:
        gap = np.hypot(a * piece[:, c1] - d - a * piece[:, c2], a * piece[:, s1] - a * piece[:, s2])
        # every point is of one of the two kinds, to 1e-8
        assert np.all((np.abs(gap - 2 * b) < 1e-8) | (gap < 1e-8))
    _on_solution_set(num, result, RESIDUAL)


# --------------------------------------------------------------------- CLI
def test_cli_trace_writes_picture_and_csv(mbslc, tmp_path):
    png, csv = tmp_path / "p.png", tmp_path / "p.csv"
    code, out, err = mbslc("trace", str(EXAMPLES / "two_r.mbs"), "-o", str(png), "--csv",
                           str(csv), "--points", "40")
    assert code == 0, err
    assert out.startswith("two_r: ") and "2 components, dimension 1" in out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    lines = csv.read_text().splitlines()
    assert lines[0] == "component,curve,x,y,c1,s1,c2,s2,xi1,xi2,xi3,xi4"
    rows = np.array([[float(v) for v in line.split(",")] for line in lines[1:]])
    r = np.hypot(rows[:, 2], rows[:, 3])
    # the 2R arm: circles of radius 1.8 and 0.2, one component each
    assert np.all((abs(r - 1.8) < 1e-9) | (abs(r - 0.2) < 1e-9))
    assert set(rows[:, 0]) == {1, 2}
    # reproducible
    csv2 = tmp_path / "q.csv"
    assert mbslc("trace", str(EXAMPLES / "two_r.mbs"), "--csv", str(csv2),
                 "--points", "40")[0] == 0
    assert csv2.read_text() == csv.read_text()


def test_cli_trace_svg_and_angle_axis(mbslc, tmp_path):
    svg = tmp_path / "p.svg"
    code, out, err = mbslc("trace", str(EXAMPLES / "slider_crank.mbs"), "--plot", "x,th",
                           "-o", str(svg), "--points", "60")
    assert code == 0, err
    assert "3 points, 3 components, dimension 0" in out
    assert b"<svg" in svg.read_bytes()[:1000]


def test_cli_trace_unknown_plot_variable(mbslc, tmp_path):
    code, out, err = mbslc("trace", str(EXAMPLES / "three_r.mbs"), "--plot", "x,zz")
    assert code == 1 and "'zz' is not a variable" in err and "Traceback" not in err


def test_cli_trace_bad_extension(mbslc, tmp_path):
    code, _, err = mbslc("trace", str(EXAMPLES / "two_r.mbs"), "-o", str(tmp_path / "a.txt"))
    assert code == 1 and "picture format" in err


def test_cli_trace_mechanism_that_cannot_be_assembled(mbslc, tmp_path):
    # Phi itself has no point in the ranges: an error in the input, not an empty result
    f = tmp_path / "empty.mbs"
    f.write_text(textwrap.dedent("""\
        var x in [-1, 1], y in [-1, 1]
        eq x^2 + y^2 = 9
        output x
        singular wrt outputs
        """))
    out_png = tmp_path / "e.png"
    code, out, err = mbslc("trace", str(f), "--points", "30", "-o", str(out_png))
    assert (code, out) == (1, "")
    assert err.startswith("mbslc: error: the mechanism cannot be assembled in its ranges: "
                          "no point of Phi = 0 found from 400 random starts")
    assert not out_png.exists()


# ------------------------------------------------ an empty singular set
#: A four-bar: ground pivots A = (0, 0) and D = (d, 0); the crank a turns about A (angle
#: th, the input), the rocker c about D (angle ph); the coupler b joins their ends.
CRANK_ROCKER = textwrap.dedent("""\
    mechanism crank_rocker
    const a = 1, b = 3, c = 2.5, d = 3
    angle th as (ct, st), ph as (cp, sp)
    eq (d + c*cp - a*ct)^2 + (c*sp - a*st)^2 = b^2
    input th
    singular wrt inputs
    """)
A, B, C, D = 1.0, 3.0, 2.5, 3.0


def _crank_rocker_poses(n: int = 721):
    """Assembled poses from the geometry alone: for each crank angle, both rocker angles
    (the intersections of the circle of radius b about the crank's end with the circle of
    radius c about D)."""
    poses = []
    for th in np.linspace(-np.pi, np.pi, n):
        bx, by = A * np.cos(th), A * np.sin(th)
        e = np.hypot(D - bx, -by)  # crank end to D
        along = (C**2 - B**2 + e**2) / (2 * e)  # from D towards the crank end
        across = np.sqrt(C**2 - along**2)
        ux, uy = (bx - D) / e, by / e
        for sign in (1.0, -1.0):
            cx, cy = D + along * ux - sign * across * uy, along * uy + sign * across * ux
            poses.append((th, np.arctan2(cy, cx - D)))
    return poses


def test_crank_rocker_is_a_crank_rocker_without_forward_singularity():
    """Independently of mbslc: Grashof (shortest + longest <= the other two) with the
    crank the shortest link, next to the ground, so the crank turns fully; the
    transmission angle mu at the rocker's end (cos mu = (b^2 + c^2 - e^2) / 2bc, e the
    distance from the crank's end to D) stays within [41, 93] degrees: the coupler and
    the rocker never align, which is where a forward singularity would be."""
    links = sorted([A, B, C, D])
    assert links[0] == A and links[0] + links[-1] <= links[1] + links[2]
    th = np.linspace(-np.pi, np.pi, 3601)
    e = np.hypot(D - A * np.cos(th), A * np.sin(th))
    assert np.all((abs(B - C) < e) & (e < B + C))  # the loop closes at every crank angle
    cos_mu = (B**2 + C**2 - e**2) / (2 * B * C)
    assert np.max(np.abs(cos_mu)) < 0.76
    # the compiled Phi vanishes at the poses, and dPhi_z has full rank at every one
    system = compile_text(CRANK_ROCKER, "crank_rocker.mbs")
    phi = NumericSystem.from_system(system, equations=[0, 1, 2],
                                    variables=("ct", "st", "cp", "sp"))
    z = [phi.index("cp"), phi.index("sp")]
    rows = [r for _, r in system.rank.multipliers]
    for t, p in _crank_rocker_poses():
        q = np.array([np.cos(t), np.sin(t), np.cos(p), np.sin(p)])
        assert np.max(np.abs(phi.F(q))) < 1e-12
        assert np.linalg.svd(phi.J(q)[np.ix_(rows, z)], compute_uv=False).min() > 0.1


def test_cli_trace_empty_singular_set_is_a_result(mbslc, tmp_path, monkeypatch):
    import matplotlib
    monkeypatch.setitem(matplotlib.rcParams, "svg.fonttype", "none")  # text as <text>
    f = tmp_path / "crank_rocker.mbs"
    f.write_text(CRANK_ROCKER)
    svg, csv = tmp_path / "cr.svg", tmp_path / "cr.csv"
    code, out, err = mbslc("trace", str(f), "--points", "60", "-o", str(svg), "--csv",
                           str(csv))
    assert code == 0, err
    assert err == ""
    assert out.startswith("crank_rocker: no singular configuration found from 60 seeds; the "
                          "set may be empty, ")
    assert out.rstrip().endswith(f"; wrote {svg}; wrote {csv}")
    assert csv.read_text() == "component,curve,ct,st,cp,sp,xi1,xi2\n"
    picture = svg.read_text()
    assert "no singular configuration found from 60 seeds;" in picture
    assert "the set may be empty" in picture


def test_cli_trace_file_with_errors(mbslc, tmp_path):
    f = tmp_path / "bad.mbs"
    f.write_text("var x in [0, 1]\neq x = y\n")
    code, _, err = mbslc("trace", str(f))
    assert code == 1 and f"{f}:2:" in err and "Traceback" not in err


# ------------------------------------- a .cuik file that holds its rank conditions
def _gough_plucker(x: float, y: float) -> float:
    """The classical test, independent of mbslc: the six leg lines of the Gough-Stewart
    platform of docs/mechanisms.md (orientation rot(x, 40 deg), z = 1) as Pluecker
    vectors [d, b x d]; their normalized determinant vanishes at a singularity."""
    deg = np.pi / 180
    base = [(np.cos(a), np.sin(a), 0.0) for a in
            (-15 * deg, 15 * deg, 105 * deg, 135 * deg, 225 * deg, 255 * deg)]
    plat = [(0.6 * np.cos(a), 0.6 * np.sin(a), 0.0) for a in
            (-35 * deg, 35 * deg, 85 * deg, 155 * deg, 205 * deg, 275 * deg)]
    c, s = np.cos(40 * deg), np.sin(40 * deg)
    b = np.array(plat) @ np.array([[1, 0, 0], [0, c, -s], [0, s, c]]).T
    d = np.array([x, y, 1.0]) + b - np.array(base)
    rows = np.hstack([d, np.cross(b, d)])
    return float(np.linalg.det(rows) / np.prod(np.linalg.norm(rows, axis=1)))


def test_trace_of_a_cuik_system_with_its_rank_conditions_is_one_curve(mbslc, tmp_path):
    """gough_sec.cuik holds Phi, the rank conditions and a section added by hand: traced
    as it is (--wrt none). Its singular set in (x, y) is one nearly straight curve across
    the square, along which xi1 changes sign (xi1 is kept in [0, 1]: the curve goes on as
    -xi). It must be one component, the two pieces meeting exactly at xi1 = 0."""
    path = SOLUTIONS / "gough_sec.cuik"
    csv = tmp_path / "g.csv"
    code, out, err = mbslc("trace", str(path), "--wrt", "none", "--plot", "x,y", "--csv",
                           str(csv))
    assert code == 0, err
    assert ", 1 component, dimension 1" in out
    header, *lines = csv.read_text().splitlines()
    names = header.split(",")
    rows = np.array([[float(v) for v in line.split(",")] for line in lines])
    col = {n: rows[:, names.index(n)] for n in names}
    assert set(col["component"]) == {1}
    # every point is on the singular set by the Pluecker test, and the curve spans the
    # square: the determinant's root in y at each x of a grid is on the traced curve
    x, y = col["x"], col["y"]
    assert max(abs(_gough_plucker(a, b)) for a, b in zip(x, y)) < 1e-6
    ys = np.linspace(-1.5, 1.5, 601)
    for xg in np.linspace(-1.5, 1.5, 13):
        v = np.array([_gough_plucker(xg, yg) for yg in ys])
        roots = ys[:-1][np.sign(v[:-1]) != np.sign(v[1:])]
        assert len(roots) == 1  # one branch in the square (a line-shaped set)
        assert np.min(np.hypot(x - xg, y - roots[0])) < 0.02
    # the pieces meet at xi1 = 0: the same configuration, with xi and -xi
    q = [n for n in names[2:] if not n.startswith("xi")]
    xi = [n for n in names[2:] if n.startswith("xi")]
    ends = [(k, i) for k in sorted(set(col["curve"]))
            for i in np.flatnonzero(col["curve"] == k)[[0, -1]]]
    meets = [(i, j) for a, (k, i) in enumerate(ends) for (l, j) in ends[a + 1:]
             if k != l and np.max(np.abs(rows[i, [names.index(n) for n in q]]
                                         - rows[j, [names.index(n) for n in q]])) < 1e-9]
    assert meets, "the pieces of the curve do not meet"
    for i, j in meets:
        assert col["xi1"][i] == col["xi1"][j] == 0.0
        others = [names.index(n) for n in xi[1:]]
        assert np.allclose(rows[i, others], -rows[j, others], atol=1e-9)


def test_multipliers_of_an_imported_system_are_found_by_their_normalization():
    # the rank conditions written in the file (mbslc's own output, read back): xi
    system = compile_text(render(compile_example("two_r"), "cuik"), "two_r.cuik",
                          Options(wrt=("none",)))
    num = NumericSystem.from_system(system)
    assert [num.names[k] for k in num.multipliers] == ["xi1", "xi2", "xi3", "xi4"]
    # a point on a circle constrained evenly is no multiplier: (x, y) and (-x, -y) are
    # two configurations
    system = compile_text("[SYSTEM VARS]\nx : [-1, 1]\ny : [-1, 1]\n[SYSTEM EQS]\n"
                          "x^2 + y^2 = 1;\nx*y = 0.2;\n", "c.cuik")
    num = NumericSystem.from_system(system)
    assert num.multipliers == ()
    assert trace(num, 40).n_components == 4


def test_wrt_role_words_on_a_cuik_file(mbslc, tmp_path):
    path = GOLDEN / "import" / "blocks.cuik"
    code, out, err = mbslc(str(path), "--wrt", "none")
    assert code == 0, err
    assert out == mbslc(str(path))[1]  # none: the file as it is
    assert "No singularity conditions (singular wrt none)" in out
    for role in ("outputs", "inputs"):
        code, out, err = mbslc(str(path), "--wrt", role)
        assert (code, out) == (1, "")
        assert err == (f"{path}: error: --wrt {role}: a .cuik file declares no {role} (CUIK "
                       "has no roles); name the variables of interest, --wrt x,y\n")
        code, out, err = mbslc("trace", str(path), "--wrt", role)
        assert code == 1 and f"--wrt {role}: a .cuik file declares no {role}" in err
    code, out, err = mbslc("trace", str(path), "--wrt", "none", "--points", "20")
    assert code == 0, err


def test_compiler_does_not_import_the_numerical_stack():
    code = ("import sys, io, contextlib\nfrom mbsl.cli import main\n"
            "with contextlib.redirect_stdout(io.StringIO()): main(['examples/three_r.mbs'])\n"
            "print(sorted(m for m in ('scipy', 'matplotlib', 'tqdm', 'numpy') "
            "if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                         text=True, check=True).stdout
    assert out.strip() == "[]"


# ------------------------------------------------------------------- check
def test_check_full_rank(mbslc):
    code, out, err = mbslc("check", str(EXAMPLES / "three_r.mbs"))
    assert code == 0, err
    assert "rank dPhi_q: 11 = ne" in out
    assert "multiplier block dPhi_z: rank 11 = ne'" in out
    assert "warnings: 0" in out


def test_check_redundant_equations(mbslc, tmp_path):
    f = tmp_path / "red.mbs"
    f.write_text(REDUNDANT)
    code, out, err = mbslc("check", str(f))
    assert code == 0
    assert "rank dPhi_q: 3 < ne = 4" in out
    assert "equations of Phi are dependent" in err and "holds on all of C" in err
    assert f"{f}:3:1: warning" in err  # located at the first equation involved
    assert "note: equation 3: eq x^2 + y^2 = 1" in err
