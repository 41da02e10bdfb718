"""Alg. 2 (the disk field) with its smoothing system ordered once vs a fresh factorization per iteration.

    python bench/field_factor.py [--runs 5] [--alternatives | --eigen | --cholmod | --cholesky | --cg | --panels
                                 | --profile | --precondition | --banded | --dump FILE | --compare FILE
                                 | --against DIR]

Times ``coupled_curl_free_fields`` both ways, interleaved, on the reference meshes of DESIGN.md §4 (read from
``../shared/meshes/reference/`` when present) and on procedural hemispheres, and prints median CPU seconds
and the largest difference of the two parameterizations (relative to its extent). "fresh" is the previous
code path: ``spd_factor`` (minimum-degree ordering and factorization) of ``λ_s S + λ_c M`` every iteration.

``--alternatives`` measures, on the same meshes, what else could replace the factorization of every
iteration: one numeric factorization under other fill-reducing orderings (its CPU seconds and the nonzeros
of ``L``), one solve for U and V, and conjugate gradients on ``λ S + λ_c M`` preconditioned by the factor of
the previous iteration's ``λ / 0.8`` (or of ``λ / 0.8^k``): the CG iterations to a relative residual of
1e-14 (what the field's tests ask: the same field to round-off) and their CPU seconds; and the smoothest
field's eigen-solve (its own shift-invert Lanczos solve with the shifted factor, ARPACK's when that does not
converge within its step budget) against the previous code's inverse iteration and ARPACK's solve alone,
interleaved, with the solves each takes; ``--eigen`` prints only that table.

``--cholmod`` times the field's two kinds of factorization, a round of Alg. 2 (complex Hermitian, on the
faces) and the Poisson system (real, on the vertices), by SuperLU as the stage makes them and by CHOLMOD
(``cholespy``, which factors real matrices only: the smoothing system as its real form of twice the size).

``--cholesky`` times the field's factors as the stage makes them, by CHOLMOD's simplicial Cholesky
(``PatternCholesky``: its analysis, made once per pattern, one numeric factorization and one solve of two
right-hand sides) against SuperLU as the stage made them before (``FIELD_CHOLESKY = False``: a numeric ``LU``
in the computed order of the smoothing system; ordering and ``LU`` of the Poisson system), interleaved, with
the solutions' largest relative difference; then the disk field stage afresh (``compute_field``) on the
side-by-side cases both ways, alternating, with the median of the paired ratios and the largest Δuv / extent.
``--alternatives`` measures SuperLU's factors (it sets ``FIELD_CHOLESKY = False``).

``--cg`` times the disk stage's Alg. 2 ('fast' schedule) as it runs — rounds with ``λ_s / λ_c ≤ CG_RATIO``
by conjugate gradients from the last round's solution — against a factorization in every round,
interleaved, with the counts and the largest difference of the parameterizations.

``--profile`` profiles the disk field stage afresh (``compute_field``, the kept parameterizations forgotten
before every run) with cProfile and prints, per phase, its calls and CPU milliseconds per run (cumulative,
profiler overhead included, so a little above the stage's own seconds), and the bytes the cache keeps for
the mesh's parameterization.

``--precondition`` replays the 'fast' schedule's rounds of Alg. 2 and prints, per round, the iterations of
conjugate gradients (from the last round's solution, to ``CG_RTOL``) preconditioned by the eigen-solve's
factor and by the previous round's factor, each iteration one solve, with the CPU ms of the latter against a
numeric factorization and one solve; and the Lanczos solves of the smoothest field with the eigen-solve's
shifted factor against the first round's factor (one factorization fewer).

``--banded`` tries LAPACK's banded Cholesky (``smocknb.geometry.lsq.BandedCholesky``: the band order of
reverse Cuthill–McKee or a pseudo-peripheral breadth-first search, computed once per matrix pattern) on
the field's factorizations: per system (the eigen-solve's shifted operator and a round of Alg. 2, complex
Hermitian on the faces, factored by ``zpbtrf``; the Poisson system, real on the vertices, by ``dpbtrf``)
the unknowns, the band width ``w`` and ``n·w²``, whether ``pbtrf`` found it positive definite, the CPU ms of
the band order, of one numeric factorization and of one solve by SuperLU (as the stage makes them) and by
the band, and the solutions' largest relative difference; then the whole disk stage (``compute_field``
afresh) with SuperLU, with every factor banded and with the Poisson factor alone banded, interleaved.

``--dump FILE`` writes the field stage's results (parameterization, kept lines and their 3D points) on the
side-by-side cases of DESIGN.md §4 and on the realistic surfaces (ARROW, 300 lines) to an ``.npz``; run with
another checkout's code first (``PYTHONPATH=OTHER python bench/field_factor.py --dump FILE``), then
``--compare FILE`` computes the same with this code and prints, per case, the largest change of ``uv``
relative to its extent, whether the same lines are kept, and the largest change of their 3D points relative
to the mesh's extent.

``--against DIR`` loads another checkout's package (``DIR/smocknb``, e.g. main unpacked by ``git archive``)
beside this one in the same process and times the disk field stage afresh (``compute_field``, both caches
cleared before every call) of the two, interleaved, on the side-by-side cases: a change of the machine's load
hits both alike. Printed per case: the median CPU seconds of each, their ratio, the median of the ratios of
the pairs (this / other, each pair one call of each in turn) and the largest Δuv / extent.

``--panels`` times the whole disk field stage (``compute_field``: frames, eigen-solve, Alg. 2, Y_closed) with
the field's SuperLU factors under ``SUPERLU_PANELS`` against SuperLU's own panel and supernode sizes,
interleaved, with the largest differences of the parameterization and of Y_closed.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from pathlib import Path
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.sparse.csgraph import reverse_cuthill_mckee

import smocknb.geometry.field as gf
from smocknb.geometry.lsq import spd_factor
from smocknb.mesh import Mesh, builtin_mesh, load_mesh
from smocknb.surfaces import realistic_surface

REF = Path(__file__).resolve().parent.parent / ".." / "shared" / "meshes" / "reference"


class Fresh:
    """The previous path: a full factorization of ``a S + b M`` per call."""

    def __init__(self, S: sp.spmatrix, area: np.ndarray, first: tuple[float, float] | None = None) -> None:
        self.S, self.M = S, sp.diags(area.astype(np.complex128))  # ``first``: ShiftedFactors' hint, not needed

    def factor(self, a: float, b: float) -> Any:
        return spd_factor(a * self.S + b * self.M)


def _cpu(f: Any, runs: int) -> tuple[float, Any]:
    """Median CPU seconds of ``runs`` calls of ``f`` and its last result."""
    ts, out = [], None
    for _ in range(runs):
        c = time.process_time()
        out = f()
        ts.append(time.process_time() - c)
    return statistics.median(ts), out


def _pcg(A: sp.csr_matrix, pre: Any, B: np.ndarray, rtol: float) -> tuple[np.ndarray, int]:
    """Block CG for Hermitian positive definite ``A`` (columns of ``B`` at once), preconditioner ``pre``."""
    X = np.zeros_like(B)
    R = B.copy()
    Z = pre.solve(R)
    P = Z.copy()
    rz = np.sum(np.conj(R) * Z, axis=0).real
    bn = np.linalg.norm(B, axis=0)
    k = 0
    for k in range(1, 200):  # noqa: B007
        AP = A @ P
        alpha = rz / np.sum(np.conj(P) * AP, axis=0).real
        X += alpha * P
        R -= alpha * AP
        if np.all(np.linalg.norm(R, axis=0) <= rtol * bn):
            break
        Z = pre.solve(R)
        rz_new = np.sum(np.conj(R) * Z, axis=0).real
        P = Z + (rz_new / rz) * P
        rz = rz_new
    return X, k


def alternatives(meshes: list[Mesh], runs: int) -> None:
    gf.FIELD_CHOLESKY = False  # SuperLU's factors (the orderings and preconditioners below are SuperLU's)
    print("| mesh | faces | ordering | nnz(L) | factorization CPU ms |")
    print("|---|---|---|---|---|")
    for mesh in meshes:
        fr = gf.face_frames(mesh.V, mesh.F)
        sf = gf.shifted_factors(fr)
        A = sf.matrix(1.0, 0.1)  # in the minimum-degree order already
        orders = {"minimum degree (used)": np.arange(A.shape[0]),
                  "COLAMD": np.argsort(spd_factor(A, "COLAMD").perm_c),
                  "reverse Cuthill-McKee": np.asarray(reverse_cuthill_mckee(A.tocsr(), symmetric_mode=True))}
        for name, old in orders.items():
            Ap = A[old][:, old].tocsc()
            Ap.sort_indices()
            t, lu = _cpu(lambda Ap=Ap: spla.splu(Ap, permc_spec="NATURAL", **gf.SUPERLU_PANELS,
                                                 options={"SymmetricMode": True, "DiagPivotThresh": 0.0}), runs)
            print(f"| {mesh.name} | {len(mesh.F)} | {name} | {lu.L.nnz} | {1e3 * t:.1f} |", flush=True)
    print("\n| mesh | faces | factor of | CG iterations (rtol 1e-14) | CG CPU ms | one factorization CPU ms | "
          "one solve (U, V) CPU ms | max |Δ| / max |X| |")
    print("|---|---|---|---|---|---|---|---|")
    rng = np.random.default_rng(0)
    for mesh in meshes:
        fr = gf.face_frames(mesh.V, mesh.F)
        sf = gf.shifted_factors(fr)
        m = len(fr.area)
        B = (rng.standard_normal((m, 2)) + 1j * rng.standard_normal((m, 2))) * fr.area[:, None]
        lam = 1.0
        t_fac, lu = _cpu(lambda: sf.factor(lam, 0.1), runs)  # noqa: B023
        t_sol, _ = _cpu(lambda: lu.solve(B), runs)  # noqa: B023
        for k in (1, 2, 4):
            pre = sf.factor(lam / 0.8**k, 0.1)  # CG runs in the factor's (permuted) order: pre.lu, B[sf.old]
            A = sf.matrix(lam, 0.1).tocsr()
            t_cg, (X, its) = _cpu(lambda pre=pre, A=A: _pcg(A, pre.lu, B[sf.old], 1e-14), runs)  # noqa: B023
            exact = lu.solve(B)[sf.old]
            err = float(np.abs(X - exact).max() / np.abs(exact).max())
            print(f"| {mesh.name} | {m} | λ / 0.8^{k} | {its} | {1e3 * t_cg:.1f} | {1e3 * t_fac:.1f} | "
                  f"{1e3 * t_sol:.2f} | {err:.1e} |", flush=True)


class _Counted:
    """A factor that counts its solves."""

    def __init__(self, lu: Any) -> None:
        self.lu, self.solves = lu, 0

    def solve(self, b: np.ndarray) -> np.ndarray:
        self.solves += 1
        return self.lu.solve(b)


def cholmod(meshes: list[Mesh], runs: int) -> None:
    """The field's factorizations by SuperLU (as the stage makes them) against CHOLMOD (``cholespy``, METIS
    order, real only: the complex Hermitian smoothing system as its real form of twice the size), interleaved:
    CPU ms per factorization and per solve of the two right-hand sides of a round, and the solutions' largest
    relative difference."""
    from cholespy import CholeskySolverD, MatrixType

    print("\n| mesh | faces | system | unknowns (SuperLU / CHOLMOD) | SuperLU factor ms | CHOLMOD factor ms | "
          "SuperLU solve ms | CHOLMOD solve ms | max rel. Δx |")
    print("|---|---|---|---|---|---|---|---|---|")

    def chol(A: sp.spmatrix) -> Any:
        C = sp.csr_matrix(A)
        C.sort_indices()
        return CholeskySolverD(C.shape[0], C.indptr.astype(np.int32), C.indices.astype(np.int32),
                               np.ascontiguousarray(C.data, dtype=np.float64), MatrixType.CSR)

    rng = np.random.default_rng(0)
    for mesh in meshes:
        fr = gf.face_frames(mesh.V, mesh.F)
        sf = gf.shifted_factors(fr)
        m = len(fr.area)
        A = sf.matrix(10.0, 0.1)  # the first round of Alg. 2 (permuted order, which SuperLU factors as is)
        R = gf._complex_to_real(A)
        P = gf.Poisson(fr)
        L = sp.csc_matrix((P.GtW @ fr.G)[1:][:, 1:])
        for name, lu_of, ch_of, n_lu, to_real, from_real in (
            ("Alg. 2 round (λ_s = 10)", lambda A=A: gf.field_factor(A, "NATURAL"), lambda R=R: chol(R), m,
             lambda B: np.concatenate([B.real, B.imag]), lambda X, m=m: X[:m] + 1j * X[m:]),
            ("Poisson", lambda L=L: gf.field_factor(L), lambda L=L: chol(L), L.shape[0], lambda B: B, lambda X: X),
        ):
            B = rng.normal(size=(n_lu, 2)) + (1j * rng.normal(size=(n_lu, 2)) if name != "Poisson" else 0.0)
            Br = np.ascontiguousarray(to_real(B))
            t: dict[str, list[float]] = {"lu": [], "ch": [], "lus": [], "chs": []}
            for _ in range(runs):
                c = time.process_time()
                lu = lu_of()
                t["lu"].append(time.process_time() - c)
                c = time.process_time()
                ch = ch_of()
                t["ch"].append(time.process_time() - c)
                c = time.process_time()
                X = lu.solve(np.ascontiguousarray(B))
                t["lus"].append(time.process_time() - c)
                Xr = np.empty_like(Br)
                c = time.process_time()
                ch.solve(Br, Xr)
                t["chs"].append(time.process_time() - c)
            dx = float(np.abs(from_real(Xr) - X).max() / np.abs(X).max())
            med = {k: 1e3 * statistics.median(v) for k, v in t.items()}
            print(f"| {mesh.name} | {m} | {name} | {n_lu} / {Br.shape[0]} | {med['lu']:.2f} | {med['ch']:.2f} | "
                  f"{med['lus']:.2f} | {med['chs']:.2f} | {dx:.1e} |", flush=True)


def _inverse_iteration(lu: Any, area: np.ndarray, max_iterations: int = 40, tol: float = 1e-13) -> Any:
    """The previous first try of ``smoothest_field`` (for comparison): inverse iteration with the shifted
    factor, ``x ← lu⁻¹ M x`` M-normalised until its direction changes by less than ``tol``; None when the
    measured rate could not get there within ``max_iterations`` steps (given up after 5; ARPACK then ran)."""
    x = np.ones(len(area), dtype=np.complex128)
    x /= np.sqrt(area.sum())
    prev = np.inf
    for k in range(1, max_iterations + 1):
        y = lu.solve(area * x)
        y /= np.sqrt(float(area @ (y.real**2 + y.imag**2)))
        p = np.vdot(y, area * x)
        d = y * (p / max(abs(p), 1e-300)) - x
        x = y
        change = float(np.sqrt(area @ (d.real**2 + d.imag**2)))
        if change < tol:
            return x
        rate = change / prev
        if k >= 5 and (rate >= 1.0 or change * rate ** (max_iterations - k) > tol):
            return None
        prev = change
    return None


def eigen_solves(meshes: list[Mesh], runs: int) -> None:
    """`smoothest_field` as it runs (its own Lanczos solve first), with the previous inverse iteration in its
    place, and with ARPACK's shift-invert solve alone, interleaved: CPU ms, the solves and the differences."""
    print("\n| mesh | faces | own Lanczos: converged, solves | inverse iteration (previous): converged, solves | "
          "smoothest_field CPU ms | with inverse iteration CPU ms | ARPACK alone CPU ms | max |Δ U| to ARPACK "
          "(phase removed): Lanczos, inverse iteration |")
    print("|---|---|---|---|---|---|---|---|")
    own = gf._shift_invert_lanczos
    variants = {"own": own, "inverse": _inverse_iteration, "arpack": lambda lu, area: None}
    for mesh in meshes:
        fr = gf.face_frames(mesh.V, mesh.F)
        D = gf.smoothness_operator(fr)
        sf = gf.shifted_factors(fr, D)
        t: dict[str, list[float]] = {k: [] for k in variants}
        out: dict[str, np.ndarray] = {}
        try:
            for _ in range(runs):
                for key, f in variants.items():
                    gf._shift_invert_lanczos = f  # type: ignore[assignment]
                    c = time.process_time()
                    out[key] = gf.smoothest_field(fr, D, sf)
                    t[key].append(time.process_time() - c)
        finally:
            gf._shift_invert_lanczos = own  # type: ignore[assignment]
        shift = 1e-8 * float(gf._complex_to_real(D.conj().T @ D).diagonal().mean())
        cells = []
        for f in (own, _inverse_iteration):
            counted = _Counted(sf.factor(1.0, 2.0 * shift))
            ok = f(counted, fr.area) is not None
            cells.append(f"{'yes' if ok else 'no (ARPACK ran)'}, {counted.solves}")
        ref = out["arpack"]

        def diff(U: np.ndarray, ref: np.ndarray = ref) -> float:
            ph = np.vdot(U, ref)
            return float(np.abs(U * ph / abs(ph) - ref).max())

        med = {k: 1e3 * statistics.median(v) for k, v in t.items()}
        print(f"| {mesh.name} | {len(mesh.F)} | {cells[0]} | {cells[1]} | {med['own']:.1f} | {med['inverse']:.1f} | "
              f"{med['arpack']:.1f} | {diff(out['own']):.1e}, {diff(out['inverse']):.1e} |", flush=True)


