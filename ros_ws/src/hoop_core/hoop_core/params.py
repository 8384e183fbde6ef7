"""Physical parameters of the hoop and the pole (paper Table I, SPEC §4).

All lengths in metres, masses in kilograms, gravity in m/s^2.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace

# Pole configurations (SPEC §1): name -> names of the pole coordinates q_p, in order.
POLE_DOFS: dict[str, tuple[str, ...]] = {
    "xy_rxry": ("x", "y", "alpha1", "alpha2"),
    "xyz": ("x", "y", "z"),
    "rxry": ("alpha1", "alpha2"),
    "xy_rxry_z": ("x", "y", "z", "alpha1", "alpha2"),
    "full": ("x", "y", "z", "alpha1", "alpha2", "alpha3"),
}

CONTACT_COORDS: tuple[str, ...] = ("gamma", "psi", "z_o", "theta", "phi")  # q_c, SPEC §1
HOOP_COORDS: tuple[str, ...] = ("gamma", "psi")  # q_h


def pole_coordinate_names(pole_dofs: str) -> tuple[str, ...]:
    """Names of q_p for a pole configuration; raises ValueError for an unknown one."""
    try:
        return POLE_DOFS[pole_dofs]
    except KeyError:
        raise ValueError(
            f"unknown pole_dofs {pole_dofs!r}; expected one of {sorted(POLE_DOFS)}"
        ) from None


@dataclass(frozen=True)
class Params:
    """Hoop and pole parameters.

    m_h: hoop mass [kg]; m_p: pole (apparent) mass [kg]; l_h: hoop major radius [m];
    r_h: hoop tube radius [m]; r_p: pole radius [m]; l_p: pole length [m];
    g0: gravity [m/s^2], acting along -z of the world.
    The pole is a solid cylinder, the hoop a thin torus (SPEC §1).
    """

    m_h: float = 0.05
    m_p: float = 10.0
    l_h: float = 0.3
    r_h: float = 0.005
    r_p: float = 0.025
    l_p: float = 0.7
    g0: float = 9.81

    @classmethod
    def paper(cls) -> Params:
        """Table I of the paper."""
        return cls()

    def __post_init__(self) -> None:
        for name, value in asdict(self).items():
            if not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"parameter {name} must be a finite number, got {value!r}")
            if name != "g0" and value <= 0.0:
                raise ValueError(f"parameter {name} must be positive, got {value}")
        if self.g0 < 0.0:
            raise ValueError(f"parameter g0 must be non-negative, got {self.g0}")
        if self.l_h <= self.r_p:
            raise ValueError(
                f"hoop radius l_h ({self.l_h} m) must exceed the pole radius r_p ({self.r_p} m)"
            )

    def with_changes(self, **changes: float) -> Params:
        """A copy with some parameters changed (validated again)."""
        return replace(self, **changes)

    # Inertias (SPEC §1), about the body's centre of mass, in its own frame.
    @property
    def hoop_axial_inertia(self) -> float:
        """Hoop inertia about its symmetry axis [kg m^2]."""
        return self.m_h * (self.l_h**2 + 0.75 * self.r_h**2)

    @property
    def hoop_diametral_inertia(self) -> float:
        """Hoop inertia about a diameter [kg m^2]."""
        return self.m_h * (0.5 * self.l_h**2 + 0.625 * self.r_h**2)

    @property
    def pole_axial_inertia(self) -> float:
        """Solid-cylinder inertia about the pole axis z_p [kg m^2]."""
        return 0.5 * self.m_p * self.r_p**2

    @property
    def pole_transverse_inertia(self) -> float:
        """Solid-cylinder inertia about an axis through the centre, normal to z_p [kg m^2]."""
        return self.m_p * (3.0 * self.r_p**2 + self.l_p**2) / 12.0

    @property
    def min_contact_theta_dot(self) -> float:
        """sqrt(g0 / l_h): the minimum spin rate for contact, paper (46) [rad/s]."""
        return math.sqrt(self.g0 / self.l_h)
