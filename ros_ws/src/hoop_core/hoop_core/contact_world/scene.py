"""The MuJoCo scene of the hoop and the pole, its simulator, and contact diagnostics.

The pole is a capsule (or cylinder) of radius r_p whose cylindrical part spans the
pole's length l_p, centred on the pole frame's origin (its centre of mass) along z_p.
Either it is fixed in the world (pole frame = world frame: the locked pole), or it
carries one joint per pole coordinate of a `pole_dofs` configuration (SPEC §1: slides
along the world axes, then hinges giving R = Rx(alpha1) Ry(alpha2) [Rz(alpha3)]) and is
driven kinematically along a prescribed q_p(t): every step sets the joints' positions
and velocities and applies the force that gives the prescribed acceleration to joints
made almost infinitely heavy by a large armature, so the hoop cannot push the pole off
its path (relative error of order (m_p + hoop force / acceleration) / armature, reset
every step) while the contact still sees the pole's true velocity. A mocap body would not
do: MuJoCo's contacts see no velocity of a mocap body, so friction would oppose the pole's
motion.

A dynamic pole (`dynamic=True`) has the same joints without armature: a body of mass m_p
with the solid cylinder's inertia (`Params`), moved by the generalized forces set with
`apply_pole_forces` (SPEC §2's u, conjugate to q_p) and by the hoop's contact.

The hoop is a free body (freejoint) with the ring's mass and the torus inertia of SPEC §1
set explicitly (<inertial>), and a collision ring of `n_segments` capsules of radius
`tube_radius` in its x_h y_h plane. The model's ring has no tube and is smooth; the
capsule polygon is sized so that a pole rolling on its inner flats turns at the model's
rate theta_dot = (l_h / r_p) gamma_dot (planar case): the flats' distance from the pole
axis to the ring centre (the apothem of the pole axis' path) is
a = (l_h - r_p) pi / (N tan(pi / N)); along a flat the distance grows as a / cos(alpha)
towards the corners, from 55 um short of the model's l_h - r_p to 28 um beyond it
(N = 128). At each corner the path kinks by 2 pi / N: a brief double contact and a small
impact (slip peaks of a few mm/s). The hoop's energy falls by about 0.1 % in 0.5 s: a
tenth at the first touch, the rest shared by the corners' impacts and the soft contact.

World z is up, gravity -g0 z_w; SI units.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from hoop_core.contact_world.state import (
    POSE_TOLERANCE,
    BodyState,
    freejoint_from_state,
    model_state_from_bodies,
    state_from_freejoint,
)
from hoop_core.model import HoopPoleModel
from hoop_core.params import Params, pole_coordinate_names
from hoop_core.validation import require_finite

# MuJoCo joint (type, axis) of each pole coordinate (SPEC §1 table).
_POLE_JOINTS = {
    "x": ("slide", "1 0 0"),
    "y": ("slide", "0 1 0"),
    "z": ("slide", "0 0 1"),
    "alpha1": ("hinge", "1 0 0"),
    "alpha2": ("hinge", "0 1 0"),
    "alpha3": ("hinge", "0 0 1"),
}
CONDIMS = (1, 3, 4, 6)
POLE_SHAPES = ("capsule", "cylinder")


@dataclass(frozen=True)
class ContactWorldConfig:
    """Numerical and contact settings of the MuJoCo scene.

    n_segments: capsules in the hoop's collision ring; tube_radius [m]: their radius
    (the model's ring has none). condim: contact dimension, 4 = sliding friction plus
    torsional friction about the normal (pure rolling; 3 lets the hoop spin about the
    normal, 6 adds rolling friction). friction: sliding coefficient [-];
    torsional_friction [m] and rolling_friction [m]: MuJoCo's moment coefficients (torque
    per unit normal force). timestep [s]: at most solref[0] / 2 (MuJoCo would otherwise
    soften the contact silently). solref: (time constant [s], damping ratio [-]) of the
    contact; solimp: MuJoCo's impedance (d0, dwidth, width [m], midpoint, power).
    cone: "elliptic" or "pyramidal"; integrator: MuJoCo's integrator name.
    pole_shape: "capsule" (analytic capsule-capsule contact) or "cylinder".
    drive_armature [kg or kg m^2]: armature of the driven pole's joints.
    """

    n_segments: int = 128
    tube_radius: float = 1e-3
    condim: int = 4
    friction: float = 1.0
    torsional_friction: float = 0.1
    rolling_friction: float = 0.0
    timestep: float = 2.5e-4
    solref: tuple[float, float] = (5e-4, 1.0)
    solimp: tuple[float, float, float, float, float] = (0.9, 0.95, 0.001, 0.5, 2.0)
    cone: str = "elliptic"
    impratio: float = 1.0
    integrator: str = "implicitfast"
    pole_shape: str = "capsule"
    drive_armature: float = 1e6

    def __post_init__(self) -> None:
        if self.condim not in CONDIMS:
            raise ValueError(f"condim must be one of {CONDIMS}, got {self.condim}")
        if self.n_segments < 16:
            raise ValueError(f"n_segments must be at least 16, got {self.n_segments}")
        require_finite(self, ("tube_radius", "friction", "timestep", "drive_armature"))
        require_finite(self, ("torsional_friction", "rolling_friction"), strict=False)
        if self.timestep > 0.5 * self.solref[0] + 1e-15:
            raise ValueError(
                f"timestep ({self.timestep} s) must be at most half the contact time "
                f"constant solref[0] ({self.solref[0]} s)"
            )
        if self.cone not in ("elliptic", "pyramidal"):
            raise ValueError(f"cone must be elliptic or pyramidal, got {self.cone!r}")
        if self.pole_shape not in POLE_SHAPES:
            raise ValueError(f"pole_shape must be one of {POLE_SHAPES}, got {self.pole_shape!r}")


def ring_vertex_radius(params: Params, config: ContactWorldConfig) -> float:
    """Circumradius [m] of the capsule polygon's centreline (module docstring)."""
    n, rho = config.n_segments, config.tube_radius
    half = math.pi / n
    axis_distance = (params.l_h - params.r_p) * math.pi / (n * math.tan(half))
    return (axis_distance + params.r_p + rho) / math.cos(half)


