"""mbslc trace --compare: CUIK's boxes (real solver output, tests/cuik-solutions)
against the numerically traced curves, both ways.

The box size is the SIGMA of each file; the planar_stewart fixture was made
without --simplify, as trace runs here. The comparison is in the
configuration variables (mbsl/boxes.py says why); the tests also check that
it notices what is missing, on either side.
"""

from __future__ import annotations

import dataclasses
import os
import re

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np
import pytest

from conftest import EXAMPLES, SOLUTIONS, compile_example, cuiksuite
from mbsl.boxes import compare, report
from mbsl.frontend.sol import read_file
from mbsl.numeric import NumericSystem
from mbsl.targets.cuik import safe_names
from mbsl.trace import trace

EXAMPLES_COMPARED = ("three_r", "planar_stewart", "five_bar")


@pytest.fixture(scope="module")
def traced():
    """name -> (system, numeric system, trace result), traced once per example."""
    cache = {}

    def get(name):
        if name not in cache:
            system = compile_example(name)
            num = NumericSystem.from_system(system)
            cache[name] = (system, num, trace(num, n_seeds=200, step=0.05, seed=0))
        return cache[name]

    return get


def _sol(name):
    return read_file(str(SOLUTIONS / f"{name}.sol"))[0]


@pytest.mark.parametrize("name", EXAMPLES_COMPARED)
def test_trace_and_cuik_agree(traced, name):
    system, num, result = traced(name)
    sol = _sol(name)
    ag = compare(sol, result, num, safe_names(system))
    assert ag.sigma == sol.sigma and ag.tol == 1e-6
    assert "xi1" not in ag.variables and "x" in ag.variables
    assert ag.points_share >= 0.99, report(ag, sol, result, num, ("x", "y"))
    assert ag.boxes_share >= 0.97, report(ag, sol, result, num, ("x", "y"))


def test_missing_boxes_are_noticed_and_located(traced):
    # CUIK's boxes with y > 2 removed: the traced points there are off the boxes
    system, num, result = traced("three_r")
    sol = _sol("three_r")
    y = sol.names.index("y")
    cut = dataclasses.replace(sol, boxes=tuple(b for b in sol.boxes if b.lo[y] < 2))
    ag = compare(cut, result, num, safe_names(system))
    traced_y = result.points[:, num.index("y")]
    # a traced point beyond y = 2.5 is more than one box size from every box left
    assert ag.points_share < 1 - np.mean(traced_y > 2.5) + 1e-9
    assert ag.boxes_share == 1.0
    text = report(ag, cut, result, num, ("x", "y"))
    assert "traced points off the boxes:" in text and "curve " in text
    at = [float(part.split("y = ")[1].rstrip()) for part in text.splitlines()
          if part.startswith("  curve ")]
    assert at and min(at) > 2  # where: the farthest points of each curve are above y = 2


def test_missing_curves_are_noticed_and_located(traced):
    # the traced curves cut off above y = 3: the boxes there have no curve
    system, num, result = traced("three_r")
    sol = _sol("three_r")
    y = num.index("y")
    pieces, labels = [], []
    for piece, label in zip(result.pieces, result.labels):
        low = piece[:, y] < 3
        edges = np.flatnonzero(np.diff(np.r_[0, low.astype(int), 0]))
        for a, b in zip(edges[::2], edges[1::2]):  # the runs of points below y = 3
            pieces.append(piece[a:b])
            labels.append(label)
    cut = dataclasses.replace(result, pieces=pieces, labels=labels)
    ag = compare(sol, cut, num, safe_names(system))
    assert ag.points_share == 1.0 and ag.boxes_share < 0.97
    text = report(ag, sol, cut, num, ("x", "y"))
    lines = [ln for ln in text.splitlines() if ln.startswith("  box ")]
    assert lines and all("(line " in ln and "from the traced curves" in ln for ln in lines)
    # the boxes named are the ones far from what is left, all above y = 3 - one box
    j = sol.names.index("y")
    for ln in lines:
        number = int(ln.split()[1])
        assert sol.boxes[number - 1].hi[j] > 3 - sol.sigma
    # and they hold solutions the cut trace lacks: Newton from their centres finds them
    assert all(ln.endswith("; a solution in reach, not traced") for ln in lines)
    head = [ln for ln in text.splitlines()
            if ln.startswith("CUIK boxes no traced curve crosses: ")][0]
    bad, found, new = (int(w) for w in re.findall(
        r"crosses: (\d+); .* within [\d.]+ of (\d+), (\d+) of them", head)[0])
    assert bad == round((1 - ag.boxes_share) * len(sol.boxes))
    assert found >= 0.95 * bad and new > 0 and "the trace did not reach" in head


