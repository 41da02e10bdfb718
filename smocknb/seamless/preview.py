"""Seamless ARAP preview of a seamless design (Sec. 6): the smocked fabric across seams with rotations.

The fabric mesh is ``X^o``: underlay triangles, every whole pleat face fanned from a new vertex at its
centre, every half pleat fanned from its centre on the seam; triangles of (numerically) zero rest area are
left out. Midpoint subdivision carries the seams along: the midpoints of two twin seam edges are twins, and
so are the halves of the edges. Twin vertices are merged, so ARAP (``geometry.arap``, per-triangle
rotations, hence indifferent to the seam's rotation between the two sides' rest frames) sees one surface.
Underlay vertices are held at their closed points; each pleat centre, whole or half, starts at its own
stitching line's closed point, is lifted along the surface normal there by the hint height in the first
iteration only (the side the pleats pop out to), then released. (Started at the mean of the ring's corners,
halfway towards the neighbouring lines, RESCH-4's whole pleats on a sphere fell through to the back after
the release while the halves along the seams stayed in front: a band along every seam.) A half pleat's
centre that a seam sews to another is placed from its two seam ends (:func:`_half_centres`), not where the
optimizer left it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from ..errors import MeshError
from ..geometry.arap import ARAP, subdivide
from ..geometry.meshops import vertex_normals
from ..geometry.project import SurfaceProjector


@dataclass(frozen=True, eq=False)
class FabricMesh:
    """The triangulated fabric of a seamless design.

    Attributes
    ----------
    T : (t, 3) int64 ; rest : (n, 2) float64 — flat fabric positions ; X0 : (n, 3) float64 — start positions
    fixed : (k,) int64 — held vertices (the underlay) ; hints : (h,) int64 — pleat centres (first iteration)
    pairs : (s, 2, 2) int64 — twin seam edges ; label : (t,) int64 — pleat of every triangle (−1: underlay)
    """

    T: np.ndarray
    rest: np.ndarray
    X0: np.ndarray
    normal: np.ndarray
    fixed: np.ndarray
    hints: np.ndarray
    pairs: np.ndarray
    label: np.ndarray


def fabric_mesh(cut: Any, Y_open: np.ndarray, Y_closed: np.ndarray) -> FabricMesh:
    """The fabric mesh of the seamless cut ``cut`` at fabric positions ``Y_open`` (n, 2) and closed points
    ``Y_closed`` (L, 3) (one per stitching line)."""
    pt = cut.tangram
    xo = cut.design.open
    Y = np.asarray(Y_open, dtype=np.float64)
    n = len(Y)
    vl = pt.vertex_line
    Tc = pt.vertex_line[pt.underlay_triangles]
    Nl = vertex_normals(Y_closed, Tc)
    X0 = np.zeros((n, 3))
    N0 = np.zeros((n, 3))
    on = vl >= 0
    X0[on] = Y_closed[vl[on]]
    N0[on] = Nl[vl[on]]
    line_of_cp = {int(c): i for i, c in enumerate(cut.fabric.closed_point)}
    tris = [np.asarray(pt.underlay_triangles, dtype=np.int64)]
    labels = [np.full(len(tris[0]), -1, dtype=np.int64)]
    rest = [Y]
    X = [X0]
    Nn = [N0]
    hints = []
    nxt = n
    for k, poly in enumerate(xo.pleats):  # a few hundred pleats: the fan of each
        poly = np.asarray(poly, dtype=np.int64)
        c = nxt
        nxt += 1
        rest.append(Y[poly].mean(axis=0)[None])
        li = line_of_cp.get(int(xo.pleat_line[k]))  # the pleat pops out around its own stitching point
        X.append((X0[poly].mean(axis=0) if li is None else Y_closed[li])[None])
        Nn.append((N0[poly].mean(axis=0) if li is None else Nl[li])[None])
        tris.append(np.stack([np.full(len(poly), c), poly, np.roll(poly, -1)], axis=1))
        labels.append(np.full(len(poly), k, dtype=np.int64))
        hints.append(c)
    base = len(xo.pleats)
    rest[0] = Y = _half_centres(xo, Y)
    for k, h in enumerate(xo.halves):
        poly = np.asarray(h.polygon, dtype=np.int64)
        c, ring = int(poly[-1]), poly[:-1]
        li = line_of_cp.get(int(h.line))
        if li is not None:
            X0[c] = Y_closed[li]
            N0[c] = Nl[li]
        tris.append(np.stack([np.full(len(ring) - 1, c), ring[:-1], ring[1:]], axis=1))
        labels.append(np.full(len(ring) - 1, base + k, dtype=np.int64))
        hints.append(c)
    mids = np.flatnonzero(xo.kind == 2)  # side midpoints: between the corners they sit between
    T = np.concatenate(tris)
    P = np.concatenate(rest)
    X0a = np.concatenate(X)
    N0a = np.concatenate(Nn)
    if len(mids):
        nb = _neighbours_on(T, mids)
        for v, ns in zip(mids, nb, strict=True):  # a few dozen midpoints on the seams
            ok = ns[on[ns]] if len(ns) else ns
            if len(ok):
                X0a[v] = X0a[ok].mean(axis=0)
                N0a[v] = N0a[ok].mean(axis=0)
    lab = np.concatenate(labels)
    a = P[T[:, 1]] - P[T[:, 0]]
    b = P[T[:, 2]] - P[T[:, 0]]
    area = 0.5 * np.abs(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])
    keep = area > 1e-10 * max(float(np.median(area)), 1e-300)
    return FabricMesh(T=T[keep], rest=P, X0=X0a, normal=N0a, fixed=np.flatnonzero(on),
                      hints=np.asarray(hints, dtype=np.int64), pairs=np.asarray(cut.seams, dtype=np.int64),
                      label=lab[keep])


def _half_centres(xo: Any, Y: np.ndarray) -> np.ndarray:
    """Fabric positions ``Y`` (n, 2) with the centre of every half pleat face sewn to one other half placed on
    the apex of the isosceles triangle over the half's two seam ends with the angle the half spans in the
    regular layout (π for a pleat cut in two: the midpoint of its ends).

    The optimizer holds such a centre by E_seam alone (equal lengths and angles of twin seam edges), which
    both sides also meet when the centre slides onto one of its seam ends: the twin seam edges then have
    length 0 and the fan of the half pleat degenerates into slivers. ARAP sees no rest shape there (zero
    areas, unbounded cotangent weights) and the preview crumpled in a band along every seam. The apex is
    an equivariant function of the two seam ends, so twin halves (whose ends are twins) get twin centres,
    and the angles around the sewn centre add up to the pleat's full turn: the rest shape is consistent
    across the seam. A centre that only one half holds (a cone cut once) keeps its optimized place, which
    Eq. 4c holds at the cone's angle, and so does one that three or more halves share (a pleat where cuts
    meet): there the halves' chords differ, the isosceles apexes would not be twins (measured: twin seam
    edges 10–30 % apart in rest length on the bumpy sphere of the tests), and the optimizer's centres are
    held by the twin edges on both of their sides."""
    if not xo.halves:
        return Y
    cen = np.array([h.centre for h in xo.halves], dtype=np.int64)
    sewn = np.asarray(xo.sewn)[cen]
    shared = np.bincount(sewn, minlength=int(np.max(xo.sewn)) + 1)[sewn] == 2
    if not shared.any():
        return Y
    hs = [h for h, s in zip(xo.halves, shared, strict=True) if s]
    xs = Y[[int(h.polygon[0]) for h in hs]]
    xe = Y[[int(h.polygon[-2]) for h in hs]]
    alpha = np.clip([xo.centre_angle(h) for h in hs], 0.2 * np.pi, 1.8 * np.pi)
    u = xs - xe
    left = np.stack([-u[:, 1], u[:, 0]], axis=1)  # the half's inside, seen from x_e towards x_s
    d = 0.5 / np.tan(0.5 * alpha)  # apex off the chord's midpoint, in chord lengths
    out = Y.copy()
    out[cen[shared]] = 0.5 * (xs + xe) - d[:, None] * left
    return out


def _distortion(rest: np.ndarray, V: np.ndarray, T: np.ndarray) -> np.ndarray:
    """(t,) — ``max |log σ|`` of the map of every triangle from its flat rest shape ``rest`` (n, 2) to ``V``
    (n, 3): 0 for a rigid motion, NaN for a triangle of zero rest area."""
    e1, e2 = rest[T[:, 1]] - rest[T[:, 0]], rest[T[:, 2]] - rest[T[:, 0]]
    det = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    ok = np.abs(det) > 1e-12 * max(float(np.median(np.abs(det))), 1e-300)
    inv = np.stack([np.stack([e2[:, 1], -e2[:, 0]], 1), np.stack([-e1[:, 1], e1[:, 0]], 1)], 1)  # adj (t, 2, 2)
    inv /= np.where(ok, det, 1.0)[:, None, None]
    G = np.stack([V[T[:, 1]] - V[T[:, 0]], V[T[:, 2]] - V[T[:, 0]]], axis=2)  # (t, 3, 2)
    s = np.linalg.svd(G @ inv, compute_uv=False)
    out = np.max(np.abs(np.log(np.maximum(s, 1e-12))), axis=1)
    out[~ok] = np.nan
    return out


def seam_band(V: np.ndarray, T: np.ndarray, rest: np.ndarray, seam_vertices: np.ndarray, centres: np.ndarray,
              split: np.ndarray, normals: np.ndarray, surface: SurfaceProjector, spacing: float,
              side: float) -> dict[str, float]:
    """Roughness of the preview ``(V (n, 3), T (t, 3))`` along the seams against away from them.

    ``distortion_seam`` / ``distortion_away``: the 90th percentile of :func:`_distortion` (from ``rest``
    (n, 2)) over the triangles within half a lattice ``spacing`` of a seam vertex (``seam_vertices``, ids)
    and over those farther than two spacings; ``pleat_height_seam`` / ``_away``: the median distance to the
    surface, over the spacing, of the centres (``centres`` (c,) ids) of the pleats cut by a seam (``split``
    (c,) bool) and of the whole ones; ``pleats_on_side``: the share of all pleat centres on the side asked
    (``side`` ±1 along the centres' hint ``normals`` (c, 3))."""
    out: dict[str, float] = {}
    far = (cKDTree(V[seam_vertices]).query(V[T].mean(axis=1))[0] / spacing if len(seam_vertices)
           else np.full(len(T), np.inf))
    dist = _distortion(rest, V, T)
    for key, sel in (("distortion_seam", far < 0.5), ("distortion_away", far > 2.0)):
        d = dist[sel & np.isfinite(dist)]
        out[key] = float(np.percentile(d, 90)) if len(d) else float("nan")
    if len(centres):
        h = V[centres] - surface.project(V[centres])[0]
        hh = np.linalg.norm(h, axis=1) / spacing
        out["pleat_height_seam"] = float(np.median(hh[split])) if split.any() else float("nan")
        out["pleat_height_away"] = float(np.median(hh[~split])) if (~split).any() else float("nan")
        out["pleats_on_side"] = float(np.mean(side * np.einsum("ij,ij->i", h, normals) > 0))
    return out


def _neighbours_on(T: np.ndarray, vs: np.ndarray) -> list[np.ndarray]:
    E = np.concatenate([T[:, [0, 1]], T[:, [1, 2]], T[:, [2, 0]]])
    E = np.concatenate([E, E[:, ::-1]])
    o = np.argsort(E[:, 0], kind="stable")
    E = E[o]
    lo = np.searchsorted(E[:, 0], vs)
    hi = np.searchsorted(E[:, 0], vs, side="right")
    return [np.unique(E[a:b, 1]) for a, b in zip(lo, hi, strict=True)]


def _midpoint(uk: np.ndarray, n: int, e: np.ndarray) -> np.ndarray:
    """Ids of the midpoints of edges ``e`` (k, 2) after one subdivision of a mesh of ``n`` vertices whose
    sorted unique edges are ``uk``."""
    s = np.sort(e, axis=1)
    return n + np.searchsorted(uk[:, 0] * (n + 1) + uk[:, 1], s[:, 0] * (n + 1) + s[:, 1])


def subdivide_seams(T: np.ndarray, pairs: np.ndarray, fields: list[np.ndarray], label: np.ndarray,
                    levels: int) -> tuple[np.ndarray, list[np.ndarray], np.ndarray, np.ndarray]:
    """Midpoint subdivision that carries twin seam edges ``pairs`` (s, 2, 2) along: the two halves of twin
    edges are twins, their midpoints are one point. Returns (T, fields, label, pairs)."""
    P = np.asarray(pairs, dtype=np.int64).reshape(-1, 2, 2)
    for _ in range(levels):
        n = len(fields[0])
        E = np.sort(T[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
        uk = np.unique(E, axis=0)  # the same edge order as geometry.arap.subdivide
        out = subdivide(T, *fields, labels=label, levels=1)
        T, fields, label = out[0], list(out[1:-1]), out[-1]
        if len(P) == 0:
            continue
        m0, m1 = _midpoint(uk, n, P[:, 0]), _midpoint(uk, n, P[:, 1])
        P = np.concatenate([np.stack([np.stack([P[:, 0, 0], m0], 1), np.stack([P[:, 1, 0], m1], 1)], 1),
                            np.stack([np.stack([m0, P[:, 0, 1]], 1), np.stack([m1, P[:, 1, 1]], 1)], 1)])
    return T, fields, label, P


@dataclass(frozen=True, eq=False)
class SeamlessPreview:
    """The preview mesh and its measures (``metrics``, lengths over the target's bounding-box diagonal).

    ``distance_mean`` / ``distance_max``: from the target's points near a closed point to the nearest preview
    vertex; ``underlay_distance_mean`` / ``_max``: from the preview's underlay vertices (subdivided: the fabric
    between the stitches) to the closest point of the target; ``closed_point_distance_max``: stitched vertices
    to their closed points and ``seam_gap_max``: twin seam points apart — both held exactly by the solve
    (fixed vertices, merged twins), so anything above round-off is a fault; ARAP energy, sizes, seconds."""

    V: np.ndarray
    F: np.ndarray
    rest: np.ndarray
    energies: tuple[float, ...]
    metrics: dict[str, Any]


def seamless_preview(cut: Any, Y_open: np.ndarray, Y_closed: np.ndarray, mesh: Any, spacing: float,
                     levels: int = 1, iterations: int = 12, tol: float = 1e-4, height: float = 1.0,
                     side: float = 1.0, progress: Any = None) -> SeamlessPreview:
    """Seamless ARAP from the optimized fabric ``Y_open`` to the closed points ``Y_closed`` (Sec. 6)."""
    t0 = time.perf_counter()
    fm = fabric_mesh(cut, Y_open, Y_closed)
    n0 = len(fm.rest)
    hint = np.zeros(n0, dtype=bool)
    hint[fm.hints] = True
    fixed = np.zeros(n0, dtype=bool)
    fixed[fm.fixed] = True
    T, (rest, X, N, hint_f, fixed_f), label, P = subdivide_seams(
        fm.T, fm.pairs, [fm.rest, fm.X0, fm.normal, hint.astype(float), fixed.astype(float)], fm.label, levels)
    N = N / np.maximum(np.linalg.norm(N, axis=1, keepdims=True), 1e-300)
    h = height * spacing
    hints = np.flatnonzero(hint_f == 1.0)
    X = X.copy()
    X[hints] += side * h * N[hints]
    merge = np.concatenate([P[:, :, 0], P[:, :, 1]]) if len(P) else None
    arap = ARAP(rest, T, fixed=np.flatnonzero(fixed_f == 1.0), merge=merge, first_fixed=hints)
    cb = (lambda it, e: progress("preview", it, e)) if progress is not None else None
    V, rep = arap.solve(X, iterations=iterations, tol=tol, callback=cb)
    if not np.all(np.isfinite(V)):
        raise MeshError("the seamless preview produced non-finite positions (a degenerate fabric triangle); "
                        "raise field__lines or preview__subdivisions.")
    used = np.unique(T)
    diag = float(mesh.bbox_diagonal)
    d = cKDTree(V[used]).query(mesh.V[cKDTree(Y_closed).query(mesh.V)[0] <= spacing])[0]
    d = d if len(d) else np.zeros(1)
    fx = np.flatnonzero(fixed_f == 1.0)
    X_fixed = X[fx]
    under = np.unique(T[label == -1])  # the underlay of the preview: it should lie on the surface
    projector = SurfaceProjector(mesh.V, mesh.F)
    du = (np.linalg.norm(projector.project(V[under])[0] - V[under], axis=1)
          if len(under) else np.zeros(1))
    gap = float(np.max(np.linalg.norm(V[P[:, 0].ravel()] - V[P[:, 1].ravel()], axis=1))) if len(P) else 0.0
    split = np.zeros(n0, dtype=bool)
    split[[h.centre for h in cut.design.open.halves]] = True
    ctr = np.asarray(fm.hints, dtype=np.int64)
    band = seam_band(V, T, rest, np.unique(P.ravel()) if len(P) else np.zeros(0, np.int64), ctr, split[ctr],
                     N[ctr], projector, spacing, side)
    metrics = {
        "vertices": len(used), "faces": len(T), "subdivisions": levels,
        "distance_mean": float(d.mean() / diag), "distance_max": float(d.max() / diag),
        "closed_point_distance_max": float(np.max(np.linalg.norm(V[fx] - X_fixed, axis=1)) / diag)
        if len(fx) else 0.0,
        "underlay_distance_mean": float(du.mean() / diag), "underlay_distance_max": float(du.max() / diag),
        "seam_gap_max": gap / diag, "seam_pairs": len(P),
        "arap_energy": float(rep.energies[-1]) / max(arap.energy_scale(), 1e-300), "iterations": rep.iterations,
        **band, "seconds": round(time.perf_counter() - t0, 4),
    }
    for a in (V, T, rest):
        a.flags.writeable = False
    return SeamlessPreview(V=V, F=T, rest=rest, energies=tuple(rep.energies), metrics=metrics)
