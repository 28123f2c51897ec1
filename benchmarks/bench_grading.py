"""Class grading: parallel and sandboxed against one serial worker, or against another version of the course.

Run from the repository root: ``.venv/bin/python benchmarks/bench_grading.py [--students 40]
[--assignment 01_accelerometer ...] [--jobs N] [--baseline ../older-checkout]``.

A class of ``--students`` submissions per assignment (full, partial, blank and
10 % hostile ones, from :mod:`mcsensors_instructor.classgen`) is graded in throwaway
copies of the course: with all cores, then with one worker (the baseline, same
process). Prints the wall times, their ratio, the time per submission, and
whether the two runs gave the same grades. The real gradebook is not touched.
All nine assignments with 40 students take about 45 minutes on two cores.

``--baseline DIR`` instead grades a class of the same size, in parallel, with the
course checked out in ``DIR`` (another commit, with its own ``.venv``: ``make
setup`` there first) right after this one, and prints this version's wall time
over the baseline's: what grading on the grader's side of hidden checks costs.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import time
from pathlib import Path

from mcsensors_instructor import course


def _baseline(checkout: Path, students: int, assignments, jobs) -> float:
    py = checkout / ".venv" / "bin" / "python"
    if not py.exists():
        raise SystemExit(f"{checkout} has no .venv: run `make setup` there first")
    # checkouts from before the instructors' tooling left the students' package have it there
    tool = "mcsensors_instructor.course" if (checkout / "lib" / "mcsensors_instructor").is_dir() else "mcsensors.course"
    cmd = [str(py), "-m", tool, "dryrun", "--students", str(students)]
    cmd += [f"--assignment={a}" for a in assignments or []] + ([f"--jobs={jobs}"] if jobs else [])
    t0 = time.monotonic()
    out = subprocess.run(cmd, cwd=checkout, capture_output=True, text=True)
    wall = time.monotonic() - t0
    m = re.search(r"parallel \(\d+ worker\(s\)\): (\d+) s wall", out.stdout)
    if out.returncode not in (0, 1) or not m:
        raise SystemExit(f"the baseline's dry run failed:\n{out.stdout[-2000:]}\n{out.stderr[-2000:]}")
    return float(m.group(1)) or wall


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--students", type=int, default=40)
    ap.add_argument("--assignment", action="append", help="repeatable; default: all")
    ap.add_argument("--jobs", type=int, default=None, help="parallel workers (default: one per core)")
    ap.add_argument("--baseline", default=None, help="another checkout of the course to compare with")
    args = ap.parse_args(argv)
    # hidden checks need a secret; a benchmark's class is synthetic, so a throwaway one will do
    os.environ.setdefault("MCSENSORS_SECRET", "benchmark-secret-" + os.urandom(8).hex())
    res = course.dry_run(".", args.students, args.assignment, jobs=args.jobs, serial=not args.baseline,
                         progress=lambda m: None)
    n = res["submissions"]
    par = res["parallel_seconds"]
    print(f"{n} submissions of {', '.join(res['assignments'])}")
    print(f"{'run':10} {'workers':>7} {'wall':>9} {'executing':>10} {'recording':>10} {'s/submission':>13}")
    for label in ("parallel", "serial"):
        if f"{label}_seconds" in res:
            print(f"{label:10} {res[label + '_jobs']:7d} {res[label + '_seconds']:8.0f}s "
                  f"{res[label + '_executed_seconds']:9.0f}s {res[label + '_recorded_seconds']:9.0f}s "
                  f"{res[label + '_seconds'] / n:12.2f}s")
    for m in res["mismatches"]:
        print("unexpected score: {} {} {} expected {} of the points, got {}".format(*m))
    if args.baseline:
        base = _baseline(Path(args.baseline).resolve(), args.students, args.assignment, args.jobs)
        print(f"baseline ({args.baseline}), parallel: {base:.0f}s wall")
        print(f"this version / baseline wall time: {par / base:.2f}")
        return 0 if not res["mismatches"] else 1
    ser = res["serial_seconds"]
    print(f"serial / parallel wall time: {ser / par:.2f}")
    same = res["serial_equals_parallel"]
    print("grades identical in both runs" if same else "GRADES DIFFER between the runs")
    return 0 if same and not res["mismatches"] else 1


if __name__ == "__main__":
    sys.exit(main())
