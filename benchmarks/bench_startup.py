"""Start-up time of the command line: cold processes, median of several runs each.

Prints the wall time of ``flightcheck --help``, of ``flightcheck plan`` on each paper scenario,
and of the import floor they stand on (``python -c "import numpy, scipy.sparse.csgraph,
scipy.optimize"``, what planning needs at least) and a bare ``python -c pass``. Targets (issue
9 §5): ``--help`` ≤ 0.25 s; ``plan`` of a paper scenario within 0.15 s of the import floor.

The package's bytecode is compiled first (``compileall``), as any Python does on a first import:
a shell with ``PYTHONDONTWRITEBYTECODE=1`` (this sandbox's) never writes it, and every command
then compiles every module it imports from source — 50–60 ms of ``plan``'s start-up — while the
floor's numpy and scipy come with theirs. The figure without it is printed for information.

    python benchmarks/bench_startup.py [--runs N]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
FLIGHTCHECK = str(Path(sys.executable).with_name("flightcheck"))


def median_wall_s(cmd: list[str], runs: int) -> float:
    walls = []
    for _ in range(runs):
        t0 = time.perf_counter()
        subprocess.run(
            cmd, cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True
        )
        walls.append(time.perf_counter() - t0)
    return statistics.median(walls)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=9)
    n = ap.parse_args().runs
    py = sys.executable
    pycache = sorted((REPO / "src" / "flightcheck").rglob("__pycache__"))
    for folder in pycache:  # the uncompiled figure first (information)
        for f in folder.glob("*.pyc"):
            f.unlink()
    cold = median_wall_s([FLIGHTCHECK, "plan", "scenarios/paper-fig13.toml"], n)
    subprocess.run([py, "-m", "compileall", "-q", str(REPO / "src" / "flightcheck")], check=True)
    bare = median_wall_s([py, "-c", "pass"], n)
    floor = median_wall_s([py, "-c", "import numpy, scipy.sparse.csgraph, scipy.optimize"], n)
    print(f"python -c pass:                         {bare:.3f} s")
    print(f"import numpy, scipy (the plan's floor): {floor:.3f} s")
    helps = median_wall_s([FLIGHTCHECK, "--help"], n)
    print(f"flightcheck --help:                     {helps:.3f} s   (target ≤ 0.25 s)")
    for name in ("paper-fig13", "paper-fig14", "paper-fig15"):
        wall = median_wall_s([FLIGHTCHECK, "plan", f"scenarios/{name}.toml"], n)
        print(
            f"flightcheck plan {name}:         {wall:.3f} s   (+{wall - floor:.3f} s over the "
            "floor; target ≤ +0.15 s)"
        )
    print(
        f"(plan paper-fig13 with no bytecode cached, every module compiled: {cold:.3f} s, "
        f"+{cold - floor:.3f} s)"
    )


if __name__ == "__main__":
    main()
