"""The .cuik front end (mbslc FILE.cuik): import, re-emission, --wrt, the mbs translation.

The corpus of real files is read from ../shared/cuik-corpus/ or a CuikSuite
checkout named by MBSL_CUIKSUITE (conftest.corpus_file; GPL data, never
copied here); the tests that need it skip when it is absent, and fail if CI is
set. The small inputs in tests/golden/import/*.cuik are written for these tests.
"""

from __future__ import annotations

import math
import random
import re
import time
from pathlib import Path

import pytest
import sympy

from conftest import GOLDEN, compile_example, corpus_file
from mbsl.driver import compile_file, compile_text
from mbsl.errors import MbslError
from mbsl.passes import Options
from mbsl.targets import TARGETS, render as render_target
from mbsl.targets.base import TargetOptions

INPUTS = GOLDEN / "import"

#: The standalone systems of the corpus README: each must import.
STANDALONE = [
    "FiveBars__FiveBars_sing.cuik", "ParallelPlatform__Dietmeier.cuik",
    "RobotHand__wafr_no_limits.cuik", "SingFree__3RPR.cuik", "SingFree__3RPR_full.cuik",
    "SingFree__3RPR_sing.cuik", "SingFree__simple.cuik", "SingFree__simple_sing.cuik",
    "Torus__torus_canny.cuik", "Welding__Welding0D.cuik",
]

#: The fragments, with the located error each must get (line, column, message part).
FRAGMENTS = {
    "CableRobot__cable_eqs.cuik": (4, 7, "undeclared identifier 'p1z'"),
    "FiveBars__FiveBars_extra.cuik": (18, 12, "undeclared identifier 'link2_u_x'"),
    "FiveBars__singularityAvoidance_eqs.cuik": (1, 1, "[NON DYNAMIC VARS] is not supported"),
    "FourBars__extra.cuik": (15, 3, "undeclared identifier 'l1'"),
    "ParallelPlatform__Griffis-Duffy_extra.cuik": (59, 9, "undeclared identifier 'leg1_u_x'"),
    "UPU3__extra_eq_Tsai.cuik": (5, 3, "undeclared identifier 'uni_v_base_l1_1_x_0'"),
    "UPU3__extra_eq_rot.cuik": (5, 3, "undeclared identifier 'uni_v_base_l1_1_x_0'"),
    "Unicycle__Unicycle_constraints.cuik": (3, 7, "undeclared identifier 'rs'"),
}

#: Standalone files whose MBSL translation the MBSL front end cannot compile yet.
MBS_LIMITS = {
    "SingFree__3RPR.cuik": "r1 has the point range [0, 0]; lower.py refuses lo = hi for var",
    "SingFree__3RPR_sing.cuik": "r1 has the point range [0, 0]; lower.py refuses lo = hi for var",
    "SingFree__simple.cuik": "cos(ts) of a variable; MBSL has sin/cos of angles only",
    "SingFree__simple_sing.cuik": "cos(ts) of a variable; MBSL has sin/cos of angles only",
}


class _Corpus:
    """corpus / NAME: the corpus file NAME (conftest.corpus_file: skips, or fails in CI,
    saying what would run the test where it is absent)."""

    def __truediv__(self, name: str):
        return corpus_file(name)


@pytest.fixture
def corpus():
    return _Corpus()


def _import(path, **options):
    return compile_file(str(path), Options(**options))


# ------------------------------------------------ an independent reading
# The original equations are evaluated straight from the file's text (Python
# arithmetic, no Lark, no SymPy), to check what the importer and the cuik
# printer make of them.

_FUNCS = {"SIN": math.sin, "COS": math.cos, "TAN": math.tan, "COT": lambda x: 1 / math.tan(x),
          "ASIN": math.asin, "ACOS": math.acos, "ATAN": math.atan, "ATAN2": math.atan2,
          "EXP": math.exp, "SQRT": math.sqrt, "ABS": abs, "PI": math.pi}


def _strip_comments(text: str) -> str:
    text = re.sub(r"/\*[\s\S]*?\*/", " ", text)
    return re.sub(r"(%|#|//)[^\n]*", " ", text)


def _python(expr: str) -> str:
    def name(m):
        w = m.group()
        return f"_F['{w.upper()}']" if w.upper() in _FUNCS else w
    expr = re.sub(r"(?<![\w.])[A-Za-z_]\w*", name, expr)
    return expr.replace("^", "**")


