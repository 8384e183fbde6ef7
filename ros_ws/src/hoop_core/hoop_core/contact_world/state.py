"""Model state (q, nu) <-> world poses and twists of the hoop and the pole.

Frames and units: world w (z up), SI units. A `BodyState` is a rigid body's pose and
twist in the world: rotation R (body -> world), origin o [m] (for the hoop its ring
centre, for the pole its centre of mass: both bodies' centres of mass), linear velocity
v of that origin [m/s] and angular velocity w [rad/s], both in world coordinates.
The hoop body frame is the model's (`HoopPoleModel.hoop_pose_world`): z_h the symmetry
axis, x_h = -u at gamma = 0.

MuJoCo's freejoint layout: qpos = [position (3), quaternion w x y z (4)],
qvel = [linear velocity in the world (3), angular velocity in the body's local frame (3)].
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import pinocchio as pin

from hoop_core.estimation.inverse_kinematics import (
    contact_from_hoop_pose,
    contact_rates_from_twist,
)
from hoop_core.model import HoopPoleModel
from hoop_core.params import Params

# Distance [m] a MuJoCo hoop pose may sit off the model's contact manifold and still count
# as touching: the capsule polygon puts the ring centre between 55 um nearer to and 28 um
# farther from the pole than the smooth ring (N = 128, `scene`), plus the soft contact's
# few-micrometre penetration.
POSE_TOLERANCE = 2e-4


@dataclass(frozen=True)
class BodyState:
    """Pose and twist of a rigid body in the world (module docstring for the frames).

    R: rotation body -> world (3 x 3); o: origin [m]; v: velocity of the origin [m/s];
    w: angular velocity [rad/s]; vectors in world coordinates.
    """

    R: np.ndarray
    o: np.ndarray
    v: np.ndarray
    w: np.ndarray

    @staticmethod
    def at_rest(R: np.ndarray | None = None, o: np.ndarray | None = None) -> BodyState:
        """A body at rest at pose (R, o) (default: the world frame)."""
        return BodyState(
            R=np.eye(3) if R is None else np.asarray(R, dtype=float),
            o=np.zeros(3) if o is None else np.asarray(o, dtype=float),
            v=np.zeros(3),
            w=np.zeros(3),
        )


def model_body_states(
    model: HoopPoleModel, q: np.ndarray, nu: np.ndarray
) -> tuple[BodyState, BodyState]:
    """(hoop, pole) world states for the model state (q, nu), exactly, from Pinocchio.

    The tree's velocities are the constrained rates qdot = S(q) nu (3)-(5); the hoop's
    joint frame sits at the ring centre with the hoop frame's axes, the pole's at its
    centre of mass (both bodies are attached there with zero offset).
    """
    q, nu = model.check_state(q, nu)
    q_pin = q[model._pin_from_q]
    v_pin = model.qdot(q, nu)[model._pin_from_q]
    pin.forwardKinematics(model.pin_model, model.pin_data, q_pin, v_pin)
    hoop = _joint_state(model, model.pin_model.getJointId("gamma"))
    pole = _joint_state(model, model._pole_joint) if model.m else BodyState.at_rest()
    return hoop, pole


def _joint_state(model: HoopPoleModel, joint: int) -> BodyState:
    """World state of a joint frame after pin.forwardKinematics with velocities."""
    placement = model.pin_data.oMi[joint]
    twist = pin.getVelocity(
        model.pin_model, model.pin_data, joint, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    )
    return BodyState(
        R=placement.rotation.copy(),
        o=placement.translation.copy(),
        v=twist.linear.copy(),
        w=twist.angular.copy(),
    )


def freejoint_from_state(state: BodyState) -> tuple[np.ndarray, np.ndarray]:
    """(qpos (7), qvel (6)) of a MuJoCo freejoint whose body origin is the state's origin."""
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(state.R, dtype=float).ravel())
    qpos = np.concatenate([state.o, quat])
    qvel = np.concatenate([state.v, state.R.T @ state.w])
    return qpos, qvel


def state_from_freejoint(qpos: np.ndarray, qvel: np.ndarray) -> BodyState:
    """The world state of a body from its freejoint's qpos (7) and qvel (6)."""
    matrix = np.empty(9)
    quat = np.asarray(qpos[3:7], dtype=float)
    mujoco.mju_quat2Mat(matrix, quat / np.linalg.norm(quat))
    R = matrix.reshape(3, 3)
    return BodyState(
        R=R, o=np.array(qpos[:3], dtype=float), v=np.array(qvel[:3], dtype=float),
        w=R @ np.asarray(qvel[3:6], dtype=float),
    )


def hoop_energy(hoop: BodyState, params: Params) -> float:
    """Kinetic plus gravitational energy of the hoop [J] (potential zero at world z = 0),
    with the torus inertia of SPEC §1 about the ring centre."""
    inertia = np.array([params.hoop_diametral_inertia] * 2 + [params.hoop_axial_inertia])
    w_body = hoop.R.T @ hoop.w
    kinetic = 0.5 * params.m_h * float(hoop.v @ hoop.v) + 0.5 * float(w_body @ (inertia * w_body))
    return kinetic + params.m_h * params.g0 * float(hoop.o[2])


def model_state_from_bodies(
    model: HoopPoleModel,
    hoop: BodyState,
    pole: BodyState,
    q_p: np.ndarray,
    qp_dot: np.ndarray,
    reference: np.ndarray | None = None,
    tol: float = POSE_TOLERANCE,
) -> tuple[np.ndarray, np.ndarray]:
    """The model's (q, nu) from world states of hoop and pole (the backward direction).

    q_c from the hoop pose in the pole frame (`contact_from_hoop_pose`; tol [m]: distance
    allowed off the contact manifold; `reference`: a nearby q_c for the angles' branches),
    (gamma_dot, psi_dot) from the hoop's angular velocity relative to the pole, in the
    pole frame (`contact_rates_from_twist`). q_p, qp_dot: the pole coordinates and rates
    (for the driven pole, the MuJoCo joints'). Raises ValueError when the pose is not a
    contact configuration.
    """
    q_c = contact_from_hoop_pose(
        hoop.R, hoop.o, pole.R, pole.o, model.params, tol=tol, reference=reference
    )
    w_rel_p = pole.R.T @ (hoop.w - pole.w)
    gamma_dot, psi_dot = contact_rates_from_twist(q_c, w_rel_p, model.params)
    q = np.concatenate([q_c, np.asarray(q_p, dtype=float)])
    nu = np.concatenate([[gamma_dot, psi_dot], np.asarray(qp_dot, dtype=float)])
    return model.check_state(q, nu)
