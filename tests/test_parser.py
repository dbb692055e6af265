"""The parser layer: text -> syntax tree (statement kinds, fields, spans), the
lexical rules of spec section 2, and the default names of section 3."""

from __future__ import annotations

import pytest
import sympy

from mbsl import syntax as S
from mbsl.driver import compile_text
from mbsl.errors import MbslError, Span
from mbsl.frontend.mbs import parse
from mbsl.errors import render
from conftest import EXAMPLES


def stmts(text: str):
    return parse(text, "f.mbs").statements


def sx(e) -> str:
    """An expression as a fully parenthesized s-expression."""
    if isinstance(e, S.Num):
        return e.text
    if isinstance(e, S.Name):
        return e.name
    if isinstance(e, S.Unary):
        return f"({e.op} {sx(e.operand)})"
    if isinstance(e, S.Binary):
        return f"({e.op} {sx(e.left)} {sx(e.right)})"
    if isinstance(e, S.Call):
        return f"{e.func.name}[{' '.join(sx(a) for a in e.args)}]"
    raise TypeError(e)


def rhs(text: str):
    (st,) = stmts(f"eq x = {text}")
    return st.rhs


def span(line, col, end_line, end_col):
    return Span("f.mbs", line, col, end_line, end_col)


# ------------------------------------------------------------ statements

def test_every_statement_kind_and_its_fields():
    text = """mechanism arm
const a = 1, b = a + 1
angle g1 as (c1, s1), g2
var x in [-1, 1], y in [0, b]
eq x = a*cos(g1)
limit g1 in [-1, 1] as (cr, t)
limit L: x in [0, 1]
limit g2 - g1 in [0, 1]
output x, y
input g1
singular wrt outputs
"""
    st = stmts(text)
    kinds = [type(s).__name__ for s in st]
    assert kinds == ["MechanismStmt", "ConstDef", "ConstDef", "AngleDecl", "AngleDecl",
                     "VarDecl", "VarDecl", "EqStmt", "LimitStmt", "LimitStmt", "LimitStmt",
                     "RoleStmt", "RoleStmt", "SingularStmt"]
    assert st[0].name.name == "arm"
    assert (st[1].name.name, sx(st[1].expr)) == ("a", "1")
    assert (st[2].name.name, sx(st[2].expr)) == ("b", "(+ a 1)")
    assert (st[3].name.name, st[3].cos.name, st[3].sin.name) == ("g1", "c1", "s1")
    assert (st[4].name.name, st[4].cos, st[4].sin) == ("g2", None, None)
    assert (st[5].name.name, sx(st[5].range.lo), sx(st[5].range.hi)) == ("x", "(- 1)", "1")
    assert (st[6].name.name, sx(st[6].range.lo), sx(st[6].range.hi)) == ("y", "0", "b")
    assert (sx(st[7].lhs), sx(st[7].rhs)) == ("x", "(* a cos[g1])")
    lim = st[8]
    assert lim.label is None and sx(lim.target) == "g1"
    assert [n.name for n in lim.names] == ["cr", "t"]
    assert (st[9].label.name, sx(st[9].target), st[9].names) == ("L", "x", None)
    assert sx(st[10].target) == "(- g2 g1)"
    assert (st[11].role, [n.name for n in st[11].names]) == ("output", ["x", "y"])
    assert (st[12].role, [n.name for n in st[12].names]) == ("input", ["g1"])
    assert (st[13].role, st[13].names) == ("outputs", ())


@pytest.mark.parametrize("target, role, names", [
    ("outputs", "outputs", ()),
    ("inputs", "inputs", ()),
    ("none", "none", ()),
    ("x", "names", ("x",)),
    ("x, g1 ,y", "names", ("x", "g1", "y")),
])
def test_singular_wrt_forms(target, role, names):
    (st,) = stmts(f"singular wrt {target}")
    assert st.role == role
    assert tuple(n.name for n in st.names) == names


def test_program_keeps_file_and_text():
    text = "var x in [0, 1]\neq x = 1\n"
    program = parse(text, "some/dir/f.mbs")
    assert program.file == "some/dir/f.mbs"
    assert program.text == text
    assert all(s.span.file == "some/dir/f.mbs" for s in program.statements)


