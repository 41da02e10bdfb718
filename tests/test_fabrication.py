import json
import math
import re

import numpy as np
import pytest

from smocknb import load_pattern, read_full_obj, read_usp
from smocknb.cli import main
from smocknb.errors import SmockError
from smocknb.forward import preview_pattern
from smocknb.interop import full_obj_text, usp_text
from smocknb.printing import PAPERS, PT, tiled_pdf


def _data(w=400.0, h=250.0):
    """A synthetic pattern.json: a grid of two-point lines over w × h mm."""
    xs, ys = np.meshgrid(np.arange(0, w, 10.0), np.arange(0, h, 10.0))
    P = np.stack([xs.ravel(), ys.ravel()], 1)
    V = np.concatenate([P, P + [4.0, 4.0]])
    n = len(P)
    lines = [[i, i + n] for i in range(n)]
    E = [[i, i + 1] for i in range(n - 1)]
    return {"pattern": "test", "fabric": {"vertices": V.tolist(), "stitching_lines": lines, "underlay_edges": E,
                                          "seams": [[[0, 1], [n, n + 1]]]}}


@pytest.mark.parametrize("paper", ["a4", "letter"])
def test_tiled_pdf_pages_scale_and_check_square(paper):
    import io

    import pypdf

    data = _data()
    pdf = pypdf.PdfReader(io.BytesIO(tiled_pdf(data, paper=paper, margin=12, overlap=15)))
    pw, ph = PAPERS[paper]
    box = pdf.pages[0].mediabox
    dims = sorted([float(box.width) / PT, float(box.height) / PT])
    assert dims == pytest.approx(sorted([pw, ph]), abs=0.01)
    # page count from the geometry: extent 416 × 266 mm (8 mm border), printable minus overlap per step
    counts = []
    for W_, H_ in ((pw, ph), (ph, pw)):
        sx, sy = W_ - 24 - 15, H_ - 24 - 15
        counts.append(max(1, math.ceil((416 - 15) / sx)) * max(1, math.ceil((266 - 15) / sy)))
    assert len(pdf.pages) == min(counts)
    for page in pdf.pages:
        content = page.get_contents().get_data().decode("latin-1")
        sq = re.findall(r"([\d.]+) ([\d.]+) ([\d.]+) ([\d.]+) re S", content)
        assert any(abs(float(w) - 50 * PT) < 0.01 and abs(float(h) - 50 * PT) < 0.01 for _, _, w, h in sq)
        assert "page" in page.extract_text()


def test_tiled_pdf_draws_seams_with_labels():
    pdf = tiled_pdf(_data(100, 60))
    assert b"(S1a)" in pdf and b"(S1b)" in pdf


def test_bad_paper_is_refused():
    with pytest.raises(SmockError, match="paper must be one of"):
        tiled_pdf(_data(), paper="a3")


def test_design_writes_print_files(tmp_path):
    assert main(["design", "--lines", "60", "--no-preview", "--paper", "letter", "--out", str(tmp_path)]) == 0
    import pypdf

    pages = pypdf.PdfReader(tmp_path / "pattern.pdf").pages
    assert len(pages) >= 1
    assert sorted([round(float(pages[0].mediabox.width) / PT, 1), round(float(pages[0].mediabox.height) / PT, 1)]) \
        == [215.9, 279.4]
    sheet = (tmp_path / "sewing_sheet.html").read_text()
    data = json.loads((tmp_path / "pattern.json").read_text())
    assert f"<td>{len(data['fabric']['stitching_lines'])}</td>" in sheet and "Legend" in sheet


@pytest.mark.parametrize("name", ["arrow", "braid", "diamond", "flower"])
def test_round_trip_json_usp_obj(name):
    p = load_pattern(name)
    q = read_usp(usp_text(p))
    assert q.lines == p.lines and q.grid == p.grid
    r = read_full_obj(full_obj_text(q.tile(2, 3)))
    t = p.tile(2, 3)
    np.testing.assert_allclose(r.vertices, t.vertices)
    assert [list(a) for a in r.lines] == [list(b) for b in t.lines]


def test_forward_preview_of_braid():
    fp = preview_pattern(load_pattern("braid"), (6, 6), subdivisions=1, iterations=8)
    res = fp.closing
    assert res.well_constrained
    under = res.tangram.underlay
    np.testing.assert_allclose(fp.V[under, :2], res.fully_closed.X, atol=1e-12)  # sewn points in place
    np.testing.assert_allclose(fp.V[under, 2], 0.0, atol=1e-12)
    assert fp.V[:, 2].max() > 0.2  # pleats pop out to the front
    back = preview_pattern(load_pattern("braid"), (6, 6), subdivisions=1, iterations=8, side="back")
    assert back.V[:, 2].min() < -0.2


def test_forward_preview_refuses_ill_constrained():
    with pytest.raises(SmockError, match="does not close"):
        preview_pattern(load_pattern("flower"), (3, 3))


def test_preview_pattern_command(tmp_path, capsys):
    assert main(["preview-pattern", "braid", "--tiles", "4x4", "--subdivisions", "1", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "preview.html").is_file() and (tmp_path / "preview.obj").is_file()
    rep = json.loads((tmp_path / "report.json").read_text())
    assert rep["lines"] == 32
    assert main(["preview-pattern", "nope", "--out", str(tmp_path)]) == 2
    assert "unknown pattern" in capsys.readouterr().err


def test_seams_in_svg_and_dxf(tmp_path):
    import ezdxf

    from smocknb.export import pattern_dxf, pattern_svg

    data = _data(60, 40)
    svg = pattern_svg(data, "seams")
    assert "S1a" in svg and "S1b" in svg
    (tmp_path / "s.dxf").write_text(pattern_dxf(data))
    doc = ezdxf.readfile(tmp_path / "s.dxf")
    seams = [e for e in doc.modelspace() if e.dxf.layer == "SEAMS"]
    assert sum(1 for e in seams if e.dxftype() == "LINE") == 2
    assert {e.dxf.text for e in seams if e.dxftype() == "TEXT"} == {"S1a", "S1b"}
