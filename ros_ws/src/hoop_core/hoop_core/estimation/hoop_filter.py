"""Hoop state filter: 200 Hz model prediction fused with late 50 Hz vision measurements.

State x = [gamma, psi, z_o, theta, phi, gamma_dot, psi_dot] [rad, rad, m, rad, rad, rad/s,
rad/s] (q_c then nu_h, SPEC §1 order), gamma and theta unwrapped (continuous).

Process model: over a control period either a hoop acceleration qh_dd = v_p is held
(the commanded one; (z_o, theta, phi) follow the rolling constraints (3)-(5), the mean
integrated by RK4: the interim estimator's `HoopStatePropagator`), or the period's
`HoopMotion` gives the state at its end as a function of the state at its start (the
camera estimator's: the model under the input u actually held,
`hoop_motion.HeldInputMotion`), evaluated again whenever a late measurement changes
that state. What the model misses (estimation errors of the pole's state, a plant that
differs from the model): white noise of spectral density accel_noise_density^2 on
(gamma_dd, psi_dd), and coordinate_noise_density^2 on the five coordinate rates. The
covariance follows the linearization A = d f / d x: F = I + A dt + (A dt)^2 / 2 and
Q = Qc dt + (A Qc + Qc A^T) dt^2 / 2 + A Qc A^T dt^3 / 3.

Measurement: q_c (from the inverse kinematics of a measured pose) with its covariance
R, stamped by the exposure time; innovations of the angles are wrapped to [-pi, pi).
The first measurement initializes the estimate (the rates from the prior
initial_nu_h +- initial_nu_h_std), unless `initialize` gave it a prior state first.
A measurement arrives late (latency ~10 ms): the filter keeps the states, covariances
and inputs of the last `history` seconds, applies the update at the exposure time
(splitting the control period that contains it) and re-propagates to the present.
Propagation is lazy: every kept estimate is its predecessor's propagated over the
predecessor's period, computed when it is needed (the state is read, or a measurement
is fused at it or after it), so that a prediction superseded by a late measurement
before anyone read it is never computed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Protocol

import numpy as np
from scipy.special import chdtri  # chi-square inverse survival function (scipy.stats chi2.isf)

from hoop_core.estimation.hoop_propagator import HoopStatePropagator
from hoop_core.estimation.inverse_kinematics import ANGLE_INDICES, wrap_angle
from hoop_core.model import check_vector
from hoop_core.params import Params

_STAMP_EPS = 1e-9  # [s]: stamps closer than this are the same instant
_ANGLES = list(ANGLE_INDICES)


class HoopMotion(Protocol):
    """The hoop's motion over a control period as a function of the state at its start
    (`hoop_motion.HeldInputMotion`)."""

    def end(self, x: np.ndarray, dt: float) -> np.ndarray:
        """The state (7,) dt [s] after the state x (7,) at the start."""

    def acceleration(self, x: np.ndarray) -> np.ndarray:
        """qh_dd [rad/s^2] (2,) at the state x (7,) at the start."""

    def acceleration_jacobian(self, x: np.ndarray) -> np.ndarray:
        """d qh_dd / d x (2, 7) at the state x (7,) at the start."""

    def after(self, lead: float) -> HoopMotion:
        """The same motion from lead [s] later in the period."""


@dataclass(frozen=True)
class HoopFilterConfig:
    """Tuning and bookkeeping of `HoopFilter`.

    accel_noise_density [rad/s^2/sqrt(Hz)]: process noise on (gamma_dd, psi_dd);
    coordinate_noise_density [rad/sqrt(s), m/sqrt(s)]: on the rates of [gamma, psi, z_o,
    theta, phi]; initial_nu_h [rad/s] and initial_nu_h_std [rad/s]: the
    prior of the rates at the first measurement (q_c takes the measurement's value and
    covariance); history [s]: how far back a late measurement can be fused;
    frame_period [s] and stale_after_frames: `stale` once no measurement was accepted for
    more than stale_after_frames frames; gate: threshold on the normalized innovation
    squared (chi-square, 5 degrees of freedom) above which a measurement is rejected as
    an outlier (None: no gating); gate_when_stale: gate a stale filter too (else a stale
    filter takes any measurement; the camera estimator's re-acquisition rule needs the
    gate on, issue #18); acceleration_jacobian: with a `HoopMotion`, the covariance's
    linearization includes the dependence of its hoop acceleration on the state
    (`HoopMotion.acceleration_jacobian`): the error of the model's acceleration at a
    wrong state grows the prediction's error, which matters over a run of lost frames
    (docs/vision.md, "Bursts"); jacobian_period [s]: a Jacobian evaluated at a node's
    time t serves the propagations from the nodes in [t, t + jacobian_period) (0: each
    node's own, evaluated once; a node propagated again after a late measurement moved
    its state keeps it), since the Jacobian changes little over a frame period and
    evaluating it is most of the filter's cost (docs/vision.md, "The Jacobian's cost").
    """

    accel_noise_density: tuple[float, float] = (0.05, 0.5)
    coordinate_noise_density: tuple[float, float, float, float, float] = (0.0,) * 5
    initial_nu_h: tuple[float, float] = (0.0, 0.0)
    initial_nu_h_std: tuple[float, float] = (2.0, 2.0)
    history: float = 0.1
    frame_period: float = 0.02
    stale_after_frames: int = 5
    gate: float | None = float(chdtri(5, 1e-6))
    gate_when_stale: bool = False
    acceleration_jacobian: bool = False
    jacobian_period: float = 0.0

    def __post_init__(self) -> None:
        for name in ("accel_noise_density", "coordinate_noise_density", "initial_nu_h_std"):
            values = np.asarray(getattr(self, name), dtype=float)
            if not (np.isfinite(values).all() and (values >= 0.0).all()):
                raise ValueError(f"{name} must be non-negative and finite, got {values}")
        if not np.isfinite(self.initial_nu_h).all():
            raise ValueError(f"initial_nu_h must be finite, got {self.initial_nu_h}")
        for name in ("history", "frame_period"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) > 0.0):
                raise ValueError(f"{name} must be positive, got {getattr(self, name)}")
        if self.stale_after_frames < 1:
            raise ValueError(f"stale_after_frames must be >= 1, got {self.stale_after_frames}")
        if not (math.isfinite(self.jacobian_period) and self.jacobian_period >= 0.0):
            raise ValueError(f"jacobian_period must be non-negative [s], got "
                             f"{self.jacobian_period}")
        if self.gate is not None and not self.gate > 0.0:
            raise ValueError(f"gate must be positive or None, got {self.gate}")


@dataclass
class _Node:
    """The estimate at time t [s] (x, P; None before the first measurement or until it
    is computed), the input v_p held from t for dt [s] (None for the present, the
    last node) and the acceleration Jacobian its propagation used (the time [s] it was
    evaluated at, d qh_dd / d x (2, 7); None until then)."""

    t: float
    x: np.ndarray | None
    P: np.ndarray | None
    v_p: np.ndarray | HoopMotion | None = None
    dt: float | None = None
    jacobian: tuple[float, np.ndarray] | None = None


class HoopFilter:
    """Extended Kalman filter of the hoop state with delayed measurements (module
    docstring). Time starts at the first `predict` or `update` call."""

    def __init__(self, params: Params, config: HoopFilterConfig | None = None) -> None:
        self.params = params
        self.config = config or HoopFilterConfig()
        self._propagator = HoopStatePropagator(params)
        self._qc = np.diag(np.concatenate([np.square(self.config.coordinate_noise_density),
                                           np.square(self.config.accel_noise_density)]))
        self._nodes: list[_Node] = []
        self._current = 0  # the first nodes whose estimates are computed (module docstring)
        self._initialized = False
        self._last_stamp: float | None = None  # latest measurement stamp received
        self._last_accepted: float | None = None  # latest measurement stamp fused
        self.rejected_count = 0  # measurements older than the history
        self.gated_count = 0  # measurements rejected by the innovation gate
        self.last_nis: float = math.nan  # normalized innovation squared of the last update
        self.last_innovation_nis: float = math.nan  # of the last measurement, fused or gated
        # The last evaluated acceleration Jacobian (t [s], d qh_dd / d x (2, 7)) and the
        # count of evaluations (config.jacobian_period).
        self._jacobian: tuple[float, np.ndarray] | None = None
        self.jacobian_evaluations = 0

    # ---- state -------------------------------------------------------------------
    @property
    def time(self) -> float:
        """Time of the current estimate [s] (NaN before the first call)."""
        return self._nodes[-1].t if self._nodes else math.nan

    @property
    def initialized(self) -> bool:
        """True once a measurement has been fused."""
        return self._initialized

    def _head(self) -> _Node:
        if not self.initialized:
            raise RuntimeError("no hoop measurement fused yet: the estimate is undefined")
        self._settle(len(self._nodes) - 1)
        return self._nodes[-1]

    @property
    def state(self) -> np.ndarray:
        """x = [q_c; nu_h] (7,) now."""
        return self._head().x.copy()

    @property
    def q_c(self) -> np.ndarray:
        """[gamma, psi, z_o, theta, phi] now [rad, m]; gamma and theta unwrapped."""
        return self._head().x[:5].copy()

    @property
    def nu_h(self) -> np.ndarray:
        """[gamma_dot, psi_dot] now [rad/s]."""
        return self._head().x[5:].copy()

    @property
    def covariance(self) -> np.ndarray:
        """Covariance (7, 7) of the state now."""
        return self._head().P.copy()

    @property
    def last_fused_time(self) -> float:
        """Exposure time [s] of the last fused measurement (or the prior's time; NaN if
        none)."""
        return math.nan if self._last_accepted is None else self._last_accepted

    @property
    def age_of_last_measurement(self) -> float:
        """Time since the exposure of the last fused measurement [s] (inf if none)."""
        if self._last_accepted is None:
            return math.inf
        return self.time - self._last_accepted

    @property
    def stale(self) -> bool:
        """No measurement fused for more than stale_after_frames frame periods."""
        c = self.config
        return self.age_of_last_measurement > c.stale_after_frames * c.frame_period + _STAMP_EPS

    # ---- process model -------------------------------------------------------------
    def _step(self, x: np.ndarray, P: np.ndarray, v_p: np.ndarray | None, dt: float,
              jacobian: np.ndarray | None = None, x_end: np.ndarray | None = None
              ) -> tuple[np.ndarray, np.ndarray]:
        """(x, P) propagated by dt [s]: the mean under v_p held, or x_end when given (a
        `HoopMotion`'s); jacobian (2, 7): d qh_dd / d x when the hoop acceleration depends
        on the state (None: it does not)."""
        if x_end is None:
            prop = self._propagator
            prop.correct(x[:5], x[5:])
            prop.predict(dt, v_p)
            x_end = np.concatenate([prop.q_c, prop.nu_h])
        l_h, r_p = self.params.l_h, self.params.r_p
        psi, phi, gamma_dot = x[1], x[4], x[5]
        A = np.zeros((7, 7))
        A[0, 5] = A[1, 6] = 1.0
        A[2, 4], A[2, 5] = -l_h * math.cos(phi) * gamma_dot, -l_h * math.sin(phi)
        A[3, 4], A[3, 5] = -l_h * math.sin(phi) / r_p * gamma_dot, l_h * math.cos(phi) / r_p
        A[4, 1], A[4, 5] = -math.cos(psi) * gamma_dot, -math.sin(psi)
        if jacobian is not None:
            A[5:, :] = jacobian
        Adt = A * dt
        F = np.eye(7) + Adt + 0.5 * Adt @ Adt
        AQ = A @ self._qc
        Q = self._qc * dt + (AQ + AQ.T) * (0.5 * dt**2) + AQ @ A.T * (dt**3 / 3.0)
        P_new = F @ P @ F.T + Q
        return x_end, 0.5 * (P_new + P_new.T)

    def _propagate(self, node: _Node, dt: float) -> tuple[np.ndarray | None, np.ndarray | None]:
        """The estimate dt [s] after `node` under its input (None before initialization)."""
        if node.x is None:
            return None, None
        motion = node.v_p
        if isinstance(motion, np.ndarray):
            return self._step(node.x, node.P, motion, dt)
        x_end = check_vector(motion.end(node.x, dt), 7, "hoop motion's end state")
        jacobian = (self._acceleration_jacobian(node, motion)
                    if self.config.acceleration_jacobian else None)
        return self._step(node.x, node.P, None, dt, jacobian, x_end)

    def _acceleration_jacobian(self, node: _Node, motion: HoopMotion) -> np.ndarray:
        """d qh_dd / d x (2, 7) for a propagation from `node`: the node's own if it was
        propagated before (a late measurement moved its state since), else the last
        one evaluated if that is from [t - jacobian_period, t], else the motion's at the
        node's state (config.jacobian_period)."""
        if node.jacobian is None:
            last = self._jacobian
            lag = math.inf if last is None else node.t - last[0]
            if not (-_STAMP_EPS <= lag and (lag <= _STAMP_EPS or
                                            lag < self.config.jacobian_period - _STAMP_EPS)):
                jacobian = check_vector(np.ravel(motion.acceleration_jacobian(node.x)), 14,
                                        "hoop motion's acceleration Jacobian")
                last = self._jacobian = (node.t, jacobian.reshape(2, 7))
                self.jacobian_evaluations += 1
            node.jacobian = last
        return node.jacobian[1]

    def _settle(self, last: int) -> None:
        """Compute the estimates of the nodes up to index `last` that are not."""
        for i in range(self._current, last + 1):
            node = self._nodes[i - 1]
            self._nodes[i].x, self._nodes[i].P = self._propagate(node, node.dt)
        self._current = max(self._current, last + 1)

    # ---- inputs --------------------------------------------------------------------
    def initialize(self, t: float, x: np.ndarray, P: np.ndarray) -> None:
        """A prior estimate x (7,) of covariance P (7, 7) at time t [s], before any
        measurement (e.g. handed over by an estimator that ran before): it counts as
        fused at t (age, stale). ValueError on bad inputs, once a measurement was fused,
        or at another time than the filter's."""
        if not math.isfinite(t):
            raise ValueError(f"t must be finite, got {t}")
        x = check_vector(x, 7, "x").copy()
        P = np.asarray(P, dtype=float)
        if P.shape != (7, 7) or not np.isfinite(P).all() or not np.allclose(P, P.T):
            raise ValueError(f"P must be a finite symmetric (7, 7) array, got shape {P.shape}")
        try:
            np.linalg.cholesky(P)
        except np.linalg.LinAlgError:
            raise ValueError("P is not positive definite") from None
        if self._last_stamp is not None or self.initialized:
            raise ValueError("initialize: the filter already has an estimate")
        if self._nodes and abs(self._nodes[-1].t - t) > _STAMP_EPS:
            raise ValueError(f"initialize at t = {t:.6f} s but the filter is at "
                             f"{self._nodes[-1].t:.6f} s")
        self._nodes = [_Node(t, x, P.copy())]
        self._current = 1
        self._initialized = True
        self._last_accepted = t

    def predict(self, t: float, dt: float, v_p: np.ndarray | HoopMotion) -> None:
        """Propagate from the filter time t [s] to t + dt [s] under the hoop acceleration
        v_p = qh_dd [rad/s^2] (2,) held over the period (the commanded one), or a
        `HoopMotion` of the period's starting state (evaluated at every propagation of
        the period; a period split at a measurement's stamp continues it `after` the
        split).

        Calls must chain: t is the time reached by the previous call (any t for the
        first). ValueError on non-finite or mis-sized inputs, dt <= 0, or a broken chain.
        """
        if not math.isfinite(t):
            raise ValueError(f"t must be finite, got {t}")
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt must be positive, got {dt}")
        if not hasattr(v_p, "end"):
            v_p = check_vector(v_p, 2, "v_p").copy()
        if not self._nodes:
            self._start(t)
        head = self._nodes[-1]
        if abs(t - head.t) > _STAMP_EPS:
            raise ValueError(f"predict from t = {t:.6f} s but the filter is at {head.t:.6f} s: "
                             "each call must start where the previous one ended")
        head.v_p, head.dt = v_p, dt
        self._nodes.append(_Node(t + dt, None, None))  # computed when needed (_settle)
        horizon = self._nodes[-1].t - self.config.history - _STAMP_EPS
        while len(self._nodes) > 1 and self._nodes[1].t <= horizon:
            self._settle(1)
            self._nodes.pop(0)
            self._current -= 1

    def _start(self, t: float) -> None:
        """The first node, at time t [s], before any estimate."""
        self._nodes.append(_Node(t, None, None))
        self._current = 1

    def update(self, t_exposure: float, q_c_meas: np.ndarray, R_meas: np.ndarray) -> bool:
        """Fuse the measurement q_c_meas (5,) [rad, m] of covariance R_meas (5, 5), exposed
        at t_exposure [s] (at most the filter time, later than the previous measurement).

        Returns True when fused; False when rejected: older than the history (counted in
        `rejected_count`) or an outlier for the innovation gate (`gated_count`). The first
        fused measurement initializes the estimate. ValueError on non-finite or mis-sized
        inputs, a covariance that is not symmetric positive definite, a stamp in the
        future, or a stamp not after the previous measurement's.
        """
        if not math.isfinite(t_exposure):
            raise ValueError(f"t_exposure must be finite, got {t_exposure}")
        z = check_vector(q_c_meas, 5, "q_c_meas")
        R = np.asarray(R_meas, dtype=float)
        if R.shape != (5, 5) or not np.isfinite(R).all():
            raise ValueError(f"R_meas must be a finite (5, 5) array, got shape {R.shape}")
        if not np.allclose(R, R.T, rtol=1e-9, atol=1e-15):
            raise ValueError("R_meas is not symmetric")
        try:
            np.linalg.cholesky(R)
        except np.linalg.LinAlgError:
            raise ValueError("R_meas is not positive definite") from None
        if not self._nodes:
            self._start(t_exposure)
        if t_exposure > self.time + _STAMP_EPS:
            raise ValueError(f"measurement stamped {t_exposure:.6f} s is in the future of the "
                             f"filter time {self.time:.6f} s")
        if self._last_stamp is not None and t_exposure <= self._last_stamp + _STAMP_EPS:
            raise ValueError(f"measurement stamped {t_exposure:.6f} s is not after the previous "
                             f"one ({self._last_stamp:.6f} s): stamps must increase")
        self._last_stamp = t_exposure
        if t_exposure < self._nodes[0].t - _STAMP_EPS:
            self.rejected_count += 1
            return False
        i = self._node_at(t_exposure)
        node = self._nodes[i]
        if node.x is None:
            nu0 = np.asarray(self.config.initial_nu_h, dtype=float)
            node.x = np.concatenate([z, nu0])
            node.P = np.zeros((7, 7))
            node.P[:5, :5] = R
            node.P[5:, 5:] = np.diag(np.square(self.config.initial_nu_h_std))
            self.last_nis = math.nan
            self._initialized = True
        else:
            innovation = z - node.x[:5]
            innovation[_ANGLES] = wrap_angle(innovation[_ANGLES])
            S = node.P[:5, :5] + R
            gain = np.linalg.solve(S, node.P[:5, :]).T  # P H^T S^-1, S symmetric
            nis = float(innovation @ np.linalg.solve(S, innovation))
            self.last_innovation_nis = nis
            gating = self.config.gate_when_stale or not self.stale
            if self.config.gate is not None and nis > self.config.gate and gating:
                self.gated_count += 1
                return False
            self.last_nis = nis
            node.x = node.x + gain @ innovation
            joseph = np.eye(7)
            joseph[:, :5] -= gain
            P = joseph @ node.P @ joseph.T + gain @ R @ gain.T
            node.P = 0.5 * (P + P.T)
        self._current = i + 1  # the later estimates follow from the new one
        self._last_accepted = t_exposure
        return True

    def restarted(self, t_exposure: float, q_c_meas: np.ndarray, R_meas: np.ndarray,
                  initial_nu_h: np.ndarray | None = None) -> HoopFilter:
        """A new filter of the same config started by the measurement (q_c_meas (5,),
        R_meas (5, 5)) exposed at t_exposure [s] (within the history, at most the
        filter time) as the first measurement starts one (the rates from the prior
        initial_nu_h +- initial_nu_h_std; initial_nu_h [rad/s] (2,) replaces the
        config's mean, e.g. rates estimated before: the point the next frames'
        prediction is linearized at), then predicted to the present under this
        filter's inputs since t_exposure: a new track for the measurements this one's
        gate rejects (the camera estimator's re-acquisition), or the start again.
        ValueError outside the history."""
        if not self._nodes or not (self._nodes[0].t - _STAMP_EPS <= t_exposure
                                   <= self.time + _STAMP_EPS):
            raise ValueError(f"restart at t = {t_exposure:.6f} s: outside the filter's "
                             "history")
        config = self.config
        if initial_nu_h is not None:
            config = replace(config, initial_nu_h=tuple(check_vector(initial_nu_h, 2,
                                                                      "initial_nu_h")))
        i = self._node_at(t_exposure)
        other = HoopFilter(self.params, config)
        other._nodes = [_Node(n.t, None, None, n.v_p, n.dt) for n in self._nodes[i:]]
        other._current = 1
        other.update(t_exposure, q_c_meas, R_meas)  # the first: initializes it
        return other

    def _node_at(self, t: float) -> int:
        """Index of a node at time t [s] with its estimate computed, splitting the period
        that contains t if needed (the later estimates then follow from the split)."""
        i = len(self._nodes) - 1
        while self._nodes[i].t > t + _STAMP_EPS:
            i -= 1
        self._settle(i)
        node = self._nodes[i]
        if abs(node.t - t) <= _STAMP_EPS:
            return i
        lead = t - node.t
        rest = node.v_p if isinstance(node.v_p, np.ndarray) else node.v_p.after(lead)
        split = _Node(t, *self._propagate(node, lead), v_p=rest, dt=node.dt - lead)
        node.dt = lead
        self._nodes.insert(i + 1, split)
        self._current = i + 2
        return i + 1
