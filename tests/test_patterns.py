import json

import numpy as np
import pytest

from smocknb import PatternError, UnitPattern, builtin_names, load_pattern
from smocknb.pattern import FinitePattern

EXPECTED = {
    "arrow": ((4, 2), 2), "leaf": ((6, 2), 4), "braid": ((3, 2), 2), "heart": ((6, 2), 4),
    "box": ((4, 6), 8), "brick": ((4, 4), 4), "twisted_square": ((3, 3), 4), "diamond": ((10, 10), 16),
    "zigzag": ((4, 2), 2), "double_heart": ((4, 3), 4), "rotated_box": ((4, 4), 4), "star": ((4, 4), 2),
    "flower": ((4, 4), 5), "leaf_reverse": ((6, 2), 4),
}
ROTATIONAL = {"resch_3": ((2, 2), 1, 3, "triangular"), "resch_4": ((3, 3), 1, 4, "square"),
              "resch_6": ((3, 3), 2, 6, "triangular")}


def test_builtins_are_all_there():
    assert sorted([*EXPECTED, *ROTATIONAL]) == builtin_names()


@pytest.mark.parametrize("name", sorted(ROTATIONAL))
def test_rotational_builtin_states_lattice_and_symmetry(name):
    p = load_pattern(name)
    grid, n_lines, N, lattice = ROTATIONAL[name]
    assert isinstance(p, UnitPattern)
    assert (p.grid, p.n_lines, p.symmetry, p.lattice, p.family) == (grid, n_lines, N, lattice, "rotational")
    assert p.provenance and p.description


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_builtin_loads_with_published_size(name):
    p = load_pattern(name)
    assert isinstance(p, UnitPattern)
    assert p.grid == EXPECTED[name][0]
    assert p.n_lines == EXPECTED[name][1]
    assert p.symmetry == 2 and p.family == "translational"
    assert p.provenance and p.description


def test_arrow_coordinates_as_published():
    assert load_pattern("arrow").lines == (((0, 2), (1, 1), (2, 2)), ((2, 1), (3, 0), (4, 1)))


def test_name_is_normalised():
    assert load_pattern("Twisted-Square").name == "twisted_square"


def test_json_round_trip(tmp_path):
    for name in builtin_names():
        p = load_pattern(name)
        q = UnitPattern.from_json(p.to_json())
        assert q.to_dict() == p.to_dict()
        f = p.save(tmp_path / f"{name}.json")
        assert load_pattern(f).fingerprint == p.fingerprint


def test_unknown_name_suggests():
    with pytest.raises(PatternError, match=r"unknown pattern 'arow'.*Did you mean 'arrow'"):
        load_pattern("arow")


def _bad(**changes):
    d = load_pattern("arrow").to_dict()
    d.update(changes)
    return json.dumps(d)


@pytest.mark.parametrize(
    "text, message",
    [
        ("{", "not valid JSON"),
        ("[1, 2]", "must be a JSON object"),
        (_bad(grid=[4]), "grid must be two positive integers"),
        (_bad(grid=[0, 2]), "between 1 and"),
        (_bad(grid=[4.5, 2]), "must be an integer"),
        (_bad(lines=[]), "no stitching lines"),
        (_bad(lines="abc"), r"'lines' of 'arrow' must be a list of stitching lines.*got str 'abc'"),
        (_bad(lines={"a": 1}), r"must be a list of stitching lines.*got dict"),
        (_bad(lines=[[]]), "is empty"),
        (_bad(lines=[[[0, 0]]]), "single point"),
        (_bad(lines=[[[0, 0], [5, 1]]]), r"lies outside the 4×2 grid"),
        (_bad(lines=[[[0, 0], [1, 1]], [[1, 1], [2, 2]]]), "used by lines 0 and 1"),
        (_bad(lines=[[[0, 0], [1, 1]], [[4, 0], [3, 1]]]), "periodic copy"),
        (_bad(lines=[[[0, 0], [1, 1], [0, 0]]]), "twice in that line"),
        (_bad(lines=[[[0, "a"], [1, 1]]]), "must be an integer"),
        (_bad(symmetry=5), "symmetry must be one of"),
        (_bad(family="spiral"), "family must be one of"),
        (_bad(column_widths=[1, 1]), "column_widths must be a list of 4"),
        (_bad(column_widths=[1, 1, -1, 1]), "positive"),
        (_bad(version=7), "unsupported unit-pattern version"),
        (_bad(format="other"), "'format' must be"),
        (json.dumps({"grid": [1, 1]}), "missing key"),
        (_bad(description=3), "'description' must be a string"),
    ],
)
def test_bad_unit_pattern_json(text, message):
    with pytest.raises(PatternError, match=message):
        UnitPattern.from_json(text, source="bad.json")


def test_bad_file_paths(tmp_path):
    with pytest.raises(PatternError, match="does not exist"):
        load_pattern(str(tmp_path / "missing.json"))
    f = tmp_path / "bin.json"
    f.write_bytes(b"\xff\xfe\x00")
    with pytest.raises(PatternError, match="not UTF-8"):
        load_pattern(f)


def test_tile_counts_and_positions():
    p = load_pattern("arrow")
    t = p.tile(3, 2)
    assert isinstance(t, FinitePattern)
    assert t.vertices.shape == ((3 * 4 + 1) * (2 * 2 + 1), 2)
    assert t.n_lines == 3 * 2 * 2
    assert len(t.faces) == 12 * 4
    # every tiled line is a translate of a unit line
    line0 = t.vertices[t.lines[0]]
    last = t.vertices[t.lines[-2]]
    np.testing.assert_allclose(last - line0, [[8, 2]] * 3)


def test_tile_rejects_bad_counts():
    with pytest.raises(PatternError, match="tiles"):
        load_pattern("arrow").tile(0, 3)


def test_non_uniform_cells_place_points():
    p = load_pattern("braid").with_lines(load_pattern("braid").lines, column_widths=(1.0, 2.0, 1.0))
    assert p.period == (4.0, 2.0)
    np.testing.assert_allclose(p.position(2, 1), [3.0, 1.0])
    np.testing.assert_allclose(p.position(5, 3), [7.0, 3.0])


def test_patterns_are_frozen():
    p = load_pattern("arrow")
    with pytest.raises(AttributeError):
        p.name = "x"  # type: ignore[misc]
    with pytest.raises(ValueError):
        p.x_coords[0] = 3


def test_lines_that_are_no_list_are_named_on_the_command_line(tmp_path, capsys):
    """``"lines": "abc"`` is told what ``lines`` must be, in one line (not that the pattern has no lines)."""
    from smocknb.cli import main

    f = tmp_path / "bad.json"
    f.write_text(json.dumps({"format": "smocknb-unit-pattern", "version": 1, "name": "bad", "grid": [2, 2],
                             "lines": "abc"}), encoding="utf-8")
    assert main(["pattern", str(f)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "must be a list of stitching lines" in err and "'abc'" in err and "no stitching lines" not in err


def test_finite_pattern_lines_as_a_string_are_refused():
    with pytest.raises(PatternError, match=r"must be a sequence of stitching lines.*got str"):
        FinitePattern(name="bad", vertices=[[0, 0], [1, 0], [1, 1], [0, 1]], faces=[[0, 1, 2, 3]], lines="abc")
