"""mbsl.nearby, trace's neighbour queries without scipy, against brute force: on random
clouds, on points along curves (trace's case: many points per window of the sorted
coordinate), with repeated coordinates (variables at a bound) and with pairs split
across the chunks of pairs_within."""

from __future__ import annotations

import numpy as np
import pytest

from mbsl import nearby
from mbsl.nearby import SortedPoints, connected, pairs_within


def _clouds():
    rng = np.random.default_rng(3)
    t = np.linspace(0, 6, 800)[:, None]
    curves = np.hstack([np.cos(t), np.sin(t), 0.1 * t, np.zeros_like(t)])  # one column 0
    clumped = np.round(rng.random((300, 5)), 1)  # many equal coordinates
    return [rng.random((500, 3)), rng.standard_normal((400, 12)), curves, clumped]


def _brute_pairs(points, r):  # (squared distances, as nearby: the same rounding)
    diff = points[:, None, :] - points[None, :, :]
    i, j = np.nonzero(np.triu(np.einsum("ijk,ijk->ij", diff, diff) <= r * r, k=1))
    return np.column_stack([i, j])


@pytest.mark.parametrize("k", range(4))
def test_pairs_within_is_brute_force(k, monkeypatch):
    points = _clouds()[k]
    for r in (0.05, 0.2, 0.6):
        expected = _brute_pairs(points, r)
        assert np.array_equal(pairs_within(points, r), expected)
        monkeypatch.setattr(nearby, "PAIRS_CHUNK", 7)  # many chunks, some of one point
        assert np.array_equal(pairs_within(points, r), expected)
        monkeypatch.undo()


@pytest.mark.parametrize("window", [48, 0, 10 ** 9])  # windows filtered: some, all, none
@pytest.mark.parametrize("k", range(4))
def test_any_within_is_brute_force(k, window, monkeypatch):
    monkeypatch.setattr(nearby, "WINDOW", window)
    points = _clouds()[k]
    index = SortedPoints(points)
    rng = np.random.default_rng(k)
    queries = np.vstack([points[::7] + 0.03 * rng.standard_normal(points[::7].shape),
                         rng.random((50, points.shape[1]))])
    for r in (0.01, 0.05, 0.3):
        for x in queries:
            d = points - x
            assert index.any_within(x, r) == bool(np.min(np.einsum("ij,ij->i", d, d)) <= r * r)


@pytest.mark.parametrize("window", [48, 0])
@pytest.mark.parametrize("k", range(4))
def test_distance_bound_is_brute_force(k, window, monkeypatch):
    """min(nearest distance, r): the distance itself up to r (trace's walk skips its
    'near a traced curve?' queries by it), r beyond."""
    monkeypatch.setattr(nearby, "WINDOW", window)
    points = _clouds()[k]
    index = SortedPoints(points)
    rng = np.random.default_rng(10 + k)
    queries = np.vstack([points[::7] + 0.03 * rng.standard_normal(points[::7].shape),
                         rng.random((50, points.shape[1]))])
    for r in (0.01, 0.05, 0.3, 5.0):
        for x in queries:
            nearest = np.sqrt(np.min(np.einsum("ij,ij->i", points - x, points - x)))
            assert index.distance_bound(x, r) == pytest.approx(min(nearest, r), abs=1e-15)
    assert SortedPoints(np.zeros((1, 2))).distance_bound(np.array([0.0, 0.6]), 0.5) == 0.5
    assert SortedPoints(np.zeros((1, 2))).distance_bound(np.array([0.3, 0.4]), 0.6) == \
        pytest.approx(0.5)


def test_small_inputs():
    assert pairs_within(np.zeros((0, 3)), 1.0).shape == (0, 2)
    assert pairs_within(np.zeros((1, 3)), 1.0).shape == (0, 2)
    assert SortedPoints(np.zeros((1, 2))).any_within(np.array([0.0, 0.5]), 0.5)
    assert not SortedPoints(np.zeros((1, 2))).any_within(np.array([0.0, 0.6]), 0.5)


def test_connected_labels_in_order_of_first_appearance():
    assert connected(5, np.array([3, 1]), np.array([4, 3])) == [0, 1, 2, 1, 1]
    assert connected(3, np.zeros(0, dtype=int), np.zeros(0, dtype=int)) == [0, 1, 2]
    assert connected(4, np.array([2, 2, 0]), np.array([0, 0, 2])) == [0, 1, 0, 2]
