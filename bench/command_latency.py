"""When the commands of a real-time hoop-launch run went out (issue #16): per tick, the
publish time of the command stamped t_k after that of the state of t_k (the DDS source
timestamps the bag keeps), by tick of the camera's cycle (k mod ticks_per_frame: the
ticks after a frame's due tick are where a late frame is fused), and the commands that
went out after the next state (the plant had applied the late-command rule by then), and
those of the first ticks (the start-up, where the controller's first runs were slow).

Run: .venv/bin/python bench/command_latency.py RUN_FOLDER [--topic /arm/effort_cmd]
     [--ticks-per-frame 4] [--first 20]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from hoop_graph.contract import CLOCK, POLE_JOINT_STATES

from hoop_bringup.bag.reader import iter_raw


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path)
    parser.add_argument("--topic", default="/arm/effort_cmd",
                        help="the command the plant applies (/pole/effort_cmd on the ideal "
                             "plant)")
    parser.add_argument("--period", type=float, default=0.005, help="control period [s]")
    parser.add_argument("--ticks-per-frame", type=int, default=4)
    parser.add_argument("--first", type=int, default=20,
                        help="print the first FIRST ticks' delays (the start-up)")
    args = parser.parse_args()
    period_ns = round(args.period * 1e9)
    published: dict[str, dict[int, int]] = {POLE_JOINT_STATES: {}, args.topic: {}, CLOCK: {}}
    for raw in iter_raw(args.run / "bag", list(published)):
        published[raw.topic][raw.log_time_ns // period_ns] = raw.publish_time_ns
    state, command, clock = (published[t] for t in (POLE_JOINT_STATES, args.topic, CLOCK))
    ticks = np.array(sorted(k for k in command if k in state and k + 1 in state))
    if not ticks.size:
        raise SystemExit(f"no {args.topic} with its state and the next one in the bag")
    after = np.array([command[k] - state[k] for k in ticks]) * 1e-6
    late = np.array([command[k] > state[k + 1] for k in ticks])

    def line(values: np.ndarray) -> str:
        return (f"p50 {np.median(values):.2f}  p90 {np.percentile(values, 90):.2f}  "
                f"p99 {np.percentile(values, 99):.2f}  max {values.max():.2f}")

    print(f"{args.topic}, {ticks.size} ticks: command after its state [ms]: {line(after)}")
    print(f"  out after the next state: {late.sum()} ({100 * late.mean():.2f} %)")
    n = args.ticks_per_frame
    for r in range(n):
        print(f"  k mod {n} = {r}: {line(after[ticks % n == r])}")
    start = ticks < ticks[0] + args.first
    print(f"  ticks {ticks[0]}-{ticks[start][-1]} [ms]: "
          + " ".join(f"{x:.1f}" + ("*" if x_late else "")
                     for x, x_late in zip(after[start], late[start], strict=True))
          + " (*: after the next state)")
    clocks = np.array([clock[k] - state[k] for k in ticks if k in clock]) * 1e-6
    print(f"/clock after the joint state [ms]: {line(clocks)}")


if __name__ == "__main__":
    main()
