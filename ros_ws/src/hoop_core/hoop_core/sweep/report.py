"""The sweep's report: report.md and PNG figures (matplotlib, Agg) from trials.parquet.

- the success rate (the spec's criteria) with its Wilson 95 % interval, and SPEC §8's
  capture rate alike;
- per varied name the rate by bins (`bins`: each value of a `choice`; else up to
  `MAX_BINS` equal-width bins over the drawn range), table and `rate_<name>.png`;
- the basin picture `basin.png`: success / not over the two names that matter most, the
  spec's `basin` or else the two whose binned rate spreads the most (max - min);
- the stop reasons counted (numbers stripped, so "at t = 1.2 s" groups), the slowest
  trials and the failed ones with their stop reasons and unmet criteria.
"""

from __future__ import annotations

import math
import re
from collections import Counter
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pyarrow as pa

from hoop_core.report.capture import wilson_interval
from hoop_core.sweep.spec import SweepSpec

MAX_BINS = 6
LISTED = 10  # slowest and failed trials listed


def rate_text(successes: int, trials: int) -> str:
    """'k / n = p (Wilson 95 % [lo, hi])'."""
    if trials == 0:
        return "no trials"
    lo, hi = wilson_interval(successes, trials)
    return f"{successes} / {trials} = {successes / trials:.3f} (Wilson 95 % [{lo:.3f}, {hi:.3f}])"


