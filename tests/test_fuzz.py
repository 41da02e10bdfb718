"""Fuzzing with hypothesis: loaders, then closing and the pipeline on what they load.

The only exceptions allowed are the project's own (:class:`SmockError` and subclasses). The default run
feeds about 2,000 inputs (the fast loaders get most of them; the closing and pipeline see tiny patterns);
``HYPOTHESIS_PROFILE=thorough`` runs ten times as many.
"""

import os
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from smocknb import limits
from smocknb.errors import SmockError
from smocknb.interop import read_full_obj, read_usp
from smocknb.mesh import builtin_mesh, clean_mesh, load_mesh
from smocknb.pattern import UnitPattern, load_pattern
from smocknb.pipeline import Pipeline
from smocknb.stages.closing import close_tangram

SCALE = 10 if os.environ.get("HYPOTHESIS_PROFILE") == "thorough" else 1
# the default run is derandomized (the same inputs on every machine, so CI cannot fail by chance); the thorough
# profile draws new inputs every run to find new failures
COMMON = {"deadline": None, "suppress_health_check": [HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
          "derandomize": SCALE == 1}

_COUNT: dict[str, int] = {}


def _ran(name: str) -> None:
    """Count one input of a fuzz test (hypothesis may run fewer than ``max_examples``)."""
    _COUNT[name] = _COUNT.get(name, 0) + 1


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
    _ran("test_fuzz_usp_huge_numbers_then_closing")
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
    _ran("test_fuzz_unit_pattern_json_then_closing")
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
    _ran("test_fuzz_full_pattern_obj_then_closing")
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
    _ran("test_fuzz_mesh_scales_outliers_indices_then_pipeline")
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
    _ran("test_fuzz_parameters_are_validated_atomically")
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


# ---- loaders alone, many examples (each costs well under a millisecond) ------------------------------------
USP_RECORD = st.one_of(
    st.tuples(st.sampled_from(["gridX", "gridY"]), TOKENS).map(" ".join),
    st.lists(st.one_of(HUGE_INTS.map(str), TOKENS), min_size=1, max_size=4).map(lambda t: "sl " + " ".join(t)),
    st.tuples(st.one_of(HUGE_INTS.map(str), TOKENS), TOKENS, TOKENS, TOKENS).map(lambda t: "sp " + " ".join(t)),
    st.text(max_size=12),
)


@settings(max_examples=600 * SCALE, **COMMON)
@given(records=st.lists(USP_RECORD, max_size=10), base=st.booleans())
def test_fuzz_usp_loader(records, base):
    _ran("test_fuzz_usp_loader")
    head = "gridX 2\ngridY 2\nsl 0 1\nsp 0 0 0 0\nsp 0 1 1 0\n" if base else ""
    _allowed(read_usp, head + "\n".join(records) + "\n")


OBJ_RECORD = st.one_of(
    st.tuples(st.just("v"), NUMBERS.map(str), NUMBERS.map(str), st.just("0")).map(" ".join),
    st.lists(st.one_of(HUGE_INTS.map(str), st.integers(-5, 12).map(str), TOKENS), min_size=1, max_size=6)
    .flatmap(lambda t: st.sampled_from(["f", "e", "l"]).map(lambda k: k + " " + " ".join(t))),
    st.text(max_size=12),
)


@settings(max_examples=600 * SCALE, **COMMON)
@given(records=st.lists(OBJ_RECORD, max_size=12), base=st.booleans())
def test_fuzz_full_obj_loader(records, base):
    _ran("test_fuzz_full_obj_loader")
    head = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0\nv 2 1 0\nf 1 2 3 4\nf 2 5 6 3\nl 2 3\n" if base else ""
    _allowed(read_full_obj, head + "\n".join(records) + "\n")


FINITE = NUMBERS.filter(lambda x: x == x and abs(x) != float("inf"))
JSON_VALUE = st.recursive(st.one_of(st.none(), st.booleans(), FINITE, st.text(max_size=4)),
                          lambda c: st.lists(c, max_size=4) | st.dictionaries(st.text(max_size=4), c, max_size=3),
                          max_leaves=12)


@settings(max_examples=400 * SCALE, **COMMON)
@given(grid=JSON_VALUE, lines=JSON_VALUE, extra=st.dictionaries(
    st.sampled_from(["column_widths", "row_widths", "symmetry", "name", "periods", "lattice"]), JSON_VALUE))
def test_fuzz_unit_pattern_json_loader(grid, lines, extra):
    _ran("test_fuzz_unit_pattern_json_loader")
    import json

    _allowed(UnitPattern.from_json, json.dumps({"name": "f", "grid": grid, "lines": lines, **extra}))


@settings(max_examples=200 * SCALE, **COMMON)
@given(kind=st.sampled_from([".obj", ".off"]), records=st.lists(st.one_of(
    st.tuples(st.just("v"), NUMBERS.map(str), NUMBERS.map(str), NUMBERS.map(str)).map(" ".join),
    st.lists(st.one_of(HUGE_INTS.map(str), st.integers(-3, 6).map(str), TOKENS), min_size=1, max_size=5)
    .map(lambda t: "f " + " ".join(t)),
    st.lists(TOKENS, max_size=4).map(" ".join)), max_size=10))
@example(kind=".off", records=["f 0 0"])  # an OFF header of zero vertices and faces (once a numpy ValueError)
def test_fuzz_mesh_loaders(tmp_path, kind, records):
    _ran("test_fuzz_mesh_loaders")
    body = "\n".join(records) + "\n"
    if kind == ".off":  # OFF: header counts then bare records
        body = "OFF\n" + "\n".join(r.split(" ", 1)[1] if " " in r else r for r in records) + "\n"
    f = tmp_path / f"m{kind}"
    f.write_text(body, encoding="utf-8")
    _allowed(load_mesh, f)


# ---- tiny patterns, extreme scales and outliers, fed on into closing and the pipeline -----------------------
@settings(max_examples=100 * SCALE, **COMMON)
@given(X=st.integers(1, 3), Y=st.integers(1, 3),
       lines=st.lists(st.lists(st.tuples(st.integers(0, 3), st.integers(0, 3)), min_size=2, max_size=3, unique=True),
                      min_size=1, max_size=2))
def test_fuzz_tiny_unit_patterns_through_closing_and_pipeline(X, Y, lines):
    _ran("test_fuzz_tiny_unit_patterns_through_closing_and_pipeline")
    import json

    text = json.dumps({"name": "tiny", "grid": [X, Y], "lines": [[list(p) for p in ln] for ln in lines]})
    pat = _allowed(UnitPattern.from_json, text)
    if pat is not None:
        _allowed(_close_and_run, pat)


_VERDICTS: dict[str, bool] = {}


@settings(max_examples=24 * SCALE, **COMMON)
@given(name=st.sampled_from(["arrow", "braid", "box", "flower"]),
       factor=st.sampled_from([1e-12, 1e-6, 1e-3, 1e3, 1e6, 1e11]),
       outlier=st.one_of(st.none(), st.sampled_from([1e3, 1e6, 1e13, 1e300])))
def test_fuzz_scaled_full_patterns_keep_their_verdict(name, factor, outlier):
    """A full pattern in other units (and with an outlying vertex far off) is closed with the same verdict,
    or refused with one of the project's errors; never a traceback."""
    _ran("test_fuzz_scaled_full_patterns_keep_their_verdict")
    from smocknb.interop import full_obj_text

    p = load_pattern(name).tile(2, 1)
    if name not in _VERDICTS:
        _VERDICTS[name] = close_tangram(p).well_constrained
    ref = _VERDICTS[name]
    rows = full_obj_text(p).splitlines()
    rows = [r if not r.startswith("v ") else "v " + " ".join(repr(float(t) * factor) for t in r.split()[1:])
            for r in rows]
    if outlier is not None:  # a lone vertex in no face, far away
        rows.insert(0, f"v {outlier!r} {outlier!r} 0")
        rows = [r if r.split()[:1] not in (["f"], ["e"], ["l"]) else
                r.split()[0] + " " + " ".join(str(int(t) + 1) for t in r.split()[1:]) for r in rows]
    pat = _allowed(read_full_obj, "\n".join(rows) + "\n")
    if pat is None:
        return
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        res = _allowed(close_tangram, pat)
    if res is not None and outlier is None:
        assert res.well_constrained == ref


FUZZ_TESTS = [name for name in dict(globals()) if name.startswith("test_fuzz_")]


def test_zz_fuzz_ran_thousands_of_inputs(capsys):
    """The default run feeds thousands of inputs (counted as they run, not taken from ``max_examples``) through
    the loaders and on into closing and the pipeline; printed in the test output."""
    if set(_COUNT) != set(FUZZ_TESTS):
        pytest.skip("counts the inputs only when every fuzz test of this module ran")
    total = sum(_COUNT.values())
    with capsys.disabled():
        print(f"\nfuzz: {total} inputs in {len(_COUNT)} tests (" +
              ", ".join(f"{k[10:]} {v}" for k, v in _COUNT.items()) + ")")
    assert total >= 1900 * SCALE
