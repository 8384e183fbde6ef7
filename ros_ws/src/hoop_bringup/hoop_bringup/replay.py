"""``hoop-replay``: republish a bag's topics on sim time (like ``ros2 bag play --clock``).

    hoop-replay BAG [--rate X | --fast] [--topics T ...] [--start S] [--stop S]
                [--loop [N]] [--wait-for T ...] [--domain-id N]
                [--foxglove [PORT]] [--foxglove-host HOST]

The messages go out as stored (CDR bytes), with the graph QoS (reliable, volatile, keep
last 1000), in the order of their sim time: the header stamp (a MarkerArray: its first
marker's; a Clock: its time), else the log time. (The recorder's log times are its own
/clock at reception, which lags behind under load: the stamps are the data's time.) The
selection is read into memory first. /clock: the recorded one if it is among the
replayed topics, else a Clock of each message's sim time (whenever it advances). Pacing:
sim time / X per wall time (--rate X, default 1), or no waiting (--fast: a subscriber
more than 1000 messages of a topic behind loses the oldest, as from any graph
publisher). --start/--stop: offsets [s] from the bag's start; --loop: again from the
start, N passes (forever without N; sim time jumps back at each pass).
--wait-for: before publishing, wait until each of these topics has a subscriber.
--foxglove [PORT]: also run the Foxglove bridge (hoop_bringup.foxglove_bridge, its own
process, on sim time) serving the replayed topics on ws://127.0.0.1:PORT (default 8765;
0: a free port; the address is printed first), --foxglove-host to listen elsewhere. The
bridge subscribes to a topic only while a Foxglove client shows it, so `--wait-for
/hoop/markers` starts the replay when a client's 3D panel is open.

Exit status: 0 when done (130 on Ctrl-C), 2 on a usage error or a missing, unreadable
or corrupt bag.
"""

from __future__ import annotations

import argparse
import itertools
import os
import signal
import subprocess
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import rclpy
from hoop_graph.contract import CLOCK, GRAPH_QOS
from hoop_graph.msg_conv import NS_PER_S, stamp, stamp_ns
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock

from hoop_bringup import foxglove_bridge
from hoop_bringup.bag.errors import BagError
from hoop_bringup.bag.reader import RawMessage, bag_info, iter_raw
from hoop_bringup.bag.typesupport import message_class

PROG = "hoop-replay"
EXIT_OK, EXIT_USAGE, EXIT_INTERRUPTED = 0, 2, 130
WAIT_TIMEOUT_S = 30.0
BRIDGE_STOP_TIMEOUT_S = 10.0
ACK_TIMEOUT_S = 5.0  # at the end, for the subscribers to take the last messages


@dataclass(frozen=True)
class ReplayOptions:
    """What to replay and how: rate factor (None: as fast as possible), topics (None:
    all), offsets [s] from the bag start, passes (None: forever)."""

    rate: float | None = 1.0
    topics: tuple[str, ...] | None = None
    start: float = 0.0
    stop: float | None = None
    loops: int | None = 1


def sim_time_ns(message: Any, log_time_ns: int) -> int:
    """The sim time of a message: its header stamp (a MarkerArray: its first marker's), a
    Clock's time, else the log time."""
    if hasattr(message, "header"):
        return stamp_ns(message.header.stamp)
    if isinstance(message, Clock):
        return stamp_ns(message.clock)
    markers = getattr(message, "markers", None)
    return stamp_ns(markers[0].header.stamp) if markers else log_time_ns


def selected_messages(bag: str, options: ReplayOptions,
                      start_ns: int) -> list[tuple[int, RawMessage]]:
    """The messages of one pass, (sim time [ns], message), in sim-time order (stable: the
    bag's order among equal times): the topics chosen, times in [start, stop]."""
    first = start_ns + round(options.start * NS_PER_S)
    last = None if options.stop is None else start_ns + round(options.stop * NS_PER_S)
    timed = []
    for raw in iter_raw(bag, options.topics):
        t = sim_time_ns(deserialize_message(raw.data, message_class(raw.type_name)),
                        raw.log_time_ns)
        if t >= first and (last is None or t <= last):
            timed.append((t, raw))
    timed.sort(key=lambda item: item[0])
    return timed


def replay(bag: str, node: Node, options: ReplayOptions) -> tuple[int, float]:
    """Publish the bag on node's publishers (module docstring); returns the messages sent
    and the wall time [s] from the first publication to the last (the pacing's, before
    the wait for the subscribers' acknowledgements)."""
    info = bag_info(bag)
    types = {t["name"]: t["type"] for t in info["topics"]}
    unknown = sorted(set(options.topics or ()) - set(types))
    if unknown:
        raise BagError(f"{bag}: no topic(s) {unknown}; it has {sorted(types)}")
    names = options.topics or tuple(types)
    publishers = {t: node.create_publisher(message_class(types[t]), t, GRAPH_QOS) for t in names}
    clock = None if CLOCK in publishers else node.create_publisher(Clock, CLOCK, GRAPH_QOS)
    messages = selected_messages(bag, options, info["start_ns"])
    sent = 0
    passes = itertools.count() if options.loops is None else range(options.loops)
    started = time.monotonic()
    for _ in passes:
        wall0, clock_ns = time.monotonic(), None
        for t, raw in messages:
            if options.rate is not None:
                delay = wall0 + (t - messages[0][0]) / NS_PER_S / options.rate \
                    - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
            if clock is not None and t != clock_ns:
                clock_ns = t
                clock.publish(Clock(clock=stamp(clock_ns)))
            publishers[raw.topic].publish(raw.data)
            sent += 1
    publishing = time.monotonic() - started
    for publisher in [*publishers.values(), *([clock] if clock is not None else [])]:
        publisher.wait_for_all_acked(Duration(seconds=ACK_TIMEOUT_S))
    return sent, publishing


