"""``hoop-report``: the report of a graph run from its bag.

    hoop-report BAG_OR_RUN_DIR [--compare OTHER] [--out DIR] [--render-3d [PNG]]

Writes into DIR (default <run>/report): the figures matching the paper's Figs. 2-7
(fig2..fig7 PNGs, hoop_core.report.figures; with --compare both runs on the same axes,
labelled by their folder names), report.json and report.md (a Markdown table) with, per
run: the convergence metrics of summary.json (hoop_core.report.metrics.summarize), the
contact margin, the estimation errors (/hoop/contact_state against
/hoop/contact_state_truth, paired by stamp: RMS per coordinate, of the position and of
the rate) and, for a run on TALOS's arm (plant talos_arm), the arm's figures
(hoop_bringup.run_data.arm_summary: per joint the peak torque and speed as fractions of
the limits, the margins to the position limits, the saturated periods; the
manipulability range; the saturation counts) and the figure arm_joints.png (their
envelopes over the run, hoop_core.arm.figures). Every run also gets SPEC §8's capture
verdict (hoop_bringup.run_data.capture_section: captured or what failed, the figures it
was judged on, the law's start after a cold start), in report.md's table and its
closing lines, and the figure capture.png of its transient against the bounds (and
capture_transient.png: its first 3 s, for a longer run)
(hoop_core.report.capture_figure: on the arm the joints' velocity and effort ratios
against 1, z_o, gamma_dot, psi and phi against the tail bounds, the contact's normal force
and friction ratio against SPEC §8's).
--render-3d: also a 3D picture of the run from /hoop/markers (hoop_bringup.render).

A run is a run folder of hoop-launch (its bag/ and params.yaml) or a bag (directory or
.mcap); a bag's parameters are those of the params.yaml beside it (its run folder), else
the graph's defaults.

Exit status: 0 on success, 2 on a usage error or a missing, unreadable or corrupt bag.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hoop_bringup.bag.errors import BagError
from hoop_bringup.bag.metadata import METADATA_FILE
from hoop_bringup.launch import (
    CONTROL,
    SIM,
    LaunchError,
    check_parameters,
    merged_parameters,
    read_params_file,
)
from hoop_bringup.render import render_3d
from hoop_bringup.run_data import (
    GraphRun,
    arm_summary,
    capture_section,
    estimation_errors,
    summarize_run,
)
from hoop_core.arm.figures import plot_arm_joints
from hoop_core.report.capture_figure import plot_capture
from hoop_core.report.figures import write_figures
from hoop_core.report.metrics import jsonable

PROG = "hoop-report"
EXIT_OK, EXIT_ERROR = 0, 2
PARAMS_FILE = "params.yaml"
TRANSIENT_S = 3.0  # capture_transient.png: the run's first seconds
CONVERGENCE_KEYS = ("duration", "stop_reason", "gamma_dot_err_max", "z_o_err_max",
                    "psi_abs_max", "phi_abs_max", "pole_xy_abs_max", "pole_alpha_abs_max",
                    "pole_drift_rate", "pole_amplitude_growth", "u_abs_max")


class ReportError(Exception):
    """A run that cannot be reported (exit 2)."""


@dataclass
class RunSource:
    """A run to report: its label, bag, parameters of every node (as params.yaml) and the
    checked settings of hoop_sim and hoop_control (hoop_bringup.launch.check_parameters)."""

    label: str
    bag: Path
    params: dict[str, dict[str, Any]]
    settings: dict[str, Any]

    @classmethod
    def locate(cls, path: str | Path) -> RunSource:
        """The run of a run folder or a bag; raises ReportError."""
        path = Path(path)
        if not path.exists():
            raise ReportError(f"{path}: no such run folder, bag directory or MCAP file")
        if path.is_dir() and (path / PARAMS_FILE).is_file():
            run_dir, bag = path, path / "bag"
        else:
            bag = path
            run_dir = path.parent if path.is_dir() else path.parent.parent
            if path.is_dir() and not (path / METADATA_FILE).is_file() \
                    and not any(path.glob("*.mcap")):
                raise ReportError(f"{path}: neither a run folder (no {PARAMS_FILE}) nor a bag")
        params_file = run_dir / PARAMS_FILE
        try:
            params = (read_params_file(params_file) if params_file.is_file()
                      else merged_parameters(None))
            settings = check_parameters(params)
        except LaunchError as exc:
            raise ReportError(str(exc)) from None
        return cls(run_dir.resolve().name, bag, params, settings)

    def read(self) -> GraphRun:
        """The run's trajectory from the bag (BagError if unreadable)."""
        sim = self.settings[SIM]
        try:
            return GraphRun.read(self.bag, sim.model, sim.control_period, arm=sim.arm)
        except ValueError as exc:
            raise ReportError(str(exc)) from None


def run_report(source: RunSource) -> tuple[dict[str, Any], GraphRun]:
    """The report of one run (module docstring) and its GraphRun."""
    run = source.read()
    sim, control = source.settings[SIM], source.settings[CONTROL]
    gains = control.config.backstepping
    summary = summarize_run(run, sim.model, gains.gamma_dot_d, gains.z_od,
                            run.stop_reason() or "unknown (hoop_sim reported none)")
    margin = {key: summary.get(key) for key in (
        "contact_normal_min", "contact_normal_negative_time", "contact_friction_ratio_max",
        "theta_dot_min", "theta_dot_contact_min")}
    margin["theta_dot_margin"] = summary["theta_dot_min"] - summary["theta_dot_contact_min"]
    report = {
        "label": source.label, "bag": str(source.bag), "mode": sim.mode,
        "plant": source.params[SIM].get("plant"), "controller": control.config.variant,
        "ticks": int(run.stamps_ns.size),
        "convergence": {key: summary.get(key) for key in CONVERGENCE_KEYS},
        "contact_margin": margin,
        "estimation": estimation_errors(source.bag),
        "arm": None if run.arm is None else arm_summary(run),
        "capture": capture_section(run, None if sim.n_ticks is None
                                   else sim.n_ticks * sim.control_period,
                                   gains.gamma_dot_d, gains.z_od),
    }
    return report, run


