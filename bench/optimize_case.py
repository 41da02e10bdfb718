"""One design case run to ``open``, then its optimize stage ``--repeat`` times in the same process (for
``bench/side_by_side.py``: the process's CPU time is then mostly the optimize loop's).

    python bench/optimize_case.py [--mesh PATH|builtin:NAME] [--pattern arrow] [--lines 241] [--repeat 5]
                                  [--parts] [--factor] [--without band quick] [--against ../other-checkout]

Prints the optimize stage's CPU seconds (``time.process_time``) of every repeat, its outer iterations,
E_shape and convergence. A mesh path that does not exist is skipped with a message (exit 0).

``--factor`` prints, for the last system the loop factorized, its size, its bandwidth in the banded
factors' order (and in the narrower order the closing's banded solves search for) and the CPU milliseconds
(medians of 20) of one factorization and one solve by CHOLMOD (``cholespy``) and by banded Cholesky
(:class:`smocknb.geometry.lsq.BandFactor`).

``--without band quick`` then runs ``--repeat`` pairs of optimize runs, the default and one without the
named parts (``band``: small systems factorized by CHOLMOD instead of banded Cholesky; ``quick``: the 'fast'
schedule's late decay ×0.5 throughout; ``once``: the crossing guard's count and clearance of a layout from two
renewals of its candidates instead of one; ``cg``: every solve factorizes its system anew and solves it
directly instead of CG preconditioned with the last factor; ``renew``: ``InjectivityBarrier.RENEW_CLEAR``
switched, off by default: the barrier also searches its candidates afresh when an aged reference alone keeps
its clearance bound from answering steps of the size just made), alternating, and prints the medians and the
paired ratio.

``--against PATH`` then runs ``--repeat`` pairs of optimize runs in this process, this checkout's and the one
of another checkout at ``PATH`` (its ``smocknb`` package copied to a temporary directory and imported under
another name, each with its own Pipeline of the same case), alternating, and prints both medians, the median
of the paired ratios (this / other) and both runs' rounds, E_shape and E_pleat (all digits) and a hash of
the final layout (equal for runs that are bit for bit the same). One process and alternating pairs:
a machine's changing load hits both alike (separate processes of the same code vary by ±25 % on a shared
machine, more than most changes to the loop save). With ``--parts`` too, two parts of the set-up are then
timed the same way, 20 calls per pair: the analysis of the normal equations' fixed block (``DampedNormal`` on
this case's block) and ``stress_density``, with the paired ratio and whether both checkouts give the same
slots, pairs and structure (the same density).

``--parts`` also times the loop's parts (CPU seconds per run, medians over the repeats, each part exclusive
of the timed parts it calls; the timers add a few µs per call): the residuals, the injectivity barrier (its
full candidate searches apart, setup's included) and the collapse barrier, the crossing guard (its full
searches and partial refreshes apart, setup's included), the flip test, the floating-point placer, the normal equations'
analysis and data, the damped matrix for a factorization, the factorizations, the CG solves with the
last factor, the final validity check, the sliding closed points (located on the mesh, put back on it after
each round), and the rest (the loop itself: Python, the schedule, snapshots); then the set-up (from the
stage's entry to the first round's work) and the finish (from the last round's work to the result: its snapshot,
the final check, the result), the timed parts they call included.
"""

from __future__ import annotations

import argparse
import contextlib
import statistics
import time
import warnings
from collections import defaultdict
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import smocknb
from smocknb.geometry import barrier, lsq
from smocknb.mesh import builtin_mesh, load_mesh
from smocknb.stages import optimize
from smocknb.validity import CrossingGuard

# (label, owner, attribute): the functions whose CPU time --parts reports
PARTS: list[tuple[str, Any, str]] = [
    ("residuals", optimize.TangramEnergy, "values"),
    ("barrier", barrier.InjectivityBarrier, "triplets"),
    ("barrier: full searches", barrier.InjectivityBarrier, "_search"),
    ("barrier setup", barrier.InjectivityBarrier, "__init__"),
    ("collapse", barrier.CollapseBarrier, "triplets"),
    ("guard", optimize.CrossingGuard, "grows"),
    ("guard: full searches", optimize.CrossingGuard, "_rebuild"),
    ("guard: refreshes", optimize.CrossingGuard, "_refresh"),
    ("guard setup", optimize.CrossingGuard, "__init__"),
    ("flip test", optimize.TangleGuard, "tangles"),
    ("placer", optimize.FloatingPlacer, "__call__"),
    ("normal analysis", lsq.DampedNormal, "__init__"),
    ("normal data", lsq.DampedNormal, "load"),
    ("damped matrix", lsq.DampedNormal, "matrix"),
    ("factorizations", lsq.ReusedFactorSolver, "_factor"),
    ("CG", lsq, "_pcg"),
    ("final check", optimize, "fabric_validity"),
    ("sliding: start", optimize._SlideState, "__init__"),
    ("sliding: back on the mesh", optimize._SlideState, "projected"),
]


