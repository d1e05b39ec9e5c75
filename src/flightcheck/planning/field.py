"""The field-level part of the tangent graph, built blockwise: which circles count, where they
overlap, and the clear bitangents between them.

A field of n circles has n² pairs; nothing here holds an n × n array. Pairs are taken a block
of rows at a time (``BLOCK_ELEMENTS`` pair entries, ``BLOCK_PAIRS`` circle pairs), so the
temporary memory is a few tens of MB whatever the field, and what is kept is what the graph
needs. Each block computes exactly what the whole would (element by element), in the same row
order, so the results do not depend on the blocking. ``graph.TangentGraph`` checks the graph's
bound against the memory budget (``budget``) once the live circles are known, before the overlap
markers and the bitangents are made.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from ..geometry import directed_tangents

BLOCK_ELEMENTS = 1 << 21  # circle × circle entries per block (a few 16 MB temporaries)
BLOCK_PAIRS = 1 << 16  # circle pairs per bitangent block (4 tangents each)
KD_FROM = 2048  # circles from which the live ones are found with a k-d tree …
KD_PAIRS = 1 << 22  # … unless more pairs than this are close enough to contain one another


def _row_blocks(n_rows: int, n_cols: int, elements: int = BLOCK_ELEMENTS) -> range:
    return range(0, n_rows, max(1, elements // max(1, n_cols)))


def live_circles(centers: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """Indices of circles not contained in another one (of equal circles, the first).

    A circle can only lie in one whose centre is within r_max − r_min of its own: for a large
    field those pairs are found with a k-d tree, else (or when there are too many of them: a
    pile of circles on one spot) every pair is tested, a block of rows at a time."""
    n = len(radii)
    if n == 0:
        return np.zeros(0, int)
    tol = 1e-9 * max(1.0, float(np.max(radii)))
    if n > KD_FROM:
        from scipy.spatial import cKDTree

        reach = (float(np.max(radii)) - float(np.min(radii)) + tol) * (1 + 1e-6) + 1e-6
        tree = cKDTree(centers)
        close = (int(tree.query_ball_point(centers, reach, return_length=True).sum()) - n) // 2
        if close <= KD_PAIRS:
            pairs = tree.query_pairs(reach, output_type="ndarray")
            return _live_from_pairs(centers, radii, pairs, tol)
    return _live_dense(centers, radii, tol)


def _live_from_pairs(c: np.ndarray, r: np.ndarray, pairs: np.ndarray, tol: float) -> np.ndarray:
    """``_live_dense`` on the candidate pairs (i < j) only: the same test, the same result."""
    i, j = pairs[:, 0], pairs[:, 1]
    d = np.hypot(c[i, 0] - c[j, 0], c[i, 1] - c[j, 1])
    i_in_j = d + r[i] <= r[j] + tol
    j_in_i = d + r[j] <= r[i] + tol
    redundant = np.zeros(len(r), bool)
    redundant[i[i_in_j & ~j_in_i]] = True  # inside a larger one (of equal ones, the first stays)
    redundant[j[j_in_i]] = True
    return np.arange(len(r))[~redundant]


def _live_dense(c: np.ndarray, r: np.ndarray, tol: float) -> np.ndarray:
    n = len(r)
    idx = np.arange(n)
    redundant = np.zeros(n, bool)
    step = _row_blocks(n, n).step
    for a in range(0, n, step):
        b = min(n, a + step)
        d = np.hypot(c[a:b, None, 0] - c[None, :, 0], c[a:b, None, 1] - c[None, :, 1])
        inside = d + r[a:b, None] <= r[None, :] + tol  # inside[i, j]: circle i within circle j
        # and j within i (the same entries of the transposed matrix: d is symmetric)
        holds = d + r[None, :] <= r[a:b, None] + tol
        rows = idx[a:b, None]
        inside &= rows != idx[None, :]
        mutual = inside & holds
        redundant[a:b] = np.any(inside & ~(mutual & (idx[None, :] > rows)), axis=1)
    return idx[~redundant]


def _overlap_block(c: np.ndarray, r: np.ndarray, a: int, b: int) -> np.ndarray:
    d = np.hypot(c[a:b, None, 0] - c[None, :, 0], c[a:b, None, 1] - c[None, :, 1])
    over = (d < r[a:b, None] + r[None, :]) & (d > np.abs(r[a:b, None] - r[None, :]))
    over[np.arange(b - a), np.arange(a, b)] = False
    return over


def overlap_markers(
    centers: np.ndarray, radii: np.ndarray, live: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(circle, angle) of one marker per (live circle i, overlapping live circle j): the
    direction of j's centre, inside the part of i's boundary that lies in j (row-major)."""
    c, r = centers[live], radii[live]
    m = len(live)
    circles, angles = [np.zeros(0, int)], [np.zeros(0)]
    step = _row_blocks(m, m).step
    for a in range(0, m, step):
        i, j = np.nonzero(_overlap_block(c, r, a, min(m, a + step)))
        i = i + a
        circles.append(live[i])
        angles.append(np.arctan2(c[j, 1] - c[i, 1], c[j, 0] - c[i, 0]))
    return np.concatenate(circles), np.concatenate(angles)


