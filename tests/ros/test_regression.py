"""hoop-regression on camera and arm runs (two short lockstep runs of this module; the
truth-samples replay is tested in test_replay_report.py): the default graph on the ideal
plant (camera estimator: /pole/joint_states and /hoop/pose_estimate, each frame fed at
the tick it is due) and the main job's graph (TALOS's arm on the camera: also
/pole/wrist_wrench; /pole/effort_cmd and /arm/effort_cmd compared) replay identically; a
changed parameter is detected; configurations it cannot replay are refused (exit 2)."""

from __future__ import annotations

import json

import pytest
import yaml
from geometry_msgs.msg import PoseWithCovarianceStamped
from hoop_graph.contract import (
    ARM_EFFORT_CMD,
    HOOP_CONTACT_STATE_TRUTH,
    HOOP_POSE_ESTIMATE,
    POLE_EFFORT_CMD,
    POLE_JOINT_STATES,
    POLE_WRIST_WRENCH,
)
from hoop_graph.msg_conv import stamp_ns
from hoop_graph.testing import fresh_domain_id
from rclpy.serialization import deserialize_message

from hoop_bringup import regression
from hoop_bringup.bag.reader import bag_info
from hoop_bringup.report import RunSource

DURATION = 1.5
T_NS = 5_000_000  # control period of the paper's scenario and of the default arm scenario
LATENCY_NS = 10_000_000  # vision_latency of graph.yaml
FIRST = 6  # the ideal plant on the camera: the tick of the first estimate (u = 0 before)
N_TICKS = round(DURATION * 1e9 / T_NS) + 1
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def camera_run(tmp_path_factory, launch):
    """The default graph (camera, ideal plant), 1.5 s."""
    result = launch(tmp_path_factory.mktemp("regression_camera") / "run", "--duration",
                    str(DURATION), "--seed", "3")
    assert result.returncode == 0, result.stdout + result.stderr
    return result


@pytest.fixture(scope="module")
def arm_run(tmp_path_factory, launch):
    """The main job's graph (scripts/run_main.sh: TALOS's arm, camera), 1.5 s."""
    result = launch(tmp_path_factory.mktemp("regression_arm") / "run", "--plant", "talos_arm",
                    "--duration", str(DURATION))
    assert result.returncode == 0, result.stdout + result.stderr
    return result


def _regression(run, tmp_path, *args: str) -> tuple[int, dict]:
    """hoop-regression on the run folder: (exit status, its --json result)."""
    out = tmp_path / "regression.json"
    code = regression.main([str(run.out), "--domain-id", str(fresh_domain_id()),
                            "--json", str(out), *args])
    return code, json.loads(out.read_text())


def _check_identical(code: int, result: dict, commands: tuple[str, ...]) -> None:
    assert code == 0 and result["identical"], result
    assert result["ticks_fed"] == N_TICKS and result["stopped"] is None
    assert list(result["commands"]) == list(commands)
    for topic in commands:
        c = result["commands"][topic]
        assert c["identical"] and c["max_abs_diff"] == 0.0, topic
        assert c["compared"] == c["recorded"] == c["replayed"] == N_TICKS, topic


def test_camera_frames_are_fed_at_their_due_tick(camera_run):
    """Every recorded frame once, at exposure + latency (hoop_vision_emu's tick), after
    the joint state of that tick; no hoop truth (the camera estimator does not read it)."""
    source = RunSource.locate(camera_run.out)
    _, plan = regression.controller_params(source, {})
    ticks = regression.recorded_ticks(source.bag, plan)
    assert [s for s, _ in ticks] == [k * T_NS for k in range(N_TICKS)]
    fed = []
    for stamp, inputs in ticks:
        topics = [topic for topic, _ in inputs]
        assert topics in ([POLE_JOINT_STATES], [POLE_JOINT_STATES, HOOP_POSE_ESTIMATE]), stamp
        fed += [(stamp, stamp_ns(deserialize_message(data, PoseWithCovarianceStamped)
                                 .header.stamp)) for topic, data in inputs
                if topic == HOOP_POSE_ESTIMATE]
    counts = {t["name"]: t["count"] for t in bag_info(source.bag)["topics"]}
    # exposures every 20 ms whose exposure + latency is within the run: 0 .. 1.48 s
    assert len(fed) == counts[HOOP_POSE_ESTIMATE] == 75
    assert all(due - exposure == LATENCY_NS for due, exposure in fed)


