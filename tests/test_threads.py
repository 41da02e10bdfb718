"""The optimize loop's one-BLAS-thread block (:func:`smocknb.geometry.threads.serial_blas`)."""

import numpy as np
import pytest
from threadpoolctl import threadpool_limits

from smocknb.geometry.threads import _controller, serial_blas


def _blas_threads() -> list[int]:
    return [lib.get_num_threads() for lib in _controller().lib_controllers if lib.user_api == "blas"]


def test_serial_blas_limits_every_blas_library_to_one_thread_and_restores_its_count():
    np.dot(np.ones(3), np.ones(3))  # BLAS loaded
    if not _blas_threads():
        pytest.skip("no BLAS library that threadpoolctl controls")
    with threadpool_limits(limits=2, user_api="blas"):
        before = _blas_threads()
        if before == [1] * len(before):
            pytest.skip("the BLAS libraries here run one thread at most: nothing to limit")
        with serial_blas():
            assert _blas_threads() == [1] * len(before)
        assert _blas_threads() == before
        with pytest.raises(RuntimeError), serial_blas():  # restored when the block raises too
            assert _blas_threads() == [1] * len(before)
            raise RuntimeError("inside the block")
        assert _blas_threads() == before
    with threadpool_limits(limits=1, user_api="blas"), serial_blas():  # already one thread: left alone
        assert _blas_threads() == [1] * len(before)
