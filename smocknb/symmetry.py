"""Symmetry elements and lattices: the one type behind every lifted reference (Sec. 5.2.1–5.2.2).

A lifted reference to a vertex of a periodic cell is a pair (vertex id, symmetry element). A symmetry
element ``g = (k, s)`` is the rotation by ``k·2π/N`` about the origin followed by the lattice translation
``s @ T`` (``s`` integer, ``T`` the period vectors as rows). For a translational pattern every element has
``k = 0`` and ``g`` is just the shift ``s``; rotational patterns (N = 3, 4, 6) use ``k`` across seams.

Elements are stored as arrays — ``k`` of shape (m,) and ``s`` of shape (m, 2) — so that whole edge sets are
composed, inverted and keyed at once. Composition follows the action on points:
``(g1 ∘ g2)(x) = g1(g2(x))``, i.e. ``(k1, s1) ∘ (k2, s2) = (k1 + k2, s1 + R^{k1} s2)`` where ``R`` acts on
integer lattice coordinates (the lattice must be invariant under the rotation, which is checked).

Edge keys carry no cap on how many periods an edge may span: canonical rows ``(a, b, k, s0, s1)`` are
numbered by :func:`row_ids` over whatever sets are compared, never packed into a fixed number of bits.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .errors import PatternError

ORDERS = (1, 2, 3, 4, 6)
LATTICE_KINDS = ("square", "rectangular", "triangular")


def rotation(angle: float) -> np.ndarray:
    """(2, 2) float64 — counter-clockwise rotation matrix."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s], [s, c]])


@dataclass(frozen=True, eq=False)
class Lattice:
    """A 2D lattice spanned by two period vectors (rows of ``periods``).

    Parameters
    ----------
    periods : (2, 2) float64
        Period vectors as rows, any orientation (not assumed axis-aligned).
    kind : str
        ``"square"``, ``"rectangular"`` or ``"triangular"`` (hexagonal); informative, the geometry is in
        ``periods``.
    """

    periods: np.ndarray
    kind: str = "rectangular"

    def __post_init__(self) -> None:
        T = np.asarray(self.periods, dtype=np.float64).reshape(2, 2)
        if not np.all(np.isfinite(T)) or abs(np.linalg.det(T)) < 1e-12 * max(float(np.abs(T).max()), 1e-300) ** 2:
            raise PatternError(f"lattice periods must be two independent finite vectors; got {T.tolist()}.")
        if self.kind not in LATTICE_KINDS:
            raise PatternError(f"lattice must be one of {LATTICE_KINDS}; got {self.kind!r}.")
        T.flags.writeable = False
        object.__setattr__(self, "periods", T)

    @classmethod
    def square(cls, a: float = 1.0) -> Lattice:
        return cls(np.array([[a, 0.0], [0.0, a]]), "square")

    @classmethod
    def rectangular(cls, w: float, h: float) -> Lattice:
        return cls(np.array([[w, 0.0], [0.0, h]]), "rectangular")

    @classmethod
    def triangular(cls, a: float = 1.0) -> Lattice:
        """Periods ``a·(1, 0)`` and ``a·(1/2, √3/2)`` (60° apart)."""
        return cls(a * np.array([[1.0, 0.0], [0.5, np.sqrt(3.0) / 2.0]]), "triangular")

    @property
    def area(self) -> float:
        return float(abs(np.linalg.det(self.periods)))

    def fractional(self, points: np.ndarray) -> np.ndarray:
        """(m, 2) — lattice coordinates ``f`` with ``points = f @ periods``."""
        return np.linalg.solve(self.periods.T, np.asarray(points, dtype=np.float64).reshape(-1, 2).T).T

    def reduce(self, points: np.ndarray, eps: float = 1e-9) -> tuple[np.ndarray, np.ndarray]:
        """Points moved into the fundamental parallelogram, and the integer shift removed from each.

        Returns ``(q, s)`` with ``points = q + s @ periods`` and ``q`` in ``[0, 1)²`` lattice coordinates.
        """
        f = self.fractional(points)
        s = np.floor(f + eps).astype(np.int64)
        q = (f - s) @ self.periods
        return q, s

    def rotation_order_ok(self, N: int) -> bool:
        """Whether the rotation by 2π/N maps the lattice onto itself."""
        return rotation_in_lattice(self.periods, N) is not None

    @cached_property
    def max_order(self) -> int:
        """Largest N in (1, 2, 3, 4, 6) for which the lattice is invariant under rotation by 2π/N."""
        return max(N for N in ORDERS if self.rotation_order_ok(N))


