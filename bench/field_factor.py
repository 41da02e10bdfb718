"""Alg. 2 (the disk field) with its smoothing system ordered once vs a fresh factorization per iteration.

    python bench/field_factor.py [--runs 5]

Times ``coupled_curl_free_fields`` both ways, interleaved, on the reference meshes of DESIGN.md §4 (read from
``../shared/meshes/reference/`` when present) and on procedural hemispheres, and prints median CPU seconds
and the largest difference of the two parameterizations (relative to its extent). "fresh" is the previous
code path: ``spd_factor`` (minimum-degree ordering and factorization) of ``λ_s S + λ_c M`` every iteration.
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

import smocknb.geometry.field as gf
from smocknb.geometry.lsq import spd_factor
from smocknb.mesh import Mesh, builtin_mesh, load_mesh

REF = Path(__file__).resolve().parent.parent / ".." / "shared" / "meshes" / "reference"


class Fresh:
    """The previous path: a full factorization of ``a S + b M`` per call."""

    def __init__(self, S: sp.spmatrix, area: np.ndarray) -> None:
        self.S, self.M = S, sp.diags(area.astype(np.complex128))

    def factor(self, a: float, b: float) -> Any:
        return spd_factor(a * self.S + b * self.M)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=5)
    args = ap.parse_args()
    meshes: list[Mesh] = [load_mesh(str(REF / f"{n}.obj")) for n in ("hemisphere", "pringle")
                          if (REF / f"{n}.obj").is_file()]
    meshes += [builtin_mesh("hemisphere", 40), builtin_mesh("hemisphere", 90)]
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
