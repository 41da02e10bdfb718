"""The RESCH family of rotational unit patterns, derived from Resch's tessellations (Sec. 5.2.1, Fig. 10).

Each pattern is built the same way: a regular (or semi-regular) tiling whose faces are either rigid
*underlay* faces or *pleat* faces, every pleat face carrying one stitching line through alternate corners.
Closing sews each line into one point, the underlay faces then tile the plane regularly:

- RESCH-3 — kagome tiling (3.6.3.6) on a triangular grid: unit triangles are underlay, every hexagon is a
  pleat face sewn through three alternate corners; closed, six triangles meet at every point (the
  triangular tiling). :func:`resch_3` twists the kagome to another *opening angle* (Fig. 24).
- RESCH-4 — truncated square tiling (4.8.8): squares are underlay, every octagon is a pleat face sewn
  through four alternate corners; closed, four squares meet at every point (the square grid).
- RESCH-6 — hexagonal tiling (6.6.6) on a triangular grid, one hexagon in three underlay; the other two
  are pleat faces sewn through three alternate corners; closed, three hexagons meet at every point (the
  hexagonal tiling).

The built-in files ``patterns/resch_3.json``, ``resch_4.json`` and ``resch_6.json`` are written by
:func:`write_builtin_files` from these functions, so the coordinates have one source.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .errors import ParameterError
from .pattern import UnitPattern
from .symmetry import rotation

_PROVENANCE = ("Derived for smocknb from Resch's tessellations [Resch 1968; Tachi 2013] as described in "
               "Segall et al., Fabric Tessellation (SIGGRAPH 2024), Sec. 5.2.1 and Fig. 10")


def resch_3(opening_angle: float = 120.0) -> UnitPattern:
    """RESCH-3(A): the kagome pattern on a 2×2 triangular cell, at a given opening angle (degrees).

    The opening angle is the interior angle of each pleat hexagon at the three corners its stitching line
    joins; 120° is the regular kagome (unit triangles, regular hexagons). Other angles twist every triangle
    about its centre (up triangles one way, down triangles the other, Fig. 24) — the closed Tangram is the
    same triangular tiling. Allowed: 60° < angle < 180°.
    """
    a = float(opening_angle)
    if not np.isfinite(a) or not 60.0 < a < 180.0:
        raise ParameterError(
            f"RESCH-3 opening angle must lie strictly between 60 and 180 degrees; got {opening_angle!r}."
        )
    lines = (((2, 1), (0, 2), (1, 0)),)
    name = "resch_3" if a == 120.0 else f"resch_3_{a:g}"
    desc = ("RESCH-3A: kagome tiling at the 120° opening on a triangular grid; unit underlay triangles, regular "
            "hexagonal pleat faces, each stitching line joins three alternate corners of a hexagon. Closed: six "
            "triangles meet at every point (the regular triangular tiling).")
    positions: tuple[tuple[int, int, float, float], ...] | None = None
    if a != 120.0:
        # twist the up triangle (0,0),(1,0),(0,1) by φ about its centre, scaled by 1/cos φ so that corners
        # stay shared with the down triangles twisted by −φ; the hexagon centre (1,1) is fixed
        phi = np.deg2rad(a - 120.0) / 2.0
        e = np.array([[0.0, 0.0], [1.0, 0.0], [0.5, np.sqrt(3.0) / 2.0]])
        u = e.mean(axis=0)
        R = rotation(phi) / np.cos(phi)
        moved = (e - u) @ R.T + u
        corners = [(0, 0), (1, 0), (0, 1)]
        positions = tuple((x, y, float(moved[i, 0]), float(moved[i, 1])) for i, (x, y) in enumerate(corners))
        desc = (f"RESCH-3A twisted to a {a:g}° opening (Fig. 24): the kagome's triangles turned about their centres, "
                "same Tangram topology and closed triangular tiling as resch_3.")
    return UnitPattern(name=name, grid=(2, 2), lines=lines, symmetry=3, family="rotational", lattice="triangular",
                       positions=positions, provenance=_PROVENANCE, description=desc)


def resch_4() -> UnitPattern:
    """RESCH-4 (WATERBOMB): the regular truncated square tiling on a 3×3 cell of the square grid.

    The square of the cell is the diamond around grid point (0, 0); the octagon around (1.5, 1.5) holds
    four pleat vertices. Its four alternate corners form one stitching line (a pinwheel).
    """
    s = 3.0 / (1.0 + float(np.sqrt(2.0)))  # side of the regular 4.8.8 tiling with period 3
    d = s / float(np.sqrt(2.0))
    positions = ((1, 0, d, 0.0), (2, 0, 3.0 - d, 0.0), (0, 1, 0.0, d), (0, 2, 0.0, 3.0 - d))
    desc = ("RESCH-4 (WATERBOMB): truncated square tiling 4.8.8; underlay squares, octagonal pleat faces, each "
            "stitching line joins four alternate corners of an octagon. Closed: four squares meet at every point "
            "(the regular square grid).")
    return UnitPattern(name="resch_4", grid=(3, 3), lines=(((1, 0), (3, 1), (2, 3), (0, 2)),), symmetry=4,
                       family="rotational", positions=positions, provenance=_PROVENANCE, description=desc)


def resch_6() -> UnitPattern:
    """RESCH-6: the hexagonal tiling on a 3×3 triangular cell, one hexagon in three underlay.

    Hexagon centres are the grid points with ``x ≡ y (mod 3)``: (0, 0) is the underlay hexagon, (1, 1) and
    (2, 2) the pleat hexagons, each sewn through the three corners of one colour of the bipartite tiling.
    """
    desc = ("RESCH-6: hexagonal tiling 6.6.6 on a triangular grid; one hexagon in three is underlay, the other two "
            "are pleat faces whose stitching lines join three alternate corners. Closed: three hexagons meet at "
            "every point (the regular hexagonal tiling), 6-fold symmetric about the hexagons' centres.")
    return UnitPattern(name="resch_6", grid=(3, 3), lines=(((2, 1), (0, 2), (1, 0)), ((2, 3), (1, 2), (3, 1))),
                       symmetry=6, family="rotational", lattice="triangular", provenance=_PROVENANCE,
                       description=desc)


def write_builtin_files(folder: str | Path) -> list[Path]:
    """Write ``resch_3.json``, ``resch_4.json`` and ``resch_6.json`` into ``folder``."""
    folder = Path(folder)
    out = []
    for p in (resch_3(), resch_4(), resch_6()):
        out.append(p.save(folder / f"{p.name}.json"))
    return out
