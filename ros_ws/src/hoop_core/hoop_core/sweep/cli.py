"""`hoop-sweep SPEC.yaml`: a Monte Carlo study of the closed loop (SPEC §9, docs/sweep.md).

Runs the spec's trials (`hoop_core.sweep.trial`) on a backend (`local`: a process pool
of --jobs workers on this machine, the default; `ray`: a Ray cluster given by --address,
or a local Ray runtime of --jobs CPUs), stores each finished trial in <out>/trials.parquet
as it goes (`hoop_core.sweep.store`), and writes <out>/report.md with its PNG figures.
Ctrl-C or SIGTERM stores the finished trials and exits 130; --resume continues a
stopped sweep in the same folder: only the missing trials run (the spec must be the one
stored in <out>/spec.json, --trials may differ). A progress bar (done / total, rate,
ETA) goes to stderr.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from tqdm import tqdm

from hoop_core.sweep.backends import BACKENDS, run_trials
from hoop_core.sweep.report import rate_text, write_report
from hoop_core.sweep.spec import load_spec, parse_spec
from hoop_core.sweep.store import TrialStore
from hoop_core.sweep.trial import TrialFunction, run_trial

PROG = "hoop-sweep"
SPEC_FILE = "spec.json"
FLUSH_ROWS = 16  # a part file at least every FLUSH_ROWS finished trials
FLUSH_SECONDS = 1.0  # ... or as soon as a trial finishes FLUSH_SECONDS after the last one


def _positive(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return value


def _interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


def build_parser() -> argparse.ArgumentParser:
    """The command line (module docstring)."""
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("spec", type=Path, help="the sweep spec (YAML, SPEC §9)")
    parser.add_argument("--trials", type=_positive, help="number of trials (default: the "
                                                         "spec's)")
    parser.add_argument("--backend", choices=BACKENDS, default="local")
    parser.add_argument("--address", default=None,
                        help="ray: the cluster to join (e.g. HEAD:6379 or auto); default a "
                             "local Ray runtime")
    parser.add_argument("--jobs", type=_positive, default=1,
                        help="worker processes (local) or CPUs of the local Ray runtime")
    parser.add_argument("--out", type=Path, default=None,
                        help="output folder (default runs/sweep-<name>-<date>-<time>)")
    parser.add_argument("--resume", action="store_true",
                        help="continue the sweep stored in --out: run the missing trials")
    parser.add_argument("--no-figures", action="store_true", help="report.md without PNGs")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    return parser


def _spec_record(spec_dict: dict) -> dict:
    """What must agree between a stored sweep and its resumption (all but `trials`)."""
    return {key: value for key, value in spec_dict.items() if key != "trials"}


def main(argv: Sequence[str] | None = None, fn: TrialFunction = run_trial) -> int:
    """Run the sweep; returns the exit code (2 on a bad spec or options). fn: the trial
    function (tests replace it)."""
    args = build_parser().parse_args(argv)
    try:
        spec = load_spec(args.spec)
        if args.trials is not None:
            spec = spec.with_trials(args.trials)
        if args.address and args.backend != "ray":
            raise ValueError("--address is for --backend ray")
    except (ValueError, OSError) as error:
        print(f"{PROG}: error: {error}", file=sys.stderr)
        return 2
    out = args.out or Path("runs") / time.strftime(f"sweep-{spec.name}-%Y%m%d-%H%M%S")
    store = TrialStore(out, spec.value_names)
    record = out / SPEC_FILE
    if args.resume:
        if not record.exists():
            print(f"{PROG}: error: nothing to resume in {out} (no {SPEC_FILE})",
                  file=sys.stderr)
            return 2
        stored = parse_spec(json.loads(record.read_text()))
        if _spec_record(stored.as_dict()) != _spec_record(spec.as_dict()):
            print(f"{PROG}: error: {args.spec} is not the spec of the sweep in {out} "
                  f"({record})", file=sys.stderr)
            return 2
    elif record.exists() or store.read() is not None:
        print(f"{PROG}: error: {out} holds a sweep already: --resume it or choose another "
              "--out", file=sys.stderr)
        return 2
    out.mkdir(parents=True, exist_ok=True)
    record.write_text(json.dumps(spec.as_dict(), indent=2) + "\n")
    done = store.done()
    todo = [i for i in range(spec.trials) if i not in done]
    bar = tqdm(total=spec.trials, initial=spec.trials - len(todo), unit="trial",
               desc=spec.name, file=sys.stderr, disable=args.quiet, dynamic_ncols=True)
    buffer: list[dict] = []
    last = time.monotonic()
    signal.signal(signal.SIGTERM, _interrupt)  # a kill stores what is finished, as Ctrl-C
    try:
        for _, row in run_trials(spec, todo, args.backend, args.jobs, args.address, fn):
            buffer.append(row)
            bar.update(1)
            if len(buffer) >= FLUSH_ROWS or time.monotonic() - last >= FLUSH_SECONDS:
                store.append(buffer)
                buffer, last = [], time.monotonic()
    except KeyboardInterrupt:
        store.append(buffer)
        bar.close()
        print(f"{PROG}: interrupted; {out} keeps the finished trials (--resume)",
              file=sys.stderr)
        return 130
    store.append(buffer)
    bar.close()
    table = store.consolidate()
    if table is None:
        print(f"{PROG}: no trials", file=sys.stderr)
        return 1
    rows = table.filter(table.column("trial").to_numpy() < spec.trials)
    write_report(spec, rows, out, figures=not args.no_figures)
    success = sum(rows.column("success").to_pylist())
    print(f"{spec.name}: success {rate_text(success, rows.num_rows)}")
    print(f"written: {store.table_path}, {out / 'report.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
