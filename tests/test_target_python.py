"""The python target: golden files, import and evaluation, Jacobian vs finite
differences, unsafe names, and agreement with the cuik target's text."""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest
import sympy

from conftest import EXAMPLE_NAMES, EXAMPLES, ROOT, compile_example
from cuik_numeric import CuikSystem
from mbsl.driver import compile_text
from mbsl.targets import TARGETS, TargetOptions, prepare
from mbsl.targets.cuik import safe_names
from mbsl.targets.python import RESERVED, python_names

# (golden/test name, example, compile options)
CASES = [(n, n, {}) for n in EXAMPLE_NAMES] + [
    ("planar_stewart_simplify", "planar_stewart", {"simplify": True})]

#: Python keywords and builtins, and names the module itself uses.
NAMES_MBS = """\
mechanism Class
const lambda = 1, sum = 0.8, int = 2
var np in [-2, 2], q in [-2, 2]
angle g as (print, def_), None as (def, lambda_)
var residual in [-1, 1], out in [-1, 1]
eq np = lambda*cos(g) + sum*cos(g + None)
eq q = lambda*sin(g) + sum*sin(g + None)
eq residual = int*cos(g)*sin(None)
eq out*residual = sum
limit Class: None in [-150*deg, 150*deg]
output np, q
singular wrt outputs
"""

#: Irrational constants, functions of constants, division by a constant,
#: asymmetric limits, a distance limit, a monomial the cuik target splits.
FEATURES_MBS = """\
mechanism features
const a = sqrt(2), b = a/3, k = atan2(1, a)
var x in [-3, 3], y in [-3, 3], r in [0.5, 2.5]
angle g, h
eq x = r*cos(g) + b*cos(2*g - h + pi/7)
eq y = r*sin(g) + k*sin(h) / a
eq x*y*r = 1
limit g in [-10*deg, 50*deg]
limit r in [1, 2]
limit g - h in [-pi/2, pi/3] as (crd, td)
output x, y
singular wrt outputs
"""

EXTRA = {"names": NAMES_MBS, "features": FEATURES_MBS}


def system_of(case: str):
    if case in EXTRA:
        return compile_text(EXTRA[case], f"{case}.mbs")
    name, example, options = next(c for c in CASES if c[0] == case)
    return compile_example(example, **options)


def render_python(system, source: str = "") -> str:
    target = TARGETS["python"]
    return target.render(prepare(system, target), TargetOptions(source_name=source))


def load(text: str, path, name: str):
    path.write_text(text, encoding="utf-8")
    spec = importlib.util.spec_from_file_location(name, str(path))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture
def module_of(tmp_path):
    def make(case: str):
        return load(render_python(system_of(case), f"{case}.mbs"), tmp_path / f"gen_{case}.py",
                    f"gen_{case}")
    return make


def random_points(module, count: int, seed: int = 0) -> np.ndarray:
    """Points strictly inside the bounds."""
    rng = np.random.default_rng(seed)
    lo, hi = module.LOWER, module.UPPER
    return lo + (hi - lo) * rng.uniform(0.05, 0.95, size=(count, len(lo)))


ALL_CASES = [c[0] for c in CASES] + list(EXTRA)


# ------------------------------------------------------------------ golden
@pytest.mark.parametrize("case,example,options", CASES, ids=[c[0] for c in CASES])
def test_golden(case, example, options, golden):
    text = render_python(compile_example(example, **options), f"{example}.mbs")
    golden(f"python/{case}.py", text)


def test_output_is_stable_across_hash_seeds():
    code = textwrap.dedent("""
        import sys
        from mbsl.driver import compile_file
        from mbsl.passes import Options
        from mbsl.targets import TARGETS, TargetOptions, prepare
        t = TARGETS["python"]
        s = compile_file(sys.argv[1], Options())
        sys.stdout.write(t.render(prepare(s, t), TargetOptions(source_name="x.mbs")))
    """)
    outs = set()
    for seed in ("1", "2"):
        env = dict(os.environ, PYTHONHASHSEED=seed)
        r = subprocess.run([sys.executable, "-c", code, str(EXAMPLES / "three_r.mbs")],
                           cwd=ROOT, env=env, capture_output=True, text=True, check=True)
        outs.add(r.stdout)
    assert len(outs) == 1


