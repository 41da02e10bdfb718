"""Time the whole default `smocknb design` run (median of 3), files included: python bench/default_design.py"""

from __future__ import annotations

import statistics
import subprocess
import sys
import tempfile
import time

times = []
for _ in range(3):
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "smocknb", "design", "--out", d], check=True, capture_output=True)
        times.append(time.perf_counter() - t0)
print(f"smocknb design (default: builtin:saddle, arrow, 300 lines): median {statistics.median(times):.2f} s "
      f"over 3 runs, process start and file writing included ({', '.join(f'{t:.2f}' for t in times)})")
