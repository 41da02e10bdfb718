import struct

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from smocknb.errors import MeshError
from smocknb.mesh import BUILTINS, builtin_mesh, clean_mesh, load_mesh, save_obj


def grid(n=4):
    t = np.linspace(0, 1, n + 1)
    x, y = np.meshgrid(t, t)
    V = np.stack([x.ravel(), y.ravel(), 0 * x.ravel()], axis=1)
    i, j = np.meshgrid(np.arange(n), np.arange(n))
    a = (j * (n + 1) + i).ravel()
    F = np.concatenate([np.stack([a, a + 1, a + n + 2], 1), np.stack([a, a + n + 2, a + n + 1], 1)])
    return V, F


def icosphere():
    import trimesh

    m = trimesh.creation.icosphere(subdivisions=1)
    return np.asarray(m.vertices), np.asarray(m.faces)


@pytest.mark.parametrize("name", sorted(BUILTINS))
def test_builtins_are_disks(name):
    m = builtin_mesh(name, resolution=8)
    assert m.is_disk and m.euler_characteristic == 1 and len(m.boundary_loops) == 1


def test_load_builtin_by_spec_and_unknown():
    assert load_mesh("builtin:saddle").name == "builtin:saddle"
    with pytest.raises(MeshError, match="Did you mean 'saddle'"):
        load_mesh("builtin:sadle")


def test_topology_of_closed_and_torus():
    import trimesh

    V, F = icosphere()
    m = clean_mesh(V, F)
    assert (m.euler_characteristic, m.genus, len(m.boundary_loops)) == (2, 0, 0)
    t = trimesh.creation.torus(major_radius=1, minor_radius=0.3, major_sections=16, minor_sections=8)
    m = clean_mesh(t.vertices, t.faces)
    assert (m.euler_characteristic, m.genus) == (0, 1)


def test_welding_and_unreferenced(tmp_path):
    V, F = grid(3)
    # triangle soup: every face with its own vertices, plus an unreferenced vertex
    Vs = V[F].reshape(-1, 3)
    Fs = np.arange(len(Vs)).reshape(-1, 3)
    Vs = np.concatenate([Vs, [[9.0, 9.0, 9.0]]])
    m = clean_mesh(Vs, Fs)
    assert len(m.V) == len(V) and len(m.F) == len(F)
    assert m.cleaning["welded_vertices"] == len(Vs) - 1 - len(V)
    assert m.cleaning["unreferenced_vertices_removed"] == 1


def test_degenerate_faces_removed_and_reported():
    V, F = grid(3)
    F2 = np.concatenate([F, [[0, 0, 1], [0, 1, 2]]])  # repeated index; collinear (zero area)
    m = clean_mesh(V, F2)
    assert len(m.F) == len(F) and m.cleaning["degenerate_faces_removed"] == 2


@pytest.mark.parametrize("case, message", [
    ("nan", "NaN or infinite"),
    ("range", "refers to vertex"),
    ("few", "at least 8"),
    ("nm_edge", "non-manifold edge"),
    ("nm_vertex", "non-manifold vertex"),
    ("components", "2 separate components"),
    ("shape", "shape"),
])
def test_validation_errors(case, message):
    V, F = grid(3)
    if case == "nan":
        V = V.copy()
        V[3, 1] = np.nan
    elif case == "range":
        F = F.copy()
        F[0, 0] = 999
    elif case == "few":
        F = F[:3]
    elif case == "nm_edge":
        V = np.concatenate([V, [[0.5, 0.5, 1.0]]])
        F = np.concatenate([F, [[0, 5, len(V) - 1]]])
    elif case == "nm_vertex":
        # a second grid whose first corner welds onto the first grid's corner (1, 1): a bowtie vertex
        V = np.concatenate([V, V + [1.0, 1.0, 0.0]])
        F = np.concatenate([F, F + 16])
    elif case == "components":
        V = np.concatenate([V, V + [5.0, 0, 0]])
        F = np.concatenate([F, F + 16])
    elif case == "shape":
        F = F[:, :2]
    with pytest.raises(MeshError, match=message):
        clean_mesh(V, F, name="bad")


def test_largest_component_is_offered_and_works():
    V, F = grid(3)
    V2, F2 = grid(1)
    V = np.concatenate([V, V2 + [5.0, 0, 0]])
    F = np.concatenate([F, F2 + 16])
    with pytest.raises(MeshError, match="largest_component=True"):
        clean_mesh(V, F)
    m = clean_mesh(V, F, largest_component=True)
    assert len(m.F) == 18 and m.cleaning["faces_in_dropped_components"] == 2


