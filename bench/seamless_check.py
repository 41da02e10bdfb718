"""Check a seamless (RESCH) design from its files alone, the way an outside reviewer would.

Reads ``DIR/pattern.json`` (DESIGN.md §3 with the seamless keys), ``DIR/report.json`` (``mm_per_unit`` only)
and the target mesh file, and recomputes everything itself with numpy; it never imports smocknb::

    python bench/seamless_check.py DIR MESH [--json]
    python bench/seamless_check.py --self-test SCRATCH_DIR   # a synthetic design and spoilt copies of it

Checks (each prints a row; ``FAIL`` rows make the exit status 1):

- ``schema``: format, version, units, index ranges, every fabric vertex in exactly one stitching line,
  one closed point per stitching line, ``closed.faces`` the underlay faces over stitching-line ids, ``pieces``
  per vertex, seam chains, singularities, ``unsmocked``.
- ``E_shape`` (Eq. 2): the sum over underlay edges (i, j) of (|y_i - y_j| / |c_a - c_b| - 1)², with c the
  closed points of the lines of i and j; below 1e-4 (the paper's figure for all its experiments).
- ``seams`` (Eq. 4a): every seam pair i-j / k-l of equal fabric length within 1 %, every seam chain's two
  sides within 1 %, and the sewn ends i~k, j~l on one closed point each.
- ``surface``: every closed point, divided by ``mm_per_unit``, on the mesh (largest distance within 1 % of
  the median closed underlay edge); the closed points' frame is the mesh's (no rotation or translation).
- ``coverage``: closed underlay area over the surface's area (a RESCH pleat closes to a point), against
  report.json's ``coverage`` (within 1 %).
- ``closed topology``: the closed underlay faces as a surface over the distinct closed points: its boundary
  edges, non-manifold edges and Euler characteristic against the mesh's (a closed mesh with nothing left open
  must give a closed surface of the same χ); the singularity indices sum to χ there.
- ``overlap``: pairs of underlay triangles of one piece whose interiors overlap in the fabric; ``across``:
  underlay faces with corners on different pieces.
- ``flipped``: underlay triangles whose orientation is the minority one of their piece, or of zero area.
- ``crossings``: segments of two different stitching lines of one piece that cross, or a segment that crosses an
  underlay edge of another line; the segments as the file writes them: straight between consecutive points of a
  line (the drawings' and the tightened thread's path), except RESCH-4's (``symmetry`` 4), whose straight
  segments are the sides of their square pleats through the neighbouring lines' corners: those run along the
  pleat face where the face's boundary joins the two points through other lines' points only; a crossing closer
  than 2 % of a segment to its ends is a touch.
- ``3D files``: ``closed.obj`` holds ``closed.vertices``, ``preview.obj`` sits in the mesh's frame at the same
  scale, and neither has a vertex that no face, polyline or point element references.
- ``converged``: the file's flag against the checks above.
"""
from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np

TOL_E = 1e-4
TOL_SEAM = 0.01
TOL_SURF = 0.01


# --------------------------------------------------------------------------------------------- mesh files
def read_mesh(path: str) -> tuple[np.ndarray, np.ndarray]:
    """(V, F) of an OBJ, OFF or STL (ASCII or binary) file, polygons fanned, vertices welded on exact coordinates."""
    ext = os.path.splitext(path)[1].lower()
    if ext == ".obj":
        V, F = [], []
        for ln in open(path, errors="replace"):
            p = ln.split()
            if not p:
                continue
            if p[0] == "v":
                V.append([float(x) for x in p[1:4]])
            elif p[0] == "f":
                idx = [int(t.split("/")[0]) for t in p[1:]]
                idx = [i - 1 if i > 0 else len(V) + i for i in idx]
                F += [[idx[0], idx[k], idx[k + 1]] for k in range(1, len(idx) - 1)]
        V, F = np.array(V, float), np.array(F, np.int64)
    elif ext == ".off":
        tok = open(path).read().split()
        assert tok[0].upper().endswith("OFF")
        nv, nf = int(tok[1]), int(tok[2])
        V = np.array(tok[4:4 + 3 * nv], float).reshape(nv, 3)
        F_, k = [], 4 + 3 * nv
        for _ in range(nf):
            m = int(tok[k])
            idx = [int(t) for t in tok[k + 1:k + 1 + m]]
            F_ += [[idx[0], idx[j], idx[j + 1]] for j in range(1, m - 1)]
            k += 1 + m
        F = np.array(F_, np.int64)
    elif ext == ".stl":
        raw = open(path, "rb").read()
        n = int.from_bytes(raw[80:84], "little") if len(raw) >= 84 else -1
        if len(raw) == 84 + 50 * n:  # binary, whatever its header says
            rec = np.frombuffer(raw, dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]),
                                count=n, offset=84)
            V = rec["v"].reshape(-1, 3).astype(float)
        else:
            V = np.array([ln.split()[1:4] for ln in raw.decode(errors="replace").splitlines()
                          if ln.strip().startswith("vertex")], float)
        F = np.arange(len(V)).reshape(-1, 3)
    else:
        raise SystemExit(f"seamless_check: cannot read {path!r} (OBJ, OFF or STL)")
    U, inv = np.unique(V, axis=0, return_inverse=True)
    F = inv.reshape(-1)[F]
    F = F[(F[:, 0] != F[:, 1]) & (F[:, 1] != F[:, 2]) & (F[:, 2] != F[:, 0])]
    used = np.unique(F)
    remap = np.full(len(U), -1)
    remap[used] = np.arange(len(used))
    return U[used], remap[F]


