"""The forward problem (Ren et al. 2024): preview a flat smocking pattern as the smocked fabric.

The Tangram of the tiled (finite) pattern is closed in the plane (Eq. 1), every stitching line is sewn
into its closed point, and the fabric grid is deformed by ARAP with the pleats popped to one side — the
same machinery as the inverse design's preview, with a flat target.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from .errors import PatternError
from .geometry.arap import ARAP, harmonic_extension, subdivide
from .pattern import FinitePattern, UnitPattern
from .stages.closing import ClosingResult, close_tangram


@dataclass(frozen=True, eq=False)
class ForwardPreview:
    """The smocked fabric of a flat pattern: ``V`` (n, 3), ``F`` (m, 3) and the closing it follows."""

    V: np.ndarray
    F: np.ndarray
    rest: np.ndarray
    closing: ClosingResult
    energies: tuple[float, ...]
    metrics: dict[str, Any]


def preview_pattern(pattern: UnitPattern | FinitePattern, tiles: tuple[int, int] = (6, 6), subdivisions: int = 2,
                    iterations: int = 15, side: str = "front", height: float = 1.0) -> ForwardPreview:
    """Forward preview of a (tiled) flat pattern: closing of its Tangram, then ARAP of the fabric grid."""
    t0 = time.perf_counter()
    fp = pattern.tile(*tiles) if isinstance(pattern, UnitPattern) else pattern
    res = close_tangram(fp)
    if not res.well_constrained:
        raise PatternError(f"pattern '{fp.name}' does not close ({res.reason}); its smocked shape is undefined.")
    tg = res.tangram
    T = tg.triangles[0]
    P = tg.positions
    under = tg.underlay
    Xc = np.zeros((len(P), 3))
    Xc[under, :2] = res.fully_closed.X
    # free fabric (pleat vertices) starts at the harmonic extension of the closed underlay positions
    X0 = harmonic_extension(P, T, under, Xc[under])
    label = tg.tri_face.copy()
    label[np.array([tg.faces[f].kind != "pleat" for f in label], dtype=bool)] = -1
    T2, rest, X, lab = subdivide(T, P, X0, labels=label, levels=subdivisions)
    from .stages.preview import _pleat_centres

    centres = _pleat_centres(T2, lab, rest, 0)
    centres = centres[~np.isin(centres, under)]
    E = tg.rigid_edges[0]
    h = height * float(np.mean(np.linalg.norm(P[E[:, 1]] - P[E[:, 0]], axis=1)))
    sign = 1.0 if side == "front" else -1.0
    X = X.copy()
    X[centres, 2] += sign * h
    arap = ARAP(rest, T2, fixed=under, first_fixed=centres)
    V, rep = arap.solve(X, iterations=iterations, tol=1e-5)
    metrics = {"vertices": len(V), "faces": len(T2), "lines": tg.n_lines, "iterations": rep.iterations,
               "arap_energy": float(rep.energies[-1]), "area_ratio": res.area_ratio,
               "seconds": round(time.perf_counter() - t0, 3)}
    return ForwardPreview(V=V, F=T2, rest=rest, closing=res, energies=tuple(rep.energies), metrics=metrics)