def cg_rounds(meshes: list[Mesh], runs: int) -> None:
    """The disk stage's Alg. 2 (the 'fast' schedule) with its late rounds by conjugate gradients
    (``cg_ratio=CG_RATIO``) against a factorization in every round, interleaved in this process."""
    from smocknb.stages.field import disk_schedule

    rounds, decay = disk_schedule("fast", 30)
    print(f"\n| mesh | faces | factorizations / CG rounds / CG iterations | every round factorized CPU ms | "
          f"CG for λ_s/λ_c ≤ {gf.CG_RATIO:g} CPU ms | ratio | max Δuv / extent |")
    print("|---|---|---|---|---|---|---|")
    for mesh in meshes:
        fr = gf.face_frames(mesh.V, mesh.F)
        D = gf.smoothness_operator(fr)
        sf = gf.shifted_factors(fr, D)
        U0 = gf.smoothest_field(fr, D, sf)
        P = gf.Poisson(fr)
        t: dict[float, list[float]] = {0.0: [], gf.CG_RATIO: []}
        out: dict[float, Any] = {}
        for _ in range(runs):
            for ratio in t:
                st: dict[str, int] = {}
                c = time.process_time()
                u, v, _ = gf.coupled_curl_free_fields(fr, U0, iterations=rounds, decay=decay, factors=sf, poisson=P,
                                                     cg_ratio=ratio, stats=st)
                t[ratio].append(time.process_time() - c)
                out[ratio] = (np.stack([u, v], axis=1), st)
        (uv0, _), (uv1, st) = out[0.0], out[gf.CG_RATIO]
        a, b = statistics.median(t[0.0]), statistics.median(t[gf.CG_RATIO])
        print(f"| {mesh.name} | {len(mesh.F)} | {st['factorizations']} / {st['cg_rounds']} / {st['cg_iterations']} | "
              f"{1e3 * a:.1f} | {1e3 * b:.1f} | {b / a:.2f} | {np.abs(uv1 - uv0).max() / np.ptp(uv0):.1e} |",
              flush=True)


