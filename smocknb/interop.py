"""Interoperability with the forward-design tool of Ren et al. 2024: ``.usp`` unit patterns and the
full-pattern OBJ dialect.

``.usp`` (text): ``gridX <X>``, ``gridY <Y>``, ``sl <idx> <idx> ...`` with grid index ``y·(X+1)+x``, and
``sp <line> <x> <y> <z>`` (authoritative points, grouped by line); unknown keywords are ignored.

Full-pattern OBJ: ``v x y z`` grid vertices, ``f`` faces, non-standard ``e a b`` edges (diagonals
included), ``l a b`` stitching segments; a new stitching line starts when an ``l`` record's first index
differs from the previous record's second index. Faces with more than four corners (the tool writes them
at the rims of its letter-shaped patterns) are triangulated; a file with ``e`` records and no ``f`` records
gets its faces from the planar graph of its edges (edges that cross another edge, i.e. both diagonals of a
cell, are candidate edges but do not bound faces).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .errors import PatternError, clean_text
from .pattern import FORMAT_READERS, FORMAT_WRITERS, FinitePattern, UnitPattern

# ---------------------------------------------------------------------- .usp


def _tokens(text: str) -> list[tuple[int, list[str]]]:
    out = []
    for k, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if line:
            out.append((k, line.split()))
    return out


def _int_token(tok: str, where: str) -> int:
    try:
        if len(tok) > 18:  # beyond any index or size this reader accepts (and int64)
            raise OverflowError
        return int(tok)
    except ValueError:
        raise PatternError(f"{where}: expected an integer, got '{clean_text(tok, 20)}'.") from None
    except OverflowError:
        raise PatternError(f"{where}: integer '{clean_text(tok, 20)}' is far too large.") from None


def _float_token(tok: str, where: str) -> float:
    try:
        v = float(tok)
    except ValueError:
        raise PatternError(f"{where}: expected a number, got '{clean_text(tok, 20)}'.") from None
    if not np.isfinite(v) or abs(v) > 1e12:
        raise PatternError(f"{where}: coordinate '{clean_text(tok, 20)}' is not finite or beyond ±1e12.")
    return v


def read_usp(text: str, source: str = "pattern.usp", name: str | None = None) -> UnitPattern:
    """Parse a ``.usp`` unit pattern. Raises :class:`PatternError` on malformed input."""
    gx = gy = None
    sl: list[list[int]] = []
    sp: dict[int, list[tuple[float, float]]] = {}
    sp_order: list[int] = []
    for k, toks in _tokens(text):
        where = f"{source} line {k}"
        key = toks[0]
        if key in ("gridX", "gridY"):
            if len(toks) != 2:
                raise PatternError(f"{where}: '{key}' takes one integer.")
            val = _int_token(toks[1], where)
            if not 1 <= val <= 256:
                raise PatternError(f"{where}: {key} must be between 1 and 256; got {val}.")
            if key == "gridX":
                gx = val
            else:
                gy = val
        elif key == "sl":
            sl.append([_int_token(t, where) for t in toks[1:]])
        elif key == "sp":
            if len(toks) not in (4, 5):
                raise PatternError(f"{where}: 'sp' takes a line index and x y [z].")
            li = _int_token(toks[1], where)
            x, y = _float_token(toks[2], where), _float_token(toks[3], where)
            if li not in sp:
                sp[li] = []
                sp_order.append(li)
            sp[li].append((x, y))
    if gx is None or gy is None:
        raise PatternError(f"{source}: missing 'gridX' or 'gridY'; a .usp file must give both grid sizes.")
    lines: list[list[tuple[int, int]]] = []
    if sp:
        for li in sp_order:
            pts = []
            for x, y in sp[li]:
                ix, iy = round(x), round(y)
                if abs(x - ix) > 1e-6 or abs(y - iy) > 1e-6:
                    raise PatternError(f"{source}: point ({x:g}, {y:g}) of line {li} is not on the integer grid.")
                pts.append((int(ix), int(iy)))
            lines.append(pts)
    else:
        n_grid = (gx + 1) * (gy + 1)
        for li, idxs in enumerate(sl):
            pts = []
            for idx in idxs:
                if not 0 <= idx < n_grid:
                    raise PatternError(
                        f"{source}: grid index {idx} of line {li} lies outside the {gx}×{gy} grid "
                        f"(indices 0..{n_grid - 1})."
                    )
                pts.append((idx % (gx + 1), idx // (gx + 1)))
            lines.append(pts)
    if not lines:
        raise PatternError(f"{source}: no stitching lines ('sl' or 'sp' records); add at least one line.")
    try:
        return UnitPattern(
            name=name or Path(source).stem or "pattern",
            grid=(gx, gy),
            lines=tuple(tuple(p) for p in lines),
            provenance=f"read from {Path(source).name}",
        )
    except PatternError as exc:
        raise PatternError(f"{source}: {exc}") from None


def usp_text(pattern: UnitPattern) -> str:
    """The ``.usp`` text of a unit pattern (uniform square grids only)."""
    if pattern.lattice != "square":
        raise PatternError(
            f"pattern '{pattern.name}' lies on a {pattern.lattice} grid; the .usp format holds square grids only. "
            "Save it as .json."
        )
    if pattern.positions:
        raise PatternError(
            f"pattern '{pattern.name}' places grid points off the lattice (positions), which .usp cannot store; "
            "save it as .json."
        )
    if not pattern.is_uniform:
        raise PatternError(
            f"pattern '{pattern.name}' has non-uniform cells, which .usp cannot store; save it as .json."
        )
    X, Y = pattern.grid
    out = [f"# smocknb unit pattern: {pattern.name}", f"gridX {X}", f"gridY {Y}"]
    for line in pattern.lines:
        out.append("sl " + " ".join(str(y * (X + 1) + x) for x, y in line))
    for k, line in enumerate(pattern.lines):
        for x, y in line:
            out.append(f"sp {k} {x} {y} 0")
    return "\n".join(out) + "\n"


def write_usp(pattern: UnitPattern, path: str | Path) -> Path:
    path = Path(path)
    path.write_text(usp_text(pattern), encoding="utf-8")
    return path


# ---------------------------------------------------------------------- full-pattern OBJ


def _obj_index(tok: str, n: int, where: str) -> int:
    head = tok.split("/", 1)[0]
    i = _int_token(head, where)
    if i < 0:
        i = n + i + 1
    if not 1 <= i <= n:
        raise PatternError(f"{where}: vertex index {head} is out of range (there are {n} vertices so far).")
    return i - 1


def read_full_obj(text: str, source: str = "pattern.obj", name: str | None = None) -> FinitePattern:
    """Parse a full smocking pattern in the OBJ dialect (``v``, ``f``, ``e``, ``l`` records)."""
    verts: list[tuple[float, float, float]] = []
    faces: list[list[int]] = []
    edges: list[tuple[int, int]] = []
    lines: list[list[int]] = []
    for k, toks in _tokens(text):
        where = f"{source} line {k}"
        key = toks[0]
        if key == "v":
            if len(toks) < 3:
                raise PatternError(f"{where}: 'v' needs at least x and y.")
            xyz = [_float_token(t, where) for t in toks[1:4]]
            verts.append((xyz[0], xyz[1], xyz[2] if len(xyz) > 2 else 0.0))
        elif key == "f":
            if len(toks) < 4:
                raise PatternError(f"{where}: a face needs at least three vertices.")
            faces.append([_obj_index(t, len(verts), where) for t in toks[1:]])
        elif key == "e":
            if len(toks) != 3:
                raise PatternError(f"{where}: 'e' takes two vertex indices.")
            edges.append((_obj_index(toks[1], len(verts), where), _obj_index(toks[2], len(verts), where)))
        elif key == "l":
            if len(toks) < 3:
                raise PatternError(f"{where}: 'l' takes at least two vertex indices.")
            idx = [_obj_index(t, len(verts), where) for t in toks[1:]]
            if lines and lines[-1][-1] == idx[0]:
                lines[-1].extend(idx[1:])
            else:
                lines.append(idx)
    if not verts:
        raise PatternError(f"{source}: no vertices ('v' records); this is not a full smocking pattern.")
    V = np.asarray(verts, dtype=np.float64)
    span = float(np.ptp(V[:, :2], axis=0).max()) if len(V) > 1 else 1.0
    if np.ptp(V[:, 2]) > 1e-6 * max(span, 1e-12):
        raise PatternError(f"{source}: vertices are not flat (z varies); a smocking pattern lies in a plane.")
    if not lines:
        raise PatternError(f"{source}: no stitching segments ('l' records); add the stitching lines.")
    if not faces:
        if not edges:
            raise PatternError(f"{source}: no faces ('f' records) and no edges ('e' records); the fabric grid is "
                               "needed to find the Tangram.")
        faces = faces_from_edges(V[:, :2], np.asarray(edges, dtype=np.int64))
        if not faces:
            raise PatternError(f"{source}: the 'e' records bound no faces; add 'f' records for the fabric grid.")
    faces = _split_polygons(V[:, :2], faces, source)
    try:
        return FinitePattern(
            name=name or clean_text(Path(source).stem, 80) or "pattern",
            vertices=V[:, :2],
            faces=faces,
            lines=tuple(np.asarray(line) for line in lines),
            edges=np.asarray(edges, dtype=np.int64).reshape(-1, 2) if edges else None,
        )
    except PatternError as exc:
        raise PatternError(f"{source}: {exc}") from None


def _split_polygons(P: np.ndarray, faces: list[list[int]], source: str) -> list[list[int]]:
    """Faces with more than four corners split into triangles (ear clipping); others unchanged."""
    from .geometry.mvc import ear_clip

    out: list[list[int]] = []
    for k, f in enumerate(faces):
        if len(f) <= 4:
            out.append(f)
            continue
        if len(set(f)) != len(f):
            raise PatternError(f"{source}: face {k} repeats a vertex; remove the degenerate face.")
        tri = ear_clip(P[f])
        if len(tri) != len(f) - 2:
            raise PatternError(f"{source}: face {k} with {len(f)} corners is not a simple polygon.")
        fa = np.asarray(f, dtype=np.int64)
        out += [fa[t].tolist() for t in tri]
    return out


def _crossing_edges(P: np.ndarray, E: np.ndarray) -> np.ndarray:
    """(e,) bool — edges whose interior properly crosses another edge's interior."""
    from scipy.spatial import cKDTree

    A, B = P[E[:, 0]], P[E[:, 1]]
    length = np.linalg.norm(B - A, axis=1)
    if len(E) < 2:
        return np.zeros(len(E), dtype=bool)
    pairs = cKDTree(0.5 * (A + B)).query_pairs(float(length.max()), output_type="ndarray")
    if len(pairs) == 0:
        return np.zeros(len(E), dtype=bool)
    i, j = pairs[:, 0], pairs[:, 1]
    shared = (E[i, :, None] == E[j, None, :]).any(axis=(1, 2))
    i, j = i[~shared], j[~shared]

    def orient(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
        return (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])

    tol = 1e-12 * float(length.max()) ** 2
    d1, d2 = orient(A[i], B[i], A[j]), orient(A[i], B[i], B[j])
    d3, d4 = orient(A[j], B[j], A[i]), orient(A[j], B[j], B[i])
    cross = (d1 * d2 < -tol * tol) & (d3 * d4 < -tol * tol)
    out = np.zeros(len(E), dtype=bool)
    out[i[cross]] = True
    out[j[cross]] = True
    return out


