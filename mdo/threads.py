"""One BLAS thread inside the analyses.

The matrices of a plate wing are small (tens to a few hundred rows): on the
2-core machine a second BLAS thread made ``analyse_flutter`` 3-12 times slower
(418-1640 ms against 100-140 ms on one thread, same process). The library's
entry points (``mdo.api``) and the command line run inside
``single_blas_thread``, which restores the caller's settings on exit, so
importing mdo changes nothing and a user's own NumPy work keeps its threads.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from functools import cache

import numpy  # noqa: F401  (loads NumPy's BLAS before the controller looks for it)
import scipy.linalg  # noqa: F401  (SciPy wheels bring their own BLAS)
from threadpoolctl import ThreadpoolController


@cache
def _controller() -> ThreadpoolController:
    """The thread pools of the BLAS libraries loaded by NumPy and SciPy (found once)."""
    return ThreadpoolController()


@contextmanager
def single_blas_thread() -> Iterator[None]:
    """Run the body with every BLAS library on one thread; the previous limits come back."""
    with _controller().limit(limits=1, user_api="blas"):
        yield