def panels(meshes: list[Mesh], runs: int) -> None:
    """``compute_field`` (disk, translational) with ``gf.SUPERLU_PANELS`` against SuperLU's defaults."""
    import smocknb
    import smocknb.stages.field as field_stage
    from smocknb.stages.field import compute_field

    print(f"\n| mesh | faces | SuperLU defaults CPU ms | {gf.SUPERLU_PANELS} CPU ms | ratio | max Δuv / extent | "
          "max ΔY_closed / extent |")
    print("|---|---|---|---|---|---|---|")
    own = dict(gf.SUPERLU_PANELS)
    for mesh in meshes:
        pipe = smocknb.Pipeline(mesh=mesh, pattern="arrow", field__lines=241).run(until="closing")
        inputs = {"mesh": pipe.target(), "closing": pipe.closing, "pattern": pipe.pattern}
        prm = pipe.params("field")
        t: dict[str, list[float]] = {"default": [], "panels": []}
        out: dict[str, Any] = {}
        for _ in range(runs):
            for key, opts in (("default", {}), ("panels", own)):
                gf.SUPERLU_PANELS = opts
                getattr(field_stage, "clear_cache", lambda: None)()  # computed afresh, not the kept field
                c = time.process_time()
                out[key] = compute_field(inputs, prm)
                t[key].append(time.process_time() - c)
        gf.SUPERLU_PANELS = own
        r0, r1 = out["default"], out["panels"]
        ext = float(np.ptp(mesh.V, axis=0).max())
        dy = np.abs(np.where(r0.keep[..., None], r1.line_xyz - r0.line_xyz, 0.0)).max() / ext
        same = bool(np.array_equal(r0.keep, r1.keep))
        a, b = statistics.median(t["default"]), statistics.median(t["panels"])
        print(f"| {mesh.name} | {len(mesh.F)} | {1e3 * a:.1f} | {1e3 * b:.1f} | {b / a:.2f} | "
              f"{np.abs(r1.uv - r0.uv).max() / np.ptp(r0.uv):.1e} | {dy:.1e}{'' if same else ' (other lines kept)'} |",
              flush=True)


