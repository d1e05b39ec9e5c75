"""Monte Carlo campaigns: N dispersed runs of one scenario on Dask, each check's pass probability
with its interval, requirements decided, failing runs kept for replay (docs/batch.md).

Run ``i`` is the base scenario with the values ``disperse.draw_run`` gives it (from ``--seed`` and
``i`` alone), flown by ``flights.fly_job``. Every run's draws pass the scenario loader before
anything flies. Runs are submitted in index order, a few per worker in flight, and *recorded* in
index order (a bounded reorder buffer): the table row streamed to disk, the counts
(``campaign_tally``), and for a failing run ``fail/NNNN.toml`` (its scenario, drawn values and
seeds included) and, by a second flight of that file, ``fail/NNNN.mcap``, checked to give the
same verdict. So the table, the summary and the fail files depend on nothing but the command:
not the backend, the worker count or the order runs finish in; with ``until_decided`` the
campaign stops at the first run after which every requirement is decided.
"""

from __future__ import annotations

import contextlib
import glob
import math
import os
import re
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from ..errors import UsageError
from ..scenario.dump import reparse, scenario_to_toml
from ..scenario.load import ScenarioError, load_scenario
from ..scenario.model import Scenario
from ..verdict import Verdict, verdict_to_dict
from . import DEFAULT_TIMEOUT_S
from .campaign_table import TABLE_CSV, TABLE_PARQUET, TableWriter, run_row, schema
from .campaign_tally import Tallies, decision_dict
from .disperse import (
    Dispersion,
    apply_draws,
    default_seeds,
    describe_draws,
    draw_run,
    parse_dispersion,
)
from .engine import Outcome, Task, TaskStream, task_ref
from .flights import FlyJob, fly_job
from .stats import CLOPPER_PEARSON, CONFIDENCE_SEQUENCE, MET, Requirement, parse_requirement
from .sweep import MAX_RUNS, Value, apply_value, format_value, validated

if TYPE_CHECKING:
    from distributed import Client

SUMMARY_FORMAT = "flightcheck.campaign/1"
SUMMARY_JSON, FAIL_DIR = "summary.json", "fail"
IN_FLIGHT_PER_WORKER = 2  # runs queued or flying per worker thread: none waits for the client
AHEAD = 64  # at most this many runs recorded late (held in memory) behind a slow one
_LOG_PRIORITY = 1  # a failing run's log flight goes before the runs (whose priority is −index)


@dataclass(frozen=True)
class CampaignSpec:
    """What a campaign flies and decides (``make_spec`` checks it)."""

    base: Scenario
    dispersions: tuple[Dispersion, ...]  # the user's (``*`` expanded), then the default seeds
    requirements: tuple[Requirement, ...]
    runs: int
    confidence: float = 0.95
    until_decided: bool = False
    seed: int = 0
    source: str = ""  # the base scenario's file, as given

    def params(self, index: int) -> tuple[tuple[str, Value], ...]:
        """Run ``index``'s drawn values."""
        return draw_run(self.dispersions, self.seed, index)

    def scenario(self, index: int) -> Scenario:
        """Run ``index``'s scenario (its draws checked by ``check_draws`` before the campaign)."""
        return apply_draws(self.base, self.params(index))


def make_spec(
    base: Scenario,
    disperse: Sequence[str] = (),
    require: Sequence[str] = (),
    *,
    runs: int,
    confidence: float = 0.95,
    until_decided: bool = False,
    seed: int = 0,
    source: str = "",
) -> CampaignSpec:
    """The campaign the options describe (UsageError, one line, for a bad one)."""
    if not 1 <= runs <= MAX_RUNS:
        raise UsageError(f"--runs {runs}: must be within 1..{MAX_RUNS}")
    if not 0.0 < confidence < 1.0:
        raise UsageError(f"--confidence {confidence:g}: must be within (0, 1), e.g. 0.95")
    if seed < 0:
        raise UsageError(f"--seed {seed}: must be >= 0")
    mine = [d for text in disperse for d in parse_dispersion(text, base)]
    keys = [d.key for d in mine]
    dup = next((k for k in keys if keys.count(k) > 1), None)
    if dup is not None:
        raise UsageError(f"--disperse: {dup}: dispersed twice")
    ids = tuple(v.id for v in base.vehicles)
    reqs = tuple(parse_requirement(text, ids) for text in require)
    if until_decided and not reqs:
        raise UsageError("--until-decided: needs at least one --require CHECK>=P to decide")
    dispersions = (*mine, *default_seeds(mine, base))
    return CampaignSpec(base, dispersions, reqs, runs, confidence, until_decided, seed, source)


