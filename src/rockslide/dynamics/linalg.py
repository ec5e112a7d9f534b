"""Dense solve for the small augmented systems (n <= 9), allocation-light."""

import numpy as np

from .._jit import njit


@njit(cache=True, python=False)
def solve_small(A, b, n):
    """Solve ``A[:n, :n] x = b[:n]`` by Gaussian elimination, partial pivoting.

    ``A`` and ``b`` are overwritten.  Returns ``x`` (length n); a singular
    matrix gives non-finite entries, which the callers report.
    """
    for k in range(n):
        p = k
        big = abs(A[k, k])
        for i in range(k + 1, n):
            v = abs(A[i, k])
            if v > big:
                big = v
                p = i
        if p != k:
            for j in range(n):
                tmp = A[k, j]
                A[k, j] = A[p, j]
                A[p, j] = tmp
            tmp = b[k]
            b[k] = b[p]
            b[p] = tmp
        piv = A[k, k]
        for i in range(k + 1, n):
            f = A[i, k] / piv
            if f != 0.0:
                for j in range(k + 1, n):
                    A[i, j] -= f * A[k, j]
                b[i] -= f * b[k]
    x = np.empty(n)
    for i in range(n - 1, -1, -1):
        acc = b[i]
        for j in range(i + 1, n):
            acc -= A[i, j] * x[j]
        x[i] = acc / A[i, i]
    return x
