"""One BLAS thread for the solver loops.

The hot loops here make thousands of small BLAS calls (dot products, thin matrix products). OpenBLAS
splits each over its threads, and on a machine whose cores are busy (a shared notebook server, a
container with a CPU quota below its visible cores) waking the second thread costs about a scheduling
quantum: a dot product of 18,000 numbers took 11 ms with two threads and 16 µs with one on the 2-core
machine of the benchmarks. The loops therefore run with BLAS limited to one thread; the limit is lifted
when the block ends, so a user's own numpy code is unaffected.
"""

from __future__ import annotations

from functools import lru_cache
from types import TracebackType
from typing import Any


@lru_cache(maxsize=1)
def _controller() -> Any:
    from threadpoolctl import ThreadpoolController

    return ThreadpoolController()


class _SerialBlas:
    """The block's limit: every BLAS library with more than one thread set to one on entry, and back to its own
    count on exit. Only the thread counts are asked (a few µs per library), not the libraries' whole
    descriptions that ``ThreadpoolController.limit`` collects (about 0.06 ms per block, entered once per
    optimize round: ``python bench/optimize_case.py --parts``, "rest")."""

    def __init__(self) -> None:
        self._kept: list[tuple[Any, int]] = []

    def __enter__(self) -> _SerialBlas:
        self._kept = []
        for lib in _controller().lib_controllers:
            if lib.user_api != "blas":
                continue
            n = lib.get_num_threads()
            if n is not None and n != 1:
                lib.set_num_threads(1)
                self._kept.append((lib, n))
        return self

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        for lib, n in self._kept:
            lib.set_num_threads(n)
        self._kept = []


def serial_blas() -> _SerialBlas:
    """Context manager: BLAS limited to one thread inside the block (a few µs to enter)."""
    return _SerialBlas()
