"""A universal-prismatic-spherical leg lowered as its length (issue 16).

SpatialLowering.reduce writes a leg from the ground through a universal joint, a
prismatic one and a spherical one, where nothing names its bodies or its joints'
angles, as one equation |B - A|² = |k + p d|²: the slide m = k + p d stays across the
universal's leg-side axis, so the two angles turn it over the whole sphere. Only where
the platform's bounds keep every B - A off the line of the joint's base-side axis (its
lock, where the leg could spin about itself); else the leg keeps its angles and frame.

These tests build a 6-UPS with offsets (the slide's start off the joint, the ball off
the rod's line, universals and prismatics written either way round, a leg that slides
along its x axis) and check, numerically: the configurations of the same mechanism
with its legs' joints kept (the lock in reach) solve the lean Φ, whose rows are
independent; at the lean system's own configurations the legs' frames the pictures use
close every joint of the legs and are rotations a universal joint allows; and each
condition that keeps a leg whole does.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy

from conftest import assert_projected_configurations_solve, kinematic_phi
from mbsl.driver import compile_text
from mbsl.numeric import assembled_configurations

BASE = [(math.cos(a), math.sin(a), 0.0) for a in (-0.26, 0.26, 1.83, 2.36, 3.93, 4.45)]
PLATFORM = [(0.6 * math.cos(a), 0.6 * math.sin(a), 0.0)
            for a in (-0.61, 0.61, 1.48, 2.71, 3.57, 4.80)]
LEAN_BOUND = "platform.z in [0.7, 2]"  # every platform joint at least 0.1 above the base


def _f(v) -> str:
    return ", ".join(f"{x:.15g}" for x in v)


def source(bound: str = LEAN_BOUND, rod_end=(0.03, 0.0, 0.02), extra: str = "",
           stroke: str = "[0.4, 2.5]") -> str:
    lines = ["mechanism ups_offsets", "spatial",
             "body " + ", ".join(f"lower{i}, upper{i}" for i in range(1, 7)), "body platform"]
    for i, (a, b) in enumerate(zip(BASE, PLATFORM), 1):
        ground = f"ground({_f(a)})"
        if i == 2:  # the leg first: its axis A1 = y on the leg's side, A2 = x on the ground's
            lines.append(f"universal u{i}: lower{i}(0, 0, 0) -- {ground} axes (0, 1, 0), (1, 0, 0)")
        elif i == 3:  # the leg slides along its x axis, across the leg-side axis z
            lines.append(f"universal u{i}: {ground} -- lower{i}(0, 0, 0) axes (1, 0, 0), (0, 0, 1)")
        else:
            lines.append(f"universal u{i}: {ground} -- lower{i}(0, 0, 0) axes (1, 0, 0), (0, 1, 0)")
        along = "(1, 0, 0)" if i == 3 else "(0, 0, 1)"
        if i == 4:  # the rod first: the leg's end at the rod's plus p d
            lines.append(f"prismatic l{i}: upper{i}(0, 0, 0) -- lower{i}(0, 0, 0.1) along {along}")
        elif i == 3:  # its slide starts 0.1 along x, across z too
            lines.append(f"prismatic l{i}: lower{i}(0.1, 0, 0) -- upper{i}(0, 0, 0) along {along}")
        else:
            lines.append(f"prismatic l{i}: lower{i}(0, 0, 0.1) -- upper{i}(0, 0, 0) along {along}")
        end = _f(rod_end) if i != 3 else "0.02, 0.03, 0"
        if i == 5:
            lines.append(f"spherical s{i}: platform({_f(b)}) -- upper{i}({end})")
        else:
            lines.append(f"spherical s{i}: upper{i}({end}) -- platform({_f(b)})")
        lines.append(f"limit l{i} in {stroke}")
    lines += ["bound platform.x in [-1.5, 1.5], platform.y in [-1.5, 1.5]"
              + (f", {bound}" if bound else ""),
              "input " + ", ".join(f"l{i}" for i in range(1, 7)), "output platform",
              "singular wrt inputs", extra]
    return "\n".join(lines) + "\n"


@pytest.fixture(scope="module")
def systems():
    return (compile_text(source(), "ups.mbs"),
            compile_text(source("platform.z in [0.2, 2]"), "ups_lock.mbs"))


def _kept(system) -> set:
    """The legs that keep their universal's angles."""
    names = set(system.variable_names())
    return {i for i in range(1, 7) if f"c_u{i}_1" in names}


def test_the_legs_are_lengths_only_where_the_lock_is_out_of_reach(systems):
    lean, full = systems
    assert _kept(lean) == set() and _kept(full) == set(range(1, 7))
    assert not {n for n in lean.variable_names() if n.startswith(("lower", "upper"))}
    phi = kinematic_phi(lean)
    # the platform's frame (6 rows, w = u x v: its pose is an output), a length per leg
    # and the strokes' limits (2 rows and 2 slack variables each)
    assert phi.m == 6 + 6 + 12 and phi.n == 12 + 6 + 12
    rows = [e for e in lean.equations if "its length" in e.origin.description]
    assert len(rows) == 6
    assert all("universal, prismatic, spherical" in e.origin.description for e in rows)


