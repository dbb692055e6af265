"""Spatial mechanisms against the geometry, computed here without the compiler.

- Φ = 0 at configurations from forward (or inverse) kinematics with rotation matrices
  (Rodrigues' formula in numpy), the variable vector filled by name;
- σ_min(dΦ_z) ≈ 0 at singular poses known from the geometry (the elbow arm stretched,
  folded, its tip on the base axis; a Delta's forearms parallel to one plane; the six
  lines of a Gough–Stewart or a 3-RPS dependent) and clearly positive at generic ones;
  rank dΦ_q = ne at generic configurations;
- the Gough–Stewart section: every traced point has its six leg lines dependent, every
  zero of their Plücker determinant in the section's box lies on the traced curve, and
  the 6-UPS version built from leg bodies is singular at the same points;
- a Bennett linkage moves although the Grübler–Kutzbach count says -2, and check says
  its equations are dependent; a generic 4R loop is rigid.
"""

from __future__ import annotations

import os
import re

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # small matrices: one thread is fastest

from functools import lru_cache

import numpy as np
import pytest
from scipy.optimize import brentq, least_squares, minimize

from conftest import EXAMPLES, UPS_LOCK_REACHABLE, compile_example, compile_variant
from mbsl import solve
from mbsl.driver import compile_text
from mbsl.frontend.sol import read_file
from mbsl.numeric import PHI_KINDS, NumericSystem, numeric_rank
from mbsl.trace import trace

# ------------------------------------------------------------------ geometry
def rot(axis, angle) -> np.ndarray:
    """Rodrigues' formula: the rotation by angle about the unit vector along axis."""
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * (k @ k)


X, Y, Z = np.eye(3)


def frame(prefix: str, r: np.ndarray) -> dict:
    """The nine variables of a body's frame: its axes u, v, w (columns of R)."""
    return {f"{prefix}_{a}{c}": r[i, k] for k, a in enumerate("uvw")
            for i, c in enumerate("xyz")}


def angle(name: str, theta: float) -> dict:
    return {f"c_{name}": np.cos(theta), f"s_{name}": np.sin(theta)}


def limited(name: str, value: float, lo: float, hi: float) -> dict:
    """A limited variable and its slack angle: value = m + h sin, cos >= 0."""
    s = (value - (lo + hi) / 2) / ((hi - lo) / 2)
    assert -1 <= s <= 1, f"{name} = {value} is beyond its limit [{lo}, {hi}]"
    return {name: value, f"c_{name}": np.sqrt(1 - s * s), f"s_{name}": s}


def plucker(points, directions) -> np.ndarray:
    """Rows [u, p × u] of the lines through the points along the (normalized) directions."""
    u = np.asarray(directions, dtype=float)
    u = u / np.linalg.norm(u, axis=-1, keepdims=True)
    return np.concatenate([u, np.cross(np.asarray(points, dtype=float), u)], axis=-1)


def relative_smin(m: np.ndarray) -> float:
    s = np.linalg.svd(m, compute_uv=False)
    return float(s[-1] / s[0])


# ---------------------------------------------------------- compiled systems
class Phi:
    """Φ of an example (its kinematic, circle and limit rows, no section) over q."""

    def __init__(self, system):
        self.system = system
        rows = [i for i, e in enumerate(system.equations)
                if e.kind in PHI_KINDS and e.relation == "="]
        q = [v.name for v in system.variables if v.kind not in ("multiplier", "aux")]
        self.num = NumericSystem.from_system(system, equations=rows, variables=q)
        self.rows = rows
        rank = system.rank
        self.z = [self.num.index(n) for n in rank.z] if rank else []
        mult_rows = {row for _, row in rank.multipliers} if rank else set()
        self.zrows = [k for k, row in enumerate(rows) if row in mult_rows]

    def vector(self, values: dict) -> np.ndarray:
        names = self.num.names
        missing = sorted(set(names) - set(values))
        extra = sorted(set(values) - set(names))
        assert not missing and not extra, f"missing {missing}, unknown {extra}"
        return np.array([float(values[n]) for n in names])

    def residual(self, values: dict) -> float:
        return self.num.residual(self.vector(values))

    def inside(self, values: dict) -> bool:
        return self.num.inside(self.vector(values), 1e-9)

    def smin_z(self, values: dict) -> float:
        """σ_min/σ_max of dΦ_z, the rows that get a multiplier."""
        j = self.num.J(self.vector(values))
        return relative_smin(j[np.ix_(self.zrows, self.z)])

    def rank_q(self, values: dict) -> int:
        return numeric_rank(self.num.J(self.vector(values)))


@lru_cache(maxsize=None)
def phi(name: str) -> Phi:
    return Phi(compile_example(name))


@lru_cache(maxsize=None)
def ups_full() -> Phi:
    """The 6-UPS with its legs' joints kept (the lock reachable: conftest)."""
    return Phi(compile_variant("gough_stewart_ups", *UPS_LOCK_REACHABLE))


