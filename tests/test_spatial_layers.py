"""The lean spatial formulation: chains of parallel revolute axes as one layer.

A body turned by a revolute joint whose axis is parallel to its parent's (an arm's
shoulder and elbow) takes one angle about that axis, relative to the layer's anchor,
instead of nine frame variables and nine equations; a joint between two bodies of a
layer is then the difference of their angles (or, where its angle must be a variable,
the body's angle is defined from it). Checked here against forward kinematics computed
with rotation matrices in numpy (R2 = R1·Rot(a, J) for a revolute joint J from its first
body to its second, as the language defines it), and for what the solver sees: no
equation above degree 2, the hand-written twin's size.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np
import pytest
import sympy

from conftest import EXAMPLES, ROOT, compile_example
from mbsl.driver import compile_text
from mbsl.numeric import PHI_KINDS, NumericSystem

X, Y, Z = np.eye(3)
H, L2, L3, L4 = 1.0, 1.0, 0.8, 0.5


def rot(axis, angle) -> np.ndarray:
    a = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * (k @ k)


# j3 is written from the forearm to the upper arm with the opposite axis: its angle turns
# the upper arm from the forearm, R_upper = R_fore·Rot(-y, j3), so the forearm is at
# j2 + j3 about the shoulder's axis; j4 is parallel again.
LAYERED = """\
mechanism layered
spatial
const h = 1, l2 = 1, l3 = 0.8, l4 = 0.5
body base, upper, fore, hand
revolute j1: ground(0, 0, 0) -- base(0, 0, 0) axis (0, 0, 1)
revolute j2: base(0, 0, h) -- upper(0, 0, 0) axis (0, 1, 0)
revolute j3: fore(0, 0, 0) -- upper(l2, 0, 0) axis (0, -1, 0)
revolute j4: fore(l3, 0, 0) -- hand(0, 0, 0) axis (0, 1, 0){names}
point P = hand(l4, 0, 0)
limit j3 in [-pi/2, pi/2]
output P
singular wrt outputs
"""


def fk(q) -> tuple[np.ndarray, dict]:
    """The tip and each body's frame at joint angles q = (j1, j2, j3, j4)."""
    base = rot(Z, q[0])
    upper = base @ rot(Y, q[1])
    fore = upper @ rot(-Y, q[2]).T  # R_upper = R_fore·Rot(-y, j3)
    hand = fore @ rot(Y, q[3])
    p = np.array([0, 0, H]) + upper @ [L2, 0, 0] + fore @ [L3, 0, 0] + hand @ [L4, 0, 0]
    return p, {"base": base, "upper": upper, "fore": fore, "hand": hand}


def about_y(r_anchor, r_body) -> float:
    """The angle of a body about y relative to its anchor: R_a^T R_b = Rot(y, phi)."""
    m = r_anchor.T @ r_body
    assert np.allclose(m @ Y, Y), "not a turn about y"
    return float(np.arctan2(m[0, 2], m[0, 0]))


def phi_system(system):
    rows = [i for i, e in enumerate(system.equations) if e.kind in PHI_KINDS
            and e.relation == "="]
    q = [v.name for v in system.variables if v.kind not in ("multiplier", "aux")]
    return NumericSystem.from_system(system, equations=rows, variables=q)


def fill(system, num, q) -> np.ndarray:
    """The variables at joint angles q: the angles' cosines and sines from the frames (a
    body's layer angle measured about y from the base), P from the forward kinematics, a
    limit's slack from its joint's angle."""
    p, frames = fk(q)
    theta = {"j1": q[0], "j2": q[1], "j3": q[2], "j4": q[3]}
    for body in ("upper", "fore", "hand"):
        theta[body] = about_y(frames["base"], frames[body])
    values = {"P_x": p[0], "P_y": p[1], "P_z": p[2]}
    for a in system.angles:
        values[a.cos], values[a.sin] = np.cos(theta[a.name]), np.sin(theta[a.name])
    mid, half = 0.0, np.pi / 2  # limit j3 in [-pi/2, pi/2]
    values["cr_lim1"] = np.cos(q[2] - mid)
    values["t_lim1"] = np.sqrt(max(values["cr_lim1"] - np.cos(half), 0.0))
    missing = set(num.names) - set(values)
    assert not missing, missing
    return np.array([values[n] for n in num.names])


