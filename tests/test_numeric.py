"""Numeric truth: the generated systems at configurations built by hand.

Configurations are built from joint angles with the definitions of the
generated variables (x, y from the link geometry, c = cos, s = sin, for an
angle limit cr = cos θ and t = sqrt(cr − cos α), for a distance limit
l = m + h·s_l, c_l = sqrt(1 − s_l²)), and evaluated with the generated
python module. Checked:

- Φ = 0 to 1e-12 (max abs) at every hand-built configuration;
- dΦ_z, the block the multipliers ξ multiply (rows of Φ with a multiplier,
  columns z), has full row rank at a generic pose (smallest singular value
  clearly positive: > 1e-2) and is rank deficient (smallest singular value
  < 1e-12) at a singular one;
- at a singular configuration the null vector ξ of dΦ_zᵀ (unit, ξ1 ≥ 0)
  makes the full generated system vanish (max abs residual < 1e-10);
- the Jacobian agrees with central differences (h = 1e-6, tolerance 1e-6
  relative to the largest entry) at these configurations.

Note on joint limits: a joint at its limit (t_i = 0) makes the t_i column of
dΦ_z vanish, which leaves a square block; that block is singular only where
the arm with that joint locked is itself singular. So a joint at its limit
is *not* by itself a singularity; it is one where the remaining joints
cannot move the tip in every direction (3R: the free joints' centres and the
tip collinear), or when two joints are at their limits (one joint left).
Both cases are tested, and so is a joint at its limit in a generic pose
(full rank).
"""

from __future__ import annotations

import importlib.util
import math

import numpy as np
import pytest

from conftest import compile_example
from mbsl.driver import compile_text
from mbsl.passes import Options
from mbsl.targets import TARGETS, TargetOptions, prepare

PHI_TOL = 1e-12  # |Φ| at a hand-built configuration
RANK_TOL = 1e-12  # smallest singular value of dΦ_z counted as zero
FULL_RANK = 1e-2  # smallest singular value clearly positive at a generic pose
SYSTEM_TOL = 1e-10  # |full system| with the null vector ξ


class Generated:
    """A compiled example as the generated python module, plus its Φ block."""

    def __init__(self, name: str, tmp_path_factory, source=None, **options):
        system = compile_example(name, **options) if source is None else \
            compile_text(source, f"{name}.mbs", Options(**options))
        target = TARGETS["python"]
        text = target.render(prepare(system, target), TargetOptions(source_name=f"{name}.mbs"))
        module = f"num_{name}" + "".join(f"_{k}" for k, v in options.items() if v)
        path = tmp_path_factory.mktemp("numeric") / f"{module}.py"
        path.write_text(text, encoding="utf-8")
        spec = importlib.util.spec_from_file_location(module, str(path))
        self.m = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(self.m)
        self.n_phi = system.rank.n_phi
        self.rows = [row for _, row in self.m.MULTIPLIERS]
        self.z_cols = [self.m.VARIABLES.index(n) for n in self.m.Z]
        self.xi_cols = [self.m.VARIABLES.index(n) for n, _ in self.m.MULTIPLIERS]

    def point(self, values: dict) -> np.ndarray:
        """q from {name: value}; every non-multiplier variable must be given."""
        missing = set(self.m.VARIABLES) - set(values) - {n for n, _ in self.m.MULTIPLIERS}
        assert not missing, missing
        q = np.array([float(values.get(n, 0.0)) for n in self.m.VARIABLES])
        assert np.all(self.m.LOWER <= q) and np.all(q <= self.m.UPPER), "outside the ranges"
        return q

    def phi(self, q):
        return self.m.residual(q)[..., :self.n_phi]

    def block(self, q):
        """dΦ_z: rows with a multiplier, columns z."""
        return self.m.jacobian(q)[np.ix_(self.rows, self.z_cols)]

    def smallest_singular_value(self, q) -> float:
        return float(np.linalg.svd(self.block(q), compute_uv=False)[-1])

    def with_null_multipliers(self, q):
        """q with ξ the unit null vector of dΦ_zᵀ (ξ1 ≥ 0)."""
        u, _, _ = np.linalg.svd(self.block(q))
        xi = u[:, -1]
        if xi[0] < 0 or (xi[0] == 0 and xi[np.flatnonzero(xi)[0]] < 0):
            xi = -xi
        q = q.copy()
        q[self.xi_cols] = xi
        return q

    def check_jacobian(self, q):
        h = 1e-6
        steps = h * np.eye(len(q))
        fd = (self.m.residual(q + steps) - self.m.residual(q - steps)).T / (2 * h)
        j = self.m.jacobian(q)
        np.testing.assert_allclose(j, fd, rtol=1e-6, atol=1e-6 * (1 + np.abs(j).max()))

    def assert_on_configuration_space(self, q):
        assert np.abs(self.phi(q)).max() < PHI_TOL
        self.check_jacobian(q)

    def assert_generic(self, q):
        self.assert_on_configuration_space(q)
        assert self.smallest_singular_value(q) > FULL_RANK

    def assert_singular(self, q):
        self.assert_on_configuration_space(q)
        assert self.smallest_singular_value(q) < RANK_TOL
        full = self.with_null_multipliers(q)
        assert full[self.xi_cols[0]] >= 0
        assert abs(np.sum(full[self.xi_cols] ** 2) - 1) < 1e-14
        assert np.abs(self.m.residual(full)).max() < SYSTEM_TOL
        self.check_jacobian(full)