# ------------------------------------------------------------ Gough–Stewart
RB, RP, TB, TP = 1.0, 0.6, np.radians(15), np.radians(25)
BASE = np.array([[RB * np.cos(a), RB * np.sin(a), 0.0] for a in
                 (-TB, TB, 2 * np.pi / 3 - TB, 2 * np.pi / 3 + TB, 4 * np.pi / 3 - TB,
                  4 * np.pi / 3 + TB)])
PLATFORM = np.array([[RP * np.cos(a), RP * np.sin(a), 0.0] for a in
                     (-np.pi / 3 + TP, np.pi / 3 - TP, np.pi / 3 + TP, np.pi - TP, np.pi + TP,
                      5 * np.pi / 3 - TP)])
SECTION_R = rot(X, np.radians(40))  # section platform.orientation = rot(x, 40*deg)


def gough_lines(p, r) -> np.ndarray:
    """The 6x6 Plücker matrix of the leg lines: u the unit leg direction, b the platform
    point relative to the platform origin (world coordinates)."""
    b = PLATFORM @ r.T
    return plucker(b, np.asarray(p) + b - BASE)


def gough_legs(p, r) -> dict:
    out = {f"platform_{c}": p[i] for i, c in enumerate("xyz")}
    out.update(frame("platform", r))
    legs = np.asarray(p) + PLATFORM @ r.T - BASE
    out.update({f"l{i + 1}": np.linalg.norm(d) for i, d in enumerate(legs)})
    return out


def gough_ups(p, r) -> dict:
    """The 6-UPS configuration: each lower body's frame Rot(x, a)·Rot(y, b) turns its z
    axis onto the leg, w = (sin b, -sin a cos b, cos a cos b); of that frame only w is
    variables (the strokes multiply it; u and v, which no equation uses, are left out)."""
    out = {f"platform_{c}": p[i] for i, c in enumerate("xyz")}
    out.update(frame("platform", r))
    for i, d in enumerate(np.asarray(p) + PLATFORM @ r.T - BASE):
        n = np.linalg.norm(d)
        w = d / n
        b = np.arcsin(w[0])
        a = np.arctan2(-w[1], w[2])
        lower = rot(X, a) @ rot(Y, b)
        assert np.allclose(lower[:, 2], w)
        out.update({k: v for k, v in frame(f"lower{i + 1}", lower).items()
                    if k.startswith(f"lower{i + 1}_w")})
        out.update(angle(f"u{i + 1}_1", a))
        out.update(angle(f"u{i + 1}_2", b))
        out[f"l{i + 1}"] = n
    return out


GENERIC_POSE = (np.array([0.1, -0.2, 1.1]), rot((1, 2, 3), 0.3))


@pytest.fixture(scope="module")
def gough_trace():
    system = compile_example("gough_stewart")
    num = NumericSystem.from_system(system)
    result = trace(num, n_seeds=200, step=0.05, seed=0)
    assert result.dimension == 1 and len(result.points) > 50
    return num, result


def _traced_poses(num, result):
    pts = result.points
    p = pts[:, [num.index(f"platform_{c}") for c in "xyz"]]
    r = np.stack([pts[:, [num.index(f"platform_{a}{c}") for c in "xyz"]] for a in "uvw"],
                 axis=-1)
    return p, r


def test_gough_traced_points_have_dependent_leg_lines(gough_trace):
    num, result = gough_trace
    p, r = _traced_poses(num, result)
    # the section holds: z = 1 and the orientation rot(x, 40 deg)
    assert np.max(np.abs(p[:, 2] - 1)) < 1e-10
    assert np.max(np.abs(r - SECTION_R)) < 1e-10
    worst = max(relative_smin(gough_lines(pi, ri)) for pi, ri in zip(p, r))
    assert worst < 1e-9
    # the test tells a generic pose apart
    assert relative_smin(gough_lines(*GENERIC_POSE)) > 1e-2
    assert relative_smin(gough_lines(np.array([0.3, -0.4, 1.0]), SECTION_R)) > 1e-2


def _polyline_distance(q, pieces) -> float:
    """Distance from the point q to the traced curves (segments between traced points)."""
    best = np.inf
    for c in pieces:
        if len(c) == 1:
            best = min(best, float(np.linalg.norm(c[0] - q)))
            continue
        a, b = c[:-1], c[1:]
        ab = b - a
        t = np.clip(np.einsum("ij,ij->i", q - a, ab) / np.maximum(
            np.einsum("ij,ij->i", ab, ab), 1e-300), 0, 1)
        best = min(best, float(np.min(np.linalg.norm(a + t[:, None] * ab - q, axis=1))))
    return best


