"""The six stages in pipeline order. Stages without an implementation in this release say which
capability brings them."""

from __future__ import annotations

from . import closing, cut, field, optimize, preview, seamless_optimize
from . import open as open_
from .base import StageSpec

STAGES: tuple[StageSpec, ...] = (
    StageSpec(
        name="closing",
        title="Close the Tangram",
        paper="Sec. 4.3, Eq. (1), App. B",
        params=closing.PARAMS,
        needs=(),
        run=lambda inputs, params: closing.close_tangram(inputs["pattern"], params),
    ),
    StageSpec(
        name="field",
        title="Direction field, parameterization and Y_closed",
        paper="Sec. 5.2.3, App. C",
        params=field.PARAMS,
        needs=("closing",),
        run=field.compute_field,
    ),
    StageSpec(
        name="cut",
        title="Cut open: X_closed of the whole pattern",
        paper="Sec. 5.2.4",
        params=cut.PARAMS,
        needs=("field", "closing"),
        run=cut.cut_closed,
    ),
    StageSpec(
        name="open",
        title="Open embedding X_open and targets",
        paper="Sec. 5.2.4",
        params=open_.PARAMS,
        needs=("cut", "closing"),
        run=open_.open_tangram,
    ),
    StageSpec(
        name="optimize",
        title="Optimize the smocking pattern",
        paper="Sec. 5.3, Eqs. (2)–(5)",
        params=optimize.PARAMS,
        needs=("open", "cut", "field", "closing"),  # field and closing: only the advice of a run that misses
        run=seamless_optimize.optimize_design,  # the shared optimizer; seam report on seamless designs
    ),
    StageSpec(
        name="preview",
        title="Preview the smocked fabric",
        paper="Sec. 6",
        params=preview.PARAMS,
        needs=("optimize", "open", "cut", "field", "closing"),
        run=preview.preview_smocking,
    ),
)

STAGE_NAMES = tuple(s.name for s in STAGES)
