"""The house rules that code review alone would miss: small modules with docstrings, short
functions, and commands that import only what they need.

Which stage may import which (and the pure core's ban on edge libraries, and the ban on import
cycles) is the import-linter contract in pyproject.toml, run by ``make test`` (``lint-imports``);
here, that the contract counts the imports made for types only.
"""

from __future__ import annotations

import ast
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from conftest import REPO_DIR
from flightcheck.scenario.load import load_scenario

SRC = Path(__file__).resolve().parents[1] / "src" / "flightcheck"
MODULES = sorted(SRC.rglob("*.py"))
HEAVY = (
    "numpy",
    "scipy",
    "jsbsim",
    "foxglove",
    "mcap",
    "rerun",
    "dask",
    "distributed",
    "matplotlib",
    "pymavlink",
    "pyulog",
    "jinja2",
    "pyarrow",
)


@pytest.mark.parametrize("path", MODULES, ids=[str(p.relative_to(SRC)) for p in MODULES])
def test_every_module_is_short_and_says_what_it_owns(path: Path) -> None:
    text = path.read_text()
    assert ast.get_docstring(ast.parse(text)), f"{path.name} has no module docstring"
    assert len(text.splitlines()) <= 650, f"{path.name} is too long to read in one sitting"


MAX_FUNCTION_LINES = 80
# Functions over the limit whose owners are splitting them this round (as the per-file ignores
# of C901/PLR0915 in pyproject.toml); the lead removes each entry when its branch lands.
BEING_SPLIT = {
    ("flight/autopilot.py", "step"),  # by the autopilot/flight-loop engineer
    ("flight/vehicle.py", "_loop"),  # by the autopilot/flight-loop engineer
}


def _long_functions(text: str, where: str) -> list[str]:
    """``name (n lines)`` of each function or method of module ``where`` (its path under src/)
    longer than ``MAX_FUNCTION_LINES`` (from its ``def`` to its last line), nested ones too."""
    return [
        f"{node.name} ({node.end_lineno - node.lineno + 1} lines)"
        for node in ast.walk(ast.parse(text))
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef)
        and node.end_lineno is not None
        and node.end_lineno - node.lineno + 1 > MAX_FUNCTION_LINES
        and (where, node.name) not in BEING_SPLIT
    ]


@pytest.mark.parametrize("path", MODULES, ids=[str(p.relative_to(SRC)) for p in MODULES])
def test_no_function_is_longer_than_a_screenful(path: Path) -> None:
    where = str(path.relative_to(SRC))
    assert _long_functions(path.read_text(encoding="utf-8"), where) == [], "split it in steps"


def test_the_function_length_rule_bites() -> None:
    def source(name: str, n_lines: int) -> str:
        body = "".join(f"        x{i} = {i}\n" for i in range(n_lines - 1))
        return f"class C:\n    def {name}(self) -> None:\n{body}"

    assert _long_functions(source("fits", MAX_FUNCTION_LINES), "x.py") == []
    assert _long_functions(source("long", MAX_FUNCTION_LINES + 1), "x.py") == ["long (81 lines)"]
    assert _long_functions(source("step", MAX_FUNCTION_LINES + 1), "flight/autopilot.py") == []


def test_the_import_contract_counts_imports_made_for_types() -> None:
    """A ``TYPE_CHECKING`` import is a dependency like any other: hidden there, a cycle or an
    import of a higher layer would pass ``lint-imports`` unseen."""
    pyproject = tomllib.loads((REPO_DIR / "pyproject.toml").read_text(encoding="utf-8"))
    assert pyproject["tool"]["importlinter"]["exclude_type_checking_imports"] is False


def _loaded_by(*argv: str) -> set[str]:
    """Top-level packages imported by ``flightcheck ARGV`` (in a fresh interpreter)."""
    code = (
        "import sys\n"
        "from flightcheck.cli import main\n"
        "try:\n"
        f"    main({list(argv)!r})\n"
        "except SystemExit:\n"
        "    pass\n"
        "print(' '.join(sorted({m.split('.')[0] for m in sys.modules})), file=sys.stderr)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO_DIR, check=True
    )
    return set(out.stderr.strip().splitlines()[-1].split())


def test_help_imports_nothing_heavy() -> None:
    assert _loaded_by("--help") & set(HEAVY) == set()
    assert _loaded_by("fly", "--help") & set(HEAVY) == set()
    assert _loaded_by("export", "--help") & set(HEAVY) == set()
    assert _loaded_by("review", "--help") & set(HEAVY) == set()
    assert _loaded_by("report", "--help") & set(HEAVY) == set()
    assert _loaded_by("campaign", "--help") & set(HEAVY) == set()
    assert _loaded_by("airframe", "measure", "--help") & set(HEAVY) == set()


def test_export_loads_no_edge_library(tmp_path: Path) -> None:
    loaded = _loaded_by("export", "scenarios/paper-fig13.toml", "--out", str(tmp_path / "x"))
    assert {"numpy", "scipy"} <= loaded and (tmp_path / "x" / "uav1.plan").exists()
    assert loaded & (set(HEAVY) - {"numpy", "scipy"}) == set()


def test_review_of_a_foreign_log_loads_its_reader_only(tmp_path: Path) -> None:
    from _foreign_logs import straight, write_tlog

    scenario = REPO_DIR / "scenarios" / "direct-line.toml"
    log = tmp_path / "uav1.tlog"
    write_tlog(log, load_scenario(scenario).origin, straight(0.0, 2000.0))
    loaded = _loaded_by("review", str(log), "--scenario", str(scenario))
    assert "pymavlink" in loaded
    assert loaded & {"jsbsim", "foxglove", "rerun", "dask", "distributed", "matplotlib",
                     "pyulog"} == set()  # fmt: skip


def test_airframe_list_loads_jsbsim_and_no_log_viewer_or_cluster() -> None:
    loaded = _loaded_by("airframe", "list")
    assert "jsbsim" in loaded
    assert loaded & {"foxglove", "mcap", "rerun", "dask", "distributed", "matplotlib"} == set()


def test_plan_loads_no_edge_library(tmp_path: Path) -> None:
    loaded = _loaded_by("plan", "scenarios/paper-fig13.toml")
    assert {"numpy", "scipy"} <= loaded  # it did plan
    assert loaded & {"jsbsim", "foxglove", "mcap", "rerun", "dask", "distributed"} == set()
    assert "matplotlib" not in loaded
    with_png = _loaded_by("plan", "scenarios/paper-fig13.toml", "--png", str(tmp_path / "p.png"))
    assert "matplotlib" in with_png
    assert with_png & {"jsbsim", "foxglove", "mcap", "rerun", "dask", "distributed"} == set()


def test_report_of_a_run_log_loads_no_simulator_viewer_or_cluster(tmp_path: Path) -> None:
    from _synthetic_run import fig14_log

    log, _ = fig14_log()
    loaded = _loaded_by("report", str(log), "--out", str(tmp_path / "r.html"))
    assert "jinja2" in loaded and (tmp_path / "r.html").stat().st_size > 100_000
    assert loaded & {"jsbsim", "foxglove", "rerun", "dask", "distributed", "matplotlib"} == set()
