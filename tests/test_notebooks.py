"""The notebooks run top to bottom (nbclient) on small inputs, and are stored without outputs."""

from __future__ import annotations

import os
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

from _batchkit import DATA_DIR, REPO_DIR, TURN_STEP

NOTEBOOKS = REPO_DIR / "notebooks"


def _execute(name: str, env: dict[str, str], tmp_path: Path) -> nbformat.NotebookNode:
    nb = nbformat.read(NOTEBOOKS / name, as_version=4)
    with pytest.MonkeyPatch.context() as mp:
        for k, v in env.items():
            mp.setenv(k, v)
        mp.setenv("MPLBACKEND", "Agg")
        client = NotebookClient(
            nb, timeout=300, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}
        )
        client.execute()
    return nb


def _text(nb: nbformat.NotebookNode) -> str:
    out = []
    for cell in nb.cells:
        for o in cell.get("outputs", []):
            out.append(o.get("text", "") or str(o.get("data", {}).get("text/plain", "")))
    return "\n".join(out)


@pytest.mark.parametrize(
    "name", ["turn_rate_study.ipynb", "log_review.ipynb", "campaign_study.ipynb"]
)
def test_notebooks_are_stored_without_outputs(name: str) -> None:
    nb = nbformat.read(NOTEBOOKS / name, as_version=4)
    nbformat.validate(nb)
    for cell in nb.cells:
        if cell.cell_type == "code":
            assert cell.outputs == [] and cell.execution_count is None


@pytest.mark.slow
def test_turn_rate_study_runs_on_a_tiny_sweep(tmp_path: Path) -> None:
    env = {
        "FLIGHTCHECK_NB_SCENARIO": str(TURN_STEP),
        "FLIGHTCHECK_NB_VARY": "planner.turn_step_deg=5,30",
        "FLIGHTCHECK_NB_JOBS": "2",
        "FLIGHTCHECK_NB_AIRFRAMES": "c172x,c182",
        "FLIGHTCHECK_NB_AIRFRAME_VARY": "planner.turn_step_deg=5,30",
    }
    nb = _execute("turn_rate_study.ipynb", env, tmp_path)
    text = _text(nb)
    assert "turn_rate passes for planner.turn_step_deg ≤ 5, fails from 30" in text
    # across airframes: every card's limit band, and the study flown by two of them
    assert "aerosonde" in text and "f16" in text
    for name in ("c172x", "c182"):
        assert f"{name}: turn_rate first fails at a" in text or (
            f"{name}: turn_rate passes at every turning step flown" in text
        )
    assert "c172x: turn_rate first fails at a 30° turning step" in text  # as the sweep above
    images = [o for c in nb.cells for o in c.get("outputs", []) if "image/png" in o.get("data", {})]
    assert images, "the plot cell drew nothing"


@pytest.mark.slow
def test_log_review_reads_a_log_recomputes_and_saves_an_rrd(tmp_path: Path) -> None:
    rrd = tmp_path / "run.rrd"
    nb = _execute("log_review.ipynb", {"FLIGHTCHECK_NB_RRD": str(rrd)}, tmp_path)
    text = _text(nb)
    assert "recomputed verdict equals the logged one: True" in text
    assert "turn_rate" in text and "nfz_clearance" in text
    if "not available" not in text:
        assert rrd.stat().st_size > 1000
    assert os.path.exists(rrd) or "not available" in text


@pytest.mark.slow
def test_campaign_study_runs_a_tiny_campaign_per_airframe(tmp_path: Path) -> None:
    env = {
        "FLIGHTCHECK_NB_SCENARIO": str(DATA_DIR / "campaign-tiny.toml"),
        "FLIGHTCHECK_NB_RUNS": "4",
        "FLIGHTCHECK_NB_AIRFRAMES": "aerosonde,c172x",
        "FLIGHTCHECK_NB_JOBS": "2",
    }
    nb = _execute("campaign_study.ipynb", env, tmp_path)
    text = _text(nb)
    for name in ("aerosonde", "c172x"):
        assert f"{name}: turn_rate passes in " in text and " of 4 runs (95 % interval " in text
        assert f"{name}: smallest turn_rate margin " in text
    assert "turn_rate>=0.9: " in text
    images = [o for c in nb.cells for o in c.get("outputs", []) if "image/png" in o.get("data", {})]
    assert images, "the plot cell drew nothing"