class PartTimer:
    """CPU seconds and calls per part, exclusive of nested timed parts (a stack of running timers)."""

    def __init__(self) -> None:
        self.cpu: dict[str, float] = defaultdict(float)
        self.calls: dict[str, int] = defaultdict(int)
        self._stack: list[list[float]] = []  # per running part: [its start, CPU of nested parts]
        # CPU clock at the first round's start and at the last round's end (its work's ``serial_blas`` block)
        self.rounds: list[float] = []
        self._saved: list[tuple[Any, str, Any]] = []  # (owner, attribute, original) of the installed timers

    def wrap(self, label: str, fn: Callable[..., Any]) -> Callable[..., Any]:
        def timed(*a: Any, **k: Any) -> Any:
            frame = [time.process_time(), 0.0]
            self._stack.append(frame)
            try:
                return fn(*a, **k)
            finally:
                self._stack.pop()
                spent = time.process_time() - frame[0]
                self.cpu[label] += spent - frame[1]
                self.calls[label] += 1
                if self._stack:
                    self._stack[-1][1] += spent
        return timed

    def install(self) -> None:
        self._saved = [(owner, attr, owner.__dict__[attr]) for _, owner, attr in PARTS
                       if attr in getattr(owner, "__dict__", {})]
        self._saved.append((optimize, "serial_blas", optimize.serial_blas))
        for label, owner, attr in PARTS:
            if hasattr(owner, attr):  # a part the code under test does not have (an older checkout): 0 calls
                setattr(owner, attr, self.wrap(label, getattr(owner, attr)))
        blas = optimize.serial_blas

        @contextlib.contextmanager
        def round_block() -> Iterator[Any]:
            if not self.rounds:
                self.rounds[:] = [time.process_time(), 0.0]
            with blas() as b:
                yield b
            self.rounds[1] = time.process_time()

        optimize.serial_blas = round_block  # type: ignore[assignment]

    def uninstall(self) -> None:
        """Put the timed functions back (the runs paired with another checkout's, whose are not timed)."""
        for owner, attr, fn in reversed(self._saved):
            setattr(owner, attr, fn)
        self._saved = []

    def reset(self) -> None:
        self.cpu.clear()
        self.calls.clear()
        self.rounds.clear()


def _no_band() -> Callable[[], None]:
    kept = lsq.SMALL_BAND_MAX
    lsq.SMALL_BAND_MAX = 0
    return lambda: setattr(lsq, "SMALL_BAND_MAX", kept)


def _no_quick() -> Callable[[], None]:
    kept = dict(optimize.QUICK_DECAY)
    optimize.QUICK_DECAY.clear()
    return lambda: optimize.QUICK_DECAY.update(kept)


def _no_once() -> Callable[[], None]:
    kept = CrossingGuard._count_clearance

    def twice(self: CrossingGuard, Y: Any) -> tuple[int, float]:
        n = self.count(Y)
        return n, (float("nan") if n > self.base else self.clearance(Y))

    CrossingGuard._count_clearance = twice  # type: ignore[method-assign]
    return lambda: setattr(CrossingGuard, "_count_clearance", kept)


def _no_cg() -> Callable[[], None]:
    kept = lsq.ReusedFactorSolver.solve_operator

    def direct(self: Any, matvec: Any, matrix: Any, b: Any, columns: Any = None) -> Any:
        import numpy as np

        self.solves += 1
        self.lu = self._factor(matrix(), columns)
        self.factorizations += 1
        return self.lu.solve(np.ascontiguousarray(b))

    lsq.ReusedFactorSolver.solve_operator = direct  # type: ignore[method-assign]
    return lambda: setattr(lsq.ReusedFactorSolver, "solve_operator", kept)


def _no_renew() -> Callable[[], None]:
    kept = barrier.InjectivityBarrier.RENEW_CLEAR
    barrier.InjectivityBarrier.RENEW_CLEAR = not kept
    return lambda: setattr(barrier.InjectivityBarrier, "RENEW_CLEAR", kept)


