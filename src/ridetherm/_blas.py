"""Single-threaded BLAS for work that is already split over the cores.

Two OpenBLAS libraries are usually loaded: NumPy's (``@`` and ``np.matmul``) and SciPy's,
which the compiled kernels call through ``scipy.linalg.cython_blas`` (numba's ``np.dot``).
Each starts its own worker threads; inside threads of our own they would nest and
oversubscribe the cores, and their spinning workers slow the kernel threads that follow
(measured: the kernel took twice as long, bench/README.md).
"""

from __future__ import annotations

import ctypes
from collections.abc import Callable, Iterator
from contextlib import contextmanager

Control = tuple[Callable[[], int], Callable[[int], None]]

_FOUND: list[list[Control]] = []


def _openblas_libraries() -> frozenset[str]:
    try:
        with open("/proc/self/maps", encoding="utf-8") as f:
            return frozenset(line.split()[-1] for line in f if "openblas" in line.lower())
    except OSError:
        return frozenset()


def blas_controls() -> list[Control]:
    """The thread-count getter and setter of every OpenBLAS loaded in this process (looked
    up once, after loading both)."""
    if _FOUND:
        return _FOUND[0]
    import scipy.linalg.cython_blas  # noqa: F401  (the BLAS of the compiled kernels)

    found = []
    for path in sorted(_openblas_libraries()):
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for pre, suf in (("scipy_", "64_"), ("", "64_"), ("scipy_", ""), ("", "")):
            get = getattr(lib, f"{pre}openblas_get_num_threads{suf}", None)
            put = getattr(lib, f"{pre}openblas_set_num_threads{suf}", None)
            if get is not None and put is not None:
                get.restype, put.argtypes = ctypes.c_int, [ctypes.c_int]
                found.append((get, put))
                break
    _FOUND.append(found)
    return found


@contextmanager
def one_blas_thread() -> Iterator[None]:
    """Every OpenBLAS single-threaded inside the block; the thread counts are restored."""
    ctl = blas_controls()
    before = [get() for get, _ in ctl]
    for _, put in ctl:
        put(1)
    try:
        yield
    finally:
        for (_, put), n in zip(ctl, before, strict=True):
            put(n)
