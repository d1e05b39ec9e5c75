"""Campaigns: the intervals against scipy, the sequential decisions' error rates by simulation,
dispersions drawn from the run index alone, the counts (n/a apart), and real campaigns that give
the same table on two backends and keep failing runs that ``fly`` reproduces byte for byte."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.parquet as pq
import pytest
from scipy.stats import binomtest, kstest, norm, truncnorm

from _batchkit import DATA_DIR
from flightcheck.batch.campaign import check_draws, make_spec
from flightcheck.batch.campaign_table import ROWS_PER_GROUP, TableWriter, schema
from flightcheck.batch.campaign_tally import Tallies
from flightcheck.batch.disperse import draw, parse_dispersion
from flightcheck.batch.stats import (
    MET,
    NOT_MET,
    UNDECIDED,
    clopper_pearson,
    decide_fixed,
    parse_requirement,
    sequence_bounds,
    sequential_status,
)
from flightcheck.cli import main
from flightcheck.errors import UsageError
from flightcheck.scenario.load import load_scenario
from flightcheck.verdict import CheckResult, Verdict, not_applicable

TINY = DATA_DIR / "campaign-tiny.toml"


@pytest.fixture(scope="module")
def tiny() -> Any:
    return load_scenario(TINY)


# --------------------------------------------------------------------------------------------
# Intervals and decisions


@pytest.mark.parametrize("confidence", [0.8, 0.95, 0.99])
@pytest.mark.parametrize(
    ("k", "n"), [(0, 1), (1, 1), (0, 10), (10, 10), (3, 10), (99, 100), (0, 300), (287, 300)]
)
def test_clopper_pearson_matches_scipys_exact_binomial_interval(
    k: int, n: int, confidence: float
) -> None:
    ours = clopper_pearson(k, n, confidence)
    ref = binomtest(k, n).proportion_ci(confidence_level=confidence, method="exact")
    assert ours == pytest.approx((ref.low, ref.high), abs=1e-9)


def test_requirements_are_met_not_met_or_undecided_on_the_interval() -> None:
    req = parse_requirement("turn_rate>=0.9", ("uav1",))
    assert decide_fixed(req, 300, 300, 0.95).status == MET  # lower bound 0.988
    assert decide_fixed(req, 20, 30, 0.95).status == NOT_MET  # upper bound 0.83
    assert decide_fixed(req, 9, 10, 0.95).status == UNDECIDED
    assert parse_requirement("uav1.arrival_time>=95%", ("uav1",)).p == pytest.approx(0.95)


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("turn_rate>0.9", "expected CHECK>=P"),
        ("turnrate>=0.9", "not a check"),
        ("uav9.turn_rate>=0.9", 'no vehicle "uav9"'),
        ("turn_rate>=1", "within (0, 1)"),
        ("turn_rate>=often", "not a probability"),
    ],
)
def test_a_bad_requirement_is_one_usage_error(text: str, fragment: str) -> None:
    with pytest.raises(UsageError) as err:
        parse_requirement(text, ("uav1",))
    assert fragment in str(err.value) and "\n" not in str(err.value)


def _first_decisions(
    rng: np.random.Generator, p_true: float, p: float, n_max: int, sims: int, confidence: float
) -> tuple[np.ndarray, np.ndarray]:
    """Bernoulli(p_true) sequences looked at after every run: each one's first decision (1
    met, −1 not met, 0 none by n_max) and when."""
    passes = np.cumsum(rng.random((sims, n_max)) < p_true, axis=1)
    n = np.arange(1, n_max + 1)
    status = sequential_status(passes, n[None, :], p, confidence)
    decided = status != 0
    first = np.where(decided.any(axis=1), decided.argmax(axis=1), -1)
    side = np.where(first >= 0, status[np.arange(sims), first], 0)
    return side, first + 1


@pytest.mark.parametrize(("p", "n_max"), [(0.5, 400), (0.9, 1000), (0.99, 2000)])
def test_sequential_decisions_keep_their_error_rate_under_a_look_after_every_run(
    p: float, n_max: int
) -> None:
    """At the boundary p_true = P (the worst case), deciding "met" — or "not met" — at the first
    look that allows it happens in at most α = 5 % of campaigns (about 2 % here); a fixed-n
    interval re-checked every 10 runs says "met" in more than α of them (11–15 %), not α/2."""
    rng = np.random.default_rng(7)
    sims, alpha = 2000, 0.05
    side, _ = _first_decisions(rng, p, p, n_max, sims, 1 - alpha)
    assert np.mean(side == 1) <= alpha and np.mean(side == -1) <= alpha
    naive = 0
    passes = np.cumsum(np.random.default_rng(8).random((200, n_max)) < p, axis=1)
    for row in passes:
        looks = range(9, n_max, 10)
        naive += any(clopper_pearson(int(row[i]), i + 1, 1 - alpha)[0] >= p for i in looks)
    assert naive / 200 > alpha


def test_sequential_decisions_come_when_the_truth_is_away_from_p() -> None:
    rng = np.random.default_rng(3)
    side, at = _first_decisions(rng, 0.999, 0.99, 3000, 500, 0.95)
    assert np.mean(side == 1) > 0.9 and np.all(side != -1)
    assert 470 <= np.median(at[side == 1]) <= 1200  # no failure: met at run 473
    side, at = _first_decisions(rng, 0.9, 0.99, 3000, 500, 0.95)
    assert np.all(side == -1) and np.max(at) < 400


def test_the_sequence_bounds_decide_as_the_status_does() -> None:
    for k, n in [(473, 473), (472, 472), (990, 1000), (950, 1000), (0, 8), (0, 7)]:
        for p in (0.5, 0.99):
            low, high = sequence_bounds(k, n, p, 0.95)
            status = int(sequential_status(k, n, p, 0.95))
            assert (status == 1) == (low >= p) and (status == -1) == (high < p), (k, n, p)
            lo_cp, _ = clopper_pearson(k, n, 0.95)
            assert low <= lo_cp + 1e-9 or k == 0  # valid at every n: never the narrower one
    # no failure: met once 99 / (99 + n) / 0.99ⁿ ≥ 20, at n = 473 (a fixed n needs 367)
    assert int(sequential_status(473, 473, 0.99, 0.95)) == 1
    assert int(sequential_status(472, 472, 0.99, 0.95)) == 0


# --------------------------------------------------------------------------------------------
# Dispersions


def test_draws_depend_on_the_seed_the_run_and_the_key_alone(tiny: Any) -> None:
    (wind,) = parse_dispersion("wind.speed_mps=normal(6,2)", tiny)
    (step,) = parse_dispersion("planner.turn_step_deg=uniform(5,40)", tiny)
    a = [draw(wind, 3, i) for i in range(5)]
    assert a == [draw(wind, 3, i) for i in range(5)]  # again, in any order
    assert list(reversed(a)) == [draw(wind, 3, i) for i in reversed(range(5))]
    assert a != [draw(wind, 4, i) for i in range(5)]
    spec_one = make_spec(tiny, ["wind.speed_mps=normal(6,2)"], runs=5, seed=3)
    spec_two = make_spec(
        tiny, ["planner.turn_step_deg=uniform(5,40)", "wind.speed_mps=normal(6,2)"], runs=5, seed=3
    )
    for i in range(5):  # a second dispersed key leaves the first's draws alone
        assert (
            dict(spec_one.params(i))["wind.speed_mps"] == dict(spec_two.params(i))["wind.speed_mps"]
        )
        assert dict(spec_two.params(i))["planner.turn_step_deg"] == draw(step, 3, i)
    seeds = {
        (dict(spec_one.params(i))["wind.seed"], dict(spec_one.params(i))["sim.seed"])
        for i in range(5)
    }
    assert len(seeds) == 5  # the turbulence and simulation seeds vary by default


def test_the_forms_draw_what_they_say(tiny: Any) -> None:
    def values(text: str, n: int = 4000) -> np.ndarray:
        (d,) = parse_dispersion(text, tiny)
        return np.array([draw(d, 0, i) for i in range(n)], dtype=object)

    x = values("wind.speed_mps=normal(6,2)").astype(float)
    assert kstest(x, norm(6, 2).cdf).pvalue > 1e-3
    t = values("wind.speed_mps=normal(6,2)[5,9]").astype(float)  # truncated, not clipped
    assert t.min() >= 5 and t.max() <= 9 and np.mean(t == 5.0) == 0.0
    assert kstest(t, truncnorm(-0.5, 1.5, loc=6, scale=2).cdf).pvalue > 1e-3
    upper = values("wind.speed_mps=normal(0,1)[4,5]").astype(float)  # a far tail, still exact
    assert kstest(upper, truncnorm(4, 5).cdf).pvalue > 1e-3
    u = values("wind.from_deg=uniform(10,20)").astype(float)
    assert u.min() >= 10 and u.max() < 20 and abs(u.mean() - 15) < 0.2
    rel = values("vehicle.uav1.altitude_m=+normal(0,5)").astype(float)
    assert abs(rel.mean() - 300.0) < 0.5
    mul = values("vehicle.*.turn_rate_limit_dps=*uniform(0.9,1.1)").astype(float)
    assert mul.min() >= 4.5 and mul.max() <= 5.5
    bank = values("airframe.max_bank_deg=*uniform(0.9,1.1)", 200).astype(float)  # the card's 30°
    assert bank.min() >= 27.0 and bank.max() <= 33.0 and abs(bank.mean() - 30.0) < 0.3
    ints = values("wind.seed=uniform(1,3)", 300)
    assert set(ints) == {1, 2, 3} and all(isinstance(v, int) for v in ints)
    assert set(values("wind.turbulence=choice(none,light)", 100)) == {"none", "light"}
    assert set(values("wind.speed_mps=7", 5)) == {7.0}


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("wind.speed_mps=normal(6)", "takes two numbers"),
        ("wind.speed_mps=normal(6,0)", "sigma > 0"),
        ("wind.speed_mps=uniform(3,1)", "lo < hi"),
        ("wind.seed=normal(1,2)", "integer field"),
        ("wind.turbulence=uniform(0,1)", "needs a numeric field"),
        ("wind.speed_mps=gauss(1,2)", "is not normal(mu,sigma)"),
        ("wind.speed_mps=*normal(1,0.1)", "the file's value is 0"),
        ("wind.speed_mps=normal(0,1)[50,60]", "keep (almost) none"),
        ("wind.sped_mps=normal(1,2)", "no such field"),
        ("wind.speed_mps", "expected KEY=DIST"),
    ],
)
def test_a_bad_dispersion_is_one_usage_error(tiny: Any, text: str, fragment: str) -> None:
    import dataclasses

    from flightcheck.scenario.model import Wind

    calm = dataclasses.replace(tiny, wind=Wind())
    with pytest.raises(UsageError) as err:
        parse_dispersion(text, calm)
    assert fragment in str(err.value) and "\n" not in str(err.value)


def test_a_draw_outside_the_fields_domain_is_refused_naming_the_key(tiny: Any) -> None:
    spec = make_spec(tiny, ["wind.speed_mps=normal(2,3)"], runs=50)
    with pytest.raises(UsageError) as err:
        check_draws(spec)
    text = str(err.value)
    assert text.startswith("--disperse wind.speed_mps=normal(2,3): run ") and "drew -" in text
    assert "wind.speed_mps: must be >= 0" in text and "[lo,hi]" in text
    check_draws(make_spec(tiny, ["wind.speed_mps=normal(2,3)[0,12]"], runs=50))  # truncated


def test_campaign_bad_input_exits_2_with_one_line_and_writes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "c"
    args = ["campaign", str(TINY), "--runs", "40", "--out", str(out)]
    for extra, fragment in [
        (["--disperse", "vehicle.uav1.altitude_m=normal(300,200)"], "vehicle[0].altitude_m"),
        (["--until-decided"], "needs at least one --require"),
        (["--require", "bank>=0.99", "--confidence", "1.5"], "--confidence"),
    ]:
        assert main([*args, *extra]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("error: ") and fragment in err[0], err
    assert not out.exists()


# --------------------------------------------------------------------------------------------
# Counts and the table


def _row(vehicle: str | None, check: str, passed: bool) -> CheckResult:
    return CheckResult(vehicle, check, passed, 1.0, 2.0, "m", None, "")


def test_tallies_count_n_a_apart_and_runs_that_did_not_complete_as_failed() -> None:
    req = parse_requirement("bank>=0.5", ("a", "b"))
    t = Tallies([req], 0.95, sequential=False)
    t.add(Verdict("x", (_row("a", "bank", True), _row("b", "bank", True))))
    t.add(Verdict("x", (_row("a", "bank", True), _row("b", "bank", False))))
    t.add(Verdict("x", (not_applicable("a", "bank", "no attitude"), _row("b", "bank", True))))
    t.add(Verdict("x", (not_applicable("a", "bank", "no"), not_applicable("b", "bank", "no"))))
    t.add(None)
    bank = t.rate("bank")
    assert (bank.runs, bank.judged, bank.not_applicable, bank.passes) == (5, 4, 1, 2)
    a, b = t.rate("bank", "a"), t.rate("bank", "b")
    assert (a.runs, a.judged, a.not_applicable, a.passes) == (5, 3, 2, 2)
    assert (b.runs, b.judged, b.not_applicable, b.passes) == (5, 4, 1, 2)
    every = t.rate("all")
    assert (every.judged, every.passes) == (5, 3)  # n/a rows never fail a run
    assert (t.runs, t.errors, t.failed) == (5, 1, 2)
    (d,) = t.decisions()
    assert (d.runs, d.passes) == (4, 2)


def test_the_table_is_streamed_a_row_group_at_a_time(tmp_path: Path, tiny: Any) -> None:
    spec = make_spec(tiny, ["wind.speed_mps=uniform(0,8)"], runs=1)
    writer = TableWriter(
        str(tmp_path / "t.csv"), str(tmp_path / "t.parquet"), schema(spec.dispersions)
    )
    n = 3 * ROWS_PER_GROUP + 5
    names = schema(spec.dispersions).names
    for i in range(n):
        writer.add({name: (i if name == "index" else None) for name in names})
    writer.close()
    meta = pq.ParquetFile(tmp_path / "t.parquet").metadata
    assert meta.num_row_groups == 4 and meta.num_rows == n
    assert len((tmp_path / "t.csv").read_text().splitlines()) == n + 1


# --------------------------------------------------------------------------------------------
# Real campaigns


def _campaign(out: Path, *extra: str) -> int:
    return main(
        [
            "campaign",
            str(TINY),
            "--runs",
            "10",
            "--seed",
            "11",
            "--disperse",
            "planner.turn_step_deg=uniform(5,45)",
            "--disperse",
            "wind.speed_mps=+uniform(-2,2)",
            "--out",
            str(out),
            *extra,
        ]
    )


@pytest.mark.slow
def test_a_campaign_is_the_same_on_two_backends_and_its_failures_replay_byte_for_byte(
    tmp_path: Path, external_cluster: str, capsys: pytest.CaptureFixture[str]
) -> None:
    local, remote = tmp_path / "local", tmp_path / "remote"
    req = ["--require", "bank>=0.5", "--require", "turn_rate>=0.99"]
    assert _campaign(local, "--jobs", "2", *req) == 1  # turn_rate fails at coarse steps
    printed = capsys.readouterr().out
    assert _campaign(remote, "--scheduler", external_cluster, *req) == 1
    for name in ("campaign.csv", "summary.json"):
        assert (local / name).read_bytes() == (remote / name).read_bytes(), name
    assert sorted(p.name for p in (local / "fail").iterdir()) == sorted(
        p.name for p in (remote / "fail").iterdir()
    )
    doc = json.loads((local / "summary.json").read_text())
    assert doc["format"] == "flightcheck.campaign/1" and doc["runs"] == 10
    decisions = {r["require"]: r["decision"] for r in doc["requirements"]}
    assert decisions == {"bank>=0.5": "met", "turn_rate>=0.99": "not met"}
    turn = next(r for r in doc["checks"] if r["check"] == "turn_rate")
    rows = pq.read_table(local / "campaign.parquet").to_pylist()
    assert [r["index"] for r in rows] == list(range(10))
    assert turn["passes"] == sum(r["pass_turn_rate"] is True for r in rows) < 10
    ref = binomtest(turn["passes"], turn["judged"]).proportion_ci(0.95, method="exact")
    assert (turn["ci_low"], turn["ci_high"]) == pytest.approx((ref.low, ref.high), abs=1e-9)
    for r in rows:  # the drawn step decides: margins agree with pass/fail
        assert (r["margin_turn_rate"] > 0) == r["pass_turn_rate"]
    failing = [r for r in rows if not r["passed"]]
    assert [f["index"] for f in doc["failures"]] == [r["index"] for r in failing]
    assert all(f["log"] == f"fail/{f['index']:04d}.mcap" for f in doc["failures"])
    assert "turn_rate>=0.99  not met" in printed and "fail/" in printed
    first = failing[0]
    toml = local / "fail" / f"{first['index']:04d}.toml"
    scenario = load_scenario(toml)  # the drawn values and seeds are in the file
    assert scenario.planner.turn_step_deg == first["planner.turn_step_deg"]
    assert (scenario.wind.seed, scenario.sim.seed) == (first["wind.seed"], first["sim.seed"])
    again = tmp_path / "again.mcap"
    assert main(["fly", str(toml), "-o", str(again)]) == 1
    assert again.read_bytes() == (local / "fail" / f"{first['index']:04d}.mcap").read_bytes()
    assert (local / "margins.png").stat().st_size > 1000
    assert (local / "pass_planner_turn_step_deg.png").stat().st_size > 1000


@pytest.mark.slow
def test_until_decided_stops_at_the_first_run_that_decides_everything(tmp_path: Path) -> None:
    """Every run fails turn_rate at 30–45° steps: the sequence for P = 0.5 (uniform prior)
    says "not met" once 2ⁿ/(n + 1) ≥ 20, at run 8, whatever the worker count."""
    out = tmp_path / "c"
    code = main(
        ["campaign", str(TINY), "--runs", "40", "--until-decided", "--jobs", "2",
         "--disperse", "planner.turn_step_deg=uniform(30,45)", "--require", "turn_rate>=0.5",
         "--out", str(out)]
    )  # fmt: skip
    assert code == 1
    doc = json.loads((out / "summary.json").read_text())
    assert doc["runs"] == 8 and doc["stopped"] == "every requirement decided"
    (req,) = doc["requirements"]
    assert req["decision"] == "not met" and req["decided_at_run"] == 8 and req["passes"] == 0
    assert req["method"] == "beta-binomial confidence sequence"
    assert pq.read_table(out / "campaign.parquet").num_rows == 8
    kept = sorted(p.name for p in (out / "fail").iterdir())
    assert kept == [f"{i:04d}.{ext}" for i in range(8) for ext in ("mcap", "toml")]


def test_the_progress_line_gives_the_estimate_and_each_requirement() -> None:
    from flightcheck.batch.campaign import progress_text

    t = Tallies([parse_requirement("bank>=0.5", ("a",))], 0.95, sequential=True)
    for _ in range(8):
        t.add(Verdict("x", (_row("a", "bank", True),)))
    assert progress_text(t) == "all 100.0% [63.1%, 100.0%]; bank>=0.5: met"
    (d,) = t.decisions()
    assert d.decided_at == 8 and d.method == "beta-binomial confidence sequence"
