"""Bad, big and hostile input: output folders, limits, one-line errors, parameters, names."""

import json
import math
import warnings

import numpy as np
import pytest

from smocknb import limits
from smocknb.cli import main
from smocknb.errors import LimitError, MeshError, OutputError, ParameterError, PatternError, SmockError, clean_text
from smocknb.export import closed_obj_text, json_safe
from smocknb.mesh import builtin_mesh, clean_mesh, load_mesh, save_obj
from smocknb.outdir import MARKER, OutputFolder, atomic_write
from smocknb.pattern import UnitPattern
from smocknb.pipeline import Pipeline


def one_line_error(capsys, code, expected=2):
    err = capsys.readouterr().err
    assert code == expected, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    return lines[0]


# ---------------------------------------------------------------------- output folders


def _fill(folder, names):
    for n in names:
        (folder / n).write_text(n, encoding="utf-8")


def test_output_folder_replaces_a_previous_output_as_a_whole(tmp_path):
    out = tmp_path / "out"
    with OutputFolder(out) as tmp:
        _fill(tmp, ["report.json", "preview.obj", "preview.html"])
    assert (out / MARKER).is_file()
    with OutputFolder(out) as tmp:
        _fill(tmp, ["report.json"])
    assert sorted(p.name for p in out.iterdir()) == sorted([MARKER, "report.json"])  # no stale preview.*
    assert [p.name for p in tmp_path.iterdir()] == ["out"]  # no temporary folders left


def test_output_folder_refuses_a_foreign_folder_unless_forced(tmp_path):
    out = tmp_path / "mine"
    out.mkdir()
    _fill(out, ["thesis.tex", "report.json"])
    with pytest.raises(OutputError, match="--force"):
        OutputFolder(out)
    with OutputFolder(out, force=True) as tmp:
        _fill(tmp, ["pattern.json"])
    names = {p.name for p in out.iterdir()}
    assert "thesis.tex" in names and "pattern.json" in names
    assert "report.json" not in names  # an earlier smocknb file does not stay beside the new ones
    assert (out / "thesis.tex").read_text(encoding="utf-8") == "thesis.tex"


def test_output_folder_never_holds_the_input(tmp_path):
    out = tmp_path / "out"
    with OutputFolder(out) as tmp:
        _fill(tmp, ["closed.obj"])
    mesh = out / "closed.obj"
    with pytest.raises(OutputError, match="inside the output folder"):
        OutputFolder(out, inputs=[mesh], force=True)
    assert mesh.read_text(encoding="utf-8") == "closed.obj"


def test_output_folder_is_untouched_by_a_failed_or_interrupted_run(tmp_path):
    out = tmp_path / "out"
    with OutputFolder(out) as tmp:
        _fill(tmp, ["report.json"])
    for exc in (RuntimeError, KeyboardInterrupt):
        with pytest.raises(exc), OutputFolder(out) as tmp:
            _fill(tmp, ["pattern.json"])
            raise exc()
        assert sorted(p.name for p in out.iterdir()) == sorted([MARKER, "report.json"])
        assert [p.name for p in tmp_path.iterdir()] == ["out"]


@pytest.mark.parametrize("bad", ["", "   "])
def test_empty_output_names_are_refused(bad, tmp_path):
    with pytest.raises(OutputError, match="empty"):
        OutputFolder(bad)


def test_output_folder_that_is_a_file(tmp_path):
    f = tmp_path / "x"
    f.write_text("keep", encoding="utf-8")
    with pytest.raises(OutputError, match="existing file"):
        OutputFolder(f)


def test_atomic_write_leaves_no_temporary_file(tmp_path):
    f = atomic_write(tmp_path / "a.txt", "one")
    atomic_write(f, b"two")
    assert f.read_bytes() == b"two" and [p.name for p in tmp_path.iterdir()] == ["a.txt"]


