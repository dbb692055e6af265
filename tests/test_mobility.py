"""`mbslc check` on mechanisms: the mobility two ways, and the overconstrained warning.

The Grübler–Kutzbach count (Model.grubler) against nq - rank dPhi_q at assembled
configurations; a planar double parallelogram (count 0, moves with 1) is the
overconstrained case, the single parallelogram and every example agree.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from conftest import EXAMPLES, compile_example
from mbsl.driver import compile_text
from mbsl.numeric import PHI_KINDS, NumericSystem, numeric_rank
from mbsl.passes import Options
from mbsl.report import RANK_RTOL, _classify, user_freedoms

MECHANISMS = sorted(p.stem for p in EXAMPLES.glob("*.mbs")
                    if re.search(r"^(planar|spatial)\b", p.read_text(encoding="utf-8"), re.M))

DOUBLE_PARALLELOGRAM = """\
mechanism double_parallelogram
planar
body c1, c2, c3, coupler
revolute j1: ground(0, 0) -- c1(0, 0)
revolute j2: c1(1, 0) -- coupler(0, 0)
revolute j3: ground(1, 0) -- c2(0, 0)
revolute j4: c2(1, 0) -- coupler(1, 0)
revolute j5: ground(2, 0) -- c3(0, 0)
revolute j6: c3(1, 0) -- coupler(2, 0)
"""

PARALLELOGRAM = """\
mechanism parallelogram
planar
body c1, c2, coupler
revolute j1: ground(0, 0) -- c1(0, 0)
revolute j2: c1(1, 0) -- coupler(0, 0)
revolute j3: ground(2, 0) -- c2(0, 0)
revolute j4: c2(1, 0) -- coupler(2, 0)
"""


@pytest.fixture
def in_tmp(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    return tmp_path


def mobility_lines(out: str) -> tuple[int, int]:
    count = re.search(r"mobility \(Gruebler-Kutzbach\): .*?(-?\d+)$", out, re.M)
    numerical = re.search(r"mobility \(numerical\): (\d+) \(nq - rank dPhi_q = (\d+) - (\d+)",
                          out, re.M)
    assert count and numerical, out
    nq, r = int(numerical.group(2)), int(numerical.group(3))
    assert int(numerical.group(1)) == nq - r
    return int(count.group(1)), int(numerical.group(1))


def test_the_mechanism_examples_are_found():
    assert {"four_bar", "five_bar_joints", "slider_crank_joints", "three_rrr",
            "three_r_joints", "planar_stewart_legs"} <= set(MECHANISMS)


@pytest.mark.parametrize("name", MECHANISMS)
def test_formulation_count_is_the_grubler_count(name):
    """nq - ne of Φ (limits, quantity variables, angles included) is the Grübler–Kutzbach
    count plus the file's own freedoms, plus the constraints the formulation found implied:
    the bookkeeping adds as many variables as equations."""
    for simplify in (False, True):
        system = compile_example(name, simplify=simplify)
        phi = [e for e in system.equations if e.kind in PHI_KINDS and e.relation == "="]
        q = [v for v in system.variables if v.kind not in ("multiplier", "aux")]
        grubler, _ = system.mechanism.model.grubler()
        added, removed = user_freedoms(system)
        assert len(q) - len(phi) == grubler + added - removed + len(system.mechanism.implied)


@pytest.mark.parametrize("name", MECHANISMS)
def test_check_mobility_of_every_example_agrees(name, mbslc):
    code, out, err = mbslc("check", str(EXAMPLES / f"{name}.mbs"))
    assert code == 0, err
    count, numerical = mobility_lines(out)
    assert count == numerical
    assert "(no redundant equation)" in out
    assert "warnings: 0" in out and err == ""


@pytest.mark.parametrize("name, mobility", [("four_bar", 1), ("five_bar_joints", 2),
                                            ("slider_crank_joints", 1), ("three_rrr", 3),
                                            ("three_r_joints", 3), ("planar_stewart_legs", 3)])
def test_mobility_values(name, mobility, mbslc):
    _, out, _ = mbslc("check", str(EXAMPLES / f"{name}.mbs"))
    assert mobility_lines(out) == (mobility, mobility)


def test_four_bar_count_in_words(mbslc):
    _, out, _ = mbslc("check", str(EXAMPLES / "four_bar.mbs"))
    assert "  mobility (Gruebler-Kutzbach): 3×3 (bodies) - 2×4 (revolute) = 1\n" in out
    assert "  mobility (numerical): 1 (nq - rank dPhi_q = 6 - 5)\n" in out


def test_double_parallelogram_is_overconstrained(mbslc, in_tmp):
    Path("m.mbs").write_text(DOUBLE_PARALLELOGRAM, encoding="utf-8")
    code, out, err = mbslc("check", "m.mbs")
    assert code == 0
    assert mobility_lines(out) == (0, 1)
    # the random starts of this file land on its collinear configurations (where the
    # parallelogram branch meets the folded ones), and the point check classifies next to
    # each may be a regular one of another branch: most, or all, of them are deficient
    found = re.search(r"  rank dPhi_q: 7 < ne = 8 at (every assembled configuration found|"
                      r"(\d+) of the 10 assembled configurations found) \(redundant "
                      r"equations\)\n", out)
    assert found and (found.group(2) is None or int(found.group(2)) >= 8), out
    assert "warnings: 1" in out
    assert err.startswith(
        "m.mbs:2:1: warning: the mechanism is overconstrained: the Grübler–Kutzbach count "
        "gives mobility 0, but it moves with 1 degree of freedom at the assembled "
        "configurations found: the constraints of joints j1, j3, j4, j5, j6 are dependent "
        "(a property of the geometry, not a compiler defect); equations 1, 2, 3, 4, 5, 6, 7 "
        "are linearly dependent (1 of them redundant), so the singularity system "
        "dPhi_z^T xi = 0 has a solution at every such configuration: it holds on all of ")
    assert "    2 | planar\n      | ^~~~~~\n" in err
    # every dependent equation says where it came from
    assert "m.mbs:7:1: note: equation 1: closure of revolute j4 (line 7)\n" in err
    assert "m.mbs:9:1: note: equation 4: closure of revolute j6 (line 9)\n" in err
    assert "m.mbs:4:1: note: equation 5: circle of angle j1: c_j1^2 + s_j1^2 = 1 (line 4)\n" \
        in err
    assert err.count("warning:") == 1  # one warning, not one for the rank and one for the count


def _configuration(system, values):
    phi = [i for i, e in enumerate(system.equations) if e.kind in PHI_KINDS]
    q = [v.name for v in system.variables if v.kind not in ("multiplier", "aux")]
    num = NumericSystem.from_system(system, equations=phi, variables=q)
    return num, np.array([values[n] for n in num.names])


def test_double_parallelogram_rank_is_deficient_on_its_whole_motion():
    """Independently of the sampler: at a configuration built from the geometry (all
    cranks at angle t, the coupler level), dPhi_q has rank 7 of 8 rows for every t."""
    system = compile_text(DOUBLE_PARALLELOGRAM, "m.mbs")
    for t in (0.3, 1.1, 2.5, -0.7):
        c, s = np.cos(t), np.sin(t)
        num, x = _configuration(system, {"c_j1": c, "s_j1": s, "c_j3": c, "s_j3": s,
                                         "c_j5": c, "s_j5": s, "c_coupler": 1.0,
                                         "s_coupler": 0.0})
        assert num.residual(x) < 1e-14
        assert numeric_rank(num.J(x), RANK_RTOL) == 7
        assert _classify(num, x, 8, 7)[0] == 1  # a family: moves with 1 degree of freedom


def test_parallelogram_agrees_and_its_collinear_point_is_only_singular(mbslc, in_tmp):
    """The single parallelogram four-bar: count 1, moves with 1; at its collinear
    configuration (the crossing with the antiparallelogram branch) dPhi_q loses a rank,
    which is a singular point of C, not a redundant equation."""
    Path("m.mbs").write_text(PARALLELOGRAM, encoding="utf-8")
    code, out, err = mbslc("check", "m.mbs")
    assert code == 0 and err == ""
    assert mobility_lines(out) == (1, 1)
    assert "(no redundant equation)" in out
    system = compile_text(PARALLELOGRAM, "m.mbs")
    num, x = _configuration(system, {"c_j1": 1.0, "s_j1": 0.0, "c_j3": 1.0, "s_j3": 0.0,
                                     "c_coupler": 1.0, "s_coupler": 0.0})
    assert num.residual(x) < 1e-14
    assert numeric_rank(num.J(x), RANK_RTOL) == 4  # of 5 rows
    d, y, r = _classify(num, x, 5, 4)
    assert (d, r) == (1, 5) and np.max(np.abs(y - x)) > 1e-3  # a regular point next to it


def test_translating_slider_counts_an_implied_orientation(mbslc, in_tmp):
    Path("m.mbs").write_text("mechanism slide\nplanar\nbody b translating\n"
                             "prismatic s: ground(0, 0) -- b(0, 0) along (1, 0)\n"
                             "limit s in [0, 1]\n", encoding="utf-8")
    code, out, err = mbslc("check", "m.mbs")
    assert code == 0
    assert "  mobility (Gruebler-Kutzbach): 2×1 (translating) - 2×1 (prismatic) = 0\n" in out
    assert mobility_lines(out) == (0, 1)
    assert "(no redundant equation)" in out  # nothing dependent in Phi: the formulation
    assert err == (                          # wrote no equation for the implied constraint
        "m.mbs:2:1: warning: the mechanism is overconstrained: the Grübler–Kutzbach count "
        "gives mobility 0, but it moves with 1 degree of freedom at the assembled "
        "configurations found: the constraints of joint s are dependent (a property of the "
        "geometry, not a compiler defect)\n"
        "    2 | planar\n"
        "      | ^~~~~~\n"
        "m.mbs:4:1: note: prismatic s: its bodies keep one orientation already, so the "
        "orientation it imposes is implied (line 4)\n"
        "    4 | prismatic s: ground(0, 0) -- b(0, 0) along (1, 0)\n"
        "      | ^~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~\n")


def test_an_eq_statement_removes_one_freedom(mbslc, in_tmp):
    src = (EXAMPLES / "five_bar_joints.mbs").read_text(encoding="utf-8")
    Path("m.mbs").write_text(src + "var h in [-3, 3]\neq P.y = 2 + 0*h\neq h = 1\n",
                             encoding="utf-8")
    code, out, err = mbslc("check", "m.mbs")
    assert code == 0, err
    assert ("  mobility (Gruebler-Kutzbach): 3×4 (bodies) - 2×5 (revolute) = 2; with the "
            "file's var/angle (+1) and eq (-2): 1\n") in out
    assert mobility_lines(out) == (1, 1)
    assert "overconstrained" not in err and "(no redundant equation)" in out


@pytest.mark.parametrize("source", [DOUBLE_PARALLELOGRAM, PARALLELOGRAM])
def test_check_is_deterministic(source, mbslc, in_tmp):
    Path("m.mbs").write_text(source, encoding="utf-8")
    first = mbslc("check", "m.mbs")
    assert mbslc("check", "m.mbs") == first


def test_simplify_keeps_the_count(mbslc):
    _, out, _ = mbslc("check", str(EXAMPLES / "three_r_joints.mbs"), "--simplify")
    assert mobility_lines(out) == (3, 3)
    assert "with the file's" not in out
    assert compile_example("three_r_joints", simplify=True).eliminated  # the limits' went


THREE_UPU = """\
mechanism three_upu
spatial
body lower1, upper1, lower2, upper2, lower3, upper3, platform
point A1 = ground(0, 1, 0), A2 = ground(-0.866, -0.5, 0), A3 = ground(0.866, -0.5, 0)
point B1 = platform(0, 0.5, 0), B2 = platform(-0.433, -0.25, 0), B3 = platform(0.433, -0.25, 0)
universal a1: A1 -- lower1(0, 0, 0) axes (1, 0, 0), (0, 1, 0)
universal a2: A2 -- lower2(0, 0, 0) axes (1, 0, 0), (0, 1, 0)
universal a3: A3 -- lower3(0, 0, 0) axes (1, 0, 0), (0, 1, 0)
prismatic l1: lower1(0, 0, 0) -- upper1(0, 0, 0) along (0, 0, 1)
prismatic l2: lower2(0, 0, 0) -- upper2(0, 0, 0) along (0, 0, 1)
prismatic l3: lower3(0, 0, 0) -- upper3(0, 0, 0) along (0, 0, 1)
universal b1: upper1(0, 0, 0) -- B1 axes (1, 0, 0), (0, 1, 0)
universal b2: upper2(0, 0, 0) -- B2 axes (1, 0, 0), (0, 1, 0)
universal b3: upper3(0, 0, 0) -- B3 axes (1, 0, 0), (0, 1, 0)
bound l1 in [0.3, 3], l2 in [0.3, 3], l3 in [0.3, 3]
"""


def test_loops_closed_at_universal_joints(mbslc, in_tmp):
    """A 3-UPU: the tree reaches the platform through leg 1, so b2 and b3 close their
    loops, at universal joints (3 position equations and the axes staying perpendicular:
    4 constraints each). Kills the mutation that drops the axis equation of a closing
    universal joint: each leg would then spin about its line, mobility 5, not 3."""
    system = compile_text(THREE_UPU, "upu.mbs", Options(wrt=("none",)))
    assert system.mechanism.model.closures == ("b2", "b3")
    notes = [(e.origin.description, e.note) for e in system.equations
             if e.origin.description.startswith("closure of")]
    assert notes == [(f"closure of universal {j}", n) for j in ("b2", "b3")
                     for n in ("x", "y", "z", "the axes stay perpendicular")]
    Path("upu.mbs").write_text(THREE_UPU, encoding="utf-8")
    code, out, err = mbslc("check", "upu.mbs")
    assert code == 0, err
    assert mobility_lines(out) == (3, 3)
    assert "(no redundant equation)" in out
