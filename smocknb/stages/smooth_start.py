"""A continuation for rough meshes (``optimize__smooth_start``, not in the paper): optimise first on a
Taubin-smoothed copy of the target mesh (the same triangulation), then carry the fabric and the closed points
to the mesh itself (same faces and barycentric coordinates) and go on there with the closed points sliding
from the first round, so that they end *on* the given mesh.

Why: the facet noise of a rough mesh puts errors on every closed edge at once (measured with
``python bench/realistic_noise.py``: the noise-free optimum's fabric against the noisy chords has E_shape 0.84
… 7.6 for BOX on the realistic shell), which the direct run must remove while the pleats are still settling;
from the smooth optimum the sliding removes it (at 1,000 lines on 6,000 vertices BOX on ``wavy_lily``: 9.1e-4
directly, BRICK on ``shell``: 8.5e-4; both converge this way). It can lose too (BOX on ``mixed`` at 300 lines
converges directly, not this way), so it is off by default; README "Realistic surfaces".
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
    for snap in iterate({**inputs, "open": op_s, "cut": cut_s}, first):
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


__all__ = ["iterate_smooth_start"]
