"""N-direction fields with singularities on any manifold triangle mesh (App. C.1–C.2, Alg. 1).

A field with N-fold rotational symmetry (N = 1, 2, 3, 4, 6) is stored per face as the PolyVector of a
rotationally symmetric set of N unit vectors: the polynomial ``z^N − a_f`` whose roots are the N directions,
so the single coefficient ``a_f = X_f^N`` (complex, in the face frames of :func:`face_frames`) carries the
field. Smoothness between faces ``f, g`` sharing an edge of unit direction ``e`` compares the coefficients
after bringing both to the edge's frame, ``|a_f ē_f^N − a_g ē_g^N|²`` — a Hermitian quadratic form, so the
smoothest unit field is an eigenvector (closed surfaces) or a linear solve when alignment to the boundary
or to user directions is asked for; the result is normalised per face (the unit-norm term). The curl of
the field is optimised by ``iterations`` rounds of Alg. 1 (default 0: the smoothest unit field alone):
each round is a linear least-squares solve of the principal roots with the matching held fixed — the
curl-free term (the jumps of the integrated 1-forms ``Re(y_n ē)`` across interior edges, Eq. 9),
smoothness of the matched roots, closeness to the previous field and the alignment terms — then the
unit-norm projection of the roots per face and a new principal matching. The roots stay one
rotationally symmetric set per face (the integrator uses one root and its rotations), so the curl term
acts on that subspace; the integer-grid integration (:mod:`.seamless`) takes the least-squares
curl-free part of the result.

From the coefficients: the roots (a principal root per face), the principal matching across every
interior edge (the integer rotation ``k_e`` that best matches the two faces' roots after parallel
transport) and the index of every interior vertex, an exact multiple of 1/N computed from the discrete
Gaussian curvature and the matched rotations so that the indices of a closed surface sum to χ exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .field import FaceFrames, face_frames
from .lsq import spd_factor
from .meshops import boundary_edges, boundary_halfedges, interior_edges

SUPPORTED_N = (1, 2, 3, 4, 6)


@dataclass(frozen=True, eq=False)
class NField:
    """An N-direction field on a triangle mesh.

    Attributes
    ----------
    N : int
    V : (n, 3) float64 ; F : (m, 3) int64 — the mesh
    frames : FaceFrames
    coeff : (m,) complex128 — PolyVector coefficient ``a_f = X_f^N``, unit modulus
    X : (m,) complex128 — the principal root of every face (one of the N directions), unit
    edge_f, edge_g : (k,) int64 — faces of every interior edge; ``edge_v`` (k, 2) its vertices, so that
        ``edge_v[:, 0] -> edge_v[:, 1]`` is a half-edge of ``edge_f``
    matching : (k,) int64 — principal matching: ``X_g ≈ transport(X_f) · exp(−2πi k / N)``, in [0, N)
    index : (n,) int64 — vertex index numerators: the index of vertex v is ``index[v] / N`` (0 on the
        boundary)
    """

    N: int
    V: np.ndarray
    F: np.ndarray
    frames: FaceFrames
    coeff: np.ndarray
    X: np.ndarray
    edge_f: np.ndarray
    edge_g: np.ndarray
    edge_v: np.ndarray
    matching: np.ndarray
    index: np.ndarray

    @property
    def singularities(self) -> np.ndarray:
        """(s, 2) int64 — rows (vertex, index numerator over N)."""
        v = np.flatnonzero(self.index)
        return np.stack([v, self.index[v]], axis=1)

    @property
    def index_sum(self) -> float:
        return float(self.index.sum()) / self.N

    def report(self) -> dict[str, object]:
        s = self.singularities
        return {"N": self.N, "singularities": len(s), "index_sum": self.index_sum,
                "indices": {f"{k}/{self.N}": int((s[:, 1] == k).sum()) for k in np.unique(s[:, 1])},
                "positions": self.V[s[:, 0]].tolist()}


def corner_angles(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """(m, 3) interior angle at every face corner."""
    P = V[F]
    out = np.empty((len(F), 3))
    for i in range(3):
        a = P[:, (i + 1) % 3] - P[:, i]
        b = P[:, (i + 2) % 3] - P[:, i]
        out[:, i] = np.arctan2(np.linalg.norm(np.cross(a, b), axis=1), np.einsum("ij,ij->i", a, b))
    return out


def gaussian_curvature(V: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Angle defect ``2π − Σθ`` per vertex (0 on the boundary) and the boundary-vertex mask."""
    n = len(V)
    ang = np.bincount(F.ravel(), weights=corner_angles(V, F).ravel(), minlength=n)
    bnd = np.zeros(n, dtype=bool)
    bnd[boundary_edges(F).ravel()] = True
    return np.where(bnd, 0.0, 2 * np.pi - ang), bnd


