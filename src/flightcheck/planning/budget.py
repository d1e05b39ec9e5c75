"""The planner's memory budget: how much one field's tangent graph may take, and its bound.

A field of m live circles has up to 4·m(m − 1)/2 bitangents (every pair, four tangents each), and
every structure of the graph and of a query (the legs both ways, the arcs between their ends,
the search's edge list) grows with the bitangents kept. ``graph_bytes`` bounds the memory of a
graph and one query on it by that count (as if every bitangent were clear, the worst case: a
sparse field) plus the overlap markers, with constants measured by
``benchmarks/bench_planner.py`` (peak traced memory per candidate bitangent, with margin); the
work of building the graph grows the same way, so the bound also keeps a field from planning
for hours. ``TangentGraph`` refuses (``FieldTooLarge``, one line, exit 2) a field whose bound
exceeds the budget before it allocates anything of that size.

The budget is ``FLIGHTCHECK_MEMORY_BUDGET`` when set (``2G``, ``512M``, ``1.5GB``, ``25%`` of
the machine's memory, or bytes), else a quarter of the machine's physical memory.
"""

from __future__ import annotations

import os
import re

from ..errors import InfeasibleError

ENV = "FLIGHTCHECK_MEMORY_BUDGET"
DEFAULT_FRACTION = 0.25  # of the machine's physical memory
BYTES_PER_TANGENT = 2000  # peak per candidate bitangent (measured ≤ 1650 with every one clear)
BYTES_PER_MARKER = 160  # peak per overlap marker (its node slots, arcs and sort keys)
BYTES_FIXED = 64 * 2**20  # the blockwise temporaries and the rest (a few 16 MB blocks)
_SIZE = re.compile(r"\s*([0-9]*\.?[0-9]+)\s*(%|[kmgt]i?b?|b)?\s*", re.IGNORECASE)
_UNIT = {"": 1, "b": 1, "k": 2**10, "m": 2**20, "g": 2**30, "t": 2**40}


class FieldTooLarge(InfeasibleError):
    """A field whose tangent graph could exceed the planner's memory budget."""


def machine_memory_bytes() -> int:
    """This machine's physical memory."""
    try:
        return int(os.sysconf("SC_PHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):  # no sysconf: assume a small machine
        return 4 * 2**30


def parse_size(text: str) -> int:
    """``2G``, ``512M``, ``1.5GB``, ``25%`` (of the machine's memory) or bytes, as bytes."""
    m = _SIZE.fullmatch(text)
    if m is None:
        raise ValueError(f"{text!r}: not a size (e.g. 2G, 512M, 25%)")
    value, unit = float(m.group(1)), (m.group(2) or "").lower()
    if unit == "%":
        if not 0 < value <= 100:
            raise ValueError(f"{text!r}: a share of the memory is within (0, 100] %")
        return int(machine_memory_bytes() * value / 100)
    out = int(value * _UNIT[unit[:1]])
    if out <= 0:
        raise ValueError(f"{text!r}: must be more than 0 bytes")
    return out


def memory_budget_bytes() -> int:
    """The budget: ``FLIGHTCHECK_MEMORY_BUDGET``, else a quarter of the machine's memory."""
    text = os.environ.get(ENV, "").strip()
    if text:
        try:
            return parse_size(text)
        except ValueError as exc:
            raise InfeasibleError(f"{ENV}={text}: {exc}") from None
    return int(machine_memory_bytes() * DEFAULT_FRACTION)


def graph_bytes(n_circles: int, n_markers: int) -> int:
    """A bound on the memory a graph of ``n_circles`` live circles (with ``n_markers`` overlap
    markers) and one query on it take."""
    candidates = 4 * n_circles * (n_circles - 1) // 2
    return BYTES_FIXED + candidates * BYTES_PER_TANGENT + n_markers * BYTES_PER_MARKER


def gib(n_bytes: float) -> str:
    return f"{n_bytes / 2**30:.1f} GB" if n_bytes >= 2**30 else f"{n_bytes / 2**20:.0f} MB"


def check_field(n_sites: int, n_circles: int, n_markers: int, budget_bytes: int) -> int:
    """The bound of the field's graph; ``FieldTooLarge`` when it is over ``budget_bytes``."""
    need = graph_bytes(n_circles, n_markers)
    if need > budget_bytes:
        raise FieldTooLarge(
            f"planner: {n_sites} SAM sites ({n_circles} circles not inside another) make a "
            f"tangent graph of up to {gib(need)}, over the memory budget of {gib(budget_bytes)} "
            f"(set {ENV}, e.g. {ENV}=16G, to allow more)"
        )
    return need