def _cell(value: object) -> str:
    """A value for the Markdown table."""
    if value is None:
        return "-"
    if isinstance(value, float):
        return "nan" if math.isnan(value) else f"{value:.6g}"
    if isinstance(value, list):
        return ", ".join(_cell(v) for v in value)
    return str(value)


def _rows(report: dict[str, Any]) -> dict[str, object]:
    """The report flattened to `section / key` rows."""
    rows: dict[str, object] = {}
    for section in ("convergence", "contact_margin", "estimation", "capture"):
        for key, value in report[section].items():
            rows[f"{section} / {key}"] = value
    if report["arm"] is not None:
        for key, value in report["arm"].items():
            if key == "joints":
                for joint, figures in value.items():
                    for name, figure in figures.items():
                        rows[f"arm / {joint} {name}"] = figure
            elif key != "binding":
                rows[f"arm / {key}"] = value
    return rows


def markdown(reports: Sequence[dict[str, Any]]) -> str:
    """report.md: one column per run."""
    tables = [_rows(r) for r in reports]
    keys = list(dict.fromkeys(k for t in tables for k in t))
    lines = ["# Run report", "",
             "| metric | " + " | ".join(r["label"] for r in reports) + " |",
             "|---|" + "---|" * len(reports)]
    for meta in ("mode", "plant", "controller", "ticks"):
        lines.append(f"| {meta} | " + " | ".join(_cell(r[meta]) for r in reports) + " |")
    for key in keys:
        lines.append(f"| {key} | " + " | ".join(_cell(t.get(key)) for t in tables) + " |")
    lines += ["", "## Capture (SPEC §8)", ""]
    for r in reports:
        capture = r["capture"]
        start = capture.get("law_start_time")
        cold = ("" if start is None or math.isnan(start)
                else f" (cold start: the law from t = {start:.3f} s)")
        outcome = ("captured" if capture["captured"] else
                   "not captured: " + "; ".join(capture["capture_failures"]))
        lines.append(f"- {r['label']}: {outcome}{cold}")
    return "\n".join(lines) + "\n"


def write_report(sources: Sequence[RunSource], out: Path) -> dict[str, Any]:
    """Figures, report.json and report.md of the runs into out; returns report.json's data."""
    out.mkdir(parents=True, exist_ok=True)
    reports, runs, arm_runs, graph_runs = [], [], [], []
    for source in sources:
        report, run = run_report(source)
        reports.append(report)
        runs.append((source.label, run.trajectory))
        arm_runs.append((source.label, run.arm))
        graph_runs.append(run)
    sim, control = sources[0].settings[SIM], sources[0].settings[CONTROL]
    gains = control.config.backstepping
    figures = write_figures(runs, sim.model.params, sim.model.pole_dofs, gains.gamma_dot_d,
                            gains.z_od, out)
    for i, (label, arm_run) in enumerate(arm_runs):
        if arm_run is not None and arm_run.log.tau.shape[0] >= 1:
            name = "arm_joints.png" if i == 0 else f"arm_joints_{i + 1}.png"
            figures.append(plot_arm_joints(arm_run, out / name,
                                           f"{label}: the arm ({arm_run.saturation})"))
    for i, (report, run) in enumerate(zip(reports, graph_runs, strict=True)):
        if not run.trajectory.t.size:
            continue
        for base, until in (("capture", None), ("capture_transient", TRANSIENT_S)):
            if until is not None and run.trajectory.t[-1] <= until:
                continue  # the whole run is the transient
            name = f"{base}.png" if i == 0 else f"{base}_{i + 1}.png"
            figures.append(plot_capture(
                run.trajectory, out / name, gains.gamma_dot_d, gains.z_od, report["capture"],
                run.arm, report["capture"]["law_start_time"], title=report["label"],
                until=until))
    data = {"runs": reports, "figures": [p.name for p in figures]}
    (out / "report.json").write_text(json.dumps(jsonable(data), indent=2) + "\n")
    (out / "report.md").write_text(markdown(reports))
    return data


def build_parser() -> argparse.ArgumentParser:
    """The command line (module docstring)."""
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run", help="run folder of hoop-launch, bag directory or .mcap file")
    parser.add_argument("--compare", help="another run, drawn on the same axes")
    parser.add_argument("--out", type=Path, help="output folder (default <run>/report)")
    parser.add_argument("--render-3d", nargs="?", const="", metavar="PNG",
                        help="also render the run in 3D (default <out>/run_3d.png)")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of hoop-report; returns the exit status."""
    args = build_parser().parse_args(argv)
    try:
        sources = [RunSource.locate(p) for p in (args.run, args.compare) if p is not None]
        if len(sources) == 2 and sources[0].label == sources[1].label:
            sources[1].label += " (compare)"
        run_path = Path(args.run)
        out = args.out or (run_path if run_path.is_dir() else run_path.parent) / "report"
        data = write_report(sources, out)
        if args.render_3d is not None:
            picture = render_3d(sources[0].bag, Path(args.render_3d) if args.render_3d
                                else out / "run_3d.png")
            print(f"3D picture: {picture}")
    except (BagError, ReportError) as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return EXIT_ERROR
    print(f"report: {out / 'report.md'} ({len(data['figures'])} figures)")
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
