"""mbslc --section 'EXPR = EXPR': the same as a 'section' statement appended to the file.

Each comparison runs the command twice, in two folders holding a file of the
same name: a/ the file as it is, given --section; b/ the file with the
statements appended. The outputs must be byte-identical except for one thing:
where a generated line names the source line of a section (a cuik comment
"section P.x = 3 (line 17)", the variable a section makes of a quantity),
the flag's version names the flag instead, "(--section 1)": a flag has no
line in the file. _as_flags rewrites exactly those line numbers (the appended
lines, past the file's end) in b's output; everything else must be equal.
"""

from __future__ import annotations

import csv
import io
import re
import sys
from pathlib import Path

import pytest

from conftest import EXAMPLES, ROOT, SOLUTIONS

FAKE = Path(__file__).resolve().parent / "fake_cuik.py"
IMPORT = Path(__file__).resolve().parent / "golden" / "import"


def _pair(tmp_path: Path, source: Path, sections: list[str], strip: bool = False):
    """a/NAME: the file (its own section statements removed if strip), b/NAME: the same with
    'section TEXT' appended for each text. Returns (a, b, the appended line numbers)."""
    text = source.read_text(encoding="utf-8")
    if strip:
        text = "".join(l for l in text.splitlines(True) if not l.startswith("section "))
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir()
    b.mkdir()
    (a / source.name).write_text(text, encoding="utf-8")
    first = text.count("\n") + 1
    appended = text + "".join(f"section {s}\n" for s in sections)
    (b / source.name).write_text(appended, encoding="utf-8")
    return a, b, list(range(first, first + len(sections)))


def _as_flags(text: str, lines: list[int]) -> str:
    """b's output as a's would read: the appended statements' line numbers as their flags."""
    for k, n in enumerate(lines, 1):
        text = text.replace(f"(line {n})", f"(--section {k})")
    return text


def _flags(sections: list[str]) -> list[str]:
    return [arg for s in sections for arg in ("--section", s)]


def _both(mbslc, monkeypatch, a, b, lines, sections, *args):
    """Run mbslc *args in a/ with the flags and in b/ without; (a's, b's as flags) results."""
    monkeypatch.chdir(a)
    got = mbslc(*args, *_flags(sections))
    monkeypatch.chdir(b)
    code, out, err = mbslc(*args)
    return got, (code, _as_flags(out, lines), _as_flags(err, lines))


# ------------------------------------------------------------------ compile

COMPILE_CASES = [
    # a quantity that is already a variable (P is an output)
    ("three_r_joints", ["P.x = 3"], False),
    # a quantity that becomes a variable only because the section names it
    ("three_r_joints", ["link2.x = 3"], False),
    # an orientation and a height in one flag, as the file's two statements were
    ("gough_stewart", ["platform.orientation = rot(x, 40*deg), platform.z = 1"], True),
    # a file of equations, two flags
    ("five_bar", ["y = 2", "x + y = 3"], False),
    # an angle section (its cosine's range halved) on top of the file's own
    ("three_rrr", ["r1 = 0"], False),
]


@pytest.mark.parametrize("target", ["cuik", "mbs"])
@pytest.mark.parametrize("name, sections, strip", COMPILE_CASES)
def test_compile_is_the_file_with_the_statement_appended(mbslc, monkeypatch, tmp_path, name,
                                                         sections, strip, target):
    a, b, lines = _pair(tmp_path, EXAMPLES / f"{name}.mbs", sections, strip)
    flagged, appended = _both(mbslc, monkeypatch, a, b, lines, sections, f"{name}.mbs",
                              "--target", target)
    assert flagged[0] == 0, flagged[2]
    assert flagged == appended
    if target == "cuik":
        for k in range(1, len(sections) + 1):
            assert f"(--section {k})" in flagged[1]  # the flags are there, and say so


def test_the_flag_changes_the_output(mbslc, monkeypatch, tmp_path):
    """The comparison above is not vacuous: the flag adds the cut and lowers the dimension."""
    monkeypatch.chdir(EXAMPLES)
    _, plain, _ = mbslc("three_r_joints.mbs")
    code, cut, _ = mbslc("three_r_joints.mbs", "--section", "P.x = 3")
    assert code == 0
    assert "24 equations in 25 variables; expected solution dimension 1" in plain
    assert "25 equations in 25 variables; expected solution dimension 0" in cut
    assert cut.endswith("% ---- sections: cut the singularity set (not part of Phi, no "
                        "multiplier)\n% section P.x = 3 (--section 1)\nP_x - 3 = 0;\n")


