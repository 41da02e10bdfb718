"""A design that leaves most of its surface bare exits 3 (or, when no cell fits, 2) naming a line count; the
command run again with that count gives a usable design (exit 0) that an independent check passes."""

from __future__ import annotations

import importlib.util
import json
import re
import sys
from pathlib import Path

import numpy as np
import pytest

from smocknb.cli import main
from smocknb.mesh import clean_mesh
from smocknb.pipeline import Pipeline

BENCH = Path(__file__).resolve().parents[1] / "bench"


def _bench(name: str):
    if str(BENCH) not in sys.path:
        sys.path.insert(0, str(BENCH))  # unseen_sweep imports independent_check
    spec = importlib.util.spec_from_file_location(name, BENCH / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def sweep():
    return _bench("unseen_sweep")


@pytest.mark.parametrize("surface, pattern, status", [("strip", "leaf", 3), ("ellipse", "leaf", 3),
                                                      ("holes", "twisted_square", 3), ("long_strip", "arrow", 2)])
def test_following_the_printed_remedy_gives_a_usable_design(tmp_path, capsys, sweep, surface, pattern, status):
    V, F = getattr(sweep, surface)(np.random.default_rng(7))  # the sweep's surfaces, as it writes them
    mesh = tmp_path / f"{surface}.obj"
    sweep.write_obj(mesh, V, F)
    args = ["design", str(mesh), "--pattern", pattern, "--no-preview"]
    assert main([*args, "--lines", "100", "--out", str(tmp_path / "a")]) == status
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("smocknb: error:")
    lines = int(re.search(r"--lines (\d+)", err).group(1))
    if status == 3:  # converged but bare: the files say so and carry the count
        report = json.loads((tmp_path / "a" / "report.json").read_text())
        assert report["converged"] and report["usable"] is False and report["remedy_lines"] == lines
    else:  # no complete cell fits at all: nothing is written
        assert "no complete cell" in err and not (tmp_path / "a").exists()
    assert main([*args, "--lines", str(lines), "--out", str(tmp_path / "b")]) == 0
    report = json.loads((tmp_path / "b" / "report.json").read_text())
    assert report["usable"] is True and report["coverage"] >= 0.6
    chk = sweep.ic.check_folder(tmp_path / "b", mesh)
    assert chk["ok"], chk["problems"]


def test_a_search_out_of_time_names_a_count_it_did_not_check(tmp_path, sweep):
    from smocknb.pipeline import Verdict, lines_for_coverage

    V, F = sweep.strip(np.random.default_rng(7))
    pipe = Pipeline(mesh=clean_mesh(V, F), pattern="leaf", field__lines=100).run(until="cut")
    lines, cover = lines_for_coverage(pipe, budget_s=0.0)
    assert cover is None and lines > 100
    found = lines_for_coverage(pipe)  # with time: the same first count, checked, or a larger one
    assert found[0] >= lines and found[1] >= 0.6
    text = Verdict(False, "low coverage", 0.12, lines, None).text()
    assert text.endswith(f"run again with --lines {lines} or more (a count not checked: the search ran out of time)")
    assert Verdict(False, "low coverage", 0.01).text().endswith("or a wider surface")
    assert Verdict(True, "", 0.9).text() == ""


def test_parts_left_open_on_purpose_are_not_bare_surface():
    from closed_surfaces import sphere

    from smocknb.mesh import Mesh

    V, F = sphere(18, seed=1)
    pipe = Pipeline(mesh=Mesh(V, F, name="sphere"), pattern="resch_3", field__lines=150, field__open_fraction=0.5)
    pipe.run(until="optimize")
    assert pipe.optimize.converged and pipe.cut.coverage < 0.5  # half the sphere left open, as asked
    share = pipe.field.open_area_share  # the openings' cells over the surface, each once
    assert 0.3 < share < 0.7
    from smocknb.pipeline import meant_coverage

    assert meant_coverage(pipe) == pytest.approx(min(pipe.cut.coverage / (1 - share), 1.0))
    v = pipe.verdict()
    assert v.usable and v.reason == "" and v.lines is None


def test_writing_a_stale_design_is_refused(tmp_path):
    from smocknb.errors import SmockError
    from smocknb.export import write_design

    pipe = Pipeline(mesh="builtin:saddle", pattern="arrow", field__lines=100).run(until="optimize")
    pipe.set_params(open__eta=0.9)
    with pytest.raises(SmockError, match=r"optimize stage is stale.*run pipe\.run"):
        write_design(pipe, tmp_path / "o", 200)
    assert not (tmp_path / "o").exists()


def test_the_display_searches_no_line_count_and_a_failing_probe_is_no_remedy(monkeypatch, sweep):
    import smocknb.pipeline as pl

    V, F = sweep.strip(np.random.default_rng(7))
    pipe = Pipeline(mesh=clean_mesh(V, F), pattern="twisted_square", field__lines=150).run(until="optimize")
    assert pipe.optimize.converged and pipe.cut.coverage < 0.5

    def no_search(*a, **k):
        raise AssertionError("the display searched a line count")

    monkeypatch.setattr(pl, "lines_for_coverage", no_search)
    shown = repr(pipe) + pipe._repr_html_()
    assert "NOT USABLE" in shown and "pipe.verdict() names a line count" in shown
    monkeypatch.undo()
    v = pipe.verdict()
    assert v.lines is not None and v.lines_coverage >= pl.REMEDY_COVERAGE and v.lines > 150

    class Failing:
        _probe = False

        def run(self, until):
            raise ValueError("a count that fails")

    monkeypatch.setattr(Pipeline, "copy", lambda self, **p: Failing())
    assert pl.lines_for_coverage(pipe) == (None, None)  # every count up to MAX_LINES tried, none covers


def test_no_cell_fitting_is_its_own_error_with_a_count(sweep):
    from smocknb.errors import MeshError, NothingFitsError

    V, F = sweep.long_strip(np.random.default_rng(0))
    pipe = Pipeline(mesh=clean_mesh(V, F), pattern="arrow", field__lines=100)
    with pytest.raises(NothingFitsError, match=r"no complete cell .* ask for \d+ lines") as e:
        pipe.run(until="cut")
    assert isinstance(e.value, MeshError)  # the command line's status 2
