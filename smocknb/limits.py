"""Size limits, checked before any work starts.

Each limit keeps one run within minutes and a few GB of memory on a laptop. A request above a limit ends
with a :class:`~smocknb.errors.LimitError` naming the limit and the way around it; the limits are module
constants so that a script can raise one deliberately (``smocknb.limits.MAX_FACES = 500_000``) when it has
the time and memory.

==========================  ==========  ============================================================
limit                       value       way around
==========================  ==========  ============================================================
``MAX_FACES``               200,000     simplify the mesh (e.g. quadric decimation), or raise the limit
``MAX_LINES``               20,000      fewer ``--lines``; split the surface into panels
``MAX_SUBDIVISIONS``        4           fewer ``--subdivisions`` (the preview has ×4 triangles each)
``MAX_PREVIEW_FACES``       2,000,000   fewer subdivisions or tiles
``MAX_SIZE_MM``             5,000       smaller ``--size`` (longest side of the smocked result)
``MAX_PAGES``               2,000       smaller ``--size`` or the single-page PDF
``MAX_PATTERN_CELLS``       4,096       a smaller unit pattern (grid cells X·Y of one unit cell)
``MAX_PATTERN_LINES``       1,024       fewer stitching lines in the unit pattern
``MAX_LINE_POINTS``         64          split the stitching line into shorter ones
``MAX_TANGRAM_FACES``       200,000     fewer tiles (faces of a tiled or full pattern's Tangram)
``MAX_TILES``               2,500       fewer tiles (``--tiles MxN`` with M·N tiles)
==========================  ==========  ============================================================
"""

from __future__ import annotations

import math
from typing import Any

from .errors import LimitError

MAX_FACES = 200_000
MAX_LINES = 20_000
MAX_SUBDIVISIONS = 4
MAX_PREVIEW_FACES = 2_000_000
MAX_SIZE_MM = 5_000.0
MAX_PAGES = 2_000
MAX_PATTERN_CELLS = 4_096
MAX_PATTERN_LINES = 1_024
MAX_LINE_POINTS = 64
MAX_TANGRAM_FACES = 200_000
MAX_TILES = 2_500


def table() -> list[tuple[str, float]]:
    """(name, value) of every limit, for documentation (the README table)."""
    return [(k, v) for k, v in globals().items() if k.startswith("MAX_")]


def check_faces(n_faces: int, name: str = "mesh") -> None:
    """Refuse a target mesh with more than ``MAX_FACES`` triangles."""
    if n_faces > MAX_FACES:
        raise LimitError(f"{name}: {n_faces:,} faces exceed the limit of {MAX_FACES:,} (MAX_FACES); simplify the "
                         "mesh first (e.g. quadric decimation in Blender/MeshLab or trimesh.simplify_quadric_"
                         "decimation), or raise smocknb.limits.MAX_FACES in Python (command line: --max-faces).")


def check_lines(lines: Any) -> None:
    """Refuse asking for more than ``MAX_LINES`` stitching lines."""
    if lines > MAX_LINES:
        raise LimitError(f"{lines:,} stitching lines exceed the limit of {MAX_LINES:,} (MAX_LINES); ask for fewer "
                         "lines or split the surface into panels smocked one by one.")


def check_subdivisions(levels: int) -> None:
    if levels > MAX_SUBDIVISIONS:
        raise LimitError(f"{levels} subdivisions exceed the limit of {MAX_SUBDIVISIONS} (MAX_SUBDIVISIONS; each "
                         "level has four times the triangles); use fewer subdivisions.")


def check_preview_faces(n_faces: int, levels: int) -> None:
    """Refuse a preview whose subdivided fabric would hold more than ``MAX_PREVIEW_FACES`` triangles."""
    est = n_faces * 4 ** max(0, int(levels))
    if est > MAX_PREVIEW_FACES:
        raise LimitError(f"the preview would have about {est:,} triangles, above the limit of "
                         f"{MAX_PREVIEW_FACES:,} (MAX_PREVIEW_FACES); use fewer subdivisions or fewer tiles.")


def check_size_mm(size_mm: float) -> None:
    if not (isinstance(size_mm, (int, float)) and math.isfinite(size_mm)) or not 1.0 <= size_mm <= MAX_SIZE_MM:
        raise LimitError(f"--size must be between 1 and {MAX_SIZE_MM:g} mm (MAX_SIZE_MM); got {size_mm!r}. "
                         "Larger pieces: smock them in panels.")


def check_pages(n_pages: int) -> None:
    if n_pages > MAX_PAGES:
        raise LimitError(f"the tiled PDF would need {n_pages:,} pages, above the limit of {MAX_PAGES:,} "
                         "(MAX_PAGES); use a smaller --size or print pattern_single_page.pdf on a plotter.")


def check_tiles(m: int, n: int) -> None:
    if m < 1 or n < 1 or m * n > MAX_TILES:
        raise LimitError(f"tiles must be at least 1x1 and at most {MAX_TILES:,} tiles in all (MAX_TILES); "
                         f"got {m}x{n}. Use fewer tiles.")


def check_pattern(pattern: Any) -> None:
    """Refuse a unit or finite pattern whose Tangram would be too large to build and close."""
    lines = pattern.lines
    n_lines = len(lines)
    longest = max((len(ln) for ln in lines), default=0)
    if longest > MAX_LINE_POINTS:
        raise LimitError(f"pattern '{pattern.name}': a stitching line has {longest:,} points, above the limit of "
                         f"{MAX_LINE_POINTS} (MAX_LINE_POINTS); split it into shorter lines.")
    grid = getattr(pattern, "grid", None)
    if grid is not None:  # unit pattern
        cells = int(grid[0]) * int(grid[1])
        if cells > MAX_PATTERN_CELLS:
            raise LimitError(f"pattern '{pattern.name}': its {grid[0]}x{grid[1]} grid has {cells:,} cells, above "
                             f"the limit of {MAX_PATTERN_CELLS:,} (MAX_PATTERN_CELLS); use a smaller unit cell.")
        if n_lines > MAX_PATTERN_LINES:
            raise LimitError(f"pattern '{pattern.name}': {n_lines:,} stitching lines in one unit cell exceed the "
                             f"limit of {MAX_PATTERN_LINES:,} (MAX_PATTERN_LINES); use a smaller unit cell.")
    else:
        n_faces = len(pattern.faces)
        if n_faces > MAX_TANGRAM_FACES:
            raise LimitError(f"pattern '{pattern.name}': {n_faces:,} fabric faces exceed the limit of "
                             f"{MAX_TANGRAM_FACES:,} (MAX_TANGRAM_FACES); use fewer tiles.")


__all__ = [k for k in list(globals()) if k.startswith(("MAX_", "check_"))] + ["table"]