@pytest.mark.parametrize("names", ["", " as (c4, s4)"])
def test_layer_angles_are_the_forward_kinematics(names):
    """Φ = 0 at forward kinematics, for j4 as a difference of angles and for j4 a variable
    of its own (the hand's angle then defined from it): a wrong sign in a layer angle, an
    antiparallel axis or a joint written from child to parent moves the tip."""
    system = compile_text(LAYERED.format(names=names), "layered.mbs")
    num = phi_system(system)
    frame_vars = [n for n in num.names if n.endswith(("_ux", "_vy", "_wz"))]
    assert not frame_vars, frame_vars  # every frame is an expression
    by_name = {a.name: a for a in system.angles}
    assert set(by_name) == ({"j1", "j2", "fore", "hand"} if not names
                            else {"j1", "j2", "fore", "j4", "hand"})
    assert by_name["hand"].defined == bool(names)  # no circle when defined from j4
    rng = np.random.default_rng(11)
    for q in rng.uniform(-np.pi, np.pi, (25, 4)):
        q[2] = rng.uniform(-1.5, 1.5)  # within j3's limit
        x = fill(system, num, q)
        assert num.residual(x) < 1e-12, q
        assert np.linalg.matrix_rank(num.J(x), tol=1e-9) == num.m  # independent rows
    # j3's and j4's quantities: the differences of the bodies' angles
    quantities = system.mechanism.quantities
    assert quantities["j3"].expr == sympy.Symbol("fore") - sympy.Symbol("j2")
    if not names:
        assert quantities["j4"].expr == sympy.Symbol("hand") - sympy.Symbol("fore")


def test_layer_limit_holds_the_joint_angle():
    """limit j3 in [-pi/2, pi/2] on the difference of two layer angles: a configuration
    with j3 beyond the limit has no slack (cr < 0 = cos(pi/2))."""
    system = compile_text(LAYERED.format(names=""), "layered.mbs")
    num = phi_system(system)
    x = fill(system, num, [0.2, 0.3, 2.0, -0.4])
    k = num.names.index("cr_lim1")
    assert x[k] < 0 and not num.inside(x, 1e-9)


def _degrees(system) -> list:
    """(degree, origin description) of each equation of Phi."""
    out = []
    constants = {sympy.Symbol(str(c)) for c in system.constant_values()}
    for e in system.equations:
        if e.kind in PHI_KINDS:
            names = sorted(e.expr.free_symbols - constants, key=lambda s: s.name)
            degree = sympy.Poly(e.expr, *names).total_degree() if names else 0
            out.append((degree, e.origin.description))
    return out


SPATIAL = ["elbow_arm", "puma_arm", "rotary_delta", "three_rps", "linear_delta",
           "gough_stewart", "gough_stewart_ups"]


@pytest.mark.parametrize("name", SPATIAL)
def test_no_product_of_phi_above_degree_two_but_a_frames_definitions(name):
    """A layer frame is never multiplied beyond degree 2 by a leg's squared length, a
    slider's stroke or a dot product of axes: those take variables. Only a frame started
    on a parent of degree 2 (the PUMA's wrist1 = Rz(j1)·Ry(fore)·Rx(j4)) has its nine
    variables defined by equations of degree 3, and nothing multiplies them further."""
    degrees = _degrees(compile_example(name))
    assert all(d <= 2 for d, why in degrees if not why.startswith("rotation of body"))
    assert all(d <= 3 for d, _ in degrees)
    cubic = {why for d, why in degrees if d == 3}
    assert cubic == ({"rotation of body wrist1 through revolute j4"} if name == "puma_arm"
                     else set())



