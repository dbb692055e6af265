"""The cuik target: golden files, conformance, determinism, safe names, the monomial split.

Every .cuik text these tests produce goes through the independent checker
(tests/cuik_checker.py), simplifier simulation included.
"""

from __future__ import annotations

import json
import re
import math
import os
import subprocess
import sys

import numpy as np
import pytest
import sympy

from conftest import EXAMPLE_NAMES, EXAMPLES, ROOT, compile_example
from cuik_checker import check, parse
from mbsl.driver import compile_text
from mbsl.passes import monomials
from mbsl.targets import TARGETS, TargetOptions, prepare, render
from mbsl.targets.cuik import declared_order


def assert_conforms(text: str) -> None:
    problems = check(text, simulate=True)
    assert problems == [], "\n".join(map(str, problems)) + "\n" + text


# ------------------------------------------------------------ mechanisms
# A rank condition that is a single monomial: d/dx of x^2*y is 2*x*y*xi1,
# d/dy is x^2*xi1 (the only equation holding x and y).
RANK_MONOMIAL = """\
mechanism rank_monomial
var x in [-2, 2], y in [-2, 2], z in [-2, 2]
eq x^2*y + z^2 = 1
singular wrt z
"""

# A kinematic equation that is a single monomial.
XYZ = """\
mechanism xyz
var x in [0.5, 2], y in [0.5, 2], z in [0.1, 4]
eq x*y*z = 1
"""

# One monomial for CUIK only after merging: l1*x^2*y + l2*x^2*y is (l1 + l2)*x^2*y,
# and k*x vanishes with k = 0.
MERGED = """\
mechanism merged
const l1 = 1, l2 = 2, k = 0
var x in [-2, 2], y in [-2, 2], z in [-2, 2]
eq z = l1*x^2*y + l2*x^2*y + k*x
singular wrt z
"""

# One monomial for CUIK only after its simplifier fixes u = 0.5 from 2*u = 1.
FIXED = """\
mechanism fixed
var x in [0.5, 2], y in [0.5, 2], z in [0.1, 4], u in [0, 1]
eq x*y*z + u = 1
eq 2*u = 1
"""

KEYWORDS = """\
mechanism kw
const Sqrt = 2, tx_ = 1
var tx in [-3, 3], id in [-3, 3]
angle Pi as (Cos, Sin)
eq tx = Sqrt*cos(Pi) + tx_
eq id = Sqrt*sin(Pi)
output tx, id
singular wrt outputs
"""

MECHANISMS = {"rank_monomial": RANK_MONOMIAL, "xyz": XYZ, "merged": MERGED,
              "fixed": FIXED,
              "kw": KEYWORDS}


def write(tmp_path, name):
    path = tmp_path / f"{name}.mbs"
    path.write_text(MECHANISMS[name], encoding="utf-8")
    return path


# ----------------------------------------------------------- golden files
GOLDEN_CASES = [(name, name, ()) for name in EXAMPLE_NAMES] + [
    ("planar_stewart_simplify", "planar_stewart", ("--simplify",)),
    ("three_r_simplify", "three_r", ("--simplify",)),
    ("five_bar_wrt_xy", "five_bar", ("--wrt", "x,y")),
]


@pytest.mark.parametrize("golden_name, example, args", GOLDEN_CASES,
                         ids=[c[0] for c in GOLDEN_CASES])
def test_golden_examples(mbslc, golden, golden_name, example, args):
    code, out, err = mbslc(str(EXAMPLES / f"{example}.mbs"), *args)
    assert code == 0, err
    assert_conforms(out)
    golden(f"cuik/{golden_name}.cuik", out)