def test_header_has_no_path_or_timestamp():
    text = render_python(compile_example("three_r"))  # the system's file is an absolute path
    header = text.split('"""')[1]
    assert "three_r.mbs" in header and str(EXAMPLES) not in text
    assert "24 equations in 25 variables" in header


# ------------------------------------------------------- import and shapes
@pytest.mark.parametrize("case", ALL_CASES)
def test_module_tables(case, module_of):
    system = system_of(case)
    m = module_of(case)
    n, k = m.N_VARIABLES, m.N_EQUATIONS
    assert m.VARIABLES == system.variable_names() and len(m.VARIABLES) == n
    assert m.LOWER.shape == m.UPPER.shape == (n,) and np.all(m.LOWER <= m.UPPER)
    for v, lo, hi in zip(system.variables, m.LOWER, m.UPPER):
        assert lo <= float(sympy.N(v.lo, 30)) and float(sympy.N(v.hi, 30)) <= hi
    assert m.CONSTANTS == {c.name: float(sympy.N(c.value, 30)) for c in system.constants}
    assert k == len(m.EQUATIONS) == system.n_equations
    assert m.EXPECTED_DIMENSION == system.expected_dimension
    assert m.OUTPUTS == system.outputs and m.INPUTS == system.inputs
    assert m.WRT == system.wrt
    multipliers = [name for name, _ in m.MULTIPLIERS]
    assert set(m.WRT) | set(m.Z) | set(multipliers) == set(m.VARIABLES)
    assert not set(m.WRT) & set(m.Z)
    rows = [row for _, row in m.MULTIPLIERS]
    assert rows == sorted(set(rows)) and all(0 <= r < k for r in rows)
    assert all(m.EQUATIONS[r].split(",")[0].split(":")[0] in
               ("kinematic equation", "angle circle", "definition of a limited quantity",
                "joint limit as an equation") for r in rows)


@pytest.mark.parametrize("case", ALL_CASES)
def test_shapes_and_vectorisation(case, module_of):
    m = module_of(case)
    n, k = m.N_VARIABLES, m.N_EQUATIONS
    batch = random_points(m, 6).reshape(2, 3, n)
    r, j = m.residual(batch), m.jacobian(batch)
    assert r.shape == (2, 3, k) and j.shape == (2, 3, k, n)
    for a in range(2):
        for b in range(3):
            point = batch[a, b]
            assert m.residual(point).shape == (k,)
            assert m.jacobian(point).shape == (k, n)
            np.testing.assert_array_equal(m.residual(point), r[a, b])
            np.testing.assert_array_equal(m.jacobian(point), j[a, b])
            np.testing.assert_array_equal(m.residual(list(point)), r[a, b])
    assert m.residual(np.zeros((0, n))).shape == (0, k)
    assert m.residual([0] * n).dtype == np.float64  # integers are promoted
    for bad in (np.zeros(n + 1), np.zeros((3, n - 1)), np.float64(1.0)):
        with pytest.raises(ValueError, match=f"shape \\(\\.\\.\\., {n}\\)"):
            m.residual(bad)
        with pytest.raises(ValueError):
            m.jacobian(bad)


@pytest.mark.parametrize("case", ALL_CASES)
def test_residual_matches_the_ir(case, module_of):
    """The printed expressions are the IR's: exact evaluation with SymPy at a point."""
    system = system_of(case)
    m = module_of(case)
    point = random_points(m, 1, seed=3)[0]
    subs = {sympy.Symbol(n): sympy.Float(v, 30) for n, v in zip(m.VARIABLES, point)}
    subs.update(system.constant_values())
    expected = np.array([float(sympy.N(e.expr.xreplace(subs), 30)) for e in system.equations])
    np.testing.assert_allclose(m.residual(point), expected, rtol=1e-12, atol=1e-12)


