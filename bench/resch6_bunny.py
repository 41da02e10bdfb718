"""Where the E_shape of a RESCH-6 design lies, and whether its opened pattern is consistent before optimizing.

    python bench/resch6_bunny.py [--mesh tests/data/bunny_1k.obj] [--lines 600 988 1000] [--no-optimize]
                                 [--once-cut-split] [--fans] [--first-corner-fans]

For every line count: the opened pattern before optimizing (the twin seam edges' length ratio and the turn
between them against the seam's stored rotation, per twin pair; twin fabric vertices that belong to different
closed points; E_seam of the start; negative cones whose fan keeps a part of 2π between its cut edges, which
``seamless.pieces.split_negative_cones`` cuts again — ``--once-cut-split`` shows the fans the older rule
left; with ``--fans`` the underlay polygons whose fan triangulation from their first corner has a reflex
corner when laid flat with its closed points' chords, and the corner the cut stage triangulates them from
instead, ``smocknb.stages.seamless_dual.fan_starts``; ``--first-corner-fans`` triangulates every polygon from
its first corner, the rule before), then, after optimizing, the trial steps the optimizer's guards refused and
the segment pairs those steps made cross (with their pieces), E_shape per fabric piece, the worst twin seam edges
and the rigid edges farthest off. One run per line count (the field stage dominates its time).
"""

from __future__ import annotations

import argparse
import time
import warnings
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

from smocknb.errors import SmockError  # noqa: E402
from smocknb.mesh import load_mesh  # noqa: E402
from smocknb.pipeline import Pipeline  # noqa: E402
from smocknb.seamless.energy import seam_values  # noqa: E402
from smocknb.validity import segment_distance  # noqa: E402


def opened(p: Pipeline) -> None:
    cut = p.cut
    X = np.asarray(p.open.X_open)
    pt = cut.tangram
    S = np.asarray(cut.seams)
    a = X[S[:, 0, 1]] - X[S[:, 0, 0]]
    b = X[S[:, 1, 1]] - X[S[:, 1, 0]]
    la, lb = np.linalg.norm(a, axis=1), np.linalg.norm(b, axis=1)
    ratio = np.abs(la - lb) / np.maximum(np.maximum(la, lb), 1e-300)
    ang = np.arctan2(b[:, 0] * a[:, 1] - b[:, 1] * a[:, 0], np.einsum("ij,ij->i", a, b))
    N = 6
    rot = np.asarray(cut.seam_rotation, dtype=np.float64)
    off = np.mod(ang - rot + np.pi, 2 * np.pi) - np.pi
    line = pt.vertex_line
    bad_twin = int(np.sum(line[S[:, 0]] != line[S[:, 1]]))
    r, _ = seam_values(X, cut.terms)
    cones = ", ".join(f"{c.index[0]:+d}/{c.index[1]}" for c in cut.design.cut.cones)
    print(f"  opened: {len(X)} fabric vertices, {cut.n_pieces} pieces, {len(S)} twin seam edge pairs, "
          f"{len(cut.design.cut.cones)} cones ({cones})")
    print(f"    twin length mismatch max {ratio.max():.2%}; turn off the stored rotation max "
          f"{np.rad2deg(np.abs(off).max()):.1f} deg; twins of different closed points {bad_twin}; "
          f"stored rotations (units of 60 deg) {np.unique(np.rint(rot / (2 * np.pi / N))).astype(int).tolist()}")
    print(f"    E_seam at the start {float(r @ r):.3e} ({len(cut.terms.lengths)} length, "
          f"{len(cut.terms.angles)} angle, {len(cut.terms.cones)} cone terms)")
    E = np.asarray(pt.rigid_edges)
    L = line[E]
    Yc = np.asarray(cut.Y_closed)
    t = np.linalg.norm(Yc[L[:, 1]] - Yc[L[:, 0]], axis=1)
    x = np.linalg.norm(X[E[:, 1]] - X[E[:, 0]], axis=1)
    rel = x / np.maximum(t, 1e-300) - 1
    print(f"    rigid edges at the start: |rel| median {np.median(np.abs(rel)):.3f}, max {np.abs(rel).max():.3f}")
    print(f"    negative cones whose fan keeps a part of 2π or more between its cut edges: {wide_fans(cut.design.cut)}")


