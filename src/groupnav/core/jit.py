"""numba, when installed (the optional ``[fast]`` extra): the decorator every compiled
kernel of the one-scene fast paths uses, and a vectorisable float32 exp they share.

``AVAILABLE`` is False without numba; each fast path then keeps its numpy operations,
which compute the same functions (tests switch it off to check they do).
"""

from __future__ import annotations

import numpy as np

try:
    import numba
except ImportError:  # the numpy fast paths remain
    numba = None  # type: ignore[assignment]  # an optional module: mypy types the name as the module

AVAILABLE = numba is not None


def _can_cache() -> bool:
    """numba refuses ``cache=True`` where it finds no writable cache folder (a read-only
    install without a writable home): compile at every start there instead of failing."""
    try:
        numba.njit(cache=True)(lambda: 0)
    except RuntimeError:
        return False
    return True


if AVAILABLE:
    f32 = np.float32
    _CACHE = _can_cache()
    jit = numba.njit(fastmath=True, boundscheck=False, error_model="numpy", cache=_CACHE, nogil=True)
    exact_jit = numba.njit(cache=_CACHE, nogil=True)  # IEEE arithmetic, for results that must match numpy's

    @numba.njit(fastmath=True, inline="always")
    def exp_parts(v):
        """exp(v) as (mantissa part, exponent bits): their product, once the bits are read
        as float32, is exp(v). Rounding n with a branch (not a magic constant, which
        fastmath would fold away) keeps |r| <= ln2 / 2."""
        v = min(max(v, f32(-87.0)), f32(88.0))
        y = v * f32(1.44269504)
        n = np.int32(y + f32(0.5)) if y >= 0 else np.int32(y - f32(0.5))
        fn = f32(n)
        r = v - fn * f32(0.693359375) + fn * f32(2.12194440e-4)
        p = f32(1.9875691500e-4)
        p = p * r + f32(1.3981999507e-3)
        p = p * r + f32(8.3334519073e-3)
        p = p * r + f32(4.1665795894e-2)
        p = p * r + f32(1.6666665459e-1)
        p = p * r + f32(5.0000001201e-1)
        return p * r * r + r + f32(1.0), (n + np.int32(127)) << np.int32(23)
