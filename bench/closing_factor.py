"""Banded Cholesky against sparse LU in the closing of large full patterns: python bench/closing_factor.py
[--wrappers | --cells | --steps | --closed OUT.npz [--against BASE.npz] | --tangrams DIR | --cuts DIR
| --random-cells N] [--whole]

Radial grids (BRAID tiled and bent into a sector of an annulus whose rings grow geometrically, like the
forward-design tool's radial braid) are closed twice in this process, once with the banded factorization
(reverse Cuthill–McKee or a breadth-first order from a pseudo-peripheral vertex, whichever is narrower) and
once with SuperLU (``BAND_MAX_WORK = 0``), alternately, three times each; the script prints the median CPU
seconds of ``close_tangram``, the number of factorizations and the bandwidth. Both must give the same
verdict.

``--wrappers`` instead closes the unit cells of the side-by-side cases (LEAF, ARROW, BOX, TWISTED_SQUARE),
whose normal equations are small and dense, with the damped solve as it is (LAPACK's ``potrf``/``potrs``
called directly) and through SciPy's ``cho_factor``/``cho_solve`` (the previous code), alternately, and
prints median CPU seconds, the Levenberg–Marquardt iterations and whether the closed cells are bit for bit
equal.

``--cells`` closes those four unit cells seven times each with the code as installed and prints median CPU
seconds (and, alternately in the same process, those of the plain continuation of a version that has the
predicted one: ``_close(..., fast=False)``), iterations (in all and per continuation step), what one closing
evaluates (residual vectors, Jacobian value vectors, damped solves; counted in an extra closing outside the
timed ones) and a digest of the whole continuation path (iterations and digest are the path's: a cell restarted
from the open configuration after its first step, ``EARLY_RESTART``, solves the rest of its path only when it
is asked for, after the timed closings; what the closing itself solves is in the evaluations column; the
plain continuation, ``fast=False``, is the whole one); run from two versions of the package
(``PYTHONPATH=<checkout>``) in turn to compare them. Every timed closing is solved afresh
(``close_tangram(..., cache=False)``); ``--cells`` also prints what a second call of the same
pattern costs with the in-process cache of closed cells.

``--steps`` prints, for those four cells, every Levenberg–Marquardt solve of one closing: its η (or the
restart it is), iterations, refused trial steps, the cost at its start and end, and why it ended.

``--closed OUT.npz`` closes every built-in pattern and the radial braids of the default mode afresh and
saves the closed points, periods, verdicts, flexes, iterations and median CPU seconds of three closings;
with ``--against BASE.npz`` (the same file written by another version of the package,
``PYTHONPATH=<checkout>``) it prints, pattern by pattern, the iterations and CPU of both and the largest
difference of the closed points and periods relative to the cell's size (its extent or period length,
whichever is larger).

``--tangrams DIR`` builds the Tangram of every built-in pattern, of every file in ``patterns/``, of four tiled
patterns and of two radial braids with the code as installed and with the package of another checkout
``DIR`` (imported under another name, e.g. ``git archive main | tar -x -C DIR``), compares every array of
the two (faces with their loops, lifts and triangles, edges, triangles, lines, the pleat vertices' mean value
coordinates, warnings) element for element, and times ``build_tangram`` of the side-by-side cases' unit cells
and of two tiled patterns, and the cells' closing afresh (with their path digests), alternately in this process
(median CPU of seven pairs and the median of the paired ratios).

``--whole`` closes with ``EARLY_RESTART`` off (this version's closing only: the whole continuation first,
the previous behaviour).
``--random-cells N`` closes ``N`` random small unit cells with it and counts those restarted early whose whole
continuation closes the cell by its own steps, at another closed cell (how far, relative to the cell's extent).

``--cuts DIR`` runs the four side-by-side cases of ``bench/reference_cases.py`` up to the cut stage with this
version and with the checkout ``DIR`` (in this process, alternately, three times each), prints whether every
array of the cut (the whole pattern's Tangram: lines, points, edges, faces; the closed points) is equal and
the median CPU seconds of ``whole.replicate`` of both.
"""

