"""The ``optimize`` stage: the fabric layout ``Y_open`` whose closing reproduces ``Y_closed``
(Sec. 5.3, Eqs. 2, 3, 5).

Residuals are stacked and solved by Gauss–Newton with Levenberg–Marquardt damping and a sparse analytic
Jacobian: ``E_shape`` (Eq. 2) over rigid edges, ``E_pleat`` (Eq. 3) over pleat-face corners with the
pattern's angles as rest values, the difference wrapped to (−π, π] so angles never jump by 2π, and
``E_seam`` (Eq. 4a, 4b; :mod:`.seam_energy`) for designs tiled across seams (none on disks). The pleat weight decays per
outer iteration (paper: ×0.8, at most 100; the authors' code: ×0.6, at most 70) until E_shape < 1e-4; the
default schedule ``fast`` decays by ×0.5 while the pleat weight exceeds ten times the shape weight (translational
designs on disks), like the paper's while it exceeds the shape weight (where the layout's folds are chosen) and
by ×0.5 once it does not (the folds are settled by then: ``python bench/schedules.py``), by ×0.25 there after a
round that halved E_shape while the closed points do not slide (``QUICK_DECAY``; not for over-braced Tangrams
such as BOX and BRICK, seamless designs or designs with seams). On translational designs on disks whose Tangram
is neither over-braced nor stressed (``stress_density``; ARROW, LEAF, TWISTED_SQUARE …) it decays by ×1/64 above
ten times the shape weight (from 100 to 1.5625, before the first round: ``FREE_START``) and by ×0.5 above the shape
weight (``FREE_DECAY``: the same folds in fewer rounds), and late it takes the factor that a power law fitted to
the last two rounds predicts to end the run a round sooner, where ×0.25 is predicted to just miss the tolerance
(``AIMED_DECAY``): ``python bench/schedules.py --builtins --patterns arrow braid diamond heart leaf leaf_reverse
twisted_square --schedules custom:0.5:100:0.5:0.25:0.25 fast-unaimed fast``.
"""

from __future__ import annotations

import time
import warnings
import weakref
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp
from scipy.linalg.lapack import dpstrf as _pstrf

from ..errors import ParameterError
from ..geometry.barrier import CollapseBarrier, InjectivityBarrier
from ..geometry.lsq import DampedNormal, ReusedFactorSolver
from ..geometry.resolution import closed_edge_span, coarse_mesh_advice, saddle_advice, saddle_at_cell_scale
from ..geometry.threads import serial_blas
from ..geometry.walk import SurfaceWalker
from ..validity import CrossingGuard, Validity, fabric_validity, flat_lines, line_segments
from ..validity import signed_areas as _signed_areas
from .base import Param, Params, ResultDisplay
from .seam_energy import seam_energy_for, seam_vertices, stitch_lines
from .smooth_start import iterate_smooth_start, iterate_with_fallback

# weight of the proximal term of sliding closed points (per round, relative to h²). It trades the speed of the
# sliding against the error of putting the points back on the mesh at the end of a round (measured with BOX on
# the noisy monkey saddle, 300 lines: 1e-3 stalls at E_shape 1.4e-4 with the tangent-plane model itself barely
# improving; 1e-4 converges, 9.3e-5; 1e-5 too, but then the return to the mesh raises E_shape ~10x per round)
PROX = 1e-4
# a run whose closed points slid and that ends its schedule above the tolerance polishes the fabric alone for
# the closed points where they ended: up to FABRIC_POLISH_ROUNDS rounds of FABRIC_POLISH_STEPS damped Gauss–Newton
# steps (the guards and the barrier as in every round), while a round lowers E_shape by FABRIC_POLISH_GAIN or
# more. Sliding rounds take one step for fabric and closed points together and re-project the points after it, so
# the fabric's own part is never solved to a standstill (python bench/slide_stall.py monkey_saddle brick --lines
# 1000 --vertices 6000 --seed 2 --max-outer 200: the end's full Hessian has negative eigenvalues over the fabric,
# none after such a polish)
FABRIC_POLISH_ROUNDS = 3
FABRIC_POLISH_STEPS = 10
FABRIC_POLISH_GAIN = 0.01
# (decay per round while w_p > w_s, at most this many rounds, decay per round once w_p <= w_s)
SCHEDULES = {"fast": (0.8, 100, 0.5), "paper": (0.8, 100, 0.8), "authors": (0.6, 70, 0.6)}
# a schedule's decay per round while w_p > EARLY_ABOVE · w_s (the others: their first decay throughout)
EARLY_ABOVE = 10.0
EARLY_DECAY = {"fast": 0.5}
# a schedule's decay per round once w_p <= w_s while the closed points do not slide and E_shape fell by at least
# QUICK_FALL in the last round (the continuation tracks the pleat weight easily there; the others: ``late``).
# Measured with ``python bench/schedules.py --builtins --schedules fast custom:0.8:100:0.5:0.5`` (the second: 'fast'
# without it), every closing translational pattern on the eleven surfaces at 300 lines: 3,308 against 3,459
# rounds, 108 of 110 converged with each, BOX and BRICK unchanged (no quick decay on over-braced Tangrams),
# E_pleat within 5 % in all but 5 runs (DIAMOND on builtin:hemisphere 21.1 against 19.3; +15–21 % on
# builtin:wavy, where it is 0.001–0.035); ×0.25 after every late round instead raised E_pleat of the
# over-braced, sliding designs up to 4× (README "Optimize on the side-by-side cases")
QUICK_DECAY = {"fast": 0.25}
QUICK_FALL = 0.5
# a schedule's (early decay, decay while w_p > w_s) on translational designs on disks whose Tangram is neither
# over-braced nor stressed (``stress_density`` at most STRESSED_ABOVE: ARROW, BRAID, DIAMOND, HEART, LEAF, LEAF_REVERSE,
# TWISTED_SQUARE): from w_p = 100 the weights 1.5625, 0.78, then the late decay (the weights of the ×0.5 grid from
# 1.5625 on, as before: off that grid E_pleat moves; the 'fast' schedule before FREE_DECAY existed, ``--schedules
# custom:0.8:100:0.5:0.5:0.25`` in that command, takes ARROW 21 rounds on builtin:hemisphere, TWISTED_SQUARE 18). A
# middle decay of ×0.5 (×0.6) on DOUBLE_HEART, not over-braced by the count but stressed, lands it in other folds as on
# BOX (E_pleat ×10.7 (×3.2) at the median, ×286 (×139) at worst), so stressed and over-braced Tangrams keep the
# schedule's decays. Measured with ``python bench/schedules.py --builtins --patterns arrow braid diamond heart leaf
# leaf_reverse twisted_square --schedules custom:0.5:100:0.5:0.25:0.25 fast-unaimed fast`` (the first: this schedule
# before the early ×1/64 and the aim, with an early ×0.25; the second without the aim), the seven patterns on the eleven
# surfaces at 300 lines: 859 rounds instead of 1,089, all 77 converged with each, E_pleat per run the same at the
# median, +0.3 % at worst (DIAMOND). Tried and not kept (the same command): early ×1/128 (to 0.78, 658 rounds: E_pleat
# +27 % on HEART, +22 % on DIAMOND against ×1/64), ×1/256 (to 0.39, 602: +30 to +32 % on BRAID, LEAF, LEAF_REVERSE); an
# early ×0.35 (off the grid) raised LEAF's up to 21 %. ``bench/schedules.py --builtins --patterns box brick double_heart
# --schedules fast`` prints the same rows before and after (31 of 33 converged, 1,568 rounds)
FREE_DECAY = {"fast": (1.0 / 64.0, 0.5)}
# a schedule's (aim, largest cut) late in a run on the Tangrams of FREE_DECAY (:func:`aimed_decay`): after a round that
# fell quickly (QUICK_FALL) with the pleat weight no larger than the shape weight, where the power law E_shape ~
# w_p^alpha fitted to the last two rounds predicts that the quick decay just misses the tolerance and a factor no
# smaller than ``largest cut`` reaches it, the next pleat weight is the one predicted to land E_shape at ``aim`` times
# the tolerance (late, E_shape falls as about w_p^1.5 or faster: ARROW on builtin:saddle at 300 lines in ``python
# bench/optimize_rounds.py --case saddle --lines 300 --history``; the last ×0.25 often lands just above the tolerance,
# and a round more far below it). Measured with the command above (``fast`` against ``fast-unaimed``): 847 rounds
# instead of 859, all 77 converged, E_pleat the same at the median, +2.5 % at worst against the schedule before (HEART;
# +3.2 % against ``fast-unaimed``, ``--schedules fast-unaimed fast``); TWISTED_SQUARE on builtin:hemisphere 6 rounds
# instead of 7, ARROW 9 instead of 10 (the same on the reference hemisphere at 281 and 241 lines: ``python
# bench/optimize_case.py``, 6 and 9 rounds there, 10 and 13 before either change). Aiming at 0.3 of the tolerance
# instead of 0.5 (``fast-aim:0.3:0.0625``, measured before the early ×1/64 and AIM_ALPHA, with the early ×0.25 and
# exponents from 1 on: not what that spec runs today) took the same rounds with E_pleat up to +5.2 % instead of +4.1 %
AIMED_DECAY = {"fast": (0.5, 1.0 / 16.0)}
# schedules whose fresh runs on the Tangrams of FREE_DECAY skip the round at the initial pleat weight and start at
# the weight after its early cut (100 → 1.5625): that round's layout is overwritten by the next one, whose folds
# come out the same (TWISTED_SQUARE on the reference hemisphere: E_pleat 1.2019 either way, 5 rounds instead of 6;
# ARROW 7.5962, 8 instead of 9). Measured with ``python bench/schedules.py --builtins --patterns arrow braid
# diamond heart leaf leaf_reverse twisted_square --schedules fast-withfirst fast`` (the first: 'fast' with the
# round; README "Latest figures")
FREE_START = {"fast": True}  # (only where the weight after the cut still exceeds the shape weight: w_pleat > 64 w_s)
# the smallest fitted exponent the aim trusts: with 1.0 (set here, the command above), 819 rounds instead of 847, but
# TWISTED_SQUARE on the shell +18 % E_pleat (an aimed round ran into the stall before the points slide) and LEAF, HEART
# +4 % on three surfaces
AIM_ALPHA = 1.5
# self-stresses per rigid edge above which a Tangram counts as stressed, among the STRESS_PATCH fabric vertices
# nearest the fabric's centroid (printed per run by ``python bench/schedules.py``, column "braced"; at 300 lines:
# BOX 0.14, BRICK 0.13–0.15, DOUBLE_HEART 0.11, TWISTED_SQUARE 0.056, the others 0). The figure is a patch's, not
# the Tangram's: the patch's boundary cuts cells, so TWISTED_SQUARE's moves with the patch's size and the layout
# and may fall on either side of the threshold (on layouts smaller than the patch, all of it is taken); both
# schedules were measured fine for it (E_pleat within 2 %). A user's pattern near the threshold may take either
STRESSED_ABOVE = 0.08
STRESS_PATCH = 60


