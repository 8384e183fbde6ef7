"""MuJoCo as the plant (issue #9, second part): `MujocoPlant` and the offline loop on it.

The plant's conventions (the pole a dynamic apparent body on the model's joints, state in
and out through the model's kinematics), its agreement with the model plant where the
contact holds, contact-loss detection with a reason, and `hoop-offline --physics mujoco`.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from hoop_core import HoopPoleModel, Params
from hoop_core.contact_world.plant import DIAGNOSTICS, MujocoPlant
from hoop_core.contact_world.scene import ContactWorld, ContactWorldConfig
from hoop_core.contact_world.state import model_body_states
from hoop_core.control.controller import paper_gamma_dot_d
from hoop_core.offline import main
from hoop_core.plant import ModelPlant
from hoop_core.scenario import initial_state
from hoop_core.timeseries import load_timeseries

PARAMS = Params.paper()
GAMMA_DOT_D = paper_gamma_dot_d(PARAMS.r_p, PARAMS.l_h)
# Near the orbit: the target height and rate, hoop upright; the pole moving a little.
NEAR_ORBIT = {"z_o": 0.3, "psi": 0.0, "phi": 0.0, "gamma_dot": GAMMA_DOT_D,
              "x_dot": 0.05, "alpha1_dot": -0.1}
TICK = 0.005  # s: the control period


@pytest.fixture(scope="module")
def plant() -> MujocoPlant:
    return MujocoPlant(PARAMS)


def _near_orbit(model: HoopPoleModel, **changes: float) -> tuple[np.ndarray, np.ndarray]:
    return initial_state(model, {**NEAR_ORBIT, **changes})


def test_pole_is_the_models_apparent_body(plant: MujocoPlant) -> None:
    m, world = plant.world.model, plant.world
    assert world.dynamic and world.pole_body != 0
    assert m.body_mass[world.pole_body] == pytest.approx(PARAMS.m_p)
    np.testing.assert_allclose(
        m.body_inertia[world.pole_body],
        [PARAMS.pole_transverse_inertia] * 2 + [PARAMS.pole_axial_inertia], rtol=1e-12)
    names = [m.joint(j).name for j in range(m.njnt) if m.jnt_bodyid[j] == world.pole_body]
    assert names == [f"pole_{n}" for n in plant.model.pole_names]
    np.testing.assert_array_equal(m.dof_armature, 0.0)
    with pytest.raises(RuntimeError, match="apply_pole_forces"):
        world.drive_pole(np.zeros(4), np.zeros(4), np.zeros(4))
    with pytest.raises(RuntimeError, match="dynamic pole"):
        ContactWorld(PARAMS, pole_dofs="xy_rxry").apply_pole_forces(np.zeros(4))


def test_reset_reads_the_state_back(plant: MujocoPlant) -> None:
    q, nu = _near_orbit(plant.model, gamma=2.0, psi=0.05, phi=-0.04, theta=1.0, x=0.1,
                        y=-0.05, alpha1=0.2, alpha2=-0.15, y_dot=0.3, alpha2_dot=0.4)
    step = plant.reset(q, nu)
    assert plant.time == 0.0 and step.violation is None
    np.testing.assert_allclose(step.q, q, atol=1e-9)
    np.testing.assert_allclose(step.nu, nu, atol=1e-9)
    assert tuple(step.diagnostics) == DIAGNOSTICS


@pytest.mark.parametrize("u", [np.zeros(4), np.array([3.0, -2.0, 1.0, -0.5])])
def test_short_advance_agrees_with_the_model_plant(plant: MujocoPlant, u: np.ndarray) -> None:
    """0.2 s from near the orbit, u held, 5 ms advances against RK4 at MuJoCo's step.
    Measured: hoop centre 0.08 / 0.10 mm, pole coordinates 8e-6 / 5e-5, pole rates 4e-4,
    psi, z_o, phi 4e-4 / 5e-4, gamma_dot 3e-5 / 8e-5 (u = 0 / u != 0)."""
    q0, nu0 = _near_orbit(plant.model)
    plant.reset(q0, nu0)
    reference = ModelPlant(plant.model, plant.world.config.timestep)
    reference.reset(q0, nu0)
    for _ in range(40):
        step, expected = plant.advance(u, TICK), reference.advance(u, TICK)
        assert step.violation is None and expected.violation is None
        hoop_model, _ = model_body_states(plant.model, expected.q, expected.nu)
        assert np.linalg.norm(plant.world.hoop_state().o - hoop_model.o) < 1e-3
        np.testing.assert_allclose(step.q[5:], expected.q[5:], atol=2e-4)
        np.testing.assert_allclose(step.nu[2:], expected.nu[2:], atol=2e-3)
        np.testing.assert_allclose(step.q[[1, 2, 4]], expected.q[[1, 2, 4]], atol=2e-3)
        assert abs(step.nu[0] - expected.nu[0]) < 1e-3
    assert plant.time == pytest.approx(0.2)
    assert np.abs(expected.q[5:]).max() > 5e-3  # the pole did move
    d = step.diagnostics
    assert d["mujoco_contacts"] >= 1 and 1.0 < d["mujoco_normal_force"] < 4.0
    assert d["mujoco_slip"] < 0.01 and d["mujoco_spin"] < 0.05
    assert 0.0 < d["mujoco_penetration"] < 2e-5 and d["mujoco_contact_free_time"] == 0.0


@pytest.mark.parametrize(("plant_args", "changes", "reason"), [
    ({"config": ContactWorldConfig(friction=0.01)}, {}, "hoop centre past the pole's lower end"),
    ({}, {"gamma_dot": 0.2}, "contact lost: no hoop-pole contact for"),  # below (46)
    ({"loss_time": 1.0}, {"gamma_dot": 0.2}, "inverse kinematics: not a contact configuration"),
])
def test_contact_loss_stops_with_a_reason(
    plant_args: dict, changes: dict[str, float], reason: str
) -> None:
    """Measured: friction 0.01, the hoop slides off the lower end at 0.37 s; spinning too
    slowly to hold the contact, it falls away from the pole within 0.04 s."""
    plant = MujocoPlant(PARAMS, **plant_args)
    before = plant.reset(*_near_orbit(plant.model, **changes))
    for _ in range(200):
        step = plant.advance(np.zeros(4), TICK)
        if step.violation is not None:
            break
        before = step
    assert step.violation is not None and reason in step.violation
    np.testing.assert_array_equal(step.q, before.q)  # the last state read
    with pytest.raises(RuntimeError, match="reset it first"):
        plant.advance(np.zeros(4), TICK)
    assert plant.reset(*_near_orbit(plant.model)).violation is None


def test_inputs_are_validated(plant: MujocoPlant) -> None:
    with pytest.raises(ValueError, match="unknown pole_dofs"):
        MujocoPlant(PARAMS, "bogus")
    with pytest.raises(ValueError, match="loss_time"):
        MujocoPlant(PARAMS, loss_time=0.0)
    with pytest.raises(ValueError, match="pose_tolerance"):
        MujocoPlant(PARAMS, pose_tolerance=float("nan"))
    with pytest.raises(TypeError, match="ContactWorldConfig"):
        MujocoPlant(PARAMS, config={"friction": 0.5})
    with pytest.raises(ValueError, match="dynamic pole needs pole_dofs"):
        ContactWorld(PARAMS, dynamic=True)
    with pytest.raises(RuntimeError, match="reset the plant"):
        MujocoPlant(PARAMS).advance(np.zeros(4), TICK)
    q, nu = _near_orbit(plant.model)
    with pytest.raises(ValueError, match="shape"):
        plant.reset(q[:5], nu)
    with pytest.raises(ValueError, match="outside the model's domain"):
        plant.reset(np.concatenate([[0.0, 0.0, 0.4], q[3:]]), nu)
    with pytest.raises(ValueError, match="not readable from MuJoCo: hoop centre past the "
                       "pole's lower end"):  # the contact on the pole, the tilted ring below
        plant.reset(*_near_orbit(plant.model, z_o=-0.34, psi=-0.1))
    plant.reset(q, nu)
    for u, duration, message in ((np.zeros(3), TICK, "shape"),
                                 (np.full(4, np.nan), TICK, "non-finite"),
                                 (np.zeros(4), 0.0051, "whole number of MuJoCo steps"),
                                 (np.zeros(4), -TICK, "whole number of MuJoCo steps"),
                                 (np.zeros(4), float("inf"), "whole number of MuJoCo steps")):
        with pytest.raises(ValueError, match=message):
            plant.advance(u, duration)


def test_mujoco_failure_stops_with_a_reason(
    plant: MujocoPlant, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """An absurd force makes MuJoCo's acceleration blow up (it then resets its state)."""
    monkeypatch.chdir(tmp_path)  # MuJoCo's warning handler writes MUJOCO_LOG.TXT here
    plant.reset(*_near_orbit(plant.model))
    last = plant.advance(np.zeros(4), TICK)
    step = plant.advance(np.array([1e13, 0.0, 0.0, 0.0]), TICK)
    assert step.violation is not None and "MuJoCo's integration failed" in step.violation
    np.testing.assert_array_equal(step.q, last.q)