def _connection(fr: FaceFrames, ef: np.ndarray, eg: np.ndarray, ev: np.ndarray, V: np.ndarray) -> np.ndarray:
    """(k,) unit complex ``ρ_e`` with ``transport_{f→g}(z) = z · ρ_e`` across every interior edge."""
    E = V[ev[:, 1]] - V[ev[:, 0]]
    zf = np.einsum("ij,ij->i", E, fr.e1[ef]) + 1j * np.einsum("ij,ij->i", E, fr.e2[ef])
    zg = np.einsum("ij,ij->i", E, fr.e1[eg]) + 1j * np.einsum("ij,ij->i", E, fr.e2[eg])
    r = zg / zf
    return r / np.abs(r)


def _smoothness(fr: FaceFrames, ef: np.ndarray, eg: np.ndarray, rho: np.ndarray, N: int) -> sp.csr_matrix:
    """Complex D (k × m): ``|D a|² = Σ_e w_e |a_f ρ_e^N − a_g|²``."""
    A = fr.area
    w = np.sqrt((A[ef] + A[eg]) / 3.0)
    k = len(ef)
    rows = np.concatenate([np.arange(k), np.arange(k)])
    return sp.coo_matrix((np.concatenate([w * rho**N, -w.astype(np.complex128)]), (rows, np.concatenate([ef, eg]))),
                         shape=(k, len(A))).tocsr()


