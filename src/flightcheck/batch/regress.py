"""Regression suites: scenarios → runs on Dask → each verdict against its ``[expect]`` → JUnit XML.

A scenario without ``[expect]`` is expected to pass. ``passed = false, failing = [...]`` is met
when exactly the named checks fail (``failing = []``: when anything fails). A scenario that does
not load, or whose run raises, times out or loses its worker, is an *error* case: it cannot meet
its expectation, and the other scenarios go on.

The JUnit report has one test case per scenario and check (classname = scenario name, name =
``<vehicle>.<check>`` or ``mission.<check>``), failing when the check fails and the scenario does
not expect that check to fail; plus one ``expectation`` case per scenario, which fails on a
mismatch (an expected failure that did not happen, an unexpected one) and carries an ``<error>``
(with the traceback) when the run did not complete.
"""

from __future__ import annotations

import dataclasses
import os
import socket
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..errors import InputError, UsageError
from ..scenario.load import load_scenario
from ..scenario.model import Expect, Scenario
from ..verdict import CheckResult
from .outcome import REGRESS_FORMAT, describe_expect, describe_outcome, expectation_met

if TYPE_CHECKING:  # a run's summary, for types only: this module imports no flight
    from .flights import RunSummary


@dataclass(frozen=True)
class Entry:
    """One scenario file to run: loaded, or the one line saying why it did not load."""

    path: str
    scenario: Scenario | None
    load_error: str = ""

    @property
    def name(self) -> str:
        return self.scenario.name if self.scenario is not None else Path(self.path).stem


@dataclass(frozen=True)
class CaseResult:
    """One scenario's outcome in the suite."""

    entry: Entry
    summary: RunSummary | None
    error: str = ""  # why there is no summary (load error, run error, timeout, lost worker)
    run_s: float = 0.0
    detail: str = ""  # traceback of a run that raised

    @property
    def name(self) -> str:
        return self.entry.name

    @property
    def expect(self) -> Expect:
        return self.entry.scenario.expect if self.entry.scenario is not None else Expect()

    @property
    def met(self) -> bool:
        return self.summary is not None and expectation_met(self.expect, self.summary.verdict)

    @property
    def status(self) -> str:
        """ "ok" (expectation met), "mismatch" or "error" (no run)."""
        if self.summary is None:
            return "error"
        return "ok" if self.met else "mismatch"

    @property
    def reason(self) -> str:
        if self.summary is None:
            return self.error
        if self.met:
            return ""
        got = describe_outcome(self.summary.verdict)
        return f"expected {describe_expect(self.expect)}, got {got}"


# ---------------------------------------------------------------------------------------------
# Inputs


def collect(paths: Sequence[str]) -> list[Entry]:
    """The scenario files named (folders: their ``*.toml``, sorted), each loaded or not.

    A path that does not exist, or folders with no scenario at all, are bad input (UsageError);
    a file that exists but does not load is an ``Entry`` with its error line.
    """
    files: list[str] = []
    for p in paths:
        if os.path.isdir(p):
            found = sorted(str(f) for f in Path(p).glob("*.toml"))
            if not found:
                raise UsageError(f"{p}: no scenario files (*.toml) in this folder")
            files += found
        elif os.path.isfile(p):
            files.append(p)
        else:
            raise UsageError(f"{p}: no such file or folder")
    if not files:
        raise UsageError("no scenarios given")
    entries = []
    for f in dict.fromkeys(files):  # each file once, in the order given
        try:
            scenario = load_scenario(f)  # errors name the file as given
            # the run log re-reads the file, maybe on another machine's working directory
            absolute = dataclasses.replace(scenario, source_path=os.path.abspath(f))
            entries.append(Entry(f, absolute))
        except InputError as exc:
            entries.append(Entry(f, None, str(exc).splitlines()[0]))
    return entries


def log_names(entries: Sequence[Entry]) -> list[str]:
    """A distinct ``<name>.mcap`` file name per entry (file stem; ``-2``, ``-3`` on clashes)."""
    seen: dict[str, int] = {}
    names = []
    for e in entries:
        stem = Path(e.path).stem
        seen[stem] = seen.get(stem, 0) + 1
        names.append(f"{stem}.mcap" if seen[stem] == 1 else f"{stem}-{seen[stem]}.mcap")
    return names


# ---------------------------------------------------------------------------------------------
# Report


def _check_case_name(vehicle: str | None, check: str) -> str:
    return f"{vehicle}.{check}" if vehicle is not None else f"mission.{check}"


