"""Writers for the fabrication and sharing files of a design (DESIGN.md §3).

``pattern.json`` (schema version 1, millimetres), ``pattern.svg``, ``pattern.pdf`` (one page) and
``pattern.dxf`` at true scale, ``closed.obj`` (one vertex per stitching line, in the target mesh's frame
scaled by ``mm_per_unit``), ``report.json``.
"""

from __future__ import annotations

import html
import json
import math
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from .errors import SmockError, clean_text

FORMAT = "smocknb-smocking-pattern"
VERSION = 1


def mm_per_unit(V: np.ndarray, size_mm: float) -> float:
    """Scale from target-mesh units to millimetres so that the bounding box's longest side is ``size_mm``."""
    ext = float(np.ptp(np.asarray(V), axis=0).max())
    return size_mm / ext


def json_safe(obj: Any) -> Any:
    """``obj`` with every non-finite float replaced by None and numpy scalars by Python numbers, so that
    ``json.dumps(..., allow_nan=False)`` always gives valid JSON."""
    if isinstance(obj, dict):
        return {str(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return json_safe(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return float(obj) if math.isfinite(obj) else None
    return obj


def _numpy_default(obj: Any) -> Any:
    """numpy arrays and scalars as JSON values (a ``json.dumps`` default); anything else is refused."""
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating):
        return float(obj)
    raise TypeError(f"{type(obj).__name__} is not JSON serializable")


def _dumps(obj: Any, **kw: Any) -> str:
    """JSON text of ``obj`` (string keys) as ``json.dumps(json_safe(obj), allow_nan=False)`` gives it.

    Encoded directly first (numpy values through a default hook), which is several times faster than
    copying a large pattern through :func:`json_safe`; only content with a non-finite float (or another
    value the encoder refuses) takes the copy."""
    try:
        return json.dumps(obj, allow_nan=False, default=_numpy_default, **kw)
    except (ValueError, TypeError):
        return json.dumps(json_safe(obj), allow_nan=False, **kw)


def world_offset(mesh: Any, scale: float) -> np.ndarray:
    """(3,) mm — the shift that puts points of a normalised mesh (``Mesh.normalized``), scaled by ``scale``,
    back into the mesh's own frame."""
    origin = getattr(mesh, "origin", None)
    if origin is None:
        return np.zeros(3)
    return np.asarray(origin, dtype=np.float64) * (scale / float(getattr(mesh, "unit", 1.0)))


def pattern_dict(pipe: Any, scale: float) -> dict[str, Any]:
    """The ``pattern.json`` content of a pipeline run up to ``optimize``; lengths in millimetres."""
    cut, opt = pipe.cut, pipe.optimize
    offset = world_offset(pipe.target(), scale)
    pt = cut.tangram
    Y = np.asarray(opt.Y_open) * scale
    Y = Y - Y.min(axis=0)  # fabric starts at the origin
    data = {
        "format": FORMAT,
        "version": VERSION,
        "units": "mm",
        "converged": bool(opt.converged),
        "pattern": pipe.pattern.name,
        "symmetry": int(pipe.pattern.symmetry),
        "fabric": {
            "vertices": np.round(Y, 6).tolist(),
            "stitching_lines": [ln.tolist() for ln in pt.lines],
            "underlay_edges": pt.rigid_edges.tolist(),
            "underlay_faces": pt.underlay_triangles.tolist(),
            "pleat_faces": [f.tolist() for f in pt.pleat_faces],
            "seams": cut.seams.tolist(),
        },
        "closed": {
            "vertices": np.round(np.asarray(closed_points(pipe)) * scale + offset, 6).tolist(),
            "faces": pt.closed_triangles.tolist(),
        },
    }
    if getattr(cut, "seam_data", None) is not None:
        _add_seams(data, pipe)
    if getattr(cut, "seamless", False):
        _add_seamless(data, pipe, scale, offset)
    return data


def _add_seamless(data: dict[str, Any], pipe: Any, scale: float, offset: np.ndarray) -> None:
    """A seamless (RESCH) design: the fabric piece of every vertex (``fabric.pieces``), the rotation of every
    seam pair (``fabric.seam_rotation_deg``) and the singularities (``singularities``: the stitching line at
    the cone, its closed position in mm, its index p/q and cone angle θ = 2π m/N in degrees; and, in the form of
    DESIGN.md §3, ``closed.singularities`` with ``line`` and ``index`` [p, q])."""
    cut = pipe.cut
    fab = cut.fabric
    data["fabric"]["pieces"] = fab.piece.tolist()
    data["fabric"]["seam_rotation_deg"] = np.round(np.rad2deg(cut.seam_rotation), 6).tolist()
    line_of_cp = {int(c): i for i, c in enumerate(fab.closed_point)}
    Z = np.asarray(closed_points(pipe))
    sing = []
    fld = pipe.field
    cones = cut.design.cut.cones
    if getattr(cut.design.reference, "N", 0) == 6:  # RESCH-6: singular faces, closed points on Y^c triangles
        from .stages.seamless_dual import add_singular_faces

        bnd, cones = add_singular_faces(data, cut, Z, scale, offset), []
    else:
        bnd = fld.yc.boundary_vertices()[fab.closed_point]
    for c in cones:
        li = line_of_cp.get(int(c.vertex))
        if li is None:
            continue
        p, q = c.index
        sing.append({"stitching_line": li, "position": np.round(Z[li] * scale + offset, 6).tolist(),
                     "index": f"{p}/{q}", "cone_angle_deg": round(float(np.rad2deg(c.theta)), 6)})
    data.setdefault("singularities", sing)
    # the contract's form (DESIGN.md §3): per cone its stitching line and its index as [p, q]
    data["closed"]["singularities"] = [{"line": s["stitching_line"], "index": [int(v) for v in s["index"].split("/")]}
                                       for s in sing]
    regions = []
    fractions = getattr(fld, "open_fractions", np.zeros(0))
    rims = open_rim_edges(data, np.asarray(fld.open_centres) * scale + offset, np.asarray(fld.open_radii) * scale,
                          2.0 * fld.scale * scale)
    for k, (c, r) in enumerate(zip(fld.open_centres, fld.open_radii, strict=True)):  # parts left open
        near = np.linalg.norm(np.asarray(cut.Y_closed) - c, axis=1) <= r + 2.0 * fld.scale
        share = float(fractions[k]) if len(fractions) == len(fld.open_radii) else float("nan")
        regions.append({"centre": np.round(c * scale + offset, 6).tolist(), "radius": round(float(r * scale), 6),
                        "area_fraction": round(share, 6),
                        "rim_stitching_lines": np.flatnonzero(near & bnd).tolist(), "rim_edges": rims[k]})
    if regions:
        data["open_regions"] = regions
        data["unsmocked"] = []  # open regions drop their cells from Y^c: no stitching line is left unsewn


def open_rim_edges(data: dict[str, Any], centres: np.ndarray, radii: np.ndarray, reach: float
                   ) -> list[list[list[int]]]:
    """The fabric edges on the rim of every part left open (centres (k, 3), radii (k,), millimetres).

    A rim edge is a side of one underlay or pleat face only and not a seam (on a closed surface the fabric's
    other free sides are seams); it goes to the opening whose rim ``|p − c_k| − r_k`` is nearest to its face's
    closed position ``p`` (the mean of the face's stitching lines' closed points), when that is within
    ``reach``. Returns, per opening, [p, q] pairs of fabric vertices."""
    fab = data["fabric"]
    centres = np.asarray(centres, dtype=np.float64).reshape(-1, 3)
    radii = np.asarray(radii, dtype=np.float64).reshape(-1)
    out: list[list[list[int]]] = [[] for _ in range(len(centres))]
    faces = [np.asarray(f, dtype=np.int64) for f in (*fab["underlay_faces"], *fab["pleat_faces"])]
    if not faces or not len(centres):
        return out
    line_of = np.full(len(fab["vertices"]), -1, dtype=np.int64)
    for i, line in enumerate(fab["stitching_lines"]):
        line_of[np.asarray(line, dtype=np.int64)] = i
    C = np.asarray(data["closed"]["vertices"], dtype=np.float64).reshape(-1, 3)
    size = np.array([len(f) for f in faces])
    flat = np.concatenate(faces)
    fid = np.repeat(np.arange(len(faces)), size)
    nxt = np.concatenate([np.roll(f, -1) for f in faces])
    E = np.sort(np.stack([flat, nxt], axis=1), axis=1)
    _, inv, cnt = np.unique(E, axis=0, return_inverse=True, return_counts=True)
    once = cnt[inv.ravel()] == 1
    seams = np.asarray(fab.get("seams", []), dtype=np.int64).reshape(-1, 2)
    if len(seams):
        S = {tuple(e) for e in np.sort(seams, axis=1).tolist()}
        once &= ~np.array([tuple(e) in S for e in E.tolist()])
    ln = line_of[flat]
    has = ln >= 0
    w = np.bincount(fid[has], minlength=len(faces)).astype(np.float64)
    pos: np.ndarray = np.stack([np.bincount(fid[has], weights=C[ln[has], a], minlength=len(faces))
                                for a in range(3)], axis=1).astype(np.float64)
    ok = w > 0
    pos[ok] = pos[ok] / w[ok, None]
    gap = np.linalg.norm(pos[:, None, :] - centres[None], axis=2) - radii[None]  # (faces, k)
    owner = np.argmin(gap, axis=1)
    inside = ok & (gap[np.arange(len(faces)), owner] <= reach)
    keep = np.flatnonzero(once & inside[fid])
    for e in keep:
        out[int(owner[fid[e]])].append([int(flat[e]), int(nxt[e])])
    return out


def open_rim_labels(V: np.ndarray, rim: list[list[int]]) -> list[np.ndarray]:
    """(2,) label positions for a part left open: one per connected run of its rim edges (the middle of the
    run's edge nearest the run's mean)."""
    if not rim:
        return []
    import scipy.sparse as sp
    from scipy.sparse.csgraph import connected_components

    R = np.asarray(rim, dtype=np.int64)
    n = len(V)
    g = sp.coo_matrix((np.ones(len(R)), (R[:, 0], R[:, 1])), shape=(n, n))
    _, comp = connected_components(g, directed=False)
    mid = 0.5 * (V[R[:, 0]] + V[R[:, 1]])
    out = []
    for c in np.unique(comp[R[:, 0]]):
        m = mid[comp[R[:, 0]] == c]
        out.append(m[int(np.argmin(np.linalg.norm(m - m.mean(axis=0), axis=1)))])
    return out


def _add_seams(data: dict[str, Any], pipe: Any) -> None:
    """A design tiled across seams: the ghost parts of its lines (each a line of its own, with its line's
    closed point, so no stitch spans the fabric across a seam), closed faces over those stitching lines, and
    the seam chains (``edges``: indices into ``fabric.seams``; ``side`` 0 is the first edge of each pair)."""
    cut = pipe.cut
    pt = cut.tangram
    parts, part_line = cut.seam_data.parts, cut.seam_data.part_line
    L = pt.n_lines
    stitch_of = pt.vertex_line.copy()
    for k, part in enumerate(parts):
        stitch_of[part] = L + k
    fab, closed = data["fabric"], data["closed"]
    fab["stitching_lines"] += [p.tolist() for p in parts]
    closed["vertices"] += [closed["vertices"][int(a)] for a in part_line]
    closed["faces"] = stitch_of[pt.underlay_triangles].tolist()
    fab["seam_chains"] = cut.seam_data.as_json()


def closed_points(pipe: Any) -> np.ndarray:
    """(L, 3) — the closed points the optimized fabric realises (the cut's when optimize kept them)."""
    Z = getattr(pipe.optimize, "Y_closed", None)
    return np.asarray(pipe.cut.Y_closed if Z is None else Z)


def e_shape_from_pattern(data: dict[str, Any]) -> float:
    """Recompute E_shape (Eq. 2) from a ``pattern.json`` alone."""
    V = np.asarray(data["fabric"]["vertices"], dtype=np.float64)
    E = np.asarray(data["fabric"]["underlay_edges"], dtype=np.int64)
    line_of = np.full(len(V), -1, dtype=np.int64)
    for k, line in enumerate(data["fabric"]["stitching_lines"]):
        line_of[line] = k
    C = np.asarray(data["closed"]["vertices"], dtype=np.float64)
    e = np.linalg.norm(V[E[:, 1]] - V[E[:, 0]], axis=1)
    t = np.linalg.norm(C[line_of[E[:, 1]]] - C[line_of[E[:, 0]]], axis=1)
    return float(np.sum((e / t - 1) ** 2))


def pattern_svg(data: dict[str, Any], title: str = "") -> str:
    """True-scale SVG (millimetres) of the stitching pattern: lines with their points and numbers, the
    underlay edges faintly, a 50 mm check square and a title."""
    V = np.asarray(data["fabric"]["vertices"], dtype=np.float64)
    lines = data["fabric"]["stitching_lines"]
    margin, head = 15.0, 22.0
    W = float(V[:, 0].max()) + 2 * margin
    sq = 50.0
    H = float(V[:, 1].max()) + 2 * margin + head + sq + 10

    top = V[:, 1].max()

    def P(p: np.ndarray) -> tuple[float, float]:  # y up in the pattern, down in SVG
        return margin + float(p[0]), head + margin + float(top - p[1])

    Q = np.stack([margin + V[:, 0], head + margin + (top - V[:, 1])], axis=1).tolist()  # P of every vertex

    spacing = float(np.median(np.linalg.norm(V[np.asarray(data["fabric"]["underlay_edges"])[:, 1]]
                                             - V[np.asarray(data["fabric"]["underlay_edges"])[:, 0]], axis=1)))
    r = max(0.35, min(1.2, 0.12 * spacing))
    fs = max(1.2, min(4.0, 0.35 * spacing))
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W:.2f}mm" height="{H:.2f}mm" '
           f'viewBox="0 0 {W:.3f} {H:.3f}">', '<rect width="100%" height="100%" fill="white"/>',
           f'<text x="{margin}" y="{margin}" font-family="sans-serif" font-size="6"'
           + (' fill="#c00000" font-weight="bold"' if data.get("converged") is False else "")
           + f'>{html.escape(title)}</text>']
    E = np.asarray(data["fabric"]["underlay_edges"], dtype=np.int64)
    d = " ".join(f"M{Q[a][0]:.3f},{Q[a][1]:.3f} L{Q[b][0]:.3f},{Q[b][1]:.3f}" for a, b in E.tolist())
    out.append(f'<path d="{d}" stroke="#9bbbe0" stroke-width="0.15" fill="none"/>')
    for k, line in enumerate(lines):
        pts = [Q[i] for i in line]
        out.append('<polyline points="' + " ".join(f"{x:.3f},{y:.3f}" for x, y in pts)
                   + f'" stroke="#111" stroke-width="{0.4 * r:.3f}" fill="none" stroke-linecap="round"/>')
        out.append("".join(f'<circle cx="{x:.3f}" cy="{y:.3f}" r="{r:.3f}" fill="#111"/>' for x, y in pts))
        cx = float(np.mean([p[0] for p in pts]))
        cy = float(np.mean([p[1] for p in pts]))
        out.append(f'<text x="{cx + r:.3f}" y="{cy - r:.3f}" font-family="sans-serif" font-size="{fs:.2f}" '
                   f'fill="#b0002a">{k + 1}</text>')
    for k, ((i, j), (a, b)) in enumerate(data["fabric"].get("seams", [])):
        for (p, q), tag in (((i, j), "a"), ((a, b), "b")):
            (x1, y1), (x2, y2) = P(V[p]), P(V[q])
            out.append(f'<line x1="{x1:.3f}" y1="{y1:.3f}" x2="{x2:.3f}" y2="{y2:.3f}" stroke="#c00000" '
                       'stroke-width="0.5"/>')
            out.append(f'<text x="{(x1 + x2) / 2:.3f}" y="{(y1 + y2) / 2:.3f}" font-family="sans-serif" '
                       f'font-size="{fs:.2f}" fill="#c00000">S{k + 1}{tag}</text>')
    for k, reg in enumerate(data.get("open_regions", [])):  # parts left open: the rim, dashed, and a label
        rim = reg.get("rim_edges", [])
        d = " ".join(f"M{P(V[a])[0]:.3f},{P(V[a])[1]:.3f} L{P(V[b])[0]:.3f},{P(V[b])[1]:.3f}" for a, b in rim)
        if d:
            out.append(f'<path d="{d}" stroke="#1a7f37" stroke-width="0.8" stroke-dasharray="2,1" fill="none"/>')
        for x, y in (P(m) for m in open_rim_labels(V, rim)):
            out.append(f'<text x="{x:.3f}" y="{y:.3f}" font-family="sans-serif" font-size="{1.2 * fs:.2f}" '
                       f'fill="#1a7f37" font-weight="bold">O{k + 1} leave open</text>')
    y0 = H - margin - sq + 5
    out.append(f'<rect x="{margin}" y="{y0:.3f}" width="{sq}" height="{sq}" fill="none" stroke="#000" '
               'stroke-width="0.3"/>')
    out.append(f'<text x="{margin + sq + 4}" y="{y0 + sq / 2:.3f}" font-family="sans-serif" font-size="4">'
               "50 mm check square: measure it after printing</text>")
    out.append("</svg>")
    return "\n".join(out)


