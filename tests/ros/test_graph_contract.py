"""The graph contract (hoop_graph.contract) lists every topic it names with its type,
the config files hold a valid value of every parameter, and hoop-launch's merged
parameters pass the nodes' checks."""

from __future__ import annotations

import argparse
import functools

import numpy as np
import pytest
import yaml
from hoop_graph import contract
from hoop_graph.params import COMMON_SPECS, check_config, config_file, default_config_files

from hoop_bringup import launch
from hoop_control import control_node
from hoop_sim import sim_node
from hoop_vision_emu import vision_node


def test_every_named_topic_has_its_type_and_the_recorder_matches_the_publishers():
    names = {getattr(contract, n) for n in dir(contract) if n.isupper()
             and isinstance(getattr(contract, n), str) and getattr(contract, n).startswith("/")}
    assert names == set(contract.TOPICS)
    assert all(t.count("/msg/") == 1 for t in contract.TOPICS.values())
    assert contract.GRAPH_QOS.reliability == contract.RECORDER_QOS.reliability


def test_config_files_set_every_parameter_of_each_node():
    graph_yaml = yaml.safe_load(config_file("hoop_graph", "graph.yaml").read_text())
    assert graph_yaml["/**"]["ros__parameters"]["use_sim_time"] is True
    for package, module, settings in (
            ("hoop_sim", sim_node, sim_node.SimSettings),
            ("hoop_control", control_node, control_node.ControlSettings),
            ("hoop_vision_emu", vision_node, vision_node.VisionSettings)):
        values = {}
        for path in default_config_files(package):
            for block in yaml.safe_load(path.read_text()).values():
                values.update(block["ros__parameters"])
        checked = check_config([*COMMON_SPECS, *module.SPECS], values)
        if settings is not None:
            settings.from_params(checked)


def test_launcher_merges_files_and_options(tmp_path):
    config = tmp_path / "c.yaml"
    config.write_text(yaml.safe_dump({
        "/**": {"ros__parameters": {"control_period": 0.01, "vision_period": 0.04}},
        "hoop_sim": {"ros__parameters": {"initial_state": "psi=0.1"}}}))
    args = argparse.Namespace(config=config, mode="realtime", real_time_factor=2, duration=4,
                              plant=None, arm_scenario=None, physics="mujoco",
                              init=["z_o=0.1"], seed=3,
                              estimator="truth_samples", capture=None)
    params = launch.merged_parameters(config)
    launch.apply_options(params, args, tmp_path / "bag")
    settings = launch.check_parameters(params)
    sim = params["hoop_sim"]
    assert sim["control_period"] == 0.01 and sim["mode"] == "realtime"
    assert sim["real_time_factor"] == 2.0 and isinstance(sim["real_time_factor"], float)
    assert sim["initial_state"] == "psi=0.1 z_o=0.1"
    assert sim["physics"] == "mujoco" and settings["hoop_sim"].physics == "mujoco"
    assert settings["hoop_sim"].n_ticks == 400
    assert settings["hoop_sim"].q0[1] == 0.1 and settings["hoop_sim"].q0[2] == 0.1
    assert params["hoop_vision_emu"]["seed"] == 3
    assert settings["hoop_control"].estimator == "truth_samples"
    assert params["hoop_control"]["vision_latency"] == params["hoop_vision_emu"]["vision_latency"]
    assert params["hoop_control"]["vision_period"] == 0.04
    assert set(params["hoop_recorder"]) == {"use_sim_time", "output"}
    assert "mode" not in params["hoop_vision_emu"]  # kept only where declared


def arm_settings(tmp_path, **options):
    """(merged parameters, checked settings per node) of hoop-launch --plant talos_arm with
    its other options (argparse names) given or at their defaults."""
    values = dict(config=None, mode=None, real_time_factor=None, duration=None,
                  plant="talos_arm", arm_scenario=None, physics=None, init=[], seed=None,
                  estimator=None, capture=None)
    values.update(options)
    params = launch.merged_parameters(None)
    launch.apply_options(params, argparse.Namespace(**values), tmp_path / "bag")
    return params, launch.check_parameters(params)


def test_arm_plant_takes_the_scenario_everywhere(tmp_path):
    """--plant talos_arm: both nodes run the arm scenario (its control rate for the whole
    graph, its hoop, spin and targets for the controller); bad combinations are refused
    naming the parameter."""
    from hoop_core.arm.feasibility import ARM_CAPTURE, ARM_SCENARIOS

    settings_for = functools.partial(arm_settings, tmp_path)

    params, settings = settings_for(arm_scenario="spin2_lh045_400hz")
    scenario = ARM_SCENARIOS["spin2_lh045_400hz"]
    for node in ("hoop_sim", "hoop_control"):
        assert params[node]["control_period"] == scenario.control_period == 0.0025
    sim, control = settings["hoop_sim"], settings["hoop_control"]
    assert sim.arm.setup.scenario is scenario and control.arm.scenario is scenario
    assert sim.model.params.l_h == 0.45 == control.model.params.l_h
    assert sim.q0 is None  # the steady orbit, computed by the node
    assert sim.plant_dt == scenario.timing.plant_dt == 1e-3  # the offline arm loop's
    assert sim.plant_method.name == scenario.timing.plant_method == "rk4"
    assert control.config.backstepping.gamma_dot_d == pytest.approx(scenario.gamma_dot_d)
    assert params["hoop_sim"]["plant"] == params["hoop_control"]["plant"] == "talos_arm"
    with pytest.raises(launch.LaunchError, match="parameter 'physics'"):
        settings_for(physics="mujoco")
    # the orbit: nothing to cold-start; the working law with the arm's capture strategy (on the
    # orbit it is the law torque for torque, test_capture.py)
    assert control.cold_start is None and control.config.capture == ARM_CAPTURE


def test_arm_plant_from_a_launch_state_with_the_capture_strategy(tmp_path):
    """--plant talos_arm --init: hoop_sim starts from the launch state of hoop-offline
    --plant talos_arm --init (`arm_start`, the same function), hoop_control cold (no
    orbit to hand over); --capture on gives it the capture strategy; a bad name is
    refused naming initial_state."""
    from hoop_core.arm.arm_mode import ArmSetup
    from hoop_core.arm.feasibility import ARM_CAPTURE
    from hoop_core.arm.offline import arm_start

    settings_for = functools.partial(arm_settings, tmp_path)

    init = ["z_o=0.29", "psi=-0.018", "gamma_dot=1.18"]
    params, settings = settings_for(init=init, capture="on")
    sim, control = settings["hoop_sim"], settings["hoop_control"]
    q0, nu0 = arm_start(ArmSetup.named("spin1.5_lh045"),
                        {"z_o": 0.29, "psi": -0.018, "gamma_dot": 1.18})
    assert np.array_equal(sim.q0, q0) and np.array_equal(sim.nu0, nu0)
    assert (sim.q0[5:] == 0.0).all() and (sim.nu0[2:] == 0.0).all()  # the pole at rest
    assert params["hoop_control"]["cold_start"] is True and control.cold_start is not None
    assert control.config.capture == ARM_CAPTURE
    _, settings = settings_for(init=init, capture="off")
    assert settings["hoop_control"].config.capture is None
    _, settings = settings_for(init=init)  # the arm's working law: on by default
    assert settings["hoop_control"].config.capture == ARM_CAPTURE
    with pytest.raises(launch.LaunchError, match="parameter 'initial_state'"):
        settings_for(init=["height=0.1"])
    with pytest.raises(launch.LaunchError, match="parameter 'initial_state'.*upper end"):
        settings_for(init=["z_o=0.5"])