from __future__ import annotations

import argparse
import inspect
import time
from pathlib import Path

import numpy as np

import smocknb.geometry.lsq as lsq
from smocknb import close_tangram, load_pattern
from smocknb.pattern import FinitePattern


def _fresh(pattern):  # type: ignore[no-untyped-def]
    """``close_tangram`` solved afresh: without the in-process cache of closed cells (which a version of the
    package before it does not have), so every timed call solves Eq. (1)."""
    if "cache" in inspect.signature(close_tangram).parameters:
        return close_tangram(pattern, cache=False)
    return close_tangram(pattern)


def radial(m: int, n: int, growth: float = 1.09) -> FinitePattern:
    p = load_pattern("braid").tile(m, n)
    V = np.asarray(p.vertices, dtype=float)
    th = (V[:, 0] - V[:, 0].min()) / np.ptp(V[:, 0]) * np.deg2rad(300.0)
    r = 4.0 * growth ** (V[:, 1] - V[:, 1].min())
    return FinitePattern(name=f"radial {m}x{n}", vertices=np.stack([r * np.cos(th), r * np.sin(th)], axis=1),
                         faces=p.faces, lines=p.lines)


def _wrapped_solve(self, H, shift, b):  # type: ignore[no-untyped-def]
    """The previous dense damped solve: SciPy's Cholesky wrappers (other cases as the current code)."""
    if not self.dense:
        return own_solve(self, H, shift, b)
    import scipy.linalg as sla

    A = H.copy()
    A[np.diag_indices(self.n)] += shift
    return sla.cho_solve(sla.cho_factor(A, lower=True, check_finite=False), b, check_finite=False)


own_solve = lsq._FixedNormal.solve_damped


def wrappers(runs: int = 5) -> None:
    print("| pattern | LM iterations | LAPACK CPU (s) | SciPy wrappers CPU (s) | ratio | same closed cell |")
    print("|---|---|---|---|---|---|")
    for name in ("leaf", "arrow", "box", "twisted_square"):
        pat = load_pattern(name)
        t: dict[str, list[float]] = {"own": [], "wrapped": []}
        out: dict[str, np.ndarray] = {}
        its = 0
        for _ in range(runs):
            for kind, fn in (("own", own_solve), ("wrapped", _wrapped_solve)):
                lsq._FixedNormal.solve_damped = fn  # type: ignore[method-assign]
                t0 = time.process_time()
                res = _fresh(pat)
                t[kind].append(time.process_time() - t0)
                out[kind] = res.X_closed
                its = sum(c.iterations for c in res.path)
        lsq._FixedNormal.solve_damped = own_solve  # type: ignore[method-assign]
        a, b = float(np.median(t["own"])), float(np.median(t["wrapped"]))
        same = "yes" if np.array_equal(out["own"], out["wrapped"]) else "no"
        print(f"| {name} | {its} | {a:.3f} | {b:.3f} | {b / a:.2f}× | {same} |", flush=True)


def _evaluations(pattern) -> str:  # type: ignore[no-untyped-def]
    """What one closing of ``pattern`` (afresh) evaluates: residual vectors, Jacobian value vectors (a version
    whose evaluator returns them with every residual vector counts them alike) and damped solves."""
    from smocknb.stages import closing

    counts = {"residuals": 0, "jacobians": 0, "solves": 0}
    evaluator, solve = closing._System._evaluator, lsq._FixedNormal.solve_damped

    def counted_evaluator(self, *args):  # type: ignore[no-untyped-def]
        fun = evaluator(self, *args)

        def counted_fun(z):  # type: ignore[no-untyped-def]
            r, v = fun(z)
            counts["residuals"] += 1
            if not callable(v):
                counts["jacobians"] += 1
                return r, v

            def counted_jacobian():  # type: ignore[no-untyped-def]
                counts["jacobians"] += 1
                return v()

            return r, counted_jacobian

        return counted_fun

    def counted_solve(self, H, shift, b):  # type: ignore[no-untyped-def]
        counts["solves"] += 1
        return solve(self, H, shift, b)

    closing._System._evaluator = counted_evaluator  # type: ignore[method-assign]
    lsq._FixedNormal.solve_damped = counted_solve  # type: ignore[method-assign]
    try:
        _fresh(pattern)
    finally:
        closing._System._evaluator = evaluator  # type: ignore[method-assign]
        lsq._FixedNormal.solve_damped = solve  # type: ignore[method-assign]
    return f"{counts['residuals']} / {counts['jacobians']} / {counts['solves']}"


