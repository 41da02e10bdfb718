"""Smocking patterns: periodic unit patterns and finite (tiled or hand-made) full patterns.

A *unit pattern* (Sec. 4.1) is a rectangular grid of ``X × Y`` cells with stitching lines given as ordered
integer grid points. It is periodic with period ``(X, Y)``: a point on the last column/row is the periodic
copy of the point on the first one. A *finite pattern* is a flat fabric graph (vertex positions, grid
faces, candidate edges) with stitching lines over its vertices; tiling a unit pattern ``m × n`` times gives
one, and the full-pattern OBJ dialect (see :mod:`smocknb.interop`) reads and writes one.

Loaders never evaluate code: JSON and plain text only, every field validated with a one-line error.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from .errors import PatternError, suggest

SCHEMA_FORMAT = "smocknb-unit-pattern"
SCHEMA_VERSION = 1
MAX_GRID = 256
SYMMETRIES = (2, 3, 4, 6)
FAMILIES = ("translational", "rotational")
LATTICES = ("square", "triangular")
_SQRT3_2 = float(np.sqrt(3.0) / 2.0)

Point = tuple[int, int]


def _short(value: Any, limit: int = 40) -> str:
    """``repr`` of a value, cut to ``limit`` characters for an error message."""
    r = repr(value)
    return r if len(r) <= limit else r[: limit - 3] + "..."


def _as_int(value: Any, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise PatternError(f"{what} must be an integer; got {value!r}.")
    if isinstance(value, (int, np.integer)):
        return int(value)
    if not np.isfinite(value) or float(value) != int(value):
        raise PatternError(f"{what} must be an integer; got {value!r}.")
    return int(value)


def _as_positive_floats(value: Any, count: int, what: str) -> tuple[float, ...]:
    if not isinstance(value, (list, tuple)) or len(value) != count:
        raise PatternError(f"{what} must be a list of {count} positive numbers; got {value!r}.")
    out = []
    for v in value:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not 1e-6 <= float(v) <= 1e6:
            raise PatternError(f"{what} must hold positive numbers between 1e-6 and 1e6; got {str(v)[:30]}.")
        out.append(float(v))
    return tuple(out)


def _as_moved_points(value: Any, X: int, Y: int) -> tuple[tuple[int, int, float, float], ...]:
    if not isinstance(value, (list, tuple)):
        raise PatternError(f"positions must be a list of [x, y, px, py]; got {value!r}.")
    out: list[tuple[int, int, float, float]] = []
    seen: set[tuple[int, int]] = set()
    for p in value:
        if not isinstance(p, (list, tuple)) or len(p) != 4:
            raise PatternError(f"positions: each entry must be [x, y, px, py]; got {p!r}.")
        x, y = _as_int(p[0], "positions x"), _as_int(p[1], "positions y")
        if not (0 <= x < X and 0 <= y < Y):
            raise PatternError(f"positions: grid point ({x}, {y}) must lie in the cell (0..{X - 1} × 0..{Y - 1}).")
        if (x, y) in seen:
            raise PatternError(f"positions: grid point ({x}, {y}) is placed twice.")
        seen.add((x, y))
        px, py = p[2], p[3]
        for v in (px, py):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v):
                raise PatternError(f"positions: coordinates of ({x}, {y}) must be finite numbers; got {p!r}.")
        out.append((x, y, float(px), float(py)))
    return tuple(out)


@dataclass(frozen=True, eq=False)
class UnitPattern:
    """A periodic unit smocking pattern on a grid of ``X × Y`` cells.

    The grid is square (cells of size 1, or of the given column widths and row heights: a rectangular
    lattice) or triangular: grid point ``(x, y)`` lies at ``x·(1, 0) + y·(1/2, √3/2)``, each rhombic cell
    split along its short diagonal into two unit equilateral triangles. The period vectors are the two
    sides of the ``X × Y`` cell block, whatever their direction.

    Parameters
    ----------
    name : str
        Identifier, e.g. ``"arrow"``.
    grid : (2,) int
        Number of cells ``(X, Y)``; the period of the pattern.
    lines : tuple of tuple of (x, y)
        Stitching lines, each an ordered sequence of integer grid points in stitching order, with
        ``0 <= x <= X`` and ``0 <= y <= Y``.
    symmetry : int
        Symmetry order N of the closed Tangram (2 for translational patterns; 3, 4, 6 rotational).
    lattice : str
        ``"square"`` (default) or ``"triangular"``.
    positions : tuple of (x, y, px, py), optional
        Grid points of the cell placed away from their lattice position: point ``(x, y)`` (``0 <= x < X``,
        ``0 <= y < Y``) sits at ``(px, py)`` in the cell's frame, and so do all its periodic copies shifted
        by the periods. This is how a cell that is not a union of lattice cells (a regular octagon, a
        twisted kagome) is stated; the grid's combinatorics stays that of the lattice.
    column_widths, row_heights : tuple of float, optional
        Non-uniform cell sizes (``X`` widths and ``Y`` heights); unit cells when omitted.
    """

    name: str
    grid: tuple[int, int]
    lines: tuple[tuple[Point, ...], ...]
    symmetry: int = 2
    family: str = "translational"
    column_widths: tuple[float, ...] | None = None
    row_heights: tuple[float, ...] | None = None
    provenance: str = ""
    description: str = ""
    meta: dict[str, Any] = field(default_factory=dict, compare=False, repr=False)
    lattice: str = "square"
    positions: tuple[tuple[int, int, float, float], ...] | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.strip():
            raise PatternError(f"pattern name must be a non-empty string; got {self.name!r}.")
        if not isinstance(self.grid, (list, tuple)) or len(self.grid) != 2:
            raise PatternError(f"grid must be two positive integers [X, Y] (cells); got {self.grid!r}.")
        X, Y = (_as_int(g, "grid size") for g in self.grid)
        if not (1 <= X <= MAX_GRID and 1 <= Y <= MAX_GRID):
            raise PatternError(f"grid must be between 1 and {MAX_GRID} cells per side; got {X}×{Y}.")
        object.__setattr__(self, "grid", (X, Y))
        if not isinstance(self.lines, (list, tuple)):
            raise PatternError(
                f"'lines' of '{self.name}' must be a list of stitching lines, each a list of [x, y] grid points "
                f"(e.g. [[[0, 1], [1, 0]]]); got {type(self.lines).__name__} {_short(self.lines)}."
            )
        if len(self.lines) == 0:
            raise PatternError(f"pattern '{self.name}' has no stitching lines; give at least one line.")
        lines: list[tuple[Point, ...]] = []
        owner: dict[Point, int] = {}
        for k, line in enumerate(self.lines):
            if not isinstance(line, (list, tuple)) or len(line) == 0:
                raise PatternError(f"line {k} of '{self.name}' is empty; a stitching line needs at least two points.")
            if len(line) < 2:
                raise PatternError(
                    f"line {k} of '{self.name}' has a single point; a stitching line needs at least two points."
                )
            pts: list[Point] = []
            for p in line:
                if not isinstance(p, (list, tuple)) or len(p) != 2:
                    raise PatternError(f"line {k} of '{self.name}': a point must be [x, y]; got {p!r}.")
                x, y = _as_int(p[0], f"line {k} x"), _as_int(p[1], f"line {k} y")
                if not (0 <= x <= X and 0 <= y <= Y):
                    raise PatternError(
                        f"line {k} of '{self.name}': point ({x}, {y}) lies outside the {X}×{Y} grid "
                        f"(coordinates run 0..{X} × 0..{Y})."
                    )
                key = (x % X, y % Y)
                if key in owner:
                    other = owner[key]
                    who = "twice in that line" if other == k else f"by lines {other} and {k}"
                    raise PatternError(
                        f"grid point ({x}, {y}) of '{self.name}' is used {who} (the last row/column is the "
                        "periodic copy of the first); a grid point may belong to one stitching line once."
                    )
                owner[key] = k
                pts.append((x, y))
            lines.append(tuple(pts))
        object.__setattr__(self, "lines", tuple(lines))
        sym = _as_int(self.symmetry, "symmetry")
        if sym not in SYMMETRIES:
            raise PatternError(f"symmetry must be one of {SYMMETRIES}; got {sym}.")
        object.__setattr__(self, "symmetry", sym)
        if self.family not in FAMILIES:
            raise PatternError(f"family must be one of {FAMILIES}; got {self.family!r}.")
        if self.lattice not in LATTICES:
            raise PatternError(f"lattice must be one of {LATTICES}; got {self.lattice!r}.")
        if self.lattice == "triangular" and (self.column_widths is not None or self.row_heights is not None):
            raise PatternError("a triangular grid has unit cells; remove column_widths and row_heights.")
        if self.positions is not None:
            object.__setattr__(self, "positions", _as_moved_points(self.positions, X, Y))
        if self.column_widths is not None:
            object.__setattr__(self, "column_widths", _as_positive_floats(self.column_widths, X, "column_widths"))
        if self.row_heights is not None:
            object.__setattr__(self, "row_heights", _as_positive_floats(self.row_heights, Y, "row_heights"))

    # ------------------------------------------------------------------ geometry
    @property
    def X(self) -> int:
        return self.grid[0]

    @property
    def Y(self) -> int:
        return self.grid[1]

    @cached_property
    def x_coords(self) -> np.ndarray:
        """(X+1,) float64 — positions of the grid columns."""
        w = np.ones(self.X) if self.column_widths is None else np.asarray(self.column_widths)
        out = np.concatenate([[0.0], np.cumsum(w)])
        out.flags.writeable = False
        return out

    @cached_property
    def y_coords(self) -> np.ndarray:
        """(Y+1,) float64 — positions of the grid rows."""
        h = np.ones(self.Y) if self.row_heights is None else np.asarray(self.row_heights)
        out = np.concatenate([[0.0], np.cumsum(h)])
        out.flags.writeable = False
        return out

    @property
    def period(self) -> tuple[float, float]:
        """Lengths of the two period vectors (width and height of a square-lattice cell)."""
        return float(self.x_coords[-1]), float(self.y_coords[-1])

    @property
    def periods(self) -> np.ndarray:
        """(2, 2) float64 — the period vectors of the unit cell as rows (not necessarily axis-aligned)."""
        W, H = self.period
        if self.lattice == "triangular":
            return np.array([[W, 0.0], [0.5 * H, _SQRT3_2 * H]])
        return np.array([[W, 0.0], [0.0, H]])

    @property
    def lattice_kind(self) -> str:
        """``"square"``, ``"rectangular"`` (unequal periods or non-uniform cells) or ``"triangular"``."""
        if self.lattice == "triangular":
            return "triangular"
        W, H = self.period
        uniform = self.column_widths is None and self.row_heights is None
        return "square" if W == H and uniform else "rectangular"

    def grid_positions(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """(m, 2) float64 — positions of integer grid points of the unbounded periodic grid."""
        x = np.asarray(x, dtype=np.int64)
        y = np.asarray(y, dtype=np.int64)
        qx, rx = np.divmod(x, self.X)
        qy, ry = np.divmod(y, self.Y)
        W, H = self.period
        px = self.x_coords[rx] + qx * W
        py = self.y_coords[ry] + qy * H
        if self.lattice == "triangular":
            out = np.stack([px + 0.5 * py, _SQRT3_2 * py], axis=-1)
        else:
            out = np.stack([px, py], axis=-1)
        if self.positions:
            moved = np.full((self.Y, self.X, 2), np.nan)
            for gx, gy, mx, my in self.positions:
                moved[gy, gx] = (mx, my)
            m = moved[ry, rx]
            has = ~np.isnan(m[..., 0])
            if has.any():
                base = np.stack([qx, qy], axis=-1).astype(np.float64) @ self.periods
                out[has] = (m + base)[has]
        return out

    def position(self, x: int, y: int) -> np.ndarray:
        """2D position of integer grid point (x, y) of the unbounded periodic grid."""
        return self.grid_positions(np.array([x]), np.array([y]))[0]

    @property
    def n_lines(self) -> int:
        return len(self.lines)

    @property
    def is_uniform(self) -> bool:
        return self.column_widths is None and self.row_heights is None and not self.positions

    # ------------------------------------------------------------------ tiling
    def tile(self, m: int, n: int) -> FinitePattern:
        """Tile the unit pattern ``m × n`` times into a finite pattern on ``(mX+1) × (nY+1)`` vertices."""
        m = _as_int(m, "tiles m")
        n = _as_int(n, "tiles n")
        if m < 1 or n < 1 or m * n > 40000:
            raise PatternError(f"tiles must be at least 1×1 and at most 40000 tiles in all; got {m}×{n}.")
        X, Y = self.grid
        nx, ny = m * X + 1, n * Y + 1
        W, H = self.period
        xs = np.concatenate([self.x_coords[:-1] + i * W for i in range(m)] + [[m * W]])
        ys = np.concatenate([self.y_coords[:-1] + j * H for j in range(n)] + [[n * H]])
        gx, gy = np.meshgrid(xs, ys)  # (ny, nx)
        vertices = np.stack([gx.ravel(), gy.ravel()], axis=1)
        # cells (CCW): bl, br, tr, tl
        cx, cy = np.meshgrid(np.arange(nx - 1), np.arange(ny - 1))
        bl = (cy * nx + cx).ravel()
        quads: Any = np.stack([bl, bl + 1, bl + 1 + nx, bl + nx], axis=1)
        if self.lattice == "triangular" or self.positions:
            iy, ix = np.divmod(np.arange(nx * ny), nx)
            vertices = self.grid_positions(ix, iy)
        if self.lattice == "triangular":
            # each rhombus split along its short diagonal br–tl into two equilateral triangles
            quads = np.concatenate([quads[:, [0, 1, 3]], quads[:, [1, 2, 3]]])
        base = [np.array(line, dtype=np.int64) for line in self.lines]
        lines = []
        for j in range(n):
            for i in range(m):
                for pts in base:
                    px = pts[:, 0] + i * X
                    py = pts[:, 1] + j * Y
                    lines.append((py * nx + px).astype(np.int64))
        return FinitePattern(
            name=f"{self.name} {m}x{n}",
            vertices=vertices,
            faces=quads,
            lines=tuple(lines),
            grid_shape=(nx, ny),
            symmetry=self.symmetry,
            unit=self,
            tiles=(m, n),
        )

    # ------------------------------------------------------------------ (de)serialisation
    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {
            "format": SCHEMA_FORMAT,
            "version": SCHEMA_VERSION,
            "name": self.name,
            "grid": list(self.grid),
            "lines": [[list(p) for p in line] for line in self.lines],
            "symmetry": self.symmetry,
            "family": self.family,
            "provenance": self.provenance,
            "description": self.description,
        }
        if self.column_widths is not None:
            d["column_widths"] = list(self.column_widths)
        if self.row_heights is not None:
            d["row_heights"] = list(self.row_heights)
        if self.lattice != "square":
            d["lattice"] = self.lattice
        if self.positions:
            d["positions"] = [list(p) for p in self.positions]
        return d

    def to_json(self) -> str:
        """Compact JSON with one line per stitching line, stable for diffs."""
        d = self.to_dict()
        lines = d.pop("lines")
        positions = d.pop("positions", None)
        head = json.dumps(d, indent=2, ensure_ascii=False)[:-2]
        if positions is not None:
            rows = ",\n".join("    " + json.dumps(p) for p in positions)
            head += f',\n  "positions": [\n{rows}\n  ]'
        body = ",\n".join("    " + json.dumps(line) for line in lines)
        return f'{head},\n  "lines": [\n{body}\n  ]\n}}\n'

    @classmethod
    def from_dict(cls, data: Any, source: str = "pattern") -> UnitPattern:
        if not isinstance(data, dict):
            raise PatternError(f"{source}: a unit pattern must be a JSON object; got {type(data).__name__}.")
        fmt = data.get("format", SCHEMA_FORMAT)
        if fmt != SCHEMA_FORMAT:
            raise PatternError(f"{source}: 'format' must be '{SCHEMA_FORMAT}'; got {fmt!r}.")
        version = data.get("version", SCHEMA_VERSION)
        if version != SCHEMA_VERSION:
            raise PatternError(f"{source}: unsupported unit-pattern version {version!r}; this smocknb reads 1.")
        missing = [k for k in ("name", "grid", "lines") if k not in data]
        if missing:
            raise PatternError(
                f"{source}: missing key(s) {', '.join(missing)}; a unit pattern needs name, grid, lines."
            )
        for key in ("provenance", "description", "family", "lattice"):
            if key in data and not isinstance(data[key], str):
                raise PatternError(f"{source}: '{key}' must be a string; got {data[key]!r}.")
        try:
            return cls(
                name=data["name"],
                grid=data["grid"],
                lines=data["lines"],
                symmetry=data.get("symmetry", 2),
                family=data.get("family", "translational"),
                column_widths=data.get("column_widths"),
                row_heights=data.get("row_heights"),
                provenance=data.get("provenance", ""),
                description=data.get("description", ""),
                lattice=data.get("lattice", "square"),
                positions=data.get("positions"),
            )
        except PatternError as exc:
            raise PatternError(f"{source}: {exc}") from None

    @classmethod
    def from_json(cls, text: str, source: str = "pattern") -> UnitPattern:
        try:
            data = json.loads(text)
        except (json.JSONDecodeError, RecursionError, ValueError) as exc:  # ValueError: ints of > 4300 digits
            raise PatternError(f"{source}: not valid JSON ({str(exc)[:100]}); fix the file or regenerate it.") \
                from None
        return cls.from_dict(data, source)

    def save(self, path: str | Path) -> Path:
        path = Path(path)
        writer = _formats()[1].get(path.suffix.lower())
        if writer is not None:
            writer(self, path)
        else:
            path.write_text(self.to_json(), encoding="utf-8")
        return path

    @cached_property
    def fingerprint(self) -> str:
        """Content hash (name excluded: two names for the same pattern share a Tangram)."""
        d = self.to_dict()
        for key in ("name", "provenance", "description"):
            d.pop(key)
        return hashlib.sha1(json.dumps(d, sort_keys=True).encode()).hexdigest()[:16]

    def with_lines(self, lines: Iterable[Sequence[Point]], **changes: Any) -> UnitPattern:
        """A copy with other stitching lines (and optionally other fields)."""
        d = dict(
            name=self.name,
            grid=self.grid,
            lines=tuple(tuple(tuple(p) for p in line) for line in lines),
            symmetry=self.symmetry,
            family=self.family,
            column_widths=self.column_widths,
            row_heights=self.row_heights,
            provenance=self.provenance,
            description=self.description,
            lattice=self.lattice,
            positions=self.positions,
        )
        d.update(changes)
        return UnitPattern(**d)  # type: ignore[arg-type]

    def __repr__(self) -> str:
        widths = "" if self.is_uniform else ", non-uniform cells"
        grid = ", triangular grid" if self.lattice == "triangular" else ""
        return f"UnitPattern('{self.name}', {self.X}×{self.Y} cells{grid}, {self.n_lines} lines{widths})"

    def _repr_svg_(self) -> str:
        from .svg import unit_pattern_svg

        return unit_pattern_svg(self)


@dataclass(frozen=True, eq=False)
class FinitePattern:
    """A finite flat smocking pattern: fabric vertices, grid faces, candidate edges and stitching lines.

    Parameters
    ----------
    vertices : (n, 2) float64
        Fabric positions of the grid vertices.
    faces : (f, 4) or (f, 3) int64, or a sequence of index tuples
        Grid faces, counter-clockwise; quads are split along one diagonal by the Tangram.
    lines : tuple of (k,) int64
        Stitching lines as vertex indices in stitching order.
    edges : (e, 2) int64, optional
        Candidate edges (grid edges and diagonals). When omitted: face sides plus both quad diagonals.
    """

    name: str
    vertices: np.ndarray
    faces: Any
    lines: tuple[np.ndarray, ...]
    edges: np.ndarray | None = None
    grid_shape: tuple[int, int] | None = None
    symmetry: int = 2
    unit: UnitPattern | None = None
    tiles: tuple[int, int] | None = None

    def __post_init__(self) -> None:
        V = np.asarray(self.vertices, dtype=np.float64)
        if V.ndim != 2 or V.shape[1] != 2 or len(V) == 0:
            raise PatternError(f"pattern vertices must have shape (n, 2); got {V.shape}.")
        if not np.all(np.isfinite(V)):
            raise PatternError("pattern vertices contain NaN or infinite coordinates; fix the file.")
        V.flags.writeable = False
        object.__setattr__(self, "vertices", V)
        n = len(V)
        faces = [np.asarray(f, dtype=np.int64).ravel() for f in self.faces]
        for k, f in enumerate(faces):
            if len(f) not in (3, 4):
                raise PatternError(f"face {k} has {len(f)} corners; full patterns need triangles or quads.")
            if f.min() < 0 or f.max() >= n:
                raise PatternError(f"face {k} refers to vertex {int(f.max()) + 1} but there are only {n} vertices.")
            if len(set(f.tolist())) != len(f):
                raise PatternError(f"face {k} repeats a vertex; remove the degenerate face.")
        object.__setattr__(self, "faces", tuple(faces))
        if isinstance(self.lines, (str, bytes, dict)) or not hasattr(self.lines, "__len__"):
            raise PatternError(
                f"lines of '{self.name}' must be a sequence of stitching lines, each a sequence of vertex indices; "
                f"got {type(self.lines).__name__} {_short(self.lines)}."
            )
        if len(self.lines) == 0:
            raise PatternError(f"pattern '{self.name}' has no stitching lines; give at least one line.")
        owner = np.full(n, -1, dtype=np.int64)
        lines = []
        for k, line in enumerate(self.lines):
            arr = np.asarray(line, dtype=np.int64).ravel()
            if len(arr) < 2:
                raise PatternError(
                    f"line {k} of '{self.name}' has {len(arr)} point(s); a stitching line needs at least two."
                )
            if arr.min() < 0 or arr.max() >= n:
                raise PatternError(f"line {k} refers to a vertex outside the {n} pattern vertices.")
            for v in arr:
                if owner[v] >= 0:
                    who = "twice in that line" if owner[v] == k else f"by lines {owner[v]} and {k}"
                    p = V[v]
                    raise PatternError(
                        f"vertex {v} at ({p[0]:g}, {p[1]:g}) is used {who}; "
                        "a vertex may belong to one stitching line once."
                    )
                owner[v] = k
            arr.flags.writeable = False
            lines.append(arr)
        object.__setattr__(self, "lines", tuple(lines))
        if self.edges is not None:
            E = np.asarray(self.edges, dtype=np.int64).reshape(-1, 2)
            if len(E) and (E.min() < 0 or E.max() >= n):
                raise PatternError(f"an edge refers to a vertex outside the {n} pattern vertices.")
            object.__setattr__(self, "edges", E)

    @property
    def n_lines(self) -> int:
        return len(self.lines)

    @cached_property
    def line_of(self) -> np.ndarray:
        """(n,) int64 — stitching line of each vertex, -1 for pleat vertices."""
        out = np.full(len(self.vertices), -1, dtype=np.int64)
        for k, line in enumerate(self.lines):
            out[line] = k
        out.flags.writeable = False
        return out

    def candidate_edges(self) -> np.ndarray:
        """(e, 2) int64 — candidate edges: the given ``edges`` plus face sides, or face sides plus quad diagonals."""
        if self.edges is not None:
            sides = [np.stack([f, np.roll(f, -1)], axis=1) for f in self.faces]
            E = np.concatenate([self.edges, *sides])
        else:
            parts = []
            for f in self.faces:
                parts.append(np.stack([f, np.roll(f, -1)], axis=1))
                if len(f) == 4:
                    parts.append(np.array([[f[0], f[2]], [f[1], f[3]]]))
            E = np.concatenate(parts)
        E = np.sort(E, axis=1)
        return np.unique(E, axis=0)

    @cached_property
    def fingerprint(self) -> str:
        h = hashlib.sha1()
        h.update(np.ascontiguousarray(self.vertices).tobytes())
        for f in self.faces:
            h.update(f.tobytes() + b"|")
        for line in self.lines:
            h.update(line.tobytes() + b";")
        if self.edges is not None:
            h.update(self.edges.tobytes())
        return h.hexdigest()[:16]

    def __repr__(self) -> str:
        return f"FinitePattern('{self.name}', {len(self.vertices)} vertices, {self.n_lines} lines)"

    def _repr_svg_(self) -> str:
        from .svg import finite_pattern_svg

        return finite_pattern_svg(self)


# ---------------------------------------------------------------------- other file formats

# Readers (text, source name) -> pattern and writers (unit pattern, path) of other formats, by suffix. The
# model does not import them at module level: :mod:`smocknb.interop` registers .usp and the full-pattern .obj
# on import, and :func:`_formats` imports it on first use (``import smocknb`` imports lazily), so this module
# stays below the format modules.
FORMAT_READERS: dict[str, Callable[[str, str], UnitPattern | FinitePattern]] = {}
FORMAT_WRITERS: dict[str, Callable[[UnitPattern, Path], Any]] = {}


def _formats() -> tuple[dict[str, Any], dict[str, Any]]:
    """The registered readers and writers, with the built-in formats of :mod:`smocknb.interop` loaded."""
    from . import interop  # noqa: F401  (registers .usp and .obj)

    return FORMAT_READERS, FORMAT_WRITERS


# ---------------------------------------------------------------------- built-ins


def _builtin_dir() -> Path:
    packaged = resources.files("smocknb").joinpath("patterns")
    if packaged.is_dir():
        return Path(str(packaged))
    return Path(__file__).resolve().parent.parent / "patterns"


def builtin_names() -> list[str]:
    """Names of the built-in unit patterns, sorted."""
    d = _builtin_dir()
    return sorted(p.stem for p in d.glob("*.json")) if d.is_dir() else []


def list_patterns() -> list[UnitPattern]:
    """All built-in unit patterns."""
    out = []
    for n in builtin_names():
        p = load_pattern(n)
        assert isinstance(p, UnitPattern)
        out.append(p)
    return out


def load_pattern(spec: str | Path | UnitPattern | FinitePattern) -> UnitPattern | FinitePattern:
    """Load a pattern by built-in name or from a file.

    ``spec`` is a built-in name (``"arrow"``), or a path to a unit-pattern JSON, a ``.usp`` unit pattern or
    a full-pattern ``.obj`` (a finite pattern). Raises :class:`PatternError` with a one-line message.
    """
    if isinstance(spec, (UnitPattern, FinitePattern)):
        return spec
    if not isinstance(spec, (str, Path)):
        raise PatternError(f"a pattern is a built-in name or a file path; got {type(spec).__name__}.")
    text = str(spec)
    path = Path(text)
    looks_like_file = path.suffix.lower() in (".json", ".usp", ".obj") or "/" in text or "\\" in text
    if not looks_like_file:
        names = builtin_names()
        key = text.strip().lower().replace("-", "_").replace(" ", "_")
        if key in names:
            f = _builtin_dir() / f"{key}.json"
            return UnitPattern.from_json(f.read_text(encoding="utf-8"), source=f"built-in '{key}'")
        raise PatternError(
            f"unknown pattern '{text}'.{suggest(key, names)} Built-in patterns: {', '.join(names)}; "
            "or give a .json, .usp or .obj file."
        )
    if not path.is_file():
        raise PatternError(f"pattern file '{text}' does not exist; check the path.")
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise PatternError(f"cannot read pattern file '{text}': {exc.strerror}.") from None
    try:
        content = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise PatternError(f"pattern file '{text}' is not UTF-8 text; give a .json, .usp or .obj file.") from None
    reader = _formats()[0].get(path.suffix.lower())
    if reader is not None:
        return reader(content, path.name)
    return UnitPattern.from_json(content, source=path.name)