def topology(F: np.ndarray, nv: int | None = None) -> dict:
    """Boundary / non-manifold edge counts and Euler characteristic of a triangle list."""
    E = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
    _, cnt = np.unique(E, axis=0, return_counts=True)
    V = len(np.unique(F)) if nv is None else nv
    return {"V": V, "E": len(cnt), "F": len(F), "chi": V - len(cnt) + len(F),
            "boundary_edges": int(np.sum(cnt == 1)), "nonmanifold_edges": int(np.sum(cnt > 2))}


def point_triangle_distance(P: np.ndarray, V: np.ndarray, F: np.ndarray, chunk: int = 64) -> np.ndarray:
    """Distance of every point of P (n, 3) to the triangle mesh (V, F) (closest point, Ericson's regions)."""
    A, B, C = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    AB, AC = B - A, C - A
    out = np.empty(len(P))
    for s in range(0, len(P), chunk):
        p = P[s:s + chunk, None, :]
        AP = p - A
        d1, d2 = np.einsum("ijk,jk->ij", AP, AB), np.einsum("ijk,jk->ij", AP, AC)
        BP = p - B
        d3, d4 = np.einsum("ijk,jk->ij", BP, AB), np.einsum("ijk,jk->ij", BP, AC)
        CP = p - C
        d5, d6 = np.einsum("ijk,jk->ij", CP, AB), np.einsum("ijk,jk->ij", CP, AC)
        va, vb, vc = d3 * d6 - d5 * d4, d5 * d2 - d1 * d6, d1 * d4 - d3 * d2
        den = np.where(np.abs(va + vb + vc) > 0, va + vb + vc, 1.0)
        v, w = vb / den, vc / den  # interior
        # edges
        with np.errstate(divide="ignore", invalid="ignore"):
            t_ab = np.clip(d1 / np.where(d1 - d3 != 0, d1 - d3, 1), 0, 1)
            t_ac = np.clip(d2 / np.where(d2 - d6 != 0, d2 - d6, 1), 0, 1)
            t_bc = np.clip((d4 - d3) / np.where((d4 - d3) + (d5 - d6) != 0, (d4 - d3) + (d5 - d6), 1), 0, 1)
        cand = [A + v[..., None] * AB + w[..., None] * AC]
        inside = (va >= 0) & (vb >= 0) & (vc >= 0)
        cand.append(A + t_ab[..., None] * AB)
        cand.append(A + t_ac[..., None] * AC)
        cand.append(B + t_bc[..., None] * (C - B))
        dd = [np.linalg.norm(p - q, axis=2) for q in cand]
        dd[0] = np.where(inside, dd[0], np.inf)
        out[s:s + chunk] = np.min(np.minimum.reduce(dd), axis=1)
    return out


# --------------------------------------------------------------------------------------------- 2D tests
def box_pairs(lo: np.ndarray, hi: np.ndarray, chunk: int = 512) -> np.ndarray:
    """Pairs (i < j) of axis-aligned boxes that overlap."""
    out = []
    for s in range(0, len(lo), chunk):
        a = np.arange(s, min(s + chunk, len(lo)))
        ov = np.all((lo[a, None] <= hi[None]) & (lo[None] <= hi[a, None]), axis=2)
        i, j = np.nonzero(ov)
        i = a[i]
        keep = i < j
        out.append(np.stack([i[keep], j[keep]], 1))
    return np.concatenate(out) if out else np.zeros((0, 2), np.int64)