def closed_obj_text(data: dict[str, Any]) -> str:
    C = data["closed"]["vertices"]
    F = data["closed"]["faces"]
    lines = [f"# smocknb closed Tangram: one vertex per stitching line, millimetres ({clean_text(data['pattern'])})"]
    lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in C]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in F]
    # a stitching line on no underlay face still gets its closed edges, as OBJ line elements, so that no
    # vertex of the file is unreferenced
    in_face = np.zeros(len(C), dtype=bool)
    if len(F):
        in_face[np.asarray(F, dtype=np.int64).ravel()] = True
    if not in_face.all():
        line_of = np.full(len(data["fabric"]["vertices"]), -1, dtype=np.int64)
        for k, ln in enumerate(data["fabric"]["stitching_lines"]):
            line_of[ln] = k
        E = line_of[np.asarray(data["fabric"]["underlay_edges"], dtype=np.int64).reshape(-1, 2)]
        E = np.unique(np.sort(E[(E >= 0).all(axis=1) & ~in_face[E].all(axis=1)], axis=1), axis=0)
        lines += [f"l {a + 1} {b + 1}" for a, b in E]
        # a line on no underlay edge either (a broken design) is a point element: still referenced
        in_face[E.ravel()] = True
        lines += [f"p {a + 1}" for a in np.flatnonzero(~in_face)]
    return "\n".join(lines) + "\n"