def _write_formats(tmp_path, V, F):
    import trimesh

    paths = {}
    save_obj(tmp_path / "m.obj", V, F)
    paths["obj"] = tmp_path / "m.obj"
    off = ["OFF", f"{len(V)} {len(F)} 0"] + [f"{x} {y} {z}" for x, y, z in V] + [f"3 {a} {b} {c}" for a, b, c in F]
    (tmp_path / "m.off").write_text("\n".join(off) + "\n")
    paths["off"] = tmp_path / "m.off"
    tm = trimesh.Trimesh(V, F, process=False)
    tm.export(tmp_path / "m.ply")
    paths["ply"] = tmp_path / "m.ply"
    # binary STL whose header starts with 'solid' (a classic trap)
    tri = V[F].astype(np.float32)
    blob = b"solid trap header".ljust(80, b" ") + struct.pack("<I", len(F))
    for t in tri:
        blob += struct.pack("<12fH", 0, 0, 0, *t.ravel(), 0)
    (tmp_path / "m.stl").write_bytes(blob)
    paths["stl"] = tmp_path / "m.stl"
    return paths


def test_all_formats_load_the_same_mesh(tmp_path):
    V, F = grid(4)
    for fmt, p in _write_formats(tmp_path, V, F).items():
        m = load_mesh(p)
        assert len(m.V) == 25 and len(m.F) == 32, fmt
        assert m.is_disk


def test_obj_with_vt_vn_and_missing_mtl(tmp_path):
    text = "mtllib missing.mtl\nusemtl x\n" + "".join(f"v {x} {y} {z}\nvt 0 0\nvn 0 0 1\n" for x, y, z in grid(3)[0])
    text += "".join(f"f {a + 1}/{a + 1}/{a + 1} {b + 1}/{b + 1}/{b + 1} {c + 1}//{c + 1}\n" for a, b, c in grid(3)[1])
    (tmp_path / "vt.obj").write_text(text)
    m = load_mesh(tmp_path / "vt.obj")
    assert len(m.F) == 18


def test_bad_files(tmp_path):
    with pytest.raises(MeshError, match="does not exist"):
        load_mesh(tmp_path / "nope.obj")
    (tmp_path / "x.xyz").write_text("1 2 3")
    with pytest.raises(MeshError, match="unsupported mesh format"):
        load_mesh(tmp_path / "x.xyz")
    (tmp_path / "e.obj").write_text("")
    with pytest.raises(MeshError, match="empty"):
        load_mesh(tmp_path / "e.obj")
    (tmp_path / "b.obj").write_text("v 1 2\nf 1 2 3\n")
    with pytest.raises(MeshError, match="malformed 'v'"):
        load_mesh(tmp_path / "b.obj")
    (tmp_path / "b.off").write_text("OFF\n3 1 0\n0 0 0\n")
    with pytest.raises(MeshError, match="truncated"):
        load_mesh(tmp_path / "b.off")


def _mesh_bytes(tmp_path):
    V, F = grid(3)
    p = _write_formats(tmp_path, V, F)
    return {k: v.read_bytes() for k, v in p.items()}


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(fmt=st.sampled_from(["obj", "off", "ply", "stl"]), cut=st.floats(0, 1), junk=st.binary(max_size=40))
def test_fuzz_mesh_loaders(tmp_path, fmt, cut, junk):
    data = _mesh_bytes(tmp_path)[fmt]
    f = tmp_path / f"fuzz.{fmt}"
    f.write_bytes(data[: int(cut * len(data))] + junk)
    try:
        m = load_mesh(f)
    except MeshError as exc:
        assert "\n" not in str(exc)
    else:
        assert len(m.F) >= 8 and np.isfinite(m.V).all()


def test_sorted_unique_is_numpys_unique():
    """The mesh checks' unique (a sort and a comparison of neighbours) gives np.unique's values and dtype."""
    from smocknb.mesh import _sorted_unique

    rng = np.random.default_rng(1)
    for a in (np.zeros(0, dtype=np.int64), np.array([3]), rng.integers(0, 50, size=(40, 3)),
              rng.integers(-5, 5, 1000), np.array([2**62, -(2**62), 2**62])):
        got, want = _sorted_unique(a), np.unique(a)
        assert np.array_equal(got, want) and got.dtype == want.dtype