def triangles_overlap(T1: np.ndarray, T2: np.ndarray, eps: float) -> np.ndarray:
    """Per pair of 2D triangles (m, 3, 2): do their interiors overlap (separating axes, edges' normals)?"""
    sep = np.zeros(len(T1), bool)
    for T in (T1, T2):
        for k in range(3):
            e = T[:, (k + 1) % 3] - T[:, k]
            n = np.stack([-e[:, 1], e[:, 0]], 1)
            n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
            p1 = np.einsum("mij,mj->mi", T1, n)
            p2 = np.einsum("mij,mj->mi", T2, n)
            sep |= (p1.max(1) <= p2.min(1) + eps) | (p2.max(1) <= p1.min(1) + eps)
    return ~sep


def segments_cross(P: np.ndarray, Q: np.ndarray, R: np.ndarray, S: np.ndarray, margin: float = 0.02) -> np.ndarray:
    """Crossings of segments P-Q and R-S (per row) that cut both segments at least ``margin`` of their length away
    from their ends: a point of one line lying on the other's segment (RESCH-4's lines run along the sides of
    their square pleats, through the neighbouring lines' corners) is a touch, not a crossing."""
    d1, d2, w = Q - P, S - R, R - P
    den = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
    ok = np.abs(den) > 1e-12 * np.linalg.norm(d1, axis=1) * np.linalg.norm(d2, axis=1)
    den = np.where(ok, den, 1.0)
    t = (w[:, 0] * d2[:, 1] - w[:, 1] * d2[:, 0]) / den
    u = (w[:, 0] * d1[:, 1] - w[:, 1] * d1[:, 0]) / den
    return ok & (t > margin) & (t < 1 - margin) & (u > margin) & (u < 1 - margin)


def routed_segments(lines: list[np.ndarray], pleats: list[np.ndarray], line_of: np.ndarray) -> np.ndarray:
    """(s, 3) segments (a, b, line) of the stitching lines. A RESCH line joins corners of its own pleat face; the
    thread between two consecutive points a, b of a line runs along that face's boundary when the arc from a to
    b there passes through points of other lines only (or none): the arc's edges are then the segments,
    otherwise the straight segment a-b."""
    arcs: dict[tuple[int, int], list[int]] = {}
    for f in pleats:
        m = len(f)
        for s in range(m):
            ls = line_of[f[s]]
            if ls < 0:
                continue
            for step in (1, -1):
                path = [int(f[s])]
                k = s
                for _ in range(m - 1):
                    k = (k + step) % m
                    path.append(int(f[k]))
                    if line_of[f[k]] == ls:
                        key = (int(f[s]), int(f[k]))
                        if key not in arcs or len(path) < len(arcs[key]):
                            arcs[key] = list(path)
                        break
    out = []
    for i, ln in enumerate(lines):
        for a, b in zip(ln[:-1], ln[1:], strict=True):
            path = arcs.get((int(a), int(b)))
            if path is None:
                out.append((a, b, i))
            else:
                out += [(p, q, i) for p, q in zip(path[:-1], path[1:], strict=True)]
    return np.array(out, np.int64).reshape(-1, 3)


# --------------------------------------------------------------------------------------------- the check

def unreferenced(path: str, n: int) -> int:
    """Vertices of the OBJ file ``path`` (``n`` of them) that no face, polyline or point element references."""
    used = np.zeros(n, dtype=bool)
    for ln in open(path):
        if ln.startswith(("f ", "l ", "p ")):
            idx = np.array([int(t.split("/")[0]) for t in ln.split()[1:]], dtype=np.int64)
            idx = np.where(idx > 0, idx - 1, n + idx)
            used[idx[(idx >= 0) & (idx < n)]] = True
    return int(np.count_nonzero(~used))