def fans(p: Pipeline) -> None:
    """The underlay polygons whose fan from the first corner has a reflex corner laid flat (see the docstring)."""
    from smocknb.geometry.project import SurfaceProjector
    from smocknb.seamless.dual import face_reference
    from smocknb.seamless.resch6 import open_dual
    from smocknb.stages.seamless_dual import _fan_max_angle, fan_starts

    cut = p.cut
    d = cut.design
    od = open_dual(d.cut, face_reference(p.closing.pattern), d.closed, cut.face_piece)
    F = np.asarray(d.cut.F)
    closed, _ = SurfaceProjector(p.field.mesh.V, p.field.mesh.F).project(np.asarray(p.field.yc.V)[F].mean(axis=1))
    closed = np.asarray(closed, dtype=np.float64)
    start = fan_starts(od, closed)
    cones = {c.vertex: c.index for c in d.cut.cones}
    E = np.asarray(cut.tangram.rigid_edges)
    Yc = np.asarray(cut.Y_closed)
    L = cut.tangram.vertex_line[E]
    med = float(np.median(np.linalg.norm(Yc[L[:, 1]] - Yc[L[:, 0]], axis=1)))
    reflex = 0
    for i, f in enumerate(od.underlay):
        if len(f) < 4:
            continue
        P = closed[od.slot[f] // 3][None]
        first = float(_fan_max_angle(P)[0])
        if first < np.pi:
            continue
        reflex += 1
        m = len(f)
        flat = float(_fan_max_angle(np.roll(P, -int(start[i]), axis=1))[0])
        u, w = P[0, -1] - P[0, 0], P[0, 1] - P[0, 0]
        space = float(np.arccos(np.clip(u @ w / (np.linalg.norm(u) * np.linalg.norm(w)), -1.0, 1.0)))
        c = P[0] - P[0].mean(axis=0)
        out = float(np.abs(c @ np.linalg.svd(c)[2][-1]).max()) / med
        v = int(od.underlay_vertex[i])
        idx = cones.get(v)
        cone = f", cone {idx[0]:+d}/{idx[1]}" if idx else ""
        print(f"    polygon at Y^c vertex {v} ({m} corners{cone}): from its first "
              f"corner the largest flat angle {np.rad2deg(first):.0f} deg (the first corner's angle in space "
              f"{np.rad2deg(space):.0f} deg); from corner {int(start[i])} "
              f"{np.rad2deg(flat):.0f} deg; its closed points up to {out:.2f} median target edges off their "
              f"plane")
    print(f"    underlay polygons whose first corner's fan has a reflex corner: {reflex}")


def first_corner_fans() -> None:
    """Triangulate every underlay polygon from its first corner (the rule before ``fan_starts``)."""
    from smocknb.stages import seamless_dual

    seamless_dual.FAN_STARTS = False


def once_cut_split() -> None:
    """Make ``split_negative_cones`` leave every fan that the cut enters more than once as it is."""
    from smocknb.seamless import pieces

    pieces.RECUT_WIDE_FANS = False


def wide_fans(c: Any) -> int:
    """Negative cones of the cut ``Y^c`` ``c`` whose fan keeps a part of 2π or more between two cut edges."""
    from smocknb.seamless.pieces import wide_negative_fans

    return wide_negative_fans(c)


def optimized(p: Pipeline) -> None:
    cut, opt = p.cut, p.optimize
    Y = np.asarray(opt.Y_open)
    pt = cut.tangram
    E = np.asarray(pt.rigid_edges)
    L = pt.vertex_line[E]
    Yc = np.asarray(opt.Y_closed if opt.Y_closed is not None else cut.Y_closed)
    t = np.linalg.norm(Yc[L[:, 1]] - Yc[L[:, 0]], axis=1)
    x = np.linalg.norm(Y[E[:, 1]] - Y[E[:, 0]], axis=1)
    rel = x / np.maximum(t, 1e-300) - 1
    e2 = rel ** 2
    piece = np.asarray(cut.fabric.piece)[E[:, 0]]
    n_p = cut.n_pieces
    share = np.bincount(piece, weights=e2, minlength=n_p) / max(e2.sum(), 1e-300)
    size = np.bincount(piece, minlength=n_p)
    print(f"  optimized: E_shape {opt.E_shape:.3e}, E_seam {opt.E_seam:.3e}, seams {opt.seam_mismatch:.1%} / "
          f"{opt.edge_mismatch:.1%}, converged {opt.converged}, rounds {getattr(opt, 'rounds', '?')}")
    order = np.argsort(-share)[:5]
    print("    E_shape share per piece (piece: share, rigid edges): "
          + ", ".join(f"{k}: {share[k]:.0%}, {size[k]}" for k in order))
    S = np.asarray(cut.seams)
    la = np.linalg.norm(Y[S[:, 0, 1]] - Y[S[:, 0, 0]], axis=1)
    lb = np.linalg.norm(Y[S[:, 1, 1]] - Y[S[:, 1, 0]], axis=1)
    mis = np.abs(la - lb) / np.maximum(np.maximum(la, lb), 1e-300)
    worst = np.argsort(-mis)[:5]
    fp = np.asarray(cut.fabric.piece)
    rot = np.rint(np.asarray(cut.seam_rotation) / (np.pi / 3)).astype(int)
    print("    worst twin edges (mismatch, pieces a|b, rotation): " + ", ".join(
        f"{mis[k]:.1%} {fp[S[k, 0, 0]]}|{fp[S[k, 1, 0]]} r{rot[k]}" for k in worst))
    top = np.argsort(-e2)[:5]
    print("    worst rigid edges (rel error, piece, lines): " + ", ".join(
        f"{rel[k]:+.2f} p{piece[k]} {L[k].tolist()}" for k in top))
    v = opt.validity
    if v is not None:
        print(f"    validity: crossings {v.stitch_crossings} + {v.stitch_edge_crossings}")


COUNTS: dict[str, int] = {"tangles": 0, "crosses": 0, "trials": 0}
CROSSED: Counter[tuple[int, int]] = Counter()  # segment pairs (CrossingGuard.S) that refused steps made cross
GUARD: dict[str, Any] = {}


def count_refusals() -> None:
    """Count the optimizer's trial steps the tangle guard and the crossing guard refuse, and the segment pairs
    that the refused steps make cross (new against the last accepted layout)."""
    from smocknb import validity
    from smocknb.stages import optimize as mod

    tangles, grows = mod.TangleGuard.tangles, mod.CrossingGuard.grows

    def t(self, Y, areas=None):  # type: ignore[no-untyped-def]
        COUNTS["trials"] += 1
        out = tangles(self, Y, areas)
        COUNTS["tangles"] += bool(out)
        return out

    def g(self, Y):  # type: ignore[no-untyped-def]
        out = grows(self, Y)
        if out:
            COUNTS["crosses"] += 1
            c = validity._crossing(Y, self.S, self.S, self._i, self._j)
            Y0 = GUARD.get("Y0")
            if Y0 is not None and Y0.shape == Y.shape:
                c &= ~validity._crossing(Y0, self.S, self.S, self._i, self._j)
            CROSSED.update(zip(self._i[c].tolist(), self._j[c].tolist(), strict=True))
            GUARD["guard"] = self
        else:
            GUARD["Y0"] = np.array(Y)
        return out

    mod.TangleGuard.tangles, mod.CrossingGuard.grows = t, g  # type: ignore[method-assign]


def refused(p: Pipeline) -> None:
    print(f"    trial steps {COUNTS['trials']}: refused for tangling {COUNTS['tangles']}, "
          f"for crossings {COUNTS['crosses']}")
    gd = GUARD.get("guard")
    if gd is None:
        return
    pt = p.cut.tangram
    piece = np.asarray(p.cut.fabric.piece)
    seam_v = np.zeros(len(pt.X_open), dtype=bool)
    seam_v[np.asarray(p.cut.seams).ravel()] = True

    def desc(k: int) -> str:
        e = gd.S[k]
        what = f"line {gd.sid[k]}" if gd.sid[k] >= 0 else "underlay edge"
        return f"{what} (piece {piece[e].tolist()}, on a seam {seam_v[e].tolist()})"

    X0 = np.asarray(p.open.X_open)
    med = float(np.median(p.open.targets))
    for (a, b), k in CROSSED.most_common(4):
        start = float(segment_distance(X0, gd.S[a][None], gd.S[b][None])[0]) / med
        print(f"    {k} refused steps cross {desc(a)} with {desc(b)}; {start:.2f} median targets apart in the "
              f"opened pattern")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--mesh", default=str(ROOT / "tests" / "data" / "bunny_1k.obj"))
    ap.add_argument("--pattern", default="resch_6")
    ap.add_argument("--lines", type=int, nargs="+", default=[600, 988, 1000])
    ap.add_argument("--no-optimize", action="store_true")
    ap.add_argument("--once-cut-split", action="store_true",
                    help="split only the negative cones' fans that the cut enters once (the rule before fans "
                         "with a part of 2π were cut again), to see the fans it left")
    ap.add_argument("--fans", action="store_true",
                    help="print the underlay polygons whose fan from the first corner has a reflex corner")
    ap.add_argument("--first-corner-fans", action="store_true",
                    help="triangulate every underlay polygon from its first corner (the rule before)")
    args = ap.parse_args()
    mesh = load_mesh(args.mesh)
    if args.first_corner_fans:
        first_corner_fans()
    count_refusals()
    if args.once_cut_split:
        once_cut_split()
    for n in args.lines:
        t0 = time.process_time()
        p = Pipeline(mesh=mesh, pattern=args.pattern, field__lines=n)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            try:
                p.run("open")
            except SmockError as e:  # e.g. the field refusing a line count whose map folds
                print(f"{args.pattern} at {n} asked lines: {type(e).__name__}: {e}", flush=True)
                continue
            print(f"{args.pattern} at {n} asked lines: {p.cut.n_lines} lines")
            opened(p)
            if args.fans and p.field.symmetry == 6:
                fans(p)
            if not args.no_optimize:
                COUNTS.update(tangles=0, crosses=0, trials=0)
                CROSSED.clear()
                GUARD.clear()
                p.run("optimize")
                optimized(p)
                refused(p)
        print(f"  CPU {time.process_time() - t0:.1f} s", flush=True)


if __name__ == "__main__":
    main()
