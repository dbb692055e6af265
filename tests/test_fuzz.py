"""Property-based robustness: mutated examples and random token soups either
compile or raise MbslError, located inside the file, whose rendering works;
never any other exception (the CLI would show a traceback).

Derandomized (the same examples on every run) so that CI is reproducible;
sized to run in well under 30 seconds.
"""

from __future__ import annotations

import re
import signal
import time
from contextlib import contextmanager

from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from conftest import CORPUS_NAMES, EXAMPLES, GOLDEN, corpus_file, corpus_paths
from mbsl.driver import compile_text
from mbsl.errors import MbslError, render
from mbsl.frontend.mbs import decode
from mbsl.passes import Options
from mbsl.targets import TARGETS, TargetOptions, prepare

FILE = "fuzz.mbs"
_TEXTS = [p.read_text(encoding="utf-8") for p in sorted(EXAMPLES.glob("*.mbs"))]
# each example as it is, and without its comment lines (so that a truncation or
# a mutation lands in the statements more often)
SOURCES = _TEXTS + ["\n".join(line for line in t.splitlines() if not line.startswith("#"))
                    for t in _TEXTS]

BASE = settings(derandomize=True, deadline=None, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])


def fuzz(n: int) -> settings:
    return settings(BASE, max_examples=n)

TOKENS = [
    "mechanism", "const", "angle", "var", "eq", "limit", "output", "input", "singular",
    "wrt", "in", "as", "outputs", "inputs", "none",
    "x", "y", "g1", "g2", "c1", "s1", "l1", "pi", "deg", "L", "t", "cr_lim1", "c_x",
    "sin", "cos", "sqrt", "tan", "atan2", "log", "abs", "foo",
    "0", "1", "2", "-1", "0.5", ".5", "1e-3", "2.5E+2", "1e300", "1e999", "32", "33",
    "+", "-", "*", "/", "^", "**", "=", "==", "(", ")", "[", "]", ",", ":", ";",
    "#", "//", "\n", "@", "{", "\t", "é", "\"",
    # the mechanism statements
    "planar", "spatial", "body", "translating", "point", "revolute", "prismatic", "spherical",
    "universal", "leg", "rod", "patch", "axis", "axes", "along", "length", "normal",
    "corners", "bound", "section",
    "identity", "rot", "ground", "--", ".x", ".y", ".z", ".angle", ".orientation", "P", "j1",
    "link1", "platform", "ground(0, 0)", "ground(0, 0, 0)", "(1, 0)", "(0, 0, 1)",
]
CHARS = st.sampled_from(list("xyg12 0.e+-*/^()[],:;=#\n\t_a") + ["é", "\u00a0", "\x00"])


def check(text: str, file: str = FILE, options: Options = Options()) -> None:
    """Compile text (and render every target); only MbslError may come out."""
    try:
        system = compile_text(text, file, options)
        for target in TARGETS.values():
            target.render(prepare(system, target), TargetOptions(source_name=file))
    except MbslError as err:
        check_error(err, text, file)


def check_error(err: MbslError, text: str, file: str = FILE) -> None:
    diag = err.diagnostic
    assert diag.message
    n_lines = max(len(text.splitlines()), 1)
    if diag.span is not None:
        s = diag.span
        assert s.file == file
        assert 1 <= s.line <= s.end_line <= n_lines, (s, n_lines)
        assert s.column >= 1
        out = render(diag, {file: text})
        assert out.startswith(f"{file}:{s.line}:{s.column}: error: ")
        lines = out.splitlines()
        assert len(lines) >= 3 and "^" in lines[2], out  # the source line and the caret
    for note in diag.notes:
        if note.span is not None:
            assert 1 <= note.span.line <= n_lines
    render(diag, {file: text})


# ------------------------------------------------------------ mutations

