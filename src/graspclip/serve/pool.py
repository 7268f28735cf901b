"""A bounded pool of inference workers, each owning its own model.

Why one model per worker: a model is not safe to share between threads. Its text-feature LRU
(an OrderedDict read, reordered and trimmed per call) would race, and the fast tokenizer
refuses concurrent use ("Already borrowed"). A private model per thread has no shared mutable
state at all, at the cost of one more copy of the weights (~100 MB for the offline encoder).

Why threads: torch and numpy release the GIL in their kernels, so N threads run N inferences
at once; each worker's torch is limited to its share of the cores (``threads_per_worker``).

Back-pressure: at most ``queue_size`` jobs wait; ``submit`` raises ``PoolFull`` beyond that
(the app answers 503). A job whose caller gave up (timeout -> 504) before a worker picked it up
is skipped; one already running finishes, since a thread cannot be interrupted safely.
"""

from __future__ import annotations

import queue
import threading
from concurrent.futures import Future
from typing import Any, Callable, Sequence

STOP = object()  # sentinel that tells a worker to exit
JOIN_TIMEOUT_S = 5.0  # how long close() waits for a worker finishing its current job


class PoolFull(Exception):
    """Every worker is busy and the wait queue is full."""


class WorkerPool:
    def __init__(self, models: Sequence[Any], queue_size: int, name: str = "graspclip-worker"):
        if not models:
            raise ValueError("a worker pool needs at least one model")
        self._queue: queue.Queue = queue.Queue(maxsize=queue_size)
        self._busy = 0
        self._lock = threading.Lock()  # guards _busy (read by health checks)
        self.queue_size = queue_size
        self._threads = [threading.Thread(target=self._work, args=(m,), name=f"{name}-{i}", daemon=True)
                         for i, m in enumerate(models)]
        for t in self._threads:
            t.start()

    @property
    def workers(self) -> int:
        return len(self._threads)

    @property
    def busy(self) -> int:
        with self._lock:
            return self._busy

    @property
    def waiting(self) -> int:
        return self._queue.qsize()

    def submit(self, fn: Callable[[Any], Any]) -> Future:
        """Run ``fn(model)`` on a free worker; raises PoolFull when the queue is full."""
        future: Future = Future()
        try:
            self._queue.put_nowait((fn, future))
        except queue.Full:
            raise PoolFull(f"all {self.workers} workers are busy and {self.queue_size} requests are "
                           "waiting") from None
        return future

    def _work(self, model: Any) -> None:
        while True:
            item = self._queue.get()
            if item is STOP:
                return
            fn, future = item
            if not future.set_running_or_notify_cancel():  # the caller timed out while it waited
                continue
            with self._lock:
                self._busy += 1
            try:
                future.set_result(fn(model))
            except BaseException as exc:  # noqa: BLE001 - handed to the caller, the worker lives on
                future.set_exception(exc)
            finally:
                with self._lock:
                    self._busy -= 1

    def close(self) -> None:
        """Cancel waiting jobs, let running ones finish (up to JOIN_TIMEOUT_S), stop the workers."""
        while True:
            try:
                item = self._queue.get_nowait()
            except queue.Empty:
                break
            if item is not STOP:
                item[1].cancel()
        try:
            for _ in self._threads:
                self._queue.put(STOP, timeout=JOIN_TIMEOUT_S)
        except queue.Full:  # workers stuck in a job: they are daemons and die with the process
            pass
        for t in self._threads:
            t.join(JOIN_TIMEOUT_S)