def test_golden_wrt_none(mbslc, golden, tmp_path):
    """two_r with 'singular wrt none' in the file: Phi only, and the same as --wrt none."""
    path = tmp_path / "two_r.mbs"
    text = (EXAMPLES / "two_r.mbs").read_text(encoding="utf-8")
    assert "singular wrt outputs" in text
    path.write_text(text.replace("singular wrt outputs", "singular wrt none"), encoding="utf-8")
    code, out, err = mbslc(str(path))
    assert code == 0, err
    assert_conforms(out)
    golden("cuik/two_r_wrt_none.cuik", out)
    cuik, _ = parse(out)
    assert not any(v.name.startswith("xi") for v in cuik.variables)
    assert len(cuik.equations) == 4  # two kinematic equations and two circles
    original = tmp_path / "original" / "two_r.mbs"
    original.parent.mkdir()
    original.write_text(text, encoding="utf-8")
    assert mbslc(str(original), "--wrt", "none") == (0, out, "")


@pytest.mark.parametrize("name", ["rank_monomial", "xyz", "merged", "fixed", "kw"])
def test_golden_mechanisms(mbslc, golden, tmp_path, name):
    code, out, err = mbslc(str(write(tmp_path, name)))
    assert code == 0, err
    assert_conforms(out)
    golden(f"cuik/{name}.cuik", out)


@pytest.mark.parametrize("example", EXAMPLE_NAMES)
@pytest.mark.parametrize("simplify", [False, True])
def test_every_example_conforms(example, simplify):
    system = compile_example(example, simplify=simplify)
    text = render(system, "cuik", TargetOptions(source_name=f"{example}.mbs"))
    assert_conforms(text)
    cuik, _ = parse(text)
    final = prepare(system, TARGETS["cuik"])
    assert len(cuik.equations) == final.n_equations
    assert [v.name for v in cuik.variables] == [v.name for v in declared_order(final)]
    assert sorted(v.name for v in cuik.variables) == sorted(final.variable_names())


@pytest.mark.parametrize("example", EXAMPLE_NAMES)
def test_variables_of_interest_are_declared_first(example):
    """The singular wrt set heads [SYSTEM VARS] (CUIK found more of the 3R arm's set with
    P first: benchmarks/README.md); the other variables keep the system's order."""
    system = prepare(compile_example(example), TARGETS["cuik"])
    cuik, _ = parse(render(system, "cuik"))
    names = [v.name for v in cuik.variables]
    wrt = list(system.wrt or ())
    assert names[:len(wrt)] == wrt
    assert all(v.section == "SYSTEM VARS" for v in cuik.variables[:len(wrt)])
    assert [n for n in names if n not in wrt] == \
        [n for n in system.variable_names() if n not in wrt]


def test_declared_order_keeps_the_blocks_of_an_imported_file():
    """x, y of interest in a file whose blocks interleave: they go to the head of the
    first SYSTEM block, every block stays where it was, and without wrt nothing moves."""
    from mbsl.driver import Options, compile_file
    from mbsl.targets.cuik import declared_order
    path = str(ROOT / "tests" / "golden" / "import" / "blocks.cuik")
    plain = compile_file(path)
    assert declared_order(plain) == plain.variables
    first = compile_file(path, Options(wrt=("x", "y")))
    assert declared_order(first) == first.variables  # already at the head
    system = compile_file(path, Options(wrt=("y", "z")))
    assert [v.name for v in system.variables][:6] == ["x", "y", "w", "th", "z", "p"]
    order = declared_order(system)
    assert [(v.name, v.block) for v in order][:6] == [
        ("y", "SYSTEM"), ("z", "SYSTEM"), ("x", "SYSTEM"), ("w", "DUMMY"),
        ("th", "SECONDARY"), ("p", "CARTESIAN")]
    assert order[6:] == system.variables[6:]
    # a file that opens with another block: the head of its first SYSTEM block
    moved = system.replace(variables=(system.variables[2],) + system.variables[:2]
                           + system.variables[3:])
    assert [v.name for v in declared_order(moved)][:4] == ["w", "y", "z", "x"]


