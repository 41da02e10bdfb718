"""The ``preview`` stage of a seamless design: :func:`smocknb.seamless.preview.seamless_preview` with the
preview stage's parameters, as a :class:`~smocknb.stages.preview.PreviewResult`."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import ParameterError
from ..seamless.preview import seamless_preview
from .base import Params
from .preview import PreviewResult


def preview_seamless(inputs: dict[str, Any], params: Params) -> PreviewResult:
    cut, opt, op, fld = inputs["cut"], inputs["optimize"], inputs["open"], inputs["field"]
    if params.target_vertices > 0:
        raise ParameterError("preview__target_vertices is for translational designs; set preview__subdivisions "
                             "for a seamless one.")
    Yc = np.asarray(cut.Y_closed if getattr(opt, "Y_closed", None) is None else opt.Y_closed)
    pv = seamless_preview(cut, np.asarray(opt.Y_open), Yc, fld.mesh, float(np.mean(op.targets)),
                          levels=params.subdivisions, iterations=params.iterations, tol=params.tolerance,
                          height=params.height, side=1.0 if params.side == "front" else -1.0,
                          progress=inputs.get("progress"))
    return PreviewResult(V=pv.V, F=pv.F, rest=pv.rest, energies=pv.energies, metrics=pv.metrics)
