"""Garbage collection between callbacks (hoop_graph.idle_gc): off inside, due ones done
at the idle points, cycles still freed."""

from __future__ import annotations

import gc
import weakref

from hoop_graph.idle_gc import IdleCollector


class _Cycle:
    def __init__(self) -> None:
        self.me = self


def test_collects_only_when_asked_and_frees_cycles() -> None:
    collector = IdleCollector()
    try:
        collector.start()
        assert not gc.isenabled() and collector.frozen > 0
        refs = []
        for _ in range(5 * gc.get_threshold()[0]):
            cycle = _Cycle()
            refs.append(weakref.ref(cycle))
        del cycle
        assert all(r() is not None for r in refs)  # nothing collected inside "the tick"
        collector.collect()
        assert sum(r() is not None for r in refs) == 0
        values = collector.values()
        assert values["gc_collections"] == 1 and values["gc_ms_max"] > 0.0
        collector.collect()  # nothing due now
        assert collector.values()["gc_collections"] == 1
    finally:
        collector.stop()
        gc.unfreeze()
    assert gc.isenabled()


def test_inactive_collector_does_nothing() -> None:
    collector = IdleCollector()
    collector.collect()
    assert collector.values()["gc_collections"] == 0 and gc.isenabled()
