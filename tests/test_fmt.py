"""mbslc fmt: the canonical layout, idempotent and meaning-preserving.

Checked on every example, on the messy but valid files of tests/fmt_corpus/ (their layout
is also pinned in tests/golden/fmt/), and on fuzzed inputs: examples and corpus files whose
tokens are re-joined with random white space, line breaks, ';' and comments, and random
expressions. "Meaning-preserving": the formatted file parses to the same syntax tree and
compiles to the same equations, variables, ranges and roles, and to the same CUIK text
apart from the source line numbers (and the spacing of the source quoted, '**' written '^') in its
comments.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import EXAMPLES, ROOT
from mbsl.driver import compile_text
from mbsl.editor import fmt
from mbsl.editor.fmt import LAYOUT, format_text, grammar_rule_names, syntax_fingerprint
from mbsl.errors import MbslError
from mbsl.frontend.mbs import _parser, parse
from mbsl.targets import TARGETS, TargetOptions, prepare

CORPUS = Path(__file__).resolve().parent / "fmt_corpus"
FILES = sorted(EXAMPLES.glob("*.mbs")) + sorted(CORPUS.glob("*.mbs"))
IDS = [f"{p.parent.name}/{p.name}" for p in FILES]

BASE = settings(derandomize=True, deadline=None, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])


def system_summary(text: str, file: str = "f.mbs"):
    """What a compilation means: equations, variables with ranges, roles, sections."""
    s = compile_text(text, file)
    return ([(str(e.expr), e.kind, e.relation) for e in s.equations],
            [(v.name, str(v.lo), str(v.hi), v.kind) for v in s.variables],
            [(c.name, str(c.value)) for c in s.constants],
            s.outputs, s.inputs, s.wrt, [str(e.expr) for e in s.sections])


def cuik_text(text: str) -> str:
    system = compile_text(text, "f.mbs")
    target = TARGETS["cuik"]
    out = target.render(prepare(system, target), TargetOptions(source_name="f.mbs"))
    # the comments quote the source (line numbers, white space, '**' or '^'): compare them
    # without it
    return "\n".join(re.sub(r"\s+", "", re.sub(r"\(line \d+\)", "", line)).replace("**", "^")
                     if line.lstrip().startswith("%") or "%" in line else line
                     for line in out.splitlines())


def assert_same_meaning(original: str, formatted: str) -> None:
    assert syntax_fingerprint(parse(formatted, "f.mbs")) == syntax_fingerprint(
        parse(original, "f.mbs"))
    assert system_summary(formatted) == system_summary(original)


@pytest.mark.parametrize("path", FILES, ids=IDS)
def test_idempotent_and_meaning_preserving(path):
    text = path.read_text(encoding="utf-8")
    once = format_text(text, str(path))
    assert format_text(once, str(path)) == once
    assert_same_meaning(text, once)
    assert cuik_text(once) == cuik_text(text)


@pytest.mark.parametrize("path", sorted(CORPUS.glob("*.mbs")), ids=lambda p: p.name)
def test_corpus_layout(path, golden):
    """The canonical layout of the messy files, pinned (review the diff by eye)."""
    golden(f"fmt/{path.name}", format_text(path.read_text(encoding="utf-8"), path.name))


def test_examples_are_nearly_canonical():
    """The examples are written in the layout fmt produces, except deliberate alignment."""
    changed = [p.name for p in sorted(EXAMPLES.glob("*.mbs"))
               if format_text(p.read_text(encoding="utf-8")) != p.read_text(encoding="utf-8")]
    assert set(changed) <= {"three_r.mbs", "planar_stewart.mbs"}


def test_layout_rules():
    src = ("mechanism m;planar\nconst a=1,b=2*a\nbody c , d translating\n"
           "revolute j:ground(0,0)--c(a,0) as(cj,sj)\nprismatic p:c(0,0)-\n-d(0,0) along(1,0)\n"
           "point P=d(0,0)\neq P.x**2=--a+ -b ^2/(a)\nlimit lab:p in[ 1 , 2 ]\n"
           "output P.x;singular wrt outputs\n")
    assert format_text(src) == (
        "mechanism m\nplanar\nconst a = 1, b = 2*a\nbody c, d translating\n"
        "revolute j: ground(0, 0) -- c(a, 0) as (cj, sj)\n"
        "prismatic p: c(0, 0) -- d(0, 0) along (1, 0)\n"
        "point P = d(0, 0)\neq P.x^2 = --a + -b^2/(a)\nlimit lab: p in [1, 2]\n"
        "output P.x\nsingular wrt outputs\n")


def test_comments_stay_where_they_are():
    src = ("# top\n\n\n\nvar x in [0,1]      # trailing, column kept\n"
           "var yy in [0,1]#tight\n# own line\neq x =  # inside a statement\n  yy\n"
           "eq x = yy;eq yy=x  # after the second\n")
    assert format_text(src) == (
        "# top\n\nvar x in [0, 1]     # trailing, column kept\n"
        "var yy in [0, 1]  #tight\n# own line\neq x =  # inside a statement\n    yy\n"
        "eq x = yy\neq yy = x  # after the second\n")


def test_rotations_and_spatial_forms_are_laid_out():
    """Statements the planar lowering refuses still parse, so fmt lays them out."""
    src = ("spatial\nbody b\nuniversal u:ground(0,0,0)--b(0,0,0) axes(1,0,0),(0,1,0)\n"
           "revolute r:ground(0,0,0)--b(0,0,1) axis(0,0,1)\nrod k:b(1,0,0)--ground(1,1,0) "
           "length 2\nspherical s:b(0,1,0)--ground(0,1,1)\n"
           "section b.orientation=rot(x,30*deg)*rot((0,0,1),pi/4),b.orientation=identity\n")
    assert format_text(src) == (
        "spatial\nbody b\nuniversal u: ground(0, 0, 0) -- b(0, 0, 0) axes (1, 0, 0), (0, 1, 0)\n"
        "revolute r: ground(0, 0, 0) -- b(0, 0, 1) axis (0, 0, 1)\n"
        "rod k: b(1, 0, 0) -- ground(1, 1, 0) length 2\n"
        "spherical s: b(0, 1, 0) -- ground(0, 1, 1)\n"
        "section b.orientation = rot(x, 30*deg) * rot((0, 0, 1), pi/4), "
        "b.orientation = identity\n")


def test_long_flat_sum_does_not_recurse():
    src = "var x in [0, 1]\neq x = " + "+".join("x" for _ in range(3000)) + "\n"
    out = format_text(src)
    assert out.count(" + ") == 2999


def test_syntax_error_is_the_front_ends():
    with pytest.raises(MbslError) as exc:
        format_text("var x in [0, 1\neq x = 1\n", "bad.mbs")
    assert exc.value.message.startswith("missing ']'")
    assert (exc.value.span.line, exc.value.span.column) == (1, 15)


# ---------------------------------------------------------- every grammar rule covered

def test_every_grammar_rule_has_a_layout():
    """A rule the grammar gains needs its layout in mbsl/editor/fmt.py LAYOUT."""
    names = grammar_rule_names()
    assert names - set(LAYOUT) == set(), "rules without a formatter case"
    assert set(LAYOUT) - names == set(), "layout entries for rules the grammar no longer has"


def statement_rules() -> set[str]:
    """The statement rules of the grammar: the alternatives of _statement (by their aliases,
    where the alternatives of a statement rule have them: planar_stmt, spatial_stmt)."""
    rules = _parser().rules
    heads = {str(r.expansion[0].name) for r in rules if r.origin.name == "_statement"}
    return {str(r.alias or r.origin.name) for r in rules if r.origin.name in heads}


def test_every_statement_is_in_the_test_corpus():
    """Every statement rule (and every alias below it, e.g. each joint option) occurs in the
    files this module formats, so each has been laid out and checked for meaning."""
    seen: set[str] = set()
    for path in FILES + [None]:
        text = (path.read_text(encoding="utf-8") if path else
                "spatial\nbody b\nuniversal u: ground(0, 0, 0) -- b(0, 0, 0) axes (1, 0, 0), "
                "(0, 1, 0)\nrevolute r: ground(0,0,0)--b(0,0,1) axis (0,0,1)\n"
                "rod k: b(1,0,0) -- ground(1,1,0) length 2\nsection b.orientation = "
                "rot(x, 1)*rot((0,0,1),2), b.orientation = identity\neq +1 = 1/1\n")
        tree = fmt._full_parser().parse(text)
        seen |= {str(t.data) for t in tree.iter_subtrees()}
    assert statement_rules() <= seen
    # the rule names a tree can carry (the ?-inlined helpers never appear alone)
    inlined = {"expr", "sum", "product", "unary", "power", "_statement", "geometry_stmt",
               "end", "joint_option", "wrt_target", "rot_axis", "rotation", "section_item"}
    assert grammar_rule_names() - inlined - seen == set()


# ------------------------------------------------------------------------- fuzzing

def _tokens(text: str):
    return [t for t in _parser().lex(text)]


_WORD = re.compile(r"[A-Za-z0-9_.]")
SOURCES = [p.read_text(encoding="utf-8") for p in FILES]
SPACES = st.sampled_from(["", " ", "  ", "\t", "\n", "\n\n", " \n  ", " # c\n", "// d\n",
                          "\n# own line\n"])


@st.composite
def messy(draw):
    """An example or corpus file, its tokens re-joined with random white space, comments
    and ';' between statements, and '**' for some '^'."""
    src = draw(st.sampled_from(SOURCES))
    toks = _tokens(src)
    starts = {t.start_pos for k, t in enumerate(toks)
              if (k == 0 or str(toks[k - 1]) != ".") and str(t) in {"mechanism", "const", "angle", "var", "eq", "limit", "output",
                            "input", "singular", "planar", "spatial", "body", "point",
                            "revolute", "prismatic", "leg", "rod", "bound", "section"}
              and t.type != "NAME"}
    out = []
    prev = None
    for t in toks:
        text = str(t)
        if text == "^" and draw(st.booleans()):
            text = "**"
        if prev is not None:
            gap = draw(SPACES)
            if t.start_pos in starts and draw(st.booleans()):
                gap += ";" + draw(SPACES)
            if gap == "" and _WORD.match(prev[-1]) and _WORD.match(text[0]):
                gap = " "
            if prev[-1] == "/" and (gap + text).startswith("/"):
                gap = " " + gap  # not '//', a comment
            out.append(gap)
        out.append(text)
        prev = text
    return "".join(out) + draw(SPACES) + "\n"


@settings(BASE, max_examples=30)
@given(messy())
def test_fuzz_messy_files(text):
    once = format_text(text)
    assert format_text(once) == once
    assert_same_meaning(text, once)


NAMES = ["x", "y", "c1", "s1"]


@st.composite
def expression(draw, depth=0):
    if depth > 3 or draw(st.integers(0, 3)) == 0:
        return draw(st.sampled_from(NAMES + ["2", "0.5", "pi", "cos(g1)", "sin(2*g1)", "a"]))
    kind = draw(st.sampled_from(["bin", "bin", "neg", "paren", "pow", "call"]))
    sp = lambda: draw(st.sampled_from(["", " ", "\n  "]))  # noqa: E731
    if kind == "bin":
        op = draw(st.sampled_from(["+", "-", "*", "/"]))
        left, right = draw(expression(depth + 1)), draw(expression(depth + 1))
        if op == "/":
            right = f"({right} + 3)"
        return f"{left}{sp()}{op}{sp()}{right}"
    if kind == "neg":
        return f"{draw(st.sampled_from(['-', '+']))}{sp()}{draw(expression(depth + 1))}"
    if kind == "pow":
        return f"({draw(expression(depth + 1))}){sp()}{draw(st.sampled_from(['^', '**']))}2"
    if kind == "call":
        return f"sqrt{sp()}({sp()}{draw(expression(depth + 1))}^2 + 1)"
    return f"({sp()}{draw(expression(depth + 1))}{sp()})"


@settings(BASE, max_examples=60)
@given(expression(), expression())
def test_fuzz_expressions(lhs, rhs):
    text = (f"const a = 3\nvar x in [-2, 2], y in [-2, 2]\nangle g1 as (c1, s1)\n"
            f"eq {lhs} = {rhs}\neq x = y\noutput x\nsingular wrt outputs\n")
    try:
        system_summary(text)
    except MbslError:  # e.g. 0 = 0 after the rewrite: the formatter's output must agree
        with pytest.raises(MbslError):
            system_summary(format_text(text))
        return
    once = format_text(text)
    assert format_text(once) == once
    assert_same_meaning(text, once)


# ------------------------------------------------------------------------ the command

@pytest.fixture
def messy_copy(tmp_path):
    path = tmp_path / "m.mbs"
    path.write_text((CORPUS / "equations_messy.mbs").read_text(encoding="utf-8"),
                    encoding="utf-8")
    return path


def test_fmt_prints_to_stdout_and_leaves_the_file(mbslc, messy_copy):
    before = messy_copy.read_text(encoding="utf-8")
    code, out, err = mbslc("fmt", str(messy_copy))
    assert (code, err) == (0, "")
    assert out == format_text(before)
    assert messy_copy.read_text(encoding="utf-8") == before


def test_fmt_check_lists_the_files_that_would_change(mbslc, messy_copy, tmp_path):
    clean = tmp_path / "clean.mbs"
    clean.write_text(format_text(messy_copy.read_text(encoding="utf-8")), encoding="utf-8")
    before = messy_copy.read_text(encoding="utf-8")
    code, out, err = mbslc("fmt", "--check", str(clean), str(messy_copy))
    assert (code, out, err) == (1, f"{messy_copy}\n", "")
    assert messy_copy.read_text(encoding="utf-8") == before
    assert mbslc("fmt", "--check", str(clean)) == (0, "", "")


def test_fmt_in_place(mbslc, messy_copy):
    before = messy_copy.read_text(encoding="utf-8")
    code, out, err = mbslc("fmt", "-i", str(messy_copy))
    assert (code, out, err) == (0, "", "")
    assert messy_copy.read_text(encoding="utf-8") == format_text(before)
    mtime = os.stat(messy_copy).st_mtime_ns
    assert mbslc("fmt", "-i", str(messy_copy))[0] == 0
    assert os.stat(messy_copy).st_mtime_ns == mtime, "an unchanged file is not rewritten"
    assert not [p for p in messy_copy.parent.iterdir() if p.name.startswith(".mbslc-")]


def test_fmt_syntax_error_leaves_the_file_untouched(mbslc, tmp_path, messy_copy):
    bad = tmp_path / "bad.mbs"
    bad.write_text("var x in [0,1\neq x = 1\n", encoding="utf-8")
    code, out, err = mbslc("fmt", "-i", str(bad), str(messy_copy))
    assert code == 1 and out == ""
    assert err.startswith(f"{bad}:1:14: error: missing ']' to close the '['")
    assert "    1 | var x in [0,1\n" in err
    assert bad.read_text(encoding="utf-8") == "var x in [0,1\neq x = 1\n"
    # the other file is formatted all the same
    assert format_text(messy_copy.read_text(encoding="utf-8")) == messy_copy.read_text(
        encoding="utf-8")


def test_fmt_usage(mbslc, messy_copy, tmp_path):
    assert mbslc("fmt", "--check", "-i", str(messy_copy))[0] == 2
    code, out, err = mbslc("fmt", str(tmp_path / "none.mbs"))
    # a missing file is a usage error, as for every other command (issue 17)
    assert (code, out) == (2, "") and "cannot read" in err and "none.mbs': no such file" in err
    cuik = tmp_path / "s.cuik"
    cuik.write_text("[SYSTEM VARS]\nx : [0, 1]\n", encoding="utf-8")
    assert mbslc("fmt", str(cuik))[0] == 1


def test_fmt_reads_standard_input():
    import subprocess
    import sys
    result = subprocess.run([sys.executable, "-m", "mbsl.cli", "fmt", "-"], input="eq x=1\n",
                            capture_output=True, text=True, cwd=ROOT)
    assert (result.returncode, result.stdout) == (0, "eq x = 1\n")


def test_the_compiler_imports_no_editor_dependency():
    """pygls and pygments are optional (mbsl[editor]): compiling and formatting load neither."""
    import subprocess
    import sys
    code = ("import sys\nfrom mbsl.cli import main\n"
            f"main([{str(EXAMPLES / 'three_rrr.mbs')!r}, '-o', '/dev/null'])\n"
            f"main(['fmt', '--check', {str(EXAMPLES / 'four_bar.mbs')!r}])\n"
            "bad = sorted(m for m in sys.modules if m.split('.')[0] in "
            "('pygls', 'pygments', 'lsprotocol'))\nprint(bad)\n")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            cwd=ROOT)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "[]"


def test_lsp_without_pygls_says_what_to_install(mbslc, monkeypatch):
    import sys
    monkeypatch.setitem(sys.modules, "pygls", None)
    monkeypatch.setitem(sys.modules, "pygls.lsp", None)
    monkeypatch.setitem(sys.modules, "pygls.lsp.server", None)
    monkeypatch.delitem(sys.modules, "mbsl.editor.lsp", raising=False)
    code, out, err = mbslc("lsp")
    assert code == 1 and "pip install 'mbsl[editor]'" in err