# ------------------------------------------------------------ the Jacobian
@pytest.mark.parametrize("case", ALL_CASES)
def test_jacobian_against_finite_differences(case, module_of):
    """Central differences, h = 1e-6: truncation error O(h^2 |f'''|), rounding O(eps/h)."""
    m = module_of(case)
    n = m.N_VARIABLES
    h = 1e-6
    for q in random_points(m, 5, seed=1):
        steps = h * np.eye(n)
        fd = (m.residual(q + steps) - m.residual(q - steps)).T / (2 * h)
        j = m.jacobian(q)
        np.testing.assert_allclose(j, fd, rtol=1e-6, atol=1e-6 * (1 + np.abs(j).max()))


@pytest.mark.parametrize("case", ALL_CASES)
def test_jacobian_against_complex_step(case, module_of):
    """The complex step Im f(q + i h e_j)/h is exact to rounding for polynomials."""
    m = module_of(case)
    n = m.N_VARIABLES
    q = random_points(m, 1, seed=2)[0]
    steps = q + 1e-20j * np.eye(n)
    cs = m.residual(steps).imag.T / 1e-20
    np.testing.assert_allclose(m.jacobian(q), cs, rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize("case", ["three_r", "planar_stewart", "features"])
def test_jacobian_assigns_only_structural_entries(case):
    """Only entries (i, j) with variable j in equation i are written, none of them 0."""
    system = system_of(case)
    text = render_python(system)
    body = text.split("def jacobian")[1]
    written = set()
    for line in body.splitlines():
        if line.strip().startswith("out[..., ") and "] = " in line:
            index, value = line.strip()[len("out[..., "):].split("] = ")
            i, j = map(int, index.split(", "))
            assert value.strip() not in ("0", "0.0")
            written.add((i, j))
    names = system.variable_names()
    structural = {(i, names.index(s.name)) for i, e in enumerate(system.equations)
                  for s in e.expr.free_symbols if s.name in names}
    assert written == structural


# ------------------------------------------------------------------- names
def test_mangling_is_deterministic_and_collision_free():
    system = system_of("names")
    names = python_names(system)
    assert names == python_names(system)
    assert len(set(names.values())) == len(names)
    assert not set(names.values()) & RESERVED
    assert names["lambda"] == "lambda__" and names["lambda_"] == "lambda_"  # user name wins
    assert names["def"] == "def__" and names["def_"] == "def_"
    assert names["np"] == "np_" and names["q"] == "q_" and names["print"] == "print_"
    assert names["sum"] == "sum_" and names["residual"] == "residual_"


def test_unsafe_names_compile_import_and_run(tmp_path, module_of):
    m = module_of("names")
    assert {"lambda", "sum", "np", "q", "print", "def_", "def", "lambda_", "residual", "out"} \
        <= set(m.VARIABLES) | set(m.CONSTANTS)
    assert m.__doc__.startswith("Class:")
    q = random_points(m, 4)
    assert m.residual(q).shape == (4, m.N_EQUATIONS)
    assert np.isfinite(m.jacobian(q)).all()
    # the module's own names survive: np is numpy, residual the function
    assert m.np is np and callable(m.residual) and callable(m.jacobian)


def test_strange_source_names_are_safe_in_the_docstring(tmp_path):
    system = compile_text(EXAMPLES.joinpath("two_r.mbs").read_text(), "we\"\"\"ird\\ na'me.mbs")
    m = load(render_python(system), tmp_path / "strange.py", "strange")
    assert 'we"""ird\\ na\'me.mbs' in m.__doc__
    assert m.residual(np.zeros(m.N_VARIABLES)).shape == (m.N_EQUATIONS,)


def test_singular_wrt_none(tmp_path):
    text = EXAMPLES.joinpath("three_r.mbs").read_text().replace("singular wrt outputs",
                                                                "singular wrt none")
    m = load(render_python(compile_text(text, "three_r.mbs")), tmp_path / "none.py", "none_mod")
    assert m.WRT is None and m.Z == () and m.MULTIPLIERS == ()
    assert m.N_EQUATIONS == 11 and m.N_VARIABLES == 14
    assert m.jacobian(random_points(m, 2)).shape == (2, 11, 14)


def test_cli_writes_an_importable_module(tmp_path, mbslc):
    out = tmp_path / "stewart.py"
    code, _, err = mbslc(str(EXAMPLES / "planar_stewart.mbs"), "--simplify", "--target",
                         "python", "-o", str(out))
    assert code == 0, err
    m = load(out.read_text(), out, "stewart_cli")
    assert (m.N_EQUATIONS, m.N_VARIABLES) == (16, 17)
    assert "from planar_stewart.mbs" in m.__doc__


# ---------------------------------------------- agreement with cuik text
def cuik_values(system, module, q: np.ndarray) -> dict:
    """Values for the variables of the cuik file at the python points q (..., n).

    The cuik target may add auxiliary products w = M (its monomials pass);
    their values come from their definitions.
    """
    cuik = TARGETS["cuik"]
    prepared = prepare(system, cuik)
    names = safe_names(prepared)
    values = {names[n]: q[..., i] for i, n in enumerate(module.VARIABLES)}
    floats = {s: float(sympy.N(v, 30)) for s, v in prepared.constant_values().items()}
    for e in prepared.equations:
        if e.kind == "aux":
            (w,) = [s for s in e.expr.free_symbols if prepared.variable(s.name).kind == "aux"]
            product = w - e.expr.xreplace(floats)  # the equation is w - M = 0
            f = sympy.lambdify([sympy.Symbol(n) for n in module.VARIABLES], product, "numpy")
            values[names[w.name]] = f(*np.moveaxis(q, -1, 0))
    return values


@pytest.mark.parametrize("case", ALL_CASES)
def test_residual_agrees_with_cuik_text(case, module_of):
    system = system_of(case)
    m = module_of(case)
    cuik = TARGETS["cuik"]
    text = cuik.render(prepare(system, cuik), TargetOptions())
    parsed = CuikSystem(text)
    prepared = prepare(system, cuik)
    names = safe_names(prepared)
    # the same variables; the cuik file declares the variables of interest first
    # (declared_order), the module keeps the system's order: values travel by name
    from mbsl.targets.cuik import declared_order
    assert [v for v in parsed.variables if v in {names[n] for n in m.VARIABLES}] == \
        [names[v.name] for v in declared_order(prepared) if v.name in m.VARIABLES]
    assert {names[n] for n in m.VARIABLES} <= set(parsed.variables)
    q = random_points(m, 20, seed=4)
    r_py = m.residual(q)
    r_cuik = parsed.residual(cuik_values(system, m, q))
    k = m.N_EQUATIONS
    assert r_cuik.shape[-1] >= k
    scale = 1 + np.abs(r_py).max()
    # the cuik file may write a split monomial through w; the order of Phi is kept
    np.testing.assert_allclose(r_cuik[:, :k], r_py, rtol=1e-12, atol=1e-12 * scale)
    np.testing.assert_allclose(r_cuik[:, k:], 0, atol=1e-12 * scale)  # w = M holds
    if case == "features":
        assert r_cuik.shape[-1] > k  # the split really happened here


def test_cuik_reader_rejects_what_it_cannot_read():
    from cuik_numeric import CuikSyntaxError
    with pytest.raises(CuikSyntaxError):
        CuikSystem("[SYSTEM VARS]\nx : [0, 1]\n[SYSTEM EQS]\nx + y = 0;\n")
    with pytest.raises(CuikSyntaxError):
        CuikSystem("[SYSTEM VARS]\nx : [0, 1]\n[SYSTEM EQS]\n(x + 1)^2 = 0;\n")
    with pytest.raises(CuikSyntaxError):
        CuikSystem("[SYSTEM VARS]\nx : [0, 1]\n[SYSTEM EQS]\nx = 0\n")
    s = CuikSystem("[CONSTANTS]\nl := 2\n[SYSTEM VARS]\nx : [0, 1]\ny : [0, 1]\n"
                   "[SYSTEM EQS]\n% c\n- l*x^2 + 1e-05*y = 3 - x;\n")
    r = s.residual({"x": np.array(0.5), "y": np.array(2.0)})
    assert r.shape == (1,) and abs(r[0] - (-2 * 0.25 + 2e-5 - 3 + 0.5)) < 1e-15
