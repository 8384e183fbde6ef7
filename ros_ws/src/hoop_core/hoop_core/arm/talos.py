"""TALOS's left arm holding the pole (SPEC §5), with Pinocchio.

The arm comes from example-robot-data's `talos_reduced.urdf`: `arm_left_1_joint` ..
`arm_left_7_joint` free, every other joint locked at neutral, fixed base. The real pole
(a light solid cylinder) is rigidly attached to the end-effector frame
`gripper_left_base_link`, its axis along the gripper's z axis (vertical at the nominal
posture), its centre of mass `com_above_grasp` above the grasp point (the gripper
frame's origin) along that axis.

Frames (SPEC §1 conventions, SI units, angles in rad):

- w, the world: TALOS's `base_link`, z up, gravity -g0 z_w;
- g, `gripper_left_base_link`;
- p, the pole frame `pole`: origin at the pole's centre of mass, z_p along g's z axis,
  x_p and y_p turned about z_p so that R_wp = I at the nominal posture;
- the hoop model's world: origin o_ref at the reference pole centre of mass (p at the
  nominal posture), axes of w.

Pole coordinates s = [x, y, z, alpha1, alpha2, alpha3] (SPEC §1's `full` pole, in its
order): o_p - o_ref = (x, y, z) in w and R_wp = Rx(alpha1) Ry(alpha2) Rz(alpha3). The
`xy_rxry` model's q_p is s[MODEL_INDEX]; z and alpha3 (the pole's spin about its axis)
are residuals the model does not control (s[RESIDUAL_INDEX]).

Twists and wrenches at the pole frame are Pinocchio's LOCAL_WORLD_ALIGNED ones: [linear
velocity of the pole's centre of mass; angular velocity], and [force; moment about the
pole's centre of mass], all in world axes.
"""

from __future__ import annotations

import math
import os
import site
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from hoop_core.kinematics import pole_pose
from hoop_core.model import check_vector

ARM_JOINTS: tuple[str, ...] = tuple(f"arm_left_{i}_joint" for i in range(1, 8))
GRIPPER_FRAME = "gripper_left_base_link"
POLE_FRAME = "pole"
# SPEC §5: gripper z axis about vertical, in front of the body, good manipulability,
# gravity torques under half their limits [rad].
SPEC_POSTURE: tuple[float, ...] = (-1.068, 1.007, -0.852, -1.563, -1.583, -0.685, -0.598)
MODEL_INDEX = np.array([0, 1, 3, 4])  # s -> q_p of the xy_rxry model
RESIDUAL_INDEX = np.array([2, 5])  # s -> (z, alpha3), not controlled by the model
GRASP_NAMES: tuple[str, ...] = ("lower_end", "com", "near_top")
_URDF_IN_SHARE = Path("example-robot-data/robots/talos_data/robots/talos_reduced.urdf")
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def find_talos_urdf() -> Path:
    """Path of example-robot-data's talos_reduced.urdf.

    Looked up in order: $TALOS_URDF; the cmeel prefix of this Python's site-packages
    (the pip wheel `example-robot-data`); the share folders of $AMENT_PREFIX_PATH and
    $CMAKE_PREFIX_PATH; /opt/openrobots/share. Raises FileNotFoundError naming them.
    """
    candidates = [Path(os.environ["TALOS_URDF"])] if os.environ.get("TALOS_URDF") else []
    shares = [Path(p) / "cmeel.prefix" / "share" for p in site.getsitepackages()]
    for variable in ("AMENT_PREFIX_PATH", "CMAKE_PREFIX_PATH"):
        shares += [Path(p) / "share" for p in os.environ.get(variable, "").split(os.pathsep) if p]
    shares.append(Path("/opt/openrobots/share"))
    candidates += [share / _URDF_IN_SHARE for share in shares]
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    raise FileNotFoundError(
        "talos_reduced.urdf (example-robot-data) not found; tried "
        + ", ".join(str(c) for c in candidates)
    )