def check_draws(spec: CampaignSpec) -> None:
    """Every run's draws through the scenario loader's validation, before anything flies
    (UsageError naming the dispersion, the run and the value; nothing is kept)."""
    for index in range(spec.runs):
        params = spec.params(index)
        try:
            validated(apply_draws(spec.base, params), f"run {index}", "--disperse")
        except UsageError as exc:
            raise _draw_error(spec, index, params, exc) from None


def _draw_error(
    spec: CampaignSpec, index: int, params: Sequence[tuple[str, Value]], exc: UsageError
) -> UsageError:
    """The loader's complaint about run ``index``, named by the dispersion that caused it."""
    by_key = {d.key: d for d in spec.dispersions}
    for key, value in params:
        try:
            reparse(apply_value(spec.base, key, value), "<scenario>")
        except ScenarioError as alone:
            d = by_key[key]
            untruncated = d.form in ("normal", "uniform") and d.bounds is None
            hint = f" (or truncate it: {d.text}[lo,hi])" if untruncated else ""
            return UsageError(
                f"--disperse {key}={d.text}: run {index} drew {format_value(value)}: "
                f"{alone.key or 'scenario'}: {alone.message}{hint}"
            )
    return UsageError(f"--disperse: run {index} ({describe_draws(params)}): {exc}")


# ---------------------------------------------------------------------------------------------
# Output folder


def prepare_out(out_dir: str) -> None:
    """Create ``out_dir`` and its ``fail/``, removing what an earlier campaign left there."""
    if os.path.exists(out_dir) and not os.path.isdir(out_dir):
        raise UsageError(f"--out {out_dir}: not a folder")
    os.makedirs(os.path.join(out_dir, FAIL_DIR), exist_ok=True)
    stale = [os.path.join(out_dir, name) for name in (TABLE_CSV, TABLE_PARQUET, SUMMARY_JSON)]
    stale += glob.glob(os.path.join(out_dir, "pass_*.png"))
    stale += glob.glob(os.path.join(out_dir, "margins.png"))
    stale += [
        p
        for p in glob.glob(os.path.join(out_dir, FAIL_DIR, "*"))
        if re.fullmatch(r"\d{4,}\.(toml|mcap)", os.path.basename(p))
    ]
    for path in stale:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(path)


def fail_name(index: int, ext: str) -> str:
    """``fail/NNNN.<ext>`` (relative to the campaign folder)."""
    return f"{FAIL_DIR}/{index:04d}.{ext}"


def fail_toml(spec: CampaignSpec, index: int) -> str:
    """The scenario file of run ``index``: a comment naming the campaign and the draws, then
    the scenario with them (seeds included), which alone reproduces the run."""
    params = spec.params(index)
    head = [
        f"# flightcheck campaign run {index} of {spec.source or spec.base.name} "
        f"(--seed {spec.seed}); fly it again: flightcheck fly <this file>",
        f"# drawn: {describe_draws(params)}",
    ]
    return "\n".join(head) + "\n" + scenario_to_toml(spec.scenario(index))


# ---------------------------------------------------------------------------------------------
# The campaign


@dataclass(frozen=True)
class CampaignResult:
    """The campaign's ``summary`` (the summary.json document), its final counts, and the time
    its flights took in the run processes (every one flown, logs of failing runs included)."""

    summary: dict[str, Any]
    tallies: Tallies
    run_s: float = 0.0
    cpu_s: float = 0.0

    @property
    def requirements_met(self) -> bool:
        return all(r["decision"] == MET for r in self.summary["requirements"])


