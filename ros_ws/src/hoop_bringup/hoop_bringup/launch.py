"""``hoop-launch``: run the hoop graph (hoop_sim, hoop_control, hoop_vision_emu and the
recorder) as separate processes, show its progress, stop it, and summarize the run.

    hoop-launch [--duration S] [--mode lockstep|realtime] [--plant ideal|talos_arm]
                [--arm-scenario NAME] [--physics model|mujoco]
                [--estimator camera|truth_samples]
                [--seed N] [--init NAME=VALUE ...] [--capture on|off]
                [--config FILE] [--out DIR]
                [--real-time-factor X] [--domain-id N] [--no-rt] [--no-pin]
                [--foxglove [PORT]] [--foxglove-host HOST] [--quiet]

Parameters: the nodes' config files (hoop_control/config/graph.yaml for the whole graph,
then each package's config/default.yaml), then --config FILE (a ROS params file: a `/**`
block for every node and/or blocks named after nodes), then the options; checked before
anything starts (exit 2 with the parameter named). The merged result is written to
<run>/params.yaml and given to every node (``--ros-args --params-file``). With plant
talos_arm (TALOS's arm holds the pole: `--plant talos_arm`, or `plant` in a config file)
every node gets the arm scenario's (`--arm-scenario`, default graph.yaml's arm_scenario)
control_period and vision_period, hoop_sim its plant_dt and plant_method (RK4 at 1 ms:
the offline arm loop's); hoop_control takes its spin and targets from it. On the arm the
run starts on the scenario's steady orbit, or with --init (hoop_sim's initial_state) from a
launch state (SPEC §8: the scenario's initial state with the overrides, the pole at rest
in its nominal pose, the arm at its nominal posture: hoop-offline --plant talos_arm
--init's start); hoop_control then gets cold_start (its camera estimator is handed
nothing, the orbit's state would be wrong: the pole is held until the estimate is good).
--capture on|off: hoop_control's capture strategy (ControllerConfig.capture; on the arm
with the working law on unless --capture off, as hoop-offline --plant talos_arm).

The run folder (default runs/<date>-<time>-<mode>/) receives the bag of every topic
(bag/, MCAP rosbag2), the nodes' output (logs/<node>.log), params.yaml, summary.json (the
keys of hoop-offline's, computed from the bag; `capture`: SPEC §8's verdict,
hoop_core.report.capture, with the law's start time of a cold start; on the arm also
`arm`: per joint the peak
torque and speed as fractions of the limits, the margins to the position limits and
the saturated periods, the manipulability along the run and the saturation counts of
hoop_control's shaping and of hoop_sim) and timeseries.npz.

Isolation: each run is a graph of its own. It runs in a DDS domain of its own
(`--domain-id N`; else ROS_DOMAIN_ID when set; else a free id of 200..232, claimed with
a lock file for the run's lifetime; a given id is locked too, and the tests take theirs
from 102..199: none takes a run's), and its nodes in a namespace of their own
(`/hoop_<pid>`; topic names stay absolute, SPEC §6): a node that sees a publisher on one
of its input topics from outside its graph (another graph on the same domain) stops
with an error naming it (hoop_graph.node.GraphNode.check_foreign_publishers). The domain
and the namespace are printed and written to <run>/graph.json.

The run ends when hoop_sim ends (duration reached, plant or controller stop; exit 0), on
SIGINT (Ctrl-C: exit 130) or SIGTERM (exit 143) whatever disposition the launcher
inherited (a background job of a shell starts with SIGINT ignored), or when a node dies
(exit 1, naming it). Stopping is ordered: hoop_sim, then, once the recorder has taken
everything, the other nodes, then the recorder (SIGINT, then SIGTERM, then SIGKILL after
a grace period each); the summary is written in every case. Exit 2: bad options or
parameters.

Real-time scheduling (realtime mode; hoop_bringup.scheduling): hoop_sim, hoop_control and
hoop_vision_emu run at SCHED_FIFO (80, 70, 60), hoop_sim and hoop_vision_emu pinned to
the last core, hoop_control to the one before; the recorder at SCHED_FIFO 10 on any
core; where the OS refuses, a warning names the node and it runs with normal
scheduling. Fast DDS's asynchronous thread is time-shared in every node (a default
participant profile, <run>/fastdds_threads.xml, unless FASTRTPS_DEFAULT_PROFILES_FILE
names one of the user's). `--no-rt`: no SCHED_FIFO; `--no-pin`: no pinning. What each node asked for
is written to <run>/graph.json (`scheduling`).

--foxglove [PORT]: also run the Foxglove bridge (hoop_bringup.foxglove_bridge, a process
of its own at the recorder's low priority), serving the graph's topics live on
ws://127.0.0.1:PORT (default 8765; 0: a free port, printed in logs/hoop_foxglove.log);
--foxglove-host HOST: listen on HOST instead (0.0.0.0: every interface).
"""

