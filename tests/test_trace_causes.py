"""trace says which part of the singular set is a joint at a limit (the report's method:
a limit's slack circle meets the set where the joint reaches it) and which is interior."""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np
import pytest

from conftest import compile_example
from mbsl.numeric import NumericSystem
from mbsl.trace import causes_sentence, limit_causes, trace


@pytest.fixture(scope="module")
def three_r():
    system = compile_example("three_r_joints")
    num = NumericSystem.from_system(system)
    return system, num, trace(num, 200, 0.05, 0)


def _limited_angle(system, num, piece, lim):
    """The limited expression (a combination of angles) along a piece, wrapped to (-pi, pi]."""
    angles = {a.name: (a.cos, a.sin) for a in system.angles}
    theta = np.zeros(len(piece))
    for name, k in lim.angle_terms:
        c, s = angles[name]
        theta += k * np.arctan2(piece[:, num.index(s)], piece[:, num.index(c)])
    return np.angle(np.exp(1j * theta))


def test_each_curve_is_at_the_limits_it_names(three_r):
    system, num, result = three_r
    causes = limit_causes(system, num, result)
    assert len(causes) == len(result.pieces)
    interior = at_limit = 0
    by_joint = {lim.subject: lim for lim in system.limits}
    assert sorted(by_joint) == ["j1", "j2", "j3"]
    for piece, cause in zip(result.pieces, causes):
        if cause is None:
            continue
        named = dict(cause)
        for joint, lim in by_joint.items():
            q = _limited_angle(system, num, piece, lim)
            if joint in named:  # every point of the curve at that end of [-pi/3, pi/3]
                end = np.pi / 3 if named[joint] == "upper" else -np.pi / 3
                assert np.allclose(q, end, atol=1e-5), (joint, named)
            else:  # inside its limits (at most its end points touch one)
                assert np.mean(np.abs(np.abs(q) - np.pi / 3) > 1e-4) > 0.5, (joint, named)
        interior += not cause
        at_limit += bool(cause)
    # the report's 3R: the arm stretched (an interior curve) and joint-limit curves
    assert interior >= 1 and at_limit >= 3


def test_the_sentence_counts_by_cause():
    causes = [[], [("j2", "upper")], [("j2", "upper")], None, [("j1", "lower"), ("j3", "upper")]]
    assert causes_sentence(causes, "curves") == (
        "4 curves by cause: 1 interior singularity (no joint at a limit), 3 at a joint limit "
        "(j1: 1, j2: 2, j3: 1; 1 of them at two or more limits)")


def test_trace_prints_the_causes(mbslc):
    from conftest import EXAMPLES
    code, out, err = mbslc("trace", str(EXAMPLES / "three_r_joints.mbs"), "-q")
    assert code == 0, err
    line = out.splitlines()[1]
    assert line.startswith("  ") and " curves by cause: " in line
    assert "(no joint at a limit)" in line
    assert "at a joint limit (j1: " in line and "j2: " in line and "j3: " in line
