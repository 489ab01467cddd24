"""numba's on-disk cache made safe for processes that compile one kernel at once.

Every kernel is compiled with ``cache=True``. numba updates a function's cache index by reading it,
adding an entry and writing it back, without a lock: two processes saving two signatures of one
function at once (two test workers on a fresh clone, the warm step's two processes, a parallel
render's workers) can leave the index naming one signature's data file while the file holds the
other's. :func:`lock_numba_cache` runs when :mod:`lbganim.kernels._jit` is imported, before any
kernel is compiled.
"""
import contextlib
import os


def lock_numba_cache():
    """Make this process's saves to numba's cache wait for other processes' saves.

    Every save holds an exclusive ``flock`` on a lock file beside the index (a load a shared
    one), so the read-modify-write of the index and the data file's write are one step. Only
    this process's numba is changed; a numba without these internals, or a system without
    ``fcntl``, is left as it is. Calling it again changes nothing.
    """
    try:
        import fcntl

        from numba.core.caching import IndexDataCacheFile
    except ImportError:
        return
    if getattr(IndexDataCacheFile, "_lbganim_locked", False):
        return

    @contextlib.contextmanager
    def flocked(cache_file, mode):
        path = getattr(cache_file, "_index_path", None)
        if path is None:
            yield
            return
        try:
            fd = os.open(path + ".lock", os.O_RDWR | os.O_CREAT, 0o644)
        except OSError:  # a read-only cache directory: numba falls back or fails on its own
            yield
            return
        try:
            fcntl.flock(fd, mode)
            yield
        finally:
            os.close(fd)  # releases the lock

    save, load = IndexDataCacheFile.save, IndexDataCacheFile.load

    def locked_save(self, key, data):
        with flocked(self, fcntl.LOCK_EX):
            return save(self, key, data)

    def locked_load(self, key):
        with flocked(self, fcntl.LOCK_SH):
            return load(self, key)

    IndexDataCacheFile.save, IndexDataCacheFile.load = locked_save, locked_load
    IndexDataCacheFile._lbganim_locked = True
