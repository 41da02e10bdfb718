"""Independent check of a written smocking pattern, from ``pattern.json`` (and the target mesh) alone.

This script never imports smocknb: it reads the output folder of ``smocknb design`` (``pattern.json``,
``report.json`` for ``mm_per_unit`` and the tool's own claims, ``closed.obj`` and ``preview.obj`` when present)
and the target mesh with its own small OBJ / OFF / STL reader, and recomputes, with its own definitions
taken from the paper (Sec. 5.3.1, Eq. 2) and DESIGN.md §3:

- ``E_shape``: sum over the underlay edges (i, j) of ``(e_ij / |y_a - y_b| - 1)^2``, with ``e_ij`` the edge's
  fabric length and ``y_a``, ``y_b`` the closed points of the stitching lines of i and j (mm both);
  ``max_edge_error`` is the largest ``|e_ij / |y_a - y_b| - 1|``;
- ``surface_mm`` / ``surface_rel``: the largest distance of a closed point (divided by ``mm_per_unit``, no
  rotation, no translation) to the target surface, in mm and over the median closed edge length;
- ``coverage``: the fraction of the target surface (area-uniform random points) that the closed faces
  (underlay triangles and fanned pleat polygons over the closed points) cover: a point is covered when its
  closest point on them is not on their rim; every part of the surface counts once; ``area_ratio``
  (``area_ratio_underlay``) is the area of the closed underlay faces and pleat polygons (the underlay faces
  only) over the target's area;
- ``overlap_mm2`` / ``overlap_frac``: the fabric area covered by two underlay faces (exact triangle-triangle
  clipping) and its fraction of the underlay area; ``overlap_pairs``;
- ``line_crossings``: pairs of segments of two different stitching lines that cross;
  ``line_edge_crossings``: a stitching-line segment crossing an underlay edge (endpoints shared: no crossing);
- ``flipped``: underlay faces whose fabric orientation is the minority one; ``degenerate`` faces of no area;
  ``closed_folds``: adjacent closed faces (orientation taken from the fabric) whose normals point apart;
- ``seam_error``: the largest relative length difference of two fabric edges sewn together (Eq. 4a);
- consistency: indices in range, finite numbers, ``closed.faces`` equal to the underlay faces mapped to lines,
  ``closed.obj`` equal to ``closed.vertices``, no vertex of ``closed.obj`` / ``preview.obj`` in no face,
  recomputed ``E_shape`` equal to the reported one, ``converged`` in ``pattern.json`` equal to the report's.

A run passes when E_shape < 1e-4 (the paper's tolerance), the closed points lie on the surface (within 1 % of
the median closed edge), coverage >= 0.5, seams within 1 %, no overlap (fraction < 1e-6), no crossing, no flip, every
consistency check holds, and the tool's ``converged`` agrees with the recomputed verdict.

Run::

    .venv/bin/python bench/independent_check.py OUT_DIR --mesh MESH.obj [--json]
    .venv/bin/python bench/independent_check.py OUT_DIR OUT_DIR2 ... --mesh MESH.obj
    .venv/bin/python bench/independent_check.py OUT_DIR --mesh MESH.obj --design arrow --lines 300   # run, check

It prints one line per folder (``--json``: one JSON object per line) and exits 1 if any folder fails.
"""

from __future__ import annotations

import argparse
import json
import struct
import sys
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

TOL_E_SHAPE = 1e-4
TOL_SURFACE = 0.01  # closed point to surface, over the median closed edge
MIN_COVERAGE = 0.5
TOL_OVERLAP = 1e-6  # overlap area over the underlay area
TOL_SEAM = 0.01  # relative length difference of two fabric edges sewn together (Eq. 4a)


