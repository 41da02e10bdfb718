"""Widgets generated from each stage's parameter metadata, so that limits, docs and validation agree."""

from __future__ import annotations

from typing import Any

import ipywidgets as W

from ..stages.base import Param


def param_widget(p: Param, value: Any, stage: str) -> W.Widget:
    """A widget for one parameter: bounds, choices and the description come from its metadata."""
    label = p.name.replace("_", " ")
    common = {"description": label, "tooltip": p.doc, "style": {"description_width": "120px"},
              "layout": W.Layout(width="360px")}
    if p.kind == "choice":
        assert p.choices is not None
        w: W.Widget = W.Dropdown(options=list(p.choices), value=value, **common)
    elif p.kind == "bool":
        w = W.Checkbox(value=value, **common)
    elif p.kind == "text":
        w = W.Text(value=str(value), continuous_update=False, **common)
    elif p.kind == "int":
        lo = int(p.low) if p.low is not None else 0
        hi = int(p.high) if p.high is not None else 10**6
        if hi - lo <= 1000:
            w = W.IntSlider(value=value, min=lo, max=hi, continuous_update=False, **common)
        else:
            w = W.BoundedIntText(value=value, min=lo, max=hi, **common)
    else:
        flo = float(p.low) if p.low is not None else -1e9
        fhi = float(p.high) if p.high is not None else 1e9
        if fhi - flo <= 1000 and flo > -1e6:
            w = W.FloatSlider(value=value, min=flo, max=fhi, step=(fhi - flo) / 200, continuous_update=False,
                              readout_format=".3g", **common)
        else:
            w = W.BoundedFloatText(value=value, min=flo, max=fhi, **common)
    w.add_class(f"smocknb-param-{stage}-{p.name}")
    return w


def stage_controls(pipe: Any, stage: str) -> dict[str, W.Widget]:
    """Widgets for every parameter of a stage, bound to the pipeline (changing one sets the parameter)."""
    spec = pipe._spec(stage)
    values = pipe.params(stage)
    out = {}
    for p in spec.params:
        w = param_widget(p, values[p.name], stage)

        def on_change(change: dict, key: str = f"{stage}__{p.name}") -> None:
            pipe.set_params(**{key: change["new"]})

        w.observe(on_change, names="value")
        out[p.name] = w
    return out
