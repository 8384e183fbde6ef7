"""Closed-form kinematics of SPEC §1: pole pose, contact frame, hoop pose.

Frames: w is the world (z up), p the pole frame (origin at the pole's centre of mass,
z_p along the pole). Vectors named `*_p` are expressed in the pole frame, `*_w` in the
world. Angles in radians, lengths in metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hoop_core.params import Params, pole_coordinate_names


def rot_x(a: float) -> np.ndarray:
    """Rotation matrix about x by angle a [rad]."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> np.ndarray:
    """Rotation matrix about y by angle a [rad]."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> np.ndarray:
    """Rotation matrix about z by angle a [rad]."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rolling_rates(psi: float, phi: float, l_h: float, r_p: float) -> tuple[float, float, float]:
    """Rates of (theta, z_o, phi) per unit gamma_dot: the rolling constraints (3)-(5)."""
    return l_h * math.cos(phi) / r_p, -l_h * math.sin(phi), -math.sin(psi)


def pole_pose(q_p: np.ndarray, pole_dofs: str) -> tuple[np.ndarray, np.ndarray]:
    """World pose (R_wp, o_p) of the pole frame for pole coordinates q_p (SPEC §1 table).

    R_wp = Rx(alpha1) Ry(alpha2) (38) [Rz(alpha3)] maps pole-frame vectors to the world;
    o_p is the pole's centre of mass [m].
    """
    names = pole_coordinate_names(pole_dofs)
    values = dict(zip(names, np.asarray(q_p, dtype=float), strict=True))
    o_p = np.array([values.get("x", 0.0), values.get("y", 0.0), values.get("z", 0.0)])
    rotation = rot_x(values.get("alpha1", 0.0)) @ rot_y(values.get("alpha2", 0.0))
    if "alpha3" in values:
        rotation = rotation @ rot_z(values["alpha3"])
    return rotation, o_p


@dataclass(frozen=True)
class ContactFrame:
    """The contact geometry of SPEC §1, every vector in the pole frame.

    c: contact point [m]; x_c: outward pole normal; y_c: hoop tangent; z_c = x_c x y_c;
    u: unit vector from the contact to the hoop centre; o_h: hoop centre [m];
    z_h: hoop symmetry axis.
    """

    c: np.ndarray
    x_c: np.ndarray
    y_c: np.ndarray
    z_c: np.ndarray
    u: np.ndarray
    o_h: np.ndarray
    z_h: np.ndarray


def contact_frame(q_c: np.ndarray, params: Params) -> ContactFrame:
    """Contact geometry in the pole frame from q_c = [gamma, psi, z_o, theta, phi]."""
    _, psi, z_o, theta, phi = (float(v) for v in q_c[:5])
    ct, st = np.cos(theta), np.sin(theta)
    x_c = np.array([ct, st, 0.0])
    e_theta = np.array([-st, ct, 0.0])
    e_z = np.array([0.0, 0.0, 1.0])
    y_c = np.cos(phi) * e_theta - np.sin(phi) * e_z
    z_c = np.sin(phi) * e_theta + np.cos(phi) * e_z
    c = np.array([params.r_p * ct, params.r_p * st, z_o])
    u = -np.cos(psi) * x_c + np.sin(psi) * z_c
    return ContactFrame(
        c=c, x_c=x_c, y_c=y_c, z_c=z_c, u=u, o_h=c + params.l_h * u, z_h=np.cross(u, y_c)
    )


def hoop_rotation_in_pole(q_c: np.ndarray, params: Params) -> np.ndarray:
    """Orientation R_ph of the hoop body frame in the pole frame.

    Hoop body frame: z_h the symmetry axis; at gamma = 0, x_h = -u (towards the
    contact); gamma turns the hoop about z_h.
    """
    frame = contact_frame(q_c, params)
    x0 = -frame.u
    y0 = np.cross(frame.z_h, x0)
    gamma = float(q_c[0])
    x_h = np.cos(gamma) * x0 + np.sin(gamma) * y0
    y_h = -np.sin(gamma) * x0 + np.cos(gamma) * y0
    return np.column_stack([x_h, y_h, frame.z_h])
