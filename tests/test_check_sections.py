"""mbslc check: dependent section equations, and an expected dimension the set disagrees with.

Issue 16: `section cos(j1) = sqrt(3)/2, sin(j1) = 1/2` on a 2R arm (tests/sections/
two_r_dependent.mbs) is two section equations, but with j1's circle c^2 + s^2 = 1 they
cut one freedom, not two: the expected dimension is 0 (two isolated points, what check
finds), not the -1 the count gives. check measures the sections' rank on C (their
differentials on the tangent space of C, at the assembled configurations), says which
statements are dependent and through which equations of Phi, and corrects the expected
dimension. Where the set found has another dimension than the expected one for any
other reason, a warning says so in plain words.
"""

from __future__ import annotations

import os
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # small matrices: one thread is fastest

import numpy as np

from conftest import EXAMPLES, ROOT, TESTS
from mbsl.driver import compile_file, compile_text
from mbsl.numeric import NumericSystem
from mbsl.report import _dimension_disagreement, degeneracy_report

TWO_R = TESTS / "sections" / "two_r_dependent.mbs"
TWO_R_HEAD = "".join(TWO_R.read_text(encoding="utf-8").splitlines(keepends=True)[:9])


def _write(tmp_path: Path, text: str, name: str = "m.mbs") -> str:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return str(path)


def test_two_r_sections_are_dependent_through_the_circle(mbslc):
    code, out, err = mbslc("check", str(TWO_R))
    assert code == 0
    # the count as before, with the sections' actual count, and the corrected value
    assert ("  expected dimension: -1 (nu + ne' - ne - 1 - ns = 2 + 4 - 4 - 1 - 2, ns section "
            "equations); 0 with the dependent section equations counted once (they have "
            "rank 1 on C, not 2: 2 + 4 - 4 - 1 - 1)\n") in out
    assert "  section equations: rank 1 < ns = 2 on C (1 dependent; expected dimension 0, " \
           "not -1)\n" in out
    # what check finds agrees with the corrected value: two isolated points
    assert "singularity set: 2 points found from 60 random starts" in out
    assert ("  the set's dimension observed: 0 at 2 of the 2 points (expected 0, the "
            "dependent section equations counted once; -1 counted with each: they agree)\n"
            ) in out
    assert "  warnings: 1\n" in out
    assert err.count("warning:") == 1
    assert err.startswith(
        f"{TWO_R}:10:9: warning: the section equations are dependent: the 2 of them have "
        "rank 1 on the configuration space C (at the assembled configurations found), so 1 "
        "of them cuts no freedom of its own: section cos(j1) = sqrt(3)/2 and section "
        "sin(j1) = 1/2 (line 10), with equation 3: circle of angle j1: c_j1^2 + s_j1^2 = 1 "
        "(line 5); the expected dimension is 0, not the -1 counted with one freedom per "
        "section equation\n")
    assert f"{TWO_R}:10:9: note: section cos(j1) = sqrt(3)/2 (line 10)\n" in err
    assert f"{TWO_R}:10:30: note: section sin(j1) = 1/2 (line 10)\n" in err
    assert f"{TWO_R}:5:1: note: equation 3: circle of angle j1: c_j1^2 + s_j1^2 = 1 " \
           "(line 5)\n" in err
    assert "the expected and the observed dimensions disagree" not in err
    assert mbslc("check", str(TWO_R)) == (code, out, err)  # deterministic


def test_the_numbers_behind_the_two_r_warning():
    """degeneracy_report still unpacks as (lines, warnings); its .sections holds the
    sections' rank, the dependent ones and the equation of Phi their dependency uses."""
    system = compile_file(str(TWO_R))
    result = degeneracy_report(system)
    text, warns = result
    s = result.sections
    assert (s.count, s.rank, s.dependent, s.expected, s.corrected) == (2, 1, 1, -1, 0)
    eqs = system.equations
    assert [eqs[i].kind for i in s.involved] == ["section", "section"]
    assert [eqs[i].origin.description for i in s.phi] == ["circle of angle j1: c_j1^2 + "
                                                          "s_j1^2 = 1"]
    assert len(warns) == 1 and "section equations are dependent" in warns[0].message


def test_one_section_on_the_angle_is_not_dependent(mbslc, tmp_path):
    """cos(j1) alone cuts one freedom: no warning, no corrected value."""
    path = _write(tmp_path, TWO_R_HEAD + "section cos(j1) = sqrt(3)/2\n")
    code, out, err = mbslc("check", path)
    assert code == 0 and err == ""
    assert "  expected dimension: 0 (nu + ne' - ne - 1 - ns = 2 + 4 - 4 - 1 - 1, ns section " \
           "equations)\n" in out
    assert "section equations: rank" not in out and "dimension observed" not in out
    assert "  warnings: 0\n" in out
    assert degeneracy_report(compile_text(TWO_R_HEAD + "section cos(j1) = sqrt(3)/2\n",
                                          "m.mbs")).sections.dependent == 0


