"""The ``field`` stage for rotational (RESCH) patterns: N-field, cut graph, integer-grid map and ``Y^c``
(Sec. 5.2.3).

N is the pattern's symmetry. The lattice unit comes from ``field__lines`` (one closed point per ``Y^c``
vertex, :func:`smocknb.seamless.design.lattice_spacing`); ``field__singularity`` k ≠ 0 asks for one
singularity of index k/N near the middle of the surface (a disk needs none; closed surfaces get theirs
from their topology).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import ParameterError
from ..geometry.cones import ConeEdit
from ..geometry.latticemesh import LatticeMesh
from ..mesh import Mesh
from ..seamless.design import build_yc, line_count, open_near, open_points
from ..seamless.openings import _cell_areas, locate_openings, open_cells, parse_openings, remove_cells
from .base import Params, ResultDisplay


@dataclass(frozen=True)
class _Quality:
    report: dict[str, Any]

    def as_dict(self) -> dict[str, Any]:
        return {"lattice_mesh": dict(self.report)}


@dataclass(frozen=True, eq=False, repr=False)
class SeamlessFieldResult(ResultDisplay):
    """``Y^c`` on the surface for an N-fold pattern.

    Attributes
    ----------
    mesh : Mesh ; symmetry : int — N
    yc : LatticeMesh — vertices on the surface (closed points), faces (triangles for N = 3, quads for N = 4)
    singularities : (k, 2) int64 — mesh vertex, index numerator over N of the field's singularities
    scale : float — the lattice unit (one closed-Tangram edge) in mesh units
    report : dict — the lattice mesh's report (valences, edge spread, angle deviation, distance)
    open_centres : (k, 3) float64 ; open_radii : (k,) float64 ; open_fractions : (k,) float64 — the parts left
        unsmocked (``field__open_fraction`` around ``field__open_at``, then ``field__open_around``): their
        centres on the surface, radii (mesh units: the farthest centroid of a cell left out) and share of the
        lattice's area
    open_area_share : float — the surface area the openings leave out (their cells together, each once) over the
        mesh's area: what :meth:`smocknb.Pipeline.verdict` does not count as bare
    moved : (j, 3) int64 — singularities the fold recovery moved (from mesh vertex, to mesh vertex, index
        numerator over N), in order; empty when the rounded map did not fold
    cones : ConeEdit or None — the field's cones cancelled and spread at the lattice's scale by the fold
        recovery (None when the rounded map did not fold)
    """

    mesh: Mesh
    symmetry: int
    yc: LatticeMesh
    singularities: np.ndarray
    scale: float
    params: Params
    report: dict[str, Any]
    open_centres: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    open_radii: np.ndarray = field(default_factory=lambda: np.zeros(0))
    open_fractions: np.ndarray = field(default_factory=lambda: np.zeros(0))
    open_area_share: float = 0.0
    moved: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), dtype=np.int64))
    cones: ConeEdit | None = None

    seamless = True
    uv_faces = None

    @property
    def distortion(self) -> _Quality:
        """The lattice mesh's report, in the place of a translational field's distortion (``as_dict``)."""
        return _Quality(self.report)

    @property
    def n_lines(self) -> int:
        return len(self.yc.V)

    @property
    def singularity_positions(self) -> np.ndarray:
        """(k, 3) float64 — the singularities' points on the surface (their mesh vertices)."""
        return self.mesh.V[self.singularities[:, 0]]

    def moved_rows(self) -> str:
        """The fold recovery's moves as text: index, from vertex → to vertex and the new position."""
        if not len(self.moved):
            return "none"
        N, V = self.symmetry, self.mesh.V
        return f"{len(self.moved)}: " + "; ".join(
            f"{int(k):+d}/{N} vertex {int(v)} → {int(w)} at ({', '.join(f'{x:.3g}' for x in V[int(w)])})"
            for v, w, k in self.moved)

    def cone_rows(self) -> str:
        """The fold recovery's cone edit as text: cones before → after, pairs cancelled, moves apart."""
        c = self.cones
        if c is None or (c.cancelled == 0 and c.spread == 0):
            return "none"
        return (f"{c.before} → {c.after} cones: {c.cancelled} ± pair(s) cancelled, {c.spread} move(s) apart "
                f"(closest pair of one sign {c.closest_before:.2f} → {c.closest_after:.2f} lattice units)")

    def rows(self) -> list[tuple[str, str]]:
        s = self.singularities
        idx = ", ".join(f"{int(i):+d}/{self.symmetry}" for i in s[:8, 1]) + (" …" if len(s) > 8 else "")
        return [("mesh", repr(self.mesh)), ("symmetry", str(self.symmetry)),
                ("Y^c vertices / faces", f"{len(self.yc.V)} / {len(self.yc.F)}"),
                ("lattice unit", f"{self.scale:.3g}"), ("singularities", f"{len(s)} ({idx or 'none'})"),
                ("cones at the lattice's scale (fold recovery)", self.cone_rows()),
                ("singularities moved (fold recovery)", self.moved_rows()),
                ("dropped lattice cells", str(self.yc.dropped_faces)),
                ("vertices relaxed next to squeezed cones", str(self.report.get("relaxed_vertices", 0))),
                ("left open", f"{len(self.open_radii)} part(s), {float(self.open_fractions.sum()):.0%} of the area"
                 if len(self.open_radii) else "nothing")]