def write_design(pipe: Any, out: str | Path, size_mm: float, paper: str = "a4", force: bool = False,
                 inputs: Iterable[str | Path] = ()) -> dict[str, Any]:
    """Write the design files of a pipeline run to ``optimize`` (and ``preview``) into the folder ``out``.

    The files are written into a temporary folder beside ``out`` and moved into place when all are written
    (:class:`smocknb.outdir.OutputFolder`: a previous smocknb output is replaced as a whole, another
    non-empty folder is refused unless ``force``, an input inside ``out`` is refused). Returns the report;
    its key ``_folder`` is the folder written (not stored in report.json)."""
    from . import limits
    from .outdir import OutputFolder

    limits.check_size_mm(size_mm)
    state = pipe.status().get("optimize")
    if state not in ("ready", "stopped"):  # a parameter changed after optimize ran: its results are out of date
        raise SmockError(f"the design's optimize stage is {state}, so there is no up-to-date pattern to write; "
                         "run pipe.run(until='optimize') (or 'preview') first.")
    folder = OutputFolder(out, inputs=inputs, force=force)
    with folder as tmp:
        report = _write_design_files(pipe, tmp, size_mm, paper)
    report["_folder"] = str(folder.path)
    return report


def _write_design_files(pipe: Any, out: Path, size_mm: float, paper: str) -> dict[str, Any]:
    mesh = pipe.target()
    scale = mm_per_unit(mesh.V, size_mm)
    data = pattern_dict(pipe, scale)
    from .printing import sewing_sheet_html, tiled_pdf

    V = np.asarray(data["fabric"]["vertices"])
    w, h = np.ptp(V, axis=0)
    name = clean_text(pipe.pattern.name)
    title = (f"smocknb · {name} · {len(data['fabric']['stitching_lines'])} stitching lines · "
             f"fabric {w:.0f} × {h:.0f} mm · smocked size {size_mm:g} mm")
    warning = not_converged_banner(pipe)
    if warning:
        title = warning + " · " + title
    bare = low_coverage_banner(pipe)
    if bare:
        title = bare + " · " + title
    plain = title.replace("·", "-").replace("×", "x")
    pdf = tiled_pdf(data, paper=paper, title=plain)  # checks the page limit first
    (out / "pattern.json").write_text(_dumps(data, separators=(",", ":")), encoding="utf-8")
    (out / "pattern.svg").write_text(pattern_svg(data, title), encoding="utf-8")
    (out / "pattern.pdf").write_bytes(pdf)
    (out / "pattern_single_page.pdf").write_bytes(pattern_pdf(data, plain))
    (out / "pattern.dxf").write_text(pattern_dxf(data), encoding="ascii")
    (out / "closed.obj").write_text(closed_obj_text(data), encoding="utf-8")
    report = design_report(pipe, scale, data)
    if getattr(pipe.cut, "seamless", False):
        report.update(seamless_report(pipe))
    report["smocked_size_mm"] = size_mm
    if warning:
        report["not_converged"] = warning
    if bare:
        report["low_coverage"] = bare
    verdict = pipe.verdict()
    report["usable"] = bool(verdict.usable)
    if not verdict.usable:  # what a script tests: usable, why not, and the line count that covers the surface
        report["unusable_reason"] = verdict.reason
        if verdict.reason == "low coverage":
            report["remedy_lines"] = verdict.lines
            report["remedy_coverage"] = verdict.lines_coverage
    (out / "sewing_sheet.html").write_text(sewing_sheet_html(data, report), encoding="utf-8")
    if pipe.preview is not None and pipe.status()["preview"] == "ready":
        write_preview(pipe.preview, out, scale, f"smocknb preview · {name} on {clean_text(mesh.name)}",
                      offset=world_offset(mesh, scale))
        report["preview"] = pipe.preview.metrics
        report["preview_vertices"] = pipe.preview.metrics["vertices"]
    report = json_safe(report)
    (out / "report.json").write_text(json.dumps(report, indent=2, allow_nan=False), encoding="utf-8")
    return report