def test_equations_equal_the_ir():
    """The printed equations are the IR's, constants substituted (exact up to 1e-15)."""
    for example in EXAMPLE_NAMES:
        system = prepare(compile_example(example, simplify=True), TARGETS["cuik"])
        cuik, _ = parse(render(system, "cuik"))
        values = system.constant_values()
        for eq, printed in zip(system.equations, cuik.equations):
            expr = sympy.expand(eq.expr.xreplace(values))
            poly = sympy.Poly(expr, *[v.symbol for v in system.variables])
            expected = {tuple(sorted((str(s), p) for s, p in zip(poly.gens, m) if p)):
                        float(c) for m, c in poly.terms()}
            assert set(expected) == set(printed.poly), (example, eq.expr)
            for m, c in expected.items():
                assert printed.poly[m] == pytest.approx(c, rel=1e-15, abs=1e-15)
            assert printed.relation == eq.relation


# ------------------------------------------------------------ determinism
DETERMINISM_FILES = [(str(EXAMPLES / f"{n}.mbs"), ()) for n in EXAMPLE_NAMES] + [
    (str(EXAMPLES / "planar_stewart.mbs"), ("--simplify",))]


def _run_cli(args, seed):
    env = dict(os.environ, PYTHONHASHSEED=str(seed))
    return subprocess.run([sys.executable, "-m", "mbsl.cli", *args], cwd=ROOT, env=env,
                          capture_output=True, check=False)


@pytest.mark.parametrize("target", sorted(TARGETS))
def test_byte_identical_across_hash_seeds(tmp_path, target):
    files = DETERMINISM_FILES + [(str(write(tmp_path, n)), ()) for n in ("kw", "rank_monomial")]
    for path, extra in files:
        a = _run_cli([path, "--target", target, *extra], 1)
        b = _run_cli([path, "--target", target, *extra], 4242)
        assert a.returncode == 0, a.stderr.decode()
        assert a.stdout, path
        assert a.stdout == b.stdout, f"{target} output of {path} depends on PYTHONHASHSEED"
        assert a.stderr == b.stderr
        assert str(tmp_path).encode() not in a.stdout, "absolute path in the output"


# ------------------------------------------------------------ safe names
def test_keyword_names_are_renamed_safely(mbslc, tmp_path):
    code, out, err = mbslc(str(write(tmp_path, "kw")))
    assert code == 0, err
    assert_conforms(out)
    cuik, _ = parse(out)
    names = [v.name for v in cuik.variables] + list(cuik.constants)
    for n in names:
        assert n.upper() not in {"TX", "PI", "SQRT", "ID", "COS", "SIN"}
    assert len(set(names)) == len(names)
    # tx_ is taken by a constant, so tx cannot become tx_
    assert "tx_" in cuik.constants and "tx__" in names
    assert "% renamed: tx is written tx__" in out
    # the system is the same after renaming back
    system = compile_text(KEYWORDS, "kw.mbs")
    back = {"tx__": "tx", "id_": "id", "Cos_": "Cos", "Sin_": "Sin"}
    values = {"Sqrt_": 2.0, "tx_": 1.0}
    assert cuik.constants == values
    for eq, printed in zip(system.equations, cuik.equations):
        expr = sympy.expand(eq.expr.xreplace(system.constant_values()))
        got = sympy.Add(*[c * sympy.Mul(*[sympy.Symbol(back.get(v, v))**p for v, p in m])
                          for m, c in printed.poly.items()])
        assert sympy.expand(got - expr) == 0


def test_keyword_constant_in_every_case(tmp_path, mbslc):
    path = tmp_path / "case.mbs"
    path.write_text("const PI_ = 1, pA = 2, Rx = 3\nvar Ze in [-1, 1], TR in [0, 9]\n"
                    "eq pA*Ze + Rx*TR = PI_\n", encoding="utf-8")
    code, out, err = mbslc(str(path))
    assert code == 0, err
    assert_conforms(out)


