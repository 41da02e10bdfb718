"""Every pattern file of the forward-design tool of Ren et al. 2024 through ``smocknb pattern FILE --json``.

The files are not part of smocknb (their licence forbids copying them): this script reads every version of
every ``.usp`` and ``.obj`` file in the history of a local git mirror of that tool's repository
(``llorz/SmockingDesign``), writes each to a temporary folder and runs the command line on it with a time
limit. A file *gives a verdict* when the command ends with status 0 (well- or ill-constrained, with the
reason); it *is refused* when it ends with status 2 and one line naming the problem; anything else (an
internal error, a traceback, the time limit) is a failure.

    python bench/forward_design_files.py [MIRROR_GIT_DIR] [--timeout 10]

Without an argument the mirror is looked for in ``$SMOCKNB_SD_MIRROR`` and ``../.mirror``; without one
the script says so and exits 0.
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

CANDIDATES = [os.environ.get("SMOCKNB_SD_MIRROR", ""), "../.mirror/llorz+SmockingDesign/repo",
              "/work/.mirror/llorz+SmockingDesign/repo"]


def blobs(git_dir: Path) -> list[tuple[str, str]]:
    """(blob id, path) of every distinct .usp/.obj file version in the history."""
    revs = subprocess.run(["git", "--git-dir", str(git_dir), "rev-list", "--all"], capture_output=True, text=True,
                          check=True).stdout.split()
    seen: dict[str, str] = {}
    for rev in revs:
        out = subprocess.run(["git", "--git-dir", str(git_dir), "ls-tree", "-r", rev], capture_output=True,
                             text=True).stdout
        for row in out.splitlines():
            meta, path = row.split("\t", 1)
            kind, blob = meta.split()[1:3]
            if kind == "blob" and path.lower().endswith((".usp", ".obj")) and blob not in seen:
                seen[blob] = path
    return sorted(seen.items(), key=lambda kv: kv[1])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mirror", nargs="?", help="git directory of a mirror of llorz/SmockingDesign")
    ap.add_argument("--timeout", type=float, default=10.0, help="seconds per file (default 10)")
    args = ap.parse_args()
    git_dir = next((Path(p) for p in [args.mirror or "", *CANDIDATES] if p and Path(p).is_dir()), None)
    if git_dir is None:
        print("no mirror of llorz/SmockingDesign found; pass its git directory")
        return 0
    files = blobs(git_dir)
    counts = {"verdict": 0, "refused": 0, "failed": 0}
    slowest = (0.0, "")
    with tempfile.TemporaryDirectory() as tmp:
        for blob, path in files:
            data = subprocess.run(["git", "--git-dir", str(git_dir), "cat-file", "-p", blob], capture_output=True,
                                  check=True).stdout
            f = Path(tmp) / blob[:8] / Path(path).name
            f.parent.mkdir()
            f.write_bytes(data)
            t0 = time.perf_counter()
            try:
                r = subprocess.run([sys.executable, "-m", "smocknb", "pattern", str(f), "--json"],
                                   capture_output=True, text=True, timeout=args.timeout)
                dt = time.perf_counter() - t0
                if r.returncode == 0:
                    s = json.loads(r.stdout)
                    kind, what = "verdict", ("well-constrained" if s.get("well_constrained") else
                                             f"ill-constrained: {s.get('reason', '')}")
                elif r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1:
                    kind, what = "refused", r.stderr.strip()
                else:
                    kind, what = "failed", (r.stderr.strip().splitlines() or ["(no output)"])[-1]
            except subprocess.TimeoutExpired:
                dt = time.perf_counter() - t0
                kind, what = "failed", f"time limit of {args.timeout:g} s"
            counts[kind] += 1
            slowest = max(slowest, (dt, path))
            print(f"{kind:<8} {dt:6.2f} s  {path} ({blob[:8]}): {what[:150]}")
    n = len(files)
    print(f"\n{n} distinct file versions: {counts['verdict']} give a verdict, {counts['refused']} are refused with "
          f"a reason, {counts['failed']} fail; slowest {slowest[0]:.2f} s ({slowest[1]}); wall times include "
          "the start of one python process per file")
    return 0


if __name__ == "__main__":
    sys.exit(main())
