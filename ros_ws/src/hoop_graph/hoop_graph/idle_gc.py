"""Garbage collection between callbacks, never inside one (issue #16).

CPython's collector runs when allocations pass a threshold: inside whatever callback
allocated last, a tick's included, and a full collection walks every object the process
holds (the model, pinocchio's, the periodic LQR's tables: milliseconds). A node process
therefore, once started, moves every object it holds into the permanent generation
(`gc.freeze()`: never walked again), turns the automatic collector off, and calls
`IdleCollector.collect()` where the executor is idle, between callbacks: the collection
CPython would have done by then (the same thresholds, `gc.get_threshold()`), at a time
no tick is waiting for it. Its durations are counted (`values()`, on /diagnostics).
"""

from __future__ import annotations

import gc
import time


class IdleCollector:
    """The collector of one node process (module docstring); `start()` after start-up."""

    def __init__(self) -> None:
        self.collections = [0, 0, 0]  # by the oldest generation collected
        self.max_ns = 0
        self.total_ns = 0
        self.frozen = 0
        self.active = False

    def start(self) -> None:
        """Collect once, freeze what survives, turn the automatic collector off."""
        gc.collect()
        gc.freeze()
        self.frozen = gc.get_freeze_count()
        gc.disable()
        self.active = True

    def stop(self) -> None:
        """The automatic collector back on (the process ends its main loop)."""
        if self.active:
            gc.enable()
            self.active = False

    def collect(self) -> None:
        """The collection due by CPython's thresholds, if any (call between callbacks)."""
        if not self.active:
            return
        t0, t1, t2 = gc.get_threshold()
        c0, c1, c2 = gc.get_count()
        if c0 < t0:
            return
        generation = 2 if c1 >= t1 and c2 >= t2 else 1 if c1 >= t1 else 0
        started = time.perf_counter_ns()
        gc.collect(generation)
        spent = time.perf_counter_ns() - started
        self.collections[generation] += 1
        self.total_ns += spent
        self.max_ns = max(self.max_ns, spent)

    def values(self) -> dict[str, object]:
        """Diagnostics: collections by generation, the longest [ms], objects frozen."""
        return {"gc_idle": self.active, "gc_collections": sum(self.collections),
                "gc_full_collections": self.collections[2], "gc_ms_max": self.max_ns * 1e-6,
                "gc_frozen_objects": self.frozen}