def grasp_offset(grasp: str, length: float = 0.7, z_contact: float = 0.3,
                 clearance: float = 0.05) -> float:
    """com_above_grasp [m] for a named grasp along a pole of `length` [m].

    lower_end: length / 2 (the hoop turns above the hand); com: 0; near_top: the hand
    `clearance` [m] above the hoop's contact height z_contact [m] (measured from the
    pole's centre of mass along z_p), i.e. -(z_contact + clearance).
    """
    offsets = {"lower_end": 0.5 * length, "com": 0.0, "near_top": -(z_contact + clearance)}
    try:
        return offsets[grasp]
    except KeyError:
        raise ValueError(f"unknown grasp {grasp!r}; expected one of {GRASP_NAMES}") from None


@dataclass(frozen=True)
class PoleMount:
    """The real pole in the gripper: a solid cylinder.

    mass [kg], radius [m], length [m]; com_above_grasp [m]: the pole's centre of mass
    along z_p from the grasp point (the origin of `gripper_left_base_link`): length / 2
    holds the pole at its lower end, 0 at its centre, negative values below the hand.
    """

    mass: float = 0.5
    radius: float = 0.025
    length: float = 0.7
    com_above_grasp: float = 0.35

    def __post_init__(self) -> None:
        for name in ("mass", "radius", "length"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"pole {name} must be positive, got {value}")
        if not (math.isfinite(self.com_above_grasp)
                and abs(self.com_above_grasp) <= 0.5 * self.length + 1e-12):
            raise ValueError(
                f"com_above_grasp ({self.com_above_grasp} m) must lie within half the pole "
                f"length ({0.5 * self.length} m): the grasp must be on the pole"
            )


@dataclass(frozen=True)
class PoleState:
    """Pole coordinates s and rates s_dot (module docstring) [m, rad, m/s, rad/s]."""

    s: np.ndarray
    s_dot: np.ndarray

    @property
    def q_p(self) -> np.ndarray:
        """[x, y, alpha1, alpha2]: the xy_rxry model's pole coordinates."""
        return self.s[MODEL_INDEX]

    @property
    def qp_dot(self) -> np.ndarray:
        """Rates of q_p."""
        return self.s_dot[MODEL_INDEX]

    @property
    def residual(self) -> np.ndarray:
        """[z, alpha3]: the directions the xy_rxry model does not control."""
        return self.s[RESIDUAL_INDEX]

    @property
    def residual_dot(self) -> np.ndarray:
        """Rates of the residuals."""
        return self.s_dot[RESIDUAL_INDEX]


def euler_xyz(R: np.ndarray) -> np.ndarray:
    """(alpha1, alpha2, alpha3) with R = Rx(alpha1) Ry(alpha2) Rz(alpha3), |alpha2| <= pi/2."""
    r = R.tolist()
    return np.array([
        math.atan2(-r[1][2], r[2][2]),
        math.asin(max(-1.0, min(1.0, r[0][2]))),
        math.atan2(-r[0][1], r[0][0]),
    ])


def euler_xyz_rate_matrix(angles: np.ndarray) -> np.ndarray:
    """E (3 x 3) with the world angular velocity w = E d/dt(alpha1, alpha2, alpha3).

    Columns: e_x, Rx(alpha1) e_y, Rx(alpha1) Ry(alpha2) e_z; singular at |alpha2| = pi/2.
    """
    c1, s1 = math.cos(angles[0]), math.sin(angles[0])
    c2, s2 = math.cos(angles[1]), math.sin(angles[1])
    return np.array([[1.0, 0.0, s2], [0.0, c1, -s1 * c2], [0.0, s1, c1 * c2]])


def euler_xyz_rates(angles: np.ndarray, w: np.ndarray) -> np.ndarray:
    """E^-1 w: the angle rates [rad/s] for the world angular velocity w [rad/s]."""
    c1, s1 = math.cos(angles[0]), math.sin(angles[0])
    c2, s2 = math.cos(angles[1]), math.sin(angles[1])
    wx, wy, wz = w.tolist()
    rate3 = (c1 * wz - s1 * wy) / c2
    return np.array([wx - s2 * rate3, c1 * wy + s1 * wz, rate3])