@st.composite
def mutated(draw, sources=SOURCES, tokens=TOKENS, chars=CHARS, numbers=()):
    """A source with one to three mutations; with numbers, one kind of mutation replaces
    a numeral of the text by one of them."""
    text = draw(st.sampled_from(sources))
    kinds = ["delete", "insert", "replace", "truncate", "swap", "token", "drop_line",
             "dup_line"] + (["number"] * 2 if numbers else [])
    for _ in range(draw(st.integers(1, 3))):
        kind = draw(st.sampled_from(kinds))
        n = len(text)
        if kind == "number":
            found = list(re.finditer(r"(?<![\w.])(\d+(\.\d+)?|\.\d+)([eE][+-]?\d+)?", text))
            if found:
                m = draw(st.sampled_from(found))
                text = text[:m.start()] + draw(st.sampled_from(numbers)) + text[m.end():]
        elif kind == "delete" and n:
            i = draw(st.integers(0, n - 1))
            j = draw(st.integers(i + 1, min(n, i + 8)))
            text = text[:i] + text[j:]
        elif kind == "insert":
            i = draw(st.integers(0, n))
            text = text[:i] + draw(st.text(chars, min_size=1, max_size=3)) + text[i:]
        elif kind == "replace" and n:
            i = draw(st.integers(0, n - 1))
            text = text[:i] + draw(chars) + text[i + 1:]
        elif kind == "truncate":
            text = text[:draw(st.integers(0, n))]
        elif kind == "token":
            i = draw(st.integers(0, n))
            text = text[:i] + " " + draw(st.sampled_from(tokens)) + " " + text[i:]
        else:
            lines = text.split("\n")
            if len(lines) < 2:
                continue
            i = draw(st.integers(0, len(lines) - 1))
            j = draw(st.integers(0, len(lines) - 1))
            if kind == "swap":
                lines[i], lines[j] = lines[j], lines[i]
            elif kind == "drop_line":
                del lines[i]
            else:
                lines.insert(j, lines[i])
            text = "\n".join(lines)
    return text


@fuzz(150)
@given(mutated())
def test_mutated_examples(text):
    check(text)


#: The examples that describe a mechanism by its bodies and joints.
MECHANISM_SOURCES = [t for t in SOURCES
                     if any(line.strip() in ("planar", "spatial") for line in t.splitlines())]


@fuzz(100)
@given(mutated(MECHANISM_SOURCES))
def test_mutated_mechanism_examples(text):
    check(text)


_KINDS = r"^(?:revolute|prismatic|leg|rod|spherical|universal|patch)"
_JOINT = _KINDS + r"\b"
_EXTRA_LINES = [
    "limit {n} in [0, 1]", "bound {n} in [-1, 1]", "input {n}", "output {n}", "output {n}.x",
    "bound {n}.x in [-1, 1]", "section {n}.x = 0.5", "limit {n}.angle in [-1, 1]",
    "section {n}.angle = 0", "eq {n}.x = {n}.y", "singular wrt {n}", "eq cos({n}) = 0.5",
    "section {n}.orientation = identity", "body extra", "point Px = {b}(0, 0)",
    "revolute jx: {b}(1, 0) -- {c}(0, 0)", "rod rx: {b}(1, 0) -- ground(0, 1) length 1",
    "leg lx: {b}(0, 0) -- ground(1, 1)", "prismatic px: {b}(0, 0) -- {c}(0, 0) along (1, 0)",
]
_OPTIONS = [" along (1, 0)", " along (0, 0, 1)", " length 2", " length 0", " axis (0, 0, 1)",
            " as (cq, sq)", " axes (1, 0, 0), (0, 1, 0)"]


