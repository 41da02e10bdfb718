"""The ``field`` stage: direction field, parameterization and the pulled-back closed Tangram ``Y_closed``
(Sec. 5.2.3, App. C, Alg. 2).

For translational patterns (N = 2) a coupled pair of unit, orthogonal, smooth, curl-free fields is
integrated into a near-isometric parameterization (u, v). The closed unit Tangram is tiled over the
parameter domain at the scale that gives about ``lines`` stitching lines, every tiled stitching-line point
is located in the parameterization (KD-tree, no scan over faces) and mapped to 3D barycentrically.
"""

from __future__ import annotations

import hashlib
import json
from collections import OrderedDict
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import MeshError, NothingFitsError, ParameterError
from ..geometry import field as _gfield
from ..geometry.field import (
    CG_RATIO,
    Distortion,
    FieldIteration,
    coupled_curl_free_fields,
    distortion,
    face_frames,
    quarter_angle,
    shifted_factors,
    smoothest_field,
    smoothness_operator,
)
from ..geometry.locate import TriangleLocator
from ..geometry.meshops import triangle_areas
from ..geometry.threads import serial_blas
from ..mesh import Mesh
from .base import Param, Params, ResultDisplay

PARAMS = (
    Param("symmetry", 2, "Symmetry N of the field: 2 for translational patterns; a rotational (RESCH) pattern takes "
          "its own N (3, 4 or 6), which this may leave at 2 or must match.",
          "choice", choices=(2, 3, 4, 6)),
    Param("lines", 300, "About how many stitching lines the pattern should have.", "int", 4, 200000),
    Param("rotation", 0.0, "Rotation of the field and of the tiling, in degrees, from the canonical orientation "
          "(the first lattice direction along the longest side of the mesh's bounding box).", "float", -180.0, 180.0),
    Param("shift_u", 0.0, "Shift of the tiling along its first period, in periods.", "float", -1.0, 1.0),
    Param("shift_v", 0.0, "Shift of the tiling along its second period, in periods.", "float", -1.0, 1.0),
    Param("align", "auto", "Align the field: 'curvature' (translational patterns, not in the paper: the best global "
          "rotation to the surface's principal curvature directions, then each face's field pulled towards them "
          "where the surface is anisotropic at the cell's scale, so that planar cells lie on it), 'boundary' (best "
          "global rotation to the boundary tangents; rotational patterns: one of the N directions follows the "
          "boundary), 'direction' (to the world direction at field__direction degrees in the xy-plane; rotational "
          "patterns: on every face it is not normal to), 'none', or 'auto' (the default: 'curvature' for a "
          "pattern whose closed Tangram is a mesh of rigid planar faces, such as BRICK; 'none' otherwise).",
          "choice", choices=("auto", "none", "boundary", "direction", "curvature")),
    Param("direction", 0.0, "World direction for align='direction': angle in the xy-plane, degrees from +x.",
          "float", -180.0, 180.0),
    Param("iterations", 30, "Rounds of Alg. 2 with field__schedule 'paper' (λ_s ×0.8 per round; it stops earlier "
          "once the field changes by less than 1e-4).", "int", 1, 500),
    Param("schedule", "fast", "Disk surfaces: 'fast' (the default: 6 rounds of Alg. 2, λ_s falling from 10 to the "
          "paper's 30th-round value 10·0.8^29 over them) or 'paper' (λ_s ×0.8 per round, field__iterations rounds). "
          "Surfaces that are not disks always take 'paper'.", "choice", choices=("fast", "paper")),
    Param("singularity", 0, "Rotational patterns: ask for one singularity of index k/N near the middle of the "
          "surface (k = this value; 0: only those the topology forces).", "int", -2, 2),
    Param("rounds", 0, "Rotational patterns: rounds of Alg. 1 (curl-free and unit-norm terms) that optimise the "
          "smoothest N-field before its integration (0: the smoothest field alone).", "int", 0, 20),
    Param("open_fraction", 0.0, "Rotational patterns: leave this fraction of the surface area unsmocked around "
          "field__open_at (Fig. 19: an opening to turn the smocked result inside out).", "float", 0.0, 0.5),
    Param("open_at", "top", "Where field__open_fraction leaves the surface open: around its highest point "
          "(largest z), its lowest, or both.", "choice", choices=("top", "bottom", "both")),
    Param("open_around", "", "Rotational patterns: parts left unsmocked around given points, each "
          "'X,Y,Z:fraction=F' (F of the area nearest the point) or 'X,Y,Z:radius=R' (mesh units; X,Y,Z may be "
          "'top' or 'bottom'), joined by ';'; a list of {'at': (x, y, z), 'fraction'|'radius': value} works too.",
          "text", parse=lambda value, key: _normalize_openings(value, key)),
)