def cells(runs: int = 7) -> None:
    """The side-by-side cases' unit cells closed ``runs`` times each in this process: median CPU seconds, the
    Levenberg–Marquardt iterations and a digest of every configuration of the path (equal digests: the same
    closing bit for bit). Run it with two versions of the package (``PYTHONPATH``) to compare them."""
    import hashlib

    import smocknb

    print(f"smocknb from {Path(smocknb.__file__).parent}")
    cached = "cache" in inspect.signature(close_tangram).parameters
    from smocknb.stages import closing

    plain = "fast" in inspect.signature(closing._close).parameters
    print("| pattern | LM iterations | per continuation step (η = 0.9 … 0) | residuals / Jacobians / damped solves "
          "| median CPU (s) | plain continuation, same process: LM iterations, median CPU (s) | path digest "
          "| cached call CPU (ms), its path digest |")
    print("|---|---|---|---|---|---|---|---|")
    for name in ("leaf", "arrow", "box", "twisted_square"):
        pat = load_pattern(name)
        evaluated = _evaluations(pat)
        ts, tp = [], []
        plain_its = "–"
        for _ in range(runs):  # alternately with the plain continuation (a version that has both)
            t0 = time.process_time()
            res = _fresh(pat)
            ts.append(time.process_time() - t0)
            if plain:
                t0 = time.process_time()
                ref = closing._close(pat, res.params, fast=False)  # type: ignore[call-arg]
                tp.append(time.process_time() - t0)
                plain_its = str(sum(c.iterations for c in ref.path))
        versus = f"{plain_its}, {np.median(tp):.4f}" if tp else "–"
        digest = hashlib.sha1(b"".join(np.ascontiguousarray(c.X).tobytes() + np.ascontiguousarray(c.periods).tobytes()
                                       for c in res.path)).hexdigest()[:12]
        steps = " ".join(str(c.iterations) for c in res.path[1:])
        again = "–"
        if cached:  # the first call fills the cache, the timed ones hit it
            close_tangram(load_pattern(name))
            tc = []
            for _ in range(runs):
                t0 = time.process_time()
                hit = close_tangram(load_pattern(name))
                tc.append(time.process_time() - t0)
            hd = hashlib.sha1(b"".join(np.ascontiguousarray(c.X).tobytes() + np.ascontiguousarray(c.periods).tobytes()
                                       for c in hit.path)).hexdigest()[:12]
            again = f"{1e3 * np.median(tc):.3f}, {hd}"
        print(f"| {name} | {sum(c.iterations for c in res.path)} | {steps} | {evaluated} | {np.median(ts):.4f} | "
              f"{versus} | {digest} | "
              f"{again} |", flush=True)


def _digest(res) -> str:  # type: ignore[no-untyped-def]
    import hashlib

    return hashlib.sha1(b"".join(np.ascontiguousarray(c.X).tobytes() + np.ascontiguousarray(c.periods).tobytes()
                                 for c in res.path)).hexdigest()[:12]


