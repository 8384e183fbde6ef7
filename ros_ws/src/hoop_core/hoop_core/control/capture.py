"""Capture (issue #14, SPEC §8): bring a hand-launched hoop onto the orbit with a contact
that only pushes.

Two parts, used by `HoopController` when `ControllerConfig.capture` is set:

- `ReferenceGovernor`: the backstepping law's targets (gamma_dot_d, z_od of (16)-(18))
  start at the launch state and move towards the orbit's at bounded rates, and the
  saturation delta of xi_1 in f_psi (SPEC §7.1) grows from a small start to the law's, so
  that the law's error terms, and with them the accelerations it asks, stay small while
  the launch transient settles; optionally (the arm's strategy) the height terms of
  f_psi's numerator as a whole are saturated too, at a level that widens until it is
  removed (a nested saturation: what the height and phi errors may ask of psi bounded).
  Each reference moves monotonically and never passes its
  target (a start on the orbit, where the arm's strategy's hand-over band says so: at the
  targets at once). While the actuators cannot apply the law's input (TALOS's arm at a joint limit,
  the torque QP's nearest feasible motion: `ControlTick.applied`), `hold` keeps the
  references where they are over the next period (anti-wind-up: the law is static, only
  the references move, and they wait for the arm to catch up).
- `LqrHandover` (with `lqr_gamma_scale`): during the capture the pole LQR (44) is a
  softer design (Gamma of (45) times `lqr_gamma_scale` instead of the law's), which asks
  less of an arm at its limits while the hoop is caught; once the hoop has stayed within
  `handover_band` of the orbit's targets for `handover_settle`, the gain moves linearly
  to the law's own over `handover_time` (monotone: it never goes back; a start on the
  orbit has the law's at once). With `eta2_scale` the psi loop's gain k_eta2 of (22) is
  scaled during the capture and handed over with the same weight (`HoopController`).
- `ContactGuard`: the model's contact force on the hoop (`HoopPoleModel.contact_wrench`)
  is affine in the pole input u, F(u) = F(0) + dF/du u (the accelerations are affine in
  u, (1)-(2), and Newton-Euler on the hoop affine in the accelerations). When the law's u
  would make the contact pull (normal force below `normal_min`) or need more friction than
  `friction_max` (|F_t| / F_n, the cone replaced by an inscribed polygon), the guard
  applies the nearest u inside these bounds: a small QP (proxsuite), the distance
  measured on the accelerations it changes (the hoop's, weighted by `hoop_weight`, and
  the pole's). A slack keeps the QP feasible when no u satisfies the bounds.

Units: SI (rad/s, rad/s^2, m, N); u in the model's pole coordinates (forces [N], torques
[N m]). Measurements and the reasons for each choice: docs/capture.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hoop_core.control.npfl import solve_spd
from hoop_core.model import HoopPoleModel
from hoop_core.proxqp import proxqp
from hoop_core.validation import require_finite


@dataclass(frozen=True)
class CaptureConfig:
    """The capture strategy's settings.

    gamma_dot_rate [rad/s^2]: how fast the governor moves gamma_dot's reference from the
    launch rate to gamma_dot_d; z_rate [m/s]: the same for the height's reference (None:
    the target at once, the law's saturated xi_1 limits the climb);
    xi1_saturation_start [m]: the law's delta of delta tanh(xi_1 / delta) in f_psi at the
    start (None: the law's own from the start), moved to the law's own at
    xi1_saturation_rate [m/s] (a gentle climb while the launch transient settles);
    climb_saturation_start [m]: S of the nested saturation of f_psi's height terms,
    S tanh((k_xi1 xi_1 + k_xi2 xi_2) / S) (`BacksteppingGains.climb_saturation`: the
    demand of the height and phi errors on psi bounded, the psi loop's k_xi3 xi_3 not;
    None: off), widened at climb_saturation_rate [m/s] and removed (the law's f_psi) once
    it reaches climb_saturation_end [m];
    lqr_gamma_scale: the pole LQR's gamma_scale during the capture (None: the law's own
    design throughout); eta2_scale: k_eta2 of (22) times this during the capture, back to
    the law's with the LQR's hand-over weight w, k_eta2 (eta2_scale + (1 - eta2_scale) w)
    (a stiffer psi loop; None: the law's k_eta2 throughout; needs lqr_gamma_scale);
    handover_band: (|z_o - z_od| [m], |gamma_dot - gamma_dot_d| [rad/s], |psi| and |phi|
    [rad]) inside which the hoop counts as on the orbit;
    handover_settle [s]: how long it must stay inside before the hand-over to the law's
    LQR; handover_time [s]: the hand-over's duration (`LqrHandover`);
    hold_on_limit: the governor holds its references over each period whose input the
    actuators limited (`ReferenceGovernor.hold`); guard: apply the contact guard;
    normal_min [N]: the least normal force it keeps;
    friction_max: the largest friction ratio |F_t| / F_n it allows; facets: sides of the
    polygon inscribed in the friction cone; hoop_weight: weight of the hoop's
    accelerations against the pole's in the guard's distance; slack_weight [1/N^2]: the
    quadratic penalty on violating the bounds (a soft bound: the force is not fully
    controllable through u, and meeting the bounds exactly can need unbounded inputs:
    an exact penalty made the loop diverge, docs/capture.md).
    """

    gamma_dot_rate: float = 0.5
    z_rate: float | None = None
    xi1_saturation_start: float | None = 0.005
    xi1_saturation_rate: float = 0.01
    climb_saturation_start: float | None = None
    climb_saturation_rate: float = 0.05
    climb_saturation_end: float = 2.0
    lqr_gamma_scale: float | None = None
    eta2_scale: float | None = None
    handover_band: tuple[float, float, float] = (0.005, 0.02, 0.01)
    handover_settle: float = 1.0
    handover_time: float = 2.0
    hold_on_limit: bool = True
    guard: bool = True
    normal_min: float = 0.7
    friction_max: float = 0.42
    facets: int = 8
    hoop_weight: float = 100.0
    slack_weight: float = 1e6

    def __post_init__(self) -> None:
        require_finite(self, ("gamma_dot_rate", "xi1_saturation_rate", "climb_saturation_rate",
                              "climb_saturation_end", "normal_min", "friction_max",
                              "hoop_weight", "slack_weight"), what="capture")
        require_finite(self, ("handover_settle", "handover_time"), strict=False,
                       what="capture")
        if len(self.handover_band) != 3 or not all(
                math.isfinite(b) and b > 0.0 for b in self.handover_band):
            raise ValueError(f"capture handover_band must be three positive bounds, got "
                             f"{self.handover_band}")
        for name in ("z_rate", "xi1_saturation_start", "climb_saturation_start",
                     "lqr_gamma_scale", "eta2_scale"):
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"capture {name} must be positive or None, got {value}")
        if self.eta2_scale is not None and self.lqr_gamma_scale is None:
            raise ValueError("capture eta2_scale needs lqr_gamma_scale (its hand-over "
                             "weight ends the scaling)")
        if self.facets < 3:
            raise ValueError(f"capture facets must be at least 3, got {self.facets}")


def _towards(value: float, target: float, step: float) -> float:
    """value moved towards target by at most step (>= 0), never past it."""
    if value < target:
        return min(value + step, target)
    return max(value - step, target)


class ReferenceGovernor:
    """The backstepping law's moving targets (module docstring).

    The first `update` starts the references at the measured gamma_dot [rad/s] and z_o [m]
    (and the saturation delta [m] at `xi1_saturation_start`); each later one moves them
    towards (gamma_dot_d, z_od, the law's delta `xi1_saturation`, None: unsaturated) by
    rate times the time since the previous update.
    """

    def __init__(self, gamma_dot_d: float, z_od: float, config: CaptureConfig,
                 xi1_saturation: float | None = None) -> None:
        self.gamma_dot_d = gamma_dot_d
        self.z_od = z_od
        self.xi1_saturation = xi1_saturation
        self.config = config
        self.gamma_dot_ref = math.nan
        self.z_ref = math.nan
        self.delta: float | None = math.nan
        self.climb: float | None = math.nan
        self._t = math.nan
        self._hold = False
        self.held_updates = 0  # updates whose references were held (`hold`)

    def reset(self) -> None:
        """Forget the references: the next update starts them afresh."""
        self.gamma_dot_ref = self.z_ref = self.delta = self.climb = self._t = math.nan
        self._hold = False

    def hold(self) -> None:
        """The actuators could not apply the last input: the next update keeps the
        references where they are (if the config's `hold_on_limit`; the time since the last
        update is not counted towards the ramps)."""
        self._hold = self.config.hold_on_limit

    @property
    def settled(self) -> bool:
        """True once the references have reached their targets."""
        return (self.gamma_dot_ref == self.gamma_dot_d and self.z_ref == self.z_od
                and self.delta == self.xi1_saturation and self.climb is None)

    def update(self, t: float, gamma_dot: float, z_o: float, on_orbit: bool = False
               ) -> tuple[float, float]:
        """(gamma_dot reference [rad/s], z_o reference [m]) at time t [s], given the measured
        gamma_dot and z_o (used by the first call only); the saturation's delta is then
        `self.delta`. on_orbit (first call only): the hoop starts on the orbit, nothing to
        capture: the references start at their targets. ValueError if time goes back."""
        config = self.config
        if math.isnan(self._t) and on_orbit:
            self.gamma_dot_ref, self.z_ref = self.gamma_dot_d, self.z_od
            self.delta, self.climb = self.xi1_saturation, None
        elif math.isnan(self._t):
            self.gamma_dot_ref = gamma_dot
            self.z_ref = z_o if config.z_rate is not None else self.z_od
            start = config.xi1_saturation_start
            self.delta = (self.xi1_saturation if start is None or self.xi1_saturation is None
                          else start)
            self.climb = config.climb_saturation_start
        else:
            dt = t - self._t
            if not dt >= 0.0:
                raise ValueError(f"governor time went back: {t} after {self._t}")
            if self._hold:
                self.held_updates += 1
                dt = 0.0
            self.gamma_dot_ref = _towards(self.gamma_dot_ref, self.gamma_dot_d,
                                          self.config.gamma_dot_rate * dt)
            if config.z_rate is not None:
                self.z_ref = _towards(self.z_ref, self.z_od, config.z_rate * dt)
            if self.delta is not None and self.xi1_saturation is not None:
                self.delta = _towards(self.delta, self.xi1_saturation,
                                      config.xi1_saturation_rate * dt)
            if self.climb is not None:
                self.climb += config.climb_saturation_rate * dt
                if self.climb >= config.climb_saturation_end:
                    self.climb = None
        self._t = t
        self._hold = False
        return self.gamma_dot_ref, self.z_ref


class LqrHandover:
    """The weight w in [0, 1] of the law's pole LQR gain against the capture's
    (u_q = -(w K_law + (1 - w) K_capture) x, module docstring): 0 until the hoop has been
    inside `config.handover_band` of (z_od, gamma_dot_d, psi = phi = 0) for
    `handover_settle` [s], then rising at 1 / `handover_time`; once it rises it never
    falls (`reset` restarts it). A run that starts inside the band (on the orbit: nothing
    to capture) has the law's LQR from its first update."""

    def __init__(self, gamma_dot_d: float, z_od: float, config: CaptureConfig) -> None:
        self.gamma_dot_d, self.z_od, self.config = gamma_dot_d, z_od, config
        self.reset()

    def reset(self) -> None:
        """Back to the capture's LQR (w = 0), the settling forgotten."""
        self.weight = 0.0
        self.began = math.nan  # [s]: when the hand-over began
        self._inside_since = math.nan
        self._t = math.nan

    def on_orbit(self, q: np.ndarray, nu: np.ndarray) -> bool:
        """The hoop of (q, nu) inside `handover_band` of the orbit's targets."""
        dz, dgd, angle = self.config.handover_band
        return (abs(q.item(2) - self.z_od) <= dz and abs(nu.item(0) - self.gamma_dot_d) <= dgd
                and abs(q.item(1)) <= angle and abs(q.item(4)) <= angle)

    def update(self, t: float, q: np.ndarray, nu: np.ndarray) -> float:
        """w at time t [s] for the state (q, nu) (SPEC §1 order); ValueError if time goes
        back."""
        if t < self._t:
            raise ValueError(f"hand-over time went back: {t} after {self._t}")
        first, self._t = math.isnan(self._t), t
        config = self.config
        if math.isnan(self.began):
            if not self.on_orbit(q, nu):
                self._inside_since = math.nan
            elif first:  # started on the orbit: the law's LQR at once
                self.began = t - config.handover_time
            else:
                if math.isnan(self._inside_since):
                    self._inside_since = t
                if t - self._inside_since >= config.handover_settle:
                    self.began = self._inside_since + config.handover_settle
        if not math.isnan(self.began):
            elapsed = t - self.began
            self.weight = (1.0 if elapsed >= config.handover_time
                           else elapsed / config.handover_time)
        return self.weight


@dataclass(frozen=True)
class GuardResult:
    """The guard's answer: u [N, N m] applied; active (the law's u was changed); normal
    [N] and friction_ratio predicted under u; slack (> 0: the bounds could not all be met
    by that much, in N)."""

    u: np.ndarray
    active: bool
    normal: float
    friction_ratio: float
    slack: float


class ContactGuard:
    """The contact-force guard (module docstring) for `model` with `config`'s bounds.

    Counters: `steps`, `active_steps`, `infeasible_steps` (the slack was needed)."""

    def __init__(self, model: HoopPoleModel, config: CaptureConfig) -> None:
        self.model = model
        self.config = config
        m = model.m
        angles = 2.0 * math.pi * np.arange(config.facets) / config.facets
        # Inscribed polygon of the cone |F_t| <= mu F_n: n_k . F_t <= mu cos(pi/K) F_n.
        self._facets = np.column_stack([np.cos(angles), np.sin(angles)])
        self._mu = config.friction_max * math.cos(math.pi / config.facets)
        n_in = 2 + config.facets  # normal, facets, slack >= 0
        self._qp = proxqp.dense.QP(m + 1, 0, n_in)
        self._qp.settings.eps_abs = 1e-9
        self._qp.settings.verbose = False
        self._l = np.full(n_in, -1e20)
        self._M_red = np.zeros((model.nv, model.nv))  # [[M_h, T_h], [T_h^T, M_p]]
        self._forces = np.zeros(model.nv)  # [0; u] - h
        self.steps = 0
        self.active_steps = 0
        self.infeasible_steps = 0

    def _force(self, q: np.ndarray, nu: np.ndarray, nu_dot: np.ndarray) -> np.ndarray:
        """[F_n, F_y, F_z] of the pole on the hoop in the contact frame [N]."""
        wrench = self.model.contact_wrench(q, nu, nu_dot)
        return np.array([wrench.normal, *wrench.tangential])

    def _ok(self, force: np.ndarray) -> bool:
        normal = force[0]
        return (normal >= self.config.normal_min
                and math.hypot(force[1], force[2]) <= self.config.friction_max * normal)

    def apply(self, q: np.ndarray, nu: np.ndarray, u: np.ndarray,
              terms: tuple[np.ndarray, ...] | None = None) -> GuardResult:
        """The u to apply at the state (q, nu) for the law's u (module docstring); terms:
        (M_h, c_h, T_h, M_p, c_p) of (1)-(2) at (q, nu) if the caller has them."""
        model, config = self.model, self.config
        self.steps += 1
        M_h, c_h, T_h, M_p, c_p = terms if terms is not None else model.terms(q, nu)
        M_red = self._M_red
        M_red[:2, :2], M_red[:2, 2:], M_red[2:, :2], M_red[2:, 2:] = M_h, T_h, T_h.T, M_p
        forces = self._forces
        forces[:2], forces[2:] = -c_h, u - c_p
        nu_dot = solve_spd(M_red, forces)  # (1)-(2)
        force = self._force(q, nu, nu_dot)
        if self._ok(force):
            return GuardResult(u, False, float(force[0]),
                               math.hypot(force[1], force[2]) / force[0], 0.0)
        m = model.m
        # Accelerations nu_dot(u') = nu_dot(u) + G (u' - u), G = M_red^-1 [0; I].
        selector = np.zeros((model.nv, m))
        selector[2:] = np.eye(m)
        G = solve_spd(M_red, selector)
        # dF/du column by column (the contact force is affine in nu_dot).
        J = np.column_stack([self._force(q, nu, nu_dot + G[:, i]) - force for i in range(m)])
        # Variables x = [d (= u' - u); s]. Cost: hoop_weight |G_h d|^2 + |G_p d|^2 (the
        # changed accelerations) + slack_weight s^2, s >= 0 [N].
        W = np.full(model.nv, 1.0)
        W[:2] = config.hoop_weight
        H = np.zeros((m + 1, m + 1))
        H[:m, :m] = G.T @ (W[:, None] * G)
        H[m, m] = config.slack_weight
        g = np.zeros(m + 1)
        # Constraints C x <= b: -(F_n + J_n d) - s <= -normal_min;
        # n_k . (F_t + J_t d) - mu (F_n + J_n d) - s <= 0; -s <= 0.
        C = np.zeros((2 + config.facets, m + 1))
        b = np.zeros(2 + config.facets)
        C[0, :m], C[0, m], b[0] = -J[0], -1.0, force[0] - config.normal_min
        N = self._facets
        C[1:-1, :m] = N @ J[1:] - self._mu * J[0]
        C[1:-1, m] = -1.0
        b[1:-1] = self._mu * force[0] - N @ force[1:]
        C[-1, m] = -1.0
        qp = self._qp
        qp.init(H, g, None, None, C, self._l, b)
        qp.solve()
        x = qp.results.x
        d, slack = x[:m], max(float(x[m]), 0.0)
        u_new = u + d
        new_force = force + J @ d
        self.active_steps += 1
        if slack > 1e-3:  # [N]: the soft bounds missed by more than a millinewton
            self.infeasible_steps += 1
        normal = float(new_force[0])
        ratio = math.hypot(new_force[1], new_force[2]) / normal if normal > 0.0 else math.inf
        return GuardResult(u_new, True, normal, ratio, slack)