def test_every_zero_of_the_plucker_determinant_is_on_the_traced_curve(gough_trace):
    num, result = gough_trace
    ix, iy = num.index("platform_x"), num.index("platform_y")
    pieces = [c[:, [ix, iy]] for c in result.pieces]
    xs = np.linspace(-1.5, 1.5, 151)
    grid = np.array([[(x, y, 1.0) for x in xs] for y in xs])
    b = PLATFORM @ SECTION_R.T
    lines = plucker(b, grid[..., None, :] + b - BASE)  # (151, 151, 6, 6)
    det = np.linalg.det(lines)
    smin = np.linalg.svd(lines, compute_uv=False)
    smin = smin[..., -1] / smin[..., 0]
    zeros = []
    # simple zeros: sign changes between neighbours, located by linear interpolation
    for axis in (0, 1):
        a = det if axis == 1 else det.T
        k, m = np.nonzero(np.sign(a[:, :-1]) * np.sign(a[:, 1:]) < 0)
        for i, j in zip(k, m):
            t = a[i, j] / (a[i, j] - a[i, j + 1])
            u = xs[j] + t * (xs[j + 1] - xs[j])
            zeros.append((u, xs[i]) if axis == 1 else (xs[i], u))
    assert len(zeros) > 100
    # zeros without a sign change (tangencies): local minima of sigma_min, refined
    for i in range(1, len(xs) - 1):
        for j in range(1, len(xs) - 1):
            v = smin[i, j]
            if v < 1e-2 and v <= smin[i - 1:i + 2, j - 1:j + 2].min():
                f = lambda q: relative_smin(gough_lines(np.array([q[0], q[1], 1.0]),
                                                        SECTION_R))
                res = minimize(f, [xs[j], xs[i]], method="Nelder-Mead",
                               options={"xatol": 1e-10, "fatol": 1e-14})
                if res.fun < 1e-8:
                    zeros.append(tuple(res.x))
    far = [(z, d) for z in zeros if (d := _polyline_distance(np.array(z), pieces)) > 5e-3]
    assert not far, f"zeros of the Plücker determinant away from the traced curve: {far[:5]}"


def test_gough_from_leg_bodies_is_singular_where_the_leg_version_is(gough_trace):
    """The 6-UPS formulation (universal joints, prismatic legs, spherical joints, loops
    closed at five spherical joints) at the leg version's traced points: assembled, and
    its dPhi_z rank-deficient; at generic poses it is not. Both lowerings: the legs'
    joints kept, and each leg as its length (the example: the lock out of reach)."""
    num, result = gough_trace
    p, r = _traced_poses(num, result)
    picks = np.linspace(0, len(p) - 1, 12).astype(int)
    for ups, config in ((ups_full(), gough_ups), (phi("gough_stewart_ups"), gough_legs)):
        for k in picks:
            values = config(p[k], r[k])
            assert ups.residual(values) < 1e-9
            assert ups.inside(values)
            assert ups.smin_z(values) < 1e-8
        for pose in (GENERIC_POSE, (np.array([0.3, -0.4, 1.0]), SECTION_R)):
            values = config(*pose)
            assert ups.residual(values) < 1e-12
            assert ups.smin_z(values) > 1e-4
            assert ups.rank_q(values) == ups.num.m


def _gough_singular_pose():
    """A zero of the Plücker determinant on the line x = 0 of the section, by bisection."""
    f = lambda y: np.linalg.det(gough_lines(np.array([0.0, y, 1.0]), SECTION_R))
    ys = np.linspace(-1.5, 1.5, 61)
    vals = [f(y) for y in ys]
    k = next(i for i in range(60) if vals[i] * vals[i + 1] < 0)
    return np.array([0.0, brentq(f, ys[k], ys[k + 1], xtol=1e-14), 1.0]), SECTION_R


def test_gough_legs_numerical_truth():
    g = phi("gough_stewart")
    values = gough_legs(*GENERIC_POSE)
    assert g.residual(values) < 1e-12
    assert g.rank_q(values) == g.num.m == 12
    assert g.smin_z(values) > 1e-2
    singular = gough_legs(*_gough_singular_pose())
    assert g.residual(singular) < 1e-12
    assert g.smin_z(singular) < 1e-10


def test_gough_legs_and_ups_agree_at_random_poses():
    """Φ = 0 for both formulations at the same poses, and the two σ_min(dΦ_z) vanish
    together: both are zero exactly where the leg lines are dependent."""
    g, ups, lean = phi("gough_stewart"), ups_full(), phi("gough_stewart_ups")
    rng = np.random.default_rng(5)
    for _ in range(5):
        p = np.array([rng.uniform(-0.4, 0.4), rng.uniform(-0.4, 0.4), rng.uniform(0.8, 1.4)])
        r = rot(rng.normal(size=3), rng.uniform(0, 0.5))
        assert g.residual(gough_legs(p, r)) < 1e-12
        assert ups.residual(gough_ups(p, r)) < 1e-12
        assert lean.residual(gough_legs(p, r)) < 1e-12
        assert g.rank_q(gough_legs(p, r)) == g.num.m
        assert ups.rank_q(gough_ups(p, r)) == ups.num.m
        assert lean.rank_q(gough_legs(p, r)) == lean.num.m
        lines = relative_smin(gough_lines(p, r))
        assert (lines > 1e-3) == (g.smin_z(gough_legs(p, r)) > 1e-4) \
            == (ups.smin_z(gough_ups(p, r)) > 1e-5) \
            == (lean.smin_z(gough_legs(p, r)) > 1e-4)


