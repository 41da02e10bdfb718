"""Fuzzing with hypothesis: loaders, then closing and the pipeline on what they load.

The only exceptions allowed are the project's own (:class:`SmockError` and subclasses). Example counts stay
modest here; ``HYPOTHESIS_PROFILE=thorough`` runs ten times as many.
"""

import os
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from smocknb import limits
from smocknb.errors import SmockError
from smocknb.interop import read_full_obj, read_usp
from smocknb.mesh import builtin_mesh, clean_mesh, load_mesh
from smocknb.pattern import UnitPattern, load_pattern
from smocknb.pipeline import Pipeline
from smocknb.stages.closing import close_tangram

SCALE = 10 if os.environ.get("HYPOTHESIS_PROFILE") == "thorough" else 1
COMMON = {"deadline": None, "suppress_health_check": [HealthCheck.too_slow, HealthCheck.function_scoped_fixture]}

HUGE_INTS = st.one_of(st.integers(-(10**30), 10**30), st.sampled_from([2**63, 2**64, -(2**63) - 1, 10**400]))
NUMBERS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([1e300, -1e300, 1e308, 5e-324, 0.0, -0.0]),
    HUGE_INTS,
)
TOKENS = st.one_of(NUMBERS.map(str), st.sampled_from(["9" * 5000, "1e999", "nan", "-inf", "0x10", "1/2/3", ""]))


def _close_and_run(pattern):
    """Feed a loaded pattern on: closing (within the limits) and a pipeline to the closing stage."""
    try:
        limits.check_pattern(pattern)
    except SmockError:
        return
    if len(pattern.lines) > 30:
        return
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        close_tangram(pattern)
        Pipeline(pattern=pattern).run(until="closing")


def _allowed(fn, *args):
    try:
        return fn(*args)
    except SmockError:
        return None


@settings(max_examples=30 * SCALE, **COMMON)
@given(gx=HUGE_INTS, gy=st.integers(1, 6), idx=st.lists(HUGE_INTS, min_size=1, max_size=6),
       sp=st.lists(st.tuples(st.integers(-2, 3), TOKENS, TOKENS), max_size=6))
def test_fuzz_usp_huge_numbers_then_closing(gx, gy, idx, sp):
    text = f"gridX {gx}\ngridY {gy}\nsl {' '.join(map(str, idx))}\n"
    text += "".join(f"sp {li} {x} {y} 0\n" for li, x, y in sp)
    pat = _allowed(read_usp, text)
    if pat is not None:
        _allowed(_close_and_run, pat)


@settings(max_examples=30 * SCALE, **COMMON)
@given(grid=st.tuples(HUGE_INTS, st.integers(1, 5)), pts=st.lists(st.tuples(HUGE_INTS, st.integers(0, 5)),
       min_size=1, max_size=4), widths=st.one_of(st.none(), st.lists(NUMBERS, min_size=1, max_size=5)),
       sym=st.one_of(HUGE_INTS, st.just(2)))
def test_fuzz_unit_pattern_json_then_closing(grid, pts, widths, sym):
    import json

    d = {"name": "f", "grid": list(grid), "lines": [[list(p) for p in pts]], "symmetry": sym}
    if widths is not None:
        d["column_widths"] = widths
    try:
        text = json.dumps(d)
    except ValueError:  # pragma: no cover
        return
    pat = _allowed(UnitPattern.from_json, text)
    if pat is not None:
        _allowed(_close_and_run, pat)


def _full_obj(vs, fs, ls):
    out = [f"v {x} {y} 0" for x, y in vs]
    out += ["f " + " ".join(map(str, f)) for f in fs]
    out += [f"l {a} {b}" for a, b in ls]
    return "\n".join(out) + "\n"


@settings(max_examples=12 * SCALE, **COMMON)
@given(m=st.integers(1, 2), n=st.integers(1, 2), scale=st.sampled_from([1e-9, 1.0, 1e9, 1e300]),
       mutate=st.lists(st.tuples(st.integers(0, 200), TOKENS), max_size=3), drop_faces=st.booleans())
