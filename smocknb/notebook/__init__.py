"""The notebook layer: ipywidgets controls, pythreejs 3D views and the PipelinePanel.

This is the only part of smocknb that imports ipywidgets, pythreejs, IPython and matplotlib; it computes
no geometry itself, it drives the :class:`smocknb.Pipeline`.
"""

from __future__ import annotations

try:
    import IPython  # noqa: F401
    import ipywidgets  # noqa: F401
    import matplotlib  # noqa: F401
    import pythreejs  # noqa: F401
except ImportError as exc:  # pragma: no cover - exercised in a venv without the extra
    raise ImportError(
        f"smocknb.notebook needs the notebook extra ({exc.name} is missing): pip install 'smocknb[notebook]'"
    ) from None

from .controls import param_widget, stage_controls
from .designer import PatternDesigner
from .doctor import doctor
from .panel import PipelinePanel
from .views2d import distortion_figure, energy_figure, svg_view
from .views3d import SceneView, pipeline_scene

__all__ = [
    "PatternDesigner",
    "PipelinePanel",
    "SceneView",
    "distortion_figure",
    "doctor",
    "energy_figure",
    "param_widget",
    "pipeline_scene",
    "stage_controls",
    "svg_view",
]
