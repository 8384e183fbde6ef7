"""hoop-sweep (issue #15): specs refused before any trial, pure trials, the same table on
every backend and number of jobs, nothing lost when killed, faults recorded, the
late-command wrapper and the plant-only model mismatch."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
import yaml

from hoop_core.late_command import LateCommandPlant
from hoop_core.model import HoopPoleModel
from hoop_core.params import Params
from hoop_core.plant import PlantStep
from hoop_core.sweep import trial as trial_module
from hoop_core.sweep.cli import main
from hoop_core.sweep.spec import load_spec, parse_spec
from hoop_core.sweep.store import PARTS, TABLE
from hoop_core.sweep.trial import draw, nominal_controller, run_trial

HERE = Path(__file__).resolve().parent
# 20 short trials on the ideal pole: launch coordinates, a plant mismatch, late commands.
SPEC = {
    "name": "tiny", "plant": "ideal", "physics": "model", "estimator": "truth_samples",
    "duration": 0.5, "trials": 20, "seed": 7, "fixed": {"gamma": 0.0},
    "vary": {"z_o": {"uniform": [0.22, 0.33]}, "theta": {"uniform": [0.0, 6.283]},
             "gamma_dot": {"normal": [1.0472, 0.1]},
             "late_command_rate": {"choice": [0.0, 0.3]},
             "plant.m_h": {"uniform": [0.045, 0.055]}},
    "criteria": "capture",
}


def write_spec(path: Path, **changes: object) -> Path:
    path.write_text(yaml.safe_dump({**SPEC, **changes}))
    return path


def physics(table) -> dict:
    """The table without its CPU and wall-clock times, NaN as the text "nan" (comparable)."""
    def same(value: object) -> object:
        return "nan" if isinstance(value, float) and math.isnan(value) else value

    return {k: [same(v) for v in values] for k, values in table.to_pydict().items()
            if k not in ("cpu_time", "wall_time")}


@pytest.fixture(scope="module")
def serial(tmp_path_factory) -> tuple[Path, dict]:
    """The 20-trial sweep in this process (local, 1 job): its folder and table."""
    root = tmp_path_factory.mktemp("serial")
    assert main([str(write_spec(root / "tiny.yaml")), "--out", str(root / "out"),
                 "--quiet"]) == 0
    return root, physics(pq.read_table(root / "out" / TABLE))


@pytest.mark.parametrize(("changes", "message"), [
    ({"vary": {"z_oo": {"uniform": [0, 1]}}}, "unknown name(s) 'z_oo'"),
    ({"fixed": {"plant.g0": 9.0}}, "unknown name(s) 'plant.g0'"),
    ({"colour": "red"}, "unknown spec key(s) 'colour'"),
    ({"vary": {"z_o": {"uniform": [0.33, 0.22]}}}, "empty or inverted range"),
    ({"vary": {"z_o": {"uniform": [0.3, 0.3]}}}, "empty or inverted range"),
    ({"vary": {"z_o": {"uniform": [0.3]}}}, "takes two numbers"),
    ({"vary": {"z_o": {"normal": [0.3, 0.0]}}}, "std must be positive"),
    ({"vary": {"z_o": {"choice": []}}}, "empty list"),
    ({"vary": {"z_o": {"triangle": [0, 1]}}}, "unknown distribution 'triangle'"),
    ({"vary": {"z_o": [0.2, 0.3]}}, "must be one of {uniform"),
    ({"vary": {"z_o": {"uniform": [0.2, "x"]}}}, "must be a finite number"),
    ({"trials": "many"}, "trials must be an integer"),
    ({"trials": 0}, "trials must be an integer >= 1"),
    ({"seed": 1.5}, "seed must be an integer"),
    ({"duration": -1.0}, "duration must be positive"),
    ({"plant": "hexapod"}, "plant must be one of"),
    ({"plant": "talos_arm", "physics": "mujoco"}, "mujoco is for the ideal pole"),
    ({"criteria": "fun"}, "criteria must be one of"),
    ({"law": "fast"}, "law must be one of"),
    ({"plant": "talos_arm", "law": "working"}, "for the ideal pole only"),
    ({"fixed": {"pixel_noise": 1.0}}, "need estimator: camera"),
    ({"estimator": "camera", "vary": {"drop_rate": {"choice": [0.0, 1.5]}}}, "drop_rate"),
    ({"vary": {}, "fixed": {"late_command_rate": 1.5}}, "must lie in [0, 1]"),
    ({"fixed": {"plant.l_h": 0.01}}, "must exceed the pole radius"),
    ({"fixed": {"z_o": 0.3}}, "both fixed and varied"),
    ({"basin": ["z_o", "psi"]}, "basin must name two different varied names"),
    ({"plant": "talos_arm", "fixed": {"plant.friction": 0.3}}, "not supported on talos_arm"),
    ({"estimator": "camera", "fixed": {"plant.l_h": 0.31}}, "not supported with estimator"),
    ({"estimator": "camera", "cold_start": "yes"}, "cold_start must be true or false"),
    ({"cold_start": True}, "cold_start needs estimator: camera"),
])
def test_bad_specs_are_refused_before_any_trial(tmp_path, capsys, changes, message) -> None:
    """A malformed spec: ValueError with the reason; the CLI exits 2 naming it and writes
    nothing."""
    data = {**SPEC, **changes}
    with pytest.raises(ValueError) as error:
        parse_spec(data)
    assert message in str(error.value)
    out = tmp_path / "out"
    assert main([str(write_spec(tmp_path / "bad.yaml", **changes)), "--out", str(out)]) == 2
    assert message in capsys.readouterr().err and not out.exists()


def test_missing_keys_and_bad_yaml_are_refused(tmp_path) -> None:
    with pytest.raises(ValueError, match="spec lacks duration"):
        parse_spec({k: v for k, v in SPEC.items() if k != "duration"})
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: [unclosed\n")
    with pytest.raises(ValueError, match="bad.yaml: not valid YAML"):
        load_spec(bad)


def test_draws_are_a_pure_function_of_seed_and_index() -> None:
    """Same (seed, index): same values and seeds, whatever the order of the spec's names;
    another index or seed: other values; every draw inside its distribution."""
    spec = parse_spec(SPEC)
    reordered = parse_spec({**SPEC, "vary": dict(reversed(list(SPEC["vary"].items())))})
    assert draw(spec, 4) == draw(reordered, 4) == draw(spec, 4)
    assert draw(spec, 4).values != draw(spec, 5).values
    assert draw(spec, 4).values != draw(parse_spec({**SPEC, "seed": 8}), 4).values
    values = [draw(spec, i).values for i in range(200)]
    assert all(0.22 <= v["z_o"] <= 0.33 and v["late_command_rate"] in (0.0, 0.3)
               and v["gamma"] == 0.0 for v in values)
    assert {v["late_command_rate"] for v in values} == {0.0, 0.3}


def test_the_law_follows_the_criteria_unless_given() -> None:
    """criteria capture runs the capture strategy, vision the working law; `law` overrides;
    the controller a trial gets has the law's strategy and a state of its own."""
    assert parse_spec(SPEC).law == "capture"
    assert parse_spec({**SPEC, "criteria": "vision"}).law == "working"
    assert parse_spec({**SPEC, "law": "paper"}).law == "paper"
    first, second = nominal_controller("capture"), nominal_controller("capture")
    assert first.governor is not None and first.guard is not None
    assert first.governor is not second.governor and first.guard is not second.guard
    assert first.stabilizer is second.stabilizer  # the design is shared
    assert nominal_controller("working").governor is None


