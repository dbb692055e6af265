"""Shared fixtures: paths, compiling the examples, golden files.

Golden files live in tests/golden/. After a deliberate change of output,
review the diff and rewrite them with

    pytest --update-golden

The project's own data files are in the repository: tests/reference/ (the
report's systems), tests/cuik-solutions/ (the real solver's outputs on our
systems), tests/urdf/, tests/twins/, tests/sol/, tests/sections/. Files of the CuikSuite
distribution (GPLv3: its example .cuik files, the corpus) stay outside: they
are read from ../shared (MBSL_SHARED names another folder) or from a CuikSuite
checkout named by MBSL_CUIKSUITE, and the tests that need them skip without
them (fail where CI is set).
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from mbsl.driver import compile_file
from mbsl.passes import Options

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"
GOLDEN = Path(__file__).resolve().parent / "golden"
TESTS = Path(__file__).resolve().parent
REFERENCE = TESTS / "reference"
SOLUTIONS = TESTS / "cuik-solutions"
SHARED = Path(os.environ.get("MBSL_SHARED", ROOT.parent / "shared"))
CUIKSUITE_VAR = "MBSL_CUIKSUITE"

#: The corpus of real .cuik files from CuikSuite's examples, named FOLDER__FILE (the
#: example folder and the file): ../shared/cuik-corpus/FOLDER__FILE, or
#: $MBSL_CUIKSUITE/examples/FOLDER/FILE in a CuikSuite checkout.
CORPUS_NAMES = [
    "CableRobot__cable_eqs.cuik", "FiveBars__FiveBars_extra.cuik",
    "FiveBars__FiveBars_sing.cuik", "FiveBars__singularityAvoidance_eqs.cuik",
    "FourBars__extra.cuik", "ParallelPlatform__Dietmeier.cuik",
    "ParallelPlatform__Griffis-Duffy_extra.cuik", "RobotHand__wafr_no_limits.cuik",
    "SingFree__3RPR.cuik", "SingFree__3RPR_full.cuik", "SingFree__3RPR_sing.cuik",
    "SingFree__simple.cuik", "SingFree__simple_sing.cuik", "Torus__torus_canny.cuik",
    "UPU3__extra_eq_Tsai.cuik", "UPU3__extra_eq_rot.cuik",
    "Unicycle__Unicycle_constraints.cuik", "Welding__Welding0D.cuik",
]

EXAMPLE_NAMES = sorted(p.stem for p in EXAMPLES.glob("*.mbs"))


def pytest_addoption(parser):
    parser.addoption("--update-golden", action="store_true", default=False,
                     help="rewrite the golden files in tests/golden from the current output")


def compile_example(name: str, **options):
    return compile_file(str(EXAMPLES / f"{name}.mbs"), Options(**options))


def kinematic_phi(system):
    """Φ of a system (its kinematic, circle and limit rows) over q, as a NumericSystem."""
    from mbsl.numeric import NumericSystem, phi_indices
    rows, q = phi_indices(system)
    return NumericSystem.from_system(system, equations=rows, variables=q)


def assert_projected_configurations_solve(full, lean, count: int = 6) -> None:
    """Configurations of ``full`` (a lowering that keeps more variables), restricted to
    ``lean``'s variables (all of which it has), solve lean's Φ, whose rows are independent
    there, and both have the same mobility: lean's zero set is full's, projected."""
    import numpy as np
    from mbsl.numeric import assembled_configurations, numeric_rank
    whole, configs = assembled_configurations(full, count=count)
    assert len(configs) >= 4
    phi = kinematic_phi(lean)
    assert set(phi.names) <= set(whole.names)
    cols = [whole.names.index(n) for n in phi.names]
    for x in configs:  # (Φ holds whatever the bounds)
        y = x[cols]
        assert np.abs(phi.F(y)).max() < 1e-9
        assert numeric_rank(phi.J(y)) == phi.m
    assert whole.n - numeric_rank(whole.J(configs[0])) == phi.n - phi.m


#: examples/gough_stewart_ups.mbs with the platform allowed down to z = 0.2, where a leg
#: can reach its universal joint's lock: the legs keep their joints' angles and frames
#: (the full universal-prismatic-spherical lowering, 114 variables)
UPS_LOCK_REACHABLE = ("platform.z in [0.7, 2.5]", "platform.z in [0.2, 2.5]")


#: examples/three_rps.mbs without the platform's tilt bound: the platform may turn upside
#: down, its strokes reach their limits at the section, and the system is the 33 variables
#: it was before the bound (the limit curves, the arcs near them: test_trace_crossings)
RPS_FREE_TILT = ("point N = platform(0, 0, 0.5)\nbound N.z in [1.25, 1.5]\n", "")


def compile_variant(name: str, old: str, new: str, **options):
    """An example with one piece of its text replaced (which must be there)."""
    path = EXAMPLES / f"{name}.mbs"
    text = path.read_text()
    assert old in text, f"{old!r} is not in {path.name}"
    return compile_file(str(path), Options(**options), text=text.replace(old, new))


@pytest.fixture
def golden(request):
    """golden(name, text): compare text with tests/golden/NAME (or rewrite it)."""
    update = request.config.getoption("--update-golden")

    def check(name: str, text: str) -> None:
        path = GOLDEN / name
        if update:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(text, encoding="utf-8")
            return
        if not path.exists():
            pytest.fail(f"no golden file {path}; run pytest --update-golden and review it")
        expected = path.read_text(encoding="utf-8")
        assert text == expected, (f"output differs from {path}; if the change is intended, "
                                  "review it and run pytest --update-golden")

    return check


#: On a CI machine (CI=true, as CI services set it) what a test needs must be there: a
#: missing CuikSuite file or pdflatex fails the test instead of skipping it.
IN_CI = os.environ.get("CI", "").strip().lower() not in ("", "0", "false", "no")


def cuiksuite_path(where: str, example: str | None = None) -> Path | None:
    """Where a CuikSuite file is, or None: SHARED/WHERE (e.g. 'cuik-corpus/A__b.cuik'),
    else $MBSL_CUIKSUITE/examples/EXAMPLE (by default the FOLDER__FILE name as
    FOLDER/FILE)."""
    local = SHARED / where
    if local.exists():
        return local
    checkout = os.environ.get(CUIKSUITE_VAR, "").strip()
    if checkout:
        if example is None:
            folder, _, name = Path(where).name.partition("__")
            example = f"{folder}/{name}"
        path = Path(checkout) / "examples" / example
        if path.exists():
            return path
    return None


def cuiksuite(where: str, example: str | None = None) -> Path:
    """A file of the CuikSuite distribution (GPLv3, kept outside the repository), found as
    cuiksuite_path says; else skip the test, or fail it in CI, saying what would run it."""
    path = cuiksuite_path(where, example)
    if path is None:
        if example is None:
            folder, _, name = Path(where).name.partition("__")
            example = f"{folder}/{name}"
        message = (f"needs CuikSuite's examples/{example} (GPLv3, not in the repository): "
                   f"set {CUIKSUITE_VAR} to a CuikSuite checkout, or MBSL_SHARED to a folder "
                   f"with {where} (default ../shared; now {SHARED})")
        if IN_CI:
            pytest.fail(message + ", and CI is set: the tests that need it must run")
        pytest.skip(message)
    return path


def corpus_paths() -> list[Path]:
    """The corpus files found (none without ../shared/cuik-corpus or MBSL_CUIKSUITE)."""
    found = (cuiksuite_path(f"cuik-corpus/{name}") for name in CORPUS_NAMES)
    return [p for p in found if p is not None]


def corpus_file(name: str) -> Path:
    """One corpus file, or skip (fail in CI) saying what would run the test."""
    return cuiksuite(f"cuik-corpus/{name}")


@pytest.fixture
def mbslc(capsys):
    """mbslc(*args) -> (exit status, stdout, stderr), running the CLI in-process."""
    from mbsl.cli import main

    def run(*args: str):
        capsys.readouterr()
        try:
            code = main(list(args))
        except SystemExit as exc:  # argparse: usage errors, --help, --version
            code = exc.code if isinstance(exc.code, int) else 1
        out, err = capsys.readouterr()
        return code, out, err

    return run