# -------------------------------------------------------- the monomial split
def _numeric(system):
    """(F, J, symbols): residual and Jacobian of the system, constants substituted."""
    values = system.constant_values()
    syms = [v.symbol for v in system.variables]
    exprs = [sympy.expand(e.expr.xreplace(values)) for e in system.equations]
    f = sympy.lambdify(syms, exprs, "numpy")
    j = sympy.lambdify(syms, sympy.Matrix(exprs).jacobian(syms), "numpy")
    return (lambda q: np.array(f(*q), dtype=float), lambda q: np.array(j(*q), dtype=float), syms)


def _project(F, J, q, steps=200):
    """Gauss-Newton (least squares for non-square systems) onto F = 0, or None."""
    for _ in range(steps):
        r = F(q)
        if np.max(np.abs(r)) < 1e-12:
            return q
        dq = np.linalg.lstsq(J(q), -r, rcond=None)[0]
        q = q + dq
        if not np.all(np.isfinite(q)) or np.max(np.abs(q)) > 1e6:
            return None
    return q if np.max(np.abs(F(q))) < 1e-9 else None


@pytest.mark.parametrize("name", ["rank_monomial", "xyz", "merged", "fixed"])
def test_monomial_split_keeps_the_solutions(tmp_path, name):
    unsplit = compile_text(MECHANISMS[name], f"{name}.mbs")
    split = monomials.run(unsplit)
    assert "monomials" in split.passes
    aux = [v for v in split.variables if v.kind == "aux"]
    assert aux and split.n_variables == unsplit.n_variables + len(aux)
    assert split.n_equations == unsplit.n_equations + len(aux)
    assert split.expected_dimension == unsplit.expected_dimension
    text = render(unsplit, "cuik")
    assert_conforms(text)
    # no aux equation or rewritten equation is itself refused
    variables = frozenset(v.symbol for v in split.variables)
    for eq in split.equations:
        assert not monomials.is_bad_monomial_equation(eq.expr, variables,
                                                      split.constant_values())

    # symbolically: w = its product turns the split system back into the unsplit one
    defs = {}
    for eq in split.equations:
        if eq.kind == "aux":
            (w,) = [s for s in eq.expr.free_symbols if s.name in {a.name for a in aux}]
            defs[w] = sympy.solve(eq.expr, w)[0]
    values = unsplit.constant_values()
    kept = [e for e in split.equations if e.kind != "aux"]
    for a, b in zip(unsplit.equations, kept):
        assert sympy.expand((a.expr - b.expr.xreplace(defs)).xreplace(values)) == 0

    # numerically: points of one system are points of the other
    F0, J0, s0 = _numeric(unsplit)
    F1, J1, s1 = _numeric(split)
    lift = sympy.lambdify(s0, [defs[sympy.Symbol(a.name)] for a in aux], "numpy")
    rng = np.random.default_rng(7)
    found0 = found1 = 0
    for _ in range(60):
        q = _project(F0, J0, rng.uniform(-1.5, 1.5, len(s0)))
        if q is not None:
            found0 += 1
            full = np.concatenate([q, np.array(lift(*q), dtype=float)])
            assert np.max(np.abs(F1(full))) < 1e-9
        p = _project(F1, J1, rng.uniform(-1.5, 1.5, len(s1)))
        if p is not None:
            found1 += 1
            assert np.max(np.abs(F0(p[:len(s0)]))) < 1e-8
            assert np.allclose(p[len(s0):], np.array(lift(*p[:len(s0)]), dtype=float),
                               atol=1e-8)
    assert found0 >= 10 and found1 >= 10


