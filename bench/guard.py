"""The crossing guard of the optimizer's line search, timed alone on the layouts an optimize really tries.

    python bench/guard.py [--cases saddle sphere] [--lines-saddle 3000] [--lines-sphere 411] [--runs 5]
                          [--cache DIR] [--profile] [--margins 1.0 1.5 2.5]
    python bench/guard.py --against DIR [--reference twisted_square:281 arrow:241] [--runs 30]

For each case the design pipeline runs up to the optimize stage once with a recording guard: every layout the
line search hands to :class:`smocknb.validity.CrossingGuard` (the start layout included) is kept. Then the
guard alone replays that sequence — construction plus one ``grows`` per recorded layout, as the optimizer
calls it — for the guard as it was before (:class:`ReferenceGuard` below, a verbatim copy of the earlier
implementation) and the current one, alternating, ``--runs`` times; printed are CPU seconds
(``time.process_time``, less sensitive to other work on a shared machine than wall clock), medians and
all runs, the number of candidate rebuilds, and whether both guards gave the same answer (count and
accept/reject) on every layout of the sequence.

``--against DIR`` instead replays, for the hemisphere reference cases (``../shared/meshes/reference``;
TWISTED_SQUARE at 281 lines and ARROW at 241, or ``--reference PATTERN:LINES ...``), both the crossing guard
and the injectivity barrier of one optimize run — their construction and every ``grows`` / ``triplets`` call,
as the optimizer made them — with this checkout's classes and with those of the checkout at DIR (its
``smocknb`` package copied and imported under another name), alternating, ``--runs`` pairs; printed are both
medians (CPU ms per run), the median and range of the paired ratios this / DIR, and whether both gave the same
answers (every ``grows`` answer, every ``triplets`` array, bit for bit).

Cases: (a) translational, ``builtin:saddle`` (resolution 40) with the arrow pattern; (b) seamless,
``resch_3`` on the bumpy sphere of ``tests/closed_surfaces.py`` (routed RESCH lines). ``--cache DIR`` keeps
the recorded sequences (pickles) so that a second invocation skips the optimize runs. ``--profile`` prints
a cProfile (CPU time) of one replay of each guard. ``--margins`` also replays the current guard once with
each given margin (a fraction of the median segment length; the guard's own is
``CrossingGuard.MARGIN`` = 0.5): rebuilds, CPU seconds against the default margin in the same run, and
whether the answers stay the same. A last row replays the current grid search with a full rebuild on every
move past the margin (the guard before its partial refresh), ``--runs`` times after the others.
"""

from __future__ import annotations

import argparse
import cProfile
import pickle
import pstats
import statistics
import sys
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from smocknb import validity  # noqa: E402
from smocknb.validity import (  # noqa: E402
    _bounding_discs,
    _near_pairs,
    segment_distance,
)


class ReferenceGuard(validity.CrossingGuard):
    """The crossing guard before its candidate rebuild was made cheaper (kept to compare answers and time):
    candidates from a KD-tree of the segments' bounding discs queried at the largest radius."""

    rebuilds = 0

    def _rebuild(self, Y: np.ndarray) -> None:
        self.rebuilds += 1
        C, r = _bounding_discs(Y, self.S)
        lengths = np.linalg.norm(Y[self.S[:, 1]] - Y[self.S[:, 0]], axis=1)
        self.margin = 0.5 * float(np.median(lengths)) if len(lengths) else 0.0
        i, j, a, b = self._other_line_pairs(*_near_pairs(C, r + 0.5 * self.margin))
        near = segment_distance(Y, a, b) <= self.margin
        self._i, self._j = i[near], j[near]
        self._ref = np.array(Y, dtype=np.float64)

    def _refresh(self, Y: np.ndarray, moved: np.ndarray) -> None:  # before: every move rebuilt all pairs
        self._rebuild(Y)


