"""A disk with holes: several boundary loops, genus 0, a translational pattern at many lines.

The field's circulation round a small hole is a fraction of the hole's perimeter; once the cells are small
enough it is more than half a cell, and rounding it to a lattice vector made the seam machinery identify
copies a cell apart all over the surface (the tiling collapsed to a few lines and the scale shrank ~35x to
make up the count). Such a chain keeps the translation 0: the design is one seamless piece, as at fewer lines.
"""

from __future__ import annotations

import json
import warnings

import numpy as np
from scipy.spatial import Delaunay

from smocknb import Pipeline
from smocknb.mesh import clean_mesh
from smocknb.validity import check_pattern

HOLES = np.array([[0.4, 0.1, 0.18], [-0.35, 0.35, 0.15], [-0.1, -0.5, 0.2]])  # (x, y, radius)


def holed_disk(n: int = 400, seed: int = 0):
    """A gently curved unit disk with three round holes (four boundary loops), random interior points."""
    rng = np.random.default_rng(seed)
    P = rng.uniform(-1, 1, (4 * n, 2))
    P = P[np.linalg.norm(P, axis=1) < 0.97][:n]
    t = np.linspace(0, 2 * np.pi, 72, endpoint=False)
    P = np.concatenate([P, np.column_stack([np.cos(t), np.sin(t)])])
    for cx, cy, r in HOLES:
        P = P[np.hypot(P[:, 0] - cx, P[:, 1] - cy) > r * 1.1]
        s = np.linspace(0, 2 * np.pi, 20, endpoint=False)
        P = np.concatenate([P, np.column_stack([cx + r * np.cos(s), cy + r * np.sin(s)])])
    F = Delaunay(P).simplices
    c = P[F].mean(axis=1)
    ok = np.linalg.norm(c, axis=1) < 1.0
    for cx, cy, r in HOLES:
        ok &= np.hypot(c[:, 0] - cx, c[:, 1] - cy) > r
    used, F = np.unique(F[ok], return_inverse=True)
    P = P[used]
    V = np.column_stack([P, 0.3 * (P[:, 0] ** 2 + P[:, 1] ** 2)])
    return clean_mesh(V, F.reshape(-1, 3), name="holed disk")


def test_disk_with_holes_at_many_lines_designs_like_at_few():
    from smocknb.export import pattern_dict

    mesh = holed_disk()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        p = Pipeline(mesh=mesh, pattern="arrow", field__lines=600)
        p.run(until="optimize")
    assert len(p.field.seam_vertices) == 3  # the cut joins the three holes to the rim
    # the circulation round the holes is not a period of the surface: no seam translation, no seam
    assert len(p.field.seam_translations) == 0
    assert abs(p.cut.n_lines / 600 - 1) < 0.1 and p.cut.coverage > 0.8 and len(p.cut.seams) == 0
    few = Pipeline(mesh=mesh, pattern="arrow", field__lines=150)
    few.run(until="field")
    # the cell's size follows the line count as on a disk (was ~35x too small)
    assert 0.8 < p.field.scale / (few.field.scale * np.sqrt(150 / 600)) < 1.25
    assert p.optimize.converged
    data = json.loads(json.dumps(pattern_dict(p, 1.0)))
    res = check_pattern(data, mesh.V, mesh.F)
    assert res["E_shape"] < 1e-4 and res["overlap_fraction"] == 0 and res["coverage"] > 0.7
    assert res["stitch_crossings"] == 0 and res["stitch_edge_crossings"] == 0


def test_a_translation_wraps_when_few_copies_share_it():
    from smocknb.stages.periodic_field import unwrapped

    keep = np.zeros((30, 30, 2), dtype=bool)
    keep[:, 10:20] = True  # a strip 10 cells wide: the cylinder's cut piece
    assert not unwrapped(keep, np.array([0, 10]))  # once round the strip: no copy shares it
    assert not unwrapped(keep, np.array([0, 0]))
    assert unwrapped(keep, np.array([1, 0]))  # a cell along the strip: nearly every copy lands on one
    assert unwrapped(keep, np.array([0, 1]))


def test_coarse_mesh_remedy_counts_the_covered_surface():
    from smocknb.geometry.resolution import MIN_LINES, coarse_mesh_advice

    assert "at most about 250 lines" in coarse_mesh_advice(0.75, 1000)
    assert "at most about 250 lines" in coarse_mesh_advice(0.75, 1000, coverage=0.6)
    # 100 lines on a tenth of the surface have the cells of 500 spread over half of it
    assert "at most about 125 lines" in coarse_mesh_advice(0.75, 100, coverage=0.1)
    # a count below the smallest design is not named: only a finer mesh helps
    text = coarse_mesh_advice(0.05, 1000)
    assert 1000 * (0.05 / 1.5) ** 2 < MIN_LINES
    assert "at most about" not in text and "use a mesh with 900.0x the vertices" in text