def run_campaign(
    spec: CampaignSpec,
    out_dir: str,
    *,
    client: Client,
    timeout_s: float = DEFAULT_TIMEOUT_S,
    progress: bool = False,
    plots: bool = True,
    fail_logs: bool = True,
    on_record: Callable[[int, Outcome, Tallies], None] | None = None,
) -> CampaignResult:
    """Fly the campaign on ``client``, writing the table, the fail files, the plots and
    summary.json into ``out_dir`` (call ``check_draws`` first). ``progress``: a bar with the
    current estimates on a terminal; ``fail_logs=False``: a failing run's scenario file only,
    not its log (a second flight); ``on_record(index, outcome, tallies)`` after each recorded run
    (its ``Outcome``: the run's ``RunSummary`` or why there is none; not kept)."""
    prepare_out(out_dir)
    run = _Campaign(spec, os.path.abspath(out_dir), client, timeout_s, on_record, fail_logs)
    with _progress_bar(spec, progress) as bar:
        run.fly(bar)
    files: list[str] = []
    if plots:
        from .campaign_plot import plot_campaign

        files = plot_campaign(out_dir, spec.dispersions, spec.confidence, run.tallies.units)
    doc = run.summary(files)
    _write_json(os.path.join(out_dir, SUMMARY_JSON), doc)
    return CampaignResult(doc, run.tallies, run.run_s, run.cpu_s)


def _write_json(path: str, doc: Any) -> None:
    """Strict JSON (no NaN), through a temporary file renamed at the end."""
    import json

    with open(f"{path}.tmp", "w", encoding="utf-8") as fh:
        json.dump(doc, fh, indent=1, allow_nan=False)
        fh.write("\n")
    os.replace(f"{path}.tmp", path)


@contextlib.contextmanager
def _progress_bar(spec: CampaignSpec, progress: bool) -> Any:
    from tqdm import tqdm

    bar = tqdm(
        total=spec.runs,
        file=sys.stderr,
        disable=not (progress and sys.stderr.isatty()),
        unit="run",
        leave=False,
    )
    try:
        yield bar
    finally:
        bar.close()


