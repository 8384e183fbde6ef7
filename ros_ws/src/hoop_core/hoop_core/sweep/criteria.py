"""The criteria a sweep judges its trials by (`criteria:` of the spec, SPEC §9).

- `capture`: SPEC §8's verdict (`hoop_core.report.capture.capture_verdict`);
- `vision`: the hoop objectives of the camera study (SPEC §7.5, docs/vision.md): the run
  completed; over the last 10 s (`report.metrics.TAIL_ERRORS`) |gamma_dot - gamma_dot_d|
  <= 0.01 rad/s, |z_o - z_od| <= 2 mm, |psi|, |phi| <= 0.005 rad; theta_dot above
  sqrt(g0 / l_h) throughout (`failures` of the run's `summarize` metrics).
"""

from __future__ import annotations

from hoop_core.integrate import COMPLETED

CRITERIA = ("capture", "vision")
# summary key: (bound, description) of the hoop objectives (over the last 10 s).
OBJECTIVES = {
    "gamma_dot_err_max": (0.01, "|gamma_dot - gamma_dot_d| <= 0.01 rad/s"),
    "z_o_err_max": (0.002, "|z_o - z_od| <= 2 mm"),
    "psi_abs_max": (0.005, "|psi| <= 0.005 rad"),
    "phi_abs_max": (0.005, "|phi| <= 0.005 rad"),
}


def failures(summary: dict) -> list[str]:
    """The hoop objectives the run's summary (`report.metrics.summarize`) fails (empty:
    it meets them all)."""
    if summary["stop_reason"] != COMPLETED:
        return [f"stopped: {summary['stop_reason']}"]
    failed = [f"{text} (got {summary[key]:.3g})" for key, (bound, text) in OBJECTIVES.items()
              if not summary[key] <= bound]
    if not summary["theta_dot_min"] > summary["theta_dot_contact_min"]:
        failed.append(f"theta_dot > sqrt(g0/l_h) = {summary['theta_dot_contact_min']:.3g} "
                      f"(min {summary['theta_dot_min']:.3g})")
    return failed