@st.composite
def edited_mechanism(draw):
    """A mechanism example edited the way a user edits one: a joint of another kind,
    another body, a line dropped or repeated, an option, a role, a bound or a section
    on one of its names, a coordinate changed, planar for spatial. Each result still
    parses more often than not, so the mechanism layer's checks are reached."""
    text = draw(st.sampled_from(MECHANISM_SOURCES))
    lines = [line for line in text.splitlines() if not line.startswith("#")]
    bodies = sorted(set(re.findall(r"\b(\w+)\(", text)) - {"cos", "sin", "sqrt", "rot"})
    names = sorted(set(re.findall(_KINDS + r"\s+(\w+)", text, re.M)
                       + re.findall(r"^point\s+(\w+)", text, re.M)
                       + re.findall(r"^body\s+(\w+)", text, re.M)))
    for _ in range(draw(st.integers(1, 4))):
        i = draw(st.integers(0, len(lines) - 1))
        kind = draw(st.sampled_from(["drop", "repeat", "body", "kind", "number", "option",
                                     "extra", "dimension", "geometry"]))
        if kind == "drop" and len(lines) > 1:
            del lines[i]
        elif kind == "repeat":
            lines.insert(draw(st.integers(0, len(lines))), lines[i])
        elif kind == "body":
            lines[i] = re.sub(r"\b\w+\(", draw(st.sampled_from(bodies + ["ground"])) + "(",
                              lines[i], count=1)
        elif kind == "kind":
            lines[i] = re.sub(_JOINT, draw(st.sampled_from(
                ["revolute", "prismatic", "leg", "rod", "spherical", "universal", "patch"])),
                lines[i])
        elif kind == "number":
            lines[i] = re.sub(r"\b\d+(\.\d+)?\b", draw(st.sampled_from(
                ["0", "1e6", "-2", "1e-9", "3"])), lines[i], count=1)
        elif kind == "option":
            lines[i] += draw(st.sampled_from(_OPTIONS))
        elif kind == "extra":
            lines.append(draw(st.sampled_from(_EXTRA_LINES)).format(
                n=draw(st.sampled_from(names)), b=draw(st.sampled_from(bodies)),
                c=draw(st.sampled_from(bodies))))
        elif kind == "dimension":  # a 2D point made 3D, or the other way
            lines[i] = (re.sub(r"\(([^(),]+),([^(),]+)\)", r"(\1,\2, 0)", lines[i], count=1)
                        if draw(st.booleans()) else
                        re.sub(r"\(([^(),]+),([^(),]+),([^(),]+)\)", r"(\1,\2)", lines[i],
                               count=1))
        elif kind == "geometry":
            swap = {"planar": "spatial", "spatial": "planar"}
            lines = [swap.get(line.strip(), line) for line in lines]
    return "\n".join(lines) + "\n"


@fuzz(100)
@given(edited_mechanism())
def test_edited_mechanism_examples(text):
    check(text)


@st.composite
def token_soup(draw):
    words = draw(st.lists(st.sampled_from(TOKENS), min_size=0, max_size=30))
    seps = draw(st.lists(st.sampled_from([" ", " ", "", "\n"]), min_size=len(words),
                         max_size=len(words)))
    return "".join(w + s for w, s in zip(words, seps))


@fuzz(300)
@given(token_soup())
def test_token_soup(text):
    check(text)


PREAMBLE = ("var x in [-5, 5], y in [-5, 5]\nangle g1 as (c1, s1), g2\nconst l1 = 2\n"
            "eq x = l1*cos(g1) + cos(g2)\n")


@fuzz(300)
@given(st.lists(st.sampled_from(TOKENS[15:]), min_size=1, max_size=12))
def test_random_expressions_in_an_equation(words):
    # past the statement keywords: the front end accepts more of these, so the
    # checks of lower.py (powers, divisions, functions, angles) are reached
    check(PREAMBLE + "eq y = " + " ".join(words) + "\n")


@fuzz(100)
@given(st.sampled_from(SOURCES), st.data())
def test_mutated_bytes(text, data):
    raw = bytearray(text.encode("utf-8"))
    for _ in range(data.draw(st.integers(1, 3))):
        i = data.draw(st.integers(0, len(raw) - 1))
        raw[i] = data.draw(st.integers(0, 255))
    try:
        decoded = decode(FILE, bytes(raw))
    except MbslError as err:
        assert err.span is not None and err.span.file == FILE
        assert "not UTF-8" in err.message
        return
    check(decoded)


