"""The latex target: golden files, pdflatex on every output, the printer itself.

pdflatex tests are skipped when pdflatex is missing, unless the environment
variable CI is set (then they fail: CI must have it).
"""

from __future__ import annotations

import itertools
import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest
import sympy

from mbsl.driver import compile_file, compile_text
from mbsl.passes import Options
from mbsl.targets import TARGETS, TargetOptions, render
from mbsl.targets.latex import MbslLatexPrinter, names_for, render_name, tex_text, width

from conftest import EXAMPLE_NAMES, EXAMPLES, IN_CI, compile_example, corpus_file
from test_import_cuik import STANDALONE

OVERFULL_HBOX_PT = 10.0


# ---------------------------------------------------------------- mechanisms

def chain_source(n: int = 30) -> str:
    """A planar chain of n links, absolute angles th1..thn, every relative angle limited,
    singular with respect to the tip (x, y)."""
    reach = n
    lines = [f"mechanism chain{n}",
             "const " + ", ".join(f"l{i} = 1" for i in range(1, n + 1)),
             f"var x in [-{reach}, {reach}], y in [-{reach}, {reach}]",
             "angle " + ", ".join(f"th{i} as (c{i}, s{i})" for i in range(1, n + 1)),
             "eq x = " + " + ".join(f"l{i}*cos(th{i})" for i in range(1, n + 1)),
             "eq y = " + " + ".join(f"l{i}*sin(th{i})" for i in range(1, n + 1)),
             "limit th1 in [-pi/2, pi/2]"]
    lines += [f"limit th{i} - th{i - 1} in [-2*pi/3, 2*pi/3]" for i in range(2, n + 1)]
    lines += ["output x, y", "singular wrt outputs"]
    return "\n".join(lines) + "\n"


AWKWARD = """\
# names that are TeX specials, look like subscripts, or are Greek
mechanism my_mech_2
const a_b_c = 2, Theta = 1.5, pi2 = pi/2
var my_var in [-5, 5], x_1 in [-5, 5], x1 in [-10, 10], xi1 in [-10, 10]
angle lambda as (c_lambda, s_lambda), phi
eq my_var = a_b_c*cos(lambda) + Theta*cos(phi + pi2)
eq x_1 = a_b_c*sin(lambda) + Theta*sin(phi)
eq x1 = my_var + 2*x_1
eq xi1 = my_var - x_1
limit my_var in [-4, 4]
limit phi - lambda in [-2*pi/3, pi/2] as (cr_L, t_L)
output my_var, x_1
singular wrt outputs
"""

NO_WRT = """\
mechanism a_b
var x in [-3, 3]
angle q as (c, s)
eq x = 2*cos(q)
limit stroke: x in [-1, 1]
singular wrt none
"""


ALL_OF_INTEREST = """\
var x in [-3, 3]
angle q as (c, s)
eq x = 2*cos(q)
singular wrt x, q
"""


def latex_of(system, fragment: bool = False, source: str = "test.mbs") -> str:
    return render(system, "latex", TargetOptions(fragment=fragment, source_name=source))


# ---------------------------------------------------------------- golden files

@pytest.mark.parametrize("name", EXAMPLE_NAMES)
def test_golden(name, golden):
    golden(f"latex/{name}.tex", latex_of(compile_example(name), source=f"{name}.mbs"))


def test_golden_stewart_simplified(golden):
    text = latex_of(compile_example("planar_stewart", simplify=True),
                    source="planar_stewart.mbs")
    assert "Eliminated variables" in text
    golden("latex/planar_stewart_simplify.tex", text)


def test_golden_fragment(golden):
    text = latex_of(compile_example("three_r"), fragment=True, source="three_r.mbs")
    assert "\\documentclass" not in text and "\\begin{document}" not in text
    golden("latex/three_r_fragment.tex", text)


@pytest.mark.parametrize("name", ["three_r", "five_bar"])
def test_byte_identical_across_runs(name):
    """Two processes with different hash seeds (set and dict order of strings differ
    between them) write the same bytes; no path, no date."""
    import sys
    root = EXAMPLES.parent
    runs = [subprocess.run([sys.executable, "-m", "mbsl.cli", str(EXAMPLES / f"{name}.mbs"),
                            "--target", "latex"], cwd=root, capture_output=True,
                           env={**os.environ, "PYTHONHASHSEED": seed})
            for seed in ("1", "2")]
    assert all(r.returncode == 0 for r in runs), runs[0].stderr
    a, b = (r.stdout for r in runs)
    assert a and a == b
    assert b"/work" not in a and b"\\today" not in a