def schedule_of(params: Params) -> tuple[float, int, float]:
    """``(decay, max_outer, late_decay)`` of the optimize parameters: the named schedule's, or for 'custom'
    the parameters ``decay`` and ``late_decay`` (0: ``decay``); ``max_outer`` is the parameter's, or where it
    is 0 the named schedule's own cap (100 for 'custom')."""
    if params.schedule in SCHEDULES:
        decay, cap, late = SCHEDULES[params.schedule]
        return decay, int(params.max_outer) or cap, late
    return float(params.decay), int(params.max_outer) or 100, float(params.late_decay or params.decay)


def quick_decay_of(params: Params) -> float | None:
    """The pleat weight's factor per round late in a run that falls quickly: the named schedule's
    (``QUICK_DECAY``; None for 'paper' and 'authors': the late decay throughout), or for 'custom' the parameter
    ``quick_decay`` (0: none)."""
    if params.schedule in SCHEDULES:
        return QUICK_DECAY.get(params.schedule)
    return float(params.quick_decay) or None


def early_decay_of(params: Params) -> float:
    """The pleat weight's factor per round while it exceeds ``EARLY_ABOVE`` times the shape weight: the named
    schedule's (``EARLY_DECAY``, else its ``decay``), or for 'custom' the parameter ``early_decay`` (0:
    ``decay``)."""
    if params.schedule in SCHEDULES:
        return EARLY_DECAY.get(params.schedule, SCHEDULES[params.schedule][0])
    return float(params.early_decay or params.decay)


def free_decay_of(params: Params) -> tuple[float, float] | None:
    """The named schedule's ``(early decay, decay while w_p > w_s)`` for Tangrams that are neither over-braced
    nor stressed (``FREE_DECAY``; None for 'paper', 'authors' and 'custom': their decays throughout)."""
    return FREE_DECAY.get(params.schedule)


def aimed_decay_of(params: Params) -> tuple[float, float] | None:
    """The named schedule's ``(aim, largest cut)`` of the late pleat weight on the Tangrams of ``FREE_DECAY``
    (``AIMED_DECAY``; None for 'paper', 'authors' and 'custom': their decays throughout)."""
    return AIMED_DECAY.get(params.schedule)


def aimed_decay(E: list[float], W: list[float], tol: float, d: float, aim: tuple[float, float]) -> float:
    """The pleat weight's factor after the last round, aimed at the tolerance: ``E`` and ``W`` are the last
    rounds' E_shape and pleat weights (oldest first), ``d`` the factor the schedule would take (the quick
    decay's), ``aim`` ``(fraction, largest cut)`` (:data:`AIMED_DECAY`).

    The exponent ``alpha`` of E_shape ~ w_p^alpha through the last two rounds predicts E_shape after the next
    round for any factor. When ``d`` is predicted to miss the tolerance and a factor no smaller than ``largest
    cut`` to reach it, the factor taken is the one predicted to land at ``fraction · tol`` (``largest cut`` if
    that one is smaller): the run ends a round earlier instead of just missing. ``d`` otherwise, and when the
    fit says nothing (fewer than two rounds, the weight or E_shape not falling, ``alpha`` below
    :data:`AIM_ALPHA`) or the last round was itself aimed (a factor below ``d``) and missed the tolerance: the
    prediction failed there, so the run goes on as the schedule would."""
    fraction, cut = aim
    if len(E) < 2 or len(W) < 2 or not 0.0 < W[-1] < W[-2] or not 0.0 < E[-1] < E[-2]:
        return d
    if len(W) >= 3 and W[-1] < (1.0 - 1e-9) * d * W[-2] and E[-1] >= tol:
        return d
    alpha = float(np.log(E[-1] / E[-2]) / np.log(W[-1] / W[-2]))
    if not np.isfinite(alpha) or alpha < AIM_ALPHA or E[-1] * d ** alpha < tol:
        return d
    f = max(float((fraction * tol / E[-1]) ** (1.0 / alpha)), cut)
    return f if f < d and E[-1] * f ** alpha < tol else d


def stress_density(X: np.ndarray, edges: np.ndarray, m: int = STRESS_PATCH) -> float:
    """Self-stresses per rigid edge of the framework ``edges`` on the ``m`` vertices of the 2-D layout ``X``
    nearest its centroid (the edges with both ends among them): the edges minus the rank of their rigidity
    matrix, over the edges (0 without edges). A translational pattern repeats its cell, so a central patch
    stands for the whole Tangram at a cost independent of its size, approximately (the patch cuts cells: see
    :data:`STRESSED_ABOVE`)."""
    X = np.asarray(X, dtype=np.float64)
    edges = np.asarray(edges).reshape(-1, 2)
    if not len(X):
        return 0.0
    m = min(m, len(X))
    near = np.argsort(((X - X.mean(axis=0)) ** 2).sum(axis=1), kind="stable")[:m]
    idx = np.full(len(X), -1)
    idx[near] = np.arange(m)
    local = idx[edges]
    local = local[(local >= 0).all(axis=1)]
    if not len(local):
        return 0.0
    d = X[near[local[:, 0]]] - X[near[local[:, 1]]]
    d /= np.maximum(np.linalg.norm(d, axis=1), 1e-300)[:, None]
    rows = np.arange(len(local))
    R = np.zeros((len(local), 2 * m))
    R[rows, 2 * local[:, 0]], R[rows, 2 * local[:, 0] + 1] = d[:, 0], d[:, 1]
    R[rows, 2 * local[:, 1]], R[rows, 2 * local[:, 1] + 1] = -d[:, 0], -d[:, 1]
    # the rank from a pivoted Cholesky factorisation of the smaller Gram matrix (LAPACK ``pstrf``) rather than
    # an SVD of R: cheaper, and the same rank as the SVD's on every library pattern (a test compares them on
    # every pattern that opens on three meshes)
    return float(len(local) - gram_rank(R)) / len(local)


# pivots of the Gram matrix below this fraction of its largest diagonal entry count as zero in
# :func:`gram_rank` (singular values below 1e-5 of the largest row norm)
STRESS_RANK_TOL = 1e-10


def gram_rank(R: np.ndarray, tol: float = STRESS_RANK_TOL) -> int:
    """The rank of the dense matrix ``R`` (r, c): the number of pivots of a pivoted Cholesky factorisation of
    its smaller Gram matrix (``R Rᵀ`` or ``Rᵀ R``) above ``tol`` times its largest diagonal entry. For
    matrices whose nonzero singular values are well separated from zero (rigidity matrices of unit edge
    directions) it equals ``np.linalg.matrix_rank(R)`` at a fraction of the cost of the SVD."""
    R = np.asarray(R, dtype=np.float64)
    if R.size == 0:
        return 0
    G = R @ R.T if R.shape[0] <= R.shape[1] else R.T @ R
    top = float(np.max(np.diag(G)))
    if not top > 0.0:
        return 0
    return int(_pstrf(G, tol=tol * top)[2])

