"""The campaign table: one row per run, streamed to ``campaign.csv`` and ``campaign.parquet`` as the
runs are recorded (a Parquet row group every ``ROWS_PER_GROUP`` rows), never held whole.

Columns: ``index``; each dispersed field's drawn value (named by its key, typed by the field);
``ok`` (the run completed), ``error``, ``passed``, ``failing``, ``not_applicable``; the sweep's
``METRICS``; ``end``; and per check (``verdict.CHECK_NAMES``) ``pass_<check>`` (null when the check
is absent, not applicable, or the run did not complete), ``value_<check>`` and ``margin_<check>``
(of the vehicle nearest to failing it; ``verdict.margin``: < 0 on the failing side). No timings:
the table is the same on every backend.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from ..verdict import CHECK_NAMES, CheckResult, margin
from .disperse import Dispersion
from .engine import Outcome
from .flights import RunSummary
from .sweep import METRICS, Value

TABLE_CSV, TABLE_PARQUET = "campaign.csv", "campaign.parquet"
ROWS_PER_GROUP = 256  # a row group's metadata stays in memory until the file is closed


def _number(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _worst(rows: Sequence[CheckResult]) -> CheckResult | None:
    """The applicable row nearest to failing (a failed one first; no margin counts as least)."""
    judged = [c for c in rows if c.applicable]

    def key(c: CheckResult) -> tuple[bool, float]:
        m = margin(c)
        return c.status == "pass", m if math.isfinite(m) else -math.inf

    return min(judged, key=key, default=None)


def run_row(index: int, params: Sequence[tuple[str, Value]], outcome: Outcome) -> dict[str, Any]:
    """The table row of run ``index`` (its drawn ``params`` and what came back)."""
    summary: RunSummary | None = outcome.value if outcome.ok else None
    row: dict[str, Any] = {"index": index, **dict(params)}
    row["ok"] = summary is not None
    row["error"] = outcome.error
    if summary is None:
        row |= {"passed": False, "failing": "", "not_applicable": "", "end": ""}
        row |= {m: None for m in METRICS}
        for check in CHECK_NAMES:
            row |= {f"pass_{check}": None, f"value_{check}": None, f"margin_{check}": None}
        return row
    v = summary.verdict
    row |= {"passed": v.passed, "failing": ";".join(v.failing)}
    row["not_applicable"] = ";".join(v.not_applicable)
    row |= {m: _number(getattr(summary, m)) for m in METRICS}
    row["end"] = summary.end
    for check in CHECK_NAMES:
        worst = _worst([c for c in v.checks if c.check == check])
        row[f"pass_{check}"] = None if worst is None else worst.status == "pass"
        row[f"value_{check}"] = None if worst is None else _number(worst.value)
        row[f"margin_{check}"] = None if worst is None else _number(margin(worst))
    return row


def schema(dispersions: Sequence[Dispersion]) -> Any:
    """The table's pyarrow schema (fixed before the first run: the same for every campaign of
    these dispersions)."""
    import pyarrow as pa

    kinds = {"float": pa.float64(), "int": pa.int64(), "bool": pa.bool_()}
    fields = [pa.field("index", pa.int64())]
    fields += [pa.field(d.key, kinds.get(d.kind, pa.string())) for d in dispersions]
    fields += [pa.field("ok", pa.bool_()), pa.field("error", pa.string())]
    fields += [pa.field("passed", pa.bool_())]
    fields += [pa.field(name, pa.string()) for name in ("failing", "not_applicable")]
    fields += [pa.field(m, pa.float64()) for m in METRICS]
    fields += [pa.field("end", pa.string())]
    for check in CHECK_NAMES:
        fields += [pa.field(f"pass_{check}", pa.bool_())]
        fields += [pa.field(f"{what}_{check}", pa.float64()) for what in ("value", "margin")]
    return pa.schema(fields)


class TableWriter:
    """Appends rows to the CSV and Parquet files, a row group at a time."""

    def __init__(self, csv_path: str, parquet_path: str, table_schema: Any) -> None:
        import pyarrow.csv as pacsv
        import pyarrow.parquet as pq

        self.schema = table_schema
        self._rows: list[dict[str, Any]] = []
        self._parquet = pq.ParquetWriter(parquet_path, table_schema)
        self._csv = pacsv.CSVWriter(csv_path, table_schema)

    def add(self, row: dict[str, Any]) -> None:
        self._rows.append(row)
        if len(self._rows) >= ROWS_PER_GROUP:
            self.flush()

    def flush(self) -> None:
        import pyarrow as pa

        if not self._rows:
            return
        batch = pa.RecordBatch.from_pylist(self._rows, schema=self.schema)
        self._parquet.write_batch(batch)
        self._csv.write_batch(batch)
        self._rows.clear()

    def close(self) -> None:
        self.flush()
        self._parquet.close()
        self._csv.close()
