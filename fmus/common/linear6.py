"""The one 6x6 linear solver: Gaussian elimination with partial pivoting (`fmus.common.jit.jitable`).

Used by the platform's dynamics (the symmetric positive definite mass matrix) and the force
controller (H^-1 w); compiled into their kernels where numba is present, plain Python otherwise.
"""

from __future__ import annotations

from fmus.common.jit import jitable, stable_cache_jit


@jitable
def solve6(A, b, x):  # noqa: ANN001, ANN201
    """x = A^-1 b for a 6x6 A (A and b untouched); False when a pivot is zero (A singular)."""
    M = A.copy()
    for k in range(6):
        x[k] = b[k]
    for k in range(6):
        piv = k
        amax = abs(M[k, k])
        for i in range(k + 1, 6):
            if abs(M[i, k]) > amax:
                piv, amax = i, abs(M[i, k])
        if not amax > 0.0:
            return False
        if piv != k:
            for j in range(6):
                M[k, j], M[piv, j] = M[piv, j], M[k, j]
            x[k], x[piv] = x[piv], x[k]
        for i in range(k + 1, 6):
            f = M[i, k] / M[k, k]
            for j in range(k + 1, 6):
                M[i, j] -= f * M[k, j]
            x[i] -= f * x[k]
    for i in range(5, -1, -1):
        t = x[i]
        for j in range(i + 1, 6):
            t -= M[i, j] * x[j]
        x[i] = t / M[i, i]
    return True


#: `solve6` as a compiled entry point for Python callers
solve6_entry = stable_cache_jit(solve6)
