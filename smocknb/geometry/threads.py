"""One BLAS thread for the solver loops.

The hot loops here make thousands of small BLAS calls (dot products, thin matrix products). OpenBLAS
splits each over its threads, and on a machine whose cores are busy (a shared notebook server, a
container with a CPU quota below its visible cores) waking the second thread costs about a scheduling
quantum: a dot product of 18,000 numbers took 11 ms with two threads and 16 µs with one on the 2-core
machine of the benchmarks. The loops therefore run with BLAS limited to one thread; the limit is lifted
when the block ends, so a user's own numpy code is unaffected.
"""

from __future__ import annotations

from contextlib import AbstractContextManager
from functools import lru_cache
from typing import Any


@lru_cache(maxsize=1)
def _controller() -> Any:
    from threadpoolctl import ThreadpoolController

    return ThreadpoolController()


def serial_blas() -> AbstractContextManager[Any]:
    """Context manager: BLAS limited to one thread inside the block (about 0.1 ms to enter)."""
    return _controller().limit(limits=1, user_api="blas")