def test_a_section_on_what_an_eq_fixes_cuts_nothing(mbslc, tmp_path):
    path = _write(tmp_path, TWO_R_HEAD + "eq P.y = 0.5\nsection P.y = 0.5\n")
    code, out, err = mbslc("check", path)
    assert code == 0
    assert "  section equations: rank 0 < ns = 1 on C (1 dependent; expected dimension 0, " \
           "not -1)\n" in out
    assert "  warnings: 1\n" in out
    assert err.startswith(
        f"{path}:11:9: warning: the section equation is dependent: it has rank 0 on the "
        "configuration space C (at the assembled configurations found), so it cuts no "
        "freedom: section P.y = 0.5 (line 11), with equation 3: eq P.y = 0.5 (line 10); the "
        "expected dimension is 0, not the -1 counted with one freedom per section "
        "equation\n")


def test_the_same_cut_twice_is_refused_before_check(mbslc, tmp_path):
    """A duplicate the compiler can see (the same equation up to a factor) is an error,
    not a warning of check: `P.x = 1, P.x + 0 = 1`, `platform.z = 1` and
    `2*platform.z = 2`."""
    path = _write(tmp_path, TWO_R_HEAD + "section P.x = 1, P.x + 0 = 1\n")
    code, out, err = mbslc("check", path)
    assert code == 1 and out == ""
    assert "error: this section repeats an earlier one" in err
    gs = (EXAMPLES / "gough_stewart.mbs").read_text(encoding="utf-8")
    path = _write(tmp_path, gs + "\nsection 2*platform.z = 2\n", "gs.mbs")
    code, out, err = mbslc("check", path)
    assert code == 1 and "error: this section repeats an earlier one" in err


def test_gough_stewart_with_a_section_its_other_sections_imply(mbslc, tmp_path):
    """The platform's orientation and height are held (4 section equations); B1's height
    is then fixed too: a fifth section `B1.z = 1 + sin(40 deg)*rp*sin(-pi/3 + tp)` (B1's
    height at that pose) cuts nothing more. The count says 0, the set is still the curve
    of the example (dimension 1)."""
    gs = (EXAMPLES / "gough_stewart.mbs").read_text(encoding="utf-8")
    assert gs.splitlines()[31:33] == ["section platform.orientation = rot(x, 40*deg)",
                                      "section platform.z = 1"]
    path = _write(tmp_path, gs + "section B1.z = 1 + sin(40*deg)*rp*sin(-pi/3 + tp)\n",
                  "gs.mbs")
    code, out, err = mbslc("check", path)
    assert code == 0
    assert ("  expected dimension: 0 (nu + ne' - ne - 1 - ns = 6 + 13 - 13 - 1 - 5, ns "
            "section equations); 1 with the dependent section equations counted once (they "
            "have rank 4 on C, not 5: 6 + 13 - 13 - 1 - 4)\n") in out
    assert "  section equations: rank 4 < ns = 5 on C (1 dependent; expected dimension 1, " \
           "not 0)\n" in out
    assert "(expected 1, the dependent section equations counted once; 0 counted with " \
           "each: they agree)\n" in out
    assert "  warnings: 1\n" in out and err.count("warning:") == 1
    assert err.startswith(
        f"{path}:32:9: warning: the section equations are dependent: the 5 of them have "
        "rank 4 on the configuration space C (at the assembled configurations found), so 1 "
        "of them cuts no freedom of its own: section platform.orientation = rot(x, 40*deg) "
        "(line 32); section platform.z = 1 (line 33); section B1.z = 1 + "
        "sin(40*deg)*rp*sin(-pi/3 + tp) (line 34), with equations 1, 2, 3: rotation of "
        "body platform (line 9); equation 13: position of point B1 (line 16); the expected "
        "dimension is 1, not the 0 counted with one freedom per section equation\n")
    for line in (32, 33, 34):
        assert err.count(f"{path}:{line}:9: note: ") == 1  # one note per statement


def test_the_gough_stewart_example_itself_is_not_dependent(mbslc):
    code, out, err = mbslc("check", str(EXAMPLES / "gough_stewart.mbs"))
    assert code == 0 and err == "" and "  warnings: 0\n" in out
    assert "section equations: rank" not in out and "counted once" not in out