@pytest.mark.parametrize("flag, statement", [
    ("platform.z = 1.2", "section platform.z = 1\n"),
    ("2*platform.z = 2.4", "section platform.z = 1\n"),
    ("platform.orientation = rot(y, 10*deg)", "section platform.orientation = rot(x, 40*deg)\n"),
])
def test_a_flag_replaces_the_files_section_on_its_quantity(mbslc, monkeypatch, tmp_path, flag,
                                                            statement):
    """A flag that cuts what a section of the file already cuts replaces that section, with a
    note naming both: the system is the file with its statement removed and the flag's
    appended (before, the two cuts together left nothing, or the second hold was refused)."""
    source = (EXAMPLES / "gough_stewart.mbs").read_text(encoding="utf-8")
    assert statement in source
    line = source[:source.index(statement)].count("\n") + 1
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir()
    b.mkdir()
    (a / "gough_stewart.mbs").write_text(source, encoding="utf-8")
    # b: the statement blanked (line numbers kept), the flag's text appended
    appended = source.replace(statement, "\n") + f"section {flag}\n"
    (b / "gough_stewart.mbs").write_text(appended, encoding="utf-8")
    last = appended.count("\n")
    monkeypatch.chdir(a)
    code, out, err = mbslc("gough_stewart.mbs", "--section", flag)
    assert code == 0, err
    assert err.startswith("--section 1:1:1: note: this replaces the file's ")
    assert f"gough_stewart.mbs:{line}:9: note: the file's section is here" in err
    monkeypatch.chdir(b)
    code_b, out_b, err_b = mbslc("gough_stewart.mbs")
    assert (code_b, err_b) == (0, "")
    assert out == _as_flags(out_b, [last])
    assert out.count("% section ") == 2  # the other section of the file stays


# -------------------------------------------------------------------- check

@pytest.mark.parametrize("name, sections, strip", [
    ("three_r_joints", ["link2.x = 3"], False),
    ("gough_stewart", ["platform.orientation = rot(x, 40*deg)", "platform.z = 1"], True),
])
def test_check_is_the_file_with_the_statement_appended(mbslc, monkeypatch, tmp_path, name,
                                                       sections, strip):
    a, b, lines = _pair(tmp_path, EXAMPLES / f"{name}.mbs", sections, strip)
    flagged, appended = _both(mbslc, monkeypatch, a, b, lines, sections, "check", f"{name}.mbs")
    assert flagged[0] == 0, flagged[2]
    assert flagged == appended


def test_check_counts_the_flags_sections(mbslc, monkeypatch, tmp_path):
    """One equation per scalar section, three for an orientation; the formula says so."""
    monkeypatch.chdir(EXAMPLES)
    code, out, err = mbslc("check", "elbow_arm.mbs", "--section", "P.x = 0.5")
    assert code == 0, err
    assert "(3 kinematic, 3 circle, 6 rank, 1 norm, 2 section)" in out
    assert ("expected dimension: 0 (nu + ne' - ne - 1 - ns = 3 + 6 - 6 - 1 - 2, ns section "
            "equations)") in out
    a, _, _ = _pair(tmp_path, EXAMPLES / "gough_stewart.mbs", [], strip=True)
    monkeypatch.chdir(a)
    code, out, err = mbslc("check", "gough_stewart.mbs", "--section",
                           "platform.orientation = rot(x, 40*deg)")
    assert code == 0, err
    assert "(12 kinematic, 12 rank, 1 norm, 3 section)" in out
    assert ("expected dimension: 2 (nu + ne' - ne - 1 - ns = 6 + 12 - 12 - 1 - 3, ns section "
            "equations)") in out


# -------------------------------------------------------------------- trace

def _summary(out: str) -> str:
    return re.sub(r", \d+\.\d s;", ", T s;", out)


