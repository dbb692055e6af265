"""The .sol front end (mbsl/frontend/sol.py) and mbslc sol.

The fixtures are real solution files written by the real CUIK solver
(tests/cuik-solutions; CuikSuite's own Welding0D.sol too where ../shared
has it), plus two broken ones of
our own in tests/sol: truncated.sol (slider_crank.sol cut inside box 4, as
an interrupted run leaves it) and garbled.sol (a ';' for the ',' between
the bounds of one interval).
"""

from __future__ import annotations

import random
import re
from pathlib import Path

import pytest

from conftest import SHARED, SOLUTIONS
from mbsl.errors import MbslError
from mbsl.frontend.sol import parse, read_file

HERE = Path(__file__).resolve().parent
BROKEN = HERE / "sol"


def _fixtures():
    # CuikSuite's own example, solved by us: in the shared folder only (a CuikSuite
    # checkout's Welding0D.sol was written by another version, beside another .param)
    welding = SHARED / "cuik-solutions" / "Welding0D.sol"
    return sorted(SOLUTIONS.glob("*.sol")) + ([welding] if welding.exists() else [])


def _text(name="slider_crank"):
    return (SOLUTIONS / f"{name}.sol").read_text()


def _error(text: str, partial: bool = False) -> MbslError:
    with pytest.raises(MbslError) as info:
        parse(text, "t.sol", partial)
    return info.value


# ------------------------------------------------------------- the fixtures
@pytest.mark.parametrize("path", _fixtures(), ids=lambda p: p.stem)
def test_every_fixture_reads_back_with_its_box_count(path):
    sol, text = read_file(str(path))
    # the count the statistics report, and the boxes as a plain regex sees them
    reported = int(re.search(r"N solution boxes:\s*(\d+)", text).group(1))
    assert sol.complete and sol.statistics.solution_boxes == reported
    assert len(sol.boxes) == reported == len(re.findall(r"\(err:", text))
    assert [b.number for b in sol.boxes] == list(range(1, reported + 1))
    n = int(re.search(r"\{\s*(\d+)", text).group(1))
    assert len(sol.names) == n and all(len(b.lo) == len(b.hi) == n for b in sol.boxes)
    assert all(lo <= hi for b in sol.boxes for lo, hi in zip(b.lo, b.hi))
    # SIGMA as the .param beside it says, and the system as echoed
    param = path.with_suffix(".param").read_text()
    sigma = float(re.search(r"^SIGMA\s*=\s*(\S+)", param, re.MULTILINE).group(1))
    assert sol.sigma == sigma
    assert sol.system_file == path.stem + ".cuik" and "[SYSTEM VARS]" in sol.system_text
    assert sol.statistics.errors == 0 and sol.statistics.user_time > 0
    st = sol.statistics
    assert st.processed_boxes == st.solution_boxes + st.empty_boxes + st.bisected_boxes


def test_three_r_values():
    sol, _ = read_file(str(SOLUTIONS / "three_r.sol"))
    assert sol.names[:4] == ("x", "y", "c1", "s1") and len(sol.names) == 25
    last = sol.boxes[-1]
    assert last.number == 1179 and last.err == 0.00096576 and last.time == 22.85
    assert (last.lo[0], last.hi[0]) == (4.94675847741, 5.10288162069)
    assert last.line == 1469
    st = sol.statistics
    assert (st.processed_boxes, st.empty_boxes, st.bisected_boxes) == (3289, 466, 1644)
    assert sol.seed == 1797315033 and sol.parameters["EPSILON"] == "1e-06"
    assert sol.flags["SIMPLEX ENGINE"] == "clp"


def test_a_box_may_span_lines():
    text = _text()
    one = parse(text, "a.sol")
    # every interval on a line of its own, the box header split too
    spread = re.sub(r"\] ", "]\n      ", text).replace("):{ 9", "):{\n 9")
    two = parse(spread, "b.sol")
    assert [(b.number, b.lo, b.hi, b.err) for b in one.boxes] == \
        [(b.number, b.lo, b.hi, b.err) for b in two.boxes]
    assert two.boxes[1].line > one.boxes[1].line


