import importlib
import sys

import numpy as np
import pytest

import smocknb

pytest.importorskip("ipywidgets")
pytest.importorskip("pythreejs")

from smocknb.notebook import PipelinePanel, SceneView, doctor, param_widget, pipeline_scene, stage_controls
from smocknb.stages.base import Param


def test_missing_extra_says_which_pip_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "pythreejs", None)
    for mod in [m for m in sys.modules if m.startswith("smocknb.notebook")]:
        monkeypatch.delitem(sys.modules, mod)
    with pytest.raises(ImportError, match=r"pip install 'smocknb\[notebook\]'"):
        importlib.import_module("smocknb.notebook")


def test_widgets_follow_parameter_metadata():
    w = param_widget(Param("x", 0.5, "doc", "float", 0.0, 1.0), 0.5, "s")
    assert (w.min, w.max, w.value, w.tooltip) == (0.0, 1.0, 0.5, "doc")
    w = param_widget(Param("c", "a", "d", "choice", choices=("a", "b")), "a", "s")
    assert list(w.options) == ["a", "b"]
    w = param_widget(Param("n", 300, "d", "int", 4, 200000), 300, "s")
    assert (w.min, w.max) == (4, 200000)


def test_controls_set_pipeline_parameters():
    pipe = smocknb.Pipeline(pattern="arrow")
    ctl = stage_controls(pipe, "closing")
    ctl["eta"].value = 0.25
    assert pipe.get_params()["closing__eta"] == 0.25


@pytest.fixture(scope="module")
def panel():
    pipe = smocknb.Pipeline(mesh="builtin:saddle", pattern="braid", field__lines=50, preview__subdivisions=0)
    return PipelinePanel(pipe)


def test_panel_run_buttons_and_status(panel):
    pipe = panel.pipe
    assert not panel.run_buttons["closing"].disabled
    assert panel.run_buttons["field"].disabled  # its input (closing) is not ready
    panel.run_buttons["closing"].click()
    assert pipe.status()["closing"] == "ready" and not panel.run_buttons["field"].disabled
    panel.run_all()
    assert set(pipe.status().values()) == {"ready"}
    assert "ready" in panel.status.value
    assert {"closing", "3D", "pattern", "energy"} <= set(panel.views.titles)
    panel.controls["optimize"]["w_pleat"].value = 50.0
    st = pipe.status()
    assert st["optimize"] == "stale" and st["preview"] == "stale" and st["cut"] == "ready"
    assert "stale" in panel.status.value


def test_panel_eta_slider_updates_live(panel):
    panel.run("closing")
    panel.eta.value = 0.5
    a = panel.closing_view.value
    panel.eta.value = 0.9
    assert a != panel.closing_view.value and "<svg" in a


def test_panel_stop_is_honoured(panel):
    panel.pipe.set_params(optimize__w_pleat=77.0)
    steps = panel._optimize_steps()
    next(steps)
    panel._on_stop(None)
    with pytest.raises(StopIteration):
        next(steps)
    r = panel.pipe.optimize
    assert r.stopped and not r.converged and r.iterations == 1
    assert panel.stop_button.disabled and panel.running is None


def test_panel_errors_are_messages(panel):
    panel.pattern.value = "flower"
    panel.run("closing")
    panel.run("field")
    assert "ill-constrained" in panel.message.value and "Traceback" not in panel.message.value
    panel.pattern.value = "braid"


def test_panel_saves_files(panel, tmp_path):
    panel.run_all()
    panel.save_dir.value = str(tmp_path / "out")
    panel.save_button.click()
    assert (tmp_path / "out" / "pattern.json").is_file() and "saved" in panel.message.value


def test_scene_buffers_and_updates():
    view = SceneView()
    V = np.random.default_rng(0).random((10, 3))
    F = np.array([[0, 1, 2], [2, 3, 4]])
    mesh = view.add_mesh("m", V, F)
    pos = mesh.geometry.attributes["position"]
    assert pos.array.dtype == np.float32 and "normal" in mesh.geometry.attributes
    np.testing.assert_allclose(view.controls.target, (V.min(0) + V.max(0)) / 2, atol=1e-6)  # camera aimed
    view.update_positions("m", V + 1.0, F)
    np.testing.assert_allclose(mesh.geometry.attributes["position"].array, (V + 1.0).astype(np.float32))
    view._boxes["m"].value = False
    assert mesh.visible is False