def compute_seamless_field(inputs: dict[str, Any], params: Params) -> SeamlessFieldResult:
    """``Y^c`` for the rotational pattern of ``inputs["closing"]`` on ``inputs["mesh"]``."""
    mesh: Mesh = inputs["mesh"]
    closing = inputs["closing"]
    N = int(closing.symmetry)
    if N not in (3, 4, 6):
        raise ParameterError(f"pattern '{closing.pattern.name}' has symmetry {N}; the seamless pipeline designs "
                             "with the RESCH-3, RESCH-4 and RESCH-6 patterns (N = 3, 4, 6).")
    if params.symmetry not in (2, N):
        raise ParameterError(f"field__symmetry={params.symmetry} does not match pattern '{closing.pattern.name}' "
                             f"(symmetry {N}); leave field__symmetry at its default.")
    for name, default in (("rotation", 0.0), ("shift_u", 0.0), ("shift_v", 0.0)):
        if params[name] != default:
            raise ParameterError(f"field__{name} applies to translational patterns; the seamless pipeline of "
                                 f"'{closing.pattern.name}' does not use it (leave it at {default!r}).")
    if params.align == "curvature":
        raise ParameterError(f"field__align='curvature' applies to translational patterns; the seamless field of "
                             f"'{closing.pattern.name}' takes 'boundary', 'direction', 'none' or 'auto'.")
    if params.align == "direction" and params.singularity != 0:
        raise ParameterError("field__align='direction' and field__singularity both set the field's directions; "
                             "use one of them (leave field__singularity at 0 or field__align at 'auto').")
    direction = None
    if params.align == "direction":
        a = np.radians(float(params.direction))
        direction = np.array([np.cos(a), np.sin(a), 0.0])
    openings = parse_openings(params.open_around)
    given = locate_openings(openings, mesh.V, mesh.F)  # before the field: a bad point fails fast
    b = build_yc(mesh.V, mesh.F, N, params.lines, int(params.singularity), rounds=int(params.rounds),
                 align_boundary=params.align == "boundary", direction=direction)
    yc = b.yc
    centres, radii, shares = np.zeros((0, 3)), np.zeros(0), np.zeros(0)
    drop = np.zeros(len(yc.F), dtype=bool)
    if params.open_fraction > 0:  # Fig. 19: a part left unsmocked
        centres = open_points(mesh.V, params.open_at)
        drop, radii, shares = open_near(yc, centres, params.open_fraction)
    if openings:  # around given points, each with its fraction or radius
        d2, r2, s2 = open_cells(yc, openings, given)
        drop |= d2
        centres, radii, shares = np.concatenate([centres, given]), np.concatenate([radii, r2]), np.concatenate(
            [shares, s2])
    opened = 0.0
    if drop.any():
        P = mesh.V[mesh.F]
        mesh_area = 0.5 * float(np.linalg.norm(np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]), axis=1).sum())
        opened = float(_cell_areas(yc)[0][drop].sum()) / max(mesh_area, 1e-300)
        yc = remove_cells(yc, drop)
    rep = yc.report(mesh.V, mesh.F)
    rep["relaxed_vertices"] = int(b.relaxed)  # moved along the surface next to squeezed cones
    if b.count:  # the lattice unit's correction towards field__lines: asked, first, kept, why a rebuild was not kept
        count = dict(b.count)
        if drop.any():
            count["after_openings"] = line_count(yc, N)
        rep["line_count"] = count
    return SeamlessFieldResult(mesh=mesh, symmetry=N, yc=yc, singularities=b.singularities, scale=b.h,
                               params=params, report=rep, open_centres=centres, open_radii=radii,
                               open_fractions=shares, open_area_share=min(opened, 1.0),
                               moved=b.moved if b.moved is not None else np.zeros((0, 3), dtype=np.int64),
                               cones=b.cones)
