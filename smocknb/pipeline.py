"""The Pipeline: six stages with ``stage__param`` parameters, a content-fingerprint cache, status and repr.

>>> pipe = Pipeline(pattern="arrow")
>>> pipe.set_params(closing__eta=0.5)
>>> pipe.run(until="closing").closing.well_constrained
True
"""

from __future__ import annotations

import hashlib
import json
import math
import time
from dataclasses import dataclass
from typing import Any

from . import limits
from .errors import NothingFitsError, ParameterError, StageNotAvailableError, suggest
from .mesh import Mesh, load_mesh
from .pattern import FinitePattern, UnitPattern, load_pattern
from .stages.base import Params, StageSpec
from .stages.registry import STAGE_NAMES, STAGES


def _fp(obj: Any) -> str:
    return hashlib.sha1(json.dumps(obj, sort_keys=True, default=str).encode()).hexdigest()[:16]


class Pipeline:
    """A step-by-step smocking pipeline whose stages can be inspected, changed and re-run.

    Parameters
    ----------
    mesh : path, built-in name or None
        Target surface (used from the ``field`` stage on).
    pattern : str, path, UnitPattern or FinitePattern
        Unit smocking pattern (built-in name or file).
    **params : ``stage__name=value`` parameters, validated against each stage's metadata.
    """

    stages: tuple[StageSpec, ...] = STAGES

    def __init__(self, mesh: Any = None, pattern: str | UnitPattern | FinitePattern = "arrow", **params: Any):
        self.mesh = mesh
        self._mesh_cache: tuple[Any, Mesh] | None = None
        self.timings: dict[str, float] = {}
        self.pattern = load_pattern(pattern)
        self._values: dict[str, dict[str, Any]] = {s.name: {} for s in self.stages}
        self._cache: dict[str, tuple[str, Any]] = {}
        self._verdict: tuple[str, Verdict] | None = None
        self._probe = False  # a copy that lines_for_coverage tiles at another count: it names no remedy itself
        self.set_params(**params)

    # ------------------------------------------------------------------ parameters
    def _spec(self, stage: str) -> StageSpec:
        if not isinstance(stage, str):
            raise ParameterError(f"a stage is named by a string ({', '.join(STAGE_NAMES)}); got {stage!r}.")
        for s in self.stages:
            if s.name == stage:
                return s
        raise ParameterError(f"Unknown stage '{stage}'.{suggest(stage, STAGE_NAMES)} Stages: {', '.join(STAGE_NAMES)}.")

    def get_params(self) -> dict[str, Any]:
        """All parameters as ``{'stage__name': value}``."""
        out = {}
        for s in self.stages:
            p = self.params(s.name)
            out.update({f"{s.name}__{k}": v for k, v in p.items()})
        return out

    def params(self, stage: str) -> Params:
        """The validated parameters of one stage."""
        return self._spec(stage).make_params(self._values[stage])

    def set_params(self, **params: Any) -> Pipeline:
        """Set ``stage__name=value`` parameters; ``pattern=`` replaces the pattern, ``mesh=`` the surface.

        All or nothing: every value is validated (and a new pattern loaded) before any is applied, so a
        refused call leaves the pipeline as it was. Returns self."""
        keys = list(self.get_params())
        staged: dict[str, dict[str, Any]] = {s: dict(v) for s, v in self._values.items()}
        new_pattern = None
        new_mesh: tuple[bool, Any] = (False, None)
        for key, value in params.items():
            if key == "pattern":
                new_pattern = load_pattern(value)
                limits.check_pattern(new_pattern)
                continue
            if key == "mesh":
                if value is not None and not isinstance(value, (str, Mesh)) and not hasattr(value, "__fspath__"):
                    raise ParameterError(f"mesh must be a file path, 'builtin:NAME' or a Mesh; got "
                                         f"{type(value).__name__}.")
                new_mesh = (True, value)
                continue
            if "__" not in key:
                raise ParameterError(
                    f"Unknown parameter '{key}'.{suggest(key, keys)} Parameters are named stage__name."
                )
            stage, name = key.split("__", 1)
            if stage not in staged:
                raise ParameterError(f"Unknown parameter '{key}'.{suggest(key, keys)}")
            spec = self._spec(stage)
            names = [p.name for p in spec.params]
            if name not in names:
                raise ParameterError(f"Unknown parameter '{key}'.{suggest(key, keys)}")
            staged[stage][name] = spec.params[names.index(name)].validate(value, key)
        _check_limits(staged)
        self._values = staged
        if new_pattern is not None:
            self.pattern = new_pattern
        if new_mesh[0]:
            self.mesh = new_mesh[1]
            self._mesh_cache = None
        return self

    def target(self) -> Mesh:
        """The target surface, loaded and validated once per ``mesh`` value.

        A mesh of extreme units (extent outside ``mesh.COMFORT_EXTENT``) or far from the origin is normalised
        for the computation (:meth:`Mesh.normalized`); ``target().to_world`` maps back, and every written file
        is in the mesh's own frame."""
        if self.mesh is None:
            raise ParameterError("no target surface; set mesh='builtin:saddle' or a mesh file path.")
        if self._mesh_cache is None or self._mesh_cache[0] is not self.mesh:
            # a Mesh in hand is taken as it is (the face limit guards reading a file: the command line's
            # --max-faces has loaded it already); paths and built-ins are loaded under the limit
            given = len(self.mesh.F) if isinstance(self.mesh, Mesh) else None
            self._mesh_cache = (self.mesh, load_mesh(self.mesh, max_faces=given).normalized())
        return self._mesh_cache[1]

    def check(self, until: str = "closing") -> list[str]:
        """The checks ``run(until)`` makes before any work: stage name, size limits of the pattern and of the
        preview, the surface's topology. Raises a :class:`SmockError` subclass; returns the stages to run."""
        if not isinstance(until, str):
            raise ParameterError(f"until must be a stage name ({', '.join(STAGE_NAMES)}); got {until!r}.")
        target = self._spec(until)
        order = list(STAGE_NAMES[: STAGE_NAMES.index(target.name) + 1])
        limits.check_pattern(self.pattern)
        if "field" in order and self.mesh is not None:
            self._check_topology()
        if "preview" in order and isinstance(self.pattern, UnitPattern):
            cells_per_line = self.pattern.X * self.pattern.Y / max(1, self.pattern.n_lines)
            est = int(2 * cells_per_line * self.params("field").lines)
            limits.check_preview_faces(est, self.params("preview").subdivisions)
        return order

    def _check_topology(self) -> None:
        """Refuse a surface the field stage cannot smock before the (slower) closing stage runs."""
        from .stages.field import check_topology

        check_topology(self.target(), self.pattern)

    # ------------------------------------------------------------------ cache and status
    def fingerprint(self, stage: str) -> str:
        """Content fingerprint of a stage's inputs: its parameters, the pattern/mesh, upstream fingerprints."""
        return self._fingerprint(stage, {})

    def _fingerprint(self, stage: str, memo: dict[str, str]) -> str:
        """:meth:`fingerprint`, each upstream stage's computed once and kept in ``memo``: :meth:`run` and
        :meth:`status` share one over all their stages (each stage's own recursion recomputed every upstream
        fingerprint)."""
        hit = memo.get(stage)
        if hit is not None:
            return hit
        spec = self._spec(stage)
        up = [self._fingerprint(n, memo) for n in spec.needs]
        src: dict[str, str | None] = {"pattern": self.pattern.fingerprint} if stage == "closing" else {}
        if stage == "field":
            src = {"mesh": self.target().fingerprint if self.mesh is not None else None}
        memo[stage] = fp = _fp([stage, dict(self.params(stage)), src, up])
        return fp

    def status(self) -> dict[str, str]:
        """Per stage: 'ready' (cached result is current), 'stopped' (current inputs, but the run was ended early
        by the caller: ``run`` and ``iterate_optimize`` go on from its last iterate), 'stale' (inputs changed)
        or 'missing'."""
        out = {}
        memo: dict[str, str] = {}
        for s in self.stages:
            if s.name not in self._cache:
                out[s.name] = "missing"
            elif self._cache[s.name][0] != self._fingerprint(s.name, memo):
                out[s.name] = "stale"
            else:
                out[s.name] = "stopped" if _stopped(self._cache[s.name][1]) else "ready"
        return out

    def result(self, stage: str) -> Any:
        """The cached result of a stage (None when missing)."""
        self._spec(stage)
        hit = self._cache.get(stage)
        return None if hit is None else hit[1]

    def __getattr__(self, name: str) -> Any:
        if name in STAGE_NAMES:
            return self.result(name)
        raise AttributeError(name)

    def iterate_optimize(self):
        """Run the stages before ``optimize``, then yield its snapshots one outer iteration at a time.

        Whenever the iteration ends — converged, out of iterations, or closed early by the caller (a Stop
        button) — the result so far is cached as the ``optimize`` result (``stopped=True`` when closed early).
        """
        from .stages import optimize as opt_stage

        self.run(until="open")
        inputs: dict[str, Any] = {n: self.result(n) for n in ("open", "cut", "field", "closing")}
        params = self.params("optimize")
        fp = self.fingerprint("optimize")
        snaps: list[Any] = []
        hit = self._cache.get("optimize")
        if hit is not None and hit[0] == fp and _stopped(hit[1]):
            inputs["resume"] = hit[1]  # go on from the stopped iterate
            snaps = list(hit[1].history)
        finished = False
        t0 = time.perf_counter()
        try:
            for snap in opt_stage.iterate_optimize(inputs, params):
                snaps.append(snap)
                yield snap
            finished = True
        finally:
            if snaps:
                import warnings

                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", RuntimeWarning)
                    result = opt_stage.result_from_snapshots(inputs, params, snaps, stopped=not finished)
                    if getattr(inputs["cut"], "seamless", False):  # E_seam and the seam mismatch too
                        from .stages.seamless_optimize import seamless_result

                        result = seamless_result(result, inputs["cut"])
                self._cache["optimize"] = (fp, result)
                self.timings["optimize"] = time.perf_counter() - t0

    def run(self, until: str = "closing", force: bool = False, progress: Any = None) -> Pipeline:
        """Compute the stages up to and including ``until``; current cached results are reused.

        ``progress(stage, step, value)``, if given, is called by long stages (optimize per outer iteration
        with E_shape, preview per ARAP iteration with the energy)."""
        order = self.check(until)
        # one fingerprint per stage for the whole run: a result is filed under the inputs it was made from, even
        # when a progress callback changes an upstream parameter mid-run (its downstream results are then stale)
        memo: dict[str, str] = {}
        for name in order:
            spec = self._spec(name)
            fp = self._fingerprint(name, memo)
            hit = self._cache.get(name)
            if hit is not None and hit[0] == fp and not force and not _stopped(hit[1]):
                continue
            # a stopped optimize is never built on: it is run on, warm-started from its last iterate
            if spec.run is None:
                raise StageNotAvailableError(
                    f"stage '{name}' ({spec.title}) is not in this release; it arrives with {spec.arrives_with}. "
                    "Run an earlier stage for now."
                )
            inputs: dict[str, Any] = {n: self._cache[n][1] for n in spec.needs}
            inputs["pattern"] = self.pattern
            if hit is not None and hit[0] == fp and not force and _stopped(hit[1]):
                inputs["resume"] = hit[1]
            if progress is not None:
                inputs["progress"] = progress
            if name == "field":
                if self.mesh is None:
                    raise ParameterError("the field stage needs a target surface: Pipeline(mesh='builtin:saddle' "
                                         "or a path to an OBJ/OFF/PLY/STL file).")
                inputs["mesh"] = self.target()
            t0 = time.perf_counter()
            snaps: list[Any] = []
            if name == "optimize":
                inputs["snapshots"] = snaps
            try:
                result = spec.run(inputs, self.params(name))
                if name == "cut" and (result.n_lines == 0 or not float(result.coverage) > 0):
                    self._cache.pop(name, None)
                    raise NothingFitsError("no complete cell of the pattern fits on the surface")
            except NothingFitsError:
                if not self._probe:
                    raise self._nothing_fits() from None
                raise
            except KeyboardInterrupt:
                if snaps:  # Ctrl-C (or a progress callback that raises it): keep the run so far, as stopped
                    self._cache[name] = (fp, self._stopped_optimize(inputs, snaps))
                    self.timings[name] = time.perf_counter() - t0
                raise
            self.timings[name] = time.perf_counter() - t0
            self._cache[name] = (fp, result)
        return self

    def _nothing_fits(self) -> NothingFitsError:
        """The error of a surface on which no complete cell fits at the lines asked for, with a count that
        covers it (:func:`lines_for_coverage`)."""
        asked = int(self.params("field").lines)
        found, cover_found = lines_for_coverage(self)
        head = (f"no complete cell of pattern '{self.pattern.name}' fits on the surface at {asked} stitching lines "
                "(its cells are wider than the surface's narrow parts)")
        if found is None:
            return NothingFitsError(f"{head}, and none of the line counts tried up to {limits.MAX_LINES:,} covers "
                             f"{REMEDY_COVERAGE:.0%} of it; try another pattern or rotation, or a wider surface.")
        cover = ("not checked: the search ran out of time" if cover_found is None
                 else f"which cover {cover_found:.0%} of it")
        return NothingFitsError(f"{head}; ask for {found} lines (--lines {found}, field__lines={found}), {cover}.")

    def _stopped_optimize(self, inputs: dict[str, Any], snaps: list[Any]) -> Any:
        import warnings

        from .stages import optimize as opt_stage

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            return opt_stage.result_from_snapshots(inputs, self.params("optimize"), list(snaps), stopped=True)

    def copy(self, **params: Any) -> Pipeline:
        """A new Pipeline with the same surface (loaded once), pattern, parameters and cached results, then
        ``set_params(**params)``: the stages those parameters change are stale in the copy, not in ``self``."""
        new = Pipeline.__new__(Pipeline)
        new.mesh, new._mesh_cache, new.pattern, new.timings = self.mesh, self._mesh_cache, self.pattern, {}
        new._values = {s: dict(v) for s, v in self._values.items()}
        new._cache = dict(self._cache)  # results are frozen: shared, never changed
        new._verdict = None
        new._probe = False
        return new.set_params(**params)

    def verdict(self, search: bool = True) -> Verdict | None:
        """Whether the optimized design is a usable pattern (converged and covering at least
        :data:`MIN_COVERAGE` of the surface it smocks: the surface less the parts left open on purpose,
        ``field__open_fraction`` / ``field__open_around``), why not, and for a design that leaves the surface
        bare the line count that covers it (:func:`lines_for_coverage`; ``search=False``: not searched, as the
        Pipeline's display shows it, unless an earlier call found it). None until ``optimize`` is ready."""
        if self.status().get("optimize") not in ("ready", "stopped"):
            return None
        fp = self.fingerprint("optimize") + str(self.status()["optimize"])
        hit = self._verdict
        if hit is not None and hit[0] == fp:
            return hit[1]
        opt = self.optimize
        cov = float(getattr(self.cut, "coverage", 1.0))
        meant = meant_coverage(self)
        if not opt.converged:
            v = Verdict(False, "not converged", cov)
        elif meant >= MIN_COVERAGE:
            v = Verdict(True, "", cov)
        elif not search:
            return Verdict(False, "low coverage", cov, searched=False)
        else:
            found = lines_for_coverage(self)
            v = Verdict(False, "low coverage", cov, *found)
        self._verdict = (fp, v)
        return v

    # ------------------------------------------------------------------ display
    def rows(self) -> list[tuple[str, str, str]]:
        st = self.status()
        rows = []
        for s in self.stages:
            p = ", ".join(f"{k}={_fmt(v)}" for k, v in self.params(s.name).items())
            rows.append((s.name, st[s.name] if s.run else f"{st[s.name]} (arrives with {s.arrives_with})", p))
        v = self.verdict(search=False)  # a display searches no line count (pipe.verdict() does)
        if v is not None:
            rows.append(("design", "usable" if v.usable else "NOT USABLE", v.text("set field__lines=")))
        return rows

    def __repr__(self) -> str:
        head = f"Pipeline(pattern='{self.pattern.name}', mesh={self.mesh!r})"
        body = "\n".join(f"  {n:<9} {st:<9} {p}" for n, st, p in self.rows())
        return head + "\n" + body

    def _repr_html_(self) -> str:
        import html

        rows = "".join(
            f"<tr><td><b>{html.escape(n)}</b></td><td>{html.escape(st)}</td><td style='text-align:left'>"
            f"{html.escape(p)}</td></tr>" for n, st, p in self.rows()
        )
        return (f"<table><caption style='text-align:left'>Pipeline: pattern <b>{html.escape(self.pattern.name)}"
                f"</b>, mesh {html.escape(repr(self.mesh))}</caption><tr><th>stage</th><th>status</th>"
                f"<th>parameters</th></tr>{rows}</table>")