def read_independently(text: str):
    """(constants, [(name, lo, hi, block)], [(residual function, relation, block)])."""
    text = _strip_comments(text)
    parts = re.split(r"\[([A-Za-z ]+)\]", text)
    env = {"_F": _FUNCS}
    variables, equations = [], []
    for header, body in zip(parts[1::2], parts[2::2]):
        kind = header.upper().split()
        if kind == ["CONSTANTS"]:
            for m in re.finditer(r"(\w+)\s*:=\s*(.+)", body):
                env[m.group(1)] = eval(_python(m.group(2)), env)
        elif kind[-1] == "VARS":
            for m in re.finditer(r"(\w+)\s*:\s*\[([^,\]]+),([^\]]+)\]", body):
                variables.append((m.group(1), eval(_python(m.group(2)), env),
                                  eval(_python(m.group(3)), env), kind[0]))
        elif kind[-1] == "EQS":
            for eq in body.split(";"):
                if not eq.strip():
                    continue
                lhs, rel, rhs = re.split(r"(<=|>=|=)", eq)
                code = compile(f"({_python(lhs)}) - ({_python(rhs)})", "<eq>", "eval")
                equations.append((lambda point, code=code: eval(code, {**env, **point}), rel,
                                  kind[0]))
    return env, variables, equations


def _random_points(variables, n=3, seed=7):
    rng = random.Random(seed)
    return [{name: rng.uniform(-2, 2) for name in variables} for _ in range(n)]


def _value(system, expr, point):
    subs = {s: sympy.Float(float(v), 30) for s, v in system.constant_values().items()}
    subs.update({sympy.Symbol(k): sympy.Float(v, 30) for k, v in point.items()})
    return float(sympy.N(expr.xreplace(subs), 30))


def _close(a, b, tol=1e-9):
    return abs(a - b) <= tol * max(1.0, abs(a), abs(b))


# ------------------------------------------------------------ the corpus

@pytest.mark.parametrize("name", STANDALONE)
def test_standalone_file_imports_as_the_file_says(corpus, name):
    text = (corpus / name).read_text(encoding="utf-8")
    _, variables, equations = read_independently(text)
    system = _import(corpus / name)
    assert [(v.name, v.block) for v in system.variables] == [(n, b) for n, _, _, b in variables]
    for v, (_, lo, hi, _) in zip(system.variables, variables):
        assert _close(float(v.lo), lo) and _close(float(v.hi), hi)
    assert [(e.relation, e.block) for e in system.equations] == [(r, b) for _, r, b in equations]
    for point in _random_points([v.name for v in system.variables]):
        for e, (residual, _, _) in zip(system.equations, equations):
            assert _close(_value(system, e.expr, point), residual(point))


@pytest.mark.parametrize("name", STANDALONE)
def test_reemitted_system_equals_the_original(corpus, name):
    """import -> cuik -> import again: same variables, ranges, blocks; same equations."""
    text = (corpus / name).read_text(encoding="utf-8")
    _, variables, equations = read_independently(text)
    emitted = render_target(_import(corpus / name), "cuik", TargetOptions(source_name=name))
    again = compile_text(emitted, "again.cuik")
    assert [(v.name, v.block) for v in again.variables] == [(n, b) for n, _, _, b in variables]
    for v, (_, lo, hi, _) in zip(again.variables, variables):
        # the printer rounds outward where a bound is not a double
        assert float(v.lo) <= lo + 1e-15 * abs(lo) and _close(float(v.lo), lo, 1e-15)
        assert float(v.hi) >= hi - 1e-15 * abs(hi) and _close(float(v.hi), hi, 1e-15)
    assert [(e.relation, e.block) for e in again.equations] == [(r, b) for _, r, b in equations]
    for point in _random_points([v.name for v in again.variables]):
        for e, (residual, _, _) in zip(again.equations, equations):
            assert _close(_value(again, e.expr, point), residual(point))
    # one equation a line, expanded monomials: no parentheses except function items
    for line in emitted.splitlines():
        if line.rstrip().endswith(";") or "; " in line:
            body = line.split("%")[0]
            assert not re.search(r"(?<![A-Za-z])\(", body), line


def _same_system(a, b, exact=True):
    """Same variables (names, exact ranges) and the same equations after the constants."""
    assert [v.name for v in a.variables] == [v.name for v in b.variables]
    for va, vb in zip(a.variables, b.variables):
        assert sympy.simplify(va.lo - vb.lo) == 0 and sympy.simplify(va.hi - vb.hi) == 0, va.name
    assert len(a.equations) == len(b.equations)
    ca, cb = a.constant_values(), b.constant_values()
    for ea, eb in zip(a.equations, b.equations):
        assert ea.relation == eb.relation
        diff = sympy.expand(ea.expr.xreplace(ca) - eb.expr.xreplace(cb))
        assert diff == 0 or sympy.nsimplify(diff) == 0, (ea.expr, eb.expr)


@pytest.mark.parametrize("name", [
    pytest.param(n, marks=pytest.mark.xfail(strict=True, raises=MbslError, reason=MBS_LIMITS[n]))
    if n in MBS_LIMITS else n for n in STANDALONE])
def test_mbs_translation_compiles_back_to_the_same_system(corpus, name, tmp_path):
    system = _import(corpus / name)
    text = render_target(system, "mbs", TargetOptions(source_name=name))
    path = tmp_path / (Path(name).stem + ".mbs")
    path.write_text(text, encoding="utf-8")
    back = compile_file(str(path))
    _same_system(system, back)
    assert [c.name for c in back.constants] == [c.name for c in system.constants]
    for ca, cb in zip(system.constants, back.constants):
        assert sympy.simplify(ca.value - cb.value) == 0, ca.name


