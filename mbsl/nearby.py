"""Which points are near which: the neighbour queries of trace, in numpy alone.

trace asks two questions of its points: is any of them within r of x (every step of a
walk: "running along a curve already traced"), and which pairs are within r of each
other (the components). scipy's k-d tree answered both; importing it (scipy.spatial,
which imports scipy.linalg and scipy.sparse) cost 0.24 s of the 3R arm's 1.9 s. Here
the points are sorted by the coordinate of widest spread: the points within r of x have
that coordinate within r of x's, a window found by bisection, and only the window is
measured. On traced curves (points h apart along them, a few hundred in a window of
4,500 on the 3R arm) a query costs about what the k-d tree's did.
"""

from __future__ import annotations

import numpy as np

PAIRS_CHUNK = 1 << 18  # candidate pairs measured at once by pairs_within (memory bound)


def _widened(r: float) -> float:
    """r a little wider: the window on one coordinate only filters the candidates, whose
    distance is then measured, so it must not lose a pair at distance exactly r to the
    rounding of key + r."""
    return r * (1 + 1e-9) + 1e-300


class SortedPoints:
    """Points sorted by their widest coordinate, for 'any point within r of x?'."""

    def __init__(self, points: np.ndarray):
        points = np.asarray(points, dtype=float)
        self.axis = int(np.argmax(np.ptp(points, axis=0))) if len(points) else 0
        order = np.argsort(points[:, self.axis], kind="stable")
        self.points = points[order]
        self.keys = self.points[:, self.axis].copy()

    def __len__(self) -> int:
        return len(self.points)

    def any_within(self, x: np.ndarray, r: float) -> bool:
        """Is some point at Euclidean distance at most r from x?"""
        k = x[self.axis]
        w = _widened(r)
        a = int(self.keys.searchsorted(k - w, side="left"))
        b = int(self.keys.searchsorted(k + w, side="right"))
        if a >= b:
            return False
        d = self.points[a:b] - x
        return bool(np.einsum("ij,ij->i", d, d).min() <= r * r)


def pairs_within(points: np.ndarray, radius: float) -> np.ndarray:
    """The pairs (i, j), i < j, of rows of points at Euclidean distance at most radius, as
    an array of shape (k, 2), sorted: by a sweep along the widest coordinate (each point
    against the next ones whose coordinate is within radius of its own), the candidates
    measured PAIRS_CHUNK at a time."""
    points = np.asarray(points, dtype=float)
    n = len(points)
    if n < 2:
        return np.zeros((0, 2), dtype=int)
    axis = int(np.argmax(np.ptp(points, axis=0)))
    order = np.argsort(points[:, axis], kind="stable")
    keys = points[order, axis]
    sorted_points = points[order]
    ends = np.searchsorted(keys, keys + _widened(radius), side="right")
    counts = ends - np.arange(n) - 1  # candidates after each point
    found = []
    start = 0
    while start < n:
        stop = start + 1
        total = counts[start]
        while stop < n and total + counts[stop] <= PAIRS_CHUNK:
            total += counts[stop]
            stop += 1
        firsts = np.repeat(np.arange(start, stop), counts[start:stop])
        offsets = np.arange(len(firsts)) - np.repeat(np.cumsum(counts[start:stop])
                                                     - counts[start:stop], counts[start:stop])
        seconds = firsts + 1 + offsets
        d = sorted_points[firsts] - sorted_points[seconds]
        near = np.einsum("ij,ij->i", d, d) <= radius * radius
        found.append(np.column_stack([order[firsts[near]], order[seconds[near]]]))
        start = stop
    pairs = np.vstack(found)
    pairs.sort(axis=1)
    return pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]


def connected(count: int, a: np.ndarray, b: np.ndarray) -> list[int]:
    """The component of each of count nodes joined by the edges (a[k], b[k]), labels in
    order of first appearance (union-find; the nodes are a trace's pieces, tens to
    hundreds)."""
    parent = list(range(count))

    def root(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for i, j in {(int(i), int(j)) for i, j in zip(a, b)}:
        ri, rj = root(i), root(j)
        if ri != rj:
            parent[max(ri, rj)] = min(ri, rj)
    order: dict[int, int] = {}
    return [order.setdefault(root(i), len(order)) for i in range(count)]
