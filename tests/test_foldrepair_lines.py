"""The refusal of a folding map names a line count measured to work (smocknb.seamless.foldlines)."""

from __future__ import annotations

import re

import pytest
from closed_surfaces import torus

from smocknb.errors import MeshError
from smocknb.mesh import Mesh
from smocknb.pipeline import Pipeline
from smocknb.seamless import design
from smocknb.seamless.design import build_yc
from smocknb.seamless.foldlines import MAX_LINES, candidates, working_lines


def test_candidates_increase_from_the_count_asked_in_two_significant_digits():
    c = candidates(300)
    assert c[0] > 300 and all(b > a for a, b in zip(c, c[1:], strict=False))
    assert c == [380, 450, 600, 750, 900, 1200, 1500, 1800, 2400]
    assert all(x <= MAX_LINES for x in candidates(9000)) and candidates(MAX_LINES) == []


def test_the_first_count_that_works_is_named_and_the_search_stops_there():
    seen: list[int] = []

    def works(c: int) -> bool:
        seen.append(c)
        return c >= 700

    found, tried = working_lines(300, works)
    assert found == 750 and tried == seen == [380, 450, 600, 750]
    assert working_lines(300, lambda c: False) == (None, candidates(300))
    # out of time after the first candidate: no count is named
    assert working_lines(300, lambda c: False, budget_s=-1.0) == (None, [380])


def test_a_refusal_without_a_working_count_says_so_and_what_was_tried(monkeypatch):
    monkeypatch.setattr(design, "working_lines", lambda lines, works: (None, [380, 450]))
    msg = design._remedy(None, None, None, 6, 300)  # type: ignore[arg-type]
    assert "no --lines up to 450" in msg and "tried 380, 450" in msg and "\n" not in msg


def test_the_count_a_folding_torus_is_told_gives_a_map_that_does_not_fold():
    V, F = torus(48, 20, seed=3)  # its 6-field has 20 singularities; at 60 lines the rounding folds, unrepaired
    # (at 100 it folded or not by the round-off of the machine's BLAS kernels: too near the edge for a test)
    with pytest.raises(MeshError, match=r"folds over.*raise --lines to \d+") as err:
        Pipeline(mesh=Mesh(V, F, name="torus"), pattern="resch_6", field__lines=60).run("field")
    msg = str(err.value)
    assert "\n" not in msg
    named = int(re.search(r"raise --lines to (\d+)", msg).group(1))  # type: ignore[union-attr]
    assert 60 < named <= 800
    b = build_yc(V, F, 6, named)  # the design's own Y^c at that count: no fold, no hole (else it would raise)
    assert b.N == 6 and len(b.yc.F) > 0.5 * named
