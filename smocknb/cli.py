"""The ``smocknb`` command line.

``smocknb patterns`` lists the built-in unit patterns; ``smocknb pattern NAME|FILE`` builds the Tangram of
a unit pattern (one periodic cell, or ``--tiles MxN`` of them as a finite pattern) or of a full-pattern
OBJ, closes it and prints the summary; ``smocknb design`` and ``smocknb preview-pattern`` write an output
folder (see :mod:`smocknb.outdir`). User mistakes end with one line on stderr and exit status 2; an
unexpected error ends with one line and status 1 (``--debug`` shows the traceback); Ctrl-C ends with one
line and status 130 and leaves no half-written folder.
"""

from __future__ import annotations

import argparse
import errno
import json
import math
import re
import sys
import warnings
from pathlib import Path
from typing import Any, NoReturn

from . import __version__
from .errors import ParameterError, SmockError, clean_text


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # one line, exit 2
        self.exit(2, f"smocknb: error: {message} (see 'smocknb --help')\n")


def _whole(text: str) -> int:
    """A count on the command line: an integer, also written as ``1e3`` or ``20_000`` (a whole number)."""
    t = text.strip()
    try:
        return int(t)
    except ValueError:
        pass
    try:
        x = float(t)
    except ValueError:
        x = math.nan
    if math.isfinite(x) and x == int(x) and abs(x) < 1e18:
        return int(x)
    raise argparse.ArgumentTypeError(f"must be a whole number, e.g. 300; got '{clean_text(text, 40)}'")


def _parse_tiles(text: str) -> tuple[int, int]:
    from . import limits

    parts = text.lower().replace("×", "x").split("x")
    try:
        if len(parts) != 2 or any(len(p.strip()) > 6 for p in parts):
            raise ValueError
        m, n = (int(p) for p in parts)
    except ValueError:
        raise SmockError(f"--tiles must look like 6x4 (columns x rows); got '{clean_text(text, 40)}'.") from None
    limits.check_tiles(m, n)
    return m, n


def _finite(value: float, option: str, low: float, high: float, open_low: bool = False) -> float:
    """Refuse NaN, infinities and values outside [low, high] (or (low, high]) for a float option."""
    bad = not math.isfinite(value) or value > high or (value <= low if open_low else value < low)
    if bad:
        rng = f"{'more than' if open_low else 'at least'} {low:g} and at most {high:g}"
        raise ParameterError(f"{option} must be a finite number {rng}; got {value!r}.")
    return value


def _out_file(path: str, inputs: list[str], option: str) -> Path:
    from .outdir import check_single_output

    return check_single_output(path, inputs, what=option)


def _cmd_patterns(args: argparse.Namespace) -> int:
    from .pattern import list_patterns

    pats = list_patterns()
    rows = [(p.name, f"{p.X}x{p.Y}", str(p.n_lines), p.description) for p in pats]
    if args.json:
        print(json.dumps([{"name": r[0], "grid": r[1], "lines": int(r[2]), "description": r[3], "symmetry": p.symmetry,
                           "lattice": p.lattice_kind, "family": p.family} for r, p in zip(rows, pats, strict=True)]))
        return 0
    w = max(len(r[0]) for r in rows)
    for r, p in zip(rows, pats, strict=True):
        print(f"{r[0]:<{w}}  {r[1]:>5}  {r[2]:>2} lines  N={p.symmetry} {p.lattice_kind:<11}  {r[3]}")
    return 0


