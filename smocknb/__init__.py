"""smocknb — computational smocking in notebooks.

From a unit smocking pattern to its Tangram (Sec. 4 of *Fabric Tessellation*, SIGGRAPH 2024), its closed
configuration and well-constrained verdict; the inverse design pipeline grows stage by stage.

The names below are imported on first use, so that ``smocknb`` on the command line starts (and can be
interrupted) before numpy and scipy are loaded.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from .errors import ParameterError, PatternError, SmockError

if TYPE_CHECKING:  # pragma: no cover
    from .interop import read_full_obj, read_usp, write_full_obj, write_usp
    from .pattern import FinitePattern, UnitPattern, builtin_names, list_patterns, load_pattern
    from .pipeline import Pipeline, clear_caches
    from .stages.closing import ClosingResult, close_tangram
    from .tangram import Tangram, build_tangram

__version__ = "0.1.0"

_LAZY = {
    "read_full_obj": "interop", "read_usp": "interop", "write_full_obj": "interop", "write_usp": "interop",
    "FinitePattern": "pattern", "UnitPattern": "pattern", "builtin_names": "pattern",
    "list_patterns": "pattern", "load_pattern": "pattern", "Pipeline": "pipeline", "clear_caches": "pipeline",
    "ClosingResult": "stages.closing", "close_tangram": "stages.closing", "Tangram": "tangram",
    "build_tangram": "tangram",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'smocknb' has no attribute {name!r}")


__all__ = [
    "ClosingResult",
    "FinitePattern",
    "ParameterError",
    "PatternError",
    "Pipeline",
    "SmockError",
    "Tangram",
    "UnitPattern",
    "build_tangram",
    "builtin_names",
    "clear_caches",
    "close_tangram",
    "list_patterns",
    "load_pattern",
    "read_full_obj",
    "read_usp",
    "write_full_obj",
    "write_usp",
]
