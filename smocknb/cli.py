"""The ``smocknb`` command line.

``smocknb patterns`` lists the built-in unit patterns; ``smocknb pattern NAME|FILE`` builds the Tangram of
a unit pattern (one periodic cell, or ``--tiles MxN`` of them as a finite pattern) or of a full-pattern
OBJ, closes it and prints the summary. User mistakes end with one line on stderr and exit status 2.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from . import __version__
from .errors import SmockError


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # one line, exit 2
        self.exit(2, f"smocknb: error: {message} (see 'smocknb --help')\n")


def _parse_tiles(text: str) -> tuple[int, int]:
    parts = text.lower().replace("×", "x").split("x")
    try:
        m, n = (int(p) for p in parts)
    except ValueError:
        raise SmockError(f"--tiles must look like 6x4 (columns x rows); got '{text}'.") from None
    if m < 1 or n < 1 or m * n > 2500:
        raise SmockError(f"--tiles must be at least 1x1 and at most 2500 tiles; got '{text}'.")
    return m, n


def _cmd_patterns(args: argparse.Namespace) -> int:
    from .pattern import list_patterns

    rows = [(p.name, f"{p.X}x{p.Y}", str(p.n_lines), p.description) for p in list_patterns()]
    if args.json:
        print(json.dumps([{"name": r[0], "grid": r[1], "lines": int(r[2]), "description": r[3]} for r in rows]))
        return 0
    w = max(len(r[0]) for r in rows)
    for r in rows:
        print(f"{r[0]:<{w}}  {r[1]:>5}  {r[2]:>2} lines  {r[3]}")
    return 0


def _cmd_pattern(args: argparse.Namespace) -> int:
    from .pattern import FinitePattern, UnitPattern, load_pattern
    from .stages.closing import close_tangram
    from .svg import closing_svg

    pattern = load_pattern(args.pattern)
    unit_closed = None
    if args.tiles:
        if not isinstance(pattern, UnitPattern):
            raise SmockError("--tiles applies to unit patterns; a full-pattern .obj is already tiled.")
        m, n = _parse_tiles(args.tiles)
        unit_closed = close_tangram(pattern)
        target: UnitPattern | FinitePattern = pattern.tile(m, n)
    else:
        target = pattern
    res = close_tangram(target)
    s: dict[str, Any] = res.summary()
    s["kind"] = "unit cell" if isinstance(target, UnitPattern) else "finite pattern"
    if unit_closed is not None and unit_closed.periods_closed is not None:
        s["closed_periods"] = np.round(unit_closed.periods_closed, 12).tolist()
        s["tiles"] = args.tiles
    if args.svg:
        Path(args.svg).write_text(closing_svg(res, which="both"), encoding="utf-8")
    if args.save:
        out = Path(args.save)
        suffix = out.suffix.lower()
        if suffix == ".obj":
            from .interop import write_full_obj

            write_full_obj(target, out)
        elif isinstance(pattern, UnitPattern) and suffix in (".json", ".usp"):
            pattern.save(out)
        else:
            raise SmockError(f"--save writes .json or .usp (unit patterns) or .obj; got '{out.name}'.")
    if args.json:
        print(json.dumps(s))
        return 0
    for k, v in s.items():
        if isinstance(v, float):
            v = f"{v:.3g}"
        print(f"{k:<18} {v}")
    if not res.well_constrained:
        print(f"note: '{pattern.name}' is ill-constrained: {res.reason}.", file=sys.stderr)
    return 0


def _cmd_design(args: argparse.Namespace) -> int:
    import warnings

    from .export import write_design
    from .mesh import load_mesh
    from .pipeline import Pipeline

    if not 1.0 <= args.size <= 1e5:
        raise SmockError(f"--size must be between 1 and 100000 mm; got {args.size:g}.")
    mesh = load_mesh(args.mesh, largest_component=args.largest_component)
    params: dict[str, Any] = {"field__lines": args.lines, "field__rotation": args.rotation,
                              "optimize__schedule": args.schedule, "open__eta": args.eta,
                              "preview__side": args.side, "preview__subdivisions": args.subdivisions}
    pipe = Pipeline(mesh=mesh, pattern=args.pattern, **params)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        pipe.run(until="optimize")
        if not args.no_preview and pipe.optimize.converged:
            pipe.run(until="preview")
    report = write_design(pipe, args.out, args.size, paper=args.paper)
    prev = f", preview {report['preview_vertices']} vertices" if report.get("preview_vertices") else ""
    print(f"{pipe.pattern.name} on {mesh.name}: {report['stitching_lines']} stitching lines, "
          f"E_shape {report['E_shape']:.2e}, coverage {report['coverage']:.0%}, fabric "
          f"{report['fabric_size_mm'][0]:.0f} x {report['fabric_size_mm'][1]:.0f} mm{prev} -> {args.out}/")
    if not report["converged"]:
        print(f"smocknb: error: optimize did not converge ({report.get('not_converged', '')}); the files are "
              "written with converged=false. Try another --pattern or --rotation, or smooth a noisy mesh.",
              file=sys.stderr)
        return 3
    return 0


def _cmd_preview_pattern(args: argparse.Namespace) -> int:
    from .export import write_preview
    from .forward import preview_pattern
    from .pattern import UnitPattern, load_pattern

    pattern = load_pattern(args.pattern)
    tiles = _parse_tiles(args.tiles)
    if not isinstance(pattern, UnitPattern) and args.tiles != "6x6":
        raise SmockError("--tiles applies to unit patterns; a full-pattern .obj is previewed as it is.")
    if not 0 <= args.subdivisions <= 5:
        raise SmockError(f"--subdivisions must be between 0 and 5; got {args.subdivisions}.")
    fp = preview_pattern(pattern, tiles=tiles, subdivisions=args.subdivisions, side=args.side)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    write_preview(fp, out, args.cell_mm, f"smocknb forward preview · {pattern.name}")
    (out / "report.json").write_text(json.dumps({"pattern": pattern.name, "tiles": args.tiles, **fp.metrics,
                                                 "mm_per_grid_cell": args.cell_mm}, indent=2), encoding="utf-8")
    print(f"{pattern.name}: {fp.metrics['lines']} stitching lines, {fp.metrics['vertices']} preview vertices "
          f"-> {out}/preview.html")
    return 0


def build_parser() -> argparse.ArgumentParser:
    ap = _Parser(prog="smocknb", description="Computational smocking: patterns, Tangrams, closing.")
    ap.add_argument("--version", action="version", version=f"smocknb {__version__}")
    sub = ap.add_subparsers(dest="command", parser_class=_Parser)
    p = sub.add_parser("patterns", help="list the built-in unit patterns")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=_cmd_patterns)
    p = sub.add_parser("pattern", help="build and close the Tangram of a pattern, print its summary")
    p.add_argument("pattern", help="built-in name, unit-pattern .json, .usp, or full-pattern .obj")
    p.add_argument("--tiles", metavar="MxN", help="tile the unit pattern M x N times (a finite pattern)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--svg", metavar="OUT", help="write the open and closed Tangram as SVG")
    p.add_argument("--save", metavar="OUT", help="write the pattern as .json, .usp or full-pattern .obj")
    p.set_defaults(func=_cmd_pattern)
    p = sub.add_parser("design", help="inverse design: the smocking pattern that smocks into a surface")
    p.add_argument("mesh", nargs="?", default="builtin:saddle",
                   help="target surface: OBJ/OFF/PLY/STL file or builtin:NAME (default builtin:saddle)")
    p.add_argument("--pattern", default="arrow", help="built-in unit pattern name or file (default arrow)")
    p.add_argument("--out", default="smocknb-out", help="output folder (default smocknb-out)")
    p.add_argument("--lines", type=int, default=300, help="about how many stitching lines (default 300)")
    p.add_argument("--size", type=float, default=200.0,
                   help="longest side of the smocked result in mm (default 200)")
    p.add_argument("--rotation", type=float, default=0.0, help="rotation of the tiling in degrees")
    p.add_argument("--eta", type=float, default=1.0, help="start half-closed (Fig. 16): 0 < eta < 1")
    p.add_argument("--schedule", default="paper", choices=("paper", "authors"), help="pleat-weight schedule")
    p.add_argument("--largest-component", action="store_true", help="keep only the largest mesh component")
    p.add_argument("--paper", default="a4", choices=("a4", "letter"), help="paper of the tiled pattern.pdf")
    p.add_argument("--no-preview", action="store_true", help="skip the 3D preview")
    p.add_argument("--side", default="front", choices=("front", "back"), help="side the pleats pop out to")
    p.add_argument("--subdivisions", type=int, default=2, help="refinement of the preview mesh (default 2)")
    p.set_defaults(func=_cmd_design)
    p = sub.add_parser("preview-pattern", help="forward preview: the smocked fabric of a flat pattern")
    p.add_argument("pattern", help="built-in name, unit-pattern .json, .usp, or full-pattern .obj")
    p.add_argument("--tiles", default="6x6", metavar="MxN", help="tiling of a unit pattern (default 6x6)")
    p.add_argument("--out", default="smocknb-preview", help="output folder")
    p.add_argument("--subdivisions", type=int, default=2, help="refinement of the fabric mesh (default 2)")
    p.add_argument("--side", default="front", choices=("front", "back"), help="side the pleats pop out to")
    p.add_argument("--cell-mm", type=float, default=10.0, help="size of one grid cell in mm (default 10)")
    p.set_defaults(func=_cmd_preview_pattern)
    return ap


def main(argv: list[str] | None = None) -> int:
    ap = build_parser()
    args = ap.parse_args(argv)
    if not getattr(args, "func", None):
        ap.print_help()
        return 2
    try:
        return int(args.func(args))
    except SmockError as exc:
        print(f"smocknb: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"smocknb: error: {exc.strerror or exc}: {getattr(exc, 'filename', '')}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("smocknb: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
