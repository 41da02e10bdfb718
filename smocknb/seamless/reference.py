"""The periodic pattern read as a rule on lattice cells: which open vertices every closed cell carries.

A vertex-centred rotational pattern (RESCH-3, RESCH-4) has one stitching line per period; closed, its
points form the lattice of the closed periods and its underlay faces are the lattice's cells (triangles or
squares). :func:`pattern_reference` closes the unit cell once and records

- the map from ``Y^c`` lattice coordinates (basis of :func:`lattice_basis`) to closed cells;
- every underlay face of the cell as (closed corner cells, open vertex references);
- the pleat face of the line at cell (0, 0) as its ring of open references (stitched corners alternate with
  corners of neighbouring lines);

so that a lattice cell anywhere in a chart gets its open vertices (vertex id, period shift) by translation,
and the open position of a reference is the unit cell's lift.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import PatternError
from ..pattern import UnitPattern
from ..symmetry import rotation


def lattice_basis(N: int) -> np.ndarray:
    """(2, 2) — rows spanning the lattice of ``Y^c`` cells: the unit square (N = 4) or triangular (N = 3, 6)."""
    if N == 4:
        return np.eye(2)
    if N in (3, 6):
        return np.array([[1.0, 0.0], [0.5, np.sqrt(3.0) / 2.0]])
    raise PatternError(f"the Tangram on Y^c is built for RESCH patterns (N = 3, 4 or 6); got N = {N}.")


def cell_shape(N: int) -> np.ndarray:
    """(k, 2) int64 — corners of one cell in lattice coordinates, counter-clockwise."""
    if N == 4:
        return np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=np.int64)
    return np.array([[0, 0], [1, 0], [0, 1]], dtype=np.int64)


@dataclass(frozen=True, eq=False)
class PatternReference:
    """A rotational unit pattern as a rule on closed lattice cells.

    Attributes
    ----------
    name : str ; N : int — rotation order (3 or 4) ; k : int — corners per underlay face
    to_cell : (2, 2) int64 — closed cell ``c = q @ to_cell`` of a ``Y^c`` lattice point ``q``
    face_cells : (t, k, 2) int64 — closed corner cells of the cell's underlay faces (counter-clockwise)
    face_refs : (t, k, 3) int64 — their open references ``(vertex id, shift x, shift y)``
    pleat_refs : (2N, 3) int64 — the pleat ring of the line at cell (0, 0), counter-clockwise, from a
        stitched corner
    pleat_own : (2N,) bool — which ring corners are the line's own (stitched) corners
    pleat_centre : (2,) float64 — open position of that pleat face's centre (the rotation centre)
    faces_per_sector : int — underlay faces around a closed point per sector (``N`` sectors when regular)
    positions, periods : the unit cell's open vertex positions (n, 2) and open periods (2, 2)
    """

    name: str
    N: int
    k: int
    to_cell: np.ndarray
    face_cells: np.ndarray
    face_refs: np.ndarray
    pleat_refs: np.ndarray
    pleat_own: np.ndarray
    pleat_centre: np.ndarray
    faces_per_sector: int
    positions: np.ndarray
    periods: np.ndarray

    @property
    def regular_valence(self) -> int:
        return self.N * self.faces_per_sector

    def lift(self, refs: np.ndarray) -> np.ndarray:
        """(m, 2) — open positions of references (m, 3) ``(id, sx, sy)``."""
        r = np.asarray(refs, dtype=np.int64).reshape(-1, 3)
        return self.positions[r[:, 0]] + r[:, 1:].astype(np.float64) @ self.periods

    def sectors(self, fan_size: np.ndarray) -> np.ndarray:
        """Sectors ``m`` of closed points with ``fan_size`` underlay faces around them."""
        return np.asarray(fan_size) // self.faces_per_sector


def pattern_reference(pattern: UnitPattern) -> PatternReference:
    """Close a vertex-centred rotational unit pattern once and read its cell rule."""
    from ..stages.closing import close_tangram  # deferred: the closing stage imports the pattern model

    N = int(pattern.symmetry)
    if pattern.family != "rotational" or N not in (3, 4):
        extra = (" RESCH-6 is centred on faces: read it with smocknb.seamless.dual.face_reference." if N == 6 else "")
        raise PatternError(f"pattern {pattern.name!r} (symmetry {N}) has no vertex-centred rule on Y^c; use a "
                           f"RESCH-3 or RESCH-4 pattern.{extra}")
    res = close_tangram(pattern)
    tg = res.tangram
    if not tg.periodic or res.periods_closed is None:
        raise PatternError(f"pattern {pattern.name!r} did not close as a periodic cell.")
    if tg.n_lines != 1:
        raise PatternError(f"pattern {pattern.name!r} has {tg.n_lines} stitching lines per period; the rule on "
                           "Y^c needs one (a vertex-centred pattern).")
    Tc = np.asarray(res.periods_closed, dtype=np.float64)
    # Y^c lattice coordinates -> closed cells: the first closed period and its turn by 2π/N·(N = 4: 1, N = 3: 1/2)
    turn = np.pi / 2 if N == 4 else np.pi / 3
    t1 = Tc[0]
    t2 = rotation(turn) @ t1
    c2 = np.linalg.solve(Tc.T, t2)
    if np.abs(c2 - np.rint(c2)).max() > 1e-6:
        raise PatternError(f"the closed lattice of {pattern.name!r} is not {N}-fold symmetric.")
    to_cell = np.array([[1, 0], np.rint(c2)], dtype=np.int64)
    faces = [f for f in tg.underlay_faces if f.closed]
    k = 4 if N == 4 else 3
    cells, refs = [], []
    for f in faces:
        ids, sh = (np.asarray(a) for a in f.outer)
        if len(ids) != k:
            raise PatternError(f"an underlay face of {pattern.name!r} has {len(ids)} corners, not {k}.")
        c = sh - tg.line_shift[ids]
        if np.any(tg.line_of[ids] != 0):
            raise PatternError(f"an underlay face of {pattern.name!r} has a corner on no stitching line.")
        X = c @ Tc
        area = 0.5 * np.sum(X[:, 0] * np.roll(X[:, 1], -1) - np.roll(X[:, 0], -1) * X[:, 1])
        o = np.arange(k) if area > 0 else np.arange(k)[::-1]
        cells.append(c[o])
        refs.append(np.c_[ids[o], sh[o]])
    pleats = [f for f in tg.pleat_faces if f.closed]
    if len(pleats) != 1:
        raise PatternError(f"pattern {pattern.name!r} has {len(pleats)} bounded pleat faces per period, not one.")
    ids, sh = (np.asarray(a) for a in pleats[0].outer)
    c = sh - tg.line_shift[ids]
    vals, cnt = np.unique(c, axis=0, return_counts=True)
    own = vals[np.argmax(cnt)]
    is_own = (c == own).all(axis=1)
    if len(ids) != 2 * N or not np.all(is_own[::2] != is_own[1::2]) or is_own.sum() != N:
        raise PatternError(f"the pleat face of {pattern.name!r} does not alternate {N} stitched corners with others.")
    pr = np.c_[ids, sh - own]  # the ring of the line's pleat at cell (0, 0)
    X = tg.lift(ids, sh - own)
    area = 0.5 * np.sum(X[:, 0] * np.roll(X[:, 1], -1) - np.roll(X[:, 0], -1) * X[:, 1])
    o = np.arange(2 * N) if area > 0 else np.arange(2 * N)[::-1]
    pr, is_own = pr[o], is_own[o]
    s = int(np.flatnonzero(is_own)[0])
    pr, is_own = np.roll(pr, -s, axis=0), np.roll(is_own, -s)
    centre = tg.lift(pr[is_own, 0], pr[is_own, 1:]).mean(axis=0)
    F = np.array(cells)
    around = int(F.shape[0] * F.shape[1])  # one line per period: every face corner is a closed point
    if around % N:
        raise PatternError(f"{around} underlay faces around a closed point of {pattern.name!r} is not a multiple of "
                           f"N = {N}.")
    return PatternReference(name=pattern.name, N=N, k=k, to_cell=to_cell, face_cells=F,
                            face_refs=np.array(refs, dtype=np.int64), pleat_refs=pr.astype(np.int64),
                            pleat_own=is_own, pleat_centre=centre, faces_per_sector=around // N,
                            positions=np.asarray(tg.positions, dtype=np.float64),
                            periods=np.asarray(tg.periods, dtype=np.float64))