def _normalize_openings(value: Any, key: str) -> str:
    """:func:`smocknb.seamless.openings.normalize_openings`, imported when a value is given: the seamless
    modules it brings (lattice meshes, charts, cuts) are not loaded for a translational design."""
    from ..seamless.openings import normalize_openings

    return normalize_openings(value, key)


@dataclass(frozen=True, eq=False, repr=False)
class FieldResult(ResultDisplay):
    """Direction field, parameterization and the tiled closed Tangram pulled back to the surface.

    Attributes
    ----------
    mesh : Mesh
    U, V : (m,) complex128 — the coupled fields (gradients of u, v) in the face frames
    uv : (n, 2) float64 — the parameterization
    distortion : Distortion — area / angle distortion of the parameterization (Fig. 30)
    symmetry : int — N (2 here)
    singularities : (k, 2) int64 — (vertex, index numerator over N); empty for N = 2 on a disk
    scale : float — size of one closed unit cell in parameter units
    rotation : float — rotation applied to the field (radians, counter-clockwise about the normal), measured
        from the canonical orientation (the first field direction along the longest bounding-box axis)
    keep : (A, B, n_unit_lines) bool ; lattice_lo : (2,) int64 — which tiled line copies fall inside
    line_uv : (A, B, n_unit_lines, 2) float64 — their positions in the parameter plane
    line_xyz : (A, B, n_unit_lines, 3) float64 — their 3D positions (valid where ``keep``)
    uv_faces : (m, 3) int64 or None — faces over the rows of ``uv`` when the surface was cut open (not a disk:
        ``uv`` then lives on the cut mesh, ``uv_vertex`` (nc,) gives the mesh vertex of each row); None on disks
    seam_translations : (g, 2) int64 — lattice translations (in periods) identifying line copies across the
        seams, ``±k_c`` and their pairwise sums; empty on disks
    seam_vertices : tuple of (L+1,) int64 — mesh vertices along every seam chain of the cut (empty on disks)
    """

    mesh: Mesh
    U: np.ndarray
    V: np.ndarray
    uv: np.ndarray
    distortion: Distortion
    history: tuple[FieldIteration, ...]
    symmetry: int
    singularities: np.ndarray
    scale: float
    rotation: float
    keep: np.ndarray
    lattice_lo: np.ndarray
    line_uv: np.ndarray
    line_xyz: np.ndarray
    params: Params
    uv_faces: np.ndarray | None = None
    uv_vertex: np.ndarray | None = None
    seam_translations: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), dtype=np.int64))
    seam_vertices: tuple[np.ndarray, ...] = ()
    align: str = "none"  # the alignment applied (field__align with 'auto' resolved)
    misalignment: float = float("nan")  # align 'curvature': RMS angle to the principal directions (degrees)
    # align 'curvature': 'pulled' (turned and pulled towards the principal directions), 'isotropic' (no anisotropy
    # above the fits' noise: neither), 'rotation only' (not a disk: turned, not pulled) or 'dropped' (the pull
    # folded the parameterization: the unaligned field); '' for the other alignments
    align_state: str = ""

    @property
    def n_lines(self) -> int:
        return int(self.keep.sum())

    def rows(self) -> list[tuple[str, str]]:
        d = self.distortion
        return [("mesh", repr(self.mesh)), ("symmetry", str(self.symmetry)),
                ("stitching lines (tiled inside)", str(self.n_lines)), ("cell scale", f"{self.scale:.3g}"),
                ("area distortion (mean)", f"{d.area_mean:.3g}"), ("angle distortion (mean)", f"{d.angle_mean:.3g}"),
                ("flipped faces", str(d.flipped)), ("iterations", str(len(self.history))),
                ("seams", f"{len(self.seam_vertices)} chains, translations {self.chain_translations()}")
                if self.uv_faces is not None else ("seams", "none (disk)"),
                ("cell stretch (2–98 %)", f"×{self.cell_stretch():.2f}"),
                ("alignment", self.align if self.align != "curvature"
                 else self._curvature_row())]

    @property
    def pulled(self) -> bool:
        """Whether the curvature alignment pulled the field towards the principal directions."""
        return self.align_state == "pulled"

    def _curvature_row(self) -> str:
        rms = f"RMS {self.misalignment:.1f}° from the principal directions"
        return {"pulled": f"curvature ({rms})",
                "isotropic": "curvature: none to follow (no anisotropy above the fits' noise)",
                "rotation only": f"curvature, rotation only (not a disk; {rms})",
                "dropped": f"curvature dropped: its pull folded the parameterization (unaligned, {rms})"
                }.get(self.align_state, f"curvature ({rms})")

    def cell_stretch(self) -> float:
        """Ratio of the largest to the smallest cell size the tiling needs (2–98 % of the area; see
        :func:`~smocknb.stages.periodic_field.cell_stretch`)."""
        from .periodic_field import cell_stretch

        return cell_stretch(self.distortion.sigma, triangle_areas(self.mesh.V, self.mesh.F))

    def chain_translations(self) -> str:
        g = self.seam_translations
        pos = g[(g[:, 0] > 0) | ((g[:, 0] == 0) & (g[:, 1] > 0))] if len(g) else g
        return ", ".join(f"({a}, {b})" for a, b in pos[:4]) or "0"


