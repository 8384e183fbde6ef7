"""The paper's controller (§III): NPFL with the null-space projector, backstepping for the
hoop, periodic LQR for the pole. Two variants (SPEC §7):

- `paper`: the law as printed: f_psi with xi_1 unsaturated, the LQR designed on the
  printed linearization (P_h u_p external) with Gamma as printed, gain looked up by time;
- `default`: the working law: xi_1 saturated in f_psi (§7.1), LQR on the exact zero
  dynamics with Gamma / 100 (§7.2), gain looked up by the measured theta (§7.4).
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field, replace

import numpy as np

from hoop_core.control.backstepping import BacksteppingGains, backstepping_law
from hoop_core.control.capture import (
    CaptureConfig,
    ContactGuard,
    LqrHandover,
    ReferenceGovernor,
)
from hoop_core.control.npfl import (
    npfl_u_p,
    pole_input,
    projector,
    reduce_hoop_dynamics,
    solve_spd,
)
from hoop_core.control.pole_lqr import PoleLqrDesign, PoleStabilizer
from hoop_core.model import HoopPoleModel

CONTROLLER_VARIANTS = ("default", "paper")


def paper_gamma_dot_d(r_p: float, l_h: float) -> float:
    """gamma_dot_d = 4 pi r_p / l_h [rad/s] (SPEC §4): theta_dot_d = 4 pi rad/s."""
    return 4.0 * math.pi * r_p / l_h


@dataclass(frozen=True)
class ControllerConfig:
    """All the controller's choices. `nullspace=False` gives plain NPFL (u_q = 0);
    capture: the capture strategy (`control.capture`: reference governor and contact
    guard), None for the law alone."""

    backstepping: BacksteppingGains
    lqr: PoleLqrDesign = field(default_factory=PoleLqrDesign)
    nullspace: bool = True
    variant: str = "default"
    capture: CaptureConfig | None = None

    @classmethod
    def preset(cls, variant: str, gamma_dot_d: float, z_od: float = 0.3) -> ControllerConfig:
        """The `default` or `paper` variant (module docstring) for the given targets."""
        if variant == "default":
            return cls(BacksteppingGains(gamma_dot_d, z_od), PoleLqrDesign(), variant=variant)
        if variant == "paper":
            return cls(
                BacksteppingGains(gamma_dot_d, z_od, xi1_saturation=None),
                PoleLqrDesign(zero_dynamics="printed", gamma_scale=1.0, schedule="time"),
                variant=variant,
            )
        raise ValueError(f"unknown controller variant {variant!r}; use {CONTROLLER_VARIANTS}")

    def with_backstepping(self, **changes: object) -> ControllerConfig:
        """A copy with some backstepping gains changed."""
        return replace(self, backstepping=replace(self.backstepping, **changes))

    def with_lqr(self, **changes: object) -> ControllerConfig:
        """A copy with some LQR design choices changed."""
        return replace(self, lqr=replace(self.lqr, **changes))


@dataclass(frozen=True)
class ControlOutput:
    """One controller step: u [N, N m] on q_p, and its parts (10), (14), (22), (44)."""

    u: np.ndarray
    v_p: np.ndarray
    u_p: np.ndarray
    u_q: np.ndarray
    xi: np.ndarray
    eta: np.ndarray


class HoopController:
    """u(q, nu) for the model's pole coordinates; q, nu in SPEC §1 order.

    The hoop part of (q, nu) is the controller's estimate; the pole part is measured.
    """

    def __init__(self, model: HoopPoleModel, config: ControllerConfig) -> None:
        self.model = model
        self.config = config
        gains = config.backstepping
        self.stabilizer = (
            PoleStabilizer(model, gains.gamma_dot_d, gains.z_od, config.lqr)
            if config.nullspace
            else None
        )
        capture = config.capture
        # the capture's softer pole LQR, handed over to the law's once on the orbit
        self.capture_stabilizer = None
        if capture is not None and capture.lqr_gamma_scale is not None and config.nullspace:
            self.capture_stabilizer = PoleStabilizer(
                model, gains.gamma_dot_d, gains.z_od,
                replace(config.lqr, gamma_scale=capture.lqr_gamma_scale))
        self._start_capture()

    def _start_capture(self) -> None:
        """The capture strategy's run state, new: its reference governor, contact guard
        and LQR hand-over (None without the strategy)."""
        capture, gains = self.config.capture, self.config.backstepping
        self.governor = (None if capture is None
                         else ReferenceGovernor(gains.gamma_dot_d, gains.z_od, capture,
                                                gains.xi1_saturation))
        self.guard = (None if capture is None or not capture.guard
                      else ContactGuard(self.model, capture))
        self.handover = (None if self.capture_stabilizer is None
                         else LqrHandover(gains.gamma_dot_d, gains.z_od, capture))

    def fresh(self) -> HoopController:
        """A controller of this design for a new run: the designed pole stabilizers (whose
        output is a function of (t, q, nu) only) shared, the capture strategy's state
        new. What a study hands each trial instead of a new design (about 0.5 s of CPU)."""
        other = copy.copy(self)
        other._start_capture()
        return other

    def step(self, t: float, q: np.ndarray, nu: np.ndarray,
             gains: BacksteppingGains | None = None) -> ControlOutput:
        """The input at time t [s] for the state (q, nu); gains: the backstepping gains of
        this step (None: the config's; `hoop_core.control.degraded` softens them);
        raises HoopControlDomainError when the backstepping law is undefined, ValueError
        on bad input."""
        M_h, c_h, T_h, M_p, c_p = self.model.terms(q, nu)
        proj = projector(T_h)
        reduced = reduce_hoop_dynamics(M_h, c_h, T_h, M_p, c_p)
        gains = gains or self.config.backstepping
        if self.governor is not None:
            on_orbit = self.handover is not None and self.handover.on_orbit(q, nu)
            gamma_dot_ref, z_ref = self.governor.update(t, nu.item(0), q.item(2), on_orbit)
            gains = replace(gains, gamma_dot_d=gamma_dot_ref, z_od=z_ref,
                            xi1_saturation=self.governor.delta,
                            climb_saturation=self.governor.climb)
        # the capture's hand-over weight (1: the law's LQR and psi gain)
        w = 1.0 if self.handover is None else self.handover.update(t, q, nu)
        if w < 1.0 and self.config.capture.eta2_scale is not None:
            scale = self.config.capture.eta2_scale
            gains = replace(gains, k_eta2=gains.k_eta2 * (scale + (1.0 - scale) * w))
        hoop = backstepping_law(q[:5], nu[:2], gains, self.model.params.l_h)
        u_p = npfl_u_p(proj, reduced, hoop.v_p)  # (14)
        if self.stabilizer is None:
            u_q = np.zeros(self.model.m)
        else:
            x = np.concatenate([q[5:], nu[2:]])
            u_q = self.stabilizer.u_q(x, t, q.item(3))  # (44)
            if w < 1.0:
                u_q = w * u_q + (1.0 - w) * self.capture_stabilizer.u_q(x, t, q.item(3))
        u = pole_input(M_p, proj, u_p, u_q)  # (10)
        v_p = hoop.v_p
        if self.guard is not None:
            guarded = self.guard.apply(q, nu, u, (M_h, c_h, T_h, M_p, c_p))
            if guarded.active:
                # The parts of the applied u: qh_dd it gives (11), u_p (14) for that
                # qh_dd and u_q, so that (10) holds for them.
                u = guarded.u
                a = solve_spd(M_p, u)
                v_p = -np.linalg.solve(reduced.M_r, reduced.c_r + T_h.dot(a))
                u_p, u_q = proj.P_h.dot(a), proj.Q_h.dot(a)
        return ControlOutput(u=u, v_p=v_p, u_p=u_p, u_q=u_q, xi=hoop.xi, eta=hoop.eta)