class _ZBand:
    """``solve(B)`` with a complex Hermitian band factor (LAPACK ``zpbtrf``) in the order ``perm``."""

    def __init__(self, c: np.ndarray, perm: np.ndarray) -> None:
        self.c, self.perm = c, perm

    def solve(self, B: np.ndarray) -> np.ndarray:
        from scipy.linalg.lapack import zpbtrs

        x, info = zpbtrs(self.c, np.asarray(B, dtype=np.complex128)[self.perm], lower=1)
        if info != 0:
            raise np.linalg.LinAlgError(f"zpbtrs info {info}")
        out = np.empty_like(x)
        out[self.perm] = x
        return out


class BandedShifted(gf.ShiftedFactors):
    """:class:`~smocknb.geometry.field.ShiftedFactors` with banded Cholesky factors: the band layout of
    ``S`` plus every diagonal slot from :meth:`BandedCholesky.of` (no size limit), ``S`` scattered into the
    (w + 1, m) lower band once; each :meth:`factor` scales it, adds ``b M`` to the diagonal row and calls
    ``zpbtrf``."""

    def __init__(self, S: sp.spmatrix, M: np.ndarray, first: tuple[float, float] | None = None) -> None:
        from smocknb.geometry.lsq import BandedCholesky

        m = S.shape[0]
        C = sp.coo_matrix(S, dtype=np.complex128)
        diag = np.arange(m)
        P = sp.coo_matrix((np.concatenate([C.data, np.zeros(m)]), (np.concatenate([C.row, diag]),
                           np.concatenate([C.col, diag]))), shape=(m, m)).tocsc()  # S and every diagonal slot
        P.sum_duplicates()
        P.sort_indices()
        band = BandedCholesky.of(P.indices, P.indptr, m, max_work=np.inf)
        assert band is not None
        flat = np.zeros((band.width + 1) * m, dtype=np.complex128)
        flat[band.flat] = P.data[band.sel]
        self.band = flat.reshape(m, band.width + 1).T  # (w + 1, m), Fortran order
        self.perm, self.width, self.m = band.perm, band.width, m
        self.m_diag = np.asarray(M, dtype=np.float64)[band.perm]
        self.S = sp.csr_matrix(S, dtype=np.complex128)

    def factor(self, a: float, b: float) -> Any:  # type: ignore[override]
        from scipy.linalg.lapack import zpbtrf

        ab = a * self.band
        ab[0] += b * self.m_diag
        c, info = zpbtrf(ab, lower=1, overwrite_ab=1)
        if info != 0:
            raise np.linalg.LinAlgError(f"not positive definite (zpbtrf info {info})")
        return _ZBand(c, self.perm)


class BandedPoisson(gf.Poisson):
    """:class:`~smocknb.geometry.field.Poisson` with its factor from :class:`BandedCholesky` (``dpbtrf``)."""

    def __init__(self, fr: gf.FaceFrames) -> None:
        from smocknb.geometry.lsq import BandedCholesky

        self.fr, self.m = fr, len(fr.area)
        W = sp.diags(np.concatenate([fr.area, fr.area]))
        self.GtW = (fr.G.T @ W).tocsr()
        L = (self.GtW @ fr.G).tocsc()
        self.n = L.shape[0]
        self.keep = np.arange(1, self.n)
        Lk = sp.csc_matrix(L[self.keep][:, self.keep])
        Lk.sum_duplicates()
        Lk.sort_indices()
        band = BandedCholesky.of(Lk.indices, Lk.indptr, self.n - 1, max_work=np.inf)
        assert band is not None
        lu = band.factor(Lk.data)
        if lu is None:
            raise np.linalg.LinAlgError("Poisson system not positive definite (dpbtrf)")
        self.lu = lu


