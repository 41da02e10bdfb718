"""Seamless smocking on closed and curved surfaces: the Tangram on ``Y^c``, its cut and its opening.

Library functions (Sec. 5.2.4 of the paper), not yet wired into a design stage:

- :mod:`.reference` — a vertex-centred rotational pattern (RESCH-3, RESCH-4) read as a rule on lattice cells;
- :mod:`.fans` — half-edges, vertex fans and the unfolding of lattice cells;
- :mod:`.cut` — ``Y^c`` cut into a disk through every singularity, laid out on the lattice, seams with
  their rotations, twin edges and cones;
- :mod:`.closed` — the closed Tangram ``X^c`` on ``Y^c`` (regular and singular closed points);
- :mod:`.opened` — the open Tangram ``X^o`` with the half pleat faces along the seams.
"""