def write_preview(prev: Any, out: Path, scale: float, title: str, offset: Any = None) -> None:
    """preview.obj, preview.glb and a self-contained preview.html, in millimetres, in the mesh's frame
    (``offset``, (3,) mm, shifts a normalised mesh's points back)."""
    from .glb import glb_bytes
    from .mesh import save_obj
    from .viewer import mesh_html

    V, F = referenced_only(np.asarray(prev.V) * scale, np.asarray(prev.F))
    if offset is not None:
        V = V + np.asarray(offset, dtype=np.float64)
    title = clean_text(title, 200)
    save_obj(out / "preview.obj", V, F, header=title + " (millimetres)")
    (out / "preview.glb").write_bytes(glb_bytes(V, F, name="preview"))
    (out / "preview.html").write_text(mesh_html(V, F, title), encoding="utf-8")


def referenced_only(V: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(V', F') without the vertices that no face uses (F re-indexed)."""
    used = np.zeros(len(V), dtype=bool)
    used[F.ravel()] = True
    if used.all():
        return V, F
    new = np.cumsum(used) - 1
    return V[used], new[F]


def low_coverage_banner(pipe: Any) -> str:
    """One line saying that a converged design covers less than ``MIN_COVERAGE`` of the surface and is not
    usable as it is, with a line count that covers it (:meth:`Pipeline.verdict`); '' otherwise (a design
    that did not converge has its own banner)."""
    v = pipe.verdict()
    if v is None or v.reason != "low coverage":
        return ""
    head, rest = v.text("run again with --lines ").split(":", 1)
    return f"NOT USABLE: {head.upper()}:{rest}"


def not_converged_banner(pipe: Any) -> str:
    """One line saying why a design is not usable as a shaped piece ('' when it converged)."""
    opt = pipe.optimize
    if opt.converged:
        return ""
    why = []
    if opt.E_shape >= opt.params.tolerance:
        why.append(f"E_shape {opt.E_shape:.2g} > tolerance {opt.params.tolerance:g}")
    v = opt.validity
    if v is not None and not v.valid:
        why.append(f"tangled fabric: {100 * v.overlap_fraction:.2g}% overlap, "
                   f"{v.stitch_crossings + v.stitch_edge_crossings} crossings, {v.flipped} flips")
    if opt.stopped:
        why.append("stopped early")
    if getattr(opt, "stall", ""):  # a seamless design: where E_shape stalls and what to try
        why.append(opt.stall)
    if getattr(opt, "advice", ""):  # a translational one: why it missed the tolerance (coarse mesh, bracing)
        why.append(opt.advice)
    from .stages.seamless_optimize import SEAM_TOLERANCE

    mism = getattr(opt, "seam_mismatch", None)  # a seamless design whose seam sides differ in length
    if mism is not None and mism > SEAM_TOLERANCE:
        why.append(f"the sides of a seam differ in length by {mism:.2%} (tolerance {SEAM_TOLERANCE:.0%})")
    edge = getattr(opt, "edge_mismatch", None)
    if edge is not None and edge > SEAM_TOLERANCE:
        why.append(f"two twin seam edges differ in length by {edge:.2%} (tolerance {SEAM_TOLERANCE:.0%})")
    if not why:
        why.append("the optimizer did not reach its stopping test")
    return "NOT CONVERGED: " + "; ".join(why) + " - this pattern will not take the target shape"


def max_pleat_error_deg(pipe: Any) -> float:
    """Largest deviation (degrees) of a pleat-face corner angle from the unit pattern's (E_pleat, Eq. 3)."""
    op = pipe.open
    if len(op.pleat_angles) == 0:
        return 0.0
    from .whole import _angles

    d = _angles(np.asarray(pipe.optimize.Y_open), op.pleat_angles) - op.pleat_rest
    return float(np.degrees(np.abs(np.mod(d + np.pi, 2 * np.pi) - np.pi).max()))


def seamless_report(pipe: Any) -> dict[str, Any]:
    """What a seamless design adds to ``report.json``: E_seam, seam mismatches, pieces, cones."""
    opt, cut = pipe.optimize, pipe.cut
    return {"E_seam": getattr(opt, "E_seam", None), "seam_length_mismatch": getattr(opt, "seam_mismatch", None),
            "seam_edge_mismatch": getattr(opt, "edge_mismatch", None), "fabric_pieces": cut.n_pieces,
            "seam_chains": len(cut.seam_data.chains), "seam_pairs": len(cut.seams),
            "singularities": [f"{c.index[0]}/{c.index[1]}" for c in cut.design.cut.cones]}


def design_report(pipe: Any, scale: float, data: dict[str, Any]) -> dict[str, Any]:
    opt, cut, fld = pipe.optimize, pipe.cut, pipe.field
    V = np.asarray(data["fabric"]["vertices"])
    return {
        "pattern": pipe.pattern.name,
        "mesh": pipe.target().name,
        "topology": pipe.target().topology(),
        "mesh_cleaning": dict(pipe.target().cleaning),  # welded vertices, removed faces, re-wound faces
        "E_shape": opt.E_shape,
        "E_pleat": opt.E_pleat,
        "converged": opt.converged,
        "outer_iterations": opt.iterations,
        "flipped_underlay_triangles": opt.flipped,
        "max_pleat_error_deg": max_pleat_error_deg(pipe),
        "overlap_area": (opt.validity.overlap_fraction if opt.validity is not None else None),
        "overlap_area_mm2": (opt.validity.overlap_area * scale * scale if opt.validity is not None else None),
        "stitch_crossings": (opt.validity.stitch_crossings + opt.validity.stitch_edge_crossings
                             if opt.validity is not None else None),
        "stitching_lines": cut.n_lines,
        "coverage": cut.coverage,
        "mm_per_unit": scale / float(getattr(pipe.target(), "unit", 1.0)),
        "fabric_size_mm": np.round(np.ptp(V, axis=0), 3).tolist(),
        "distortion": fld.distortion.as_dict(),
        # the field's alignment ('auto' resolved) and its rotation from the canonical orientation; with the
        # curvature alignment, the RMS angle left between the tiling and the principal curvature directions
        "field_alignment": str(getattr(fld, "align", "none")),
        "field_rotation_deg": (round(float(np.rad2deg(fld.rotation)), 4) + 0.0  # no -0.0
                               if np.isfinite(getattr(fld, "rotation", np.nan)) else None),
        "curvature_misalignment_deg": (round(float(fld.misalignment), 3)
                                       if np.isfinite(getattr(fld, "misalignment", np.nan)) else None),
        "timings_s": {k: round(v, 4) for k, v in pipe.timings.items()},
        "preview_vertices": None,
        # the field's symmetry as the design used it: a rotational (RESCH) pattern's own N, whatever the parameter
        "params": {k: (int(getattr(pipe.closing, "symmetry", v)) if k == "field__symmetry" else v)
                   for k, v in pipe.get_params().items()},
    }


# ---------------------------------------------------------------------- PDF and DXF (single sheet, true scale)

PT_PER_MM = 72.0 / 25.4


def _sheet(data: dict[str, Any], margin: float = 15.0) -> tuple[np.ndarray, float, float]:
    V = np.asarray(data["fabric"]["vertices"], dtype=np.float64)
    return V + margin, float(V[:, 0].max() + 2 * margin), float(V[:, 1].max() + 2 * margin + 60.0)


def pattern_pdf(data: dict[str, Any], title: str = "") -> bytes:
    """One true-scale PDF page holding the whole pattern (points, lines, numbers, a 50 mm check square).
    Lengths are millimetres converted to PDF points (1 mm = 72/25.4 pt)."""
    V, W, H = _sheet(data)
    s = PT_PER_MM
    ops = ["0.1 0.1 0.1 RG 0.1 0.1 0.1 rg 0.3 w 1 J 1 j"]
    r = 0.6
    for k, line in enumerate(data["fabric"]["stitching_lines"]):
        P = V[line] * s
        ops.append(f"{P[0, 0]:.2f} {P[0, 1]:.2f} m " + " ".join(f"{x:.2f} {y:.2f} l" for x, y in P[1:]) + " S")
        for x, y in P:  # a small filled square per stitch point (exact position at its centre)
            ops.append(f"{x - r * s / 2:.2f} {y - r * s / 2:.2f} {r * s:.2f} {r * s:.2f} re f")
        c = P.mean(axis=0)
        ops.append(f"BT /F1 4 Tf {c[0] + 1.5:.2f} {c[1] + 1.5:.2f} Td ({k + 1}) Tj ET")
    y0 = (V[:, 1].max() + 15.0) * s
    ops.append(f"0.5 w {15 * s:.2f} {y0:.2f} {50 * s:.2f} {50 * s:.2f} re S")
    ops.append(f"BT /F1 9 Tf {70 * s:.2f} {y0 + 25 * s:.2f} Td (50 mm check square) Tj ET")
    from .printing import _esc

    safe = _esc(title)
    ops.append(f"BT /F1 12 Tf {15 * s:.2f} {(H - 12) * s:.2f} Td ({safe}) Tj ET")
    content = "\n".join(ops).encode("latin-1")
    objs = [
        b"<< /Type /Catalog /Pages 2 0 R >>",
        b"<< /Type /Pages /Kids [3 0 R] /Count 1 >>",
        (f"<< /Type /Page /Parent 2 0 R /MediaBox [0 0 {W * s:.2f} {H * s:.2f}] /Contents 4 0 R "
         "/Resources << /Font << /F1 5 0 R >> >> >>").encode(),
        b"<< /Length " + str(len(content)).encode() + b" >>\nstream\n" + content + b"\nendstream",
        b"<< /Type /Font /Subtype /Type1 /BaseFont /Helvetica >>",
    ]
    from .printing import pdf_bytes

    return pdf_bytes(objs)


def piece_outlines(data: dict[str, Any], V: np.ndarray) -> np.ndarray:
    """(e, 2, 2) — rim segments of the fabric pieces (sides of one underlay or pleat face only) of a seamless
    design (``fabric.pieces`` present); empty otherwise."""
    fab = data["fabric"]
    if "pieces" not in fab:
        return np.zeros((0, 2, 2))
    faces = [np.asarray(f, dtype=np.int64) for f in fab["underlay_faces"]] + \
        [np.asarray(f, dtype=np.int64) for f in fab["pleat_faces"]]
    if not faces:
        return np.zeros((0, 2, 2))
    a = np.concatenate(faces)
    b = np.concatenate([np.roll(f, -1) for f in faces])
    E = np.sort(np.stack([a, b], axis=1), axis=1)
    u, c = np.unique(E, axis=0, return_counts=True)
    rim = u[c == 1]
    return np.stack([V[rim[:, 0]], V[rim[:, 1]]], axis=1)


def pattern_dxf(data: dict[str, Any]) -> str:
    """DXF (R12, millimetres) with layers STITCH_POINTS (a point per stitch), STITCH_LINES, NUMBERS, CUT (the
    fabric outline rectangle with the margin) and SEAMS (edges to sew together, labelled on both sides)."""
    V, W, _H = _sheet(data)
    out = ["0", "SECTION", "2", "HEADER", "9", "$ACADVER", "1", "AC1009", "0", "ENDSEC",
           "0", "SECTION", "2", "TABLES", "0", "TABLE", "2", "LAYER", "70", "5"]
    for name, color in (("STITCH_POINTS", 1), ("STITCH_LINES", 7), ("NUMBERS", 3), ("CUT", 5), ("SEAMS", 6)):
        out += ["0", "LAYER", "2", name, "70", "0", "62", str(color), "6", "CONTINUOUS"]
    out += ["0", "ENDTAB", "0", "ENDSEC", "0", "SECTION", "2", "ENTITIES"]
    for k, line in enumerate(data["fabric"]["stitching_lines"]):
        P = V[line]
        Pl = P.tolist()  # Python floats format faster than numpy scalars, to the same text
        for (x1, y1), (x2, y2) in zip(Pl[:-1], Pl[1:], strict=True):
            out += ["0", "LINE", "8", "STITCH_LINES", "10", f"{x1:.4f}", "20", f"{y1:.4f}", "30", "0",
                    "11", f"{x2:.4f}", "21", f"{y2:.4f}", "31", "0"]
        for x, y in Pl:
            out += ["0", "POINT", "8", "STITCH_POINTS", "10", f"{x:.4f}", "20", f"{y:.4f}", "30", "0"]
        c = P.mean(axis=0)
        out += ["0", "TEXT", "8", "NUMBERS", "10", f"{c[0] + 1:.4f}", "20", f"{c[1] + 1:.4f}", "30", "0",
                "40", "2.0", "1", str(k + 1)]
    for k, ((i, j), (a, b)) in enumerate(data["fabric"].get("seams", [])):
        for (p, q), tag in (((i, j), "a"), ((a, b), "b")):
            (x1, y1), (x2, y2) = V[p], V[q]
            out += ["0", "LINE", "8", "SEAMS", "10", f"{x1:.4f}", "20", f"{y1:.4f}", "30", "0",
                    "11", f"{x2:.4f}", "21", f"{y2:.4f}", "31", "0",
                    "0", "TEXT", "8", "SEAMS", "10", f"{(x1 + x2) / 2:.4f}", "20", f"{(y1 + y2) / 2:.4f}", "30", "0",
                    "40", "2.0", "1", f"S{k + 1}{tag}"]
    for (x1, y1), (x2, y2) in piece_outlines(data, V).tolist():  # seamless designs: cut every piece along its rim
        out += ["0", "LINE", "8", "CUT", "10", f"{x1:.4f}", "20", f"{y1:.4f}", "30", "0",
                "11", f"{x2:.4f}", "21", f"{y2:.4f}", "31", "0"]
    w, h = W, float(V[:, 1].max() + 15.0)
    for (x1, y1), (x2, y2) in [((0, 0), (w, 0)), ((w, 0), (w, h)), ((w, h), (0, h)), ((0, h), (0, 0))]:
        out += ["0", "LINE", "8", "CUT", "10", f"{x1:.4f}", "20", f"{y1:.4f}", "30", "0",
                "11", f"{x2:.4f}", "21", f"{y2:.4f}", "31", "0"]
    out += ["0", "ENDSEC", "0", "EOF"]
    return "\n".join(out) + "\n"