from __future__ import annotations

import argparse
import ctypes
import json
import math
import os
import signal
import subprocess
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml
from hoop_graph.contract import DIAGNOSTICS, GRAPH_QOS
from hoop_graph.domains import DOMAIN_ID_MAX, check_domain_id, claim_domain, hold_domain
from hoop_graph.node import BackgroundNode
from hoop_graph.params import (
    COMMON_SPECS,
    GRAPH_CONFIG,
    PLANTS,
    ParameterError,
    ParamSpec,
    check_config,
    config_file,
    parse_subscriber_counts,
)

from hoop_bringup import dds, foxglove_bridge, scheduling
from hoop_bringup.bag.errors import BagError
from hoop_bringup.bag.reader import bag_info
from hoop_bringup.bag.recover import recover
from hoop_bringup.run_data import (
    GraphRun,
    NodeStatus,
    arm_summary,
    capture_section,
    estimation_errors,
    summarize_run,
)
from hoop_control import control_node
from hoop_core.arm.feasibility import ARM_SCENARIOS
from hoop_core.estimation.estimators import ESTIMATORS
from hoop_core.params import CONTACT_COORDS
from hoop_core.report.metrics import jsonable
from hoop_core.timeseries import save_timeseries
from hoop_sim import sim_node
from hoop_vision_emu import vision_node

PROG = "hoop-launch"
EXIT_OK, EXIT_NODE_FAILED, EXIT_USAGE = 0, 1, 2
EXIT_INTERRUPTED = {signal.SIGINT: 130, signal.SIGTERM: 143}  # 128 + the signal
LAUNCH_DOMAIN_IDS = range(200, DOMAIN_ID_MAX + 1)  # tests 102..199, users 0..101
ALL_NODES = "/**"
RECORDER = "hoop_recorder"
RECORDER_PARAMETERS = ("use_sim_time", "output", "topics", "flush_interval")
# The recorder yields the CPU to the plant and the controller (its input is buffered by
# DDS, 10000 samples per topic): in lockstep the two are the critical path.
RECORDER_NICE = 10
POLL_S = 0.1
STOP_GRACE_S = (8.0, 3.0)  # after SIGINT, after SIGTERM; then SIGKILL
RECORDER_GRACE_S = (20.0, 5.0)  # it finishes the bag on SIGINT
IDLE_WINDOW_S = 0.3  # asleep at every sample for this long: idle
IDLE_SAMPLE_S = 0.01
IDLE_TIMEOUT_S = 20.0
SUMMARY_KEYS = ("gamma_dot_err_max", "z_o_err_max", "psi_abs_max", "phi_abs_max",
                "theta_dot_min", "contact_normal_min", "pole_xy_abs_max", "pole_alpha_abs_max",
                "pole_drift_rate", "pole_amplitude_growth", "realtime_factor")
REALTIME_KEYS = ("held_ticks", "late_commands", "missed_ticks", "timer_periods",
                 "tick_jitter_ms_p1", "tick_jitter_ms_p50", "tick_jitter_ms_p99",
                 "first_held_time")
LOCKSTEP_KEYS = ("command_wait_ms_p50", "command_wait_ms_p99")


@dataclass(frozen=True)
class NodeProcess:
    """A node of the graph: ROS node name, module run with `python -m`, its package's
    config/default.yaml (None for the recorder) and its parameter specs and settings."""

    name: str
    module: str
    package: str | None
    specs: tuple[ParamSpec, ...] = ()
    settings: type | None = None  # with a from_params(values) classmethod
    nice: int = 0
    parameters: tuple[str, ...] = ()  # without a package: the parameters it declares


GRAPH = (
    NodeProcess(RECORDER, "hoop_bringup.recorder", None, nice=RECORDER_NICE,
                parameters=RECORDER_PARAMETERS),
    NodeProcess("hoop_vision_emu", "hoop_vision_emu.vision_node", "hoop_vision_emu",
                vision_node.SPECS, vision_node.VisionSettings),
    NodeProcess("hoop_control", "hoop_control.control_node", "hoop_control",
                control_node.SPECS, control_node.ControlSettings),
    NodeProcess("hoop_sim", "hoop_sim.sim_node", "hoop_sim", sim_node.SPECS,
                sim_node.SimSettings),
)
SIM, CONTROL, VISION = "hoop_sim", "hoop_control", "hoop_vision_emu"
FOXGLOVE = NodeProcess(foxglove_bridge.NODE_NAME, "hoop_bringup.foxglove_bridge", None,
                       nice=RECORDER_NICE, parameters=foxglove_bridge.PARAMETERS)


