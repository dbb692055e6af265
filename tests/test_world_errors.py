"""Diagnostics of the .world front end, as whole rendered text: every mistake located in
the .world file (small snippets of our own, written to tmp_path)."""

from __future__ import annotations

import math
import textwrap


def _run(mbslc, tmp_path, text: str, *args, command="check"):
    path = tmp_path / "m.world"
    path.write_text(textwrap.dedent(text).lstrip("\n"), encoding="utf-8")
    code, out, err = mbslc(command, str(path), *args)
    return code, out, err.replace(str(path), "m.world")


def test_unknown_link_suggests(mbslc, tmp_path):
    code, _, err = _run(mbslc, tmp_path, """
        [CONSTANTS]
        l := 2
        [LINKS]
        base
        arm: cylinder 0.1 (0,0,0) (l,0,0)
        [JOINTS]
        revolute: base (0,0,0) (0,0,1)
                  arn (0,0,0) (0,0,1)
        """)
    assert code == 1
    assert err == ("m.world:8:11: error: unknown link 'arn'; did you mean 'arm'?\n"
                   "    8 |           arn (0,0,0) (0,0,1)\n"
                   "      |           ^~~\n")


def test_a_crevolute_with_no_revolute_before_it(mbslc, tmp_path):
    code, _, err = _run(mbslc, tmp_path, """
        [LINKS]
        base
        arm
        [JOINTS]
        crevolute: base (0,0,0) (0,0,1) arm (0,0,0) (0,0,1)
        """)
    assert code == 1
    assert err == (
        "m.world:5:1: error: a crevolute joint needs a revolute joint right before it "
        "(CuikSuite's reader refuses it too)\n"
        "    5 | crevolute: base (0,0,0) (0,0,1) arm (0,0,0) (0,0,1)\n"
        "      | ^~~~~~~~~\n")


def test_undefined_constant(mbslc, tmp_path):
    code, _, err = _run(mbslc, tmp_path, """
        [CONSTANTS]
        a := 1 + undefined_c
        """)
    assert code == 1
    assert err == ("m.world:2:10: error: undefined constant 'undefined_c'\n"
                   "    2 | a := 1 + undefined_c\n"
                   "      |          ^~~~~~~~~~~\n")


def test_syntax_error_and_empty_range(mbslc, tmp_path):
    code, _, err = _run(mbslc, tmp_path, """
        [LINKS]
        base
        arm
        [JOINTS]
        revolute: base (0,0,0 (0,0,1) arm (0,0,0) (0,0,1)
        """)
    assert code == 1
    assert err == ("m.world:5:23: error: expected ')' to close a point (x, y, z), found '('\n"
                   "    5 | revolute: base (0,0,0 (0,0,1) arm (0,0,0) (0,0,1)\n"
                   "      |                       ^\n")
    code, _, err = _run(mbslc, tmp_path, """
        [LINKS]
        base
        arm
        [JOINTS]
        prismatic: base (0,0,0) (1,0,0) arm (0,0,0) (1,0,0) range [2, 1]
        """)
    assert code == 1
    assert err == ("m.world:5:59: error: empty range [2, 1]\n"
                   "    5 | prismatic: base (0,0,0) (1,0,0) arm (0,0,0) (1,0,0) range [2, 1]\n"
                   "      |                                                           ^\n")


def test_loop_axes_that_disagree_are_refused(mbslc, tmp_path):
    code, _, err = _run(mbslc, tmp_path, """
        [LINKS]
        base
        a
        b
        [JOINTS]
        revolute: base (0,0,0) (0,0,1) a (0,0,0) (0,0,1)
        revolute: a (1,0,0) (1,0,1) b (0,0,0) (0,0,1)
        revolute: b (1,0,0) (1,1,0) base (2,0,0) (2,0,1)
        """)
    assert code == 1
    assert err == (
        "m.world:8:1: error: revolute joint between 'b' and 'base' closes a loop that cannot "
        "close: its axis is (0, 1, 0) in b's frame but (0, 0, 1) in ground's (the frames the "
        "spanning tree gave them), and no turn of the loop's joints makes them agree "
        "(searched numerically)\n"
        "    8 | revolute: b (1,0,0) (1,1,0) base (2,0,0) (2,0,1)\n"
        "      | ^~~~~~~~\n")


def test_ignored_sections_and_meshes_are_notes(mbslc, tmp_path):
    code, out, err = _run(mbslc, tmp_path, """
        [LINKS]
        base
        arm: body "arm.off"
        [JOINTS]
        revolute: base (0,0,0) (0,0,1) arm (0,0,0) (0,0,1) range [-pi/2, pi/2] +(1,0,0) +(1,0,0)
        [OBSTACLES]
        wall: box (0,0,0) (1,1,1)
        """)
    assert code == 0
    assert "mobility (numerical): 1" in out
    assert err == ("m.world:6:1: note: [OBSTACLES] ignored (collision checking is not "
                   "kinematics)\n"
                   "    6 | [OBSTACLES]\n"
                   "      | ^~~~~~~~~~~\n"
                   "m.world:3:6: note: link geometry ignored: mesh (drawing only; meshes are "
                   "not read)\n"
                   "    3 | arm: body \"arm.off\"\n"
                   "      |      ^~~~\n")


def test_range_measured_between_the_reference_vectors(mbslc, tmp_path):
    """CuikSuite's θ goes from base's reference x to arm's reference y: θ = J + π/2 where
    our J is zero with the frames parallel, so θ in [0, 1] is J in [-π/2, 1 - π/2]."""
    code, out, err = _run(mbslc, tmp_path, """
        [LINKS]
        base
        arm
        [JOINTS]
        revolute: base (0,0,0) (0,0,1) arm (0,0,0) (0,0,1)
                  range [0, 1] +(1,0,0) +(0,1,0)
        """, command="import")
    assert code == 0, err
    assert "limit j1 in [-1.5707963267948966, -0.5707963267948966]  # line 6: the range of j1" \
        in out