@pytest.fixture(scope="module")
def gen(tmp_path_factory):
    cache = {}

    def get(name, source=None, **options):
        key = (name, source, tuple(sorted(options.items())))
        if key not in cache:
            cache[key] = Generated(name, tmp_path_factory, source, **options)
        return cache[key]
    return get


# ---------------------------------------------------------------- three_r
L3 = (4.0, 2.0, 1.0)
ALPHA = math.pi / 3  # every joint in [-pi/3, pi/3]


def three_r(theta, at_limit=()):
    """Values from the joint angles θ1 = g1, θ2 = g2 − g1, θ3 = g3 − g2.

    A joint listed in at_limit sits exactly at |θ| = α: cr = cos α, t = 0.
    """
    theta = np.asarray(theta, dtype=float)
    g = np.cumsum(theta)
    v = {"x": sum(l * math.cos(a) for l, a in zip(L3, g)),
         "y": sum(l * math.sin(a) for l, a in zip(L3, g))}
    for i in range(3):
        v[f"c{i + 1}"], v[f"s{i + 1}"] = math.cos(g[i]), math.sin(g[i])
        if i in at_limit:
            assert abs(abs(theta[i]) - ALPHA) < 1e-15
            v[f"cr{i + 1}"], v[f"t{i + 1}"] = math.cos(ALPHA), 0.0
        else:
            cr = math.cos(theta[i])
            v[f"cr{i + 1}"], v[f"t{i + 1}"] = cr, math.sqrt(cr - math.cos(ALPHA))
    return v


@pytest.mark.parametrize("theta", [(0.3, 0.5, -0.4), (-0.9, 0.2, 0.7), (0.1, -1.0, -0.3)])
def test_three_r_generic_pose_is_regular(gen, theta):
    g = gen("three_r")
    g.assert_generic(g.point(three_r(theta)))


@pytest.mark.parametrize("theta1", [0.0, 0.3, -1.0])
def test_three_r_stretched_arm_is_singular(gen, theta1):
    """All relative angles 0: the tip on the outer workspace boundary x² + y² = 7²."""
    g = gen("three_r")
    v = three_r((theta1, 0.0, 0.0))
    assert abs(math.hypot(v["x"], v["y"]) - sum(L3)) < 1e-12
    g.assert_singular(g.point(v))


@pytest.mark.parametrize("theta,limit", [
    ((ALPHA, 0.4, 0.5), 0), ((0.2, ALPHA, 0.5), 1), ((0.2, 0.4, -ALPHA), 2)])
def test_three_r_joint_at_limit_alone_is_regular(gen, theta, limit):
    """t_i = 0 with the other two joints free and not aligned: not a singularity."""
    g = gen("three_r")
    q = g.point(three_r(theta, at_limit=(limit,)))
    assert q[g.m.VARIABLES.index(f"t{limit + 1}")] == 0
    g.assert_generic(q)