def check(dirname: str, mesh: str | None) -> list[tuple[str, bool | None, str]]:
    rows: list[tuple[str, bool | None, str]] = []
    data = json.load(open(os.path.join(dirname, "pattern.json")))
    rp = os.path.join(dirname, "report.json")
    report = json.load(open(rp)) if os.path.exists(rp) else {}
    fab, closed = data["fabric"], data["closed"]

    # schema
    bad = []
    if data.get("format") != "smocknb-smocking-pattern" or data.get("version") != 1 or data.get("units") != "mm":
        bad.append("format/version/units")
    Y = np.asarray(fab["vertices"], float).reshape(-1, 2)
    lines = [np.asarray(ln, np.int64) for ln in fab["stitching_lines"]]
    C = np.asarray(closed["vertices"], float).reshape(-1, 3)
    E = np.asarray(fab["underlay_edges"], np.int64).reshape(-1, 2)
    T = np.asarray(fab["underlay_faces"], np.int64).reshape(-1, 3)
    S = np.asarray(fab.get("seams", []), np.int64).reshape(-1, 2, 2)
    pleats = [np.asarray(f, np.int64) for f in fab.get("pleat_faces", [])]
    nY = len(Y)
    line_of = np.full(nY, -1)
    count = np.zeros(nY, int)
    for k, ln in enumerate(lines):
        if len(ln) == 0 or ln.min() < 0 or ln.max() >= nY:
            bad.append(f"line {k} out of range")
            continue
        line_of[ln] = k
        np.add.at(count, ln, 1)
    # a vertex in no line must be a pleat point of the cut (a half pleat's centre): on a pleat face and a seam,
    # never on an underlay edge or face
    free = count == 0
    in_pleat = np.zeros(nY, bool)
    for f in pleats:
        in_pleat[f[(f >= 0) & (f < nY)]] = True
    in_seam = np.zeros(nY, bool)
    in_seam[S[(S >= 0) & (S < nY)]] = True
    in_under = np.zeros(nY, bool)
    in_under[E[(E >= 0) & (E < nY)]] = True
    in_under[T[(T >= 0) & (T < nY)]] = True
    if np.any(count > 1):
        bad.append(f"{int(np.sum(count > 1))} fabric vertices in several stitching lines")
    if np.any(free & (in_under | ~in_pleat)):
        bad.append(f"{int(np.sum(free & (in_under | ~in_pleat)))} fabric vertices in no stitching line "
                   "and not only on pleat faces")
    if len(C) != len(lines):
        bad.append(f"{len(C)} closed points for {len(lines)} stitching lines")
    for name, arr in (("underlay_edges", E), ("underlay_faces", T), ("seams", S)):
        if arr.size and (arr.min() < 0 or arr.max() >= nY):
            bad.append(f"{name} out of range")
    if any(len(f) and (f.min() < 0 or f.max() >= nY) for f in pleats):
        bad.append("pleat_faces out of range")
    Fc = np.asarray(closed.get("faces", []), np.int64).reshape(-1, 3)
    if Fc.size and (Fc.min() < 0 or Fc.max() >= len(C)):
        bad.append("closed.faces out of range")
    elif T.size and (line_of[T] >= 0).all():  # closed.faces: the underlay faces over stitching-line ids
        mapped = np.unique(np.sort(line_of[T], axis=1), axis=0)
        if len(Fc) != len(T) or not np.array_equal(mapped, np.unique(np.sort(Fc, axis=1), axis=0)):
            bad.append("closed.faces are not the underlay faces over stitching lines")
    if "pieces" not in fab:
        bad.append("fabric.pieces missing (not a seamless design)")
        pieces = np.zeros(nY, np.int64)
    else:
        pieces = np.asarray(fab["pieces"], np.int64)
        if len(pieces) != nY:
            bad.append(f"{len(pieces)} piece labels for {nY} vertices")
            pieces = np.zeros(nY, np.int64)
    chains = fab.get("seam_chains", [])
    for c, ch in enumerate(chains):
        e = np.asarray(ch.get("edges", []), np.int64)
        if e.size and (e.min() < 0 or e.max() >= len(S)):
            bad.append(f"seam chain {c} edges out of range")
        tw = ch.get("twin")
        if not isinstance(tw, int) or not 0 <= tw < len(chains) or chains[tw].get("twin") != c:
            bad.append(f"seam chain {c}: twin {tw} does not point back")
    unsm = np.asarray(data.get("unsmocked", []), np.int64)
    if unsm.size and (unsm.min() < 0 or unsm.max() >= len(lines)):
        bad.append("unsmocked out of range")
    sing = closed.get("singularities", []) + closed.get("singular_faces", [])
    for s in closed.get("singularities", []):
        if not 0 <= s["line"] < len(lines):
            bad.append("singularity line out of range")
    summary = (f"{nY} fabric vertices ({int(free.sum())} only on pleats), {len(lines)} lines, {len(T)} underlay "
               f"faces, {len(S)} seam pairs, {len(chains)} chains, {len(np.unique(pieces))} pieces, "
               f"{len(sing)} singularities")
    rows.append(("schema", not bad, "; ".join(bad) or summary))
    if bad:
        return [(n, None if r is None else bool(r), m) for n, r, m in rows]
    if "converged" not in data:
        rows.append(("converged key", False, "pattern.json has no top-level 'converged'"))

    # E_shape (Eq. 2)
    e = np.linalg.norm(Y[E[:, 1]] - Y[E[:, 0]], axis=1)
    t = np.linalg.norm(C[line_of[E[:, 1]]] - C[line_of[E[:, 0]]], axis=1)
    degenerate = int(np.sum(t <= 1e-9 * max(np.median(t), 1e-300)))
    rel = e / np.maximum(t, 1e-300) - 1
    E_shape = float(rel @ rel)
    rows.append(("E_shape", E_shape < TOL_E, f"{E_shape:.3e} (report {report.get('E_shape', float('nan')):.3e}); "
                 f"largest edge error {np.abs(rel).max():.2%}; {degenerate} edges of zero closed length"))
    h = float(np.median(t))

    # seams (Eq. 4a)
    if len(S):
        la = np.linalg.norm(Y[S[:, 0, 1]] - Y[S[:, 0, 0]], axis=1)
        lb = np.linalg.norm(Y[S[:, 1, 1]] - Y[S[:, 1, 0]], axis=1)
        pair = np.abs(la - lb) / np.maximum(np.maximum(la, lb), 1e-300)
        worst_chain = 0.0
        for ch in chains:
            ce = np.asarray(ch["edges"], np.int64)
            if len(ce):
                A_, B_ = la[ce].sum(), lb[ce].sum()
                worst_chain = max(worst_chain, abs(A_ - B_) / max(A_, B_, 1e-300))
        gaps = []
        for end in (0, 1):
            a_, b_ = line_of[S[:, 0, end]], line_of[S[:, 1, end]]
            both = (a_ >= 0) & (b_ >= 0)
            half = int(np.sum((a_ >= 0) != (b_ >= 0)))
            if half:
                bad.append(f"{half} seam ends sew a stitching-line point to a free pleat point")
            gaps.append(np.where(both, np.linalg.norm(C[a_] - C[b_], axis=1), 0.0))
        gap = np.maximum(*gaps)
        zero = int(np.sum(np.maximum(la, lb) < 1e-3 * h))
        ok = pair.max() <= TOL_SEAM and worst_chain <= TOL_SEAM and gap.max() <= 1e-3 * h and not bad
        rows.append(("seams", ok, f"pair mismatch max {pair.max():.2%} (p90 {np.quantile(pair, .9):.2%}), chain "
                     f"{worst_chain:.2%}, sewn ends apart in 3D max {gap.max() / h:.1e} h; {zero} pairs of ~0 length"
                     + "".join("; " + b for b in bad)))
    else:
        rows.append(("seams", None, "no seams"))

    # the mesh
    mpu = report.get("mm_per_unit")
    V = F = None
    if mesh and os.path.exists(mesh):
        V, F = read_mesh(mesh)
    if V is not None and mpu:
        Cu = C / mpu
        lo, hi = V.min(0), V.max(0)
        diag = float(np.linalg.norm(hi - lo))
        out_box = float(np.max(np.maximum(lo - Cu, Cu - hi).clip(0)) / diag)
        d = point_triangle_distance(Cu, V, F) * mpu
        rows.append(("surface", d.max() <= TOL_SURF * h and out_box < 1e-3,
                     f"closed points to the mesh: max {d.max() / h:.2e} h, mean {d.mean() / h:.2e} h "
                     f"(h = median closed edge {h:.2f} mm); outside the mesh's box by {out_box:.1e} diag"))
        tri = V[F]
        surf = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1).sum() * mpu ** 2
        P = C[line_of[T]]
        under = 0.5 * np.linalg.norm(np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]), axis=1).sum()
        pl = 0.0
        for f in pleats:  # corners on stitching lines only (a half pleat's centre has no closed point)
            Q = C[line_of[f[line_of[f] >= 0]]]
            pl += 0.5 * float(np.linalg.norm(np.cross(Q, np.roll(Q, -1, 0)).sum(0))) if len(Q) > 2 else 0.0
        cov = under / surf  # a RESCH pleat closes to a point: the underlay faces are all that covers the surface
        rc = report.get("coverage")
        rows.append(("coverage", None if rc is None else bool(abs(cov - rc) < 0.01),
                     f"{cov:.1%} of the surface's area (closed pleat polygons' vector area {pl / surf:.1%}); "
                     f"report.json {rc if rc is None else f'{rc:.1%}'}"))
        mt = topology(F, len(V))
        opened = bool(unsm.size) or bool(data.get("open_regions"))
        mesh_closed = mt["boundary_edges"] == 0
    else:
        rows.append(("surface", None, "no mesh file or no mm_per_unit: surface checks skipped"))
        mt, opened, mesh_closed = None, bool(unsm.size), False

    # the 3D files: closed.obj is closed.vertices; preview.obj in the mesh's frame at the same scale; neither has
    # a vertex that no element (face, polyline or point) references (DESIGN.md §3)
    msgs, fok = [], True
    cobj = os.path.join(dirname, "closed.obj")
    if os.path.exists(cobj):
        Vo = np.array([ln.split()[1:4] for ln in open(cobj) if ln.startswith("v ")], float).reshape(-1, 3)
        same = Vo.shape == C.shape and bool(np.allclose(Vo, C, atol=1e-5 * h))
        loose = unreferenced(cobj, len(Vo))
        fok &= same and loose == 0
        msgs.append(f"closed.obj {'=' if same else '!='} closed.vertices ({len(Vo)} vertices, {loose} in no element)")
    pobj = os.path.join(dirname, "preview.obj")
    if os.path.exists(pobj) and V is not None and mpu:
        Vp = np.array([ln.split()[1:4] for ln in open(pobj) if ln.startswith("v ")], float).reshape(-1, 3) / mpu
        loose = unreferenced(pobj, len(Vp))
        fok &= loose == 0
        msgs.append(f"preview.obj: {loose} vertices in no element")
        diag = float(np.linalg.norm(V.max(0) - V.min(0)))
        off = float(np.abs(Vp.mean(0) - C.mean(0) / mpu).max() / diag)
        fok &= off < 0.05
        msgs.append(f"preview.obj centre {off:.1e} diag from the closed points' centre")
    rows.append(("3D files", fok if msgs else None, "; ".join(msgs) or "no closed.obj / preview.obj"))

    # closed topology: closed points merged by position
    key = np.round(C / (1e-6 * max(h, 1e-300))).astype(np.int64)
    _, cid = np.unique(key, axis=0, return_inverse=True)
    cid = cid.reshape(-1)
    ct = cid[line_of[T]]
    ct = ct[(ct[:, 0] != ct[:, 1]) & (ct[:, 1] != ct[:, 2]) & (ct[:, 2] != ct[:, 0])]
    top = topology(ct)
    dup = len(ct) - len(np.unique(np.sort(ct, axis=1), axis=0))
    msg = (f"{top['V']} closed points, {top['F']} faces ({dup} duplicated), boundary edges {top['boundary_edges']}, "
           f"non-manifold {top['nonmanifold_edges']}, chi {top['chi']}")
    ok_top: bool | None = None
    if mt is not None:
        msg += f"; mesh chi {mt['chi']}, boundary edges {mt['boundary_edges']}"
        idx_sum = sum(s["index"][0] / s["index"][1] for s in sing)
        msg += f"; singularity indices sum {idx_sum:.3f}"
        if mesh_closed and not opened:
            ok_top = (top["boundary_edges"] == 0 and top["nonmanifold_edges"] == 0 and top["chi"] == mt["chi"]
                      and abs(idx_sum - mt["chi"]) < 1e-9 and dup == 0)
    rows.append(("closed topology", ok_top, msg))

    # per-piece fabric checks
    A2 = Y[T]
    sa = 0.5 * ((A2[:, 1, 0] - A2[:, 0, 0]) * (A2[:, 2, 1] - A2[:, 0, 1])
                - (A2[:, 1, 1] - A2[:, 0, 1]) * (A2[:, 2, 0] - A2[:, 0, 0]))
    across = int(np.sum((pieces[T] != pieces[T[:, :1]]).any(axis=1)))
    rows.append(("across pieces", across == 0, f"{across} underlay faces with corners on several pieces"))
    tp = pieces[T[:, 0]]
    flipped = 0
    zero_area = int(np.sum(np.abs(sa) <= 1e-9 * h * h))
    for p in np.unique(tp):
        s = np.sign(sa[tp == p])
        major = 1.0 if np.sum(s > 0) >= np.sum(s < 0) else -1.0
        flipped += int(np.sum(s == -major))
    rows.append(("flipped", flipped == 0 and zero_area == 0,
                 f"{flipped} underlay triangles flipped against their piece, {zero_area} of zero area"))
    eps = 1e-7 * h
    lo2, hi2 = A2.min(1), A2.max(1)
    pr = box_pairs(lo2 - eps, hi2 + eps)
    pr = pr[tp[pr[:, 0]] == tp[pr[:, 1]]]
    ov = triangles_overlap(A2[pr[:, 0]], A2[pr[:, 1]], eps) if len(pr) else np.zeros(0, bool)
    rows.append(("overlap", not ov.any(), f"{int(ov.sum())} pairs of underlay triangles of one piece overlap"
                 + (f" (e.g. faces {pr[ov][0].tolist()})" if ov.any() else "")))
    if data.get("symmetry") == 4:
        seg = routed_segments(lines, pleats, line_of)
    else:
        seg = np.array([(a, b, i) for i, ln in enumerate(lines) for a, b in zip(ln[:-1], ln[1:], strict=True)],
                       np.int64).reshape(-1, 3)
    if len(seg):
        P0, P1 = Y[seg[:, 0]], Y[seg[:, 1]]
        pr = box_pairs(np.minimum(P0, P1) - eps, np.maximum(P0, P1) + eps)
        pr = pr[(seg[pr[:, 0], 2] != seg[pr[:, 1], 2]) & (pieces[seg[pr[:, 0], 0]] == pieces[seg[pr[:, 1], 0]])]
        cr = segments_cross(P0[pr[:, 0]], P1[pr[:, 0]], P0[pr[:, 1]], P1[pr[:, 1]]) if len(pr) else pr[:0, 0]
        ncr = int(np.sum(cr))
        # stitching segments against underlay edges of other lines
        lid = line_of[E]
        Q0, Q1 = Y[E[:, 0]], Y[E[:, 1]]
        allp = np.concatenate([np.minimum(P0, P1), np.minimum(Q0, Q1)]) - eps
        allq = np.concatenate([np.maximum(P0, P1), np.maximum(Q0, Q1)]) + eps
        pe = box_pairs(allp, allq)
        pe = pe[(pe[:, 0] < len(seg)) & (pe[:, 1] >= len(seg))]
        pe[:, 1] -= len(seg)
        same = (lid[pe[:, 1], 0] == seg[pe[:, 0], 2]) | (lid[pe[:, 1], 1] == seg[pe[:, 0], 2])
        pe = pe[~same & (pieces[seg[pe[:, 0], 0]] == pieces[E[pe[:, 1], 0]])]
        ce = segments_cross(P0[pe[:, 0]], P1[pe[:, 0]], Q0[pe[:, 1]], Q1[pe[:, 1]]) if len(pe) else pe[:0, 0]
        nce = int(np.sum(ce))
        rows.append(("crossings", ncr == 0 and nce == 0,
                     f"{ncr} crossings of two stitching lines, {nce} of a stitching line and an underlay edge "
                     "(segments as written, RESCH-4's along their pleat sides, cut 2 % from their ends)"
                     + (f" (e.g. lines {seg[pr[cr][0], 2].tolist()})" if ncr else "")))

    # converged flag against the checks
    rows = [(n, None if r is None else bool(r), m) for n, r, m in rows]  # numpy booleans to bool
    fails = [r[0] for r in rows if r[1] is False]
    conv = data.get("converged")
    rows.append(("converged", bool(conv) == (not fails) if conv is not None else None,
                 f"file says {conv}; checks failing: {', '.join(fails) or 'none'}"))
    return rows


