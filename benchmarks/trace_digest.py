"""Digest of every shipped scenario's run: each trace column, the plan JSON and the verdict JSON.

A refactor that claims "no change in behaviour" prints the same digests before and after:

    python benchmarks/trace_digest.py > before.txt   # on the old tree
    python benchmarks/trace_digest.py > after.txt    # on the new tree
    diff before.txt after.txt

One line per scenario and column (sha256 of the float64 bytes, first 16 hex digits), plus one
line each for the plan and the verdict. Runs every file in ``scenarios/`` (and any given on the
command line instead), one vehicle after another in this process.
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]


def _h(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()[:16]


def digest(path: Path) -> list[str]:
    from flightcheck.plan import plan_to_dict
    from flightcheck.run import run_scenario
    from flightcheck.scenario.load import load_scenario
    from flightcheck.verdict import verdict_to_dict

    result = run_scenario(load_scenario(path), processes=1)
    out = [f"{path.name} plan {_h(json.dumps(plan_to_dict(result.plan)).encode())}"]
    verdict = json.dumps(verdict_to_dict(result.verdict), sort_keys=True).encode()
    out.append(f"{path.name} verdict {_h(verdict)}")
    for tr in result.traces:
        for name in tr.column_names():
            col = np.ascontiguousarray(tr.column(name), dtype=np.float64)
            out.append(f"{path.name} {tr.vehicle_id}.{name} {_h(col.tobytes())}")
        events = "\n".join(f"{e.t_s!r} {e.kind} {e.detail}" for e in tr.events)
        out.append(f"{path.name} {tr.vehicle_id}.events {_h(events.encode())}")
        out.append(f"{path.name} {tr.vehicle_id}.end {_h(repr(tr.end).encode())}")
    return out


def main(argv: list[str]) -> None:
    paths = [Path(a) for a in argv] or sorted((REPO / "scenarios").glob("*.toml"))
    for p in paths:
        for line in digest(p):
            print(line, flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