def test_fuzz_full_pattern_obj_then_closing(m, n, scale, mutate, drop_faces):
    from smocknb.interop import full_obj_text

    text = full_obj_text(load_pattern("arrow").tile(m, n))
    rows = text.splitlines()
    rows = [r if not r.startswith("v ") else "v " + " ".join(str(float(t) * scale) for t in r.split()[1:])
            for r in rows]
    if drop_faces:  # the graph is then read from the e records
        rows = [r for r in rows if not r.startswith("f ")]
    for pos, tok in mutate:
        k = pos % len(rows)
        parts = rows[k].split()
        if len(parts) > 1:
            parts[1 + pos % (len(parts) - 1)] = tok
            rows[k] = " ".join(parts)
    pat = _allowed(read_full_obj, "\n".join(rows) + "\n")
    if pat is not None:
        _allowed(_close_and_run, pat)


def _mesh_text(V, F):
    return "\n".join([f"v {x!r} {y!r} {z!r}" for x, y, z in V] + [f"f {a} {b} {c}" for a, b, c in F]) + "\n"


@settings(max_examples=8 * SCALE, **COMMON)
@given(factor=st.sampled_from([1e-200, 1e-90, 1e-12, 1.0, 1e13, 1e80, 1e200]),
       shift=st.sampled_from([0.0, 1e6, 1e16]),
       outlier=st.one_of(st.none(), st.tuples(st.integers(0, 48), st.sampled_from([1e2, 1e4, 1e8, 1e300]))),
       bad_index=st.one_of(st.none(), HUGE_INTS))
def test_fuzz_mesh_scales_outliers_indices_then_pipeline(tmp_path, factor, shift, outlier, bad_index):
    base = builtin_mesh("bump", 6)
    V = base.V * factor + shift * factor
    if outlier is not None:
        V = V.copy()
        V[outlier[0]] = V[outlier[0]] + outlier[1] * factor
    F = (base.F + 1).tolist()
    if bad_index is not None:
        F[3][1] = bad_index
    f = tmp_path / "fuzz.obj"
    f.write_text(_mesh_text(V, F), encoding="utf-8")
    mesh = _allowed(load_mesh, f)
    if mesh is None:
        return
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        pipe = Pipeline(mesh=mesh, field__lines=12)
        _allowed(pipe.run, "field")
    if pipe.status()["field"] == "ready":
        W = pipe.target().to_world(pipe.target().V)
        assert np.allclose(W, mesh.V, rtol=1e-9, atol=1e-9 * float(np.abs(mesh.V).max()))


@settings(max_examples=40 * SCALE, **COMMON)
@given(key=st.sampled_from(["field__lines", "field__rotation", "open__eta", "preview__subdivisions",
                            "closing__steps", "optimize__schedule", "preview__side"]),
       value=st.one_of(NUMBERS, st.text(max_size=5), st.none(), st.booleans(),
                       st.sampled_from([np.int64(300), np.float32(0.5), np.uint64(2**63), [1], {"a": 1}])))
def test_fuzz_parameters_are_validated_atomically(key, value):
    pipe = Pipeline(mesh="builtin:saddle", field__lines=100)
    before = pipe.get_params()
    try:
        pipe.set_params(**{key: value, "closing__eta": 0.25})
    except SmockError:
        assert pipe.get_params() == before
        return
    assert pipe.params("closing").eta == 0.25


@pytest.mark.parametrize("data", [b"\x00" * 10, b"v 1 2 3\n" * 3, b"solid x\nendsolid\n"])
def test_binary_junk_is_refused(tmp_path, data):
    for ext in (".obj", ".off", ".stl", ".ply"):
        f = tmp_path / f"j{ext}"
        f.write_bytes(data)
        with pytest.raises(SmockError):
            load_mesh(f)


def test_clean_mesh_rejects_exotic_arrays():
    base = builtin_mesh("flat", 4)
    for V, F in [(base.V, base.F.astype(np.uint64) + np.uint64(2**63)),
                 (base.V, base.F.astype(float)), (base.V[:, :2], base.F), ([[1, "a", 3]], [[0, 0, 0]])]:
        with pytest.raises(SmockError):
            clean_mesh(V, F)
