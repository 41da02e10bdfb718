"""smocknb — computational smocking in notebooks.

From a unit smocking pattern to its Tangram (Sec. 4 of *Fabric Tessellation*, SIGGRAPH 2024), its closed
configuration and well-constrained verdict; the inverse design pipeline grows stage by stage.
"""

from __future__ import annotations

from .errors import ParameterError, PatternError, SmockError
from .interop import read_full_obj, read_usp, write_full_obj, write_usp
from .pattern import FinitePattern, UnitPattern, builtin_names, list_patterns, load_pattern
from .pipeline import Pipeline
from .stages.closing import ClosingResult, close_tangram
from .tangram import Tangram, build_tangram

__version__ = "0.1.0"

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
    "close_tangram",
    "list_patterns",
    "load_pattern",
    "read_full_obj",
    "read_usp",
    "write_full_obj",
    "write_usp",
]