def _cmd_pattern(args: argparse.Namespace) -> int:
    from . import limits
    from .outdir import atomic_write
    from .pattern import FinitePattern, UnitPattern, load_pattern
    from .stages.closing import close_tangram

    svg_out = _out_file(args.svg, [args.pattern], "--svg") if args.svg is not None else None
    save_out = _out_file(args.save, [args.pattern], "--save") if args.save is not None else None
    pattern = load_pattern(args.pattern)
    limits.check_pattern(pattern)
    unit_closed = None
    if args.tiles:
        if not isinstance(pattern, UnitPattern):
            raise SmockError("--tiles applies to unit patterns; a full-pattern .obj is already tiled.")
        m, n = _parse_tiles(args.tiles)
        target: UnitPattern | FinitePattern = pattern.tile(m, n)
        limits.check_pattern(target)
        unit_closed = close_tangram(pattern)
    else:
        target = pattern
    if save_out is not None:
        suffix = save_out.suffix.lower()
        if not (suffix == ".obj" or (isinstance(pattern, UnitPattern) and suffix in (".json", ".usp"))):
            raise SmockError(f"--save writes .json or .usp (unit patterns) or .obj; got "
                             f"'{clean_text(save_out.name)}'.")
    res = close_tangram(target)
    s: dict[str, Any] = res.summary()
    s["kind"] = "unit cell" if isinstance(target, UnitPattern) else "finite pattern"
    if unit_closed is not None and unit_closed.periods_closed is not None:
        import numpy as np

        s["closed_periods"] = np.round(unit_closed.periods_closed, 12).tolist()
        s["tiles"] = args.tiles
    if svg_out is not None:
        from .svg import closing_svg  # only when asked for: its import is a tenth of the command's time

        atomic_write(svg_out, closing_svg(res, which="both"))
    if save_out is not None:
        suffix = save_out.suffix.lower()
        if suffix == ".obj":
            from .interop import full_obj_text

            atomic_write(save_out, full_obj_text(target.tile(1, 1) if isinstance(target, UnitPattern) else target))
        elif suffix == ".usp":
            from .interop import usp_text

            assert isinstance(pattern, UnitPattern)
            atomic_write(save_out, usp_text(pattern))
        else:
            assert isinstance(pattern, UnitPattern)
            atomic_write(save_out, pattern.to_json())
    if args.json:
        print(json.dumps(_json_safe(s), allow_nan=False))
        return 0
    for k, v in s.items():
        if isinstance(v, float):
            v = f"{v:.3g}"
        print(f"{k:<18} {clean_text(v, 200)}")
    if not res.well_constrained:
        print(f"note: '{clean_text(pattern.name)}' is ill-constrained: {clean_text(res.reason, 300)}.",
              file=sys.stderr)
    return 0


def _json_safe(obj: Any) -> Any:
    from .export import json_safe

    return json_safe(obj)


def _check_design_args(args: argparse.Namespace) -> None:
    """Every option of ``design`` checked before any work starts."""
    from . import limits

    limits.check_size_mm(args.size)
    _finite(args.eta, "--eta", 0.0, 1.0, open_low=True)
    _finite(args.rotation, "--rotation", -180.0, 180.0)
    if args.lines < 4:
        raise ParameterError(f"--lines must be at least 4; got {args.lines}.")
    limits.check_lines(args.lines)
    if args.subdivisions < 0:
        raise ParameterError(f"--subdivisions must be 0 or more; got {args.subdivisions}.")
    limits.check_subdivisions(args.subdivisions)
    if args.max_outer is not None and not 1 <= args.max_outer <= 10_000:
        raise ParameterError(f"--max-outer must be between 1 and 10000 outer iterations; got {args.max_outer}.")
    if args.max_faces is not None and args.max_faces < 8:
        raise ParameterError(f"--max-faces must be at least 8; got {args.max_faces}.")