def rotation_in_lattice(periods: np.ndarray, N: int, tol: float = 1e-9) -> np.ndarray | None:
    """(2, 2) int64 matrix ``M`` with ``(s @ T) R^T = (s @ M) @ T`` for the rotation by 2π/N, or None.

    ``M`` acts on integer lattice coordinates (row vectors) when the lattice is invariant under the rotation.
    """
    T = np.asarray(periods, dtype=np.float64)
    R = rotation(2 * np.pi / N)
    M = np.linalg.solve(T.T, (T @ R.T).T).T
    Mi = np.rint(M)
    scale = max(float(np.abs(M).max()), 1.0)
    if np.abs(M - Mi).max() > tol * scale:
        return None
    return Mi.astype(np.int64)


@dataclass(frozen=True, eq=False)
class SymmetryGroup:
    """The group of elements ``(k, s)``: rotations by ``k·2π/N`` followed by translations of a lattice.

    Parameters
    ----------
    N : int
        Rotation order, one of 1, 2, 3, 4, 6 (1 and 2 act as purely translational: ``k`` is always 0 there
        in smocknb).
    lattice : Lattice
    """

    N: int
    lattice: Lattice

    def __post_init__(self) -> None:
        if self.N not in ORDERS:
            raise PatternError(f"symmetry order must be one of {ORDERS}; got {self.N!r}.")
        if rotation_in_lattice(self.lattice.periods, self.N) is None:
            raise PatternError(
                f"a {self.lattice.kind} lattice with periods {np.round(self.lattice.periods, 6).tolist()} is not "
                f"invariant under rotation by 360/{self.N} degrees; use a lattice of that symmetry."
            )

    @cached_property
    def _M(self) -> np.ndarray:
        """(N, 2, 2) int64 — the rotation R^k on lattice coordinates (row vectors: s @ M[k])."""
        M1 = rotation_in_lattice(self.lattice.periods, self.N)
        assert M1 is not None
        out = [np.eye(2, dtype=np.int64)]
        for _ in range(1, self.N):
            out.append(out[-1] @ M1)
        return np.stack(out)

    @cached_property
    def _R(self) -> np.ndarray:
        """(N, 2, 2) float64 — rotation matrices R^k."""
        return np.stack([rotation(2 * np.pi * k / self.N) for k in range(self.N)])

    def rotate_shift(self, k: np.ndarray, s: np.ndarray) -> np.ndarray:
        """(m, 2) int64 — lattice coordinates of ``R^k (s @ T)``."""
        k = np.mod(np.asarray(k, dtype=np.int64), self.N)
        s = np.asarray(s, dtype=np.int64).reshape(-1, 2)
        return np.einsum("mi,mij->mj", s, self._M[k])

    def compose(self, k1: np.ndarray, s1: np.ndarray, k2: np.ndarray, s2: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
        """``g1 ∘ g2`` elementwise: ``(k1 + k2 mod N, s1 + R^{k1} s2)``."""
        k1 = np.asarray(k1, dtype=np.int64)
        k = np.mod(k1 + np.asarray(k2, dtype=np.int64), self.N)
        s = np.asarray(s1, dtype=np.int64).reshape(-1, 2) + self.rotate_shift(k1, s2)
        return k, s

    def inverse(self, k: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``g⁻¹`` elementwise: ``(−k mod N, −R^{−k} s)``."""
        k = np.asarray(k, dtype=np.int64)
        ki = np.mod(-k, self.N)
        return ki, -self.rotate_shift(ki, s)

    def apply(self, k: np.ndarray | None, s: np.ndarray, points: np.ndarray,
              periods: np.ndarray | None = None) -> np.ndarray:
        """(m, 2) — ``g(x) = R^k x + s @ T`` for points ``x`` (m, 2), elementwise.

        ``periods`` replaces the lattice's period vectors ``T`` (the same elements acting on a configuration
        whose periods have moved, e.g. the closed cell); ``k`` None means all rotations are zero.
        """
        T = self.lattice.periods if periods is None else np.asarray(periods, dtype=np.float64)
        P = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        s = np.asarray(s).reshape(-1, 2)
        if k is None or not np.any(k):  # the translational case: exactly x + s @ T
            return P + s @ T
        k = np.mod(np.asarray(k, dtype=np.int64), self.N)
        return np.einsum("mij,mj->mi", self._R[k], P) + s @ T

    def compose_grid(self, k1: np.ndarray | None, s1: np.ndarray, k2: np.ndarray | None, s2: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray]:
        """``g1[a] ∘ g2[..., b]`` for every pair: elements (A,) and (A, B) or (B,) → rotations (A, B), shifts (A, B, 2).

        This is how a lifted reference inside a cell (``g2``) is carried to the copy of that cell at ``g1``.
        """
        s1 = np.asarray(s1, dtype=np.int64).reshape(-1, 2)
        s2 = np.asarray(s2, dtype=np.int64)
        A = len(s1)
        s2 = np.broadcast_to(s2, (A, *s2.shape[-2:]) if s2.ndim == 2 else s2.shape)
        B = s2.shape[1]
        K1 = np.zeros(A, dtype=np.int64) if k1 is None else np.asarray(k1, dtype=np.int64)
        K2 = np.zeros((A, B), dtype=np.int64) if k2 is None else np.broadcast_to(np.asarray(k2, dtype=np.int64),
                                                                                 (A, B))
        if not K1.any():  # rotations of the cell are zero: s1 + s2 exactly
            return np.broadcast_to(K2, (A, B)).copy(), s1[:, None, :] + s2
        k, s = self.compose(np.repeat(K1, B), np.repeat(s1, B, axis=0), K2.ravel(), s2.reshape(-1, 2))
        return k.reshape(A, B), s.reshape(A, B, 2)

    @classmethod
    def translational(cls, periods: np.ndarray, kind: str = "rectangular") -> SymmetryGroup:
        """The group of a translational pattern: elements ``(0, s)`` of the lattice spanned by ``periods``."""
        return cls(1, Lattice(np.asarray(periods, dtype=np.float64), kind))

    def canonical_edges(self, i: np.ndarray, j: np.ndarray, k: np.ndarray, s: np.ndarray
                        ) -> tuple[np.ndarray, np.ndarray]:
        """Canonical rows of lifted edges ``(i, j, g) ~ (j, i, g⁻¹)``; see :func:`canonical_edges`."""
        return canonical_edges(i, j, k, s, self)


def canonical_edges(i: np.ndarray, j: np.ndarray, k: np.ndarray | None, s: np.ndarray,
                    group: SymmetryGroup | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Canonical rows ``(a, b, k, s0, s1)`` of lifted edges and whether each was flipped.

    An edge ``(i, j, g)`` joins vertex ``i`` of the base cell to the copy ``g(j)``; the same edge seen from
    its other end is ``(j, i, g⁻¹)``. The canonical form is the one with the smaller ``(a, b, k)`` and, on a
    tie, the lexicographically larger translation.

    Parameters
    ----------
    i, j : (m,) int
    k : (m,) int or None
        Rotation parts (None: all zero, a translational edge set; ``group`` may then be omitted).
    s : (m, 2) int
        Translation parts.
    group : SymmetryGroup, needed when some ``k ≠ 0``.

    Returns
    -------
    rows : (m, 5) int64
    flip : (m,) bool — the edge was stored as ``(j, i, g⁻¹)``
    """
    i = np.asarray(i, dtype=np.int64).ravel()
    j = np.asarray(j, dtype=np.int64).ravel()
    s = np.asarray(s, dtype=np.int64).reshape(-1, 2)
    if k is None:
        k = np.zeros(len(i), dtype=np.int64)
    k = np.asarray(k, dtype=np.int64).ravel()
    if np.any(k != 0):
        if group is None:
            raise ValueError("edges with rotations need their SymmetryGroup")
        ki, si = group.inverse(k, s)
    else:
        ki, si = k, -s
    fwd = np.stack([i, j, k, s[:, 0], s[:, 1]], axis=1)
    bwd = np.stack([j, i, ki, si[:, 0], si[:, 1]], axis=1)
    # the representative: smaller (a, b, k), then the larger translation (a loop (i, i, s) keeps s > 0)
    sign = np.array([1, 1, 1, -1, -1])
    flip = _lex_less(bwd * sign, fwd * sign)
    return np.where(flip[:, None], bwd, fwd), flip


def _lex_less(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(m,) bool — row-wise lexicographic ``a < b``."""
    out = np.zeros(len(a), dtype=bool)
    decided = np.zeros(len(a), dtype=bool)
    for c in range(a.shape[1]):
        lt = ~decided & (a[:, c] < b[:, c])
        gt = ~decided & (a[:, c] > b[:, c])
        out |= lt
        decided |= lt | gt
    return out


def row_ids(*tables: np.ndarray) -> list[np.ndarray]:
    """Consistent integer ids for integer rows across several tables (equal rows get equal ids).

    The ids are ranks in lexicographic row order, so sorting by id sorts the rows.
    """
    sizes = [len(t) for t in tables]
    width = max((t.shape[1] for t in tables if t.ndim == 2 and t.size), default=1)
    allrows = np.concatenate([np.asarray(t, dtype=np.int64).reshape(-1, width) for t in tables])
    if len(allrows) == 0:
        return [np.zeros(0, dtype=np.int64) for _ in tables]
    _, inv = np.unique(allrows, axis=0, return_inverse=True)
    inv = inv.ravel().astype(np.int64)
    return list(np.split(inv, np.cumsum(sizes)[:-1]))


def edge_keys(*edge_sets: tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray],
              group: SymmetryGroup | None = None) -> list[tuple[np.ndarray, np.ndarray]]:
    """Comparable int64 keys of several sets of lifted edges ``(i, j, k, s)`` at once, and their flips.

    Keys are consistent across the sets given in one call (use them with ``np.unique``, ``np.isin`` or
    ``np.searchsorted``); they are not stable across calls.
    """
    canon = [canonical_edges(i, j, k, s, group) for i, j, k, s in edge_sets]
    ids = row_ids(*(r for r, _ in canon))
    return [(key, flip) for key, (_, flip) in zip(ids, canon, strict=True)]


class EdgeKeyer:
    """Stable int64 keys of lifted edges of one Tangram: equal keys ⇔ the same edge up to ``(i, j, g) ~ (j, i, g⁻¹)``.

    The mixed radix is chosen from the largest translation the Tangram uses (``bound``), so an edge may span
    any number of periods; only the product ``n² · N · (2·bound+1)²`` must fit in 63 bits.

    Parameters
    ----------
    n : int — number of vertex ids
    bound : int — largest ``|s|`` component that will be keyed
    group : SymmetryGroup, optional — needed for edges with rotations
    """

    def __init__(self, n: int, bound: int, group: SymmetryGroup | None = None) -> None:
        self.n = max(int(n), 1)
        self.N = group.N if group is not None else 1
        self.group = group
        self.bound = max(int(bound), 1)
        self.base = 2 * self.bound + 1
        if float(self.n) ** 2 * self.N * float(self.base) ** 2 >= 2.0**62:
            raise PatternError(
                f"{self.n} vertices with edges spanning up to {self.bound} periods exceed the edge-key range; "
                "use a smaller unit cell."
            )

    def __call__(self, i: np.ndarray, j: np.ndarray, s: np.ndarray, k: np.ndarray | None = None
                 ) -> tuple[np.ndarray, np.ndarray]:
        """(m,) int64 keys and (m,) bool flips of edges ``(i, j, (k, s))``."""
        rows, flip = canonical_edges(i, j, k, s, self.group)
        if len(rows) and np.abs(rows[:, 3:]).max() > self.bound:
            raise PatternError(
                f"an edge spans {int(np.abs(rows[:, 3:]).max())} periods, more than the {self.bound} this "
                "Tangram was keyed for."
            )
        key = ((rows[:, 0] * self.n + rows[:, 1]) * self.N + rows[:, 2]) * self.base + rows[:, 3] + self.bound
        return key * self.base + rows[:, 4] + self.bound, flip