class Tangents(NamedTuple):
    """The clear directed tangents of the live circles' pairs, in pair order (each pair's four
    combinations), one way: circle and turn at each end, contact points, angles, length."""

    i4: np.ndarray
    j4: np.ndarray
    s1: np.ndarray
    s2: np.ndarray
    p1_m: np.ndarray
    p2_m: np.ndarray
    angle1_rad: np.ndarray
    angle2_rad: np.ndarray
    length_m: np.ndarray


_COMBOS = np.array([(1, 1), (-1, -1), (1, -1), (-1, 1)], float)


def _pairs(m: int, first: int, last: int) -> tuple[np.ndarray, np.ndarray]:
    """The pairs (i < j) of rows ``first`` ≤ i < ``last``, in ``np.triu_indices(m, 1)`` order."""
    rows = np.arange(first, last)
    counts = m - 1 - rows
    ii = np.repeat(rows, counts)
    starts = np.cumsum(counts) - counts
    jj = np.arange(len(ii)) - np.repeat(starts, counts) + ii + 1
    return ii, jj


def clear_bitangents(
    centers: np.ndarray,
    radii: np.ndarray,
    live: np.ndarray,
    clear: Callable[[np.ndarray, np.ndarray, np.ndarray | None], np.ndarray],
) -> Tangents:
    """Every valid directed tangent of every pair of live circles that ``clear`` (segments →
    clear of every contact circle, with a few likely blockers per segment) lets through."""
    m = len(live)
    cl = centers[live]
    near_tree = None
    if m > 16:  # prefilter: the circles nearest the middle of each pair's centres
        from scipy.spatial import cKDTree

        near_tree = cKDTree(cl)

    def block(ii_l: np.ndarray, jj_l: np.ndarray) -> Tangents:
        ii, jj = live[ii_l], live[jj_l]
        i4, j4 = np.repeat(ii, 4), np.repeat(jj, 4)
        s1 = np.tile(_COMBOS[:, 0], len(ii))
        s2 = np.tile(_COMBOS[:, 1], len(ii))
        t = directed_tangents(centers[i4], radii[i4], s1, centers[j4], radii[j4], s2)
        ok = t.valid.copy()
        if ok.any():
            sel = np.nonzero(ok)[0]
            near = None
            if near_tree is not None:
                pair_mid = 0.5 * (cl[ii_l] + cl[jj_l])
                near = np.repeat(near_tree.query(pair_mid, k=6)[1], 4, axis=0)[sel]
            ok[sel] = clear(t.p1_m[sel], t.p2_m[sel], near)
        k = np.nonzero(ok)[0]
        return Tangents(
            i4[k], j4[k], s1[k], s2[k], t.p1_m[k], t.p2_m[k], t.angle1_rad[k],
            t.angle2_rad[k], t.length_m[k],
        )  # fmt: skip

    row_end = np.cumsum(m - 1 - np.arange(m))
    parts = [block(*_pairs(m, 0, 0))]  # (the empty block gives the columns' types)
    first = 0
    while first < m - 1:
        # as many rows as make about BLOCK_PAIRS pairs (at least one row)
        done = row_end[first - 1] if first else 0
        last = int(np.searchsorted(row_end, done + BLOCK_PAIRS, side="right"))
        last = min(m, max(first + 1, last))
        parts.append(block(*_pairs(m, first, last)))
        first = last
    return Tangents(*(np.concatenate(cols) for cols in zip(*parts, strict=True)))
