"""Print the closing verdict of every built-in pattern (README table): python bench/pattern_table.py

The time is the CPU time of ``close_tangram`` (the wall time on a shared machine depends on its load).
"""

import argparse
import time

import numpy as np

import smocknb


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--patterns", nargs="+", default=None, help="these built-in patterns (default: all)")
    args = ap.parse_args(argv)
    smocknb.close_tangram(smocknb.load_pattern("arrow"))  # the first closing pays the lazy imports: not timed
    print("| pattern | grid | lattice | lines | well-constrained | flexes | closed/open area | max closed pleat area | "
          "stitch residual | rigid residual | rotation order (measured) | closing CPU (s) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for name in args.patterns or smocknb.builtin_names():
        p = smocknb.load_pattern(name)
        t0 = time.process_time()
        r = smocknb.close_tangram(p)
        dt = time.process_time() - t0  # closing only; the symmetry measurement below is not timed
        a = np.abs(r.face_areas())
        pa = f"{a.max():.3g}" if len(a) else "—"
        sym = r.measured_symmetry
        order = "—" if sym is None else str(sym.order)
        if sym is not None and sym.order > 2:
            order += " (" + ", ".join(k for k, v in sym.centres.items() if len(v)) + ")"
        print(f"| {name} | {p.X}×{p.Y} | {p.lattice_kind} | {p.n_lines} | "
              f"{'yes' if r.well_constrained else '**no**'} | {r.flexes if r.flexes >= 0 else '—'} | "
              f"{r.area_ratio:.3f} | {pa} | {r.stitch_residual:.1e} | {r.rigid_residual:.1e} | {order} | {dt:.2f} |")


if __name__ == "__main__":
    main()
