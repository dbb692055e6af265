"""The checker itself: each rule catches its case, conforming files pass."""

from __future__ import annotations

import pytest

from conftest import REFERENCE, corpus_file
from cuik_checker import check, parse

GOOD = """\
% a comment # with // other /* markers
[CONSTANTS]
l1 := 4
h := sqrt(2)/2 + (l1 > 3 ? 1 : 0)
/* a block
   comment */
[SYSTEM VARS]
x : [-l1, l1]
y:[-1,1]
z : [0, 2*h]
[SECONDARY VARS]
w : [-.5, 1e-6]
[SYSTEM EQS]
x^2 + y^2 - 1 = 0;
- l1*x*y + 2*h*z = 0.5;
x*y*z + x = 0.1;
x*y = 0.1;
PI*x + y
  - z <= 1;
x^0*w >= -2.5e+3;
[COORD EQS]
w - x*y = 0;
"""


def problems(text, simulate=True):
    return [(p.line, p.message) for p in check(text, simulate=simulate)]


def assert_caught(text, line, *words):
    found = problems(text)
    assert found, "the checker accepted a bad file"
    assert any(ln == line and all(w in msg for w in words) for ln, msg in found), found


def test_good_snippet_passes():
    assert problems(GOOD) == []
    cuik, _ = parse(GOOD)
    assert [v.name for v in cuik.variables] == ["x", "y", "z", "w"]
    assert cuik.variable("z").hi == pytest.approx(2 * (2 ** 0.5 / 2 + 1))
    assert len(cuik.equations) == 7


def replace(old, new, text=GOOD):
    assert old in text
    return text.replace(old, new, 1)


def line_of(fragment, text):
    return next(i for i, ln in enumerate(text.splitlines(), 1) if fragment in ln)


# ------------------------------------------------------------- sections
@pytest.mark.parametrize("header", ["[SYSTEM  VARS]", "[ SYSTEM VARS]", "[SYSTEMVARS]",
                                    "[SYSTEM VAR]", "[NON DYNAMIC VARS]"])
def test_malformed_headers(header):
    text = replace("[SYSTEM VARS]", header)
    assert_caught(text, 7, "header")


def test_headers_are_case_insensitive():
    text = replace("[SYSTEM VARS]", "[system Vars]")
    text = replace("[COORD EQS]", "[coord eqs]", text)
    assert problems(text) == []


def test_constants_must_be_first_and_once():
    text = replace("[SYSTEM EQS]", "[CONSTANTS]\nk := 1\n[SYSTEM EQS]")
    assert any("CONSTANTS" in m for _, m in problems(text))
    text = GOOD.replace("[CONSTANTS]\n", "").replace("[SYSTEM VARS]\n", "[SYSTEM VARS]\n[CONSTANTS]\n", 1)
    assert any("CONSTANTS" in m or "before" in m for _, m in problems(text))


def test_fixed_order_of_equation_sections():
    text = GOOD.replace("[COORD EQS]\nw - x*y = 0;\n", "")
    text = replace("[SYSTEM EQS]", "[COORD EQS]\nw - x*y = 0;\n[SYSTEM EQS]", text)
    assert_caught(text, line_of("[SYSTEM EQS]", text), "out of order")
    text = GOOD + "[SYSTEM VARS]\nv : [0, 1]\n"
    assert_caught(text, line_of("v : [0, 1]", text) - 1, "out of order")


def test_variable_blocks_may_interleave():
    text = replace("[SYSTEM EQS]", "[SYSTEM VARS]\nv : [0, 1]\n[DUMMY VARS]\nd : [0, 1]\n"
                                   "[SYSTEM EQS]")
    assert problems(text) == []


def test_content_before_a_header():
    assert_caught("x : [0, 1]\n" + GOOD, 1, "before the first section")


def test_missing_sections():
    assert any("SYSTEM EQS" in m for _, m in problems("[SYSTEM VARS]\nx : [0, 1]\n"))


# ------------------------------------------------------------ constants
def test_semicolon_after_constant():
    assert_caught(replace("l1 := 4", "l1 := 4;"), 3, "';'")