def test_cli_writes_latex(mbslc, tmp_path):
    out = tmp_path / "two_r.tex"
    src = str(EXAMPLES / "two_r.mbs")
    code, _, err = mbslc(src, "--target", "latex", "-o", str(out))
    assert code == 0, err
    assert out.read_text().startswith("% Singularity equations of two\\_r")
    assert "two\\_r.mbs" in out.read_text() and str(EXAMPLES) not in out.read_text()
    code, text, _ = mbslc(src, "--target", "latex", "--fragment")
    assert code == 0 and "\\documentclass" not in text and "\\section" not in text


def test_registered():
    assert TARGETS["latex"].extension == ".tex"


# ---------------------------------------------------------------- content

def test_counts_and_sections_three_r():
    text = latex_of(compile_example("three_r"))
    assert "\\item[Equations] 24:" in text
    assert "\\item[Variables] 25:" in text
    assert "= 2 + 11 - 11 - 1 = 1$" in text  # expected dimension with its formula
    for section in ("Summary", "Variables", "Constants", "Joint limits as equations",
                    "The Jacobian", "The singularity system"):
        assert f"\\section{{{section}" in text
    assert "\\Phi(q) = \\left(\\begin{array}" in text  # small: a column vector
    assert "\\tag{24}" in text and "\\tag{25}" not in text
    assert "line 19" in text  # where the first limit comes from
    assert "$\\mathit{cr}_{1} \\in [\\frac{1}{2}, 1]$" in text  # slack range, exact
    # every row of the rank conditions sums xi_i dPhi_i/dz in the order of the multipliers
    assert "\\partial/\\partial c_{1}\\colon\\quad &{-}l_{1}\\,\\xi_{1} + 2\\,c_{1}\\,\\xi_{3}" in text


def test_rows_without_multiplier_five_bar():
    text = latex_of(compile_example("five_bar"))
    assert "\\item[Rows without multiplier] 3, 4:" in text


def test_constants_stay_symbolic_with_values_listed():
    text = latex_of(compile_example("two_r"))
    assert "a_{2}\\," in text  # a2 is a symbol in the equations
    assert "$a_{2}$ & \\texttt{0.8} & $\\frac{4}{5}$ & 0.8 & 8" in text


def test_no_singularity_conditions():
    text = latex_of(compile_text(NO_WRT, "a_b.mbs"))
    assert "singular wrt none" in text and "The Jacobian" not in text
    assert "\\tag{4}" in text  # Phi listed in the singularity system section


def test_chain_uses_the_list_forms():
    text = latex_of(compile_text(chain_source(30), "chain30.mbs"))
    assert "\\Phi(q) = \\left(" not in text  # too big for a column vector
    assert "The non-zero entries by row" in text  # too big for a matrix
    # the normalization over 90 multipliers is broken over lines
    norm = text[text.rindex("\\xi_{1}^{2}"):]
    assert norm.count("\\\\\n") >= 5


# ---------------------------------------------------------------- the printer

def test_names_examples():
    assert render_name("xi3") == "\\xi_{3}"
    assert render_name("c1") == "c_{1}"
    assert render_name("Theta") == "\\Theta"
    assert render_name("lambda") == "\\lambda"
    assert render_name("cr1") == "\\mathit{cr}_{1}"
    assert render_name("my_var") == "\\mathit{my\\_var}"
    assert render_name("cr_L") == "\\mathit{cr\\_L}"
    assert render_name("x_1") == "\\mathit{x\\_1}"
    assert render_name("pi") == "\\mathit{pi}"  # \pi is the number


def test_names_injective_on_awkward_sets():
    alphabet = ["x", "xi", "x1", "x_1", "x_", "xi1", "xi_1", "x1_", "a_b_c", "a_bc", "ab_c",
                "abc", "Theta", "theta", "THETA", "pi", "Pi", "e", "E", "lambda", "cr_L",
                "crL", "cr1", "c_r1", "x01", "x10", "xx1", "x1x", "Alpha", "alpha1", "alpha_1"]
    names = names_for(alphabet)
    assert len(set(names.values())) == len(alphabet)
    # and against every name made of a few characters
    pieces = ["a", "b", "x", "1", "_", "i"]
    generated = {"".join(p) for k in range(1, 5) for p in itertools.product(pieces, repeat=k)
                 if re.match(r"^[A-Za-z][A-Za-z0-9_]*$", "".join(p))}
    generated |= {"xi", "xi1", "xi_1", "theta", "theta1", "Theta_1", "pi", "pi1"}
    tex = names_for(sorted(generated))
    assert len(tex) == len(generated) > 1000
    assert len(set(tex.values())) == len(generated)
    # injective by the rules themselves, not by names_for's fallback
    assert len({render_name(n) for n in generated}) == len(generated)
    assert not any("mathtt" in t for t in tex.values())