def euler_xyz_rate_bias(angles: np.ndarray, rates: np.ndarray) -> np.ndarray:
    """(d/dt E) rates [rad/s^2]: w_dot = E angles_dd + this (see euler_xyz_rate_matrix).

    d/dt of E's columns: 0, (a1' e_x) x Rx e_y, (a1' e_x + a2' Rx e_y) x Rx Ry e_z.
    """
    c1, s1 = math.cos(angles[0]), math.sin(angles[0])
    c2, s2 = math.cos(angles[1]), math.sin(angles[1])
    d1, d2, d3 = rates.tolist()
    return np.array([
        d3 * d2 * c2,
        -d2 * d1 * s1 + d3 * (d2 * s1 * s2 - d1 * c1 * c2),
        d2 * d1 * c1 - d3 * (d1 * s1 * c2 + d2 * c1 * s2),
    ])


def wrench_about(force: np.ndarray, point: np.ndarray, centre: np.ndarray,
                 moment: np.ndarray | None = None) -> np.ndarray:
    """[force; moment about `centre`] of a force [N] applied at `point` [m] plus a pure
    moment [N m]; all vectors in the same (world) axes."""
    total = np.cross(np.asarray(point) - np.asarray(centre), force)
    if moment is not None:
        total = total + moment
    return np.concatenate([force, total])


@dataclass(frozen=True)
class IkResult:
    """Inverse kinematics: q [rad], the final pose error (norm of log6) and iterations."""

    q: np.ndarray
    error: float
    iterations: int


