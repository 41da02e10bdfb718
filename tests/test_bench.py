"""Smoke tests of the benchmarks in ``bench/``: every figure the README quotes is printed by one of them, so
a bench that drifted from the library (a renamed function, a changed signature) must not go unnoticed.

- every bench: each name it imports exists (``import x`` / ``from x import y``, also inside functions);
- every bench that parses its arguments: ``--help`` exits 0 and prints its usage;
- every ``python bench/….py …`` command quoted in README.md and docs/ names a bench that exists and parses
  with that bench's own parser (its flags exist, its values have the right type and choices, the patterns
  and realistic surfaces it names exist);
- every bench is run in at least one mode, which must exit 0 and print its table: the quickest modes, a few
  CPU seconds each on a procedural or ``tests/data`` mesh, by default; the slower modes marked ``slow``; the
  modes that read the reference meshes of ``../shared/meshes/reference`` skipped when that folder is absent.

The parsing checks run in one child process (this file run as a script), each bench's code executed up to
its ``parse_args``; the runs of the quick modes each in their own process, as a user runs them.
"""

from __future__ import annotations

import argparse
import ast
import contextlib
import importlib
import io
import json
import os
import re
import runpy
import shlex
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "bench"
SHARED = ROOT.parent / "shared" / "meshes"
REFERENCE = SHARED / "reference"
# scratch folders of the smoke runs that write files: one per test process (concurrent runs do not share them)
SCRATCH = Path(tempfile.gettempdir()) / f"smocknb-bench-smoke-{os.getpid()}"
BENCHES = sorted(p.stem for p in BENCH.glob("*.py"))
# benches that read sys.argv themselves (no parser): `--help` would run them, so only their imports are checked
NO_PARSER = {"optimize_inner": "takes no arguments"}
# placeholders the README writes in place of a value, and a value of the right kind for each
PLACEHOLDERS = {"N": "300", "M": "builtin:saddle", "P": "arrow", "PATH": "/tmp", "SURFACE": "monkey_saddle",
                "PATTERN": "brick"}


def _source(name: str) -> str:
    return (BENCH / f"{name}.py").read_text(encoding="utf-8")


def _has_parser(name: str) -> bool:
    return "ArgumentParser(" in _source(name)


# ---------------------------------------------------------------------------------------------- the README


def _code_spans(text: str) -> list[tuple[int, str]]:
    """(line, code) of every fenced code line and every inline code span of a Markdown text (an inline span
    that wraps over lines joined into one)."""
    out = []
    for m in re.finditer(r"```[^\n]*\n(.*?)```", text, re.S):
        first = text[: m.start()].count("\n") + 2
        out += [(first + i, ln) for i, ln in enumerate(m.group(1).splitlines())]
    inline = re.sub(r"```.*?```", lambda m: "\n" * m.group(0).count("\n"), text, flags=re.S)
    for m in re.finditer(r"`([^`]+)`", inline):
        out.append((inline[: m.start()].count("\n") + 1, " ".join(m.group(1).split())))
    return out


def _bench_commands(code: str) -> list[tuple[str, list[str]]]:
    """(bench name, arguments) of every ``bench/NAME.py ARGS`` in one span of code; a quoted argument that holds
    a command itself (``side_by_side.py --a "python bench/…"``) is searched too."""
    try:
        toks = shlex.split(code)
    except ValueError:
        toks = code.split()
    out: list[tuple[str, list[str]]] = []
    is_bench = re.compile(r"(?:\S*/)?bench/(\w+)\.py")
    for i, t in enumerate(toks):
        if " " in t and "bench/" in t:
            out += _bench_commands(t)
            continue
        m = is_bench.fullmatch(t)
        if not m:
            continue
        args = []
        for u in toks[i + 1:]:
            if is_bench.fullmatch(u) or u in ("&&", ";", "|", "python") or u.endswith("/python"):
                break
            args.append(u)
        out.append((m.group(1), args))
    return out