def _three_r_limit_singular():
    # θ1 at its limit; free joints 2, 3: their centres J2, J3 and the tip collinear (θ3 = 0)
    yield (ALPHA, 0.4, 0.0), (0,)
    # θ2 at its limit; free joints 1, 3: origin, J3 and the tip collinear
    phi = math.atan2(L3[1] * math.sin(ALPHA), L3[0] + L3[1] * math.cos(ALPHA))
    yield (0.2, ALPHA, phi - ALPHA), (1,)
    # θ3 at its limit; free joints 1, 2: origin, J2 and the tip collinear:
    # l2 sin θ2 + l3 sin(θ2 − α) = 0
    theta2 = math.atan2(L3[2] * math.sin(ALPHA), L3[1] + L3[2] * math.cos(ALPHA))
    yield (-0.5, theta2, -ALPHA), (2,)
    # two joints at their limits: one joint left, the tip moves on a circle arc
    yield (ALPHA, -ALPHA, 0.3), (0, 1)
    yield (0.1, -ALPHA, ALPHA), (1, 2)


@pytest.mark.parametrize("theta,limits", list(_three_r_limit_singular()))
def test_three_r_joint_at_limit_is_singular_where_the_rest_is(gen, theta, limits):
    g = gen("three_r")
    q = g.point(three_r(theta, at_limit=limits))
    g.assert_singular(q)


# ------------------------------------------------------------------ two_r
A1, A2 = 1.0, 0.8


def two_r(q1, q2):
    return {"x": A1 * math.cos(q1) + A2 * math.cos(q1 + q2),
            "y": A1 * math.sin(q1) + A2 * math.sin(q1 + q2),
            "c1": math.cos(q1), "s1": math.sin(q1), "c2": math.cos(q2), "s2": math.sin(q2)}


def test_two_r_block_determinant_is_proportional_to_sin_q2(gen):
    """dΦ_z is square (z = c1, s1, c2, s2); det = −4·a1·a2·sin q2 identically,
    so it vanishes exactly at q2 = 0 and q2 = π."""
    g = gen("two_r")
    assert g.block(g.point(two_r(0.1, 0.2))).shape == (4, 4)
    rng = np.random.default_rng(7)
    for q1, q2 in rng.uniform(-math.pi, math.pi, size=(200, 2)):
        q = g.point(two_r(q1, q2))
        assert np.abs(g.phi(q)).max() < PHI_TOL
        det = np.linalg.det(g.block(q))
        assert abs(det - (-4 * A1 * A2 * math.sin(q2))) < 1e-12


def test_two_r_singular_exactly_at_q2_0_and_pi(gen):
    g = gen("two_r")
    q2s = np.linspace(-math.pi, math.pi, 721)  # a quarter of a degree apart
    for q2 in q2s:
        q = g.point(two_r(0.7, q2))
        sigma = g.smallest_singular_value(q)
        if abs(math.sin(q2)) < 1e-15:  # -pi, 0, pi
            assert sigma < RANK_TOL
        else:
            # σ_min is bounded below by a multiple of |sin q2|: no other zero
            assert sigma > 0.1 * abs(math.sin(q2))
    for q1 in (0.0, 1.3, -2.5):
        for q2 in (0.0, math.pi):
            g.assert_singular(g.point(two_r(q1, q2)))
        g.assert_generic(g.point(two_r(q1, 1.0)))


# ------------------------------------------------- asymmetric angle limits
# The limits of the examples are symmetric (mu = 0): a sign error in the shift by the
# limit's centre would go unseen. Here the elbow q2 in [-30, 90] degrees (mu = 30,
# alpha = 60) and the shoulder, with a constant in the limited angle, q1 + 45 deg in
# [-90, 60] degrees (mu = -15 deg, alpha = 75 deg).
TWO_R_LIMITED = """\
mechanism two_r_limited
const a1 = 1, a2 = 0.8
var x in [-2, 2], y in [-2, 2]
angle q1 as (c1, s1), q2 as (c2, s2)
eq x = a1*cos(q1) + a2*cos(q1 + q2)
eq y = a1*sin(q1) + a2*sin(q1 + q2)
limit q2 in [-30*deg, 90*deg] as (cr, t)
limit q1 + 45*deg in [-90*deg, 60*deg] as (cr1, t1)
output x, y
singular wrt outputs
"""
DEG = math.pi / 180
ELBOW = (-30 * DEG, 90 * DEG)
SHOULDER = (-90 * DEG, 60 * DEG)  # of q1 + 45 deg