# ----------------------------------------------------------------------------------------------- mesh reading
def read_mesh(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """(V (n, 3) float64, F (m, 3) int64) of an OBJ, OFF, STL or PLY (ASCII or binary) file; polygons fanned."""
    p = Path(path)
    raw = p.read_bytes()
    suffix = p.suffix.lower()
    if suffix == ".stl":
        return _read_stl(raw)
    if suffix == ".ply":
        return _read_ply(raw)
    text = raw.decode("utf-8", errors="replace")
    if suffix == ".off":
        return _read_off(text)
    return _read_obj(text)


_PLY_TYPES = {"char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2", "int16": "i2",
              "ushort": "u2", "uint16": "u2", "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
              "float": "f4", "float32": "f4", "double": "f8", "float64": "f8"}


def _read_ply(raw: bytes) -> tuple[np.ndarray, np.ndarray]:
    """A PLY file (ascii, binary_little_endian or binary_big_endian): its vertices' x, y, z and its faces'
    index lists (fanned); other elements and properties are skipped."""
    end = raw.index(b"end_header") + len(b"end_header")
    end = raw.index(b"\n", end) + 1
    head = raw[:end].decode("ascii", errors="replace").splitlines()
    fmt = next(ln.split()[1] for ln in head if ln.startswith("format"))
    elements: list[tuple[str, int, list[list[str]]]] = []
    for ln in head:
        t = ln.split()
        if t and t[0] == "element":
            elements.append((t[1], int(t[2]), []))
        elif t and t[0] == "property":
            elements[-1][2].append(t[1:])
    body = raw[end:]
    V = F = None
    if fmt == "ascii":
        words = body.decode("ascii", errors="replace").split()
        k = 0
        for name, count, props in elements:
            rows = []
            for _ in range(count):
                row: list[float] = []
                for pr in props:
                    if pr[0] == "list":
                        n = int(words[k])
                        row.append(n)
                        row += [float(w) for w in words[k + 1:k + 1 + n]]
                        k += 1 + n
                    else:
                        row.append(float(words[k]))
                        k += 1
                rows.append(row)
            if name == "vertex":
                names = [pr[-1] for pr in props]
                V = np.asarray([[r[names.index(c)] for c in "xyz"] for r in rows], dtype=np.float64)
            elif name == "face":
                F = _fan([[int(i) for i in r[1:1 + int(r[0])]] for r in rows])
        assert V is not None and F is not None
        return V, F
    order = "<" if fmt == "binary_little_endian" else ">"
    pos = 0
    for name, count, props in elements:
        if all(pr[0] != "list" for pr in props):
            dt = np.dtype([(pr[1], order + _PLY_TYPES[pr[0]]) for pr in props])
            rec = np.frombuffer(body, dtype=dt, count=count, offset=pos)
            pos += dt.itemsize * count
            if name == "vertex":
                V = np.column_stack([rec[c].astype(np.float64) for c in "xyz"])
            continue
        polys = []  # a list property: read record by record
        for _ in range(count):
            poly: list[int] = []
            for pr in props:
                if pr[0] == "list":
                    ct, it = np.dtype(order + _PLY_TYPES[pr[1]]), np.dtype(order + _PLY_TYPES[pr[2]])
                    n = int(np.frombuffer(body, dtype=ct, count=1, offset=pos)[0])
                    pos += ct.itemsize
                    poly = np.frombuffer(body, dtype=it, count=n, offset=pos).astype(np.int64).tolist()
                    pos += it.itemsize * n
                else:
                    pos += np.dtype(_PLY_TYPES[pr[0]]).itemsize
            polys.append(poly)
        if name == "face":
            F = _fan(polys)
    if V is None or F is None:
        raise ValueError("the PLY file has no vertex or no face element")
    return V, F


def _fan(polys: list[list[int]]) -> np.ndarray:
    tris = [(f[0], f[k], f[k + 1]) for f in polys for k in range(1, len(f) - 1)]
    return np.asarray(tris, dtype=np.int64).reshape(-1, 3)


def _read_obj(text: str) -> tuple[np.ndarray, np.ndarray]:
    V: list[list[float]] = []
    polys: list[list[int]] = []
    for line in text.splitlines():
        parts = line.split()
        if not parts:
            continue
        if parts[0] == "v":
            V.append([float(x) for x in parts[1:4]])
        elif parts[0] == "f":
            idx = [int(t.split("/")[0]) for t in parts[1:]]
            polys.append([i - 1 if i > 0 else len(V) + i for i in idx])
    return np.asarray(V, dtype=np.float64).reshape(-1, 3), _fan(polys)


def _read_off(text: str) -> tuple[np.ndarray, np.ndarray]:
    toks = [ln.split("#")[0].split() for ln in text.splitlines()]
    toks = [t for t in toks if t]
    head = toks[0]
    if head[0].upper().endswith("OFF"):
        head = head[1:] or toks[1]
        body = toks[1:] if toks[0][1:] else toks[2:]
    else:
        body = toks[1:]
    nv, nf = int(head[0]), int(head[1])
    V = np.asarray([[float(x) for x in r[:3]] for r in body[:nv]], dtype=np.float64).reshape(-1, 3)
    polys = [[int(x) for x in r[1:1 + int(r[0])]] for r in body[nv:nv + nf]]
    return V, _fan(polys)


def _read_stl(raw: bytes) -> tuple[np.ndarray, np.ndarray]:
    if len(raw) >= 84:
        (n,) = struct.unpack("<I", raw[80:84])
        if 84 + 50 * n == len(raw):
            rec = np.frombuffer(raw, dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]),
                                count=n, offset=84)
            P = rec["v"].astype(np.float64).reshape(-1, 3)
            return P, np.arange(len(P), dtype=np.int64).reshape(-1, 3)
    pts = [[float(x) for x in ln.split()[1:4]] for ln in raw.decode("utf-8", errors="replace").splitlines()
           if ln.strip().startswith("vertex")]
    P = np.asarray(pts, dtype=np.float64).reshape(-1, 3)
    return P, np.arange(len(P) - len(P) % 3, dtype=np.int64).reshape(-1, 3)


