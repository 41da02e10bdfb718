"""A triangle mesh as binary glTF 2.0 (``.glb``): positions and indices, nothing else.

Written here with numpy and :mod:`struct` rather than through a mesh library, whose import alone costs
more CPU time than writing all of a design's other files.
"""

from __future__ import annotations

import json
import struct

import numpy as np

_FLOAT, _UINT = 5126, 5125  # glTF componentType
_ARRAY_BUFFER, _ELEMENT_ARRAY_BUFFER = 34962, 34963


def _pad(data: bytes, fill: bytes) -> bytes:
    return data + fill * (-len(data) % 4)


def glb_bytes(V: np.ndarray, F: np.ndarray, name: str = "mesh") -> bytes:
    """The ``.glb`` file of a triangle mesh.

    Parameters
    ----------
    V : (n, 3) float array — vertex positions (written as float32)
    F : (m, 3) int array — triangles, indices into ``V`` (written as uint32)
    name : str — the mesh's and node's name in the file

    Returns
    -------
    bytes — a glTF 2.0 binary: one scene, one node, one mesh with one triangle primitive (``POSITION`` and
    ``indices``), one buffer with the indices first, then the positions.
    """
    pos = np.ascontiguousarray(V, dtype="<f4").reshape(-1, 3)
    idx = np.ascontiguousarray(F, dtype="<u4").reshape(-1, 3)
    ib, pb = idx.tobytes(), pos.tobytes()  # each a multiple of 4 bytes
    lo = pos.min(axis=0) if len(pos) else np.zeros(3, dtype="<f4")
    hi = pos.max(axis=0) if len(pos) else np.zeros(3, dtype="<f4")
    gltf = {
        "asset": {"version": "2.0", "generator": "smocknb"},
        "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"name": name, "mesh": 0}],
        "meshes": [{"name": name, "primitives": [{"attributes": {"POSITION": 1}, "indices": 0, "mode": 4}]}],
        "accessors": [
            {"bufferView": 0, "componentType": _UINT, "type": "SCALAR", "count": int(idx.size),
             "min": [int(idx.min()) if idx.size else 0], "max": [int(idx.max()) if idx.size else 0]},
            {"bufferView": 1, "componentType": _FLOAT, "type": "VEC3", "count": len(pos),
             "min": [float(x) for x in lo], "max": [float(x) for x in hi]},
        ],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": len(ib), "target": _ELEMENT_ARRAY_BUFFER},
            {"buffer": 0, "byteOffset": len(ib), "byteLength": len(pb), "target": _ARRAY_BUFFER},
        ],
        "buffers": [{"byteLength": len(ib) + len(pb)}],
    }
    js = _pad(json.dumps(gltf, separators=(",", ":")).encode("utf-8"), b" ")
    binary = ib + pb
    total = 12 + 8 + len(js) + 8 + len(binary)
    return b"".join((struct.pack("<4sII", b"glTF", 2, total), struct.pack("<I4s", len(js), b"JSON"), js,
                     struct.pack("<I4s", len(binary), b"BIN\x00"), binary))