class _Campaign:
    """The state of one campaign as it flies: what is in flight, the runs that came back early,
    the table, the counts and the failing runs."""

    def __init__(
        self,
        spec: CampaignSpec,
        out_dir: str,
        client: Client,
        timeout_s: float,
        on_record: Callable[[int, Outcome, Tallies], None] | None,
        fail_logs: bool,
    ) -> None:
        self.spec, self.out_dir, self.client, self.timeout_s = spec, out_dir, client, timeout_s
        self.on_record, self.fail_logs = on_record, fail_logs
        self.tallies = Tallies(spec.requirements, spec.confidence, spec.until_decided)
        self.failures: dict[int, dict[str, Any]] = {}
        self._log_expected: dict[int, Verdict] = {}
        self._early: dict[int, Outcome] = {}
        self._next_submit = self._next_record = self._flying = 0
        self.stopped = False
        self.run_s = self.cpu_s = 0.0

    def _window(self) -> int:
        threads = sum(self.client.nthreads().values()) or 1
        return IN_FLIGHT_PER_WORKER * threads

    def fly(self, bar: Any) -> None:
        stream = TaskStream(
            self.client, timeout_s=self.timeout_s, warm_modules=[fly_job.__module__]
        )
        window = self._window()
        table = os.path.join(self.out_dir, TABLE_CSV), os.path.join(self.out_dir, TABLE_PARQUET)
        writer = TableWriter(*table, schema(self.spec.dispersions))
        try:
            while True:
                while self._may_submit(window):
                    self._submit_run(stream, self._next_submit)
                    self._next_submit += 1
                if not stream.pending:
                    break
                tag, outcome = stream.next()
                self.run_s += outcome.run_s
                self.cpu_s += outcome.cpu_s
                if tag[0] == "log":
                    self._logged(tag[1], outcome)
                    continue
                self._flying -= 1
                self._early[tag[1]] = outcome
                self._record_ready(stream, writer, bar)
                if self.stopped:  # the runs beyond the decision are not the campaign's
                    stream.cancel(lambda t: t[0] == "run")
        finally:
            writer.close()
            stream.cancel()

    def _may_submit(self, window: int) -> bool:
        return (
            not self.stopped
            and self._next_submit < self.spec.runs
            and self._flying < window
            and self._next_submit < self._next_record + AHEAD
        )

    def _submit_run(self, stream: TaskStream, index: int) -> None:
        task = Task(index, task_ref(fly_job), FlyJob(self.spec.scenario(index)))
        stream.submit(task, ("run", index), priority=-index)
        self._flying += 1

    def _record_ready(self, stream: TaskStream, writer: TableWriter, bar: Any) -> None:
        """Record the runs that are next in index order (and stop once decided)."""
        while self._next_record in self._early and not self.stopped:
            index = self._next_record
            outcome = self._early.pop(index)
            self._record(stream, writer, index, outcome)
            self._next_record += 1
            bar.update(1)
            if bar.n % 5 == 0 or self._next_record == self.spec.runs:
                bar.set_postfix_str(progress_text(self.tallies), refresh=False)
            if self.on_record is not None:
                self.on_record(index, outcome, self.tallies)
            decided = self.spec.until_decided and self.tallies.all_decided
            self.stopped = decided or self._next_record == self.spec.runs

    def _record(
        self, stream: TaskStream, writer: TableWriter, index: int, outcome: Outcome
    ) -> None:
        verdict = outcome.value.verdict if outcome.ok else None
        writer.add(run_row(index, self.spec.params(index), outcome))
        self.tallies.add(verdict)
        if verdict is not None and verdict.passed:
            return
        toml = os.path.join(self.out_dir, fail_name(index, "toml"))
        with open(toml, "w", encoding="utf-8") as fh:
            fh.write(fail_toml(self.spec, index))
        entry: dict[str, Any] = {"index": index, "scenario": fail_name(index, "toml")}
        entry |= {"log": None, "failing": list(verdict.failing) if verdict else []}
        entry["error"] = outcome.error
        self.failures[index] = entry
        if verdict is None or not self.fail_logs:  # a crash, a time limit: not flown again
            return
        mcap = os.path.join(self.out_dir, fail_name(index, "mcap"))
        task = Task(index, task_ref(fly_job), FlyJob(load_scenario(toml), mcap))
        stream.submit(task, ("log", index), priority=_LOG_PRIORITY)
        self._log_expected[index] = verdict

    def _logged(self, index: int, outcome: Outcome) -> None:
        """A failing run's log flight came back: the same verdict, or say why not."""
        expected = self._log_expected.pop(index)
        entry = self.failures[index]
        if not outcome.ok:
            entry["log_error"] = outcome.error
        elif verdict_to_dict(outcome.value.verdict) != verdict_to_dict(expected):
            entry["log_error"] = "the logged flight's verdict differs from the campaign run's"
        else:
            entry["log"] = fail_name(index, "mcap")

    def summary(self, plots: Sequence[str]) -> dict[str, Any]:
        """The summary.json document (``SUMMARY_FORMAT``, docs/batch.md)."""
        spec, t = self.spec, self.tallies
        decisions = t.decisions()
        stopped = "every requirement decided" if t.runs < spec.runs else "all runs flown"
        return {
            "format": SUMMARY_FORMAT,
            "scenario": spec.base.name,
            "scenario_file": spec.source,
            "seed": spec.seed,
            "runs_requested": spec.runs,
            "runs": t.runs,
            "stopped": stopped,
            "confidence": spec.confidence,
            "until_decided": spec.until_decided,
            "method": CONFIDENCE_SEQUENCE if spec.until_decided else CLOPPER_PEARSON,
            "dispersions": [d.describe() for d in spec.dispersions],
            "errors": t.errors,
            "failed_runs": t.failed,
            "checks": [r.as_dict() for r in t.check_rates()],
            "vehicle_checks": [r.as_dict() for r in t.vehicle_rates()],
            "requirements": [decision_dict(d) for d in decisions],
            "requirements_met": all(d.status == MET for d in decisions),
            "failures": [self.failures[i] for i in sorted(self.failures)],
            "files": {
                "table": [TABLE_PARQUET, TABLE_CSV],
                "plots": [os.path.basename(p) for p in plots],
            },
        }


def progress_text(tallies: Tallies) -> str:
    """The current estimates, short: every check's pass rate and interval, each requirement."""
    every = tallies.rate("all")
    parts = []
    if every.judged:
        parts.append(f"all {_pct(every.rate)} [{_pct(every.low)}, {_pct(every.high)}]")
    for d in tallies.decisions():
        parts.append(f"{d.requirement.subject}>={d.requirement.p:g}: {d.status}")
    return "; ".join(parts)


def _pct(x: float | None) -> str:
    return "-" if x is None or not math.isfinite(x) else f"{100.0 * x:.1f}%"