def test_a_capture_trial_does_not_depend_on_the_trials_before_it() -> None:
    """The capture strategy keeps state over a run: trial 1 alone, after trial 0, and
    after itself gives the same row (one process, as a local worker runs them)."""
    spec = parse_spec({**SPEC, "duration": 1.0, "vary": {"z_o": {"uniform": [0.22, 0.26]}}})

    def row(index: int) -> dict:
        return {k: v for k, v in run_trial(spec, index).items()
                if k not in ("cpu_time", "wall_time")}

    alone = row(1)
    row(0)
    assert row(1) == alone == row(1)


class RecordingPlant:
    """A plant that records the commands it is given (and has an acceleration)."""

    def __init__(self) -> None:
        self.model = HoopPoleModel(Params.paper(), "xy_rxry")
        self.commands: list[float] = []  # not `applied`: the held torque of an arm plant
        self.accelerations: list[float] = []

    def reset(self, q, nu) -> PlantStep:
        self.commands.clear()
        return PlantStep(np.asarray(q), np.asarray(nu))

    def acceleration(self, u) -> np.ndarray:
        self.accelerations.append(float(u[0]))
        return np.zeros(self.model.nv)

    def advance(self, u, duration) -> PlantStep:
        self.commands.append(float(u[0]))
        return PlantStep(np.zeros(self.model.nq), np.zeros(self.model.nv))


