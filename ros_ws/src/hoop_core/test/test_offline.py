"""`hoop-offline` on the paper's scenario: the acceptance criteria of the reproduction."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from hoop_core import Params
from hoop_core.offline import main
from hoop_core.plant import PLANT_DT
from hoop_core.timeseries import load_timeseries

SUMMARY_KEYS = {
    "gamma_dot_err_max", "z_o_err_max", "psi_abs_max", "phi_abs_max", "theta_dot_min",
    "pole_xy_abs_max", "pole_alpha_abs_max", "pole_drift_rate", "pole_xy_amplitude",
    "pole_alpha_amplitude", "pole_amplitude_growth", "stop_reason", "realtime_factor",
}
FIGURES = ["fig2_contact_coordinates.png", "fig3_psi_phi.png", "fig4_theta_dot.png",
           "fig5_pole_xyz.png", "fig6_pole_angles.png", "fig7_inputs.png"]


def _run(tmp_path_factory: pytest.TempPathFactory, name: str, *args: str) -> Path:
    out = tmp_path_factory.mktemp(name)
    assert main(["--quiet", "--out", str(out), *args]) == 0
    return out


@pytest.fixture(scope="module")
def default_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _run(tmp_path_factory, "default", "--duration", "30")


def test_default_controller_meets_the_paper_objectives(default_run: Path) -> None:
    s = json.loads((default_run / "summary.json").read_text())
    assert SUMMARY_KEYS <= s.keys()
    assert s["stop_reason"] == "completed"
    assert s["gamma_dot_err_max"] <= 0.01
    assert s["z_o_err_max"] <= 0.002
    assert s["psi_abs_max"] <= 0.005 and s["phi_abs_max"] <= 0.005
    assert s["theta_dot_min"] > s["theta_dot_contact_min"]
    assert s["pole_amplitude_growth"] <= 1.05
    assert abs(s["pole_drift_rate"]) < 1e-3
    assert s["pole_xy_abs_max"] <= 1.0 and s["pole_alpha_abs_max"] <= 1.0
    # SPEC §7.3: the pole wobbles at the orbit frequency, bounded and not growing.
    assert 0.05 < s["pole_xy_amplitude"] < 0.3
    assert 0.1 < s["pole_alpha_amplitude"] < 0.4


def test_run_folder_holds_figures_and_a_readable_time_series(default_run: Path) -> None:
    for name in FIGURES:
        assert (default_run / name).stat().st_size > 10_000
    run, pole_dofs = load_timeseries(default_run / "timeseries.npz")
    assert pole_dofs == "xy_rxry"
    assert run.q.shape == (6001, 9) and run.u.shape == (6001, 4)
    np.testing.assert_allclose(np.diff(run.t), 0.005, atol=1e-12)
    config = json.loads((default_run / "config.json").read_text())
    assert config["timing"]["plant_dt"] == PLANT_DT


def test_paper_variant_fails_and_says_why(tmp_path_factory: pytest.TempPathFactory) -> None:
    """SPEC §7.1: psi reaches pi/2 at about 0.08 s with the law as printed."""
    out = _run(tmp_path_factory, "paper", "--controller", "paper", "--duration", "2",
               "--no-figures")
    s = json.loads((out / "summary.json").read_text())
    assert "backstepping law left its domain" in s["stop_reason"]
    assert s["duration"] < 0.2


def test_without_null_space_the_pole_diverges(tmp_path_factory: pytest.TempPathFactory) -> None:
    out = _run(tmp_path_factory, "nonull", "--no-nullspace", "--duration", "3",
               "--no-figures")
    s = json.loads((out / "summary.json").read_text())
    assert s["nullspace"] is False
    assert s["stop_reason"] != "completed" or s["pole_xy_abs_max"] > 5.0
    # The divergence is exponential (SPEC §7.3), so the instant and state at which the run
    # stops depend on the plant's integration (RK4: 1.70 s at 0.5 ms, 1.97 s at 1 ms,
    # 2.44 s at 5/3 ms, past 3 s at 0.25 ms; Dormand-Prince at 5 ms: 1.38 s): compare the
    # pole's excursion over the run with its size over the first 0.1 s (0.15), and with
    # the bounds the working controller keeps (|x|, |y| <= 1 m, |alpha| <= 1 rad).
    run, _ = load_timeseries(out / "timeseries.npz")
    early = np.abs(run.q[run.t < 0.1, 5:]).max()
    assert np.abs(run.q[:, 5:]).max() > 10 * early
    assert np.abs(run.q[:, 5:7]).max() > 1.0 and np.abs(run.q[:, 7:]).max() > 1.0


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--init", "bogus=1"], "unknown initial-state name 'bogus'"),
        (["--init", "theta_dot=1"], "follows from the rolling constraints"),
        (["--init", "psi"], "expected NAME=VALUE"),
        (["--duration", "-1"], "--duration must be positive"),
        (["--plant-dt", "0.01"], "plant_dt"),
        (["--vision-period", "0.013"], "whole multiple"),
        (["--init", "z_o=0.5"], "left the pole"),
    ],
)
def test_bad_arguments_exit_2_with_a_clear_message(
    args: list[str], message: str, capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    assert main(["--quiet", "--out", str(tmp_path), *args]) == 2
    assert message in capsys.readouterr().err


def test_summary_of_an_empty_run_is_nan_not_an_error():
    """A run interrupted before its first tick (Ctrl-C during start-up) still gets a
    summary: every metric NaN, the stop reason kept."""
    from hoop_core.integrate import Trajectory
    from hoop_core.report.metrics import summarize

    empty = Trajectory(t=np.zeros(0), q=np.zeros((0, 9)), nu=np.zeros((0, 6)),
                       u=np.zeros((0, 4)), stop_reason="interrupted at t = 0.000 s")
    summary = summarize(empty, Params.paper(), "xy_rxry", 4.0, 0.3, math.nan)
    assert summary["stop_reason"] == "interrupted at t = 0.000 s"
    for key in ("gamma_dot_err_max", "theta_dot_min", "pole_xy_abs_max", "pole_alpha_abs_max"):
        assert math.isnan(summary[key]), key
