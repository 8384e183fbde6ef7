"""Where the trials run: `local` (this machine) or `ray` (a Ray cluster or a local Ray
runtime). Both are an iterator of finished (index, row) pairs, in completion order; the
caller stores and reports them (one code path apart from the dispatch).

Every task runs `trial.safe_trial(fn, spec, index)`: a trial that raises gives its error
row. A worker that dies (a crash, a kill, out of memory) is retried once; if it dies
again the trial's row records the error (`trial.error_row`) and the sweep goes on.

- local, jobs = 1: in this process, one trial after the other (a dying trial ends the
  sweep; `--resume` continues it).
- local, jobs > 1: a `concurrent.futures.ProcessPoolExecutor` of `jobs` spawned workers
  with at most `jobs` trials in flight, so that when the pool breaks the trials in
  flight are known: each is retried alone in a fresh one-worker pool, then the sweep
  goes on with a fresh pool.
- ray: `ray.init(address=...)` joins a running cluster (`ray start --head` on the head
  node, `ray start --address HEAD:6379` on the others), without an address a local
  runtime of `jobs` CPUs; one `ray.remote(max_retries=1)` task per trial (Ray retries a
  task whose worker died), one CPU each. A runtime already up in this process
  (`ray.is_initialized()`) is used as it is and left running.
"""

from __future__ import annotations

import multiprocessing
from collections.abc import Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool

from hoop_core.sweep.spec import SweepSpec
from hoop_core.sweep.trial import TrialFunction, error_row, run_trial, safe_trial

BACKENDS = ("local", "ray")
Finished = Iterator[tuple[int, dict]]


def _pool(jobs: int) -> ProcessPoolExecutor:
    # spawn: no fork of a process that may hold BLAS / OpenMP threads
    return ProcessPoolExecutor(jobs, multiprocessing.get_context("spawn"))


def _died(spec: SweepSpec, index: int, error: BaseException) -> dict:
    return error_row(spec, index, f"worker died twice: {type(error).__name__}: {error}")


def _retry_alone(fn: TrialFunction, spec: SweepSpec, index: int) -> dict:
    """The trial in a fresh one-worker pool; its error row if that worker dies too."""
    with _pool(1) as pool:
        try:
            return pool.submit(safe_trial, fn, spec, index).result()
        except BrokenProcessPool as error:
            return _died(spec, index, error)


def run_local(spec: SweepSpec, indices: Sequence[int], jobs: int = 1,
              fn: TrialFunction = run_trial) -> Finished:
    """The trials `indices` on this machine (module docstring)."""
    if jobs == 1:
        for index in indices:
            yield index, safe_trial(fn, spec, index)
        return
    pending = list(reversed(indices))
    pool = _pool(jobs)
    running: dict[Future, int] = {}
    try:
        while pending or running:
            while pending and len(running) < jobs:
                index = pending.pop()
                running[pool.submit(safe_trial, fn, spec, index)] = index
            finished, _ = wait(running, return_when=FIRST_COMPLETED)
            broken = []
            for future in finished:
                index = running.pop(future)
                try:
                    yield index, future.result()
                except BrokenProcessPool:
                    broken.append(index)
            if broken:  # the pool is dead: every trial in flight died with it
                broken += running.values()
                running.clear()
                pool.shutdown(wait=True, cancel_futures=True)
                for index in sorted(broken):
                    yield index, _retry_alone(fn, spec, index)
                pool = _pool(jobs)
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)  # do not start the trials left
        raise
    pool.shutdown(wait=True)


def start_local_ray(cpus: int, attempts: int = 3) -> None:
    """Start a local Ray runtime of `cpus` CPUs. Ray 2.60 gives its raylet 30 s
    (hard-coded) to register with the GCS; on an overloaded machine that times out (seen
    at a load average of 15-20 on 2 cores), so up to `attempts` tries; RuntimeError
    with the last error after that."""
    import ray

    for attempt in range(attempts):
        try:
            ray.init(num_cpus=cpus, include_dashboard=False, log_to_driver=False)
            return
        except Exception as error:  # noqa: BLE001 - Ray raises a bare Exception here
            ray.shutdown()
            if attempt == attempts - 1:
                raise RuntimeError(f"no local Ray runtime after {attempts} attempts: "
                                   f"{error}") from error


def run_ray(spec: SweepSpec, indices: Sequence[int], jobs: int = 1,
            address: str | None = None, fn: TrialFunction = run_trial) -> Finished:
    """The trials `indices` as Ray tasks (module docstring)."""
    import ray

    owned = not ray.is_initialized()  # else: the runtime this process started (a bench)
    if owned and address:
        ray.init(address=address, log_to_driver=False)
    elif owned:
        start_local_ray(jobs)
    try:
        task = ray.remote(num_cpus=1, max_retries=1)(safe_trial)
        spec_ref = ray.put(spec)
        running = {task.remote(fn, spec_ref, index): index for index in indices}
        while running:
            finished, _ = ray.wait(list(running), num_returns=1)
            for ref in finished:
                index = running.pop(ref)
                try:
                    row = ray.get(ref)
                except (ray.exceptions.WorkerCrashedError, ray.exceptions.RayError) as error:
                    row = _died(spec, index, error)
                yield index, row
    finally:
        if owned:
            ray.shutdown()


def run_trials(spec: SweepSpec, indices: Sequence[int], backend: str = "local",
               jobs: int = 1, address: str | None = None,
               fn: TrialFunction = run_trial) -> Finished:
    """Finished (index, row) of the trials `indices` on `backend` (BACKENDS) with `jobs`
    workers (ray with an address: the cluster's CPUs); ValueError on a bad choice."""
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}; expected one of {', '.join(BACKENDS)}")
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ValueError(f"jobs must be a positive integer, got {jobs!r}")
    if address and backend != "ray":
        raise ValueError("--address is for the ray backend")
    if backend == "local":
        return run_local(spec, indices, jobs, fn)
    return run_ray(spec, indices, jobs, address, fn)
