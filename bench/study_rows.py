"""A hoop-sweep study's rows as JSON lines (one per trial, its scalar columns), for the
record in bench/results: the run folders (runs/) are not kept in the repository.

Run: .venv/bin/python bench/study_rows.py runs/study-vision_burst bench/results/vision_burst.jsonl
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import pyarrow.parquet as pq


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("study", type=Path, help="the sweep's output folder")
    parser.add_argument("out", type=Path, help="the .jsonl file to write")
    args = parser.parse_args()
    rows = pq.read_table(args.study / "trials.parquet").to_pylist()
    with args.out.open("w") as f:
        for row in sorted(rows, key=lambda r: r["trial"]):
            clean = {k: (None if isinstance(v, float) and math.isnan(v) else v)
                     for k, v in row.items() if isinstance(v, (int, float, str, bool))}
            f.write(json.dumps(clean) + "\n")
    passed = sum(bool(r["success"]) for r in rows)
    print(f"{args.out}: {len(rows)} trials, {passed} successes")


if __name__ == "__main__":
    main()