# parts of the loop that ``--without`` can switch off: each returns the function that switches it on again
ABLATIONS: dict[str, Callable[[], Callable[[], None]]] = {
    "band": _no_band,  # small systems factorized by CHOLMOD instead of banded Cholesky (lsq.SMALL_BAND_MAX)
    "quick": _no_quick,  # the 'fast' schedule's late decay x0.5 throughout (optimize.QUICK_DECAY)
    "once": _no_once,  # the crossing guard renews its candidates for count and clearance apart (twice a layout)
    "cg": _no_cg,  # every solve factorizes its system and solves it directly (no CG from the last factor)
    "renew": _no_renew,  # the barrier's fresh searches for its clearance bound switched (RENEW_CLEAR; off by default)
}


def ablation_table(p: smocknb.Pipeline, parts: list[str], repeat: int) -> None:
    """``repeat`` pairs of optimize runs of ``p``, the default and one without ``parts``, alternating (so that a
    change of the machine's load hits both alike); prints both medians and the median of the paired ratios."""
    cpu: dict[str, list[float]] = {"default": [], "without": []}
    out: dict[str, str] = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for _ in range(repeat):
            for variant in ("default", "without"):
                undo = [ABLATIONS[x]() for x in parts] if variant == "without" else []
                try:
                    p._cache.pop("optimize", None)
                    c0 = time.process_time()
                    p.run(until="optimize")
                    cpu[variant].append(time.process_time() - c0)
                finally:
                    for u in undo:
                        u()
                r = p.result("optimize")
                out[variant] = f"{r.iterations} rounds, E_shape {r.E_shape:.3g}, converged {r.converged}"
    ratios = [a / b for a, b in zip(cpu["default"], cpu["without"], strict=True)]
    for variant, label in (("default", "default"), ("without", "without " + ", ".join(parts))):
        c = cpu[variant]
        print(f"{label}: optimize CPU median {statistics.median(c):.3f} s ({min(c):.3f}-{max(c):.3f}), {out[variant]}")
    print(f"paired ratio default / without: median {statistics.median(ratios):.2f} "
          f"({min(ratios):.2f}-{max(ratios):.2f})")


def _other_package(root: Path, into: Path) -> Any:
    """The ``smocknb`` package of the checkout at ``root``, copied into ``into`` and imported as
    ``smocknb_other`` (its modules import each other relatively; its built-in patterns are found beside it)."""
    import importlib
    import shutil
    import sys

    shutil.copytree(root / "smocknb", into / "smocknb_other", ignore=shutil.ignore_patterns("__pycache__"))
    if (root / "patterns").is_dir():
        (into / "patterns").symlink_to((root / "patterns").resolve(), target_is_directory=True)
    sys.path.insert(0, str(into))
    return importlib.import_module("smocknb_other")


def _layout_hash(Y: Any) -> str:
    """The first 12 hex digits of the SHA-1 of a layout's float64 bytes: equal for bit-for-bit equal runs."""
    import hashlib

    import numpy as np

    return hashlib.sha1(np.ascontiguousarray(Y, dtype=np.float64).tobytes()).hexdigest()[:12]


def against_table(p: smocknb.Pipeline, mesh_arg: str, args: argparse.Namespace) -> None:
    """``args.repeat`` pairs of optimize runs of ``p`` and of the same case with the package of the checkout
    ``args.against``, alternating in this process; prints both medians and the median paired ratio."""
    import importlib
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        other = _other_package(Path(args.against), Path(tmp))
        omesh = importlib.import_module("smocknb_other.mesh")
        mesh = (omesh.builtin_mesh(mesh_arg.split(":", 1)[1], resolution=args.resolution)
                if mesh_arg.startswith("builtin:") else omesh.load_mesh(mesh_arg))
        q = other.Pipeline(mesh=mesh, pattern=args.pattern, field__lines=args.lines)
        cpu: dict[str, list[float]] = {"this": [], "other": []}
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            q.run(until="open")
            for _ in range(args.repeat):
                for name, pipe in (("this", p), ("other", q)):
                    pipe._cache.pop("optimize", None)
                    c0 = time.process_time()
                    pipe.run(until="optimize")
                    cpu[name].append(time.process_time() - c0)
        ratios = [a / b for a, b in zip(cpu["this"], cpu["other"], strict=True)]
        for name, pipe in (("this checkout", p), (f"{args.against}", q)):
            c = cpu["this" if pipe is p else "other"]
            r = pipe.result("optimize")
            print(f"{name}: optimize CPU median {statistics.median(c):.3f} s ({min(c):.3f}-{max(c):.3f}), "
                  f"{r.iterations} rounds, E_shape {r.E_shape!r}, E_pleat {r.E_pleat!r}, "
                  f"converged {r.converged}, layout {_layout_hash(r.Y_open)}")
        print(f"paired ratio this / other: median {statistics.median(ratios):.2f} "
              f"({min(ratios):.2f}-{max(ratios):.2f})")
        if args.parts:
            set_up_table(p, q, args.repeat)


