"""The Tangram and verdict of every pattern under the two underlay-edge rules of ``build_tangram`` (README table).

``nearest`` (smocknb's rule) keeps, for each pair of stitching lines, only the grid edges and cell diagonals at
the pair's minimum distance as underlay edges; ``all`` keeps every grid edge and cell diagonal that joins two
different lines, as Def. 4.1 of the paper reads literally. For each pattern the script prints, per rule, the
number of underlay and pleat faces, the cells whose two underlay diagonals cross inside a pleat face (the
Tangram is not planar there) and the closing verdict.

    python bench/underlay_rules.py [MIRROR_GIT_DIR] [--no-mirror] [--patterns arrow box ...]

Patterns: the built-in unit cells (``patterns/``), the widened pattern of the paper's Fig. 28 in the two
layouts it may be read as (built here), and, when a local git mirror of ``llorz/SmockingDesign`` is found
(as in bench/forward_design_files.py), the newest version of every ``.usp`` and ``.obj`` file of that tool.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import smocknb
from smocknb.errors import SmockError
from smocknb.pattern import FinitePattern
from smocknb.tangram import build_tangram

CANDIDATES = ["../.mirror/llorz+SmockingDesign/repo", "/work/.mirror/llorz+SmockingDesign/repo"]


def pinwheel(w: float) -> FinitePattern:
    """Four diagonal stitches turning around the middle cell of a 3×3 grid whose middle column is ``w`` wide."""
    xs = np.array([0.0, 1.0, 1.0 + w, 2.0 + w])
    V = np.array([(x, y) for y in range(4) for x in xs], dtype=float)
    faces = [(4 * j + i, 4 * j + i + 1, 4 * j + i + 5, 4 * j + i + 4) for j in range(3) for i in range(3)]
    lines = ((1, 6), (7, 10), (14, 9), (8, 5))
    return FinitePattern(name=f"pinwheel, middle width {w:g}", vertices=V, faces=faces,
                         lines=tuple(np.array(ln) for ln in lines))


def line_in_a_ring(w: float) -> FinitePattern:
    """A 5×4 grid with a horizontal line ℓ in its middle cell ringed by eight short stitches; the middle column
    is ``w`` wide (the layout of the paper's Fig. 28 right: ℓ in a pleat face with four underlay faces)."""
    xs = np.array([0.0, 1.0, 2.0, 2.0 + w, 3.0 + w, 4.0 + w])
    V = np.array([(x, y) for y in range(5) for x in xs], dtype=float)
    faces = [(6 * j + i, 6 * j + i + 1, 6 * j + i + 7, 6 * j + i + 6) for j in range(4) for i in range(5)]

    def v(i: int, j: int) -> int:
        return 6 * j + i

    lines = ((v(1, 1), v(1, 0)), (v(4, 0), v(4, 1)), (v(4, 2), v(5, 2)), (v(2, 2), v(3, 2)), (v(0, 2), v(1, 2)),
             (v(1, 3), v(1, 4)), (v(4, 3), v(4, 4)), (v(2, 3), v(3, 4)), (v(2, 0), v(3, 1)))
    return FinitePattern(name=f"line in a ring, middle width {w:g}", vertices=V, faces=faces,
                         lines=tuple(np.array(ln) for ln in lines))


def mirror_files(git_dir: Path, tmp: Path) -> list[Path]:
    """The newest version of every .usp/.obj file in the mirror's history, written under ``tmp``."""
    names = subprocess.run(["git", "--git-dir", str(git_dir), "log", "--all", "--format=", "--name-only",
                            "--diff-filter=AM"], capture_output=True, text=True, check=True).stdout.split("\n")
    out = []
    for path in dict.fromkeys(n for n in names if n.lower().endswith((".usp", ".obj"))):
        rev = subprocess.run(["git", "--git-dir", str(git_dir), "log", "--all", "-1", "--format=%H",
                              "--diff-filter=AM", "--", path], capture_output=True, text=True).stdout.strip()
        data = subprocess.run(["git", "--git-dir", str(git_dir), "show", f"{rev}:{path}"], capture_output=True)
        if data.returncode:
            continue
        f = tmp / re.sub(r"[^A-Za-z0-9_.-]", "_", path)
        f.write_bytes(data.stdout)
        out.append(f)
    return out


def cell(p: object, rule: str) -> tuple[str, bool | None]:
    """'underlay/pleat faces [non-planar cells] verdict' of one pattern under one rule."""
    try:
        tg = build_tangram(p, underlay_rule=rule)  # type: ignore[arg-type]
        res = smocknb.close_tangram(tg)
    except SmockError as exc:
        return f"refused: {str(exc)[:60]}", None
    s = tg.summary()
    crossing = sum(int(m.group(1)) for w in tg.warnings for m in [re.search(r"of (\d+) grid cell", w)] if m)
    verdict = "well" if res.well_constrained else f"ill ({max(res.stitch_residual, res.rigid_residual):.2g})"
    extra = f", {crossing} crossing" if crossing else ""
    return f"{s['underlay_faces']}/{s['pleat_faces']}{extra}, {verdict}", bool(res.well_constrained)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("mirror", nargs="?", default="", help="git directory of a mirror of llorz/SmockingDesign "
                    f"(default: the first of {', '.join(CANDIDATES)} found)")
    ap.add_argument("--no-mirror", action="store_true", help="the built-in and Fig. 28 patterns only")
    ap.add_argument("--patterns", nargs="+", default=None, help="these built-in patterns (default: all)")
    a = ap.parse_args(argv)
    patterns: list[tuple[str, object]] = [(n, smocknb.load_pattern(n)) for n in a.patterns or smocknb.builtin_names()]
    patterns += [(p.name, p) for p in (pinwheel(1.0), pinwheel(2.1541), line_in_a_ring(1.0), line_in_a_ring(2.0))]
    git_dir = None if a.no_mirror else next((Path(p) for p in [a.mirror, *CANDIDATES] if p and Path(p).is_dir()),
                                            None)
    with tempfile.TemporaryDirectory() as tmp:
        if git_dir is not None:
            for f in mirror_files(git_dir, Path(tmp)):
                try:
                    patterns.append((f.name, smocknb.load_pattern(str(f))))
                except SmockError as exc:
                    patterns.append((f.name, exc))
        else:
            why = "--no-mirror" if a.no_mirror else "no mirror of llorz/SmockingDesign found"
            print(f"({why}: its files are left out)")
        print("| pattern | nearest: underlay/pleat faces, verdict | all: underlay/pleat faces, verdict |")
        print("|---|---|---|")
        changed = {"well→ill": 0, "ill→well": 0, "same": 0}
        t0 = time.process_time()
        for name, p in patterns:
            if isinstance(p, Exception):
                print(f"| {name} | not loaded: {str(p)[:60]} | |")
                continue
            a, va = cell(p, "nearest")
            b, vb = cell(p, "all")
            if va is not None and vb is not None:
                key = "same" if va == vb else ("well→ill" if va else "ill→well")
                changed[key] += 1
            print(f"| {name} | {a} | {b} |")
        print(f"\n{len(patterns)} patterns; verdict under 'all' against 'nearest': {changed['same']} the same, "
              f"{changed['well→ill']} well→ill, {changed['ill→well']} ill→well ({time.process_time() - t0:.0f} s CPU)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