def test_camera_run_replays_identically(camera_run, tmp_path):
    code, result = _regression(camera_run, tmp_path)
    _check_identical(code, result, (POLE_EFFORT_CMD,))
    assert result["inputs"] == [POLE_JOINT_STATES, HOOP_POSE_ESTIMATE]


def test_camera_run_detects_changed_parameter(camera_run, tmp_path):
    """z_od changes u from the first estimate on (the hold ticks before stay u = 0)."""
    code, result = _regression(camera_run, tmp_path, "--set", "z_od=0.25")
    c = result["commands"][POLE_EFFORT_CMD]
    assert code == 1 and not result["identical"] and not c["identical"]
    assert c["max_abs_diff"] > 0.0 and c["compared"] == N_TICKS
    assert c["first_difference_ns"] == FIRST * T_NS


def test_camera_run_replayed_on_truth_samples(camera_run, tmp_path):
    """--set estimator=truth_samples: the replay reads the recorded truth instead of the
    frames (the inputs follow the configuration after --set), and differs."""
    code, result = _regression(camera_run, tmp_path, "--set", "estimator=truth_samples")
    assert result["inputs"] == [POLE_JOINT_STATES, HOOP_CONTACT_STATE_TRUTH]
    assert code == 1 and result["ticks_fed"] == N_TICKS
    c = result["commands"][POLE_EFFORT_CMD]
    assert c["compared"] == N_TICKS and c["max_abs_diff"] > 0.0
    assert c["first_difference_ns"] == 0  # truth samples: an estimate from tick 0 on


def test_arm_run_replays_identically(arm_run, tmp_path):
    code, result = _regression(arm_run, tmp_path)
    _check_identical(code, result, (POLE_EFFORT_CMD, ARM_EFFORT_CMD))
    assert result["inputs"] == [POLE_WRIST_WRENCH, POLE_JOINT_STATES, HOOP_POSE_ESTIMATE]


def test_arm_run_detects_changed_parameter(arm_run, tmp_path):
    """Without the null-space stabilizer u changes, and with it the joint torques."""
    code, result = _regression(arm_run, tmp_path, "--set", "nullspace=false")
    assert code == 1 and not result["identical"]
    for topic in (POLE_EFFORT_CMD, ARM_EFFORT_CMD):
        c = result["commands"][topic]
        assert c["compared"] == N_TICKS and c["max_abs_diff"] > 0.0, topic
        assert c["first_difference_ns"] is not None, topic


def test_configurations_it_cannot_replay(arm_run, camera_run, tmp_path, capsys):
    """Exit 2 naming why: z_od on the arm (the scenario's grasp fixes it), a parameter
    shared with the recorded plant, a realtime run."""
    assert regression.main([str(arm_run.out), "--set", "z_od=0.25"]) == 2
    assert "z_od" in (err := capsys.readouterr().err) and "spin1.5_lh045" in err
    assert regression.main([str(camera_run.out), "--set", "plant=talos_arm"]) == 2
    assert "plant differs between nodes" in capsys.readouterr().err
    realtime = tmp_path / "realtime"
    realtime.mkdir()
    params = yaml.safe_load((camera_run.out / "params.yaml").read_text())
    for node in ("hoop_sim", "hoop_control"):
        params[f"/**/{node}"]["ros__parameters"]["mode"] = "realtime"
    (realtime / "params.yaml").write_text(yaml.safe_dump(params))
    (realtime / "bag").symlink_to(camera_run.bag)
    assert regression.main([str(realtime)]) == 2
    assert "mode realtime" in capsys.readouterr().err