def test_names_are_safe_tex():
    for n in ["a_b_c", "x_", "my__var", "Q_1_2"]:
        tex = render_name(n)
        assert re.sub(r"\\_", "", tex).count("_") == 0  # every underscore escaped
    assert tex_text("a_b&c%d#e$f{g}^~\\") == ("a\\_b\\&c\\%d\\#e\\$f\\{g\\}\\textasciicircum{}"
                                           "\\textasciitilde{}\\textbackslash{}")


def _printer(*variables, multipliers=()):
    names = names_for(list(variables) + ["l1", "l2"])
    return MbslLatexPrinter(names, list(variables) + list(multipliers), multipliers)


def test_exact_expressions():
    x, y, c1, s1, l1, l2 = sympy.symbols("x y c1 s1 l1 l2")
    p = _printer("x", "y", "c1", "s1")
    assert p.polynomial(x - l1 * c1 - l2 * s1) == "x - l_{1}\\,c_{1} - l_{2}\\,s_{1}"
    assert p.polynomial(c1**2 + s1**2 - 1) == "c_{1}^{2} + s_{1}^{2} - 1"
    assert p.polynomial(-x + sympy.Rational(1, 2)) == "{-}x + \\frac{1}{2}"
    # numbers of one monomial merge; constant terms stay apart
    e = sympy.expand((sympy.Rational(3, 2) - sympy.sqrt(2)) * s1**2 + sympy.sqrt(2) + 1)
    assert p.polynomial(e) == "\\left(\\frac{3}{2} - \\sqrt{2}\\right)\\,s_{1}^{2} + 1 + \\sqrt{2}"
    assert p.polynomial(sympy.Integer(0)) == "0"
    assert p.value(-sympy.pi / 3) == "- \\frac{\\pi}{3}"
    assert p.value(sympy.E) == "\\mathrm{e}"


def test_term_order_is_deterministic_and_by_multiplier():
    xi1, xi2, c1, l1 = sympy.symbols("xi1 xi2 c1 l1")
    p = _printer("c1", multipliers=("xi1", "xi2"))
    e = 2 * c1 * xi2 - l1 * xi1
    assert p.polynomial(e) == "{-}l_{1}\\,\\xi_{1} + 2\\,c_{1}\\,\\xi_{2}"
    assert p.polynomial(sympy.expand(e)) == p.polynomial(sympy.Add(*reversed(e.args)))


def test_long_equations_break_into_lines():
    cs = sympy.symbols("c1:41")
    p = _printer(*[s.name for s in cs])
    lines = p.lines(sum(cs) - 1, 40.0, "0")
    assert len(lines) > 3
    assert all(width(line) <= 42 for line in lines)
    assert lines[-1].endswith("= 0")
    assert all(line.startswith("{}+") or line.startswith("{}-") for line in lines[1:])


# ---------------------------------------------------------------- pdflatex

def _pdflatex():
    exe = shutil.which("pdflatex")
    if exe is None:
        if IN_CI:
            pytest.fail("pdflatex is missing, and CI is set")
        pytest.skip("pdflatex is not installed (on Debian: apt-get install texlive-latex-base "
                    "texlive-latex-recommended)")
    return exe


def compile_pdf(tmp_path: Path, name: str, text: str, extra: dict[str, str] = {}) -> str:
    """Run pdflatex on text; assert success and no bad boxes; return the log."""
    exe = _pdflatex()
    (tmp_path / f"{name}.tex").write_text(text, encoding="utf-8")
    for fname, body in extra.items():
        (tmp_path / fname).write_text(body, encoding="utf-8")
    run = subprocess.run([exe, "-interaction=nonstopmode", "-halt-on-error", f"{name}.tex"],
                         cwd=tmp_path, capture_output=True, timeout=300,
                         env={**os.environ, "TEXMFOUTPUT": str(tmp_path)})
    log = (tmp_path / f"{name}.log").read_text(encoding="latin-1")
    assert run.returncode == 0, log[-3000:]
    bad = [float(m) for m in re.findall(r"Overfull \\hbox \(([0-9.]+)pt too wide\)", log)]
    assert not [b for b in bad if b > OVERFULL_HBOX_PT], \
        "\n".join(l for l in log.splitlines() if "Overfull" in l)
    assert "Overfull \\vbox" not in log
    assert "Undefined control sequence" not in log
    return log