def test_split_ranges_contain_the_products():
    split = monomials.run(compile_text(MECHANISMS["rank_monomial"], "r.mbs"))
    rng = np.random.default_rng(3)
    for v in split.variables:
        if v.kind != "aux":
            continue
        (eq,) = [e for e in split.equations if e.kind == "aux" and sympy.Symbol(v.name) in
                 e.expr.free_symbols]
        product = sympy.Symbol(v.name) - eq.expr
        syms = sorted(product.free_symbols, key=lambda s: s.name)
        f = sympy.lambdify(syms, product, "numpy")
        samples = [rng.uniform(float(split.variable(s.name).lo), float(split.variable(s.name).hi),
                               20000) for s in syms]
        vals = f(*samples)
        assert float(v.lo) <= vals.min() and vals.max() <= float(v.hi)
        # and both bounds are the exact range of the product, which is attained: each
        # factor s^p ranges over its own image of [lo, hi] (0 included for an even p
        # whose range contains 0), and a product of distinct factors is extreme at the
        # corners of those images
        images = []
        for s in syms:
            lo, hi = float(split.variable(s.name).lo), float(split.variable(s.name).hi)
            p = int(sympy.degree(product, s))
            ends = [lo ** p, hi ** p] + ([0.0] if p % 2 == 0 and lo <= 0 <= hi else [])
            images.append([min(ends), max(ends)])
        coeff = float(product.as_coeff_Mul()[0])
        corners = [coeff * np.prod(c) for c in np.array(np.meshgrid(*images)).T.reshape(
            -1, len(syms))]
        assert min(corners) == pytest.approx(float(v.lo), abs=1e-12), v.name
        assert max(corners) == pytest.approx(float(v.hi), abs=1e-12), v.name


def test_split_rewrites_rank_monomials_as_two_variable_products():
    split = monomials.run(compile_text(RANK_MONOMIAL, "r.mbs"))
    text = render(compile_text(RANK_MONOMIAL, "r.mbs"), "cuik")
    assert "2*xi1*w1 = 0;" in text and "-x*y + w1 = 0;" in text
    assert "xi1*w2 = 0;" in text and "-x^2 + w2 = 0;" in text
    assert [v.name for v in split.variables if v.kind == "aux"] == ["w1", "w2"]


def test_split_regression_simplifier_would_restore_the_monomial():
    """Regression: w = x*y*z with 'w - 1 = 0' let CUIK's simplifier fix w and abort.

    The old pass wrote 'w1 - 1 = 0; -x*y*z + w1 = 0;'. The solver substitutes
    w1 = 1 and is left with 'x*y*z = 1'.
    """
    text = render(compile_text(XYZ, "xyz.mbs"), "cuik")
    assert check(text, simulate=True) == []
    assert "\nw1 - 1 = 0;" not in text and "\nz*w1 - 1 = 0;" in text
    old = text.replace("z*w1 - 1 = 0;", "w1 - 1 = 0;").replace("-x*y + w1 = 0;",
                                                              "-x*y*z + w1 = 0;")
    assert any("after the solver's substitutions" in p.message for p in check(old))


def test_split_regression_merged_monomials():
    """Regression: l1*x*y*xi1 + l2*x*y*xi1 is one monomial for CUIK (constants by value)."""
    text = render(compile_text(MERGED, "merged.mbs"), "cuik")
    assert_conforms(text)
    assert "w1" in text


def test_split_regression_variable_fixed_by_the_solver():
    """Regression: 'x*y*z + u = 1' with '2*u = 1' is 'x*y*z = 0.5' once CUIK fixes u."""
    text = render(compile_text(FIXED, "fixed.mbs"), "cuik")
    assert_conforms(text)
    assert "z*w1 + u - 1 = 0;" in text and "2*u - 1 = 0;" in text


def test_split_not_applied_when_not_needed():
    for example in EXAMPLE_NAMES:
        system = compile_example(example)
        assert monomials.run(system) is system


