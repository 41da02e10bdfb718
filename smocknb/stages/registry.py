"""The six stages in pipeline order. Stages without an implementation in this release say which
capability brings them."""

from __future__ import annotations

from . import closing
from .base import Param, StageSpec

STAGES: tuple[StageSpec, ...] = (
    StageSpec(
        name="closing",
        title="Close the Tangram",
        paper="Sec. 4.3, Eq. (1), App. B",
        params=closing.PARAMS,
        needs=(),
        run=closing.close_tangram,
    ),
    StageSpec(
        name="field",
        title="Direction field and parameterization",
        paper="Sec. 5.2.3, App. C",
        params=(
            Param("symmetry", 2, "Symmetry N of the direction field.", "choice", choices=(2, 3, 4, 6)),
            Param("lines", 300, "About how many stitching lines the pattern should have.", "int", 4, 100000),
            Param("rotation", 0.0, "Rotation of the tiling in degrees.", "float", -180.0, 180.0),
        ),
        needs=("closing",),
        run=None,
        arrives_with="issue #3 (inverse design with translational patterns)",
    ),
    StageSpec(
        name="cut",
        title="Cut the closed pattern open",
        paper="Sec. 5.2.4",
        params=(),
        needs=("field",),
        run=None,
        arrives_with="issue #3 (inverse design with translational patterns)",
    ),
    StageSpec(
        name="open",
        title="Open embedding of the whole Tangram",
        paper="Sec. 5.2.4",
        params=(Param("eta", 1.0, "Start from a half-closed Tangram (Fig. 16).", "float", 0.0, 1.0),),
        needs=("cut", "closing"),
        run=None,
        arrives_with="issue #3 (inverse design with translational patterns)",
    ),
    StageSpec(
        name="optimize",
        title="Optimize the smocking pattern",
        paper="Sec. 5.3, Eqs. (2)–(5)",
        params=(
            Param("w_pleat", 100.0, "Initial pleat weight w_p.", "float", 0.0, 1e6),
            Param("decay", 0.8, "Pleat weight factor per outer iteration.", "float", 0.0, 1.0),
            Param("max_outer", 100, "Maximum outer iterations.", "int", 1, 10000),
        ),
        needs=("open",),
        run=None,
        arrives_with="issue #3 (inverse design with translational patterns)",
    ),
    StageSpec(
        name="preview",
        title="Preview the smocked fabric",
        paper="Sec. 6",
        params=(Param("subdivisions", 3, "Refinement of the fabric mesh.", "int", 0, 8),),
        needs=("optimize", "field"),
        run=None,
        arrives_with="issue #4 (seamless ARAP preview)",
    ),
)

STAGE_NAMES = tuple(s.name for s in STAGES)