@pytest.mark.parametrize("name", EXAMPLE_NAMES)
def test_pdflatex_examples(name, tmp_path):
    compile_pdf(tmp_path, name, latex_of(compile_example(name), source=f"{name}.mbs"))


@pytest.mark.parametrize("wrt", [False, True], ids=["phi", "wrt_first_variable"])
@pytest.mark.parametrize("name", STANDALONE)
def test_pdflatex_corpus_imports(name, wrt, tmp_path):
    """The imported .cuik systems (long names, 17-digit constants, 150 variables) fit the
    page too: no overfull box beyond the limit."""
    path = corpus_file(name)
    first = compile_file(str(path)).variables[0].name if wrt else None
    system = compile_file(str(path), Options(wrt=(first,) if wrt else None))
    compile_pdf(tmp_path, "corpus", latex_of(system, source=name))


def test_pdflatex_stewart_simplified(tmp_path):
    compile_pdf(tmp_path, "stewart", latex_of(compile_example("planar_stewart", simplify=True)))


WRAPPER = r"""\documentclass{article}
\usepackage{amsmath,amssymb,array,booktabs,longtable}
\allowdisplaybreaks
\begin{document}
\section{Our mechanism}
Some text of the paper.
\input{body}
\section{Conclusion}
\end{document}
"""


@pytest.mark.parametrize("which", ["planar_stewart", "chain30"])
def test_pdflatex_fragment(which, tmp_path):
    system = (compile_text(chain_source(30), "chain30.mbs") if which == "chain30"
              else compile_example(which))
    body = latex_of(system, fragment=True)
    compile_pdf(tmp_path, "paper", WRAPPER, {"body.tex": body})  # a plain article: 345pt wide


def test_pdflatex_chain30(tmp_path):
    system = compile_text(chain_source(30), "chain30.mbs")
    assert system.n_equations == 2 + 30 + 60 + 120 + 1
    compile_pdf(tmp_path, "chain30", latex_of(system, source="chain30.mbs"))


def test_pdflatex_awkward_names(tmp_path):
    system = compile_text(AWKWARD, "my_file.mbs")
    text = latex_of(system, source="my_file.mbs")
    for tex in ("\\mathit{my\\_var}", "\\mathit{x\\_1}", "x_{1}", "\\mathit{a\\_b\\_c}",
                "\\Theta", "\\lambda", "\\mathit{cr\\_L}", "\\xi_{1}", "\\mathit{xi\\_1}"):
        assert tex in text
    compile_pdf(tmp_path, "awkward", text)


def test_pdflatex_no_wrt(tmp_path):
    compile_pdf(tmp_path, "nowrt", latex_of(compile_text(NO_WRT, "a_b.mbs")))


def test_pdflatex_everything_of_interest(tmp_path):
    text = latex_of(compile_text(ALL_OF_INTEREST, "all.mbs"))
    assert "no rank condition is generated" in text and "2 equations (2 + 0 + 0)" in text
    compile_pdf(tmp_path, "all", text)


# ---------------------------------------------------------------- the mathematics

def _from_latex(tex: str, names: dict[str, str]) -> sympy.Expr:
    """Read back the LaTeX the printer writes for a polynomial (a small, exact inverse)."""
    ordered = sorted(names.items(), key=lambda nt: -len(nt[1]))
    pattern = "|".join(rf"(?<![\\A-Za-z]){re.escape(t)}(?![A-Za-z])" for _, t in ordered)
    index = {t: k for k, (_, t) in enumerate(ordered)}
    tex = re.sub(pattern, lambda m: f" V{index[m.group(0)]}V ", tex)
    symbols = {f"V{k}V": sympy.Symbol(name) for k, (name, _) in enumerate(ordered)}
    # a power of a sine or cosine is written \sin^{2}{\left(x\right)}
    tex = re.sub(r"\\(sin|cos)\^\{(\d+)\}", r"\1_pow\2", tex)
    powers = {f"{f}_pow{n}": (lambda n, g: lambda x: g(x) ** n)(n, g)
              for f, g in (("sin", sympy.sin), ("cos", sympy.cos)) for n in range(2, 10)}
    for a, b in [("\\left(", "("), ("\\right)", ")"), ("{-}", "-"), ("{}", ""), ("\\,", "*"),
                 ("\\pi", "pi"), ("\\mathrm{e}", "E"), ("\\cos", "cos"), ("\\sin", "sin")]:
        tex = tex.replace(a, b)
    tex = re.sub(r"\^\{(\d+)\}", r"**\1", tex)
    while "\\frac" in tex or "\\sqrt" in tex:
        tex = re.sub(r"\\frac\{([^{}]*)\}\{([^{}]*)\}", r"((\1)/(\2))", tex)
        tex = re.sub(r"\\sqrt\{([^{}]*)\}", r"sqrt(\1)", tex)
    tex = tex.replace("{", "(").replace("}", ")")
    tex = re.sub(r"(\d|\))\s+(sqrt|V|pi|\()", r"\1*\2", tex)  # '2 \sqrt{2}' is a product
    return sympy.sympify(tex, locals={**symbols, **powers, "pi": sympy.pi, "E": sympy.E})


