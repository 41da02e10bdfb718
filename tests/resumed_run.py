"""A design's optimize stage stopped after some snapshots and run on (shared by the schedule tests)."""

from __future__ import annotations


def resumed_weights(stop: int, mesh: str = "builtin:saddle", pattern: str = "arrow", lines: int = 40) -> list[float]:
    """The pleat weights of ``pattern`` on ``mesh`` (``lines`` lines) stopped after ``stop`` snapshots and run on."""
    from smocknb.pipeline import Pipeline

    part = Pipeline(mesh=mesh, pattern=pattern, field__lines=lines)
    it = part.iterate_optimize()
    for _ in range(stop):
        next(it)
    it.close()
    part.run(until="optimize")
    return [h.w_pleat for h in part.optimize.history]
