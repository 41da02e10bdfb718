"""Inputs a user brings that nobody tuned for: a one-sided surface, a corrupt PLY, counts written as 1e3."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from smocknb.cli import build_parser, main
from smocknb.errors import MeshError
from smocknb.mesh import clean_mesh, load_mesh


def _moebius() -> tuple[np.ndarray, np.ndarray]:
    """The Möbius strip the unseen-surface sweep writes (``bench/unseen_sweep.py``'s ``moebius``)."""
    spec = importlib.util.spec_from_file_location("unseen_sweep", Path(__file__).resolve().parents[1] / "bench"
                                                  / "unseen_sweep.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.moebius()


def test_a_moebius_strip_is_refused_as_one_sided_not_as_badly_wound():
    V, F = _moebius()
    with pytest.raises(MeshError, match="not orientable") as e:
        clean_mesh(V, F, name="band")
    assert "fix_winding" not in str(e.value)


def test_a_two_sided_band_with_turned_faces_is_wound_consistently():
    # the same band without the half twist: an annulus, every third face turned over
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 40, endpoint=False), np.linspace(-0.3, 0.3, 5), indexing="ij")
    V = np.column_stack([((1 + v) * np.cos(u)).ravel(), ((1 + v) * np.sin(u)).ravel(), np.zeros(u.size)])
    ids = np.arange(200).reshape(40, 5)
    F = np.asarray([f for i in range(40) for j in range(4) for f in
                    ([ids[i, j], ids[(i + 1) % 40, j], ids[(i + 1) % 40, j + 1]],
                     [ids[i, j], ids[(i + 1) % 40, j + 1], ids[i, j + 1]])])
    assert clean_mesh(V, F).F.shape == F.shape
    G = F.copy()
    G[::3] = G[::3, ::-1]
    with pytest.warns(UserWarning, match=f"ring: {len(F[::3])} of {len(F)} faces were wound against"):
        m = clean_mesh(V, G, name="ring")
    assert np.array_equal(m.F, clean_mesh(V, F).F)  # the two thirds wound as the clean band win


def test_a_corrupt_ply_names_the_file_and_the_remedy(tmp_path):
    p = tmp_path / "scan.ply"
    p.write_bytes(b"ply\nformat binary_little_endian 1.0\nelement vertex 99\n" + bytes(range(256)) * 4)
    with pytest.raises(MeshError, match=r"scan\.ply.*export it again") as e:
        load_mesh(p)
    assert "\n" not in str(e.value)


@pytest.mark.parametrize("text, value", [("300", 300), ("1e3", 1000), ("1_000", 1000), (" 42", 42)])
def test_counts_may_be_written_as_whole_floats(text, value):
    args = build_parser().parse_args(["design", "--lines", text, "--max-faces", "2e5"])
    assert args.lines == value and args.max_faces == 200_000


@pytest.mark.parametrize("text", ["abc", "2.5", "nan", "inf", "1e400"])
def test_a_count_that_is_no_whole_number_is_one_line(text, capsys):
    with pytest.raises(SystemExit) as e:
        main(["design", "--lines", text, "--out", "unused"])
    assert e.value.code == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "whole number" in err and "Traceback" not in err


