"""The design files' fast writers give the text the plain ones gave."""

from __future__ import annotations

import json

import numpy as np

from smocknb.export import _dumps, json_safe


def test_dumps_equals_the_safe_copy_and_replaces_non_finite_values():
    data = {"a": np.arange(4).reshape(2, 2), "b": [np.float32(0.5), np.int64(3), np.bool_(True), 1.25, "x"],
            "c": {"d": (1, 2.0), "e": np.round(np.linspace(0, 1, 7), 6).tolist(), "f": None}}
    plain = json.dumps(json_safe(data), allow_nan=False, separators=(",", ":"))
    assert _dumps(data, separators=(",", ":")) == plain
    bad = dict(data, g=[1.0, float("nan")], h=np.array([np.inf]))
    text = _dumps(bad)
    assert json.loads(text)["g"] == [1.0, None] and json.loads(text)["h"] == [None]
    assert text == json.dumps(json_safe(bad), allow_nan=False)


def test_plain_obj_fast_path_reads_what_the_line_reader_reads(tmp_path):
    from smocknb import mesh

    rng = np.random.default_rng(1)
    V = rng.normal(size=(9, 3))
    F = np.array([[0, 1, 2], [2, 3, 4], [4, 5, 6], [6, 7, 8], [8, 0, 3]])
    path = mesh.save_obj(tmp_path / "m.obj", V, F, header="test")
    text = path.read_text() + "vn 0 0 1\ns off\n"
    fast = mesh._read_plain_obj(text)
    assert fast is not None
    assert np.allclose(fast[0], V, rtol=1e-8) and np.array_equal(fast[1], F)
    # anything else goes to the line reader: slashes, a comment after a record, a quad, a tab, out of range
    for odd in ("f 1/1 2/2 3/3\n", "f 1 2 3 # c\n", "f 1 2 3 4\n", "v\t1 2 3\n", "f 1 2 99\n", "f -1 -2 -3\n"):
        assert mesh._read_plain_obj(text + odd) is None, odd