def _boundary_phase(mesh: Mesh, fr: Any, U: np.ndarray) -> float:
    """Global rotation that best aligns U (4-fold: U, V, −U, −V) with the boundary tangents, each boundary edge
    in the frame of its face and weighted by its length."""
    H = mesh.F[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)  # half-edges, face by face
    key = np.minimum(H[:, 0], H[:, 1]) * len(mesh.V) + np.maximum(H[:, 0], H[:, 1])
    _, inv, cnt = np.unique(key, return_inverse=True, return_counts=True)
    h = np.flatnonzero(cnt[inv] == 1)  # boundary half-edges
    if len(h) == 0:
        return 0.0
    f = h // 3
    E = mesh.V[H[h, 1]] - mesh.V[H[h, 0]]
    t = np.einsum("ij,ij->i", E, fr.e1[f]) + 1j * np.einsum("ij,ij->i", E, fr.e2[f])
    length = np.abs(t)
    z = np.sum(length * (t / np.maximum(length, 1e-300) / U[f]) ** 4)
    return float(np.angle(z) / 4)


def _direction_phase(fr: Any, U: np.ndarray, angle: float) -> float:
    """Global rotation that best aligns U with a world direction (projected onto every face)."""
    return _vector_phase(fr, U, np.array([np.cos(angle), np.sin(angle), 0.0]))


def _vector_phase(fr: Any, U: np.ndarray, d: np.ndarray) -> float:
    """Global rotation that best aligns U with the 3D direction ``d`` projected onto every face (faces
    weighted by area and by how much of ``d`` lies in them)."""
    z = fr.to_complex(np.broadcast_to(np.asarray(d, dtype=np.float64), fr.e1.shape))
    w = fr.area * np.abs(z)
    return float(np.angle(np.sum(w * (z / np.maximum(np.abs(z), 1e-300)) / U)))


def canonical_axis(V: np.ndarray) -> np.ndarray:
    """(3,) — the world axis (+x, +y or +z) along the longest side of the bounding box of ``V``.

    Sides within 1e-6 (relative) of the longest count as equally long and the first of x, y, z is taken,
    so the choice is exact for symmetric meshes and does not depend on units.
    """
    ext = np.ptp(np.asarray(V, dtype=np.float64), axis=0)
    k = int(np.flatnonzero(ext >= ext.max() * (1 - 1e-6))[0])
    return np.eye(3)[k]


def canonical_phase(mesh: Mesh, fr: Any, U: np.ndarray) -> float:
    """Global rotation that turns the smoothest field ``U`` (whose phase is whatever the eigen-solver
    returned) to the canonical orientation: ``U`` along :func:`canonical_axis` projected onto the faces."""
    return _vector_phase(fr, U, canonical_axis(mesh.V))


FAST_ROUNDS = 6  # rounds of the 'fast' disk schedule (python bench/field_schedule.py)
PAPER_DECAY = 0.8  # λ_s per round in Alg. 2
PAPER_LAST = 29  # the fast schedule ends at λ_s of the paper schedule's 30th round, 10·0.8^29


def disk_schedule(schedule: str, iterations: int) -> tuple[int, float]:
    """(rounds, λ_s factor per round) of Alg. 2 on a disk.

    'paper': ``iterations`` rounds at ×0.8. 'fast': :data:`FAST_ROUNDS` rounds whose factor takes λ_s to
    ``10·0.8^29`` in the last one — the same continuation from a smooth to a near-isometric field in fewer,
    larger steps. Each round costs one factorization of the smoothing system (most of the stage's time)."""
    if schedule == "paper":
        return iterations, PAPER_DECAY
    return FAST_ROUNDS, PAPER_DECAY ** (PAPER_LAST / (FAST_ROUNDS - 1))


def _non_disk_message(mesh: Mesh) -> str:
    """One line: why a translational pattern cannot smock this surface (yet), and what can."""
    t = mesh.topology()
    if t["boundary_loops"] == 0 and t["genus"] == 0:
        return (f"'{mesh.name}' is a closed surface of genus 0: a translational pattern cannot cover it, because "
                "any direction field on it needs singularities (their indices sum to 2) and a translational "
                "pattern has no rotational symmetry to absorb them; only rotational patterns (symmetry 3, 4 or 6) "
                "can; leave a part of it open (a hole makes it a disk, two make a cylinder) to smock it "
                "with a translational pattern.")
    return (f"'{mesh.name}' is a closed surface of genus {t['genus']}: a translational pattern cannot cover it "
            f"(a direction field on it needs singularities, their indices summing to {2 - 2 * t['genus']}); only "
            "rotational patterns (symmetry 3, 4 or 6) can — or leave a part of the surface open (cut a hole).")