def _check_case(name: str, c: CheckResult, expected: bool) -> tuple[ET.Element, str]:
    """One check's ``testcase``, and whether it is a ``failure``, ``skipped`` (not applicable:
    nothing to judge) or ``passed``."""
    tc = ET.Element("testcase", name=_check_case_name(c.vehicle, c.check), classname=name, time="0")
    if not c.applicable:
        ET.SubElement(tc, "skipped", message=f"{c.check}: not applicable: {c.detail}")
        return tc, "skipped"
    text = f"{c.check}: {c.value:g} {c.unit} (limit {c.limit:g} {c.unit}); {c.detail}"
    if not c.passed and not expected:
        ET.SubElement(tc, "failure", message=text, type="check").text = text
        return tc, "failure"
    # A check the scenario expects to fail need not fail for every vehicle: that it fails
    # somewhere is the expectation case's business.
    note = ("failed as expected: " if not c.passed else "") if expected else ""
    ET.SubElement(tc, "system-out").text = note + text
    return tc, "passed"


def junit_xml(
    results: Sequence[CaseResult], *, suite: str = "flightcheck regress", time_s: float = 0.0
) -> ET.ElementTree:
    """The JUnit XML report (``testsuites`` > one ``testsuite`` > ``testcase``s)."""
    cases: list[ET.Element] = []
    failures = errors = skipped = 0
    for r in results:
        case = ET.Element(
            "testcase",
            name="expectation",
            classname=r.name,
            time=f"{r.run_s:.3f}",
        )
        if r.summary is None:
            errors += 1
            text = f"{r.error}\n{r.detail}".strip()
            ET.SubElement(case, "error", message=r.error, type="run").text = text
        elif not r.met:
            failures += 1
            ET.SubElement(case, "failure", message=r.reason, type="expectation").text = r.reason
        else:
            got = describe_outcome(r.summary.verdict)
            ET.SubElement(
                case, "system-out"
            ).text = f"{r.entry.path}: expected {describe_expect(r.expect)}, got {got}"
        cases.append(case)
        if r.summary is None:
            continue
        expected_failing = set(r.expect.failing) if not r.expect.passed else set()
        for c in r.summary.verdict.checks:
            tc, outcome = _check_case(r.name, c, c.check in expected_failing)
            failures += outcome == "failure"
            skipped += outcome == "skipped"
            cases.append(tc)
    stamp = datetime.now(UTC).replace(microsecond=0).isoformat()
    counts = {"tests": str(len(cases)), "failures": str(failures), "errors": str(errors)}
    root = ET.Element("testsuites", {"name": suite, "time": f"{time_s:.3f}", **counts})
    # the attributes Ant's and Jenkins' JUnit schemas require (id and package: inside testsuites)
    attrs = {"name": suite, **counts, "skipped": str(skipped), "time": f"{time_s:.3f}"}
    attrs |= {"id": "0", "package": "flightcheck"}
    attrs |= {"timestamp": stamp, "hostname": socket.gethostname()}
    ts = ET.SubElement(root, "testsuite", attrs)
    ts.extend(cases)
    tree = ET.ElementTree(root)
    ET.indent(tree)
    return tree


def write_junit(results: Sequence[CaseResult], path: str, *, time_s: float = 0.0) -> None:
    junit_xml(results, time_s=time_s).write(path, encoding="utf-8", xml_declaration=True)


def summary_rows(results: Sequence[CaseResult]) -> list[list[object]]:
    """Rows of the printed table: scenario, expected, got, status, run s, reason."""
    rows: list[list[object]] = []
    for r in results:
        got = describe_outcome(r.summary.verdict) if r.summary is not None else "error"
        rows.append([r.name, describe_expect(r.expect), got, r.status, r.run_s, r.reason])
    return rows


SUMMARY_HEADERS = ("scenario", "expected", "got", "status", "run s", "reason")


def suite_document(results: Sequence[CaseResult], logs: Sequence[str | None]) -> dict[str, Any]:
    """The suite's outcome as ``flightcheck.regress/1``: per scenario its file, its log's name
    (in the same folder; null when there is none), what was expected and got, the status
    (``ok``, ``mismatch``, ``error``), the reason, the failing checks and the run's seconds."""
    cases = []
    for r, log in zip(results, logs, strict=True):
        v = r.summary.verdict if r.summary is not None else None
        cases.append(
            {
                "scenario": r.name,
                "file": r.entry.path,
                "log": log,
                "expected": describe_expect(r.expect),
                "got": describe_outcome(v) if v is not None else "error",
                "status": r.status,
                "reason": r.reason,
                "failing": list(v.failing) if v is not None else [],
                "run_s": round(r.run_s, 3),
            }
        )
    return {"format": REGRESS_FORMAT, "cases": cases}
