"""How hoop-launch schedules the graph's processes in real time, as a robot's control
computer does (issue #16).

In realtime mode the plant, the controller and the camera are the loop: they run at
SCHED_FIFO (hoop_sim 80 above hoop_control 70 above hoop_vision_emu 60, all above every
time-shared process), hoop_sim and the camera pinned to the last core, the controller
alone on the one before (`rt_cores`), so that nothing of lower priority delays a tick;
the recorder below them (SCHED_FIFO 10) on any core. Two cores, not one: a
tick costs hoop_sim about 2 ms and hoop_control 3-4 ms of CPU on this machine
(docs/ros_graph.md), together more than the 5 ms period. The camera is in the loop too:
time-shared on a loaded machine its frames came later than their latency, and the
controller, which waits for its first estimate, never started. It shares the plant's
core, not the controller's: below the controller on its core (3-4 ms of every 5 ms
period, with the camera's PnP 3-5 ms per 20 ms frame) it was starved, its frames came
more than the estimator's history late and were discarded, and the estimate went stale
into the safe hold with the camera running (docs/ros_graph.md, "Real time"); the plant's
core has room (about 2 ms per period). The recorder is real-time too, below the loop:
time-shared on this loaded machine (load 20-25) it got 2.5 % of a core, fell seconds
behind, and the graph's reliable writers, whose samples it held unread, stalled (hoop_sim
was found spinning at 91 % of its core, no tick for minutes); it polls its subscriptions
(hoop_bringup.recorder: a fraction of the CPU of one callback per message), so at
SCHED_FIFO 10 it keeps up without taking the loop's time. Every SCHED_FIFO
node blocks between ticks (hoop_sim on its wall-clock timer, the others on /clock or
their inputs, in rcl_wait), so it uses its core only for the tick's work; Linux's
real-time throttling (sched_rt_runtime_us, 95 % by default) bounds what a runaway one
could take anyway.

The policy is set in the child before exec (`child_setup`, a subprocess preexec_fn), so
every thread the node creates (the DDS receive threads that deliver its commands too)
inherits it. Where the OS refuses (no root, no CAP_SYS_NICE or rtprio limit, fewer
cores), the child goes on with normal scheduling: the launcher compares what it asked
with what the process got (`applied`) and logs a warning naming the node. `--no-rt` and
`--no-pin` turn the priorities and the pinning off; lockstep runs use neither.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

# SCHED_FIFO; the recorder lowest, on any core (RT_CORES has no entry for it).
RT_PRIORITIES = {"hoop_sim": 80, "hoop_control": 70, "hoop_vision_emu": 60,
                 "hoop_recorder": 10}
RT_CORES = {"hoop_sim": -1, "hoop_control": -2, "hoop_vision_emu": -1}  # of our cores


def rt_cores() -> dict[str, int]:
    """The core of each real-time node (RT_CORES: indices into the cores allowed to us,
    in order); none with one core only (pinning would then share it anyway)."""
    cpus = sorted(os.sched_getaffinity(0))
    if len(cpus) < 2:
        return {}
    return {name: cpus[index] for name, index in RT_CORES.items()}


@dataclass(frozen=True)
class Scheduling:
    """What a node process is given: rt_priority (SCHED_FIFO priority, 0 = SCHED_OTHER),
    cpus (the cores it may run on, None = any) and nice (SCHED_OTHER only)."""

    rt_priority: int = 0
    cpus: frozenset[int] | None = None
    nice: int = 0

    def describe(self) -> str:
        """`SCHED_FIFO 80 on cpus [1]` or `SCHED_OTHER nice 10`."""
        policy = (f"SCHED_FIFO {self.rt_priority}" if self.rt_priority
                  else f"SCHED_OTHER nice {self.nice}")
        return policy + ("" if self.cpus is None else f" on cpus {sorted(self.cpus)}")


def plan(name: str, nice: int, realtime: bool, rt: bool = True, pin: bool = True
         ) -> Scheduling:
    """The scheduling of node `name` (its SCHED_OTHER nice value `nice`): in realtime
    mode with rt, the nodes of RT_PRIORITIES at SCHED_FIFO (nice does not apply); with
    pin, those on their `rt_cores()`; otherwise (lockstep, other nodes, or both off)
    time-shared at nice on any core."""
    if not realtime or name not in RT_PRIORITIES:
        return Scheduling(nice=nice)
    core = rt_cores().get(name) if pin else None
    return Scheduling(RT_PRIORITIES[name] if rt else 0,
                      None if core is None else frozenset({core}), 0 if rt else nice)


def child_setup(scheduling: Scheduling, warn: Callable[[str], None]) -> None:
    """Apply `scheduling` to the calling process (in the child before exec: inherited by
    every thread). A refusal (PermissionError, or OSError: no such core) is reported
    through warn and the process keeps the normal scheduling."""
    if scheduling.nice:
        os.nice(scheduling.nice)
    if scheduling.cpus is not None:
        try:
            os.sched_setaffinity(0, scheduling.cpus)
        except OSError as error:
            warn(f"cannot pin to cpus {sorted(scheduling.cpus)}: {error}")
    if scheduling.rt_priority:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(scheduling.rt_priority))
        except OSError as error:
            warn(f"cannot run at SCHED_FIFO {scheduling.rt_priority}: {error}; normal "
                 f"scheduling")


# Fast DDS's asynchronous thread (`dds.asyn.*`: heartbeats, retransmissions, discovery;
# the graph's publications are synchronous, in the node's own thread). At the node's
# SCHED_FIFO priority it was seen spinning (57 s of CPU in 56 s, in hoop_sim during the
# start-up handshake), starving hoop_vision_emu below it on the same core: the run could
# not start. It is created time-shared: a default participant profile sets its thread
# settings (Fast DDS's `builtin_controllers_sender_thread`, SCHED_OTHER at nice 0), so it
# never runs at the node's priority, where a scan of /proc after it exists (what the
# launcher did before) left it there until found. The receive threads keep the node's.
PROFILE_ENV = "FASTRTPS_DEFAULT_PROFILES_FILE"  # Fast DDS 2.x; 3.x reads FASTDDS_...
PROFILE_ENVS = (PROFILE_ENV, "FASTDDS_DEFAULT_PROFILES_FILE")
PROFILE_NAME = "fastdds_threads.xml"
THREAD_PROFILE = """<?xml version="1.0" encoding="UTF-8"?>
<!-- hoop-launch (hoop_bringup.scheduling): every participant's asynchronous thread
     time-shared, whatever the node's real-time priority. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <participant profile_name="hoop_graph_threads" is_default_profile="true">
      <rtps>
        <builtin_controllers_sender_thread>
          <scheduling_policy>0</scheduling_policy>
          <priority>0</priority>
        </builtin_controllers_sender_thread>
      </rtps>
    </participant>
  </profiles>