def test_trace_gives_the_points_of_the_appended_statement(mbslc, monkeypatch, tmp_path):
    sections = ["y = 2"]
    a, b, lines = _pair(tmp_path, EXAMPLES / "five_bar.mbs", sections)
    args = ("trace", "five_bar.mbs", "--points", "30", "--seed", "3", "-q", "--csv", "p.csv")
    (code, out, err), (code_b, out_b, err_b) = _both(mbslc, monkeypatch, a, b, lines, sections,
                                                     *args)
    assert code == code_b == 0, err
    assert (_summary(out), err) == (_summary(out_b), err_b)
    points = (a / "p.csv").read_text()
    assert points == (b / "p.csv").read_text()
    rows = list(csv.DictReader(io.StringIO(points)))
    assert rows and all(float(r["y"]) == pytest.approx(2, abs=1e-9) for r in rows)


# --------------------------------------------------------------------- draw

def test_draw_at_a_traced_row_is_the_appended_statements(mbslc, monkeypatch, tmp_path):
    """The section makes link2.x a variable: draw --at needs the flag to read the CSV trace
    wrote with it, and then draws what the appended statement draws."""
    sections = ["link2.x = 3"]
    a, b, lines = _pair(tmp_path, EXAMPLES / "three_r_joints.mbs", sections)
    monkeypatch.chdir(a)
    code, _, err = mbslc("trace", "three_r_joints.mbs", "--section", sections[0], "--points",
                         "20", "-q", "--csv", str(tmp_path / "p.csv"))
    assert code == 0, err
    args = ("draw", "three_r_joints.mbs", "--at", str(tmp_path / "p.csv"), "--row", "1",
            "-o", "m.svg")
    flagged, appended = _both(mbslc, monkeypatch, a, b, lines, sections, *args)
    assert flagged[0] == 0, flagged[2]
    assert flagged == appended
    assert (a / "m.svg").read_bytes() == (b / "m.svg").read_bytes()
    monkeypatch.chdir(a)  # and a CSV traced without the flag lacks the section's variable
    code, _, err = mbslc("trace", "three_r_joints.mbs", "--points", "5", "-q", "--csv",
                         str(tmp_path / "plain.csv"))
    code, _, err = mbslc("draw", "three_r_joints.mbs", "--at", str(tmp_path / "plain.csv"),
                         "--section", sections[0])
    assert code == 1 and "the CSV has no column for link2_x" in err and "--section)" in err


# -------------------------------------------------------------------- solve

@pytest.fixture
def stand_in(tmp_path, monkeypatch):
    """tests/fake_cuik.py as the cuik binary, replaying the real five_bar.sol."""
    exe = tmp_path / "bin" / "cuik-stand-in"
    exe.parent.mkdir()
    exe.write_text(f"#!/bin/sh\nexec '{sys.executable}' '{FAKE}' \"$@\"\n")
    exe.chmod(0o755)
    monkeypatch.setenv("FAKE_CUIK_REPLAY", str(SOLUTIONS / "five_bar.sol"))
    return exe


def test_solve_runs_cuik_on_the_appended_statements_system(mbslc, monkeypatch, tmp_path,
                                                          stand_in):
    sections = ["y = 2"]
    a, b, lines = _pair(tmp_path, EXAMPLES / "five_bar.mbs", sections)
    args = ("solve", "five_bar.mbs", "--cuik", str(stand_in), "--keep", "kept", "-q")
    (code, out, err), (code_b, out_b, err_b) = _both(mbslc, monkeypatch, a, b, lines, sections,
                                                     *args)
    assert code == code_b == 0, err
    time = re.compile(r"finished in \d+\.\d s")
    assert (time.sub("T", out), err) == (time.sub("T", out_b), err_b)
    ran = (a / "kept" / "five_bar.cuik").read_text()
    assert ran == _as_flags((b / "kept" / "five_bar.cuik").read_text(), lines)
    assert "% section y = 2 (--section 1)\ny - 2 = 0;\n" in ran


# ----------------------------------------------------------------- .cuik input