def test_cuiks_box_marks_are_read():
    """CUIK writes ' E' before a box it kept after a numerical error in its reduction
    (cuiksystem.c: ERROR_IN_PROCESS; a real planar Stewart run had 'E 1806 (err:...') and
    ' <S> ' before the '{' of a box proved to hold a solution: both are read, as marks."""
    text = _text()
    plain = parse(text, "a.sol")
    marked = re.sub(r"^(\s*)2 \(err", r"\1 E   2 (err", text, count=1, flags=re.MULTILINE)
    marked = re.sub(r"^(\s*3 \(err:[^)]*\)):", r"\1: <S> ", marked, count=1, flags=re.MULTILINE)
    assert marked.count(" E ") == text.count(" E ") + 1 and "<S>" in marked
    sol = parse(marked, "b.sol")
    assert [(b.number, b.lo, b.hi, b.err) for b in sol.boxes] == \
        [(b.number, b.lo, b.hi, b.err) for b in plain.boxes]
    assert [b.number for b in sol.boxes if b.error] == [2]
    assert [b.number for b in sol.boxes if b.proven] == [3]
    assert not any(b.error or b.proven for b in plain.boxes)
    # a name that starts with E is still a name, not a mark
    assert _error(re.sub(r"^(\s*)2 \(err", r"\1Ex 2 (err", text, count=1,
                         flags=re.MULTILINE)).span.line == plain.boxes[1].line


# ------------------------------------------------------------ broken files
def test_truncated_fixture_is_a_located_error(mbslc):
    code, out, err = mbslc("sol", str(BROKEN / "truncated.sol"))
    assert code == 1 and out == "" and "Traceback" not in err
    lines = err.splitlines()
    assert lines[0] == (f"{BROKEN / 'truncated.sol'}:185:170: error: the file ends inside box 4: "
                        "truncated (an interrupted run?)")
    assert lines[1].startswith("  185 |    4 (err:") and lines[2].endswith("^")
    assert "mbslc sol --partial" in err


def test_truncated_fixture_with_partial(mbslc, tmp_path):
    csv = tmp_path / "b.csv"
    code, out, err = mbslc("sol", "--partial", str(BROKEN / "truncated.sol"), "--csv", str(csv))
    assert code == 0, err
    assert "3 solution boxes" in out and "partial" in out
    assert [r.split(",")[0] for r in csv.read_text().splitlines()[1:]] == ["1", "2", "3"]


def test_garbled_fixture_is_a_located_error(mbslc):
    code, out, err = mbslc("sol", str(BROKEN / "garbled.sol"))
    assert code == 1 and "Traceback" not in err
    lines = err.splitlines()
    assert lines[0] == (f"{BROKEN / 'garbled.sol'}:183:122: error: expected ',' between the "
                        "bounds of 'x', found ';'")
    assert lines[2].index("^") == lines[1].index(";")


@pytest.mark.parametrize("change, message, line", [
    # a box removed: the statistics disagree (located at their count)
    (lambda t: re.sub(r"\n   5 \(err:[^\n]*", "", t),
     "the statistics report 5 solution boxes, but the file holds 4", 198),
    (lambda t: t.replace("):{ 9", "):{ 8", 1), "box 1 says it has 8 variables but lists 9", 182),
    (lambda t: t.replace("} \n   3 (err", "}\n   3 (err").replace(
        "3 (err:1.69276e-06 tm:0.02):{ 9  c[", "3 (err:1.69276e-06 tm:0.02):{ 9  cc["),
     "box 3 has 'cc' where the first box has 'c'", 184),
    (lambda t: t.replace("x[2.49999999995,2.50000000034]", "x[2.50000000034,2.49999999995]", 1),
     "the interval of 'x' is empty", 182),
    (lambda t: t.replace("x[2.49999999995,", "x[2.49999999995x,", 1),
     "expected the lower bound of 'x', found '2.49999999995x'", 182),
    (lambda t: t.replace("   4 (err", "   4 err", 1), "expected ':' after the box header", 185),
    (lambda t: t.replace("   SIGMA = 0.05", "   SIGMA = fine", 1),
     "SIGMA must be a positive number, found 'fine'", 20),
    (lambda t: t.replace("   SIGMA = 0.05", "   SIGMA 0.05", 1),
     "expected a parameter, NAME = VALUE", 20),
    (lambda t: t.replace("N solution boxes:      5", "N solution boxes:      many", 1),
     "expected a count after 'N solution boxes:'", 199),
    (lambda t: t[:t.index("END OF THE SOLUTION FILE")], "before 'END OF THE SOLUTION FILE'", None),
])
def test_broken_files(change, message, line):
    err = _error(change(_text()))
    assert message in err.message
    if line is not None:
        assert err.span.line == line, err.span


def test_not_a_solution_file():
    cuik = (SOLUTIONS / "slider_crank.cuik").read_text()
    assert "CUIK input file" in _error(cuik).message
    assert "empty" in _error("").message
    assert "before its solutions" in _error("Random seed: 4\n% PARAMETERS:\n").message