def test_constant_redefined_and_referring_to_variable():
    assert_caught(replace("h := sqrt", "l1 := 1\nh := sqrt"), 4, "twice")
    bad = "[SYSTEM VARS]\nx : [0, 1]\n[CONSTANTS]\nk := x\n[SYSTEM EQS]\nx = 0;\n"
    assert any("variable 'x'" in m for _, m in problems(bad))
    assert any("out of order" in m for _, m in problems(bad))


def test_constant_must_be_declared_before_use():
    assert_caught(replace("l1 := 4", "l1 := l0"), 3, "undeclared", "l0")


# --------------------------------------------------------------- ranges
def test_range_lo_above_hi():
    assert_caught(replace("x : [-l1, l1]", "x : [l1, -l1]"), 8, "empty range")


def test_range_equal_bounds_allowed():
    assert problems(replace("z : [0, 2*h]", "z : [h, h]"), simulate=False) == []


def test_range_syntax():
    assert_caught(replace("x : [-l1, l1]", "x : [-l1; l1]"), 8, "expected ','")
    assert_caught(replace("x : [-l1, l1]", "x = [-l1, l1]"), 8, "':'")
    assert_caught(replace("x : [-l1, l1]", "x : [-l1, l1"), 9, "expected ']'")


def test_range_bound_refers_to_variable():
    assert_caught(replace("z : [0, 2*h]", "z : [0, x]"), 10, "variable 'x'")


# ---------------------------------------------------------- identifiers
@pytest.mark.parametrize("name", ["tx", "Tx", "TX", "pi", "Sqrt", "id", "ZE", "ddpa_uv"])
def test_keywords_cannot_be_names(name):
    assert_caught(replace("y:[-1,1]", f"{name} : [-1, 1]"), 9, "keyword")
    assert_caught(replace("l1 := 4", f"l1 := 4\n{name} := 1"), 4, "keyword")


@pytest.mark.parametrize("name", ["tx1", "pi_2", "Sqrt2", "idx", "x_"])
def test_names_containing_keywords_are_fine(name):
    text = replace("y:[-1,1]", f"y:[-1,1]\n{name} : [-1, 1]")
    text = replace("x*y = 0.1;", f"x*y = 0.1;\n{name} - x = 0;", text)
    assert problems(text) == []


def test_leading_underscore_and_length():
    assert_caught(replace("y:[-1,1]", "y:[-1,1]\n_v : [0, 1]"), 10, "'_'")
    long = "v" * 101
    assert_caught(replace("y:[-1,1]", f"y:[-1,1]\n{long} : [0, 1]"), 10, "longer than 100")
    ok = "v" * 100
    text = replace("y:[-1,1]", f"y:[-1,1]\n{ok} : [0, 1]")
    assert problems(replace("x*y = 0.1;", f"x*y = 0.1;\n{ok} = 0.5;", text)) == []


def test_names_are_case_sensitive():
    assert_caught(replace("x^2 + y^2", "X^2 + y^2"), 14, "undeclared", "'X'")


def test_duplicate_variable():
    assert_caught(replace("y:[-1,1]", "y:[-1,1]\ny : [0, 1]"), 10, "twice")


# ------------------------------------------------------------- brace
@pytest.mark.parametrize("where", ["% a comment { here\n", "/* { */\n"])
def test_brace_anywhere(where):
    text = replace("[SYSTEM EQS]\n", "[SYSTEM EQS]\n" + where)
    assert_caught(text, line_of("{", text), "'{'")


# ------------------------------------------------------------ equations
def eq_text(equation):
    return replace("x*y = 0.1;", equation)