def test_late_command_plant_holds_the_previous_command_at_the_seeded_ticks() -> None:
    """Commands 0, 1, 2, ...: at the ticks whose draw of default_rng(seed) is below the
    rate, the plant (policy hold, SPEC §9) applies the command received before (zero
    before the first); the contact force is asked under the applied command; a reset
    replays the same ticks."""
    inner = RecordingPlant()
    late = LateCommandPlant(inner, 0.3, seed=11, policy="hold")
    q0, nu0 = np.zeros(9), np.zeros(6)
    n = 400
    draws = np.random.default_rng(11).random(n)
    expected = [0.0 if k == 0 else float(k - 1) if draws[k] < 0.3 else float(k)
                for k in range(n)]
    # a held command is the newest received, late ones included: k - 1 at tick k
    for _ in range(2):  # the reset replays it
        late.reset(q0, nu0)
        inner.accelerations.clear()
        for k in range(n):
            late.acceleration(np.full(4, float(k)))
            late.advance(np.full(4, float(k)), 0.005)
        assert inner.commands == [e if draws[k] < 0.3 else float(k)
                                 for k, e in enumerate(expected)]
        assert inner.accelerations == inner.commands
        assert late.late_ticks == int((draws < 0.3).sum())
    assert 0.2 < late.late_ticks / n < 0.4
    never = LateCommandPlant(RecordingPlant(), 0.0, seed=1)
    always = LateCommandPlant(RecordingPlant(), 1.0, seed=1, policy="hold")
    for plant in (never, always):
        plant.reset(q0, nu0)
        for k in range(5):
            plant.advance(np.full(4, float(k)), 0.005)
    assert never.plant.commands == [0, 1, 2, 3, 4] and always.plant.commands == [0, 0, 1, 2, 3]
    assert not hasattr(LateCommandPlant(object.__new__(type("P", (), {"model": None})), 0.1),
                       "acceleration")
    with pytest.raises(ValueError, match="late-command rate"):
        LateCommandPlant(inner, 1.2)


def test_plant_mismatch_changes_only_the_plant(monkeypatch) -> None:
    """plant.<name> on the ideal pole: the plant's model has the changed Params, the
    controller's and the estimator's the nominal ones; late commands wrap the plant."""
    seen = {}

    def spy(plant, controller, q0, nu0, duration, timing, estimator, record_contact,
            reaction, cold_start):
        seen.update(plant=plant, controller=controller, estimator=estimator)
        raise RuntimeError("spied")

    monkeypatch.setattr(trial_module, "run_closed_loop", spy)
    spec = parse_spec({**SPEC, "vary": {}, "fixed": {"plant.m_h": 0.08, "plant.l_h": 0.32,
                                                     "plant.pole_mass": 12.0,
                                                     "late_command_rate": 0.1}})
    with pytest.raises(RuntimeError, match="spied"):
        run_trial(spec, 0)
    plant = seen["plant"]
    assert isinstance(plant, LateCommandPlant) and plant.rate == 0.1
    true = plant.plant.model.params
    assert (true.m_h, true.l_h, true.m_p) == (0.08, 0.32, 12.0)
    assert seen["controller"].model.params == Params.paper()


def test_arm_mismatch_changes_only_the_plant() -> None:
    """On the arm: the plant's hoop and real pole change, the controller's model and the
    inertia shaping's arm keep the nominal ones."""
    from hoop_core.arm.closed_loop import build_arm_loop
    from hoop_core.arm.feasibility import ARM_SCENARIOS, DEFAULT_ARM_SCENARIO

    scenario = ARM_SCENARIOS[DEFAULT_ARM_SCENARIO]
    plant, controller = build_arm_loop(scenario, plant_changes={"m_h": 0.07,
                                                                "pole_mass": 0.6})
    assert plant.model.params.m_h == 0.07 and controller.model.params == scenario.params
    assert plant.arm.mount.mass == 0.6 and plant.shaping.arm.mount.mass == 0.5
    assert plant.torque_plant.model.params.m_h == 0.07
    nominal, _ = build_arm_loop(scenario)
    assert nominal.arm is nominal.shaping.arm


def test_sweep_table_and_report(serial) -> None:
    """The 20-trial table: one row per trial in order, the drawn values as drawn, the
    verdict and metrics; the report with the rate's Wilson interval and the figures."""
    root, table = serial
    out = root / "out"
    spec = parse_spec(SPEC)
    assert table["trial"] == list(range(20))
    for i in range(20):
        for name, value in draw(spec, i).values.items():
            assert table[name][i] == value
    assert all(reason == "completed" for reason in table["stop_reason"])
    # 0.5 s is too short to settle: nothing is captured, and the verdict says why
    assert not any(table["captured"]) and all(table["capture_failures"])
    assert any("tail_gamma_dot_err_max" in f for f in table["capture_failures"])
    late = [n for n, rate in zip(table["late_commands"], table["late_command_rate"],
                                 strict=True) if rate > 0]
    assert late and all(n > 0 for n in late)
    assert all(n == 0 for n, rate in zip(table["late_commands"], table["late_command_rate"],
                                         strict=True) if rate == 0)
    report = (out / "report.md").read_text()
    assert "0 / 20 = 0.000 (Wilson 95 % [0.000, 0.161])" in report
    assert "## Rate by late_command_rate" in report and "| 0.3 |" in report
    for png in ("basin.png", "rate_z_o.png", "rate_plant.m_h.png"):
        assert (out / png).stat().st_size > 1000
    assert not (out / PARTS).exists()