def check_topology(mesh: Mesh, pattern: Any = None) -> None:
    """Raise :class:`MeshError` when a translational pattern cannot serve ``mesh``: a closed surface other than
    a torus needs singularities. Disks, cylinders (several boundary loops), tori and surfaces with handles and
    at least one boundary loop are tiled (across seams when not a disk).

    Cheap (topology only), so the Pipeline calls it before the closing stage."""
    if pattern is not None and getattr(pattern, "symmetry", 2) != 2:
        return  # rotational patterns take singularities (the seamless pipeline)
    t = mesh.topology()
    if t["boundary_loops"] == 0 and t["genus"] != 1:
        raise MeshError(_non_disk_message(mesh))


def compute_field(inputs: dict[str, Any], params: Params) -> FieldResult:
    """Compute the field, the parameterization and the pulled-back tiled closed Tangram."""
    closing = inputs["closing"]
    if closing.symmetry != 2:  # rotational (RESCH) patterns: the seamless pipeline
        from .seamless_field import compute_seamless_field

        return compute_seamless_field(inputs, params)  # type: ignore[return-value]
    # one BLAS thread, as in the optimize rounds: the eigen-solve's and the solvers' reductions then add up in
    # the same order on any machine, so a design does not depend on its core count (BRICK on `mixed` at 1,000
    # lines converged with one thread and missed with two before; python bench/brick_alignment.py)
    with serial_blas():
        return _translational_field(inputs, params)


def _translational_field(inputs: dict[str, Any], params: Params) -> FieldResult:
    mesh: Mesh = inputs["mesh"]
    closing = inputs["closing"]
    if params.open_fraction != 0.0 or params.open_around:
        raise ParameterError("field__open_fraction and field__open_around apply to rotational patterns (RESCH-3, "
                             "RESCH-4); leave a translational design open by cutting a hole in the mesh.")
    if params.singularity != 0:
        raise ParameterError("field__singularity applies to rotational patterns (RESCH-3, RESCH-4); a "
                             "translational pattern has no singularities (leave it at 0).")
    if params.rounds != 0:
        raise ParameterError("field__rounds applies to rotational patterns (RESCH-3, RESCH-4); a translational "
                             "field is optimised by field__iterations of Alg. 2 (leave field__rounds at 0).")
    if params.symmetry != 2:
        raise ParameterError(
            f"field__symmetry={params.symmetry} is for rotational (RESCH) patterns, and pattern "
            f"'{closing.pattern.name}' is translational: leave field__symmetry at 2, or design with resch_3 or "
            "resch_4 (their symmetry is taken from the pattern)."
        )
    if not closing.well_constrained:
        raise ParameterError(f"pattern '{closing.pattern.name}' is ill-constrained ({closing.reason}); choose "
                             "a pattern that closes (smocknb patterns).")
    check_topology(mesh)
    align = resolve_align(params.align, closing)
    if not mesh.is_disk:
        fr, _factors, U0, applied, pull = _start_field(mesh, params, disk=False, align=align)
        return _compute_periodic(mesh, fr, U0, closing, params, applied, pull, align)
    par = disk_parameterization(mesh, params, align=align)
    if par.distortion.flipped > 0.05 * len(mesh.F):
        raise MeshError(f"the parameterization of '{mesh.name}' folds over ({par.distortion.flipped} flipped faces); "
                        "the surface is too curved for a singularity-free translational pattern.")
    keep, lo, line_uv, line_xyz, scale = _pullback(mesh, par.uv, closing, params)
    return FieldResult(mesh=mesh, U=par.U, V=par.V, uv=par.uv, distortion=par.distortion, history=par.history,
                       symmetry=2, singularities=np.zeros((0, 2), dtype=np.int64), scale=scale,
                       rotation=par.rotation, keep=keep, lattice_lo=lo, line_uv=line_uv, line_xyz=line_xyz,
                       params=params, align=align, misalignment=par.misalignment, align_state=par.align_state)


def resolve_align(align: str, closing: Any) -> str:
    """``field__align`` with 'auto' resolved for the pattern closed in ``closing``: 'curvature' when its closed
    Tangram is a mesh of rigid planar faces (:attr:`ClosingResult.planar_quads`), 'none' otherwise."""
    if align != "auto":
        return align
    return "curvature" if getattr(closing, "planar_quads", False) else "none"