def wait_for_subscribers(node: Node, topics: Sequence[str], timeout: float) -> None:
    """Wait until each topic has a subscriber; raises BagError naming those without."""
    deadline = time.monotonic() + timeout
    while True:
        missing = [t for t in topics if not node.count_subscribers(t)]
        if not missing:
            return
        if time.monotonic() > deadline:
            raise BagError(f"no subscriber on {missing} within {timeout:g} s")
        time.sleep(0.02)


def build_parser() -> argparse.ArgumentParser:
    """The command line (module docstring)."""
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("bag", help="bag directory or .mcap file")
    pace = parser.add_mutually_exclusive_group()
    pace.add_argument("--rate", type=float, default=1.0, help="sim time per wall time")
    pace.add_argument("--fast", action="store_true", help="as fast as possible")
    parser.add_argument("--topics", nargs="+", help="topics to replay (default: all)")
    parser.add_argument("--start", type=float, default=0.0, help="start offset [s]")
    parser.add_argument("--stop", type=float, help="stop offset [s] (default: the end)")
    parser.add_argument("--loop", nargs="?", type=int, const=0, default=1, metavar="N",
                        help="replay N times (forever without N)")
    parser.add_argument("--wait-for", nargs="+", default=[], metavar="TOPIC",
                        help="wait for a subscriber on these topics before starting")
    parser.add_argument("--domain-id", type=int, help="DDS domain (default: ROS_DOMAIN_ID)")
    parser.add_argument("--foxglove", nargs="?", type=int, const=foxglove_bridge.DEFAULT_PORT,
                        metavar="PORT", help="serve the replay live to Foxglove on "
                        f"ws://HOST:PORT (default port {foxglove_bridge.DEFAULT_PORT})")
    parser.add_argument("--foxglove-host", default=foxglove_bridge.DEFAULT_HOST,
                        help="--foxglove: the address to listen on (default "
                             f"{foxglove_bridge.DEFAULT_HOST}, this machine only)")
    return parser


def start_bridge(bag: str, topics: Sequence[str] | None, port: int, host: str,
                 domain_id: int | None) -> subprocess.Popen:
    """The Foxglove bridge process serving the replayed topics (and /clock) on sim time;
    returns once it listens (its address printed on our stdout); raises BagError if it
    fails to start."""
    types = {t["name"]: t["type"] for t in bag_info(bag)["topics"]}
    served = {name: types[name] for name in (topics or types) if name in types}
    served.setdefault(CLOCK, "rosgraph_msgs/msg/Clock")
    entries = ", ".join(f"'{name}:{type_name}'" for name, type_name in served.items())
    env = dict(os.environ)
    if domain_id is not None:
        env["ROS_DOMAIN_ID"] = str(domain_id)
    proc = subprocess.Popen(
        [sys.executable, "-m", "hoop_bringup.foxglove_bridge", "--ros-args",
         "-p", f"port:={port}", "-p", f"host:={host}", "-p", "use_sim_time:=true",
         "-p", f"topics:=[{entries}]"],
        stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, text=True, env=env)
    for line in proc.stdout:  # its one stdout line, the address (or EOF if it fails)
        if line.startswith("foxglove: "):
            print(line.rstrip(), flush=True)
            return proc
    raise BagError(f"the Foxglove bridge did not start (exit status {stop_bridge(proc)})")


def stop_bridge(proc: subprocess.Popen) -> int:
    """SIGINT (it forwards what has arrived, then ends), SIGKILL after a timeout."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    try:
        return proc.wait(BRIDGE_STOP_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        proc.kill()
        return proc.wait()


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of hoop-replay; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.rate <= 0 or args.loop < 0 or args.start < 0 or (
            args.stop is not None and args.stop < args.start):
        parser.error("--rate must be > 0, --loop >= 0 and 0 <= --start <= --stop")
    if args.foxglove is not None and not 0 <= args.foxglove <= 65535:
        parser.error(f"--foxglove: port must lie in [0, 65535], got {args.foxglove}")
    options = ReplayOptions(rate=None if args.fast else args.rate,
                            topics=None if args.topics is None else tuple(args.topics),
                            start=args.start, stop=args.stop, loops=args.loop or None)
    bridge = None
    rclpy.init(domain_id=args.domain_id, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("hoop_replay")
    try:
        if args.foxglove is not None:
            bridge = start_bridge(args.bag, options.topics, args.foxglove, args.foxglove_host,
                                  args.domain_id)
        wait_for_subscribers(node, args.wait_for, WAIT_TIMEOUT_S)
        sent, publishing = replay(args.bag, node, options)
    except BagError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        return EXIT_INTERRUPTED
    finally:
        if bridge is not None:
            stop_bridge(bridge)
        node.destroy_node()
        rclpy.try_shutdown()
    print(f"replayed {sent} messages in {publishing:.3f} s")
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