#: below this coverage (closed faces over the surface) a converged design leaves most of the surface bare: not usable
MIN_COVERAGE = 0.5
#: the coverage a suggested line count reaches on the cut stage (a margin over MIN_COVERAGE: the coverage that an
#: independent check samples on the surface after optimizing differs from the cut's by a few percent)
REMEDY_COVERAGE = 0.6


@dataclass(frozen=True)
class Verdict:
    """Whether a design is usable as a pattern for its surface.

    usable : bool — converged and covering at least :data:`MIN_COVERAGE` of the surface
    reason : str — '' (usable), 'not converged' or 'low coverage'
    coverage : float — the cut's coverage (closed Tangram over the surface)
    lines : int or None — for 'low coverage': a line count whose cut covers ``lines_coverage`` ≥
        :data:`REMEDY_COVERAGE` of the surface (None when none of the counts tried up to ``MAX_LINES`` does)
    lines_coverage : float or None — None with ``lines`` set: a count the search had no time to check
    searched : bool — False: no line count was searched for (:meth:`Pipeline.verdict` with ``search=False``)
    """

    usable: bool
    reason: str
    coverage: float
    lines: int | None = None
    lines_coverage: float | None = None
    searched: bool = True

    def text(self, how: str = "run again with --lines ") -> str:
        """One line for a user: '' when usable; the remedy is ``how`` followed by the line count (``run again
        with --lines `` on the command line, ``set field__lines=`` for a Pipeline)."""
        if self.usable:
            return ""
        if self.reason == "not converged":
            return "the optimization did not converge"
        head = (f"covers only {self.coverage:.0%} of the surface: its cells are large beside the surface's narrow "
                "parts or rim")
        if not self.searched:
            return f"{head}; pipe.verdict() names a line count that covers it"
        if self.lines is None:
            return (f"{head}, and none of the line counts tried up to {limits.MAX_LINES:,} covers "
                    f"{REMEDY_COVERAGE:.0%} of it: try another pattern or rotation, or a wider surface")
        if self.lines_coverage is None:
            return f"{head}; {how}{self.lines} or more (a count not checked: the search ran out of time)"
        return f"{head}; {how}{self.lines}, which covers {self.lines_coverage:.0%} of it"