PARAMS = (
    Param("schedule", "fast", "Pleat-weight schedule: 'fast' (×0.5 while the pleat weight exceeds 10 × w_shape, "
          "on disks without seams, ×0.8 while it exceeds w_shape, then ×0.5, or ×0.25 after a round that halved "
          "E_shape with the closed points not sliding, except on over-braced Tangrams and seamless designs; "
          "on disks without seams, Tangrams neither over-braced nor stressed (ARROW, LEAF, TWISTED_SQUARE …) "
          "take ×1/64 and ×0.5 instead of the first two, the ×1/64 before their first round (the round at the "
          "initial weight would be overwritten by the next), the same folds in fewer rounds, and aim the last decay "
          "at the tolerance where ×0.25 is predicted to just miss it: python bench/schedules.py --builtins "
          "--patterns arrow braid diamond heart leaf leaf_reverse twisted_square --schedules "
          "custom:0.5:100:0.5:0.25:0.25 fast-unaimed fast; "
          "≤100 rounds), 'paper' (×0.8, ≤100), "
          "'authors' (×0.6, ≤70) or 'custom' (decay, early_decay, late_decay, max_outer below).", "choice",
          choices=("fast", "paper", "authors", "custom")),
    Param("w_shape", 1.0, "Weight w_s of E_shape (Eq. 5).", "float", 1e-6, 1e6),
    Param("w_pleat", 100.0, "Initial weight w_p of E_pleat (Eq. 5; the 'fast' schedule starts free Tangrams at "
          "w_pleat/64 when that exceeds w_shape: the round at w_pleat would be overwritten by the next).", "float",
          0.0, 1e6),
    Param("w_line", 0.0, "Weight keeping the stitching segments at a line point that no rigid edge reaches at "
          "their start length (not in the paper). 0: such points follow their line rigidly instead, which "
          "never competes with E_shape.", "float", 0.0, 1e3),
    Param("decay", 0.8, "Pleat-weight factor per outer iteration (schedule 'custom').", "float", 0.0, 1.0),
    Param("early_decay", 0.0, "Pleat-weight factor per outer iteration while the pleat weight exceeds 10 × "
          "w_shape (schedule 'custom'; 0: decay).", "float", 0.0, 1.0),
    Param("late_decay", 0.0, "Pleat-weight factor per outer iteration once the pleat weight is no larger than "
          "w_shape (schedule 'custom'; 0: decay).", "float", 0.0, 1.0),
    Param("quick_decay", 0.0, "Pleat-weight factor per outer iteration once the pleat weight is no larger than "
          "w_shape, after a round that halved E_shape with the closed points not sliding (schedule 'custom'; "
          "0: late_decay).", "float", 0.0, 1.0),
    Param("max_outer", 0, "Maximum outer iterations (0: the schedule's own, 100 or for 'authors' 70; while "
          "closed points slide, up to as many again as long as E_shape still falls by 10 % over 10 rounds, and "
          f"then, above the tolerance, up to {FABRIC_POLISH_ROUNDS} rounds that solve the fabric alone for the "
          "closed points where they ended).", "int", 0, 10000),
    Param("tolerance", 1e-4, "Stop when E_shape falls below this.", "float", 1e-14, 1.0),
    Param("slide", "auto", "Let the closed points slide on the surface while optimizing (not in the paper): their "
          "tangent-plane motions become unknowns, re-projected onto the mesh every round, so that Tangrams with "
          "more rigid edges than free motions (BOX, BRICK) reach the tolerance on rough or strongly curved meshes. "
          "'auto': only once E_shape stalls after the pleat weight has decayed; 'always'; 'never' (the paper).",
          "choice", choices=("auto", "always", "never")),
    Param("w_anchor", 0.1, "Weight keeping sliding closed points near the pulled-back remesh (relative to the "
          "mean edge length); decays like the pleat weight.", "float", 0.0, 1e6),
    Param("w_barrier", 1.0, "Initial weight of the injectivity barrier that keeps fabric vertices away from the "
          "stitching lines and underlay edges they are not on (not in the paper; decays like the pleat weight). "
          "Steps that make lines cross are rejected whatever the weight; the barrier steers the layout around "
          "such steps. 0: rejection only.", "float", 0.0, 1e6),
    Param("barrier_reach", 0.1, "Distance, in mean target edge lengths, below which the barrier acts.", "float",
          1e-4, 1.0),
    Param("smooth_start", 0, "Continuation for rough meshes (not in the paper): this many Taubin smoothing "
          "passes make a smooth copy of the mesh (the same triangulation) to optimise on first; then the closed "
          "points go back to the mesh itself and slide on it until the end. 0: off.", "int", 0, 200),
    Param("fallback", "auto", "When a run ends not converged on a mesh whose facets are rough at the pattern's "
          "scale (not in the paper): 'auto' runs it again with the smooth start (10 passes) and keeps the better "
          "of the two (closed points on the given mesh either way); 'off'.", "choice", choices=("auto", "off")),
    Param("max_inner", 1, "Gauss–Newton steps per outer iteration (1 reaches the same energies as 8 at a "
          "quarter of the time: python bench/optimize_inner.py).", "int", 1, 200),
)


@dataclass(frozen=True)
class OptimizeSnapshot:
    """One outer iteration of the optimization (immutable; ``Y`` is read-only)."""

    iteration: int
    E_shape: float
    E_pleat: float
    w_pleat: float
    Y: np.ndarray
    elapsed_s: float
    Y_closed: np.ndarray | None = None


@dataclass(frozen=True, eq=False, repr=False)
class OptimizeResult(ResultDisplay):
    """The optimized fabric layout and its history.

    Attributes
    ----------
    Y_open : (n, 2) float64 — fabric positions of the underlay vertices (target-mesh units)
    history : tuple of OptimizeSnapshot (``Y`` kept for the last one only)
    converged : bool — E_shape reached the tolerance and the fabric is valid (no overlap, crossing or flip)
    validity : Validity — overlap area, stitching-line crossings and flips of ``Y_open`` (smocknb.validity)
    Y_closed : (L, 3) float64 — the closed points the fabric realises (on the surface; they differ from the
        cut's pulled-back ones when ``slide`` is on)
    """

    Y_open: np.ndarray
    history: tuple[OptimizeSnapshot, ...]
    E_shape: float
    E_pleat: float
    converged: bool
    flipped: int
    elapsed_s: float
    params: Params
    stopped: bool = False
    Y_closed: np.ndarray | None = None
    validity: Validity | None = None
    advice: str = ""  # why a run that missed the tolerance did and what to do, when measured ('' otherwise)

    @property
    def reached_tolerance(self) -> bool:
        return self.E_shape < self.params.tolerance
    @property
    def iterations(self) -> int:
        return len(self.history)

    def rows(self) -> list[tuple[str, str]]:
        return [("E_shape", f"{self.E_shape:.3g}"), ("E_pleat", f"{self.E_pleat:.3g}"),
                ("converged", str(self.converged)), ("outer iterations", str(self.iterations)),
                ("flipped underlay triangles", str(self.flipped))] + (
            [("overlap area (fraction)", f"{self.validity.overlap_fraction:.3g}"),
             ("stitching-line crossings", str(self.validity.stitch_crossings + self.validity.stitch_edge_crossings))]
            if self.validity is not None else [])