@pytest.mark.parametrize("name", sorted(MBS_LIMITS))
def test_mbs_translation_says_what_needs_editing(corpus, name):
    text = render_target(_import(corpus / name), "mbs", TargetOptions(source_name=name))
    assert "# EDIT BEFORE COMPILING:" in text
    assert ("cos(ts)" in text) == ("simple" in name)
    assert ("point range" in text) == ("3RPR" in name)


@pytest.mark.parametrize("name", sorted(FRAGMENTS))
def test_fragment_gets_a_located_error(corpus, name, mbslc):
    line, column, message = FRAGMENTS[name]
    with pytest.raises(MbslError) as info:
        _import(corpus / name)
    span = info.value.span
    assert (span.line, span.column) == (line, column)
    assert message in info.value.message
    path = str(corpus / name)
    code, out, err = mbslc(path)
    assert code == 1 and out == ""
    assert err.startswith(f"{path}:{line}:{column}: error: ")
    assert message in err.splitlines()[0]
    assert "Traceback" not in err


@pytest.mark.parametrize("name", STANDALONE)
def test_every_target_renders_an_imported_system(corpus, name):
    system = _import(corpus / name, wrt=(_import(corpus / name).variables[0].name,))
    for target in sorted(TARGETS):
        if target == "mbs":
            continue  # covered above (its limits are known)
        assert render_target(system, target, TargetOptions(source_name=name))


def test_rank_conditions_of_a_function_of_a_variable_match_finite_differences(corpus):
    """SingFree__simple has cos(ts), sin(ts): the d/d ts row is checked numerically."""
    system = _import(corpus / "SingFree__simple.cuik", wrt=("q1",))
    rank = system.rank
    phi = [system.equations[row] for _, row in rank.multipliers]
    rows = {e.note: e for e in system.equations if e.kind == "rank"}
    rng = random.Random(3)
    point = {v.name: rng.uniform(-1, 1) for v in system.variables}
    h = 1e-6
    for z in rank.z:
        if f"d/d {z}" not in rows:
            continue
        row = rows[f"d/d {z}"]
        up, down = dict(point), dict(point)
        up[z] += h
        down[z] -= h
        expected = sum(point[xi] * (_value(system, e.expr, up) - _value(system, e.expr, down))
                       / (2 * h) for (xi, _), e in zip(rank.multipliers, phi))
        assert abs(_value(system, row.expr, point) - expected) < 1e-6


# --------------------------------------------------------- the 3R of the report

def test_report_3r_phi_with_wrt_gives_the_system_of_three_r_mbs():
    imported = _import(INPUTS / "three_r_phi.cuik", wrt=("x", "y"))
    compiled = compile_example("three_r")
    assert imported.rank.z == compiled.rank.z
    assert imported.rank.multipliers == compiled.rank.multipliers
    # the report writes some equations with the opposite sign: compare up to it
    ca, cb = imported.constant_values(), compiled.constant_values()
    assert [v.name for v in imported.variables] == [v.name for v in compiled.variables]
    for va, vb in zip(imported.variables, compiled.variables):
        assert sympy.simplify(va.lo - vb.lo) == 0 and sympy.simplify(va.hi - vb.hi) == 0
    signs = {}
    for k, (ea, eb) in enumerate(zip(imported.equations, compiled.equations)):
        a, b = sympy.expand(ea.expr.xreplace(ca)), sympy.expand(eb.expr.xreplace(cb))
        if ea.kind == "kinematic" and eb.kind != "rank" and eb.kind != "norm":
            assert sympy.expand(a - b) == 0 or sympy.expand(a + b) == 0, k
            signs[k] = 1 if sympy.expand(a - b) == 0 else -1
    # flipping the sign of equation k flips its multiplier: xi -> -xi gives back the rank rows
    flip = {sympy.Symbol(xi): signs[row] * sympy.Symbol(xi)
            for xi, row in imported.rank.multipliers}
    for ea, eb in zip(imported.equations, compiled.equations):
        if eb.kind in ("rank", "norm"):
            assert ea.note == eb.note
            assert sympy.expand(ea.expr.xreplace(flip).xreplace(ca) - eb.expr.xreplace(cb)) == 0
    assert imported.n_equations == 24 and imported.n_variables == 25


def test_three_r_phi_translation_compiles_back(tmp_path):
    system = _import(INPUTS / "three_r_phi.cuik")
    path = tmp_path / "three_r_phi.mbs"
    path.write_text(render_target(system, "mbs", TargetOptions(source_name="three_r_phi.cuik")))
    _same_system(system, compile_file(str(path)))


