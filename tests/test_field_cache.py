"""The in-process cache of disk parameterizations: the same field as computing afresh, keyed by the mesh's
content and the parameters that orient and schedule the field."""

import numpy as np
import pytest

from smocknb import Pipeline
from smocknb.mesh import Mesh, builtin_mesh
from smocknb.stages import field as field_stage


def _run(mesh, **kw):
    return Pipeline(mesh=mesh, pattern=kw.pop("pattern", "arrow"), **kw).run(until="field").field


def test_cached_parameterization_equals_fresh_bit_for_bit():
    mesh = builtin_mesh("saddle", 16)
    field_stage.clear_cache()
    first = _run(mesh, field__lines=120)
    again = _run(mesh, field__lines=120)
    field_stage.clear_cache()
    fresh = _run(mesh, field__lines=120)
    assert again.uv is first.uv and fresh.uv is not first.uv
    for name in ("uv", "U", "V", "line_uv", "line_xyz", "keep"):
        assert np.array_equal(getattr(first, name), getattr(fresh, name)), name
    assert first.rotation == fresh.rotation and len(first.history) == len(fresh.history)
    assert np.array_equal(first.distortion.sigma, fresh.distortion.sigma)


def test_other_pattern_or_lines_reuse_the_parameterization_and_tile_it_again():
    mesh = builtin_mesh("saddle", 16)
    field_stage.clear_cache()
    a = _run(mesh, field__lines=120)
    b = _run(mesh, field__lines=60, pattern="box")
    assert b.uv is a.uv and b.n_lines != a.n_lines
    field_stage.clear_cache()
    b_fresh = _run(mesh, field__lines=60, pattern="box")
    assert np.array_equal(b.line_xyz[b.keep], b_fresh.line_xyz[b_fresh.keep]) and b.scale == b_fresh.scale


@pytest.mark.parametrize("change", [{"field__rotation": 30.0}, {"field__align": "boundary"},
                                    {"field__schedule": "paper"}])
def test_orienting_and_scheduling_parameters_are_in_the_key(change):
    mesh = builtin_mesh("saddle", 16)
    base = _run(mesh, field__lines=120)
    other = _run(mesh, field__lines=120, **change)
    assert other.uv is not base.uv and not np.array_equal(other.uv, base.uv)


def test_the_key_is_the_mesh_content():
    mesh = builtin_mesh("saddle", 16)
    base = _run(mesh, field__lines=120)
    same = Mesh(mesh.V.copy(), mesh.F.copy(), name="another name")
    assert _run(same, field__lines=120).uv is base.uv
    V = mesh.V.copy()
    V[:, 2] *= 1.5  # another surface
    assert _run(Mesh(V, mesh.F.copy()), field__lines=120).uv is not base.uv


def test_cached_arrays_are_read_only():
    f = _run(builtin_mesh("saddle", 16), field__lines=120)
    for a in (f.uv, f.U, f.V, f.distortion.sigma):
        with pytest.raises(ValueError):
            a[0] = 0


def test_bound(monkeypatch):
    field_stage.clear_cache()
    monkeypatch.setattr(field_stage, "CACHE_SIZE", 2)
    mesh = builtin_mesh("saddle", 16)
    for r in (0.0, 10.0, 20.0):
        _run(mesh, field__lines=120, field__rotation=r)
    assert len(field_stage._CACHE) == 2


def test_bound_in_bytes(monkeypatch):
    field_stage.clear_cache()
    mesh = builtin_mesh("saddle", 16)
    first = field_stage.disk_parameterization(mesh, Pipeline(mesh=mesh, pattern="arrow").params("field"))
    assert first.nbytes == first.uv.nbytes + 2 * first.U.nbytes + first.distortion.sigma.nbytes
    monkeypatch.setattr(field_stage, "CACHE_BYTES", int(2.5 * first.nbytes))  # room for two
    for r in (10.0, 20.0, 30.0):
        _run(mesh, field__lines=120, field__rotation=r)
    assert len(field_stage._CACHE) == 2
    monkeypatch.setattr(field_stage, "CACHE_BYTES", 1)  # none fits: the latest is still kept
    last = _run(mesh, field__lines=120, field__rotation=40.0)
    assert list(field_stage._CACHE.values()) == [field_stage.disk_parameterization(
        mesh, Pipeline(mesh=mesh, pattern="arrow", field__rotation=40.0).params("field"))]
    assert _run(mesh, field__lines=120, field__rotation=40.0).uv is last.uv