class TangramEnergy:
    """Stacked residuals of Eq. (5) and their sparse Jacobian over ``Y`` (n, 2).

    With ``closed_edges`` (the stitching lines at the ends of each rigid edge) the closed points ``Z``
    (L, 3) are unknowns too: each moves in its tangent plane, ``Z = Z_c + B t`` with ``B`` (L, 3, 2), and the
    targets of Eq. (2) are the chords ``|z_b − z_a|`` of the current closed points. An anchor term
    ``w_a |Z − Z_pull|² / h²`` (``h``: mean target length) keeps them near the pulled-back remesh. The unknown
    vector is ``[Y.ravel(), t.ravel()]`` (2n + 2L).
    """

    def __init__(self, n: int, edges: np.ndarray, targets: np.ndarray, corners: np.ndarray, rest: np.ndarray,
                 Y0: np.ndarray, line_edges: np.ndarray | None = None, w_line: float = 0.0,
                 closed_edges: np.ndarray | None = None, n_closed: int = 0) -> None:
        self.n = n
        self.n_shape = len(edges)
        if line_edges is not None and len(line_edges) and w_line > 0:
            # stitching segments keep their start length, weakly: a vertex whose line has no rigid edge
            # at it would otherwise float (the closed shape does not depend on it)
            l0 = np.linalg.norm(Y0[line_edges[:, 1]] - Y0[line_edges[:, 0]], axis=1)
            edges = np.concatenate([edges, line_edges])
            targets = np.concatenate([targets, l0])
            self.wrow = np.concatenate([np.ones(self.n_shape), np.full(len(line_edges), np.sqrt(w_line))])
        else:
            self.wrow = np.ones(len(edges))
        # contiguous index arrays: the residuals gather the layout's coordinates by them every evaluation
        self.i, self.j = np.ascontiguousarray(edges[:, 0]), np.ascontiguousarray(edges[:, 1])
        self.t = np.array(targets, dtype=np.float64)
        self.h = float(np.mean(targets[: self.n_shape])) if self.n_shape else 1.0
        self.c = corners
        self._c = tuple(np.ascontiguousarray(corners[:, k]) for k in range(3)) if len(corners) else ()
        self.rest = rest
        self.ne, self.na = len(edges), len(corners)
        self.sliding = closed_edges is not None and n_closed > 0
        self.L = n_closed if self.sliding else 0
        # fixed sparsity: rows of the shape and pleat terms
        e = np.arange(self.ne)
        a = np.arange(self.na) + self.ne
        rows = [np.repeat(e, 4), np.repeat(a, 6)]
        ci, cj, ck = (corners[:, k] if len(corners) else np.zeros(0, dtype=np.int64) for k in range(3))
        cols = [
            np.stack([2 * self.i, 2 * self.i + 1, 2 * self.j, 2 * self.j + 1], axis=1).ravel(),
            np.stack([2 * ci, 2 * ci + 1, 2 * ck, 2 * ck + 1, 2 * cj, 2 * cj + 1], axis=1).ravel(),
        ]
        self.m = self.ne + self.na
        if self.sliding:
            assert closed_edges is not None
            self.la, self.lb = closed_edges[:, 0], closed_edges[:, 1]
            o = 2 * n
            rows.append(np.repeat(np.arange(self.n_shape), 4))
            cols.append(np.stack([o + 2 * self.la, o + 2 * self.la + 1, o + 2 * self.lb, o + 2 * self.lb + 1],
                                 axis=1).ravel())
            # anchor rows: 3 per closed point, each over its 2 tangent unknowns
            rows.append(self.m + np.repeat(np.arange(3 * self.L), 2))
            cols.append(o + 2 * np.repeat(np.arange(self.L), 6) + np.tile([0, 1], 3 * self.L))
            self.m += 3 * self.L
        self.rows = np.concatenate(rows)
        self.cols = np.concatenate(cols)
        self.n_unknowns = 2 * n + 2 * self.L

    def shape_residual(self, Y: np.ndarray, Z: np.ndarray | None = None) -> np.ndarray:
        """(r,) — relative edge errors of Eq. (2) (targets from ``Z`` when the closed points slide)."""
        m = self.n_shape
        d = Y[self.j[:m]] - Y[self.i[:m]]
        t = self.t[:m] if Z is None or not self.sliding else np.linalg.norm(Z[self.lb] - Z[self.la], axis=1)
        return np.linalg.norm(d, axis=1) / t - 1

    def energies(self, Y: np.ndarray, Z: np.ndarray | None = None) -> tuple[float, float]:
        rs = self.shape_residual(Y, Z)
        dp = self._angle_residual(Y)
        return float(rs @ rs), float(dp @ dp / (2 * np.pi))

    def _angle_residual(self, Y: np.ndarray, a: np.ndarray | None = None, b: np.ndarray | None = None
                        ) -> np.ndarray:
        """(na,) pleat-angle errors, wrapped to (−π, π] (``a``, ``b``: the corners' two edge vectors, when the
        caller has them)."""
        if self.na == 0:
            return np.zeros(0)
        if a is None or b is None:
            a = Y[self.c[:, 0]] - Y[self.c[:, 1]]
            b = Y[self.c[:, 2]] - Y[self.c[:, 1]]
        phi = np.arctan2(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0], np.sum(a * b, axis=1))
        return np.mod(phi - self.rest + np.pi, 2 * np.pi) - np.pi

    def residuals(self, Y: np.ndarray, ws: float, wp: float, Z: np.ndarray | None = None,
                  B: np.ndarray | None = None, wa: float = 0.0, Z_anchor: np.ndarray | None = None
                  ) -> tuple[np.ndarray, sp.coo_matrix]:
        """Residuals and Jacobian at ``Y`` (and, when sliding, at closed points ``Z`` with tangent bases
        ``B`` (L, 3, 2), anchor weight ``wa`` towards ``Z_anchor``); the Jacobian is over the unknowns."""
        r, v = self.values(Y, ws, wp, Z, B, wa, Z_anchor)
        return r, sp.coo_matrix((v, (self.rows, self.cols)), shape=(self.m, self.n_unknowns))

    def values(self, Y: np.ndarray, ws: float, wp: float, Z: np.ndarray | None = None,
               B: np.ndarray | None = None, wa: float = 0.0, Z_anchor: np.ndarray | None = None
               ) -> tuple[np.ndarray, np.ndarray]:
        """Residuals (m,) and the Jacobian's entries (k,) at the fixed positions ``(self.rows, self.cols)``:
        what :meth:`residuals` returns without building a sparse matrix (the optimize loop needs only these)."""
        ne, na = self.ne, self.na
        out = np.empty(len(self.rows))
        # the coordinates gathered from contiguous columns (the same values: ``Y[idx, 0]`` on the (n, 2) array
        # costs several times a gather from a column, which numpy does at its fast path)
        Yx, Yy = np.ascontiguousarray(Y[:, 0]), np.ascontiguousarray(Y[:, 1])
        dx, dy = Yx[self.j] - Yx[self.i], Yy[self.j] - Yy[self.i]
        L = np.sqrt(dx * dx + dy * dy)
        sws = np.sqrt(ws) * self.wrow
        t = self.t.copy()
        slide = self.sliding and Z is not None
        if slide:
            assert Z is not None
            w = Z[self.lb] - Z[self.la]
            t[: self.n_shape] = np.linalg.norm(w, axis=1)
        r_s = sws * (L / t - 1)
        f = sws / (t * np.maximum(L, 1e-300))  # ∂(sws L / t)/∂d = f d
        S = out[: 4 * ne].reshape(ne, 4)
        S[:, 2], S[:, 3] = f * dx, f * dy
        S[:, 0], S[:, 1] = -S[:, 2], -S[:, 3]
        r_p = np.zeros(0)
        if na:
            swp = np.sqrt(wp / (2 * np.pi))
            c0, c1, c2 = self._c
            ax, ay = Yx[c0] - Yx[c1], Yy[c0] - Yy[c1]
            bx, by = Yx[c2] - Yx[c1], Yy[c2] - Yy[c1]
            phi = np.arctan2(ax * by - ay * bx, ax * bx + ay * by)
            r_p = swp * (np.mod(phi - self.rest + np.pi, 2 * np.pi) - np.pi)
            fa, fb = swp / (ax * ax + ay * ay), swp / (bx * bx + by * by)
            P = out[4 * ne: 4 * ne + 6 * na].reshape(na, 6)
            P[:, 0], P[:, 1] = fa * ay, -fa * ax
            P[:, 2], P[:, 3] = -fb * by, fb * bx
            P[:, 4], P[:, 5] = -(P[:, 0] + P[:, 2]), -(P[:, 1] + P[:, 3])
        parts = [r_s, r_p]
        if self.sliding:
            o, m = 4 * ne + 6 * na, self.n_shape
            if slide:
                assert B is not None and Z_anchor is not None and Z is not None
                tm = t[:m]
                # d(L/T)/dz_b = −L/T³ (z_b − z_a); through z = z_c + B t
                g = (-(sws[:m] * L[:m] / tm ** 3))[:, None] * w
                G = out[o: o + 4 * m].reshape(m, 4)
                G[:, 2:] = np.einsum("ek,ekq->eq", g, B[self.lb])
                G[:, :2] = -np.einsum("ek,ekq->eq", g, B[self.la])
                swa = np.sqrt(wa) / self.h
                parts.append((swa * (Z - Z_anchor)).ravel())
                out[o + 4 * m:] = (swa * B).ravel()
            else:
                out[o:] = 0.0
                parts.append(np.zeros(3 * self.L))
        return np.concatenate(parts), out


