"""The camera hoop estimator (issue #6), ROS-free and counted in control ticks: hoop pose
frames from the vision sensor -> q_c measurement with the pole pose at the exposure tick
(`contact_measurement`) -> `HoopFilter` (200 Hz prediction under v_p, late 50 Hz updates
at their exposure stamps) -> the hoop estimate at every control tick.

Ticks: t_k = k T. Frames are exposed at the vision ticks (k_e a multiple of
ticks_per_frame) and are due at k_e + latency_ticks, latency_ticks = ceil(latency / T):
the first tick at or after exposure + latency, when the vision node publishes them (on
the first truth state at or after it). A frame is a pose (R_wh, o_h, covariance (6, 6)
in the ROS PoseWithCovariance order) or None: "no estimate for this exposure" (dropped
by the camera, or PnP failed), which still tells the estimator not to wait for it.

Per tick k (hoop_control's camera mode, hoop_core.closed_loop's camera estimator):
1. advance(k, v_p, command): the filter predicted to t_k under the previous tick's input
   u (the model's hoop motion under u held, `hoop_motion.HeldInputMotion`), or its
   commanded v_p without a command;
2. pole(k, q_p): the measured pole coordinates of tick k (kept for the history);
3. lockstep only: wait while awaited(k) lists frames due by k not yet received;
4. fuse(k): the received frames due by k, in exposure order, fused; returns the
   estimate at t_k, None until its rates are known (below).
add_frame(k_e, frame) takes a frame whenever it comes. Frames handled and counted
(`FrameCounters`): duplicates (ignored), out of order (fused in exposure order if still
possible), missing (due but not there when its tick was computed: realtime), late
(arrived after that), discarded (cannot be fused any more), no-estimate frames, and the
measurements the inverse kinematics or the filter's gate rejected. The estimate is
stale when no measurement was fused for more than stale_after_frames frame periods
beyond the latency.

Start: a pose gives q_c but not the rates (gamma_dot, psi_dot), which the controller
needs as much. The estimate is withheld (None: the loop holds u = 0) until the filter's
rate standard deviations are both below start_rate_std: from a cold start (the rates'
prior 0 +- 2 rad/s) that is the second fused frame, whose difference from the first
gives the rates. Meanwhile the prediction is the model's hoop acceleration under the
input actually applied (u = 0 while holding), re-evaluated whenever a late frame
changes the state it starts from, so that the two-frame rates are consistent with their
covariance. `prior` (x (7), P (7, 7)) starts the filter at the first tick instead: a
hand-over from an estimate that ran before the run (a run that starts on a steady
orbit: its hoop was launched and watched before t = 0); with rate standard deviations
below start_rate_std the estimate is there at once (`handover_prior`).

The rates come from frames close together: a frame exposed more than
start_max_gap_frames frame periods after the filter's last fused one, before the rates
are known, restarts the filter on it (`FrameCounters.start_restarts`); and each
frame fused before then runs the start again from its first frame with the rates'
prior centred on the estimate's rates (one Gauss-Newton step of an iterated filter:
the prediction between the frames is then linearized near the truth, not at the
prior's 0 rad/s). Across a longer
gap (a burst at the start) the hoop, uncontrolled, swings through a large angle: the
two frames' rates then rest on a linearization over that swing, 5-15 standard
deviations off what the covariance claims (docs/vision.md, "Bursts in the spin-up"),
and the law, handed that estimate, lost the hoop.

Bursts of lost frames (issue #18; docs/vision.md, "Bursts"):
- the filter's covariance grows with the model's sensitivity to the state while no
  frame comes (`HoopFilterConfig.acceleration_jacobian`), and its innovation gate stays
  on when it is stale (`gate_when_stale`): the first frames after a burst are checked
  against a prediction whose uncertainty is honest;
- re-acquisition: a frame the gate rejects starts a candidate track (`HoopFilter.
  restarted`: a filter started on that frame, its rates' prior centred on the main
  filter's (the point its prediction is linearized at; their deviation stays the
  prior's), predicted under the same inputs). The
  next frames go to both: one the main filter accepts drops the candidate (the rejected
  frame was an outlier); one the main filter rejects but the candidate's own gate
  accepts extends it if it comes within start_max_gap_frames frame periods of the
  candidate's last (its rates come from its frames, as at the start); one both reject
  starts a new candidate on it. When
  reacquire_frames consecutive frames rejected by the main filter are consistent with
  the candidate (its first and the next reacquire_frames - 1), the candidate replaces
  the filter (`FrameCounters.reacquired`): the prediction had drifted away and the
  frames agree among themselves;
- degraded: the estimate's standard deviation of a coordinate or rate exceeds its
  `DEGRADED_STD` (what the controller tolerates, docs/vision.md), latched until all are
  below `DEGRADED_CLEAR` times theirs (hysteresis, so that the flag does not chatter on
  every frame).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from hoop_core.estimation.hoop_filter import HoopFilter, HoopFilterConfig
from hoop_core.estimation.hoop_motion import HeldInputMotion
from hoop_core.estimation.inverse_kinematics import ContactMeasurement, contact_measurement
from hoop_core.kinematics import pole_pose
from hoop_core.model import HoopPoleModel

_TICK_EPS = 1e-9  # latency / T within this of a whole number counts as that number

Pose = tuple[np.ndarray, np.ndarray, np.ndarray]  # (R_wh, o_h, covariance (6, 6))
# The filter's tuning with the held-input motion (advance with the command, `hoop_motion`):
# on the model's plant its prediction is 1e-8 rad/s off per tick, so the process noise
# covers what the loop's model cannot know (issue #18; docs/vision.md, "The
# prediction"): 3e-4 / 1e-3 rad/s^2/sqrt(Hz) on (gamma_dd, psi_dd), 30x / 100x below the
# trapezoid's 0.01 / 0.1 (which had to cover its 0.029 rad/s^2 bias on psi_dd). At 3 px
# the estimate is then consistent (RMS errors below the claimed deviations) and the
# errors of z_o and phi, which the law turns into psi by k_xi1 / k_xi3 and k_xi2 / k_xi3,
# are 2.4x and 7x lower (docs/vision.md).
# The acceleration Jacobian is evaluated once per frame period (0.02 s at 50 Hz) and
# reused by the period's other nodes (`HoopFilterConfig.jacobian_period`): the control
# tick costs about half as much, the estimate the same (docs/vision.md, "The Jacobian's
# cost").
FILTER_CONFIG = HoopFilterConfig(accel_noise_density=(0.0003, 0.001), gate_when_stale=True,
                                 acceleration_jacobian=True, jacobian_period=0.02)
# [rad/s]: the estimate is handed to the controller once the standard deviations of
# (gamma_dot, psi_dot) are both below these (module docstring, "Start").
START_RATE_STD = (0.05, 0.05)
# [rad, m, rad/s] of q_c then nu_h (inf: not checked): the estimate is degraded when one
# standard deviation exceeds its bound (module docstring; the figures: docs/vision.md,
# "Bursts"): psi, phi 10 mrad (twice the objectives' bound on |psi|, |phi|), z_o 4 mm
# (twice the 2 mm bound), gamma_dot 0.02 rad/s (twice the 0.01 rad/s bound) and
# psi_dot 0.2 rad/s (4x the start rule's 0.05: the running filter's own psi_dot
# deviation is 0.04 rad/s).
DEGRADED_STD = (math.inf, 0.01, 0.004, math.inf, 0.01, 0.02, 0.2)
DEGRADED_CLEAR = 0.5  # the flag clears once every deviation is below this x its bound
REACQUIRE_FRAMES = 3  # consecutive gated but mutually consistent frames that reset the filter
# Frame periods: the longest gap between two frames that start the rates (module
# docstring, "Start"): one lost frame between them.
START_MAX_GAP_FRAMES = 2
# The standard deviations of a running camera estimate [rad, m, rad/s] (q_c then nu_h):
# about the filter's RMS errors over the last 10 s of the paper's 30 s run on the camera
# (docs/vision.md), rounded up.
HANDOVER_STD = (2e-4, 1e-3, 5e-5, 1e-3, 2e-4, 2e-3, 2e-2)
Prior = tuple[np.ndarray, np.ndarray]  # (x (7,) = [q_c; nu_h], covariance (7, 7))


def handover_prior(q_c: np.ndarray, nu_h: np.ndarray,
                   std: tuple[float, ...] = HANDOVER_STD) -> Prior:
    """The prior of a hand-over: the hoop state (q_c [rad, m], nu_h [rad/s]) of the run's
    start with the standard deviations `std` (7) of a running estimate, uncorrelated."""
    x = np.concatenate([np.asarray(q_c, dtype=float), np.asarray(nu_h, dtype=float)])
    std = np.asarray(std, dtype=float)
    if x.shape != (7,) or std.shape != (7,) or not (std > 0.0).all():
        raise ValueError(f"handover_prior: q_c (5), nu_h (2) and 7 positive std needed, got "
                         f"{x.shape[0]} values and std {std}")
    return x, np.diag(np.square(std))


def latency_ticks(latency: float, control_period: float) -> int:
    """ceil(latency / T): ticks from an exposure to the tick its frame is due at."""
    if not (math.isfinite(latency) and latency >= 0.0):
        raise ValueError(f"latency must be non-negative, got {latency}")
    return math.ceil(latency / control_period - _TICK_EPS)


@dataclass
class FrameCounters:
    """What happened to the frames (see the module docstring)."""

    received: int = 0
    fused: int = 0
    no_estimate: int = 0
    duplicates: int = 0
    out_of_order: int = 0
    missing: int = 0
    late: int = 0
    discarded: int = 0
    ik_rejected: int = 0
    gated: int = 0
    history_rejected: int = 0
    reacquired: int = 0
    start_restarts: int = 0

    def as_dict(self) -> dict[str, int]:
        """The counters by name."""
        return dict(vars(self))


@dataclass(frozen=True)
class HoopEstimate:
    """The estimate at a tick: q_c [rad, m] (gamma, theta unwrapped), nu_h = (gamma_dot,
    psi_dot) [rad/s], covariance (7, 7) of [q_c; nu_h] (None for an estimator without
    one), stale, age [s] of the last measurement, and degraded: too uncertain to
    control on (`CameraHoopEstimator`, module docstring)."""

    q_c: np.ndarray
    nu_h: np.ndarray
    covariance: np.ndarray | None
    stale: bool
    age: float
    degraded: bool = False


@dataclass
class CameraHoopEstimator:
    """The estimator (module docstring). model: its params and pole_dofs; latency [s]
    of the frames; filter_config: the filter's tuning (its frame_period, history and
    stale threshold are set from the timing here); start_rate_std [rad/s]: the rates'
    standard deviations below which the estimate is given out; prior: the filter's
    state at the first tick (None: from the first fused frame); degraded_std (7) and
    degraded_clear: the degraded flag's bounds; reacquire_frames: the re-acquisition
    rule's count; start_max_gap_frames: the longest gap [frame periods] between the
    frames that give the rates (module docstring); measured_pole: predict the hoop under
    the pole's measured motion, not the model's pole under u (`HeldInputMotion`; TALOS's
    arm, whose torque layer does not always realize the model's pole)."""

    model: HoopPoleModel
    control_period: float
    ticks_per_frame: int
    latency: float
    filter_config: HoopFilterConfig = FILTER_CONFIG
    start_rate_std: tuple[float, float] = START_RATE_STD
    prior: Prior | None = None
    degraded_std: tuple[float, ...] = DEGRADED_STD
    degraded_clear: float = DEGRADED_CLEAR
    reacquire_frames: int = REACQUIRE_FRAMES
    start_max_gap_frames: int = START_MAX_GAP_FRAMES
    measured_pole: bool = False
    counters: FrameCounters = field(default_factory=FrameCounters, init=False)
    last_fused: list[tuple[int, ContactMeasurement]] = field(default_factory=list, init=False)

    def __post_init__(self) -> None:
        T = self.control_period
        if not (math.isfinite(T) and T > 0.0):
            raise ValueError(f"control_period must be positive, got {T}")
        if self.ticks_per_frame < 1:
            raise ValueError(f"ticks_per_frame must be >= 1, got {self.ticks_per_frame}")
        if not all(math.isfinite(s) and s > 0.0 for s in self.start_rate_std):
            raise ValueError(f"start_rate_std must be positive, got {self.start_rate_std}")
        if len(self.degraded_std) != 7 or not all(s > 0.0 for s in self.degraded_std):
            raise ValueError(f"degraded_std must be 7 positive bounds, got {self.degraded_std}")
        if not 0.0 < self.degraded_clear <= 1.0:
            raise ValueError(f"degraded_clear must lie in (0, 1], got {self.degraded_clear}")
        if self.reacquire_frames < 1:
            raise ValueError(f"reacquire_frames must be >= 1, got {self.reacquire_frames}")
        if self.start_max_gap_frames < 1:
            raise ValueError(f"start_max_gap_frames must be >= 1, got "
                             f"{self.start_max_gap_frames}")
        self.latency_ticks = latency_ticks(self.latency, T)
        frame_period = self.ticks_per_frame * T
        # Room for the latency and a late frame of two more periods in realtime.
        self.history_ticks = self.latency_ticks + 2 * self.ticks_per_frame
        c = self.filter_config
        self.filter = HoopFilter(self.model.params, replace(
            c, frame_period=frame_period,
            history=max(c.history, self.history_ticks * T),
            stale_after_frames=c.stale_after_frames + math.ceil(
                self.latency_ticks / self.ticks_per_frame)))
        self._tick: int | None = None  # the filter's time, in ticks
        self._start: int | None = None  # the first tick: frames are expected from there
        self._checked = 0  # exposures before this tick were received or counted missing
        self._computed: int | None = None  # the last tick fuse() ran for
        self._pending: dict[int, Pose | None] = {}
        self._seen: set[int] = set()  # exposures received (within the history)
        self._newest_seen = -1
        self._last_update: int | None = None  # the last exposure given to the filter
        self._poles: dict[int, np.ndarray] = {}
        self._pole_state: tuple[np.ndarray, np.ndarray] | None = None  # the last command's
        self._ready = False  # the rates are known (latched)
        self._degraded = False
        self._candidate: HoopFilter | None = None  # the re-acquisition's track
        self._candidate_frames = 0  # consecutive gated frames consistent with it
        # (exposure [s], measurement) fused since the start, until the rates are known
        self._start_frames: list[tuple[float, ContactMeasurement]] = []

    # ---- inputs ---------------------------------------------------------------------
    def advance(self, k: int, v_p: np.ndarray,
                command: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None) -> None:
        """Predict the filter to tick k under the previous tick's commanded hoop
        acceleration v_p [rad/s^2]; the first call sets the start (and the prior).

        command = (u, q_p, qp_dot): the previous tick's input u (held) and the measured
        pole state at tick k. The filter then predicts with the model's hoop motion under
        u held (`HeldInputMotion`: RK4, the pole between the previous command's measured
        state, or this one's for the first, and this one): with u held over the period
        the true acceleration drifts away from the commanded one, and the motion follows
        it. It is a function of the period's starting state, evaluated again when a
        late frame changes that state; it is also right while the loop holds u = 0
        (v_p = 0 is then no acceleration of the hoop's).
        """
        if self._tick is None:
            self._begin(k)
            self._tick = k
            if self.prior is not None:
                self.filter.initialize(k * self.control_period, *self.prior)
            return
        if k < self._tick:
            raise ValueError(f"advance to tick {k}: the estimator is at tick {self._tick}")
        if k == self._tick:
            return
        T = self.control_period
        dt = (k - self._tick) * T
        acceleration: np.ndarray | HeldInputMotion = np.asarray(v_p, dtype=float)
        if command is not None:
            u, q_p, qp_dot = (np.asarray(c, dtype=float).copy() for c in command)
            start = self._pole_state or (q_p, qp_dot)
            self._pole_state = (q_p, qp_dot)
            acceleration = HeldInputMotion(self.model, u, start, (q_p, qp_dot), dt,
                                           measured_pole=self.measured_pole)
        # One prediction per tick of the gap (a tick not computed: the node behind): one
        # RK4 step over many ticks diverges, and the filter's history is counted in nodes.
        for j in range(k - self._tick):
            t, step = (self._tick + j) * T, acceleration
            if j and not isinstance(acceleration, np.ndarray):
                step = acceleration.after(j * T)
            self.filter.predict(t, T, step)
            if self._candidate is not None:
                try:
                    self._candidate.predict(t, T, step)
                    self._candidate.state  # noqa: B018 (computed now, so that it fails here)
                except (ValueError, np.linalg.LinAlgError):
                    self._candidate = None  # its prediction diverged: no track to re-acquire
        self._tick = k

    def _begin(self, k: int) -> None:
        """The first tick is k: frames are expected from the first vision tick on."""
        if self._start is None:
            self._start = k
            self._checked = -(-k // self.ticks_per_frame) * self.ticks_per_frame

    def pole(self, k: int, q_p: np.ndarray) -> None:
        """The measured pole coordinates q_p of tick k (SPEC §1 order of model.pole_names):
        the pole pose of an exposure tick for its frame's inverse kinematics."""
        if k % self.ticks_per_frame == 0:
            self._poles[k] = np.asarray(q_p, dtype=float).copy()

    def add_frame(self, k_e: int, frame: Pose | None) -> None:
        """The frame exposed at tick k_e (a vision tick): a pose or None (no estimate)."""
        if k_e % self.ticks_per_frame:
            raise ValueError(f"frame exposed at tick {k_e}: not a vision tick (every "
                             f"{self.ticks_per_frame} ticks)")
        c = self.counters
        if k_e in self._seen:
            c.duplicates += 1
            return
        c.received += 1
        if k_e < self._newest_seen:
            c.out_of_order += 1
        self._newest_seen = max(self._newest_seen, k_e)
        if self._computed is not None and k_e + self.latency_ticks <= self._computed:
            c.late += 1
        self._seen.add(k_e)
        if frame is None:
            c.no_estimate += 1
            return
        self._pending[k_e] = frame

    @property
    def newest_frame(self) -> int:
        """Exposure tick of the newest frame received (-1 before any)."""
        return self._newest_seen

    # ---- per tick ---------------------------------------------------------------------
    def awaited(self, k: int) -> list[int]:
        """Exposure ticks of the frames due by tick k that have not been received (what
        lockstep waits for)."""
        self._begin(k)
        last = k - self.latency_ticks
        return [k_e for k_e in range(self._checked, last + 1, self.ticks_per_frame)
                if k_e not in self._seen]

    def fuse(self, k: int) -> HoopEstimate | None:
        """Fuse the received frames due by tick k (the filter must be at tick k: advance
        first); the estimate at t_k, None before the first fused measurement."""
        if self._tick != k:
            raise ValueError(f"fuse at tick {k}: the filter is at tick {self._tick}")
        c = self.counters
        c.missing += len(self.awaited(k))
        last = k - self.latency_ticks
        if last >= self._checked:
            self._checked = (last // self.ticks_per_frame + 1) * self.ticks_per_frame
        self.last_fused = []
        for k_e in sorted(e for e in self._pending if e <= last):
            self._fuse_one(k_e, self._pending.pop(k_e))
        self._computed = k
        horizon = k - self.history_ticks
        self._poles = {j: q for j, q in self._poles.items() if j >= horizon}
        self._seen = {j for j in self._seen if j >= horizon}
        for j in [j for j in self._pending if j < horizon]:
            del self._pending[j]
            c.discarded += 1
        return self.estimate()

    def _fuse_one(self, k_e: int, frame: Pose) -> None:
        c = self.counters
        q_p = self._poles.get(k_e)
        if q_p is None or (self._last_update is not None and k_e <= self._last_update):
            c.discarded += 1  # no pole pose for it, or a newer exposure was fused already
            return
        R_wh, o_h, covariance = frame
        R_wp, o_p = pole_pose(q_p, self.model.pole_dofs)
        try:
            meas = contact_measurement(R_wh, o_h, covariance, R_wp, o_p, self.model.params)
        except ValueError:
            c.ik_rejected += 1  # not a contact configuration: an outlier frame
            return
        self._last_update = k_e
        t_e = k_e * self.control_period
        f = self.filter
        if not self.ready and f.initialized and self._far(f, t_e):
            self._adopt(f.restarted(t_e, meas.q_c, meas.covariance))  # the first of a pair
            self._candidate = None
            self._start_frames = [(t_e, meas)]
            c.start_restarts += 1
            c.fused += 1
            self.last_fused.append((k_e, meas))
            return
        rejected, gated = f.rejected_count, f.gated_count
        if f.update(t_e, meas.q_c, meas.covariance):
            c.fused += 1
            self.last_fused.append((k_e, meas))
            self._candidate = None
            if not self._ready:
                self._start_frames.append((t_e, meas))
                self._iterate_start()
        c.history_rejected += f.rejected_count - rejected
        c.gated += f.gated_count - gated
        if f.gated_count > gated:
            self._reacquire(t_e, meas)

    def _iterate_start(self) -> None:
        """Before the rates are known: the filter again from the first of the frames fused
        since the start, its rates' prior centred on the current estimate's (the point
        the prediction is linearized at), and the other frames fused again (module
        docstring, "Start"; one Gauss-Newton step of an iterated filter)."""
        frames = self._start_frames
        if len(frames) < 2:
            return
        (t_first, first), rest = frames[0], frames[1:]
        try:
            other = self.filter.restarted(t_first, first.q_c, first.covariance,
                                          initial_nu_h=self.filter.nu_h)
            if all(other.update(t, m.q_c, m.covariance) for t, m in rest):
                self._adopt(other)
        except (ValueError, np.linalg.LinAlgError):
            pass  # outside the history, or a diverged prediction: keep the filter

    def _adopt(self, other: HoopFilter) -> None:
        """`other` (a restarted track) becomes the filter, with the filter's counts of
        rejected and gated measurements carried over."""
        other.rejected_count = self.filter.rejected_count
        other.gated_count = self.filter.gated_count
        self.filter = other

    def _far(self, f: HoopFilter, t_e: float) -> bool:
        """The exposure t_e [s] is more than start_max_gap_frames frame periods after
        the filter f's last fused measurement (module docstring, "Start")."""
        gap = self.start_max_gap_frames * self.ticks_per_frame * self.control_period
        return t_e - f.last_fused_time > gap + _TICK_EPS * self.control_period

    def _reacquire(self, t_e: float, meas: ContactMeasurement) -> None:
        """The main filter gated the measurement exposed at t_e [s]: the re-acquisition
        rule (module docstring)."""
        candidate = self._candidate
        try:
            extends = (candidate is not None and not self._far(candidate, t_e)
                       and candidate.update(t_e, meas.q_c, meas.covariance))
        except (ValueError, np.linalg.LinAlgError):
            extends = False  # the candidate diverged: start a new one on this frame
        if extends:
            self._candidate_frames += 1
        else:
            self._candidate = candidate = self.filter.restarted(
                t_e, meas.q_c, meas.covariance, initial_nu_h=self.filter.nu_h)
            self._candidate_frames = 1
        if self._candidate_frames >= self.reacquire_frames:
            self._adopt(candidate)
            self._candidate = None
            self.counters.reacquired += 1

    # ---- output -----------------------------------------------------------------------
    @property
    def stale(self) -> bool:
        """No measurement fused for too long (or none yet)."""
        return not self.filter.initialized or self.filter.stale

    @property
    def ready(self) -> bool:
        """The rates are known: their standard deviations fell below start_rate_std
        (latched: a later rise, e.g. while frames are lost, shows as stale instead)."""
        f = self.filter
        if not self._ready and f.initialized:
            rate_std = np.sqrt(np.diag(f.covariance)[5:])
            self._ready = bool((rate_std < np.asarray(self.start_rate_std)).all())
        return self._ready

    def estimate(self) -> HoopEstimate | None:
        """The estimate at the filter's time (None until the rates are known: `ready`)."""
        f = self.filter
        if not self.ready:
            return None
        x, P = f.state, f.covariance
        ratio = float(np.max(np.sqrt(np.diag(P)) / np.asarray(self.degraded_std)))
        self._degraded = ratio > (self.degraded_clear if self._degraded else 1.0)
        return HoopEstimate(q_c=x[:5], nu_h=x[5:], covariance=P, stale=f.stale,
                            age=f.age_of_last_measurement, degraded=self._degraded)
