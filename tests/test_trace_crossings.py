"""Branch crossings: trace goes on along the other curves where its curve meets them.

The PUMA-like arm written as equations (tests/twins/puma_arm_eq.mbs, what `mbslc
examples/puma_arm.mbs --target mbs` prints), with j1, j2, j4, j6 held by sections: in
(j3, j5) its singular set is the two wrist circles j5 = 0, pi crossed by the four circles
j3 = 0, pi (elbow) and j3 = ±acos(-a2 cos j2 / d4) - j2 (shoulder; 2.524 and 2.760 at
j2 = 0.5). In the space of all variables the curves do not meet: at a crossing
configuration dPhi_z loses two ranks, and the two curves' multipliers differ there (the
set holds the whole circle of unit multipliers in that two-dimensional null space); the
walk sees the crossing as a sign change of det [J; t] and Newton from points around it
(trace.branch_starts) reaches the other curve.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from pathlib import Path

import numpy as np
import pytest

from mbsl.driver import compile_text
from mbsl.numeric import NumericSystem, project
from mbsl.trace import _Traced, follow, local_dimension, trace

FIXTURE = Path(__file__).parent / "twins" / "puma_arm_eq.mbs"
A2, D4, J2 = 0.43, 0.38, 0.5
SECTION = {1: 0.3, 2: J2, 4: 0.2, 6: 0.1}


@pytest.fixture(scope="module")
def num():
    return NumericSystem.from_system(compile_text(FIXTURE.read_text(), FIXTURE.name))


def _angle(num, points, k) -> np.ndarray:
    return np.arctan2(points[:, num.index(f"s_j{k}")], points[:, num.index(f"c_j{k}")])


def _circles() -> dict:
    """The six circles, as (which angle is constant, its value)."""
    c = np.arccos(-A2 * np.cos(J2) / D4)
    shoulder = sorted(float(np.angle(np.exp(1j * (s * c - J2)))) for s in (1, -1))
    return {"wrist j5 = 0": (5, 0.0), "wrist j5 = pi": (5, np.pi),
            "elbow j3 = 0": (3, 0.0), "elbow j3 = pi": (3, np.pi),
            f"shoulder j3 = {shoulder[0]:.3f}": (3, shoulder[0]),
            f"shoulder j3 = {shoulder[1]:.3f}": (3, shoulder[1])}


def _uncovered(num, points) -> dict:
    """For each circle, the share of 60 points spread over its whole length with no traced
    point within 0.1 (max norm in (j3, j5), angles wrapped)."""
    j3, j5 = _angle(num, points, 3), _angle(num, points, 5)
    traced = np.stack([j3, j5], axis=1)
    out = {}
    for name, (which, value) in _circles().items():
        missing = 0
        for s in np.linspace(-np.pi, np.pi, 60):
            target = np.array([s, value]) if which == 5 else np.array([value, s])
            d = np.abs(traced - target)
            d = np.minimum(d, 2 * np.pi - d)
            missing += np.min(np.max(d, axis=1)) >= 0.1
        out[name] = missing / 60
    return out


def test_the_shoulder_circles_are_where_the_textbook_puts_them():
    values = [v for k, (_, v) in _circles().items() if k.startswith("shoulder")]
    assert np.allclose(values, [2.5236, 2.7596], atol=1e-4)


def test_default_trace_finds_all_six_circles_over_their_whole_length(num):
    result = trace(num)
    points = result.points
    for k, v in SECTION.items():  # every point in the section
        assert np.allclose(_angle(num, points, k), v, atol=1e-8)
    uncovered = _uncovered(num, points)
    assert all(share == 0 for share in uncovered.values()), uncovered
    # and nothing else: each point on one of the six circles
    j3, j5 = _angle(num, points, 3), _angle(num, points, 5)
    c = np.arccos(-A2 * np.cos(J2) / D4)
    off = np.minimum.reduce([np.abs(np.sin(j5)), np.abs(np.sin(j3)),
                             np.abs(A2 * np.cos(J2) + D4 * np.cos(J2 + j3))])
    assert np.max(off) < 1e-6, (np.max(off), c)


def _seed_on_wrist_circle(num) -> np.ndarray:
    rng = np.random.default_rng(3)
    for _ in range(400):
        x = project(num, num.lo + rng.random(num.n) * (num.hi - num.lo))
        if x is not None and abs(_angle(num, x[None], 5)[0]) < 1e-6 \
                and local_dimension(num, x) == 1:
            return x
    raise AssertionError("no seed on the wrist circle j5 = 0")


def test_from_one_point_of_a_wrist_circle_the_crossings_lead_to_every_circle(num):
    """No other seed: every circle but the first is reached through crossings (the
    elbow and shoulder circles cross j5 = 0; the other wrist circle is reached from
    them)."""
    x = _seed_on_wrist_circle(num)
    pieces = follow(num, x, 0.05, _Traced(num.n))
    uncovered = _uncovered(num, np.vstack(pieces))
    assert all(share == 0 for share in uncovered.values()), uncovered


# ------------------------------------------- two crossings closer than a step (3-RPS)
#: a point of the 3-RPS's arc of interior singularities (stroke 2 from its limit 2 down
#: to 1.8, c_p2 from 0 to 0.68) that the trace missed before branch_starts looked along a
#: third small singular direction: CUIK's boxes held it (`trace --compare` found it by
#: Newton from a box's centre; `follow` from there walks the arc). The arc leaves the
#: limit curve p2 = 2 where a circle of multipliers crosses that curve 0.008 away, two
#: crossings within one step
RPS_ARC_POINT = {
    "P_x": 0.0784984301518421, "P_y": 0.492843406939498, "P_z": 1.0,
    "platform_ux": -0.983798285208797, "platform_uy": -0.156996860303685,
    "platform_uz": -0.0865616536060588, "platform_vx": -0.156996860303684,
    "platform_vy": 0.987575342549195, "platform_vz": -0.00685044842521792,
    "p1": 0.996664442932227, "p2": 1.93128508724758, "p3": 1.66382156370785,
    "c_p1": 0.941224824270221, "s_p1": -0.337780742757031, "c_p2": 0.418145386505827,
    "s_p2": 0.908380116330104, "c_p3": 0.83400155972185, "s_p3": 0.551762084943794,
    "xi1": 0.0183318469727136, "xi2": -0.036019623200268, "xi3": -0.395536182639208,
    "xi4": 0.53194205393443, "xi5": -0.0231874710372718, "xi6": 0.548092694129545,
    "xi7": 0.0112763653366624, "xi8": 0.507686285336409, "xi9": 0.0118122269334669,
    "xi10": 0.0, "xi11": 0.0, "xi12": 0.0, "xi13": 0.0, "xi14": 0.0, "xi15": 0.0}


def test_two_crossings_within_a_step_lead_to_both_branches():
    from conftest import RPS_FREE_TILT, compile_variant
    rps = NumericSystem.from_system(compile_variant("three_rps", *RPS_FREE_TILT))
    x = np.array([RPS_ARC_POINT[n] for n in rps.names])
    assert rps.residual(x) < 1e-12 and rps.inside(x)  # a point of the set
    result = trace(rps, 200, 0.05, 0)
    nearest = np.min(np.max(np.abs(result.points - x), axis=1))
    assert nearest < 0.05, f"the arc through the point is not traced ({nearest:.3f} away)"
