"""The closed Tangram of a periodic cell as data, and its symmetry group measured (Sec. 5.2.1, Fig. 10).

After closing, every stitching line is one point; the underlay faces tile the plane and the pleat faces
fold onto segments between closed points (their *spokes*). :func:`closed_tiling` collects these features
of one closed period; :func:`measure_symmetry` rotates them by ``2π/N`` about each candidate centre
(closed points, underlay-face centroids, edge midpoints) and checks that closed points, underlay edges,
underlay faces of each kind and — unless asked not to — pleat spokes map onto themselves modulo the closed
lattice. Nothing is assumed from the pattern's declared symmetry.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .symmetry import ORDERS, rotation, rotation_in_lattice

if TYPE_CHECKING:
    from .stages.closing import ClosingResult


@dataclass(frozen=True)
class ClosedTiling:
    """Features of one period of a closed Tangram.

    Attributes
    ----------
    periods : (2, 2) float64 — closed period vectors (rows)
    points : (L, 2) float64 — closed point of every stitching line of the cell
    edges : (e, 2, 2) float64 — underlay edges as segments between closed points
    faces : tuple of (k, 2) float64 — underlay faces as polygons of distinct closed points (ccw)
    face_lines : tuple of ((k,) int64, (k, 2) int64) — the same faces as (line, lattice shift) corners
    spokes : (p, 2, 2) float64 — non-degenerate boundary segments of the pleat faces, closed
    spoke_weights : (p, 2) int64 — how often each spoke end occurs on its pleat face's boundary (the pleat's
        own stitching line occurs once per point of the line: this orients the spoke)
    """

    periods: np.ndarray
    points: np.ndarray
    edges: np.ndarray
    faces: tuple[np.ndarray, ...]
    face_lines: tuple[tuple[np.ndarray, np.ndarray], ...]
    spokes: np.ndarray
    spoke_weights: np.ndarray

    @property
    def face_centroids(self) -> np.ndarray:
        return np.array([f.mean(axis=0) for f in self.faces]).reshape(-1, 2)

    @property
    def face_sizes(self) -> np.ndarray:
        return np.array([len(f) for f in self.faces], dtype=np.int64)


def _line_refs(res: ClosingResult, ids: np.ndarray, shifts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    tg = res.tangram
    return tg.line_of[ids], np.asarray(shifts) - tg.line_shift[ids]


def closed_tiling(res: ClosingResult) -> ClosedTiling:
    """The closed Tangram of a periodic cell's closing (``res`` must be well-constrained)."""
    tg = res.tangram
    if not tg.periodic or res.periods_closed is None:
        raise ValueError("closed_tiling needs the closing of a periodic unit cell")
    T = np.asarray(res.periods_closed)
    P = res.line_points_closed

    def pos(lines: np.ndarray, cells: np.ndarray) -> np.ndarray:
        return P[lines] + cells.astype(np.float64) @ T

    (E, S) = tg.underlay_edges
    la, ca = _line_refs(res, E[:, 0], np.zeros_like(S))
    lb, cb = _line_refs(res, E[:, 1], S)
    edges = np.stack([pos(la, ca), pos(lb, cb)], axis=1)
    faces, face_lines, spokes, weights = [], [], [], []
    for f in tg.faces:
        if not f.closed:
            continue
        ls, cs = _line_refs(res, *f.outer)
        X = pos(ls, cs)
        # distinct consecutive corners (a pleat face repeats its line's point)
        keep = np.linalg.norm(X - np.roll(X, -1, axis=0), axis=1) > 1e-7 * max(1.0, float(np.abs(T).max()))
        if f.kind == "underlay":
            faces.append(X[keep])
            face_lines.append((ls[keep], cs[keep]))
        else:
            same = np.linalg.norm(X[:, None] - X[None], axis=2) < 1e-7 * max(1.0, float(np.abs(T).max()))
            mult = same.sum(axis=1)
            spokes.append(np.stack([X, np.roll(X, -1, axis=0)], axis=1)[keep])
            weights.append(np.stack([mult, np.roll(mult, -1)], axis=1)[keep])
    sp_all = np.concatenate(spokes) if spokes else np.zeros((0, 2, 2))
    w_all = np.concatenate(weights) if weights else np.zeros((0, 2), dtype=np.int64)
    return ClosedTiling(periods=T, points=P, edges=edges, faces=tuple(faces), face_lines=tuple(face_lines),
                        spokes=sp_all, spoke_weights=w_all.astype(np.int64))