def iterate_optimize(inputs: dict[str, Any], params: Params) -> Iterator[OptimizeSnapshot]:
    """Run the optimization, yielding an immutable snapshot after every outer iteration.

    ``inputs["resume"]``, a stopped :class:`OptimizeResult` of the same inputs, warm-starts the run: it goes
    on from that result's last fabric at its next outer iteration (weights decayed as far as it had got).
    A run whose closed points slid and that ends its schedule above the tolerance (or a resumed one past its
    schedule) polishes the fabric alone for the closed points where they ended (:data:`FABRIC_POLISH_ROUNDS`);
    ``inputs["polish"] = False`` leaves that out (the smooth start's first phase, whose points go on sliding)."""
    op = inputs["open"]
    cut = inputs["cut"]
    # a fresh run of a sliding design on a disk mesh may be continued from a smoothed copy of the mesh
    fresh_on_mesh = inputs.get("resume") is None and getattr(cut, "mesh", None) is not None \
        and not len(cut.seams) and params.slide != "never"
    if fresh_on_mesh and params.smooth_start:
        yield from iterate_smooth_start(inputs, params, PARAMS, iterate_optimize, result_from_snapshots)
        return
    if fresh_on_mesh and params.fallback == "auto" and not getattr(cut, "seamless", False):
        yield from iterate_with_fallback(inputs, params, PARAMS, iterate_optimize, result_from_snapshots)
        return
    if len(cut.seams) and getattr(cut, "seam_data", None) is None:
        raise ParameterError(f"this design has {len(cut.seams)} seams without seam chains, which optimize "
                             "cannot handle; translational patterns on disks, cylinders and tori can.")
    decay, max_outer, late = schedule_of(params)
    # the early decay was measured on translational designs on disks (bench/schedules.py); seamless designs and
    # designs with seams keep the schedule's decay there
    early = decay if getattr(cut, "seamless", False) or len(cut.seams) else early_decay_of(params)
    # nor on over-braced Tangrams (more rigid edges than free motions: BOX, BRICK), whose late rounds settle the
    # self-stresses the closed points slide out of (quicker there, the two BRICK runs that miss the tolerance in
    # bench/realistic.py end higher: 3.9e-4 against 2.5e-4 on mixed)
    braced = len(op.rigid_edges) > 2 * len(op.X_open) - 3
    quick = None if getattr(cut, "seamless", False) or len(cut.seams) or braced else quick_decay_of(params)
    # and a faster start on the Tangrams that are neither over-braced nor stressed (FREE_DECAY): their folds
    # come out the same
    faster = None if getattr(cut, "seamless", False) or len(cut.seams) or braced else free_decay_of(params)
    aim = None
    free_tangram = False  # a Tangram of FREE_DECAY (FREE_START)
    if faster is not None and stress_density(op.X_open, op.rigid_edges) <= STRESSED_ABOVE:
        early, decay = faster
        aim = aimed_decay_of(params)
        free_tangram = True
    Y = np.array(op.X_open, dtype=np.float64)
    n = len(Y)
    pt = cut.tangram
    lines = stitch_lines(cut)  # with the parts of lines across a seam
    flat = flat_lines(lines)  # one pass over the lines' points for the segments and the placer
    lsegs, lids = line_segments(lines, flat)
    segs = lsegs if pt.n_lines else None
    floating = np.bincount(op.rigid_edges.ravel(), minlength=n) == 0
    if segs is not None:
        # only segments at a vertex that no rigid edge reaches: elsewhere the term would compete with E_shape
        segs = segs[floating[segs].any(axis=1)]
    mesh = getattr(cut, "mesh", None)
    can_slide = params.slide != "never" and mesh is not None
    Z0 = np.array(cut.Y_closed, dtype=np.float64)
    en = TangramEnergy(n, op.rigid_edges, op.targets, op.pleat_angles, op.pleat_rest, Y, segs, params.w_line,
                       closed_edges=pt.vertex_line[op.rigid_edges] if can_slide else None, n_closed=len(Z0))
    state = _SlideState(mesh, Z0) if can_slide and params.slide == "always" else None
    history: list[float] = []
    seed: list[float] = []  # a resumed run's last E_shape before this run's own (the quick decay's test)
    # the rounds' E_shape and pleat weights for the aimed late decay (a resumed run's last three first)
    aim_E: list[float] = []
    aim_W: list[float] = []
    guard = TangleGuard(Y, pt.underlay_triangles)
    # E_seam places seam points
    placer = FloatingPlacer(op.X_open, lines, floating & ~seam_vertices(cut, n), flat)
    crossings = CrossingGuard(placer(Y), lines, pt.rigid_edges, _routing_pleats(cut), (lsegs, lids))
    barrier = InjectivityBarrier(Y, np.concatenate([lsegs, op.rigid_edges]),
                                 np.concatenate([lids, np.full(len(op.rigid_edges), -1)]), pt.vertex_line,
                                 pt.underlay_triangles, params.barrier_reach * en.h)
    collapse = CollapseBarrier(Y, pt.underlay_triangles)
    wb = params.w_barrier
    ws, wp = params.w_shape, params.w_pleat
    wa = params.w_anchor
    k0, elapsed0 = 0, 0.0
    # a resumed run's closed points where its points slid to, and its last E_shape (for the polish)
    resumed_Z: np.ndarray | None = None
    resumed_E = np.inf
    resume = inputs.get("resume")
    if resume is not None and resume.history and resume.Y_open.shape == Y.shape:
        last = resume.history[-1]
        Y = np.array(resume.Y_open, dtype=np.float64)
        k0, elapsed0 = last.iteration + 1, float(resume.elapsed_s)
        # the quick late decay as the run would have made it (points that slid end at another Y_closed; with
        # slide 'always' they slide from the first round), after this round and the next: the stopped run's
        # last E_shape is the one the first resumed round is compared with (the stall and still-falling tests
        # count the resumed rounds only, as the smooth start's second phase on another mesh needs)
        seed = [s.E_shape for s in resume.history[-2:]]
        slid = params.slide == "always" or (last.Y_closed is not None
                                             and not np.array_equal(last.Y_closed, cut.Y_closed))
        aim_E, aim_W = [s.E_shape for s in resume.history[-3:]], [s.w_pleat for s in resume.history[-3:]]
        if slid and last.Y_closed is not None:
            resumed_Z, resumed_E = last.Y_closed, float(last.E_shape)
        wp = last.w_pleat * _next_decay(last.w_pleat, params.w_shape, decay, late, early,
                                        quick if not slid and _falls_quickly(seed) else None,
                                        aim, aim_E, aim_W, params.tolerance)
        seed = seed[-1:]
        if params.w_pleat > 0:  # the anchor and barrier weights decay as the pleat weight did (whatever schedule)
            f = wp / params.w_pleat
        else:  # no pleat weight: never late enough for the quick decay
            f, w = 1.0, params.w_pleat
            for _ in range(k0):
                d = round_decay(w, params.w_shape, decay, late, early)
                f, w = f * d, w * d
        wa = wa * f
        wb = max(wb * f, params.w_barrier * 1e-2)
    elif (free_tangram and FREE_START.get(params.schedule) and params.w_pleat > EARLY_ABOVE * params.w_shape
          and params.w_pleat * round_decay(wp, ws, decay, late, early) > params.w_shape):
        # a fresh run of a free Tangram starts after the early cut (FREE_START): the weights as that round's end
        # would have left them, when they are still above the shape weight (below it, the quick late decay of
        # the first late round compares it with the skipped round: without it that round would decay slower)
        d = round_decay(wp, ws, decay, late, early)
        wp, wa = wp * d, wa * d
        wb = max(wb * d, params.w_barrier * 1e-2)
    t0 = time.perf_counter() - elapsed0
    lam = 1e-6
    # a seamless design fixes the rigid motion of every fabric piece
    fixed_free = cut.gauge_free_columns(Y) if hasattr(cut, "gauge_free_columns") else gauge_free_columns(Y)
    slide_free = np.concatenate([fixed_free, 2 * n + np.arange(2 * len(Z0))]) if can_slide else fixed_free
    # the damped normal equations over the free unknowns: the fixed-pattern block analysed once per free set
    # (the sliding one only once points slide: most runs never need it, and its analysis costs as much)
    normals: dict[bool, DampedNormal] = {}
    # the fabric points order the factorization (method "nd"); a closed point's sliding unknowns (columns
    # 2n + 2k, 2n + 2k + 1) sit at the centroid of its line's fabric vertices, so that they take part in the
    # dissection instead of being numbered last, where they would fill the factor
    order_points = Y
    if can_slide:
        vl = np.asarray(pt.vertex_line)[:n]
        on = (vl >= 0) & (vl < len(Z0))
        cnt = np.bincount(vl[on], minlength=len(Z0)).astype(np.float64)
        cen = np.stack([np.bincount(vl[on], Y[on, k], minlength=len(Z0)) for k in range(2)], axis=1)
        cen = np.where(cnt[:, None] > 0, cen / np.maximum(cnt, 1.0)[:, None], Y.mean(axis=0))
        order_points = np.concatenate([Y, cen])
    solver = ReusedFactorSolver(points=order_points)
    # E_seam (Eq. 4a, 4b; 4c too with rotations: the seamless cut's own term); None without seams
    seam_term = cut.seam_energy(en.n_unknowns, op) if hasattr(cut, "seam_energy") else \
        seam_energy_for(cut, en.n_unknowns, op)

    def evaluate(Yk: np.ndarray, st: _SlideState | None, areas: np.ndarray | None = None) -> _Evaluation:
        # the barrier's rows change from step to step: kept apart from the fixed-pattern block, as triplets
        # (``areas``: the underlay triangles' signed areas at ``Yk``, which the flip test has measured)
        rb, bi, bj, bv = barrier.triplets(Yk)
        rc, ci, cj, cv = collapse.triplets(Yk, areas)
        sw = np.sqrt(wb)
        parts_r, parts_i, parts_j, parts_v = [sw * rb, rc], [bi, ci + len(rb)], [bj, cj], [sw * bv, cv]
        if st is None:
            r, v = en.values(Yk, ws, wp)
        else:
            # anchor to the pull-back (weight wa, decaying) plus a proximal term to the points at the start of
            # this round (weight PROX): one quadratic, so one residual block
            r, v = en.values(Yk, ws, wp, st.Z, st.B, wa + PROX, Z_target)
        if seam_term is not None:
            rs, Js = seam_term.residuals(Yk)
            Cs = Js if isinstance(Js, sp.coo_matrix) else sp.coo_matrix(Js)
            parts_r.append(rs)
            parts_i.append(Cs.row.astype(np.int64) + len(rb) + len(rc))
            parts_j.append(Cs.col.astype(np.int64))
            parts_v.append(Cs.data)
        return _Evaluation(Yk, r, v, np.concatenate(parts_r), np.concatenate(parts_i), np.concatenate(parts_j),
                           np.concatenate(parts_v), wp, wb, len(rb), len(bv), seam_term is None)

    # the last evaluation at the current layout, with the pleat and barrier weights it was made with: the next
    # round starts from it rescaled (only those weights change between rounds) instead of evaluating again
    evaluated: _Evaluation | None = None
    pleat_entries = slice(4 * en.ne, 4 * en.ne + 6 * en.na)  # the pleat rows' entries in ``en.values``
    Z_target = Z0
    # whether the current layout is one the guards accepted (a step of this run) with no stitching-line crossing:
    # the final check then measures its overlap alone (``_GUARDED``)
    guarded = False
    placed: tuple[np.ndarray, np.ndarray] | None = None
    # rounds of the fabric's polish (FABRIC_POLISH_ROUNDS) done, the closed points it holds fixed and the E_shape
    # it started from
    polished = 0
    Z_fixed = Z0
    polish_from = np.inf
    k = k0 - 1
    while True:
        k += 1
        if polished or (k >= max_outer and not _still_falling(history, state is not None, k, max_outer)):
            if polished:
                prev = history[-2] if len(history) > 1 else polish_from
                if polished >= FABRIC_POLISH_ROUNDS or history[-1] > (1 - FABRIC_POLISH_GAIN) * prev:
                    return
            else:
                # the schedule is over: where the closed points slid to and the last E_shape (of a run resumed past
                # its schedule, those of the run it goes on from; the smooth start's second phase, resumed from
                # points on the smoothed copy, always has rounds of its own: its max_outer lies beyond them)
                Z_end, E_end = ((state.Z if state is not None else None), history[-1]) if history else \
                    (resumed_Z, resumed_E)
                if Z_end is None or not E_end >= params.tolerance or not inputs.get("polish", True):
                    return
                # they slid and E_shape missed the tolerance: the fabric alone, for the closed points where they
                # are (on the mesh)
                polish_from = E_end
                Z_fixed = np.array(Z_end, dtype=np.float64)
                en.t[: en.n_shape] = np.linalg.norm(Z_fixed[en.lb] - Z_fixed[en.la], axis=1)
                state, evaluated = None, None
            polished += 1
        if state is not None:
            Z_target = (wa * Z0 + PROX * state.Z) / (wa + PROX)
        if state is None and can_slide and not polished and _stalled(history, wp, ws, params.tolerance):
            state = _SlideState(mesh, Z0)
            wa = params.w_anchor
        free = fixed_free if state is None else slide_free
        if (state is not None) not in normals:
            normals[state is not None] = DampedNormal(free, en.n_unknowns, en.rows, en.cols, en.m)
        normal = normals[state is not None]
        # a line search that failed leaves λ huge; start every round from a moderate damping again
        lam = min(lam, 1e-2)
        with serial_blas():
            if state is None and evaluated is not None and evaluated.Y is Y:
                ev = _reweighted(evaluated, en.ne, en.na, pleat_entries, wp, wb)
            else:
                ev = evaluate(Y, state)
            evaluated = ev
            cost = ev.cost
            for _ in range(FABRIC_POLISH_STEPS if polished else params.max_inner):
                g, D = normal.load(ev.v, ev.r, ev.bi, ev.bj, ev.bv, ev.rb, ev.distinct)
                D = D + 1e-12 * float(D.max(initial=1e-300))
                step_ok = False
                for _ in range(20):
                    shift = lam * D
                    dz = np.zeros(en.n_unknowns)
                    dz[free] = -normal.solve(solver, shift, g)
                    Y_new = Y + dz[: 2 * n].reshape(-1, 2)
                    st_new = state.moved(dz[2 * n:].reshape(-1, 2)) if state is not None else None
                    # the flip test and the collapse barrier measure the same triangles' areas: once
                    areas = _signed_areas(Y_new, pt.underlay_triangles) if len(pt.underlay_triangles) else None
                    if guard.tangles(Y_new, areas):
                        lam *= 5
                        continue
                    Yp_new = placer(Y_new)
                    if crossings.grows(Yp_new):
                        lam *= 5
                        continue
                    ev_new = evaluate(Y_new, st_new, areas)
                    c_new = ev_new.cost
                    if c_new < cost:
                        step_ok = True
                        rel = (cost - c_new) / max(cost, 1e-300)
                        Y, state, ev, cost = Y_new, st_new, ev_new, c_new
                        placed = (Y, Yp_new)  # the accepted layout with its floating points placed
                        evaluated = ev
                        guarded = crossings.line_crossings == 0
                        lam = max(lam / 3, 1e-12)
                        break
                    lam *= 5
                if not step_ok or rel < 1e-10:
                    break
            r = ev.r
            if state is not None:
                def shape_energy(Zs: np.ndarray, Yk: np.ndarray = Y) -> float:
                    return en.energies(Yk, Zs)[0]
                state = state.projected(shape_energy)
            Z = state.Z if state is not None else None
            if state is None and evaluated is not None and evaluated.Y is Y and ws > 0 and wp > 0:
                # the residuals at Y hold both energies (the sliding points' projection moves Z: not then)
                rs = r[: en.n_shape] / np.sqrt(ws)
                rp = r[en.ne: en.ne + en.na]
                E_shape, E_pleat = float(rs @ rs), float(rp @ rp) / wp
            else:
                E_shape, E_pleat = en.energies(Y, Z)
            history.append(E_shape)
            Yc = placed[1] if placed is not None and placed[0] is Y else placer(Y)
        Zc = (Z if Z is not None else Z_fixed).copy()
        Zc.flags.writeable = False
        if guarded:
            _guarded(Yc, cut, op)
        yield OptimizeSnapshot(k, E_shape, E_pleat, wp, Yc, time.perf_counter() - t0, Zc)
        if E_shape < params.tolerance:
            return
        aim_E.append(E_shape)
        aim_W.append(wp)
        d = _next_decay(wp, ws, decay, late, early,
                        quick if state is None and _falls_quickly(seed + history[-2:]) else None,
                        aim, aim_E[-3:], aim_W[-3:], params.tolerance)
        wp *= d
        wa *= d
        wb = max(wb * d, params.w_barrier * 1e-2)