def test_cli_out_empty_and_input_inside_out(capsys, tmp_path):
    line = one_line_error(capsys, main(["design", "--out", ""]))
    assert "empty" in line
    out = tmp_path / "out"
    out.mkdir()
    mesh = out / "closed.obj"
    save_obj(mesh, builtin_mesh("saddle", 6).V, builtin_mesh("saddle", 6).F)
    before = mesh.read_bytes()
    line = one_line_error(capsys, main(["design", str(mesh), "--out", str(out), "--lines", "20"]))
    assert "inside the output folder" in line
    assert mesh.read_bytes() == before


def test_cli_refuses_a_foreign_non_empty_folder(capsys, tmp_path):
    (tmp_path / "notes.txt").write_text("mine", encoding="utf-8")
    line = one_line_error(capsys, main(["preview-pattern", "arrow", "--tiles", "2x2", "--out", str(tmp_path)]))
    assert "--force" in line


def test_cli_reuses_an_output_folder_and_clears_the_old_files(capsys, tmp_path):
    out = tmp_path / "prev"
    assert main(["preview-pattern", "arrow", "--tiles", "2x2", "--subdivisions", "0", "--out", str(out)]) == 0
    (out / "preview.glb").unlink()  # as if an older version had written fewer files
    (out / "stale.json").write_text("{}", encoding="utf-8")  # a marker folder is replaced as a whole
    assert main(["preview-pattern", "box", "--tiles", "2x2", "--subdivisions", "0", "--out", str(out)]) == 0
    names = {p.name for p in out.iterdir()}
    assert "stale.json" not in names and {"preview.glb", "report.json", MARKER} <= names
    assert json.loads((out / "report.json").read_text(encoding="utf-8"))["pattern"] == "box"
    assert str(out) in capsys.readouterr().out


def test_cli_ctrl_c_writes_nothing(capsys, tmp_path, monkeypatch):
    import smocknb.export as export

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(export, "write_preview", interrupted)
    out = tmp_path / "o"
    code = main(["preview-pattern", "arrow", "--tiles", "2x2", "--subdivisions", "0", "--out", str(out)])
    assert "interrupted" in one_line_error(capsys, code, 130)
    assert list(tmp_path.iterdir()) == []


def test_cli_ctrl_c_during_imports(capsys, monkeypatch):
    """Ctrl-C while a command loads its modules (numpy, scipy and the stages are imported on first use)."""
    import importlib.abc
    import sys

    class Interrupting(importlib.abc.MetaPathFinder):
        def find_spec(self, name, path=None, target=None):
            if name == "smocknb.stages.closing":  # the pattern command's solver (numpy, scipy)
                raise KeyboardInterrupt
            return None

    monkeypatch.delitem(sys.modules, "smocknb.stages.closing", raising=False)
    monkeypatch.setattr(sys, "meta_path", [Interrupting(), *sys.meta_path])
    assert "interrupted" in one_line_error(capsys, main(["pattern", "arrow"]), 130)


@pytest.mark.parametrize("k", range(4))
def test_cli_tiled_mutated_star(tmp_path, capsys, k):
    """`pattern FILE --tiles 2x2` with a STAR whose k-th line point is moved by one grid step (this crashed
    with 'negative axis 1 index' in the closing): a verdict or one line, never a traceback."""
    from smocknb.pattern import load_pattern

    star = load_pattern("star")
    lines = [[tuple(p) for p in ln] for ln in star.lines]
    flat = [(i, j) for i, ln in enumerate(lines) for j in range(len(ln))]
    i, j = flat[k % len(flat)]
    x, y = lines[i][j]
    lines[i][j] = ((x + 1) % star.X, y)
    f = tmp_path / "star.json"
    f.write_text(UnitPattern(name="star_mut", grid=(star.X, star.Y), lines=tuple(tuple(ln) for ln in lines))
                 .to_json(), encoding="utf-8")
    code = main(["pattern", str(f), "--tiles", "2x2", "--json"])
    out = capsys.readouterr()
    assert code in (0, 2) and "Traceback" not in out.err
    if code == 0:
        assert "well_constrained" in json.loads(out.out)
    else:
        assert len(out.err.strip().splitlines()) == 1


