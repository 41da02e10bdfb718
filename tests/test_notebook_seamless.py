"""The notebook views of a seamless (RESCH) pipeline: the panel runs it stage by stage, the 3D scene has its
singularities and seams as layers and the fabric view its pieces and labelled seam sides. No browser."""

from __future__ import annotations

import re
import warnings
from collections import Counter

import numpy as np
import pytest

pytest.importorskip("ipywidgets")
pytest.importorskip("pythreejs")

from test_seamless_design import surface

from smocknb.notebook import PipelinePanel, pipeline_scene
from smocknb.notebook.seamless_views import index_colour, seamless_fabric_svg, seamless_layers
from smocknb.pipeline import Pipeline


@pytest.fixture(scope="module")
def panel():
    """The Pringle with one singularity (two fabric pieces), run through the panel's Run buttons."""
    mesh, kw = surface("pringle")
    pipe = Pipeline(mesh=mesh, pattern="resch_3", field__lines=100, **kw)
    pan = PipelinePanel(pipe)
    seen = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        for stage in ("closing", "field", "cut", "open", "optimize", "preview"):
            assert not pan.run_buttons[stage].disabled, stage
            pan.run(stage)
            assert pipe.status()[stage] == "ready", (stage, pan.message.value)
            assert pan.message.value == "", pan.message.value
            seen[stage] = (set(pan.scene.layers) if hasattr(pan, "scene") else set(), tuple(pan.views.titles))
    pan.seen = seen
    return pan


def _n_points(view, prefix):
    return sum(len(obj.geometry.attributes["position"].array) for name, obj in view.layers.items()
               if name.startswith(prefix))


def test_panel_runs_the_seamless_pipeline_stage_by_stage(panel):
    layers, titles = panel.seen["field"]
    assert "Y^c" in layers and "3D" in titles  # the field stage already has its scene
    field = panel.pipe.field
    assert _n_points(_scene_after_field(panel.pipe), "singularities") == len(field.singularities) > 0
    layers, titles = panel.seen["cut"]
    assert {"closed Tangram", "seams"} <= layers and "fabric pieces" in titles
    assert panel.pipe.optimize.E_shape < 1e-4
    assert "pattern" in panel.seen["optimize"][1]
    assert {"preview", "seams"} <= panel.seen["preview"][0]


def _scene_after_field(pipe):
    """The scene the field stage alone shows (cut and later marked as not ready)."""
    real = pipe.status

    class _P:
        def __getattr__(self, name):
            return getattr(pipe, name)

        def status(self):
            st = real()
            return {k: (v if k in ("closing", "field") else "missing") for k, v in st.items()}

    return pipeline_scene(_P())


def test_scene_has_singularities_seams_and_counts(panel):
    pipe = panel.pipe
    cut = pipe.cut
    view = pipeline_scene(pipe)
    cones = cut.design.cut.cones
    assert len(cones) >= 1
    # one layer per index, each coloured by it, together every cone at its closed point
    want = Counter(tuple(c.index) for c in cones)
    for (p, q), n in want.items():
        obj = view.layers[f"singularities {p:+d}/{q}"]
        assert len(obj.geometry.attributes["position"].array) == n
        assert obj.material.color == index_colour(p, q)
    assert _n_points(view, "singularities") == len(cones)
    d = seamless_layers(pipe)
    Z = np.asarray(pipe.optimize.Y_closed if getattr(pipe.optimize, "Y_closed", None) is not None
                   else cut.Y_closed)
    gap = np.linalg.norm(d.cone_position[:, None, :] - Z[None, :, :], axis=2).min(axis=1)
    assert gap.max() < 1e-9  # the cones sit at closed points
    # the seams: one segment per seam pair, coloured per chain; both sides of a pair close to one curve
    seams = view.layers["seams"]
    assert len(seams.geometry.attributes["position"].array) == 2 * len(cut.seams)
    assert len(seams.geometry.attributes["color"].array) == 2 * len(cut.seams)
    vl = cut.tangram.vertex_line
    pairs = np.asarray(cut.seams)
    Zc = np.asarray(cut.Y_closed)
    assert np.allclose(Zc[vl[pairs[:, 0]]], Zc[vl[pairs[:, 1]]])
    assert (d.seam_chain >= 0).all()
    assert len(set(d.seam_chain.tolist())) == len(cut.seam_data.chains)
    # check boxes for the new layers, as for the others
    names = {b.description for b in view.picker.children}
    assert {"seams", *(f"singularities {p:+d}/{q}" for p, q in want)} <= names


def test_fabric_view_colours_pieces_and_labels_both_sides_of_every_seam(panel):
    pipe = panel.pipe
    cut = pipe.cut
    svg = seamless_fabric_svg(pipe)
    assert cut.n_pieces == 2  # the Pringle's negative cone splits the fabric
    pieces = re.findall(r'<g class="smocknb-piece" data-piece="(\d+)">', svg)
    assert sorted(map(int, pieces)) == list(range(cut.n_pieces))
    sides = re.findall(r'<g class="smocknb-seam" data-seam="(\d+)" data-side="([ab])">', svg)
    n = len(cut.seam_data.chains)
    assert sorted(sides) == sorted((str(k), s) for k in range(1, n + 1) for s in "ab")
    for k in range(1, n + 1):
        assert f">S{k} a<" in svg and f">S{k} b<" in svg
    # both sides of a seam share one stroke colour, different seams differ, none is a piece's fill
    strokes = {}
    pattern = r'<g class="smocknb-seam" data-seam="(\d+)" data-side="[ab]">(.*?)</g>'
    for k, body in re.findall(pattern, svg):
        strokes.setdefault(k, set()).update(re.findall(r'stroke="(#[0-9a-f]{6})"', body))
    assert all(len(v) == 1 for v in strokes.values())
    seam_colours = set.union(*strokes.values())
    assert len(seam_colours) == n
    # each piece's faces are drawn in its own colour, different between pieces
    groups = re.findall(r'<g class="smocknb-piece" data-piece="\d+">(.*?)</g>', svg)
    fills = [set(re.findall(r'fill="(#[0-9a-f]{6})"', g)) for g in groups]
    assert all(len(f) == 1 for f in fills) and len(set.union(*fills)) == cut.n_pieces
    assert not seam_colours & set.union(*fills)
    # the 3D scene draws every seam chain in the colour of its labels in the fabric view
    d = seamless_layers(pipe)
    rgb = np.asarray(pipeline_scene(pipe).layers["seams"].geometry.attributes["color"].array)[0::2]
    for k, (col,) in strokes.items():
        want = np.array([int(col[i:i + 2], 16) / 255 for i in (1, 3, 5)])
        assert np.allclose(rgb[d.seam_chain == int(k) - 1], want, atol=1e-6)
    n_faces = sum(g.count("<polygon") for g in groups)
    assert n_faces == len(cut.tangram.underlay_triangles) + len(cut.tangram.pleat_faces)


def test_index_colours_tell_signs_and_sizes_apart():
    assert index_colour(1, 3) != index_colour(-1, 3)
    assert index_colour(1, 6) != index_colour(1, 3)
    assert index_colour(1, 4) == index_colour(1, 3)  # ≈ the same size of cone
