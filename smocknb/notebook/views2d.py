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
    """Histograms of the parameterization's singular values (area and angle distortion, Fig. 30)."""
    import matplotlib.pyplot as plt

    s = field.distortion.sigma
    fig, axs = plt.subplots(1, 2, figsize=(7, 2.8))
    axs[0].hist(s[:, 0] * s[:, 1], bins=40, color="#4a7ab0")
    axs[0].set_title("area scale σ1σ2")
    axs[1].hist(s[:, 0] / np.maximum(np.abs(s[:, 1]), 1e-12), bins=40, color="#b04a6a")
    axs[1].set_title("anisotropy σ1/σ2")
    fig.tight_layout()
    return fig