# ------------------------------------------------------------ the .cuik front end
# The corpus files (and the small inputs of the import tests), mutated the same way,
# with CUIK's words and numbers that are out of range, huge powers and long exponents.
# Each input gets a time limit: an input that makes the front end compute for seconds
# (0.31e30853482 once took 45 s) fails the test instead of stalling it.

CUIK_FILE = "fuzz.cuik"
# the fragments of the corpus (files that \input others) stop at their first undeclared
# name; the complete files, twice, and without their comment lines, reach the end
_FRAGMENTS = {"CableRobot__cable_eqs", "FiveBars__FiveBars_extra", "FourBars__extra",
              "FiveBars__singularityAvoidance_eqs", "ParallelPlatform__Griffis-Duffy_extra",
              "UPU3__extra_eq_Tsai", "UPU3__extra_eq_rot", "Unicycle__Unicycle_constraints"}
_CUIK_FILES = sorted(GOLDEN.glob("import/*.cuik")) + corpus_paths()
_CUIK_TEXTS = [p.read_text(encoding="latin-1") for p in _CUIK_FILES]
CUIK_SOURCES = _CUIK_TEXTS + ["\n".join(line for line in t.splitlines()
                                        if not line.lstrip().startswith(("%", "#", "//")))
                              for p, t in zip(_CUIK_FILES, _CUIK_TEXTS)
                              if p.stem not in _FRAGMENTS]
CUIK_TOKENS = [
    "[CONSTANTS]", "[SYSTEM VARS]", "[SECONDARY VARS]", "[DUMMY VARS]", "[CARTESIAN VARS]",
    "[SYSTEM EQS]", "[COORD EQS]", "[DUMMY EQS]", "[SEARCH]", "[FOO]", "DEPTH FIRST", "MIN",
    ":=", ":", "~", "[", "]", ",", ";", "=", "<=", ">=", "<", "==", "?", "(", ")",
    "+", "-", "*", "/", "^", "x", "y", "a", "PI", "INF", "SIN", "COS", "SQRT", "EXP", "TX",
    "DIFF", "foo", "%", "/*", "*/", "{", "\n", "é",
]
CUIK_NUMBERS = ["0", "1", "2", "0.5", ".5", "1e-3", "1e300", "1e-300", "1e400", "1e-400",
                "1e5000", "0.31e30853482", "1" + "0" * 1200, "10^400", "2^100000", "0.5^2000",
                "1.0001^100000", "1e200*1e200", "1e-200*1e-200", "10^(10^300)", "3^-2"]
CUIK_TOKENS += CUIK_NUMBERS
CUIK_CHARS = st.sampled_from(list("xya12 0.e+-*/^()[],:;=%\n\t_~?") + ["é", "\x00"])
LIMIT = 5.0  # CPU seconds per input: the largest corpus file compiles in about 1 s


class Hang(Exception):
    pass


@contextmanager
def time_limit(seconds: float):
    """Raise Hang in the test if the block uses more than seconds of CPU time (a timer
    on the process's own CPU time, SIGVTALRM, Unix): other processes on a busy CI
    machine slow the wall clock, not this."""
    def expired(signum, frame):
        raise Hang(f"an input ran for more than {seconds} s of CPU time")
    previous = signal.signal(signal.SIGVTALRM, expired)
    signal.setitimer(signal.ITIMER_VIRTUAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_VIRTUAL, 0)
        signal.signal(signal.SIGVTALRM, previous)


def _first_variable(text: str):
    m = re.search(r"^\s*([A-Za-z_]\w*)\s*:\s*\[", text, re.M)
    return (m.group(1),) if m else None


def test_the_corpus_is_fuzzed():
    for name in CORPUS_NAMES:
        corpus_file(name)
    assert len(CUIK_SOURCES) >= 2 * len(CORPUS_NAMES)