def _wrapped_sq(A: np.ndarray, B: np.ndarray, T: np.ndarray, Ti: np.ndarray) -> np.ndarray:
    """Squared distances (k,) between rows of A and B (k, 2) modulo the lattice of T (nearest fractional shift)."""
    D = (A - B) @ Ti
    E = (D - np.rint(D)) @ T
    return E[:, 0] ** 2 + E[:, 1] ** 2


class _LatticeHash:
    """The points B (n, 2) of one feature, hashed by their cell in a grid over fractional coordinates.

    The cells are at least as wide as a fractional difference within the tolerance can be, so a point within
    ``tol`` of some point of B (modulo the lattice) lies in its own cell or one of the eight around it.
    :meth:`hashed` compares a point with the first point of B in each of those cells; :meth:`exact` with all
    of B (for the rare point the hash misses because a cell holds several points of B).
    """

    def __init__(self, B: np.ndarray, T: np.ndarray, tol: float) -> None:
        self.B, self.T, self.Ti, self.tol2 = B, T, np.linalg.inv(T), tol * tol
        h = tol / max(float(np.linalg.svd(T, compute_uv=False)[-1]), 1e-300)
        self.M = int(min(max(np.floor(1.0 / max(h, 1e-300)), 1.0), 2.0**30))
        kb = self._keys(B, 0, 0)
        self.order = np.argsort(kb, kind="stable")
        self.sorted = kb[self.order]

    def _keys(self, A: np.ndarray, dx: int, dy: int) -> np.ndarray:
        M = self.M
        q = np.floor(((A @ self.Ti) % 1.0) * M).astype(np.int64)
        return ((q[:, 0] + dx) % M) * M + (q[:, 1] + dy) % M

    def hashed(self, A: np.ndarray) -> np.ndarray:
        """(k,) bool: points of A (k, 2) matched through the first point of B in their cell or a neighbour."""
        ok = np.zeros(len(A), dtype=bool)
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                key = self._keys(A, dx, dy)
                i = np.minimum(np.searchsorted(self.sorted, key), len(self.sorted) - 1)
                hit = np.flatnonzero(self.sorted[i] == key)
                near = _wrapped_sq(A[hit], self.B[self.order[i[hit]]], self.T, self.Ti) < self.tol2
                ok[hit[near]] = True
        return ok

    def exact(self, A: np.ndarray) -> np.ndarray:
        """(k,) bool: points of A (k, 2) within the tolerance of some point of B (every pair compared)."""
        D = (A[:, None, :] - self.B[None, :, :]) @ self.Ti
        E = (D - np.rint(D)) @ self.T
        return np.min(E[..., 0] ** 2 + E[..., 1] ** 2, axis=1) < self.tol2