def test_a_cuik_system_gets_the_section_after_its_rank_conditions(mbslc, monkeypatch):
    monkeypatch.chdir(IMPORT)
    code, plain, err = mbslc("three_r_phi.cuik", "--wrt", "x,y")
    assert code == 0, err
    code, cut, err = mbslc("three_r_phi.cuik", "--wrt", "x,y", "--section", "x = 2*l3")
    assert code == 0, err
    # the whole difference: the counts in the header, and the section last
    expected = plain.replace("24 equations in 25 variables; expected solution dimension 1",
                             "25 equations in 25 variables; expected solution dimension 0")
    expected += ("% ---- sections: cut the singularity set (not part of Phi, no multiplier)\n"
                 "% section x = 2*l3 (--section 1)\nx - 2*l3 = 0;\n")
    assert expected != plain and cut == expected
    code, out, _ = mbslc("check", "three_r_phi.cuik", "--wrt", "x,y", "--section", "x = 2*l3")
    assert "expected dimension: 0 (nu + ne' - ne - 1 - ns = 2 + 11 - 11 - 1 - 1" in out


def test_trace_of_a_cuik_system_with_a_section(mbslc, monkeypatch, tmp_path):
    monkeypatch.chdir(IMPORT)
    points = tmp_path / "p.csv"
    code, out, err = mbslc("trace", "three_r_phi.cuik", "--wrt", "x,y", "--section",
                           "x = 2*l3", "--points", "30", "-q", "--csv", str(points))
    assert code == 0, err
    rows = list(csv.DictReader(io.StringIO(points.read_text())))
    assert rows and all(float(r["x"]) == pytest.approx(2, abs=1e-9) for r in rows)
    assert "dimension 0" in out


# ------------------------------------------------------------------- errors

ERRORS = [
    # a missing '='
    ("three_r_joints.mbs", ["P.x"], """\
--section 1:1:4: error: '=' is missing: a section is an equation, EXPR = EXPR, as 'P.z = 0.5'
    1 | P.x
      |    ^
"""),
    # ... in the second equation of a flag
    ("three_r_joints.mbs", ["P.x = 3, P.y"], """\
--section 1:1:13: error: '=' is missing: a section is an equation, EXPR = EXPR, as 'P.z = 0.5'
    1 | P.x = 3, P.y
      |             ^
"""),
    # a syntax error, in the second flag: the index says which
    ("three_r_joints.mbs", ["P.x = 3", "P.y = (1 +"], """\
--section 2:1:11: error: unexpected end of the --section text after '+'; expected an expression
    1 | P.y = (1 +
      |           ^
"""),
    ("three_r_joints.mbs", ["P.x = 3; P.y = 1"], """\
--section 1:1:8: error: unexpected ';'; expected ',' or end of the --section text
    1 | P.x = 3; P.y = 1
      |        ^
"""),
    # the statement's keyword, written into the flag
    ("three_r_joints.mbs", ["section P.x = 3"], """\
--section 1:1:1: error: --section takes what follows the keyword: write --section 'P.z = 0.5' \
for 'section P.z = 0.5'
    1 | section P.x = 3
      | ^~~~~~~
"""),
    # a statement of another kind, and nothing at all
    ("three_r_joints.mbs", ["eq P.x = 3"], """\
--section 1:1:1: error: 'eq' is a keyword: --section takes the equations of a section, \
EXPR = EXPR, not a statement
    1 | eq P.x = 3
      | ^~
"""),
    ("three_r_joints.mbs", [" "], """\
--section 1:1:1: error: the --section text is empty: write an equation, as 'P.z = 0.5'
    1 |  
      | ^
"""),
    # undeclared names, with the hints the file path gives
    ("three_r_joints.mbs", ["Pp.x = 3"], """\
--section 1:1:1: error: 'Pp.x' names no quantity: 'Pp' is not a declared point or body; did \
you mean 'P.x'?
    1 | Pp.x = 3
      | ^~~~
"""),
    ("five_bar.mbs", ["yy = 2"], """\
--section 1:1:1: error: undeclared name 'yy'; did you mean 'y'?
    1 | yy = 2
      | ^~
"""),
    # a constant-only section
    ("five_bar.mbs", ["d = 2*a"], """\
--section 1:1:1: error: this section has no variables: both sides are constant
    1 | d = 2*a
      | ^~~~~~~
"""),
    # a section an earlier flag gives (up to a factor; one that repeats the file's own
    # replaces it: test_a_flag_replaces_the_files_section_on_its_quantity)
    ("elbow_arm.mbs", ["P.z = 0.7", "2*P.z = 1.4"], """\
--section 2:1:1: error: this section repeats an earlier one (the same equation up to a factor): \
the same cut twice would lower the expected dimension once too often; give it once
    1 | 2*P.z = 1.4
      | ^~~~~~~~~~~
--section 1:1:1: note: the earlier section is here
    1 | P.z = 0.7
      | ^~~~~~~~~
"""),
    # a section given twice
    ("three_r_joints.mbs", ["P.x = 3", "P.x = 3"], """\
--section 2:1:1: error: this section repeats an earlier one (the same equation up to a factor): \
the same cut twice would lower the expected dimension once too often; give it once
    1 | P.x = 3
      | ^~~~~~~
--section 1:1:1: note: the earlier section is here
    1 | P.x = 3
      | ^~~~~~~
"""),
    # an orientation in a planar mechanism
    ("three_rrr.mbs", ["platform.orientation = rot(z, 30*deg)"], """\
--section 1:1:1: error: '.orientation' in a planar mechanism: a planar body's orientation is \
its angle, platform.angle
    1 | platform.orientation = rot(z, 30*deg)
      | ^~~~~~~~~~~~~~~~~~~~
"""),
    # a second hold of an orientation: two flags (a flag replaces the file's own hold)
    ("gough_stewart.mbs", ["platform.orientation = rot(y, 10*deg)",
                           "platform.orientation = rot(x, 5*deg)"], """\
--section 2:1:1: error: the orientation of body 'platform' is held a second time: one \
orientation section per body
    1 | platform.orientation = rot(x, 5*deg)
      | ^~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~
--section 1:1:1: note: it is held here
    1 | platform.orientation = rot(y, 10*deg)
      | ^~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~
"""),
    # one quantity cut at two values: nothing is left
    ("gough_stewart.mbs", ["platform.z = 0.9", "2*platform.z = 2.2"], """\
--section 2:1:1: error: this section holds '2*platform.z' a second time, at another value: no \
configuration is on both cuts; give one
    1 | 2*platform.z = 2.2
      | ^~~~~~~~~~~~~~~~~~
--section 1:1:1: note: the earlier section is here
    1 | platform.z = 0.9
      | ^~~~~~~~~~~~~~~~
"""),
    # an orientation in a file of equations
    ("five_bar.mbs", ["B.orientation = identity"], """\
--section 1:1:17: error: an orientation section holds a body of a spatial mechanism; there are \
no bodies here
    1 | B.orientation = identity
      |                 ^~~~~~~~
"""),
]