def _cmd_design(args: argparse.Namespace) -> int:
    from .export import write_design
    from .mesh import MeshRepairWarning, load_mesh
    from .outdir import OutputFolder
    from .pipeline import Pipeline

    _check_design_args(args)
    inputs = [a for a in (args.mesh, args.pattern) if not str(a).startswith("builtin:")]
    OutputFolder(args.out, inputs=inputs, force=args.force)  # refuse a bad --out before any work
    with warnings.catch_warnings(record=True) as notes:  # a repaired winding: one note line each
        warnings.simplefilter("always", MeshRepairWarning)
        mesh = load_mesh(args.mesh, largest_component=args.largest_component, max_faces=args.max_faces)
    for note in notes:
        if issubclass(note.category, MeshRepairWarning):
            print(f"smocknb: note: {clean_text(note.message, 300)}.", file=sys.stderr)
        else:  # any other warning of the loader goes on as it was raised
            warnings.warn_explicit(note.message, note.category, note.filename, note.lineno)
    params: dict[str, Any] = {"field__lines": args.lines, "field__rotation": args.rotation, "field__align": args.align,
                              "optimize__schedule": args.schedule, "open__eta": args.eta,
                              "preview__side": args.side, "preview__subdivisions": args.subdivisions}
    if args.max_outer is not None:  # the chosen schedule, whole, with another cap on the outer iterations
        params["optimize__max_outer"] = args.max_outer
    if args.singularity:  # rotational patterns only (the field stage refuses it for the others)
        params["field__singularity"] = args.singularity
    if args.open:  # rotational patterns only: parts left unsmocked around given points
        params["field__open_around"] = ";".join(args.open)
    pipe = Pipeline(mesh=mesh, pattern=args.pattern, **params)
    pipe.check(until="optimize" if args.no_preview else "preview")
    pipe.run(until="optimize")
    if not args.no_preview and pipe.optimize.converged:
        pipe.run(until="preview")
    report = write_design(pipe, args.out, args.size, paper=args.paper, force=args.force, inputs=inputs)
    folder = report.pop("_folder")
    prev = f", preview {report['preview_vertices']} vertices" if report.get("preview_vertices") else ""
    print(f"{clean_text(pipe.pattern.name)} on {clean_text(mesh.name)}: {report['stitching_lines']} stitching "
          f"lines, E_shape {report['E_shape']:.2e}, coverage {report['coverage']:.0%}, fabric "
          f"{report['fabric_size_mm'][0]:.0f} x {report['fabric_size_mm'][1]:.0f} mm{prev} -> "
          f"{clean_text(folder, 300)}/")
    if not report["converged"]:
        print(f"smocknb: error: optimize did not converge ({report.get('not_converged', '')}); the files are "
              "written with converged=false. Try another --pattern or --rotation, or smooth a noisy mesh.",
              file=sys.stderr)
        return 3
    verdict = pipe.verdict()
    if verdict is not None and not verdict.usable:  # converged, but most of the surface stays bare (so say the files)
        print(f"smocknb: error: the pattern {verdict.text('run again with --lines ')}; the files are written with "
              "usable=false.", file=sys.stderr)
        return 3
    return 0


def _cmd_preview_pattern(args: argparse.Namespace) -> int:
    from . import limits
    from .export import json_safe, write_preview
    from .forward import preview_pattern
    from .outdir import OutputFolder
    from .pattern import UnitPattern, load_pattern

    _finite(args.cell_mm, "--cell-mm", 0.0, 1000.0, open_low=True)
    if not 0 <= args.subdivisions <= limits.MAX_SUBDIVISIONS:
        raise ParameterError(f"--subdivisions must be between 0 and {limits.MAX_SUBDIVISIONS} (MAX_SUBDIVISIONS); "
                             f"got {args.subdivisions}.")
    tiles = _parse_tiles(args.tiles)
    folder = OutputFolder(args.out, inputs=[args.pattern], force=args.force)
    pattern = load_pattern(args.pattern)
    if not isinstance(pattern, UnitPattern) and args.tiles != "6x6":
        raise SmockError("--tiles applies to unit patterns; a full-pattern .obj is previewed as it is.")
    limits.check_pattern(pattern)
    if isinstance(pattern, UnitPattern):
        n_faces = 2 * pattern.X * pattern.Y * tiles[0] * tiles[1]
    else:
        n_faces = 2 * len(pattern.faces)
    limits.check_preview_faces(n_faces, args.subdivisions)
    fp = preview_pattern(pattern, tiles=tiles, subdivisions=args.subdivisions, side=args.side)
    with folder as tmp:
        write_preview(fp, tmp, args.cell_mm, f"smocknb forward preview · {clean_text(pattern.name)}")
        report = json_safe({"pattern": pattern.name, "tiles": args.tiles, **fp.metrics,
                            "mm_per_grid_cell": args.cell_mm})
        (tmp / "report.json").write_text(json.dumps(report, indent=2, allow_nan=False), encoding="utf-8")
    print(f"{clean_text(pattern.name)}: {fp.metrics['lines']} stitching lines, {fp.metrics['vertices']} preview "
          f"vertices -> {clean_text(folder.path, 300)}/preview.html")
    return 0