def set_up_table(p: smocknb.Pipeline, q: Any, repeat: int, inner: int = 20) -> None:
    """With ``--against`` and ``--parts``: two parts of the optimize stage's set-up, this checkout's and the
    other's, ``repeat`` pairs of ``inner`` calls each, alternating: the analysis of the normal equations'
    fixed block (``DampedNormal``, on this case's block as this checkout's loop builds it) and
    ``stress_density`` (on this case's open Tangram). Prints the CPU ms per call (medians), the median paired
    ratio, and whether the two give the same result (the slots, pairs and structure; the density)."""
    import importlib

    import numpy as np

    olsq = importlib.import_module("smocknb_other.geometry.lsq")
    oopt = importlib.import_module("smocknb_other.stages.optimize")
    got: list[tuple[Any, ...]] = []
    init = lsq.DampedNormal.__init__

    def keep(self: Any, *a: Any) -> None:
        got.append(a)
        init(self, *a)

    lsq.DampedNormal.__init__ = keep  # type: ignore[method-assign]
    try:
        p._cache.pop("optimize", None)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            p.run(until="optimize")
    finally:
        lsq.DampedNormal.__init__ = init  # type: ignore[method-assign]
    args = got[0]
    op, oop = p.result("open"), q.result("open")
    names = ("ia_u", "ib_u", "pos_u", "src", "indices", "indptr", "diagpos", "gsel", "gcol")
    a, b = lsq.DampedNormal(*args).ne, olsq.DampedNormal(*args).ne
    same_ne = all(np.array_equal(getattr(a, k), getattr(b, k)) for k in names) and a.n_upper == b.n_upper
    dens = (optimize.stress_density(op.X_open, op.rigid_edges), oopt.stress_density(oop.X_open, oop.rigid_edges))
    cases = [("normal analysis (DampedNormal)", lambda: lsq.DampedNormal(*args),
              lambda: olsq.DampedNormal(*args), same_ne),
             ("stress_density", lambda: optimize.stress_density(op.X_open, op.rigid_edges),
              lambda: oopt.stress_density(oop.X_open, oop.rigid_edges), dens[0] == dens[1])]
    print("| set-up part | this (ms) | other (ms) | paired ratio | same result |")
    print("|---|---|---|---|---|")
    for label, mine, theirs, same in cases:
        t: dict[str, list[float]] = {"this": [], "other": []}
        for _ in range(repeat):
            for name, fn in (("this", mine), ("other", theirs)):
                c0 = time.process_time()
                for _ in range(inner):
                    fn()
                t[name].append(1e3 * (time.process_time() - c0) / inner)
        ratios = [x / y for x, y in zip(t["this"], t["other"], strict=True)]
        print(f"| {label} | {statistics.median(t['this']):.2f} | {statistics.median(t['other']):.2f} | "
              f"{statistics.median(ratios):.2f} ({min(ratios):.2f}-{max(ratios):.2f}) | {same} |")