@pytest.mark.parametrize("name, sections, expected", ERRORS,
                         ids=[f"{n}:{'|'.join(s)}" for n, s, _ in ERRORS])
def test_errors_are_located_in_the_flag(mbslc, monkeypatch, name, sections, expected):
    monkeypatch.chdir(EXAMPLES)
    assert mbslc(name, *_flags(sections)) == (1, "", expected)


def test_every_command_reports_the_error_alike(mbslc, monkeypatch, tmp_path):
    """check, trace, draw and solve compile as the compiler does: same error, exit 1, nothing
    written (solve's binary is never run: the error comes first)."""
    never = tmp_path / "never-run"
    never.write_text("#!/bin/sh\nexit 99\n")
    never.chmod(0o755)
    monkeypatch.chdir(EXAMPLES)
    flags = ("--section", "P.x = 3", "--section", "Px = 1")
    expected = """\
--section 2:1:1: error: undeclared name 'Px'; did you mean 'P_x'?
    1 | Px = 1
      | ^~
"""
    picture = str(tmp_path / "p.png")
    for command in ([], ["check"], ["trace", "-o", picture], ["draw", "-o", picture],
                    ["solve", "--cuik", str(never), "-o", picture]):
        args = command[:1] + ["three_r_joints.mbs"] + command[1:]
        assert mbslc(*args, *flags) == (1, "", expected), command
    assert not Path(picture).exists()


def test_a_cuik_system_refuses_unknown_names(mbslc, monkeypatch):
    monkeypatch.chdir(IMPORT)
    assert mbslc("three_r_phi.cuik", "--section", "x = l33") == (1, "", """\
--section 1:1:5: error: undeclared name 'l33'; did you mean 'l3'?
    1 | x = l33
      |     ^~~
""")
    assert mbslc("three_r_phi.cuik", "--section", "l1 = 4") == (1, "", """\
--section 1:1:1: error: this section has no variables: both sides are constant
    1 | l1 = 4
      | ^~~~~~
""")