@pytest.mark.parametrize("name", ["three_r", "planar_stewart", "five_bar", "slider_crank", "two_r"])
def test_mbs_translation_of_a_compiled_example_compiles_back(name, tmp_path):
    """Angles, limits and rank conditions come out as plain variables and equations."""
    system = compile_example(name)
    path = tmp_path / f"{name}_flat.mbs"
    path.write_text(render_target(system, "mbs", TargetOptions(source_name=f"{name}.mbs")))
    _same_system(system, compile_file(str(path)))


# ------------------------------------------------------------- golden files

@pytest.mark.parametrize("name,target,wrt", [
    ("blocks", "cuik", None), ("blocks", "cuik", ("x", "y")), ("blocks", "mbs", None),
    ("three_r_phi", "mbs", None), ("inequality", "cuik", ("x",)),
])
def test_golden(golden, name, target, wrt):
    system = _import(INPUTS / f"{name}.cuik", wrt=wrt)
    text = render_target(system, target, TargetOptions(source_name=f"{name}.cuik"))
    assert text == render_target(_import(INPUTS / f"{name}.cuik", wrt=wrt), target,
                                 TargetOptions(source_name=f"{name}.cuik"))  # byte-identical
    suffix = "_wrt_" + "_".join(wrt) if wrt else ""
    golden(f"import/{name}{suffix}.out.{target}", text)


def test_blocks_are_kept_and_cuik_section_order_holds():
    system = _import(INPUTS / "blocks.cuik", wrt=("x", "y"))
    assert [(v.name, v.block) for v in system.variables if v.kind == "var"] == [
        ("x", "SYSTEM"), ("y", "SYSTEM"), ("w", "DUMMY"), ("th", "SECONDARY"), ("z", "SYSTEM"),
        ("p", "CARTESIAN")]
    text = render_target(system, "cuik", TargetOptions())
    headers = re.findall(r"^\[([A-Z ]+)\]$", text, re.M)
    assert headers == ["CONSTANTS", "SYSTEM VARS", "DUMMY VARS", "SECONDARY VARS", "SYSTEM VARS",
                       "CARTESIAN VARS", "SYSTEM VARS", "SYSTEM EQS", "COORD EQS", "DUMMY EQS"]
    # the rank conditions (appended last) are printed in [SYSTEM EQS], before COORD and DUMMY
    system_eqs = text.split("\n[SYSTEM EQS]\n")[1].split("\n[COORD EQS]\n")[0]
    assert "xi1^2 + xi2^2" in system_eqs


def test_constants_are_exact_and_keep_their_names():
    system = _import(INPUTS / "blocks.cuik")
    values = {c.name: c.value for c in system.constants}
    assert values == {"L": 2, "h": sympy.Rational(1, 2), "ang": sympy.pi / 6,
                      "k": sympy.Rational(3, 2)}
    eq = system.equations[0]
    assert sympy.Symbol("L") in eq.expr.free_symbols  # a constant stays a symbol


# ------------------------------------------------------------- inequalities

def test_inequalities_stay_out_of_phi_and_in_the_output(mbslc):
    system = _import(INPUTS / "inequality.cuik", wrt=("x",))
    assert [e.relation for e in system.equations[:3]] == ["=", "=", "<="]
    assert system.rank.n_phi == 2
    assert [row for _, row in system.rank.multipliers] == [0, 1]
    path = str(INPUTS / "inequality.cuik")
    code, out, _ = mbslc(path, "--wrt", "x")
    assert code == 0
    assert "y - 1 <= 0;  % inequality: a constraint, not part of Phi" in out
    assert "not part of Phi, so no multiplier" in out.splitlines()[3]
    code, out, _ = mbslc("check", path, "--wrt", "x")
    assert code == 0 and "inequalities: 1" in out and "not part of Phi" in out


def test_mbs_target_refuses_an_inequality(mbslc):
    path = str(INPUTS / "inequality.cuik")
    code, out, err = mbslc(path, "--target", "mbs")
    assert code == 1 and out == ""
    assert err == (f"{path}:13:1: error: MBSL has no inequalities: this '<=' constraint cannot be "
                   "translated (drop it by hand, or keep the system in CUIK form)\n"
                   "   13 | y <= 1;\n"
                   "      | ^~~~~~~\n")


# --------------------------------------------------------------- CLI dispatch

def test_from_option_and_extension(mbslc, tmp_path):
    src = (INPUTS / "inequality.cuik").read_text()
    other = tmp_path / "circle.txt"
    other.write_text(src)
    code, _, err = mbslc(str(other))  # not .cuik: read as MBSL, which fails
    assert code == 1 and "error" in err
    code, out, err = mbslc(str(other), "--from", "cuik")
    assert code == 0, err
    code, out2, _ = mbslc(str(INPUTS / "inequality.cuik"))
    assert out.split("\n", 1)[1] == out2.split("\n", 1)[1]


def test_simplify_is_accepted_and_changes_nothing(mbslc):
    path = str(INPUTS / "blocks.cuik")
    assert mbslc(path, "--wrt", "x,y", "--simplify")[1] == mbslc(path, "--wrt", "x,y")[1]