def test_a_note_says_why_the_legs_keep_their_angles_and_which_bound_lowers_them(systems):
    lean, full = systems
    assert not [w for w in lean.warnings if w.severity == "note"]
    notes = [w for w in full.warnings if w.severity == "note"]
    assert len(notes) == 1 and notes[0].span.line == source().splitlines().index(
        next(l for l in source().splitlines() if l.startswith("universal u1:"))) + 1
    text = notes[0].message
    assert text.startswith("the legs u1-l1-s1, u2-l2-s2, u3-l3-s3, u4-l4-s4, u5-l5-s5, "
                           "u6-l6-s6 (universal, prismatic, spherical) keep their")
    # every platform joint within 0.6 of the platform's origin, every base joint at z = 0
    # (and none of y: the base joints' y lie within the platform's y bounds)
    assert "('platform.z' above 0.6)" in text
    # the bound it names does lower them
    assert _kept(compile_text(source("platform.z in [0.61, 2]"), "ups.mbs")) == set()


def test_the_full_lowerings_configurations_solve_the_lean_phi(systems):
    lean, full = systems
    # independent rows, the same mobility n - m = 6 (the configurations may be below the
    # lean system's z = 0.7: Φ holds whatever the bounds)
    assert_projected_configurations_solve(full, lean)


def test_the_lean_configurations_close_every_joint_of_the_legs(systems):
    lean, _ = systems
    phi, configs = assembled_configurations(lean, count=6)
    assert len(configs) >= 4
    mech = lean.mechanism
    drawing = mech.drawing
    consts = {sympy.Symbol(k): v for k, v in lean.constant_values().items()}
    axes = {1: ((1, 0, 0), (0, 1, 0)), 2: ((1, 0, 0), (0, 1, 0)), 3: ((1, 0, 0), (0, 0, 1))}
    for x in configs:
        at = {sympy.Symbol(n): float(v) for n, v in zip(phi.names, x)}
        at.update(consts)
        value = lambda e: np.array([float(sympy.sympify(c).xreplace(at)) for c in e])
        ends = {name: (kind, value(a), value(b)) for name, kind, a, b in drawing["joints"]}
        for i in range(1, 7):
            _, ua, ub = ends[f"u{i}"]
            _, sa, sb = ends[f"s{i}"]
            assert np.abs(ua - ub).max() < 1e-9 and np.abs(sa - sb).max() < 1e-9
            _, pa, pb = ends[f"l{i}"]
            d = value(drawing["directions"][f"l{i}"])
            assert abs(np.linalg.norm(d) - 1) < 1e-9
            p = at[sympy.Symbol(f"l{i}")]
            assert np.abs(pb - pa - p * d).max() < 1e-9  # the second end at the first + p d
            # the leg's frame: a rotation the universal allows, R = Rot(o, a)·Rot(n, b),
            # which keeps R·n across o
            origin = value(mech.locate(f"lower{i}", (0, 0, 0)))
            r = np.column_stack([value(mech.locate(f"lower{i}", e)) - origin
                                 for e in np.eye(3)])
            assert np.allclose(r.T @ r, np.eye(3), atol=1e-9)
            assert np.linalg.det(r) > 0
            outer, inner = axes.get(i, axes[1])
            assert abs(np.dot(outer, r @ np.array(inner))) < 1e-9
            # and the upper body is the same frame, slid by p along d
            top = value(mech.locate(f"upper{i}", (0, 0, 0)))
            assert np.allclose(value(mech.locate(f"upper{i}", (1, 0, 0))) - top, r[:, 0],
                               atol=1e-9)


@pytest.mark.parametrize("variant, kept", [
    # the ball's centre with a part along leg 1's (and 2's, 4's, 5's, 6's) leg-side axis
    # y: the legs reach only a band of the sphere, and keep their angles
    (dict(rod_end=(0.03, 0.01, 0.02)), {1, 2, 4, 5, 6}),
    # a limit on leg 4's universal angle names it
    (dict(extra="limit u4_1 in [-2, 2]"), {4}),
    # the platform's z bound lets a leg lie flat: the lock is in reach
    (dict(bound="platform.z in [0.5, 2]"), set(range(1, 7))),
    # no z bound at all: the platform's box comes from the legs, which reach the lock
    (dict(bound=""), set(range(1, 7))),
    # a stroke range through m = 0 (the ball on the joint's centre: the leg has no
    # direction there); leg 3's m has a part across its slide and never vanishes
    (dict(rod_end=(0.0, 0.0, 0.02), stroke="[-0.5, 2.5]"), {1, 2, 4, 5, 6}),
])
def test_what_keeps_a_leg_whole(variant, kept):
    assert _kept(compile_text(source(**variant), "ups.mbs")) == kept