def graph_nodes(foxglove: bool = False) -> tuple[NodeProcess, ...]:
    """The node processes of a run: GRAPH, and the Foxglove bridge if asked for."""
    return (*GRAPH, FOXGLOVE) if foxglove else GRAPH


class LaunchError(Exception):
    """A usage or configuration error (exit 2)."""


class Stopped(Exception):  # noqa: N818 (a signal, not an error)
    """SIGINT or SIGTERM reached the launcher: the run stops in order."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def _raise_stopped(signum: int, _frame: object) -> None:
    # Later signals are ignored: the ordered stop and the summary run to their end.
    for other in EXIT_INTERRUPTED:
        signal.signal(other, signal.SIG_IGN)
    raise Stopped(signum)


def graph_domain(option: int | None) -> tuple[int, str]:
    """The run's DDS domain id and where it comes from (module docstring). A given id is
    locked as a claimed one is (no test or claiming run takes it meanwhile); where another
    process holds it already (the test that started this run, or another graph: its
    foreign publishers are then refused), the source says so."""
    given = None
    if option is not None:
        given = check_domain_id(option), "--domain-id"
    elif os.environ.get("ROS_DOMAIN_ID", "").strip():
        try:
            given = check_domain_id(int(os.environ["ROS_DOMAIN_ID"])), "ROS_DOMAIN_ID"
        except ValueError as exc:
            raise LaunchError(f"ROS_DOMAIN_ID={os.environ['ROS_DOMAIN_ID']!r}: {exc}") from None
    if given is not None:
        domain, source = given
        return domain, source if hold_domain(domain) else f"{source}; held by another process"
    try:
        return claim_domain(LAUNCH_DOMAIN_IDS, fallback=False), "claimed"
    except RuntimeError as exc:
        raise LaunchError(str(exc)) from None


# ---- parameters ---------------------------------------------------------------------------
def _flatten(params: dict, prefix: str = "") -> dict[str, Any]:
    """Nested parameter dicts as ROS names (a.b)."""
    flat: dict[str, Any] = {}
    for key, value in params.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            flat.update(_flatten(value, f"{name}."))
        else:
            flat[name] = value
    return flat


def read_params_file(path: Path) -> dict[str, dict[str, Any]]:
    """A ROS params file as {node name or '/**': {parameter: value}} (a block of a node in
    any namespace, `/**/<node>` or `/<ns>/<node>`, under the node's name); raises
    LaunchError."""
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise LaunchError(f"cannot read {path}: {exc}") from None
    if not isinstance(data, dict):
        raise LaunchError(f"{path}: expected node blocks (`/**:` or `<node>:`) at the top")
    blocks = {}
    for node, block in data.items():
        params = block.get("ros__parameters") if isinstance(block, dict) else None
        if not isinstance(params, dict):
            raise LaunchError(f"{path}: block {node!r} has no `ros__parameters:` mapping")
        key = ALL_NODES if node == ALL_NODES else str(node).rsplit("/", 1)[-1]  # the name
        blocks[key] = _flatten(params)
    return blocks


def merged_parameters(config: Path | None,
                      nodes: Sequence[NodeProcess] = GRAPH) -> dict[str, dict[str, Any]]:
    """Every node's parameters: graph.yaml (all nodes), each package's default.yaml (its
    node), then the --config file (its `/**` block for all, named blocks for each)."""
    graph = read_params_file(config_file(*GRAPH_CONFIG)).get(ALL_NODES, {})
    params = {}
    for node in nodes:
        params[node.name] = dict(graph)
        if node.package is not None:
            for block in read_params_file(config_file(node.package)).values():
                params[node.name].update(block)
    if config is not None:
        blocks = read_params_file(config)
        unknown = sorted(set(blocks) - {ALL_NODES, *params})
        if unknown:
            raise LaunchError(f"{config}: unknown node block(s) {unknown}; nodes: "
                              f"{sorted(params)}")
        for node in nodes:
            params[node.name].update(blocks.get(ALL_NODES, {}))
            params[node.name].update(blocks.get(node.name, {}))
    return params


def apply_options(params: dict[str, dict[str, Any]], args: argparse.Namespace,
                  bag_dir: Path) -> None:
    """The command-line options on top of the files."""
    for node in GRAPH:
        if args.mode is not None:
            params[node.name]["mode"] = args.mode
        if args.real_time_factor is not None:
            params[node.name]["real_time_factor"] = args.real_time_factor
    for node in (SIM, CONTROL, VISION):  # the nodes declaring them (check_parameters)
        if args.plant is not None:
            params[node]["plant"] = args.plant
        if args.arm_scenario is not None:
            params[node]["arm_scenario"] = args.arm_scenario
    sim = params[SIM]
    if sim.get("plant") == "talos_arm":  # the scenario fixes the rates of the whole graph
        scenario = ARM_SCENARIOS.get(sim.get("arm_scenario"))
        if scenario is None:
            raise LaunchError(f"unknown arm scenario {sim.get('arm_scenario')!r}; expected one "
                              f"of {sorted(ARM_SCENARIOS)}")
        for node in GRAPH:
            params[node.name]["control_period"] = scenario.control_period
            params[node.name]["vision_period"] = scenario.vision_period
        sim["plant_dt"] = scenario.timing.plant_dt  # the arm's integration, as offline
        sim["plant_method"] = scenario.timing.plant_method
    if args.duration is not None:
        sim["duration"] = args.duration
    if args.physics is not None:
        sim["physics"] = args.physics
    if args.init:
        sim["initial_state"] = " ".join([str(sim.get("initial_state", "")), *args.init]).strip()
    if sim.get("plant") == "talos_arm" and str(sim.get("initial_state", "")).strip():
        params[CONTROL]["cold_start"] = True  # a launch state: no orbit to hand over
    if args.capture is not None:
        params[CONTROL]["capture"] = args.capture == "on"
    elif sim.get("plant") == "talos_arm" and params[CONTROL].get("controller") == "default":
        # the arm's working law carries the arm's capture strategy, as hoop-offline
        # --plant talos_arm's and the offline arm loop's (on the orbit it is the law)
        params[CONTROL]["capture"] = True
    if args.seed is not None:
        params[VISION]["seed"] = args.seed
    if args.estimator is not None:
        params[CONTROL]["estimator"] = args.estimator
    if sim.get("mode") == "realtime":  # no collection pause inside a real-time tick
        for node in (SIM, CONTROL, VISION):
            params[node]["idle_gc"] = True
    params[RECORDER]["output"] = str(bag_dir)
    if FOXGLOVE.name in params:
        params[FOXGLOVE.name]["port"] = args.foxglove
        params[FOXGLOVE.name]["host"] = args.foxglove_host


def check_parameters(params: dict[str, dict[str, Any]],
                     nodes: Sequence[NodeProcess] = GRAPH) -> dict[str, Any]:
    """Check every node's parameters as the node will (ROS-free) and keep only those it
    declares; returns the settings of hoop_sim and hoop_control; raises LaunchError
    naming the node and the parameter."""
    graph_names = set(read_params_file(config_file(*GRAPH_CONFIG)).get(ALL_NODES, {}))
    settings = {}
    shared: dict[str, dict[str, Any]] = {}
    for node in nodes:
        values = params[node.name]
        specs = (*COMMON_SPECS, *node.specs) if node.package is not None else ()
        known = ({"use_sim_time"} | {s.name for s in specs} if node.package is not None
                 else set(node.parameters))
        unknown = sorted(set(values) - known - graph_names)
        if unknown:
            raise LaunchError(f"{node.name}: unknown parameter(s) {unknown}; known: "
                              f"{sorted(known)}")
        if node.package is not None:
            try:
                values = check_config(specs, values)
                parse_subscriber_counts(values["wait_for_subscribers"])
                if node.settings is not None:
                    settings[node.name] = node.settings.from_params(values)
            except ParameterError as exc:
                raise LaunchError(f"{node.name}: {exc}") from None
            for spec in node.specs:
                shared.setdefault(spec.name, {})[node.name] = values[spec.name]
        params[node.name] = {k: v for k, v in values.items() if k in known}
    for name, by_node in shared.items():
        if len(set(by_node.values())) > 1:
            raise LaunchError(f"parameter {name} differs between nodes: {by_node}")
    return settings


def write_params(path: Path, params: dict[str, dict[str, Any]]) -> None:
    """The merged parameters as a ROS params file (one block per node)."""
    # A node's block as `/**/<node>`: it matches the node in the run's namespace.
    blocks = {name if name == ALL_NODES else f"{ALL_NODES}/{name}": {"ros__parameters": values}
              for name, values in params.items()}
    path.write_text(f"# Written by {PROG}: the parameters of every node of this run.\n"
                    + yaml.safe_dump(blocks, sort_keys=True))


# ---- processes ----------------------------------------------------------------------------
_PR_SET_PDEATHSIG = 1
_LIBC = ctypes.CDLL(None, use_errno=True) if sys.platform.startswith("linux") else None


def _child_warning(message: str) -> None:
    """A warning of the child setup, onto the child's output (its log; async-signal safe)."""
    os.write(2, f"[{PROG}] warning: {message}\n".encode())


def _child_setup(plan: scheduling.Scheduling) -> None:
    """In the child before exec (the launcher has no threads yet): its scheduling
    (priority, cores: `scheduling.child_setup`); have it get SIGTERM if the launcher
    dies."""
    scheduling.child_setup(plan, _child_warning)
    if _LIBC is not None:
        _LIBC.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)