@pytest.mark.parametrize("equation, words", [
    ("x*y = 0.1", ("';'",)),
    ("x*y == 0.1;", ("'='",)),
    ("x*y < 0.1;", ("'='",)),
    ("x*y > 0.1;", ("'='",)),
    ("x*y = 0.1 = y;", ("';'",)),
    ("x*y;", ("'='",)),
    ("(x + 1)^2 = 0;", ("parenthes",)),
    ("x*(y + 1) = 0;", ("parenthes",)),
    ("x/2 = 0;", ("division",)),
    ("x^-1 = 0;", ("exponent",)),
    ("x^(2) = 0;", ("exponent",)),
    ("x^2.0 = 0;", ("exponent",)),
    ("x^y = 0;", ("exponent",)),
    ("x^2^2 = 0;", ("power of a power",)),
    ("x*-2 = 0;", ("after '*'",)),
    ("x - -y = 0;", ("two signs",)),
    ("x + -y = 0;", ("two signs",)),
    ("2.*x = 0;", ("number",)),
    ("1.e3*x = 0;", ("number",)),
    ("2x = 0;", ("number",)),
    ("x y = 0;", ("'='",)),
    ("x*y = 0.1 y;", ("';'",)),
    ("sin(x)*y^2*z = 0;", ("single monomial",)),
    ("sin(y + 1)*x = 0;", ("refers to the variable 'y'",)),
    ("SQRT(2)*x = 0;", ("not allowed",)),
    ("INF*x = 0;", ("not allowed",)),
    ("x*q = 0;", ("undeclared", "'q'")),
    ("x* = 0;", ("expected a number or a name",)),
    ("l1 + h = 3;", ("only constants",)),
])
def test_bad_equations(equation, words):
    text = eq_text(equation)
    assert_caught(text, line_of(equation.split("\n")[0], text), *words)


@pytest.mark.parametrize("equation", [
    "x*y = 0.1;", "+ x*y = 0.1;", "-x*y = -0.1;", "x*y*z + x = 0.1;", "2*l1*x*y = 1;",
    "x^2 = 0.1;", "x^3 = 1;", "PI*x*y + 1e-6 = .5;", "x*y - y*x + x = 0;", "x*l1^2*y = 1;",
    "x = y*z;",
])
def test_good_equations(equation):
    assert problems(eq_text(equation)) == []


@pytest.mark.parametrize("equation", [
    "2*l1*x*y*z = 0;", "x^2*z = 0.1;", "x*y*z = 1;", "x*y^2 - 3 = 0;",
    "x*y*z + x - x = 0.1;",  # merges to one monomial
    "x*y*z + 0*x = 0.1;",
    "x*y*z = x*y*z*2 + 1;",  # both sides: -x*y*z - 1 = 0
    "l1*x*y*z - 4*x + 4*x = 1;",
])
def test_single_monomial_rule(equation):
    text = eq_text(equation)
    assert_caught(text, line_of(equation, text), "single monomial")


def test_equation_spanning_lines_is_located_at_its_start():
    text = eq_text("x*y*z*w\n = 1;")
    assert_caught(text, line_of("x*y*z*w", text), "single monomial")


def test_problems_are_all_reported_and_sorted():
    text = eq_text("x/2 = 0;\nx*y*z = 1;\n(x) = 0;")
    found = problems(text)
    lines = [ln for ln, _ in found]
    assert lines == sorted(lines) and len(found) == 3


# ------------------------------------------------------ the simplifier
def test_simplifier_fixed_variable_makes_a_single_monomial():
    # the monomials pass's old output: w = 0 follows, so w - x*y*z becomes x*y*z = 0
    text = eq_text("2*w = 0;\nw - x*y*z = 0;")
    assert problems(text, simulate=False) == []
    found = problems(text)
    assert len(found) == 1 and found[0][0] == line_of("w - x*y*z", text)
    assert "w = " in found[0][1]


def test_simplifier_constant_substitution_keeps_two_monomials():
    text = eq_text("w - 2 = 0;\nw*x*y + x*y*z = 1;")
    assert problems(text) == []  # w = 2: 2*x*y + x*y*z, two monomials


def test_simplifier_two_variable_substitution():
    # w + x = 0 eliminates w = -x: x*y*z + 2*w*y*z becomes -x*y*z
    text = eq_text("w + x = 0;\nx*y*z + 2*w*y*z = 1;")
    assert problems(text, simulate=False) == []
    found = problems(text)
    assert [ln for ln, _ in found] == [line_of("x*y*z + 2*w*y*z", text)]
    assert "w = -1*x" in found[0][1] or "w = " in found[0][1]