# ---------------------------------------------------------------------- limits, each checked before work


def test_cli_max_outer(capsys, tmp_path, monkeypatch):
    line = one_line_error(capsys, main(["design", "--max-outer", "0", "--out", str(tmp_path / "o")]))
    assert "--max-outer" in line and not (tmp_path / "o").exists()
    seen: dict = {}
    import smocknb.pipeline as pipeline_module

    def fake_check(self, until):  # record the parameters the option sets, then stop before any work
        seen.update(dict(self.params("optimize").items()))
        raise ParameterError("stopped by the test")

    monkeypatch.setattr(pipeline_module.Pipeline, "check", fake_check)
    assert main(["design", "--max-outer", "200", "--schedule", "authors", "--out", str(tmp_path / "o")]) == 2
    from smocknb.stages.base import Params
    from smocknb.stages.optimize import PARAMS, QUICK_DECAY, SCHEDULES, free_decay_of, quick_decay_of, schedule_of

    assert seen["schedule"] == "authors" and seen["max_outer"] == 200
    assert schedule_of(Params("optimize", PARAMS, seen)) == (SCHEDULES["authors"][0], 200, SCHEDULES["authors"][2])
    seen.clear()  # 'fast' stays 'fast' under another cap: its quick late decay and its faster free schedule
    assert main(["design", "--max-outer", "50", "--out", str(tmp_path / "o")]) == 2
    params = Params("optimize", PARAMS, seen)
    assert seen["schedule"] == "fast" and schedule_of(params)[1] == 50
    assert quick_decay_of(params) == QUICK_DECAY["fast"] and free_decay_of(params) is not None


@pytest.mark.parametrize("argv, name", [
    (["design", "--lines", "100000"], "MAX_LINES"),
    (["design", "--subdivisions", "7"], "MAX_SUBDIVISIONS"),
    (["design", "--size", "100000"], "MAX_SIZE_MM"),
    (["preview-pattern", "arrow", "--tiles", "60x60"], "MAX_TILES"),
    (["preview-pattern", "arrow", "--tiles", "50x50", "--subdivisions", "4"], "MAX_PREVIEW_FACES"),
    (["preview-pattern", "arrow", "--subdivisions", "5"], "MAX_SUBDIVISIONS"),
    (["pattern", "arrow", "--tiles", "100x100"], "MAX_TILES"),
])
def test_cli_limits(capsys, tmp_path, argv, name):
    line = one_line_error(capsys, main([*argv, *(["--out", str(tmp_path / "o")] if argv[0] != "pattern" else [])]))
    assert name in line
    assert not (tmp_path / "o").exists()


def test_face_limit(tmp_path, capsys, monkeypatch):
    m = builtin_mesh("saddle", 10)
    f = save_obj(tmp_path / "big.obj", m.V, m.F)
    monkeypatch.setattr(limits, "MAX_FACES", 50)
    with pytest.raises(LimitError, match="MAX_FACES"):
        load_mesh(f)
    with pytest.raises(LimitError, match="MAX_FACES"):
        Pipeline(mesh=str(f)).target()
    line = one_line_error(capsys, main(["design", str(f), "--out", str(tmp_path / "o")]))
    assert "MAX_FACES" in line and "simplify" in line
    assert len(load_mesh(f, max_faces=1000).F) == len(m.F)