def _next_decay(wp: float, ws: float, decay: float, late: float, early: float | None, quick: float | None,
                aim: tuple[float, float] | None, E: list[float], W: list[float], tol: float) -> float:
    """The pleat weight's factor after a round: :func:`round_decay`'s, aimed at the tolerance
    (:func:`aimed_decay`) when ``aim`` is given, the round is late (``wp <= ws``) and fell quickly (``quick``)."""
    d = round_decay(wp, ws, decay, late, early, quick)
    if aim is not None and quick is not None and wp <= ws:
        d = aimed_decay(E, W, tol, d, aim)
    return d


def _falls_quickly(history: list[float]) -> bool:
    """E_shape fell by at least ``QUICK_FALL`` in the last round."""
    return len(history) >= 2 and history[-1] <= QUICK_FALL * history[-2]


def round_decay(wp: float, ws: float, decay: float, late: float, early: float | None = None,
                quick: float | None = None) -> float:
    """The pleat weight's factor after a round made with pleat weight ``wp``: ``early`` (default ``decay``)
    while the pleat term outweighs the shape term many times over (``wp > EARLY_ABOVE · ws``: the layout
    keeps the pattern's angles whatever the weight), ``decay`` while it still outweighs it (``wp > ws``: the
    rounds in which the layout's folds are chosen), ``late`` after, or ``quick`` after when the caller passes
    one (the run falls quickly: :data:`QUICK_DECAY`).

    The quick decay, measured with ``python bench/schedules.py --builtins --schedules fast
    custom:0.8:100:0.5:0.5`` (the second: the 'fast' schedule without it): see the README section
    "Optimize on the side-by-side cases".

    Measured on every closing translational pattern over the six realistic surfaces at 300 lines
    (``python bench/schedules.py``): a fast decay between ``ws`` and ``10 ws`` lands over-braced patterns in
    other folds (BOX on the reference hemisphere: E_pleat 17 instead of 0.28), one above ``10 ws`` does not,
    and a fast decay late reaches the same tolerance in fewer rounds.

    The caller passes the faster ``early`` and ``decay`` of :data:`FREE_DECAY` for Tangrams that are neither
    over-braced nor stressed (:func:`stress_density`), and may aim the late factor (:func:`aimed_decay`):
    measured with ``python bench/schedules.py --builtins --patterns arrow braid diamond heart leaf leaf_reverse
    twisted_square --schedules custom:0.5:100:0.5:0.25:0.25 fast-unaimed fast`` over the eleven surfaces at 300
    lines, 847 rounds instead of 1,089 on those patterns, every run converged, E_pleat within 2.5 % per run; a
    fast middle decay is not safe on DOUBLE_HEART, which is stressed though not over-braced by the count
    (E_pleat up to ×286)."""
    if early is not None and wp > EARLY_ABOVE * ws:
        return early
    if wp > ws:
        return decay
    return late if quick is None else quick


@dataclass(frozen=True, eq=False)
class _Evaluation:
    """The residuals at a layout ``Y``: the fixed-pattern block (``r`` (m,), Jacobian entries ``v`` at
    ``TangramEnergy.rows/cols``) and the variable block (``rb`` and COO triplets ``bi, bj, bv``: first the
    injectivity barrier's ``k`` rows and ``kv`` entries, scaled by √wb, then collapse and seam rows), made with
    the pleat weight ``wp`` and the barrier weight ``wb``."""

    Y: np.ndarray
    r: np.ndarray
    v: np.ndarray
    rb: np.ndarray
    bi: np.ndarray
    bj: np.ndarray
    bv: np.ndarray
    wp: float
    wb: float
    k: int
    kv: int
    distinct: bool = False  # no (row, column) pair twice in the variable block (barrier and collapse rows only)

    @property
    def cost(self) -> float:
        return float(self.r @ self.r) + float(self.rb @ self.rb)


def _reweighted(last: _Evaluation, ne: int, na: int, pleat_entries: slice, wp: float, wb: float) -> _Evaluation:
    """The evaluation ``last`` at the same layout with the pleat weight ``wp`` and the barrier weight ``wb``
    instead of its own: the pleat rows (``ne`` … ``ne + na`` of ``r``, entries ``pleat_entries`` of ``v``) and
    the injectivity rows of the variable block scale by the square roots of the ratios; nothing else depends
    on them (the sliding terms do, so the caller evaluates afresh while points slide)."""
    fp = np.sqrt(wp / last.wp) if last.wp > 0 else 1.0
    fb = np.sqrt(wb / last.wb) if last.wb > 0 else 1.0
    r = last.r.copy()
    r[ne: ne + na] *= fp
    v = last.v.copy()
    v[pleat_entries] *= fp
    rb = last.rb.copy()
    rb[: last.k] *= fb
    bv = last.bv.copy()
    bv[: last.kv] *= fb
    return _Evaluation(last.Y, r, v, rb, last.bi, last.bj, bv, wp, wb, last.k, last.kv, last.distinct)