def test_boxes_away_from_the_set_hold_no_solution(traced):
    """CUIK's boxes moved 0.5 along x: no traced curve crosses most of them, and Newton
    from their centres does not find a solution within one box size of most."""
    system, num, result = traced("three_r")
    sol = _sol("three_r")
    x = sol.names.index("x")
    moved = dataclasses.replace(sol, boxes=tuple(dataclasses.replace(
        b, lo=tuple(v + 0.5 * (i == x) for i, v in enumerate(b.lo)),
        hi=tuple(v + 0.5 * (i == x) for i, v in enumerate(b.hi))) for b in sol.boxes))
    ag = compare(moved, result, num, safe_names(system))
    assert ag.boxes_share < 0.3
    text = report(ag, moved, result, num, ("x", "y"))
    head = [ln for ln in text.splitlines()
            if ln.startswith("CUIK boxes no traced curve crosses: ")][0]
    bad, found, new = (int(w) for w in re.findall(
        r"crosses: (\d+); .* within [\d.]+ of (\d+), (\d+) of them", head)[0])
    assert "the 400 farthest" in head and found < 0.2 * 400
    assert [ln for ln in text.splitlines() if ln.startswith("  box ")][0].endswith(
        "; no solution found near it")


def test_another_systems_boxes_are_not_solved(traced):
    """Boxes without every variable of the system: no Newton run, and the report says
    nothing of solutions."""
    system, num, result = traced("three_r")
    sol = _sol("five_bar")
    ag = compare(sol, result, num, safe_names(system))
    text = report(ag, sol, result, num, ("x", "y"))
    assert "CUIK boxes no traced curve crosses:\n" in text and "Newton" not in text


def test_another_systems_boxes_disagree(traced):
    # five_bar's boxes share x, y, c1, s1, c2, s2 with the 3R arm, not its curves
    system, num, result = traced("three_r")
    ag = compare(_sol("five_bar"), result, num, safe_names(system))
    assert ag.variables == ("x", "y", "c1", "s1", "c2", "s2")
    assert ag.points_share < 0.2 and ag.boxes_share < 0.2


def test_cli_trace_compare(mbslc, tmp_path):
    png = tmp_path / "c.png"
    sol = SOLUTIONS / "five_bar.sol"
    code, out, err = mbslc("trace", str(EXAMPLES / "five_bar.mbs"), "--plot", "x,y",
                           "--compare", str(sol), "-o", str(png), "-q")
    assert code == 0, err
    lines = out.splitlines()
    assert lines[0].startswith("five_bar: ") and lines[0].endswith(f"wrote {png}")
    assert lines[1].startswith(f"compared with {sol} (1348 boxes) in 6 configuration variables")
    points = [ln for ln in lines if ln.startswith("traced points on the CUIK boxes: ")][0]
    boxes = [ln for ln in lines if ln.startswith("CUIK boxes on the traced curves: ")][0]
    assert float(points.split(": ")[1].split(" %")[0]) >= 99
    assert float(boxes.split(": ")[1].split(" %")[0]) >= 97
    assert png.read_bytes()[:4] == b"\x89PNG"


def test_cli_trace_compare_errors(mbslc, tmp_path):
    code, _, err = mbslc("trace", str(EXAMPLES / "two_r.mbs"), "--compare",
                         str(tmp_path / "none.sol"))
    assert code == 1 and "no such file" in err


def test_cli_trace_compare_with_another_systems_boxes(mbslc):
    """CuikSuite's own Welding0D.sol (not one of ours): it has no variable x."""
    welding = cuiksuite("cuik-solutions/Welding0D.sol", "Welding/Welding0D.sol")
    code, _, err = mbslc("trace", str(EXAMPLES / "slider_crank.mbs"), "--plot", "x,th",
                         "--compare", str(welding), "-q")
    assert code == 1 and "the boxes have no variable x" in err
