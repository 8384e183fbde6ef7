"""proxsuite's ProxQP in its portable build, so that a QP's answer is the same bits in every
process and on every x86-64 machine: `from hoop_core.proxqp import proxqp` (the module
`proxsuite.proxqp`: `proxqp.dense.QP`, ...).

Why not plain `import proxsuite`: at import it loads the build for the widest vector
instructions the CPU has (AVX-512, else AVX2, else the portable one). The vector builds'
answers depend in their last bits on where their work buffers fall in memory, which
changes from one process to the next: the same 0.3 s of TALOS's arm from a launch state
(`run_arm_closed_loop`, the torque QP's bounds active) run in 4 processes gave 2 different
trajectories with the AVX-512 build and 2 with the AVX2 build, and 1 (4 of 4 identical)
with the portable build. That broke the lockstep graph's bit identity with the offline
loop and the "same seed, same result" of a study, and a vector build also answers
differently on a machine with other instructions. The price is small: a 7-variable QP
with 7 general and 7 box bounds, re-solved 3000 times with a moving linear term, took
138 us median with the portable build against 121 us with the AVX-512 one (this 2-core
machine, under `chrt -f 50`; a one-off measurement, not a kept benchmark).

This module loads the package with its instruction-set probe answering "none": import it
before anything imports `proxsuite` (hoop_core's modules that solve QPs import it from
here). If `proxsuite` was already imported with a vector build, importing this module
raises ImportError naming it, rather than solving QPs irreproducibly: two builds cannot be
loaded in one process.
"""

from __future__ import annotations

import importlib.util
import sys
import types

PORTABLE_BUILD = "proxsuite.proxsuite_pywrap"


def _load_portable() -> types.ModuleType:
    """The `proxsuite` package with its portable build loaded (the module docstring)."""
    loaded = sys.modules.get("proxsuite")
    if loaded is None:
        spec = importlib.util.find_spec("proxsuite")
        if spec is None or spec.loader is None:
            raise ImportError("proxsuite is not installed (requirements.lock pins it)")
        probe = types.ModuleType("proxsuite.instructionset")
        probe.has_AVX512F = probe.has_AVX2 = lambda: False  # type: ignore[attr-defined]
        sys.modules[probe.__name__] = probe
        loaded = importlib.util.module_from_spec(spec)
        sys.modules["proxsuite"] = loaded
        try:
            spec.loader.exec_module(loaded)
        except BaseException:
            del sys.modules["proxsuite"], sys.modules[probe.__name__]
            raise
    build = getattr(loaded, "_submodule", None)
    if getattr(build, "__name__", None) != PORTABLE_BUILD:
        raise ImportError(
            f"proxsuite was imported before hoop_core.proxqp with its build "
            f"{getattr(build, '__name__', build)!r}, whose answers differ in their last bits "
            f"from one process to the next: import hoop_core.proxqp first")
    return loaded


proxqp = _load_portable().proxqp