def test_wrt_errors(mbslc):
    path = str(INPUTS / "blocks.cuik")
    code, _, err = mbslc(path, "--wrt", "q")
    assert code == 1 and "--wrt names 'q', which is not a variable of the file" in err
    code, _, err = mbslc(path, "--wrt", "L")
    assert code == 1 and "'L', which is a constant" in err


# -------------------------------------------------------- errors, as text

ERRORS = [
    ("[SYSTEM VARS]\nx : [1, 0]\n[SYSTEM EQS]\nx = 0;\n",
     "2:5: error: the range of 'x' is reversed: 1 > 0 (CUIK needs lo <= hi)\n"
     "    2 | x : [1, 0]\n"
     "      |     ^~~~~~\n"),
    ("[CONSTANTS]\na := 2;\n[SYSTEM VARS]\nx : [0, 1]\n[SYSTEM EQS]\nx = a;\n",
     "2:7: error: no ';' after a constant definition: CUIK refuses it\n"
     "    2 | a := 2;\n"
     "      |       ^\n"),
    ("[SYSTEM VARS]\nx : [0, 1]\n[SYSTEM EQS]\n(x + 1)^2 = 0;\n",
     "4:1: error: parentheses are refused in a CUIK equation: write it expanded, as a sum of "
     "monomials\n"
     "    4 | (x + 1)^2 = 0;\n"
     "      | ^~~~~~~\n"),
    ("[SYSTEM VARS]\nx : [0, 1]\n[SYSTEM EQS]\nx*-2 = 1;\n",
     "4:3: error: a sign inside a monomial ('x*-2', 'x - -y') is refused by CUIK: fold it into "
     "the coefficient\n"
     "    4 | x*-2 = 1;\n"
     "      |   ^~\n"),
    # a header that swallows the rest of the file, where an equation goes on: the
    # header alone is named and underlined (the fuzz test found the whole rest)
    ("[SYSTEM VARS]\nx : [0, 1]\n[SYSTEM EQS]\nx\n[NON DYNAMIC VARS]\n dum : [0, 1]\n",
     "5:1: error: unexpected '[NON DYNAMIC VARS]'; expected an operator, '=', '<=' or '>=', "
     "'(', ':', ':=' or '~'\n"
     "    5 | [NON DYNAMIC VARS]\n"
     "      | ^~~~~~~~~~~~~~~~~~\n"),
    ("[SYSTEM VARS]\nlength : [0, 1]\n[SYSTEM EQS]\nlenght^2 = 1;\n",
     "4:1: error: undeclared identifier 'lenght'; did you mean 'length'?\n"
     "    4 | lenght^2 = 1;\n"
     "      | ^~~~~~\n"),
]


@pytest.mark.parametrize("text,expected", ERRORS)
def test_error_text(text, expected, tmp_path, mbslc):
    path = tmp_path / "bad.cuik"
    path.write_text(text)
    code, out, err = mbslc(str(path))
    assert (code, out) == (1, "")
    assert err == f"{path}:{expected}"