def build_parser() -> argparse.ArgumentParser:
    ap = _Parser(prog="smocknb", description="Computational smocking: patterns, Tangrams, closing.")
    ap.add_argument("--version", action="version", version=f"smocknb {__version__}")
    ap.add_argument("--debug", action="store_true", help="show the traceback of an unexpected error")
    common = _Parser(add_help=False)
    common.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                        help="show the traceback of an unexpected error")
    sub = ap.add_subparsers(dest="command", parser_class=_Parser)
    p = sub.add_parser("patterns", parents=[common], help="list the built-in unit patterns")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=_cmd_patterns)
    p = sub.add_parser("pattern", parents=[common], help="build and close the Tangram of a pattern, print its summary")
    p.add_argument("pattern", help="built-in name, unit-pattern .json, .usp, or full-pattern .obj")
    p.add_argument("--tiles", metavar="MxN", help="tile the unit pattern M x N times (a finite pattern)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--svg", metavar="OUT", help="write the open and closed Tangram as SVG")
    p.add_argument("--save", metavar="OUT", help="write the pattern as .json, .usp or full-pattern .obj")
    p.set_defaults(func=_cmd_pattern)
    p = sub.add_parser("design", parents=[common],
                       help="inverse design: the smocking pattern that smocks into a surface")
    p.add_argument("mesh", nargs="?", default="builtin:saddle",
                   help="target surface: OBJ/OFF/PLY/STL file or builtin:NAME (default builtin:saddle)")
    p.add_argument("--pattern", default="arrow", help="built-in unit pattern name or file (default arrow)")
    p.add_argument("--out", default="smocknb-out",
                   help="output folder (default smocknb-out); replaced as a whole by the next run")
    p.add_argument("--force", action="store_true",
                   help="write into a non-empty folder that is not a smocknb output (its other files are kept)")
    p.add_argument("--max-faces", type=_whole, default=None,
                   help="largest target mesh accepted, in triangles (default 200000: simplify larger meshes)")
    p.add_argument("--lines", type=_whole, default=300, help="about how many stitching lines (default 300)")
    p.add_argument("--size", type=float, default=200.0,
                   help="longest side of the smocked result in mm (default 200)")
    p.add_argument("--rotation", type=float, default=0.0, help="rotation of the tiling in degrees")
    p.add_argument("--align", default="auto", choices=("auto", "none", "boundary", "curvature"),
                   help="orientation of the tiling: auto (the default: along the principal curvature directions "
                        "for a pattern whose closed Tangram is rigid planar quads, such as brick; else none), none "
                        "(the mesh's longest bounding-box side), boundary (along the rim), curvature")
    p.add_argument("--eta", type=float, default=1.0, help="start half-closed (Fig. 16): 0 < eta < 1")
    p.add_argument("--singularity", type=int, default=0, choices=(-2, -1, 0, 1, 2),
                   help="RESCH patterns: one singularity of index K/N near the middle of the surface")
    p.add_argument("--open", action="append", default=[], metavar="X,Y,Z:fraction=F|X,Y,Z:radius=R",
                   help="RESCH patterns: leave a part unsmocked around a point (mesh units; 'top' or 'bottom' "
                        "for the highest / lowest point); repeatable; write --open=-1,0,0:radius=0.2 when X < 0")
    p.add_argument("--schedule", default="fast", choices=("fast", "paper", "authors"),
                   help="pleat-weight schedule: fast (the default; x0.5 per round while the pleat weight exceeds "
                        "10 times the shape weight, x0.8 while it exceeds it, then x0.5; faster on patterns that are "
                        "neither over-braced nor stressed), paper (x0.8) or authors (x0.6)")
    p.add_argument("--max-outer", type=_whole, default=None,
                   help="cap on the optimizer's outer iterations (default: the schedule's, 100 or 70); more "
                        "helps over-braced patterns (box, brick) on strongly curved surfaces")
    p.add_argument("--largest-component", action="store_true", help="keep only the largest mesh component")
    p.add_argument("--paper", default="a4", choices=("a4", "letter"), help="paper of the tiled pattern.pdf")
    p.add_argument("--no-preview", action="store_true", help="skip the 3D preview")
    p.add_argument("--side", default="front", choices=("front", "back"), help="side the pleats pop out to")
    p.add_argument("--subdivisions", type=_whole, default=2, help="refinement of the preview mesh (default 2)")
    p.set_defaults(func=_cmd_design)
    p = sub.add_parser("preview-pattern", parents=[common],
                       help="forward preview: the smocked fabric of a flat pattern")
    p.add_argument("pattern", help="built-in name, unit-pattern .json, .usp, or full-pattern .obj")
    p.add_argument("--tiles", default="6x6", metavar="MxN", help="tiling of a unit pattern (default 6x6)")
    p.add_argument("--out", default="smocknb-preview", help="output folder (replaced as a whole by the next run)")
    p.add_argument("--force", action="store_true",
                   help="write into a non-empty folder that is not a smocknb output (its other files are kept)")
    p.add_argument("--subdivisions", type=_whole, default=2, help="refinement of the fabric mesh (default 2)")
    p.add_argument("--side", default="front", choices=("front", "back"), help="side the pleats pop out to")
    p.add_argument("--cell-mm", type=float, default=10.0, help="size of one grid cell in mm (default 10)")
    p.set_defaults(func=_cmd_preview_pattern)
    return ap