def steps() -> None:
    """Every Levenberg–Marquardt solve of one closing of each side-by-side cell: η (continuation) or
    "restart" (from another start, after a continuation that did not close), iterations, refused trial steps
    (residual vectors whose Jacobian the solver never took), the Eq. (1) cost at its start and its end, and the
    solver's message. Solves are listed in the order the closing makes them (a cell restarted early,
    ``EARLY_RESTART``, restarts after its first step and solves the rest of its path only when asked for: not
    here)."""
    from smocknb.stages import closing

    solver = closing.levenberg_marquardt_fixed
    log: list[tuple[int, int, float, float, str]] = []
    labels: list[str] = []
    solve_lm, solve = closing._System.solve_lm, closing._System.solve
    restarting = [False]

    def labelled_lm(self, z0, eta, *args, **kw):  # type: ignore[no-untyped-def]
        labels.append("restart" if restarting[0] else f"η = {eta:.1f}")
        return solve_lm(self, z0, eta, *args, **kw)

    def labelled(self, *args, **kw):  # type: ignore[no-untyped-def]
        restarting[0] = True  # the closing's restarts (and configuration()) call solve, its steps solve_lm
        try:
            return solve(self, *args, **kw)
        finally:
            restarting[0] = False

    def logged(fun, z0, *args, **kw):  # type: ignore[no-untyped-def]
        n = {"r": 0, "j": 0}

        def counted(z):  # type: ignore[no-untyped-def]
            n["r"] += 1
            r, v = fun(z)

            def jacobian():  # type: ignore[no-untyped-def]
                n["j"] += 1
                return v()

            return r, (jacobian if callable(v) else v)

        r0, _ = fun(z0)
        res = solver(counted, z0, *args, **kw)
        # the solver takes the Jacobian of the start and of every accepted step: the other residual vectors
        # were refused trial steps
        log.append((res.iterations, n["r"] - n["j"], 0.5 * float(r0 @ r0), res.cost, res.message))
        return res

    closing.levenberg_marquardt_fixed = logged
    closing._System.solve_lm = labelled_lm  # type: ignore[method-assign]
    closing._System.solve = labelled  # type: ignore[method-assign]
    try:
        print("| pattern | solve | iterations | refused | cost at start | cost at end | ended |")
        print("|---|---|---|---|---|---|---|")
        for name in ("leaf", "arrow", "box", "twisted_square"):
            log.clear()
            labels.clear()
            _fresh(load_pattern(name))
            for label, (its, refused, c0, c1, msg) in zip(labels, log, strict=True):
                print(f"| {name} | {label} | {its} | {refused} | {c0:.3g} | {c1:.3g} | {msg} |")
    finally:
        closing.levenberg_marquardt_fixed = solver
        closing._System.solve_lm = solve_lm  # type: ignore[method-assign]
        closing._System.solve = solve  # type: ignore[method-assign]


