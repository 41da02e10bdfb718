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
