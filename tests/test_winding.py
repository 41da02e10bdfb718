"""Faces wound against their neighbours are turned over on loading (each part to its majority's winding)."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

from smocknb import Pipeline
from smocknb.cli import main
from smocknb.errors import MeshError
from smocknb.mesh import MeshRepairWarning, clean_mesh
from smocknb.surfaces import realistic_surface


def _disk() -> tuple[np.ndarray, np.ndarray]:
    m = realistic_surface("bumpy_cap", n_vertices=700, seed=3)
    return np.array(m.V), np.array(m.F)


def _turned(F: np.ndarray, share: float, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """F with a random ``share`` of its faces turned over by swapping their last two corners (so a face wound
    back is a cyclic shift of the original, not the same row)."""
    sel = np.random.default_rng(seed).uniform(size=len(F)) < share
    G = F.copy()
    G[sel] = G[sel][:, [0, 2, 1]]
    return G, sel


def _same_winding(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Per row: whether face A[i] is a cyclic shift of B[i] (the same triangle, wound the same way)."""
    return np.any([np.all(np.roll(A, k, axis=1) == B, axis=1) for k in range(3)], axis=0)


def test_a_third_of_the_faces_turned_over_are_wound_back_with_a_warning():
    V, F = _disk()
    G, sel = _turned(F, 0.3)
    with pytest.warns(MeshRepairWarning, match=f"{sel.sum()} of {len(F)} faces were wound against"):
        m = clean_mesh(V, G, name="scan")
    assert m.cleaning["reoriented_faces"] == sel.sum()
    assert np.array_equal(m.V, clean_mesh(V, F).V) and _same_winding(m.F, F).all()


def test_the_winding_of_most_faces_wins():
    V, F = _disk()
    G, sel = _turned(F, 0.7, seed=1)
    with pytest.warns(MeshRepairWarning, match=f"{(~sel).sum()} of {len(F)} faces"):
        m = clean_mesh(V, G)
    assert _same_winding(m.F, F[:, ::-1]).all()  # the mirror of the clean mesh: the majority was turned over


def test_each_part_keeps_its_own_majority():
    from smocknb.mesh import _pair_key, _winding_flips

    V, F = _disk()
    A, sa = _turned(F, 0.2, seed=2)  # part one: mostly as wound
    B, sb = _turned(F, 0.8, seed=3)  # part two: mostly turned over
    FF = np.concatenate([A, B + len(V)])
    H = FF[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    _, inv, cnt = np.unique(_pair_key(np.sort(H, axis=1), 2 * len(V)), return_inverse=True, return_counts=True)
    turn = _winding_flips(H, inv, cnt, len(FF))
    assert np.array_equal(turn, np.concatenate([sa, ~sb]))


def test_a_clean_mesh_is_not_touched_and_a_one_sided_one_is_still_refused():
    V, F = _disk()
    with warnings.catch_warnings():
        warnings.simplefilter("error", MeshRepairWarning)
        m = clean_mesh(V, F)
    assert "reoriented_faces" not in m.cleaning and np.array_equal(m.F, F)
    from test_outside_review import _moebius

    with pytest.raises(MeshError, match="not orientable"):
        clean_mesh(*_moebius())


def test_the_design_of_a_badly_wound_mesh_is_the_clean_meshs(tmp_path):
    V, F = _disk()
    G, _ = _turned(F, 0.3, seed=4)
    with pytest.warns(MeshRepairWarning):
        bad = clean_mesh(V, G, name="bumpy")
    good = clean_mesh(V, F, name="bumpy")
    a = Pipeline(mesh=good, pattern="arrow", field__lines=120).run(until="optimize")
    b = Pipeline(mesh=bad, pattern="arrow", field__lines=120).run(until="optimize")
    assert a.cut.n_lines == b.cut.n_lines
    assert all(np.array_equal(p, q) for p, q in zip(a.cut.tangram.lines, b.cut.tangram.lines, strict=True))
    assert b.optimize.converged and b.optimize.E_shape == pytest.approx(a.optimize.E_shape, rel=1e-6, abs=1e-12)
    np.testing.assert_allclose(b.optimize.Y_open, a.optimize.Y_open, atol=1e-8 * np.ptp(a.optimize.Y_open))
    np.testing.assert_allclose(b.cut.Y_closed, a.cut.Y_closed, atol=1e-10)


def test_the_command_line_notes_the_repair_in_one_line(tmp_path, capsys):
    V, F = _disk()
    G, sel = _turned(F, 0.3, seed=5)
    path = tmp_path / "export.obj"
    path.write_text("".join(f"v {x:.17g} {y:.17g} {z:.17g}\n" for x, y, z in V)
                    + "".join(f"f {p + 1} {q + 1} {r + 1}\n" for p, q, r in G))
    assert main(["design", str(path), "--lines", "100", "--out", str(tmp_path / "o"), "--no-preview"]) == 0
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"smocknb: note: export: {sel.sum()} of {len(F)} faces")
    report = json.loads((tmp_path / "o" / "report.json").read_text())
    assert report["mesh_cleaning"]["reoriented_faces"] == sel.sum() and report["usable"]
