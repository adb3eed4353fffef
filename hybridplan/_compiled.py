"""What the loops compiled with numba take: C-contiguous, writeable arrays of one dtype.

numba compiles (and caches) one machine-code version per argument type, and an array's type
includes its layout and whether it is read-only; each version takes seconds to compile. Every
compiled loop's wrapper passes its arrays through :func:`kernel_array`, so each loop has one.
"""

from __future__ import annotations

import numpy as np


def kernel_array(a: object, dtype: type = np.float64) -> np.ndarray:
    """``a`` as a C-contiguous, writeable array of ``dtype``: itself when it already is one
    (``numpy.require`` does the same at ten times the cost, which the refinement's many small
    calls felt)."""
    arr = np.asarray(a)
    if arr.dtype == dtype and arr.flags.c_contiguous and arr.flags.writeable:
        return arr
    return np.array(arr, dtype=dtype, order="C")