def readme_commands() -> list[tuple[str, str, list[str]]]:
    """(where, bench, arguments) of every distinct bench command quoted in README.md and docs/."""
    seen, out = set(), []
    for f in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.py")), *sorted((ROOT / "docs").glob("*.md"))]:
        for line, code in _code_spans(f.read_text(encoding="utf-8")):
            for name, args in _bench_commands(code):
                if (name, tuple(args)) not in seen:
                    seen.add((name, tuple(args)))
                    out.append((f"{f.name}:{line}", name, args))
    return out


def _concrete(args: list[str], parser: argparse.ArgumentParser) -> list[str]:
    """The arguments with optional ``[--flag]`` brackets dropped and each placeholder (``N``, ``P``, ``PATH``)
    or elided value (``…``, ``P…``) replaced by a value of the kind its option takes (int, float, a choice)."""
    out: list[str] = []
    action = None
    positionals = iter(a for a in parser._actions if not a.option_strings)
    for a in args:
        a = a.strip("[]")
        if a.startswith("-"):
            action = parser._option_string_actions.get(a.split("=")[0])
            out.append(a)
            continue
        if re.fullmatch(r"[A-Z][A-Z_]*|\.\.\.|…|\S*…", a):
            act = action if action is not None and action.nargs != 0 else next(positionals, None)
            if act is None:
                continue
            if act.choices:
                a = str(next(iter(act.choices)))
            elif act.type in (int, float):
                a = "1"
            else:
                a = PLACEHOLDERS.get(a.rstrip("…"), "x")
        elif action is None or action.nargs == 0:
            next(positionals, None)
        out.append(a)
    if out and out[-1] == args[-1].strip("[]") and action is not None and action.nargs != 0 and \
            out[-1].startswith("-"):  # the span ends on a flag: its value is in the prose that follows
        out.append("1" if action.type in (int, float) else str(next(iter(action.choices or ["x"]))))
    return out


# ------------------------------------------------------------------------------- the child process's checks


class _Parsed(Exception):
    def __init__(self, parser: argparse.ArgumentParser):
        super().__init__()
        self.parser = parser


def bench_parser(name: str) -> argparse.ArgumentParser | str:
    """The parser of ``bench/NAME.py``: its code run as ``__main__`` up to its ``parse_args``, which then stops
    it; or what happened instead."""
    original = argparse.ArgumentParser.parse_args

    def stop(self, args=None, namespace=None):  # type: ignore[no-untyped-def]
        raise _Parsed(self)

    argparse.ArgumentParser.parse_args = stop  # type: ignore[method-assign,assignment]
    sys.argv = [str(BENCH / f"{name}.py")]
    try:
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
            runpy.run_path(str(BENCH / f"{name}.py"), run_name="__main__")
        return "ran to its end without parsing its arguments"
    except _Parsed as p:
        return p.parser
    except BaseException as e:  # reported to the test, which names the bench
        return f"{type(e).__name__}: {e}"
    finally:
        argparse.ArgumentParser.parse_args = original  # type: ignore[method-assign]


def parse_error(parser: argparse.ArgumentParser, args: list[str]) -> str:
    """What ``parser`` says of ``args`` ("" when it parses them). Required options are not asked for: the
    prose quotes a command to name some of its flags (``side_by_side.py --runs 3`` of …)."""
    for act in parser._actions:
        act.required = act.required and not act.option_strings
    err = io.StringIO()
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            ns = parser.parse_args(args)
    except SystemExit as e:
        lines = err.getvalue().strip().splitlines()
        return (lines[-1] if lines else f"exit {e.code}") if e.code else ""
    return _unknown_names(parser, ns)


def _unknown_names(parser: argparse.ArgumentParser, ns: argparse.Namespace) -> str:
    """The values of ``--pattern(s)`` that name no built-in pattern, and of ``--surfaces`` that name no
    realistic surface when the bench's default is every one of them (argparse takes any string for both)."""
    import smocknb
    from smocknb.surfaces import SURFACES

    def values(key: str) -> list[str]:
        v = getattr(ns, key, None)
        v = [] if v is None else [v] if isinstance(v, str) else list(v)
        return [x for s in v for x in str(s).split(",") if x]

    act = parser._option_string_actions.get("--surfaces")
    realistic = act is not None and isinstance(act.default, list) and set(SURFACES) <= set(act.default)
    bad = [x for x in values("patterns") + values("pattern") if x not in smocknb.builtin_names()
           and x != PLACEHOLDERS["P"] and not Path(x).suffix]
    bad += [x for x in values("surfaces") if realistic and x not in SURFACES and not x.startswith("builtin:")]
    return f"unknown names {bad}" if bad else ""


