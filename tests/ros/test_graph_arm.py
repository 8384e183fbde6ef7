"""The graph on TALOS's arm (plant talos_arm, issue #5), lockstep: 3 s runs of the
default arm scenario shared by the tests, one with the hoop estimator on truth samples
and one on the camera (the default: hoop_vision_emu's frames, the camera estimator
handed the orbit's hoop state at the start), and a short run with a pole too heavy for
the unconstrained shaping (the QP shaping keeps the arm inside its limits, counted). The
arm graph equals the offline arm loop (run_arm_closed_loop: the same torque plant and
shaping, split over hoop_sim and hoop_control) bit for bit on truth samples, and follows
it on the camera. From a launch state (SPEC §8, `--init`, with the capture strategy,
issue #14): 1 s runs, equal to the offline loop bit for bit on truth samples (the torque
QP active on most ticks: ProxQP's portable build, `hoop_core.proxqp`, gives the same bits in
every process), and on the camera from a cold start
(nothing handed over, the pole held until the estimate is good) as the offline loop;
hoop-report shows the capture (verdict, figure)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hoop_graph.msg_conv import stamp_ns, wrench_array

from hoop_bringup.bag.reader import bag_info, iter_messages
from hoop_bringup.report import RunSource, write_report
from hoop_bringup.run_data import GraphRun
from hoop_core.arm.arm_mode import ArmSetup
from hoop_core.arm.closed_loop import run_arm_closed_loop
from hoop_core.arm.feasibility import ARM_SCENARIOS, DEFAULT_ARM_SCENARIO
from hoop_core.arm.offline import arm_start
from hoop_core.report.capture import capture_verdict
from hoop_sim.markers import ARM_ID

DURATION = 3.0
SCENARIO = ARM_SCENARIOS[DEFAULT_ARM_SCENARIO]
N_TICKS = round(DURATION / SCENARIO.control_period) + 1
# A launch state of SPEC §8's L (gamma_dot 1.127 gamma_dot_d), the pole at rest in its
# nominal pose; the main job's (docs/capture.md)
LAUNCH = {"psi": -0.018, "z_o": 0.29, "theta": 0.1, "phi": -0.037, "gamma_dot": 1.18,
          "psi_dot": 0.41}
LAUNCH_ARGS = ("--plant", "talos_arm", "--duration", "1", "--capture", "on", "--init",
               *(f"{name}={value}" for name, value in LAUNCH.items()))
LAUNCH_DURATION = 1.0
pytestmark = pytest.mark.slow


def launch_offline(**options):
    """The offline arm loop from LAUNCH with the capture strategy, LAUNCH_DURATION."""
    config = SCENARIO.controller_config()  # the arm's capture strategy (ARM_CAPTURE)
    return run_arm_closed_loop(SCENARIO, LAUNCH_DURATION,
                               start=arm_start(ArmSetup(SCENARIO), LAUNCH),
                               controller_config=config, **options)


@pytest.fixture(scope="module")
def arm_launch(tmp_path_factory, launch):
    result = launch(tmp_path_factory.mktemp("arm") / "run", "--plant", "talos_arm",
                    "--estimator", "truth_samples", "--duration", str(DURATION))
    assert result.returncode == 0, result.stdout + result.stderr
    return result


def read_run(result) -> GraphRun:
    source = RunSource.locate(result.out)
    sim = source.settings["hoop_sim"]
    return GraphRun.read(source.bag, sim.model, sim.control_period, arm=sim.arm)


@pytest.fixture(scope="module")
def graph_run(arm_launch) -> GraphRun:
    return read_run(arm_launch)


@pytest.fixture(scope="module")
def camera_launch(tmp_path_factory, launch):
    result = launch(tmp_path_factory.mktemp("arm_camera") / "run", "--plant", "talos_arm",
                    "--duration", str(DURATION))
    assert result.returncode == 0, result.stdout + result.stderr
    return result


@pytest.fixture(scope="module")
def launch_state_launch(tmp_path_factory, launch):
    result = launch(tmp_path_factory.mktemp("arm_launch") / "run", *LAUNCH_ARGS,
                    "--estimator", "truth_samples")
    assert result.returncode == 0, result.stdout + result.stderr
    return result


@pytest.mark.parametrize("start", ["orbit", "launch state"])
def test_arm_graph_equals_the_offline_arm_loop(start, request):
    """Bit for bit from the steady orbit (3 s) and from a launch state with the capture
    strategy (1 s: hoop_sim's start is hoop-offline --init's, `arm_start`; the torque QP's
    bounds active on most ticks)."""
    if start == "orbit":
        graph_run = request.getfixturevalue("graph_run")
        offline, n_ticks = run_arm_closed_loop(SCENARIO, DURATION), N_TICKS
    else:
        graph_run = read_run(request.getfixturevalue("launch_state_launch"))
        offline = launch_offline()
        n_ticks = round(LAUNCH_DURATION / SCENARIO.control_period) + 1
        # the pole at rest in its nominal pose (forward kinematics of the IK's posture)
        assert np.abs(offline.run.q[0, 5:]).max() < 1e-12
        assert np.abs(offline.run.nu[0, 2:]).max() < 1e-12
        assert sum(offline.bound_steps.values()) > 50  # the QP at its bounds: not trivial

    def same(graph: np.ndarray, reference: np.ndarray, name: str) -> None:
        assert np.array_equal(graph, reference), name

    run, log = graph_run.trajectory, graph_run.arm.log
    assert run.t.size == offline.run.t.size == n_ticks
    assert np.array_equal(run.t, offline.run.t)
    for name in ("q", "nu", "u"):
        same(getattr(run, name), getattr(offline.run, name), name)
    same(log.q, offline.log.q, "q")
    for name in ("v", "tau", "wrist_wrench"):
        same(getattr(log, name), getattr(offline.log, name), name)
    np.testing.assert_allclose(log.t, offline.log.t, rtol=0, atol=1e-12)


def check_objectives_and_limits(result, graph_run: GraphRun) -> None:
    """What 3 s on the orbit can show of the hoop objectives, the pole's motion, the arm
    inside every limit without saturation, and the summary's arm figures."""
    run, arm_run = graph_run.trajectory, graph_run.arm
    arm, log = arm_run.arm, arm_run.log
    assert np.abs(run.q[:, 2] - SCENARIO.z_od).max() < 2e-3
    assert np.abs(run.nu[:, 0] - SCENARIO.gamma_dot_d).max() < 5e-3
    assert np.abs(run.q[:, 1]).max() < 5e-3 and np.abs(run.q[:, 4]).max() < 5e-3
    p = SCENARIO.params
    theta_dot = p.l_h * np.cos(run.q[:, 4]) / p.r_p * run.nu[:, 0]
    assert theta_dot.min() > 2.0 * p.min_contact_theta_dot
    assert np.abs(run.q[:, 5:7]).max() < 0.04 and np.abs(run.q[:, 7:]).max() < 0.08
    assert np.all((log.q > arm.lower) & (log.q < arm.upper))
    assert np.all(np.abs(log.v) < arm.velocity_limit)
    assert np.all(np.abs(log.tau) <= arm.effort_limit)
    assert np.abs(run.extra["arm_residual_z"]).max() < 1e-4
    assert np.abs(run.extra["arm_residual_alpha3"]).max() < 5e-3
    assert run.extra["contact_normal"].min() > 1.0  # the coupled plant's
    summary = result.summary
    assert summary["stop_reason"] == "completed"
    assert summary["contact_normal_min"] == pytest.approx(run.extra["contact_normal"].min())
    arm_summary = summary["arm"]
    usage = arm_run.usage()
    assert set(arm_summary["joints"]) == set(arm.joint_names)
    for j, name in enumerate(arm.joint_names):
        figures = arm_summary["joints"][name]
        assert figures["effort_ratio"] == pytest.approx(usage.effort_ratio[j])
        assert figures["velocity_ratio"] == pytest.approx(usage.velocity_ratio[j])
        assert figures["limit_margin"] == pytest.approx(usage.limit_margin[j])
        assert figures["saturated_periods"] == 0
    assert 0.5 < arm_summary["peak_effort_ratio"] < 1.0
    assert 0.5 < arm_summary["peak_velocity_ratio"] < 1.0
    assert arm_summary["saturated_periods"] == 0 and arm_summary["sim_saturated_steps"] == 0
    nominal = arm_summary["manipulability_nominal"]
    assert 0.9 * nominal < arm_summary["manipulability_min"] < nominal
    assert arm_summary["periods"] == N_TICKS - 1