def record(case: str, lines: int) -> dict[str, Any]:
    """Run the pipeline of ``case`` through optimize and return the guard's arguments and every layout it saw."""
    from smocknb.mesh import Mesh, builtin_mesh
    from smocknb.pipeline import Pipeline
    from smocknb.stages import optimize as opt_stage

    if case == "saddle":
        p = Pipeline(mesh=builtin_mesh("saddle", 40), pattern="arrow", field__lines=lines)
    elif case == "sphere":
        from closed_surfaces import sphere

        V, F = sphere(18, seed=1)
        p = Pipeline(mesh=Mesh(V, F, name="bumpy sphere"), pattern="resch_3", field__lines=lines)
    else:
        raise SystemExit(f"unknown case {case!r}: use saddle or sphere")
    rec: dict[str, Any] = {"layouts": []}
    base = opt_stage.CrossingGuard

    class Recording(base):  # type: ignore[misc, valid-type]
        def __init__(self, Y0, lines_, edges, pleats=None, *rest, **kw):
            rec.update(Y0=np.array(Y0), lines=[np.asarray(ln).copy() for ln in lines_],
                       edges=np.array(edges), pleats=None if pleats is None else [np.asarray(f).copy() for f in pleats])
            super().__init__(Y0, lines_, edges, pleats, *rest, **kw)

        def grows(self, Y):
            rec["layouts"].append(np.array(Y))
            return super().grows(Y)

    opt_stage.CrossingGuard = Recording  # type: ignore[misc]
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            p.run(until="optimize")
    finally:
        opt_stage.CrossingGuard = base  # type: ignore[misc]
    rec["n_lines"] = p.cut.n_lines
    rec["converged"] = p.optimize.converged
    return rec


partial = [0]  # the last replay's partial refreshes (a refresh that falls back to a rebuild not counted)


def replay(cls: type, rec: dict[str, Any]) -> tuple[float, list[int], list[bool], int]:
    """CPU seconds of construction plus one ``grows`` per layout; the counts, the answers and the full
    rebuilds (``partial[0]``: the current guard's partial refreshes in the last replay)."""
    c0 = time.process_time()
    g = cls(rec["Y0"], rec["lines"], rec["edges"], rec["pleats"])
    answers = [g.grows(Y) for Y in rec["layouts"]]
    cpu = time.process_time() - c0
    rebuilds = int(getattr(g, "rebuilds", -1))
    partial[0] = int(getattr(g, "refreshes", 0)) - max(rebuilds - 1, 0)
    counts = [g.count(Y) for Y in rec["layouts"]]  # outside the timing: the count is what the answer compares
    return cpu, counts, answers, rebuilds


class CountingGuard(validity.CrossingGuard):
    """The current guard, counting its rebuilds (for the printout only)."""

    rebuilds = 0
    refreshes = 0

    def _rebuild(self, Y: np.ndarray) -> None:
        self.rebuilds += 1
        super()._rebuild(Y)

    def _refresh(self, Y: np.ndarray, moved: np.ndarray) -> None:
        self.refreshes += 1
        super()._refresh(Y, moved)


class FullRebuildGuard(CountingGuard):
    """The current guard's grid search, but every move past the margin rebuilds all pairs (no partial refresh):
    the guard as it was just before the refresh."""

    def _refresh(self, Y: np.ndarray, moved: np.ndarray) -> None:
        self._rebuild(Y)