# ---------------------------------------------------------------- elbow arm
H, L2, L3 = 1.0, 1.0, 0.8


def elbow(j1, j2, j3) -> dict:
    base = rot(Z, j1)
    upper = base @ rot(Y, j2)
    fore = upper @ rot(Y, j3)
    tip = np.array([0, 0, H]) + upper @ [L2, 0, 0] + fore @ [L3, 0, 0]
    out = {}
    # j2 and j3 have parallel axes: the forearm's angle about them, j2 + j3, is the
    # variable (the shoulder's is j2's own); no frame variables
    for name, t in (("j1", j1), ("j2", j2), ("fore", j2 + j3)):
        out.update(angle(name, t))
    out.update({f"P_{c}": tip[i] for i, c in enumerate("xyz")})
    return out


def test_elbow_arm_numerical_truth():
    e = phi("elbow_arm")
    generic = elbow(0.3, 0.4, 0.9)
    assert e.residual(generic) < 1e-12
    assert e.rank_q(generic) == e.num.m == 6
    assert e.smin_z(generic) > 1e-2
    # on the base axis: l2 cos j2 + l3 cos(j2 + j3) = 0 puts the tip at x = y = 0
    j3 = 1.0
    j2 = np.arctan2(L2 + L3 * np.cos(j3), L3 * np.sin(j3))
    on_axis = elbow(0.7, j2, j3)
    assert abs(on_axis["P_x"]) < 1e-12 and abs(on_axis["P_y"]) < 1e-12
    for name, values in (("stretched", elbow(0.3, 0.4, 0.0)), ("folded", elbow(0.3, 0.4, np.pi)),
                         ("tip on the base axis", on_axis)):
        assert e.residual(values) < 1e-12, name
        assert e.smin_z(values) < 1e-12, name
    # the formulation is exact at every pose, not only at these
    rng = np.random.default_rng(2)
    for t in rng.uniform(-np.pi, np.pi, (10, 3)):
        assert e.residual(elbow(*t)) < 1e-12


# ------------------------------------------------------------- Delta robots
def rim(radius, a):
    return np.array([radius * np.cos(a), radius * np.sin(a), 0.0])


DELTA_ANGLES = (np.pi / 2, 7 * np.pi / 6, 11 * np.pi / 6)


def linear_delta(p, below=()) -> tuple:
    """Inverse kinematics: carriage i at height s_i on its rail, the rod of length L from it
    to the platform point; above the platform, or below it for the carriages in below.
    Returns the configuration and the three rod vectors."""
    R, r, L = 1.0, 0.25, 1.1
    out = {f"P_{c}": p[i] for i, c in enumerate("xyz")}
    rods = []
    for k, a in enumerate(DELTA_ANGLES):
        q = np.asarray(p) + rim(r, a) - rim(R, a)
        h = np.sqrt(L * L - q[0] ** 2 - q[1] ** 2)
        s = q[2] + (-h if k in below else h)
        out[f"s{k + 1}"] = s
        rods.append(q - [0, 0, s])
    return out, np.array(rods)


def _singular_on_segment(f, t0, t1, n=200):
    """A zero of f on [t0, t1] (a sign change, then bisection)."""
    ts = np.linspace(t0, t1, n)
    vals = [f(t) for t in ts]
    k = next(i for i in range(n - 1) if vals[i] * vals[i + 1] < 0)
    return brentq(f, ts[k], ts[k + 1], xtol=1e-14)


def test_linear_delta_numerical_truth():
    d = phi("linear_delta")
    generic, rods = linear_delta([0.1, 0.05, 1.0])
    assert d.residual(generic) < 1e-12 and d.inside(generic)
    assert d.rank_q(generic) == d.num.m == 3
    assert d.smin_z(generic) > 1e-2
    assert relative_smin(rods) > 1e-2
    # carriage 1 below the platform: its rod and the two others parallel to one plane on
    # the segment x = 0, y in [0, 0.4]
    det = lambda y: np.linalg.det(linear_delta([0.0, y, 1.0], below=(0,))[1])
    y = _singular_on_segment(det, 0.0, 0.4)
    singular, rods = linear_delta([0.0, y, 1.0], below=(0,))
    assert d.residual(singular) < 1e-12 and d.inside(singular)
    assert relative_smin(rods) < 1e-12
    assert d.smin_z(singular) < 1e-10