def test_simplifier_chain_of_substitutions():
    # y = 2*x, then w = y - x = x: w*y*z - x^2*z ... -> 2*x^2*z - 2*x^2*z + x*y*z
    text = eq_text("y - 2*x = 0;\nw - y + x = 0;\nw*x*z - x^2*z + w*y*z = 1;")
    assert problems(text, simulate=False) == []
    found = problems(text)
    assert [ln for ln, _ in found] == [line_of("w*x*z - x^2*z", text)]


def test_simplifier_ignores_inequalities_and_nonlinear_equations():
    text = eq_text("w - 2 <= 0;\nx^2 - 2 = 0;\nw*x*y + x*y*z = 1;")
    assert problems(text) == []


def test_simplifier_zero_width_range():
    text = replace("w : [-.5, 1e-6]", "w : [0.5, 0.5]")
    text = replace("x*y = 0.1;", "x*y*z + w = 0.1;", text)
    assert problems(text, simulate=False) == []
    assert any("range" in m for _, m in problems(text))


# ------------------------------------------------------- real files
def test_reference_files_pass():
    for name in ("seed_3R.cuik", "seed_planar_stewart.cuik"):
        text = (REFERENCE / name).read_text(encoding="utf-8")
        assert check(text) == [], name
        cuik, _ = parse(text)
        assert len(cuik.equations) == {"seed_3R.cuik": 24, "seed_planar_stewart.cuik": 16}[name]


COMPLETE_CORPUS = ["FiveBars__FiveBars_sing.cuik", "ParallelPlatform__Dietmeier.cuik",
                   "RobotHand__wafr_no_limits.cuik", "SingFree__3RPR.cuik",
                   "SingFree__3RPR_sing.cuik", "Torus__torus_canny.cuik"]


@pytest.mark.parametrize("name", COMPLETE_CORPUS)
def test_complete_corpus_files_pass(name):
    """Files the real solver reads: the checker is strict but not wrong about them."""
    path = corpus_file(name)
    assert check(path.read_text(encoding="utf-8")) == []


def test_cancellation_is_exact_and_scale_free():
    # a huge coefficient does not hide a tiny one: two monomials, accepted
    assert problems(eq_text("1e30*x*y*z + 1e-20*x = 1;")) == []
    # decimal literals cancel exactly: one monomial left, refused
    text = eq_text("0.1*x + 0.2*x - 0.3*x + x*y*z = 1;")
    assert_caught(text, line_of("0.1*x", text), "single monomial")
    cuik, _ = parse(eq_text("0.1*x + 0.2*x = 1;"))
    (eq,) = [e for e in cuik.equations if e.text.startswith("0.1")]
    assert eq.poly[(("x", 1),)] * 10 == 3  # exactly 3/10


def test_sin_cos_of_a_variable_are_items_not_variables():
    """q3*sin(ts)*3*b = 1 (the corpus' SingFree__simple) is accepted; items do not count."""
    text = eq_text("3*x*sin(z)*y = 1;")
    assert check(text) == []
    cuik, _ = parse(text)
    polys = [e.poly for e in cuik.equations if any("SIN(z)" in dict(m) for m in e.poly)]
    assert len(polys) == 1
    (mono,) = [m for m in polys[0] if m]
    assert dict(mono) == {"SIN(z)": 1, "x": 1, "y": 1}


@pytest.mark.parametrize("ch", ["}", "|"])
def test_characters_the_real_cuik_refuses_in_comments(ch):
    """CuikSuite 3 stops with a syntax error at a '}' or a single '|' in a comment (a
    leg's '|A1 - B1| = l1' did)."""
    text = f"[SYSTEM VARS]\nx : [0, 1]  % a {ch} b\n\n[SYSTEM EQS]\nx^2 - 1 = 0;\n"
    assert any(f"'{ch}' is refused anywhere" in p.message for p in check(text))
