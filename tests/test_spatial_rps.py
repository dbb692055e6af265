"""A revolute-prismatic-spherical leg lowered without its middle bodies (issue 16).

SpatialLowering.reduce writes a leg whose revolute angle nothing names as two
equations, B - A's part along the revolute axis and its length (those of
k + p d), with no frame for the leg and the rod and no angle. These tests build
a 3-RPS with offsets everywhere (a leg end off the axis, a slide with a part
along the axis, joints written either way round) and check, numerically:
the configurations of the same mechanism lowered with the angles (named with
'as', which keeps them) solve the reduced Φ; the reduced Φ has independent
rows and the mobility 3; and at the reduced system's own configurations the
legs' frames the pictures use put every joint's two ends together (the
converse: no configuration without a leg angle that closes it).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy

from conftest import assert_projected_configurations_solve, kinematic_phi
from mbsl.driver import compile_text
from mbsl.numeric import assembled_configurations

ANGLES = (math.pi / 2, 7 * math.pi / 6, 11 * math.pi / 6)


def source(named_angles: bool) -> str:
    lines = ["mechanism rps_offsets", "spatial", "body leg1, rod1, leg2, rod2, leg3, rod3, platform"]
    for i, a in enumerate(ANGLES, 1):
        c, s = math.cos(a), math.sin(a)
        names = f" as (c_{i}, s_{i})" if named_angles else ""
        ground = f"ground({c:.15g}, {s:.15g}, 0.1)"
        axis = f"({-s:.15g}, {c:.15g}, 0)"
        if i == 2:  # the leg first (its axis in the leg's frame: the same vector)
            lines.append(f"revolute r{i}: leg{i}(0.05, 0, 0) -- {ground} axis {axis}{names}")
        else:
            lines.append(f"revolute r{i}: {ground} -- leg{i}(0.05, 0, 0) axis {axis}{names}")
        # a slide with a part along the revolute axis, the rod's end off its line
        along = f"({0.2 * c - 0.3 * s:.15g}, {0.2 * s + 0.3 * c:.15g}, 1)"
        if i == 3:  # the rod first: the leg's end at the rod's plus p d
            lines.append(f"prismatic p{i}: rod{i}(0, 0, 0) -- leg{i}(0, 0, 0.1) along {along}")
        else:
            lines.append(f"prismatic p{i}: leg{i}(0, 0, 0.1) -- rod{i}(0, 0, 0) along {along}")
        plat = f"platform({0.5 * c:.15g}, {0.5 * s:.15g}, 0.05)"
        if i == 1:
            lines.append(f"spherical b{i}: {plat} -- rod{i}(0.02, 0.03, 0.04)")
        else:
            lines.append(f"spherical b{i}: rod{i}(0.02, 0.03, 0.04) -- {plat}")
        lines.append(f"limit p{i} in [0.5, 2]")
    lines += ["point P = platform(0, 0, 0)", "input p1, p2, p3", "output P",
              "singular wrt inputs"]
    return "\n".join(lines) + "\n"


@pytest.fixture(scope="module")
def systems():
    return compile_text(source(False), "rps.mbs"), compile_text(source(True), "rps_named.mbs")


def test_the_legs_are_reduced_and_the_named_ones_are_not(systems):
    reduced, named = systems
    names = set(reduced.variable_names())
    assert not {n for n in names if n.startswith(("c_r", "s_r", "leg", "rod"))}
    assert {"c_1", "s_1", "c_2", "s_2", "c_3", "s_3"} <= set(named.variable_names())
    # the platform's joints are off its u-v plane: its third axis stays, w = u x v
    assert {n for n in names if n.startswith("platform_w")} == {"platform_wx", "platform_wy",
                                                                "platform_wz"}
    phi = kinematic_phi(reduced)
    assert phi.m == 6 + 6 + 6 and phi.n == 21  # the frame; two per leg; the limits


def test_the_named_lowerings_configurations_solve_the_reduced_phi(systems):
    reduced, named = systems
    # independent rows, the same mobility n - m = 3
    assert_projected_configurations_solve(named, reduced)


def test_the_reduced_configurations_close_every_joint_of_the_legs(systems):
    reduced, _ = systems
    phi, configs = assembled_configurations(reduced, count=6)
    assert len(configs) >= 4
    drawing = reduced.mechanism.drawing
    consts = {sympy.Symbol(k): v for k, v in reduced.constant_values().items()}
    for x in configs:
        at = {sympy.Symbol(n): float(v) for n, v in zip(phi.names, x)}
        at.update(consts)
        value = lambda e: np.array([float(sympy.sympify(c).xreplace(at)) for c in e])
        ends = {name: (kind, value(a), value(b)) for name, kind, a, b in drawing["joints"]}
        for i, a in enumerate(ANGLES, 1):
            _, ra, rb = ends[f"r{i}"]
            _, ba, bb = ends[f"b{i}"]
            assert np.abs(ra - rb).max() < 1e-9 and np.abs(ba - bb).max() < 1e-9
            # the leg turns about the revolute's (ground) axis
            axis = value(drawing["directions"][f"r{i}"])
            assert np.allclose(axis, [-math.sin(a), math.cos(a), 0], atol=1e-9)
            # the rod's end at the leg's plus p d (the rod's first for p3: minus)
            _, pa, pb = ends[f"p{i}"]
            d = value(drawing["directions"][f"p{i}"])
            assert abs(np.linalg.norm(d) - 1) < 1e-9
            p = at[sympy.Symbol(f"p{i}")]
            assert np.abs(pb - pa - p * d).max() < 1e-9