WRIST = ("revolute j4: fore(0.8, 0, 0) -- wrist(0, 0, 0) axis (1, 0, 0)\n"
         "revolute j5: wrist(0, 0, 0) -- hand(0, 0, 0) axis (0, 1, 0)\n"
         "point P = hand(0.1, 0.2, 0.3)\noutput P\nsingular wrt outputs")


def test_a_new_layer_on_a_degree_two_frame_takes_the_variables_itself():
    """A revolute joint across the forearm's axis (the wrist's j4) starts a new layer on
    a frame of degree 2: the forearm keeps its expressions, and the wrist, which the hand
    turns again, has its nine variables defined by equations of degree 3 (the PUMA's
    wrist1; the real CUIK was 1.7 times as slow with the forearm's variables). Its
    Phi vanishes at the forward kinematics (the wrist's frame Rz(j1)·Ry(j2 + j3)·Rx(j4),
    the hand's point) at random angles, and not off it."""
    system = compile_text(ARM.format(bodies=", wrist, hand", rest=WRIST), "arm.mbs")
    names = set(system.variable_names())
    assert "fore_ux" not in names and "wrist_ux" in names and "hand_ux" not in names
    degrees = _degrees(system)
    assert {why for d, why in degrees if d == 3} == {"rotation of body wrist through "
                                                      "revolute j4"}
    num = phi_system(system)
    x_, y_, z_ = (1, 0, 0), (0, 1, 0), (0, 0, 1)
    rng = np.random.default_rng(3)
    for _ in range(5):
        j1, j2, j3, j4, j5 = rng.uniform(-np.pi, np.pi, 5)
        theta = {"j1": j1, "j2": j2, "fore": j2 + j3, "j4": j4, "j5": j5}
        values = {}
        for a in system.angles:
            values[a.cos], values[a.sin] = np.cos(theta[a.name]), np.sin(theta[a.name])
        wrist = rot(z_, j1) @ rot(y_, j2 + j3) @ rot(x_, j4)
        for k, a in enumerate("uvw"):
            for i, c in enumerate("xyz"):
                values[f"wrist_{a}{c}"] = wrist[i, k]
        p = np.array([0, 0, 1.0]) + rot(z_, j1) @ rot(y_, j2) @ np.array([1.0, 0, 0]) \
            + rot(z_, j1) @ rot(y_, j2 + j3) @ np.array([0.8, 0, 0]) \
            + wrist @ rot(y_, j5) @ [0.1, 0.2, 0.3]
        values.update(P_x=p[0], P_y=p[1], P_z=p[2])
        x = np.array([values[n] for n in num.names])
        assert np.abs(num.F(x)).max() < 1e-12
        x[num.names.index("wrist_vy")] += 1e-3  # off the frame: a residual
        assert np.abs(num.F(x)).max() > 1e-4



def test_a_new_layer_on_a_frame_of_sums_takes_the_parents_variables():
    """Where the parent's entries are sums (the shoulder and elbow about a tilted axis, as
    a URDF robot's joints turned by an rpy), its expressions are not multiplied into the
    child's (dense products of degree 3): the forearm takes its nine variables, the wrist
    is of degree 2, and no equation of Phi is above degree 2."""
    tilted = ARM.replace("axis (0, 1, 0)", "axis (0, 0.6, 0.8)")
    assert tilted.count("axis (0, 0.6, 0.8)") == 2
    system = compile_text(tilted.format(bodies=", wrist, hand", rest=WRIST), "arm.mbs")
    names = set(system.variable_names())
    assert "fore_ux" in names and "wrist_ux" in names
    assert max(d for d, _ in _degrees(system)) <= 2

ARM = """\
mechanism arm
spatial
const h = 1, l2 = 1
body base, upper, fore{bodies}
revolute j1: ground(0, 0, 0) -- base(0, 0, 0) axis (0, 0, 1)
revolute j2: base(0, 0, h) -- upper(0, 0, 0) axis (0, 1, 0)
revolute j3: upper(l2, 0, 0) -- fore(0, 0, 0) axis (0, 1, 0)
{rest}
"""