def factor_table(p: smocknb.Pipeline) -> None:
    """One more optimize run of ``p``, keeping the matrices it factorizes; then the costs of the last one."""
    import numpy as np
    import scipy.sparse as sp

    from smocknb.geometry.arap import _CholmodFactor

    mats: list[Any] = []
    own = lsq.ReusedFactorSolver._factor

    def keep(self: Any, A: Any, columns: Any = None) -> Any:
        mats.append(sp.csc_matrix(A, copy=True))
        return own(self, A, columns)

    lsq.ReusedFactorSolver._factor = keep  # type: ignore[method-assign]
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            p.run(until="optimize")
    finally:
        lsq.ReusedFactorSolver._factor = own  # type: ignore[method-assign]
    A = mats[-1]
    A.sum_duplicates()
    A.sort_indices()
    b = np.random.default_rng(0).normal(size=A.shape[0])

    def ms(fn: Callable[[], Any]) -> float:
        t = []
        for _ in range(20):
            c0 = time.process_time()
            fn()
            t.append(time.process_time() - c0)
        return 1e3 * statistics.median(t)

    band = lsq.ReusedFactorSolver(method="band")
    fb = band._factor(A)
    fc = _CholmodFactor(A)
    n = A.shape[0]
    col = np.repeat(np.arange(n), np.diff(A.indptr))
    searched = lsq._band_order(np.asarray(A.indices, dtype=np.int64), np.asarray(A.indptr), col, n)[1]
    print(f"factorizations per run {len(mats)}; last system {n} unknowns, {A.nnz} entries, "
          f"bandwidth {getattr(fb, 'width', '-')} (reverse Cuthill-McKee; {searched} in the narrowest order "
          "lsq._band_order finds)")
    print(f"CHOLMOD: factorization {ms(lambda: _CholmodFactor(A)):.2f} ms, solve {ms(lambda: fc.solve(b)):.3f} ms")
    print(f"banded: factorization {ms(lambda: band._factor(A)):.2f} ms, solve {ms(lambda: fb.solve(b)):.3f} ms")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--mesh", default=str(Path(__file__).resolve().parent.parent / ".." / "shared" / "meshes" /
                                          "reference" / "hemisphere.obj"))
    ap.add_argument("--pattern", default="arrow")
    ap.add_argument("--lines", type=int, default=241)
    ap.add_argument("--resolution", type=int, default=64, help="resolution of a built-in mesh")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--parts", action="store_true", help="time the loop's parts (see the module's docstring)")
    ap.add_argument("--factor", action="store_true", help="time one factorization and solve by each method")
    ap.add_argument("--without", nargs="+", choices=sorted(ABLATIONS), default=[],
                    help="also run the loop without these parts, alternating with the default (see the docstring)")
    ap.add_argument("--against", default=None, help="a checkout of smocknb to run alternating with this one")
    args = ap.parse_args()
    if args.mesh.startswith("builtin:"):
        mesh = builtin_mesh(args.mesh.split(":", 1)[1], resolution=args.resolution)
    elif not Path(args.mesh).is_file():
        print(f"skipped: {args.mesh} not found")
        return
    else:
        mesh = load_mesh(args.mesh)
    p = smocknb.Pipeline(mesh=mesh, pattern=args.pattern, field__lines=args.lines)
    timer = PartTimer()
    per_run: list[tuple[float, dict[str, float], dict[str, int]]] = []
    ends: list[tuple[float, float]] = []  # per run: CPU s from entry to the first round, the last round to the end
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        p.run(until="open")
        if args.parts:
            timer.install()
        for _ in range(args.repeat):
            timer.reset()
            c0 = time.process_time()
            p._cache.pop("optimize", None)  # only this stage again (force=True would redo them all)
            p.run(until="optimize")
            spent = time.process_time() - c0
            if timer.rounds:
                ends.append((timer.rounds[0] - c0, c0 + spent - timer.rounds[1]))
            res = p.result("optimize")
            per_run.append((spent, dict(timer.cpu), dict(timer.calls)))
            print(f"optimize CPU {spent:.3f} s, {res.iterations} rounds, "
                  f"E_shape {res.E_shape:.4g}, converged {res.converged}", flush=True)
    timer.uninstall()  # the pairs below time both sides alike, without the parts' timers
    if args.without:
        ablation_table(p, args.without, args.repeat)
    if args.against:
        against_table(p, args.mesh, args)
    if args.factor:
        p._cache.pop("optimize", None)
        factor_table(p)
    if args.parts:
        labels = [lab for lab, _, _ in PARTS]
        med = {lab: statistics.median(r[1].get(lab, 0.0) for r in per_run) for lab in labels}
        calls = {lab: per_run[-1][2].get(lab, 0) for lab in labels}
        total = statistics.median(r[0] for r in per_run)
        rest = statistics.median(r[0] - sum(r[1].values()) for r in per_run)
        print("| part | calls per run | CPU ms per run (median) | share |")
        print("|---|---|---|---|")
        for lab in sorted(labels, key=lambda s: -med[s]):
            print(f"| {lab} | {calls[lab]} | {1e3 * med[lab]:.1f} | {med[lab] / total:.0%} |")
        print(f"| rest (loop, schedule, snapshots) | – | {1e3 * rest:.1f} | {rest / total:.0%} |")
        print(f"| optimize | {res.iterations} rounds | {1e3 * total:.1f} | 100% |")
        if ends:
            setup, finish = (statistics.median(e[i] for e in ends) for i in (0, 1))
            print(f"set-up (stage entry to the first round) {1e3 * setup:.1f} ms, finish (the last round to the "
                  f"result) {1e3 * finish:.1f} ms per run (medians, CPU, timed parts included)")


if __name__ == "__main__":
    main()
