"""The sweep's results: `trials.parquet`, written incrementally, read back to resume.

While a sweep runs, finished rows go into part files `<out>/trials.parts/part-*.parquet`,
each written to a temporary name and renamed (`os.replace`, atomic), so that a kill at
any moment leaves only whole part files: what is lost is the trials in flight and those
not yet flushed (`TrialStore.append` is called in small batches, `cli.FLUSH_*`). At the
end (`consolidate`) the rows of the final table and of the parts are merged, one row per
trial index (the first kept), sorted by trial, with the columns in a fixed order
(`column_order`), written atomically to `<out>/trials.parquet`, and the parts removed.
The table is the same whatever the backend, the number of jobs or the order in which
trials finished (only cpu_time and wall_time differ).
"""

from __future__ import annotations

import os
import uuid
from collections.abc import Iterable, Sequence
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

TABLE = "trials.parquet"
PARTS = "trials.parts"
FIRST = ("trial",)
HEAD = ("success", "captured", "stop_reason")
LAST = ("error", "cpu_time", "wall_time")


def column_order(columns: Iterable[str], value_names: Sequence[str]) -> list[str]:
    """trial, the spec's value names, success / captured / stop_reason, the other columns
    sorted, error, cpu_time, wall_time (those present)."""
    columns = list(dict.fromkeys(columns))
    fixed = (*FIRST, *value_names, *HEAD, *LAST)
    rest = sorted(c for c in columns if c not in fixed)
    order = [*FIRST, *value_names, *HEAD, *rest, *LAST]
    return [c for c in order if c in columns]


def rows_to_table(rows: Sequence[dict]) -> pa.Table:
    """A table of `rows` (dicts; a key missing from a row is null there)."""
    keys = list(dict.fromkeys(key for row in rows for key in row))
    return pa.table({key: [row.get(key) for row in rows] for key in keys})


def _write_atomic(table: pa.Table, path: Path) -> None:
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex}.tmp")
    pq.write_table(table, tmp)
    os.replace(tmp, path)


class TrialStore:
    """The results folder `out` of a sweep whose spec has `value_names` (module
    docstring)."""

    def __init__(self, out: Path, value_names: Sequence[str]) -> None:
        self.out = Path(out)
        self.value_names = tuple(value_names)
        self.table_path = self.out / TABLE
        self.parts = self.out / PARTS

    def append(self, rows: Sequence[dict]) -> None:
        """Write `rows` as one new part file (atomically)."""
        if rows:
            self.parts.mkdir(parents=True, exist_ok=True)
            _write_atomic(rows_to_table(rows), self.parts / f"part-{uuid.uuid4().hex}.parquet")

    def _files(self) -> list[Path]:
        files = [self.table_path] if self.table_path.exists() else []
        if self.parts.exists():
            files += sorted(self.parts.glob("part-*.parquet"))
        return files

    def read(self) -> pa.Table | None:
        """Every stored row (final table and parts), one per trial, sorted by trial, in
        `column_order`; None when nothing is stored."""
        tables = [pq.read_table(path) for path in self._files()]
        if not tables:
            return None
        table = pa.concat_tables(tables, promote_options="permissive")
        trials = table.column("trial").to_pylist()
        first: dict[int, int] = {}
        for row, trial in enumerate(trials):
            first.setdefault(trial, row)
        keep = sorted(first.values(), key=lambda row: trials[row])
        table = table.take(pa.array(keep, type=pa.int64()))
        return table.select(column_order(table.column_names, self.value_names))

    def done(self) -> set[int]:
        """The trial indices stored."""
        table = self.read()
        return set() if table is None else set(table.column("trial").to_pylist())

    def consolidate(self) -> pa.Table | None:
        """Merge everything into trials.parquet (atomically), remove the parts; the
        table (None when nothing is stored)."""
        table = self.read()
        if table is None:
            return None
        self.out.mkdir(parents=True, exist_ok=True)
        _write_atomic(table, self.table_path)
        if self.parts.exists():
            for path in self.parts.glob("part-*.parquet"):
                path.unlink()
            for path in self.parts.glob(".*.tmp"):
                path.unlink()
            self.parts.rmdir()
        return table