def meant_coverage(pipe: Pipeline) -> float:
    """The cut's coverage of the surface that is meant to be smocked: the surface less the parts left open on
    purpose (``field__open_fraction`` / ``field__open_around``: their cells' area, ``open_area_share``), 0 when
    the cut is not ready."""
    cut = pipe.result("cut")
    if cut is None or pipe.status()["cut"] != "ready":
        return 0.0
    cov = float(getattr(cut, "coverage", 1.0))
    opened = float(getattr(pipe.result("field"), "open_area_share", 0.0))
    return min(cov / (1.0 - opened), 1.0) if 0.0 < opened < 1.0 else cov


def lines_for_coverage(pipe: Pipeline, target: float = REMEDY_COVERAGE,
                       budget_s: float = 30.0) -> tuple[int | None, float | None]:
    """(lines, coverage): the first line count tried whose ``cut`` covers at least ``target`` of the surface
    (:func:`meant_coverage`),
    or (None, None) when none of the counts tried up to ``MAX_LINES`` does. Each try tiles the surface again (a
    disk's parameterization and the closed cell are cached: a tenth of a second or less); a search that runs
    past ``budget_s`` seconds (a seamless field computed afresh at every count) ends with (the next count,
    None): not checked. A try that fails (no line fits, or any other error at a count the user did not ask
    for) counts as not covering.

    The first count follows the rim: the bare part is a band along the rim as wide as a fraction of a cell,
    so the bare fraction ``1 - c`` shrinks like the cell size, i.e. like ``lines^(-1/2)``, and ``lines ·
    ((1 - c) / (1 - target))²`` would just cover ``target``. The cells land differently on the rim at every
    count (the coverage is not monotone in the lines), so the count is checked and raised by 1.25x until it
    covers ``target`` (never above ``MAX_LINES``)."""
    cov = meant_coverage(pipe)
    asked = int(pipe.params("field").lines)
    lines = math.ceil(asked * ((1.0 - min(cov, target)) / (1.0 - target)) ** 2)
    lines = max(lines, asked + 1)
    t0 = time.perf_counter()
    while True:
        lines = min(lines, limits.MAX_LINES)
        if time.perf_counter() - t0 > budget_s:
            return lines, None
        probe = pipe.copy(field__lines=lines)
        probe._probe = True
        try:
            got = meant_coverage(probe.run(until="cut"))
        except MemoryError:  # the count is too much for this machine: as the command line says it
            raise
        except Exception:  # no line fits at this count (a surface far narrower than a cell), or a count that
            got = 0.0  # fails otherwise: not a remedy (Ctrl-C still stops the search)
        if got >= target:
            return lines, got
        if lines >= limits.MAX_LINES:
            return None, None
        lines = math.ceil(1.25 * lines)


def _stopped(result: Any) -> bool:
    return bool(getattr(result, "stopped", False))


def _check_limits(values: dict[str, dict[str, Any]]) -> None:
    """Size limits on the parameters (checked before anything runs)."""
    lines = values["field"].get("lines")
    if lines is not None:
        limits.check_lines(lines)
    sub = values["preview"].get("subdivisions")
    if sub is not None:
        limits.check_subdivisions(sub)


def clear_caches() -> None:
    """Forget what this process keeps for every Pipeline beyond its own results: the closed cells
    (:func:`smocknb.stages.closing.clear_cache`) and the disks' parameterizations
    (:func:`smocknb.stages.field.clear_cache`). The next design computes them afresh (with the same results)."""
    from .stages import closing, field

    closing.clear_cache()
    field.clear_cache()


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.3g}"
    return repr(v)


__all__ = ["MIN_COVERAGE", "REMEDY_COVERAGE", "Pipeline", "Verdict", "clear_caches", "lines_for_coverage"]
