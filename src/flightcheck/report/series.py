"""Columns for display: decimated to what a plot can show, packed as Plotly typed arrays.

A plot ``BUCKETS`` wide shows per bucket of samples the smallest and the largest value of each
series (and the first and last sample), so every peak a check could see is still drawn; the
checks themselves always read the full columns. Arrays go into the page as base64 float32
(Plotly's ``{"dtype", "bdata"}`` form): a quarter of the JSON text of the same numbers.
"""

from __future__ import annotations

import base64
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

BUCKETS = 800  # columns of a time-series plot: about one per pixel of a page-wide plot
TRACK_POINTS = 3000  # samples of a flown track on the map (20 m apart on a 60 km flight)

IntArray = npt.NDArray[np.intp]


def extremes(columns: Sequence[npt.NDArray[np.float64]], buckets: int = BUCKETS) -> IntArray:
    """The sample indices to draw: per bucket the argmin and argmax of each column, sorted."""
    n = int(columns[0].shape[0]) if columns else 0
    if n <= 2 * buckets:
        return np.arange(n)
    width = n // buckets
    base = np.arange(buckets) * width
    keep: list[IntArray] = [np.array([0, n - 1]), np.arange(buckets * width, n)]
    for col in columns:
        finite = np.isfinite(col)
        if not finite.any():
            continue
        blocks = col[: buckets * width].reshape(buckets, width)
        ok = finite[: buckets * width].reshape(buckets, width)
        keep.append(base + np.where(ok, blocks, np.inf).argmin(axis=1))
        keep.append(base + np.where(ok, blocks, -np.inf).argmax(axis=1))
    return np.unique(np.concatenate(keep))


def stride(n: int, at_most: int = TRACK_POINTS) -> IntArray:
    """Every k-th index of ``n`` (the last one kept) so that at most ``at_most`` remain."""
    if n <= at_most:
        return np.arange(n)
    idx = np.arange(0, n, math.ceil(n / at_most))
    return idx if idx[-1] == n - 1 else np.append(idx, n - 1)


def packed(values: Any) -> dict[str, str]:
    """A Plotly typed array (float32, base64); NaN and ±inf become gaps in the line."""
    a = np.asarray(values, dtype=np.float64)
    a = np.where(np.isfinite(a), a, np.nan).astype("<f4")
    return {"dtype": "f4", "bdata": base64.b64encode(a.tobytes()).decode("ascii")}


def polylines(parts: Sequence[npt.NDArray[np.float64]]) -> tuple[dict[str, str], dict[str, str]]:
    """Several ``(n, 2)`` polylines as one line trace's x and y, a gap (NaN) between each."""
    if not parts:
        return packed([]), packed([])
    gap = np.full((1, 2), np.nan)
    joined = np.vstack([p for part in parts for p in (part, gap)][:-1])
    return packed(joined[:, 0]), packed(joined[:, 1])


def shared_arrays(figures: Mapping[str, Any]) -> dict[str, Any]:
    """``{"figures", "arrays"}``: every packed array that several traces share (one time column
    per plot row) stored once in ``arrays`` and named ``{"ref": i}`` where it is used; the
    page's script puts them back before it draws."""
    counts: dict[int, int] = {}
    for fig in figures.values():
        for trace in fig["data"]:
            for key in _ARRAY_KEYS:
                value = trace.get(key)
                if isinstance(value, dict) and "bdata" in value:
                    counts[id(value)] = counts.get(id(value), 0) + 1
    arrays: list[dict[str, str]] = []
    index: dict[int, int] = {}
    out: dict[str, Any] = {}
    for name, fig in figures.items():
        data = []
        for trace in fig["data"]:
            trace = dict(trace)
            for key in _ARRAY_KEYS:
                value = trace.get(key)
                if isinstance(value, dict) and counts.get(id(value), 0) > 1:
                    if id(value) not in index:
                        index[id(value)] = len(arrays)
                        arrays.append(value)
                    trace[key] = {"ref": index[id(value)]}
            data.append(trace)
        out[name] = {**fig, "data": data}
    return {"figures": out, "arrays": arrays}


_ARRAY_KEYS = ("x", "y", "customdata")