def record_optimize(mesh_path: Path, pattern: str, lines: int) -> dict[str, Any]:
    """One optimize run of a reference case; the arguments of its crossing guard and injectivity barrier and
    every layout each was asked about."""
    import smocknb
    from smocknb.mesh import load_mesh
    from smocknb.stages import optimize as opt_stage

    p = smocknb.Pipeline(mesh=load_mesh(str(mesh_path)), pattern=pattern, field__lines=lines)
    rec: dict[str, Any] = {"guard_layouts": [], "barrier_layouts": []}
    guard, barrier = opt_stage.CrossingGuard, opt_stage.InjectivityBarrier

    class Guard(guard):  # type: ignore[misc, valid-type]
        def __init__(self, *a: Any) -> None:
            rec["guard"] = pickle.loads(pickle.dumps(a))
            super().__init__(*a)

        def grows(self, Y: np.ndarray) -> bool:
            rec["guard_layouts"].append(np.array(Y))
            return bool(super().grows(Y))

    class Barrier(barrier):  # type: ignore[misc, valid-type]
        def __init__(self, *a: Any) -> None:
            rec["barrier"] = pickle.loads(pickle.dumps(a))
            super().__init__(*a)

        def triplets(self, Y: np.ndarray) -> Any:
            rec["barrier_layouts"].append(np.array(Y))
            return super().triplets(Y)

    opt_stage.CrossingGuard, opt_stage.InjectivityBarrier = Guard, Barrier  # type: ignore[misc]
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            p.run(until="optimize")
    finally:
        opt_stage.CrossingGuard, opt_stage.InjectivityBarrier = guard, barrier  # type: ignore[misc]
    rec["n_lines"] = p.cut.n_lines
    return rec


def replay_both(pkg: Any, rec: dict[str, Any]) -> tuple[float, list[bool], list[Any]]:
    """CPU seconds of the guard's and the barrier's construction and calls of ``rec`` with the classes of the
    package ``pkg``; the guard's answers and the barrier's triplets."""
    c0 = time.process_time()
    g = pkg.validity.CrossingGuard(*rec["guard"])
    answers = [bool(g.grows(Y)) for Y in rec["guard_layouts"]]
    b = pkg.geometry.barrier.InjectivityBarrier(*rec["barrier"])
    trips = [b.triplets(Y) for Y in rec["barrier_layouts"]]
    return time.process_time() - c0, answers, trips