def test_pattern_grid_and_line_limits(tmp_path, capsys):
    big = UnitPattern(name="big", grid=(128, 128), lines=(((0, 0), (1, 1)),))
    with pytest.raises(LimitError, match="MAX_PATTERN_CELLS"):
        Pipeline(pattern=big).run()
    long = UnitPattern(name="long", grid=(100, 2), lines=(tuple((x, 0) for x in range(100)),))
    with pytest.raises(LimitError, match="MAX_LINE_POINTS"):
        Pipeline(pattern=long).run()
    f = tmp_path / "big.json"
    f.write_text(big.to_json(), encoding="utf-8")
    assert "MAX_PATTERN_CELLS" in one_line_error(capsys, main(["pattern", str(f)]))


def test_tangram_face_and_page_limits(monkeypatch):
    from smocknb.pattern import load_pattern
    from smocknb.printing import tiled_pdf

    monkeypatch.setattr(limits, "MAX_TANGRAM_FACES", 10)
    with pytest.raises(LimitError, match="MAX_TANGRAM_FACES"):
        limits.check_pattern(load_pattern("arrow").tile(4, 4))
    data = {"fabric": {"vertices": [[0, 0], [1e5, 1e5]], "stitching_lines": [[0, 1]], "underlay_edges": [[0, 1]],
                       "seams": []}}
    with pytest.raises(LimitError, match="MAX_PAGES"):
        tiled_pdf(data)


def test_pipeline_limits_before_work():
    with pytest.raises(LimitError, match="MAX_LINES"):
        Pipeline(mesh="builtin:saddle", field__lines=100000)
    with pytest.raises(LimitError, match="MAX_SUBDIVISIONS"):
        Pipeline(preview__subdivisions=7)
    pipe = Pipeline(mesh="builtin:saddle", field__lines=20000, preview__subdivisions=4)
    with pytest.raises(LimitError, match="MAX_PREVIEW_FACES"):
        pipe.check("preview")


# ---------------------------------------------------------------------- one line, never a traceback


@pytest.mark.parametrize("text, suffix", [
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 99999999999999999999999\n", ".obj"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 -99999999999999999999999\n", ".obj"),
    ("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 99999999999999999999999\n", ".off"),
    ("OFF\n99999999999999999999999 1 0\n0 0 0\n", ".off"),
    ("v 0 0 1e308\nv 1 0 -1e308\nv 0 1 0\nf 1 2 3\n", ".obj"),
    ("v 0 0 " + "9" * 5000 + "\nf 1 1 1\n", ".obj"),
])
def test_mesh_loaders_huge_numbers(tmp_path, capsys, text, suffix):
    f = tmp_path / f"m{suffix}"
    f.write_text(text, encoding="utf-8")
    with pytest.raises(MeshError):
        load_mesh(f)
    assert one_line_error(capsys, main(["design", str(f), "--out", str(tmp_path / "o")])).startswith("smocknb: error")


