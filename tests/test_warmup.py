"""numba's on-disk cache made safe for processes that compile at once (lbganim.kernels.cache_lock)."""
import fcntl
import os
import threading

from lbganim.kernels.cache_lock import lock_numba_cache


def test_a_cache_save_waits_for_the_lock_holder(tmp_path):
    from numba.core.caching import IndexDataCacheFile

    lock_numba_cache()
    lock_numba_cache()  # a second call changes nothing
    cf = IndexDataCacheFile(str(tmp_path), "f-1.py311", ("stamp", 1))
    fd = os.open(cf._index_path + ".lock", os.O_RDWR | os.O_CREAT)
    fcntl.flock(fd, fcntl.LOCK_EX)  # another process saving this function's index
    t = threading.Thread(target=cf.save, args=("sig", ("compiled", 1)))
    t.start()
    try:
        t.join(0.5)
        assert t.is_alive() and not os.path.exists(cf._index_path)
    finally:
        os.close(fd)
    t.join(10.0)
    assert not t.is_alive()
    assert cf.load("sig") == ("compiled", 1)
    assert cf.load("other") is None