def against(args: argparse.Namespace) -> None:
    """``--against DIR``: the guard and the barrier of the reference cases, this checkout's and DIR's, replayed
    alternately (see the module's docstring)."""
    import importlib
    import tempfile

    from optimize_case import _other_package

    import smocknb
    import smocknb.geometry.barrier
    import smocknb.validity

    mesh = ROOT.parent / "shared" / "meshes" / "reference" / "hemisphere.obj"
    if not mesh.is_file():
        print(f"skipped: {mesh} not found")
        return
    print("| case | lines | guard calls | barrier calls | CPU ms per run, this (median) | DIR (median) "
          "| paired ratio this / DIR (median; range) | identical answers |")
    print("|---" * 8 + "|")
    with tempfile.TemporaryDirectory() as tmp:
        other = _other_package(Path(args.against), Path(tmp))
        for mod in ("validity", "geometry.barrier"):
            importlib.import_module(f"{other.__name__}.{mod}")
        for case in args.reference:
            pattern, lines = case.split(":")
            rec = record_optimize(mesh, pattern, int(lines))
            cpu: dict[str, list[float]] = {"this": [], "other": []}
            out: dict[str, Any] = {}
            for _ in range(args.runs):
                for name, pkg in (("this", smocknb), ("other", other)):
                    t, answers, trips = replay_both(pkg, rec)
                    cpu[name].append(t)
                    out[name] = (answers, trips)
            same = out["this"][0] == out["other"][0] and all(
                all(np.array_equal(x, y) for x, y in zip(u, v, strict=True))
                for u, v in zip(out["this"][1], out["other"][1], strict=True))
            ratios = [a / b for a, b in zip(cpu["this"], cpu["other"], strict=True)]
            print(f"| {pattern} | {rec['n_lines']} | {len(rec['guard_layouts'])} | {len(rec['barrier_layouts'])} "
                  f"| {1e3 * statistics.median(cpu['this']):.1f} | {1e3 * statistics.median(cpu['other']):.1f} "
                  f"| {statistics.median(ratios):.2f}; {min(ratios):.2f}-{max(ratios):.2f} | {same} |", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--against", default=None,
                    help="replay the reference cases' guard and barrier with this checkout and the one at this path")
    ap.add_argument("--reference", nargs="+", default=["twisted_square:281", "arrow:241"],
                    help="PATTERN:LINES reference cases on hemisphere.obj for --against")
    ap.add_argument("--cases", nargs="+", default=["saddle", "sphere"])
    ap.add_argument("--lines-saddle", type=int, default=3000)
    ap.add_argument("--lines-sphere", type=int, default=411)
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--cache", type=Path, default=None)
    ap.add_argument("--profile", action="store_true")
    ap.add_argument("--margins", nargs="*", type=float, default=[])
    args = ap.parse_args()
    if args.against:
        against(args)
        return
    print("| case | lines | segments+edges | guard calls | rebuilds before / after | CPU s before (median; runs) "
          "| CPU s after (median; runs) | speed-up | identical answers |")  # after: full rebuilds (+ partial refreshes)
    print("|---" * 9 + "|")
    for case in args.cases:
        lines = args.lines_saddle if case == "saddle" else args.lines_sphere
        path = args.cache / f"guard_{case}_{lines}.pkl" if args.cache else None
        if path is not None and path.exists():
            rec = pickle.loads(path.read_bytes())
        else:
            rec = record(case, lines)
            if path is not None:
                path.parent.mkdir(parents=True, exist_ok=True)
                path.write_bytes(pickle.dumps(rec))
        before: list[float] = []
        after: list[float] = []
        same = True
        rb = ra = -1
        for _ in range(args.runs):
            t_old, c_old, a_old, rb = replay(ReferenceGuard, rec)
            t_new, c_new, a_new, ra = replay(CountingGuard, rec)
            before.append(t_old)
            after.append(t_new)
            same &= c_old == c_new and a_old == a_new
        if args.profile:
            for cls in (ReferenceGuard, CountingGuard):
                prof = cProfile.Profile(time.process_time)
                prof.enable()
                replay(cls, rec)
                prof.disable()
                print(f"\n--- {case}: {cls.__name__}", file=sys.stderr)
                pstats.Stats(prof, stream=sys.stderr).sort_stats("cumulative").print_stats(18)
        n_seg = len(validity.CrossingGuard(rec["Y0"], rec["lines"], rec["edges"], rec["pleats"]).S)
        mb, ma = statistics.median(before), statistics.median(after)
        print(f"| {case} | {rec['n_lines']} | {n_seg} | {len(rec['layouts'])} | {rb} / {ra} (+ {partial[0]} partial) | "
              f"{mb:.3f}; "
              + ", ".join(f"{t:.3f}" for t in before) + f" | {ma:.3f}; " + ", ".join(f"{t:.3f}" for t in after)
              + f" | {mb / ma:.2f}x | {same} |", flush=True)
        full = [replay(FullRebuildGuard, rec) for _ in range(args.runs)]
        mf = statistics.median(r[0] for r in full)
        print(f"|   grid search, every move a full rebuild | | | | {full[0][3]} | | {mf:.3f}; "
              + ", ".join(f"{r[0]:.3f}" for r in full) + f" | {mf / ma:.2f}x slower than after | "
              f"{all(r[1] == full[0][1] for r in full) and full[0][1] == replay(CountingGuard, rec)[1]} |", flush=True)
        for f in args.margins:
            default = validity.CrossingGuard.MARGIN
            t0, c0, a0, _ = replay(CountingGuard, rec)
            CountingGuard.MARGIN = f
            try:
                t1, c1, a1, r1 = replay(CountingGuard, rec)
            finally:
                CountingGuard.MARGIN = default
            print(f"|   margin {f:g} × median length | | | | {r1} | {t0:.3f} (margin {default:g}) | {t1:.3f} "
                  f"| {t1 / t0:.2f}x slower | {c0 == c1 and a0 == a1} |", flush=True)


if __name__ == "__main__":
    main()
