"""Print-ready PDF: the true-scale pattern tiled over A4 or Letter pages with overlaps, page labels,
alignment marks and a 50 mm check square on every page; stitching lines with their points, numbers and the
stitching order inside each line; optionally the faint underlay grid; seams (when present) with their seam
allowance and matching labels on both sides.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .errors import SmockError, clean_text

PT = 72.0 / 25.4  # PDF points per millimetre
PAPERS = {"a4": (210.0, 297.0), "letter": (215.9, 279.4)}


def _esc(s: str) -> str:
    s = clean_text(s, 300).encode("latin-1", "replace").decode("latin-1")
    return s.replace("\\", "\\\\").replace("(", "\\(").replace(")", "\\)")


def _pattern_ops(data: dict[str, Any], grid: bool, allowance: float) -> list[str]:
    """Drawing operators of the whole pattern in millimetres (the page applies the scale to points)."""
    V = np.asarray(data["fabric"]["vertices"], dtype=np.float64)
    E = np.asarray(data["fabric"]["underlay_edges"], dtype=np.int64).reshape(-1, 2)
    lines = data["fabric"]["stitching_lines"]
    spacing = float(np.median(np.linalg.norm(V[E[:, 1]] - V[E[:, 0]], axis=1))) if len(E) else 5.0
    r = max(0.35, min(1.0, 0.1 * spacing))
    ops = ["1 J 1 j"]
    if grid and len(E):
        ops.append("0.75 0.82 0.92 RG 0.12 w")
        Vl = V.tolist()  # Python floats format faster than numpy scalars, to the same text
        ops += [f"{Vl[a][0]:.3f} {Vl[a][1]:.3f} m {Vl[b][0]:.3f} {Vl[b][1]:.3f} l S" for a, b in E.tolist()]
    ops.append("0.07 0.07 0.07 RG 0.07 0.07 0.07 rg")
    ops.append(f"{0.35 * r:.3f} w")
    fs = max(1.6, min(3.5, 0.3 * spacing))
    for k, line in enumerate(lines):
        P = V[line]
        Pl = P.tolist()
        ops.append(f"{P[0, 0]:.3f} {P[0, 1]:.3f} m " + " ".join(f"{x:.3f} {y:.3f} l" for x, y in Pl[1:]) + " S")
        for x, y in Pl:  # a disc per stitch point (four Bézier arcs)
            c = 0.5523 * r
            ops.append(f"{x + r:.3f} {y:.3f} m {x + r:.3f} {y + c:.3f} {x + c:.3f} {y + r:.3f} {x:.3f} {y + r:.3f} c "
                       f"{x - c:.3f} {y + r:.3f} {x - r:.3f} {y + c:.3f} {x - r:.3f} {y:.3f} c "
                       f"{x - r:.3f} {y - c:.3f} {x - c:.3f} {y - r:.3f} {x:.3f} {y - r:.3f} c "
                       f"{x + c:.3f} {y - r:.3f} {x + r:.3f} {y - c:.3f} {x + r:.3f} {y:.3f} c f")
        cx, cy = P.mean(axis=0)
        ops.append(f"0.69 0 0.16 rg BT /F1 {fs:.2f} Tf {cx + r:.3f} {cy + r:.3f} Td ({k + 1}) Tj ET 0.07 0.07 0.07 rg")
        # stitching order: a small index beside every point
        for m, (x, y) in enumerate(Pl, start=1):
            ops.append(f"BT /F1 {0.55 * fs:.2f} Tf {x - 2.2 * r:.3f} {y - 2.4 * r:.3f} Td ({m}) Tj ET")
    seams = data["fabric"].get("seams", [])
    for k, ((i, j), (a, b)) in enumerate(seams):
        for (p, q), tag in (((i, j), "a"), ((a, b), "b")):
            A, B = V[p], V[q]
            d = B - A
            nrm = np.array([-d[1], d[0]]) / max(float(np.linalg.norm(d)), 1e-12)
            ops.append(f"0.8 0 0 RG 0.4 w {A[0]:.3f} {A[1]:.3f} m {B[0]:.3f} {B[1]:.3f} l S")
            A2, B2 = A + allowance * nrm, B + allowance * nrm
            ops.append(f"[1 1] 0 d 0.2 w {A2[0]:.3f} {A2[1]:.3f} m {B2[0]:.3f} {B2[1]:.3f} l S [] 0 d")
            M = (A + B) / 2 + 0.5 * allowance * nrm
            ops.append(f"0.8 0 0 rg BT /F1 2.5 Tf {M[0]:.3f} {M[1]:.3f} Td (S{k + 1}{tag}) Tj ET 0.07 0.07 0.07 rg")
    from .export import open_rim_labels

    for k, reg in enumerate(data.get("open_regions", [])):  # parts left open: the rim, dashed, and a label
        rim = reg.get("rim_edges", [])
        if rim:
            ops.append("0.10 0.50 0.22 RG 0.6 w [2 1] 0 d "
                       + " ".join(f"{V[a, 0]:.3f} {V[a, 1]:.3f} m {V[b, 0]:.3f} {V[b, 1]:.3f} l" for a, b in rim)
                       + " S [] 0 d 0.07 0.07 0.07 RG")
        for x, y in open_rim_labels(V, rim):
            ops.append(f"0.10 0.50 0.22 rg BT /F1 3 Tf {x:.3f} {y:.3f} Td (O{k + 1} leave open) Tj ET "
                       "0.07 0.07 0.07 rg")
    return ops


def tiled_pdf(data: dict[str, Any], paper: str = "a4", margin: float = 12.0, overlap: float = 15.0,
              grid: bool = True, title: str = "", allowance: float = 10.0) -> bytes:
    """The pattern at true scale on as many ``paper`` pages as it needs (returns the PDF bytes)."""
    key = paper.lower()
    if key not in PAPERS:
        raise SmockError(f"paper must be one of {', '.join(PAPERS)}; got '{paper}'.")
    V = np.asarray(data["fabric"]["vertices"], dtype=np.float64)
    border = 8.0
    lo = V.min(axis=0) - border
    hi = V.max(axis=0) + border
    ext = hi - lo
    best = None
    for pw, ph in (PAPERS[key], PAPERS[key][::-1]):
        aw, ah = pw - 2 * margin, ph - 2 * margin
        sx, sy = aw - overlap, ah - overlap
        cols = max(1, math.ceil((ext[0] - overlap) / sx))
        rows = max(1, math.ceil((ext[1] - overlap) / sy))
        if best is None or cols * rows < best[0]:
            best = (cols * rows, pw, ph, aw, ah, sx, sy, cols, rows)
    assert best is not None
    n_pages, pw, ph, aw, ah, sx, sy, cols, rows = best
    from .limits import check_pages

    check_pages(n_pages)
    form = "\n".join(_pattern_ops(data, grid, allowance)).encode("latin-1")
    objs: list[bytes] = [b"", b""]  # catalog, pages: filled in below
    font_id = 3
    form_id = 4
    objs.append(b"<< /Type /Font /Subtype /Type1 /BaseFont /Helvetica >>")
    objs.append(b"<< /Type /XObject /Subtype /Form /BBox [-100000 -100000 100000 100000] /Resources << /Font << /F1 3 0 R"
                b" >> >> /Length " + str(len(form)).encode() + b" >>\nstream\n" + form + b"\nendstream")
    page_ids = []
    k = 0
    for r in range(rows):
        for c in range(cols):
            k += 1
            ox, oy = lo[0] + c * sx, lo[1] + (rows - 1 - r) * sy  # pattern mm at the printable area's corner
            ops = ["q", f"{margin * PT:.3f} {margin * PT:.3f} {aw * PT:.3f} {ah * PT:.3f} re W n",
                   f"{PT:.6f} 0 0 {PT:.6f} {(margin - ox) * PT:.3f} {(margin - oy) * PT:.3f} cm", "/P1 Do", "Q"]
            # alignment marks where the next page's area begins (they fall in the overlap of both pages)
            ops.append("0 0 0 RG 0.4 w")
            for mx in (margin, margin + aw - overlap, margin + overlap, margin + aw):
                for my in (margin, margin + ah - overlap, margin + overlap, margin + ah):
                    if mx in (margin, margin + aw) and my in (margin, margin + ah):
                        continue
                    X, Y = mx * PT, my * PT
                    ops.append(f"{X - 8:.2f} {Y:.2f} m {X + 8:.2f} {Y:.2f} l {X:.2f} {Y - 8:.2f} m {X:.2f} {Y + 8:.2f} l S")
            # 50 mm check square inside the printable area, lower left
            ops.append(f"0.5 w {(margin + 3) * PT:.3f} {(margin + 3) * PT:.3f} {50 * PT:.3f} {50 * PT:.3f} re S")
            ops.append(f"0 0 0 rg BT /F1 7 Tf {(margin + 5) * PT:.3f} {(margin + 5) * PT:.3f} Td (50 mm) Tj ET")
            label = f"{title}  -  row {r + 1} of {rows}, column {c + 1} of {cols}  -  page {k} of {n_pages}"
            ops.append(f"BT /F1 8 Tf {margin * PT:.3f} {(ph - margin * 0.6) * PT:.3f} Td ({_esc(label)}) Tj ET")
            ops.append(f"BT /F1 6 Tf {margin * PT:.3f} {margin * 0.4 * PT:.3f} Td (Print at 100 %. Overlap "
                       f"{overlap:g} mm: align the crosses of neighbouring pages, then tape.) Tj ET")
            content = "\n".join(ops).encode("latin-1")
            cid = len(objs) + 1
            objs.append(b"<< /Length " + str(len(content)).encode() + b" >>\nstream\n" + content + b"\nendstream")
            pid = len(objs) + 1
            objs.append((f"<< /Type /Page /Parent 2 0 R /MediaBox [0 0 {pw * PT:.3f} {ph * PT:.3f}] /Contents {cid} 0 R "
                         f"/Resources << /Font << /F1 {font_id} 0 R >> /XObject << /P1 {form_id} 0 R >> >> >>").encode())
            page_ids.append(pid)
    objs[0] = b"<< /Type /Catalog /Pages 2 0 R >>"
    objs[1] = (f"<< /Type /Pages /Kids [{' '.join(f'{p} 0 R' for p in page_ids)}] /Count {len(page_ids)} >>").encode()
    return pdf_bytes(objs)


def pdf_bytes(objs: list[bytes]) -> bytes:
    """A PDF file from its numbered objects (object 1 is the catalog), with the cross-reference table."""
    out = bytearray(b"%PDF-1.4\n")
    offsets = []
    for i, o in enumerate(objs, start=1):
        offsets.append(len(out))
        out += f"{i} 0 obj\n".encode() + o + b"\nendobj\n"
    xref = len(out)
    out += f"xref\n0 {len(objs) + 1}\n0000000000 65535 f \n".encode()
    out += b"".join(f"{o:010d} 00000 n \n".encode() for o in offsets)
    out += f"trailer\n<< /Size {len(objs) + 1} /Root 1 0 R >>\nstartxref\n{xref}\n%%EOF\n".encode()
    return bytes(out)


def seam_list_html(data: dict[str, Any]) -> str:
    """Rows listing, for a seamless design, every seam (its pair labels, the pieces it joins, its rotation) in
    sewing order: seams first, in chain order; empty for other designs."""
    import html

    fab = data["fabric"]
    if "pieces" not in fab:
        return ""
    pieces = fab["pieces"]
    seams = fab.get("seams", [])
    out = []
    step = 0
    for ch in fab.get("seam_chains", []):
        if ch["side"] != 0 or not ch["edges"]:
            continue
        step += 1
        first, last = ch["edges"][0] + 1, ch["edges"][-1] + 1
        (i, _j), (k, _l) = seams[ch["edges"][0]]
        where = f"piece {pieces[i] + 1}" + ("" if pieces[i] == pieces[k] else f" to piece {pieces[k] + 1}")
        out.append(f"<tr><th>step {step}: seam</th><td>{html.escape(f'S{first}a–S{last}a to S{first}b–S{last}b')}"
                   f" ({html.escape(where)}, turned {ch['rotation_deg']:.0f}°)</td></tr>")
    if out:
        out.append(f"<tr><th>step {step + 1}</th><td>smock the stitching lines</td></tr>")
    return "".join(out)


def sewing_sheet_html(data: dict[str, Any], report: dict[str, Any]) -> str:
    """A one-page sewing sheet: counts, sizes, fabric needed and the legend."""
    import html

    V = np.asarray(data["fabric"]["vertices"], dtype=np.float64)
    w, h = np.ptp(V, axis=0)
    lines = data["fabric"]["stitching_lines"]
    pts = sum(len(x) for x in lines)
    rows = [
        ("pattern", data.get("pattern", "")),
        ("stitching lines (knots)", str(len(lines))),
        ("stitch points", str(pts)),
        ("fabric pattern size", f"{w:.0f} × {h:.0f} mm"),
        ("fabric needed (with 3 cm border)", f"{w + 60:.0f} × {h + 60:.0f} mm"),
        ("smocked size (longest side)", f"{report.get('smocked_size_mm', '')} mm"),
        ("seams", str(len(data["fabric"].get("seams", [])))),
        ("shape error E_shape", f"{report.get('E_shape', float('nan')):.2e}"),
    ]
    if report.get("max_pleat_error_deg") is not None:
        rows.append(("largest pleat-angle error", f"{report['max_pleat_error_deg']:.2g}°"))
    if report.get("overlap_area") is not None:
        rows.append(("overlapping underlay area", f"{report['overlap_area']:.2%}"))
        rows.append(("stitching-line crossings", str(report.get("stitch_crossings"))))
    if "pieces" in data["fabric"]:  # a seamless design: pieces, singularities, seams
        rows += [("fabric pieces", str(len(set(data["fabric"]["pieces"])))),
                 ("singularities", ", ".join(s["index"] for s in data.get("singularities", [])) or "none")]
        if report.get("seam_length_mismatch") is not None:
            rows.append(("largest seam-length mismatch", f"{report['seam_length_mismatch']:.2%}"))
        for k, reg in enumerate(data.get("open_regions", [])):
            rows.append((f"O{k + 1}: leave open", f"about {reg['area_fraction']:.0%} of the surface, "
                         f"{2 * reg['radius']:.0f} mm across: do not smock inside the green dashed rim"))
    body = "".join(f"<tr><th>{html.escape(k)}</th><td>{html.escape(v)}</td></tr>" for k, v in rows)
    body += seam_list_html(data)
    banner = "" if data.get("converged", True) else (
        '<p style="color:#c00000;font-weight:bold;border:2px solid #c00000;padding:.5em">NOT CONVERGED: '
        f"{html.escape(str(report.get('not_converged', 'the optimization did not reach its tolerance')))}. "
        "This pattern will not take the target shape; do not sew it as a shaped piece.</p>")
    if report.get("low_coverage"):  # converged, but most of the surface stays bare
        banner += ('<p style="color:#c00000;font-weight:bold;border:2px solid #c00000;padding:.5em">'
                   f"{html.escape(str(report['low_coverage']))}.</p>")
    return f"""<!doctype html><html><head><meta charset="utf-8"><title>Sewing sheet</title>
<style>body{{font-family:sans-serif;max-width:46em;margin:2em auto}}th{{text-align:left;padding-right:2em}}</style></head>
<body><h1>Sewing sheet: {html.escape(str(data.get('pattern', '')))}</h1>{banner}<table>{body}</table>
<h2>Legend</h2><ul>
<li><b>black disc</b>: a stitch point; <b>black segment</b>: a stitching line — pick up every point of a line in the
small numbered order beside its points, pull them together and knot (paper Fig. 4).</li>
<li><b>red number</b>: the line's number, in a sensible sewing order.</li>
<li><b>faint blue lines</b>: underlay edges of the Tangram — the fabric between them stays flat.</li>
<li><b>red seam lines</b> (if any): sew edge <i>S k a</i> to <i>S k b</i>; the dashed line is the seam allowance.</li>
<li>Check the scale with the 50 mm square on every page before you mark the fabric.</li>
</ul><h2>Steps</h2><ol><li>Print <code>pattern.pdf</code> at 100 % and tape the pages by their crosses.</li>
<li>Transfer the points to the back of the fabric (tracing paper, or laser-engrave <code>pattern.dxf</code>).</li>
<li>Sew the seams first, if any; then smock line by line on the back of the fabric.</li></ol></body></html>
"""