def main(argv: list[str] | None = None) -> int:
    debug = "--debug" in (sys.argv[1:] if argv is None else argv)
    try:
        ap = build_parser()
        args = ap.parse_args(argv)
        if not getattr(args, "func", None):
            ap.print_help()
            return 2
        with warnings.catch_warnings():
            if not debug:  # numeric warnings are not printed before (or instead of) the one-line result
                warnings.simplefilter("ignore", RuntimeWarning)
            return int(args.func(args))
    except SmockError as exc:
        print(f"smocknb: error: {clean_text(exc, 600)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("smocknb: interrupted; no output folder was changed", file=sys.stderr)
        return 130
    except MemoryError:
        print("smocknb: error: out of memory; the request is too large for this machine: use fewer --lines, "
              "--subdivisions or --tiles, or a smaller mesh (see the limits in the README).", file=sys.stderr)
        return 2
    except OSError as exc:
        where = getattr(exc, "filename", None)
        if where:  # name the folder the user gave, not the hidden one it is first written to (nor files in it)
            where = re.sub(r"([/\\])\.([^/\\]+?)\.partial-[^/\\]*(?=[/\\]|$)", r"\1\2", str(where))
            where = re.sub(r"([/\\])\.([^/\\]+?)\.[A-Za-z0-9_]{6,}\.tmp$", r"\1\2", where)
        if exc.errno in (errno.ENOSPC, getattr(errno, "EDQUOT", errno.ENOSPC)):
            remedy = "free some disk space or choose another --out"
        elif exc.errno in (errno.EACCES, errno.EPERM, errno.ENOENT, errno.ENOTDIR, errno.EROFS, errno.EISDIR):
            remedy = "check the path, that its folder exists and that you may write there"
        else:
            remedy = "check the path and the file system, then run again"
        print(f"smocknb: error: {clean_text(exc.strerror or exc)}{': ' + clean_text(where) if where else ''}; "
              f"{remedy}.", file=sys.stderr)
        return 2
    except Exception as exc:  # last resort: one line, never a traceback unless asked for
        if debug:
            import traceback

            traceback.print_exc()
        print(f"smocknb: internal error: {type(exc).__name__}: {clean_text(exc, 300)}. This is a bug in smocknb; "
              "please report it to its developers with the command and its input (add --debug for the traceback).",
              file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
