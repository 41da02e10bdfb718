"""Parts of a seamless design left open around given points (Fig. 19: an opening to turn the result inside out).

An opening is a point on (or near) the surface with either a fraction of the surface area or a radius:

- ``fraction=F`` leaves unsmocked the ``Y^c`` cells nearest to the point (by the straight-line distance of
  their centroid) whose area makes up ``F`` of the whole lattice's area;
- ``radius=R`` leaves unsmocked every cell whose centroid lies within ``R`` (mesh units) of the point.

The point is a 3D position in the mesh's own frame, or ``top`` / ``bottom`` (the highest / lowest mesh
vertex, largest / smallest z). Written as text (the command line's ``--open`` and ``field__open_around``)::

    X,Y,Z:fraction=F        X,Y,Z:radius=R        top:fraction=F        (several joined by ';')

or, in Python, as a sequence of mappings ``{"at": (x, y, z) | "top" | "bottom", "fraction": F}`` /
``{"at": ..., "radius": R}``. :func:`normalize_openings` turns either into one canonical text, so the
stage parameter stays a frozen, comparable value.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..errors import MeshError, ParameterError
from ..geometry.latticemesh import LatticeMesh
from ..geometry.project import closest_on_triangles

FORM = "X,Y,Z:fraction=F or X,Y,Z:radius=R (X,Y,Z may be 'top' or 'bottom'; several joined by ';')"
NAMED = ("top", "bottom")
MAX_FRACTION = 0.5
NEAR = 0.05  # a given point may lie this fraction of the bounding-box diagonal off the surface


@dataclass(frozen=True)
class Opening:
    """One opening asked for: ``at`` is (3,) float64 or 'top' / 'bottom'; ``kind`` 'fraction' or 'radius'."""

    at: tuple[float, float, float] | str
    kind: str
    value: float

    def text(self) -> str:
        at = self.at if isinstance(self.at, str) else ",".join(repr(float(x)) for x in self.at)
        return f"{at}:{self.kind}={float(self.value)!r}"


def _bad(key: str, what: str) -> ParameterError:
    return ParameterError(f"'{key}': {what}; write each opening as {FORM}.")


def _number(s: Any, key: str, what: str) -> float:
    if isinstance(s, (bool, np.bool_)):
        raise _bad(key, f"{what} must be a number, got {s!r}")
    try:
        x = float(s)
    except (TypeError, ValueError):
        raise _bad(key, f"{what} must be a number, got {str(s)[:40]!r}") from None
    if not np.isfinite(x):
        raise _bad(key, f"{what} must be finite, got {str(s)[:40]!r}")
    return x


def _point(at: Any, key: str) -> tuple[float, float, float] | str:
    if isinstance(at, str):
        t = at.strip().lower()
        if t in NAMED:
            return t
        parts = [p for p in t.split(",")]
    elif isinstance(at, (Sequence, np.ndarray)):
        parts = list(at)
    else:
        raise _bad(key, f"the point must be X,Y,Z, 'top' or 'bottom', got {str(at)[:40]!r}")
    if len(parts) != 3:
        raise _bad(key, f"the point {str(at)[:40]!r} needs 3 coordinates, got {len(parts)}")
    x, y, z = (_number(p, key, "each coordinate") for p in parts)
    return (x, y, z)


def _opening(at: Any, kind: Any, value: Any, key: str) -> Opening:
    kind = str(kind).strip().lower()
    if kind not in ("fraction", "radius"):
        raise _bad(key, f"unknown size {kind[:20]!r} (use fraction= or radius=)")
    v = _number(value, key, kind)
    if kind == "fraction" and not 0.0 < v <= MAX_FRACTION:
        raise _bad(key, f"fraction={v:g} must lie in (0, {MAX_FRACTION}]")
    if kind == "radius" and v <= 0.0:
        raise _bad(key, f"radius={v:g} must be positive (mesh units)")
    return Opening(_point(at, key), kind, v)


def parse_openings(value: Any, key: str = "field__open_around") -> tuple[Opening, ...]:
    """The openings in ``value`` (text or a sequence of mappings, see the module docstring).

    Raises :class:`ParameterError` (one line naming the entry and the form) on anything else."""
    if value is None:
        return ()
    if isinstance(value, str):
        out = []
        for entry in (e.strip() for e in value.split(";")):
            if not entry:
                continue
            at, sep, size = entry.rpartition(":")
            kind, eq, num = size.partition("=")
            if not sep or not eq or not at.strip():
                raise _bad(key, f"entry {entry[:50]!r} is not of that form")
            out.append(_opening(at, kind, num, key))
        return tuple(out)
    if isinstance(value, Mapping):
        value = [value]
    if not isinstance(value, (Sequence, np.ndarray)):
        raise _bad(key, f"expected text or a list of openings, got {type(value).__name__}")
    out = []
    for item in value:
        if not isinstance(item, Mapping) or "at" not in item:
            raise _bad(key, f"each opening must be a mapping with 'at' and 'fraction' or 'radius', got "
                            f"{str(item)[:40]!r}")
        sizes = [k for k in ("fraction", "radius") if k in item]
        extra = sorted(set(item) - {"at", "fraction", "radius"})
        if len(sizes) != 1 or extra:
            raise _bad(key, f"opening {str(dict(item))[:50]!r} needs exactly one of 'fraction' or 'radius'"
                            + (f" and no {extra}" if extra else ""))
        out.append(_opening(item["at"], sizes[0], item[sizes[0]], key))
    return tuple(out)


def normalize_openings(value: Any, key: str = "field__open_around") -> str:
    """The canonical text of the openings in ``value`` ('' for none); validates them."""
    return ";".join(o.text() for o in parse_openings(value, key))


def locate_openings(openings: Sequence[Opening], V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """(k, 3) — the surface points the openings are centred on: the closest point of the mesh to each given
    point ('top' / 'bottom': the highest / lowest vertex). Raises :class:`ParameterError` for a point farther
    than 5 % of the bounding-box diagonal from the surface."""
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F, dtype=np.int64)
    if not openings:
        return np.zeros((0, 3))
    diag = float(np.linalg.norm(V.max(axis=0) - V.min(axis=0)))
    out = np.empty((len(openings), 3))
    T = V[F]
    for k, o in enumerate(openings):  # a few points: each against every triangle, vectorised
        if isinstance(o.at, str):
            out[k] = V[int(np.argmax(V[:, 2]) if o.at == "top" else np.argmin(V[:, 2]))]
            continue
        P = np.broadcast_to(np.asarray(o.at, dtype=np.float64), (len(F), 3))
        X = closest_on_triangles(P, T[:, 0], T[:, 1], T[:, 2])
        d2 = np.sum((X - P) ** 2, axis=1)
        j = int(np.argmin(d2))
        dist = float(np.sqrt(d2[j]))
        if dist > NEAR * diag:
            raise ParameterError(f"field__open_around: the point {o.text().split(':')[0]} lies {dist:.4g} from the "
                                 f"surface (its bounding-box diagonal is {diag:.4g}); give a point on or near the "
                                 f"surface (within {NEAR * diag:.3g}), in the mesh's own coordinates.")
        out[k] = X[j]
    return out


def _cell_areas(yc: LatticeMesh) -> tuple[np.ndarray, np.ndarray]:
    """(f,) areas and (f, 3) centroids of the cells of ``Y^c`` (quads as two triangles)."""
    F = np.asarray(yc.F)
    T = np.concatenate([F[:, [0, 1, 2]], F[:, [0, 2, 3]]]) if F.shape[1] == 4 else F
    P = yc.V[T]
    tri = 0.5 * np.linalg.norm(np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]), axis=1)
    area = tri.reshape(-1, len(F)).sum(axis=0) if F.shape[1] == 4 else tri
    return area, yc.V[F].mean(axis=1)


def open_cells(yc: LatticeMesh, openings: Sequence[Opening], centres: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Which ``Y^c`` cells each opening leaves out.

    Returns
    -------
    drop : (f,) bool — the cells left out by any opening
    radii : (k,) float64 — per opening, the largest centroid distance of a cell it leaves out
    fractions : (k,) float64 — per opening, the share of the lattice's area it leaves out
    """
    area, c = _cell_areas(yc)
    total = float(area.sum())
    drop = np.zeros(len(area), dtype=bool)
    radii = np.zeros(len(openings))
    fractions = np.zeros(len(openings))
    for k, (o, centre) in enumerate(zip(openings, centres, strict=True)):
        d = np.linalg.norm(c - centre, axis=1)
        if o.kind == "fraction":
            order = np.argsort(d, kind="stable")
            n = int(np.searchsorted(np.cumsum(area[order]), o.value * total)) + 1
            mine = np.zeros(len(area), dtype=bool)
            mine[order[:n]] = True
        else:
            mine = d <= o.value
            if not mine.any():
                raise ParameterError(f"field__open_around: radius={o.value:.4g} around {o.text().split(':')[0]} "
                                     f"holds no lattice cell (the nearest cell centre is {d.min():.4g} away); "
                                     "raise the radius or give a fraction instead.")
        radii[k] = float(d[mine].max())
        fractions[k] = float(area[mine].sum()) / total
        drop |= mine
    return drop, radii, fractions


def remove_cells(yc: LatticeMesh, drop: np.ndarray) -> LatticeMesh:
    """``Y^c`` without the cells in ``drop`` (f,) bool and without the vertices no cell uses any more."""
    if drop.all():
        raise MeshError("the parts left open (field__open_fraction / field__open_around) leave no lattice cell "
                        "on the surface; make them smaller.")
    Fk = np.asarray(yc.F)[~drop]
    used = np.unique(Fk)
    new = np.full(len(yc.V), -1, dtype=np.int64)
    new[used] = np.arange(len(used))
    return replace(yc, V=yc.V[used], F=new[Fk], face=yc.face[used], bary=yc.bary[used],
                   singular=yc.singular[used])