def banded(meshes: list[Mesh], runs: int) -> None:
    """The field's factorizations by SuperLU against LAPACK's banded Cholesky, then the stage both ways."""
    import smocknb
    import smocknb.stages.field as field_stage
    from smocknb.geometry.lsq import BandedCholesky

    print("\n| mesh | system | unknowns | band w | n·w² (M) | definite (pbtrf) | band order ms | SuperLU factor ms | "
          "band factor ms | SuperLU solve ms | band solve ms | max rel. Δx |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    rng = np.random.default_rng(0)
    for mesh in meshes:
        fr = gf.face_frames(mesh.V, mesh.F)
        sf = gf.shifted_factors(fr)
        shift = gf.eigen_shift(sf.S)
        P = gf.Poisson(fr)
        L = sp.csc_matrix((P.GtW @ fr.G)[1:][:, 1:])
        L.sort_indices()
        systems: list[tuple[str, Any, Any]] = [
            ("eigen-solve S + 2·shift·M", sf.matrix(1.0, 2.0 * shift), lambda A: gf.field_factor(A, "NATURAL")),
            ("Alg. 2 round (λ_s = 10)", sf.matrix(10.0, 0.1), lambda A: gf.field_factor(A, "NATURAL")),
            ("Poisson", L, gf.field_factor)]
        for name, A, lu_of in systems:
            A = sp.csc_matrix(A)
            A.sort_indices()
            n = A.shape[0]
            t: dict[str, list[float]] = {"order": [], "lu": [], "band": [], "lus": [], "bands": []}
            B = rng.normal(size=n) + (1j * rng.normal(size=n) if np.iscomplexobj(A.data) else 0.0)
            ok = True
            for _ in range(runs):
                c = time.process_time()
                bc = BandedCholesky.of(A.indices, A.indptr, n, max_work=np.inf)
                t["order"].append(time.process_time() - c)
                assert bc is not None
                c = time.process_time()
                lu = lu_of(A)
                t["lu"].append(time.process_time() - c)
                c = time.process_time()
                if np.iscomplexobj(A.data):
                    from scipy.linalg.lapack import zpbtrf

                    flat = np.zeros((bc.width + 1) * n, dtype=np.complex128)
                    flat[bc.flat] = A.data[bc.sel]
                    cz, info = zpbtrf(flat.reshape(n, bc.width + 1).T, lower=1, overwrite_ab=1)
                    fac: Any = _ZBand(cz, bc.perm) if info == 0 else None
                else:
                    fac = bc.factor(A.data)
                t["band"].append(time.process_time() - c)
                ok = ok and fac is not None
                c = time.process_time()
                X = lu.solve(B)
                t["lus"].append(time.process_time() - c)
                c = time.process_time()
                Xb = fac.solve(B) if fac is not None else X
                t["bands"].append(time.process_time() - c)
            dx = float(np.abs(Xb - X).max() / np.abs(X).max())
            med = {k: 1e3 * statistics.median(v) for k, v in t.items()}
            print(f"| {mesh.name} | {name} | {n} | {bc.width} | {n * bc.width**2 / 1e6:.1f} | "
                  f"{'yes' if ok else 'no'} | "
                  f"{med['order']:.2f} | {med['lu']:.2f} | {med['band']:.2f} | {med['lus']:.2f} | {med['bands']:.2f} | "
                  f"{dx:.1e} |", flush=True)
    print("\n| mesh | faces | SuperLU (as is) CPU ms | all banded CPU ms | Poisson banded CPU ms | "
          "max Δuv / extent (all, Poisson) |")
    print("|---|---|---|---|---|---|")
    own_sf, own_p = gf.ShiftedFactors, gf.Poisson
    variants = {"lu": (own_sf, own_p), "all": (BandedShifted, BandedPoisson), "poisson": (own_sf, BandedPoisson)}
    for mesh in meshes:
        pipe = smocknb.Pipeline(mesh=mesh, pattern="arrow", field__lines=241).run(until="closing")
        inputs = {"mesh": pipe.target(), "closing": pipe.closing, "pattern": pipe.pattern}
        prm = pipe.params("field")
        times: dict[str, list[float]] = {k: [] for k in variants}
        out: dict[str, Any] = {}
        try:
            for _ in range(runs):
                for key, (sf_cls, p_cls) in variants.items():
                    gf.ShiftedFactors, gf.Poisson = sf_cls, p_cls  # type: ignore[misc]
                    field_stage.clear_cache()
                    c = time.process_time()
                    out[key] = field_stage.compute_field(inputs, prm)
                    times[key].append(time.process_time() - c)
        finally:
            gf.ShiftedFactors, gf.Poisson = own_sf, own_p  # type: ignore[misc]
        field_stage.clear_cache()
        uv0 = out["lu"].uv
        d = [float(np.abs(out[k].uv - uv0).max() / np.ptp(uv0)) for k in ("all", "poisson")]
        med = {k: 1e3 * statistics.median(v) for k, v in times.items()}
        print(f"| {mesh.name} | {len(mesh.F)} | {med['lu']:.1f} | {med['all']:.1f} | {med['poisson']:.1f} | "
              f"{d[0]:.1e}, {d[1]:.1e} |", flush=True)


def _field_cases() -> list[tuple[str, Mesh, str, int]]:
    """(name, mesh, pattern, lines): the side-by-side cases, then every realistic surface with ARROW at 300."""
    from smocknb.surfaces import SURFACES

    cases = [(f"{n}, {p}", load_mesh(str(REF / f"{n}.obj")), p, k) for n, p, k in
             (("hemisphere", "arrow", 241), ("hemisphere", "box", 246), ("pringle", "leaf", 121),
              ("hemisphere", "twisted_square", 281)) if (REF / f"{n}.obj").is_file()]
    return cases + [(f"realistic:{s}, arrow", realistic_surface(s), "arrow", 300) for s in SURFACES]


def _field_results() -> dict[str, np.ndarray]:
    import smocknb

    out: dict[str, np.ndarray] = {}
    for i, (_name, mesh, pattern, lines) in enumerate(_field_cases()):
        getattr(smocknb, "clear_caches", lambda: None)()
        f = smocknb.Pipeline(mesh=mesh, pattern=pattern, field__lines=lines).run(until="field").field
        out[f"uv{i}"], out[f"keep{i}"], out[f"xyz{i}"] = f.uv, f.keep, f.line_xyz
    return out


def compare_fields(path: str) -> None:
    """This code's field results against those another checkout's code wrote with ``--dump``."""
    ref = np.load(path)
    now = _field_results()
    print("\n| case | faces | max Δuv / extent | same lines | max Δxyz (kept lines) / mesh extent |")
    print("|---|---|---|---|---|")
    worst = 0.0
    for i, (name, mesh, _pattern, _lines) in enumerate(_field_cases()):
        uv0, uv1 = ref[f"uv{i}"], now[f"uv{i}"]
        duv = float(np.abs(uv1 - uv0).max() / np.ptp(uv0))
        same = bool(np.array_equal(ref[f"keep{i}"], now[f"keep{i}"]))
        keep = ref[f"keep{i}"] & now[f"keep{i}"]
        dx = float(np.abs(now[f"xyz{i}"][keep] - ref[f"xyz{i}"][keep]).max() / np.ptp(mesh.V, axis=0).max())
        worst = max(worst, duv)
        print(f"| {name} | {len(mesh.F)} | {duv:.1e} | {'yes' if same else 'no'} | {dx:.1e} |", flush=True)
    print(f"\nlargest Δuv / extent {worst:.1e}")


def against(path: str, runs: int) -> None:
    """This code's field stage and that of the package in ``path/smocknb``, interleaved in one process."""
    import importlib
    import importlib.util
    import sys

    import smocknb
    import smocknb.stages.field as field_stage

    init = Path(path) / "smocknb" / "__init__.py"
    spec = importlib.util.spec_from_file_location("smocknb_other", init, submodule_search_locations=[str(init.parent)])
    assert spec is not None and spec.loader is not None
    pkg = importlib.util.module_from_spec(spec)
    sys.modules["smocknb_other"] = pkg
    spec.loader.exec_module(pkg)
    other = importlib.import_module("smocknb_other.stages.field")
    print(f"\n| case | faces | {path} CPU s | this code CPU s | ratio of medians | median paired ratio | "
          "max Δuv / extent |\n|---|---|---|---|---|---|---|")
    for name, mesh, pattern, lines in _field_cases()[:4]:
        pipe = smocknb.Pipeline(mesh=mesh, pattern=pattern, field__lines=lines).run(until="closing")
        inputs = {"mesh": pipe.target(), "closing": pipe.closing, "pattern": pipe.pattern}
        prm = pipe.params("field")
        t: dict[str, list[float]] = {"other": [], "this": []}
        out: dict[str, Any] = {}
        for _ in range(runs):
            for key, mod in (("other", other), ("this", field_stage)):
                getattr(mod, "clear_cache", lambda: None)()
                c = time.process_time()
                out[key] = mod.compute_field(inputs, prm)
                t[key].append(time.process_time() - c)
        a, b = statistics.median(t["other"]), statistics.median(t["this"])
        paired = statistics.median(y / x for x, y in zip(t["other"], t["this"], strict=True))
        duv = float(np.abs(out["this"].uv - out["other"].uv).max() / np.ptp(out["other"].uv))
        print(f"| {name} | {len(mesh.F)} | {a:.4f} | {b:.4f} | {b / a:.3f} | {paired:.3f} | {duv:.1e} |", flush=True)
    field_stage.clear_cache()


def profile_stage(meshes: list[Mesh], runs: int) -> None:
    """cProfile of ``compute_field`` afresh: calls and cumulative CPU ms per run of each phase."""
    import cProfile
    import pstats

    import smocknb
    import smocknb.stages.field as field_stage

    phases: list[tuple[str, Any]] = [
        ("the whole stage (compute_field)", field_stage.compute_field),
        ("frames (face_frames)", gf.face_frames),
        ("shifted factors (the eigen-solve's factorization included)", gf.ShiftedFactors.__init__),
        ("smoothest field (Lanczos and its solves)", gf.smoothest_field),
        ("Alg. 2 (coupled_curl_free_fields)", gf.coupled_curl_free_fields),
        ("Poisson factorization (Poisson.__init__)", gf.Poisson.__init__),
        ("Poisson solves (Poisson.__call__)", gf.Poisson.__call__),
        ("CG rounds (_cg_column)", gf._cg_column),
        ("orthogonalize", gf.orthogonalize),
        ("tiling and pullback (_pullback)", field_stage._pullback),
        ("SuperLU numeric factorizations (gstrf)", "gstrf"),
        ("SuperLU solves", "'solve' of 'SuperLU'"),
    ]
    for mesh in meshes:
        pipe = smocknb.Pipeline(mesh=mesh, pattern="arrow", field__lines=241).run(until="closing")
        inputs = {"mesh": pipe.target(), "closing": pipe.closing, "pattern": pipe.pattern}
        prm = pipe.params("field")
        pr = cProfile.Profile()
        for _ in range(runs):
            field_stage.clear_cache()
            pr.enable()
            field_stage.compute_field(inputs, prm)
            pr.disable()
        stats = pstats.Stats(pr).stats  # type: ignore[attr-defined]
        print(f"\n{mesh.name}, {len(mesh.F)} faces, afresh, per run (medians not taken: sums over {runs} runs / "
              f"{runs})\n\n| phase | calls | CPU ms |\n|---|---|---|")
        for label, what in phases:
            calls, ct = 0, 0.0
            for (fname, line, name), (_cc, nc, _tt, cum, _callers) in stats.items():
                if isinstance(what, str):
                    hit = what in name
                else:
                    code = what.__code__
                    hit = fname == code.co_filename and line == code.co_firstlineno and name == code.co_name
                if hit:
                    calls += nc
                    ct += cum
            print(f"| {label} | {calls / runs:g} | {1e3 * ct / runs:.1f} |", flush=True)
        kept = field_stage.disk_parameterization(inputs["mesh"], prm)  # computed once more, kept
        print(f"\nthe kept parameterization: {kept.nbytes} bytes, {kept.nbytes / len(mesh.F):.1f} per face "
              f"({len(mesh.V)} vertices); the cache keeps at most {field_stage.CACHE_SIZE} of together "
              f"{field_stage.CACHE_BYTES / 2**20:g} MiB", flush=True)


def _pcg_warm(A: sp.csr_matrix, pre: Any, b: np.ndarray, x0: np.ndarray, rtol: float, max_iterations: int = 400
         ) -> tuple[np.ndarray, int]:
    """CG on Hermitian positive definite ``A x = b`` from ``x0``, preconditioned by ``pre.solve``."""
    x = x0.copy()
    r = b - A @ x
    z = pre.solve(r[:, None])[:, 0]
    p = z.copy()
    rz = np.vdot(r, z).real
    goal = rtol**2 * np.vdot(b, b).real
    for k in range(max_iterations):
        if np.vdot(r, r).real <= goal:
            return x, k
        ap = A @ p
        alpha = rz / np.vdot(p, ap).real
        x += alpha * p
        r -= alpha * ap
        z = pre.solve(r[:, None])[:, 0]
        rz_new = np.vdot(r, z).real
        p = z + (rz_new / rz) * p
        rz = rz_new
    return x, max_iterations


def _cholesky_row(mesh: Mesh, name: str, U: sp.csc_matrix, values: np.ndarray, lu_of: Any, old: np.ndarray | None,
                  runs: int, rng: np.random.Generator) -> None:
    """One row of ``--cholesky``'s table: CHOLMOD's analysis, numeric factorization and solve (two right-hand
    sides) against SuperLU's factorization (``lu_of()``, in the order ``old`` when given) and solve."""
    n = U.shape[0]
    cplx = np.iscomplexobj(values)
    B = rng.normal(size=(n, 2)) + (1j * rng.normal(size=(n, 2)) if cplx else 0.0)
    Bp = np.ascontiguousarray(B if old is None else B[old])
    t: dict[str, list[float]] = {"an": [], "lu": [], "ch": [], "lus": [], "chs": []}
    X = Xc = B
    for _ in range(runs):
        c = time.process_time()
        pc = gf.PatternCholesky(U, cplx)
        t["an"].append(time.process_time() - c)
        c = time.process_time()
        lu = lu_of()
        t["lu"].append(time.process_time() - c)
        c = time.process_time()
        ch = pc.factor(values)
        t["ch"].append(time.process_time() - c)
        assert ch is not None
        c = time.process_time()
        X = lu.solve(Bp)
        t["lus"].append(time.process_time() - c)
        c = time.process_time()
        Xc = ch.solve(B)
        t["chs"].append(time.process_time() - c)
    if old is not None:
        Xp = np.empty_like(X)
        Xp[old] = X
        X = Xp
    dx = float(np.abs(Xc - X).max() / np.abs(X).max())
    med = {k: 1e3 * statistics.median(v) for k, v in t.items()}
    print(f"| {mesh.name} | {len(mesh.F)} | {name} | {med['an']:.2f} | {med['lu']:.2f} | {med['ch']:.2f} | "
          f"{med['lus']:.2f} | {med['chs']:.2f} | {dx:.1e} |", flush=True)


def cholesky(meshes: list[Mesh], runs: int) -> None:
    """The field's factorizations by CHOLMOD's Cholesky (``PatternCholesky``, what the stage uses) against
    SuperLU as the stage made them before (``FIELD_CHOLESKY = False``), interleaved; then the whole disk
    field stage both ways."""
    import smocknb
    import smocknb.stages.field as field_stage

    print("\n| mesh | faces | system | CHOLMOD analysis ms (once) | SuperLU factor ms | CHOLMOD factor ms | "
          "SuperLU solve ms | CHOLMOD solve ms | max rel. Δx |")
    print("|---|---|---|---|---|---|---|---|---|")
    rng = np.random.default_rng(0)
    for mesh in meshes:
        fr = gf.face_frames(mesh.V, mesh.F)
        D = gf.smoothness_operator(fr)
        S = (D.conj().T @ D).tocsc()
        sf = gf.ShiftedFactors(S, fr.area)
        a, b = 10.0, 0.1  # the first round of Alg. 2
        Ap = sf.matrix(a, b)  # SuperLU's (permuted) matrix, its ordering made on first use
        U, take, diag = gf.upper_pattern(S)
        values = np.zeros(U.nnz, dtype=np.complex128)
        values[take[take >= 0]] = a * sp.csc_matrix(S).data[take >= 0]
        values[diag] += b * fr.area
        _cholesky_row(mesh, "Alg. 2 round (λ_s = 10)", U, values, lambda Ap=Ap: gf.field_factor(Ap, "NATURAL"),
                      sf.old, runs, rng)
        K = sp.csc_matrix((gf.Poisson(fr).GtW @ fr.G)[1:][:, 1:])
        Uk, take_k, _ = gf.upper_pattern(K)
        k_up = np.zeros(Uk.nnz)
        k_up[take_k[take_k >= 0]] = K.data[take_k >= 0]
        _cholesky_row(mesh, "Poisson", Uk, k_up, lambda K=K: gf.field_factor(K), None, runs, rng)
    print("\n| case | faces | SuperLU stage CPU s | CHOLMOD stage CPU s | median paired ratio | max Δuv / extent |"
          "\n|---|---|---|---|---|---|")
    own = gf.FIELD_CHOLESKY
    for name, mesh, pattern, lines in _field_cases()[:4]:
        pipe = smocknb.Pipeline(mesh=mesh, pattern=pattern, field__lines=lines).run(until="closing")
        inputs = {"mesh": pipe.target(), "closing": pipe.closing, "pattern": pipe.pattern}
        prm = pipe.params("field")
        tt: dict[bool, list[float]] = {False: [], True: []}
        out: dict[bool, Any] = {}
        for _ in range(runs):
            for flag in (False, True):
                gf.FIELD_CHOLESKY = flag
                field_stage.clear_cache()
                c = time.process_time()
                out[flag] = field_stage.compute_field(inputs, prm)
                tt[flag].append(time.process_time() - c)
        gf.FIELD_CHOLESKY = own
        ratio = statistics.median(x / y for x, y in zip(tt[True], tt[False], strict=True))
        duv = float(np.abs(out[True].uv - out[False].uv).max() / np.ptp(out[False].uv))
        print(f"| {name} | {len(mesh.F)} | {statistics.median(tt[False]):.4f} | {statistics.median(tt[True]):.4f} | "
              f"{ratio:.3f} | {duv:.1e} |", flush=True)
    field_stage.clear_cache()


def precondition(meshes: list[Mesh], runs: int) -> None:
    """Alg. 2's rounds by CG preconditioned with an earlier factor, against a numeric factorization."""
    from smocknb.stages.field import disk_schedule

    rounds, decay = disk_schedule("fast", 30)
    lam_c = 0.1
    for mesh in meshes:
        fr = gf.face_frames(mesh.V, mesh.F)
        D = gf.smoothness_operator(fr)
        fac = gf.shifted_factors(fr, D)
        S = fac.S
        M = sp.diags(fr.area.astype(np.complex128))
        eig = fac.factor(1.0, 2.0 * gf.eigen_shift(S))
        lz = {"shifted (eigen-solve's)": _Counted(eig), "first round's": _Counted(fac.factor(10.0, lam_c))}
        for c in lz.values():
            gf._shift_invert_lanczos(c, fr.area)
        print(f"\n{mesh.name}, {len(mesh.F)} faces: Lanczos solves of the smoothest field with the "
              + ", ".join(f"{k} factor {c.solves}" for k, c in lz.items()))
        print("\n| round | λ_s | CG its, eigen-solve's factor | CG its, previous round's factor | "
              "factorization + solve CPU ms | CG from the previous factor CPU ms |\n|---|---|---|---|---|---|")
        U0 = gf.smoothest_field(fr, D, fac)
        P = gf.Poisson(fr)
        uv = P(np.stack([U0, 1j * U0], axis=1))
        U, V = fr.gradient(uv[:, 0]), fr.gradient(uv[:, 1])
        lam, prev, X = 10.0, None, None
        for k in range(rounds):
            Uk, _ = gf.orthogonalize(U, V)
            b = lam_c * fr.area * Uk
            A = (lam * S + lam_c * M).tocsr()
            x0 = np.zeros_like(b) if X is None else X
            _, k_eig = _pcg_warm(A, eig, b, x0, gf.CG_RTOL)
            t_f, t_cg, its = [], [], "–"
            for _ in range(runs):
                c = time.process_time()
                lu = fac.factor(lam, lam_c)
                xe = lu.solve(b[:, None])[:, 0]
                t_f.append(time.process_time() - c)
                if prev is not None:
                    c = time.process_time()
                    _, n_prev = _pcg_warm(A, prev, b, x0, gf.CG_RTOL)
                    t_cg.append(time.process_time() - c)
                    its = str(n_prev)
            cg_ms = f"{1e3 * statistics.median(t_cg):.1f}" if t_cg else "–"
            print(f"| {k} | {lam:.4g} | {k_eig} | {its} | {1e3 * statistics.median(t_f):.1f} | {cg_ms} |", flush=True)
            prev, X = lu, xe
            Un, Vn = gf.orthogonalize(xe, 1j * xe)
            uv = P(np.stack([Un, Vn], axis=1))
            U, V = fr.gradient(uv[:, 0]), fr.gradient(uv[:, 1])
            lam *= decay


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--alternatives", action="store_true", help="other orderings and CG instead of factoring")
    ap.add_argument("--eigen", action="store_true", help="the smoothest field's eigen-solve only")
    ap.add_argument("--cholmod", action="store_true", help="the field's factorizations by SuperLU and CHOLMOD")
    ap.add_argument("--cholesky", action="store_true", help="the field's factors by CHOLMOD's Cholesky (the stage's) "
                    "and by SuperLU, and the stage both ways")
    ap.add_argument("--cg", action="store_true", help="the late rounds by CG against factorizing every round")
    ap.add_argument("--panels", action="store_true", help="the field stage with SUPERLU_PANELS against SuperLU's "
                    "default panel and supernode sizes")
    ap.add_argument("--profile", action="store_true", help="cProfile of the field stage afresh, per phase")
    ap.add_argument("--precondition", action="store_true", help="Alg. 2's rounds by CG with an earlier round's factor")
    ap.add_argument("--banded", action="store_true", help="LAPACK's banded Cholesky for the field's factors")
    ap.add_argument("--dump", metavar="FILE", help="write the field results of the cases to FILE (.npz)")
    ap.add_argument("--compare", metavar="FILE", help="compare this code's field results with FILE's")
    ap.add_argument("--against", metavar="DIR", help="time the field stage against the package in DIR/smocknb")
    args = ap.parse_args()
    if args.against:
        against(args.against, args.runs)
        print(f"\nmedians of {args.runs}; load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
        return
    if args.dump:
        np.savez(args.dump, **_field_results())  # type: ignore[arg-type]
        print(f"wrote {args.dump}")
        return
    if args.compare:
        compare_fields(args.compare)
        return
    meshes: list[Mesh] = [load_mesh(str(REF / f"{n}.obj")) for n in ("hemisphere", "pringle")
                          if (REF / f"{n}.obj").is_file()]
    meshes += [builtin_mesh("hemisphere", 40), builtin_mesh("hemisphere", 90)]
    if args.banded:
        banded(meshes + [realistic_surface("bumpy_cap")], args.runs)
        print(f"\nmedians of {args.runs}; load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
        return
    if args.profile:
        profile_stage(meshes[:2], args.runs)
        print(f"\nload average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
        return
    if args.precondition:
        precondition(meshes[:2] + [realistic_surface("bumpy_cap")], args.runs)
        print(f"\nmedians of {args.runs}; load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
        return
    if args.panels:
        panels(meshes + [realistic_surface(n) for n in ("bumpy_cap", "shell")], args.runs)
        print(f"\nmedians of {args.runs}; load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
        return
    if args.cg:
        cg_rounds(meshes + [realistic_surface(n) for n in ("bumpy_cap", "shell", "monkey_saddle")], args.runs)
        print(f"\nmedians of {args.runs}; load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
        return
    if args.cholesky:
        cholesky(meshes, args.runs)
        print(f"\nmedians of {args.runs}; load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
        return
    if args.cholmod:
        cholmod(meshes, args.runs)
        print(f"\nmedians of {args.runs}; load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
        return
    if args.eigen:
        eigen_solves(meshes + [realistic_surface("bumpy_cap"), realistic_surface("shell")], args.runs)
        print(f"\nmedians of {args.runs}; load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
        return
    if args.alternatives:
        alternatives(meshes, args.runs)
        eigen_solves(meshes + [realistic_surface("bumpy_cap"), realistic_surface("shell")], args.runs)
        print(f"\nmedians of {args.runs}; load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
        return
    print("| mesh | faces | iterations | fresh CPU s | ordered once CPU s | speed-up | max Δuv / extent |")
    print("|---|---|---|---|---|---|---|")
    own = gf.ShiftedFactors
    for mesh in meshes:
        fr = gf.face_frames(mesh.V, mesh.F)
        U0 = gf.smoothest_field(fr, gf.smoothness_operator(fr))
        t_new, t_old = [], []
        for _ in range(args.runs):
            gf.ShiftedFactors = own  # type: ignore[misc]
            c = time.process_time()
            u, v, hist = gf.coupled_curl_free_fields(fr, U0)
            t_new.append(time.process_time() - c)
            gf.ShiftedFactors = Fresh  # type: ignore[misc, assignment]
            c = time.process_time()
            u0, v0, _ = gf.coupled_curl_free_fields(fr, U0)
            t_old.append(time.process_time() - c)
        gf.ShiftedFactors = own  # type: ignore[misc]
        diff = max(np.abs(u - u0).max(), np.abs(v - v0).max()) / np.ptp(u0)
        a, b = statistics.median(t_old), statistics.median(t_new)
        print(f"| {mesh.name} | {len(mesh.F)} | {len(hist)} | {a:.3f} | {b:.3f} | {a / b:.2f}× | {diff:.1e} |",
              flush=True)
    print(f"\nmedians of {args.runs}; load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")


if __name__ == "__main__":
    main()