def closed(out: str, against: str | None) -> None:
    """Close every built-in pattern and the radial braids afresh; save, and compare with another version's."""
    from smocknb.pattern import builtin_names

    cases = [(n, load_pattern(n)) for n in builtin_names()] + [(f"radial {m}x{n}", radial(m, n))
                                                               for m, n in ((16, 4), (24, 6))]
    data: dict[str, np.ndarray] = {}
    for name, pat in cases:
        ts = []
        for _ in range(3):
            t0 = time.process_time()
            res = _fresh(pat)
            ts.append(time.process_time() - t0)
        data[f"{name}/cpu"] = np.array(np.median(ts))
        data[f"{name}/X"] = np.asarray(res.X_closed)
        data[f"{name}/T"] = np.asarray(res.fully_closed.periods)
        data[f"{name}/info"] = np.array([float(res.well_constrained), float(res.flexes),
                                         float(sum(c.iterations for c in res.path))])
        data[f"{name}/digest"] = np.array(_digest(res))
    np.savez(out, **data)
    print(f"wrote {out} ({len(cases)} patterns)")
    if against is None:
        return
    base = np.load(against)
    print("| pattern | LM iterations (base → this) | CPU ms, median of 3 (base → this) | well-constrained | flexes | "
          "max closed-point difference / cell size | same path digest |")
    print("|---|---|---|---|---|---|---|")
    worst = 0.0
    for name, _ in cases:
        X, T, info = data[f"{name}/X"], data[f"{name}/T"], data[f"{name}/info"]
        Xb, Tb, ib = base[f"{name}/X"], base[f"{name}/T"], base[f"{name}/info"]
        size = max(float(np.ptp(Xb, axis=0).max()), float(np.linalg.norm(Tb, axis=1).max()))
        diff = max(float(np.abs(X - Xb).max()), float(np.abs(T - Tb).max())) / size
        worst = max(worst, diff)
        same = "yes" if str(data[f"{name}/digest"]) == str(base[f"{name}/digest"]) else "no"
        wc = "yes" if info[0] else "no"
        wc = wc if info[0] == ib[0] else f"**{'yes' if ib[0] else 'no'} → {wc}**"
        fl = f"{int(info[1])}" if info[1] == ib[1] else f"**{int(ib[1])} → {int(info[1])}**"
        cpu = f"{1e3 * float(base[f'{name}/cpu']):.1f} → {1e3 * float(data[f'{name}/cpu']):.1f}"
        print(f"| {name} | {int(ib[2])} → {int(info[2])} | {cpu} | {wc} | {fl} | {diff:.1e} | {same} |")
    print(f"largest relative difference: {worst:.1e}")


def random_cells(n: int, seed: int = 7) -> None:
    """``n`` random unit cells (grids of 2–4 by 2–4 squares, one to three stitching lines of two or three grid
    points; a fixed seed): of those that close with ``EARLY_RESTART`` on and are restarted early, how many the
    whole continuation closes by its own last step, and how far its closed cell is from the early restart's
    (relative to the cell's extent). Cells that are refused or raise are skipped."""
    import json
    import warnings

    from smocknb.pattern import UnitPattern
    from smocknb.stages import closing

    warnings.simplefilter("ignore")
    rng = np.random.default_rng(seed)
    closing.EARLY_RESTART = True
    tried = fired = itself = 0
    moved: list[float] = []
    for _ in range(n):
        X, Y = int(rng.integers(2, 5)), int(rng.integers(2, 5))
        lines = []
        for _ in range(int(rng.integers(1, 4))):
            pts = {(int(rng.integers(0, X + 1)), int(rng.integers(0, Y + 1))) for _ in range(int(rng.integers(2, 4)))}
            if len(pts) >= 2:
                lines.append([list(p) for p in pts])
        if not lines:
            continue
        try:
            pat = UnitPattern.from_json(json.dumps({"name": "random", "grid": [X, Y], "lines": lines}))
            res = close_tangram(pat, cache=False)
        except Exception:  # a refused or degenerate cell
            continue
        tried += 1
        if not isinstance(res.path_source, closing._Continuation):
            continue
        fired += 1
        whole = closing._close(pat, res.params, fast=False)
        # a continuation that does not close the cell ends in the same restart from the open configuration, bit
        # for bit: a different closed cell is one the continuation's own last step found
        if not np.array_equal(whole.fully_closed.X, res.fully_closed.X):
            size = float(np.ptp(res.tangram.X_open, axis=0).max())
            itself += 1
            moved.append(float(np.abs(whole.fully_closed.X - res.fully_closed.X).max()) / size)
    big = sum(m > 1e-12 for m in moved)
    print(f"{tried} random cells closed, {fired} restarted early; the whole continuation closes {itself} of those "
          f"by its own steps, {big} of them more than 1e-12 of the open cell's extent away from the early restart's "
          f"closed cell (largest {max(moved, default=0.0):.2g})")


def _import_checkout(root: str, name: str = "smocknb_base"):  # type: ignore[no-untyped-def]
    """The package ``smocknb`` of another checkout, imported as ``name`` (its imports are relative)."""
    import importlib.util
    import sys

    init = Path(root) / "smocknb" / "__init__.py"
    spec = importlib.util.spec_from_file_location(name, init, submodule_search_locations=[str(init.parent)])
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


