"""The model's reference motions and their comparison with the MuJoCo contact world.

Two references, both from `HoopPoleModel` (SPEC §1-§2):

- `simulate_locked_pole`: the pole held still (q_p frozen, qp_dot = qp_dd = 0), so only
  the hoop moves: M_h qh_dd + c_h = 0 of (1). This is not the model with u = 0 (the pole
  would then recoil) nor with u chosen for some pole coordinates only.
- `replay_inputs`: a recorded run's inputs u (zero-order hold per control tick) replayed
  through the full model in fine RK4 steps, recording the pole's q_p(t), qp_dot(t),
  qp_dd(t) to drive MuJoCo's pole along.

`compare_with_reference` runs a `ContactWorld` from the reference's initial state and
measures, at the reference's samples, the hoop centre error [m], the angle between the
hoop axes [rad], the difference of their tilts from the world vertical [rad], the full
orientation error (including the spin angle gamma) [rad], both hoop energies [J] and the
contact diagnostics (slip, spin about the normal, normal force).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hoop_core.contact_world.scene import ContactWorld
from hoop_core.contact_world.state import BodyState, hoop_energy, model_body_states
from hoop_core.integrate import COMPLETED, Trajectory, rk4_step
from hoop_core.model import HoopPoleModel


def _locked_rhs(model: HoopPoleModel, y: np.ndarray, q_p: np.ndarray) -> np.ndarray:
    """d/dt [q_c; gamma_dot, psi_dot] with the pole frozen at q_p (qp_dot = qp_dd = 0)."""
    q = np.concatenate([y[:5], q_p])
    nu = np.concatenate([y[5:], np.zeros(model.m)])
    M_h, c_h = model.terms(q, nu)[:2]
    return np.concatenate([model.qdot(q, nu)[:5], np.linalg.solve(M_h, -c_h)])


def simulate_locked_pole(
    model: HoopPoleModel, q0: np.ndarray, nu0: np.ndarray, duration: float, dt: float = 5e-4
) -> Trajectory:
    """The hoop on a pole held still at q0's pole coordinates, by RK4 of step dt [s].

    nu0's pole rates must be zero. Returns a Trajectory (u all zero, the pole's columns
    constant) that stops early, with the reason, when the state leaves the model's domain.
    """
    q0, nu0 = model.check_state(q0, nu0)
    if np.any(nu0[2:] != 0.0):
        raise ValueError(f"a locked pole has zero rates, got qp_dot = {nu0[2:]}")
    if not (dt > 0.0 and duration >= 0.0):
        raise ValueError(f"need dt > 0 and duration >= 0, got dt={dt}, duration={duration}")
    q_p = q0[5:]
    y = np.concatenate([q0[:5], nu0[:2]])
    rows = [y]
    reason = COMPLETED
    for k in range(round(duration / dt)):
        k1 = _locked_rhs(model, y, q_p)
        k2 = _locked_rhs(model, y + 0.5 * dt * k1, q_p)
        k3 = _locked_rhs(model, y + 0.5 * dt * k2, q_p)
        k4 = _locked_rhs(model, y + dt * k3, q_p)
        y_next = y + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        violation = model.domain_violation(np.concatenate([y_next[:5], q_p]))
        if violation is not None:
            reason = f"{violation} at t = {(k + 1) * dt:.4f} s"
            break
        y = y_next
        rows.append(y)
    ys = np.array(rows)
    n = len(rows)
    return Trajectory(
        t=dt * np.arange(n),
        q=np.column_stack([ys[:, :5], np.tile(q_p, (n, 1))]),
        nu=np.column_stack([ys[:, 5:], np.zeros((n, model.m))]),
        u=np.zeros((n, model.m)),
        stop_reason=reason,
    )


def replay_inputs(
    model: HoopPoleModel, run: Trajectory, t0: float, duration: float, dt: float
) -> Trajectory:
    """Replay `run`'s inputs from its sample nearest t0 [s] for `duration` [s] in RK4
    steps of dt [s] (a whole fraction of the run's control period).

    The result's t starts at 0; extra["nu_dot"] holds nu_dot at each sample under the
    input held there (so qp_dd for driving a pole), extra["t_run"] the run's times.
    """
    period = float(run.t[1] - run.t[0])
    per_tick = round(period / dt)
    if per_tick < 1 or abs(per_tick * dt - period) > 1e-9 * period:
        raise ValueError(f"dt ({dt} s) must divide the run's control period ({period} s)")
    k0 = int(np.argmin(np.abs(run.t - t0)))
    steps = round(duration / dt)
    if k0 + math.ceil(steps / per_tick) > len(run.t):
        raise ValueError(f"the run ends before t0 + duration = {t0 + duration} s")
    q, nu = model.check_state(run.q[k0], run.nu[k0])
    qs, nus, us, accelerations = [], [], [], []
    reason = COMPLETED
    for k in range(steps + 1):
        u = run.u[k0 + min(k // per_tick, len(run.t) - 1 - k0)]
        qs.append(q)
        nus.append(nu)
        us.append(u)
        accelerations.append(model.forward_dynamics(q, nu, u))
        if k == steps:
            break
        q, nu = rk4_step(model, q, nu, u, dt)
        violation = model.domain_violation(q)
        if violation is not None:
            reason = f"{violation} at t = {(k + 1) * dt:.4f} s"
            break
    n = len(qs)
    t = dt * np.arange(n)
    return Trajectory(
        t=t, q=np.array(qs), nu=np.array(nus), u=np.array(us), stop_reason=reason,
        extra={"nu_dot": np.array(accelerations), "t_run": run.t[k0] + t},
    )


def rotation_angle(R_a: np.ndarray, R_b: np.ndarray) -> float:
    """Angle [rad] of the rotation R_a^T R_b."""
    cosine = 0.5 * (np.trace(R_a.T @ R_b) - 1.0)
    return math.acos(min(1.0, max(-1.0, cosine)))


def _axis_angle(a: np.ndarray, b: np.ndarray) -> float:
    """Angle [rad] between unit vectors a and b (accurate for small angles)."""
    return math.atan2(float(np.linalg.norm(np.cross(a, b))), float(a @ b))


def tilt(hoop: BodyState) -> float:
    """Angle [rad] of the hoop's symmetry axis z_h from the world's vertical."""
    return _axis_angle(hoop.R[:, 2], np.array([0.0, 0.0, 1.0]))


@dataclass(frozen=True)
class CrossCheck:
    """MuJoCo against the model at the compared instants t [s] (n,).

    centre_error [m], axis_error [rad] (angle between the hoop axes), tilt_error [rad]
    (difference of the axes' tilts from the vertical), orientation_error [rad] (whole
    hoop frame, including gamma); energy_mujoco, energy_model [J]: the hoop's energy
    (kinetic + gravity); slip [m/s] and spin [rad/s]: the largest contact slip speed and
    |spin about the normal| in MuJoCo; normal_force [N]: MuJoCo's total; contacts: their
    number; pole_error [m]: distance of MuJoCo's pole centre from the reference's (the
    kinematic drive's tracking). stop_reason: the reference's.
    """

    t: np.ndarray
    centre_error: np.ndarray
    axis_error: np.ndarray
    tilt_error: np.ndarray
    orientation_error: np.ndarray
    energy_mujoco: np.ndarray
    energy_model: np.ndarray
    slip: np.ndarray
    spin: np.ndarray
    normal_force: np.ndarray
    contacts: np.ndarray
    pole_error: np.ndarray
    stop_reason: str

    @property
    def energy_drift(self) -> float:
        """MuJoCo's relative change of hoop energy over the run (locked pole: the
        dissipation of its contact) [-]."""
        return float((self.energy_mujoco[-1] - self.energy_mujoco[0]) / abs(self.energy_mujoco[0]))

    @property
    def energy_mismatch(self) -> float:
        """Largest |E_mujoco - E_model| relative to |E_model(0)| [-]."""
        return float(np.abs(self.energy_mujoco - self.energy_model).max()
                     / abs(self.energy_model[0]))

    def summary(self) -> dict[str, float | str]:
        """Final and peak figures, SI units (angles in degrees where named so)."""
        return {
            "t_end": float(self.t[-1]),
            "centre_error_end": float(self.centre_error[-1]),
            "centre_error_max": float(self.centre_error.max()),
            "axis_error_end_deg": math.degrees(self.axis_error[-1]),
            "axis_error_max_deg": math.degrees(self.axis_error.max()),
            "tilt_error_end_deg": math.degrees(self.tilt_error[-1]),
            "orientation_error_end_deg": math.degrees(self.orientation_error[-1]),
            "energy_drift": self.energy_drift,
            "energy_mismatch": self.energy_mismatch,
            "slip_max": float(self.slip.max()),
            "spin_max": float(self.spin.max()),
            "normal_force_min": float(self.normal_force.min()),
            "pole_error_max": float(self.pole_error.max()),
            "stop_reason": self.stop_reason,
        }


def compare_with_reference(
    world: ContactWorld, model: HoopPoleModel, reference: Trajectory, every: int = 1
) -> CrossCheck:
    """Run `world` from the reference's first state and compare at every `every`-th
    reference sample (see `CrossCheck`).

    Locked pole (world.pole_dofs None): the reference's step must be a whole number of
    MuJoCo steps and its pole at the world frame. Driven pole: the reference is sampled at
    every MuJoCo step with extra["nu_dot"] (as from `replay_inputs`), and its pole
    configuration is the world's.
    """
    dt_ref = float(reference.t[1] - reference.t[0])
    per_sample = round(dt_ref / world.config.timestep)
    if per_sample < 1 or abs(per_sample * world.config.timestep - dt_ref) > 1e-9 * dt_ref:
        raise ValueError(f"reference step {dt_ref} s is not a multiple of the MuJoCo step")
    driven = world.pole_dofs is not None
    if driven and (per_sample != 1 or world.pole_dofs != model.pole_dofs):
        raise ValueError("a driven pole needs the reference at every MuJoCo step, in the "
                         "world's pole configuration")
    hoop0, _ = model_body_states(model, reference.q[0], reference.nu[0])
    world.reset(hoop0, reference.q[0, 5:], reference.nu[0, 2:])
    if not driven:
        R_p, o_p = model.pole_pose_world(reference.q[0])
        if not (np.allclose(R_p, np.eye(3)) and np.allclose(o_p, 0.0)):
            raise ValueError("the locked pole's reference must hold the pole at the world frame")
    rows = []
    for k in range(len(reference.t)):
        if k % every == 0:
            hoop_model, pole_model = model_body_states(model, reference.q[k], reference.nu[k])
            hoop_mj = world.hoop_state()
            diagnostics = world.contact_diagnostics()
            rows.append((
                reference.t[k],
                float(np.linalg.norm(hoop_mj.o - hoop_model.o)),
                _axis_angle(hoop_mj.R[:, 2], hoop_model.R[:, 2]),
                abs(tilt(hoop_mj) - tilt(hoop_model)),
                rotation_angle(hoop_mj.R, hoop_model.R),
                hoop_energy(hoop_mj, world.params),
                hoop_energy(hoop_model, world.params),
                diagnostics.max_slip_speed,
                diagnostics.max_abs_spin,
                diagnostics.normal_force,
                diagnostics.count,
                float(np.linalg.norm(world.pole_state().o - pole_model.o)),
            ))
        if k == len(reference.t) - 1:
            break
        if driven:
            qp_dd = reference.extra["nu_dot"][k, 2:]
            world.drive_pole(reference.q[k, 5:], reference.nu[k, 2:], qp_dd)
        world.step(per_sample)
    columns = [np.array(column) for column in zip(*rows, strict=True)]
    return CrossCheck(*columns, stop_reason=reference.stop_reason)
