"""MuJoCo's contact world as the plant of the closed loop (issue #9, second part).

The pole is a dynamic body (`ContactWorld(..., dynamic=True)`): the apparent body of
SPEC §4-§5, mass m_p and the solid cylinder's inertia as in `HoopPoleModel`, on the
joints of its `pole_dofs` (SPEC §1: slides along the world axes, then hinges, in the
model's serial order, no armature), moved by the commanded generalized forces u applied
on those joints (qfrc_applied) and by the hoop's contact. The hoop is the free capsule
ring of `scene`, in contact under friction: nothing imposes rolling.

`MujocoPlant` satisfies `hoop_core.plant.Plant`: `reset(q, nu)` puts a model state into
MuJoCo (`state.model_body_states`), `advance(u, duration)` steps MuJoCo with u held and
reads the model-like state back through the inverse contact kinematics
(`state.model_state_from_bodies`, gamma and theta on the branch nearest the previous
state). It stops with a reason when the contact is lost: no hoop-pole contact for longer
than `loss_time`, the inverse kinematics failing (the ring farther than
`pose_tolerance` from the pole surface, or not around it), the hoop's centre past either
end of the pole, the model's domain (SPEC §2) left, or MuJoCo's integration failing.

Diagnostics at the end of each advance (`DIAGNOSTICS`, world frame, SI units), from
`ContactWorld.contact_diagnostics`: mujoco_slip [m/s] the largest tangential slip speed,
mujoco_spin [rad/s] the largest |spin about the normal|, mujoco_normal_force [N] the total
normal force of the pole on the hoop, mujoco_penetration [m] the deepest overlap (0
without contact), mujoco_contacts their number; and mujoco_contact_free_time [s], how
long the advance ran without any contact.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from hoop_core.contact_world.scene import ContactWorld, ContactWorldConfig
from hoop_core.contact_world.state import (
    POSE_TOLERANCE,
    model_body_states,
    model_state_from_bodies,
)
from hoop_core.model import HoopPoleModel, check_vector
from hoop_core.params import Params
from hoop_core.plant import PlantStep

DIAGNOSTICS = ("mujoco_slip", "mujoco_spin", "mujoco_normal_force", "mujoco_penetration",
               "mujoco_contacts", "mujoco_contact_free_time")
LOSS_TIME = 0.02  # s: default longest contact-free time before the contact counts as lost


class MujocoPlant:
    """The hoop on a dynamic pole in MuJoCo, read as the model's state (module docstring).

    params: the hoop and the (apparent) pole; pole_dofs: the pole's joints (SPEC §1);
    config: the scene's contact and numerical settings (default `ContactWorldConfig()`);
    loss_time [s]: contact-free time after which the contact counts as lost;
    pose_tolerance [m]: distance of the ring from the pole surface the inverse kinematics
    accepts (`state.POSE_TOLERANCE` by default: the capsule polygon's geometry).
    """

    def __init__(
        self,
        params: Params,
        pole_dofs: str = "xy_rxry",
        config: ContactWorldConfig | None = None,
        loss_time: float = LOSS_TIME,
        pose_tolerance: float = POSE_TOLERANCE,
    ) -> None:
        if config is not None and not isinstance(config, ContactWorldConfig):
            raise TypeError(f"config must be a ContactWorldConfig, got {type(config).__name__}")
        for name, value in (("loss_time", loss_time), ("pose_tolerance", pose_tolerance)):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be positive, got {value!r}")
        self.model = HoopPoleModel(params, pole_dofs)
        self.world = ContactWorld(params, config, pole_dofs, dynamic=True)
        self.loss_time = float(loss_time)
        self.pose_tolerance = float(pose_tolerance)
        self._last: PlantStep | None = None  # last state read back (branch reference)
        self._stopped: str | None = None
        self._free_steps = 0  # consecutive MuJoCo steps without contact

    @property
    def time(self) -> float:
        """MuJoCo's time since the last reset [s]."""
        return self.world.time

    def reset(self, q: np.ndarray, nu: np.ndarray) -> PlantStep:
        """Restart MuJoCo at time 0 in the model state (q, nu) (SPEC §1 order, inside the
        model's domain) with no pole force; returns the state read back from MuJoCo."""
        q, nu = self.model.check_state(q, nu)
        violation = self.model.domain_violation(q)
        if violation is not None:
            raise ValueError(f"initial state outside the model's domain: {violation}")
        hoop, _ = model_body_states(self.model, q, nu)
        self.world.reset(hoop, q[5:], nu[2:])
        self._stopped, self._free_steps = None, 0
        try:
            self._last = self._read_state(q[:5], 0.0)
        except ValueError as error:
            self._last = None
            raise ValueError(f"initial state not readable from MuJoCo: {error}") from None
        return self._last

    def advance(self, u: np.ndarray, duration: float) -> PlantStep:
        """Step MuJoCo for `duration` [s] (a whole number of time steps) with the pole
        forces u held (SPEC §1: [N] on translations, [N m] conjugate to angles).

        Returns the model-like state at the end and the diagnostics there, or, when the
        contact is lost, the last state read before (from the previous advance or the
        reset) with the reason in `violation`; the plant must then be reset before it
        advances again.
        """
        if self._last is None:
            raise RuntimeError("reset the plant before advancing it")
        if self._stopped is not None:
            raise RuntimeError(f"the plant stopped ({self._stopped}); reset it first")
        u = check_vector(u, self.model.m, "u")
        dt = self.world.config.timestep
        steps = round(duration / dt) if math.isfinite(duration) else 0
        if steps < 1 or abs(steps * dt - duration) > 1e-9 * duration:
            raise ValueError(
                f"duration must be a positive whole number of MuJoCo steps ({dt} s), "
                f"got {duration}")
        m, d = self.world.model, self.world.data
        bad_qacc = d.warning[mujoco.mjtWarning.mjWARN_BADQACC]
        warnings = bad_qacc.number
        self.world.apply_pole_forces(u)
        loss_steps = self.loss_time / dt
        free_steps = 0
        try:
            for _ in range(steps):
                mujoco.mj_step(m, d)
                if bad_qacc.number != warnings:
                    raise ValueError("MuJoCo's integration failed (bad acceleration, state "
                                     "reset)")
                if d.ncon:  # the scene has no other contacts than hoop-pole ones
                    self._free_steps = 0
                    continue
                self._free_steps += 1
                free_steps += 1
                if self._free_steps > loss_steps:
                    raise ValueError(f"contact lost: no hoop-pole contact for "
                                     f"{self._free_steps * dt * 1e3:.1f} ms")
            self._last = self._read_state(self._last.q[:5], free_steps * dt)
        except ValueError as error:
            self._stopped = str(error)
            return PlantStep(self._last.q, self._last.nu, self._stopped)
        return self._last

    def _read_state(self, reference: np.ndarray, contact_free_time: float) -> PlantStep:
        """MuJoCo's current state as the model's (gamma and theta on the branch nearest the
        q_c `reference`), with the diagnostics; ValueError with the reason if it is no
        contact configuration of the model."""
        world, model = self.world, self.model
        hoop, pole = world.hoop_state(), world.pole_state()
        height = float(pole.R[:, 2] @ (hoop.o - pole.o))  # along the pole axis [m]
        if abs(height) > 0.5 * model.params.l_p:
            end = "lower" if height < 0.0 else "upper"
            raise ValueError(f"hoop centre past the pole's {end} end ({height:+.4f} m from "
                             "the pole's centre along its axis)")
        q_p, qp_dot = world.pole_coordinates()
        try:
            q, nu = model_state_from_bodies(model, hoop, pole, q_p, qp_dot,
                                            reference=reference, tol=self.pose_tolerance)
        except ValueError as error:
            raise ValueError(f"inverse kinematics: {error}") from None
        violation = model.geometric_violation(q)
        if violation is not None:
            raise ValueError(violation)
        contacts = world.contact_diagnostics()
        values = (contacts.max_slip_speed, contacts.max_abs_spin, contacts.normal_force,
                  float(contacts.penetration.max(initial=0.0)), float(contacts.count),
                  contact_free_time)
        return PlantStep(q, nu, None, dict(zip(DIAGNOSTICS, values, strict=True)))
