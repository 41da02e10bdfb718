"""Faults the second outside review (``python bench/unseen_sweep.py --review``) found, each fed its input."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import numpy as np
import pytest

from smocknb import limits
from smocknb.cli import main
from smocknb.errors import LimitError
from smocknb.mesh import builtin_mesh, load_mesh, save_obj
from smocknb.pipeline import Pipeline

BENCH = Path(__file__).resolve().parents[1] / "bench"


def _bench(name: str):
    if str(BENCH) not in sys.path:
        sys.path.insert(0, str(BENCH))
    spec = importlib.util.spec_from_file_location(name, BENCH / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_max_faces_above_the_default_limit_is_honoured(tmp_path, capsys, monkeypatch):
    """--max-faces loaded the mesh, then the Pipeline checked it again against MAX_FACES and refused it."""
    m = builtin_mesh("saddle", 10)
    f = save_obj(tmp_path / "big.obj", m.V, m.F)
    monkeypatch.setattr(limits, "MAX_FACES", 50)
    assert main(["design", str(f), "--lines", "60", "--out", str(tmp_path / "o"), "--no-preview"]) == 2
    assert "MAX_FACES" in capsys.readouterr().err
    assert main(["design", str(f), "--lines", "60", "--max-faces", "1000", "--out", str(tmp_path / "o"),
                 "--no-preview"]) == 0
    assert json.loads((tmp_path / "o" / "report.json").read_text())["usable"]
    # a path is still loaded under the limit; a Mesh in hand is taken as it is
    with pytest.raises(LimitError, match="MAX_FACES"):
        Pipeline(mesh=str(f)).target()
    assert len(Pipeline(mesh=load_mesh(f, max_faces=1000)).target().F) == len(m.F)


@pytest.mark.parametrize("encoding", ["ascii", "binary_little_endian", "binary_big_endian"])
def test_the_independent_checker_reads_ply(tmp_path, encoding):
    """The checker read a .ply mesh as OBJ text and failed with ZeroDivisionError on a correct design."""
    ic = _bench("independent_check")
    V, F = _bench("unseen_sweep")._grid(5, 4)
    path = tmp_path / "m.ply"
    if encoding == "binary_big_endian":
        _bench("unseen_sweep").write_ply_big_endian(path, V, F)
    else:
        import trimesh

        trimesh.Trimesh(V, F, process=False).export(path, encoding="ascii" if encoding == "ascii" else "binary")
    W, G = ic.read_mesh(path)
    np.testing.assert_allclose(W, V, rtol=1e-7, atol=1e-12)
    assert np.array_equal(G, F)


def test_a_big_endian_ply_designs_like_its_obj(tmp_path):
    sweep = _bench("unseen_sweep")
    V, F = sweep._grid(12, 12)
    sweep.write_ply_big_endian(tmp_path / "s.ply", V, F)
    sweep.write_obj(tmp_path / "s.obj", V, F)
    a, b = load_mesh(tmp_path / "s.ply"), load_mesh(tmp_path / "s.obj")
    assert np.array_equal(a.V, b.V) and np.array_equal(a.F, b.F)