def nfield(
    V: np.ndarray,
    F: np.ndarray,
    N: int,
    align_boundary: bool = False,
    constraints: tuple[np.ndarray, np.ndarray] | None = None,
    weight: float = 100.0,
    rotation: float = 0.0,
    iterations: int = 0,
    curl_weight: float = 1.0,
    closeness: float = 1.0,
) -> NField:
    """Smoothest unit N-field, optionally aligned, with its matching and singularities.

    Parameters
    ----------
    V : (n, 3) ; F : (m, 3) — a manifold, consistently oriented triangle mesh
    N : int — symmetry, one of 1, 2, 3, 4, 6
    align_boundary : bool — make one of the N directions follow the boundary tangent in boundary faces
    constraints : ((c,) int64 faces, (c, 3) world directions) or None — user directions (projected)
    weight : float — weight of the alignment terms relative to smoothness (soft constraints)
    rotation : float — global rotation (radians) of an unconstrained field
    iterations : int — rounds of curl reduction and unit-norm projection (Alg. 1); 0 keeps the smoothest
        unit field
    curl_weight, closeness : float — weights of the curl-free and closeness terms relative to smoothness in
        those rounds
    """
    if N not in SUPPORTED_N:
        raise ValueError(f"N={N} is not supported (use one of {SUPPORTED_N})")
    if iterations < 0 or curl_weight < 0 or closeness <= 0:
        raise ValueError(f"iterations={iterations}, curl_weight={curl_weight} must be >= 0 and "
                         f"closeness={closeness} > 0")
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F, dtype=np.int64)
    fr = face_frames(V, F)
    ef, eg, ev, _ = interior_edges(F)
    rho = _connection(fr, ef, eg, ev, V)
    D = _smoothness(fr, ef, eg, rho, N)
    S = (D.conj().T @ D).tocsc()
    m = len(F)
    tf: list[np.ndarray] = []
    tz: list[np.ndarray] = []
    tw: list[np.ndarray] = []
    if align_boundary:
        H = F[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
        hb = boundary_halfedges(F)
        if len(hb):
            f = hb // 3
            d = V[H[hb, 1]] - V[H[hb, 0]]
            tf.append(f)
            tz.append(np.einsum("ij,ij->i", d, fr.e1[f]) + 1j * np.einsum("ij,ij->i", d, fr.e2[f]))
            tw.append(np.linalg.norm(d, axis=1) ** 2)
    if constraints is not None:
        cf = np.asarray(constraints[0], dtype=np.int64)
        cd = np.asarray(constraints[1], dtype=np.float64)
        tf.append(cf)
        tz.append(np.einsum("ij,ij->i", cd, fr.e1[cf]) + 1j * np.einsum("ij,ij->i", cd, fr.e2[cf]))
        tw.append(fr.area[cf])
    if tf:
        f = np.concatenate(tf)
        z = np.concatenate(tz)
        z = (z / np.maximum(np.abs(z), 1e-300)) ** N
        w = np.concatenate(tw)
        w = weight * w * (float(S.diagonal().real.mean()) / max(float(w.mean()), 1e-300))
        Wd = np.bincount(f, weights=w, minlength=m)
        rhs = np.bincount(f, weights=w * z.real, minlength=m) + 1j * np.bincount(f, weights=w * z.imag, minlength=m)
        M = (S + sp.diags(Wd + 1e-9 * float(S.diagonal().real.mean()))).tocsc()
        a = spd_factor(M).solve(np.ascontiguousarray(rhs))
    else:
        a = _generic_smoothest(V, F, S, fr.area, ef, eg, ev, rho, N)
        a = a * np.exp(1j * N * rotation)
    a = a / np.maximum(np.abs(a), 1e-300)
    X = np.exp(1j * np.angle(a) / N)
    match = principal_matching(X, ef, eg, rho, N)
    if iterations:
        targets = None
        if tf:
            targets = (f, np.exp(1j * np.angle(z) / N), w)
        X, match = _curl_rounds(V, fr, ef, eg, ev, rho, N, X, match, targets, iterations, curl_weight, closeness)
        a = X**N
    index = vertex_indices(V, F, X, ef, eg, ev, rho, match, N)
    return NField(N=N, V=V, F=F, frames=fr, coeff=a, X=X, edge_f=ef, edge_g=eg, edge_v=ev, matching=match,
                  index=index)


def direction_constraint(V: np.ndarray, F: np.ndarray, direction: np.ndarray,
                         min_share: float = 0.3) -> tuple[np.ndarray, np.ndarray]:
    """User directions for :func:`nfield` from one world direction (``constraints=``).

    Every face where the direction's projection onto the face keeps at least ``min_share`` of its length
    gets that projection; faces (nearly) normal to it get none (the field is free there).

    Parameters
    ----------
    V : (n, 3) ; F : (m, 3) ; direction : (3,) — world direction (any length > 0)

    Returns
    -------
    faces : (c,) int64 ; directions : (c, 3) float64
    """
    d = np.asarray(direction, dtype=np.float64)
    d = d / max(float(np.linalg.norm(d)), 1e-300)
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F, dtype=np.int64)
    n = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    t = d[None, :] - (n @ d)[:, None] * n
    keep = np.flatnonzero(np.linalg.norm(t, axis=1) >= min_share)
    return keep, t[keep]