def test_linear_delta_with_every_carriage_above_is_never_singular():
    """The platform centre lies below the plane of the three carriages when all are above
    it: the rods are never parallel to one plane (why the example's section looks at the
    assembly modes with a carriage below)."""
    xs = np.linspace(-0.6, 0.6, 41)
    worst = np.inf
    with np.errstate(invalid="ignore"):
        for x in xs:
            for y in xs:
                rods = linear_delta([x, y, 1.0])[1]
                if np.all(np.isfinite(rods)):
                    worst = min(worst, relative_smin(rods))
    assert worst > 1e-2


def test_linear_delta_section_is_the_forward_singularity():
    d = phi("linear_delta")
    system = compile_example("linear_delta")
    num = NumericSystem.from_system(system)
    result = trace(num, n_seeds=60, step=0.05, seed=0)
    assert result.dimension == 1 and len(result.points) > 100
    for x in result.points:
        values = {n: x[num.index(n)] for n in d.num.names}
        rods = linear_delta([values["P_x"], values["P_y"], values["P_z"]])[1]
        # the traced configuration's own rods, from its carriage heights
        rods[:, 2] = values["P_z"] - np.array([values[f"s{k}"] for k in (1, 2, 3)])
        assert abs(values["P_z"] - 1) < 1e-10
        assert relative_smin(rods) < 1e-8


DELTA_LIMIT = (-np.pi / 3, np.pi / 2)  # the example's arm limits


def rotary_delta(p, branch=(-1, -1, -1)) -> tuple:
    """Inverse kinematics: arm i turns about the tangent t_i at A_i = R e_i, its elbow at
    E_i = A_i + Rot(t_i, q_i)(la e_i) = A_i + la (cos q_i e_i - sin q_i z); the forearm of
    length lb reaches the platform point: rho cos q - zeta sin q = K, two roots (branch;
    -1 is the elbow out, the one within the arm limits). With each arm's limit variables:
    cr = cos(q - mu) for the limit's centre mu and half-width w, t = sqrt(cr - cos w)."""
    R, r, la, lb = 0.5, 0.2, 0.5, 1.1
    mu, w = sum(DELTA_LIMIT) / 2, (DELTA_LIMIT[1] - DELTA_LIMIT[0]) / 2
    out = {f"P_{c}": p[i] for i, c in enumerate("xyz")}
    forearms = []
    for k, a in enumerate(DELTA_ANGLES):
        e, t = rim(1, a), np.array([-np.sin(a), np.cos(a), 0.0])
        q_vec = np.asarray(p) + r * e - R * e
        rho, zeta = q_vec @ e, q_vec[2]
        big_k = (q_vec @ q_vec + la * la - lb * lb) / (2 * la)
        q = np.arctan2(-zeta, rho) + branch[k] * np.arccos(big_k / np.hypot(rho, zeta))
        elbow = R * e + rot(t, q) @ (la * e)
        assert np.allclose(elbow, R * e + la * (np.cos(q) * e - np.sin(q) * Z))
        out.update(angle(f"q{k + 1}", q))
        cr = np.cos(q - mu)
        out[f"cr_lim{k + 1}"] = cr
        out[f"t_lim{k + 1}"] = np.sqrt(max(cr - np.cos(w), 0.0))  # NaN-free beyond the limit
        forearms.append(np.asarray(p) + r * e - elbow)
    forearms = np.array(forearms)
    assert np.allclose(np.linalg.norm(forearms, axis=1), lb)
    return out, forearms


def test_rotary_delta_numerical_truth():
    d = phi("rotary_delta")
    generic, forearms = rotary_delta([0.1, -0.05, -0.9])
    assert d.residual(generic) < 1e-12 and d.inside(generic)
    assert d.rank_q(generic) == d.num.m == 12
    assert d.smin_z(generic) > 1e-2 and relative_smin(forearms) > 1e-2
    # the forearms parallel to one plane, arm 2 on its other branch (elbow in), on x = 0:
    # a configuration of the free arms, beyond the limits (q2 = 161 degrees)
    det = lambda y: np.linalg.det(rotary_delta([0.0, y, -0.9], (-1, 1, -1))[1])
    y = _singular_on_segment(det, 0.8, 0.95)
    singular, forearms = rotary_delta([0.0, y, -0.9], (-1, 1, -1))
    assert relative_smin(forearms) < 1e-12
    assert not d.inside(singular) and singular["cr_lim2"] < np.cos(5 * np.pi / 12)
    # the boundary of the workspace: arm 1 straight down (its upper limit), P.x = 0
    edge, forearms = rotary_delta([0.0, 0.3 - np.sqrt(1.05), -0.9])
    assert np.isclose(np.arctan2(edge["s_q1"], edge["c_q1"]), np.pi / 2)
    assert d.residual(edge) < 1e-12 and d.inside(edge)
    assert relative_smin(forearms) > 1e-2  # no forward singularity, a limit: t_lim1 = 0
    assert edge["t_lim1"] < 1e-7 and d.smin_z(edge) < 1e-7