# --------------------------------------------------------------------------------------------- self-test
TAMPERINGS = {  # name: the check that must fail
    "stretched piece": "E_shape", "seam end moved": "seams", "face flipped": "flipped",
    "face laid twice": "overlap", "closed points lifted": "surface", "vertex on the other piece": "across pieces",
    "coverage misreported": "coverage", "closed.obj moved": "3D files", "loose vertex in closed.obj": "3D files",
    "closed faces dropped": "schema",
}


def synthetic(dirname: str, tamper: str | None = None, n: int = 5) -> str:
    """Write a small seamless design that passes every check (a flat square cut into two pieces along its middle
    column and sewn back by one seam chain), or one spoilt by ``tamper`` (a key of ``TAMPERINGS``); returns the
    path of its mesh file."""
    os.makedirs(dirname, exist_ok=True)
    g = np.stack(np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n), indexing="ij"), -1)  # g[i, j]: column i
    gid = np.arange(n * n).reshape(n, n)
    q = np.stack([gid[:-1, :-1], gid[1:, :-1], gid[1:, 1:], gid[:-1, 1:]], -1).reshape(-1, 4)
    Fm = np.concatenate([q[:, [0, 1, 2]], q[:, [0, 2, 3]]])
    mid = n // 2
    left = [int(gid[i, j]) for i in range(mid + 1) for j in range(n)]
    right = [int(gid[i, j]) for i in range(mid, n) for j in range(n)]
    fv = left + right  # fabric vertex -> grid point
    piece = [0] * len(left) + [1] * len(right)
    at = {(p_, k): v for v, (p_, k) in enumerate(zip(piece, fv, strict=True))}
    col = g.reshape(-1, 2)[:, 0]
    faces = []
    for f in Fm:
        p_ = 0 if col[f].max() <= col[gid[mid, 0]] else 1
        faces.append([at[(p_, int(k))] for k in f])
    Y = g.reshape(-1, 2)[fv] + np.array(piece)[:, None] * [1.5, 0.0]
    E = sorted({tuple(sorted((f[a], f[b]))) for f in faces for a, b in ((0, 1), (1, 2), (2, 0))})
    seams = [[[at[(0, int(gid[mid, j]))], at[(0, int(gid[mid, j + 1]))]],
              [at[(1, int(gid[mid, j]))], at[(1, int(gid[mid, j + 1]))]]] for j in range(n - 1)]
    C = np.concatenate([g.reshape(-1, 2)[fv], np.zeros((len(fv), 1))], 1)
    cover = 1.0
    if tamper == "stretched piece":
        Y[np.array(piece) == 1, 0] *= 1.05
    elif tamper == "seam end moved":
        seams[0][1][1] = at[(1, int(gid[mid + 1, 1]))]
    elif tamper == "face flipped":
        faces[0] = [faces[0][1], faces[0][0], faces[0][2]]
    elif tamper == "face laid twice":
        faces.append(list(faces[0]))
    elif tamper == "closed points lifted":
        C[:, 2] += 0.1
    elif tamper == "vertex on the other piece":
        piece[0] = 1
    elif tamper == "coverage misreported":
        cover = 0.8
    data = {"format": "smocknb-smocking-pattern", "version": 1, "units": "mm", "converged": True,
            "pattern": "synthetic", "symmetry": 4,
            "fabric": {"vertices": Y.tolist(), "stitching_lines": [[v] for v in range(len(fv))],
                       "underlay_edges": [list(e) for e in E], "underlay_faces": faces, "pleat_faces": [],
                       "seams": seams, "pieces": piece,
                       "seam_chains": [{"edges": list(range(n - 1)), "twin": 1, "rotation_deg": 0.0},
                                       {"edges": list(range(n - 1)), "twin": 0, "rotation_deg": 0.0}]},
            "closed": {"vertices": C.tolist(), "faces": faces[1:] if tamper == "closed faces dropped" else faces,
                       "singularities": []}}
    with open(os.path.join(dirname, "pattern.json"), "w") as f:
        json.dump(data, f)
    with open(os.path.join(dirname, "report.json"), "w") as f:
        json.dump({"mm_per_unit": 1.0, "coverage": cover, "E_shape": 0.0}, f)
    with open(os.path.join(dirname, "closed.obj"), "w") as f:
        shift = 0.5 if tamper == "closed.obj moved" else 0.0
        f.writelines(f"v {x + shift} {y} {z}\n" for x, y, z in C)
        last = len(C) - 1 if tamper == "loose vertex in closed.obj" else -1  # its faces left out of the file
        f.writelines(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in faces if last not in (a, b, c))
    mesh = os.path.join(dirname, "square.obj")
    with open(mesh, "w") as f:
        f.writelines(f"v {x} {y} 0\n" for x, y in g.reshape(-1, 2))
        f.writelines(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in Fm)
    return mesh


