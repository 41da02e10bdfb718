"""The automatic fallback's criterion, measured: how much ten Taubin passes change the closed edges' chords.

    python bench/realistic_roughness.py                              # built-in smooth surfaces and the six
    python bench/realistic_roughness.py --lines 1000 --vertices 6000 --patterns box brick

For each surface and pattern the pipeline runs up to the open stage; the closed points (the pulled-back remesh)
are carried to the mesh's smoothed copy by their faces and barycentric coordinates, and the RMS relative change
of the chords of the rigid edges' closed points is printed (:func:`smocknb.stages.smooth_start.chord_roughness`).
Above ``ROUGH_CHORDS`` a run that misses the tolerance is run again with the smooth start (``optimize__fallback``).
"""

from __future__ import annotations

import argparse
import warnings

from smocknb.mesh import load_mesh
from smocknb.pipeline import Pipeline
from smocknb.stages.smooth_start import FALLBACK_PASSES, ROUGH_CHORDS, chord_roughness
from smocknb.surfaces import SURFACES, realistic_surface


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--lines", type=int, default=300)
    ap.add_argument("--vertices", type=int, default=1500)
    ap.add_argument("--surfaces", nargs="+", default=["builtin:hemisphere", "builtin:saddle", *SURFACES])
    ap.add_argument("--patterns", nargs="+", default=["box", "brick"])
    a = ap.parse_args()
    print(f"criterion: RMS relative chord change after {FALLBACK_PASSES} Taubin passes > {ROUGH_CHORDS:g}\n")
    print("| surface | pattern | lines | rigid edges | chord roughness | rough |")
    print("|---|---|---|---|---|---|")
    for s in a.surfaces:
        mesh = load_mesh(s) if s.startswith("builtin:") else realistic_surface(s, n_vertices=a.vertices)
        for p in a.patterns:
            pipe = Pipeline(mesh=mesh, pattern=p, field__lines=a.lines)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                pipe.run(until="open")
            edges = pipe.cut.tangram.vertex_line[pipe.open.rigid_edges]
            r = chord_roughness(pipe.cut.mesh, pipe.cut.Y_closed, edges)
            rough = "yes" if r > ROUGH_CHORDS else "no"
            print(f"| {s} | {p} | {pipe.cut.n_lines} | {len(edges)} | {r:.2%} | {rough} |", flush=True)


if __name__ == "__main__":
    main()
