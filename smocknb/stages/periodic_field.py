"""The ``field`` stage on surfaces that are not disks: translational patterns across seams (Alg. 2, App. C).

The coupled fields of Alg. 2 are projected onto curl-free fields by the periodic integration of
:mod:`smocknb.geometry.periodic` (functions on the cut mesh with a free translation across every seam)
instead of the exact disk projection. The tiling scale follows ``lines``; every seam translation is then
rounded to a lattice vector of the pattern's closed periodic cell, so the tiled closed Tangram continues
across each seam. Every tiled line copy is located in the cut mesh; copies found on both sides of a seam
(one lattice translation apart) are kept once. A translation that does not wrap the surface (most tiled copies
have their translate on the surface too: the field's circulation round a small hole, once the cells are small
enough for it to round to a nonzero lattice vector) is set to 0 instead, so a disk with holes stays one
seamless piece at any number of lines (:func:`unwrapped`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import MeshError, NothingFitsError
from ..geometry.field import FaceFrames, coupled_curl_free_fields, distortion
from ..geometry.locate import TriangleLocator
from ..geometry.periodic import PeriodicCut, PeriodicMap, PeriodicPoisson, periodic_cut, round_translations


@dataclass(frozen=True, eq=False)
class PeriodicTiling:
    """What the non-disk branch of the field stage computes (see :class:`~smocknb.stages.field.FieldResult`)."""

    cut: PeriodicCut
    frames: FaceFrames
    map: PeriodicMap
    history: list[Any]
    keep: np.ndarray
    lattice_lo: np.ndarray
    line_uv: np.ndarray
    line_xyz: np.ndarray
    scale: float
    translations: np.ndarray


def group_elements(k: np.ndarray) -> np.ndarray:
    """(g, 2) int64 — the nonzero lattice translations ``±k_a`` and ``±k_a ± k_b`` of the seams ``k`` (C, 2)."""
    k = np.asarray(k, dtype=np.int64).reshape(-1, 2)
    k = k[np.any(k != 0, axis=1)]
    if len(k) == 0:
        return np.zeros((0, 2), dtype=np.int64)
    one = np.concatenate([k, -k])
    two = (one[:, None, :] + one[None, :, :]).reshape(-1, 2)
    g = np.unique(np.concatenate([one, two]), axis=0)
    return g[np.any(g != 0, axis=1)]


# a seam translation wraps the surface when few tiled copies have their translate on the surface too (only those
# at the seam, found from both sides); a translation that moves most copies onto other copies does not
UNWRAPPED_SHARE = 0.5


def unwrapped(keep: np.ndarray, k: np.ndarray) -> bool:
    """Is the nonzero lattice translation ``k`` (2,) one that does not wrap the surface? True when more than
    :data:`UNWRAPPED_SHARE` of the tiled copies inside (``keep`` (A, B, L) bool) have their translate by ``k``
    inside as well.

    On a cylinder or torus the cut surface's map is a fundamental domain of its translations: a copy and its
    translate both fall inside only along a seam. Round a small hole of a disk the field's circulation is a
    fraction of the hole's perimeter; rounded to a nonzero lattice vector it would identify copies a few cells
    apart all over the surface (and the dedupe would drop them), so such a chain keeps the translation 0.
    """
    ka, kb = (int(k[0]), int(k[1]))
    if ka == 0 and kb == 0:
        return False
    A, B, _ = keep.shape
    n = int(keep.sum())
    if n == 0 or abs(ka) >= A or abs(kb) >= B:
        return False
    sa, sb = slice(max(0, -ka), min(A, A - ka)), slice(max(0, -kb), min(B, B - kb))
    ta, tb = slice(sa.start + ka, sa.stop + ka), slice(sb.start + kb, sb.stop + kb)
    return int((keep[sa, sb] & keep[ta, tb]).sum()) > UNWRAPPED_SHARE * n


def dedupe(keep: np.ndarray, g: np.ndarray) -> np.ndarray:
    """Drop every kept copy ``p`` whose translate ``p + t`` is kept too, for ``t`` in ``g`` lexicographically
    positive (so one of each pair survives). ``keep`` (A, B, L) bool."""
    out = keep.copy()
    A, B, _ = keep.shape
    for ga, gb in g:  # a handful of translations
        if ga < 0 or (ga == 0 and gb <= 0) or ga >= A or abs(gb) >= B:
            continue
        sa = slice(max(0, -ga), min(A, A - ga))
        sb = slice(max(0, -gb), min(B, B - gb))
        ta = slice(sa.start + ga, sa.stop + ga)
        tb = slice(sb.start + gb, sb.stop + gb)
        both = keep[sa, sb] & keep[ta, tb]
        out[sa, sb] &= ~both
    return out


def periodic_tiling(mesh: Any, fr: FaceFrames, U0: np.ndarray, closing: Any, params: Any,
                    tile: Any) -> PeriodicTiling:
    """Alg. 2 with period jumps, the lattice rounding of the seam translations and the pulled-back tiling.

    ``tile`` is the disk branch's tiling function ``(uv, center, Y, T, scale, params, locator)``."""
    V, F = mesh.V, mesh.F
    cut = periodic_cut(V, F)
    pp = PeriodicPoisson(V, F, cut)
    u, v, hist = coupled_curl_free_fields(fr, U0, iterations=params.iterations, poisson=pp, grad_frames=pp.frames)
    gf = pp.frames
    X = np.stack([gf.gradient(u), gf.gradient(v)], axis=1)
    T = np.asarray(closing.periods_closed, dtype=np.float64)
    Y = closing.line_points_closed
    Y = Y - Y.mean(axis=0)
    det = abs(float(np.linalg.det(T)))
    uv0 = np.stack([u, v], axis=1)
    a_uv = float(np.abs(_signed(uv0, cut.corner_vertex)).sum()) / 2
    scale = float(np.sqrt(a_uv * len(Y) / (params.lines * det)))
    Vc = np.asarray(V)[cut.cut_to_vertex]
    zero: list[int] = []  # chains round a hole whose translation does not wrap the surface (kept at 0)
    for _ in range(3):
        while True:
            pm = round_translations(pp, X, scale * T, zero)
            uv = pm.uv
            ar = _signed(uv, pm.faces) / 2
            A_uv = float(np.abs(ar).sum())
            center = (np.abs(ar) @ uv[pm.faces].mean(axis=1)) / A_uv
            loc = TriangleLocator(uv, pm.faces)
            keep, lo, line_uv, tri, bary = tile(uv, center, Y, T, scale, params, loc)
            wraps = [c for c in range(cut.n_chains) if c not in zero and not unwrapped(keep, pm.translations[c])]
            if len(wraps) == cut.n_chains - len(zero):
                break
            zero += [c for c in range(cut.n_chains) if c not in zero and c not in wraps]
        g = group_elements(pm.translations)
        keep = dedupe(keep, g)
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
    if pm.flipped > 0.05 * len(F):
        raise MeshError(f"the parameterization of '{mesh.name}' folds over ({pm.flipped} flipped faces) once its "
                        "seam translations are rounded to the pattern's lattice; raise field__lines (a finer "
                        "tiling needs less rounding).")
    xyz = np.einsum("...k,...kd->...d", bary, Vc[pm.faces[np.maximum(tri, 0)]])
    return PeriodicTiling(cut=cut, frames=gf, map=pm, history=hist, keep=keep, lattice_lo=lo, line_uv=line_uv,
                          line_xyz=xyz, scale=scale, translations=g)