FIRST_LINES = [
    # constructs the IR cannot hold
    ("[SYSTEM VARS]\nx : [0, 1]\n[SYSTEM EQS]\nTX(x)*RZ(x) = ID;\n",
     "4:1: error: matrix equations (TX(...)) are not supported"),
    ("[SYSTEM VARS]\nx : [0, 1]\n[SYSTEM EQS]\nDIFF(x) = 0;\n",
     "4:1: error: DIFF(...) is not supported"),
    ("[SYSTEM VARS]\nx : [0, 1]\n[SYSTEM EQS]\nx = 0;\n[SEARCH]\n  MIN x^2;\n",
     "6:3: error: [SEARCH] MIN (a polynomial to minimise) is not supported"),
    ("[SYSTEM VARS]\nx : [0, 1]\n[SYSTEM EQS]\nx = 0;\n[VELOCITY EQS]\nx = 1;\n",
     "5:1: error: the section [VELOCITY EQS] is not supported"),
    ("[SYSTEM VARS]\na ~ [-PI, PI]\n[SYSTEM EQS]\na = 0;\n",
     "2:1: error: circular range 'a ~ [...]' is not supported"),
    ("[SYSTEM VARS]\nx : [0, 1]\n[SYSTEM EQS]\nsqrt(x) = 1;\n",
     "4:1: error: SQRT() of a variable is refused in a CUIK equation"),
    ("[SYSTEM VARS]\nx : [0, 1]\ny : [0, 1]\n[SYSTEM EQS]\ncos(x*y) = 1;\n",
     "5:5: error: the argument of COS() in an equation must be a single variable"),
    ("[SYSTEM VARS]\nx : [-INF, INF]\n[SYSTEM EQS]\nx = 0;\n",
     "2:7: error: INF is not supported"),
    # what CUIK refuses
    ("[SYSTEM VARS]\nx : [0, 1]\n[SYSTEM EQS]\nx^y = 1;\n",
     "4:3: error: the exponent in a CUIK equation must be a non-negative integer literal"),
    ("[SYSTEM VARS]\nx : [0, 1]\n[SYSTEM EQS]\nx/2 = 1;\n",
     "4:1: error: division is refused in a CUIK equation"),
    ("[SYSTEM VARS]\nx : [0, 1]\n[SYSTEM EQS]\nx < 1;\n",
     "4:1: error: '<' is refused by CUIK: an equation uses =, <= or >="),
    ("% {braces}\n[SYSTEM VARS]\nx : [0, 1]\n[SYSTEM EQS]\nx = 1;\n",
     "1:3: error: the character '{' is refused by CUIK anywhere in the file"),
    ("[SYSTEM VARS]\ntx : [0, 1]\n[SYSTEM EQS]\ntx = 1;\n",
     "2:1: error: 'tx' is a CUIK keyword and cannot name a variable"),
    ("[SYSTEM VARS]\n_x : [0, 1]\n",
     "2:1: error: the name '_x' starts with '_', which CUIK refuses"),
    ("[SYSTEM VARS]\nx : [0, 1]\nx : [0, 2]\n",
     "3:1: error: 'x' is already declared (as a variable)"),
    ("[SYSTEM VARS]\nx : [0, 1]\n[SYSTEM EQS]\nx = 1\n",
     "4:6: error: unexpected end of file; expected"),
    ("[SYSTEM VARS]\nx : [0, 1]\n[SYSTEM EQS]\nx = 1\ny = 2;\n",
     "5:1: error: unexpected 'y'; the equation before it needs a ';'"),
    ("[SYSTEM VARS]\nx : [0, 1]\n[SYSTEM EQS]\nx = 1.;\n",
     "4:6: error: unexpected '.': CUIK numbers have no trailing dot"),
    ("[SYSTEM VARS]\nx : [0, 1]\n[SYSTEM EQS]\nx = 1; /* open\n",
     "4:8: error: unterminated comment"),
    ("[SYSTEM VARS]\nx : [0, 1]\n[CONSTANTS]\na := 1\n",
     "3:1: error: [CONSTANTS] must come first and at most once"),
    ("[SYSTEM VARS]\nx : [0, 1]\n[DUMMY EQS]\nx = 1;\n[SYSTEM EQS]\nx = 0;\n",
     "5:1: error: [SYSTEM EQS] cannot come after [DUMMY EQS]"),
    ("[SYSTEM VARS]\nx : [0, 1]\n[SYSTEM EQS]\nx = 1;\n[SYSTEM VARS]\ny : [0, 1]\n",
     "5:1: error: [SYSTEM VARS] cannot come after [SYSTEM EQS]"),
    ("[SYSTEM VARS]\nx : [0, 1]\nx = 1;\n",
     "3:1: error: an equation in [SYSTEM VARS]; it belongs in an [... EQS] section"),
    ("x : [0, 1]\n",
     "1:1: error: a variable range before any section header"),
    ("[SYSTEM  VARS]\nx : [0, 1]\n",
     "1:1: error: section header [SYSTEM  VARS]: CUIK matches headers literally, with one space"),
    ("[FOO]\n", "1:1: error: unknown section [FOO]"),
    ("[CONSTANTS]\na := 1/0\n", "2:8: error: division by zero"),
    ("[CONSTANTS]\na := sqrt(-1)\n", "2:6: error: SQRT(...) has no real finite value"),
    ("[SYSTEM VARS]\nx : [0, 1]\n[SYSTEM EQS]\nfoo(x) = 1;\n",
     "4:1: error: unknown function 'foo'"),
    ("[CONSTANTS]\na := 1\n", "1:1: error: the file has no equations"),
]


@pytest.mark.parametrize("text,first", FIRST_LINES)
def test_error_first_line(text, first, tmp_path, mbslc):
    path = tmp_path / "bad.cuik"
    path.write_text(text)
    code, out, err = mbslc(str(path))
    assert (code, out) == (1, ""), err
    assert err.startswith(f"{path}:{first}"), err
    assert "Traceback" not in err


# ------------------------------------------------ numbers out of range
# The MBSL front end's rule, on every numeral, before any conversion: an exponent of
# eight digits was 45 s of exact arithmetic, 1e5000 a traceback, 1e400 a 401-digit
# coefficient and 1e-400 a term that vanished (the equation became -1 = 0).

NUMBERS = [
    ("[SYSTEM EQS]", "0.31e30853482*x = 1;", 1, "0.31e30853482"),
    ("[SYSTEM EQS]", "1e5000*x = 1;", 1, "1e5000"),
    ("[SYSTEM EQS]", "1e400*x = 1;", 1, "1e400"),
    ("[SYSTEM EQS]", "1e-400*x = 1;", 1, "1e-400"),
    ("[SYSTEM EQS]", "x = 2*1E-999;", 7, "1E-999"),
    ("[SYSTEM VARS]", "y : [-1e400, 1]", 7, "1e400"),
    ("[SYSTEM VARS]", "y : [0, 0.31e30853482]", 9, "0.31e30853482"),
    ("[CONSTANTS]", "a := 1e-400", 6, "1e-400"),
    ("[CONSTANTS]", "a := 2*0.31e30853482", 8, "0.31e30853482"),
]


