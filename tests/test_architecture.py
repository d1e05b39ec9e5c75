"""The house rules that code review alone would miss: a pure core, small modules, docstrings."""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "flightcheck"
CORE = (
    "scenario",
    "scenario_toml",
    "geometry",
    "threat",
    "planner",
    "planner_query",
    "graph_search",
    "mission",
    "timing",
    "plan",
    "trace",
    "checks",
    "airframe",
    "autopilot",
)
EDGE_LIBRARIES = ("jsbsim", "mcap", "foxglove", "rerun", "dask", "distributed", "matplotlib")


def test_the_core_imports_no_edge_library() -> None:
    """Importing the core pulls in none of JSBSim, MCAP, Foxglove, Rerun, Dask or matplotlib."""
    code = (
        "import sys\n"
        + "".join(f"import flightcheck.{m}\n" for m in CORE)
        + f"bad = sorted({{n.split('.')[0] for n in sys.modules}} & set({EDGE_LIBRARIES!r}))\n"
        + "print(','.join(bad))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""


MODULES = sorted(SRC.rglob("*.py"))


@pytest.mark.parametrize("path", MODULES, ids=[str(p.relative_to(SRC)) for p in MODULES])
def test_every_module_is_short_and_says_what_it_owns(path: Path) -> None:
    text = path.read_text()
    assert ast.get_docstring(ast.parse(text)), f"{path.name} has no module docstring"
    assert len(text.splitlines()) <= 650, f"{path.name} is too long to read in one sitting"