def test_aux_names_avoid_user_names(tmp_path, mbslc):
    path = tmp_path / "names.mbs"
    path.write_text(RANK_MONOMIAL.replace("z in [-2, 2]", "z in [-2, 2], w1 in [0, 1]")
                    .replace("= 1\n", "= 1\neq w1 = z\n"), encoding="utf-8")
    code, out, err = mbslc(str(path))
    assert code == 0, err
    assert_conforms(out)
    cuik, _ = parse(out)
    assert {"w_1", "w_2"} <= {v.name for v in cuik.variables}


# -------------------------------------------------------------- --param
def test_param_pair(mbslc, tmp_path):
    out = tmp_path / "arm.cuik"
    code, stdout, err = mbslc(str(EXAMPLES / "three_r.mbs"), "-o", str(out), "--param",
                              "--sigma", "0.01")
    assert code == 0, err
    assert stdout == ""
    assert_conforms(out.read_text(encoding="utf-8"))
    param = (tmp_path / "arm.param").read_text(encoding="utf-8")
    lines = [ln for ln in param.splitlines() if ln and not ln.startswith("%")]
    keys = dict(ln.split(" = ") for ln in lines)
    assert keys["SIGMA"] == "0.01"
    assert float(keys["EPSILON"]) == 1e-6 and keys["ERROR_SPLIT"] == "TRUE"
    assert all("=" in ln for ln in lines)
    assert str(tmp_path) not in param
    assert sorted(p.name for p in tmp_path.iterdir()) == ["arm.cuik", "arm.param"]


def test_param_default_sigma(mbslc, tmp_path):
    code, _, err = mbslc(str(EXAMPLES / "two_r.mbs"), "-o", str(tmp_path / "a.cuik"), "--param")
    assert code == 0, err
    assert "SIGMA = 0.05\n" in (tmp_path / "a.param").read_text(encoding="utf-8")


@pytest.mark.parametrize("args", [
    ["--param"],  # no -o
    ["--param", "-o", "OUT.txt"],  # not .cuik
    ["--param", "-o", "OUT.cuik", "--target", "json"],
    ["--param", "-o", "OUT.cuik", "--sigma", "0"],
    ["--param", "-o", "OUT.cuik", "--sigma", "-1"],
])
def test_param_usage_errors_write_nothing(mbslc, tmp_path, args):
    args = [a.replace("OUT", str(tmp_path / "out")) for a in args]
    code, out, err = mbslc(str(EXAMPLES / "two_r.mbs"), *args)
    assert code != 0
    assert "error" in err and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []


def test_param_compile_error_writes_nothing(mbslc, tmp_path):
    bad = tmp_path / "bad.mbs"
    bad.write_text("var x in [0, 1]\neq x = y\n", encoding="utf-8")
    out = tmp_path / "bad.cuik"
    code, _, err = mbslc(str(bad), "-o", str(out), "--param")
    assert code == 1 and "error" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.mbs"]
    # an existing output is left untouched
    out.write_text("old", encoding="utf-8")
    (tmp_path / "bad.param").write_text("old param", encoding="utf-8")
    code, _, _ = mbslc(str(bad), "-o", str(out), "--param")
    assert code == 1
    assert out.read_text() == "old" and (tmp_path / "bad.param").read_text() == "old param"


def test_file_name_with_brace_is_safe(mbslc, tmp_path):
    """Regression: the source name went unescaped into the header comment ('{' refused)."""
    path = tmp_path / "odd{name}.mbs"
    path.write_text(XYZ, encoding="utf-8")
    out = tmp_path / "odd.cuik"
    code, _, err = mbslc(str(path), "-o", str(out), "--param")
    assert code == 0, err
    text = out.read_text(encoding="utf-8")
    assert_conforms(text)
    assert "{" not in (tmp_path / "odd.param").read_text(encoding="utf-8")


