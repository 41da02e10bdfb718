"""Stage parameters with metadata (bounds, choices, docs) shared by the Pipeline, the CLI and widgets."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import ParameterError, suggest


class ResultDisplay:
    """Shared display of stage results: ``rows()`` gives (key, value) strings; repr and HTML follow from it.

    Subclasses implement ``rows``; ``_html_extra`` may add a drawing below the HTML table.
    """

    def rows(self) -> list[tuple[str, str]]:  # pragma: no cover - every result overrides it
        raise NotImplementedError

    def _html_extra(self) -> str:
        return ""

    def __repr__(self) -> str:
        rows = self.rows()
        w = max((len(k) for k, _ in rows), default=0) + 2
        return type(self).__name__ + "".join(f"\n  {k:<{w}} {v}" for k, v in rows)

    def _repr_html_(self) -> str:
        from ..svg import html_table

        return html_table(type(self).__name__, self.rows()) + self._html_extra()


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:30] + f"... ({len(text)} characters)"


@dataclass(frozen=True)
class Param:
    """One stage parameter. ``kind`` is 'float', 'int', 'bool', 'choice' or 'text' (a string that ``parse``,
    when given, validates and turns into its canonical form)."""

    name: str
    default: Any
    doc: str
    kind: str = "float"
    low: float | None = None
    high: float | None = None
    choices: tuple[Any, ...] | None = None
    parse: Callable[[Any, str], Any] | None = None

    def validate(self, value: Any, key: str) -> Any:
        if self.kind == "text":
            if self.parse is not None:
                return self.parse(value, key)
            if not isinstance(value, str):
                raise ParameterError(f"'{key}' must be text; got {_short(value)}.")
            return value
        if self.kind == "choice":
            assert self.choices is not None
            if not isinstance(value, (str, int, float)) or value not in self.choices:
                opts = ", ".join(repr(c) for c in self.choices)
                raise ParameterError(f"'{key}' must be one of {opts}; got {_short(value)}.")
            return value
        if self.kind == "bool":
            if not isinstance(value, (bool, np.bool_)):
                raise ParameterError(f"'{key}' must be True or False; got {_short(value)}.")
            return bool(value)
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
            raise ParameterError(f"'{key}' must be a number; got {_short(value)}.")
        try:
            as_float = float(value)
        except OverflowError:  # an int beyond float64
            as_float = float("inf") if value > 0 else float("-inf")
        if not np.isfinite(as_float):
            raise ParameterError(f"'{key}' must be a finite number; got {_short(value)}.")
        if self.kind == "int":
            if as_float != int(value):
                raise ParameterError(f"'{key}' must be an integer; got {_short(value)}.")
            value = int(value)
        else:
            value = as_float
        if (self.low is not None and value < self.low) or (self.high is not None and value > self.high):
            raise ParameterError(f"'{key}' must lie in [{self.low}, {self.high}]; got {_short(value)}.")
        return value


class Params(Mapping[str, Any]):
    """Frozen, validated parameter values of one stage, readable as attributes."""

    __slots__ = ("_stage", "_values")

    def __init__(self, stage: str, specs: tuple[Param, ...], values: Mapping[str, Any] | None = None) -> None:
        names = [p.name for p in specs]
        given = dict(values or {})
        for k in given:
            if k not in names:
                full = [f"{stage}__{n}" for n in names]
                raise ParameterError(f"Unknown parameter '{stage}__{k}'.{suggest(f'{stage}__{k}', full)}")
        out = {}
        for p in specs:
            out[p.name] = p.validate(given[p.name], f"{stage}__{p.name}") if p.name in given else p.default
        object.__setattr__(self, "_stage", stage)
        object.__setattr__(self, "_values", out)

    def __getattr__(self, name: str) -> Any:
        if name in Params.__slots__:  # not set yet (an object being unpickled or copied)
            raise AttributeError(name)
        try:
            return self._values[name]
        except KeyError:
            raise AttributeError(name) from None

    def __getstate__(self) -> tuple[str, dict[str, Any]]:
        return self._stage, self._values

    def __setstate__(self, state: tuple[str, dict[str, Any]]) -> None:
        object.__setattr__(self, "_stage", state[0])
        object.__setattr__(self, "_values", dict(state[1]))

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError("stage parameters are frozen; use Pipeline.set_params")

    def __getitem__(self, key: str) -> Any:
        return self._values[key]

    def __iter__(self):
        return iter(self._values)

    def __len__(self) -> int:
        return len(self._values)

    def __repr__(self) -> str:
        inner = ", ".join(f"{k}={v!r}" for k, v in self._values.items())
        return f"Params[{self._stage}]({inner})"


@dataclass(frozen=True)
class StageSpec:
    """A pipeline stage: its parameters, its inputs and its pure function (None: not in this release)."""

    name: str
    title: str
    paper: str
    params: tuple[Param, ...]
    needs: tuple[str, ...]
    run: Callable[..., Any] | None
    arrives_with: str = ""

    def make_params(self, values: Mapping[str, Any] | None = None) -> Params:
        return Params(self.name, self.params, values)