def _child() -> None:
    """Print, as JSON, each parsing bench's ``--help`` and each README command's parse."""
    sys.path[:0] = [str(BENCH), str(ROOT / "tests")]
    parsers = {name: bench_parser(name) for name in BENCHES if _has_parser(name)}
    helps = {}
    for name, parser in parsers.items():
        if isinstance(parser, str):
            helps[name] = {"code": parser, "out": ""}
            continue
        out = io.StringIO()
        code: object = None
        try:
            with contextlib.redirect_stdout(out):
                parser.parse_args(["--help"])
        except SystemExit as e:
            code = e.code
        helps[name] = {"code": code, "out": out.getvalue()}
    commands = []
    for where, name, args in readme_commands():
        row = {"where": where, "bench": name, "args": args}
        if not (BENCH / f"{name}.py").is_file():
            row["error"] = "no such bench"
        elif name not in parsers:
            known = set(re.findall(r'"(--[\w-]+)" (?:not )?in sys\.argv', _source(name)))
            bad = [a for a in args if a.strip("[]") not in known]
            row["error"] = f"arguments it does not read: {bad}" if bad else ""
        else:
            parser = parsers[name]
            row["error"] = parser if isinstance(parser, str) else parse_error(parser, _concrete(args, parser))
        commands.append(row)
    print(json.dumps({"help": helps, "commands": commands}))


@pytest.fixture(scope="module")
def parsed() -> dict:
    r = subprocess.run([sys.executable, __file__, "--child"], capture_output=True, text=True, timeout=600,
                       cwd=ROOT, env={**os.environ, "OPENBLAS_NUM_THREADS": "1"})
    assert r.returncode == 0, r.stderr[-3000:]
    return json.loads(r.stdout.strip().splitlines()[-1])


# ---------------------------------------------------------------------------------------------------- tests


