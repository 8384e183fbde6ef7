"""The graph contract held in two places agrees (hoop_control.msg_conv for the nodes,
hoop_bringup.graph for the recorder), the config files hold a valid value of every
parameter, and hoop-launch's merged parameters pass the nodes' checks."""

from __future__ import annotations

import argparse

import yaml

from hoop_bringup import graph, launch
from hoop_control import control_node, msg_conv
from hoop_control.node_support import (
    COMMON_SPECS,
    check_config,
    config_file,
    default_config_files,
)
from hoop_sim import sim_node
from hoop_vision_emu import vision_node


def test_topic_names_and_qos_agree_with_the_recorder():
    names = {getattr(msg_conv, n) for n in dir(msg_conv) if n.isupper()
             and isinstance(getattr(msg_conv, n), str) and getattr(msg_conv, n).startswith("/")}
    assert names <= set(graph.TOPICS)
    assert msg_conv.GRAPH_QOS == graph.PUBLISHER_QOS
    assert msg_conv.GRAPH_QOS.reliability == graph.RECORDER_QOS.reliability


def test_config_files_set_every_parameter_of_each_node():
    graph_yaml = yaml.safe_load(config_file("hoop_control", "graph.yaml").read_text())
    assert graph_yaml["/**"]["ros__parameters"]["use_sim_time"] is True
    for package, module, settings in (
            ("hoop_sim", sim_node, sim_node.SimSettings),
            ("hoop_control", control_node, control_node.ControlSettings),
            ("hoop_vision_emu", vision_node, None)):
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
                              plant=None, physics="mujoco", init=["z_o=0.1"], seed=3)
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
    assert params["hoop_control"]["vision_period"] == 0.04
    assert set(params["hoop_recorder"]) == {"use_sim_time", "output"}
    assert "mode" not in params["hoop_vision_emu"]  # kept only where declared