def two_r_limited(q1, q2):
    """The configuration from the joint angles, with the slack variables of each limit
    from its definition: cr = cos(theta - mu), t = sqrt(cr - cos alpha)."""
    v = two_r(q1, q2)
    for (lo, hi), theta, cr, t in ((ELBOW, q2, "cr", "t"), (SHOULDER, q1 + 45 * DEG, "cr1", "t1")):
        mu, alpha = (lo + hi) / 2, (hi - lo) / 2
        if min(abs(theta - lo), abs(theta - hi)) < 1e-15:  # at a bound: cr = cos(alpha)
            v[cr], v[t] = math.cos(alpha), 0.0
        else:
            v[cr] = math.cos(theta - mu)
            v[t] = math.sqrt(v[cr] - math.cos(alpha))
    return v


def test_asymmetric_limits_regular_inside(gen):
    g = gen("two_r_limited", TWO_R_LIMITED)
    for q1, q2 in [(0.2, 0.9), (-1.5, -0.3), (0.1, 1.4), (-0.5, 0.2)]:
        g.assert_generic(g.point(two_r_limited(q1, q2)))


@pytest.mark.parametrize("q1,q2", [
    (0.2, ELBOW[1]), (-1.0, ELBOW[0]),  # the elbow at either bound: the shoulder alone
    (SHOULDER[1] - 45 * DEG, 0.7), (SHOULDER[0] - 45 * DEG, -0.2),  # the shoulder at a bound
    (0.1, 0.0),  # stretched: inside the elbow's range, away from its centre
])
def test_asymmetric_limits_singular_at_the_bounds(gen, q1, q2):
    g = gen("two_r_limited", TWO_R_LIMITED)
    q = g.point(two_r_limited(q1, q2))
    g.assert_singular(q)


def test_asymmetric_limits_bounds_are_where_the_slack_vanishes(gen):
    """The elbow's range is [-30, 90] degrees, not its mirror image [-90, 30] (which a
    shift of the wrong sign would give): at -90 degrees the generated cr = cos(q2 - mu)
    lies outside its range [cos alpha, 1], so no configuration has the elbow there,
    while at +90 degrees the pose is singular (the test above)."""
    g = gen("two_r_limited", TWO_R_LIMITED)
    q = g.point(two_r_limited(0.2, 0.4))
    cr = g.m.VARIABLES.index("cr")
    assert abs(q[cr] - math.cos(0.4 - 30 * DEG)) < 1e-15
    assert math.cos(-90 * DEG - 30 * DEG) < g.m.LOWER[cr] - 0.9
    assert abs(g.m.LOWER[cr] - math.cos(60 * DEG)) < 1e-15


# ----------------------------------------------------------- slider_crank
R, LROD = 1.0, 3.0
M_STROKE, H_STROKE = 3.5, 1.0  # stroke [2.5, 4.5]


def slider_crank(th):
    c, s = math.cos(th), math.sin(th)
    x = R * c + math.sqrt(LROD ** 2 - (R * s) ** 2)
    s_stroke = (x - M_STROKE) / H_STROKE
    assert -1 <= s_stroke <= 1, "outside the stroke"
    return {"c": c, "s": s, "x": x, "s_stroke": s_stroke,
            "c_stroke": math.sqrt(max(0.0, 1 - s_stroke ** 2))}


def slider_at_stroke_start(sign):
    """x = 2.5, the lower stroke limit: s_stroke = −1, c_stroke = 0."""
    x = 2.5
    c = (x ** 2 + R ** 2 - LROD ** 2) / (2 * x * R)
    return {"c": c, "s": sign * math.sqrt(1 - c * c), "x": x, "s_stroke": -1.0, "c_stroke": 0.0}


