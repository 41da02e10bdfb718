"""2D views: inline SVG from the core (with zoom) and matplotlib figures of the optimization and the
parameterization."""

from __future__ import annotations

from typing import Any

import ipywidgets as W
import numpy as np


def svg_view(svg: str, height: int = 420) -> W.VBox:
    """An SVG drawing in a scrollable box with a zoom slider."""
    zoom = W.FloatSlider(value=1.0, min=0.25, max=6.0, step=0.25, description="zoom", continuous_update=True,
                         layout=W.Layout(width="300px"))
    box = W.HTML(layout=W.Layout(height=f"{height}px", overflow="auto", border="1px solid #ddd"))

    def render(*_: Any) -> None:
        box.value = (f"<div style='transform:scale({zoom.value});transform-origin:0 0;"
                     f"width:max-content'>{svg}</div>")

    zoom.observe(render, names="value")
    render()
    return W.VBox([zoom, box])


def energy_figure(opt: Any):
    """E_shape, E_pleat and w_p per outer iteration (log scale) of an OptimizeResult."""
    import matplotlib.pyplot as plt

    h = opt.history
    it = [s.iteration for s in h]
    fig, ax = plt.subplots(figsize=(6, 3.2))
    ax.semilogy(it, [max(s.E_shape, 1e-16) for s in h], label="E_shape")
    ax.semilogy(it, [max(s.E_pleat, 1e-16) for s in h], label="E_pleat")
    ax.semilogy(it, [max(s.w_pleat, 1e-16) for s in h], "--", label="w_p")
    ax.axhline(opt.params.tolerance, color="grey", lw=0.8, ls=":", label="tolerance")
    ax.set_xlabel("outer iteration")
    ax.legend(fontsize=8)
    ax.set_title(f"optimize: E_shape = {opt.E_shape:.2e} ({'converged' if opt.converged else 'not converged'})")
    fig.tight_layout()
    return fig


def distortion_figure(field: Any):
    """Histograms of the parameterization's singular values (area and angle distortion, Fig. 30); on a surface
    cut open by seams also the parameter domain coloured by the cells' stretch, with the seams in red (where
    the cells must stretch most is where translational pleats have to absorb it)."""
    import matplotlib.pyplot as plt

    s = field.distortion.sigma
    seamed = getattr(field, "uv_faces", None) is not None and len(getattr(field, "seam_vertices", ())) > 0
    fig, axs = plt.subplots(1, 3 if seamed else 2, figsize=(10.5 if seamed else 7, 2.8))
    area = s[:, 0] * s[:, 1]
    axs[0].hist(area, bins=40, color="#4a7ab0")
    axs[0].set_title("area scale σ1σ2")
    axs[1].hist(s[:, 0] / np.maximum(np.abs(s[:, 1]), 1e-12), bins=40, color="#b04a6a")
    axs[1].set_title("anisotropy σ1/σ2")
    if seamed:
        uv, T = np.asarray(field.uv), np.asarray(field.uv_faces)
        stretch = np.sqrt(np.maximum(area, 1e-300))
        lo, hi = np.percentile(stretch, [2, 98])
        tp = axs[2].tripcolor(uv[:, 0], uv[:, 1], T, facecolors=stretch[: len(T)], cmap="viridis", vmin=lo, vmax=hi)
        fig.colorbar(tp, ax=axs[2], shrink=0.8)
        for E in seam_edges_uv(field):
            axs[2].plot(E[:, 0], E[:, 1], color="#d62728", lw=1.2)
        axs[2].set_aspect("equal")
        axs[2].set_axis_off()
        axs[2].set_title(f"stretch ×{hi / max(lo, 1e-300):.2f} (2–98 %), seams red", fontsize=9)
    fig.tight_layout()
    return fig


def seam_edges_uv(field: Any) -> list[np.ndarray]:
    """(2, 2) segments in the parameter plane: the cut mesh's boundary edges that are interior edges of the
    surface (both sides of every seam)."""
    T = np.asarray(field.uv_faces)
    F = np.asarray(field.mesh.F)
    uv = np.asarray(field.uv)
    H = T[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    Hm = F[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    n = int(T.max()) + 1
    nm = int(F.max()) + 1
    _, inv, cnt = np.unique(np.sort(H, axis=1) @ np.array([n, 1]), return_inverse=True, return_counts=True)
    _, invm, cntm = np.unique(np.sort(Hm, axis=1) @ np.array([nm, 1]), return_inverse=True, return_counts=True)
    seam = (cnt[inv] == 1) & (cntm[invm] == 2)
    return [uv[h] for h in H[seam]]