</dds>
"""


def thread_profile_env(folder: Path, environ: Mapping[str, str]) -> dict[str, str] | None:
    """The environment entries that have every node's Fast DDS participant create its
    asynchronous thread time-shared (the profile THREAD_PROFILE, written into folder);
    None if `environ` names a profile file of its own (PROFILE_ENVS: the user's profile
    then decides, and the caller says so)."""
    if any(environ.get(name) for name in PROFILE_ENVS):
        return None
    path = (folder / PROFILE_NAME).resolve()
    path.write_text(THREAD_PROFILE)
    return {name: str(path) for name in PROFILE_ENVS}


def applied(pid: int, wanted: Scheduling) -> str | None:
    """None if process pid runs as `wanted` asked (policy, priority, cores), else what it
    got instead, as text (the launcher logs it as a warning)."""
    try:
        policy = os.sched_getscheduler(pid)
        priority = os.sched_getparam(pid).sched_priority
        cpus = os.sched_getaffinity(pid)
    except OSError as error:  # the process is gone
        return f"cannot read its scheduling: {error}"
    problems = []
    if wanted.rt_priority and (policy != os.SCHED_FIFO or priority != wanted.rt_priority):
        problems.append(f"policy {policy} priority {priority}, not SCHED_FIFO "
                        f"{wanted.rt_priority}")
    if wanted.cpus is not None and cpus != set(wanted.cpus):
        problems.append(f"cpus {sorted(cpus)}, not {sorted(wanted.cpus)}")
    return "; ".join(problems) or None