def test_hoop_objectives_and_the_arm_inside_its_limits(arm_launch, graph_run):
    check_objectives_and_limits(arm_launch, graph_run)


def test_arm_on_the_camera_follows_the_offline_loop_inside_its_limits(camera_launch):
    """The default graph on the arm: the camera estimator starts from the orbit's hoop
    state handed over (no u = 0 hold, which would throw the arm off its orbit), then
    fuses every frame; the graph follows the offline arm loop on the camera (the same
    seed; only the pose messages' quaternions differ), meets what 3 s show of the
    objectives, stays inside every joint limit without saturation."""
    graph_run = read_run(camera_launch)
    offline = run_arm_closed_loop(SCENARIO, DURATION, estimator="camera", seed=0)
    run = graph_run.trajectory
    assert offline.run.stop_reason == "completed" and run.t.size == offline.run.t.size
    assert np.abs(run.q - offline.run.q).max() < 1e-6
    assert np.abs(run.u - offline.run.u).max() < 1e-3 * np.abs(offline.run.u).max()
    assert np.abs(graph_run.arm.log.tau - offline.log.tau).max() < 1e-3
    assert (run.u[0] != 0.0).all()  # an estimate from the first tick: no hold
    check_objectives_and_limits(camera_launch, graph_run)
    summary = camera_launch.summary
    assert summary["estimator"] == "camera"
    est = summary["estimation"]
    assert est["first_estimate_time"] == 0.0 and est["pairs"] == N_TICKS
    bounds = {"gamma": 2e-4, "psi": 1e-3, "z_o": 1e-4, "theta": 3e-3, "phi": 2e-4,
              "gamma_rate": 2e-3, "psi_rate": 2e-2}  # rad, m, rad/s (the whole 3 s)
    for name, bound in bounds.items():
        assert 0.0 < est[f"{name}_tail_rms"] < bound, name
    control = graph_run.status["hoop_control"]
    assert control.level == 0 and control.number("hold_ticks") == 0
    assert control.number("frames_missing") == 0
    # The filter's process noise is tuned on the ideal pole (issue #18, docs/vision.md): on
    # the arm a few frames of the 150 are gated as outliers (6 measured); not more.
    gated, fused = control.number("frames_gated"), control.number("frames_fused")
    assert gated <= 0.1 * fused
    assert fused + gated >= DURATION / SCENARIO.vision_period - 2  # every frame judged