def faces_from_edges(P: np.ndarray, edges: np.ndarray) -> list[list[int]]:
    """The bounded faces (counter-clockwise vertex lists) of the planar straight-line graph of ``edges``.

    Parameters
    ----------
    P : (n, 2) float64 — vertex positions
    edges : (e, 2) int64 — undirected edges (duplicates and both directions allowed); edges that cross
        another edge are left out, so a cell with both diagonals is one quad face.
    """
    E = np.sort(np.asarray(edges, dtype=np.int64).reshape(-1, 2), axis=1)
    E = np.unique(E[E[:, 0] != E[:, 1]], axis=0)
    E = E[~_crossing_edges(P, E)]
    if len(E) < 3:
        return []
    # half-edges sorted by angle around their origin
    h_from = np.concatenate([E[:, 0], E[:, 1]])
    h_to = np.concatenate([E[:, 1], E[:, 0]])
    d = P[h_to] - P[h_from]
    ang = np.arctan2(d[:, 1], d[:, 0])
    order = np.lexsort((ang, h_from))
    rank = np.empty(len(order), dtype=np.int64)
    rank[order] = np.arange(len(order))
    start = np.searchsorted(h_from[order], np.arange(len(P)))
    deg = np.bincount(h_from, minlength=len(P))
    m = len(E)
    twin = np.concatenate([np.arange(m, 2 * m), np.arange(m)])
    # the face left of u->v continues with v->w, w the neighbour of v just clockwise of u
    t = twin
    v = h_to
    pos = rank[t] - start[v]
    nxt = order[start[v] + (pos - 1) % deg[v]]
    seen = np.zeros(len(h_from), dtype=bool)
    faces: list[list[int]] = []
    for h0 in range(len(h_from)):
        if seen[h0]:
            continue
        cyc = []
        h = h0
        while not seen[h]:
            seen[h] = True
            cyc.append(int(h_from[h]))
            h = int(nxt[h])
        if len(cyc) >= 3:
            Q = P[cyc]
            area = 0.5 * float(np.sum(Q[:, 0] * np.roll(Q[:, 1], -1) - np.roll(Q[:, 0], -1) * Q[:, 1]))
            if area > 0 and len(set(cyc)) == len(cyc):
                faces.append(cyc)
    return faces