class TalosArm:
    """TALOS's left arm with the pole rigidly in the gripper (module docstring for frames).

    model / data: the 7-dof Pinocchio model (arm, locked rest of TALOS, gripper, pole);
    q_nominal [rad]: the SPEC §5 posture refined so that the gripper z axis is exactly
    vertical (the model's q_p = 0); reference: the pole frame's placement there.
    Limits from the URDF: lower / upper [rad], velocity_limit [rad/s], effort_limit [N m].
    """

    nq = 7

    def __init__(self, mount: PoleMount | None = None,
                 posture: tuple[float, ...] | np.ndarray = SPEC_POSTURE, g0: float = 9.81,
                 urdf: Path | None = None) -> None:
        self.mount = mount or PoleMount()
        full = pin.buildModelFromUrdf(str(urdf or find_talos_urdf()))
        missing = [name for name in ARM_JOINTS if not full.existJointName(name)]
        if missing or not full.existFrame(GRIPPER_FRAME):
            raise ValueError(f"URDF lacks {missing or GRIPPER_FRAME}: use talos_reduced.urdf")
        keep = {full.getJointId(name) for name in ARM_JOINTS}
        locked = [j for j in range(1, full.njoints) if j not in keep]
        model = pin.buildReducedModel(full, locked, pin.neutral(full))
        model.gravity = pin.Motion(np.array([0.0, 0.0, -g0]), np.zeros(3))
        self.gripper_frame = model.getFrameId(GRIPPER_FRAME)
        self.q_nominal = _vertical_gripper_posture(
            model, self.gripper_frame, check_vector(posture, self.nq, "posture"))
        # Attach the pole: z_p = gripper z, R_wp = I at the nominal posture.
        data = model.createData()
        pin.framesForwardKinematics(model, data, self.q_nominal)
        gripper = model.frames[self.gripper_frame]
        R_gp = data.oMf[self.gripper_frame].rotation.T
        joint_to_pole = gripper.placement * pin.SE3(
            R_gp, np.array([0.0, 0.0, self.mount.com_above_grasp]))
        m = self.mount
        model.appendBodyToJoint(
            gripper.parentJoint, pin.Inertia.FromCylinder(m.mass, m.radius, m.length),
            joint_to_pole)
        self.pole_frame = model.addFrame(pin.Frame(
            POLE_FRAME, gripper.parentJoint, self.gripper_frame, joint_to_pole,
            pin.FrameType.OP_FRAME))
        self.model = model
        self.data = model.createData()
        self.joint_names = tuple(model.names[1:])
        self.lower = model.lowerPositionLimit.copy()
        self.upper = model.upperPositionLimit.copy()
        self.velocity_limit = model.velocityLimit.copy()
        self.effort_limit = model.effortLimit.copy()
        self.reference = self.forward_kinematics(self.q_nominal)

    # ---- kinematics -------------------------------------------------------------------
    def forward_kinematics(self, q: np.ndarray) -> pin.SE3:
        """World placement of the pole frame (origin at the pole's centre of mass)."""
        q = check_vector(q, self.nq, "q")
        pin.framesForwardKinematics(self.model, self.data, q)
        return pin.SE3(self.data.oMf[self.pole_frame])

    def gripper_placement(self, q: np.ndarray) -> pin.SE3:
        """World placement of `gripper_left_base_link`."""
        q = check_vector(q, self.nq, "q")
        pin.framesForwardKinematics(self.model, self.data, q)
        return pin.SE3(self.data.oMf[self.gripper_frame])

    def pole_jacobian(self, q: np.ndarray) -> np.ndarray:
        """6 x 7 Jacobian of the pole twist [v_com; w] in world axes (LOCAL_WORLD_ALIGNED)."""
        q = check_vector(q, self.nq, "q")
        return pin.computeFrameJacobian(self.model, self.data, q, self.pole_frame, _LWA)

    def coordinates(self, placement: pin.SE3) -> np.ndarray:
        """Pole coordinates s (6) of a world placement of the pole frame."""
        s = np.empty(6)
        s[:3] = placement.translation - self.reference.translation
        s[3:] = euler_xyz(placement.rotation)
        return s

    def placement(self, s: np.ndarray) -> pin.SE3:
        """World placement of the pole frame at pole coordinates s (inverse of coordinates)."""
        R, o = pole_pose(check_vector(s, 6, "s"), "full")
        return pin.SE3(R, o + self.reference.translation)

    def pole_state(self, q: np.ndarray, v: np.ndarray) -> PoleState:
        """Pole coordinates and their rates from the arm state (q [rad], v [rad/s])."""
        q, v = check_vector(q, self.nq, "q"), check_vector(v, self.nq, "v")
        J = self.pole_jacobian(q)  # also updates data.oMf
        s = self.coordinates(self.data.oMf[self.pole_frame])
        return PoleState(s=s, s_dot=twist_to_rates(s, J @ v))

    def pole_acceleration(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """s_dd (6) [m/s^2, rad/s^2] for the joint acceleration a [rad/s^2]."""
        q, v = check_vector(q, self.nq, "q"), check_vector(v, self.nq, "v")
        a = check_vector(a, self.nq, "a")
        pin.forwardKinematics(self.model, self.data, q, v, a)
        pin.updateFramePlacements(self.model, self.data)
        twist = pin.getFrameVelocity(self.model, self.data, self.pole_frame, _LWA).vector
        accel = pin.getFrameClassicalAcceleration(
            self.model, self.data, self.pole_frame, _LWA).vector
        s = self.coordinates(self.data.oMf[self.pole_frame])
        return accel_to_coordinates(s, twist_to_rates(s, twist), accel)

    def manipulability(self, q: np.ndarray) -> float:
        """Yoshikawa's sqrt(det(J J^T)) of the pole-frame Jacobian (6 x 7, metres and
        radians mixed: compare values, e.g. with the nominal posture's)."""
        J = self.pole_jacobian(q)
        return float(math.sqrt(max(0.0, np.linalg.det(J @ J.T))))

    def inverse_kinematics(self, target: pin.SE3, q_start: np.ndarray,
                           posture: np.ndarray | None = None, tol: float = 1e-10,
                           max_iterations: int = 50, damping: float = 1e-6,
                           posture_gain: float = 0.2) -> IkResult:
        """q placing the pole frame at `target` (world), by damped least squares from
        q_start (warm start), the arm's self-motion pulled towards `posture` (default
        q_nominal) in the task's null space. Joint limits are not enforced: check them."""
        q = check_vector(q_start, self.nq, "q_start").copy()
        posture = self.q_nominal if posture is None else posture
        model, data = self.model, self.data
        damped = damping**2 * np.eye(6)
        error = math.inf
        for iteration in range(max_iterations + 1):
            pin.framesForwardKinematics(model, data, q)
            err = pin.log6(data.oMf[self.pole_frame].actInv(target)).vector
            error = float(np.linalg.norm(err))
            if error < tol or iteration == max_iterations:
                break
            J = pin.computeFrameJacobian(model, data, q, self.pole_frame, pin.LOCAL)
            gram = J @ J.T + damped
            pull = posture_gain * (posture - q)
            q += J.T @ np.linalg.solve(gram, err - J @ pull) + pull
        return IkResult(q=q, error=error, iterations=iteration)

    # ---- dynamics ----------------------------------------------------------------------
    def forward_dynamics(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray,
                         hoop_wrench: np.ndarray | None = None) -> np.ndarray:
        """Joint accelerations [rad/s^2] (ABA) under the joint torques tau [N m] and an
        external wrench on the pole [force; moment about its centre of mass] (world axes)."""
        q, v = check_vector(q, self.nq, "q"), check_vector(v, self.nq, "v")
        tau = check_vector(tau, self.nq, "tau")
        if hoop_wrench is not None:
            tau = tau + self.pole_jacobian(q).T @ check_vector(hoop_wrench, 6, "hoop_wrench")
        return pin.aba(self.model, self.data, q, v, tau).copy()

    def gravity_torque(self, q: np.ndarray) -> np.ndarray:
        """Joint torques [N m] holding the arm and the pole still at q."""
        q = check_vector(q, self.nq, "q")
        return pin.computeGeneralizedGravity(self.model, self.data, q).copy()


def twist_to_rates(s: np.ndarray, twist: np.ndarray) -> np.ndarray:
    """s_dot (6) from the pole twist [v_com; w] (world axes) at coordinates s."""
    return np.concatenate([twist[:3], euler_xyz_rates(s[3:], twist[3:])])


def rates_to_twist(s: np.ndarray, s_dot: np.ndarray) -> np.ndarray:
    """The pole twist [v_com; w] (world axes) for coordinates s and rates s_dot."""
    return np.concatenate([s_dot[:3], euler_xyz_rate_matrix(s[3:]) @ s_dot[3:]])


def accel_to_coordinates(s: np.ndarray, s_dot: np.ndarray, accel: np.ndarray) -> np.ndarray:
    """s_dd (6) from the pole's classical acceleration [a_com; w_dot] (world axes)."""
    bias = euler_xyz_rate_bias(s[3:], s_dot[3:])
    return np.concatenate([accel[:3], euler_xyz_rates(s[3:], accel[3:] - bias)])


def coordinates_to_accel(s: np.ndarray, s_dot: np.ndarray, s_dd: np.ndarray) -> np.ndarray:
    """The pole's classical acceleration [a_com; w_dot] (world axes) for s, s_dot, s_dd."""
    c1, s1 = math.cos(s[3]), math.sin(s[3])
    c2, s2 = math.cos(s[4]), math.sin(s[4])
    bx, by, bz = euler_xyz_rate_bias(s[3:], s_dot[3:]).tolist()
    ax, ay, az, dd1, dd2, dd3 = s_dd.tolist()
    return np.array([ax, ay, az, dd1 + s2 * dd3 + bx, c1 * dd2 - s1 * c2 * dd3 + by,
                     s1 * dd2 + c1 * c2 * dd3 + bz])


def _vertical_gripper_posture(model: pin.Model, gripper_frame: int, q: np.ndarray,
                              iterations: int = 20) -> np.ndarray:
    """The posture nearest q (least-squares steps) with the gripper z axis exactly vertical."""
    data = model.createData()
    q = q.copy()
    for _ in range(iterations):
        pin.framesForwardKinematics(model, data, q)
        tilt = np.cross(data.oMf[gripper_frame].rotation[:, 2], np.array([0.0, 0.0, 1.0]))
        if np.linalg.norm(tilt) < 1e-14:
            break
        J = pin.computeFrameJacobian(model, data, q, gripper_frame, _LWA)
        q += np.linalg.pinv(J[3:5]) @ tilt[:2]
    return q
