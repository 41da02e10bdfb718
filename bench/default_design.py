"""Time the whole default `smocknb design` run (median of 3), files included: python bench/default_design.py

    python bench/default_design.py [--runs 3] [--lines N]

``--lines`` adds ``--lines N`` to the command (default: the command's own 300 lines). Printed: the wall seconds
of each run and, beside them, the CPU seconds of the child process (user + system), which the load of a shared
machine moves less.
"""

from __future__ import annotations

import argparse
import resource
import statistics
import subprocess
import sys
import tempfile
import time


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=3, help="runs of the command (default 3)")
    ap.add_argument("--lines", type=int, default=None, help="stitching lines (default: the command's default)")
    a = ap.parse_args(argv)
    extra = [] if a.lines is None else ["--lines", str(a.lines)]
    times, cpu = [], []
    for _ in range(a.runs):
        with tempfile.TemporaryDirectory() as d:
            r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-m", "smocknb", "design", "--out", d, *extra], check=True,
                           capture_output=True)
            times.append(time.perf_counter() - t0)
            r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
            cpu.append(r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime)
    lines = "300 lines" if a.lines is None else f"--lines {a.lines}"
    print(f"smocknb design (default: builtin:saddle, arrow, {lines}): median {statistics.median(times):.2f} s "
          f"over {a.runs} runs, process start and file writing included ({', '.join(f'{t:.2f}' for t in times)}); "
          f"CPU median {statistics.median(cpu):.2f} s ({', '.join(f'{t:.2f}' for t in cpu)})")


if __name__ == "__main__":
    main()
