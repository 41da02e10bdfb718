from xml.etree import ElementTree

import pytest

from smocknb import builtin_names, close_tangram, load_pattern
from smocknb.svg import closing_svg, finite_pattern_svg, tangram_svg, unit_pattern_svg


def parse(text):
    return ElementTree.fromstring(f"<root>{text}</root>")


@pytest.mark.parametrize("name", builtin_names())
def test_drawings_are_valid_svg(name):
    p = load_pattern(name)
    r = close_tangram(p)
    root = parse(unit_pattern_svg(p) + finite_pattern_svg(p.tile(2, 2)) + tangram_svg(r.tangram) + closing_svg(r))
    svgs = root.findall(".//{http://www.w3.org/2000/svg}svg")
    assert len(svgs) == 5


def test_colours_of_underlay_and_pleat_faces():
    r = close_tangram(load_pattern("braid"))
    s = closing_svg(r, which="open")
    assert "#8fb8e8" in s and "#f2b8c6" in s  # blue underlay, pink pleat
    assert p_count(s, "<polyline") >= 2  # stitching lines drawn


def p_count(s, token):
    return s.count(token)


def test_notebook_reprs():
    p = load_pattern("arrow")
    assert p._repr_svg_().startswith("<svg")
    assert p.tile(2, 2)._repr_svg_().startswith("<svg")
