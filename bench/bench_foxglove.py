"""What the Foxglove bridge costs the loop (issue #17): the lockstep graph's real-time
factor (summary.json's realtime_factor: sim time per wall time while hoop_sim ticks)
without the bridge and with it, a client subscribed to every topic (the worst case: the
Foxglove app showing everything; hoop_bringup.foxglove_client, in this process).

The runs alternate (without, with, without, ...) so that the machine's slow and fast
phases fall on both; the load average is noted before each run. Reported: per condition
the runs' factors, mean and standard deviation, and the mean of the paired differences
(with - without) with its 95 % t interval, plus what the client received.

Run: .venv/bin/python bench/bench_foxglove.py [--pairs 4] [--duration 10]
     [--plant talos_arm|ideal] [--out FILE.json]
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

from scipy import stats

from hoop_bringup.foxglove_client import watch
from hoop_control.testing import fresh_domain_id, graph_env

URL = re.compile(r"foxglove: (ws://\S+)")


def _client(url: str, received: dict[str, int]) -> None:
    """Watch every topic of the bridge at url; the counts received into `received`."""
    session = watch(url)
    received.update({t: len(m) for t, m in session.messages.items()})


def run(out: Path, args: argparse.Namespace, bridge: bool) -> dict:
    """One hoop-launch run; with the bridge, a client watching every topic."""
    command = [sys.executable, "-m", "hoop_bringup.launch", "--out", str(out), "--quiet",
               "--mode", "lockstep", "--duration", str(args.duration), "--plant", args.plant]
    if bridge:
        command += ["--foxglove", "0"]
    load = os.getloadavg()[0]
    proc = subprocess.Popen(command, env=graph_env(fresh_domain_id()),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    received: dict[str, int] = {}
    if bridge:
        log = out / "logs" / "hoop_foxglove.log"
        while not (log.exists() and URL.search(log.read_text())):
            if proc.poll() is not None:
                break
            time.sleep(0.1)
        else:
            url = URL.search(log.read_text()).group(1)
            thread = threading.Thread(target=_client, args=(url, received), daemon=True)
            thread.start()
    stdout, stderr = proc.communicate()
    if proc.returncode != 0:
        raise RuntimeError(f"hoop-launch failed:\n{stdout}\n{stderr}")
    if bridge:
        thread.join(60.0)
    summary = json.loads((out / "summary.json").read_text())
    return {"bridge": bridge, "realtime_factor": summary["realtime_factor"], "load1": load,
            "received": received, "recorded": summary["message_counts"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--pairs", type=int, default=4)
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--plant", default="talos_arm", choices=("talos_arm", "ideal"))
    parser.add_argument("--out", type=Path)
    args = parser.parse_args()
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.pairs):
            for bridge in (False, True):
                result = run(Path(tmp) / f"run{i}-{int(bridge)}", args, bridge)
                runs.append(result)
                print(f"pair {i} bridge={bridge}: real-time factor "
                      f"{result['realtime_factor']:.3f} (load {result['load1']:.1f})",
                      flush=True)
    without = [r["realtime_factor"] for r in runs if not r["bridge"]]
    with_ = [r["realtime_factor"] for r in runs if r["bridge"]]
    diffs = [b - a for a, b in zip(without, with_, strict=True)]
    mean = statistics.mean(diffs)
    half = (stats.t.ppf(0.975, len(diffs) - 1) * statistics.stdev(diffs) / len(diffs) ** 0.5
            if len(diffs) > 1 else float("nan"))
    result = {
        "plant": args.plant, "duration": args.duration, "pairs": args.pairs,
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