@pytest.mark.parametrize("text, suffix", [
    ('{"name": "a", "grid": [2, 2], "lines": [[[0, 0], [1, ' + "9" * 5000 + "]]]}", ".json"),
    ('{"name": "a", "grid": [2, 2], "lines": [[[0, 0], [1, 100000000000000000000]]]}', ".json"),
    ('{"name": "a", "grid": [2, 1e20], "lines": [[[0, 0], [1, 1]]]}', ".json"),
    ('{"name": "a", "grid": [2, 2], "lines": [[[0, 0], [1, 1]]], "column_widths": [1e308, 1e308]}', ".json"),
    ("gridX 2\ngridY 2\nsp 0 1e300 0\nsp 0 1 1\n", ".usp"),
    ("gridX 2\ngridY 2\nsl 0 99999999999999999999999\n", ".usp"),
    ("gridX 99999999999999999999999\ngridY 2\nsl 0 1\n", ".usp"),
    ("v 0 0 0\nv 1e300 0 0\nv 0 1 0\nf 1 2 3\nl 1 2\n", ".obj"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 99999999999999999999999\nl 1 2\n", ".obj"),
])
def test_pattern_loaders_huge_numbers(tmp_path, capsys, text, suffix):
    f = tmp_path / f"p{suffix}"
    f.write_text(text, encoding="utf-8")
    assert one_line_error(capsys, main(["pattern", str(f)])).startswith("smocknb: error")


@pytest.mark.parametrize("factor", [1e-90, 1e13, 1e80])
def test_extreme_units_give_the_same_design(factor):
    saddle = builtin_mesh("saddle", 12)
    rng = np.random.default_rng(7)  # no symmetry: ties would be broken by rounding noise
    V = saddle.V + 0.02 * rng.standard_normal(saddle.V.shape) + [0.3, -0.2, 0.1]
    base = clean_mesh(V * [1.0, 0.8, 1.1], saddle.F)
    lo, hi = base.V.min(axis=0), base.V.max(axis=0)
    unit = clean_mesh((base.V - (lo + hi) / 2) / float((hi - lo).max()), base.F)  # the same surface, extent 1
    ref = Pipeline(mesh=unit, field__lines=40).run("cut")
    m = clean_mesh(base.V * factor, base.F, name="scaled")
    pipe = Pipeline(mesh=m, field__lines=40).run("cut")
    # the same surface up to rounding; the field's iterations amplify 1e-16 differences (to 1e-6 .. 3e-2 in
    # its scale), so only closeness can be asked for here
    assert pipe.field.scale == pytest.approx(ref.field.scale, rel=0.05)
    assert abs(pipe.cut.n_lines - ref.cut.n_lines) <= 0.15 * ref.cut.n_lines
    assert np.allclose(pipe.target().to_world(pipe.target().V), m.V, rtol=1e-12, atol=0)


def test_extent_and_outlier_are_refused_with_the_reason():
    base = builtin_mesh("saddle", 12)
    with pytest.raises(MeshError, match="extent"):
        clean_mesh(base.V * 1e120, base.F)
    V = base.V.copy()
    V[5] = [1e8, 0, 0]
    with pytest.raises(MeshError, match="outlier"):
        clean_mesh(V, base.F)
    V[5] = [1e4, 0, 0]
    with pytest.raises(MeshError, match=r"at \[10000. 0. 0.\] is an outlier"):
        clean_mesh(V, base.F)
    with pytest.raises(MeshError, match="from the origin"):
        clean_mesh(base.V + 1e15, base.F)


def test_design_files_stay_in_the_mesh_frame(tmp_path):
    from smocknb.export import write_design

    base = builtin_mesh("saddle", 10)
    far = clean_mesh(base.V * 1e6 + [3e6, 0, 0], base.F, name="far")
    pipe = Pipeline(mesh=far, field__lines=30).run("optimize")
    assert pipe.target().unit != 1.0
    write_design(pipe, tmp_path / "o", 200.0)
    data = json.loads((tmp_path / "o" / "pattern.json").read_text(encoding="utf-8"))
    C = np.asarray(data["closed"]["vertices"])
    mm = 200.0 / float(np.ptp(far.V, axis=0).max())
    lo, hi = far.V.min(axis=0) * mm, far.V.max(axis=0) * mm
    assert np.all(C >= lo - 1.0) and np.all(C <= hi + 1.0)  # the closed points lie in the mesh's own box


def test_directory_as_mesh(tmp_path, capsys):
    assert "is a folder" in one_line_error(capsys, main(["design", str(tmp_path), "--out", str(tmp_path / "o")]))


@pytest.mark.parametrize("eta", ["0", "-0.5", "1.5", "nan", "inf"])
def test_eta_out_of_range(capsys, tmp_path, eta):
    assert "--eta" in one_line_error(capsys, main(["design", "--eta", eta, "--out", str(tmp_path / "o")]))


@pytest.mark.parametrize("cell", ["0", "-1", "nan", "inf"])
def test_cell_mm_is_validated(capsys, tmp_path, cell):
    line = one_line_error(capsys, main(["preview-pattern", "arrow", "--cell-mm", cell, "--out", str(tmp_path / "o")]))
    assert "--cell-mm" in line and not (tmp_path / "o").exists()


def test_last_resort_handler_and_debug(capsys, monkeypatch):
    import smocknb.cli as cli

    def boom(args):
        warnings.warn("overflow encountered", RuntimeWarning, stacklevel=1)
        raise IndexError("index 7 is out of bounds")

    monkeypatch.setattr(cli, "_cmd_patterns", boom)
    line = one_line_error(capsys, main(["patterns"]), 1)
    assert "internal error: IndexError" in line and "report" in line and "--debug" in line
    assert main(["patterns", "--debug"]) == 1
    assert "Traceback" in capsys.readouterr().err


def test_runtime_warnings_are_not_printed_before_the_error(capsys, monkeypatch):
    import smocknb.cli as cli

    def warn_then_fail(args):
        np.log(np.zeros(1))
        raise SmockError("a clear message.")

    monkeypatch.setattr(cli, "_cmd_patterns", warn_then_fail)
    assert one_line_error(capsys, main(["patterns"])) == "smocknb: error: a clear message."


# ---------------------------------------------------------------------- parameters and pipeline state


@pytest.mark.parametrize("value", [math.inf, math.nan, 10**400, -1, "300", None, [300], np.float64("nan")])
def test_bad_parameter_values(value):
    with pytest.raises(ParameterError):
        Pipeline(field__lines=value)


def test_numpy_numbers_are_accepted():
    pipe = Pipeline(field__lines=np.int64(300), open__eta=np.float32(0.5), closing__steps=np.int32(5))
    assert pipe.params("field").lines == 300 and isinstance(pipe.params("field").lines, int)


@pytest.mark.parametrize("until", [None, 3, "fieldd"])
def test_run_until_must_be_a_stage(until):
    with pytest.raises(ParameterError):
        Pipeline().run(until=until)


def test_set_params_is_all_or_nothing():
    pipe = Pipeline(mesh="builtin:saddle", pattern="arrow", field__lines=120)
    with pytest.raises(ParameterError):
        pipe.set_params(mesh="builtin:bump", pattern="box", field__lines=-1)
    assert pipe.mesh == "builtin:saddle" and pipe.pattern.name == "arrow" and pipe.params("field").lines == 120
    with pytest.raises(PatternError):
        pipe.set_params(field__lines=200, pattern="no-such-pattern")
    assert pipe.params("field").lines == 120


def test_stopped_optimize_is_marked_and_rerun():
    pipe = Pipeline(mesh=builtin_mesh("saddle", 10), field__lines=40)
    it = pipe.iterate_optimize()
    next(it)
    it.close()  # the Stop button
    assert pipe.status()["optimize"] == "stopped" and pipe.optimize.stopped
    pipe.run(until="optimize")
    assert pipe.status()["optimize"] == "ready" and not pipe.optimize.stopped


def test_stopped_optimize_resumes_from_its_iterate():
    """Stop, then run again: the optimize goes on at the next outer iteration from the stopped fabric (warm
    start), keeps the history it had, and the preview is never built on the stopped result."""
    pipe = Pipeline(mesh=builtin_mesh("saddle", 10), field__lines=40)
    it = pipe.iterate_optimize()
    snaps = [next(it), next(it)]
    it.close()  # the Stop button
    stopped = pipe.optimize
    assert stopped.stopped and stopped.iterations == 2 and pipe.status()["preview"] == "missing"
    # again through the generator: the first new snapshot is outer iteration 2, started from the stopped Y
    it = pipe.iterate_optimize()
    third = next(it)
    it.close()
    assert third.iteration == 2 and pipe.optimize.stopped and pipe.optimize.iterations == 3
    assert third.E_shape <= snaps[-1].E_shape * (1 + 1e-9)
    # and through run(): it continues at iteration 3 and finishes
    seen: list[int] = []
    pipe.run(until="optimize", progress=lambda stage, k, value: seen.append(k) if stage == "optimize" else None)
    res = pipe.optimize
    assert seen and seen[0] == 3 and not res.stopped and pipe.status()["optimize"] == "ready"
    assert [h.E_shape for h in res.history[:3]] == [s.E_shape for s in (*snaps, third)]
    assert res.iterations == 3 + len(seen)


def test_interrupted_run_keeps_a_stopped_optimize_and_resumes():
    """Ctrl-C during ``run()`` (here: a progress callback raising KeyboardInterrupt) keeps the optimize so far
    as stopped; the next run goes on from it."""
    pipe = Pipeline(mesh=builtin_mesh("saddle", 10), field__lines=40)

    def stop_at_second(stage, k, value):
        if stage == "optimize" and k == 1:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        pipe.run(until="preview", progress=stop_at_second)
    assert pipe.status()["optimize"] == "stopped" and pipe.optimize.iterations == 2
    assert pipe.status()["preview"] == "missing"
    seen: list[int] = []
    pipe.run(until="optimize", progress=lambda stage, k, value: seen.append(k) if stage == "optimize" else None)
    assert seen[0] == 2 and pipe.status()["optimize"] == "ready"


def test_topology_is_checked_before_closing(monkeypatch):
    import trimesh

    import smocknb.stages.closing as closing

    s = trimesh.creation.icosphere(subdivisions=1)  # closed, genus 0: no translational pattern can cover it
    closed = clean_mesh(s.vertices, s.faces, name="ball")
    called = []
    monkeypatch.setattr(closing, "close_tangram", lambda *a, **k: called.append(1))
    with pytest.raises(MeshError, match="genus 0"):
        Pipeline(mesh=closed).run(until="field")
    assert not called


def test_report_json_is_always_valid():
    d = json_safe({"a": math.nan, "b": [np.float64("inf"), np.int64(3), np.bool_(True)], "c": np.arange(2)})
    assert json.loads(json.dumps(d, allow_nan=False)) == {"a": None, "b": [None, 3, True], "c": [0, 1]}


# ---------------------------------------------------------------------- names in headers and on the terminal


def test_names_cannot_inject_records(tmp_path, capsys):
    evil = "x\nv 9 9 9\nf 1 2 3\nmtllib evil.mtl\r\x1b[31m"
    data = {"pattern": evil, "closed": {"vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0]], "faces": [[0, 1, 2]]}}
    text = closed_obj_text(data)
    assert sum(line.startswith("v ") for line in text.splitlines()) == 3
    assert "mtllib" not in [line.split()[0] for line in text.splitlines() if line.strip()]
    f = save_obj(tmp_path / "p.obj", np.eye(3), np.array([[0, 1, 2]]), header=evil)
    assert sum(line.startswith("f ") for line in f.read_text(encoding="utf-8").splitlines()) == 1
    assert "\x1b" not in clean_text(evil) and "\n" not in clean_text(evil)
    p = tmp_path / "pat.json"
    p.write_text(UnitPattern(name=evil, grid=(2, 2), lines=(((0, 0), (1, 1)),)).to_json(), encoding="utf-8")
    main(["pattern", str(p)])
    out = capsys.readouterr()
    assert "\x1b" not in out.out + out.err and "v 9 9 9\n" not in out.out + out.err


@pytest.mark.parametrize("V, F", [(np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64)),
                                  (np.eye(3), np.zeros((0, 3), dtype=np.int64))])
def test_empty_meshes_are_refused_in_one_line(V, F):
    with pytest.raises(MeshError, match=r"has no (vertices|faces)"):
        clean_mesh(V, F, name="empty")


def test_an_off_file_of_zero_vertices_is_refused(tmp_path):
    f = tmp_path / "empty.off"
    f.write_text("OFF\n0 0 0\n", encoding="utf-8")
    with pytest.raises(MeshError):
        load_mesh(f)
