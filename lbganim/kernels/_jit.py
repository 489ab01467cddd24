"""One place for the numba options every kernel uses.

fastmath without ``nnan``/``ninf``: the callers check for non-finite values, and
without ``reassoc`` so a kernel's result does not depend on how LLVM vectorises it.
"""
import functools

import numba

from .cache_lock import lock_numba_cache

lock_numba_cache()  # before the first kernel is compiled or loaded

FASTMATH = {"nsz", "arcp", "contract", "afn"}

#: serial kernel
jit = functools.partial(numba.njit, cache=True, nogil=True, fastmath=FASTMATH)
#: serial kernel in IEEE arithmetic (no fastmath), for sums that must equal numpy's bit for bit
jit_exact = functools.partial(numba.njit, cache=True, nogil=True)
#: parallel kernel (``numba.prange`` inside)
pjit = functools.partial(numba.njit, cache=True, nogil=True, fastmath=FASTMATH, parallel=True)
