"""What a joint means, measured at assembled configurations (the mutation audit's gaps).

Each test below fails under one hand mutation of the mechanism layer that every
other test let through (issue 17, part 5):

- a planar joint angle between two moving bodies is θ(second) − θ(first): with
  sin(θ2 + θ1) in place of sin(θ2 − θ1) the joint's sine disagrees with the bodies';
- a spatial revolute joint closed as a loop keeps its axis: d = (R₁a)·(R₂a) has the
  range [0, 2], and with [−2, 2] the flipped axis (d = −1) assembles too;
- the spanning tree takes spherical joints last, so a loop closes at a spherical
  joint (three position equations) rather than at a revolute one (five, and d);
- a prismatic joint declared child first, 'slider -- ground', puts the second end at
  the first end + J·d: the slider is at −J·d, not +J·d.
"""

from __future__ import annotations

import numpy as np
import pytest

from mbsl.driver import compile_text
from mbsl.numeric import assembled_configurations

# the four-bar with its loop closed at j3, between two moving bodies: every joint's angle
# is named, and j4 (ground -- rocker) comes before j3 in the file, so the coupler's angle
# (through j2) and the rocker's (j4) are set when j3 is met: j3's cosine and sine are
# defined from theirs
FOUR_BAR_CLOSED_AT_J3 = """\
mechanism four_bar
planar
const a = 1, b = 3, c = 2.5, d = 3
body crank, coupler, rocker
revolute j1: ground(0, 0) -- crank(0, 0)
revolute j2: crank(a, 0) -- coupler(0, 0) as (c2, s2)
revolute j4: ground(d, 0) -- rocker(0, 0) as (c4, s4)
revolute j3: coupler(b, 0) -- rocker(c, 0) as (c3, s3)
input j1
output j3
singular wrt outputs
"""


def _configurations(text: str, count: int = 8, seed: int = 0):
    system = compile_text(text, "test.mbs")
    num, points = assembled_configurations(system, count=count, seed=seed)
    assert len(points) >= min(count, 3), "the mechanism must assemble"
    return system, num, points


def _angle(num, x, variables) -> float:
    c, s = (x[num.index(n)] for n in variables)
    return float(np.arctan2(s, c))


def test_a_planar_joint_between_moving_bodies_is_the_second_angle_minus_the_first():
    system, num, points = _configurations(FOUR_BAR_CLOSED_AT_J3)
    q = system.mechanism.quantities
    assert q["j3"].variables == ("c3", "s3")
    coupler, rocker = q["coupler.angle"].variables, q["rocker.angle"].variables
    assert "c3" not in coupler + rocker  # j3 is defined from the two bodies, not a body's
    for x in points:
        relative = _angle(num, x, rocker) - _angle(num, x, coupler)
        assert x[num.index("c3")] == pytest.approx(np.cos(relative), abs=1e-9)
        assert x[num.index("s3")] == pytest.approx(np.sin(relative), abs=1e-9)
    # and the loop closes: the coupler's end at the rocker's end (world coordinates)
    assert any(abs(x[num.index("s3")]) > 0.1 for x in points)  # not only at j3 = 0 or pi


def test_a_revolute_joint_closed_as_a_loop_keeps_its_axis_unflipped():
    """The PUMA example's tool frame is free (its pose is of interest) and tied to its
    parent by the revolute joint j6: a loop closure at j6, with its variable d_j6."""
    from conftest import EXAMPLES
    text = (EXAMPLES / "puma_arm.mbs").read_text(encoding="utf-8")
    system = compile_text(text, "puma_arm.mbs")
    d = next(v for v in system.variables if v.name == "d_j6")
    assert float(d.lo) > -1 < float(d.hi) and float(d.lo) <= 1 <= float(d.hi)
    num, points = assembled_configurations(system, count=10, seed=3)
    assert len(points) >= 5
    assert all(x[num.index("d_j6")] == pytest.approx(1, abs=1e-9) for x in points)


# the RSSR linkage: revolute cranks at both ends of a rod between two spherical joints
RSSR = """\
mechanism rssr
spatial
body crank, coupler, rocker
revolute j1: ground(0, 0, 0) -- crank(0, 0, 0) axis (0, 0, 1)
spherical s1: crank(1, 0, 0) -- coupler(0, 0, 0)
spherical s2: coupler(3, 0, 0) -- rocker(0, 0, 1)
revolute j2: ground(3, 0.5, 0) -- rocker(0, 0, 0) axis (1, 0, 0)
input j1
"""


# a loop A -> C -> B where the spherical joint s1 is met first: a search without the
# priority would take s1 into the tree and close the loop at the revolute j3
SPHERICAL_FIRST = """\
mechanism triangle
spatial
body A, B, C
revolute j1: ground(0, 0, 0) -- A(0, 0, 0) axis (0, 0, 1)
spherical s1: A(1, 0, 0) -- C(0, 0, 0)
revolute j2: A(0, 1, 0) -- B(0, 0, 0) axis (1, 0, 0)
revolute j3: B(1, 0, 0) -- C(0, 1, 0) axis (0, 1, 0)
"""


@pytest.mark.parametrize("text, closed_at", [(RSSR, "s2"), (SPHERICAL_FIRST, "s1")])
def test_a_loop_closes_at_a_spherical_joint_where_it_can(text, closed_at):
    system = compile_text(text, "loop.mbs")
    names = [v.name for v in system.variables]
    assert not any(n.startswith("d_") for n in names), names  # no revolute closure
    closures = [e.origin.description for e in system.equations
                if e.origin.description.startswith("closure of")]
    assert closures == [f"closure of spherical {closed_at}"] * 3, closures


def test_the_rssr_linkage_assembles():
    system = compile_text(RSSR, "rssr.mbs")
    num, points = assembled_configurations(system, count=5)
    assert len(points) >= 3


SLIDER_CHILD_FIRST = """\
mechanism slider
planar
body slider
prismatic s: slider(0, 0) -- ground(0, 0) along (1, 0)
bound s in [-1, 1]
input s
"""


@pytest.mark.parametrize("text, sign", [
    (SLIDER_CHILD_FIRST, -1),
    (SLIDER_CHILD_FIRST.replace("slider(0, 0) -- ground(0, 0)", "ground(0, 0) -- slider(0, 0)"),
     1),
])
def test_a_prismatic_joint_puts_the_second_end_at_the_first_plus_j_along(text, sign):
    import sympy
    for value in ("0.3", "-0.7"):
        system = compile_text(text + f"output slider.x\nsection s = {value}\n", "slider.mbs")
        equations = [e.expr for e in system.equations if e.kind in ("kinematic", "section")]
        unknowns = [sympy.Symbol(v.name) for v in system.variables]
        solution = sympy.solve(equations, unknowns, dict=True)
        assert len(solution) == 1
        assert solution[0][sympy.Symbol("slider_x")] == sign * sympy.Rational(value)