def _tangram_arrays(tg) -> dict[str, object]:  # type: ignore[no-untyped-def]
    """Every array of a Tangram the closing, the cut and the seamless code read, by name."""
    out: dict[str, object] = {}
    for f in ("positions", "periods", "line_of", "line_shift", "tri_face", "underlay", "uid", "_tri_offsets"):
        out[f] = getattr(tg, f)
    for f in ("underlay_edges", "rigid_edges", "stitch_edges", "triangles", "underlay_triangles"):
        out[f + "/ids"], out[f + "/shifts"] = getattr(tg, f)
    for k, (i, s) in enumerate(tg.lines):
        out[f"line{k}/ids"], out[f"line{k}/shifts"] = i, s
    out["n_faces"] = len(tg.faces)
    for k, face in enumerate(tg.faces):
        out[f"face{k}/meta"] = (face.kind, face.closed, face.wraps, face.lift_shift, len(face.loops))
        out[f"face{k}/triangles"] = face.triangles
        for m, (i, s) in enumerate(face.loops):
            out[f"face{k}/loop{m}/ids"], out[f"face{k}/loop{m}/shifts"] = i, s
    for v, (fi, w, sv) in sorted(tg.pleat_vertex_mvc.items()):
        out[f"mvc{v}"] = (fi, w.tobytes(), sv.tobytes())
    for fi, (c, w) in sorted(tg.pleat_face_centers.items()):
        out[f"centre{fi}"] = (c.tobytes(), w.tobytes())
    out["warnings"] = tg.warnings
    out["summary"] = tuple(tg.summary().items())
    return out


def _same(a, b) -> bool:  # type: ignore[no-untyped-def]
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a, b = np.asarray(a), np.asarray(b)
        return a.shape == b.shape and a.dtype == b.dtype and bool(np.array_equal(a, b))
    return bool(a == b)


def tangrams(base_dir: str, runs: int = 7) -> None:
    """Tangrams of this version and of the checkout ``base_dir``: equal array for array, and build CPU."""
    import importlib

    import smocknb
    from smocknb.pattern import builtin_names
    from smocknb.tangram import build_tangram

    base = _import_checkout(base_dir)
    base_build = importlib.import_module(f"{base.__name__}.tangram").build_tangram
    base_finite = importlib.import_module(f"{base.__name__}.pattern").FinitePattern
    print(f"smocknb from {Path(smocknb.__file__).parent}, against {Path(base.__file__).parent}")
    files = sorted((Path(__file__).resolve().parent.parent / "patterns").glob("*.json"))
    cases = ([(n, load_pattern(n), base.load_pattern(n)) for n in builtin_names()]
             + [(f.name, load_pattern(str(f)), base.load_pattern(str(f))) for f in files]
             + [(f"{n} tiled {m}x{m}", load_pattern(n).tile(m, m), base.load_pattern(n).tile(m, m))
                for n, m in (("arrow", 4), ("leaf", 3), ("braid", 5), ("resch_6", 2))])
    for m, n in ((16, 4), (24, 6)):
        p = radial(m, n)
        cases.append((p.name, p, base_finite(name=p.name, vertices=p.vertices, faces=p.faces, lines=p.lines)))
    bad = 0
    for name, p, pb in cases:
        a, b = _tangram_arrays(build_tangram(p)), _tangram_arrays(base_build(pb))
        diff = sorted(set(a) ^ set(b)) + [k for k in a if k in b and not _same(a[k], b[k])]
        bad += bool(diff)
        if diff:
            print(f"{name}: **differs** in {len(diff)} item(s), the first {diff[:5]}")
    print(f"{len(cases)} Tangrams compared, {len(cases) - bad} equal element for element")
    base_close = importlib.import_module(f"{base.__name__}.stages.closing").close_tangram
    print("| pattern | build_tangram CPU ms, base | this | ratio (median of the paired ratios) "
          "| closing afresh CPU ms, base | this | ratio | same path digest |")
    print("|---|---|---|---|---|---|---|---|")
    for name in ("leaf", "arrow", "box", "twisted_square", "arrow tiled 4x4", "braid tiled 5x5"):
        p, pb = next((c[1], c[2]) for c in cases if c[0] == name)
        reps = 20 if "tiled" not in name else 3
        tb, tt, cb, ct = [], [], [], []
        digests = set()
        for _ in range(runs):  # alternately, so that the machine's drifting speed hits both alike
            t0 = time.process_time()
            for _ in range(reps):
                base_build(pb)
            tb.append((time.process_time() - t0) / reps)
            t0 = time.process_time()
            for _ in range(reps):
                build_tangram(p)
            tt.append((time.process_time() - t0) / reps)
            if "tiled" in name:
                continue
            t0 = time.process_time()
            res_b = base_close(pb, cache=False)
            cb.append(time.process_time() - t0)
            t0 = time.process_time()
            res = close_tangram(p, cache=False)
            ct.append(time.process_time() - t0)
            digests |= {("base", _digest(res_b)), ("this", _digest(res))}
        ratio = float(np.median(np.array(tt) / np.array(tb)))
        closing = "– | – | – | –"
        if ct:
            same = "yes" if len({d for _, d in digests}) == 1 else "**no**"
            closing = (f"{1e3 * np.median(cb):.1f} | {1e3 * np.median(ct):.1f} | "
                       f"{float(np.median(np.array(ct) / np.array(cb))):.2f} | {same}")
        print(f"| {name} | {1e3 * np.median(tb):.2f} | {1e3 * np.median(tt):.2f} | {ratio:.2f} | {closing} |",
              flush=True)