def bins(spec: SweepSpec, name: str, values: np.ndarray) -> list[tuple[str, np.ndarray]]:
    """(label, mask) per bin of the drawn `values` of `name` (module docstring)."""
    if spec.vary[name].kind == "choice":
        return [(f"{v:g}", values == v) for v in sorted(set(spec.vary[name].args))]
    lo, hi = float(values.min()), float(values.max())
    n = max(1, min(MAX_BINS, len(values) // 5))
    if hi <= lo:
        return [(f"{lo:.4g}", np.ones(len(values), dtype=bool))]
    edges = np.linspace(lo, hi, n + 1)
    index = np.clip(np.searchsorted(edges, values, side="right") - 1, 0, n - 1)
    return [(f"[{edges[i]:.4g}, {edges[i + 1]:.4g}{']' if i == n - 1 else ')'}", index == i)
            for i in range(n)]


def binned_rates(spec: SweepSpec, name: str, values: np.ndarray, success: np.ndarray
                 ) -> list[tuple[str, int, int]]:
    """(label, trials, successes) per bin."""
    return [(label, int(mask.sum()), int(success[mask].sum()))
            for label, mask in bins(spec, name, values)]


def basin_names(spec: SweepSpec, rates: dict[str, list[tuple[str, int, int]]]
                ) -> tuple[str, str] | None:
    """The spec's basin names, or the two varied names with the widest binned-rate
    spread; None with fewer than two varied names."""
    if spec.basin is not None:
        return spec.basin
    if len(rates) < 2:
        return None

    def spread(name: str) -> float:
        r = [k / n for _, n, k in rates[name] if n]
        return max(r) - min(r) if r else 0.0

    ranked = sorted(rates, key=lambda name: (-spread(name), name))
    return ranked[0], ranked[1]


def _reason_kind(reason: str) -> str:
    return re.sub(r"-?\d+(\.\d+)?(e-?\d+)?", "#", reason)


def _cell(value: object) -> str:
    if value is None or value == "":
        return "-"
    if isinstance(value, float):
        return "-" if math.isnan(value) else f"{value:.4g}"
    return str(value).replace("|", "\\|")


def _figure_rate(name: str, rates: list[tuple[str, int, int]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.5))
    x = np.arange(len(rates))
    p = np.array([k / n if n else np.nan for _, n, k in rates])
    ci = np.array([wilson_interval(k, n) if n else (np.nan, np.nan) for _, n, k in rates])
    ax.errorbar(x, p, yerr=np.clip([p - ci[:, 0], ci[:, 1] - p], 0.0, None), fmt="o",
                capsize=4)
    ax.set_xticks(x, [label for label, _, _ in rates], rotation=30, ha="right", fontsize=8)
    ax.set_ylim(-0.05, 1.05)
    ax.set_xlabel(name)
    ax.set_ylabel("success rate (Wilson 95 %)")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _figure_basin(names: tuple[str, str], table: dict[str, np.ndarray], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    a, b = names
    ok = table["success"]
    fig, ax = plt.subplots(figsize=(5, 4))
    ax.scatter(table[a][ok], table[b][ok], s=12, c="tab:green", label="success")
    ax.scatter(table[a][~ok], table[b][~ok], s=12, c="tab:red", marker="x", label="failure")
    ax.set_xlabel(a)
    ax.set_ylabel(b)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_report(spec: SweepSpec, table: pa.Table, out: Path, figures: bool = True
                 ) -> str:
    """Write report.md (and the PNGs unless `figures` is off) into `out`; returns the
    markdown."""
    data = table.to_pydict()
    n = table.num_rows
    success = np.array(data["success"], dtype=bool)
    captured = np.array(data["captured"], dtype=bool)
    wall = np.array(data["wall_time"], dtype=float)
    varied = {name: np.array(data[name], dtype=float) for name in sorted(spec.vary)}
    lines = [f"# Sweep `{spec.name}`", "",
             f"plant {spec.plant}, physics {spec.physics}, estimator {spec.estimator}, "
             f"{spec.duration:g} s per trial, seed {spec.seed}, criteria {spec.criteria}; "
             f"{n} of {spec.trials} trials in the table.", "",
             f"- success ({spec.criteria}): {rate_text(int(success.sum()), n)}",
             f"- captured (SPEC §8): {rate_text(int(captured.sum()), n)}",
             f"- wall time per trial: median {np.nanmedian(wall):.3g} s, max "
             f"{np.nanmax(wall):.3g} s, total {np.nansum(wall):.4g} s" if n else "", ""]
    if spec.fixed:
        lines += ["Fixed: " + ", ".join(f"{k} = {v:g}" for k, v in spec.fixed.items()), ""]
    rates = {name: binned_rates(spec, name, values, success)
             for name, values in varied.items()} if n else {}
    for name, per_bin in rates.items():
        lines += [f"## Rate by {name} ({spec.vary[name].kind} {list(spec.vary[name].args)})",
                  "", "| bin | trials | successes | rate | Wilson 95 % |", "|---|---|---|---|---|"]
        for label, trials, k in per_bin:
            lo, hi = wilson_interval(k, trials) if trials else (math.nan, math.nan)
            lines.append(f"| {label} | {trials} | {k} | "
                         f"{k / trials if trials else math.nan:.3f} | [{lo:.3f}, {hi:.3f}] |")
        lines.append("")
        if figures:
            _figure_rate(name, per_bin, out / f"rate_{name}.png")
            lines += [f"![rate by {name}](rate_{name}.png)", ""]
    basin = basin_names(spec, rates)
    if basin is not None and figures:
        _figure_basin(basin, {**varied, "success": success}, out / "basin.png")
        lines += [f"## Basin: {basin[0]} x {basin[1]}", "", "![basin](basin.png)", ""]
    reasons = Counter(_reason_kind(r) for r in data["stop_reason"])
    lines += ["## Stop reasons", "", "| stop reason (numbers as #) | trials |", "|---|---|"]
    lines += [f"| {_cell(r)} | {k} |" for r, k in reasons.most_common()]
    names = list(spec.value_names)

    def listing(title: str, rows: Sequence[int], extra: str) -> list[str]:
        head = ["trial", *names, "wall_time", "stop_reason", extra]
        out_lines = ["", f"## {title}", "", "| " + " | ".join(head) + " |",
                     "|" + "---|" * len(head)]
        for i in rows:
            out_lines.append("| " + " | ".join(_cell(data[c][i]) if c in data else "-"
                                               for c in head) + " |")
        return out_lines

    order = [int(i) for i in np.argsort(-np.nan_to_num(wall, nan=-1.0), kind="stable")]
    lines += listing(f"Slowest {min(LISTED, n)} trials", order[:LISTED], "success")
    failed = [i for i in range(n) if not success[i]]
    detail = "capture_failures" if spec.criteria == "capture" else "vision_failures"
    lines += listing(f"Failed trials ({len(failed)}; the first {min(LISTED, len(failed))})",
                     failed[:LISTED], detail)
    text = "\n".join(lines) + "\n"
    (out / "report.md").write_text(text)
    return text