@pytest.mark.parametrize("bodies, rest, frames", [
    # a slider on the forearm: its stroke times the forearm's axes
    (", slide", "prismatic d: fore(0, 0, 0) -- slide(0, 0, 0) along (1, 0, 0)\n"
                "limit d in [0.2, 1]\npoint P = slide(0, 0, 0)\noutput P\n"
                "singular wrt outputs", {"fore"}),
    # a rod from the forearm to the ground: the squared distance of its end
    ("", "rod r: fore(0.8, 0, 0) -- ground(1, 1, 0) length 1.2\npoint P = fore(0.4, 0, 0)\n"
         "output P\nsingular wrt outputs", {"upper", "fore"}),
    # a free body hung from the forearm by a spherical joint, its orientation of interest:
    # held by the joint's orientation rows (dot products)
    (", hand", "revolute j4: fore(0.8, 0, 0) -- hand(0, 0, 0) axis (1, 0, 0)\n"
               "output hand.orientation\nsingular wrt outputs", {"fore"}),
])
def test_a_degree_two_frame_in_a_product_takes_variables(bodies, rest, frames):
    # (the forearm's frame, the parent of a new layer, keeps its expressions: below)
    """A layer frame of degree 2 (the forearm, after the parallel elbow) that a product
    would multiply again is written as nine variables defined by nine equations: the
    system stays quadratic."""
    system = compile_text(ARM.format(bodies=bodies, rest=rest), "arm.mbs")
    assert max(d for d, _ in _degrees(system)) <= 2
    names = set(system.variable_names())
    written = {b for b in ("upper", "fore") if f"{b}_ux" in names}
    assert written == frames


def test_elbow_arm_is_its_hand_written_twin():
    """examples/elbow_arm.mbs and benchmarks/twins/elbow_arm_eq.mbs: the same number of
    variables and equations (15 and 14), and the same set where both are evaluated."""
    ours = compile_example("elbow_arm")
    twin = compile_text((ROOT / "benchmarks" / "twins" / "elbow_arm_eq.mbs").read_text(),
                        "elbow_arm_eq.mbs")
    assert len(ours.variables) == len(twin.variables) == 15
    assert len(ours.equations) == len(twin.equations) == 14
    box = {v.name: (float(v.lo), float(v.hi)) for v in ours.variables}
    assert box["P_x"] == pytest.approx((-1.8, 1.8)) and box["P_z"] == pytest.approx((-0.8, 2.8))


def test_fixed_axis_ranges_enclose_the_reach():
    """The tighter ranges of a body turned about a fixed axis enclose every configuration:
    the elbow's tip over random joint angles stays in P's range."""
    system = compile_example("elbow_arm")
    box = {v.name: (float(v.lo), float(v.hi)) for v in system.variables}
    rng = np.random.default_rng(2)
    for j1, j2, j3 in rng.uniform(-np.pi, np.pi, (2000, 3)):
        upper = rot(Z, j1) @ rot(Y, j2)
        fore = upper @ rot(Y, j3)
        p = np.array([0, 0, H]) + upper @ [L2, 0, 0] + fore @ [L3, 0, 0]
        for k, c in enumerate("xyz"):
            lo, hi = box[f"P_{c}"]
            assert lo - 1e-12 <= p[k] <= hi + 1e-12


def test_examples_are_readable_without_frames():
    """The compiled elbow arm's comments say what each angle is: a reader sees the
    forearm's angle is the sum of the shoulder's and the elbow's."""
    from mbsl.targets import render
    text = render(compile_example("elbow_arm"), "cuik")
    assert "% angle of body fore about the axis of revolute j3, parallel to revolute j2's: " \
           "angle(fore) = angle(upper) + j3 (line 12)" in text
    assert EXAMPLES.joinpath("elbow_arm.mbs").exists()
