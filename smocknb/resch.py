"""The RESCH family of rotational unit patterns, derived from Resch's tessellations (Sec. 5.2.1, Fig. 10).

Each pattern is built the same way: a regular (or semi-regular) tiling whose faces are either rigid
*underlay* faces or *pleat* faces, every pleat face carrying one stitching line through alternate corners.
Closing sews each line into one point, the underlay faces then tile the plane regularly:

- RESCH-3 — kagome tiling (3.6.3.6) on a triangular grid: unit triangles are underlay, every hexagon is a
  pleat face sewn through three alternate corners; closed, six triangles meet at every point (the
  triangular tiling). :func:`resch_3` twists the kagome to another *opening angle* (Fig. 24).
- RESCH-4 (WATERBOMB) — squares are underlay, pleat faces of the 4.8.8 topology sewn through four alternate
  corners; at the default 90° opening the pleat faces are squares twice the underlay side (the Pythagorean
  tiling, Fig. 13), at 135° regular octagons; closed, four squares meet at every point (the square grid).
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
_PROVENANCE_3 = (_PROVENANCE + ". Checked against the paper's text: the closed Tangram is the regular triangular "
                 "grid (Sec. 5.2.2), singularities sit on closed points (Fig. 12), the opening angle gives the "
                 "variants of Fig. 24; closing and 3-fold symmetry measured by tests/test_resch.py.")
_PROVENANCE_4 = (_PROVENANCE + ". Checked against the paper's text: the closed Tangram is the regular square grid "
                 "(Sec. 5.2.2), singularities sit on closed points (Fig. 12), and the pleat faces are squares: "
                 "Sec. 5.2.4 says the half pleat faces along a seam combine into a perfect square (Fig. 13), so "
                 "the default opening is 90 degrees (the regular-octagon 4.8.8 is the 135-degree variant); closing "
                 "and 4-fold symmetry measured by tests/test_resch.py.")
_PROVENANCE_6 = (_PROVENANCE + ". Checked against the paper's text: the closed Tangram is the regular hexagonal "
                 "grid (Sec. 5.2.2), 6-fold about faces, where the singularities sit (Fig. 12, right); measured by "
                 "tests/test_resch.py. Not checkable from the text: the drawn shape of the pleat faces in Fig. 10; "
                 "here they are the hexagons of the 6.6.6 tiling.")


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
                       positions=positions, provenance=_PROVENANCE_3, description=desc)


def _resch_4_twist(opening_angle: float) -> tuple[float, float]:
    """(θ, r) of the RESCH-4 square at a given opening angle: the square's corners sit at radius ``r`` and
    angle ``θ + kπ/2`` about its centre, the linking edges to the next square have the square's side length."""
    from scipy.optimize import brentq

    def geometry(th: float) -> tuple[float, float]:
        r = 3.0 * np.cos(th) - 1.5 * np.sqrt(max(4.0 * np.cos(th) ** 2 - 2.0, 0.0))
        c0 = r * np.array([np.cos(th), np.sin(th)])
        c1 = r * np.array([-np.sin(th), np.cos(th)])
        u, v = c1 - c0, np.array([3.0, 0.0]) - 2.0 * c0  # square side and linking edge at the stitched corner
        return r, float(np.degrees(np.arctan2(v[0] * u[1] - v[1] * u[0], v @ u)) % 360.0)

    lim = np.pi / 4 - 1e-6
    th = float(brentq(lambda t: geometry(t)[1] - opening_angle, -lim, lim, xtol=1e-15, rtol=1e-15))
    return th, geometry(th)[0]


def resch_4(opening_angle: float = 90.0) -> UnitPattern:
    """RESCH-4 (WATERBOMB): underlay squares and pleat octagons of the 4.8.8 topology on a 3×3 square cell.

    The opening angle is the interior angle of each pleat face at the four corners its stitching line joins;
    the other four corners then have 270° − angle. At the default 90° every pleat face is a **square** whose
    side midpoints belong to the neighbouring lines — the perfect squares that the pleat faces along a seam
    combine into in the paper's Fig. 13; the fabric is then the Pythagorean tiling of squares of sides 2 and
    1 (a smocking pattern on a square grid, rotated by atan(1/2) against this cell). At 135° the pleat faces
    are regular octagons (the truncated square tiling 4.8.8). Allowed: 90° ≤ angle < 180°. Every variant
    closes to the regular square grid. The underlay square of the cell is centred at grid point (0, 0); its
    corners are grid points (1, 0), (0, 1), (2, 0) − (3, 0) and (0, 2) − (0, 3), moved off the lattice.
    """
    a = float(opening_angle)
    if not np.isfinite(a) or not 90.0 <= a < 180.0:
        raise ParameterError(
            f"RESCH-4 opening angle must lie between 90 (inclusive) and 180 degrees; got {opening_angle!r}."
        )
    th, r = _resch_4_twist(a)
    c0 = r * np.array([np.cos(th), np.sin(th)])
    c1 = r * np.array([-np.sin(th), np.cos(th)])
    moved = {(1, 0): c0, (0, 1): c1, (2, 0): np.array([3.0, 0.0]) - c0, (0, 2): np.array([0.0, 3.0]) - c1}
    positions = tuple((x, y, float(p[0]), float(p[1])) for (x, y), p in moved.items())
    name = "resch_4" if a == 90.0 else f"resch_4_{a:g}"
    if a == 90.0:
        desc = ("RESCH-4 (WATERBOMB): underlay squares and square pleat faces twice their side (the Pythagorean "
                "tiling), each stitching line joins the four corners of a pleat square, whose side midpoints lie on "
                "the neighbouring lines (4.8.8 topology, opening angle 90°). Closed: four squares meet at every "
                "point (the regular square grid).")
    else:
        desc = (f"RESCH-4 (WATERBOMB) at a {a:g}° opening: underlay squares, octagonal pleat faces (4.8.8; regular "
                "octagons at 135°), each stitching line joins four alternate corners of an octagon. Closed: four "
                "squares meet at every point (the regular square grid).")
    return UnitPattern(name=name, grid=(3, 3), lines=(((1, 0), (3, 1), (2, 3), (0, 2)),), symmetry=4,
                       family="rotational", positions=positions, provenance=_PROVENANCE_4, description=desc)


def resch_6() -> UnitPattern:
    """RESCH-6: the hexagonal tiling on a 3×3 triangular cell, one hexagon in three underlay.

    Hexagon centres are the grid points with ``x ≡ y (mod 3)``: (0, 0) is the underlay hexagon, (1, 1) and
    (2, 2) the pleat hexagons, each sewn through the three corners of one colour of the bipartite tiling.
    """
    desc = ("RESCH-6: hexagonal tiling 6.6.6 on a triangular grid; one hexagon in three is underlay, the other two "
            "are pleat faces whose stitching lines join three alternate corners. Closed: three hexagons meet at "
            "every point (the regular hexagonal tiling), 6-fold symmetric about the hexagons' centres.")
    return UnitPattern(name="resch_6", grid=(3, 3), lines=(((2, 1), (0, 2), (1, 0)), ((2, 3), (1, 2), (3, 1))),
                       symmetry=6, family="rotational", lattice="triangular", provenance=_PROVENANCE_6,
                       description=desc)


def write_builtin_files(folder: str | Path) -> list[Path]:
    """Write ``resch_3.json``, ``resch_4.json`` and ``resch_6.json`` into ``folder``."""
    folder = Path(folder)
    out = []
    for p in (resch_3(), resch_4(), resch_6()):
        out.append(p.save(folder / f"{p.name}.json"))
    return out
