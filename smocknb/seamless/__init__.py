"""Seamless smocking on closed and curved surfaces: the Tangram on ``Y^c``, its cut and its opening.

Library functions (Sec. 5.2.4 of the paper), not yet wired into a design stage:

- :mod:`.reference` — a vertex-centred rotational pattern (RESCH-3, RESCH-4) read as a rule on lattice cells;
- :mod:`.fans` — half-edges, vertex fans and the unfolding of lattice cells;
- :mod:`.cut` — ``Y^c`` cut into a disk through every singularity, laid out on the lattice, seams with
  their rotations, twin edges and cones;
- :mod:`.closed` — the closed Tangram ``X^c`` on ``Y^c`` (regular and singular closed points);
- :mod:`.opened` — the open Tangram ``X^o`` with the half pleat faces along the seams;
- :mod:`.energy` — the seam energy ``E_seam`` (Eqs. 4a–4c) as residuals with their Jacobian.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..pattern import UnitPattern
from .closed import ClosedTangram, closed_tangram
from .cut import CutYc, cut_yc
from .opened import OpenTangram, open_tangram
from .reference import PatternReference, pattern_reference

__all__ = ["ClosedTangram", "CutYc", "OpenTangram", "PatternReference", "SeamlessTangram", "closed_tangram",
           "cut_yc", "open_tangram", "pattern_reference", "seamless_tangram"]


@dataclass(frozen=True, eq=False)
class SeamlessTangram:
    """The pattern's rule, the cut ``Y^c``, the closed Tangram ``X^c`` and the open one ``X^o``."""

    reference: PatternReference
    cut: CutYc
    closed: ClosedTangram
    open: OpenTangram


def seamless_tangram(F: np.ndarray, pattern: UnitPattern | PatternReference) -> SeamlessTangram:
    """Build ``X^c`` and ``X^o`` on the lattice mesh with faces ``F`` (``Y^c``) for a RESCH-3/4 pattern."""
    ref = pattern if isinstance(pattern, PatternReference) else pattern_reference(pattern)
    cut = cut_yc(F, ref)
    xc = closed_tangram(cut, ref)
    return SeamlessTangram(reference=ref, cut=cut, closed=xc, open=open_tangram(cut, ref, xc))