def _symmetric_centres(ct: ClosedTiling, C: np.ndarray, N: int, features: list[tuple[str, np.ndarray]],
                       tol: float = 1e-6, chunk: int = 200_000) -> np.ndarray:
    """(c,) bool: for each centre of C (c, 2), whether the rotation by 2π/N about it maps every feature onto
    itself modulo the closed lattice (the lattice itself is not checked here).

    All centres at once: each feature's points are rotated about every centre still in the running and
    looked up in the feature's :class:`_LatticeHash` (in chunks of about ``chunk`` points). A centre whose
    first unmatched point is not within the tolerance of any point is refused; a point only the hash missed
    is marked matched and the centre's next unmatched point is looked at.
    """
    R = rotation(2 * np.pi / N)
    scale = tol * max(1.0, float(np.abs(ct.periods).max()))
    C = np.asarray(C, dtype=np.float64).reshape(-1, 2)
    sym = np.ones(len(C), dtype=bool)
    for _, X in features:
        if len(X) == 0:
            continue
        H = _LatticeHash(X, ct.periods, scale)
        step = max(1, chunk // len(X))
        for lo in range(0, len(C), step):
            idx = lo + np.flatnonzero(sym[lo:lo + step])
            if len(idx) == 0:
                continue
            Y = (X[None, :, :] - C[idx, None, :]) @ R.T + C[idx, None, :]  # (c, n, 2)
            ok = H.hashed(Y.reshape(-1, 2)).reshape(len(idx), len(X))
            rows = np.flatnonzero(~ok.all(axis=1))
            while len(rows):
                first = np.argmin(ok[rows], axis=1)  # each centre's first unmatched point
                hit = H.exact(Y[rows, first])
                sym[idx[rows[~hit]]] = False
                ok[rows[hit], first[hit]] = True
                rows = rows[hit][~ok[rows[hit]].all(axis=1)]
        if not sym.any():
            break
    return sym


def _seg_points(seg: np.ndarray) -> np.ndarray:
    """Two points per segment (its midpoint and a point at a quarter) — orientation-free after symmetrising."""
    if len(seg) == 0:
        return np.zeros((0, 2))
    a, b = seg[:, 0], seg[:, 1]
    return np.concatenate([0.5 * (a + b), 0.75 * a + 0.25 * b, 0.25 * a + 0.75 * b])


def _features(ct: ClosedTiling, pleats: bool) -> list[tuple[str, np.ndarray]]:
    feats = [("point", ct.points), ("edge", _seg_points(ct.edges))]
    for k in sorted(set(ct.face_sizes.tolist())):
        feats.append((f"face{k}", ct.face_centroids[ct.face_sizes == k]))
        # face corners too, so that a face maps to a face of the same shape and placement
        corners = [f for f, n in zip(ct.faces, ct.face_sizes, strict=True) if n == k]
        feats.append((f"face{k}-corners", np.concatenate([0.5 * (f + f.mean(axis=0)) for f in corners])))
    if pleats and len(ct.spokes):
        # a spoke marked at its weighted centre: a pleat folded onto P–Q from P's side differs from Q's side
        w = ct.spoke_weights.astype(np.float64)
        marks = (w[:, :1] * ct.spokes[:, 0] + w[:, 1:] * ct.spokes[:, 1]) / w.sum(axis=1, keepdims=True)
        feats.append(("spoke", np.concatenate([marks, 0.5 * (ct.spokes[:, 0] + ct.spokes[:, 1])])))
    return feats


def is_symmetric(ct: ClosedTiling, centre: np.ndarray, N: int, pleats: bool = True, tol: float = 1e-6) -> bool:
    """Whether the rotation by 2π/N about ``centre`` maps the closed Tangram onto itself."""
    if rotation_in_lattice(ct.periods, N, tol=1e-6) is None:
        return False
    return bool(_symmetric_centres(ct, np.asarray(centre, dtype=np.float64)[None], N, _features(ct, pleats), tol)[0])


@dataclass(frozen=True)
class SymmetryReport:
    """Measured rotational symmetry of a closed Tangram."""

    order: int  # largest N in (1, 2, 3, 4, 6) found
    centres: dict[str, np.ndarray]  # kind of centre ("vertex", "face", "edge") -> (m, 2) centres of order N
    orders_at: dict[str, int]  # kind of centre -> largest order found at a centre of that kind
    with_pleats: bool

    def as_dict(self) -> dict[str, Any]:
        return {"order": self.order, "with_pleats": self.with_pleats,
                "centres": {k: np.round(v, 9).tolist() for k, v in self.centres.items() if len(v)},
                "orders_at": dict(self.orders_at)}


def measure_symmetry(res_or_tiling: ClosingResult | ClosedTiling, pleats: bool = True) -> SymmetryReport:
    """Rotate the closed cell by 2π/N about every candidate centre and keep the orders that map it onto itself.

    Candidate centres: closed points ("vertex"), underlay-face centroids ("face") and underlay-edge
    midpoints ("edge"). With ``pleats=False`` only the underlay geometry is compared (points, edges, faces);
    with ``pleats=True`` the pleat spokes must map onto spokes too.
    """
    ct = res_or_tiling if isinstance(res_or_tiling, ClosedTiling) else closed_tiling(res_or_tiling)
    cands = {"vertex": ct.points, "face": ct.face_centroids,
             "edge": 0.5 * (ct.edges[:, 0] + ct.edges[:, 1]) if len(ct.edges) else np.zeros((0, 2))}
    best: dict[str, int] = {}
    at: dict[tuple[str, int], list[np.ndarray]] = {}
    feats = _features(ct, pleats)
    orders = [N for N in sorted(ORDERS, reverse=True) if N > 1 and rotation_in_lattice(ct.periods, N, tol=1e-6)
              is not None]
    for kind, C in cands.items():
        best[kind] = 1
        C = np.asarray(C, dtype=np.float64).reshape(-1, 2)
        found = np.zeros(len(C), dtype=np.int64)  # the largest order at each centre (0: none)
        for N in orders:  # every centre keeps the largest order that maps the cell onto itself
            rest = np.flatnonzero(found == 0)
            if len(rest):
                found[rest[_symmetric_centres(ct, C[rest], N, feats)]] = N
        for N in orders:
            if np.any(found == N):
                best[kind] = max(best[kind], N)
                at[(kind, N)] = list(C[found == N])
    order = max(best.values(), default=1)
    centres = {k: np.array(at.get((k, order), []), dtype=np.float64).reshape(-1, 2) for k in cands}
    return SymmetryReport(order=order, centres=centres, orders_at=best, with_pleats=pleats)