def describe_exit(code: int | None) -> str:
    """`exit code 1` or `killed by SIGKILL`."""
    if code is None:
        return "still running"
    if code < 0:
        return f"killed by {signal.Signals(-code).name}"
    return f"exit code {code}"


class Child:
    """One node process with its log file."""

    def __init__(self, node: NodeProcess, params_file: Path, log_dir: Path, env: dict,
                 namespace: str, plan: scheduling.Scheduling | None = None) -> None:
        self.node = node
        self.scheduling = plan or scheduling.Scheduling(nice=node.nice)
        self.log_path = log_dir / f"{node.name}.log"
        self._interrupted = False
        self._log = self.log_path.open("wb")
        self.proc = subprocess.Popen(
            [sys.executable, "-m", node.module, "--ros-args", "--params-file", str(params_file),
             "-r", f"__ns:={namespace}"],
            stdin=subprocess.DEVNULL, stdout=self._log, stderr=subprocess.STDOUT, env=env,
            start_new_session=True,  # Ctrl-C reaches the launcher only: it stops in order
            preexec_fn=lambda: _child_setup(self.scheduling),
        )

    @property
    def name(self) -> str:
        """The node name."""
        return self.node.name

    def poll(self) -> int | None:
        """Exit code, or None while running."""
        return self.proc.poll()

    def interrupt(self) -> None:
        """Send SIGINT once (a node handles it by ending normally)."""
        if self.proc.poll() is None and not self._interrupted:
            self.proc.send_signal(signal.SIGINT)
            self._interrupted = True

    def stop(self, grace: tuple[float, float]) -> int:
        """SIGINT, then SIGTERM, then SIGKILL after each grace period [s]; exit code."""
        self.interrupt()
        for signum, wait in ((None, grace[0]), (signal.SIGTERM, grace[1])):
            if self.proc.poll() is not None:
                break
            if signum is not None:
                self.proc.send_signal(signum)
            try:
                self.proc.wait(wait)
            except subprocess.TimeoutExpired:
                continue
        if self.proc.poll() is None:
            self.proc.kill()
        code = self.proc.wait()
        self._log.close()
        return code

    def waiting(self) -> bool | None:
        """Whether the process's main thread sleeps (state S: waiting for work, e.g. in
        rcl_wait); False while it runs or waits for a CPU (R) or for I/O (D); None once
        it ended."""
        try:
            state = Path(f"/proc/{self.proc.pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except (OSError, IndexError):
            return None
        return state == "S"

    def log_tail(self, lines: int = 6) -> str:
        """The last lines of its output."""
        try:
            text = self.log_path.read_text(errors="replace").rstrip().splitlines()
        except OSError:
            return ""
        return "\n".join(f"    {line}" for line in text[-lines:])


def wait_idle(children: Sequence[Child], timeout: float = IDLE_TIMEOUT_S) -> bool:
    """Wait until every process's main thread has been asleep at each of the samples of
    IDLE_WINDOW_S: it has taken and handled every message sent so far (a process that is
    only starved of CPU is runnable, not asleep). False on timeout."""
    deadline = time.monotonic() + timeout
    quiet_since = time.monotonic()
    while time.monotonic() < deadline:
        if not all(c.waiting() in (True, None) for c in children):
            quiet_since = time.monotonic()
        elif time.monotonic() - quiet_since >= IDLE_WINDOW_S:
            return True
        time.sleep(IDLE_SAMPLE_S)
    return False


# ---- monitor ------------------------------------------------------------------------------
class Monitor(BackgroundNode):
    """The launcher's own node: the nodes' /diagnostics (progress, stop reasons)."""

    def __init__(self, domain_id: int, namespace: str) -> None:
        from diagnostic_msgs.msg import DiagnosticArray

        super().__init__("hoop_launch", domain_id, namespace)
        self._namespace = namespace
        self.status: dict[str, NodeStatus] = {}
        self.node.create_subscription(DiagnosticArray, DIAGNOSTICS, self._on_diagnostics,
                                      GRAPH_QOS)

    def _on_diagnostics(self, msg: Any) -> None:
        self.status.update({name: status for name, status in NodeStatus.of(msg).items()
                            if status.hardware_id in ("", f"{self._namespace}/{name}")})


# ---- the run ------------------------------------------------------------------------------
def build_parser() -> argparse.ArgumentParser:
    """The command line (module docstring)."""
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, help="sim time to run [s] (0: until Ctrl-C)")
    parser.add_argument("--mode", choices=("lockstep", "realtime"), help="clock mode")
    parser.add_argument("--plant", choices=PLANTS,
                        help="plant model: the ideal pole or TALOS's arm holding it")
    parser.add_argument("--arm-scenario", choices=sorted(ARM_SCENARIOS),
                        help="plant talos_arm: the arm scenario (docs/arm.md)")
    parser.add_argument("--physics", choices=sim_node.PHYSICS,
                        help="the plant's physics: the rolling model or MuJoCo's contact world")
    parser.add_argument("--seed", type=int,
                        help="seed of the camera's pixel noise and frame drops")
    parser.add_argument("--estimator", choices=ESTIMATORS,
                        help="hoop_control's hoop estimator (default: camera)")
    parser.add_argument("--init", nargs="*", default=[], metavar="NAME=VALUE",
                        help="initial state overrides, as hoop-offline --init")
    parser.add_argument("--capture", choices=("on", "off"),
                        help="hoop_control's capture strategy (docs/capture.md; default off, "
                             "on for the arm's working law)")
    parser.add_argument("--config", type=Path, help="ROS params file with overrides")
    parser.add_argument("--out", type=Path, help="run folder (default runs/<date>-<time>-<mode>)")
    parser.add_argument("--real-time-factor", type=float,
                        help="realtime mode: sim time per wall time")
    parser.add_argument("--domain-id", type=int,
                        help="DDS domain of the run (default: ROS_DOMAIN_ID if set, else a "
                             "free one of 200..232)")
    parser.add_argument("--no-rt", action="store_true",
                        help="realtime mode: no SCHED_FIFO for hoop_sim and hoop_control")
    parser.add_argument("--no-pin", action="store_true",
                        help="realtime mode: no pinning of the nodes to cores")
    parser.add_argument("--foxglove", nargs="?", type=int, const=foxglove_bridge.DEFAULT_PORT,
                        metavar="PORT",
                        help="serve the topics live to Foxglove on ws://HOST:PORT "
                             f"(default port {foxglove_bridge.DEFAULT_PORT})")
    parser.add_argument("--foxglove-host", default=foxglove_bridge.DEFAULT_HOST,
                        help="--foxglove: the address to listen on (default "
                             f"{foxglove_bridge.DEFAULT_HOST}, this machine only)")
    parser.add_argument("--quiet", action="store_true", help="no progress output")
    return parser