def test_byte_order_mark_is_ignored():
    (st,) = parse("\ufeffvar x in [0, 1]", "f.mbs").statements
    assert st.name.span == span(1, 5, 1, 6)


# ----------------------------------------------------------------- spans

def test_spans_of_names_and_expressions():
    (st,) = stmts("eq  x = l1*cos(g1) + 2")
    assert st.span == span(1, 1, 1, 23)
    assert st.lhs.span == span(1, 5, 1, 6)
    plus = st.rhs
    assert sx(plus) == "(+ (* l1 cos[g1]) 2)"
    assert plus.span == span(1, 9, 1, 23)
    mul = plus.left
    assert mul.span == span(1, 9, 1, 19)
    assert mul.left.span == span(1, 9, 1, 11)           # l1
    call = mul.right
    assert call.span == span(1, 12, 1, 19)              # cos(g1)
    assert call.func.span == span(1, 12, 1, 15)         # cos
    assert call.args[0].span == span(1, 16, 1, 18)      # g1
    assert plus.right.span == span(1, 22, 1, 23)        # 2


def test_spans_of_declarations():
    st = stmts("const a = 1,\n      b = 2\nangle g as (c, s)\nvar x in [ -1 , 1 ]")
    a, b, g, x = st
    assert a.name.span == span(1, 7, 1, 8) and a.span == span(1, 7, 1, 12)
    assert b.name.span == span(2, 7, 2, 8)
    assert (g.cos.span, g.sin.span) == (span(3, 13, 3, 14), span(3, 16, 3, 17))
    assert x.range.span == span(4, 10, 4, 20)
    assert x.range.lo.span == span(4, 12, 4, 14)


def test_statement_spanning_lines():
    text = "var x in [0, 1]\neq x =\n    1 +\n    2*x\n"
    eq = stmts(text)[1]
    assert eq.span == span(2, 1, 4, 8)
    assert eq.rhs.right.right.span == span(4, 7, 4, 8)


def test_span_of_a_limit_includes_its_names():
    (lim,) = stmts("limit L: g2 - g1 in [-1, 1] as (cr, t)")
    assert lim.label.span == span(1, 7, 1, 8)
    assert lim.target.span == span(1, 10, 1, 17)
    assert lim.span == span(1, 1, 1, 39)


# --------------------------------------------------------------- lexical

def test_comments_both_kinds():
    text = """# a comment line
var x in [0, 1]  # after a statement
// a C++-style comment
eq x = 1 // after the equation # nested markers are just text
"""
    a, b = stmts(text)
    assert isinstance(a, S.VarDecl) and isinstance(b, S.EqStmt)
    assert b.span == span(4, 1, 4, 9)


def test_comment_marker_in_the_middle_of_an_expression():
    (eq,) = stmts("eq x = 1 + # the rest is a comment\n 2")
    assert sx(eq.rhs) == "(+ 1 2)"


def test_semicolons_are_allowed_and_ignored():
    text = ";var x in [0, 1]; eq x = 1;; output x;\n;"
    st = stmts(text)
    assert [type(s).__name__ for s in st] == ["VarDecl", "EqStmt", "RoleStmt"]


def test_several_statements_on_one_line_without_separator():
    st = stmts("var x in [0, 1] eq x = 1 output x")
    assert [type(s).__name__ for s in st] == ["VarDecl", "EqStmt", "RoleStmt"]


@pytest.mark.parametrize("text, value", [
    ("4", sympy.Integer(4)),
    ("0.5", sympy.Rational(1, 2)),
    (".5", sympy.Rational(1, 2)),
    ("1e-3", sympy.Rational(1, 1000)),
    ("2.5E+2", sympy.Integer(250)),
    ("3.", sympy.Integer(3)),
    ("1E3", sympy.Integer(1000)),
])
def test_number_formats(text, value):
    num = rhs(text)
    assert isinstance(num, S.Num) and num.text == text
    assert num.span == span(1, 8, 1, 8 + len(text))
    system = compile_text(f"var x in [-1000, 1000]\nconst k = {text}\neq x = k", "f.mbs")
    assert system.constants[0].value == value  # exact, not a float


def test_names_are_case_sensitive_and_may_hold_digits_and_underscores():
    st = stmts("var X in [0, 1], x in [0, 1], a_1B in [0, 1]")
    assert [s.name.name for s in st] == ["X", "x", "a_1B"]


