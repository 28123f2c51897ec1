"""Class grading: parallel and sandboxed against one serial worker, on a generated class.

Run from the repository root: ``.venv/bin/python benchmarks/bench_grading.py [--students 40]
[--assignment 01_accelerometer ...] [--jobs N]`` (what ``make dryrun SERIAL=1`` runs, plus the ratio).

A class of ``--students`` submissions per assignment (full, partial, blank and
10 % hostile ones, from :mod:`mcsensors.classgen`) is graded twice in
throwaway copies of the course: with all cores, then with one worker (the
baseline, same process). Prints the wall times, their ratio, the time per
submission, and whether the two runs gave the same grades. The real gradebook
is not touched. All nine assignments with 40 students take about 45 minutes on
two cores.
"""

from __future__ import annotations

import argparse
import sys

from mcsensors import course


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--students", type=int, default=40)
    ap.add_argument("--assignment", action="append", help="repeatable; default: all")
    ap.add_argument("--jobs", type=int, default=None, help="parallel workers (default: one per core)")
    args = ap.parse_args(argv)
    res = course.dry_run(".", args.students, args.assignment, jobs=args.jobs, serial=True,
                         progress=lambda m: None)
    n = res["submissions"]
    par, ser = res["parallel_seconds"], res["serial_seconds"]
    print(f"{n} submissions of {', '.join(res['assignments'])}")
    print(f"{'run':10} {'workers':>7} {'wall':>9} {'executing':>10} {'recording':>10} {'s/submission':>13}")
    for label in ("parallel", "serial"):
        print(f"{label:10} {res[label + '_jobs']:7d} {res[label + '_seconds']:8.0f}s "
              f"{res[label + '_executed_seconds']:9.0f}s {res[label + '_recorded_seconds']:9.0f}s "
              f"{res[label + '_seconds'] / n:12.2f}s")
    print(f"serial / parallel wall time: {ser / par:.2f}")
    same = res["serial_equals_parallel"]
    print("grades identical in both runs" if same else "GRADES DIFFER between the runs")
    for m in res["mismatches"]:
        print("unexpected score: {} {} {} expected {} of the points, got {}".format(*m))
    return 0 if same and not res["mismatches"] else 1


if __name__ == "__main__":
    sys.exit(main())