# ------------------------------------------------------------ json target
def test_json_content(mbslc):
    code, out, err = mbslc(str(EXAMPLES / "three_r.mbs"), "--target", "json")
    assert code == 0, err
    assert out.endswith("\n")
    data = json.loads(out)
    system = compile_example("three_r")
    assert data["name"] == "three_r" and data["source"] == "three_r.mbs"
    assert data["counts"] == {"equations": 24, "variables": 25, "expected_dimension": 1}
    assert data["wrt"] == ["x", "y"]
    assert data["z"] == ["c1", "s1", "c2", "s2", "c3", "s3", "cr1", "t1", "cr2", "t2", "cr3", "t3"]
    assert [m["name"] for m in data["multipliers"]] == [f"xi{i}" for i in range(1, 12)]
    assert [m["row"] for m in data["multipliers"]] == list(range(1, 12))
    assert data["rows_without_multiplier"] == []
    assert [c["name"] for c in data["constants"]] == ["l1", "l2", "l3"]
    assert [c["float"] for c in data["constants"]] == [4.0, 2.0, 1.0]
    assert [v["name"] for v in data["variables"]] == list(system.variable_names())
    kinds = [e["kind"] for e in data["equations"]]
    assert kinds == ["kinematic"] * 2 + ["circle"] * 3 + ["limit_def", "limit_slack"] * 3 \
        + ["rank"] * 12 + ["norm"]
    names = {n: sympy.Symbol(n) for n in list(system.variable_names()) + ["l1", "l2", "l3"]}
    for e, eq in zip(data["equations"], system.equations):
        assert sympy.expand(sympy.sympify(e["expr"], locals=names) - eq.expr) == 0
        assert e["relation"] == eq.relation
    for v, var in zip(data["variables"], system.variables):
        assert sympy.sympify(v["lo"]) == var.lo and sympy.sympify(v["hi"]) == var.hi
    assert data["variables"][0]["span"]["line"] == 12
    assert "monomials" not in data["passes"]  # the cuik-only pass is not run for json


def test_json_simplify_and_rows_without_multiplier(mbslc):
    code, out, _ = mbslc(str(EXAMPLES / "planar_stewart.mbs"), "--target", "json", "--simplify")
    data = json.loads(out)
    assert data["counts"]["equations"] == 16 and data["counts"]["variables"] == 17
    assert [e["variable"] for e in data["eliminated"]] == ["l1", "l2", "l3"]
    code, out, _ = mbslc(str(EXAMPLES / "five_bar.mbs"), "--target", "json")
    data = json.loads(out)
    assert data["rows_without_multiplier"] == [3, 4]  # the circles of the actuated angles


# ---------------------------------------------------------------- numbers
NUMBERS = """\
const k = 1e-20, K = 1e30, r = sqrt(2)/3, third = 1/3
var x in [-r, r], y in [third, 7/3], l in [sqrt(2), 2]
eq k*x + K*y^2 + r*x*y + l = 1 + sqrt(3)*x
"""


def _ranges_and_constants(system, text):
    cuik, problems = parse(text)
    assert problems == []
    for c in system.constants:
        # 17 significant digits: the nearest double of the exact value
        assert cuik.constants[c.name] == float(sympy.N(c.value, 30)), c.name
    for v in system.variables:
        lo, hi = cuik.variable(v.name).lo, cuik.variable(v.name).hi
        # the printed range encloses the exact one, and is the tightest such doubles
        assert sympy.Rational(lo) <= v.lo and v.hi <= sympy.Rational(hi), v.name
        assert sympy.Rational(np.nextafter(lo, np.inf)) > v.lo, v.name
        assert sympy.Rational(np.nextafter(hi, -np.inf)) < v.hi, v.name


def test_numbers_round_trip_and_ranges_enclose():
    system = compile_text(NUMBERS, "numbers.mbs")
    text = render(system, "cuik")
    assert_conforms(text)
    _ranges_and_constants(prepare(system, TARGETS["cuik"]), text)
    cuik, _ = parse(text)
    (eq,) = cuik.equations
    # 17 significant digits: the double itself comes back (15 would be 2e-16 off)
    assert eq.poly[(("x", 1),)] == pytest.approx(-math.sqrt(3), rel=1e-16, abs=0)


