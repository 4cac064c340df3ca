"""The thread count of the OpenBLAS libraries loaded in this process, read and set at run time.

Why it matters here: OpenBLAS splits a matrix product between its threads in a
way that depends on their number, so the same NCC matrix differs in its last
bits between 1 and 2 threads, and a sequence match or a particle filter can
then break a near-tie the other way (measured: a 600 m benchmark pair moved
R@3 by one frame in 2,350). Worse for speed, two benchmark workers on two
cores with two BLAS threads each oversubscribe the cores: the threads spin
between the particle filter's many small products, and one pair took 3.3x
as long (158 s against 48 s, 600 m, two pairs at once). The benchmark
therefore evaluates every pair with one BLAS thread (:func:`blas_threads`),
in-process, in local workers and in Ray workers alike, so its numbers do not
depend on where a pair runs or on the machine's core count.

numpy and scipy ship their own OpenBLAS builds (``scipy_openblas64_`` and
``scipy_openblas``), found here in ``/proc/self/maps`` (Linux). Elsewhere no
library is found and nothing is changed: :func:`blas_threads` then only
reports what it could not set (``set_blas_threads`` returns 0). The symbols
tried are OpenBLAS's own (``openblas_set_num_threads``) and the scipy
builds' prefixed ones, as threadpoolctl does.
"""

from __future__ import annotations

import contextlib
import ctypes
from collections.abc import Iterator

from lgpr_common.errors import ConfigError

_PREFIXES = ("scipy_openblas", "openblas")
_SUFFIXES = ("64_", "_64_", "", "_")


def _openblas_paths() -> list[str]:
    """Paths of the OpenBLAS shared libraries mapped into this process (Linux only)."""
    try:
        with open("/proc/self/maps") as fh:
            paths = {line.split()[-1] for line in fh if "openblas" in line.lower()}
    except OSError:
        return []
    return sorted(p for p in paths if p.startswith("/") and ".so" in p)


def _function(lib: ctypes.CDLL, verb: str) -> ctypes._CFuncPtr | None:
    for prefix in _PREFIXES:
        for suffix in _SUFFIXES:
            fn = getattr(lib, f"{prefix}_{verb}_num_threads{suffix}", None)
            if fn is not None:
                return fn
    return None


def _libraries() -> list[ctypes.CDLL]:
    libs = []
    for path in _openblas_paths():
        try:
            libs.append(ctypes.CDLL(path))  # already loaded: the same handle, no new copy
        except OSError:
            continue
    return libs


def _get(lib: ctypes.CDLL) -> int | None:
    fn = _function(lib, "get")
    if fn is None:
        return None
    fn.restype = ctypes.c_int
    return int(fn())


def _set(lib: ctypes.CDLL, n: int) -> bool:
    fn = _function(lib, "set")
    if fn is None:
        return False
    fn.argtypes = [ctypes.c_int]
    fn(n)
    return True


def get_blas_threads() -> list[int]:
    """The thread count of each OpenBLAS loaded here (empty if none was found)."""
    return [n for n in map(_get, _libraries()) if n is not None]


def set_blas_threads(n: int) -> int:
    """Set every loaded OpenBLAS to ``n`` threads (>= 1); returns how many libraries were set."""
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ConfigError(f"BLAS threads must be an int >= 1, got {n!r}")
    return sum(_set(lib, n) for lib in _libraries())


@contextlib.contextmanager
def blas_threads(n: int) -> Iterator[None]:
    """Run the block with ``n`` OpenBLAS threads, then restore each library's own count."""
    before = [(lib, _get(lib)) for lib in _libraries()]
    set_blas_threads(n)
    try:
        yield
    finally:
        for lib, count in before:
            if count is not None:
                _set(lib, count)
