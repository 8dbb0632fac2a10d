"""Repeat `interact bench` several times and summarise: the machine is shared and noisy.

    python benchmarks/repeat.py --runs 5 [-n 20000] [NAME ...]

Prints, per benchmark, the median over runs of the per-run median and of the per-run p99 (µs),
and the spread of the per-run medians, as JSON when ``--json`` is given.
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from sims.benchmarks import run_benchmarks


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("-n", "--calls", type=int, default=20000)
    parser.add_argument("--json", action="store_true")
    parser.add_argument("names", nargs="*", help="benchmarks to run (all by default)")
    args = parser.parse_args()
    runs = [run_benchmarks(args.calls, args.names or None) for _ in range(args.runs)]
    summary = {}
    for name in runs[0]:
        medians = np.array([run[name].median_us for run in runs])
        p99s = np.array([run[name].p99_us for run in runs])
        summary[name] = {"median_us": float(np.median(medians)), "p99_us": float(np.median(p99s)), "median_min_us": float(medians.min()), "median_max_us": float(medians.max()), "runs": args.runs, "n": args.calls}
    if args.json:
        print(json.dumps({"benchmarks": summary}))
        return
    print(f"{'benchmark':<28} {'median_us':>10} {'p99_us':>10} {'median range':>16}")
    for name, s in summary.items():
        print(f"{name:<28} {s['median_us']:>10.2f} {s['p99_us']:>10.2f} {s['median_min_us']:>7.2f}–{s['median_max_us']:<7.2f}")


if __name__ == "__main__":
    main()