def _with_entry(section: str, entry: str) -> str:
    parts = {"[CONSTANTS]": "", "[SYSTEM VARS]": "x : [0, 1]\n", "[SYSTEM EQS]": "x = 0.5;\n"}
    parts[section] = entry + "\n"
    return "".join(f"{h}\n{body}" for h, body in parts.items() if body)


@pytest.mark.parametrize("section,entry,column,number", NUMBERS)
def test_number_out_of_range_is_a_located_error_in_constant_time(section, entry, column,
                                                                  number, tmp_path, mbslc):
    text = _with_entry(section, entry)
    line = text.splitlines().index(entry) + 1
    path = tmp_path / "n.cuik"
    path.write_text(text)
    start = time.process_time()  # CPU time: a busy machine does not make it fail
    code, out, err = mbslc(str(path))
    seconds = time.process_time() - start
    assert (code, out) == (1, ""), err
    assert err == (f"{path}:{line}:{column}: error: the number {number} is out of range: "
                   "numbers must lie between 1e-300 and 1e300\n"
                   f"{line:>5} | {entry}\n"
                   f"      | {' ' * (column - 1)}^{'~' * (len(number) - 1)}\n")
    assert seconds < 0.5, f"{seconds:.2f} s"


def test_numbers_at_the_bounds_are_read_exactly(tmp_path):
    path = tmp_path / "b.cuik"
    path.write_text("[CONSTANTS]\na := 1e300\nb := 1e-300\n[SYSTEM VARS]\nx : [0, 1]\n"
                    "[SYSTEM EQS]\n1e-300*x = 0;\n0*x + x = 0;\n")
    system = _import(path)
    assert dict(system.constant_values()) == {sympy.Symbol("a"): sympy.Integer(10) ** 300,
                                              sympy.Symbol("b"): sympy.Integer(10) ** -300}
    assert system.equations[0].expr == sympy.Symbol("x") / sympy.Integer(10) ** 300


@pytest.mark.parametrize("entry,column,message", [
    # the numbers of a monomial or a constant, multiplied out or raised to a power
    ("10^400*x = 1;", 1, "the value of this power is too large (beyond 1e300)"),
    ("2^100000*x = 1;", 1, "the value of this power is too large (beyond 1e300)"),
    ("0.5^2000*x = 1;", 1, "the value of this power is too small (below 1e-300)"),
    ("1.0001^100000*x = 1;", 1, "the value of this power is too long to compute "
                             "exactly (about 400005 digits; at most 1000)"),
    ("1e200*1e200*x = 1;", 1, "the coefficient of this monomial is too large "
                           "(beyond 1e300)"),
    ("x*1e-200*1e-200 = 1;", 1, "the coefficient of this monomial is too small "
                             "(below 1e-300)"),
    ("a := 10^(10^300)", 6, "the value of this power is too large (beyond 1e300)"),
    ("a := (1e-300*1e-300)^(10^300)", 6, "the value of this power is too small "
                                      "(below 1e-300)"),
    ("a := 2^(2^(2^(2^5)))", 9, "the value of this power is too large"),
    ("a := 1e300*1e300", 6, "this constant is too large (beyond 1e300)"),
    ("a := 10^400", 6, "the value of this power is too large (beyond 1e300)"),
    ("a := 1" + "0" * 1200, 6, "the number 100000000000... has 1201 digits: numbers "
                            "have at most 1000"),
])
def test_products_and_powers_of_numbers_keep_the_range(entry, column, message, tmp_path,
                                                        mbslc):
    section = "[CONSTANTS]" if ":=" in entry else "[SYSTEM EQS]"
    text = _with_entry(section, entry)
    line = text.splitlines().index(entry) + 1
    path = tmp_path / "p.cuik"
    path.write_text(text)
    start = time.process_time()
    code, out, err = mbslc(str(path))
    assert time.process_time() - start < 0.5
    assert (code, out) == (1, ""), err
    assert err.startswith(f"{path}:{line}:{column}: error: {message}"), err


def test_constant_only_equation_is_dropped_with_a_warning(tmp_path, mbslc):
    path = tmp_path / "c.cuik"
    path.write_text("[CONSTANTS]\na := 1\n[SYSTEM VARS]\nx : [0, 1]\n"
                    "[SYSTEM EQS]\na = 1;\nx = a;\n")
    code, out, err = mbslc(str(path))
    assert code == 0
    assert err.startswith(f"{path}:6:1: warning: this equation has no variables: CUIK drops it")
    assert out.count(" = 0;") == 1