# ------------------------------------------------------------------ 3-RPS
def three_rps(height, roll, pitch) -> tuple:
    """A 3-RPS pose from the platform's height, roll and pitch: its x, y and yaw follow
    from the three legs staying in their planes, (B_i - A_i)·t_i = 0 (solved here);
    leg i is Rot(t_i, r_i) z, so its direction is sin r_i e_i + cos r_i z. Returns the
    configuration and the 6x6 Plücker matrix of the leg lines and of the constraint
    forces (through B_i along t_i, the revolute axis)."""
    R, r = 1.0, 0.5
    e = [rim(1, a) for a in DELTA_ANGLES]
    t = [np.array([-np.sin(a), np.cos(a), 0.0]) for a in DELTA_ANGLES]

    def pose(v):
        rr = rot(Z, v[2]) @ rot(Y, pitch) @ rot(X, roll)
        return np.array([v[0], v[1], height]), rr

    def planes(v):
        p, rr = pose(v)
        return [(p + rr @ (r * e[k]) - R * e[k]) @ t[k] for k in range(3)]

    v = least_squares(planes, [0.0, 0.0, 0.0], xtol=1e-15, ftol=1e-15, gtol=1e-15).x
    assert max(abs(x) for x in planes(v)) < 1e-13
    p, rr = pose(v)
    out = {f"P_{c}": p[i] for i, c in enumerate("xyz")}
    out.update(frame("platform", rr))
    out["N_z"] = p[2] + 0.5 * rr[2, 2]  # the example's point 0.5 along the platform's normal
    points, dirs = [], []
    for k in range(3):
        b = p + rr @ (r * e[k])
        d = b - R * e[k]
        length = np.linalg.norm(d)
        theta = np.arctan2(d @ e[k], d[2])
        assert np.allclose(rot(t[k], theta) @ Z * length, d)
        out.update(angle(f"r{k + 1}", theta))
        out.update(limited(f"p{k + 1}", length, 0.5, 2))
        points += [b, b]
        dirs += [d, t[k]]
    return out, plucker(points, dirs)


#: what the 3-RPS's lowering leaves out: each leg's revolute angle (a leg lowered by its
#: plane and its length, the leg and rod bodies without frames of their own) and the
#: entries of the platform's third axis w = u x v that no other equation uses: all but
#: w's z, which the point N of the tilt bound needs
THREE_RPS_PROJECTED = {f"{cs}_r{k}" for cs in "cs" for k in (1, 2, 3)} | \
    {"platform_wx", "platform_wy"}


def _projected(m, values: dict) -> dict:
    assert set(values) - set(m.num.names) == THREE_RPS_PROJECTED
    return {k: v for k, v in values.items() if k in m.num.names}


def test_three_rps_numerical_truth():
    m = phi("three_rps")
    generic, lines = three_rps(1.0, 0.2, -0.1)
    generic = _projected(m, generic)
    assert m.residual(generic) < 1e-12 and m.inside(generic)
    # u, v orthonormal (3), w's z = (u x v)'s (1), each leg's plane and length (6), N (1),
    # the limits (6)
    assert m.rank_q(generic) == m.num.m == 17
    assert m.smin_z(generic) > 1e-3 and relative_smin(lines) > 1e-2
    # tilting the platform about x at height 1 until the six lines are dependent: Phi
    # holds and dPhi_z is singular there, beyond the example's 60-degree tilt bound
    det = lambda a: np.linalg.det(three_rps(1.0, a, 0.0)[1])
    a = _singular_on_segment(det, 0.0, 1.5, 60)
    singular, lines = three_rps(1.0, a, 0.0)
    singular = _projected(m, singular)
    assert m.residual(singular) < 1e-12 and relative_smin(lines) < 1e-12
    assert m.smin_z(singular) < 1e-10
    assert a > np.radians(60) and singular["N_z"] < 1.25 and not m.inside(singular)


def test_three_rps_traced_set_is_where_the_leg_and_constraint_lines_are_dependent():
    """Each point the trace finds on the example (the platform tilted at most 60 degrees):
    the three leg lines and the three constraint lines (through each ball joint along its
    revolute axis) are dependent there, and not at the generic pose."""
    system = compile_example("three_rps")
    num = NumericSystem.from_system(system)
    result = trace(num, 200, 0.05, 0)
    assert len(result.points) > 200
    orientation = system.mechanism.quantities["platform.orientation"].expr
    R, r = 1.0, 0.5
    e = [rim(1, a) for a in DELTA_ANGLES]
    t = [np.array([-np.sin(a), np.cos(a), 0.0]) for a in DELTA_ANGLES]
    for x in result.points[::10]:
        v = dict(zip(num.names, x))
        p = np.array([v["P_x"], v["P_y"], v["P_z"]])
        u, w = [np.array([v[f"platform_{a}{c}"] for c in "xyz"]) for a in "uv"]
        rr = np.column_stack([u, w, np.cross(u, w)])
        assert abs(rr[2, 2] - v["platform_wz"]) < 1e-9
        # the orientation a picture or a role uses: w's x and y, left out of the system,
        # are (u x v)'s
        subs = {sym: v[sym.name] for sym in orientation.free_symbols}
        assert np.allclose(np.array(orientation.xreplace(subs), dtype=float), rr, atol=1e-9)
        assert np.allclose(rr.T @ rr, np.eye(3), atol=1e-9) and np.linalg.det(rr) > 0
        assert rr[2, 2] >= 0.5 - 1e-9  # the tilt bound
        points, dirs = [], []
        for k in range(3):
            b = p + rr @ (r * e[k])
            assert abs(np.linalg.norm(b - R * e[k]) - v[f"p{k + 1}"]) < 1e-9
            points += [b, b]
            dirs += [b - R * e[k], t[k]]
        assert relative_smin(plucker(points, dirs)) < 1e-7


