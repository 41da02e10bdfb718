"""One design case run to ``open``, then its optimize stage ``--repeat`` times in the same process (for
``bench/side_by_side.py``: the process's CPU time is then mostly the optimize loop's).

    python bench/optimize_case.py [--mesh PATH|builtin:NAME] [--pattern arrow] [--lines 241] [--repeat 5]

Prints the optimize stage's CPU seconds (``time.process_time``) of every repeat, its outer iterations,
E_shape and convergence. A mesh path that does not exist is skipped with a message (exit 0).
"""

from __future__ import annotations

import argparse
import time
import warnings
from pathlib import Path

import smocknb
from smocknb.mesh import builtin_mesh, load_mesh


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--mesh", default=str(Path(__file__).resolve().parent.parent / ".." / "shared" / "meshes" /
                                          "reference" / "hemisphere.obj"))
    ap.add_argument("--pattern", default="arrow")
    ap.add_argument("--lines", type=int, default=241)
    ap.add_argument("--resolution", type=int, default=64, help="resolution of a built-in mesh")
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    if args.mesh.startswith("builtin:"):
        mesh = builtin_mesh(args.mesh.split(":", 1)[1], resolution=args.resolution)
    elif not Path(args.mesh).is_file():
        print(f"skipped: {args.mesh} not found")
        return
    else:
        mesh = load_mesh(args.mesh)
    p = smocknb.Pipeline(mesh=mesh, pattern=args.pattern, field__lines=args.lines)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        p.run(until="open")
        for _ in range(args.repeat):
            c0 = time.process_time()
            p._cache.pop("optimize", None)  # only this stage again (force=True would redo them all)
            p.run(until="optimize")
            res = p.result("optimize")
            print(f"optimize CPU {time.process_time() - c0:.3f} s, {res.iterations} rounds, "
                  f"E_shape {res.E_shape:.4g}, converged {res.converged}", flush=True)


if __name__ == "__main__":
    main()
