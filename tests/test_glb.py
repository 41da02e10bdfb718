"""The preview's binary glTF writer: the file a glTF reader loads back, positions and triangles intact."""

from __future__ import annotations

import io
import json
import struct

import numpy as np
import trimesh

from smocknb.glb import glb_bytes


def _mesh() -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(3)
    V = rng.normal(size=(7, 3)) * 40.0
    F = np.array([[0, 1, 2], [2, 1, 3], [3, 4, 5], [5, 6, 0], [6, 4, 2]])
    return V, F


def test_glb_reads_back_with_its_positions_and_triangles():
    V, F = _mesh()
    data = glb_bytes(V, F, name="preview")
    magic, version, length = struct.unpack("<4sII", data[:12])
    assert (magic, version, length) == (b"glTF", 2, len(data))
    assert len(data) % 4 == 0
    m = trimesh.load(io.BytesIO(data), file_type="glb", process=False, force="mesh")
    assert np.allclose(np.asarray(m.vertices), V.astype(np.float32), atol=1e-5)
    assert np.array_equal(np.asarray(m.faces), F)


def test_glb_header_bounds_and_chunks():
    V, F = _mesh()
    data = glb_bytes(V, F)
    n_json, kind = struct.unpack("<I4s", data[12:20])
    assert kind == b"JSON" and n_json % 4 == 0
    gltf = json.loads(data[20:20 + n_json])
    pos = gltf["accessors"][1]
    assert pos["count"] == len(V) and np.allclose(pos["min"], V.min(axis=0), atol=1e-4)
    assert np.allclose(pos["max"], V.max(axis=0), atol=1e-4)
    assert gltf["accessors"][0]["count"] == F.size and gltf["accessors"][0]["max"] == [int(F.max())]
    n_bin, kind = struct.unpack("<I4s", data[20 + n_json:28 + n_json])
    assert kind == b"BIN\x00" and n_bin == gltf["buffers"][0]["byteLength"] == F.size * 4 + V.size * 4
    assert 28 + n_json + n_bin == len(data)
