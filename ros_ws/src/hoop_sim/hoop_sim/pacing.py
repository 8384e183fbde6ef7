"""hoop_sim's real-time pacing statistics (ROS-free): the tick timer's periods against
the nominal one (jitter percentiles, missed ticks) and the commands that missed their
tick (held ticks: integrated with the last command held; late commands: arrived after
their tick was integrated)."""

from __future__ import annotations

from dataclasses import dataclass, field

from hoop_graph.node import Histogram

MISSED_TICK_RATIO = 1.5  # a timer period this many times the nominal one skipped ticks
HISTOGRAM_BIN_NS = 10_000  # 10 us bins of the timing statistics
JITTER_HISTOGRAM_NS = 50_000_000  # tick period jitter counted within +-50 ms


@dataclass
class RealtimePacing:
    """Counters of the realtime tick timer and of the commands (module docstring)."""

    jitter: Histogram = field(default_factory=lambda: Histogram(
        -JITTER_HISTOGRAM_NS, JITTER_HISTOGRAM_NS, HISTOGRAM_BIN_NS))
    last_timer_ns: int | None = None
    timer_periods: int = 0
    missed_ticks: int = 0
    held_ticks: int = 0
    first_held_tick: int | None = None
    late_commands: int = 0

    def timer_fired(self, now_ns: int, nominal_ns: int) -> None:
        """The tick timer fired at now_ns (steady clock) with the nominal period [ns]."""
        if self.last_timer_ns is not None:
            period = now_ns - self.last_timer_ns
            self.timer_periods += 1
            self.jitter.add(period - nominal_ns)
            if period > MISSED_TICK_RATIO * nominal_ns:
                self.missed_ticks += round(period / nominal_ns) - 1
        self.last_timer_ns = now_ns

    def held(self, k: int) -> None:
        """Tick k had no command in time: integrated with the last one held."""
        self.held_ticks += 1
        if self.first_held_tick is None:
            self.first_held_tick = k

    def values(self, control_period: float) -> dict[str, object]:
        """The diagnostics (times in ms, first_held_time [s], -1 if none)."""
        p1, p50, p99 = self.jitter.percentiles_ms((1, 50, 99))
        return dict(
            tick_jitter_ms_p1=p1, tick_jitter_ms_p50=p50, tick_jitter_ms_p99=p99,
            timer_periods=self.timer_periods, missed_ticks=self.missed_ticks,
            held_ticks=self.held_ticks, late_commands=self.late_commands,
            first_held_time=(-1.0 if self.first_held_tick is None
                             else self.first_held_tick * control_period))
