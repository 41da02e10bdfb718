"""Gauss–Newton/Levenberg–Marquardt (ours, sparse direct steps) against SciPy's least_squares (TRF with
LSMR, the sparse option) on one fixed-weight stage of Eq. (5): python bench/solver_compare.py [--lines 100 400]

Times are CPU seconds of this process (``time.process_time``; the wall time on a shared machine depends on its
load)."""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np
import scipy.sparse as sp
from scipy.optimize import least_squares

import smocknb
from smocknb.geometry.lsq import spd_factor
from smocknb.stages.optimize import TangramEnergy, gauge_free_columns


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--lines", type=int, nargs="+", default=[100, 400, 1600],
                    help="stitching lines on the built-in saddle (default 100 400 1600)")
    a = ap.parse_args(argv)
    print("| lines | unknowns | solver | final cost | CPU (s) | steps |")
    print("|---|---|---|---|---|---|")
    for lines in a.lines:
        p = smocknb.Pipeline(mesh="builtin:saddle", pattern="arrow", field__lines=lines)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            p.run(until="open")
        op = p.open
        Y0 = np.array(op.X_open)
        n = len(Y0)
        en = TangramEnergy(n, op.rigid_edges, op.targets, op.pleat_angles, op.pleat_rest, Y0)
        free = gauge_free_columns(Y0)
        wp = 1.0

        def fun(z, Y0=Y0, free=free, en=en, wp=wp):
            Y = Y0.copy().ravel()
            Y[free] = z
            r, J = en.residuals(Y.reshape(-1, 2), 1.0, wp)
            return r, J.tocsc()  # a COO matrix: columns are sliced below

        z0 = Y0.ravel()[free]
        # ours: LM with sparse direct steps
        t0 = time.process_time()
        z, lam, steps = z0.copy(), 1e-6, 0
        r, J = fun(z)
        cost = float(r @ r)
        for _ in range(200):
            Jf = J[:, free]
            H = (Jf.T @ Jf).tocsc()
            g = Jf.T @ r
            dz = -spd_factor(H + sp.diags(lam * (H.diagonal() + 1e-12))).solve(g)
            r2, J2 = fun(z + dz)
            c2 = float(r2 @ r2)
            steps += 1
            if c2 < cost:
                rel = (cost - c2) / cost
                z, r, J, cost, lam = z + dz, r2, J2, c2, lam / 3
                if rel < 1e-10:
                    break
            else:
                lam *= 5
        t_ours = time.process_time() - t0
        # SciPy TRF with LSMR on the sparse Jacobian
        t0 = time.process_time()
        res = least_squares(lambda z: fun(z)[0], z0, jac=lambda z, free=free: fun(z)[1][:, free], method="trf",
                            tr_solver="lsmr", ftol=1e-12, xtol=1e-12, gtol=1e-12, max_nfev=2000)
        t_scipy = time.process_time() - t0
        print(f"| {lines} | {len(z0)} | ours (LM, sparse direct) | {cost:.3e} | {t_ours:.2f} | {steps} |")
        print(f"| {lines} | {len(z0)} | scipy least_squares trf/lsmr | {2 * res.cost:.3e} | {t_scipy:.2f} | "
              f"{res.nfev} |", flush=True)


if __name__ == "__main__":
    main()
