"""Two commands timed side by side: alternating runs, CPU and wall seconds, medians and the paired ratio.

    python bench/side_by_side.py --runs 5 --a "CMD_A" --b "CMD_B" [--cwd DIR]

Used to compare two versions of the code on the same work (for example the same ``smocknb design`` from two
checkouts, each with its own interpreter): the commands run in turn, A, B, A, B, …, so that a change of load on a
shared machine hits both alike. Printed per command: every run's wall and CPU seconds (the child's user + system
time from ``os.wait4``, which the load of other processes hardly changes), the medians, and the median and
spread of the paired CPU ratio A/B. A command that exits non-zero is reported with its status and its time is
still shown (the comparison is then marked). Run it from a folder outside both checkouts when the commands use
``python -m``, so that neither picks the other's code from the current folder.
"""

from __future__ import annotations

import argparse
import os
import shlex
import statistics
import subprocess
import time


def run_once(cmd: str, cwd: str | None) -> tuple[float, float, int]:
    """Run ``cmd`` once; return (wall seconds, CPU seconds of the child, exit status)."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(shlex.split(cmd), cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)
    return wall, usage.ru_utime + usage.ru_stime, proc.returncode


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--a", required=True, help="first command (quoted)")
    ap.add_argument("--b", required=True, help="second command (quoted)")
    ap.add_argument("--runs", type=int, default=5, help="runs of each command (default 5)")
    ap.add_argument("--cwd", default=None, help="folder to run both commands in")
    args = ap.parse_args(argv)
    if args.runs < 1:
        ap.error("--runs must be at least 1")
    rows: dict[str, list[tuple[float, float, int]]] = {"A": [], "B": []}
    for _ in range(args.runs):
        for key, cmd in (("A", args.a), ("B", args.b)):
            rows[key].append(run_once(cmd, args.cwd))
    failed = False
    for key, cmd in (("A", args.a), ("B", args.b)):
        runs = rows[key]
        bad = [s for _, _, s in runs if s != 0]
        failed = failed or bool(bad)
        print(f"{key}: {cmd}")
        for label, col in (("wall", 0), ("cpu ", 1)):
            values = [r[col] for r in runs]
            print(f"   {label} " + " ".join(f"{v:.2f}" for v in values) + f"  median {statistics.median(values):.2f} s")
        if bad:
            print(f"   exit status other than 0 in {len(bad)} run(s): {sorted(set(bad))}")
    ratios = [a[1] / b[1] for a, b in zip(rows["A"], rows["B"], strict=True) if b[1] > 0]
    if ratios:
        print(f"CPU ratio A/B: median {statistics.median(ratios):.3f}, spread {min(ratios):.3f}-{max(ratios):.3f}"
              + ("  (some runs failed: compare with care)" if failed else ""))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
