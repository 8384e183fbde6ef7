"""Soak of the graph in real time (issue #16): a long hoop-launch run (default 600 s, the
main configuration: TALOS's arm), every node's memory and per-tick time along it.

While the run goes, every --sample seconds, the resident memory (VmRSS) of each node
process (the launcher's children, by /proc). At the end: per node the growth of its
memory from the first sample after start-up (--warmup seconds in) to the last, and from
the run's /diagnostics (hoop_graph.tick_profile) the per-tick time (tick_ms_total) and
CPU (tick_cpu_ms) of hoop_sim and hoop_control over the first and the last minute of
ticking. Goals: memory growth under 20 MB per node, no growth of the per-tick time
(last / first under 1.2); the run completes. Prints markdown; exit 1 if a goal is missed.

Run: .venv/bin/python bench/soak.py [--duration 600] [--plant talos_arm] [--out DIR]
     [--sample 5] [--warmup 30]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from hoop_bringup.bag.reader import iter_messages

MEMORY_GOAL_MB = 20.0
TICK_GROWTH_GOAL = 1.2
WINDOW_S = 60.0  # first and last minute of ticking


def children(pid: int) -> list[int]:
    """The child processes of pid (Linux /proc)."""
    try:
        text = Path(f"/proc/{pid}/task/{pid}/children").read_text()
    except OSError:
        return []
    return [int(p) for p in text.split()]


CLOCK_TICKS = os.sysconf("SC_CLK_TCK")


def node_rss(pid: int) -> tuple[str, float, float] | None:
    """(node module, VmRSS [MB], CPU time so far [s], every thread) of a node process,
    None once it is gone."""
    try:
        cmdline = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
        status = Path(f"/proc/{pid}/status").read_text()
        stat = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return None
    module = cmdline[2].decode() if len(cmdline) > 2 and cmdline[1] == b"-m" else str(pid)
    cpu = (int(stat[11]) + int(stat[12])) / CLOCK_TICKS  # utime + stime
    for line in status.splitlines():
        if line.startswith("VmRSS:"):
            return module.rsplit(".", 1)[-1], int(line.split()[1]) / 1024.0, cpu
    return None


def foreign_rt_processes(ours: set[int]) -> set[str]:
    """`pid command` of the processes at a real-time policy (SCHED_FIFO / SCHED_RR) that
    are not ours nor kernel threads: other programs' real-time work takes the real-time
    bandwidth of the cores (the kernel's throttling then stops every real-time task of
    a core, ours too, for up to 50 ms per second: docs/ros_graph.md, "Real time")."""
    found = set()
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit() or int(proc.name) in ours:
            continue
        try:
            stat = (proc / "stat").read_text()
            name, fields = stat[stat.index("(") + 1:stat.rindex(")")], stat.rsplit(")", 1)[1]
            fields = fields.split()
        except (OSError, ValueError):
            continue
        if fields[1] != "2" and int(fields[38]) in (os.SCHED_FIFO, os.SCHED_RR):
            found.add(f"{proc.name} {name}")  # ppid 2: a kernel thread
    return found


def tick_windows(bag: Path) -> dict[str, dict[str, tuple[float, float]]]:
    """Per node, per key (tick_ms_total, tick_cpu_ms): the mean over the first and over
    the last WINDOW_S of diagnostics windows with ticks."""
    rows: dict[str, list[dict[str, float]]] = {}
    for message in iter_messages(bag, ["/diagnostics"]):
        for status in message.message.status:
            values = {kv.key: kv.value for kv in status.values}
            if "tick_cpu_ms" in values:
                rows.setdefault(status.name, []).append(
                    {k: float(values[k]) for k in ("tick_ms_total", "tick_cpu_ms")})
    result = {}
    for node, windows in rows.items():
        n = max(1, min(len(windows) // 2, round(WINDOW_S)))  # 1 s diagnostics windows
        result[node] = {key: (sum(w[key] for w in windows[:n]) / n,
                              sum(w[key] for w in windows[-n:]) / n)
                        for key in ("tick_ms_total", "tick_cpu_ms")}
    return result


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=600.0, help="sim time [s]")
    parser.add_argument("--plant", default="talos_arm", choices=("ideal", "talos_arm"))
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument("--sample", type=float, default=5.0, help="memory sampling [s]")
    parser.add_argument("--warmup", type=float, default=30.0,
                        help="wall seconds after the start before the first memory sample")
    args = parser.parse_args()
    out = args.out or Path(tempfile.mkdtemp(prefix="soak_")) / "run"
    launcher = subprocess.Popen(
        [sys.executable, "-m", "hoop_bringup.launch", "--quiet", "--mode", "realtime",
         "--plant", args.plant, "--duration", str(args.duration), "--out", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    started = time.monotonic()
    memory: dict[str, list[float]] = {}
    cpu: dict[str, list[tuple[float, float]]] = {}  # (wall [s], CPU time [s]) samples
    foreign: set[str] = set()
    deadline = started + args.duration * 2 + 300  # a bound: the launcher is ended past it
    while launcher.poll() is None and time.monotonic() < deadline:
        time.sleep(args.sample)
        ours = set(children(launcher.pid))
        foreign |= foreign_rt_processes(ours | {launcher.pid, os.getpid()})
        if time.monotonic() - started < args.warmup:
            continue
        for pid in ours:
            got = node_rss(pid)
            if got is not None:
                memory.setdefault(got[0], []).append(got[1])
                cpu.setdefault(got[0], []).append((time.monotonic(), got[2]))
    if launcher.poll() is None:
        launcher.terminate()
    output = launcher.communicate(timeout=120)[0]
    summary = json.loads((out / "summary.json").read_text())
    ok = summary.get("stop_reason") == "completed"
    print(f"soak: {args.plant}, {args.duration:g} s real time, stop reason "
          f"{summary.get('stop_reason')}; held ticks {summary.get('held_ticks')}, jitter p99 "
          f"{summary.get('tick_jitter_ms_p99')} ms; run folder {out}")
    print(f"other programs at a real-time policy during the run: {sorted(foreign) or 'none'}")
    print("\n| node | RSS first [MB] | RSS max [MB] | RSS last [MB] | growth [MB] | CPU "
          "[% of a core] | samples |")
    print("|---|---|---|---|---|---|---|")
    for node, values in sorted(memory.items()):
        growth = values[-1] - values[0]
        ok &= growth < MEMORY_GOAL_MB
        (w0, c0), (w1, c1) = cpu[node][0], cpu[node][-1]
        load = 100.0 * (c1 - c0) / (w1 - w0) if w1 > w0 else float("nan")
        print(f"| {node} | {values[0]:.1f} | {max(values):.1f} | {values[-1]:.1f} | "
              f"{growth:+.1f} | {load:.0f} | {len(values)} |")
    print("\n| node | tick_ms_total first / last min | tick_cpu_ms first / last min |")
    print("|---|---|---|")
    for node, keys in sorted(tick_windows(out / "bag").items()):
        (t0, t1), (c0, c1) = keys["tick_ms_total"], keys["tick_cpu_ms"]
        ok &= t1 < TICK_GROWTH_GOAL * t0
        print(f"| {node} | {t0:.3f} / {t1:.3f} | {c0:.3f} / {c1:.3f} |")
    if not ok:
        print(f"\nGOAL MISSED (memory growth < {MEMORY_GOAL_MB:g} MB, per-tick time growth "
              f"< {TICK_GROWTH_GOAL:g}x, completed)\n{output[-2000:]}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
