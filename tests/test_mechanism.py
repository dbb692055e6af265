"""The mechanism layer's mathematics, checked numerically against the geometry.

Every configuration here is computed from the link lengths in this file
(forward kinematics and circle intersections in numpy), never through the
compiler; the compiler's output only names the variables to fill. For each
mechanism example:

- Φ = 0 at assembled configurations, and dΦ_q has full row rank at generic ones
  (spec mechanisms section 2: exactly C, independent equations);
- σ_min(dΦ_z) vanishes at the singular poses known from the geometry (dead
  centres, aligned links, concurrent leg lines, joints at limits) and is clearly
  positive at generic poses;
- a hand-written twin (the same Φ typed as ``eq`` statements, tests/twins/ and
  the report's examples) gives the same equations after renaming and the same
  singular set;
- the traced singular set is the right one: the four-bar's dead centres, the
  slider-crank's three points, the real CUIK solver's boxes for the 3R arm and
  the planar Stewart platform (tests/cuik-solutions), and a real CUIK run on
  the compiled mechanisms when a ``cuik`` binary is at hand (``MBSL_CUIK`` or
  ``cuik`` on PATH; skipped otherwise).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # small matrices: one thread is fastest

import functools
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
import sympy
from scipy.optimize import brentq
from scipy.spatial import cKDTree

from conftest import EXAMPLES, ROOT, SOLUTIONS, compile_example
from mbsl.algebra import reduce_unit_norms
from mbsl.driver import compile_file, compile_text
from mbsl.numeric import PHI_KINDS, NumericSystem, numeric_rank
from mbsl.passes import Options
from mbsl.trace import project, trace

TWINS = Path(__file__).resolve().parent / "twins"
MECHANISMS = ("three_r_joints", "planar_stewart_legs", "four_bar", "five_bar_joints",
              "slider_crank_joints", "three_rrr")


# ------------------------------------------------------------------ helpers
def e(t):
    return np.array([np.cos(t), np.sin(t)])


def ang(v):
    return float(np.arctan2(v[1], v[0]))


def cross(u, v):
    return float(u[0] * v[1] - u[1] * v[0])


def circle_meet(p, r, q, s, side):
    """The intersection of the circles (p, r) and (q, s) left (side=+1) or right (-1) of
    the line p -> q."""
    p, q = np.asarray(p, float), np.asarray(q, float)
    d = np.linalg.norm(q - p)
    a = (r * r - s * s + d * d) / (2 * d)
    h2 = r * r - a * a
    assert h2 >= -1e-12, "the circles do not meet"
    u = (q - p) / d
    return p + a * u + side * np.sqrt(max(h2, 0.0)) * np.array([-u[1], u[0]])


class Phi:
    """Φ of a compiled system over its configuration variables q (no multipliers), and the
    block dΦ_z of the rank conditions: rows with a multiplier, columns of z."""

    def __init__(self, system):
        self.system = system
        self.q = [v.name for v in system.variables if v.kind != "multiplier"]
        self.rows = [i for i, eq in enumerate(system.equations) if eq.kind in PHI_KINDS]
        self.num = NumericSystem.from_system(system, equations=self.rows, variables=self.q)
        rank = system.rank
        with_xi = [r for _, r in rank.multipliers]
        assert sorted(with_xi + list(rank.rows_without_multiplier)) == self.rows
        self.mrows = [self.rows.index(r) for r in with_xi]
        self.zcols = [self.q.index(n) for n in rank.z]

    def vector(self, values: dict) -> np.ndarray:
        assert set(values) == set(self.q), (sorted(set(self.q) - set(values)),
                                            sorted(set(values) - set(self.q)))
        return np.array([values[n] for n in self.q], dtype=float)

    def residual(self, x) -> float:
        return float(np.max(np.abs(self.num.F(x))))

    def rank_q(self, x) -> int:
        return numeric_rank(self.num.J(x))

    def sigma_min(self, x) -> float:
        block = self.num.J(x)[np.ix_(self.mrows, self.zcols)]
        if block.shape[0] > block.shape[1]:
            return 0.0
        return float(np.linalg.svd(block, compute_uv=False)[-1])

    def inside(self, x, tol=1e-9) -> bool:
        return bool(np.all(x >= self.num.lo - tol) and np.all(x <= self.num.hi + tol))


def var(system, quantity: str) -> str:
    """The emitted variable of a one-variable quantity (P.x, a leg, a slider)."""
    (name,) = system.mechanism.quantities[quantity].variables
    return name


def put_angle(values, system, body, theta):
    c, s = system.mechanism.class_angles[body]
    values[c], values[s] = np.cos(theta), np.sin(theta)


def put_angle_limit(values, system, label, angle, alpha):
    lim = next(l for l in system.limits if l.label == label)
    values[lim.cos_name] = np.cos(angle)
    values[lim.sin_name] = np.sqrt(max(np.cos(angle) - np.cos(alpha), 0.0))


def put_distance_limit(values, system, label, value, lo, hi):
    lim = next(l for l in system.limits if l.label == label)
    s = (value - (lo + hi) / 2) / ((hi - lo) / 2)
    if abs(abs(s) - 1) < 1e-12:  # at the limit: exactly, so the slack cosine is exactly 0
        s = float(np.sign(s))
    values[lim.sin_name] = s
    values[lim.cos_name] = np.sqrt(max(1 - s * s, 0.0))


@functools.lru_cache(maxsize=None)
def example(name: str) -> Phi:
    return Phi(compile_example(name))


@functools.lru_cache(maxsize=None)
def traced(name: str, wrt=None):
    """(system, numeric system, trace result) of an example (or a twin: twins/NAME)."""
    path = TWINS / f"{name[6:]}.mbs" if name.startswith("twins/") else EXAMPLES / f"{name}.mbs"
    system = compile_file(str(path), Options(wrt=wrt))
    num = NumericSystem.from_system(system)
    return system, num, trace(num, n_seeds=200, step=0.05, seed=0)


# ------------------------------------------------------------ the 3R arm
L3 = (4.0, 2.0, 1.0)
A60 = np.pi / 3


def three_r(system, j1, j2, j3):
    th = np.cumsum([j1, j2, j3])
    v = {}
    for body, t in zip(("link1", "link2", "link3"), th):
        put_angle(v, system, body, t)
    tip = sum(l * e(t) for l, t in zip(L3, th))
    v[var(system, "P.x")], v[var(system, "P.y")] = tip
    for k, j in enumerate((j1, j2, j3), 1):
        put_angle_limit(v, system, f"lim{k}", j, A60)
    return v


# folded (a joint at pi) is outside the limits; on a face (one joint at a limit) the
# other two joints' 2x2 Jacobian is singular; on an edge (two at limits) always
J2_FACE = -np.arctan2(np.sin(A60), 2 + np.cos(A60))  # j3 at 60: link2 + link3 along link1
J3_FACE = -np.arctan2(4 * np.sin(A60), 4 * np.cos(A60) + 2)  # j2 at 60: link3 along the tip
THREE_R_SINGULAR = {
    "stretched": (0.4, 0.0, 0.0),
    "stretched at j1's limit": (A60, 0.0, 0.0),
    "j1 at its limit, link3 along link2": (A60, 0.5, 0.0),
    "j3 at its limit, links 2-3 along link1": (0.2, J2_FACE, A60),
    "j2 at its limit, link3 along the tip": (-0.3, A60, J3_FACE),
    "j2 and j3 at their limits": (0.3, A60, -A60),
    "j1 and j2 at their limits": (-A60, -A60, 0.7),
}
THREE_R_GENERIC = {"inside": (0.3, 0.5, -0.4), "j1 at its limit": (A60, 0.5, -0.4),
                   "j2 at its limit": (0.1, -A60, 0.6)}


# --------------------------------------------------- the planar Stewart platform
def stewart(system, l1, l2, phi, side=1):
    """B1 = B2 (the platform point (-1, 0) carries two legs) at l1 from A1 = (-1, 0) and
    l2 from A2 = (1, 0); the platform at angle phi; leg 3 from A3 = (2, 0) to B3."""
    b = circle_meet((-1, 0), l1, (1, 0), l2, side)
    p = b + e(phi)  # B1 = P + R(phi)(-1, 0)
    b3 = p + e(phi)
    l3 = float(np.linalg.norm(b3 - np.array([2.0, 0.0])))
    limited = {lim.label for lim in system.limits}
    assert "l3" not in limited or 1 <= l3 <= 3, "leg 3 out of its limits"
    v = {var(system, "P.x"): p[0], var(system, "P.y"): p[1], "l1": l1, "l2": l2, "l3": l3}
    put_angle(v, system, "platform", phi)
    for k, (value, lo, hi) in enumerate(((l1, np.sqrt(2), 2), (l2, np.sqrt(2), 2),
                                         (l3, 1, 3)), 1):
        if f"l{k}" in limited:
            put_distance_limit(v, system, f"l{k}", value, lo, hi)
    return v, (b, b, b3), ((-1, 0), (1, 0), (2, 0))


def stewart_at(system, l1, l2, phi, side=1):
    return stewart(system, l1, l2, phi, side)[0]


def leg_lines_det(moving, fixed) -> float:
    """det [u_i, B_i x u_i]: zero when the lines of the legs meet in a point (or are
    parallel): the classical test for a forward singularity."""
    rows = []
    for b, a in zip(moving, fixed):
        u = (np.asarray(b) - np.asarray(a)) / np.linalg.norm(np.asarray(b) - np.asarray(a))
        rows.append([u[0], u[1], cross(b, u)])
    return float(np.linalg.det(np.array(rows)))


# ----------------------------------------------------------------- four-bar
FB = dict(a=1.0, b=3.0, c=2.5, d=3.0)
ROCKER_PIVOT = np.array([FB["d"], 0.0])


def four_bar(system, A, B):
    """Crank tip A, coupler end B (the rocker's free end)."""
    v = {}
    put_angle(v, system, "crank", ang(A))
    put_angle(v, system, "coupler", ang(B - A))
    put_angle(v, system, "rocker", ang(B - ROCKER_PIVOT))
    return v


def four_bar_at_crank(system, j1, mode=1):
    A = FB["a"] * e(j1)
    return four_bar(system, A, circle_meet(A, FB["b"], ROCKER_PIVOT, FB["c"], mode))


def four_bar_dead_centre(system, stretched: bool, mode=1):
    """Crank and coupler aligned: B at a + b (stretched) or b - a (folded) from the crank
    pivot, on the rocker's circle."""
    r = FB["a"] + FB["b"] if stretched else FB["b"] - FB["a"]
    B = circle_meet((0, 0), r, ROCKER_PIVOT, FB["c"], mode)
    A = FB["a"] * B / np.linalg.norm(B) * (1 if stretched else -1)
    return four_bar(system, A, B)


def dead_centre_rocker_cosines():
    """cos of the rocker angle at the dead centres: |B|^2 = d^2 + c^2 + 2 d c cos(j4) with
    |B| = a + b (stretched) or b - a (folded)."""
    a, b, c, d = FB["a"], FB["b"], FB["c"], FB["d"]
    return sorted((r * r - d * d - c * c) / (2 * d * c) for r in (a + b, b - a))


# ----------------------------------------------------------------- five-bar
FIVE = dict(d=2.0, a=1.5, b=2.0)


def five_bar(system, L, R, P):
    """Elbows L (left), R (right), end effector P."""
    v = {}
    put_angle(v, system, "left", ang(L))
    put_angle(v, system, "right", ang(R - np.array([FIVE["d"], 0.0])))
    put_angle(v, system, "left_distal", ang(P - L))
    put_angle(v, system, "right_distal", ang(P - R))
    v[var(system, "P.x")], v[var(system, "P.y")] = P
    return v


def five_bar_at(system, j1, j2, side=1):
    L = FIVE["a"] * e(j1)
    R = np.array([FIVE["d"], 0.0]) + FIVE["a"] * e(j2)
    return five_bar(system, L, R, circle_meet(L, FIVE["b"], R, FIVE["b"], side))


# ------------------------------------------------------------- slider-crank
SC = dict(r=1.0, L=3.0)


def slider_crank(system, th):
    A = SC["r"] * e(th)
    x = A[0] + np.sqrt(SC["L"] ** 2 - A[1] ** 2)
    v = {"s": x}
    assert var(system, "s") == "s"
    put_angle(v, system, "crank", th)
    put_angle(v, system, "conrod", ang(np.array([x, 0.0]) - A))
    put_distance_limit(v, system, "stroke", x, 2.5, 4.5)
    return v


# --------------------------------------------------------------------- 3-RRR
RRR = dict(rb=2.0, rp=0.5, la=1.2, lb=1.2)
RRR_ANGLES = (np.pi / 2, 7 * np.pi / 6, 11 * np.pi / 6)


def three_rrr(system, P, phi, sides=(1, 1, 1)):
    """The platform at centre P and angle phi; elbow i on the given side of A_i -> B_i.
    Returns the values and the leg lines' determinant."""
    v = {var(system, "P.x"): P[0], var(system, "P.y"): P[1]}
    put_angle(v, system, "platform", phi)
    moving, fixed = [], []
    for i, (alpha, side) in enumerate(zip(RRR_ANGLES, sides), 1):
        A = RRR["rb"] * e(alpha)
        B = np.asarray(P, float) + RRR["rp"] * e(alpha + phi)
        M = circle_meet(A, RRR["la"], B, RRR["lb"], side)
        put_angle(v, system, f"a{i}", ang(M - A))
        put_angle(v, system, f"b{i}", ang(B - M))
        moving.append(B)
        fixed.append(M)
    return v, leg_lines_det(moving, fixed)


def three_rrr_singular_x(y=0.0, phi=0.0, sides=(1, -1, 1)):
    """P.x values (at P.y = y, angle phi, elbows on the given sides) where the distal links'
    lines are concurrent, found from the geometry by bracketing sign changes of the
    determinant of the lines."""
    system = example("three_rrr").system

    def det(x):
        return three_rrr(system, (x, y), phi, sides)[1]

    xs = np.linspace(-0.8, 0.8, 33)
    dets = [det(x) for x in xs]
    return [brentq(det, x0, x1, xtol=1e-15, rtol=1e-15)
            for x0, x1, d0, d1 in zip(xs, xs[1:], dets, dets[1:]) if d0 * d1 < 0]


# ------------------------------------------------- configurations, by example
def configurations(name):
    """(generic, singular): dicts label -> variable values, from the geometry alone."""
    system = example(name).system
    if name == "three_r_joints":
        return ({k: three_r(system, *j) for k, j in THREE_R_GENERIC.items()},
                {k: three_r(system, *j) for k, j in THREE_R_SINGULAR.items()})
    if name == "planar_stewart_legs":
        # singular w.r.t. P: interior poses never are (P and the angle move freely);
        # on the face l1 = 2, where the platform's x axis is along A1 B1; on every edge
        b = circle_meet((-1, 0), 2.0, (1, 0), 1.6, 1)
        along = ang(b - np.array([-1.0, 0.0]))
        return ({"inside": stewart_at(system, 1.6, 1.7, 0.3),
                 "inside, mirrored": stewart_at(system, 1.5, 1.9, -0.2, -1),
                 "l1 at its limit": stewart_at(system, 2.0, 1.6, along - 0.4)},
                {"l1 at its limit, platform along leg 1": stewart_at(system, 2.0, 1.6, along),
                 "l1 and l2 at their limits": stewart_at(system, 2.0, 2.0, 0.3),
                 "l1 at its upper, l2 at its lower limit": stewart_at(system, 2.0, np.sqrt(2),
                                                                      0.3)})
    if name == "four_bar":
        return ({"j1 = 1": four_bar_at_crank(system, 1.0),
                 "j1 = 2.5, other mode": four_bar_at_crank(system, 2.5, -1)},
                {f"{'stretched' if s else 'folded'}, mode {m}": four_bar_dead_centre(system, s, m)
                 for s in (True, False) for m in (1, -1)})
    if name == "five_bar_joints":
        L = FIVE["a"] * e(1.6)
        R = circle_meet(L, 2 * FIVE["b"], (FIVE["d"], 0), FIVE["a"], -1)
        elbow = circle_meet((0, 0), FIVE["a"], (FIVE["d"], 0), FIVE["a"], 1)
        return ({"j1 = 1.9, j2 = 1": five_bar_at(system, 1.9, 1.0),
                 "j1 = 2.2, j2 = 1.2, P below": five_bar_at(system, 2.2, 1.2, -1)},
                {"distal links stretched": five_bar(system, L, R, (L + R) / 2),
                 "distal links folded (elbows coincide)":
                     five_bar(system, elbow, elbow, elbow + FIVE["b"] * e(0.7))})
    if name == "slider_crank_joints":
        return ({"th = 1": slider_crank(system, 1.0), "th = -1.5": slider_crank(system, -1.5)},
                {"dead centre": slider_crank(system, 0.0),
                 "stroke limit, crank up": slider_crank(system, np.arccos(-0.35)),
                 "stroke limit, crank down": slider_crank(system, -np.arccos(-0.35))})
    if name == "three_rrr":
        roots = three_rrr_singular_x()
        assert roots
        generic = {"centred": three_rrr(system, (0.0, 0.0), 0.0)[0],
                   "off centre, turned": three_rrr(system, (0.2, -0.1), 0.3)[0]}
        singular = {f"concurrent lines at P.x = {x:.4f}":
                    three_rrr(system, (x, 0.0), 0.0, (1, -1, 1))[0] for x in roots}
        return generic, singular
    raise KeyError(name)


# ======================================================== 1. numerical truth
@pytest.mark.parametrize("name", MECHANISMS)
def test_phi_vanishes_at_configurations_from_the_geometry(name):
    phi = example(name)
    generic, singular = configurations(name)
    for label, values in {**generic, **singular}.items():
        x = phi.vector(values)
        assert phi.residual(x) < 1e-12, label
        assert phi.inside(x), label  # the derived ranges contain the configuration


@pytest.mark.parametrize("name", MECHANISMS)
def test_phi_has_full_row_rank_at_generic_configurations(name):
    phi = example(name)
    generic, _ = configurations(name)
    for label, values in generic.items():
        assert phi.rank_q(phi.vector(values)) == len(phi.rows), label


@pytest.mark.parametrize("name", MECHANISMS)
def test_sigma_min_of_dphi_z_vanishes_exactly_at_the_singular_poses(name):
    phi = example(name)
    generic, singular = configurations(name)
    for label, values in singular.items():
        assert phi.sigma_min(phi.vector(values)) < 1e-9, label
    for label, values in generic.items():
        assert phi.sigma_min(phi.vector(values)) > 1e-3, label


def test_planar_stewart_forward_singularities_are_concurrent_leg_lines():
    # singular w.r.t. the legs (inputs): the leg lines meet in one point. Lines 1 and 2
    # meet at B1 = B2, so it happens when leg 3's line passes through B1 too: then
    # l3 = | |A3 - B1| - 2 |, below the example's limit on l3 (1 <= l3): within the limits
    # only the legs' limits are singular. Without the limit on l3:
    text = (EXAMPLES / "planar_stewart_legs.mbs").read_text(encoding="utf-8")
    assert "limit l3 in [1, 3]\n" in text
    system = compile_text(text.replace("limit l3 in [1, 3]\n", ""), "stewart_l3_free.mbs",
                          Options(wrt=("l1", "l2", "l3")))
    phi = Phi(system)

    def config(p):
        values, moving, fixed = stewart(system, 1.6, 1.7, p)
        return values, leg_lines_det(moving, fixed)

    b = circle_meet((-1, 0), 1.6, (1, 0), 1.7, 1)
    towards_a3 = ang(np.array([2.0, 0.0]) - b)
    for p0 in (towards_a3, towards_a3 + np.pi):
        root = brentq(lambda p: config(p)[1], p0 - 0.3, p0 + 0.3, xtol=1e-15)
        assert abs(root - p0) < 1e-9  # the determinant test agrees with the geometry
        values, _ = config(root)
        x = phi.vector(values)
        assert phi.residual(x) < 1e-12 and phi.inside(x)
        assert phi.sigma_min(x) < 1e-9
        assert phi.sigma_min(phi.vector(config(root + 0.3)[0])) > 1e-3
    # and with the limit, a leg at its limit is singular w.r.t. the legs (the slack folds)
    limited = Phi(compile_example("planar_stewart_legs", wrt=("l1", "l2", "l3")))
    assert limited.sigma_min(limited.vector(stewart_at(limited.system, 2.0, 1.6, 0.4))) < 1e-9
    assert limited.sigma_min(limited.vector(stewart_at(limited.system, 1.9, 1.6, 0.4))) > 1e-3


def test_rows_without_z_entries_are_exactly_the_rows_without_multiplier():
    rng = np.random.default_rng(3)
    for name in MECHANISMS:
        phi = example(name)
        x = phi.num.lo + rng.random(len(phi.q)) * (phi.num.hi - phi.num.lo)
        dz = phi.num.J(x)[:, phi.zcols]
        zero = [phi.rows[k] for k in range(len(phi.rows)) if not np.any(dz[k])]
        assert zero == list(phi.system.rank.rows_without_multiplier), name


# ------------------------------------------------------- the zero-row rule
FOUR_BAR_INPUT = """
mechanism four_bar_in_{joint}
planar
const a = 1, b = 3, c = 2.5, d = 3
body crank, coupler, rocker
revolute j1: ground(0, 0) -- crank(0, 0)
revolute j2: crank(a, 0) -- coupler(0, 0)
revolute j3: coupler(b, 0) -- rocker(c, 0)
revolute j4: ground(d, 0) -- rocker(0, 0)
input {joint}
singular wrt inputs
"""


def four_bar_driven_at(joint):
    system = compile_text(FOUR_BAR_INPUT.format(joint=joint), f"four_bar_{joint}.mbs")
    return system, Phi(system)


def test_zero_row_rule_for_an_input_between_two_moving_bodies():
    # j3 joins the coupler and the rocker: its angle is a variable with its own circle,
    # which involves only the variables of interest: no multiplier for it
    system, phi = four_bar_driven_at("j3")
    c3, s3 = system.mechanism.quantities["j3"].variables
    assert set(system.wrt) == {c3, s3}
    circle = [i for i, eq in enumerate(system.equations) if eq.kind == "circle"
              and eq.expr.free_symbols == {sympy.Symbol(c3), sympy.Symbol(s3)}]
    assert len(circle) == 1 and system.rank.rows_without_multiplier == tuple(circle)
    assert system.expected_dimension == 0
    # not degenerate: at assembled configurations away from the singular ones dPhi_z has
    # full rank, so no xi solves the rank conditions there
    for j1 in (0.7, 2.0, -1.2):
        for mode in (1, -1):
            values = four_bar_at_crank(system, j1, mode)
            A = FB["a"] * e(j1)
            B = circle_meet(A, FB["b"], ROCKER_PIVOT, FB["c"], mode)
            values[c3], values[s3] = e(ang(B - ROCKER_PIVOT) - ang(B - A))  # rocker - coupler
            x = phi.vector(values)
            assert phi.residual(x) < 1e-12
            assert phi.sigma_min(x) > 1e-3
    # driven at j3, the linkage locks where the two links away from j3 (crank and ground)
    # are aligned: j1 = 0 or pi, each in two assembly modes
    num = NumericSystem.from_system(system)
    result = trace(num, n_seeds=120, step=0.05, seed=0)
    assert result.dimension == 0
    pts = result.points
    assert len(pts) == 4
    assert np.max(np.abs(pts[:, num.index("s_j1")])) < 1e-8
    assert sorted(np.round(pts[:, num.index("c_j1")]).tolist()) == [-1, -1, 1, 1]


def test_a_four_bar_driven_between_crank_and_coupler_never_locks():
    # the crank is the shortest link of a Grashof linkage: it turns fully relative to its
    # neighbours, so j2 drives it everywhere; the system is not degenerate, its set is empty
    system, phi = four_bar_driven_at("j2")
    assert len(system.rank.rows_without_multiplier) == 1
    num = NumericSystem.from_system(system)
    result = trace(num, n_seeds=60, step=0.05, seed=0)
    assert result.seeds_converged == 0 and len(result.points) == 0
    c2, s2 = system.mechanism.quantities["j2"].variables
    for j1 in np.linspace(-3, 3, 13):
        values = four_bar_at_crank(system, j1)
        A = FB["a"] * e(j1)
        B = circle_meet(A, FB["b"], ROCKER_PIVOT, FB["c"], 1)
        values[c2], values[s2] = e(ang(B - A) - j1)
        assert phi.sigma_min(phi.vector(values)) > 1e-2


# ------------------------------------------------- a defect found on the way
@pytest.mark.parametrize("statement", ["bound rocker.x in [0, 5]", "output rocker.x"])
def test_a_coordinate_pinned_to_a_constant_is_not_a_variable(statement, tmp_path, mbslc):
    # the rocker hangs from ground(d, 0): its x is the constant d, which the lowering took
    # for a floating body's variable (a StopIteration traceback for the bound, and
    # "the variable of interest 'd'" for the output)
    text = (EXAMPLES / "four_bar.mbs").read_text(encoding="utf-8")
    src = tmp_path / "pinned.mbs"
    src.write_text(text.replace("output j4\n", f"output j4\n{statement}\n")
                   if statement.startswith("bound") else text.replace("output j4", statement),
                   encoding="utf-8")
    out = tmp_path / "pinned.cuik"
    code, stdout, stderr = mbslc(str(src), "-o", str(out))
    assert code == 1 and not out.exists() and "Traceback" not in stderr
    assert "error: 'rocker.x' is fixed to the ground: it is a constant, not a variable" in stderr
    assert compile_example("four_bar").mechanism.quantities["rocker.x"].variables == ()


# ================================================================ 2. twins
def _angles(system, pairs: dict) -> dict:
    """body -> (twin cos, twin sin): the mechanism's class variables to the twin's."""
    out = {}
    for body, (c, s) in pairs.items():
        mc, ms = system.mechanism.class_angles[body]
        out[mc], out[ms] = c, s
    return out


def _limits(system, pairs: dict) -> dict:
    out = {}
    for label, (c, s) in pairs.items():
        lim = next(l for l in system.limits if l.label == label)
        out[lim.cos_name], out[lim.sin_name] = c, s
    return out


def _point(system, quantity, x, y):
    return {var(system, f"{quantity}.x"): x, var(system, f"{quantity}.y"): y}


def _three_r_map(s):
    return {**_angles(s, {"link1": ("c1", "s1"), "link2": ("c2", "s2"), "link3": ("c3", "s3")}),
            **_point(s, "P", "x", "y"),
            **_limits(s, {f"lim{k}": (f"cr{k}", f"t{k}") for k in (1, 2, 3)})}


def _stewart_map(s):
    return {**_angles(s, {"platform": ("c", "s")}), **_point(s, "P", "x", "y"),
            "l1": "l1", "l2": "l2", "l3": "l3",
            **_limits(s, {f"l{k}": (f"c{k}", f"s{k}") for k in (1, 2, 3)})}


#: example -> (its twin, relative to the repository, and the renaming of its variables)
TWIN = {
    "three_r_joints": ("examples/three_r.mbs", _three_r_map),
    "planar_stewart_legs": ("examples/planar_stewart.mbs", _stewart_map),
    "four_bar": ("tests/twins/four_bar_eq.mbs", lambda s: _angles(
        s, {"crank": ("c1", "s1"), "coupler": ("cc", "sc"), "rocker": ("c4", "s4")})),
    "five_bar_joints": ("tests/twins/five_bar_eq.mbs", lambda s: {
        **_angles(s, {"left": ("c1", "s1"), "right": ("c2", "s2"),
                      "left_distal": ("cu1", "su1"), "right_distal": ("cu2", "su2")}),
        **_point(s, "P", "x", "y")}),
    "slider_crank_joints": ("tests/twins/slider_crank_eq.mbs", lambda s: {
        **_angles(s, {"crank": ("cth", "sth"), "conrod": ("cph", "sph")}), "s": "x",
        **_limits(s, {"stroke": ("c_stroke", "s_stroke")})}),
    "three_rrr": ("tests/twins/three_rrr_eq.mbs", lambda s: {
        **_angles(s, {**{f"a{i}": (f"cr{i}", f"sr{i}") for i in (1, 2, 3)},
                      **{f"b{i}": (f"cb{i}", f"sb{i}") for i in (1, 2, 3)},
                      "platform": ("cph", "sph")}),
        **_point(s, "P", "x", "y")}),
}


@functools.lru_cache(maxsize=None)
def twin(name) -> Phi:
    return Phi(compile_file(str(ROOT / TWIN[name][0])))


def twin_map(name) -> dict:
    return TWIN[name][1](example(name).system)


def polynomials(system, kinds, rename=None) -> list:
    """The equations of the given kinds as normalized polynomials: {monomial: coefficient}
    with the constants' values substituted, k·c² + k·s² of an angle written k (the
    lowering writes a leg's |P - Q|² so; a twin typed by hand may not), divided by the
    coefficient of the greatest monomial (so that scaling and sign do not matter)."""
    values = system.constant_values()
    subs = {sympy.Symbol(a): sympy.Symbol(b) for a, b in (rename or {}).items()}
    circles = [(sympy.Symbol(a.cos).xreplace(subs), sympy.Symbol(a.sin).xreplace(subs))
               for a in system.angles]
    out = []
    for eq in system.equations:
        if eq.kind not in kinds:
            continue
        expr = sympy.expand(eq.expr.xreplace(values).xreplace(subs))
        if eq.kind == "kinematic":  # not the circles themselves
            expr = reduce_unit_norms(expr, circles, {})
        gens = sorted(expr.free_symbols, key=lambda g: g.name)
        poly = {}
        for monomial, coef in sympy.Poly(expr, *gens).terms():
            key = tuple((g.name, k) for g, k in zip(gens, monomial) if k)
            poly[key] = float(coef)
        lead = poly[max(poly)]
        out.append({k: v / lead for k, v in poly.items() if v != 0})
    return out


def same_polynomials(a: list, b: list, tol=1e-12) -> bool:
    left = list(b)
    for p in a:
        match = next((q for q in left if q.keys() == p.keys()
                      and all(abs(p[k] - q[k]) <= tol * max(1, abs(q[k])) for k in p)), None)
        if match is None:
            return False
        left.remove(match)
    return not left


def _config(phi: Phi, point, names) -> np.ndarray:
    return np.array([point[names.index(n)] for n in phi.q])


@pytest.mark.parametrize("name", MECHANISMS)
def test_twin_has_the_same_phi_up_to_names(name):
    mech, tw = example(name), twin(name)
    rename = twin_map(name)
    assert sorted(rename) == sorted(mech.q)  # every configuration variable has its twin
    assert sorted(rename.values()) == sorted(tw.q)
    assert same_polynomials(polynomials(mech.system, PHI_KINDS, rename),
                            polynomials(tw.system, PHI_KINDS))
    assert same_polynomials(polynomials(mech.system, ("section",), rename),
                            polynomials(tw.system, ("section",)))
    assert sorted(rename[n] for n in mech.system.wrt) == sorted(tw.system.wrt)
    assert mech.system.expected_dimension == tw.system.expected_dimension
    # the derived ranges are the twin's or tighter
    for n in mech.q:
        k = tw.q.index(rename[n])
        i = mech.q.index(n)
        assert mech.num.lo[i] >= tw.num.lo[k] - 1e-9 and mech.num.hi[i] <= tw.num.hi[k] + 1e-9, n


@pytest.mark.parametrize("name", MECHANISMS)
def test_twins_have_the_same_singular_set(name):
    mech, tw = example(name), twin(name)
    rename = twin_map(name)
    back = {b: a for a, b in rename.items()}
    # the mechanism's traced singular points are singular points of the twin
    _, num, result = traced(name)
    pts = result.points
    assert len(pts) > 0
    for p in pts[:: max(1, len(pts) // 400)]:
        x = np.array([p[num.index(back[n])] for n in tw.q])
        assert tw.residual(x) < 1e-8 and tw.sigma_min(x) < 1e-6
    # and the twin's (random points projected on its singularity system) the mechanism's
    tsys = tw.system
    tnum = NumericSystem.from_system(tsys)
    rng = np.random.default_rng(7)
    found = 0
    for _ in range(40):
        y = project(tnum, tnum.lo + rng.random(tnum.n) * (tnum.hi - tnum.lo))
        if y is None:
            continue
        found += 1
        x = np.array([y[tnum.index(rename[n])] for n in mech.q])
        assert mech.residual(x) < 1e-8 and mech.sigma_min(x) < 1e-6
    assert found >= 5


# ============================================================ 5. traces
def _col(num, result, name):
    return result.points[:, num.index(name)]


def test_four_bar_traces_its_four_dead_centres():
    system, num, result = traced("four_bar")
    assert result.dimension == 0 and len(result.points) == 4 and result.n_components == 4
    ca = system.mechanism.class_angles
    crank = np.column_stack([_col(num, result, n) for n in ca["crank"]])
    coupler = np.column_stack([_col(num, result, n) for n in ca["coupler"]])
    rocker_c, rocker_s = (_col(num, result, n) for n in ca["rocker"])
    # two rocker angles (the dead centres), each in the two assembly modes (mirror images)
    expected = dead_centre_rocker_cosines()
    assert np.allclose(np.sort(rocker_c), np.repeat(expected, 2), atol=1e-9)
    assert sorted(np.sign(rocker_s).tolist()) == [-1, -1, 1, 1]
    # crank and coupler aligned there: stretched where cos j4 = 0.05, folded at -0.75
    aligned = crank[:, 0] * coupler[:, 0] + crank[:, 1] * coupler[:, 1]
    assert np.allclose(np.abs(crank[:, 0] * coupler[:, 1] - crank[:, 1] * coupler[:, 0]), 0,
                       atol=1e-9)
    assert np.allclose(np.sign(aligned), np.where(rocker_c > 0, 1, -1))


def test_slider_crank_joints_traces_the_three_points_of_slider_crank():
    system, num, result = traced("slider_crank_joints")
    assert result.dimension == 0 and len(result.points) == 3
    c_th, s_th = system.mechanism.class_angles["crank"]
    order = lambda p: tuple(np.round(p, 6))  # noqa: E731
    mine = sorted(zip(_col(num, result, "s"), _col(num, result, c_th),
                      _col(num, result, s_th)), key=order)
    assert np.allclose(mine, [(2.5, -0.35, -np.sqrt(1 - 0.35 ** 2)),
                              (2.5, -0.35, np.sqrt(1 - 0.35 ** 2)), (4.0, 1.0, 0.0)], atol=1e-9)
    # the equation-level slider_crank.mbs (connecting rod eliminated): the same points
    _, num2, other = traced("slider_crank")
    theirs = sorted(zip(_col(num2, other, "x"), _col(num2, other, "c"),
                        _col(num2, other, "s")), key=order)
    assert len(theirs) == 3 and np.allclose(mine, theirs, atol=1e-9)


def test_five_bar_joints_traces_the_aligned_distal_links():
    system, num, result = traced("five_bar_joints")
    assert result.dimension == 1
    ca = system.mechanism.class_angles
    lc, ls = (_col(num, result, n) for n in ca["left_distal"])
    rc, rs = (_col(num, result, n) for n in ca["right_distal"])
    assert np.max(np.abs(lc * rs - ls * rc)) < 1e-8  # the distal links are aligned
    dot = lc * rc + ls * rs
    # both kinds: stretched (opposite directions, P halfway between the elbows) and folded
    assert np.any(dot < -0.999) and np.any(dot > 0.999)


def test_three_rrr_traces_concurrent_distal_lines_in_the_section():
    system, num, result = traced("three_rrr")
    assert result.dimension == 1 and len(result.points) > 100
    ca = system.mechanism.class_angles
    pc, ps = (_col(num, result, n) for n in ca["platform"])
    assert np.allclose(pc, 1, atol=1e-9) and np.allclose(ps, 0, atol=1e-9)  # the section
    px, py = _col(num, result, var(system, "P.x")), _col(num, result, var(system, "P.y"))
    for k in range(0, len(px), 5):
        moving, fixed = [], []
        for i, alpha in enumerate(RRR_ANGLES, 1):
            A = RRR["rb"] * e(alpha)
            M = A + RRR["la"] * np.array([_col(num, result, n)[k] for n in ca[f"a{i}"]])
            B = M + RRR["lb"] * np.array([_col(num, result, n)[k] for n in ca[f"b{i}"]])
            # the legs close on the platform: B_i is the platform's pivot i
            assert np.allclose(B, np.array([px[k], py[k]]) + RRR["rp"] * e(alpha), atol=1e-9)
            moving.append(B)
            fixed.append(M)
        assert abs(leg_lines_det(moving, fixed)) < 1e-8


# ======================================================= 3. the CUIK solver
def read_boxes(path):
    """(variable names, lo, hi) of the solution boxes of a CUIK .sol file: each box is
    ``{ N name[lo,hi] ... }`` (possibly over several lines), in the variables' order."""
    text = Path(path).read_text(encoding="utf-8")
    text = text[text.index("SOLUTIONS"):]
    names, rows = None, []
    for m in re.finditer(r"\{\s*(\d+)\s+([^}]*)\}", text):
        items = re.findall(r"([A-Za-z_]\w*)\[\s*([^,\]]+),\s*([^\]]+)\]", m.group(2))
        assert len(items) == int(m.group(1))
        box_names = [n for n, _, _ in items]
        assert names is None or box_names == names
        names = box_names
        rows.append([(float(a), float(b)) for _, a, b in items])
    assert rows, f"no solution box in {path}"
    boxes = np.array(rows)
    return names, boxes[:, :, 0], boxes[:, :, 1]


def box_agreement(points, centres, sigma):
    """(fraction of points within sigma of a box centre, fraction of centres within sigma
    of a point), max-norm, both arrays over the same configuration variables."""
    near_box, _ = cKDTree(centres).query(points, p=np.inf)
    near_point, _ = cKDTree(points).query(centres, p=np.inf)
    return float(np.mean(near_box <= sigma)), float(np.mean(near_point <= sigma))


def _against_solution(name, sol, rename, sigma):
    system, num, result = traced(name)
    names, lo, hi = read_boxes(SOLUTIONS / sol)
    assert np.max(hi - lo) <= sigma + 1e-9  # CUIK's boxes are at most SIGMA wide
    configuration = [n for n in num.names if n in rename]
    assert len(configuration) == len(example(name).q)
    points = result.points[:, [num.index(n) for n in configuration]]
    centres = ((lo + hi) / 2)[:, [names.index(rename[n]) for n in configuration]]
    return box_agreement(points, centres, sigma)


def test_three_r_joints_traces_cuiks_boxes_of_the_reports_three_r():
    traced_near, boxes_near = _against_solution("three_r_joints", "three_r.sol",
                                                twin_map("three_r_joints"), 0.2)
    assert traced_near >= 0.99 and boxes_near >= 0.97


def test_planar_stewart_legs_traces_cuiks_boxes_of_the_reports_stewart():
    traced_near, boxes_near = _against_solution("planar_stewart_legs", "planar_stewart.sol",
                                                twin_map("planar_stewart_legs"), 0.25)
    assert traced_near >= 0.99
    # about 9% of CUIK's boxes lie on edges of the ranges (two legs at their limits) where
    # the multipliers of the two limits span a plane: a 2-dimensional piece that trace's
    # curve continuation does not walk, nor does it for the equation-level
    # planar_stewart.mbs (the same 91% to 93% with other seeds)
    assert boxes_near >= 0.90


def test_five_bar_joints_traces_cuiks_boxes_of_the_equation_level_five_bar():
    # five_bar.mbs eliminates the distal links; compared on what both have: P and the inputs
    system = example("five_bar_joints").system
    ca = system.mechanism.class_angles
    rename = {**_point(system, "P", "x", "y"), **_angles(system, {"left": ("c1", "s1"),
                                                                  "right": ("c2", "s2")})}
    _, num, result = traced("five_bar_joints")
    names, lo, hi = read_boxes(SOLUTIONS / "five_bar.sol")
    assert sorted(names) == sorted(list(rename.values()) + ["xi1", "xi2"]) and ca
    points = result.points[:, [num.index(n) for n in rename]]
    centres = ((lo + hi) / 2)[:, [names.index(rename[n]) for n in rename]]
    traced_near, boxes_near = box_agreement(points, centres, 0.1)
    assert traced_near >= 0.99 and boxes_near >= 0.97


def cuik_binary():
    path = os.environ.get("MBSL_CUIK") or shutil.which("cuik")
    return path if path and os.access(path, os.X_OK) else None


def run_cuik(name, directory: Path, sigma: float, mbslc):
    code, _, err = mbslc(str(EXAMPLES / f"{name}.mbs"), "-o", str(directory / f"{name}.cuik"),
                         "--param", "--sigma", str(sigma))
    assert code == 0, err
    env = dict(os.environ, OMP_NUM_THREADS="1")
    proc = subprocess.run([cuik_binary(), name], cwd=directory, env=env, capture_output=True,
                          text=True, timeout=900)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    return read_boxes(directory / f"{name}.sol")


def distinct_centres(names, lo, hi, keep):
    """Box centres over the configuration variables, one per configuration (the boxes of
    xi and -xi are one configuration)."""
    cols = [names.index(n) for n in keep]
    out = []
    for c in ((lo + hi) / 2)[:, cols]:
        if all(np.max(np.abs(c - o)) > 1e-4 for o in out):
            out.append(c)
    return np.array(out)


@pytest.mark.skipif(cuik_binary() is None, reason="no cuik binary (MBSL_CUIK or cuik on PATH)")
def test_real_cuik_solves_the_compiled_mechanisms(tmp_path, mbslc):
    # isolated points: CUIK's boxes are the trace's points
    for name in ("four_bar", "slider_crank_joints"):
        _, num, result = traced(name)
        keep = list(example(name).q)
        names, lo, hi = run_cuik(name, tmp_path, 0.05, mbslc)
        centres = distinct_centres(names, lo, hi, keep)
        points = result.points[:, [num.index(n) for n in keep]]
        assert len(centres) == len(points), name
        for c in centres:
            assert np.min(np.max(np.abs(points - c), axis=1)) < 1e-4, name
    # the 3R arm by joints at SIGMA 0.2: the same set as the report's three_r on CUIK
    names, lo, hi = run_cuik("three_r_joints", tmp_path, 0.2, mbslc)
    rename = twin_map("three_r_joints")
    keep = list(example("three_r_joints").q)
    mine = ((lo + hi) / 2)[:, [names.index(n) for n in keep]]
    ref_names, rlo, rhi = read_boxes(SOLUTIONS / "three_r.sol")
    reference = ((rlo + rhi) / 2)[:, [ref_names.index(rename[n]) for n in keep]]
    assert 0.95 < len(mine) / len(reference) < 1.05
    assert box_agreement(mine, reference, 0.2) == (1.0, 1.0)
    _, num, result = traced("three_r_joints")
    points = result.points[:, [num.index(n) for n in keep]]
    traced_near, boxes_near = box_agreement(points, mine, 0.2)
    assert traced_near >= 0.99 and boxes_near >= 0.97


# ========================================================= 4. the benchmark
def _bench(name):
    import importlib.util
    import sys
    sys.path.insert(0, str(ROOT / "benchmarks"))
    spec = importlib.util.spec_from_file_location(name, ROOT / "benchmarks" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_benchmark_chain_by_joints_is_the_equation_level_chain_up_to_names():
    # bench_mechanism.py times a chain by joints against bench_chain.py's chain by
    # equations: they must be one system, and the shared-term sums in the planar lowering
    # (which made the long chain fast) must give the plain sums
    n = 12
    joints = compile_text(_bench("bench_mechanism").chain_source(n), "chain_joints.mbs")
    equations = compile_text(_bench("bench_chain").chain_source(n), "chain.mbs")
    rename = {**_angles(joints, {f"link{i}": (f"c{i}", f"s{i}") for i in range(1, n + 1)}),
              **_point(joints, "P", "x", "y"),
              **_limits(joints, {f"lim{i}": (f"cr{i}", f"t{i}") for i in range(1, n + 1)})}
    assert same_polynomials(polynomials(joints, PHI_KINDS, rename),
                            polynomials(equations, PHI_KINDS))
    assert (joints.n_equations, joints.n_variables) == (equations.n_equations,
                                                        equations.n_variables)
    tip = joints.mechanism.quantities["P.x"]
    assert tip.variables == ("P_x",)
    lengths = [1 + (i % 3) for i in range(n)]
    x = sympy.Symbol("P_x") - sum(sympy.Integer(lengths[i]) * sympy.Symbol(
        joints.mechanism.class_angles[f"link{i + 1}"][0]) for i in range(n))
    values = joints.constant_values()
    assert any(sympy.expand(eq.expr.xreplace(values) - x) == 0 for eq in joints.equations)