def _fmt(values: object) -> str:
    return " ".join(f"{float(v):.17g}" for v in np.atleast_1d(values))


def build_mjcf(
    params: Params, config: ContactWorldConfig | None = None, pole_dofs: str | None = None,
    dynamic: bool = False,
) -> str:
    """The scene's MJCF text; pole_dofs None gives the locked pole (fixed in the world);
    dynamic: the pole's joints without the drive's armature (module docstring)."""
    config = config or ContactWorldConfig()
    armature = 0.0 if dynamic else config.drive_armature
    friction = (config.friction, config.torsional_friction, config.rolling_friction)
    contact = (
        f'condim="{config.condim}" friction="{_fmt(friction)}" solref="{_fmt(config.solref)}" '
        f'solimp="{_fmt(config.solimp)}"'
    )
    half_length = 0.5 * params.l_p
    pole_geom = (
        f'<geom name="pole" type="{config.pole_shape}" size="{_fmt([params.r_p, half_length])}" '
        f'{contact} rgba="0.6 0.6 0.7 1"/>'
    )
    if pole_dofs is None:
        pole = pole_geom
    else:
        joints = "\n      ".join(
            f'<joint name="pole_{name}" type="{_POLE_JOINTS[name][0]}" '
            f'axis="{_POLE_JOINTS[name][1]}" armature="{armature:.17g}" '
            'limited="false"/>'
            for name in pole_coordinate_names(pole_dofs)
        )
        inertia = [params.pole_transverse_inertia] * 2 + [params.pole_axial_inertia]
        pole = (
            f'<body name="pole">\n      {joints}\n'
            f'      <inertial pos="0 0 0" mass="{params.m_p:.17g}" '
            f'diaginertia="{_fmt(inertia)}"/>\n'
            f"      {pole_geom}\n    </body>"
        )
    radius = ring_vertex_radius(params, config)
    n = config.n_segments
    angles = 2.0 * math.pi * np.arange(n + 1) / n
    vertices = radius * np.column_stack([np.cos(angles), np.sin(angles), np.zeros(n + 1)])
    segments = "\n      ".join(
        f'<geom name="hoop_{k}" type="capsule" size="{config.tube_radius:.17g}" '
        f'fromto="{_fmt(np.concatenate([vertices[k], vertices[k + 1]]))}" {contact} '
        'rgba="0.9 0.4 0.1 1"/>'
        for k in range(n)
    )
    hoop_inertia = [params.hoop_diametral_inertia] * 2 + [params.hoop_axial_inertia]
    return f"""<mujoco model="hoop_pole_contact">
  <compiler angle="radian" inertiafromgeom="false"/>
  <option timestep="{config.timestep:.17g}" gravity="0 0 {-params.g0:.17g}"
          integrator="{config.integrator}" cone="{config.cone}" impratio="{config.impratio:.17g}"/>
  <worldbody>
    {pole}
    <body name="hoop">
      <freejoint name="hoop"/>
      <inertial pos="0 0 0" mass="{params.m_h:.17g}" diaginertia="{_fmt(hoop_inertia)}"/>
      {segments}
    </body>
  </worldbody>
</mujoco>
"""