def test_a_section_that_follows_the_set_is_said_in_plain_words(mbslc, tmp_path):
    """|P| = 2 is a whole circle of the 2R arm's singular set (arm stretched): a section
    there does not cut it. The sections are independent on C (no section warning), the
    count says 0, the set found is a curve: check says the two disagree."""
    path = _write(tmp_path, TWO_R_HEAD + "section P.x^2 + P.y^2 = 4\n")
    code, out, err = mbslc("check", path)
    assert code == 0
    assert "section equations: rank" not in out
    n = int(out.split("  singularity set: ", 1)[1].split(" points", 1)[0])
    assert n >= 10
    assert f"  the set's dimension observed: 1 at {n} of the {n} points (expected 0)\n" in out
    assert "  warnings: 1\n" in out and err.count("warning:") == 1
    assert err.startswith(
        f"{path}:9:1: warning: the expected and the observed dimensions disagree: the "
        f"singularity set should have dimension 0, but at {n} of the {n} points found it "
        "has dimension 1 (a curve, e.g. at ")
    assert "so the set is larger than the count says\n" in err
    assert "a section that holds on a whole piece of the set follows it" in err


def test_a_set_expected_empty_with_points_is_said_in_plain_words(mbslc, tmp_path):
    path = _write(tmp_path, TWO_R_HEAD + "section P.x^2 + P.y^2 = 4, P.y = 0\n")
    code, out, err = mbslc("check", path)
    assert code == 0
    assert "  the set's dimension observed: 0 at 2 of the 2 points (expected -1)\n" in out
    assert "the singularity set should be empty (expected dimension -1), but at 2 of the 2 " \
           "points found it has dimension 0 (isolated points, e.g. at " in err


def test_a_set_below_its_expected_dimension_is_said():
    """Every point found of a lower dimension than expected (real points of a larger
    complex set): the same kind of warning, from the observed dimensions alone."""
    system = compile_text(TWO_R_HEAD, "m.mbs")
    num = NumericSystem.from_system(system)
    points = [np.zeros(num.n), np.ones(num.n)]
    lines, warns = _dimension_disagreement(system, num, points, [0, 0], set(), 1, 1)
    assert lines == ["  the set's dimension observed: 0 at 2 of the 2 points (expected 1)"]
    assert len(warns) == 1
    assert warns[0].message.startswith(
        "the expected and the observed dimensions disagree: the singularity set should have "
        "dimension 1, but every one of the 2 points found is on a piece of dimension 0 only")
    assert _dimension_disagreement(system, num, points, [1, 1], set(), 1, 1) == ([], [])


def test_dependent_sections_from_the_command_line_are_named_there(mbslc, tmp_path):
    path = _write(tmp_path, TWO_R_HEAD)
    code, out, err = mbslc("check", path, "--section", "cos(j1) = sqrt(3)/2, sin(j1) = 1/2")
    assert code == 0
    assert "  section equations: rank 1 < ns = 2 on C (1 dependent; expected dimension 0, " \
           "not -1)\n" in out
    assert err.startswith("--section 1:1:1: warning: the section equations are dependent: ")
    assert "section cos(j1) = sqrt(3)/2 and section sin(j1) = 1/2 (--section 1), with " \
           "equation 3: circle of angle j1: c_j1^2 + s_j1^2 = 1 (line 5);" in err


def test_trace_takes_dependent_sections_of_a_large_system(mbslc, tmp_path):
    """Above numeric.LARGE variables trace's walk reuses the LU factors of the square
    [J; t]; with two section equations that cut one freedom (cos and sin of j6 fixed,
    the PUMA twin's 62 variables) J has n rows and the walk must take the corrector's
    steps instead (it stopped on LAPACK's shape check). The curves are those of the
    twin's own single section equation."""
    text = (ROOT / "benchmarks" / "twins" / "puma_arm_eq.mbs").read_text(encoding="utf-8")
    one = "section j1 = 0.3, j2 = 0.5, j4 = 0.2, s6 = sin(0.1)"
    assert one in text
    path = _write(tmp_path, text.replace(one, one.replace("s6 =", "c6 = cos(0.1), s6 =")))
    out_csv = tmp_path / "dep.csv"
    code, out, err = mbslc("trace", path, "--points", "60", "--csv", str(out_csv), "-q")
    assert code == 0, err
    assert "Traceback" not in err and "dimension 1 (curves" in out
    # the expected dimension counts the dependent pair once, as check does: no warning
    assert "expected 1, the dependent section equations counted once" in out
    assert "differs from the expected" not in err
    rows = out_csv.read_text(encoding="utf-8").splitlines()
    head = rows[0].split(",")
    c6, s6 = head.index("c6"), head.index("s6")
    values = np.array([[float(r.split(",")[c6]), float(r.split(",")[s6])] for r in rows[1:]])
    assert len(values) > 100 and np.allclose(values, [np.cos(0.1), np.sin(0.1)], atol=1e-9)


def test_trace_counts_dependent_sections_once_as_check_does(mbslc):
    """The 2R arm's section cos(j1), sin(j1) cuts one freedom: trace observes isolated
    points, expects 0 (not the -1 counted with each equation) and does not warn."""
    code, out, err = mbslc("trace", str(TWO_R), "--points", "40")
    assert code == 0
    assert ("dimension 0 (isolated points; expected 0, the dependent section equations "
            "counted once;") in out
    assert "differs from the expected" not in err