def _imports(tree: ast.AST) -> list[tuple[str, str | None, int]]:
    """(module, name or None, line) of every import outside a ``try`` that catches ImportError."""
    guarded: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Try) and any(
                h.type is None or "ImportError" in ast.unparse(h.type) or "Exception" in ast.unparse(h.type)
                for h in node.handlers):
            guarded |= {id(n) for stmt in node.body for n in ast.walk(stmt)}
    out: list[tuple[str, str | None, int]] = []
    for node in ast.walk(tree):
        if id(node) in guarded:
            continue
        if isinstance(node, ast.Import):
            out += [(a.name, None, node.lineno) for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module != "__future__":
            assert node.module is not None
            out += [(node.module, a.name, node.lineno) for a in node.names]
    return out


def missing_imports(source: str) -> list[str]:
    """The imports of a Python source that do not resolve: a module that is not found, a name it lacks."""
    missing = []
    for module, attr, line in _imports(ast.parse(source)):
        try:
            mod = importlib.import_module(module)
        except ImportError as e:
            missing.append(f"line {line}: import {module}: {e}")
            continue
        if attr is not None and attr != "*" and not hasattr(mod, attr):
            try:
                importlib.import_module(f"{module}.{attr}")
            except ImportError:
                missing.append(f"line {line}: {module} has no {attr}")
    return missing


@pytest.mark.parametrize("name", BENCHES)
def test_bench_imports_resolve(name, monkeypatch):
    """Every module and name a bench imports exists (the benches' own helpers and tests/closed_surfaces.py
    included, as the benches put bench/ and tests/ on the path)."""
    monkeypatch.syspath_prepend(str(ROOT / "tests"))
    monkeypatch.syspath_prepend(str(BENCH))
    missing = missing_imports(_source(name))
    assert not missing, f"bench/{name}.py: " + "; ".join(missing)


def test_missing_imports_are_found():
    src = ("import numpy\nfrom smocknb.mesh import builtin_mesh, no_such_function\n\n\ndef f():\n"
           "    from smocknb.geometry import field, no_such_module\n    import no_such_package\n"
           "try:\n    import no_such_optional\nexcept ImportError:\n    pass\n")
    assert missing_imports(src) == [
        "line 2: smocknb.mesh has no no_such_function", "line 6: smocknb.geometry has no no_such_module",
        "line 7: import no_such_package: No module named 'no_such_package'"]


@pytest.mark.parametrize("name", BENCHES)
def test_bench_help(name, parsed):
    """``python bench/NAME.py --help`` exits 0 with its usage (the parser is built and every default parses)."""
    if name in NO_PARSER:
        assert not _has_parser(name), f"bench/{name}.py parses its arguments now: drop it from NO_PARSER"
        pytest.skip(f"bench/{name}.py {NO_PARSER[name]}: its imports are checked, --help would run it")
    assert _has_parser(name), (f"bench/{name}.py has no argparse parser: give it one in main() (--help must "
                               f"not run the bench)")
    h = parsed["help"][name]
    assert h["code"] == 0 and h["out"].startswith("usage:"), (name, h["code"], h["out"][-500:])


def test_readme_bench_commands_parse(parsed):
    """Every bench command the README and docs/ quote names a bench that exists and parses with that bench's
    parser (placeholders and elided values stand for a value of their option's kind), and the patterns and
    realistic surfaces it names exist."""
    rows = parsed["commands"]
    assert len(rows) > 50  # the README quotes well over a hundred distinct bench commands
    bad = [f"{r['where']}: python bench/{r['bench']}.py {' '.join(r['args'])} — {r['error']}"
           for r in rows if r["error"]]
    assert not bad, "\n".join(bad)


def test_readme_command_parser_sees_wrapped_and_nested_commands():
    """The extraction of commands from Markdown: a span wrapped over lines, a command inside a quoted
    argument, placeholders and an elided value."""
    text = ("Run `python bench/realistic.py --lines 300\n--surfaces bumpy_cap` and `python bench/side_by_side.py "
            "--runs 3 --a \"python bench/optimize_case.py --mesh M --lines N\" --b \"…\"`; then\n"
            "```\npython bench/seams.py --patterns arrow …\n```\n")
    found = [(name, args) for _, code in _code_spans(text) for name, args in _bench_commands(code)]
    assert ("realistic", ["--lines", "300", "--surfaces", "bumpy_cap"]) in found
    assert ("optimize_case", ["--mesh", "M", "--lines", "N"]) in found
    assert ("seams", ["--patterns", "arrow", "…"]) in found
    ap = argparse.ArgumentParser()
    ap.add_argument("surface")
    ap.add_argument("--mesh")
    ap.add_argument("--lines", type=int)
    ap.add_argument("--prox", type=float)
    ap.add_argument("--case", choices=["saddle", "sphere"])
    ap.add_argument("--patterns", nargs="+")
    ap.add_argument("--fast", action="store_true")
    assert _concrete(["SURFACE", "--mesh", "M", "--lines", "N", "[--prox", "P]", "--case", "…"], ap) == [
        "monkey_saddle", "--mesh", "builtin:saddle", "--lines", "1", "--prox", "1", "--case", "saddle"]
    assert _concrete(["--fast", "PATTERN", "--patterns", "arrow", "P…"], ap) == [
        "--fast", "brick", "--patterns", "arrow", "arrow"]
    assert parse_error(ap, _concrete(["SURFACE", "--lines", "N"], ap)) == ""
    assert _concrete(["SURFACE", "--lines"], ap) == ["monkey_saddle", "--lines", "1"]
    assert "--lines: invalid int value" in parse_error(ap, ["x", "--lines", "many"])
    assert "unrecognized arguments: --lnes" in parse_error(ap, ["x", "--lnes", "3"])
    assert parse_error(ap, ["x", "--patterns", "box", "brick"]) == ""
    assert parse_error(ap, ["x", "--patterns", "box", "brik"]) == "unknown names ['brik']"


# ------------------------------------------------------------------------------------------- quick modes


def _run(name: str, *args: str, timeout: float = 300) -> str:
    r = subprocess.run([sys.executable, str(BENCH / f"{name}.py"), *args], capture_output=True, text=True,
                       timeout=timeout, cwd=ROOT, env={**os.environ, "OPENBLAS_NUM_THREADS": "1"})
    assert r.returncode == 0, f"python bench/{name}.py {' '.join(args)} exited {r.returncode}:\n{r.stderr[-3000:]}"
    return r.stdout


def _rows(out: str) -> list[str]:
    """The data rows of the Markdown tables a bench printed: the ``| …`` lines after a ``|---`` line, except
    the header lines of later tables (comment lines between the rows do not end a table)."""
    lines = out.splitlines()
    rows, seen = [], False
    for ln, nxt in zip(lines, [*lines[1:], ""], strict=True):
        seen = seen or ln.startswith("|---")
        if seen and ln.startswith("| ") and not nxt.startswith("|---"):
            rows.append(ln)
    return rows


def test_rows_of_printed_tables():
    out = "intro\n| a | b |\n|---|---|\n| 1 | 2 |\n# note\n| 3 | 4 |\n\n| c |\n|---|\n| 5 |\n"
    assert _rows(out) == ["| 1 | 2 |", "| 3 | 4 |", "| 5 |"]
    assert _rows("| a |\n|---|\n") == []


# (bench, arguments, what it must print: at least that many table rows, or a line matching that pattern).
# QUICK: a few CPU seconds each on a procedural or tests/data mesh (the whole list well under a minute).
QUICK: list[tuple[str, list[str], int | str]] = [
    ("brick_alignment", ["--surfaces", "mixed", "--lines", "60", "--vertices", "400", "--rotations", "30",
                         "--pulls", "1"], 2),
    ("brick_curvature", ["--surface", "monkey_saddle", "--scales", "0.5", "--patterns", "arrow", "--lines", "100",
                         "--vertices", "600"], 1),
    ("brick_floor", ["--surfaces", "mixed", "--lines", "60"], 1),
    ("closing_factor", ["--cells"], 4),
    ("default_design", ["--runs", "1", "--lines", "100"], r"smocknb design .*: median [\d.]+ s .*CPU median"),
    ("design_matrix", ["--lines", "100", "--patterns", "arrow", "--meshes", "/nonexistent"], 5),
    ("independent_check", [str(SCRATCH / "check"), "--mesh", str(ROOT / "tests" / "data" / "hemisphere_16.obj"),
                           "--design", "arrow", "--lines", "100"],
     rf"(?m)^ok +{re.escape(str(SCRATCH / 'check'))}: arrow lines \d+ E_shape"),
    ("unseen_sweep", ["--hostile", "--only", "lines 0", "--work", str(SCRATCH / "unseen")],
     r"refused +--lines 0 .*at least 4"),
    # the default mode on the built-in hemispheres (and the reference meshes when present)
    ("field_factor", ["--runs", "1"], 2),
    ("field_schedule", ["--runs", "1", "--lines", "100", "--no-reference", "--surfaces", "bumpy_cap", "--patterns",
                        "arrow"], 1),
    ("guard", ["--runs", "1", "--cases", "saddle", "--lines-saddle", "300"], 1),
    ("lattice_holes", ["--only-designs", "--surfaces", "torus"], 1),
    ("optimize_case", ["--mesh", "builtin:saddle", "--lines", "100", "--repeat", "1"],
     r"optimize CPU [\d.]+ s, \d+ rounds, E_shape [\d.e+-]+, converged True"),
    ("optimize_factor", ["--lines", "200", "--reps", "1"], 1),
    ("optimize_rounds", ["--case", "saddle", "--lines", "200", "--reps", "1"], 1),
    ("pattern_table", ["--patterns", "arrow", "heart"], 2),
    ("preview", ["--sizes", "2000", "--iterations", "2"], 1),
    ("realistic", ["--lines", "100", "--surfaces", "bumpy_cap", "--patterns", "arrow", "--vertices", "600"], 1),
    ("realistic_noise", ["--cases", "shell:box:100:600"], 1),
    ("realistic_roughness", ["--lines", "100", "--vertices", "600", "--surfaces", "bumpy_cap", "--patterns", "box"],
     1),
    ("seamless", ["--folds", "--surfaces", "noisy", "--N", "4", "--lines", "200"], 1),
    ("seamless_preview_seams", ["--cases", "pringle", "--subdivisions", "1"], 1),
    ("seamless_check", ["--self-test", str(SCRATCH / "seamless-check")], 9),
    ("seams", ["--lines", "100", "--patterns", "arrow", "--surfaces", "r/R = 0.2"], 1),
    ("seamless_lines", ["--cases", "deep_shell", "--jobs", "1"], 1),
    ("resch4_opening", ["--openings", "110", "--surfaces", "hemisphere", "--lines", "100"],
     r"\| hemisphere \| 110 \| \d+ \| [\d.e+-]+ \| True \| ok \| 0 / 0 \|"),
    ("side_by_side", ["--runs", "1", "--a", f"{sys.executable} -c pass", "--b", f"{sys.executable} -c pass"],
     r"CPU ratio A/B: median"),
    ("slide_stall", ["bumpy_cap", "arrow", "--lines", "100", "--vertices", "600"],
     r"bumpy_cap / arrow, \d+ lines, .*E_shape [\d.e+-]+, \d+ rounds"),
    ("underlay_rules", ["--no-mirror", "--patterns", "arrow"], 5),
]
# SLOW: tens of seconds, or a mode beside the quick one of the same bench
SLOW: list[tuple[str, list[str], int | str]] = [
    ("brick_curvature", ["--curvature-only", "--lines", "100", "--vertices", "600"], 6),
    ("closing_factor", ["--wrappers"], 1),
    ("field_factor", ["--runs", "1", "--eigen"], 4),
    ("field_factor", ["--runs", "1", "--cholmod"], 4),
    ("field_factor", ["--runs", "1", "--cholesky"], 8),
    ("field_factor", ["--runs", "1", "--cg"], 4),
    ("field_factor", ["--runs", "1", "--panels"], 4),
    ("field_factor", ["--runs", "1", "--profile"], 4),
    ("field_factor", ["--runs", "1", "--precondition"], 4),
    ("field_factor", ["--runs", "1", "--alternatives"], 8),
    ("forward_design_files", ["--imports"], r"CPU"),
    ("guard", ["--runs", "1", "--cases", "sphere"], 1),
    ("guard", ["--runs", "1", "--cases", "saddle", "--lines-saddle", "300", "--margins", "1.0", "--profile"], 1),
    ("lattice_holes", ["--surfaces", "torus", "--lines", "100"], 9),
    ("local_rule", [], 6),
    ("optimize_case", ["--mesh", "builtin:saddle", "--lines", "100", "--repeat", "1", "--parts"], 5),
    ("optimize_case", ["--mesh", "builtin:saddle", "--lines", "100", "--repeat", "1", "--factor"], r"banded: "),
    ("optimize_case", ["--mesh", "builtin:saddle", "--lines", "100", "--repeat", "1", "--without", "band", "once",
                       "quick"], r"paired ratio default / without"),
    ("optimize_case", ["--mesh", "builtin:saddle", "--lines", "100", "--repeat", "2", "--against", str(ROOT),
                       "--parts"],
     r"\| normal analysis \(DampedNormal\) \| [\d.]+ \| [\d.]+ \| [\d.]+ \(.*\) \| True \|\n"
     r"\| stress_density \| .* \| True \|"),
    ("optimize_inner", [], 12),
    ("optimize_rounds", ["--case", "sphere", "--max-cg", "6", "--reps", "1", "--history"], 1),
    ("preview", ["--sizes", "2000", "--iterations", "2", "--phases", "--compare"], 3),
    ("preview", ["--sizes", "2000", "--stage-defaults"], 1),
    ("preview_solvers", ["--target", "2000"], 2),
    ("realistic_noise", ["--cases", "shell:box:100:600", "--continue-on-noisy", "--smooth-passes", "2"], 1),
    ("resch6_bunny", ["--lines", "750", "--no-optimize", "--fans"], r"resch_6 at 750 asked lines: \d+ lines\n"
                                                                    r"  opened: \d+ fabric vertices"),
    ("resch6_faces", [], 2),
    ("resch6_singularity", ["--lines", "100", "--resolution", "16", "--singularities", "1"], 1),
    ("scaling", ["--lines", "200"], 1),
    ("scaling", ["--profile", "200"], r'"converged": true'),  # the profile itself goes to stderr
    ("scaling", ["--factor", "200"], 1),
    ("schedules", ["--lines", "100", "--patterns", "arrow", "--surfaces", "bumpy_cap"], 1),
    ("seamless", ["--runs", "1", "--points", "500", "--N", "4"], 3),
    ("seamless", ["--design", "--iterations", "0", "--runs", "1", "--points", "500"], 2),
    ("seamless", ["--folds", "--surfaces", "noisy", "--N", "4", "--lines", "200", "--converge", "--suggested"], 1),
    ("seamless_design", ["--runs", "1", "--patterns", "resch_3", "--surfaces", "pringle"], 1),
    ("seamless_tangram", ["--runs", "1", "--points", "500"], 2),
    ("slide_stall", ["monkey_saddle", "brick", "--lines", "100", "--vertices", "600", "--walk-steps"], 1),
    ("slide_stall", ["monkey_saddle", "brick", "--lines", "100", "--vertices", "600", "--chart-steps"], 1),
    ("slide_stall", ["bumpy_cap", "arrow", "--lines", "100", "--vertices", "600", "--joint"],
     r"bumpy_cap / arrow, \d+ lines"),
    ("solver_compare", ["--lines", "100"], 2),
    ("sphere_triangulations", ["--patterns", "resch_4", "--lines", "150", "--surfaces", "icosphere 3, turned"], 1),
    ("sphere_triangulations", ["--patterns", "resch_4", "--lines", "150", "--surfaces", "icosphere 3, turned",
                               "--seam-state"], 1),
]
# the modes that read the reference meshes of ../shared/meshes/reference (skipped when the folder is absent)
REFERENCE_MODES: list[tuple[str, list[str], int | str]] = [
    ("reference_cases", ["--runs", "1", "--until", "field"], 4),
    ("reference_cases", ["--runs", "1", "--until", "open", "--warm"], 4),
    ("seamless_speed", ["--runs", "1", "--cases", "pringle"], 2),
    ("startup", ["--runs", "1"], 1),
]


def _check(name: str, args: list[str], expect: int | str) -> None:
    out = _run(name, *args)
    command = f"python bench/{name}.py {shlex.join(args)}"
    if isinstance(expect, int):
        got = _rows(out)
        assert len(got) >= expect, f"{command} printed {len(got)} table rows, not {expect}:\n{out[-2000:]}"
    else:
        assert re.search(expect, out), f"{command} printed no line matching {expect!r}:\n{out[-2000:]}"


def _ids(cases: list[tuple[str, list[str], int | str]]) -> list[str]:
    return [f"{n}:{' '.join(a)}" for n, a, _ in cases]


def test_every_bench_has_a_run_here():
    """Each bench is run by at least one of the smoke tests below (a new bench gets one too)."""
    assert not set(BENCHES) - {n for n, _, _ in QUICK + SLOW + REFERENCE_MODES}


@pytest.mark.parametrize("name, args, expect", QUICK, ids=_ids(QUICK))
def test_bench_quick_mode_prints_its_table(name, args, expect):
    _check(name, args, expect)


@pytest.mark.slow
@pytest.mark.parametrize("name, args, expect", SLOW, ids=_ids(SLOW))
def test_bench_slower_mode_prints_its_table(name, args, expect):
    _check(name, args, expect)


@pytest.mark.slow
@pytest.mark.skipif(not REFERENCE.is_dir(), reason="needs the reference meshes of ../shared/meshes/reference")
@pytest.mark.parametrize("name, args, expect", REFERENCE_MODES, ids=_ids(REFERENCE_MODES))
def test_bench_reference_mode_prints_its_table(name, args, expect):
    _check(name, args, expect)


if __name__ == "__main__" and sys.argv[1:] == ["--child"]:
    _child()