@pytest.mark.parametrize("which", EXAMPLE_NAMES + ["stewart_simplified", "awkward", "chain6"])
def test_printed_equations_read_back_exactly(which):
    """Every printed equation, its lines joined, is exactly the IR's expression."""
    from mbsl.targets.latex import system_names
    system = {"stewart_simplified": lambda: compile_example("planar_stewart", simplify=True),
              "awkward": lambda: compile_text(AWKWARD, "a.mbs"),
              "chain6": lambda: compile_text(chain_source(6), "c.mbs")}.get(
        which, lambda: compile_example(which))()
    names = system_names(system)
    rank = system.rank
    p = MbslLatexPrinter(names, system.variable_names(), [n for n, _ in rank.multipliers])
    for e in system.equations:
        lines = p.lines(e.expr, 40.0, "0")
        text = " ".join(lines)
        assert text.endswith("= 0")
        back = _from_latex(text[:-3], names)
        assert sympy.expand(back - e.expr) == 0, (text, e.expr)
        assert all(width(line) <= 44 for line in lines if _top_level_signs(line) > 0)


def _top_level_signs(line: str) -> int:
    """The binary + and - of a printed line outside parentheses (the terms after its
    first): a single term may hold a sum inside a sine, sin(tp + pi/6)."""
    while True:
        shorter = re.sub(r"\\left\([^()]*\\right\)", "", line)
        if shorter == line:
            return line.count(" + ") + line.count(" - ")
        line = shorter


@pytest.mark.parametrize("which", ["three_r", "planar_stewart", "two_r", "chain6"])
def test_jacobian_entries_match_finite_differences(which):
    """The dPhi_z the report shows (matrix blocks or list), read back, against central
    differences of Phi at a random point."""
    import random
    from mbsl.targets.latex import _Report, system_names
    system = (compile_text(chain_source(6), "c.mbs") if which == "chain6"
              else compile_example(which))
    names = system_names(system)
    jac = _Report(system, TargetOptions()).jacobian()
    shown: dict[tuple[int, str], sympy.Expr] = {}
    z = list(system.rank.z)
    if jac["blocks"] is not None:
        col = 0
        for block in jac["blocks"]:
            for i, row in enumerate(block["rows"]):
                for j, cell in enumerate(row["cells"]):
                    shown[(i, z[col + j])] = _from_latex(cell, names)
            col += len(block["heads"])
        assert col == len(z)
    else:
        by_tex = {names[n]: n for n in z}
        for row in jac["list"]:
            for cell in row["cells"]:
                m = re.fullmatch(r"\$\\partial_\{(.*?)\} = (.*)\$", cell)
                shown[(row["number"] - 1, by_tex[m.group(1)])] = _from_latex(m.group(2), names)
    rng = random.Random(7)
    point = {sympy.Symbol(v.name): rng.uniform(-1, 1) for v in system.variables}
    point.update({k: float(v) for k, v in system.constant_values().items()})
    h = 1e-6
    phi = system.equations[:system.rank.n_phi]
    for i, e in enumerate(phi):
        f = sympy.lambdify(list(point), e.expr)
        for n in z:
            s = sympy.Symbol(n)
            up, down = dict(point), dict(point)
            up[s] += h
            down[s] -= h
            fd = (f(*up.values()) - f(*down.values())) / (2 * h)
            value = float(shown.get((i, n), sympy.Integer(0)).xreplace(point))
            assert abs(value - fd) < 1e-6 * max(1.0, abs(fd)), (i + 1, n, value, fd)
