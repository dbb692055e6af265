"""Which points are near which: the neighbour queries of trace, in numpy alone.

trace asks two questions of its points: is any of them within r of x (every step of a
walk: "running along a curve already traced"), and which pairs are within r of each
other (the components). scipy's k-d tree answered both; importing it (scipy.spatial,
which imports scipy.linalg and scipy.sparse) cost 0.24 s of the 3R arm's 1.9 s. For
the first, the points are sorted by the coordinate of widest spread: the points within
r of x have that coordinate within r of x's, a window found by bisection, and only the
window is measured (on the 3R arm 35 points of 4,500 on average; a query costs about
what the k-d tree's did). For the second, cells in the plane of the points' two
principal axes (pairs_within).
"""

from __future__ import annotations

import numpy as np

#: a window of more points than this is filtered by up to FILTERS more coordinates first
#: (the points within r of x are within r of it in every coordinate)
WINDOW = 48
FILTERS = 3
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
        spread = np.ptp(points, axis=0) if len(points) else np.zeros(points.shape[1:])
        widest = np.argsort(-spread, kind="stable")
        self.axis = int(widest[0]) if len(widest) else 0
        order = np.argsort(points[:, self.axis], kind="stable")
        self.points = points[order]
        self.keys = self.points[:, self.axis].copy()
        # the next widest coordinates, in the same order: a large window is filtered by
        # them, one after the other, before distances are measured
        self.filters = [(int(k), self.points[:, k].copy()) for k in widest[1:1 + FILTERS]]

    def __len__(self) -> int:
        return len(self.points)

    def any_within(self, x: np.ndarray, r: float) -> bool:
        """Is some point at Euclidean distance at most r from x?"""
        squares = self._squares(x, r)
        return squares is not None and bool(squares.min() <= r * r)

    def distance_bound(self, x: np.ndarray, r: float) -> float:
        """min(distance from x to the nearest point, r): the distance itself where it is at
        most r (that point's widest coordinate is within r of x's, in the window), r where
        the window is empty or farther (every point outside it is farther than r)."""
        squares = self._squares(x, r)
        return r if squares is None else min(float(np.sqrt(squares.min())), r)

    def _squares(self, x: np.ndarray, r: float):
        """The squared distances from x of the points whose widest coordinate is within r
        of x's (a window found by bisection), or None where there are none."""
        k = x[self.axis]
        w = _widened(r)
        a = int(self.keys.searchsorted(k - w, side="left"))
        b = int(self.keys.searchsorted(k + w, side="right"))
        if a >= b:
            return None
        if b - a <= WINDOW:
            d = self.points[a:b] - x
        else:  # (607 points a window on average on the Panda's section, in 141 variables)
            keep = np.arange(a, b)
            for k, keys in self.filters:
                keep = keep[np.abs(keys[keep] - x[k]) <= w]
                if len(keep) <= WINDOW:
                    break
            if not len(keep):
                return None
            d = self.points[keep] - x
        return np.einsum("ij,ij->i", d, d)


def pairs_within(points: np.ndarray, radius: float) -> np.ndarray:
    """The pairs (i, j), i < j, of rows of points at Euclidean distance at most radius, as
    an array of shape (k, 2), sorted. The points are put in square cells of side radius
    in the plane of their two principal axes (a projection on orthonormal directions: a
    pair within radius there is within radius in the plane); a pair within radius is in
    one cell or in two neighbouring ones, so each point is measured against the later
    points of its cell and all points of four of its eight neighbours (the other four
    see it), PAIRS_CHUNK candidates at a time. (Over the two widest coordinates instead
    the 6-UPS's 6,800 points made 17 times as many candidates, 1.9 s: its 64 copies of a
    curve differ in many coordinates, each by a little.)"""
    points = np.asarray(points, dtype=float)
    n = len(points)
    if n < 2:
        return np.zeros((0, 2), dtype=int)
    w = _widened(radius)
    centred = points - points.mean(axis=0)
    axes = np.linalg.eigh(centred.T @ centred)[1][:, ::-1][:, :2]
    plane = centred @ axes
    if plane.shape[1] == 1:
        plane = np.column_stack([plane, np.zeros(n)])
    cells = np.floor((plane - plane.min(axis=0)) / w).astype(np.int64)
    width = int(cells[:, 1].max()) + 3  # column + 1 + offset in [0, width): no wrapping
    keys = cells[:, 0] * width + cells[:, 1] + 1
    order = np.argsort(keys, kind="stable")
    keys = keys[order]
    ordered = points[order]
    found = []
    here = np.arange(n)
    for da, db in ((0, 0), (0, 1), (1, -1), (1, 0), (1, 1)):
        other = keys + da * width + db
        starts = here + 1 if (da, db) == (0, 0) else np.searchsorted(keys, other, "left")
        ends = np.searchsorted(keys, other, "right")
        found.extend(_measured(ordered, starts, np.maximum(ends - starts, 0), radius))
    pairs = order[np.vstack(found)] if found else np.zeros((0, 2), dtype=int)
    pairs.sort(axis=1)
    return pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]


def _measured(points: np.ndarray, starts: np.ndarray, counts: np.ndarray, r: float):
    """The pairs (i, j) with j in starts[i] .. starts[i] + counts[i] - 1 and points i, j
    within r (squared distance), PAIRS_CHUNK candidates at a time: arrays of shape
    (k, 2)."""
    total = np.cumsum(counts)
    begin = 0
    while begin < len(counts):
        base = total[begin - 1] if begin else 0
        stop = max(int(np.searchsorted(total, base + PAIRS_CHUNK, "right")), begin + 1)
        c = counts[begin:stop]
        firsts = np.repeat(np.arange(begin, stop), c)
        offsets = np.arange(len(firsts)) - np.repeat(np.cumsum(c) - c, c)
        seconds = starts[firsts] + offsets
        d = points[firsts] - points[seconds]
        near = np.einsum("ij,ij->i", d, d) <= r * r
        if near.any():
            yield np.column_stack([firsts[near], seconds[near]])
        begin = stop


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
