"""Singular vertices and faces built by the local rules (Fig. 12), closed: python bench/local_rule.py

For RESCH-3 and RESCH-4 (vertex-centred, :mod:`smocknb.local_rule`) and RESCH-6 (face-centred,
:mod:`smocknb.face_rule`) one singularity of each sign: the residuals of its 3D closing (Eq. 1), the cone angle
measured on the closed patch, and for RESCH-6 the cone angle of the rigid faces glued along the sewing.
"""

import argparse

import numpy as np

import smocknb
from smocknb.face_rule import close_face_patch, face_patch, face_sector_of, glued_angles
from smocknb.local_rule import close_patch, local_patch, sector_of


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.parse_args(argv)
    print("| pattern | singularity | index | flat open patch: rest-length error | "
          "3D closing: rigid / stitch residual | cone angle, 3D (°) | cone angle, glued (°) | "
          "expected 2π(1 − index) (°) |")
    print("|---|---|---|---|---|---|---|---|")
    for name, N in (("resch_3", 3), ("resch_4", 4), ("resch_6", 6)):
        res = smocknb.close_tangram(smocknb.load_pattern(name))
        for sign in (1, -1):
            m = N - sign
            expected = 360.0 * (1 - sign / N)
            if N == 6:
                patch = face_patch(face_sector_of(res, N), m)
                cp = close_face_patch(patch)
                glued = f"{np.degrees(glued_angles(patch).cone_angle):.4f}"
                what, flat = f"face, {m} sides", f"{patch.layout_residual:.1e}"
            else:
                cp = close_patch(local_patch(sector_of(res, N), m))  # rest lengths are the open patch's own
                glued, what, flat = "—", f"vertex, {m} sectors", "— (rest lengths read from it)"
            ok = max(cp.rigid_residual, cp.stitch_residual) < 1e-9
            cone = f"{np.degrees(cp.cone_angle):.4f}" if ok else "— (no rigid closing in R³)"
            print(f"| {name} | {what} | {'+' if sign > 0 else '−'}1/{N} | {flat} | {cp.rigid_residual:.1e} / "
                  f"{cp.stitch_residual:.1e} | {cone} | {glued} | {expected:.4f} |")


if __name__ == "__main__":
    main()
