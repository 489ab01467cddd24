"""Jobs run in order on a worker thread, behind the caller (a video's encoder, the points files)."""
from __future__ import annotations

import queue
import threading

_STOP = object()


class Behind:
    """Run jobs (callables) in order on a worker thread, up to ``depth`` behind the caller.

    The first job that raises stops the others (they are dropped); its exception is
    re-raised by the next :meth:`submit` or by :meth:`close`.
    """

    def __init__(self, depth: int, name: str):
        self._queue: queue.Queue = queue.Queue(maxsize=int(depth))
        self.error: BaseException | None = None
        self._dropping = False
        self.thread = threading.Thread(target=self._run, name=name, daemon=True)
        self.thread.start()

    def _run(self):
        while True:
            job = self._queue.get()
            if job is _STOP:
                return
            if self.error is not None or self._dropping:
                continue
            try:
                job()
            except BaseException as exc:  # noqa: BLE001 - re-raised in the caller's thread
                self.error = exc

    def submit(self, job) -> None:
        """Queue ``job`` (blocks while ``depth`` wait); re-raises an earlier job's error."""
        if self.error is not None:
            raise self.error
        self._queue.put(job)

    def close(self, *, drop: bool = False, quiet: bool = False) -> None:
        """Wait for the queued jobs (``drop``: skip those not started) and join the thread;
        re-raise the first error unless ``quiet``."""
        if self.thread.is_alive():
            self._dropping = drop
            self._queue.put(_STOP)
            self.thread.join()
        if self.error is not None and not quiet:
            raise self.error