def cuts(base_dir: str, runs: int = 3) -> None:
    """The side-by-side cases cut by this version and by the checkout ``base_dir``: equal arrays, replicate CPU."""
    import dataclasses
    import importlib
    import sys
    import warnings

    import smocknb
    import smocknb.whole as whole
    from smocknb.mesh import load_mesh

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from reference_cases import CASES, REF

    base = _import_checkout(base_dir)
    base_whole = importlib.import_module(f"{base.__name__}.whole")
    base_mesh = importlib.import_module(f"{base.__name__}.mesh")
    print(f"smocknb from {Path(smocknb.__file__).parent}, against {Path(base.__file__).parent}")
    print("| case | cut arrays equal | replicate CPU ms, base | this |")
    print("|---|---|---|---|")
    for mesh_name, pattern, lines, *_ in CASES:
        path = REF / f"{mesh_name}.obj"
        if not path.is_file():
            print(f"| {mesh_name}, {pattern} | skipped: {path} not found | | |")
            continue
        cut = {}
        for name, mod, load in (("this", smocknb, load_mesh), ("base", base, base_mesh.load_mesh)):
            p = mod.Pipeline(mesh=load(str(path)), pattern=pattern, field__lines=lines)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                p.run(until="cut")
            cut[name] = p
        a, b = cut["this"].cut, cut["base"].cut
        arrays_a = {f.name: getattr(a.tangram, f.name) for f in dataclasses.fields(a.tangram)}
        arrays_b = {f.name: getattr(b.tangram, f.name) for f in dataclasses.fields(b.tangram)}
        for f in ("X_closed", "Y_closed", "seams", "seam_rotation", "coverage", "dropped_lines", "dropped_points"):
            arrays_a[f], arrays_b[f] = getattr(a, f), getattr(b, f)
        diff = [k for k, v in arrays_a.items() if isinstance(v, np.ndarray | int | float) and not _same(v, arrays_b[k])]
        tg_a, tg_b = cut["this"].closing.tangram, cut["base"].closing.tangram
        keep, lo = cut["this"].field.keep, cut["this"].field.lattice_lo
        tt, tb = [], []
        for _ in range(runs):  # alternately
            t0 = time.process_time()
            base_whole.replicate(tg_b, keep, lo)
            tb.append(time.process_time() - t0)
            t0 = time.process_time()
            whole.replicate(tg_a, keep, lo)
            tt.append(time.process_time() - t0)
        same = "yes" if not diff else f"**no**: {diff}"
        print(f"| {mesh_name}, {pattern} | {same} | {1e3 * np.median(tb):.2f} | {1e3 * np.median(tt):.2f} |",
              flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    mode = ap.add_mutually_exclusive_group()
    mode.add_argument("--wrappers", action="store_true", help="the damped solve against SciPy's cho_factor")
    mode.add_argument("--cells", action="store_true", help="the side-by-side cases' unit cells: CPU, digests")
    mode.add_argument("--steps", action="store_true", help="every Levenberg-Marquardt solve of those closings")
    mode.add_argument("--closed", metavar="OUT.npz", help="close every built-in pattern, save the closed cells")
    mode.add_argument("--tangrams", metavar="DIR", help="Tangrams equal to another checkout's, build CPU")
    mode.add_argument("--cuts", metavar="DIR", help="the side-by-side cases' cuts equal to another checkout's")
    mode.add_argument("--random-cells", type=int, metavar="N", help="random unit cells: the early restart's closed "
                      "cells against the whole continuation's")
    ap.add_argument("--against", metavar="BASE.npz", help="with --closed: compare with another version's file")
    ap.add_argument("--whole", action="store_true", help="this version's closing with EARLY_RESTART off")
    args = ap.parse_args()
    if args.whole:
        from smocknb.stages import closing

        closing.EARLY_RESTART = False
    if args.random_cells:
        random_cells(args.random_cells)
        return
    if args.against and not args.closed:
        ap.error("--against needs --closed OUT.npz")
    if args.closed:
        closed(args.closed, args.against)
        return
    if args.cuts:
        cuts(args.cuts)
        return
    if args.tangrams:
        tangrams(args.tangrams)
        return
    if args.steps:
        steps()
        return
    if args.wrappers:
        wrappers()
        return
    if args.cells:
        cells()
        return
    default = lsq.BAND_MAX_WORK
    counts = {"n": 0}
    solve = lsq._FixedNormal.solve_damped

    def counted(self, H, shift, b):  # type: ignore[no-untyped-def]
        counts["n"] += 1
        return solve(self, H, shift, b)

    lsq._FixedNormal.solve_damped = counted  # type: ignore[method-assign]
    print("| pattern | unknowns | bandwidth | factorizations | banded CPU (s) | sparse LU CPU (s) | verdict |")
    print("|---|---|---|---|---|---|---|")
    for m, n in ((16, 4), (24, 6), (36, 8)):
        p = radial(m, n)
        times: dict[int, list[float]] = {default: [], 0: []}
        verdicts = set()
        nf = 0
        for _ in range(3):
            for work in (default, 0):
                lsq.BAND_MAX_WORK = work
                counts["n"] = 0
                t0 = time.process_time()
                res = _fresh(p)
                times[work].append(time.process_time() - t0)
                verdicts.add(res.well_constrained)
                nf = counts["n"]
        lsq.BAND_MAX_WORK = default
        tg = res.tangram
        nz = 2 * len(tg.underlay)
        from smocknb.stages.closing import _System

        sysm = _System(tg)
        rows, cols, _ = sysm._structure(0.0)
        fn = lsq._FixedNormal(rows, cols, nz)
        width = "dense" if fn.dense else ("—" if fn.band is None else str(fn.band.width))
        v = "well" if verdicts == {True} else ("ill" if verdicts == {False} else "**differs**")
        print(f"| {p.name} | {nz} | {width} | {nf} | {np.median(times[default]):.2f} | {np.median(times[0]):.2f} "
              f"| {v} |")


if __name__ == "__main__":
    main()
