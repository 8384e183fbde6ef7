"""The whole graph in lockstep on the paper's scenario (one 10 s run shared by the tests)
with the truth-sample estimator (set explicitly: the default is the camera, tested in
test_graph_camera.py): it reproduces hoop_core's offline loop tick for tick, converges as
the offline run does, records every topic at its rate, and reports on /diagnostics."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hoop_graph.contract import TOPICS
from hoop_graph.msg_conv import stamp_ns

from hoop_bringup.bag.reader import bag_info, iter_messages
from hoop_bringup.run_data import GraphRun
from hoop_core.closed_loop import LoopTiming, run_closed_loop
from hoop_core.report.metrics import jsonable, summarize
from hoop_core.scenario import initial_state

DURATION = 10.0
T = 0.005
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def lockstep(tmp_path_factory, launch):
    result = launch(tmp_path_factory.mktemp("lockstep") / "run", "--duration",
                        str(DURATION), "--mode", "lockstep", "--estimator", "truth_samples")
    assert result.returncode == 0, result.stdout + result.stderr
    return result


@pytest.fixture(scope="module")
def offline(paper_reference):
    model, make_controller = paper_reference
    return run_closed_loop(model, make_controller(), *initial_state(model), DURATION,
                           LoopTiming())


@pytest.fixture(scope="module")
def graph_run(lockstep, paper_reference):
    return GraphRun.read(lockstep.bag, paper_reference[0], T)


def test_lockstep_equals_the_offline_loop_at_every_tick(graph_run, offline):
    run = graph_run.trajectory
    assert run.t.size == offline.t.size == round(DURATION / T) + 1
    for name in ("t", "q", "nu", "u"):
        got, want = getattr(run, name), getattr(offline, name)
        assert np.abs(got - want).max() <= 1e-9, name
        assert np.array_equal(got, want), f"{name}: not bit-identical"  # CDR keeps float64


def test_convergence_trend_and_summary_as_offline(lockstep, graph_run, offline, paper_reference):
    model = paper_reference[0]
    run = graph_run.trajectory
    t, z_o, gamma_dot = run.t, run.q[:, 2], run.nu[:, 0]
    first, last = t < 1.0, t > DURATION - 1.0
    assert z_o[last].mean() > z_o[first].mean() + 0.12  # climbing to z_od = 0.3 m
    gamma_dot_d = 4.0 * math.pi * model.params.r_p / model.params.l_h
    assert np.abs(gamma_dot[last] - gamma_dot_d).max() < 0.05
    theta_dot = model.params.l_h * np.cos(run.q[:, 4]) / model.params.r_p * gamma_dot
    assert theta_dot.min() > 1.5 * model.params.min_contact_theta_dot
    assert np.abs(run.q[:, 5:]).max() < 1.0  # pole coordinates bounded

    summary = lockstep.summary
    reference = jsonable(summarize(offline, model.params, "xy_rxry", gamma_dot_d, 0.3, 1.0))
    assert set(reference) <= set(summary)
    for key, value in reference.items():
        if key != "realtime_factor":
            assert summary[key] == value, key
    assert summary["stop_reason"] == "completed"
    assert summary["realtime_factor"] > 0.0
    assert summary["mode"] == "lockstep"


def test_every_topic_recorded_at_its_rate(lockstep):
    info = {t["name"]: t for t in bag_info(lockstep.bag)["topics"]}
    assert set(TOPICS) <= set(info)
    n_ticks = round(DURATION / T) + 1
    rates = {"/pole/joint_states": 200.0, "/hoop/contact_state_truth": 200.0,
             "/hoop/pose_truth": 200.0, "/pole/pose_truth": 200.0, "/pole/effort_cmd": 200.0,
             "/hoop/contact_state": 200.0,
             "/hoop/pose_estimate": 50.0, "/hoop/markers": 50.0}
    stamps: dict[str, list[int]] = {topic: [] for topic in rates}
    clock = []
    for item in iter_messages(lockstep.bag, [*rates, "/clock"]):
        if item.topic == "/clock":
            clock.append(stamp_ns(item.message.clock))
        elif item.topic == "/hoop/markers":
            stamps[item.topic].append(stamp_ns(item.message.markers[0].header.stamp))
        else:
            stamps[item.topic].append(stamp_ns(item.message.header.stamp))
    stamps["/clock"] = clock
    rates["/clock"] = 200.0
    for topic, rate in rates.items():
        s = np.array(stamps[topic])
        assert np.all(np.diff(s) > 0), f"{topic}: stamps not increasing"
        measured = (s.size - 1) / ((s[-1] - s[0]) * 1e-9)
        assert abs(measured - rate) <= 0.01 * rate, f"{topic}: {measured} Hz"
        expected = n_ticks if rate == 200.0 else (n_ticks - 1) // 4 + 1
        if topic == "/hoop/pose_estimate":  # the last frame is due 10 ms after the end
            expected -= 1
        if topic == "/hoop/markers":  # on k = 2 mod 4: half a period after the frames
            expected = (n_ticks - 1 - 2) // 4 + 1
        assert s.size == expected, topic
    for topic in ("/pole/wrist_wrench", "/arm/effort_cmd"):  # arm mode only
        assert info[topic]["count"] == 0


def test_diagnostics_from_every_node(graph_run):
    status = graph_run.status
    assert {"hoop_sim", "hoop_control", "hoop_vision_emu"} <= set(status)
    sim = status["hoop_sim"]
    assert sim.values["stop_reason"] == "completed"
    assert sim.number("theta_dot_margin") > 0.0 and sim.number("contact_normal") > 0.0
    assert sim.number("theta_dot_contact_min") == pytest.approx(math.sqrt(9.81 / 0.3))
    assert sim.number("real_time_factor_mean") > 0.0
    control = status["hoop_control"]
    assert control.level == 0 and control.number("commands") == round(DURATION / T) + 1
    assert {"xi_norm", "eta_norm", "estimate_age", "step_time_ms_mean"} & set(control.values)
    vision = status["hoop_vision_emu"]
    assert vision.number("frames") == round(DURATION / 0.02) + 1
    assert vision.number("published") == round(DURATION / 0.02)  # the last one not due yet
    assert vision.number("pnp_failures") == 0 and vision.number("dropped") == 0