def self_test(dirname: str) -> bool:
    """The synthetic design passes; each tampering fails the check it targets. Prints a table."""
    print("| design | check expected to fail | failing checks | caught |\n|---|---|---|---|")
    good = True
    for tamper, target in [(None, None), *TAMPERINGS.items()]:
        d = os.path.join(dirname, (tamper or "clean").replace(" ", "_").replace(".", "_"))
        rows = check(d, synthetic(d, tamper))
        failing = [r[0] for r in rows if r[1] is False]
        caught = not failing if target is None else target in failing
        good &= caught
        print(f"| {tamper or 'clean'} | {target or '(none)'} | {', '.join(failing) or '-'} | {caught} |")
    return good


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dir", help="the design's output folder (with --self-test: a scratch folder to write into)")
    ap.add_argument("mesh", nargs="?")
    ap.add_argument("--self-test", action="store_true",
                    help="check a small synthetic design and spoilt copies of it (each must fail its check)")
    ap.add_argument("--json", action="store_true", help="one JSON line instead of the table")
    a = ap.parse_args(argv)
    if a.self_test:
        return 0 if self_test(a.dir) else 1
    rows = check(a.dir, a.mesh)
    ok = not any(r[1] is False for r in rows)
    if a.json:
        print(json.dumps({"dir": a.dir, "ok": ok, "rows": rows}))
    else:
        for name, res, msg in rows:
            print(f"{name:16s} {'-' if res is None else ('ok' if res else 'FAIL'):5s} {msg}")
        print("ok" if ok else "FAIL")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