@dataclass(frozen=True)
class ContactDiagnostics:
    """The hoop-pole contacts at one instant, one row per MuJoCo contact.

    position [m] (n, 3), world; normal (n, 3): the pole's outward normal x_c, world;
    force (n, 3) [N]: force of the pole on the hoop, world; slip (n, 3) [m/s]: velocity of
    the hoop's material point relative to the pole's, tangential part, world;
    normal_speed (n,) [m/s]: its normal part (separating > 0); spin (n,) [rad/s]: the
    hoop's angular velocity relative to the pole about x_c (zero for pure rolling);
    torsion (n,) [N m]: moment of the pole on the hoop about x_c (condim >= 4);
    penetration (n,) [m]: depth (positive when the geoms overlap).
    """

    position: np.ndarray
    normal: np.ndarray
    force: np.ndarray
    slip: np.ndarray
    normal_speed: np.ndarray
    spin: np.ndarray
    torsion: np.ndarray
    penetration: np.ndarray

    @property
    def count(self) -> int:
        """Number of contacts."""
        return int(self.position.shape[0])

    @property
    def normal_force(self) -> float:
        """Total normal force of the pole on the hoop [N]."""
        return float(np.einsum("ij,ij->", self.force, self.normal))

    @property
    def max_slip_speed(self) -> float:
        """Largest tangential slip speed over the contacts [m/s] (0 without contact)."""
        return float(np.linalg.norm(self.slip, axis=1).max(initial=0.0))

    @property
    def max_abs_spin(self) -> float:
        """Largest |relative spin about the normal| over the contacts [rad/s]."""
        return float(np.abs(self.spin).max(initial=0.0))


