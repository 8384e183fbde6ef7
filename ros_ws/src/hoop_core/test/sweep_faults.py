"""Trial functions with faults for test_sweep.py, importable by the spawned workers of
the local backend (test_sweep puts this folder on sys.path; workers inherit it)."""

from __future__ import annotations

import multiprocessing
import os

from hoop_core.sweep.spec import SweepSpec
from hoop_core.sweep.trial import draw

RAISES = 3  # this trial raises
DIES = 5  # this trial's worker process dies (in a worker only, never the test's process)


def faulty_trial(spec: SweepSpec, index: int) -> dict:
    """A fast stand-in for run_trial: a synthetic row; trial RAISES raises, trial DIES
    kills its worker."""
    if index == RAISES:
        raise RuntimeError(f"trial {index} broke on purpose")
    if index == DIES and multiprocessing.parent_process() is not None:
        os._exit(17)
    values = draw(spec, index).values
    return {"trial": index, **values, "success": index % 2 == 0, "captured": index % 2 == 0,
            "stop_reason": "completed", "error": "", "wall_time": 0.0}
