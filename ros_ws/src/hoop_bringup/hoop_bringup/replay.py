"""``hoop-replay``: republish a bag's topics on sim time (like ``ros2 bag play --clock``).

    hoop-replay BAG [--rate X | --fast] [--topics T ...] [--start S] [--stop S]
                [--loop [N]] [--wait-for T ...] [--domain-id N]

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

Exit status: 0 when done (130 on Ctrl-C), 2 on a usage error or a missing, unreadable
or corrupt bag.
"""

from __future__ import annotations

import argparse
import itertools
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

from hoop_bringup.bag.errors import BagError
from hoop_bringup.bag.reader import RawMessage, bag_info, iter_raw
from hoop_bringup.bag.typesupport import message_class

PROG = "hoop-replay"
EXIT_OK, EXIT_USAGE, EXIT_INTERRUPTED = 0, 2, 130
WAIT_TIMEOUT_S = 30.0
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
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of hoop-replay; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.rate <= 0 or args.loop < 0 or args.start < 0 or (
            args.stop is not None and args.stop < args.start):
        parser.error("--rate must be > 0, --loop >= 0 and 0 <= --start <= --stop")
    options = ReplayOptions(rate=None if args.fast else args.rate,
                            topics=None if args.topics is None else tuple(args.topics),
                            start=args.start, stop=args.stop, loops=args.loop or None)
    rclpy.init(domain_id=args.domain_id, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("hoop_replay")
    try:
        wait_for_subscribers(node, args.wait_for, WAIT_TIMEOUT_S)
        sent, publishing = replay(args.bag, node, options)
    except BagError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        return EXIT_INTERRUPTED
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    print(f"replayed {sent} messages in {publishing:.3f} s")
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