def test_base_and_tip_are_for_urdf(mbslc, tmp_path):
    code, _, err = _run(mbslc, tmp_path, """
        [LINKS]
        base
        """, "--tip", "arm")
    assert code == 2
    assert "--tip chooses the chain of a URDF robot" in err


def test_unknown_output_quantity_is_named(mbslc, tmp_path):
    code, _, err = _run(mbslc, tmp_path, """
        [LINKS]
        base
        arm
        [JOINTS]
        revolute: base (0,0,0) (0,0,1) arm (0,0,0) (0,0,1)
        """, "--outputs", "arn.x")
    assert code == 1
    assert err.startswith("m.world: error: --output: ")
    assert "arn" in err


def _axes_of(text: str, joint: str):
    """The two axes of universal joint JOINT as the import writes them, exact."""
    import re
    from fractions import Fraction
    m = re.search(rf"^universal {joint}: .* axes \(([^()]*)\), \(([^()]*)\)", text, re.M)
    assert m, text
    return [[Fraction(x) for x in g.split(",")] for g in m.groups()]


def test_universal_axes_perpendicular_up_to_rounding_are_snapped(mbslc, tmp_path):
    """cos(1.1), sin(1.1) and cos(1.1 + pi/2), sin(1.1 + pi/2) are perpendicular but for the
    rounding of doubles (a dot product of 1e-17 as written, which MBSL, exact, refuses):
    the second axis is written exactly perpendicular to the first, a note says so, and the
    mechanism checks."""
    snippet = """
        [LINKS]
        base
        arm
        tip
        [JOINTS]
        universal: base (0,0,0) (cos(1.1),sin(1.1),0) arm (0,0,0) (cos(1.1+pi/2),sin(1.1+pi/2),0)
        revolute: arm (1,0,0) (1,0,1) tip (0,0,0) (0,0,1)
        """
    rounded = [math.cos(1.1), math.sin(1.1)], [math.cos(1.1 + math.pi / 2),
                                               math.sin(1.1 + math.pi / 2)]
    from fractions import Fraction
    assert sum(Fraction(repr(x)) * Fraction(repr(y)) for x, y in zip(*rounded)) != 0
    code, out, err = _run(mbslc, tmp_path, snippet, command="import")
    assert code == 0, err
    a0, a1 = _axes_of(out, "j1")
    assert sum(x * y for x, y in zip(a0, a1)) == 0
    assert max(abs(float(x) - y) for x, y in zip(a1, rounded[1] + [0.0])) < 1e-15
    assert max(abs(float(x) - y) for x, y in zip(a0, rounded[0] + [0.0])) == 0
    assert "m.world:6:1: note: the axes of universal joint 'j1' are perpendicular only up " \
        "to rounding (cosine 9e-17)" in err
    code, out, err = _run(mbslc, tmp_path, snippet)
    assert code == 0, err
    assert "mobility (numerical): 3" in out


def test_universal_axes_never_perpendicular_are_refused(mbslc, tmp_path):
    """A universal joint closing a loop whose axes stay parallel (arm turns about z, and
    both axes are z): a located error, not a snap."""
    code, _, err = _run(mbslc, tmp_path, """
        [LINKS]
        base
        arm
        [JOINTS]
        revolute: base (0,0,0) (0,0,1) arm (0,0,0) (0,0,1)
        universal: arm (1,0,0) (1,0,1) base (1,0,0) (1,0,1)
        """)
    assert code == 1
    assert err.startswith(
        "m.world:6:1: error: universal joint between 'arm' and 'base' closes a loop that "
        "cannot close: its axes are not perpendicular in the bodies' frames")


def test_unnamed_sph_sph_is_refused_as_cuiksuite_does(mbslc, tmp_path):
    """readworld.y's sph_sph_joint is '_SPH_SPH _IDENTIFIER :': unnamed, CuikSuite's reader
    stops at a syntax error, and so do we, saying why."""
    code, _, err = _run(mbslc, tmp_path, """
        [LINKS]
        base
        arm
        [JOINTS]
        sph_sph: base (0,0,0) arm (0,0,0) length 1 radius 0.1
        """)
    assert code == 1
    assert err == ("m.world:5:8: error: a sph_sph joint needs a name, 'sph_sph NAME: ...' "
                   "(CuikSuite's reader refuses it unnamed too: its grammar wants the name)\n"
                   "    5 | sph_sph: base (0,0,0) arm (0,0,0) length 1 radius 0.1\n"
                   "      |        ^\n")


def test_mbs_universal_axes_perpendicular_as_written(mbslc, tmp_path):
    """MBSL checks a universal joint's axes perpendicular as written: long decimals, exactly
    perpendicular, whose normalised vectors (30 digits) have a dot product of 1e-32, are
    accepted (they were refused)."""
    path = tmp_path / "u.mbs"
    path.write_text("mechanism u\nspatial\nbody a\n"
                    "universal j: ground(0, 0, 0) -- a(0, 0, 0) axes "
                    "(0.12345678901234567, 1, 0.3), (1, -0.12345678901234567, 0)\n"
                    "point p = a(1, 0, 0)\nsingular wrt p.x, p.y\n", encoding="utf-8")
    code, out, err = mbslc("check", str(path))
    assert code == 0, err
    assert "mobility (numerical): 2" in out