# where the surface is anisotropic at the cell's scale, Alg. 2's closeness targets turn towards the nearest
# principal direction by the fraction min(1, CURVATURE_PULL · a / (a + a_ref)) of the angle between them, with
# a = (k1 − k2)² h² per face and a_ref the larger of its median over the surface and CURVATURE_FLOOR (below
# which a cell is planar to within 3 % of its side anyway; on a sphere or a plane nothing turns). BRICK on the
# realistic surfaces (python bench/realistic.py --patterns brick --set field__align=none / curvature): README
# "What BRICK needs: a tiling along the curvature"
CURVATURE_PULL = 1.0
CURVATURE_FLOOR = 1e-3
# the fits' scale, in cell sizes h
CURVATURE_FIT = 1.0
# a fit's anisotropy counts where it exceeds this many times its noise's mean (the noise's |q|² is a chi-square of
# two degrees of freedom: a pure-noise fit exceeds 3 times its mean with probability e⁻³, 5 %)
CURVATURE_NOISE = 3.0
# faces sampled for the curvature fits, per stitching line asked for (each face takes its nearest sample's fit)
CURVATURE_SAMPLES = 8


def curvature_pull(mesh: Mesh, fr: Any, lines: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Per face: a principal direction as a unit complex number in the face frame, the pull's weight β in [0, 1]
    and the anisotropy ``(k1 − k2)² h²`` at the cell's scale ``h = √(area / lines)`` (0 where it is not above the
    fits' noise or below :data:`CURVATURE_FLOOR`); and how many faces share one fit
    (:func:`smocknb.geometry.resolution.principal_directions`, fitted at up to ``CURVATURE_SAMPLES · lines``
    face centroids)."""
    from scipy.spatial import cKDTree

    from ..geometry.resolution import principal_directions

    h = float(np.sqrt(fr.area.sum() / max(int(lines), 1)))
    fit = CURVATURE_FIT * h
    C = mesh.V[mesh.F].mean(axis=1)
    m = len(C)
    n_s = min(m, CURVATURE_SAMPLES * max(int(lines), 1))
    sample = np.unique(np.linspace(0, m - 1, n_s).round().astype(np.int64))
    d1, a, a_noise = principal_directions(mesh.V, mesh.F, C[sample], fit)
    # only anisotropy well above what the fit's noise alone gives counts; where no more fits pass that test than
    # twice the share pure noise would pass (a noisy plane), none does
    real = a > CURVATURE_NOISE * a_noise
    if real.mean() < 2 * np.exp(-CURVATURE_NOISE):
        real[:] = False
    a = np.where(real, a, 0.0) * (h / fit) ** 2  # (k1 − k2)² h² at the cell's size h
    a[a < CURVATURE_FLOOR] = 0.0  # a sphere, or a cell planar to 3 % of its side anyway
    if len(sample) < m:
        near = cKDTree(C[sample]).query(C)[1]
        d1, a = d1[near], a[near]
    t = fr.to_complex(d1)
    t = t / np.maximum(np.abs(t), 1e-300)
    ref = max(float(np.median(a)), CURVATURE_FLOOR)
    beta = np.minimum(1.0, CURVATURE_PULL * a / (a + ref))
    return t, beta, a, m / len(sample)


def _curvature_phase(fr: Any, U: np.ndarray, t: np.ndarray, a: np.ndarray, group: float = 1.0) -> float:
    """Global rotation that best aligns U (4-fold) with the principal directions ``t``, faces weighted by area
    and anisotropy ``a``: the twist of a cell at angle θ to them goes like (k1 − k2) sin 2θ, and
    Σ w sin² 2θ is least at this phase. 0 where the surface has no anisotropy, or where the directions do not
    agree better than random ones would (|Σ w e^{4iθ}| within 3 standard deviations of a random walk of the
    weights, ``group`` faces sharing one fit)."""
    w = fr.area * a
    z = np.sum(w * (t * np.conj(U) / np.maximum(np.abs(U), 1e-300)) ** 4)
    if not abs(z) ** 2 > 9.0 * group * float(w @ w):
        return 0.0
    return float(np.angle(z) / 4)


def misalignment_deg(fr: Any, U: np.ndarray, t: np.ndarray, a: np.ndarray) -> float:
    """Anisotropy- and area-weighted RMS angle (degrees) between ``U`` and the nearest principal direction (NaN
    where no face has any anisotropy)."""
    w = fr.area * a
    if not w.sum() > 0:
        return float("nan")
    d = quarter_angle(t, U)
    return float(np.degrees(np.sqrt(w @ d ** 2 / w.sum())))


def _start_field(mesh: Mesh, params: Params, disk: bool, align: str | None = None
                 ) -> tuple[Any, Any, np.ndarray, float, tuple[np.ndarray, np.ndarray, np.ndarray] | None]:
    """(frames, shifted factors or None, the smoothest field turned to the canonical orientation and then by
    the alignment ``align`` (default ``params.align``) and ``field__rotation``, that rotation in radians, and
    for 'curvature' the principal directions, the pull's weights and the anisotropy per face (None otherwise))."""
    align = params.align if align is None else align
    fr = face_frames(mesh.V, mesh.F)
    D = smoothness_operator(fr)
    factors = shifted_factors(fr, D) if disk else None  # one ordering for the eigen-solve and Alg. 2
    U0 = smoothest_field(fr, D, factors)
    U0 = U0 * np.exp(1j * canonical_phase(mesh, fr, U0))  # no dependence on the eigen-solver's phase
    applied = 0.0
    pull = None
    if align == "boundary":
        applied = _boundary_phase(mesh, fr, U0)
    elif align == "direction":
        applied = _direction_phase(fr, U0, np.deg2rad(params.direction))
    elif align == "curvature":
        t, beta, a, group = curvature_pull(mesh, fr, params.lines)
        applied = _curvature_phase(fr, U0, t, a, group)
        pull = (t, beta, a)
    applied += np.deg2rad(params.rotation)
    return fr, factors, U0 * np.exp(1j * applied), float(applied), pull


@dataclass(frozen=True, eq=False)
class DiskParameterization:
    """Alg. 2's result on a disk, before the tiling: what :func:`disk_parameterization` keeps.

    Attributes
    ----------
    uv : (n, 2) float64, read-only — the parameterization
    U, V : (m,) complex128, read-only — its gradients in the face frames
    distortion : Distortion
    history : tuple of FieldIteration
    rotation : float — the rotation applied to the field (radians, from the canonical orientation)
    misalignment : float — with the curvature alignment, :func:`misalignment_deg` of ``U`` (NaN otherwise)
    align_state : str — with the curvature alignment, 'pulled' (Alg. 2's targets pulled towards the principal
        directions), 'isotropic' (no anisotropy above the fits' noise: neither turned nor pulled) or 'dropped'
        (the pull, at full and at half strength, folded the parameterization more than the unaligned field does;
        then the result is the unaligned field, turned by ``field__rotation`` only); '' otherwise
    """

    uv: np.ndarray
    U: np.ndarray
    V: np.ndarray
    distortion: Distortion
    history: tuple[FieldIteration, ...]
    rotation: float
    misalignment: float = float("nan")
    align_state: str = ""

    @property
    def nbytes(self) -> int:
        """Bytes of its arrays (``uv``, ``U``, ``V``, the distortion's ``sigma``): what the cache keeps."""
        return int(self.uv.nbytes + self.U.nbytes + self.V.nbytes + self.distortion.sigma.nbytes)


# Parameterizations of disks kept in this process (least recently used dropped first): Alg. 2's field depends
# on the surface and on the field parameters that orient and schedule it, not on the pattern, the number of
# lines or the tiling's shift, so another pattern or line count on the same mesh only tiles it again. Bounded
# by count and by the bytes of the kept arrays (48 per face and 16 per vertex, about 56 per face on a disk:
# python bench/field_factor.py --profile): 8 parameterizations up to ~75,000 faces, 2 at the face limit
CACHE_SIZE = 8
CACHE_BYTES = 32 * 2**20
_CACHE: OrderedDict[str, DiskParameterization] = OrderedDict()
_FIELD_KEYS = ("symmetry", "rotation", "align", "direction", "iterations", "schedule")


def clear_cache() -> None:
    """Forget every parameterization :func:`disk_parameterization` keeps."""
    _CACHE.clear()


def disk_parameterization(mesh: Mesh, params: Params, cache: bool = True, align: str | None = None
                          ) -> DiskParameterization:
    """The smoothest field (App. C), turned as ``params`` ask, integrated by Alg. 2 into ``uv`` on a disk.

    ``cache``: return the result of an earlier call on a mesh of the same vertices and faces with the same
    orienting and scheduling parameters (``field__symmetry, rotation, align, direction, iterations,
    schedule``) when this process still keeps it (at most :data:`CACHE_SIZE` results of together at most
    :data:`CACHE_BYTES`, besides the latest; :func:`clear_cache`), and keep this one. Cached or not, the
    result is the same; its arrays are read-only. ``align``: ``params.align`` resolved (:func:`resolve_align`;
    default ``params.align``, with 'auto' taken as 'none'). With 'curvature' the field also depends on
    ``field__lines`` (the cell's scale of the curvature fits)."""
    align = resolve_align(params.align, None) if align is None else align
    key = None
    if cache:
        keys = {k: params[k] for k in _FIELD_KEYS}
        keys["align"] = align
        if align == "curvature":
            keys["lines"] = params.lines
        text = json.dumps([mesh.fingerprint, keys,
                           [FAST_ROUNDS, PAPER_DECAY, PAPER_LAST, CG_RATIO, _gfield.FIELD_CHOLESKY,
                            CURVATURE_PULL, CURVATURE_FLOOR, CURVATURE_FIT, CURVATURE_NOISE, CURVATURE_SAMPLES,
                            PULL_REPAIRS, PULL_REPAIR_RINGS, PULL_STRENGTHS]],
                          sort_keys=True,
                          default=repr)
        key = hashlib.sha1(text.encode()).hexdigest()
        hit = _CACHE.get(key)
        if hit is not None:
            _CACHE.move_to_end(key)
            return hit
    fr, factors, U0, applied, pull = _start_field(mesh, params, disk=True, align=align)
    rounds, decay = disk_schedule(params.schedule, params.iterations)
    turn = applied - float(np.deg2rad(params.rotation))  # the curvature alignment's global rotation

    def solve(p: tuple[np.ndarray, np.ndarray] | None, start: np.ndarray = U0
              ) -> tuple[np.ndarray, np.ndarray, list, Distortion]:
        u_, v_, h_ = coupled_curl_free_fields(fr, start, iterations=rounds, decay=decay, factors=factors,
                                              cg_ratio=CG_RATIO, pull=p)
        return u_, v_, h_, distortion(fr, u_, v_)

    state = "" if pull is None else "isotropic"
    if _pulled(pull) is None:
        u, v, hist, dist = solve(None)
    else:
        assert pull is not None
        u, v, hist, dist, pulled = _unfolded_pull(mesh, solve, pull, U0 * np.exp(-1j * turn))
        state = "pulled" if pulled else "dropped"
        if not pulled:
            applied -= turn  # the unaligned field: the canonical orientation turned by field__rotation only
    arrays = (np.stack([u, v], axis=1), fr.gradient(u), fr.gradient(v), dist.sigma)
    for a in arrays:
        a.flags.writeable = False
    off = misalignment_deg(fr, arrays[1], pull[0], pull[2]) if pull is not None else float("nan")
    par = DiskParameterization(arrays[0], arrays[1], arrays[2], dist, tuple(hist), applied, off, state)
    if key is not None:
        _CACHE[key] = par
        while len(_CACHE) > 1 and (len(_CACHE) > CACHE_SIZE
                                   or sum(p.nbytes for p in _CACHE.values()) > CACHE_BYTES):
            _CACHE.popitem(last=False)
    return par


# a curvature-aligned parameterization that folds is solved again with no pull on the faces within
# PULL_REPAIR_RINGS vertex rings of its folded ones, at most PULL_REPAIRS times (kept while it folds no more)
PULL_REPAIRS = 3
PULL_REPAIR_RINGS = 3
# the pull's strengths tried in turn, as fractions of CURVATURE_PULL's
PULL_STRENGTHS = (1.0, 0.5)


def _faces_near(F: np.ndarray, mask: np.ndarray, rings: int) -> np.ndarray:
    """(m,) bool — the faces within ``rings`` vertex rings of the faces in ``mask``."""
    import scipy.sparse as sp

    m, n = len(F), int(F.max()) + 1
    A = sp.csr_matrix((np.ones(3 * m), (np.repeat(np.arange(m), 3), F.ravel())), shape=(m, n))
    out = mask.copy()
    for _ in range(rings):
        out = (A @ (A.T @ out.astype(np.float64))) > 0
    return out


def _unfolded_pull(mesh: Mesh, solve: Any, pull: tuple[np.ndarray, np.ndarray, np.ndarray],
                   plain: np.ndarray) -> tuple:
    """Alg. 2 with the strongest pull that folds the parameterization no more than the unaligned field (the
    start ``plain``: canonical orientation and ``field__rotation`` only) does: the pull ``pull[1]`` at full and at
    half strength (``PULL_STRENGTHS``), each repaired up to ``PULL_REPAIRS`` times by dropping the pull within
    ``PULL_REPAIR_RINGS`` rings of the faces it folds (those the unaligned field does not fold); else the
    unaligned field. ``solve(pull or None, start)`` runs Alg. 2 (the unaligned field only once a pull folds).
    Returns ``(u, v, history, distortion, pulled)``."""
    unaligned: list = []

    def base() -> tuple:
        if not unaligned:
            unaligned.extend(solve(None, plain))
        return tuple(unaligned)

    for strength in PULL_STRENGTHS:
        beta = strength * pull[1]
        u, v, hist, dist = solve((pull[0], beta))
        for _ in range(PULL_REPAIRS + 1):
            if dist.flipped == 0 or dist.flipped <= base()[3].flipped:
                return u, v, hist, dist, True
            folded = (dist.sigma[:, 1] <= 0) & ~(base()[3].sigma[:, 1] <= 0)
            beta = np.where(_faces_near(mesh.F, folded, PULL_REPAIR_RINGS), 0.0, beta)
            if not beta.any():
                break
            u2, v2, hist2, dist2 = solve((pull[0], beta))
            if dist2.flipped > dist.flipped:
                break
            u, v, hist, dist = u2, v2, hist2, dist2
    return (*base(), False)


def _pulled(pull: tuple[np.ndarray, np.ndarray, np.ndarray] | None) -> tuple[np.ndarray, np.ndarray] | None:
    """The (directions, weights) that Alg. 2 turns its targets by, or None when nothing turns."""
    return (pull[0], pull[1]) if pull is not None and pull[1].any() else None


def _compute_periodic(mesh: Mesh, fr: Any, U0: np.ndarray, closing: Any, params: Params,
                      applied: float, pull: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
                      align: str = "none") -> FieldResult:
    """The non-disk branch: Alg. 2 with period jumps, seam translations on the pattern's lattice."""
    from .periodic_field import periodic_distortion, periodic_tiling

    pt = periodic_tiling(mesh, fr, U0, closing, params, _tile)  # the curvature alignment: its rotation only
    dist = periodic_distortion(pt)
    uv = pt.map.uv
    U, V = pt.frames.gradient(uv[:, 0]), pt.frames.gradient(uv[:, 1])
    off = misalignment_deg(fr, U, pull[0], pull[2]) if pull is not None else float("nan")
    return FieldResult(mesh=mesh, U=U, V=V, uv=uv, distortion=dist, history=tuple(pt.history), symmetry=2,
                       singularities=np.zeros((0, 2), dtype=np.int64), scale=pt.scale, rotation=float(applied),
                       keep=pt.keep, lattice_lo=pt.lattice_lo, line_uv=pt.line_uv, line_xyz=pt.line_xyz,
                       params=params, uv_faces=pt.map.faces, uv_vertex=pt.map.cut_to_vertex,
                       seam_translations=pt.translations, seam_vertices=tuple(pt.cut.chain_vertices), align=align,
                       misalignment=off, align_state="" if pull is None else "rotation only")


def _pullback(mesh: Mesh, uv: np.ndarray, closing: Any, params: Params):
    P = uv[mesh.F]
    uv_area = 0.5 * np.abs((P[:, 1, 0] - P[:, 0, 0]) * (P[:, 2, 1] - P[:, 0, 1])
                           - (P[:, 2, 0] - P[:, 0, 0]) * (P[:, 1, 1] - P[:, 0, 1]))
    A_uv = float(uv_area.sum())
    center = (uv_area @ ((P[:, 0] + P[:, 1] + P[:, 2]) / 3.0)) / A_uv  # (P.mean(axis=1) to the bit)
    T = closing.periods_closed
    Y = closing.line_points_closed
    Y = Y - Y.mean(axis=0)
    n_unit = len(Y)
    det = abs(float(np.linalg.det(T)))
    loc = TriangleLocator(uv, mesh.F)
    scale = float(np.sqrt(A_uv * n_unit / (params.lines * det)))
    for _ in range(3):
        keep, lo, line_uv, tri, bary = _tile(uv, center, Y, T, scale, params, loc)
        got = int(keep.sum())
        if got == 0:
            scale *= 0.5
            continue
        ratio = got / params.lines
        if abs(ratio - 1) < 0.03:
            break
        scale *= float(np.sqrt(ratio))
    if not keep.any():
        raise NothingFitsError("no stitching line fits on the surface; raise field__lines.")
    xyz = np.einsum("...k,...kd->...d", bary, mesh.V[mesh.F[np.maximum(tri, 0)]])
    return keep, lo, line_uv, xyz, scale


def _tile(uv, center, Y, T, scale, params, loc):
    lo_uv, hi_uv = uv.min(axis=0) - center, uv.max(axis=0) - center
    corners = np.array([[lo_uv[0], lo_uv[1]], [hi_uv[0], lo_uv[1]], [lo_uv[0], hi_uv[1]], [hi_uv[0], hi_uv[1]]])
    M = scale * T  # rows: scaled period vectors
    ab = np.linalg.solve(M.T, corners.T).T
    lo = np.floor(ab.min(axis=0)).astype(np.int64) - 2
    hi = np.ceil(ab.max(axis=0)).astype(np.int64) + 2
    a = np.arange(lo[0], hi[0] + 1)
    b = np.arange(lo[1], hi[1] + 1)
    shift = params.shift_u * M[0] + params.shift_v * M[1]
    pts = (center + shift + scale * Y[None, None, :, :] + a[:, None, None, None] * M[0]
           + b[None, :, None, None] * M[1])  # (A, B, L, 2)
    flat = pts.reshape(-1, 2)
    # only points in the parameterization's bounding box (a hair wider than the locator's tolerance) can
    # lie in a triangle: the rest (most of the tiled rectangle and its margins) are not looked up
    pad = 1e-6 * float(np.ptp(uv, axis=0).max())
    near = np.flatnonzero(np.all((flat >= uv.min(axis=0) - pad) & (flat <= uv.max(axis=0) + pad), axis=1))
    tri = np.full(len(flat), -1, dtype=np.int64)
    bary = np.zeros((len(flat), 3))
    tri[near], bary[near] = loc.locate(flat[near])
    shape = pts.shape[:3]
    return (tri >= 0).reshape(shape), lo, pts, tri.reshape(shape), bary.reshape(*shape, 3)