def periodic_distortion(pt: PeriodicTiling) -> Any:
    return distortion(pt.frames, pt.map.uv[:, 0], pt.map.uv[:, 1])


def cell_stretch(sigma: np.ndarray, area: np.ndarray, q: float = 0.02) -> float:
    """How much the tiling's cells must differ in size over the surface: the ratio of the (1 − q) to the q
    area-weighted quantile of the per-face scale ``sqrt(σ1 σ2)`` of the map (1 for an isometry up to scale).

    On a surface cut open by seams it is bounded below by topology: homologous loops (the inner and outer
    equator of a torus) hold the same number of cells, so an opened torus asks for about (R + r)/(R − r).
    """
    s = np.sqrt(np.abs(sigma[:, 0] * sigma[:, 1]))
    o = np.argsort(s)
    c = np.cumsum(np.asarray(area, dtype=np.float64)[o])
    c /= max(float(c[-1]), 1e-300)
    lo = s[o][min(int(np.searchsorted(c, q)), len(s) - 1)]
    hi = s[o][min(int(np.searchsorted(c, 1 - q)), len(s) - 1)]
    return float(hi / max(lo, 1e-300))


def _signed(uv: np.ndarray, F: np.ndarray) -> np.ndarray:
    a, b, c = uv[F[:, 0]], uv[F[:, 1]], uv[F[:, 2]]
    return (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1])
