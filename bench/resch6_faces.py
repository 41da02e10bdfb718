"""How flat RESCH-6's singular underlay faces close: the fold along their fan diagonals.

    python bench/resch6_faces.py [--lines 135]

The Pringle (``builtin:saddle``) with one singularity of index +1/6, −1/6, +1/3, −1/3 (a pentagon, a
heptagon, a square, an octagon). An underlay polygon is rigid only along the triangles of its fan
triangulation (from its first corner), so a face with no flat rigid closing may close folded along the
diagonals. After optimize, for every singular face: the largest dihedral angle between two neighbouring fan
triangles (0° = flat), and the largest distance of a corner from the corners' least-squares plane in units
of the face's mean side. Reads the closed points of the face's stitching lines (``pattern.json``'s
``closed.singular_faces``); one run.
"""

from __future__ import annotations

import argparse
import warnings

import numpy as np

from smocknb.export import mm_per_unit, pattern_dict
from smocknb.mesh import builtin_mesh
from smocknb.pipeline import Pipeline


def fold(P: np.ndarray) -> tuple[float, float]:
    """(largest fan dihedral in degrees, largest distance from the best plane / mean side) of corners P (m, 3)."""
    n = np.cross(P[1:-1] - P[0], P[2:] - P[0])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    c = np.clip(np.einsum("ij,ij->i", n[:-1], n[1:]), -1.0, 1.0)
    dih = float(np.degrees(np.arccos(c)).max(initial=0.0))
    Q = P - P.mean(axis=0)
    normal = np.linalg.svd(Q)[2][-1]
    side = float(np.linalg.norm(P - np.roll(P, -1, axis=0), axis=1).mean())
    return dih, float(np.abs(Q @ normal).max() / side)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--lines", type=int, default=135)
    a = ap.parse_args()
    print("| singularity | singular face | E_shape | converged | largest fan dihedral (°) | off-plane / side |")
    print("|---|---|---|---|---|---|")
    for s, name in ((1, "+1/6"), (-1, "−1/6"), (2, "+1/3"), (-2, "−1/3")):
        p = Pipeline(mesh=builtin_mesh("saddle", 24), pattern="resch_6", field__lines=a.lines, field__singularity=s)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            p.run("optimize")
        data = pattern_dict(p, mm_per_unit(p.target().V, 200.0))
        Z = np.asarray(p.optimize.Y_closed, dtype=np.float64)
        for f in data["closed"]["singular_faces"]:
            dih, off = fold(Z[np.asarray(f["lines"], dtype=np.int64)])
            print(f"| {name} | {len(f['lines'])} lines | {p.optimize.E_shape:.2e} | {p.optimize.converged} | "
                  f"{dih:.1f} | {off:.3f} |", flush=True)


if __name__ == "__main__":
    main()
