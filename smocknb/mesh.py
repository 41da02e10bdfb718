"""Target meshes: loading (OBJ, OFF, PLY, STL), welding, cleaning, validation, topology, built-ins.

Every problem a user can cause ends in a :class:`MeshError` with one line that names it and the remedy.
"""

from __future__ import annotations

import hashlib
import warnings
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from .errors import MeshError, clean_text, suggest
from .geometry import meshops

MIN_FACES = 8
FORMATS = (".obj", ".off", ".ply", ".stl")
#: extents (longest bounding-box side) outside [MIN_EXTENT, MAX_EXTENT] are refused: squares of lengths must
#: stay finite and normal in float64.
MIN_EXTENT, MAX_EXTENT = 1e-100, 1e100
#: meshes whose extent lies outside this range (or that lie far from the origin) are normalised for the
#: computation (centred, extent 1); every output is mapped back to the mesh's own frame.
COMFORT_EXTENT = (2.0**-10, 2.0**10)
#: refuse a mesh whose extent is more than this many median edge lengths: an outlier vertex.
MAX_EXTENT_PER_EDGE = 1e4


@dataclass(frozen=True, eq=False)
class Mesh:
    """A validated, manifold, consistently oriented, connected triangle mesh.

    Attributes
    ----------
    V : (n, 3) float64
    F : (m, 3) int64
    name : str
    cleaning : dict — what loading changed (welded vertices, removed faces / vertices)
    """

    V: np.ndarray
    F: np.ndarray
    name: str = "mesh"
    cleaning: dict[str, int] = field(default_factory=dict)
    #: the mesh's own frame: its file coordinates are ``V * unit + origin`` (see :meth:`normalized`)
    origin: np.ndarray | None = None
    unit: float = 1.0

    def to_world(self, P: np.ndarray) -> np.ndarray:
        """(k, 3) points of this mesh's frame in the frame of the file it was loaded from."""
        P = np.asarray(P, dtype=np.float64) * self.unit
        return P if self.origin is None else P + self.origin

    def normalized(self) -> Mesh:
        """This mesh, or — when its extent lies outside ``COMFORT_EXTENT`` or it lies far from the origin — a
        copy centred on its bounding box and scaled to extent 1; ``to_world`` maps its points back."""
        if self.origin is not None or self.unit != 1.0:
            return self
        lo, hi = self.V.min(axis=0), self.V.max(axis=0)
        ext = float((hi - lo).max())
        centre = 0.5 * (lo + hi)
        far = float(np.abs(centre).max()) > 1e4 * ext
        if COMFORT_EXTENT[0] <= ext <= COMFORT_EXTENT[1] and not far:
            return self
        unit, origin = ext, centre
        V = (self.V - origin) / unit
        V.flags.writeable = False
        return Mesh(V=V, F=self.F, name=self.name, cleaning=self.cleaning, origin=origin, unit=unit)

    @cached_property
    def edges(self) -> np.ndarray:
        """(e, 2) int64 — unique undirected edges, sorted."""
        E = np.sort(self.F[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
        n = len(self.V)
        u = _sorted_unique(_pair_key(E, n))
        return np.stack([u // n, u % n], axis=1).astype(E.dtype, copy=False)

    @cached_property
    def boundary_edges(self) -> np.ndarray:
        """(b, 2) int64 — directed boundary edges (as they appear in their face)."""
        H = self.F[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
        key = _pair_key(np.sort(H, axis=1), len(self.V))
        _, inv, cnt = np.unique(key, return_inverse=True, return_counts=True)
        return H[cnt[inv] == 1]

    @cached_property
    def boundary_loops(self) -> list[np.ndarray]:
        """Ordered vertex loops of the boundary."""
        B = self.boundary_edges
        nxt = dict(zip(B[:, 0].tolist(), B[:, 1].tolist(), strict=True))
        loops, seen = [], set()
        for start in B[:, 0].tolist():
            if start in seen:
                continue
            loop, v = [], start
            while v not in seen:
                seen.add(v)
                loop.append(v)
                v = nxt[v]
            loops.append(np.asarray(loop, dtype=np.int64))
        return loops

    @property
    def euler_characteristic(self) -> int:
        return len(self.V) - len(self.edges) + len(self.F)

    @property
    def genus(self) -> int:
        return (2 - self.euler_characteristic - len(self.boundary_loops)) // 2

    @property
    def is_disk(self) -> bool:
        return len(self.boundary_loops) == 1 and self.genus == 0

    @cached_property
    def face_normals(self) -> np.ndarray:
        return meshops.face_normals(self.V, self.F)

    @cached_property
    def face_areas(self) -> np.ndarray:
        return meshops.triangle_areas(self.V, self.F)

    @property
    def area(self) -> float:
        return float(self.face_areas.sum())

    @property
    def bbox_diagonal(self) -> float:
        return float(np.linalg.norm(np.ptp(self.V, axis=0)))

    @cached_property
    def vertex_normals(self) -> np.ndarray:
        return meshops.vertex_normals(self.V, self.F)

    @cached_property
    def fingerprint(self) -> str:
        h = hashlib.sha1(np.ascontiguousarray(self.V).tobytes() + np.ascontiguousarray(self.F).tobytes())
        return h.hexdigest()[:16]

    def topology(self) -> dict[str, Any]:
        return {
            "vertices": len(self.V),
            "faces": len(self.F),
            "boundary_loops": len(self.boundary_loops),
            "genus": self.genus,
            "euler_characteristic": self.euler_characteristic,
            "disk": self.is_disk,
        }

    def __repr__(self) -> str:
        t = self.topology()
        return (f"Mesh('{self.name}', {t['vertices']} vertices, {t['faces']} faces, "
                f"{t['boundary_loops']} boundary loops, genus {t['genus']}, χ={t['euler_characteristic']})")


# ---------------------------------------------------------------------- cleaning and validation


class MeshRepairWarning(UserWarning):
    """Loading changed the mesh in a way its author may want to know (faces wound against their neighbours
    turned over); ``Mesh.cleaning`` counts it too."""


def clean_mesh(V: Any, F: Any, name: str = "mesh", largest_component: bool = False) -> Mesh:
    """Weld exact duplicate vertices, drop degenerate faces and unreferenced vertices, then validate.

    Faces wound against their neighbours (an orientable mesh, e.g. an STL export with some faces flipped) are
    turned over, each connected part to the winding most of its faces have, with a :class:`MeshRepairWarning`
    and ``cleaning['reoriented_faces']``; a one-sided (non-orientable) surface is refused."""
    try:
        V = np.asarray(V, dtype=np.float64)
        F = np.asarray(F)
    except (TypeError, ValueError):
        raise MeshError(f"{name}: vertices and faces must be numeric arrays.") from None
    if V.ndim != 2 or V.shape[1] != 3:
        raise MeshError(f"{name}: vertices must have shape (n, 3); got {V.shape}.")
    if F.ndim != 2 or F.shape[1] != 3 or (F.size and not np.issubdtype(F.dtype, np.integer)):
        raise MeshError(f"{name}: faces must have shape (m, 3) of integer vertex indices; got {F.shape} {F.dtype}.")
    try:
        F = F.astype(np.int64, casting="safe") if F.dtype.kind == "u" and F.dtype.itemsize >= 8 \
            else F.astype(np.int64)
    except TypeError:
        raise MeshError(f"{name}: face indices do not fit in 64-bit integers; the file is corrupt.") from None
    if len(V) == 0 or len(F) == 0:
        raise MeshError(f"{name}: the mesh has no {'vertices' if len(V) == 0 else 'faces'}; give a file with "
                        "a triangle mesh in it.")
    if not np.all(np.isfinite(V)):
        raise MeshError(f"{name}: {int((~np.isfinite(V)).any(axis=1).sum())} vertices have NaN or infinite "
                        "coordinates; fix or remove them.")
    if F.size and (F.min() < 0 or F.max() >= len(V)):
        raise MeshError(f"{name}: a face refers to vertex {int(F.max())} but there are only {len(V)} vertices; "
                        "the file is truncated or corrupt.")
    if len(V):
        ext = float(np.ptp(V, axis=0).max())
        if not MIN_EXTENT <= ext <= MAX_EXTENT:
            raise MeshError(f"{name}: the mesh extent {ext:.3g} (longest bounding-box side) lies outside "
                            f"[{MIN_EXTENT:g}, {MAX_EXTENT:g}] units; rescale the file (e.g. to millimetres).")
        if float(np.abs(V).max()) > 1e12 * ext:
            raise MeshError(f"{name}: the mesh lies {float(np.abs(V).max()):.3g} units from the origin but is only "
                            f"{ext:.3g} across; float64 cannot hold its shape there. Move it near the origin.")
    report: dict[str, int] = {}
    # weld exact duplicates
    Vu, inv = np.unique(V, axis=0, return_inverse=True)
    report["welded_vertices"] = len(V) - len(Vu)
    F = inv.ravel()[F]
    V = Vu
    # degenerate faces: repeated index or zero area
    rep = (F[:, 0] == F[:, 1]) | (F[:, 1] == F[:, 2]) | (F[:, 2] == F[:, 0])
    Vs = V / float(np.ptp(V, axis=0).max() or 1.0)  # relative test: no underflow for tiny units
    cr = np.cross(Vs[F[:, 1]] - Vs[F[:, 0]], Vs[F[:, 2]] - Vs[F[:, 0]])
    zero = np.linalg.norm(cr, axis=1) == 0.0
    bad = rep | zero
    report["degenerate_faces_removed"] = int(bad.sum())
    F = F[~bad]
    # duplicate faces (same vertex set)
    key = np.sort(F, axis=1)
    order = np.lexsort((key[:, 2], key[:, 1], key[:, 0]))  # stable: a face before its later duplicates
    sk = key[order]
    new = np.r_[True, (sk[1:] != sk[:-1]).any(axis=1)] if len(sk) else np.zeros(0, dtype=bool)
    first = order[new]  # the first face of every vertex set
    report["duplicate_faces_removed"] = len(F) - len(first)
    F = F[np.sort(first)]
    if len(F) < MIN_FACES:
        raise MeshError(f"{name}: only {len(F)} usable faces; a target surface needs at least {MIN_FACES} "
                        "triangles (remesh it finer).")
    # components
    n_comp, labels = _face_components(F, len(V))
    if n_comp > 1:
        sizes = np.bincount(labels)
        if not largest_component:
            raise MeshError(f"{name}: the mesh has {n_comp} separate components (largest: {sizes.max()} of "
                            f"{len(F)} faces); keep the largest with largest_component=True "
                            "(command line: --largest-component) or split the file.")
        F = F[labels == int(np.argmax(sizes))]
        report["faces_in_dropped_components"] = int(len(labels) - sizes.max())
    used = _sorted_unique(F)
    report["unreferenced_vertices_removed"] = len(V) - len(used)
    remap = np.full(len(V), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    V, F = V[used], remap[F]
    _check_outliers(V, F, name)
    F, turned = _check_manifold(F, len(V), name)
    if turned:
        report["reoriented_faces"] = turned
        warnings.warn(f"{name}: {turned} of {len(F)} faces were wound against their neighbours and were turned "
                      "over (each connected part keeps the winding of most of its faces)", MeshRepairWarning,
                      stacklevel=2)
    V.flags.writeable = False
    F.flags.writeable = False
    return Mesh(V=V, F=F, name=name, cleaning={k: v for k, v in report.items() if v})


def _check_outliers(V: np.ndarray, F: np.ndarray, name: str) -> None:
    """Refuse a mesh whose extent is far larger than its edges (an outlier vertex stretches the box)."""
    E = F[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    ext = float(np.ptp(V, axis=0).max())
    med = float(np.median(np.linalg.norm(V[E[:, 1]] - V[E[:, 0]], axis=1)))
    if ext > MAX_EXTENT_PER_EDGE * med:
        centre = np.median(V, axis=0)
        far = int(np.argmax(np.linalg.norm(V - centre, axis=1)))  # reported by position: indices are renumbered
        raise MeshError(f"{name}: the vertex at {np.array2string(V[far], precision=3)} is an outlier: the mesh "
                        f"extent {ext:.3g} is {ext / med:.3g} times its median edge length {med:.3g} (limit "
                        f"{MAX_EXTENT_PER_EDGE:g}); remove the stray vertex or its faces.")


def _winding_flips(H: np.ndarray, inv: np.ndarray, cnt: np.ndarray, m: int) -> np.ndarray | None:
    """(m,) bool — the faces to turn over so that every interior edge is traversed once in each direction, or
    None when the mesh is not orientable. ``H`` (3m, 2) are the half-edges of a manifold mesh, ``inv`` / ``cnt``
    their undirected keys' inverse and counts. Double cover: node f is face f as wound, f + m turned over; two
    faces across an edge traversed in opposite directions keep the same choice, in the same direction the
    opposite one. The mesh is orientable unless some face is joined to its own turned-over copy; then each
    component of the cover is one consistent winding of one connected part, and of a part's two windings the
    one that keeps more of its faces as they are wins (a tie: the one that keeps the part's first face)."""
    order = np.argsort(inv, kind="stable")
    starts = np.searchsorted(inv[order], np.arange(len(cnt)))
    paired = cnt == 2
    h1, h2 = order[starts[paired]], order[starts[paired] + 1]
    f1, f2 = h1 // 3, h2 // 3
    flip = (H[h1, 0] == H[h2, 0]).astype(np.int64) * m
    rows = np.concatenate([f1, f1 + m])
    cols = np.concatenate([f2 + flip, f2 + m - flip])
    G = sp.coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(2 * m, 2 * m))
    n_lab, lab = connected_components(G, directed=False)
    keep, turn = lab[:m], lab[m:]
    if np.any(keep == turn):
        return None
    kept = np.bincount(keep, minlength=n_lab)  # per winding: how many faces it keeps as they are
    first = np.full(n_lab, m, dtype=np.int64)
    np.minimum.at(first, keep, np.arange(m))  # per winding: the first face it keeps
    # face f keeps its winding when its own winding beats the other one of its part
    own = (kept[keep] > kept[turn]) | ((kept[keep] == kept[turn]) & (first[keep] < first[turn]))
    return ~own


def _pair_key(E: np.ndarray, n: int) -> np.ndarray:
    """(k,) int64 — one integer per row of ``E`` (k, 2) over ``[0, n)``, ordered as the rows are
    lexicographically: a 1D ``np.unique`` of it replaces the row-wise one (``axis=0``, which sorts rows as
    structured records and took most of a mesh's loading and topology check)."""
    return E[:, 0].astype(np.int64) * n + E[:, 1]


def _sorted_unique(a: np.ndarray) -> np.ndarray:
    """``np.unique(a)`` (the sorted distinct values of ``a``, flattened) by one sort and a comparison of
    neighbours: NumPy 2's ``np.unique`` without ``return_*`` takes a hash table first, which cost four to five
    times as much on a mesh's edge keys (``python bench/startup.py``: mesh loading and the topology check)."""
    v = np.sort(np.asarray(a).ravel())
    keep = np.ones(len(v), dtype=bool)
    np.not_equal(v[1:], v[:-1], out=keep[1:])
    return v[keep]


def _face_components(F: np.ndarray, n: int) -> tuple[int, np.ndarray]:
    m = len(F)
    rows = np.repeat(np.arange(m), 3)
    A = sp.coo_matrix((np.ones(3 * m), (rows, F.ravel())), shape=(m, n)).tocsr()
    n_comp, lab = connected_components(A @ A.T, directed=False)
    return int(n_comp), lab


def _check_manifold(F: np.ndarray, n: int, name: str) -> tuple[np.ndarray, int]:
    """Refuse non-manifold edges and vertices and one-sided surfaces; an orientable mesh with some faces wound
    against their neighbours is wound consistently (:func:`_winding_flips`). Returns (F, number of faces
    turned over)."""
    H = F[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    uk, inv, cnt = np.unique(_pair_key(np.sort(H, axis=1), n), return_inverse=True, return_counts=True)
    if (cnt > 2).any():
        e = divmod(int(uk[np.argmax(cnt)]), n)
        raise MeshError(f"{name}: non-manifold edge ({e[0]}, {e[1]}) is shared by {cnt.max()} faces; repair the "
                        "mesh (e.g. remove the extra faces) before smocking it.")
    # orientation: an interior edge must appear once in each direction
    _, dcnt = np.unique(_pair_key(H, n), return_counts=True)
    if (dcnt > 1).any():
        turn = _winding_flips(H, inv, cnt, len(F))
        if turn is None:
            raise MeshError(f"{name}: the surface is not orientable (one-sided, like a Moebius strip): no winding "
                            "of its faces is consistent, and a smocking pattern needs a two-sided surface; cut the "
                            "band open across its width or choose another surface.")
        F = F.copy()
        F[turn] = F[turn, ::-1]
        F, again = _check_manifold(F, n, name)
        assert again == 0  # the winding found is consistent
        return F, int(turn.sum())
    # non-manifold vertices: corners around a vertex must form one fan
    h = np.arange(len(H))
    order = np.argsort(inv, kind="stable")
    starts = np.searchsorted(inv[order], np.arange(len(uk)))
    paired = cnt == 2
    h1, h2 = order[starts[paired]], order[starts[paired] + 1]
    f1, f2 = h1 // 3, h2 // 3
    a, b = H[h1, 0], H[h1, 1]
    del h

    # corner id = 3 * face + local index of the vertex
    def cid(f: np.ndarray, v: np.ndarray) -> np.ndarray:
        return 3 * f + np.argmax(F[f] == v[:, None], axis=1)

    rows = np.concatenate([cid(f1, a), cid(f1, b)])
    cols = np.concatenate([cid(f2, a), cid(f2, b)])
    G = sp.coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(3 * len(F), 3 * len(F)))
    _, lab = connected_components(G, directed=False)
    verts = F.ravel()
    n_lab = int(lab.max(initial=0)) + 1
    fans = np.bincount(_sorted_unique(verts.astype(np.int64) * n_lab + lab) // n_lab, minlength=n)
    if (fans > 1).any():
        v = int(np.argmax(fans))
        raise MeshError(f"{name}: non-manifold vertex {v} joins {fans.max()} separate fans of faces; split it or "
                        "remove one fan before smocking.")
    return F, 0


# ---------------------------------------------------------------------- loading


def load_mesh(spec: str | Path | Mesh, largest_component: bool = False, max_faces: int | None = None) -> Mesh:
    """Load and validate a target mesh: a path (OBJ, OFF, PLY, STL) or ``builtin:NAME``.

    More than ``max_faces`` triangles (default :data:`smocknb.limits.MAX_FACES`) are refused before cleaning.
    """
    if isinstance(spec, Mesh):
        _check_faces(len(spec.F), spec.name, max_faces)
        return spec
    if not isinstance(spec, (str, Path)):
        raise MeshError(f"a mesh is a file path, 'builtin:NAME' or a Mesh; got {type(spec).__name__}.")
    text = str(spec)
    if text.startswith("builtin:"):
        return builtin_mesh(text.split(":", 1)[1])
    path = Path(text)
    shown = clean_text(text)
    if path.is_dir():
        raise MeshError(f"'{shown}' is a folder, not a mesh file; give an OBJ/OFF/PLY/STL file inside it.")
    if not path.is_file():
        hint = " Built-in surfaces: " + ", ".join(f"builtin:{n}" for n in BUILTINS) + "."
        raise MeshError(f"mesh file '{shown}' does not exist; check the path.{hint}")
    suffix = path.suffix.lower()
    if suffix not in FORMATS:
        raise MeshError(f"'{clean_text(path.name)}': unsupported mesh format '{clean_text(suffix) or '(none)'}'; use "
                        f"one of {', '.join(FORMATS)}.")
    V, F = _read(path, suffix)
    name = clean_text(path.stem, 80) or "mesh"
    _check_faces(len(F), name, max_faces)
    return clean_mesh(V, F, name=name, largest_component=largest_component)


def _check_faces(n: int, name: str, max_faces: int | None) -> None:
    from . import limits
    from .errors import LimitError

    if max_faces is None:
        limits.check_faces(n, name)
    elif n > max_faces:
        raise LimitError(f"{name}: {n:,} faces exceed max_faces={max_faces:,}; simplify the mesh or raise "
                         "max_faces.")


def _read(path: Path, suffix: str) -> tuple[np.ndarray, np.ndarray]:
    data = path.read_bytes()
    if len(data) == 0:
        raise MeshError(f"'{path.name}' is empty.")
    if suffix == ".obj":
        return _read_obj(data, path.name)
    if suffix == ".off":
        return _read_off(data, path.name)
    import io

    import trimesh

    try:
        m = trimesh.load(io.BytesIO(data), file_type=suffix[1:], process=False, force="mesh")
        V = np.asarray(getattr(m, "vertices"), dtype=np.float64)  # noqa: B009
        F = np.asarray(getattr(m, "faces"))  # noqa: B009
    except Exception as exc:  # trimesh raises many kinds on corrupt input
        first = (str(exc).splitlines() or [type(exc).__name__])[0][:120]
        raise MeshError(f"cannot read '{path.name}' as {suffix[1:].upper()} ({first}); the file is corrupt or not "
                        f"a {suffix[1:].upper()} mesh: export it again, e.g. as OBJ.") from None
    if F.size == 0:
        raise MeshError(f"'{path.name}' holds no triangles.")
    return V, F


def _decode(data: bytes, name: str) -> str:
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        try:
            return data.decode("latin-1")
        except UnicodeDecodeError:  # pragma: no cover
            raise MeshError(f"'{name}' is not a text file.") from None


def _read_plain_obj(text: str) -> tuple[np.ndarray, np.ndarray] | None:
    """(V, F) of an OBJ whose records are all ``v x y z`` and ``f a b c`` (positive indices within range;
    other records ignored), parsed by numpy; None for anything else, which :func:`_read_obj` reads line by
    line with its messages."""
    vs: list[str] = []
    fs: list[str] = []
    for raw in text.splitlines():
        if raw.startswith("v "):
            vs.append(raw[2:])
        elif raw.startswith("f "):
            fs.append(raw[2:])
        elif raw.split("#", 1)[0].split()[:1] in (["v"], ["f"]):  # a record this fast path does not read
            return None
    if not vs or not fs:
        return None
    vt, ft = " ".join(vs), " ".join(fs)
    if "#" in vt or "#" in ft or "/" in ft:
        return None
    try:
        V = np.array(vt.split(), dtype=np.float64)
        F = np.array(ft.split(), dtype=np.int64)
    except (ValueError, OverflowError):
        return None
    if len(V) != 3 * len(vs) or len(F) != 3 * len(fs) or F.min() < 1 or F.max() > len(vs):
        return None
    return V.reshape(-1, 3), (F - 1).reshape(-1, 3)


def _read_obj(data: bytes, name: str) -> tuple[np.ndarray, np.ndarray]:
    text = _decode(data, name)
    plain = _read_plain_obj(text)
    if plain is not None:
        return plain
    V: list[list[float]] = []
    F: list[list[int]] = []
    for k, raw in enumerate(text.splitlines(), start=1):
        toks = raw.split("#", 1)[0].split()
        if not toks:
            continue
        try:
            if toks[0] == "v":
                V.append([float(t) for t in toks[1:4]])
                if len(V[-1]) != 3:
                    raise ValueError
            elif toks[0] == "f":
                idx = []
                for t in toks[1:]:
                    i = int(t.split("/", 1)[0])
                    idx.append(i - 1 if i > 0 else len(V) + i)
                if len(idx) < 3:
                    raise ValueError
                for j in range(1, len(idx) - 1):  # fan-triangulate polygons
                    F.append([idx[0], idx[j], idx[j + 1]])
        except (ValueError, OverflowError):
            raise MeshError(f"'{name}' line {k}: malformed '{clean_text(toks[0], 20)}' record: "
                            f"{clean_text(raw.strip(), 60)!r}.") from None
    if not V or not F:
        raise MeshError(f"'{name}' holds no {'vertices' if not V else 'faces'}; is it a mesh?")
    return np.asarray(V), _index_array(F, len(V), name)


def _index_array(F: list[list[int]], n: int, name: str) -> np.ndarray:
    """(m, 3) int64 of parsed face indices; an index beyond any vertex (or int64) is a one-line error."""
    flat = [i for f in F for i in f]
    bad = next((i for i in flat if not 0 <= i < n), None)
    if bad is not None:
        shown = str(bad) if len(str(bad)) <= 24 else str(bad)[:20] + "..."
        raise MeshError(f"'{name}': a face refers to vertex {shown} but there are only {n} vertices; the file is "
                        "truncated or corrupt.")
    return np.asarray(F, dtype=np.int64).reshape(-1, 3)


def _read_off(data: bytes, name: str) -> tuple[np.ndarray, np.ndarray]:
    toks = []
    for raw in _decode(data, name).splitlines():
        toks += raw.split("#", 1)[0].split()
    if not toks or not toks[0].endswith("OFF"):
        raise MeshError(f"'{name}' does not start with 'OFF'; it is not an OFF file.")
    try:
        nv, nf = int(toks[1]), int(toks[2])
        if nv < 0 or nf < 0 or 4 + 3 * nv > len(toks) + 1:
            raise ValueError
        V = np.asarray([float(t) for t in toks[4 : 4 + 3 * nv]]).reshape(nv, 3)
        F: list[list[int]] = []
        p = 4 + 3 * nv
        for _ in range(nf):
            c = int(toks[p])
            idx = [int(t) for t in toks[p + 1 : p + 1 + c]]
            if c < 3 or len(idx) != c:
                raise ValueError
            F += [[idx[0], idx[j], idx[j + 1]] for j in range(1, c - 1)]
            p += 1 + c
    except (ValueError, IndexError, OverflowError, MemoryError):
        raise MeshError(f"'{name}': truncated or malformed OFF data.") from None
    return V, _index_array(F, len(V), name)


def save_obj(path: str | Path, V: np.ndarray, F: np.ndarray, header: str = "") -> Path:
    path = Path(path)
    lines = [f"# {clean_text(header, 200)}"] if header else []
    # Python numbers (tolist) format several times faster than numpy scalars, to the same text
    lines += [f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in np.asarray(V, dtype=np.float64).tolist()]
    lines += [f"f {a} {b} {c}" for a, b, c in (np.asarray(F, dtype=np.int64) + 1).tolist()]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


# ---------------------------------------------------------------------- built-in surfaces


def _disk_grid(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Triangulated unit disk: a square grid pushed onto the disk (elliptical grid mapping)."""
    t = np.linspace(-1.0, 1.0, n + 1)
    x, y = np.meshgrid(t, t)
    u = x * np.sqrt(1 - y**2 / 2)
    v = y * np.sqrt(1 - x**2 / 2)
    P = np.stack([u.ravel(), v.ravel()], axis=1)
    return P, _grid_faces(n, n)


def _grid_faces(nx: int, ny: int) -> np.ndarray:
    i, j = np.meshgrid(np.arange(nx), np.arange(ny))
    a = (j * (nx + 1) + i).ravel()
    b, c, d = a + 1, a + nx + 2, a + nx + 1
    # alternate diagonals for symmetry
    flip = ((i + j) % 2 == 0).ravel()
    t1 = np.where(flip[:, None], np.stack([a, b, c], 1), np.stack([a, b, d], 1))
    t2 = np.where(flip[:, None], np.stack([a, c, d], 1), np.stack([b, c, d], 1))
    return np.concatenate([t1, t2])


def _hemisphere(n: int = 24) -> tuple[np.ndarray, np.ndarray]:
    P, F = _disk_grid(n)
    r = np.linalg.norm(P, axis=1)
    theta = r * (np.pi / 2)  # polar angle: equal-distance map of the disk to the hemisphere
    phi = np.arctan2(P[:, 1], P[:, 0])
    V = np.stack([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)], axis=1)
    return V, F


def _saddle(n: int = 24) -> tuple[np.ndarray, np.ndarray]:
    P, F = _disk_grid(n)
    return np.column_stack([P, 0.5 * (P[:, 0] ** 2 - P[:, 1] ** 2)]), F


def _hyperboloid(n: int = 24) -> tuple[np.ndarray, np.ndarray]:
    t = np.linspace(-1, 1, n + 1)
    a, z = np.meshgrid(t * np.pi / 3, t * 0.8)
    r = np.sqrt(1 + z**2)
    V = np.stack([r * np.cos(a), r * np.sin(a), z], axis=-1).reshape(-1, 3)
    return V, _grid_faces(n, n)


def _bump(n: int = 24) -> tuple[np.ndarray, np.ndarray]:
    P, F = _disk_grid(n)
    return np.column_stack([P, 0.45 * np.exp(-np.sum(P**2, axis=1) / 0.25)]), F


def _wavy(n: int = 24) -> tuple[np.ndarray, np.ndarray]:
    t = np.linspace(-1, 1, n + 1)
    x, y = np.meshgrid(t, t)
    z = 0.12 * np.sin(2.5 * x) * np.cos(2.0 * y)
    return np.stack([x, y, z], axis=-1).reshape(-1, 3), _grid_faces(n, n)


def _flat(n: int = 16) -> tuple[np.ndarray, np.ndarray]:
    t = np.linspace(-1, 1, n + 1)
    x, y = np.meshgrid(t, t)
    return np.stack([x, y, 0 * x], axis=-1).reshape(-1, 3), _grid_faces(n, n)


BUILTINS = {
    "saddle": (_saddle, "hyperbolic paraboloid z = (x² − y²)/2 over the unit disk (the 'Pringle')"),
    "hemisphere": (_hemisphere, "unit hemisphere (positive curvature)"),
    "hyperboloid": (_hyperboloid, "patch of the one-sheet hyperboloid x² + y² − z² = 1 (negative curvature)"),
    "bump": (_bump, "Gaussian bump over the unit disk (curvature of both signs)"),
    "wavy": (_wavy, "wavy sheet z = 0.12 sin 2.5x cos 2y over a square"),
    "flat": (_flat, "flat square (a target that smocking reproduces exactly)"),
}


def builtin_mesh(name: str, resolution: int = 24) -> Mesh:
    """A procedural example surface by name (``saddle``, ``hemisphere``, ``hyperboloid``, ``bump``, ...)."""
    key = name.strip().lower()
    if key not in BUILTINS:
        raise MeshError(f"unknown built-in surface '{name}'.{suggest(key, list(BUILTINS))} Built-ins: "
                        + ", ".join(f"builtin:{n}" for n in BUILTINS) + ".")
    if not 2 <= resolution <= 512:
        raise MeshError(f"built-in resolution must lie in [2, 512]; got {resolution}.")
    V, F = BUILTINS[key][0](resolution)
    return clean_mesh(V, F, name=f"builtin:{key}")
