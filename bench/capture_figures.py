"""Basin pictures of the capture study (docs/capture.md): for each JSON-lines file of
bench/capture_study.py, or a hoop-sweep's trials.parquet of SPEC §8's launch set (the
row's drawn values: z_o psi theta phi gamma_dot psi_dot), the draws of L captured or not
over z_o x gamma_dot and psi x theta, and the time to capture.

    .venv/bin/python bench/capture_figures.py bench/results/capture_ideal.jsonl \
        bench/results/default_ideal.jsonl --out docs/figures/capture --transient 2
    .venv/bin/python bench/capture_figures.py runs/arm_capture_500/trials.parquet \
        --name capture_arm_sweep --gamma-dot-d 1.0471975511965976
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from hoop_core.report.capture import wilson_interval  # noqa: E402


def load(path: Path) -> list[dict]:
    """The trials of one study file (the last record of each draw index)."""
    trials: dict[int, dict] = {}
    for line in path.read_text().splitlines():
        if line.strip():
            record = json.loads(line)
            trials[record["index"]] = record
    return [trials[i] for i in sorted(trials)]


def load_sweep(path: Path) -> list[dict]:
    """The trials of a hoop-sweep's trials.parquet in `load`'s form (the state at launch
    from the drawn values, gamma = 0 unless drawn)."""
    import pyarrow.parquet as pq

    trials = []
    for row in pq.read_table(path).to_pylist():
        failures = row.get("capture_failures") or ""
        trials.append({"index": row["trial"], "captured": bool(row["captured"]),
                       "capture_failures": [f for f in failures.split("; ") if f],
                       "q0": [row.get("gamma", 0.0), row["psi"], row["z_o"], row["theta"],
                              row["phi"]],
                       "nu0": [row["gamma_dot"], row["psi_dot"]],
                       "time_to_capture": row.get("time_to_capture", math.nan)})
    return sorted(trials, key=lambda t: t["index"])


def basin_figure(trials: list[dict], title: str, path: Path, gamma_dot_d: float) -> Path:
    """Two panels: z_o x gamma_dot / gamma_dot_d and psi x theta at launch; circles
    captured, crosses not (coloured by the first failed criterion)."""
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.2))
    kinds = {"captured": ("o", "tab:green"), "contact": ("x", "tab:red"),
             "stopped": ("x", "tab:purple"), "objectives": ("x", "tab:orange")}
    for trial in trials:
        if trial["captured"]:
            kind = "captured"
        else:
            first = trial["capture_failures"][0]
            kind = ("stopped" if first.startswith("stopped") else
                    "contact" if first.startswith(("contact", "friction")) else "objectives")
            if any(f.startswith(("contact", "friction")) for f in trial["capture_failures"]):
                kind = "contact" if kind != "stopped" else kind
        marker, colour = kinds[kind]
        q0, nu0 = trial["q0"], trial["nu0"]
        axes[0].scatter(q0[2], nu0[0] / gamma_dot_d, marker=marker, c=colour)
        axes[1].scatter(q0[3] % (2 * math.pi), q0[1], marker=marker, c=colour)
    for kind, (marker, colour) in kinds.items():
        axes[0].scatter([], [], marker=marker, c=colour, label=kind)
    fig.legend(*axes[0].get_legend_handles_labels(), fontsize=8, loc="lower center", ncol=4)
    axes[0].set(xlabel="z_o at launch [m]", ylabel="gamma_dot / gamma_dot_d at launch")
    axes[1].set(xlabel="theta at launch [rad]", ylabel="psi at launch [rad]")
    n = len(trials)
    k = sum(bool(t["captured"]) for t in trials)
    low, high = wilson_interval(k, n)
    fig.suptitle(f"{title}: captured {k} of {n} (Wilson 95 % [{low:.2f}, {high:.2f}])")
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def transient_figure(index: int, duration: float, path: Path) -> Path:
    """The contact force and the hoop of launch draw `index` (seed 0) on the ideal pole,
    the working law alone and with the capture strategy, against SPEC §8's bounds."""
    from capture_study import controller_config, run_ideal

    from hoop_core.control.capture import CaptureConfig
    from hoop_core.control.controller import paper_gamma_dot_d
    from hoop_core.launch_set import launch_draw
    from hoop_core.model import HoopPoleModel
    from hoop_core.params import Params

    params = Params.paper()
    model = HoopPoleModel(params, "xy_rxry")
    gamma_dot_d = paper_gamma_dot_d(params.r_p, params.l_h)
    q0, nu0 = launch_draw(model, gamma_dot_d, 0, index)
    fig, axes = plt.subplots(2, 2, figsize=(11, 6.5), sharex=True)
    for law, colour in (("default", "tab:red"), ("capture", "tab:blue")):
        run, _ = run_ideal(controller_config(law, gamma_dot_d, 0.3, CaptureConfig()), q0, nu0,
                           duration, "model")
        label = "working law" if law == "default" else "with capture strategy"
        axes[0, 0].plot(run.t, run.extra["contact_normal"], c=colour, lw=0.8, label=label)
        ratio = np.where(np.isfinite(run.extra["contact_friction_ratio"]),
                         run.extra["contact_friction_ratio"], np.nan)
        axes[0, 1].plot(run.t, ratio, c=colour, lw=0.8)
        axes[1, 0].plot(run.t, run.q[:, 1], c=colour, lw=0.8)
        axes[1, 1].plot(run.t, run.q[:, 2], c=colour, lw=0.8)
    axes[0, 0].axhline(0.5, c="k", ls="--", lw=0.8)
    axes[0, 1].axhline(0.5, c="k", ls="--", lw=0.8)
    axes[0, 0].set(ylabel="normal force [N]", ylim=(-3, 4))
    axes[0, 1].set(ylabel="friction ratio |F_t|/F_n", ylim=(0, 2))
    axes[1, 0].set(ylabel="psi [rad]", xlabel="t [s]")
    axes[1, 1].set(ylabel="z_o [m]", xlabel="t [s]")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(f"launch draw {index} (seed 0), ideal pole: contact force and hoop; "
                 "dashed: SPEC §8's bounds")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main() -> None:
    """Write one basin figure per study file, and print the rate and time to capture."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("files", nargs="*", type=Path)
    parser.add_argument("--out", type=Path, default=Path("docs/figures/capture"))
    parser.add_argument("--gamma-dot-d", type=float, default=4 * math.pi * 0.025 / 0.3)
    parser.add_argument("--name", default=None,
                        help="the figure's name (basin_NAME.png; default the file's stem)")
    parser.add_argument("--transient", type=int, default=None, metavar="INDEX",
                        help="also draw the transient of launch draw INDEX")
    args = parser.parse_args()
    if args.transient is not None:
        print(transient_figure(args.transient, 8.0, args.out / "transient.png"))
    for path in args.files:
        trials = load_sweep(path) if path.suffix == ".parquet" else load(path)
        name = args.name or path.stem
        figure = basin_figure(trials, name, args.out / f"basin_{name}.png", args.gamma_dot_d)
        ttc = np.array([t["time_to_capture"] for t in trials if t["captured"]], dtype=float)
        k, n = int(sum(bool(t["captured"]) for t in trials)), len(trials)
        low, high = wilson_interval(k, n)
        line = f"{name}: {k}/{n} [{low:.3f}, {high:.3f}]"
        if ttc.size:
            line += (f"; time to capture median {np.median(ttc):.2f} s, "
                     f"max {ttc.max():.2f} s")
        print(line, "->", figure)


if __name__ == "__main__":
    main()
