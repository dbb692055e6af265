"""Reproducers of the defects a fuzzing campaign found (issue 17, part 4).

Every one ran the CLI in-process: a defect was a traceback, a silently wrong result or a
message that misleads; each test asserts the exit status (0, 1 for an error in the input,
2 for a usage error), that no traceback is printed and what the message says.
"""

from __future__ import annotations

import math
import os
import stat
import threading
from pathlib import Path

import pytest

from conftest import EXAMPLES

@pytest.fixture
def in_tmp(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    return tmp_path


THREE_R = (EXAMPLES / "three_r_joints.mbs").read_text(encoding="utf-8")


def no_traceback(out: str, err: str) -> None:
    assert "Traceback" not in out + err


def located(err: str, file: str) -> None:
    """The first line is FILE:LINE:COL: error: ..., then the source line and a caret."""
    lines = err.splitlines()
    head = lines[0].split(":")
    assert head[0] == file and head[1].isdigit() and head[2].isdigit(), err
    assert lines[0].split(":", 3)[3].startswith(" error: "), err
    assert "^" in lines[2], err


# ---------------------------------------------------------------------- tracebacks

@pytest.mark.parametrize("command", [(), ("check",)])
def test_a_coordinate_of_1e300_is_an_error_not_an_overflow(command, mbslc, in_tmp):
    Path("m.mbs").write_text(THREE_R.replace("link1(l1, 0) -- link2", "link1(1e300, 0) -- link2"))
    code, out, err = mbslc(*command, "m.mbs")
    no_traceback(out, err)
    assert code == 1
    located(err, "m.mbs")
    assert "too large" in err


def test_fmt_on_a_file_with_two_byte_order_marks(mbslc, in_tmp):
    Path("m.mbs").write_bytes(b"\xef\xbb\xbf\xef\xbb\xbfvar x in [0, 1]\neq x = 0.5\n")
    code, out, err = mbslc("fmt", "m.mbs")
    no_traceback(out, err)
    assert code == 1
    assert err.startswith("m.mbs:1:1: error: unexpected character U+FEFF"), err


def _trace_csv(mbslc, name="m.mbs") -> list[list[str]]:
    import csv
    Path(name).write_text(THREE_R)
    code, out, err = mbslc("trace", name, "-q", "--points", "5", "--csv", "t.csv")
    assert code == 0, err
    return list(csv.reader(Path("t.csv").read_text().splitlines()))


@pytest.mark.parametrize("column", ["c_j1", "c_link2"])
def test_draw_at_a_row_with_1e200(column, mbslc, in_tmp):
    rows = _trace_csv(mbslc)
    k = rows[0].index(column)
    rows[1][k] = "1e200"
    Path("big.csv").write_text("\n".join(",".join(r) for r in rows[:2]) + "\n")
    code, out, err = mbslc("draw", "m.mbs", "--at", "big.csv", "-o", "d.png")
    no_traceback(out, err)
    assert code == 1
    assert err.startswith("big.csv:2:1: error: row 0 of 'big.csv' has a value too large"), err
    assert not Path("d.png").exists()


def test_trace_with_a_negative_seed_is_a_usage_error(mbslc, in_tmp):
    Path("m.mbs").write_text(THREE_R)
    code, out, err = mbslc("trace", "m.mbs", "-q", "--seed", "-1")
    no_traceback(out, err)
    assert code == 2
    assert "--seed" in err and "0" in err


def test_a_huge_input_is_refused_before_it_is_read(mbslc, in_tmp):
    """A 10 MB one-line sum: refused at once (its size), not after a MemoryError."""
    from mbsl.frontend.mbs import MAX_SOURCE_BYTES
    with open("m.mbs", "w") as f:
        f.write("var x in [0, 1]\neq ")
        f.write("x+" * (MAX_SOURCE_BYTES // 2 + 10))
        f.write("x = 1\n")
    code, out, err = mbslc("m.mbs")
    no_traceback(out, err)
    assert code == 1
    assert err.startswith("m.mbs: error: the file is ") and "refused" in err, err
    assert len(err) < 400


def test_too_many_tokens_are_refused_in_bounded_time(mbslc, in_tmp):
    """Under the size limit but over the token limit: refused by the count, not compiled."""
    import time
    from mbsl.frontend.mbs import MAX_SOURCE_BYTES, MAX_TOKENS
    terms = MAX_TOKENS // 2 + 10
    text = "var x in [0, 1]\neq " + "+".join(["x"] * terms) + " = 1\n"
    assert len(text) < MAX_SOURCE_BYTES
    Path("m.mbs").write_text(text)
    start = time.monotonic()
    code, out, err = mbslc("m.mbs")
    assert time.monotonic() - start < 20
    no_traceback(out, err)
    assert code == 1
    assert f"more than {MAX_TOKENS} tokens" in err, err
    located(err, "m.mbs")


def test_a_long_chain_within_the_limit_compiles(mbslc, in_tmp):
    """A 300-joint chain: the size the token limit must leave room for, compiled."""
    n = 300
    lines = ["mechanism chain", "planar", "body " + ", ".join(f"b{i}" for i in range(1, n + 1)),
             "revolute j1: ground(0, 0) -- b1(0, 0)"]
    lines += [f"revolute j{i}: b{i - 1}(1, 0) -- b{i}(0, 0)" for i in range(2, n + 1)]
    lines += [f"point P = b{n}(1, 0)", "output P", "singular wrt outputs"]
    Path("m.mbs").write_text("\n".join(lines) + "\n")
    code, out, err = mbslc("check", "m.mbs")
    assert code == 0, err


# ------------------------------------------------------------ silent wrong results

def test_a_limit_written_twice_is_refused(mbslc, in_tmp):
    lines = THREE_R.splitlines()
    k = next(i for i, ln in enumerate(lines) if ln.startswith("limit j1"))
    lines.insert(k + 1, "limit j1 in [-pi/4, pi/4]")
    Path("m.mbs").write_text("\n".join(lines) + "\n")
    code, out, err = mbslc("check", "m.mbs")
    assert code == 1
    assert err.startswith(f"m.mbs:{k + 2}:1: error: 'j1' is limited twice"), err
    assert f"m.mbs:{k + 1}:1: note: the first limit on 'j1' is here" in err


@pytest.mark.parametrize("second", ["limit b: x in [0, 1] as (c2, s2)",
                                    "limit b: x in [0.5, 2] as (c2, s2)"])
def test_a_limit_on_the_same_variable_or_angle_is_refused(second, mbslc, in_tmp):
    Path("m.mbs").write_text("var x in [0, 2]\nlimit a: x in [0, 1] as (c1, s1)\n"
                             + second + "\neq x^2 = 0.5\n")
    code, out, err = mbslc("check", "m.mbs")
    no_traceback(out, err)
    assert code == 1
    assert err.startswith("m.mbs:3:"), err
    assert "m.mbs:2:1: note: the first limit on" in err


def test_an_angle_difference_limited_twice_either_way_is_refused(mbslc, in_tmp):
    Path("m.mbs").write_text("angle g1, g2\nlimit g2 - g1 in [-1, 1]\nlimit g1 - g2 in [-1, 1]\n"
                             "eq cos(g1) + cos(g2) = 1\n")
    code, out, err = mbslc("check", "m.mbs")
    assert code == 1
    assert err.startswith("m.mbs:3:1: error: 'g1 - g2' is limited twice"), err


def test_two_limits_on_different_angles_are_fine(mbslc, in_tmp):
    Path("m.mbs").write_text("angle g1, g2\nlimit g2 - g1 in [-1, 1]\nlimit g1 in [-1, 1]\n"
                             "eq cos(g1) + cos(g2) = 1\n")
    code, out, err = mbslc("check", "m.mbs")
    assert code == 0, err


@pytest.mark.parametrize("args", [("-o", "m.mbs"), ("--target", "mbs", "-o", "m.mbs"),
                                  ("--target", "mbs", "-o", "./link.mbs")])
def test_output_onto_the_input_is_refused(args, mbslc, in_tmp):
    Path("m.mbs").write_text(THREE_R)
    os.symlink("m.mbs", "link.mbs")
    code, out, err = mbslc("m.mbs", *args)
    assert code == 1
    assert "is the input file" in err, err
    assert Path("m.mbs").read_text() == THREE_R


@pytest.mark.parametrize("flag", ["--csv", "-o"])
def test_trace_output_onto_the_input_is_refused(flag, mbslc, in_tmp):
    Path("m.mbs").write_text(THREE_R)
    target = "m.mbs" if flag == "--csv" else "m.mbs"
    args = ("--csv", target) if flag == "--csv" else ("-o", "x.png", "--csv", "x.csv")
    if flag == "-o":  # the picture onto the input needs a picture name: a hard link
        os.link("m.mbs", "same.png")
        args = ("-o", "same.png")
    code, out, err = mbslc("trace", "m.mbs", "-q", "--points", "3", *args)
    assert code == 1
    assert "is the input file" in err, err
    assert Path("m.mbs").read_text() == THREE_R


def test_output_onto_a_fifo_is_written_in_place(mbslc, in_tmp):
    """A non-regular output (here a FIFO; /dev/stdout, a device) is written, not replaced by
    a regular file through a temporary file and a rename."""
    Path("m.mbs").write_text(THREE_R)
    os.mkfifo("pipe.cuik")
    got = []
    reader = threading.Thread(target=lambda: got.append(Path("pipe.cuik").read_text()))
    reader.start()
    code, out, err = mbslc("m.mbs", "-o", "pipe.cuik")
    reader.join(20)
    assert code == 0, err
    assert stat.S_ISFIFO(os.stat("pipe.cuik").st_mode)
    assert got and got[0].startswith("% three_r_joints: generated by mbslc")
    assert not [p for p in os.listdir(".") if p.startswith(".mbslc-")]


@pytest.mark.parametrize("value", ["inf", "nan", "-inf"])
def test_sigma_must_be_finite(value, mbslc, in_tmp):
    Path("m.mbs").write_text(THREE_R)
    code, out, err = mbslc("m.mbs", f"--sigma={value}", "-o", "m.cuik", "--param")
    assert code == 1
    assert "--sigma must be a positive finite number" in err, err
    assert not Path("m.param").exists()


def test_draw_at_a_row_of_empty_fields_is_that_row(mbslc, in_tmp):
    rows = _trace_csv(mbslc)
    Path("e.csv").write_text(",".join(rows[0]) + "\n" + "," * (len(rows[0]) - 1) + "\n"
                             + ",".join(rows[1]) + "\n")
    code, out, err = mbslc("draw", "m.mbs", "--at", "e.csv", "--row", "0", "-o", "d.png")
    assert code == 1
    assert err.startswith("e.csv:2:1: error: row 0: '' (column component) is not a number"), err
    code, out, err = mbslc("draw", "m.mbs", "--at", "e.csv", "--row", "1", "-o", "d.png")
    assert code == 0, err
    assert "row 1 of e.csv" in out


# ------------------------------------------------------------------- messages

def test_a_999_digit_number_is_elided_in_the_message(mbslc, in_tmp):
    Path("m.mbs").write_text("var x in [0, 1]\neq x = " + "1" * 999 + "\n")
    code, out, err = mbslc("m.mbs")
    assert code == 1
    assert len(err) < 1000, err
    assert "111..." in err


def test_a_huge_name_is_elided(mbslc, in_tmp):
    name = "a" * 200_000
    Path("m.mbs").write_text(f"var x in [0, 1]\neq x = {name}\n")
    code, out, err = mbslc("m.mbs")
    assert code == 1
    assert len(err) < 1000, err
    assert err.startswith("m.mbs:2:8: error: undeclared name 'aaaa"), err
    assert "200000 characters" in err


@pytest.mark.parametrize("ending", ["\r", "\r\n", "\n"])
def test_lone_cr_ends_a_line_and_a_comment(ending, mbslc, in_tmp):
    text = ending.join(["var x in [0, 1]", "# a comment", "eq x = y", ""])
    Path("m.mbs").write_bytes(text.encode())
    code, out, err = mbslc("check", "m.mbs")
    assert code == 1
    assert err.startswith("m.mbs:3:8: error: undeclared name 'y'"), err
    assert "    3 | eq x = y\n" in err


@pytest.mark.parametrize("brk", ["\u2028", "\x85", "\x0c", "\x0b", "\x1c"])
def test_other_line_breaks_do_not_start_lines(brk, mbslc, in_tmp):
    """Only \\n, \\r\\n and \\r end lines, for the compiler, its excerpts and the language
    server alike: the line of the error is the line shown."""
    from mbsl.errors import source_lines
    text = "var x in [0, 1]\neq x = 0.5 " + brk + " + y\n"
    assert source_lines(text) == ["var x in [0, 1]", "eq x = 0.5 " + brk + " + y"]
    Path("m.mbs").write_bytes(text.encode())
    code, out, err = mbslc("check", "m.mbs")
    no_traceback(out, err)
    assert code == 1
    assert err.startswith("m.mbs:2:"), err
    assert "    2 | eq x = 0.5 " in err


def test_a_reversed_range_is_not_printed(mbslc, in_tmp):
    Path("m.mbs").write_text("planar\nconst l1 = 4e9\nbody link1\n"
                             "revolute j1: ground(0, 0) -- link1(0, 0)\npoint P = link1(l1, 0)\n"
                             "bound P.x in [5e9, 6e9]\noutput P\nsingular wrt outputs\n")
    code, out, err = mbslc("check", "m.mbs")
    assert code == 1
    assert err.startswith("m.mbs:6:7: error: the bound [5e+09, 6e+09] on 'P.x' does not meet "
                          "the range [-4e+09, 4e+09] the mechanism allows"), err


STATISTICS = """STATITISTICS FOR Cuik:

Volume of the search space: 5.81301e+08
User time in process: 22.850000 seg (0.380833 min)
Box level information:
  N processed boxes :   3289
  Max depth         :     22
  Types of boxes:
    N solution boxes:   %d (0) (35.85%%)
    N empty boxes   :    466  (14.17%%)
  N Errors          :      0


==========================================================================

END OF THE SOLUTION FILE
"""


def test_a_crlf_sol_file_reads():
    """The counts of a CRLF file: 'N processed boxes :   3289\\r' is a well-formed count."""
    from mbsl.frontend.sol import parse
    text = (Path(__file__).parent / "sol" / "truncated.sol").read_text()
    boxes = [ln for ln in text.splitlines() if "(err:" in ln][:3]
    head = text[:text.index(boxes[0])]
    done = head + "\n".join(boxes) + "\n" + STATISTICS % len(boxes)
    lf = parse(done, "a.sol")
    crlf = parse(done.replace("\n", "\r\n"), "b.sol")
    assert len(crlf.boxes) == len(lf.boxes) == 3
    assert crlf.statistics.processed_boxes == lf.statistics.processed_boxes == 3289


def test_an_empty_output_name_is_a_usage_error(mbslc, in_tmp):
    Path("m.mbs").write_text(THREE_R)
    for args in (("m.mbs", "-o", ""), ("trace", "m.mbs", "--csv", ""),
                 ("draw", "m.mbs", "-o", "")):
        code, out, err = mbslc(*args)
        assert code == 2, (args, err)
        assert ".mbslc-" not in err and "empty" in err, err


@pytest.mark.parametrize("text, hint", [
    ("planar\nbody b b\n", "'body b, b2'"),
    ("planar\nbody a b\n", "'body a, b'"),
    ("var x in [0, 1] x in [0, 1]\n", None),
])
def test_a_hint_suggests_valid_code(text, hint, mbslc, in_tmp):
    Path("m.mbs").write_text(text + "eq x = 1\n")
    code, out, err = mbslc("check", "m.mbs")
    assert code == 1
    assert "'body b, b'" not in err
    if hint:
        assert hint in err, err


def test_no_infinite_complex_number_in_a_message():
    import sympy
    from mbsl.passes.lower import _short
    big = sympy.Integer(10) ** 400 * (1 + sympy.I) + sympy.Rational(1, 3)
    text = _short(big)
    assert "inf" not in text and "nan" not in text, text


def test_fmt_on_a_missing_file_is_a_usage_error(mbslc, in_tmp):
    code, out, err = mbslc("fmt", "missing.mbs")
    assert code == 2
    assert "missing.mbs" in err and "no such file" in err


def test_lsp_counts_lines_as_the_compiler_does():
    """The server places a diagnostic on the line the compiler counts (\\n, \\r\\n and \\r
    end lines; U+2028, \\x85 and \\x0c do not), so the range covers the culprit."""
    pytest.importorskip("pygls")
    from mbsl.editor.analysis import analyze
    from mbsl.editor.lsp import MbslServer
    from mbsl.errors import source_lines
    from pygls.workspace import PositionCodec
    server = MbslServer()
    server.__dict__["_test_codec"] = PositionCodec()
    for brk in ("\r", "\r\n", "\u2028", "\x85", "\x0c"):
        text = "var x in [0, 1]" + brk + "eq x = 0.5 + y\n"
        if brk in ("\u2028", "\x85", "\x0c"):
            text = "var x in [0, 1]\neq x = 0.5" + brk + " + y\n"
        d = analyze(text, "m.mbs").diagnostics[0]
        rng = server.to_range(text, d.span, codec=PositionCodec())
        lines = source_lines(text)
        assert rng.start.line == d.span.line - 1, (brk, rng, d.span)
        assert rng.start.character == d.span.column - 1, (brk, rng, d.span)
        culprit = lines[rng.start.line][rng.start.character:rng.end.character]
        assert culprit == ("y" if brk in ("\r", "\r\n", "\x0c") else brk), (brk, rng)