# ------------------------------------------------------------------ Bennett
def _dh(theta, a, alpha):
    """Denavit–Hartenberg: the frames F_1 = I, F_(i+1) = F_i Rz(theta_i) Tx(a_i) Rx(alpha_i);
    joint i turns about the z axis of F_i through its origin."""
    frames = [np.eye(4)]
    for t, ai, al in zip(theta, a, alpha):
        step = np.eye(4)
        step[:3, :3] = rot(Z, t) @ rot(X, al)
        step[:3, 3] = rot(Z, t) @ [ai, 0, 0]
        frames.append(frames[-1] @ step)
    return frames


BENNETT_A = (1.0, np.sin(np.radians(70)) / np.sin(np.radians(40))) * 2  # a1 = a3, a2 = a4
BENNETT_ALPHA = (np.radians(40), np.radians(70)) * 2  # a1 / sin(alpha1) = a2 / sin(alpha2)


def bennett_angles(theta1: float, guess) -> np.ndarray:
    """The joint angles that close the loop (F_5 = F_1) for a given first angle."""
    def gap(x):
        return (_dh([theta1, *x], BENNETT_A, BENNETT_ALPHA)[4] - np.eye(4))[:3].ravel()
    x = least_squares(gap, guess, xtol=1e-15, ftol=1e-15, gtol=1e-15).x
    assert np.max(np.abs(gap(x))) < 1e-12
    return np.array([theta1, *x])


def four_r_source(name: str, origins, axes) -> str:
    """A 4R loop ground - b1 - b2 - b3 - ground; every body's frame is the world's at the
    reference configuration, so each joint's end and axis are its world coordinates."""
    bodies = ["ground", "b1", "b2", "b3", "ground"]
    vec = lambda v: "(" + ", ".join(repr(float(x)) for x in v) + ")"
    lines = [f"mechanism {name}", "spatial", "body b1, b2, b3"]
    for i in range(4):
        o = vec(origins[i])
        lines.append(f"revolute r{i + 1}: {bodies[i]}{o} -- {bodies[i + 1]}{o} axis {vec(axes[i])}")
    return "\n".join(lines) + "\n"


REFERENCE = bennett_angles(1.0, [2.8, -1.0, -2.8])


def bennett_source() -> str:
    frames = _dh(REFERENCE, BENNETT_A, BENNETT_ALPHA)
    return four_r_source("bennett", [f[:3, 3] for f in frames[:4]],
                         [f[:3, 2] for f in frames[:4]])


def bennett_configuration(theta: np.ndarray) -> dict:
    """The variables at joint angles theta: body b_i carries F_i Rz(theta_i), and its
    rotation from the reference is that frame's times the reference frame's inverse."""
    ref = _dh(REFERENCE, BENNETT_A, BENNETT_ALPHA)
    now = _dh(theta, BENNETT_A, BENNETT_ALPHA)
    body = [np.eye(3)] + [now[i][:3, :3] @ rot(Z, theta[i]) @ (ref[i][:3, :3] @ rot(Z, REFERENCE[i])).T
                          for i in range(3)]
    out = frame("b2", body[2])
    joint = theta - REFERENCE
    for i in range(4):
        first, second = body[i], body[(i + 1) % 4]
        # r_(i+1) turns about its axis (world coordinates at the reference) by joint[i]
        assert np.allclose(first.T @ second, rot(ref[i][:3, 2], joint[i]), atol=1e-12)
    for i in (0, 1, 3):
        out.update(angle(f"r{i + 1}", joint[i]))
    out["d_r3"] = 1.0  # the closing joint's axes agree
    return out


def test_bennett_linkage_moves_although_the_count_says_minus_two():
    system = compile_text(bennett_source(), "bennett.mbs")
    assert system.mechanism.model.grubler()[0] == -2  # 3 bodies x 6 - 4 revolute x 5
    m = Phi(system)
    nq, ne = m.num.n, m.num.m
    assert nq - ne == -2
    guess = REFERENCE[1:]
    for theta1 in (1.0, 0.6, 1.3, 1.9):
        theta = bennett_angles(theta1, guess)
        guess = theta[1:]
        values = bennett_configuration(theta)
        assert m.residual(values) < 1e-12
        # a one-parameter family: the tangent space has dimension 1, so 3 equations
        # depend on the others
        assert m.rank_q(values) == nq - 1 == ne - 3