def test_slider_crank(gen):
    g = gen("slider_crank")
    g.assert_generic(g.point(slider_crank(1.0)))
    g.assert_generic(g.point(slider_crank(-1.5)))
    g.assert_singular(g.point(slider_crank(0.0)))  # dead centre x = L + r = 4
    g.assert_singular(g.point(slider_at_stroke_start(1)))
    g.assert_singular(g.point(slider_at_stroke_start(-1)))
    with pytest.raises(AssertionError, match="outside the stroke"):
        slider_crank(math.pi)  # the other dead centre, x = 2, is outside the stroke


# --------------------------------------------------------------- five_bar
D, A, B = 2.0, 1.5, 2.0


def five_bar(t1, t2, p):
    return {"x": p[0], "y": p[1], "c1": math.cos(t1), "s1": math.sin(t1),
            "c2": math.cos(t2), "s2": math.sin(t2)}


def elbows(t1, t2):
    """The proximal joints B1, B2 for the input angles."""
    return (np.array([A * math.cos(t1), A * math.sin(t1)]),
            np.array([D + A * math.cos(t2), A * math.sin(t2)]))


def end_effector(t1, t2, upper=True):
    """The tip p with |p − B1| = |p − B2| = b (an intersection of two circles)."""
    b1, b2 = elbows(t1, t2)
    d = np.linalg.norm(b2 - b1)
    assert 0 < d < 2 * B
    mid = (b1 + b2) / 2
    n = np.array([-(b2 - b1)[1], (b2 - b1)[0]]) / d
    return mid + (1 if upper else -1) * math.sqrt(B ** 2 - (d / 2) ** 2) * n


def test_five_bar_block_is_the_distal_links(gen):
    """dΦ_z (z = x, y) is 2·[p − B1; p − B2]: singular iff the distal links are aligned."""
    g = gen("five_bar")
    assert len(g.rows) == 2  # the input circles have no z entry, hence no multiplier
    for t1, t2, up in [(1.5, 1.0, True), (2.0, 0.5, False), (2.5, 1.8, True)]:
        p = end_effector(t1, t2, up)
        q = g.point(five_bar(t1, t2, p))
        b1, b2 = elbows(t1, t2)
        np.testing.assert_allclose(g.block(q), 2 * np.array([p - b1, p - b2]), atol=1e-12)
        g.assert_generic(q)


def test_five_bar_aligned_distal_links_are_singular(gen):
    g = gen("five_bar")
    # stretched: |B1 − B2| = 2b, the tip at the midpoint; t1 = π, solve for t2 by
    # the law of cosines in the triangle B1 = (−a, 0), (d, 0), B2
    t1 = math.pi
    base = D + A  # |(d, 0) − B1|
    cos_angle = (base ** 2 + A ** 2 - (2 * B) ** 2) / (2 * base * A)
    t2 = math.pi - math.acos(cos_angle)
    b1, b2 = elbows(t1, t2)
    assert abs(np.linalg.norm(b2 - b1) - 2 * B) < 1e-12
    g.assert_singular(g.point(five_bar(t1, t2, (b1 + b2) / 2)))
    # folded: B1 = B2 (where the two input circles meet), the tip anywhere at distance b
    t1 = math.atan2(math.sqrt(A ** 2 - (D / 2) ** 2), D / 2)
    t2 = math.pi - t1
    b1, b2 = elbows(t1, t2)
    assert np.linalg.norm(b1 - b2) < 1e-12
    for angle in (0.3, 2.0, -1.2):
        p = b1 + B * np.array([math.cos(angle), math.sin(angle)])
        g.assert_singular(g.point(five_bar(t1, t2, p)))


# --------------------------------------------------------- planar_stewart
LEGS = ((math.sqrt(2), 2.0), (math.sqrt(2), 2.0), (1.0, 3.0))


