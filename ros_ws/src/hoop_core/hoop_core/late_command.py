"""What the plant applies over a tick whose command is late (issue #16), ROS-free: the rule
hoop_sim runs in real time and the offline loop emulates (`LateCommandPlant`).

In real time the plant must integrate [t_k, t_k+1] on time whether or not the command
stamped t_k has come. It then applies `late_command(policy, history, k)` from the last
commands it received (`CommandHistory`, by tick; a command that comes after its tick is
still recorded: it is the freshest knowledge of the controller's trajectory):

- `hold`: the newest command received, u_a of tick k_a < k, held (a zero-order hold of
  the command sequence, what the plant did before);
- `extrapolate` (default): the line through the two newest commands (u_a of tick k_a,
  u_b of tick k_b < k_a) continued to tick k,
  u = u_a + (k - k_a) / (k_a - k_b) (u_a - u_b):
  a first-order hold of the command sequence, continued MAX_EXTRAPOLATION_TICKS ticks
  at most and held from there. Along the orbit the command is a smooth
  function of time (the law of a smooth state), so its error is O((k - k_a)^2 T^2 u'')
  where the hold's is O((k - k_a) T u'): one order of the period better, with no extra
  topic and no work in the controller. Where the sequence is not smooth the line is
  wrong, and worse than the hold: through a step (the safe hold beginning, a torque
  bound of the arm's QP taking over) it continues the jump, two ticks ahead three times
  it, past what the controller's bounds allowed (seen: the arm's wrist torques driven to
  their effort limits, a joint from 0.06 to 4.27 rad/s in one period). So each component
  is extrapolated only where the third newest command (u_c of tick k_c < k_b) says the
  line is the better guess: with n = k - k_a ticks ahead, u' the line's slope and u'' the
  slopes' change (per tick^2), the line's estimated error n (n + k_a - k_b) |u''| / 2
  below half the hold's n |u'| (the bias is the hold's: a held value is a command the
  controller chose inside its bounds, the line can leave their range; a step, one tick
  ahead, is a tie without it); elsewhere, and with fewer than three commands received,
  u_a is held.

The command of each tick stays the controller's (SPEC §6: one JointState effort command
per tick); the rule only fills a tick the controller missed, and is reported
(held_ticks, late_commands on hoop_sim's diagnostics). docs/ros_graph.md "Real time"
gives the measurement that chose the default.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from hoop_core.model import check_vector

LATE_POLICIES = ("hold", "extrapolate")
DEFAULT_LATE_POLICY = "extrapolate"
# The line is continued this many ticks past the newest command at most, then held: a
# controller silent for longer (a start-up, a stall) would otherwise drive the plant with
# an unbounded ramp (seen: the hoop off the pole at 0.92 s of a real-time run).
MAX_EXTRAPOLATION_TICKS = 5


def check_policy(policy: str) -> str:
    """policy if it is one of LATE_POLICIES; ValueError naming them otherwise."""
    if policy not in LATE_POLICIES:
        raise ValueError(f"late-command policy {policy!r}: expected one of {LATE_POLICIES}")
    return policy


class CommandHistory:
    """The three newest commands received, by tick (older or repeated ticks are ignored):
    `newest`, `before` and `earliest` (None until received)."""

    def __init__(self, initial: np.ndarray) -> None:
        """initial: the command held before any is received (tick -1)."""
        self.newest: tuple[int, np.ndarray] = (-1, np.array(initial, dtype=float))
        self.before: tuple[int, np.ndarray] | None = None
        self.earliest: tuple[int, np.ndarray] | None = None

    def add(self, k: int, u: np.ndarray) -> None:
        """The command u received for tick k."""
        if k <= self.newest[0]:
            return
        if self.newest[0] >= 0:
            self.earliest, self.before = self.before, self.newest
        self.newest = (k, np.array(u, dtype=float))


def late_command(policy: str, history: CommandHistory, k: int) -> np.ndarray:
    """The command applied over tick k, whose own command has not come (module docstring);
    a new array. ValueError if policy is unknown or the history already holds tick k."""
    check_policy(policy)
    k_a, u_a = history.newest
    if k_a >= k:
        raise ValueError(f"tick {k}'s command is in the history (newest tick {k_a}): not late")
    if policy == "hold" or history.earliest is None:
        return u_a.copy()
    (k_b, u_b), (k_c, u_c) = history.before, history.earliest
    ahead = min(k - k_a, MAX_EXTRAPOLATION_TICKS)  # then held: a stall never runs away
    slope = (u_a - u_b) / (k_a - k_b)  # per tick
    curvature = 2.0 * (slope - (u_b - u_c) / (k_b - k_c)) / (k_a - k_c)  # per tick^2
    smooth = ahead * (ahead + k_a - k_b) * np.abs(curvature) < ahead * np.abs(slope)
    return np.where(smooth, u_a + ahead * slope, u_a)


class LateCommandPlant:
    """A plant (anything with reset(q, nu) and advance(u, duration), e.g.
    `hoop_core.plant.ModelPlant` or TALOS's `ArmTorquePlant`) whose commands come late
    with probability `rate` per tick, independently (numpy default_rng(seed), restarted
    at each reset, one draw per tick): a late tick applies `late_command(policy, ...)`
    instead of its u, which is recorded in the history afterwards (it came after its
    tick), as hoop_sim does in real time. late_at: ticks late whatever the draw, each
    with the number of ticks (>= 1) after its own that its command arrives (a burst as
    the graph has them: the commands of ticks k and k + 1 both arriving two ticks late
    leave tick k + 1 extrapolated from k - 1 and k + 2 from k); a drawn late tick's
    command arrives one tick after. `acceleration(u)` (where the wrapped plant has
    one: the model's contact force of the loop) is under the command the tick applies.
    Every other attribute is the wrapped plant's. `late_ticks` counts the late ticks
    since the reset, `advances` the ticks."""

    def __init__(self, plant: Any, rate: float, seed: int = 0,
                 policy: str = DEFAULT_LATE_POLICY,
                 late_at: Mapping[int, int] | None = None) -> None:
        if not 0.0 <= rate <= 1.0:
            raise ValueError(f"late-command rate must be in [0, 1], got {rate}")
        self.late_at = dict(late_at or {})
        if any(int(d) != d or d < 1 for d in self.late_at.values()):
            raise ValueError(f"late_at: the delays must be whole ticks >= 1, got "
                             f"{self.late_at}")
        self.plant, self.rate, self.seed, self.policy = plant, rate, seed, check_policy(policy)
        if hasattr(plant, "acceleration"):
            self.acceleration = self._acceleration
        self._start()

    def _start(self) -> None:
        self._rng = np.random.default_rng(self.seed)
        self._history: CommandHistory | None = None
        self._late: bool | None = None  # this tick's draw, once made
        self._in_flight: list[tuple[int, int, np.ndarray]] = []  # (arrival, tick, u)
        self.late_ticks = 0
        self.advances = 0

    def __getattr__(self, name: str) -> Any:
        return getattr(self.plant, name)

    def reset(self, *args: Any, **kwargs: Any) -> Any:
        """Reset the wrapped plant and the late ticks' draw."""
        self._start()
        return self.plant.reset(*args, **kwargs)

    def applied_command(self, u: np.ndarray) -> np.ndarray:
        """The command this tick applies for the controller's u: u, or the late-command
        rule's when this tick's draw says late."""
        u = np.asarray(u, dtype=float)
        if self._history is None:  # before the first command: the plant held nothing
            applied = getattr(self.plant, "applied", None)
            self._history = CommandHistory(np.zeros_like(u) if applied is None else applied)
        if self._late is None:
            drawn = bool(self._rng.random() < self.rate)
            self._late = drawn or self.advances in self.late_at
        return late_command(self.policy, self._history, self.advances) if self._late else u

    def _acceleration(self, u: np.ndarray) -> np.ndarray:
        """The wrapped plant's acceleration under the command this tick applies."""
        return self.plant.acceleration(self.applied_command(u))

    def advance(self, u: np.ndarray, duration: float) -> Any:
        """Advance the wrapped plant over one tick with u, or the late-command rule."""
        applied = self.applied_command(u)
        self.late_ticks += self._late
        k = self.advances
        delay = self.late_at.get(k, 1) if self._late else 0
        self._in_flight.append((k + delay, k, check_vector(u, np.size(u), "u")))
        self.advances += 1
        arrived = [c for c in self._in_flight if c[0] <= self.advances]
        self._in_flight = [c for c in self._in_flight if c[0] > self.advances]
        for _, tick, command in sorted(arrived, key=lambda c: c[:2]):
            self._history.add(tick, command)
        self._late = None
        return self.plant.advance(applied, duration)
