"""The 6-UPS Gough-Stewart section traced as before its speed-up: every curve the trace
found then (tests/traces/gough_stewart_ups.csv: up to 8 points spread along each of its
39 components, in the platform position and the universal joints' angles) is found now,
as a curve of the same dimension, and every point found now is on the set.

Each configuration of the platform has 64 of the 6-UPS's: each universal joint reaches a
leg direction with two pairs of angles, (a, b) and (a + pi, pi - b); the components are
those copies of the section's curve, as far as the seeds reach them."""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from pathlib import Path

import numpy as np
import pytest

from conftest import compile_example
from mbsl.numeric import RESIDUAL, NumericSystem
from mbsl.trace import trace

REFERENCE = Path(__file__).parent / "traces" / "gough_stewart_ups.csv"


@pytest.fixture(scope="module")
def ups():
    num = NumericSystem.from_system(compile_example("gough_stewart_ups"))
    return num, trace(num)


def _reference():
    lines = [l for l in REFERENCE.read_text().splitlines() if not l.startswith("#")]
    names = lines[0].split(",")
    return names, np.array([[float(v) for v in l.split(",")] for l in lines[1:]])


def test_every_curve_found_before_is_found(ups):
    num, result = ups
    names, old = _reference()
    new = result.points[:, [num.index(n) for n in names]]
    # within one step (0.05, the step of both traces) in the max norm over these columns
    far = [k for k, p in enumerate(old) if np.min(np.max(np.abs(new - p), axis=1)) > 0.05]
    assert not far, f"{len(far)} of {len(old)} reference points not near the trace"
    assert result.dimension == 1
    assert set(result.component_dimensions().values()) == {1}
    assert result.n_components >= 39


def test_every_traced_point_is_on_the_set(ups):
    num, result = ups
    assert max(num.residual(x) for x in result.points) < RESIDUAL
    assert all(num.inside(x) for x in result.points)