def test_names_that_start_with_a_keyword_are_names():
    st = stmts("var variable in [0, 1], inx in [0, 1], outputs2 in [0, 1], eqn in [0, 1]")
    assert [s.name.name for s in st] == ["variable", "inx", "outputs2", "eqn"]


@pytest.mark.parametrize("text", ["_x", "1x"])
def test_a_name_starts_with_a_letter(text):
    with pytest.raises(MbslError):
        parse(f"var {text} in [0, 1]", "f.mbs")


@pytest.mark.parametrize("keyword", sorted(
    "mechanism const angle var eq limit output input singular wrt in as outputs inputs none"
    .split()))
def test_every_keyword_is_rejected_as_a_name(keyword):
    with pytest.raises(MbslError) as info:
        parse(f"var {keyword} in [0, 1]", "f.mbs")
    assert info.value.span.line == 1 and info.value.span.column == 5


# ------------------------------------------------------------ precedence

@pytest.mark.parametrize("text, tree", [
    ("-x^2", "(- (^ x 2))"),
    ("2^3^2", "(^ 2 (^ 3 2))"),
    ("a-b-c", "(- (- a b) c)"),
    ("a/b*c", "(* (/ a b) c)"),
    ("a/b/c", "(/ (/ a b) c)"),
    ("a+b*c", "(+ a (* b c))"),
    ("(a+b)*c", "(* (+ a b) c)"),
    ("a*b^c", "(* a (^ b c))"),
    ("x**2", "(^ x 2)"),
    ("2**3**2", "(^ 2 (^ 3 2))"),
    ("x^-1", "(^ x (- 1))"),
    ("x^-y^2", "(^ x (- (^ y 2)))"),
    ("-a*b", "(* (- a) b)"),
    ("--a", "(- (- a))"),
    ("+a", "(+ a)"),
    ("a - -b", "(- a (- b))"),
    ("2*-x", "(* 2 (- x))"),
    ("atan2(a, b+1)", "atan2[a (+ b 1)]"),
    ("cos(2*g1 - g2 + pi/2)", "cos[(+ (- (* 2 g1) g2) (/ pi 2))]"),
])
def test_precedence_and_associativity(text, tree):
    assert sx(rhs(text)) == tree


@pytest.mark.parametrize("text, value", [
    ("-2^2", -4),
    ("2^3^2", 512),
    ("10-4-3", 3),
    ("2**3**2", 512),
    ("-2**2", -4),
    ("12/3/2", 2),
])
def test_precedence_gives_the_right_value(text, value):
    system = compile_text(f"var x in [-1000, 1000]\nconst k = {text}\neq x = k", "f.mbs")
    assert system.constants[0].value == value


# ---------------------------------------------------------- default names

def _variables(text):
    return [v.name for v in compile_text(text, "f.mbs").variables]


def test_default_angle_names():
    names = _variables("angle th, phi as (c, s)\neq cos(th) + sin(phi) = 1")
    assert names[:4] == ["c_th", "s_th", "c", "s"]


def test_default_limit_names_and_labels():
    text = """var x in [0, 5], y in [0, 5]
angle g1, g2, g3
eq x = cos(g1) + cos(g2) + cos(g3)
eq y = sin(g1) + sin(g2) + sin(g3)
limit x in [1, 2]
limit stroke: y in [1, 2]
limit g1 in [-1, 1]
limit knee: g2 - g1 in [-1, 1]
limit g3 - g2 in [-1, 1]
"""
    system = compile_text(text, "f.mbs")
    got = [(lim.label, lim.kind, lim.cos_name, lim.sin_name) for lim in system.limits]
    assert got == [
        ("x", "distance", "c_x", "s_x"),
        ("stroke", "distance", "c_stroke", "s_stroke"),
        ("lim1", "angle", "cr_lim1", "t_lim1"),
        ("knee", "angle", "cr_knee", "t_knee"),
        ("lim2", "angle", "cr_lim2", "t_lim2"),  # the 2nd unlabeled angle limit
    ]
    names = {v.name for v in system.variables}
    assert {"c_x", "s_x", "c_stroke", "s_stroke", "cr_lim1", "t_lim1", "cr_knee", "t_knee",
            "cr_lim2", "t_lim2"} <= names


