"""What the Foxglove bridge costs the loop (issue #17): the lockstep graph's real-time
factor (summary.json's realtime_factor: sim time per wall time while hoop_sim ticks)
without the bridge and with it, a client subscribed to every topic (the worst case: the
Foxglove app showing everything; --topics: those only, e.g. the layout's;
hoop_bringup.foxglove_client, in this process; `--topics` alone: no client, the bridge
idle). The lockstep and start-up timeouts are
raised (TIMEOUTS): under `nice` on a loaded machine the defaults end runs.

The runs alternate (without, with, without, ...) so that the machine's slow and fast
phases fall on both; the load average is noted before each run. Reported: per condition
the runs' factors, mean and standard deviation, and the mean of the paired differences
(with - without) with its 95 % t interval, plus what the client received.

Also the CPU time [s] of each node process (from /proc), the bridge's included: on a
shared machine a CPU time is steadier than a real-time factor. A run that fails (e.g. a
start-up handshake timing out under load) is recorded and its pair left out.

Run: .venv/bin/python bench/bench_foxglove.py [--pairs 4] [--duration 10]
     [--plant talos_arm|ideal] [--topics T ...] [--out FILE.json]
"""

from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from hoop_graph.testing import fresh_domain_id, graph_env
from scipy import stats

from hoop_bringup.foxglove_client import watch

URL = re.compile(r"foxglove: (ws://\S+)")
# Under `nice` on a loaded machine a node may wait seconds for a CPU: generous timeouts
# (the graph's defaults are 10 s per lockstep command, 60 s for the start-up handshake).
TIMEOUTS = """/**:
  ros__parameters:
    startup_timeout: 300.0
hoop_sim:
  ros__parameters:
    command_timeout: 120.0
"""


def _client(url: str, topics: list[str] | None, received: dict[str, int]) -> None:
    """Watch the topics (None: all) of the bridge at url; the counts into `received`."""
    session = watch(url, topics)
    received.update({t: len(m) for t, m in session.messages.items()})


def cpu_seconds(parent: int) -> dict[str, float]:
    """User + system CPU time [s] of each child process of `parent`, by its module."""
    ticks = os.sysconf("SC_CLK_TCK")
    found = {}
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            fields = (proc / "stat").read_text().rsplit(")", 1)[1].split()
            cmdline = (proc / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if int(fields[1]) == parent and b"-m" in cmdline:
            module = cmdline[cmdline.index(b"-m") + 1].decode()
            found[module] = (int(fields[11]) + int(fields[12])) / ticks
    return found


def run(out: Path, args: argparse.Namespace, bridge: bool) -> dict:
    """One hoop-launch run; with the bridge, a client watching every topic. The CPU time
    of each node process is its last sample (every 0.2 s) before it ended."""
    command = [sys.executable, "-m", "hoop_bringup.launch", "--out", str(out), "--quiet",
               "--mode", "lockstep", "--duration", str(args.duration), "--plant", args.plant,
               "--config", str(args.config)]
    if bridge:
        command += ["--foxglove", "0"]
    load = os.getloadavg()[0]
    out.mkdir(parents=True)
    with (out.parent / f"{out.name}.stdout").open("w+") as stdout, \
            (out.parent / f"{out.name}.stderr").open("w+") as stderr:
        return _run(command, out, bridge, args.topics, load, stdout, stderr)


def _run(command, out, bridge, topics, load, stdout, stderr) -> dict:
    proc = subprocess.Popen(command, env=graph_env(fresh_domain_id()), stdout=stdout,
                            stderr=stderr, text=True)
    received: dict[str, int] = {}
    cpu: dict[str, float] = {}
    if bridge and topics != []:
        log = out / "logs" / "hoop_foxglove.log"
        while not (log.exists() and URL.search(log.read_text())):
            if proc.poll() is not None:
                break
            time.sleep(0.1)
        else:
            url = URL.search(log.read_text()).group(1)
            thread = threading.Thread(target=_client, args=(url, topics, received),
                                      daemon=True)
            thread.start()
    while proc.poll() is None:
        cpu.update(cpu_seconds(proc.pid))
        time.sleep(0.2)
    if bridge and topics != []:
        thread.join(60.0)
    if proc.returncode != 0 or not (out / "summary.json").exists():
        stderr.seek(0)
        return {"bridge": bridge, "failed": stderr.read()[-2000:], "load1": load}
    summary = json.loads((out / "summary.json").read_text())
    return {"bridge": bridge, "realtime_factor": summary["realtime_factor"], "load1": load,
            "cpu_s": cpu, "received": received, "recorded": summary["message_counts"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--pairs", type=int, default=4)
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--plant", default="talos_arm", choices=("talos_arm", "ideal"))
    parser.add_argument("--topics", nargs="*",
                        help="the topics the client shows (default: all; none: no client)")
    parser.add_argument("--out", type=Path)
    args = parser.parse_args()
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        args.config = Path(tmp) / "timeouts.yaml"
        args.config.write_text(TIMEOUTS)
        for i in range(args.pairs):
            for bridge in (False, True):
                result = run(Path(tmp) / f"run{i}-{int(bridge)}", args, bridge)
                runs.append(result)
                print(f"pair {i} bridge={bridge}: real-time factor "
                      f"{result.get('realtime_factor', 'FAILED')} (load {result['load1']:.1f}), "
                      f"CPU {result.get('cpu_s')}", flush=True)
    pairs = [(a, b) for a, b in zip(runs[::2], runs[1::2], strict=True)
             if "failed" not in a and "failed" not in b]
    without = [a["realtime_factor"] for a, _ in pairs]
    with_ = [b["realtime_factor"] for _, b in pairs]
    diffs = [b - a for a, b in zip(without, with_, strict=True)]
    mean = statistics.mean(diffs)
    half = (stats.t.ppf(0.975, len(diffs) - 1) * statistics.stdev(diffs) / len(diffs) ** 0.5
            if len(diffs) > 1 else float("nan"))
    result = {
        "plant": args.plant, "duration": args.duration, "pairs": args.pairs,
        "client_topics": "all" if args.topics is None else args.topics,
        "complete_pairs": len(pairs),
        "bridge_cpu_s": [b["cpu_s"].get("hoop_bringup.foxglove_bridge") for _, b in pairs],
        "without": without, "with": with_,
        "without_mean": statistics.mean(without), "with_mean": statistics.mean(with_),
        "without_sd": statistics.stdev(without) if len(without) > 1 else float("nan"),
        "with_sd": statistics.stdev(with_) if len(with_) > 1 else float("nan"),
        "paired_difference_mean": mean, "paired_difference_ci95": [mean - half, mean + half],
        "runs": runs,
    }
    print(json.dumps({k: v for k, v in result.items() if k != "runs"}, indent=2))
    if args.out:
        args.out.write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