def test_same_table_on_two_local_jobs(serial, tmp_path) -> None:
    """local with 2 worker processes gives the 1-job table (wall times aside)."""
    root, table = serial
    out = tmp_path / "out"
    assert main([str(root / "tiny.yaml"), "--jobs", "2", "--out", str(out), "--quiet",
                 "--no-figures"]) == 0
    assert physics(pq.read_table(out / TABLE)) == table


@pytest.mark.slow
def test_same_table_on_a_local_ray_runtime(serial, tmp_path) -> None:
    """ray on a local 2-CPU runtime gives the local table (wall times aside)."""
    pytest.importorskip("ray")
    root, table = serial
    out = tmp_path / "out"
    assert main([str(root / "tiny.yaml"), "--backend", "ray", "--jobs", "2", "--out",
                 str(out), "--quiet", "--no-figures"]) == 0
    assert physics(pq.read_table(out / TABLE)) == table


def test_killed_sweep_resumes_to_the_same_table(serial, tmp_path) -> None:
    """SIGKILL of a running sweep as soon as it has stored a trial: the folder keeps what
    was stored, --resume runs the rest only, and the table is the uninterrupted one."""
    root, table = serial
    out = tmp_path / "out"
    process = subprocess.Popen(
        [sys.executable, "-m", "hoop_core.sweep.cli", str(root / "tiny.yaml"), "--out",
         str(out), "--quiet", "--no-figures"], stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120.0
    while not list((out / PARTS).glob("part-*.parquet")) and time.monotonic() < deadline:
        assert process.poll() is None, "the sweep ended before it was killed"
        time.sleep(0.02)
    os.kill(process.pid, signal.SIGKILL)
    process.wait()
    from hoop_core.sweep.store import TrialStore

    stored = TrialStore(out, parse_spec(SPEC).value_names).done()
    assert 1 <= len(stored) < 20 and not (out / TABLE).exists()
    assert main([str(root / "tiny.yaml"), "--out", str(out), "--quiet", "--no-figures"]) == 2
    assert main([str(root / "tiny.yaml"), "--out", str(out), "--resume", "--quiet",
                 "--no-figures"]) == 0
    assert physics(pq.read_table(out / TABLE)) == table
    other = write_spec(tmp_path / "other.yaml", seed=8)
    assert main([str(other), "--out", str(out), "--resume", "--quiet"]) == 2


def test_a_trial_that_raises_or_kills_its_worker_is_recorded(tmp_path, monkeypatch) -> None:
    """A trial that raises: its row has the error as stop reason; a trial whose worker
    dies: retried once alone, then recorded; every other trial runs."""
    monkeypatch.syspath_prepend(str(HERE))
    import sweep_faults

    spec_path = write_spec(tmp_path / "tiny.yaml", trials=12)
    for jobs in ("1", "2"):
        out = tmp_path / f"out{jobs}"
        args = [str(spec_path), "--out", str(out), "--jobs", jobs, "--quiet"]
        assert main(args, fn=sweep_faults.faulty_trial) == 0
        table = pq.read_table(out / TABLE).to_pydict()
        assert table["trial"] == list(range(12))
        raised = table["stop_reason"][sweep_faults.RAISES]
        assert raised == "error: RuntimeError: trial 3 broke on purpose"
        assert "broke on purpose" in table["error"][sweep_faults.RAISES]
        assert not table["success"][sweep_faults.RAISES]
        if jobs == "2":
            died = table["stop_reason"][sweep_faults.DIES]
            assert died.startswith("error: worker died twice: BrokenProcessPool")
        others = [i for i in range(12) if i not in (sweep_faults.RAISES, sweep_faults.DIES)]
        assert all(table["stop_reason"][i] == "completed" for i in others)
        assert "## Failed trials" in (out / "report.md").read_text()


def test_arm_trial_runs_from_the_launch_state() -> None:
    """One short trial on TALOS's arm from a launch state (the arm at its nominal
    posture, at rest): the row has the arm's figures and the capture verdict."""
    spec = parse_spec({**SPEC, "plant": "talos_arm", "duration": 0.05, "vary": {},
                       "fixed": {"z_o": 0.25, "psi": 0.02, "gamma_dot": 1.0}})
    row = run_trial(spec, 0)
    assert row["stop_reason"] == "completed", row["stop_reason"]
    assert row["z_o"] == 0.25 and not row["captured"]
    assert np.isfinite(row["residual_z_abs_max"]) and row["residual_z_abs_max"] < 1e-3
    assert np.isfinite(row["verdict_contact_normal_min"])


@pytest.mark.parametrize("cold_start", [False, True])
def test_cold_start_spec_hands_the_camera_nothing(monkeypatch, cold_start) -> None:
    """`cold_start: true`: the arm's camera estimator is handed no start state
    (`run_arm_closed_loop(handover=False)`, the pole held until the estimate is good) and
    the ideal pole's loop gets the cold start; false: the hand-over, no cold start."""
    import hoop_core.arm.closed_loop as arm_loop
    from hoop_core.sweep import trial

    seen: dict[str, object] = {}

    class Stop(Exception):
        pass

    def arm(*args, **kwargs):
        seen["handover"] = kwargs["handover"]
        raise Stop

    def ideal(*args, **kwargs):
        seen["cold_start"] = kwargs["cold_start"]
        raise Stop

    monkeypatch.setattr(arm_loop, "run_arm_closed_loop", arm)
    monkeypatch.setattr(trial, "run_closed_loop", ideal)
    for plant in ("talos_arm", "ideal"):
        spec = parse_spec({**SPEC, "plant": plant, "estimator": "camera", "vary": {},
                           "cold_start": cold_start})
        with pytest.raises(Stop):
            run_trial(spec, 0)
    assert seen["handover"] is not cold_start
    assert (seen["cold_start"] is not None) is cold_start


def test_vision_spec_judges_the_hoop_objectives(tmp_path) -> None:
    """criteria vision on the camera (1 s runs: the objectives' window holds the start,
    so both fail on z_o); the row has the estimation RMS and frame counters."""
    spec = write_spec(tmp_path / "vision.yaml", estimator="camera", duration=1.0, trials=2,
                      criteria="vision", fixed={},
                      vary={"pixel_noise": {"choice": [0.5, 8.0]}})
    out = tmp_path / "out"
    assert main([str(spec), "--out", str(out), "--quiet", "--no-figures"]) == 0
    table = pq.read_table(out / TABLE).to_pydict()
    assert not any(table["success"])
    assert all("|z_o - z_od| <= 2 mm" in f for f in table["vision_failures"])
    assert all(np.isfinite(v) for v in table["est_psi_tail_rms"])
    assert all(n > 0 for n in table["frames_fused"])


def test_shipped_specs_are_valid() -> None:
    """Every spec of studies/ loads."""
    studies = HERE.parents[3] / "studies"
    specs = sorted(studies.glob("*.yaml"))
    assert len(specs) >= 6
    for path in specs:
        load_spec(path)



def test_plant_friction_is_the_contacts_coefficient(monkeypatch) -> None:
    """plant.friction: on the model plant the verdict's friction-ratio bound (the same run
    judged against a tiny coefficient instead of the nominal 0.5); in MuJoCo the contact's sliding
    friction of the scene."""
    base = {**SPEC, "duration": 0.3, "vary": {}}
    nominal = run_trial(parse_spec({**base, "fixed": {}}), 0)
    tiny = run_trial(parse_spec({**base, "fixed": {"plant.friction": 1e-4}}), 0)
    assert "> 0.0001" not in nominal["capture_failures"]
    assert "> 0.0001" in tiny["capture_failures"] and "friction ratio" in tiny[
        "capture_failures"]
    assert tiny["verdict_contact_friction_ratio_max"] == nominal[
        "verdict_contact_friction_ratio_max"] > 1e-4  # the same run, judged otherwise
    from hoop_core.contact_world import plant as mujoco_plant

    seen = {}
    original = mujoco_plant.MujocoPlant.__init__

    def spy(self, params, pole_dofs="xy_rxry", config=None, **kwargs):
        seen["config"] = config
        original(self, params, pole_dofs, config, **kwargs)

    monkeypatch.setattr(mujoco_plant.MujocoPlant, "__init__", spy)
    row = run_trial(parse_spec({**base, "physics": "mujoco", "duration": 0.05,
                                "fixed": {"plant.friction": 0.8}}), 0)
    assert row["stop_reason"] == "completed" and seen["config"].friction == 0.8
