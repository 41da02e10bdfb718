"""The ``open`` stage: the open embedding ``X_open`` of the whole Tangram and the target edge lengths
(Sec. 5.2.4, Fig. 16).

``X_open`` is the regularly tiled pattern (at ``open__eta`` < 1 the half-closed one, for smaller pleats),
uniformly rescaled so that its rigid edges match the target lengths of ``Y_closed`` on average.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..geometry.meshops import turning_angles
from .base import Param, Params, ResultDisplay

PARAMS = (
    Param("eta", 1.0, "Start from the Tangram closed to η (Fig. 16: η < 1 gives smaller pleats).", "float", 0.0, 1.0),
)


@dataclass(frozen=True, eq=False, repr=False)
class OpenResult(ResultDisplay):
    """Initial fabric layout and targets of the optimization.

    Attributes
    ----------
    X_open : (n, 2) float64 — initial fabric positions of the underlay vertices (target-mesh units)
    targets : (r, 2) int64 rigid edges and (r,) float64 target lengths ``|y_i^c − y_j^c|`` (Eq. 2)
    pleat_rest : (a,) float64 — rest angles of the pleat-face corners (Eq. 3)
    scale : float — uniform scale from unit-cell units to target units
    eta : float
    """

    X_open: np.ndarray
    rigid_edges: np.ndarray
    targets: np.ndarray
    pleat_angles: np.ndarray
    pleat_rest: np.ndarray
    scale: float
    eta: float

    def rows(self) -> list[tuple[str, str]]:
        rel = np.linalg.norm(self.X_open[self.rigid_edges[:, 1]] - self.X_open[self.rigid_edges[:, 0]], axis=1)
        err = np.abs(rel / self.targets - 1)
        return [("eta", f"{self.eta:.3g}"), ("scale", f"{self.scale:.3g}"), ("vertices", str(len(self.X_open))),
                ("initial edge error (mean)", f"{err.mean():.3g}"), ("initial edge error (max)", f"{err.max():.3g}")]


def open_tangram(inputs: dict[str, Any], params: Params) -> OpenResult:
    closing = inputs["closing"]
    cut = inputs["cut"]
    if getattr(cut, "seamless", False):  # a RESCH pattern on Y^c
        from .seamless_cut import seamless_open

        return seamless_open(inputs, params)
    pt = cut.tangram
    tg = closing.tangram
    cfg = closing.open if params.eta >= 1.0 else closing.configuration(params.eta)
    X = pt.place(cfg.X[tg.uid[pt.vertex_unit]], cfg.periods)  # each vertex by its element g = (k, s)
    return scaled_open(pt, X, cut.Y_closed, float(params.eta))


def scaled_open(pt: Any, X: np.ndarray, Y_closed: np.ndarray, eta: float) -> OpenResult:
    """The open layout ``X`` (n, 2) of the whole-pattern Tangram ``pt`` centred and scaled so that its rigid
    edges match their targets ``|y_i − y_j|`` (closed points ``Y_closed`` (l, 3)) on average, with the targets
    and the pleat angles' rest values (translational and seamless patterns alike)."""
    E = pt.rigid_edges
    L = pt.vertex_line[E]
    targets = np.linalg.norm(Y_closed[L[:, 1]] - Y_closed[L[:, 0]], axis=1)
    lengths = np.linalg.norm(X[E[:, 1]] - X[E[:, 0]], axis=1)
    s = float(targets.sum() / lengths.sum())
    X_open = (X - X.mean(axis=0)) * s
    rest = turning_angles(X_open, pt.pleat_angles) if len(pt.pleat_angles) else np.zeros(0)
    for a in (X_open, targets, rest):
        a.flags.writeable = False
    return OpenResult(X_open=X_open, rigid_edges=E, targets=targets, pleat_angles=pt.pleat_angles,
                      pleat_rest=rest, scale=s, eta=eta)
