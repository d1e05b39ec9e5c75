"""Exact cheapest paths over a directed edge list with costs and lengths ≥ 0.

``cheapest_routes`` runs Dijkstra (scipy.sparse.csgraph) once from the source to every target;
a target whose cheapest route is longer than ``max_length`` gets a range-constrained search
(label setting on (cost, length), exact). The planner builds the edge list (``query.py``);
nothing here knows about circles.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra

LABEL_BUDGET = 500_000  # the range-constrained search gives up beyond this (≈ 100 MB of labels)


@dataclass(frozen=True)
class Route:
    """The cheapest route to one target: its edge ids in order, or None and why not."""

    edges: tuple[int, ...] | None
    reason: str = ""  # "unreachable", "beyond range", "label budget"
    shortest_length: float = math.nan  # with "beyond range": the shortest route's length


def cheapest_routes(
    u: np.ndarray,
    v: np.ndarray,
    cost: np.ndarray,
    length: np.ndarray,
    *,
    n_nodes: int,
    source: int,
    targets: Sequence[int],
    max_length: float = math.inf,
) -> list[Route]:
    """The cheapest route source → each target whose length is ≤ ``max_length``.

    Edges are (u[i], v[i]) with cost[i], length[i] ≥ 0; at most one edge per (u, v) pair.
    """
    # the CSR matrix built directly from the edges sorted by (u, v): the same matrix scipy's
    # COO conversion makes (canonical: sorted columns), without its conversion work
    keys = u.astype(np.int64) * n_nodes + v
    order = np.argsort(keys, kind="stable")
    skeys = keys[order]
    if len(skeys) > 1 and not np.all(skeys[1:] != skeys[:-1]):  # would be summed
        raise ValueError("duplicate edges")
    indptr = np.searchsorted(skeys, np.arange(n_nodes + 1, dtype=np.int64) * n_nodes)
    mat = sp.csr_array(
        (cost[order], v[order].astype(np.int32), indptr.astype(np.int32)),
        shape=(n_nodes, n_nodes),
    )
    dist, pred = dijkstra(mat, indices=source, return_predecessors=True)
    out = []
    pred_l = pred.tolist()
    for t in targets:
        if not np.isfinite(dist[t]):
            out.append(Route(None, "unreachable"))
            continue
        nodes = [int(t)]
        while nodes[-1] != source:
            nodes.append(pred_l[nodes[-1]])
        nodes.reverse()
        want = np.asarray(nodes[:-1], np.int64) * n_nodes + np.asarray(nodes[1:])
        ids = order[np.searchsorted(skeys, want)]
        if float(np.sum(length[ids])) <= max_length:
            out.append(Route(tuple(ids.tolist())))
        else:
            out.append(range_constrained_route(u, v, cost, length, n_nodes, source, t, max_length))
    return out


def range_constrained_route(
    u: np.ndarray,
    v: np.ndarray,
    cost: np.ndarray,
    length: np.ndarray,
    n: int,
    source: int,
    goal: int,
    max_length: float,
) -> Route:
    """Exact cheapest route with length ≤ max: label-setting search on (cost, length).

    Labels are popped in order of cost + exact cost-to-go (A*, consistent), so at one node they
    come in rising cost, and a label is dominated exactly when an earlier one there was no
    longer; labels that cannot reach the goal within range (length + shortest length-to-go >
    max) are never made. The first goal label popped is the optimum.
    """
    ids = sp.csr_array((np.arange(len(cost)) + 1.0, (u, v)), shape=(n, n))
    h_len = dijkstra(sp.csr_array((length, (v, u)), shape=(n, n)), indices=goal)
    if not h_len[source] <= max_length:
        return Route(None, "beyond range", float(h_len[source]))
    h_cost = dijkstra(sp.csr_array((cost, (v, u)), shape=(n, n)), indices=goal)
    indptr, edge_of = ids.indptr, ids.data.astype(int) - 1
    best_len = np.full(n, np.inf)
    labels: list[tuple[int, int]] = []  # (parent label, edge into this label)
    heap: list[tuple[float, float, float, int, int]] = [(h_cost[source], 0.0, 0.0, source, -1)]
    while heap:
        _, c, ln, node, me = heapq.heappop(heap)
        if ln >= best_len[node]:
            continue  # dominated: an earlier label here was no dearer and no longer
        best_len[node] = ln
        if node == goal:
            out: list[int] = []
            while me >= 0:
                me, edge = labels[me]
                out.append(edge)
            return Route(tuple(out[::-1]))
        if len(labels) > LABEL_BUDGET:
            return Route(None, "label budget")
        for p in range(indptr[node], indptr[node + 1]):
            k = int(edge_of[p])
            w = int(v[k])
            c2, l2 = c + cost[k], ln + length[k]
            if l2 + h_len[w] > max_length or l2 >= best_len[w]:
                continue
            labels.append((me, k))
            heapq.heappush(heap, (c2 + h_cost[w], c2, l2, w, len(labels) - 1))
    return Route(None, "beyond range", float(h_len[source]))  # not reached: h_len bounds it