def test_bag_has_the_arm_topics_at_every_tick(arm_launch):
    info = {t["name"]: t["count"] for t in bag_info(arm_launch.bag)["topics"]}
    for topic in ("/pole/joint_states", "/pole/wrist_wrench", "/arm/effort_cmd",
                  "/pole/effort_cmd", "/hoop/contact_state_truth", "/pole/pose_truth"):
        assert info[topic] == N_TICKS, topic
    stamps, joints = [], None
    for item in iter_messages(arm_launch.bag, ["/pole/wrist_wrench", "/arm/effort_cmd",
                                               "/hoop/markers"]):
        msg = item.message
        if item.topic == "/pole/wrist_wrench":
            stamps.append(stamp_ns(msg.header.stamp))
            assert np.linalg.norm(wrench_array(msg, item.topic)[:3]) > 1.0  # the hoop
        elif item.topic == "/arm/effort_cmd":
            joints = list(msg.name)
        else:
            assert {m.id for m in msg.markers} >= {ARM_ID}
    assert np.all(np.diff(stamps) == round(SCENARIO.control_period * 1e9))
    assert joints == [f"arm_left_{i}_joint" for i in range(1, 8)]


def test_diagnostics_report_the_arm(graph_run):
    control, sim = graph_run.status["hoop_control"], graph_run.status["hoop_sim"]
    assert control.level == 0 and sim.level == 0
    assert control.values["arm_scenario"] == SCENARIO.name == sim.values["arm_scenario"]
    assert control.number("arm_ticks") == N_TICKS
    assert control.number("arm_saturated_steps") == 0 == control.number("arm_limit_ticks")
    assert control.number("arm_singular_ticks") == 0
    assert 0.0 < control.number("arm_least_limit_margin") < 0.05  # arm_left_7, SPEC docs
    assert control.values["arm_least_limit_margin_joint"] == "arm_left_7_joint"
    assert sim.values["plant"] == "talos_arm" and sim.number("arm_steps") == N_TICKS - 1


def test_a_heavy_pole_is_held_inside_the_limits_by_the_qp_counted(tmp_path, launch,
                                                                   config_file):
    """A 1 kg pole is beyond the arm: the unconstrained shaping would saturate and the
    wrist leave its velocity limit within a few periods; the QP shaping (the default,
    docs/arm.md §8) keeps every joint inside its limits, its active bounds counted (WARN,
    in the summary), exactly as the offline loop does."""
    config = config_file(tmp_path / "heavy.yaml", {"/**": {"pole_mass": 1.0}})
    result = launch(tmp_path / "run", "--plant", "talos_arm", "--estimator", "truth_samples",
                    "--duration", "1", "--config", str(config))
    assert result.returncode == 0, result.stdout + result.stderr
    summary = result.summary
    offline = run_arm_closed_loop(SCENARIO, 1.0, pole_mass=1.0)
    unconstrained = run_arm_closed_loop(SCENARIO, 1.0, pole_mass=1.0, shaping="unconstrained")
    assert unconstrained.run.stop_reason.startswith("plant: joint limit: arm_left_")
    assert summary["stop_reason"] == offline.run.stop_reason == "completed"
    arm = summary["arm"]
    # hoop_control also computes the command of the run's last tick (never applied): its
    # counts may hold one tick more than the offline loop's
    offline_counts = {**offline.bound_steps, "effort": offline.saturated_steps}
    assert offline_counts["effort"] > 0 and offline_counts["velocity"] > 0
    assert arm["saturated_periods"] - offline.saturated_steps in (0, 1)
    assert set(arm["bound_periods"]) == set(offline_counts)
    assert all(arm["bound_periods"][kind] - count in (0, 1)
               for kind, count in offline_counts.items())
    assert arm["saturation"].startswith("QP shaping: bounds active in effort")
    assert arm["peak_velocity_ratio"] < 1.0 and arm["peak_effort_ratio"] <= 1.0 + 1e-9
    source = RunSource.locate(result.out)
    sim = source.settings["hoop_sim"]
    run = GraphRun.read(source.bag, sim.model, sim.control_period, arm=sim.arm)
    control = run.status["hoop_control"]
    assert control.level == 1 and "arm:" in control.message  # WARN
    peak = float(np.max(np.abs(offline.log.tau_command) / offline.arm.effort_limit))
    assert math.isclose(control.number("arm_peak_effort_ratio"), peak, rel_tol=1e-5)
    assert np.array_equal(run.trajectory.q, offline.run.q)