def _still_falling(history: list[float], sliding: bool, k: int, max_outer: int, window: int = 10) -> bool:
    """Rounds beyond ``max_outer`` (at most as many again) while the closed points slide and E_shape still
    falls by 10 % or more over ``window`` rounds: sliding starts only once E_shape stalls, so late in the
    schedule, and its last rounds must not be cut off while they still make progress."""
    # the best of the last ``window`` rounds against the best before them, not the last round against one
    # ``window`` rounds back: re-projecting the sliding points onto a rough mesh makes single rounds jump up
    # (measured on the noisy monkey saddle: by up to 100×, bench/realistic.py column "largest rise") and back
    return (sliding and k < 2 * max_outer and len(history) > window
            and min(history[-window:]) < 0.9 * min(history[:-window]))


def _stalled(history: list[float], wp: float, ws: float, tol: float, window: int = 5) -> bool:
    """E_shape above the tolerance has fallen by less than 30 % over ``window`` rounds while the pleat weight
    is no larger than the shape weight (before that, the pleat term legitimately holds E_shape up)."""
    if len(history) <= window or history[-1] < tol or wp > ws:
        return False
    return history[-1] > 0.7 * history[-1 - window]


class _SlideState:
    """Closed points on the surface with their faces, barycentric coordinates and tangent bases (immutable
    use: :meth:`moved` copies).

    Within a round the points move in the tangent planes of the faces they started on (the model the
    Jacobian describes, smooth in the steps); :meth:`projected` puts them back on the mesh at the end of the
    round in one of two ways and keeps the one with the lower E_shape: the closest point on the mesh, or the
    same tangent motion *walked along* the mesh from the round's start (:class:`SurfaceWalker`: straight in a
    face, unfolded across its edges). On a rough mesh the closest point of a step that left a tilted face can
    jump (chords change by up to 5 % in one round, measured with BOX on the noisy monkey saddle), the walk
    cannot; on smooth stretches the closest point loses less of the step."""

    def __init__(self, mesh: Any, Z: np.ndarray, walker: SurfaceWalker | None = None) -> None:
        self.walker = walker if walker is not None else SurfaceWalker(mesh.V, mesh.F)
        self._settle(*self.walker.locate(Z))

    def _settle(self, faces: np.ndarray, bary: np.ndarray) -> None:
        self.faces, self.bary = faces, bary
        self.Z = self.start = self.walker.position(faces, bary)
        self.B = self.walker.tangent_basis(faces)

    def moved(self, dt: np.ndarray) -> _SlideState:
        """The state after tangent steps ``dt`` (L, 2), in the tangent planes (smooth in ``dt``)."""
        new = object.__new__(_SlideState)
        new.__dict__.update(self.__dict__)
        new.Z = self.Z + np.einsum("lkq,lq->lk", self.B, dt)
        return new

    def projected(self, shape_energy: Callable[[np.ndarray], float] | None = None) -> _SlideState:
        """The points put back on the mesh (closest points, or walked when ``shape_energy(Z)`` is lower
        there), with the tangent planes there."""
        new = object.__new__(_SlideState)
        new.walker = self.walker
        cand = [self.walker.locate(self.Z)]
        if shape_energy is not None:
            cand.append(self.walker.walk(self.faces, self.bary, self.Z - self.start))
            e = [shape_energy(self.walker.position(*c)) for c in cand]
            cand = [cand[int(np.argmin(e))]]
        new._settle(*cand[0])
        return new


class TangleGuard:
    """Rejects fabric layouts that flip an underlay triangle (a cheap test run on every trial step)."""

    def __init__(self, Y0: np.ndarray, T: np.ndarray) -> None:
        self.T = T
        self.sign = np.sign(_signed_areas(Y0, T)) if len(T) else np.zeros(0)

    def tangles(self, Y: np.ndarray, areas: np.ndarray | None = None) -> bool:
        """Whether ``Y`` flips a triangle (``areas``: their signed areas at ``Y``, when the caller has them)."""
        if len(self.T) == 0:
            return False
        return bool(np.any((_signed_areas(Y, self.T) if areas is None else areas) * self.sign <= 0))


class FloatingPlacer:
    """Moves the line points that no energy term reaches rigidly with their line (vectorised over lines).

    For every line with both kinds of points, the best rigid motion (2D Procrustes, closed form: the angle
    of Σ a × b, Σ a · b over the centred fixed points) of its other points from ``X0`` to ``Y`` is applied
    to its floating points; a line with one other point is translated.
    """

    def __init__(self, X0: np.ndarray, lines: list[np.ndarray], floating: np.ndarray,
                 flat: tuple[np.ndarray, np.ndarray] | None = None) -> None:
        self.X0 = np.asarray(X0, dtype=np.float64)
        # the lines with both kinds of points, their points in order (one pass over all lines' points;
        # ``flat``: :func:`~smocknb.validity.flat_lines` of ``lines`` when the caller has it)
        counts, pts = flat_lines(lines) if flat is None else flat
        owner = np.repeat(np.arange(len(lines)), counts)
        nf = np.bincount(owner, weights=floating[pts], minlength=len(lines))
        mixed = (nf > 0) & (nf < counts)
        at = mixed[owner]
        idx = pts[at]
        grp = (np.cumsum(mixed) - 1)[owner[at]]
        f = floating[idx]
        self.fv, self.fg = idx[f], grp[f]
        self.xv, self.xg = idx[~f], grp[~f]
        self.ng = int(mixed.sum())
        cnt = np.bincount(self.xg, minlength=self.ng).astype(np.float64)
        self.inv_cnt = 1.0 / np.maximum(cnt, 1.0)

    def __call__(self, Y: np.ndarray) -> np.ndarray:
        """Read-only copy of ``Y`` (n, 2) with the floating points placed."""
        Y = np.array(Y, dtype=np.float64)
        if self.ng:
            # rows gathered by ``take`` (the same values as ``Y[idx]``, several times faster on (n, 2) arrays)
            A0, B0 = self.X0.take(self.xv, axis=0), Y.take(self.xv, axis=0)
            ca = np.stack([np.bincount(self.xg, A0[:, c], self.ng) for c in range(2)], 1) * self.inv_cnt[:, None]
            cb = np.stack([np.bincount(self.xg, B0[:, c], self.ng) for c in range(2)], 1) * self.inv_cnt[:, None]
            a, b = A0 - ca.take(self.xg, axis=0), B0 - cb.take(self.xg, axis=0)
            th = np.arctan2(np.bincount(self.xg, a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0], self.ng),
                            np.bincount(self.xg, a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1], self.ng))
            c, s = np.cos(th)[self.fg], np.sin(th)[self.fg]
            p = self.X0.take(self.fv, axis=0) - ca.take(self.fg, axis=0)
            Y[self.fv] = np.stack([c * p[:, 0] - s * p[:, 1], s * p[:, 0] + c * p[:, 1]], 1) + cb.take(self.fg, axis=0)
        Y.flags.writeable = False
        return Y


def gauge_free_columns(Y: np.ndarray) -> np.ndarray:
    """Unknowns left free once the rigid motions are fixed (energies here are invariant under them).

    Vertex ``a`` is pinned, and vertex ``b`` (the farthest from ``a``) may only move along the line
    through ``a`` and ``b`` if that line is axis-aligned; otherwise the coordinate of ``b`` across the
    line that changes the most under rotation is fixed. Removing three columns keeps ``JᵀJ`` sparse.
    """
    n = len(Y)
    a = 0
    b = int(np.argmax(np.linalg.norm(Y - Y[a], axis=1)))
    d = Y[b] - Y[a]
    # a rotation about a moves b along (−d_y, d_x): pin the component with the larger share
    pin_b = 2 * b + (1 if abs(d[0]) >= abs(d[1]) else 0)
    mask = np.ones(2 * n, dtype=bool)
    mask[[2 * a, 2 * a + 1, pin_b]] = False
    return np.flatnonzero(mask)


def optimize_tangram(inputs: dict[str, Any], params: Params) -> OptimizeResult:
    """Blocking twin of :func:`iterate_optimize`; warns when E_shape does not reach the tolerance."""
    progress = inputs.get("progress")
    resume = inputs.get("resume")
    # ``inputs["snapshots"]``, a list, collects the snapshots for a caller that keeps them when interrupted
    snaps: list[OptimizeSnapshot] = inputs["snapshots"] if isinstance(inputs.get("snapshots"), list) else []
    snaps[:] = list(resume.history) if resume is not None else []
    for snap in iterate_optimize(inputs, params):
        snaps.append(snap)
        if progress is not None:
            progress("optimize", snap.iteration, snap.E_shape)
    return result_from_snapshots(inputs, params, snaps)