def test_search_depth_first_is_dropped_with_a_warning(tmp_path, mbslc):
    path = tmp_path / "s.cuik"
    path.write_text("[SYSTEM VARS]\nx : [0, 1]\n[SYSTEM EQS]\nx = 0.5;\n[SEARCH]\nDEPTH FIRST\n")
    code, out, err = mbslc(str(path))
    assert code == 0 and "[SEARCH]" not in out
    assert err.startswith(f"{path}:6:1: warning: [SEARCH] DEPTH FIRST is a solver setting")


def test_latin1_comment_is_read(tmp_path):
    path = tmp_path / "l.cuik"
    path.write_bytes("% articulació\n[SYSTEM VARS]\nx : [0, 1]\n[SYSTEM EQS]\nx = 0.5;\n"
                     .encode("latin-1"))
    assert _import(path).variable_names() == ("x",)


def test_case_insensitive_keywords_and_headers(tmp_path):
    path = tmp_path / "k.cuik"
    path.write_text("[constants]\na := Pi/2\nb := SIN(a)\n[system vars]\nx : [0, 1]\n"
                    "[System Eqs]\nb*x - COS(x) = 0;\n")
    system = _import(path)
    assert system.constants[1].value == 1
    assert system.equations[0].expr == sympy.Symbol("b") * sympy.Symbol("x") \
        - sympy.cos(sympy.Symbol("x"))


def test_mbs_translation_renames_mbsl_reserved_words(tmp_path):
    path = tmp_path / "words.cuik"
    path.write_text("[CONSTANTS]\ndeg := 2\nvar := deg*3\n[SYSTEM VARS]\neq : [0, var]\n"
                    "in : [-1, 1]\n[SYSTEM EQS]\neq^2 + in*deg = var;\n")
    system = _import(path)
    text = render_target(system, "mbs", TargetOptions(source_name="words.cuik"))
    assert "const var_ = deg_*3" in text and "var eq_ in [0, 6]" in text
    assert "# renamed: in is written in_" in text
    out = tmp_path / "words.mbs"
    out.write_text(text)
    back = compile_file(str(out))
    renamed = {sympy.Symbol(n + "_"): sympy.Symbol(n) for n in ("deg", "var", "eq", "in")}
    assert [v.name for v in back.variables] == ["eq_", "in_"]
    expected = system.equations[0].expr.xreplace(system.constant_values())
    got = back.equations[0].expr.xreplace(back.constant_values()).xreplace(renamed)
    assert sympy.expand(expected - got) == 0


def test_a_long_sum_imports(tmp_path, mbslc):
    """A sum is read in a loop: 3000 terms do not exhaust the recursion limit."""
    path = tmp_path / "long.cuik"
    path.write_text("[SYSTEM VARS]\nx : [0, 1]\ny : [0, 1]\n\n[SYSTEM EQS]\ny = "
                    + "+".join(["x"] * 3000) + ";\n", encoding="utf-8")
    code, out, err = mbslc(str(path))
    assert (code, err) == (0, "")
    assert "-3000*x + y = 0;" in out


def test_a_point_range_variable_is_not_part_of_z(tmp_path):
    """r : [0, 0] is a constant for the rank conditions: no column of dPhi_z, no rank row."""
    from mbsl.driver import compile_file
    from mbsl.passes import Options

    path = tmp_path / "point.cuik"
    path.write_text("[SYSTEM VARS]\nx : [-2, 2]\ny : [-2, 2]\nr : [0, 0]\n\n[SYSTEM EQS]\n"
                    "x^2 + y^2 + r*x = 1;\n", encoding="utf-8")
    system = compile_file(str(path), Options(wrt=("x",)))
    assert system.rank.z == ("y",)
    assert [e.note for e in system.equations if e.kind == "rank"] == ["d/d y"]


@pytest.mark.parametrize("name", STANDALONE)
def test_every_emitted_corpus_system_passes_the_format_checker(corpus, name):
    """Re-emitted, and with the rank conditions of its first two variables: CUIK would read it."""
    import cuik_checker

    plain = _import(corpus / name)
    wrt = tuple(v.name for v in plain.variables[:2])
    for system in (plain, _import(corpus / name, wrt=wrt)):
        text = render_target(system, "cuik", TargetOptions(source_name=name))
        assert cuik_checker.check(text) == [], name


def test_deep_nesting_is_a_located_error_not_a_crash(tmp_path, mbslc):
    path = tmp_path / "deep.cuik"
    path.write_text("[CONSTANTS]\nk := " + "(" * 1500 + "1" + ")" * 1500
                    + "\n\n[SYSTEM VARS]\nx : [0, 1]\n\n[SYSTEM EQS]\nx = k;\n", encoding="utf-8")
    code, out, err = mbslc(str(path))
    assert (code, out) == (1, "")
    assert err.splitlines()[0] == (f"{path}:2:1: error: this statement is nested too deeply: "
                                   "more than 200 levels of parentheses, signs, products or "
                                   "powers; split it")