def test_a_launch_state_run_gets_the_capture_verdict_and_the_report_shows_it(
        launch_state_launch, tmp_path):
    """summary.json's `capture` is SPEC §8's verdict on the graph's run, as hoop-offline's
    on the offline loop (1 s: not captured, the tail bounds say why; the graph also has
    the coupled plant's friction ratio); truth samples: no cold start to wait for.
    hoop-report writes the capture figure and the verdict."""
    summary = launch_state_launch.summary
    offline = launch_offline()
    verdict = capture_verdict(offline.run, LAUNCH_DURATION, SCENARIO.z_od,
                              SCENARIO.gamma_dot_d)
    capture = summary["capture"]
    assert summary["capture_strategy"] is True and summary["stop_reason"] == "completed"
    assert capture["captured"] is False and verdict["captured"] is False
    for key in ("tail_z_o_err_max", "tail_gamma_dot_err_max", "tail_psi_abs_max",
                "tail_phi_abs_max"):
        assert capture[key] == verdict[key], key
    # the same force sampled on either side of each torque step: the graph's under the
    # tick's torques (GraphRun.read), the offline plant's under the period's just ended
    assert capture["contact_normal_min"] == pytest.approx(verdict["contact_normal_min"],
                                                          abs=0.05)
    assert [f for f in capture["capture_failures"] if not f.startswith("friction")] == \
        verdict["capture_failures"]
    assert 0.0 < capture["contact_friction_ratio_max"] < 0.5
    assert capture["cold_start_ticks"] == 0 and capture["law_start_time"] == 0.0
    data = write_report([RunSource.locate(launch_state_launch.out)], tmp_path / "report")
    assert "capture.png" in data["figures"] and (tmp_path / "report" / "capture.png").is_file()
    report = (tmp_path / "report" / "report.md").read_text()
    assert "## Capture (SPEC §8)" in report and ": not captured: tail_z_o_err_max" in report


def test_arm_from_a_launch_state_on_the_camera_cold_start_follows_the_offline_loop(
        tmp_path, launch):
    """The camera estimator handed nothing (hoop-launch sets cold_start for a launch
    state on the arm): the pole is held at its nominal pose until the estimate is good,
    then the law starts at the same tick as offline (run_arm_closed_loop, handover off,
    the same seed), and the graph follows the offline loop inside every joint limit."""
    result = launch(tmp_path / "run", *LAUNCH_ARGS)
    assert result.returncode == 0, result.stdout + result.stderr
    graph_run = read_run(result)
    offline = launch_offline(estimator="camera", handover=False, seed=0)
    run = graph_run.trajectory
    assert offline.run.stop_reason == "completed" and run.t.size == offline.run.t.size
    assert np.abs(run.q - offline.run.q).max() < 1e-6
    assert np.abs(run.u - offline.run.u).max() < 1e-3 * np.abs(offline.run.u).max()
    law = np.isfinite(offline.run.extra["xi"]).all(axis=1)
    first = int(np.argmax(law))
    assert first >= 6  # two frames at least: the second is due at 0.03 s
    capture = result.summary["capture"]
    assert capture["law_start_time"] == pytest.approx(offline.run.t[first], abs=1e-12)
    assert capture["cold_start_ticks"] == first
    assert np.abs(run.q[:first + 1, 5:7]).max() < 1e-3  # held: x, y [m]
    assert np.abs(run.q[:first + 1, 7:]).max() < 5e-3  # alpha1, alpha2 [rad]
    arm = result.summary["arm"]
    assert arm["peak_velocity_ratio"] < 1.0 and arm["peak_effort_ratio"] <= 1.0 + 1e-9
    control = graph_run.status["hoop_control"]
    assert control.number("hold_ticks") == 0  # never u = 0
    assert result.summary["estimator"] == "camera"