# ------------------------------------------------------------------------------------------------- geometry
def _tri_area3(A: np.ndarray, B: np.ndarray, C: np.ndarray) -> np.ndarray:
    return 0.5 * np.linalg.norm(np.cross(B - A, C - A), axis=1)


def _cross2(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def closest_on_triangles(P: np.ndarray, A: np.ndarray, B: np.ndarray, C: np.ndarray) -> np.ndarray:
    """(k, 3) closest points to P (k, 3) on the triangles ABC (k, 3 each): the interior projection when it
    falls inside (barycentric test), else the nearest point of the three edges; degenerate triangles work."""
    n = np.cross(B - A, C - A)
    nn = np.einsum("ij,ij->i", n, n)
    with np.errstate(divide="ignore", invalid="ignore"):
        Q = P - (np.einsum("ij,ij->i", P - A, n) / nn)[:, None] * n
        u = np.einsum("ij,ij->i", np.cross(C - B, Q - B), n) / nn
        v = np.einsum("ij,ij->i", np.cross(A - C, Q - C), n) / nn
    inside = (nn > 0) & (u >= 0) & (v >= 0) & (u + v <= 1)
    best = np.where(inside[:, None], Q, np.nan)
    dist = np.where(inside, np.linalg.norm(P - Q, axis=1), np.inf)
    for S, T in ((A, B), (B, C), (C, A)):  # edges and corners
        st = T - S
        ll = np.einsum("ij,ij->i", st, st)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.clip(np.where(ll > 0, np.einsum("ij,ij->i", P - S, st) / ll, 0.0), 0.0, 1.0)
        R = S + t[:, None] * st
        dr = np.linalg.norm(P - R, axis=1)
        take = dr < dist
        best[take], dist[take] = R[take], dr[take]
    return best


def nearest_triangles(P: np.ndarray, V: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Distance (k,), nearest triangle (k,) and closest point (k, 3) of every point of P (k, 3) on the
    triangle mesh (V, F), exact: a triangle can be nearer than the nearest vertex only if its bounding sphere
    reaches within that vertex's distance (the largest triangles of an uneven mesh are tried for every point)."""
    k = len(P)
    dist, tri_of, Q = np.full(k, np.inf), np.zeros(k, dtype=np.int64), np.zeros((k, 3))
    if k == 0 or len(F) == 0:
        return dist, tri_of, Q
    dv, _ = cKDTree(V[np.unique(F)]).query(P)
    tri = V[F]
    cen = tri.mean(axis=1)
    rad = np.linalg.norm(tri - cen[:, None, :], axis=2).max(axis=1)
    order = np.argsort(rad)[::-1]
    nbig = min(len(order), 64)
    big = order[:nbig]
    pi, fj = np.meshgrid(np.arange(k), big, indexing="ij")
    chunks = [(pi.ravel(), fj.ravel())]
    if len(order) > nbig:
        cand = cKDTree(cen).query_ball_point(P, dv * (1 + 1e-9) + float(rad[order[nbig]]))
        cnt = np.fromiter((len(c) for c in cand), dtype=np.int64, count=k)
        chunks.append((np.repeat(np.arange(k), cnt),
                       np.fromiter((j for c in cand for j in c), dtype=np.int64, count=int(cnt.sum()))))
    step = 300_000
    for ai, bj in chunks:
        for s0 in range(0, len(ai), step):
            a, b = ai[s0:s0 + step], bj[s0:s0 + step]
            R = closest_on_triangles(P[a], tri[b, 0], tri[b, 1], tri[b, 2])
            d = np.linalg.norm(P[a] - R, axis=1)
            o = np.lexsort((d, a))
            a, b, d, R = a[o], b[o], d[o], R[o]
            first = np.r_[True, a[1:] != a[:-1]]
            a, b, d, R = a[first], b[first], d[first], R[first]
            better = d < dist[a]
            a, b, d, R = a[better], b[better], d[better], R[better]
            dist[a], tri_of[a], Q[a] = d, b, R
    return dist, tri_of, Q


def surface_distance(P: np.ndarray, V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """(k,) distance of every point of P (k, 3) to the triangle mesh (V, F)."""
    return nearest_triangles(P, V, F)[0]


def _clip(poly: np.ndarray, cnt: np.ndarray, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sutherland-Hodgman: clip convex polygons poly (k, M, 2) with cnt (k,) corners by the half-plane left of
    the directed line a->b (k, 2 each). Returns the clipped polygons (k, M, 2) and their corner counts."""
    k, M, _ = poly.shape
    idx = np.arange(M)
    nxt = np.where(idx[None, :] + 1 < cnt[:, None], idx[None, :] + 1, 0)
    P = poly
    Q = np.take_along_axis(poly, nxt[:, :, None].repeat(2, axis=2), axis=1)
    d = b - a
    sp = _cross2(d[:, None, :], P - a[:, None, :])
    sq = _cross2(d[:, None, :], Q - a[:, None, :])
    valid = idx[None, :] < cnt[:, None]
    inP, inQ = sp >= 0, sq >= 0
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(sp != sq, sp / (sp - sq), 0.0)
    X = P + t[:, :, None] * (Q - P)
    cand = np.stack([P, X], axis=2).reshape(k, 2 * M, 2)
    keep = np.stack([valid & inP, valid & (inP != inQ)], axis=2).reshape(k, 2 * M)
    order = np.argsort(~keep, axis=1, kind="stable")
    cand = np.take_along_axis(cand, order[:, :, None].repeat(2, axis=2), axis=1)[:, :M]
    n = np.minimum(keep.sum(axis=1), M)
    return cand, n


def _poly_area(poly: np.ndarray, cnt: np.ndarray) -> np.ndarray:
    M = poly.shape[1]
    idx = np.arange(M)
    nxt = np.where(idx[None, :] + 1 < cnt[:, None], idx[None, :] + 1, 0)
    Q = np.take_along_axis(poly, nxt[:, :, None].repeat(2, axis=2), axis=1)
    c = _cross2(poly, Q) * (idx[None, :] < cnt[:, None])
    return 0.5 * np.abs(c.sum(axis=1))


def pinched_loops(seq: list[int]) -> list[list[int]]:
    """Split a closed polygon over vertex ids, which may visit an id twice, into loops that visit each id once
    (consecutive repeats dropped); loops of fewer than three ids are dropped."""
    seq = [v for k, v in enumerate(seq) if v != seq[k - 1]] if len(seq) > 1 else list(seq)
    loops: list[list[int]] = []
    while True:
        seen: dict[int, int] = {}
        cut = None
        for k, v in enumerate(seq):
            if v in seen:
                cut = (seen[v], k)
                break
            seen[v] = k
        if cut is None:
            break
        i, j = cut
        loops.append(seq[i:j])
        seq = seq[:i] + seq[j:]
    loops.append(seq)
    return [lp for lp in loops if len(lp) >= 3]


def sampled_coverage(V: np.ndarray, F: np.ndarray, C: np.ndarray, CF: np.ndarray, samples: int = 10000,
                     seed: int = 0) -> float:
    """Fraction of the surface (V, F) that the closed faces (C, CF) cover: area-uniform random points of the
    surface, each covered when its closest point on the closed faces is not on their boundary (a point
    beyond the closed mesh's rim or in a hole of it projects onto a boundary edge). Curvature between the
    closed points does not matter, and a part of the surface under two closed faces counts once."""
    A = _tri_area3(V[F[:, 0]], V[F[:, 1]], V[F[:, 2]])
    if A.sum() <= 0 or len(CF) == 0:
        return 0.0
    rng = np.random.default_rng(seed)
    f = rng.choice(len(F), size=samples, p=A / A.sum())
    r1, r2 = rng.uniform(size=samples), rng.uniform(size=samples)
    a = np.sqrt(r1)
    P = (1 - a)[:, None] * V[F[f, 0]] + (a * (1 - r2))[:, None] * V[F[f, 1]] + (a * r2)[:, None] * V[F[f, 2]]
    CF = np.unique(np.sort(CF, axis=1), axis=0)  # a face given twice does not hide the rim
    _, t, Q = nearest_triangles(P, C, CF)
    he = np.sort(np.concatenate([CF[:, [0, 1]], CF[:, [1, 2]], CF[:, [2, 0]]]), axis=1)
    key = he[:, 0] * (len(C) + 1) + he[:, 1]
    uk, cnt = np.unique(key, return_counts=True)
    covered = np.ones(samples, dtype=bool)
    h = float(np.median(np.linalg.norm(C[he[:, 0]] - C[he[:, 1]], axis=1)))
    for e in ((0, 1), (1, 2), (2, 0)):
        i, j = np.sort(CF[t][:, list(e)], axis=1).T
        k = i * (len(C) + 1) + j
        on_rim = cnt[np.searchsorted(uk, k)] == 1
        S, T = C[i], C[j]
        st = T - S
        ll = np.maximum(np.einsum("ij,ij->i", st, st), 1e-300)
        u = np.clip(np.einsum("ij,ij->i", Q - S, st) / ll, 0.0, 1.0)
        near = np.linalg.norm(Q - (S + u[:, None] * st), axis=1) <= 1e-9 * h
        covered &= ~(on_rim & near)
    rim_vertex = np.zeros(len(C), dtype=bool)
    rim_vertex[he[np.isin(key, uk[cnt == 1])].ravel()] = True
    for c in range(3):  # a closest point at a rim vertex, reached through a face that touches the rim there only
        w = CF[t, c]
        covered &= ~(rim_vertex[w] & (np.linalg.norm(Q - C[w], axis=1) <= 1e-9 * h))
    return float(np.mean(covered))


def triangle_overlaps(Y: np.ndarray, T: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pairs (i, j), i < j, of the 2D triangles Y[T] whose interiors intersect, and their intersection areas."""
    if len(T) < 2:
        z = np.zeros(0, dtype=np.int64)
        return z, z, np.zeros(0)
    tri = Y[T]
    s = _cross2(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    tri = np.where((s < 0)[:, None, None], tri[:, ::-1], tri)  # all counter-clockwise
    cen = tri.mean(axis=1)
    rad = np.linalg.norm(tri - cen[:, None, :], axis=2).max(axis=1)
    pairs = cKDTree(cen).query_pairs(2 * float(rad.max()) * (1 + 1e-9), output_type="ndarray")
    if len(pairs) == 0:
        z = np.zeros(0, dtype=np.int64)
        return z, z, np.zeros(0)
    i, j = pairs[:, 0], pairs[:, 1]
    near = np.linalg.norm(cen[i] - cen[j], axis=1) <= (rad[i] + rad[j]) * (1 + 1e-9)
    i, j = i[near], j[near]
    M = 9
    poly = np.zeros((len(i), M, 2))
    poly[:, :3] = tri[i]
    cnt = np.full(len(i), 3)
    for e in range(3):
        poly, cnt = _clip(poly, cnt, tri[j, e], tri[j, (e + 1) % 3])
    area = np.where(cnt >= 3, _poly_area(poly, cnt), 0.0)
    return i, j, area


def segment_crossings(P: np.ndarray, S: np.ndarray, R: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Pairs (a, b) of 2D segments P[S[a]] and P[R[b]] (R None: S against itself, a < b) that cross properly:
    segments sharing an endpoint index never count, touching without crossing does not either."""
    other = S if R is None else R
    if len(S) == 0 or len(other) == 0:
        z = np.zeros(0, dtype=np.int64)
        return z, z
    mid_s = 0.5 * (P[S[:, 0]] + P[S[:, 1]])
    mid_o = 0.5 * (P[other[:, 0]] + P[other[:, 1]])
    hs = 0.5 * np.linalg.norm(P[S[:, 1]] - P[S[:, 0]], axis=1)
    ho = 0.5 * np.linalg.norm(P[other[:, 1]] - P[other[:, 0]], axis=1)
    reach = float(hs.max() + ho.max()) * (1 + 1e-9)
    if R is None:
        pr = cKDTree(mid_s).query_pairs(reach, output_type="ndarray")
        a, b = (pr[:, 0], pr[:, 1]) if len(pr) else (np.zeros(0, np.int64), np.zeros(0, np.int64))
    else:
        lists = cKDTree(mid_o).query_ball_point(mid_s, reach)
        cnt = np.fromiter((len(x) for x in lists), dtype=np.int64, count=len(S))
        a = np.repeat(np.arange(len(S)), cnt)
        b = np.fromiter((y for x in lists for y in x), dtype=np.int64, count=int(cnt.sum()))
    share = ((S[a, 0] == other[b, 0]) | (S[a, 0] == other[b, 1]) | (S[a, 1] == other[b, 0])
             | (S[a, 1] == other[b, 1]))
    a, b = a[~share], b[~share]
    p1, p2, q1, q2 = P[S[a, 0]], P[S[a, 1]], P[other[b, 0]], P[other[b, 1]]
    o1 = _cross2(p2 - p1, q1 - p1)
    o2 = _cross2(p2 - p1, q2 - p1)
    o3 = _cross2(q2 - q1, p1 - q1)
    o4 = _cross2(q2 - q1, p2 - q1)
    scale = np.maximum(np.linalg.norm(p2 - p1, axis=1) * np.linalg.norm(q2 - q1, axis=1), 1e-300)
    eps = 1e-12 * scale
    cross = (((o1 > eps) & (o2 < -eps)) | ((o1 < -eps) & (o2 > eps))) & \
            (((o3 > eps) & (o4 < -eps)) | ((o3 < -eps) & (o4 > eps)))
    return a[cross], b[cross]


def read_obj_counts(path: Path) -> tuple[np.ndarray, int]:
    """(V, number of vertices in no element) of an OBJ file written by the tool: faces ``f``, polyline
    elements ``l`` and point elements ``p`` reference their vertices."""
    text = path.read_text()
    V, F = _read_obj(text)
    used = np.zeros(len(V), dtype=bool)
    used[F.ravel()] = True
    for line in text.splitlines():
        if line.startswith(("l ", "p ")):
            idx = np.asarray([int(t.split("/")[0]) for t in line.split()[1:]], dtype=np.int64)
            used[np.where(idx > 0, idx - 1, len(V) + idx)] = True
    return V, int(np.sum(~used))


# ----------------------------------------------------------------------------------------------------- check
def check_folder(out: str | Path, mesh: str | Path | None) -> dict[str, Any]:
    """All the checks of the module docstring for one output folder; ``ok`` and ``problems`` summarise."""
    out = Path(out)
    data = json.loads((out / "pattern.json").read_text())
    rep_path = out / "report.json"
    report = json.loads(rep_path.read_text()) if rep_path.exists() else {}
    problems: list[str] = []
    res: dict[str, Any] = {"dir": str(out), "pattern": data.get("pattern")}
    if data.get("format") != "smocknb-smocking-pattern" or data.get("version") != 1 or data.get("units") != "mm":
        problems.append("header")
    fab, clo = data["fabric"], data["closed"]
    Y = np.asarray(fab["vertices"], dtype=np.float64).reshape(-1, 2)
    lines = [np.asarray(ln, dtype=np.int64) for ln in fab["stitching_lines"]]
    E = np.asarray(fab["underlay_edges"], dtype=np.int64).reshape(-1, 2)
    T = np.asarray(fab["underlay_faces"], dtype=np.int64).reshape(-1, 3)
    C = np.asarray(clo["vertices"], dtype=np.float64).reshape(-1, 3)
    CF = np.asarray(clo["faces"], dtype=np.int64).reshape(-1, 3)
    nV = len(Y)
    res.update(lines=len(lines), fabric_vertices=nV, underlay_edges=len(E), underlay_faces=len(T))
    if not (np.isfinite(Y).all() and np.isfinite(C).all()):
        problems.append("non-finite coordinates")
        res.update(ok=False, problems=problems)
        return res
    flat = np.concatenate(lines) if lines else np.zeros(0, dtype=np.int64)
    for name, arr in (("lines", flat), ("edges", E), ("faces", T)):
        if arr.size and (arr.min() < 0 or arr.max() >= nV):
            problems.append(f"{name} index out of range")
    if CF.size and (CF.min() < 0 or CF.max() >= len(C)):
        problems.append("closed.faces index out of range")
    if len(C) != len(lines):
        problems.append(f"closed.vertices {len(C)} != lines {len(lines)}")
    if problems:
        res.update(ok=False, problems=problems)
        return res
    line_of = np.full(nV, -1, dtype=np.int64)
    line_of[flat] = np.repeat(np.arange(len(lines)), [len(ln) for ln in lines])
    if len(np.unique(flat)) != len(flat):
        problems.append("a fabric vertex in two stitching lines")
    res["vertices_in_no_line"] = int(np.sum(line_of < 0))
    on_edge = np.zeros(nV, dtype=bool)
    on_edge[E.ravel()] = True
    res["vertices_on_no_edge"] = int(np.sum(~on_edge))
    if np.any(line_of[E] < 0) or np.any(line_of[T] < 0):
        problems.append("underlay edge/face on a vertex of no line")
        res.update(ok=False, problems=problems)
        return res

    # E_shape, Eq. (2)
    e = np.linalg.norm(Y[E[:, 0]] - Y[E[:, 1]], axis=1)
    t = np.linalg.norm(C[line_of[E[:, 0]]] - C[line_of[E[:, 1]]], axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = e / t - 1.0
    if not np.isfinite(rel).all():
        problems.append("underlay edge between lines with the same closed point")
        rel = np.where(np.isfinite(rel), rel, 1.0)
    res["E_shape"] = float(rel @ rel)
    res["max_edge_error"] = float(np.abs(rel).max()) if len(rel) else 0.0
    deg = np.bincount(line_of[E].ravel(), minlength=len(lines))
    res["lines_on_one_edge"] = int(np.sum(deg == 1))
    res["lines_on_no_edge"] = int(np.sum(deg == 0))

    # closed faces = underlay faces mapped to lines (as sets of sorted triples)
    mapped = np.sort(line_of[T], axis=1)
    if len(mapped) != len(CF) or not np.array_equal(np.unique(mapped, axis=0), np.unique(np.sort(CF, axis=1), axis=0)):
        problems.append("closed.faces differ from the underlay faces")

    # fabric orientation, degenerate faces, overlaps
    tri = Y[T]
    s = _cross2(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]) * 0.5
    med = float(np.median(np.abs(s))) if len(s) else 0.0
    degen = np.abs(s) <= 1e-9 * max(med, 1e-300)
    major = 1.0 if np.sum(s > 0) >= np.sum(s < 0) else -1.0
    res["flipped"] = int(np.sum((s * major < 0) & ~degen))
    res["degenerate"] = int(np.sum(degen))
    i, j, area = triangle_overlaps(Y, T)
    under = float(np.abs(s).sum())
    tiny = area <= 1e-9 * np.minimum(np.abs(s[i]), np.abs(s[j])) if len(area) else area > 0
    res["overlap_pairs"] = int(np.sum(~tiny))
    res["overlap_mm2"] = float(area[~tiny].sum()) if len(area) else 0.0
    res["overlap_frac"] = res["overlap_mm2"] / max(under, 1e-300)

    # crossings: stitching-line segments against each other and against underlay edges
    seg = [np.stack([ln[:-1], ln[1:]], axis=1) for ln in lines if len(ln) > 1]
    segs = np.concatenate(seg) if seg else np.zeros((0, 2), dtype=np.int64)
    sa, sb = segment_crossings(Y, segs)
    diff = line_of[segs[sa, 0]] != line_of[segs[sb, 0]]
    res["line_crossings"] = int(np.sum(diff))
    res["self_crossings"] = int(np.sum(~diff))
    ea, _ = segment_crossings(Y, segs, E)
    res["line_edge_crossings"] = len(ea)

    # closed folds: neighbouring closed faces, oriented as in the fabric, with opposite normals
    ct = line_of[T]
    ct = np.where((s * major < 0)[:, None], ct[:, ::-1], ct)
    N = np.cross(C[ct[:, 1]] - C[ct[:, 0]], C[ct[:, 2]] - C[ct[:, 0]])
    he = np.concatenate([ct[:, [0, 1]], ct[:, [1, 2]], ct[:, [2, 0]]])
    fid = np.tile(np.arange(len(ct)), 3)
    key = np.minimum(he[:, 0], he[:, 1]) * (len(C) + 1) + np.maximum(he[:, 0], he[:, 1])
    o = np.argsort(key, kind="stable")
    ks, fs = key[o], fid[o]
    same = np.nonzero(ks[1:] == ks[:-1])[0]
    fa, fb = fs[same], fs[same + 1]
    res["closed_folds"] = int(np.sum(np.einsum("ij,ij->i", N[fa], N[fb]) < 0))
    res["closed_area_mm2"] = float(_tri_area3(C[ct[:, 0]], C[ct[:, 1]], C[ct[:, 2]]).sum())

    # pleat polygons in 3D (vector area of the polygon over the closed points of its corners' lines)
    # a pleat closes to a polygon over the closed points of its corners' lines; where a line comes back the
    # polygon is pinched into loops. A loop that closes to a point, a segment or a shape folded onto itself
    # covers nothing (its vector area is far below its fan's area); the other loops (BRAID's open pleats) are
    # fanned into triangles for the coverage
    pleat_area = 0.0
    fans: list[list[int]] = []
    h2 = float(np.median(t)) ** 2 if len(t) else 1.0
    for f in fab.get("pleat_faces", []):
        for loop in pinched_loops([int(x) for x in line_of[np.asarray(f, dtype=np.int64)]]):
            q = C[loop]
            vec = 0.5 * float(np.linalg.norm(np.cross(q, np.roll(q, -1, axis=0)).sum(axis=0)))
            fan = np.asarray([[loop[0], loop[k], loop[k + 1]] for k in range(1, len(loop) - 1)], dtype=np.int64)
            fa = float(_tri_area3(C[fan[:, 0]], C[fan[:, 1]], C[fan[:, 2]]).sum())
            if vec > 1e-6 * h2 and vec >= 0.9 * fa:
                pleat_area += vec
                fans += fan.tolist()
    pleat_tris = np.asarray(fans, dtype=np.int64).reshape(-1, 3)

    # seams (Eq. 4a): a fabric edge i-j sewn to k-l must have its length
    S = np.asarray(fab.get("seams", []), dtype=np.int64).reshape(-1, 2, 2)
    res["seams"] = len(S)
    if len(S):
        la = np.linalg.norm(Y[S[:, 0, 0]] - Y[S[:, 0, 1]], axis=1)
        lb = np.linalg.norm(Y[S[:, 1, 0]] - Y[S[:, 1, 1]], axis=1)
        res["seam_error"] = float(np.max(np.abs(la - lb) / np.maximum(np.maximum(la, lb), 1e-300)))
        if res["seam_error"] > TOL_SEAM:
            problems.append(f"seam lengths differ by {res['seam_error']:.1%}")

    # the tool's claims
    s_mm = report.get("mm_per_unit")
    res["reported_E_shape"] = report.get("E_shape")
    rep_conv = report.get("converged")
    if "converged" in data and rep_conv is not None and bool(data["converged"]) != bool(rep_conv):
        problems.append("converged differs between pattern.json and report.json")
    claimed = data.get("converged", rep_conv)
    res["claimed_converged"] = claimed
    rep_e = report.get("E_shape")
    if rep_e is not None and abs(rep_e - res["E_shape"]) > 1e-6 * max(1.0, res["E_shape"]) + 1e-3 * res["E_shape"]:
        problems.append(f"E_shape reported {rep_e:.3g} != recomputed {res['E_shape']:.3g}")
    for key_r in ("overlap_area_mm2", "stitch_crossings", "flipped_underlay_triangles"):
        if key_r in report:
            res["reported_" + key_r] = report[key_r]

    # the mesh: closed points on the surface, coverage
    if mesh is not None and s_mm:
        V, F = read_mesh(mesh)
        F = F[np.isfinite(V[F]).all(axis=(1, 2))]
        d = surface_distance(C / s_mm, V, F) * s_mm
        medc = float(np.median(t)) if len(t) else 1.0
        res["surface_mm"] = float(d.max()) if len(d) else 0.0
        res["surface_rel"] = res["surface_mm"] / max(medc, 1e-300)
        surf = float(_tri_area3(V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]).sum()) * s_mm * s_mm
        res["area_ratio_underlay"] = res["closed_area_mm2"] / surf
        res["area_ratio"] = (res["closed_area_mm2"] + pleat_area) / surf
        res["coverage"] = sampled_coverage(V * s_mm, F, C, np.concatenate([ct, pleat_tris]))
        res["reported_coverage"] = report.get("coverage")
        if res["surface_rel"] > TOL_SURFACE:
            problems.append(f"closed points off the surface by {res['surface_rel']:.2%} of an edge")
        if res["coverage"] < MIN_COVERAGE:
            problems.append(f"coverage {res['coverage']:.2f}")
    elif mesh is not None:
        problems.append("no mm_per_unit in report.json")

    # written meshes
    co = out / "closed.obj"
    if co.exists():
        Vc, loose = read_obj_counts(co)
        res["closed_obj_loose"] = loose
        if Vc.shape != C.shape or not np.allclose(Vc, C, rtol=1e-5, atol=1e-6 * max(1.0, float(np.abs(C).max()))):
            problems.append("closed.obj differs from closed.vertices")
        if loose:
            problems.append(f"closed.obj: {loose} vertices in no element")
    po = out / "preview.obj"
    if po.exists():
        _, loose = read_obj_counts(po)
        res["preview_obj_loose"] = loose
        if loose:
            problems.append(f"preview.obj: {loose} vertices in no element")

    verdict = res["E_shape"] < TOL_E_SHAPE and res["overlap_frac"] < TOL_OVERLAP and res["line_crossings"] == 0 \
        and res["line_edge_crossings"] == 0 and res["flipped"] == 0 and res["degenerate"] == 0
    res["verdict_converged"] = bool(verdict)
    if res["E_shape"] >= TOL_E_SHAPE:
        problems.append(f"E_shape {res['E_shape']:.2e}")
    if res["overlap_frac"] >= TOL_OVERLAP:
        problems.append(f"overlap {res['overlap_frac']:.2%} ({res['overlap_pairs']} pairs)")
    if res["line_crossings"]:
        problems.append(f"{res['line_crossings']} line crossings")
    if res["line_edge_crossings"]:
        problems.append(f"{res['line_edge_crossings']} line-edge crossings")
    if res["flipped"] or res["degenerate"]:
        problems.append(f"{res['flipped']} flipped / {res['degenerate']} degenerate faces")
    if claimed is not None and bool(claimed) != verdict:
        problems.append(f"tool says converged={claimed}, check says {verdict}")
    res["problems"] = problems
    res["ok"] = not problems
    return res


def summary_line(r: dict[str, Any]) -> str:
    """One line per folder: verdict, the main figures and the problems found."""
    if "E_shape" not in r:
        return f"{'FAIL':4s} {r['dir']}: {'; '.join(r['problems'])}"
    cov = r.get("coverage")
    surf = r.get("surface_rel")
    return (f"{'ok' if r['ok'] else 'FAIL':4s} {r['dir']}: {r.get('pattern')} lines {r['lines']} "
            f"E_shape {r['E_shape']:.2e} (max edge {r['max_edge_error']:.1e}) "
            f"surface {'-' if surf is None else f'{surf:.1e}'} coverage {'-' if cov is None else f'{cov:.2f}'} "
            f"overlap {r['overlap_frac']:.1e} crossings {r['line_crossings']}/{r['line_edge_crossings']} "
            f"flipped {r['flipped']} folds {r['closed_folds']}"
            + (f" | {'; '.join(r['problems'])}" if r["problems"] else ""))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dirs", nargs="+", help="output folders of `smocknb design`")
    ap.add_argument("--mesh", help="the target mesh the folders were designed for (OBJ / OFF / STL)")
    ap.add_argument("--json", action="store_true", help="one JSON object per folder")
    ap.add_argument("--design", metavar="PATTERN",
                    help="first run `python -m smocknb design MESH --pattern PATTERN --lines N --out DIR "
                         "--no-preview` (a child process) into the one folder given, then check it")
    ap.add_argument("--lines", type=int, default=300, help="with --design: about how many stitching lines")
    a = ap.parse_args(argv)
    if a.design:
        import subprocess

        if not a.mesh or len(a.dirs) != 1:
            ap.error("--design needs --mesh and exactly one output folder")
        p = subprocess.run([sys.executable, "-m", "smocknb", "design", a.mesh, "--pattern", a.design, "--lines",
                            str(a.lines), "--out", a.dirs[0], "--no-preview", "--force"], capture_output=True,
                           text=True)
        print((p.stdout + p.stderr).strip())
        if p.returncode not in (0, 3):  # 3: written with converged=false, still checked
            return 1
    bad = 0
    for d in a.dirs:
        if not (Path(d) / "pattern.json").is_file():
            print(f"independent_check: {d} has no pattern.json: give an output folder of `smocknb design`",
                  file=sys.stderr)
            bad += 1
            continue
        r = check_folder(d, a.mesh)
        bad += not r["ok"]
        print(json.dumps(r, default=float) if a.json else summary_line(r))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