def test_the_files_syntax_errors_come_first(mbslc, tmp_path, monkeypatch):
    """The file is parsed before the flags, and both before any name is resolved."""
    (tmp_path / "bad.mbs").write_text("var x in [0, 1]\neq x = = 1\n")
    (tmp_path / "worse.mbs").write_text("var x in [0, 1]\neq x = y\n")
    monkeypatch.chdir(tmp_path)
    code, out, err = mbslc("bad.mbs", "--section", "P.x")
    assert (code, out) == (1, "") and err.startswith("bad.mbs:2:8: error: unexpected '='")
    code, out, err = mbslc("worse.mbs", "--section", "P.x")
    assert (code, out) == (1, "") and err.startswith("--section 1:1:4: error: '=' is missing")


@pytest.mark.parametrize("name, sections, expected",
                         [e for e in ERRORS if "--section" not in e[2].split("error: ")[1]
                          and "'=' is missing" not in e[2]])
def test_the_file_says_the_same(mbslc, monkeypatch, tmp_path, name, sections, expected):
    """What the flag is refused for, the appended statement is refused for, in the same words
    (the location aside: there the statement's line, after 'section ')."""
    text = (EXAMPLES / name).read_text(encoding="utf-8")
    text += "".join(f"section {s}\n" for s in sections)
    (tmp_path / name).write_text(text, encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    code, out, err = mbslc(name)
    assert (code, out) == (1, "")
    assert err.split("\n")[0].split(": error: ")[1] == expected.split("\n")[0].split(": error: ")[1]


def test_the_flag_is_documented():
    from mbsl.cli import check_parser, compile_parser, draw_parser, solve_parser, trace_parser
    for parser in (compile_parser, check_parser, trace_parser, draw_parser, solve_parser):
        assert "--section 'EXPR = EXPR'" in parser().format_help()
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert "mbslc trace examples/elbow_arm.mbs --section 'P.x = 0.5' -o elbow.png" in readme


def test_other_targets_name_the_flag(mbslc, monkeypatch):
    """The LaTeX report says where a section came from (no line of the file), and the MBSL
    translation of a .cuik system keeps a section a 'section' (an 'eq' would be
    differentiated once the translation gets a 'singular wrt')."""
    monkeypatch.chdir(EXAMPLES)
    code, tex, err = mbslc("elbow_arm.mbs", "--section", "P.x = 0.5", "--target", "latex")
    assert code == 0, err
    assert r"\texttt{section P.x = 0.5}, given as \texttt{--section 1}:" in tex
    assert r"\texttt{section P.z = 0.5}, line 16:" in tex
    monkeypatch.chdir(IMPORT)
    code, mbs, err = mbslc("three_r_phi.cuik", "--section", "x = 2*l3", "--target", "mbs")
    assert code == 0, err
    assert mbs.endswith("\n# section x = 2*l3\nsection x - 2*l3 = 0\n")


def test_a_section_outside_the_angles_limit_is_refused(mbslc):
    """An angle held outside its own limit leaves nothing to trace: refused, naming both
    (modulo 2 pi: j1 = 2*pi is j1 = 0, inside)."""
    src = str(EXAMPLES / "three_r_joints.mbs")
    code, out, err = mbslc("check", src, "--section", "j1 = 1.5")
    assert code == 1
    assert err == (
        "--section 1:1:1: error: this section holds 'j1' at 1.5, outside its limit "
        "[-1.0472, 1.0472]: the section of the singular set is empty\n"
        "    1 | j1 = 1.5\n"
        "      | ^~~~~~~~\n"
        f"{src}:16:1: note: the limit is here\n"
        "   16 | limit j1 in [-pi/3, pi/3]\n"
        "      | ^~~~~~~~~~~~~~~~~~~~~~~~~\n")
    code, out, err = mbslc("check", src, "--section", "j1 = 2*pi")
    assert code == 0, err


def test_a_urdf_limit_is_named_in_the_urdf(mbslc):
    urdf = str(ROOT / "tests" / "urdf" / "so100.urdf")
    code, out, err = mbslc("check", urdf, "--tip", "gripper", "--section", "elbow_flex = 1")
    assert code == 1
    assert f"{urdf}:226:5: note: the limit is here\n" in err
    assert "  226 |     <limit lower=\"-3.14158\" upper=\"0\"" in err