def test_cuts_and_mutations_raise_only_located_errors():
    # any prefix of a real file, and random one-character changes: a SolutionFile or an
    # MbslError with a span inside the file, never another exception
    text = _text()
    rng = random.Random(7)
    cuts = sorted(rng.sample(range(len(text)), 150))
    for k in cuts:
        try:
            sol = parse(text[:k], "t.sol", partial=rng.random() < 0.5)
            assert not sol.complete or k >= text.index("END OF")
        except MbslError as exc:
            assert exc.span is None or 1 <= exc.span.line <= text[:k].count("\n") + 1
    start = text.index("SOLUTIONS")
    for _ in range(150):
        k = rng.randrange(start, len(text))
        mutated = text[:k] + rng.choice("[],{}:(x 9.-e\n") + text[k + 1:]
        try:
            parse(mutated, "t.sol")
        except MbslError:
            pass


# ------------------------------------------------------------------- CLI
def test_cli_sol_picture_csv_summary(mbslc, tmp_path):
    path = SOLUTIONS / "three_r.sol"
    png, csv = tmp_path / "b.png", tmp_path / "b.csv"
    code, out, err = mbslc("sol", str(path), "-o", str(png), "--csv", str(csv))
    assert code == 0, err
    assert out == ("three_r: 1179 solution boxes in 25 variables (SIGMA 0.2); 3289 processed, "
                   f"466 empty, 1644 bisected, 0 errors, 22.85 s CUIK user time; wrote {png}; "
                   f"wrote {csv}\n")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rows = csv.read_text().splitlines()
    head = rows[0].split(",")
    assert head[:6] == ["box", "err", "time", "x.lo", "x.hi", "x.mid"] and len(head) == 3 + 3 * 25
    assert len(rows) == 1 + 1179
    last = dict(zip(head, rows[-1].split(",")))
    assert float(last["x.lo"]) == 4.94675847741 and float(last["x.hi"]) == 5.10288162069
    assert float(last["x.mid"]) == pytest.approx((4.94675847741 + 5.10288162069) / 2, abs=0)
    assert not list(tmp_path.glob(".mbslc-*"))  # no temporary file left


def test_cli_sol_svg_is_reproducible_and_plot_chooses_axes(mbslc, tmp_path):
    path = str(SOLUTIONS / "five_bar.sol")
    a, b = tmp_path / "a.svg", tmp_path / "b.svg"
    assert mbslc("sol", path, "--plot", "c1,s1", "-o", str(a))[0] == 0
    assert mbslc("sol", path, "--plot", "c1,s1", "-o", str(b))[0] == 0
    assert a.read_bytes() == b.read_bytes() and b"<svg" in a.read_bytes()
    assert b">c1<" in a.read_bytes() or b"c1" in a.read_bytes()


def test_cli_sol_errors(mbslc, tmp_path):
    path = str(SOLUTIONS / "five_bar.sol")
    code, _, err = mbslc("sol", path, "--plot", "x,q", "-o", str(tmp_path / "p.png"))
    assert code == 1 and "'q' is not a variable of the boxes" in err
    assert not (tmp_path / "p.png").exists()
    code, _, err = mbslc("sol", path, "-o", str(tmp_path / "p.jpg"))
    assert code == 1 and "picture format" in err
    code, _, err = mbslc("sol", str(tmp_path / "missing.sol"))
    assert code == 2 and "no such file" in err


def test_an_inconsistent_system_is_no_solution(mbslc):
    # tests/sol/slider_crank_joints_at_stroke_hi.*: the slider-crank's face system at its
    # stroke's upper bound 4.5 (mbslc --faces), beyond the crank and rod's reach r + L = 4;
    # the real CUIK's simplification found it inconsistent and wrote no box, no statistics
    sol, _ = read_file(str(BROKEN / "slider_crank_joints_at_stroke_hi.sol"))
    assert sol.inconsistent and sol.complete and sol.boxes == ()
    assert sol.statistics.solution_boxes == 0 and sol.statistics.user_time is None
    assert sol.sigma == 0.05
    code, out, _ = mbslc("sol", str(BROKEN / "slider_crank_joints_at_stroke_hi.sol"))
    assert code == 0 and "no solution: CUIK found the system inconsistent" in out
    # anything between the solutions line and the end banner is an error, located
    text = (BROKEN / "slider_crank_joints_at_stroke_hi.sol").read_text()
    broken = text.replace("END OF THE SOLUTION FILE", "1 (err:0 tm:0):{ 1 s[4.5,4.5] }\n"
                          "END OF THE SOLUTION FILE")
    err = _error(broken)
    assert "inconsistent" in err.diagnostic.message and err.diagnostic.span.line > 100
