"""Honest outputs: a run that is not converged says so in every file; wrap-pleat patterns are refused;
written meshes have no unreferenced vertices."""

import json
import re
import warnings

import numpy as np
import pytest

from smocknb.cli import main
from smocknb.validity import check_pattern


@pytest.fixture(scope="module")
def stalled(tmp_path_factory):
    out = tmp_path_factory.mktemp("stalled")
    from smocknb.stages import optimize

    old = optimize.SCHEDULES["fast"]
    optimize.SCHEDULES["fast"] = (0.8, 2, 0.5)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            code = main(["design", "--lines", "40", "--out", str(out), "--no-preview"])
    finally:
        optimize.SCHEDULES["fast"] = old
    return code, out


def test_not_converged_is_said_everywhere(stalled):
    code, out = stalled
    assert code == 3
    data = json.loads((out / "pattern.json").read_text())
    assert data["converged"] is False
    assert "NOT CONVERGED" in (out / "pattern.svg").read_text()
    assert "NOT CONVERGED" in (out / "sewing_sheet.html").read_text()
    from pypdf import PdfReader

    for name in ("pattern.pdf", "pattern_single_page.pdf"):
        text = PdfReader(str(out / name)).pages[0].extract_text()
        assert "NOT CONVERGED" in text
    rep = json.loads((out / "report.json").read_text())
    assert rep["converged"] is False and "not_converged" in rep
    for k in ("overlap_area", "stitch_crossings", "max_pleat_error_deg"):
        assert k in rep


def test_converged_design_is_clean_and_passes_the_checker(tmp_path):
    code = main(["design", "--lines", "60", "--out", str(tmp_path)])
    assert code == 0
    data = json.loads((tmp_path / "pattern.json").read_text())
    rep = json.loads((tmp_path / "report.json").read_text())
    assert data["converged"] is True and rep["overlap_area"] == 0 and rep["stitch_crossings"] == 0
    assert "NOT CONVERGED" not in (tmp_path / "pattern.svg").read_text()
    chk = check_pattern(data)
    assert chk["E_shape"] < 1e-4 * 1.01 and chk["stitch_crossings"] == 0 and chk["flipped"] == 0
    for name in ("closed.obj", "preview.obj"):
        text = (tmp_path / name).read_text()
        nv = len(re.findall(r"^v ", text, flags=re.M))
        used = {int(t.split("/")[0]) for ln in re.findall(r"^[fl] (.*)$", text, flags=re.M) for t in ln.split()}
        assert used == set(range(1, nv + 1)), name


@pytest.mark.parametrize("pattern", ["zigzag", "star", "rotated_box"])
def test_wrap_pleat_patterns_are_refused_for_shaping(capsys, tmp_path, pattern):
    code = main(["design", "--pattern", pattern, "--lines", "40", "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 2 and "wrap around the unit cell" in err and "Traceback" not in err
    assert not (tmp_path / "pattern.json").exists()


def test_tangled_fabric_is_not_converged():
    from smocknb import Pipeline
    from smocknb.stages.optimize import result_from_snapshots

    p = Pipeline(mesh="builtin:flat", pattern="arrow", field__lines=40)
    p.run(until="optimize")
    snap = p.optimize.history[-1]
    Y = np.array(snap.Y)
    Y[:, 0] *= -1  # a mirrored layout: every face flipped
    bad = type(snap)(snap.iteration, 0.0, snap.E_pleat, snap.w_pleat, Y, snap.elapsed_s, snap.Y_closed)
    with pytest.warns(RuntimeWarning, match="tangled"):
        r = result_from_snapshots({"open": p.open, "cut": p.cut}, p.params("optimize"), [bad])
    assert not r.converged and r.validity.flipped == len(p.cut.tangram.underlay_triangles)