@pytest.mark.parametrize("example", EXAMPLE_NAMES)
def test_example_ranges_enclose_exact_bounds(example):
    system = prepare(compile_example(example), TARGETS["cuik"])
    _ranges_and_constants(system, render(system, "cuik"))


def test_pass_and_checker_agree_on_the_single_monomial_rule():
    """Two independent implementations of the rule, on random equations printed by the target."""
    from mbsl.targets.cuik import CuikPrinter
    x, y, z, k = sympy.symbols("x y z k")
    variables = frozenset({x, y, z})
    printer = CuikPrinter(["x", "y", "z"], {"x": "x", "y": "y", "z": "z", "k": "k"},
                          {"k": sympy.Integer(2)})
    rng = np.random.default_rng(5)
    monos = [x*y*z, x**2*y, x*y, x, z**3, y*z**2, sympy.Integer(1)]
    coeffs = [0, 1, -1, 2, k, -k, sympy.Rational(1, 3), sympy.sqrt(2)]
    seen = {True: 0, False: 0}
    for _ in range(300):
        expr = sum(coeffs[rng.integers(len(coeffs))] * monos[rng.integers(len(monos))]
                   for _ in range(rng.integers(1, 4)))
        expr = sympy.expand(expr)
        if not (expr.free_symbols & variables):
            continue
        text = ("[CONSTANTS]\nk := 2\n[SYSTEM VARS]\nx : [-1, 1]\ny : [-1, 1]\nz : [-1, 1]\n"
                "[SYSTEM EQS]\n" + printer.equation(expr) + "\n")
        by_checker = any("single monomial" in p.message for p in check(text, simulate=False))
        by_pass = monomials.is_bad_monomial_equation(expr, variables, {k: sympy.Integer(2)})
        assert by_checker == by_pass, (expr, text)
        seen[by_pass] += 1
    assert seen[True] >= 10 and seen[False] >= 10


def _terms(equation: str) -> list[str]:
    """The signed terms of a cuik equation's left side (monomial form: no parentheses)."""
    lhs = equation.split(" = ")[0] if " = " in equation else equation.split(" <= ")[0]
    return [t for t in re.split(r" (?=[+-] )", lhs.strip())]


def _term_key(term: str) -> tuple[tuple[str, ...], list[float]]:
    factors = term.lstrip("+- ").split("*")
    numbers, names = [], []
    for f in factors:
        try:
            numbers.append(float(f))
        except ValueError:
            names.append(f)
    return tuple(sorted(names)), numbers


@pytest.mark.parametrize("name", EXAMPLE_NAMES + ["puma_arm_wrt_none"])
def test_no_repeated_monomial_and_no_zero_coefficient(name):
    """Terms of one monomial with one set of constants' names are one term, and a term
    whose coefficient is zero is none (the rotary Delta printed '0*P_x*c_q1', '0.25*c^2 +
    0*c^2' and '+ 0.25 + 0 + 0.04 + 0 - 0.2 + 0')."""
    options = {"wrt": ("none",)} if name.endswith("_wrt_none") else {}
    system = compile_example(name.replace("_wrt_none", ""), **options)
    target = TARGETS["cuik"]
    text = target.render(prepare(system, target), TargetOptions())
    checked = 0
    for line in text.splitlines():
        if not line.rstrip().endswith(";") and ";" not in line:
            continue
        if ":=" in line or " : [" in line or line.startswith("%"):
            continue
        equation = line.split(";")[0]
        seen = set()
        for term in _terms(equation):
            key, numbers = _term_key(term)
            assert all(n != 0 for n in numbers) and term.strip() not in ("0", "+ 0", "- 0"), \
                (name, term, equation)
            assert key not in seen, (name, key, equation)
            seen.add(key)
        checked += 1
    assert checked > 5
