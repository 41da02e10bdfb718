"""A line count measured to work, for the refusal of a lattice that folds or leaves holes.

When the rounded integer-grid map of the N-field folds (or its ``Y^c`` leaves a hole next to a cone) at the
line count asked for, a finer lattice usually opens the cones' neighbourhoods — but no rule of thumb (lattice
vertices per cone) says how much finer: the Stanford bunny's RESCH-6 at 300 lines was told 1,900 by such a
rule. :func:`working_lines` instead tries a short increasing sequence of line counts with the cheap part of
``Y^c`` only (the map at that lattice unit with the cones brought to its scale, and the lattice pulled back;
no singularity moves, no optimisation) and returns the first whose map does not fold and whose ``Y^c`` has no
hole. The field itself does not depend on the line count, so it is computed once.
"""

from __future__ import annotations

import time
from collections.abc import Callable

# the line counts tried, as multiples of the count asked for (rounded to two significant digits)
FACTORS = (1.25, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 8.0)
MAX_LINES = 20_000  # no count above this is tried (a garment's size)
BUDGET_S = 20.0  # CPU seconds the search may take at most; it stops after the candidate that crosses it


def candidates(lines: int, factors: tuple[float, ...] = FACTORS, max_lines: int = MAX_LINES) -> list[int]:
    """The increasing line counts tried after ``lines``: ``lines·f`` for ``f`` in ``factors``, rounded to two
    significant digits, without repeats, at most ``max_lines``."""
    out: list[int] = []
    for f in factors:
        c = round(lines * f)
        digits = max(len(str(c)) - 2, 0)
        c = round(c, -digits)
        if c > lines and c <= max_lines and (not out or c > out[-1]):
            out.append(c)
    return out


def working_lines(lines: int, works: Callable[[int], bool], budget_s: float = BUDGET_S,
                  factors: tuple[float, ...] = FACTORS) -> tuple[int | None, list[int]]:
    """The first count of :func:`candidates` for which ``works(count)`` holds.

    Parameters
    ----------
    lines : int — the count asked for, which failed
    works : callable — ``works(count)`` is True when ``Y^c`` at that count neither folds nor leaves a hole
    budget_s : float — the search stops (None) once it has used this much CPU time
    factors : tuple of float — see :func:`candidates`

    Returns
    -------
    count : int or None — the first count that works (None: none within the sequence or the budget)
    tried : list of int — the counts tried, in order
    """
    t0 = time.process_time()
    tried: list[int] = []
    for c in candidates(lines, factors):
        tried.append(c)
        if works(c):
            return c, tried
        if time.process_time() - t0 > budget_s:
            break
    return None, tried
