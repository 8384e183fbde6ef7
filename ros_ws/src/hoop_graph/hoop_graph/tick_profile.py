"""Where a node's tick goes (issue #16): wall time by part (take, convert, compute, build,
publish), summed over the ticks of a diagnostics window, reported as the mean per tick
[ms] on /diagnostics (`tick_ms_<part>`, and `tick_ms_total`).

Use: `start()` where a part begins a tick's work (or `lap(part)` to close the previous
part and begin the next), `end_tick()` once per tick. perf_counter_ns only: about a
microsecond per lap. `take` is rclpy's: the executor's wake-up and the message's
deserialization before the callback, not seen from Python; it is in `tick_cpu_ms`, the
process's CPU time (every thread: DDS's too) per tick over the window.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

PARTS = ("convert", "compute", "build", "publish")


class TickProfile:
    """Wall time [ns] by part over a window of ticks (module docstring)."""

    def __init__(self, parts: Sequence[str] = PARTS) -> None:
        self.parts = tuple(parts)
        self._sums = dict.fromkeys(self.parts, 0)
        self._ticks = 0
        self._t = time.perf_counter_ns()
        self._cpu_ns = time.process_time_ns()

    def start(self) -> None:
        """A part begins now."""
        self._t = time.perf_counter_ns()

    def lap(self, part: str) -> None:
        """The running part was `part`: add its time; the next one begins now."""
        now = time.perf_counter_ns()
        self._sums[part] += now - self._t
        self._t = now

    def end_tick(self) -> None:
        """One more tick in the window."""
        self._ticks += 1

    def values(self) -> dict[str, float]:
        """Mean per tick [ms] of each part and their total over the window since the last
        call (none without ticks); starts a new window."""
        if not self._ticks:
            return {}
        values = {f"tick_ms_{part}": total * 1e-6 / self._ticks
                  for part, total in self._sums.items()}
        values["tick_ms_total"] = sum(self._sums.values()) * 1e-6 / self._ticks
        cpu = time.process_time_ns()
        values["tick_cpu_ms"] = (cpu - self._cpu_ns) * 1e-6 / self._ticks
        self._cpu_ns = cpu
        self._sums = dict.fromkeys(self.parts, 0)
        self._ticks = 0
        return values