def edge_vectors(V: np.ndarray, fr: FaceFrames, ef: np.ndarray, eg: np.ndarray,
                 ev: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(k,) complex interior edge vectors (with length) in the frames of ``ef`` and of ``eg``."""
    E = V[ev[:, 1]] - V[ev[:, 0]]
    zf = np.einsum("ij,ij->i", E, fr.e1[ef]) + 1j * np.einsum("ij,ij->i", E, fr.e2[ef])
    zg = np.einsum("ij,ij->i", E, fr.e1[eg]) + 1j * np.einsum("ij,ij->i", E, fr.e2[eg])
    return zf, zg


def curl(nf: NField) -> float:
    """Relative curl of the field: RMS jump of the integrated 1-forms across interior edges after matching.

    For every interior edge ``e = f ∩ g`` and root ``n``, the jump ``Re(y_n(f) ē_f) − Re(y_{n+k}(g) ē_g)``
    (Eq. 9) of the unit roots; returned as ``sqrt(Σ jump² / (N Σ |e|²))`` (0 for a curl-free field).
    """
    zf, zg = edge_vectors(nf.V, nf.frames, nf.edge_f, nf.edge_g, nf.edge_v)
    if not len(zf):
        return 0.0
    om = np.exp(2j * np.pi * np.arange(nf.N) / nf.N)
    J = nf.X[nf.edge_f] * np.conj(zf) - nf.X[nf.edge_g] * om[nf.matching] * np.conj(zg)
    jump = np.real(J[:, None] * om[None, :])
    return float(np.sqrt((jump**2).sum() / (nf.N * float((np.abs(zf) ** 2).sum()))))


def _curl_rounds(V, fr, ef, eg, ev, rho, N, X, match, targets, iterations, curl_weight, closeness):
    """Alg. 1 rounds on the principal roots: a real-linear least-squares solve (curl-free + smoothness +
    closeness + alignment, matching fixed), unit-norm projection, principal matching. The normal matrix
    depends only on the matching: its factorization is reused while the matching does not change."""
    m = len(fr.area)
    k = len(ef)
    zf, zg = edge_vectors(V, fr, ef, eg, ev)
    om = np.exp(2j * np.pi * np.arange(N) / N)
    ws = np.sqrt((fr.area[ef] + fr.area[eg]) / 3.0)
    wc = np.sqrt(curl_weight) * ws / np.maximum(np.abs(zf), 1e-300)
    diag = closeness * np.concatenate([fr.area, fr.area])
    if targets is not None:
        wa = np.bincount(targets[0], weights=targets[2], minlength=m)
        diag = diag + np.concatenate([wa, wa])
    rows_e = np.arange(k)
    lu = None
    last: np.ndarray | None = None
    for _ in range(iterations):
        if lu is None or last is None or not np.array_equal(last, match):
            # smoothness of the matched roots: X_f ρ ω^{-k} − X_g, as two real rows per edge
            c = ws * rho / om[match]
            re_rows = np.concatenate([rows_e, rows_e, rows_e, rows_e])
            Ds = sp.coo_matrix((np.concatenate([c.real, -c.imag, -ws, 0 * ws]),
                                (re_rows, np.concatenate([ef, m + ef, eg, m + eg]))), shape=(k, 2 * m))
            Di = sp.coo_matrix((np.concatenate([c.imag, c.real, 0 * ws, -ws]),
                                (re_rows, np.concatenate([ef, m + ef, eg, m + eg]))), shape=(k, 2 * m))
            # curl-free: Re(X_f ω^j ē_f) − Re(X_g ω^{j+k} ē_g) for every root j
            j = np.arange(N)
            cf = (om[None, :] * np.conj(zf)[:, None]) * wc[:, None]
            cg = (om[None, :] * om[match][:, None] * np.conj(zg)[:, None]) * wc[:, None]
            rr = (rows_e[:, None] * N + j[None, :]).ravel()
            Dc = sp.coo_matrix((np.concatenate([cf.real.ravel(), -cf.imag.ravel(), -cg.real.ravel(),
                                                cg.imag.ravel()]),
                                (np.concatenate([rr, rr, rr, rr]),
                                 np.concatenate([np.repeat(ef, N), m + np.repeat(ef, N), np.repeat(eg, N),
                                                 m + np.repeat(eg, N)]))), shape=(k * N, 2 * m))
            Ds, Di, Dc = Ds.tocsr(), Di.tocsr(), Dc.tocsr()
            Q = Ds.T @ Ds + Di.T @ Di + Dc.T @ Dc + sp.diags(diag)
            lu = spd_factor(Q.tocsc())
            last = match.copy()
        rhs = closeness * np.concatenate([fr.area * X.real, fr.area * X.imag])
        if targets is not None:
            tfc, tz, tw = targets
            # the root of the face's set nearest to the target direction is pulled onto it
            jn = np.rint(np.angle(tz / X[tfc]) * N / (2 * np.pi)).astype(np.int64)
            t = tz / om[np.mod(jn, N)]
            rhs = rhs + np.concatenate([np.bincount(tfc, weights=tw * t.real, minlength=m),
                                        np.bincount(tfc, weights=tw * t.imag, minlength=m)])
        x = lu.solve(rhs)
        Y = x[:m] + 1j * x[m:]
        X = Y / np.maximum(np.abs(Y), 1e-300)
        X = np.where(np.abs(Y) > 1e-300, X, 1.0)
        match = principal_matching(X, ef, eg, rho, N)
    return X, match


CLUSTER_GAP = 0.02  # fields this much rougher than the constant start's count as equally smooth


def _inverse_iteration(lu, S: sp.csc_matrix, area: np.ndarray, x: np.ndarray, iterations: int,
                       tol: float = 1e-10) -> np.ndarray:
    """Inverse iteration on ``(S + εM) x = M x`` (``lu`` factors ``S + εM``) from ``x`` (m,), or from the
    columns of ``x`` (m, k) at once, each normalised on its own (no orthogonalisation), until every Rayleigh
    quotient settles."""
    if x.ndim == 1:  # one start
        x = x / np.sqrt(float(np.real(np.vdot(x, area * x))))
        ray1 = np.inf
        for _ in range(iterations):
            x = lu.solve(area * x)
            x /= np.sqrt(float(np.real(np.vdot(x, area * x))))
            r1 = float(np.real(np.vdot(x, S @ x)))
            if abs(ray1 - r1) <= tol * max(abs(r1), 1e-300):
                break
            ray1 = r1
        return x
    x = x / np.sqrt(np.real(np.einsum("ij,i,ij->j", x.conj(), area, x)))
    ray = np.full(x.shape[1], np.inf)
    for _ in range(iterations):
        x = lu.solve(np.ascontiguousarray(area[:, None] * x))
        x /= np.sqrt(np.real(np.einsum("ij,i,ij->j", x.conj(), area, x)))
        r = np.real(np.einsum("ij,ij->j", x.conj(), S @ x))
        if np.all(np.abs(ray - r) <= tol * np.maximum(np.abs(r), 1e-300)):
            break
        ray = r
    return x


def _generic_smoothest(V: np.ndarray, F: np.ndarray, S: sp.csc_matrix, area: np.ndarray, ef: np.ndarray,
                       eg: np.ndarray, ev: np.ndarray, rho: np.ndarray, N: int, starts: int = 8,
                       iterations: int = 40, cluster_iterations: int = 15) -> np.ndarray:
    """(m,) complex: the smoothest unit-norm coefficient field, with the simplest singularities.

    Inverse iteration with one sparse factorization of the complex Hermitian system, area mass matrix M,
    from the constant start. The smallest eigenvector is the smoothest field when it is unique. Where the
    lowest eigenvalue is (nearly) repeated — an icosphere or a UV sphere: the lowest eigenspace of a round
    sphere has 2N + 1 dimensions — that start ends on a symmetric member of the eigenspace whose zeros are not
    simple (12 cones of ±1/4 instead of 8 of +1/4 on an icosphere, two cones of index 1 at the poles of a UV
    sphere), and the integer-grid map, the lattice and the optimization suffer. So on a closed genus-0 surface
    whose field's cones are not all simple and of one sign (Σ index² > |Σ index|, in units of 1/N),
    ``starts − 1`` seeded random starts run at once with the same factorization (``cluster_iterations``
    suffice to reach an eigenspace that is well separated from the next), and among those at most
    ``CLUSTER_GAP`` rougher (Rayleigh quotient) than the constant start's the field with the smallest Σ index²
    is kept; the constant start wins every tie, so a surface whose smoothest field is unique keeps it. Tori and
    higher genus keep the constant start (their cones are not this failure: ± pairs are needed there). The
    global phase is fixed by ⟨1, a⟩_M > 0, as the constant start fixes it.
    """
    m = len(area)
    shift = 1e-8 * float(S.diagonal().real.mean())
    lu = spd_factor((S + sp.diags(shift * area)).tocsc())

    def score(a: np.ndarray) -> tuple[float, float]:
        X = np.exp(1j * np.angle(a) / N)
        idx = vertex_indices(V, F, X, ef, eg, ev, rho, principal_matching(X, ef, eg, rho, N), N).astype(float)
        return float(np.sum(idx**2)), abs(float(idx.sum()))

    def rayleigh(x: np.ndarray) -> np.ndarray:
        return np.real(np.einsum("ij,ij->j", x.conj(), S @ x)) / np.real(np.einsum("ij,i,ij->j", x.conj(), area, x))

    a = _inverse_iteration(lu, S, area, np.ones(m, dtype=np.complex128), iterations)
    best, simplest = score(a)
    closed_genus0 = len(boundary_edges(F)) == 0 and len(V) - len(ef) + len(F) == 2
    if starts > 1 and closed_genus0 and best > simplest:
        rng = np.random.default_rng(0)
        x = rng.standard_normal((m, starts - 1)) + 1j * rng.standard_normal((m, starts - 1))
        cand = _inverse_iteration(lu, S, area, x, cluster_iterations)
        limit = (1.0 + CLUSTER_GAP) * float(rayleigh(a[:, None])[0])
        won = False
        for j in np.flatnonzero(rayleigh(cand) <= limit):
            sc = score(cand[:, j])[0]
            if sc < best:
                a, best, won = cand[:, j], sc, True
        if won:  # the constant start's own phase is left as it was
            proj = np.vdot(a, area)  # ⟨a, 1⟩_M = conj(⟨1, a⟩_M)
            a = a * (proj / max(abs(proj), 1e-300))
    return a


def principal_matching(X: np.ndarray, ef: np.ndarray, eg: np.ndarray, rho: np.ndarray, N: int) -> np.ndarray:
    """(k,) int in [0, N): ``X_g ≈ transport(X_f) · exp(−2πi k/N)`` with the smallest residual rotation."""
    d = np.angle(X[ef] * rho / X[eg])  # rotation from X_g to transported X_f
    return np.mod(np.rint(d * N / (2 * np.pi)).astype(np.int64), N)


def vertex_indices(V, F, X, ef, eg, ev, rho, match, N) -> np.ndarray:
    """(n,) int: N × index of every interior vertex (0 on the boundary); sums to N·χ on closed meshes."""
    K, bnd = gaussian_curvature(V, F)
    # residual rotation of the field relative to transport, crossing f → g: δ ∈ (−π/N, π/N]
    delta = np.angle(X[eg] / (X[ef] * rho * np.exp(-2j * np.pi * match / N)))
    n = len(V)
    # counter-clockwise around ev[:,1] the crossing is f → g, around ev[:,0] it is g → f
    tot = K + np.bincount(ev[:, 1], weights=delta, minlength=n) - np.bincount(ev[:, 0], weights=delta, minlength=n)
    idx = np.rint(tot * N / (2 * np.pi)).astype(np.int64)
    idx[bnd] = 0
    return idx
