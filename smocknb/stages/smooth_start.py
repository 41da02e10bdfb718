"""A continuation for rough meshes (``optimize__smooth_start``, not in the paper): optimise first on a
Taubin-smoothed copy of the target mesh (the same triangulation), then carry the fabric and the closed points
to the mesh itself (same faces and barycentric coordinates) and go on there with the closed points sliding
from the first round, so that they end *on* the given mesh.

Why: the facet noise of a rough mesh puts errors on every closed edge at once (measured with
``python bench/realistic_noise.py``: the noise-free optimum's fabric against the noisy chords has E_shape 0.84
… 7.6 for BOX on the realistic shell), which the direct run must remove while the pleats are still settling;
from the smooth optimum the sliding removes it (at 1,000 lines on 6,000 vertices BOX on ``wavy_lily``: 9.1e-4
directly, BRICK on ``shell``: 8.5e-4; both converge this way). It can lose too (BOX on ``mixed`` at 300 lines
converges directly, not this way), so it is not the first run: ``optimize__fallback='auto'`` (the default) runs
it only after a direct run that ends not converged on a mesh whose facets are rough at the pattern's scale, and
keeps the better of the two (:func:`iterate_with_fallback`); README "Realistic surfaces".
"""

from __future__ import annotations

import warnings
from collections.abc import Iterator
from dataclasses import replace
from typing import Any

import numpy as np

from ..geometry.smoothing import taubin_smooth
from ..geometry.walk import SurfaceWalker
from ..mesh import Mesh
from .base import Params

# rounds on the given mesh at least, whatever the smooth phase used of the schedule
MIN_FINAL_ROUNDS = 40
# the automatic fallback (``optimize__fallback='auto'``): Taubin passes of its smooth copy, and the RMS relative
# change of the closed edges' chords between the mesh and that copy above which the facets count as rough at the
# pattern's scale (measured with bench/realistic_roughness.py: 0.23-0.27 % on builtin:hemisphere at 300 and 1,000
# lines, 10.5-12.4 % on the realistic surfaces at 300 lines on 1,500 vertices, 9.0-10.7 % at 1,000 on 6,000)
FALLBACK_PASSES = 10
ROUGH_CHORDS = 0.01


def _carried(src: SurfaceWalker, dst: Mesh, Z: np.ndarray) -> np.ndarray:
    """(L, 3) — points ``Z`` on ``src``'s mesh moved to ``dst`` (the same faces) by their barycentric
    coordinates."""
    faces, bary = src.locate(np.asarray(Z, dtype=np.float64))
    return np.einsum("pi,pik->pk", bary, dst.V[dst.F[faces]])


def _with_closed(cut: Any, op: Any, mesh: Mesh, Z: np.ndarray) -> tuple[Any, Any]:
    """The cut and open results with closed points ``Z`` on ``mesh`` and the targets (Eq. 2) their chords."""
    L = cut.tangram.vertex_line[op.rigid_edges]
    targets = np.linalg.norm(Z[L[:, 1]] - Z[L[:, 0]], axis=1)
    return replace(cut, mesh=mesh, Y_closed=Z), replace(op, targets=targets)


def iterate_smooth_start(inputs: dict[str, Any], params: Params, specs: tuple,
                         iterate: Any, result_from_snapshots: Any) -> Iterator[Any]:
    """The snapshots of both phases, in order (those of the first phase measure E_shape on the smoothed copy).

    ``specs``, ``iterate`` and ``result_from_snapshots`` are the optimize stage's parameter specs and
    functions (passed in: this module is imported by it)."""
    cut, op = inputs["cut"], inputs["open"]
    mesh = cut.mesh
    smooth = Mesh(V=taubin_smooth(mesh.V, mesh.F, params.smooth_start), F=mesh.F, name=mesh.name)
    on_mesh, on_smooth = SurfaceWalker(mesh.V, mesh.F), SurfaceWalker(smooth.V, smooth.F)
    cut_s, op_s = _with_closed(cut, op, smooth, _carried(on_mesh, smooth, cut.Y_closed))
    first = Params("optimize", specs, {**params, "smooth_start": 0})
    snaps = []
    # no polish of the fabric at the end of the first phase: its closed points go on sliding on the mesh
    for snap in iterate({**inputs, "open": op_s, "cut": cut_s, "polish": False}, first):
        snaps.append(snap)
        yield snap
    if not snaps:
        return
    Z = snaps[-1].Y_closed if snaps[-1].Y_closed is not None else cut_s.Y_closed
    cut_r, op_r = _with_closed(cut, op, mesh, _carried(on_smooth, mesh, Z))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # the smooth phase's own verdict does not count
        resume = result_from_snapshots({**inputs, "open": op_s, "cut": cut_s}, first, snaps)
    from .optimize import schedule_of  # this module is imported by it

    decay, max_outer, late = schedule_of(params)
    k = snaps[-1].iteration + 1
    final = Params("optimize", specs, {**params, "smooth_start": 0, "slide": "always", "schedule": "custom",
                                       "decay": decay, "late_decay": late,
                                       "max_outer": max(max_outer, k + MIN_FINAL_ROUNDS)})
    yield from iterate({**inputs, "open": op_r, "cut": cut_r, "resume": resume}, final)