def stewart(phi, l1, l2):
    """The pose with leg lengths l1, l2 (upper intersection), l3 from the geometry."""
    c, s = math.cos(phi), math.sin(phi)
    # leg i joins the platform point p + v_i to the origin of its equation
    centre1, centre2 = np.array([c - 1, s]), np.array([c + 1, s])
    d = np.linalg.norm(centre2 - centre1)
    along = (l1 ** 2 - l2 ** 2 + d ** 2) / (2 * d)
    e = (centre2 - centre1) / d
    p = centre1 + along * e + math.sqrt(l1 ** 2 - along ** 2) * np.array([-e[1], e[0]])
    l3 = math.hypot(p[0] - 2 + c, p[1] + s)
    v = {"x": p[0], "y": p[1], "c": c, "s": s}
    for i, (l, (lo, hi)) in enumerate(zip((l1, l2, l3), LEGS), start=1):
        m, h = (lo + hi) / 2, (hi - lo) / 2
        v[f"l{i}"] = l
        v[f"s{i}"] = max(-1.0, min(1.0, (l - m) / h))
        v[f"c{i}"] = math.sqrt(max(0.0, 1 - v[f"s{i}"] ** 2))
    return v


@pytest.mark.parametrize("simplify", [False, True])
def test_planar_stewart(gen, simplify):
    g = gen("planar_stewart", simplify=simplify)
    g.assert_generic(g.point(stewart(0.2, 1.7, 1.8)))
    # legs 1 and 2 at their upper limit (c1 = c2 = 0): one degree of freedom left
    v = stewart(0.2, 2.0, 2.0)
    assert v["c1"] == v["c2"] == 0.0 and 1 < v["l3"] < 3
    g.assert_singular(g.point(v))


# ------------------------------------------ polynomial evaluation (numeric._Polynomials)
@pytest.mark.parametrize("name", ["three_r", "puma_arm", "rotary_delta"])
def test_polynomial_evaluation_equals_lambdified_code(name, monkeypatch):
    """F and J from the arrays of monomials equal those of lambdified code (the path for
    non-polynomial equations), one point at a time and many at once."""
    import mbsl.numeric as numeric

    system = compile_example(name)
    num = numeric.NumericSystem.from_system(system)
    assert num._poly is not None
    monkeypatch.setattr(numeric, "_polynomial_terms", lambda exprs, syms: None)
    ref = numeric.NumericSystem.from_system(system)
    assert ref._poly is None
    rng = np.random.default_rng(5)
    X = num.lo + rng.random((6, num.n)) * (num.hi - num.lo)
    Fm, Jm = num.FJ_many(X)
    for k, x in enumerate(X):
        f, jac = num.FJ(x)
        scale = 1 + np.abs(ref.F(x))
        assert np.all(np.abs(f - ref.F(x)) <= 1e-13 * scale)
        assert np.allclose(jac, ref.J(x), rtol=1e-13, atol=1e-13)
        assert np.allclose(num.F(x), f, rtol=0, atol=1e-15)
        assert np.allclose(Fm[k], f, rtol=0, atol=1e-14) and np.allclose(Jm[k], jac, atol=1e-14)
        assert np.array_equal(num.J_sparse(x).toarray(), jac)
        for n_ in (num, ref):  # a large system's Newton step from J's non-zero entries
            fe, entries = n_.J_entries(x)
            dense = np.zeros((n_.m, n_.n))
            dense[n_._rows, n_._cols] = entries
            assert np.allclose(fe, n_.F(x), rtol=1e-13, atol=1e-13)  # (a large lambdified
            assert np.array_equal(dense, n_.J(x))  # system's F is a function of its own)
            v = rng.standard_normal(n_.n)
            assert np.allclose(n_.J_times(entries, v), dense @ v, rtol=1e-13, atol=1e-12)
            assert np.allclose(n_.JT_times(entries, fe), dense.T @ fe, rtol=1e-13, atol=1e-12)
            assert np.allclose(n_.normal_matrix(entries), dense @ dense.T, rtol=1e-13,
                               atol=1e-12)
            assert np.allclose(numeric.sparse_min_norm_step(n_, entries, fe),
                               numeric.min_norm_step(dense, fe), rtol=1e-8, atol=1e-10)