def test_pipeline_scene_layers():
    pipe = smocknb.Pipeline(mesh="builtin:saddle", pattern="arrow", field__lines=40, preview__subdivisions=0)
    pipe.run(until="preview")
    view = pipeline_scene(pipe)
    assert {"target", "field u", "field v", "closed Tangram", "preview"} <= set(view.layers)
    assert view.layers["preview"].visible and not view.layers["target"].visible


def test_doctor_reports_versions():
    info = doctor(as_dict=True)
    assert info["ipywidgets"].startswith("8.") and info["pythreejs"] == "2.4.2"
    assert isinstance(info["problems"], list)


def test_doctor_names_a_missing_cholesky(monkeypatch):
    import importlib

    doctor_module = importlib.import_module("smocknb.notebook.doctor")
    real = doctor_module._version
    monkeypatch.setattr(doctor_module, "_version", lambda name: "not installed" if name == "cholespy" else real(name))
    info = doctor(as_dict=True)
    assert info["cholespy"] == "not installed"
    assert any("cholespy is missing" in p and "SuperLU" in p for p in info["problems"])


def test_pattern_designer_builds_saves_and_loads(tmp_path):
    from smocknb import load_pattern
    from smocknb.notebook import PatternDesigner

    d = PatternDesigner(grid=(4, 2))
    assert "not a pattern yet" in d.verdict.value
    for p in [(0, 2), (1, 1), (2, 2)]:
        d.button(*p).click()
    d.new_line.click()
    for p in [(2, 1), (3, 0), (4, 1)]:
        d.button(*p).click()
    assert "well-constrained" in d.verdict.value and "<svg" in d.tangram_view.value
    before = d.tangram_view.value
    d.eta.value = 0.6
    assert d.tangram_view.value != before  # the closing animation follows the slider
    d.name.value = "arrow_again"
    out = d.save(tmp_path / "a.json")
    assert load_pattern(out).lines == load_pattern("arrow").lines
    d.save(tmp_path / "a.usp")
    assert load_pattern(tmp_path / "a.usp").lines == load_pattern("arrow").lines
    # editing: a click on the current line's point removes it, on another line's point selects that line
    d.button(4, 1).click()
    assert d.lines[1] == [(2, 1), (3, 0)]
    d.button(1, 1).click()
    assert d.current == 0
    d.delete_line.click()
    assert len(d.lines) == 1
    # the verdict says why a pattern fails
    d.load_choice.value = "flower"
    d.load_button.click()
    assert "ill-constrained" in d.verdict.value and "no closed configuration" in d.verdict.value
    d.gx.value = 5
    assert len(d.grid_box.children) == 6 * 5


def test_pattern_designer_reports_bad_input(tmp_path):
    from smocknb.notebook import PatternDesigner

    d = PatternDesigner(grid=(2, 2))
    d.button(0, 0).click()
    assert "single point" in d.verdict.value
    with pytest.raises(smocknb.SmockError):
        d.save(tmp_path / "x.json")
    assert "error" in d.message.value
    d.path.value = str(tmp_path / "missing.json")
    d.load_button.click()
    assert "does not exist" in d.message.value


def test_pattern_designer_on_a_triangular_grid(tmp_path):
    from smocknb import load_pattern
    from smocknb.notebook import PatternDesigner

    d = PatternDesigner(grid=(2, 2))
    d.lattice.value = "triangular"
    assert d.grid_box.children[0].layout.grid_column is not None  # rows drawn sheared
    for p in [(2, 1), (0, 2), (1, 0)]:
        d.button(*p).click()
    assert "well-constrained" in d.verdict.value
    pat = d.pattern()
    assert pat.lattice == "triangular" and pat.lines == load_pattern("resch_3").lines
    assert load_pattern(d.save(tmp_path / "r3.json")).lattice == "triangular"
    with pytest.raises(smocknb.SmockError, match="square grids only"):
        d.save(tmp_path / "r3.usp")
    # a loaded pattern with moved points keeps them while its grid is kept
    d.load("resch_4")
    assert d.lattice.value == "square" and d.pattern().positions == load_pattern("resch_4").positions
    assert "well-constrained" in d.verdict.value
    d.gx.value = 4
    assert d.pattern().positions is None