@pytest.fixture(scope="module")
def offline_mujoco(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("offline_mujoco")
    assert main(["--quiet", "--no-figures", "--physics", "mujoco", "--duration", "1",
                 "--out", str(out), "--init", "z_o=0.3", "psi=0", "phi=0",
                 f"gamma_dot={GAMMA_DOT_D!r}"]) == 0
    return out


def test_hoop_offline_on_mujoco_writes_its_diagnostics(offline_mujoco: Path) -> None:
    """Measured over 1 s from z_o = 0.3: MuJoCo's normal force 0.7-2.8 N, slip up to
    5.3 mm/s (median 2.4: the soft contact's creep), 1.25 ms without contact at the start
    (the capsule ring's corner sits 26 um off the model's ring)."""
    s = json.loads((offline_mujoco / "summary.json").read_text())
    assert s["physics"] == "mujoco" and s["stop_reason"] == "completed"
    assert s["duration"] == pytest.approx(1.0)
    assert 0.3 < s["mujoco_normal_force_min"] < s["mujoco_normal_force_max"] < 5.0
    assert s["mujoco_slip_median"] < s["mujoco_slip_max"] < 0.02
    assert s["mujoco_spin_max"] < 0.1 and s["mujoco_penetration_max"] < 2e-5
    assert s["mujoco_contact_free_time_sum"] < 5e-3
    assert s["theta_dot_min"] > s["theta_dot_contact_min"]
    run, _ = load_timeseries(offline_mujoco / "timeseries.npz")
    for name in DIAGNOSTICS:
        assert run.extra[name].shape == run.t.shape == (201,)
    config = json.loads((offline_mujoco / "config.json").read_text())
    assert config["physics"] == "mujoco"
    assert config["plant"]["contact_world"]["friction"] == 1.0


def test_hoop_offline_on_mujoco_from_the_papers_start_stops_with_a_reason(
    tmp_path: Path,
) -> None:
    """The default controller's transient separates the hoop from the pole at 0.24 s
    (docs/contact_world.md); the run says so instead of going on."""
    assert main(["--quiet", "--no-figures", "--physics", "mujoco", "--duration", "0.5",
                 "--out", str(tmp_path)]) == 0
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["stop_reason"].startswith("plant: inverse kinematics")
    assert 0.2 < s["duration"] < 0.3
    assert "mujoco_slip_max" in s


def test_model_physics_has_no_mujoco_diagnostics(tmp_path: Path) -> None:
    assert main(["--quiet", "--no-figures", "--duration", "0.1", "--out", str(tmp_path)]) == 0
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["physics"] == "model" and not any(k.startswith("mujoco_") for k in s)
    run, _ = load_timeseries(tmp_path / "timeseries.npz")
    assert not any(k.startswith("mujoco_") for k in run.extra)
