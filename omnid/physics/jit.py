"""``jit``: numba's ``njit(cache=True)``, falling back to an uncached compile when no cache fits.

numba caches compiled code under ``NUMBA_CACHE_DIR``, in a writable ``__pycache__`` next to the
sources or in the user's cache directory. When none of them is writable (a read-only install
tree and no writable home, as in a read-only VM export) ``@njit(cache=True)`` raises
``RuntimeError: cannot cache function ...: no locator available``. Then the functions compile
without the cache (every start pays the JIT compile) and one :class:`NumbaCacheWarning` says so.

Importing this module also loads numba's array-math registry without its BLAS probe: numba
checks for BLAS by importing ``scipy.linalg`` (0.8 s of a 2.5 s daemon start on the host,
twenty seconds in the emulated test VM), and no omnid kernel calls ``np.dot``, ``@`` or
``np.linalg``. Where ``scipy.linalg`` is already imported the probe runs as usual.
"""

from __future__ import annotations

import sys
import warnings
from collections.abc import Callable
from typing import Any

from numba import njit


def _load_array_math_without_blas() -> None:
    """Import ``numba.np.arraymath`` with ``scipy.linalg`` blocked, then unblock it."""
    if "numba.np.arraymath" in sys.modules or "scipy.linalg" in sys.modules:
        return
    sys.modules["scipy.linalg"] = None  # type: ignore[assignment]  # an import of it fails fast
    try:
        import numba.np.arraymath  # noqa: F401
    finally:
        if sys.modules.get("scipy.linalg", 0) is None:
            del sys.modules["scipy.linalg"]


_load_array_math_without_blas()


class NumbaCacheWarning(RuntimeWarning):
    """No numba cache location is writable: physics compiles at every start."""


_warned = False


def _warn_once(error: RuntimeError) -> None:
    global _warned
    if _warned:
        return
    _warned = True
    warnings.warn(
        f"omnid.physics: numba found no writable cache location ({error}); compiling without "
        "the cache, so every start pays the JIT compile. Set NUMBA_CACHE_DIR to a writable "
        "directory to cache the compiled code.",
        NumbaCacheWarning,
        stacklevel=3,
    )


def jit(**options: Any) -> Callable[[Callable[..., Any]], Any]:
    """``@jit(inline="always")``: ``njit(cache=True, **options)``, uncached if no cache fits."""

    def decorate(fn: Callable[..., Any]) -> Any:
        try:
            return njit(cache=True, **options)(fn)
        except RuntimeError as error:
            if "no locator available" not in str(error):
                raise
            _warn_once(error)
            return njit(**options)(fn)

    return decorate
