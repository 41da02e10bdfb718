"""RESCH-4 at several opening angles, checked from its files by a reader that takes every segment straight.

    python bench/resch4_opening.py [--openings 90 100 110 120] [--lines 300] [--surfaces icosphere hemisphere]

At the library's 90° opening (``smocknb.resch.resch_4()``, the paper's WATERBOMB with square pleat faces) each
stitching line runs along its pleat square's sides through the neighbouring lines' corners: the written segments
touch at rest, and after optimizing those corners sit a little on either side. smocknb reads such a segment along
its pleat side (``smocknb.seamless.crossings``); a checker that reads every written segment straight
(``bench/independent_check.py``, numpy only) counts the corners that moved inwards as crossings. A wider opening
(``resch_4(a)``, a > 90: octagonal pleat faces) leaves the neighbours' corners outside the chords.

Per surface and opening: the design through ``optimize`` and its files (``smocknb.export.write_design``), then
``bench/independent_check.py`` on them: lines, E_shape, converged (the tool's) and the check's verdict with its
line–line and line–edge crossings. Surfaces: ``icosphere`` (trimesh's, 3 subdivisions, closed) and ``hemisphere``
(``builtin:hemisphere``, a disk).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import warnings
from pathlib import Path

import trimesh

from smocknb.export import write_design
from smocknb.mesh import Mesh, builtin_mesh
from smocknb.pipeline import Pipeline
from smocknb.resch import resch_4

HERE = Path(__file__).resolve().parent


def surface(name: str) -> Mesh:
    if name == "icosphere":
        s = trimesh.creation.icosphere(subdivisions=3)
        return Mesh(s.vertices, s.faces, name="icosphere")
    return builtin_mesh(name)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--openings", nargs="+", type=float, default=[90.0, 100.0, 110.0, 120.0])
    ap.add_argument("--lines", type=int, default=300)
    ap.add_argument("--surfaces", nargs="+", default=["icosphere", "hemisphere"], choices=["icosphere", "hemisphere"])
    args = ap.parse_args(argv)
    print("| surface | opening (°) | lines | E_shape | converged | check | line / line–edge crossings |")
    print("|---|---|---|---|---|---|---|")
    for name in args.surfaces:
        mesh = surface(name)
        with tempfile.TemporaryDirectory() as tmp:
            mesh_file = Path(tmp) / "mesh.obj"
            trimesh.Trimesh(mesh.V, mesh.F, process=False).export(mesh_file)
            for a in args.openings:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    p = Pipeline(mesh=mesh, pattern=resch_4(a), field__lines=args.lines).run(until="optimize")
                    out = Path(tmp) / f"o{a:g}"
                    rep = write_design(p, out, 200.0)
                chk = subprocess.run([sys.executable, str(HERE / "independent_check.py"), str(out), "--mesh",
                                      str(mesh_file), "--json"], capture_output=True, text=True)
                res = json.loads(chk.stdout.strip().splitlines()[-1])
                print(f"| {name} | {a:g} | {rep['stitching_lines']} | {rep['E_shape']:.1e} | {rep['converged']} | "
                      f"{'ok' if res['ok'] else 'FAIL'} | {res['line_crossings']} / {res['line_edge_crossings']} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
