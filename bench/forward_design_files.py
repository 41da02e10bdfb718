"""Every pattern file of the forward-design tool of Ren et al. 2024 through ``smocknb pattern FILE --json``.

The files are not part of smocknb (their licence forbids copying them): this script reads every version of
every ``.usp`` and ``.obj`` file in the history of a local git mirror of that tool's repository
(``llorz/SmockingDesign``), writes each to a temporary folder and runs the command line on it with a time
limit (in this process, one file after the other; the times are CPU and wall seconds of the load and
closing). With ``--command`` each file is also run as its own ``python -m smocknb pattern FILE --json``
process and that whole command's CPU and wall seconds (interpreter start and imports included) are printed
beside. A file *gives a verdict* when the command ends with status 0 (well- or ill-constrained, with the
reason); it *is refused* when it ends with status 2 and one line naming the problem; anything else (an
internal error, a traceback, the time limit) is a failure.

    python bench/forward_design_files.py [MIRROR_GIT_DIR] [--timeout 10] [--command]
    python bench/forward_design_files.py --imports

Without an argument the mirror is looked for in ``$SMOCKNB_SD_MIRROR`` and ``../.mirror``; without one
the script says so and exits 0.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import resource
import signal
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


class _Timeout(BaseException):  # not caught by the command line's last-resort handler
    pass


def _alarm(signum: int, frame: object) -> None:
    raise _Timeout


def run_one(f: Path, timeout: float) -> tuple[str, str, float, float]:
    """Run ``smocknb pattern F --json`` in this process: (kind, what, CPU seconds, wall seconds)."""
    from smocknb.cli import main as cli

    out, err = io.StringIO(), io.StringIO()
    t0, c0 = time.perf_counter(), time.process_time()
    signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, timeout)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = cli(["pattern", str(f), "--json"])
    except _Timeout:
        code = -1
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
    dt, wall = time.process_time() - c0, time.perf_counter() - t0
    if code == -1:
        return "failed", f"wall-time limit of {timeout:g} s", dt, wall
    if code == 0:
        s = json.loads(out.getvalue())
        what = "well-constrained" if s.get("well_constrained") else f"ill-constrained: {s.get('reason', '')}"
        return "verdict", what, dt, wall
    lines = err.getvalue().strip().splitlines()
    if code == 2 and len(lines) == 1:
        return "refused", lines[0], dt, wall
    return "failed", (lines or ["(no output)"])[-1], dt, wall


def run_command(f: Path, timeout: float) -> tuple[float, float]:
    """(CPU seconds, wall seconds) of the whole command ``python -m smocknb pattern F --json`` in a child."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    with contextlib.suppress(subprocess.TimeoutExpired):
        subprocess.run([sys.executable, "-m", "smocknb", "pattern", str(f), "--json"], capture_output=True,
                       timeout=timeout)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime, wall


IMPORTS = """
import time
t0 = time.process_time()
import numpy
t1 = time.process_time()
import scipy.linalg, scipy.sparse, scipy.sparse.csgraph
t2 = time.process_time()
import smocknb.cli, smocknb.interop, smocknb.stages.closing
t3 = time.process_time()
print(t1 - t0, t2 - t1, t3 - t2)
"""


def import_times(runs: int = 5) -> tuple[float, float, float]:
    """Median CPU seconds of importing numpy, then scipy's modules the pattern command uses, then smocknb's,
    each in a fresh interpreter."""
    rows = [tuple(map(float, subprocess.run([sys.executable, "-c", IMPORTS], capture_output=True, text=True,
                                            check=True).stdout.split())) for _ in range(runs)]
    med = [sorted(col)[len(col) // 2] for col in zip(*rows, strict=True)]
    return med[0], med[1], med[2]


def _print_imports() -> None:
    np_s, sc_s, sm_s = import_times()
    print(f"imports in a fresh interpreter (median CPU of 5): numpy {np_s:.2f} s, then scipy.linalg/sparse/"
          f"csgraph {sc_s:.2f} s, then smocknb's modules {sm_s:.2f} s")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mirror", nargs="?", help="git directory of a mirror of llorz/SmockingDesign")
    ap.add_argument("--timeout", type=float, default=120.0,
                    help="wall-clock seconds per file (default 120; the time quoted is CPU time)")
    ap.add_argument("--command", action="store_true",
                    help="also time each file as a whole command in its own process (imports included)")
    ap.add_argument("--imports", action="store_true",
                    help="only print the CPU time of the pattern command's imports (no mirror needed)")
    args = ap.parse_args()
    if args.imports:
        _print_imports()
        return 0
    git_dir = next((Path(p) for p in [args.mirror or "", *CANDIDATES] if p and Path(p).is_dir()), None)
    if git_dir is None:
        print("no mirror of llorz/SmockingDesign found; pass its git directory")
        return 0
    files = blobs(git_dir)
    counts = {"verdict": 0, "refused": 0, "failed": 0}
    slowest = (0.0, "")
    slowest_cmd = (0.0, 0.0, "")
    with tempfile.TemporaryDirectory() as tmp:
        for blob, path in files:
            data = subprocess.run(["git", "--git-dir", str(git_dir), "cat-file", "-p", blob], capture_output=True,
                                  check=True).stdout
            f = Path(tmp) / blob[:8] / Path(path).name
            f.parent.mkdir()
            f.write_bytes(data)
            kind, what, dt, wall = run_one(f, args.timeout)
            counts[kind] += 1
            slowest = max(slowest, (dt, path))
            cmd = ""
            if args.command:
                ccpu, cwall = run_command(f, args.timeout)
                slowest_cmd = max(slowest_cmd, (ccpu, cwall, path))
                cmd = f" | command {ccpu:6.2f} s cpu {cwall:6.2f} s wall"
            print(f"{kind:<8} {dt:6.2f} s cpu {wall:6.2f} s wall{cmd}  {path} ({blob[:8]}): {what[:150]}")
    n = len(files)
    print(f"\n{n} distinct file versions: {counts['verdict']} give a verdict, {counts['refused']} are refused with "
          f"a reason, {counts['failed']} fail; slowest {slowest[0]:.2f} s CPU ({slowest[1]})")
    if args.command:
        _print_imports()
        print(f"slowest whole command: {slowest_cmd[0]:.2f} s CPU, {slowest_cmd[1]:.2f} s wall ({slowest_cmd[2]})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
