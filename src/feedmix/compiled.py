"""Whether numba's cache holds feedmix's compiled kernels yet: the first run compiles them, and says so.

numba compiles a kernel on its first call and keeps the machine code in its cache (the package's
``__pycache__`` or ``NUMBA_CACHE_DIR``); later runs load it in milliseconds.  A run that is about to
compile tells the user once, so that a first run of a minute is not mistaken for the usual cost.
"""

from __future__ import annotations

import os

#: The line a run prints once when the kernels are not compiled yet.
FIRST_RUN_NOTE = ("feedmix: note: first run: compiling the numerical kernels (about a minute of CPU, once; "
                  "later runs load them from numba's cache)")


def kernels_cached() -> bool:
    """True when numba's cache has an index for each of the main kernels (the integrator, the filter, the smoother).

    A cache that cannot be inspected (another numba's internals) counts as filled: the note is a courtesy,
    never a wrong claim.
    """
    from . import simulate
    from .fusion import kalman

    for kernel in (simulate._rk4_steps, kalman._forward, kalman._backward):
        try:
            index = kernel._cache._cache_file._index_path
        except AttributeError:
            return True
        if not os.path.exists(index):
            return False
    return True
