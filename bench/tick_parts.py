"""CPU per tick by part of each node of a hoop-launch run, from its bag's /diagnostics
(hoop_graph.tick_profile: `tick_ms_<part>` means per tick and `tick_cpu_ms`, the node
process's CPU time per tick, every thread; the last diagnostics windows of the run).

Run: .venv/bin/python bench/tick_parts.py RUN_FOLDER [--windows 5]
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from hoop_bringup.bag.reader import iter_messages

KEYS = ("tick_ms_convert", "tick_ms_compute", "tick_ms_build", "tick_ms_publish",
        "tick_ms_total", "tick_cpu_ms", "gc_collections", "gc_ms_max")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path)
    parser.add_argument("--windows", type=int, default=5,
                        help="diagnostics windows averaged (the last ones with ticks)")
    args = parser.parse_args()
    rows: dict[str, list[dict[str, float]]] = {}
    for message in iter_messages(args.run / "bag", ["/diagnostics"]):
        for status in message.message.status:
            values = {kv.key: kv.value for kv in status.values}
            if "tick_cpu_ms" in values:
                rows.setdefault(status.name, []).append(
                    {k: float(values.get(k, "nan")) for k in KEYS})
    print("| node | " + " | ".join(KEYS) + " |")
    print("|---" * (len(KEYS) + 1) + "|")
    for node, windows in sorted(rows.items()):
        last = windows[-args.windows:]
        means = []
        for key in KEYS:
            values = [w[key] for w in last if not math.isnan(w[key])]
            means.append(max(values) if key.startswith("gc") else sum(values) / len(values))
        print(f"| {node} ({len(last)} windows) | " + " | ".join(f"{m:.3f}" for m in means)
              + " |")


if __name__ == "__main__":
    main()
