"""The smoothness weight of App. C.1.7: A_e = |e| / |e_dual| · (A_f + A_g) / 2."""

import numpy as np
import pytest

from smocknb.geometry.field import face_frames


def test_smoothness_weight_is_the_papers():
    V = np.array([[0, 0, 0], [2, 0, 0], [0.5, 1.5, 0.2], [1.8, -1.1, -0.3]], dtype=float)
    F = np.array([[0, 1, 2], [1, 0, 3]])
    fr = face_frames(V, F)
    assert len(fr.w_edge) == 1
    e = V[1] - V[0]
    mid = 0.5 * (V[0] + V[1])
    c0, c1 = V[F[0]].mean(axis=0), V[F[1]].mean(axis=0)
    dual = np.linalg.norm(c0 - mid) + np.linalg.norm(c1 - mid)
    areas = [0.5 * np.linalg.norm(np.cross(V[f[1]] - V[f[0]], V[f[2]] - V[f[0]])) for f in F]
    assert fr.w_edge[0] == pytest.approx(np.linalg.norm(e) / dual * sum(areas) / 2)
    # units: the weight scales like an area, so E_smooth / E_closeness does not depend on them
    assert face_frames(V * 1e3, F).w_edge[0] == pytest.approx(fr.w_edge[0] * 1e6)
