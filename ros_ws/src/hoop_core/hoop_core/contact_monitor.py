"""Contact-loss events of the rolling model (issue #8).

The rolling model holds the hoop on the pole with a bilateral, frictional contact: its
contact force (`HoopPoleModel.contact_wrench`, from the accelerations under the applied
input) can pull (normal force < 0) or need more friction than the surfaces have. Either
means that the real hoop would leave or slide: the model no longer holds. The monitor
checks the force at every control instant (the state there and the input applied from
it) against `friction_coefficient` and records the events (intervals of lost contact,
with their worst normal force and friction ratio); with `stop` set the plant's owner
ends the run at the first one, with its reason.

Finding (docs/reliability.md): on the paper's scenario the transient after the start
needs a pulling contact for 45 ms (normal force down to -0.28 N), so the paper's run
itself loses contact; the default therefore records the event and goes on (the paper's
results are reproduced on the bilateral model), and `stop` is the strict mode.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from hoop_core.model import HoopPoleModel

NORMAL, FRICTION = "normal force", "friction"
ON_CONTACT_LOSS = ("record", "stop")


@dataclass
class ContactLossEvent:
    """An interval of lost contact: start and end [s] (end: the last instant still lost),
    the first cause (NORMAL: the pole would have to pull the hoop; FRICTION: |F_t| / F_n
    above the friction coefficient), the least normal force [N] and the largest friction
    ratio over the interval."""

    start: float
    cause: str
    normal_min: float
    friction_ratio_max: float
    end: float = math.nan

    def describe(self) -> str:
        """One line: what was lost, when, how badly."""
        if self.cause == NORMAL:
            what = f"normal force {self.normal_min:.3g} N < 0"
        else:
            what = f"friction ratio {self.friction_ratio_max:.3g} above the friction coefficient"
        return f"contact lost ({what}) at t = {self.start:.3f} s"


@dataclass
class ContactMonitor:
    """Checks the model's contact force at each control instant (module docstring).

    friction_coefficient: the surfaces' Coulomb coefficient (inf: friction never limits);
    the events so far are in `events`, the last sample's values in `normal` [N] and
    `friction_ratio`."""

    model: HoopPoleModel
    friction_coefficient: float = math.inf
    events: list[ContactLossEvent] = field(default_factory=list)
    normal: float = math.nan
    friction_ratio: float = math.nan
    _open: ContactLossEvent | None = None

    def __post_init__(self) -> None:
        if not (self.friction_coefficient > 0.0):  # also refuses NaN
            raise ValueError(f"friction_coefficient must be positive, got "
                             f"{self.friction_coefficient}")

    def check(self, t: float, q: np.ndarray, nu: np.ndarray, nu_dot: np.ndarray
              ) -> ContactLossEvent | None:
        """Check the contact at time t [s], state (q, nu), accelerations nu_dot under the
        input applied from there (`hoop_core.plant.model_acceleration`); the event if a new
        loss of contact starts here, else None."""
        wrench = self.model.contact_wrench(q, nu, nu_dot)
        normal, friction_ratio = wrench.normal, wrench.friction_ratio
        self.normal, self.friction_ratio = normal, friction_ratio
        cause = (NORMAL if normal <= 0.0
                 else FRICTION if friction_ratio > self.friction_coefficient else None)
        event = self._open
        if cause is None:
            self._open = None
            return None
        if event is not None:
            event.end = t
            event.normal_min = min(event.normal_min, normal)
            event.friction_ratio_max = max(event.friction_ratio_max, friction_ratio)
            return None
        self._open = ContactLossEvent(start=t, end=t, cause=cause, normal_min=normal,
                                      friction_ratio_max=friction_ratio)
        self.events.append(self._open)
        return self._open

    def summary(self) -> dict[str, object]:
        """The events for a summary or /diagnostics: their count, the first one (in words
        and its start [s]), the least normal force [N] and the largest friction ratio over
        all of them."""
        if not self.events:
            return {"contact_loss_events": 0}
        first = self.events[0]
        return {
            "contact_loss_events": len(self.events),
            "contact_loss_first": first.describe(),
            "contact_loss_first_time": first.start,
            "contact_loss_normal_min": min(e.normal_min for e in self.events),
            "contact_loss_friction_ratio_max": max(e.friction_ratio_max for e in self.events),
        }