def test_batched_min_norm_steps_are_each_rows_step():
    """min_norm_steps (the seeds' and crossings' Newton, all rows at once) against
    min_norm_step row by row: regular rows, a row whose J Jᵀ is exactly singular (two
    equal rows of J, or J = 0: the batch's solve fails, those rows take least squares and
    the others are still solved at once), and an over-determined stack."""
    from mbsl.numeric import min_norm_step, min_norm_steps

    rng = np.random.default_rng(7)
    jac = rng.standard_normal((6, 3, 5))
    f = rng.standard_normal((6, 3))
    for singular in ([], [2], [2, 4], list(range(6))):
        j = jac.copy()
        for r in singular:
            j[r, 1] = j[r, 0] if r != 4 else 0.0
            if r == 4:
                j[r] = 0.0
        steps = min_norm_steps(j, f)
        for r in range(6):
            expected = min_norm_step(j[r], f[r])
            assert np.allclose(steps[r], expected, rtol=1e-12, atol=1e-12), (singular, r)
            if r in singular and r != 4:  # the least-squares step: J dx = -f where it can
                assert np.allclose(j[r].T @ (j[r] @ steps[r] + f[r]), 0, atol=1e-10)
    tall = rng.standard_normal((4, 6, 5))
    assert np.allclose(min_norm_steps(tall, f[:4].repeat(2, axis=1)),
                       [min_norm_step(a, b) for a, b in zip(tall, f[:4].repeat(2, axis=1))])


@pytest.mark.parametrize("n", [8, 80, 141])
def test_least_squares_and_normal_solves_of_large_systems(n):
    """lstsq_solution is numpy's minimum-norm least squares (by gelsy above LARGE
    columns): on a full-rank wide matrix, on one with dependent rows (the step is J⁺ f:
    orthogonal to J's null space) and on a tall inconsistent one; solve_normal is the
    solve of a positive definite system, and fails as LU does where a pivot is 0."""
    from mbsl.numeric import lstsq_solution, solve_normal

    rng = np.random.default_rng(n)
    wide = rng.standard_normal((n - 1, n))
    b = rng.standard_normal(n - 1)
    deficient = wide.copy()
    deficient[1] = 2 * deficient[0]  # rank n - 2
    tall = rng.standard_normal((n + 5, n))
    for a, rhs in ((wide, b), (deficient, b), (tall, rng.standard_normal(n + 5))):
        x = lstsq_solution(a, rhs)
        expected = np.linalg.lstsq(a, rhs, rcond=None)[0]
        assert np.allclose(x, expected, rtol=1e-9, atol=1e-9)
        assert np.allclose(a.T @ (a @ x - rhs), 0, atol=1e-8)  # a least-squares point
    null = np.linalg.svd(deficient)[2][-2:]  # the minimum-norm one: no null component
    assert np.allclose(null @ lstsq_solution(deficient, b), 0, atol=1e-9)
    normal = wide @ wide.T
    assert np.allclose(solve_normal(normal, b), np.linalg.solve(normal, b), rtol=1e-9)
    singular = normal.copy()
    singular[1] = singular[:, 1] = 0.0  # J's row 1 zero: its pivot exactly 0
    with pytest.raises(np.linalg.LinAlgError):
        solve_normal(singular, b)


def test_non_polynomial_equations_are_lambdified():
    import sympy

    from mbsl.numeric import _polynomial_terms

    x, y = sympy.symbols("x y")
    assert _polynomial_terms([sympy.sin(x) - y], [x, y]) is None
    assert _polynomial_terms([x ** sympy.Rational(1, 2) - y], [x, y]) is None
    def terms(expr, syms):
        (eq,) = _polynomial_terms([expr], syms)
        return sorted((tuple(sorted(p.items())), c) for c, p in eq)

    assert terms(sympy.sqrt(2) * x * y ** 2 - 3, [x, y]) == [((), -3.0),
                                                            (((0, 1), (1, 2)), math.sqrt(2))]
    # a product not expanded is expanded
    assert terms((x + 1) * (x - 1), [x]) == [((), -1.0), (((0, 2),), 1.0)]