def test_an_unwritable_out_is_one_line_with_the_folder_the_user_gave(tmp_path, capsys, monkeypatch):
    (tmp_path / "notes.txt").write_text("keep me")
    assert main(["design", "--out", str(tmp_path / "notes.txt" / "sub"), "--no-preview", "--lines", "20"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "check the path" in err
    assert (tmp_path / "notes.txt").read_text() == "keep me"

    import smocknb.cli as cli

    def fail(args):
        raise FileNotFoundError(2, "No such file or directory", str(tmp_path / ".out.partial-x1y2"))
    monkeypatch.setattr(cli, "_cmd_design", fail)
    assert main(["design", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert str(tmp_path / "out") in err and "partial" not in err
    assert main(["pattern", "arrow", "--save", str(tmp_path / "notes.txt" / "p.json")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.endswith("you may write there.") and ".tmp" not in err and str(tmp_path / "notes.txt") in err

    def full(args):  # a file inside the hidden folder, on a full disk: the folder the user gave, another remedy
        raise OSError(28, "No space left on device", str(tmp_path / ".out.partial-k2j3" / "pattern.pdf"))
    monkeypatch.setattr(cli, "_cmd_design", full)
    assert main(["design", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "partial" not in err and str(tmp_path / "out" / "pattern.pdf") in err
    assert "free some disk space" in err


def test_closed_obj_references_a_line_on_no_edge_as_a_point():
    from smocknb.export import closed_obj_text

    data = {"pattern": "p", "closed": {"vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0], [2, 2, 0], [5, 5, 5]],
                                       "faces": [[0, 1, 2]]},
            "fabric": {"vertices": [[0, 0], [1, 0], [0, 1], [2, 2], [5, 5]],
                       "stitching_lines": [[0], [1], [2], [3], [4]], "underlay_edges": [[0, 1], [1, 3]]}}
    rec = [ln.split() for ln in closed_obj_text(data).splitlines() if ln and not ln.startswith("#")]
    used = {int(t) for r in rec if r[0] in ("f", "l", "p") for t in r[1:]}
    assert used == {1, 2, 3, 4, 5} and ["p", "5"] in rec and ["l", "2", "4"] in rec


def _thin_strip(tmp_path):
    u, v = np.meshgrid(np.linspace(0, 12, 61), np.linspace(-0.4, 0.4, 5), indexing="ij")
    V = np.column_stack([4 * np.sin(u.ravel() / 4), v.ravel(), 4 * (1 - np.cos(u.ravel() / 4))])
    i = np.arange(61 * 5).reshape(61, 5)
    a, b, c, d = i[:-1, :-1].ravel(), i[1:, :-1].ravel(), i[1:, 1:].ravel(), i[:-1, 1:].ravel()
    F = np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
    mesh = tmp_path / "strip.obj"
    mesh.write_text("".join(f"v {x:.17g} {y:.17g} {z:.17g}\n" for x, y, z in V)
                    + "".join(f"f {p + 1} {q + 1} {r + 1}\n" for p, q, r in F))
    return mesh


def test_a_design_that_leaves_most_of_a_thin_strip_bare_is_not_usable_and_names_a_count_that_is(tmp_path, capsys):
    mesh = _thin_strip(tmp_path)
    rc = main(["design", str(mesh), "--pattern", "twisted_square", "--lines", "150", "--out", str(tmp_path / "o"),
               "--no-preview"])
    report = __import__("json").loads((tmp_path / "o" / "report.json").read_text())
    err = capsys.readouterr().err
    assert report["converged"] and report["coverage"] < 0.5  # a 12 x 0.8 strip: twisted squares fit it badly
    assert rc == 3 and "covers only" in err and err.count("\n") == 1 and err.startswith("smocknb: error:")
    # a script tests usable (converged stays what optimize says); the remedy is a count checked on the cut
    assert report["usable"] is False and report["unusable_reason"] == "low coverage"
    lines, cover = report["remedy_lines"], report["remedy_coverage"]
    assert lines > 300 and cover >= 0.6 and f"run again with --lines {lines}," in err
    # the files say so too: the report, the sewing sheet and the drawings' title
    assert report["low_coverage"].startswith(f"NOT USABLE: COVERS ONLY {report['coverage']:.0%} OF THE SURFACE")
    assert report["low_coverage"].endswith(f"--lines {lines}, which covers {cover:.0%} of it")
    assert __import__("html").escape(report["low_coverage"]) in (tmp_path / "o" / "sewing_sheet.html").read_text()
    assert "COVERS ONLY" in (tmp_path / "o" / "pattern.svg").read_text()
    # following the remedy gives a usable design
    assert main(["design", str(mesh), "--pattern", "twisted_square", "--lines", str(lines), "--out",
                 str(tmp_path / "o2"), "--no-preview"]) == 0
    again = __import__("json").loads((tmp_path / "o2" / "report.json").read_text())
    assert again["usable"] is True and again["coverage"] == pytest.approx(cover, rel=1e-9)
    assert "unusable_reason" not in again and "low_coverage" not in again


def test_the_pipeline_shows_whether_a_design_is_usable(tmp_path):
    from smocknb.pipeline import Pipeline

    pipe = Pipeline(mesh=str(_thin_strip(tmp_path)), pattern="twisted_square", field__lines=150)
    assert pipe.verdict() is None  # nothing optimized yet
    pipe.run(until="optimize")
    v = pipe.verdict()
    assert pipe.optimize.converged and not v.usable and v.reason == "low coverage" and v.lines > 150
    assert "NOT USABLE" in repr(pipe) and f"set field__lines={v.lines}" in repr(pipe)
    assert "NOT USABLE" in pipe._repr_html_()
    assert pipe.status()["field"] == "ready" and pipe.params("field").lines == 150  # the search used copies
    ok = pipe.copy(field__lines=v.lines).run(until="optimize")
    assert ok.verdict().usable and ok.cut.coverage == pytest.approx(v.lines_coverage, rel=1e-9)
    assert "design    usable" in repr(ok)