def result_from_snapshots(inputs: dict[str, Any], params: Params, snaps: list[OptimizeSnapshot],
                          stopped: bool = False) -> OptimizeResult:
    """The OptimizeResult of the snapshots seen so far (``stopped``: the user ended the run early)."""
    if not snaps:
        raise ValueError("optimize was stopped before its first iteration")
    last = snaps[-1]
    hist = [OptimizeSnapshot(s.iteration, s.E_shape, s.E_pleat, s.w_pleat, np.zeros((0, 2)), s.elapsed_s, None)
            for s in snaps[:-1]] + [last]
    op = inputs["open"]
    val = _checked(last.Y, inputs["cut"], op)
    flipped = val.flipped
    reached = last.E_shape < params.tolerance
    converged = reached and val.valid
    if not converged:
        how = "was stopped" if stopped else "did not converge"
        why = (f"E_shape = {last.E_shape:.3g} after {len(hist)} outer iterations (tolerance {params.tolerance:g})"
               if not reached else "")
        n_edges, motions = len(op.rigid_edges), 2 * len(op.X_open) - 3
        advice = _coarse_mesh_advice(inputs["cut"], op, last.Y_closed) if not reached else ""
        if not advice and not reached and n_edges > motions and not getattr(inputs["cut"], "seamless", False):
            # measured on the realistic surfaces (bench/realistic.py, bench/slide_stall.py): the rest of E_shape
            # lies in the self-stresses of the over-braced fabric, which the sliding points reach only weakly
            # (removing it to first order needs moves of ~2 cell lengths). Neither a longer schedule (BRICK on
            # monkey_saddle: best 1.8e-4 in 300 rounds), more lines, sliding from the start nor a noise-free
            # mesh (best 5.8e-4) brings an unaligned BRICK on the saddles below the tolerance; BOX and
            # TWISTED_SQUARE do. BRICK's closed Tangram is a mesh of rigid planar quads, which lies on a surface
            # only along conjugate directions: aligned with the principal curvature directions (field__align
            # 'auto', bench/brick_alignment.py) it converges there; unaligned, what stops it is saddle curvature at
            # the cell's scale (bench/brick_curvature.py), so the line names whichever applies
            advice = _over_braced_advice(inputs, op, last.Y_closed, n_edges, motions)
        if advice:
            why += "; " + advice
        if not val.valid:
            why += ("; " if why else "") + (
                f"the fabric is tangled ({val.overlap_fraction:.1%} of the underlay area covered twice, "
                f"{val.stitch_crossings + val.stitch_edge_crossings} stitching-line crossings, {val.flipped} flipped "
                "faces)")
        warnings.warn(f"optimize {how}: {why}.", RuntimeWarning, stacklevel=3)
    else:
        advice = ""
    return OptimizeResult(Y_open=last.Y, history=tuple(hist), E_shape=last.E_shape, E_pleat=last.E_pleat,
                          converged=bool(converged), flipped=flipped, elapsed_s=last.elapsed_s,
                          params=params, stopped=stopped, validity=val, advice=advice,
                          Y_closed=last.Y_closed if last.Y_closed is not None else inputs["cut"].Y_closed)


def _over_braced_advice(inputs: dict[str, Any], op: Any, Z: np.ndarray | None, n_edges: int, motions: int) -> str:
    """The remedy line of an over-braced Tangram that misses the tolerance: for a closed Tangram of rigid planar
    faces (BRICK; ``inputs["closing"]``), what its tiling's alignment with the principal curvature directions was
    (``inputs["field"]``); otherwise, or with the alignment off, the surface's saddle curvature at the cell's scale
    where the mesh is known (``python bench/brick_curvature.py``). Without those two inputs (a caller that passes
    only ``open`` and ``cut``) the saddle measure alone."""
    cut, fld = inputs["cut"], inputs.get("field")
    advice = (f"this pattern's Tangram is over-braced here ({n_edges} rigid edges for {motions} free motions of "
              "the fabric), and the rest of the error lies in length mismatches that the closed points sliding on "
              "this surface could remove only by large moves")
    state = getattr(fld, "align_state", "") if getattr(fld, "align", "none") == "curvature" else ""
    aligned = state in ("pulled", "rotation only")
    if getattr(inputs.get("closing"), "planar_quads", False):
        advice += ("; its closed Tangram is a mesh of rigid planar quads, which lies on a curved surface only "
                   "along conjugate directions such as the principal curvature directions")
        if aligned:
            off = float(getattr(fld, "misalignment", float("nan")))
            # python bench/brick_floor.py --surfaces monkey_saddle mixed --seeds 0 1 2 --lines 300 1000 (and
            # --noise 0): the best round reaches 5e-5 to 6.5e-5 on the saddles without facet noise at either
            # count, 2.4e-5 to 8.5e-5 with it at 300 lines, and 5.7e-5 to 1.5e-4 at 1,000
            advice += (f", and the tiling follows those to within {off:.0f}° (RMS) as far as a smooth "
                       "tiling without singularities can (around a flat point of a saddle, such as a monkey "
                       "saddle's, none follows them everywhere); the rest of the error lies where it is off them "
                       "and in the facets' noise, whose share grows with the number of lines: fewer --lines may "
                       "converge (on smocknb's noisy test saddles BRICK does at 300 lines and sits at the "
                       "tolerance at 1,000)")
        elif state == "dropped":
            advice += (", but pulling the tiling along them folded its parameterization here, so it is not "
                       "aligned; another --lines count or --rotation tiles it afresh")
        elif state == "isotropic":
            advice += ", and this surface has no anisotropy above its facets' noise to align the tiling with"
        else:
            advice += ": field__align='curvature' (this pattern's default; --align) aligns the tiling with them"
    mesh = getattr(cut, "mesh", None)
    if mesh is not None and len(op.rigid_edges) and not aligned:
        Zc = np.asarray(Z if Z is not None else cut.Y_closed, dtype=np.float64)
        pairs = np.unique(np.sort(cut.tangram.vertex_line[op.rigid_edges], axis=1), axis=0)
        neg = saddle_at_cell_scale(mesh.V, mesh.F, Zc, pairs[pairs[:, 0] != pairs[:, 1]])
        advice += "; " + saddle_advice(neg, int(cut.n_lines))
    return advice + (": try twisted_square (no two rigid edges join the same stitching lines) or box, which "
                     "converge on all six of smocknb's realistic test surfaces, saddles included, at 300 and 1,000 "
                     "lines")


# the last final check: (weak references to its layout, cut and open results; its Validity)
_LAST_CHECK: list[tuple[tuple[Any, Any, Any], Validity]] = []
# weak references to the last runs' last layouts (snapshots' read-only arrays) that the line search's guards
# accepted with no stitching-line crossing (``CrossingGuard.line_crossings``), with the cut and open results of
# their run: no crossing and no flipped face there, which the final check then does not count again
# (``fabric_validity(untangled=)``)
_GUARDED: list[tuple[Any, Any, Any]] = []
_GUARDED_KEPT = 4  # a run with the fallback checks two runs' layouts; a smooth start's first phase is a third


def _guarded(Y: np.ndarray, cut: Any, op: Any) -> None:
    """Remember the read-only layout ``Y`` of ``cut`` and ``op`` as accepted by the guards (see ``_GUARDED``)."""
    _GUARDED[:] = [g for g in _GUARDED if g[0]() is not None][-(_GUARDED_KEPT - 1):]
    try:
        _GUARDED.append((weakref.ref(Y), weakref.ref(cut), weakref.ref(op)))
    except TypeError:  # an object without weak references: not kept
        pass


def _is_guarded(Y: np.ndarray, cut: Any, op: Any) -> bool:
    return not Y.flags.writeable and any(ry() is Y and rc() is cut and ro() is op for ry, rc, ro in _GUARDED)


def _checked(Y: np.ndarray, cut: Any, op: Any) -> Validity:
    """The validity of the fabric layout ``Y`` (n, 2) of ``cut`` and ``op`` (:func:`fabric_validity`), computed
    once per layout: a run with the fallback on checks its direct run's last layout to decide whether to run
    again, and the stage's result checks the same layout (the same array) afterwards. Only a read-only array
    (a snapshot's) is remembered: one that can change in place is checked every time."""
    if _LAST_CHECK and not Y.flags.writeable:
        (ry, rc, ro), val = _LAST_CHECK[0]
        if ry() is Y and rc() is cut and ro() is op:
            return val
    pt = cut.tangram
    val = fabric_validity(Y, pt.underlay_triangles, stitch_lines(cut), pt.rigid_edges, reference=op.X_open,
                          pleats=_routing_pleats(cut), untangled=_is_guarded(Y, cut, op))
    if Y.flags.writeable:
        return val
    try:
        _LAST_CHECK[:] = [((weakref.ref(Y), weakref.ref(cut), weakref.ref(op)), val)]
    except TypeError:  # an object without weak references: not kept
        _LAST_CHECK.clear()
    return val


def _coarse_mesh_advice(cut: Any, op: Any, Z: np.ndarray | None) -> str:
    """The remedy line when the target mesh is coarser than the pattern (:mod:`smocknb.geometry.resolution`),
    '' otherwise or without a mesh (a seamless design reports its own stall)."""
    mesh = getattr(cut, "mesh", None)
    if mesh is None or getattr(cut, "seamless", False) or not len(op.rigid_edges):
        return ""
    Zc = np.asarray(Z if Z is not None else cut.Y_closed, dtype=np.float64)
    pairs = np.unique(np.sort(cut.tangram.vertex_line[op.rigid_edges], axis=1), axis=0)
    pairs = pairs[pairs[:, 0] != pairs[:, 1]]
    cover = float(getattr(cut, "coverage", 1.0) or 1.0)
    return coarse_mesh_advice(closed_edge_span(mesh.V, mesh.F, Zc, pairs), int(cut.n_lines), cover)


def _routing_pleats(cut: Any) -> list[np.ndarray] | None:
    """The pleat faces along which a rotational (seamless) design's line segments are routed for the crossing
    tests (:func:`smocknb.validity.routed_line_segments`); None (straight segments) for translational ones."""
    return list(cut.tangram.pleat_faces) if getattr(cut, "seamless", False) else None