def chord_roughness(mesh: Mesh, Z: np.ndarray, closed_edges: np.ndarray, passes: int = FALLBACK_PASSES) -> float:
    """RMS relative change of the chords ``|z_b − z_a|`` when the closed points ``Z`` (L, 3) on ``mesh`` are
    carried (same faces and barycentric coordinates) to its copy smoothed by ``passes`` Taubin rounds:
    how much the facets alone, at the pattern's scale, put into Eq. (2)'s targets.

    Parameters
    ----------
    closed_edges : (e, 2) int64 — the closed points at the ends of each rigid edge
    """
    Z = np.asarray(Z, dtype=np.float64)
    if not len(closed_edges):
        return 0.0
    Vs = taubin_smooth(mesh.V, mesh.F, passes)
    walker = SurfaceWalker(mesh.V, mesh.F)
    faces, bary = walker.locate(Z)
    on = np.einsum("pi,pik->pk", bary, mesh.V[mesh.F[faces]])
    Zs = np.einsum("pi,pik->pk", bary, Vs[mesh.F[faces]])
    a, b = closed_edges[:, 0], closed_edges[:, 1]
    c0 = np.linalg.norm(on[b] - on[a], axis=1)
    c1 = np.linalg.norm(Zs[b] - Zs[a], axis=1)
    ok = (c0 > 0) & (c1 > 0)
    r = c0[ok] / c1[ok] - 1
    return float(np.sqrt(np.mean(r * r))) if len(r) else 0.0


def _renumbered(snap: Any, k0: int, t0: float) -> Any:
    return replace(snap, iteration=snap.iteration + k0, elapsed_s=snap.elapsed_s + t0)


def iterate_with_fallback(inputs: dict[str, Any], params: Params, specs: tuple,
                          iterate: Any, result_from_snapshots: Any) -> Iterator[Any]:
    """The direct run's snapshots; when it ends not converged on a mesh whose facets are rough at the pattern's
    scale (:func:`chord_roughness` above ``ROUGH_CHORDS``), then those of a second run with the smooth start
    (``FALLBACK_PASSES``), numbered on from the first; if the second run ends worse (not converged where the
    first is valid, or a higher E_shape), the first run's last snapshot is yielded again, so the result is the
    better of the two. The closed points end on the given mesh either way."""
    direct = Params("optimize", specs, {**params, "fallback": "off"})
    snaps: list[Any] = []
    for snap in iterate(inputs, direct):
        snaps.append(snap)
        yield snap
    if not snaps:
        return
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        first = result_from_snapshots(inputs, direct, snaps)
    if first.converged:
        return
    cut, op = inputs["cut"], inputs["open"]
    Z = snaps[-1].Y_closed if snaps[-1].Y_closed is not None else cut.Y_closed
    if chord_roughness(cut.mesh, Z, cut.tangram.vertex_line[op.rigid_edges]) <= ROUGH_CHORDS:
        return
    k0, t0 = snaps[-1].iteration + 1, snaps[-1].elapsed_s
    second = Params("optimize", specs, {**params, "fallback": "off", "smooth_start": FALLBACK_PASSES})
    more: list[Any] = []
    for snap in iterate(inputs, second):
        more.append(_renumbered(snap, k0, t0))
        yield more[-1]
    if not more:
        return
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        other = result_from_snapshots(inputs, direct, more)

    def rank(r: Any) -> tuple[bool, bool, float]:
        return (not r.converged, r.validity is None or not r.validity.valid, float(r.E_shape))

    if rank(first) <= rank(other):
        yield replace(snaps[-1], iteration=more[-1].iteration + 1, elapsed_s=more[-1].elapsed_s)


__all__ = ["FALLBACK_PASSES", "ROUGH_CHORDS", "chord_roughness", "iterate_smooth_start", "iterate_with_fallback"]