class ContactWorld:
    """A MuJoCo simulation of the hoop on the pole (module docstring).

    pole_dofs None: the pole is fixed in the world, its frame the world frame. Otherwise
    the pole follows the coordinates of that configuration, set by `drive_pole` before
    every step, or (dynamic) moves under the forces of `apply_pole_forces`.
    """

    def __init__(
        self,
        params: Params,
        config: ContactWorldConfig | None = None,
        pole_dofs: str | None = None,
        dynamic: bool = False,
    ) -> None:
        if dynamic and pole_dofs is None:
            raise ValueError("a dynamic pole needs pole_dofs (its joints)")
        self.params = params
        self.config = config or ContactWorldConfig()
        self.pole_dofs = pole_dofs
        self.dynamic = dynamic
        self.xml = build_mjcf(params, self.config, pole_dofs, dynamic)
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.data = mujoco.MjData(self.model)
        hoop_joint = self.model.joint("hoop")
        self._hoop_qpos = slice(int(hoop_joint.qposadr[0]), int(hoop_joint.qposadr[0]) + 7)
        self._hoop_qvel = slice(int(hoop_joint.dofadr[0]), int(hoop_joint.dofadr[0]) + 6)
        self.hoop_body = self.model.body("hoop").id
        self.pole_geom = self.model.geom("pole").id
        self.pole_body = int(self.model.geom_bodyid[self.pole_geom])
        names = () if pole_dofs is None else pole_coordinate_names(pole_dofs)
        self._pole_qpos = np.array(
            [self.model.joint(f"pole_{n}").qposadr[0] for n in names], dtype=int
        )
        self._pole_dof = np.array(
            [self.model.joint(f"pole_{n}").dofadr[0] for n in names], dtype=int
        )
        self._velocity = np.empty(6)
        self._force = np.empty(6)

    @property
    def time(self) -> float:
        """Simulated time [s]."""
        return float(self.data.time)

    def reset(self, hoop: BodyState, q_p: np.ndarray | None = None,
              qp_dot: np.ndarray | None = None) -> None:
        """Restart at time 0 with the hoop in state `hoop` and (driven pole) the pole at
        q_p with rates qp_dot (default zero); recomputes positions, contacts and forces."""
        mujoco.mj_resetData(self.model, self.data)
        qpos, qvel = freejoint_from_state(hoop)
        self.data.qpos[self._hoop_qpos] = qpos
        self.data.qvel[self._hoop_qvel] = qvel
        if self._pole_qpos.size:
            self.data.qpos[self._pole_qpos] = 0.0 if q_p is None else q_p
            self.data.qvel[self._pole_dof] = 0.0 if qp_dot is None else qp_dot
        mujoco.mj_forward(self.model, self.data)

    def drive_pole(self, q_p: np.ndarray, qp_dot: np.ndarray, qp_dd: np.ndarray) -> None:
        """Put the driven pole at q_p with rates qp_dot and acceleration qp_dd for the next
        step (SPEC §1 units: m, rad and their rates)."""
        if self.dynamic:
            raise RuntimeError("a dynamic pole is moved by apply_pole_forces, not driven")
        self.data.qpos[self._pole_qpos] = q_p
        self.data.qvel[self._pole_dof] = qp_dot
        self.data.qfrc_applied[self._pole_dof] = self.config.drive_armature * np.asarray(qp_dd)

    def apply_pole_forces(self, u: np.ndarray) -> None:
        """Hold the generalized forces u on the dynamic pole's joints (SPEC §1: forces [N]
        on the translations, torques [N m] conjugate to the angles) until changed."""
        if not self.dynamic:
            raise RuntimeError("only a dynamic pole takes forces (see drive_pole)")
        self.data.qfrc_applied[self._pole_dof] = u

    def step(self, n: int = 1) -> None:
        """Advance n MuJoCo steps of config.timestep."""
        mujoco.mj_step(self.model, self.data, n)

    def hoop_state(self) -> BodyState:
        """The hoop's world state (ring centre, hoop frame) from its freejoint."""
        return state_from_freejoint(
            self.data.qpos[self._hoop_qpos], self.data.qvel[self._hoop_qvel]
        )

    def pole_state(self) -> BodyState:
        """The pole frame's world state (at rest in the world frame for the locked pole)."""
        if self.pole_body == 0:
            return BodyState.at_rest()
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_comPos(self.model, self.data)
        mujoco.mj_comVel(self.model, self.data)
        mujoco.mj_objectVelocity(
            self.model, self.data, mujoco.mjtObj.mjOBJ_BODY, self.pole_body, self._velocity, 0
        )
        return BodyState(
            R=self.data.xmat[self.pole_body].reshape(3, 3).copy(),
            o=self.data.xpos[self.pole_body].copy(),
            v=self._velocity[3:].copy(),
            w=self._velocity[:3].copy(),
        )

    def pole_coordinates(self) -> tuple[np.ndarray, np.ndarray]:
        """(q_p, qp_dot) of the driven pole's joints (empty for the locked pole)."""
        return self.data.qpos[self._pole_qpos].copy(), self.data.qvel[self._pole_dof].copy()

    def model_state(
        self, model: HoopPoleModel, reference: np.ndarray | None = None,
        tol: float = POSE_TOLERANCE,
    ) -> tuple[np.ndarray, np.ndarray]:
        """The model's (q, nu) for the current MuJoCo state (`model_state_from_bodies`).

        A locked pole is the model's pole at q_p = 0, at rest; a driven pole must have the
        model's pole configuration. reference: a nearby q_c for the angles' branches;
        tol [m]: distance allowed off the contact manifold.
        """
        if self.pole_dofs is None:
            q_p = qp_dot = np.zeros(model.m)
        elif self.pole_dofs == model.pole_dofs:
            q_p, qp_dot = self.pole_coordinates()
        else:
            raise ValueError(f"the world's pole is {self.pole_dofs!r}, the model's "
                             f"{model.pole_dofs!r}")
        return model_state_from_bodies(model, self.hoop_state(), self.pole_state(), q_p,
                                       qp_dot, reference=reference, tol=tol)

    def contact_diagnostics(self) -> ContactDiagnostics:
        """Slip and spin at the hoop-pole contacts (`ContactDiagnostics`) in the current
        state (runs MuJoCo's forward pass)."""
        m, d = self.model, self.data
        mujoco.mj_forward(m, d)
        rows = []
        for i in range(d.ncon):
            contact = d.contact[i]
            g1, g2 = int(contact.geom[0]), int(contact.geom[1])
            if self.pole_geom not in (g1, g2):
                continue
            sign = 1.0 if g1 == self.pole_geom else -1.0  # frame normal: geom1 -> geom2
            frame = contact.frame.reshape(3, 3)
            normal = sign * frame[0]
            mujoco.mj_contactForce(m, d, i, self._force)
            # Force and moment on geom2 by geom1 in the contact frame: on the hoop the force
            # is `sign` times it; the moment about x_c = sign * frame normal is the same.
            force = sign * (frame.T @ self._force[:3])
            point = contact.pos.copy()
            v_hoop, w_hoop = self._point_velocity(self.hoop_body, point)
            v_pole, w_pole = self._point_velocity(self.pole_body, point)
            v_rel, w_rel = v_hoop - v_pole, w_hoop - w_pole
            speed = float(v_rel @ normal)
            rows.append((point, normal, force, v_rel - speed * normal, speed,
                         float(w_rel @ normal), float(self._force[3]), -float(contact.dist)))
        if not rows:
            empty = np.zeros((0, 3))
            return ContactDiagnostics(empty, empty, empty, empty, *(np.zeros(0),) * 4)
        columns = list(zip(*rows, strict=True))
        return ContactDiagnostics(*(np.array(column) for column in columns))

    def _point_velocity(self, body: int, point: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(velocity of the body's material point at `point`, angular velocity), world."""
        if body == 0:
            return np.zeros(3), np.zeros(3)
        mujoco.mj_objectVelocity(
            self.model, self.data, mujoco.mjtObj.mjOBJ_BODY, body, self._velocity, 0
        )
        w = self._velocity[:3].copy()
        arm = np.empty(3)  # w x (point - origin); mju_cross: np.cross is slow on 3-vectors
        mujoco.mju_cross(arm, w, point - self.data.xpos[body])
        return self._velocity[3:] + arm, w