def test_generic_four_r_loop_is_rigid():
    """Four lines in general position, joined by revolute joints: assembled at the
    reference configuration, and rigid there (rank dPhi_q = nq: an isolated point)."""
    rng = np.random.default_rng(3)
    origins = rng.normal(size=(4, 3))
    axes = rng.normal(size=(4, 3))
    system = compile_text(four_r_source("generic_4r", origins, axes / np.linalg.norm(
        axes, axis=1, keepdims=True)), "generic_4r.mbs")
    m = Phi(system)
    names = m.num.names
    values = {n: 0.0 for n in names}
    values.update(frame("b2", np.eye(3)))
    for j in ("r1", "r2", "r4"):
        values.update(angle(j, 0.0))
    values["d_r3"] = 1.0
    assert m.residual(values) < 1e-12
    assert m.rank_q(values) == m.num.n == 16


def test_check_reports_the_bennett_equations_dependent(mbslc, tmp_path):
    path = tmp_path / "bennett.mbs"
    path.write_text(bennett_source(), encoding="utf-8")
    code, out, err = mbslc("check", str(path))
    assert code == 0
    assert "expected dimension: -2 (nq - ne)" in out
    assert "rank dPhi_q: 15 < ne = 18" in out
    assert "warnings: 1" in out
    # the dependent equations are named by the joints they come from
    for where in ("rotation of body b2 through revolute r2 (line 5)",
                  "closure of revolute r3 (line 6)", "circle of angle r1"):
        assert where in err
    if "Gruebler-Kutzbach" in out:  # check's mobility lines (another branch adds them)
        assert "= -2" in out and "overconstrained" in err


# ------------------------------------------------------------------- CUIK
def _real_cuik():
    try:
        return solve.find_cuik(None)
    except solve.CuikNotFound:
        return None


@pytest.mark.skipif(_real_cuik() is None, reason="no cuik binary (PATH or MBSL_CUIK)")
def test_real_cuik_solves_the_elbow_section(mbslc, tmp_path):
    """The real solver on the elbow arm's section (SIGMA = 0.1: about a minute of CPU;
    at 0.05 it took 136 s and returned 874 boxes, 99.4 % of the traced points on them and
    every box crossed by a traced curve). Its boxes and the traced curves agree."""
    keep = tmp_path / "kept"
    code, out, err = mbslc("solve", str(EXAMPLES / "elbow_arm.mbs"), "--sigma", "0.1",
                           "--keep", str(keep), "-o", str(tmp_path / "e.png"), "-q")
    assert code == 0, err
    sol, _ = read_file(str(keep / "elbow_arm.sol"))
    assert sol.complete and sol.statistics.solution_boxes == len(sol.boxes) > 100
    code, out, err = mbslc("trace", str(EXAMPLES / "elbow_arm.mbs"), "--compare",
                           str(keep / "elbow_arm.sol"), "-q")
    assert code == 0, err
    on_boxes = float(re.search(r"traced points on the CUIK boxes: ([\d.]+) %", out).group(1))
    on_curves = float(re.search(r"CUIK boxes on the traced curves: ([\d.]+) %", out).group(1))
    assert on_boxes > 98 and on_curves > 98, out


def test_derived_ranges_contain_an_assembled_configuration_of_the_linear_delta():
    """The linear Delta assembles at P = (0.3, 0, 0.5) (each carriage height from its rod's
    length, below), so the ranges derived for P and the strokes must contain it. Kills the
    mutation that narrowed the derived range of P_x to [-0.234, 0.234] (the x interval of
    `held` scaled by 0.52 in Lowering.held_box; checked by hand), which no other test
    caught (issue 17, part 5)."""
    import math
    from conftest import compile_example
    system = compile_example("linear_delta")
    ranges = {v.name: (float(v.lo), float(v.hi)) for v in system.variables}
    R, r, L = 1.0, 0.25, 1.1
    P = (0.3, 0.0, 0.5)
    config = {"P_x": P[0], "P_y": P[1], "P_z": P[2]}
    for i, a in enumerate((math.pi / 2, 7 * math.pi / 6, 11 * math.pi / 6), 1):
        dx = P[0] + (r - R) * math.cos(a)
        dy = P[1] + (r - R) * math.sin(a)
        config[f"s{i}"] = P[2] + math.sqrt(L * L - dx * dx - dy * dy)  # the carriage above
    assert all(0 <= config[f"s{i}"] <= 2 for i in (1, 2, 3)), config  # within its bound
    for name, value in config.items():
        lo, hi = ranges[name]
        assert lo <= value <= hi, (name, value, (lo, hi))
