"""What the controller does with a degraded hoop estimate (issue #18).

The camera estimate is degraded when its uncertainty is too large to control on
(`hoop_core.estimation.camera_estimator`: a run of lost frames, a re-acquisition that
has not converged yet). The estimate is then the model's prediction under the applied
input (the filter coasts), which is good for a while but drifts, and the frames that
come back correct it with a jump. Acting on it with the full gains of the hoop law
(16)-(22) could turn the drift and the jump into large hoop accelerations v_p, hence
pole forces (14); so while degraded the backstepping gains k_eta1, k_eta2, k_xi can be
scaled down by `gain_scale` (the law's structure, and its proposition's sign
conditions, are kept: every gain stays positive), returning to 1 linearly over
`recovery` seconds once the estimate is good again, so that the return is no step
either. Measured (docs/vision.md, "Bursts"): softening by 0.5 made the loop worse
through bursts (larger psi excursions on the same seeds), so the default keeps the
gains (gain_scale 1) and the reaction is the hold: a degraded estimate that lasts
more than `hold_after` seconds hands the pole to the safe hold
(`hoop_core.control.safe_hold`): the estimate has not come back, the loop stops acting
on it and says why.

A late start is softened too: the law's first estimate may come late (a burst over the
first frames: 20 % of the time in the bursts study), when the hoop, left alone, swings
(|psi| 0.4-0.5 rad, |psi_dot| up to 3 rad/s) far from the paper's start; the full gains
then drove psi past pi/2 within 0.3 s (docs/vision.md, "Round 3"). So when the first
estimate comes after `late_start` seconds (the loop's first tick at t = 0; on time it
comes at 0.03 s), the gains begin at `start_scale` and climb linearly to the nominal
ones over `start_recovery` seconds (a climb paused by degraded ticks); a start on time
keeps the law as it is. It is OFF by default (`late_start` inf): in the 100-trial bursts
study it turned 5 spin-up losses into trials meeting SPEC §7.5's objectives, but in those
5 (and 3 more) the model's contact force under its command fell to -3.7 to -9.6 N (about
-0.2 N with a start on time): the soft gains hold the hoop only by pulling on a contact
that can only push, which a real hoop on a pole would leave (docs/vision.md, "Round 3").
`DegradedPolicy(late_start=0.1)` turns it on for studies of it.

`DegradedReaction.gains(t, degraded)` is called once per control tick, before the
controller's step, with the tick's time and the estimate's flag; it returns the gains
for the step, or raises `DegradedHold` when the hold takes over.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

from hoop_core.control.backstepping import BacksteppingGains
from hoop_core.validation import require_finite


class DegradedHold(RuntimeError):
    """The estimate stayed degraded for longer than hold_after: the safe hold's turn."""


@dataclass(frozen=True)
class DegradedPolicy:
    """gain_scale in (0, 1]: factor on the backstepping gains while degraded; recovery
    [s] >= 0: back to the full gains once the estimate is good (linear ramp);
    hold_after [s] > 0: degraded this long -> safe hold (inf: never); late_start [s] >= 0
    (inf, the default: never; the soft start pulls on the contact, module docstring),
    start_scale in (0, 1] and start_recovery [s] >= 0: a first estimate after
    late_start begins with the factor start_scale, ramped to 1 (module docstring)."""

    gain_scale: float = 1.0
    recovery: float = 0.5
    hold_after: float = 3.0
    late_start: float = math.inf
    start_scale: float = 0.3
    start_recovery: float = 1.0

    def __post_init__(self) -> None:
        for name in ("gain_scale", "start_scale"):
            if not 0.0 < getattr(self, name) <= 1.0:
                raise ValueError(f"{name} must lie in (0, 1], got {getattr(self, name)}")
        require_finite(self, ("recovery", "start_recovery"), strict=False)  # [s]
        if not self.late_start >= 0.0:  # inf: no soft start
            raise ValueError(f"late_start must be non-negative [s], got {self.late_start}")
        if not self.hold_after > 0.0:
            raise ValueError(f"hold_after must be positive [s], got {self.hold_after}")


DEFAULT_POLICY = DegradedPolicy()  # the default (`run_arm_closed_loop`'s argument)


def _ramp(low: float, duration: float) -> float:
    """The rate [1/s] of a linear climb from low to 1 in duration [s] (inf: at once)."""
    return math.inf if duration == 0.0 or low == 1.0 else (1.0 - low) / duration


def scaled_gains(gains: BacksteppingGains, scale: float) -> BacksteppingGains:
    """The gains k_eta1, k_eta2 and k_xi multiplied by scale (targets and the xi_1
    saturation unchanged)."""
    return replace(gains, k_eta1=gains.k_eta1 * scale, k_eta2=gains.k_eta2 * scale,
                   k_xi=tuple(k * scale for k in gains.k_xi))


@dataclass
class DegradedReaction:
    """The reaction of one run (module docstring): `nominal` gains, the `policy`;
    `scale` is the factor of the last tick (NaN before the first), `degraded_since`
    [s] when the current degraded spell began (None: not degraded), `ticks_degraded`
    counts them."""

    nominal: BacksteppingGains
    policy: DegradedPolicy = field(default_factory=DegradedPolicy)
    scale: float = field(default=math.nan, init=False)
    _rate: float = field(default=math.inf, init=False)  # [1/s] of the ramp back to 1
    degraded_since: float | None = field(default=None, init=False)
    ticks_degraded: int = field(default=0, init=False)
    _t: float | None = field(default=None, init=False)

    def gains(self, t: float, degraded: bool) -> BacksteppingGains:
        """The backstepping gains for the tick at t [s] whose estimate is (not)
        degraded; DegradedHold once degraded for longer than policy.hold_after."""
        p = self.policy
        dt = 0.0 if self._t is None else t - self._t
        if self._t is None:  # the first estimate: a late one starts soft
            late = t > p.late_start
            self.scale = p.start_scale if late else 1.0
            self._rate = _ramp(p.start_scale, p.start_recovery)
        self._t = t
        if degraded:
            self.ticks_degraded += 1
            if self.degraded_since is None:
                self.degraded_since = t
            if t - self.degraded_since > p.hold_after:
                raise DegradedHold(f"hoop estimate degraded for {t - self.degraded_since:.3f} s "
                                   f"(since t = {self.degraded_since:.3f} s)")
            if p.gain_scale < self.scale:  # (a start's lower ramp goes on)
                self.scale, self._rate = p.gain_scale, _ramp(p.gain_scale, p.recovery)
        else:
            self.degraded_since = None
            self.scale = min(1.0, self.scale + self._rate * dt) if self.scale < 1.0 else 1.0
        return self.nominal if self.scale == 1.0 else scaled_gains(self.nominal, self.scale)


def tick_policy(estimator: str, nominal: BacksteppingGains, hold_after: float
                ) -> tuple[float, DegradedReaction | None]:
    """What the control tick judges an estimator's estimate by (hoop_control's choice):
    (the stale estimate's hold_after [s], the reaction). The camera's estimate carries
    its uncertainty, so the degraded reaction judges it and its stale rule waits at
    least as long as the reaction's hold (a burst of lost frames, 250 ms on average, is
    no reason for the safe hold while the estimate is good); any other estimator's is
    held once stale for hold_after, without a reaction."""
    if estimator != "camera":
        return hold_after, None
    reaction = DegradedReaction(nominal)
    return max(hold_after, reaction.policy.hold_after), reaction

