"""Interoperability with the forward-design tool of Ren et al. 2024: ``.usp`` unit patterns and the
full-pattern OBJ dialect.

``.usp`` (text): ``gridX <X>``, ``gridY <Y>``, ``sl <idx> <idx> ...`` with grid index ``y·(X+1)+x``, and
``sp <line> <x> <y> <z>`` (authoritative points, grouped by line); unknown keywords are ignored.

Full-pattern OBJ: ``v x y z`` grid vertices, ``f`` faces, non-standard ``e a b`` edges (diagonals
included), ``l a b`` stitching segments; a new stitching line starts when an ``l`` record's first index
differs from the previous record's second index.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .errors import PatternError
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
        return int(tok)
    except ValueError:
        raise PatternError(f"{where}: expected an integer, got '{tok[:20]}'.") from None


def _float_token(tok: str, where: str) -> float:
    try:
        v = float(tok)
    except ValueError:
        raise PatternError(f"{where}: expected a number, got '{tok[:20]}'.") from None
    if not np.isfinite(v):
        raise PatternError(f"{where}: coordinate is not finite ('{tok[:20]}').")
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
    if not faces:
        raise PatternError(f"{source}: no faces ('f' records); the fabric grid is needed to find the Tangram.")
    if not lines:
        raise PatternError(f"{source}: no stitching segments ('l' records); add the stitching lines.")
    try:
        return FinitePattern(
            name=name or Path(source).stem or "pattern",
            vertices=V[:, :2],
            faces=faces,
            lines=tuple(np.asarray(line) for line in lines),
            edges=np.asarray(edges, dtype=np.int64).reshape(-1, 2) if edges else None,
        )
    except PatternError as exc:
        raise PatternError(f"{source}: {exc}") from None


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
