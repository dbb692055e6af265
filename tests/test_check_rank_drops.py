"""mbslc check: rank drops of 2 or more of dPhi_z at points of the singularity set.

The rotary Delta with free arms (test_trace_dimensions.FREE_DELTA) has a self-motion on
which dPhi_z (the three rods' rows, the platform position's columns) has rank 1: two
ranks lost, a circle of multipliers at every configuration of a circle of platform
positions, a 2-dimensional component. check finds it, names the rods, and says what
the solver will face. The example itself, with its arm limits, has none; where two
arm limits are reached at once dPhi_z loses two ranks too, at isolated configurations
(a circle of multipliers, a curve: the expected dimension), and check warns of nothing.
"""

from __future__ import annotations

import os
import re

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # small matrices: one thread is fastest

import numpy as np

from conftest import EXAMPLES, compile_example
from mbsl.driver import compile_text
from mbsl.numeric import NumericSystem, numeric_rank
from mbsl.report import rank_drop_report, singular_points
from test_trace_dimensions import FREE_DELTA


def test_check_warns_of_the_self_motion_and_names_the_rods(mbslc, tmp_path):
    path = tmp_path / "free_delta.mbs"
    path.write_text(FREE_DELTA)
    code, out, err = mbslc("check", str(path))
    assert code == 0
    assert "  warnings: 1\n" in out
    assert "dPhi_z (generic rank 3) loses 1 rank at " in out and ", 2 ranks at " in out
    assert "the set's dimension observed there: 2 at " in out
    # one warning, at the first rod, with a note at each
    assert err.count("warning:") == 1
    assert f"{path}:9:1: warning: dPhi_z loses 2 ranks (rank 1 of 3) at " in err
    assert "there the constraints of rod f1, rod f2, rod f3 are dependent in z " \
           "(P_x, P_y, P_z), the multipliers form a circle" in err
    assert "a component of dimension 2, above the expected 1, which CUIK must cover " \
           "with boxes" in err
    assert "c_q1 = -0.6, s_q1 = 0.8, c_q2 = -0.6, s_q2 = 0.8, c_q3 = -0.6" in err
    for line, rod in ((9, "f1"), (10, "f2"), (11, "f3")):
        assert f"{path}:{line}:1: note: rod {rod} (line {line})" in err
    assert mbslc("check", str(path)) == (code, out, err)  # deterministic


def test_the_points_check_flags_are_the_self_motion():
    system = compile_text(FREE_DELTA, "free_delta.mbs")
    num = NumericSystem.from_system(system)
    points = singular_points(num)
    rows = [num.equations.index(row) for _, row in system.rank.multipliers]
    z = [num.index(n) for n in system.rank.z]
    c = [num.index(f"c_q{k}") for k in (1, 2, 3)]
    flagged = [x for x in points if numeric_rank(num.J(x)[np.ix_(rows, z)], 1e-6) == 1]
    assert len(flagged) >= 5 and len(flagged) < len(points)
    for x in flagged:  # every arm at cos q = -0.6: the self-motion, nothing else
        assert np.allclose(x[c], -0.6, atol=1e-8)
    for x in points:
        if not np.allclose(x[c], -0.6, atol=1e-6):
            assert numeric_rank(num.J(x)[np.ix_(rows, z)], 1e-6) == 2
    lines, warns = rank_drop_report(system, generic=3)
    assert len(warns) == 1 and "component of dimension 2" in warns[0].message


def test_check_of_the_example_with_its_arm_limits_warns_of_nothing(mbslc):
    code, out, err = mbslc("check", str(EXAMPLES / "rotary_delta.mbs"))
    assert code == 0 and err == ""
    assert "  warnings: 0\n" in out
    # two arms at their limit at once: two zero columns (t), a circle of multipliers at
    # one configuration, which is still a curve of the set
    assert "rank drops of 2 or more: at " in out
    assert "(expected 1: no component of higher dimension)" in out
    system = compile_example("rotary_delta")
    lines, warns = rank_drop_report(system, generic=9)
    assert warns == [] and lines


def test_check_of_a_generic_mechanism_says_one_rank_lost(mbslc):
    code, out, err = mbslc("check", str(EXAMPLES / "elbow_arm.mbs"))
    assert code == 0 and err == ""
    line = next(l for l in out.splitlines() if l.startswith("  singularity set: "))
    assert re.search(r"\(generic rank \d+\) loses 1 rank at \d+$", line), line
    assert "rank drops of 2" not in out