def candidate_edges(pattern: FinitePattern) -> np.ndarray:
    """(e, 2) int64 — the pattern's candidate edges (see :meth:`FinitePattern.candidate_edges`)."""
    return pattern.candidate_edges()


def full_obj_text(pattern: FinitePattern) -> str:
    """Full-pattern OBJ text of a finite pattern (diagonals written as ``e`` records)."""
    out = [f"# smocknb full smocking pattern: {pattern.name}"]
    out += [f"v {x:.9g} {y:.9g} 0" for x, y in pattern.vertices]
    out += ["f " + " ".join(str(i + 1) for i in f) for f in pattern.faces]
    out += [f"e {a + 1} {b + 1}" for a, b in candidate_edges(pattern)]
    for line in pattern.lines:
        out += [f"l {a + 1} {b + 1}" for a, b in zip(line[:-1], line[1:], strict=True)]
    return "\n".join(out) + "\n"


def write_full_obj(pattern: FinitePattern | UnitPattern, path: str | Path, tiles: tuple[int, int] = (1, 1)) -> Path:
    """Write a full-pattern OBJ; a unit pattern is tiled ``tiles`` times first."""
    if isinstance(pattern, UnitPattern):
        pattern = pattern.tile(*tiles)
    path = Path(path)
    path.write_text(full_obj_text(pattern), encoding="utf-8")
    return path


FORMAT_READERS[".usp"] = lambda text, source: read_usp(text, source=source)
FORMAT_READERS[".obj"] = lambda text, source: read_full_obj(text, source=source)
FORMAT_WRITERS[".usp"] = write_usp