_BLOCKS = (GOLDEN / "import" / "blocks.cuik").read_text(encoding="utf-8")


# the mutations that were a hang or a traceback, always tried (the random ones vary)
@fuzz(200)
@given(mutated(CUIK_SOURCES, CUIK_TOKENS, CUIK_CHARS, CUIK_NUMBERS), st.booleans())
@example(_BLOCKS.replace("L := 2 ", "L := 0.31e30853482 "), False)
@example(_BLOCKS.replace("x : [-L, L]", "x : [-1e5000, L]"), False)
@example(_BLOCKS.replace("w = x*y;", "w = 1e-400*x*y;"), True)
def test_mutated_cuik_files(text, with_wrt):
    # with --wrt of the first variable, the rank pass runs on the imported system too
    options = Options(wrt=_first_variable(text) if with_wrt else None)
    start = time.process_time()
    with time_limit(LIMIT):
        check(text, CUIK_FILE, options)
    assert time.process_time() - start < LIMIT


# ------------------------------------- the mechanism statements, through the CLI (issue 17)

_CLI_KINDS = ("revolute", "prismatic", "spherical", "universal", "leg", "rod", "patch")
_NUMBERS = ("0", "1", "-1", "1e300", "1e-300", "0.5", "1e200", "3", "999999", "2*pi")
_MECHANISMS = [p for p in sorted(EXAMPLES.glob("*.mbs"))
               if re.search(r"^(planar|spatial)\b", p.read_text(encoding="utf-8"), re.M)]


def _mutant(rng, text: str) -> str:
    """One to three of: a joint of another kind, a number changed, a name renamed (to
    another name of the file or a keyword), a line duplicated or dropped."""
    lines = text.splitlines()
    for _ in range(rng.randint(1, 3)):
        k = rng.randrange(len(lines))
        line = lines[k]
        move = rng.randrange(5)
        if move == 0 and line.split(" ", 1)[0] in _CLI_KINDS:
            lines[k] = rng.choice(_CLI_KINDS) + " " + line.split(" ", 1)[1]
        elif move == 1 and re.search(r"\d", line):
            numbers = list(re.finditer(r"\d+(\.\d+)?", line))
            m = rng.choice(numbers)
            lines[k] = line[:m.start()] + rng.choice(_NUMBERS) + line[m.end():]
        elif move == 2:
            names = re.findall(r"\b[A-Za-z_]\w*\b", text)
            if names:
                old = rng.choice(names)
                new = rng.choice(names + ["rod", "axis", "ground", "length", "P"])
                lines[k] = re.sub(rf"\b{re.escape(old)}\b", new, line)
        elif move == 3:
            lines.insert(k, line)
        else:
            del lines[k]
            if not lines:
                lines = [line]
    return "\n".join(lines) + "\n"


def test_mutated_mechanisms_through_the_cli(tmp_path, capsys):
    """Mutants of every mechanism example compiled by the CLI: exit 0, 1 or 2, never a
    traceback (any other exception fails the test here)."""
    import random
    from mbsl.cli import main
    rng = random.Random(17)
    start = time.monotonic()
    statuses = []
    for n in range(200):
        source = rng.choice(_MECHANISMS)
        text = _mutant(rng, source.read_text(encoding="utf-8"))
        path = tmp_path / f"m{n}.mbs"
        path.write_text(text, encoding="utf-8")
        capsys.readouterr()
        try:
            code = main([str(path), "-o", str(tmp_path / "out.cuik")])
        except SystemExit as exc:
            code = exc.code
        out, err = capsys.readouterr()
        assert code in (0, 1, 2), (code, text, err)
        assert "Traceback" not in err, (text, err)
        if code == 1:
            assert err.startswith((str(path), "mbslc: error:")), (text, err)
        statuses.append(code)
        if time.monotonic() - start > 20:
            break
    assert 0 in statuses and 1 in statuses  # the mutants reach both outcomes