def test_explicit_limit_names_replace_the_defaults():
    text = "var x in [0, 5]\neq x^2 = 2\nlimit x in [1, 2] as (ca, sa)\n"
    system = compile_text(text, "f.mbs")
    (lim,) = system.limits
    assert (lim.label, lim.cos_name, lim.sin_name) == ("x", "ca", "sa")
    assert "c_x" not in {v.name for v in system.variables}


def test_angle_limit_with_a_constant_shift_is_an_angle_limit():
    text = "angle g\neq cos(g) = 0.5\nlimit g + pi/4 in [-1, 1]\n"
    (lim,) = compile_text(text, "f.mbs").limits
    assert lim.kind == "angle" and lim.angle_terms == (("g", 1),)
    assert lim.shift == sympy.pi / 4


# ----------------------------------------------- keywords that are names (issue 17)

SLIDER_CRANK_ROD = (EXAMPLES / "slider_crank_joints.mbs").read_text(encoding="utf-8") \
    .replace("conrod", "rod")


def test_rod_is_a_name_in_the_slider_crank():
    """'body crank, rod, slider': the same system as the example's 'conrod', names aside."""
    from mbsl.driver import compile_text
    from mbsl.targets import TARGETS, TargetOptions, prepare
    target = TARGETS["cuik"]

    def cuik(text, file):
        system = compile_text(text, file)
        return target.render(prepare(system, target), TargetOptions(source_name="x.mbs"))

    original = (EXAMPLES / "slider_crank_joints.mbs").read_text(encoding="utf-8")
    assert cuik(SLIDER_CRANK_ROD, "slider_crank_joints.mbs") == \
        cuik(original, "slider_crank_joints.mbs").replace("conrod", "rod")


@pytest.mark.parametrize("word", ["rod", "leg", "point", "body", "axis", "axes", "length",
                                  "bound", "section", "along", "translating", "revolute",
                                  "prismatic", "spherical", "universal", "planar", "spatial"])
def test_mechanism_keywords_are_names(word):
    """Each mechanism keyword as a body, a joint, a point and in an expression."""
    from mbsl.driver import compile_text
    text = (f"mechanism m\nplanar\nconst l = 1\nbody {word}\n"
            f"revolute j: ground(0, 0) -- {word}(0, 0)\n"
            f"point P = {word}(l, 0)\nlimit j in [-1, 1]\noutput P\nsingular wrt outputs\n")
    system = compile_text(text, "m.mbs")
    assert "P_x" in system.variable_names()
    text2 = (f"mechanism m\nplanar\nconst {word} = 1\nbody b\n"
             f"revolute {word}2: ground(0, 0) -- b(0, 0)\nprismatic s: ground(0, 0) -- b({word}, 0)"
             " along (1, 0)\noutput s\nsingular wrt outputs\n")
    if word != "s":
        compile_text(text2, "m.mbs")


def test_the_keywords_still_parse_as_keywords_where_they_are_keywords():
    """A name and a keyword side by side: 'body body translating', 'revolute rod: ...
    axis ...', 'section length = 1' after a joint named length."""
    prog = parse("planar\nbody body translating, rod\nrevolute axis: ground(0, 0) -- rod(0, 0)\n"
                 "prismatic length: ground(0, 0) -- body(0, 0) along (1, 0)\n"
                 "section length = 1\n", "m.mbs")
    kinds = [type(s).__name__ for s in prog.statements]
    assert kinds == ["GeometryStmt", "BodyDecl", "BodyDecl", "JointStmt", "JointStmt",
                     "SectionItem"]
    assert prog.statements[1].name.name == "body" and prog.statements[1].translating
    assert prog.statements[3].name.name == "axis" and prog.statements[3].kind == "revolute"
    assert prog.statements[4].name.name == "length"


@pytest.mark.parametrize("text, expected", [
    ("body crank, var\n", "m.mbs:1:13: error: 'var' is a keyword and cannot be used as a name"),
    ("planar\nbody b\nsection b.orientation = identity\nconst identity = 1\n",
     "m.mbs:4:7: error: 'identity' is a keyword and cannot be used as a name"),
])
def test_reserved_keywords_stay_located_errors(text, expected):
    with pytest.raises(MbslError) as err:
        parse(text, "m.mbs")
    assert render(err.value.diagnostic, {"m.mbs": text}).startswith(expected)
