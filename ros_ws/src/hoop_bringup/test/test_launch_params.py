"""hoop-launch's params file: node blocks that rcl matches in the graph's namespace."""

from __future__ import annotations

import yaml

from hoop_bringup.launch import read_params_file, write_params


def test_params_file_blocks_match_any_namespace_and_read_back(tmp_path):
    path = tmp_path / "params.yaml"
    write_params(path, {"hoop_sim": {"mode": "realtime", "duration": 15.0},
                        "hoop_control": {"mode": "realtime"}})
    blocks = yaml.safe_load(path.read_text())
    # a plain `hoop_sim:` block would match /hoop_sim only, not /hoop_<pid>/hoop_sim
    assert set(blocks) == {"/**/hoop_sim", "/**/hoop_control"}
    assert blocks["/**/hoop_sim"]["ros__parameters"]["mode"] == "realtime"
    read = read_params_file(path)
    assert read["hoop_sim"] == {"mode": "realtime", "duration": 15.0}
    (tmp_path / "ns.yaml").write_text(yaml.safe_dump(
        {"/hoop_12/hoop_sim": {"ros__parameters": {"mode": "lockstep"}},
         "/**": {"ros__parameters": {"use_sim_time": True}}}))
    read = read_params_file(tmp_path / "ns.yaml")
    assert read == {"hoop_sim": {"mode": "lockstep"}, "/**": {"use_sim_time": True}}
