"""Diagnostics of the .world front end, as whole rendered text: every mistake located in
the .world file (small snippets of our own, written to tmp_path)."""

from __future__ import annotations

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


def test_crevolute_is_named(mbslc, tmp_path):
    code, _, err = _run(mbslc, tmp_path, """
        [LINKS]
        base
        arm
        [JOINTS]
        crevolute: base (0,0,0) (0,0,1) arm (0,0,0) (0,0,1)
        """)
    assert code == 1
    assert err == (
        "m.world:5:1: error: 'crevolute' (a revolute joint whose angle is coupled to the "
        "previous revolute joint's) is not supported: the coupling of two angles needs both a "
        "cos and a sin relation (dependent rows)\n"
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
