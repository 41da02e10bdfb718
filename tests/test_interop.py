import subprocess
import sys

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from smocknb import (
    FinitePattern,
    PatternError,
    UnitPattern,
    build_tangram,
    builtin_names,
    load_pattern,
    read_full_obj,
    read_usp,
)
from smocknb.interop import full_obj_text, usp_text

USP_NAMES = [n for n in builtin_names() if load_pattern(n).is_uniform and load_pattern(n).lattice == "square"]


@pytest.mark.parametrize("name", USP_NAMES)
def test_usp_round_trip(name, tmp_path):
    p = load_pattern(name)
    q = read_usp(usp_text(p), name=name)
    assert q.grid == p.grid and q.lines == p.lines
    f = p.save(tmp_path / f"{name}.usp")
    assert load_pattern(f).lines == p.lines


def test_usp_grid_index_and_sp_authority():
    # sl gives the braid; sp records (authoritative) give another line set and win
    text = "gridX 3\ngridY 2\nsl 4 9\nsl 5 2\nfoo bar\n"
    p = read_usp(text)
    assert p.lines == (((0, 1), (1, 2)), ((1, 1), (2, 0)))
    text += "sp 0 0 1 0\nsp 0 1 2 0\nsp 1 2 1 0\nsp 1 2 2 0\n"
    assert read_usp(text).lines == (((0, 1), (1, 2)), ((2, 1), (2, 2)))


@pytest.mark.parametrize(
    "text, message",
    [
        ("gridY 2\nsl 1 2\n", "missing 'gridX'"),
        ("gridX 3\ngridY 2\n", "no stitching lines"),
        ("gridX 3\ngridY 2\nsl 1 99\n", "outside the 3×2 grid"),
        ("gridX x\n", "expected an integer"),
        ("gridX 3\ngridY 2\nsp 0 0.5 1 0\nsp 0 1 1 0\n", "not on the integer grid"),
        ("gridX 3\ngridY 2\nsl 4 4\n", "twice in that line"),
        ("gridX 0\n", "between 1 and 256"),
    ],
)
def test_bad_usp(text, message):
    with pytest.raises(PatternError, match=message):
        read_usp(text, source="bad.usp")


def test_usp_refuses_non_uniform():
    p = load_pattern("braid").with_lines(load_pattern("braid").lines, column_widths=(1.0, 2.0, 1.0))
    with pytest.raises(PatternError, match="non-uniform"):
        usp_text(p)


@pytest.mark.parametrize("name", ["arrow", "braid", "diamond", "star"])
def test_full_obj_round_trip_keeps_tangram(name):
    fp = load_pattern(name).tile(3, 2)
    text = full_obj_text(fp)
    assert "\ne " in text and "\nl " in text
    back = read_full_obj(text, source=f"{name}.obj")
    assert isinstance(back, FinitePattern)
    np.testing.assert_allclose(back.vertices, fp.vertices)
    assert [list(x) for x in back.lines] == [list(x) for x in fp.lines]
    assert build_tangram(back).summary() == build_tangram(fp).summary()


def test_full_obj_line_splitting():
    text = "\n".join(["v 0 0 0", "v 1 0 0", "v 1 1 0", "v 0 1 0", "f 1 2 3 4",
                      "l 1 2", "l 2 3", "l 4 3"]) + "\n"
    # second record continues the line (1 -> 2 -> 3); third starts a new one, and 3 is reused -> error
    with pytest.raises(PatternError, match="used by lines 0 and 1"):
        read_full_obj(text)
    ok = "\n".join(["v 0 0 0", "v 1 0 0", "v 1 1 0", "v 0 1 0", "v 2 0 0", "v 2 1 0",
                    "f 1 2 3 4", "f 2 5 6 3", "l 1 2", "l 2 4", "l 5 6"]) + "\n"
    p = read_full_obj(ok)
    assert [list(x) for x in p.lines] == [[0, 1, 3], [4, 5]]


@pytest.mark.parametrize(
    "text, message",
    [
        ("", "no vertices"),
        ("v 0 0 0\nv 1 0 0\nv 1 1 0\nl 1 2\n", "no faces"),
        ("v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\n", "no stitching segments"),
        ("v 0 0 0\nv 1 0 1\nv 1 1 0\nf 1 2 3\nl 1 2\n", "not flat"),
        ("v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 9\nl 1 2\n", "out of range"),
        ("v 0 0 nan\n", "not finite"),
        ("v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\nl 1\n", "at least two"),
    ],
)
def test_bad_full_obj(text, message):
    with pytest.raises(PatternError, match=message):
        read_full_obj(text, source="bad.obj")


def _valid_texts():
    p = load_pattern("arrow")
    return [p.to_json(), usp_text(p), full_obj_text(p.tile(2, 2))]


LOADERS = [
    lambda t: UnitPattern.from_json(t),
    lambda t: read_usp(t),
    lambda t: read_full_obj(t),
]


def _check(loader, text):
    try:
        out = loader(text)
    except PatternError as exc:
        assert "\n" not in str(exc)
        return
    assert isinstance(out, (UnitPattern, FinitePattern))


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(which=st.integers(0, 2), cut=st.floats(0, 1), junk=st.text(max_size=40))
def test_fuzz_truncated_files(which, cut, junk):
    text = _valid_texts()[which]
    _check(LOADERS[which], text[: int(cut * len(text))] + junk)


@settings(max_examples=150, deadline=None)
@given(which=st.integers(0, 2), data=st.binary(max_size=300))
def test_fuzz_garbage(which, data):
    _check(LOADERS[which], data.decode("utf-8", errors="replace"))


@settings(max_examples=100, deadline=None)
@given(which=st.integers(0, 2), pos=st.floats(0, 1), tok=st.sampled_from(
    ["-1", "1e999", "nan", "[", "]", "{", "}", ",", "0", "9999", "x", "sl", "sp", "l", "f", "v", "e", '"', "-"]))
def test_fuzz_token_mutations(which, pos, tok):
    text = _valid_texts()[which]
    k = int(pos * len(text))
    _check(LOADERS[which], text[:k] + tok + text[k + 1:])


def test_load_pattern_dispatch_by_suffix(tmp_path):
    p = load_pattern("braid")
    (tmp_path / "b.usp").write_text(usp_text(p))
    (tmp_path / "b.obj").write_text(full_obj_text(p.tile(2, 2)))
    assert isinstance(load_pattern(tmp_path / "b.usp"), UnitPattern)
    assert isinstance(load_pattern(tmp_path / "b.obj"), FinitePattern)


def test_usp_format_known_without_importing_interop(tmp_path):
    """Saving and loading .usp works in a fresh process that imported only the pattern model."""
    code = ("import sys; from smocknb.pattern import load_pattern; p = load_pattern('arrow'); "
            f"out = p.save(r'{tmp_path / 'a.usp'}'); text = out.read_text(); "
            "assert 'gridX' in text and not text.lstrip().startswith('{'), text[:40]; "
            "assert load_pattern(str(out)).lines == p.lines")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
