import json
import subprocess
import sys
from xml.etree import ElementTree

import pytest

from smocknb.cli import main
from smocknb.interop import usp_text
from smocknb.pattern import load_pattern


def run(capsys, *args):
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


def test_patterns_lists_builtins(capsys):
    code, out, _ = run(capsys, "patterns")
    assert code == 0 and "arrow" in out and "diamond" in out
    code, out, _ = run(capsys, "patterns", "--json")
    assert {d["name"] for d in json.loads(out)} >= {"arrow", "braid"}


def test_pattern_json_keys(capsys):
    code, out, _ = run(capsys, "pattern", "arrow", "--json")
    assert code == 0
    d = json.loads(out)
    for k in ("name", "lines", "underlay_vertices", "underlay_edges", "underlay_faces", "pleat_faces",
              "closed_periods", "area_ratio", "stitch_residual", "rigid_residual", "well_constrained", "flexes"):
        assert k in d
    assert d["well_constrained"] is True and d["lines"] == 2 and len(d["closed_periods"]) == 2


def test_pattern_tiles_and_svg(capsys, tmp_path):
    svg = tmp_path / "t.svg"
    code, out, _ = run(capsys, "pattern", "braid", "--tiles", "3x2", "--json", "--svg", str(svg))
    d = json.loads(out)
    assert code == 0 and d["lines"] == 12 and d["kind"] == "finite pattern"
    ElementTree.fromstring(f"<root>{svg.read_text()}</root>")


def test_pattern_from_files(capsys, tmp_path):
    p = load_pattern("braid")
    (tmp_path / "b.usp").write_text(usp_text(p))
    code, out, _ = run(capsys, "pattern", str(tmp_path / "b.usp"), "--json")
    assert code == 0 and json.loads(out)["well_constrained"]
    code, _, _ = run(capsys, "pattern", "braid", "--tiles", "2x2", "--save", str(tmp_path / "b.obj"))
    assert code == 0
    code, out, _ = run(capsys, "pattern", str(tmp_path / "b.obj"), "--json")
    d = json.loads(out)
    assert code == 0 and d["closed_periods"] is None and d["lines"] == 8


def _one_line_error(capsys, *args):
    code, _out, err = run(capsys, *args)
    assert code == 2
    assert err.startswith("smocknb: error:") and err.count("\n") == 1
    return err


def test_errors_are_one_line(capsys, tmp_path):
    assert "Did you mean 'arrow'" in _one_line_error(capsys, "pattern", "arow")
    assert "does not exist" in _one_line_error(capsys, "pattern", str(tmp_path / "nope.json"))
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    assert "not valid JSON" in _one_line_error(capsys, "pattern", str(bad))
    bad.write_text(json.dumps({"name": "x", "grid": [2, 2], "lines": [[[0, 0], [3, 3]]]}))
    assert "outside" in _one_line_error(capsys, "pattern", str(bad))
    bad.write_text(json.dumps({"name": "x", "grid": [2, 2], "lines": [[[0, 0], [1, 1]], [[1, 1], [0, 1]]]}))
    assert "used by lines 0 and 1" in _one_line_error(capsys, "pattern", str(bad))
    bad.write_text(json.dumps({"name": "x", "grid": [2, 2], "lines": [[]]}))
    assert "empty" in _one_line_error(capsys, "pattern", str(bad))
    assert "--tiles" in _one_line_error(capsys, "pattern", "arrow", "--tiles", "three")
    assert "--save" in _one_line_error(capsys, "pattern", "arrow", "--save", str(tmp_path / "x.txt"))


def test_ill_constrained_is_reported(capsys):
    code, out, err = run(capsys, "pattern", "flower")
    assert code == 0 and "well_constrained   False" in out and "ill-constrained" in err


@pytest.mark.parametrize("argv", [["-m", "smocknb", "patterns"], ["-m", "smocknb", "pattern", "arrow", "--json"]])
def test_module_entry_point(argv):
    r = subprocess.run([sys.executable, *argv], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stdout


def test_usage_error_exit_2():
    r = subprocess.run([sys.executable, "-m", "smocknb", "pattern"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "error" in r.stderr and "Traceback" not in r.stderr