def default_out(mode: str) -> Path:
    """runs/<date>-<time>-<mode>, made unique."""
    base = Path("runs") / f"{time.strftime('%Y%m%d-%H%M%S')}-{mode}"
    path, n = base, 1
    while path.exists():
        n += 1
        path = base.with_name(f"{base.name}-{n}")
    return path


class Launch:
    """One run of the graph."""

    def __init__(self, args: argparse.Namespace) -> None:
        self.args = args
        self.log = (lambda *_: None) if args.quiet else (
            lambda msg: print(f"[{PROG}] {msg}", file=sys.stderr, flush=True))
        if args.foxglove is not None and not 0 <= args.foxglove <= 65535:
            raise LaunchError(f"--foxglove: port must lie in [0, 65535], got {args.foxglove}")
        self.nodes = graph_nodes(args.foxglove is not None)
        params = merged_parameters(args.config, self.nodes)
        mode = args.mode or params[SIM].get("mode", "lockstep")
        self.out = args.out or default_out(mode)
        self.bag_dir = (self.out / "bag").resolve()
        apply_options(params, args, self.bag_dir)
        self.settings = check_parameters(params, self.nodes)
        self.params = params
        self.children: dict[str, Child] = {}
        self.failure = ""  # why the run failed, one line
        self.failure_detail = ""

    @property
    def mode(self) -> str:
        """lockstep or realtime."""
        return self.settings[SIM].mode

    def run(self) -> int:
        """Start, watch, stop, summarize; returns the exit code."""
        if self.out.exists() and any(self.out.iterdir()):
            raise LaunchError(f"run folder {self.out} exists and is not empty")
        log_dir = self.out / "logs"
        log_dir.mkdir(parents=True, exist_ok=True)
        params_file = (self.out / "params.yaml").resolve()
        write_params(params_file, self.params)
        domain_id, source = graph_domain(self.args.domain_id)
        namespace = f"/hoop_{os.getpid()}"
        plans = {node.name: scheduling.plan(node.name, node.nice, self.mode == "realtime",
                                            not self.args.no_rt, not self.args.no_pin)
                 for node in self.nodes}
        (self.out / "graph.json").write_text(json.dumps(
            {"domain_id": domain_id, "domain_from": source, "namespace": namespace,
             "scheduling": {name: plan.describe() for name, plan in plans.items()}}) + "\n")
        self.log(f"DDS domain {domain_id} ({source}), graph namespace {namespace}")
        env = dict(os.environ, ROS_LOG_DIR=str((log_dir / "ros").resolve()),
                   PYTHONUNBUFFERED="1", ROS_DOMAIN_ID=str(domain_id))
        if any(plan.rt_priority for plan in plans.values()):
            threads = scheduling.thread_profile_env(self.out, os.environ)
            if threads is None:
                self.log(f"warning: {scheduling.PROFILE_ENV} names a Fast DDS profile of "
                         f"your own: it decides the scheduling of the asynchronous thread "
                         f"(hoop-launch's own time-shares it)")
            else:
                env.update(threads)
        sim = self.settings[SIM]
        duration = "until stopped" if sim.n_ticks is None else \
            f"{sim.n_ticks * sim.control_period:g} s"
        self.log(f"run folder {self.out}: {self.mode}, {duration} of sim time")
        started = time.monotonic()
        code = EXIT_OK
        monitor = None
        try:
            for node in self.nodes:  # before any thread of ours: see _child_setup
                self.children[node.name] = Child(node, params_file, log_dir, env, namespace,
                                                 plans[node.name])
            self._check_scheduling()
            if FOXGLOVE.name in self.children:
                self.log(f"Foxglove: ws://{self.args.foxglove_host}:{self.args.foxglove}"
                         if self.args.foxglove else
                         f"Foxglove: see {self.children[FOXGLOVE.name].log_path}")
            monitor = Monitor(domain_id, namespace)
            code = self._watch(monitor)
        except Stopped as stop:
            self.log(f"{stop}: stopping")
            code = EXIT_INTERRUPTED[stop.signum]
        finally:
            exits = self._stop_all()
            if monitor is not None:
                monitor.close()
        wall = time.monotonic() - started
        if any(c is not None and c < 0 for c in exits.values()):
            removed = dds.clean_shm()
            self.log(f"removed {len(removed)} stale Fast DDS shared-memory files")
        for name, exit_code in exits.items():
            if exit_code not in (0, None) and not self.failure and code == EXIT_OK:
                self.failure = f"{name} did not stop cleanly ({describe_exit(exit_code)})"
                code = EXIT_NODE_FAILED
        summary = self._summarize(wall, exits)
        if self.failure:
            print(f"{PROG}: error: {self.failure}", file=sys.stderr)
            if self.failure_detail:
                print(self.failure_detail, file=sys.stderr)
        return code if summary is not None or code != EXIT_OK else EXIT_NODE_FAILED

    def _check_scheduling(self) -> None:
        """Log what each node runs at; a warning for a node that did not get its plan."""
        for child in self.children.values():
            plan = child.scheduling
            if plan.rt_priority or plan.cpus is not None:
                got = scheduling.applied(child.proc.pid, plan)
                if got is None:
                    self.log(f"{child.name}: {plan.describe()}")
                else:
                    self.log(f"warning: {child.name} asked {plan.describe()}, got {got}: "
                             f"normal scheduling")

    def _watch(self, monitor: Monitor) -> int:
        """Until hoop_sim ends or a node dies; progress from hoop_sim's diagnostics."""
        sim = self.children[SIM]
        seen = None
        while True:
            time.sleep(POLL_S)
            for child in self.children.values():
                code = child.poll()
                if code is None or (child is sim and code == 0):
                    continue
                self.failure = f"{child.name} ended unexpectedly ({describe_exit(code)})"
                self.failure_detail = f"its log {child.log_path} ends with:\n{child.log_tail()}"
                return EXIT_NODE_FAILED
            if sim.poll() == 0:
                return EXIT_OK
            status = monitor.status.get(SIM)
            if status is not None and status is not seen:
                seen = status
                self._progress(status)

    def _progress(self, status: NodeStatus) -> None:
        sim = self.settings[SIM]
        total = "" if sim.n_ticks is None else f" / {sim.n_ticks * sim.control_period:.2f}"
        rtf = status.number("real_time_factor")
        if not math.isnan(status.number("sim_time")) and "running" in status.message:
            self.log(f"t = {status.number('sim_time'):7.2f}{total} s   "
                     f"real-time factor {rtf:5.2f}")

    def _stop_all(self) -> dict[str, int | None]:
        """hoop_sim first; the others once the recorder has caught up; the recorder last."""
        exits: dict[str, int | None] = {}
        children = self.children
        if SIM in children:
            exits[SIM] = children[SIM].stop(STOP_GRACE_S)
        others = [c for name, c in children.items() if name not in (SIM, RECORDER)]
        if RECORDER in children and not wait_idle(list(children.values())):
            self.log("the recorder did not go idle: stopping anyway")
        for child in others:
            child.interrupt()
        for child in others:
            exits[child.name] = child.stop(STOP_GRACE_S)
        if RECORDER in children:
            wait_idle([children[RECORDER]])
            exits[RECORDER] = children[RECORDER].stop(RECORDER_GRACE_S)
        return exits

    def _readable_bag(self) -> Path | None:
        """The bag, recovered into bag_recovered/ if the recorder could not finish it."""
        try:
            bag_info(self.bag_dir)
            return self.bag_dir
        except BagError as exc:
            self.log(f"bag incomplete ({exc}): recovering")
        try:
            result = recover(self.bag_dir, self.out / "bag_recovered")
        except BagError as exc:
            self.log(f"bag not recoverable: {exc}")
            return None
        except OSError as exc:  # the run folder's disk is full
            self.log(f"cannot write the recovered bag into {self.out}: {exc}; recover it "
                     f"elsewhere (hoop_bringup.bag.recover)")
            return None
        self.log(f"recovered {result.message_count} messages into {result.bag_dir}")
        return result.bag_dir

    def _summarize(self, wall: float, exits: dict[str, int | None]) -> dict | None:
        """summary.json and timeseries.npz from the bag; prints the summary."""
        bag = self._readable_bag()
        if bag is None:
            return None
        sim, control = self.settings[SIM], self.settings[CONTROL]
        run = GraphRun.read(bag, sim.model, sim.control_period, arm=sim.arm)
        stop_reason = run.stop_reason() or "unknown (hoop_sim reported none)"
        if self.failure:
            stop_reason = f"error: {self.failure}; hoop_sim: {stop_reason}"
        gains = control.config.backstepping
        keys = REALTIME_KEYS if self.mode == "realtime" else LOCKSTEP_KEYS
        summary = summarize_run(run, sim.model, gains.gamma_dot_d, gains.z_od, stop_reason,
                                keys)
        summary.update(
            controller=control.config.variant, nullspace=control.config.nullspace,
            physics=sim.physics, mode=self.mode, bag=str(bag), wall_time=wall,
            exit_codes={name: code for name, code in exits.items()},
            message_counts={t["name"]: t["count"] for t in bag_info(bag)["topics"]},
            contact_loss={k: v for k, v in run.status.get(SIM, NodeStatus(0, "")).values.items()
                          if k.startswith("contact_loss")},
            dropped_messages={name: status.number("dropped_messages")
                              for name, status in run.status.items()},
            invalid_messages_in_bag=run.skipped,
            estimator=control.estimator, estimation=estimation_errors(bag),
        )
        summary["capture_strategy"] = control.config.capture is not None
        summary["capture"] = capture_section(
            run, None if sim.n_ticks is None else sim.n_ticks * sim.control_period,
            gains.gamma_dot_d, gains.z_od)
        if run.arm is not None:
            summary["arm"] = arm_summary(run)
        (self.out / "summary.json").write_text(json.dumps(jsonable(summary), indent=2) + "\n")
        if run.trajectory.t.size:
            save_timeseries(self.out / "timeseries.npz", run.trajectory, sim.model.pole_dofs)
        print(f"run folder: {self.out}")
        print(f"bag: {bag}")
        print(f"stop reason: {summary['stop_reason']}")
        for key in (*SUMMARY_KEYS, *keys):
            print(f"  {key:24s} {summary.get(key)}")
        capture = summary["capture"]
        print(f"capture (SPEC §8): {'captured' if capture['captured'] else 'not captured'}"
              + "".join(f"; {why}" for why in capture["capture_failures"]))
        if "arm" in summary:
            arm = summary["arm"]
            print(f"arm ({arm['scenario']}): peak |tau|/limit {arm.get('peak_effort_ratio')}, "
                  f"peak |qdot|/limit {arm.get('peak_velocity_ratio')}, least position "
                  f"margin {arm.get('least_limit_margin')} rad; {arm['saturation']}; "
                  f"hoop_sim saturated {arm['sim_saturated_steps']} periods")
        estimation = summary["estimation"]
        print(f"estimation ({control.estimator}) RMS over the last 10 s, q_c then the rates: "
              + " ".join(f"{name} {estimation[f'{name}_tail_rms']:.3g}"
                         for name in (*CONTACT_COORDS, "gamma_rate", "psi_rate")))
        return summary


def main(argv: Sequence[str] | None = None) -> int:
    """Run hoop-launch; returns the exit code."""
    args = build_parser().parse_args(argv)
    for signum in EXIT_INTERRUPTED:  # whatever the inherited disposition (SIG_IGN too)
        signal.signal(signum, _raise_stopped)
    try:
        return Launch(args).run()
    except LaunchError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE


if __name__ == "__main__":
    sys.exit(main())
